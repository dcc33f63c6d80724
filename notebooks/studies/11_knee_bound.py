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
# # 11 · A bound read from its knees: its free run and its phase (beyond the paper)
#
# **The question.** With the knees as sensors (the paper's), the bound of study 10 (section
# `closed_learning`) misses issue #5's free-run criterion: replayed from home its free run
# passes as stated in 3 of 5 seeds (0-4), 2 of 5 held-out and 9 of 20 more (14 of 30), and
# its gait is back after the push at 5 and 6 of 8 points of its cycle; with the hips as
# sensors (study 09, a stated deviation) it passes in 30 of 30. Study 10 found that the walks
# whose controllers pass with the knees are those whose knees carry the hip targets: a ridge
# read of the knee angles' last 15 loop steps (`push_search.knee_read_nrmse`, NRMSE of the
# taught hip targets, target played open loop) is 0.030 for the push walk, 0.074 for the
# written walk, 0.082 for the refined walk, and **0.102 for the bound**, whose windowed NRMSE
# with the knees (0.15-0.25) is the worst of the four. Can a bound whose knees read better
# run free as stated, and what holds its phase?
#
# **The answer** (measured at commit c398dd9, former notebooks 16-18). **Yes, with a 20 %
# stronger read of the knees.** A push-aware, knee-readable search from the bound (sections
# 1-2) found `data/gaits/bounding-knee.json`: its free run passes as stated in 20 of 30 seeds
# (3 of 5 on seeds 0-4), the flip in 30 of 30, but after pushes at 0.25-0.5 of its cycle the
# robot falls, as its target does played open loop. A second search whose falls cost more
# found a bound (`bounding-knee-heavy-seed1`) that meets the disturbance criteria (the push
# back at 7 of 8 points in both sets, the flip 29 of 30) but not the free run (18 of 30; 2 of
# 5 on seeds 0-4) (sections 3-4). Every miss of both is the one-lag NRMSE alone, on a readout
# 0.26-1.2 % off the target's frequency: running free its phase wanders, from steps of about
# 5° a cycle that enter where the reservoir reads the knees (a knee read jitters by 5.1° a
# cycle under the teacher's clock, a hip read of the same gait by 1.3°), and part of a seed's
# drift is a draw on its run (sections 5-6). Nine levers of the learning did not steady it
# (FINDINGS.md: a dead end). The sensor DC at x1.2 (480 pA per unit, chosen on check seeds by
# a rule set beforehand: section 7) lowers the phase step from 5.3° to 3.4° a cycle, and the
# second search's bound then **passes the free run as stated in 5 of 5 seeds (0-4), 5 of 5
# held-out and 17 of 20 more (27 of 30; the preset's DC 18 of 30, McNemar's exact p 0.022)**,
# keeps the flip (30 of 30) and the pushes around the cycle (7 of 8 points in both sets); after
# notebook 05's own push (3 s into the free run, at 0.08 of the cycle) its gait comes back in
# 3 of 5 seeds (0-4) and 5 of 5 held-out (section 8). Whether that bound also stands through
# notebook 05's push is study 12's question.
#
# 1. **A push-aware, knee-readable search from the bound**: study 10's CMA-ES fitness
#    (`push_search.search_push_gait`: pushes at `search_points` points of a cycle after 7 s
#    from home, a fall costing `search_fall_penalty_m`, plus an unpushed rollout of 30 s along
#    x less its drift sideways), with its knee-read term weighted `search_knee_read_weight`
#    metres per unit over a floor of `search_knee_read_floor` (the push walk's read). The
#    bound's frequency, body and CPG settings are kept. Three search seeds. **A second
#    search whose falls cost more**: the same fitness with `heavy_points` pushes, a fall
#    costing `heavy_fall_penalty_m` and an initial step of `heavy_sigma0`, search seeds
#    `heavy_search_seeds` (the first search's bounds all fell after part of their pushes).
# 2. **Which bound, chosen on seeds 100-104**: each found bound learned with the knees as
#    study 10's bound (300 populations, 40 s open loop, a 120 s ramp to 0.95, then 20 s at
#    F = 1; the CPG low-passed at 2 Hz taught; study 09's loop filters) and each controller
#    replayed from home: the free run, the flip, and the push at `push_points` points of the
#    cycle. The rule: the most seeds passing the free run as stated, then the most points
#    with the gait back after the push in at least 4 of 5 seeds, then the most flips back
#    within 5 cycles, then the knee read. It is written to `data/gaits/bounding-knee.json`;
#    each candidate is kept in `data/results/gait_candidates/` (study 12 reads the second
#    search's). The same rule also picks each search's own bound.
# 3. **The chosen bound and the second search's, replayed from home** on seeds 0-4 (free
#    run, flip, sensors cut, the pushes), the held-out seeds 10-14 (free run, flip, the
#    pushes) and 20 more (200-219: free run, flip), beside study 10's bound (read from its
#    results).
# 4. **Issue #5's criteria** on those replays (`replay_verdict.criteria`).
# 5. **Where the phase goes: long free runs from two starts**, on check seeds 100-104 (never
#    used for a verdict): the two bounds of section 3 and notebook 02's bound (`original`),
#    each replayed for `long_s` after warm-ups of `warmup_s` and `second_warmup_s`; each run's
#    phase against the target cycle by cycle (`phase_wander.cycle_phases`) and its wander, the
#    RMS change of the phase over `spans` cycles (43 cycles: the 30 s test).
# 6. **The loop's lags, cycle by cycle**: the body's (readout to knees), the outer path's
#    (readout to sensor values) and the network's (sensor values to the next cycle's
#    readout), in the free run and under the teacher (F = 0, `driven_s`), for those bounds
#    and for the original bound sensed at the hips (`hip`: study 09's deviation, learned as
#    there), whose free run held its phase in 30 of 30 seeds.
# 7. **A stronger read of the knees: the sensor DC on the check seeds**: the second search's
#    bound learned as in section 2, its sensor DC times each of `dc_factors`; its free run as
#    stated and its wander, and one factor chosen by a rule set before the sweep ran.
# 8. **The chosen DC on the verdict seeds**, replayed as in section 3, beside the preset's DC
#    (section 3's runs), with issue #5's criteria and two exact tests of the free-run counts.
#
# Disclosed (sections 1-4): found in a scratch run first, this search with search seed 1 and
# 20 generations gave a bound whose knees read at 0.052 (from 0.103 in the search's rollout);
# learned with the knees, its free run passed in 4 of 5 check seeds, 3 of 5 (0-4) and 5 of 5
# held-out, the flip came back in 5 of 5 in each, the pushes in at least 4 of 5 at 5 of 8
# points (the robot falling at 0.25-0.5 of its cycle, as the bound does). The knee read's
# weight (100 m per unit, 3.3 times study 10's push search's) and floor (the push walk's read)
# were set before that run and not changed after it; nothing was tuned on seeds 0-4 or the
# held-out seeds. The second search came after the first full run of sections 1-4 (its bound,
# search seed 1's, falling after pushes at 0.25-0.5 of its cycle, its target too): a scratch
# sample of 300 random bounds (Table 1's ranges, the bound's constraints, 1.44 Hz, body alone)
# found 33 whose taught target stands through the push at all of 12 points of its cycle, each
# slower than the bound (at most 4.5 m along x in 30 s, the bound 13.0 m), so standing and
# speed trade off and the first search's fall penalty (20 m, about the pushes' mean
# displacement) let speed win. The heavier penalty (50 m), more pushes (8) and a wider start
# (0.2) were set then and run once in scratch, with search seed 1: the same bound as here (its
# target stood through the push at 24 of 24 points played open loop in the loop). It was then
# added; its learning on the check seeds was first seen in the full run, where the rule kept
# search seed 1's bound (the second search's passed the free run in 3 of 5 check seeds,
# search seed 1's in 4). After that run, section 3 was extended to replay each search's own
# bound as well; the rule was not changed. Sections 5-6: the long free runs from two starts
# and the lags' reading were first run in scratch; the learning runs here are those cache
# entries. The original bound with the knees was added after seeing them, to set the
# hip-sensed bound beside the same gait read from its knees. Sections 7-8: factors 0.7, 1.15,
# 1.3, 1.5 and 2 were run on the check seeds in scratch before the sweep (their learning runs
# are the cache entries read here), which set the sweep's range; 1.1, 1.2, 1.25 and 1.35 were
# first run for the sweep. No DC other than the preset's had been run on seeds 0-4, 10-14 or
# 200-219 before section 8.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
check_seeds = [100, 101, 102, 103, 104]  # sections 2, 5-7: chosen and measured on these
rate_seeds = list(range(200, 220))       # sections 3 and 8: study 09's rate seeds
start_gait = "bounding"      # the search starts here (notebook 02's bound)
search_seeds = [1, 2, 3]     # one search per CMA-ES seed; one bound is chosen
search_points = 6            # pushes per individual and generation (study 10's push search's)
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
second_warmup_s = 4.52       # section 5: the same controller, its free run 0.52 s later
long_s = 92.0                # sections 5 and 7: the long free runs (the first 2 s unmeasured)
driven_s = 44.0              # section 6: the controller read under the teacher (F 0)
spans = [1, 10, 43]          # cycles of the wander (43: about the 30 s test at 1.44 Hz)
hip_gait = "bounding"        # section 6: sensed at the hips, study 09's learning
dc_factors = [0.7, 1.0, 1.1, 1.15, 1.2, 1.25, 1.3, 1.35, 1.5]  # section 7's sensor DC
choose_span = 10             # cycles: section 7's rule's wander
max_freq_err = 0.05          # the rule: a factor whose free runs all keep the frequency
gaits_dir = "data/gaits"
figures_dir = "figures"
results_dir = "data/results"

# %%
import dataclasses
import json
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import scipy.stats
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, plots
from tigrillo_lib.infra import checks, io, notebook, paths
from tigrillo_lib.loop import LoopConfig
from tigrillo_lib.snn.reservoir import ReservoirConfig
from tigrillo_lib.studies import (
    learning_runs,
    levers,
    phase_wander,
    push_search,
    replay,
    replay_verdict,
    search_runs,
)

FIG, RES = notebook.setup(figures_dir, results_dir)
# study 10's bound's learning (learning_runs.BOUND_LEARNING), its replays and pushes
LEARNING = learning_runs.BOUND_LEARNING_SMOKE if smoke else learning_runs.BOUND_LEARNING
if smoke:
    n_seeds, held_out_seeds, check_seeds, rate_seeds = 1, held_out_seeds[:1], check_seeds[:1], []
    search_seeds, search_generations, search_popsize, search_points = search_seeds[:1], 1, 4, 2
    heavy_search_seeds, heavy_points = heavy_search_seeds[:1], 2
    recover_s, check_points = 1.0, 2
    search_straight_s = max(LEARNING.test_s, push_search.KNEE_READ_MIN_S)
    long_s, driven_s, spans, choose_span = 12.0, 10.0, [1, 5], 5
    dc_factors = [1.0, 1.2]
checks.number("n_seeds", n_seeds, 1, integer=True)
for name, value in (("search_points", search_points), ("heavy_points", heavy_points),
                    ("check_points", check_points), ("choose_span", choose_span)):
    checks.number(name, value, 1, integer=True)
for name, value in (("long_s", long_s), ("driven_s", driven_s)):
    checks.number(name, value, 10.0)
checks.number("max_freq_err", max_freq_err, 0.0, strict=True)
if not search_seeds:
    raise ValueError("search_seeds = []; allowed: at least one CMA-ES seed")
if not heavy_search_seeds:
    raise ValueError("heavy_search_seeds = []; allowed: at least one CMA-ES seed (sections "
                     "5-8 read the second search's bound)")
if not check_seeds:
    raise ValueError("check_seeds = []; allowed: at least one seed (section 2 chooses on them)")
if choose_span not in spans:
    raise ValueError(f"choose_span = {choose_span!r}; allowed: one of spans, {spans}")
if len(set(dc_factors)) != len(dc_factors):
    raise ValueError(f"dc_factors = {dc_factors!r}; allowed: factors each given once")
if 1.0 not in dc_factors:
    raise ValueError(f"dc_factors = {dc_factors!r}; allowed: factors with 1.0 among them "
                     "(the preset's DC, section 3's learning)")
DC_LEVERS = {f: f"dc:{f!r}" for f in dc_factors}
for lever in DC_LEVERS.values():  # each factor checked before anything runs
    levers.parse(lever)
seeds = [seed + i for i in range(n_seeds)]
# the bound is read from gaits_dir; a smoke run writes its bound beside its results
GAITS_OUT = RES / "gaits" if smoke else paths.resolve(gaits_dir)
CAND_DIR = RES / "gait_candidates"
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
FREE, FLIP_TEST = replay.ReplayTest("free_run"), replay.ReplayTest("flip", (FLIP,))
PUSH_AT_3S = replay.ReplayTest("push_at_3s", (PUSH,))
FREE_COLS = ["bound", "seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
             "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]
FLIP_COLS = ["bound", "seed_set", "seed", "status", "cycles_to_recover", "recovered_5_cycles",
             "recovered_upright", "upright_end", "freq_err_rel"]
wander_cols = [f"wander_{n}_deg" for n in spans]
t_start = time.perf_counter()


def learn_bound(gait, set_seeds):
    """The learning runs of ``gait`` (a name or a gait file) on ``set_seeds``."""
    return LEARNING.learn(LEARNING.experiment(gait), set_seeds)


def learn_check(exp):
    """The learning run of ``exp`` on the check seeds, in one batch."""
    (r,) = LEARNING.learn(exp, check_seeds, batch=len(check_seeds))
    return r


def seed_sets(push_tests):
    """Seed set -> (its seeds, its replays): sections 3 and 8's, pushed by ``push_tests``."""
    return {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [
                FREE, FLIP_TEST, replay.ReplayTest("sensors_cut", sensors_cut=True),
                *push_tests]),
            "held-out": (held_out_seeds, [FREE, FLIP_TEST, *push_tests]),
            **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": (rate_seeds, [FREE, FLIP_TEST])}
               if rate_seeds else {})}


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
plots.savefig(fig, FIG / "11_search.png")

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 16).** Each search raised its best fitness
# from about -1 m in its first generation to 3.2-3.6 m (9-10 min a search on 2 cores; the best
# of a generation is scored at that generation's push points, so it is a lucky draw: at the
# points its own parameters fix the three bests score -0.2, -4.0 and -0.4 m, the bound
# -4.7 m). Unpushed, in the search's rollouts, the bound goes 13.0 m along x in 30 s and its
# knees read at 0.103; search seeds 1, 2 and 3 go 16.8, 15.8 and 11.8 m, their knees read at
# 0.052, 0.042 and 0.055: each halves the bound's read, none reaches the floor (0.03). At their
# own points they fall after 3, 4 and 2 of their 6 pushes (the bound after 2). Search seed 1
# gives the scratch run's bound (best 3.63 m, knee read 0.052, 16.8 m along x).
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
    candidates[name] = gaits.save_candidate(
        r, name, CAND_DIR, search_kind="push", searched_from=io.shown(start_path),
        push_trials=dataclasses.asdict(tr))
params = pd.DataFrame({start_gait: dataclasses.asdict(start.params),
                       **{n: dataclasses.asdict(g.params) for n, (g, _) in candidates.items()}}
                      ).drop(["gait"])
params

# %%
check_rows = []
for name, (g, path) in tqdm(candidates.items(), desc="candidates"):
    tests = [FREE, FLIP_TEST, *LEARNING.push_tests(PUSH, g.params.frequency_hz)]
    for r in learn_bound(str(path), check_seeds):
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
plots.savefig(fig, FIG / "11_check.png")

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 16).** Learned with the knees on the check
# seeds: search seed 1's bound passes the free run as stated in 4 of 5, seed 2's in 3, seed
# 3's in none (its windowed NRMSE 0.23, against 0.13 and 0.15); the flip comes back in 5, 5
# and 1 of 5. Every one falls after the push over part of its cycle: the gait back in at least
# 4 of 5 seeds at 4, 4 and 5 of the 8 points, none at 0.375. The second search's bound passes
# the free run in 3 of 5 (its misses at a one-lag NRMSE of 0.38 and 0.43, the frequency within
# 0.4 %; windowed NRMSE 0.17), its flip comes back in 5 of 5, and its gait after the push in
# at least 4 of 5 at 7 of 8 points (36 of 40 pushes). The rule, the free run first, takes
# search seed 1's bound; the second search's own choice, its one bound, is replayed beside it
# in section 3.

# %% [markdown]
# ## 3 · The chosen bound and the second search's, replayed from home
#
# Learned on seeds 0-4, the held-out seeds and the rate seeds; each controller replayed from
# home, measured as study 10 measures its replays. Each search's own bound where it is not the
# chosen one (here the second search's) is learned and replayed the same way. Beside them,
# study 10's bound (the same learning, the bound itself) from its results file.

# %%
# the chosen bound as a name in data/gaits (a smoke run's: its path); the other searches'
# choices as their candidate files
GAIT = str(bound_path) if smoke else bound_path.stem
BOUNDS = {chosen: GAIT, **{n: str(candidates[n][1]) for n in search_choice.values()
                           if n != chosen}}
# every search keeps the frequency
PUSH_TESTS = LEARNING.push_tests(PUSH, chosen_gait.params.frequency_hz)
sets = seed_sets(PUSH_TESTS)
runs = {(b, set_name): learn_bound(gait_ref, set_seeds)  # (bound, seed set) -> its runs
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
closed_path = RES / "10_walk_disturbances.json"
# study 10's bound, the same learning (its section closed_learning): its verdict per seed set
closed = (json.loads(closed_path.read_text())["closed_learning"] if closed_path.exists()
          else None)
if closed is not None:
    before = pd.DataFrame(closed["verdict"])
    before = before[before["gait"] == start_gait].drop(columns=["gait", "closed_learn_s"])
    before = before.set_index("seed_set")
else:
    before = pd.DataFrame(columns=verdict.columns).rename_axis("seed_set")
beside = pd.concat({**{"11: " + n: verdict.loc[n] for n in BOUNDS},
                    "10: " + start_gait: before}, names=["source"]).reset_index()
beside

# %%
# over every seed set; a missing reading counts as a miss
rates = replay_verdict.overall_rates(free, flips, "bound")
rates.round(3)

# %%
around = replay_verdict.around_the_cycle(replayed, by=["bound", "seed_set"])
cut = experiments.with_passes(replayed[replayed["test"] == "sensors_cut"])
# each target played open loop from home (F = 0; a small network, which does not act),
# pushed once at each of check_points points of its cycle (study 10's loop check)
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
closed_around = (pd.DataFrame(closed["pushes"]["around_the_cycle"]) if closed is not None
                 else None)
if closed_around is not None:
    closed_around = closed_around[closed_around["gait"] == start_gait]
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True, sharey=True)
for ax, set_name in zip(axes, [f"seeds {seeds[0]}-{seeds[-1]}", "held-out"], strict=True):
    shown_sets = [(f"here: {b}" + (" (chosen)" if b == chosen else ""),
                   around[around["bound"] == b], "o-") for b in BOUNDS]
    if closed_around is not None:
        shown_sets.insert(0, (f"study 10: {start_gait}", closed_around, "o--"))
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
plots.savefig(fig, FIG / "11_pushes.png")
around

# %%
cut[["bound", "seed", "status", "passes", "freq_err_rel", "nrmse", "distance_ratio"]].round(3)

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 16)**, the chosen bound (search seed 1's)
# beside study 10's bound, learned the same way:
# - **The free run** passes as stated in 3 of 5 seeds (0-4), 5 of 5 held-out and 12 of 20 on
#   seeds 200-219 (20 of 30, rate 0.67, 95 % interval 0.49-0.81; at that rate five seeds
#   have 4 passing with probability 0.46), study 10's bound 3, 2 and 9 (14 of 30). Every
#   miss is the one-lag NRMSE alone (0.351-0.545), its readout 0.26-0.75 % off in frequency;
#   every pass within 0.46 %. The knee-readable bound copies its target better (windowed
#   NRMSE 0.12-0.18; study 10's bound 0.15-0.25) and holds the frequency as well (median
#   error 0.13-0.30 % per set), but its one-lag NRMSE still fails as the bound's did, on a
#   drift of a few tenths of a percent. Distance along x 0.89-1.01 of its target's open loop,
#   phases within 1.3°, upright throughout.
# - **The flip**: the gait back within 5 cycles in 30 of 30 seeds (at most 2.25 cycles), every
#   robot upright at the end (study 10's bound: 5 of 5 on seeds 0-4).
# - **The issue's push** (notebook 05's, 3 s into the free run, 7 s from home: at 0.08 of the
#   cycle): the gait back in 3 of 5 seeds (0-4; seeds 3 and 4 end on their backs) and 5 of 5
#   held-out.
# - **The pushes**: the gait back in at least 4 of 5 seeds at 5 of 8 points in both sets (28
#   of 40 pushes back in each), as study 10's bound (5 and 6 of 8). After pushes at 0.25,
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
#   falls about the start of the cycle, and after notebook 05's push itself (study 12).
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
# **At the preset's sensor DC the bound with the knees does not meet issue #5's criteria**
# (measured at commit c398dd9, former notebook 16). The chosen bound (search seed 1's) takes
# the free run from 14 to 20 of 30 seeds (3 of 5 on seeds 0-4, 5 of 5 held-out) and keeps the
# flip (30 of 30), but the free run is short of 4 of 5 on seeds 0-4 (a rate of 0.67), and
# after the push its gait comes back in 3 of 5 seeds (0-4) at the point (3 s into the
# free run) and in at least 4 of 5 at 5 of 8 points of its cycle only: at 0.25-0.5 the robot
# falls, as its target, played open loop, falls there too. The second search's bound meets
# the disturbance criteria (the flip 5 of 5 and 5 of 5, the push 4 of 5 and 5 of 5,
# the push back at 7 of 8 points of its cycle in both sets) but not the free run (2 of 5 on
# seeds 0-4, 18 of 30 in all). With the hips as sensors the bound met its criteria (study 09,
# a stated deviation); with the knees the push walk met them (study 10). What is left for the
# bound with the knees is a free run that holds its phase over 30 s: every miss of both
# bounds is the one-lag NRMSE alone, on a readout a few tenths of a percent to 1.2 % off the
# target's frequency. Sections 5-8 take that up.

# %%
knee_bound = {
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
    "beside_closed_learning": io.records(beside),
    "total_wall_s": time.perf_counter() - t_start,
}

# %% [markdown]
# ## 5 · Where the phase goes: long free runs from two starts
#
# The bounds of section 3 miss issue #5's free run on one criterion only: the one-lag NRMSE
# (readout against target over the 30 s free run, aligned by one lag) is above 0.35 in 10-12
# of 30 seeds, while the windowed NRMSE (a lag per 3 cycles) is 0.12-0.21 and the frequency
# within 1.2 %. A controller running free has no clock, so its phase against the target's can
# only wander, and the one-lag NRMSE measures that wander (study 09: a copy perfect in
# waveform with the readout's timing scores within 0.12 of the readout). Here the chosen
# bound, the second search's (`heavy`) and notebook 02's bound (`original`, study 10's bound:
# the same learning), each learned on the check seeds 100-104 in one batch, replayed from
# home: `warmup_s` of the taught target with F = 0, then `long_s` free. The second start warms
# up `second_warmup_s` instead, so the same controller's free run begins 0.52 s (0.75 of a
# cycle) later, under other noise. If a seed's phase drift were its own (a fixed frequency
# error of the learned loop), both starts would drift alike.

# %%
t_phase = time.perf_counter()
HEAVY_NAME = search_choice["heavy"]
HEAVY_GAIT = str(candidates[HEAVY_NAME][1])  # the second search's bound, as its file
# the bounds of the long free runs (a smoke run: the second search's alone)
PHASE_BOUNDS = ({"heavy": HEAVY_GAIT} if smoke else
                {"chosen": GAIT, "heavy": HEAVY_GAIT, "original": start_gait})


def phase_experiment(gait, cond=LEARNING.condition, closed_s=LEARNING.closed_learn_s):
    """Section 2's learning of ``gait`` on the loop of ``cond``."""
    return LEARNING.experiment(gait, closed_learn_s=closed_s, condition=cond)


LEARNED = {name: (phase_experiment(g), (LEARNING.warmup_s, second_warmup_s))
           for name, g in PHASE_BOUNDS.items()}
LEARNED["hip"] = (phase_experiment(hip_gait, LEARNING.condition + "+hip", 0.0),
                  (LEARNING.warmup_s,))
cycles, phase_results = {}, {}  # name -> its cycles (free and driven), its learning run
for name, (exp, warmups) in tqdm(LEARNED.items(), desc="bounds"):
    r = phase_results[name] = learn_check(exp)
    free_cycles = phase_wander.cached_cycles(r, long_s, warmups)
    driven = phase_wander.cached_cycles(r, driven_s, (LEARNING.warmup_s,), driven=True)
    cycles[name] = pd.concat([free_cycles, driven[driven["run"] == "driven"]],
                             ignore_index=True)

RUN_KEYS = ["seed", "warmup_s", "run"]


def knee_steps(c):
    """Per run of ``c``: the SD of the knees' phase step from cycle to cycle."""
    return (c.groupby(RUN_KEYS, dropna=False, sort=False)["knee_deg"]
            .apply(lambda x: float(np.std(np.diff(x)))).rename("knee_step_sd_deg").reset_index())


summaries = pd.concat([phase_wander.summary(c, spans).merge(knee_steps(c), on=RUN_KEYS)
                       .assign(bound=k) for k, c in cycles.items()], ignore_index=True)
starts = summaries[(summaries["run"] == "free") & summaries["bound"].isin(list(PHASE_BOUNDS))]
slopes = []
for (b, s, w), c in pd.concat([c.assign(bound=k) for k, c in cycles.items()]).query(
        "run == 'free'").groupby(["bound", "seed", "warmup_s"]):
    fit = np.polyfit(c["time_s"], c["readout_deg"], 1)[0]
    slopes.append({"bound": b, "seed": s, "warmup_s": w,
                   "drift_pct": 100 * fit / 360 / c["freq_hz"].iloc[0]})
drift = pd.DataFrame(slopes).pivot_table(index=["bound", "seed"], columns="warmup_s",
                                         values="drift_pct")
drift.columns = [f"warmup {w:g} s" for w in drift.columns]
starts[["bound", "seed", "warmup_s", "step_sd_deg", *wander_cols, "upright_min"]].round(2)

# %%
two = drift.dropna()  # the bounds replayed from both starts
spread = pd.DataFrame({
    "between_seeds_sd_pct": two.mean(axis=1).groupby("bound").std(),
    "between_starts_sd_pct": (two.diff(axis=1).iloc[:, -1].abs() / np.sqrt(2)).pow(2)
    .groupby("bound").mean().pow(0.5)})
drift.round(3)

# %% [markdown]
# Per bound: the SD over seeds of each seed's drift (mean of its two starts), against the
# spread between the two starts of one controller (the RMS over seeds of their difference
# over √2, an SD's estimate).

# %%
spread.round(3)

# %%
fig, axes = plt.subplots(1, len(PHASE_BOUNDS), figsize=(5.5 * len(PHASE_BOUNDS), 3.6),
                         sharey=True, squeeze=False)
axes = axes[0]
for ax, name in zip(axes, PHASE_BOUNDS, strict=True):
    c = cycles[name][cycles[name]["run"] == "free"]
    for i, (s, cs) in enumerate(c.groupby("seed")):
        for w, cw in cs.groupby("warmup_s"):
            ax.plot(cw["time_s"], cw["readout_deg"] - cw["readout_deg"].iloc[0], color=f"C{i}",
                    ls="-" if w == LEARNING.warmup_s else "--", lw=1,
                    label=f"seed {s}" if w == LEARNING.warmup_s else None)
    ax.axhline(0, color="k", lw=0.5)
    ax.set(title=f"{name} bound: phase against the target", xlabel="free run (s)")
axes[0].set_ylabel("readout phase change (deg)")
axes[0].legend(fontsize=7, ncol=2, title_fontsize=7,
               title=f"solid: warm-up {LEARNING.warmup_s} s, dashed: {second_warmup_s} s")
plots.savefig(fig, FIG / "11_phase_paths.png", close=False)
plt.show()

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 17)**, the drifts fitted to the 90 s paths are
# a few tenths of a percent of the frequency: the chosen bound -0.26 to +0.99 %, the second
# search's -0.26 to +0.26 %, notebook 02's bound with the knees -0.12 to +0.61 %, with the
# hips -0.12 to +0.07 %. Part of it is a seed's own: the chosen bound's seeds differ by 0.41 %
# (SD) against 0.16 % between one controller's two starts (seed 100 runs fast from both, +0.99
# and +0.68 %), the original's by 0.30 % against 0.12 % (seeds 102 and 103 +0.4 to +0.6 % from
# both). For the second search's bound it is not: 0.13 % between seeds, 0.16 % between
# starts. Either way a controller's drift also moves by 0.12-0.16 % from one start to the
# next, which is what a wandering phase does. The phase moves by 5-9° a cycle
# (`step_sd_deg`), 16-40° over 10 cycles and 20-160° over 43 cycles (the 30 s test); for the
# second search's bound 20-53° over 43, where a random walk of its 5.3° steps gives 35°. A
# perfect copy 0.48 % off its frequency (about 74° over the test) already fails the one-lag
# NRMSE (study 09), so whether a seed passes is partly its own drift and partly a draw on how
# far its phase went in that run.

# %% [markdown]
# ## 6 · The loop's lags, cycle by cycle
#
# Per bound and seed (`phase_wander.loop_lags`), in the free run (`long_s` after `warmup_s`)
# and driven by the teacher (F = 0, `driven_s` from home): the SD over the cycles of the
# readout's phase step and of the knees' (under the teacher, the body's own irregularity: its
# command is a clock), of the body's lag (readout to knees), of the outer path's (readout to
# sensor values: the body and the sensor path) and of the network's (sensor values to the
# next cycle's readout); the cycles' forward-speed SD and its correlation with the next step.
# Beside section 5's bounds: the original bound with the hips as sensors (`hip`, study 09's
# learning). Under the teacher the readout's phase jitters without accumulating; running
# free, each cycle's step stays.

# %%
LAG_COLS = ["step_sd_deg", "knee_step_sd_deg", "body_lag_sd_deg", "outer_lag_sd_deg",
            "network_lag_sd_deg", "speed_sd_mps", "step_speed_corr"]
BARS = {"readout's step": "step_sd_deg", "knees' step": "knee_step_sd_deg",
        "body lag": "body_lag_sd_deg", "outer lag": "outer_lag_sd_deg",
        "network lag": "network_lag_sd_deg"}
lags = summaries[summaries["warmup_s"].isna() | (summaries["warmup_s"] == LEARNING.warmup_s)]
lag_table = lags.groupby(["bound", "run"], sort=False)[LAG_COLS].mean()
lag_table.round(3)

# %%
fig, ax = plt.subplots(figsize=(11, 3.8))
groups = list(lag_table.index)
width = 0.8 / len(groups)
for i, key in enumerate(groups):
    sub = lags[(lags["bound"] == key[0]) & (lags["run"] == key[1])]
    x = np.arange(len(BARS)) + (i - (len(groups) - 1) / 2) * width
    ax.bar(x, lag_table.loc[key, list(BARS.values())], width, label=f"{key[0]}, {key[1]}",
           color=f"C{list(LEARNED).index(key[0])}", alpha=1.0 if key[1] == "free" else 0.45)
    for j, col in enumerate(BARS.values()):
        ax.plot(np.full(len(sub), x[j]), sub[col], "k.", ms=2)
ax.set_xticks(np.arange(len(BARS)), list(BARS))
ax.set(ylabel="SD over cycles (deg)",
       title=f"the loop's lags cycle by cycle (seeds {', '.join(map(str, check_seeds))})")
ax.legend(fontsize=7, ncol=3)
plots.savefig(fig, FIG / "11_loop_lags.png", close=False)
plt.show()

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 17)** (means over seeds 100-104). Notebook
# 02's bound, the same gait and body read from the knees or from the hips (each learned as its
# study learns it: the knees with 20 s at F = 1 after the ramp, study 10's; the hips without,
# study 09's; so the readouts differ in their learning too): under the teacher its knees step
# by 2.6° a cycle (the body's own irregularity, the same in both, as the body follows the same
# clock), and a readout of the knees jitters by 5.1° a cycle, one of the hips by 1.3°. Running
# free the knee-read readout steps by 7.4° a cycle, the hip-read one by 1.8°: the loop through
# the hips reads back its own command (its outer lag spreads by 1.6°), the loop through the
# knees reads the body and passes on about twice the knees' own irregularity. The searched
# bounds have more regular bodies (knees 1.9-2.0° under the teacher) and read jitters of
# 3.6-4.3°; running free they step by 5.2-6.6°, and every lag of the loop spreads more than
# under the teacher (the body's 4.6-5.0° against 3.0-3.3°, the network's 4.9-5.3° against
# 2.8-3.2°). The second search's steps go with the speed (a cycle run faster is followed by a
# step back, correlation -0.49; the chosen bound's -0.19, the original's -0.31, with the hips
# -0.02; at most 0.16 under the teacher), so part of what moves its phase is the body's slow
# change of speed. So the wander enters where the reservoir reads the knees, and running free
# those steps are not undone. Nine levers of the learning (the loop's low-pass cut-offs, the
# teacher's noise, the sensor DC at x2, the RLS regulariser) did not steady it (FINDINGS.md, a
# dead end); what is left to try at small steps is how strongly the knees are read.

# %%
bound_phase = {
    "smoke": smoke, "check_seeds": check_seeds,
    **LEARNING.described(second_warmup=second_warmup_s, long=long_s, driven=driven_s),
    "spans_cycles": spans, "bounds": {k: io.shown(v) if v.endswith(".json") else v
                                      for k, v in PHASE_BOUNDS.items()},
    "hip_gait": hip_gait,
    "starts": io.records(starts), "drift_pct": io.records(drift.reset_index()),
    "drift_spread_pct": io.records(spread.reset_index()),
    "lags": io.records(lag_table.reset_index()), "lags_per_seed": io.records(lags),
    "total_wall_s": time.perf_counter() - t_phase,
}

# %% [markdown]
# ## 7 · A stronger read of the knees: the sensor DC on check seeds 100-104
#
# The sensor DC per unit sets how strongly the knees' processed angles drive the sensor
# populations (400 pA per unit in the tuned preset, a stated deviation from SPEC §3's 40 pA;
# x2 broke the gait). The second search's bound, which meets issue #5's disturbance criteria
# (section 4), learned as in section 2, its sensor DC times each of `dc_factors`; each
# factor's controllers replayed from home: the free run as stated (frequency within 5 %,
# one-lag NRMSE at most 0.35, distance along x at least 60 % of the taught target's open loop,
# phases within 30°), and `long_s` free after `warmup_s` for the wander (section 5's measure).
#
# **The rule**, set before the sweep ran: among the factors whose free runs keep the frequency
# within `max_freq_err` in every check seed (the gait not broken), the one with the smallest
# wander over `choose_span` cycles (RMS over the check seeds). Ten cycles and not the pass
# count: five seeds' pass counts are a draw on how far the phase went (section 5; the levers
# passed 2-4 of 5 with no relation to their wander, FINDINGS.md), and ten cycles' wander is
# measured on many stretches of each run.

# %%
t_dc = time.perf_counter()
HEAVY_FREQ_HZ = gaits.load_gait(HEAVY_GAIT).params.frequency_hz
DC_PUSH_TESTS = LEARNING.push_tests(PUSH, HEAVY_FREQ_HZ)
DC_FREE_COLS = ["dc_factor", *FREE_COLS[1:]]
DC_FLIP_COLS = ["dc_factor", *FLIP_COLS[1:-1]]


def dc_experiment(factor):
    """Section 2's learning of the second search's bound, its sensor DC times ``factor``."""
    return LEARNING.experiment(HEAVY_GAIT, lever=DC_LEVERS[factor])  # x1: the preset's DC


sweep_rows, sweep_seeds = [], []
for f in tqdm(dc_factors, desc="sensor DC"):
    r = learn_check(dc_experiment(f))
    d = experiments.with_passes(LEARNING.replays(r, [FREE]).query("test == 'free_run'"))
    w = phase_wander.summary(phase_wander.cached_cycles(
        r, long_s, (LEARNING.warmup_s,)), spans)
    sweep_seeds.append(w.merge(d[["seed", "passes", "freq_err_rel", "nrmse", "nrmse_windowed"]],
                               on="seed").assign(dc_factor=f))
    sweep_rows.append({
        "dc_factor": f, "sensor_dc_pA_per_unit": r.experiment.loop.reservoir.sensor_dc_pA_per_unit,
        "passes": int(d["passes"].sum()), "of": len(d),
        "freq_err_max": float(d["freq_err_rel"].max()), "nrmse_max": float(d["nrmse"].max()),
        "nrmse_windowed_max": float(d["nrmse_windowed"].max()),
        **{f"{c}_rms": float(np.sqrt((w[c] ** 2).mean())) for c in ["step_sd_deg", *wander_cols]},
    })
sweep = pd.DataFrame(sweep_rows).set_index("dc_factor").sort_index()
sweep_seeds = pd.concat(sweep_seeds, ignore_index=True)
sweep.round(3)

# %%
RULE_COL = f"wander_{choose_span}_deg_rms"
kept = sweep[sweep["freq_err_max"] <= max_freq_err]
if kept.empty:
    raise RuntimeError(f"no factor of {dc_factors} keeps the frequency within "
                       f"{max_freq_err:.0%} in every check seed; nothing to choose")
dc_chosen = float(kept[RULE_COL].idxmin())
print(f"kept (frequency within {max_freq_err:.0%} in every check seed): {list(kept.index)}; "
      f"chosen: x{dc_chosen:g} (wander over {choose_span} cycles "
      f"{kept.loc[dc_chosen, RULE_COL]:.1f}° RMS, the preset's {sweep.loc[1.0, RULE_COL]:.1f}°)")

# %%
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
x = np.asarray(sweep.index)
dc_label = f"sensor DC (times the preset's {sweep.loc[1.0, 'sensor_dc_pA_per_unit']:g} pA per unit)"
for ax, col in zip(axes[:2], ["step_sd_deg", f"wander_{choose_span}_deg"], strict=True):
    for _, d in sweep_seeds.groupby("seed"):
        ax.plot(d["dc_factor"], d[col], ".", ms=4, color="0.6")
    ax.plot(x, sweep[col + "_rms"], "o-", color="C0", label="RMS over seeds")
    ax.axvline(dc_chosen, color="C3", ls="--", lw=0.8, label=f"chosen x{dc_chosen:g}")
    ax.set(xlabel=dc_label, yscale="log")
axes[0].set(ylabel="phase step per cycle, SD (deg)", title="the readout's step")
axes[1].set(ylabel=f"wander over {choose_span} cycles (deg)", title="the rule's measure")
axes[0].legend(fontsize=7)
axes[2].bar(x, sweep["passes"], width=0.04, color="C1")
axes[2].set(xlabel=dc_label, ylabel=f"free runs passing (of {len(check_seeds)})",
            title="free run as stated", ylim=(0, len(check_seeds)))
fig.suptitle(f"The second search's bound learned with the knees, check seeds {check_seeds[0]}-"
             f"{check_seeds[-1]}: the sensor DC", fontsize=9)
plots.savefig(fig, FIG / "11_dc_sweep.png", close=False)
plt.show()

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 18)** every factor keeps the gait (frequency
# within 0.7 % in every check seed; x2 ran 7 % off). The readout's phase step falls from 5.3°
# a cycle at the preset's DC to 3.4-3.6° at x1.15-1.25 and rises again beyond (4.9° at x1.3,
# 6.4° at x1.35, 10.7° at x1.5); below (x0.7) it is 4.6°. The wander over 10 cycles follows:
# 20.7° at x1, 12.1° at x1.2 (7.2-16.1° per seed), 36° at x1.5. The windowed NRMSE (a lag per
# 3 cycles: the waveform) falls with it, from at most 0.18 to 0.08, so a stronger read of the
# knees makes the readout a closer copy of its target as well as a steadier clock. The free
# runs passing as stated go 2, 3, 4, 4, 5, 5, 4, 5, 2 of 5 from x0.7 to x1.5: here they follow
# the wander roughly, but not point by point (x1.35 passes 5 of 5 with a larger wander than
# x1.1's 4 of 5). The rule keeps every factor and chooses x1.2 (480 pA per unit): a wander
# over 10 cycles of 12.1° RMS against the preset's 20.7°, the next smallest x1.25's 13.2°.

# %% [markdown]
# ## 8 · The chosen sensor DC on the verdict seeds, beside the preset's
#
# Learned on seeds 0-4, the held-out seeds and seeds 200-219 (in batches, as section 3),
# each controller replayed from home as section 3 replays. The preset's DC (x1) is section
# 3's learning and replays of this bound, read from their cache entries.

# %%
dc_sets = seed_sets(DC_PUSH_TESTS)
FACTORS = sorted({1.0, dc_chosen})
# (factor, seed set) -> its learning runs
dc_runs = {(f, set_name): LEARNING.learn(dc_experiment(f), set_seeds)
           for f in FACTORS
           for set_name, (set_seeds, _) in tqdm(dc_sets.items(), desc=f"x{f:g}: seed sets")}
dc_replayed = pd.concat([LEARNING.replays(r, dc_sets[set_name][1]).assign(
    dc_factor=f, seed_set=set_name) for (f, set_name), rs in dc_runs.items() for r in rs],
    ignore_index=True)
dc_free = experiments.with_passes(dc_replayed[dc_replayed["test"] == "free_run"])
dc_flips = dc_replayed[dc_replayed["test"] == "flip"]
dc_flips = dc_flips.assign(recovered_5_cycles=dc_flips["recovered_5_cycles"].eq(True))
dc_free[DC_FREE_COLS].round(3)

# %%
# over every seed set; a missing reading counts as a miss
dc_rates = replay_verdict.overall_rates(dc_free, dc_flips, "dc_factor")
dc_rates.round(3)

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 18)**, at x1.2 the free run passes as stated
# in 5 of 5 seeds (0-4), 5 of 5 held-out and 17 of 20 on seeds 200-219: 27 of 30 (rate 0.90,
# 95 % interval 0.74-0.97; at that rate five seeds have 4 passing with probability 0.92),
# where the preset's DC passes 2, 5 and 11 (18 of 30, 0.60, 0.42-0.75). The three misses
# (seeds 200, 211, 213) are the one-lag NRMSE alone (0.37-0.43), their readouts within 0.6 %
# of the target's frequency. Every free run holds the frequency within 0.6 % (the preset's:
# 1.2 %), its waveform closer (windowed NRMSE at most 0.11 against 0.21), its phases within
# 1.2° (3.7°), distance along x 0.82-0.95 of its target's open loop, upright throughout. The
# flip: the gait back within 5 cycles in 30 of 30 seeds, after at most 0.75 cycles (the
# preset's DC 29 of 30, seed 203 after 6).
#
# Notebook 05's push (20 N sideways for 0.2 s, 3 s into the free run) on seeds 0-4 and the
# held-out seeds, and the pushes around the cycle.

# %%
dc_literal = pd.concat([LEARNING.replays(r, [FREE, PUSH_AT_3S]).assign(
    dc_factor=f, seed_set=set_name)
    for f in FACTORS for set_name in list(dc_sets)[:2] for r in dc_runs[(f, set_name)]],
    ignore_index=True)
dc_literal = dc_literal[dc_literal["test"] == PUSH_AT_3S.name]
literal_counts = dc_literal.groupby(["dc_factor", "seed_set"], sort=False)[
    "recovered_5_cycles"].apply(lambda s: f"{int(s.eq(True).sum())} of {len(s)}")
dc_around = replay_verdict.around_the_cycle(dc_replayed, by=["dc_factor", "seed_set"])
dc_cut = experiments.with_passes(dc_replayed[dc_replayed["test"] == "sensors_cut"])
DC_LITERAL_PHASE = (LEARNING.warmup_s + PUSH["start_s"]) * HEAVY_FREQ_HZ % 1.0
print(f"notebook 05's push ({LEARNING.warmup_s + PUSH['start_s']:g} s from home, at "
      f"{DC_LITERAL_PHASE:.3f} of the target's cycle): gait back within 5 cycles in",
      literal_counts.to_dict())
fig, axes = plt.subplots(1, 3, figsize=(14, 3.6), constrained_layout=True)
for ax, set_name in zip(axes[:2], list(dc_sets)[:2], strict=True):
    for i, f in enumerate(FACTORS):
        d = dc_around[(dc_around["dc_factor"] == f) & (dc_around["seed_set"] == set_name)]
        ax.plot(d["phase"], d["recovered_5_cycles"] / d["n"], "o-", color=f"C{i}",
                label=f"sensor DC x{f:g}")
    ax.axhline(0.8, color="k", ls=":", lw=0.8)
    ax.axvline(DC_LITERAL_PHASE, color="0.5", ls="--", lw=0.8, label="notebook 05's push")
    ax.set(title=f"{set_name}: pushed", xlabel="phase of the target's cycle at the push",
           ylim=(-0.05, 1.05))
axes[0].set_ylabel("share of seeds: gait back\nwithin 5 cycles of the push")
axes[0].legend(fontsize=7)
r_free = dc_rates[dc_rates["reading"] == "free run passes as stated"]
axes[2].errorbar(np.arange(len(r_free)), r_free["rate"],
                 yerr=[r_free["rate"] - r_free["ci_low"], r_free["ci_high"] - r_free["rate"]],
                 fmt="o", capsize=4)
axes[2].axhline(0.8, color="k", ls=":", lw=0.8, label="4 of 5")
axes[2].set_xticks(np.arange(len(r_free)), [f"x{f:g}" for f in r_free["dc_factor"]])
axes[2].set(title=f"free run as stated, all {len(dc_free) // len(FACTORS)} seeds (95 % interval)",
            ylabel="share of seeds passing", ylim=(0, 1.05), xlim=(-0.5, len(r_free) - 0.5))
axes[2].legend(fontsize=7)
fig.suptitle("The second search's bound learned with the knees, replayed from home: the "
             "preset's sensor DC and the chosen one", fontsize=9)
plots.savefig(fig, FIG / "11_verdict.png", close=False)
plt.show()

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 18)** notebook 05's push lands at 0.08 of the
# bound's cycle. At x1.2 the gait is back within 5 cycles in 3 of 5 seeds (0-4) and 5 of 5
# held-out; seeds 1 and 3 end on their sides (uprightness 0.07 at the end), where at the
# preset's DC 4 of 5 came back (seed 2 fell). Around the cycle the gait is back in at least 4
# of 5 seeds at 7 of 8 points in both sets (37 of 40 pushes back in each, as at the preset's
# DC); the point missed is 0.0 in both sets (3 of 5 back, 2 of 5 upright), the preset's DC
# missing 0.0 on seeds 0-4 (3 of 5; 4 of 5 held-out) and 0.625 held-out. So the x1.2
# controllers hold a push at the start of the cycle worst, and the push lands next to
# it; the stronger read did not help there. Study 12 finds why: about the start of the cycle
# the bound's own target, played open loop, falls after the push in most cycles, and after
# notebook 05's push itself; over 30 seeds the x1.2 controllers come back from that push in
# 27. Sensors cut: no gait survives at either DC (at x1.2 three of five readouts diverge, the
# other two run 26 % and 47 % off in frequency).
#
# Issue #5's criteria per factor and seed set (`replay_verdict.criteria`, as section 4);
# beside them, section 4's verdict of this bound (the x1 rows should equal it).

# %%
dc_verdict = replay_verdict.criteria(dc_replayed, by=["dc_factor", "seed_set"])
dc_verdict

# %%
verdict.loc[HEAVY_NAME]

# %% [markdown]
# The free runs of each seed at both DCs (a seed draws the same reservoir and noise at
# either), and two exact tests of the difference: the seeds that pass at one DC only
# (McNemar's, a binomial test of the discordant seeds) and the two counts as independent
# (Fisher's).

# %%
paired = dc_free.pivot_table(index="seed", columns="dc_factor", values="passes",
                             aggfunc="first").astype(bool)
if len(FACTORS) == 2:
    only_chosen = int((paired[dc_chosen] & ~paired[1.0]).sum())
    only_preset = int((paired[1.0] & ~paired[dc_chosen]).sum())
    free_run_tests = {
        "seeds": len(paired), "pass_only_chosen": only_chosen, "pass_only_preset": only_preset,
        "mcnemar_exact_p": (scipy.stats.binomtest(only_chosen, only_chosen + only_preset).pvalue
                            if only_chosen + only_preset else 1.0),
        "fisher_exact_p": float(scipy.stats.fisher_exact(
            [[int(paired[dc_chosen].sum()), int((~paired[dc_chosen]).sum())],
             [int(paired[1.0].sum()), int((~paired[1.0]).sum())]]).pvalue)}
else:  # the rule kept the preset's DC: nothing to compare
    free_run_tests = {"seeds": len(paired)}
pd.crosstab(paired[1.0], paired[dc_chosen], rownames=["passes at x1"],
            colnames=[f"passes at x{dc_chosen:g}"]), free_run_tests

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 18)** the x1 rows are section 4's verdict of
# this bound, count for count. Of the 30 seeds 16 pass at both DCs, 11 at x1.2 only, 2 at x1
# only and 1 at neither: McNemar's exact p 0.022, Fisher's 0.015. So a 20 % stronger sensor
# DC, chosen on check seeds by the rule above, takes the bound with the knees from 18 to 27 of
# 30 free runs passing as stated (2 to 5 of 5 on seeds 0-4, the seeds) and keeps the
# flip (30 of 30) and the pushes around the cycle (7 of 8 points in both sets). **It meets
# issue #5's free-run criterion (5 of 5, 5 of 5, 17 of 20) and the flip, and the pushes but
# one: after notebook 05's own push, 3 s into the free run at 0.08 of the cycle, the gait
# comes back in 3 of 5 seeds (0-4) and 5 of 5 held-out (8 of 10)**, where the preset's DC came
# back in 4 of 5 and 5 of 5. Its deviations from the paper: the band-limited target and loop
# filters (study 09), learning at F = 1 after the ramp (study 10), the searched bound
# (sections 1-2) and the sensor DC, now 480 pA per unit (the tuned preset's 400, itself 10
# times SPEC §3's 0.04 nA).

# %%
sensor_dc = {
    "smoke": smoke, "gait": io.shown(HEAVY_GAIT), "check_seeds": check_seeds, "seeds": seeds,
    "held_out_seeds": held_out_seeds, "rate_seeds": rate_seeds,
    **LEARNING.described(long=long_s),
    "spans_cycles": spans,
    "rule": {"span_cycles": choose_span, "max_freq_err": max_freq_err,
             "kept": list(kept.index), "chosen": dc_chosen},
    "sweep": io.records(sweep.reset_index()), "sweep_per_seed": io.records(sweep_seeds),
    "free_run": {"per_seed": io.records(dc_free[DC_FREE_COLS])},
    "flip": {"per_seed": io.records(dc_flips[DC_FLIP_COLS])},
    "rates": io.records(dc_rates),
    "pushes": {"around_the_cycle": io.records(dc_around),
               "push_starts_s": [t.disturbances[0]["start_s"] for t in DC_PUSH_TESTS],
               "at_3s": {"phase": DC_LITERAL_PHASE,
                         "per_seed": io.records(dc_literal[DC_FLIP_COLS])}},
    "sensors_cut": io.records(dc_cut[["dc_factor", "seed", "status", "passes", "freq_err_rel",
                                      "nrmse", "distance_ratio"]]),
    "verdict": io.records(dc_verdict.reset_index()), "free_run_tests": free_run_tests,
    "total_wall_s": time.perf_counter() - t_dc,
}
# the tidy table: one row per condition, seed and test of the replays each verdict counts
# (pandas: io.read_tidy("11_knee_bound"))
io.write_tidy(RES / "11_knee_bound.csv", replay_verdict.tidy({
    "check seeds": (check, ["candidate"]), "preset DC": (replayed, ["bound", "seed_set"]),
    "sensor DC": (dc_replayed, ["dc_factor", "seed_set"])}))
io.write_json(RES / "11_knee_bound.json", {"knee_bound": knee_bound, "bound_phase": bound_phase,
                                           "sensor_dc": sensor_dc})

# %% [markdown]
# ## Verdict
#
# Measured at commit c398dd9 (former notebooks 16-18); the smoke run's numbers are the code
# path's, not these.
#
# | claim | setup | result | deviation | figure |
# |---|---|---|---|---|
# | A push-aware search with a knee-read term finds bounds whose knees read better | study 10's push fitness, knee read 100 m per unit over 0.03; 3 search seeds, 20 generations of 25 | knee read 0.103 -> 0.042-0.055; a second search (falls 50 m, 8 pushes) 0.038 | searched bound (not the paper's) | `11_search.png` |
# | The chosen bound (`bounding-knee.json`) runs free as stated with the knees | the rule on check seeds 100-104; seeds 0-4, 10-14, 200-219 replayed from home | free run 3/5, 5/5, 12/20 (20 of 30; study 10's bound 14); flip 30/30; push back at 5 of 8 points (falls at 0.25-0.5, as its target open loop) | 20 s at F = 1; target low-passed at 2 Hz | `11_check.png`, `11_pushes.png` |
# | The second search's bound meets the disturbance criteria, not the free run | the same replays | free run 2/5, 5/5, 11/20 (18 of 30); flip 29/30; the push 4/5, 5/5; push back at 7 of 8 points in both sets | as above | `11_pushes.png` |
# | Every free-run miss is the phase wander | long free runs (90 s) from two starts, check seeds | drift -0.26 to +0.99 %, 0.12-0.16 % between one controller's starts; steps 5-9° a cycle | none | `11_phase_paths.png` |
# | The wander enters where the reservoir reads the knees | lags cycle by cycle, free and under the teacher; the same gait read at the hips | knee-read readout jitters 5.1° a cycle under the teacher, hip-read 1.3°; free 7.4° against 1.8° | hips: a stated deviation | `11_loop_lags.png` |
# | A 20 % stronger sensor DC steadies the phase | DC x0.7-1.5 on check seeds; the rule: least wander over 10 cycles, frequency kept | x1.2 chosen: step 5.3° -> 3.4°, wander over 10 cycles 20.7° -> 12.1° | sensor DC 480 pA per unit (SPEC §3: 40) | `11_dc_sweep.png` |
# | At x1.2 the bound with the knees runs free as stated | seeds 0-4, 10-14, 200-219 replayed from home | free run 5/5, 5/5, 17/20 (27 of 30; x1 18; McNemar p 0.022); flip 30/30; push back at 7 of 8 points | as above | `11_verdict.png` |
# | ... and stands through notebook 05's push | 20 N sideways for 0.2 s, 3 s into the free run | back in 3 of 5 (0-4) and 5 of 5 held-out: short of 4 of 5 (study 12) | as above | `11_verdict.png` |

# %%
dc_verdict
