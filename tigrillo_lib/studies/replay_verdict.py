"""Issue #5's criteria counted on replays, per group of seeds.

The rows are :func:`tigrillo_lib.studies.replay.replay_tests`' (one per seed and test), with the
tests named as ``studies/10_walk_disturbances`` names them: ``"free_run"``, ``"flip"``, ``"sensors_cut"`` and
``"push <phase>"`` (the push's point of the target's cycle, 0-1). :func:`criteria` counts,
per group: the free runs passing as stated, the flips whose gait is back within 5 cycles,
the free runs with the sensors cut passing (each as stated, :func:`~tigrillo_lib.experiments.passes`), and the points of the cycle at which the gait
is back after the push (and back with the robot upright) in at least ``share`` of the seeds.
A reading not recovered (NaN: no gait reference to measure against) counts as not back.

:func:`push_tests` builds the push replays so named (one per point of the cycle);
:func:`overall_rates` gives the free runs' and the flips' rates over every seed set,
:func:`free_run_spread` the spread of the free runs' readings per group; :func:`tidy` a
study's replays as one tidy table (:func:`tigrillo_lib.infra.io.write_tidy`).

Used by studies 10 and 11 (``10_walk_disturbances``, ``11_knee_bound``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from tigrillo_lib import experiments
from tigrillo_lib.infra import io, stats
from tigrillo_lib.infra.cache import family
from tigrillo_lib.studies import push_search, replay
from tigrillo_lib.studies.push_search import PushTrials

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("replay_verdict", 1, replay.VERSION, push_search.VERSION)

PUSH_PREFIX = "push "


def _check(replayed: pd.DataFrame, by: Sequence[str]) -> list[str]:
    by = [by] if isinstance(by, str) else list(by)
    missing = [c for c in (*by, "seed", "test") if c not in replayed]
    if missing:
        raise ValueError(f"replayed has no column(s) {missing}; allowed: replay.replay_tests' "
                         f"rows with the group columns by = {by}")
    return by


def _true(s: pd.Series) -> pd.Series:
    """True where a reading is True (NaN, missing: False)."""
    return s.eq(True)


def push_tests(push: dict, frequency_hz: float, points: int, *, after_s: float = 7.0,
               warmup_s: float = 4.0) -> list[replay.ReplayTest]:
    """One replay test per push at each of ``points`` points ``k / points`` of the target's
    cycle (frequency ``frequency_hz``), in its first cycle that starts at or after
    ``after_s`` since home (:meth:`~tigrillo_lib.studies.push_search.PushTrials.start_s`): ``push``
    (a push disturbance as a dict) with its ``start_s`` counted from the free run's start,
    ``warmup_s`` after home, rounded to the microsecond; named ``"push <phase>"``, as
    :func:`push_rows` reads them."""
    if isinstance(points, bool) or not isinstance(points, int) or points < 1:
        raise ValueError(f"points = {points!r}; allowed: an integer >= 1")
    trials = PushTrials(after_s=after_s)
    return [replay.ReplayTest(f"{PUSH_PREFIX}{ph:.3f}", ({
        **push, "start_s": round(trials.start_s(ph, frequency_hz) - warmup_s, 6)},))
        for ph in np.arange(points) / points]


def push_rows(replayed: pd.DataFrame) -> pd.DataFrame:
    """The push replays, with ``phase`` (from the test's name) and ``upright`` (the torso's
    uprightness never below :data:`~tigrillo_lib.experiments.UPRIGHT_MIN`)."""
    p = replayed[replayed["test"].astype(str).str.startswith(PUSH_PREFIX)].copy()
    p["phase"] = p["test"].str.slice(len(PUSH_PREFIX)).astype(float)
    p["upright"] = p["upright_min"] >= experiments.UPRIGHT_MIN
    for c in ("recovered_5_cycles", "recovered_upright"):
        p[c] = _true(p[c])
    return p


def around_the_cycle(replayed: pd.DataFrame, by: Sequence[str] = ("seed_set",)) -> pd.DataFrame:
    """Per group and point of the cycle: the seeds pushed there, the gait back within 5
    cycles, the robot upright, and both."""
    by = _check(replayed, by)
    return push_rows(replayed).groupby([*by, "phase"], sort=False).agg(
        n=("seed", "size"), recovered_5_cycles=("recovered_5_cycles", "sum"),
        upright=("upright", "sum"), recovered_upright=("recovered_upright", "sum")).reset_index()


def criteria(replayed: pd.DataFrame, by: Sequence[str] = ("seed_set",), *,
             share: float = 0.8) -> pd.DataFrame:
    """Issue #5's criteria per group of ``by`` (module doc): one row per group with free
    runs, indexed by ``by``; counts are empty where a group has no such test."""
    by = _check(replayed, by)
    if isinstance(share, bool) or not isinstance(share, int | float) or not 0 < share <= 1:
        raise ValueError(f"share = {share!r}; allowed: a fraction in (0, 1]")

    def groups(frame):  # {group key: its rows}, keyed as the free runs' groups below
        return dict(list(frame.groupby(by, sort=False)))

    flips = groups(replayed[replayed["test"] == "flip"])
    cuts = groups(replayed[replayed["test"] == "sensors_cut"])
    pushes = groups(push_rows(replayed))
    none = replayed.iloc[:0]
    no_pushes = push_rows(none)
    rows = []
    for key, fr in replayed[replayed["test"] == "free_run"].groupby(by, sort=False):
        fl, cut = flips.get(key, none), cuts.get(key, none)
        pt = pushes.get(key, no_pushes).groupby("phase").agg(
            n=("seed", "size"), back=("recovered_5_cycles", "sum"),
            back_up=("recovered_upright", "sum"))
        tested = len(pt) > 0
        rows.append({
            **dict(zip(by, key, strict=True)), "n": len(fr),
            "free_run_passes": int(experiments.passes(fr).sum()),
            "flip_back": int(_true(fl["recovered_5_cycles"]).sum()) if len(fl) else None,
            "sensors_cut_passes": int(experiments.passes(cut).sum()) if len(cut) else None,
            "points": len(pt) if tested else None,
            "points_back": int((pt["back"] >= share * pt["n"]).sum()) if tested else None,
            "points_back_upright": (int((pt["back_up"] >= share * pt["n"]).sum())
                                    if tested else None),
            "pushes_back": int(pt["back"].sum()) if tested else None,
            "pushes_back_upright": int(pt["back_up"].sum()) if tested else None,
            "pushes": int(pt["n"].sum()) if tested else None})
    out = pd.DataFrame(rows)
    if out.empty:
        return out
    return out.set_index(by).astype("Int64")


def overall_rates(free: pd.DataFrame, flips: pd.DataFrame, by: str) -> pd.DataFrame:
    """Per value of the column ``by``, over every seed set (``seeds`` = ``"all"``): the rate
    of the free runs of ``free`` passing as stated (``passes``) and of the flips of ``flips``
    back within 5 cycles (``recovered_5_cycles``), each with its interval
    (:func:`tigrillo_lib.infra.stats.pass_rates`; a missing reading counts as a miss), a row
    per value and ``reading``."""
    if not isinstance(by, str) or by not in free or by not in flips:
        raise ValueError(f"by = {by!r}; allowed: a column of both frames")
    return pd.concat([
        stats.pass_rates(free.assign(seeds="all"), [by, "seeds"], ["passes"]).assign(
            reading="free run passes as stated"),
        stats.pass_rates(flips.assign(seeds="all"), [by, "seeds"],
                         ["recovered_5_cycles"]).assign(
            reading="gait back within 5 cycles of the flip")], ignore_index=True)


def free_run_spread(free: pd.DataFrame, by: str) -> pd.DataFrame:
    """Per value of the column ``by`` (the index) over the free runs ``free`` (replay rows
    of the ``free_run`` test): the median frequency error (``freq_err_median``), the largest
    one-lag NRMSE (``nrmse_max``) and the median windowed NRMSE (``nrmse_windowed_median``);
    to join to :func:`criteria`'s rows."""
    missing = [c for c in (by, "freq_err_rel", "nrmse", "nrmse_windowed") if c not in free]
    if not isinstance(by, str) or missing:
        raise ValueError(f"by = {by!r}, free lacks {missing}; allowed: a column of free, "
                         "the free runs' readings among its columns")
    return free.groupby(by).agg(
        freq_err_median=("freq_err_rel", "median"), nrmse_max=("nrmse", "max"),
        nrmse_windowed_median=("nrmse_windowed", "median"))


def tidy(sections: Mapping[str, tuple[pd.DataFrame, Sequence[str]]]) -> pd.DataFrame:
    """A study's replays as one tidy table (:func:`tigrillo_lib.infra.io.check_tidy`: one row
    per condition, seed and test): for each ``label -> (replayed, by)`` the rows of
    ``replayed`` (:func:`~tigrillo_lib.studies.replay.replay_tests`' rows), their condition
    ``"<label>: <the values of by>"`` (the columns of ``by`` kept too), in the order given.
    Columns holding lists or dicts are left out (a CSV cell holds one value)."""
    frames = []
    for label, (replayed, by) in sections.items():
        if not isinstance(label, str) or not label:
            raise ValueError(f"section label {label!r}; allowed: a non-empty str")
        by = _check(replayed, by)
        frames.append(replayed.assign(condition=(
            f"{label}: " + replayed[by].astype(str).agg(" ".join, axis=1)) if by else label))
    if not frames:
        raise ValueError("sections = {}; allowed: at least one section of replays")
    out = pd.concat(frames, ignore_index=True)
    nested = [c for c in out if out[c].map(lambda v: isinstance(v, list | dict | tuple)).any()]
    return io.check_tidy(out.drop(columns=nested), what="the replays' tidy table")


__all__ = ["PUSH_PREFIX", "push_tests", "push_rows", "around_the_cycle", "criteria",
           "overall_rates", "free_run_spread", "tidy"]
