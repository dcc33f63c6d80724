"""The push-aware searches as notebooks 13, 16 and 20 run them, cached, and the pushes that
notebooks 13, 16, 19 and 20 give them.

:func:`push_trials` is a :class:`~tigrillo_lib.studies.push_search.PushTrials` (or a
:class:`~tigrillo_lib.studies.spread_push.SpreadPushTrials`) pushed as a notebook's push
disturbance (:data:`~tigrillo_lib.experiments.NOTEBOOK_DISTURBANCES`' dict: its force and
duration). :func:`cached_search` is one CMA-ES search from a gait file under such trials
(:func:`~tigrillo_lib.studies.push_search.search_push_gait`, or
:func:`~tigrillo_lib.studies.spread_push.search_spread_gait` for spread trials), cached in
``push_search`` (``spread_push_search``) on the gait file's fingerprint, the trials and the
search's settings, with those modules' versions: the entries the notebooks made.

Nothing here computes a result of its own (so no result family): it names what the search
modules compute.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from typing import Any

from tigrillo_lib import experiments, gaits
from tigrillo_lib.infra import cache, checks
from tigrillo_lib.studies import push_search, spread_push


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
    if not isinstance(trials, push_search.PushTrials):
        raise ValueError(f"trials = {trials!r}; allowed: a push_search.PushTrials "
                         "(or spread_push.SpreadPushTrials)")
    cfg = dict(generations=checks.number("generations", generations, 1, integer=True),
               popsize=checks.number("popsize", popsize, 2, integer=True),
               sigma0=sigma0, seed=seed)
    checks.number("sigma0", sigma0, 0.0, strict=True)
    if isinstance(trials, spread_push.SpreadPushTrials):
        store, search, version = ("spread_push_search", spread_push.search_spread_gait,
                                  spread_push.VERSION)
    else:
        store, search, version = "push_search", push_search.search_push_gait, push_search.VERSION
    start_path = str(start_path)
    t0 = time.perf_counter()
    res = cache.cached(store, {"gait": experiments.gait_fingerprint(start_path),
                               "trials": trials, **cfg},
                       lambda: search(gaits.load_gait(start_path), trials, progress=False,
                                      **cfg),
                       version=version)
    if label is not None:
        print(f"{label}search seed {seed}: best {res.cma.best_fitness:.2f} (search "
              f"{res.wall_s:.0f} s, this call {time.perf_counter() - t0:.0f} s)")
    return res


__all__ = ["push_trials", "cached_search"]
