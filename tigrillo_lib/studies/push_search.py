"""Gaits searched with a push in their fitness: a walk that takes the push anywhere in its cycle.

Issue #5 asks that after a push the gait be back within 5 cycles; the push of notebook 05
and study 09 is 20 N sideways on the torso for 0.2 s
(:data:`tigrillo_lib.experiments.NOTEBOOK_DISTURBANCES`). Study 09 (``studies/09_free_run``,
section 13: its replays from home) found that whether it topples a walk depends on where in
the cycle it lands, and that the walks of notebook 02 and study 09 (its refined walk), played
open loop, fall over one span of their cycle whoever drives them. The paper's CMA-ES fitness
is the distance walked, without pushes. This module (beyond the paper;
``notebooks/studies/10_walk_disturbances.py``, sections 1-2) searches gaits whose fitness holds
the push at several points of the cycle.

:class:`PushTrials` says how each individual is pushed: once per trial, at ``points`` points
of one cycle (the cycle that starts at or after ``after_s`` since home), a rollout per point,
played on from home for ``recover_s`` after the cycle. The hip targets are what a learned
controller is taught: the CPG low-passed at ``target_lowpass_hz``
(:func:`tigrillo_lib.experiments.band_limited`, held over the 20 ms loop steps); a walk found
on the raw CPG can fall where its taught target is played.

:class:`PushedEvaluator` scores each individual as the mean over its pushes of the forward
displacement until a fall (from ``settle_s``, as :class:`~tigrillo_lib.gaits.RolloutEvaluator`)
minus ``fall_penalty_m`` per fall; it drops into :func:`tigrillo_lib.gaits.search_gait`.
The pushed rollouts end 5 s after the pushes' cycle, too soon to see a walk that turns (the
search's first runs found walks that hold the push and turn round within 30 s); with
``PushTrials.straight_s`` each individual is also played unpushed that long (as the learning
run's free run, 30 s) and its distance along x less its drift sideways, rescaled to the pushed
rollouts' length, is added to the fitness (less the penalty if it falls). The distance along
x alone is not enough: searches with it found walks that hold the push and curve off x (45-55°
over 30 s), scoring the x part of a longer path. With ``PushTrials.straight_noise``
(:class:`~tigrillo_lib.studies.command_noise.CommandNoise`) the unpushed rollout is played once per
noise draw, the hip targets plus that draw, and the term is the mean over the draws: a walk
whose path a controller's error of a few degrees turns off x loses (study 10's search runs found walks
that go straight on their target and turn round under a readout 0.2 NRMSE off it). The draws
are fixed by the noise's seed, the same for every individual and generation: the sixth
push-aware search run found (FINDINGS §2, dead ends) that a search can game a fixed pair of draws (its best walk went backwards
as taught and forwards under the two draws).

A walk can hold the push and go straight and still not be learnable from the knees: the fifth
push-aware search run found (FINDINGS §2, dead ends) one whose knee controllers stay 0.2 NRMSE off their target, where the
hips' are 0.05 off. With ``PushTrials.knee_read_weight`` the unpushed rollout also scores how
much of the taught hip targets its knees carry (:func:`knee_read_nrmse`: a ridge read of the
knee angles' last 15 loop steps, through the sensor path's low-pass, fitted on the rollout's
first two thirds after 4 s and scored on its last third), and
``knee_read_weight * min(1, max(0, NRMSE - knee_read_floor))`` metres come off the fitness. The
read's NRMSE is 0.094 on the refined walk, whose knee controllers pass, 0.186 on the fifth
run's walk.
Each call draws one offset for the points, ``(k + u) / points`` of the cycle, so that over a
search the points cover the cycle; ``u`` is a hash of the call's parameters and ``seed``, so
the same population always gets the same points (a search resumed from a checkpoint goes on
exactly as one that was not stopped). :func:`search_push_gait` searches around a known gait.

The rollouts are body only (``mujoco.rollout``, the force put in through ``xfrc_applied``).
The closed loop of :mod:`tigrillo_lib.loop` runs the body the same way but not bit for bit (its
own stepping of the controls and the push), so a found gait is checked there:
:func:`loop_push_sweep` plays a gait's taught target open loop in
:class:`~tigrillo_lib.loop.ClosedLoop` (F = 0, as study 09's open-loop reference) pushed at
each of a number of points of its cycle.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from tigrillo_lib import cpg, experiments, gaits
from tigrillo_lib.cpg import CPGConfig, CPGParams
from tigrillo_lib.infra.cache import family
from tigrillo_lib.infra.checks import is_number
from tigrillo_lib.studies import command_noise
from tigrillo_lib.studies.command_noise import CommandNoise

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("push_search", 1, gaits.VERSION, command_noise.VERSION, experiments.VERSION)

#: The shortest unpushed rollout the knee read (:func:`knee_read_nrmse`, 15 lags) is taken
#: on: its fit span, from 4 s to two thirds of the rollout, is then 6 s, 5 steps per feature.
KNEE_READ_MIN_S = 15.0


@dataclass(frozen=True)
class PushTrials:
    """How each individual of a push-aware search is pushed (module doc)."""

    force_N: tuple[float, float, float] = (0.0, 20.0, 0.0)
    duration_s: float = 0.2
    #: The pushes come in the first cycle of the target that starts at or after this time
    #: since home (the replays of study 09 push 7 s from home: 4 s warm-up + 3 s).
    after_s: float = 7.0
    #: Pushes per individual and call, each in a rollout of its own.
    points: int = 6
    #: The rollout goes on this long after the cycle of the pushes.
    recover_s: float = 5.0
    #: Metres taken off a push's displacement when the robot falls (torso more than 60°
    #: from upright) within its rollout.
    fall_penalty_m: float = 20.0
    #: The hip targets as taught: the CPG low-passed at this cut-off; None: the CPG itself.
    target_lowpass_hz: float | None = 2.0
    seed: int = 0
    #: One more rollout per individual, unpushed, from home, this long (s; None: none): its
    #: distance along x less its drift sideways (``|y|``), until a fall, rescaled to the
    #: pushed rollouts' length, less ``fall_penalty_m`` if it falls, times
    #: ``straight_weight``, is added to the pushes' mean. A walk that turns or falls late,
    #: which the pushed rollouts are too short to see, loses; a path 45° off x scores 0.
    straight_s: float | None = None
    straight_weight: float = 1.0
    #: The unpushed rollout played once per draw of this noise on the hip targets (None:
    #: once, as taught); its term is the mean over the draws.
    straight_noise: CommandNoise | None = None
    #: Metres off the fitness per unit of the unpushed rollout's knee-read NRMSE
    #: (:func:`knee_read_nrmse`, the mean over the draws) above ``knee_read_floor``; 0: no
    #: such term. Needs ``straight_s``.
    knee_read_weight: float = 0.0
    knee_read_floor: float = 0.09

    def __post_init__(self) -> None:
        f = np.asarray(self.force_N, dtype=float)
        if f.shape != (3,) or not np.isfinite(f).all() or np.abs(f).max() > 500.0:
            raise ValueError(f"PushTrials.force_N = {self.force_N!r}; allowed: 3 finite "
                             "values, |F| <= 500 N")
        object.__setattr__(self, "force_N", tuple(float(v) for v in f))
        for name, lo, hi in (("duration_s", 0.001, 5.0), ("after_s", 0.0, 300.0),
                             ("recover_s", 0.1, 300.0), ("fall_penalty_m", 0.0, 1000.0),
                             ("straight_weight", 0.0, 100.0), ("knee_read_weight", 0.0, 1000.0),
                             ("knee_read_floor", 0.0, 2.0)):
            v = getattr(self, name)
            if not (is_number(v) and lo <= v <= hi):
                raise ValueError(f"PushTrials.{name} = {v!r}; allowed: {lo:g}-{hi:g}")
        if isinstance(self.points, bool) or not isinstance(self.points, int) or not (
                1 <= self.points <= 256):
            raise ValueError(f"PushTrials.points = {self.points!r}; allowed: an integer 1-256")
        if self.target_lowpass_hz is not None:
            v = self.target_lowpass_hz
            if isinstance(v, bool) or not isinstance(v, int | float) or not (
                    math.isfinite(v) and 0.0 < v < 25.0):
                raise ValueError(f"PushTrials.target_lowpass_hz = {v!r}; allowed: None or "
                                 "(0, 25) Hz (25 Hz is the Nyquist frequency of the 50 Hz loop)")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"PushTrials.seed = {self.seed!r}; allowed: an integer >= 0")
        v = self.straight_s
        if v is not None and not (is_number(v) and 1.0 <= v <= 600.0):
            raise ValueError(f"PushTrials.straight_s = {v!r}; allowed: None or 1-600 s")
        v = self.straight_noise
        if v is not None and not isinstance(v, CommandNoise):
            raise ValueError(f"PushTrials.straight_noise = {v!r}; allowed: None or a "
                             "command_noise.CommandNoise")
        if v is not None and self.straight_s is None:
            raise ValueError(f"PushTrials.straight_noise = {v!r}; allowed: None when "
                             "straight_s is None (there is no unpushed rollout to play it on)")
        if self.knee_read_weight and (self.straight_s is None
                                      or self.straight_s < KNEE_READ_MIN_S):
            raise ValueError(f"PushTrials.knee_read_weight = {self.knee_read_weight!r}; "
                             f"allowed: 0 unless straight_s >= {KNEE_READ_MIN_S:g} s (the "
                             "knees are read on the unpushed rollout: fitted from 4 s to two "
                             f"thirds of it, scored on its last third); straight_s = "
                             f"{self.straight_s!r}")

    def first_cycle(self, frequency_hz: float) -> int:
        """The index of the cycle the pushes come in: the first to start at or after
        ``after_s``."""
        return math.ceil(self.after_s * frequency_hz - 1e-9)

    def start_s(self, phase: float, frequency_hz: float) -> float:
        """When (s since home) the push at ``phase`` (of the target's cycle, in [0, 1))
        starts; a phase outside that range is a ValueError."""
        if not (math.isfinite(phase) and 0.0 <= phase < 1.0):
            raise ValueError(f"phase = {phase!r}; allowed: [0, 1) of the cycle")
        return (self.first_cycle(frequency_hz) + phase) / frequency_hz

    def rollout_s(self, frequency_hz: float) -> float:
        """How long each pushed rollout runs: to ``recover_s`` after the pushes' cycle, in
        whole 20 ms loop steps."""
        end = (self.first_cycle(frequency_hz) + 1) / frequency_hz + self.recover_s
        return math.ceil(end / cpg.LOOP_DT_S - 1e-9) * cpg.LOOP_DT_S


def knee_read_nrmse(knee_deg: np.ndarray, targets_deg: np.ndarray, *, lags: int = 15,
                    fit_from_s: float = 4.0, cutoff_hz: float = 3.0, ridge: float = 1e-2
                    ) -> np.ndarray:
    """How much of the hip targets a linear read of the knees carries: per rollout, the NRMSE
    (mean over the legs) of a ridge regression from the knee angles' ``lags`` past loop steps
    to the targets, on the rollout's last third, fitted from ``fit_from_s`` to there.

    ``knee_deg`` ``[B, n, 4]``: the knee angles at the end of each 20 ms loop step;
    ``targets_deg`` ``[B, n, 4]``: the hip targets of each loop step. The target of step ``k``
    is read from the knees at the ends of steps ``k - lags`` to ``k - 1`` (what the sensors
    have when the step's command is made), each through the sensor path's causal
    Butterworth low-pass (:class:`~tigrillo_lib.sensors.SensorConfig`, order 3, at
    ``cutoff_hz``). The features are standardised on the fit span, and the ridge is
    ``ridge`` times the fit span's length. A read that is not finite gives ``inf``.
    """
    import scipy.signal

    from tigrillo_lib.sensors import SensorConfig

    knee = np.asarray(knee_deg, dtype=float)
    y = np.asarray(targets_deg, dtype=float)
    if knee.ndim != 3 or knee.shape[2] != 4 or y.shape != knee.shape:
        raise ValueError(f"knee_deg has shape {knee.shape}, targets_deg {y.shape}; allowed: "
                         "the same shape (rollouts, loop steps, 4 legs)")
    if isinstance(lags, bool) or not isinstance(lags, int) or not 1 <= lags <= 100:
        raise ValueError(f"lags = {lags!r}; allowed: an integer 1-100")
    n = knee.shape[1]
    t = np.arange(n) * 0.02
    fit = (t >= fit_from_s) & (np.arange(n) < 2 * n // 3)
    test = np.arange(n) >= 2 * n // 3
    if not (fit_from_s >= lags * 0.02 and fit.sum() >= 5 * 4 * lags and test.sum() >= 50):
        raise ValueError(f"{n} loop steps with fit_from_s = {fit_from_s!r} and lags = {lags}; "
                         f"allowed: fit_from_s >= lags x 20 ms and, from it to two thirds of "
                         f"the span, at least {5 * 4 * lags} steps (5 per feature; the last "
                         "third, at least 50 steps, is scored)")
    b, a = SensorConfig(cutoff_hz=cutoff_hz).butter()
    k = scipy.signal.lfilter(b, a, knee - knee[:, :1], axis=1)
    x = np.concatenate([np.roll(k, lag, axis=1) for lag in range(1, lags + 1)], axis=2)
    out = np.empty(len(knee))
    for i in range(len(knee)):
        xf, yf = x[i, fit], y[i, fit]
        mu, sd = xf.mean(axis=0), xf.std(axis=0) + 1e-9
        z = (xf - mu) / sd
        ym = yf.mean(axis=0)
        w = np.linalg.solve(z.T @ z + ridge * len(z) * np.eye(z.shape[1]), z.T @ (yf - ym))
        err = ((x[i, test] - mu) / sd) @ w + ym - y[i, test]
        v = np.sqrt((err ** 2).mean(axis=0)) / (y[i, test].std(axis=0) + 1e-9)
        out[i] = v.mean() if np.isfinite(v).all() else np.inf
    return out


def params_hash(params: Sequence[CPGParams], suffix: str) -> int:
    """A 64-bit number fixed by the parameter sets and ``suffix`` (the trials' seed and what
    the number is drawn for): the first 8 bytes of a SHA-256, little-endian."""
    text = json.dumps([p.as_dict() for p in params], sort_keys=True) + suffix
    return int.from_bytes(hashlib.sha256(text.encode()).digest()[:8], "little")


def _phase_offset(params: Sequence[CPGParams], seed: int) -> float:
    """A number in [0, 1) fixed by the parameter sets and ``seed`` (module doc)."""
    return params_hash(params, f"/{seed}") / 2.0 ** 64


class PushedEvaluator(gaits.RolloutEvaluator):
    """A :class:`~tigrillo_lib.gaits.RolloutEvaluator` whose score is a mean over pushes.

    ``evaluate(params)`` pushes every parameter set at ``trials.points`` points of its
    cycle (one offset per call, module doc) and returns, per parameter set: ``fitness`` (the
    mean over the pushes of the displacement along x until a fall, less
    ``trials.fall_penalty_m`` per fall), ``fell`` (the fraction of pushes it fell after),
    ``fell_any``, ``upright_min`` (the lowest over the pushes), ``fitness_min`` and the
    other scores averaged over the pushes. With ``trials.straight_s``, one more unpushed
    rollout that long (:meth:`straight`; once per draw of ``trials.straight_noise``):
    ``fitness`` then adds its term (:class:`PushTrials`) and takes off the knee read's
    (``trials.knee_read_weight``), ``pushed_fitness`` is the pushes' mean alone, and
    ``straight_dx_m``, ``straight_dy_m``, ``straight_knee_read_nrmse`` (means over the
    draws), ``straight_fell`` (the fraction of draws that fell) and
    ``straight_upright_min`` are the unpushed rollout's scores. :meth:`sweep` pushes at
    given phases.
    All parameter sets must share ``frequency_hz`` (a search keeps the frequency fixed).
    """

    #: What a search's checkpoint names its evaluator by (:func:`search_push_gait`).
    label = "push"

    def __init__(self, trials: PushTrials, frequency_hz: float,
                 body_variant: Mapping[str, Any] | None = None,
                 cpg_config: CPGConfig | None = None, *, settle_s: float = 2.0,
                 nthread: int = 2):
        import mujoco

        if not (isinstance(frequency_hz, int | float) and math.isfinite(frequency_hz)
                and frequency_hz > 0):
            raise ValueError(f"frequency_hz = {frequency_hz!r}; allowed: a number > 0 Hz")
        if trials.straight_s is not None and not trials.straight_s > settle_s:
            raise ValueError(f"PushTrials.straight_s = {trials.straight_s!r}; allowed: longer "
                             f"than settle_s = {settle_s!r}")
        rollout = gaits.RolloutConfig(duration_s=trials.rollout_s(frequency_hz),
                                      settle_s=settle_s, nthread=nthread)
        super().__init__(body_variant, rollout, cpg_config)
        self.trials = trials
        self.frequency_hz = float(frequency_hz)
        m = self.model
        self._spec = int(mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED)
        self._torso = 6 * m.body("torso").id  # its six values in xfrc_applied
        self._knee_qpos = np.array([1 + int(m.jnt_qposadr[m.joint(n).id])
                                    for n in gaits._body().KNEE_JOINTS])
        self._pushed: np.ndarray | None = None  # the controls-and-forces buffer

    def controls(self, params: Sequence[CPGParams], duration_s: float | None = None
                 ) -> np.ndarray:
        """Hip ctrl (radians) for every physics step of ``duration_s`` (default: a pushed
        rollout's), ``[B, n_steps, 4]``: the taught target (the CPG low-passed at
        ``trials.target_lowpass_hz``), held over each 20 ms step."""
        lowpass = self.trials.target_lowpass_hz
        if duration_s is None:
            duration_s = self.rollout_config.duration_s
        from tigrillo_lib.experiments import band_limited

        # zoh50, as the base class plays a RolloutConfig's default control
        t50 = cpg.targets(params, duration_s, rate="50hz", config=self.cpg_config)
        if lowpass is not None:
            t50 = np.stack([band_limited(y, lowpass) for y in t50])
        return np.deg2rad(cpg.hold(t50, self.cpg_config.steps_per_loop))

    def _check_frequency(self, params: Sequence[CPGParams]) -> None:
        for i, p in enumerate(params):
            if abs(p.frequency_hz - self.frequency_hz) > 1e-9:
                raise ValueError(f"params[{i}].frequency_hz = {p.frequency_hz!r}; allowed: "
                                 f"the evaluator's frequency_hz = {self.frequency_hz!r}")

    def pushed(self, ctrl: np.ndarray, phase: float) -> dict[str, np.ndarray]:
        """Scores (:meth:`~tigrillo_lib.gaits.RolloutEvaluator.score`) of ``ctrl``
        ``[B, T, 4]`` played from home and pushed once, at ``phase`` of the cycle."""
        b, t, nu = ctrl.shape
        width = nu + 6 * self.model.nbody
        if self._pushed is None or self._pushed.shape != (b, t, width):
            self._pushed = np.zeros((b, t, width))
        buf = self._pushed
        buf[:, :, :nu] = ctrl
        buf[:, :, nu:] = 0.0
        dt = self.model.opt.timestep
        t0 = self.trials.start_s(phase, self.frequency_hz)
        # physics step k advances the time from k dt: the force acts over [t0, t0 + duration)
        k0 = int(round(t0 / dt))
        k1 = min(t, k0 + max(1, int(round(self.trials.duration_s / dt))))
        buf[:, k0:k1, nu + self._torso: nu + self._torso + 3] = self.trials.force_N
        s0 = np.ascontiguousarray(np.broadcast_to(self.initial_state,
                                                  (b, self.initial_state.size)))
        w0 = np.ascontiguousarray(np.broadcast_to(self.initial_warmstart, (b, self.model.nv)))
        if self._buffer is None or self._buffer.shape != (b, t, s0.shape[1]):
            self._buffer = np.empty((b, t, s0.shape[1]))
        nthread = max(1, self.rollout_config.nthread)
        self.pool.rollout([self.model] * b, self.datas, s0, buf, control_spec=self._spec,
                          skip_checks=True, nstep=t, initial_warmstart=w0, state=self._buffer,
                          sensordata=None, chunk_size=max(1, b // (10 * nthread)))
        return self.score(self._buffer)

    def sweep(self, params: Sequence[CPGParams], phases: Sequence[float]
              ) -> dict[str, np.ndarray]:
        """Scores of each parameter set pushed at each of ``phases`` (where ``trials`` push:
        :meth:`PushTrials.start_s`, which checks each): ``{name: [B, P]}``, with
        ``fitness`` carrying the fall penalty."""
        self._check_frequency(params)
        phases = [float(p) for p in phases]
        for p in phases:
            self.trials.start_s(p, self.frequency_hz)  # checks the range
        ctrl = self.controls(params)
        per = []
        for ph in phases:
            sc = self.pushed(ctrl, ph)
            sc["fitness"] = sc["dx_m"] - self.trials.fall_penalty_m * sc["fell"]
            per.append(sc)
        return command_noise.stack_scores(per)

    def straight_draws(self, params: Sequence[CPGParams]) -> dict[str, np.ndarray]:
        """Scores of each parameter set played unpushed from home for ``trials.straight_s``,
        its taught target plus each draw of ``trials.straight_noise`` (none: the target
        alone, one draw), ``{name: [B, draws]}``: the scores of
        :meth:`~tigrillo_lib.gaits.RolloutEvaluator.score` and, with
        ``trials.knee_read_weight``, ``knee_read_nrmse`` (:func:`knee_read_nrmse` of the
        rollout's knees against the taught target)."""
        tr = self.trials
        if tr.straight_s is None:
            raise ValueError("PushTrials.straight_s = None: these trials have no unpushed "
                             "rollout")
        self._check_frequency(params)
        ctrl = self.controls(params, tr.straight_s)
        if tr.straight_noise is None:
            noise = np.zeros((1, *ctrl.shape[1:]))
        else:
            noise = np.deg2rad(tr.straight_noise.sample_deg(ctrl.shape[1],
                                                            self.cpg_config.steps_per_loop))
        spl = self.cpg_config.steps_per_loop
        per = []
        for n in noise:
            states = self.rollout(ctrl + n[None])
            sc = self.score(states)
            if tr.knee_read_weight:
                # the knees at the end of each loop step (state t is after physics step t)
                sc["knee_read_nrmse"] = knee_read_nrmse(
                    np.rad2deg(states[:, spl - 1::spl][:, :, self._knee_qpos]),
                    np.rad2deg(ctrl[:, ::spl]))
            per.append(sc)
        return command_noise.stack_scores(per)

    def straight(self, params: Sequence[CPGParams]) -> dict[str, np.ndarray]:
        """:meth:`straight_draws` over the draws (their mean; ``fell`` the fraction that
        fell, ``upright_min`` the lowest), ``{name: [B]}``."""
        return command_noise.aggregate_scores(self.straight_draws(params))

    def phases(self, params: Sequence[CPGParams]) -> np.ndarray:
        """The points of the cycle ``evaluate(params)`` pushes at."""
        u = _phase_offset(params, self.trials.seed)
        return (np.arange(self.trials.points) + u) / self.trials.points

    def evaluate(self, params: Sequence[CPGParams]) -> dict[str, np.ndarray]:
        stack = self.sweep(params, self.phases(params))
        out = command_noise.aggregate_scores(stack)
        out["fitness_min"] = stack["fitness"].min(axis=1)
        tr = self.trials
        if tr.straight_s is not None:
            draws = self.straight_draws(params)
            scale = (self.rollout_config.duration_s - self.rollout_config.settle_s) / (
                tr.straight_s - self.rollout_config.settle_s)
            term = (scale * (draws["dx_m"] - np.abs(draws["dy_m"]))
                    - tr.fall_penalty_m * draws["fell"]).mean(axis=1)
            st = command_noise.aggregate_scores(draws)
            out["pushed_fitness"] = out["fitness"]
            out["fitness"] = out["fitness"] + tr.straight_weight * term
            if tr.knee_read_weight:
                excess = np.clip(st["knee_read_nrmse"] - tr.knee_read_floor, 0.0, 1.0)
                out["fitness"] = out["fitness"] - tr.knee_read_weight * excess
            for k in ("dx_m", "dy_m", "fell", "upright_min", "knee_read_nrmse"):
                if k in st:
                    out[f"straight_{k}"] = st[k]
        return out


def search_push_gait(gait: gaits.Gait, trials: PushTrials, *, generations: int = 30,
                     popsize: int = 25, sigma0: float = 0.1, seed: int = 1,
                     settle_s: float = 2.0,
                     checkpoint: str | os.PathLike | None | bool = True,
                     progress: bool = True,
                     evaluator: type[PushedEvaluator] | None = None) -> gaits.SearchResult:
    """A CMA-ES search started at ``gait`` (its normalised parameters as the initial mean)
    that judges each individual pushed (``evaluator``, default :class:`PushedEvaluator`,
    displacements from ``settle_s``). The gait's frequency, body variant and CPG settings
    are kept.

    ``checkpoint=True``: beside the other searches' checkpoints, under a name that holds the
    evaluator's ``label``, the gait's parameters and the trials; an interrupted search
    resumes there.
    """
    from tigrillo_lib.infra.cache import config_hash, version_of

    evaluator = PushedEvaluator if evaluator is None else evaluator
    if not (isinstance(evaluator, type) and issubclass(evaluator, PushedEvaluator)):
        raise ValueError(f"evaluator = {evaluator!r}; allowed: PushedEvaluator or a subclass")
    f = gait.params.frequency_hz
    with evaluator(trials, f, gait.body_variant, gait.cpg_config, settle_s=settle_s) as ev:
        config = gaits.SearchConfig(gait=gait.params.gait, seed=seed, generations=generations,
                                    popsize=popsize, x0=tuple(gait.params.to_normalised()),
                                    sigma0=sigma0, frequency_hz=f,
                                    body_variant=dict(gait.body_variant),
                                    rollout=ev.rollout_config, cpg_config=gait.cpg_config)
        if checkpoint is True:
            key = config_hash({"search": config.identity(),
                               "trials": dataclasses.asdict(trials)}, version_of(ev))
            checkpoint = gaits.default_checkpoint(config).with_name(
                f"gaits-{config.gait}-{ev.label}-seed{config.seed}-{key}.pkl")
        elif checkpoint is False:
            checkpoint = None
        return gaits.search_gait(config, checkpoint=checkpoint, progress=progress, evaluator=ev)


def loop_push_sweep(gait: gaits.Gait, phases: Sequence[float], loop, trials: PushTrials, *,
                    seed: int = 0) -> pd.DataFrame:
    """``gait``'s taught target (low-passed as ``trials`` say) played open loop from home in
    :class:`~tigrillo_lib.loop.ClosedLoop` on ``loop`` (F = 0: the network does not act),
    pushed once, as ``trials`` say, at each of ``phases`` of the target's cycle; one run per
    phase, ``recover_s`` after the push. A row per push: ``phase``, ``start_s`` (since home),
    ``upright_min_after`` (the least uprightness from the push on), ``upright`` (never more
    than 60° from upright after it) and ``dx_m`` (the torso's displacement along x from the
    run's first 2 s to its end)."""
    from tigrillo_lib import experiments
    from tigrillo_lib.loop import ClosedLoop

    f = gait.params.frequency_hz
    rows = []
    for k, ph in enumerate(phases):
        ph = float(ph)
        if not (math.isfinite(ph) and 0.0 <= ph < 1.0):
            raise ValueError(f"phases[{k}] = {ph!r}; allowed: [0, 1) of the cycle")
        t = trials.start_s(ph, f)
        n = experiments.steps(t + trials.duration_s + trials.recover_s)
        targets = experiments.gait_targets(gait, n, lowpass_hz=trials.target_lowpass_hz)
        ol = ClosedLoop(loop, [seed])
        _, tr = ol.run(ol.reset(), targets, np.zeros(n), np.zeros(n, dtype=bool),
                       disturbances=[experiments.Push(start_s=t, duration_s=trials.duration_s,
                                                      force_N=trials.force_N)])
        fr = tr.frame
        up = float(fr.loc[fr["time_s"] >= t, "torso_upright"].min())
        x = fr["torso_x_m"].to_numpy()
        x0 = x[np.searchsorted(fr["time_s"].to_numpy(), experiments.TRANSIENT_S)]
        rows.append({"point": k, "phase": ph, "start_s": t, "upright_min_after": up,
                     "upright": bool(up >= experiments.UPRIGHT_MIN),
                     "dx_m": float(x[-1] - x0)})
    return pd.DataFrame(rows)


def falling_spans(phases: Sequence[float], upright: Sequence[bool]) -> list[list[float]]:
    """The spans of the cycle where a gait falls: each run of consecutive points (in the
    order given, which goes once round the cycle) where it does not stay up, as its first
    and last phase. The cycle wraps round: a run through the last point goes on into one
    from the first."""
    phases, upright = list(phases), [bool(u) for u in upright]
    if len(phases) != len(upright):
        raise ValueError(f"phases has {len(phases)} values, upright {len(upright)}; allowed: "
                         "as many of each")
    runs: list[tuple[bool, list[float]]] = []
    for ph, up in zip(phases, upright, strict=True):
        if runs and runs[-1][0] == (not up):
            runs[-1][1].append(ph)
        else:
            runs.append((not up, [ph]))
    if len(runs) > 1 and runs[0][0] and runs[-1][0]:
        runs = [(True, runs[-1][1] + runs[0][1]), *runs[1:-1]]
    return [[ph[0], ph[-1]] for down, ph in runs if down]


__all__ = ["PushTrials", "PushedEvaluator", "search_push_gait", "loop_push_sweep",
           "falling_spans"]
