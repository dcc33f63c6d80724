"""Learning through flips: the robot turned onto its back while it learns at F = 1 (beyond
the paper).

With the knees as sensors, the controllers of study 10, sections 4-6 (learning on at F = 1 after the
paper's ramp, :mod:`tigrillo_lib.closed_learning`) keep the push walk's timing and hold its
push at every point of the cycle, but after the flip (3 s on its back, then set upright)
their gait comes back within 5 cycles in only 3 of 5 seeds (1-2 of 5 on the check seeds):
the robot stands, but the loop settles in another rhythm or takes 6-29 cycles. On its back
the knees feed the reservoir angles it never met while it learned, so the readout has never
been taught what to do from there. Holding the sensed angles at their last upright value
while the robot lies on its back did not mend it (a scratch run: 2 of 5 check seeds back
either way).

:class:`FlipLearningExperiment` flips the robot during the F = 1 learning phase, at
``learning_flips_s`` (each for ``learning_flip_duration_s``), with RLS on throughout: the
readout is taught the target on its back and in the cycles after it is set upright, as the
teacher holds the gait's timing. Nothing else changes: the same body, reservoir, sensors,
schedule and tests, and with no flips the run is :mod:`tigrillo_lib.closed_learning`'s bit
for bit.

:func:`train_and_test` is :func:`tigrillo_lib.closed_learning.train_and_test`: it
hands the flips, as plain loop events at their times from the start of learning
(:meth:`FlipLearningExperiment.learning_events`), to
:func:`tigrillo_lib.experiments.train_and_test` as its learning run's disturbances.
:func:`cached_train_and_test` caches it in its own store, ``flip_learning``.

Used by ``notebooks/05_gait_generation.py`` (the best protocol's walk: three 3 s flips in 60
s) and ``notebooks/studies/10_walk_disturbances.py`` (sections 7-9), where it was found.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from tigrillo_lib import closed_learning, experiments
from tigrillo_lib.infra.cache import family
from tigrillo_lib.infra.checks import is_number
from tigrillo_lib.loop import Flip

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("flip_learning", 1, closed_learning.VERSION)

@dataclass(frozen=True)
class FlipLearningExperiment(closed_learning.ClosedLearningExperiment):
    """A :class:`~tigrillo_lib.closed_learning.ClosedLearningExperiment` flipped onto its
    back at ``learning_flips_s`` (seconds from the start of the F = 1 learning phase, each
    flip for ``learning_flip_duration_s``, learning on) while it learns with the loop closed.
    Each flip lies within that phase, in time order, one ending before the next begins."""

    learning_flips_s: tuple[float, ...] = ()
    learning_flip_duration_s: float = 3.0

    def __post_init__(self):
        name = type(self).__name__
        try:
            super().__post_init__()
        except ValueError as e:  # the parent names itself: name this class
            raise ValueError(str(e).replace("ClosedLearningExperiment.", f"{name}.")) from None
        flips = self.learning_flips_s
        if isinstance(flips, str) or not isinstance(flips, Sequence):
            raise ValueError(f"{name}.learning_flips_s = {flips!r}; allowed: a sequence of "
                             "start times in s")
        object.__setattr__(self, "learning_flips_s", tuple(flips))
        dur = self.learning_flip_duration_s
        if not (is_number(dur) and dur > 0):
            raise ValueError(f"{name}.learning_flip_duration_s = {dur!r}; allowed: a number > 0 s")
        self.check_event_times("learning_flips_s", "learning_flip_duration_s", dur, "flip")

    def check_event_times(self, times_field: str, duration_field: str, duration: float,
                          noun: str) -> None:
        """The learning events at ``getattr(self, times_field)`` (s from the start of the F = 1
        phase), each ``duration`` long: numbers, in time order, one ending before the next
        begins, all within ``closed_learn_s``, on whole loop steps; else a ValueError naming
        the field (``<class>.<times_field>[i]``), its value and the allowed range."""
        name = type(self).__name__
        dt = self.schedule.dt_s
        end_prev = 0.0
        for i, t in enumerate(getattr(self, times_field)):
            field = f"{name}.{times_field}[{i}]"
            if not is_number(t):
                raise ValueError(f"{field} = {t!r}; allowed: a number of seconds")
            if not end_prev <= t <= self.closed_learn_s - duration:
                raise ValueError(f"{field} = {t!r}; allowed: {end_prev:g} to "
                                 f"{self.closed_learn_s - duration:g} s (within closed_learn_s "
                                 f"= {self.closed_learn_s:g} s, after the {noun} before, "
                                 f"each {duration:g} s long)")
            for what, v in ((field, t), (f"{name}.{duration_field}", duration)):
                if abs(v / dt - round(v / dt)) > 1e-6:
                    raise ValueError(f"{what} = {v!r} must be a whole number of loop steps "
                                     f"dt_s = {dt}")
            end_prev = t + duration

    def learning_events(self) -> tuple[Flip, ...]:
        """The flips as loop events, their times from the start of learning."""
        t0 = self.schedule.ramp_end_s
        return tuple(Flip(start_s=round(t0 + t, 9), duration_s=self.learning_flip_duration_s)
                     for t in self.learning_flips_s)


def experiment(gait: str, condition: str, *, closed_learn_s: float,
               learning_flips_s: Sequence[float] = (), learning_flip_duration_s: float = 3.0,
               **kw) -> FlipLearningExperiment:
    """:func:`tigrillo_lib.closed_learning.experiment` flipped at ``learning_flips_s``
    (seconds into its ``closed_learn_s`` of learning at F = 1)."""
    exp = closed_learning.experiment(gait, condition, closed_learn_s=closed_learn_s, **kw)
    return FlipLearningExperiment(**{f.name: getattr(exp, f.name)
                                     for f in dataclasses.fields(exp)},
                                  learning_flips_s=tuple(learning_flips_s),
                                  learning_flip_duration_s=learning_flip_duration_s)


def train_and_test(exp: FlipLearningExperiment, seeds: Sequence[int], *,
                   progress: bool = True) -> experiments.GaitResult:
    """:func:`tigrillo_lib.experiments.train_and_test` of ``exp``, its learning run flipped
    at ``exp.learning_events()`` (module doc)."""
    if not isinstance(exp, FlipLearningExperiment):
        raise ValueError(f"exp is a {type(exp).__name__}; allowed: a FlipLearningExperiment")
    return closed_learning.train_and_test(exp, seeds, progress=progress)


def cached_train_and_test(exp: FlipLearningExperiment, seeds: Sequence[int],
                          progress: bool = True) -> experiments.GaitResult:
    """:func:`train_and_test`, cached in the store ``flip_learning`` on (experiment, seeds,
    gait file, :data:`VERSION`) (:func:`~tigrillo_lib.closed_learning.cached_train_and_test`)."""
    if not isinstance(exp, FlipLearningExperiment):
        raise ValueError(f"exp is a {type(exp).__name__}; allowed: a FlipLearningExperiment")
    return closed_learning.cached_train_and_test(exp, seeds, progress=progress)


__all__ = ["FlipLearningExperiment", "experiment", "train_and_test", "cached_train_and_test"]
