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
# # 15 · Learning through flips: the knee walk's flip (beyond the paper)
#
# Notebook 14's push walk, learned with the knees as sensors and 20 s of learning at F = 1
# after the paper's schedule, meets issue #5's criteria but one: after the flip (3 s on its
# back, then set upright where it lies) its gait is back within 5 cycles in 3 of 5 seeds,
# and in 0-2 of the 5 check seeds at every length of learning at F = 1. The robot stands up
# every time; its loop settles in another rhythm or takes 6-29 cycles to come back. On its
# back the knees hang in the air and feed the reservoir angles it never met while it
# learned, so its readout was never taught what to do there or in the cycles after. (Holding
# the sensed knee angles at their last upright value while the torso is tipped over did not
# mend it: in a scratch run 2 of 5 check seeds came back with the hold as without it.)
#
# Here the robot is flipped while it learns with the loop closed: at the times of
# `flip_plans` (seconds from the start of the learning at F = 1), each flip 3 s, RLS on
# throughout, the motors on the readout alone (`flip_learning.FlipLearningExperiment`). The
# teacher holds the target's timing through the flip and the cycles after it, so RLS
# corrects the readout there too. Everything else is notebook 14's walk: the push walk of
# notebook 13, 300 populations, notebook 10 section 11's sensor and monitor filters, 40 s
# open loop and a 120 s ramp to 0.95, the CPG low-passed at 2 Hz taught.
#
# 1. **Which plan**, chosen on seeds 100-104: each plan of `flip_plans` learned and replayed
#    from home (the free run and the flip); the plan with the most seeds passing both, then
#    the fewest flips and the shortest learning. The first plan is notebook 14's (20 s at
#    F = 1, no flips).
# 2. **The free run and the flip, replayed from home**, on seeds 0-4, the held-out seeds
#    10-14 and 20 more (200-219), beside notebook 14's (read from its results).
# 3. **The pushes** at `push_points` points of the cycle (seeds 0-4 and held-out) and the
#    sensors cut (0-4), as notebooks 13 and 14 replay them.
# 4. **Issue #5's criteria** on the replays.
#
# Found in a scratch run first (disclosed: 40 s at F = 1 with flips at 5 and 20 s into it,
# check seeds 100-104: the gait back after the test flip in 5 of 5, the free run passing in
# 4 of 5; the plans below are that and its neighbours).

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
check_seeds = [100, 101, 102, 103, 104]  # section 1: the plan chosen on these
rate_seeds = list(range(200, 220))       # section 2: notebook 10 section 9's seeds
gait = "walking-push"        # notebook 13's push walk (notebook 14's)
# section 1: s of learning at F 1 after the ramp, and the flips' starts (s into it)
flip_plans = [{"closed_learn_s": 20.0, "flips_s": []},
              {"closed_learn_s": 40.0, "flips_s": [5.0]},
              {"closed_learn_s": 40.0, "flips_s": [5.0, 20.0]},
              {"closed_learn_s": 60.0, "flips_s": [5.0, 20.0, 35.0]}]
flip_s = 3.0                 # each learning flip's length (the test flip's)
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import json
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, plots
from tigrillo_lib.infra import io, paths, stats
from tigrillo_lib.studies import learning_runs, replay, replay_verdict

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
# notebook 13's learning (notebook 14's), its replays and pushes
LEARNING = learning_runs.WALK_LEARNING_SMOKE if smoke else learning_runs.WALK_LEARNING
if smoke:
    n_seeds, held_out_seeds, check_seeds, rate_seeds = 1, held_out_seeds[:1], check_seeds[:1], []
    flip_plans = [{"closed_learn_s": 2.0, "flips_s": []},
                  {"closed_learn_s": 6.0, "flips_s": [1.0]}]
if not flip_plans or any(not isinstance(p, dict) or set(p) != {"closed_learn_s", "flips_s"}
                         for p in flip_plans):
    raise ValueError(f"flip_plans = {flip_plans!r}; allowed: a non-empty list of "
                     "{'closed_learn_s': s, 'flips_s': [s, ...]}")
if not check_seeds:
    raise ValueError("check_seeds = []; allowed: at least one seed (section 1 chooses on them)")
seeds = [seed + i for i in range(n_seeds)]
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
F_HZ = gaits.load_gait(experiments.gait_file(gait)).params.frequency_hz
FREE_COLS = ["seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
             "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]
FLIP_COLS = ["seed_set", "seed", "status", "cycles_to_recover", "recovered_5_cycles",
             "recovered_upright", "upright_end", "freq_err_rel"]
t_start = time.perf_counter()


def plan_name(plan):
    flips = ", ".join(f"{t:g}" for t in plan["flips_s"]) or "none"
    return f"{plan['closed_learn_s']:g} s, flips at {flips}"


def experiment(plan):
    return LEARNING.flip_experiment(gait, closed_learn_s=plan["closed_learn_s"],
                                    flips_s=plan["flips_s"], flip_duration_s=flip_s)


for plan in flip_plans:  # every plan checked before any learning
    experiment(plan)


def learn(plan, set_seeds):
    """The learning runs of ``plan`` on ``set_seeds``."""
    return LEARNING.learn(experiment(plan), set_seeds)


FREE, FLIP_TEST = replay.ReplayTest("free_run"), replay.ReplayTest("flip", (FLIP,))

# %% [markdown]
# ## 1 · Which plan: chosen on seeds 100-104
#
# Each plan learned on the check seeds, each controller replayed from home (warm-up on the
# target for 4 s, then 30 s free; and again with the flip at 3 s): the free run passing as
# stated, and the gait back within 5 cycles of the flip.

# %%
check_rows = []
for i, plan in enumerate(tqdm(flip_plans, desc="plans")):
    for r in learn(plan, check_seeds):
        check_rows.append(LEARNING.replays(r, [FREE, FLIP_TEST]).assign(plan=i))
check = pd.concat(check_rows, ignore_index=True)
c_free = experiments.with_passes(check[check["test"] == "free_run"])
c_flip = check[check["test"] == "flip"]
c_flip = c_flip.assign(recovered_5_cycles=c_flip["recovered_5_cycles"].eq(True))  # NaN: not back
per_seed = c_free[["plan", "seed", "passes", "freq_err_rel", "nrmse"]].merge(
    c_flip[["plan", "seed", "recovered_5_cycles", "cycles_to_recover"]], on=["plan", "seed"])
per_seed["both"] = per_seed["passes"] & per_seed["recovered_5_cycles"]
plan_table = per_seed.groupby("plan").agg(
    n=("seed", "size"), free_run_passes=("passes", "sum"),
    flip_back=("recovered_5_cycles", "sum"), both=("both", "sum"),
    cycles_to_recover_max=("cycles_to_recover", "max"),
    freq_err_median=("freq_err_rel", "median"), nrmse_max=("nrmse", "max")).reset_index()
plan_table.insert(1, "name", [plan_name(flip_plans[i]) for i in plan_table["plan"]])
plan_table["n_flips"] = [len(flip_plans[i]["flips_s"]) for i in plan_table["plan"]]
plan_table["closed_learn_s"] = [flip_plans[i]["closed_learn_s"] for i in plan_table["plan"]]
best = plan_table.sort_values(["both", "n_flips", "closed_learn_s"],
                              ascending=[False, True, True]).iloc[0]
chosen = flip_plans[int(best["plan"])]
print(f"chosen: {plan_name(chosen)} ({int(best['both'])} of {int(best['n'])} seeds pass the "
      "free run and come back from the flip)")
plan_table.astype({"flip_back": int}).round(4)

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True)
cap = 35.0  # never back within the run: drawn above the axis' last cycle
for i, d in per_seed.groupby("plan"):
    x = np.full(len(d), i) + np.linspace(-0.15, 0.15, len(d))
    y = d["cycles_to_recover"].fillna(cap).clip(upper=cap)
    axes[0].plot(x, y, "o", color=f"C{i}", alpha=0.8)
    axes[1].plot(x, d["nrmse"], "o", color=f"C{i}", alpha=0.8)
axes[0].axhline(experiments.RECOVERY_CYCLES_MAX, color="k", ls=":", lw=0.8)
axes[0].set_ylabel(f"cycles to the gait after the flip ({cap:g}: never)")
axes[1].axhline(experiments.NRMSE_MAX, color="k", ls=":", lw=0.8)
axes[1].set_ylabel("one-lag NRMSE (free run, 30 s)")
for ax in axes:
    ax.set_xticks(range(len(flip_plans)))
    ax.set_xticklabels([plan_name(p).replace(", ", "\n") for p in flip_plans], fontsize=7)
fig.suptitle(f"{gait}, knees, check seeds {check_seeds[0]}-{check_seeds[-1]}, replayed from "
             "home: each plan of learning at F = 1 (s) and its flips (s into it)", fontsize=9)
plots.savefig(fig, FIG / "15_flip_plans.png")

# %% [markdown]
# **In the committed run.** Replayed from home on the check seeds, notebook 14's plan (20 s
# at F = 1, no flips) passes the free run in 4 of 5 and comes back from the flip in 2 of 5
# (two never within the run, one after 11.5 cycles); one flip 5 s into 40 s at F = 1: 5 and
# 4 of 5; two flips (5 and 20 s into 40 s): 4 and 5 of 5; three flips (5, 20 and 35 s into
# 60 s): 5 and 5 of 5, every test flip back within 3.25 cycles, readouts 0.09-0.41 % off in
# frequency. The rule takes three flips in 60 s.

# %% [markdown]
# What the readout does in a learning flip: the chosen plan's first flip on check seed
# `check_seeds[0]`, the target and the readout (which drives the hips, F = 1) of the left
# fore and hind legs, and the torso's uprightness.

# %%
r_first = learn(chosen, check_seeds)[0]
fig, axes = plt.subplots(3, 1, figsize=(10, 5.6), sharex=True, constrained_layout=True)
if chosen["flips_s"]:
    t_flip = r_first.experiment.learning_events()[0].start_s
    lf = r_first.learning
    lf = lf[(lf["learner"] == 0) & lf["time_s"].between(t_flip - 4.0, t_flip + flip_s + 8.0)]
    for ax, leg in zip(axes[:2], ("FL", "HL"), strict=True):
        ax.plot(lf["time_s"], lf[f"target_{leg}"], "k", lw=1.2, label="target")
        ax.plot(lf["time_s"], lf[f"readout_{leg}"], "C1", lw=1.0, label="readout (the command)")
        ax.set_ylabel(f"hip {leg} (deg)")
        ax.axvspan(t_flip, t_flip + flip_s, color="0.9")
    axes[0].legend(fontsize=7, loc="upper right")
    axes[2].plot(lf["time_s"], lf["torso_upright"], "C2")
    axes[2].axvspan(t_flip, t_flip + flip_s, color="0.9")
    axes[2].set_ylabel("torso upright")
    axes[2].set_xlabel("time since the start of learning (s)")
fig.suptitle(f"A flip while learning at F = 1 (grey: on its back), seed {check_seeds[0]}, "
             f"plan {plan_name(chosen)}", fontsize=9)
plots.savefig(fig, FIG / "15_learning_flip.png")

# %% [markdown]
# ## 2 · The free run and the flip, replayed from home
#
# The chosen plan learned on seeds 0-4, the held-out seeds and the rate seeds; each
# controller replayed from home with the free run and the flip (and, section 3, the pushes
# and the sensors cut), measured as notebooks 12-14 measure their replays. Beside them,
# notebook 14's (20 s at F = 1, no flips) from its results file: its free runs on every set
# and its flips on seeds 0-4 and the check seeds.


# %%
def push_tests():
    return LEARNING.push_tests(PUSH, F_HZ)


sets = {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [
            FREE, FLIP_TEST, replay.ReplayTest("sensors_cut", sensors_cut=True), *push_tests()]),
        "held-out": (held_out_seeds, [FREE, FLIP_TEST, *push_tests()]),
        **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": (rate_seeds, [FREE, FLIP_TEST])}
           if rate_seeds else {})}
replayed = []
for set_name, (set_seeds, tests) in tqdm(sets.items(), desc="seed sets"):
    for r in learn(chosen, set_seeds):
        replayed.append(LEARNING.replays(r, tests).assign(seed_set=set_name))
replayed = pd.concat(replayed, ignore_index=True)
free = experiments.with_passes(replayed[replayed["test"] == "free_run"])
flips = replayed[replayed["test"] == "flip"]
flips = flips.assign(recovered_5_cycles=flips["recovered_5_cycles"].eq(True))  # NaN: not back
free[FREE_COLS].round(3)

# %%
nb14_path = RES / "14_closed_learning.json"
nb14 = json.loads(nb14_path.read_text()) if nb14_path.exists() else None
if nb14 is not None:  # notebook 14's push walk: free runs, flips on seeds 0-4 and check seeds
    b_free = pd.DataFrame(nb14["free_run"]["per_seed"])
    b_free = b_free[b_free["gait"] == gait]
    b_others = pd.DataFrame(nb14["others"])
    b_check = pd.DataFrame(nb14["flip_check_seeds"]["per_seed"])
    b_check = b_check[(b_check["gait"] == gait)
                      & (b_check["closed_learn_s"] == nb14["chosen_closed_learn_s"][gait])]
    b_flip = pd.concat([
        b_others[(b_others["gait"] == gait) & (b_others["test"] == "flip")],
        b_check.assign(seed_set=f"check seeds {check_seeds[0]}-{check_seeds[-1]}")],
        ignore_index=True)
else:
    b_free = b_flip = pd.DataFrame(columns=["seed_set", "seed", "passes",
                                            "recovered_5_cycles"])
c_flip_chosen = c_flip[c_flip["plan"] == flip_plans.index(chosen)].assign(
    seed_set=f"check seeds {check_seeds[0]}-{check_seeds[-1]}")
c_free_chosen = c_free[c_free["plan"] == flip_plans.index(chosen)].assign(
    seed_set=f"check seeds {check_seeds[0]}-{check_seeds[-1]}")
rows = []
for source, fr, fl in (("15_flip_learning", pd.concat([free, c_free_chosen]),
                        pd.concat([flips, c_flip_chosen])),
                       ("14_closed_learning", b_free, b_flip)):
    for set_name in dict.fromkeys([*fr["seed_set"], *fl["seed_set"]]):
        f, p = fr[fr["seed_set"] == set_name], fl[fl["seed_set"] == set_name]
        rows.append({"source": source, "seed_set": set_name, "n": max(len(f), len(p)),
                     "free_run_passes": int(f["passes"].sum()) if len(f) else None,
                     "flip_back": (int(p["recovered_5_cycles"].eq(True).sum())
                                   if len(p) else None),
                     "freq_err_median": f["freq_err_rel"].median() if len(f) else None})
counts = pd.DataFrame(rows)
counts[["n", "free_run_passes", "flip_back"]] = counts[["n", "free_run_passes",
                                                       "flip_back"]].astype("Int64")
counts.round(4)

# %%
rates = pd.concat([  # over every seed set; a missing reading counts as a miss
    stats.pass_rates(free.assign(seeds="all"), ["seeds"], ["passes"]).assign(
        reading="free run passes as stated"),
    stats.pass_rates(flips.assign(seeds="all"), ["seeds"], ["recovered_5_cycles"]).assign(
        reading="gait back within 5 cycles of the flip")], ignore_index=True)
rates.round(3)

# %%
fig, ax = plt.subplots(figsize=(7, 3.4), constrained_layout=True)
groups = list(dict.fromkeys(counts["seed_set"]))
width = 0.38
for j, (source, label) in enumerate((("14_closed_learning", "notebook 14: no flips"),
                                     ("15_flip_learning", f"here: {plan_name(chosen)}"))):
    d = counts[counts["source"] == source].set_index("seed_set").reindex(groups)
    share = (d["flip_back"].astype(float) / d["n"].astype(float)).to_numpy()
    x = np.arange(len(groups)) + (j - 0.5) * width
    ax.bar(x, share, width, color=f"C{j}", label=label)
    for xi in x[np.isnan(share)]:
        ax.text(xi, 0.02, "not\nflipped", ha="center", va="bottom", fontsize=7)
ax.axhline(0.8, color="k", ls=":", lw=0.8)
ax.set_xticks(range(len(groups)))
ax.set_xticklabels(groups, fontsize=8)
ax.set_ylim(0, 1.2)
ax.set_yticks(np.linspace(0, 1, 6))
ax.set_ylabel("share of seeds: gait back\nwithin 5 cycles of the flip")
ax.legend(fontsize=7, loc="upper left", ncol=2)
ax.set_title(f"{gait}, knees, the flip (3 s on its back) replayed from home; "
             "dotted: 4 of 5", fontsize=9)
plots.savefig(fig, FIG / "15_flip_recovery.png")

# %% [markdown]
# **In the committed run**, three learning flips in 60 s at F = 1 (section 1):
# - **The flip**: the gait back within 5 cycles in 5 of 5 seeds (0-4), 5 of 5 held-out and
#   19 of 20 on seeds 200-219 (29 of 30, rate 0.97, 95 % interval 0.83-0.99; and 5 of 5 check
#   seeds), every robot upright at the end; the one miss (seed 211) back after 8.25 cycles.
#   Notebook 14, without the learning flips: 3 of 5 (0-4) and 2 of 5 (check seeds).
# - **The free run** passes as stated in 4 of 5, 4 of 5 and 17 of 20 (25 of 30, rate 0.83,
#   0.66-0.93; at that rate five seeds have 4 passing with probability 0.80), notebook 14's
#   5, 4 and 14 (23 of 30). Every miss is the one-lag NRMSE alone (0.37-0.72), its readout
#   0.42-1.14 % off in frequency; every pass within 0.39 %. The median frequency error is
#   0.16 %, 0.06 % and 0.19 % per set (notebook 14: 0.23 %, 0.19 %, 0.31 %). The flips cost
#   some waveform: the windowed NRMSE is 0.12-0.18 (notebook 14: 0.09-0.13), the distance
#   along x 0.67-0.89 of the target's open loop (0.79-0.93), the phases within 1.1°.
#
# In the learning flip (the figure above) the readout does not copy the target on its back:
# it swings by a fraction of the target's amplitude about the middle of its range, and RLS
# does not get it closer in 3 s from what the knees feed the reservoir there. What the
# flips teach is the way back: within about three cycles of being set upright the readout
# is on the target again.

# %% [markdown]
# ## 3 · The pushes and the sensors cut, replayed from home

# %%
around = replay_verdict.around_the_cycle(replayed)
cut = experiments.with_passes(replayed[replayed["test"] == "sensors_cut"])
around

# %%
cut[["seed", "status", "passes", "freq_err_rel", "nrmse", "distance_ratio"]].round(3)

# %% [markdown]
# **In the committed run.** The gait is back within 5 cycles after 80 of 80 pushes, at
# every one of the 8 points in both sets; the robot is upright after each but at 0.125 of
# the cycle (4 of 5 seeds, 3 of 5 held-out). With the sensors cut no gait survives: 3 of 5
# readouts diverge, the other two run 43 % and 71 % off in frequency (one-lag NRMSE 2.3).

# %% [markdown]
# ## 4 · Issue #5's criteria on the replays
#
# Per seed set: the seeds whose free run passes as stated (frequency within 5 %, one-lag
# NRMSE at most 0.35, distance along x at least 60 % of the taught target's open loop,
# phase relations within 30°); the flip: the gait back within 5 cycles; the pushes: the
# points of the cycle where the gait is back (`points_back`; and back with the robot
# upright) in at least 80 % of the seeds; the sensors cut: free runs passing
# (`replay_verdict.criteria`).

# %%
verdict = replay_verdict.criteria(replayed)
verdict

# %% [markdown]
# **With the knees, the push walk meets issue #5's criteria.** Free run as stated in 4 of 5
# seeds (0-4) and 4 of 5 held-out (25 of 30 over three seed sets); the gait back within 5
# cycles after the flip in 5 of 5 and 5 of 5 (29 of 30), after the push at each of 8 points
# of its cycle in 5 of 5 in both sets (with the robot upright too at 8 and 7 of 8 points in
# at least 4 of 5). The sensors cut, no gait survives. The deviations from the paper, each
# stated: the walk is notebook 13's, searched to hold the push and to be read from its
# knees; after the paper's schedule the learning goes on for 60 s at F = 1 (notebook 14),
# and the robot is flipped onto its back three times in it; the plan was chosen on five
# check seeds apart from those tested. The bound with the knees still misses the free run
# (notebook 14: 14 of 30; notebook 16's bound, searched to be read from its knees: 20 of 30,
# 3 of 5 on seeds 0-4) and the push over part of its cycle; with the hips it meets its
# criteria (notebooks 11-12).

# %%
out = {
    "smoke": smoke, "gait": gait, "seeds": seeds, "held_out_seeds": held_out_seeds,
    "check_seeds": check_seeds, "rate_seeds": rate_seeds,
    **LEARNING.described(closed_learn=False, learning_flip=flip_s),
    "flip_plans": flip_plans,
    "check": {"table": io.records(plan_table), "per_seed": io.records(per_seed)},
    "chosen_plan": chosen,
    "free_run": {"per_seed": io.records(free[FREE_COLS])},
    "flip": {"per_seed": io.records(flips[FLIP_COLS])},
    "counts_beside_notebook_14": io.records(counts),
    "rates": io.records(rates),
    "pushes": {"around_the_cycle": io.records(around),
               "push_starts_s": [t.disturbances[0]["start_s"] for t in push_tests()]},
    "sensors_cut": io.records(cut[["seed", "status", "passes", "freq_err_rel", "nrmse",
                                   "distance_ratio"]]),
    "verdict": io.records(verdict.reset_index()),
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "15_flip_learning.json", out)
verdict
