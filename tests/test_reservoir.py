"""The population reservoir: structure, determinism, C++ == torch, batching, readout, validation."""

import math
import os

import numpy as np
import pytest
import torch

from tigrillo_lib.snn import noise
from tigrillo_lib.snn.reservoir import (
    Reservoir,
    ReservoirConfig,
    _compact_synapses,
    bernoulli_positions,
    build_connectivity,
    layout,
    load_kernel,
    positions,
)

SMALL = dict(n_populations=18, inter_delay_ms=5.0)


@pytest.fixture(scope="module")
def kernel():
    ext = load_kernel()
    if ext is None:
        pytest.skip("C++ kernel did not compile; only the torch path is available")
    return ext


def _run(net, steps, sv=None, backend="auto", record="full", state=None):
    st = net.initial_state() if state is None else state
    if sv is None:
        sv = torch.full((net.batch, net.config.n_sensors), 3.0)
    return net.run(st, sv, None, steps, record=record, backend=backend)


def test_positions_grid():
    p = positions(20)
    assert p[0].tolist() == [0, 0, 0] and p[4].tolist() == [1, 1, 0]
    assert p[9].tolist() == [0, 0, 1] and p[19].tolist() == [1, 0, 2]


def test_structure_follows_the_spec():
    cfg = ReservoirConfig(n_populations=27)
    c = build_connectivity(cfg, 0)
    lay = layout(cfg)
    assert cfg.n_exc == 32 and cfg.n_inh == 8
    P, npp, ne = 27, 40, 32
    # population weight matrix: spectral radius 1.15, no diagonal
    assert np.max(np.abs(np.linalg.eigvals(c.w_res))) == pytest.approx(1.15, rel=1e-9)
    assert np.all(np.diag(c.w_res) == 0)
    kinds = dict(enumerate(c.KINDS))
    by = {kinds[k]: c.kind == k for k in range(6)}
    # intra E->I / I->E: inside one population, +-1 nA, one step, p 0.1
    for name, w, n_trials in (("exc_to_inh", 1000.0, P * ne * 8), ("inh_to_exc", -1000.0, P * 8 * ne)):
        m = by[name]
        assert np.all(c.pre[m] // npp == c.post[m] // npp)
        assert np.all(c.weight_pA[m] == w) and np.all(c.delay_steps[m] == 1)
        k = m.sum()
        assert abs(k - 0.1 * n_trials) < 5 * math.sqrt(n_trials * 0.09)
    ee = by["exc_to_inh"]
    assert np.all(c.pre[ee] % npp < ne) and np.all(c.post[ee] % npp >= ne)
    # inter E->E: excitatory only, shared pair weight, 100 ms, p = 0.3 exp(-D^2)
    m = by["inter"]
    pi, pj = c.post[m] // npp, c.pre[m] // npp
    assert np.all(c.pre[m] % npp < ne) and np.all(c.post[m] % npp < ne) and np.all(pi != pj)
    np.testing.assert_array_equal(c.weight_pA[m], 1000.0 * c.w_res[pi, pj])
    assert np.all(c.delay_steps[m] == 100)
    pos = positions(P)
    d2 = np.rint(((pos[pi] - pos[pj]) ** 2).sum(1))
    for dd in (1, 2, 3):
        n_pairs = sum(1 for i in range(P) for j in range(P) if i != j and round(((pos[i] - pos[j]) ** 2).sum()) == dd)
        trials = n_pairs * ne * ne
        p = 0.3 * math.exp(-dd)
        assert abs((d2 == dd).sum() - p * trials) < 5 * math.sqrt(trials * p * (1 - p))
    # sensors: excitatory reservoir targets only, shared weight per (population, sensor)
    m = by["sensor"]
    s = (c.pre[m] - lay.sensor_start) // 32
    assert np.all(c.post[m] < lay.n_reservoir) and np.all(c.post[m] % npp < ne)
    np.testing.assert_array_equal(c.weight_pA[m], 1000.0 * c.w_in[c.post[m] // npp, s])
    # monitors: every excitatory neuron of its population, 1 nA
    m = by["monitor"]
    assert m.sum() == P * ne
    np.testing.assert_array_equal(c.post[m] - lay.monitor_start, c.pre[m] // npp)
    assert np.all(c.weight_pA[m] == 1000.0)


def test_uniform_delay_variant_and_resolution():
    cfg = ReservoirConfig(n_populations=18, inter_delay_ms=(1.0, 10.0), h_ms=0.1)
    c = build_connectivity(cfg, 1)
    d = c.delay_steps[c.kind == 2]
    assert d.min() >= 10 and d.max() <= 100 and len(np.unique(d)) > 50
    assert np.all(c.delay_steps[c.kind == 0] == 1)  # one resolution step


def test_bernoulli_positions_statistics():
    rng = np.random.default_rng(0)
    x = bernoulli_positions(rng, 10**6, 0.01)
    assert np.all(np.diff(x) > 0) and x.max() < 10**6
    assert abs(len(x) - 10**4) < 5 * 100
    assert bernoulli_positions(rng, 10, 0.0).size == 0 and bernoulli_positions(rng, 7, 1.0).size == 7


def test_same_seed_same_network_other_seed_other():
    cfg = ReservoirConfig(**SMALL)
    a, b, c = build_connectivity(cfg, 5), build_connectivity(cfg, 5), build_connectivity(cfg, 6)
    assert np.array_equal(a.pre, b.pre) and np.array_equal(a.weight_pA, b.weight_pA)
    assert not (len(a.pre) == len(c.pre) and np.array_equal(a.pre, c.pre))


def test_noise_torch_equals_reference_and_is_gaussian():
    key = noise.stream_key(7, 1)
    c = torch.arange(100_000)
    g = noise.gauss_torch(key, c).numpy()
    ref = np.array([noise.gauss_scalar(key, i) for i in range(3000)])
    assert np.array_equal(g[:3000], ref)
    assert abs(g.mean()) < 5 / math.sqrt(len(g))
    assert abs(g.std() - 1) < 5 * math.sqrt(0.5 / len(g))
    assert abs((np.abs(g) > 2).mean() - 0.0455) < 0.003
    assert abs(np.corrcoef(g[:-1], g[1:])[0, 1]) < 0.02


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(noise_on="excitatory_and_sensors", dtype="float32"),
        dict(inter_delay_ms=(1.0, 10.0), n_control=1, h_ms=0.5, noise_dt_ms=1.0),
        dict(inter_length_scale=2.0, p_exc_to_exc=0.3, inter_delay_ms=(1.0, 10.0), inter_delay_per_pair=True,
             n_noise_inputs=1, n_control=1, noise_on="excitatory_and_sensors", p_exc_to_inh=0.03,
             p_inh_to_exc=0.01, spectral_radius=2.0),
    ],
)
def test_cpp_equals_torch(kernel, kw):
    cfg = ReservoirConfig(**{**SMALL, **kw})
    net = Reservoir.build(cfg, 2, batch=2)
    steps = 60
    sv = torch.tensor([[3.0, -1.0, 2.0, 0.5], [1.0, 2.0, 0.0, 4.0]])
    cv = torch.ones(2, cfg.n_control)
    a = net.run(net.initial_state(), sv, cv, steps, record="full", backend="cpp")
    b = net.run(net.initial_state(), sv, cv, steps, record="full", backend="torch")
    assert a[2].spikes.sum() > 100  # the network is active
    assert torch.equal(a[2].spikes, b[2].spikes)
    assert torch.equal(a[2].v_mV, b[2].v_mV)  # same bits
    assert torch.equal(a[1], b[1]) and torch.equal(a[2].counts, b[2].counts)
    for x, y in zip(a[0].neurons, b[0].neurons, strict=True):
        assert torch.equal(x, y)
    assert torch.equal(a[0].raster, b[0].raster) and torch.equal(a[0].noise_pA, b[0].noise_pA)
    # every synapse layout of the kernel (runs: dense networks; compact: sparse ones; plain:
    # above 65536 neurons or distinct weights) gives the same bits
    assert net._runs.numel() > 0 and net.delivery in ("runs", "compact")
    for delivery in ("runs", "compact", "plain"):
        net.delivery = delivery
        c = net.run(net.initial_state(), sv, cv, steps, record="full", backend="cpp")
        assert torch.equal(c[2].v_mV, b[2].v_mV) and torch.equal(c[0].raster, b[0].raster), delivery
    assert net._n_neg >= 0
    net.delivery, net._n_neg = "compact", -1  # no compact table: the plain layout
    c = net.run(net.initial_state(), sv, cv, steps, record="full", backend="cpp")
    assert torch.equal(c[2].v_mV, b[2].v_mV) and torch.equal(c[0].raster, b[0].raster)


def test_compact_synapse_layout():
    post = np.array([3, 0, 7, 7, 2])
    w = np.array([5.0, -1.5, 5.0, -2.5, 0.25])
    syn, table, n_neg = _compact_synapses(post, w, 8)
    assert table.tolist() == [-2.5, -1.5, 0.25, 5.0] and n_neg == 2
    words = syn.numpy().view(np.uint32)
    assert (words & 0xFFFF).tolist() == post.tolist()
    assert table[torch.from_numpy((words >> 16).astype(np.int64))].tolist() == w.tolist()
    # too many neurons or distinct weights for 16 bits: the plain layout
    assert _compact_synapses(post, w, (1 << 16) + 1)[2] == -1
    many = np.arange((1 << 16) + 1, dtype=np.float64)
    assert _compact_synapses(np.zeros(len(many), dtype=np.int64), many, 8)[2] == -1


def test_batch_equals_single_runs(kernel):
    cfg = ReservoirConfig(**SMALL)
    net = Reservoir.build(cfg, [11, 12, 13])
    sv = torch.tensor([[2.0, 1.0, 0.0, 3.0], [0.0, 0.0, 5.0, 1.0], [1.0, 1.0, 1.0, 1.0]])
    _, mon, rec = _run(net, 80, sv)
    for b, seed in enumerate((11, 12, 13)):
        single = Reservoir.build(cfg, seed)
        _, m1, r1 = _run(single, 80, sv[b:b + 1])
        assert torch.equal(m1[0], mon[b])
        assert torch.equal(r1.spikes[0], rec.spikes[b])


def test_windows_threads_and_parts_do_not_change_the_run(kernel):
    cfg = ReservoirConfig(**SMALL)
    sv = torch.full((1, 4), 2.5)
    net = Reservoir.build(cfg, 4, n_parts=1)
    st0 = net.initial_state()
    whole, m_whole = net.run(st0, sv, None, 60)
    st = st0
    for n in (20, 7, 33):
        st, m = net.run(st, sv, None, n)
    assert torch.equal(m, m_whole) and torch.equal(st.neurons.v, whole.neurons.v)
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(1)
        net2 = Reservoir.build(cfg, 4, n_parts=3)
        _, m2 = net2.run(net2.initial_state(), sv, None, 60)
    finally:
        torch.set_num_threads(threads)
    assert torch.equal(m2, m_whole)


def test_run_is_pure_and_deterministic():
    cfg = ReservoirConfig(**SMALL)
    net = Reservoir.build(cfg, 0)
    st = net.initial_state()
    st1, _ = net.run(st, torch.ones(1, 4), None, 30)
    assert st.t_step == 0 and torch.all(st.raster == 0) and torch.equal(st.neurons.v, net.initial_state().neurons.v)
    st2, _ = net.run(st, torch.ones(1, 4), None, 30)
    assert torch.equal(st1.neurons.v, st2.neurons.v) and st1.t_step == 30


@pytest.mark.parametrize("kw", [dict(), dict(h_ms=0.5, noise_dt_ms=1.5), dict(noise_on="excitatory_and_sensors")])
def test_noise_thread_gives_the_same_run(kernel, kw):
    """One network on 2 threads draws its noise ahead on the second one: the same bits as one
    thread, for windows that do not line up with the noise draws too."""
    cfg = ReservoirConfig(**{**SMALL, **kw})
    net = Reservoir.build(cfg, 7)
    sv = torch.full((1, 4), 2.0)
    threads = torch.get_num_threads()
    out = []
    try:
        for nt in (1, 2):
            torch.set_num_threads(nt)
            st = net.initial_state()
            for n in (7, 20, 1, 33, 19):
                st, m = net.run(st, sv, None, n, inplace=True)
            out.append((m, st))
    finally:
        torch.set_num_threads(threads)
    (m1, s1), (m2, s2) = out
    assert torch.equal(m1, m2)
    for x, y in zip((*s1.neurons, s1.raster, s1.noise_pA), (*s2.neurons, s2.raster, s2.noise_pA), strict=True):
        assert torch.equal(x, y)
    assert s1.raster.any() and s1.noise_pA.abs().sum() > 0


_SIMD_RUN = """
import json, sys, torch
from tigrillo_lib.snn.reservoir import Reservoir, ReservoirConfig, load_kernel
assert load_kernel() is not None
for dtype in ("float64", "float32"):
    cfg = ReservoirConfig(**json.loads(sys.argv[2]), dtype=dtype)
    net = Reservoir.build(cfg, 5, batch=2)
    st, mon, rec = net.run(net.initial_state(), torch.full((2, 4), 2.0), None, 60, record="full")
    torch.save((rec.v_mV, st.noise_pA), sys.argv[1] + dtype)
"""


def test_the_build_for_a_smaller_instruction_set_gives_the_same_bits(kernel, tmp_path):
    """The kernel is built for the CPU's instruction set (AVX-512 noise, AVX2 neuron loop); a
    cluster node with less runs another build. The next smaller one, here, equals the torch
    path bit for bit too (its own compile, in a subprocess)."""
    import json
    import subprocess
    import sys

    from tigrillo_lib.snn.reservoir import _simd_flags, _simd_name

    here = _simd_name(_simd_flags())
    if here == "generic":
        pytest.skip("this CPU has neither AVX2 nor AVX-512: the generic build is the one above")
    smaller = "avx2" if here == "avx512" else "generic"
    out = tmp_path / "run_"
    env = {**os.environ, "TIGRILLO_SIMD": smaller, "OMP_NUM_THREADS": "1"}
    subprocess.run([sys.executable, "-c", _SIMD_RUN, str(out), json.dumps(SMALL)], env=env, check=True, timeout=600)
    for dtype in ("float64", "float32"):
        cfg = ReservoirConfig(**{**SMALL, "dtype": dtype})
        net = Reservoir.build(cfg, 5, batch=2)
        st, _, rec = net.run(net.initial_state(), torch.full((2, 4), 2.0), None, 60, record="full",
                             backend="torch")
        v, noise_pa = torch.load(str(out) + dtype)
        assert torch.equal(v, rec.v_mV) and torch.equal(noise_pa, st.noise_pA), (smaller, dtype)


def test_a_bad_simd_cap_is_an_error_before_any_build(monkeypatch):
    """A typo in TIGRILLO_SIMD raises (naming the value and the allowed ones); it must not be
    swallowed as a build failure that falls back to the slow torch path."""
    from tigrillo_lib.snn import reservoir

    monkeypatch.setenv("TIGRILLO_SIMD", "avx3")
    monkeypatch.delenv("TIGRILLO_NO_CPP", raising=False)
    monkeypatch.setattr(reservoir, "_EXT", None)
    monkeypatch.setattr(reservoir, "_EXT_ERROR", None)
    with pytest.raises(ValueError, match=r"TIGRILLO_SIMD='avx3'; allowed: generic, avx2, avx512"):
        reservoir.load_kernel()
    assert reservoir._EXT is None and reservoir._EXT_ERROR is None  # nothing cached: fixable


@pytest.mark.parametrize("backend", ["cpp", "torch"])
def test_inplace_run_gives_the_same_numbers(kernel, backend):
    cfg = ReservoirConfig(**SMALL)
    net = Reservoir.build(cfg, 3, batch=2)
    sv = torch.tensor([[2.0, 1.0, 0.0, 3.0], [0.0, 0.0, 5.0, 1.0]])
    pure = inp = net.initial_state()
    for _ in range(4):
        pure, m_pure = net.run(pure, sv, None, 15, backend=backend)
        inp, m_inp = net.run(inp, sv.numpy(), None, 15, backend=backend, inplace=True)
        assert torch.equal(m_pure, m_inp)
    assert inp.t_step == pure.t_step == 60
    for x, y in zip((*pure.neurons, pure.raster, pure.noise_pA), (*inp.neurons, inp.raster, inp.noise_pA),
                    strict=True):
        assert torch.equal(x, y)
    with pytest.raises(ValueError, match="contiguous"):
        st = net.initial_state()
        st = st._replace(noise_pA=torch.zeros(net.layout.n, 2, dtype=torch.float64).T)
        net.run(st, sv, None, 5, inplace=True)


def test_noise_matters_and_sensor_dc_drives_its_population():
    cfg = ReservoirConfig(**SMALL, noise_sd_pA=0.0)
    net = Reservoir.build(cfg, 0)
    sv = torch.tensor([[12.0, 0.0, 0.0, 0.0]])  # 480 pA into sensor 0 only: ~ 31 Hz
    _, _, rec = _run(net, 200, sv, record="counts")
    P = cfg.n_populations
    sens = rec.counts[0, :, 2 * P: 2 * P + 4].sum(0)
    assert sens[0] > 32 * 3 and torch.all(sens[1:] == 0)
    quiet = Reservoir.build(cfg, 0)
    _, _, rec0 = _run(quiet, 200, torch.zeros(1, 4), record="counts")
    assert rec0.counts.sum() == 0  # no input, no noise: silent
    noisy = Reservoir.build(ReservoirConfig(**SMALL), 0)
    _, _, rec1 = _run(noisy, 200, torch.zeros(1, 4), record="counts")
    assert rec1.counts[0, :, :P].sum() > 0


def test_monitor_is_a_leaky_integrator_of_its_population():
    cfg = ReservoirConfig(**SMALL)
    net = Reservoir.build(cfg, 1)
    _, mon, rec = _run(net, 150)
    P = cfg.n_populations
    v_mon = rec.v_mV[0, :, net.layout.monitor_start:]
    torch.testing.assert_close(v_mon[-1], mon[0], rtol=0, atol=0)
    # readout neurons with unit weight on one population reproduce that monitor
    w = torch.zeros(1, 2, P, dtype=torch.float64)
    w[0, 0, 3] = 1.0
    w[0, 1, 5] = 1.0
    r = net.simulate_readout(w, rec.counts)
    torch.testing.assert_close(r[0, :, 0], v_mon[:, 3], rtol=0, atol=1e-9)
    torch.testing.assert_close(r[0, :, 1], v_mon[:, 5], rtol=0, atol=1e-9)


def test_readout_equals_weighted_monitors():
    cfg = ReservoirConfig(**SMALL)
    net = Reservoir.build(cfg, 3, batch=2)
    _, mon, rec = _run(net, 300)
    v_mon = rec.v_mV[:, :, net.layout.monitor_start:]
    gen = torch.Generator().manual_seed(0)
    w = 0.1 * torch.randn(2, 4, cfg.n_populations, generator=gen, dtype=torch.float64)
    lin = torch.einsum("bop,btp->bto", w, v_mon)
    torch.testing.assert_close(Reservoir.readout_potential(w, mon), lin[:, -1], rtol=0, atol=1e-12)
    v0 = -65.0 * w.sum(-1)  # w . v_init(monitors)
    spiking = net.simulate_readout(w, rec.counts, v_init_mV=v0)
    torch.testing.assert_close(spiking, lin, rtol=0, atol=1e-9)
    # with the readout's own v_init (-65 mV) the difference decays with tau_m = 30 ms
    own = net.simulate_readout(w, rec.counts)
    gap = (own - lin).abs()
    t = torch.arange(1, 301, dtype=torch.float64)
    expect = (-65.0 - v0).abs()[:, None, :] * torch.exp(-t / 30.0)[None, :, None]
    torch.testing.assert_close(gap, expect, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize(
    "kw,field",
    [
        (dict(n_populations=0), "n_populations"),
        (dict(neurons_per_population=-3), "neurons_per_population"),
        (dict(inhibitory_fraction=1.0), "inhibitory_fraction"),
        (dict(inhibitory_fraction=-0.1), "inhibitory_fraction"),
        (dict(neurons_per_population=1, inhibitory_fraction=0.6), "inhibitory_fraction"),
        (dict(h_ms=0.0), "h_ms"),
        (dict(h_ms=0.3), "intra_delay_ms|inter_delay_ms|noise_dt_ms"),
        (dict(inter_delay_ms=100.05, h_ms=0.1), "inter_delay_ms"),
        (dict(inter_delay_ms=(5.0, 1.0)), "inter_delay_ms"),
        (dict(intra_delay_ms=0.0), "intra_delay_ms"),
        (dict(noise_on="inhibitory"), "noise_on"),
        (dict(noise_sd_pA=-1.0), "noise_sd_pA"),
        (dict(dtype="float16"), "dtype"),
        (dict(n_sensors=-1), "n_sensors"),
        (dict(spectral_radius=float("nan")), "spectral_radius"),
        (dict(p_input=1.5), "p_input"),
        (dict(p_exc_to_exc=-0.1), r"p_exc_to_exc = -0.1; allowed: \[0, 1\]"),
        (dict(p_exc_to_exc=1.01), "p_exc_to_exc"),
        (dict(inter_length_scale=0.0), r"inter_length_scale = 0.0; allowed: \(0, inf\)"),
        (dict(inter_length_scale=-2.0), "inter_length_scale"),
        (dict(inter_length_scale=float("inf")), "inter_length_scale"),
        (dict(inter_length_scale=float("nan")), "inter_length_scale"),
        (dict(inter_delay_ms=(0.5, 10.0), inter_delay_per_pair=True), r"inter_delay_ms.*h_ms = 1.0 \(one step, per pair\)"),
        (dict(inter_delay_ms=(0.05, 1.0), inter_delay_per_pair=True, h_ms=0.1), "inter_delay_ms"),
        (dict(inter_delay_per_pair=1), "inter_delay_per_pair"),
        (dict(n_noise_inputs=-1), r"n_noise_inputs = -1; allowed: an integer >= 0"),
        (dict(n_noise_inputs=1.5), "n_noise_inputs"),
        (dict(n_noise_inputs=True), "n_noise_inputs"),
        (dict(w_exc_to_exc_pA=float("nan")), "w_exc_to_exc_pA"),
    ],
)
def test_bad_config_fails_early(kw, field):
    with pytest.raises(ValueError, match=field):
        ReservoirConfig(**kw)


def test_bad_run_input_fails_early():
    net = Reservoir.build(ReservoirConfig(**SMALL), 0, batch=2)
    st = net.initial_state()
    with pytest.raises(ValueError, match="sensor_values"):
        net.run(st, torch.ones(1, 4), None, 5)
    with pytest.raises(ValueError, match="control_values"):
        net.run(st, torch.ones(2, 4), torch.ones(2, 1), 5)
    with pytest.raises(ValueError, match="n_steps"):
        net.run(st, torch.ones(2, 4), None, -1)
    with pytest.raises(ValueError, match="backend"):
        net.run(st, torch.ones(2, 4), None, 1, backend="gpu")
    with pytest.raises(ValueError, match="batch"):
        Reservoir.build(ReservoirConfig(**SMALL), [1, 2], batch=3)


# ---------------------------------------------------------------- SPEC §3b options (issue #42)
# sha256 of (pre, post, weight_pA, delay_steps, kind, w_res, w_in, w_control) of networks drawn
# with every new option at its default, computed with the code *before* the options existed:
# the defaults must keep drawing the same networks (caches and the tests above rely on it).
DRAWN_BEFORE = {
    "default": (dict(), 0, "cb00fddebc48e1cad59f87ab7a83f472bf168fecc2330d7ffa5f57dbb8493985"),
    "small_delay": (dict(n_populations=18, inter_delay_ms=(1.0, 10.0), n_control=1, h_ms=0.5), 3,
                    "59162ad956f2eae0b138147884341274160bd4a6ae6f03f7b3a16dd776a2f17b"),
    "self_fine": (dict(n_populations=27, self_connections=True, h_ms=0.1, noise_on="excitatory_and_sensors"), 7,
                  "61734ef33327e36a638dd66b3d2b21af44ca4cf1b06aef4f7583558a681bb493"),
}
# sha256 of (V, spikes, counts) of a 120-step run of a batch of 2 (test_cpp_equals_torch's
# inputs), torch path and kernel alike, before the new options and the run-header delivery
RAN_BEFORE = {
    "small": (dict(n_populations=18, inter_delay_ms=5.0), 2,
              "45e6c84c979eb10c5fd8a39e9b722564c67b495f001d16d307b0fc350e6178b3"),
    "small_u": (dict(n_populations=18, inter_delay_ms=(1.0, 10.0), n_control=1), 3,
                "7570c51b3654c9a37b88cc5e807a565f7584bf3adad5ac076e5a187ebecce71b"),
}
CODE = dict(inter_length_scale=6.15, p_inter_max=0.3, spectral_radius=4.13, p_exc_to_exc=0.59,
            w_exc_to_exc_pA=100.0, p_exc_to_inh=0.03, p_inh_to_exc=0.01, inter_delay_ms=(1.0, 10.0),
            inter_delay_per_pair=True, noise_on="excitatory_and_sensors", n_noise_inputs=1)


def _sha(*arrays):
    import hashlib

    m = hashlib.sha256()
    for a in arrays:
        m.update(np.ascontiguousarray(a).tobytes())
    return m.hexdigest()


@pytest.mark.parametrize("name", sorted(DRAWN_BEFORE))
def test_defaults_draw_the_networks_of_before(name):
    kw, seed, digest = DRAWN_BEFORE[name]
    cfg = ReservoirConfig(**kw)
    c = build_connectivity(cfg, seed)
    assert _sha(c.pre, c.post, c.weight_pA, c.delay_steps, c.kind, c.w_res, c.w_in, c.w_control) == digest
    assert c.w_noise_in.shape == (cfg.n_populations, 0) and c.inter_delay_pair_steps is None
    assert not np.isin(c.kind, (6, 7)).any()


@pytest.mark.parametrize("backend", ["cpp", "torch"])
@pytest.mark.parametrize("name", sorted(RAN_BEFORE))
def test_defaults_run_as_before(name, backend):
    if backend == "cpp" and load_kernel() is None:
        pytest.skip("no C++ kernel")
    kw, seed, digest = RAN_BEFORE[name]
    cfg = ReservoirConfig(**kw)
    net = Reservoir.build(cfg, seed, batch=2)
    sv = torch.tensor([[3.0, -1.0, 2.0, 0.5], [1.0, 2.0, 0.0, 4.0]])
    _, _, rec = net.run(net.initial_state(), sv, torch.ones(2, cfg.n_control), 120, record="full",
                        backend=backend)
    assert _sha(rec.v_mV.numpy(), rec.spikes.numpy(), rec.counts.numpy()) == digest


@pytest.fixture(scope="module")
def code_network():
    cfg = ReservoirConfig(**CODE)
    return cfg, build_connectivity(cfg, 0)


def test_code_network_inter_in_degree(code_network):
    """SPEC §3b: p = 0.3 exp(-(D / 6.15)^2) gives about 780 inter-population synapses per
    excitatory neuron; measured against the formula's expectation sum_j p_ij n_exc."""
    cfg, c = code_network
    P, npp, ne = cfg.n_populations, cfg.neurons_per_population, cfg.n_exc
    pos = positions(P)
    d2 = ((pos[:, None] - pos[None]) ** 2).sum(-1)
    p = 0.3 * np.exp(-d2 / 6.15**2)
    np.fill_diagonal(p, 0.0)
    expect = p.sum(1) * ne  # per post population
    m = c.kind == 2
    indeg = np.bincount(c.post[m], minlength=P * npp).reshape(P, npp)
    assert np.all(indeg[:, ne:] == 0)
    measured = indeg[:, :ne].mean(1)
    assert np.all(np.abs(measured / expect - 1) < 0.1), (measured / expect).min()
    assert abs(measured.mean() / expect.mean() - 1) < 0.01
    assert 700 < expect.mean() < 860  # "about 780"


def test_code_network_per_pair_delays_and_exc_to_exc(code_network):
    cfg, c = code_network
    P, npp, ne = cfg.n_populations, cfg.neurons_per_population, cfg.n_exc
    m = c.kind == 2
    dpair = c.inter_delay_pair_steps
    assert dpair.shape == (P, P) and dpair.min() >= 1 and dpair.max() <= 10
    assert len(np.unique(dpair)) == 10  # every step of [1, 10] ms occurs
    # one delay per (post pop, pre pop) pair, the matrix's
    np.testing.assert_array_equal(c.delay_steps[m], dpair[c.post[m] // npp, c.pre[m] // npp])
    key = (c.post[m] // npp) * P + c.pre[m] // npp
    lo = np.full(P * P, 99)
    hi = np.zeros(P * P, dtype=np.int64)
    np.minimum.at(lo, key, c.delay_steps[m])
    np.maximum.at(hi, key, c.delay_steps[m])
    assert np.all(lo[np.unique(key)] == hi[np.unique(key)])
    # the uniform draw is rounded to the grid: the inner steps twice as frequent as the ends
    freq = np.bincount(dpair.ravel(), minlength=11)[1:] / P**2
    assert abs(freq[0] - 1 / 18) < 0.01 and abs(freq[4] - 1 / 9) < 0.01
    # intra E -> E: p 0.59, +100 pA, one step, a neuron onto itself included
    e = c.kind == 6
    assert np.all(c.pre[e] // npp == c.post[e] // npp)
    assert np.all(c.pre[e] % npp < ne) and np.all(c.post[e] % npp < ne)
    assert np.all(c.weight_pA[e] == 100.0) and np.all(c.delay_steps[e] == 1)
    trials = P * ne * ne
    assert abs(e.sum() - 0.59 * trials) < 5 * math.sqrt(trials * 0.59 * 0.41)
    self_syn = (c.pre[e] == c.post[e]).sum()
    assert abs(self_syn - 0.59 * P * ne) < 5 * math.sqrt(P * ne * 0.59 * 0.41)
    assert len(np.unique(c.pre[e] * (P * npp) + c.post[e])) == e.sum()  # no multapses
    # E->I / I->E at p 0.03 / 0.01
    for k, p in ((0, 0.03), (1, 0.01)):
        n = (c.kind == k).sum()
        assert abs(n - p * P * ne * cfg.n_inh) < 5 * math.sqrt(P * ne * cfg.n_inh * p)


def test_noise_input_populations():
    cfg = ReservoirConfig(**{**SMALL, "n_noise_inputs": 2, "n_control": 1, "noise_on": "excitatory_and_sensors"})
    lay = layout(cfg)
    P, npp, ne, n_in = cfg.n_populations, cfg.neurons_per_population, cfg.n_exc, cfg.neurons_per_input
    assert lay.noise_input_start == lay.control_start + n_in
    assert lay.monitor_start == lay.noise_input_start + 2 * n_in and lay.n == lay.monitor_start + P
    c = build_connectivity(cfg, 4)
    assert c.w_noise_in.shape == (P, 2)
    m = c.kind == 7
    s = (c.pre[m] - lay.noise_input_start) // n_in
    assert np.all((c.pre[m] >= lay.noise_input_start) & (c.pre[m] < lay.monitor_start))
    assert np.all(c.post[m] < lay.n_reservoir) and np.all(c.post[m] % npp < ne)
    np.testing.assert_array_equal(c.weight_pA[m], 1000.0 * c.w_noise_in[c.post[m] // npp, s])
    assert np.all(c.delay_steps[m] == 1)
    trials = n_in * P * ne
    for q in range(2):
        assert abs((s == q).sum() - 0.1 * trials) < 5 * math.sqrt(trials * 0.09)
    # the noise-input neurons receive nothing; the monitors do not see them
    inside = (c.post >= lay.noise_input_start) & (c.post < lay.monitor_start)
    assert not inside.any()
    net = Reservoir.build(cfg, 4)
    z = slice(lay.noise_input_start, lay.monitor_start)
    assert torch.all(net.noise_sd[z] == cfg.noise_sd_pA)  # noisy (both noise_on settings)
    assert net.n_groups == 2 * P + 4 + 1 + 2 and net.n_types == 3 + 4 + 1 + 2
    dc = net.dc_table(torch.full((1, 4), 5.0), torch.full((1, 1), 5.0))[:, net.ntype.long()]
    assert torch.all(dc[0, z] == 0) and torch.all(dc[0, lay.sensor_start: lay.noise_input_start] == 200.0)
    # no sensor input: the noise inputs fire all the same, their counts in the last columns
    _, _, rec = net.run(net.initial_state(), torch.zeros(1, 4), torch.zeros(1, 1), 300, record="full")
    cnt = rec.counts[0].sum(0)
    assert torch.all(cnt[2 * P + 5:] > 0.5 * n_in * 0.3)  # > 0.5 Hz per neuron
    assert int(cnt[2 * P + 5:].sum()) == int(rec.spikes[0, :, z].sum())
    all_cfg = ReservoirConfig(**{**SMALL, "n_noise_inputs": 1})
    assert torch.all(Reservoir.build(all_cfg, 0).noise_sd[layout(all_cfg).noise_input_start:-P] > 0)


def test_run_layout_decodes_to_the_synapses():
    """Every record's runs, decoded (mask bits -> targets, weight table), give its synapses in
    an order that keeps each target's weights in synapse order; edge runs are the ones whose
    window leaves their part."""
    from tigrillo_lib.snn.reservoir import RUN_SPAN

    cfg = ReservoirConfig(**{**SMALL, **CODE, "n_populations": 18})
    net = Reservoir.build(cfg, 1, n_parts=3)
    assert net.delivery == "runs"  # dense: > 4 synapses a run
    runs = net._runs.numpy().view(np.uint64)
    mask = (runs & np.uint64(0xFFFFFFFF)).astype(np.int64)
    base = ((runs >> np.uint64(32)) & np.uint64(0x1FFF)).astype(np.int64) * 8
    wi = ((runs >> np.uint64(45)) & np.uint64(0x3FFFF)).astype(np.int64)
    edge = (runs >> np.uint64(63)).astype(bool)
    table = net._rtab.numpy()
    n, lo = net.layout.n, net.part_lo.numpy()
    ptr, slot = net.ptr.numpy(), net._slot.numpy()
    w = net.w.numpy()
    rp = net._rptr.numpy()
    n_parts, K, G1 = rp.shape
    for p in range(n_parts):
        for k in range(K):
            for g in range(G1 - 1):
                syn = [(int(slot[q] % n), float(w[q])) for q in range(ptr[p, k, g], ptr[p, k, g + 1])]
                got = []
                for r in range(rp[p, k, g], rp[p, k, g + 1]):
                    qs = [q for q in range(RUN_SPAN) if mask[r] >> q & 1]
                    got += [(int(base[r] + q), float(table[wi[r]])) for q in qs]
                    assert edge[r] == (base[r] + RUN_SPAN > lo[p + 1])
                    assert lo[p] <= base[r] and base[r] + max(qs) < lo[p + 1]
                assert sorted(got) == sorted(syn)
                for t in {x[0] for x in syn}:  # per target: the synapse order
                    assert [x for x in got if x[0] == t] == [x for x in syn if x[0] == t]
    assert edge.any() and not edge.all()


@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_code_like_network_in_parts_equals_torch(kernel, dtype):
    cfg = ReservoirConfig(**{**CODE, "n_populations": 27, "dtype": dtype})
    threads = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        net = Reservoir.build(cfg, 5, n_parts=3)
        assert net.delivery == "runs"
        sv = torch.full((1, 4), 2.0)
        a = net.run(net.initial_state(), sv, None, 60, record="full", backend="cpp")
        b = net.run(net.initial_state(), sv, None, 60, record="full", backend="torch")
    finally:
        torch.set_num_threads(threads)
    assert a[2].spikes.sum() > 500
    assert torch.equal(a[2].v_mV, b[2].v_mV) and torch.equal(a[2].spikes, b[2].spikes)
