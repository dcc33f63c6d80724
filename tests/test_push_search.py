"""Push-aware gait search: the trials, the pushed rollouts, their scores, the loop's check."""

from __future__ import annotations

import re

import numpy as np
import pytest

from tigrillo_lib import cpg, experiments, gaits, loop
from tigrillo_lib.snn.reservoir import ReservoirConfig
from tigrillo_lib.studies import command_noise
from tigrillo_lib.studies import push_search as ps

PARAMS = cpg.CPGParams(amplitude_front_deg=40.0, amplitude_hind_deg=40.0, duty_front=0.7,
                       duty_hind=0.6, offset_front_deg=10.0, offset_hind_deg=0.0,
                       po_fr_deg=175.0, po_hl_deg=265.0, po_hr_deg=95.0, frequency_hz=1.5)
# short rollouts: pushes in the cycle from 1.33 s, 0.8 s on after it
SHORT = ps.PushTrials(after_s=1.0, recover_s=0.8, points=3)


@pytest.fixture(scope="module")
def evaluator():
    with ps.PushedEvaluator(SHORT, PARAMS.frequency_hz) as ev:
        yield ev


@pytest.mark.parametrize("field, value", [
    ("force_N", (0.0, 1e4, 0.0)), ("force_N", (1.0, 2.0)), ("duration_s", 0.0),
    ("after_s", -1.0), ("recover_s", float("nan")), ("fall_penalty_m", -5.0),
    ("points", 0), ("points", 2.5), ("points", True), ("target_lowpass_hz", 30.0),
    ("target_lowpass_hz", 0.0), ("seed", -1), ("straight_s", 0.5), ("straight_s", True),
    ("straight_weight", -1.0), ("straight_weight", float("inf"))])
def test_bad_trials_name_the_field_and_its_value(field, value):
    with pytest.raises(ValueError, match=rf"PushTrials\.{field} = {re.escape(repr(value))}; "
                                         "allowed"):
        ps.PushTrials(**{field: value})


def test_push_times_land_at_their_phase_in_the_first_cycle_after_after_s():
    t = ps.PushTrials(after_s=7.0)
    for f in (0.8, 1.44, 2.0):
        c = t.first_cycle(f)
        assert (c - 1) / f < 7.0 <= c / f + 1e-12
        for ph in (0.0, 0.25, 0.9):
            s = t.start_s(ph, f)
            assert s >= 7.0 - 1e-12 and (s * f) % 1.0 == pytest.approx(ph, abs=1e-9)
        end = t.rollout_s(f)
        assert end >= (c + 1) / f + t.recover_s - 1e-9
        assert round(end / 0.02) * 0.02 == pytest.approx(end, abs=1e-12)  # whole loop steps


def test_falling_spans_merge_the_span_that_wraps_round():
    ph = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]
    assert ps.falling_spans(ph, [True] * 6) == []
    assert ps.falling_spans(ph, [False] * 6) == [[0.1, 0.6]]
    assert ps.falling_spans(ph, [False, True, True, False, True, False]) == [
        [0.6, 0.1], [0.4, 0.4]]
    assert ps.falling_spans(ph, [True, False, False, True, True, True]) == [[0.2, 0.3]]
    with pytest.raises(ValueError, match="phases has 6 values, upright 2"):
        ps.falling_spans(ph, [True, False])


def test_an_unforced_push_scores_as_the_plain_rollout(evaluator):
    """The controls-and-forces path (xfrc_applied) with no force gives the rollout of the
    plain path bit for bit; the controls are the CPG low-passed as taught."""
    still = ps.PushTrials(**{**SHORT.__dict__, "force_N": (0.0, 0.0, 0.0)})
    params = [PARAMS, PARAMS.with_frequency(1.5)]
    with ps.PushedEvaluator(still, PARAMS.frequency_hz) as ev:
        ctrl = ev.controls(params)
        plain = ev.score(ev.rollout(ctrl))
        pushed = ev.pushed(ctrl, 0.3)
    for k in ("dx_m", "dy_m", "upright_min", "final_dy_m"):
        np.testing.assert_array_equal(pushed[k], plain[k])
    n = ctrl.shape[1] // 20
    taught = experiments.gait_targets(gaits.Gait(name="t", params=PARAMS, fitness_m=0.0, seed=1),
                                      n - 1, lowpass_hz=SHORT.target_lowpass_hz)
    np.testing.assert_allclose(ctrl[0], np.deg2rad(cpg.hold(taught, 20)), atol=1e-12)


def test_the_push_acts_on_the_torso_from_its_start(evaluator):
    ctrl = evaluator.controls([PARAMS])
    hard = ps.PushTrials(**{**SHORT.__dict__, "force_N": (0.0, 300.0, 0.0)})
    with ps.PushedEvaluator(hard, PARAMS.frequency_hz) as ev:
        ev.pushed(ctrl, 0.5)
        states = ev._buffer.copy()
    plain = evaluator.rollout(ctrl).copy()
    k0 = int(round(hard.start_s(0.5, PARAMS.frequency_hz) / 0.001))
    np.testing.assert_array_equal(states[0, :k0], plain[0, :k0])  # nothing before the push
    y = evaluator._qpos0 + 1
    assert states[0, k0 + 150, y] - plain[0, k0 + 150, y] > 0.01  # pushed along +y


def test_evaluate_is_a_mean_over_pushes_at_points_fixed_by_the_population(evaluator):
    params = [PARAMS, PARAMS.with_frequency(1.5)]
    phases = evaluator.phases(params)
    assert len(phases) == SHORT.points and np.all((phases >= 0) & (phases < 1))
    np.testing.assert_allclose(np.diff(phases), 1.0 / SHORT.points)
    np.testing.assert_array_equal(evaluator.phases(params), phases)  # the same population
    other = [PARAMS.with_frequency(1.5),
             cpg.CPGParams(**{**PARAMS.as_dict(), "duty_front": 0.65})]
    assert not np.array_equal(evaluator.phases(other), phases)
    sc = evaluator.evaluate(params)
    sw = evaluator.sweep(params, phases)
    np.testing.assert_allclose(sc["fitness"], (sw["dx_m"] - SHORT.fall_penalty_m * sw["fell"])
                               .mean(axis=1))
    np.testing.assert_allclose(sc["fell"], sw["fell"].mean(axis=1))
    np.testing.assert_allclose(sc["upright_min"], sw["upright_min"].min(axis=1))
    np.testing.assert_allclose(sc["fitness_min"], sw["fitness"].min(axis=1))


def test_the_straight_rollout_adds_its_rescaled_distance_to_the_pushes_mean(evaluator):
    """With straight_s, each individual is also played unpushed that long: its distance along
    x less its drift sideways, until a fall, rescaled to the pushed rollouts' length, less the
    penalty if it fell, times straight_weight, goes into the fitness; the pushes' points and
    mean are as without."""
    trials = ps.PushTrials(**{**SHORT.__dict__, "straight_s": 4.0, "straight_weight": 0.5})
    params = [PARAMS, cpg.CPGParams(**{**PARAMS.as_dict(), "duty_front": 0.65})]
    plain = evaluator.evaluate(params)
    with ps.PushedEvaluator(trials, PARAMS.frequency_hz) as ev:
        sc = ev.evaluate(params)
        st = ev.straight(params)
        ctrl = ev.controls(params, 4.0)
        long = ev.score(ev.rollout(ctrl))
    assert ctrl.shape[1] == 4000
    for k in ("dx_m", "dy_m", "fell", "upright_min"):
        np.testing.assert_array_equal(st[k], long[k])
        np.testing.assert_array_equal(sc[f"straight_{k}"], st[k])
    np.testing.assert_array_equal(sc["pushed_fitness"], plain["fitness"])
    np.testing.assert_array_equal(sc["fell"], plain["fell"])
    scale = (SHORT.rollout_s(PARAMS.frequency_hz) - 2.0) / (4.0 - 2.0)
    np.testing.assert_allclose(sc["fitness"], plain["fitness"] + 0.5 * (
        scale * (st["dx_m"] - np.abs(st["dy_m"])) - SHORT.fall_penalty_m * st["fell"]))
    assert np.all(st["dx_m"] != 0.0) and np.all(st["dy_m"] != 0.0)
    with pytest.raises(ValueError, match=r"PushTrials\.straight_s = 2\.0; allowed: longer than "
                                         r"settle_s = 2\.0"):
        ps.PushedEvaluator(ps.PushTrials(straight_s=2.0), PARAMS.frequency_hz)
    with pytest.raises(ValueError, match=r"straight_s = None: these trials have no unpushed"):
        evaluator.straight(params)


def test_the_straight_term_under_command_noise_is_its_mean_over_the_draws(evaluator):
    """With straight_noise, the unpushed rollout is played once per draw, the taught target
    plus the draw; the term is the mean of the draws' terms, the scores their means (fell:
    the fraction of draws). Noise of 0 deg gives the noiseless term over any number of
    draws."""
    params = [PARAMS, cpg.CPGParams(**{**PARAMS.as_dict(), "duty_front": 0.65})]
    noise = command_noise.CommandNoise(sigma_deg=8.0, draws=2, seed=3)
    base = {**SHORT.__dict__, "straight_s": 4.0, "straight_weight": 0.5}
    plain = evaluator.evaluate(params)
    scale = (SHORT.rollout_s(PARAMS.frequency_hz) - 2.0) / (4.0 - 2.0)
    with ps.PushedEvaluator(ps.PushTrials(**{**base, "straight_noise": noise}),
                            PARAMS.frequency_hz) as ev:
        sc = ev.evaluate(params)
        ctrl = ev.controls(params, 4.0)
        draws = noise.sample_deg(ctrl.shape[1])
        per = [ev.score(ev.rollout(ctrl + np.deg2rad(d)[None])) for d in draws]
    terms = [scale * (p["dx_m"] - np.abs(p["dy_m"])) - SHORT.fall_penalty_m * p["fell"]
             for p in per]
    np.testing.assert_allclose(sc["fitness"], plain["fitness"] + 0.5 * np.mean(terms, axis=0))
    np.testing.assert_allclose(sc["straight_dx_m"], np.mean([p["dx_m"] for p in per], axis=0))
    np.testing.assert_allclose(sc["straight_fell"], np.mean([p["fell"] for p in per], axis=0))
    np.testing.assert_array_equal(sc["pushed_fitness"], plain["fitness"])
    assert not np.allclose(per[0]["dx_m"], per[1]["dx_m"])  # the draws differ
    quiet = command_noise.CommandNoise(sigma_deg=0.0, draws=3)
    with ps.PushedEvaluator(ps.PushTrials(**base), PARAMS.frequency_hz) as ev:
        none = ev.evaluate(params)
    with ps.PushedEvaluator(ps.PushTrials(**{**base, "straight_noise": quiet}),
                            PARAMS.frequency_hz) as ev:
        zero = ev.evaluate(params)
    np.testing.assert_allclose(zero["fitness"], none["fitness"], rtol=0, atol=1e-12)


def test_bad_straight_noise_names_the_field():
    with pytest.raises(ValueError, match=r"PushTrials\.straight_noise = 6\.0; allowed: None or "
                                         r"a command_noise\.CommandNoise"):
        ps.PushTrials(straight_s=30.0, straight_noise=6.0)
    with pytest.raises(ValueError, match=r"PushTrials\.straight_noise = CommandNoise\(.*\); "
                                         r"allowed: None when straight_s is None"):
        ps.PushTrials(straight_noise=command_noise.CommandNoise())


def test_parameters_at_another_frequency_and_bad_phases_are_refused(evaluator):
    with pytest.raises(ValueError, match=r"params\[0\]\.frequency_hz = 1\.2; allowed"):
        evaluator.sweep([PARAMS.with_frequency(1.2)], [0.0])
    with pytest.raises(ValueError, match=r"phase = 1\.0; allowed: \[0, 1\)"):
        evaluator.sweep([PARAMS], [1.0])
    with pytest.raises(ValueError, match=r"frequency_hz = 0; allowed"):
        ps.PushedEvaluator(SHORT, 0)


def test_search_push_gait_resumes_from_its_checkpoint(tmp_path):
    gait = gaits.Gait(name="t", params=PARAMS, fitness_m=0.0, seed=1)
    trials = ps.PushTrials(after_s=0.5, recover_s=0.3, points=2)
    kw = dict(popsize=4, sigma0=0.05, seed=3, settle_s=0.2, progress=False)
    whole = ps.search_push_gait(gait, trials, generations=2, checkpoint=False, **kw)
    ck = tmp_path / "ck.pkl"
    ps.search_push_gait(gait, trials, generations=1, checkpoint=ck, **kw)
    resumed = ps.search_push_gait(gait, trials, generations=2, checkpoint=ck, **kw)
    np.testing.assert_array_equal(resumed.cma.best_x, whole.cma.best_x)
    assert resumed.best.frequency_hz == PARAMS.frequency_hz
    assert resumed.config.x0 == tuple(PARAMS.to_normalised())


def test_the_loop_sweep_pushes_the_taught_target_at_its_phases():
    small = loop.LoopConfig(reservoir=ReservoirConfig(n_populations=9, neurons_per_population=10,
                                                      neurons_per_input=8))
    gait = gaits.Gait(name="t", params=PARAMS, fitness_m=0.0, seed=1)
    trials = ps.PushTrials(after_s=1.0, recover_s=0.5)
    hard = ps.PushTrials(after_s=1.0, recover_s=0.5, force_N=(0.0, 400.0, 0.0))
    soft = ps.loop_push_sweep(gait, [0.25], small, trials)
    assert list(soft.columns) == ["point", "phase", "start_s", "upright_min_after", "upright",
                                  "dx_m"]
    r = soft.iloc[0]
    assert r["start_s"] == pytest.approx(trials.start_s(0.25, 1.5))
    assert r["upright"] and experiments.UPRIGHT_MIN <= r["upright_min_after"] <= 1.0
    assert not ps.loop_push_sweep(gait, [0.25], small, hard).iloc[0]["upright"]
    with pytest.raises(ValueError, match=r"phases\[0\] = -0\.1; allowed"):
        ps.loop_push_sweep(gait, [-0.1], small, trials)


def test_the_knee_read_is_near_0_for_knees_that_echo_the_targets_and_near_1_for_noise():
    """knee_read_nrmse: knees that follow the targets 3 loop steps late carry them (a ridge
    read of their past predicts the targets); knees of independent noise carry nothing."""
    rng = np.random.default_rng(0)
    t = np.arange(1500) * 0.02
    phase = 2 * np.pi * 1.4 * t
    y = np.stack([30 * np.sin(phase + k) + 10 * np.sin(2 * phase + 2 * k) for k in range(4)],
                 axis=1)[None]
    echo = np.roll(y, 3, axis=1) * 0.5 + 40.0
    noise = rng.standard_normal(y.shape) * 5.0 + 40.0
    read = ps.knee_read_nrmse(np.concatenate([echo, noise]), np.concatenate([y, y]))
    assert read[0] < 0.05
    assert 0.9 < read[1] < 1.2
    # causal: the target of step k is read from the knees up to step k - 1 only. White
    # targets (the filter's cut-off near Nyquist, so that it passes them) are read from knees
    # that lead them by a step, not from knees that equal them.
    white = rng.standard_normal(y.shape) * 10.0
    lead = ps.knee_read_nrmse(np.roll(white, -1, axis=1), white, cutoff_hz=24.9)
    same = ps.knee_read_nrmse(white, white, cutoff_hz=24.9)
    assert lead[0] < 0.3 and same[0] > 0.95
    with pytest.raises(ValueError, match=r"knee_deg has shape \(1, 1500, 3\), targets_deg "
                                         r"\(1, 1500, 4\); allowed: the same shape"):
        ps.knee_read_nrmse(echo[..., :3], y)
    with pytest.raises(ValueError, match=r"200 loop steps with fit_from_s = 4\.0 and lags = "
                                         r"15; allowed"):
        ps.knee_read_nrmse(echo[:, :200], y[:, :200])


def test_the_knee_read_term_takes_its_excess_over_the_floor_off_the_fitness():
    """With knee_read_weight, the unpushed rollout's knees are read against the taught target
    and weight x min(1, max(0, NRMSE - floor)) metres come off the fitness; the rest of the
    scores are as without."""
    base = {**SHORT.__dict__, "straight_s": 16.0}
    params = [PARAMS, cpg.CPGParams(**{**PARAMS.as_dict(), "duty_front": 0.65})]
    with ps.PushedEvaluator(ps.PushTrials(**base), PARAMS.frequency_hz) as ev:
        plain = ev.evaluate(params)
    trials = ps.PushTrials(**{**base, "knee_read_weight": 7.0, "knee_read_floor": 0.01})
    with ps.PushedEvaluator(trials, PARAMS.frequency_hz) as ev:
        sc = ev.evaluate(params)
        ctrl = ev.controls(params, 16.0)
        states = ev.rollout(ctrl).copy()
        knee = ps.knee_read_nrmse(np.rad2deg(states[:, 19::20][:, :, ev._knee_qpos]),
                                  np.rad2deg(ctrl[:, ::20]))
    assert "straight_knee_read_nrmse" not in plain
    np.testing.assert_array_equal(sc["straight_knee_read_nrmse"], knee)
    assert np.all((knee > 0.01) & (knee < 1.0))
    np.testing.assert_allclose(sc["fitness"], plain["fitness"] - 7.0 * (knee - 0.01))
    for k in ("pushed_fitness", "straight_dx_m", "fell"):
        np.testing.assert_array_equal(sc[k], plain[k])


@pytest.mark.parametrize("kw, message", [
    ({"knee_read_weight": -1.0}, r"PushTrials\.knee_read_weight = -1\.0; allowed: 0-1000"),
    ({"knee_read_floor": 3.0}, r"PushTrials\.knee_read_floor = 3\.0; allowed: 0-2"),
    ({"knee_read_weight": 5.0}, r"PushTrials\.knee_read_weight = 5\.0; allowed: 0 unless "
                                r"straight_s >= 15 s .*straight_s = None"),
    ({"knee_read_weight": 5.0, "straight_s": 10.0}, r"straight_s = 10\.0$")])
def test_bad_knee_read_settings_name_the_field(kw, message):
    with pytest.raises(ValueError, match=message):
        ps.PushTrials(**kw)
