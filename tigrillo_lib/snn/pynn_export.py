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
PyNN and NEST are imported inside the functions that need them. The file's reader and the
builder (``save_exported``, ``load_exported``, ``check_exported``, ``build_pynn``,
``read_pynn``) live in :mod:`tigrillo_lib.snn.pynn_standalone`, which imports only numpy (and
PyNN when building): that one file, copied beside an export, builds it where this package is
not installed; this module re-exports them and adds the export itself.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from . import lif
from .pynn_standalone import (  # noqa: F401  (re-exported: the file and the builder)
    _ARRAYS,
    _PYNN_NAMES,
    FORMAT,
    FORMAT_VERSION,
    KINDS,
    PARAM_UNITS,
    PYNN_HINT,
    READOUT_V_INITS,
    Exported,
    PyNNNetwork,
    PyNNRun,
    build_pynn,
    check_exported,
    import_pynn_nest,
    load_exported,
    read_pynn,
    save_exported,
)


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
    for nest_name, field in lif.NEST_NAMES.items():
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
