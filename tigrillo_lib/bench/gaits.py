"""Gait-search speed: one CMA-ES generation vs a raw ``mujoco.rollout``, and a full search.

``python -m tigrillo_lib.bench gaits [--repeats 3] [--generations 60] [--nthread 2]``

Prints, best of ``--repeats``:

- one generation through :class:`tigrillo_lib.gaits.RolloutEvaluator` (25 CPGs integrated,
  held at 50 Hz, rolled out for 20 s at 1 ms, scored), split into CPG / rollout / scoring;
- a raw ``mujoco.rollout.Rollout(nthread).rollout`` of the same controls and steps (the
  controls precomputed, outputs allocated by mujoco as a plain call does);
- their ratio (target <= 1.3);
- the wall time of a full walking search of ``--generations`` generations (target <= 10 min
  for 60 on 2 cores), no checkpoint, seed 1.

Timings on a shared machine are noisy: the 1-minute load average is printed with each.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def _load() -> str:
    try:
        return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    except OSError:
        return "load n/a"


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.bench gaits")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--generations", type=int, default=60,
                        help="generations of the full search (0 skips it)")
    parser.add_argument("--nthread", type=int, default=2)
    parser.add_argument("--duration-s", type=float, default=20.0)
    args = parser.parse_args(argv)

    import mujoco
    import mujoco.rollout
    import torch

    from tigrillo_lib import cpg, gaits

    torch.set_num_threads(2)
    rc = gaits.RolloutConfig(duration_s=args.duration_s, nthread=args.nthread)
    rng = np.random.default_rng(0)
    params = [cpg.CPGParams.from_normalised(np.clip(0.5 + 0.2 * rng.standard_normal(9), 0, 1))
              for _ in range(25)]
    print(f"cores {os.cpu_count()}, nthread {args.nthread}, 25 rollouts x "
          f"{args.duration_s:g} s at 1 ms = {25 * int(args.duration_s * 1000)} steps", flush=True)

    with gaits.RolloutEvaluator(rollout=rc) as ev:
        ctrl = ev.controls(params)
        model, s0 = ev.model, ev.initial_state
        raw_datas = [mujoco.MjData(model) for _ in range(max(1, args.nthread))]
        raw_pool = mujoco.rollout.Rollout(nthread=args.nthread if args.nthread > 1 else 0)
        ev.evaluate(params)  # warm up (buffers, thread pool)
        gen, parts, raw = [], [], []
        for r in range(args.repeats):
            t0 = time.perf_counter()
            c = ev.controls(params)
            t1 = time.perf_counter()
            st = ev.rollout(c)
            t2 = time.perf_counter()
            ev.score(st)
            t3 = time.perf_counter()
            gen.append(t3 - t0)
            parts.append((t1 - t0, t2 - t1, t3 - t2))
            print(f"  generation {r}: {t3 - t0:6.2f} s (cpg {t1 - t0:.2f}, rollout {t2 - t1:.2f},"
                  f" score {t3 - t2:.2f})  {_load()}", flush=True)
            t0 = time.perf_counter()
            raw_pool.rollout(model, raw_datas, s0[None], ctrl,
                             initial_warmstart=np.zeros((1, model.nv)))
            raw.append(time.perf_counter() - t0)
            print(f"  raw rollout {r}: {raw[-1]:6.2f} s  {_load()}", flush=True)
        raw_pool.close()
    best_gen, best_raw = min(gen), min(raw)
    i = int(np.argmin(gen))
    print(f"one generation (best of {args.repeats}): {best_gen:.2f} s "
          f"[cpg {parts[i][0]:.2f} s, rollout {parts[i][1]:.2f} s, score {parts[i][2]:.2f} s]")
    print(f"raw mujoco.rollout (best of {args.repeats}): {best_raw:.2f} s "
          f"({25 * int(args.duration_s * 1000) / best_raw / 1e3:.0f} k steps/s)")
    print(f"ratio generation / raw: {best_gen / best_raw:.2f} (target <= 1.3)", flush=True)

    if args.generations > 0:
        cfg = gaits.SearchConfig(gait="walking", seed=1, generations=args.generations,
                                 rollout=rc)
        t0 = time.perf_counter()
        res = gaits.search_gait(cfg, checkpoint=False, progress=True)
        wall = time.perf_counter() - t0
        print(f"full walking search, {args.generations} generations: {wall:.0f} s "
              f"({wall / 60:.1f} min, {wall / args.generations:.2f} s/generation; target <= 10 min "
              f"for 60)  best fitness {res.cma.best_fitness:.2f} m  {_load()}", flush=True)
