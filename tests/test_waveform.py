"""Cycle averages, harmonics and the left-right split of a readout's waveform error."""

from __future__ import annotations

import numpy as np
import pytest

from tigrillo_lib import metrics
from tigrillo_lib.studies import waveform

FS = 50.0


def gait(t, f, delays=(0.0, 0.5, 0.25, 0.75), offsets=(10.0, 10.0, -5.0, -5.0), h2=(0, 0, 0, 0)):
    """Four legs of one waveform (fundamental + a 3rd harmonic), each a fraction of a cycle
    late, with per-leg offsets and an optional extra 2nd harmonic per leg."""
    cols = []
    for d, o, a2 in zip(delays, offsets, h2, strict=True):
        ph = 2 * np.pi * (f * t - d)
        cols.append(o + 30.0 * np.cos(ph) + 6.0 * np.cos(3 * ph + 0.4) + a2 * np.cos(2 * ph))
    return np.stack(cols, axis=1)


def test_cycle_average_and_harmonics_recover_a_periodic_waveform():
    f = 1.37  # not a divisor of the sample rate: bins fill from many cycles
    t = np.arange(3000) / FS
    y = gait(t, f)
    w = waveform.cycle_average(y, FS, f, bins=100)
    c = waveform.harmonics(w, 5)
    assert c.shape == (6, 4)
    np.testing.assert_allclose(c[0].real, [10, 10, -5, -5], atol=0.05)
    np.testing.assert_allclose(np.abs(c[1]), 30.0, rtol=0.01)  # bins of 1/100 cycle smear little
    np.testing.assert_allclose(np.abs(c[3]), 6.0, rtol=0.05)
    np.testing.assert_allclose(np.abs(c[[2, 4, 5]]), 0.0, atol=0.1)
    # played back, the harmonics are the signal (up to the half-bin lag of the average)
    back = waveform.synthesise(c, f, FS, len(t), phase0=-0.5 / 100)
    assert np.abs(back - y).max() < 0.6
    with pytest.raises(ValueError, match="phase bins empty"):
        waveform.cycle_average(y[:20], FS, f, bins=100)
    with pytest.raises(ValueError, match="n_harmonics = 50; allowed: 1 to 49"):
        waveform.harmonics(w, 50)
    with pytest.raises(ValueError, match="freq_hz = 0"):
        waveform.cycle_average(y, FS, 0)


def test_harmonic_errors_ignore_a_common_lag_and_split_left_from_right():
    t = np.arange(2500) / FS
    target = gait(t, 1.44)
    # the readout: slightly faster, a constant lag, a 2 deg offset on FL only, an extra 2nd
    # harmonic of 4 deg on both hind legs (common) and of 3 deg on FR only (asymmetric)
    readout = gait(t + 0.05, 1.44 * 1.004, offsets=(12.0, 10.0, -5.0, -5.0), h2=(0, 3, 4, 4))
    r = waveform.harmonic_errors(readout, target, FS, n_harmonics=4, bins=50)
    assert r["f_readout_hz"] / r["f_target_hz"] == pytest.approx(1.004, rel=2e-4)
    e = r["error"]
    np.testing.assert_allclose(e[0].real, [2, 0, 0, 0], atol=0.05)
    np.testing.assert_allclose(np.abs(e[1]), 0.0, atol=0.2)  # the lag is aligned away
    np.testing.assert_allclose(np.abs(e[2]), [0, 3, 4, 4], atol=0.2)
    common, asym = waveform.left_right_split(e)
    np.testing.assert_allclose(common + asym, e)
    np.testing.assert_allclose(np.abs(common[2]), [1.5, 1.5, 4, 4], atol=0.2)
    np.testing.assert_allclose(np.abs(asym[2]), [1.5, 1.5, 0, 0], atol=0.2)
    np.testing.assert_allclose(asym[0].real, [1, -1, 0, 0], atol=0.05)
    # the error put back on the target gives the (aligned) readout's harmonics
    np.testing.assert_allclose(waveform.with_error(r["target"], e), r["readout"], atol=1e-9)
    with pytest.raises(ValueError, match=r"shape \[H \+ 1, 4\]"):
        waveform.left_right_split(e[:, :3])
    with pytest.raises(ValueError, match="readout has 3 legs and target 4"):
        waveform.harmonic_errors(readout[:, :3], target, FS)


def test_heading_change_of_an_arc_and_of_a_straight_line():
    s = np.linspace(0.0, np.pi / 2, 400)  # a quarter circle, counter-clockwise
    arc = np.stack([np.sin(s), 1 - np.cos(s)], axis=1)
    # 20 windows, 19 steps between their means: from the first step's direction to the last's
    # the arc turns through 18 of the 20 windows
    assert metrics.heading_change_deg(arc, 20) == pytest.approx(90.0 * 18 / 20, abs=0.5)
    assert metrics.heading_change_deg(arc[::-1], 20) == pytest.approx(-90.0 * 18 / 20, abs=0.5)
    line = np.stack([np.linspace(0, 3, 400), np.zeros(400)], axis=1)
    assert metrics.heading_change_deg(line, 20) == pytest.approx(0.0, abs=1e-9)
    turns = np.linspace(0.0, 4 * np.pi, 2000)  # two full circles: 720 deg, unwrapped
    circles = np.stack([np.sin(turns), 1 - np.cos(turns)], axis=1)
    assert metrics.heading_change_deg(circles, 10) == pytest.approx(720.0 * 198 / 200, abs=0.5)
    with pytest.raises(ValueError, match="at least three windows"):
        metrics.heading_change_deg(line[:50], 20)


def test_phase_path_reads_a_lead_a_frequency_error_and_unwraps():
    f = 1.44
    t = np.arange(1400) / FS  # 28 s, 40 whole cycles
    y = gait(t, f)
    ahead = gait(t + 30.0 / 360.0 / f, f)  # the same gait a twelfth of a cycle early
    p = waveform.phase_path(ahead, y, FS, f)
    assert p.shape == (40,)
    # (a cycle is not a whole number of samples: its harmonics leak a little)
    np.testing.assert_allclose(p, 30.0, atol=0.1)
    np.testing.assert_allclose(waveform.phase_path(y, ahead, FS, f), -30.0, atol=0.1)
    # 2 % slow: it falls 7.2 degrees a cycle behind, past -180 without a jump
    slow = gait(t * 0.98, f)
    p = waveform.phase_path(slow, y, FS, f)
    assert np.polyfit(np.arange(40), p, 1)[0] == pytest.approx(-0.02 * 360.0, abs=0.02)
    np.testing.assert_allclose(np.diff(p), -0.02 * 360.0, atol=0.6)  # leakage, cycle by cycle
    assert p[-1] < -250.0
    with pytest.raises(ValueError, match="hold 1 whole cycle"):
        waveform.phase_path(y[:50], y[:50], FS, f)
    with pytest.raises(ValueError, match="readout has shape"):
        waveform.phase_path(y[:, :3], y, FS, f)


def test_on_phase_path_keeps_the_waveform_and_takes_the_timing():
    f = 1.44
    t = np.arange(1400) / FS
    y = gait(t, f)
    # a constant path is the target shifted (the cycle average's bins smear a little)
    shifted = waveform.on_phase_path(y, FS, f, np.full(40, 45.0))
    assert np.abs(shifted - gait(t + 45.0 / 360.0 / f, f)).max() < 0.5  # of 30-degree swings
    np.testing.assert_allclose(waveform.on_phase_path(y, FS, f, np.zeros(40)), y, atol=0.5)
    # a wandering path comes back from the copy it made
    path = 40.0 * np.sin(np.arange(40) / 6.0) + 2.0 * np.arange(40)
    copy = waveform.on_phase_path(y, FS, f, path)
    np.testing.assert_allclose(waveform.phase_path(copy, y, FS, f), path, atol=3.0)
    # the copy's NRMSE is all timing: zero with the lag of each window, not with one lag
    assert metrics.windowed_nrmse(copy, y, FS, window_cycles=3.0, freq_hz=f).value < 0.1
    assert metrics.phase_aligned_nrmse(copy, y, FS).value > 0.35  # fails the criterion
    with pytest.raises(ValueError, match=r"one phase per whole cycle, shape \(40,\); got shape \(39,\)"):
        waveform.on_phase_path(y, FS, f, path[:-1])
    with pytest.raises(ValueError, match="phase_deg must be finite"):
        waveform.on_phase_path(y, FS, f, np.full(40, np.nan))
