"""iaf_psc_exp in torch against closed forms (sub-threshold relaxation, PSC response, rate curve)."""

import math

import numpy as np
import pytest
import torch

from tigrillo_lib.snn import lif
from tigrillo_lib.snn.lif import LIFInput, LIFParams, propagator_21, simulate_neurons

TAU_M, C_M = 30.0, 200.0
THETA, V_RESET = 15.0, -10.0  # relative to E_L = -65


@pytest.mark.parametrize("h", [1.0, 0.1])
def test_subthreshold_relaxation_is_exact(h):
    # constant I_e acts from the first step: V(t) = E_L + I tau/C (1 - exp(-t/tau))
    currents = np.array([50.0, -120.0, 90.0])
    steps = int(round(150 / h))
    run = simulate_neurons(LIFParams(i_e_pA=currents), n_steps=steps, h_ms=h)
    t = (np.arange(steps) + 1) * h
    expect = -65.0 + currents[None] * TAU_M / C_M * (1 - np.exp(-t[:, None] / TAU_M))
    assert run.v_mV.shape == (steps, 3)
    np.testing.assert_allclose(run.v_mV.numpy(), expect, rtol=0, atol=1e-10)
    assert all(len(s) == 0 for s in run.spike_steps)


@pytest.mark.parametrize("h", [1.0, 0.1])
@pytest.mark.parametrize("tau_syn", [0.5, 5.5, TAU_M])  # TAU_M: NEST's singular propagator
def test_psc_impulse_response(h, tau_syn):
    steps = int(round(120 / h))
    t_arr = int(round(10 / h))
    w = np.zeros((steps, 2))
    w[t_arr, 0] = 800.0
    w_in = np.zeros((steps, 2))
    w_in[t_arr, 1] = -800.0
    p = LIFParams(tau_syn_ex_ms=tau_syn, tau_syn_in_ms=tau_syn, v_th_mV=math.inf)
    run = simulate_neurons(p, w_ex_pA=w, w_in_pA=w_in, h_ms=h)
    # the weight is in i_syn from the end of step t_arr, i.e. from time (t_arr + 1) h
    s = (np.arange(steps) + 1 - (t_arr + 1)) * h
    s = np.clip(s, 0, None)
    if tau_syn == TAU_M:
        shape = s / C_M * np.exp(-s / TAU_M)
    else:
        shape = tau_syn * TAU_M / (C_M * (TAU_M - tau_syn)) * (np.exp(-s / TAU_M) - np.exp(-s / tau_syn))
    np.testing.assert_allclose(run.v_mV[:, 0].numpy(), -65.0 + 800.0 * shape, atol=1e-9)
    np.testing.assert_allclose(run.v_mV[:, 1].numpy(), -65.0 - 800.0 * shape, atol=1e-9)
    assert run.v_mV[: t_arr + 1, 0].eq(-65.0).all()  # nothing before the arrival step's end


def test_propagator_singular_case_is_nests():
    h = 0.1
    exact = propagator_21(30.0, 30.0, 200.0, h)
    assert exact == pytest.approx(h / 200.0 * math.exp(-h / 30.0), rel=1e-15)
    near = propagator_21(30.0 * (1 + 1e-9), 30.0, 200.0, h)
    assert near == pytest.approx(exact, rel=1e-6)
    regular = propagator_21(0.5, 30.0, 200.0, h)
    b = 0.5 * 30.0 / 29.5
    assert regular == pytest.approx(b / 200.0 * (math.exp(-h / 30.0) - math.exp(-h / 0.5)), rel=1e-12)


def _rate_closed_form(i_pA, t_total, t_ref):
    v_inf = i_pA * TAU_M / C_M
    first = TAU_M * math.log(v_inf / (v_inf - THETA))  # from E_L, no refractoriness before
    isi = t_ref + TAU_M * math.log((v_inf - V_RESET) / (v_inf - THETA))
    return 1 + math.floor((t_total - first) / isi), first, isi


@pytest.mark.parametrize(
    "h,t_total,currents",
    [(0.1, 1000.0, [110.0, 150.0, 200.0, 300.0, 500.0, 800.0]), (1.0, 250.0, [110.0, 150.0, 200.0, 300.0])],
)
def test_rate_curve_with_refractoriness(h, t_total, currents):
    # the grid delays each threshold crossing by < h, so the continuous closed form holds to
    # one spike only while T h / (2 ISI^2) stays below ~1: the exact grid count is asserted too
    currents = np.array(currents)
    steps = int(round(t_total / h))
    run = simulate_neurons(LIFParams(i_e_pA=currents, t_ref_ms=2.0), n_steps=steps, h_ms=h)
    ref = round(2.0 / h)
    for k, i in enumerate(currents):
        count = len(run.spike_steps[k])
        expect, first, isi = _rate_closed_form(i, t_total, 2.0)
        assert abs(count - expect) <= 1, (h, i, count, expect)
        # on the grid: each crossing is detected at the next grid point
        grid_first = math.ceil(first / h - 1e-9)
        grid_isi = ref + math.ceil((isi - 2.0) / h - 1e-9)
        grid = 1 + (steps - grid_first) // grid_isi
        assert count == grid
        s = run.spike_steps[k]
        assert np.all(np.diff(s) == grid_isi)
        # V is held at V_reset for the refractory steps after a spike
        v = run.v_mV[:, k].numpy()
        for j in range(ref + 1):
            assert v[s[0] + j] == -75.0


def test_subthreshold_current_gives_no_spike_and_rheobase():
    rheobase = THETA * C_M / TAU_M  # 100 pA
    run = simulate_neurons(LIFParams(i_e_pA=[rheobase - 1, rheobase + 5]), n_steps=3000, h_ms=0.1)
    assert len(run.spike_steps[0]) == 0 and len(run.spike_steps[1]) > 0


def test_i_ext_acts_one_step_later_than_i_e():
    steps = 40
    i_ext = np.full((steps, 1), 80.0)
    a = simulate_neurons(LIFParams(), i_ext_pA=i_ext).v_mV[:, 0]
    b = simulate_neurons(LIFParams(i_e_pA=80.0), n_steps=steps).v_mV[:, 0]
    assert a[0] == -65.0 and b[0] > -65.0
    torch.testing.assert_close(a[1:], b[:-1], rtol=0, atol=1e-12)


def test_batch_step_equals_rows():
    props = lif.propagators(LIFParams(i_e_pA=[0.0, 120.0, 400.0]), 0.5)
    gen = torch.Generator().manual_seed(0)
    st = lif.initial_state(props, 4)
    rows = [lif.initial_state(props, 1) for _ in range(4)]
    for _ in range(200):
        w = torch.rand(4, 3, generator=gen, dtype=torch.float64) * 300
        winh = -torch.rand(4, 3, generator=gen, dtype=torch.float64) * 300
        ie = torch.randn(4, 3, generator=gen, dtype=torch.float64) * 200
        spk, st = lif.step(st, LIFInput(w, winh, ie), props)
        for b in range(4):
            s1, rows[b] = lif.step(rows[b], LIFInput(w[b:b + 1], winh[b:b + 1], ie[b:b + 1]), props)
            assert torch.equal(s1[0], spk[b])
    for b in range(4):
        assert torch.equal(rows[b].v[0], st.v[b])


def test_float32_close_to_float64():
    steps = 500
    rng = np.random.default_rng(1)
    i_ext = rng.normal(150, 100, (steps, 5))
    a = simulate_neurons(LIFParams(), i_ext_pA=i_ext, dtype=torch.float64)
    b = simulate_neurons(LIFParams(), i_ext_pA=i_ext, dtype=torch.float32)
    assert b.v_mV.dtype == torch.float32
    first_a = [s[0] if len(s) else -1 for s in a.spike_steps]
    first_b = [s[0] if len(s) else -1 for s in b.spike_steps]
    assert first_a == first_b
    k = min(first_a) if min(first_a) > 0 else steps
    torch.testing.assert_close(b.v_mV[:k].double(), a.v_mV[:k], rtol=0, atol=1e-3)


def test_step_is_pure():
    props = lif.propagators(LIFParams(i_e_pA=500.0), 1.0, n=2)
    st = lif.initial_state(props, 1)
    before = [x.clone() for x in st]
    z = torch.zeros(1, 2, dtype=torch.float64)
    lif.step(st, LIFInput(z, z, z), props)
    assert all(torch.equal(a, b) for a, b in zip(before, st, strict=True))


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(c_m_pF=0.0), "c_m_pF"),
        (dict(tau_m_ms=-1.0), "tau_m_ms"),
        (dict(tau_syn_ex_ms=float("nan")), "tau_syn_ex_ms"),
        (dict(t_ref_ms=-0.5), "t_ref_ms"),
        (dict(v_reset_mV=-40.0), "v_reset_mV"),
        (dict(e_l_mV=[1.0, 2.0], c_m_pF=[1.0, 2.0, 3.0]), "inconsistent lengths"),
    ],
)
def test_bad_params_fail_early(kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate_neurons(LIFParams(**kwargs), n_steps=5)


def test_bad_inputs_fail_early():
    with pytest.raises(ValueError, match="h_ms"):
        simulate_neurons(LIFParams(), n_steps=5, h_ms=0.0)
    with pytest.raises(ValueError, match="w_ex_pA"):
        simulate_neurons(LIFParams(), w_ex_pA=-np.ones((3, 1)))
    with pytest.raises(ValueError, match="w_in_pA"):
        simulate_neurons(LIFParams(), w_in_pA=np.ones((3, 1)))
    with pytest.raises(ValueError, match="one shape"):
        simulate_neurons(LIFParams(), i_ext_pA=np.ones((3, 1)), w_ex_pA=np.ones((4, 1)))
    with pytest.raises(ValueError, match="dtype"):
        lif.propagators(LIFParams(), 1.0, torch.int32)
    with pytest.raises(ValueError, match="multiple of the resolution"):
        lif.steps_of(1.05, 0.1, "delay_ms")
