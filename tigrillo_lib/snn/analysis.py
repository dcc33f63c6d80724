"""Measurements of the reservoir for notebook 03 (structure, population responses, noise,
the state it carries and its effective coupling).

Heavy runs go through ``cache.cached`` (keyed by config, seed and this module's ``VERSION``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import torch
from tqdm.auto import tqdm

from tigrillo_lib import snn
from tigrillo_lib.infra import cache
from tigrillo_lib.infra.cache import family

from .reservoir import Connectivity, Reservoir, ReservoirConfig, build_connectivity, positions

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


def _array_digest(a: np.ndarray) -> str:
    """A content hash of a float64 array (shape and values), for a cache key."""
    import hashlib

    a = np.ascontiguousarray(a, dtype=np.float64)
    return hashlib.sha256(repr(a.shape).encode() + a.tobytes()).hexdigest()[:20]


def _r2(y: np.ndarray, y_hat: np.ndarray) -> np.ndarray:
    """R^2 per column, 1 - SSE / SST about the column's own mean (NaN for a constant column)."""
    sst = ((y - y.mean(0)) ** 2).sum(0)
    sse = ((y - y_hat) ** 2).sum(0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(sst > 0, 1.0 - sse / sst, np.nan)


def ridge_r2(x: np.ndarray, y: np.ndarray, train: int, ridge: float = 1e-2) -> dict:
    """Fit ``y ~ x`` by ridge regression on the first ``train`` rows and score the rest.

    Features are standardised on the training rows (a constant column is dropped), an
    intercept is fitted unpenalised, and the penalty is ``ridge`` times the number of training
    rows (so it does not grow with the span). Returns the held-out and training R^2 per column
    of ``y`` and their means."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 2 or y.ndim != 2 or len(x) != len(y):
        raise ValueError(f"x, y = shapes {x.shape}, {y.shape}; allowed: [T, n] and [T, m]")
    if not (isinstance(train, int | np.integer) and 2 <= train <= len(x) - 2):
        raise ValueError(f"train = {train!r}; allowed: an integer in [2, T - 2] with T = {len(x)}")
    if not (math.isfinite(ridge) and ridge > 0):
        raise ValueError(f"ridge = {ridge!r}; allowed: a finite number > 0")
    mu, sd = x[:train].mean(0), x[:train].std(0)
    keep = sd > 1e-12
    z = (x[:, keep] - mu[keep]) / sd[keep]
    ym = y[:train].mean(0)
    a = z[:train]
    w = np.linalg.solve(a.T @ a + ridge * train * np.eye(a.shape[1]), a.T @ (y[:train] - ym))
    pred = z @ w + ym
    test_r2, train_r2 = _r2(y[train:], pred[train:]), _r2(y[:train], pred[:train])
    return {"test_r2": test_r2, "train_r2": train_r2, "test_r2_mean": float(np.nanmean(test_r2)),
            "train_r2_mean": float(np.nanmean(train_r2)), "n_features": int(keep.sum())}


def state_quality(cfg: ReservoirConfig, seed: int, sensor_values: np.ndarray,
                  targets: np.ndarray, *, train_frac: float = 0.6, warmup_steps: int = 50,
                  ridge: float = 1e-2) -> dict:
    """How much of the targets the reservoir's state carries, driven as the closed loop
    drives it (issue #42's state-quality analysis).

    ``sensor_values [T, n_sensors]``: the sensor values of each 20 ms loop step (say, of the
    body walking its target open loop), held as DC over the step's window, as the loop does;
    ``targets [T, n_out]``: what the readout of each step is taught (aligned by the caller).
    The network runs the T windows; its monitor V after each window is the state. Reported,
    after ``warmup_steps`` (monitors start 65 mV low and relax):

    - ``monitor``: held-out R^2 of a ridge read of the targets from the monitor state
      (:func:`ridge_r2`, trained on the first ``train_frac`` of the steps, scored on the rest);
    - ``sensors``: the same read from the sensor values themselves: a state that carries the
      targets no better than its input is no reservoir;
    - ``sensor_rate_r2``: per sensor population, R^2 of a linear fit of its rate in each window
      on its sensor value (how well the sensor populations reflect the sensor stream);
    - ``exc_rate_hz``, ``sensor_rate_hz``: mean rates.
    Cached (keyed on the config, the seed and the arrays' contents)."""
    sv = np.asarray(sensor_values, dtype=np.float64)
    tg = np.asarray(targets, dtype=np.float64)
    if sv.ndim != 2 or sv.shape[1] != cfg.n_sensors:
        raise ValueError(f"sensor_values shape = {sv.shape}; allowed: [T, n_sensors = {cfg.n_sensors}]")
    if tg.ndim != 2 or len(tg) != len(sv):
        raise ValueError(f"targets shape = {tg.shape}; allowed: [T = {len(sv)}, n_out]")
    if not (0.1 <= train_frac <= 0.9):
        raise ValueError(f"train_frac = {train_frac!r}; allowed: [0.1, 0.9]")
    if not (isinstance(warmup_steps, int) and 0 <= warmup_steps <= len(sv) - 10):
        raise ValueError(f"warmup_steps = {warmup_steps!r}; allowed: an integer in [0, T - 10], "
                         f"T = {len(sv)}")
    key = {"cfg": cfg, "seed": int(seed), "sensor_values": _array_digest(sv),
           "targets": _array_digest(tg), "train_frac": float(train_frac),
           "warmup_steps": warmup_steps, "ridge": float(ridge)}

    def compute():
        net = Reservoir.build(cfg, seed)
        P, S = cfg.n_populations, cfg.n_sensors
        win = round(20.0 / cfg.h_ms)
        st = net.initial_state()
        mons, counts = [], []
        for k in tqdm(range(len(sv)), desc="state quality", leave=False):
            st, mon, rec = net.run(st, torch.from_numpy(sv[k: k + 1]), None, win, record="counts",
                                   inplace=True)
            mons.append(mon[0].numpy().copy())
            counts.append(rec.counts[0].sum(0).numpy())
        x, c = np.asarray(mons)[warmup_steps:], np.asarray(counts, dtype=np.float64)[warmup_steps:]
        y, s = tg[warmup_steps:], sv[warmup_steps:]
        train = int(round(train_frac * len(x)))
        sensor_rate = c[:, 2 * P: 2 * P + S] / (cfg.neurons_per_input * 0.02)
        rate_r2 = [float(ridge_r2(s[:, i: i + 1], sensor_rate[:, i: i + 1], train, 1e-9)["train_r2"][0])
                   if s[:, i].std() > 0 else float("nan") for i in range(S)]
        return {"monitor": ridge_r2(x, y, train, ridge), "sensors": ridge_r2(s, y, train, ridge),
                "sensor_rate_r2": np.asarray(rate_r2),
                "exc_rate_hz": float(c[:, :P].sum(1).mean() / (P * cfg.n_exc * 0.02)),
                "sensor_rate_hz": float(sensor_rate.mean()), "n_steps": int(len(x)),
                "n_train": train}

    return cache.cached("snn_state_quality", key, compute, version=VERSION)


def effective_coupling(cfg: ReservoirConfig, seed: int, *, delta_pA: float = 100.0,
                       duration_ms: float = 2000.0, warmup_ms: float = 200.0) -> dict:
    """A linear-response estimate of the reservoir's population-rate coupling.

    ``K[i, j]`` is how many Hz population i's excitatory rate moves per Hz of population j's,
    through the inter-population synapses alone: ``g_i * n_ij * w_ij * tau_syn``, with
    ``n_ij`` the drawn synapses from j per excitatory neuron of i, ``w_ij`` their weight (pA),
    ``tau_syn`` the synaptic time constant of their sign (the charge a spike delivers is
    ``w tau_syn``, so a rate r acts as a mean current ``n w tau_syn r``) and ``g_i`` the rate
    gain (Hz per pA of mean current) of population i's excitatory neurons, measured at the
    network's operating point with the inter-population synapses cut (everything else,
    noise and intra-population synapses included, as configured): ``i_e`` of every spiking
    neuron moved by ``+-delta_pA`` with the same noise draws (the input populations' too: their
    zero-mean input weights spread the gains, they do not bias them). Returns ``K``'s spectral radius (``radius``;
    well below 1: little recurrence, so little memory), the gains and the rates. Sensor DC is
    0. Delays do not enter (a static estimate). Cached."""
    if not (math.isfinite(delta_pA) and delta_pA > 0):
        raise ValueError(f"delta_pA = {delta_pA!r}; allowed: a finite number > 0")
    if not (math.isfinite(duration_ms) and duration_ms >= 100.0):
        raise ValueError(f"duration_ms = {duration_ms!r}; allowed: >= 100 ms")
    key = {"cfg": cfg, "seed": int(seed), "delta_pA": float(delta_pA),
           "duration_ms": float(duration_ms), "warmup_ms": float(warmup_ms)}

    def compute():
        P, npp, ne = cfg.n_populations, cfg.neurons_per_population, cfg.n_exc
        rates = []
        for d in (-delta_pA, 0.0, delta_pA):
            neuron = dataclasses.replace(cfg.neuron, i_e_pA=cfg.neuron.i_e_pA + d)
            cut = dataclasses.replace(cfg, inter_weight_pA_per_unit=0.0, neuron=neuron)
            net = Reservoir.build(cut, seed)
            st = net.initial_state()
            st, _ = net.run(st, None, None, round(warmup_ms / cfg.h_ms), inplace=True)
            st, _, rec = net.run(st, None, None, round(duration_ms / cfg.h_ms), record="counts",
                                 inplace=True)
            rates.append(rec.counts[0, :, :P].sum(0).numpy() / (ne * duration_ms * 1e-3))
        gain = (rates[2] - rates[0]) / (2.0 * delta_pA)  # Hz per pA, per population
        conn = build_connectivity(cfg, seed)
        m = conn.kind == 2
        post_pop, pre_pop = conn.post[m] // npp, conn.pre[m] // npp
        w = conn.weight_pA[m]
        tau = np.where(w >= 0, cfg.neuron.tau_syn_ex_ms, cfg.neuron.tau_syn_in_ms) * 1e-3  # s
        drive = np.zeros((P, P))  # pA of mean current per Hz, per neuron of i, from j
        np.add.at(drive, (post_pop, pre_pop), w * tau / ne)
        k = gain[:, None] * drive
        radius = float(np.max(np.abs(np.linalg.eigvals(k)))) if P else 0.0
        return {"radius": radius, "K": k, "gain_hz_per_pA": gain, "rate_hz": rates[1],
                "mean_gain_hz_per_pA": float(gain.mean()), "mean_rate_hz": float(rates[1].mean())}

    return cache.cached("snn_effective_coupling", key, compute, version=VERSION)


def expected_inter_in_degree(cfg: ReservoirConfig) -> float:
    """The expected number of inter-population E->E synapses onto an excitatory neuron,
    averaged over the reservoir's populations: ``n_exc * sum_j p_max exp(-(D_ij / L)^2)`` over
    the other populations j (and i itself with ``self_connections``), ``L`` the config's
    ``inter_length_scale``. What a drawn network's mean in-degree (:func:`degrees`) is to be
    near."""
    pos = positions(cfg.n_populations)
    d2 = ((pos[:, None] - pos[None]) ** 2).sum(-1)
    p = cfg.p_inter_max * np.exp(-d2 / cfg.inter_length_scale ** 2)
    if not cfg.self_connections:
        np.fill_diagonal(p, 0.0)
    return float(p.sum(1).mean() * cfg.n_exc)
