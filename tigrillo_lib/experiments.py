"""One function per paper result: learn a gait through the body, then test it.

Paper §3.1 (walking, bounding) with SPEC §6's measurements. Heavy work happens here and is
cached (:func:`tigrillo_lib.infra.cache.cached`); the notebooks call these functions, measure and
plot.

The protocol of :func:`train_and_test`, for B seeds at once (one learner each):

1. Learning: ``open_loop_s`` (F = 0, RLS on) then ``ramp_s`` (F 0 -> 0.95, RLS on), on the
   gait's CPG targets at 50 Hz (paper: 40 s + 40 s).
2. Free-running test: ``test_s`` with F = 1, RLS off, no teacher, continuing from the end of
   learning (the body and the network as learning left them).
3. From the same point (a snapshot), the robustness tests: a push, and a flip onto the back
   for 3 s then righted (paper §3.1); and the control "sensors cut" (sensor DC held at 0).
4. The reference: the target CPG played open loop on the same body for ``test_s`` from the
   home pose (the distance the closed loop is compared with).

With ``GaitExperiment.target_lowpass_hz`` (beyond the paper; study 09, Part II) the target taught,
tested against and played as the reference is the CPG through a causal low-pass
(:func:`band_limited`); the free runs are then also measured against the CPG itself (the
columns ending ``_vs_cpg``).

Metrics, per seed (SPEC §6): the readout's dominant frequency against the target's,
phase-aligned NRMSE of readout against target (one lag over the whole free run, and one per
window of 3 target cycles), the gait's phase relations (FL-FR, FL-HL,
FL-HR) against the target's, the forward distance against the open-loop CPG's (and the
planar displacement, the stride-averaged path and the displacement along the first cycle's
heading against its), uprightness,
and cycles until the gait returns after each disturbance.
"""

from __future__ import annotations

import dataclasses
import math
import operator
import tempfile
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple, TypeVar

import numpy as np
import pandas as pd

from tigrillo_lib import cpg, loop
from tigrillo_lib.infra import checks
from tigrillo_lib.infra.cache import cached, family
from tigrillo_lib.infra.io import gait_fingerprint_json, write_json

from . import force, gaits, metrics
from .loop import (
    LOOP_DT_S,
    ClosedLoop,
    Disturbance,
    Flip,
    LoopConfig,
    Push,
    Trace,
    check_within_run,
    disturbance_from_dict,
    disturbance_to_dict,
    free_run_arrays,
    schedule_arrays,
    steps,
)
from .sensors import SensorConfig
from .snn.reservoir import MONITOR, ReservoirConfig

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("experiments", 1, loop.VERSION, gaits.VERSION, metrics.VERSION, force.VERSION)

FS_HZ = cpg.SAMPLE_HZ
LEG_COLS = cpg.LEGS
#: Tolerances of the "works" criteria (issue 5, SPEC §6).
FREQ_TOL_REL = 0.05
NRMSE_MAX = 0.35
DISTANCE_RATIO_MIN = 0.6
PHASE_TOL_DEG = 30.0
UPRIGHT_MIN = math.cos(math.radians(60.0))  # fallen: torso z axis more than 60° from vertical
#: A disturbed gait has recovered when it is back within this many cycles.
RECOVERY_CYCLES_MAX = 5.0
#: Windows of the windowed NRMSE (``metrics.windowed_nrmse``), in target cycles.
NRMSE_WINDOW_CYCLES = 3.0
#: The start of every free-running test (and of the open-loop reference) left unmeasured.
TRANSIENT_S = 2.0
#: Order of the causal Butterworth low-pass of a band-limited target (:func:`band_limited`).
TARGET_FILTER_ORDER = 3


#: The durations of the authors' learning phases (SPEC §3b, their template): 10^3.87 = 7413
#: loop steps each, open loop then mixing (paper: 40 s + 40 s). Not a preset's: a notebook
#: measures both durations with every preset (``GaitExperiment(open_loop_s=CODE_LEARNING_S,
#: ramp_s=CODE_LEARNING_S)``).
CODE_LEARNING_STEPS = 7413
CODE_LEARNING_S = round(CODE_LEARNING_STEPS * LOOP_DT_S, 9)  # 148.26 s


@dataclass(frozen=True)
class Preset:
    """A named closed loop: overrides of the defaults (the paper's reading, SPEC §3-4) for
    each part of a :class:`~tigrillo_lib.loop.LoopConfig`, field name -> value.

    ``reservoir``: :class:`~tigrillo_lib.snn.reservoir.ReservoirConfig` fields, checked when
    a reservoir is built (:func:`reservoir_preset`; a preset may name fields a branch of the
    reservoir adds); ``rls``, ``sensors``: :class:`~tigrillo_lib.force.RLSConfig`,
    :class:`~tigrillo_lib.sensors.SensorConfig` fields; ``loop``: ``LoopConfig``'s own fields
    (not its parts). Those three are checked, names and values, when the preset is made. The
    mappings are read-only. :func:`preset_loop` (and :func:`condition_loop`) builds the loop."""

    reservoir: Mapping[str, Any] = field(default_factory=dict)
    rls: Mapping[str, Any] = field(default_factory=dict)
    sensors: Mapping[str, Any] = field(default_factory=dict)
    loop: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self):
        parts = (("rls", force.RLSConfig), ("sensors", SensorConfig), ("loop", LoopConfig),
                 ("reservoir", None))
        for part, cls in parts:
            values = getattr(self, part)
            if not isinstance(values, Mapping) or not all(isinstance(k, str) for k in values):
                raise ValueError(f"Preset.{part} = {values!r}; allowed: a mapping of field "
                                 "names to values")
            if cls is not None:
                allowed = {f.name for f in dataclasses.fields(cls)} - _LOOP_PARTS
                unknown = sorted(set(values) - allowed)
                if unknown:
                    raise ValueError(f"Preset.{part} sets {unknown}; allowed: fields of "
                                     f"{cls.__name__}: {sorted(allowed)}")
            object.__setattr__(self, part, MappingProxyType(dict(values)))
        # the values, as the parts check them (a small default reservoir: a preset's reservoir
        # fields are checked where a reservoir is built)
        self.loop_config(ReservoirConfig(n_populations=1, neurons_per_population=2,
                                         neurons_per_input=1))

    def as_dict(self) -> dict[str, dict[str, Any]]:
        """The overrides as plain JSON values, part -> field -> value (a results file's record
        of the preset; parameter sets as dicts, infinities as "inf" strings, as
        ``LoopConfig.as_dict``)."""
        from tigrillo_lib.infra.cache import to_jsonable

        return {part: loop._json_safe(to_jsonable(dict(getattr(self, part))))
                for part in ("reservoir", "rls", "sensors", "loop")}

    def loop_config(self, reservoir: ReservoirConfig, **loop_fields) -> LoopConfig:
        """The loop of this preset around ``reservoir``; ``loop_fields`` (``LoopConfig``'s own
        fields, say ``monitor_filter_hz``) override the preset's."""
        unknown = sorted(set(loop_fields) & _LOOP_PARTS)
        if unknown:
            raise ValueError(f"loop fields {unknown}: the preset's parts are not overridden "
                             "here; allowed: LoopConfig's own fields")
        return LoopConfig(reservoir=reservoir, rls=force.RLSConfig(**self.rls),
                          sensors=SensorConfig(**self.sensors), **{**self.loop, **loop_fields})


#: ``LoopConfig``'s fields that are parts of their own (a :class:`Preset` sets them by part).
_LOOP_PARTS = frozenset({"reservoir", "rls", "sensors"})


#: Former preset names, each the name it became; kept for one release, with a FutureWarning.
PRESET_ALIASES: Mapping[str, str] = MappingProxyType({"spec": "paper"})


def preset_name(name: Any) -> Any:
    """``name`` as a preset is now named: a former name (:data:`PRESET_ALIASES`, ``"spec"``)
    becomes its new one with a ``FutureWarning`` that names it; anything else is returned as
    it is (it is checked where it is used)."""
    new = PRESET_ALIASES.get(name) if isinstance(name, str) else None
    if new is None:
        return name
    warnings.warn(f"reservoir preset {name!r} is deprecated and goes in the next release: it "
                  f"is now {new!r} (the paper's tables, SPEC §3); use {new!r}",
                  FutureWarning, stacklevel=3)
    return new


class _Presets(Mapping):
    """A read-only ``{name: view(value)}`` of the presets under their names; a former name
    (:data:`PRESET_ALIASES`) is still found, with a ``FutureWarning`` naming the new one, but
    is not listed."""

    def __init__(self, items: Mapping[str, Any], view=None):
        self._items = dict(items)
        self._view = view

    def __getitem__(self, name):
        value = self._items[preset_name(name)]
        return value if self._view is None else self._view(value)

    def __contains__(self, name):
        return isinstance(name, str) and PRESET_ALIASES.get(name, name) in self._items

    def __iter__(self):
        return iter(self._items)

    def __len__(self):
        return len(self._items)

    def __repr__(self):
        return f"{type(self).__name__}({self._items!r})"


#: The closed loops the notebooks compare, each named for where its numbers come from. Every
#: number not listed is the default: the paper's reading of SPEC §3 (reservoir) and §4
#: (interface and learning).
#:
#: - ``"paper"`` (formerly ``"spec"``): the paper's tables, SPEC §3 and §4 as written: noise SD
#:   2 nA on every neuron redrawn every 1 ms, sensor DC 0.04 nA per unit, inter-population
#:   synapses p 0.3 exp(-D^2) of w_res nA (w_res at spectral radius 1.15, about 65 pA each),
#:   delays 100 ms, E -> I / I -> E p 0.1, monitors tau_m 30 ms; teacher N(0, 2 deg^2), sensor
#:   impulses U(-0.5, 0.5) + N(0, 0.05^2), the command mixing the readout before the RLS
#:   update, alpha 50. Measured (notebooks 04-05 and 08): the free membrane noise (SD ~39 mV
#:   against a 15 mV threshold gap) swamps the sensor signal (sensor population rate R^2 on
#:   its DC 0.005-0.24), the effective rate coupling has spectral radius ~0.04 (no
#:   recurrence, no memory), and the monitor state predicts the targets with held-out R^2 ~0.
#:   FORCE cannot learn from it. (The numbers SPEC §3 marks "code" are the defaults of the
#:   authors' brain script, which the script itself then overrode: ``"code"``.)
#: - ``"code"``: the authors' network, SPEC §3b, every row of its table (the overrides of
#:   their brain script, not tuned by us): inter-population p 0.3 exp(-(D / 6.15)^2)
#:   (``inter_length_scale``, ``p_inter_max``); spectral radius 4.13; intra-population E -> E
#:   p 0.59 of +0.1 nA; E -> I p 0.03 and I -> E p 0.01, +-1 nA; inter-population delays
#:   uniform 1-10 ms, one per population pair (``inter_delay_per_pair``); monitor (and so
#:   readout) tau_m 80 ms; noise SD 2 nA every 1 ms on reservoir excitatory and sensor
#:   neurons only, and one extra noise-only input population (``n_noise_inputs``); sensor DC
#:   0.04 nA per unit as the paper. The loop: teacher ``target + 2 randn`` (variance 4 deg^2),
#:   sensor impulses (probability 0.01) U(-0.5, 4.5) + N(0, 0.01^2), the command mixing the
#:   readout after the RLS update, alpha 10. Not in the preset: the learning durations
#:   (:data:`CODE_LEARNING_S`), the neuron's precise spike timing (``iaf_psc_exp_ps``) and the
#:   5 ms monitor sampling, whose last sample of a step is the state the loop reads anyway.
#:   The reservoir fields are those of issue #42's reservoir; until a ReservoirConfig has
#:   them, building this preset's reservoir raises a ValueError naming them.
#: - ``"tuned"``: noise SD 0.2 nA (the paper's "SD 2" read as 0.2 nA: the level at which its
#:   own claims hold, sensor populations that "closely reflect the sensor stream"), sensor DC
#:   0.4 nA per unit, and inter-population synapses of 10 w_res nA (the paper gives no weight
#:   scale; x10 brings the effective coupling radius to ~0.5, so the 100 ms delays hold a
#:   memory). Everything else as ``"paper"``. Not the paper's numbers, nor the authors' code:
#:   a deviation of ours, stated as such.
PRESETS: Mapping[str, Preset] = _Presets({
    "paper": Preset(),
    "code": Preset(
        reservoir={
            "inter_length_scale": 6.15, "p_inter_max": 0.3, "spectral_radius": 4.13,
            "p_exc_to_exc": 0.59, "w_exc_to_exc_pA": 100.0,
            "p_exc_to_inh": 0.03, "p_inh_to_exc": 0.01,
            "w_exc_to_inh_pA": 1000.0, "w_inh_to_exc_pA": -1000.0,
            "inter_delay_ms": (1.0, 10.0), "inter_delay_per_pair": True,
            "monitor": dataclasses.replace(MONITOR, tau_m_ms=80.0),
            "noise_on": "excitatory_and_sensors", "n_noise_inputs": 1,
            "noise_sd_pA": 2000.0, "noise_dt_ms": 1.0, "sensor_dc_pA_per_unit": 40.0},
        rls={"alpha": 10.0},
        sensors={"impulse_prob": 0.01, "impulse_low": -0.5, "impulse_high": 4.5,
                 "impulse_gauss_sd": 0.01},
        loop={"teacher_noise_var_deg2": 4.0, "command_readout": "after_update"}),
    "tuned": Preset(reservoir={"noise_sd_pA": 200.0, "sensor_dc_pA_per_unit": 400.0,
                               "inter_weight_pA_per_unit": 10000.0}),
})

#: Each preset's reservoir fields, ``PRESETS[name].reservoir`` as a new plain dict on every
#: look-up (JSON-able for ``"paper"`` and ``"tuned"``; the code's monitor is a ``LIFParams``).
RESERVOIR_PRESETS: Mapping[str, dict[str, Any]] = _Presets(PRESETS, lambda p: dict(p.reservoir))


def _preset(name: Any, where: str = "reservoir preset") -> Preset:
    if name not in PRESETS:
        raise ValueError(f"{where} = {name!r}; allowed: {sorted(PRESETS)}")
    return PRESETS[name]


def reservoir_preset(name: str, **overrides) -> ReservoirConfig:
    """The reservoir of preset ``name`` (:data:`PRESETS`) as a ``ReservoirConfig``, with field
    overrides. Built when called: a preset's fields are checked here, and one naming fields
    this ``ReservoirConfig`` lacks raises a ValueError that names them."""
    name = preset_name(name)
    preset = _preset(name)
    fields = {**preset.reservoir, **overrides}
    known = {f.name for f in dataclasses.fields(ReservoirConfig)}
    for what, names in ((f"reservoir preset {name!r} sets", preset.reservoir),
                        ("reservoir overrides", overrides)):
        missing = sorted(set(names) - known)
        if missing:
            raise ValueError(f"{what} {missing}, which are not ReservoirConfig fields here; "
                             f"allowed: {sorted(known)}")
    return ReservoirConfig(**fields)


def preset_loop(name: str, reservoir: ReservoirConfig | None = None, **loop_fields) -> LoopConfig:
    """The closed loop of preset ``name`` (:data:`PRESETS`): its RLS, sensor and loop settings
    around ``reservoir`` (default: :func:`reservoir_preset` of ``name``); ``loop_fields``
    are ``LoopConfig``'s own fields (say ``monitor_filter_hz``), over the preset's."""
    name = preset_name(name)
    preset = _preset(name)
    return preset.loop_config(reservoir_preset(name) if reservoir is None else reservoir,
                              **loop_fields)


class Condition(NamedTuple):
    """A closed loop's condition as a frozen object: the preset (:data:`PRESETS`: the
    reservoir and the loop's settings) and the settings the notebooks vary. Every function
    that takes a condition takes this or its shorthand, ``"<preset>[+lp<Hz>][+s<Hz>][+hip]"``
    (:func:`parse_condition`; :attr:`name` gives it back). Build one with :meth:`make` to
    have it checked (a former preset name, ``"spec"``, becomes its new one, ``"paper"``,
    with a FutureWarning)."""

    preset: str
    monitor_filter_hz: float | None = None  # "+lp<Hz>": LoopConfig.monitor_filter_hz
    sensor_filter_hz: float | None = None  # "+s<Hz>": SensorConfig.cutoff_hz (None: SPEC's 3 Hz)
    joint: str = "knee"  # "+hip": SensorConfig.joint

    @classmethod
    def make(cls, preset: str, monitor_filter_hz: float | None = None,
             sensor_filter_hz: float | None = None, joint: str = "knee") -> Condition:
        """A checked condition: a known preset (a former name as its new one), cutoffs None
        or finite and > 0 Hz, joint ``"knee"`` or ``"hip"`` (the cutoffs' upper bounds are
        the loop's to check)."""
        preset = preset_name(preset)
        _preset(preset, "Condition.preset")
        for attr, v in (("monitor_filter_hz", monitor_filter_hz),
                        ("sensor_filter_hz", sensor_filter_hz)):
            if v is not None and not (isinstance(v, int | float) and not isinstance(v, bool)
                                      and math.isfinite(v) and v > 0):
                raise ValueError(f"Condition.{attr} = {v!r}; allowed: None or a finite "
                                 "number > 0 Hz")
        if joint not in ("knee", "hip"):
            raise ValueError(f"Condition.joint = {joint!r}; allowed: 'knee', 'hip'")
        return cls(preset, None if monitor_filter_hz is None else float(monitor_filter_hz),
                   None if sensor_filter_hz is None else float(sensor_filter_hz), joint)

    @property
    def name(self) -> str:
        """The shorthand that parses back to this condition, e.g. ``"tuned+lp3+s2+hip"``."""
        out = self.preset
        if self.monitor_filter_hz is not None:
            out += f"+lp{self.monitor_filter_hz:g}"
        if self.sensor_filter_hz is not None:
            out += f"+s{self.sensor_filter_hz:g}"
        return out + ("+hip" if self.joint == "hip" else "")


_CONDITION_HELP = ("'<preset>' followed by any of '+lp<Hz>' (the monitors' low-pass), "
                   "'+s<Hz>' (the sensor path's low-pass) and '+hip' (sensors on the hips), "
                   "e.g. 'tuned+lp3' or 'tuned+lp3+s2+hip'")


_CUTOFF_TOKENS = {"lp": "monitor_filter_hz", "s": "sensor_filter_hz"}


def parse_condition(name: str | Condition) -> Condition:
    """A condition name, ``"<preset>"`` and optional ``+``-joined settings, as a
    :class:`Condition` (it unpacks as ``(preset, monitor cutoff, ...)``); a
    :class:`Condition` is checked (:meth:`Condition.make`) and returned:

    - ``+lp<Hz>``: the monitor state low-passed at that cutoff before the readout
      (``LoopConfig.monitor_filter_hz``; notebook 05's deviation);
    - ``+s<Hz>``: the sensor path's low-pass at that cutoff (``SensorConfig.cutoff_hz``,
      SPEC: 3 Hz; study 09 section 11);
    - ``+hip``: the sensors read the hips (``SensorConfig.joint``; FINDINGS §2, study 09 Part III).

    E.g. ``"tuned+lp3"``, ``"tuned+lp3+s2+hip"``, ``"code+lp3"``. A former preset name
    (``"spec"``) becomes its new one (``"paper"``) with a FutureWarning; the preset is
    checked where it is used (:func:`reservoir_preset`), the cutoffs by ``LoopConfig`` and
    ``SensorConfig``."""
    if isinstance(name, Condition):
        return Condition.make(*name)
    if not isinstance(name, str):
        raise ValueError(f"condition = {name!r}; allowed: a Condition or a name, "
                         f"{_CONDITION_HELP}")
    preset, *settings = name.split("+")
    found: dict[str, Any] = {}
    for token in settings:
        head = token.rstrip("0123456789.")
        key = "joint" if token == "hip" else _CUTOFF_TOKENS.get(head)
        try:
            if key is None or key in found:
                raise ValueError
            found[key] = "hip" if key == "joint" else float(token[len(head):])
        except ValueError:
            raise ValueError(f"condition = {name!r}; allowed: {_CONDITION_HELP}; presets "
                             f"{sorted(PRESETS)}") from None
    return Condition(preset_name(preset), **found)


def deviation(condition: str | None) -> str:
    """What a verdict row's ``deviation`` says of a condition label (``"tuned+lp3"``, notebook
    05's ``"tuned+lp4 r120"``): ``"—"`` for none or the paper's, else the preset and loop it
    changes, with the monitors' low-pass named."""
    if condition is None or condition == "paper":
        return "—"
    return f"preset and loop of {condition}" + (" (the monitors low-passed)" if "+lp" in condition
                                                else "")


def condition_loop(name: str | Condition, gait: str | None = None, target_lowpass_hz: float | None = None,
                   **reservoir_overrides) -> LoopConfig:
    """The closed loop of a named condition (:func:`parse_condition`): the preset's loop
    (:func:`preset_loop`: its reservoir, ``reservoir_overrides`` going to
    :func:`reservoir_preset`, and its RLS, sensor and loop settings), the monitors' and the
    sensor path's low-pass cutoffs, and the sensed joint. With ``+hip`` the hips' map to the
    knees' range is the one of ``gait`` (taught ``target_lowpass_hz``; :func:`hip_sensor_map`),
    so ``gait`` is then required."""
    cond = parse_condition(name)
    loop = preset_loop(cond.preset, reservoir_preset(cond.preset, **reservoir_overrides),
                       monitor_filter_hz=cond.monitor_filter_hz)
    if cond.sensor_filter_hz is not None:
        loop = dataclasses.replace(loop, sensors=dataclasses.replace(
            loop.sensors, cutoff_hz=cond.sensor_filter_hz))
    if cond.joint == "hip":
        if gait is None:
            raise ValueError(f"condition = {name!r} senses the hips, whose map to the knees' "
                             "range is fixed per gait: give gait= (a name or gait file)")
        hip = hip_sensor_map(gait, loop, target_lowpass_hz)
        loop = dataclasses.replace(loop, sensors=dataclasses.replace(
            loop.sensors, joint="hip", hip_gain=hip["hip_gain"],
            hip_shift_deg=hip["hip_shift_deg"]))
    return loop


#: The span of the teacher played open loop that :func:`hip_sensor_map` measures (seconds
#: from home; the first 20 s let the body settle into the gait).
HIP_MAP_SPAN_S = (20.0, 40.0)


#: The network of a loop that only plays a target open loop (F = 0: the network does not act
#: on the body, so a small one keeps the run short).
PLAY_RESERVOIR = ReservoirConfig(n_populations=8, neurons_per_population=10, neurons_per_input=8)


def _play_open_loop(gait: str, play: LoopConfig, duration_s: float,
                    target_lowpass_hz: float | None) -> tuple[np.ndarray, Trace]:
    """The gait's target (the CPG, or band-limited at ``target_lowpass_hz``) played open loop
    from home for ``duration_s`` on one body of ``play`` (F = 0, no learning): the sensor
    values of home ``[1, 4]`` (what drives step 0's network window) and the run's trace."""
    g = gaits.load_gait(gait_file(gait))
    n = steps(duration_s)
    targets = gait_targets(g, n, lowpass_hz=target_lowpass_hz)  # [n + 1, 4]
    ol = ClosedLoop(play, [0])
    state = ol.reset()
    _, tr = ol.run(state, targets, np.zeros(n), np.zeros(n, dtype=bool), progress=False)
    return state.sensor_values.numpy()[:1], tr


def hip_sensor_map(gait: str, loop: LoopConfig | None = None,
                   target_lowpass_hz: float | None = None,
                   span_s: tuple[float, float] = HIP_MAP_SPAN_S) -> dict[str, Any]:
    """The per-leg map of a hip angle onto the knee's range for ``gait`` (beyond the paper;
    ``SensorConfig.joint = "hip"``).

    The gait's targets (the CPG, or band-limited at ``target_lowpass_hz``, without the
    teacher's noise) are played open loop on the body of ``loop`` (default: the ``paper`` loop)
    from home, and each leg's knee and hip angles measured over ``span_s``: their means
    ``knee_mean_deg``, ``hip_mean_deg`` and SDs ``knee_sd_deg``, ``hip_sd_deg``. The map
    ``knee-equivalent = hip_shift_deg + hip_gain * hip`` with ``hip_gain = knee SD / hip SD``
    and ``hip_shift_deg = knee mean - hip_gain * hip mean`` gives the hip signal the knee's
    mean and SD there, so the sensor path (its offset, scale and leg map are the knees')
    drives the sensor populations over the range the knees would. Returns those per-leg
    tuples (leg order [FL, FR, HL, HR]). Cached (a 40 s run of one body and network)."""
    loop = LoopConfig() if loop is None else loop
    t0, t1 = (float(t) for t in span_s)
    if not (math.isfinite(t0) and math.isfinite(t1) and 0 <= t0 and t1 - t0 >= 2.0):
        raise ValueError(f"span_s = {span_s!r}; allowed: (start, end) in seconds, start >= 0 and "
                         "end at least 2 s after start")
    if target_lowpass_hz is not None:
        _check_cutoff(target_lowpass_hz, "target_lowpass_hz")
    # the sensors' own settings do not matter here, and the body variant does
    play = LoopConfig(reservoir=PLAY_RESERVOIR, body_variant=dict(loop.body_variant))
    cfg = {"gait_file": gait_fingerprint(gait), "loop": play.as_dict(),
           "target_lowpass_hz": target_lowpass_hz, "span_s": [t0, t1]}

    def measure() -> dict[str, Any]:
        _, tr = _play_open_loop(gait, play, t1, target_lowpass_hz)
        f = tr.frame[tr.frame["time_s"] >= t0]
        knee, hip = (f[[f"{j}_{leg}" for leg in LEG_COLS]].to_numpy() for j in ("knee", "hip"))
        out = {"knee_mean_deg": knee.mean(0), "knee_sd_deg": knee.std(0),
               "hip_mean_deg": hip.mean(0), "hip_sd_deg": hip.std(0)}
        if not (out["hip_sd_deg"] > 1e-6).all():
            raise ValueError(f"gait {gait!r}: a hip barely moves under the teacher "
                             f"(SD {out['hip_sd_deg'].round(4).tolist()} deg); no map to the knees")
        gain = out["knee_sd_deg"] / out["hip_sd_deg"]
        out["hip_gain"], out["hip_shift_deg"] = gain, out["knee_mean_deg"] - gain * out["hip_mean_deg"]
        return {k: tuple(round(float(x), 6) for x in v) for k, v in out.items()}

    return cached("hip_sensor_map", cfg, measure, version=VERSION)


def open_loop_drive(gait: str, loop: LoopConfig | None = None, duration_s: float = 40.0,
                    target_lowpass_hz: float | None = None) -> dict[str, np.ndarray]:
    """What the reservoir is fed and taught while the gait's target is played open loop
    (F = 0, no learning, no teacher noise) from home on the body and sensor path of ``loop``
    (default: the ``paper`` loop), for :func:`tigrillo_lib.snn.analysis.state_quality`.

    Returns ``sensor_values [T, 4]``, the sensor values that drive loop step k's network
    window (the loop sets them at the end of step k - 1; step 0's are those of home), and
    ``targets [T, 4]``, what the readout of step k is taught (degrees). The network does not
    act on the body here, so a small one plays it and the result is the same for every
    reservoir preset (the presets scale the sensor values into DC inside the reservoir).
    Cached."""
    loop = LoopConfig() if loop is None else loop
    if not (isinstance(duration_s, int | float) and math.isfinite(duration_s) and duration_s >= 2.0):
        raise ValueError(f"duration_s = {duration_s!r}; allowed: a number >= 2 s")
    if target_lowpass_hz is not None:
        _check_cutoff(target_lowpass_hz, "target_lowpass_hz")
    play = dataclasses.replace(loop, reservoir=PLAY_RESERVOIR)
    cfg = {"gait_file": gait_fingerprint(gait), "loop": play.as_dict(),
           "duration_s": float(duration_s), "target_lowpass_hz": target_lowpass_hz}

    def play_it() -> dict[str, np.ndarray]:
        home, tr = _play_open_loop(gait, play, duration_s, target_lowpass_hz)
        f = tr.frame
        # row k: the sensor values set at t_{k+1} (they drive step k + 1's window) and the
        # target step k's readout is taught
        sensed = f[[f"sensor_{leg}" for leg in LEG_COLS]].to_numpy()
        return {"sensor_values": np.concatenate([home, sensed[:-1]]),
                "targets": f[[f"target_{leg}" for leg in LEG_COLS]].to_numpy()}

    return cached("open_loop_drive", cfg, play_it, version=VERSION)


@dataclass(frozen=True)
class GaitExperiment:
    """A gait learned closed loop and tested (paper §3.1); durations in seconds."""

    #: A gait in ``data/gaits/`` by name, or the path of a gait file (``*.json``), say a
    #: candidate from a search of one's own (:func:`gait_file`).
    gait: str = "walking"
    loop: LoopConfig = LoopConfig()
    open_loop_s: float = 40.0
    ramp_s: float = 40.0
    f_max: float = 0.95
    test_s: float = 30.0
    #: Robustness tests, times from the start of the test; () for none.
    disturbances: tuple[dict, ...] = (
        {"kind": "push", "start_s": 5.0, "duration_s": 0.2, "force_N": (0.0, 20.0, 0.0)},
        {"kind": "flip", "start_s": 5.0, "duration_s": 3.0},
    )
    sensors_cut_test: bool = True
    #: Beyond the paper (study 09, section 6): teach the gait's CPG targets low-passed at this
    #: cut-off (:func:`band_limited`) instead of the CPG itself; None: the CPG (the paper).
    target_lowpass_hz: float | None = None

    def __post_init__(self):
        gait_file(self.gait, where="GaitExperiment.gait")
        if self.target_lowpass_hz is not None:
            _check_cutoff(self.target_lowpass_hz, "GaitExperiment.target_lowpass_hz")
        for name in ("open_loop_s", "ramp_s", "test_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"GaitExperiment.{name} = {v!r}; allowed: a number >= 0 s")
        if self.test_s < 10:
            raise ValueError(f"GaitExperiment.test_s = {self.test_s!r}; allowed: >= 10 s "
                             "(frequency and phase need several cycles)")
        for d in self.disturbances:
            dist = disturbance_from_dict(d)
            if dist.start_s + dist.duration_s >= self.test_s - 4.0:
                raise ValueError(f"disturbance {d} must end at least 4 s before test_s = "
                                 f"{self.test_s} to measure the recovery")

    @property
    def schedule(self) -> force.MixingSchedule:
        return force.MixingSchedule(open_loop_s=self.open_loop_s, ramp_s=self.ramp_s,
                                    f_max=self.f_max, test_s=self.test_s,
                                    teacher_noise_var_deg2=self.loop.teacher_noise_var_deg2)

    def disturbance_events(self) -> list[Disturbance]:
        return [disturbance_from_dict(d) for d in self.disturbances]


def cached_gait_names() -> set[str]:
    from tigrillo_lib.infra import paths

    return {p.stem for p in paths.GAITS.glob("*.json")}


def gait_file(gait: str, where: str = "gait") -> Path:
    """Where a gait is: ``data/gaits/<gait>.json`` for a name, else ``gait`` itself when it
    is the path of an existing ``*.json`` file. ``where`` names the field in the error."""
    if str(gait).endswith(".json"):
        path = Path(gait)
        if not path.is_file():
            raise ValueError(f"{where} = {str(gait)!r}: no such gait file; allowed: a gait "
                             f"name {sorted(cached_gait_names())} or the path of a gait file")
        return path
    if gait not in cached_gait_names():
        raise ValueError(f"{where} = {gait!r}; allowed: {sorted(cached_gait_names())} "
                         "(files in data/gaits/) or the path of a gait file (*.json)")
    return gaits.gait_path(gait)


def gait_fingerprint(name: str) -> str:
    """A hash of what of a gait file (``name`` as :func:`gait_file` takes it: a name in
    ``data/gaits`` or a path) a learning run uses: the CPG parameters, the CPG config and the
    body variant (not the search log, timings or versions).

    Part of every cache key of a run that learns the gait, so a gait file rewritten with
    other parameters (say, notebook 02 rerun from scratch) is never answered from a result
    learned on the old one.
    """
    return gait_fingerprint_json(gaits.load_gait(gait_file(name)).to_json())


def _check_cutoff(cutoff_hz: Any, where: str) -> None:
    nyquist = FS_HZ / 2.0
    ok = isinstance(cutoff_hz, int | float) and not isinstance(cutoff_hz, bool)
    if not (ok and math.isfinite(cutoff_hz) and 0.0 < cutoff_hz < nyquist):
        raise ValueError(f"{where} = {cutoff_hz!r}; allowed: a cut-off in (0, {nyquist:g}) Hz "
                         f"({nyquist:g} Hz is the Nyquist frequency of the 50 Hz loop)")


def band_limited(targets: np.ndarray, cutoff_hz: float, order: int = TARGET_FILTER_ORDER
                 ) -> np.ndarray:
    """Hip targets ``[T, 4]`` at 50 Hz through a causal Butterworth low-pass.

    ``scipy.signal.butter`` of ``order`` at ``cutoff_hz``, run with ``lfilter`` along time
    from rest at the first sample (the output starts there and follows without a jump). It
    is the CPG followed by a filter, so a robot could run it online. Beyond the paper
    (study 09, section 4): the learned readout does not follow the CPG's harmonics above about
    3 Hz, and a target without them is one it can follow.
    """
    import scipy.signal

    _check_cutoff(cutoff_hz, "cutoff_hz")
    y = np.asarray(targets, dtype=np.float64)
    if y.ndim != 2 or y.shape[1] != len(LEG_COLS) or len(y) == 0:
        raise ValueError(f"targets has shape {y.shape}; allowed: (T >= 1, {len(LEG_COLS)})")
    b, a = scipy.signal.butter(order, cutoff_hz, btype="low", fs=FS_HZ)
    return scipy.signal.lfilter(b, a, y - y[0], axis=0) + y[0]


def gait_targets(gait: gaits.Gait, n_steps: int, frequency_hz: float | None = None,
                 lowpass_hz: float | None = None) -> np.ndarray:
    """The gait's hip targets at 50 Hz, ``[n_steps + 1, 4]`` degrees, from t = 0; with
    ``lowpass_hz``, :func:`band_limited` at that cut-off."""
    duration = (n_steps + 1) * LOOP_DT_S
    y = gait.targets(duration, rate="50hz", frequency_hz=frequency_hz)[: n_steps + 1]
    return y if lowpass_hz is None else band_limited(y, lowpass_hz)


# ---------------------------------------------------------------------------------------------
# Measurements of one learner's test run.


def _distances(xy: np.ndarray, freq_hz: float) -> dict[str, float]:
    """The distance readings of a torso path ``[T, 2]`` (m): forward along world x, the
    planar displacement, the stride-averaged path, and the displacement along the heading of
    its first cycle (:data:`DISTANCE_READINGS`, without ``_ratio``)."""
    window = cycle_samples(freq_hz)
    try:
        heading = metrics.distance_along_start_heading(xy, window)
    except ValueError:  # too short, or no motion in the first cycle: no start heading
        heading = float("nan")
    return {"distance": float(xy[-1, 0] - xy[0, 0]),
            "planar_distance": metrics.distance_travelled(xy),
            "path_distance": metrics.path_length(xy, window),
            "heading_distance": heading}


def free_run_metrics(trace: Trace, b: int, skip_s: float = TRANSIENT_S,
                     cpg_targets: np.ndarray | None = None) -> dict[str, float]:
    """SPEC §6 on learner ``b``'s free-running test: frequency, NRMSE, phases, distance. A
    learner masked out of the run (``trace.diverged_at_s``) is measured on its steps before
    that, as a run that stopped is on the steps it has.

    ``cpg_targets`` (``[steps, 4]``, row ``k`` the target of loop step ``k``, as the trace's
    ``step`` column counts): when the run was taught a band-limited target, the gait's CPG
    itself; adds ``nrmse_vs_cpg`` and ``nrmse_windowed_vs_cpg``, the readout against it."""
    df = trace.learner(b)
    if b in trace.diverged_at_s:
        df = df[df["time_s"] < trace.diverged_at_s[b] - 1e-9]
    df = df[df["time_s"] >= df["time_s"].iloc[0] + skip_s] if len(df) else df
    out: dict[str, float] = {"test_s": float(len(df) * LOOP_DT_S)}
    nan = float("nan")
    suffixes = ("",) if cpg_targets is None else ("", "_vs_cpg")
    if len(df) < int(5 * FS_HZ):
        return {**out, "freq_target_hz": nan, "freq_readout_hz": nan, "freq_err_rel": nan,
                **{f"{k}{s}": nan for s in suffixes for k in NRMSE_READINGS},
                "phase_err_deg": nan, **{f"{k}_m": nan for k in _DISTANCES},
                "upright_min": nan}
    y = df[[f"readout_{leg}" for leg in LEG_COLS]].to_numpy()
    t = df[[f"target_{leg}" for leg in LEG_COLS]].to_numpy()
    f_t = float(metrics.dominant_frequency_hz(t[:, 0], FS_HZ))
    f_y = float(metrics.dominant_frequency_hz(y[:, 0], FS_HZ))
    ph_t = metrics.gait_phase_relations(t, FS_HZ)
    ph_y = metrics.gait_phase_relations(y, FS_HZ)
    err = max(float(metrics.circular_distance_deg(ph_y[k], ph_t[k])) for k in ph_t)
    out.update(freq_target_hz=f_t, freq_readout_hz=f_y,
               freq_err_rel=abs(f_y - f_t) / f_t if math.isfinite(f_y) else nan)
    # the readout against the taught target, and (band-limited) against the CPG itself
    refs = {"": t}
    if cpg_targets is not None:
        refs["_vs_cpg"] = np.asarray(cpg_targets, dtype=np.float64)[df["step"].to_numpy()]
    for suffix, ref in refs.items():
        out[f"nrmse{suffix}"] = float(metrics.phase_aligned_nrmse(y, ref, FS_HZ).value)
        out[f"nrmse_windowed{suffix}"] = float(metrics.windowed_nrmse(
            y, ref, FS_HZ, window_cycles=NRMSE_WINDOW_CYCLES, freq_hz=f_t).value)
    out.update(phase_err_deg=err, **{f"phase_{k}_deg": v for k, v in ph_y.items()},
               **{f"{k}_m": v for k, v in _distances(
                   df[["torso_x_m", "torso_y_m"]].to_numpy(), f_t).items()},
               upright_min=float(df["torso_upright"].min()))
    return out


def cycle_samples(freq_hz: float) -> int:
    """Loop steps in one cycle at ``freq_hz`` (the window of :func:`metrics.path_length`)."""
    return max(1, int(round(FS_HZ / freq_hz)))


def recovery_metrics(trace: Trace, b: int, d: Disturbance, ref: metrics.GaitReference,
                     t0_s: float, skip_s: float = TRANSIENT_S) -> dict[str, Any]:
    """Learner b's recovery from disturbance ``d`` in a test that started at ``t0_s``.

    ``cycles_to_recover``: cycles after ``d`` ends until the readout's frequency and phase
    relations are back within tolerance of ``ref`` (NaN: never); ``recovered_5_cycles``:
    within :data:`RECOVERY_CYCLES_MAX`. ``upright_end``: the torso's uprightness at the end of
    the test. ``recovered_upright``: recovered within 5 cycles and upright, where upright is
    what the disturbance allows: after a flip, which puts the robot on its back by design,
    upright at the end of the test; after any other, never more than 60° from upright in the
    test (after its first ``skip_s``, as :func:`free_run_metrics`' ``upright_min``)."""
    df = trace.learner(b)
    y = df[[f"readout_{leg}" for leg in LEG_COLS]].to_numpy()
    end = d.start_s + d.duration_s
    cycles = None
    if trace.learner_status(b) == "ok" and len(y) > (end + 3) * FS_HZ:
        cycles = metrics.cycles_to_recover(y, FS_HZ, end, ref, phase_tol_deg=PHASE_TOL_DEG,
                                           freq_tol_rel=FREQ_TOL_REL)
    late = df[df["time_s"] >= t0_s + end + 1.0]
    upright_end = float(late["torso_upright"].iloc[-1]) if len(late) else float("nan")
    if isinstance(d, Flip):
        upright = upright_end >= UPRIGHT_MIN
    else:
        span = df[df["time_s"] >= df["time_s"].iloc[0] + skip_s] if len(df) else df
        upright = bool(len(span)) and float(span["torso_upright"].min()) >= UPRIGHT_MIN
    recovered = cycles is not None and cycles <= RECOVERY_CYCLES_MAX
    return {"cycles_to_recover": float("nan") if cycles is None else float(cycles),
            "recovered_5_cycles": bool(recovered), "upright_end": upright_end,
            "recovered_upright": bool(recovered and upright)}


# ---------------------------------------------------------------------------------------------
# The experiment.


@dataclass
class GaitResult:
    """Everything :func:`train_and_test` measured; traces are tidy frames."""

    experiment: GaitExperiment
    seeds: list[int]
    learning: pd.DataFrame
    test: pd.DataFrame
    tests: dict[str, pd.DataFrame]
    open_loop: pd.DataFrame
    metrics: pd.DataFrame  # one row per (seed, test)
    weights: np.ndarray  # [B, N, 4] trained readouts
    status: dict[str, str] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)
    #: The gait file's JSON as it was learned (``Gait.to_json()``), saved with a controller
    #: even if the file has been rewritten since.
    gait_json: dict[str, Any] = field(default_factory=dict)


def _frame(trace: Trace, test: str) -> pd.DataFrame:
    f = trace.frame.copy()
    f["test"] = test
    return f


def _open_loop_reference(exp: GaitExperiment, gait: gaits.Gait, targets: np.ndarray, seed: int,
                         progress: bool) -> tuple[Trace, dict[str, float]]:
    """``targets`` played open loop from home for ``exp.test_s`` (one body, network ``seed``);
    its distances (:func:`_distances`) after the first :data:`TRANSIENT_S`."""
    n = steps(exp.test_s)
    ol = ClosedLoop(exp.loop, [seed])
    _, tr = ol.run(ol.reset(), targets[: n + 1], np.zeros(n), np.zeros(n, dtype=bool),
                   progress=f"{exp.gait}: open-loop CPG" if progress else False)
    f = tr.frame
    f = f[f["time_s"] >= f["time_s"].iloc[0] + TRANSIENT_S]
    return tr, _distances(f[["torso_x_m", "torso_y_m"]].to_numpy(), gait.params.frequency_hz)


def train_and_test(exp: GaitExperiment, seeds: Sequence[int], *, progress: bool = True,
                   learning_events: Sequence[Disturbance] = ()) -> GaitResult:
    """Learn ``exp.gait`` for every seed in one batch, then run the tests (module docstring).

    ``learning_events``: disturbances of the learning run, their times in seconds from the
    start of learning (the flips and pushes of the studies that disturb it while it learns);
    none by default."""
    gait = gaits.load_gait(gait_file(exp.gait))
    loop = ClosedLoop(exp.loop, seeds)
    sched = exp.schedule
    F, learn, phase = schedule_arrays(sched)
    n_learn = sched.learn_steps
    n_all = sched.total_steps + steps(exp.test_s)
    targets = gait_targets(gait, n_all, lowpass_hz=exp.target_lowpass_hz)
    # a band-limited target is also measured against the CPG itself
    cpg_targets = None if exp.target_lowpass_hz is None else gait_targets(gait, n_all)
    state = loop.reset()
    state, tr_learn = loop.run(state, targets[: n_learn + 1], F[:n_learn], learn[:n_learn],
                               disturbances=learning_events, phase_names=phase[:n_learn],
                               progress=f"{exp.gait}: learning" if progress else False)
    status = {"learning": tr_learn.status}
    timing = tr_learn.timing.as_dict("learning")
    tests: dict[str, pd.DataFrame] = {}
    rows: list[dict] = []
    test_targets = targets[n_learn: n_learn + steps(exp.test_s) + 1]
    Ff, Lf = free_run_arrays(exp.test_s)
    if tr_learn.status == "ok":
        snap = loop.snapshot(state)
        plans: list[tuple[str, Sequence[Disturbance], bool]] = [("free_run", (), False)]
        plans += [(dist.__class__.__name__.lower(), (dist,), False)
                  for dist in exp.disturbance_events()]
        if exp.sensors_cut_test:
            plans.append(("sensors_cut", (), True))
        ref = None
        for name, dist, cut in plans:
            st = loop.restore(snap)
            # a learner that diverges leaves the batch; the others go on (seeds are independent)
            _, tr = loop.run(st, test_targets, Ff, Lf, disturbances=dist, sensors_cut=cut,
                             progress=f"{exp.gait}: {name}" if progress else False,
                             on_divergence="mask")
            status[name] = tr.status
            tests[name] = _frame(tr, name)
            for b, seed in enumerate(loop.seeds):
                t_div = tr.diverged_at_s.get(b, tr.stopped_at_s if tr.status == "diverged" else None)
                row = {"gait": exp.gait, "seed": seed, "test": name, "status": tr.learner_status(b),
                       "diverged_after_s": (float("nan") if t_div is None
                                            else t_div - st.step * LOOP_DT_S),
                       **free_run_metrics(tr, b, cpg_targets=cpg_targets)}
                if name == "free_run":
                    yb = tr.leg_array("readout", b)
                    try:
                        ref = ref or {}
                        ref[b] = metrics.gait_reference(yb[int(2 * FS_HZ):], FS_HZ)
                    except ValueError:
                        ref[b] = None
                elif dist and ref and ref.get(b) is not None:
                    t0 = float(tr.frame["time_s"].iloc[0]) - LOOP_DT_S
                    row.update(recovery_metrics(tr, b, dist[0], ref[b], t0))
                rows.append(row)
    # the reference: the target played open loop on the same body, from home, measured over
    # the same span as the free run (after its first TRANSIENT_S); a band-limited target is
    # also against the CPG itself, played the same way
    tr_ol, ref_dist = _open_loop_reference(exp, gait, targets, loop.seeds[0], progress)
    refs = {"": ref_dist}
    if cpg_targets is not None:
        refs["_vs_cpg"] = _open_loop_reference(exp, gait, cpg_targets, loop.seeds[0], False)[1]
    mdf = pd.DataFrame(rows)
    if len(mdf):
        for suffix, ref in refs.items():
            for k, ref_m in ref.items():
                name = "open_loop_cpg" if suffix else "open_loop"
                mdf[f"{name}_{k}_m"] = ref_m
                mdf[f"{k}_ratio{suffix}"] = mdf[f"{k}_m"] / ref_m if ref_m > 0 else float("nan")
    return GaitResult(
        experiment=exp, seeds=list(loop.seeds), learning=_frame(tr_learn, "learning"),
        test=tests.get("free_run", pd.DataFrame()), tests=tests, open_loop=_frame(tr_ol, "open_loop"),
        metrics=mdf, weights=state.rls.w.numpy().copy(), status=status, timing=timing,
        gait_json=gait.to_json(),
    )


#: The readings of "the phase-aligned NRMSE at most 0.35" (:func:`passes`): one lag over the
#: whole free run (as stated), and one lag per window of :data:`NRMSE_WINDOW_CYCLES`.
NRMSE_READINGS = ("nrmse", "nrmse_windowed")
#: The distances measured on every free run and on the open-loop reference (``<name>_m``;
#: :func:`_distances`), and the readings of "travels at least 60 % of the open-loop CPG's
#: distance" (:func:`passes`), each the ratio of the two.
_DISTANCES = ("distance", "planar_distance", "path_distance", "heading_distance")
DISTANCE_READINGS = tuple(f"{k}_ratio" for k in _DISTANCES)


#: Each measured column's criterion as ``(operator, bound)``, the form
#: :func:`metrics.summarise_over_seeds` takes as ``thresholds``.
CRITERIA = {"freq_err_rel": ("<=", FREQ_TOL_REL),
            **{k: ("<=", NRMSE_MAX) for k in NRMSE_READINGS},
            "phase_err_deg": ("<=", PHASE_TOL_DEG),
            **{k: (">=", DISTANCE_RATIO_MIN) for k in DISTANCE_READINGS},
            "upright_min": (">=", UPRIGHT_MIN),
            "cycles_to_recover": ("<=", RECOVERY_CYCLES_MAX)}

#: The readings of the free-run pass the notebooks report, as ``(column, NRMSE reading,
#: distance reading)`` for :func:`passes`; the first is the criteria as stated. The last
#: is the criteria as stated with the distance along the heading of the free run's first
#: cycle (beyond the issue): it tells "went straight on" from "faced x when learning ended".
PASS_READINGS = (("passes", "nrmse", "distance_ratio"),
                 ("passes_windowed", "nrmse_windowed", "distance_ratio"),
                 ("passes_windowed_planar", "nrmse_windowed", "planar_distance_ratio"),
                 ("passes_windowed_path", "nrmse_windowed", "path_distance_ratio"),
                 ("passes_heading", "nrmse", "heading_distance_ratio"))


#: A band-limited target's runs (``GaitExperiment.target_lowpass_hz``) measured against the
#: gait's CPG itself: the columns and their criteria, and the readings of the pass.
CRITERIA_VS_CPG = {f"{k}_vs_cpg": CRITERIA[k] for k in (*NRMSE_READINGS, *DISTANCE_READINGS)}
PASS_READINGS_VS_CPG = tuple((f"{col}_vs_cpg", f"{nrmse}_vs_cpg", f"{distance}_vs_cpg")
                             for col, nrmse, distance in PASS_READINGS)


def with_passes(free: pd.DataFrame, readings: Sequence[tuple[str, str, str]] = PASS_READINGS
                ) -> pd.DataFrame:
    """A copy of free-run metrics with one boolean column per reading of ``readings``
    (:data:`PASS_READINGS`, or :data:`PASS_READINGS_VS_CPG`)."""
    free = free.copy()
    for col, nrmse, distance in readings:
        free[col] = passes(free, nrmse=nrmse, distance=distance) if len(free) else []
    return free


def criteria_met(m: pd.DataFrame, nrmse: str = "nrmse", distance: str = "distance_ratio"
                 ) -> pd.DataFrame:
    """Per row of free-run metrics, each criterion of the free-running test met or not: one
    boolean column each for ``frequency``, ``nrmse``, ``distance``, ``phase`` and
    ``upright``. ``nrmse`` and ``distance`` choose the reading, as in :func:`passes`."""
    nrmse_readings = (*NRMSE_READINGS, *(f"{n}_vs_cpg" for n in NRMSE_READINGS))
    distance_readings = (*DISTANCE_READINGS, *(f"{d}_vs_cpg" for d in DISTANCE_READINGS))
    if nrmse not in nrmse_readings:
        raise ValueError(f"nrmse = {nrmse!r}; allowed: " + ", ".join(map(repr, nrmse_readings)))
    if distance not in distance_readings:
        raise ValueError(f"distance = {distance!r}; allowed: "
                         + ", ".join(map(repr, distance_readings)))
    return pd.DataFrame({"frequency": m["freq_err_rel"] <= FREQ_TOL_REL,
                         "nrmse": m[nrmse] <= NRMSE_MAX,
                         "distance": m[distance] >= DISTANCE_RATIO_MIN,
                         "phase": m["phase_err_deg"] <= PHASE_TOL_DEG,
                         "upright": m["upright_min"] >= UPRIGHT_MIN}, index=m.index)


def passes(m: pd.DataFrame, nrmse: str = "nrmse", distance: str = "distance_ratio") -> pd.Series:
    """Per row of free-run metrics: frequency, NRMSE, distance, phase and upright all met.

    The defaults are the criteria as stated. ``nrmse``: ``"nrmse"`` (one lag over the whole
    free run) or ``"nrmse_windowed"`` (a lag per window of 3 target cycles). ``distance``:
    ``"distance_ratio"`` (forward, along x, against the open-loop CPG's) or
    ``"planar_distance_ratio"`` (the displacement in the ground plane, whatever its heading:
    nothing in the loop steers, so a robot that turns while it keeps its gait still travels)
    or ``"path_distance_ratio"`` (the length of the stride-averaged path,
    :func:`metrics.path_length`: the distance travelled along a curve; a robot that walks in
    a circle travels its circumference and is displaced by nothing) or
    ``"heading_distance_ratio"`` (the displacement along the direction of the free run's first
    cycle, :func:`metrics.distance_along_start_heading`: "went straight on" wherever learning
    left the robot facing). Each is against the same measure of the open-loop CPG over the
    same span. For a band-limited target, each reading
    with ``_vs_cpg`` appended is against the gait's CPG itself instead of the taught target.
    """
    return criteria_met(m, nrmse, distance).all(axis=1)


def cached_train_and_test(exp: GaitExperiment, seeds: Sequence[int], progress: bool = True
                          ) -> GaitResult:
    """:func:`train_and_test`, cached on (experiment, seeds, gait file, :data:`VERSION`)."""
    cfg = {"experiment": dataclasses.asdict(exp), "seeds": [int(s) for s in seeds],
           "gait_file": gait_fingerprint(exp.gait)}
    return cached("gait_experiment", cfg, lambda: train_and_test(exp, seeds, progress=progress),
                  version=VERSION)


def cached_metrics(exp: GaitExperiment, seeds: Sequence[int], batch: int | None = None,
                   progress: bool = True) -> pd.DataFrame:
    """The metrics of :func:`cached_train_and_test` for ``seeds``, learned ``batch`` seeds at
    a time (default: all in one run); one row per (seed, test), in the order of ``seeds``.

    Each batch is its own cache entry (the seeds in order, sliced from the front), so more
    seeds added at the end reuse every batch learned before; a batch holds ``batch`` bodies
    and reservoirs in memory at once. Learning stops for the whole batch when one of its
    learners diverges (:meth:`ClosedLoop.run`'s default), so such a batch contributes no rows.
    Seeds and ``batch`` are whole numbers (ints, numpy ints; not floats or bools)."""
    def whole(name, v):
        try:
            if isinstance(v, bool):
                raise TypeError
            return operator.index(v)
        except TypeError:
            raise ValueError(f"{name} = {v!r}; allowed: a whole number") from None

    seeds = [whole("seeds[i]", s) for s in seeds]
    if not seeds:
        raise ValueError("seeds = []; allowed: one reservoir seed or more")
    batch = len(seeds) if batch is None else whole("batch", batch)
    if batch < 1:
        raise ValueError(f"batch = {batch!r}; allowed: a whole number of seeds, at least 1")
    parts = [cached_train_and_test(exp, seeds[i: i + batch], progress=progress).metrics
             for i in range(0, len(seeds), batch)]
    return pd.concat(parts, ignore_index=True)


# ---------------------------------------------------------------------------------------------
# The protocol the notebooks share (05, 09 and 10), so that the same run is the same cache
# entry wherever it is made.


#: The robustness tests of notebook 05 and study 09, from the start of the free run: a push of
#: 20 N sideways on the torso for 0.2 s, and a flip onto the back for 3 s, each at 3 s.
NOTEBOOK_DISTURBANCES: tuple[dict, ...] = (
    {"kind": "push", "start_s": 3.0, "duration_s": 0.2, "force_N": (0.0, 20.0, 0.0)},
    {"kind": "flip", "start_s": 3.0, "duration_s": 3.0},
)


def notebook_experiment(gait: str, condition: str | Condition, *, n_populations: int,
                        open_loop_s: float,
                        ramp_s: float, test_s: float, **kw) -> GaitExperiment:
    """The notebooks' experiment: ``gait`` learned on the loop of ``condition``
    (:func:`condition_loop`) with ``n_populations``; ``kw`` are further
    :class:`GaitExperiment` fields (``disturbances``, ``sensors_cut_test``,
    ``target_lowpass_hz``)."""
    loop = condition_loop(condition, gait=gait, target_lowpass_hz=kw.get("target_lowpass_hz"),
                          n_populations=n_populations)
    return GaitExperiment(gait=gait, loop=loop, open_loop_s=open_loop_s, ramp_s=ramp_s,
                          test_s=test_s, **kw)


_E = TypeVar("_E", bound="GaitExperiment")


def with_sensor_dc(exp: _E, factor: float) -> _E:
    """``exp`` (a :class:`GaitExperiment`) with its sensor DC per unit
    (``ReservoirConfig.sensor_dc_pA_per_unit``) ``factor`` times as strong (> 0): study 11's
    x1.2 read of the knees (FINDINGS §2), notebook 05's best protocol for the bound."""
    factor = checks.number("sensor_dc_factor", factor, 0.0, strict=True)
    res = exp.loop.reservoir
    return dataclasses.replace(exp, loop=dataclasses.replace(exp.loop, reservoir=dataclasses.replace(
        res, sensor_dc_pA_per_unit=res.sensor_dc_pA_per_unit * factor)))


def seed_sets(seeds: Sequence[int], held_out_seeds: Sequence[int]
              ) -> dict[str, tuple[list[int], dict[str, Any]]]:
    """Study 09's seed sets, ``{name: (seeds, GaitExperiment fields)}``:
    ``"seeds <first>-<last>"`` with every test (the free run, :data:`NOTEBOOK_DISTURBANCES`,
    sensors cut), and ``"held-out"`` with the free run and the push."""
    seeds, held_out = [int(s) for s in seeds], [int(s) for s in held_out_seeds]
    if not seeds:
        raise ValueError("seeds = []; allowed: at least one seed")
    return {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, {"disturbances": NOTEBOOK_DISTURBANCES}),
            "held-out": (held_out, {"disturbances": NOTEBOOK_DISTURBANCES[:1],
                                    "sensors_cut_test": False})}


def criterion_counts(m: pd.DataFrame, by: Sequence[str]) -> pd.DataFrame:
    """Seeds meeting each criterion, per group of ``by`` (columns of ``m``, the metrics rows
    of one or more :func:`train_and_test` runs, one row per seed and test).

    Columns: each free-run reading of :data:`PASS_READINGS`; for band-limited runs each of
    :data:`PASS_READINGS_VS_CPG`; ``"upright (free run)"``; and for the push and the flip
    ``"<test>: recovered_5_cycles"`` and ``"<test>: recovered_upright"``
    (:func:`recovery_metrics`). Nullable integers: empty where the test was not run (a group
    with no flip) or the reading does not apply (a run taught the CPG is not measured
    against it a second time)."""
    by = list(by)
    missing = [c for c in [*by, "test", "seed"] if c not in m]
    if missing:
        raise ValueError(f"criterion_counts: columns {missing} not in the metrics; allowed: "
                         f"columns of the metrics, {list(m.columns)}")
    # the readings against the CPG are joined back on the index: make it unique (metrics
    # concatenated from several runs repeat theirs)
    m = m.reset_index(drop=True)
    free = with_passes(m[m["test"] == "free_run"])
    free["upright (free run)"] = free["upright_min"] >= UPRIGHT_MIN
    cols = [c for c, _, _ in PASS_READINGS]
    if "open_loop_cpg_distance_m" in free:  # measured against the CPG (band-limited runs)
        vs = [c for c, _, _ in PASS_READINGS_VS_CPG]
        measured = free["open_loop_cpg_distance_m"].notna()
        free = free.join(with_passes(free[measured], PASS_READINGS_VS_CPG)[vs].astype(float))
        cols += vs
    cols.append("upright (free run)")
    # sum(min_count=1): a group where a reading was never measured stays empty, not 0
    counts = {c: free.groupby(by, sort=False)[c].sum(min_count=1 if c.endswith("_vs_cpg") else 0)
              for c in cols}
    for test in ("push", "flip"):
        d = m[m["test"] == test]
        for c in ("recovered_5_cycles", "recovered_upright"):
            counts[f"{test}: {c}"] = (d[c].astype(float).groupby([d[k] for k in by], sort=False)
                                      .sum() if len(d) else pd.Series(dtype=float))
    return pd.concat(counts, axis=1).astype("Int64")


# ---------------------------------------------------------------------------------------------
# Trained controllers on disk, and replaying them.


def save_controller(path: str | Path, result: GaitResult) -> tuple[Path, Path]:
    """The trained readouts as plain arrays + JSON, with what is needed to replay them: the
    loop config, and the gait file as it was learned (``result.gait_json``). A result whose
    learning did not finish, or whose weights are not finite, is refused."""
    exp = result.experiment
    if result.status.get("learning") != "ok":
        raise ValueError(f"result.status['learning'] = {result.status.get('learning')!r}; "
                         "allowed: 'ok' (a controller whose learning stopped is not saved)")
    if not np.isfinite(result.weights).all():
        raise ValueError("result.weights are not all finite; allowed: finite trained weights")
    if not result.gait_json:
        raise ValueError("result.gait_json is empty; allowed: a result of train_and_test, "
                         "which records the gait it learned")
    extra = {"loop_config": exp.loop.as_dict(), "gait": exp.gait,
             "gait_file": result.gait_json,
             "learning_s": exp.open_loop_s + exp.ramp_s,
             "target_lowpass_hz": exp.target_lowpass_hz}
    import torch

    return force.save_readout(path, torch.from_numpy(result.weights), exp.loop.rls,
                              result.seeds, extra=extra)


#: The brains :func:`run_controller` replays a controller with.
BRAINS = ("torch", "nest")


def run_controller(readout_path: str | Path, duration_s: float, seed: int | None = None,
                   disturbances: Sequence[Disturbance | dict] = (), *, sensors_cut: bool = False,
                   warmup_s: float = 4.0, progress: bool = False,
                   on_step: Callable[[ClosedLoop, int, str], None] | None = None,
                   brain: str = "torch", nest_threads: int = 1) -> Trace:
    """Replay a trained controller closed loop from a saved readout; returns the trace.

    The reservoir is rebuilt from the saved loop config and ``seed`` (default: the first seed
    it was trained with; the network must be the one the readout was trained on), the body
    starts at home. For ``warmup_s`` the motors follow the gait's CPG (F = 0, no learning) so
    the reservoir and body entrain; then the controller runs alone (F = 1) for
    ``duration_s``. Disturbance times count from the start of that free run. A controller
    taught a band-limited target (``GaitExperiment.target_lowpass_hz``) is warmed up on and
    compared with that target. ``on_step`` is :meth:`ClosedLoop.run`'s, through warm-up and
    free run (its step count goes on from the warm-up's).

    ``brain``: ``"torch"`` (our kernel) or ``"nest"``: the reservoir stepped in NEST 3.10
    (:class:`tigrillo_lib.snn.nest_brain.NestBrain`, built through the PyNN export; needs the
    ``pynn`` extra), on ``nest_threads`` threads, its noise from NEST's generator seeded with
    ``seed``; the loop then runs without overlap. Noise off, the two give the same trace to
    rounding; ``trace.timing.network_s`` is the brain's wall time either way.
    """
    import json

    from .loop import LoopConfig as _LC

    for name, v, least in (("duration_s", duration_s, LOOP_DT_S), ("warmup_s", warmup_s, 0.0)):
        number = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        if not (number and v >= least):
            raise ValueError(f"{name} = {v!r}; allowed: a finite number of seconds >= {least:g}")
    if brain not in BRAINS:
        raise ValueError(f"brain = {brain!r}; allowed: " + ", ".join(map(repr, BRAINS)))
    if not (isinstance(nest_threads, int) and not isinstance(nest_threads, bool) and nest_threads >= 1):
        raise ValueError(f"nest_threads = {nest_threads!r}; allowed: an integer >= 1")
    readout = force.load_readout(readout_path)
    meta = readout.meta.get("extra", {})
    for key in ("loop_config", "gait_file"):
        if key not in meta:
            raise ValueError(f"readout {readout_path} has no {key!r}: it was not saved by "
                             "experiments.save_controller")
    cfg = _LC.from_dict(meta["loop_config"])
    seeds = list(readout.meta["seeds"])
    if seed is None:
        seed = seeds[0]
    if seed not in seeds:
        raise ValueError(f"seed = {seed!r}; allowed: the seeds the readout was trained with {seeds}")
    b = seeds.index(seed)
    w = readout.w[b: b + 1]
    if w.shape[1] != cfg.reservoir.n_populations:
        raise ValueError(f"readout has {w.shape[1]} inputs; its loop config has "
                         f"{cfg.reservoir.n_populations} populations")
    dist = [d if isinstance(d, Disturbance) else disturbance_from_dict(d) for d in disturbances]
    n_w, n_run = steps(warmup_s), free_run_arrays(duration_s)[0].size
    check_within_run(dist, n_run)  # times count from the start of the free run
    if brain == "nest":
        from .snn.nest_brain import NestBrain

        loop = ClosedLoop(cfg, [seed], overlap=False, n_parts=1)
        loop.net = NestBrain(loop.net, threads=nest_threads, rng_seed=seed)
    else:
        loop = ClosedLoop(cfg, [seed])
    with tempfile.TemporaryDirectory() as tmp:  # validated by the one gait-file reader
        gait = gaits.load_gait(write_json(Path(tmp) / "gait.json", meta["gait_file"]))
    lowpass = meta.get("target_lowpass_hz")  # absent from readouts saved before it existed
    if lowpass is not None:
        _check_cutoff(lowpass, f"readout {readout_path}: target_lowpass_hz")
    targets = gait_targets(gait, n_w + n_run, lowpass_hz=lowpass)
    try:
        state = loop.reset(w=w)
        if n_w:
            state, warm = loop.run(state, targets[: n_w + 1], np.zeros(n_w), np.zeros(n_w, dtype=bool),
                                   phase_names=["warmup"] * n_w, progress=progress,
                                   on_step=on_step)
            if warm.status != "ok":
                return warm
        F, L = free_run_arrays(duration_s)
        _, trace = loop.run(state, targets[n_w:], F, L, disturbances=dist, sensors_cut=sensors_cut,
                            progress=progress, on_step=on_step)
    finally:
        if brain == "nest":
            loop.net.close()
    trace.frame.attrs["controller"] = json.dumps({"readout": str(readout_path), "seed": seed,
                                                  "brain": brain})
    return trace


#: The issue-45 criteria of a NEST replay against the torch replay of one controller.
BRAIN_FREQ_TOL_REL = 0.05
BRAIN_PHASE_TOL_DEG = 15.0


def compare_brains(readout_path: str | Path, duration_s: float = 30.0,
                   seeds: Sequence[int] | None = None, *, warmup_s: float = 4.0,
                   nest_threads: int = 1, progress: bool = False) -> pd.DataFrame:
    """Replay a saved controller with both brains (:data:`BRAINS`), seed by seed, side by side.

    One row per (seed, brain): the status, the readout's frequency and phase relations and the
    torso's lowest uprightness over the free run (:func:`free_run_metrics`, after its first
    :data:`TRANSIENT_S`) and ``upright`` (never more than 60 degrees from upright:
    :data:`UPRIGHT_MIN`), the network's wall time per simulated second (the brain alone:
    ``Trace.timing.network_s`` over the free run) and the whole replay's. The NEST rows add
    the comparison with the torch row of their seed: ``diff_freq_rel`` (relative
    frequency difference), ``diff_phase_deg`` (largest circular difference of the three
    phase relations), ``freq_ok`` / ``phase_ok`` (within :data:`BRAIN_FREQ_TOL_REL` and
    :data:`BRAIN_PHASE_TOL_DEG`). ``seeds``: default every seed the controller was trained
    with. With noise the two brains draw different noise (NEST's generator, our counter-based
    streams), so their replays are two realisations of one controller.
    """
    import time

    if not (isinstance(duration_s, int | float) and math.isfinite(duration_s)
            and duration_s >= TRANSIENT_S + 5.0):
        raise ValueError(f"duration_s = {duration_s!r}; allowed: >= {TRANSIENT_S + 5.0:g} s (the "
                         "transient and five seconds of gait to measure)")
    trained = [int(x) for x in force.load_readout(readout_path).meta["seeds"]]
    seeds = trained if seeds is None else [int(x) for x in seeds]
    rows = []
    for seed in seeds:
        for brain in BRAINS:
            tic = time.perf_counter()
            tr = run_controller(readout_path, duration_s, seed=seed, warmup_s=warmup_s,
                                progress=progress, brain=brain, nest_threads=nest_threads)
            wall = time.perf_counter() - tic
            m = free_run_metrics(tr, 0)
            sim_s = max(tr.timing.steps, 1) * LOOP_DT_S
            rows.append({"seed": seed, "brain": brain, "status": tr.status,
                         "freq_readout_hz": m["freq_readout_hz"],
                         **{k: v for k, v in m.items() if k.startswith("phase_") and k != "phase_err_deg"},
                         "upright_min": m["upright_min"],
                         "upright": bool(m["upright_min"] >= UPRIGHT_MIN),
                         "network_ms_per_sim_s": tr.timing.network_s / sim_s * 1e3,
                         "replay_s_per_sim_s": wall / (duration_s + warmup_s)})
    df = pd.DataFrame(rows)
    phases = [c for c in df.columns if c.startswith("phase_") and c.endswith("_deg")]
    for seed in seeds:
        ref = df[(df["seed"] == seed) & (df["brain"] == "torch")].iloc[0]
        sel = (df["seed"] == seed) & (df["brain"] == "nest")
        f = df.loc[sel, "freq_readout_hz"]
        df.loc[sel, "diff_freq_rel"] = (f - ref["freq_readout_hz"]).abs() / ref["freq_readout_hz"]
        df.loc[sel, "diff_phase_deg"] = max(
            float(metrics.circular_distance_deg(df.loc[sel, c].iloc[0], ref[c])) for c in phases)
    nest_rows = df["brain"] == "nest"
    df.loc[nest_rows, "freq_ok"] = df.loc[nest_rows, "diff_freq_rel"] <= BRAIN_FREQ_TOL_REL
    df.loc[nest_rows, "phase_ok"] = df.loc[nest_rows, "diff_phase_deg"] <= BRAIN_PHASE_TOL_DEG
    return df


__all__ = [
    "GaitExperiment", "GaitResult", "train_and_test", "cached_train_and_test", "cached_metrics",
    "passes", "free_run_metrics", "recovery_metrics", "save_controller", "run_controller", "gait_targets",
    "band_limited", "Push", "Flip", "disturbance_to_dict", "NOTEBOOK_DISTURBANCES",
    "notebook_experiment", "with_sensor_dc", "seed_sets", "criterion_counts", "with_passes", "criteria_met",
    "Preset", "PRESETS", "RESERVOIR_PRESETS", "PRESET_ALIASES", "preset_name", "reservoir_preset",
    "preset_loop", "Condition", "parse_condition", "condition_loop", "deviation", "CODE_LEARNING_STEPS",
    "CODE_LEARNING_S", "BRAINS", "compare_brains",
]
