"""Learning on at F = 1 after the ramp (closed_learning): the schedule's phases, and the
learning run it gives (small, fast sizes)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from shared_gaits import TEST_WALK

from tigrillo_lib import closed_learning, experiments, loop
from tigrillo_lib.closed_learning import ClosedLearningExperiment, ClosedLearningSchedule
from tigrillo_lib.force import MixingSchedule
from tigrillo_lib.infra import paths
from tigrillo_lib.snn.reservoir import ReservoirConfig

SMALL = loop.LoopConfig(reservoir=ReservoirConfig(n_populations=18, neurons_per_population=10,
                                                  neurons_per_input=8))
PARAMS = TEST_WALK
TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)


# ---- the schedule ----------------------------------------------------------------------------


def test_no_closed_learning_is_the_papers_schedule_step_for_step():
    a, b = MixingSchedule(), ClosedLearningSchedule()
    assert (a.learn_steps, a.total_steps, a.learn_end_s) == (b.learn_steps, b.total_steps,
                                                             b.learn_end_s)
    assert [a.at_step(k) for k in range(a.total_steps)] == [b.at_step(k)
                                                             for k in range(b.total_steps)]
    t = a.times_s()
    np.testing.assert_array_equal(a.mixing(t), b.mixing(t))
    np.testing.assert_array_equal(a.learning(t), b.learning(t))
    # the same names, the closed loop being this module's last phase
    assert list(a.phase_name(t)) == list(b.phase_name(t))
    assert np.array_equal(loop.schedule_arrays(a)[0], loop.schedule_arrays(b)[0])


def test_closed_learning_boundaries():
    s = ClosedLearningSchedule(closed_learn_s=10.0)  # 40 s open, 40 s ramp, 10 s at F = 1
    eps = 1e-6
    assert s.phase_name(80 - eps) == "mixing" and s.mixing(80 - eps) < 0.95
    assert s.phase_name(80.0) == "closed_loop_learning" and s.mixing(80.0) == 1.0
    assert s.learning(80.0) and s.learning(90 - eps)
    assert s.phase_name(90.0) == "closed_loop" and s.learning(90.0) is False
    assert s.mixing(90.0) == 1.0 and s.phase_name(1e3) == "closed_loop"
    assert s.learn_end_s == 90.0 and s.ramp_end_s == 80.0 and s.total_s == 120.0
    assert (s.closed_learn_steps, s.learn_steps, s.total_steps) == (500, 4500, 6000)
    assert s.at_step(3999) == (pytest.approx(0.95 * 1999 / 2000), True)
    assert s.at_step(4000) == (1.0, True) and s.at_step(4499) == (1.0, True)
    assert s.at_step(4500) == (1.0, False)
    t = s.times_s()
    F, learn = zip(*(s.at_step(k) for k in range(s.total_steps)), strict=True)
    np.testing.assert_allclose(s.mixing(t), F, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(s.learning(t), learn)
    assert sum(learn) == 4500
    # by loop step as the loop plays it: learning on to step 4499, F = 1 from step 4000
    F_arr, learn_arr, _ = loop.schedule_arrays(s)
    assert learn_arr[:4500].all() and not learn_arr[4500:].any()
    assert (F_arr[4000:] == 1.0).all() and (F_arr[:4000] < 1.0).all()


def test_the_schedule_is_the_mixing_schedules_own():
    """No copy of the schedule's logic: ClosedLearningSchedule is MixingSchedule by another
    name (its checks), so the two agree in every phase for any closed_learn_s."""
    for name in ("phase_index", "phase_name", "mixing", "learning", "at_step", "learn_steps",
                 "learn_end_s", "total_s", "ramp_end_s", "closed_learn_steps"):
        assert name not in vars(ClosedLearningSchedule), name
    for c in (0.0, 10.0):
        a, b = MixingSchedule(closed_learn_s=c), ClosedLearningSchedule(closed_learn_s=c)
        t = a.times_s()
        assert [a.at_step(k) for k in range(a.total_steps)] == [b.at_step(k)
                                                                 for k in range(b.total_steps)]
        np.testing.assert_array_equal(a.mixing(t), b.mixing(t))
        assert list(a.phase_name(t)) == list(b.phase_name(t))


def test_the_experiments_schedule_is_its_papers_schedule_with_closed_learning(gait_dir):
    e = small(1.0)
    plain = experiments.GaitExperiment(**{k: v for k, v in vars(e).items()
                                          if k != "closed_learn_s"})
    assert e.schedule == ClosedLearningSchedule(**{**vars(plain.schedule),
                                                   "closed_learn_s": 1.0})
    # the teacher's noise is the loop's (LoopConfig is its one setting)
    e2 = dataclasses.replace(e, loop=dataclasses.replace(SMALL, teacher_noise_var_deg2=0.5))
    assert e2.schedule.teacher_noise_var_deg2 == 0.5


@pytest.mark.parametrize("value", [-1.0, 0.011, float("nan"), float("inf"), True, "10"])
def test_closed_learn_s_is_checked(value):
    with pytest.raises(ValueError, match=r"ClosedLearningSchedule\.closed_learn_s"):
        ClosedLearningSchedule(closed_learn_s=value)


def test_parent_fields_are_still_checked():
    with pytest.raises(ValueError, match="f_max"):
        ClosedLearningSchedule(f_max=1.5, closed_learn_s=10.0)


# ---- the experiment ----------------------------------------------------------------------------


def small(closed_learn_s: float) -> ClosedLearningExperiment:
    return ClosedLearningExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0,
                                    test_s=10.0, disturbances=(), sensors_cut_test=False,
                                    closed_learn_s=closed_learn_s)


def test_experiment_error_names_its_field(gait_dir):
    with pytest.raises(ValueError, match=r"ClosedLearningExperiment\.closed_learn_s = -2"):
        small(-2.0)


def test_learning_at_f1_in_the_run(gait_dir):
    r0 = experiments.train_and_test(small(0.0), [0], progress=False)
    r1 = experiments.train_and_test(small(1.0), [0], progress=False)
    # no closed learning: bit for bit the GaitExperiment it extends
    plain = experiments.GaitExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0,
                                       ramp_s=2.0, test_s=10.0, disturbances=(),
                                       sensors_cut_test=False)
    rp = experiments.train_and_test(plain, [0], progress=False)
    np.testing.assert_array_equal(r0.weights, rp.weights)
    # one more second of learning, at F = 1: the motors follow the readout alone, and RLS
    # changes the weights while they do
    lf = r1.learning
    assert len(lf) == 250 and len(r0.learning) == 200
    tail = lf[lf["step"] > 200]
    assert len(tail) == 50 and (tail["F"] == 1.0).all() and tail["learning"].all()
    np.testing.assert_allclose(tail[[f"command_{leg}" for leg in loop.LEGS]].to_numpy(),
                               tail[[f"readout_{leg}" for leg in loop.LEGS]].to_numpy())
    assert np.diff(tail["w_norm"].to_numpy()).any()
    # the first 200 steps are those of the run without it
    np.testing.assert_array_equal(lf["readout_FL"].to_numpy()[:200],
                                  r0.learning["readout_FL"].to_numpy())
    assert not np.array_equal(r1.weights, r0.weights)
    # the test starts where the longer learning ends
    assert r1.test["step"].iloc[0] == 251


def test_the_builder_keeps_the_notebook_experiment(gait_dir):
    exp = closed_learning.experiment("testgait", "tuned", closed_learn_s=4.0, n_populations=18,
                                     open_loop_s=2.0, ramp_s=2.0, test_s=14.0)
    ref = experiments.notebook_experiment("testgait", "tuned", n_populations=18,
                                          open_loop_s=2.0, ramp_s=2.0, test_s=14.0)
    assert isinstance(exp, ClosedLearningExperiment) and exp.closed_learn_s == 4.0
    assert exp.loop == ref.loop and exp.disturbances == ref.disturbances
    assert exp.schedule.learn_steps == ref.schedule.learn_steps + 200


def test_cached_run_refuses_a_plain_experiment(gait_dir):
    plain = experiments.GaitExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0,
                                       ramp_s=2.0, test_s=10.0, disturbances=())
    with pytest.raises(ValueError, match="ClosedLearningExperiment"):
        closed_learning.cached_train_and_test(plain, [0])


def test_cached_run_is_stored_once(gait_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "RESULTS", tmp_path)  # the cache lives under RESULTS/cache
    calls = []
    real = closed_learning.train_and_test

    def counting(exp, seeds, progress=True):
        calls.append(exp.closed_learn_s)
        return real(exp, seeds, progress=progress)

    monkeypatch.setattr(closed_learning, "train_and_test", counting)
    a = closed_learning.cached_train_and_test(small(1.0), [0], progress=False)
    b = closed_learning.cached_train_and_test(small(1.0), [0], progress=False)
    closed_learning.cached_train_and_test(small(2.0), [0], progress=False)
    assert calls == [1.0, 2.0]
    np.testing.assert_array_equal(a.weights, b.weights)
