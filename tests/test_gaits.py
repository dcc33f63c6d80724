"""CMA-ES wrapper, batched rollouts against the dm_control task, gait files."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from tigrillo_lib import cpg, gaits
from tigrillo_lib.cpg import CPGParams
from tigrillo_lib.gaits import RolloutConfig, SearchConfig


# ----------------------------------------------------------------------------- CMA-ES core
def _sphere(centre):
    def f(X):
        return -np.sum((X - centre) ** 2, axis=1)
    return f


def test_cmaes_converges_on_sphere():
    centre = np.array([0.2, 0.7, 0.45, 0.9, 0.33])
    res = gaits.run_cmaes(_sphere(centre), 5, seed=3, generations=80, progress=False)
    assert np.abs(res.best_x - centre).max() < 1e-3
    assert np.abs(res.mean_x - centre).max() < 1e-3
    assert res.best_fitness > -1e-6
    log = res.log
    assert list(log.columns) == ["generation", "best", "mean", "std", "sigma", "best_so_far",
                                 "evaluations"]
    assert len(log) == 80 and log["evaluations"].iloc[-1] == 80 * 25
    assert log["sigma"].iloc[-1] < 0.01 * log["sigma"].iloc[0]
    assert np.all(np.diff(log["best_so_far"]) >= 0)
    assert res.population.shape == (80, 25, 5) and res.fitness.shape == (80, 25)
    assert res.population.min() >= 0.0 and res.population.max() <= 1.0  # bounds [0, 1]


def test_cmaes_respects_bounds_when_optimum_is_outside():
    res = gaits.run_cmaes(_sphere(np.array([1.5, -0.5])), 2, seed=2, generations=40,
                          progress=False)
    np.testing.assert_allclose(res.best_x, [1.0, 0.0], atol=1e-3)


def test_seeded_search_is_reproducible_and_leaves_global_rng_alone():
    np.random.seed(123)  # noqa: NPY002 (the legacy global RNG is what pycma would touch)
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    a = gaits.run_cmaes(_sphere(np.full(4, 0.3)), 4, seed=7, generations=5, progress=False)
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002  # pycma did not reseed np.random
    np.random.seed(999)  # noqa: NPY002 -- the global RNG does not influence the search either
    b = gaits.run_cmaes(_sphere(np.full(4, 0.3)), 4, seed=7, generations=5, progress=False)
    np.testing.assert_array_equal(a.population, b.population)
    c = gaits.run_cmaes(_sphere(np.full(4, 0.3)), 4, seed=8, generations=5, progress=False)
    assert not np.array_equal(a.population, c.population)


class _Interrupt(Exception):
    pass


def test_resumed_search_equals_uninterrupted(tmp_path):
    f = _sphere(np.array([0.1, 0.8, 0.5]))
    full = gaits.run_cmaes(f, 3, seed=5, generations=8, progress=False)
    calls = {"n": 0}

    def dies_at_gen_5(X):
        calls["n"] += 1
        if calls["n"] == 5:
            raise _Interrupt
        return f(X)

    ck = tmp_path / "ck.pkl"
    with pytest.raises(_Interrupt):
        gaits.run_cmaes(dies_at_gen_5, 3, seed=5, generations=8, checkpoint=ck, progress=False)
    assert ck.exists() and not list(tmp_path.glob("*.tmp"))
    resumed = gaits.run_cmaes(f, 3, seed=5, generations=8, checkpoint=ck, progress=False)
    np.testing.assert_array_equal(resumed.population, full.population)
    np.testing.assert_array_equal(resumed.fitness, full.fitness)
    assert resumed.log.equals(full.log)
    np.testing.assert_array_equal(resumed.mean_x, full.mean_x)
    # a finished checkpoint asked for more generations continues it
    more = gaits.run_cmaes(f, 3, seed=5, generations=10, checkpoint=ck, progress=False)
    longer = gaits.run_cmaes(f, 3, seed=5, generations=10, progress=False)
    np.testing.assert_array_equal(more.population, longer.population)
    with pytest.raises(ValueError, match="already holds 10 generations"):
        gaits.run_cmaes(f, 3, seed=5, generations=4, checkpoint=ck, progress=False)
    # another search's checkpoint is refused
    with pytest.raises(ValueError, match="seed"):
        gaits.run_cmaes(f, 3, seed=6, generations=8, checkpoint=ck, progress=False)


def test_bad_cma_inputs():
    for seed in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="seed"):
            gaits.make_es(3, seed=seed)
    with pytest.raises(ValueError, match="sigma0"):
        gaits.make_es(3, seed=1, sigma0=0.0)
    with pytest.raises(ValueError, match="fitness"):
        gaits.run_cmaes(lambda X: np.zeros(3), 2, seed=1, generations=1, progress=False)
    with pytest.raises(ValueError, match="gait"):
        SearchConfig(gait="gallop")
    with pytest.raises(ValueError, match="seed"):
        SearchConfig(seed=0)
    with pytest.raises(ValueError, match="frequency_hz"):
        SearchConfig(frequency_hz=50.0)
    with pytest.raises(ValueError, match="settle_s"):
        RolloutConfig(duration_s=1.0, settle_s=2.0)
    with pytest.raises(ValueError, match="fitness"):
        RolloutConfig(fitness="speed")
    with pytest.raises(ValueError, match="control"):
        RolloutConfig(control="10ms")


# ----------------------------------------------------------------------------- rollouts
SHORT = RolloutConfig(duration_s=1.0, settle_s=0.2)


@pytest.fixture(scope="module")
def evaluator():
    with gaits.RolloutEvaluator(rollout=SHORT) as ev:
        yield ev


def _gen(n, seed=0, gait="walking"):
    rng = np.random.default_rng(seed)
    return [CPGParams.from_normalised(rng.uniform(0.2, 0.8, len(CPGParams.FREE[gait])), gait)
            for _ in range(n)]


def _env_from_home(ev):
    from tigrillo_lib.body import load

    env = load("walk", task_kwargs={"random": 0})
    env.reset()
    ph = env.physics
    with ph.reset_context():  # the evaluator's start: keyframe home, still, targets 0
        ph.data.qpos[:] = ph.model.key_qpos[ph.model.name2id("home", "key")]
        ph.data.qvel[:] = 0.0
        ph.data.ctrl[:] = 0.0
    import mujoco

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s = np.empty(mujoco.mj_stateSize(ph.model.ptr, spec))
    mujoco.mj_getState(ph.model.ptr, ph.data.ptr, s, spec)
    return env, s, ph.data.qacc_warmstart.copy()


def test_home_state_matches_environment_start(evaluator):
    _, s, w = _env_from_home(evaluator)
    np.testing.assert_array_equal(evaluator.initial_state, s)
    np.testing.assert_array_equal(evaluator.initial_warmstart, w)


def test_rollout_equals_stepping_the_environment(evaluator):
    """50 Hz actions held for 20 ms by the env == zero-order-held 1 ms ctrl in rollout."""
    params = _gen(3)
    t50 = cpg.targets(params, SHORT.duration_s, rate="50hz")  # degrees, [3, 50, 4]
    ctrl = evaluator.controls(params)
    np.testing.assert_array_equal(ctrl, np.deg2rad(cpg.hold(t50, 20)))
    states = evaluator.rollout(ctrl).copy()
    nq = evaluator.model.nq
    for b in range(3):
        env, s0, w0 = _env_from_home(evaluator)
        np.testing.assert_array_equal(s0, evaluator.initial_state)
        for k in range(t50.shape[1]):
            env.step(t50[b, k])
            np.testing.assert_array_equal(env.physics.data.qpos, states[b, 20 * k + 19, 1:1 + nq],
                                          err_msg=f"rollout {b}, control step {k}")
            np.testing.assert_array_equal(env.physics.data.qvel,
                                          states[b, 20 * k + 19, 1 + nq:1 + nq + evaluator.model.nv])
    # a gait actually moves the body (the comparison is not between two resting robots)
    assert np.abs(states[:, -1, 1:3] - states[:, 0, 1:3]).max() > 1e-3


def test_rollout_equals_physics_stepping_at_1ms(evaluator):
    import mujoco

    params = _gen(2, seed=4)
    one_ms = np.deg2rad(cpg.targets(params, 0.3))  # [2, 300, 4]
    states = evaluator.rollout(one_ms).copy()
    m = evaluator.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, evaluator.initial_state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    for t in range(one_ms.shape[1]):
        d.ctrl[:] = one_ms[1, t]
        mujoco.mj_step(m, d)
    np.testing.assert_array_equal(d.qpos, states[1, -1, 1:1 + m.nq])


def test_rollout_is_deterministic_across_threads():
    params = _gen(6, seed=9)
    outs = []
    for nthread in (0, 2):
        with gaits.RolloutEvaluator(rollout=dataclasses.replace(SHORT, nthread=nthread)) as ev:
            outs.append(ev.evaluate(params)["fitness"])
    np.testing.assert_array_equal(outs[0], outs[1])


def test_rollout_refuses_wrong_control_shape(evaluator):
    with pytest.raises(ValueError, match="ctrl"):
        evaluator.rollout(np.zeros((2, 100, 3)))
    with pytest.raises(ValueError, match="ctrl"):
        evaluator.rollout(np.zeros((100, 4)))


def test_score_distance_falls_and_forward(evaluator):
    """Scoring on synthetic trajectories with known answers."""
    m = evaluator.model
    n = evaluator.n_steps  # 1000 at 1 ms, settle at 200
    nstate = evaluator.initial_state.size
    st = np.tile(evaluator.initial_state, (3, n, 1))
    q0 = evaluator._qpos0
    t = np.arange(n) / n
    # 0: walks 0.3 m along +x and 0.4 m along -y, upright (distance 0.5)
    st[0, :, q0] = 0.3 * t
    st[0, :, q0 + 1] = -0.4 * t
    # 1: moves backwards 1 m, falls (rolls 90 deg about x) at step 600
    st[1, :, q0] = -1.0 * t
    ang = np.where(np.arange(n) >= 600, np.pi / 2, 0.0)
    st[1, :, q0 + 3] = np.cos(ang / 2)
    st[1, :, q0 + 4] = np.sin(ang / 2)
    # 2: falls before settling
    st[2, 100:, q0 + 3] = 0.0
    st[2, 100:, q0 + 4] = 1.0
    st[2, :, q0] = t
    sc = evaluator.score(st)
    assert st.shape[2] == nstate and m.nq > 7
    s = evaluator.settle_step - 1
    np.testing.assert_allclose(sc["distance_m"][0], 0.5 * (t[-1] - t[s]), rtol=1e-12)
    assert not sc["fell"][0] and sc["fell"][1] and sc["fell"][2]
    # default fitness: forward (+x) displacement until the fall; this one went backwards
    np.testing.assert_allclose(sc["fitness"][1], -1.0 * (t[600] - t[s]), rtol=1e-12)
    np.testing.assert_allclose(sc["fitness"][0], 0.3 * (t[-1] - t[s]), rtol=1e-12)
    assert sc["fall_time_s"][1] == pytest.approx(0.601)
    assert sc["fitness"][2] == 0.0
    paper = gaits.RolloutEvaluator.__new__(gaits.RolloutEvaluator)
    paper.__dict__.update(evaluator.__dict__)
    paper.rollout_config = dataclasses.replace(SHORT, fitness="distance")
    sp = paper.score(st)
    np.testing.assert_allclose(sp["fitness"][1], 1.0 * (t[600] - t[s]), rtol=1e-12)
    np.testing.assert_allclose(sp["fitness"][0], 0.5 * (t[-1] - t[s]), rtol=1e-12)


def test_tiny_gait_search_reproducible_and_resumable(tmp_path):
    cfg = SearchConfig(gait="bounding", seed=2, generations=2, popsize=6,
                       rollout=RolloutConfig(duration_s=0.6, settle_s=0.2))
    a = gaits.search_gait(cfg, checkpoint=False, progress=False)
    ck = tmp_path / "ck.pkl"
    gaits.search_gait(dataclasses.replace(cfg, generations=1), checkpoint=ck, progress=False)
    b = gaits.search_gait(cfg, checkpoint=ck, progress=False)
    np.testing.assert_array_equal(a.cma.population, b.cma.population)
    np.testing.assert_array_equal(a.cma.fitness, b.cma.fitness)
    assert a.best == b.best and a.best.gait == "bounding" and a.best.po_fr_deg == 0.0
    assert a.best_evaluation["fitness"] == pytest.approx(a.cma.best_fitness)
    assert a.cma.extras[0]["distance_m"].shape == (6,)


# ----------------------------------------------------------------------------- gait files
def _gait():
    p = CPGParams.from_normalised(np.linspace(0.1, 0.9, 9))
    return gaits.Gait(name="walking", params=p, fitness_m=1.25, seed=3,
                      search={"generations": 60}, evaluation={"fell": False},
                      versions=gaits.versions())


def test_gait_file_round_trip(tmp_path):
    path = gaits.save_gait(tmp_path / "walking.json", _gait())
    g = gaits.load_gait(path)
    assert g == _gait()
    y = g.targets(1.0)
    assert y.shape == (50, 4)
    np.testing.assert_array_equal(y, cpg.targets(g.params, 1.0, rate="50hz")[0])
    assert g.targets(1.0, frequency_hz=2.0).shape == (50, 4)
    from tigrillo_lib.body import HIP_RANGE_DEG

    big = dataclasses.replace(g, params=CPGParams.from_normalised(np.full(9, 0.9)))
    y = big.targets(1.0)
    clipped = big.targets(1.0, clip_to_hip_range=True)
    assert y.max() > HIP_RANGE_DEG[1] and clipped.max() == HIP_RANGE_DEG[1]
    np.testing.assert_array_equal(clipped, np.clip(y, *HIP_RANGE_DEG))
    data = json.loads(path.read_text())
    assert {"numpy", "mujoco", "cma", "families"} <= set(data["versions"])


def test_gait_file_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.json"):
        gaits.load_gait(tmp_path / "nope.json")
    good = _gait().to_json()

    def write(obj):
        p = tmp_path / "g.json"
        p.write_text(json.dumps(obj))
        return p

    bad = dict(good)
    del bad["seed"]
    with pytest.raises(ValueError, match=r"missing field\(s\) \['seed'\]"):
        gaits.load_gait(write(bad))
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['colour'\]"):
        gaits.load_gait(write({**good, "colour": "red"}))
    params = dict(good["params"])
    del params["duty_front"]
    with pytest.raises(ValueError, match="duty_front"):
        gaits.load_gait(write({**good, "params": params}))
    with pytest.raises(ValueError, match="amp_front"):
        gaits.load_gait(write({**good, "params": {**good["params"], "amp_front": 3}}))
    with pytest.raises(ValueError, match=r"amplitude_front_deg=200.0 is outside its range \[20.0, 140.0\]"):
        gaits.load_gait(write({**good, "params": {**good["params"], "amplitude_front_deg": 200.0}}))
    with pytest.raises(ValueError, match="po_fr_deg"):
        gaits.load_gait(write({**good, "gait": "bounding"}))  # walking offsets are not a bound
    with pytest.raises(ValueError, match="format"):
        gaits.load_gait(write({**good, "format": "other/0"}))
    with pytest.raises(ValueError, match="body_variant"):
        gaits.load_gait(write({**good, "body_variant": {"leg_colour": 1}}))
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(ValueError, match="not valid JSON"):
        gaits.load_gait(tmp_path / "broken.json")


def test_play_records_the_same_rollout_as_the_batch(evaluator):
    p = _gen(2, seed=12)
    batch = evaluator.evaluate(p)
    run = gaits.play(p[1], rollout=SHORT)
    assert run.score["fitness"] == batch["fitness"][1]
    n = evaluator.n_steps
    assert run.torso_xyz_m.shape == (n, 3) and run.hip_angles_deg.shape == (n, 4)
    np.testing.assert_allclose(run.t_s[-1], SHORT.duration_s)
    # the hips follow their targets (servo), within a few degrees most of the time
    err = np.abs(run.hip_angles_deg[100:] - run.hip_targets_deg[100:])
    assert np.median(err) < 10.0
