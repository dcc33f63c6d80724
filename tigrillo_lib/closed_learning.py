"""Learning on with the loop closed: a fourth phase of the learning schedule (beyond the paper).

The paper's schedule (SPEC §4, :class:`tigrillo_lib.force.MixingSchedule`) learns while the
teacher still has a share of the motor command: F rises from 0 to 0.95 and learning stops
where F jumps to 1. In that last step the teacher's 5 % goes, and with it what held the
loop's timing to the target's. With the knees as sensors the free-running readout keeps the
target's waveform but not its frequency: study 10's push walk (section 3) runs 0.2-1 % slow
in every seed, the bound up to 1.3 % off either way (study 09, Part III), and over a 30 s free run that
drift alone takes the one-lag NRMSE above 0.35 in most seeds.

:class:`ClosedLearningSchedule` adds, between the ramp and the test, ``closed_learn_s`` of
F = 1 with RLS still on: the loop runs on the readout alone, through the body and the
sensors, and RLS corrects the readout against the target it has to keep. This is FORCE
learning as Sussillo & Abbott (2009) wrote it (the output fed back while it learns); the
paper's schedule stops just short of it. With ``closed_learn_s = 0`` it is the paper's
schedule step for step.

The schedule's logic is :class:`tigrillo_lib.force.MixingSchedule`'s (its ``closed_learn_s``,
0 s in the paper); :class:`ClosedLearningSchedule` names it for this module's checks.
:class:`ClosedLearningExperiment` is a :class:`tigrillo_lib.experiments.GaitExperiment`
with that schedule, and runs through :func:`tigrillo_lib.experiments.train_and_test` as it
is (:func:`train_and_test` hands it the experiment's learning events, none here; the
studies that disturb the learning run define theirs); :func:`cached_train_and_test` caches it. In the learning trace the F = 1 learning
steps are labelled ``"mixing"`` (``loop.schedule_arrays`` names every learning step after
the open loop so); their F of 1 tells them apart. A saved controller's ``learning_s``
(``experiments.save_controller``) counts the open loop and the ramp only.

Used by ``notebooks/05_gait_generation.py`` (the best protocol: 20 s of it for the bound)
and ``notebooks/studies/10_walk_disturbances.py`` (sections 4-6), where it was found.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

from tigrillo_lib import experiments, force
from tigrillo_lib.infra.cache import cached, family, version_of
from tigrillo_lib.loop import Disturbance

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("closed_learning", 1, experiments.VERSION, force.VERSION)

#: Phase names, in time order (:meth:`ClosedLearningSchedule.phase_index` indexes this).
PHASES = force.PHASES


@dataclass(frozen=True)
class ClosedLearningSchedule(force.MixingSchedule):
    """:class:`~tigrillo_lib.force.MixingSchedule`, whose ``closed_learn_s`` of F = 1 with
    learning on after the ramp this module is about (module doc); its own class so that its
    checks name it. Phases, for t since the start of learning:

    ====================  =============================================  ======  ========
    phase                 times                                          F(t)    learning
    ====================  =============================================  ======  ========
    open_loop             0 <= t < open_loop_s                           0       on
    mixing                open_loop_s <= t < open_loop_s + ramp_s        ramp    on
    closed_loop_learning  ... <= t < open_loop_s + ramp_s + closed_learn  1       on
    closed_loop           open_loop_s + ramp_s + closed_learn_s <= t     1       off
    ====================  =============================================  ======  ========
    """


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
        """The paper's schedule of this experiment (``GaitExperiment.schedule``) with its
        ``closed_learn_s``."""
        try:
            paper = super().schedule
            return ClosedLearningSchedule(**{**dataclasses.asdict(paper),
                                             "closed_learn_s": self.closed_learn_s})
        except ValueError as e:
            msg = str(e).replace("ClosedLearningSchedule.", "ClosedLearningExperiment.")
            raise ValueError(msg.replace("MixingSchedule.", "ClosedLearningExperiment.")) from None

    def learning_events(self) -> tuple[Disturbance, ...]:
        """The disturbances of the learning run, times from the start of learning: none here
        (:mod:`~tigrillo_lib.flip_learning` adds its own)."""
        return ()


def experiment(gait: str, condition: str, *, closed_learn_s: float, **kw
               ) -> ClosedLearningExperiment:
    """:func:`tigrillo_lib.experiments.notebook_experiment` with ``closed_learn_s`` of
    learning at F = 1 after its ramp."""
    exp = experiments.notebook_experiment(gait, condition, **kw)
    return ClosedLearningExperiment(**{f.name: getattr(exp, f.name)
                                       for f in dataclasses.fields(exp)},
                                    closed_learn_s=closed_learn_s)


def train_and_test(exp: ClosedLearningExperiment, seeds: Sequence[int], *,
                   progress: bool = True) -> experiments.GaitResult:
    """:func:`tigrillo_lib.experiments.train_and_test` of ``exp``, its learning run disturbed
    by ``exp.learning_events()`` (none for a plain closed-learning experiment)."""
    if not isinstance(exp, ClosedLearningExperiment):
        raise ValueError(f"exp is a {type(exp).__name__}; allowed: a ClosedLearningExperiment")
    return experiments.train_and_test(exp, seeds, progress=progress,
                                      learning_events=exp.learning_events())


def cached_train_and_test(exp: ClosedLearningExperiment, seeds: Sequence[int],
                          progress: bool = True) -> experiments.GaitResult:
    """:func:`train_and_test` of ``exp``, cached on (experiment, seeds, gait file) and the
    version of the module that defines the experiment's class, in that module's store
    (``closed_learning``, ``flip_learning``): every kind of learning with
    the loop closed goes through here."""
    if not isinstance(exp, ClosedLearningExperiment):
        raise ValueError(f"exp is a {type(exp).__name__}; allowed: a ClosedLearningExperiment "
                         "(experiments.cached_train_and_test caches the others)")
    cfg = {"experiment": dataclasses.asdict(exp), "seeds": [int(s) for s in seeds],
           "gait_file": experiments.gait_fingerprint(exp.gait)}
    store = type(exp).__module__.rpartition(".")[2]
    return cached(store, cfg, lambda: train_and_test(exp, seeds, progress=progress),
                  version=version_of(exp))
