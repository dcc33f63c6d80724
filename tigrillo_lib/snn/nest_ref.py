"""The same reservoir built in NEST 3.10 from *our* connectivity, for equivalence and speed.

``simulate_nest(net, b, sensor_values, t_on_ms, sim_ms)`` builds network ``b`` of ``net``
(every synapse with its weight and delay, our neuron parameters), switches the sensor/control
DC on at ``t_on_ms`` with step_current_generators (delay h; neuron types without DC, such
as the noise-input populations, get none), optionally feeds the config's noise through
noise_generators (to ``net.noisy_index``: the neurons ``noise_on`` names, which always
include the sensor, control and noise-input populations, never the monitors), simulates ``sim_ms`` and returns spikes (NEST times) and,
if asked, V of every neuron at every step. Matching run on our side: ``run`` one window of
``t_on_ms / h`` steps with zero input, then the rest with the sensor values (module doc of
``lif`` gives the timing mapping).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from . import lif


class NestRun(NamedTuple):
    spike_senders: np.ndarray  # neuron index (ours, 0-based)
    spike_times_ms: np.ndarray
    v_mV: np.ndarray | None  # [steps, n] V after each step (time (t+1) h)
    wall_s: float  # wall time of nest.Simulate
    cpu_s: float = float("nan")  # process CPU time of nest.Simulate (all its threads)


def _params(p, idx):
    a = p.arrays()
    k = 0 if a["c_m_pF"].shape[0] == 1 else idx
    return {nest_name: float(a[field][k]) for nest_name, field in lif.NEST_NAMES.items()}


def simulate_nest(net, b: int = 0, sensor_values=None, control_values=None, *, t_on_ms: float | None = None,
                  sim_ms: float = 200.0, noise: bool = False, record_v: bool = False,
                  threads: int = 1, seed: int = 1) -> NestRun:
    """Build network ``b`` of ``net`` (a ``Reservoir``) in NEST and simulate it (see module doc)."""
    import nest

    cfg, lay = net.config, net.layout
    h = cfg.h_ms
    t_on = h if t_on_ms is None else float(t_on_ms)
    nest.set_verbosity("M_ERROR")
    nest.ResetKernel()
    nest.SetKernelStatus({"resolution": h, "local_num_threads": int(threads), "rng_seed": int(seed),
                          "print_time": False})
    neurons = nest.Create("iaf_psc_exp", lay.monitor_start, params=_params(cfg.neuron, 0))
    monitors = nest.Create("iaf_psc_exp", cfg.n_populations, params=_params(cfg.monitor, 0))
    allp = neurons + monitors
    ids = np.asarray(allp.tolist())
    c = net.connectivity[b]
    nest.Connect(ids[c.pre].tolist(), ids[c.post].tolist(), "one_to_one",
                 {"synapse_model": "static_synapse", "weight": c.weight_pA,
                  "delay": c.delay_steps * h})
    dc = net.dc_table(
        None if sensor_values is None else np.asarray(sensor_values, dtype=float)[None].repeat(net.batch, 0),
        None if control_values is None else np.asarray(control_values, dtype=float)[None].repeat(net.batch, 0),
    )[b].double().numpy()
    ntype = net.ntype.numpy()
    for ty in np.unique(ntype):
        if dc[ty] == 0.0:
            continue
        g = nest.Create("step_current_generator",
                        params={"amplitude_times": [t_on], "amplitude_values": [float(dc[ty])]})
        nest.Connect(g, ids[ntype == ty].tolist(), syn_spec={"delay": h})
    if noise and cfg.noise_sd_pA > 0:
        noisy = net.noisy_index.numpy()
        g = nest.Create("noise_generator", params={"mean": 0.0, "std": cfg.noise_sd_pA, "dt": cfg.noise_dt_ms})
        nest.Connect(g, ids[noisy].tolist(), syn_spec={"delay": h})
    sr = nest.Create("spike_recorder")
    nest.Connect(neurons, sr)
    mm = None
    if record_v:
        mm = nest.Create("multimeter", params={"record_from": ["V_m"], "interval": h})
        nest.Connect(mm, allp)
    c0, t0 = time.process_time(), time.perf_counter()
    nest.Simulate(sim_ms)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    ev = sr.get("events")
    first = int(ids[0])
    senders = np.asarray(ev["senders"], dtype=np.int64) - first
    times = np.asarray(ev["times"], dtype=np.float64)
    v = None
    if mm is not None:
        e = mm.get("events")
        steps = int(round(sim_ms / h))
        v = np.full((steps, lay.n), np.nan)
        ti = np.rint(np.asarray(e["times"]) / h).astype(np.int64) - 1
        v[ti, np.asarray(e["senders"], dtype=np.int64) - first] = e["V_m"]
    return NestRun(senders, times, v, wall, cpu)
