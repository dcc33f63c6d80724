"""The exported network's file and its PyNN builder, needing only numpy and PyNN.

This file imports nothing of ``tigrillo_lib``: copy it beside an export (``.npz``, written by
:func:`tigrillo_lib.snn.pynn_export.save_exported`) and use it where this package is not
installed::

    import pynn_standalone as ps
    ex = ps.load_exported("ctrl_export.npz")     # checked arrays + the JSON header
    pn = ps.build_pynn(ex, input_steps=[1], sensor_values=[[1.0, 2.0, 0.5, 1.5]])
    pn.sim.run(2000.0)
    run = ps.read_pynn(pn)                       # spikes and V in the export's neuron order

In short (the whole story in :mod:`tigrillo_lib.snn.pynn_export`; a reader with the file
only finds it in the header: ``units``, ``groups``, ``inputs``, ``noise``, ``readout``,
``timing``): every neuron is NEST's ``iaf_psc_exp`` (PyNN ``IF_curr_exp`` with
``spike_precision="on_grid"``), every synapse a row ``pre, post, weight_pA, delay_ms`` (a
negative weight inhibitory: PyNN wants it negative, in nA), the inputs a DC of
``dc_pA_per_unit * value`` on each input channel's neurons from a step ``t >= 1`` of ours
(PyNN time ``(t + 1) h``), the noise a ``NoisyCurrentSource`` on the ``noisy`` neurons, and
the readout neurons' V the trained readout. :mod:`tigrillo_lib.snn.pynn_export` re-exports
everything here.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

FORMAT = "tigrillo_lib pynn export"
FORMAT_VERSION = 1
#: NEST ``iaf_psc_exp`` parameters stored per neuron, with their units.
PARAM_UNITS = {"E_L": "mV", "V_th": "mV", "V_reset": "mV", "C_m": "pF", "tau_m": "ms",
               "t_ref": "ms", "tau_syn_ex": "ms", "tau_syn_in": "ms", "I_e": "pA", "V_m": "mV"}
#: PyNN ``IF_curr_exp`` name and the factor from the NEST unit to PyNN's (nF, nA).
_PYNN_NAMES = {"E_L": ("v_rest", 1.0), "V_th": ("v_thresh", 1.0), "V_reset": ("v_reset", 1.0),
               "C_m": ("cm", 1e-3), "tau_m": ("tau_m", 1.0), "t_ref": ("tau_refrac", 1.0),
               "tau_syn_ex": ("tau_syn_E", 1.0), "tau_syn_in": ("tau_syn_I", 1.0),
               "I_e": ("i_offset", 1e-3)}
#: Synapse kinds: our ``Connectivity.KINDS`` then the readout's.
KINDS = ("exc_to_inh", "inh_to_exc", "inter", "sensor", "control", "monitor", "exc_to_exc",
         "noise_input", "readout")
READOUT_V_INITS = ("readout_potential", "monitor")
PYNN_HINT = "pip install .[pynn] (or tigrillo_lib[pynn]: pyNN 0.13 and nest-simulator 3.10)"


class Exported(NamedTuple):
    """A network ready for PyNN: the header (JSON-able) and per-neuron / per-synapse arrays."""

    header: dict[str, Any]
    params: dict[str, np.ndarray]  # NEST parameter name -> [n] (PARAM_UNITS)
    pre: np.ndarray  # int64 [m]
    post: np.ndarray  # int64 [m]
    weight_pA: np.ndarray  # float64 [m], < 0 inhibitory
    delay_ms: np.ndarray  # float64 [m]
    kind: np.ndarray  # int8 [m], index into header["kinds"]
    noisy: np.ndarray  # bool [n]
    input_channel: np.ndarray  # int16 [n]: -1 none, s sensor s, n_sensors + c control c
    w_out: np.ndarray  # float64 [n_out, P]

    @property
    def n(self) -> int:
        return int(self.header["n_neurons"])

    def group(self, name: str) -> slice:
        """The neurons of a header group ("neurons", "monitors", "readout", "sensor_0", ...)."""
        for g in self.header["groups"]:
            if g["name"] == name:
                return slice(int(g["start"]), int(g["stop"]))
        raise ValueError(f"group {name!r} is not in this export; allowed: "
                         f"{[g['name'] for g in self.header['groups']]}")


# ------------------------------------------------------------------------------ the file
_ARRAYS = ("pre", "post", "weight_pA", "delay_ms", "kind", "noisy", "input_channel", "w_out")


def save_exported(path: str | Path, ex: Exported) -> Path:
    """Write ``ex`` as one ``.npz``: its arrays, ``param_<NEST name>`` per neuron and the
    JSON header as ``header_json``; returns the path (``.npz`` added)."""
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    check_exported(ex)
    arrays = {k: getattr(ex, k) for k in _ARRAYS}
    arrays.update({f"param_{k}": v for k, v in ex.params.items()})
    header = json.dumps(ex.header, allow_nan=False, default=_json_default)
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "wb") as fh:
        np.savez_compressed(fh, header_json=np.array(header), **arrays)
    tmp.replace(path)
    return path


def _json_default(obj):
    if isinstance(obj, np.integer | np.floating):
        return obj.item()
    raise TypeError(f"{type(obj).__name__} is not JSON-able")


def load_exported(path: str | Path) -> Exported:
    """Read a file of :func:`save_exported` (numpy and json only), checked."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"export file {path} is missing")
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (ValueError, OSError) as e:
        raise ValueError(f"{path} is not an export file (.npz without pickles): {e}") from e
    if "header_json" not in data:
        raise ValueError(f"{path} has no header_json: not a {FORMAT!r} file")
    header = json.loads(str(data["header_json"][()]))
    if header.get("format") != FORMAT:
        raise ValueError(f"{path}: format = {header.get('format')!r}; allowed: {FORMAT!r}")
    if header.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: format_version = {header.get('format_version')!r}; this code "
                         f"reads {FORMAT_VERSION}")
    missing = [k for k in (*_ARRAYS, *(f"param_{p}" for p in PARAM_UNITS)) if k not in data]
    if missing:
        raise ValueError(f"{path} lacks the array(s) {missing}")
    ex = Exported(header, {p: data[f"param_{p}"] for p in PARAM_UNITS},
                  *(data[k] for k in _ARRAYS))
    check_exported(ex, str(path))
    return ex


def check_exported(ex: Exported, where: str = "export") -> None:
    """Shapes, dtypes and ranges of every array against the header (clear errors)."""
    n = ex.n
    m = ex.pre.shape[0] if ex.pre.ndim == 1 else -1
    for name in ("pre", "post", "weight_pA", "delay_ms", "kind"):
        a = getattr(ex, name)
        if a.shape != (m,):
            raise ValueError(f"{where}: {name} has shape {a.shape}; allowed: [{m}] (one per synapse)")
    for name in ("noisy", "input_channel"):
        if getattr(ex, name).shape != (n,):
            raise ValueError(f"{where}: {name} has shape {getattr(ex, name).shape}; allowed: [n={n}]")
    for p in PARAM_UNITS:
        if p not in ex.params or np.shape(ex.params[p]) != (n,):
            raise ValueError(f"{where}: parameter {p} has shape {np.shape(ex.params.get(p))}; "
                             f"allowed: [n={n}]")
    if m and (ex.pre.min() < 0 or ex.pre.max() >= n or ex.post.min() < 0 or ex.post.max() >= n):
        raise ValueError(f"{where}: synapse indices outside [0, {n})")
    h = float(ex.header["h_ms"])
    if m and (not np.isfinite(ex.weight_pA).all() or ex.delay_ms.min() < h - 1e-12):
        raise ValueError(f"{where}: weights must be finite and delays >= h = {h} ms")
    P = int(ex.header["populations"]["n_populations"])
    n_out = int(ex.header["readout"]["n_out"])
    if ex.w_out.shape != (n_out, P):
        raise ValueError(f"{where}: w_out has shape {ex.w_out.shape}; allowed: [n_out={n_out}, P={P}]")
    n_ch = len(ex.header["inputs"])
    if ex.input_channel.min(initial=-1) < -1 or ex.input_channel.max(initial=-1) >= n_ch:
        raise ValueError(f"{where}: input_channel must lie in [-1, {n_ch})")


# ------------------------------------------------------------------------------ PyNN
def import_pynn_nest():
    """``pyNN.nest``, or an ImportError that names the extra to install."""
    try:
        import nest  # noqa: F401
    except ImportError as e:
        raise ImportError(f"NEST is not installed ({e}); {PYNN_HINT}") from e
    try:
        import pyNN.nest as sim
    except ImportError as e:
        raise ImportError(f"PyNN is not installed ({e}); {PYNN_HINT}") from e
    return sim


class PyNNNetwork(NamedTuple):
    """What :func:`build_pynn` made: the simulator module and PyNN objects by role."""

    sim: Any
    neurons: Any  # Population: reservoir and input neurons (export neurons [0, monitors))
    monitors: Any  # Population
    readout: Any  # Population (maybe of size 0: None then)
    projections: dict[str, Any]
    input_sources: list[Any]  # StepCurrentSource per input channel (None if never set)
    noise_source: Any
    exported: Exported


def _input_schedule(ex: Exported, input_steps, sensor_values, control_values):
    """Amplitudes (pA) per input channel and the steps they start: ([K], [K, channels])."""
    S = sum(1 for i in ex.header["inputs"] if i["name"].startswith("sensor_"))
    C = len(ex.header["inputs"]) - S
    if input_steps is None:
        if sensor_values is not None or control_values is not None:
            raise ValueError("sensor_values / control_values need input_steps (the steps they start)")
        return np.zeros(0, dtype=np.int64), np.zeros((0, S + C))
    steps = np.asarray(input_steps)
    if steps.ndim != 1 or not np.issubdtype(steps.dtype, np.integer) or (steps < 1).any() \
            or (np.diff(steps) <= 0).any():
        raise ValueError(f"input_steps = {input_steps!r}; allowed: increasing integers >= 1 "
                         "(NEST's current generators change one step ahead, so not step 0)")
    K = steps.size
    vals = np.zeros((K, S + C))
    for name, v, count, lo in (("sensor_values", sensor_values, S, 0),
                               ("control_values", control_values, C, S)):
        if v is None:
            continue
        v = np.asarray(v, dtype=np.float64)
        if v.shape != (K, count) or not np.isfinite(v).all():
            raise ValueError(f"{name} has shape {v.shape}; allowed: finite [K={K}, {count}] "
                             "(one row per input step)")
        vals[:, lo: lo + count] = v
    scale = np.array([i["dc_pA_per_unit"] for i in ex.header["inputs"]], dtype=np.float64)
    return steps.astype(np.int64), vals * scale


def build_pynn(ex: Exported, *, sim=None, input_steps: Sequence[int] | None = None,
               sensor_values=None, control_values=None, noise: bool = True,
               record_v: bool = False, record_spikes: bool = True, threads: int = 1,
               rng_seed: int = 1) -> PyNNNetwork:
    """Set up ``sim`` (default ``pyNN.nest``; resolution and min delay h, NEST on-grid
    spikes) and build ``ex`` in it (module doc). ``input_steps [K]`` with ``sensor_values
    [K, n_sensors]`` (and ``control_values``): the values held from those steps on (our
    steps; the module doc's timing). ``noise``: the NoisyCurrentSource (if the export has
    noise). ``record_v``: V of every neuron; ``record_spikes``: spikes of all but the
    monitors and readout neurons. Uses only numpy, PyNN and ``ex``."""
    if sim is None:
        sim = import_pynn_nest()
    check_exported(ex)
    h = float(ex.header["h_ms"])
    steps, amps = _input_schedule(ex, input_steps, sensor_values, control_values)
    kw = {"spike_precision": "on_grid", "verbosity": "error"} if sim.__name__ == "pyNN.nest" else {}
    max_delay = float(ex.delay_ms.max()) if ex.delay_ms.size else h
    sim.setup(timestep=h, min_delay=h, max_delay=max(max_delay, 2 * h), threads=int(threads),
              rng_seed=int(rng_seed), **kw)
    bounds = {g["name"]: (g["start"], g["stop"]) for g in ex.header["groups"]}
    pops = {}
    for name in ("neurons", "monitors", "readout"):
        lo, hi = bounds[name]
        if hi <= lo:
            pops[name] = None
            continue
        cell = sim.IF_curr_exp(**{pn: ex.params[p][lo:hi] * f for p, (pn, f) in _PYNN_NAMES.items()})
        pop = sim.Population(hi - lo, cell, initial_values={"v": ex.params["V_m"][lo:hi]}, label=name)
        pops[name] = pop
    projections = {}
    pre_pop = pops["neurons"]
    lo_n, hi_n = bounds["neurons"]
    if ex.pre.size and (ex.pre.min() < lo_n or ex.pre.max() >= hi_n):
        raise ValueError("export: every presynaptic neuron must be in the group 'neurons'")
    for post_name in ("neurons", "monitors", "readout"):
        lo, hi = bounds[post_name]
        for receptor, sel_sign in (("excitatory", ex.weight_pA > 0), ("inhibitory", ex.weight_pA < 0)):
            sel = sel_sign & (ex.post >= lo) & (ex.post < hi)
            if not sel.any():
                continue
            conns = np.column_stack([ex.pre[sel] - lo_n, ex.post[sel] - lo, ex.weight_pA[sel] * 1e-3,
                                     ex.delay_ms[sel]])
            projections[f"{post_name}_{receptor}"] = sim.Projection(
                pre_pop, pops[post_name], sim.FromListConnector(conns, column_names=["weight", "delay"]),
                sim.StaticSynapse(), receptor_type=receptor, label=f"{post_name}_{receptor}")
    sources = []
    for i in range(len(ex.header["inputs"])):
        idx = np.flatnonzero(ex.input_channel[lo_n:hi_n] == i)
        if steps.size == 0 or idx.size == 0:
            sources.append(None)
            continue
        src = sim.StepCurrentSource(times=((steps + 1) * h).tolist(), amplitudes=(amps[:, i] * 1e-3).tolist())
        src.inject_into(pre_pop[idx])
        sources.append(src)
    noise_src = None
    sd = float(ex.header["noise"]["sd_pA"])
    if noise and sd > 0 and ex.noisy.any():
        noise_src = sim.NoisyCurrentSource(mean=0.0, stdev=sd * 1e-3, dt=float(ex.header["noise"]["dt_ms"]),
                                           start=0.0, stop=1e12)
        idx = np.flatnonzero(ex.noisy[lo_n:hi_n])
        noise_src.inject_into(pre_pop[idx])
        if ex.noisy[hi_n:].any():
            raise ValueError("export: noisy neurons must be in the group 'neurons'")
    for name, pop in pops.items():
        if pop is None:
            continue
        if record_v:
            pop.record("v")
        if record_spikes and name == "neurons":
            pop.record("spikes")
    return PyNNNetwork(sim, pops["neurons"], pops["monitors"], pops["readout"], projections,
                       sources, noise_src, ex)


class PyNNRun(NamedTuple):
    """Spikes (sender in the export's order, PyNN/NEST time) and V ``[steps, n]`` after each
    step (row t: V after our step t, PyNN time (t + 1) h); NaN where not recorded."""

    spike_senders: np.ndarray
    spike_times_ms: np.ndarray
    v_mV: np.ndarray | None


def read_pynn(pn: PyNNNetwork) -> PyNNRun:
    """The recorded spikes and V of a run of :func:`build_pynn`'s network, our indexing."""
    ex = pn.exported
    h = float(ex.header["h_ms"])
    bounds = {g["name"]: g["start"] for g in ex.header["groups"]}
    senders, times, v = [], [], None
    steps = int(round(pn.sim.get_current_time() / h))
    for name, pop in (("neurons", pn.neurons), ("monitors", pn.monitors), ("readout", pn.readout)):
        if pop is None:
            continue
        lo = bounds[name]
        block = pop.get_data().segments[0]
        for k, st in enumerate(block.spiketrains):
            t = np.asarray(st.magnitude, dtype=np.float64)
            senders.append(np.full(t.size, lo + int(st.annotations.get("source_index", k))))
            times.append(t)
        for sig in block.analogsignals:
            if sig.name != "v":
                continue
            if v is None:
                v = np.full((steps, ex.n), np.nan)
            arr = np.asarray(sig.magnitude, dtype=np.float64)  # row 0: the initial value
            idx = np.asarray(sig.array_annotations.get("channel_index", np.arange(arr.shape[1])))
            rows = min(steps, arr.shape[0] - 1)
            v[:rows, lo + idx] = arr[1: rows + 1]
    s = np.concatenate(senders) if senders else np.zeros(0, dtype=np.int64)
    t = np.concatenate(times) if times else np.zeros(0)
    order = np.lexsort((s, t))
    return PyNNRun(s[order].astype(np.int64), t[order], v)
