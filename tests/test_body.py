"""The Tigrillo body: model, variants, Physics accessors, tasks, dm_env contract, stability."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from absl.testing import absltest
from dm_control.rl import control
from dm_env import test_utils

from tigrillo_lib.body import tigrillo as T

TASKS = ("stand", "walk")
# Element kinds that must all carry a name (the world body is named "world" by MuJoCo).
_NAMED = {
    "body": mujoco.mjtObj.mjOBJ_BODY, "joint": mujoco.mjtObj.mjOBJ_JOINT,
    "geom": mujoco.mjtObj.mjOBJ_GEOM, "site": mujoco.mjtObj.mjOBJ_SITE,
    "actuator": mujoco.mjtObj.mjOBJ_ACTUATOR, "sensor": mujoco.mjtObj.mjOBJ_SENSOR,
    "camera": mujoco.mjtObj.mjOBJ_CAMERA, "light": mujoco.mjtObj.mjOBJ_LIGHT,
    "material": mujoco.mjtObj.mjOBJ_MATERIAL, "texture": mujoco.mjtObj.mjOBJ_TEXTURE,
    "key": mujoco.mjtObj.mjOBJ_KEY,
}
_COUNT = {"body": "nbody", "joint": "njnt", "geom": "ngeom", "site": "nsite",
          "actuator": "nu", "sensor": "nsensor", "camera": "ncam", "light": "nlight",
          "material": "nmat", "texture": "ntex", "key": "nkey"}


@pytest.fixture(scope="module")
def model():
    return T.model_from_variant()


def _rollout(seed, n_steps=60, task="walk", actions_seed=123):
    """Observations and rewards of ``n_steps`` random-action steps from a seeded reset."""
    env = T.load(task, task_kwargs={"random": seed})
    rng = np.random.default_rng(actions_seed)
    spec = env.action_spec()
    ts = env.reset()
    obs, rew = [ts.observation], []
    for _ in range(n_steps):
        action = rng.uniform(spec.minimum / 3, spec.maximum / 3)
        ts = env.step(action)
        obs.append(ts.observation)
        rew.append(ts.reward)
    return env, obs, rew


# --- The model ------------------------------------------------------------------------------


def test_every_element_is_named_and_there_are_cameras(model):
    for kind, obj in _NAMED.items():
        names = [mujoco.mj_id2name(model, obj, i) for i in range(getattr(model, _COUNT[kind]))]
        assert all(names), f"unnamed {kind}(s): ids {[i for i, n in enumerate(names) if not n]}"
        assert len(set(names)) == len(names), f"duplicate {kind} names"
    assert model.ncam >= 2
    cams = [model.camera(i) for i in range(model.ncam)]
    assert {c.name for c in cams} == set(T.CAMERAS)
    tracking = {mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM, mujoco.mjtCamLight.mjCAMLIGHT_TRACK}
    assert any(mujoco.mjtCamLight(c.mode[0]) in tracking for c in cams)
    assert model.nlight >= 1


def test_paper_masses_sizes_and_si_units(model):
    m = model
    assert m.body("torso").mass[0] == pytest.approx(0.30 + 0.03 + 0.10 + 4 * 0.067)
    assert m.body("FL_femur").mass[0] == pytest.approx(0.352, abs=1e-3)
    assert m.body("HR_tibia").mass[0] == pytest.approx(0.452, abs=1e-3)
    assert m.body_mass.sum() == pytest.approx(3.915, abs=2e-3)  # SPEC: about 3.9 kg
    # The SDF inertia tensors are those of uniform solids: MuJoCo's geom-derived ones match.
    np.testing.assert_allclose(m.body("FL_femur").inertia, [1.45082937533e-4] * 2 + [2.81486701762e-6], rtol=1e-6)
    np.testing.assert_allclose(m.body("FL_tibia").inertia, [3.07172363297e-4] * 2 + [3.61911473694e-6], rtol=1e-6)
    np.testing.assert_allclose(m.geom("front_box").size, [0.04, 0.07, 0.015])
    np.testing.assert_allclose(m.geom("FL_foot").size[0], 0.006)
    assert m.opt.timestep == T.PHYSICS_TIMESTEP_S
    np.testing.assert_allclose(m.opt.gravity, [0, 0, -9.81])
    # Hips at x = +-0.0745 (front) and +-0.0495 (hind) laterally: our y.
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    np.testing.assert_allclose([d.body(f"{leg}_femur").xpos[1] for leg in T.LEGS],
                               [0.0745, -0.0745, 0.0495, -0.0495])
    assert d.body("FL_femur").xpos[0] > 0 > d.body("HL_femur").xpos[0]  # forward is +x


def test_joints_springs_limits_and_actuators_in_leg_order(model):
    m = model
    assert [m.actuator(i).name for i in range(m.nu)] == list(T.HIP_ACTUATORS)
    assert [m.joint(m.actuator(i).trnid[0]).name for i in range(m.nu)] == list(T.HIP_JOINTS)
    for i, name in enumerate(T.KNEE_JOINTS):
        j = m.joint(name)
        np.testing.assert_allclose(j.range, [T.KNEE_LOWER_RAD[i], math.pi / 2])
        assert j.stiffness[0] == pytest.approx(T.KNEE_STIFFNESS_NM_PER_RAD[i])
        assert j.damping[0] == pytest.approx(T.KNEE_DAMPING_NMS_PER_RAD[i])
        assert m.qpos_spring[j.qposadr[0]] == 0.0  # spring at the SDF rest pose (sensor 33.807 deg)
        assert m.qpos0[j.qposadr[0]] == pytest.approx(T.KNEE_LOWER_RAD[i])
    for name in T.HIP_JOINTS:
        np.testing.assert_allclose(m.joint(name).range, T.HIP_RANGE_RAD)
    np.testing.assert_allclose(m.actuator_gainprm[:, 0], 50.0)
    np.testing.assert_allclose(m.actuator_forcerange, [[-5.0, 5.0]] * 4)
    assert (m.actuator_biasprm[:, 2] < 0).all()  # damped (dampratio 1)
    np.testing.assert_allclose(m.actuator_ctrlrange, [T.HIP_RANGE_RAD] * 4)


def test_home_keyframe_is_qpos0_with_feet_on_the_floor(model):
    key = model.key(T.HOME_KEY)
    np.testing.assert_allclose(key.qpos, model.qpos0)
    physics = T.physics_from_variant()
    np.testing.assert_allclose(physics.hip_angles_deg(), 0.0, atol=1e-12)
    np.testing.assert_allclose(physics.knee_angles_deg(),
                               np.degrees(T.KNEE_LOWER_RAD) + T.KNEE_REST_DEG)
    assert physics.lowest_foot_clearance() == pytest.approx(0.0, abs=2e-5)
    assert physics.torso_upright() == pytest.approx(1.0)
    np.testing.assert_allclose(T.home_qpos(physics), key.qpos)


# --- Variants -------------------------------------------------------------------------------


def test_variants_change_what_they_say():
    base = T.model_from_variant()
    real = T.model_from_variant(mass_model="real_robot")
    assert real.body_mass.sum() == pytest.approx(T.REAL_ROBOT_MASS_KG, abs=1e-6)
    assert real.body("torso").mass[0] == pytest.approx(base.body("torso").mass[0])
    assert real.body("FL_femur").mass[0] / real.body("FL_tibia").mass[0] == pytest.approx(
        base.body("FL_femur").mass[0] / base.body("FL_tibia").mass[0])

    soft = T.model_from_variant(T.VARIANTS["soft_springs"])
    np.testing.assert_allclose(soft.jnt_stiffness[[soft.joint(n).id for n in T.KNEE_JOINTS]],
                               np.array(T.KNEE_STIFFNESS_NM_PER_RAD) / 40)
    other = T.model_from_variant(foot_friction=0.7, hip_kp_Nm_per_rad=20, hip_force_limit_Nm=2.5,
                                 timestep_s=0.0005, knee_damping_scale=2.0)
    assert other.geom("FL_foot").friction[0] == 0.7
    assert other.geom("FL_foot").priority[0] > other.geom("floor").priority[0]
    np.testing.assert_allclose(other.actuator_gainprm[:, 0], 20.0)
    np.testing.assert_allclose(other.actuator_forcerange, [[-2.5, 2.5]] * 4)
    assert other.opt.timestep == 0.0005
    assert other.joint("HR_knee").damping[0] == pytest.approx(0.24)
    # A variant object and overrides compose; make_model returns XML text.
    v = T.BodyVariant(mass_model="real_robot")
    xml = T.make_model(v, foot_friction=2.0)
    assert isinstance(xml, str) and xml.lstrip().startswith("<mujoco")
    assert mujoco.MjModel.from_xml_string(xml).geom("HL_foot").friction[0] == 2.0


@pytest.mark.parametrize("kwargs, field", [
    ({"leg_density": 3.0}, "leg_density"),
    ({"mass_model": "steel"}, "mass_model"),
    ({"knee_stiffness_scale": 0.0}, "knee_stiffness_scale"),
    ({"knee_stiffness_scale": -1.0}, "knee_stiffness_scale"),
    ({"foot_friction": 50.0}, "foot_friction"),
    ({"hip_kp_Nm_per_rad": float("nan")}, "hip_kp_Nm_per_rad"),
    ({"hip_force_limit_Nm": "5"}, "hip_force_limit_Nm"),
    ({"timestep_s": 0.1}, "timestep_s"),
    ({"hip_dampratio": True}, "hip_dampratio"),
])
def test_bad_variant_is_a_value_error_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        T.make_model(**kwargs)


def test_unknown_variant_field_lists_allowed_fields():
    with pytest.raises(ValueError, match="allowed.*foot_friction"):
        T.BodyVariant.from_kwargs(friction=1.0)


def test_unknown_task_is_a_value_error_listing_tasks():
    with pytest.raises(ValueError, match=r"'run'.*allowed.*stand.*walk"):
        T.load("run")


def test_tasks_reject_a_control_step_that_is_not_a_multiple_of_the_physics_step():
    with pytest.raises(ValueError):
        T.load("stand", task_kwargs={"variant": {"timestep_s": 0.003}})


# --- Physics accessors -----------------------------------------------------------------------


def test_accessors_speak_degrees_metres_and_leg_order():
    physics = T.physics_from_variant()
    got = physics.set_hip_targets_deg([200.0, -200.0, 10.0, -10.0])
    np.testing.assert_allclose(got, [T.HIP_RANGE_DEG[1], T.HIP_RANGE_DEG[0], 10.0, -10.0])
    np.testing.assert_allclose(physics.data.ctrl, np.radians(got))
    np.testing.assert_allclose(physics.hip_targets_deg(), got)
    with pytest.raises(ValueError):
        physics.set_hip_targets_deg([1.0, 2.0])
    # Hold FL at +20 deg in the air: its hip angle reads about +20 and the foot moves forward.
    def foot_ahead_of_torso():
        return physics.named.data.geom_xpos["FL_foot", 0] - physics.named.data.xpos["torso", 0]

    physics.named.data.qpos["root"][2] = 3.0  # falls 0.45 m in the 0.3 s below
    physics.forward()
    ahead_at_rest = foot_ahead_of_torso()
    physics.set_hip_targets_deg([20.0, 0.0, 0.0, 0.0])
    physics.step(300)
    hips = physics.hip_angles_deg()
    assert hips[0] == pytest.approx(20.0, abs=1.0) and abs(hips[1]) < 1.0
    assert foot_ahead_of_torso() > ahead_at_rest + 0.015  # the torso counter-rotates
    np.testing.assert_allclose(physics.torso_position(), physics.named.data.xpos["torso"])
    q = physics.torso_orientation()
    assert q.shape == (4,) and np.linalg.norm(q) == pytest.approx(1.0)
    np.testing.assert_allclose(np.abs(q), np.abs(physics.named.data.xquat["torso"]), atol=1e-9)
    assert not physics.foot_contacts().any()  # in the air
    assert physics.distance_from_origin() == pytest.approx(
        float(np.hypot(*physics.named.data.xpos["torso", :2])))


def test_standing_feet_touch_and_forward_distance_is_from_the_reset():
    env = T.load("stand", task_kwargs={"random": 3})
    env.reset()
    physics = env.physics
    x_start = physics.named.data.xpos["torso", 0]
    for _ in range(25):
        env.step(np.zeros(4))
    assert physics.foot_contacts().all()
    assert physics.foot_forces().sum() == pytest.approx(
        physics.named.model.body_subtreemass["torso"] * 9.81, rel=0.15)
    assert physics.forward_distance() == pytest.approx(
        physics.named.data.xpos["torso", 0] - x_start)
    assert physics.torso_velocity().shape == (3,)
    # The task's one-copy observation path agrees with the accessors.
    obs = physics.observation_arrays()
    np.testing.assert_array_equal(obs["knee_angles_deg"], physics.knee_angles_deg())
    np.testing.assert_array_equal(obs["hip_angles_deg"], physics.hip_angles_deg())
    np.testing.assert_array_equal(obs["torso_height_m"], physics.torso_height())
    np.testing.assert_array_equal(obs["torso_upright"], physics.torso_upright())
    np.testing.assert_array_equal(obs["torso_velocity_mps"], physics.torso_velocity())
    np.testing.assert_array_equal(obs["torso_orientation"], physics.torso_orientation())
    np.testing.assert_array_equal(obs["foot_contacts"], physics.foot_contacts())


# --- Tasks ----------------------------------------------------------------------------------


@pytest.mark.parametrize("task", TASKS)
def test_observations_match_spec_are_finite_and_rewards_in_unit_interval(task):
    env, obs, rew = _rollout(seed=0, task=task)
    spec = env.observation_spec()
    assert list(spec) == list(obs[0])
    for o in obs:
        for k, s in spec.items():
            s.validate(o[k])
            assert o[k].dtype == np.float64 and np.isfinite(o[k]).all(), k
    assert all(0.0 <= r <= 1.0 for r in rew)
    assert set(np.unique(obs[-1]["foot_contacts"])) <= {0.0, 1.0}


def test_action_is_degrees_and_clipped():
    env = T.load("walk", task_kwargs={"random": 0})
    spec = env.action_spec()
    np.testing.assert_allclose(spec.minimum, T.HIP_RANGE_DEG[0])
    np.testing.assert_allclose(spec.maximum, T.HIP_RANGE_DEG[1])
    env.reset()
    env.step(np.array([25.0, -25.0, 1000.0, 0.0]))
    np.testing.assert_allclose(np.degrees(env.physics.data.ctrl), [25.0, -25.0, T.HIP_RANGE_DEG[1], 0.0])


def test_same_seed_same_trajectory():
    _, obs_a, rew_a = _rollout(seed=7)
    _, obs_b, rew_b = _rollout(seed=7)
    for a, b in zip(obs_a, obs_b, strict=True):
        for k in a:
            np.testing.assert_array_equal(a[k], b[k])
    assert rew_a == rew_b


def test_initial_state_is_randomised_by_the_seed_only_slightly():
    starts = []
    for seed in (1, 2, 1):
        env = T.load("stand", task_kwargs={"random": seed})
        env.reset()
        starts.append(env.physics.data.qpos.copy())
        physics = env.physics
        assert physics.lowest_foot_clearance() >= -1e-9
        knees = physics.knee_joint_angles_rad()
        assert (knees >= np.array(T.KNEE_LOWER_RAD) - 1e-12).all()
        assert np.abs(physics.hip_angles_deg()).max() <= 3.0
        assert physics.torso_upright() > 0.999
    assert not np.array_equal(starts[0], starts[1])
    np.testing.assert_array_equal(starts[0], starts[2])


def test_consecutive_observations_do_not_share_memory():
    env = T.load("walk", task_kwargs={"random": 0})
    first = env.reset().observation
    second = env.step(np.zeros(4)).observation
    third = env.step(np.full(4, 10.0)).observation
    buffers = [env.physics.data.qpos, env.physics.data.sensordata, env.physics.data.xpos,
               env.physics.data.xmat]
    for k in first:
        assert not np.shares_memory(first[k], second[k]), k
        assert not np.shares_memory(second[k], third[k]), k
        assert not any(np.shares_memory(third[k], b) for b in buffers), k


def test_it_stands_for_10_s_with_hips_held_at_zero():
    """From the initial pose with hips at 0: after 10 s upright (<15 deg), torso above 0.10 m."""
    for seed in (0, 1):
        env = T.load("stand", task_kwargs={"random": seed, "time_limit": 10.0})
        ts = env.reset()
        lowest_knee_margin = np.inf
        while not ts.last():
            ts = env.step(np.zeros(4))
            knees = env.physics.knee_joint_angles_rad()
            lowest_knee_margin = min(lowest_knee_margin,
                                     float(np.min(knees - np.array(T.KNEE_LOWER_RAD))),
                                     float(np.min(T.KNEE_UPPER_RAD - knees)))
        physics = env.physics
        assert physics.time() == pytest.approx(10.0)
        tilt_deg = math.degrees(math.acos(min(1.0, physics.torso_upright())))
        assert tilt_deg < 15.0
        assert physics.torso_height() > T.STAND_HEIGHT_M
        assert lowest_knee_margin > -math.radians(0.5)  # within limits (soft-limit slack)
        assert np.isfinite(physics.data.qpos).all() and np.isfinite(physics.data.qvel).all()
        assert np.linalg.norm(physics.torso_velocity()) < 1e-3  # it has settled
        assert ts.reward > 0.99


def test_real_robot_masses_stand_too():
    env = T.load("stand", task_kwargs={"random": 0, "variant": T.VARIANTS["real_robot_mass"]})
    ts = env.reset()
    while not ts.last():
        ts = env.step(np.zeros(4))
    assert env.physics.torso_upright() > math.cos(math.radians(15.0))
    assert env.physics.torso_height() > T.STAND_HEIGHT_M


def test_mujoco_rollout_of_make_model_matches_the_environment():
    """The gait search's open-loop ``mujoco.rollout`` and ``env.step`` give one trajectory."""
    from mujoco import rollout

    env = T.load("walk", task_kwargs={"random": 5})
    env.reset()
    physics = env.physics
    full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.empty(mujoco.mj_stateSize(physics.model.ptr, full))
    mujoco.mj_getState(physics.model.ptr, physics.data.ptr, state0, full)
    actions_deg = np.random.default_rng(0).uniform(-30.0, 30.0, (40, 4))
    qpos_env = []
    for a in actions_deg:
        env.step(a)
        qpos_env.append(physics.data.qpos.copy())
    model = T.model_from_variant()
    n_sub = round(T.CONTROL_TIMESTEP_S / T.PHYSICS_TIMESTEP_S)
    ctrl = np.repeat(np.radians(actions_deg), n_sub, axis=0)[None]  # radians, actuator order
    states, _ = rollout.rollout(model, mujoco.MjData(model), state0[None], ctrl)
    qpos_rollout = states[0, n_sub - 1::n_sub, 1:1 + model.nq]  # FULLPHYSICS: time, qpos, ...
    np.testing.assert_array_equal(qpos_rollout, np.array(qpos_env))


# --- Instability ----------------------------------------------------------------------------


def test_an_unstable_simulation_raises_physics_error():
    # A stiff undamped servo at a 5 ms step is explicitly unstable.
    variant = {"hip_kp_Nm_per_rad": 1000.0, "hip_force_limit_Nm": 100.0, "hip_dampratio": 0.0,
               "timestep_s": 0.005}
    env = T.load("walk", task_kwargs={"random": 0, "variant": variant},
                 environment_kwargs={"n_sub_steps": 4})
    env.reset()
    with pytest.raises(control.PhysicsError, match="diverged"):
        for k in range(200):
            env.step(np.full(4, 60.0 * (-1) ** (k // 10)))


def test_nan_and_sinking_through_the_floor_raise_physics_error():
    env = T.load("stand", task_kwargs={"random": 0})
    env.reset()
    env.physics.data.qvel[0] = np.nan
    with pytest.raises(control.PhysicsError):
        env.step(np.zeros(4))
    physics = T.physics_from_variant()
    physics.named.data.qpos["root"][2] = -0.2
    physics.forward()
    with pytest.raises(control.PhysicsError, match="floor"):
        physics.check_divergence()


# --- dm_env's contract, for each task ---------------------------------------------------------


class _Contract(test_utils.EnvironmentTestMixin):
    task = ""

    def make_object_under_test(self):
        return T.load(self.task, task_kwargs={"random": 0, "time_limit": 0.5})

    def make_action_sequence(self):  # long enough to reach the end of an episode twice
        rng = np.random.default_rng(0)
        spec = self.environment.action_spec()
        for _ in range(60):
            yield rng.uniform(spec.minimum, spec.maximum)


class StandContractTest(_Contract, absltest.TestCase):
    task = "stand"


class WalkContractTest(_Contract, absltest.TestCase):
    task = "walk"
