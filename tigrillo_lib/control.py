"""Speed control and gait transition through a control input (paper §3.2-3.3, SPEC §3, §5, §6).

Both experiments add control-input populations to the reservoir (``ReservoirConfig(n_control=1)``:
one population wired like a sensor population, driven by a DC of
``control_dc_pA_per_unit`` pA per unit of the control value) and learn through the body with
the usual FORCE protocol (open loop, then gradual mixing; :mod:`tigrillo_lib.experiments`).

**Presets** (:func:`control_loop`, :func:`control_reservoir`): either experiment's
``loop`` is built from an :data:`tigrillo_lib.experiments.PRESETS` entry (``"paper"``, the
experiments' default, ``"code"`` or ``"tuned"``; the former name ``"spec"`` is ``"paper"``)
with one control population whose DC per unit is the preset's sensor DC (40 pA with
``"paper"`` and ``"code"``, 400 pA with ``"tuned"``): the control population is wired and
noised like a sensor population, so it needs a sensor unit's current to be as visible. The
preset's numbers (its reservoir and its loop settings) are fields of ``loop``, hence of the
cached config.

**Control schedules** (:class:`ControlSchedule`) are validated objects: a sequence of blocks
``(level, duration_s)``, a level being a number or the name of a declared level
(``level_names``, e.g. ``{"walking": 0.0, "bounding": 4.0}``); a name not declared, a block that
is not a ``(level, duration)`` pair, a duration that is not a positive whole number of 20 ms
loop steps raises ``ValueError``. Values outside the schedule's ``trained_range`` are allowed
(that is how one probes extrapolation) and are flagged: every trace frame produced here has a
boolean column ``control_out_of_range`` and every per-level metric row a column of that name.

**Targets across blocks** (:func:`piecewise_cpg_targets`): the CPG is integrated block by
block, each block starting from the oscillator state (radius and phase of every leg) where
the previous one ended, so the targets are phase-continuous when only the frequency changes
(speed control: a piecewise-constant omega). When the gait changes (gait transition), the
front-left phase is kept, the other legs start at the new gait's locked phase relations
relative to it, the radii are kept, and the hip targets are cross-faded linearly over
``crossfade_s`` between the old gait continued and the new one, so the teacher never jumps.

**Speed control** (:class:`SpeedControlExperiment`, :func:`speed_control`): training is a
staircase of ``len(train_levels)`` control values paired with the same gait's CPG at
``train_frequencies_hz`` (default 5 levels, 0.7-1.3 x 1.44 Hz, control 0..4 units), rising,
``block_s`` per level, repeated in whole sweeps over ``open_loop_s`` + ``ramp_s`` of learning
(default 100 s + 100 s = 200 s, paper; 4 sweeps of 50 s: two open loop, two while mixing, so
that every level is seen in both phases). The free-running test steps the control through
``test_levels`` (default the trained levels and the unseen midpoints between them) for
``test_level_s`` each. Per level window (after ``settle_s``): readout FL dominant frequency
(FFT peak), forward torso speed, the target frequency for that value (the training map,
interpolated linearly; extrapolated linearly outside). Per seed: linear fits (slope, R^2,
monotonic) of produced frequency and of speed against the control value; the largest
relative frequency error on trained levels (criterion <= 5 %) and on unseen ones (<= 10 %);
``works``: frequency monotonic and rising with R^2 >= 0.9, both error criteria met.

**Gait transition** (:class:`GaitTransitionExperiment`, :func:`gait_transition`): 600
populations x 100 neurons by default (paper), alternating blocks of walking and bounding
targets paired with a control value per gait, ``block_s`` each, over 200 s of learning. The
test switches walk -> bound -> walk. FL-FR phase difference of the readout in sliding
windows (``window_cycles`` = 3 periods, hop 0.25 periods); per switch: the FL-FR relation
before (the last window ending at the switch) and after (the segment's second half), cycles
until it is within ``phase_tol_deg`` (45) of the new gait's target FL-FR (held for
``hold_cycles`` = 1 cycle of windows; windows centred at the switch + j hops, so a step
change is timed where the window's centre passes it, to within about half a cycle),
whether it switched (reached, held, still there in the segment's second half, with the FL
readout's frequency there within 10 % of the gait's), and the torso's uprightness;
per seed (:func:`transition_summary`): every switch done within 5 cycles, upright.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from tigrillo_lib import experiments
from tigrillo_lib.infra.cache import cached, family

from . import cpg, force, gaits, metrics
from .cpg import CPGConfig, CPGParams
from .experiments import UPRIGHT_MIN, gait_fingerprint, parse_condition, preset_loop
from .loop import LOOP_DT_S, ClosedLoop, LoopConfig, free_run_arrays, schedule_arrays, steps
from .snn.reservoir import ReservoirConfig

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("control", 1, experiments.VERSION, cpg.VERSION)

FS_HZ = cpg.SAMPLE_HZ
LEGS = cpg.LEGS
#: Criteria (issue 6): produced frequency within 5 % of the map on trained levels, 10 % unseen.
TRAINED_TOL_REL = 0.05
UNSEEN_TOL_REL = 0.10
#: ... and the produced frequency rising with the control value, linear fit R^2 >= 0.9.
FREQ_R2_MIN = 0.9
#: Gait transition (issue 6): switched within this many cycles of the switch.
SWITCH_MAX_CYCLES = 5.0
#: Gait transition: switched once FL-FR is within 45 degrees of the new gait's.
SWITCH_TOL_DEG = 45.0
#: ... on a readout whose FL frequency is within 10 % of the new gait's.
SWITCH_FREQ_TOL_REL = 0.10
_STEP_TOL = 1e-6


# ---------------------------------------------------------------------------------------------
# Control schedules.


def _whole_steps(where: str, duration_s: Any) -> int:
    ok = isinstance(duration_s, int | float | np.integer | np.floating) and not isinstance(
        duration_s, bool) and math.isfinite(float(duration_s)) and float(duration_s) > 0
    n = float(duration_s) / LOOP_DT_S if ok else float("nan")
    if not ok or abs(n - round(n)) > _STEP_TOL:
        raise ValueError(f"{where} = {duration_s!r}; allowed: a positive whole number of "
                         f"{LOOP_DT_S * 1000:g} ms loop steps (seconds)")
    return int(round(n))


@dataclass(frozen=True)
class ControlSchedule:
    """A piecewise-constant control input: blocks of ``(level, duration_s)``.

    ``level`` is a finite number or a key of ``level_names``. ``trained_range``: the
    ``(lo, hi)`` of control values seen in training (``None``: every value counts as in
    range); values outside it are allowed and flagged (:meth:`out_of_range`).
    """

    blocks: tuple[tuple[float | str, float], ...]
    level_names: Mapping[str, float] = field(default_factory=dict)
    trained_range: tuple[float, float] | None = None

    def __post_init__(self):
        if isinstance(self.blocks, str | bytes) or not isinstance(self.blocks, Sequence | np.ndarray):
            raise ValueError(f"ControlSchedule.blocks = {self.blocks!r}; allowed: a non-empty "
                             "sequence of (level, duration_s) pairs")
        names = dict(self.level_names)
        for k, v in names.items():
            if not isinstance(k, str) or not _finite(v):
                raise ValueError(f"ControlSchedule.level_names[{k!r}] = {v!r}; allowed: "
                                 "string keys with finite numbers")
        blocks = []
        for i, b in enumerate(self.blocks):
            if isinstance(b, str | bytes) or not isinstance(b, Sequence | np.ndarray) or len(b) != 2:
                raise ValueError(f"ControlSchedule.blocks[{i}] = {b!r}; allowed: a "
                                 "(level, duration_s) pair")
            level, dur = b
            if isinstance(level, str):
                if level not in names:
                    raise ValueError(f"ControlSchedule.blocks[{i}] level = {level!r} is unknown; "
                                     f"allowed: a number or one of {sorted(names)}")
            elif not _finite(level):
                raise ValueError(f"ControlSchedule.blocks[{i}] level = {level!r}; allowed: a "
                                 f"finite number or one of {sorted(names)}")
            else:
                level = float(level)
            _whole_steps(f"ControlSchedule.blocks[{i}] duration_s", dur)
            blocks.append((level, float(dur)))
        if not blocks:
            raise ValueError("ControlSchedule.blocks is empty; allowed: at least one "
                             "(level, duration_s) pair")
        object.__setattr__(self, "blocks", tuple(blocks))
        object.__setattr__(self, "level_names", names)
        r = self.trained_range
        if r is not None:
            if (isinstance(r, str) or not isinstance(r, Sequence | np.ndarray) or len(r) != 2
                    or not all(_finite(v) for v in r) or float(r[0]) > float(r[1])):
                raise ValueError(f"ControlSchedule.trained_range = {r!r}; allowed: None or "
                                 "(lo, hi) finite with lo <= hi")
            object.__setattr__(self, "trained_range", (float(r[0]), float(r[1])))

    @classmethod
    def from_levels(cls, values: Sequence[float | str], duration_s: float | Sequence[float],
                    **kw) -> ControlSchedule:
        """One block per value, all ``duration_s`` long (or one duration per value)."""
        values = list(values)
        durs = [duration_s] * len(values) if _finite(duration_s) else list(duration_s)
        if len(durs) != len(values):
            raise ValueError(f"durations_s has {len(durs)} entries for {len(values)} levels; "
                             "allowed: one duration, or one per level")
        return cls(tuple(zip(values, durs, strict=True)), **kw)

    # -- per block ---------------------------------------------------------------------------
    @property
    def values(self) -> np.ndarray:
        """The control value of each block ``[n_blocks]`` (names resolved)."""
        return np.array([self.level_names[v] if isinstance(v, str) else v for v, _ in self.blocks])

    @property
    def labels(self) -> list[str]:
        return [v if isinstance(v, str) else f"{v:g}" for v, _ in self.blocks]

    @property
    def block_steps(self) -> np.ndarray:
        return np.array([_whole_steps("duration_s", d) for _, d in self.blocks], dtype=int)

    @property
    def boundaries_steps(self) -> np.ndarray:
        """Start step of every block and the end: ``[n_blocks + 1]`` (0 first, total last)."""
        return np.concatenate([[0], np.cumsum(self.block_steps)])

    @property
    def boundaries_s(self) -> np.ndarray:
        return self.boundaries_steps * LOOP_DT_S

    @property
    def total_steps(self) -> int:
        return int(self.block_steps.sum())

    @property
    def total_s(self) -> float:
        return self.total_steps * LOOP_DT_S

    def block_out_of_range(self) -> np.ndarray:
        v = self.values
        if self.trained_range is None:
            return np.zeros(v.shape, dtype=bool)
        lo, hi = self.trained_range
        tol = 1e-9 * max(1.0, abs(lo), abs(hi))
        return (v < lo - tol) | (v > hi + tol)

    # -- per loop step -----------------------------------------------------------------------
    def block_index(self) -> np.ndarray:
        """The block of every loop step ``[T]``."""
        return np.repeat(np.arange(len(self.blocks)), self.block_steps)

    def array(self) -> np.ndarray:
        """The control input of every loop step, ``[T, 1]`` (what ``ClosedLoop.run`` takes)."""
        return self.values[self.block_index()][:, None].astype(np.float64)

    def out_of_range(self) -> np.ndarray:
        """``[T]`` bool: the step's control value lies outside ``trained_range``."""
        return self.block_out_of_range()[self.block_index()]


def _finite(v: Any) -> bool:
    return (isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)
            and math.isfinite(float(v)))


def flag_out_of_range(frame: pd.DataFrame, trained_range: tuple[float, float] | None,
                      column: str = "control_0") -> pd.DataFrame:
    """Add the boolean column ``control_out_of_range`` to a trace frame (in place; returned)."""
    if trained_range is None or column not in frame:
        frame["control_out_of_range"] = False
        return frame
    lo, hi = trained_range
    tol = 1e-9 * max(1.0, abs(lo), abs(hi))
    c = frame[column].to_numpy(dtype=float)
    frame["control_out_of_range"] = (c < lo - tol) | (c > hi + tol)
    return frame


# ---------------------------------------------------------------------------------------------
# Targets across blocks of different frequency or gait.


@dataclass(frozen=True)
class PiecewiseTargets:
    """Hip targets over blocks: 1 ms samples and 50 Hz (one per loop step, ``[T + 1, 4]``)."""

    targets_1ms_deg: np.ndarray  # [T * 20 + 1, 4]
    phi_1ms_rad: np.ndarray  # [T * 20 + 1, 4] unwrapped oscillator phases
    block_starts_steps: np.ndarray  # [n_blocks + 1] in loop steps

    @property
    def targets_deg(self) -> np.ndarray:
        return cpg.decimate(self.targets_1ms_deg, cpg.LOOP_PERIOD_MS / 1.0)


def _locked_phases(params: CPGParams, phi_fl: float, config: CPGConfig) -> np.ndarray:
    s = 1.0 if config.phase_convention == "lead" else -1.0
    return phi_fl + s * np.deg2rad(params.leg_arrays()["po_deg"])


def piecewise_cpg_targets(blocks: Sequence[tuple[CPGParams, float]], *,
                          config: CPGConfig | None = None, crossfade_s: float = 0.0,
                          extra_steps: int = 0) -> PiecewiseTargets:
    """Integrate a CPG over ``blocks`` of ``(params, duration_s)``, continuous across edges.

    Each block starts from the radii and phases where the previous block ended (a
    piecewise-constant omega when only ``frequency_hz`` differs: phase-continuous). Where any
    other parameter changes (another gait), FL's phase is kept and the other legs start at the
    new gait's locked relations to it; over the first ``crossfade_s`` of such a block the
    targets blend linearly from the old gait (integrated on) to the new one. The output has
    ``T * 20 + 1`` samples at 1 ms (``T`` loop steps in all blocks), i.e. the ``T + 1``
    targets at 50 Hz that ``ClosedLoop.run`` takes; ``extra_steps`` extends the last block.
    """
    config = CPGConfig() if config is None else config
    if not blocks:
        raise ValueError("blocks is empty; allowed: at least one (CPGParams, duration_s) pair")
    if config.dt_ms != 1.0:
        raise ValueError(f"config.dt_ms = {config.dt_ms}; allowed: 1.0 (1 ms CPG samples)")
    if not (_finite(crossfade_s) and crossfade_s >= 0):
        raise ValueError(f"crossfade_s = {crossfade_s!r}; allowed: a number >= 0")
    per = config.steps_per_loop
    n_fade = int(round(crossfade_s * 1000.0))
    out_t, out_phi = [], []
    r = phi = None
    prev: CPGParams | None = None
    starts = [0]
    for i, (p, dur) in enumerate(blocks):
        if not isinstance(p, CPGParams):
            raise ValueError(f"blocks[{i}] params must be a CPGParams, got {type(p).__name__}")
        n_loop = _whole_steps(f"blocks[{i}] duration_s", dur)
        if i == len(blocks) - 1:
            n_loop += int(extra_steps)
        n = n_loop * per
        a = p.leg_arrays()
        # another gait: anything but the frequency differs (offsets, duties, amplitudes, po)
        gait_change = prev is not None and dataclasses.replace(
            p, frequency_hz=prev.frequency_hz) != prev
        phi0 = None if phi is None else (_locked_phases(p, phi[0], config) if gait_change else phi)
        tr = cpg.integrate_arrays(a["amplitude_deg"][None], a["duty"][None], a["offset_deg"][None],
                                  a["po_deg"][None], np.array([p.omega_rad_per_s]), n + 1, config,
                                  r0=None if r is None else r[None], phi0_rad=None if phi0 is None
                                  else phi0[None])
        tgt = tr.targets_deg[0]
        if gait_change and n_fade > 0:
            b = prev.leg_arrays()
            m = min(n_fade, n)
            old = cpg.integrate_arrays(b["amplitude_deg"][None], b["duty"][None],
                                       b["offset_deg"][None], b["po_deg"][None],
                                       np.array([prev.omega_rad_per_s]), m + 1, config,
                                       r0=r[None], phi0_rad=phi[None]).targets_deg[0]
            w = (np.arange(m + 1) / max(m, 1))[:, None]
            tgt = tgt.copy()
            tgt[: m + 1] = (1 - w) * old + w * tgt[: m + 1]
        # sample 0 of this block is the previous block's last sample (same time; with a
        # cross-fade their values agree): drop it
        sl = slice(0 if i == 0 else 1, None)
        out_t.append(tgt[sl])
        out_phi.append(tr.phi_rad[0][sl])
        r, phi = tr.r[0, -1], tr.phi_rad[0, -1]
        prev = p
        starts.append(starts[-1] + _whole_steps("duration_s", dur))
    return PiecewiseTargets(np.concatenate(out_t), np.concatenate(out_phi), np.asarray(starts))


# ---------------------------------------------------------------------------------------------
# Speed control (paper §3.2).


def control_reservoir(preset: str = "paper", **overrides) -> ReservoirConfig:
    """A preset's reservoir (:func:`tigrillo_lib.experiments.reservoir_preset`) with one control
    population, its DC scaled like the sensors' DC.

    ``control_dc_pA_per_unit`` is set to the config's ``sensor_dc_pA_per_unit`` (the preset's,
    or an override's) unless given in ``overrides``. Why: the control population is wired like
    a sensor population and sees the same noise, so a control unit must carry as much current
    as a sensor unit to be as visible to the reservoir. With ``"paper"`` that is the old 40 pA
    per unit; with ``"tuned"`` the sensor DC was raised tenfold (0.4 nA per unit) so that the
    sensor populations follow their input through the noise, and a control DC left at 40 pA
    per unit would be a tenth of the sensors' signal, close to the swamped SPEC regime. Other
    fields (sizes, ...) come from ``overrides``.
    """
    from .experiments import reservoir_preset

    cfg = reservoir_preset(preset, **{"n_control": 1, **overrides})
    if "control_dc_pA_per_unit" not in overrides:
        cfg = dataclasses.replace(cfg, control_dc_pA_per_unit=cfg.sensor_dc_pA_per_unit)
    return cfg


def control_loop(preset: str = "paper", n_populations: int = 300, neurons_per_population: int = 40,
                 **reservoir_overrides) -> LoopConfig:
    """The preset's loop (:func:`tigrillo_lib.experiments.preset_loop`: its RLS, sensor and
    loop settings) around :func:`control_reservoir` (``preset``, sizes, further reservoir
    field overrides). ``preset`` may also be a
    condition (:func:`tigrillo_lib.experiments.parse_condition`): ``"<preset>+lp<Hz>"``
    low-passes the monitor state at that cutoff before the readout, ``+s<Hz>`` sets the sensor
    path's cutoff. The sensors read the knees (``+hip`` needs one gait's map:
    :func:`tigrillo_lib.experiments.condition_loop`). The preset's numbers end up in the
    experiment's config, hence in its cache key."""
    cond = parse_condition(preset)
    if cond.joint != "knee":
        raise ValueError(f"preset = {preset!r}; allowed: a condition without '+hip' (a control "
                         "loop learns several gaits, a hip map is one gait's: use "
                         "experiments.condition_loop)")
    loop = preset_loop(cond.preset, control_reservoir(
        cond.preset, n_populations=n_populations, neurons_per_population=neurons_per_population,
        **reservoir_overrides), monitor_filter_hz=cond.monitor_filter_hz)
    if cond.sensor_filter_hz is not None:
        loop = dataclasses.replace(loop, sensors=dataclasses.replace(
            loop.sensors, cutoff_hz=cond.sensor_filter_hz))
    return loop


def reservoir_preset_name(cfg: ReservoirConfig) -> str:
    """Which :data:`~tigrillo_lib.experiments.RESERVOIR_PRESETS` entry ``cfg`` is, control DC
    scaled as :func:`control_reservoir` does; ``"custom"`` if none (for labelling results).

    A preset's reservoir is every field some preset sets at that preset's value (the
    default where it sets none); sizes and the fields no preset sets are not compared."""
    from .experiments import RESERVOIR_PRESETS

    default = ReservoirConfig()
    compared = sorted(set().union(*RESERVOIR_PRESETS.values()))
    missing = object()  # a field this ReservoirConfig lacks (only its presets set it)
    for name, fields in RESERVOIR_PRESETS.items():
        want = {k: fields.get(k, getattr(default, k, missing)) for k in compared}
        want["control_dc_pA_per_unit"] = fields.get("sensor_dc_pA_per_unit",
                                                    default.sensor_dc_pA_per_unit)
        if all(getattr(cfg, k, missing) == v for k, v in want.items()):
            return name
    return "custom"


def _loop_with_control(n_populations: int = 300, neurons_per_population: int = 40) -> LoopConfig:
    return control_loop("paper", n_populations, neurons_per_population)


def _check_loop(where: str, loop: LoopConfig) -> None:
    if not isinstance(loop, LoopConfig) or loop.reservoir.n_control != 1:
        n = getattr(getattr(loop, "reservoir", None), "n_control", None)
        raise ValueError(f"{where}.loop.reservoir.n_control = {n!r}; allowed: 1 (one control "
                         "input population)")


def _check_gait_name(where: str, name: str) -> None:
    from .experiments import cached_gait_names

    if name not in cached_gait_names():
        raise ValueError(f"{where} = {name!r}; allowed: {sorted(cached_gait_names())} "
                         "(files in data/gaits/)")


class _Mixing:
    """The learning schedule shared by both experiments (fields open_loop_s, ramp_s, f_max,
    loop); the tests come after it, so its closed-loop phase is empty."""

    @property
    def mixing(self) -> force.MixingSchedule:
        return force.MixingSchedule(open_loop_s=self.open_loop_s, ramp_s=self.ramp_s,
                                    f_max=self.f_max, test_s=0.0,
                                    teacher_noise_var_deg2=self.loop.teacher_noise_var_deg2)


@dataclass(frozen=True)
class SpeedControlExperiment(_Mixing):
    """Speed control (paper §3.2); durations in seconds, control values in units of the
    control population's DC (``loop.reservoir.control_dc_pA_per_unit`` pA per unit)."""

    gait: str = "walking"
    loop: LoopConfig = _loop_with_control()
    train_levels: tuple[float, ...] = (0.0, 1.0, 2.0, 3.0, 4.0)
    train_frequencies_hz: tuple[float, ...] = tuple(round(1.44 * k, 4)
                                                    for k in (0.7, 0.85, 1.0, 1.15, 1.3))
    block_s: float = 10.0
    open_loop_s: float = 100.0
    ramp_s: float = 100.0
    f_max: float = 0.95
    test_levels: tuple[float, ...] = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
    test_level_s: float = 10.0
    settle_s: float = 3.0

    def __post_init__(self):
        _check_gait_name("SpeedControlExperiment.gait", self.gait)
        _check_loop("SpeedControlExperiment", self.loop)
        lv, fr = np.asarray(self.train_levels, float), np.asarray(self.train_frequencies_hz, float)
        if lv.ndim != 1 or lv.size < 2 or lv.shape != fr.shape:
            raise ValueError(f"SpeedControlExperiment.train_levels {self.train_levels} and "
                             f"train_frequencies_hz {self.train_frequencies_hz}; allowed: equal "
                             "lengths >= 2")
        if not (np.isfinite(lv).all() and np.all(np.diff(lv) > 0)):
            raise ValueError(f"SpeedControlExperiment.train_levels = {self.train_levels}; "
                             "allowed: finite and strictly rising")
        lo, hi = cpg.FREQUENCY_RANGE_HZ
        if not (np.isfinite(fr).all() and fr.min() >= lo and fr.max() <= hi):
            raise ValueError(f"SpeedControlExperiment.train_frequencies_hz = "
                             f"{self.train_frequencies_hz}; allowed: in [{lo}, {hi}] Hz")
        for name in ("block_s", "test_level_s"):
            _whole_steps(f"SpeedControlExperiment.{name}", getattr(self, name))
        for name in ("open_loop_s", "ramp_s"):
            v = getattr(self, name)
            sweep = lv.size * self.block_s
            if not (_finite(v) and v >= 0 and abs(v / sweep - round(v / sweep)) < _STEP_TOL):
                raise ValueError(f"SpeedControlExperiment.{name} = {v!r}; allowed: a whole "
                                 f"number of staircase sweeps of {sweep:g} s "
                                 f"(len(train_levels) x block_s)")
        if self.open_loop_s + self.ramp_s <= 0:
            raise ValueError("SpeedControlExperiment: open_loop_s + ramp_s must be > 0")
        if not (_finite(self.settle_s) and 0 <= self.settle_s <= self.test_level_s - 3.0):
            raise ValueError(f"SpeedControlExperiment.settle_s = {self.settle_s!r}; allowed: "
                             f"[0, test_level_s - 3 = {self.test_level_s - 3:g}] s (at least "
                             "3 s are measured per level)")
        ControlSchedule.from_levels(self.test_levels, self.test_level_s)  # validates the levels

    @property
    def learning_s(self) -> float:
        return self.open_loop_s + self.ramp_s

    @property
    def trained_range(self) -> tuple[float, float]:
        return float(min(self.train_levels)), float(max(self.train_levels))

    def train_schedule(self) -> ControlSchedule:
        n_sweeps = int(round(self.learning_s / (len(self.train_levels) * self.block_s)))
        return ControlSchedule.from_levels(list(self.train_levels) * n_sweeps, self.block_s,
                                           trained_range=self.trained_range)

    def test_schedule(self) -> ControlSchedule:
        return ControlSchedule.from_levels(self.test_levels, self.test_level_s,
                                           trained_range=self.trained_range)

    def frequency_for(self, control) -> np.ndarray:
        """The training map control -> target frequency (piecewise linear, linear beyond)."""
        x, y = np.asarray(self.train_levels, float), np.asarray(self.train_frequencies_hz, float)
        c = np.asarray(control, dtype=float)
        f = np.interp(c, x, y)
        lo_slope = (y[1] - y[0]) / (x[1] - x[0])
        hi_slope = (y[-1] - y[-2]) / (x[-1] - x[-2])
        f = np.where(c < x[0], y[0] + lo_slope * (c - x[0]), f)
        f = np.where(c > x[-1], y[-1] + hi_slope * (c - x[-1]), f)
        return f

    def is_trained(self, control) -> np.ndarray:
        c = np.asarray(control, dtype=float)
        return np.isclose(c[..., None], np.asarray(self.train_levels, float)).any(-1)


@dataclass
class SpeedControlResult:
    experiment: SpeedControlExperiment
    seeds: list[int]
    learning: pd.DataFrame
    test: pd.DataFrame
    levels: pd.DataFrame  # one row per (seed, test level)
    summary: pd.DataFrame  # one row per seed
    weights: np.ndarray
    status: dict[str, str] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)


def _speed_blocks(exp: SpeedControlExperiment, params: CPGParams, sched: ControlSchedule):
    return [(params.with_frequency(float(exp.frequency_for(v))), d)
            for v, (_, d) in zip(sched.values, sched.blocks, strict=True)]


def _batch_control(sched: ControlSchedule, B: int) -> np.ndarray:
    # a contiguous [B, T, 1] (a broadcast view reaches torch as a non-writable array)
    return np.ascontiguousarray(np.repeat(sched.array()[None], B, axis=0))


def _learn(loop: ClosedLoop, exp, train: ControlSchedule, tg: np.ndarray, what: str,
           progress: bool):
    """The learning run of a control experiment (speed control, gait transition): ``exp``'s
    mixing schedule over ``train``'s steps of the targets ``tg``, from the loop's reset, its
    control input ``train``'s. Returns the state after it, its trace, the learning frame
    tagged with each step's level, and the status and timing dicts the test adds to."""
    F, learn, phase = schedule_arrays(exp.mixing)
    n_learn = train.total_steps
    assert len(F) == n_learn, (len(F), n_learn)
    state = loop.reset()
    state, tr_l = loop.run(state, tg[: n_learn + 1], F, learn,
                           control=_batch_control(train, loop.batch), phase_names=phase,
                           progress=f"{what}: learning" if progress else False)
    learning = _tagged(tr_l.frame, train, exp.trained_range)
    return state, tr_l, learning, {"learning": tr_l.status}, tr_l.timing.as_dict("learning")


def speed_control(exp: SpeedControlExperiment, seeds: Sequence[int], *, progress: bool = True
                  ) -> SpeedControlResult:
    """Learn the control -> frequency map for every seed in one batch, then test it."""
    gait = gaits.load_gait(gaits.gait_path(exp.gait))
    loop = ClosedLoop(exp.loop, seeds)
    B = loop.batch
    train, test = exp.train_schedule(), exp.test_schedule()
    # one CPG integration over learning and test: phase-continuous at every level change
    blocks = _speed_blocks(exp, gait.params, train) + _speed_blocks(exp, gait.params, test)
    tg = piecewise_cpg_targets(blocks, config=gait.cpg_config).targets_deg
    state, tr_l, learning, status, timing = _learn(loop, exp, train, tg, "speed control",
                                                   progress)
    n_learn = train.total_steps
    test_frame = pd.DataFrame()
    rows: list[dict] = []
    if tr_l.status == "ok":
        test_frame = _free_test(loop, state, tg[n_learn:], test, exp.trained_range, status,
                                timing, "speed control: test" if progress else False)
        for b, seed in enumerate(loop.seeds):
            for row in level_metrics(test_frame[test_frame["learner"] == b], test, exp):
                rows.append({"seed": seed, "status": status["test"], **row})
    levels = pd.DataFrame(rows)
    summary = pd.DataFrame([{"seed": s, **speed_summary(levels[levels["seed"] == s])}
                            for s in loop.seeds]) if len(levels) else pd.DataFrame(
        {"seed": loop.seeds, "status": [status["learning"]] * B})
    return SpeedControlResult(exp, list(loop.seeds), learning, test_frame, levels, summary,
                              state.rls.w.numpy().copy(), status, timing)


def _free_test(loop: ClosedLoop, state, targets: np.ndarray, test: ControlSchedule,
               trained_range, status: dict, timing: dict, progress) -> pd.DataFrame:
    """The test after learning: ``loop`` run free (F = 1, RLS off) from ``state`` under
    ``test``'s control inputs; its status and wall time go into ``status`` and ``timing``,
    its frame comes back tagged (:func:`_tagged`)."""
    Ff, Lf = free_run_arrays(test.total_s)
    _, tr_t = loop.run(state, targets, Ff, Lf, control=_batch_control(test, loop.batch),
                       progress=progress)
    status["test"] = tr_t.status
    timing["test_wall_s"] = sum(tr_t.timing[:4])
    return _tagged(tr_t.frame, test, trained_range)


def _tagged(frame: pd.DataFrame, sched: ControlSchedule, trained_range) -> pd.DataFrame:
    """A trace frame with the control block index (per run) and the out-of-range flag."""
    f = frame.copy()
    B = int(f["learner"].max()) + 1 if len(f) else 1
    n = len(f) // B
    f["control_block"] = np.repeat(sched.block_index()[:n], B)
    return flag_out_of_range(f, trained_range)


def level_metrics(frame: pd.DataFrame, sched: ControlSchedule, exp: SpeedControlExperiment
                  ) -> list[dict[str, Any]]:
    """Per test level of one learner's test frame: produced frequency and speed.

    The window of level i is its block after ``exp.settle_s``. Frequency: the FFT peak of the
    FL readout (``metrics.dominant_frequency_hz``); speed: forward torso displacement over
    the window's duration (m/s).
    """
    out = []
    skip = steps(exp.settle_s)
    bounds = sched.boundaries_steps
    oor = sched.block_out_of_range()
    nan = float("nan")
    for i, value in enumerate(sched.values):
        w = frame.iloc[bounds[i] + skip: bounds[i + 1]]
        f_map = float(exp.frequency_for(value))
        row = {"level": i, "control": float(value), "trained": bool(exp.is_trained(value)),
               "control_out_of_range": bool(oor[i]), "freq_map_hz": f_map,
               "window_s": len(w) * LOOP_DT_S}
        if len(w) < steps(3.0):  # the run stopped early
            row.update(freq_target_hz=nan, freq_readout_hz=nan, freq_err_rel=nan,
                       speed_mps=nan, upright_min=nan)
            out.append(row)
            continue
        y = w["readout_FL"].to_numpy()
        t = w["target_FL"].to_numpy()
        f_y = float(metrics.dominant_frequency_hz(y, FS_HZ))
        x = w["torso_x_m"].to_numpy()
        row.update(
            freq_target_hz=float(metrics.dominant_frequency_hz(t, FS_HZ)), freq_readout_hz=f_y,
            freq_err_rel=abs(f_y - f_map) / f_map if math.isfinite(f_y) else nan,
            speed_mps=float((x[-1] - x[0]) / ((len(x) - 1) * LOOP_DT_S)),
            upright_min=float(w["torso_upright"].min()))
        out.append(row)
    return out


def speed_summary(levels: pd.DataFrame) -> dict[str, Any]:
    """One seed's speed-control measurements from its :func:`level_metrics` rows."""
    nan = float("nan")
    out: dict[str, Any] = {}
    for name, col in (("freq", "freq_readout_hz"), ("speed", "speed_mps")):
        d = levels[np.isfinite(levels[col].to_numpy(dtype=float))]
        if len(d) >= 3 and np.ptp(d["control"]) > 0:
            fit = metrics.linear_fit(d["control"], d[col])
            out.update({f"{name}_slope": fit.slope, f"{name}_intercept": fit.intercept,
                        f"{name}_r2": fit.r2, f"{name}_monotonic": fit.monotonic})
        else:
            out.update({f"{name}_slope": nan, f"{name}_intercept": nan, f"{name}_r2": nan,
                        f"{name}_monotonic": False})
    for kind, mask, tol in (("trained", levels["trained"], TRAINED_TOL_REL),
                            ("unseen", ~levels["trained"], UNSEEN_TOL_REL)):
        e = levels.loc[mask & ~levels["control_out_of_range"], "freq_err_rel"].to_numpy(float)
        worst = float(np.max(e)) if e.size and np.isfinite(e).all() else nan
        out[f"{kind}_max_err_rel"] = worst
        out[f"{kind}_within_tol"] = bool(math.isfinite(worst) and worst <= tol)
    out["map_slope_hz_per_unit"] = nan
    if len(levels) >= 3:
        out["map_slope_hz_per_unit"] = metrics.linear_fit(levels["control"],
                                                          levels["freq_map_hz"]).slope
    out["upright"] = bool(np.nanmin(levels["upright_min"].to_numpy(float)) >= UPRIGHT_MIN) \
        if np.isfinite(levels["upright_min"].to_numpy(float)).any() else False
    out["freq_r2_ok"] = bool(out["freq_slope"] > 0 and out["freq_r2"] >= FREQ_R2_MIN)
    out["works"] = bool(out["freq_monotonic"] and out["freq_r2_ok"]
                        and out["trained_within_tol"] and out["unseen_within_tol"])
    return out


def cached_speed_control(exp: SpeedControlExperiment, seeds: Sequence[int],
                         progress: bool = True) -> SpeedControlResult:
    cfg = {"experiment": dataclasses.asdict(exp), "seeds": [int(s) for s in seeds],
           "gait_file": gait_fingerprint(exp.gait)}
    return cached("speed_control", cfg, lambda: speed_control(exp, seeds, progress=progress),
                  version=VERSION)


# ---------------------------------------------------------------------------------------------
# Gait transition (paper §3.3).


@dataclass(frozen=True)
class GaitTransitionExperiment(_Mixing):
    """Gait transition (paper §3.3): the control value chooses the gait."""

    gaits: tuple[str, str] = ("walking", "bounding")
    #: Control value per gait (units of control_dc_pA_per_unit), in the order of ``gaits``.
    control_values: tuple[float, float] = (0.0, 4.0)
    loop: LoopConfig = _loop_with_control(600, 100)
    block_s: float = 20.0
    open_loop_s: float = 100.0
    ramp_s: float = 100.0
    f_max: float = 0.95
    crossfade_s: float = 0.5
    #: Test: gait indices and seconds per segment (walk -> bound -> walk).
    test_sequence: tuple[int, ...] = (0, 1, 0)
    test_segment_s: float = 15.0
    window_cycles: float = 3.0
    hop_cycles: float = 0.25
    #: The new relation must hold this long (in windows hop_cycles apart) to count.
    hold_cycles: float = 1.0
    phase_tol_deg: float = SWITCH_TOL_DEG

    def __post_init__(self):
        if len(self.gaits) != 2 or len(set(self.gaits)) != 2:
            raise ValueError(f"GaitTransitionExperiment.gaits = {self.gaits!r}; allowed: two "
                             "different gait names")
        for g in self.gaits:
            _check_gait_name("GaitTransitionExperiment.gaits[...]", g)
        _check_loop("GaitTransitionExperiment", self.loop)
        cv = self.control_values
        if len(cv) != 2 or not all(_finite(v) for v in cv) or cv[0] == cv[1]:
            raise ValueError(f"GaitTransitionExperiment.control_values = {cv!r}; allowed: two "
                             "different finite numbers")
        for name in ("block_s", "test_segment_s"):
            _whole_steps(f"GaitTransitionExperiment.{name}", getattr(self, name))
        for name in ("open_loop_s", "ramp_s"):
            v = getattr(self, name)
            if not (_finite(v) and v >= 0 and abs(v / self.block_s - round(v / self.block_s)) < _STEP_TOL):
                raise ValueError(f"GaitTransitionExperiment.{name} = {v!r}; allowed: a whole "
                                 f"number of blocks of block_s = {self.block_s} s")
        if self.open_loop_s + self.ramp_s <= 0:
            raise ValueError("GaitTransitionExperiment: open_loop_s + ramp_s must be > 0")
        if not (_finite(self.crossfade_s) and 0 <= self.crossfade_s < self.block_s):
            raise ValueError(f"GaitTransitionExperiment.crossfade_s = {self.crossfade_s!r}; "
                             f"allowed: [0, block_s = {self.block_s})")
        seq = self.test_sequence
        if len(seq) < 2 or any(i not in (0, 1) for i in seq) or any(
                a == b for a, b in zip(seq, seq[1:], strict=False)):
            raise ValueError(f"GaitTransitionExperiment.test_sequence = {seq!r}; allowed: >= 2 "
                             "gait indices in {0, 1}, alternating")
        if self.test_segment_s < 4.0:
            raise ValueError(f"GaitTransitionExperiment.test_segment_s = {self.test_segment_s}; "
                             "allowed: >= 4 s (a few cycles before and after each switch)")
        for name, lo in (("window_cycles", 1.0), ("hop_cycles", 1e-3), ("hold_cycles", 0.0),
                         ("phase_tol_deg", 0.0)):
            v = getattr(self, name)
            if not (_finite(v) and v >= lo):
                raise ValueError(f"GaitTransitionExperiment.{name} = {v!r}; allowed: >= {lo}")

    @property
    def learning_s(self) -> float:
        return self.open_loop_s + self.ramp_s

    @property
    def level_names(self) -> dict[str, float]:
        return {g: float(v) for g, v in zip(self.gaits, self.control_values, strict=True)}

    @property
    def trained_range(self) -> tuple[float, float]:
        return float(min(self.control_values)), float(max(self.control_values))

    def train_schedule(self) -> ControlSchedule:
        """Alternating blocks, ending on the test's first gait (the test then continues it)."""
        n = int(round(self.learning_s / self.block_s))
        first = self.test_sequence[0]
        order = [(first + n - 1 - k) % 2 for k in range(n)]
        return ControlSchedule.from_levels([self.gaits[i] for i in order], self.block_s,
                                           level_names=self.level_names,
                                           trained_range=self.trained_range)

    def test_schedule(self) -> ControlSchedule:
        return ControlSchedule.from_levels([self.gaits[i] for i in self.test_sequence],
                                           self.test_segment_s, level_names=self.level_names,
                                           trained_range=self.trained_range)


@dataclass
class GaitTransitionResult:
    experiment: GaitTransitionExperiment
    seeds: list[int]
    learning: pd.DataFrame
    test: pd.DataFrame
    phase: pd.DataFrame  # sliding-window FL-FR of readout and target, per seed
    switches: pd.DataFrame  # one row per (seed, switch)
    weights: np.ndarray
    target_fl_fr_deg: dict[str, float] = field(default_factory=dict)
    status: dict[str, str] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)


def sliding_fl_fr_deg(signals: np.ndarray, fs: float, freq_hz: float, window_s: float,
                      hop_s: float) -> pd.DataFrame:
    """FL-FR phase lag (degrees, [0, 360)) of ``signals[T, 4]`` in sliding windows at
    ``freq_hz``; one row per window: ``t_start_s``, ``t_end_s``, ``fl_fr_deg`` (NaN if flat)."""
    x = np.asarray(signals, dtype=float)
    win, hop = int(round(window_s * fs)), max(1, int(round(hop_s * fs)))
    if x.ndim != 2 or x.shape[1] != 4 or win < 16 or win > len(x):
        raise ValueError(f"signals {x.shape} and window_s = {window_s}: need [T, 4] with "
                         f"16 <= window ({win} samples) <= T")
    rows = []
    for s in range(0, len(x) - win + 1, hop):
        w = x[s: s + win]
        flat = np.ptp(w[:, :2], axis=0).min() < 1e-9
        ph = float("nan") if flat else metrics.phase_difference_deg(w[:, 0], w[:, 1], fs, freq_hz)
        rows.append({"t_start_s": s / fs, "t_end_s": (s + win) / fs, "fl_fr_deg": ph})
    return pd.DataFrame(rows)


def switch_metrics(readout: np.ndarray, upright: np.ndarray, sched: ControlSchedule,
                   target_fl_fr: Mapping[str, float], freq_hz: Mapping[str, float],
                   exp: GaitTransitionExperiment) -> list[dict[str, Any]]:
    """Per switch of one learner's test (``readout[T, 4]``, ``upright[T]`` from the test's
    start): FL-FR before/after against the gaits' targets, cycles to switch, uprightness."""
    bounds = sched.boundaries_s
    names = [b[0] for b in sched.blocks]
    out = []
    nan = float("nan")
    T = len(readout)
    for i in range(1, len(names)):
        old, new = names[i - 1], names[i]
        t_sw, t_end = bounds[i], bounds[i + 1]
        f_new, f_old = freq_hz[new], freq_hz[old]
        win_new, win_old = exp.window_cycles / f_new, exp.window_cycles / f_old
        row = {"switch": i, "from": old, "to": new, "t_switch_s": float(t_sw),
               "target_from_deg": target_fl_fr[old], "target_to_deg": target_fl_fr[new]}
        a = int(round((t_sw - win_old) * FS_HZ))
        if a < 0 or int(round(t_end * FS_HZ)) > T:
            row.update(before_deg=nan, after_deg=nan, before_err_deg=nan, after_err_deg=nan,
                       cycles_to_switch=nan, freq_after_hz=nan, switched=False, upright_min=nan)
            out.append(row)
            continue
        before = _phase_or_nan(readout[a: int(round(t_sw * FS_HZ))], f_old)
        half = int(round((t_sw + (t_end - t_sw) / 2) * FS_HZ))
        after = _phase_or_nan(readout[half: int(round(t_end * FS_HZ))], f_new)
        fl = readout[half: int(round(t_end * FS_HZ)), 0]
        f_after = float(metrics.dominant_frequency_hz(fl, FS_HZ)) if np.ptp(fl) > 1e-9 else nan
        rhythmic = math.isfinite(f_after) and abs(f_after - f_new) <= SWITCH_FREQ_TOL_REL * f_new
        # windows centred at t_sw + j hop: a step change is found where the window's centre
        # passes it (a window starting at the switch would call it early by half a window)
        c0 = max(0, int(round((t_sw - win_new / 2) * FS_HZ)))
        seg = readout[c0: int(round(t_end * FS_HZ))]
        sl = sliding_fl_fr_deg(seg, FS_HZ, f_new, win_new, exp.hop_cycles / f_new)
        ok = metrics.circular_distance_deg(sl["fl_fr_deg"].to_numpy(), target_fl_fr[new]) \
            <= exp.phase_tol_deg
        ok = ok & np.isfinite(sl["fl_fr_deg"].to_numpy())
        n_hold = max(2, int(round(exp.hold_cycles / exp.hop_cycles)))
        run = np.convolve(ok.astype(int), np.ones(n_hold, dtype=int), "valid") == n_hold \
            if len(ok) >= n_hold else np.zeros(0, dtype=bool)
        held = np.flatnonzero(run)
        cycles = float(held[0] * exp.hop_cycles) if held.size else nan
        row.update(
            before_deg=before, after_deg=after,
            before_err_deg=float(metrics.circular_distance_deg(before, target_fl_fr[old])),
            after_err_deg=float(metrics.circular_distance_deg(after, target_fl_fr[new])),
            cycles_to_switch=cycles, freq_after_hz=f_after,
            # switched: the new relation was reached, held, and is there in the second half,
            # on a readout that oscillates at the gait's frequency (a noisy readout's FL-FR
            # wanders and can cross the band by chance)
            switched=bool(held.size) and rhythmic and bool(metrics.circular_distance_deg(
                after, target_fl_fr[new]) <= exp.phase_tol_deg),
            upright_min=float(np.min(upright[int(round(t_sw * FS_HZ)): int(round(t_end * FS_HZ))])))
        out.append(row)
    return out


def transition_summary(switches: pd.DataFrame) -> pd.DataFrame:
    """One row per seed of :func:`switch_metrics` rows (``switches`` with a ``seed`` column):
    switches done, done within :data:`SWITCH_MAX_CYCLES` cycles, upright throughout, and
    ``works`` (issue 6): every switch done within 5 cycles and the robot upright."""
    rows = []
    for seed, d in switches.groupby("seed", sort=True):
        fast = d["switched"].astype(bool) & (d["cycles_to_switch"] <= SWITCH_MAX_CYCLES)
        up = bool((d["upright_min"].to_numpy(float) >= UPRIGHT_MIN).all())
        rows.append({"seed": seed, "switches": int(len(d)),
                     "switched": int(d["switched"].astype(bool).sum()),
                     "switched_within_5_cycles": int(fast.sum()),
                     "max_after_err_deg": float(d["after_err_deg"].max()),
                     "upright": up, "works": bool(fast.all() and up)})
    return pd.DataFrame(rows)


def _phase_or_nan(x: np.ndarray, f: float) -> float:
    if len(x) < 16 or np.ptp(x[:, :2], axis=0).min() < 1e-9:
        return float("nan")
    return metrics.phase_difference_deg(x[:, 0], x[:, 1], FS_HZ, f)


def gait_transition(exp: GaitTransitionExperiment, seeds: Sequence[int], *, progress: bool = True
                    ) -> GaitTransitionResult:
    """Learn both gaits under the control input for every seed in one batch, then switch."""
    gs = {g: gaits.load_gait(gaits.gait_path(g)) for g in exp.gaits}
    cfgs = {g.cpg_config for g in gs.values()}
    if len(cfgs) != 1:
        raise ValueError(f"gaits {exp.gaits} use different CPG configs {cfgs}; allowed: one")
    config = cfgs.pop()
    loop = ClosedLoop(exp.loop, seeds)
    train, test = exp.train_schedule(), exp.test_schedule()
    blocks = [(gs[name].params, d) for name, d in train.blocks + test.blocks]
    tg = piecewise_cpg_targets(blocks, config=config, crossfade_s=exp.crossfade_s).targets_deg
    state, tr_l, learning, status, timing = _learn(loop, exp, train, tg, "gait transition",
                                                   progress)
    n_learn = train.total_steps
    # the gaits' own FL-FR and frequency, measured on their targets (30 s, after 2 s)
    ref_fl_fr, ref_f = {}, {}
    for name, g in gs.items():
        t = g.targets(32.0)[int(2 * FS_HZ):]
        ref_f[name] = float(metrics.dominant_frequency_hz(t[:, 0], FS_HZ))
        ref_fl_fr[name] = metrics.phase_difference_deg(t[:, 0], t[:, 1], FS_HZ, ref_f[name])
    test_frame, phase_rows, rows = pd.DataFrame(), [], []
    if tr_l.status == "ok":
        test_frame = _free_test(loop, state, tg[n_learn:], test, exp.trained_range, status,
                                timing, "gait transition: test" if progress else False)
        f_mid = float(np.mean(list(ref_f.values())))
        for b, seed in enumerate(loop.seeds):
            fb = test_frame[test_frame["learner"] == b]
            y = fb[[f"readout_{leg}" for leg in LEGS]].to_numpy()
            t = fb[[f"target_{leg}" for leg in LEGS]].to_numpy()
            for kind, sig in (("readout", y), ("target", t)):
                if len(sig) >= int(round(exp.window_cycles / f_mid * FS_HZ)):
                    sl = sliding_fl_fr_deg(sig, FS_HZ, f_mid, exp.window_cycles / f_mid,
                                           exp.hop_cycles / f_mid)
                    sl["seed"], sl["signal"] = seed, kind
                    phase_rows.append(sl)
            for row in switch_metrics(y, fb["torso_upright"].to_numpy(), test, ref_fl_fr, ref_f,
                                      exp):
                rows.append({"seed": seed, "status": status["test"], **row})
    return GaitTransitionResult(
        exp, list(loop.seeds), learning, test_frame,
        pd.concat(phase_rows, ignore_index=True) if phase_rows else pd.DataFrame(),
        pd.DataFrame(rows), state.rls.w.numpy().copy(), ref_fl_fr, status, timing)


def cached_gait_transition(exp: GaitTransitionExperiment, seeds: Sequence[int],
                           progress: bool = True) -> GaitTransitionResult:
    cfg = {"experiment": dataclasses.asdict(exp), "seeds": [int(s) for s in seeds],
           "gait_files": {g: gait_fingerprint(g) for g in exp.gaits}}
    return cached("gait_transition", cfg, lambda: gait_transition(exp, seeds, progress=progress),
                  version=VERSION)


__all__ = [
    "ControlSchedule", "flag_out_of_range", "PiecewiseTargets", "piecewise_cpg_targets",
    "SpeedControlExperiment", "SpeedControlResult", "speed_control", "cached_speed_control",
    "level_metrics", "speed_summary", "GaitTransitionExperiment", "GaitTransitionResult",
    "gait_transition", "cached_gait_transition", "sliding_fl_fr_deg", "switch_metrics",
    "transition_summary", "control_reservoir", "control_loop", "reservoir_preset_name",
    "TRAINED_TOL_REL", "UNSEEN_TOL_REL", "FREQ_R2_MIN", "SWITCH_TOL_DEG", "SWITCH_FREQ_TOL_REL",
    "SWITCH_MAX_CYCLES",
]
