"""Ablation points: validation, the point function's metrics, determinism, a sweep of two."""

from __future__ import annotations

import math

import pytest

from tigrillo_lib import ablations, cpg
from tigrillo_lib.ablations import AblationPoint
from tigrillo_lib.infra import sweeps

PARAMS = cpg.CPGParams(amplitude_front_deg=40.0, amplitude_hind_deg=40.0, duty_front=0.7,
                       duty_hind=0.6, offset_front_deg=10.0, offset_hind_deg=0.0,
                       po_fr_deg=180.0, po_hl_deg=270.0, po_hr_deg=90.0)
TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)
TIMING = set(ablations.TIMING_KEYS)


@pytest.fixture(scope="module")
def tiny(gait_dir):
    return AblationPoint(gait="testgait", n_populations=12, neurons_per_population=5,
                         neurons_per_input=4, alpha=10.0, open_loop_s=2.0, ramp_s=2.0,
                         test_s=10.0, seed=0)


@pytest.fixture(scope="module")
def tiny_metrics(tiny):
    return ablations.run_point(tiny)


def comparable(m: dict) -> dict:
    """The metrics without wall-clock timings; NaN made comparable."""
    return {k: ("nan" if isinstance(v, float) and math.isnan(v) else v)
            for k, v in m.items() if k not in TIMING}


def test_point_returns_every_metric_key(tiny, tiny_metrics):
    m = tiny_metrics
    assert tuple(m) == ablations.METRIC_KEYS
    assert all(isinstance(v, bool | int | float | str) for v in m.values())
    assert m["learning_status"] == "ok" and m["test_status"] == "ok"
    assert isinstance(m["success"], bool) and isinstance(m["sensors_cut_success"], bool)
    # the learned run is measured: finite frequency and error, the target at the CPG's 1.44 Hz
    assert math.isfinite(m["nrmse"]) and m["nrmse"] >= 0
    assert m["freq_target_hz"] == pytest.approx(1.44, rel=0.05)
    assert math.isfinite(m["sensors_cut_nrmse"])
    assert m["n_neurons"] == 60 and m["n_readout_inputs"] == 12
    assert m["learning_steps"] == 200  # 4 s of 20 ms loop steps
    split = m["learning_network_s"] + m["learning_physics_s"] + m["learning_rls_s"] + m["learning_other_s"]
    assert split == pytest.approx(m["learning_wall_s"])
    assert m["point_wall_s"] >= m["learning_wall_s"] > 0


def test_variants_reach_the_loop_config(tiny):
    import dataclasses

    v = dataclasses.replace(tiny, inter_delay="1-10ms", noise_on="excitatory_and_sensors",
                            alpha=250.0)
    cfg = v.loop_config()
    assert cfg.reservoir.inter_delay_ms == (1.0, 10.0)
    assert cfg.reservoir.noise_on == "excitatory_and_sensors"
    assert cfg.rls.alpha == 250.0
    assert tiny.loop_config().reservoir.inter_delay_ms == 100.0
    exp = v.experiment()
    assert exp.disturbances == () and exp.sensors_cut_test
    assert (exp.open_loop_s, exp.ramp_s, exp.test_s) == (2.0, 2.0, 10.0)



def test_a_point_starts_from_a_preset_that_leaves_its_fields_to_it(tiny):
    """"paper" and "tuned" leave sizes, delays, noise and alpha to the point; "code" sets its
    own, so it is no base of a point (its delays, noise and alpha would be the point's). A
    point's loop is the one it always was."""
    import dataclasses

    from tigrillo_lib import experiments
    from tigrillo_lib.force import RLSConfig
    from tigrillo_lib.loop import LoopConfig

    assert ablations.base_presets() == ["paper", "tuned"]
    with pytest.raises(ValueError, match=r"AblationPoint.reservoir = 'code'; allowed: \['paper', "
                                         r"'tuned'\] \(it sets \['reservoir.inter_delay_ms', "
                                         r"'reservoir.noise_on', 'rls.alpha'\]"):
        dataclasses.replace(tiny, reservoir="code")
    with pytest.raises(ValueError, match=r"AblationPoint.reservoir = 'nope'; allowed: "
                                         r"\['paper', 'tuned'\]$"):
        dataclasses.replace(tiny, reservoir="nope")
    for name in ("paper", "tuned"):
        point = dataclasses.replace(tiny, reservoir=name, inter_delay="1-10ms")
        assert point.loop_config() == LoopConfig(
            reservoir=experiments.reservoir_preset(
                name, n_populations=12, neurons_per_population=5, inter_delay_ms=(1.0, 10.0),
                noise_on="all", neurons_per_input=4),
            rls=RLSConfig(alpha=10.0), max_abs_readout_deg=1e6)


@pytest.mark.parametrize(
    ("field", "value", "match"),
    [
        ("n_populations", 0, r"AblationPoint.n_populations = 0; allowed: an integer >= 1"),
        ("n_populations", 2.5, r"n_populations = 2.5"),
        ("neurons_per_population", 1, r"neurons_per_population = 1; allowed: an integer >= 2"),
        ("alpha", 0.0, r"alpha = 0.0; allowed: a finite number > 0"),
        ("alpha", float("inf"), r"alpha = inf"),
        ("inter_delay", "10ms", r"inter_delay = '10ms'; allowed: \['1-10ms', '100ms'\]"),
        ("noise_on", "inhibitory", r"noise_on = 'inhibitory'; allowed: \['all', 'excitatory_and_sensors'\]"),
        ("seed", -1, r"seed = -1; allowed: an integer >= 0"),
        ("test_s", 5.0, r"test_s = 5.0; allowed: a finite number >= 10"),
        ("ramp_s", -1.0, r"ramp_s = -1.0"),
        ("gait", "nope", r"GaitExperiment.gait = 'nope'"),
        ("gait", "", r"AblationPoint.gait = ''"),
    ],
)
def test_bad_input_names_the_field(tiny, field, value, match):
    import dataclasses

    with pytest.raises(ValueError, match=match):
        dataclasses.replace(tiny, **{field: value})


def test_nothing_to_learn_is_refused(tiny):
    import dataclasses

    with pytest.raises(ValueError, match=r"open_loop_s \+ ramp_s = 0.0"):
        dataclasses.replace(tiny, open_loop_s=0.0, ramp_s=0.0)


def test_two_point_sweep_serial_is_deterministic(tiny, tiny_metrics, tmp_path):
    """Through the runner (a fresh network, loop and body), seed 0 gives the direct call's
    metrics exactly; seed 1 is another reservoir."""
    sweep = sweeps.Sweep(ablations.run_point, tiny, grid={"seed": [0, 1]}, folder=tmp_path)
    df = sweep.run("serial", progress=False)
    assert list(df["status"]) == ["ok", "ok"]
    assert list(df["seed"]) == [0, 1]
    assert [c for c in df.columns if c in ablations.METRIC_KEYS] == list(ablations.METRIC_KEYS)
    row0 = {k: df[k].iloc[0] for k in ablations.METRIC_KEYS}
    row0 = {k: (v.item() if hasattr(v, "item") else v) for k, v in row0.items()}
    assert comparable(row0) == comparable(tiny_metrics)
    assert df["nrmse"].iloc[1] != df["nrmse"].iloc[0]
    # a rerun computes nothing: both records are on disk
    again = sweep.run("serial", progress=False)
    assert again.attrs["run"]["cached"] == 2
    s = sweeps.summarize(df, metrics=["nrmse", "freq_err_rel"])
    assert int(s["n_ok"].iloc[0]) == 2
