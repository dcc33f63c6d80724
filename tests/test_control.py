"""Control schedules, piecewise CPG targets and the two control experiments (tiny sizes)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import torch

from tigrillo_lib import control, cpg, loop, metrics
from tigrillo_lib.control import ControlSchedule
from tigrillo_lib.snn.reservoir import ReservoirConfig

FS = 50.0
WALK = cpg.CPGParams(amplitude_front_deg=40.0, amplitude_hind_deg=40.0, duty_front=0.7,
                     duty_hind=0.6, offset_front_deg=10.0, offset_hind_deg=0.0,
                     po_fr_deg=175.0, po_hl_deg=265.0, po_hr_deg=95.0)
# not the textbook 180/270/90 (or 180/180 for the bound): from the code's initial state
# phi_i = pi d_i those are an unstable equilibrium of the coupling (FL = FR stay together)
BOUND = cpg.CPGParams(amplitude_front_deg=35.0, amplitude_hind_deg=45.0, duty_front=0.5,
                      duty_hind=0.55, offset_front_deg=0.0, offset_hind_deg=5.0,
                      po_fr_deg=0.0, po_hl_deg=170.0, po_hr_deg=170.0, gait="bounding")
TEST_GAITS = {"walking": WALK, "bounding": BOUND}  # written by the gait_dir fixture (conftest)
TINY = loop.LoopConfig(reservoir=ReservoirConfig(n_populations=9, neurons_per_population=10,
                                                 neurons_per_input=8, n_control=1))


@pytest.fixture(scope="module", autouse=True)
def _threads():
    n = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(n)


# ---------------------------------------------------------------------------------------------
# schedules


def test_schedule_levels_boundaries_and_array():
    s = ControlSchedule(((0.0, 1.0), ("fast", 0.5), (2, 0.04)), level_names={"fast": 3.0})
    np.testing.assert_array_equal(s.values, [0.0, 3.0, 2.0])
    np.testing.assert_array_equal(s.block_steps, [50, 25, 2])
    np.testing.assert_array_equal(s.boundaries_steps, [0, 50, 75, 77])
    np.testing.assert_allclose(s.boundaries_s, [0.0, 1.0, 1.5, 1.54])
    a = s.array()
    assert a.shape == (77, 1) and s.total_steps == 77
    assert (a[:50] == 0).all() and (a[50:75] == 3).all() and (a[75:] == 2).all()
    assert s.labels == ["0", "fast", "2"]
    f = ControlSchedule.from_levels([1, 2], [0.2, 0.4])
    np.testing.assert_array_equal(f.block_steps, [10, 20])


@pytest.mark.parametrize("kw, match", [
    ({"blocks": ()}, "empty"),
    ({"blocks": "walk"}, "sequence of"),
    ({"blocks": ((0.0, 1.0, 2.0),)}, r"blocks\[0\]"),
    ({"blocks": (0.0, 1.0)}, r"blocks\[0\]"),
    ({"blocks": (("trot", 1.0),), "level_names": {"walk": 0.0}}, "unknown.*'walk'"),
    ({"blocks": ((float("nan"), 1.0),)}, "level"),
    ({"blocks": ((0.0, 0.03),)}, "whole number of 20 ms"),
    ({"blocks": ((0.0, -1.0),)}, "duration_s"),
    ({"blocks": ((0.0, 1.0),), "trained_range": (2.0, 1.0)}, "trained_range"),
    ({"blocks": ((0.0, 1.0),), "level_names": {"a": "x"}}, "level_names"),
])
def test_schedule_validation(kw, match):
    with pytest.raises(ValueError, match=match):
        ControlSchedule(**kw)


def test_from_levels_needs_one_duration_per_level():
    with pytest.raises(ValueError, match="one per level"):
        ControlSchedule.from_levels([0, 1, 2], [1.0, 1.0])


def test_out_of_range_flag_on_schedule_and_frame():
    s = ControlSchedule.from_levels([-1.0, 0.0, 2.0, 4.0, 4.5], 0.04, trained_range=(0.0, 4.0))
    np.testing.assert_array_equal(s.block_out_of_range(), [True, False, False, False, True])
    np.testing.assert_array_equal(s.out_of_range(), np.repeat([1, 0, 0, 0, 1], 2).astype(bool))
    fr = pd.DataFrame({"control_0": s.array()[:, 0]})
    control.flag_out_of_range(fr, s.trained_range)
    assert fr["control_out_of_range"].dtype == bool
    np.testing.assert_array_equal(fr["control_out_of_range"], s.out_of_range())
    assert not ControlSchedule.from_levels([9.0], 0.02).out_of_range().any()  # no range: all in


# ---------------------------------------------------------------------------------------------
# targets across blocks


def test_multi_frequency_targets_are_phase_continuous():
    freqs, dur = (1.0, 1.5, 2.0), 6.0
    pt = control.piecewise_cpg_targets([(WALK.with_frequency(f), dur) for f in freqs])
    tg = pt.targets_deg
    assert tg.shape == (3 * 300 + 1, 4)
    np.testing.assert_array_equal(pt.block_starts_steps, [0, 300, 600, 900])
    for i, f in enumerate(freqs):  # frequency per block by FFT (after 1 s of settling)
        blk = tg[300 * i + 50: 300 * (i + 1)]
        assert abs(metrics.dominant_frequency_hz(blk[:, 0], FS) - f) < 0.02 * f
        assert metrics.circular_distance_deg(
            metrics.phase_difference_deg(blk[:, 0], blk[:, 1], FS), 180.0) < 10
    # no jump at the block edges: the 1 ms step there is no larger than inside the (faster)
    # block that follows
    d = np.abs(np.diff(pt.targets_1ms_deg, axis=0))
    for edge in (6000, 12000):
        after = d[edge + 100: edge + 5000].max()
        assert d[edge - 3: edge + 3].max() <= 1.05 * after
        # the phase advances by about omega dt at the edge (no reset)
        dphi = np.diff(pt.phi_1ms_rad[edge - 2: edge + 3, 0])
        assert np.all(dphi > 0) and np.all(dphi < 2 * np.pi * 2.0 * 1e-3 * 1.5)
    # restarting the oscillators at each block (the naive stitch) jumps: the check can fail
    naive = np.concatenate([cpg.targets(WALK.with_frequency(f), dur, rate="1ms")[0] for f in freqs])
    dn = np.abs(np.diff(naive, axis=0))
    assert dn[5995:6005].max() > 2 * dn[6100:11000].max()


def test_gait_switch_targets_crossfade_and_relock():
    pt = control.piecewise_cpg_targets([(WALK, 6.0), (BOUND, 6.0), (WALK, 6.0)], crossfade_s=0.5)
    tg, one = pt.targets_deg, pt.targets_1ms_deg
    d = np.abs(np.diff(one, axis=0))
    inside = d[1000:5000].max()
    for edge in (6000, 12000):
        assert d[edge - 5: edge + 500].max() < 2 * inside
    # without the cross-fade the change of offsets shows as a jump
    raw = control.piecewise_cpg_targets([(WALK, 6.0), (BOUND, 6.0)]).targets_1ms_deg
    assert np.abs(np.diff(raw, axis=0))[5995:6005].max() > 2 * inside
    for i, want in enumerate((180.0, 0.0, 180.0)):
        blk = tg[300 * i + 50: 300 * (i + 1)]
        assert metrics.circular_distance_deg(
            metrics.phase_difference_deg(blk[:, 0], blk[:, 1], FS), want) < 15


def test_sliding_fl_fr_finds_the_switch():
    tg = control.piecewise_cpg_targets([(WALK, 8.0), (BOUND, 8.0)], crossfade_s=0.5).targets_deg
    sl = control.sliding_fl_fr_deg(tg, FS, 1.44, 2.0, 0.25)
    early = sl[sl["t_end_s"] <= 8.0]["fl_fr_deg"]
    late = sl[sl["t_start_s"] >= 9.0]["fl_fr_deg"]
    assert (metrics.circular_distance_deg(early, 180.0) < 20).all()
    assert (metrics.circular_distance_deg(late, 0.0) < 20).all()
    with pytest.raises(ValueError, match="window"):
        control.sliding_fl_fr_deg(tg[:40], FS, 1.44, 2.0, 0.25)


# ---------------------------------------------------------------------------------------------
# experiments: validation and tiny end-to-end runs


def test_experiment_validation(gait_dir):
    with pytest.raises(ValueError, match="n_control"):
        control.SpeedControlExperiment(loop=loop.LoopConfig(
            reservoir=ReservoirConfig(n_populations=9, neurons_per_population=10)))
    with pytest.raises(ValueError, match="gait"):
        control.SpeedControlExperiment(gait="trot", loop=TINY)
    with pytest.raises(ValueError, match="sweeps"):
        control.SpeedControlExperiment(loop=TINY, block_s=10.0, open_loop_s=30.0)
    with pytest.raises(ValueError, match="train_levels"):
        control.SpeedControlExperiment(loop=TINY, train_levels=(2.0, 1.0),
                                       train_frequencies_hz=(1.2, 1.4))
    with pytest.raises(ValueError, match="test_levels|level"):
        control.SpeedControlExperiment(loop=TINY, test_levels=(0.0, float("nan")))
    with pytest.raises(ValueError, match="test_sequence"):
        control.GaitTransitionExperiment(loop=TINY, test_sequence=(0, 0, 1))
    with pytest.raises(ValueError, match="block_s"):
        control.GaitTransitionExperiment(loop=TINY, block_s=20.0, open_loop_s=30.0)
    e = control.SpeedControlExperiment(loop=TINY)
    np.testing.assert_allclose(e.frequency_for([0.0, 0.5, 4.0, 5.0]),
                               [1.008, 1.116, 1.872, 1.872 + 0.216], rtol=1e-9)
    np.testing.assert_array_equal(e.is_trained([0.0, 0.5, 3.0]), [True, False, True])
    tr = e.train_schedule()
    assert tr.total_s == pytest.approx(200.0) and len(tr.blocks) == 20
    np.testing.assert_array_equal(tr.values[:6], [0, 1, 2, 3, 4, 0])
    g = control.GaitTransitionExperiment(loop=TINY)
    assert g.loop.reservoir.n_control == 1
    assert control.GaitTransitionExperiment.__dataclass_fields__["loop"].default.reservoir \
        .n_populations == 600
    names = [b[0] for b in g.train_schedule().blocks]
    assert len(names) == 10 and names[-1] == "walking" and names[-2] == "bounding"


@pytest.fixture(scope="module")
def speed(gait_dir):
    exp = control.SpeedControlExperiment(
        loop=TINY, train_levels=(0.0, 1.0, 2.0), train_frequencies_hz=(1.2, 1.44, 1.7),
        block_s=1.0, open_loop_s=3.0, ramp_s=3.0, test_levels=(0.0, 0.5, 2.0, 3.0),
        test_level_s=4.0, settle_s=1.0)
    return exp, control.speed_control(exp, [3], progress=False)


def test_speed_control_end_to_end(speed):
    exp, r = speed
    assert r.status == {"learning": "ok", "test": "ok"}
    assert len(r.learning) == 300 and len(r.test) == 800
    # the control input reached the loop, block by block, flagged where out of range
    np.testing.assert_array_equal(r.learning["control_0"].to_numpy()[::50], [0, 1, 2, 0, 1, 2])
    np.testing.assert_array_equal(r.test["control_0"].to_numpy()[::200], [0, 0.5, 2, 3])
    assert r.test["control_out_of_range"].to_numpy().sum() == 200
    assert not r.learning["control_out_of_range"].any()
    lv = r.levels
    for col in ("seed", "level", "control", "trained", "control_out_of_range", "freq_map_hz",
                "freq_target_hz", "freq_readout_hz", "freq_err_rel", "speed_mps", "upright_min"):
        assert col in lv, col
    assert len(lv) == 4
    np.testing.assert_array_equal(lv["trained"], [True, False, True, False])
    np.testing.assert_array_equal(lv["control_out_of_range"], [False, False, False, True])
    # the teacher in each test window really is at the map's frequency (continued phase)
    np.testing.assert_allclose(lv["freq_target_hz"], lv["freq_map_hz"], rtol=0.04)
    np.testing.assert_allclose(lv["freq_map_hz"], [1.2, 1.32, 1.7, 1.96], rtol=1e-9)
    assert np.isfinite(lv["speed_mps"]).all()
    s = r.summary
    assert len(s) == 1
    for col in ("freq_slope", "freq_r2", "freq_monotonic", "speed_slope", "speed_r2",
                "trained_max_err_rel", "unseen_max_err_rel", "trained_within_tol",
                "unseen_within_tol", "works"):
        assert col in s, col
    # the summary is computed from the level rows (trained: levels 0 and 2, in range)
    assert s["trained_max_err_rel"].iloc[0] == pytest.approx(
        lv.loc[[0, 2], "freq_err_rel"].max())
    assert r.weights.shape == (1, 9, 4)


def test_level_metrics_on_a_synthetic_trace():
    exp = control.SpeedControlExperiment.__new__(control.SpeedControlExperiment)
    object.__setattr__(exp, "train_levels", (0.0, 1.0))
    object.__setattr__(exp, "train_frequencies_hz", (1.0, 2.0))
    object.__setattr__(exp, "settle_s", 1.0)
    sched = ControlSchedule.from_levels([0.0, 1.0, 0.5], 6.0, trained_range=(0.0, 1.0))
    t = np.arange(sched.total_steps) / FS
    f = np.repeat([1.0, 2.05, 0.9], 300)  # trained level 1 off by 2.5 %, unseen 0.5 by 40 %
    ph = 2 * np.pi * np.cumsum(f) / FS
    fr = pd.DataFrame({"readout_FL": np.sin(ph), "target_FL": np.sin(ph), "torso_x_m": 0.1 * t,
                       "torso_upright": 1.0})
    rows = pd.DataFrame(control.level_metrics(fr, sched, exp))
    np.testing.assert_allclose(rows["freq_readout_hz"], [1.0, 2.05, 0.9], rtol=0.01)
    np.testing.assert_allclose(rows["speed_mps"], 0.1, rtol=1e-9)
    np.testing.assert_array_equal(rows["trained"], [True, True, False])
    s = control.speed_summary(rows)
    assert s["trained_within_tol"] and s["trained_max_err_rel"] == pytest.approx(0.025, abs=0.005)
    assert not s["unseen_within_tol"] and s["unseen_max_err_rel"] == pytest.approx(0.4, abs=0.01)
    assert not s["freq_monotonic"] and not s["works"]  # 1.0 (0), 0.9 (0.5), 2.05 (1)


@pytest.fixture(scope="module")
def transition(gait_dir):
    exp = control.GaitTransitionExperiment(loop=TINY, block_s=2.0, open_loop_s=2.0, ramp_s=2.0,
                                           test_sequence=(0, 1), test_segment_s=4.0)
    return exp, control.gait_transition(exp, [5], progress=False)


def test_gait_transition_end_to_end(transition):
    exp, r = transition
    assert r.status == {"learning": "ok", "test": "ok"}
    assert len(r.learning) == 200 and len(r.test) == 400
    # learning alternates blocks and ends on the test's first gait (walking = 0)
    np.testing.assert_array_equal(r.learning["control_0"].to_numpy()[::100], [4.0, 0.0])
    np.testing.assert_array_equal(r.test["control_0"].to_numpy()[::200], [0.0, 4.0])
    assert not r.test["control_out_of_range"].any()
    assert r.target_fl_fr_deg["walking"] == pytest.approx(185.0, abs=1)  # FR leads by 175
    assert metrics.circular_distance_deg(r.target_fl_fr_deg["bounding"], 0.0) < 5
    sw = r.switches
    assert len(sw) == 1
    for col in ("seed", "from", "to", "t_switch_s", "before_deg", "after_deg", "before_err_deg",
                "after_err_deg", "cycles_to_switch", "switched", "upright_min", "freq_after_hz",
                "target_from_deg", "target_to_deg"):
        assert col in sw, col
    assert sw["from"].iloc[0] == "walking" and sw["to"].iloc[0] == "bounding"
    assert sw["t_switch_s"].iloc[0] == pytest.approx(4.0)
    # the teacher in the test switches as the measurement says it should
    tgt = r.phase[r.phase["signal"] == "target"]
    assert (metrics.circular_distance_deg(tgt[tgt["t_end_s"] <= 4.0]["fl_fr_deg"], 180) < 25).all()
    assert (metrics.circular_distance_deg(tgt[tgt["t_start_s"] >= 4.6]["fl_fr_deg"], 0) < 25).all()
    assert set(r.phase["signal"]) == {"readout", "target"}
    assert r.weights.shape == (1, 9, 4)


def test_switch_metrics_on_synthetic_signals(transition):
    exp, r = transition
    sched = exp.test_schedule()
    t = np.arange(sched.total_steps) / FS
    ph = 2 * np.pi * 1.44 * t
    # FR lags FL by 180 deg, then from 4 s + 1 s (about 1.4 cycles late) in phase
    lag = np.where(t < 5.0, np.pi, 0.0)
    y = np.column_stack([np.sin(ph), np.sin(ph - lag), np.sin(ph), np.sin(ph)])
    rows = control.switch_metrics(y, np.ones(len(t)), sched, {"walking": 180.0, "bounding": 0.0},
                                  {"walking": 1.44, "bounding": 1.44}, exp)
    (row,) = rows
    assert row["switched"] and row["before_err_deg"] < 5 and row["after_err_deg"] < 5
    assert 1.0 <= row["cycles_to_switch"] <= 2.0  # the switch came 1.44 cycles late
    never = control.switch_metrics(np.column_stack([np.sin(ph), np.sin(ph - np.pi), np.sin(ph),
                                                    np.sin(ph)]), np.ones(len(t)), sched,
                                   {"walking": 180.0, "bounding": 0.0},
                                   {"walking": 1.44, "bounding": 1.44}, exp)[0]
    assert not never["switched"] and np.isnan(never["cycles_to_switch"])
    # the right relation at the wrong frequency (e.g. noise that happens to line up) is no switch
    slow = 2 * np.pi * 0.9 * t
    off = control.switch_metrics(np.column_stack([np.sin(slow), np.sin(slow - lag), np.sin(slow),
                                                  np.sin(slow)]), np.ones(len(t)), sched,
                                 {"walking": 180.0, "bounding": 0.0},
                                 {"walking": 1.44, "bounding": 1.44}, exp)[0]
    assert off["after_err_deg"] < 10 and not off["switched"]
    assert off["freq_after_hz"] == pytest.approx(0.9, rel=0.05)


# ---------------------------------------------------------------------------------------------
# reservoir presets and the per-seed criteria


def test_control_reservoir_scales_the_control_dc_like_the_sensor_dc():
    from tigrillo_lib import experiments

    paper = control.control_reservoir("paper", n_populations=9)
    assert paper.n_control == 1 and paper.control_dc_pA_per_unit == paper.sensor_dc_pA_per_unit == 40
    # the experiments' default loops are the paper preset (unchanged numbers, so unchanged keys)
    assert control.control_loop("paper", 600, 100) == loop.LoopConfig(reservoir=ReservoirConfig(
        n_populations=600, neurons_per_population=100, n_control=1))
    tuned = control.control_loop("tuned", 9, 10, neurons_per_input=8).reservoir
    for k, v in experiments.RESERVOIR_PRESETS["tuned"].items():
        assert getattr(tuned, k) == v, k
    assert tuned.control_dc_pA_per_unit == tuned.sensor_dc_pA_per_unit == 400
    assert (tuned.n_populations, tuned.neurons_per_population, tuned.neurons_per_input) == (9, 10, 8)
    # an explicit control DC (a lever to try) wins; a sensor DC override is followed
    assert control.control_reservoir("tuned", control_dc_pA_per_unit=100.0) \
        .control_dc_pA_per_unit == 100.0
    assert control.control_reservoir("tuned", sensor_dc_pA_per_unit=300.0) \
        .control_dc_pA_per_unit == 300.0
    assert control.reservoir_preset_name(paper) == "paper"
    assert control.reservoir_preset_name(tuned) == "tuned"
    assert control.reservoir_preset_name(control.control_reservoir(
        "tuned", control_dc_pA_per_unit=100.0)) == "custom"
    with pytest.raises(ValueError, match="preset.*'code', 'paper', 'tuned'"):
        control.control_loop("fast")
    # the preset is part of the experiment's config, hence of its cache key
    from tigrillo_lib.infra.cache import config_hash

    a = control.SpeedControlExperiment(loop=control.control_loop("paper", 9, 10, neurons_per_input=8))
    b = control.SpeedControlExperiment(loop=control.control_loop("tuned", 9, 10, neurons_per_input=8))
    assert config_hash({"experiment": a}) != config_hash({"experiment": b})



def test_control_loops_carry_the_presets_loop_settings():
    """A control loop is its preset's loop (RLS, sensors, teacher, command) around the control
    reservoir; the code preset's loop settings need no reservoir of its own to check."""
    import dataclasses

    from tigrillo_lib import experiments

    for name in ("paper", "tuned"):
        cfg = control.control_loop(name, 9, 10, neurons_per_input=8)
        assert cfg == experiments.preset_loop(name, cfg.reservoir)
    res = control.control_reservoir("paper", n_populations=9, neurons_per_population=10,
                                    neurons_per_input=8)
    code = experiments.preset_loop("code", res)
    assert (code.rls.alpha, code.teacher_noise_var_deg2, code.command_readout,
            code.sensors.impulse_high) == (10.0, 4.0, "after_update", 4.5)
    # a preset's reservoir is every field some preset sets, at its value
    assert control.reservoir_preset_name(dataclasses.replace(res, noise_on="excitatory_and_sensors")) \
        == "custom"


def test_the_code_control_loop_is_the_authors_loop_with_a_control_input():
    from tigrillo_lib import experiments

    cfg = control.control_loop("code+lp3", 9, 10, neurons_per_input=8)
    res = cfg.reservoir
    assert res.n_control == 1 and res.control_dc_pA_per_unit == res.sensor_dc_pA_per_unit == 40
    for k, v in experiments.RESERVOIR_PRESETS["code"].items():
        assert getattr(res, k) == v, k
    assert cfg == experiments.preset_loop("code", res, monitor_filter_hz=3.0)
    assert control.reservoir_preset_name(res) == "code"
    assert control.reservoir_preset_name(control.control_reservoir("paper")) == "paper"


def test_speed_summary_needs_a_rising_linear_map():
    lv = pd.DataFrame({"control": [0.0, 1.0, 1.5, 2.0, 3.0],
                       "trained": [True, True, False, True, True], "control_out_of_range": False,
                       "freq_map_hz": [1.0, 1.2, 1.3, 1.4, 1.6], "upright_min": 1.0,
                       "speed_mps": [0.1, 0.2, 0.25, 0.3, 0.4]})
    good = control.speed_summary(lv.assign(freq_readout_hz=[1.0, 1.21, 1.3, 1.39, 1.6],
                                           freq_err_rel=[0.0, 0.008, 0.0, 0.007, 0.0]))
    assert good["freq_r2_ok"] and good["works"]
    # flat, then a jump: monotonic and within the errors' tolerances, but R^2 < 0.9
    # (a shallow map: every level within 1.5 % of it)
    flat = control.speed_summary(lv.assign(freq_map_hz=[1.40, 1.41, 1.415, 1.42, 1.43],
                                           freq_readout_hz=[1.40, 1.40, 1.40, 1.40, 1.43],
                                           freq_err_rel=[0.0, 0.007, 0.011, 0.014, 0.0]))
    assert flat["trained_within_tol"] and flat["unseen_within_tol"] and flat["freq_monotonic"]
    assert flat["freq_r2"] < 0.9 and not flat["freq_r2_ok"] and not flat["works"]
    # falling: monotonic (the fit's sense), not a rising map
    falling = control.speed_summary(lv.assign(freq_readout_hz=[1.6, 1.4, 1.3, 1.2, 1.0],
                                              freq_err_rel=[0.6, 0.17, 0.0, 0.14, 0.375]))
    assert falling["freq_monotonic"] and not falling["freq_r2_ok"] and not falling["works"]


def test_transition_summary_per_seed():
    sw = pd.DataFrame({"seed": [0, 0, 1, 1, 2, 2], "switched": [True, True, True, False, True, True],
                       "cycles_to_switch": [1.0, 4.5, 2.0, np.nan, 1.0, 6.0],
                       "after_err_deg": [10.0, 20.0, 5.0, 90.0, 3.0, 30.0],
                       "upright_min": [0.9, 0.9, 0.9, 0.9, 0.9, 0.9]})
    s = control.transition_summary(sw)
    assert list(s["seed"]) == [0, 1, 2]
    assert list(s["switched_within_5_cycles"]) == [2, 1, 1]
    assert list(s["works"]) == [True, False, False]  # seed 2 switched, but after 6 cycles
    fallen = control.transition_summary(sw.assign(upright_min=[0.9, 0.2, 0.9, 0.9, 0.9, 0.9]))
    assert not fallen["works"].iloc[0] and not fallen["upright"].iloc[0]


def test_control_loop_takes_a_condition_name_like_experiments():
    """``control_loop("tuned+lp3", ...)``: the control reservoir of the preset, the monitor
    low-pass of the condition; a plain preset is the loop it always was."""
    from tigrillo_lib import experiments

    lp = control.control_loop("tuned+lp3", 30, 10)
    assert lp.monitor_filter_hz == 3.0
    assert lp.reservoir == control.control_reservoir("tuned", n_populations=30, neurons_per_population=10)
    plain = control.control_loop("tuned", 30, 10)
    assert plain.monitor_filter_hz is None and plain.reservoir == lp.reservoir
    assert experiments.parse_condition("paper+lp2.5")[:2] == ("paper", 2.5)
    with pytest.raises(ValueError, match=r"'<preset>' followed by any of '\+lp<Hz>'"):
        control.control_loop("tuned+hp3")
    assert control.control_loop("tuned+lp3+s2", 30, 10).sensors.cutoff_hz == 2.0
    with pytest.raises(ValueError, match="without '\\+hip'"):
        control.control_loop("tuned+hip", 30, 10)
