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
# # 12 · The knee-read bound and notebook 05's push (beyond the paper)
#
# **The question.** With the knees as sensors and the sensor DC at x1.2 (`studies/11_knee_bound`)
# the bound of that study's second search meets issue #5's criteria but one: after notebook
# 05's push (20 N sideways for 0.2 s, 3 s into the free run, 7.00 s from home, at 0.08 of the
# target's cycle) its gait comes back in 3 of 5 seeds (0-4), 5 of 5 held-out; the robot ends
# on its side. Can that bound also stand through notebook 05's push and meet issue #5's
# criteria?
#
# **The answer** (measured at commit c398dd9, former notebooks 19 and 20). Not that bound:
# notebook 05's push lands where its own target, played open loop, falls (after a push about
# the start of its cycle in 6 of 8 cycles, and after notebook 05's push itself); its x1.2
# controllers come back from that push in **27 of 30 seeds (0.90, 95 % interval 0.74-0.97)**,
# seeds 0-4's 3 of 5 a low draw. Its search had pushed each individual in one cycle, where the
# target stands. **A search whose pushes are spread over 8 cycles and whose falls cost 200 m
# found a bound whose target stands through notebook 05's push** (182 of 192 pushes open
# loop). Learned at x1.2 it **meets issue #5's criteria on seeds 0-4** (free run as stated 4 of
# 5, notebook 05's push 5 of 5, the flip 5 of 5, the push back at all 8 points of the cycle)
# and on the held-out seeds (4, 5 and 5 of 5). Over all 30 seeds its rates are not all better
# than the first bound's: free run 24 of 30 (0.80, 0.63-0.90; the first bound 27), notebook
# 05's push 27 of 30 (the first bound 27), the flip 30 of 30 (30). Where the target stands,
# the controllers still fall in one seed in ten.
#
# The sections:
#
# 1. **The bound's target played open loop** (F = 0 from home, `studies/11_knee_bound`'s
#    check) and pushed at `points` points of each of several cycles (the first from each of
#    `cycle_after_s` since home), and once at notebook 05's push itself.
# 2. **The x1.2 controllers on check seeds 100-104** (`studies/11_knee_bound`'s learning at
#    the sensor DC x1.2), replayed from home and pushed in the same cycles at the points
#    `replay_points` (about the start of the cycle, where they fall), beside the target at the
#    same pushes.
# 3. **Notebook 05's push on all 30 verdict seeds** (seeds 0-4, the held-out 10-14 and
#    200-219), at x1.2 and at the preset's DC: a rate, with its interval, where five seeds
#    give a count.
# 4. **A search with its pushes spread over `search_cycles` cycles** (from the first that
#    starts at or after `search_after_s` since home; `tigrillo_lib.studies.spread_push`): each
#    individual pushed at `search_points` points, one per cycle, each at its own phase, the
#    cycles and phases drawn afresh each generation; the rest of the fitness is
#    `studies/11_knee_bound`'s second search's (a fall costs `search_fall_penalty_m`, an
#    unpushed rollout of 30 s along x less its drift sideways, the knee read). It starts at
#    that search's bound (the bound of sections 1-3), with a smaller initial step
#    (`search_sigma0`), search seeds `search_seeds`. **A second search here, whose falls cost
#    more**: the same with a fall costing `heavy_fall_penalty_m` and an initial step of
#    `heavy_sigma0`, search seeds `heavy_search_seeds`.
# 5. **Each found bound's target played open loop** and pushed as in section 1, beside the
#    start's.
# 6. **Which bound, chosen on check seeds 100-104**: the start and each found bound learned
#    with the knees at x1.2, each controller replayed from home: the free run, the flip,
#    notebook 05's push and the pushes at the protocol's 8 points (`LEARNING.push_points`)
#    of the cycle from 7 s. The rule, set before this section first ran: the most free runs
#    passing as stated, then the most seeds back after notebook 05's push, then the most
#    points of the cycle with the gait back in at least 4 of 5, then the most flips back,
#    then the knee read.
# 7. **On the verdict seeds** 0-4, 10-14 and 200-219: each found bound that meets issue #5's
#    three counted criteria on the check seeds (the free run, notebook 05's push and the flip,
#    each in at least 4 of 5), and the rule's choice if it is a found bound; issue #5's
#    criteria beside the start's (from `studies/11_knee_bound`'s results and section 3).
#
# A lever tried on the start and dropped, learning through pushes, is in `FINDINGS.md` §2.
#
# Disclosed: sections 1 and 2 were first run in scratch (section 2 on the check seeds only and
# without the cycle from 6.9 s); what they found set the question of sections 4-7. Section 3's
# seeds 200-219 had not been pushed before. Before section 4 ran, its search's evaluator was
# tried on the start alone (pushed at the start of each of the 8 cycles from 5.56 s: it fell
# in 6), which agrees with section 1; the first search's settings were set before any search
# ran and not changed after. The second search came after a first run of these sections had
# mapped the first search's two targets (section 5: no better than the start, both falling
# after notebook 05's push): it was run once in scratch (search seed 1) while that run went
# on, its target mapped as in section 5 (standing through notebook 05's push), and then added,
# the rule unchanged. The first run's section 6 had meanwhile kept the start; it was stopped in
# section 7. The second run gave the second search's bound's check-seed replays: the rule kept
# the start (5 free runs passing, 3 of 5 back after notebook 05's push), the second search's
# bound meeting the three criteria (4, 5 and 5 of 5). Its section 7 replayed the rule's choice
# whatever it was (there the start, repeating `studies/11_knee_bound`'s verdict); that run was
# stopped there and section 7 changed to what it is (the start's verdict read from
# `studies/11_knee_bound` and section 3, the found bounds that meet the criteria on the check
# seeds replayed). The two stopped runs had replayed the start on seeds 0-4; no found bound
# had been run on the verdict seeds before the run measured at commit c398dd9, and nothing
# was chosen on them.

# %% tags=["parameters"]
smoke = False
gait = "data/results/gait_candidates/bounding-knee-heavy-seed1.json"  # studies/11's second
dc_factor = 1.2              # studies/11_knee_bound's choice of the sensor DC
check_seeds = [100, 101, 102, 103, 104]
seeds = [0, 1, 2, 3, 4]
held_out_seeds = [10, 11, 12, 13, 14]
rate_seeds = list(range(200, 220))
cycle_after_s = [5.0, 6.0, 6.9, 8.0, 9.0, 10.0, 12.0, 14.0]  # the first cycle from each (s)
points = 24                  # sections 1 and 5: each target pushed at this many points of each
replay_points = [0, 1, 2]    # section 2: of them, these (0, 1/24, 1/12 of the cycle)
recover_s = 5.0              # each pushed run goes on this long after its push (its cycles)
search_seeds = [1, 2]        # section 4: one search per CMA-ES seed
search_after_s = 5.5         # the pushes from the first cycle from this time since home
search_cycles = 8            # over this many cycles (5.56-11.11 s at 1.44 Hz)
search_points = 8            # pushes per individual and generation, one per cycle
search_fall_penalty_m = 50.0  # studies/11_knee_bound's second search's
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
gaits_dir = "data/gaits"     # section 7 writes the bound notebook 05's best protocol learns
figures_dir = "figures"
results_dir = "data/results"

# %%
import dataclasses
import json
import time

import matplotlib.colors
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, plots
from tigrillo_lib.infra import checks, io, notebook, paths, stats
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

FIG, RES = notebook.setup(figures_dir, results_dir)
# the bound notebook 05 learns is written to gaits_dir; a smoke run writes it beside its results
GAITS_OUT = RES / "gaits" if smoke else paths.resolve(gaits_dir)
# studies/11_knee_bound's learning of the bound (its sensor DC times dc_factor), its replays
# and pushes
LEARNING = learning_runs.BOUND_LEARNING_SMOKE if smoke else learning_runs.BOUND_LEARNING
if smoke:
    check_seeds, seeds, held_out_seeds, rate_seeds = check_seeds[:1], seeds[:1], [], []
    cycle_after_s, points, replay_points, recover_s = [5.0], 2, [0], 1.0
    search_seeds, search_generations, search_popsize = search_seeds[:1], 1, 4
    heavy_search_seeds = heavy_search_seeds[:1]
    search_points, search_cycles = 2, 2
    search_straight_s = max(LEARNING.test_s, push_search.KNEE_READ_MIN_S)
checks.number("points", points, 1, integer=True)
checks.number("recover_s", recover_s, 0.0, strict=True)
for name, value in (("cycle_after_s", cycle_after_s), ("replay_points", replay_points),
                    ("search_seeds", search_seeds), ("check_seeds", check_seeds),
                    ("seeds", seeds)):
    if not value:
        raise ValueError(f"{name} = {value!r}; allowed: at least one")
for k in replay_points:
    if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < points:
        raise ValueError(f"replay_points has {k!r}; allowed: whole numbers 0 to {points - 1} "
                         f"(points = {points})")
for t in cycle_after_s:
    checks.number("cycle_after_s", t, LEARNING.warmup_s)  # the pushes come in the free run
LEVER = f"dc:{dc_factor!r}"
levers.parse(LEVER)  # checked before anything runs
start_path = experiments.gait_file(gait, "gait")
GAIT = str(paths.resolve(gait))  # studies/11 keys its learning on the file's absolute path
START = gaits.load_gait(start_path)
FREQ_HZ = START.params.frequency_hz  # every search keeps the frequency
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
FREE, FLIP_TEST = replay.ReplayTest("free_run"), replay.ReplayTest("flip", (FLIP,))
PUSH_AT_3S = replay.ReplayTest("push_at_3s", (PUSH,))
CUT = replay.ReplayTest("sensors_cut", sensors_cut=True)
LITERAL_S = LEARNING.warmup_s + PUSH["start_s"]  # notebook 05's push, since home
LITERAL_PHASE = LITERAL_S * FREQ_HZ % 1.0
LITERAL_CYCLE_AFTER = (LITERAL_S - LITERAL_PHASE / FREQ_HZ) - 1e-6  # its cycle's start
PHASES = np.arange(points) / points
# the loop that plays a target open loop: a small network that does not act (F = 0)
PLAY = LoopConfig(reservoir=ReservoirConfig(n_populations=8, neurons_per_population=10,
                                            neurons_per_input=8))
CAND_DIR = RES / "gait_candidates"
t_start = time.perf_counter()


def trials(after_s):
    """Notebook 05's push in the first cycle from ``after_s`` since home
    (`studies/11_knee_bound`'s)."""
    return search_runs.push_trials(PUSH, after_s=after_s, recover_s=recover_s,
                                   target_lowpass_hz=LEARNING.target_lowpass_hz)


def cycle_start_s(after_s):
    """The start of the pushes' cycle (s since home, to the millisecond)."""
    return round(trials(after_s).start_s(0.0, FREQ_HZ), 3)


def open_map(g):
    """``g``'s target pushed open loop at each point of each cycle: a row per push."""
    return pd.concat([push_search.loop_push_sweep(g, PHASES, PLAY, trials(after)).assign(
        cycle_start_s=cycle_start_s(after)) for after in cycle_after_s], ignore_index=True)


def open_literal(g):
    """``g``'s target pushed open loop at notebook 05's push: its row."""
    return push_search.loop_push_sweep(g, [LITERAL_PHASE], PLAY,
                                       trials(LITERAL_CYCLE_AFTER)).iloc[0]


def experiment(factor=dc_factor):
    """`studies/11_knee_bound`'s learning of the start, its sensor DC times ``factor``."""
    return LEARNING.experiment(GAIT, lever=f"dc:{factor!r}")


def replayed(path, set_seeds, tests):
    """The controllers of the gait in the file ``path`` learned on ``set_seeds``
    (`studies/11_knee_bound`'s learning at x``dc_factor``) replayed from home under ``tests``."""
    exp = LEARNING.experiment(str(paths.resolve(path)), lever=LEVER)
    return LEARNING.replayed(exp, set_seeds, tests)


# %% [markdown]
# ## 1 · The bound's target played open loop, pushed in several cycles
#
# The taught target (the CPG low-passed at 2 Hz) played from home in the loop with F = 0 (a
# small network that does not act: `studies/11_knee_bound`'s check), pushed once per run; a
# run falls where the torso tips more than 60° from upright after the push.
# `studies/11_knee_bound` pushed it in one cycle only, the first from 7 s since home
# (7.64-8.33 s), where it stood at all 24 points; notebook 05's push lands one cycle earlier.

# %%
start_map = open_map(START)
start_literal = open_literal(START)
falls = {c: push_search.falling_spans(d["phase"], d["upright"])
         for c, d in start_map.groupby("cycle_start_s")}
print(f"notebook 05's push ({start_literal['start_s']:.3f} s from home, at "
      f"{LITERAL_PHASE:.3f} of the cycle), target open loop: least uprightness after it "
      f"{start_literal['upright_min_after']:.2f}, "
      f"{'up' if start_literal['upright'] else 'falls'}")
pd.DataFrame({"up": start_map.groupby("cycle_start_s")["upright"].sum(),
              "of": start_map.groupby("cycle_start_s").size(),
              "falls over (phase spans)": pd.Series(falls)})

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 19)** the target falls after a push about the
# start of its cycle in 6 of the 8 cycles (at 0.0-0.04 or 0.0-0.08 of the cycle; in the cycle
# from 5.56 s at 0.96), and over 0.58-0.62 in two; it stands at all 24 points in the cycles
# from 8.33 s and 10.42 s, as in `studies/11_knee_bound`'s check (the cycle from 7.64 s). The
# body does not repeat itself cycle for cycle, and about the start of the cycle it is within a
# push of falling. **After notebook 05's push itself (7.00 s from home, 0.08 of the cycle) the
# target falls** (uprightness down to -0.19); pushed one loop step (20 ms) later it stands
# (0.72).

# %% [markdown]
# ## 2 · The x1.2 controllers pushed in the same cycles (check seeds)
#
# `studies/11_knee_bound`'s learning of the bound at x1.2 on the check seeds, each controller
# replayed from home (`warmup_s` of the target at F = 0, then free) and pushed once per replay
# at each of `replay_points` in each cycle; the gait back within 5 cycles as notebook 05
# measures it.

# %%
def map_tests():
    """The replays of this section: the free run, then a push at each of ``replay_points``
    in each cycle of ``cycle_after_s``, named by cycle and phase."""
    tests = [FREE]
    for after in cycle_after_s:
        pushes = replay_verdict.push_tests(PUSH, FREQ_HZ, points, after_s=after,
                                           warmup_s=LEARNING.warmup_s)
        tests += [replay.ReplayTest(f"cycle {cycle_start_s(after):.3f} s, {pushes[k].name}",
                                    pushes[k].disturbances) for k in replay_points]
    return tests


def pushed_map(runs):
    """The map's pushes: a row per seed and push, with its cycle's start and phase."""
    p = runs[runs["test"] != FREE.name].copy()
    p["cycle_start_s"] = p["test"].str.extract(r"cycle ([0-9.]+) s")[0].astype(float)
    p["phase"] = p["test"].str.extract(r"push ([0-9.]+)$")[0].astype(float)
    p["back"] = p["recovered_5_cycles"].eq(True)  # NaN: not back
    return p


(r_check,) = LEARNING.learn(experiment(), check_seeds, batch=len(check_seeds))
MAP_TESTS = map_tests()
ctrl_replays = LEARNING.replays(r_check, MAP_TESTS)
ctrl_map = pushed_map(ctrl_replays)
beside = ctrl_map.groupby(["cycle_start_s", "phase"]).agg(
    seeds=("seed", "size"), back=("back", "sum"),
    upright_end=("upright_end", lambda s: int((s >= experiments.UPRIGHT_MIN).sum()))).reset_index()
beside = beside.merge(start_map[["cycle_start_s", "phase", "upright", "upright_min_after"]].rename(
    columns={"upright": "target_up", "upright_min_after": "target_upright_min"}).assign(
    phase=lambda d: d["phase"].round(3)), on=["cycle_start_s", "phase"], how="left")
by_target = beside.groupby("target_up")[["seeds", "back"]].sum()
print("controllers' pushes back, where the target stands / falls at the same push:",
      {("stands" if k else "falls"): f"{int(v['back'])} of {int(v['seeds'])}"
       for k, v in by_target.iterrows()})
beside.round(3)

# %%
norm = matplotlib.colors.TwoSlopeNorm(vmin=-1.0, vcenter=experiments.UPRIGHT_MIN, vmax=1.0)
fig, axes = plt.subplots(1, 2, figsize=(13, 3.8), constrained_layout=True,
                         gridspec_kw={"width_ratios": [2.2, 1]})
grid = start_map.pivot(index="cycle_start_s", columns="phase", values="upright_min_after")
im = axes[0].imshow(grid.to_numpy(), aspect="auto", cmap="RdYlGn", norm=norm,  # red: falls
                    extent=(-0.5 / points, 1 - 0.5 / points, len(grid) - 0.5, -0.5))
axes[0].set_yticks(range(len(grid)), [f"{c:.2f}" for c in grid.index])
for i, c in enumerate(grid.index):
    for _, row in beside[beside["cycle_start_s"] == c].iterrows():
        axes[0].text(row["phase"], i, f"{int(row['back'])}", ha="center", va="center",
                     fontsize=7, color="k")
axes[0].axvline(LITERAL_PHASE, color="k", ls="--", lw=0.8, label="notebook 05's push")
axes[0].legend(fontsize=7, loc="lower right")
axes[0].set(xlabel="phase of the target's cycle at the push",
            ylabel="the cycle's start (s from home)",
            title="target open loop: least uprightness after the push (numbers: x1.2 "
                  f"controllers back, of {len(check_seeds)})")
fig.colorbar(im, ax=axes[0], shrink=0.8)
for up, d in beside.groupby("target_up"):
    axes[1].scatter(d["target_upright_min"], d["back"] / d["seeds"], s=18,
                    label="target stands" if up else "target falls")
axes[1].axvline(experiments.UPRIGHT_MIN, color="0.5", ls=":", lw=0.8)
axes[1].set(xlabel="target open loop: least uprightness after the same push",
            ylabel="share of check seeds: gait back", ylim=(-0.05, 1.05),
            title="the controllers against their target")
axes[1].legend(fontsize=7)
fig.suptitle("The second search's bound, pushed 20 N sideways for 0.2 s about the start of its "
             "cycle", fontsize=9)
plots.savefig(fig, FIG / "12_push_map.png", close=False)
plt.show()

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 19)** the controllers are back within 5 cycles
# after 88 of the 120 pushes; every miss ends with the robot on its side. Where their target,
# played open loop, falls after the same push they are back after 39 of 60; where it stands,
# after 49 of 60, and where it stands with a wide margin (least uprightness above 0.8, the
# cycles from 5.56, 8.33 and 10.42 s) after 37 of 45. So the controllers fall most where their
# target falls, hold two in three of the pushes that fell it, and now and then fall where it
# stands (3 of 5 back at 0.0 in the cycle from 8.33 s). The warm-up's hand-over (4 s from
# home) is not what fells them: the cycles 1.6 s and 10.6 s into the free run (11 and 10 of 15
# back) are no better than the one 3 s in (10 of 15).

# %% [markdown]
# ## 3 · Notebook 05's push on the 30 verdict seeds
#
# At x1.2 and at the preset's DC (x1): seeds 0-4 and the held-out seeds are
# `studies/11_knee_bound`'s replays of this push (from its cache), seeds 200-219 are new.

# %%
start_sets = {f"seeds {seeds[0]}-{seeds[-1]}": seeds,
              **({"held-out": held_out_seeds} if held_out_seeds else {}),
              **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": rate_seeds} if rate_seeds else {})}
FACTORS = sorted({1.0, dc_factor})
start_push = pd.concat([
    LEARNING.replays(r, [FREE, PUSH_AT_3S]).assign(dc_factor=f, seed_set=set_name)
    for f in FACTORS for set_name, set_seeds in tqdm(start_sets.items(), desc=f"x{f:g}")
    for r in LEARNING.learn(experiment(f), set_seeds)], ignore_index=True)
start_push = start_push[start_push["test"] == PUSH_AT_3S.name].assign(
    back=lambda d: d["recovered_5_cycles"].eq(True),
    upright_after=lambda d: d["upright_end"] >= experiments.UPRIGHT_MIN)
start_push_rates = pd.concat([
    stats.pass_rates(start_push, ["dc_factor", "seed_set"], ["back"]),
    stats.pass_rates(start_push.assign(seed_set="all"), ["dc_factor", "seed_set"], ["back"])],
    ignore_index=True)
start_push_rates.round(3)

# %%
START_PUSH_COLS = ["dc_factor", "seed_set", "seed", "status", "cycles_to_recover", "back",
                   "upright_end"]
push_margin_wall_s = time.perf_counter() - t_start  # sections 1-3 (former notebook 19's)
start_push[~start_push["back"]][START_PUSH_COLS].round(3)

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 19)**, at x1.2 the gait is back after
# notebook 05's push in 3 of 5 seeds (0-4), 5 of 5 held-out and 19 of 20 on seeds 200-219:
# **27 of 30, rate 0.90 (95 % interval 0.74-0.97); at that rate five seeds give at least 4
# back with probability 0.92**. The preset's DC gives the same 27 of 30 (4, 5, 18). Seeds 0-4
# at x1.2 are a low draw (3 or fewer of 5 at a rate of 0.9: probability 0.08). Every miss ends
# with the robot on its side (uprightness 0.05-0.07 at x1.2, -0.05 at x1).
#
# So the last criterion this bound misses is the gait's: notebook 05's push lands where the
# bound, driven by its own target, falls. What would mend it is a bound that stands through
# the push in every cycle: `studies/11_knee_bound`'s search pushed each individual in one cycle
# (the first from 7 s since home), so it found a bound that stands there and not elsewhere.
# (Teaching the readout through pushes did not mend it: `FINDINGS.md` §2.)

# %% [markdown]
# ## 4 · A search with its pushes spread over several cycles
#
# Each search is cached on its settings, the start's fingerprint and `spread_push.VERSION`
# (which holds the versions of what it runs); an interrupted one resumes from its checkpoint.

# %%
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
start_eval = {kind: search_runs.start_scores(START, trials_)
              for kind, (_, trials_, _, _) in SEARCHES.items()}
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
plots.savefig(fig, FIG / "12_search.png")

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 20).** Each search's best so far rose to 9.9
# and 9.8 m (the first search, a fall costing 50 m) and 8.4 m (the second, 200 m), but the
# best of a generation is scored at that generation's draw of pushes, a lucky draw: at the
# points their own parameters fix, each found bound falls after 1 of its 8 pushes, as the
# start does. The first search's two bounds go further unpushed (11.5 and 11.2 m along x in
# 30 s, the start 9.5 m) and read a little worse from the knees (0.042 and 0.043, the start
# 0.038): with a fall at 50 m the search traded on distance. The second search's bound goes
# 8.6 m, reads at 0.032 (the best of the four) and scores -16.8 m at its points, the start
# -16.9 m: eight pushes a call do not tell them apart. Its front stroke is smaller and
# shorter (amplitude 23°, duty 0.28; the start 29°, 0.38), its hind stroke the start's (121°,
# duty 0.15), its hind pair 80° after the front (the start 63°). The first search's two took
# 10.7 and 9.7 min on 2 cores, the second 12.5 min (run beside another job).

# %% [markdown]
# ## 5 · Each found bound's target played open loop, pushed in section 1's cycles
#
# As in section 1 (the start's map is section 1's): pushed once per run at each of `points`
# points of each cycle and at notebook 05's push; a run falls where the torso tips more than
# 60° from upright after the push.

# %%
candidates = {start_path.stem: (START, start_path)}  # name -> (gait, its file)
for name, (r, tr, _) in searches.items():
    candidates[name] = gaits.save_candidate(
        r, name, CAND_DIR, search_kind="spread_push", searched_from=io.shown(start_path),
        push_trials=dataclasses.asdict(tr))
params = pd.DataFrame({n: dataclasses.asdict(g.params) for n, (g, _) in candidates.items()}
                      ).drop(["gait"])
params

# %%
maps = {start_path.stem: start_map}  # name -> its map (the start's: section 1's)
literal_open = {start_path.stem: start_literal}
for name, (g, _) in tqdm(candidates.items(), desc="targets"):
    if name not in maps:
        maps[name], literal_open[name] = open_map(g), open_literal(g)
open_table = pd.DataFrame({name: {
    **{f"{c:.3f}": int(d["upright"].sum()) for c, d in m.groupby("cycle_start_s")},
    "up (all cycles)": int(m["upright"].sum()), "of": len(m),
    "notebook 05's push: least uprightness": float(literal_open[name]["upright_min_after"]),
    "notebook 05's push: up": bool(literal_open[name]["upright"])}
    for name, m in maps.items()}).T
print(f"notebook 05's push: {LITERAL_S:g} s from home, {LITERAL_PHASE:.3f} of the cycle; "
      f"columns: the cycle's start (s from home), points of {points} up")
open_table

# %%
fig, axes = plt.subplots(1, len(maps), figsize=(4.6 * len(maps), 3.4), constrained_layout=True,
                         squeeze=False)
for ax, (name, m) in zip(axes[0], maps.items(), strict=True):
    grid = m.pivot(index="cycle_start_s", columns="phase", values="upright_min_after")
    im = ax.imshow(grid.to_numpy(), aspect="auto", cmap="RdYlGn", norm=norm,  # red: falls
                   extent=(-0.5 / points, 1 - 0.5 / points, len(grid) - 0.5, -0.5))
    ax.set_yticks(range(len(grid)), [f"{c:.2f}" for c in grid.index])
    ax.axvline(LITERAL_PHASE, color="k", ls="--", lw=0.8, label="notebook 05's push")
    ax.set(xlabel="phase of the target's cycle at the push",
           title=f"{name}: {int(m['upright'].sum())} of {len(m)} up")
    ax.title.set_fontsize(8)
axes[0][0].set_ylabel("the cycle's start (s from home)")
axes[0][0].legend(fontsize=7, loc="lower right")
fig.colorbar(im, ax=axes[0].tolist(), shrink=0.8, label="least uprightness after the push")
plots.savefig(fig, FIG / "12_open_map.png")

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 20)** the start's map is section 1's (175 of
# 192 up, falling after notebook 05's push). The first search's bounds stand no better: search
# seed 1's loses the span at 0.58-0.62 but falls about the start of the cycle (0.0-0.12) in 7
# of the 8 cycles (173 of 192), seed 2's falls more (157); both fall after notebook 05's push.
# **The second search's bound stands at 182 of 192, and through notebook 05's push** (least
# uprightness 0.92); it falls only about the start of the cycle (0.96-0.08 of it), at 1-4
# points in 5 of the 8 cycles, at one in each of the two beyond the span its search pushed in
# (from 12.5 and 14.6 s). So a heavier fall cost, with the pushes over several cycles, moved
# the margin where the lighter did not; it did not remove the span about the start of the
# cycle.

# %% [markdown]
# ## 6 · Which bound: chosen on check seeds 100-104
#
# Each bound learned with the knees at x1.2 on the check seeds, each controller replayed from
# home (4 s of the target, then 30 s free): free, with the flip, with notebook 05's push, and
# pushed at each of the protocol's 8 points (`LEARNING.push_points`) of the cycle from 7 s.

# %%
FREE_COLS = ["bound", "seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
             "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]
PUSH_COLS = ["bound", "seed_set", "seed", "test", "status", "cycles_to_recover",
             "recovered_5_cycles", "recovered_upright", "upright_end"]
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
plots.savefig(fig, FIG / "12_check.png")

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 20).** The start (as `studies/11_knee_bound`
# learns it at x1.2, here on the check seeds): free run 5 of 5, notebook 05's push 3 of 5, the
# gait back at all 8 points (40 of 40), flip 5 of 5. The first search's bounds: seed 1's free
# run 3 of 5 (one-lag NRMSE 0.38 and 0.41 in the misses), notebook 05's push 4 of 5; seed 2's
# free run 5 of 5 but notebook 05's push 0 of 5 and 35 of 40 pushes back. **The second
# search's bound: free run 4 of 5** (its miss at a one-lag NRMSE of 0.45), **notebook 05's
# push 5 of 5**, the gait back at all 8 points (39 of 40), flip 5 of 5. The rule, the free run
# first, keeps the start; the second search's bound is the one that meets the three counted
# criteria on the check seeds, and section 7 replays it on the verdict seeds.

# %% [markdown]
# ## 7 · On the verdict seeds
#
# Learned on seeds 0-4, the held-out seeds 10-14 and seeds 200-219 (in the protocol's batches
# of 10 seeds, `LEARNING.batch`), each controller replayed from home as
# `studies/11_knee_bound` replays, with notebook 05's push in every set: each found bound that
# meets issue #5's criteria on the check seeds (the free run as stated, notebook 05's push and
# the flip, each back or passing in at least 80 % of them), and the rule's choice if it is a
# found bound; if none, the rule's choice. Beside them, the start at x1.2 from
# `studies/11_knee_bound`'s results and section 3.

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
# the first found bound that met the criteria on the check seeds, written as `bounding-push`:
# the bound of notebook 05's best protocol (FINDINGS §2)
push_bound = next((b for b in VERDICT_BOUNDS if b in meets), None)
if push_bound is not None:
    found = candidates[push_bound][0]
    push_bound_path = gaits.save_gait(GAITS_OUT / "bounding-push.json", dataclasses.replace(
        found, name="bounding-push", evaluation={
            **found.evaluation, "chosen_from": list(candidates), "candidate": push_bound,
            "check_seeds": check_seeds,
            "check": {k: (None if pd.isna(v) else float(v))
                      for k, v in cv.loc[push_bound].items()}}))
    print(f"wrote {io.shown(push_bound_path)} ({push_bound})")
knee_bound_path = RES / "11_knee_bound.json"
start_verdict = None
if knee_bound_path.exists():  # the start at x1.2 (studies/11_knee_bound's, section 3's push)
    v11 = pd.DataFrame(json.loads(knee_bound_path.read_text())["sensor_dc"]["verdict"])
    v11 = v11[v11["dc_factor"] == dc_factor].drop(columns="dc_factor").set_index("seed_set")
    s3 = start_push[start_push["dc_factor"] == dc_factor]
    start_verdict = v11.assign(push_at_3s_back=s3.groupby("seed_set")["back"].sum())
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
plots.savefig(fig, FIG / "12_verdict.png")

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 20)** one found bound met the criteria on the
# check seeds, the second search's, and is replayed here. On seeds 0-4, learned with the knees
# at x1.2: **the free run passes as stated in 4 of 5, the gait is back after notebook 05's
# push in 5 of 5 and after the flip in 5 of 5** (within 1.5 cycles), and back after the push
# at all 8 points of the cycle (39 of 40); held-out 4, 5 and 5 of 5 (40 of 40 around the
# cycle); seeds 200-219 16, 17 and 20 of 20. **Issue #5's criteria for the bound with the
# knees are met on its seeds**, and on the held-out ones. Sensors cut, no free run passes (0
# of 5).
#
# Over all 30 seeds the counts are draws from rates, and the rates are not all better than
# the start's (`studies/11_knee_bound` and section 3, the same seeds and learning): free run 24
# of 30 (0.80, 95 % interval 0.63-0.90; at that rate five seeds give 4 or more with
# probability 0.74; the start 27 of 30), notebook 05's push 27 of 30 (0.90, 0.74-0.97; 0.92;
# the start 27 of 30 too), the flip 30 of 30 (the start 30 of 30). Every free-run miss (seeds
# 2, 10, 200, 214, 215, 219) is the one-lag NRMSE alone (0.36-0.45), the frequency within
# 0.6 %, the windowed NRMSE at most 0.11, the phases within 1.2°, the distance 0.80-0.89 of
# the target's open loop; the three seeds not back after notebook 05's push (203, 206, 210)
# end on their side. So the bound whose target stands through that push takes seeds 0-4 from
# 3 to 5 of 5 there, but its controllers come back from the push at the start's rate over 30
# seeds, and their free runs pass a little less often: where the target stands, the
# controllers still fall in one seed in ten.

# %% [markdown]
# ## Verdict
#
# This run's numbers; those measured at commit c398dd9 are in the sections' paragraphs. Every
# row is beyond the paper, with its deviations: the knees as sensors at x1.2 DC, the targets
# low-passed at 2 Hz, 20 s of learning at F = 1 after the ramp, controllers replayed from home.

# %%
def rate_text(row):
    """A pass-rate row (``stats.pass_rates``') as ``k of n (rate, low-high)``."""
    return (f"{int(row['passes'])} of {int(row['n'])} ({row['rate']:.2f}, "
            f"{row['ci_low']:.2f}-{row['ci_high']:.2f})")


def whole(value):
    """A count as a whole number (``-`` where there is none)."""
    return "-" if pd.isna(value) else f"{int(value)}"


def criteria_text(row):
    """Issue #5's three counted criteria of a ``replay_verdict.criteria`` row, and its pushes
    around the cycle if it has them."""
    n = whole(row["n"])
    return (f"free run {whole(row['free_run_passes'])} of {n}, notebook 05's push "
            f"{whole(row['push_at_3s_back'])} of {n}, flip {whole(row['flip_back'])} of {n}"
            + ("" if pd.isna(row["points"]) else
               f"; pushes back at {whole(row['points_back'])} of {whole(row['points'])} points"))


DEVIATION = (f"beyond the paper: knees at x{dc_factor:g} sensor DC, target low-passed at "
             f"{LEARNING.target_lowpass_hz:g} Hz, {LEARNING.closed_learn_s:g} s at F = 1, "
             "replayed from home")
s3_all = start_push_rates[(start_push_rates["dc_factor"] == dc_factor)
                          & (start_push_rates["seed_set"] == "all")].iloc[0]
found = [n for n in maps if n != start_path.stem]
claims = [
    {"claim": "the start's target, open loop, stands through notebook 05's push",
     "setup": f"{start_path.stem}, F = 0 from home, pushed at {points} points of "
              f"{len(cycle_after_s)} cycles and at notebook 05's push",
     "result": f"{int(start_map['upright'].sum())} of {len(start_map)} pushes up; after "
               f"notebook 05's push {'up' if start_literal['upright'] else 'falls'} (least "
               f"uprightness {start_literal['upright_min_after']:.2f})",
     "deviation": "open loop, no learning", "figure": "figures/12_push_map.png"},
    {"claim": "the start's x1.2 controllers come back where their target falls",
     "setup": f"check seeds {check_seeds[0]}-{check_seeds[-1]}, pushed at `replay_points` "
              "of each cycle",
     "result": "; ".join(f"where the target {'stands' if k else 'falls'}: "
                         f"{int(v['back'])} of {int(v['seeds'])} back"
                         for k, v in by_target.iterrows()),
     "deviation": DEVIATION, "figure": "figures/12_push_map.png"},
    {"claim": "the start's controllers come back from notebook 05's push",
     "setup": f"x{dc_factor:g}, {', '.join(start_sets)}",
     "result": rate_text(s3_all), "deviation": DEVIATION, "figure": "—"},
    {"claim": "a search with pushes over several cycles finds a bound whose target stands "
              "through notebook 05's push",
     "setup": f"{len(found)} found bounds, mapped as the start",
     "result": "; ".join(f"{n.removeprefix('bounding-knee-')}: {int(maps[n]['upright'].sum())}"
                         f" of {len(maps[n])} up, after notebook 05's push "
                         f"{'up' if literal_open[n]['upright'] else 'falls'}" for n in found),
     "deviation": "a searched bound", "figure": "figures/12_open_map.png"},
    {"claim": "a found bound meets issue #5's three counted criteria on the check seeds",
     "setup": f"check seeds {check_seeds[0]}-{check_seeds[-1]}, the rule set beforehand",
     "result": f"meet them: {', '.join(meets) or 'none'}; the rule keeps {chosen}",
     "deviation": DEVIATION, "figure": "figures/12_check.png"},
    *[{"claim": f"{b} meets issue #5's criteria ({set_name})",
       "setup": "replayed from home: free run as stated, notebook 05's push, the flip",
       "result": criteria_text(row), "deviation": DEVIATION,
       "figure": "figures/12_verdict.png"}
      for (b, set_name), row in verdict.iterrows()],
    *[{"claim": f"{row['bound']} over all verdict seeds: {row['reading']}",
       "setup": ", ".join(sets), "result": rate_text(row), "deviation": DEVIATION,
       "figure": "figures/12_verdict.png"}
      for _, row in rates[rates["seed_set"] == "all"].iterrows()],
    *([{"claim": f"the start beside it ({set_name})",
        "setup": "`studies/11_knee_bound`'s replays, section 3's push",
        "result": criteria_text(row), "deviation": DEVIATION,
        "figure": "—"} for set_name, row in start_verdict.iterrows()]
      if start_verdict is not None else []),
]
verdict_table = pd.DataFrame(claims)
pd.set_option("display.max_colwidth", None)  # every cell whole (this table is the last)
verdict_table

# %%
out = {
    "smoke": smoke,
    "push_margin": {
        "smoke": smoke, "gait": gait, "dc_factor": dc_factor, "check_seeds": check_seeds,
        "seeds": seeds, "held_out_seeds": held_out_seeds, "rate_seeds": rate_seeds,
        **LEARNING.described(recover=recover_s),
        "push": PUSH, "literal_push": {"start_s_from_home": LITERAL_S, "phase": LITERAL_PHASE},
        "open_loop": {"per_push": io.records(start_map),
                      "falls_over": {f"{c:.3f}": v for c, v in falls.items()},
                      "literal": io.records(start_literal.to_frame().T)[0]},
        "controllers_map": {"per_push": io.records(beside),
                            "back_where_target": {("stands" if k else "falls"): io.records(
                                v.to_frame().T)[0] for k, v in by_target.iterrows()}},
        "literal_verdict": {"rates": io.records(start_push_rates),
                            "per_seed": io.records(start_push[START_PUSH_COLS])},
        "total_wall_s": push_margin_wall_s,
    },
    "spread_push": {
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
                  "push_at_3s": io.records(c_literal[[c for c in PUSH_COLS
                                                      if c != "seed_set"]])},
        "push": {**PUSH, "phase": LITERAL_PHASE, "start_s_from_home": LITERAL_S},
        "meets_on_check_seeds": meets, "verdict_bounds": VERDICT_BOUNDS,
        "verdict": io.records(verdict.reset_index()),
        "start_verdict": (None if start_verdict is None
                          else io.records(start_verdict.reset_index())),
        "rates": io.records(rates),
        "free_run": io.records(free[FREE_COLS]),
        "flip": io.records(flips[[c for c in PUSH_COLS if c != "test"]]),
        "push_at_3s": io.records(literal[PUSH_COLS]),
        "pushes_around_the_cycle": io.records(around),
        "total_wall_s": time.perf_counter() - t_start - push_margin_wall_s,  # sections 4-7
    },
    "claims": io.records(verdict_table),
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "12_bound_push.json", out)
# the tidy table: one row per condition, seed and test of the replays the choice and the
# verdict count (pandas: io.read_tidy("12_bound_push"))
io.write_tidy(RES / "12_bound_push.csv", replay_verdict.tidy({
    "check seeds": (check, ["bound"]), "verdict seeds": (verdict_runs, BY)}))
print(f"wrote {io.shown(RES / '12_bound_push.json')} in {out['total_wall_s']:.0f} s")
