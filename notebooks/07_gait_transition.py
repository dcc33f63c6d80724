# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python (tigrillo)
#     language: python
#     name: tigrillo
# ---

# %% [markdown]
# # 07 · Gait transition through a control input (paper §3.3)
#
# Paper: "the network is trained to produce both gaits presented previously (walking and
# bounding). Again, a simple high level control input is used during and after training to
# control the gait transition. For this experiment, the reservoir was made more powerful by
# increasing the number of populations to 600 and the number of neurons per population to
# 100. The total learning time for this experiment was 200 seconds." Only a figure in the
# paper; SPEC §6 asks for the FL-FR phase difference (walking near 180°, bounding near 0°)
# before and after the switch, and the cycles it takes to switch.
#
# What `control.gait_transition` does, and the choices (none of them is in the paper):
#
# - **Reservoir.** 600 populations × 100 neurons (paper; the experiment's config default),
#   one control-input population wired like a sensor population, DC 40 pA per unit.
# - **Control values.** Walking 0, bounding 4 (0 / 160 pA, the range of the processed knee
#   sensors' DC). The brief's example was 0 / 1; 1 unit is only 40 pA against the 2 nA noise
#   on every neuron, so we use the sensors' scale. A config field (`control_values`).
# - **Training.** Alternating blocks of 20 s, ten in all (200 s, paper), ending on walking
#   so that the test's first segment continues the last trained gait. Split: 100 s open loop
#   then 100 s mixing (F 0 → 0.95), so both gaits are seen in both phases.
# - **Phase at the switches.** The targets come from one CPG integration over all blocks:
#   at a gait change FL's phase and all radii are kept, the other legs start at the new
#   gait's locked relations to FL, and the hip targets are cross-faded over 0.5 s from the old
#   gait (integrated on) to the new one, so the teacher never jumps (without the cross-fade
#   the change of offsets and duty factors is a step of up to tens of degrees).
# - **Test.** Free running (F = 1, no teacher, RLS off): walking 15 s → bounding 15 s →
#   walking 15 s, switched only by the control value.
# - **Measurements.** FL-FR phase lag of the readout in sliding windows of 3 cycles (hop a
#   quarter cycle); per switch: the relation in the last window before it and over the
#   second half of the new segment, each against the gait's target FL-FR (measured on its
#   CPG); cycles until FL-FR is within 45° of the new gait's (and stays so for a cycle of
#   windows; windows centred on the switch + j hops, resolution about half a cycle);
#   `switched` = reached, held, still within 45° over the segment's second half, and the FL
#   readout's frequency there within 10 % of the gait's (a noisy readout's FL-FR wanders and
#   can cross the band by chance); the torso's minimum uprightness (fallen: below cos 60°).

# %% tags=["parameters"]
smoke = False          # small, fast run (CI)
seed = 0
n_seeds = 3
n_populations = 600
neurons_per_population = 100
block_s = 20.0
open_loop_s = 100.0
ramp_s = 100.0
test_segment_s = 15.0
gaits_dir = "data/gaits"       # relative to the repo root
figures_dir = "figures"        # relative to the repo root
results_dir = "data/results"

# %%
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from tigrillo_lib import control, experiments, io, metrics, paths, plots
from tigrillo_lib.loop import LoopConfig
from tigrillo_lib.snn.reservoir import ReservoirConfig

torch.set_num_threads(2)
FIG = paths.resolve(figures_dir)
RES = paths.resolve(results_dir)
paths.GAITS = paths.resolve(gaits_dir)
if smoke:
    n_seeds, n_populations, neurons_per_population = 1, 18, 10
    block_s, open_loop_s, ramp_s, test_segment_s = 2.0, 4.0, 4.0, 5.0
seeds = [seed + i for i in range(n_seeds)]
exp = control.GaitTransitionExperiment(
    loop=LoopConfig(reservoir=ReservoirConfig(n_populations=n_populations,
                                              neurons_per_population=neurons_per_population,
                                              n_control=1)),
    block_s=block_s, open_loop_s=open_loop_s, ramp_s=ramp_s, test_segment_s=test_segment_s)
t0 = time.perf_counter()
res = control.cached_gait_transition(exp, seeds)
wall_s = time.perf_counter() - t0
print(res.status, f"{wall_s:.0f} s (0 if cached)", res.timing)
print("target FL-FR of each gait (deg):", res.target_fl_fr_deg)

# %% [markdown]
# ## The paper's figure: gait switching by the control input
#
# Seed 0, free-running test: the control value, the four readouts, and the FL-FR phase lag
# of readout and target in sliding windows, with the ±45° bands around each gait's target.

# %%
if res.test.empty:
    print("no test run:", res.status)
else:
    f = res.test[res.test["learner"] == 0]
    t = f["time_s"].to_numpy() - f["time_s"].iloc[0] + 0.02
    fig, ax = plt.subplots(4, 1, figsize=(10, 7), sharex=True,
                           gridspec_kw={"height_ratios": [0.8, 2, 2, 1.6]})
    ax[0].step(t, f["control_0"], where="post", color="k")
    ax[0].set_ylabel("control")
    plots.leg_lines(ax[1], t, f[[f"target_{leg}" for leg in plots.LEGS]].to_numpy(), lw=0.8)
    ax[1].set_ylabel("target (deg)")
    plots.leg_lines(ax[2], t, f[[f"readout_{leg}" for leg in plots.LEGS]].to_numpy(), lw=0.8)
    ax[2].set_ylabel("readout (deg)")
    ax[2].legend(plots.LEGS, fontsize=7, ncol=4, loc="upper right")
    ph = res.phase[res.phase["seed"] == seeds[0]]
    for kind, color in (("target", "0.5"), ("readout", "tab:purple")):
        p = ph[ph["signal"] == kind]
        ax[3].plot((p["t_start_s"] + p["t_end_s"]) / 2, p["fl_fr_deg"], ".", ms=3, color=color,
                   label=kind)
    for g, v in res.target_fl_fr_deg.items():
        for c in (v - 360, v, v + 360):
            ax[3].axhspan(c - exp.phase_tol_deg, c + exp.phase_tol_deg, alpha=0.1,
                          color="tab:blue" if g == exp.gaits[0] else "tab:orange")
    ax[3].set_ylim(0, 360)
    ax[3].set_yticks([0, 90, 180, 270, 360])
    ax[3].set_ylabel("FL-FR lag (deg)")
    ax[3].set_xlabel("time in the free-running test (s)")
    ax[3].legend(fontsize=7)
    for a in ax:
        for b in exp.test_schedule().boundaries_s[1:-1]:
            a.axvline(b, color="k", lw=0.6, ls=":")
    plots.savefig(fig, FIG / "07_gait_transition_test.png")

# %% [markdown]
# ## FL-FR across the switches, every seed

# %%
sw = res.switches
if len(sw):
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
    for s in seeds:
        p = res.phase[(res.phase["seed"] == s) & (res.phase["signal"] == "readout")]
        ax[0].plot((p["t_start_s"] + p["t_end_s"]) / 2, p["fl_fr_deg"], ".", ms=3,
                   label=f"seed {s}")  # markers: a line would streak across the 0/360 wrap
    for b in exp.test_schedule().boundaries_s[1:-1]:
        ax[0].axvline(b, color="k", lw=0.6, ls=":")
    ax[0].set_ylim(0, 360)
    ax[0].set_ylabel("readout FL-FR lag (deg)")
    ax[0].set_xlabel("window centre, time in test (s)")
    ax[0].legend(fontsize=7)
    lab = [f"{r['from'][:4]}→{r['to'][:4]}" for _, r in sw.drop_duplicates("switch").iterrows()]
    for s in seeds:
        d = sw[sw["seed"] == s]
        ax[1].plot(d["switch"] - 0.1, d["before_err_deg"], "o", label=f"seed {s} before")
        ax[1].plot(d["switch"] + 0.1, d["after_err_deg"], "s", label=f"seed {s} after")
    ax[1].axhline(exp.phase_tol_deg, color="k", ls="--", lw=0.8)
    ax[1].set_ylim(0, 180)
    ax[1].set_xticks(sorted(sw["switch"].unique()), lab)
    ax[1].set_ylabel("|FL-FR − gait's target| (deg)")
    ax[1].legend(fontsize=6)
    plots.savefig(fig, FIG / "07_gait_transition_phase.png")
sw

# %% [markdown]
# ## Over seeds

# %%
keep = ["before_err_deg", "after_err_deg", "cycles_to_switch", "upright_min"]
over = (metrics.summarise_over_seeds(sw, metrics=keep, by=["switch"],
                                     thresholds={"after_err_deg": ("<=", exp.phase_tol_deg)})
        if len(sw) else pd.DataFrame())
counts = {}
if len(sw):
    counts = {"switched": int(sw["switched"].sum()),
              "upright": int((sw["upright_min"] >= experiments.UPRIGHT_MIN).sum()),
              "switches": int(len(sw))}
print("switches done / upright, of all (seed, switch):", counts)
over

# %% [markdown]
# ## Metrics file and budget
#
# `python -m tigrillo_lib.bench control` times the 600 × 100 training (a short measured
# run and its extrapolation to 200 s); the measured wall time of this run is written below.
# Measured 2026-12-13 on the shared 2-core machine (load average 9-12): 4 s of learning took
# 70.7 s wall, 15.9 s CPU (one thread: the reservoir kernel gives each thread whole networks),
# i.e. 200 s of learning ≈ 13 min CPU per seed, about 13 min wall on an idle machine for one
# seed and ≈ 20-40 min for the default 3 seeds in one batch (two threads), plus 45 s of test
# (≈ 3 min CPU per seed). At the load seen (≈ 10 on 2 cores) the wall time was 4.4× the CPU
# time: ≈ 1 h per seed. The target (≤ 5 min for the training) is not met. Smoke: under
# 90 s wall at load ≤ 5 (20 s CPU); 71 s wall measured at load 11.

# %%
out = {
    "smoke": smoke, "seeds": seeds, "gaits": list(exp.gaits),
    "control_values": list(exp.control_values),
    "sizes": {"n_populations": n_populations, "neurons_per_population": neurons_per_population},
    "durations_s": {"block": block_s, "open_loop": open_loop_s, "ramp": ramp_s,
                    "test_segment": test_segment_s, "crossfade": exp.crossfade_s},
    "test_sequence": [exp.gaits[i] for i in exp.test_sequence],
    "phase_tol_deg": exp.phase_tol_deg, "target_fl_fr_deg": res.target_fl_fr_deg,
    "status": res.status,
    "per_switch": sw.replace({np.nan: None}).to_dict(orient="records"),
    "over_seeds": over.replace({np.nan: None}).to_dict(orient="records"),
    "counts": counts, "timing": res.timing, "notebook_wall_s": wall_s,
}
io.write_json(RES / "07_gait_transition.json", out)
