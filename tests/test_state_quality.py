"""The reservoir's state-quality readings (``snn.analysis``): the ridge read, the state
driven as the loop drives it, and the linear-response coupling estimate."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tigrillo_lib.snn import ReservoirConfig, analysis

SMALL = ReservoirConfig(n_populations=9, neurons_per_population=10, neurons_per_input=8)


@pytest.fixture(autouse=True)
def _scratch_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("TIGRILLO_CACHE", str(tmp_path / "cache"))


def test_ridge_reads_a_linear_map_and_not_noise():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((400, 6))
    y = x @ rng.standard_normal((6, 2)) + 0.01 * rng.standard_normal((400, 2))
    assert analysis.ridge_r2(x, y, 240, 1e-6)["test_r2_mean"] > 0.999
    noise = rng.standard_normal((400, 2))
    assert analysis.ridge_r2(x, noise, 240)["test_r2_mean"] < 0.05


def test_ridge_refuses_bad_input():
    x, y = np.zeros((10, 2)), np.zeros((10, 1))
    with pytest.raises(ValueError, match="train = 9"):
        analysis.ridge_r2(x, y, 9)
    with pytest.raises(ValueError, match="ridge = 0"):
        analysis.ridge_r2(x, y, 5, 0)
    with pytest.raises(ValueError, match="shapes"):
        analysis.ridge_r2(x, np.zeros((9, 1)), 5)


def test_state_quality_reads_the_sensors_and_checks_shapes():
    t = np.arange(200) * 0.02
    sv = 0.5 + np.sin(2 * np.pi * 1.4 * t[:, None] + np.array([0.0, np.pi, 1.5 * np.pi, 0.5 * np.pi]))
    out = analysis.state_quality(SMALL, 0, sv, sv[:, :2], warmup_steps=20)
    assert out["sensors"]["test_r2_mean"] > 0.999  # the targets are the sensor values
    assert np.isfinite(out["monitor"]["test_r2_mean"]) and out["n_steps"] == 180
    assert out["sensor_rate_r2"].shape == (4,) and out["exc_rate_hz"] > 0
    with pytest.raises(ValueError, match="n_sensors = 4"):
        analysis.state_quality(SMALL, 0, sv[:, :3], sv)
    with pytest.raises(ValueError, match="targets shape"):
        analysis.state_quality(SMALL, 0, sv, sv[:-1])
    with pytest.raises(ValueError, match="train_frac"):
        analysis.state_quality(SMALL, 0, sv, sv, train_frac=0.95)


def test_effective_coupling_is_linear_in_the_inter_population_weight():
    a = analysis.effective_coupling(SMALL, 0, duration_ms=300.0)
    b = analysis.effective_coupling(dataclasses.replace(SMALL, inter_weight_pA_per_unit=2000.0), 0,
                                    duration_ms=300.0)
    # the gains are measured with the inter-population synapses cut, so K scales with w exactly
    np.testing.assert_allclose(b["gain_hz_per_pA"], a["gain_hz_per_pA"], rtol=0, atol=0)
    np.testing.assert_allclose(b["radius"], 2.0 * a["radius"], rtol=1e-12)
    assert a["radius"] == pytest.approx(np.max(np.abs(np.linalg.eigvals(a["K"]))))
    assert a["radius"] > 0
    with pytest.raises(ValueError, match="delta_pA"):
        analysis.effective_coupling(SMALL, 0, delta_pA=-1.0)


def test_open_loop_drive_aligns_windows_with_what_the_loop_feeds_and_teaches():
    from tigrillo_lib import experiments, gaits

    d = experiments.open_loop_drive("walking", duration_s=2.0)
    assert d["sensor_values"].shape == d["targets"].shape == (100, 4)
    g = gaits.load_gait(experiments.gait_file("walking"))
    # step k's readout is taught the target of t_{k+1}
    np.testing.assert_array_equal(d["targets"], experiments.gait_targets(g, 100)[1:])
    # step 0's window is fed the sensor values of home, the next ones what the body sensed
    assert not np.array_equal(d["sensor_values"][0], d["sensor_values"][-1])
    with pytest.raises(ValueError, match="duration_s"):
        experiments.open_loop_drive("walking", duration_s=1.0)
