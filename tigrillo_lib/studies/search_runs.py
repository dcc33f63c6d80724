"""The push-aware searches as studies 10, 11 and 12 run them, cached, and the pushes those
studies give them.

:func:`push_trials` is a :class:`~tigrillo_lib.studies.push_search.PushTrials` (or a
:class:`~tigrillo_lib.studies.spread_push.SpreadPushTrials`) pushed as a notebook's push
disturbance (:data:`~tigrillo_lib.experiments.NOTEBOOK_DISTURBANCES`' dict: its force and
duration). :func:`cached_search` is one CMA-ES search from a gait file under such trials
(:func:`~tigrillo_lib.studies.push_search.search_push_gait`, or
:func:`~tigrillo_lib.studies.spread_push.search_spread_gait` for spread trials), cached in
``push_search`` (``spread_push_search``) on the gait file's fingerprint, the trials and the
search's settings, with those modules' versions: the entries the notebooks made.
:func:`start_scores` scores the start as a search under given trials scores its individuals,
:func:`cached_searches` runs several kinds of search over their seeds, and
:func:`search_table` sets the start beside what they found (studies 11 and 12).

Nothing here computes a result of its own (so no result family): it names what the search
modules compute.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import pandas as pd

from tigrillo_lib import experiments, gaits
from tigrillo_lib.infra import cache, checks
from tigrillo_lib.studies import push_search, spread_push


class _SearchKind(NamedTuple):
    """What a kind of trials is searched and scored by, and where its searches are cached."""

    store: str
    search: Callable[..., gaits.SearchResult]
    version: Mapping[str, int]
    evaluator: type


def _search_kind(trials: Any) -> _SearchKind:
    """The search, cache store, version and evaluator of ``trials``' kind: spread trials
    (:class:`~tigrillo_lib.studies.spread_push.SpreadPushTrials`) have their own, every other
    :class:`~tigrillo_lib.studies.push_search.PushTrials` push_search's. The one place that
    tells the kinds apart."""
    if isinstance(trials, spread_push.SpreadPushTrials):
        return _SearchKind("spread_push_search", spread_push.search_spread_gait,
                           spread_push.VERSION, spread_push.SpreadPushedEvaluator)
    if isinstance(trials, push_search.PushTrials):
        return _SearchKind("push_search", push_search.search_push_gait, push_search.VERSION,
                           push_search.PushedEvaluator)
    raise ValueError(f"trials = {trials!r}; allowed: a push_search.PushTrials "
                     "(or spread_push.SpreadPushTrials)")


def push_trials(push: Mapping[str, Any], *, after_s: float,
                kind: type[push_search.PushTrials] = push_search.PushTrials,
                **settings: Any) -> push_search.PushTrials:
    """``kind`` (:class:`~tigrillo_lib.studies.push_search.PushTrials` or a subclass) pushing
    with ``push``'s force (``force_N``) for its ``duration_s``, in the target's first cycle
    from ``after_s`` since home; ``settings`` are the other fields (``kind`` checks them)."""
    if not isinstance(push, Mapping) or not {"force_N", "duration_s"} <= set(push):
        raise ValueError(f"push = {push!r}; allowed: a push disturbance as a dict, with "
                         "'force_N' and 'duration_s' (experiments.NOTEBOOK_DISTURBANCES')")
    if not (isinstance(kind, type) and issubclass(kind, push_search.PushTrials)):
        raise ValueError(f"kind = {kind!r}; allowed: push_search.PushTrials or a subclass")
    return kind(force_N=tuple(push["force_N"]), duration_s=push["duration_s"], after_s=after_s,
                **settings)


def cached_search(start_path: str | os.PathLike, trials: push_search.PushTrials, *,
                  generations: int, popsize: int, sigma0: float, seed: int,
                  label: str | None = "") -> gaits.SearchResult:
    """One CMA-ES search (``seed``) from the gait in the file ``start_path`` under
    ``trials``, cached (module doc): spread trials by
    :func:`~tigrillo_lib.studies.spread_push.search_spread_gait`, others by
    :func:`~tigrillo_lib.studies.push_search.search_push_gait`. Unless ``label`` is None a
    line says ``label``, the seed, the best fitness and how long the search and this call
    took."""
    kind = _search_kind(trials)
    cfg = dict(generations=checks.number("generations", generations, 1, integer=True),
               popsize=checks.number("popsize", popsize, 2, integer=True),
               sigma0=sigma0, seed=seed)
    checks.number("sigma0", sigma0, 0.0, strict=True)
    start_path = str(start_path)
    t0 = time.perf_counter()
    res = cache.cached(kind.store, {"gait": experiments.gait_fingerprint(start_path),
                                    "trials": trials, **cfg},
                       lambda: kind.search(gaits.load_gait(start_path), trials, progress=False,
                                           **cfg),
                       version=kind.version)
    if label is not None:
        print(f"{label}search seed {seed}: best {res.cma.best_fitness:.2f} (search "
              f"{res.wall_s:.0f} s, this call {time.perf_counter() - t0:.0f} s)")
    return res


#: The readings of a push-aware search's fitness (its ``best_evaluation``) as the search
#: tables head them.
EVALUATION_COLUMNS = {"fitness": "fitness (m)", "pushed_fitness": "pushes' mean (m)",
                      "fell": "its pushes fell", "straight_dx_m": "unpushed along x (m)",
                      "straight_dy_m": "unpushed sideways (m)", "straight_fell": "unpushed fell",
                      "straight_knee_read_nrmse": "unpushed knee read (NRMSE)"}


def start_scores(start: gaits.Gait, trials: push_search.PushTrials) -> dict[str, float]:
    """The gait ``start`` scored as a search under ``trials`` scores an individual (at the
    push points its own parameters fix): :class:`~tigrillo_lib.studies.push_search.PushedEvaluator`,
    or :class:`~tigrillo_lib.studies.spread_push.SpreadPushedEvaluator` for spread trials;
    each reading as a float."""
    with _search_kind(trials).evaluator(trials, start.params.frequency_hz, start.body_variant,
                   start.cpg_config) as ev:
        return {k: float(v[0]) for k, v in ev.evaluate([start.params]).items()}


def cached_searches(start_path: str | os.PathLike,
                    searches: Mapping[str, tuple[str, push_search.PushTrials, float,
                                                 Sequence[int]]], *,
                    name: str, generations: int, popsize: int,
                    label: Callable[[push_search.PushTrials], str] | None = None
                    ) -> dict[str, tuple[gaits.SearchResult, push_search.PushTrials, str]]:
    """Every search of ``searches`` (kind -> its candidates' name prefix, trials, initial
    step and CMA-ES seeds), one :func:`cached_search` per seed, kind after kind: candidate
    name (``"<name>-<prefix>seed<seed>"``) -> (the search's result, its trials, its kind).
    ``label(trials)`` begins each search's line (default: nothing)."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name = {name!r}; allowed: a non-empty string (the candidates' stem)")
    if not searches:
        raise ValueError("searches = {}; allowed: at least one kind of search")
    from tqdm.auto import tqdm

    return {f"{name}-{prefix}seed{s}": (
                cached_search(start_path, trials, generations=generations, popsize=popsize,
                              sigma0=sigma0, seed=s,
                              label="" if label is None else label(trials)), trials, kind)
            for kind, (prefix, trials, sigma0, seeds) in searches.items()
            for s in tqdm(seeds, desc=f"{kind} searches")}


def search_table(start_name: str,
                 searches: Mapping[str, tuple[str, push_search.PushTrials, float,
                                              Sequence[int]]],
                 start: Mapping[str, Mapping[str, float]],
                 found: Mapping[str, tuple[gaits.SearchResult, push_search.PushTrials, str]],
                 *, pushes: bool = False) -> pd.DataFrame:
    """A row per kind of search of ``searches`` (as :func:`cached_searches` takes them) for
    the start ``start_name``, scored as that search scores (``start``: kind -> the start's
    :func:`start_scores` under its trials), then a row per gait found (``found``, as
    :func:`cached_searches` gives them): ``gait``, with ``pushes`` the trials' push count
    (``pushes``), ``a fall (m)``, the :data:`EVALUATION_COLUMNS` and the search's ``wall_s``
    (None for the start)."""
    missing = [kind for kind in searches if kind not in start]
    if missing:
        raise ValueError(f"start has no scores for the kinds {missing}; allowed: a mapping "
                         f"with every kind of searches, {list(searches)}")

    def row(name, trials, scores, wall_s):
        return {"gait": name, **({"pushes": trials.points} if pushes else {}),
                "a fall (m)": trials.fall_penalty_m,
                **{c: scores[k] for k, c in EVALUATION_COLUMNS.items()}, "wall_s": wall_s}

    return pd.DataFrame([row(start_name, tr, start[kind], None)
                         for kind, (_, tr, _, _) in searches.items()]
                        + [row(name, tr, r.best_evaluation, r.wall_s)
                           for name, (r, tr, _) in found.items()])


__all__ = ["EVALUATION_COLUMNS", "push_trials", "cached_search", "cached_searches",
           "start_scores", "search_table"]
