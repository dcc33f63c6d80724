"""Wall time of the gait-transition training (600 populations x 100 neurons, 200 s of learning).

``python -m tigrillo_lib.bench control [--sim-s 4] [--full] [--populations 600] [--neurons 100]
[--batch 1] [--repeats 2] [--threads 2] [--n-parts N] [--preset paper]``.

By default it times a *shorter* run of ``--sim-s`` seconds of learning (open loop, RLS on,
the control input switching gait every 2 s, exactly the training's per-step work) and
extrapolates linearly to 200 s, clearly labelled as an extrapolation; ``--full`` runs the
whole 200 s once. Per step the cost is constant (network, body, RLS), so linear
extrapolation is sound; the machine is shared, so it prints wall and process CPU time (the
CPU time is the better guess of the idle-machine wall time with one busy thread; with two
threads the wall time lies between CPU/2 and CPU) and the load average. Target: <= 5 min.
``--preset`` picks the preset (``control.control_loop``: ``paper``, ``code``, ``tuned``). The
presets differ only in numbers, but the timing does depend on them: the ``tuned`` reservoir
fires more, and the spike propagation costs with the spikes (measured: 141 s ``tuned``
against 93 s ``paper``, then named ``spec``, for the full 200 s on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import torch

LEARNING_S = 200.0
TARGET_S = 300.0


def _build(populations: int, neurons: int, batch: int, n_parts: int | None, preset: str = "paper"):
    from tigrillo_lib.control import control_loop
    from tigrillo_lib.loop import ClosedLoop

    cfg = control_loop(preset, populations, neurons)
    t0 = time.perf_counter()
    loop = ClosedLoop(cfg, list(range(batch)), n_parts=n_parts)  # overlap: ClosedLoop's choice
    return loop, time.perf_counter() - t0


def _inputs(n: int, batch: int):
    from tigrillo_lib import cpg
    from tigrillo_lib.control import ControlSchedule, piecewise_cpg_targets

    walk = cpg.CPGParams.midpoint("walking")
    bound = cpg.CPGParams.midpoint("bounding")
    block_steps = 100
    n_blocks = max(1, -(-n // block_steps))
    blocks = [((walk, bound)[i % 2], block_steps * 0.02) for i in range(n_blocks)]
    tg = piecewise_cpg_targets(blocks, crossfade_s=0.5).targets_deg[: n + 1]
    sched = ControlSchedule.from_levels([(0.0, 4.0)[i % 2] for i in range(n_blocks)], 2.0)
    ctrl = np.ascontiguousarray(np.repeat(sched.array()[None, :n], batch, axis=0))
    return tg, ctrl


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.bench control")
    parser.add_argument("--sim-s", type=float, default=4.0, help="seconds of learning timed")
    parser.add_argument("--full", action="store_true", help="time the whole 200 s once")
    parser.add_argument("--populations", type=int, default=600)
    parser.add_argument("--neurons", type=int, default=100)
    parser.add_argument("--batch", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--n-parts", type=int, default=None,
                        help="split each network across this many threads (default: "
                             "ClosedLoop's choice by the batch)")
    parser.add_argument("--preset", default="paper", help="preset (paper, code, tuned)")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, load average "
          f"{os.getloadavg()[0]:.2f} (1 min) on {os.cpu_count()} cores")
    loop, build_s = _build(args.populations, args.neurons, args.batch, args.n_parts, args.preset)
    n_neur = args.populations * args.neurons
    print(f"reservoir {args.preset} {args.populations} x {args.neurons} = {n_neur} neurons, batch "
          f"{args.batch}, n_parts {loop.n_parts}: built in {build_s:.1f} s")
    sim_s = LEARNING_S if args.full else args.sim_s
    n = int(round(sim_s / 0.02))
    tg, ctrl = _inputs(n, args.batch)
    F, learn = np.zeros(n), np.ones(n, dtype=bool)
    best_wall = best_cpu = float("inf")
    timing = None
    for _ in range(1 if args.full else args.repeats):
        state = loop.reset()
        t0, c0 = time.perf_counter(), time.process_time()
        _, tr = loop.run(state, tg, F, learn, control=ctrl, progress=args.full)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        if wall < best_wall:
            best_wall, timing = wall, tr.timing
        best_cpu = min(best_cpu, cpu)
        if tr.status != "ok":
            print(f"run stopped: {tr.status} ({tr.reason})")
    per = best_wall / sim_s
    print(f"\nlearning {sim_s:g} s simulated ({n} loop steps): best wall {best_wall:.1f} s, "
          f"CPU {best_cpu:.1f} s ({per:.2f} s wall per simulated s)")
    print(f"  split (wall): network {timing.network_s:.1f} s, physics {timing.physics_s:.1f} s, "
          f"RLS + sensors {timing.learning_s:.1f} s, other {timing.other_s:.1f} s")
    if args.full:
        print(f"MEASURED 200 s training: {best_wall:.0f} s wall ({best_wall / 60:.1f} min), "
              f"target <= {TARGET_S / 60:.0f} min: {'met' if best_wall <= TARGET_S else 'NOT met'}")
    else:
        ext_wall = per * LEARNING_S
        ext_cpu = best_cpu / sim_s * LEARNING_S
        print(f"EXTRAPOLATED (linear from {sim_s:g} s) to 200 s training: {ext_wall:.0f} s wall "
              f"({ext_wall / 60:.1f} min) at this load; CPU {ext_cpu:.0f} s "
              f"({ext_cpu / 60:.1f} min); target <= {TARGET_S / 60:.0f} min: "
              f"{'met' if ext_wall <= TARGET_S else 'NOT met'} (wall)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
