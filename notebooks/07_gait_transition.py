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
#   one control-input population wired like a sensor population, its DC per unit the
#   preset's sensor DC (`control.control_reservoir`: wired and noised like a sensor
#   population, a control unit must carry a sensor unit's current to be as visible).
# - **Runs.** A default run learns the paper's reservoir and the best (`tuned+lp3`) on 2 seeds
#   (about 10 min); `full` also `tuned` without the low-pass, and 3 seeds (the committed text
#   below reads a full run's numbers where it says 3 seeds).
# - **Two reservoirs** (`experiments.RESERVOIR_PRESETS`, as in notebooks 04-06), both run:
#   `spec`, SPEC §3 literally (noise SD 2 nA, sensor and control DC 40 pA per unit,
#   inter-population synapses of w_res nA), whose monitors carry no information about the
#   inputs (held-out R² ≈ 0), shown as the comparison; and `tuned`, the stated deviation
#   (noise SD 0.2 nA, sensor and control DC 0.4 nA per unit, inter-population synapses of
#   10·w_res nA). A third condition, `tuned+lp3`, is the tuned reservoir with the monitor
#   state low-passed at 3 Hz before the readout, as in notebooks 05 and 06
#   (`control.control_loop("tuned+lp3", ...)`, `LoopConfig.monitor_filter_hz`).
# - **Control values.** Walking 0, bounding 4 (0-4 sensor units, the range of the processed
#   knee sensors' values). The brief's example was 0 / 1; with `paper` 1 unit is only 40 pA
#   against the 2 nA noise on every neuron, so we use the sensors' range. A config field
#   (`control_values`).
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
# True (`nox -s reproduce -- --full`): 3 seeds and the tuned reservoir without the low-pass
# too; False: 2 seeds, the paper's reservoir against the best (tuned+lp3)
full = False
n_seeds = None  # None: 3 with full, else 2
conditions = None  # experiments.parse_condition: "<preset>[+lp<Hz>]"; None: as `full` says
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
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from tigrillo_lib import control, experiments, metrics, plots
from tigrillo_lib.infra import io, notebook

FIG, RES = notebook.setup(figures_dir, results_dir, gaits_dir)
if n_seeds is None:
    n_seeds = 3 if full else 2
if conditions is None:
    conditions = ["tuned", "paper", "tuned+lp3"] if full else ["paper", "tuned+lp3"]
if smoke:
    n_seeds, n_populations, neurons_per_population = 1, 18, 10
    block_s, open_loop_s, ramp_s, test_segment_s = 2.0, 4.0, 4.0, 5.0
seeds = [seed + i for i in range(n_seeds)]
runs, wall_s = {}, {}  # condition -> GaitTransitionResult, notebook wall time
for preset in conditions:
    exp = control.GaitTransitionExperiment(
        loop=control.control_loop(preset, n_populations, neurons_per_population),
        block_s=block_s, open_loop_s=open_loop_s, ramp_s=ramp_s, test_segment_s=test_segment_s)
    t0 = time.perf_counter()
    runs[preset] = res = control.cached_gait_transition(exp, seeds)
    wall_s[preset] = time.perf_counter() - t0
    if len(res.switches):
        res.switches.insert(0, "reservoir", preset)
    print(preset, res.status, f"{wall_s[preset]:.0f} s (0 if cached)", res.timing)
print("target FL-FR of each gait (deg):", res.target_fl_fr_deg)
sw = pd.concat([r.switches for r in runs.values()], ignore_index=True)

# %% [markdown]
# ## The paper's figure: gait switching by the control input
#
# Seed 0, free-running test, one figure per reservoir: the control value, the four readouts,
# and the FL-FR phase lag of readout and target in sliding windows, with the ±45° bands
# around each gait's target.

# %%
for preset, res in runs.items():
    exp = res.experiment
    if res.test.empty:
        print(preset, "no test run:", res.status)
        continue
    f = res.test[res.test["learner"] == 0]
    t = f["time_s"].to_numpy() - f["time_s"].iloc[0] + 0.02
    fig, ax = plt.subplots(4, 1, figsize=(10, 7), sharex=True,
                           gridspec_kw={"height_ratios": [0.8, 2, 2, 1.6]})
    ax[0].step(t, f["control_0"], where="post", color="k")
    ax[0].set_ylabel("control")
    ax[0].set_title(f"{preset} reservoir", fontsize=8)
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
    plots.savefig(fig, FIG / f"07_gait_transition_test_{preset.replace('+', '-')}.png")

# %% [markdown]
# ## FL-FR across the switches, every seed and reservoir

# %%
if len(sw):
    fig, ax = plt.subplots(len(runs), 2, figsize=(10, 3.4 * len(runs)), squeeze=False)
    for i, (preset, res) in enumerate(runs.items()):
        exp, d_sw = res.experiment, res.switches
        if d_sw.empty:
            continue
        for s in seeds:
            p = res.phase[(res.phase["seed"] == s) & (res.phase["signal"] == "readout")]
            ax[i, 0].plot((p["t_start_s"] + p["t_end_s"]) / 2, p["fl_fr_deg"], ".", ms=3,
                          label=f"seed {s}")  # markers: a line would streak across the 0/360 wrap
        for b in exp.test_schedule().boundaries_s[1:-1]:
            ax[i, 0].axvline(b, color="k", lw=0.6, ls=":")
        ax[i, 0].set_ylim(0, 360)
        ax[i, 0].set_ylabel(f"{preset}: readout FL-FR lag (deg)", fontsize=8)
        ax[i, 0].set_xlabel("window centre, time in test (s)")
        ax[i, 0].legend(fontsize=7)
        lab = [f"{r['from']} → {r['to']}" for _, r in d_sw.drop_duplicates("switch").iterrows()]
        for s in seeds:
            d = d_sw[d_sw["seed"] == s]
            ax[i, 1].plot(d["switch"] - 0.1, d["before_err_deg"], "o", label=f"seed {s} before")
            ax[i, 1].plot(d["switch"] + 0.1, d["after_err_deg"], "s", label=f"seed {s} after")
        ax[i, 1].axhline(exp.phase_tol_deg, color="k", ls="--", lw=0.8)
        ax[i, 1].set_ylim(0, 180)
        ax[i, 1].set_xticks(sorted(d_sw["switch"].unique()), lab)
        ax[i, 1].set_ylabel(f"{preset}: |FL-FR − gait's target| (deg)", fontsize=8)
        ax[i, 1].legend(fontsize=6)
    plots.savefig(fig, FIG / "07_gait_transition_phase.png")
sw

# %% [markdown]
# ## Over seeds

# %%
tol = next(iter(runs.values())).experiment.phase_tol_deg
keep = ["before_err_deg", "after_err_deg", "cycles_to_switch", "upright_min"]
over = (metrics.summarise_over_seeds(sw, metrics=keep, by=["reservoir", "switch"],
                                     thresholds={"after_err_deg": ("<=", tol)})
        if len(sw) else pd.DataFrame())
counts, per_seed = {}, []
for preset, r in runs.items():
    d = r.switches
    if len(d):
        ts = control.transition_summary(d)
        ts.insert(0, "reservoir", preset)
        per_seed.append(ts)
        counts[preset] = {"switched": int(d["switched"].sum()),
                          "upright": int((d["upright_min"] >= experiments.UPRIGHT_MIN).sum()),
                          "switches": int(len(d)),
                          # issue 6: every switch of the seed done within 5 cycles, upright
                          "seeds_working": int(ts["works"].sum()), "seeds": int(len(ts))}
per_seed = pd.concat(per_seed, ignore_index=True) if per_seed else pd.DataFrame()
print("switches done / upright, of all (seed, switch), per reservoir:", counts)
over

# %%
per_seed

# %% [markdown]
# ### What a full run showed (3 seeds, every condition; `full`, commit 05d5c0c)
#
# The gaits' FL-FR, measured on their CPGs: walking 192.8°, bounding 0°. Both run at 1.44 Hz.
#
# - **`tuned+lp3`** (monitors low-passed at 3 Hz): in 3 of 3 seeds the readout switches
#   walk → bound → walk by the control value alone, and the robot stays upright after both
#   switches (the torso never more than 38° from vertical). Before each switch the readout's
#   FL-FR is within 0.2-7.5° of the old gait's. Each switch comes within 45° of the new
#   gait's in 0.5-1.25 cycles and holds; over the second half of the new segment it is within
#   0.4-6.7° of it, with the FL readout at 1.42-1.48 Hz. So issue 6's transition criteria
#   (both switches within 45° within 5 cycles in at least 2 of 3 seeds, the robot upright)
#   are met in 3 of 3.
# - **`tuned`** without the low-pass: no switch is done (0 of 6), and the robot tilts past
#   60° after every switch. Before the first switch the readout is within 12° of the walk's
#   FL-FR in 2 of 3 seeds; after it, none holds the new gait's relation at the gait's
#   frequency (the FL readout runs at 1.1-3.9 Hz).
# - **`spec`** (SPEC §3 literally): no switch is done (0 of 6); the readout's FL-FR is 28-133°
#   from the old gait's before the switches, as expected of a reservoir whose monitors carry
#   no information about the inputs. The robot stays upright after 4 of the 6 switches.
#
# With the walk written before (noise-aware seed 1) `tuned+lp3` switched in 2 of 3 seeds
# (the third tilted past 60° in the bound and did not walk again); with the plain search's
# walk, no seed did both switches upright.

# %% [markdown]
# ## Metrics file and budget
#
# `python -m tigrillo_lib.bench control --full [--preset tuned]` times the 600 × 100
# training of one reservoir (200 s of learning); the README's "Speed of the closed loop"
# gives its figures. Below is this run's own cost per condition, each condition training its
# seeds in one batch: the wall time of the 200 s of learning and of the 45 s test, and where
# the learning's time went (the main thread waiting on the network, the bodies, the readout
# and RLS updates; the network's own time runs beside the bodies on a worker thread). A
# condition loaded from the cache shows the timing of the run that computed it; `notebook
# wall` is this notebook's time for it (about 0 when cached).

# %%
BUDGET_COLUMNS = {  # timing key -> the table's column
    "learning_wall_s": "learning wall (s)", "test_wall_s": "test wall (s)",
    "learning_network_s": "learning: waiting on the network (s)",
    "learning_network_busy_s": "learning: network busy (s)",
    "learning_physics_s": "learning: bodies (s)",
    "learning_learning_s": "learning: readout and RLS (s)"}
budget = (pd.DataFrame({p: r.timing for p, r in runs.items()}).T
          .reindex(columns=list(BUDGET_COLUMNS)).rename(columns=BUDGET_COLUMNS).round(1))
budget.insert(0, "seeds in the batch", len(seeds))
budget["notebook wall (s)"] = pd.Series(wall_s).round(1)
budget

# %%
first = next(iter(runs.values())).experiment
out = {
    "smoke": smoke, "seeds": seeds, "gaits": list(first.gaits),
    "control_values": list(first.control_values),
    "sizes": {"n_populations": n_populations, "neurons_per_population": neurons_per_population},
    "conditions": {p: {"reservoir_preset": experiments.RESERVOIR_PRESETS[experiments.parse_condition(p)[0]],
                       "control_dc_pA_per_unit": r.experiment.loop.reservoir.control_dc_pA_per_unit,
                       "monitor_filter_hz": r.experiment.loop.monitor_filter_hz}
                   for p, r in runs.items()},
    "durations_s": {"block": block_s, "open_loop": open_loop_s, "ramp": ramp_s,
                    "test_segment": test_segment_s, "crossfade": first.crossfade_s},
    "test_sequence": [first.gaits[i] for i in first.test_sequence],
    "phase_tol_deg": tol, "target_fl_fr_deg": next(iter(runs.values())).target_fl_fr_deg,
    "status": {p: r.status for p, r in runs.items()},
    "per_switch": sw.replace({np.nan: None}).to_dict(orient="records"),
    "per_seed": per_seed.replace({np.nan: None}).to_dict(orient="records"),
    "over_seeds": over.replace({np.nan: None}).to_dict(orient="records"),
    "counts": counts, "timing": {p: r.timing for p, r in runs.items()},
    "notebook_wall_s": wall_s,
}


def reading(preset):
    c = counts.get(preset)
    if c is None:
        return f"{preset}: no test run ({runs[preset].status})" if preset in runs else "not run"
    return (f"{preset}: both switches done and upright in {c['seeds_working']}/{c['seeds']} "
            f"seeds; switches done {c['switched']}/{c['switches']}, upright after "
            f"{c['upright']}/{c['switches']}")


others = [p for p in runs if p != "paper"]
best = max(others, key=lambda p: (counts.get(p, {}).get("seeds_working", -1),
                                  counts.get(p, {}).get("switched", -1)), default=None)
# the paper's claim of this section, as SUMMARY.md's claims table shows it
out["verdict"] = [{
    "claim": "§3.3 the control input switches the learned gait walk → bound → walk",
    "paper_setup": reading("paper"), "best_setup": reading(best) if best else "not run",
    "deviation": experiments.deviation(best),
    "figure": f"figures/07_gait_transition_test_{(best or 'paper').replace('+', '-')}.png"}]
io.write_json(RES / "07_gait_transition.json", out)
# the tidy table: one row per condition, seed and test (each switch, then the seed's verdict
# over its switches); pandas: io.read_tidy("07_gait_transition")
if len(sw):
    io.write_tidy(RES / "07_gait_transition.csv", pd.concat([
        sw.rename(columns={"reservoir": "condition"})
        .assign(test="switch " + sw["switch"].astype(str) + ": " + sw["from"] + " to " + sw["to"]),
        per_seed.rename(columns={"reservoir": "condition"}).assign(test="transition")],
        ignore_index=True))
