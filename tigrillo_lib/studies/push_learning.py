"""Learning through pushes: the robot pushed sideways while it learns at F = 1 (beyond the paper).

With the knees as sensors and the sensor DC at x1.2 (notebook 18), the bound's controllers
keep its free run, its flip and most pushes, but a push of 20 N sideways for 0.2 s about the
start of the target's cycle fells some seeds: the robot ends on its side. This module asks
whether the readout can be taught to answer such a push: while it learns, the push swings
the knees, the sensed angles drive the reservoir off the states it was taught in, and the
teacher holds the gait through it. It did not mend the falls (notebook 19: on check seeds
93 of 120 pushes about the start of the cycle came back, 88 without; notebook 05's push 3 of
5 either way), and notebook 19 found why: there the bound's own target, played open loop,
falls after the push in most cycles: the gait the readout is taught is one that falls
there.

:class:`PushLearningExperiment` pushes the robot during the F = 1 learning phase, at
``learning_pushes_s`` (seconds from the start of that phase), each for
``learning_push_duration_s`` with ``learning_push_force_N`` sideways, the sign alternating
(+y, -y, +y, ...), RLS on throughout: the readout is taught the target in the cycles during
and after each push, as the teacher holds the gait. Nothing else changes: the same body,
reservoir, sensors, schedule and tests, and with no pushes the run is
:mod:`tigrillo_lib.studies.closed_learning`'s bit for bit. It is a
:class:`~tigrillo_lib.studies.flip_learning.FlipLearningExperiment` without flips (a data
class: its fields, so its cache keys, are the flip experiment's and its own), and runs
through :func:`tigrillo_lib.studies.closed_learning.train_and_test`, which hands its
learning events (the pushes) to the learning run as disturbances;
:func:`cached_train_and_test` caches it in its own store, ``push_learning``.

Used by ``notebooks/studies/19_push_margin.py``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from tigrillo_lib import experiments
from tigrillo_lib.infra.cache import family
from tigrillo_lib.infra.checks import number
from tigrillo_lib.loop import Push
from tigrillo_lib.studies import closed_learning, flip_learning

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("push_learning", 1, flip_learning.VERSION)


@dataclass(frozen=True)
class PushLearningExperiment(flip_learning.FlipLearningExperiment):
    """A :class:`~tigrillo_lib.studies.closed_learning.ClosedLearningExperiment` pushed sideways at
    ``learning_pushes_s`` (seconds from the start of the F = 1 learning phase) while it
    learns with the loop closed (module doc). Each push lies within that phase, in time
    order, one ending before the next begins; no flips (``learning_flips_s`` stays empty)."""

    learning_pushes_s: tuple[float, ...] = ()
    learning_push_duration_s: float = 0.2
    learning_push_force_N: float = 20.0

    def __post_init__(self):
        name = type(self).__name__
        super().__post_init__()  # the parent's checks, named after this class
        if self.learning_flips_s:
            raise ValueError(f"{name}.learning_flips_s = {self.learning_flips_s!r}; allowed: () "
                             "(pushes only; flips are flip_learning's)")
        pushes = self.learning_pushes_s
        if isinstance(pushes, str) or not isinstance(pushes, Sequence):
            raise ValueError(f"{name}.learning_pushes_s = {pushes!r}; allowed: a sequence of "
                             "start times in s")
        object.__setattr__(self, "learning_pushes_s", tuple(pushes))
        dur = number(f"{name}.learning_push_duration_s", self.learning_push_duration_s, 0.0,
                     strict=True)
        force = number(f"{name}.learning_push_force_N", self.learning_push_force_N, 0.0,
                       strict=True)
        if force > 500.0:  # loop.Push's bound
            raise ValueError(f"{name}.learning_push_force_N = {force!r}; allowed: a finite "
                             "number > 0 and <= 500 N")
        self.check_event_times("learning_pushes_s", "learning_push_duration_s", dur, "push")

    def learning_events(self) -> tuple[Push, ...]:
        """The pushes as loop events, their times from the start of learning, the sideways
        force's sign alternating from +y."""
        t0, f = self.schedule.ramp_end_s, float(self.learning_push_force_N)
        return tuple(Push(start_s=round(t0 + t, 9), duration_s=self.learning_push_duration_s,
                          force_N=(0.0, f if i % 2 == 0 else -f, 0.0))
                     for i, t in enumerate(self.learning_pushes_s))


def experiment(gait: str, condition: str, *, closed_learn_s: float,
               learning_pushes_s: Sequence[float] = (), learning_push_duration_s: float = 0.2,
               learning_push_force_N: float = 20.0, **kw) -> PushLearningExperiment:
    """:func:`tigrillo_lib.studies.closed_learning.experiment` pushed at ``learning_pushes_s``
    (seconds into its ``closed_learn_s`` of learning at F = 1)."""
    return from_closed(closed_learning.experiment(gait, condition, closed_learn_s=closed_learn_s,
                                                  **kw),
                       learning_pushes_s, duration_s=learning_push_duration_s,
                       force_N=learning_push_force_N)


def from_closed(exp: closed_learning.ClosedLearningExperiment, pushes_s: Sequence[float], *,
                duration_s: float = 0.2, force_N: float = 20.0) -> PushLearningExperiment:
    """``exp`` (a closed-learning experiment, its levers applied) pushed at ``pushes_s``."""
    if type(exp) is not closed_learning.ClosedLearningExperiment:
        raise ValueError(f"exp is a {type(exp).__name__}; allowed: a ClosedLearningExperiment")
    return PushLearningExperiment(**{f.name: getattr(exp, f.name)
                                     for f in dataclasses.fields(exp)},
                                  learning_pushes_s=tuple(pushes_s),
                                  learning_push_duration_s=duration_s,
                                  learning_push_force_N=force_N)


def train_and_test(exp: PushLearningExperiment, seeds: Sequence[int], *,
                   progress: bool = True) -> experiments.GaitResult:
    """:func:`tigrillo_lib.experiments.train_and_test` of ``exp``, its learning run pushed at
    ``exp.learning_events()`` (module doc)."""
    if not isinstance(exp, PushLearningExperiment):
        raise ValueError(f"exp is a {type(exp).__name__}; allowed: a PushLearningExperiment")
    return closed_learning.train_and_test(exp, seeds, progress=progress)


def cached_train_and_test(exp: PushLearningExperiment, seeds: Sequence[int],
                          progress: bool = True) -> experiments.GaitResult:
    """:func:`train_and_test`, cached in the store ``push_learning`` on (experiment, seeds,
    gait file, :data:`VERSION`) (:func:`~tigrillo_lib.studies.closed_learning.cached_train_and_test`)."""
    if not isinstance(exp, PushLearningExperiment):
        raise ValueError(f"exp is a {type(exp).__name__}; allowed: a PushLearningExperiment")
    return closed_learning.cached_train_and_test(exp, seeds, progress=progress)


__all__ = ["PushLearningExperiment", "experiment", "from_closed", "train_and_test",
           "cached_train_and_test"]
