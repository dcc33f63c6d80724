"""Tests of tigrillo_lib.force: batched RLS, divergence checks, readout files, mixing schedule."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from tigrillo_lib import force
from tigrillo_lib.force import MixingSchedule, RLSConfig, init_rls, rls_step


@pytest.fixture(autouse=True)
def one_thread():
    """Many small per-step ops: one thread avoids contention on the shared cores (up to 10x
    faster here under load); no result below depends on the thread count."""
    old = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(old)


def _linear_problem(T=400, N=30, M=4, seed=1, scale=10.0, noise=0.1):
    g = torch.Generator().manual_seed(seed)
    X = scale * torch.randn(T, N, generator=g, dtype=torch.float64) - 20.0  # mV-like, offset
    w_true = torch.randn(N, M, generator=g, dtype=torch.float64)
    F = X @ w_true + noise * torch.randn(T, M, generator=g, dtype=torch.float64)
    return X, F


def _run(state, X, F, learn=True):
    ys = []
    for t in range(X.shape[0]):
        state, y, _ = rls_step(state, X[t : t + 1].expand(state.w.shape[0], -1),
                               F[t : t + 1].expand(state.w.shape[0], -1), learn)
        ys.append(y)
    return state, torch.stack(ys, 1)


@pytest.mark.parametrize("alpha", [10.0, 50.0])
def test_rls_equals_ridge_about_initial_weights(alpha):
    X, F = _linear_problem()
    cfg = RLSConfig(alpha=alpha)
    s0 = init_rls(cfg, n_inputs=X.shape[1], n_outputs=4, seeds=[3])
    s, _ = _run(s0, X, F)
    w0 = s0.w[0]
    A = alpha * torch.eye(X.shape[1], dtype=torch.float64) + X.T @ X
    w_ridge = torch.linalg.solve(A, alpha * w0 + X.T @ F)
    assert torch.allclose(s.w[0], w_ridge, rtol=0, atol=1e-8 * w_ridge.abs().max())
    assert torch.allclose(s.P[0], torch.linalg.inv(A), rtol=1e-7, atol=1e-12)
    # the recursion never saw the ridge solution: the initial weights really were different
    assert (s0.w[0] - w_ridge).abs().max() > 0.1


def test_error_is_taken_before_the_update():
    X, F = _linear_problem(T=5)
    s0 = init_rls(RLSConfig(), X.shape[1], 4, seeds=[0])
    s1, y, e = rls_step(s0, X[:1], F[:1])
    assert torch.allclose(y, X[:1] @ s0.w[0])
    assert torch.allclose(e, X[:1] @ s0.w[0] - F[:1])
    assert not torch.allclose(s1.w, s0.w)


def test_p_stays_symmetric_positive_definite_over_many_updates():
    g = torch.Generator().manual_seed(5)
    N = 40
    # correlated inputs of monitor-potential size: a hard case for the rank-1 downdate
    mix = torch.randn(N, 6, generator=g, dtype=torch.float64)
    s = init_rls(RLSConfig(alpha=10.0), N, 4, seeds=[0, 1])
    for _ in range(2000):
        x = (torch.randn(2, 6, generator=g, dtype=torch.float64) @ mix.T) * 15.0 - 30.0
        x = x + 0.01 * torch.randn(2, N, generator=g, dtype=torch.float64)
        s, _, _ = rls_step(s, x, torch.zeros(2, 4, dtype=torch.float64))
    assert torch.equal(s.P, s.P.transpose(1, 2))  # exactly symmetric
    eig = torch.linalg.eigvalsh(s.P)
    assert eig.min() > 0
    assert not force.check_divergence(s).any


def test_batched_learners_equal_single_ones():
    X, F = _linear_problem(T=120, N=25)
    cfg = RLSConfig(alpha=50.0)
    g = torch.Generator().manual_seed(9)
    Xb = X.unsqueeze(0) + torch.randn(3, *X.shape, generator=g, dtype=torch.float64)
    seeds = [11, 12, 13]
    sb = init_rls(cfg, 25, 4, seeds=seeds)
    for t in range(X.shape[0]):
        sb, _, _ = rls_step(sb, Xb[:, t], F[t].expand(3, -1))
    for b, seed in enumerate(seeds):
        s1 = init_rls(cfg, 25, 4, seeds=[seed])
        for t in range(X.shape[0]):
            s1, _, _ = rls_step(s1, Xb[b, t : t + 1], F[t : t + 1])
        assert torch.allclose(sb.w[b], s1.w[0], rtol=0, atol=1e-12)
        assert torch.allclose(sb.P[b], s1.P[0], rtol=0, atol=1e-15)


def test_learn_mask_freezes_masked_learners_exactly():
    X, F = _linear_problem(T=30, N=10)
    s0 = init_rls(RLSConfig(), 10, 4, seeds=[0, 1, 2])
    mask = torch.tensor([True, False, True])
    s, y = _run(s0, X, F, learn=mask)
    assert torch.equal(s.w[1], s0.w[1]) and torch.equal(s.P[1], s0.P[1])
    assert not torch.equal(s.w[0], s0.w[0]) and not torch.equal(s.w[2], s0.w[2])
    sf, _ = _run(s0, X, F, learn=False)
    assert torch.equal(sf.w, s0.w) and torch.equal(sf.P, s0.P)
    st, _ = _run(s0, X, F, learn=True)
    assert torch.equal(st.w[0], s.w[0])


def test_rls_step_is_pure():
    X, F = _linear_problem(T=2, N=8)
    s0 = init_rls(RLSConfig(), 8, 4, seeds=[0])
    w_copy, P_copy = s0.w.clone(), s0.P.clone()
    rls_step(s0, X[:1], F[:1])
    assert torch.equal(s0.w, w_copy) and torch.equal(s0.P, P_copy)


def test_init_weights_seeded_and_scaled():
    cfg = RLSConfig(w_init_scale=0.1)
    a = init_rls(cfg, 300, 4, seeds=[0, 1])
    b = init_rls(cfg, 300, 4, seeds=[1])
    assert torch.equal(a.w[1], b.w[0])
    assert not torch.equal(a.w[0], a.w[1])
    assert abs(float(a.w.std()) - 0.1) < 0.01
    assert torch.equal(a.P[0], torch.eye(300, dtype=torch.float64) / 50.0)
    c = init_rls(cfg, 10, 4, seeds=5, n_learners=3)
    assert torch.equal(c.w[0], init_rls(cfg, 10, 4, seeds=[5]).w[0])
    assert init_rls(RLSConfig(dtype="float32"), 10, 4).P.dtype == torch.float32


def test_readout_matches_matrix_product():
    s = init_rls(RLSConfig(), 12, 4, seeds=[0, 1])
    x = torch.randn(2, 12, dtype=torch.float64)
    y = force.readout(s.w, x)
    assert torch.allclose(y[1], x[1] @ s.w[1])


@pytest.mark.parametrize(
    "kwargs, field",
    [({"alpha": 0.0}, "alpha"), ({"alpha": float("nan")}, "alpha"),
     ({"w_init_scale": -1.0}, "w_init_scale"), ({"dtype": "float16"}, "dtype")],
)
def test_rls_config_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        RLSConfig(**kwargs)


def test_init_rls_bad_input():
    with pytest.raises(ValueError, match="n_inputs"):
        init_rls(RLSConfig(), 0, 4)
    with pytest.raises(ValueError, match="seeds"):
        init_rls(RLSConfig(), 5, 4, seeds=[0, 1], n_learners=3)


def test_divergence_detection_names_learners_and_reasons():
    s = init_rls(RLSConfig(), 6, 4, seeds=[0, 1, 2, 3])
    w = s.w.clone()
    w[1, 2, 0] = float("nan")
    P = s.P.clone()
    P[2, 0, 0] = -1.0
    y = torch.zeros(4, 4, dtype=torch.float64)
    y[3, 1] = 1e4
    rep = force.check_divergence(force.RLSState(w, P), y=y, max_abs_readout=360.0)
    assert rep.indices() == [1, 2, 3]
    assert rep.diverged.tolist() == [False, True, True, True]
    assert any("NaN" in r for r in rep.reasons[1])
    assert any("positive definite" in r for r in rep.reasons[2])
    assert any("readout" in r and "1e+04" in r for r in rep.reasons[3])
    assert not force.check_divergence(s, y=torch.zeros(4, 4)).any
    y[0, 0] = float("inf")
    assert "readout is inf" in force.check_divergence(s, y=y).reasons[0]


def test_save_load_round_trip(tmp_path):
    X, F = _linear_problem(T=20, N=16)
    cfg = RLSConfig(alpha=10.0)
    s = init_rls(cfg, 16, 4, seeds=[4, 5])
    s, _ = _run(s, X, F)
    npz, js = force.save_readout(tmp_path / "walk", s, cfg, seeds=[4, 5], include_p=True,
                                 extra={"gait": "walking"})
    assert npz.exists() and js.exists()
    meta = json.loads(js.read_text())
    assert meta["n_inputs"] == 16 and meta["seeds"] == [4, 5] and meta["extra"]["gait"] == "walking"
    got = force.load_readout(tmp_path / "walk.npz", n_inputs=16, n_outputs=4, n_learners=2)
    assert torch.equal(got.w, s.w) and torch.equal(got.P, s.P)
    assert got.config == cfg
    # weights only
    force.save_readout(tmp_path / "w_only", s.w, cfg, seeds=[4, 5])
    assert force.load_readout(tmp_path / "w_only").P is None
    # no pickles inside
    with np.load(npz, allow_pickle=False) as d:
        assert sorted(d.files) == ["P", "w"]


def test_load_size_mismatch_and_bad_files(tmp_path):
    cfg = RLSConfig()
    s = init_rls(cfg, 300, 4, seeds=[0])
    force.save_readout(tmp_path / "r", s, cfg, seeds=[0])
    with pytest.raises(ValueError, match="n_inputs = 300, expected 600"):
        force.load_readout(tmp_path / "r", n_inputs=600)
    with pytest.raises(ValueError, match="n_outputs"):
        force.load_readout(tmp_path / "r", n_outputs=2)
    with pytest.raises(FileNotFoundError, match="missing"):
        force.load_readout(tmp_path / "nothing")
    (tmp_path / "r.json").write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        force.load_readout(tmp_path / "r")
    (tmp_path / "r.json").write_text(json.dumps({"format_version": 1}))
    with pytest.raises(ValueError, match="lacks the field"):
        force.load_readout(tmp_path / "r")
    force.save_readout(tmp_path / "r", s, cfg, seeds=[0])
    (tmp_path / "r.npz").write_bytes(b"garbage")
    with pytest.raises(ValueError, match="do not match"):
        force.load_readout(tmp_path / "r")
    meta = json.loads((tmp_path / "r.json").read_text())
    del meta["arrays_sha256"]
    (tmp_path / "r.json").write_text(json.dumps(meta))
    with pytest.raises(ValueError, match="cannot be read"):
        force.load_readout(tmp_path / "r")
    # another save's arrays beside this description: refused
    force.save_readout(tmp_path / "a", s, cfg, seeds=[0])
    force.save_readout(tmp_path / "b", init_rls(cfg, 300, 4, seeds=[1]), cfg, seeds=[1])
    (tmp_path / "a.npz").write_bytes((tmp_path / "b.npz").read_bytes())
    with pytest.raises(ValueError, match="sha256"):
        force.load_readout(tmp_path / "a")


def test_readout_names_keep_inner_dots(tmp_path):
    cfg = RLSConfig()
    s = init_rls(cfg, 5, 4, seeds=[0])
    npz, js = force.save_readout(tmp_path / "walk.alpha10", s, cfg, seeds=[0])
    assert npz.name == "walk.alpha10.npz" and js.name == "walk.alpha10.json"
    assert torch.equal(force.load_readout(tmp_path / "walk.alpha10.json").w, s.w)


# ---- mixing schedule -----------------------------------------------------------------------


def test_schedule_boundaries_by_time():
    sch = MixingSchedule()  # 40 s open loop, 40 s ramp to 0.95, 30 s test
    eps = 1e-6
    assert sch.phase_name(0.0) == "open_loop" and sch.mixing(0.0) == 0.0 and sch.learning(0.0)
    assert sch.phase_name(40 - eps) == "open_loop" and sch.mixing(40 - eps) == 0.0
    assert sch.phase_name(40.0) == "mixing" and sch.mixing(40.0) == 0.0 and sch.learning(40.0)
    assert sch.mixing(40 + 1e-3) == pytest.approx(0.95 * 1e-3 / 40)
    assert sch.mixing(60.0) == pytest.approx(0.475)
    assert sch.phase_name(80 - eps) == "mixing" and sch.learning(80 - eps)
    assert sch.mixing(80 - eps) == pytest.approx(0.95, abs=1e-6) and sch.mixing(80 - eps) < 0.95
    assert sch.phase_name(80.0) == "closed_loop" and sch.mixing(80.0) == 1.0
    assert sch.learning(80.0) is False
    assert sch.phase_name(500.0) == "closed_loop"
    assert sch.total_s == 110.0 and sch.total_steps == 5500


def test_schedule_vectorised_and_steps_agree():
    sch = MixingSchedule()
    t = sch.times_s()
    F, learn, names = sch.mixing(t), sch.learning(t), sch.phase_name(t)
    assert F.shape == t.shape and learn.dtype == bool and names.shape == t.shape
    steps = [sch.at_step(k) for k in range(sch.total_steps)]
    F_steps = np.array([s[0] for s in steps])
    assert np.allclose(F, F_steps, rtol=0, atol=1e-12)  # the ramp: rounding apart
    assert np.array_equal(F == 0, F_steps == 0) and np.array_equal(F == 1, F_steps == 1)
    assert np.array_equal(learn, [s[1] for s in steps])
    assert names[1999] == "open_loop" and names[2000] == "mixing"
    assert names[3999] == "mixing" and names[4000] == "closed_loop"
    assert sch.at_step(2000) == (0.0, True)
    assert sch.at_step(3999) == (pytest.approx(0.95 * 1999 / 2000), True)
    assert sch.at_step(4000) == (1.0, False)
    assert np.all(np.diff(F[2000:4000]) > 0)  # strictly rising ramp
    assert learn.sum() == 4000


@pytest.mark.parametrize(
    "kwargs, field",
    [({"open_loop_s": -1.0}, "open_loop_s"), ({"f_max": 1.5}, "f_max"),
     ({"dt_s": 0.0}, "dt_s"), ({"ramp_s": 40.01}, "ramp_s"),
     ({"teacher_noise_var_deg2": float("inf")}, "teacher_noise_var_deg2")],
)
def test_schedule_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        MixingSchedule(**kwargs)


def test_schedule_rejects_negative_time():
    with pytest.raises(ValueError, match="time"):
        MixingSchedule().mixing(np.array([1.0, -0.5]))
    with pytest.raises(ValueError, match="step"):
        MixingSchedule().at_step(-1)


def test_teacher_noise_and_motor_command():
    from tigrillo_lib import counter_noise

    sch = MixingSchedule()
    keys = counter_noise.learner_keys([0, 1, 2], "teacher")
    target = torch.full((3, 4), 10.0, dtype=torch.float64)
    f = torch.stack([sch.teacher(target, keys, k) for k in range(3000)])
    f2 = torch.stack([sch.teacher(target[1:2], keys[1:2], k) for k in range(3000)])
    assert torch.equal(f[:, 1:2], f2)  # per learner, independent of the batch
    assert float((f - 10.0).var()) == pytest.approx(2.0, rel=0.05)  # N(0, 2 deg^2)
    assert float((f - 10.0).mean()) == pytest.approx(0.0, abs=0.05)
    assert not torch.equal(f[:, 0], f[:, 1])
    with pytest.raises(ValueError, match="target"):
        sch.teacher(torch.zeros(2, 4), keys, 0)
    r = torch.full((3, 4), 30.0, dtype=torch.float64)
    te = torch.full((3, 4), 10.0, dtype=torch.float64)
    assert torch.allclose(force.motor_command(0.0, r, te), te)
    assert torch.allclose(force.motor_command(1.0, r, te), r)
    u = force.motor_command(torch.tensor([0.0, 0.5, 0.95]), r, te)
    assert torch.allclose(u[:, 0], torch.tensor([10.0, 20.0, 29.0], dtype=torch.float64))


def test_teacher_is_one_function_for_arrays_and_tensors():
    from tigrillo_lib import counter_noise

    keys = counter_noise.learner_keys([0, 1], "teacher")
    target = np.full((2, 4), 10.0)
    u = counter_noise.uniform(keys, 7, 8)
    f_np = force.teacher(target, u, 2.0)
    f_t = force.teacher(torch.from_numpy(target), u, 2.0)
    assert isinstance(f_np, np.ndarray) and isinstance(f_t, torch.Tensor)
    np.testing.assert_array_equal(f_np, f_t.numpy())
    # the schedule's teacher is this function on that step's uniforms, to the bit
    np.testing.assert_array_equal(
        MixingSchedule(teacher_noise_var_deg2=0.5).teacher(torch.from_numpy(target), keys, 7),
        force.teacher(target, u, 0.5))
    np.testing.assert_array_equal(force.teacher(target, u, 0.0), target)
    assert force.TEACHER_NOISE_VAR_DEG2 == MixingSchedule().teacher_noise_var_deg2 == 2.0


def test_motor_command_on_arrays_is_the_tensors():
    g = np.random.default_rng(0)
    y, f = g.normal(size=(3, 4)) * 30, g.normal(size=(3, 4)) * 30
    for F in (0.0, np.float64(0.37), 1.0):
        u = force.motor_command(F, y, f)
        assert isinstance(u, np.ndarray)
        np.testing.assert_array_equal(u, F * y + (1.0 - F) * f)
        np.testing.assert_array_equal(
            u, force.motor_command(float(F), torch.from_numpy(y), torch.from_numpy(f)).numpy())
    Fb = np.array([0.0, 0.5, 1.0])
    np.testing.assert_array_equal(force.motor_command(Fb, y, f)[:, 2],
                                  Fb * y[:, 2] + (1.0 - Fb) * f[:, 2])


def test_closed_learning_phase_of_the_schedule():
    """closed_learn_s: F = 1 with learning on after the ramp; 0 s is the paper's schedule."""
    s = MixingSchedule(closed_learn_s=10.0)
    assert s.phase_name(80.0) == "closed_loop_learning" and s.mixing(80.0) == 1.0
    assert s.learning(90 - 1e-6) and s.learning(90.0) is False
    assert s.phase_name(90.0) == "closed_loop" and s.total_s == 120.0
    assert (s.closed_learn_steps, s.learn_steps, s.total_steps) == (500, 4500, 6000)
    assert s.at_step(3999)[1] and s.at_step(4000) == (1.0, True) and s.at_step(4500) == (1.0, False)
    paper = MixingSchedule()
    assert paper.closed_learn_s == 0.0 and paper.learn_end_s == paper.ramp_end_s == 80.0
    assert paper.learning(80.0) is False and paper.at_step(4000) == (1.0, False)
    with pytest.raises(ValueError, match=r"MixingSchedule\.closed_learn_s"):
        MixingSchedule(closed_learn_s=0.011)
    with pytest.raises(ValueError, match=r"MixingSchedule\.closed_learn_s"):
        MixingSchedule(closed_learn_s=True)


def test_readout_agrees_with_the_reservoir_readout_potential():
    from tigrillo_lib.snn.reservoir import Reservoir

    s = init_rls(RLSConfig(), 12, 4, seeds=[0, 1])
    x = torch.randn(2, 12, dtype=torch.float64)
    assert torch.allclose(force.readout(s.w, x), Reservoir.readout_potential(s.w.transpose(1, 2), x))


def test_learn_flag_accepts_numpy_bools():
    X, F = _linear_problem(T=3, N=6)
    s0 = init_rls(RLSConfig(), 6, 4, seeds=[0])
    s1, _, _ = rls_step(s0, X[:1], F[:1], np.bool_(False))
    assert s1 is s0
    s2, _, _ = rls_step(s0, X[:1], F[:1], np.bool_(True))
    assert not torch.equal(s2.w, s0.w)
    s3, _, _ = rls_step(s0, X[:1], F[:1], torch.tensor(True))
    assert torch.equal(s3.w, s2.w)


def test_force_with_mixing_learns_a_free_running_four_leg_rhythm():
    """Integration: a small rate reservoir with motor feedback (a stand-in for the spiking one)
    learns the four-leg walking rhythm under the schedule and keeps it in closed loop."""
    from tigrillo_lib import counter_noise, metrics

    fs, f0, N, seeds = 50.0, 1.44, 200, [0, 1]
    g = torch.Generator().manual_seed(1)
    W = torch.randn(N, N, generator=g, dtype=torch.float64) * 1.2 / np.sqrt(N)
    W_fb = 0.05 * torch.randn(N, 4, generator=g, dtype=torch.float64)
    sch = MixingSchedule(open_loop_s=10.0, ramp_s=10.0, test_s=20.0)
    t = np.arange(sch.total_steps) / fs
    lags = np.radians([0.0, 180.0, 270.0, 90.0])
    target = torch.from_numpy(20 * np.cos(2 * np.pi * f0 * t[:, None] - lags) + 10.0)
    state = init_rls(RLSConfig(alpha=1.0), N, 4, seeds=seeds)
    keys = counter_noise.learner_keys(seeds, "teacher")
    x = torch.zeros(2, N, dtype=torch.float64)
    u = target[:1].expand(2, -1)
    ys = []
    for k in range(sch.total_steps):
        x = 0.7 * x + 0.3 * torch.tanh(x @ W.T + (u - 10.0) @ W_fb.T)
        F, learn = sch.at_step(k)
        teacher = sch.teacher(target[k : k + 1].expand(2, -1), keys, k)
        state, y, _ = rls_step(state, x, teacher, learn, inplace=True)
        u = force.motor_command(F, y, teacher)
        ys.append(y.clone())
        if k == sch.learn_steps - 1:
            w_learned = state.w.clone()
    assert torch.equal(state.w, w_learned)  # learning off in closed loop
    ys = torch.stack(ys, 1).numpy()
    test = slice(sch.learn_steps, None)
    for b in range(2):
        free = ys[b, test]
        assert metrics.dominant_frequency_hz(free[:, 0], fs) == pytest.approx(f0, rel=0.01)
        assert metrics.phase_aligned_nrmse(free, target.numpy()[test], fs).value < 0.15
        rel = metrics.gait_phase_relations(free, fs)
        for key, want in (("FL-FR", 180.0), ("FL-HL", 270.0), ("FL-HR", 90.0)):
            assert rel[key] == pytest.approx(want, abs=5.0)


def test_rls_step_takes_the_callers_readout_as_y_before():
    a = force.init_rls(force.RLSConfig(), 30, 4, [1, 2])
    b = force.RLSState(a.w.clone(), a.P.clone())
    g = torch.Generator().manual_seed(3)
    for _ in range(20):
        x = torch.randn(2, 30, generator=g, dtype=torch.float64)
        f = torch.randn(2, 4, generator=g, dtype=torch.float64)
        a, ya, ea = force.rls_step(a, x, f, True, inplace=True)
        y = force.readout(b.w, x)
        b, yb, eb = force.rls_step(b, x, f, True, inplace=True, y_before=y)
        assert torch.equal(ya, yb) and torch.equal(ea, eb)
    assert torch.equal(a.w, b.w) and torch.equal(a.P, b.P)
