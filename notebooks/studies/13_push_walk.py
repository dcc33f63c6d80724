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
# # 13 · A walk that takes the push anywhere in its cycle (beyond the paper)
#
# Issue #5 asks that after a push the gait be back within 5 cycles, in 4 of 5 seeds; it does
# not say where in the cycle the push comes. Notebook 12 pushed the learned controllers,
# replayed from home, at 8 points of their cycle (20 N sideways for 0.2 s, as notebook 05):
# the refined walk's gait comes back where its own target, played open loop, stays up, and
# most robots fall where it falls; and every walk our searches found (notebooks 02 and 09),
# its taught target played open loop, falls over one span of its cycle. So the push at any
# point of the cycle asks for a gait the body can walk through a push at any point. The
# paper's CMA-ES fitness is the distance walked. Here:
#
# 1. **A push-aware search** (`push_search.search_push_gait`): CMA-ES from the refined walk
#    (notebook 09), each individual played from home with the hip targets as taught (the
#    CPG low-passed at 2 Hz), pushed at `search_points` points of one cycle after 7 s (the
#    time since home of the replays' push), a rollout per point, and once more unpushed for
#    `search_straight_s` (30 s, as the free run). Its fitness: the mean over the pushes of
#    the distance along x until a fall, less `search_fall_penalty_m` per fall, plus
#    `search_straight_weight` times the unpushed rollout's distance along x less its drift
#    sideways (|y|), rescaled to the pushed rollouts' length, less the penalty if it falls,
#    less `search_knee_read_weight` metres per unit of the unpushed rollout's knee read above
#    `search_knee_read_floor` (`push_search.knee_read_nrmse`: how much of the taught hip
#    targets a ridge read of the knee angles' last 15 loop steps, through the sensors' 3 Hz
#    low-pass, carries; NRMSE on the rollout's last 10 s; 0.095 for the refined walk, whose
#    knee controllers pass). (`search_straight_noise_deg` plays the unpushed rollout under
#    hip-command noise instead; off here, see the sixth run below.)
#    The points move from generation to generation (one random offset each, fixed by the
#    population), so over a search they cover the cycle. Three search seeds.
# 2. **Checked in the loop**: each found walk and the refined walk, their taught targets
#    played open loop in the closed loop's body (F = 0, notebook 12's open-loop reference),
#    pushed at each of `check_points` points of the cycle; and under hip-command noise
#    (notebook 09's check). The rule: among the walks that go straight on (their taught
#    target, unpushed, played from home in the loop for 30 s as the learning run's open-loop
#    reference is: a path within `walk_max_heading_deg` of x, and along x at least
#    `walk_min_dx_share` of the refined walk's), the one up after the push at the most
#    points, then the fewest falls under noise, then the farthest along x. It is written to
#    `data/gaits/walking-push.json`; every candidate is kept in
#    `data/results/gait_candidates/`.
#
#    **How the fitness and the rule came to be.** Earlier full runs of this notebook
#    (December 22; the git history holds them, the third as commit 3ad172c) searched with
#    the pushes alone, in rollouts of 13.3 s from home (7.6 s to the pushes' cycle, the
#    cycle, 5 s to recover), too short to see a walk turn:
#    - with no straight-on condition the rule chose search seed 3, up after the push at all
#      24 points, whose target turns left, half round within about 15 s (-5.3 m along x in
#      30 s). Learned, it held every push (160 of 160 replays back in their gait within 5
#      cycles and upright, both sensors, 8 points, 20 seeds) and every flip (10 of 10), but
#      its target going backwards, no free run could pass on the distance along x;
#    - with the condition read over the pushed runs of the check (13 s), search seed 1 (up
#      at 15 of 24), which turns later (0.39 m along x in 30 s). Learned, its gait came
#      back within 5 cycles after 97 of 100 pushes where its target stays up and 55 of 60
#      where it falls; 1 of 5 free runs passed as stated in three of four seed sets;
#    - with the condition over 30 s unpushed (at least half the refined walk's 7.5 m along
#      x), search seed 2, the one straight walk (7.2 m), up after the push at 8 of 24 (the
#      refined walk 9). Learned with the knees, its free run passed as stated in 2 and 3 of 5
#      seeds and its gait came back in at least 8 of 10 seeds at 5 of 8 push points; with the
#      hips, 6 of 10 free runs fell over;
#    - a fourth set of searches put the 30 s unpushed rollout in the fitness, its distance
#      along x alone: they found walks that curve off x (body only, over 30 s: seeds 2 and 3
#      3.6 and 4.6 m along x, 4.9 and 5.5 m sideways) or go straight slowly (seed 1, 2.7 m);
#      not checked further. So the drift sideways is now taken off, and the rule asks for a
#      heading within 30° of x (the refined walk's path is 20° off) and a quarter of the
#      refined walk's distance (lowered from a half after the fourth searches' walks all
#      went slower; the free run's distance criterion measures a walk against its own
#      target, so a slow straight walk is not out);
#    - a fifth set of searches took the drift off (the fitness above, without the noise),
#      with the rule as it is now (commit 5180a7f): search seed 3 was chosen, up after the
#      push at 20 of 24 points, 2.9 m along x in 30 s, its path 28° off x. Learned with the
#      hips it met every walking criterion of issue #5 (free run as stated in 4 of 5 seeds
#      in both seed sets, gait back after 80 of 80 pushes at 8 points, flip 5 of 5). With
#      the knees the pushes and the flip held (78 of 80, 4 of 5) but no free run passed:
#      the readouts 0.18-0.28 off their target (NRMSE, a lag per 3 cycles; the hips'
#      0.05-0.06), and the robots walked 1.6-2.0 times their target's path, off x (distance
#      ratio -0.93 to -0.30). That walk's target, played body only for 30 s under 3° of
#      command noise, turns 76° off x (median of 8 draws; the refined walk's 8°): an error
#      of a few degrees turns it. Learning it longer (a 300 s ramp), with 600 populations,
#      the monitors at 2 Hz or the sensors at 3 Hz did not mend the knees (scratch runs, 0
#      of 5 free runs as stated each);
#    - a sixth set played the unpushed rollout under 6° of command noise (two fixed draws,
#      `search_straight_noise_deg = 6`; 16-19 min a search). Seed 1's best (3.34) gamed the
#      draws: body only, as taught, it walks backwards (-1.3 m along x in 30 s), under the
#      draws forwards (5.9 m). In the loop the targets hold the push at 13, 21 and 11 of 24
#      points, their paths 45°, 52° and 2° off x, so the rule chose seed 3, the straightest
#      walk yet and steadier under noise (body only, 16° off x at 3°, median of 8 draws),
#      but up after the push at 11 of 24 (the refined walk 9). Learned with the knees, none
#      of 10 free runs passed (going on from learning: NRMSE 0.22-0.87 with a lag per 3
#      cycles, worse than the fifth run's walk); the run was stopped there and the fifth
#      run's fitness kept. With the knees the readout error, not the walk's heading alone,
#      is what is left;
#    - so the seventh set (this run) adds the knee read to the fifth run's
#      fitness: the fifth run's walk reads 0.186 (its knee controllers stay 0.2 off), the
#      refined walk 0.095, the written walk 0.07. Before it, one scratch search (seed 3, the
#      same weight and floor, a read one loop step less causal) found a walk read at 0.04,
#      up after the push at 22 of 24 points, 2.2 m along x in 30 s; learned with the knees
#      and replayed from home it passed the free run as stated in 4 of 5 seeds (0-4) and 3
#      of 5 held-out (windowed NRMSE 0.10-0.14), its gait back within 5 cycles in at least
#      4 of 5 seeds at 8 of 8 push points in both sets. This run is the one shown below.
# 3. **Learned closed loop and replayed from home**, as notebooks 11 and 12: notebook 10
#    section 11's learning (`tuned`, 300 populations, sensors low-passed at 2 Hz, monitors at
#    3 Hz, the 2 Hz target taught, 40 s open loop + 120 s ramp), with the sensors on the
#    knees (the paper) and on the hips, seeds 0-4 and held-out 10-14. Each controller
#    replayed (`experiments.run_controller`, through `replay.replay_tests`): the free run,
#    the flip and the sensors cut (seeds 0-4), and a push at each of `push_points` points of
#    its target's cycle (every seed), a replay per push.
# 4. **Issue #5's criteria** on those replays.
#
# The pushes' settings are those of one scratch search (from the refined walk, seed 1, 30
# generations) that found a walk up after the push at 18 of 24 points of notebook 12's open-loop
# check; a fall penalty of 3 m there gave a faster walk up at 10 of 24, and the raw CPG in
# the rollouts a walk up at 17 of 24 in them but 6 of 24 played as taught. The unpushed
# rollout's weight (1: it counts as much as the pushes' mean) was set once, not tuned. The
# knee read's floor is the refined walk's read and its weight (30 m per unit: the fifth
# run's walk loses 2.9 m) was set once, before the scratch search above; neither was changed
# after it. No setting was tuned on the learned runs of the walk chosen here.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
n_populations = 300
condition = "tuned+lp3+s2"   # notebook 10 section 11's filters (notebooks 11 and 12)
open_loop_s = 40.0
ramp_s = 120.0
test_s = 30.0
target_lowpass_hz = 2.0      # notebook 10's band-limited target
warmup_s = 4.0               # experiments.run_controller's default
search_seeds = [1, 2, 3]     # one search per CMA-ES seed; one walk is chosen
search_points = 6            # pushes per individual and generation
search_fall_penalty_m = 20.0
search_straight_s = 30.0     # an unpushed rollout this long in the fitness too (None: none)
search_straight_weight = 1.0
search_straight_noise_deg = None  # the unpushed rollout under hip-command noise of this RMS
search_straight_noise_draws = 2   # (deg, 3 Hz), once per draw; None: as taught (run 6 above)
search_noise_seed = 0
search_knee_read_weight = 30.0  # m off per unit of the knee read's NRMSE over the floor
search_knee_read_floor = 0.09   # (the refined walk's read: 0.095); 0.0 weight: no such term
search_generations = 30
search_popsize = 25
search_sigma0 = 0.1
recover_s = 5.0              # each pushed run goes on this long after the pushes' cycle
check_points = 24            # section 2: the taught targets pushed at this many points
check_sigmas_deg = [0.0, 4.0, 6.0, 8.0]  # notebook 09's command-noise check
check_draws = 16
check_noise_seed = 1
noise_check_s = 30.0         # each noisy play's length (notebook 09's)
noise_rank_sigma_deg = 6.0   # the rule's noise level (notebook 02's walk noise)
walk_max_heading_deg = 30.0  # the rule: a walk's 30 s path within this of x (refined: 20°)
walk_min_dx_share = 0.25     # and along x at least this share of the refined walk's
push_points = 8              # section 3: the replays pushed at this many points
gaits_dir = "data/gaits"
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, plots
from tigrillo_lib.infra import cache, io, paths
from tigrillo_lib.loop import ClosedLoop, LoopConfig
from tigrillo_lib.snn.reservoir import ReservoirConfig
from tigrillo_lib.studies import command_noise, push_search, replay, replay_verdict, search_runs

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
if smoke:
    n_seeds, n_populations, open_loop_s, ramp_s, test_s = 1, 30, 4.0, 8.0, 10.0
    held_out_seeds = held_out_seeds[:1]
    search_seeds, search_generations, search_popsize, search_points = search_seeds[:1], 1, 4, 2
    check_points, check_sigmas_deg, check_draws, push_points = 2, [0.0, 6.0], 2, 2
    recover_s, noise_check_s = 1.0, 5.0
    search_straight_s = None if search_straight_s is None else (
        max(test_s, push_search.KNEE_READ_MIN_S) if search_knee_read_weight else test_s)
for name, value in (("search_points", search_points), ("check_points", check_points),
                    ("push_points", push_points), ("check_draws", check_draws)):
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} = {value!r}; allowed: an integer >= 1")
if check_points % push_points:
    raise ValueError(f"check_points = {check_points} is not a multiple of push_points = "
                     f"{push_points}; allowed: a multiple, so the replays' points are checked")
if 0.0 not in check_sigmas_deg:
    raise ValueError(f"check_sigmas_deg = {check_sigmas_deg!r}; allowed: a list with 0.0 in it "
                     "(the unpushed distance without noise)")
if not 0.0 < walk_min_dx_share <= 1.0:
    raise ValueError(f"walk_min_dx_share = {walk_min_dx_share!r}; allowed: (0, 1]")
if not 0.0 < walk_max_heading_deg < 90.0:
    raise ValueError(f"walk_max_heading_deg = {walk_max_heading_deg!r}; allowed: (0, 90)")
if noise_rank_sigma_deg not in check_sigmas_deg:
    raise ValueError(f"noise_rank_sigma_deg = {noise_rank_sigma_deg!r}; allowed: one of "
                     f"check_sigmas_deg = {check_sigmas_deg}")
seeds = [seed + i for i in range(n_seeds)]
# the refined walk is read from gaits_dir; a smoke run writes its walk beside its results
GAITS_OUT = RES / "gaits" if smoke else paths.resolve(gaits_dir)
JOINTS = {"knee": condition, "hip": f"{condition}+hip"}  # the sensors' condition names
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
t_start = time.perf_counter()


# %% [markdown]
# ## 1 · The push-aware search, from three search seeds
#
# Each search is cached on its settings, the refined walk's fingerprint and
# `push_search.VERSION` (which holds the versions of what it runs); an interrupted one resumes from its checkpoint.

# %%
refined_path = paths.resolve(gaits_dir) / "walking-refined.json"
refined = gaits.load_gait(refined_path)
TRIALS = search_runs.push_trials(
    PUSH, after_s=warmup_s + PUSH["start_s"], points=search_points, recover_s=recover_s,
    fall_penalty_m=search_fall_penalty_m, target_lowpass_hz=target_lowpass_hz,
    straight_s=search_straight_s, straight_weight=search_straight_weight,
    straight_noise=None if search_straight_noise_deg is None else command_noise.CommandNoise(
        sigma_deg=search_straight_noise_deg, draws=search_straight_noise_draws,
        seed=search_noise_seed),
    knee_read_weight=search_knee_read_weight, knee_read_floor=search_knee_read_floor)
searches = {s: search_runs.cached_search(refined_path, TRIALS, generations=search_generations,
                                        popsize=search_popsize, sigma0=search_sigma0, seed=s)
            for s in search_seeds}
with push_search.PushedEvaluator(TRIALS, refined.params.frequency_hz, refined.body_variant,
                                 refined.cpg_config) as ev:
    # the refined walk scored the same way (at the points its own parameters fix)
    start_eval = {k: float(v[0]) for k, v in ev.evaluate([refined.params]).items()}
start_score = start_eval["fitness"]
STRAIGHT_COLS = {"pushed_fitness": "pushes' mean (m)", "straight_dx_m": "unpushed along x (m)",
                 "straight_dy_m": "unpushed sideways (m)", "straight_fell": "unpushed fell",
                 "straight_knee_read_nrmse": "unpushed knee read (NRMSE)"}
search_table = pd.DataFrame([{"search seed": s, "best fitness (m)": r.cma.best_fitness,
                              "its pushes fell": r.best_evaluation["fell"],
                              "its upright_min": r.best_evaluation["upright_min"],
                              **{c: r.best_evaluation[k] for k, c in STRAIGHT_COLS.items()
                                 if k in r.best_evaluation},
                              "wall_s": r.wall_s} for s, r in searches.items()])
search_table

# %%
fig, ax = plt.subplots(figsize=(6, 3.2), constrained_layout=True)
for s, r in searches.items():
    line, = ax.plot(r.log["generation"], r.log["best_so_far"], ".-", label=f"seed {s}: best so far")
    ax.plot(r.log["generation"], r.log["mean"], ":", color=line.get_color(), label=f"seed {s}: mean")
ax.axhline(start_score, color="k", ls="--", lw=0.8, label="refined walk")
ax.set_xlabel("generation")
ax.set_ylabel(f"fitness (m; a fall costs {search_fall_penalty_m:g} m)")
ax.set_title(f"push-aware search: {search_points} pushes of {TRIALS.force_N[1]:g} N per "
             "individual" + ("" if TRIALS.straight_s is None else
                             f" and {TRIALS.straight_s:g} s unpushed") + (
                 "" if TRIALS.straight_noise is None else
                 f" (under {TRIALS.straight_noise.sigma_deg:g}° of noise)") + ", the 2 Hz target",
             fontsize=8)
ax.legend(fontsize=6, ncol=2)
plots.savefig(fig, FIG / "13_search.png")

# %% [markdown]
# Each search raised its best fitness from where it started (the refined walk scores -8.5 m:
# its pushes' mean is -11.2 m, it falls after 4 of its 6 pushes; unpushed it goes 7.75 m
# along x in 30 s, its knees read at 0.095) to 2.0-3.0 m (12-13 min a search on 2 cores).
# Unpushed, in the search's rollouts, seeds 1, 2 and 3 go 4.6, 2.5 and 8.3 m along x in 30
# s and 1.7, 0.06 and 0.7 m sideways, their knees read at 0.091, 0.027 and 0.074 (all under
# the floor, 0.09, but seed 1's); at the best's own points seeds 1 and 3 fall after one of
# their six pushes, seed 2 after none. Seed 3's walk is faster than the refined walk.

# %% [markdown]
# ## 2 · Checked in the loop, and under command noise
#
# Each walk's taught target played open loop from home in `loop.ClosedLoop` (F = 0: the
# network does not act, so a small one keeps the runs short; the motors follow the target,
# without the teacher's noise) and pushed once at each of `check_points` points of its
# cycle, `k / check_points` after the start of its first cycle after 7 s, one run per point
# (`push_search.loop_push_sweep`): the least uprightness from the push on and whether it
# stays within 60° of upright, and its distance along x from 2 s to the run's end (about 13 s
# from home). Each target also played unpushed for `test_s` (30 s, the learning run's
# open-loop reference): its displacement along x and y after the first 2 s, and that path's
# angle off x (the rule's heading). Then each played
# open loop for 30 s under hip-command noise (`command_noise.fragility`, draws of notebook
# 09's check seed; the raw CPG, as there).

# %%
CAND_DIR = RES / "gait_candidates"
candidates = {}  # name -> (gait, path of its file)
for s, r in searches.items():
    name = f"walking-push-seed{s}"
    g = gaits.gait_from_search(r, name=name)
    g = dataclasses.replace(g, evaluation={
        **g.evaluation, "search_kind": "push", "searched_from": io.shown(refined_path),
        "push_trials": dataclasses.asdict(TRIALS)})
    candidates[name] = (g, gaits.save_gait(CAND_DIR / f"{name}.json", g))
walks = {"walking-refined": refined, **{n: g for n, (g, _) in candidates.items()}}
PLAY = LoopConfig(reservoir=ReservoirConfig(n_populations=8, neurons_per_population=10,
                                                 neurons_per_input=8))
CHECK_PHASES = np.arange(check_points) / check_points
sweep = pd.concat([push_search.loop_push_sweep(g, CHECK_PHASES, PLAY, TRIALS).assign(walk=n)
                   for n, g in tqdm(walks.items(), desc="loop check")], ignore_index=True)


def unpushed(g):
    """``g``'s taught target played open loop from home in the loop for ``test_s`` (as the
    learning run's open-loop reference): the torso's displacement along x and y after the
    first 2 s."""
    n = experiments.steps(test_s)
    ol = ClosedLoop(PLAY, [0])
    _, tr = ol.run(ol.reset(), experiments.gait_targets(g, n, lowpass_hz=target_lowpass_hz),
                   np.zeros(n), np.zeros(n, dtype=bool))
    fr = tr.frame[tr.frame["time_s"] >= experiments.TRANSIENT_S]
    dx = float(fr["torso_x_m"].iloc[-1] - fr["torso_x_m"].iloc[0])
    dy = float(fr["torso_y_m"].iloc[-1] - fr["torso_y_m"].iloc[0])
    return {"forward_m_taught": dx, "sideways_m_taught": dy,
            "heading_deg_taught": float(np.degrees(np.arctan2(abs(dy), dx)))}


straight = pd.DataFrame({n: unpushed(g) for n, g in walks.items()}).T
spans = {n: [[round(a, 3), round(b, 3)] for a, b in push_search.falling_spans(
    d["phase"], d["upright"])] for n, d in sweep.groupby("walk", sort=False)}
frag = pd.DataFrame(command_noise.fragility([g.params for g in walks.values()],
                                            check_sigmas_deg, draws=check_draws,
                                            seed=check_noise_seed,
                                            rollout=gaits.RolloutConfig(duration_s=noise_check_s)))
frag["walk"] = [list(walks)[i] for i in frag["gait_index"]]
check = pd.DataFrame([{"walk": n, "up_after_push": int(d["upright"].sum()),
                       "of": len(d), "falls_over": spans[n],
                       "lowest_upright_where_up": float(d.loc[d["upright"], "upright_min_after"]
                                                        .min()) if d["upright"].any() else None,
                       "dx_m_pushed_median": float(d["dx_m"].median())}
                      for n, d in sweep.groupby("walk", sort=False)]).set_index("walk")
noise_falls = frag.pivot(index="walk", columns="sigma_deg", values="fell_fraction")
check = check.join(noise_falls.rename(columns=lambda s: f"falls at {s:g}°"))
check = check.join(frag[frag["sigma_deg"] == 0.0].set_index("walk")["forward_m"].rename(
    "forward_m_raw_cpg")).join(straight)
cands = check.drop(index="walking-refined").reset_index()
min_dx = walk_min_dx_share * check.loc["walking-refined", "forward_m_taught"]
cands = cands[(cands["forward_m_taught"] >= min_dx)
              & (cands["heading_deg_taught"] <= walk_max_heading_deg)]
if cands.empty:
    raise RuntimeError(f"no candidate goes straight on: each one's taught target, unpushed, "
                       f"goes less than {min_dx:.2f} m along x in {test_s:g} s "
                       f"(walk_min_dx_share = {walk_min_dx_share} of the refined walk's) or "
                       f"its path is more than walk_max_heading_deg = {walk_max_heading_deg:g}° "
                       "off x; see the check table")
cands["noise_rank"] = cands[f"falls at {noise_rank_sigma_deg:g}°"]
chosen = cands.sort_values(["up_after_push", "noise_rank", "forward_m_taught"],
                           ascending=[False, True, False], kind="stable")["walk"].iloc[0]
chosen_gait = dataclasses.replace(candidates[chosen][0], name="walking-push", evaluation={
    **candidates[chosen][0].evaluation, "chosen_from": list(candidates),
    "loop_check": {"points": check_points, "up_after_push": int(check.loc[chosen, "up_after_push"]),
                   "falls_over": spans[chosen],
                   "forward_m_taught": float(check.loc[chosen, "forward_m_taught"])}})
push_path = gaits.save_gait(GAITS_OUT / "walking-push.json", chosen_gait)
print(f"chosen: {chosen}; wrote {io.shown(push_path)}")
check

# %%
params = pd.DataFrame({n: dataclasses.asdict(g.params) for n, g in walks.items()}).drop(["gait"])
params

# %%
fig, ax = plt.subplots(figsize=(7, 3.4), constrained_layout=True)
for n, d in sweep.groupby("walk", sort=False):
    ax.plot(d["phase"], d["upright_min_after"], "o-", ms=3,
            label=f"{n} (chosen)" if n == chosen else n, lw=2 if n == chosen else 1)
ax.axhline(experiments.UPRIGHT_MIN, color="k", ls=":", lw=0.8, label="60° from upright")
ax.set_xlabel("phase of the target's cycle at the push")
ax.set_ylabel("least uprightness after the push")
ax.set_title(f"each walk's taught target open loop, pushed {TRIALS.force_N[1]:g} N for "
             f"{TRIALS.duration_s:g} s at {check_points} points", fontsize=9)
ax.legend(fontsize=7)
plots.savefig(fig, FIG / "13_loop_check.png")

# %% [markdown]
# In the loop, pushed at 24 points of its cycle, the refined walk's target stays up at 9
# (it falls from 0.875 round to 0.458), search seed 1's at 22, seed 2's at 24 and seed 3's
# at 10. Played unpushed for 30 s they go 4.4, 2.3 and 8.2 m along x (the refined walk 7.5
# m), their paths 21°, 14° and 6° off x (the refined walk's 20°): all three go straight on.
# Under 6° of command noise (the raw CPG) seed 2 never falls (0 of 16 at every level, 8°
# included), seed 1 falls in 7 of 16, seed 3 in 12, the refined walk in 2. The rule writes
# seed 2: its target holds the push at every one of the 24 points, the first straight walk
# of our searches to (the first run's did, and turned round), and it is the steadiest under
# noise, but it is slow (2.3 m in 30 s, 31 % of the refined walk's; its raw CPG, without
# the 2 Hz low-pass, 0.8 m), and its front hips' amplitude is 26° (the refined walk's 61°).

# %% [markdown]
# ## 3 · Learned closed loop, replayed from home
#
# The chosen walk learned as in notebooks 11 and 12 on seeds 0-4 and held-out 10-14 (the
# learning run's own tests, going on from learning: the free run only). Each controller
# replayed from home: the free run, and one replay per push at each of `push_points` points
# of the target's cycle (the points of section 2's check, every
# `check_points / push_points`-th); on seeds 0-4 also the flip at 3 s and the sensors cut.
# Measured as notebook 12 measures its replays. Each seed set's replays are cached.

# %%
GAIT = str(push_path) if smoke else push_path.stem  # a name in data/gaits; a smoke run's path
F_HZ = chosen_gait.params.frequency_hz
REPLAY_PHASES = np.arange(push_points) / push_points
PUSH_TESTS = replay_verdict.push_tests(PUSH, F_HZ, push_points, after_s=TRIALS.after_s,
                                       warmup_s=warmup_s)
SETS = {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [
            replay.ReplayTest("free_run"), replay.ReplayTest("flip", (FLIP,)),
            replay.ReplayTest("sensors_cut", sensors_cut=True), *PUSH_TESTS]),
        "held-out": (held_out_seeds, [replay.ReplayTest("free_run"), *PUSH_TESTS])}


def experiment(joint):
    return experiments.notebook_experiment(GAIT, JOINTS[joint], n_populations=n_populations,
                                           open_loop_s=open_loop_s, ramp_s=ramp_s,
                                           test_s=test_s, target_lowpass_hz=target_lowpass_hz,
                                           disturbances=(), sensors_cut_test=False)


def replays(r, tests):
    """``replay.replay_tests`` of learning run ``r``, cached on the run and the tests."""
    if r.status.get("learning") != "ok":
        print(f"{r.experiment.gait}, seeds {list(r.seeds)}: learning "
              f"{r.status.get('learning')!r}, nothing to replay")
        return pd.DataFrame(columns=["gait", "seed", "test"])
    cfg = {"experiment": dataclasses.asdict(r.experiment), "seeds": [int(s) for s in r.seeds],
           "gait_file": experiments.gait_fingerprint(r.experiment.gait), "warmup_s": warmup_s,
           "tests": [dataclasses.asdict(t) for t in tests]}
    return cache.cached("push_walk_replay", cfg,
                        lambda: replay.replay_tests(r, tests, warmup_s=warmup_s),
                        version=cache.merged(replay.VERSION, experiments.VERSION))


learned, going_on, replayed = {}, [], []
for joint in tqdm(JOINTS, desc="sensors"):
    exp = experiment(joint)
    for set_name, (set_seeds, tests) in SETS.items():
        r = experiments.cached_train_and_test(exp, set_seeds, progress=False)
        learned[joint, set_name] = r
        going_on.append(r.metrics.assign(sensors=joint, seed_set=set_name))
        replayed.append(replays(r, tests).assign(sensors=joint, seed_set=set_name))
going_on = experiments.with_passes(pd.concat(going_on, ignore_index=True).query(
    "test == 'free_run'"))
replayed = pd.concat(replayed, ignore_index=True)
free = experiments.with_passes(replayed[replayed["test"] == "free_run"])
free[["sensors", "seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
      "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]].round(3)

# %% [markdown]
# After each push (by its point of the target's cycle), the flip, and with the sensors cut:
# cycles until the gait is back and whether the robot stays upright.

# %%
pushed = replayed[replayed["test"].str.startswith("push ")].copy()
# each push test's phase, as it was set (a check point: check_points is a multiple of
# push_points, so k / push_points is exactly one of CHECK_PHASES)
pushed["phase"] = pushed["test"].map({t.name: ph for t, ph in zip(PUSH_TESTS, REPLAY_PHASES,
                                                                  strict=True)})
pushed["upright"] = pushed["upright_min"] >= experiments.UPRIGHT_MIN
target_up = sweep[sweep["walk"] == chosen].set_index("phase")["upright"]
pushed["target_upright"] = target_up.loc[pushed["phase"]].to_numpy()
around = pushed.groupby(["sensors", "phase"], sort=False).agg(
    target_upright=("target_upright", "first"), n=("seed", "size"),
    recovered_5_cycles=("recovered_5_cycles", "sum"), upright=("upright", "sum"),
    recovered_upright=("recovered_upright", "sum")).reset_index()
others = replayed[replayed["test"].isin(["flip", "sensors_cut"])]
around

# %%
others[["sensors", "seed", "test", "status", "cycles_to_recover", "recovered_5_cycles",
        "recovered_upright", "freq_err_rel", "nrmse", "distance_ratio"]].round(3)

# %%
fig, axes = plt.subplots(1, len(JOINTS), figsize=(5 * len(JOINTS), 3.2), sharey=True,
                         constrained_layout=True, squeeze=False)
for ax, joint in zip(axes[0], JOINTS, strict=True):
    d = sweep[sweep["walk"] == chosen]
    for ph, up in zip(d["phase"], d["upright"], strict=True):
        if not up:
            ax.axvspan(ph - 0.5 / check_points, ph + 0.5 / check_points, color="0.88", lw=0)
    s = around[around["sensors"] == joint]
    if not s.empty:
        ax.plot(s["phase"], s["recovered_5_cycles"] / s["n"], "o--", label="gait back in 5 cycles")
        ax.plot(s["phase"], s["recovered_upright"] / s["n"], "o-", label="back and upright")
    ax.axhline(0.8, color="k", ls=":", lw=0.8)
    ax.set_xlim(-0.5 / check_points, 1 - 0.5 / check_points)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("phase of the target's cycle at the push")
    ax.set_title(f"walking-push, sensors on the {joint}s", fontsize=9)
axes[0][0].set_ylabel("share of seeds")
axes[0][0].legend(fontsize=7)
fig.suptitle("20 N push around the cycle, replayed from home; grey: the target open loop "
             "falls there; dotted: 8 of 10", fontsize=9)
plots.savefig(fig, FIG / "13_push_around.png")

# %% [markdown]
# The chosen walk (search seed 2) learned with the knees, replayed from home: the knee
# controllers now copy their target (windowed NRMSE 0.09-0.13 in all 10, the fifth run's
# walk 0.18-0.28), keep its phases (within 0.9°) and walk straight on (distance ratio along
# x 0.79-0.90, each above 0.6), but the free run passes as stated in only 1 of 5 seeds (0-4)
# and 2 of 5 held-out: the one-lag NRMSE is 0.14-0.59, above 0.35 in 7 of 10, where the
# readout runs 0.5-1.0 % off the target's frequency (inside the 5 % tolerance) and drifts
# in phase over the 30 s. With the hips this walk does worse: 2 of 5 and 1 of 5 (seed 0's
# readout diverges, seed 3 and held-out 12 fall; windowed NRMSE 0.11-1.42). Pushed with the
# knees, the gait is back within 5 cycles after 77 of 80 pushes and the robot upright too
# after 72 (at 0.125 of the cycle 7 of 10 back, 5 upright; at 0.25 10 back, 7 upright; 10 of
# 10 everywhere else); with the hips back after 60 of 80 (6-8 of 10 at each point) and
# upright after 51. Flipped, the gait is back and the robot upright in 3 of 5 with the knees
# and 5 of 5 with the hips. With the sensors cut no gait survives (one-lag NRMSE 2.3, or the
# readout diverges: 4 of 10).

# %% [markdown]
# ## 4 · Issue #5's criteria on the replays
#
# Per sensors and seed set: the seeds whose free run passes as stated (frequency within 5 %,
# one-lag NRMSE at most 0.35, distance along x at least 60 % of the taught target's open
# loop, phase relations within 30°); the flip (seeds 0-4): gait back within 5 cycles; the
# pushes: the points of the cycle where the gait is back in at least 80 % of the seeds
# (4 of 5), and where it is back with the robot upright too (`replay_verdict.criteria`).

# %%
verdict = replay_verdict.criteria(replayed, by=["sensors", "seed_set"])
verdict

# %% [markdown]
# **Issue #5's criteria are not met for this walk with either sensor.** With the knees (the
# issue's sensors) the push is held: the gait back within 5 cycles in at least 4 of 5 seeds
# at 8 of 8 points of the cycle on seeds 0-4 and 7 of 8 held-out (with the robot upright,
# 8 and 6), the knee controllers copy their target's waveform (windowed NRMSE at most 0.13)
# and walk straight on; but the free run passes as stated in 1 and 2 of 5, on the one-lag
# NRMSE alone (a frequency 0.5-1.0 % off drifts the phase over 30 s), and the flip in 3 of
# 5. Going on from learning (not replayed) the knee runs pass in 2 of 5 and 3 of 5. With the
# hips, which met the criteria on the fifth run's walk, this walk passes the free run in 2
# and 1 of 5 and holds the push in 4 of 5 seeds at 3 of 8 points (seeds 0-4). So the knee
# read in the search mended what it was meant to (the knee controllers' waveform and path),
# the walk it chose does worse with the hips, and the one-lag NRMSE's timing is what is left with the knees,
# as it is for the bound (notebooks 10-12). It took seven runs to reach this fitness and
# rule (the list above); none of their settings was tuned on learned runs of this walk.

# %%
out = {
    "smoke": smoke, "seeds": seeds, "held_out_seeds": held_out_seeds,
    "n_populations": n_populations, "conditions": JOINTS,
    "durations_s": {"open_loop": open_loop_s, "ramp": ramp_s, "test": test_s,
                    "warmup": warmup_s},
    "target_lowpass_hz": target_lowpass_hz,
    "search": {"trials": dataclasses.asdict(TRIALS), "generations": search_generations,
               "popsize": search_popsize, "sigma0": search_sigma0,
               "table": io.records(search_table),
               "refined_walk_score": start_score, "refined_walk_evaluation": start_eval,
               "best_params": {n: dataclasses.asdict(g.params) for n, (g, _) in
                               candidates.items()}},
    "loop_check": {"points": check_points, "phases_of": "the target's cycle",
                   "walk_min_dx_share": walk_min_dx_share, "walk_min_dx_m": min_dx,
                   "walk_max_heading_deg": walk_max_heading_deg,
                   "summary": io.records(check.reset_index()), "falls_over": spans,
                   "per_point": io.records(sweep), "fragility": io.records(frag)},
    "chosen": chosen, "gait_file": io.shown(push_path),
    "replays": {"per_seed": io.records(replayed), "around_the_cycle": io.records(around),
                "push_starts_s": [t.disturbances[0]["start_s"] for t in PUSH_TESTS]},
    "going_on_free_run": io.records(going_on[["sensors", "seed_set", "seed", "passes", "nrmse",
                                              "nrmse_windowed", "freq_err_rel",
                                              "distance_ratio"]]),
    "verdict": io.records(verdict.reset_index()),
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "13_push_walk.json", out)
verdict
