"""The closed loop: B Tigrillo bodies and B spiking reservoirs stepping together every 20 ms.

Paper §2.4-2.5, SPEC §4. One loop step ``k`` covers ``[t_k, t_k + 20 ms)`` with
``t_k = k * 20 ms``, as the Neurorobotics Platform's closed-loop engine ran it:

1. The body and the network each advance 20 ms *at the same time*: the body (20 MuJoCo steps
   of 1 ms) with the hip command set at ``t_k``, the network (20 steps of h = 1 ms) with the
   sensor and control DC set at ``t_k``.
2. At ``t_{k+1}`` the knee angles are read and pass the sensor path (normalise, causal
   low-pass, per-leg affine, impulse noise while learning; :mod:`tigrillo_lib.sensors`) to
   become the sensor populations' DC for the next step (beyond the paper, the hip angles
   instead: ``SensorConfig.joint``).
3. The monitor potentials ``x`` (the reservoir state) give the readout ``y = w^T x``. While
   learning, RLS takes the error before its update against the teacher
   ``f = target(t_{k+1}) + N(0, 2 deg^2)`` (:mod:`tigrillo_lib.force`).
4. The motor command ``u = F y + (1 - F) f`` (clipped to the hip range) is set for the next
   step. ``y`` is the readout before the update (``LoopConfig.command_readout =
   "before_update"``, the default), or, as the authors' script mixed it, the readout of the
   weights just updated (``"after_update"``, SPEC §3b); that ``y`` is also the one recorded
   and checked for divergence.

So a command reaches the body one loop step after the sensors it was computed from, as on
the NRP. Disturbances (:class:`Push`, :class:`Lift`, :class:`Flip`, :class:`HoldLegs`) act on
the bodies during their time window. Everything is recorded in a tidy :class:`Trace`
(one row per learner and loop step).

The batch: learner ``b`` has its own body, reservoir (seed ``seeds[b]``), readout, sensor
noise and teacher noise, all derived from ``seeds[b]`` alone, so a learner's run does not
depend on the batch it is in. The bodies are mutable MuJoCo state owned by the
:class:`ClosedLoop`; everything else is explicit in :class:`LoopState`.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import mujoco as mj
import numpy as np
import pandas as pd
import torch
from dm_control.rl import control as rl_control

from tigrillo_lib import sensors, snn
from tigrillo_lib.infra.cache import family
from tigrillo_lib.infra.io import atomic_path

from . import counter_noise, force
from .body import tigrillo as body
from .force import MixingSchedule, RLSConfig, RLSState
from .sensors import LowPass, SensorConfig, SensorPath, SensorState
from .snn.reservoir import Reservoir, ReservoirConfig, ReservoirState

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("loop", 1, body.VERSION, snn.VERSION, force.VERSION, sensors.VERSION, counter_noise.VERSION)

LEGS = body.LEGS
LOOP_DT_S = body.CONTROL_TIMESTEP_S
_SUBSTEPS = int(round(LOOP_DT_S / body.PHYSICS_TIMESTEP_S))
_HIP_LO_DEG, _HIP_HI_DEG = body.HIP_RANGE_DEG


# ---------------------------------------------------------------------------------------------
# Disturbances: first-class events with a time window (seconds from the start of the run).


def _check_window(kind: str, start_s: float, duration_s: float) -> None:
    for name, v, lo in (("start_s", start_s, 0.0), ("duration_s", duration_s, 1e-9)):
        if not (isinstance(v, int | float) and math.isfinite(v) and v >= lo):
            raise ValueError(f"{kind}.{name} = {v!r}; allowed: a finite number >= {lo:g} s")


@dataclass(frozen=True)
class Push:
    """A force on the torso (world frame, N) for ``duration_s``: someone pushes the robot."""

    start_s: float
    duration_s: float = 0.2
    force_N: tuple[float, float, float] = (0.0, 20.0, 0.0)

    def __post_init__(self):
        _check_window("Push", self.start_s, self.duration_s)
        f = np.asarray(self.force_N, dtype=float)
        if f.shape != (3,) or not np.isfinite(f).all() or np.abs(f).max() > 500:
            raise ValueError(f"Push.force_N = {self.force_N!r}; allowed: 3 finite values, |F| <= 500 N")


@dataclass(frozen=True)
class Lift:
    """The torso lifted by ``height_m`` and held still in the air; the legs move freely."""

    start_s: float
    duration_s: float = 2.0
    height_m: float = 0.10

    def __post_init__(self):
        _check_window("Lift", self.start_s, self.duration_s)
        if not (math.isfinite(self.height_m) and 0.0 <= self.height_m <= 2.0):
            raise ValueError(f"Lift.height_m = {self.height_m!r}; allowed: [0, 2] m")


@dataclass(frozen=True)
class Flip:
    """Turned onto its back for ``duration_s``, then set back upright where it lies."""

    start_s: float
    duration_s: float = 3.0

    def __post_init__(self):
        _check_window("Flip", self.start_s, self.duration_s)


@dataclass(frozen=True)
class HoldLegs:
    """The hips of ``legs`` held where they are (by hand) for ``duration_s``."""

    start_s: float
    duration_s: float = 2.0
    legs: tuple[str, ...] = LEGS

    def __post_init__(self):
        _check_window("HoldLegs", self.start_s, self.duration_s)
        bad = [leg for leg in self.legs if leg not in LEGS]
        if bad or not self.legs:
            raise ValueError(f"HoldLegs.legs = {self.legs!r}; allowed: a non-empty subset of {LEGS}")


Disturbance = Push | Lift | Flip | HoldLegs
DISTURBANCES = {cls.__name__.lower(): cls for cls in (Push, Lift, Flip, HoldLegs)}


def disturbance_name(d: Disturbance) -> str:
    return type(d).__name__.lower()


def check_within_run(disturbances: Sequence[Disturbance], n_steps: int) -> None:
    """Every disturbance must end within a run of ``n_steps`` loop steps (times from its start).

    One that ran past the end would leave the bodies disturbed for whatever runs next: a
    push's force still applied, a flipped body never set back."""
    end_s = n_steps * LOOP_DT_S
    for d in disturbances:
        stop_s = d.start_s + d.duration_s
        if stop_s > end_s + 1e-9:
            raise ValueError(f"{disturbance_name(d)} start_s + duration_s = {stop_s:g} s; "
                             f"allowed: within the run, at most {end_s:g} s ({n_steps} steps)")


def disturbance_from_dict(spec: Mapping[str, Any]) -> Disturbance:
    """``{"kind": "push", "start_s": 5, ...}`` -> a disturbance (for JSON configs)."""
    spec = dict(spec)
    kind = spec.pop("kind", None)
    if kind not in DISTURBANCES:
        raise ValueError(f"disturbance kind = {kind!r}; allowed: {sorted(DISTURBANCES)}")
    cls = DISTURBANCES[kind]
    allowed = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(spec) - allowed)
    if unknown:
        raise ValueError(f"{cls.__name__}: unknown field(s) {unknown}; allowed: {sorted(allowed)}")
    for k in ("force_N", "legs"):
        if k in spec:
            spec[k] = tuple(spec[k])
    return cls(**spec)


def disturbance_to_dict(d: Disturbance) -> dict[str, Any]:
    return {"kind": disturbance_name(d), **dataclasses.asdict(d)}


# ---------------------------------------------------------------------------------------------
# Configuration and state.

#: ``LoopConfig.command_readout``: the readout before this step's RLS update (the default) or
#: after it (the authors' script).
COMMAND_READOUTS = ("before_update", "after_update")


@dataclass(frozen=True)
class LoopConfig:
    """Everything of one closed loop except the seeds (one source of truth per number)."""

    reservoir: ReservoirConfig = ReservoirConfig()
    rls: RLSConfig = RLSConfig()
    sensors: SensorConfig = SensorConfig()
    #: Body variant fields (``tigrillo_lib.body.BodyVariant``); empty = the SPEC model.
    body_variant: Mapping[str, Any] = field(default_factory=dict)
    #: Teacher f = target + N(0, teacher_noise_var_deg2) while learning (SPEC §4,
    #: :func:`force.teacher`): the one setting of the teacher's noise the loop reads.
    teacher_noise_var_deg2: float = force.TEACHER_NOISE_VAR_DEG2
    #: A readout NaN while learning, or NaN or beyond this (degrees) once it drives the body
    #: (F > 0), stops the run as diverged.
    max_abs_readout_deg: float = 360.0
    #: A causal Butterworth low-pass (this cutoff, Hz; order ``monitor_filter_order``) on the
    #: monitor state before the readout and RLS, learned through; None: none (the paper).
    #: A deviation: the monitors' V carries spike-driven noise above a few Hz that the readout
    #: passes to the hips (the paper relied on the servos' low-pass); see notebook 05.
    monitor_filter_hz: float | None = None
    monitor_filter_order: int = 3
    #: The readout the motor command mixes, records and checks for divergence while learning:
    #: ``"before_update"`` (``w^T x`` before this step's RLS update, whose error it is) or
    #: ``"after_update"`` (``w^T x`` with the weights just updated: the authors' script,
    #: SPEC §3b). The same either way while RLS is off.
    command_readout: str = "before_update"

    def __post_init__(self):
        if self.reservoir.n_sensors != 4:
            raise ValueError(f"LoopConfig.reservoir.n_sensors = {self.reservoir.n_sensors}; "
                             "allowed: 4 (one per leg)")
        body.BodyVariant.from_kwargs(dict(self.body_variant))  # validates fields and ranges
        force.check_teacher_noise_var("LoopConfig.teacher_noise_var_deg2",
                                      self.teacher_noise_var_deg2)
        f = self.monitor_filter_hz
        if f is not None and not (isinstance(f, int | float) and 0 < f < 0.5 / LOOP_DT_S):
            raise ValueError(f"LoopConfig.monitor_filter_hz = {f!r}; allowed: None or a number in "
                             f"(0, {0.5 / LOOP_DT_S:g}) Hz (below the loop's Nyquist frequency)")
        o = self.monitor_filter_order
        if not (isinstance(o, int) and 1 <= o <= 8):
            raise ValueError(f"LoopConfig.monitor_filter_order = {o!r}; allowed: an integer in [1, 8]")
        if not (math.isfinite(self.max_abs_readout_deg) and self.max_abs_readout_deg > 0):
            raise ValueError(f"LoopConfig.max_abs_readout_deg = {self.max_abs_readout_deg!r}; "
                             "allowed: a finite number > 0")
        if self.command_readout not in COMMAND_READOUTS:
            raise ValueError(f"LoopConfig.command_readout = {self.command_readout!r}; allowed: "
                             + ", ".join(map(repr, COMMAND_READOUTS)))

    def as_dict(self) -> dict[str, Any]:
        """Plain JSON-able values; infinities (the monitors' threshold) as "inf" strings."""
        return _json_safe(dataclasses.asdict(self))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> LoopConfig:
        """Inverse of :meth:`as_dict` (JSON round trip; tuples come back from lists)."""
        from .snn.lif import LIFParams

        d = _from_json_safe(dict(d))
        unknown = sorted(set(d) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise ValueError(f"loop config fields {unknown} are not LoopConfig fields; allowed: "
                             f"{[f.name for f in dataclasses.fields(cls)]}")
        res = dict(d.get("reservoir", {}))
        for k in ("neuron", "monitor"):
            if k in res:
                res[k] = LIFParams(**res[k])
        if isinstance(res.get("inter_delay_ms"), list):
            res["inter_delay_ms"] = tuple(res["inter_delay_ms"])
        sens = dict(d.get("sensors", {}))
        if "impulse_half_width" in sens:  # saved before the impulse's bounds were fields
            w = sens.pop("impulse_half_width")
            sens.setdefault("impulse_low", -w)
            sens.setdefault("impulse_high", w)
        nested = {"reservoir": ReservoirConfig(**res), "rls": RLSConfig(**d.get("rls", {})),
                  "sensors": SensorConfig(**sens),
                  "body_variant": dict(d.get("body_variant", {}))}
        # every other field as saved (a field missing from an older file keeps its default)
        return cls(**{**{k: v for k, v in d.items() if k not in nested}, **nested})


def _json_safe(obj):
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float) and math.isinf(obj):
        return "inf" if obj > 0 else "-inf"
    return obj


def _from_json_safe(obj):
    if isinstance(obj, dict):
        return {k: _from_json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_from_json_safe(v) for v in obj]
    if obj in ("inf", "-inf"):
        return float(obj)
    return obj


class LoopState(NamedTuple):
    """The explicit state between loop steps (the bodies live in :class:`ClosedLoop`)."""

    net: ReservoirState
    sensors: SensorState
    rls: RLSState
    sensor_values: torch.Tensor  # [B, 4] DC values set at t_k
    command_deg: np.ndarray  # [B, 4] hip command set at t_k
    step: int  # loop steps done since reset
    #: the monitor low-pass's state [B, P, order] (None: no filter, or before its first sample)
    monitor_filter: torch.Tensor | None = None


class Timing(NamedTuple):
    """Where a run's wall time went; the first four fields sum to the wall time.

    With the network on its worker thread (``ClosedLoop.overlap``), ``network_s`` is the time
    the main thread *waited* for it, i.e. the network time not hidden behind the bodies and
    the learning, and ``network_busy_s`` is the worker's own time in ``Reservoir.run``. Without
    overlap the two are equal.
    """

    network_s: float
    physics_s: float
    learning_s: float
    other_s: float
    steps: int
    network_busy_s: float = 0.0

    def as_dict(self, prefix: str) -> dict[str, float]:
        """``{prefix}_wall_s`` (the four parts summed) and every field as ``{prefix}_{field}``."""
        return {f"{prefix}_wall_s": sum(self[:4]),
                **{f"{prefix}_{k}": v for k, v in self._asdict().items()}}


@dataclass
class Trace:
    """A closed-loop run: ``frame`` (tidy: one row per learner and loop step) and its outcome.

    ``status`` is "ok", "diverged" (readout NaN or beyond the bound) or "physics_error";
    ``stopped_at_s`` and ``reason`` say when and why a run stopped early. ``diverged_at_s``:
    learner index -> the time its readout diverged, for learners masked out of a run that went
    on without them (``ClosedLoop.run(..., on_divergence="mask")``; their readout columns are
    NaN from then on). A run whose status is "diverged" stopped: every learner left in it
    diverged at ``stopped_at_s``.
    """

    frame: pd.DataFrame
    status: str = "ok"
    stopped_at_s: float | None = None
    reason: str | None = None
    timing: Timing | None = None
    diverged_at_s: dict[int, float] = field(default_factory=dict)

    def learner_status(self, b: int) -> str:
        """Learner ``b``'s outcome: "diverged" if it was masked out, else the run's status."""
        return "diverged" if b in self.diverged_at_s else self.status

    def learner(self, b: int) -> pd.DataFrame:
        return self.frame[self.frame["learner"] == b].reset_index(drop=True)

    def leg_array(self, prefix: str, b: int = 0) -> np.ndarray:
        """``[T, 4]`` of ``<prefix>_<leg>`` columns (e.g. ``readout``) for learner ``b``."""
        return self.learner(b)[[f"{prefix}_{leg}" for leg in LEGS]].to_numpy()

    def save(self, path: str | Path) -> Path:
        """Write the frame as compressed CSV (atomic) with the outcome in a JSON beside it."""
        from tigrillo_lib.infra.io import write_json

        path = Path(path)
        with atomic_path(path) as tmp:
            self.frame.to_csv(tmp, index=False, compression="gzip")
        write_json(path.with_suffix(".json"), {
            "status": self.status, "stopped_at_s": self.stopped_at_s, "reason": self.reason,
            "diverged_at_s": {str(b): t for b, t in self.diverged_at_s.items()},
            "timing": self.timing._asdict() if self.timing else None})
        return path


def _derived_seeds(seeds: Sequence[int]) -> list[int]:
    seeds = [int(s) for s in seeds]
    if not seeds or any(s < 0 for s in seeds):
        raise ValueError(f"seeds = {seeds!r}; allowed: a non-empty list of integers >= 0")
    return seeds


# ---------------------------------------------------------------------------------------------
# The loop.


class ClosedLoop:
    """B bodies, B reservoirs and B RLS readouts (one per seed), stepped every 20 ms.

    ``overlap`` (default True): the network's 20 ms window runs on a worker thread while the
    main thread steps the bodies and does the learning, as the NRP advanced brain and world
    in parallel. The C++ kernel releases the GIL, so the two really run at the same time. The
    network window of step k+1 needs only the network state after step k and the sensor
    values at t_{k+1}, so it starts as soon as those are known, before RLS of step k (after it
    with ``command_readout = "after_update"``: whether the step completes is then known only
    from the updated readout); RLS,
    the command and the bodies of step k+1 never read what it writes. The order of every
    computation within each side is unchanged, so the results are bit for bit those of the
    sequential order (``overlap=False``; ``tests/test_loop.py`` compares them).

    ``n_parts``: how many parts each network's neurons are split into across the kernel's
    threads (``Reservoir.build``; it never changes a result). The defaults (``None``) choose
    by the batch, as measured with ``python -m tigrillo_lib.bench loop`` on 2 cores: one
    network (B = 1) is split across ``torch.get_num_threads()`` threads and runs with the
    bodies in turn (``overlap`` off: a split network wants both cores, and a third busy
    thread would stall its per-step barrier; the code's network learned 1.6x faster so, the
    paper's 1.6x); a batch takes whole networks per thread (1 part) with ``overlap`` on.
    """

    def __init__(self, config: LoopConfig = LoopConfig(), seeds: Sequence[int] = (0,), *,
                 overlap: bool | None = None, n_parts: int | None = None):
        if not isinstance(config, LoopConfig):
            raise ValueError(f"config must be a LoopConfig, got {type(config).__name__}")
        if overlap is not None and not isinstance(overlap, bool):
            raise ValueError(f"overlap = {overlap!r}; allowed: True, False or None (by the batch)")
        if n_parts is not None and not (isinstance(n_parts, int) and not isinstance(n_parts, bool)
                                        and n_parts >= 1):
            raise ValueError(f"n_parts = {n_parts!r}; allowed: an integer >= 1 or None (by the batch)")
        self.seeds = _derived_seeds(seeds)
        self.batch = B = len(self.seeds)
        if n_parts is None:
            n_parts = max(1, torch.get_num_threads()) if B == 1 else 1
        self.n_parts = n_parts
        self.config = config
        self.overlap = (n_parts == 1) if overlap is None else overlap
        self._pool: concurrent.futures.ThreadPoolExecutor | None = None
        self._pool_pid = -1
        self.net = Reservoir.build(config.reservoir, self.seeds, n_parts=n_parts)
        self.sensor_path = SensorPath(config.sensors)
        self.monitor_filter = (None if config.monitor_filter_hz is None else
                               LowPass(config.monitor_filter_order, config.monitor_filter_hz,
                                       1.0 / LOOP_DT_S))
        self.physics = [body.physics_from_variant(dict(config.body_variant)) for _ in range(B)]
        p0 = self.physics[0]
        self._torso = int(p0.model.name2id(body.TORSO, "body"))
        root = int(p0.model.name2id("root", "joint"))
        self._root_q = int(p0.model.jnt_qposadr[root])
        self._root_v = int(p0.model.jnt_dofadr[root])
        self._hip_q = np.asarray(p0.named.model.jnt_qposadr[list(body.HIP_JOINTS)], dtype=int)
        self._hip_v = np.asarray(p0.named.model.jnt_dofadr[list(body.HIP_JOINTS)], dtype=int)
        # where the trace's hip and torso columns sit in sensordata (as the body's accessors
        # hip_angles_deg, torso_position, torso_velocity, torso_upright read them)
        sadr = p0.named.model.sensor_adr
        self.recorder_addresses = {
            "hip": np.asarray(sadr[list(body.HIP_JOINTS)], dtype=int),
            "torso_pos": int(sadr["torso_pos"]), "torso_vel": int(sadr["torso_vel"]),
            "torso_id": self._torso}
        self._teacher_keys = counter_noise.learner_keys(self.seeds, "teacher")
        self.n_inputs = config.reservoir.n_populations
        self.n_control = config.reservoir.n_control

    # -- the network's worker thread -------------------------------------------------------
    def _worker(self) -> concurrent.futures.ThreadPoolExecutor:
        """One persistent worker thread for the loop's lifetime (made again after a fork)."""
        if self._pool is None or self._pool_pid != os.getpid():
            self._pool = concurrent.futures.ThreadPoolExecutor(
                max_workers=1, thread_name_prefix="closed-loop-network")
            self._pool_pid = os.getpid()
        return self._pool

    def close(self) -> None:
        """Stop the network's worker thread (a later run starts a new one)."""
        if self._pool is not None and self._pool_pid == os.getpid():
            self._pool.shutdown(wait=True)
        self._pool = None

    def __del__(self):
        pool = getattr(self, "_pool", None)
        if pool is not None and getattr(self, "_pool_pid", -1) == os.getpid():
            pool.shutdown(wait=False)

    def _net_window(self, state, sensor_values, control_values, n_threads):
        tic = time.perf_counter()
        new, x = self.net.run(state, sensor_values, control_values, _SUBSTEPS, inplace=True,
                              threads=n_threads)
        return new, x, time.perf_counter() - tic

    def _sensed(self, knees: np.ndarray) -> np.ndarray:
        """The angles ``[B, 4]`` the sensor path takes (``SensorConfig.joint``): the knees
        (read by the caller, which records them), or the hips as knee-equivalent angles."""
        if self.config.sensors.joint == "knee":
            return knees
        hips = np.stack([ph.hip_angles_deg() for ph in self.physics])
        return self.sensor_path.knee_equivalent(hips)

    # -- state ---------------------------------------------------------------------------
    def reset(self, w: torch.Tensor | None = None) -> LoopState:
        """Bodies at the home pose, fresh networks and sensor filters, RLS at ``P = I/alpha``.

        ``w`` ([B, N, 4]) replaces the initial readout weights (a trained controller).
        """
        for ph in self.physics:
            ph.reset()
        knees = np.stack([ph.knee_angles_deg() for ph in self.physics])
        sensed = torch.as_tensor(self._sensed(knees))
        sens = self.sensor_path.init_state(self.batch, self.seeds, knee_deg=sensed)
        sens, values = self.sensor_path.step(sens, sensed, learning=False)
        sens = sens._replace(step=0)
        rls = force.init_rls(self.config.rls, self.n_inputs, 4, self.seeds)
        if w is not None:
            w = torch.as_tensor(w, dtype=rls.w.dtype)
            if tuple(w.shape) != tuple(rls.w.shape):
                raise ValueError(f"readout weights have shape {tuple(w.shape)}; this loop needs "
                                 f"{tuple(rls.w.shape)} (learners, populations, legs)")
            rls = RLSState(w=w.clone(), P=rls.P)
        hips = np.stack([ph.hip_angles_deg() for ph in self.physics])
        return LoopState(self.net.initial_state(), sens, rls, values, hips, 0)

    def snapshot(self, state: LoopState) -> tuple[LoopState, list[tuple]]:
        """A copy of ``state`` and of every body, to branch several tests from one point.

        A body's copy includes the constraint solver's warm start (``qacc_warmstart``), so a
        run from the restored snapshot is, to the bit, the run that would have gone on."""
        rls = RLSState(state.rls.w.clone(), state.rls.P.clone())
        bodies = [(ph.get_state().copy(), float(ph.data.time), ph.data.ctrl.copy(),
                   ph.data.qacc_warmstart.copy()) for ph in self.physics]
        mf = None if state.monitor_filter is None else state.monitor_filter.clone()
        return state._replace(rls=rls, command_deg=state.command_deg.copy(), monitor_filter=mf), bodies

    def restore(self, snap: tuple[LoopState, list[tuple]]) -> LoopState:
        """Set the bodies back to a :meth:`snapshot` and return (a copy of) its loop state."""
        state, bodies = snap
        for ph, (qstate, t, ctrl, warmstart) in zip(self.physics, bodies, strict=True):
            with ph.reset_context():
                ph.set_state(qstate)
                ph.data.time = t
                ph.data.ctrl[:] = ctrl
            # after the block: the reset zeroes the warm start and its forward pass needs none
            ph.data.qacc_warmstart[:] = warmstart
            ph.data.xfrc_applied[:] = 0.0
        rls = RLSState(state.rls.w.clone(), state.rls.P.clone())
        return state._replace(rls=rls, command_deg=state.command_deg.copy())

    # -- bodies ----------------------------------------------------------------------------
    def _set_free(self, ph, pos=None, quat=None) -> None:
        q = ph.data.qpos
        if pos is not None:
            q[self._root_q: self._root_q + 3] = pos
        if quat is not None:
            q[self._root_q + 3: self._root_q + 7] = quat
        ph.data.qvel[self._root_v: self._root_v + 6] = 0.0
        mj.mj_forward(ph.model.ptr, ph.data.ptr)

    def _begin(self, d: Disturbance, ph, memo: dict) -> None:
        q = ph.data.qpos
        if isinstance(d, Lift):
            memo["pos"] = q[self._root_q: self._root_q + 3].copy() + (0.0, 0.0, d.height_m)
            memo["quat"] = q[self._root_q + 3: self._root_q + 7].copy()
        elif isinstance(d, Flip):
            quat = q[self._root_q + 3: self._root_q + 7].copy()
            yaw = 2.0 * math.atan2(quat[3], quat[0])  # heading, for setting it back
            memo["upright"] = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
            flipped = np.empty(4)
            mj.mju_mulQuat(flipped, memo["upright"], np.array([0.0, 1.0, 0.0, 0.0]))  # 180° about x
            pos = q[self._root_q: self._root_q + 3].copy()
            pos[2] = 0.06  # on its back, just above the floor
            self._set_free(ph, pos, flipped)
        elif isinstance(d, HoldLegs):
            idx = [LEGS.index(leg) for leg in d.legs]
            memo["hip_idx"] = np.asarray(idx)
            memo["hip_q"] = q[self._hip_q[idx]].copy()

    def _end(self, d: Disturbance, ph, memo: dict) -> None:
        if isinstance(d, Flip):
            pos = ph.data.qpos[self._root_q: self._root_q + 3].copy()
            pos[2] = float(ph.named.model.body_pos[body.TORSO][2]) + 0.01
            self._set_free(ph, pos, memo["upright"])
        elif isinstance(d, Push):
            ph.data.xfrc_applied[self._torso, :3] = 0.0

    def _step_body(self, ph, active: list[tuple[Disturbance, dict]]) -> None:
        m, dt = ph.model.ptr, ph.data.ptr
        clamps = [(d, memo) for d, memo in active if isinstance(d, Lift | HoldLegs)]
        for d, _ in active:
            if isinstance(d, Push):
                ph.data.xfrc_applied[self._torso, :3] = d.force_N
        if not clamps:
            mj.mj_step(m, dt, nstep=_SUBSTEPS)
            return
        for _ in range(_SUBSTEPS):
            for d, memo in clamps:
                if isinstance(d, Lift):
                    self._set_free(ph, memo["pos"], memo["quat"])
                else:
                    adr = self._hip_q[memo["hip_idx"]]
                    ph.data.qpos[adr] = memo["hip_q"]
                    ph.data.qvel[self._hip_v[memo["hip_idx"]]] = 0.0
                    ph.data.ctrl[memo["hip_idx"]] = memo["hip_q"]
            mj.mj_step(m, dt)

    # -- the run ---------------------------------------------------------------------------
    def run(
        self,
        state: LoopState,
        targets_deg: np.ndarray,
        mixing: np.ndarray,
        learning: np.ndarray,
        *,
        control: np.ndarray | None = None,
        disturbances: Sequence[Disturbance] = (),
        sensors_cut: bool = False,
        phase_names: Sequence[str] | None = None,
        progress: bool | str = False,
        on_divergence: str = "stop",
        on_step: Callable[[ClosedLoop, int, str], None] | None = None,
    ) -> tuple[LoopState, Trace]:
        """Run ``T = len(mixing)`` loop steps from ``state``; returns the new state and a trace.

        targets_deg: ``[T + 1, 4]`` or ``[B, T + 1, 4]`` hip targets at 50 Hz, sample ``j`` at
            ``t_j = (state.step + j) * 20 ms``: the teacher of step k is ``targets[k + 1]``.
        mixing: ``[T]`` F of each step (0 = teacher only, 1 = readout only).
        learning: ``[T]`` bool, RLS on or off in each step.
        control: ``[T, C]`` or ``[B, T, C]`` control-input values held during each step.
        disturbances: events, their times in seconds from this run's start.
        sensors_cut: hold the sensor populations' DC at 0 (the body feedback cut).
        phase_names: ``[T]`` labels for the trace (default from ``mixing``/``learning``).
        progress: a tqdm bar (True, or its description).
        on_divergence: a learner's readout NaN, or beyond ``max_abs_readout_deg`` once it drives
            the body: ``"stop"`` (default) stops the whole run there, status "diverged";
            ``"mask"`` records the time (``Trace.diverged_at_s``) and goes on without it: its
            hips hold their last command, its readout is recorded as NaN, and the run stops
            only once every learner has diverged. The other learners' numbers are the same
            either way (the learners of a batch share no arithmetic).
        on_step: called as ``on_step(loop, n, label)`` at the end of every completed step,
            bodies after the step: ``n`` the loop steps done since reset, ``label`` the
            disturbances acting in that step (as the trace's ``disturbance``). For readers
            (say, rendering a video): it must not change the bodies.

        The steps (module doc) are :meth:`_step`'s; :meth:`_prepare_run` checks the inputs and
        :meth:`_finish_run` makes the trace.
        """
        if on_step is not None and not callable(on_step):
            raise ValueError(f"on_step = {on_step!r}; allowed: None or a callable "
                             "(loop, steps done, label)")
        r = self._prepare_run(state, targets_deg, mixing, learning, control, disturbances,
                              sensors_cut, progress, on_divergence)
        r.on_step = on_step
        n_done = self._run_steps(r)
        return self._finish_run(r, n_done, phase_names)

    def _prepare_run(self, state, targets_deg, mixing, learning, control, disturbances,
                     sensors_cut, progress, on_divergence) -> _Run:
        """Check :meth:`run`'s inputs and set up its arrays, noise streams and recorder."""
        if on_divergence not in ("stop", "mask"):
            raise ValueError(f"on_divergence = {on_divergence!r}; allowed: 'stop', 'mask'")
        B = self.batch
        mixing = np.asarray(mixing, dtype=np.float64)
        learning = np.asarray(learning, dtype=bool)
        T = len(mixing)
        if mixing.ndim != 1 or learning.shape != (T,):
            raise ValueError(f"mixing and learning must both have shape [T]; got "
                             f"{mixing.shape} and {learning.shape}")
        if T and (np.nanmin(mixing) < 0 or np.nanmax(mixing) > 1 or not np.isfinite(mixing).all()):
            raise ValueError("mixing (F) must lie in [0, 1]")
        tgt = np.asarray(targets_deg, dtype=np.float64)
        if tgt.ndim == 2:
            tgt = np.broadcast_to(tgt, (B, *tgt.shape))
        if tgt.shape != (B, T + 1, 4) or not np.isfinite(tgt).all():
            raise ValueError(f"targets_deg must be finite with shape [T+1={T + 1}, 4] or "
                             f"[B={B}, T+1, 4]; got {np.shape(targets_deg)}")
        C = self.n_control
        if control is None:
            if C:
                raise ValueError(f"this reservoir has n_control = {C}: control [T, {C}] is needed")
            ctrl = None
        else:
            ctrl = np.asarray(control, dtype=np.float64)
            if ctrl.ndim == 2:
                ctrl = np.ascontiguousarray(np.broadcast_to(ctrl, (B, *ctrl.shape)))  # writable
            if ctrl.shape != (B, T, C) or not np.isfinite(ctrl).all():
                raise ValueError(f"control must be finite with shape [T={T}, C={C}] or "
                                 f"[B={B}, T, C]; got {np.shape(control)}")
        disturbances = tuple(disturbances)
        for d in disturbances:
            if not isinstance(d, Disturbance):
                raise ValueError(f"disturbance {d!r} is not one of {sorted(DISTURBANCES)}")
        check_within_run(disturbances, T)

        r = _Run()
        r.T, r.tgt, r.ctrl, r.mixing, r.learning = T, tgt, ctrl, mixing, learning
        r.disturbances, r.sensors_cut = disturbances, sensors_cut
        r.mask = on_divergence == "mask"
        r.teacher_var = self.config.teacher_noise_var_deg2
        r.after_update = self.config.command_readout == "after_update"
        r.rec = _Recorder(B, T, C, self.physics[0].model.nsensordata, self.recorder_addresses)
        r.t_begin = time.perf_counter()
        r.alive = np.ones(B, dtype=bool)  # learners not masked out (mask mode)
        r.memos = {i: [{} for _ in range(B)] for i in range(len(disturbances))}
        r.zeros = torch.zeros(B, 4, dtype=torch.float64)
        if progress:
            from tqdm.auto import tqdm

            r.bar = tqdm(total=T, desc=progress if isinstance(progress, str) else "closed loop",
                         unit="step", mininterval=1.0, leave=False)
        net_state = state.net
        # the network windows advance the network state in place: one copy per run keeps the
        # caller's state (a snapshot, say) as it was
        r.net_state = net_state._replace(
            neurons=type(net_state.neurons)(*(t.clone() for t in net_state.neurons)),
            raster=net_state.raster.clone(), noise_pA=net_state.noise_pA.clone())
        r.sens, r.rls = state.sensors, state.rls
        r.values, r.command = state.sensor_values, state.command_deg
        r.mf_z = state.monitor_filter
        r.k0 = state.step
        r.overlap = self.overlap and T > 0
        r.pool = self._worker() if r.overlap else None
        # the kernel's team: the caller's torch threads. The loop's own torch math (RLS,
        # readout, sensors) runs on one thread: a reduction split over threads sums in another
        # order, so the numbers would depend on the thread count (they do not now), and at
        # these sizes one thread is as fast.
        r.n_threads = torch.get_num_threads()
        return r

    def _net_inputs(self, r: _Run, j: int) -> tuple:
        """The network window of step ``j``'s inputs besides its state: the sensor DC set at
        ``t_j`` (zeros with the sensors cut), the control values, the kernel's threads."""
        return (r.zeros if r.sensors_cut else r.values,
                None if r.ctrl is None else r.ctrl[:, j], r.n_threads)

    def _start_network(self, r: _Run, j: int) -> None:
        """Overlap: start the network window of step ``j`` on the worker thread."""
        r.pending = r.pool.submit(self._net_window, r.net_state, *self._net_inputs(r, j))

    def _await_network(self, r: _Run) -> None:
        """Overlap: wait for the pending network window (its time is busy time)."""
        r.net_state, r.x, busy = r.pending.result()
        r.pending = None
        r.busy_s += busy

    def _run_steps(self, r: _Run) -> int:
        """Every step of the run, in order, until the end or a stop; the steps done."""
        # overlap: `pending` is the network window of step k, started before the step's bodies
        # (for k > 0 at the end of the previous step's sensor path)
        if r.overlap:
            self._start_network(r, 0)
        # the noise of many steps drawn at once (the same numbers as step by step)
        r.teacher_u = counter_noise.StepUniforms(self._teacher_keys, 8)
        r.sensor_u = counter_noise.StepUniforms(r.sens.keys.numpy(), SensorPath.DRAWS_PER_STEP)
        k = 0
        torch.set_num_threads(1)
        try:
            for k in range(r.T):
                if not self._step(r, k):
                    break
            else:
                k = r.T
        finally:
            if r.pending is not None:  # a window started for a step that will not run
                concurrent.futures.wait([r.pending])
            torch.set_num_threads(r.n_threads)
        if r.bar is not None:
            r.bar.close()
        return k if r.status != "ok" else r.T

    def _step(self, r: _Run, k: int) -> bool:
        """Loop step ``k`` (module doc: 1-4) and its record; False if the run stops here."""
        t0 = k * LOOP_DT_S  # time since this run's start
        active_idx, label = self._active(r, t0)
        # 1. body and network advance 20 ms together
        if not r.overlap:
            r.net_state, r.x, busy = self._net_window(r.net_state, *self._net_inputs(r, k))
            r.busy_s += busy
            r.net_s += busy
        if not self._advance_bodies(r, k, t0, active_idx):
            return False
        tic = time.perf_counter()
        if r.overlap:  # wait for the network window of this step
            self._await_network(r)
            toc = time.perf_counter()
            r.net_s += toc - tic
            tic = toc
        # 2. sensors at t_{k+1}
        learn_k = bool(r.learning[k])
        knees = self._sense(r, learn_k)
        # 3. readout, teacher, RLS
        target = r.tgt[:, k + 1]
        teacher = self._teacher(r, k, target, learn_k)
        x = self._filtered_monitors(r, r.x)
        y = force.readout(r.rls.w, x)  # before the update (RLS's own y_before)
        y_np = y.numpy()
        F = r.mixing[k]
        if r.after_update and learn_k:  # the command mixes the readout of the updated weights
            r.rls, _, _ = force.rls_step(r.rls, x, torch.from_numpy(teacher), True,
                                         inplace=True, y_before=y)
            y_np = force.readout(r.rls.w, x).numpy()
        diverged, over, bound = self._divergence(r, k, y_np, F, learn_k)
        if r.overlap and k + 1 < r.T and not diverged:
            # the next network window needs nothing more; it advances the network
            # state in place, so it starts only once this step is sure to complete
            self._start_network(r, k + 1)
        if learn_k and not r.after_update:
            r.rls, _, _ = force.rls_step(r.rls, x, torch.from_numpy(teacher), True,
                                         inplace=True, y_before=y)
        if diverged:
            self._stop_diverged(r, k, over, bound)
            return False
        # 4. the command for the next step
        y_np = self._command(r, F, y_np, teacher)
        r.learn_s += time.perf_counter() - tic
        self._record(r, k, target, y_np, knees, F, learn_k, label)
        return True

    def _active(self, r: _Run, t0: float) -> tuple[list[int], str]:
        """The disturbances acting in the step from ``t0`` (indices) and the trace's label."""
        d = r.disturbances
        active_idx = [i for i, e in enumerate(d)
                      if e.start_s - 1e-9 <= t0 < e.start_s + e.duration_s - 1e-9]
        label = ",".join(disturbance_name(d[i]) for i in active_idx) if active_idx else ""
        return active_idx, label

    def _advance_bodies(self, r: _Run, k: int, t0: float, active_idx: list[int]) -> bool:
        """Every body 20 ms on with its command, the active disturbances begun on it before and
        those ending in this step ended after; False (the run stopped) on a physics error."""
        toc = time.perf_counter()
        dists, memos = r.disturbances, r.memos
        try:
            for b, ph in enumerate(self.physics):
                for i in active_idx:
                    if not memos[i][b].get("begun"):
                        memos[i][b]["begun"] = True
                        self._begin(dists[i], ph, memos[i][b])
                ph.data.ctrl[:] = np.radians(r.command[b])
                self._step_body(ph, [(dists[i], memos[i][b]) for i in active_idx])
                for i, d in enumerate(dists):
                    end = d.start_s + d.duration_s
                    if t0 < end - 1e-9 <= t0 + LOOP_DT_S and memos[i][b].get("begun"):
                        self._end(d, ph, memos[i][b])
                ph.check_divergence()
        except rl_control.PhysicsError as err:
            r.status, r.reason = "physics_error", str(err)
            r.stopped = (r.k0 + k + 1) * LOOP_DT_S
            if r.overlap:  # the network of this step ran (as in the sequential order)
                self._await_network(r)
            return False
        r.phys_s += time.perf_counter() - toc
        return True

    def _sense(self, r: _Run, learn_k: bool) -> np.ndarray:
        """The sensor path at ``t_{k+1}``: the knees read (returned, for the record) and the
        sensor DC of the next step set (with the sensors' impulse noise while learning)."""
        knees = np.stack([ph.knee_angles_deg() for ph in self.physics])
        r.sens, r.values = self.sensor_path.step(
            r.sens, torch.from_numpy(self._sensed(knees)), learn_k,
            r.sensor_u.at(r.sens.step) if learn_k else None)
        return knees

    def _teacher(self, r: _Run, k: int, target: np.ndarray, learn_k: bool) -> np.ndarray:
        """The teacher of step ``k``: noisy only while learning (SPEC §4,
        :func:`force.teacher`); replays get the target."""
        if learn_k and r.teacher_var > 0:
            return force.teacher(target, r.teacher_u.at(r.k0 + k), r.teacher_var)
        return target

    def _filtered_monitors(self, r: _Run, x: torch.Tensor) -> torch.Tensor:
        """The monitor state the readout sees: low-passed if the loop has the filter."""
        if self.monitor_filter is None:
            return x
        if r.mf_z is None:  # from the first window: as if it had always been so
            r.mf_z = self.monitor_filter.steady_state(x)
        r.mf_z, x = self.monitor_filter.step(r.mf_z, x)
        return x

    def _divergence(self, r: _Run, k: int, y_np: np.ndarray, F: float, learn_k: bool
                    ) -> tuple[bool, np.ndarray | None, float]:
        """``(diverged, over, bound)``: whether the run stops on this step's readout, which
        learners are over the bound, and the bound. In mask mode the newly diverged learners
        leave (``r.alive``, ``r.diverged_at``) and the run goes on until none is left."""
        # the bound applies once the readout acts on the body (F > 0); before that, in the
        # open-loop phase, the untrained readout may be far off and only NaN/inf count (while
        # RLS learns); a pure teacher replay (F = 0, no learning) ignores it
        bound = self.config.max_abs_readout_deg if F > 0 else math.inf
        # (one reduction: the max is NaN if any value is, inf if any is)
        y_max = float(np.abs(y_np).max())
        diverged = (F > 0 or learn_k) and not (y_max <= bound and y_max < math.inf)
        over = None
        if diverged:
            over = np.abs(np.nan_to_num(y_np, nan=np.inf)).max(1) > bound
            if r.mask:  # the newly diverged leave; the run stops once none is left
                new = over & r.alive
                if not (r.alive & ~over).any():
                    over = new  # the last ones: the run stops with them
                else:
                    for b in np.flatnonzero(new):
                        r.diverged_at[int(b)] = (r.k0 + k + 1) * LOOP_DT_S
                    r.alive &= ~over
                    diverged = False
        return diverged, over, bound

    def _stop_diverged(self, r: _Run, k: int, over: np.ndarray, bound: float) -> None:
        bad = np.flatnonzero(over)
        r.status = "diverged"
        r.stopped = (r.k0 + k + 1) * LOOP_DT_S
        r.reason = (f"readout of learner(s) {bad.tolist()} is NaN or beyond "
                    f"{bound:g} deg at t = {r.stopped:.2f} s")

    def _command(self, r: _Run, F: float, y_np: np.ndarray, teacher: np.ndarray) -> np.ndarray:
        """Set the hip command of the next step, ``u = F y + (1 - F) f``
        (:func:`force.motor_command`) clipped to the hip range; masked-out learners' hips
        hold. Returns the readout as recorded (NaN for the masked-out learners)."""
        # (np.clip's values, without its per-call overhead)
        new_command = np.minimum(np.maximum(force.motor_command(F, y_np, teacher), _HIP_LO_DEG),
                                 _HIP_HI_DEG)
        if not r.alive.all():  # masked-out learners: hips hold, readout recorded as NaN
            new_command[~r.alive] = r.command[~r.alive]
            y_np = y_np.copy()
            y_np[~r.alive] = np.nan
        r.command = new_command
        return y_np

    def _record(self, r: _Run, k: int, target, y_np, knees, F, learn_k, label) -> None:
        r.rec.put(k, self.physics, target, y_np, r.command, r.values.numpy(), knees, F, learn_k,
                  label, None if r.ctrl is None else r.ctrl[:, k],
                  torch.linalg.vector_norm(r.rls.w, dim=(1, 2)).numpy() if learn_k else None)
        if r.on_step is not None:
            r.on_step(self, r.k0 + k + 1, label)
        if r.bar is not None:
            r.bar.update(1)

    def _finish_run(self, r: _Run, n_done: int, phase_names) -> tuple[LoopState, Trace]:
        """The new loop state and the trace of the ``n_done`` steps done."""
        total = time.perf_counter() - r.t_begin
        timing = Timing(r.net_s, r.phys_s, r.learn_s, total - r.net_s - r.phys_s - r.learn_s,
                        n_done, r.busy_s)
        if phase_names is None:
            phase_names = np.where(r.learning, np.where(r.mixing > 0, "mixing", "open_loop"),
                                   "closed_loop")
        frame = r.rec.frame(n_done, r.k0, self.seeds, np.asarray(phase_names)[:n_done])
        new_state = LoopState(r.net_state, r.sens, r.rls, r.values, r.command, r.k0 + n_done,
                              r.mf_z)
        reason = r.reason
        if r.diverged_at and reason is None:
            reason = "; ".join(f"readout of learner {b} NaN or beyond the bound at t = {t:.2f} s "
                               "(masked out)" for b, t in r.diverged_at.items())
        return new_state, Trace(frame, r.status, r.stopped, reason, timing, r.diverged_at)


class _Run:
    """One :meth:`ClosedLoop.run` in progress: its checked inputs, the loop's state between
    steps, the timers and the outcome so far (what the named steps of the run share)."""

    def __init__(self):
        self.net_s = self.phys_s = self.learn_s = self.busy_s = 0.0
        self.status: str = "ok"
        self.on_step = None  # ClosedLoop.run's on_step
        self.reason: str | None = None
        self.stopped: float | None = None
        self.diverged_at: dict[int, float] = {}
        self.bar = None
        self.pending: concurrent.futures.Future | None = None
        self.x: torch.Tensor | None = None  # the monitor state of the current step's window


class _Recorder:
    """Preallocated arrays filled each step; one DataFrame at the end (no per-step pandas).

    Each step keeps a copy of every body's raw ``sensordata`` (and the torso's upright
    projection); the hip angles and torso position and velocity columns are read out of it
    in :meth:`frame` with the body accessors' own arithmetic (``np.degrees`` of the same
    sensor values, plain copies), so the numbers are those of the accessors
    (``ClosedLoop.recorder_addresses``).
    """

    def __init__(self, B: int, T: int, C: int, n_sensordata: int, addresses: dict):
        self.B, self.C = B, C
        z = lambda *s: np.full((T, B, *s), np.nan)  # noqa: E731
        self.legs = {k: z(4) for k in ("target", "readout", "command", "sensor", "knee")}
        self.sensordata = z(n_sensordata)
        self.upright = z()
        self.adr = addresses
        self.F = np.zeros(T)
        self.w_norm = np.full((T, B), np.nan)
        self.learn = np.zeros(T, dtype=bool)
        self.label = np.empty(T, dtype=object)
        self.control = z(C) if C else None

    def put(self, k, physics, target, y, command, sensor, knees, F, learn, label, ctrl, w_norm):
        L = self.legs
        if w_norm is not None or k == 0:
            self.w_norm[k] = w_norm if w_norm is not None else np.nan
        else:
            self.w_norm[k] = self.w_norm[k - 1]
        L["target"][k], L["readout"][k], L["command"][k] = target, y, command
        L["sensor"][k], L["knee"][k] = sensor, knees
        torso = self.adr["torso_id"]
        for b, ph in enumerate(physics):
            data = ph.data
            self.sensordata[k, b] = data.sensordata
            self.upright[k, b] = data.xmat[torso, 8]
        self.F[k], self.learn[k], self.label[k] = F, learn, label
        if ctrl is not None:
            self.control[k] = ctrl

    def derived(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """``hip [n, B, 4]`` (deg) and ``torso [n, B, 7]`` (x, y, z, upright, vx, vy, vz)."""
        sd, a = self.sensordata[:n], self.adr
        hip = np.degrees(sd[:, :, a["hip"]])
        torso = np.empty((n, self.B, 7))
        torso[:, :, :3] = sd[:, :, a["torso_pos"]: a["torso_pos"] + 3]
        torso[:, :, 3] = self.upright[:n]
        torso[:, :, 4:] = sd[:, :, a["torso_vel"]: a["torso_vel"] + 3]
        return hip, torso

    def frame(self, n: int, k0: int, seeds, phases) -> pd.DataFrame:
        B = self.B
        step = np.repeat(np.arange(k0 + 1, k0 + n + 1), B)
        cols: dict[str, Any] = {
            "learner": np.tile(np.arange(B), n),
            "seed": np.tile(np.asarray(seeds), n),
            "step": step,
            "time_s": step * LOOP_DT_S,
            "phase": np.repeat(np.asarray(phases, dtype=object), B),
            "F": np.repeat(self.F[:n], B),
            "learning": np.repeat(self.learn[:n], B),
            "disturbance": np.repeat(self.label[:n], B),
            "w_norm": self.w_norm[:n].reshape(n * B),
        }
        hip, torso = self.derived(n)
        for name, arr in (*self.legs.items(), ("hip", hip)):
            flat = arr[:n].reshape(n * B, 4)
            for j, leg in enumerate(LEGS):
                cols[f"{name}_{leg}"] = flat[:, j]
        t = torso.reshape(n * B, 7)
        for j, name in enumerate(("torso_x_m", "torso_y_m", "torso_z_m", "torso_upright",
                                  "torso_vx_mps", "torso_vy_mps", "torso_vz_mps")):
            cols[name] = t[:, j]
        if self.control is not None:
            c = self.control[:n].reshape(n * B, self.C)
            for j in range(self.C):
                cols[f"control_{j}"] = c[:, j]
        return pd.DataFrame(cols)


# ---------------------------------------------------------------------------------------------
# Schedules as step arrays, training and testing.


def schedule_arrays(schedule: MixingSchedule) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(F[T], learning[T], phase[T])`` of every step of ``schedule`` (learning + test)."""
    F, learn = zip(*(schedule.at_step(k) for k in range(schedule.total_steps)), strict=True)
    F, learn = np.asarray(F), np.asarray(learn)
    phase = np.where(learn, np.where(np.arange(len(F)) < schedule.open_loop_steps,
                                     "open_loop", "mixing"), "closed_loop")
    return F, learn, phase


def free_run_arrays(duration_s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(F = 1, learning = False)`` for a free-running test of ``duration_s``."""
    n = int(round(duration_s / LOOP_DT_S))
    if n < 1:
        raise ValueError(f"duration_s = {duration_s!r}; allowed: at least one loop step (0.02 s)")
    return np.ones(n), np.zeros(n, dtype=bool)


def steps(duration_s: float) -> int:
    return int(round(duration_s / LOOP_DT_S))
