"""Learning on with the loop closed: a fourth phase of the learning schedule (beyond the paper).

The paper's schedule (SPEC §4, :class:`tigrillo_lib.force.MixingSchedule`) learns while the
teacher still has a share of the motor command: F rises from 0 to 0.95 and learning stops
where F jumps to 1. In that last step the teacher's 5 % goes, and with it what held the
loop's timing to the target's. With the knees as sensors the free-running readout keeps the
target's waveform but not its frequency: notebook 13's push walk runs 0.2-1 % slow in every
seed, the bound up to 1.3 % off either way (notebook 12), and over a 30 s free run that
drift alone takes the one-lag NRMSE above 0.35 in most seeds.

:class:`ClosedLearningSchedule` adds, between the ramp and the test, ``closed_learn_s`` of
F = 1 with RLS still on: the loop runs on the readout alone, through the body and the
sensors, and RLS corrects the readout against the target it has to keep. This is FORCE
learning as Sussillo & Abbott (2009) wrote it (the output fed back while it learns); the
paper's schedule stops just short of it. With ``closed_learn_s = 0`` it is the paper's
schedule step for step.

:class:`ClosedLearningExperiment` is a :class:`tigrillo_lib.experiments.GaitExperiment`
with that schedule, and runs through :func:`tigrillo_lib.experiments.train_and_test` as it
is; :func:`cached_train_and_test` caches it. In the learning trace the F = 1 learning
steps are labelled ``"mixing"`` (``loop.schedule_arrays`` names every learning step after
the open loop so); their F of 1 tells them apart. A saved controller's ``learning_s``
(``experiments.save_controller``) counts the open loop and the ramp only.

Used by ``notebooks/14_closed_learning.py``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tigrillo_lib import experiments, force
from tigrillo_lib.infra.cache import cached, family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("closed_learning", 1, experiments.VERSION, force.VERSION)

#: Phase names, in time order (:meth:`ClosedLearningSchedule.phase_index` indexes this).
PHASES = ("open_loop", "mixing", "closed_loop_learning", "closed_loop")


@dataclass(frozen=True)
class ClosedLearningSchedule(force.MixingSchedule):
    """:class:`~tigrillo_lib.force.MixingSchedule` with ``closed_learn_s`` of F = 1 and
    learning on after the ramp (module doc). Phases, for t since the start of learning:

    ====================  =============================================  ======  ========
    phase                 times                                          F(t)    learning
    ====================  =============================================  ======  ========
    open_loop             0 <= t < open_loop_s                           0       on
    mixing                open_loop_s <= t < open_loop_s + ramp_s        ramp    on
    closed_loop_learning  ... <= t < open_loop_s + ramp_s + closed_learn  1       on
    closed_loop           open_loop_s + ramp_s + closed_learn_s <= t     1       off
    ====================  =============================================  ======  ========
    """

    closed_learn_s: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        v = self.closed_learn_s
        if not (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                and v >= 0):
            raise ValueError(f"ClosedLearningSchedule.closed_learn_s = {v!r}; "
                             "allowed: a number >= 0 s")
        n = v / self.dt_s
        if abs(n - round(n)) > 1e-6:
            raise ValueError(f"ClosedLearningSchedule.closed_learn_s = {v} must be a whole "
                             f"number of loop steps dt_s = {self.dt_s}")

    # -- sizes -------------------------------------------------------------------------------
    @property
    def ramp_end_s(self) -> float:
        """Time at which F becomes 1 (learning goes on for ``closed_learn_s``)."""
        return self.open_loop_s + self.ramp_s

    @property
    def learn_end_s(self) -> float:
        return self.ramp_end_s + self.closed_learn_s

    @property
    def total_s(self) -> float:
        return self.learn_end_s + self.test_s

    @property
    def closed_learn_steps(self) -> int:
        return self._steps(self.closed_learn_s)

    @property
    def learn_steps(self) -> int:
        return self.open_loop_steps + self.ramp_steps + self.closed_learn_steps

    # -- by time -----------------------------------------------------------------------------
    def phase_index(self, t):
        """0-3 for :data:`PHASES` at time(s) t (array in, array out)."""
        t = self._t(t)
        tol = self.boundary_tol_s
        idx = (t >= self.open_loop_s - tol).astype(np.int64)
        idx += t >= self.ramp_end_s - tol
        idx += t >= self.learn_end_s - tol
        return idx if idx.ndim else int(idx)

    def phase_name(self, t):
        idx = self.phase_index(t)
        return PHASES[idx] if isinstance(idx, int) else np.asarray(PHASES, dtype=object)[idx]

    def mixing(self, t):
        t = self._t(t)
        idx = np.asarray(self.phase_index(t))
        ramp = self.f_max * (t - self.open_loop_s) / self.ramp_s if self.ramp_s > 0 else 0.0
        F = np.where(idx == 0, 0.0, np.where(idx == 1, np.clip(ramp, 0.0, self.f_max), 1.0))
        return F if F.ndim else float(F)

    def learning(self, t):
        idx = np.asarray(self.phase_index(t))
        on = idx < 3
        return on if on.ndim else bool(on)

    # -- by loop step ----------------------------------------------------------------------------
    def at_step(self, k: int) -> tuple[float, bool]:
        """``(F, learning)`` at loop step k, from integer step counts."""
        if k < self.open_loop_steps + self.ramp_steps:
            return super().at_step(k)
        return 1.0, k < self.learn_steps


@dataclass(frozen=True)
class ClosedLearningExperiment(experiments.GaitExperiment):
    """A :class:`~tigrillo_lib.experiments.GaitExperiment` whose learning ends with
    ``closed_learn_s`` of F = 1 and learning on (:class:`ClosedLearningSchedule`)."""

    closed_learn_s: float = 0.0

    def __post_init__(self):
        super().__post_init__()
        self.schedule  # noqa: B018 -- checks closed_learn_s, naming this class's field

    @property
    def schedule(self) -> ClosedLearningSchedule:
        try:
            return ClosedLearningSchedule(
                open_loop_s=self.open_loop_s, ramp_s=self.ramp_s, f_max=self.f_max,
                test_s=self.test_s, teacher_noise_var_deg2=self.loop.teacher_noise_var_deg2,
                closed_learn_s=self.closed_learn_s)
        except ValueError as e:
            raise ValueError(str(e).replace("ClosedLearningSchedule.",
                                            "ClosedLearningExperiment.")) from None


def experiment(gait: str, condition: str, *, closed_learn_s: float, **kw
               ) -> ClosedLearningExperiment:
    """:func:`tigrillo_lib.experiments.notebook_experiment` with ``closed_learn_s`` of
    learning at F = 1 after its ramp."""
    exp = experiments.notebook_experiment(gait, condition, **kw)
    return ClosedLearningExperiment(**{f.name: getattr(exp, f.name)
                                       for f in dataclasses.fields(exp)},
                                    closed_learn_s=closed_learn_s)


def cached_train_and_test(exp: ClosedLearningExperiment, seeds: Sequence[int],
                          progress: bool = True) -> experiments.GaitResult:
    """:func:`tigrillo_lib.experiments.train_and_test` of ``exp``, cached on (experiment,
    seeds, gait file, the code of this module and what it imports)."""
    if not isinstance(exp, ClosedLearningExperiment):
        raise ValueError(f"exp is a {type(exp).__name__}; allowed: a ClosedLearningExperiment "
                         "(experiments.cached_train_and_test caches the others)")
    cfg = {"experiment": dataclasses.asdict(exp), "seeds": [int(s) for s in seeds],
           "gait_file": experiments.gait_fingerprint(exp.gait)}
    return cached("closed_learning", cfg,
                  lambda: experiments.train_and_test(exp, seeds, progress=progress),
                  version=VERSION)
