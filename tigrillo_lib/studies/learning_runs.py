"""Learning runs over a set of seeds, in cached batches, and their cached replays from home:
how notebooks 14-19 make them.

``learn(exp, seeds, batch)`` learns ``seeds`` ``batch`` at a time, each batch its own cache
entry (the ``cached_train_and_test`` of :mod:`~tigrillo_lib.studies.push_learning` for a
:class:`~tigrillo_lib.studies.push_learning.PushLearningExperiment`, of
:mod:`~tigrillo_lib.studies.flip_learning` for a
:class:`~tigrillo_lib.studies.flip_learning.FlipLearningExperiment`, of
:mod:`~tigrillo_lib.studies.closed_learning` otherwise), so a long seed set
goes on from the batches it had finished. ``replays(result, tests)`` replays one such run
from home under ``tests`` (:func:`tigrillo_lib.studies.replay_cache.cached_replay_tests`), in the
store and on the code its kind of learning is cached on. Any notebook asking for the same
experiment, seeds and tests reads the same entries.

Kept beside the learning code (nothing it caches on imports this module), so editing it
leaves every cached run valid.
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

from tigrillo_lib import experiments
from tigrillo_lib.infra import checks
from tigrillo_lib.infra.cache import family
from tigrillo_lib.studies import closed_learning, flip_learning, push_learning, replay, replay_cache

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("learning_runs", 1, push_learning.VERSION, replay.VERSION)


def _kind(exp: experiments.GaitExperiment) -> str:
    """The module ``exp``'s learning is cached on (a push-learning experiment is a
    flip-learning one without flips, so it is asked first)."""
    if isinstance(exp, push_learning.PushLearningExperiment):
        return "push_learning"
    if isinstance(exp, flip_learning.FlipLearningExperiment):
        return "flip_learning"
    return "closed_learning"


_MODULES = {"push_learning": push_learning, "flip_learning": flip_learning,
            "closed_learning": closed_learning}


def learn(exp: closed_learning.ClosedLearningExperiment, seeds: Sequence[int], batch: int,
          *, progress: bool = False) -> list[experiments.GaitResult]:
    """The learning runs of ``exp`` on ``seeds``, ``batch`` seeds at a time (in order; the
    last batch may be shorter), each batch cached."""
    batch = checks.number("batch", batch, 1, integer=True)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds = []; allowed: at least one seed")
    train = _MODULES[_kind(exp)].cached_train_and_test  # looked up at the call
    return [train(exp, seeds[i: i + batch], progress=progress)
            for i in range(0, len(seeds), batch)]


def replays(result: experiments.GaitResult, tests: Sequence[replay.ReplayTest], *,
            warmup_s: float = 4.0) -> pd.DataFrame:
    """``result``'s controllers replayed from home under ``tests`` after ``warmup_s`` of the
    taught target (:func:`tigrillo_lib.studies.replay.replay_tests`), cached on the run and the
    tests: in ``push_learning_replay`` for a push-learning run, ``flip_learning_replay``
    for a flip-learning run, ``closed_learning_replay`` otherwise (notebooks 14-19's
    entries)."""
    module = _kind(result.experiment)
    return replay_cache.cached_replay_tests(result, tests, store=f"{module}_replay",
                                            warmup_s=warmup_s)
