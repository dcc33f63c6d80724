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
# # 20 · A bound searched with pushes in several cycles (beyond the paper)
#
# With the knees as sensors and the sensor DC at x1.2 (notebook 18) notebook 16's second
# search's bound meets issue #5's criteria but one: after notebook 05's push (20 N sideways
# for 0.2 s, 3 s into the free run, 7.00 s from home) its gait comes back in 3 of 5 seeds
# (0-4). Notebook 19 found why: the bound's own target, played open loop, falls after that
# push, and after a push about the start of its cycle in 6 of 8 cycles. Its search pushed
# each individual in one cycle (the first from 7 s since home, 7.64 s), where the target
# stands at every point. Here:
#
# 1. **A third search, its pushes spread over `search_cycles` cycles** (from the first that
#    starts at or after `search_after_s` since home; `tigrillo_lib.studies.spread_push`): each
#    individual pushed at `search_points` points, one per cycle, each at its own phase, the
#    cycles and phases drawn afresh each generation; the rest of the fitness is notebook
#    16's second search's (a fall costs `search_fall_penalty_m`, an unpushed rollout of 30 s
#    along x less its drift sideways, the knee read). It starts at that search's bound, with
#    a smaller initial step (`search_sigma0`), search seeds `search_seeds`. **A second
#    search here, whose falls cost more**: the same with a fall costing
#    `heavy_fall_penalty_m` and an initial step of `heavy_sigma0`, search seeds
#    `heavy_search_seeds`.
# 2. **Each found bound's target played open loop** and pushed at `map_points` points of
#    each of notebook 19's 8 cycles, and at notebook 05's push, beside the start's.
# 3. **Which bound, chosen on check seeds 100-104**: the start and each found bound learned
#    with the knees as notebook 18 learns (x1.2), each controller replayed from home: the free
#    run, the flip, notebook 05's push and the pushes at `push_points` points of the cycle
#    from 7 s. The rule, set before this notebook ran: the most free runs passing as stated,
#    then the most seeds back after notebook 05's push, then the most points of the cycle
#    with the gait back in at least 4 of 5, then the most flips back, then the knee read.
# 4. **On the verdict seeds** 0-4, 10-14 and 200-219, replayed as notebook 18 replays: each
#    found bound that meets issue #5's three counted criteria on the check seeds (the free
#    run, notebook 05's push and the flip, each in at least 4 of 5), and the rule's choice
#    if it is a found bound (the start's verdict at x1.2 is notebooks 18 and 19's); issue
#    #5's criteria beside the start's.
#
# Disclosed: before this notebook ran, its search's evaluator was tried on the start alone
# (pushed at the start of each of the 8 cycles from 5.56 s: it fell in 6), which agrees with
# notebook 19; the first search's settings were set before any search ran and not changed
# after. The second search came after this notebook's first run had mapped the first
# search's two targets (section 2: no better than the start, both falling after notebook
# 05's push): it was run once in scratch (search seed 1) while that run went on, its target
# mapped as in section 2 (standing through notebook 05's push), and then added here, the
# rule unchanged. The first run's section 3 had meanwhile kept the start; it was stopped in
# section 4. The second run gave the second search's bound's check-seed replays: the rule
# kept the start (5 free runs passing, 3 of 5 back after notebook 05's push), the second
# search's bound meeting the three criteria (4, 5 and 5 of 5). Its section 4 replayed the
# rule's choice whatever it was (here the start, repeating notebook 18's verdict); that run
# was stopped there and section 4 changed to what it is (the start's verdict read from
# notebooks 18 and 19, the found bounds that meet the criteria on the check seeds
# replayed). The two stopped runs had replayed the start on seeds 0-4 (as notebook 18); no
# found bound had been run on the verdict seeds before this notebook's committed run, and
# nothing was chosen on them.

# %% tags=["parameters"]
smoke = False
start_gait = "data/results/gait_candidates/bounding-knee-heavy-seed1.json"  # notebook 16's
dc_factor = 1.2              # notebook 18's choice
check_seeds = [100, 101, 102, 103, 104]
seeds = [0, 1, 2, 3, 4]
held_out_seeds = [10, 11, 12, 13, 14]
rate_seeds = list(range(200, 220))
search_seeds = [1, 2]        # one search per CMA-ES seed
search_after_s = 5.5         # the pushes from the first cycle from this time since home
search_cycles = 8            # over this many cycles (5.56-11.11 s at 1.44 Hz)
search_points = 8            # pushes per individual and generation, one per cycle
search_fall_penalty_m = 50.0  # notebook 16's second search's
search_straight_s = 30.0
search_straight_weight = 1.0
search_knee_read_weight = 100.0
search_knee_read_floor = 0.03
search_generations = 20
search_popsize = 25
search_sigma0 = 0.1          # from a bound near the goal: half the second search's step
heavy_search_seeds = [1]     # a second search, its falls heavier: one per CMA-ES seed
heavy_fall_penalty_m = 200.0  # m off per fall in it
heavy_sigma0 = 0.2           # its initial step (normalised)
recover_s = 5.0              # each pushed rollout goes on this long after its cycles
cycle_after_s = [5.0, 6.0, 6.9, 8.0, 9.0, 10.0, 12.0, 14.0]  # notebook 19's cycles
map_points = 24              # section 2: each target pushed at this many points of each
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
import json
import time

import matplotlib.colors
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, plots
from tigrillo_lib.infra import checks, io, paths, stats
from tigrillo_lib.loop import LoopConfig
from tigrillo_lib.snn.reservoir import ReservoirConfig
from tigrillo_lib.studies import (
    learning_runs,
    levers,
    push_search,
    replay,
    replay_verdict,
    search_runs,
    spread_push,
)

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
# notebook 18's learning (notebook 16's, the sensor DC times dc_factor), replays and
# pushes
LEARNING = learning_runs.BOUND_LEARNING_SMOKE if smoke else learning_runs.BOUND_LEARNING
if smoke:
    check_seeds, seeds, held_out_seeds, rate_seeds = check_seeds[:1], seeds[:1], [], []
    search_seeds, search_generations, search_popsize = search_seeds[:1], 1, 4
    heavy_search_seeds = heavy_search_seeds[:1]
    search_points, search_cycles, recover_s = 2, 2, 1.0
    search_straight_s = max(LEARNING.test_s, push_search.KNEE_READ_MIN_S)
    cycle_after_s, map_points = [5.0], 2
checks.number("map_points", map_points, 1, integer=True)
for name, value in (("search_seeds", search_seeds), ("cycle_after_s", cycle_after_s),
                    ("check_seeds", check_seeds), ("seeds", seeds)):
    if not value:
        raise ValueError(f"{name} = {value!r}; allowed: at least one")
for t in cycle_after_s:
    checks.number("cycle_after_s", t, LEARNING.warmup_s)  # the pushes come in the free run
LEVER = f"dc:{dc_factor!r}"
levers.parse(LEVER)  # checked before anything runs
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
FREE, FLIP_TEST = replay.ReplayTest("free_run"), replay.ReplayTest("flip", (FLIP,))
PUSH_AT_3S = replay.ReplayTest("push_at_3s", (PUSH,))
CUT = replay.ReplayTest("sensors_cut", sensors_cut=True)
LITERAL_S = LEARNING.warmup_s + PUSH["start_s"]  # notebook 05's push, since home
CAND_DIR = RES / "gait_candidates"
FREE_COLS = ["bound", "seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
             "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]
PUSH_COLS = ["bound", "seed_set", "seed", "test", "status", "cycles_to_recover",
             "recovered_5_cycles", "recovered_upright", "upright_end"]
t_start = time.perf_counter()


def replayed(path, set_seeds, tests):
    """The controllers of the gait in the file ``path`` learned on ``set_seeds`` (notebook
    18's learning) replayed from home under ``tests``."""
    exp = LEARNING.experiment(str(paths.resolve(path)), lever=LEVER)
    return LEARNING.replayed(exp, set_seeds, tests)


# %% [markdown]
# ## 1 · The search with its pushes spread over several cycles
#
# Each search is cached on its settings, the start's fingerprint and
# `spread_push.VERSION` (which holds the versions of what it runs); an interrupted one resumes from its checkpoint.

# %%
start_path = experiments.gait_file(start_gait, "start_gait")
start = gaits.load_gait(start_path)
FREQ_HZ = start.params.frequency_hz
TRIALS = search_runs.push_trials(
    PUSH, kind=spread_push.SpreadPushTrials, after_s=search_after_s, cycles=search_cycles,
    points=search_points, recover_s=recover_s, fall_penalty_m=search_fall_penalty_m,
    target_lowpass_hz=LEARNING.target_lowpass_hz, straight_s=search_straight_s,
    straight_weight=search_straight_weight, knee_read_weight=search_knee_read_weight,
    knee_read_floor=search_knee_read_floor)
print(f"pushes in the {search_cycles} cycles from {TRIALS.start_s(0.0, FREQ_HZ):.3f} s to "
      f"{TRIALS.start_s(0.0, FREQ_HZ) + search_cycles / FREQ_HZ:.3f} s since home; each "
      f"rollout {TRIALS.rollout_s(FREQ_HZ):.2f} s")
# the second search: the same but for the cost of a fall and the initial step
HEAVY = dataclasses.replace(TRIALS, fall_penalty_m=heavy_fall_penalty_m)
# search -> (its candidates' name prefix, trials, initial step, CMA-ES seeds)
SEARCHES = {"first": ("", TRIALS, search_sigma0, search_seeds),
            "heavy": ("heavy-", HEAVY, heavy_sigma0, heavy_search_seeds)}
# candidate name -> (the search's result, its trials, which search)
searches = search_runs.cached_searches(
    start_path, SEARCHES, name="bounding-knee-spread", generations=search_generations,
    popsize=search_popsize, label=lambda tr: f"a fall {tr.fall_penalty_m:g} m, ")
# the start scored as each search scores (at the points its parameters fix)
start_eval = {kind: search_runs.start_scores(start, trials)
              for kind, (_, trials, _, _) in SEARCHES.items()}
search_table = search_runs.search_table(start_path.stem, SEARCHES, start_eval, searches)
search_table.round(3)

# %%
fig, axes = plt.subplots(1, len(SEARCHES), figsize=(5 * len(SEARCHES), 3.4),
                         constrained_layout=True, squeeze=False)
for ax, (kind, (_, tr, _, _)) in zip(axes[0], SEARCHES.items(), strict=True):
    plots.search_progress(ax, {n: r for n, (r, _, k) in searches.items() if k == kind},
                          start_eval[kind]["fitness"], f"{start_path.stem} (the start)")
    ax.set(xlabel="generation", ylabel=f"fitness (m; a fall costs {tr.fall_penalty_m:g} m)")
    ax.set_title(f"{tr.points} pushes of {tr.force_N[1]:g} N over {tr.cycles} cycles",
                 fontsize=8)
    ax.legend(fontsize=6)
plots.savefig(fig, FIG / "20_search.png")

# %% [markdown]
# **In the committed run.** Each search's best so far rose to 9.9 and 9.8 m (the first
# search, a fall costing 50 m) and 8.4 m (the second, 200 m), but the best of a generation is
# scored at that generation's draw of pushes, a lucky draw: at the points their own
# parameters fix, each found bound falls after 1 of its 8 pushes, as the start does. The
# first search's two bounds go further unpushed (11.5 and 11.2 m along x in 30 s, the start
# 9.5 m) and read a little worse from the knees (0.042 and 0.043, the start 0.038): with a
# fall at 50 m the search traded on distance. The second search's bound goes 8.6 m, reads
# at 0.032 (the best of the four) and scores -16.8 m at its points, the start -16.9 m: eight
# pushes a call do not tell them apart. Its front stroke is smaller and shorter (amplitude
# 23°, duty 0.28; the start 29°, 0.38), its hind stroke the start's (121°, duty 0.15), its
# hind pair 80° after the front (the start 63°). The first search's two took 10.7 and 9.7
# min on 2 cores, the second 12.5 min (run beside another job).

# %% [markdown]
# ## 2 · Each target played open loop, pushed in notebook 19's cycles
#
# The taught target (the CPG low-passed at 2 Hz) played from home in the loop with F = 0 (a
# small network that does not act: notebooks 16 and 19's check), pushed once per run at each
# of `map_points` points of each cycle and at notebook 05's push; a run falls where the torso
# tips more than 60° from upright after the push.

# %%
candidates = {start_path.stem: (start, start_path)}  # name -> (gait, its file)
for name, (r, tr, _) in searches.items():
    g = gaits.gait_from_search(r, name=name)
    g = dataclasses.replace(g, evaluation={
        **g.evaluation, "search_kind": "spread_push", "searched_from": io.shown(start_path),
        "push_trials": dataclasses.asdict(tr)})
    candidates[name] = (g, gaits.save_gait(CAND_DIR / f"{name}.json", g))
params = pd.DataFrame({n: dataclasses.asdict(g.params) for n, (g, _) in candidates.items()}
                      ).drop(["gait"])
params

# %%
PLAY = LoopConfig(reservoir=ReservoirConfig(n_populations=8, neurons_per_population=10,
                                            neurons_per_input=8))
PHASES = np.arange(map_points) / map_points
LITERAL_PHASE = LITERAL_S * FREQ_HZ % 1.0  # every search keeps the frequency


def trials(after_s):
    """Notebook 05's push in the first cycle from ``after_s`` since home (notebook 19's)."""
    return search_runs.push_trials(PUSH, after_s=after_s, recover_s=recover_s,
                                   target_lowpass_hz=LEARNING.target_lowpass_hz)


def open_map(g):
    """``g``'s target pushed open loop at each point of each cycle: a row per push."""
    return pd.concat([push_search.loop_push_sweep(g, PHASES, PLAY, trials(after)).assign(
        cycle_start_s=round(trials(after).start_s(0.0, FREQ_HZ), 3)) for after in cycle_after_s],
        ignore_index=True)


literal_cycle_after = (LITERAL_S - LITERAL_PHASE / FREQ_HZ) - 1e-6  # its cycle's start
maps, literal_open = {}, {}
for name, (g, _) in tqdm(candidates.items(), desc="targets"):
    maps[name] = open_map(g)
    literal_open[name] = push_search.loop_push_sweep(g, [LITERAL_PHASE], PLAY,
                                                     trials(literal_cycle_after)).iloc[0]
open_table = pd.DataFrame({name: {
    **{f"{c:.3f}": int(d["upright"].sum()) for c, d in m.groupby("cycle_start_s")},
    "up (all cycles)": int(m["upright"].sum()), "of": len(m),
    "notebook 05's push: least uprightness": float(literal_open[name]["upright_min_after"]),
    "notebook 05's push: up": bool(literal_open[name]["upright"])}
    for name, m in maps.items()}).T
print(f"notebook 05's push: {LITERAL_S:g} s from home, {LITERAL_PHASE:.3f} of the cycle; "
      f"columns: the cycle's start (s from home), points of {map_points} up")
open_table

# %%
fig, axes = plt.subplots(1, len(maps), figsize=(4.6 * len(maps), 3.4), constrained_layout=True,
                         squeeze=False)
norm = matplotlib.colors.TwoSlopeNorm(vmin=-1.0, vcenter=experiments.UPRIGHT_MIN, vmax=1.0)
for ax, (name, m) in zip(axes[0], maps.items(), strict=True):
    grid = m.pivot(index="cycle_start_s", columns="phase", values="upright_min_after")
    im = ax.imshow(grid.to_numpy(), aspect="auto", cmap="RdYlGn", norm=norm,  # red: falls
                   extent=(-0.5 / map_points, 1 - 0.5 / map_points, len(grid) - 0.5, -0.5))
    ax.set_yticks(range(len(grid)), [f"{c:.2f}" for c in grid.index])
    ax.axvline(LITERAL_PHASE, color="k", ls="--", lw=0.8, label="notebook 05's push")
    ax.set(xlabel="phase of the target's cycle at the push",
           title=f"{name}: {int(m['upright'].sum())} of {len(m)} up")
    ax.title.set_fontsize(8)
axes[0][0].set_ylabel("the cycle's start (s from home)")
axes[0][0].legend(fontsize=7, loc="lower right")
fig.colorbar(im, ax=axes[0].tolist(), shrink=0.8, label="least uprightness after the push")
plots.savefig(fig, FIG / "20_open_map.png")

# %% [markdown]
# **In the committed run** the start's map is notebook 19's to the point (175 of 192 up,
# falling after notebook 05's push). The first search's bounds stand no better: search seed
# 1's loses the span at 0.58-0.62 but falls about the start of the cycle (0.0-0.12) in 7 of
# the 8 cycles (173 of 192), seed 2's falls more (157); both fall after notebook 05's push.
# **The second search's bound stands at 182 of 192, and through notebook 05's push** (least
# uprightness 0.92); it falls only about the start of the cycle (0.96-0.08 of it), at 1-4
# points in 5 of the 8 cycles, at one in each of the two beyond the span its search pushed
# in (from 12.5 and 14.6 s). So a heavier fall cost, with the pushes over several cycles,
# moved the margin where the lighter did not; it did not remove the span about the start of
# the cycle.

# %% [markdown]
# ## 3 · Which bound: chosen on check seeds 100-104
#
# Each bound learned with the knees as notebook 18 learns it (x1.2) on the check seeds, each
# controller replayed from home (4 s of the target, then 30 s free): free, with the flip,
# with notebook 05's push, and pushed at each of `push_points` points of the cycle from 7 s.

# %%
PUSH_TESTS = LEARNING.push_tests(PUSH, FREQ_HZ)
CHECK_TESTS = [FREE, FLIP_TEST, PUSH_AT_3S, *PUSH_TESTS]
check = pd.concat([replayed(path, check_seeds, CHECK_TESTS).assign(bound=name)
                   for name, (_, path) in tqdm(candidates.items(), desc="bounds")],
                  ignore_index=True)
check_verdict = replay_verdict.criteria(check, by=["bound"])
c_literal = check[check["test"] == PUSH_AT_3S.name]
check_verdict["push_at_3s_back"] = c_literal.groupby("bound")["recovered_5_cycles"].apply(
    lambda s: int(s.eq(True).sum()))
knee_read = {start_path.stem: start_eval["first"]["straight_knee_read_nrmse"],
             **{n: r.best_evaluation["straight_knee_read_nrmse"]
                for n, (r, _, _) in searches.items()}}
check_verdict["knee_read"] = [knee_read[b] for b in check_verdict.index]
c_free = experiments.with_passes(check[check["test"] == "free_run"])
check_verdict = check_verdict.join(replay_verdict.free_run_spread(c_free, "bound"))
ranked = list(check_verdict.sort_values(
    ["free_run_passes", "push_at_3s_back", "points_back", "flip_back", "knee_read"],
    ascending=[False, False, False, False, True], kind="stable").index)
chosen = ranked[0]
print(f"ranked: {ranked}; chosen: {chosen}")
check_verdict[["n", "free_run_passes", "push_at_3s_back", "points_back", "pushes_back",
               "pushes", "flip_back", "knee_read", "freq_err_median", "nrmse_max",
               "nrmse_windowed_median"]].round(4)

# %%
c_push = replay_verdict.push_rows(check)
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True)
plots.candidates_replayed(axes, c_free, c_push, "bound", chosen, experiments.NRMSE_MAX)
axes[0].set_xticks(range(len(candidates)),
                   [n.removeprefix("bounding-knee-") for n in candidates], fontsize=7)
axes[1].axhline(0.8, color="k", ls=":", lw=0.8)
axes[1].axvline(LITERAL_PHASE, color="0.5", ls="--", lw=0.8,
                label="notebook 05's push's phase")
axes[1].set(xlabel="phase of the target's cycle at the push",
            ylabel="share of seeds: gait back\nwithin 5 cycles", ylim=(-0.05, 1.05))
axes[1].legend(fontsize=7)
fig.suptitle(f"Each bound learned with the knees (x{dc_factor:g} DC), check seeds "
             f"{check_seeds[0]}-{check_seeds[-1]}, replayed from home", fontsize=9)
plots.savefig(fig, FIG / "20_check.png")

# %% [markdown]
# **In the committed run.** The start (as notebook 18 learns it, here on the check seeds):
# free run 5 of 5, notebook 05's push 3 of 5, the gait back at all 8 points (40 of 40), flip
# 5 of 5. The first search's bounds: seed 1's free run 3 of 5 (one-lag NRMSE 0.38 and 0.41 in
# the misses), notebook 05's push 4 of 5; seed 2's free run 5 of 5 but notebook 05's push 0
# of 5 and 35 of 40 pushes back. **The second search's bound: free run 4 of 5** (its miss
# at a one-lag NRMSE of 0.45), **notebook 05's push 5 of 5**, the gait back at all 8 points
# (39 of 40), flip 5 of 5. The rule, the free run first, keeps the start; the second
# search's bound is the one that meets the three counted criteria on the check seeds, and
# section 4 replays it on the verdict seeds.

# %% [markdown]
# ## 4 · On the verdict seeds
#
# Learned on seeds 0-4, the held-out seeds 10-14 and seeds 200-219 (in batches of
# `rate_batch`), each controller replayed from home as notebook 18 replays, with notebook
# 05's push in every set: each found bound that meets issue #5's criteria on the check seeds
# (the free run as stated, notebook 05's push and the flip, each back or passing in at
# least 80 % of them), and the rule's choice if it is a found bound; if none, the rule's
# choice. Beside them, the start at x1.2 from notebooks 18 and 19's results.

# %%
cv = check_verdict
meets = list(cv.index[(cv["free_run_passes"] >= 0.8 * cv["n"])
                      & (cv["push_at_3s_back"] >= 0.8 * cv["n"])
                      & (cv["flip_back"] >= 0.8 * cv["n"])])
VERDICT_BOUNDS = [b for b in candidates if b != start_path.stem
                  and (b in meets or b == chosen)] or [chosen]
print(f"meet the criteria on the check seeds: {meets}; replayed on the verdict seeds: "
      f"{VERDICT_BOUNDS}")
sets = {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [FREE, FLIP_TEST, CUT, PUSH_AT_3S,
                                                  *PUSH_TESTS]),
        **({"held-out": (held_out_seeds, [FREE, FLIP_TEST, PUSH_AT_3S, *PUSH_TESTS])}
           if held_out_seeds else {}),
        **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": (rate_seeds,
                                                        [FREE, FLIP_TEST, PUSH_AT_3S])}
           if rate_seeds else {})}
verdict_runs = pd.concat([replayed(candidates[b][1], set_seeds, tests).assign(
    bound=b, seed_set=set_name)
    for b in VERDICT_BOUNDS
    for set_name, (set_seeds, tests) in tqdm(sets.items(), desc=f"{b}: seed sets")],
    ignore_index=True)
free = experiments.with_passes(verdict_runs[verdict_runs["test"] == "free_run"])
flips = verdict_runs[verdict_runs["test"] == "flip"]
literal = verdict_runs[verdict_runs["test"] == PUSH_AT_3S.name]
literal = literal.assign(back=literal["recovered_5_cycles"].eq(True))  # NaN: not back
free[FREE_COLS].round(3)

# %%
BY = ["bound", "seed_set"]
rates = pd.concat([
    stats.pass_rates(free, BY, ["passes"]).assign(reading="free run passes as stated"),
    stats.pass_rates(free.assign(seed_set="all"), BY, ["passes"]).assign(
        reading="free run passes as stated"),
    stats.pass_rates(literal, BY, ["back"]).assign(
        reading="back within 5 cycles of notebook 05's push"),
    stats.pass_rates(literal.assign(seed_set="all"), BY, ["back"]).assign(
        reading="back within 5 cycles of notebook 05's push")], ignore_index=True)
verdict = replay_verdict.criteria(verdict_runs, by=BY)
verdict["push_at_3s_back"] = literal.groupby(BY)["back"].sum().astype("Int64")
nb18_path, nb19_path = RES / "18_sensor_dc.json", RES / "19_push_margin.json"
start_verdict = None
if nb18_path.exists() and nb19_path.exists():  # the start at x1.2 (notebooks 18 and 19)
    v18 = pd.DataFrame(json.loads(nb18_path.read_text())["verdict"])
    v18 = v18[v18["dc_factor"] == dc_factor].drop(columns="dc_factor").set_index("seed_set")
    l19 = pd.DataFrame(json.loads(nb19_path.read_text())["literal_verdict"]["per_seed"])
    l19 = l19[l19["dc_factor"] == dc_factor]
    start_verdict = v18.assign(push_at_3s_back=l19.groupby("seed_set")["back"].sum())
verdict

# %%
start_verdict

# %%
around = replay_verdict.around_the_cycle(verdict_runs, by=BY)
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6), constrained_layout=True)
for i, ((b, set_name), d) in enumerate(around.groupby(BY, sort=False)):
    axes[0].plot(d["phase"], d["recovered_5_cycles"] / d["n"], "o-", color=f"C{i}",
                 label=f"{b.removeprefix('bounding-knee-')}, {set_name}")
axes[0].axhline(0.8, color="k", ls=":", lw=0.8)
axes[0].axvline(LITERAL_PHASE, color="0.5", ls="--", lw=0.8, label="notebook 05's push")
axes[0].set(xlabel="phase of the target's cycle at the push", ylim=(-0.05, 1.05),
            ylabel="share of seeds: gait back\nwithin 5 cycles of the push",
            title=f"pushed in the cycle from {LEARNING.push_after_s:g} s")
axes[0].legend(fontsize=7)
for j, (reading, d) in enumerate(rates.groupby("reading", sort=False)):
    x = np.arange(len(d)) + 0.15 * (2 * j - 1)
    axes[1].errorbar(x, d["rate"], yerr=[d["rate"] - d["ci_low"], d["ci_high"] - d["rate"]],
                     fmt="o", capsize=4, label=reading)
    axes[1].set_xticks(np.arange(len(d)), [
        f"{b.removeprefix('bounding-knee-')}\n{n}" for b, n in zip(d["bound"], d["seed_set"],
                                                                    strict=True)], fontsize=6)
axes[1].axhline(0.8, color="k", ls=":", lw=0.8, label="4 of 5")
axes[1].set(ylabel="share of seeds (95 % interval)", ylim=(0, 1.05))
axes[1].legend(fontsize=7)
fig.suptitle(f"Learned with the knees (x{dc_factor:g} DC), replayed from home", fontsize=9)
plots.savefig(fig, FIG / "20_verdict.png")

# %% [markdown]
# **In the committed run** one found bound met the criteria on the check seeds, the second
# search's, and is replayed here. On seeds 0-4, learned with the knees at x1.2: **the free
# run passes as stated in 4 of 5, the gait is back after notebook 05's push in 5 of 5 and
# after the flip in 5 of 5** (within 1.5 cycles), and back after the push at all 8 points of
# the cycle (39 of 40); held-out 4, 5 and 5 of 5 (40 of 40 around the cycle); seeds 200-219
# 16, 17 and 20 of 20. **Issue #5's criteria for the bound with the knees are met on its
# seeds**, and on the held-out ones. Sensors cut, no free run passes (0 of 5).
#
# Over all 30 seeds the counts are draws from rates, and the rates are not all better than
# the start's (notebooks 18 and 19, the same seeds and learning): free run 24 of 30 (0.80,
# 95 % interval 0.63-0.90; at that rate five seeds give 4 or more with probability 0.74;
# the start 27 of 30), notebook 05's push 27 of 30 (0.90, 0.74-0.97; 0.92; the start 27 of
# 30 too), the flip 30 of 30 (the start 30 of 30). Every free-run miss (seeds 2, 10, 200,
# 214, 215, 219) is the one-lag NRMSE alone (0.36-0.45), the frequency within 0.6 %, the
# windowed NRMSE at most 0.11, the phases within 1.2°, the distance 0.80-0.89 of the target's
# open loop; the three seeds not back after notebook 05's push (203, 206, 210) end on their
# side. So the bound whose target stands through that push takes seeds 0-4 from 3 to 5 of 5
# there, but its controllers come back from the push at the start's rate over 30 seeds,
# and their free runs pass a little less often: where the target stands, the controllers
# still fall in one seed in ten.

# %%
out = {
    "smoke": smoke, "start_gait": io.shown(start_path), "dc_factor": dc_factor,
    "check_seeds": check_seeds, "seeds": seeds, "held_out_seeds": held_out_seeds,
    "rate_seeds": rate_seeds,
    **LEARNING.described(recover=recover_s),
    "search": {kind: {"trials": dataclasses.asdict(tr), "sigma0": sigma0, "seeds": seeds_}
               for kind, (_, tr, sigma0, seeds_) in SEARCHES.items()}
              | {"generations": search_generations, "popsize": search_popsize,
                 "table": io.records(search_table)},
    "candidates": {n: io.shown(p) for n, (_, p) in candidates.items()},
    "open_loop": {"table": io.records(open_table.reset_index(names="bound")),
                  "per_push": {n: io.records(m) for n, m in maps.items()},
                  "literal": {n: {"start_s": float(v["start_s"]),
                                  "upright_min_after": float(v["upright_min_after"]),
                                  "upright": bool(v["upright"])}
                              for n, v in literal_open.items()}},
    "check": {"verdict": io.records(check_verdict.reset_index()), "ranked": ranked,
              "chosen": chosen,
              "free_run": io.records(c_free[[c for c in FREE_COLS if c != "seed_set"]]),
              "push_at_3s": io.records(c_literal[[c for c in PUSH_COLS if c != "seed_set"]])},
    "push": {**PUSH, "phase": LITERAL_PHASE, "start_s_from_home": LITERAL_S},
    "meets_on_check_seeds": meets, "verdict_bounds": VERDICT_BOUNDS,
    "verdict": io.records(verdict.reset_index()),
    "start_verdict": None if start_verdict is None else io.records(start_verdict.reset_index()),
    "rates": io.records(rates),
    "free_run": io.records(free[FREE_COLS]),
    "flip": io.records(flips[[c for c in PUSH_COLS if c != "test"]]),
    "push_at_3s": io.records(literal[PUSH_COLS]),
    "pushes_around_the_cycle": io.records(around),
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "20_spread_push.json", out)
verdict
