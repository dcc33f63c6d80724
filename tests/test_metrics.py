"""Tests of tigrillo_lib.metrics on synthetic signals of known frequency, phase and noise."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tigrillo_lib import metrics as M

FS = 50.0
F0 = 1.44


def _gait(T=1500, f=F0, lags_deg=(0.0, 180.0, 270.0, 90.0), amp=(30, 30, 20, 20), t0=0.0,
          harmonic=0.3):
    """Four legs, each lagging FL by lags_deg, with a second harmonic (a gait-like waveform)."""
    t = t0 + np.arange(T) / FS
    cols = []
    for lag, a in zip(lags_deg, amp, strict=True):
        ph = 2 * np.pi * f * t - np.radians(lag)
        cols.append(a * (np.cos(ph) + harmonic * np.cos(2 * ph + 0.7)) + 10.0)
    return np.column_stack(cols)


@pytest.mark.parametrize("f", [0.8, 1.427, 1.44, 2.5])
def test_dominant_frequency_within_half_a_percent_over_30_s(f):
    rng = np.random.default_rng(1)
    t = np.arange(1500) / FS  # 30 s at 50 Hz: plain FFT bins are 0.033 Hz apart
    x = 20 * np.cos(2 * np.pi * f * t + 0.4) + 5.0
    assert M.dominant_frequency_hz(x, FS) == pytest.approx(f, rel=1e-4)
    noisy = x + rng.normal(0, 20 / np.sqrt(2), x.shape)  # SNR 1
    assert M.dominant_frequency_hz(noisy, FS) == pytest.approx(f, rel=5e-3)


def test_dominant_frequency_per_channel_harmonics_and_flat():
    x = _gait()
    f = M.dominant_frequency_hz(x, FS)
    assert f.shape == (4,) and np.allclose(f, F0, rtol=1e-3)
    flat = np.column_stack([x[:, 0], np.full(1500, 3.0), np.full(1500, 1e6 + 0.1)])
    got = M.dominant_frequency_hz(flat, FS)
    assert got[0] == pytest.approx(F0, rel=1e-3) and np.isnan(got[1:]).all()
    # a band excludes the fundamental: the harmonic is found
    assert M.dominant_frequency_hz(x[:, 0], FS, f_min_hz=2.0) == pytest.approx(2 * F0, rel=1e-3)


def test_phase_difference_known_lags():
    x = _gait(lags_deg=(0.0, 180.0, 270.0, 90.0))
    for j, want in ((1, 180.0), (2, 270.0), (3, 90.0)):
        assert M.phase_difference_deg(x[:, 0], x[:, j], FS) == pytest.approx(want, abs=0.5)
    # a delayed copy: b(t) = a(t - d) lags by 360 f d
    t = np.arange(1500) / FS
    a = np.cos(2 * np.pi * F0 * t)
    b = np.cos(2 * np.pi * F0 * (t - 0.1))
    assert M.phase_difference_deg(a, b, FS) == pytest.approx(360 * F0 * 0.1, abs=0.1)
    assert M.phase_difference_deg(b, a, FS) == pytest.approx(360 - 360 * F0 * 0.1, abs=0.1)
    assert M.phase_difference_deg(a, a, FS) == pytest.approx(0.0, abs=1e-6) or \
        M.phase_difference_deg(a, a, FS) > 359.99


def test_gait_phase_relations_walking_and_bounding_with_noise():
    rng = np.random.default_rng(2)
    walk = _gait(lags_deg=(0, 180, 270, 90)) + rng.normal(0, 5, (1500, 4))
    rel = M.gait_phase_relations(walk, FS)
    assert set(rel) == {"FL-FR", "FL-HL", "FL-HR"}
    assert rel["FL-FR"] == pytest.approx(180, abs=3)
    assert rel["FL-HL"] == pytest.approx(270, abs=3)
    assert rel["FL-HR"] == pytest.approx(90, abs=3)
    bound = _gait(lags_deg=(0, 0, 200, 200))
    rb = M.gait_phase_relations(bound, FS)
    assert M.circular_distance_deg(rb["FL-FR"], 0.0) < 1.0
    assert rb["FL-HL"] == pytest.approx(200, abs=1)


def test_nrmse_is_zero_for_a_phase_shifted_copy():
    target = _gait(T=1500)
    shifted = _gait(T=1500, t0=-0.14)  # the readout runs 7 steps behind the target
    res = M.phase_aligned_nrmse(shifted, target, FS)
    assert res.lag_steps == pytest.approx(7, abs=0.01) and res.lag_s == pytest.approx(0.14, abs=2e-4)
    assert res.value < 1e-3 and res.per_leg.shape == (4,)
    exact = M.phase_aligned_nrmse(shifted, target, FS, subsample=False)
    assert exact.lag_steps == 7 and exact.value < 1e-12
    # a fractional shift (2.89 steps) is aligned too, not left at the nearest whole step
    frac = _gait(T=1500, t0=-2.89 / FS)
    got = M.phase_aligned_nrmse(frac, target, FS)
    assert got.lag_steps == pytest.approx(2.89, abs=0.05) and got.value < 0.01
    assert M.phase_aligned_nrmse(frac, target, FS, subsample=False).value > 0.02
    # without alignment the error is large: the test can fail
    raw = np.sqrt(np.mean((shifted - target) ** 2, axis=0)) / target.std(axis=0)
    assert raw.mean() > 0.5


def test_nrmse_known_noise_level_and_norms():
    rng = np.random.default_rng(3)
    target = _gait()
    noisy = target + rng.normal(0, 1.0, target.shape) * target.std(axis=0) * 0.2
    res = M.phase_aligned_nrmse(noisy, target, FS)
    assert abs(res.lag_steps) < 0.1
    assert res.value == pytest.approx(0.2, rel=0.05)
    rr = M.phase_aligned_nrmse(noisy, target, FS, norm="range")
    assert rr.value < res.value  # range > std
    # a constant readout (the mean) has NRMSE 1 by the std
    mean_only = np.broadcast_to(target.mean(axis=0), target.shape)
    flat = M.phase_aligned_nrmse(mean_only, target, FS)
    assert flat.lag_steps == 0 and flat.value == pytest.approx(1.0, rel=1e-9)


def test_nrmse_one_shift_counts_wrong_leg_phases_per_leg_does_not():
    target = _gait(lags_deg=(0, 180, 270, 90))
    wrong = _gait(lags_deg=(0, 150, 270, 90))  # FR 30 degrees off
    one = M.phase_aligned_nrmse(wrong, target, FS)
    per = M.phase_aligned_nrmse(wrong, target, FS, per_leg=True)
    assert one.value > 0.15 and one.per_leg[1] > 0.3  # one shift cannot fit FR's wrong phase
    assert per.per_leg.max() < 0.01 and per.lag_steps.shape == (4,)
    assert per.lag_steps[0] == pytest.approx(0, abs=0.01)
    assert per.lag_steps[1] == pytest.approx(-30 / 360 / F0 * FS, abs=0.05)  # FR runs ahead


def test_windowed_nrmse_forgives_slow_drift_but_not_wrong_waveforms_or_phases():
    T = 1500  # 30 s
    target = _gait(T=T)
    # the same gait 2 % off in frequency (inside the 5 % tolerance): one lag over 30 s charges
    # it for 0.6 cycles of drift (1.3, worse than the mean's 1), windows of 3 cycles do not
    drift = _gait(T=T, f=1.02 * F0)
    assert M.phase_aligned_nrmse(drift, target, FS).value > 1.2
    w = M.windowed_nrmse(drift, target, FS)
    # what is left is the drift inside one window: 2 % of 3 cycles, a phase error uniform over
    # +-0.03 cycles around the aligned centre, RMS 2 pi 0.06 / sqrt(12) rad for a sinusoid
    assert w.value == pytest.approx(2 * np.pi * 0.06 / np.sqrt(12), rel=0.15) and w.worst < 0.15
    assert w.window_samples == round(3 * FS / F0) and w.per_window.shape == (T // w.window_samples,)
    # the lag follows the drift: later windows need larger shifts
    assert np.ptp(w.lag_s) > 0.1
    # wrong phase relations between legs still count (one lag for all legs per window)
    wrong = _gait(T=T, lags_deg=(0, 150, 270, 90))
    assert M.windowed_nrmse(wrong, target, FS).value > 0.15
    # noise is noise: a readout of the mean scores 1 (windows are not whole cycles: about 1),
    # white noise more
    mean_only = np.broadcast_to(target.mean(axis=0), target.shape)
    assert M.windowed_nrmse(mean_only, target, FS).value == pytest.approx(1.0, abs=1e-3)
    rng = np.random.default_rng(5)
    assert M.windowed_nrmse(rng.normal(size=target.shape) * target.std(axis=0) + target.mean(axis=0),
                            target, FS).value > 1.2
    # a copy is perfect
    assert M.windowed_nrmse(target, target, FS).value < 1e-12


def test_windowed_nrmse_bad_input():
    target = _gait(T=500)
    with pytest.raises(ValueError, match="window_cycles = 0.5; allowed: a number >= 1"):
        M.windowed_nrmse(target, target, FS, window_cycles=0.5)
    with pytest.raises(ValueError, match="shorter than one window"):
        M.windowed_nrmse(target[:60], target[:60], FS, window_cycles=3.0, freq_hz=F0)
    with pytest.raises(ValueError, match="freq_hz = -1"):
        M.windowed_nrmse(target, target, FS, freq_hz=-1.0)
    with pytest.raises(ValueError, match="same shape"):
        M.windowed_nrmse(target, target[:, :3], FS)


def test_cycles_to_recover():
    T = 3000  # 60 s
    walk = _gait(T=T)
    ref = M.gait_reference(walk[:1000], FS)
    assert ref.freq_hz == pytest.approx(F0, rel=1e-3)
    sig = walk.copy()
    rng = np.random.default_rng(4)
    # disturbed 20-30 s (noise, legs scrambled), then a wrong gait until 35 s, then walking again
    sig[1000:1500] = rng.normal(10, 20, (500, 4))
    sig[1500:1750] = _gait(T=250, lags_deg=(0, 0, 0, 0))
    c = M.cycles_to_recover(sig, FS, disturbance_end_s=30.0, reference=ref)
    assert c is not None
    assert 5.0 * F0 - 1.5 <= c <= 5.0 * F0 + 1.5  # back 5 s (7.2 cycles) after the end
    # right after a clean disturbance end it is 0 cycles
    assert M.cycles_to_recover(walk, FS, 30.0, ref) == 0.0
    # never recovers: a stopped robot, or a different gait
    stopped = walk.copy()
    stopped[1500:] = 10.0
    assert M.cycles_to_recover(stopped, FS, 30.0, ref) is None
    bound = _gait(T=T, lags_deg=(0, 0, 180, 180))
    assert M.cycles_to_recover(bound, FS, 30.0, ref) is None
    # the same function measures cycles to switch gait with the new gait's reference
    assert M.cycles_to_recover(bound, FS, 30.0, M.gait_reference(bound, FS)) == 0.0


def test_gait_deviation_reads_each_condition_of_the_recovery():
    walk = _gait(T=3000)
    ref = M.gait_reference(walk[:1000], FS)
    win = slice(1500, 1500 + int(round(3 * FS / F0)))  # the 3-cycle window cycles_to_recover uses
    same = M.gait_deviation(walk[win], FS, ref)
    assert same.amplitude_min_frac == pytest.approx(1.0, abs=0.02)
    assert abs(same.freq_err_rel) < 0.01 and same.phase_dev_max_deg < 2.0
    # smaller and faster (a second limit cycle), phase relations kept
    small_fast = _gait(T=3000, f=1.1 * F0, amp=(15, 15, 10, 10))
    d = M.gait_deviation(small_fast[win], FS, ref)
    assert d.amplitude_min_frac == pytest.approx(0.5, abs=0.02)
    assert d.freq_err_rel == pytest.approx(0.1, abs=0.01) and d.phase_dev_max_deg < 5.0
    # another gait: the hind legs half a cycle off (HL 270 -> 90, HR 90 -> 270)
    bound = M.gait_deviation(_gait(T=3000, lags_deg=(0, 180, 90, 270))[win], FS, ref)
    assert bound.phase_dev_max_deg == pytest.approx(180.0, abs=2.0)
    # a flat FL leg has no frequency: NaN readings, and cycles_to_recover counts no match
    flat = walk[win].copy()
    flat[:, 0] = 10.0
    d = M.gait_deviation(flat, FS, ref)
    assert d.amplitude_min_frac == 0.0 and np.isnan(d.freq_err_rel) and np.isnan(d.phase_dev_max_deg)
    assert not M._matches(flat, FS, ref, 30.0, 0.1, 0.0)
    assert M._matches(walk[win], FS, ref, 30.0, 0.1, 0.5)
    assert not M._matches(small_fast[win], FS, ref, 30.0, 0.05, 0.4)  # the frequency misses
    assert M._matches(small_fast[win], FS, ref, 30.0, 0.15, 0.4)


def test_distance_and_ratio():
    pos = np.array([[0.0, 0.0, 0.1], [0.5, 0.0, 0.1], [3.0, 4.0, 0.2]])
    assert M.distance_travelled(pos) == pytest.approx(5.0)
    assert M.distance_ratio(2.0, 4.0) == 0.5
    assert np.allclose(M.distance_ratio([1.0, 3.0], [2.0, 2.0]), [0.5, 1.5])
    with pytest.raises(ValueError, match="open_loop"):
        M.distance_ratio(1.0, 0.0)
    with pytest.raises(ValueError, match="positions"):
        M.distance_travelled(np.zeros((1, 3)))


def test_path_length_is_stride_averaged():
    t = np.arange(400) / 50.0
    k = 35  # samples per cycle
    sway = 0.05 * np.sin(2 * np.pi * t * 50.0 / k)  # one side-to-side sway per cycle
    straight = np.column_stack([0.4 * t, sway])
    n = len(t) // k
    # a straight walk: the path is its displacement between the first and last cycle means
    assert M.path_length(straight, k) == pytest.approx(0.4 * (n - 1) * k / 50.0, rel=1e-9)
    # the sway does not count: without averaging it would add to the length
    raw = np.hypot(*np.diff(straight, axis=0).T).sum()
    assert raw > 1.05 * M.path_length(straight, k)
    # a circle walked once in 50 cycles: 49 of its 50 arcs between cycle means (a cycle's mean
    # sits a hair inside the circle), while the displacement is ~0
    a = 2 * np.pi * np.arange(50 * k) / (50 * k)
    circle = np.column_stack([np.cos(a), np.sin(a), np.zeros_like(a)])
    assert M.path_length(circle, k) == pytest.approx(2 * np.pi * 49 / 50, rel=0.002)
    assert M.distance_travelled(circle) < 0.01
    with pytest.raises(ValueError, match="samples_per_cycle = 0"):
        M.path_length(straight, 0)
    with pytest.raises(ValueError, match="two windows"):
        M.path_length(straight[:50], k)
    with pytest.raises(ValueError, match="shape"):
        M.path_length(np.zeros(10), 2)


def test_distance_along_start_heading():
    t = np.arange(400) / 50.0
    k = 35
    sway = 0.05 * np.sin(2 * np.pi * t * 50.0 / k)
    # a straight walk at 30 degrees from x, swaying across its heading: its whole displacement
    # counts, whatever the heading, while the forward distance along x counts only cos(30)
    a = np.radians(30.0)
    along, across = 0.4 * t, sway
    walk = np.column_stack([along * np.cos(a) - across * np.sin(a),
                            along * np.sin(a) + across * np.cos(a)])
    d = walk[-1] - walk[0]
    assert M.distance_along_start_heading(walk, k) == pytest.approx(np.hypot(*d), rel=1e-3)
    assert walk[-1, 0] - walk[0, 0] < 0.9 * M.distance_along_start_heading(walk, k)
    # the same walk played backwards starts along the opposite heading: positive again
    assert M.distance_along_start_heading(walk[::-1], k) == pytest.approx(np.hypot(*d), rel=1e-3)
    # a robot that turns back and ends behind its start: negative
    back = np.concatenate([np.linspace(0, 1, 100), np.linspace(1, -2, 300)])
    assert M.distance_along_start_heading(np.column_stack([back, 0 * back]), 20) == -2.0
    # a quarter turn: only the leg along the start heading counts
    turn = np.vstack([np.column_stack([np.linspace(0, 2, 200), np.zeros(200)]),
                      np.column_stack([np.full(200, 2.0), np.linspace(0, 3, 200)])])
    assert M.distance_along_start_heading(turn, 20) == pytest.approx(2.0, rel=1e-9)
    with pytest.raises(ValueError, match="no start heading"):
        M.distance_along_start_heading(np.zeros((100, 2)), 20)
    with pytest.raises(ValueError, match="distance_along_start_heading needs at least two"):
        M.distance_along_start_heading(walk[:40], k)


def test_linear_fit():
    c = np.linspace(0, 1, 6)
    fit = M.linear_fit(c, 1.0 + 0.8 * c)
    assert fit.slope == pytest.approx(0.8) and fit.intercept == pytest.approx(1.0)
    assert fit.r2 == pytest.approx(1.0) and fit.monotonic
    bumpy = M.linear_fit(c, 1.0 + 0.8 * c + np.array([0, 0.3, 0, 0, 0, 0]))
    assert not bumpy.monotonic and bumpy.r2 < 1.0


def test_summarise_over_seeds():
    df = pd.DataFrame({
        "seed": [0, 1, 2, 0, 1, 2],
        "alpha": [10, 10, 10, 50, 50, 50],
        "nrmse": [0.1, 0.2, np.nan, 0.3, 0.4, 0.5],
        "freq_err": [0.01, 0.02, 0.03, 0.0, 0.0, 0.0],
    })
    s = M.summarise_over_seeds(df, by=["alpha"], thresholds={"nrmse": ("<=", 0.3)})
    row = s[(s.alpha == 10) & (s.metric == "nrmse")].iloc[0]
    assert row["n"] == 3 and row["n_valid"] == 2
    assert row["mean"] == pytest.approx(0.15) and row["std"] == pytest.approx(np.std([0.1, 0.2], ddof=1))
    assert row["n_pass"] == 2
    row50 = s[(s.alpha == 50) & (s.metric == "nrmse")].iloc[0]
    assert row50["n_pass"] == 1 and row50["frac_pass"] == pytest.approx(1 / 3)
    assert set(s.metric) == {"nrmse", "freq_err"}  # seed and alpha are not metrics
    with pytest.raises(ValueError, match="group"):
        M.summarise_over_seeds(df, by=["gait"])
    with pytest.raises(ValueError, match="threshold"):
        M.summarise_over_seeds(df, thresholds={"nrmse": ("==", 1)})


def test_bad_shapes_and_short_signals():
    with pytest.raises(ValueError, match="samples"):
        M.dominant_frequency_hz(np.ones(5), FS)
    with pytest.raises(ValueError, match="fs"):
        M.dominant_frequency_hz(np.ones(100), 0.0)
    with pytest.raises(ValueError, match="shape"):
        M.dominant_frequency_hz(np.ones((10, 10, 10)), FS)
    with pytest.raises(ValueError, match="NaN"):
        M.dominant_frequency_hz(np.r_[np.ones(50), np.nan], FS)
    with pytest.raises(ValueError, match=r"\[T, 4\]"):
        M.gait_phase_relations(np.ones((100, 3)), FS)
    with pytest.raises(ValueError, match="same shape"):
        M.phase_aligned_nrmse(np.ones((100, 4)), np.ones((90, 4)), FS)
    with pytest.raises(ValueError, match="too short"):
        M.phase_aligned_nrmse(_gait(T=40), _gait(T=40), FS, max_lag_s=0.6)
    with pytest.raises(ValueError, match="norm"):
        M.phase_aligned_nrmse(_gait(), _gait(), FS, norm="max")
    with pytest.raises(ValueError, match="equal length"):
        M.phase_difference_deg(np.ones(100), np.ones(90), FS)
    ref = M.gait_reference(_gait(), FS)
    with pytest.raises(ValueError, match="disturbance_end_s"):
        M.cycles_to_recover(_gait(), FS, 100.0, ref)
    with pytest.raises(ValueError, match="hop_cycles"):
        M.cycles_to_recover(_gait(), FS, 1.0, ref, hop_cycles=0.0)


def test_circular_distance():
    assert M.circular_distance_deg(350.0, 10.0) == pytest.approx(20.0)
    assert M.circular_distance_deg(0.0, 180.0) == pytest.approx(180.0)
    assert np.allclose(M.circular_distance_deg([359.0, 90.0], [1.0, 450.0]), [2.0, 0.0])
