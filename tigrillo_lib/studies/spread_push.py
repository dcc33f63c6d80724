"""A push-aware gait search whose pushes come in several cycles, not one.

:mod:`tigrillo_lib.studies.push_search` pushes each individual at ``points`` points of one cycle (the
first from ``PushTrials.after_s`` since home). ``studies/12_bound_push`` (section 1) found what that
misses: ``studies/11_knee_bound``'s second search (its section 1) found a bound whose taught target, played open loop, stands through the
push at every point of the cycle its search pushed in (from 7.64 s since home) and falls
after a push about the start of the cycle in 6 of 8 other cycles, and after notebook 05's
push (7.00 s) itself. The body does not come back to the same state at the same phase of
every cycle, so one cycle's margin is not every cycle's.

:class:`SpreadPushTrials` is a :class:`~tigrillo_lib.studies.push_search.PushTrials` whose pushes
are spread over ``cycles`` consecutive cycles, the first that starts at or after ``after_s``;
:class:`SpreadPushedEvaluator` pushes each individual at ``points`` points, each in a rollout
of its own: point ``k`` at ``(k + u) / points`` of its cycle (``u`` drawn per call, as
:class:`~tigrillo_lib.studies.push_search.PushedEvaluator` draws it) and in cycle ``c_k`` of the
``cycles``, the ``c_k`` a permutation drawn from another hash of the call's parameters and
``seed``, tiled when there are more points than cycles (with ``points == cycles`` each cycle
gets one push and, over a search, each cycle every phase). Every rollout runs to
``recover_s`` after the last cycle, so all have one length and their displacements compare.
A push is placed by its *position*: the cycle (0 to ``cycles - 1``, from the first) plus the
phase in it, ``start_s(position)`` its start since home.

:func:`search_spread_gait` is :func:`~tigrillo_lib.studies.push_search.search_push_gait` with
this evaluator (the unpushed rollout, its knee read and the fall penalty as there); the
sweep, the phase draw and the search are push_search's.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tigrillo_lib import cpg, gaits
from tigrillo_lib.cpg import CPGParams
from tigrillo_lib.infra.cache import family
from tigrillo_lib.studies import push_search
from tigrillo_lib.studies.push_search import PushedEvaluator, PushTrials, params_hash

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("spread_push", 1, push_search.VERSION)


@dataclass(frozen=True)
class SpreadPushTrials(PushTrials):
    """:class:`~tigrillo_lib.studies.push_search.PushTrials` with the pushes over ``cycles``
    consecutive cycles from the first at or after ``after_s`` (module doc)."""

    cycles: int = 8

    def __post_init__(self) -> None:
        super().__post_init__()
        if isinstance(self.cycles, bool) or not isinstance(self.cycles, int) or not (
                1 <= self.cycles <= 64):
            raise ValueError(f"SpreadPushTrials.cycles = {self.cycles!r}; allowed: an "
                             "integer 1-64")

    def start_s(self, position: float, frequency_hz: float) -> float:
        """When (s since home) the push at ``position`` starts: ``position`` is the cycle
        (0 to ``cycles - 1``, counted from :meth:`first_cycle`) plus the phase in it."""
        if not (math.isfinite(position) and 0.0 <= position < self.cycles):
            raise ValueError(f"position = {position!r}; allowed: [0, {self.cycles}) (the "
                             "cycle, from the first, plus the phase in it)")
        return (self.first_cycle(frequency_hz) + position) / frequency_hz

    def rollout_s(self, frequency_hz: float) -> float:
        """How long each pushed rollout runs: to ``recover_s`` after the last of the
        ``cycles``, in whole 20 ms loop steps."""
        end = (self.first_cycle(frequency_hz) + self.cycles) / frequency_hz + self.recover_s
        return math.ceil(end / cpg.LOOP_DT_S - 1e-9) * cpg.LOOP_DT_S


def _draw(params: Sequence[CPGParams], seed: int, label: str) -> np.random.Generator:
    """A generator fixed by the parameter sets, ``seed`` and ``label``."""
    return np.random.default_rng(params_hash(params, f"/{seed}/{label}"))


class SpreadPushedEvaluator(PushedEvaluator):
    """A :class:`~tigrillo_lib.studies.push_search.PushedEvaluator` that pushes over several cycles:
    ``trials`` a :class:`SpreadPushTrials`; :meth:`phases` gives positions (cycle plus phase)
    and :meth:`sweep` takes them. The scores are the base class's."""

    label = "spread"

    def __init__(self, trials: SpreadPushTrials, *args, **kwargs):
        if not isinstance(trials, SpreadPushTrials):
            raise ValueError(f"trials = {trials!r}; allowed: a spread_push.SpreadPushTrials")
        super().__init__(trials, *args, **kwargs)

    def phases(self, params: Sequence[CPGParams]) -> np.ndarray:
        """The positions ``evaluate(params)`` pushes at (module doc): cycle plus phase."""
        tr = self.trials
        phase = super().phases(params)  # (k + u) / points, u the base class's draw
        rng = _draw(params, tr.seed, "cycles")
        reps = -(-tr.points // tr.cycles)
        cycle = np.concatenate([rng.permutation(tr.cycles) for _ in range(reps)])[:tr.points]
        return cycle + phase


def search_spread_gait(gait: gaits.Gait, trials: SpreadPushTrials, *, generations: int = 30,
                       popsize: int = 25, sigma0: float = 0.1, seed: int = 1,
                       settle_s: float = 2.0,
                       checkpoint: str | os.PathLike | None | bool = True,
                       progress: bool = True) -> gaits.SearchResult:
    """:func:`~tigrillo_lib.studies.push_search.search_push_gait` judging each individual
    pushed over several cycles (:class:`SpreadPushedEvaluator`); its checkpoints are named
    ``...-spread-seed<k>-...``."""
    return push_search.search_push_gait(gait, trials, generations=generations, popsize=popsize,
                                        sigma0=sigma0, seed=seed, settle_s=settle_s,
                                        checkpoint=checkpoint, progress=progress,
                                        evaluator=SpreadPushedEvaluator)


__all__ = ["SpreadPushTrials", "SpreadPushedEvaluator", "search_spread_gait"]
