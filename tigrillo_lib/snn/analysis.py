"""Measurements of the reservoir for notebook 03 (structure, population responses, noise).

Heavy runs go through ``cache.cached`` (keyed by config, seed and this module's ``VERSION``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from tqdm.auto import tqdm

from tigrillo_lib import snn
from tigrillo_lib.infra import cache
from tigrillo_lib.infra.cache import family

from .reservoir import Connectivity, Reservoir, ReservoirConfig, positions

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("snn_analysis", 1, snn.VERSION)


def connection_probability_by_distance(conn: Connectivity, cfg: ReservoirConfig) -> dict:
    """Empirical inter-population E->E probability per squared grid distance vs
    p_inter_max exp(-(D / inter_length_scale)^2) (0.3 exp(-D^2) by default)."""
    P, npp, ne = cfg.n_populations, cfg.neurons_per_population, cfg.n_exc
    pos = positions(P)
    d2 = np.rint(((pos[:, None] - pos[None]) ** 2).sum(-1)).astype(int)
    m = conn.kind == 2
    pair_d2 = d2[conn.post[m] // npp, conn.pre[m] // npp]
    out = {"d2": [], "distance": [], "p_empirical": [], "p_expected": [], "n_synapses": [], "n_trials": []}
    for dd in range(1, int(d2.max()) + 1):
        n_pairs = int(((d2 == dd) & ~np.eye(P, dtype=bool)).sum())
        if n_pairs == 0:
            continue
        trials = n_pairs * ne * ne
        k = int((pair_d2 == dd).sum())
        out["d2"].append(dd)
        out["distance"].append(float(np.sqrt(dd)))
        out["p_empirical"].append(k / trials)
        out["p_expected"].append(cfg.p_inter_max * float(np.exp(-dd / cfg.inter_length_scale**2)))
        out["n_synapses"].append(k)
        out["n_trials"].append(trials)
    return {k: np.asarray(v) for k, v in out.items()}


def degrees(conn: Connectivity, cfg: ReservoirConfig) -> dict:
    """In- and out-degree of the reservoir's excitatory neurons, per synapse kind."""
    n_res = cfg.n_populations * cfg.neurons_per_population
    exc = np.flatnonzero((np.arange(n_res) % cfg.neurons_per_population) < cfg.n_exc)
    out = {}
    for k, name in enumerate(conn.KINDS):
        m = conn.kind == k
        out[f"in_{name}"] = np.bincount(conn.post[m], minlength=n_res)[:n_res]
        out[f"out_{name}"] = np.bincount(conn.pre[m], minlength=n_res)[:n_res]
    out["exc"] = exc
    return out


def rate_curve(cfg: ReservoirConfig, seed: int, sensor_values, duration_ms: float = 1000.0,
               warmup_ms: float = 200.0) -> dict:
    """Steady responses to a held sensor value (the same on all sensors), one network.

    The values run as a batch of copies of the same network (seeds all equal, so the same
    noise too). Returns per value: the sensor DC (pA), the mean rate of the sensor
    populations, of the reservoir's excitatory and inhibitory neurons (Hz), and the mean and
    SD over time of the monitor potentials (mV).
    """
    values = [float(v) for v in sensor_values]
    key = {"cfg": cfg, "seed": seed, "values": values, "duration_ms": duration_ms, "warmup_ms": warmup_ms}

    def compute():
        net = Reservoir.build(cfg, [seed] * len(values))
        B, P, S = len(values), cfg.n_populations, cfg.n_sensors
        sv = torch.tensor(values, dtype=torch.float64)[:, None].expand(B, S)
        win = round(20.0 / cfg.h_ms)
        st = net.initial_state()
        st, _ = net.run(st, sv, None, round(warmup_ms / cfg.h_ms))
        counts = torch.zeros(B, net.n_groups, dtype=torch.int64)
        mons = []
        n_win = max(1, round(duration_ms / 20.0))
        for _ in tqdm(range(n_win), desc="rate curve", leave=False):
            st, mon, rec = net.run(st, sv, None, win, record="counts")
            counts += rec.counts.sum(1)
            mons.append(mon)
        mons = torch.stack(mons, 1)  # [B, windows, P]
        T = n_win * 0.02
        c = counts.double()
        return {
            "sensor_value": np.asarray(values),
            "dc_pA": np.asarray(values) * cfg.sensor_dc_pA_per_unit,
            "sensor_rate_hz": (c[:, 2 * P: 2 * P + S].sum(1) / (S * cfg.neurons_per_input * T)).numpy(),
            "exc_rate_hz": (c[:, :P].sum(1) / (P * cfg.n_exc * T)).numpy(),
            "inh_rate_hz": (c[:, P: 2 * P].sum(1) / (P * max(cfg.n_inh, 1) * T)).numpy(),
            "monitor_mean_mV": mons.mean((1, 2)).numpy(),
            "monitor_sd_mV": mons.std(1).mean(1).numpy(),
        }

    return cache.cached("snn_rate_curve", key, compute, version=VERSION)


def example_run(cfg: ReservoirConfig, seed: int, duration_ms: float = 2000.0, record_ms: float = 1000.0,
                freq_hz: float = 1.44, amplitude: float = 1.0, offset: float = 0.5) -> dict:
    """The reservoir driven by sinusoidal sensor values (four phases, like a gait), as the
    closed loop does it (20 ms windows, DC held per window). Returns the sensor values, the
    monitor V every 20 ms, and for the last ``record_ms`` the spikes (step, neuron) and the
    monitor V every step."""
    key = {"cfg": cfg, "seed": seed, "duration_ms": duration_ms, "record_ms": record_ms,
           "freq_hz": freq_hz, "amplitude": amplitude, "offset": offset}

    def compute():
        net = Reservoir.build(cfg, seed)
        win = round(20.0 / cfg.h_ms)
        n_win = round(duration_ms / 20.0)
        n_rec = round(record_ms / 20.0)
        phases = np.array([0.0, np.pi, 1.5 * np.pi, 0.5 * np.pi])[: cfg.n_sensors]
        st = net.initial_state()
        sens, mons, spikes, vtrace = [], [], [], []
        for w in tqdm(range(n_win), desc="example run", leave=False):
            t_s = w * 0.02
            sv = offset + amplitude * np.sin(2 * np.pi * freq_hz * t_s + phases)
            full = w >= n_win - n_rec
            out = net.run(st, torch.tensor(sv)[None], None, win, record="full" if full else False)
            st, mon = out[0], out[1]
            sens.append(sv)
            mons.append(mon[0].numpy())
            if full:
                rec = out[2]
                tt, ii = np.nonzero(rec.spikes[0].numpy())
                spikes.append(np.stack([tt + st.t_step - win, ii], 1))
                vtrace.append(rec.v_mV[0, :, net.layout.monitor_start:].numpy())
        lay = net.layout
        return {
            "t_window_ms": (np.arange(n_win) + 1) * 20.0,
            "sensor_values": np.asarray(sens),
            "monitor_mV": np.asarray(mons),
            "spikes_step_neuron": np.concatenate(spikes),
            "monitor_trace_mV": np.concatenate(vtrace),
            "trace_t0_step": (n_win - n_rec) * win,
            "layout": dataclasses.asdict(cfg) | {"n": lay.n, "sensor_start": lay.sensor_start,
                                                  "monitor_start": lay.monitor_start},
        }

    return cache.cached("snn_example_run", key, compute, version=VERSION)
