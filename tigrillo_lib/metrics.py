"""Measurements of SPEC §6 ("what works means"), on recorded signals only: no simulation here.

Signals are arrays ``[T]`` or ``[T, C]`` sampled at ``fs`` Hz (the loop's 50 Hz), legs in the
order [FL, FR, HL, HR]. Conventions, each a choice recorded here and in the notebooks:

- Frequency: the peak of the Hann-windowed, mean-removed, zero-padded (8x) FFT magnitude,
  refined by a parabola through the log magnitudes of the peak bin and its neighbours. On a
  30 s window at 50 Hz the plain bin spacing is 0.033 Hz (2.3 % of 1.44 Hz); the refined peak
  of a clean sine is within 0.01 %, and within 0.5 % with noise at SNR 1 (tested).
- Phase difference ``phase_difference_deg(a, b)``: how far b lags a, in degrees in [0, 360),
  at one frequency (default: a's dominant frequency), from the cross-spectrum
  ``angle(A(f) conj(B(f)))`` of the windowed signals. So b(t) = a(t - d) gives
  ``360 f d mod 360``; FL-FR of a walking gait is near 180, of a bound near 0. This is the
  lag convention of the paper's eq. 3 (po_FR: "FR lags FL by po").
- NRMSE ``phase_aligned_nrmse``: the readout is shifted against the target by the lag that
  maximises their cross-correlation (one shift for all legs by default, so that wrong phase
  relations between legs still count as error; ``per_leg=True`` aligns each leg alone and
  measures waveform only), then ``RMSE / std(target)`` per leg over the overlap (SPEC §6 names
  NRMSE without its normaliser: by the std, 0 is perfect and 1 is as good as predicting the
  mean; ``norm="range"`` divides by max - min instead), averaged over legs.
- Windowed NRMSE ``windowed_nrmse``: the same, on consecutive windows of a few target cycles,
  each aligned by its own lag; the mean over windows. One lag over a whole 30 s free run
  charges a readout for slow phase drift: a perfect gait 2 % off in frequency (inside the 5 %
  frequency tolerance) drifts 0.6 cycles in 30 s and scores 1.3, worse than a readout of the
  mean. Per window (3 cycles) it scores 0.11 (tested): the window measures the waveform and
  the legs' phase relations, not the drift.
- Recovery ``cycles_to_recover``: after a disturbance, sliding windows of a few reference
  cycles; the gait is back at the first window (held for ``hold_windows`` windows) whose
  frequency, phase relations and amplitude are within tolerance of a reference measured on
  undisturbed gait; the answer is in reference cycles from the disturbance's end.
  ``gait_deviation`` gives the three readings of one window (amplitude, frequency, phase
  relations), to see which condition a window misses.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np
import pandas as pd

from tigrillo_lib import cpg
from tigrillo_lib.infra.cache import family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("metrics", 1)

__all__ = [
    "LEGS",
    "PHASE_PAIRS",
    "dominant_frequency_hz",
    "phase_difference_deg",
    "gait_phase_relations",
    "circular_distance_deg",
    "NRMSEResult",
    "phase_aligned_nrmse",
    "WindowedNRMSE",
    "windowed_nrmse",
    "GaitReference",
    "gait_reference",
    "GaitDeviation",
    "gait_deviation",
    "cycles_to_recover",
    "distance_travelled",
    "path_length",
    "heading_change_deg",
    "distance_along_start_heading",
    "distance_ratio",
    "LinearFit",
    "linear_fit",
    "summarise_over_seeds",
]

LEGS = cpg.LEGS
#: The phase relations reported for a gait: FL against each other leg.
PHASE_PAIRS = (("FL", "FR"), ("FL", "HL"), ("FL", "HR"))
_MIN_SAMPLES = 16


# --------------------------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------------------------


def _check_fs(fs: float) -> float:
    if not (isinstance(fs, int | float | np.floating) and math.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be a finite sampling rate > 0 Hz, got {fs!r}")
    return float(fs)


def _as_2d(signal, name: str, min_samples: int = _MIN_SAMPLES) -> tuple[np.ndarray, bool]:
    """``signal`` as a float ``[T, C]`` array, and whether it was 1-D."""
    x = np.asarray(signal, dtype=np.float64)
    if x.ndim not in (1, 2):
        raise ValueError(f"{name} must have shape [T] or [T, C], got {x.shape}")
    one_d = x.ndim == 1
    x = x[:, None] if one_d else x
    if x.shape[0] < min_samples:
        raise ValueError(f"{name} has {x.shape[0]} samples; at least {min_samples} are needed")
    if x.shape[1] < 1:
        raise ValueError(f"{name} has no channels: shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{name} contains NaN or inf")
    return x, one_d


def _legs(signals, name: str) -> np.ndarray:
    x, one_d = _as_2d(signals, name)
    if one_d or x.shape[1] != len(LEGS):
        raise ValueError(f"{name} must have shape [T, 4] (legs {LEGS}), got {np.shape(signals)}")
    return x


# --------------------------------------------------------------------------------------------
# frequency and phase
# --------------------------------------------------------------------------------------------


def dominant_frequency_hz(
    signal,
    fs: float,
    f_min_hz: float = 0.2,
    f_max_hz: float | None = None,
    pad_factor: int = 8,
):
    """The FFT-peak frequency of each channel (Hz), refined as the module docstring says.

    signal: ``[T]`` (returns a float) or ``[T, C]`` (returns ``[C]``). The peak is searched in
    ``[f_min_hz, f_max_hz]`` (default up to Nyquist); ``f_min_hz`` keeps slow drift out. A
    constant channel has no frequency: NaN.
    """
    fs = _check_fs(fs)
    x, one_d = _as_2d(signal, "signal")
    if not (isinstance(pad_factor, int) and pad_factor >= 1):
        raise ValueError(f"pad_factor must be an int >= 1, got {pad_factor!r}")
    f_max_hz = fs / 2 if f_max_hz is None else f_max_hz
    if not (0 <= f_min_hz < f_max_hz <= fs / 2):
        raise ValueError(
            f"need 0 <= f_min_hz < f_max_hz <= fs/2 = {fs / 2}, got {f_min_hz}, {f_max_hz}"
        )
    T = x.shape[0]
    flat = np.ptp(x, axis=0) <= 1e-12 * np.maximum(1.0, np.abs(x).max(axis=0))
    x = x - x.mean(axis=0)
    nfft = 1 << int(math.ceil(math.log2(T * pad_factor)))
    mag = np.abs(np.fft.rfft(x * np.hanning(T)[:, None], n=nfft, axis=0))
    freqs = np.fft.rfftfreq(nfft, d=1.0 / fs)
    band = np.flatnonzero((freqs >= f_min_hz) & (freqs <= f_max_hz))
    if band.size < 3:
        raise ValueError(
            f"the band [{f_min_hz}, {f_max_hz}] Hz holds {band.size} FFT bins; "
            "use a longer signal or a wider band"
        )
    out = np.full(x.shape[1], np.nan)
    for c in range(x.shape[1]):
        if flat[c]:
            continue
        i = int(np.argmax(mag[band, c]))
        k = band[i]
        delta = 0.0
        if 0 < i < band.size - 1:
            la, lb, lc = np.log(mag[k - 1 : k + 2, c] + 1e-300)
            den = la - 2 * lb + lc
            if den < 0:
                delta = float(np.clip(0.5 * (la - lc) / den, -0.5, 0.5))
        out[c] = (k + delta) * fs / nfft
    return float(out[0]) if one_d else out


def _spectrum_at(x: np.ndarray, fs: float, f_hz: float) -> np.ndarray:
    """Windowed, mean-removed DFT of each column of ``x[T, C]`` at frequency ``f_hz``."""
    T = x.shape[0]
    t = np.arange(T) / fs
    w = np.hanning(T)[:, None]
    return ((x - x.mean(axis=0)) * w * np.exp(-2j * np.pi * f_hz * t)[:, None]).sum(axis=0)


def _wrap360(deg):
    deg = np.mod(deg, 360.0)
    return np.where(deg >= 360.0, deg - 360.0, deg)


def phase_difference_deg(a, b, fs: float, freq_hz: float | None = None) -> float:
    """How far ``b`` lags ``a`` (degrees, [0, 360)) at ``freq_hz`` (default: a's dominant one).

    a, b: ``[T]`` signals of the same length. NaN if a is flat (no frequency).
    """
    fs = _check_fs(fs)
    a2, a1 = _as_2d(a, "a")
    b2, b1 = _as_2d(b, "b")
    if not (a1 and b1) or a2.shape != b2.shape:
        raise ValueError(f"a and b must be 1-D of equal length, got {np.shape(a)}, {np.shape(b)}")
    f = dominant_frequency_hz(a2[:, 0], fs) if freq_hz is None else float(freq_hz)
    if not math.isfinite(f):
        return float("nan")
    if not 0 < f < fs / 2:
        raise ValueError(f"freq_hz must be in (0, fs/2 = {fs / 2}), got {f}")
    A, B = _spectrum_at(np.column_stack([a2[:, 0], b2[:, 0]]), fs, f)
    return float(_wrap360(np.degrees(np.angle(A * np.conj(B)))))


def gait_phase_relations(signals, fs: float, freq_hz: float | None = None) -> dict[str, float]:
    """Phase lags FL-FR, FL-HL, FL-HR (degrees, [0, 360)) of ``signals[T, 4]``.

    All three at one frequency: ``freq_hz`` or FL's dominant frequency.
    """
    fs = _check_fs(fs)
    x = _legs(signals, "signals")
    f = dominant_frequency_hz(x[:, 0], fs) if freq_hz is None else float(freq_hz)
    if not math.isfinite(f):
        return {f"{p}-{q}": float("nan") for p, q in PHASE_PAIRS}
    S = _spectrum_at(x, fs, f)
    lag = _wrap360(np.degrees(np.angle(S[0] * np.conj(S[1:]))))
    return {f"{p}-{q}": float(v) for (p, q), v in zip(PHASE_PAIRS, lag, strict=True)}


def circular_distance_deg(a, b):
    """The circular distance of angles a and b (degrees), in [0, 180]; arrays broadcast."""
    d = np.abs(_wrap360(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)))
    return np.minimum(d, 360.0 - d)


_circ_dist_deg = circular_distance_deg  # the name experiments.py first used


# --------------------------------------------------------------------------------------------
# closed-loop error
# --------------------------------------------------------------------------------------------


class NRMSEResult(NamedTuple):
    """``value`` (mean over legs), ``per_leg[C]``, the lag used (steps, maybe fractional; s)."""

    value: float
    per_leg: np.ndarray
    lag_steps: float | np.ndarray
    lag_s: float | np.ndarray


def _shifted(r: np.ndarray, t: np.ndarray, lag: int) -> tuple[np.ndarray, np.ndarray]:
    """Overlap of readout and target with ``r[i + lag]`` against ``t[i]`` (integer lag)."""
    if lag >= 0:
        return r[lag:], t[: t.shape[0] - lag]
    return r[: r.shape[0] + lag], t[-lag:]


def _aligned(r: np.ndarray, t: np.ndarray, lag: float) -> tuple[np.ndarray, np.ndarray]:
    """``r(i + lag)`` (linear interpolation for a fractional lag) against ``t[i]``, 1-D."""
    idx = np.arange(t.shape[0], dtype=np.float64)
    pos = idx + lag
    ok = (pos >= 0) & (pos <= idx[-1])
    return np.interp(pos[ok], idx, r), t[ok]


def _corr_by_lag(r: np.ndarray, t: np.ndarray, max_lag: int) -> tuple[np.ndarray, np.ndarray]:
    """Pearson correlation of each column, for lags -max_lag..max_lag: ``(lags, corr[L, C])``."""
    lags = np.arange(-max_lag, max_lag + 1)
    corr = np.empty((lags.size, r.shape[1]))
    for i, lag in enumerate(lags):
        a, b = _shifted(r, t, int(lag))
        a = a - a.mean(axis=0)
        b = b - b.mean(axis=0)
        den = np.sqrt((a * a).sum(axis=0) * (b * b).sum(axis=0))
        corr[i] = np.where(den > 0, (a * b).sum(axis=0) / np.where(den > 0, den, 1.0), 0.0)
    corr[:, (np.ptp(r, axis=0) == 0) | (np.ptp(t, axis=0) == 0)] = 0.0  # flat: no correlation
    return lags, corr


def _best_lag(lags: np.ndarray, score: np.ndarray, subsample: bool) -> float:
    """The lag of the largest score (ties: smallest |lag|), parabola-refined if ``subsample``."""
    top = np.flatnonzero(score == score.max())
    i = int(top[np.argmin(np.abs(lags[top]))])
    lag = float(lags[i])
    if subsample and 0 < i < lags.size - 1:
        lo, mid, hi = score[i - 1 : i + 2]
        den = lo - 2 * mid + hi
        if den < 0:
            lag += float(np.clip(0.5 * (lo - hi) / den, -0.5, 0.5))
    return lag


def phase_aligned_nrmse(
    readout,
    target,
    fs: float,
    max_lag_s: float | None = None,
    per_leg: bool = False,
    norm: str = "std",
    subsample: bool = True,
) -> NRMSEResult:
    """NRMSE of ``readout`` against ``target`` (both ``[T, C]`` or ``[T]``) after phase alignment.

    The lag is searched in ``[-max_lag_s, max_lag_s]`` (default: half the target's period, from
    the dominant frequency of its first channel, so the answer is unique for a periodic gait)
    and chosen by the largest cross-correlation (Pearson per channel, summed over channels
    unless ``per_leg``; ties go to the smallest |lag|). With ``subsample`` (default) the lag is
    refined by a parabola through the correlation peak and the readout linearly interpolated:
    without it a half-sample offset alone (5 deg at 1.44 Hz, 50 Hz) would leave an NRMSE of
    about 0.06 on a perfect readout. ``lag > 0``: the readout runs behind the target,
    ``readout(i + lag) ~ target[i]``. Compared over the samples where both exist.
    norm: "std" (default) or "range" of the target over the compared samples.
    """
    fs = _check_fs(fs)
    r, _ = _as_2d(readout, "readout")
    t, _ = _as_2d(target, "target")
    if r.shape != t.shape:
        raise ValueError(f"readout and target must have the same shape, got {r.shape}, {t.shape}")
    if norm not in ("std", "range"):
        raise ValueError(f"norm must be 'std' or 'range', got {norm!r}")
    T = r.shape[0]
    if max_lag_s is None:
        f = dominant_frequency_hz(t[:, 0], fs)
        if not math.isfinite(f):
            raise ValueError("target's first channel is flat: give max_lag_s explicitly")
        max_lag_s = 0.5 / f
    if not (math.isfinite(max_lag_s) and max_lag_s >= 0):
        raise ValueError(f"max_lag_s must be a finite number >= 0, got {max_lag_s!r}")
    max_lag = int(math.ceil(max_lag_s * fs))
    if T - max_lag - 1 < _MIN_SAMPLES or T - max_lag - 1 < T // 2:
        raise ValueError(
            f"signals of {T} samples are too short for lags up to {max_lag} samples "
            f"({max_lag_s:.3g} s): the overlap must keep at least half the samples"
        )
    lags, corr = _corr_by_lag(r, t, max_lag)
    C = r.shape[1]
    if per_leg:
        best = np.array([_best_lag(lags, corr[:, c], subsample) for c in range(C)])
    else:
        best = np.full(C, _best_lag(lags, corr.sum(axis=1), subsample))
    out = np.empty(C)
    for c in range(C):
        a, b = _aligned(r[:, c], t[:, c], float(best[c]))
        scale = b.std() if norm == "std" else b.max() - b.min()
        rmse = np.sqrt(np.mean((a - b) ** 2))
        out[c] = rmse / scale if scale > 0 else np.inf
    lag_steps: float | np.ndarray = best if per_leg else float(best[0])
    return NRMSEResult(value=float(out.mean()), per_leg=out, lag_steps=lag_steps,
                       lag_s=lag_steps / fs)


class WindowedNRMSE(NamedTuple):
    """``value`` (mean over windows), ``worst`` (max), ``per_window``, each window's lag (s)
    and its length (samples)."""

    value: float
    worst: float
    per_window: np.ndarray
    lag_s: np.ndarray
    window_samples: int


def windowed_nrmse(readout, target, fs: float, window_cycles: float = 3.0,
                   freq_hz: float | None = None, norm: str = "std") -> WindowedNRMSE:
    """:func:`phase_aligned_nrmse` on consecutive windows of ``window_cycles`` target cycles.

    The windows do not overlap and start at sample 0; a last partial window is dropped. Each
    gets its own lag (one for all legs, searched within half a target period), so a slow
    phase drift of the readout against the target costs nothing while wrong waveforms and
    wrong phase relations between the legs still do. ``freq_hz``: the target's frequency
    (default: the dominant frequency of its first channel over the whole signal).
    """
    fs = _check_fs(fs)
    r, _ = _as_2d(readout, "readout")
    t, _ = _as_2d(target, "target")
    if r.shape != t.shape:
        raise ValueError(f"readout and target must have the same shape, got {r.shape}, {t.shape}")
    if not (isinstance(window_cycles, int | float) and math.isfinite(window_cycles)
            and window_cycles >= 1):
        raise ValueError(f"window_cycles = {window_cycles!r}; allowed: a number >= 1 (target cycles)")
    if freq_hz is None:
        freq_hz = dominant_frequency_hz(t[:, 0], fs)
    if not (math.isfinite(freq_hz) and freq_hz > 0):
        raise ValueError(f"freq_hz = {freq_hz!r}; allowed: a frequency > 0 Hz (is the target flat?)")
    n = int(round(window_cycles * fs / freq_hz))
    if n > r.shape[0]:
        raise ValueError(f"signals of {r.shape[0]} samples are shorter than one window of "
                         f"{window_cycles:g} cycles at {freq_hz:.3g} Hz ({n} samples)")
    vals, lags = [], []
    for a in range(0, r.shape[0] - n + 1, n):
        res = phase_aligned_nrmse(r[a:a + n], t[a:a + n], fs, max_lag_s=0.5 / freq_hz, norm=norm)
        vals.append(res.value)
        lags.append(float(res.lag_s))
    v = np.asarray(vals)
    return WindowedNRMSE(value=float(v.mean()), worst=float(v.max()), per_window=v,
                         lag_s=np.asarray(lags), window_samples=n)


# --------------------------------------------------------------------------------------------
# robustness: recovery after a disturbance
# --------------------------------------------------------------------------------------------


class GaitReference(NamedTuple):
    """A gait's signature: frequency, phase relations (FL-FR, FL-HL, FL-HR) and per-leg SD."""

    freq_hz: float
    phases_deg: dict[str, float]
    amplitude: np.ndarray


def gait_reference(signals, fs: float) -> GaitReference:
    """Measure a ``GaitReference`` on undisturbed gait ``signals[T, 4]`` (several cycles)."""
    fs = _check_fs(fs)
    x = _legs(signals, "signals")
    f = dominant_frequency_hz(x[:, 0], fs)
    if not math.isfinite(f):
        raise ValueError("the reference gait's FL signal is flat: no frequency to measure")
    return GaitReference(freq_hz=f, phases_deg=gait_phase_relations(x, fs, f),
                         amplitude=x.std(axis=0))


class GaitDeviation(NamedTuple):
    """How far a window of gait signals is from a :class:`GaitReference`, in the three
    conditions :func:`cycles_to_recover` judges."""

    amplitude_min_frac: float  # the smallest leg's SD over the reference's
    freq_err_rel: float  # FL's frequency over the reference's, minus 1 (NaN: FL is flat)
    phase_dev_max_deg: float  # the largest circular deviation of a phase relation (NaN: no freq)


def gait_deviation(signals, fs: float, reference: GaitReference) -> GaitDeviation:
    """The :class:`GaitDeviation` of ``signals[T, 4]`` (a few cycles) from ``reference``.

    FL's frequency is searched above a quarter of the reference's (so slow drift does not
    count), and the phase relations are measured at it."""
    fs = _check_fs(fs)
    x = _legs(signals, "signals")
    ref = reference
    with np.errstate(divide="ignore", invalid="ignore"):
        amp = float(np.min(x.std(axis=0) / ref.amplitude))
    f = dominant_frequency_hz(x[:, 0], fs, f_min_hz=ref.freq_hz / 4)
    if not math.isfinite(f):
        return GaitDeviation(amp, float("nan"), float("nan"))
    ph = gait_phase_relations(x, fs, f)
    dev = np.max([circular_distance_deg(ph[k], v) for k, v in ref.phases_deg.items()])
    return GaitDeviation(amp, float(f / ref.freq_hz - 1.0), float(dev))


def _matches(x: np.ndarray, fs: float, ref: GaitReference, phase_tol_deg: float,
             freq_tol_rel: float, min_amplitude_frac: float) -> bool:
    d = gait_deviation(x, fs, ref)  # NaN readings compare False: no match
    return bool(d.amplitude_min_frac >= min_amplitude_frac
                and abs(d.freq_err_rel) <= freq_tol_rel
                and d.phase_dev_max_deg <= phase_tol_deg)


def cycles_to_recover(
    signals,
    fs: float,
    disturbance_end_s: float,
    reference: GaitReference,
    phase_tol_deg: float = 30.0,
    freq_tol_rel: float = 0.1,
    window_cycles: float = 3.0,
    hop_cycles: float = 0.25,
    hold_windows: int = 2,
    min_amplitude_frac: float = 0.5,
) -> float | None:
    """Reference gait cycles from ``disturbance_end_s`` until the gait is back, or None.

    signals: ``[T, 4]`` from time 0 (s) at ``fs``. Windows of ``window_cycles`` reference
    periods start at ``disturbance_end_s + j * hop_cycles`` periods; window j matches when
    every leg's SD is at least ``min_amplitude_frac`` of the reference's, FL's frequency is
    within ``freq_tol_rel`` of the reference and each phase relation within ``phase_tol_deg``
    (circular). The answer is ``j * hop_cycles`` for the first j that starts ``hold_windows``
    matching windows in a row; None if that never happens before the signal ends.
    A window counts as matching once the recovered gait dominates it, so the answer can come
    up to about a cycle before the last disturbed sample leaves the window (resolution: a
    cycle; tested on a synthetic recovery). To measure cycles to switch in a gait transition,
    pass the new gait's reference.
    """
    fs = _check_fs(fs)
    x = _legs(signals, "signals")
    for name, v, lo in (("phase_tol_deg", phase_tol_deg, 0.0), ("freq_tol_rel", freq_tol_rel, 0.0),
                        ("window_cycles", window_cycles, 1.0), ("hop_cycles", hop_cycles, 0.0),
                        ("min_amplitude_frac", min_amplitude_frac, 0.0)):
        if not (math.isfinite(v) and v >= lo) or (name == "hop_cycles" and v <= 0):
            raise ValueError(f"{name} must be a finite number >= {lo} (> 0 for hop), got {v!r}")
    if not (isinstance(hold_windows, int) and hold_windows >= 1):
        raise ValueError(f"hold_windows must be an int >= 1, got {hold_windows!r}")
    T = x.shape[0]
    if not (0 <= disturbance_end_s < T / fs):
        raise ValueError(
            f"disturbance_end_s must be in [0, {T / fs:g}) s (the signal's span), "
            f"got {disturbance_end_s!r}"
        )
    period = fs / reference.freq_hz  # samples
    win = int(round(window_cycles * period))
    start0 = int(round(disturbance_end_s * fs))
    run = 0
    j = 0
    while True:
        s = start0 + int(round(j * hop_cycles * period))
        if s + win > T:
            return None
        ok = _matches(x[s : s + win], fs, reference, phase_tol_deg, freq_tol_rel,
                      min_amplitude_frac)
        run = run + 1 if ok else 0
        if run == hold_windows:
            return (j - hold_windows + 1) * hop_cycles
        j += 1


# --------------------------------------------------------------------------------------------
# locomotion, speed control, summaries
# --------------------------------------------------------------------------------------------


def distance_travelled(positions) -> float:
    """Planar distance (x, y) from the first to the last of ``positions[T, 2 or 3]`` (m)."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or p.shape[0] < 2:
        raise ValueError(f"positions must have shape [T >= 2, 2 or 3], got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions contain NaN or inf")
    return math.hypot(p[-1, 0] - p[0, 0], p[-1, 1] - p[0, 1])  # (hypot: no overflow, last-bit exact)


def _stride_means(positions, samples_per_cycle: int, min_windows: int, caller: str
                  ) -> np.ndarray:
    """``positions[T, 2 or 3]``'s planar (x, y) means over consecutive windows of
    ``samples_per_cycle`` samples (a last partial window dropped), ``[n >= min_windows, 2]``;
    the checks of :func:`path_length` and its kin, errors naming ``caller``."""
    p = np.asarray(positions, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"positions must have shape [T, 2 or 3], got {p.shape}")
    if not (isinstance(samples_per_cycle, int | np.integer) and samples_per_cycle >= 1):
        raise ValueError(f"samples_per_cycle = {samples_per_cycle!r}; allowed: an integer >= 1")
    n = p.shape[0] // int(samples_per_cycle)
    if n < min_windows:
        words = {2: "two", 3: "three"}.get(min_windows, str(min_windows))
        raise ValueError(f"positions has {p.shape[0]} samples; {caller} needs at least {words} "
                         f"windows of samples_per_cycle = {samples_per_cycle}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions contain NaN or inf")
    return p[: n * samples_per_cycle, :2].reshape(n, samples_per_cycle, 2).mean(axis=1)


def path_length(positions, samples_per_cycle: int) -> float:
    """Length of the planar path (x, y) of ``positions[T, 2 or 3]`` (m), stride-averaged.

    The positions are averaged over consecutive windows of ``samples_per_cycle`` samples (one
    gait cycle; a last partial window is dropped) and the path is the sum of the distances
    between successive window means. Averaging over a cycle removes the torso's sway within
    a stride, which would otherwise add to the length of a straight walk. A robot that turns
    while it walks has a path longer than its displacement (:func:`distance_travelled`). On
    a straight walk the path is about one cycle's travel shorter than the displacement (the
    first and last window means sit half a cycle inside the ends); a ratio of two paths
    measured the same way, over the same span, carries that in both.
    """
    step = np.diff(_stride_means(positions, samples_per_cycle, 2, "path_length"), axis=0)
    return float(np.hypot(step[:, 0], step[:, 1]).sum())


def heading_change_deg(positions, samples_per_cycle: int) -> float:
    """How far the walking direction turns over ``positions[T, 2 or 3]`` (degrees,
    counter-clockwise positive, may exceed 360), stride-averaged as :func:`path_length`:
    the direction of the last step between window means against the first, unwrapped
    along the steps between. The first step points along the path one window in and the last
    one window before its end, so a steady turn is measured over all but two windows (a
    quarter circle in 20 windows: 81 degrees). Needs at least three windows."""
    step = np.diff(_stride_means(positions, samples_per_cycle, 3, "heading_change_deg"), axis=0)
    angle = np.unwrap(np.arctan2(step[:, 1], step[:, 0]))
    return float(np.degrees(angle[-1] - angle[0]))


def distance_along_start_heading(positions, samples_per_cycle: int) -> float:
    """The planar displacement of ``positions[T, 2 or 3]`` (first to last, m) along the
    direction the robot walks in at the start: the first step between window means of
    :func:`path_length` (one cycle's travel, stride-averaged so the sway within a stride does
    not tilt it). It reads "went straight on" wherever the robot was facing when it started;
    the forward distance along world x also counts that heading. Negative when the robot
    ends behind where it started. A robot that barely moves over its first cycle (one that
    has fallen) gets its heading from whatever drift or sway is left, so read it only where
    the robot walks. Raises ``ValueError`` when that first step is zero (a robot that does
    not move at the start has no heading)."""
    means = _stride_means(positions, samples_per_cycle, 2, "distance_along_start_heading")
    u = means[1] - means[0]
    norm = math.hypot(u[0], u[1])
    if norm == 0.0:
        raise ValueError("positions do not move over their first two windows: no start heading")
    p = np.asarray(positions, dtype=np.float64)
    return float(((p[-1, 0] - p[0, 0]) * u[0] + (p[-1, 1] - p[0, 1]) * u[1]) / norm)


def distance_ratio(closed, open_loop):
    """Distance in closed loop over the distance of the target CPG played open loop (SPEC §6).

    Numbers or arrays (e.g. one per seed) of equal shape; ``open_loop`` must be > 0.
    """
    c = np.asarray(closed, dtype=np.float64)
    o = np.asarray(open_loop, dtype=np.float64)
    if c.shape != o.shape:
        raise ValueError(f"closed and open_loop must have the same shape, got {c.shape}, {o.shape}")
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(o))):
        raise ValueError("closed and open_loop distances must be finite")
    if np.any(o <= 0):
        raise ValueError(f"open_loop distances must be > 0 m, got {o[o <= 0].tolist()}")
    r = c / o
    return float(r) if r.ndim == 0 else r


class LinearFit(NamedTuple):
    """A least-squares line ``y = slope x + intercept``, its R^2, and whether y is monotonic."""

    slope: float
    intercept: float
    r2: float
    monotonic: bool


def linear_fit(x, y) -> LinearFit:
    """Fit produced frequency against control value (speed control, SPEC §6), or any y(x).

    ``monotonic``: y, ordered by x, never decreases (or never increases, for a negative slope).
    """
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    if x.ndim != 1 or x.shape != y.shape or x.size < 3:
        raise ValueError(f"x and y must be 1-D of equal length >= 3, got {x.shape}, {y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    if np.ptp(x) == 0:
        raise ValueError("x must not be constant")
    slope, intercept = np.polyfit(x, y, 1)
    resid = y - (slope * x + intercept)
    ss_tot = float(((y - y.mean()) ** 2).sum())
    r2 = 1.0 - float((resid**2).sum()) / ss_tot if ss_tot > 0 else 1.0
    d = np.diff(y[np.argsort(x, kind="stable")])
    mono = bool(np.all(d >= 0)) if slope >= 0 else bool(np.all(d <= 0))
    return LinearFit(float(slope), float(intercept), r2, mono)


def summarise_over_seeds(
    records: pd.DataFrame | Sequence[Mapping],
    metrics: Sequence[str] | None = None,
    by: Sequence[str] = (),
    thresholds: Mapping[str, tuple[str, float]] | None = None,
) -> pd.DataFrame:
    """Mean, SD (ddof 1), min, max and count of each metric over seeds, optionally grouped.

    records: one row per run (e.g. columns seed, alpha, nrmse, freq_err). metrics: the columns
    to summarise (default: every numeric column not in ``by`` and not "seed"). thresholds:
    ``{metric: (op, value)}`` with op in "<", "<=", ">", ">="; adds ``n_pass`` (runs meeting it)
    and ``frac_pass``. NaN values (e.g. a diverged run) are counted in ``n`` but not in the mean
    and never pass; ``n_valid`` counts the finite ones. Returns one row per (group, metric).
    """
    df = pd.DataFrame(records)
    if df.empty:
        raise ValueError("records is empty: nothing to summarise")
    by = list(by)
    missing = [c for c in by if c not in df.columns]
    if missing:
        raise ValueError(f"group column(s) {missing} not in records (columns {list(df.columns)})")
    if metrics is None:
        metrics = [c for c in df.select_dtypes("number").columns if c not in by and c != "seed"]
    metrics = list(metrics)
    missing = [m for m in metrics if m not in df.columns]
    if missing or not metrics:
        raise ValueError(f"metric column(s) {missing or metrics} not in records")
    ops = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}
    thresholds = dict(thresholds or {})
    for m, (op, _) in thresholds.items():
        if m not in metrics or op not in ops:
            raise ValueError(f"threshold for {m!r} must name a metric and an op in {sorted(ops)}")
    groups = df.groupby(by, sort=True, dropna=False) if by else [((), df)]
    rows = []
    for key, g in groups:
        key = key if isinstance(key, tuple) else (key,)
        for m in metrics:
            v = g[m].to_numpy(dtype=np.float64)
            fin = v[np.isfinite(v)]
            row = dict(zip(by, key, strict=True))
            row.update(
                metric=m, n=int(v.size), n_valid=int(fin.size),
                mean=float(fin.mean()) if fin.size else np.nan,
                std=float(fin.std(ddof=1)) if fin.size > 1 else np.nan,
                min=float(fin.min()) if fin.size else np.nan,
                max=float(fin.max()) if fin.size else np.nan,
            )
            if m in thresholds:
                op, value = thresholds[m]
                row["n_pass"] = int(ops[op](fin, value).sum())
                row["frac_pass"] = row["n_pass"] / v.size
            rows.append(row)
    return pd.DataFrame(rows)
