"""replay_cache.cached_replay_tests: computed once per run and tests, keyed as
``studies/10_walk_disturbances`` keys its replays (sections 4-9), and an unfinished learning run gives an empty frame."""

from __future__ import annotations

import dataclasses

import numpy as np
import pandas as pd
import pytest
from test_closed_learning import PARAMS, SMALL

from tigrillo_lib import experiments
from tigrillo_lib.infra import cache, paths
from tigrillo_lib.studies import replay, replay_cache

TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)
TESTS = [replay.ReplayTest("free_run"), replay.ReplayTest("sensors_cut", sensors_cut=True)]


def result(learning="ok", seeds=(0,)):
    exp = experiments.GaitExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0,
                                     test_s=10.0, disturbances=())
    empty = pd.DataFrame()
    return experiments.GaitResult(experiment=exp, seeds=list(seeds), learning=empty,
                                  test=empty, tests={}, open_loop=empty, metrics=empty,
                                  weights=np.zeros((len(seeds), 18, 4)),
                                  status={"learning": learning})


@pytest.fixture
def counted(gait_dir, tmp_path, monkeypatch):
    """replay.replay_tests counted, the cache in a temporary folder."""
    monkeypatch.setattr(paths, "RESULTS", tmp_path)  # the cache lives under RESULTS/cache
    calls = []

    def fake(r, tests, warmup_s=4.0):
        calls.append((tuple(r.seeds), tuple(t.name for t in tests), warmup_s))
        return pd.DataFrame({"gait": r.experiment.gait, "seed": list(r.seeds),
                             "test": tests[0].name})

    monkeypatch.setattr(replay, "replay_tests", fake)
    return calls


def test_computed_once_per_run_and_tests(counted):
    kw = dict(store="replays")
    a = replay_cache.cached_replay_tests(result(), TESTS, **kw)
    b = replay_cache.cached_replay_tests(result(), TESTS, **kw)
    pd.testing.assert_frame_equal(a, b)
    replay_cache.cached_replay_tests(result(), TESTS[:1], **kw)  # other tests
    replay_cache.cached_replay_tests(result(seeds=(1,)), TESTS, **kw)  # another run
    replay_cache.cached_replay_tests(result(), TESTS, warmup_s=2.0, **kw)  # another warm-up
    assert counted == [((0,), ("free_run", "sensors_cut"), 4.0), ((0,), ("free_run",), 4.0),
                       ((1,), ("free_run", "sensors_cut"), 4.0),
                       ((0,), ("free_run", "sensors_cut"), 2.0)]


def test_keyed_as_the_notebooks_helpers(counted):
    """The entry is keyed on the run, the tests, replay's version and that of the module that
    learned the run (here experiments: a plain GaitExperiment)."""
    r = result()
    stored = replay_cache.cached_replay_tests(r, TESTS, store="closed_learning_replay")
    cfg = {"experiment": dataclasses.asdict(r.experiment), "seeds": [0],
           "gait_file": experiments.gait_fingerprint("testgait"), "warmup_s": 4.0,
           "tests": [dataclasses.asdict(t) for t in TESTS]}

    def not_stored():
        raise AssertionError("the helper's key is not this entry's")

    again = cache.cached("closed_learning_replay", cfg, not_stored,
                         version=cache.merged(replay.VERSION, experiments.VERSION))
    pd.testing.assert_frame_equal(stored, again)


def test_unfinished_learning_gives_an_empty_frame(counted, capsys):
    out = replay_cache.cached_replay_tests(result(learning="diverged at 3.2 s"), TESTS,
                                           store="replays")
    assert out.empty and list(out.columns) == ["gait", "seed", "test"]
    assert counted == []
    assert "nothing to replay" in capsys.readouterr().out


def test_a_bump_of_the_learning_module_replays_again(counted, monkeypatch):
    replay_cache.cached_replay_tests(result(), TESTS, store="replays")
    monkeypatch.setattr(experiments, "VERSION", {**experiments.VERSION, "experiments": 99})
    monkeypatch.setattr(replay, "VERSION", {**replay.VERSION, "experiments": 99})
    replay_cache.cached_replay_tests(result(), TESTS, store="replays")
    assert len(counted) == 2
