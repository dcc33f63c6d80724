"""Push-aware search with its pushes spread over several cycles: the trials, the positions,
the rollouts, and that one cycle is push_search's evaluator."""

from __future__ import annotations

import re

import numpy as np
import pytest

from tigrillo_lib import cpg, gaits
from tigrillo_lib.studies import push_search as ps
from tigrillo_lib.studies import spread_push as sp

PARAMS = cpg.CPGParams(amplitude_front_deg=40.0, amplitude_hind_deg=40.0, duty_front=0.7,
                       duty_hind=0.6, offset_front_deg=10.0, offset_hind_deg=0.0,
                       po_fr_deg=175.0, po_hl_deg=265.0, po_hr_deg=95.0, frequency_hz=1.5)
# short rollouts: pushes in the 3 cycles from 1.33 s, 0.6 s on after them
SHORT = sp.SpreadPushTrials(after_s=1.0, recover_s=0.6, points=3, cycles=3)


@pytest.fixture(scope="module")
def evaluator():
    with sp.SpreadPushedEvaluator(SHORT, PARAMS.frequency_hz) as ev:
        yield ev


@pytest.mark.parametrize("value", [0, 65, 2.0, True])
def test_bad_cycles_name_the_field_and_its_value(value):
    with pytest.raises(ValueError, match=rf"SpreadPushTrials\.cycles = {re.escape(repr(value))}"
                                         "; allowed: an integer 1-64"):
        sp.SpreadPushTrials(cycles=value)


def test_the_base_trials_checks_still_apply():
    with pytest.raises(ValueError, match=r"PushTrials\.points = 0; allowed"):
        sp.SpreadPushTrials(points=0)


def test_a_position_is_the_cycle_from_the_first_plus_the_phase():
    t = sp.SpreadPushTrials(after_s=7.0, cycles=4)
    base = ps.PushTrials(after_s=7.0)
    for f in (0.8, 1.44, 2.0):
        for c in range(4):
            for ph in (0.0, 0.3, 0.95):
                assert t.start_s(c + ph, f) == pytest.approx(base.start_s(ph, f) + c / f,
                                                             abs=1e-12)
        end = t.rollout_s(f)
        assert end >= (t.first_cycle(f) + 4) / f + t.recover_s - 1e-9
        assert end < (t.first_cycle(f) + 4) / f + t.recover_s + 0.02
        assert round(end / 0.02) * 0.02 == pytest.approx(end, abs=1e-12)  # whole loop steps
    for bad in (-0.1, 4.0, float("nan")):
        with pytest.raises(ValueError, match=rf"position = {re.escape(repr(bad))}; allowed: "
                                             r"\[0, 4\)"):
            t.start_s(bad, 1.44)


def test_one_cycle_is_push_searchs_evaluator_bit_for_bit():
    base = ps.PushTrials(after_s=1.0, recover_s=0.6, points=3)
    one = sp.SpreadPushTrials(**base.__dict__, cycles=1)
    params = [PARAMS, cpg.CPGParams(**{**PARAMS.as_dict(), "duty_front": 0.65})]
    with ps.PushedEvaluator(base, PARAMS.frequency_hz) as a, \
            sp.SpreadPushedEvaluator(one, PARAMS.frequency_hz) as b:
        assert a.rollout_config == b.rollout_config
        np.testing.assert_array_equal(b.phases(params), a.phases(params))
        sa, sb = a.evaluate(params), b.evaluate(params)
    assert sa.keys() == sb.keys()
    for k in sa:
        np.testing.assert_array_equal(sb[k], sa[k])


def test_positions_put_one_push_in_each_cycle_at_the_base_draws_phases(evaluator):
    params = [PARAMS, PARAMS.with_frequency(1.5)]
    pos = evaluator.phases(params)
    assert sorted(np.floor(pos).astype(int)) == [0, 1, 2]  # points == cycles: one each
    with ps.PushedEvaluator(ps.PushTrials(**{k: v for k, v in SHORT.__dict__.items()
                                             if k != "cycles"}), PARAMS.frequency_hz) as base:
        np.testing.assert_allclose(pos % 1.0, base.phases(params), atol=1e-12)
    np.testing.assert_array_equal(evaluator.phases(params), pos)  # fixed by the population
    draws = {tuple(np.floor(evaluator.phases([PARAMS.with_frequency(1.5),
                                              cpg.CPGParams(**{**PARAMS.as_dict(),
                                                               "duty_hind": d})])))
             for d in np.linspace(0.55, 0.65, 12)}
    assert len(draws) > 1  # the cycles are drawn, not fixed


def test_more_points_than_cycles_tile_the_cycles():
    t = sp.SpreadPushTrials(after_s=1.0, recover_s=0.6, points=7, cycles=3)
    with sp.SpreadPushedEvaluator(t, PARAMS.frequency_hz) as ev:
        pos = ev.phases([PARAMS])
    counts = np.bincount(np.floor(pos).astype(int), minlength=3)
    assert counts.sum() == 7 and counts.min() >= 2 and counts.max() <= 3
    assert np.all((pos >= 0) & (pos < 3))


def test_the_push_in_a_later_cycle_leaves_the_rollout_alone_until_it_starts(evaluator):
    ctrl = evaluator.controls([PARAMS])
    hard = sp.SpreadPushTrials(**{**SHORT.__dict__, "force_N": (0.0, 300.0, 0.0)})
    with sp.SpreadPushedEvaluator(hard, PARAMS.frequency_hz) as ev:
        ev.pushed(ctrl, 2.5)  # the third cycle, half-way
        states = ev._buffer.copy()
    plain = evaluator.rollout(ctrl).copy()
    k0 = int(round(hard.start_s(2.5, PARAMS.frequency_hz) / 0.001))
    assert k0 * 0.001 == pytest.approx((2 + 2.5) / 1.5, abs=1e-3)  # cycle 2 starts at 1.33 s
    np.testing.assert_array_equal(states[0, :k0], plain[0, :k0])
    y = evaluator._qpos0 + 1
    assert states[0, k0 + 150, y] - plain[0, k0 + 150, y] > 0.01  # pushed along +y


def test_evaluate_is_the_mean_over_its_positions(evaluator):
    params = [PARAMS, PARAMS.with_frequency(1.5)]
    sc = evaluator.evaluate(params)
    sw = evaluator.sweep(params, evaluator.phases(params))
    np.testing.assert_allclose(sc["fitness"], (sw["dx_m"] - SHORT.fall_penalty_m * sw["fell"])
                               .mean(axis=1))
    np.testing.assert_allclose(sc["upright_min"], sw["upright_min"].min(axis=1))


def test_bad_input_is_refused_by_name(evaluator):
    with pytest.raises(ValueError, match="trials = .*allowed: a spread_push.SpreadPushTrials"):
        sp.SpreadPushedEvaluator(ps.PushTrials(), 1.5)
    with pytest.raises(ValueError, match=r"position = 3.0; allowed: \[0, 3\)"):
        evaluator.sweep([PARAMS], [0.5, 3.0])
    with pytest.raises(ValueError, match=r"params\[0\].frequency_hz = 1.2"):
        evaluator.sweep([PARAMS.with_frequency(1.2)], [0.5])


def test_search_spread_gait_resumes_from_its_checkpoint(tmp_path):
    gait = gaits.Gait(name="t", params=PARAMS, fitness_m=0.0, seed=1)
    trials = sp.SpreadPushTrials(after_s=0.5, recover_s=0.3, points=2, cycles=2)
    kw = dict(popsize=4, sigma0=0.05, seed=3, settle_s=0.2, progress=False)
    whole = sp.search_spread_gait(gait, trials, generations=2, checkpoint=False, **kw)
    ck = tmp_path / "ck.pkl"
    sp.search_spread_gait(gait, trials, generations=1, checkpoint=ck, **kw)
    resumed = sp.search_spread_gait(gait, trials, generations=2, checkpoint=ck, **kw)
    np.testing.assert_array_equal(resumed.cma.best_x, whole.cma.best_x)
    assert resumed.best.frequency_hz == PARAMS.frequency_hz
    assert resumed.config.rollout.duration_s == trials.rollout_s(PARAMS.frequency_hz)
