"""Equivalence with NEST 3.10 (the simulator the authors used): ``pytest -m nest``.

Deterministic inputs (spike_generator trains with weights, step currents, I_e; no noise):
same spike steps and V within 1e-9 mV, for single neurons and a small reservoir built in NEST
from our connectivity. With noise: population rates and ISI CVs agree within sampling error.
"""

import math

import numpy as np
import pytest
import torch

nest = pytest.importorskip("nest")

from tigrillo_lib.snn import LIFParams, Reservoir, ReservoirConfig, simulate_neurons  # noqa: E402
from tigrillo_lib.snn.nest_ref import simulate_nest  # noqa: E402

pytestmark = pytest.mark.nest


def _nest_single(params_list, spikes, currents, h, sim_ms):
    nest.set_verbosity("M_ERROR")
    nest.ResetKernel()
    nest.resolution = h
    out_v, out_s = [], []
    nodes = []
    for k, p in enumerate(params_list):
        n = nest.Create("iaf_psc_exp", params=p)
        st, sw = spikes[k]
        if len(st):
            sg = nest.Create("spike_generator", params={"spike_times": st, "spike_weights": sw})
            nest.Connect(sg, n, syn_spec={"delay": h})
        ct, ca = currents[k]
        if len(ct):
            g = nest.Create("step_current_generator", params={"amplitude_times": ct, "amplitude_values": ca})
            nest.Connect(g, n, syn_spec={"delay": h})
        mm = nest.Create("multimeter", params={"record_from": ["V_m"], "interval": h})
        nest.Connect(mm, n)
        sr = nest.Create("spike_recorder")
        nest.Connect(n, sr)
        nodes.append((mm, sr))
    nest.Simulate(sim_ms)
    for mm, sr in nodes:
        e = mm.get("events")
        out_v.append((np.asarray(e["times"]), np.asarray(e["V_m"])))
        out_s.append(np.asarray(sr.get("events")["times"]))
    return out_v, out_s


@pytest.mark.parametrize("h", [1.0, 0.1])
def test_single_neurons_equal_nest(h):
    rng = np.random.default_rng(42)
    sim_ms = 300.0
    steps = int(round(sim_ms / h))
    cases = [
        dict(),
        dict(tau_syn_in_ms=3.0, i_e_pA=60.0),
        dict(tau_syn_ex_ms=30.0, tau_syn_in_ms=30.0, t_ref_ms=5.0),  # tau_syn == tau_m: singular
        dict(e_l_mV=-70.0, v_th_mV=-55.0, v_reset_mV=-70.0, c_m_pF=250.0, tau_m_ms=10.0,
             tau_syn_ex_ms=2.0, tau_syn_in_ms=2.0, i_e_pA=200.0, v_init_mV=-60.0),
    ]
    p_nest, spikes, currents = [], [], []
    w_ex = np.zeros((steps, len(cases)))
    w_in = np.zeros((steps, len(cases)))
    i_ext = np.zeros((steps, len(cases)))
    for k, c in enumerate(cases):
        lp = LIFParams(**c)
        a = {f: float(np.asarray(getattr(lp, f))) for f in ("e_l_mV", "v_th_mV", "v_reset_mV", "c_m_pF",
             "tau_m_ms", "tau_syn_ex_ms", "tau_syn_in_ms", "t_ref_ms", "i_e_pA", "v_init_mV")}
        p_nest.append(dict(E_L=a["e_l_mV"], V_th=a["v_th_mV"], V_reset=a["v_reset_mV"], C_m=a["c_m_pF"],
                           tau_m=a["tau_m_ms"], tau_syn_ex=a["tau_syn_ex_ms"], tau_syn_in=a["tau_syn_in_ms"],
                           t_ref=a["t_ref_ms"], I_e=a["i_e_pA"], V_m=a["v_init_mV"]))
        st = np.sort(rng.choice(np.arange(1, steps - 2), 60, replace=False))
        sw = rng.normal(0, 600, 60)
        spikes.append((st * h, sw))
        for s, w in zip(st, sw, strict=True):
            (w_ex if w >= 0 else w_in)[s, k] += w
        ct = np.arange(int(round(5 / h)), steps, int(round(13 / h)))
        ca = rng.normal(150, 200, len(ct))
        currents.append((ct * h, ca))
        for t, amp in zip(ct, ca, strict=True):
            i_ext[t:, k] = amp
    stacked = LIFParams(**{f: np.array([float(np.asarray(getattr(LIFParams(**c), f))) for c in cases])
                           for f in LIFParams.__dataclass_fields__})
    mine = simulate_neurons(stacked, i_ext, w_ex, w_in, h_ms=h)
    nv, ns = _nest_single(p_nest, spikes, currents, h, sim_ms)
    total = 0
    for k in range(len(cases)):
        times, vm = nv[k]
        idx = np.rint(times / h).astype(int) - 1
        assert len(idx) >= steps - 1
        np.testing.assert_allclose(mine.v_mV[idx, k].numpy(), vm, rtol=0, atol=1e-9)
        np.testing.assert_allclose(mine.spike_times_ms(h)[k], ns[k], rtol=0, atol=1e-9)
        total += len(ns[k])
    assert total > 20  # the comparison includes spikes and refractoriness


def _ours(net, sv, sim_ms):
    h = net.config.h_ms
    steps = int(round(sim_ms / h))
    st = net.initial_state()
    st, _, r1 = net.run(st, np.zeros((1, net.config.n_sensors)), None, 1, record="full")
    st, _, r2 = net.run(st, np.asarray(sv)[None], None, steps - 1, record="full")
    v = torch.cat([r1.v_mV, r2.v_mV], 1)[0].numpy()
    spk = torch.cat([r1.spikes, r2.spikes], 1)[0].numpy()
    return v, spk


@pytest.mark.parametrize(
    "h,delay",
    [(1.0, 100.0), (0.1, 100.0), (1.0, (1.0, 10.0)), (0.1, (1.0, 10.0))],
)
def test_small_network_equals_nest(h, delay):
    cfg = ReservoirConfig(n_populations=18, h_ms=h, noise_sd_pA=0.0, inter_delay_ms=delay)
    net = Reservoir.build(cfg, 3)
    sv = np.array([12.0, 9.0, 15.0, 10.0])  # sensor DC 480, 360, 600, 400 pA from t = h
    sim_ms = 250.0
    v, spk = _ours(net, sv, sim_ms)
    ref = simulate_nest(net, 0, sv, sim_ms=sim_ms, record_v=True)
    tt, ii = np.nonzero(spk)
    mine = sorted(zip(ii.tolist(), np.round((tt + 1) * h, 6).tolist(), strict=True))
    theirs = sorted(zip(ref.spike_senders.tolist(), np.round(ref.spike_times_ms, 6).tolist(), strict=True))
    assert len(mine) > 1000
    P = cfg.n_populations
    res = ii < net.layout.n_reservoir
    assert len(np.unique(ii[res] // 40)) >= P // 3  # activity reached the reservoir
    if delay == 100.0:  # spikes emitted before 150 ms have crossed populations by 250 ms
        assert (tt[res] * h < 150.0).sum() > 100
    assert mine == theirs
    rec = ~np.isnan(ref.v_mV).all(1)
    assert rec.sum() >= len(rec) - 1
    np.testing.assert_allclose(v[rec], ref.v_mV[rec], rtol=0, atol=1e-9)


def _rates_cvs(senders, times, n_pops, npp, ne, t0, t1):
    rates = np.zeros((2, n_pops))
    cvs = [[[] for _ in range(n_pops)] for _ in range(2)]
    per_neuron = np.zeros(n_pops * npp)
    for i in range(n_pops * npp):
        t = np.sort(times[(senders == i) & (times >= t0) & (times < t1)])
        per_neuron[i] = len(t) / (t1 - t0) * 1000.0
        if len(t) >= 4:
            isi = np.diff(t)
            cvs[int(i % npp >= ne)][i // npp].append(isi.std() / isi.mean())
    pr = per_neuron.reshape(n_pops, npp)
    rates[0], rates[1] = pr[:, :ne].mean(1), pr[:, ne:].mean(1)
    return rates, cvs, pr


def _noisy_runs(cfg):
    """Network seed 8 of ``cfg`` with noise, 2 s with the sensors held at (1, 2, 0.5, 1.5)
    from the second step, ours and NEST's (noise seed 5): the net, our spikes (neuron, time
    in NEST's convention), NEST's run, the span and the start of the measured part (ms)."""
    net = Reservoir.build(cfg, 8)
    h = cfg.h_ms
    sv = np.array([1.0, 2.0, 0.5, 1.5])
    sim_ms, t0 = 2000.0, 500.0
    st = net.initial_state()
    st, _ = net.run(st, np.zeros((1, 4)), None, 1)
    _, _, rec = net.run(st, sv[None], None, int(sim_ms / h) - 1, record="full")
    tt, ii = np.nonzero(rec.spikes[0].numpy())
    ours_t = (tt + 2) * h  # the first window had one step
    ref = simulate_nest(net, 0, sv, sim_ms=sim_ms, noise=True, seed=5)
    return net, ii, ours_t, ref, sim_ms, t0


def _assert_rates_agree(r1, n1, r2, n2, ne, npp):
    """Per population and type (E, I), ours against NEST's mean rate within 4.5 standard
    errors (from the neuron-to-neuron spread in both runs), the network mean within 4."""
    for kind, sl in ((0, slice(0, ne)), (1, slice(ne, npp))):
        k = sl.stop - sl.start
        se = np.sqrt(n1[:, sl].var(1, ddof=1) / k + n2[:, sl].var(1, ddof=1) / k) + 1e-9
        z = (r1[kind] - r2[kind]) / se
        assert np.all(np.abs(z) < 4.5), (kind, z)
        a, b = n1[:, sl].ravel(), n2[:, sl].ravel()
        z_all = (a.mean() - b.mean()) / math.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
        assert abs(z_all) < 4.0, (kind, z_all)


def test_noise_statistics_match_nest():
    """Rates and CVs of a noise-driven 27-population network, ours vs NEST (different noise
    realisations of the same spec and connectivity). Statistic: per population and type, the
    mean rate over 1.5 s (after 0.5 s) of its neurons; the difference must lie within 4.5
    standard errors (from the neuron-to-neuron spread in both runs) for every population,
    and the network means (rate and CV) within 4 standard errors."""
    cfg = ReservoirConfig(n_populations=27)
    net, ii, ours_t, ref, sim_ms, t0 = _noisy_runs(cfg)
    P, npp, ne = cfg.n_populations, cfg.neurons_per_population, cfg.n_exc
    r1, c1, n1 = _rates_cvs(ii, ours_t, P, npp, ne, t0, sim_ms)
    r2, c2, n2 = _rates_cvs(ref.spike_senders, ref.spike_times_ms, P, npp, ne, t0, sim_ms)
    assert r1.mean() > 5.0 and r2.mean() > 5.0  # the noise drives the network
    _assert_rates_agree(r1, n1, r2, n2, ne, npp)
    for kind in (0, 1):
        ca = np.concatenate([np.asarray(x) for x in c1[kind]])
        cb = np.concatenate([np.asarray(x) for x in c2[kind]])
        z_cv = (ca.mean() - cb.mean()) / math.sqrt(ca.var(ddof=1) / ca.size + cb.var(ddof=1) / cb.size)
        assert abs(z_cv) < 4.0, (kind, ca.mean(), cb.mean(), z_cv)


def _code_small(**kw):
    """The reservoir of the authors' script (SPEC §3b, the ``code`` preset) at 27 populations."""
    from tigrillo_lib import experiments

    return experiments.reservoir_preset("code", n_populations=27, **kw)


def test_code_network_equals_nest():
    """E->E with self-synapses, per-pair delays, length scale 6.15, a noise-input population
    (silent without noise: no DC), monitors with tau_m 80 ms; noise off: the same spike steps
    and V within 1e-9 mV."""
    cfg = _code_small(noise_sd_pA=0.0)
    net = Reservoir.build(cfg, 3)
    c = net.connectivity[0]
    assert (c.kind == 6).sum() > 10000 and (c.kind == 7).sum() > 1000 and (c.pre[c.kind == 6] == c.post[c.kind == 6]).any()
    sv = np.array([12.0, 9.0, 15.0, 10.0])
    sim_ms = 250.0
    v, spk = _ours(net, sv, sim_ms)
    ref = simulate_nest(net, 0, sv, sim_ms=sim_ms, record_v=True)
    tt, ii = np.nonzero(spk)
    mine = sorted(zip(ii.tolist(), np.round((tt + 1) * cfg.h_ms, 6).tolist(), strict=True))
    theirs = sorted(zip(ref.spike_senders.tolist(), np.round(ref.spike_times_ms, 6).tolist(), strict=True))
    res = ii < net.layout.n_reservoir
    assert res.sum() > 1000 and len(np.unique(ii[res] // 40)) >= 20
    lay = net.layout
    assert not ((ii >= lay.noise_input_start) & (ii < lay.monitor_start)).any()  # no DC into them
    assert mine == theirs
    rec = ~np.isnan(ref.v_mV).all(1)
    assert rec.sum() >= len(rec) - 1
    np.testing.assert_allclose(v[rec], ref.v_mV[rec], rtol=0, atol=1e-9)


def test_code_network_noise_statistics_match_nest():
    """With noise (on the excitatory, sensor and noise-input neurons): rates per population
    (reservoir E and I, the input populations) within sampling error of NEST's, as in
    test_noise_statistics_match_nest."""
    cfg = _code_small()
    net, ii, ours_t, ref, sim_ms, t0 = _noisy_runs(cfg)
    P, npp, ne = cfg.n_populations, cfg.neurons_per_population, cfg.n_exc
    r1, _, n1 = _rates_cvs(ii, ours_t, P, npp, ne, t0, sim_ms)
    r2, _, n2 = _rates_cvs(ref.spike_senders, ref.spike_times_ms, P, npp, ne, t0, sim_ms)
    assert r1[0].mean() > 5.0 and r2[0].mean() > 5.0
    _assert_rates_agree(r1, n1, r2, n2, ne, npp)
    # the input populations (4 sensors, 1 noise input): mean rate per population
    lay = net.layout
    n_in = cfg.neurons_per_input
    for q in range(5):
        lo = lay.sensor_start + q * n_in
        rates = []
        for sen, tim in ((ii, ours_t), (ref.spike_senders, ref.spike_times_ms)):
            sel = (sen >= lo) & (sen < lo + n_in) & (tim >= t0) & (tim < sim_ms)
            rates.append(np.bincount(sen[sel] - lo, minlength=n_in) / (sim_ms - t0) * 1000.0)
        a, b = rates
        assert a.mean() > 1.0 and b.mean() > 1.0  # the noise input fires from noise alone
        z = (a.mean() - b.mean()) / math.sqrt(a.var(ddof=1) / n_in + b.var(ddof=1) / n_in + 1e-12)
        assert abs(z) < 4.5, (q, a.mean(), b.mean(), z)
