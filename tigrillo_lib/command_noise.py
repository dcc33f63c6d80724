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
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import gaits
from .cpg import CPGConfig, CPGParams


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
    """

    def __init__(self, noise: CommandNoise, body_variant: Mapping[str, Any] | None = None,
                 rollout: gaits.RolloutConfig | None = None, cpg_config: CPGConfig | None = None):
        super().__init__(body_variant, rollout, cpg_config)
        self.noise = noise
        self._noise_rad = np.deg2rad(noise.sample_deg(self.n_steps, self.cpg_config.steps_per_loop))

    def evaluate(self, params: Sequence[CPGParams]) -> dict[str, np.ndarray]:
        ctrl = self.controls(params)
        per_draw = [self.score(self.rollout(ctrl + n[None])) for n in self._noise_rad]
        stack = {k: np.stack([d[k] for d in per_draw], axis=1) for k in per_draw[0]}  # [B, draws]
        out: dict[str, np.ndarray] = {}
        for k, v in stack.items():
            if k in ("fell", "diverged"):
                out[k] = v.mean(axis=1)
                out[f"{k}_any"] = v.any(axis=1)
            elif k == "upright_min":
                out[k] = v.min(axis=1)
            elif k == "fall_time_s":  # the earliest fall; NaN when no draw fell
                first = np.where(np.isnan(v), np.inf, v).min(axis=1)
                out[k] = np.where(np.isinf(first), np.nan, first)
            else:
                out[k] = v.mean(axis=1)
        out["fitness_min"] = stack["fitness"].min(axis=1)
        return out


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
    from .cache import config_hash

    if checkpoint is True:
        key = config_hash({"search": config.identity(), "noise": dataclasses.asdict(noise)},
                          code=("command_noise",))
        checkpoint = gaits.default_checkpoint(config).with_name(
            f"gaits-{config.gait}-seed{config.seed}-noisy-{key}.pkl")
    elif checkpoint is False:
        checkpoint = None
    with NoisyEvaluator(noise, config.body_variant, config.rollout, config.cpg_config) as ev:
        return gaits.search_gait(config, checkpoint=checkpoint, progress=progress, evaluator=ev)
