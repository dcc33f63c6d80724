"""Tests of tigrillo_lib.sensors: the streamed Butterworth, per-leg maps, impulse noise."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
import torch

from tigrillo_lib.sensors import SensorConfig, SensorPath, SensorState


def _stream(path, state, knees, learning=False):
    out = []
    for t in range(knees.shape[0]):
        state, v = path.step(state, knees[t], learning)
        out.append(v)
    return state, torch.stack(out)


def test_filter_design_is_the_spec_butterworth():
    path = SensorPath()
    b, a = scipy.signal.butter(3, 3.0, fs=50.0)
    assert np.allclose(path.b, b) and np.allclose(path.a, a)
    assert path.dc_gain == pytest.approx(1.0, abs=1e-12)


def test_step_response_equals_lfilter_and_settles_to_dc_gain():
    path = SensorPath()
    T, B = 200, 2
    knee = torch.full((T, B, 4), 5.0 + 25.0, dtype=torch.float64)  # x = 1 for every channel
    _, v = _stream(path, path.init_state(B), knee)
    # undo the leg maps to get the filter output back
    y = (v - path._shift) / path._gain
    ref = scipy.signal.lfilter(path.b, path.a, np.ones(T))
    assert np.allclose(y[:, 0, 0].numpy(), ref, rtol=0, atol=1e-13)
    assert np.allclose(y[:, 1, 3].numpy(), ref, rtol=0, atol=1e-13)
    assert ref[0] < 0.01  # a real transient, not an identity
    assert y[-1].numpy() == pytest.approx(np.ones((B, 4)) * path.dc_gain, abs=1e-9)


def test_stream_equals_lfilter_on_a_random_signal_per_channel():
    path = SensorPath()
    rng = np.random.default_rng(0)
    knee = rng.normal(30.0, 10.0, size=(300, 3, 4))
    _, v = _stream(path, path.init_state(3), torch.from_numpy(knee))
    y = ((v - path._shift) / path._gain).numpy()
    ref = scipy.signal.lfilter(path.b, path.a, (knee - 5.0) / 25.0, axis=0)
    assert np.allclose(y, ref, rtol=0, atol=1e-12)


def test_affine_maps_per_leg():
    path = SensorPath()
    x = torch.tensor([[0.0, 1.0, 0.5, -1.0]], dtype=torch.float64)
    got = path.leg_map(x)
    want = torch.tensor([[(0.0 - 0.2) * 3, (1.0 - 0.2) * 3, 0.5 * 2, -1.0 * 2]], dtype=torch.float64)
    assert torch.allclose(got, want, rtol=0, atol=1e-15)
    assert torch.allclose(path.normalise(torch.tensor([5.0, 30.0, 55.0, -20.0])),
                          torch.tensor([0.0, 1.0, 2.0, -1.0], dtype=torch.float64))


def test_steady_state_start_has_no_transient():
    path = SensorPath()
    knee = torch.full((50, 2, 4), 33.807, dtype=torch.float64)
    _, v = _stream(path, path.init_state(2, knee_deg=33.807), knee)
    x = (33.807 - 5.0) / 25.0
    want = path.leg_map(torch.full((1, 4), x, dtype=torch.float64))
    assert torch.allclose(v, want.expand_as(v), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="knee_deg"):
        path.init_state(2, knee_deg=torch.zeros(3, 4))


def test_impulse_noise_only_when_learning_at_rate_one_percent():
    path = SensorPath()
    T, B = 2500, 8
    knee = torch.full((T, B, 4), 20.0, dtype=torch.float64)
    s0 = path.init_state(B, seeds=1, knee_deg=20.0)
    _, clean = _stream(path, s0, knee, learning=False)
    assert torch.allclose(clean, clean[0].expand_as(clean), rtol=0, atol=1e-12)  # no noise
    _, noisy = _stream(path, s0, knee, learning=True)
    d = (noisy - clean).abs()
    hits = d > 1e-9
    rate = hits.double().mean().item()
    n = T * B * 4
    assert abs(rate - 0.01) < 4 * np.sqrt(0.01 * 0.99 / n)  # within 4 sigma of 0.01
    assert d.max() < 0.5 + 6 * 0.05  # uniform +-0.5 plus a small Gaussian
    assert d[hits].mean().item() == pytest.approx(0.25, abs=0.03)  # mean |U(-0.5, 0.5)|


def test_noise_mask_and_determinism():
    path = SensorPath()
    T, B = 1000, 2
    knee = torch.full((T, B, 4), 20.0, dtype=torch.float64)
    s0 = path.init_state(B, seeds=3, knee_deg=20.0)
    _, clean = _stream(path, s0, knee)
    _, masked = _stream(path, s0, knee, learning=torch.tensor([False, True]))
    assert torch.equal(masked[:, 0], clean[:, 0])
    assert (masked[:, 1] != clean[:, 1]).any()
    s_a, a = _stream(path, s0, knee, learning=True)
    s_b, b = _stream(path, s0, knee, learning=True)
    assert torch.equal(a, b) and s_a.step == s_b.step == T
    _, c = _stream(path, path.init_state(B, seeds=4, knee_deg=20.0), knee, learning=True)
    assert not torch.equal(a, c)


def test_step_is_pure_and_state_resumes():
    path = SensorPath()
    rng = np.random.default_rng(1)
    knee = torch.from_numpy(rng.normal(30.0, 5.0, size=(400, 2, 4)))
    s0 = path.init_state(2, seeds=0)
    z0, k0 = s0.z.clone(), s0.keys.clone()
    _, full = _stream(path, s0, knee, learning=True)
    assert torch.equal(s0.z, z0) and torch.equal(s0.keys, k0) and s0.step == 0
    s_half, first = _stream(path, s0, knee[:200], learning=True)
    saved = SensorState(s_half.z.clone(), s_half.keys.clone(), int(s_half.step))  # plain values
    _, second = _stream(path, saved, knee[200:], learning=True)
    assert torch.equal(torch.cat([first, second]), full)


def test_authors_sliding_window_difference_as_documented():
    """The numbers in the sensors module docstring: a 15-sample window re-filtered from zero."""
    b, a = SensorPath().b, SensorPath().a
    assert scipy.signal.lfilter(b, a, np.ones(15))[-1] == pytest.approx(1.073, abs=5e-4)
    fs, f = 50.0, 1.44
    t = np.arange(3000) / fs
    x = np.sin(2 * np.pi * f * t)
    causal = scipy.signal.lfilter(b, a, x)
    window = np.array([scipy.signal.lfilter(b, a, x[k - 14 : k + 1])[-1] for k in range(14, 3000)])

    def amp_lag(y, tt):
        z = 2 * np.mean(y * np.exp(-2j * np.pi * f * tt))
        return abs(z), (-np.degrees(np.angle(z)) - 90.0) % 360.0  # sin has phase -90 deg

    ac, lc = amp_lag(causal[1000:], t[1000:])
    aw, lw = amp_lag(window[1000 - 14 :], t[1000:])
    assert ac == pytest.approx(0.995, abs=5e-3) and lc == pytest.approx(56.9, abs=0.5)
    assert aw == pytest.approx(0.970, abs=5e-3) and lw == pytest.approx(61.5, abs=0.5)


@pytest.mark.parametrize(
    "kwargs, field",
    [({"cutoff_hz": 30.0}, "cutoff_hz"), ({"filter_order": 0}, "filter_order"),
     ({"impulse_prob": 1.5}, "impulse_prob"), ({"knee_scale_deg": 0.0}, "knee_scale_deg"),
     ({"impulse_gauss_sd": -0.1}, "impulse_gauss_sd"), ({"dtype": "int8"}, "dtype"),
     ({"impulse_low": float("nan")}, "impulse_low"),
     ({"impulse_high": float("inf")}, "impulse_high"),
     ({"impulse_low": 1.0}, r"impulse_high must be a finite number >= impulse_low = 1.0, got 0.5")],
)
def test_config_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        SensorConfig(**kwargs)


def test_init_state_validation():
    with pytest.raises(ValueError, match="n_learners"):
        SensorPath().init_state(0)
    with pytest.raises(ValueError, match="seeds"):
        SensorPath().init_state(1, seeds=[-1])
    with pytest.raises(ValueError, match="seeds"):
        SensorPath().init_state(2, seeds=[0, 1, 2])


def test_batched_noise_equals_single_learners():
    path = SensorPath()
    rng = np.random.default_rng(5)
    knee = torch.from_numpy(rng.normal(30.0, 5.0, size=(1000, 3, 4)))
    seeds = [7, 8, 9]
    _, batch = _stream(path, path.init_state(3, seeds=seeds), knee, learning=True)
    for b, seed in enumerate(seeds):
        _, one = _stream(path, path.init_state(1, seeds=[seed]), knee[:, b : b + 1], learning=True)
        assert torch.equal(batch[:, b], one[:, 0])
    _, clean = _stream(path, path.init_state(3, seeds=seeds), knee, learning=False)
    assert (batch != clean).any(dim=(0, 2)).all()  # every learner got impulses


def test_predrawn_impulse_uniforms_give_the_same_values():
    from tigrillo_lib import counter_noise

    sp = SensorPath(SensorConfig(impulse_prob=0.2))  # many impulses
    knees = torch.from_numpy(np.random.default_rng(1).uniform(-10, 40, (300, 2, 4)))
    a = b = sp.init_state(2, [5, 8])
    draws = counter_noise.StepUniforms(a.keys.numpy(), SensorPath.DRAWS_PER_STEP, block=64)
    fired = 0
    for t in range(300):
        learning = True if t % 3 else torch.tensor([True, False])
        a, va = sp.step(a, knees[t], learning)
        b, vb = sp.step(b, knees[t], learning, draws.at(b.step))
        assert torch.equal(va, vb) and torch.equal(a.z, b.z)
        fired += sp.impulse_noise(b, True, draws.at(b.step)) is not None
    assert fired > 50



def _old_impulses(cfg, draws):
    """The impulse noise as the half-width form computed it (before the bounds were fields)."""
    n = 4
    u = draws
    fire = u[:, :n] < cfg.impulse_prob
    w = 0.5
    g = np.sqrt(-2.0 * np.log(u[:, 2 * n : 3 * n])) * np.cos(2.0 * np.pi * u[:, 3 * n :])
    amp = (2.0 * u[:, n : 2 * n] - 1.0) * w + cfg.impulse_gauss_sd * g
    return np.where(fire, amp, 0.0)


def test_impulse_bounds_default_to_the_old_draws_bit_for_bit():
    """U(impulse_low, impulse_high) at its default (-0.5, 0.5) is (2u - 1) * 0.5, the old
    half-width form, to the bit; the general form low + (high - low) u gives the same bits at
    those bounds (it would not for other half widths, so a range symmetric about 0 keeps the
    half-width form)."""
    from tigrillo_lib import counter_noise

    cfg = SensorConfig(impulse_prob=1.0)
    assert (SensorConfig().impulse_low, SensorConfig().impulse_high) == (-0.5, 0.5)
    sp = SensorPath(cfg)
    s = sp.init_state(3, [0, 1, 2])
    for step in range(50):
        s = s._replace(step=step)
        draws = counter_noise.uniform(s.keys.numpy(), step, SensorPath.DRAWS_PER_STEP)
        got = sp.impulse_noise(s, True, draws)
        assert got.tobytes() == _old_impulses(cfg, draws).tobytes()
    u = np.random.default_rng(0).random(200_000)
    u = np.concatenate([u, np.ldexp(u[:1000], -40), [0.0, 0.25, 0.5]])
    assert ((-0.5 + (0.5 - -0.5) * u).tobytes() == ((2.0 * u - 1.0) * 0.5).tobytes())


def test_impulse_bounds_of_the_authors_script():
    """The authors' script: U(-0.5, 4.5) + N(0, 0.01^2) (SPEC §3b): impulses mostly positive,
    mean 2, within the bounds up to the small Gaussian."""
    from tigrillo_lib import counter_noise

    cfg = SensorConfig(impulse_prob=1.0, impulse_low=-0.5, impulse_high=4.5, impulse_gauss_sd=0.01)
    sp = SensorPath(cfg)
    s = sp.init_state(4, [0, 1, 2, 3])
    amps = []
    for step in range(500):
        s = s._replace(step=step)
        draws = counter_noise.uniform(s.keys.numpy(), step, SensorPath.DRAWS_PER_STEP)
        amps.append(sp.impulse_noise(s, True, draws))
        # exactly low + (high - low) u + sd g from this step's uniforms
        n = 4
        g = np.sqrt(-2.0 * np.log(draws[:, 2 * n : 3 * n])) * np.cos(2.0 * np.pi * draws[:, 3 * n :])
        np.testing.assert_array_equal(amps[-1], -0.5 + 5.0 * draws[:, n : 2 * n] + 0.01 * g)
    a = np.concatenate(amps).ravel()
    assert a.min() > -0.5 - 6 * 0.01 and a.max() < 4.5 + 6 * 0.01
    assert a.mean() == pytest.approx(2.0, abs=0.1) and a.std() == pytest.approx(5 / 12**0.5, rel=0.05)
    # a zero-width range is a constant impulse (plus the Gaussian)
    flat = SensorPath(SensorConfig(impulse_prob=1.0, impulse_low=1.0, impulse_high=1.0,
                                   impulse_gauss_sd=0.0))
    assert (flat.impulse_noise(flat.init_state(1), True) == 1.0).all()


# -- the sensed joint (beyond the paper: SensorConfig.joint) -------------------------------------

@pytest.mark.parametrize(
    "kwargs, field",
    [({"joint": "ankle"}, "joint"),
     ({"joint": "hip", "hip_gain": (1.0, 1.0, 0.0, 1.0)}, "hip_gain"),
     ({"joint": "hip", "hip_gain": (1.0, 1.0, 1.0)}, "hip_gain"),
     ({"joint": "hip", "hip_gain": 2.0}, "hip_gain"),
     ({"joint": "hip", "hip_gain": (1.0, True, 1.0, 1.0)}, "hip_gain"),
     ({"joint": "hip", "hip_shift_deg": (0.0, float("nan"), 0.0, 0.0)}, "hip_shift_deg"),
     # the map belongs to the hips: with the knees it must stay the identity
     ({"hip_gain": (0.5, 0.5, 0.5, 0.5)}, "hip_gain"),
     ({"hip_shift_deg": (1.0, 0.0, 0.0, 0.0)}, "hip_shift_deg")],
)
def test_joint_and_hip_map_validation(kwargs, field):
    with pytest.raises(ValueError, match=f"SensorConfig.{field} must be"):
        SensorConfig(**kwargs)


def test_hip_path_is_the_knee_path_of_the_knee_equivalent_angle():
    gain, shift = (0.25, 0.17, 0.28, 0.24), (44.7, 52.1, 66.1, 68.5)
    hip = SensorPath(SensorConfig(joint="hip", hip_gain=list(gain), hip_shift_deg=list(shift)))
    assert hip.config.hip_gain == gain  # lists (a JSON round trip) come back as tuples
    knee = SensorPath()
    rng = np.random.default_rng(4)
    hips = rng.uniform(-60, 90, size=(40, 3, 4))
    equiv = hip.knee_equivalent(hips)
    np.testing.assert_allclose(equiv, np.asarray(shift) + np.asarray(gain) * hips, rtol=0, atol=1e-12)
    assert knee.knee_equivalent(hips) is hips  # the knees are taken as they are
    s_h = hip.init_state(3, seeds=5, knee_deg=torch.as_tensor(equiv[0]))
    s_k = knee.init_state(3, seeds=5, knee_deg=torch.as_tensor(equiv[0]))
    _, v_h = _stream(hip, s_h, torch.as_tensor(equiv), learning=True)
    _, v_k = _stream(knee, s_k, torch.as_tensor(equiv), learning=True)
    assert torch.equal(v_h, v_k)
