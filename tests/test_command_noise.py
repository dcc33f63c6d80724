"""Hip-command noise: the noise model, noisy scores as means over draws, the noisy search."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from tigrillo_lib import gaits
from tigrillo_lib.cpg import CPGParams
from tigrillo_lib.gaits import RolloutConfig, SearchConfig
from tigrillo_lib.studies import command_noise as cn

SHORT = RolloutConfig(duration_s=1.0, settle_s=0.2)


def _params(n, seed=0, gait="walking"):
    rng = np.random.default_rng(seed)
    return [CPGParams.from_normalised(rng.uniform(0.2, 0.8, len(CPGParams.FREE[gait])), gait)
            for _ in range(n)]


def test_noise_is_held_per_loop_step_stationary_and_seeded():
    noise = cn.CommandNoise(sigma_deg=5.0, cutoff_hz=3.0, draws=64, seed=7)
    x = noise.sample_deg(20 * 500 + 7)
    assert x.shape == (64, 20 * 500 + 7, 4)
    blocks = x[:, : 20 * 500].reshape(64, 500, 20, 4)
    assert np.all(blocks == blocks[:, :, :1])  # one value per 20 ms loop step
    per_loop = blocks[:, :, 0]
    # stationary from the first sample: the RMS at the start equals the RMS at the end
    assert np.sqrt(np.mean(per_loop[:, :50] ** 2)) == pytest.approx(5.0, rel=0.1)
    assert np.sqrt(np.mean(per_loop ** 2)) == pytest.approx(5.0, rel=0.05)
    # a one-pole low-pass: lag-1 autocorrelation exp(-2 pi fc dt)
    r1 = np.mean(per_loop[:, 1:] * per_loop[:, :-1]) / np.mean(per_loop ** 2)
    assert r1 == pytest.approx(math.exp(-2 * math.pi * 3.0 * 0.02), abs=0.02)
    np.testing.assert_array_equal(x, cn.CommandNoise(5.0, 3.0, 64, 7).sample_deg(20 * 500 + 7))
    assert not np.array_equal(x, cn.CommandNoise(5.0, 3.0, 64, 8).sample_deg(20 * 500 + 7))


@pytest.mark.parametrize("field, value, allowed", [
    ("sigma_deg", -1.0, "0-45 deg"), ("sigma_deg", float("nan"), "0-45 deg"),
    ("cutoff_hz", 0.0, "(0, 25] Hz"), ("cutoff_hz", 30.0, "(0, 25] Hz"),
    ("draws", 0, "1-256"), ("draws", 2.5, "1-256"), ("seed", -3, ">= 0"),
])
def test_bad_noise_settings_name_the_field(field, value, allowed):
    with pytest.raises(ValueError, match=rf"CommandNoise\.{field} = .*allowed: .*{re.escape(allowed)}"):
        cn.CommandNoise(**{field: value})


def test_noiseless_evaluator_scores_like_the_plain_one():
    P = _params(3)
    with gaits.RolloutEvaluator(rollout=SHORT) as ev:
        plain = ev.evaluate(P)
    with cn.NoisyEvaluator(cn.CommandNoise(sigma_deg=0.0, draws=2), rollout=SHORT) as ev:
        noisy = ev.evaluate(P)
    for k in ("fitness", "dx_m", "distance_m", "upright_min"):
        np.testing.assert_array_equal(noisy[k], plain[k])
    np.testing.assert_array_equal(noisy["fell"], plain["fell"].astype(float))


def test_noisy_scores_are_means_over_the_draws():
    P = _params(2, seed=1)
    noise = cn.CommandNoise(sigma_deg=10.0, draws=3, seed=4)
    with cn.NoisyEvaluator(noise, rollout=SHORT) as ev:
        got = ev.evaluate(P)
        draws = noise.sample_deg(ev.n_steps)
        ctrl = ev.controls(P)
        each = [ev.score(ev.rollout(ctrl + np.deg2rad(d)[None])).copy() for d in draws]
    fit = np.stack([e["fitness"] for e in each], axis=1)
    np.testing.assert_allclose(got["fitness"], fit.mean(axis=1), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(got["fitness_min"], fit.min(axis=1))
    np.testing.assert_array_equal(got["upright_min"],
                                  np.stack([e["upright_min"] for e in each], 1).min(axis=1))
    falls = np.stack([e["fall_time_s"] for e in each], 1)  # NaN: that draw did not fall
    earliest = [min((t for t in row if not np.isnan(t)), default=np.nan) for row in falls]
    np.testing.assert_array_equal(got["fall_time_s"], earliest)
    assert not np.allclose(fit[:, 0], fit[:, 1])  # the draws differ


def test_fragility_rows_and_noise_makes_a_difference():
    P = _params(2, seed=2)
    rows = cn.fragility(P, [0.0, 20.0], draws=2, rollout=SHORT)
    assert [(r["gait_index"], r["sigma_deg"]) for r in rows] == [(0, 0.0), (1, 0.0), (0, 20.0), (1, 20.0)]
    assert all(0.0 <= r["fell_fraction"] <= 1.0 for r in rows)
    assert rows[0]["forward_m"] != rows[2]["forward_m"]


def test_noisy_search_is_reproducible_resumable_and_keeps_its_own_checkpoint(tmp_path):
    cfg = SearchConfig(gait="walking", seed=3, generations=2, popsize=4,
                       rollout=RolloutConfig(duration_s=0.6, settle_s=0.2))
    noise = cn.CommandNoise(sigma_deg=6.0, draws=2)
    a = cn.search_noisy_gait(cfg, noise, checkpoint=False, progress=False)
    ck = tmp_path / "noisy.pkl"
    cn.search_noisy_gait(SearchConfig(**{**cfg.__dict__, "generations": 1}), noise,
                         checkpoint=ck, progress=False)
    b = cn.search_noisy_gait(cfg, noise, checkpoint=ck, progress=False)
    np.testing.assert_array_equal(a.cma.fitness, b.cma.fitness)
    assert a.best == b.best
    plain = gaits.search_gait(cfg, checkpoint=False, progress=False)
    np.testing.assert_array_equal(plain.cma.population[0], a.cma.population[0])  # same first ask
    assert not np.array_equal(plain.cma.fitness[0], a.cma.fitness[0])  # judged under noise
    assert 0.0 <= a.best_evaluation["fell"] <= 1.0


def test_cmaes_can_start_from_a_given_mean():
    x0 = np.linspace(0.1, 0.9, 9)
    es = gaits.make_es(9, seed=2, x0=x0, sigma0=0.05)
    np.testing.assert_array_equal(es.mean, x0)
    np.testing.assert_array_equal(gaits.make_es(9, seed=2, x0=0.3).mean, np.full(9, 0.3))
    for bad in ([0.5] * 8, [1.2] + [0.5] * 8, 1.5):
        with pytest.raises(ValueError, match=r"x0=.* must be a number or 9 numbers, each in \[0, 1\]"):
            gaits.make_es(9, seed=2, x0=bad)
    cfg = SearchConfig(gait="walking", x0=list(x0))
    assert cfg.x0 == tuple(x0) and cfg.identity()["x0"] == list(x0)
    assert SearchConfig(gait="walking").identity()["x0"] == 0.5  # a number stays a number
    with pytest.raises(ValueError, match="x0="):
        SearchConfig(gait="bounding", x0=tuple(x0))  # bounding has fewer free fields


def test_margin_evaluator_plays_each_draw_from_its_start_and_penalises_falls():
    P = _params(3, seed=5)
    noise = cn.CommandNoise(sigma_deg=8.0, draws=2, seed=1)
    starts = gaits.perturbed_starts(2, seed=4)
    strict = RolloutConfig(duration_s=1.0, settle_s=0.2, upright_min=0.999)  # any tilt is a fall
    with cn.NoisyEvaluator(noise, rollout=strict, starts=starts, fall_penalty_m=3.0) as ev:
        got = ev.evaluate(P)
        ctrl = ev.controls(P)
        each = [ev.score(ev.rollout(ctrl + np.deg2rad(n)[None], initial_state=starts[d])).copy()
                for d, n in enumerate(noise.sample_deg(ev.n_steps))]
    fell = np.stack([e["fell"] for e in each], 1)
    assert fell.any()  # the penalty is exercised
    fit = np.stack([e["fitness"] - 3.0 * e["fell"] for e in each], 1)
    np.testing.assert_allclose(got["fitness"], fit.mean(1), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(got["fitness_min"], fit.min(1))
    np.testing.assert_allclose(got["dx_m"], np.stack([e["dx_m"] for e in each], 1).mean(1),
                               rtol=0, atol=1e-15)  # distances are not penalised
    with cn.NoisyEvaluator(noise, rollout=strict) as ev:  # from home: other scores
        assert not np.array_equal(ev.evaluate(P)["upright_min"], got["upright_min"])


@pytest.mark.parametrize("kw, match", [
    ({"starts": np.zeros((3, 5))}, r"starts has shape \(3, 5\); allowed: \(2, "),
    ({"fall_penalty_m": -1.0}, r"fall_penalty_m = -1.0; allowed: 0-1000 m"),
    ({"fall_penalty_m": float("nan")}, r"fall_penalty_m = nan; allowed"),
])
def test_bad_margin_settings_name_the_field(kw, match):
    with pytest.raises(ValueError, match=match):
        cn.NoisyEvaluator(cn.CommandNoise(draws=2), rollout=SHORT, **kw)


def test_refinement_searches_around_the_gait_reproducibly_and_resumes(tmp_path):
    start = gaits.Gait(name="start", params=_params(1, seed=6)[0], fitness_m=0.0, seed=1)
    noise = cn.CommandNoise(sigma_deg=4.0, draws=2)
    kw = dict(generations=2, popsize=4, rollout=RolloutConfig(duration_s=0.6, settle_s=0.2),
              progress=False)
    a = cn.refine_gait(start, noise, checkpoint=False, **kw)
    x0 = start.params.to_normalised()
    np.testing.assert_allclose(a.config.x0, x0)
    assert np.abs(a.cma.population[0] - x0).max() < 0.3  # sigma0 = 0.05 around the start
    assert a.best.frequency_hz == start.params.frequency_hz
    ck = tmp_path / "refine.pkl"
    cn.refine_gait(start, noise, checkpoint=ck, **{**kw, "generations": 1})
    b = cn.refine_gait(start, noise, checkpoint=ck, **kw)
    np.testing.assert_array_equal(a.cma.fitness, b.cma.fitness)
    assert a.best == b.best
    with cn.margin_evaluator(start, noise, rollout=kw["rollout"]) as ev:
        best = ev.evaluate([a.best])
    assert best["fitness"][0] == pytest.approx(a.cma.best_fitness, abs=1e-12)
    written = gaits.gait_from_search(a, name="refined")
    assert written.search["x0"] == pytest.approx(list(x0))
    # a candidate kept as the studies keep theirs: the same gait, its evaluation extended
    g, path = gaits.save_candidate(a, "refined-seed1", tmp_path / "cands", search_kind="refine",
                                   fall_penalty_m=5.0)
    assert path == tmp_path / "cands" / "refined-seed1.json"
    assert g.params == written.params and g.name == "refined-seed1"
    assert g.evaluation == {**written.evaluation, "search_kind": "refine", "fall_penalty_m": 5.0}
    assert gaits.load_gait(path).evaluation == g.evaluation
    with pytest.raises(ValueError, match="name = 'a/b'; allowed: a non-empty file stem"):
        gaits.save_candidate(a, "a/b", tmp_path)
    many = gaits.save_candidates({"x": a, "y": a}, tmp_path / "many", search_kind="refine")
    assert list(many) == ["x", "y"] and many["y"][1] == tmp_path / "many" / "y.json"
    assert many["x"][0].evaluation == {**written.evaluation, "search_kind": "refine"}
