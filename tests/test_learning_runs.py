"""Learning runs in cached batches and their replays (learning_runs): the batches asked for,
each kind of learning sent to its own cache, and bad sizes refused. The cached functions are
stood in for by recorders: what is checked is what is asked of them."""

from __future__ import annotations

import dataclasses

import pytest
from shared_gaits import TEST_WALK

from tigrillo_lib import closed_learning, flip_learning
from tigrillo_lib.studies import (
    learning_runs,
    levers,
    replay,
    replay_cache,
    replay_verdict,
)

PARAMS = TEST_WALK
TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)
KW = {"closed_learn_s": 8.0, "n_populations": 18, "open_loop_s": 2.0, "ramp_s": 2.0,
      "test_s": 14.0}


class Result:
    """A learning run as far as the replays look at it."""

    def __init__(self, exp, seeds):
        self.experiment, self.seeds = exp, seeds


@pytest.fixture
def calls(monkeypatch):
    """The calls made to the cached learning and replay functions, by name."""
    made = []

    def recorder(name):
        def record(exp, seeds, progress=True):
            made.append((name, list(seeds), progress))
            return Result(exp, list(seeds))
        return record

    monkeypatch.setattr(closed_learning, "cached_train_and_test", recorder("closed"))
    monkeypatch.setattr(flip_learning, "cached_train_and_test", recorder("flip"))
    monkeypatch.setattr(replay_cache, "cached_replay_tests",
                        lambda r, tests, **kw: made.append(("replay", list(tests), kw)))
    return made


def test_seeds_are_learned_in_order_in_batches(gait_dir, calls):
    exp = closed_learning.experiment("testgait", "tuned", **KW)
    runs = learning_runs.learn(exp, range(200, 225), 10)
    assert [c[1] for c in calls] == [list(range(200, 210)), list(range(210, 220)),
                                     list(range(220, 225))]
    assert {c[0] for c in calls} == {"closed"} and {c[2] for c in calls} == {False}
    assert [r.seeds for r in runs] == [c[1] for c in calls]
    calls.clear()
    learning_runs.learn(exp, [3, 1], 10, progress=True)
    assert calls == [("closed", [3, 1], True)]


def test_flip_learning_goes_to_its_own_caches(gait_dir, calls):
    exp = flip_learning.experiment("testgait", "tuned", learning_flips_s=[1.0], **KW)
    (r,) = learning_runs.learn(exp, [0, 1], 5)
    assert calls[0][0] == "flip"
    free = [replay.ReplayTest("free_run")]
    learning_runs.replays(r, free, warmup_s=3.0)
    learning_runs.replays(Result(closed_learning.experiment("testgait", "tuned", **KW), [0]),
                          free)
    assert calls[1:] == [
        ("replay", free, {"store": "flip_learning_replay",
                          "warmup_s": 3.0}),
        ("replay", free, {"store": "closed_learning_replay",
                          "warmup_s": 4.0})]


@pytest.mark.parametrize(("seeds", "batch", "message"), [
    ([0], 0, "batch = 0; allowed: an integer >= 1"), ([0], 2.5, "batch = 2.5"),
    ([0], True, "batch = True"), ([], 5, "seeds = \\[\\]; allowed: at least one seed")])
def test_bad_sizes_are_refused_by_name(gait_dir, calls, seeds, batch, message):
    exp = closed_learning.experiment("testgait", "tuned", **KW)
    with pytest.raises(ValueError, match=message):
        learning_runs.learn(exp, seeds, batch)
    assert calls == []


PROTOCOL = learning_runs.Protocol("tuned", 18, 2.0, 2.0, 14.0, 2.0, closed_learn_s=8.0,
                                  batch=3, warmup_s=3.0, push_points=4, push_after_s=6.0)
SIZES = {"n_populations": 18, "open_loop_s": 2.0, "ramp_s": 2.0, "test_s": 14.0,
         "target_lowpass_hz": 2.0, "disturbances": (), "sensors_cut_test": False}


def test_a_protocol_builds_the_notebooks_own_experiments(gait_dir):
    assert PROTOCOL.experiment("testgait") == closed_learning.experiment(
        "testgait", "tuned", closed_learn_s=8.0, **SIZES)
    other = PROTOCOL.experiment("testgait", closed_learn_s=0.0, condition="tuned+hip")
    assert other == closed_learning.experiment("testgait", "tuned+hip", closed_learn_s=0.0,
                                               **SIZES)
    dc = PROTOCOL.experiment("testgait", lever="dc:1.2")
    assert dc == levers.with_lever(PROTOCOL.experiment("testgait"), "dc:1.2") != \
        PROTOCOL.experiment("testgait")
    assert PROTOCOL.flip_experiment("testgait", closed_learn_s=6.0, flips_s=[1.0],
                                    flip_duration_s=2.0) == flip_learning.experiment(
        "testgait", "tuned", closed_learn_s=6.0, learning_flips_s=[1.0],
        learning_flip_duration_s=2.0, **SIZES)


def test_a_protocol_learns_in_its_batches_and_replays_after_its_warmup(gait_dir, calls):
    exp = PROTOCOL.experiment("testgait")
    runs = PROTOCOL.learn(exp, range(7))
    assert [c[1] for c in calls] == [[0, 1, 2], [3, 4, 5], [6]]
    calls.clear()
    (r,) = PROTOCOL.learn(exp, [5, 6], batch=5)
    assert calls == [("closed", [5, 6], False)]
    free = [replay.ReplayTest("free_run")]
    PROTOCOL.replays(r, free)
    assert calls[-1] == ("replay", free, {"store": "closed_learning_replay", "warmup_s": 3.0})
    assert len(runs) == 3


def test_a_protocol_pushes_at_its_points_after_its_start():
    push = {"kind": "push", "start_s": 3.0, "duration_s": 0.2, "force_N": (0.0, 20.0, 0.0)}
    tests = PROTOCOL.push_tests(push, 1.5)
    assert tests == replay_verdict.push_tests(push, 1.5, 4, after_s=6.0, warmup_s=3.0)
    assert [t.name for t in tests] == ["push 0.000", "push 0.250", "push 0.500", "push 0.750"]


@pytest.mark.parametrize(("field", "value", "message"), [
    ("batch", 0, "batch = 0; allowed: an integer >= 1"),
    ("push_points", 2.5, "push_points = 2.5; allowed: an integer >= 1"),
    ("n_populations", True, "n_populations = True"),
    ("test_s", 0.0, "test_s = 0.0; allowed: a finite number > 0"),
    ("warmup_s", -1.0, "warmup_s = -1.0; allowed: a finite number >= 0"),
    ("target_lowpass_hz", 0.0, "target_lowpass_hz = 0.0"),
    ("condition", "", "condition = ''; allowed: a condition name")])
def test_a_protocol_refuses_bad_values_by_name(field, value, message):
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(PROTOCOL, **{field: value})


def test_the_presets_hold_the_notebooks_values():
    w, b = learning_runs.WALK_LEARNING, learning_runs.BOUND_LEARNING
    assert (w.condition, w.n_populations, w.open_loop_s, w.ramp_s, w.test_s,
            w.target_lowpass_hz, w.closed_learn_s, w.batch, w.warmup_s, w.push_points,
            w.push_after_s) == ("tuned+lp3+s2", 300, 40.0, 120.0, 30.0, 2.0, 0.0, 10, 4.0, 8, 7.0)
    assert b == dataclasses.replace(w, closed_learn_s=20.0)
    ws, bs = learning_runs.WALK_LEARNING_SMOKE, learning_runs.BOUND_LEARNING_SMOKE
    assert (ws.n_populations, ws.open_loop_s, ws.ramp_s, ws.test_s, ws.batch,
            ws.push_points) == (30, 4.0, 8.0, 10.0, 1, 2)
    assert (bs.n_populations, bs.open_loop_s, bs.ramp_s, bs.test_s, bs.closed_learn_s,
            bs.batch, bs.push_points) == (30, 2.0, 4.0, 10.0, 1.0, 10, 2)


def test_a_protocol_describes_itself_as_the_results_files_do():
    d = PROTOCOL.described(long=92.0)
    assert d == {"n_populations": 18, "condition": "tuned", "target_lowpass_hz": 2.0,
                 "durations_s": {"open_loop": 2.0, "ramp": 2.0, "closed_learn": 8.0,
                                 "test": 14.0, "warmup": 3.0, "long": 92.0}}
    assert "closed_learn" not in PROTOCOL.described(closed_learn=False)["durations_s"]
    with pytest.raises(ValueError, match="durations_s has \\['test'\\]"):
        PROTOCOL.described(test=1.0)
    with pytest.raises(ValueError, match="durations_s\\['long'\\] = -1"):
        PROTOCOL.described(long=-1)
