"""The searches as the notebooks run them (search_runs): trials pushed as a notebook's push,
each kind of trials sent to its own search and cache, and bad inputs refused. The search
and the cache are stood in for by recorders: what is checked is what is asked of them."""

from __future__ import annotations

import pytest

from tigrillo_lib import experiments, gaits
from tigrillo_lib.infra import cache
from tigrillo_lib.studies import push_search, search_runs, spread_push

PUSH = experiments.NOTEBOOK_DISTURBANCES[0]


def test_push_trials_push_as_the_notebooks_push():
    t = search_runs.push_trials({**PUSH, "force_N": (0.0, -30.0, 0.0)}, after_s=5.5,
                                recover_s=1.0, target_lowpass_hz=2.0)
    assert t == push_search.PushTrials(force_N=(0.0, -30.0, 0.0), duration_s=0.2,
                                       after_s=5.5, recover_s=1.0, target_lowpass_hz=2.0)
    s = search_runs.push_trials(PUSH, after_s=5.5, kind=spread_push.SpreadPushTrials, cycles=3)
    assert type(s) is spread_push.SpreadPushTrials and (s.cycles, s.force_N) == (3, (0, 20, 0))


@pytest.mark.parametrize(("kw", "message"), [
    ({"push": {"force_N": (0, 1, 0)}}, "push = .*allowed: a push disturbance as a dict"),
    ({"kind": dict}, "kind = <class 'dict'>; allowed: push_search.PushTrials or a subclass"),
    ({"recover_s": 0.0}, "PushTrials.recover_s = 0.0")])
def test_push_trials_refuse_bad_inputs_by_name(kw, message):
    args = {"push": PUSH, "after_s": 7.0, **kw}
    with pytest.raises(ValueError, match=message):
        search_runs.push_trials(args.pop("push"), **args)


@pytest.fixture
def asked(monkeypatch):
    """What the cache is asked for: (store, config, version); the search's result a stand-in
    computed at once."""
    made = []

    class Result:
        class cma:  # noqa: N801 - a stand-in for the search result's attribute
            best_fitness = 1.25
        wall_s = 3.0

    def cached(name, config, compute, *, version):
        made.append((name, config, version, compute()))
        return Result

    def search(name):
        return lambda gait, trials, **kw: (name, gait.name, trials, kw)

    monkeypatch.setattr(cache, "cached", cached)
    monkeypatch.setattr(experiments, "gait_fingerprint", lambda p: f"fp:{p}")
    monkeypatch.setattr(gaits, "load_gait", lambda p: gaits.Gait(
        name="start", params=None, fitness_m=0.0, seed=0))
    monkeypatch.setattr(push_search, "search_push_gait", search("push"))
    monkeypatch.setattr(spread_push, "search_spread_gait", search("spread"))
    return made


def test_each_kind_of_trials_goes_to_its_search_and_store(asked, capsys):
    cfg = dict(generations=2, popsize=4, sigma0=0.1, seed=3)
    plain = search_runs.push_trials(PUSH, after_s=7.0)
    spread = search_runs.push_trials(PUSH, after_s=7.0, kind=spread_push.SpreadPushTrials)
    search_runs.cached_search("g.json", plain, **cfg, label="first, ")
    search_runs.cached_search("g.json", spread, **cfg, label=None)
    (n1, c1, v1, r1), (n2, c2, v2, r2) = asked
    assert (n1, v1, r1) == ("push_search", push_search.VERSION,
                            ("push", "start", plain, {"progress": False, **cfg}))
    assert (n2, v2, r2[0]) == ("spread_push_search", spread_push.VERSION, "spread")
    assert c1 == {"gait": "fp:g.json", "trials": plain, **cfg}
    out = capsys.readouterr().out.splitlines()
    assert out == ["first, search seed 3: best 1.25 (search 3 s, this call 0 s)"]


@pytest.mark.parametrize(("kw", "message"), [
    ({"trials": None}, "trials = None; allowed: a push_search.PushTrials"),
    ({"generations": 0}, "generations = 0; allowed: an integer >= 1"),
    ({"popsize": 1}, "popsize = 1; allowed: an integer >= 2"),
    ({"sigma0": 0.0}, "sigma0 = 0.0; allowed: a finite number > 0")])
def test_a_search_refuses_bad_settings_by_name(asked, kw, message):
    args = {"trials": push_search.PushTrials(), "generations": 2, "popsize": 4, "sigma0": 0.1,
            "seed": 1, **kw}
    with pytest.raises(ValueError, match=message):
        search_runs.cached_search("g.json", args.pop("trials"), **args)
    assert asked == []


def test_several_searches_by_kind_and_their_table(asked, capsys):
    plain = search_runs.push_trials(PUSH, after_s=7.0, points=3)
    heavy = search_runs.push_trials(PUSH, after_s=7.0, points=3, fall_penalty_m=50.0)
    searches = {"first": ("", plain, 0.1, [1, 2]), "heavy": ("heavy-", heavy, 0.2, [1])}
    found = search_runs.cached_searches("g.json", searches, name="walk", generations=2,
                                        popsize=4, label=lambda tr: f"{tr.fall_penalty_m:g} m, ")
    assert list(found) == ["walk-seed1", "walk-seed2", "walk-heavy-seed1"]
    assert [c[1]["sigma0"] for c in asked] == [0.1, 0.1, 0.2]
    assert found["walk-heavy-seed1"][1:] == (heavy, "heavy")
    assert capsys.readouterr().out.splitlines()[2].startswith("50 m, search seed 1: best 1.25")

    class Found:  # a search result as the table reads it
        best_evaluation = {k: 1.0 for k in search_runs.EVALUATION_COLUMNS}
        wall_s = 9.0

    scores = {k: 0.5 for k in search_runs.EVALUATION_COLUMNS}
    table = search_runs.search_table("start", searches, {"first": scores, "heavy": scores},
                                     {"walk-seed1": (Found, plain, "first")}, pushes=True)
    assert list(table["gait"]) == ["start", "start", "walk-seed1"]
    assert list(table["a fall (m)"]) == [20.0, 50.0, 20.0] and list(table["pushes"]) == [3] * 3
    assert list(table.columns) == ["gait", "pushes", "a fall (m)",
                                   *search_runs.EVALUATION_COLUMNS.values(), "wall_s"]
    assert table["wall_s"].tolist()[2] == 9.0 and table["wall_s"].isna().tolist()[:2] == [True] * 2
    assert "pushes" not in search_runs.search_table("start", searches, {"first": scores,
                                                                        "heavy": scores}, {})
    with pytest.raises(ValueError, match="start has no scores for the kinds \\['heavy'\\]"):
        search_runs.search_table("start", searches, {"first": scores}, {})
    with pytest.raises(ValueError, match="name = ''; allowed: a non-empty string"):
        search_runs.cached_searches("g.json", searches, name="", generations=2, popsize=4)


def test_the_start_is_scored_by_its_trials_evaluator(monkeypatch):
    import numpy as np

    made = []

    class Recorder:
        def __init__(self, trials, frequency_hz, body_variant, cpg_config):
            made.append((type(self).__name__, trials, frequency_hz))

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def evaluate(self, params):
            return {"fitness": np.array([2.5]), "fell": np.array([1])}

    monkeypatch.setattr(push_search, "PushedEvaluator", type("Plain", (Recorder,), {}))
    monkeypatch.setattr(spread_push, "SpreadPushedEvaluator", type("Spread", (Recorder,), {}))
    start = gaits.Gait(name="s", params=type("P", (), {"frequency_hz": 1.44})(), fitness_m=0.0,
                       seed=0)
    spread = search_runs.push_trials(PUSH, after_s=7.0, kind=spread_push.SpreadPushTrials)
    assert search_runs.start_scores(start, spread) == {"fitness": 2.5, "fell": 1.0}
    search_runs.start_scores(start, push_search.PushTrials())
    assert [(m[0], m[2]) for m in made] == [("Spread", 1.44), ("Plain", 1.44)]
    with pytest.raises(ValueError, match="trials = 3; allowed: a push_search.PushTrials"):
        search_runs.start_scores(start, 3)
