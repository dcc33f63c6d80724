"""Learning runs over a set of seeds, in cached batches, and their cached replays from home:
how studies 10-12 make them.

``learn(exp, seeds, batch)`` learns ``seeds`` ``batch`` at a time, each batch its own cache
entry (the ``cached_train_and_test`` of :mod:`~tigrillo_lib.flip_learning` for a
:class:`~tigrillo_lib.flip_learning.FlipLearningExperiment`, of
:mod:`~tigrillo_lib.closed_learning` otherwise), so a long seed set
goes on from the batches it had finished. ``replays(result, tests)`` replays one such run
from home under ``tests`` (:func:`tigrillo_lib.studies.replay_cache.cached_replay_tests`), in the
store of its kind of learning, keyed on that module's version. Any notebook asking for the same
experiment, seeds and tests reads the same entries.

:class:`Protocol` holds what studies 10-12 share: study 10's learning (its condition,
sizes and durations, the taught target's low-pass), the learning at F = 1 after the ramp,
the batch size, the replays' warm-up and their pushes around the cycle; its methods build
the experiments (:meth:`Protocol.experiment`, :meth:`Protocol.flip_experiment`), learn
(:meth:`Protocol.learn`), replay (:meth:`Protocol.replays`, :meth:`Protocol.replayed`) and
name the push replays (:meth:`Protocol.push_tests`) with those values, as each notebook's
copies of them did. The presets are the values those notebooks share: :data:`WALK_LEARNING`
(study 10's push walk's learning), :data:`BOUND_LEARNING` (study 10's bound's, 20 s at
F = 1; studies 11 and 12) and their smoke sizes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import pandas as pd

from tigrillo_lib import closed_learning, experiments, flip_learning
from tigrillo_lib.infra import checks
from tigrillo_lib.infra.cache import family
from tigrillo_lib.studies import (
    levers,
    replay,
    replay_cache,
    replay_verdict,
)

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("learning_runs", 2, flip_learning.VERSION, replay.VERSION)


def _kind(exp: experiments.GaitExperiment) -> str:
    """The module ``exp``'s learning is cached on."""
    if isinstance(exp, flip_learning.FlipLearningExperiment):
        return "flip_learning"
    return "closed_learning"


_MODULES = {"flip_learning": flip_learning, "closed_learning": closed_learning}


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
    tests: in ``flip_learning_replay`` for a flip-learning run, ``closed_learning_replay``
    otherwise (studies 10-12's entries)."""
    module = _kind(result.experiment)
    return replay_cache.cached_replay_tests(result, tests, store=f"{module}_replay",
                                            warmup_s=warmup_s)


@dataclass(frozen=True)
class Protocol:
    """The learning and the replays of studies 10-12 (module doc), one value a field, as
    the notebook's parameters give them (kept as given: an experiment built here is the
    notebook's own, the same cache entry).

    ``condition``, ``n_populations``, ``open_loop_s``, ``ramp_s``, ``test_s`` and
    ``target_lowpass_hz`` are :func:`tigrillo_lib.experiments.notebook_experiment`'s;
    ``closed_learn_s`` the seconds of learning at F = 1 after the ramp
    (:func:`tigrillo_lib.closed_learning.experiment`); ``batch`` the seeds learned per
    cache entry (:func:`learn`); ``warmup_s`` the taught target's seconds before a replay's
    free run (:func:`replays`); ``push_points`` and ``push_after_s`` the push replays: one per
    point ``k / push_points`` of the target's cycle, in its first cycle from ``push_after_s``
    since home (:func:`tigrillo_lib.studies.replay_verdict.push_tests`). Bad values are
    refused at construction, by name."""

    condition: str
    n_populations: int
    open_loop_s: float
    ramp_s: float
    test_s: float
    target_lowpass_hz: float | None
    closed_learn_s: float = 0.0
    batch: int = 10
    warmup_s: float = 4.0
    push_points: int = 8
    push_after_s: float = 7.0

    def __post_init__(self) -> None:
        if not isinstance(self.condition, str) or not self.condition:
            raise ValueError(f"condition = {self.condition!r}; allowed: a condition name, "
                             "e.g. 'tuned+lp3+s2'")
        for name in ("n_populations", "batch", "push_points"):
            checks.number(name, getattr(self, name), 1, integer=True)
        for name in ("open_loop_s", "ramp_s", "closed_learn_s", "warmup_s", "push_after_s"):
            checks.number(name, getattr(self, name), 0.0)
        checks.number("test_s", self.test_s, 0.0, strict=True)
        if self.target_lowpass_hz is not None:
            checks.number("target_lowpass_hz", self.target_lowpass_hz, 0.0, strict=True)

    def described(self, *, closed_learn: bool = True, **durations_s: float) -> dict:
        """What a notebook's results file says of the protocol's learning: ``n_populations``,
        ``condition``, ``target_lowpass_hz`` and ``durations_s`` (``open_loop``, ``ramp``,
        ``closed_learn`` unless not ``closed_learn``, ``test``, ``warmup``, then the notebook's
        own ``durations_s``, each a number of seconds)."""
        for k, v in durations_s.items():
            checks.number(f"durations_s[{k!r}]", v, 0.0)
        own = {"open_loop": self.open_loop_s, "ramp": self.ramp_s,
               **({"closed_learn": self.closed_learn_s} if closed_learn else {}),
               "test": self.test_s, "warmup": self.warmup_s}
        clash = sorted(set(own) & set(durations_s))
        if clash:
            raise ValueError(f"durations_s has {clash}; allowed: names other than the "
                             f"protocol's own, {sorted(own)}")
        return {"n_populations": self.n_populations, "condition": self.condition,
                "target_lowpass_hz": self.target_lowpass_hz,
                "durations_s": {**own, **durations_s}}

    def _learning(self) -> dict:
        """The keywords every experiment of the protocol is built with."""
        return dict(n_populations=self.n_populations, open_loop_s=self.open_loop_s,
                    ramp_s=self.ramp_s, test_s=self.test_s,
                    target_lowpass_hz=self.target_lowpass_hz, disturbances=(),
                    sensors_cut_test=False)

    def experiment(self, gait: str, *, closed_learn_s: float | None = None,
                   condition: str | None = None, lever: str | None = None
                   ) -> closed_learning.ClosedLearningExperiment:
        """The protocol's learning of ``gait`` (a gait name or file,
        :func:`~tigrillo_lib.closed_learning.experiment`; no disturbances while it
        learns, no sensors-cut test), with ``closed_learn_s`` or ``condition`` other than the
        protocol's if given, and the one change ``lever``
        (:func:`tigrillo_lib.studies.levers.with_lever`) if given."""
        exp = closed_learning.experiment(
            gait, self.condition if condition is None else condition,
            closed_learn_s=self.closed_learn_s if closed_learn_s is None else closed_learn_s,
            **self._learning())
        return exp if lever is None else levers.with_lever(exp, lever)

    def flip_experiment(self, gait: str, *, closed_learn_s: float, flips_s: Sequence[float],
                        flip_duration_s: float) -> flip_learning.FlipLearningExperiment:
        """The protocol's learning of ``gait`` with ``closed_learn_s`` at F = 1, flipped for
        ``flip_duration_s`` at each of ``flips_s`` (seconds into it;
        :func:`tigrillo_lib.flip_learning.experiment`)."""
        return flip_learning.experiment(
            gait, self.condition, closed_learn_s=closed_learn_s, learning_flips_s=flips_s,
            learning_flip_duration_s=flip_duration_s, **self._learning())

    def learn(self, exp: closed_learning.ClosedLearningExperiment, seeds: Sequence[int], *,
              batch: int | None = None) -> list[experiments.GaitResult]:
        """:func:`learn` of ``exp`` on ``seeds``, the protocol's ``batch`` (or ``batch``) seeds
        a cache entry."""
        return learn(exp, seeds, self.batch if batch is None else batch)

    def replays(self, result: experiments.GaitResult, tests: Sequence[replay.ReplayTest]
                ) -> pd.DataFrame:
        """:func:`replays` of ``result`` under ``tests`` after the protocol's warm-up."""
        return replays(result, tests, warmup_s=self.warmup_s)

    def replayed(self, exp: closed_learning.ClosedLearningExperiment, seeds: Sequence[int],
                 tests: Sequence[replay.ReplayTest]) -> pd.DataFrame:
        """``exp`` learned on ``seeds`` (:meth:`learn`), each batch's controllers replayed
        under ``tests`` (:meth:`replays`): their rows, batch after batch."""
        return pd.concat([self.replays(r, tests) for r in self.learn(exp, seeds)],
                         ignore_index=True)

    def push_tests(self, push: dict, frequency_hz: float) -> list[replay.ReplayTest]:
        """The protocol's push replays of a target of ``frequency_hz``: ``push`` (a push
        disturbance as a dict, :data:`~tigrillo_lib.experiments.NOTEBOOK_DISTURBANCES`') at
        each of ``push_points`` points of its first cycle from ``push_after_s`` since home
        (:func:`tigrillo_lib.studies.replay_verdict.push_tests`)."""
        return replay_verdict.push_tests(push, frequency_hz, self.push_points,
                                         after_s=self.push_after_s, warmup_s=self.warmup_s)


#: Study 10's learning with the knees as sensors (study 09 section 11's filters, 300
#: populations, 40 s open loop, a 120 s ramp, the 30 s test, the CPG low-passed at 2 Hz
#: taught), learned 10 seeds a batch; its replays after 4 s of the target
#: (``experiments.run_controller``'s default), pushed at 8 points of the cycle from 7 s since
#: home (study 10's). Study 10 learns with it (sections 4-9, built from its parameters:
#: equal to this preset at its defaults).
WALK_LEARNING = Protocol("tuned+lp3+s2", 300, 40.0, 120.0, 30.0, 2.0, batch=10, warmup_s=4.0,
                         push_points=8, push_after_s=7.0)
#: :data:`WALK_LEARNING` with 20 s of learning at F = 1 after the ramp: study 10's bound's
#: learning (sections 4-6), which studies 11 and 12 use.
BOUND_LEARNING = replace(WALK_LEARNING, closed_learn_s=20.0)
#: :data:`WALK_LEARNING` at the size study 10 runs with ``smoke`` (the code path, not the
#: science): 30 populations, 4 s open loop, an 8 s ramp, a 10 s test, a seed a batch, pushes
#: at 2 points.
WALK_LEARNING_SMOKE = replace(WALK_LEARNING, n_populations=30, open_loop_s=4.0, ramp_s=8.0,
                              test_s=10.0, batch=1, push_points=2)
#: :data:`BOUND_LEARNING` at the size studies 11 and 12 run with ``smoke``: 30 populations, 2 s
#: open loop, a 4 s ramp, 1 s at F = 1, a 10 s test, pushes at 2 points.
BOUND_LEARNING_SMOKE = replace(BOUND_LEARNING, n_populations=30, open_loop_s=2.0, ramp_s=4.0,
                               test_s=10.0, closed_learn_s=1.0, push_points=2)

__all__ = ["VERSION", "Protocol", "WALK_LEARNING", "BOUND_LEARNING", "WALK_LEARNING_SMOKE",
           "BOUND_LEARNING_SMOKE", "learn", "replays"]
