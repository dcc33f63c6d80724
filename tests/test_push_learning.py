"""Learning through pushes (push_learning): the checks of the push times, and the learning
run they give (small, fast sizes)."""

from __future__ import annotations

import numpy as np
import pytest
from test_closed_learning import PARAMS, SMALL

from tigrillo_lib import experiments, loop
from tigrillo_lib.infra import paths
from tigrillo_lib.studies import closed_learning, flip_learning, push_learning
from tigrillo_lib.studies.push_learning import PushLearningExperiment

TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)


def small(pushes=(), closed_learn_s: float = 4.0, **kw) -> PushLearningExperiment:
    return PushLearningExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0,
                                  test_s=10.0, disturbances=(), sensors_cut_test=False,
                                  closed_learn_s=closed_learn_s, learning_pushes_s=pushes, **kw)


# ---- the checks ------------------------------------------------------------------------------


@pytest.mark.parametrize(("pushes", "match"), [
    ((-1.0,), r"learning_pushes_s\[0\] = -1.0; allowed: 0 to 3.8 s"),
    ((3.9,), r"learning_pushes_s\[0\] = 3.9; allowed: 0 to 3.8 s"),     # would end after 4 s
    ((1.0, 1.1), r"learning_pushes_s\[1\] = 1.1; allowed: 1.2 to 3.8 s"),  # overlaps the first
    ((0.011,), r"learning_pushes_s\[0\] = 0.011 must be a whole number of loop steps"),
    ((float("nan"),), r"learning_pushes_s\[0\] = nan; allowed: a number"),
    ((True,), r"learning_pushes_s\[0\] = True; allowed: a number"),
    ("5", r"learning_pushes_s = '5'; allowed: a sequence"),
])
def test_push_times_are_checked(pushes, match, gait_dir):
    with pytest.raises(ValueError, match=r"PushLearningExperiment\." + match):
        small(pushes)


@pytest.mark.parametrize(("field", "value", "match"), [
    ("learning_push_duration_s", 0.0, r"learning_push_duration_s = 0.0; allowed: a finite number > 0"),
    ("learning_push_duration_s", 0.01, r"learning_push_duration_s = 0.01 must be a whole number"),
    ("learning_push_force_N", -20.0, r"learning_push_force_N = -20.0; allowed: a finite number > 0"),
    ("learning_push_force_N", 600.0, r"learning_push_force_N = 600.0; allowed: .* <= 500 N"),
    ("learning_push_force_N", "20", r"learning_push_force_N = '20'; allowed"),
    ("learning_flips_s", (1.0,), r"learning_flips_s = \(1.0,\); allowed: \(\)"),
])
def test_push_settings_are_checked(field, value, match, gait_dir):
    with pytest.raises(ValueError, match=r"PushLearningExperiment\." + match):
        small((1.0,), **{field: value})


def test_parent_fields_are_still_checked(gait_dir):
    with pytest.raises(ValueError, match=r"PushLearningExperiment\.closed_learn_s"):
        small((), closed_learn_s=-1.0)


def test_push_events_count_from_the_start_of_learning_and_alternate(gait_dir):
    exp = small([0.0, 2.0, 3.0], learning_push_force_N=15.0, learning_push_duration_s=0.4)
    assert exp.learning_pushes_s == (0.0, 2.0, 3.0)  # a list is kept as a tuple
    assert exp.learning_events() == (loop.Push(start_s=4.0, duration_s=0.4, force_N=(0.0, 15.0, 0.0)),
                                     loop.Push(start_s=6.0, duration_s=0.4, force_N=(0.0, -15.0, 0.0)),
                                     loop.Push(start_s=7.0, duration_s=0.4, force_N=(0.0, 15.0, 0.0)))


def test_the_builders_keep_the_closed_learning_experiment(gait_dir):
    kw = dict(closed_learn_s=8.0, n_populations=18, open_loop_s=2.0, ramp_s=2.0, test_s=14.0)
    exp = push_learning.experiment("testgait", "tuned", learning_pushes_s=[1.0, 5.0], **kw)
    ref = closed_learning.experiment("testgait", "tuned", **kw)
    assert isinstance(exp, PushLearningExperiment) and exp.learning_pushes_s == (1.0, 5.0)
    assert {f: getattr(exp, f) for f in vars(ref)} == vars(ref)
    assert push_learning.from_closed(ref, [1.0, 5.0]) == exp
    with pytest.raises(ValueError, match="exp is a PushLearningExperiment; allowed: a "
                                         "ClosedLearningExperiment"):
        push_learning.from_closed(exp, [2.0])


# ---- the run ---------------------------------------------------------------------------------


def test_learning_is_pushed_and_the_tests_are_not(gait_dir):
    r0 = push_learning.train_and_test(small(()), [0], progress=False)
    r1 = push_learning.train_and_test(small((1.0, 2.0)), [0], progress=False)
    # no pushes: bit for bit the closed-learning experiment it extends
    cl = closed_learning.ClosedLearningExperiment(
        gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0, test_s=10.0,
        disturbances=(), sensors_cut_test=False, closed_learn_s=4.0)
    rc = experiments.train_and_test(cl, [0], progress=False)
    np.testing.assert_array_equal(r0.weights, rc.weights)
    # the pushes: 1 s and 2 s from the start of F = 1 (t = 4 s), 0.2 s each, learning on
    lf = r1.learning
    pushed = lf[lf["disturbance"] == "push"]
    assert pushed["step"].tolist() == [*range(251, 261), *range(301, 311)]
    assert pushed["learning"].all() and (pushed["F"] == 1.0).all()
    # the run before the first push is the run without it; the weights after it differ
    before = lf["step"] <= 250
    np.testing.assert_array_equal(lf.loc[before, "readout_FL"].to_numpy(),
                                  r0.learning.loc[r0.learning["step"] <= 250, "readout_FL"])
    assert not np.array_equal(r1.weights, r0.weights)
    # the torso is pushed +y first, then -y: its sideways speed after each push says so
    vy = lf.set_index("step")["torso_vy_mps"]
    assert vy.loc[258:262].mean() > vy.loc[245:250].mean()
    assert vy.loc[308:312].mean() < vy.loc[295:300].mean()
    # the tests are not pushed
    assert (r1.test["disturbance"] == "").all()
    # the pushes are plain disturbances of the learning run, handed to the protocol
    rp = experiments.train_and_test(small((1.0, 2.0)), [0], progress=False,
                                    learning_events=(
                                        loop.Push(start_s=5.0, force_N=(0.0, 20.0, 0.0)),
                                        loop.Push(start_s=6.0, force_N=(0.0, -20.0, 0.0))))
    np.testing.assert_array_equal(rp.weights, r1.weights)


def test_runs_refuse_other_experiments(gait_dir):
    fl = flip_learning.FlipLearningExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0,
                                              ramp_s=2.0, test_s=10.0, disturbances=(),
                                              closed_learn_s=4.0)
    for run in (push_learning.train_and_test, push_learning.cached_train_and_test):
        with pytest.raises(ValueError, match="exp is a FlipLearningExperiment; allowed: a "
                                             "PushLearningExperiment"):
            run(fl, [0])


def test_cached_run_is_stored_once_in_its_own_store(gait_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "RESULTS", tmp_path)  # the cache lives under RESULTS/cache
    calls = []
    real = closed_learning.train_and_test  # what every closed-loop learning's cache runs

    def counting(exp, seeds, progress=True):
        calls.append(exp.learning_pushes_s)
        return real(exp, seeds, progress=progress)

    monkeypatch.setattr(closed_learning, "train_and_test", counting)
    a = push_learning.cached_train_and_test(small((1.0,)), [0], progress=False)
    b = push_learning.cached_train_and_test(small((1.0,)), [0], progress=False)
    push_learning.cached_train_and_test(small((2.0,)), [0], progress=False)
    assert calls == [(1.0,), (2.0,)]
    np.testing.assert_array_equal(a.weights, b.weights)
    assert (tmp_path / "cache" / "push_learning").is_dir()
