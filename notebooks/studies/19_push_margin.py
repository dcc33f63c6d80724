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
# # 19 · Where the knee-read bound falls after a push: the target's margin (beyond the paper)
#
# With the sensor DC at x1.2 (notebook 18) the bound with the knees meets issue #5's criteria
# but one: after notebook 05's push (20 N sideways for 0.2 s, 3 s into the free run, at 0.08
# of the target's cycle) its gait comes back in 3 of 5 seeds (0-4), 5 of 5 held-out; the
# robot ends on its side. The falls looked like the controllers': in notebook 16 the bound's
# target, played open loop and pushed at 24 points of its cycle, stood at all 24. But that
# check pushed in one cycle, the first from 7 s since home (7.64-8.33 s), and notebook 05's
# push lands one cycle earlier. Here:
#
# 1. **The target played open loop** (F = 0 from home, notebook 16's check) and pushed at
#    `points` points of each of several cycles (the first from each of `cycle_after_s`
#    since home), and once at notebook 05's push itself.
# 2. **The x1.2 controllers on check seeds 100-104** (notebook 18's learning), replayed from
#    home and pushed in the same cycles at the points `replay_points` (about the start of
#    the cycle, where they fall), beside the target at the same pushes.
# 3. **Notebook 05's push on all 30 verdict seeds** (seeds 0-4, the held-out 10-14 and
#    200-219), at x1.2 and at the preset's DC (notebooks 18 and 16's learning): a rate, with
#    its interval, where five seeds give a count.
# 4. **One lever tried: learning through pushes.** The x1.2 learning with `learning_pushes_s`
#    pushes (20 N, 0.2 s, sideways, the sign alternating) in its 20 s at F = 1
#    (`tigrillo_lib.studies.push_learning`), on the check seeds, pushed as in section 2.
#
# Disclosed: sections 1, 2 and 4 were first run in scratch (sections 2 and 4 on the check
# seeds only, section 2 without the cycle from 6.9 s); what they found set this notebook's
# question. Section 3's seeds 200-219 had not been pushed before.

# %% tags=["parameters"]
smoke = False
gait = "data/results/gait_candidates/bounding-knee-heavy-seed1.json"  # notebook 16's second
dc_factor = 1.2              # notebook 18's choice
check_seeds = [100, 101, 102, 103, 104]
seeds = [0, 1, 2, 3, 4]
held_out_seeds = [10, 11, 12, 13, 14]
rate_seeds = list(range(200, 220))
cycle_after_s = [5.0, 6.0, 6.9, 8.0, 9.0, 10.0, 12.0, 14.0]  # the first cycle from each (s)
points = 24                  # section 1: the target pushed at this many points of each cycle
replay_points = [0, 1, 2]    # sections 2 and 4: of them, these (0, 1/24, 1/12 of the cycle)
recover_s = 5.0              # section 1: each run goes on this long after the push
learning_pushes_s = [1.0, 4.1, 7.2, 10.3, 13.4, 16.5]  # section 4: s into the 20 s at F 1
learning_push_force_N = 20.0
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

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
    push_learning,
    push_search,
    replay,
    replay_verdict,
    search_runs,
)

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
# notebook 16's learning (notebook 18's), its replays
LEARNING = learning_runs.BOUND_LEARNING_SMOKE if smoke else learning_runs.BOUND_LEARNING
if smoke:
    check_seeds, seeds, held_out_seeds, rate_seeds = check_seeds[:1], seeds[:1], [], []
    cycle_after_s, points, replay_points, recover_s = [5.0], 4, [0], 1.0
    learning_pushes_s = [0.2]
checks.number("points", points, 1, integer=True)
checks.number("recover_s", recover_s, 0.0, strict=True)
for name, value in (("cycle_after_s", cycle_after_s), ("replay_points", replay_points),
                    ("check_seeds", check_seeds), ("seeds", seeds)):
    if not value:
        raise ValueError(f"{name} = {value!r}; allowed: at least one")
for k in replay_points:
    if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k < points:
        raise ValueError(f"replay_points has {k!r}; allowed: whole numbers 0 to {points - 1} "
                         f"(points = {points})")
for t in cycle_after_s:
    checks.number("cycle_after_s", t, LEARNING.warmup_s)  # the pushes come in the free run
levers.parse(f"dc:{dc_factor!r}")  # checked before anything runs
GAIT = str(paths.resolve(gait))  # notebook 16 keys its learning on the file's absolute path
BOUND = gaits.load_gait(GAIT)
FREQ_HZ = BOUND.params.frequency_hz
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
FREE, PUSH_AT_3S = replay.ReplayTest("free_run"), replay.ReplayTest("push_at_3s", (PUSH,))
LITERAL_S = LEARNING.warmup_s + PUSH["start_s"]  # notebook 05's push, since home
LITERAL_PHASE = LITERAL_S * FREQ_HZ % 1.0
PHASES = np.arange(points) / points


def trials(after_s):
    """Notebook 05's push in the first cycle from ``after_s`` since home (notebook 16's)."""
    return search_runs.push_trials(PUSH, after_s=after_s, recover_s=recover_s,
                                   target_lowpass_hz=LEARNING.target_lowpass_hz)


def cycle_start_s(after_s):
    """The start of the pushes' cycle (s since home, to the millisecond)."""
    return round(trials(after_s).start_s(0.0, FREQ_HZ), 3)


t_start = time.perf_counter()


def experiment(factor=dc_factor):
    """Notebook 16's learning of the bound, its sensor DC times ``factor`` (notebook 18's)."""
    return LEARNING.experiment(GAIT, lever=f"dc:{factor!r}")


def map_tests():
    """The replays of sections 2 and 4: the free run, then a push at each of
    ``replay_points`` in each cycle of ``cycle_after_s``, named by cycle and phase."""
    tests = [FREE]
    for after in cycle_after_s:
        pushes = replay_verdict.push_tests(PUSH, FREQ_HZ, points, after_s=after,
                                           warmup_s=LEARNING.warmup_s)
        tests += [replay.ReplayTest(f"cycle {cycle_start_s(after):.3f} s, {pushes[k].name}",
                                    pushes[k].disturbances) for k in replay_points]
    return tests


def pushed_map(replayed):
    """The map's pushes: a row per seed and push, with its cycle's start and phase."""
    p = replayed[replayed["test"] != FREE.name].copy()
    p["cycle_start_s"] = p["test"].str.extract(r"cycle ([0-9.]+) s")[0].astype(float)
    p["phase"] = p["test"].str.extract(r"push ([0-9.]+)$")[0].astype(float)
    p["back"] = p["recovered_5_cycles"].eq(True)  # NaN: not back
    return p


# %% [markdown]
# ## 1 · The target played open loop, pushed in several cycles
#
# The taught target (the CPG low-passed at 2 Hz) played from home in the loop with F = 0 (a
# small network that does not act: notebook 16's check), pushed once per run; a run falls
# where the torso tips more than 60° from upright after the push.

# %%
PLAY = LoopConfig(reservoir=ReservoirConfig(n_populations=8, neurons_per_population=10,
                                            neurons_per_input=8))
open_map = pd.concat([push_search.loop_push_sweep(BOUND, PHASES, PLAY, trials(after)).assign(
    cycle_start_s=cycle_start_s(after)) for after in tqdm(cycle_after_s, desc="cycles")],
    ignore_index=True)
literal_cycle_after = (LITERAL_S - LITERAL_PHASE / FREQ_HZ) - 1e-6  # its cycle's start
open_literal = push_search.loop_push_sweep(BOUND, [LITERAL_PHASE], PLAY,
                                           trials(literal_cycle_after)).iloc[0]
falls = {c: push_search.falling_spans(d["phase"], d["upright"])
         for c, d in open_map.groupby("cycle_start_s")}
print(f"notebook 05's push ({open_literal['start_s']:.3f} s from home, at "
      f"{LITERAL_PHASE:.3f} of the cycle), target open loop: least uprightness after it "
      f"{open_literal['upright_min_after']:.2f}, {'up' if open_literal['upright'] else 'falls'}")
pd.DataFrame({"up": open_map.groupby("cycle_start_s")["upright"].sum(),
              "of": open_map.groupby("cycle_start_s").size(),
              "falls over (phase spans)": pd.Series(falls)})

# %% [markdown]
# **In the committed run** the target falls after a push about the start of its cycle in 6
# of the 8 cycles (at 0.0-0.04 or 0.0-0.08 of the cycle; in the cycle from 5.56 s at 0.96),
# and over 0.58-0.62 in two; it stands at all 24 points in the cycles from 8.33 s and 10.42
# s, as in notebook 16's check (the cycle from 7.64 s). The body does not repeat itself
# cycle for cycle, and about the start of the cycle it is within a push of falling. **After
# notebook 05's push itself (7.00 s from home, 0.08 of the cycle) the target falls**
# (uprightness down to -0.19); pushed one loop step (20 ms) later it stands (0.72).

# %% [markdown]
# ## 2 · The x1.2 controllers pushed in the same cycles (check seeds)
#
# Notebook 18's learning of the bound at x1.2 on the check seeds, each controller replayed
# from home (`warmup_s` of the target at F = 0, then free) and pushed once per replay at each
# of `replay_points` in each cycle; the gait back within 5 cycles as notebook 05 measures it.

# %%
(r_check,) = LEARNING.learn(experiment(), check_seeds, batch=len(check_seeds))  # notebook 18's
MAP_TESTS = map_tests()
ctrl_replays = LEARNING.replays(r_check, MAP_TESTS)
ctrl_map = pushed_map(ctrl_replays)
beside = ctrl_map.groupby(["cycle_start_s", "phase"]).agg(
    seeds=("seed", "size"), back=("back", "sum"),
    upright_end=("upright_end", lambda s: int((s >= experiments.UPRIGHT_MIN).sum()))).reset_index()
beside = beside.merge(open_map[["cycle_start_s", "phase", "upright", "upright_min_after"]].rename(
    columns={"upright": "target_up", "upright_min_after": "target_upright_min"}).assign(
    phase=lambda d: d["phase"].round(3)), on=["cycle_start_s", "phase"], how="left")
by_target = beside.groupby("target_up")[["seeds", "back"]].sum()
print("controllers' pushes back, where the target stands / falls at the same push:",
      {("stands" if k else "falls"): f"{int(v['back'])} of {int(v['seeds'])}"
       for k, v in by_target.iterrows()})
beside.round(3)

# %%
fig, axes = plt.subplots(1, 2, figsize=(13, 3.8), constrained_layout=True,
                         gridspec_kw={"width_ratios": [2.2, 1]})
grid = open_map.pivot(index="cycle_start_s", columns="phase", values="upright_min_after")
norm = matplotlib.colors.TwoSlopeNorm(vmin=-1.0, vcenter=experiments.UPRIGHT_MIN, vmax=1.0)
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
plots.savefig(fig, FIG / "19_push_map.png", close=False)
plt.show()

# %% [markdown]
# **In the committed run** the controllers are back within 5 cycles after 88 of the 120
# pushes; every miss ends with the robot on its side. Where their target, played open loop,
# falls after the same push they are back after 39 of 60; where it stands, after 49 of 60,
# and where it stands with a wide margin (least uprightness above 0.8, the cycles from 5.56,
# 8.33 and 10.42 s) after 37 of 45. So the controllers fall most where their target falls,
# hold two in three of the pushes that fell it, and now and then fall where it stands (3 of
# 5 back at 0.0 in the cycle from 8.33 s). The warm-up's hand-over (4 s from home) is not
# what fells them: the cycles 1.6 s and 10.6 s into the free run (11 and 10 of 15 back) are
# no better than the one 3 s in (10 of 15).

# %% [markdown]
# ## 3 · Notebook 05's push on the 30 verdict seeds
#
# At x1.2 and at the preset's DC (x1): seeds 0-4 and the held-out seeds are notebook 18's
# replays of this push (from its cache), seeds 200-219 are new.

# %%
sets = {f"seeds {seeds[0]}-{seeds[-1]}": seeds,
        **({"held-out": held_out_seeds} if held_out_seeds else {}),
        **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": rate_seeds} if rate_seeds else {})}
FACTORS = sorted({1.0, dc_factor})
literal = pd.concat([
    LEARNING.replays(r, [FREE, PUSH_AT_3S]).assign(dc_factor=f, seed_set=set_name)
    for f in FACTORS for set_name, set_seeds in tqdm(sets.items(), desc=f"x{f:g}")
    for r in LEARNING.learn(experiment(f), set_seeds)], ignore_index=True)
literal = literal[literal["test"] == PUSH_AT_3S.name].assign(
    back=lambda d: d["recovered_5_cycles"].eq(True),
    upright_after=lambda d: d["upright_end"] >= experiments.UPRIGHT_MIN)
literal_rates = pd.concat([
    stats.pass_rates(literal, ["dc_factor", "seed_set"], ["back"]),
    stats.pass_rates(literal.assign(seed_set="all"), ["dc_factor", "seed_set"], ["back"])],
    ignore_index=True)
literal_rates.round(3)

# %%
LITERAL_COLS = ["dc_factor", "seed_set", "seed", "status", "cycles_to_recover", "back",
                "upright_end"]
literal[~literal["back"]][LITERAL_COLS].round(3)

# %% [markdown]
# **In the committed run**, at x1.2 the gait is back after notebook 05's push in 3 of 5
# seeds (0-4), 5 of 5 held-out and 19 of 20 on seeds 200-219: **27 of 30, rate 0.90 (95 %
# interval 0.74-0.97); at that rate five seeds give at least 4 back with probability 0.92**.
# The preset's DC gives the same 27 of 30 (4, 5, 18). Seeds 0-4 at x1.2 are a low draw (3 or
# fewer of 5 at a rate of 0.9: probability 0.08). Every miss ends with the robot on its side
# (uprightness 0.05-0.07 at x1.2, -0.05 at x1).

# %% [markdown]
# ## 4 · One lever tried: learning through pushes (check seeds)
#
# The x1.2 learning with a push of `learning_push_force_N` sideways for 0.2 s at each of
# `learning_pushes_s` into its 20 s at F = 1 (learning on; the sign alternating, +y first),
# spread over the cycle; replayed and pushed as in section 2.

# %%
exp_pushed = push_learning.from_closed(experiment(), learning_pushes_s,
                                       force_N=learning_push_force_N)
print("learning pushes at phases",
      [round(e.start_s * FREQ_HZ % 1.0, 3) for e in exp_pushed.learning_events()])
(r_pushed,) = LEARNING.learn(exp_pushed, check_seeds, batch=len(check_seeds))
pushed_replays = LEARNING.replays(r_pushed, [*MAP_TESTS, PUSH_AT_3S])
plain_replays = pd.concat([ctrl_replays,  # section 2's
                           LEARNING.replays(r_check, [FREE, PUSH_AT_3S]).query(
                               "test != 'free_run'")])


def lever_row(name, replayed):
    """Section 4's readings of one learning's replays on the check seeds."""
    at_3s = replayed["test"] == PUSH_AT_3S.name
    pushes = pushed_map(replayed[~at_3s])
    return {"learning": name,
            "free_runs_passing": int(experiments.with_passes(
                replayed[replayed["test"] == FREE.name])["passes"].sum()),
            "map_pushes_back": int(pushes["back"].sum()), "map_pushes": len(pushes),
            "notebook_05_push_back": int(replayed.loc[at_3s, "recovered_5_cycles"].eq(True).sum()),
            "seeds": len(check_seeds)}


lever = pd.DataFrame([lever_row(f"x{dc_factor:g} (notebook 18)", plain_replays),
                      lever_row(f"x{dc_factor:g}, pushed while learning", pushed_replays)]
                     ).set_index("learning")
lever

# %% [markdown]
# **In the committed run** learning through the pushes brings back 93 of the map's 120 pushes
# (88 without), notebook 05's push in 3 of 5 check seeds (as without), and costs a free run
# (4 of 5 passing as stated, 5 without; seed 100's one-lag NRMSE 0.37). Not enough to take to
# the verdict seeds: the pushes about the start of the cycle fell the body under its own
# target, and a readout taught by that target while it is pushed learns the target, not how
# to stand where the target falls.
#
# So the last criterion the bound with the knees misses is the gait's: notebook 05's push
# lands where this bound, driven by its own target, falls. Over 30 seeds its controllers come
# back from that push at a rate of 0.90 (27 of 30, 0.74-0.97), which gives 4 or more of 5
# seeds with probability 0.92; seeds 0-4 give 3. What would mend it is a bound that stands
# through the push in every cycle: notebook 16's search pushed each individual in one cycle
# (the first from 7 s since home), so it found a bound that stands there and not elsewhere.

# %%
out = {
    "smoke": smoke, "gait": gait, "dc_factor": dc_factor, "check_seeds": check_seeds,
    "seeds": seeds, "held_out_seeds": held_out_seeds, "rate_seeds": rate_seeds,
    **LEARNING.described(recover=recover_s),
    "push": PUSH, "literal_push": {"start_s_from_home": LITERAL_S, "phase": LITERAL_PHASE},
    "open_loop": {"per_push": io.records(open_map), "falls_over": {f"{c:.3f}": v
                                                                  for c, v in falls.items()},
                  "literal": io.records(open_literal.to_frame().T)[0]},
    "controllers_map": {"per_push": io.records(beside),
                        "back_where_target": {("stands" if k else "falls"): io.records(
                            v.to_frame().T)[0] for k, v in by_target.iterrows()}},
    "literal_verdict": {"rates": io.records(literal_rates),
                        "per_seed": io.records(literal[LITERAL_COLS])},
    "push_learning": {"pushes_s": learning_pushes_s, "force_N": learning_push_force_N,
                      "summary": io.records(lever.reset_index())},
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "19_push_margin.json", out)
lever
