"""A push-aware gait search whose pushes come in several cycles, not one.

:mod:`tigrillo_lib.studies.push_search` pushes each individual at ``points`` points of one cycle (the
first from ``PushTrials.after_s`` since home). Notebook 19 found what that misses: notebook
16's second search found a bound whose taught target, played open loop, stands through the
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

:func:`search_spread_gait` is :func:`~tigrillo_lib.studies.push_search.search_push_gait` with this
evaluator (the unpushed rollout, its knee read and the fall penalty as there). The module
leaves :mod:`~tigrillo_lib.studies.push_search` as it is: its searches' cache entries key on its code.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tigrillo_lib import cpg, gaits
from tigrillo_lib.cpg import CPGParams
from tigrillo_lib.infra.cache import family
from tigrillo_lib.studies import push_search
from tigrillo_lib.studies.push_search import PushedEvaluator, PushTrials, _stack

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
    text = json.dumps([p.as_dict() for p in params], sort_keys=True) + f"/{seed}/{label}"
    return np.random.default_rng(int.from_bytes(
        hashlib.sha256(text.encode()).digest()[:8], "little"))


class SpreadPushedEvaluator(PushedEvaluator):
    """A :class:`~tigrillo_lib.studies.push_search.PushedEvaluator` that pushes over several cycles:
    ``trials`` a :class:`SpreadPushTrials`; :meth:`phases` gives positions (cycle plus phase)
    and :meth:`sweep` takes them. The scores are the base class's."""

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

    def sweep(self, params: Sequence[CPGParams], phases: Sequence[float]
              ) -> dict[str, np.ndarray]:
        """Scores of each parameter set pushed at each of ``phases``, here positions in
        ``[0, cycles)``: ``{name: [B, P]}``, ``fitness`` carrying the fall penalty."""
        self._check_frequency(params)
        positions = [float(p) for p in phases]
        for p in positions:
            self.trials.start_s(p, self.frequency_hz)  # checks the range
        ctrl = self.controls(params)
        per = []
        for pos in positions:
            sc = self.pushed(ctrl, pos)
            sc["fitness"] = sc["dx_m"] - self.trials.fall_penalty_m * sc["fell"]
            per.append(sc)
        return _stack(per)


def search_spread_gait(gait: gaits.Gait, trials: SpreadPushTrials, *, generations: int = 30,
                       popsize: int = 25, sigma0: float = 0.1, seed: int = 1,
                       settle_s: float = 2.0,
                       checkpoint: str | os.PathLike | None | bool = True,
                       progress: bool = True) -> gaits.SearchResult:
    """A CMA-ES search started at ``gait`` (its normalised parameters the initial mean) that
    judges each individual pushed over several cycles (:class:`SpreadPushedEvaluator`). The
    gait's frequency, body variant and CPG settings are kept. ``checkpoint=True``: beside the
    other searches' checkpoints, under a name that holds the gait's parameters and the
    trials; an interrupted search resumes there."""
    from tigrillo_lib.infra.cache import config_hash

    f = gait.params.frequency_hz
    with SpreadPushedEvaluator(trials, f, gait.body_variant, gait.cpg_config,
                               settle_s=settle_s) as ev:
        config = gaits.SearchConfig(gait=gait.params.gait, seed=seed, generations=generations,
                                    popsize=popsize, x0=tuple(gait.params.to_normalised()),
                                    sigma0=sigma0, frequency_hz=f,
                                    body_variant=dict(gait.body_variant),
                                    rollout=ev.rollout_config, cpg_config=gait.cpg_config)
        if checkpoint is True:
            key = config_hash({"search": config.identity(),
                               "trials": dataclasses.asdict(trials)}, VERSION)
            checkpoint = gaits.default_checkpoint(config).with_name(
                f"gaits-{config.gait}-spread-seed{config.seed}-{key}.pkl")
        elif checkpoint is False:
            checkpoint = None
        return gaits.search_gait(config, checkpoint=checkpoint, progress=progress, evaluator=ev)


__all__ = ["SpreadPushTrials", "SpreadPushedEvaluator", "search_spread_gait"]
