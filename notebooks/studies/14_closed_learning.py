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
# # 14 · Learning on with the loop closed: the knee controllers' timing (beyond the paper)
#
# With the knees as sensors (the paper's, and issue #5's), the learned controllers of
# notebooks 10-13 copy their target's waveform but not its timing: replayed from home, the
# free-running readout of notebook 13's push walk keeps the target's shape (NRMSE aligned
# per window of cycles about 0.11) and runs 0.2-1.0 % slow, every seed slow; over the 30 s
# free run that drift alone takes the one-lag NRMSE (one alignment for the whole run, the
# criterion as stated) above 0.35 in 7 of 10 seeds. The bound's knee controllers drift too,
# up to 1.3 % off either way (notebook 12: passing as stated in 2 of 5, 1 of 5 held-out and
# 6 of 20 more). Longer ramps and a ramp to F = 0.99 did not mend it
# (notebook 10, section 6).
#
# The paper's schedule stops learning where F jumps from 0.95 to 1: the teacher's last 5 %
# goes, and with it what held the loop's timing to the target's. Here the learning goes on
# for `closed_learn_s` after the ramp with F = 1: the motors follow the readout alone,
# through the body and the knees, and RLS corrects it against the target it is to keep
# (`closed_learning.ClosedLearningSchedule`; FORCE as Sussillo and Abbott wrote it, the
# output fed back while it learns). Everything else is notebook 13's learning: 300
# populations, the sensor and monitor filters of notebook 10 section 11, 40 s open loop and
# a 120 s ramp, the CPG low-passed at 2 Hz taught.
#
# 1. **How long**, chosen on seeds 100-104 (apart from the seeds tested): each length of
#    `closed_learn_choices_s` learned, going on to the free run; the one with the most
#    free runs passing as stated, the shortest of a tie.
# 2. **The free run, replayed from home**, on seeds 0-4, the held-out seeds 10-14 and 20
#    more (200-219, notebook 10 section 9's), beside the same walks learned without it
#    (notebooks 12 and 13, read from their results).
# 3. **Disturbances** as notebook 13 replays them: a push at each of `push_points` points
#    of the target's cycle (seeds 0-4 and held-out), the flip and the sensors cut (0-4);
#    the flip again on the check seeds at each length.
# 4. **Issue #5's criteria** on the replays.
#
# Found in a scratch run first (disclosed: 40 s of it on notebook 13's push walk, seeds 0-14,
# replayed free runs passing as stated in 14 of 15 where 4 of 15 passed without it); the
# length used below is the one section 1 chooses on its own seeds (20 s for both gaits).

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
check_seeds = [100, 101, 102, 103, 104]  # section 1: the length chosen on these
rate_seeds = list(range(200, 220))       # section 2: notebook 10 section 9's seeds
closed_learn_choices_s = [0.0, 20.0, 40.0, 80.0]  # section 1: s of learning at F 1 after the ramp
gaits_to_run = ["walking-push", "bounding"]  # notebook 13's walk; the bound
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import json
import time

import matplotlib.pyplot as plt
import pandas as pd
import torch
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, plots
from tigrillo_lib.infra import io, paths
from tigrillo_lib.studies import learning_runs, replay, replay_verdict

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
# notebook 13's learning (learning_runs.WALK_LEARNING), its replays and pushes
LEARNING = learning_runs.WALK_LEARNING_SMOKE if smoke else learning_runs.WALK_LEARNING
if smoke:
    n_seeds, held_out_seeds, check_seeds, rate_seeds = 1, held_out_seeds[:1], check_seeds[:1], []
    closed_learn_choices_s = [0.0, 2.0]
if not closed_learn_choices_s or any(
        isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0
        for v in closed_learn_choices_s):
    raise ValueError(f"closed_learn_choices_s = {closed_learn_choices_s!r}; allowed: "
                     "a non-empty list of lengths >= 0 s")
if not check_seeds:
    raise ValueError("check_seeds = []; allowed: at least one seed (section 1 chooses on them)")
seeds = [seed + i for i in range(n_seeds)]
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
FREE_COLS = ["gait", "seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
             "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]
t_start = time.perf_counter()


def learn(gait, closed_learn_s, set_seeds):
    """The learning runs of ``gait`` with ``closed_learn_s`` at F 1 on ``set_seeds``."""
    return LEARNING.learn(LEARNING.experiment(gait, closed_learn_s=closed_learn_s), set_seeds)


# %% [markdown]
# ## 1 · How long to learn with the loop closed: chosen on seeds 100-104
#
# Each gait learned with each length of learning at F = 1 (0: the paper's schedule), on the
# check seeds; the learning run's own free run (going on from learning, 30 s): the readout's
# frequency error, the one-lag NRMSE, and the free runs passing as stated.

# %%
check_rows = []
for gait in tqdm(gaits_to_run, desc="gaits"):
    for length in closed_learn_choices_s:
        for r in learn(gait, length, check_seeds):
            check_rows.append(r.metrics.query("test == 'free_run'").assign(closed_learn_s=length))
check = experiments.with_passes(pd.concat(check_rows, ignore_index=True))
check_table = check.groupby(["gait", "closed_learn_s"], sort=False).agg(
    n=("seed", "size"), passes=("passes", "sum"), passes_windowed=("passes_windowed", "sum"),
    freq_err_median=("freq_err_rel", "median"), freq_err_max=("freq_err_rel", "max"),
    nrmse_median=("nrmse", "median"), nrmse_max=("nrmse", "max"),
    nrmse_windowed_median=("nrmse_windowed", "median")).reset_index()
chosen = {}
for gait, t in check_table.groupby("gait", sort=False):
    best = t.sort_values(["passes", "closed_learn_s"], ascending=[False, True]).iloc[0]
    chosen[gait] = float(best["closed_learn_s"])
    print(f"{gait}: chosen closed_learn_s = {chosen[gait]:g} s "
          f"({int(best['passes'])} of {int(best['n'])} pass as stated)")
check_table.round(4)

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True)
for gait, d in check.groupby("gait", sort=False):
    x = d["closed_learn_s"].to_numpy()
    jitter = 0.8 * (list(gaits_to_run).index(gait) - 0.5)
    axes[0].plot(x + jitter, 100 * d["freq_err_rel"], "o", alpha=0.7, label=gait)
    axes[1].plot(x + jitter, d["nrmse"], "o", alpha=0.7, label=gait)
axes[0].set_ylabel("readout frequency off the target's (%)")
axes[1].axhline(experiments.NRMSE_MAX, color="k", ls=":", lw=0.8)
axes[1].set_ylabel("one-lag NRMSE (free run, 30 s)")
for ax in axes:
    ax.set_xlabel("learning at F = 1 after the ramp (s)")
    ax.set_xticks(closed_learn_choices_s)
axes[1].legend(fontsize=8)
fig.suptitle(f"Going on from learning, check seeds {check_seeds[0]}-{check_seeds[-1]}, "
             "sensors on the knees", fontsize=9)
plots.savefig(fig, FIG / "14_closed_learn_length.png")

# %% [markdown]
# **In the committed run.** Without learning at F = 1 the push walk passes as stated in 1 of
# 5 check seeds (its readout 0.33-0.70 % off in frequency) and the bound in 3 of 5 (0.07-1.15
# %). With it the push walk passes in 5 of 5 at each of 20, 40 and 80 s (0.02-0.52 % off).
# The bound passes in 5 of 5 at 20 s (0.08-0.35 %) but in 1 of 5 at 40 s and 2 of 5 at 80 s
# (0.18-1.27 %): for the bound, longer is not better, and five seeds do not say how much of
# its 20 s result is the length and how much the seeds. The rule takes 20 s for both.

# %% [markdown]
# ## 2 · The free run, replayed from home
#
# Each gait learned with its chosen length on seeds 0-4, the held-out seeds and the rate
# seeds, each controller replayed from home (warm-up on the target for 4 s, then 30 s
# free), measured as notebooks 12 and 13 measure their replays. Beside them, the same gaits
# learned without it and replayed the same way: notebook 13's push walk (its knee runs) and
# notebook 12's bound, from their results files (their learning is this notebook's with a
# length of 0, step for step: `tests/test_closed_learning.py`).

# %%
F_HZ = {g: gaits.load_gait(experiments.gait_file(g)).params.frequency_hz
        for g in gaits_to_run}


def push_tests(gait):
    return LEARNING.push_tests(PUSH, F_HZ[gait])


def sets(gait):
    free_run = replay.ReplayTest("free_run")
    return {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [
                free_run, replay.ReplayTest("flip", (FLIP,)),
                replay.ReplayTest("sensors_cut", sensors_cut=True), *push_tests(gait)]),
            "held-out": (held_out_seeds, [free_run, *push_tests(gait)]),
            **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": (rate_seeds, [free_run])}
               if rate_seeds else {})}


going_on, replayed = [], []
for gait in tqdm(gaits_to_run, desc="gaits"):
    for set_name, (set_seeds, tests) in sets(gait).items():
        for r in learn(gait, chosen[gait], set_seeds):
            going_on.append(r.metrics.assign(seed_set=set_name))
            replayed.append(LEARNING.replays(r, tests).assign(seed_set=set_name))
going_on = experiments.with_passes(pd.concat(going_on, ignore_index=True).query(
    "test == 'free_run'"))
replayed = pd.concat(replayed, ignore_index=True)
replayed["closed_learn_s"] = replayed["gait"].map(chosen)
free = experiments.with_passes(replayed[replayed["test"] == "free_run"])
free[FREE_COLS].round(3)

# %% [markdown]
# Without learning at F = 1: the knee runs of notebooks 13 (the push walk) and 12 (the
# bound), replayed from home as above, from their results (absent from a smoke run's
# results directory, or when a gait here is neither).

# %%
def earlier(notebook, gait):
    """Notebook ``notebook``'s replayed knee free runs of ``gait``, from its results."""
    path = RES / f"{notebook}.json"
    if not path.exists():
        return pd.DataFrame()
    res = json.loads(path.read_text())
    rows = res["replays"]["per_seed"] if "replays" in res else res["per_seed"]
    d = pd.DataFrame(rows)
    d = d[(d["gait"] == gait) & (d["sensors"] == "knee") & (d["test"] == "free_run")]
    return experiments.with_passes(d.astype({"seed": int})).assign(closed_learn_s=0.0,
                                                                   source=notebook)


before = pd.concat([earlier("13_push_walk", "walking-push"),
                    earlier("12_replay_from_home", "bounding")], ignore_index=True)
before = before[before["gait"].isin(gaits_to_run)] if len(before) else before
both = pd.concat([before, free.assign(source="14_closed_learning")], ignore_index=True)
counts = (both.groupby(["gait", "seed_set", "source", "closed_learn_s"], sort=False)
          .agg(n=("seed", "size"), passes=("passes", "sum"),
               passes_windowed=("passes_windowed", "sum"),
               freq_err_median=("freq_err_rel", "median"),
               freq_err_max=("freq_err_rel", "max"), nrmse_median=("nrmse", "median"),
               nrmse_max=("nrmse", "max"), distance_ratio_min=("distance_ratio", "min"))
          .reset_index())
counts.round(4)

# %%
fig, axes = plt.subplots(1, len(gaits_to_run), figsize=(5 * len(gaits_to_run), 3.4),
                         constrained_layout=True, squeeze=False)
for ax, gait in zip(axes[0], gaits_to_run, strict=True):
    for length, marker in ((0.0, "x"), (chosen[gait], "o")):
        d = both[(both["gait"] == gait) & (both["closed_learn_s"] == length)]
        if d.empty:
            continue
        ax.plot(100 * d["freq_err_rel"], d["nrmse"], marker, alpha=0.75,
                label=f"{length:g} s at F = 1 ({int(d['passes'].sum())} of {len(d)} pass)")
    ax.axhline(experiments.NRMSE_MAX, color="k", ls=":", lw=0.8)
    ax.set_xlabel("readout frequency off the target's (%)")
    ax.set_title(f"{gait}, sensors on the knees, replayed from home", fontsize=9)
    ax.legend(fontsize=7)
axes[0][0].set_ylabel("one-lag NRMSE (free run, 30 s)")
fig.suptitle("Each seed's free run: the one-lag NRMSE follows the frequency error; "
             "dotted: the 0.35 bound", fontsize=9)
plots.savefig(fig, FIG / "14_free_run_timing.png")

# %% [markdown]
# **In the committed run**, 20 s at F = 1 for both gaits (section 1):
# - **The push walk** passes as stated in 5 of 5 seeds (0-4), 4 of 5 held-out and 14 of 20
#   on seeds 200-219: 23 of 30 (rate 0.77, 95 % interval 0.59-0.88), where without it 1 of 5
#   and 2 of 5 passed (notebook 13). Its readout is 0.02-0.97 % off in frequency, median
#   0.23 %, 0.19 % and 0.31 % per set (without: 0.68 % and 0.51 %). Every miss is the one-lag
#   NRMSE alone (0.36-0.59), each with the readout 0.48-0.97 % off; every passing run is
#   within 0.55 %. The waveform is as before (windowed NRMSE 0.09-0.13), the path straight
#   on (distance ratio along x 0.79-0.93), the phases within 1.1°. Going on from learning
#   (not replayed): 4 of 5, 4 of 5 and 17 of 20.
# - **The bound** passes in 3 of 5, 2 of 5 and 9 of 20: 14 of 30 (0.30-0.64), without it 9
#   of 30 (notebook 12: 2, 1 and 6). Its frequency errors hardly move (median 0.21 %, 0.36 %,
#   0.34 %; without: 0.26 %, 0.17 %, 0.48 %), and its waveform error is twice the walk's
#   (windowed NRMSE 0.15-0.25), so a smaller drift takes the one-lag NRMSE over 0.35: every
#   miss is that reading (0.35-0.87), with frequency errors from 0.01 % up. Going on: 2, 3
#   and 6.
#
# So the learning at F = 1 tightens the walk's frequency (every seed ran slow without it) and
# the free run passes where it did not; for the bound it does not, and what is left there is
# its waveform as much as its timing.

# %% [markdown]
# ## 3 · Disturbances, replayed from home
#
# After each push (by its point of the target's cycle; seeds 0-4 and held-out), the flip
# and with the sensors cut (seeds 0-4): the gait back within 5 cycles (phases and
# frequency within tolerance) and the robot upright.

# %%
around = replay_verdict.around_the_cycle(replayed, by=["gait", "seed_set"])
others = replayed[replayed["test"].isin(["flip", "sensors_cut"])]
around

# %%
others[["gait", "seed", "test", "status", "cycles_to_recover", "recovered_5_cycles",
        "recovered_upright", "freq_err_rel", "nrmse", "distance_ratio"]].round(3)

# %% [markdown]
# The flip again, on section 1's check-seed runs at each length (replayed from home as
# above): is a flip's result the seeds' or the learning's?

# %%
flip_check = []
for gait in gaits_to_run:
    for length in closed_learn_choices_s:
        for r in learn(gait, length, check_seeds):
            rp = LEARNING.replays(r, [replay.ReplayTest("free_run"),
                                      replay.ReplayTest("flip", (FLIP,))])
            flip_check.append(rp[rp["test"] == "flip"].assign(closed_learn_s=length))
flip_check = pd.concat(flip_check, ignore_index=True)
flip_table = flip_check.groupby(["gait", "closed_learn_s"], sort=False).agg(
    n=("seed", "size"), recovered_5_cycles=("recovered_5_cycles", "sum"),
    recovered_upright=("recovered_upright", "sum"),
    cycles_to_recover_max=("cycles_to_recover", "max"),
    freq_err_max=("freq_err_rel", "max")).reset_index()
flip_table.round(3)

# %% [markdown]
# **In the committed run.** After the flip the push walk's gait is back within 5 cycles in
# 1, 2, 1 and 0 of the 5 check seeds at 0, 20, 40 and 80 s of learning at F = 1; every robot
# is upright at the end, the other gaits come back after 6-29 cycles or not within the run.
# The bound's is back in 5 of 5 at every length. So the walk's 3 of 5 on seeds 0-4 is the
# better draw, and the learning at F = 1 does not change it: with the knees, lying on its
# back for 3 s takes the walk's loop out of its gait, and it is slow to come back or does
# not.

# %%
fig, axes = plt.subplots(1, len(gaits_to_run), figsize=(5 * len(gaits_to_run), 3.2),
                         sharey=True, constrained_layout=True, squeeze=False)
for ax, gait in zip(axes[0], gaits_to_run, strict=True):
    for i, (set_name, d) in enumerate(around[around["gait"] == gait].groupby("seed_set",
                                                                           sort=False)):
        ax.plot(d["phase"], d["recovered_5_cycles"] / d["n"], "o--", color=f"C{i}",
                label=f"{set_name}: gait back in 5 cycles")
        ax.plot(d["phase"], d["recovered_upright"] / d["n"], "o-", color=f"C{i}",
                label=f"{set_name}: back and upright")
    ax.axhline(0.8, color="k", ls=":", lw=0.8)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("phase of the target's cycle at the push")
    ax.set_title(f"{gait}, {chosen[gait]:g} s at F = 1, sensors on the knees", fontsize=9)
    ax.legend(fontsize=6)
axes[0][0].set_ylabel("share of seeds")
fig.suptitle("20 N push around the cycle, replayed from home; dotted: 4 of 5", fontsize=9)
plots.savefig(fig, FIG / "14_push_around.png")

# %% [markdown]
# **In the committed run.** The push walk's gait is back within 5 cycles after 78 of 80
# pushes: in at least 4 of 5 seeds at all 8 points in both sets (at 0.125 of the cycle 4 of
# 5, the robot upright too in 2 and 3 of 5; everywhere else 5 of 5, upright). Flipped, its
# gait is back and the robot upright in 3 of 5 (seed 1's gait back after 29 cycles, seed 2's
# readout in another rhythm, 55 % off in frequency; both robots upright at the end), as in
# notebook 13 without the learning at F = 1. The bound's gait is back after 59 of 80 pushes:
# at 5 of 8 points (seeds 0-4) and 6 of 8 (held-out) in at least 4 of 5 seeds; pushed at
# 0.25-0.5 of its cycle the robot is upright after 3 of 30 pushes, elsewhere after 44 of 50.
# Flipped, 5 of 5. With the sensors cut no gait survives: the walk's readouts run 5-47 % off
# in frequency (one-lag NRMSE 2.3) or diverge (1 of 5), the bound's diverge in 5 of 5.

# %% [markdown]
# ## 4 · Issue #5's criteria on the replays
#
# Per gait and seed set: the seeds whose free run passes as stated (frequency within 5 %,
# one-lag NRMSE at most 0.35, distance along x at least 60 % of the taught target's open
# loop, phase relations within 30°); the flip: the gait back within 5 cycles; the pushes:
# the points of the cycle where the gait is back in at least 80 % of the seeds (4 of 5),
# and where it is back with the robot upright too; the sensors cut: free runs passing
# (`replay_verdict.criteria`).

# %%
verdict = replay_verdict.criteria(replayed, by=["gait", "seed_set"])
verdict.insert(0, "closed_learn_s", [chosen[g] for g, _ in verdict.index])
verdict

# %% [markdown]
# **With the knees, the push walk meets issue #5's criteria but for the flip; the bound does
# not meet them.** Learned with 20 s at F = 1 after the paper's schedule, the push walk
# passes the free run as stated in 5 of 5 seeds (0-4) and 4 of 5 held-out, with a rate of 23
# of 30 over three seed sets (at that rate a draw of five seeds has 4 passing with
# probability 0.67); its gait comes back within 5 cycles in at least 4 of 5 seeds after a
# push at each of 8 points of its cycle, in both sets; after the flip in 3 of 5 (0-2 of 5
# on the check seeds, at every length). The bound
# passes the free run in 3 of 5 and 2 of 5 (14 of 30), holds the push at 5 and 6 of 8
# points, and the flip in 5 of 5. With the hips as sensors the bound met its criteria in
# 30 of 30 (notebooks 11 and 12) and notebook 13's fifth-run walk met the walking criteria.
# The learning at F = 1 is a deviation from the paper's schedule (it stops learning where F
# reaches 1); its length was chosen on five check seeds, on which the bound's result did not
# carry over to the test seeds.

# %%
out = {
    "smoke": smoke, "seeds": seeds, "held_out_seeds": held_out_seeds,
    "check_seeds": check_seeds, "rate_seeds": rate_seeds,
    **LEARNING.described(closed_learn=False),
    "closed_learn_choices_s": closed_learn_choices_s,
    "check": {"table": io.records(check_table),
              "per_seed": io.records(check[["gait", "closed_learn_s", "seed", "passes",
                                            "freq_err_rel", "nrmse", "nrmse_windowed",
                                            "distance_ratio"]])},
    "chosen_closed_learn_s": chosen,
    "free_run": {"counts": io.records(counts), "per_seed": io.records(free[FREE_COLS])},
    "going_on_free_run": io.records(going_on[["gait", "seed_set", "seed", "passes", "nrmse",
                                              "nrmse_windowed", "freq_err_rel",
                                              "distance_ratio"]]),
    "pushes": {"around_the_cycle": io.records(around),
               "push_starts_s": {g: [t.disturbances[0]["start_s"] for t in push_tests(g)]
                                 for g in gaits_to_run}},
    "flip_check_seeds": {"table": io.records(flip_table),
                         "per_seed": io.records(flip_check[["gait", "closed_learn_s", "seed",
                                                            "status", "cycles_to_recover",
                                                            "recovered_5_cycles", "upright_end",
                                                            "freq_err_rel"]])},
    "others": io.records(others[["gait", "seed_set", "seed", "test", "status",
                                 "cycles_to_recover", "recovered_5_cycles",
                                 "recovered_upright", "freq_err_rel", "nrmse",
                                 "distance_ratio"]]),
    "verdict": io.records(verdict.reset_index()),
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "14_closed_learning.json", out)
verdict
