"""Tigrillo as a dm_control domain: the model, its ``Physics``, the tasks and ``SUITE``.

The model is the folder ``ugent_tigrillo/`` beside this module, laid out as the MuJoCo
Menagerie lays out its models: ``tigrillo.xml`` (the robot), ``scene.xml`` (floor, sky, fill
light and a fixed camera; it includes the robot), ``README.md`` (the model card: where every
number comes from), ``CHANGELOG.md`` and ``LICENSE``. :func:`make_model` composes the scene
with the robot as MuJoCo's ``<include>`` does and returns it edited in code for a
:class:`BodyVariant` (masses, knee springs, foot friction, servo gains, physics step).
Nothing here copies the XML.

Conventions (SPEC section 1):

- Leg order everywhere is ``LEGS = ("FL", "FR", "HL", "HR")``; actuators, hip and knee
  joints, feet and observations all follow it. Forward is +x, up is +z.
- Hip angles: 0 is the rest pose, positive swings the foot forward (the SDF's sign).
- Knee angles as the authors' sensor reports them: joint angle in degrees plus
  ``KNEE_REST_DEG`` = 33.807 (so the SDF's rest pose reads 33.807 deg). The knee spring's
  reference is that rest pose; the mechanical lower stop lies 15.5-22.6 deg above it, so an
  unloaded knee rests on its stop (e.g. FL reads 49.3 deg).
- Actions are the four hip target angles in DEGREES, clipped to ``HIP_RANGE_DEG``; the
  task converts them to the actuators' radians in ``before_step``.
- Physics step ``PHYSICS_TIMESTEP_S`` = 1 ms, control step ``CONTROL_TIMESTEP_S`` = 20 ms
  (dm_control runs the 20 sub-steps inside one ``physics.step`` call, in C).

Starting states: the keyframe ``home`` (``home_qpos(physics)``) is the standing rest pose:
hips 0, knees on their lower stops, torso at the height where the lowest foot touches the
floor. ``qpos0`` of the model equals it, so ``mujoco.mj_resetData`` also starts there. The
tasks perturb it slightly through ``self.random`` only.

Quick use::

    env = tigrillo.load("walk", task_kwargs={"random": 0})
    physics = tigrillo.physics_from_variant(mass_model="real_robot")
    model = mujoco.MjModel.from_xml_string(tigrillo.make_model(knee_stiffness_scale=1 / 40))
"""

from __future__ import annotations

import collections
import dataclasses
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import mujoco as _mj
import numpy as np
from dm_control import mujoco
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import containers, rewards
from dm_env import specs

from tigrillo_lib import cpg
from tigrillo_lib.infra.cache import family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("body", 1)

# ---------------------------------------------------------------------------------------------
# Constants (one source of truth; names stable once committed).

#: The model folder (MuJoCo Menagerie layout) and its two MJCF files.
MODEL_DIR = Path(__file__).with_name("ugent_tigrillo")
ROBOT_XML = MODEL_DIR / "tigrillo.xml"
SCENE_XML = MODEL_DIR / "scene.xml"

#: Leg order everywhere: front left, front right, hind left, hind right.
LEGS = cpg.LEGS
HIP_JOINTS = tuple(f"{leg}_hip" for leg in LEGS)
KNEE_JOINTS = tuple(f"{leg}_knee" for leg in LEGS)
#: Actuator names, in the model's actuator order (= ``data.ctrl`` order = action order).
HIP_ACTUATORS = HIP_JOINTS
FEET = tuple(f"{leg}_foot" for leg in LEGS)  # geoms and sites of the same name
TOUCH_SENSORS = tuple(f"{leg}_touch" for leg in LEGS)
TORSO = "torso"
HOME_KEY = "home"
CAMERAS = ("overview", "side", "back")

PHYSICS_TIMESTEP_S = 0.001
CONTROL_TIMESTEP_S = cpg.LOOP_DT_S
#: Hip/shoulder joint range (SDF): [-1.57516, 1.56643] rad.
HIP_RANGE_RAD = (-1.57515964992, 1.56643300366)
HIP_RANGE_DEG = (math.degrees(HIP_RANGE_RAD[0]), math.degrees(HIP_RANGE_RAD[1]))
#: The authors' knee sensor adds this to the joint angle (the tibia's rest angle).
KNEE_REST_DEG = 33.807
#: Knee lower stops (rad, SDF), in leg order; the upper stop is pi/2 for all.
KNEE_LOWER_RAD = (0.269951133413, 0.394951133413, 0.272951133413, 0.349951133413)
KNEE_UPPER_RAD = math.pi / 2
KNEE_STIFFNESS_NM_PER_RAD = (0.350902387071, 0.701804774142, 0.590685684903, 0.649169416081)
KNEE_DAMPING_NMS_PER_RAD = (0.01, 0.01, 0.08, 0.12)
#: The real robot's mass (SPEC section 1); the SDF model weighs 3.915 kg (legs at 1e5 kg/m3).
REAL_ROBOT_MASS_KG = 0.95
#: Body boxes and servos (kg), which both mass models share: 0.30 + 0.03 + 0.10 + 4 x 0.067.
_TORSO_MASS_KG = 0.698

# Task constants.
_STAND_TIME_LIMIT_S = 10.0
_WALK_TIME_LIMIT_S = 20.0
#: Torso (middle plate) height above which ``stand`` gives full height reward. The default
#: body settles at 0.118 m with hips held at 0; the real-robot masses stand higher.
STAND_HEIGHT_M = 0.10
#: Forward speed (world +x) at and above which ``walk``'s speed term is 1.
WALK_SPEED_MPS = 0.2
#: Uprightness: full reward while the torso z axis is within this angle of vertical.
UPRIGHT_DEG = 15.0
# Initial-state perturbation of the home pose (uniform half-widths).
_INIT_HIP_DEG = 3.0
_INIT_KNEE_DEG = 3.0  # added above the stop only, so knees stay within limits
_INIT_YAW_DEG = 3.0
_INIT_LIFT_M = 0.004  # the lowest foot starts 0..4 mm above the floor
# Divergence checks after each control step.
_MIN_TORSO_Z_M = 0.0  # the torso origin below the floor means runaway penetration
_MAX_QVEL = 1e3

SUITE = containers.TaggedTasks()


# ---------------------------------------------------------------------------------------------
# Model variants.

_MASS_MODELS = ("sdf", "real_robot")


@dataclasses.dataclass(frozen=True)
class BodyVariant:
    """How a model differs from the authors' simulated Tigrillo (the defaults).

    Every field is validated; ``BodyVariant.from_kwargs`` (used by :func:`make_model`)
    rejects unknown names. Ranges are in :attr:`RANGES`.

    - ``mass_model``: ``"sdf"`` (the authors' model, 3.915 kg: the legs are heavy because its
      generator used a density of 1e5 kg/m3) or ``"real_robot"`` (0.95 kg in all: boxes and
      servos unchanged, femur and tibia scaled by one factor, 0.0783, keeping their 7:9 ratio;
      our choice of where the real robot's lighter mass sits).
    - ``knee_stiffness_scale``: multiplies all four knee springs (the authors' later commit
      made them about 40x softer: ``1/40``).
    - ``knee_damping_scale``: multiplies all four knee dampers.
    - ``foot_friction``: sliding friction of the feet (they win every contact through
      ``priority``). Gazebo used mu = 15000; our choice is 1.5.
    - ``hip_kp_Nm_per_rad``: position-servo gain (Gazebo PID p = 50).
    - ``hip_force_limit_Nm``: servo torque limit. Our choice 5 N m; the real RX-24F stalls at
      about 2.6 N m, but the model's legs are 4x heavier than the real ones.
    - ``hip_dampratio``: servo damping as a ratio of critical (MuJoCo ``dampratio``, computed
      from the joint's reflected inertia at the home pose); 1 is our choice (Gazebo's PID
      d = 0.01 is nearly undamped; a critically damped servo is steady at the 1 ms step).
    - ``timestep_s``: physics step (SPEC: 1 ms). The tasks need 20 ms to be a multiple of it.
    """

    mass_model: str = "sdf"
    knee_stiffness_scale: float = 1.0
    knee_damping_scale: float = 1.0
    foot_friction: float = 1.5
    hip_kp_Nm_per_rad: float = 50.0
    hip_force_limit_Nm: float = 5.0
    hip_dampratio: float = 1.0
    timestep_s: float = PHYSICS_TIMESTEP_S

    #: Allowed closed ranges of the numeric fields (a lower bound of 0 is exclusive for
    #: fields marked in ``_POSITIVE``).
    RANGES = {
        "knee_stiffness_scale": (0.0, 10.0),
        "knee_damping_scale": (0.0, 10.0),
        "foot_friction": (0.05, 10.0),
        "hip_kp_Nm_per_rad": (0.0, 1000.0),
        "hip_force_limit_Nm": (0.0, 100.0),
        "hip_dampratio": (0.0, 10.0),
        "timestep_s": (1e-4, 5e-3),
    }
    _POSITIVE = ("knee_stiffness_scale", "hip_kp_Nm_per_rad", "hip_force_limit_Nm")

    def __post_init__(self):
        if self.mass_model not in _MASS_MODELS:
            raise ValueError(f"BodyVariant.mass_model={self.mass_model!r}; allowed: {_MASS_MODELS}")
        for name, (lo, hi) in self.RANGES.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float | np.number):
                raise ValueError(f"BodyVariant.{name}={value!r} must be a number in [{lo}, {hi}]")
            value = float(value)
            positive = name in self._POSITIVE
            if not (math.isfinite(value) and lo <= value <= hi) or (positive and value <= 0):
                interval = f"({lo}, {hi}]" if positive else f"[{lo}, {hi}]"
                raise ValueError(f"BodyVariant.{name}={value!r} out of range; allowed {interval}")
            object.__setattr__(self, name, value)

    @classmethod
    def fields(cls) -> tuple[str, ...]:
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_kwargs(cls, variant: BodyVariant | Mapping[str, Any] | None = None,
                    **overrides: Any) -> BodyVariant:
        """A variant from another one (or a mapping) with ``overrides``; unknown names fail."""
        base_fields = {}
        if isinstance(variant, BodyVariant):
            base_fields = dataclasses.asdict(variant)
        elif isinstance(variant, Mapping):
            base_fields = dict(variant)
        elif variant is not None:
            raise ValueError(f"variant must be a BodyVariant or a mapping, got {variant!r}")
        base_fields.update(overrides)
        unknown = sorted(set(base_fields) - set(cls.fields()))
        if unknown:
            raise ValueError(f"unknown BodyVariant field(s) {unknown}; allowed: {list(cls.fields())}")
        return cls(**base_fields)

    @property
    def leg_mass_scale(self) -> float:
        """The factor on femur and tibia masses (1 for the SDF model)."""
        if self.mass_model == "sdf":
            return 1.0
        return (REAL_ROBOT_MASS_KG - _TORSO_MASS_KG) / _SDF_LEG_MASS_KG


#: Named variants the notebooks and experiments refer to.
VARIANTS: dict[str, dict[str, Any]] = {
    "default": {},
    "real_robot_mass": {"mass_model": "real_robot"},
    "soft_springs": {"knee_stiffness_scale": 1 / 40},
}

_FEMUR_MASS_KG = 0.351858377202
_TIBIA_MASS_KG = 0.452389342117
_SDF_LEG_MASS_KG = 4 * (_FEMUR_MASS_KG + _TIBIA_MASS_KG)


def _fmt(x: float) -> str:
    return repr(float(x))


def _find(root: ET.Element, tag: str, name: str, attr: str = "name") -> ET.Element:
    el = root.find(f".//{tag}[@{attr}='{name}']")
    if el is None:  # the XML and this module disagree: a bug, not user input
        raise KeyError(f"{SCENE_XML.name} + {ROBOT_XML.name} have no <{tag} {attr}='{name}'>")
    return el


def scene_tree() -> ET.Element:
    """The scene's MJCF with the robot in the place of its ``<include>``, as one element tree.

    MuJoCo's ``<include file=...>`` replaces the element by the children of the included
    file's ``<mujoco>``; this does the same, so the tree compiles to the model
    ``mujoco.MjModel.from_xml_path(SCENE_XML)`` gives (tested), from a string.
    """
    scene = ET.fromstring(SCENE_XML.read_text())
    includes = scene.findall("include")
    if [inc.get("file") for inc in includes] != [ROBOT_XML.name]:  # a model-folder bug
        raise KeyError(f"{SCENE_XML} must include {ROBOT_XML.name} once, at its top level")
    at = list(scene).index(includes[0])
    scene.remove(includes[0])
    for i, child in enumerate(ET.fromstring(ROBOT_XML.read_text())):
        scene.insert(at + i, child)
    return scene


def make_model(variant: BodyVariant | Mapping[str, Any] | None = None, **overrides: Any) -> str:
    """The MJCF XML string of Tigrillo in its scene for a variant (fields of
    :class:`BodyVariant`): :func:`scene_tree` edited, one self-contained string.

    ``make_model()`` is the authors' model; ``make_model(mass_model="real_robot")``,
    ``make_model(knee_stiffness_scale=1/40)``, ``make_model(VARIANTS["soft_springs"])``...
    Unknown fields and out-of-range values raise ``ValueError`` naming the field.
    """
    v = BodyVariant.from_kwargs(variant, **overrides)
    root = scene_tree()

    root.find("option").set("timestep", _fmt(v.timestep_s))

    s = v.leg_mass_scale
    _find(root, "default", "femur", "class").find("geom").set("mass", _fmt(_FEMUR_MASS_KG * s))
    _find(root, "default", "tibia", "class").find("geom").set("mass", _fmt(_TIBIA_MASS_KG * s))

    foot = _find(root, "default", "foot", "class").find("geom")
    foot.set("friction", f"{_fmt(v.foot_friction)} 0.005 0.0001")
    foot.set("priority", "1")

    for i, name in enumerate(KNEE_JOINTS):
        joint = _find(root, "joint", name)
        joint.set("stiffness", _fmt(KNEE_STIFFNESS_NM_PER_RAD[i] * v.knee_stiffness_scale))
        joint.set("damping", _fmt(KNEE_DAMPING_NMS_PER_RAD[i] * v.knee_damping_scale))

    for name in HIP_ACTUATORS:
        act = _find(root, "position", name)
        act.set("kp", _fmt(v.hip_kp_Nm_per_rad))
        act.set("forcerange", f"{_fmt(-v.hip_force_limit_Nm)} {_fmt(v.hip_force_limit_Nm)}")
        act.set("dampratio", _fmt(v.hip_dampratio))

    return ET.tostring(root, encoding="unicode")


def model_from_variant(variant: BodyVariant | Mapping[str, Any] | None = None,
                       **overrides: Any) -> _mj.MjModel:
    """A compiled ``mujoco.MjModel`` (e.g. for ``mujoco.rollout``); keyframe ``home`` is 0."""
    return _mj.MjModel.from_xml_string(make_model(variant, **overrides))


# ---------------------------------------------------------------------------------------------
# Physics.


class Physics(mujoco.Physics):
    """Tigrillo's physics, speaking the robot's language.

    Every accessor resolves its elements by name (``self.named``); the resolved indices are
    cached once per model load so the per-step cost stays small. Arrays returned are copies.
    """

    def _reload_from_data(self, data):
        super()._reload_from_data(data)
        named_model = self.named.model
        sensor_adr = named_model.sensor_adr
        self._knee_adr = np.asarray(sensor_adr[list(KNEE_JOINTS)], dtype=int)
        self._hip_adr = np.asarray(sensor_adr[list(HIP_JOINTS)], dtype=int)
        self._touch_adr = np.asarray(sensor_adr[list(TOUCH_SENSORS)], dtype=int)
        self._pos_adr = int(sensor_adr["torso_pos"])
        self._quat_adr = int(sensor_adr["torso_quat"])
        self._vel_adr = int(sensor_adr["torso_vel"])
        self._torso_id = int(self.model.name2id(TORSO, "body"))
        self._hip_qpos_adr = np.asarray(named_model.jnt_qposadr[list(HIP_JOINTS)], dtype=int)
        self._knee_qpos_adr = np.asarray(named_model.jnt_qposadr[list(KNEE_JOINTS)], dtype=int)
        self._hip_ctrl_lo = np.asarray(named_model.actuator_ctrlrange[list(HIP_ACTUATORS), 0])
        self._hip_ctrl_hi = np.asarray(named_model.actuator_ctrlrange[list(HIP_ACTUATORS), 1])
        self._obs_slices = {  # sensordata slices of each observation (names resolved above)
            key: _as_slice(adr, width) for key, adr, width in (
                ("knee", self._knee_adr, 1), ("hip", self._hip_adr, 1),
                ("touch", self._touch_adr, 1), ("pos", [self._pos_adr], 3),
                ("quat", [self._quat_adr], 4), ("vel", [self._vel_adr], 3))}

    def after_reset(self):
        """Also records where the episode starts (for :meth:`forward_distance`)."""
        super().after_reset()
        # (dm_control calls this before ``self.named`` exists, on every model load.)
        self._start_xy = self.data.xpos[self.model.name2id(TORSO, "body"), :2].copy()

    # Joints and sensors -----------------------------------------------------------------

    def knee_angles_deg(self) -> np.ndarray:
        """The four knee sensors as the authors report them: joint angle (deg) + 33.807."""
        return np.degrees(self.data.sensordata[self._knee_adr]) + KNEE_REST_DEG

    def knee_joint_angles_rad(self) -> np.ndarray:
        """Knee joint angles (rad; 0 at the SDF rest pose, limits ``KNEE_LOWER_RAD``..pi/2)."""
        return self.data.qpos[self._knee_qpos_adr].copy()

    def hip_angles_deg(self) -> np.ndarray:
        """The four hip/shoulder angles (deg, 0 at rest, positive swings the foot forward)."""
        return np.degrees(self.data.sensordata[self._hip_adr])

    def hip_targets_deg(self) -> np.ndarray:
        """The current servo targets (deg)."""
        return np.degrees(self.named.data.ctrl[list(HIP_ACTUATORS)])

    def set_hip_targets_deg(self, angles_deg: Sequence[float] | np.ndarray) -> np.ndarray:
        """Set the four servo targets (deg, leg order), clipped to the joint range.

        Returns the targets actually set, in degrees.
        """
        target = np.radians(np.asarray(angles_deg, dtype=float).reshape(len(LEGS)))
        np.clip(target, self._hip_ctrl_lo, self._hip_ctrl_hi, out=target)
        self.data.ctrl[:] = target  # actuators are HIP_ACTUATORS, in leg order (tested)
        return np.degrees(target, out=target)

    def foot_forces(self) -> np.ndarray:
        """Normal contact force on each foot (N, from the touch sensors; 0 in the air)."""
        return self.data.sensordata[self._touch_adr].copy()

    def foot_contacts(self) -> np.ndarray:
        """Whether each foot touches something (bool, leg order)."""
        return self.data.sensordata[self._touch_adr] > 0.0

    # Torso ------------------------------------------------------------------------------

    def torso_position(self) -> np.ndarray:
        """World position (m) of the torso origin (the middle plate's centre)."""
        a = self._pos_adr
        return self.data.sensordata[a:a + 3].copy()

    def torso_height(self) -> float:
        """Height (m) of the torso origin above the floor."""
        return float(self.data.sensordata[self._pos_adr + 2])

    def torso_velocity(self) -> np.ndarray:
        """Linear velocity (m/s) of the torso origin in the WORLD frame (x is forward)."""
        a = self._vel_adr
        return self.data.sensordata[a:a + 3].copy()

    def torso_orientation(self) -> np.ndarray:
        """The torso's orientation quaternion (w, x, y, z) in the world frame."""
        a = self._quat_adr
        return self.data.sensordata[a:a + 4].copy()

    def torso_upright(self) -> float:
        """Projection of the torso z axis on world z (1 upright, -1 on its back)."""
        return float(self.data.xmat[self._torso_id, 8])

    def forward_distance(self) -> float:
        """Torso x minus its x at the last reset (m): the distance walked forward.

        "Last reset" is the end of ``physics.reset_context()`` (``env.reset()`` uses it);
        for a Physics never reset it is measured from the origin.
        """
        return float(self.data.xpos[self._torso_id, 0] - self._start_xy[0])

    def distance_from_origin(self) -> float:
        """Horizontal (xy) distance of the torso from the world origin (m): the CMA-ES fitness."""
        return float(np.hypot(*self.data.xpos[self._torso_id, :2]))

    def observation_arrays(self) -> dict[str, np.ndarray]:
        """The task observations from one copy of ``sensordata`` (cheap: once per step).

        Same values as the accessors above; the arrays are fresh each call (views of a new
        copy), so consecutive observations never share memory.
        """
        sd = self.data.sensordata.copy()
        sl = self._obs_slices
        knee = np.degrees(sd[sl["knee"]], out=sd[sl["knee"]])
        knee += KNEE_REST_DEG
        return {
            "knee_angles_deg": knee,
            "hip_angles_deg": np.degrees(sd[sl["hip"]], out=sd[sl["hip"]]),
            "torso_height_m": sd[sl["pos"]][2:3].reshape(()),
            "torso_upright": np.array(self.data.xmat[self._torso_id, 8]),
            "torso_velocity_mps": sd[sl["vel"]],
            "torso_orientation": sd[sl["quat"]],
            "foot_contacts": (sd[sl["touch"]] > 0.0).astype(np.float64),
        }

    # Checks -----------------------------------------------------------------------------

    def check_divergence(self):
        """Raise ``PhysicsError`` on NaN/inf, runaway velocities or the torso under the floor.

        MuJoCo's own warnings (bad qacc, contact buffer full, ...) already raise in
        ``physics.step`` through dm_control.
        """
        qpos, qvel = self.data.qpos, self.data.qvel
        # One reduction each (this runs every control step): NaN and inf propagate into them.
        speed2 = float(np.dot(qvel, qvel))
        if not (math.isfinite(float(qpos.sum())) and speed2 < _MAX_QVEL**2):
            bad = "non-finite qpos/qvel" if not (np.isfinite(qpos).all() and np.isfinite(
                qvel).all()) else f"|qvel| = {math.sqrt(speed2):.3g} > {_MAX_QVEL:g}"
            raise control.PhysicsError(f"Tigrillo diverged at t={self.data.time:.3f} s: {bad}")
        z = float(self.data.xpos[self._torso_id, 2])
        if z < _MIN_TORSO_Z_M:
            raise control.PhysicsError(f"Tigrillo sank through the floor at "
                                       f"t={self.data.time:.3f} s: torso z = {z:.4f} m < "
                                       f"{_MIN_TORSO_Z_M} m")

    # Starting states --------------------------------------------------------------------

    def lowest_foot_clearance(self) -> float:
        """Height (m) of the lowest foot's bottom above the floor (negative: penetrating)."""
        feet = self.named.data.geom_xpos[list(FEET), 2]
        radius = self.named.model.geom_size[list(FEET), 0]
        return float(np.min(feet - radius))


def _as_slice(adr, width: int) -> slice:
    """Consecutive sensors (each ``width`` wide, starting at ``adr``) as one slice."""
    adr = [int(a) for a in adr]
    if adr != list(range(adr[0], adr[0] + width * len(adr), width)):
        raise KeyError(f"{ROBOT_XML.name}: sensors at {adr} are not consecutive")  # a model bug
    return slice(adr[0], adr[0] + width * len(adr))


def home_qpos(physics: mujoco.Physics) -> np.ndarray:
    """The keyframe ``home`` (standing rest pose) of ``physics``' model, as a copy."""
    key = physics.model.name2id(HOME_KEY, "key")
    return np.array(physics.model.key_qpos[key], dtype=float)


def physics_from_variant(variant: BodyVariant | Mapping[str, Any] | None = None,
                         **overrides: Any) -> Physics:
    """A :class:`Physics` of the variant, reset to keyframe ``home`` (hip targets 0)."""
    physics = Physics.from_xml_string(make_model(variant, **overrides))
    with physics.reset_context():
        physics.data.qpos[:] = home_qpos(physics)
        physics.data.ctrl[:] = 0.0
    return physics


# ---------------------------------------------------------------------------------------------
# Tasks.


_COS_UPRIGHT = math.cos(math.radians(UPRIGHT_DEG))


def _at_least(x: float, bound: float, margin: float) -> float:
    """``rewards.tolerance``: 1 at ``x >= bound``, linear down to 0 at ``bound - margin``."""
    return rewards.tolerance(x, bounds=(bound, float("inf")), margin=margin, sigmoid="linear",
                             value_at_margin=0.0)


def _upright_reward(physics: Physics) -> float:
    """1 while the torso z axis is within ``UPRIGHT_DEG`` of vertical, linear to 0 upside down."""
    return _at_least(physics.torso_upright(), _COS_UPRIGHT, 1.0 + _COS_UPRIGHT)


class TigrilloTask(base.Task):
    """Common parts of the Tigrillo tasks: degree actions, observations, starts, checks."""

    def __init__(self, random=None):
        super().__init__(random=random)
        lo, hi = HIP_RANGE_DEG
        self._action_spec = specs.BoundedArray(
            shape=(len(LEGS),), dtype=np.float64, minimum=np.full(len(LEGS), lo),
            maximum=np.full(len(LEGS), hi), name="hip_targets_deg")

    def action_spec(self, physics):
        """Four hip target angles in degrees, leg order, bounded by the joint range."""
        return self._action_spec

    def observation_spec(self, physics):
        four = (len(LEGS),)
        return collections.OrderedDict(
            knee_angles_deg=specs.Array(four, np.float64, "knee_angles_deg"),
            hip_angles_deg=specs.Array(four, np.float64, "hip_angles_deg"),
            torso_height_m=specs.Array((), np.float64, "torso_height_m"),
            torso_upright=specs.BoundedArray((), np.float64, -1.0, 1.0, "torso_upright"),
            torso_velocity_mps=specs.Array((3,), np.float64, "torso_velocity_mps"),
            torso_orientation=specs.Array((4,), np.float64, "torso_orientation"),
            foot_contacts=specs.BoundedArray(four, np.float64, 0.0, 1.0, "foot_contacts"),
        )

    def initialize_episode(self, physics):
        """The home pose, slightly perturbed (hips, knees above their stops, yaw, lift)."""
        rnd = self.random
        qpos = home_qpos(physics)
        qpos[physics._hip_qpos_adr] += np.radians(rnd.uniform(-_INIT_HIP_DEG, _INIT_HIP_DEG, 4))
        qpos[physics._knee_qpos_adr] += np.radians(rnd.uniform(0.0, _INIT_KNEE_DEG, 4))
        yaw = math.radians(rnd.uniform(-_INIT_YAW_DEG, _INIT_YAW_DEG))
        qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
        physics.data.qpos[:] = qpos
        physics.data.qvel[:] = 0.0
        physics.data.ctrl[:] = 0.0
        _mj.mj_kinematics(physics.model.ptr, physics.data.ptr)
        lift = rnd.uniform(0.0, _INIT_LIFT_M)
        physics.data.qpos[2] += lift - physics.lowest_foot_clearance()
        super().initialize_episode(physics)

    def before_step(self, action, physics):
        physics.set_hip_targets_deg(action)

    def after_step(self, physics):
        super().after_step(physics)
        physics.check_divergence()

    def get_observation(self, physics):
        return collections.OrderedDict(physics.observation_arrays())


class Stand(TigrilloTask):
    """Stay upright with the torso high: upright x height terms, each in [0, 1]."""

    def get_reward(self, physics):
        height = _at_least(physics.torso_height(), STAND_HEIGHT_M, STAND_HEIGHT_M)
        return float(_upright_reward(physics) * height)


class Walk(TigrilloTask):
    """Walk forward (world +x): speed term (linear 0..``desired_speed_mps``) x upright."""

    def __init__(self, desired_speed_mps: float = WALK_SPEED_MPS, random=None):
        if not (math.isfinite(desired_speed_mps) and desired_speed_mps > 0):
            raise ValueError(f"desired_speed_mps={desired_speed_mps!r} must be > 0")
        self._desired_speed_mps = float(desired_speed_mps)
        super().__init__(random=random)

    def get_reward(self, physics):
        speed = _at_least(physics.torso_velocity()[0], self._desired_speed_mps,
                          self._desired_speed_mps)
        return float(_upright_reward(physics) * speed)


def _environment(task, time_limit, variant, environment_kwargs):
    physics = Physics.from_xml_string(make_model(variant))
    kwargs = dict(environment_kwargs or {})
    if "n_sub_steps" not in kwargs:
        kwargs.setdefault("control_timestep", CONTROL_TIMESTEP_S)
    return control.Environment(physics, task, time_limit=time_limit, **kwargs)


@SUITE.add("benchmarking")
def stand(time_limit=_STAND_TIME_LIMIT_S, random=None, environment_kwargs=None, variant=None):
    """Stand: keep the torso upright and above ``STAND_HEIGHT_M``."""
    return _environment(Stand(random=random), time_limit, variant, environment_kwargs)


@SUITE.add("benchmarking")
def walk(time_limit=_WALK_TIME_LIMIT_S, random=None, environment_kwargs=None, variant=None,
         desired_speed_mps=WALK_SPEED_MPS):
    """Walk: move forward at ``desired_speed_mps`` or faster while upright."""
    task = Walk(desired_speed_mps=desired_speed_mps, random=random)
    return _environment(task, time_limit, variant, environment_kwargs)


def load(task_name: str, task_kwargs: Mapping[str, Any] | None = None,
         environment_kwargs: Mapping[str, Any] | None = None) -> control.Environment:
    """A Tigrillo environment by task name, like ``dm_control.suite.load``.

    ``task_kwargs`` go to the task factory (``time_limit``, ``random``, ``variant``, ...).
    """
    if task_name not in SUITE:
        raise ValueError(f"unknown Tigrillo task {task_name!r}; allowed: {sorted(SUITE)}")
    kwargs = dict(task_kwargs or {})
    if environment_kwargs is not None:
        kwargs["environment_kwargs"] = dict(environment_kwargs)
    return SUITE[task_name](**kwargs)
