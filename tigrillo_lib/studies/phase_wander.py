"""A learned gait's phase over long free runs, cycle by cycle, and where in the loop it moves.

A controller running free has no clock: its phase against the target's (which keeps the
gait's exact frequency) can only wander. Issue #5's one-lag NRMSE over a 30 s free run
measures that wander (study 09, sections 8 and 10). This module replays a learning run's
controllers for long and reads the loop cycle by cycle (study 11, ``11_knee_bound``,
sections 5-6):

- :func:`cycle_phases`: per cycle of a trace, the phase against the target of the readout,
  the knees and the sensor values (:func:`tigrillo_lib.studies.waveform.phase_path`: one phase for
  the four legs, unwrapped), with the torso's mean forward speed and lowest upright;
- :func:`cached_cycles`: those of each seed's controller replayed from home
  (:func:`~tigrillo_lib.experiments.run_controller`) for ``duration_s`` after each of several
  warm-ups, the free run (``run = "free"``), and optionally the same controller read while
  the teacher drives the body (F = 0, no learning: ``run = "driven"``), cached;
- :func:`wander_deg`: the RMS change of a phase path over ``cycles`` cycles (a steady
  frequency error ``e`` gives ``360 e cycles``; a random walk of step SD ``s`` about
  ``s sqrt(cycles)``);
- :func:`loop_lags`: the loop's lags per cycle (the body's, readout -> knees; the outer
  path's, readout -> sensor values; the network's, sensor values -> the next cycle's readout)
  and the spread of each, with the phase step's correlation with the forward speed.

Every phase is in degrees, positive ahead of the target.
"""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from tigrillo_lib import experiments, force, gaits, metrics
from tigrillo_lib.infra import cache
from tigrillo_lib.infra.cache import family
from tigrillo_lib.infra.checks import number
from tigrillo_lib.infra.io import write_json
from tigrillo_lib.loop import ClosedLoop, LoopConfig, steps
from tigrillo_lib.studies import waveform

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("phase_wander", 1, experiments.VERSION, waveform.VERSION, metrics.VERSION)

LEGS = experiments.LEG_COLS
FS_HZ = experiments.FS_HZ
#: The signals :func:`cycle_phases` phases against the target (trace column prefixes).
SIGNALS = ("readout", "knee", "sensor")
#: The columns of :func:`cycle_phases` (and, with ``seed``, ``warmup_s`` and ``run`` first,
#: of :func:`cached_cycles`).
CYCLE_COLUMNS = ("cycle", "time_s", "freq_hz", *(f"{s}_deg" for s in SIGNALS), "vx_mps",
                 "upright_min")


def cycle_phases(frame: pd.DataFrame, freq_hz: float | None = None, skip_s: float = 0.0
                 ) -> pd.DataFrame:
    """Per whole cycle of one learner's trace frame (``Trace.learner(b)``), after ``skip_s``:
    the phases of the readout, the knees and the sensor values against the target
    (:func:`~tigrillo_lib.studies.waveform.phase_path`, degrees, each unwrapped), the cycle's start
    time (s from the frame's first row), the torso's mean forward speed (``vx_mps``) and its
    lowest upright. ``freq_hz``: the target's frequency (default: its dominant frequency,
    as :func:`~tigrillo_lib.experiments.free_run_metrics` takes it)."""
    need = [f"{p}_{leg}" for p in ("target", *SIGNALS) for leg in LEGS]
    need += ["torso_vx_mps", "torso_upright"]
    missing = [c for c in need if c not in frame]
    if missing:
        raise ValueError(f"frame lacks columns {missing}; allowed: a trace frame "
                         "(Trace.learner(b)) with the target, readout, knee and sensor columns")
    skip_s = number("skip_s", skip_s, 0.0)
    df = frame.iloc[int(round(skip_s * FS_HZ)):]
    target = df[[f"target_{leg}" for leg in LEGS]].to_numpy(dtype=np.float64)
    if freq_hz is None:
        freq_hz = float(metrics.dominant_frequency_hz(target[:, 0], FS_HZ))
    freq_hz = number("freq_hz", freq_hz, 0.0, strict=True)
    out = {s: waveform.phase_path(df[[f"{s}_{leg}" for leg in LEGS]].to_numpy(np.float64),
                                  target, FS_HZ, freq_hz) for s in SIGNALS}
    n = len(out["readout"])
    cyc = np.floor(np.arange(len(df)) / FS_HZ * freq_hz + 1e-9).astype(int)
    vx, up = df["torso_vx_mps"].to_numpy(), df["torso_upright"].to_numpy()
    return pd.DataFrame({
        "cycle": np.arange(n), "time_s": np.arange(n) / freq_hz + skip_s,
        "freq_hz": freq_hz, **{f"{s}_deg": out[s] for s in SIGNALS},
        "vx_mps": [float(vx[cyc == c].mean()) for c in range(n)],
        "upright_min": [float(up[cyc == c].min()) for c in range(n)]})


def wander_deg(path_deg, cycles: int) -> float:
    """The RMS change of a phase path (degrees, one value per cycle) over ``cycles`` cycles:
    ``sqrt(mean((path[c + cycles] - path[c])^2))`` over every ``c``."""
    p = np.asarray(path_deg, dtype=np.float64)
    if p.ndim != 1 or not np.isfinite(p).all():
        raise ValueError(f"path_deg has shape {p.shape}; allowed: a finite 1-D phase path")
    cycles = number("cycles", cycles, 1, integer=True)
    if len(p) <= cycles:
        raise ValueError(f"cycles = {cycles}; allowed: fewer than the path's {len(p)} cycles")
    return float(np.sqrt(np.mean((p[cycles:] - p[:-cycles]) ** 2)))


def loop_lags(cycles: pd.DataFrame) -> dict[str, float]:
    """The loop's lags of one run (:func:`cycle_phases`), per cycle, in degrees: the body's
    (readout -> knees: ``readout_deg - knee_deg``), the outer path's (readout -> sensor
    values, the body and the sensor path) and the network's (the sensor values of cycle
    ``c`` -> the readout of cycle ``c + 1``); for each its mean (mod 360) and SD over the
    cycles. Also the SD of the readout's phase step from cycle to cycle (``step_sd_deg``), the
    SD of the cycles' mean forward speed and its correlation with the step that follows it
    (NaN where either is constant)."""
    missing = [c for c in ("readout_deg", "knee_deg", "sensor_deg", "vx_mps") if c not in cycles]
    if missing or len(cycles) < 3:
        raise ValueError(f"cycles lacks columns {missing} or has {len(cycles)} rows; allowed: "
                         "cycle_phases' frame of at least 3 cycles")
    r, k, s = (cycles[f"{x}_deg"].to_numpy() for x in ("readout", "knee", "sensor"))
    lags = {"body": r - k, "outer": r - s, "network": s[:-1] - r[1:]}
    step = np.diff(r)
    vx = cycles["vx_mps"].to_numpy()[:-1]
    out = {"step_sd_deg": float(np.std(step))}
    for name, lag in lags.items():
        out[f"{name}_lag_deg"] = float(np.mod(np.mean(lag), 360.0))
        out[f"{name}_lag_sd_deg"] = float(np.std(lag))
    out["speed_sd_mps"] = float(np.std(vx))
    out["step_speed_corr"] = (float(np.corrcoef(step, vx)[0, 1])
                              if np.ptp(step) > 1e-9 and np.ptp(vx) > 1e-12 else float("nan"))
    return out


def _driven(readout_path: Path, seed: int, duration_s: float) -> pd.DataFrame:
    """The saved controller of ``seed`` read for ``duration_s`` while its taught target drives
    the body (F = 0, no learning) from home: its trace frame."""
    readout = force.load_readout(readout_path)
    meta = readout.meta["extra"]
    b = list(readout.meta["seeds"]).index(seed)
    loop = ClosedLoop(LoopConfig.from_dict(meta["loop_config"]), [seed])
    with tempfile.TemporaryDirectory() as tmp:
        gait = gaits.load_gait(write_json(Path(tmp) / "gait.json", meta["gait_file"]))
    n = steps(duration_s)
    targets = experiments.gait_targets(gait, n, lowpass_hz=meta.get("target_lowpass_hz"))
    _, trace = loop.run(loop.reset(w=readout.w[b: b + 1]), targets, np.zeros(n),
                        np.zeros(n, dtype=bool))
    return trace.learner(0)


def _cycles(result: experiments.GaitResult, duration_s: float, warmups_s: tuple[float, ...],
            driven: bool, skip_s: float) -> pd.DataFrame:
    frames = []
    with tempfile.TemporaryDirectory() as tmp:
        npz, _ = experiments.save_controller(f"{tmp}/controller", result)
        for s in result.seeds:
            runs = [("free", w, experiments.run_controller(npz, duration_s, seed=s,
                                                           warmup_s=w).learner(0))
                    for w in warmups_s]
            if driven:
                runs.append(("driven", float("nan"), _driven(npz, s, duration_s)))
            for name, w, frame in runs:
                c = cycle_phases(frame, skip_s=skip_s)
                frames.append(c.assign(seed=s, warmup_s=w, run=name))
    cols = ["seed", "warmup_s", "run", *CYCLE_COLUMNS]
    return pd.concat(frames, ignore_index=True)[cols]


def cached_cycles(result: experiments.GaitResult, duration_s: float,
                  warmups_s: Sequence[float] = (4.0,), *, driven: bool = False,
                  skip_s: float = experiments.TRANSIENT_S, store: str = "phase_wander",
                  ) -> pd.DataFrame:
    """Each seed's controller of ``result`` replayed from home for ``duration_s`` of free run
    after each warm-up in ``warmups_s`` (:func:`~tigrillo_lib.experiments.run_controller`),
    and with ``driven`` read for ``duration_s`` under the teacher (F = 0): per run,
    :func:`cycle_phases` after ``skip_s``. One row per (seed, warm-up, run, cycle). Cached in
    ``store`` on the run (experiment, seeds, gait file), these settings, this module's version
    and that of the module that learned the run (:func:`tigrillo_lib.infra.cache.version_of`)."""
    duration_s = number("duration_s", duration_s, 5.0)
    warmups = tuple(number("warmups_s[]", w, 0.0) for w in warmups_s)
    if not warmups:
        raise ValueError("warmups_s = (); allowed: at least one warm-up (s)")
    skip_s = number("skip_s", skip_s, 0.0)
    if duration_s - skip_s < 4.0:
        raise ValueError(f"skip_s = {skip_s!r}; allowed: at most duration_s - 4 s "
                         f"({duration_s - 4.0:g} s), to leave cycles to phase")
    if result.status.get("learning") != "ok":
        raise ValueError(f"result.status['learning'] = {result.status.get('learning')!r}; "
                         "allowed: 'ok' (no controller to replay)")
    cfg = {"experiment": dataclasses.asdict(result.experiment),
           "seeds": [int(s) for s in result.seeds],
           "gait_file": experiments.gait_fingerprint(result.experiment.gait),
           "duration_s": duration_s, "warmups_s": list(warmups), "driven": bool(driven),
           "skip_s": skip_s}
    return cache.cached(store, cfg, lambda: _cycles(result, duration_s, warmups, driven, skip_s),
                        version=cache.merged(VERSION, cache.version_of(result.experiment)))


def summary(cycles: pd.DataFrame, spans: Sequence[int] = (1, 10, 43)) -> pd.DataFrame:
    """Per (seed, warm-up, run) of :func:`cached_cycles`' frame: :func:`loop_lags` and the
    readout's :func:`wander_deg` over each of ``spans`` cycles (``wander_<n>_deg``; NaN
    where the run is not longer), the lowest upright and the cycles."""
    rows = []
    for (seed, warm, run), c in cycles.groupby(["seed", "warmup_s", "run"], dropna=False,
                                               sort=False):
        path = c["readout_deg"].to_numpy()
        row = {"seed": seed, "warmup_s": warm, "run": run, "cycles": len(c),
               "upright_min": float(c["upright_min"].min()), **loop_lags(c)}
        for n in spans:
            row[f"wander_{n}_deg"] = wander_deg(path, n) if len(path) > n else float("nan")
        rows.append(row)
    return pd.DataFrame(rows)


__all__ = ["cycle_phases", "wander_deg", "loop_lags", "cached_cycles", "summary", "SIGNALS",
           "CYCLE_COLUMNS"]
