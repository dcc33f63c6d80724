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
