"""A trained controller as a PyNN network (NEST 3.10 through PyNN 0.13), and as a file.

Two steps, so that the file needs nothing of this package::

    ex = export_controller("ctrl")            # a saved controller -> Exported (arrays + header)
    save_exported("ctrl_export.npz", ex)      # one file
    ex = load_exported("ctrl_export.npz")     # numpy only: no tigrillo_lib internals
    pn = build_pynn(ex, input_steps=[1], sensor_values=[[1.0, 2.0, 0.5, 1.5]])
    pn.sim.run(2000.0)
    run = read_pynn(pn)                       # spikes and V in this package's neuron order

**What the network is.** Neuron ``i`` of the export is neuron ``i`` of our ``Reservoir``
(the reservoir populations, the sensor, control and noise-input populations, the monitors;
``reservoir`` module doc), followed by ``n_out`` readout neurons. Every neuron is NEST's
``iaf_psc_exp`` (PyNN ``IF_curr_exp``, run with ``spike_precision="on_grid"``: PyNN's
default, ``"off_grid"``, would pick ``iaf_psc_exp_ps``) with its own parameters, NEST names
and units (:data:`PARAM_UNITS`); ``V_m`` is the initial potential. Every synapse of our
connectivity is one row of ``pre, post, weight_pA, delay_ms`` (a ``FromListConnector`` in
PyNN): a negative weight is inhibitory (``receptor_type="inhibitory"``; PyNN wants it
*negative* in nA for current-based cells, ``pyNN.standardmodels.base.check_weights``). The
readout neurons are the paper's: every excitatory neuron of population ``j`` feeds readout
neuron ``o`` with weight ``w_out[o, j] * monitor_weight_pA`` and the monitors' delay, and
they have the monitors' parameters (``Reservoir.simulate_readout``). Their initial ``V_m``
is ``w_out . V_m(monitors)`` (``readout_v_init="readout_potential"``, the default): a
monitor is linear (no threshold, E_L = 0, equal synaptic time constants), so the readout
neuron's V then *is* the trained readout ``w^T x`` of the monitor potentials at every step
(up to rounding); the monitor-based readout stays the reference. The loop's optional
monitor low-pass (``LoopConfig.monitor_filter_hz``) is not part of the network: a PyNN user
applies it to the monitors' V as :class:`tigrillo_lib.loop.ClosedLoop` does.

Inputs: the neurons of sensor population ``s`` get a DC of ``dc_pA_per_unit * value``
(header ``inputs``; ``input_channel`` names each neuron's channel, -1 for none). In PyNN one
``StepCurrentSource`` per channel (NEST ``step_current_generator``). Timing, in our steps
(module doc of ``lif``): a value "from step t" is our ``i_ext[t]`` (it acts on V from step
t + 1); that is the NEST amplitude time ``t h`` with delay h, and PyNN's time ``(t + 1) h``
(PyNN subtracts ``min_delay``). NEST's generators change one step ahead, so ``t >= 1``. Our
``Reservoir.run`` of one window of one step with zero input then the sensor values is
``input_steps=[1]``. Noise: a ``NoisyCurrentSource`` (NEST ``noise_generator``: every target
its own draw) of ``noise_sd_pA`` redrawn every ``noise_dt_ms`` on the neurons ``noisy``
marks (``Reservoir.noisy_index``); statistically ours, not our numbers.

**The file: one ``.npz`` holding the arrays and a JSON header (``header_json``).** Why:
one file to move about; the synapse list of the paper's network has ~10^6 rows, which JSON
would hold in ten times the space and read slowly; ``.npz`` is a zip of ``.npy`` files,
which numpy, Julia, MATLAB and C readers open, with no pickle (``allow_pickle=False``:
loading runs no code); the header is plain JSON inside it (``format``, ``format_version``,
units, resolution, groups, inputs, noise, the readout's meaning and where it came from), so
``json.loads(np.load(path)["header_json"][()])`` reads it without this package. A PyNN file
format (NeuroML, SONATA) would add a dependency and does not carry our inputs' meaning.

Errors: a controller file without its loop config, PyNN or NEST not installed (the extra
``pip install .[pynn]``), a file of another format or version, arrays of the wrong shapes.
PyNN, NEST and this package's internals are imported inside the functions that need them:
``load_exported``, ``build_pynn`` and ``read_pynn`` need only numpy (and PyNN).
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
#: Our ``LIFParams`` field of each NEST parameter.
_LIF_FIELDS = {"E_L": "e_l_mV", "V_th": "v_th_mV", "V_reset": "v_reset_mV", "C_m": "c_m_pF",
               "tau_m": "tau_m_ms", "t_ref": "t_ref_ms", "tau_syn_ex": "tau_syn_ex_ms",
               "tau_syn_in": "tau_syn_in_ms", "I_e": "i_e_pA", "V_m": "v_init_mV"}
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


# ------------------------------------------------------------------------------ export
def export_reservoir(net, w_out=None, b: int = 0, *, readout_v_init: str = "readout_potential",
                     source: dict[str, Any] | None = None) -> Exported:
    """Network ``b`` of ``net`` (a ``Reservoir``) and, if given, readout weights ``w_out``
    ``[P, n_out]`` (a saved readout's layout: populations x legs) as an :class:`Exported`."""
    from .reservoir import Reservoir

    if not isinstance(net, Reservoir):
        raise ValueError(f"net must be a Reservoir, got {type(net).__name__}")
    if not (isinstance(b, int) and 0 <= b < net.batch):
        raise ValueError(f"b = {b!r}; allowed: an integer in [0, {net.batch})")
    if readout_v_init not in READOUT_V_INITS:
        raise ValueError(f"readout_v_init = {readout_v_init!r}; allowed: {READOUT_V_INITS}")
    cfg, lay = net.config, net.layout
    P, npp, ne, h = cfg.n_populations, cfg.neurons_per_population, cfg.n_exc, cfg.h_ms
    if w_out is None:
        w = np.zeros((0, P))
    else:
        w = np.asarray(w_out.detach().cpu().numpy() if hasattr(w_out, "detach") else w_out,
                       dtype=np.float64)
        if w.ndim != 2 or w.shape[0] != P:
            raise ValueError(f"w_out has shape {w.shape}; allowed: [P={P}, n_out] "
                             "(populations x outputs, as a saved readout's learner)")
        if not np.isfinite(w).all():
            raise ValueError("w_out must be finite")
        w = w.T.copy()  # [n_out, P]
    n_out = w.shape[0]
    n = lay.n + n_out
    # per-neuron parameters: our per-type values (cfg.neuron may hold one value per type)
    ntype = net.ntype.numpy().astype(np.int64)
    nty = net.n_types
    neuron_a = cfg.neuron.arrays()
    mon_a = cfg.monitor.arrays()
    params = {}
    for nest_name, field in _LIF_FIELDS.items():
        per_type = np.empty(nty)
        per_type[: nty - 1] = np.broadcast_to(neuron_a[field], (nty - 1,)) if neuron_a[field].size == 1 \
            else neuron_a[field][: nty - 1]
        per_type[nty - 1] = mon_a[field][0]
        params[nest_name] = np.concatenate([per_type[ntype], np.full(n_out, mon_a[field][0])])
    if n_out:
        v0 = params["V_m"][lay.monitor_start: lay.n]
        if readout_v_init == "readout_potential":
            params["V_m"][lay.n:] = w @ v0
    c = net.connectivity[b]
    pre, post = [c.pre.astype(np.int64)], [c.post.astype(np.int64)]
    wt, dl = [c.weight_pA.astype(np.float64)], [c.delay_steps.astype(np.float64) * h]
    kind = [c.kind.astype(np.int8)]
    if n_out:
        o, j = np.nonzero(w)
        e = np.arange(ne)
        rp = (j[:, None] * npp + e[None, :]).ravel()
        ro = np.repeat(lay.n + o, ne)
        pre.append(rp)
        post.append(ro)
        wt.append(np.repeat(w[o, j] * cfg.monitor_weight_pA, ne))
        dl.append(np.full(rp.size, cfg.intra_delay))
        kind.append(np.full(rp.size, KINDS.index("readout"), dtype=np.int8))
    noisy = np.zeros(n, dtype=bool)
    noisy[net.noisy_index.numpy()] = True
    S, C = cfg.n_sensors, cfg.n_control
    channel = np.full(n, -1, dtype=np.int16)
    sel = (ntype >= 2) & (ntype < 2 + S + C)
    channel[: lay.n][sel] = ntype[sel] - 2
    groups = [{"name": "neurons", "kind": "reservoir_and_inputs", "start": 0, "stop": lay.monitor_start},
              {"name": "reservoir", "kind": "reservoir", "start": 0, "stop": lay.n_reservoir}]
    n_in = cfg.neurons_per_input
    for kind_name, start, count in (("sensor", lay.sensor_start, S), ("control", lay.control_start, C),
                                    ("noise_input", lay.noise_input_start, cfg.n_noise_inputs)):
        groups += [{"name": f"{kind_name}_{q}", "kind": kind_name, "start": start + q * n_in,
                    "stop": start + (q + 1) * n_in} for q in range(count)]
    groups += [{"name": "monitors", "kind": "monitor", "start": lay.monitor_start, "stop": lay.n},
               {"name": "readout", "kind": "readout", "start": lay.n, "stop": n}]
    inputs = ([{"channel": s, "name": f"sensor_{s}", "dc_pA_per_unit": cfg.sensor_dc_pA_per_unit}
               for s in range(S)]
              + [{"channel": S + q, "name": f"control_{q}", "dc_pA_per_unit": cfg.control_dc_pA_per_unit}
                 for q in range(C)])
    header = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "model": "iaf_psc_exp",
        "pynn_cell_type": "IF_curr_exp", "h_ms": h, "n_neurons": n,
        "units": {**PARAM_UNITS, "weight": "pA", "delay": "ms", "dc": "pA", "noise": "pA"},
        "kinds": list(KINDS), "groups": groups, "inputs": inputs,
        "populations": {"n_populations": P, "neurons_per_population": npp, "n_exc": ne,
                        "layout": "population i: neurons [i npp, (i + 1) npp), excitatory first"},
        "noise": {"sd_pA": float(cfg.noise_sd_pA), "dt_ms": float(cfg.noise_dt_ms)},
        "readout": {"n_out": n_out, "v_init": readout_v_init,
                    "meaning": "V of readout neuron o = sum_j w_out[o, j] V(monitor j)"},
        "timing": "a value from step t is i_ext[t] (acts on V from step t+1): NEST amplitude "
                  "time t*h with delay h, PyNN time (t+1)*h",
        "source": {"seed": int(net.seeds[b]), **(source or {})},
    }
    return Exported(header, params, np.concatenate(pre), np.concatenate(post), np.concatenate(wt),
                    np.concatenate(dl), np.concatenate(kind), noisy, channel, w)


def export_controller(readout_path: str | Path, seed: int | None = None, **kw) -> Exported:
    """A controller saved by ``experiments.save_controller``: its reservoir (rebuilt from the
    loop config and ``seed``, default the first it was trained with) and readout."""
    from .. import force
    from ..loop import LoopConfig
    from .reservoir import Reservoir

    readout = force.load_readout(readout_path)
    extra = readout.meta.get("extra") or {}
    if "loop_config" not in extra:
        raise ValueError(f"controller {readout_path} has no 'loop_config' in its extra: it was "
                         "not saved by experiments.save_controller, so its reservoir is unknown")
    cfg = LoopConfig.from_dict(extra["loop_config"])
    seeds = [int(s) for s in readout.meta["seeds"]]
    seed = seeds[0] if seed is None else seed
    if seed not in seeds:
        raise ValueError(f"seed = {seed!r}; allowed: the seeds the readout was trained with {seeds}")
    w = readout.w[seeds.index(seed)]
    if w.shape[0] != cfg.reservoir.n_populations:
        raise ValueError(f"controller {readout_path}: readout has {w.shape[0]} inputs; its loop "
                         f"config has {cfg.reservoir.n_populations} populations")
    net = Reservoir.build(cfg.reservoir, seed)
    src = {"controller": str(readout_path), "gait": extra.get("gait"),
           "monitor_filter_hz": cfg.monitor_filter_hz,
           "monitor_filter_order": cfg.monitor_filter_order}
    return export_reservoir(net, w, 0, source=src, **kw)


# ------------------------------------------------------------------------------ the file
_ARRAYS = ("pre", "post", "weight_pA", "delay_ms", "kind", "noisy", "input_channel", "w_out")


def save_exported(path: str | Path, ex: Exported) -> Path:
    """Write ``ex`` as one ``.npz`` (module doc); returns the path (``.npz`` added)."""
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
