"""Hot-path cost of FORCE learning and the sensor path, per 20 ms loop step.

``python -m tigrillo_lib.bench force [--batch 1 8] [--inputs 300 600] [--steps 500] [--repeats 5]``.
Prints the best-of-repeats wall time per call (microseconds) of

- ``force.rls_step`` (float64), pure and ``inplace=True``, for each batch size B and input
  count N (M = 4 outputs), and with a per-learner ``learn`` mask;
- ``force.readout`` alone (the closed-loop phase: learning off);
- ``SensorPath.step`` with learning off and on (impulse noise drawn), for each B;
- ``MixingSchedule.at_step`` and ``teacher`` (per step).

The closed loop's whole step should stay near 2 ms (SPEC budget of the loop's owner); the
machine load is printed, since the cores are shared.
"""

from __future__ import annotations

import argparse
import os
import time

import torch


def _best_us(fn, steps: int, repeats: int) -> str:
    """``"wall/cpu"``: best-of-repeats wall and process CPU time per call, in us. On a loaded
    machine the CPU time (1 thread) is the better guess of the idle wall time."""
    fn()  # warm-up
    wall = cpu = float("inf")
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(steps):
            fn()
        wall = min(wall, (time.perf_counter() - t0) / steps)
        cpu = min(cpu, (time.process_time() - c0) / steps)
    return f"{wall * 1e6:.0f}/{cpu * 1e6:.0f}"


def main(argv: list[str]) -> None:
    from tigrillo_lib import counter_noise, force
    from tigrillo_lib.sensors import SensorPath

    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.bench force")
    parser.add_argument("--batch", type=int, nargs="+", default=[1, 8])
    parser.add_argument("--inputs", type=int, nargs="+", default=[300, 600])
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, {torch.get_num_threads()} threads, "
          f"load average {os.getloadavg()[0]:.2f} (1 min) on {os.cpu_count()} cores")

    g = torch.Generator().manual_seed(0)
    print(f"\nRLS (float64, M = 4), us per call (wall/cpu), best of {args.repeats}")
    print(f"{'B':>3} {'N':>5} {'pure':>12} {'inplace':>12} {'masked':>12} {'readout':>12}")
    for n in args.inputs:
        for b in args.batch:
            st = force.init_rls(force.RLSConfig(), n, 4, seeds=list(range(b)))
            st = force.RLSState(st.w.clone(), st.P.clone())
            x = 20.0 * torch.randn(b, n, generator=g, dtype=torch.float64) - 30.0
            f = torch.randn(b, 4, generator=g, dtype=torch.float64)
            mask = torch.ones(b, dtype=torch.bool)
            mask[0] = False
            pure = _best_us(lambda st=st, x=x, f=f: force.rls_step(st, x, f), args.steps, args.repeats)
            inpl = _best_us(lambda st=st, x=x, f=f: force.rls_step(st, x, f, inplace=True),
                            args.steps, args.repeats)
            masked = _best_us(lambda st=st, x=x, f=f, m=mask: force.rls_step(st, x, f, m, inplace=True),
                              args.steps, args.repeats)
            ro = _best_us(lambda st=st, x=x: force.readout(st.w, x), args.steps, args.repeats)
            print(f"{b:>3} {n:>5} {pure:>12} {inpl:>12} {masked:>12} {ro:>12}")

    print(f"\nSensor path (float64, 4 channels), us per step (wall/cpu), best of {args.repeats}")
    print(f"{'B':>3} {'off':>12} {'learning':>12}")
    path = SensorPath()
    for b in args.batch:
        s = path.init_state(b, seeds=0, knee_deg=30.0)
        knee = 30.0 + torch.randn(b, 4, generator=g, dtype=torch.float64)
        off = _best_us(lambda s=s, k=knee: path.step(s, k, False), 4 * args.steps, args.repeats)
        on = _best_us(lambda s=s, k=knee: path.step(s, k, True), 4 * args.steps, args.repeats)
        print(f"{b:>3} {off:>12} {on:>12}")

    sch = force.MixingSchedule()
    b = max(args.batch)
    keys = counter_noise.learner_keys(range(b), "teacher")
    target = torch.zeros(b, 4, dtype=torch.float64)
    at = _best_us(lambda: sch.at_step(3000), 4 * args.steps, args.repeats)
    te = _best_us(lambda: sch.teacher(target, keys, 7), 4 * args.steps, args.repeats)
    print(f"\nMixingSchedule.at_step: {at} us; teacher (B={b}): {te} us (wall/cpu)")
    print(f"load average after: {os.getloadavg()[0]:.2f}")
