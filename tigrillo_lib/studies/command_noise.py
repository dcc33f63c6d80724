"""Gaits played under hip-command noise: how much controller error a gait tolerates.

A learned controller never reproduces its target exactly: in the closed loop of paper §3.1
the readout is the target plus an error of a few degrees that changes over a few loop steps.
A gait that falls under such an error cannot be learned, however good the readout. This
module measures that, and searches gaits that tolerate it (an addition to the paper, whose
CMA-ES fitness is the distance alone; see ``notebooks/02_gait_search.py``).

The noise model (:class:`CommandNoise`): independent per leg, Gaussian, stationary, with RMS
``sigma_deg``; a one-pole low-pass of cutoff ``cutoff_hz`` on 50 Hz samples (one per 20 ms
loop step, held for the step's 20 physics steps, like the controls). It is added to the hip
targets in degrees, before the actuators. Draws are fixed by ``seed``: the same parameters
always get the same score, and every individual of a search is judged on the same draws.

:class:`NoisyEvaluator` plays every parameter set under each of the ``draws`` and averages
the scores; it drops into :func:`tigrillo_lib.gaits.search_gait` as its ``evaluator``.
:func:`refine_gait` searches around a found gait for one with a margin: every draw also
from its own perturbed start, for 30 s, and a fall costs more than any distance walked
(see ``notebooks/studies/09_free_run.py``, Part I).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tigrillo_lib import gaits
from tigrillo_lib.cpg import CPGConfig, CPGParams
from tigrillo_lib.infra.cache import family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("command_noise", 1, gaits.VERSION)


@dataclass(frozen=True)
class CommandNoise:
    """Smooth Gaussian noise on the four hip targets (module doc)."""

    sigma_deg: float = 6.0
    cutoff_hz: float = 3.0
    draws: int = 4
    seed: int = 0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sigma_deg) and 0.0 <= self.sigma_deg <= 45.0):
            raise ValueError(f"CommandNoise.sigma_deg = {self.sigma_deg!r}; allowed: 0-45 deg")
        if not (math.isfinite(self.cutoff_hz) and 0.0 < self.cutoff_hz <= 25.0):
            raise ValueError(f"CommandNoise.cutoff_hz = {self.cutoff_hz!r}; allowed: (0, 25] Hz "
                             "(25 Hz is the Nyquist frequency of the 50 Hz loop)")
        if not (isinstance(self.draws, int) and 1 <= self.draws <= 256):
            raise ValueError(f"CommandNoise.draws = {self.draws!r}; allowed: an integer 1-256")
        if not (isinstance(self.seed, int) and self.seed >= 0):
            raise ValueError(f"CommandNoise.seed = {self.seed!r}; allowed: an integer >= 0")

    def sample_deg(self, n_steps: int, steps_per_loop: int = 20) -> np.ndarray:
        """The draws, ``[draws, n_steps, 4]`` degrees per physics step."""
        n_loop = -(-n_steps // steps_per_loop)
        rng = np.random.default_rng(self.seed)
        e = rng.standard_normal((self.draws, n_loop, 4))
        a = math.exp(-2.0 * math.pi * self.cutoff_hz * 0.02)
        b = math.sqrt(1.0 - a * a)  # unit stationary variance, from the first sample on
        y = np.empty_like(e)
        y[:, 0] = e[:, 0]
        for i in range(1, n_loop):
            y[:, i] = a * y[:, i - 1] + b * e[:, i]
        return self.sigma_deg * np.repeat(y, steps_per_loop, axis=1)[:, :n_steps]


class NoisyEvaluator(gaits.RolloutEvaluator):
    """A :class:`~tigrillo_lib.gaits.RolloutEvaluator` whose scores are means over noise draws.

    ``evaluate(params)`` plays each parameter set once per draw (one batched rollout per
    draw) and returns, per parameter set: ``fitness`` and the distances averaged over the
    draws, ``fell`` as the fraction of draws that fell (``fell_any`` whether any did),
    ``upright_min`` the lowest over the draws, and ``fitness_min`` the worst draw's fitness.

    Two options make the score demand a margin (both off by default, which gives the scores
    above bit for bit):

    - ``starts`` (``[draws, nstate]`` full physics states, e.g.
      :func:`~tigrillo_lib.gaits.perturbed_starts`): draw ``d`` is played from ``starts[d]``
      instead of the home pose, so a gait must not depend on the exact start either;
    - ``fall_penalty_m``: a draw that falls scores its fitness minus this many metres, so
      that no distance covered before a fall outweighs standing (``fitness`` and
      ``fitness_min`` carry it; the distances do not).
    """

    def __init__(self, noise: CommandNoise, body_variant: Mapping[str, Any] | None = None,
                 rollout: gaits.RolloutConfig | None = None, cpg_config: CPGConfig | None = None,
                 *, starts: np.ndarray | None = None, fall_penalty_m: float = 0.0):
        super().__init__(body_variant, rollout, cpg_config)
        self.noise = noise
        self._noise_rad = np.deg2rad(noise.sample_deg(self.n_steps, self.cpg_config.steps_per_loop))
        if starts is not None:
            starts = np.asarray(starts, dtype=float)
            if starts.shape != (noise.draws, self.initial_state.size):
                raise ValueError(f"starts has shape {starts.shape}; allowed: ({noise.draws}, "
                                 f"{self.initial_state.size}), one full physics state per draw")
        if not (math.isfinite(fall_penalty_m) and 0.0 <= fall_penalty_m <= 1000.0):
            raise ValueError(f"fall_penalty_m = {fall_penalty_m!r}; allowed: 0-1000 m")
        self.starts = starts
        self.fall_penalty_m = float(fall_penalty_m)

    def evaluate(self, params: Sequence[CPGParams]) -> dict[str, np.ndarray]:
        ctrl = self.controls(params)
        per_draw = []
        for d, n in enumerate(self._noise_rad):
            sc = self.score(self.rollout(ctrl + n[None],
                                         None if self.starts is None else self.starts[d]))
            if self.fall_penalty_m:
                sc["fitness"] = sc["fitness"] - self.fall_penalty_m * sc["fell"]
            per_draw.append(sc)
        stack = stack_scores(per_draw)  # [B, draws]
        out = aggregate_scores(stack)
        out["fitness_min"] = stack["fitness"].min(axis=1)
        return out


def aggregate_scores(stack: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Per-rollout scores ``{name: [B, R]}`` (R rollouts per parameter set: its pushes, or
    its unpushed rollout's noise draws) as one score per parameter set: ``fell`` and
    ``diverged`` the fraction of rollouts (``<name>_any`` whether any), ``upright_min`` the
    lowest, ``fall_time_s`` the earliest fall (NaN when none fell), the rest the mean."""
    out: dict[str, np.ndarray] = {}
    for k, v in stack.items():
        if k in ("fell", "diverged"):
            out[k] = v.mean(axis=1)
            out[f"{k}_any"] = v.any(axis=1)
        elif k == "upright_min":
            out[k] = v.min(axis=1)
        elif k == "fall_time_s":
            first = np.where(np.isnan(v), np.inf, v).min(axis=1)
            out[k] = np.where(np.isinf(first), np.nan, first)
        else:
            out[k] = v.mean(axis=1)
    return out


def stack_scores(per: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Per-rollout score dicts ``[{name: [B]}, ...]`` as ``{name: [B, rollouts]}``."""
    return {k: np.stack([d[k] for d in per], axis=1) for k in per[0]}


def fragility(params: Sequence[CPGParams], sigmas_deg: Sequence[float], *, draws: int = 16,
              seed: int = 0, cutoff_hz: float = 3.0, rollout: gaits.RolloutConfig | None = None,
              body_variant: Mapping[str, Any] | None = None) -> list[dict[str, float]]:
    """For each gait and noise level: the fraction of ``draws`` that fall, and the mean
    forward distance (to the fall). One row per (gait index, sigma)."""
    rows = []
    for sigma in sigmas_deg:
        noise = CommandNoise(sigma_deg=float(sigma), cutoff_hz=cutoff_hz, draws=draws, seed=seed)
        with NoisyEvaluator(noise, body_variant, rollout) as ev:
            sc = ev.evaluate(list(params))
        for i in range(len(params)):
            rows.append({"gait_index": i, "sigma_deg": float(sigma),
                         "fell_fraction": float(sc["fell"][i]),
                         "forward_m": float(sc["dx_m"][i]),
                         "upright_min": float(sc["upright_min"][i])})
    return rows


def search_noisy_gait(config: gaits.SearchConfig, noise: CommandNoise, *,
                      checkpoint: str | os.PathLike | None | bool = True,
                      progress: bool = True) -> gaits.SearchResult:
    """:func:`tigrillo_lib.gaits.search_gait` with every individual judged under ``noise``.

    ``checkpoint=True``: beside the plain searches' checkpoints, under a name that holds the
    noise too, so a noisy search never resumes a plain one's state.
    """
    from tigrillo_lib.infra.cache import config_hash

    if checkpoint is True:
        key = config_hash({"search": config.identity(), "noise": dataclasses.asdict(noise)},
                          VERSION)
        checkpoint = gaits.default_checkpoint(config).with_name(
            f"gaits-{config.gait}-seed{config.seed}-noisy-{key}.pkl")
    elif checkpoint is False:
        checkpoint = None
    with NoisyEvaluator(noise, config.body_variant, config.rollout, config.cpg_config) as ev:
        return gaits.search_gait(config, checkpoint=checkpoint, progress=progress, evaluator=ev)


#: :func:`refine_gait`'s default plays: 30 s, longer than the search's 20 s, since the learned
#: walks of notebook 05 fell 22-28 s into their free runs.
REFINE_ROLLOUT = gaits.RolloutConfig(duration_s=30.0)


def refine_gait(gait: gaits.Gait, noise: CommandNoise, *, starts_seed: int = 7,
                fall_penalty_m: float = 5.0, generations: int = 20, popsize: int = 16,
                sigma0: float = 0.05, seed: int = 1,
                rollout: gaits.RolloutConfig = REFINE_ROLLOUT,
                checkpoint: str | os.PathLike | None | bool = True,
                progress: bool = True) -> gaits.SearchResult:
    """A CMA-ES search started at ``gait`` (its normalised parameters as the initial mean,
    a small ``sigma0``) that judges each individual for a margin of robustness.

    Each individual is played ``noise.draws`` times, draw ``d`` under noise draw ``d`` from
    perturbed start ``d`` (:func:`~tigrillo_lib.gaits.perturbed_starts` with ``starts_seed``),
    for ``rollout.duration_s``; a draw that falls loses ``fall_penalty_m`` (see
    :class:`NoisyEvaluator`). The fitness is the mean over the draws. The gait's own
    frequency, body variant and CPG settings are kept. The start itself is not one of the
    samples: score it with :func:`margin_evaluator` (the same evaluator) to compare.

    ``checkpoint=True``: beside the other searches' checkpoints, under a name that holds the
    gait's parameters, the noise, the starts and the penalty.
    """
    from tigrillo_lib.infra.cache import config_hash

    config = gaits.SearchConfig(gait=gait.params.gait, seed=seed, generations=generations,
                                popsize=popsize, x0=tuple(gait.params.to_normalised()),
                                sigma0=sigma0, frequency_hz=gait.params.frequency_hz,
                                body_variant=dict(gait.body_variant), rollout=rollout,
                                cpg_config=gait.cpg_config)
    if checkpoint is True:
        key = config_hash({"search": config.identity(), "noise": dataclasses.asdict(noise),
                           "starts_seed": starts_seed, "fall_penalty_m": fall_penalty_m},
                          VERSION)
        checkpoint = gaits.default_checkpoint(config).with_name(
            f"gaits-{config.gait}-refine-seed{config.seed}-{key}.pkl")
    elif checkpoint is False:
        checkpoint = None
    with margin_evaluator(gait, noise, starts_seed=starts_seed, fall_penalty_m=fall_penalty_m,
                          rollout=rollout) as ev:
        return gaits.search_gait(config, checkpoint=checkpoint, progress=progress, evaluator=ev)


def margin_evaluator(gait: gaits.Gait, noise: CommandNoise, *, starts_seed: int = 7,
                     fall_penalty_m: float = 5.0, rollout: gaits.RolloutConfig = REFINE_ROLLOUT
                     ) -> NoisyEvaluator:
    """The evaluator :func:`refine_gait` judges with, for ``gait``'s body and CPG settings:
    noise draw ``d`` from perturbed start ``d``, falls penalised. Use it as a context manager."""
    starts = gaits.perturbed_starts(noise.draws, starts_seed, gait.body_variant)
    return NoisyEvaluator(noise, gait.body_variant, rollout, gait.cpg_config, starts=starts,
                          fall_penalty_m=fall_penalty_m)
