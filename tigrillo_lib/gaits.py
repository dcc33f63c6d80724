"""CMA-ES gait search (paper §2.2) with batched open-loop MuJoCo rollouts, and gait files.

A CPG gait is open loop, so a whole CMA-ES generation (25 parameter sets) is integrated by
:mod:`tigrillo_lib.cpg` in one batched call and rolled out on the Tigrillo model in one
``mujoco.rollout`` call (C++ threads, no Python per physics step).

Choices (also written down in ``notebooks/02_gait_search.py``):

- **Controls.** The hip targets are sampled at 50 Hz (one per 20 ms loop step, the value at
  the start of the step) and held for the 20 physics steps of the step (zero-order hold),
  exactly what ``tigrillo_lib.body.load("walk")`` does with an action, and what the learning
  loop will feed the robot. ``SearchConfig(control="1ms")`` feeds the 1 ms CPG instead.
- **Start.** Keyframe ``home`` (standing rest pose), zero velocities, zero warm start, hip
  targets from the CPG from the first step on; no task randomisation (the search compares
  gaits, not starts).
- **Fitness.** Paper: distance from the origin at the end of the rollout. Ours: the
  horizontal distance of the torso between ``t = settle_s`` (2 s: the body has landed, the
  oscillators have locked, which takes < 1 s from the code's start for uniform random
  parameters) and the end of the 20 s rollout. A rollout whose torso tilts past
  ``upright_min`` (torso z axis on world z below 0.5, i.e. > 60 deg) has *fallen*; it scores
  the distance covered until the fall (0 if before ``settle_s``), so a tumbling robot is not
  rewarded for sliding on its back. ``fitness="forward"`` uses the +x displacement instead
  of the distance (for gaits that go sideways or backwards).
- **CMA-ES.** pycma ask/tell, 25 individuals, x0 = 0.5 (or a given start, e.g. a known
  gait's normalised parameters), sigma0 = 0.2, bounds [0, 1] in the normalised space of
  :class:`~tigrillo_lib.cpg.CPGParams`, other options pycma defaults.
  Its normal samples come from our own seeded ``numpy.random.Generator`` (pycma's ``randn``
  option), so pycma never reseeds or reads the global ``np.random`` and the generator's
  state travels with ``es.pickle_dumps()``: a resumed search equals an uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import pickle
import platform
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from tigrillo_lib import cpg
from tigrillo_lib.body import tigrillo as _body
from tigrillo_lib.infra import paths
from tigrillo_lib.infra.cache import config_hash, family
from tigrillo_lib.infra.io import atomic_path, write_json

from .cpg import CPGConfig, CPGParams

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("gaits", 1, cpg.VERSION, _body.VERSION)

GAIT_FILE_FORMAT = "tigrillo-gait/1"
FITNESS_KINDS = ("distance", "forward")
CONTROL_KINDS = ("zoh50", "1ms")


# ============================================================================ CMA-ES core
class SeededNormal:
    """A picklable ``randn(*shape)`` for pycma drawing from a ``numpy.random.Generator``."""

    def __init__(self, seed: int):
        self.rng = np.random.default_rng(seed)

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


def _check_seed(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 1:
        raise ValueError(f"seed={seed!r} must be a positive integer (pycma reads 0 as 'clock')")
    return int(seed)


def x0_vector(x0: float | Sequence[float], dim: int) -> np.ndarray:
    """CMA-ES's initial mean as a ``[dim]`` vector: one number for every coordinate (the
    search box's centre, 0.5, by default) or ``dim`` numbers, say a known gait's
    :meth:`~tigrillo_lib.cpg.CPGParams.to_normalised` to search around it; all in [0, 1]."""
    x = np.asarray(x0, dtype=float)
    if x.ndim == 0:
        x = np.full(int(dim), float(x))
    if x.shape != (int(dim),) or not np.all((x >= 0.0) & (x <= 1.0)):
        raise ValueError(f"x0={x0!r} must be a number or {dim} numbers, each in [0, 1]")
    return x


def _x0_identity(x0: float | Sequence[float]) -> float | list[float]:
    # a number stays a number, so the identities of searches from one x0 are as before
    return float(x0) if np.ndim(x0) == 0 else [float(v) for v in np.asarray(x0, dtype=float)]


def make_es(dim: int, *, seed: int, popsize: int = 25, x0: float | Sequence[float] = 0.5,
            sigma0: float = 0.2):
    """A pycma ``CMAEvolutionStrategy`` in ``[0, 1]^dim``, seeded without global state."""
    import cma

    seed = _check_seed(seed)
    if not (isinstance(dim, int | np.integer) and dim >= 1):
        raise ValueError(f"dim={dim!r} must be a positive integer")
    if not (isinstance(popsize, int | np.integer) and popsize >= 2):
        raise ValueError(f"popsize={popsize!r} must be an integer >= 2")
    x = x0_vector(x0, dim)
    if not 0.0 < sigma0 <= 1.0:
        raise ValueError(f"sigma0={sigma0} is outside (0, 1]")
    opts = {
        "popsize": int(popsize),
        "bounds": [0.0, 1.0],
        "randn": SeededNormal(seed),
        "seed": float("nan"),  # pycma then leaves np.random alone; randn carries the seed
        "verbose": -9,
        "verb_disp": 0,
        "verb_log": 0,
    }
    return cma.CMAEvolutionStrategy(x, float(sigma0), opts)


@dataclass
class CMAResult:
    """A finished (or stopped) search: per-generation log and every sample."""

    log: pd.DataFrame  # generation, best, mean, std, sigma, best_so_far, evaluations
    population: np.ndarray  # [G, popsize, dim] normalised samples
    fitness: np.ndarray  # [G, popsize] (maximised)
    best_x: np.ndarray  # [dim] best sample seen
    best_fitness: float
    mean_x: np.ndarray  # [dim] final CMA mean (in [0, 1], pycma xfavorite)
    extras: list[dict[str, np.ndarray]] = field(default_factory=list)  # per generation


def _log_row(g: int, f: np.ndarray, sigma: float, best_so_far: float, evals: int) -> dict:
    return {"generation": g, "best": float(f.max()), "mean": float(f.mean()),
            "std": float(f.std()), "sigma": float(sigma), "best_so_far": float(best_so_far),
            "evaluations": int(evals)}


def run_cmaes(
    objective: Callable[[np.ndarray], np.ndarray | tuple[np.ndarray, dict]],
    dim: int,
    *,
    seed: int,
    generations: int,
    popsize: int = 25,
    x0: float | Sequence[float] = 0.5,
    sigma0: float = 0.2,
    checkpoint: str | os.PathLike | None = None,
    identity: Mapping[str, Any] | None = None,
    progress: bool = True,
    desc: str = "CMA-ES",
) -> CMAResult:
    """Maximise ``objective`` over ``[0, 1]^dim`` for ``generations`` generations.

    ``objective(X)`` takes the generation ``[popsize, dim]`` and returns its fitness
    ``[popsize]`` (higher is better), or ``(fitness, extras)`` with per-individual arrays to
    keep. With ``checkpoint``, the state (``es.pickle_dumps()`` and the log) is written
    atomically after every generation, and a run finds it and continues from it; ``identity``
    (any JSON-able mapping, e.g. the search config without ``generations``) must match the
    checkpoint's or a ``ValueError`` says what differs. Asking for more generations than a
    finished checkpoint holds continues it; asking for fewer is an error.
    """
    if not (isinstance(generations, int | np.integer) and generations >= 0):
        raise ValueError(f"generations={generations!r} must be a non-negative integer")
    ident = json.loads(json.dumps(
        {"dim": int(dim), "seed": int(seed), "popsize": int(popsize), "x0": _x0_identity(x0),
         "sigma0": float(sigma0), **dict(identity or {})}, sort_keys=True, default=str))
    ckpt = Path(checkpoint) if checkpoint is not None else None
    rows: list[dict] = []
    pops: list[np.ndarray] = []
    fits: list[np.ndarray] = []
    extras: list[dict] = []
    best_x, best_f = None, -math.inf
    es = None
    if ckpt is not None and ckpt.exists():
        with open(ckpt, "rb") as fh:
            saved = pickle.load(fh)
        if saved["identity"] != ident:
            diff = sorted(k for k in set(saved["identity"]) | set(ident)
                          if saved["identity"].get(k) != ident.get(k))
            raise ValueError(f"checkpoint {ckpt} belongs to another search (differs in {diff}); "
                             "delete it or choose another checkpoint path")
        es = pickle.loads(saved["es"])
        rows, pops, fits, extras = saved["log"], saved["population"], saved["fitness"], saved["extras"]
        best_x, best_f = saved["best_x"], saved["best_fitness"]
    if es is None:
        es = make_es(dim, seed=seed, popsize=popsize, x0=x0, sigma0=sigma0)

    start = len(rows)
    if start > generations:
        raise ValueError(f"checkpoint {ckpt} already holds {start} generations, more than the "
                         f"requested generations={generations}")
    bar = tqdm(total=generations, initial=min(start, generations), desc=desc, disable=not progress,
               unit="gen", leave=True)
    try:
        for g in range(start, generations):
            X = np.clip(np.asarray(es.ask(), dtype=float), 0.0, 1.0)
            out = objective(X)
            f, extra = (out if isinstance(out, tuple) else (out, {}))
            f = np.asarray(f, dtype=float)
            if f.shape != (X.shape[0],) or not np.all(np.isfinite(f)):
                raise ValueError(f"objective returned fitness of shape {f.shape} (finite "
                                 f"values required), expected ({X.shape[0]},)")
            es.tell(list(X), list(-f))  # pycma minimises
            i = int(np.argmax(f))
            if f[i] > best_f:
                best_x, best_f = X[i].copy(), float(f[i])
            rows.append(_log_row(g, f, es.sigma, best_f, (g + 1) * X.shape[0]))
            pops.append(X)
            fits.append(f)
            extras.append({k: np.asarray(v) for k, v in extra.items()})
            if ckpt is not None:
                state = {"identity": ident, "es": es.pickle_dumps(), "log": rows,
                         "population": pops, "fitness": fits, "extras": extras,
                         "best_x": best_x, "best_fitness": best_f}
                with atomic_path(ckpt) as tmp, open(tmp, "wb") as fh:
                    pickle.dump(state, fh, protocol=pickle.HIGHEST_PROTOCOL)
            bar.update(1)
            bar.set_postfix(best=f"{f.max():.3g}", mean=f"{f.mean():.3g}", sigma=f"{es.sigma:.3g}")
    finally:
        bar.close()
    n = len(rows)
    dim_ = int(dim)
    return CMAResult(
        log=pd.DataFrame(rows[:n], columns=["generation", "best", "mean", "std", "sigma",
                                            "best_so_far", "evaluations"]),
        population=np.array(pops[:n]).reshape(n, -1, dim_) if n else np.empty((0, popsize, dim_)),
        fitness=np.array(fits[:n]).reshape(n, -1) if n else np.empty((0, popsize)),
        best_x=(np.asarray(best_x) if best_x is not None else x0_vector(x0, dim_)),
        best_fitness=float(best_f),
        mean_x=np.asarray(es.result.xfavorite, dtype=float).copy(),  # phenotype of the mean
        extras=extras[:n],
    )


# ============================================================================ rollouts
@dataclass(frozen=True)
class RolloutConfig:
    """How a gait is played on the body and scored (see the module doc for the choices)."""

    duration_s: float = 20.0
    settle_s: float = 2.0
    upright_min: float = 0.5
    fitness: str = "forward"
    control: str = "zoh50"
    nthread: int = 2

    def __post_init__(self) -> None:
        if not 0.02 <= self.duration_s <= 600.0:
            raise ValueError(f"duration_s={self.duration_s} is outside [0.02, 600]")
        if not 0.0 <= self.settle_s < self.duration_s:
            raise ValueError(f"settle_s={self.settle_s} must be in [0, duration_s={self.duration_s})")
        if not -1.0 <= self.upright_min <= 1.0:
            raise ValueError(f"upright_min={self.upright_min} is outside [-1, 1] (-1: never fall)")
        if self.fitness not in FITNESS_KINDS:
            raise ValueError(f"fitness={self.fitness!r} is not one of {FITNESS_KINDS}")
        if self.control not in CONTROL_KINDS:
            raise ValueError(f"control={self.control!r} is not one of {CONTROL_KINDS}")
        if not (isinstance(self.nthread, int) and 0 <= self.nthread <= 64):
            raise ValueError(f"nthread={self.nthread!r} must be an integer in [0, 64]")


def _body():
    from . import body  # imported lazily: the CPG part of this module needs no MuJoCo

    return body


class RolloutEvaluator:
    """Plays batches of open-loop CPG gaits on one body variant with ``mujoco.rollout``.

    Keeps the compiled model, one ``MjData`` per thread, a persistent thread pool and the
    output buffer, so evaluating a generation allocates nothing large. Use as a context
    manager or call :meth:`close`.
    """

    def __init__(self, body_variant: Mapping[str, Any] | None = None,
                 rollout: RolloutConfig | None = None, cpg_config: CPGConfig | None = None):
        import mujoco
        import mujoco.rollout

        rollout = RolloutConfig() if rollout is None else rollout
        cpg_config = CPGConfig() if cpg_config is None else cpg_config

        self._mj = mujoco
        self.body_variant = dict(body_variant or {})
        self.rollout_config = rollout
        self.cpg_config = cpg_config
        self.model = _body().model_from_variant(self.body_variant)
        if abs(self.model.opt.timestep * 1000.0 - cpg_config.dt_ms) > 1e-9:
            raise ValueError(f"cpg dt_ms={cpg_config.dt_ms} differs from the body timestep "
                             f"{self.model.opt.timestep * 1000.0} ms")
        self.n_steps = cpg.n_samples(rollout.duration_s, cpg_config)
        self.settle_step = int(round(rollout.settle_s * 1000.0 / cpg_config.dt_ms))
        nthread = max(1, rollout.nthread)
        self.datas = [mujoco.MjData(self.model) for _ in range(nthread)]
        self.pool = mujoco.rollout.Rollout(nthread=rollout.nthread if rollout.nthread > 1 else 0)
        self.initial_state = self.home_state()
        self.initial_warmstart = np.zeros(self.model.nv)
        m = self.model
        root = m.body("torso").jntadr[0]
        if m.jnt_type[root] != mujoco.mjtJoint.mjJNT_FREE:
            raise RuntimeError("the torso's first joint is not its free joint")
        self._qpos0 = 1 + int(m.jnt_qposadr[root])  # FULLPHYSICS state: [time, qpos, qvel, ...]
        self._qvel0 = 1 + m.nq + int(m.jnt_dofadr[root])
        self._hip_qpos = np.array([1 + int(m.jnt_qposadr[m.joint(n).id])
                                   for n in _body().HIP_JOINTS])
        self._buffer: np.ndarray | None = None

    # ------------------------------------------------------------------ state
    def home_state(self) -> np.ndarray:
        """The full physics state at keyframe ``home`` (zero velocity), ``[nstate]``."""
        mj, m = self._mj, self.model
        d = mj.MjData(m)
        mj.mj_resetDataKeyframe(m, d, m.key(_body().HOME_KEY).id)
        d.ctrl[:] = 0.0
        mj.mj_forward(m, d)
        spec = mj.mjtState.mjSTATE_FULLPHYSICS
        s = np.empty(mj.mj_stateSize(m, spec))
        mj.mj_getState(m, d, s, spec)
        return s

    def controls(self, params: Sequence[CPGParams]) -> np.ndarray:
        """Hip ctrl (radians) for every physics step: ``[B, n_steps, 4]``."""
        if self.rollout_config.control == "zoh50":
            t50 = cpg.targets(params, self.rollout_config.duration_s, rate="50hz",
                              config=self.cpg_config)
            deg = cpg.hold(t50, self.cpg_config.steps_per_loop)
        else:
            deg = cpg.targets(params, self.rollout_config.duration_s, config=self.cpg_config)
        return np.deg2rad(deg)

    def rollout(self, ctrl: np.ndarray, initial_state: np.ndarray | None = None,
                initial_warmstart: np.ndarray | None = None) -> np.ndarray:
        """Roll out ``ctrl`` ``[B, T, 4]`` (radians, one per physics step); states ``[B, T, nstate]``.

        State ``t`` is after physics step ``t`` (``mujoco.rollout``'s convention). The
        returned array is an internal buffer reused by the next call: copy what you keep.
        """
        ctrl = np.ascontiguousarray(ctrl, dtype=np.float64)
        if ctrl.ndim != 3 or ctrl.shape[2] != self.model.nu:
            raise ValueError(f"ctrl has shape {ctrl.shape}; expected (batch, steps, {self.model.nu})")
        b, t, _ = ctrl.shape
        s0 = self.initial_state if initial_state is None else np.asarray(initial_state, float)
        w0 = self.initial_warmstart if initial_warmstart is None else np.asarray(initial_warmstart, float)
        s0 = np.ascontiguousarray(np.broadcast_to(s0, (b, s0.shape[-1])))
        w0 = np.ascontiguousarray(np.broadcast_to(w0, (b, self.model.nv)))
        nstate = s0.shape[1]
        if nstate != self.initial_state.size:
            raise ValueError(f"initial_state has {nstate} values; the model's full physics "
                             f"state has {self.initial_state.size}")
        if self._buffer is None or self._buffer.shape != (b, t, nstate):
            self._buffer = np.empty((b, t, nstate))
        # Shapes are checked above, so skip mujoco's checks and its sensordata allocation.
        nthread = max(1, self.rollout_config.nthread)
        self.pool.rollout([self.model] * b, self.datas, s0, ctrl, skip_checks=True, nstep=t,
                          initial_warmstart=w0, state=self._buffer, sensordata=None,
                          chunk_size=max(1, b // (10 * nthread)))
        state = self._buffer
        return state

    # ------------------------------------------------------------------ scoring
    def score(self, states: np.ndarray) -> dict[str, np.ndarray]:
        """Per-rollout measures from states ``[B, T, nstate]`` (see module doc)."""
        rc = self.rollout_config
        xy = states[:, :, self._qpos0:self._qpos0 + 2]
        quat = states[:, :, self._qpos0 + 3:self._qpos0 + 7]
        upright = 1.0 - 2.0 * (quat[..., 1] ** 2 + quat[..., 2] ** 2)
        qvel = states[:, :, self._qvel0:self._qvel0 + 6]
        finite = np.isfinite(states).all(axis=(1, 2)) & (np.abs(qvel).max(axis=(1, 2)) < 1e3)
        fallen_t = upright < rc.upright_min
        fell = fallen_t.any(axis=1)
        t_end = np.where(fell, fallen_t.argmax(axis=1), states.shape[1] - 1)
        s = max(self.settle_step - 1, 0)  # state index s is the time (s + 1) dt
        rows = np.arange(states.shape[0])
        end_xy = xy[rows, np.maximum(t_end, s)]
        disp = end_xy - xy[:, s]
        disp[t_end < s] = 0.0
        distance = np.hypot(disp[:, 0], disp[:, 1])
        fit = distance if rc.fitness == "distance" else disp[:, 0]
        fit = np.where(finite, np.nan_to_num(fit), 0.0)
        final = xy[:, -1] - xy[:, s]
        dur = (states.shape[1] - 1 - s) * self.cpg_config.dt_ms * 1e-3
        return {
            "fitness": fit,
            "distance_m": np.where(finite, distance, 0.0),
            "dx_m": np.where(finite, disp[:, 0], 0.0),
            "dy_m": np.where(finite, disp[:, 1], 0.0),
            "final_dx_m": final[:, 0],
            "final_dy_m": final[:, 1],
            "speed_x_m_per_s": final[:, 0] / dur,
            "upright_min": upright.min(axis=1),
            "fell": fell,
            "fall_time_s": np.where(fell, (t_end + 1) * self.cpg_config.dt_ms * 1e-3, np.nan),
            "diverged": ~finite,
        }

    def evaluate(self, params: Sequence[CPGParams]) -> dict[str, np.ndarray]:
        """Integrate the CPGs, roll them out and score them (one generation, one call)."""
        return self.score(self.rollout(self.controls(params)))

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()
            self.pool = None

    def __enter__(self) -> RolloutEvaluator:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


@dataclass(frozen=True)
class GaitRun:
    """One gait played open loop on the body: recorded trajectories (``[T]`` / ``[T, k]``)."""

    t_s: np.ndarray  # time after each physics step
    torso_xyz_m: np.ndarray  # [T, 3]
    torso_upright: np.ndarray  # [T] torso z axis on world z
    hip_angles_deg: np.ndarray  # [T, 4] measured hip joint angles
    hip_targets_deg: np.ndarray  # [T, 4] the targets applied during each step
    qpos: np.ndarray  # [T, nq] full joint positions (for rendering)
    score: dict[str, float | bool]


def play(
    params: CPGParams,
    body_variant: Mapping[str, Any] | None = None,
    rollout: RolloutConfig | None = None,
    cpg_config: CPGConfig | None = None,
) -> GaitRun:
    """Play one gait open loop (same start, controls and scoring as the search) and record it."""
    rollout = RolloutConfig(nthread=0) if rollout is None else rollout
    with RolloutEvaluator(body_variant, rollout, cpg_config) as ev:
        ctrl = ev.controls([params])
        st = ev.rollout(ctrl).copy()
        score = {k: v[0].item() for k, v in ev.score(st).items()}
        q0, nq = ev._qpos0, ev.model.nq
        quat = st[0, :, q0 + 3:q0 + 7]
        return GaitRun(
            t_s=st[0, :, 0].copy(),
            torso_xyz_m=st[0, :, q0:q0 + 3].copy(),
            torso_upright=1.0 - 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2),
            hip_angles_deg=np.rad2deg(st[0][:, ev._hip_qpos]),
            hip_targets_deg=np.rad2deg(ctrl[0]),
            qpos=st[0, :, 1:1 + nq].copy(),
            score=score,
        )


def perturbed_starts(n: int, seed: int, body_variant: Mapping[str, Any] | None = None) -> np.ndarray:
    """``n`` full physics states drawn by the ``walk`` task's own episode initialisation.

    (Home pose with hips +-3 deg, knees 0-3 deg above their stops, yaw +-3 deg, feet 0-4 mm
    above the floor; seeded by ``seed``.) For checking that a gait does not depend on the
    exact start the search used.
    """
    import mujoco

    _check_seed(seed)
    env = _body().load("walk", task_kwargs={"random": seed,
                                            "variant": dict(body_variant or {})})
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    ph = env.physics
    out = np.empty((n, mujoco.mj_stateSize(ph.model.ptr, spec)))
    for i in range(n):
        env.reset()
        mujoco.mj_getState(ph.model.ptr, ph.data.ptr, out[i], spec)
    return out


def robustness(
    params: CPGParams,
    starts: np.ndarray,
    body_variant: Mapping[str, Any] | None = None,
    rollout: RolloutConfig | None = None,
    cpg_config: CPGConfig | None = None,
) -> dict[str, np.ndarray]:
    """Scores of one gait played from each of ``starts`` (``[n, nstate]``), one batched call."""
    starts = np.atleast_2d(np.asarray(starts, dtype=float))
    with RolloutEvaluator(body_variant, rollout, cpg_config) as ev:
        ctrl = ev.controls([params] * starts.shape[0])
        return ev.score(ev.rollout(ctrl, initial_state=starts))


# ============================================================================ gait search
@dataclass(frozen=True)
class SearchConfig:
    """One gait search: CMA-ES settings, the body variant, how rollouts are scored."""

    gait: str = "walking"
    seed: int = 1
    generations: int = 60
    popsize: int = 25
    #: CMA-ES's initial mean in the normalised space: a number for every coordinate, or one
    #: per free field of ``gait`` (a tuple; e.g. a known gait's ``to_normalised()``).
    x0: float | tuple[float, ...] = 0.5
    sigma0: float = 0.2
    frequency_hz: float = cpg.DEFAULT_FREQUENCY_HZ
    body_variant: Mapping[str, Any] = field(default_factory=dict)
    rollout: RolloutConfig = RolloutConfig()
    cpg_config: CPGConfig = CPGConfig()

    def __post_init__(self) -> None:
        if self.gait not in cpg.GAITS:
            raise ValueError(f"gait={self.gait!r} is not one of {cpg.GAITS}")
        _check_seed(self.seed)
        if not (isinstance(self.generations, int) and self.generations >= 0):
            raise ValueError(f"generations={self.generations!r} must be an integer >= 0")
        if not (isinstance(self.popsize, int) and self.popsize >= 2):
            raise ValueError(f"popsize={self.popsize!r} must be an integer >= 2")
        CPGParams.midpoint(self.gait).with_frequency(self.frequency_hz)  # validates frequency
        object.__setattr__(self, "body_variant", dict(self.body_variant))
        x0_vector(self.x0, self.dim)  # validates x0
        if np.ndim(self.x0):
            object.__setattr__(self, "x0", tuple(float(v) for v in self.x0))

    @property
    def dim(self) -> int:
        return len(CPGParams.FREE[self.gait])

    def identity(self) -> dict[str, Any]:
        """What a checkpoint must match to be resumed (all but ``generations``)."""
        d = json.loads(json.dumps(dataclasses.asdict(self), sort_keys=True, default=str))
        d.pop("generations")
        return d

    def as_dict(self) -> dict[str, Any]:
        return json.loads(json.dumps(dataclasses.asdict(self), sort_keys=True, default=str))


@dataclass
class SearchResult:
    config: SearchConfig
    cma: CMAResult
    best: CPGParams
    best_evaluation: dict[str, float | bool]
    wall_s: float

    @property
    def log(self) -> pd.DataFrame:
        return self.cma.log


def default_checkpoint(config: SearchConfig) -> Path:
    """``data/results/checkpoints/gaits-<gait>-seed<k>-<hash>.pkl`` (git-ignored)."""
    key = config_hash(config.identity(), VERSION)
    return paths.checkpoints() / f"gaits-{config.gait}-seed{config.seed}-{key}.pkl"


def search_gait(
    config: SearchConfig,
    *,
    checkpoint: str | os.PathLike | None | bool = True,
    progress: bool = True,
    evaluator: RolloutEvaluator | None = None,
) -> SearchResult:
    """Run (or resume) one CMA-ES gait search; ``checkpoint=True`` uses the default path."""
    if checkpoint is True:
        checkpoint = default_checkpoint(config)
    elif checkpoint is False:
        checkpoint = None
    own = evaluator is None
    ev = evaluator or RolloutEvaluator(config.body_variant, config.rollout, config.cpg_config)

    def objective(X: np.ndarray):
        params = [CPGParams.from_normalised(x, config.gait, config.frequency_hz) for x in X]
        scores = ev.evaluate(params)
        return scores["fitness"], {k: v for k, v in scores.items() if k != "fitness"}

    t0 = time.perf_counter()
    try:
        res = run_cmaes(objective, config.dim, seed=config.seed, generations=config.generations,
                        popsize=config.popsize, x0=config.x0, sigma0=config.sigma0,
                        checkpoint=checkpoint, identity=config.identity(), progress=progress,
                        desc=f"{config.gait} seed {config.seed}")
        best = CPGParams.from_normalised(res.best_x, config.gait, config.frequency_hz)
        evaluation = {k: v[0].item() for k, v in ev.evaluate([best]).items()}
    finally:
        if own:
            ev.close()
    return SearchResult(config=config, cma=res, best=best, best_evaluation=evaluation,
                        wall_s=time.perf_counter() - t0)


# ============================================================================ gait files
def versions() -> dict[str, str]:
    from importlib.metadata import version

    import cma
    import mujoco

    return {"numpy": np.__version__, "mujoco": mujoco.__version__, "cma": cma.__version__,
            "python": platform.python_version(), "tigrillo_lib": version("tigrillo_lib"),
            "families": dict(VERSION)}


@dataclass(frozen=True)
class Gait:
    """A found gait: CPG parameters plus where they came from (a ``data/gaits/*.json`` file)."""

    name: str
    params: CPGParams
    fitness_m: float
    seed: int
    body_variant: Mapping[str, Any] = field(default_factory=dict)
    cpg_config: CPGConfig = CPGConfig()
    search: Mapping[str, Any] = field(default_factory=dict)
    evaluation: Mapping[str, Any] = field(default_factory=dict)
    versions: Mapping[str, str] = field(default_factory=dict)

    def targets(self, duration_s: float, *, rate: str = "50hz",
                frequency_hz: float | None = None, clip_to_hip_range: bool = False) -> np.ndarray:
        """This gait's hip targets (degrees) ``[T, 4]``, optionally at another frequency.

        Table 1 allows amplitude + offset up to 200 deg, beyond the hip range (about +-90
        deg); the body clips its servo targets to that range. ``clip_to_hip_range=True``
        returns the clipped targets (what the servos are actually asked for).
        """
        p = self.params if frequency_hz is None else self.params.with_frequency(frequency_hz)
        y = cpg.targets(p, duration_s, rate=rate, config=self.cpg_config)[0]
        if clip_to_hip_range:
            lo, hi = _body().HIP_RANGE_DEG
            y = np.clip(y, lo, hi)
        return y

    def to_json(self) -> dict[str, Any]:
        return {
            "format": GAIT_FILE_FORMAT, "name": self.name, "gait": self.params.gait,
            "params": {k: v for k, v in self.params.as_dict().items() if k != "gait"},
            "fitness_m": float(self.fitness_m), "seed": int(self.seed),
            "body_variant": dict(self.body_variant),
            "cpg_config": dataclasses.asdict(self.cpg_config),
            "search": dict(self.search), "evaluation": dict(self.evaluation),
            "versions": dict(self.versions),
        }


_GAIT_REQUIRED = {"format", "name", "gait", "params", "fitness_m", "seed", "body_variant",
                  "cpg_config", "search", "evaluation", "versions"}
_PARAM_FIELDS = {f.name for f in dataclasses.fields(CPGParams)} - {"gait"}
_CPG_CONFIG_FIELDS = {f.name for f in dataclasses.fields(CPGConfig)}


def gait_from_search(result: SearchResult, name: str | None = None) -> Gait:
    c = result.config
    return Gait(
        name=name or c.gait, params=result.best, fitness_m=result.cma.best_fitness, seed=c.seed,
        body_variant=dict(c.body_variant), cpg_config=c.cpg_config,
        search={k: v for k, v in c.as_dict().items()
                if k not in ("body_variant", "cpg_config", "gait")},
        evaluation={k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                    for k, v in result.best_evaluation.items()},
        versions=versions(),
    )


def save_gait(path: str | os.PathLike, gait: Gait) -> Path:
    """Write ``gait`` as JSON atomically (and check it loads back)."""
    path = paths.resolve(path)
    write_json(path, gait.to_json())
    load_gait(path)
    return path


def save_candidate(result: SearchResult, name: str, folder: str | os.PathLike,
                   **evaluation: Any) -> tuple[Gait, Path]:
    """The best gait of the search ``result`` (:func:`gait_from_search`) named ``name``, its
    evaluation extended by ``evaluation`` (what kind of search it was, where it started),
    written to ``folder/<name>.json`` (:func:`save_gait`); the gait and its path. How a
    search's candidates are kept for the checks that choose among them."""
    if not isinstance(name, str) or not name or "/" in name:
        raise ValueError(f"name = {name!r}; allowed: a non-empty file stem without '/'")
    g = gait_from_search(result, name=name)
    g = dataclasses.replace(g, evaluation={**g.evaluation, **evaluation})
    return g, save_gait(Path(folder) / f"{name}.json", g)


def save_candidates(results: Mapping[str, SearchResult], folder: str | os.PathLike,
                    **evaluation: Any) -> dict[str, tuple[Gait, Path]]:
    """:func:`save_candidate` of each search of ``results`` (name -> search), the same
    ``evaluation`` added to each; name -> (gait, path), in the order of ``results``."""
    return {name: save_candidate(r, name, folder, **evaluation) for name, r in results.items()}


def _exact_keys(where: str, got: Mapping[str, Any], required: set[str],
                allowed: set[str] | None = None) -> None:
    allowed = required if allowed is None else allowed
    missing = sorted(required - set(got))
    unknown = sorted(set(got) - allowed)
    if missing:
        raise ValueError(f"{where}: missing field(s) {missing}")
    if unknown:
        raise ValueError(f"{where}: unknown field(s) {unknown}; allowed: {sorted(allowed)}")


def load_gait(path: str | os.PathLike) -> Gait:
    """Read a gait file; clear ``ValueError``/``FileNotFoundError`` for anything wrong."""
    path = paths.resolve(path)
    if not path.exists():
        raise FileNotFoundError(f"gait file {path} does not exist; it is produced by "
                                "notebooks/02_gait_search.py (data/gaits/walking.json, bounding.json)")
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"gait file {path} is not valid JSON: {e}") from None
    if not isinstance(data, dict):
        raise ValueError(f"gait file {path}: expected a JSON object, got {type(data).__name__}")
    _exact_keys(f"gait file {path}", data, _GAIT_REQUIRED)
    if data["format"] != GAIT_FILE_FORMAT:
        raise ValueError(f"gait file {path}: format={data['format']!r}, expected {GAIT_FILE_FORMAT!r}")
    for key in ("params", "body_variant", "cpg_config", "search", "evaluation", "versions"):
        if not isinstance(data[key], dict):
            raise ValueError(f"gait file {path}: field {key!r} must be an object")
    _exact_keys(f"gait file {path} 'params'", data["params"],
                _PARAM_FIELDS - {"frequency_hz"}, _PARAM_FIELDS)
    _exact_keys(f"gait file {path} 'cpg_config'", data["cpg_config"], set(), _CPG_CONFIG_FIELDS)
    try:
        params = CPGParams(**data["params"], gait=data["gait"])
        cfg = CPGConfig(**data["cpg_config"])
    except (TypeError, ValueError) as e:
        raise ValueError(f"gait file {path}: {e}") from None
    if isinstance(data["seed"], bool) or not isinstance(data["seed"], int):
        raise ValueError(f"gait file {path}: seed={data['seed']!r} must be an integer")
    if not isinstance(data["fitness_m"], int | float):
        raise ValueError(f"gait file {path}: fitness_m={data['fitness_m']!r} must be a number")
    if data["body_variant"]:
        try:
            _body().BodyVariant.from_kwargs(data["body_variant"])
        except ValueError as e:
            raise ValueError(f"gait file {path}: body_variant: {e}") from None
    return Gait(name=str(data["name"]), params=params, fitness_m=float(data["fitness_m"]),
                seed=data["seed"], body_variant=data["body_variant"], cpg_config=cfg,
                search=data["search"], evaluation=data["evaluation"], versions=data["versions"])


def gait_path(name: str) -> Path:
    """``data/gaits/<name>.json``."""
    return paths.GAITS / f"{name}.json"
