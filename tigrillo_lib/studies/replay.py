"""Trained controllers replayed from home under a list of tests, measured as notebook 05's.

:func:`replay_tests` saves a learning run's readouts (:func:`~tigrillo_lib.experiments.save_controller`)
and replays each seed with :func:`~tigrillo_lib.experiments.run_controller` (the public API of
issue #5: a fresh reservoir of the seed, the body at home facing x, ``warmup_s`` of the taught
target with F = 0, then the readout alone) once per :class:`ReplayTest`. The first test is
the free run: its readout gives the gait reference each disturbed replay's recovery is
measured against (:func:`~tigrillo_lib.experiments.recovery_metrics`, after the test's first
disturbance). Distances are measured against the learning run's own open-loop references
(the taught target played open loop from home), as the tests that go on from learning are
(no ratio where the reference does not go forward).
Study 09's section 13 (``studies/09_free_run``) measures its replays this way
(:func:`replay_plans`, its experiments' disturbances, and :func:`with_distance_ratios` as plain
quotients); studies 10-12 use :func:`replay_tests`.
"""

from __future__ import annotations

import tempfile
from collections.abc import Sequence
from dataclasses import dataclass

import pandas as pd

from tigrillo_lib import experiments, gaits, metrics
from tigrillo_lib.infra.cache import family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("replay", 1, experiments.VERSION, gaits.VERSION, metrics.VERSION)


@dataclass(frozen=True)
class ReplayTest:
    """One replay of each seed: its ``name`` (the ``test`` column), the disturbances (as
    :data:`~tigrillo_lib.experiments.NOTEBOOK_DISTURBANCES`' dicts, times from the start of
    the free run) and whether the sensors are cut."""

    name: str
    disturbances: tuple[dict, ...] = ()
    sensors_cut: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"ReplayTest.name = {self.name!r}; allowed: a non-empty string")
        object.__setattr__(self, "disturbances", tuple(dict(d) for d in self.disturbances))
        for d in self.disturbances:
            experiments.disturbance_from_dict(d)  # validates it


def replay_tests(result: experiments.GaitResult, tests: Sequence[ReplayTest], *,
                 duration_s: float | None = None, warmup_s: float = 4.0) -> pd.DataFrame:
    """``result``'s controllers replayed from home once per test in ``tests`` (module doc),
    for ``duration_s`` (default: the experiment's ``test_s``) after ``warmup_s``. One row per
    (seed, test): ``gait``, ``seed``, ``test``, ``status``, ``diverged_after_s``, the
    free-run readings (:func:`~tigrillo_lib.experiments.free_run_metrics`), for a disturbed
    test the recovery readings, and the distance ratios
    (:data:`~tigrillo_lib.experiments.DISTANCE_READINGS`; ``*_vs_cpg`` too for a run taught a
    band-limited target). A result whose
    learning did not finish has no controller: refused (``save_controller``'s error)."""
    tests = list(tests)
    if not tests or tests[0].disturbances or tests[0].sensors_cut:
        raise ValueError(f"tests[0] = {tests[0] if tests else None!r}; allowed: the free run "
                         "(no disturbances, sensors on), the reference of the others")
    names = [t.name for t in tests]
    if len(set(names)) != len(names):
        raise ValueError(f"test names {names} repeat; allowed: one name per test")
    plans = [(t.name, tuple(experiments.disturbance_from_dict(d) for d in t.disturbances),
              t.sensors_cut) for t in tests]
    return with_distance_ratios(replay_plans(result, plans, duration_s=duration_s,
                                             warmup_s=warmup_s))


def replay_plans(result: experiments.GaitResult,
                 plans: Sequence[tuple[str, Sequence[experiments.Disturbance], bool]], *,
                 duration_s: float | None = None, warmup_s: float = 4.0) -> pd.DataFrame:
    """The rows of :func:`replay_tests` without the distance ratios, one replay of each seed
    per plan ``(name, disturbances, sensors_cut)`` (the disturbances as objects,
    :func:`~tigrillo_lib.experiments.disturbance_from_dict`'s); the first plan is the free
    run the others' recovery is measured against. Study 09 replays its experiments'
    disturbances so, named by their kind (its section 13)."""
    plans = list(plans)
    if not plans or plans[0][1] or plans[0][2]:
        raise ValueError(f"plans[0] = {plans[0] if plans else None!r}; allowed: the free run "
                         "(no disturbances, sensors on), the reference of the others")
    exp = result.experiment
    duration_s = exp.test_s if duration_s is None else duration_s
    gait = gaits.load_gait(experiments.gait_file(exp.gait))
    n_all = experiments.steps(warmup_s + duration_s) + 1
    cpg = experiments.gait_targets(gait, n_all)  # the CPG itself, as row k of step k
    ref_cols = [c for c in result.metrics if c.startswith("open_loop_")]
    refs = result.metrics[ref_cols].iloc[0].to_dict()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        npz, _ = experiments.save_controller(f"{tmp}/controller", result)
        for s in result.seeds:
            gait_ref = None
            for k, (name, dist, cut) in enumerate(plans):
                tr = experiments.run_controller(npz, duration_s, seed=s, disturbances=dist,
                                                sensors_cut=cut, warmup_s=warmup_s)
                t0 = float(tr.frame["time_s"].iloc[0]) - experiments.LOOP_DT_S
                row = {"gait": exp.gait, "seed": s, "test": name,
                       "status": tr.learner_status(0),
                       "diverged_after_s": (tr.stopped_at_s - t0 if tr.status == "diverged"
                                            else float("nan")),
                       **experiments.free_run_metrics(tr, 0, cpg_targets=cpg), **refs}
                if k == 0:
                    try:
                        gait_ref = metrics.gait_reference(
                            tr.leg_array("readout", 0)[int(2 * experiments.FS_HZ):],
                            experiments.FS_HZ)
                    except ValueError:  # no gait to measure against (it diverged, say)
                        gait_ref = None
                elif dist and gait_ref is not None:
                    row.update(experiments.recovery_metrics(tr, 0, dist[0], gait_ref, t0))
                rows.append(row)
    return pd.DataFrame(rows)


def with_distance_ratios(m: pd.DataFrame, *, forward_only: bool = True) -> pd.DataFrame:
    """``m`` (replay rows) with each of :data:`~tigrillo_lib.experiments.DISTANCE_READINGS`,
    e.g. ``distance_ratio = distance_m / open_loop_distance_m``, and its ``*_vs_cpg`` against
    the CPG's open loop for a run taught a band-limited target (its ``open_loop_cpg_*``
    columns). With ``forward_only`` NaN where the reference does not go forward (:func:`_ratio`,
    as :func:`replay_tests` gives them); without it the plain quotient (study 09's)."""
    if not isinstance(forward_only, bool):
        raise ValueError(f"forward_only = {forward_only!r}; allowed: True or False")
    ratio = _ratio if forward_only else (lambda distance, reference: distance / reference)
    for k in experiments.DISTANCE_READINGS:  # e.g. distance_ratio = distance_m / its reference
        base = k.removesuffix("_ratio")
        m[k] = ratio(m[f"{base}_m"], m[f"open_loop_{base}_m"])
        if f"open_loop_cpg_{base}_m" in m:  # taught a band-limited target: against the CPG too
            m[f"{k}_vs_cpg"] = ratio(m[f"{base}_m"], m[f"open_loop_cpg_{base}_m"])
    return m


def _ratio(distance: pd.Series, reference: pd.Series) -> pd.Series:
    """``distance / reference``, NaN where the reference does not go forward (<= 0): as
    :func:`tigrillo_lib.experiments.train_and_test` gives it, so a target that walks
    backwards gives no "share of its distance" for a copy that walks backwards too."""
    return (distance / reference).where(reference > 0)


__all__ = ["ReplayTest", "replay_tests", "replay_plans", "with_distance_ratios"]
