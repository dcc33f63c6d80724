"""Closed-loop training speed: 80 s of learning (40 s open loop + 40 s mixing) at paper scale.

Prints the wall time, how much faster than real time it ran, and the split between network,
physics and learning (RLS, sensor path, bookkeeping). Target (issue 5): 80 s of learning in at
most 8 s of wall time on 2 cores (10x faster than real time). With ``--preset code`` (the
authors' network and loop, SPEC §3b; issue #42): their 148.26 s + 148.26 s of learning
(``--seconds 296.52``) in at most 100 s (2.97x faster than real time).

``ClosedLoop`` chooses how to use the threads by the batch (its ``n_parts`` and ``overlap``
defaults): one network split across the threads, in turn with the bodies; a batch whole
networks per thread, on a worker thread while the main thread steps the bodies.
``--parts N`` and ``--overlap on|off`` override the choice. With the network on its worker
thread the split's "network" is the time the main thread waited for it; the worker's own time
is printed beside it. The CPU time of each thread (``time.thread_time``) is printed too: on a shared machine the
wall time depends on the load, the larger of the two thread CPU times is what the run costs
on two free cores.

``python -m tigrillo_lib.bench loop [--seconds 80] [--batch 1] [--populations 300] [--threads 2]
[--parts N] [--overlap on|off] [--preset paper|code|tuned]``
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch

from .. import cpg, experiments, force, gaits, loop

#: How much faster than real time each preset's learning is to run (the issues' targets).
SPEED_TARGETS = {"paper": 10.0, "code": 296.52 / 100.0}


def _targets(n: int) -> np.ndarray:
    path = gaits.gait_path("walking")
    if path.exists():
        return gaits.load_gait(path).targets((n + 1) * loop.LOOP_DT_S)[: n + 1]
    p = cpg.CPGParams(amplitude_front_deg=40.0, amplitude_hind_deg=40.0, duty_front=0.7,
                      duty_hind=0.6, offset_front_deg=10.0, offset_hind_deg=0.0,
                      po_fr_deg=180.0, po_hl_deg=270.0, po_hr_deg=90.0)
    return cpg.targets(p, (n + 1) * loop.LOOP_DT_S, rate="50hz")[0][: n + 1]


def main(argv: list[str]) -> None:
    ap = argparse.ArgumentParser(prog="bench loop", description=__doc__)
    ap.add_argument("--seconds", type=float, default=80.0, help="simulated learning time")
    ap.add_argument("--batch", type=int, default=1, help="learners (bodies + reservoirs)")
    ap.add_argument("--populations", type=int, default=300)
    ap.add_argument("--neurons", type=int, default=40)
    ap.add_argument("--threads", type=int, default=2, help="torch threads (the kernel's team)")
    ap.add_argument("--parts", type=int, default=None,
                    help="parts each network is split into across the threads (default: by the "
                         "batch, ClosedLoop's choice)")
    ap.add_argument("--overlap", choices=("on", "off"), default=None,
                    help="the network on a worker thread beside the bodies, or in turn with them "
                         "(default: by the batch, ClosedLoop's choice)")
    ap.add_argument("--preset", default="paper", choices=sorted(experiments.PRESETS),
                    help="the loop and reservoir of this preset (experiments.PRESETS)")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)
    cfg = experiments.preset_loop(args.preset, experiments.reservoir_preset(
        args.preset, n_populations=args.populations, neurons_per_population=args.neurons))
    t0 = time.perf_counter()
    cl = loop.ClosedLoop(cfg, seeds=list(range(args.batch)), n_parts=args.parts,
                         overlap=None if args.overlap is None else args.overlap == "on")
    build = time.perf_counter() - t0
    sequential = not cl.overlap
    worker_cpu = [0.0]
    window = cl._net_window

    def timed_window(*a):  # the network window's CPU time on whichever thread runs it
        c0 = time.thread_time()
        out = window(*a)
        worker_cpu[0] += time.thread_time() - c0
        return out

    cl._net_window = timed_window
    half = args.seconds / 2
    F, learn, phase = loop.schedule_arrays(force.MixingSchedule(open_loop_s=half, ramp_s=half,
                                                                test_s=0.0))
    tg = _targets(len(F))
    # warm-up: kernel load and first-call costs, outside the timed run
    st = cl.reset()
    cl.run(st, tg[:11], F[:10], learn[:10])
    st = cl.reset()
    worker_cpu[0] = 0.0
    t0 = time.perf_counter()
    cpu0, main0 = time.process_time(), time.thread_time()
    _, tr = cl.run(st, tg, F, learn, phase_names=phase)
    wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    main_cpu = time.thread_time() - main0
    if sequential:
        main_cpu -= worker_cpu[0]
    tm = tr.timing
    load = os.getloadavg()[0]
    print(f"closed-loop training, preset {args.preset}: {args.populations} x {args.neurons}, "
          f"batch {args.batch}, "
          f"{args.threads} threads, {cl.n_parts} part(s) per network, "
          f"{'network and bodies in turn' if sequential else 'network on a worker thread'}, "
          f"{args.seconds:g} s of learning ({tm.steps} loop steps); "
          f"status {tr.status}; build {build:.1f} s; load average {load:.1f}")
    target = SPEED_TARGETS.get(args.preset)
    verdict = ("" if target is None else
               f" (target >= {target:.3g}x: {'met' if args.seconds / wall >= target else 'NOT met'})")
    print(f"  wall {wall:.2f} s, CPU {cpu:.2f} s -> {args.seconds / wall:.2f}x faster than real "
          f"time{verdict}")
    n = max(tm.steps, 1)
    for name, v in (("network (waited for)" if not sequential else "network", tm.network_s),
                    ("physics", tm.physics_s), ("learning+sensors+record", tm.learning_s),
                    ("other", tm.other_s)):
        print(f"  {name:<24} {v:7.2f} s  {100 * v / wall:5.1f} %  {1e3 * v / n:.3f} ms/step")
    print(f"  network window (busy)    {tm.network_busy_s:7.2f} s  {1e3 * tm.network_busy_s / n:.3f} "
          f"ms/step")
    print(f"  thread CPU: network window {worker_cpu[0]:.2f} s ({1e3 * worker_cpu[0] / n:.3f} "
          f"ms/step), everything else (main thread) {main_cpu:.2f} s ({1e3 * main_cpu / n:.3f} "
          f"ms/step)")
