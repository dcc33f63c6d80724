"""The train-and-test protocol, saved controllers and their replay (small, fast sizes)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pandas as pd
import pytest
from shared_gaits import TEST_WALK

from tigrillo_lib import cpg, experiments, gaits, loop, metrics
from tigrillo_lib.infra import paths
from tigrillo_lib.snn.reservoir import ReservoirConfig
from tigrillo_lib.studies import replay

SMALL = loop.LoopConfig(reservoir=ReservoirConfig(n_populations=18, neurons_per_population=10,
                                                  neurons_per_input=8))
PARAMS = TEST_WALK
TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)


@pytest.fixture(scope="module")
def result(gait_dir):
    exp = experiments.GaitExperiment(
        gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0, test_s=10.0,
        disturbances=({"kind": "push", "start_s": 1.0, "duration_s": 0.2},
                      {"kind": "flip", "start_s": 1.0, "duration_s": 1.0}))
    return experiments.train_and_test(exp, [0, 1], progress=False)


def test_protocol_runs_every_test_for_every_seed(result):
    m = result.metrics
    assert sorted(m["test"].unique()) == ["flip", "free_run", "push", "sensors_cut"]
    assert len(m) == 8 and sorted(m["seed"].unique()) == [0, 1]
    for col in ("freq_err_rel", *experiments.NRMSE_READINGS, "phase_err_deg",
                *experiments.DISTANCE_READINGS, "upright_min"):
        assert col in m
    # every row says how its own learner ended: diverged ones when, the others not
    div = m["status"] == "diverged"
    assert set(m["status"]) <= {"ok", "diverged", "physics_error"}
    assert m.loc[div, "diverged_after_s"].between(0, 10.0).all()
    assert m.loc[~div, "diverged_after_s"].isna().all()
    # the displacement in the plane is at least its forward part
    ok = m["planar_distance_m"].notna()
    assert ok.any() and (m.loc[ok, "planar_distance_m"] >= m.loc[ok, "distance_m"].abs() - 1e-12).all()
    assert (m["open_loop_planar_distance_m"] >= m["open_loop_distance_m"].abs()).all()
    # each reading's ratio is against the same reading of the open-loop CPG
    for k in ("distance", "planar_distance", "path_distance", "heading_distance"):
        np.testing.assert_allclose(m[f"{k}_ratio"], m[f"{k}_m"] / m[f"open_loop_{k}_m"])
    # along the first cycle's heading: at most the whole displacement
    assert (m.loc[ok, "heading_distance_m"] <= m.loc[ok, "planar_distance_m"] + 1e-12).all()
    assert (m.loc[ok, "path_distance_m"] >= 0).all()
    # the reference is measured over the free run's span: the test after its transient
    ol = result.open_loop
    span = ol[ol["time_s"] >= ol["time_s"].iloc[0] + experiments.TRANSIENT_S]
    assert m["open_loop_distance_m"].iloc[0] == pytest.approx(
        span["torso_x_m"].iloc[-1] - span["torso_x_m"].iloc[0])
    assert set(result.status) == {"learning", "free_run", "push", "flip", "sensors_cut"}
    assert len(result.learning) == 2 * 200 and len(result.test) == 2 * 500
    # the tests branch from one point: the free run and the pushed run start identically
    a = result.tests["free_run"].query("learner == 0")["readout_FL"].to_numpy()
    b = result.tests["push"].query("learner == 0")["readout_FL"].to_numpy()
    np.testing.assert_array_equal(a[:40], b[:40])  # the push starts at 1 s = step 50
    assert not np.array_equal(a, b)
    assert result.weights.shape == (2, 18, 4)
    assert (m["open_loop_distance_m"] == m["open_loop_distance_m"].iloc[0]).all()


def test_recovery_is_read_upright_as_the_disturbance_allows(result):
    m = result.metrics
    push, flip = m[m["test"] == "push"], m[m["test"] == "flip"]
    # pushed: upright over the test; flipped (on its back by design): upright at the end
    up = push["upright_min"] >= experiments.UPRIGHT_MIN
    assert (push["recovered_upright"] == (push["recovered_5_cycles"].astype(bool) & up)).all()
    up = flip["upright_end"] >= experiments.UPRIGHT_MIN
    assert (flip["recovered_upright"] == (flip["recovered_5_cycles"].astype(bool) & up)).all()


def test_criterion_counts(result):
    m = pd.concat([result.metrics.assign(run="a"),
                   result.metrics[result.metrics["test"].isin(["free_run", "push"])]
                   .assign(run="b")], ignore_index=True)
    c = experiments.criterion_counts(m, ["run"])
    assert list(c.index) == ["a", "b"]
    free = experiments.with_passes(m[m["test"] == "free_run"])
    for col, _, _ in experiments.PASS_READINGS:
        assert c[col].tolist() == free.groupby("run")[col].sum().tolist()
    assert c["push: recovered_upright"].tolist() == (
        m[m["test"] == "push"].groupby("run")["recovered_upright"].sum().tolist())
    # run b has no flip: empty, not 0; nor any reading against the CPG (none was taught)
    assert c.loc["a", "flip: recovered_5_cycles"] == m.loc[
        m["test"] == "flip", "recovered_5_cycles"].sum()
    assert pd.isna(c.loc["b", "flip: recovered_5_cycles"])
    assert not [col for col in c.columns if col.endswith("_vs_cpg")]
    with pytest.raises(ValueError, match=r"columns \['walk'\] not in the metrics"):
        experiments.criterion_counts(m, ["walk"])


def test_the_notebooks_protocol(gait_dir):
    sets = experiments.seed_sets([0, 1, 2], [10, 11])
    assert list(sets) == ["seeds 0-2", "held-out"]
    assert sets["seeds 0-2"] == ([0, 1, 2], {"disturbances": experiments.NOTEBOOK_DISTURBANCES})
    held, kw = sets["held-out"]
    assert held == [10, 11] and kw["sensors_cut_test"] is False
    assert [d["kind"] for d in kw["disturbances"]] == ["push"]
    with pytest.raises(ValueError, match="seeds = \\[\\]"):
        experiments.seed_sets([], [1])
    exp = experiments.notebook_experiment("testgait", "tuned+lp4", n_populations=30,
                                          open_loop_s=4.0, ramp_s=8.0, test_s=12.0, **kw)
    assert exp.loop.monitor_filter_hz == 4.0 and exp.loop.reservoir.n_populations == 30
    assert exp.loop.reservoir == experiments.condition_loop("tuned+lp4", n_populations=30).reservoir
    assert (exp.ramp_s, exp.sensors_cut_test, exp.disturbances) == (8.0, False, kw["disturbances"])


def test_with_sensor_dc_scales_only_the_sensor_dc_and_keeps_the_class(gait_dir):
    from tigrillo_lib import closed_learning

    exp = closed_learning.experiment("testgait", "tuned+lp3+s2", closed_learn_s=2.0,
                                     n_populations=30, open_loop_s=4.0, ramp_s=8.0, test_s=30.0)
    got = experiments.with_sensor_dc(exp, 1.2)
    assert type(got) is closed_learning.ClosedLearningExperiment
    dc = exp.loop.reservoir.sensor_dc_pA_per_unit
    assert got.loop.reservoir.sensor_dc_pA_per_unit == pytest.approx(1.2 * dc)
    same = dataclasses.replace(got.loop.reservoir, sensor_dc_pA_per_unit=dc)
    assert same == exp.loop.reservoir and got.loop.sensors == exp.loop.sensors
    assert experiments.with_sensor_dc(exp, 1.0) == exp  # x1 is the same experiment, same key
    for bad in (0, -1.0, float("nan"), "1.2"):
        with pytest.raises(ValueError, match="sensor_dc_factor"):
            experiments.with_sensor_dc(exp, bad)


def test_flip_shows_in_the_trace(result):
    f = result.tests["flip"].query("learner == 0")
    on = f[f["disturbance"] == "flip"]
    assert len(on) == 50 and (on["torso_upright"].iloc[5:-1] < 0).all()
    assert on["torso_upright"].iloc[-1] > 0.9  # righted at the end of its last step


def test_saved_controller_replays_identically(result, tmp_path, gait_dir):
    experiments.save_controller(tmp_path / "ctrl", result)
    meta = json.loads((tmp_path / "ctrl.json").read_text())
    assert meta["extra"]["gait"] == "testgait" and meta["seeds"] == [0, 1]
    a = experiments.run_controller(tmp_path / "ctrl", 2.0, seed=1, warmup_s=0.4)
    b = experiments.run_controller(tmp_path / "ctrl", 2.0, seed=1, warmup_s=0.4)
    assert a.status == "ok" and a.frame.equals(b.frame) and len(a.frame) == 100
    # the same as running the in-memory weights of learner 1
    cl = loop.ClosedLoop(SMALL, [1])
    st = cl.reset(w=result.weights[1:2])
    tg = experiments.gait_targets(gaits.load_gait(gait_dir / "testgait.json"), 120)
    st, _ = cl.run(st, tg[:21], np.zeros(20), np.zeros(20, bool))
    F, L = loop.free_run_arrays(2.0)
    _, c = cl.run(st, tg[20:], F, L)
    cols = [k for k in c.frame.columns if k != "phase"]
    assert c.frame[cols].equals(a.frame[cols])


def test_replay_with_a_push_differs(result, tmp_path, gait_dir):
    experiments.save_controller(tmp_path / "ctrl", result)
    a = experiments.run_controller(tmp_path / "ctrl", 2.0, warmup_s=0.2)
    b = experiments.run_controller(tmp_path / "ctrl", 2.0, warmup_s=0.2,
                                   disturbances=[{"kind": "push", "start_s": 0.5}])
    assert not np.allclose(a.frame["torso_y_m"], b.frame["torso_y_m"])


def test_bad_input(result, tmp_path, gait_dir):
    with pytest.raises(ValueError, match="gait"):
        experiments.GaitExperiment(gait="nope")
    with pytest.raises(ValueError, match="test_s"):
        experiments.GaitExperiment(gait="testgait", test_s=2.0)
    with pytest.raises(FileNotFoundError):
        experiments.run_controller(tmp_path / "missing", 1.0)
    experiments.save_controller(tmp_path / "ctrl", result)
    with pytest.raises(ValueError, match="seed"):
        experiments.run_controller(tmp_path / "ctrl", 1.0, seed=7)
    for kw, msg in (({"duration_s": float("nan")}, "duration_s = nan"),
                    ({"duration_s": 0.0}, "duration_s = 0.0"),
                    ({"duration_s": 1.0, "warmup_s": -1.0}, "warmup_s = -1.0")):
        with pytest.raises(ValueError, match=f"{msg}; allowed: a finite number of seconds"):
            experiments.run_controller(tmp_path / "ctrl", **kw)
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="JSON"):
        gaits.load_gait(bad)


def test_a_saved_controller_keeps_the_gait_it_learned_and_refuses_failed_learning(result, tmp_path):
    assert result.gait_json == gaits.load_gait(paths.GAITS / "testgait.json").to_json()
    # saved from the result, not re-read from the gait file (which may have been rewritten)
    other = {**result.gait_json, "params": {**result.gait_json["params"], "duty_front": 0.8}}
    experiments.save_controller(tmp_path / "ctrl", dataclasses.replace(result, gait_json=other))
    saved = json.loads((tmp_path / "ctrl.json").read_text())["extra"]["gait_file"]
    assert saved["params"]["duty_front"] == 0.8
    with pytest.raises(ValueError, match=r"status\['learning'\] = 'diverged'"):
        experiments.save_controller(tmp_path / "x", dataclasses.replace(
            result, status={**result.status, "learning": "diverged"}))
    w = result.weights.copy()
    w[1, 0, 0] = np.nan
    with pytest.raises(ValueError, match="weights are not all finite"):
        experiments.save_controller(tmp_path / "x", dataclasses.replace(result, weights=w))
    with pytest.raises(ValueError, match="gait_json is empty"):
        experiments.save_controller(tmp_path / "x", dataclasses.replace(result, gait_json={}))
    assert not list(tmp_path.glob("x*"))


def test_a_disturbance_outside_the_run_is_an_error(result, tmp_path):
    experiments.save_controller(tmp_path / "ctrl", result)
    with pytest.raises(ValueError, match=r"push start_s \+ duration_s = 5.2 s; allowed: within "
                                         r"the run, at most 1 s \(50 steps\)"):
        experiments.run_controller(tmp_path / "ctrl", 1.0, warmup_s=0.2,
                                   disturbances=[{"kind": "push", "start_s": 5.0}])
    cl = loop.ClosedLoop(SMALL, [0])
    tg = experiments.gait_targets(gaits.load_gait(paths.GAITS / "testgait.json"), 20)
    with pytest.raises(ValueError, match=r"flip start_s \+ duration_s = 4 s; allowed: within "
                                         r"the run, at most 0.2 s \(10 steps\)"):
        cl.run(cl.reset(), tg[:11], np.ones(10), np.zeros(10, bool),
               disturbances=[loop.Flip(start_s=1.0)])
    # starting within the run is not enough: a flip that would end after it is refused ...
    with pytest.raises(ValueError, match=r"flip start_s \+ duration_s = 0.3 s"):
        cl.run(cl.reset(), tg[:11], np.ones(10), np.zeros(10, bool),
               disturbances=[loop.Flip(start_s=0.1, duration_s=0.2)])
    # ... one that ends with the last step is run
    _, tr = cl.run(cl.reset(), tg[:11], np.ones(10), np.zeros(10, bool),
                   disturbances=[loop.Flip(start_s=0.1, duration_s=0.1)])
    flip = tr.frame["disturbance"] == "flip"
    assert tr.status == "ok" and flip.any()
    # ... and ended within it: on its back while flipped, set back upright at the end
    assert (tr.frame.loc[flip, "torso_upright"].iloc[:-1] < 0).all()
    assert tr.frame["torso_upright"].iloc[-1] > 0.9


def test_conditions_name_a_preset_and_an_optional_monitor_low_pass():
    plain = experiments.condition_loop("tuned", n_populations=30)
    assert plain.monitor_filter_hz is None and plain.reservoir.n_populations == 30
    assert plain.reservoir == experiments.reservoir_preset("tuned", n_populations=30)
    lp = experiments.condition_loop("tuned+lp3")
    assert lp.monitor_filter_hz == 3.0 and lp.reservoir == experiments.reservoir_preset("tuned")
    assert experiments.condition_loop("paper+lp2.5").monitor_filter_hz == 2.5
    for bad in ("tuned+hp3", "tuned+lp", "tuned+lpx", "tuned+lp3+lp4", "tuned+hip2", "tuned+s"):
        with pytest.raises(ValueError, match="'<preset>' followed by any of '\\+lp<Hz>'"):
            experiments.condition_loop(bad)
    with pytest.raises(ValueError, match="reservoir preset = 'nope'"):
        experiments.condition_loop("nope+lp3")
    with pytest.raises(ValueError, match="monitor_filter_hz"):
        experiments.condition_loop("tuned+lp0")
    # the sensor path's cutoff, in any order; the settings unpack as (preset, monitor cutoff, ...)
    both = experiments.condition_loop("tuned+s2+lp3", n_populations=30)
    assert both == dataclasses.replace(plain, monitor_filter_hz=3.0, sensors=dataclasses.replace(
        plain.sensors, cutoff_hz=2.0))
    assert experiments.parse_condition("tuned+lp3+s2") == ("tuned", 3.0, 2.0, "knee")
    with pytest.raises(ValueError, match="SensorConfig.cutoff_hz"):
        experiments.condition_loop("tuned+s30")
    # the hips: their map to the knees' range is a gait's
    with pytest.raises(ValueError, match="give gait="):
        experiments.condition_loop("tuned+hip")


def test_a_condition_is_a_frozen_object_its_name_the_shorthand():
    c = experiments.Condition.make("tuned", monitor_filter_hz=3, sensor_filter_hz=2.0,
                                   joint="hip")
    assert c.name == "tuned+lp3+s2+hip" and experiments.parse_condition(c.name) == c
    assert isinstance(c.monitor_filter_hz, float)
    with pytest.raises(AttributeError):
        c.preset = "paper"  # frozen
    # wherever a name is taken, the object is taken too, and gives the same loop
    obj = experiments.Condition.make("tuned", monitor_filter_hz=3.0, sensor_filter_hz=2.0)
    assert experiments.condition_loop(obj, n_populations=30) == experiments.condition_loop(
        "tuned+lp3+s2", n_populations=30)
    assert experiments.Condition.make("paper").name == "paper"
    for kw, match in (({"preset": "nope"}, "Condition.preset = 'nope'"),
                      ({"preset": "tuned", "monitor_filter_hz": 0}, "monitor_filter_hz = 0"),
                      ({"preset": "tuned", "sensor_filter_hz": float("nan")}, "sensor_filter_hz"),
                      ({"preset": "tuned", "joint": "ankle"}, "Condition.joint = 'ankle'")):
        with pytest.raises(ValueError, match=match):
            experiments.Condition.make(**kw)
    with pytest.raises(ValueError, match="Condition.preset = 'nope'"):
        experiments.condition_loop(experiments.Condition("nope"))  # built unchecked: checked
    with pytest.raises(ValueError, match="allowed: a Condition or a name"):
        experiments.parse_condition(3)



# -- presets: named for where their numbers come from --------------------------------------------

TINY = {"n_populations": 9, "neurons_per_population": 10, "neurons_per_input": 8}


def test_presets_are_named_for_their_sources_and_paper_is_the_defaults():
    import types

    from tigrillo_lib import force

    assert list(experiments.PRESETS) == ["paper", "code", "tuned"]
    assert list(experiments.RESERVOIR_PRESETS) == list(experiments.PRESETS)
    for name, p in experiments.PRESETS.items():  # one source of truth: copies of its mappings
        assert type(experiments.RESERVOIR_PRESETS[name]) is dict
        assert experiments.RESERVOIR_PRESETS[name] == p.reservoir
        for part in ("reservoir", "rls", "sensors", "loop"):
            assert isinstance(getattr(p, part), types.MappingProxyType)
    with pytest.raises(TypeError):
        experiments.PRESETS["tuned"].reservoir["noise_sd_pA"] = 1.0  # read-only
    experiments.RESERVOIR_PRESETS["tuned"]["noise_sd_pA"] = 1.0  # a copy: the preset stays
    assert experiments.RESERVOIR_PRESETS["tuned"]["noise_sd_pA"] == 200.0
    json.dumps({n: experiments.RESERVOIR_PRESETS[n] for n in ("paper", "tuned")})  # notebooks
    # "paper" is every default: its loops are the loops built without a preset
    paper = experiments.PRESETS["paper"]
    assert not any((paper.reservoir, paper.rls, paper.sensors, paper.loop))
    assert experiments.preset_loop("paper") == loop.LoopConfig()
    assert experiments.condition_loop("paper+lp3", n_populations=30) == loop.LoopConfig(
        reservoir=ReservoirConfig(n_populations=30), monitor_filter_hz=3.0)
    # "tuned" is reservoir numbers only (the loop as the paper's)
    tuned = experiments.PRESETS["tuned"]
    assert not any((tuned.rls, tuned.sensors, tuned.loop))
    assert experiments.condition_loop("tuned") == loop.LoopConfig(
        reservoir=experiments.reservoir_preset("tuned"))
    # the authors' learning durations: a constant, not a preset's
    assert experiments.CODE_LEARNING_S == 148.26
    assert loop.steps(experiments.CODE_LEARNING_S) == experiments.CODE_LEARNING_STEPS == 7413
    sched = force.MixingSchedule(open_loop_s=experiments.CODE_LEARNING_S,
                                 ramp_s=experiments.CODE_LEARNING_S)
    assert sched.open_loop_steps == sched.ramp_steps == 7413


def test_the_code_preset_is_every_row_of_spec_3b(gait_dir):
    """SPEC §3b's overrides, field by field; the loop settings act without the reservoir's
    new fields (a paper reservoir here)."""
    from tigrillo_lib import counter_noise, force
    from tigrillo_lib.snn.reservoir import MONITOR

    code = experiments.PRESETS["code"]
    assert dict(code.reservoir) == {
        "inter_length_scale": 6.15, "p_inter_max": 0.3, "spectral_radius": 4.13,
        "p_exc_to_exc": 0.59, "w_exc_to_exc_pA": 100.0, "p_exc_to_inh": 0.03,
        "p_inh_to_exc": 0.01, "w_exc_to_inh_pA": 1000.0, "w_inh_to_exc_pA": -1000.0,
        "inter_delay_ms": (1.0, 10.0), "inter_delay_per_pair": True,
        "monitor": dataclasses.replace(MONITOR, tau_m_ms=80.0),
        "noise_on": "excitatory_and_sensors", "n_noise_inputs": 1, "noise_sd_pA": 2000.0,
        "noise_dt_ms": 1.0, "sensor_dc_pA_per_unit": 40.0}
    res = ReservoirConfig(**TINY)
    cfg = experiments.preset_loop("code", res, monitor_filter_hz=3.0)
    assert cfg.reservoir is res and cfg.monitor_filter_hz == 3.0
    assert cfg.rls == force.RLSConfig(alpha=10.0)
    assert cfg.sensors == loop.SensorConfig(impulse_prob=0.01, impulse_low=-0.5, impulse_high=4.5,
                                            impulse_gauss_sd=0.01)
    assert cfg.teacher_noise_var_deg2 == 4.0 and cfg.command_readout == "after_update"
    # variance 4: the script's target + 2 * randn, to the bit
    u = counter_noise.uniform(counter_noise.learner_keys([0, 1], "teacher"), 5, 8)
    target = np.full((2, 4), 10.0)
    np.testing.assert_array_equal(force.teacher(target, u, cfg.teacher_noise_var_deg2),
                                  target + 2.0 * counter_noise.normal_from_uniform(u, 4))
    # the loop the experiments run copies the teacher's variance into its schedule
    exp = experiments.GaitExperiment(gait="testgait", loop=cfg)
    assert exp.schedule.teacher_noise_var_deg2 == 4.0


def test_a_reservoir_field_the_config_lacks_is_named():
    """A field ``ReservoirConfig`` does not have, set by a preset or an override, is named
    in the error rather than passed on."""
    for build in (lambda: experiments.reservoir_preset("paper", no_such_field=1.0),
                  lambda: experiments.condition_loop("code+lp3", no_such_field=1.0)):
        with pytest.raises(ValueError, match=r"reservoir overrides \['no_such_field'\], which "
                                             "are not ReservoirConfig fields here"):
            build()
    assert experiments.parse_condition("code+lp3") == experiments.Condition("code", 3.0)


def test_the_code_preset_builds_the_authors_loop():
    """``condition_loop("code+...")``, ``reservoir_preset("code")``, ``Condition`` and
    ``parse_condition`` give the whole code loop, with the condition's settings on top; a
    few learning steps of it run."""
    from tigrillo_lib import force

    code = experiments.PRESETS["code"]
    res = experiments.reservoir_preset("code", **TINY)
    assert res == ReservoirConfig(**{**code.reservoir, **TINY})
    assert res.monitor.tau_m_ms == 80.0 and res.inter_delay_per_pair and res.n_noise_inputs == 1
    cond = experiments.Condition.make("code", monitor_filter_hz=3.0, sensor_filter_hz=2.0)
    assert cond.name == "code+lp3+s2" and experiments.parse_condition(cond.name) == cond
    cfg = experiments.condition_loop(cond, **TINY)
    assert cfg == experiments.condition_loop("code+lp3+s2", **TINY)
    assert cfg.reservoir == res and cfg.rls == force.RLSConfig(alpha=10.0)
    assert cfg.monitor_filter_hz == 3.0 and cfg.sensors.cutoff_hz == 2.0
    assert (cfg.sensors.impulse_low, cfg.sensors.impulse_high, cfg.sensors.impulse_gauss_sd) == (
        -0.5, 4.5, 0.01)
    assert cfg.teacher_noise_var_deg2 == 4.0 and cfg.command_readout == "after_update"
    assert experiments.preset_loop("code", res) == dataclasses.replace(
        cfg, monitor_filter_hz=None, sensors=dataclasses.replace(cfg.sensors, cutoff_hz=3.0))
    n = 10
    cl = loop.ClosedLoop(cfg, [0, 1])
    targets = cpg.targets(PARAMS, 1.0, rate="50hz")[0][: n + 1]
    _, tr = cl.run(cl.reset(), targets, np.full(n, 0.5), np.ones(n, bool))
    assert tr.status == "ok" and np.isfinite(tr.leg_array("readout", 1)).all()


def test_spec_is_a_deprecated_alias_of_paper(gait_dir):
    """"spec" (the preset's old name) still works for one release: a FutureWarning names
    "paper", and it becomes "paper" (the same loop, the same cache key); "paper" warns not."""
    import warnings

    from tigrillo_lib import ablations, control
    from tigrillo_lib.infra.cache import config_hash

    def old(f):
        with pytest.warns(FutureWarning, match="preset 'spec' is deprecated.*now 'paper'"):
            return f()

    assert old(lambda: experiments.Condition.make("spec")).name == "paper"
    assert old(lambda: experiments.parse_condition("spec+lp3")) == experiments.Condition("paper", 3.0)
    spec_loop = old(lambda: experiments.condition_loop("spec+lp3", n_populations=30))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        paper_loop = experiments.condition_loop("paper+lp3", n_populations=30)
        assert experiments.Condition.make("paper").name == "paper"
    assert spec_loop == paper_loop
    assert config_hash({"loop": spec_loop}) == config_hash({"loop": paper_loop})
    assert old(lambda: experiments.condition_loop(experiments.Condition("spec"))) == \
        experiments.condition_loop("paper")
    assert old(lambda: experiments.reservoir_preset("spec", n_populations=30)) == \
        paper_loop.reservoir
    assert old(lambda: experiments.preset_loop("spec")) == experiments.preset_loop("paper")
    assert old(lambda: experiments.RESERVOIR_PRESETS["spec"]) == experiments.RESERVOIR_PRESETS["paper"]
    assert old(lambda: experiments.PRESETS["spec"]) is experiments.PRESETS["paper"]
    assert "spec" in experiments.PRESETS and "spec" not in list(experiments.PRESETS)
    assert old(lambda: control.control_loop("spec", 9, 10)) == control.control_loop("paper", 9, 10)
    point = old(lambda: ablations.AblationPoint(gait="testgait", reservoir="spec"))
    assert point.reservoir == "paper"
    assert point == ablations.AblationPoint(gait="testgait", reservoir="paper")


def test_a_preset_is_checked_where_it_is_made_and_where_it_is_built():
    P = experiments.Preset
    for kw, match in (({"rls": {"alpah": 10.0}}, r"Preset.rls sets \['alpah'\]; allowed: fields of RLSConfig"),
                      ({"sensors": {"impulse_high": -1.0}}, "SensorConfig.impulse_high"),
                      ({"loop": {"command_readout": "later"}}, "LoopConfig.command_readout = 'later'"),
                      ({"loop": {"rls": {}}}, r"Preset.loop sets \['rls'\]"),
                      ({"reservoir": ["noise_sd_pA"]}, "Preset.reservoir = "),
                      ({"rls": {"alpha": 0.0}}, "RLSConfig.alpha")):
        with pytest.raises(ValueError, match=match):
            P(**kw)
    with pytest.raises(ValueError, match=r"reservoir overrides \['noise_sd'\], which are not "
                                         "ReservoirConfig fields"):
        experiments.reservoir_preset("tuned", noise_sd=1.0)
    with pytest.raises(ValueError, match=r"reservoir preset = 'nope'; allowed: \['code', 'paper', 'tuned'\]"):
        experiments.preset_loop("nope")
    with pytest.raises(ValueError, match="the preset's parts are not overridden here"):
        experiments.PRESETS["tuned"].loop_config(ReservoirConfig(**TINY), sensors=loop.SensorConfig())


def test_the_hip_map_gives_the_hips_the_knees_mean_and_sd(gait_dir, monkeypatch, tmp_path):
    monkeypatch.setattr(paths, "RESULTS", tmp_path)  # the cache lives under RESULTS/cache
    span = (2.0, 6.0)
    m = experiments.hip_sensor_map("testgait", SMALL, span_s=span)
    # measured again from the same open-loop play of the gait's CPG
    g = gaits.load_gait(experiments.gait_file("testgait"))
    cl = loop.ClosedLoop(loop.LoopConfig(), [0])
    n = loop.steps(span[1])
    _, tr = cl.run(cl.reset(), experiments.gait_targets(g, n), np.zeros(n), np.zeros(n, bool))
    f = tr.frame[tr.frame["time_s"] >= span[0]]
    hips = f[[f"hip_{leg}" for leg in loop.LEGS]].to_numpy()
    knees = f[[f"knee_{leg}" for leg in loop.LEGS]].to_numpy()
    equiv = loop.SensorPath(loop.SensorConfig(joint="hip", hip_gain=m["hip_gain"],
                                              hip_shift_deg=m["hip_shift_deg"])).knee_equivalent(hips)
    np.testing.assert_allclose(equiv.mean(0), knees.mean(0), atol=1e-4)
    np.testing.assert_allclose(equiv.std(0), knees.std(0), rtol=1e-5)
    assert (np.asarray(m["hip_gain"]) > 0).all()  # knee and hip swing together: a positive gain
    # the notebooks' experiment with '+hip' carries that map; from the cache the second time
    exp = experiments.notebook_experiment("testgait", "tuned+lp4+hip", n_populations=18,
                                          open_loop_s=4.0, ramp_s=8.0, test_s=12.0,
                                          disturbances=())
    assert exp.loop.sensors.joint == "hip" and exp.loop.monitor_filter_hz == 4.0
    full = experiments.hip_sensor_map("testgait", exp.loop)
    assert (exp.loop.sensors.hip_gain, exp.loop.sensors.hip_shift_deg) == (
        full["hip_gain"], full["hip_shift_deg"])
    assert len(list((tmp_path / "cache" / "hip_sensor_map").glob("*.pkl"))) == 2
    with pytest.raises(ValueError, match="span_s"):
        experiments.hip_sensor_map("testgait", span_s=(3.0, 4.0))


def test_passes_judges_the_chosen_nrmse():
    import pandas as pd

    row = dict(freq_err_rel=0.01, phase_err_deg=2.0, upright_min=0.9)
    m = pd.DataFrame([{**row, "nrmse": 0.8, "nrmse_windowed": 0.3, "distance_ratio": 0.7,
                       "planar_distance_ratio": 0.7},
                      {**row, "nrmse": 0.3, "nrmse_windowed": 0.5, "distance_ratio": 0.7,
                       "planar_distance_ratio": 0.7},
                      {**row, "nrmse": 0.3, "nrmse_windowed": 0.3, "distance_ratio": 0.01,
                       "planar_distance_ratio": 0.75}])  # turned 90 degrees, still bounding
    m["path_distance_ratio"] = [0.7, 0.2, 0.9]
    # along the heading of the free run's first cycle: the turned bound went straight on
    m["heading_distance_ratio"] = [0.9, 0.9, 0.75]
    assert experiments.passes(m).tolist() == [False, True, False]
    assert experiments.passes(m, distance="heading_distance_ratio").tolist() == [False, True, True]
    assert experiments.passes(m, nrmse="nrmse_windowed").tolist() == [True, False, False]
    assert experiments.passes(m, nrmse="nrmse_windowed",
                              distance="planar_distance_ratio").tolist() == [True, False, True]
    with pytest.raises(ValueError, match="nrmse = 'x'"):
        experiments.passes(m, nrmse="x")
    assert experiments.passes(m, nrmse="nrmse_windowed",
                              distance="path_distance_ratio").tolist() == [True, False, True]
    assert experiments.passes(m, distance="path_distance_ratio").tolist() == [False, False, True]
    with pytest.raises(ValueError, match="distance = 'y'.*'path_distance_ratio'"):
        experiments.passes(m, distance="y")
    met = experiments.criteria_met(m, nrmse="nrmse_windowed")
    assert list(met.columns) == ["frequency", "nrmse", "distance", "phase", "upright"]
    assert met["nrmse"].tolist() == [True, False, True]
    assert met["distance"].tolist() == [True, True, False]
    assert met[["frequency", "phase", "upright"]].all(axis=None)
    tipped = m.assign(upright_min=[0.9, 0.9, 0.2])  # upright counts, in both
    assert not experiments.criteria_met(tipped).loc[2, "upright"]
    assert experiments.passes(tipped, nrmse="nrmse_windowed",
                              distance="planar_distance_ratio").tolist() == [True, False, False]
    # the notebooks' pass columns: one per reading, each what passes() says of it
    both = experiments.with_passes(m)
    assert [c for c, _, _ in experiments.PASS_READINGS] == [
        "passes", "passes_windowed", "passes_windowed_planar", "passes_windowed_path",
        "passes_heading"]
    for col, nrmse, distance in experiments.PASS_READINGS:
        assert both[col].tolist() == experiments.passes(m, nrmse, distance).tolist()
    assert "passes" not in m  # a copy
    assert experiments.with_passes(m.iloc[:0])["passes_windowed"].tolist() == []


def test_a_gait_is_a_name_or_the_path_of_a_gait_file(gait_dir, tmp_path):
    path = tmp_path / "elsewhere" / "candidate.json"
    path.parent.mkdir()
    gaits.save_gait(path, gaits.load_gait(gait_dir / "testgait.json"))
    assert experiments.gait_file("testgait") == gait_dir / "testgait.json"
    assert experiments.gait_file(str(path)) == path
    exp = experiments.GaitExperiment(gait=str(path))
    # the same parameters give the same fingerprint, wherever the file is
    assert experiments.gait_fingerprint(exp.gait) == experiments.gait_fingerprint("testgait")
    with pytest.raises(ValueError, match="GaitExperiment.gait = '.*missing.json': no such"):
        experiments.GaitExperiment(gait=str(tmp_path / "missing.json"))
    with pytest.raises(ValueError, match="GaitExperiment.gait = 'nope'; allowed: \\['testgait'\\]"):
        experiments.GaitExperiment(gait="nope")


def test_a_learner_that_diverges_in_a_test_is_reported_alone(gait_dir, monkeypatch):
    """Seed 1's trained readout is blown up before the tests: its rows say "diverged" and
    when; seed 0 is measured as if it had been alone (its metrics equal a one-seed run's)."""
    exp = experiments.GaitExperiment(
        gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0, test_s=10.0, disturbances=(),
        sensors_cut_test=False)
    real = loop.ClosedLoop.snapshot

    def blow_up_learner_1(self, state):
        st, bodies = real(self, state)
        if st.rls.w.shape[0] == 2:
            st.rls.w[1] *= 1e6
        return st, bodies

    monkeypatch.setattr(loop.ClosedLoop, "snapshot", blow_up_learner_1)
    both = experiments.train_and_test(exp, [0, 1], progress=False).metrics
    alone = experiments.train_and_test(exp, [0], progress=False).metrics
    assert both["status"].tolist() == ["ok", "diverged"]
    assert both["diverged_after_s"].iloc[1] == pytest.approx(0.02)
    assert np.isnan(both["diverged_after_s"].iloc[0])
    cols = ["freq_err_rel", "nrmse", "nrmse_windowed", "phase_err_deg", "distance_m", "upright_min"]
    np.testing.assert_array_equal(both[cols].iloc[0].to_numpy(float), alone[cols].iloc[0].to_numpy(float))


def test_a_rewritten_gait_file_is_not_answered_from_the_cache(gait_dir, monkeypatch, tmp_path):
    import dataclasses

    monkeypatch.setattr(paths, "RESULTS", tmp_path)  # the cache lives under RESULTS/cache
    calls = []
    monkeypatch.setattr(experiments, "train_and_test",
                        lambda exp, seeds, progress=True: calls.append(exp.gait) or len(calls))
    exp = experiments.GaitExperiment(gait="testgait", loop=SMALL, test_s=10.0, disturbances=())
    path = gait_dir / "testgait.json"
    original = gaits.load_gait(path)
    before = experiments.gait_fingerprint("testgait")
    try:
        assert experiments.cached_train_and_test(exp, [0]) == 1
        assert experiments.cached_train_and_test(exp, [0]) == 1 and len(calls) == 1
        # a rerun of the search that only rewrites its log and versions: same gait, same entry
        gaits.save_gait(path, dataclasses.replace(original, evaluation={"fell": True},
                                                  versions={"code_version": "other"}))
        assert experiments.gait_fingerprint("testgait") == before
        assert experiments.cached_train_and_test(exp, [0]) == 1 and len(calls) == 1
        # other parameters: learned again
        gaits.save_gait(path, dataclasses.replace(original, params=dataclasses.replace(
            PARAMS, duty_front=0.75)))
        assert experiments.gait_fingerprint("testgait") != before
        assert experiments.cached_train_and_test(exp, [0]) == 2 and len(calls) == 2
    finally:
        gaits.save_gait(path, original)


def test_metrics_in_batches_are_each_batch_learned_once_in_seed_order(gait_dir, monkeypatch,
                                                                       tmp_path):
    monkeypatch.setattr(paths, "RESULTS", tmp_path)  # the cache lives under RESULTS/cache
    calls = []

    def fake(exp, seeds, progress=True):
        calls.append(list(seeds))
        # as train_and_test: one row per (seed, test), the batch's seeds test by test
        m = pd.DataFrame({"seed": list(seeds) * 2,
                          "test": ["free_run"] * len(seeds) + ["push"] * len(seeds)})
        return dataclasses.replace(result_stub, metrics=m)

    result_stub = experiments.GaitResult(None, [], *(pd.DataFrame(),) * 2, {}, pd.DataFrame(),
                                         pd.DataFrame(), np.zeros(0))
    monkeypatch.setattr(experiments, "train_and_test", fake)
    exp = experiments.GaitExperiment(gait="testgait", loop=SMALL, test_s=10.0, disturbances=())
    m = experiments.cached_metrics(exp, [7, 3, 5, 9, 1], batch=2, progress=False)
    assert calls == [[7, 3], [5, 9], [1]]
    # rows batch by batch, each batch's test by test (not one seed's tests together)
    assert list(zip(m["seed"], m["test"], strict=True)) == [
        (7, "free_run"), (3, "free_run"), (7, "push"), (3, "push"),
        (5, "free_run"), (9, "free_run"), (5, "push"), (9, "push"), (1, "free_run"), (1, "push")]
    # more seeds at the end: the earlier batches come from the cache
    experiments.cached_metrics(exp, [7, 3, 5, 9, 1, 4], batch=2, progress=False)
    assert calls[3:] == [[1, 4]]
    assert experiments.cached_metrics(exp, [7, 3], progress=False)["seed"].tolist() == [7, 3] * 2
    assert len(calls) == 4  # the whole list is one batch by default: [7, 3], cached
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match=f"batch = {bad!r}; allowed: a whole number"):
            experiments.cached_metrics(exp, [0], batch=bad)
    with pytest.raises(ValueError, match=r"seeds = \[\]; allowed"):
        experiments.cached_metrics(exp, [])
    with pytest.raises(ValueError, match=r"seeds\[i\] = 1.5; allowed: a whole number"):
        experiments.cached_metrics(exp, [7, 1.5])
    assert experiments.cached_metrics(exp, [np.int64(7), 3], batch=np.int64(2),
                                      progress=False)["seed"].tolist() == [7, 3] * 2


def test_band_limited_is_a_causal_butterworth_started_at_rest():
    import scipy.signal

    t = np.arange(500) / experiments.FS_HZ
    x = np.stack([30.0 + 20.0 * np.sin(2 * np.pi * 1.0 * t), 5.0 * np.sin(2 * np.pi * 10.0 * t),
                  np.full_like(t, -7.0), np.where(t >= 2.0, 10.0, 0.0)], axis=1)
    y = experiments.band_limited(x, 3.0)
    b, a = scipy.signal.butter(experiments.TARGET_FILTER_ORDER, 3.0, fs=experiments.FS_HZ)
    np.testing.assert_allclose(y, scipy.signal.lfilter(b, a, x - x[0], axis=0) + x[0])
    np.testing.assert_array_equal(y[0], x[0])  # no jump at the start
    np.testing.assert_allclose(y[:, 2], -7.0)  # a constant passes unchanged
    # causal: nothing of the step at 2 s shows before it; it settles to the step
    assert np.all(y[t < 2.0, 3] == 0.0) and y[-1, 3] == pytest.approx(10.0, abs=1e-6)
    late = t >= 3.0  # a 1 Hz wave passes, a 10 Hz wave is all but gone
    assert np.ptp(y[late, 0]) == pytest.approx(40.0, rel=0.03)
    assert np.ptp(y[late, 1]) < 0.05 * 10.0
    for bad in (0.0, -1.0, 25.0, float("nan"), True, "3"):
        with pytest.raises(ValueError, match=r"cutoff_hz = .*allowed: a cut-off in \(0, 25\) Hz"):
            experiments.band_limited(x, bad)
    with pytest.raises(ValueError, match=r"targets has shape \(500, 3\)"):
        experiments.band_limited(x[:, :3], 3.0)


def test_a_band_limited_target_is_taught_and_also_measured_against_the_cpg(result, gait_dir,
                                                                           tmp_path):
    with pytest.raises(ValueError, match=r"GaitExperiment.target_lowpass_hz = 30.0; allowed"):
        experiments.GaitExperiment(gait="testgait", target_lowpass_hz=30.0)
    exp = dataclasses.replace(result.experiment, target_lowpass_hz=3.0, sensors_cut_test=False,
                              disturbances=())
    lp = experiments.train_and_test(exp, [0, 1], progress=False)
    g = gaits.load_gait(gait_dir / "testgait.json")
    n = exp.schedule.total_steps + loop.steps(exp.test_s)
    cpg_t = experiments.gait_targets(g, n)
    taught = experiments.gait_targets(g, n, lowpass_hz=3.0)
    np.testing.assert_allclose(taught, experiments.band_limited(cpg_t, 3.0))
    legs = [f"target_{k}" for k in experiments.LEG_COLS]
    for frame in (lp.learning, lp.test, lp.open_loop):  # every phase is taught the filtered one
        np.testing.assert_allclose(frame[legs].to_numpy(), taught[frame["step"].to_numpy()])
    m = lp.metrics
    assert list(m["test"]) == ["free_run", "free_run"]
    # against the CPG: the readout's NRMSE, and the CPG's own open-loop distances
    # (the plain run's reference: same body, same seed, same CPG)
    for b, seed in enumerate(lp.seeds):
        row = m[m["seed"] == seed].iloc[0]
        f = lp.test[lp.test["learner"] == b]
        f = f[f["time_s"] >= f["time_s"].iloc[0] + experiments.TRANSIENT_S]
        y = f[[f"readout_{k}" for k in experiments.LEG_COLS]].to_numpy()
        c = cpg_t[f["step"].to_numpy()]
        assert row["nrmse_vs_cpg"] == pytest.approx(
            metrics.phase_aligned_nrmse(y, c, experiments.FS_HZ).value)
        assert row["nrmse_vs_cpg"] != row["nrmse"] and np.isfinite(row["nrmse_windowed_vs_cpg"])
    for k in ("distance", "planar_distance", "path_distance", "heading_distance"):
        ref = result.metrics[f"open_loop_{k}_m"].iloc[0]
        assert m[f"open_loop_cpg_{k}_m"].iloc[0] == ref
        assert m[f"open_loop_{k}_m"].iloc[0] != ref
        np.testing.assert_allclose(m[f"{k}_ratio_vs_cpg"], m[f"{k}_m"] / ref)
    both = experiments.with_passes(m, experiments.PASS_READINGS_VS_CPG)
    for col, nrmse, distance in experiments.PASS_READINGS_VS_CPG:
        assert both[col].tolist() == experiments.passes(m, nrmse, distance).tolist()
    assert set(experiments.CRITERIA_VS_CPG) <= set(m.columns)
    # a plain run has none of the _vs_cpg columns
    assert not [c for c in result.metrics.columns if c.endswith("_vs_cpg")]
    # counted beside a plain run: the readings against the CPG are counted for the
    # band-limited run and empty for the plain one
    c = experiments.criterion_counts(pd.concat([m.assign(run="lp"),
                                                result.metrics.assign(run="plain")]), ["run"])
    for col, _, _ in experiments.PASS_READINGS_VS_CPG:
        assert c.loc["lp", col] == both[col].sum() and pd.isna(c.loc["plain", col])
    # a saved controller is replayed on the target it was taught
    experiments.save_controller(tmp_path / "ctrl", lp)
    tr = experiments.run_controller(tmp_path / "ctrl", 2.0, seed=1, warmup_s=0.4)
    np.testing.assert_allclose(tr.frame[legs].to_numpy(), taught[tr.frame["step"].to_numpy()])


def test_replay_tests_measure_each_seed_under_each_test(result, tmp_path, gait_dir):
    push = {"kind": "push", "start_s": 1.0, "duration_s": 0.2}
    tests = [replay.ReplayTest("free_run"), replay.ReplayTest("push", (push,)),
             replay.ReplayTest("sensors_cut", sensors_cut=True)]
    m = replay.replay_tests(result, tests, duration_s=5.0, warmup_s=0.4)
    assert list(m["test"]) == ["free_run", "push", "sensors_cut"] * 2
    assert list(m["seed"]) == [0, 0, 0, 1, 1, 1] and (m["gait"] == "testgait").all()
    # each row is run_controller's replay of its seed, measured by free_run_metrics
    experiments.save_controller(tmp_path / "ctrl", result)
    tr = experiments.run_controller(tmp_path / "ctrl", 5.0, seed=1, sensors_cut=True,
                                    warmup_s=0.4)
    cpg_targets = experiments.gait_targets(gaits.load_gait(gait_dir / "testgait.json"),
                                           experiments.steps(5.4) + 1)
    direct = experiments.free_run_metrics(tr, 0, cpg_targets=cpg_targets)
    row = m[(m["seed"] == 1) & (m["test"] == "sensors_cut")].iloc[0]
    for k in ("freq_err_rel", "nrmse", "distance_m", "upright_min"):
        assert row[k] == direct[k] or (np.isnan(row[k]) and np.isnan(direct[k]))
    # recovery readings only after a disturbance; distances against learning's reference
    rec = m["cycles_to_recover"].notna() if "cycles_to_recover" in m else m["seed"] < 0
    assert set(m.loc[rec, "test"]) <= {"push"}
    np.testing.assert_allclose(m["distance_ratio"], m["distance_m"]
                               / result.metrics["open_loop_distance_m"].iloc[0])
    # a reference that does not go forward gives no ratio (as the learning run's metrics)
    ratio = replay._ratio(pd.Series([2.0, -3.0, 1.0]), pd.Series([4.0, -6.0, 0.0]))
    assert ratio.iloc[0] == 0.5 and ratio.iloc[1:].isna().all()
    with pytest.raises(ValueError, match=r"tests\[0\] = .*allowed: the free run"):
        replay.replay_tests(result, tests[1:])
    with pytest.raises(ValueError, match="repeat"):
        replay.replay_tests(result, [tests[0], tests[0]])
    with pytest.raises(ValueError, match="kind"):
        replay.ReplayTest("bad", ({"kind": "kick", "start_s": 1.0},))


def test_a_preset_records_itself_as_plain_json():
    import json

    for name in experiments.PRESETS:
        d = experiments.PRESETS[name].as_dict()
        assert set(d) == {"reservoir", "rls", "sensors", "loop"}
        json.dumps(d, allow_nan=False)  # infinities (the monitors' threshold) as strings
    code = experiments.PRESETS["code"].as_dict()
    assert code["reservoir"]["monitor"]["tau_m_ms"] == 80.0
    assert code["reservoir"]["monitor"]["v_th_mV"] == "inf"
    assert code["rls"] == {"alpha": 10.0}


def test_a_verdict_deviation_names_the_preset_and_the_low_pass():
    assert experiments.deviation(None) == experiments.deviation("paper") == "—"
    assert experiments.deviation("tuned") == "preset and loop of tuned"
    assert (experiments.deviation("tuned+lp4 r120")
            == "preset and loop of tuned+lp4 r120 (the monitors low-passed)")
