"""Issue #5's criteria counted on replay rows (replay_verdict), on a frame made by hand."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from tigrillo_lib.studies import replay_verdict

GOOD = {"freq_err_rel": 0.01, "nrmse": 0.2, "distance_ratio": 0.9, "phase_err_deg": 5.0,
        "upright_min": 0.9}
SLOW = {**GOOD, "nrmse": 0.5}  # fails the one-lag NRMSE


def row(seed_set, seed, test, **kw):
    return {"seed_set": seed_set, "seed": seed, "test": test, **GOOD, **kw}


def frame():
    rows = []
    for s in range(5):  # set a: 4 of 5 free runs pass; flip back in 3 (one NaN: not back)
        rows.append(row("a", s, "free_run", **(SLOW if s == 4 else {})))
        rows.append(row("a", s, "flip", recovered_5_cycles=[True, True, True, False,
                                                            math.nan][s]))
        rows.append(row("a", s, "sensors_cut", freq_err_rel=0.3))
        # push at 0: back in 5 of 5 (upright in 3); at 0.5: back in 3 of 5
        rows.append(row("a", s, "push 0.000", recovered_5_cycles=True,
                        recovered_upright=s < 3, upright_min=0.9 if s < 3 else 0.1))
        rows.append(row("a", s, "push 0.500", recovered_5_cycles=s < 3,
                        recovered_upright=s < 3))
    rows += [row("b", s, "free_run") for s in (10, 11)]  # set b: free runs only
    return pd.DataFrame(rows)


def test_criteria_counts_each_reading():
    v = replay_verdict.criteria(frame())
    a, b = v.loc["a"], v.loc["b"]
    assert (a["n"], a["free_run_passes"], a["flip_back"], a["sensors_cut_passes"]) == (5, 4, 3, 0)
    assert (a["points"], a["points_back"], a["points_back_upright"]) == (2, 1, 0)
    assert (a["pushes_back"], a["pushes_back_upright"], a["pushes"]) == (8, 6, 10)
    assert (b["n"], b["free_run_passes"]) == (2, 2)
    assert pd.isna(b["flip_back"]) and pd.isna(b["points"]) and pd.isna(b["sensors_cut_passes"])
    # at a share of 3 of 5 both points count, and with the robot upright both too
    v = replay_verdict.criteria(frame(), share=0.6)
    assert (v.loc["a", "points_back"], v.loc["a", "points_back_upright"]) == (2, 2)


def test_criteria_by_two_columns():
    f = pd.concat([frame().assign(gait="walk"), frame().assign(gait="bound")])
    v = replay_verdict.criteria(f, by=["gait", "seed_set"])
    assert list(v.index) == [("walk", "a"), ("walk", "b"), ("bound", "a"), ("bound", "b")]
    assert v.loc[("bound", "a"), "flip_back"] == 3


def test_around_the_cycle():
    a = replay_verdict.around_the_cycle(frame())
    assert a["phase"].tolist() == [0.0, 0.5]
    assert a["recovered_5_cycles"].tolist() == [5, 3] and a["upright"].tolist() == [3, 5]
    assert a["recovered_upright"].tolist() == [3, 3] and a["n"].tolist() == [5, 5]


@pytest.mark.parametrize("share", [0, 1.5, True, "0.8"])
def test_share_is_checked(share):
    with pytest.raises(ValueError, match="share = .*allowed: a fraction in"):
        replay_verdict.criteria(frame(), share=share)


def test_missing_columns_are_named():
    with pytest.raises(ValueError, match=r"no column\(s\) \['gait'\]"):
        replay_verdict.criteria(frame(), by=["gait"])


def test_push_tests_named_as_push_rows_reads_them():
    push = {"kind": "push", "start_s": 3.0, "duration_s": 0.2, "force_N": [0.0, 20.0, 0.0]}
    tests = replay_verdict.push_tests(push, 1.44, 8, after_s=7.0, warmup_s=4.0)
    assert [t.name for t in tests] == [f"push {k / 8:.3f}" for k in range(8)]
    # the first cycle starting at or after 7 s from home: cycle 11 of 1.44 Hz (7.64 s)
    starts = [t.disturbances[0]["start_s"] + 4.0 for t in tests]
    np.testing.assert_allclose(starts, (11 + np.arange(8) / 8) / 1.44, atol=1e-6)
    assert all(t.disturbances[0]["force_N"] == push["force_N"] for t in tests)
    assert push["start_s"] == 3.0  # the caller's push is left as it was
    frame = pd.DataFrame({"seed_set": "s", "seed": 0, "test": [t.name for t in tests],
                          "upright_min": 1.0, "recovered_5_cycles": True,
                          "recovered_upright": True})
    np.testing.assert_allclose(replay_verdict.push_rows(frame)["phase"], np.arange(8) / 8,
                               atol=5e-4)
    with pytest.raises(ValueError, match="points = 0"):
        replay_verdict.push_tests(push, 1.44, 0)


def test_overall_rates_count_every_seed_set_and_a_missing_reading_as_a_miss():
    free = pd.DataFrame({"bound": ["a", "a", "a", "b"], "seed_set": ["x", "y", "y", "x"],
                         "passes": [True, False, True, True]})
    flips = pd.DataFrame({"bound": ["a", "a", "b"], "seed_set": ["x", "y", "x"],
                          "recovered_5_cycles": [True, np.nan, False]})
    r = replay_verdict.overall_rates(free, flips, "bound")
    got = {(row.reading[:4], row.bound): (row.passes, row.n) for row in r.itertuples()}
    assert got == {("free", "a"): (2, 3), ("free", "b"): (1, 1),
                   ("gait", "a"): (1, 2), ("gait", "b"): (0, 1)}
    assert set(r["seeds"]) == {"all"}
    with pytest.raises(ValueError, match="by = 'seed'; allowed: a column of both frames"):
        replay_verdict.overall_rates(free, flips, "seed")


def test_free_run_spread_per_group():
    free = pd.DataFrame({"candidate": ["a", "a", "b"], "freq_err_rel": [0.01, 0.03, 0.02],
                         "nrmse": [0.2, 0.4, 0.1], "nrmse_windowed": [0.1, 0.3, 0.05]})
    s = replay_verdict.free_run_spread(free, "candidate")
    assert s.loc["a"].tolist() == pytest.approx([0.02, 0.4, 0.2])
    assert s.loc["b"].tolist() == pytest.approx([0.02, 0.1, 0.05])
    with pytest.raises(ValueError, match="free lacks \\['nrmse'\\]"):
        replay_verdict.free_run_spread(free.drop(columns="nrmse"), "candidate")


def test_tidy_names_each_section_and_group_and_refuses_duplicates():
    f = frame().assign(flips=[[1.0, 2.0]] * len(frame()))  # a list column: left out
    t = replay_verdict.tidy({"verdict": (f, ["seed_set"]), "check": (frame().head(2), [])})
    assert list(t.columns[:3]) == ["condition", "seed", "test"] and "flips" not in t
    assert t["condition"].unique().tolist() == ["verdict: a", "verdict: b", "check"]
    assert len(t) == len(f) + 2 and t["seed_set"].iloc[0] == "a"
    with pytest.raises(ValueError, match="rows share their condition, seed and test"):
        replay_verdict.tidy({"twice": (pd.concat([frame(), frame()]), ["seed_set"])})
    with pytest.raises(ValueError, match=r"replayed has no column\(s\) \['gait'\]"):
        replay_verdict.tidy({"x": (frame(), ["gait"])})
    with pytest.raises(ValueError, match="at least one section"):
        replay_verdict.tidy({})
