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
# # 10 · A walk and a learning that meet issue #5's disturbances with the knees (beyond the paper)
#
# **The question.** Issue #5 asks that a learned walk, its sensors on the knees (the paper's),
# come back into its gait within 5 cycles after a push, at any point of its cycle, and after
# the flip (3 s on its back, then set upright where it lies), in 4 of 5 seeds, and still run
# free as stated (notebook 05's criteria). What walk, and what learning, does that take?
#
# **The answer**, measured at commit c398dd9 (former notebooks 13-15), every controller
# replayed from home (`studies/09_free_run`'s protocol):
#
# - **The walk** (sections 1-3): every walk our searches had found falls after a push over
#   one span of its cycle, its taught target played open loop. A push-aware CMA-ES search
#   from the refined walk, its fitness scoring pushes at 6 points of a cycle, 30 s unpushed
#   and how well the knees carry the hip targets, found `walking-push.json`: open loop it
#   stays up after the push at 24 of 24 points and never falls under command noise, but is
#   slow (2.3 m along x in 30 s). Learned with the paper's schedule, its knee controllers
#   copy their target's waveform (windowed NRMSE 0.09-0.13) and hold the push (gait back
#   within 5 cycles after 77 of 80 pushes), but the free run passes as stated in 1 and 2 of
#   5 seeds (0-4, held-out): every readout runs 0.5-1.0 % off the target's frequency, and
#   over 30 s that drift alone takes the one-lag NRMSE above 0.35. The flip: 3 of 5.
# - **Learning on with the loop closed** (sections 4-6): 20 s more of RLS at F = 1 after the
#   paper's ramp (chosen on check seeds) brings the readouts to the target's frequency: free
#   run as stated in 5 of 5, 4 of 5 held-out, 23 of 30 over three seed sets; the push held at
#   8 of 8 points in both sets; the flip still 3 of 5 (0-2 of 5 on the check seeds at every
#   length). The bound, learned the same way, gains little (14 of 30, 9 before).
# - **Learning through flips** (sections 7-9): three 3 s flips in 60 s at F = 1 (chosen on
#   check seeds): the gait is back after the flip in 5 of 5, 5 of 5 held-out, 29 of 30
#   (0.97, 95 % interval 0.83-0.99); the free run as stated in 4 of 5, 4 of 5, 25 of 30; the
#   push at 8 of 8 points in both sets. **With the knees the push walk meets issue #5's
#   criteria**, with the deviations stated in the verdict table (section 10).
#
# The search's fitness and its choosing rule are the seventh of seven search runs; the six
# before it (what each found and why the next changed it) and the levers that did not help
# are in `FINDINGS.md` (§2, dead ends). None of the settings below was tuned on learned runs
# of the walk chosen here.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
check_seeds = [100, 101, 102, 103, 104]  # sections 4 and 7: the length and the plan chosen on these
rate_seeds = list(range(200, 220))       # sections 5 and 8: studies/09_free_run's rate seeds
# the learning of every section (learning_runs.WALK_LEARNING's values)
n_populations = 300
condition = "tuned+lp3+s2"   # studies/09_free_run's loop filters (sensors 2 Hz, monitors 3 Hz)
open_loop_s = 40.0
ramp_s = 120.0
test_s = 30.0
target_lowpass_hz = 2.0      # studies/09_free_run's band-limited target
warmup_s = 4.0               # experiments.run_controller's default
push_points = 8              # the replays pushed at this many points of the target's cycle
# sections 1-2: the push-aware search and its check in the loop
search_seeds = [1, 2, 3]     # one search per CMA-ES seed; one walk is chosen
search_points = 6            # pushes per individual and generation
search_fall_penalty_m = 20.0
search_straight_s = 30.0     # an unpushed rollout this long in the fitness too (None: none)
search_straight_weight = 1.0
search_knee_read_weight = 30.0  # m off per unit of the knee read's NRMSE over the floor
search_knee_read_floor = 0.09   # (the refined walk's read: 0.095); 0.0 weight: no such term
search_generations = 30
search_popsize = 25
search_sigma0 = 0.1
recover_s = 5.0              # each pushed run goes on this long after the pushes' cycle
check_points = 24            # section 2: the taught targets pushed at this many points
check_sigmas_deg = [0.0, 4.0, 6.0, 8.0]  # studies/09_free_run's command-noise check
check_draws = 16
check_noise_seed = 1
noise_check_s = 30.0         # each noisy play's length (studies/09_free_run's)
noise_rank_sigma_deg = 6.0   # the rule's noise level (notebook 02's walk noise)
walk_max_heading_deg = 30.0  # the rule: a walk's 30 s path within this of x (refined: 20°)
walk_min_dx_share = 0.25     # and along x at least this share of the refined walk's
# sections 4-6: learning on at F = 1
closed_learn_choices_s = [0.0, 20.0, 40.0, 80.0]  # s of learning at F 1 after the ramp
gaits_to_run = ["walking-push", "bounding"]  # section 2's walk; the bound
# sections 7-9: learning through flips
flip_gait = "walking-push"   # section 2's walk
# s of learning at F 1 after the ramp, and the flips' starts (s into it)
flip_plans = [{"closed_learn_s": 20.0, "flips_s": []},
              {"closed_learn_s": 40.0, "flips_s": [5.0]},
              {"closed_learn_s": 40.0, "flips_s": [5.0, 20.0]},
              {"closed_learn_s": 60.0, "flips_s": [5.0, 20.0, 35.0]}]
flip_s = 3.0                 # each learning flip's length (the test flip's)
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
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, plots
from tigrillo_lib.infra import cache, io, notebook, paths, stats
from tigrillo_lib.loop import ClosedLoop, LoopConfig
from tigrillo_lib.snn.reservoir import ReservoirConfig
from tigrillo_lib.studies import (
    command_noise,
    learning_runs,
    push_search,
    replay,
    replay_verdict,
    search_runs,
)

FIG, RES = notebook.setup(figures_dir, results_dir)
if smoke:
    n_seeds, n_populations, open_loop_s, ramp_s, test_s = 1, 30, 4.0, 8.0, 10.0
    held_out_seeds, check_seeds, rate_seeds = held_out_seeds[:1], check_seeds[:1], []
    search_seeds, search_generations, search_popsize, search_points = search_seeds[:1], 1, 4, 2
    check_points, check_sigmas_deg, check_draws, push_points = 2, [0.0, 6.0], 2, 2
    recover_s, noise_check_s = 1.0, 5.0
    search_straight_s = None if search_straight_s is None else (
        max(test_s, push_search.KNEE_READ_MIN_S) if search_knee_read_weight else test_s)
    closed_learn_choices_s = [0.0, 2.0]
    flip_plans = [{"closed_learn_s": 2.0, "flips_s": []},
                  {"closed_learn_s": 6.0, "flips_s": [1.0]}]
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
if not closed_learn_choices_s or any(
        isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0
        for v in closed_learn_choices_s):
    raise ValueError(f"closed_learn_choices_s = {closed_learn_choices_s!r}; allowed: "
                     "a non-empty list of lengths >= 0 s")
if not flip_plans or any(not isinstance(p, dict) or set(p) != {"closed_learn_s", "flips_s"}
                         for p in flip_plans):
    raise ValueError(f"flip_plans = {flip_plans!r}; allowed: a non-empty list of "
                     "{'closed_learn_s': s, 'flips_s': [s, ...]}")
if not check_seeds:
    raise ValueError("check_seeds = []; allowed: at least one seed (sections 4 and 7 choose "
                     "on them)")
seeds = [seed + i for i in range(n_seeds)]
# the refined walk is read from gaits_dir; a smoke run writes its walk beside its results
GAITS_OUT = RES / "gaits" if smoke else paths.resolve(gaits_dir)
JOINTS = {"knee": condition, "hip": f"{condition}+hip"}  # section 3's sensors' conditions
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
# sections 4-9's learning, the parameters' (learning_runs.WALK_LEARNING at the defaults,
# WALK_LEARNING_SMOKE in a smoke run): 10 seeds a cache entry, one in a smoke run
LEARNING = learning_runs.Protocol(condition, n_populations, open_loop_s, ramp_s, test_s,
                                  target_lowpass_hz, batch=1 if smoke else 10,
                                  warmup_s=warmup_s, push_points=push_points,
                                  push_after_s=warmup_s + PUSH["start_s"])
FREE_RUN, FLIP_TEST = replay.ReplayTest("free_run"), replay.ReplayTest("flip", (FLIP,))
SENSORS_CUT = replay.ReplayTest("sensors_cut", sensors_cut=True)
FREE_COLS = ["gait", "seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
             "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]
results = {}  # one key per part: push_walk, closed_learning, flip_learning
t_start = time.perf_counter()


# %% [markdown]
# ## 1 · A push-aware search, from three search seeds
#
# The former notebook 12 (now `studies/09_free_run`) pushed the learned controllers,
# replayed from home, at 8 points of their cycle (20 N sideways for 0.2 s, as notebook 05):
# the refined walk's gait comes back where its own target, played open loop, stays up, and
# most robots fall where it falls; and every walk our searches found (notebook 02 and
# `studies/09_free_run`), its taught target played open loop, falls over one span of its
# cycle. So the push at any point of the cycle asks for a gait the body can walk through a
# push at any point. The paper's CMA-ES fitness is the distance walked. Here
# (`push_search.search_push_gait`): CMA-ES from the refined walk, each individual played
# from home with the hip targets as taught (the CPG low-passed at 2 Hz), pushed at
# `search_points` points of one cycle after 7 s (the time since home of the replays' push),
# a rollout per point, and once more unpushed for `search_straight_s` (30 s, as the free
# run). Its fitness: the mean over the pushes of the distance along x until a fall, less
# `search_fall_penalty_m` per fall, plus `search_straight_weight` times the unpushed
# rollout's distance along x less its drift sideways (|y|), rescaled to the pushed rollouts'
# length, less the penalty if it falls, less `search_knee_read_weight` metres per unit of
# the unpushed rollout's knee read above `search_knee_read_floor`
# (`push_search.knee_read_nrmse`: how much of the taught hip targets a ridge read of the
# knee angles' last 15 loop steps, through the sensors' 3 Hz low-pass, carries; NRMSE on the
# rollout's last 10 s; 0.095 for the refined walk, whose knee controllers pass). The points
# move from generation to generation (one random offset each, fixed by the population), so
# over a search they cover the cycle. Three search seeds.
#
# The settings, disclosed: the pushes' were those of one scratch search (from the refined
# walk, seed 1, 30 generations; two variations of it are in `FINDINGS.md`). The unpushed
# rollout's weight (1: it counts as much as the pushes' mean) was set once, not tuned. The
# knee read's floor is the refined walk's read and its weight (30 m per unit: the fifth
# search run's walk loses 2.9 m) was set once, before a scratch search with it; neither was
# changed after it.
#
# Each search is cached on its settings, the refined walk's fingerprint and
# `push_search.VERSION` (which holds the versions of what it runs); an interrupted one
# resumes from its checkpoint.

# %%
t_part = time.perf_counter()
refined_path = paths.resolve(gaits_dir) / "walking-refined.json"
refined = gaits.load_gait(refined_path)
TRIALS = search_runs.push_trials(
    PUSH, after_s=warmup_s + PUSH["start_s"], points=search_points, recover_s=recover_s,
    fall_penalty_m=search_fall_penalty_m, target_lowpass_hz=target_lowpass_hz,
    straight_s=search_straight_s, straight_weight=search_straight_weight,
    straight_noise=None,  # the sixth search run's unpushed rollout under noise: FINDINGS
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
    ax.plot(r.log["generation"], r.log["mean"], ":", color=line.get_color(),
            label=f"seed {s}: mean")
ax.axhline(start_score, color="k", ls="--", lw=0.8, label="refined walk")
ax.set_xlabel("generation")
ax.set_ylabel(f"fitness (m; a fall costs {search_fall_penalty_m:g} m)")
ax.set_title(f"push-aware search: {search_points} pushes of {TRIALS.force_N[1]:g} N per "
             "individual" + ("" if TRIALS.straight_s is None else
                             f" and {TRIALS.straight_s:g} s unpushed") + ", the 2 Hz target",
             fontsize=8)
ax.legend(fontsize=6, ncol=2)
plots.savefig(fig, FIG / "10_search.png")

# %% [markdown]
# Measured at commit c398dd9 (former notebook 13): each search raised its best fitness from
# where it started (the refined walk scores -8.5 m: its pushes' mean is -11.2 m, it falls
# after 4 of its 6 pushes; unpushed it goes 7.75 m along x in 30 s, its knees read at
# 0.095) to 2.0-3.0 m (12-13 min a search on 2 cores). Unpushed, in the search's rollouts,
# seeds 1, 2 and 3 go 4.6, 2.5 and 8.3 m along x in 30 s and 1.7, 0.06 and 0.7 m sideways,
# their knees read at 0.091, 0.027 and 0.074 (all under the floor, 0.09, but seed 1's); at
# the best's own points seeds 1 and 3 fall after one of their six pushes, seed 2 after none.
# Seed 3's walk is faster than the refined walk.

# %% [markdown]
# ## 2 · Checked in the loop and under command noise: the walk written
#
# Each walk's taught target played open loop from home in `loop.ClosedLoop` (F = 0: the
# network does not act, so a small one keeps the runs short; the motors follow the target,
# without the teacher's noise) and pushed once at each of `check_points` points of its
# cycle, `k / check_points` after the start of its first cycle after 7 s, one run per point
# (`push_search.loop_push_sweep`): the least uprightness from the push on and whether it
# stays within 60° of upright, and its distance along x from 2 s to the run's end (about 13 s
# from home). Each target also played unpushed for `test_s` (30 s, the learning run's
# open-loop reference): its displacement along x and y after the first 2 s, and that path's
# angle off x (the rule's heading). Then each played open loop for 30 s under hip-command
# noise (`command_noise.fragility`, draws of `studies/09_free_run`'s check seed; the raw
# CPG, as there).
#
# The rule: among the walks that go straight on (their taught target, unpushed: a path
# within `walk_max_heading_deg` of x, and along x at least `walk_min_dx_share` of the
# refined walk's), the one up after the push at the most points, then the fewest falls under
# noise, then the farthest along x. It is written to `data/gaits/walking-push.json`; every
# candidate is kept in `data/results/gait_candidates/`.

# %%
CAND_DIR = RES / "gait_candidates"
candidates = gaits.save_candidates(  # name -> (gait, path of its file)
    {f"walking-push-seed{s}": r for s, r in searches.items()}, CAND_DIR, search_kind="push",
    searched_from=io.shown(refined_path), push_trials=dataclasses.asdict(TRIALS))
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
walk_check = pd.DataFrame([{"walk": n, "up_after_push": int(d["upright"].sum()),
                            "of": len(d), "falls_over": spans[n],
                            "lowest_upright_where_up": float(
                                d.loc[d["upright"], "upright_min_after"].min())
                            if d["upright"].any() else None,
                            "dx_m_pushed_median": float(d["dx_m"].median())}
                           for n, d in sweep.groupby("walk", sort=False)]).set_index("walk")
noise_falls = frag.pivot(index="walk", columns="sigma_deg", values="fell_fraction")
walk_check = walk_check.join(noise_falls.rename(columns=lambda s: f"falls at {s:g}°"))
walk_check = walk_check.join(frag[frag["sigma_deg"] == 0.0].set_index("walk")["forward_m"]
                             .rename("forward_m_raw_cpg")).join(straight)
cands = walk_check.drop(index="walking-refined").reset_index()
min_dx = walk_min_dx_share * walk_check.loc["walking-refined", "forward_m_taught"]
cands = cands[(cands["forward_m_taught"] >= min_dx)
              & (cands["heading_deg_taught"] <= walk_max_heading_deg)]
if cands.empty:
    raise RuntimeError(f"no candidate goes straight on: each one's taught target, unpushed, "
                       f"goes less than {min_dx:.2f} m along x in {test_s:g} s "
                       f"(walk_min_dx_share = {walk_min_dx_share} of the refined walk's) or "
                       f"its path is more than walk_max_heading_deg = {walk_max_heading_deg:g}° "
                       "off x; see the check table")
cands["noise_rank"] = cands[f"falls at {noise_rank_sigma_deg:g}°"]
chosen_walk = cands.sort_values(["up_after_push", "noise_rank", "forward_m_taught"],
                                ascending=[False, True, False], kind="stable")["walk"].iloc[0]
chosen_gait = dataclasses.replace(candidates[chosen_walk][0], name="walking-push", evaluation={
    **candidates[chosen_walk][0].evaluation, "chosen_from": list(candidates),
    "loop_check": {"points": check_points,
                   "up_after_push": int(walk_check.loc[chosen_walk, "up_after_push"]),
                   "falls_over": spans[chosen_walk],
                   "forward_m_taught": float(walk_check.loc[chosen_walk, "forward_m_taught"])}})
push_path = gaits.save_gait(GAITS_OUT / "walking-push.json", chosen_gait)
print(f"chosen: {chosen_walk}; wrote {io.shown(push_path)}")
walk_check

# %%
params = pd.DataFrame({n: dataclasses.asdict(g.params) for n, g in walks.items()}).drop(["gait"])
params

# %%
fig, ax = plt.subplots(figsize=(7, 3.4), constrained_layout=True)
for n, d in sweep.groupby("walk", sort=False):
    ax.plot(d["phase"], d["upright_min_after"], "o-", ms=3,
            label=f"{n} (chosen)" if n == chosen_walk else n, lw=2 if n == chosen_walk else 1)
ax.axhline(experiments.UPRIGHT_MIN, color="k", ls=":", lw=0.8, label="60° from upright")
ax.set_xlabel("phase of the target's cycle at the push")
ax.set_ylabel("least uprightness after the push")
ax.set_title(f"each walk's taught target open loop, pushed {TRIALS.force_N[1]:g} N for "
             f"{TRIALS.duration_s:g} s at {check_points} points", fontsize=9)
ax.legend(fontsize=7)
plots.savefig(fig, FIG / "10_loop_check.png")

# %% [markdown]
# Measured at commit c398dd9 (former notebook 13): in the loop, pushed at 24 points of its
# cycle, the refined walk's target stays up at 9 (it falls from 0.875 round to 0.458),
# search seed 1's at 22, seed 2's at 24 and seed 3's at 10. Played unpushed for 30 s they go
# 4.4, 2.3 and 8.2 m along x (the refined walk 7.5 m), their paths 21°, 14° and 6° off x
# (the refined walk's 20°): all three go straight on. Under 6° of command noise (the raw
# CPG) seed 2 never falls (0 of 16 at every level, 8° included), seed 1 falls in 7 of 16,
# seed 3 in 12, the refined walk in 2. The rule writes seed 2: its target holds the push at
# every one of the 24 points, the first straight walk of our searches to (the first search
# run's did, and turned round), and it is the steadiest under noise, but it is slow (2.3 m
# in 30 s, 31 % of the refined walk's; its raw CPG, without the 2 Hz low-pass, 0.8 m), and
# its front hips' amplitude is 26° (the refined walk's 61°).

# %% [markdown]
# ## 3 · The walk learned with the paper's schedule, replayed from home
#
# The chosen walk learned as in `studies/09_free_run` (`tuned`, 300 populations, sensors
# low-passed at 2 Hz, monitors at 3 Hz, the 2 Hz target taught, 40 s open loop + 120 s ramp),
# with the sensors on the knees (the paper) and, for comparison, on the hips, seeds 0-4 and
# held-out 10-14 (the learning run's own tests, going on from learning: the free run only).
# Each controller replayed from home (`experiments.run_controller`, through
# `replay.replay_tests`): the free run, and one replay per push at each of `push_points`
# points of the target's cycle (the points of section 2's check, every
# `check_points / push_points`-th); on seeds 0-4 also the flip at 3 s and the sensors cut.
# Each seed set's replays are cached.

# %%
GAIT = str(push_path) if smoke else push_path.stem  # a name in data/gaits; a smoke run's path
REPLAY_PHASES = np.arange(push_points) / push_points
PUSH_TESTS = replay_verdict.push_tests(PUSH, chosen_gait.params.frequency_hz, push_points,
                                       after_s=TRIALS.after_s, warmup_s=warmup_s)
SETS = {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [FREE_RUN, FLIP_TEST, SENSORS_CUT,
                                                  *PUSH_TESTS]),
        "held-out": (held_out_seeds, [FREE_RUN, *PUSH_TESTS])}


def push_walk_experiment(joint):
    """Section 3's learning of the chosen walk with the sensors on ``joint``."""
    return experiments.notebook_experiment(GAIT, JOINTS[joint], n_populations=n_populations,
                                           open_loop_s=open_loop_s, ramp_s=ramp_s,
                                           test_s=test_s, target_lowpass_hz=target_lowpass_hz,
                                           disturbances=(), sensors_cut_test=False)


def push_walk_replays(r, tests):
    """``replay.replay_tests`` of section 3's learning run ``r``, cached on the run and the
    tests (in ``push_walk_replay``; sections 4-9 replay through ``learning_runs``)."""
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


pw_going_on, pw_replayed = [], []
for joint in tqdm(JOINTS, desc="sensors"):
    exp = push_walk_experiment(joint)
    for set_name, (set_seeds, tests) in SETS.items():
        r = experiments.cached_train_and_test(exp, set_seeds, progress=False)
        pw_going_on.append(r.metrics.assign(sensors=joint, seed_set=set_name))
        pw_replayed.append(push_walk_replays(r, tests).assign(sensors=joint, seed_set=set_name))
pw_going_on = experiments.with_passes(pd.concat(pw_going_on, ignore_index=True).query(
    "test == 'free_run'"))
pw_replayed = pd.concat(pw_replayed, ignore_index=True)
pw_free = experiments.with_passes(pw_replayed[pw_replayed["test"] == "free_run"])
pw_free[["sensors", "seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
         "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]].round(3)

# %% [markdown]
# After each push (by its point of the target's cycle), the flip, and with the sensors cut:
# cycles until the gait is back and whether the robot stays upright.

# %%
pw_pushed = pw_replayed[pw_replayed["test"].str.startswith("push ")].copy()
# each push test's phase, as it was set (a check point: check_points is a multiple of
# push_points, so k / push_points is exactly one of CHECK_PHASES)
pw_pushed["phase"] = pw_pushed["test"].map(
    {t.name: ph for t, ph in zip(PUSH_TESTS, REPLAY_PHASES, strict=True)})
pw_pushed["upright"] = pw_pushed["upright_min"] >= experiments.UPRIGHT_MIN
target_up = sweep[sweep["walk"] == chosen_walk].set_index("phase")["upright"]
pw_pushed["target_upright"] = target_up.loc[pw_pushed["phase"]].to_numpy()
pw_around = pw_pushed.groupby(["sensors", "phase"], sort=False).agg(
    target_upright=("target_upright", "first"), n=("seed", "size"),
    recovered_5_cycles=("recovered_5_cycles", "sum"), upright=("upright", "sum"),
    recovered_upright=("recovered_upright", "sum")).reset_index()
pw_others = pw_replayed[pw_replayed["test"].isin(["flip", "sensors_cut"])]
pw_around

# %%
pw_others[["sensors", "seed", "test", "status", "cycles_to_recover", "recovered_5_cycles",
           "recovered_upright", "freq_err_rel", "nrmse", "distance_ratio"]].round(3)

# %%
fig, axes = plt.subplots(1, len(JOINTS), figsize=(5 * len(JOINTS), 3.2), sharey=True,
                         constrained_layout=True, squeeze=False)
for ax, joint in zip(axes[0], JOINTS, strict=True):
    d = sweep[sweep["walk"] == chosen_walk]
    for ph, up in zip(d["phase"], d["upright"], strict=True):
        if not up:
            ax.axvspan(ph - 0.5 / check_points, ph + 0.5 / check_points, color="0.88", lw=0)
    s = pw_around[pw_around["sensors"] == joint]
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
plots.savefig(fig, FIG / "10_push_walk_around.png")

# %% [markdown]
# Issue #5's criteria on these replays, per sensors and seed set: the seeds whose free run
# passes as stated (frequency within 5 %, one-lag NRMSE at most 0.35, distance along x at
# least 60 % of the taught target's open loop, phase relations within 30°); the flip (seeds
# 0-4): gait back within 5 cycles; the pushes: the points of the cycle where the gait is
# back in at least 80 % of the seeds (4 of 5), and where it is back with the robot upright
# too (`replay_verdict.criteria`).

# %%
pw_verdict = replay_verdict.criteria(pw_replayed, by=["sensors", "seed_set"])
pw_verdict

# %%
results["push_walk"] = {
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
                   "summary": io.records(walk_check.reset_index()), "falls_over": spans,
                   "per_point": io.records(sweep), "fragility": io.records(frag)},
    "chosen": chosen_walk, "gait_file": io.shown(push_path),
    "replays": {"per_seed": io.records(pw_replayed), "around_the_cycle": io.records(pw_around),
                "push_starts_s": [t.disturbances[0]["start_s"] for t in PUSH_TESTS]},
    "going_on_free_run": io.records(pw_going_on[["sensors", "seed_set", "seed", "passes",
                                                 "nrmse", "nrmse_windowed", "freq_err_rel",
                                                 "distance_ratio"]]),
    "verdict": io.records(pw_verdict.reset_index()),
    "total_wall_s": time.perf_counter() - t_part,
}

# %% [markdown]
# Measured at commit c398dd9 (former notebook 13): the chosen walk (search seed 2) learned
# with the knees, replayed from home: the knee controllers copy their target (windowed
# NRMSE 0.09-0.13 in all 10; the fifth search run's walk 0.18-0.28), keep its phases (within
# 0.9°) and walk straight on (distance ratio along x 0.79-0.90, each above 0.6), but the
# free run passes as stated in only 1 of 5 seeds (0-4) and 2 of 5 held-out: the one-lag
# NRMSE is 0.14-0.59, above 0.35 in 7 of 10, where the readout runs 0.5-1.0 % off the
# target's frequency (inside the 5 % tolerance) and drifts in phase over the 30 s. Going on
# from learning (not replayed) the knee runs pass in 2 of 5 and 3 of 5. With the hips this
# walk does worse: 2 of 5 and 1 of 5 (seed 0's readout diverges, seed 3 and held-out 12
# fall; windowed NRMSE 0.11-1.42). Pushed with the knees, the gait is back within 5 cycles
# after 77 of 80 pushes and the robot upright too after 72 (at 0.125 of the cycle 7 of 10
# back, 5 upright; at 0.25 10 back, 7 upright; 10 of 10 everywhere else): at least 4 of 5
# seeds at 8 of 8 points on seeds 0-4 and 7 of 8 held-out (with the robot upright, 8 and 6);
# with the hips back after 60 of 80 (6-8 of 10 at each point) and upright after 51. Flipped,
# the gait is back and the robot upright in 3 of 5 with the knees and 5 of 5 with the hips.
# With the sensors cut no gait survives (one-lag NRMSE 2.3, or the readout diverges: 4 of
# 10).
#
# **So this walk, learned as the paper learns, does not meet issue #5's criteria with either
# sensor.** The knee read in the search mended what it was meant to (the knee controllers'
# waveform and path; the fifth search run's walk, which met the walking criteria with the
# hips, did not with the knees), the walk it chose does worse with the hips, and what is
# left with the knees is the one-lag NRMSE's timing, as it is for the bound
# (`studies/09_free_run`), and the flip.

# %% [markdown]
# ## 4 · Learning on with the loop closed: how long, chosen on seeds 100-104
#
# With the knees the controllers of section 3 copy their target's waveform but not its
# timing: every seed's readout runs 0.2-1.0 % slow, and over the 30 s free run that drift
# alone takes the one-lag NRMSE (one alignment for the whole run, the criterion as stated)
# above 0.35 in 7 of 10 seeds. The bound's knee controllers drift too, up to 1.3 % off
# either way (`studies/09_free_run`: passing as stated in 2 of 5, 1 of 5 held-out and 6 of
# 20 more). Longer ramps and a ramp to F = 0.99 did not mend it (a dead end of
# `studies/09_free_run`'s former notebook 10, in `FINDINGS.md`).
#
# The paper's schedule stops learning where F jumps from 0.95 to 1: the teacher's last 5 %
# goes, and with it what held the loop's timing to the target's. Here the learning goes on
# for `closed_learn_s` after the ramp with F = 1: the motors follow the readout alone,
# through the body and the knees, and RLS corrects it against the target it is to keep
# (`closed_learning.ClosedLearningSchedule`; FORCE as Sussillo and Abbott wrote it, the
# output fed back while it learns). Everything else is section 3's learning with the knees
# (`learning_runs.WALK_LEARNING`), learned 10 seeds a cache entry. Found in a scratch run
# first (disclosed: 40 s of it on the push walk, seeds 0-14, replayed free runs passing as
# stated in 14 of 15 where 4 of 15 passed without it); the length used below is the one
# this section chooses on its own seeds.
#
# Each gait learned with each length of `closed_learn_choices_s` at F = 1 (0: the paper's
# schedule), on the check seeds; the learning run's own free run (going on from learning,
# 30 s): the readout's frequency error, the one-lag NRMSE, and the free runs passing as
# stated. The rule: the length with the most free runs passing as stated, the shortest of a
# tie.

# %%
t_part = time.perf_counter()
F_HZ = {g: gaits.load_gait(experiments.gait_file(g)).params.frequency_hz
        for g in dict.fromkeys([*gaits_to_run, flip_gait])}


def push_tests(g):
    """The learning protocol's push replays of gait ``g`` (sections 6 and 9)."""
    return LEARNING.push_tests(PUSH, F_HZ[g])


def learn_closed(g, closed_learn_s, set_seeds):
    """The learning runs of gait ``g`` with ``closed_learn_s`` at F 1 on ``set_seeds``."""
    return LEARNING.learn(LEARNING.experiment(g, closed_learn_s=closed_learn_s), set_seeds)


length_rows = []
for g in tqdm(gaits_to_run, desc="gaits"):
    for length in closed_learn_choices_s:
        for r in learn_closed(g, length, check_seeds):
            length_rows.append(r.metrics.query("test == 'free_run'").assign(closed_learn_s=length))
length_check = experiments.with_passes(pd.concat(length_rows, ignore_index=True))
length_table = length_check.groupby(["gait", "closed_learn_s"], sort=False).agg(
    n=("seed", "size"), passes=("passes", "sum"), passes_windowed=("passes_windowed", "sum"),
    freq_err_median=("freq_err_rel", "median"), freq_err_max=("freq_err_rel", "max"),
    nrmse_median=("nrmse", "median"), nrmse_max=("nrmse", "max"),
    nrmse_windowed_median=("nrmse_windowed", "median")).reset_index()
chosen_length = {}
for g, t in length_table.groupby("gait", sort=False):
    best = t.sort_values(["passes", "closed_learn_s"], ascending=[False, True]).iloc[0]
    chosen_length[g] = float(best["closed_learn_s"])
    print(f"{g}: chosen closed_learn_s = {chosen_length[g]:g} s "
          f"({int(best['passes'])} of {int(best['n'])} pass as stated)")
length_table.round(4)

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True)
for g, d in length_check.groupby("gait", sort=False):
    x = d["closed_learn_s"].to_numpy()
    jitter = 0.8 * (list(gaits_to_run).index(g) - 0.5)
    axes[0].plot(x + jitter, 100 * d["freq_err_rel"], "o", alpha=0.7, label=g)
    axes[1].plot(x + jitter, d["nrmse"], "o", alpha=0.7, label=g)
axes[0].set_ylabel("readout frequency off the target's (%)")
axes[1].axhline(experiments.NRMSE_MAX, color="k", ls=":", lw=0.8)
axes[1].set_ylabel("one-lag NRMSE (free run, 30 s)")
for ax in axes:
    ax.set_xlabel("learning at F = 1 after the ramp (s)")
    ax.set_xticks(closed_learn_choices_s)
axes[1].legend(fontsize=8)
fig.suptitle(f"Going on from learning, check seeds {check_seeds[0]}-{check_seeds[-1]}, "
             "sensors on the knees", fontsize=9)
plots.savefig(fig, FIG / "10_closed_learn_length.png")

# %% [markdown]
# Measured at commit c398dd9 (former notebook 14): without learning at F = 1 the push walk
# passes as stated in 1 of 5 check seeds (its readout 0.33-0.70 % off in frequency) and the
# bound in 3 of 5 (0.07-1.15 %). With it the push walk passes in 5 of 5 at each of 20, 40
# and 80 s (0.02-0.52 % off). The bound passes in 5 of 5 at 20 s (0.08-0.35 %) but in 1 of
# 5 at 40 s and 2 of 5 at 80 s (0.18-1.27 %): for the bound, longer is not better, and five
# seeds do not say how much of its 20 s result is the length and how much the seeds. The
# rule takes 20 s for both.

# %% [markdown]
# ## 5 · Learning on at F = 1: the free run, replayed from home
#
# Each gait learned with its chosen length on seeds 0-4, the held-out seeds and the rate
# seeds, each controller replayed from home (warm-up on the target for 4 s, then 30 s
# free), measured as section 3 measures its replays. Beside them, the same gaits learned
# without it and replayed the same way: section 3's knee runs of the push walk and
# `studies/09_free_run`'s bound, from its results (that learning is this section's with a
# length of 0, step for step: `tests/test_closed_learning.py`).

# %%
def closed_sets(g):
    """Sections 5-6's seed sets of gait ``g`` and their replays."""
    return {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [FREE_RUN, FLIP_TEST, SENSORS_CUT,
                                                      *push_tests(g)]),
            "held-out": (held_out_seeds, [FREE_RUN, *push_tests(g)]),
            **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": (rate_seeds, [FREE_RUN])}
               if rate_seeds else {})}


cl_going_on, cl_replayed = [], []
for g in tqdm(gaits_to_run, desc="gaits"):
    for set_name, (set_seeds, tests) in closed_sets(g).items():
        for r in learn_closed(g, chosen_length[g], set_seeds):
            cl_going_on.append(r.metrics.assign(seed_set=set_name))
            cl_replayed.append(LEARNING.replays(r, tests).assign(seed_set=set_name))
cl_going_on = experiments.with_passes(pd.concat(cl_going_on, ignore_index=True).query(
    "test == 'free_run'"))
cl_replayed = pd.concat(cl_replayed, ignore_index=True)
cl_replayed["closed_learn_s"] = cl_replayed["gait"].map(chosen_length)
cl_free = experiments.with_passes(cl_replayed[cl_replayed["test"] == "free_run"])
cl_free[FREE_COLS].round(3)

# %% [markdown]
# Without learning at F = 1: the knee runs of section 3 (the push walk) and of
# `studies/09_free_run` (the bound), replayed from home as above (the bound's absent when
# `09_free_run.json` is not in the results directory, as in a smoke run; a gait here that is
# neither has none).

# %%
def knee_free_runs(rows, g, source):
    """The replayed knee free runs of gait ``g`` among ``rows`` (a results file's per-seed
    replay records), labelled ``source``."""
    if not rows:
        return pd.DataFrame()
    d = pd.DataFrame(rows)
    d = d[(d["gait"] == g) & (d["sensors"] == "knee") & (d["test"] == "free_run")]
    return experiments.with_passes(d.astype({"seed": int})).assign(closed_learn_s=0.0,
                                                                   source=source)


free_run_path = RES / "09_free_run.json"  # studies/09_free_run's results
replay_from_home = (json.loads(free_run_path.read_text())["replay_from_home"]
                    if free_run_path.exists() else {"per_seed": []})
cl_before = pd.concat([
    knee_free_runs(results["push_walk"]["replays"]["per_seed"], "walking-push", "push_walk"),
    knee_free_runs(replay_from_home["per_seed"], "bounding", "replay_from_home")],
    ignore_index=True)
cl_before = cl_before[cl_before["gait"].isin(gaits_to_run)] if len(cl_before) else cl_before
cl_both = pd.concat([cl_before, cl_free.assign(source="closed_learning")], ignore_index=True)
cl_counts = (cl_both.groupby(["gait", "seed_set", "source", "closed_learn_s"], sort=False)
             .agg(n=("seed", "size"), passes=("passes", "sum"),
                  passes_windowed=("passes_windowed", "sum"),
                  freq_err_median=("freq_err_rel", "median"),
                  freq_err_max=("freq_err_rel", "max"), nrmse_median=("nrmse", "median"),
                  nrmse_max=("nrmse", "max"), distance_ratio_min=("distance_ratio", "min"))
             .reset_index())
cl_counts.round(4)

# %%
fig, axes = plt.subplots(1, len(gaits_to_run), figsize=(5 * len(gaits_to_run), 3.4),
                         constrained_layout=True, squeeze=False)
for ax, g in zip(axes[0], gaits_to_run, strict=True):
    for length, marker in ((0.0, "x"), (chosen_length[g], "o")):
        d = cl_both[(cl_both["gait"] == g) & (cl_both["closed_learn_s"] == length)]
        if d.empty:
            continue
        ax.plot(100 * d["freq_err_rel"], d["nrmse"], marker, alpha=0.75,
                label=f"{length:g} s at F = 1 ({int(d['passes'].sum())} of {len(d)} pass)")
    ax.axhline(experiments.NRMSE_MAX, color="k", ls=":", lw=0.8)
    ax.set_xlabel("readout frequency off the target's (%)")
    ax.set_title(f"{g}, sensors on the knees, replayed from home", fontsize=9)
    ax.legend(fontsize=7)
axes[0][0].set_ylabel("one-lag NRMSE (free run, 30 s)")
fig.suptitle("Each seed's free run: the one-lag NRMSE follows the frequency error; "
             "dotted: the 0.35 bound", fontsize=9)
plots.savefig(fig, FIG / "10_free_run_timing.png")

# %% [markdown]
# Measured at commit c398dd9 (former notebook 14), 20 s at F = 1 for both gaits (section 4):
# - **The push walk** passes as stated in 5 of 5 seeds (0-4), 4 of 5 held-out and 14 of 20
#   on seeds 200-219: 23 of 30 (rate 0.77, 95 % interval 0.59-0.88), where without it 1 of 5
#   and 2 of 5 passed (section 3). Its readout is 0.02-0.97 % off in frequency, median
#   0.23 %, 0.19 % and 0.31 % per set (without: 0.68 % and 0.51 %). Every miss is the one-lag
#   NRMSE alone (0.36-0.59), each with the readout 0.48-0.97 % off; every passing run is
#   within 0.55 %. The waveform is as before (windowed NRMSE 0.09-0.13), the path straight
#   on (distance ratio along x 0.79-0.93), the phases within 1.1°. Going on from learning
#   (not replayed): 4 of 5, 4 of 5 and 17 of 20.
# - **The bound** passes in 3 of 5, 2 of 5 and 9 of 20: 14 of 30 (0.30-0.64), without it 9
#   of 30 (`studies/09_free_run`: 2, 1 and 6). Its frequency errors hardly move (median
#   0.21 %, 0.36 %, 0.34 %; without: 0.26 %, 0.17 %, 0.48 %), and its waveform error is
#   twice the walk's (windowed NRMSE 0.15-0.25), so a smaller drift takes the one-lag NRMSE
#   over 0.35: every miss is that reading (0.35-0.87), with frequency errors from 0.01 % up.
#   Going on: 2, 3 and 6.
#
# So the learning at F = 1 tightens the walk's frequency (every seed ran slow without it) and
# the free run passes where it did not; for the bound it does not, and what is left there is
# its waveform as much as its timing (`studies/11_knee_bound` takes the bound up).

# %% [markdown]
# ## 6 · Learning on at F = 1: the disturbances and issue #5's criteria
#
# After each push (by its point of the target's cycle; seeds 0-4 and held-out), the flip
# and with the sensors cut (seeds 0-4): the gait back within 5 cycles (phases and
# frequency within tolerance) and the robot upright.

# %%
cl_around = replay_verdict.around_the_cycle(cl_replayed, by=["gait", "seed_set"])
cl_others = cl_replayed[cl_replayed["test"].isin(["flip", "sensors_cut"])]
cl_around

# %%
cl_others[["gait", "seed", "test", "status", "cycles_to_recover", "recovered_5_cycles",
           "recovered_upright", "freq_err_rel", "nrmse", "distance_ratio"]].round(3)

# %%
fig, axes = plt.subplots(1, len(gaits_to_run), figsize=(5 * len(gaits_to_run), 3.2),
                         sharey=True, constrained_layout=True, squeeze=False)
for ax, g in zip(axes[0], gaits_to_run, strict=True):
    for i, (set_name, d) in enumerate(cl_around[cl_around["gait"] == g].groupby("seed_set",
                                                                              sort=False)):
        ax.plot(d["phase"], d["recovered_5_cycles"] / d["n"], "o--", color=f"C{i}",
                label=f"{set_name}: gait back in 5 cycles")
        ax.plot(d["phase"], d["recovered_upright"] / d["n"], "o-", color=f"C{i}",
                label=f"{set_name}: back and upright")
    ax.axhline(0.8, color="k", ls=":", lw=0.8)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("phase of the target's cycle at the push")
    ax.set_title(f"{g}, {chosen_length[g]:g} s at F = 1, sensors on the knees", fontsize=9)
    ax.legend(fontsize=6)
axes[0][0].set_ylabel("share of seeds")
fig.suptitle("20 N push around the cycle, replayed from home; dotted: 4 of 5", fontsize=9)
plots.savefig(fig, FIG / "10_closed_push_around.png")

# %% [markdown]
# Measured at commit c398dd9 (former notebook 14): the push walk's gait is back within 5
# cycles after 78 of 80 pushes: in at least 4 of 5 seeds at all 8 points in both sets (at
# 0.125 of the cycle 4 of 5, the robot upright too in 2 and 3 of 5; everywhere else 5 of 5,
# upright). Flipped, its gait is back and the robot upright in 3 of 5 (seed 1's gait back
# after 29 cycles, seed 2's readout in another rhythm, 55 % off in frequency; both robots
# upright at the end), as in section 3 without the learning at F = 1. The bound's gait is
# back after 59 of 80 pushes: at 5 of 8 points (seeds 0-4) and 6 of 8 (held-out) in at least
# 4 of 5 seeds; pushed at 0.25-0.5 of its cycle the robot is upright after 3 of 30 pushes,
# elsewhere after 44 of 50. Flipped, 5 of 5. With the sensors cut no gait survives: the
# walk's readouts run 5-47 % off in frequency (one-lag NRMSE 2.3) or diverge (1 of 5), the
# bound's diverge in 5 of 5.
#
# The flip again, on section 4's check-seed runs at each length (replayed from home as
# above): is a flip's result the seeds' or the learning's?

# %%
flip_check = []
for g in gaits_to_run:
    for length in closed_learn_choices_s:
        for r in learn_closed(g, length, check_seeds):
            rp = LEARNING.replays(r, [FREE_RUN, FLIP_TEST])
            flip_check.append(rp[rp["test"] == "flip"].assign(closed_learn_s=length))
flip_check = pd.concat(flip_check, ignore_index=True)
flip_table = flip_check.groupby(["gait", "closed_learn_s"], sort=False).agg(
    n=("seed", "size"), recovered_5_cycles=("recovered_5_cycles", "sum"),
    recovered_upright=("recovered_upright", "sum"),
    cycles_to_recover_max=("cycles_to_recover", "max"),
    freq_err_max=("freq_err_rel", "max")).reset_index()
flip_table.round(3)

# %% [markdown]
# Measured at commit c398dd9 (former notebook 14): after the flip the push walk's gait is
# back within 5 cycles in 1, 2, 1 and 0 of the 5 check seeds at 0, 20, 40 and 80 s of
# learning at F = 1; every robot is upright at the end, the other gaits come back after
# 6-29 cycles or not within the run. The bound's is back in 5 of 5 at every length. So the
# walk's 3 of 5 on seeds 0-4 is the better draw, and the learning at F = 1 does not change
# it: with the knees, lying on its back for 3 s takes the walk's loop out of its gait, and
# it is slow to come back or does not.
#
# Issue #5's criteria per gait and seed set, as in section 3, and the sensors cut: free runs
# passing (`replay_verdict.criteria`).

# %%
cl_verdict = replay_verdict.criteria(cl_replayed, by=["gait", "seed_set"])
cl_verdict.insert(0, "closed_learn_s", [chosen_length[g] for g, _ in cl_verdict.index])
results["closed_learning"] = {
    "smoke": smoke, "seeds": seeds, "held_out_seeds": held_out_seeds,
    "check_seeds": check_seeds, "rate_seeds": rate_seeds,
    **LEARNING.described(closed_learn=False),
    "closed_learn_choices_s": closed_learn_choices_s,
    "check": {"table": io.records(length_table),
              "per_seed": io.records(length_check[["gait", "closed_learn_s", "seed", "passes",
                                                   "freq_err_rel", "nrmse", "nrmse_windowed",
                                                   "distance_ratio"]])},
    "chosen_closed_learn_s": chosen_length,
    "free_run": {"counts": io.records(cl_counts), "per_seed": io.records(cl_free[FREE_COLS])},
    "going_on_free_run": io.records(cl_going_on[["gait", "seed_set", "seed", "passes",
                                                 "nrmse", "nrmse_windowed", "freq_err_rel",
                                                 "distance_ratio"]]),
    "pushes": {"around_the_cycle": io.records(cl_around),
               "push_starts_s": {g: [t.disturbances[0]["start_s"] for t in push_tests(g)]
                                 for g in gaits_to_run}},
    "flip_check_seeds": {"table": io.records(flip_table),
                         "per_seed": io.records(flip_check[["gait", "closed_learn_s", "seed",
                                                            "status", "cycles_to_recover",
                                                            "recovered_5_cycles", "upright_end",
                                                            "freq_err_rel"]])},
    "others": io.records(cl_others[["gait", "seed_set", "seed", "test", "status",
                                    "cycles_to_recover", "recovered_5_cycles",
                                    "recovered_upright", "freq_err_rel", "nrmse",
                                    "distance_ratio"]]),
    "verdict": io.records(cl_verdict.reset_index()),
    "total_wall_s": time.perf_counter() - t_part,
}
cl_verdict

# %% [markdown]
# **With the knees, the push walk learned on at F = 1 meets issue #5's criteria but for the
# flip; the bound does not meet them.** Measured at commit c398dd9 (former notebook 14):
# learned with 20 s at F = 1 after the paper's schedule, the push walk passes the free run
# as stated in 5 of 5 seeds (0-4) and 4 of 5 held-out, with a rate of 23 of 30 over three
# seed sets (at that rate a draw of five seeds has 4 passing with probability 0.67); its gait
# comes back within 5 cycles in at least 4 of 5 seeds after a push at each of 8 points of
# its cycle, in both sets; after the flip in 3 of 5 (0-2 of 5 on the check seeds, at every
# length). The bound passes the free run in 3 of 5 and 2 of 5 (14 of 30), holds the push at
# 5 and 6 of 8 points, and the flip in 5 of 5. The learning at F = 1 is a deviation from the
# paper's schedule (it stops learning where F reaches 1); its length was chosen on five check
# seeds, on which the bound's result did not carry over to the test seeds.

# %% [markdown]
# ## 7 · Learning through flips: which plan, chosen on seeds 100-104
#
# The push walk learned with 20 s at F = 1 comes back from the flip in 3 of 5 seeds, and in
# 0-2 of the 5 check seeds at every length of learning at F = 1. The robot stands up every
# time; its loop settles in another rhythm or takes 6-29 cycles to come back. On its back
# the knees hang in the air and feed the reservoir angles it never met while it learned, so
# its readout was never taught what to do there or in the cycles after. (Holding the sensed
# knee angles at their last upright value while the torso is tipped over did not mend it: a
# dead end, in `FINDINGS.md`.)
#
# Here the robot is flipped while it learns with the loop closed: at the times of
# `flip_plans` (seconds from the start of the learning at F = 1), each flip `flip_s` long,
# RLS on throughout, the motors on the readout alone (`flip_learning.FlipLearningExperiment`).
# The teacher holds the target's timing through the flip and the cycles after it, so RLS
# corrects the readout there too. Everything else is sections 4-6's learning of the push
# walk. Found in a scratch run first (disclosed: 40 s at F = 1 with flips at 5 and 20 s into
# it, check seeds 100-104: the gait back after the test flip in 5 of 5, the free run passing
# in 4 of 5; the plans below are that and its neighbours).
#
# Each plan learned on the check seeds, each controller replayed from home (warm-up on the
# target for 4 s, then 30 s free; and again with the flip at 3 s): the free run passing as
# stated, and the gait back within 5 cycles of the flip. The rule: the plan with the most
# seeds passing both, then the fewest flips and the shortest learning. The first plan is
# section 4's (20 s at F = 1, no flips).

# %%
t_part = time.perf_counter()


def plan_name(plan):
    flips = ", ".join(f"{t:g}" for t in plan["flips_s"]) or "none"
    return f"{plan['closed_learn_s']:g} s, flips at {flips}"


def plan_experiment(plan):
    return LEARNING.flip_experiment(flip_gait, closed_learn_s=plan["closed_learn_s"],
                                    flips_s=plan["flips_s"], flip_duration_s=flip_s)


for plan in flip_plans:  # every plan checked before any learning
    plan_experiment(plan)


def learn_plan(plan, set_seeds):
    """The learning runs of ``plan`` on ``set_seeds``."""
    return LEARNING.learn(plan_experiment(plan), set_seeds)


FLIP_COLS = ["seed_set", "seed", "status", "cycles_to_recover", "recovered_5_cycles",
             "recovered_upright", "upright_end", "freq_err_rel"]
plan_rows = []
for i, plan in enumerate(tqdm(flip_plans, desc="plans")):
    for r in learn_plan(plan, check_seeds):
        plan_rows.append(LEARNING.replays(r, [FREE_RUN, FLIP_TEST]).assign(plan=i))
plan_check = pd.concat(plan_rows, ignore_index=True)
c_free = experiments.with_passes(plan_check[plan_check["test"] == "free_run"])
c_flip = plan_check[plan_check["test"] == "flip"]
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
chosen_plan = flip_plans[int(best["plan"])]
print(f"chosen: {plan_name(chosen_plan)} ({int(best['both'])} of {int(best['n'])} seeds pass "
      "the free run and come back from the flip)")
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
fig.suptitle(f"{flip_gait}, knees, check seeds {check_seeds[0]}-{check_seeds[-1]}, replayed "
             "from home: each plan of learning at F = 1 (s) and its flips (s into it)",
             fontsize=9)
plots.savefig(fig, FIG / "10_flip_plans.png")

# %% [markdown]
# Measured at commit c398dd9 (former notebook 15): replayed from home on the check seeds,
# section 4's plan (20 s at F = 1, no flips) passes the free run in 4 of 5 and comes back
# from the flip in 2 of 5 (two never within the run, one after 11.5 cycles); one flip 5 s
# into 40 s at F = 1: 5 and 4 of 5; two flips (5 and 20 s into 40 s): 4 and 5 of 5; three
# flips (5, 20 and 35 s into 60 s): 5 and 5 of 5, every test flip back within 3.25 cycles,
# readouts 0.09-0.41 % off in frequency. The rule takes three flips in 60 s.
#
# What the readout does in a learning flip: the chosen plan's first flip on check seed
# `check_seeds[0]`, the target and the readout (which drives the hips, F = 1) of the left
# fore and hind legs, and the torso's uprightness.

# %%
r_first = learn_plan(chosen_plan, check_seeds)[0]
fig, axes = plt.subplots(3, 1, figsize=(10, 5.6), sharex=True, constrained_layout=True)
if chosen_plan["flips_s"]:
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
             f"plan {plan_name(chosen_plan)}", fontsize=9)
plots.savefig(fig, FIG / "10_learning_flip.png")

# %% [markdown]
# ## 8 · Learning through flips: the free run and the flip, replayed from home
#
# The chosen plan learned on seeds 0-4, the held-out seeds and the rate seeds; each
# controller replayed from home with the free run and the flip (and, section 9, the pushes
# and the sensors cut), measured as sections 3-6 measure their replays. Beside them, section
# 5-6's (20 s at F = 1, no flips): its free runs on every set and its flips on seeds 0-4 and
# the check seeds.

# %%
plan_sets = {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [FREE_RUN, FLIP_TEST, SENSORS_CUT,
                                                       *push_tests(flip_gait)]),
             "held-out": (held_out_seeds, [FREE_RUN, FLIP_TEST, *push_tests(flip_gait)]),
             **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": (rate_seeds, [FREE_RUN, FLIP_TEST])}
                if rate_seeds else {})}
fl_replayed = []
for set_name, (set_seeds, tests) in tqdm(plan_sets.items(), desc="seed sets"):
    for r in learn_plan(chosen_plan, set_seeds):
        fl_replayed.append(LEARNING.replays(r, tests).assign(seed_set=set_name))
fl_replayed = pd.concat(fl_replayed, ignore_index=True)
fl_free = experiments.with_passes(fl_replayed[fl_replayed["test"] == "free_run"])
fl_flips = fl_replayed[fl_replayed["test"] == "flip"]
# NaN: not back
fl_flips = fl_flips.assign(recovered_5_cycles=fl_flips["recovered_5_cycles"].eq(True))
fl_free[FREE_COLS[1:]].round(3)

# %%
# sections 5-6's push walk: its free runs, its flips on seeds 0-4 and the check seeds
cl_out = results["closed_learning"]
b_free = pd.DataFrame(cl_out["free_run"]["per_seed"])
b_free = b_free[b_free["gait"] == flip_gait] if len(b_free) else b_free
b_others = pd.DataFrame(cl_out["others"])
b_check = pd.DataFrame(cl_out["flip_check_seeds"]["per_seed"])
if flip_gait in cl_out["chosen_closed_learn_s"]:
    b_check = b_check[(b_check["gait"] == flip_gait)
                      & (b_check["closed_learn_s"] == cl_out["chosen_closed_learn_s"][flip_gait])]
    b_flip = pd.concat([
        b_others[(b_others["gait"] == flip_gait) & (b_others["test"] == "flip")],
        b_check.assign(seed_set=f"check seeds {check_seeds[0]}-{check_seeds[-1]}")],
        ignore_index=True)
else:  # flip_gait not among gaits_to_run: nothing beside it
    b_free = b_flip = pd.DataFrame(columns=["seed_set", "seed", "passes", "recovered_5_cycles",
                                            "freq_err_rel"])
c_flip_chosen = c_flip[c_flip["plan"] == flip_plans.index(chosen_plan)].assign(
    seed_set=f"check seeds {check_seeds[0]}-{check_seeds[-1]}")
c_free_chosen = c_free[c_free["plan"] == flip_plans.index(chosen_plan)].assign(
    seed_set=f"check seeds {check_seeds[0]}-{check_seeds[-1]}")
rows = []
for source, fr, fl in (("flip_learning", pd.concat([fl_free, c_free_chosen]),
                        pd.concat([fl_flips, c_flip_chosen])),
                       ("closed_learning", b_free, b_flip)):
    for set_name in dict.fromkeys([*fr["seed_set"], *fl["seed_set"]]):
        f, p = fr[fr["seed_set"] == set_name], fl[fl["seed_set"] == set_name]
        rows.append({"source": source, "seed_set": set_name, "n": max(len(f), len(p)),
                     "free_run_passes": int(f["passes"].sum()) if len(f) else None,
                     "flip_back": (int(p["recovered_5_cycles"].eq(True).sum())
                                   if len(p) else None),
                     "freq_err_median": f["freq_err_rel"].median() if len(f) else None})
fl_counts = pd.DataFrame(rows)
fl_counts[["n", "free_run_passes", "flip_back"]] = fl_counts[["n", "free_run_passes",
                                                             "flip_back"]].astype("Int64")
fl_counts.round(4)

# %%
fl_rates = pd.concat([  # over every seed set; a missing reading counts as a miss
    stats.pass_rates(fl_free.assign(seeds="all"), ["seeds"], ["passes"]).assign(
        reading="free run passes as stated"),
    stats.pass_rates(fl_flips.assign(seeds="all"), ["seeds"], ["recovered_5_cycles"]).assign(
        reading="gait back within 5 cycles of the flip")], ignore_index=True)
fl_rates.round(3)

# %%
fig, ax = plt.subplots(figsize=(7, 3.4), constrained_layout=True)
groups = list(dict.fromkeys(fl_counts["seed_set"]))
width = 0.38
for j, (source, label) in enumerate((("closed_learning", "section 5-6: no flips"),
                                     ("flip_learning", f"here: {plan_name(chosen_plan)}"))):
    d = fl_counts[fl_counts["source"] == source].set_index("seed_set").reindex(groups)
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
ax.set_title(f"{flip_gait}, knees, the flip (3 s on its back) replayed from home; "
             "dotted: 4 of 5", fontsize=9)
plots.savefig(fig, FIG / "10_flip_recovery.png")

# %% [markdown]
# Measured at commit c398dd9 (former notebook 15), three learning flips in 60 s at F = 1
# (section 7):
# - **The flip**: the gait back within 5 cycles in 5 of 5 seeds (0-4), 5 of 5 held-out and
#   19 of 20 on seeds 200-219 (29 of 30, rate 0.97, 95 % interval 0.83-0.99; and 5 of 5 check
#   seeds), every robot upright at the end; the one miss (seed 211) back after 8.25 cycles.
#   Sections 5-6, without the learning flips: 3 of 5 (0-4) and 2 of 5 (check seeds).
# - **The free run** passes as stated in 4 of 5, 4 of 5 and 17 of 20 (25 of 30, rate 0.83,
#   0.66-0.93; at that rate five seeds have 4 passing with probability 0.80), sections 5-6's
#   5, 4 and 14 (23 of 30). Every miss is the one-lag NRMSE alone (0.37-0.72), its readout
#   0.42-1.14 % off in frequency; every pass within 0.39 %. The median frequency error is
#   0.16 %, 0.06 % and 0.19 % per set (sections 5-6: 0.23 %, 0.19 %, 0.31 %). The flips
#   cost some waveform: the windowed NRMSE is 0.12-0.18 (sections 5-6: 0.09-0.13), the
#   distance along x 0.67-0.89 of the target's open loop (0.79-0.93), the phases within 1.1°.
#
# In the learning flip (the figure in section 7) the readout does not copy the target on
# its back: it swings by a fraction of the target's amplitude about the middle of its range,
# and RLS does not get it closer in 3 s from what the knees feed the reservoir there. What
# the flips teach is the way back: within about three cycles of being set upright the
# readout is on the target again.

# %% [markdown]
# ## 9 · Learning through flips: the pushes, the sensors cut and issue #5's criteria

# %%
fl_around = replay_verdict.around_the_cycle(fl_replayed)
fl_cut = experiments.with_passes(fl_replayed[fl_replayed["test"] == "sensors_cut"])
fl_around

# %%
fl_cut[["seed", "status", "passes", "freq_err_rel", "nrmse", "distance_ratio"]].round(3)

# %% [markdown]
# Measured at commit c398dd9 (former notebook 15): the gait is back within 5 cycles after
# 80 of 80 pushes, at every one of the 8 points in both sets; the robot is upright after
# each but at 0.125 of the cycle (4 of 5 seeds, 3 of 5 held-out). With the sensors cut no
# gait survives: 3 of 5 readouts diverge, the other two run 43 % and 71 % off in frequency
# (one-lag NRMSE 2.3).
#
# Issue #5's criteria per seed set, as in section 3: the free run passing as stated, the
# flip, the points of the cycle where the gait is back after the push (`points_back`; and
# back with the robot upright) in at least 80 % of the seeds, the sensors cut
# (`replay_verdict.criteria`).

# %%
fl_verdict = replay_verdict.criteria(fl_replayed)
results["flip_learning"] = {
    "smoke": smoke, "gait": flip_gait, "seeds": seeds, "held_out_seeds": held_out_seeds,
    "check_seeds": check_seeds, "rate_seeds": rate_seeds,
    **LEARNING.described(closed_learn=False, learning_flip=flip_s),
    "flip_plans": flip_plans,
    "check": {"table": io.records(plan_table), "per_seed": io.records(per_seed)},
    "chosen_plan": chosen_plan,
    "free_run": {"per_seed": io.records(fl_free[FREE_COLS[1:]])},
    "flip": {"per_seed": io.records(fl_flips[FLIP_COLS])},
    "counts_beside_closed_learning": io.records(fl_counts),
    "rates": io.records(fl_rates),
    "pushes": {"around_the_cycle": io.records(fl_around),
               "push_starts_s": [t.disturbances[0]["start_s"] for t in push_tests(flip_gait)]},
    "sensors_cut": io.records(fl_cut[["seed", "status", "passes", "freq_err_rel", "nrmse",
                                      "distance_ratio"]]),
    "verdict": io.records(fl_verdict.reset_index()),
    "total_wall_s": time.perf_counter() - t_part,
}
io.write_json(RES / "10_walk_disturbances.json", results)
# the tidy table: one row per condition, seed and test of the replays each part's verdict
# counts (pandas: io.read_tidy("10_walk_disturbances"))
io.write_tidy(RES / "10_walk_disturbances.csv", replay_verdict.tidy({
    "the paper's learning": (pw_replayed, ["sensors", "seed_set"]),
    "learning on at F = 1": (cl_replayed, ["gait", "seed_set"]),
    "learning through flips": (fl_replayed, ["seed_set"])}))
print(f"wrote {io.shown(RES / '10_walk_disturbances.json')} "
      f"({time.perf_counter() - t_start:.0f} s in all)")
fl_verdict

# %% [markdown]
# **With the knees, the push walk learned through flips meets issue #5's criteria.**
# Measured at commit c398dd9 (former notebook 15): free run as stated in 4 of 5 seeds (0-4)
# and 4 of 5 held-out (25 of 30 over three seed sets); the gait back within 5 cycles after
# the flip in 5 of 5 and 5 of 5 (29 of 30), after the push at each of 8 points of its cycle
# in 5 of 5 in both sets (with the robot upright too at 8 and 7 of 8 points in at least 4 of
# 5). With the sensors cut, no gait survives. The bound with the knees still misses the free
# run (section 5: 14 of 30) and the push over part of its cycle; `studies/11_knee_bound`
# and `studies/12_bound_push` take it up.
#
# ## 10 · Verdict
#
# Every number measured at commit c398dd9 (former notebooks 13-15); sensors on the knees
# but where stated; controllers replayed from home; seeds 0-4 / held-out 10-14 (/ 30 seeds:
# those and 200-219).
#
# | claim | setup | result | deviation | figure |
# |---|---|---|---|---|
# | A searched walk holds the push anywhere in its cycle, open loop | push-aware CMA-ES from the refined walk (3 seeds, 30 generations; pushes at 6 points, 30 s unpushed, knee read); the rule of section 2 | `walking-push.json` (seed 2): up after the push at 24 of 24 points (refined walk 9), 0 of 16 falls under 6° of command noise; slow: 2.3 m along x in 30 s | the paper's fitness is the distance walked; the target low-passed at 2 Hz; seventh search run (six before: FINDINGS) | `10_search.png`, `10_loop_check.png` |
# | Learned as the paper learns, it meets issue #5's criteria | `tuned+lp3+s2`, 300 populations, 40 s + 120 s ramp | no: free run 1 of 5 / 2 of 5 (the readouts 0.5-1.0 % off in frequency); push back at 8 of 8 / 7 of 8 points (77 of 80 pushes); flip 3 of 5; hips: free run 2 / 1 of 5 | loop filters and target low-pass of `studies/09_free_run` | `10_push_walk_around.png` |
# | Learning on at F = 1 fixes the knees' timing | + 20 s of RLS at F = 1 after the ramp (chosen among 0-80 s on seeds 100-104) | walk: free run 5 of 5 / 4 of 5, 23 of 30 (0.77, 0.59-0.88); push 8 of 8 points in both sets; flip 3 of 5 (check seeds 0-2 of 5 at every length). Bound: 14 of 30 (9 without) | learning past the paper's schedule | `10_closed_learn_length.png`, `10_free_run_timing.png`, `10_closed_push_around.png` |
# | Learning through flips brings the walk back from the flip | + three 3 s flips in 60 s at F = 1 (plan chosen on seeds 100-104) | flip 5 of 5 / 5 of 5, 29 of 30 (0.97, 0.83-0.99); free run 4 of 5 / 4 of 5, 25 of 30 (0.83, 0.66-0.93); push 8 of 8 points in both sets; sensors cut: no gait | flips while learning, past the paper's schedule | `10_flip_plans.png`, `10_learning_flip.png`, `10_flip_recovery.png` |
# | **Issue #5's disturbance criteria with the knees** | the three above together | **met** (free run 4 of 5, flip 5 of 5, push at 8 of 8 points, on seeds 0-4 and held-out) | each of the above, stated | |
