"""The CPG against the paper's equations written out plainly, and its parameter checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tigrillo_lib import cpg
from tigrillo_lib.cpg import CPGConfig, CPGParams


def _random_params(seed: int, n: int, gait: str = "walking", **kw) -> list[CPGParams]:
    rng = np.random.default_rng(seed)
    k = len(CPGParams.FREE[gait])
    return [CPGParams.from_normalised(rng.uniform(0.02, 0.98, k), gait, **kw) for _ in range(n)]


def _plain_euler(p: CPGParams, n_steps: int, dt: float, gamma: float, w: float, sign: float):
    """Paper eqs. 1-3 step by step, one oscillator and one pair at a time (no vector tricks)."""
    legs = p.leg_arrays()
    amp, duty, off = legs["amplitude_deg"], legs["duty"], legs["offset_deg"]
    po = np.deg2rad(legs["po_deg"])
    omega = 2 * math.pi * p.frequency_hz
    r = [1.0] * 4
    phi = [math.pi * duty[i] for i in range(4)]
    out = np.empty((n_steps, 4))
    for k in range(n_steps):
        for i in range(4):
            ph = phi[i] % (2 * math.pi)
            if ph < 2 * math.pi * duty[i]:
                phl = ph / (2 * duty[i])
            else:
                phl = (ph + 2 * math.pi * (1 - 2 * duty[i])) / (2 * (1 - duty[i]))
            out[k, i] = r[i] * math.cos(phl) + off[i]
        new_r, new_phi = [], []
        for i in range(4):
            mu = amp[i] ** 2
            new_r.append(r[i] + dt * gamma * (mu - r[i] ** 2) * r[i])
            dphi = omega
            for j in range(4):
                if j != i:
                    psi_ij = sign * (po[j] - po[i])
                    dphi += w * math.sin(phi[j] - phi[i] - psi_ij)
            new_phi.append(phi[i] + dt * dphi)
        r, phi = new_r, new_phi
    return out, np.array(r), np.array(phi)


@pytest.mark.parametrize("convention,sign", [("lead", 1.0), ("lag", -1.0)])
def test_batched_equals_plain_euler_loop(convention, sign):
    # Euler radius needs A < 70.7 deg at 1 ms (see module doc): amplitudes 20-60 deg here.
    rng = np.random.default_rng(3)
    params = []
    for _ in range(3):
        x = rng.uniform(0.02, 0.98, 9)
        x[:2] = rng.uniform(0.0, 0.33, 2)
        params.append(CPGParams.from_normalised(x))
    cfg = CPGConfig(phase_convention=convention, radius_step="euler")
    n = 1500
    tr = cpg.integrate_arrays(
        np.stack([p.leg_arrays()["amplitude_deg"] for p in params]),
        np.stack([p.leg_arrays()["duty"] for p in params]),
        np.stack([p.leg_arrays()["offset_deg"] for p in params]),
        np.stack([p.leg_arrays()["po_deg"] for p in params]),
        np.array([p.omega_rad_per_s for p in params]),
        n, cfg,
    )
    assert tr.targets_deg.shape == (3, n, 4)
    for b, p in enumerate(params):
        want, r_end, phi_end = _plain_euler(p, n, 1e-3, 0.1, 5.0, sign)
        np.testing.assert_allclose(tr.targets_deg[b], want, rtol=0, atol=1e-8)
        # the stored last sample is after n - 1 steps; the reference ran n steps
        assert abs(tr.phi_rad[b, -1] - phi_end).max() < 0.02


def test_exact_radius_is_the_closed_form_flow_and_close_to_euler():
    p = _random_params(5, 1)[0]
    tr = cpg.integrate(p, 1.0)
    mu = p.leg_arrays()["amplitude_deg"] ** 2
    t = tr.t_s[:, None]
    want = np.sqrt(mu / (1 + (mu - 1) * np.exp(-2 * 0.1 * mu * t)))
    np.testing.assert_allclose(tr.r[0], want, rtol=1e-12)
    # phases do not depend on the radius integrator
    small = CPGParams.from_normalised(np.r_[0.1, 0.2, p.to_normalised()[2:]])
    ex = cpg.integrate(small, 1.0)
    eu = cpg.integrate(small, 1.0, CPGConfig(radius_step="euler"))
    np.testing.assert_array_equal(ex.phi_rad, eu.phi_rad)
    np.testing.assert_allclose(ex.r[0, 200:], eu.r[0, 200:], rtol=1e-6)  # both settled


def test_euler_radius_refuses_amplitudes_where_it_overshoots():
    p = CPGParams.midpoint()  # 80 deg > 70.7 deg
    with pytest.raises(ValueError, match="amplitude_deg"):
        cpg.integrate(p, 0.1, CPGConfig(radius_step="euler"))


@pytest.mark.parametrize("duty", [0.15, 0.3, 0.5, 0.72, 0.85])
def test_warped_phase_spends_duty_fraction_in_stance(duty):
    n = 100_000
    phi = np.arange(n) * (2 * np.pi / n) + 3 * 2 * np.pi  # one cycle, any winding
    phl = cpg.warp_phase(phi, duty)
    stance = phl < np.pi
    assert abs(stance.mean() - duty) < 2.0 / n
    np.testing.assert_array_equal(stance, cpg.in_stance(phi, duty))
    # continuous and increasing through [0, 2 pi): 0 at the start, pi at the switch
    assert phl[0] == 0.0 and np.all(np.diff(phl) > 0) and phl[-1] < 2 * np.pi
    assert cpg.warp_phase(np.array(2 * np.pi * duty), duty) == pytest.approx(np.pi)
    assert np.diff(phl).max() < 2 * np.pi / n / (2 * min(duty, 1 - duty)) * 1.001


def test_warp_stance_time_over_integrated_output():
    # the hip output itself: within each settled cycle, fraction of time in stance = duty
    # 1.25 Hz: the last 4 s are exactly 5 cycles (this start locks slowly, ~3 s)
    p = CPGParams.from_normalised([0.5, 0.5, 0.2, 0.8, 0.5, 0.5, 0.4, 0.6, 0.5], frequency_hz=1.25)
    tr = cpg.integrate(p, 10.0)
    st = cpg.in_stance(tr.phi_rad[0, 6000:], p.leg_arrays()["duty"])
    np.testing.assert_allclose(st.mean(axis=0), p.leg_arrays()["duty"], atol=0.002)


@pytest.mark.parametrize("gait", ["walking", "bounding"])
@pytest.mark.parametrize("convention,sign", [("lead", 1.0), ("lag", -1.0)])
def test_oscillators_lock_to_requested_offsets(gait, convention, sign):
    params = _random_params(11, 16, gait)
    tr = cpg.integrate(params, 3.0, CPGConfig(phase_convention=convention))
    got = cpg.phase_differences_deg(tr.phi_rad[:, -1])
    want = np.mod(sign * np.stack([p.leg_arrays()["po_deg"] for p in params]), 360)
    err = np.abs((got - want + 180) % 360 - 180)
    assert err.max() < 0.1, err.max()
    # and from a perturbed start far from the pattern
    a = {k: np.stack([p.leg_arrays()[k] for p in params]) for k in params[0].leg_arrays()}
    phi0 = np.random.default_rng(0).uniform(0, 2 * np.pi, (16, 4))
    tr2 = cpg.integrate_arrays(a["amplitude_deg"], a["duty"], a["offset_deg"], a["po_deg"],
                               np.array([p.omega_rad_per_s for p in params]), 4000,
                               CPGConfig(phase_convention=convention), phi0_rad=phi0)
    got2 = cpg.phase_differences_deg(tr2.phi_rad[:, -1])
    assert np.abs((got2 - want + 180) % 360 - 180).max() < 0.1
    # locked phases advance at omega
    dphi = np.diff(tr.phi_rad[:, -100:], axis=1) / 1e-3
    np.testing.assert_allclose(dphi, 2 * np.pi * 1.44, rtol=1e-6)


def test_walking_and_bounding_phase_relations():
    walk = CPGParams.from_normalised(np.full(9, 0.55))
    bound = CPGParams.from_normalised(np.full(7, 0.55), "bounding")
    for p, fr in ((walk, 180.0), (bound, 0.0)):
        d = cpg.phase_differences_deg(cpg.integrate(p, 3.0).phi_rad[0, -1])
        assert abs((d[1] - fr + 180) % 360 - 180) < 5.0
    d = cpg.phase_differences_deg(cpg.integrate(bound, 3.0).phi_rad[0, -1])
    assert abs(d[2] - d[3]) < 1e-6  # hind pair in phase


def test_settled_amplitude_and_offset_of_the_output():
    p = CPGParams.from_normalised([0.25, 0.75, 0.5, 0.3, 0.2, 0.9, 0.5, 0.5, 0.5])
    y = cpg.targets(p, 4.0)[0, 1000:]
    legs = p.leg_arrays()
    np.testing.assert_allclose(y.max(0), legs["offset_deg"] + legs["amplitude_deg"], atol=0.01)
    np.testing.assert_allclose(y.min(0), legs["offset_deg"] - legs["amplitude_deg"], atol=0.01)
    # all legs start at their offset (phi_L(pi d) = pi / 2)
    np.testing.assert_allclose(cpg.targets(p, 0.02)[0, 0], legs["offset_deg"], atol=1e-9)


def test_fifty_hz_decimation_and_hold():
    p = _random_params(2, 2)
    full = cpg.targets(p, 1.0)
    slow = cpg.targets(p, 1.0, rate="50hz")
    assert full.shape == (2, 1000, 4) and slow.shape == (2, 50, 4)
    np.testing.assert_array_equal(slow, full[:, ::20])
    held = cpg.hold(slow, 20)
    assert held.shape == full.shape
    np.testing.assert_array_equal(held[:, 20:40], np.repeat(full[:, 20:21], 20, axis=1))


def test_targets_at_frequencies_peak_at_requested_frequency():
    p = _random_params(4, 1)[0]
    freqs = [0.8, 1.2, 1.44, 1.8, 2.2]
    y = cpg.targets_at_frequencies(p, freqs, 20.0, rate="50hz")
    assert y.shape == (5, 1000, 4)
    for f, yf in zip(freqs, y, strict=True):
        x = yf[250:, 0] - yf[250:, 0].mean()
        spec = np.abs(np.fft.rfft(x, 20 * len(x)))
        peak = np.fft.rfftfreq(20 * len(x), 0.02)[np.argmax(spec)]
        assert peak == pytest.approx(f, abs=0.01)


# ----------------------------------------------------------------------------- params
def test_normalised_round_trip_and_ranges():
    for gait in ("walking", "bounding"):
        x = np.random.default_rng(0).uniform(size=len(CPGParams.FREE[gait]))
        p = CPGParams.from_normalised(x, gait)
        np.testing.assert_allclose(p.to_normalised(), x, atol=1e-12)
        assert p.frequency_hz == 1.44 and p.gait == gait
    lo = CPGParams.from_normalised(np.zeros(9))
    hi = CPGParams.from_normalised(np.ones(9))
    for name, (a, b) in cpg.TABLE1.items():
        assert getattr(lo, name) == a and getattr(hi, name) == b
    b = CPGParams.from_normalised(np.full(7, 0.25), "bounding")
    assert b.po_fr_deg == 0.0 and b.po_hr_deg == b.po_hl_deg == 90.0


@pytest.mark.parametrize(
    "field,value",
    [("amplitude_front_deg", 10.0), ("amplitude_hind_deg", 141.0), ("duty_front", 0.9),
     ("duty_hind", 0.1), ("offset_front_deg", -61.0), ("offset_hind_deg", 75.0),
     ("po_fr_deg", 100.0), ("po_hl_deg", 301.0), ("po_hr_deg", 59.0), ("frequency_hz", 0.0),
     ("duty_front", float("nan"))],
)
def test_out_of_table1_values_name_field_value_and_range(field, value):
    good = CPGParams.midpoint().as_dict()
    good[field] = value
    with pytest.raises(ValueError, match=field) as e:
        CPGParams(**good)
    msg = str(e.value)
    assert "[" in msg and ("nan" in msg or str(value) in msg)


def test_bad_gait_inputs():
    with pytest.raises(ValueError, match="gait"):
        CPGParams(**{**CPGParams.midpoint().as_dict(), "gait": "trot"})
    b = CPGParams.midpoint("bounding").as_dict()
    with pytest.raises(ValueError, match="po_fr_deg"):
        CPGParams(**{**b, "po_fr_deg": 180.0})
    with pytest.raises(ValueError, match="po_hr_deg"):
        CPGParams(**{**b, "po_hr_deg": 90.0})
    with pytest.raises(ValueError, match=r"shape \(9,\)"):
        CPGParams.from_normalised(np.full(7, 0.5), "walking")
    with pytest.raises(ValueError, match="normalised duty_front"):
        CPGParams.from_normalised([0.5, 0.5, 1.2, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5])
    with pytest.raises(ValueError, match="phase_convention"):
        CPGConfig(phase_convention="ahead")
    with pytest.raises(ValueError, match="dt_ms"):
        CPGConfig(dt_ms=3.0).steps_per_loop  # noqa: B018


def test_wrong_array_shapes_are_refused():
    a = np.ones((2, 4))
    ok = dict(amplitude_deg=30 * a, duty=0.5 * a, offset_deg=0 * a, po_deg=0 * a,
              omega_rad_per_s=np.ones(2), n_steps=10)
    cpg.integrate_arrays(**ok)
    for name, bad in [("amplitude_deg", np.ones((2, 3))), ("duty", np.ones((3, 4)) * 0.5),
                      ("po_deg", np.ones(4)), ("omega_rad_per_s", np.ones(3))]:
        with pytest.raises(ValueError, match=name):
            cpg.integrate_arrays(**{**ok, name: bad})
    with pytest.raises(ValueError, match="n_steps"):
        cpg.integrate_arrays(**{**ok, "n_steps": 0})
    with pytest.raises(ValueError, match="params"):
        cpg.integrate([], 1.0)
    with pytest.raises(ValueError, match="rate"):
        cpg.targets(CPGParams.midpoint(), 1.0, rate="100hz")


def test_batch_rows_are_bit_identical_to_single_runs():
    # a gait evaluated alone reproduces its row of a CMA-ES generation exactly
    params = _random_params(8, 25)
    batch = cpg.targets(params, 2.0)
    for i in (0, 11, 24):
        np.testing.assert_array_equal(batch[i], cpg.targets(params[i], 2.0)[0])
        np.testing.assert_array_equal(batch[i], cpg.targets(params[i:i + 2], 2.0)[0])
