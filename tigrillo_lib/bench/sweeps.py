"""Sweep runner overhead: wall time per point for the serial, local-pool and Dask executors.

``python -m tigrillo_lib.bench sweeps [--points 100] [--work-ms 0 50] [--workers 2]``. For each
per-point work time (a seeded numpy loop of about that length) it prints the wall time of a
fresh sweep (pool / cluster start-up included), the overhead per point beyond
``points * work / workers``, the parallel speed-up over serial, and the time of a rerun that
finds everything done. Records go to a temporary folder.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time

import numpy as np


@dataclasses.dataclass(frozen=True)
class BenchConfig:
    seed: int = 0
    work_ms: float = 0.0


def bench_point(config: BenchConfig) -> dict:
    """About ``work_ms`` of single-threaded numpy work, seeded."""
    rng = np.random.default_rng(config.seed)
    a = rng.standard_normal((64, 64))
    t_end = time.perf_counter() + config.work_ms / 1000
    acc = 0.0
    while True:
        acc += float(np.tanh(a @ a[:, :1]).sum())
        if time.perf_counter() >= t_end:
            break
    return {"acc": acc}


def _time_sweep(executor, work_ms: float, points: int, workers: int, folder: str):
    from tigrillo_lib.infra.sweeps import Sweep

    # A pinned code version: other edits to the package during the benchmark don't matter.
    sweep = Sweep(bench_point, BenchConfig(work_ms=work_ms), grid={"seed": list(range(points))},
                  folder=folder, code_version="bench")
    t0 = time.perf_counter()
    df = sweep.run(executor, max_workers=workers, progress=False)
    wall = time.perf_counter() - t0
    assert (df["status"] == "ok").all(), df[df["status"] != "ok"]
    t0 = time.perf_counter()
    sweep.run(executor, max_workers=workers, progress=False)
    return wall, time.perf_counter() - t0


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.bench sweeps")
    parser.add_argument("--points", type=int, default=100)
    parser.add_argument("--work-ms", type=float, nargs="+", default=[0.0, 50.0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-dask", action="store_true")
    args = parser.parse_args(argv)
    print(f"{args.points} points, {args.workers} workers, load {os.getloadavg()[0]:.2f}")
    cluster = None
    if not args.no_dask:
        from distributed import LocalCluster

        t0 = time.perf_counter()
        cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=40)
        print(f"dask LocalCluster start-up: {time.perf_counter() - t0:.2f} s (not counted below)")
    try:
        for work_ms in args.work_ms:
            serial = None
            for name, executor, workers in (("serial", "serial", 1),
                                            ("local", "local", args.workers),
                                            ("dask", cluster, args.workers)):
                if executor is None:
                    continue
                with tempfile.TemporaryDirectory() as tmp:
                    wall, rerun = _time_sweep(executor, work_ms, args.points, workers, tmp)
                ideal = args.points * work_ms / 1000 / workers
                serial = wall if name == "serial" else serial
                print(f"work {work_ms:5.1f} ms  {name:6s}: {wall:6.2f} s  "
                      f"overhead {(wall - ideal) / args.points * 1000:6.2f} ms/pt  "
                      f"speed-up {serial / wall:4.2f}x  rerun (all done) {rerun:5.2f} s")
    finally:
        if cluster is not None:
            cluster.close()
