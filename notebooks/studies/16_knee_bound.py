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
# # 16 · A bound read from its knees (beyond the paper)
#
# With the knees as sensors (the paper's), notebook 14's bound misses issue #5's free-run
# criterion: replayed from home its free run passes as stated in 3 of 5 seeds (0-4), 2 of 5
# held-out and 9 of 20 more (14 of 30), and its gait is back after the push at 5 and 6 of 8
# points of its cycle; with the hips as sensors (notebooks 11-12, a stated deviation) it
# passes in 30 of 30. Notebook 13 found that the walks whose controllers pass with the knees
# are those whose knees carry the hip targets: a ridge read of the knee angles' last 15 loop
# steps (`push_search.knee_read_nrmse`, NRMSE of the taught hip targets, target played open
# loop) is 0.030 for the push walk, 0.074 for the written walk, 0.082 for the refined walk,
# and **0.102 for the bound**, whose windowed NRMSE with the knees (0.15-0.25) is the worst
# of the four. Here:
#
# 1. **A push-aware, knee-readable search from the bound**: notebook 13's CMA-ES fitness
#    (`push_search.search_push_gait`: pushes at `search_points` points of a cycle after 7 s
#    from home, a fall costing `search_fall_penalty_m`, plus an unpushed rollout of 30 s along
#    x less its drift sideways), with its knee-read term weighted `search_knee_read_weight`
#    metres per unit over a floor of `search_knee_read_floor` (the push walk's read). The
#    bound's frequency, body and CPG settings are kept. Three search seeds. **A second
#    search whose falls cost more**: the same fitness with `heavy_points` pushes, a fall
#    costing `heavy_fall_penalty_m` and an initial step of `heavy_sigma0`, search seeds
#    `heavy_search_seeds` (the first search's bounds all fell after part of their pushes).
# 2. **Which bound, chosen on seeds 100-104**: each found bound learned with the knees as
#    notebook 14's bound (300 populations, 40 s open loop, a 120 s ramp to 0.95, then 20 s at
#    F = 1; the CPG low-passed at 2 Hz taught; notebook 10 section 11's filters) and each
#    controller replayed from home: the free run, the flip, and the push at `push_points`
#    points of the cycle. The rule: the most seeds passing the free run as stated, then the
#    most points with the gait back after the push in at least 4 of 5 seeds, then the most
#    flips back within 5 cycles, then the knee read. It is written to
#    `data/gaits/bounding-knee.json`; each candidate is kept in `data/results/gait_candidates/`.
#    The same rule also picks each search's own bound.
# 3. **The chosen bound, replayed from home** on seeds 0-4 (free run, flip, sensors cut, the
#    pushes), the held-out seeds 10-14 (free run, flip, the pushes) and 20 more (200-219:
#    free run, flip), beside notebook 14's bound (read from its results); and each search's
#    own bound where it is not the chosen one, replayed the same way.
# 4. **Issue #5's criteria** on the replays (`replay_verdict.criteria`).
#
# Found in a scratch run first (disclosed): this search with search seed 1 and 20
# generations gave a bound whose knees read at 0.052 (from 0.103 in the search's rollout);
# learned with the knees, its free run passed in 4 of 5 check seeds, 3 of 5 (0-4) and 5 of 5
# held-out, the flip came back in 5 of 5 in each, the pushes in at least 4 of 5 at 5 of 8
# points (the robot falling at 0.25-0.5 of its cycle, as the bound does). The knee read's
# weight (100 m per unit, 3.3 times notebook 13's) and floor (the push walk's read) were set
# before that run and not changed after it; nothing was tuned on seeds 0-4 or the held-out
# seeds. The second search came after this notebook's first committed run (its bound, search
# seed 1's, falling after pushes at 0.25-0.5 of its cycle, its target too): a scratch sample
# of 300 random bounds (Table 1's ranges, the bound's constraints, 1.44 Hz, body alone) found
# 33 whose taught target stands through the push at all of 12 points of its cycle, each
# slower than the bound (at most 4.5 m along x in 30 s, the bound 13.0 m), so standing and
# speed trade off and the first search's fall penalty (20 m, about the pushes' mean
# displacement) let speed win. The heavier penalty (50 m), more pushes (8) and a wider start
# (0.2) were set then and run once in scratch, with search seed 1: the same bound as here (its
# target stood through the push at 24 of 24 points played open loop in the loop). It was then
# added here; its learning on the check seeds was first seen in this notebook's run, where
# the rule kept search seed 1's bound (the second search's passed the free run in 3 of 5 check
# seeds, search seed 1's in 4). After that run, section 3 was extended to replay each
# search's own bound as well; the rule was not changed.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
check_seeds = [100, 101, 102, 103, 104]  # section 2: the bound chosen on these
rate_seeds = list(range(200, 220))       # section 3: notebook 10 section 9's seeds
start_gait = "bounding"      # the search starts here (notebook 02's bound)
search_seeds = [1, 2, 3]     # one search per CMA-ES seed; one bound is chosen
search_points = 6            # pushes per individual and generation (notebook 13's)
search_fall_penalty_m = 20.0
search_straight_s = 30.0     # the unpushed rollout in the fitness
search_straight_weight = 1.0
search_knee_read_weight = 100.0  # m off per unit of the knee read's NRMSE over the floor
search_knee_read_floor = 0.03    # (the push walk's read: 0.030; the bound's: 0.102)
search_generations = 20
search_popsize = 25
search_sigma0 = 0.1
heavy_search_seeds = [1]     # a second search, its falls heavier: one per CMA-ES seed
heavy_points = 8             # its pushes per individual and generation
heavy_fall_penalty_m = 50.0  # m off per fall in it
heavy_sigma0 = 0.2           # its initial step (normalised)
recover_s = 5.0              # each pushed rollout goes on this long after the pushes' cycle
check_points = 24            # section 3: each target played open loop, pushed at this many
gaits_dir = "data/gaits"
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
import json
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, plots
from tigrillo_lib.infra import checks, io, paths
from tigrillo_lib.loop import LoopConfig
from tigrillo_lib.snn.reservoir import ReservoirConfig
from tigrillo_lib.studies import learning_runs, push_search, replay, replay_verdict, search_runs

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
# notebook 14's bound's learning (learning_runs.BOUND_LEARNING), its replays and
# pushes; at smoke size notebook 14's with 2 s at F 1
LEARNING = learning_runs.BOUND_LEARNING
if smoke:
    LEARNING = dataclasses.replace(learning_runs.WALK_LEARNING_SMOKE, closed_learn_s=2.0)
    n_seeds, held_out_seeds, check_seeds, rate_seeds = 1, held_out_seeds[:1], check_seeds[:1], []
    search_seeds, search_generations, search_popsize, search_points = search_seeds[:1], 1, 4, 2
    heavy_search_seeds, heavy_points = heavy_search_seeds[:1], 2
    recover_s, check_points = 1.0, 2
    search_straight_s = max(LEARNING.test_s, push_search.KNEE_READ_MIN_S)
for name, value in (("search_points", search_points), ("heavy_points", heavy_points),
                    ("check_points", check_points)):
    checks.number(name, value, 1, integer=True)
if not search_seeds:
    raise ValueError("search_seeds = []; allowed: at least one CMA-ES seed")
if not check_seeds:
    raise ValueError("check_seeds = []; allowed: at least one seed (section 2 chooses on them)")
seeds = [seed + i for i in range(n_seeds)]
# the bound is read from gaits_dir; a smoke run writes its bound beside its results
GAITS_OUT = RES / "gaits" if smoke else paths.resolve(gaits_dir)
CAND_DIR = RES / "gait_candidates"
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
FREE_COLS = ["bound", "seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
             "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]
FLIP_COLS = ["bound", "seed_set", "seed", "status", "cycles_to_recover", "recovered_5_cycles",
             "recovered_upright", "upright_end", "freq_err_rel"]
t_start = time.perf_counter()


def learn(gait, set_seeds):
    """The learning runs of ``gait`` (a name or a gait file) on ``set_seeds``."""
    return LEARNING.learn(LEARNING.experiment(gait), set_seeds)


FREE, FLIP_TEST = replay.ReplayTest("free_run"), replay.ReplayTest("flip", (FLIP,))

# %% [markdown]
# ## 1 · The push-aware, knee-readable search, from three search seeds
#
# Each search is cached on its settings, the bound's fingerprint and
# `push_search.VERSION` (which holds the versions of what it runs); an interrupted one resumes from its checkpoint.

# %%
start_path = experiments.gait_file(start_gait, "start_gait")
start = gaits.load_gait(start_path)
TRIALS = search_runs.push_trials(
    PUSH, after_s=LEARNING.push_after_s, points=search_points, recover_s=recover_s,
    fall_penalty_m=search_fall_penalty_m, target_lowpass_hz=LEARNING.target_lowpass_hz,
    straight_s=search_straight_s, straight_weight=search_straight_weight,
    knee_read_weight=search_knee_read_weight, knee_read_floor=search_knee_read_floor)
# the second search: the same but for its pushes and their cost, and its initial step
HEAVY = dataclasses.replace(TRIALS, points=heavy_points, fall_penalty_m=heavy_fall_penalty_m)
# search -> (its candidates' name prefix, trials, initial step, CMA-ES seeds)
SEARCHES = {"first": ("", TRIALS, search_sigma0, search_seeds),
            "heavy": ("heavy-", HEAVY, heavy_sigma0, heavy_search_seeds)}
# candidate name -> (the search's result, its trials, which search)
searches = search_runs.cached_searches(
    start_path, SEARCHES, name="bounding-knee", generations=search_generations,
    popsize=search_popsize,
    label=lambda tr: f"{tr.points} pushes, a fall {tr.fall_penalty_m:g} m, ")
# the bound scored as each search scores (at the points its parameters fix)
start_eval = {kind: search_runs.start_scores(start, trials)
              for kind, (_, trials, _, _) in SEARCHES.items()}
search_table = search_runs.search_table(start_gait, SEARCHES, start_eval, searches, pushes=True)
search_table.round(3)

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True)
for ax, (kind, (_, tr, _, _)) in zip(axes, SEARCHES.items(), strict=True):
    plots.search_progress(ax, {n: r for n, (r, _, k) in searches.items() if k == kind},
                          start_eval[kind]["fitness"], start_gait)
    ax.set_xlabel("generation")
    ax.set_ylabel(f"fitness (m; a fall costs {tr.fall_penalty_m:g} m)")
    ax.set_title(f"{tr.points} pushes of {tr.force_N[1]:g} N", fontsize=8)
    ax.legend(fontsize=6)
fig.suptitle(f"Push-aware searches from the bound, {TRIALS.straight_s:g} s unpushed, knee "
             f"read {search_knee_read_weight:g} m per unit over {search_knee_read_floor:g}",
             fontsize=9)
plots.savefig(fig, FIG / "16_search.png")

# %% [markdown]
# **In the committed run.** Each search raised its best fitness from about -1 m in its first
# generation to 3.2-3.6 m (9-10 min a search on 2 cores; the best of a generation is scored
# at that generation's push points, so it is a lucky draw: at the points its own parameters
# fix the three bests score -0.2, -4.0 and -0.4 m, the bound -4.7 m). Unpushed, in the
# search's rollouts, the bound goes 13.0 m along x in 30 s and its knees read at 0.103;
# search seeds 1, 2 and 3 go 16.8, 15.8 and 11.8 m, their knees read at 0.052, 0.042 and
# 0.055: each halves the bound's read, none reaches the floor (0.03). At their own points
# they fall after 3, 4 and 2 of their 6 pushes (the bound after 2). Search seed 1 gives the
# scratch run's bound (best 3.63 m, knee read 0.052, 16.8 m along x).
#
# The second search (8 pushes, a fall costing 50 m, initial step 0.2; search seed 1, 11 min)
# rose to a best of 6.72 m. At its own points its bound falls after 1 of its 8 pushes (the
# bound after 4 at those points), goes 9.5 m along x unpushed in 30 s (the bound 13.0 m) and
# its knees read at 0.038, the nearest to the floor. It bounds with smaller, shorter front
# strokes (amplitude 28.5°, duty 0.38; the bound's 63.4°, 0.56), hind duty 0.16 (0.26) and
# the hind pair's phase offset from the front 63° (149°); the hind stroke stays (121°, 125°).

# %% [markdown]
# ## 2 · Which bound: chosen on seeds 100-104
#
# Each found bound learned with the knees on the check seeds, each controller replayed from
# home (warm-up on the target for 4 s, then 30 s): free, with the flip at 3 s, and pushed at
# each of `push_points` points of the cycle. Counted as issue #5 counts
# (`replay_verdict.criteria`).

# %%
candidates = {}  # name -> (gait, path of its file)
for name, (r, tr, _) in searches.items():
    g = gaits.gait_from_search(r, name=name)
    g = dataclasses.replace(g, evaluation={
        **g.evaluation, "search_kind": "push", "searched_from": io.shown(start_path),
        "push_trials": dataclasses.asdict(tr)})
    candidates[name] = (g, gaits.save_gait(CAND_DIR / f"{name}.json", g))
params = pd.DataFrame({start_gait: dataclasses.asdict(start.params),
                       **{n: dataclasses.asdict(g.params) for n, (g, _) in candidates.items()}}
                      ).drop(["gait"])
params

# %%
check_rows = []
for name, (g, path) in tqdm(candidates.items(), desc="candidates"):
    tests = [FREE, FLIP_TEST, *LEARNING.push_tests(PUSH, g.params.frequency_hz)]
    for r in learn(str(path), check_seeds):
        check_rows.append(LEARNING.replays(r, tests).assign(candidate=name))
check = pd.concat(check_rows, ignore_index=True)
check_verdict = replay_verdict.criteria(check, by=["candidate"])
knee_read = {name: r.best_evaluation["straight_knee_read_nrmse"]
             for name, (r, _, _) in searches.items()}
check_verdict["knee_read"] = [knee_read[c] for c in check_verdict.index]
c_free = experiments.with_passes(check[check["test"] == "free_run"])
check_verdict = check_verdict.join(replay_verdict.free_run_spread(c_free, "candidate"))
ranked = list(check_verdict.sort_values(
    ["free_run_passes", "points_back", "flip_back", "knee_read"],
    ascending=[False, False, False, True], kind="stable").index)
chosen = ranked[0]
# each search's own choice by the same rule: section 3 replays it too when it is not chosen
search_choice = {kind: next(n for n in ranked if searches[n][2] == kind)
                 for kind in dict.fromkeys(k for _, _, k in searches.values())}
chosen_gait = dataclasses.replace(candidates[chosen][0], name="bounding-knee", evaluation={
    **candidates[chosen][0].evaluation, "chosen_from": list(candidates),
    "check_seeds": check_seeds,
    "check": {k: (None if pd.isna(v) else float(v))
              for k, v in check_verdict.loc[chosen].items()}})
bound_path = gaits.save_gait(GAITS_OUT / "bounding-knee.json", chosen_gait)
print(f"chosen: {chosen}; wrote {io.shown(bound_path)}; each search's own choice: "
      f"{search_choice}")
check_verdict.round(4)

# %%
c_push = replay_verdict.push_rows(check)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True)
plots.candidates_replayed(axes, c_free, c_push, "candidate", chosen, experiments.NRMSE_MAX)
axes[0].set_xticks(range(len(candidates)))
axes[0].set_xticklabels([n.removeprefix("bounding-knee-") for n in candidates], fontsize=7)
axes[1].axhline(0.8, color="k", ls=":", lw=0.8)
axes[1].set_xlabel("phase of the target's cycle at the push")
axes[1].set_ylabel("share of seeds: gait back\nwithin 5 cycles")
axes[1].set_ylim(-0.05, 1.05)
axes[1].legend(fontsize=7)
fig.suptitle(f"Each found bound learned with the knees, check seeds {check_seeds[0]}-"
             f"{check_seeds[-1]}, replayed from home", fontsize=9)
plots.savefig(fig, FIG / "16_check.png")

# %% [markdown]
# **In the committed run.** Learned with the knees on the check seeds: search seed 1's bound
# passes the free run as stated in 4 of 5, seed 2's in 3, seed 3's in none (its windowed
# NRMSE 0.23, against 0.13 and 0.15); the flip comes back in 5, 5 and 1 of 5. Every one falls
# after the push over part of its cycle: the gait back in at least 4 of 5 seeds at 4, 4 and
# 5 of the 8 points, none at 0.375. The second search's bound passes the free run in 3 of 5
# (its misses at a one-lag NRMSE of 0.38 and 0.43, the frequency within 0.4 %; windowed NRMSE
# 0.17), its flip comes back in 5 of 5, and its gait after the push in at least 4 of 5 at 7
# of 8 points (36 of 40 pushes). The rule, the free run first, takes search seed 1's bound;
# the second search's own choice, its one bound, is replayed beside it in section 3.

# %% [markdown]
# ## 3 · The chosen bound and the second search's, replayed from home
#
# Learned on seeds 0-4, the held-out seeds and the rate seeds; each controller replayed from
# home, measured as notebooks 12-15 measure their replays. Each search's own bound where it
# is not the chosen one (here the second search's) is learned and replayed the same way.
# Beside them, notebook 14's bound (the same learning, the bound itself) from its results
# file.

# %%
# the chosen bound as a name in data/gaits (a smoke run's: its path); the other searches'
# choices as their candidate files
GAIT = str(bound_path) if smoke else bound_path.stem
BOUNDS = {chosen: GAIT, **{n: str(candidates[n][1]) for n in search_choice.values()
                           if n != chosen}}
# every search keeps the frequency
PUSH_TESTS = LEARNING.push_tests(PUSH, chosen_gait.params.frequency_hz)
sets = {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [
            FREE, FLIP_TEST, replay.ReplayTest("sensors_cut", sensors_cut=True), *PUSH_TESTS]),
        "held-out": (held_out_seeds, [FREE, FLIP_TEST, *PUSH_TESTS]),
        **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": (rate_seeds, [FREE, FLIP_TEST])}
           if rate_seeds else {})}
runs = {(b, set_name): learn(gait_ref, set_seeds)  # (bound, seed set) -> its learning runs
        for b, gait_ref in BOUNDS.items()
        for set_name, (set_seeds, _) in tqdm(sets.items(), desc=f"{b}: seed sets")}
replayed = [LEARNING.replays(r, sets[set_name][1]).assign(bound=b, seed_set=set_name)
            for (b, set_name), rs in runs.items() for r in rs]
replayed = pd.concat(replayed, ignore_index=True)
free = experiments.with_passes(replayed[replayed["test"] == "free_run"])
flips = replayed[replayed["test"] == "flip"]
flips = flips.assign(recovered_5_cycles=flips["recovered_5_cycles"].eq(True))  # NaN: not back
free[FREE_COLS].round(3)

# %%
flips[FLIP_COLS].round(3)

# %% [markdown]
# The issue's own push, notebook 05's (20 N sideways for 0.2 s, 3 s into the free run), on
# seeds 0-4 and the held-out seeds: it lands at one point of the bound's cycle, given below.

# %%
PUSH_AT_3S = replay.ReplayTest("push_at_3s", (PUSH,))
literal = [LEARNING.replays(r, [FREE, PUSH_AT_3S]).assign(bound=b, seed_set=set_name)
           for b in BOUNDS for set_name in list(sets)[:2] for r in runs[(b, set_name)]]
literal = pd.concat(literal, ignore_index=True)
literal = literal[literal["test"] == PUSH_AT_3S.name]
literal_phase = (LEARNING.warmup_s + PUSH["start_s"]) * chosen_gait.params.frequency_hz % 1.0
print(f"the push at {LEARNING.warmup_s + PUSH['start_s']:g} s from home lands at "
      f"{literal_phase:.3f} of the target's cycle; gait back within 5 cycles in",
      {" / ".join(k): f"{int(d['recovered_5_cycles'].eq(True).sum())} of {len(d)}"
       for k, d in literal.groupby(["bound", "seed_set"], sort=False)})
literal[FLIP_COLS].round(3)

# %%
verdict = replay_verdict.criteria(replayed, by=["bound", "seed_set"])
nb14_path = RES / "14_closed_learning.json"
nb14 = json.loads(nb14_path.read_text()) if nb14_path.exists() else None
if nb14 is not None:  # notebook 14's bound, the same learning: its verdict per seed set
    before = pd.DataFrame(nb14["verdict"])
    before = before[before["gait"] == start_gait].drop(columns=["gait", "closed_learn_s"])
    before = before.set_index("seed_set")
else:
    before = pd.DataFrame(columns=verdict.columns).rename_axis("seed_set")
beside = pd.concat({**{"16: " + n: verdict.loc[n] for n in BOUNDS},
                    "14: " + start_gait: before}, names=["source"]).reset_index()
beside

# %%
# over every seed set; a missing reading counts as a miss
rates = replay_verdict.overall_rates(free, flips, "bound")
rates.round(3)

# %%
around = replay_verdict.around_the_cycle(replayed, by=["bound", "seed_set"])
cut = experiments.with_passes(replayed[replayed["test"] == "sensors_cut"])
# each target played open loop from home (F = 0; a small network, which does not act),
# pushed once at each of check_points points of its cycle (notebook 13's loop check)
PLAY = LoopConfig(reservoir=ReservoirConfig(n_populations=8, neurons_per_population=10,
                                            neurons_per_input=8))
open_sweep = pd.concat([push_search.loop_push_sweep(
    g, np.arange(check_points) / check_points, PLAY, TRIALS).assign(gait=n)
    for n, g in {start_gait: start, **{b: candidates[b][0] for b in BOUNDS}}.items()],
    ignore_index=True)
falls_open_loop = {n: push_search.falling_spans(d["phase"], d["upright"])
                   for n, d in open_sweep.groupby("gait", sort=False)}
print("open loop, up after the push at", {n: f"{int(d['upright'].sum())} of {len(d)}"
                                          for n, d in open_sweep.groupby("gait", sort=False)},
      "points; falling over", falls_open_loop)
nb14_around = pd.DataFrame(nb14["pushes"]["around_the_cycle"]) if nb14 is not None else None
if nb14_around is not None:
    nb14_around = nb14_around[nb14_around["gait"] == start_gait]
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True, sharey=True)
for ax, set_name in zip(axes, [f"seeds {seeds[0]}-{seeds[-1]}", "held-out"], strict=True):
    shown_sets = [(f"here: {b}" + (" (chosen)" if b == chosen else ""),
                   around[around["bound"] == b], "o-") for b in BOUNDS]
    if nb14_around is not None:
        shown_sets.insert(0, (f"notebook 14: {start_gait}", nb14_around, "o--"))
    for label, a, style in shown_sets:
        d = a[a["seed_set"] == set_name]
        ax.plot(d["phase"], d["recovered_5_cycles"] / d["n"], style, label=label)
    for a, b in falls_open_loop[chosen]:  # grey: where the chosen target falls open loop
        for lo, hi in ([(a, b)] if a <= b else [(a, 1.0), (0.0, b)]):
            ax.axvspan(lo - 0.5 / check_points, hi + 0.5 / check_points, color="0.9", lw=0)
    ax.axhline(0.8, color="k", ls=":", lw=0.8)
    ax.set_title(set_name, fontsize=9)
    ax.set_xlabel("phase of the target's cycle at the push")
axes[0].set_ylabel("share of seeds: gait back\nwithin 5 cycles of the push")
axes[0].set_ylim(-0.05, 1.05)
axes[0].legend(fontsize=7)
fig.suptitle("The bound with the knees, pushed 20 N sideways for 0.2 s at points of its "
             "cycle, replayed from home (grey: where the chosen bound's target, played open "
             "loop, falls after the push)", fontsize=9)
plots.savefig(fig, FIG / "16_pushes.png")
around

# %%
cut[["bound", "seed", "status", "passes", "freq_err_rel", "nrmse", "distance_ratio"]].round(3)

# %% [markdown]
# **In the committed run**, the chosen bound (search seed 1's) beside notebook 14's bound,
# learned the same way:
# - **The free run** passes as stated in 3 of 5 seeds (0-4), 5 of 5 held-out and 12 of 20 on
#   seeds 200-219 (20 of 30, rate 0.67, 95 % interval 0.49-0.81; at that rate five seeds
#   have 4 passing with probability 0.46), notebook 14's bound 3, 2 and 9 (14 of 30). Every
#   miss is the one-lag NRMSE alone (0.351-0.545), its readout 0.26-0.75 % off in frequency;
#   every pass within 0.46 %. The knee-readable bound copies its target better (windowed
#   NRMSE 0.12-0.18; notebook 14's bound 0.15-0.25) and holds the frequency as well (median
#   error 0.13-0.30 % per set), but its one-lag NRMSE still fails as the bound's did, on a
#   drift of a few tenths of a percent. Distance along x 0.89-1.01 of its target's open loop,
#   phases within 1.3°, upright throughout.
# - **The flip**: the gait back within 5 cycles in 30 of 30 seeds (at most 2.25 cycles), every
#   robot upright at the end (notebook 14's bound: 5 of 5 on seeds 0-4).
# - **The issue's push** (notebook 05's, 3 s into the free run, 7 s from home: at 0.08 of the
#   cycle): the gait back in 3 of 5 seeds (0-4; seeds 3 and 4 end on their backs) and 5 of 5
#   held-out.
# - **The pushes**: the gait back in at least 4 of 5 seeds at 5 of 8 points in both sets (28
#   of 40 pushes back in each), as notebook 14's bound (5 and 6 of 8). After pushes at 0.25,
#   0.375 and 0.5 of its cycle the robot falls (none of 5 upright at 0.375 and 0.5 in either
#   set) and the gait is back in 1-2 of 5. The bound's target itself falls there: played open
#   loop and pushed at 24 points of its cycle, the chosen bound's target stays up at 12 of
#   them (it falls from 0.17 to 0.54 and at 0.92-0.96), the bound's at 16 (it falls from 0.25
#   to 0.54). No controller that copies its target holds a push the target itself falls
#   under, and the first search's fitness, which paid 20 m for each fall of its six pushes,
#   did not find a bound that stands through this one (the second search's did: below).
# - **Sensors cut**: no gait survives (4 of 5 readouts diverge; the fifth runs 82 % off in
#   frequency).
#
# **The second search's bound** (bounding-knee-heavy-seed1), learned and replayed the same way:
# - **The free run** passes as stated in 2 of 5 seeds (0-4), 5 of 5 held-out and 11 of 20 on
#   seeds 200-219 (18 of 30, rate 0.60, 95 % interval 0.42-0.75; P(4 of 5) 0.34). Every miss
#   is again the one-lag NRMSE alone (0.361-0.807), its readout 0.3-1.2 % off in frequency;
#   every pass within 0.49 %. Windowed NRMSE 0.14-0.21, distance along x 0.82-0.99 of its
#   target's open loop, phases within 3.7°, upright throughout.
# - **The flip**: the gait back within 5 cycles in 29 of 30 (at most 3.75 cycles; seed 203
#   after 6).
# - **The push** (3 s into the free run, at 0.08 of the cycle): back in 4 of 5 seeds
#   (0-4; seed 2 ends on its side) and 5 of 5 held-out.
# - **The pushes**: the gait back in at least 4 of 5 seeds at 7 of 8 points in both sets (37 of
#   40 pushes back in each; 7 and 6 of 8 points with the robot upright too). The points it
#   misses are 0.0 on seeds 0-4 (3 of 5) and 0.625 held-out (3 of 5); at 0.25-0.5, where the
#   chosen bound falls, it is back in 5 of 5. Its target, played open loop and pushed at 24
#   points, stays up at all 24 in this cycle (from 7.64 s since home); in other cycles it
#   falls about the start of the cycle, and after notebook 05's push itself (notebook 19).
# - **Sensors cut**: no gait survives (4 of 5 diverge; the fifth 47 % off in frequency).
#
# So the heavier fall penalty found a bound whose body stands through the push and whose
# controllers hold it over the cycle, at some cost to the free run (2 of 5 on seeds 0-4, 18
# of 30 in all, against the chosen bound's 3 of 5 and 20 of 30; the intervals overlap).

# %% [markdown]
# ## 4 · Issue #5's criteria on the replays
#
# Per seed set: the seeds whose free run passes as stated (frequency within 5 %, one-lag
# NRMSE at most 0.35, distance along x at least 60 % of the taught target's open loop,
# phase relations within 30°); the flip: the gait back within 5 cycles; the pushes: the
# points of the cycle where the gait is back (`points_back`; and back with the robot
# upright) in at least 80 % of the seeds; the sensors cut: free runs passing.

# %%
verdict

# %% [markdown]
# **The bound with the knees does not meet issue #5's criteria.** The chosen bound (search
# seed 1's) takes the free run from 14 to 20 of 30 seeds (3 of 5 on seeds 0-4, 5 of 5
# held-out) and keeps the flip (30 of 30), but the free run is short of 4 of 5 on seeds 0-4
# (a rate of 0.67), and after the push its gait comes back in 3 of 5 seeds (0-4) at the
# issue's point (3 s into the free run) and in at least 4 of 5 at 5 of 8 points of its cycle
# only: at 0.25-0.5 the robot falls, as its target, played open loop, falls there too. The
# second search's bound meets the disturbance criteria (the flip 5 of 5 and 5 of 5, the
# issue's push 4 of 5 and 5 of 5, the push back at 7 of 8 points of its cycle in both sets)
# but not the free run (2 of 5 on seeds 0-4, 18 of 30 in all). With the hips as sensors the
# bound met its criteria (notebooks 11-12, a stated deviation); with the knees the push walk
# met them (notebook 15). What is left for the bound with the knees is a free run that holds
# its phase over 30 s: every miss of both bounds is the one-lag NRMSE alone, on a readout a
# few tenths of a percent to 1.2 % off the target's frequency.

# %%
out = {
    "smoke": smoke, "start_gait": start_gait, "seeds": seeds, "held_out_seeds": held_out_seeds,
    "check_seeds": check_seeds, "rate_seeds": rate_seeds,
    **LEARNING.described(),
    "search": {"trials": dataclasses.asdict(TRIALS), "seeds": search_seeds,
               "generations": search_generations, "popsize": search_popsize,
               "sigma0": search_sigma0, "table": io.records(search_table),
               "heavy": {"trials": dataclasses.asdict(HEAVY), "seeds": heavy_search_seeds,
                         "sigma0": heavy_sigma0}},
    "check": {"verdict": io.records(check_verdict.reset_index()),
              "free_run": io.records(c_free[["candidate", "seed", "passes", "freq_err_rel",
                                             "nrmse", "nrmse_windowed"]])},
    "chosen": chosen, "gait_file": io.shown(bound_path),
    "search_choice": search_choice,
    "replayed_bounds": {n: io.shown(bound_path) if n == chosen else io.shown(g)
                        for n, g in BOUNDS.items()},
    "free_run": {"per_seed": io.records(free[FREE_COLS])},
    "flip": {"per_seed": io.records(flips[FLIP_COLS])},
    "rates": io.records(rates),
    "pushes": {"around_the_cycle": io.records(around),
               "push_starts_s": [t.disturbances[0]["start_s"] for t in PUSH_TESTS],
               "open_loop": {"points": check_points, "falls_over": falls_open_loop,
                             "per_point": io.records(open_sweep)},
               "at_3s": {"phase": literal_phase, "per_seed": io.records(literal[FLIP_COLS])}},
    "sensors_cut": io.records(cut[["bound", "seed", "status", "passes", "freq_err_rel", "nrmse",
                                   "distance_ratio"]]),
    "verdict": io.records(verdict.reset_index()),
    "beside_notebook_14": io.records(beside),
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "16_knee_bound.json", out)
verdict
