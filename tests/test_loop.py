"""The closed loop: order of events, batching, disturbances, divergence, replays."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from tigrillo_lib import cpg, force, loop
from tigrillo_lib.snn.reservoir import ReservoirConfig

SMALL = ReservoirConfig(n_populations=18, neurons_per_population=10, neurons_per_input=8)
CFG = loop.LoopConfig(reservoir=SMALL)
# (not the textbook offsets 180/270/90: from the code's start phi = pi d they sit exactly on an
# equilibrium of the coupled oscillators where FL = FR and HL = HR forever, whatever the duties)
GAIT = cpg.CPGParams(amplitude_front_deg=40.0, amplitude_hind_deg=40.0, duty_front=0.7,
                     duty_hind=0.6, offset_front_deg=10.0, offset_hind_deg=0.0,
                     po_fr_deg=175.0, po_hl_deg=265.0, po_hr_deg=95.0)
TARGETS = cpg.targets(GAIT, 12.0, rate="50hz")[0]


def _run(cl, n, F=0.0, learn=True, **kw):
    st = cl.reset()
    return cl.run(st, TARGETS[: n + 1], np.full(n, F), np.full(n, learn), **kw)


@pytest.fixture(scope="module")
def loop1():
    return loop.ClosedLoop(CFG, seeds=[3])


def test_open_loop_commands_are_the_teacher_and_learning_tracks_it(loop1):
    st, tr = _run(loop1, 150)
    assert tr.status == "ok" and len(tr.frame) == 150
    cmd, tgt = tr.leg_array("command"), tr.leg_array("target")
    # F = 0: the command is the teacher, target + N(0, 2 deg^2)
    resid = cmd - tgt
    assert abs(resid.std() - np.sqrt(2.0)) < 0.15 and abs(resid.mean()) < 0.2
    assert st.step == 150 and st.rls.w.shape == (1, 18, 4)
    w0 = loop1.reset().rls.w
    assert not torch.equal(st.rls.w, w0)  # RLS learned
    # learning off: the weights stay bit for bit, and the readout is w . x
    st2, _ = _run(loop1, 20, learn=False)
    assert torch.equal(st2.rls.w, w0)


def test_same_seed_same_trace_and_batch_equals_singles():
    a = _run(loop.ClosedLoop(CFG, [5, 6]), 40)[1].frame
    b5 = _run(loop.ClosedLoop(CFG, [5]), 40)[1].frame
    b6 = _run(loop.ClosedLoop(CFG, [6]), 40)[1].frame
    cols = [c for c in a.columns if c not in ("learner",)]
    a5 = a[a.learner == 0].reset_index(drop=True)[cols]
    a6 = a[a.learner == 1].reset_index(drop=True)[cols]
    assert a5.equals(b5[cols]) and a6.equals(b6[cols])
    assert not np.allclose(a5["readout_FL"], a6["readout_FL"])
    again = _run(loop.ClosedLoop(CFG, [5, 6]), 40)[1].frame
    assert again.equals(a)


def test_the_command_is_force_motor_command_of_force_teacher():
    """The loop's teacher and motor command are force.teacher and force.motor_command, to
    the bit (the teacher noisy while learning, with LoopConfig's variance; clipped to the hip
    range), from a state that did not start at step 0."""
    from tigrillo_lib import counter_noise
    from tigrillo_lib.body import tigrillo as body

    cfg = dataclasses.replace(CFG, teacher_noise_var_deg2=0.7)
    cl = loop.ClosedLoop(cfg, seeds=[2, 4])
    st, _ = cl.run(cl.reset(), TARGETS[:21], np.zeros(20), np.ones(20, dtype=bool))
    n = 60
    F = np.linspace(0.0, 0.9, n)
    learn = np.arange(n) < 40  # the last 20 steps a replay: the teacher is the target
    _, tr = cl.run(st, TARGETS[20: 20 + n + 1], F, learn)
    keys = counter_noise.learner_keys([2, 4], "teacher")
    lo, hi = body.HIP_RANGE_DEG
    for k in range(n):
        rows = tr.frame[tr.frame["step"] == 21 + k]
        target, y, cmd = (rows[[f"{p}_{leg}" for leg in loop.LEGS]].to_numpy()
                          for p in ("target", "readout", "command"))
        f = force.teacher(target, counter_noise.uniform(keys, 20 + k, 8), 0.7) if learn[k] \
            else target
        want = np.minimum(np.maximum(force.motor_command(F[k], y, f), lo), hi)
        np.testing.assert_array_equal(cmd, want)


def test_the_command_can_mix_the_readout_after_the_rls_update():
    """``command_readout = "after_update"`` (the authors' script): the command mixes, and the
    trace records, ``w^T x`` with the weights RLS just updated. From one state, the first step's
    readout after the update is the one before it moved towards the teacher by RLS's gain:
    ``y_after - f = (y_before - f) / (1 + x^T P x)``, one factor in (0, 1) for all four legs.
    With RLS off the two settings are the same run, bit for bit; the command is always
    ``force.motor_command`` of the recorded readout; the overlapped network gives the
    sequential order's bits."""
    from tigrillo_lib.body import tigrillo as body

    before_cfg = dataclasses.replace(CFG, teacher_noise_var_deg2=0.0)  # teacher = target
    after_cfg = dataclasses.replace(before_cfg, command_readout="after_update")
    assert CFG.command_readout == "before_update"
    n, F = 30, np.linspace(0.2, 0.8, 30)
    runs = {}
    for name, cfg in (("before", before_cfg), ("after", after_cfg)):
        for overlap in (True, False):
            cl = loop.ClosedLoop(cfg, seeds=[1, 2], overlap=overlap)
            runs[name, overlap] = cl.run(cl.reset(), TARGETS[: n + 1], F, np.ones(n, bool))
            cl.close()
        assert runs[name, True][1].frame.equals(runs[name, False][1].frame)
    (s_b, tr_b), (_, tr_a) = runs["before", True], runs["after", True]
    legs = [f"readout_{leg}" for leg in loop.LEGS]
    tgt = tr_b.frame.loc[tr_b.frame.step == 1, [f"target_{leg}" for leg in loop.LEGS]].to_numpy()
    ratio = ((tr_a.frame.loc[tr_a.frame.step == 1, legs].to_numpy() - tgt)
             / (tr_b.frame.loc[tr_b.frame.step == 1, legs].to_numpy() - tgt))
    assert ((ratio > 0) & (ratio < 1)).all()
    np.testing.assert_allclose(ratio, ratio[:, :1].repeat(4, axis=1), rtol=1e-9)
    assert not tr_a.frame[legs].equals(tr_b.frame[legs])
    lo, hi = body.HIP_RANGE_DEG
    for tr in (tr_a, tr_b):  # teacher = target: the command mixes the recorded readout
        y, f = tr.frame[legs].to_numpy(), tr.frame[[f"target_{g}" for g in loop.LEGS]].to_numpy()
        want = np.minimum(np.maximum(force.motor_command(tr.frame["F"].to_numpy()[:, None], y, f),
                                     lo), hi)
        np.testing.assert_array_equal(tr.frame[[f"command_{g}" for g in loop.LEGS]].to_numpy(), want)
    # RLS off (a replay from the same learnt state): the same run either way
    replays = []
    for cfg, st in ((before_cfg, s_b), (after_cfg, s_b)):
        cl = loop.ClosedLoop(cfg, seeds=[1, 2])
        replays.append(cl.run(cl.reset(w=st.rls.w), TARGETS[: n + 1], F, np.zeros(n, bool))[1])
    assert replays[0].frame.equals(replays[1].frame)
    with pytest.raises(ValueError, match="LoopConfig.command_readout = 'later'; allowed: "
                                         "'before_update', 'after_update'"):
        loop.LoopConfig(reservoir=SMALL, command_readout="later")


def test_trace_is_tidy_and_timed(loop1):
    _, tr = _run(loop1, 10)
    f = tr.frame
    assert list(f["step"]) == list(range(1, 11))
    np.testing.assert_allclose(f["time_s"], np.arange(1, 11) * 0.02)
    for prefix in ("target", "readout", "command", "sensor", "knee", "hip"):
        assert all(f"{prefix}_{leg}" in f for leg in loop.LEGS)
    assert {"torso_x_m", "torso_upright", "phase", "F", "learning", "disturbance"} <= set(f)
    assert tr.timing.steps == 10 and tr.timing.network_s > 0


def test_schedule_arrays_follow_mixing_schedule():
    s = force.MixingSchedule(open_loop_s=1.0, ramp_s=1.0, test_s=0.5)
    F, learn, phase = loop.schedule_arrays(s)
    assert len(F) == s.total_steps == 125
    for k in (0, 49, 50, 51, 99, 100, 124):
        assert (F[k], learn[k]) == s.at_step(k)
    assert phase[49] == "open_loop" and phase[50] == "mixing" and phase[100] == "closed_loop"


def test_push_moves_the_torso_sideways(loop1):
    quiet = _run(loop1, 30)[1]
    pushed = _run(loop1, 30, disturbances=[loop.Push(0.1, 0.2, (0.0, 40.0, 0.0))])[1]
    dy = pushed.frame["torso_y_m"].iloc[-1] - quiet.frame["torso_y_m"].iloc[-1]
    assert dy > 0.01
    assert (pushed.frame["disturbance"] == "push").sum() == 10


def test_flip_lies_on_its_back_then_is_righted(loop1):
    _, tr = _run(loop1, 100, disturbances=[loop.Flip(0.4, 1.0)])
    up = tr.frame["torso_upright"].to_numpy()
    assert up[:15].min() > 0.8
    assert up[30:65].max() < -0.8  # on its back
    assert up[-20:].min() > 0.5  # set back upright


def test_lift_holds_the_torso_in_the_air(loop1):
    _, tr = _run(loop1, 60, disturbances=[loop.Lift(0.2, 0.6, height_m=0.1)])
    z = tr.frame["torso_z_m"].to_numpy()
    assert z[15:38].min() > z[:8].max() + 0.08
    assert np.ptp(z[15:38]) < 1e-9


def test_hold_legs_keeps_hips_still(loop1):
    _, tr = _run(loop1, 60, disturbances=[loop.HoldLegs(0.2, 0.6, ("FL", "HR"))])
    hips = tr.leg_array("hip")
    held = hips[11:40]
    assert np.ptp(held[:, 0]) < 1e-9 and np.ptp(held[:, 3]) < 1e-9
    assert np.ptp(held[:, 1]) > 1.0  # FR still follows the CPG


def test_sensors_cut_changes_the_network_not_the_body_reading(loop1):
    a = _run(loop1, 30)[1].frame
    b = _run(loop1, 30, sensors_cut=True)[1].frame
    # the open-loop body sees the same teacher, so knees agree; the network does not
    np.testing.assert_allclose(a["knee_FL"], b["knee_FL"])
    assert not np.allclose(a["readout_FL"], b["readout_FL"])


def test_divergence_stops_cleanly_with_time_and_trace(loop1):
    st = loop1.reset(w=torch.full((1, 18, 4), 1e6, dtype=torch.float64))
    F, L = loop.free_run_arrays(1.0)
    _, tr = loop1.run(st, TARGETS[:51], F, L)
    assert tr.status == "diverged" and tr.stopped_at_s == pytest.approx(0.02)
    assert "learner(s) [0]" in tr.reason and len(tr.frame) == 0


def test_masking_a_diverged_learner_leaves_the_others_as_they_were():
    """on_divergence="mask": learner 1 (weights that blow up as F rises) is masked out with the
    time it diverged; learner 0 runs on, its numbers those of a batch in which nobody
    diverges; the hips of learner 1 hold, its readout is NaN from then on."""
    cl = loop.ClosedLoop(CFG, [5, 6])
    n = 120
    F, L = np.linspace(0, 1, n), np.ones(n, dtype=bool)
    w_bad = cl.reset().rls.w.clone()  # learner 0 keeps its initial readout
    w_bad[1] = 3.0
    _, stop = cl.run(cl.reset(w=w_bad), TARGETS[: n + 1], F, L)
    assert stop.status == "diverged" and "learner(s) [1]" in stop.reason
    t_div = stop.stopped_at_s
    _, masked = cl.run(cl.reset(w=w_bad), TARGETS[: n + 1], F, L, on_divergence="mask")
    _, clean = cl.run(cl.reset(), TARGETS[: n + 1], F, L, on_divergence="mask")
    assert masked.status == "ok" and masked.diverged_at_s == {1: pytest.approx(t_div)}
    assert clean.diverged_at_s == {} and masked.learner_status(1) == "diverged"
    assert masked.learner_status(0) == "ok" and len(masked.frame) == 2 * n
    assert "learner 1" in masked.reason and "masked out" in masked.reason
    a, b = masked.learner(0), clean.learner(0)
    cols = [c for c in a.columns if c != "w_norm"]
    assert a[cols].equals(b[cols])  # the survivor never noticed
    bad = masked.learner(1)
    after = bad["time_s"] >= t_div - 1e-9
    assert after.any() and bad.loc[after, "readout_FL"].isna().all()
    assert bad.loc[~after, "readout_FL"].notna().all()
    held = bad.loc[after, [f"command_{leg}" for leg in loop.LEGS]].to_numpy()
    assert (held == held[0]).all()  # the hips hold the last command
    # every learner gone: the run stops as in "stop" mode
    w_all = torch.full((2, 18, 4), 3.0, dtype=torch.float64)
    _, gone = cl.run(cl.reset(w=w_all), TARGETS[: n + 1], F, L, on_divergence="mask")
    assert gone.status == "diverged" and gone.stopped_at_s is not None
    with pytest.raises(ValueError, match="on_divergence = 'skip'; allowed: 'stop', 'mask'"):
        cl.run(cl.reset(), TARGETS[:11], np.zeros(10), np.ones(10, dtype=bool), on_divergence="skip")


def test_snapshot_restore_branches_identically(loop1):
    st, _ = _run(loop1, 20)
    snap = loop1.snapshot(st)
    F, L = loop.free_run_arrays(0.4)
    a = loop1.run(loop1.restore(snap), TARGETS[20:41], F, L)[1].frame
    b = loop1.run(loop1.restore(snap), TARGETS[20:41], F, L)[1].frame
    assert a.equals(b)


def test_a_run_from_a_snapshot_is_the_run_that_would_have_gone_on(loop1):
    """The restored bodies carry the solver's warm start: the branch is, to the bit, the
    continuation (without it the contact solver starts cold and the state drifts by ~1e-10)."""
    st, _ = _run(loop1, 20)
    snap = loop1.snapshot(st)
    F, L = loop.free_run_arrays(0.4)
    on = loop1.run(st, TARGETS[20:41], F, L)[1].frame
    branch = loop1.run(loop1.restore(snap), TARGETS[20:41], F, L)[1].frame
    assert branch.equals(on)


def test_bad_input_gets_clear_errors(loop1):
    st = loop1.reset()
    with pytest.raises(ValueError, match="targets_deg"):
        loop1.run(st, TARGETS[:5], np.zeros(10), np.zeros(10, bool))
    with pytest.raises(ValueError, match="mixing"):
        loop1.run(st, TARGETS[:11], np.full(10, 1.5), np.zeros(10, bool))
    with pytest.raises(ValueError, match="control"):
        loop1.run(st, TARGETS[:11], np.zeros(10), np.zeros(10, bool), control=np.zeros((10, 2)))
    with pytest.raises(ValueError, match="Push.start_s"):
        loop.Push(-1.0)
    with pytest.raises(ValueError, match="HoldLegs.legs"):
        loop.HoldLegs(0.0, 1.0, ("XX",))
    with pytest.raises(ValueError, match="kind"):
        loop.disturbance_from_dict({"kind": "kick", "start_s": 1})
    with pytest.raises(ValueError, match="shape"):
        loop1.reset(w=torch.zeros(1, 5, 4))
    with pytest.raises(ValueError, match="seeds"):
        loop.ClosedLoop(CFG, seeds=[])


def test_loop_config_round_trips_through_json():
    import json

    cfg = loop.LoopConfig(reservoir=SMALL, rls=force.RLSConfig(alpha=10.0))
    back = loop.LoopConfig.from_dict(json.loads(json.dumps(cfg.as_dict())))
    assert back == cfg
    # every field away from its default comes back (a saved controller of the notebooks'
    # condition, tuned+lp4, must be replayed with its monitor filter)
    full = loop.LoopConfig(reservoir=SMALL, rls=force.RLSConfig(alpha=10.0),
                           sensors=loop.SensorConfig(impulse_prob=0.02),
                           body_variant={"knee_stiffness_scale": 1.2}, teacher_noise_var_deg2=0.5,
                           max_abs_readout_deg=200.0, monitor_filter_hz=4.0, monitor_filter_order=2,
                           command_readout="after_update")
    default = loop.LoopConfig()
    assert all(getattr(full, f.name) != getattr(default, f.name)
               for f in dataclasses.fields(loop.LoopConfig))
    assert loop.LoopConfig.from_dict(json.loads(json.dumps(full.as_dict()))) == full
    # a controller with hip sensors comes back with its map (lists in JSON, tuples again)
    hips = dataclasses.replace(cfg, sensors=loop.SensorConfig(
        joint="hip", hip_gain=(0.25, 0.17, 0.28, 0.24), hip_shift_deg=(44.7, 52.1, 66.1, 68.5)))
    assert loop.LoopConfig.from_dict(json.loads(json.dumps(hips.as_dict()))) == hips
    # an older file without the newer fields keeps their defaults; an unknown field is an error
    old = {k: v for k, v in cfg.as_dict().items() if not k.startswith("monitor_filter")}
    assert loop.LoopConfig.from_dict(old) == cfg
    with pytest.raises(ValueError, match="monitor_filter_hertz"):
        loop.LoopConfig.from_dict({**cfg.as_dict(), "monitor_filter_hertz": 4.0})


def test_a_loop_config_saved_with_the_impulse_half_width_reads_as_its_bounds():
    """Files saved before the impulse's bounds were fields have ``impulse_half_width`` w: it
    reads as the range (-w, w), which draws the numbers it always did."""
    cfg = loop.LoopConfig(reservoir=SMALL, sensors=loop.SensorConfig(impulse_low=-0.3,
                                                                     impulse_high=0.3))
    old = cfg.as_dict()
    old["sensors"] = {k: v for k, v in old["sensors"].items()
                      if k not in ("impulse_low", "impulse_high")}
    assert loop.LoopConfig.from_dict({**old, "sensors": {**old["sensors"],
                                                         "impulse_half_width": 0.3}}) == cfg
    default = loop.LoopConfig(reservoir=SMALL).as_dict()
    default["sensors"] = {**{k: v for k, v in default["sensors"].items()
                             if k not in ("impulse_low", "impulse_high")},
                          "impulse_half_width": 0.5}
    assert loop.LoopConfig.from_dict(default) == loop.LoopConfig(reservoir=SMALL)


# -- the network on its worker thread (ClosedLoop.overlap) gives the sequential order's bits ----

CTRL_CFG = loop.LoopConfig(reservoir=ReservoirConfig(n_populations=20, neurons_per_population=10,
                                                     neurons_per_input=8, n_control=2))


def _states_equal(a, b):
    def leaves(s):
        out = []
        for v in (s if isinstance(s, tuple) else (s,)):
            out += leaves(v) if isinstance(v, tuple) else [v]
        return out
    la, lb = leaves(a), leaves(b)
    assert len(la) == len(lb)
    for x, y in zip(la, lb, strict=True):
        if isinstance(x, torch.Tensor):
            assert x.dtype == y.dtype and torch.equal(x, y)
        elif isinstance(x, np.ndarray):
            assert np.array_equal(x, y)
        else:
            assert x == y


def _both(cfg, seeds, w=None, n=120, F=None, **kw):
    """The same run with the overlap on and off: (state, trace) of each."""
    out = []
    L = np.r_[np.ones(2 * (n // 3), bool), np.zeros(n - 2 * (n // 3), bool)]
    if F is None:
        F = np.r_[np.zeros(n // 3), np.linspace(0, 0.95, n // 3), np.ones(n - 2 * (n // 3))]
    for overlap in (True, False):
        cl = loop.ClosedLoop(cfg, seeds, overlap=overlap)
        st, tr = cl.run(cl.reset(w=w), TARGETS[: n + 1], F, L, **kw)
        st2, tr2 = cl.run(st, TARGETS[n: n + 21], np.ones(20), np.zeros(20, bool),
                          **{k: v[:20] for k, v in kw.items() if k == "control"})
        out.append((st, tr, st2, tr2, [ph.get_state().copy() for ph in cl.physics]))
        cl.close()
    return out


def test_overlap_gives_the_sequential_bits():
    dist = [loop.Push(0.3, 0.2), loop.HoldLegs(0.7, 0.3, ("FR",)), loop.Lift(1.2, 0.3),
            loop.Flip(1.7, 0.4)]
    ctrl = np.random.default_rng(2).uniform(-1, 1, (120, 2))
    for cfg, seeds, kw in ((CFG, [3], {"disturbances": dist}),
                           (CTRL_CFG, [5, 6], {"control": ctrl}),
                           (CFG, [4], {"sensors_cut": True})):
        (sa, ta, sa2, ta2, ba), (sb, tb, sb2, tb2, bb) = _both(cfg, seeds, **kw)
        assert ta.status == tb.status == "ok"
        assert ta.frame.equals(tb.frame) and ta2.frame.equals(tb2.frame)
        _states_equal(sa, sb)
        _states_equal(sa2, sb2)
        assert all(np.array_equal(x, y) for x, y in zip(ba, bb, strict=True))
        # the split: the four parts sum to the wall time; the worker's own time is kept
        assert ta.timing.network_busy_s > 0 and tb.timing.network_busy_s == tb.timing.network_s


def test_overlap_stops_on_divergence_like_the_sequential_order():
    w = torch.full((1, 18, 4), 3.0, dtype=torch.float64)
    (sa, ta, *_), (sb, tb, *_) = _both(CFG, [7], w=w, F=np.linspace(0, 1, 120))
    assert ta.status == tb.status == "diverged" and ta.stopped_at_s == tb.stopped_at_s
    assert ta.reason == tb.reason and ta.frame.equals(tb.frame)
    _states_equal(sa, sb)


def test_overlap_stops_on_a_physics_error_like_the_sequential_order(monkeypatch):
    from dm_control.rl import control as rl_control

    results = []
    for overlap in (True, False):
        cl = loop.ClosedLoop(CFG, [3, 4], overlap=overlap)
        st0 = cl.reset()
        calls = [0]
        real = cl.physics[1].check_divergence

        def failing(calls=calls, real=real):
            calls[0] += 1
            if calls[0] == 9:
                raise rl_control.PhysicsError("test: body 1 blew up")
            return real()

        cl.physics[1].check_divergence = failing
        st, tr = cl.run(st0, TARGETS[:31], np.zeros(30), np.ones(30, bool))
        results.append((st, tr))
        # the worker is free again: a next run works
        cl.physics[1].check_divergence = real
        assert cl.run(st, TARGETS[:3], np.zeros(2), np.ones(2, bool))[1].status == "ok"
        cl.close()
    (sa, ta), (sb, tb) = results
    assert ta.status == tb.status == "physics_error" and "blew up" in ta.reason
    assert ta.stopped_at_s == tb.stopped_at_s == pytest.approx(0.18) and len(ta.frame) == 2 * 8
    assert ta.frame.equals(tb.frame)
    _states_equal(sa, sb)


def test_an_error_in_the_network_window_propagates_and_the_loop_recovers():
    cl = loop.ClosedLoop(CFG, [3])
    real, calls = cl.net.run, [0]

    def failing(*a, **k):
        calls[0] += 1
        if calls[0] == 5:
            raise RuntimeError("test: network failed")
        return real(*a, **k)

    cl.net.run = failing
    with pytest.raises(RuntimeError, match="network failed"):
        cl.run(cl.reset(), TARGETS[:21], np.zeros(20), np.ones(20, bool))
    cl.net.run = real
    assert cl.run(cl.reset(), TARGETS[:11], np.zeros(10), np.ones(10, bool))[1].status == "ok"
    with pytest.raises(ValueError, match="overlap"):
        loop.ClosedLoop(CFG, [3], overlap=1)
    for bad in (0, 1.5, True):
        with pytest.raises(ValueError, match=rf"n_parts = {bad!r}; allowed: an integer >= 1"):
            loop.ClosedLoop(CFG, [3], n_parts=bad)


def test_the_thread_layout_is_chosen_by_the_batch_and_never_changes_a_result(loop1):
    """One network: split across the threads, in turn with the bodies; a batch: whole networks,
    on the worker thread. The single network split or not, the same bits."""
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        auto = loop.ClosedLoop(CFG, [3])
        assert (auto.n_parts, auto.overlap) == (2, False)
        batch = loop.ClosedLoop(CFG, [3, 4])
        assert (batch.n_parts, batch.overlap) == (1, True)
        forced = loop.ClosedLoop(CFG, [3], n_parts=1, overlap=True)
        a, b = _run(auto, 40, F=0.5)[1].frame, _run(forced, 40, F=0.5)[1].frame
    finally:
        torch.set_num_threads(threads)
    assert a.equals(b)  # (a batch equals its seeds alone: test_same_seed_same_trace_and_batch_equals_singles)


def test_recorded_body_columns_are_the_body_accessors(loop1):
    cl = loop.ClosedLoop(CFG, [3, 8])
    _, tr = _run(cl, 25, disturbances=[loop.Flip(0.1, 0.2)])
    for b, ph in enumerate(cl.physics):
        last = tr.learner(b).iloc[-1]
        assert np.array_equal(last[[f"hip_{leg}" for leg in loop.LEGS]].to_numpy(float),
                              ph.hip_angles_deg())
        assert np.array_equal(last[["torso_x_m", "torso_y_m", "torso_z_m"]].to_numpy(float),
                              ph.torso_position())
        assert np.array_equal(last[["torso_vx_mps", "torso_vy_mps", "torso_vz_mps"]]
                              .to_numpy(float), ph.torso_velocity())
        assert last["torso_upright"] == ph.torso_upright()
        assert np.array_equal(last[[f"knee_{leg}" for leg in loop.LEGS]].to_numpy(float),
                              ph.knee_angles_deg())


def test_the_kernel_team_is_the_callers_torch_thread_count():
    cl = loop.ClosedLoop(CFG, [3])
    seen = []
    real = cl.net.run

    def spy(*a, **k):
        seen.append((k.get("threads"), torch.get_num_threads()))
        return real(*a, **k)

    cl.net.run = spy
    before = torch.get_num_threads()
    try:
        for n in (2, 1):
            torch.set_num_threads(n)
            cl.run(cl.reset(), TARGETS[:4], np.zeros(3), np.ones(3, bool))
            assert [t for t, _ in seen[-3:]] == [n] * 3  # the kernel's team, explicitly
            assert torch.get_num_threads() == n  # the caller's setting is back after the run
    finally:
        torch.set_num_threads(before)
        cl.close()


def test_the_numbers_do_not_depend_on_the_thread_count():
    """The paper's scale, one learner, RLS on: one or two torch threads give the same trace (the
    loop's own torch math runs on one thread; the kernel's team does not change its bits)."""
    cfg = loop.LoopConfig(reservoir=ReservoirConfig())
    n = 100
    frames = []
    before = torch.get_num_threads()
    try:
        for threads in (1, 2):
            torch.set_num_threads(threads)
            cl = loop.ClosedLoop(cfg, [0])
            try:
                _, tr = cl.run(cl.reset(), TARGETS[: n + 1], np.zeros(n), np.ones(n, bool))
            finally:
                cl.close()
            frames.append(tr.frame)
    finally:
        torch.set_num_threads(before)
    a, b = frames
    assert a.equals(b)
    assert a["readout_FL"].abs().max() > 0  # the readout learned something


def test_run_leaves_the_callers_network_state_alone(loop1):
    st = loop1.reset()
    before = [t.clone() for t in (*st.net.neurons, st.net.raster, st.net.noise_pA)]
    after_run, _ = loop1.run(st, TARGETS[:6], np.zeros(5), np.ones(5, bool))
    now = (*st.net.neurons, st.net.raster, st.net.noise_pA)
    assert all(torch.equal(x, y) for x, y in zip(before, now, strict=True))
    assert after_run.net.t_step == st.net.t_step + 5 * 20


def test_monitor_filter_low_passes_the_state_the_readout_sees():
    """The readout with the monitor filter is the filter of the readout without it (a fixed
    readout and a teacher replay: the same bodies and network, a linear filter)."""
    import scipy.signal

    w = torch.randn(1, 18, 4, dtype=torch.float64, generator=torch.Generator().manual_seed(0))
    runs = {}
    for hz in (None, 3.0):
        cl = loop.ClosedLoop(loop.LoopConfig(reservoir=SMALL, monitor_filter_hz=hz), [4])
        st, tr = cl.run(cl.reset(w), TARGETS[:61], np.zeros(60), np.zeros(60, bool))
        runs[hz] = (st, tr.leg_array("readout"))
        assert (st.monitor_filter is None) == (hz is None)
    raw, filt = runs[None][1], runs[3.0][1]
    lp = cl.monitor_filter
    ref = scipy.signal.lfilter(lp.b, lp.a, raw, axis=0, zi=lp.zi.numpy()[:, None] * raw[0])[0]
    assert np.allclose(filt, ref, rtol=0, atol=1e-9) and not np.allclose(filt, raw, atol=1e-3)
    # a run cut in two equals the whole run (the filter state is in the loop state), overlap or not
    cl = loop.ClosedLoop(loop.LoopConfig(reservoir=SMALL, monitor_filter_hz=3.0), [4], overlap=False)
    st = cl.reset(w)
    st, a = cl.run(st, TARGETS[:31], np.zeros(30), np.zeros(30, bool))
    st, b = cl.run(st, TARGETS[30:61], np.zeros(30), np.zeros(30, bool))
    assert np.array_equal(np.concatenate([a.leg_array("readout"), b.leg_array("readout")]), filt)
    for bad in (0.0, 25.0, "3"):
        with pytest.raises(ValueError, match="monitor_filter_hz"):
            loop.LoopConfig(reservoir=SMALL, monitor_filter_hz=bad)


def test_hip_sensors_read_the_hips_and_the_trace_still_records_the_knees():
    gain, shift = (0.25, 0.17, 0.28, 0.24), (44.7, 52.1, 66.1, 68.5)
    cfg = dataclasses.replace(CFG, sensors=loop.SensorConfig(joint="hip", hip_gain=gain,
                                                             hip_shift_deg=shift))
    hip_cl, knee_cl = loop.ClosedLoop(cfg, [3]), loop.ClosedLoop(CFG, [3])
    _, tr = _run(hip_cl, 40, learn=False)
    _, tr_k = _run(knee_cl, 40, learn=False)
    # F = 0, no learning: the bodies move the same whatever the sensors read
    for col in ("hip", "knee"):
        np.testing.assert_array_equal(tr.leg_array(col), tr_k.leg_array(col))
    # the sensor values are the sensor path of the hips' knee-equivalent angles, step by step
    path = loop.SensorPath(cfg.sensors)
    equiv = torch.as_tensor(shift) + torch.as_tensor(gain) * torch.from_numpy(tr.leg_array("hip").copy())
    home = hip_cl.reset()  # the path starts from the home pose's hips, as the run did
    state, want = home.sensors, []
    for row in equiv:
        state, v = path.step(state, row[None], learning=False)
        want.append(v[0])
    np.testing.assert_allclose(tr.leg_array("sensor"), torch.stack(want).numpy(), atol=1e-12)
    assert not np.allclose(tr.leg_array("sensor"), tr_k.leg_array("sensor"))
