"""One trained controller replayed with the torch and the NEST brain, side by side (issue #45).

``python -m tigrillo_lib.bench brains [--populations 30] [--seeds 5] [--learn 20 40]
[--replay 30] [--condition tuned+lp4] [--gait walking-refined] [--lowpass 2]``.
Trains the gait on the condition's loop (``experiments.notebook_experiment``, no disturbance
tests), saves the controller to a temporary folder and prints
:func:`tigrillo_lib.experiments.compare_brains`: per seed and brain the readout's frequency,
phase relations, upright, the network's wall time per simulated second and the replay's;
per seed the NEST replay against the torch one (within 5 % and 15 degrees: ``freq_ok``,
``phase_ok``). Needs NEST and PyNN (``pip install .[pynn]``); without them it says so and
returns. The machine load is printed, since the cores are shared.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path


def main(argv: list[str]) -> None:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.bench brains")
    parser.add_argument("--populations", type=int, default=30)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--learn", type=float, nargs=2, default=[20.0, 40.0],
                        metavar=("OPEN_LOOP_S", "RAMP_S"))
    parser.add_argument("--replay", type=float, default=30.0, help="free run of each replay (s)")
    parser.add_argument("--condition", default="tuned+lp4")
    parser.add_argument("--gait", default="walking-refined")
    parser.add_argument("--lowpass", type=float, default=2.0, help="taught target's cut-off (Hz)")
    args = parser.parse_args(argv)
    try:
        from tigrillo_lib.snn.pynn_export import import_pynn_nest

        import_pynn_nest()
    except ImportError as e:
        print(f"bench brains skipped: {e}")
        return
    import pandas as pd

    from tigrillo_lib import experiments

    print(f"load average {os.getloadavg()[0]:.2f} (1 min) on {os.cpu_count()} cores")
    exp = experiments.notebook_experiment(
        args.gait, args.condition, n_populations=args.populations, open_loop_s=args.learn[0],
        ramp_s=args.learn[1], test_s=max(10.0, args.replay), target_lowpass_hz=args.lowpass,
        disturbances=(), sensors_cut_test=False)
    seeds = list(range(args.seeds))
    t0 = time.perf_counter()
    result = experiments.train_and_test(exp, seeds, progress=False)
    print(f"trained {args.gait} on {args.condition}, {args.populations} populations, seeds {seeds}: "
          f"{time.perf_counter() - t0:.1f} s wall, status {result.status}")
    if result.status.get("learning") != "ok":
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "ctrl"
        experiments.save_controller(path, result)
        df = experiments.compare_brains(path, args.replay)
    with pd.option_context("display.width", 250, "display.max_columns", 30):
        print(df.round(4).to_string(index=False))
    nest = df[df["brain"] == "nest"]
    print(f"NEST against torch: frequency within 5 % in {int(nest['freq_ok'].sum())}/{len(nest)}, "
          f"phases within 15 deg in {int(nest['phase_ok'].sum())}/{len(nest)}, upright "
          f"{int(nest['upright'].sum())}/{len(nest)}; network ms per simulated s (median): torch "
          f"{df.loc[df['brain'] == 'torch', 'network_ms_per_sim_s'].median():.1f}, NEST "
          f"{nest['network_ms_per_sim_s'].median():.1f}")
