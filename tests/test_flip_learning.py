"""Learning through flips (flip_learning): the checks of the flip times, and the learning
run they give (small, fast sizes)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from test_closed_learning import PARAMS, SMALL

from tigrillo_lib import closed_learning, experiments, flip_learning, gaits, loop
from tigrillo_lib.flip_learning import FlipLearningExperiment
from tigrillo_lib.infra import paths

TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)


def small(flips=(), closed_learn_s: float = 4.0, **kw) -> FlipLearningExperiment:
    return FlipLearningExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0,
                                  test_s=10.0, disturbances=(), sensors_cut_test=False,
                                  closed_learn_s=closed_learn_s, learning_flips_s=flips, **kw)


# ---- the checks ------------------------------------------------------------------------------


@pytest.mark.parametrize(("flips", "match"), [
    ((-1.0,), r"learning_flips_s\[0\] = -1.0; allowed: 0 to 1 s"),
    ((1.5,), r"learning_flips_s\[0\] = 1.5; allowed: 0 to 1 s"),          # would end after 4 s
    ((0.0, 2.0), r"learning_flips_s\[1\] = 2.0; allowed: 3 to 1 s"),      # overlaps the first
    ((0.011,), r"learning_flips_s\[0\] = 0.011 must be a whole number of loop steps"),
    ((float("nan"),), r"learning_flips_s\[0\] = nan; allowed: a number"),
    ((True,), r"learning_flips_s\[0\] = True; allowed: a number"),
    ("5", r"learning_flips_s = '5'; allowed: a sequence"),
])
def test_flip_times_are_checked(flips, match, gait_dir):
    with pytest.raises(ValueError, match=r"FlipLearningExperiment\." + match):
        small(flips)


@pytest.mark.parametrize("dur", [0.0, -3.0, float("inf"), "3"])
def test_flip_duration_is_checked(dur, gait_dir):
    with pytest.raises(ValueError, match=r"learning_flip_duration_s = .*allowed: a number > 0"):
        small((0.0,), learning_flip_duration_s=dur)


def test_parent_fields_are_still_checked(gait_dir):
    with pytest.raises(ValueError, match=r"FlipLearningExperiment\.closed_learn_s"):
        small((), closed_learn_s=-1.0)


def test_flip_events_count_from_the_start_of_learning(gait_dir):
    exp = small((0.0, 2.0), closed_learn_s=6.0, learning_flip_duration_s=1.0)
    assert exp.learning_flips_s == (0.0, 2.0)  # a list is kept as a tuple
    assert exp.learning_events() == (loop.Flip(start_s=4.0, duration_s=1.0),
                                     loop.Flip(start_s=6.0, duration_s=1.0))


def test_the_builder_keeps_the_closed_learning_experiment(gait_dir):
    kw = dict(closed_learn_s=8.0, n_populations=18, open_loop_s=2.0, ramp_s=2.0, test_s=14.0)
    exp = flip_learning.experiment("testgait", "tuned", learning_flips_s=[1.0, 5.0], **kw)
    ref = closed_learning.experiment("testgait", "tuned", **kw)
    assert isinstance(exp, FlipLearningExperiment) and exp.learning_flips_s == (1.0, 5.0)
    assert {f: getattr(exp, f) for f in vars(ref)} == vars(ref)


# ---- the run ---------------------------------------------------------------------------------


def test_learning_is_flipped_and_the_tests_are_not(gait_dir):
    r0 = flip_learning.train_and_test(small(()), [0], progress=False)
    r1 = flip_learning.train_and_test(small((1.0,), learning_flip_duration_s=1.0), [0],
                                      progress=False)
    # no flips: bit for bit the closed-learning experiment it extends
    cl = closed_learning.ClosedLearningExperiment(
        gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0, test_s=10.0,
        disturbances=(), sensors_cut_test=False, closed_learn_s=4.0)
    rc = experiments.train_and_test(cl, [0], progress=False)
    np.testing.assert_array_equal(r0.weights, rc.weights)
    # the flip: 1 s from the start of F = 1 (t = 4 s), for 1 s, on its back, learning on
    lf = r1.learning
    flipped = lf[lf["disturbance"] == "flip"]
    assert flipped["step"].tolist() == list(range(251, 301))
    assert flipped["learning"].all() and (flipped["F"] == 1.0).all()
    assert (flipped["torso_upright"].iloc[:-1] < -0.5).all()  # set back in its last step
    assert (lf.loc[lf["step"] > 310, "torso_upright"] > 0.5).all()  # set back upright
    # the run before the flip is the run without it; the weights after it differ
    before = lf["step"] <= 250
    np.testing.assert_array_equal(lf.loc[before, "readout_FL"].to_numpy(),
                                  r0.learning.loc[r0.learning["step"] <= 250, "readout_FL"])
    assert not np.array_equal(r1.weights, r0.weights)
    # the tests are not flipped
    assert (r1.test["disturbance"] == "").all()


def test_the_flips_are_plain_disturbances_of_the_learning_run(gait_dir):
    """The flip run's learning trace is, to the bit, the plain loop's learning run handed the
    flips (at their times from the start of learning) as its disturbances."""
    exp = small((1.0,), learning_flip_duration_s=1.0)
    r = flip_learning.train_and_test(exp, [0], progress=False)
    sched = exp.schedule
    F, learn, phase = loop.schedule_arrays(sched)
    n = sched.learn_steps
    gait = gaits.load_gait(experiments.gait_file(exp.gait))
    targets = experiments.gait_targets(gait, sched.total_steps + loop.steps(exp.test_s))
    cl = loop.ClosedLoop(exp.loop, [0])
    st, tr = cl.run(cl.reset(), targets[: n + 1], F[:n], learn[:n], phase_names=phase[:n],
                    disturbances=(loop.Flip(start_s=5.0, duration_s=1.0),))
    pd.testing.assert_frame_equal(r.learning.drop(columns="test"), tr.frame, check_exact=True)
    np.testing.assert_array_equal(r.weights, st.rls.w.numpy())
    # and the same through the protocol's parameter
    rp = experiments.train_and_test(exp, [0], progress=False,
                                    learning_events=exp.learning_events())
    np.testing.assert_array_equal(rp.weights, r.weights)
    pd.testing.assert_frame_equal(rp.metrics, r.metrics, check_exact=True)


def test_runs_refuse_other_experiments(gait_dir):
    cl = closed_learning.ClosedLearningExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0,
                                                  ramp_s=2.0, test_s=10.0, disturbances=())
    for run in (flip_learning.train_and_test, flip_learning.cached_train_and_test):
        with pytest.raises(ValueError, match="FlipLearningExperiment"):
            run(cl, [0])


def test_cached_run_is_stored_once(gait_dir, tmp_path, monkeypatch):
    monkeypatch.setattr(paths, "RESULTS", tmp_path)  # the cache lives under RESULTS/cache
    calls = []
    real = closed_learning.train_and_test  # what every closed-loop learning's cache runs

    def counting(exp, seeds, progress=True):
        calls.append(exp.learning_flips_s)
        return real(exp, seeds, progress=progress)

    monkeypatch.setattr(closed_learning, "train_and_test", counting)
    a = flip_learning.cached_train_and_test(small((1.0,)), [0], progress=False)
    b = flip_learning.cached_train_and_test(small((1.0,)), [0], progress=False)
    flip_learning.cached_train_and_test(small((0.0,)), [0], progress=False)
    assert calls == [(1.0,), (0.0,)]
    np.testing.assert_array_equal(a.weights, b.weights)
