"""A gait's waveform, one cycle averaged, harmonic by harmonic: what a learned readout gets
wrong about its target (study 09, section 4).

A free-running gait repeats, so a run of many cycles can be folded on its own period: the
cycle average of each leg (:func:`cycle_average`) is its waveform without the cycle-to-cycle
jitter. Its harmonics (:func:`harmonics`) are the coefficients ``c_h`` of
``w(phi) = Re sum_h c_h exp(2 pi i h phi)`` over one cycle (``c_0`` the mean).

:func:`harmonic_errors` folds the readout on its own frequency and the target on its own,
turns the readout's cycle so that the front-left leg's fundamental has the target's phase
(a readout that runs late by a constant is not wrong), and gives the readout's error per
harmonic and leg in each leg's own frame: the leg's target fundamental at phase 0. In that
frame a left and a right leg that play the same waveform half a cycle apart have the same
coefficients, so :func:`left_right_split` can split the error into the part a pair shares
(``common``: the same mistake on both sides) and the part in which its two legs differ
(``asymmetric``). :func:`with_error` puts an error back on a target's harmonics and
:func:`synthesise` plays harmonics as a signal, so each part can be played on the body.

The timing of a free run apart from its waveform: :func:`phase_path` measures the readout's
phase against the target's cycle by cycle (on the fundamental), and :func:`on_phase_path`
plays the target's own cycle along such a path: a copy perfect in waveform that keeps the
readout's timing. Scored as the readout is, it tells what the timing alone costs.
"""

from __future__ import annotations

import math

import numpy as np

from tigrillo_lib import metrics
from tigrillo_lib.infra.cache import family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("waveform", 1, metrics.VERSION)

#: Left-right pairs of the four legs (FL, FR, HL, HR), by column.
PAIRS = ((0, 1), (2, 3))


def _signal(y, name: str) -> np.ndarray:
    y = np.asarray(y, dtype=np.float64)
    if y.ndim != 2 or y.shape[0] < 2 or not np.all(np.isfinite(y)):
        raise ValueError(f"{name} must be finite with shape [T >= 2, C]; got shape {y.shape}")
    return y


def _positive(value, name: str) -> float:
    if not (isinstance(value, int | float | np.floating) and math.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r}; allowed: a number > 0")
    return float(value)


def cycle_average(y, fs: float, freq_hz: float, bins: int = 50) -> np.ndarray:
    """``y[T, C]`` sampled at ``fs`` folded on period ``1 / freq_hz``: ``[bins, C]``, bin ``j``
    the mean of the samples whose phase ``(t f) mod 1`` (t from 0) is in ``[j, j + 1) / bins``."""
    y = _signal(y, "y")
    fs, freq_hz = _positive(fs, "fs"), _positive(freq_hz, "freq_hz")
    if not (isinstance(bins, int) and bins >= 4):
        raise ValueError(f"bins = {bins!r}; allowed: an integer >= 4")
    phase = (np.arange(len(y)) / fs * freq_hz) % 1.0
    idx = np.minimum((phase * bins).astype(int), bins - 1)
    count = np.bincount(idx, minlength=bins)
    if (count == 0).any():
        raise ValueError(f"{len(y)} samples at fs = {fs} Hz leave {int((count == 0).sum())} of "
                         f"{bins} phase bins empty at {freq_hz} Hz: use fewer bins or more cycles")
    return np.stack([np.bincount(idx, y[:, c], bins) for c in range(y.shape[1])], axis=1) / count[:, None]


def harmonics(waveform, n_harmonics: int) -> np.ndarray:
    """The complex coefficients ``c[0..n_harmonics, C]`` of one cycle ``waveform[bins, C]``
    (module docstring; ``c_0`` is the mean)."""
    w = _signal(waveform, "waveform")
    if not (isinstance(n_harmonics, int) and 1 <= n_harmonics < len(w) / 2):
        raise ValueError(f"n_harmonics = {n_harmonics!r}; allowed: 1 to {(len(w) - 1) // 2} "
                         f"for {len(w)} bins")
    c = np.fft.rfft(w, axis=0)[: n_harmonics + 1] * (2.0 / len(w))
    c[0] /= 2.0
    return c


def synthesise(coeffs, freq_hz: float, fs: float, n_samples: int, phase0: float = 0.0
               ) -> np.ndarray:
    """``[n_samples, C]``: the harmonics ``coeffs[H + 1, C]`` played at ``freq_hz``, sampled at
    ``fs`` from cycle phase ``phase0`` (in cycles). Bins of a cycle average are centred half
    a bin late; this ignores that (a constant lag of half a bin)."""
    c = np.asarray(coeffs, dtype=np.complex128)
    if c.ndim != 2 or c.shape[0] < 1:
        raise ValueError(f"coeffs must have shape [H + 1, C]; got {c.shape}")
    if not (isinstance(n_samples, int) and n_samples >= 1):
        raise ValueError(f"n_samples = {n_samples!r}; allowed: an integer >= 1")
    phi = np.arange(n_samples) / _positive(fs, "fs") * _positive(freq_hz, "freq_hz") + phase0
    h = np.arange(c.shape[0])
    return np.real(np.exp(2j * np.pi * np.outer(phi, h)) @ c)


def _own_frame(target_c: np.ndarray) -> np.ndarray:
    """Per harmonic and leg, the rotation that puts the leg's target fundamental at phase 0."""
    h = np.arange(target_c.shape[0])[:, None]
    return np.exp(-1j * np.angle(target_c[1]))[None, :] ** h


def harmonic_errors(readout, target, fs: float, n_harmonics: int = 6, bins: int = 50
                    ) -> dict[str, np.ndarray | float]:
    """The readout's waveform error against the target's, per harmonic and leg.

    ``readout`` and ``target`` ``[T, C]`` (C = 4: FL, FR, HL, HR) at ``fs``, each folded on
    its own frequency (:func:`metrics.dominant_frequency_hz` of its front-left leg). Returns
    ``target`` (its harmonics), ``readout`` (the readout's, turned so that FL's fundamental
    has the target's phase), ``error`` (readout minus target, each leg in its own frame; module
    docstring), and the two frequencies ``f_target_hz``, ``f_readout_hz``.
    """
    y, t = _signal(readout, "readout"), _signal(target, "target")
    if y.shape[1] != t.shape[1]:
        raise ValueError(f"readout has {y.shape[1]} legs and target {t.shape[1]}")
    f_t = float(metrics.dominant_frequency_hz(t[:, 0], fs))
    f_y = float(metrics.dominant_frequency_hz(y[:, 0], fs))
    c_t = harmonics(cycle_average(t, fs, f_t, bins), n_harmonics)
    c_y = harmonics(cycle_average(y, fs, f_y, bins), n_harmonics)
    h = np.arange(n_harmonics + 1)[:, None]
    c_y = c_y * np.exp(-1j * (np.angle(c_y[1, 0]) - np.angle(c_t[1, 0]))) ** h
    return {"target": c_t, "readout": c_y, "error": (c_y - c_t) * _own_frame(c_t),
            "f_target_hz": f_t, "f_readout_hz": f_y}


def left_right_split(error) -> tuple[np.ndarray, np.ndarray]:
    """``(common, asymmetric)`` of an error ``[H + 1, 4]`` in the legs' own frames: for each
    left-right pair, the mean of its two legs' errors (on both) and each leg's difference
    from that mean. They sum to ``error``."""
    e = np.asarray(error, dtype=np.complex128)
    if e.ndim != 2 or e.shape[1] != 4:
        raise ValueError(f"error must have shape [H + 1, 4] (FL, FR, HL, HR); got {e.shape}")
    common = np.empty_like(e)
    for a, b in PAIRS:
        common[:, a] = common[:, b] = (e[:, a] + e[:, b]) / 2.0
    return common, e - common


def with_error(target_c, error) -> np.ndarray:
    """The target's harmonics ``[H + 1, C]`` plus an ``error`` in the legs' own frames (as
    :func:`harmonic_errors` gives it), back in the target's frame."""
    c = np.asarray(target_c, dtype=np.complex128)
    return c + np.asarray(error, dtype=np.complex128) / _own_frame(c)


def _whole_cycles(n_samples: int, fs: float, freq_hz: float) -> int:
    n = int(math.floor((n_samples - 1) / fs * freq_hz + 1e-9))
    if n < 2:
        raise ValueError(f"{n_samples} samples at fs = {fs} Hz hold {n} whole cycle(s) at "
                         f"{freq_hz} Hz; allowed: at least 2")
    return n


def phase_path(readout, target, fs: float, freq_hz: float) -> np.ndarray:
    """The readout's phase against the target's in each whole cycle, degrees (positive: the
    readout is ahead), unwrapped from cycle to cycle.

    ``readout`` and ``target`` ``[T, C]`` at ``fs``; ``freq_hz`` the target's frequency. Cycle
    ``c`` holds the samples with ``t * freq_hz`` in ``[c, c + 1)`` (t from sample 0); in it,
    each leg's fundamental at ``freq_hz`` (its mean removed) is taken from readout (``a``) and
    target (``b``), and the phase is that of ``sum_legs a conj(b)``: one phase for the gait,
    the legs weighted by the product of their amplitudes. A readout at a steady frequency
    error ``e`` gains ``360 e`` degrees a cycle. Unwrapping takes the change from one cycle
    to the next to be less than 180° (a readout more than half a cycle off per cycle, or one
    with no fundamental, has no phase path worth the name).
    """
    y, t = _signal(readout, "readout"), _signal(target, "target")
    if y.shape != t.shape:
        raise ValueError(f"readout has shape {y.shape} and target {t.shape}; allowed: the same")
    fs, freq_hz = _positive(fs, "fs"), _positive(freq_hz, "freq_hz")
    n = _whole_cycles(len(t), fs, freq_hz)
    cyc = np.floor(np.arange(len(t)) / fs * freq_hz + 1e-9).astype(int)
    basis = np.exp(-2j * np.pi * freq_hz * np.arange(len(t)) / fs)
    out = np.empty(n)
    for c in range(n):
        m = cyc == c
        a = (y[m] - y[m].mean(axis=0)).T @ basis[m]
        b = (t[m] - t[m].mean(axis=0)).T @ basis[m]
        out[c] = np.angle(np.sum(a * np.conj(b)))
    return np.degrees(np.unwrap(out))


def on_phase_path(target, fs: float, freq_hz: float, phase_deg, bins: int = 50) -> np.ndarray:
    """``[T, C]``: the target's cycle (:func:`cycle_average` at ``freq_hz``, from sample 0)
    played along ``phase_deg``, one phase per whole cycle as :func:`phase_path` gives them.

    The phase is ``phase_deg[c]`` at the middle of cycle ``c``, linear between middles and
    held before the first and after the last; sample ``k`` plays the cycle at
    ``k / fs * freq_hz + phase / 360`` (periodic linear interpolation between bin centres).
    A readout's own path gives a copy with the readout's timing and the target's waveform.
    """
    t = _signal(target, "target")
    fs, freq_hz = _positive(fs, "fs"), _positive(freq_hz, "freq_hz")
    p = np.asarray(phase_deg, dtype=np.float64)
    n = _whole_cycles(len(t), fs, freq_hz)
    if p.shape != (n,) or not np.all(np.isfinite(p)):
        raise ValueError(f"phase_deg must be finite with one phase per whole cycle, shape "
                         f"({n},); got shape {p.shape}")
    w = cycle_average(t, fs, freq_hz, bins)
    k = np.arange(len(t)) / fs * freq_hz
    at = k + np.interp(k, np.arange(n) + 0.5, p) / 360.0
    centres = (np.arange(bins) + 0.5) / bins
    return np.stack([np.interp(at % 1.0, centres, w[:, c], period=1.0)
                     for c in range(t.shape[1])], axis=1)


__all__ = ["PAIRS", "cycle_average", "harmonics", "synthesise", "harmonic_errors",
           "left_right_split", "with_error", "phase_path", "on_phase_path"]
