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
# # 18 · A stronger read of the knees: the sensor DC (beyond the paper)
#
# Notebook 16's second search found a bound that, learned with the knees as sensors, meets
# issue #5's disturbance criteria but not its free run (2 of 5 on seeds 0-4, 18 of 30 in
# all): running free its phase wanders against the target's, and the one-lag NRMSE over the
# 30 s test catches the wander (notebook 17). Of notebook 17's levers only one was left
# untried at small steps: the sensor DC per unit, how strongly the knees' processed angles
# drive the sensor populations (400 pA per unit in the tuned preset, a stated deviation from
# SPEC §3's 40 pA; notebook 17's x2 broke the gait). Here:
#
# 1. **A sweep of the DC on check seeds 100-104** (never used for a verdict): the second
#    search's bound learned as notebook 16 learns it, its sensor DC times each of
#    `dc_factors`; each controller replayed from home, its free run as stated and a long free
#    run (`long_s`) for its phase wander (notebook 17's measure: the RMS change of the phase
#    over `spans` cycles).
# 2. **One factor, chosen by a rule set before this notebook ran**: among the factors whose
#    free runs keep the frequency within 5 % in every check seed (the gait not broken), the
#    one with the smallest wander over `choose_span` cycles (RMS over the check seeds). Ten
#    cycles and not the pass count: five seeds' pass counts are a draw that does not follow
#    the wander (notebook 17, section 3), and ten cycles' wander is measured on many
#    stretches of each run.
# 3. **The chosen factor on the verdict seeds**: learned on seeds 0-4, the held-out seeds
#    10-14 and seeds 200-219, replayed from home as notebook 16 replays (the free run, the
#    flip, the sensors cut, the pushes at `push_points` points of the cycle and notebook 05's
#    push), beside the same bound at the preset's DC (notebook 16's runs, from its cache).
#
# Disclosed: factors 0.7, 1.15, 1.3, 1.5 and 2 were run on the check seeds in scratch the
# session before this notebook (their learning runs are the cache entries read here), which
# set the sweep's range; 1.1, 1.2, 1.25 and 1.35 were first run for this notebook. No DC
# other than the preset's had been run on seeds 0-4, 10-14 or 200-219 before this notebook.

# %% tags=["parameters"]
smoke = False
gait = "data/results/gait_candidates/bounding-knee-heavy-seed1.json"  # notebook 16's second
check_seeds = [100, 101, 102, 103, 104]
seeds = [0, 1, 2, 3, 4]
held_out_seeds = [10, 11, 12, 13, 14]
rate_seeds = list(range(200, 220))
dc_factors = [0.7, 1.0, 1.1, 1.15, 1.2, 1.25, 1.3, 1.35, 1.5]
choose_span = 10             # cycles: the rule's wander
max_freq_err = 0.05          # the rule: a factor whose free runs all keep the frequency
long_s = 92.0                # the long free runs (the first 2 s unmeasured)
spans = [1, 10, 43]          # cycles of the wander (43: about the 30 s test at 1.44 Hz)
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
import scipy.stats
import torch
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, plots
from tigrillo_lib.infra import checks, io, paths
from tigrillo_lib.studies import (
    learning_runs,
    levers,
    phase_wander,
    replay,
    replay_verdict,
)

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
# notebook 16's learning (learning_runs.BOUND_LEARNING), its replays and pushes
LEARNING = learning_runs.BOUND_LEARNING_SMOKE if smoke else learning_runs.BOUND_LEARNING
if smoke:
    check_seeds, seeds, held_out_seeds = check_seeds[:1], seeds[:1], held_out_seeds[:1]
    rate_seeds = []
    dc_factors, long_s, spans, choose_span = [1.0, 1.2], 12.0, [1, 5], 5
checks.number("choose_span", choose_span, 1, integer=True)
checks.number("long_s", long_s, 10.0)
checks.number("max_freq_err", max_freq_err, 0.0, strict=True)
if choose_span not in spans:
    raise ValueError(f"choose_span = {choose_span!r}; allowed: one of spans, {spans}")
if not check_seeds or not seeds:
    raise ValueError(f"check_seeds = {check_seeds!r}, seeds = {seeds!r}; allowed: at least "
                     "one seed each")
if len(set(dc_factors)) != len(dc_factors):
    raise ValueError(f"dc_factors = {dc_factors!r}; allowed: factors each given once")
if 1.0 not in dc_factors:
    raise ValueError(f"dc_factors = {dc_factors!r}; allowed: factors with 1.0 among them "
                     "(the preset's DC, notebook 16's learning)")
LEVERS = {f: f"dc:{f!r}" for f in dc_factors}
for lever in LEVERS.values():  # each factor checked before anything runs
    levers.parse(lever)
GAIT = str(paths.resolve(gait))  # notebook 16 keys its learning on the file's absolute path
FREQ_HZ = gaits.load_gait(GAIT).params.frequency_hz
PUSH, FLIP = experiments.NOTEBOOK_DISTURBANCES  # 20 N sideways for 0.2 s; the flip, at 3 s
FREE, FLIP_TEST = replay.ReplayTest("free_run"), replay.ReplayTest("flip", (FLIP,))
PUSH_AT_3S = replay.ReplayTest("push_at_3s", (PUSH,))
PUSH_TESTS = LEARNING.push_tests(PUSH, FREQ_HZ)
wander_cols = [f"wander_{n}_deg" for n in spans]
FREE_COLS = ["dc_factor", "seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse",
             "nrmse_windowed", "phase_err_deg", "distance_ratio", "upright_min"]
t_start = time.perf_counter()


def experiment(factor):
    """Notebook 16's learning of the bound, its sensor DC times ``factor``."""
    return LEARNING.experiment(GAIT, lever=LEVERS[factor])  # x1: the preset's DC, notebook 16's


# %% [markdown]
# ## 1 · The sensor DC on check seeds 100-104
#
# Each factor's controllers replayed from home: the free run as stated (frequency within
# 5 %, one-lag NRMSE at most 0.35, distance along x at least 60 % of the taught target's
# open loop, phases within 30°), and `long_s` free after `warmup_s` for the wander.

# %%
sweep_rows, sweep_seeds = [], []
for f in tqdm(dc_factors, desc="sensor DC"):
    (r,) = LEARNING.learn(experiment(f), check_seeds, batch=len(check_seeds))  # one batch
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

# %% [markdown]
# **In the committed run** every factor keeps the gait (frequency within 0.7 % in every check
# seed; notebook 17's x2 ran 7 % off). The readout's phase step falls from 5.3° a cycle at
# the preset's DC to 3.4-3.6° at x1.15-1.25 and rises again beyond (4.9° at x1.3, 6.4° at
# x1.35, 10.7° at x1.5); below (x0.7) it is 4.6°. The wander over 10 cycles follows: 20.7°
# at x1, 12.1° at x1.2 (7.2-16.1° per seed), 36° at x1.5. The windowed NRMSE (a lag per 3
# cycles: the waveform) falls with it, from at most 0.18 to 0.08, so a stronger read of the
# knees makes the readout a closer copy of its target as well as a steadier clock. The free
# runs passing as stated go 2, 3, 4, 4, 5, 5, 4, 5, 2 of 5 from x0.7 to x1.5: here they
# follow the wander roughly, but not point by point (x1.35 passes 5 of 5 with a larger
# wander than x1.1's 4 of 5).

# %% [markdown]
# ## 2 · The rule's choice

# %%
RULE_COL = f"wander_{choose_span}_deg_rms"
kept = sweep[sweep["freq_err_max"] <= max_freq_err]
if kept.empty:
    raise RuntimeError(f"no factor of {dc_factors} keeps the frequency within "
                       f"{max_freq_err:.0%} in every check seed; nothing to choose")
chosen = float(kept[RULE_COL].idxmin())
print(f"kept (frequency within {max_freq_err:.0%} in every check seed): {list(kept.index)}; "
      f"chosen: x{chosen:g} (wander over {choose_span} cycles {kept.loc[chosen, RULE_COL]:.1f}° "
      f"RMS, the preset's {sweep.loc[1.0, RULE_COL]:.1f}°)")

# %%
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
x = np.asarray(sweep.index)
dc_label = f"sensor DC (times the preset's {sweep.loc[1.0, 'sensor_dc_pA_per_unit']:g} pA per unit)"
for ax, col in zip(axes[:2], ["step_sd_deg", f"wander_{choose_span}_deg"], strict=True):
    for _, d in sweep_seeds.groupby("seed"):
        ax.plot(d["dc_factor"], d[col], ".", ms=4, color="0.6")
    ax.plot(x, sweep[col + "_rms"], "o-", color="C0", label="RMS over seeds")
    ax.axvline(chosen, color="C3", ls="--", lw=0.8, label=f"chosen x{chosen:g}")
    ax.set(xlabel=dc_label, yscale="log")
axes[0].set(ylabel="phase step per cycle, SD (deg)", title="the readout's step")
axes[1].set(ylabel=f"wander over {choose_span} cycles (deg)", title="the rule's measure")
axes[0].legend(fontsize=7)
axes[2].bar(x, sweep["passes"], width=0.04, color="C1")
axes[2].set(xlabel=dc_label, ylabel=f"free runs passing (of {len(check_seeds)})",
            title="free run as stated", ylim=(0, len(check_seeds)))
fig.suptitle(f"The second search's bound learned with the knees, check seeds {check_seeds[0]}-"
             f"{check_seeds[-1]}: the sensor DC", fontsize=9)
plots.savefig(fig, FIG / "18_dc_sweep.png", close=False)
plt.show()

# %% [markdown]
# **In the committed run** the rule keeps every factor and chooses x1.2 (480 pA per unit):
# a wander over 10 cycles of 12.1° RMS against the preset's 20.7°, the next smallest x1.25's
# 13.2°.

# %% [markdown]
# ## 3 · The chosen factor on the verdict seeds, beside the preset's DC
#
# Learned on seeds 0-4, the held-out seeds and seeds 200-219 (in batches of `rate_batch`, as
# notebook 16), each controller replayed from home. The preset's DC (x1) is notebook 16's
# learning and replays of this bound, read from their cache entries.

# %%
sets = {f"seeds {seeds[0]}-{seeds[-1]}": (seeds, [
            FREE, FLIP_TEST, replay.ReplayTest("sensors_cut", sensors_cut=True), *PUSH_TESTS]),
        "held-out": (held_out_seeds, [FREE, FLIP_TEST, *PUSH_TESTS]),
        **({f"seeds {rate_seeds[0]}-{rate_seeds[-1]}": (rate_seeds, [FREE, FLIP_TEST])}
           if rate_seeds else {})}
FACTORS = sorted({1.0, chosen})
# (factor, seed set) -> its learning runs
runs = {(f, set_name): LEARNING.learn(experiment(f), set_seeds)
        for f in FACTORS
        for set_name, (set_seeds, _) in tqdm(sets.items(), desc=f"x{f:g}: seed sets")}
replayed = pd.concat([LEARNING.replays(r, sets[set_name][1]).assign(dc_factor=f,
                                                                     seed_set=set_name)
                      for (f, set_name), rs in runs.items() for r in rs], ignore_index=True)
free = experiments.with_passes(replayed[replayed["test"] == "free_run"])
flips = replayed[replayed["test"] == "flip"]
flips = flips.assign(recovered_5_cycles=flips["recovered_5_cycles"].eq(True))  # NaN: not back
free[FREE_COLS].round(3)

# %%
# over every seed set; a missing reading counts as a miss
rates = replay_verdict.overall_rates(free, flips, "dc_factor")
rates.round(3)

# %% [markdown]
# **In the committed run**, at x1.2 the free run passes as stated in 5 of 5 seeds (0-4), 5 of
# 5 held-out and 17 of 20 on seeds 200-219: 27 of 30 (rate 0.90, 95 % interval 0.74-0.97; at
# that rate five seeds have 4 passing with probability 0.92), where the preset's DC passes 2,
# 5 and 11 (18 of 30, 0.60, 0.42-0.75). The three misses (seeds 200, 211, 213) are the
# one-lag NRMSE alone (0.37-0.43), their readouts within 0.6 % of the target's frequency.
# Every free run holds the frequency within 0.6 % (the preset's: 1.2 %), its waveform closer
# (windowed NRMSE at most 0.11 against 0.21), its phases within 1.2° (3.7°), distance along x
# 0.82-0.95 of its target's open loop, upright throughout. The flip: the gait back within 5
# cycles in 30 of 30 seeds, after at most 0.75 cycles (the preset's DC 29 of 30, seed 203
# after 6).
#
# Notebook 05's push (20 N sideways for 0.2 s, 3 s into the free run) on seeds 0-4 and the
# held-out seeds, and the pushes around the cycle.

# %%
literal = pd.concat([LEARNING.replays(r, [FREE, PUSH_AT_3S]).assign(dc_factor=f, seed_set=set_name)
                     for f in FACTORS for set_name in list(sets)[:2] for r in runs[(f, set_name)]],
                    ignore_index=True)
literal = literal[literal["test"] == PUSH_AT_3S.name]
literal_counts = literal.groupby(["dc_factor", "seed_set"], sort=False)["recovered_5_cycles"].apply(
    lambda s: f"{int(s.eq(True).sum())} of {len(s)}")
around = replay_verdict.around_the_cycle(replayed, by=["dc_factor", "seed_set"])
cut = experiments.with_passes(replayed[replayed["test"] == "sensors_cut"])
LITERAL_PHASE = (LEARNING.warmup_s + PUSH["start_s"]) * FREQ_HZ % 1.0
LITERAL_COLS = ["dc_factor", "seed_set", "seed", "status", "cycles_to_recover",
                "recovered_5_cycles", "recovered_upright", "upright_end"]
print(f"notebook 05's push ({LEARNING.warmup_s + PUSH['start_s']:g} s from home, at "
      f"{LITERAL_PHASE:.3f} of the target's cycle): gait back within 5 cycles in", literal_counts.to_dict())
fig, axes = plt.subplots(1, 3, figsize=(14, 3.6), constrained_layout=True)
for ax, set_name in zip(axes[:2], list(sets)[:2], strict=True):
    for i, f in enumerate(FACTORS):
        d = around[(around["dc_factor"] == f) & (around["seed_set"] == set_name)]
        ax.plot(d["phase"], d["recovered_5_cycles"] / d["n"], "o-", color=f"C{i}",
                label=f"sensor DC x{f:g}")
    ax.axhline(0.8, color="k", ls=":", lw=0.8)
    ax.axvline(LITERAL_PHASE, color="0.5", ls="--", lw=0.8, label="notebook 05's push")
    ax.set(title=f"{set_name}: pushed", xlabel="phase of the target's cycle at the push",
           ylim=(-0.05, 1.05))
axes[0].set_ylabel("share of seeds: gait back\nwithin 5 cycles of the push")
axes[0].legend(fontsize=7)
r_free = rates[rates["reading"] == "free run passes as stated"]
axes[2].errorbar(np.arange(len(r_free)), r_free["rate"],
                 yerr=[r_free["rate"] - r_free["ci_low"], r_free["ci_high"] - r_free["rate"]],
                 fmt="o", capsize=4)
axes[2].axhline(0.8, color="k", ls=":", lw=0.8, label="4 of 5")
axes[2].set_xticks(np.arange(len(r_free)), [f"x{f:g}" for f in r_free["dc_factor"]])
axes[2].set(title=f"free run as stated, all {len(free) // len(FACTORS)} seeds (95 % interval)",
            ylabel="share of seeds passing", ylim=(0, 1.05), xlim=(-0.5, len(r_free) - 0.5))
axes[2].legend(fontsize=7)
fig.suptitle("The second search's bound learned with the knees, replayed from home: the "
             "preset's sensor DC and the chosen one", fontsize=9)
plots.savefig(fig, FIG / "18_verdict.png", close=False)
plt.show()

# %% [markdown]
# **In the committed run** notebook 05's push lands at 0.08 of the bound's cycle. At x1.2 the
# gait is back within 5 cycles in 3 of 5 seeds (0-4) and 5 of 5 held-out; seeds 1 and 3 end
# on their sides (uprightness 0.07 at the end), where at the preset's DC 4 of 5 came back
# (seed 2 fell). Around the cycle the gait is back in at least 4 of 5 seeds at 7 of 8 points
# in both sets (37 of 40 pushes back in each, as at the preset's DC); the point missed is
# 0.0 in both sets (3 of 5 back, 2 of 5 upright), the preset's DC missing 0.0 on seeds 0-4
# (3 of 5; 4 of 5 held-out) and 0.625 held-out. So the x1.2 controllers hold a push at the
# start of the cycle worst, and the push lands next to it; the stronger read did not
# help there. Notebook 19 finds why: about the start of the cycle the bound's own target,
# played open loop, falls after the push in most cycles, and after notebook 05's push
# itself; over 30 seeds the x1.2 controllers come back from that push in 27. Sensors cut: no
# gait survives at either DC (at x1.2 three of five readouts diverge, the other two run 26 %
# and 47 % off in frequency).

# %% [markdown]
# ## 4 · Issue #5's criteria on the replays
#
# Per factor and seed set (`replay_verdict.criteria`, as notebook 16): the seeds whose free
# run passes as stated; the flip: the gait back within 5 cycles; the pushes: the points of
# the cycle where the gait is back (and back with the robot upright) in at least 80 % of the
# seeds; the sensors cut: free runs passing. Beside them, notebook 16's own verdict of this
# bound, from its results file (the x1 rows should equal it).

# %%
verdict = replay_verdict.criteria(replayed, by=["dc_factor", "seed_set"])
nb16_path = RES / "16_knee_bound.json"
nb16 = json.loads(nb16_path.read_text()) if nb16_path.exists() else None
if nb16 is not None:
    nb16_verdict = pd.DataFrame(nb16["verdict"])
    nb16_verdict = nb16_verdict[nb16_verdict["bound"] == paths.resolve(gait).stem].drop(
        columns="bound").set_index("seed_set")
else:
    nb16_verdict = None
verdict

# %%
nb16_verdict

# %% [markdown]
# The free runs of each seed at both DCs (a seed draws the same reservoir and noise at
# either), and two exact tests of the difference: the seeds that pass at one DC only
# (McNemar's, a binomial test of the discordant seeds) and the two counts as independent
# (Fisher's).

# %%
paired = free.pivot_table(index="seed", columns="dc_factor", values="passes",
                         aggfunc="first").astype(bool)
if len(FACTORS) == 2:
    only_chosen = int((paired[chosen] & ~paired[1.0]).sum())
    only_preset = int((paired[1.0] & ~paired[chosen]).sum())
    tests = {
        "seeds": len(paired), "pass_only_chosen": only_chosen, "pass_only_preset": only_preset,
        "mcnemar_exact_p": (scipy.stats.binomtest(only_chosen, only_chosen + only_preset).pvalue
                            if only_chosen + only_preset else 1.0),
        "fisher_exact_p": float(scipy.stats.fisher_exact(
            [[int(paired[chosen].sum()), int((~paired[chosen]).sum())],
             [int(paired[1.0].sum()), int((~paired[1.0]).sum())]]).pvalue)}
else:  # the rule kept the preset's DC: nothing to compare
    tests = {"seeds": len(paired)}
pd.crosstab(paired[1.0], paired[chosen], rownames=["passes at x1"],
            colnames=[f"passes at x{chosen:g}"]), tests

# %% [markdown]
# **In the committed run** the x1 rows are notebook 16's verdict of this bound, count for
# count. Of the 30 seeds 16 pass at both DCs, 11 at x1.2 only, 2 at x1 only and 1 at
# neither: McNemar's exact p 0.022, Fisher's 0.015. So a 20 % stronger sensor DC, chosen on
# check seeds by the rule above, takes the bound with the knees from 18 to 27 of 30 free runs
# passing as stated (2 to 5 of 5 on seeds 0-4, the seeds) and keeps the flip (30 of
# 30) and the pushes around the cycle (7 of 8 points in both sets). **It meets issue #5's
# free-run criterion (5 of 5, 5 of 5, 17 of 20) and the flip, and the pushes but one: after
# notebook 05's own push, 3 s into the free run at 0.08 of the cycle, the gait comes back in 3
# of 5 seeds (0-4) and 5 of 5 held-out (8 of 10)**, where the preset's DC came back in 4 of 5
# and 5 of 5. Its deviations from the paper: the band-limited target and loop filters
# (notebook 10), learning at F = 1 after the ramp (notebook 14), the searched bound
# (notebook 16) and the sensor DC, now 480 pA per unit (the tuned preset's 400, itself 10
# times SPEC §3's 0.04 nA).

# %%
out = {
    "smoke": smoke, "gait": gait, "check_seeds": check_seeds, "seeds": seeds,
    "held_out_seeds": held_out_seeds, "rate_seeds": rate_seeds,
    **LEARNING.described(long=long_s),
    "spans_cycles": spans,
    "rule": {"span_cycles": choose_span, "max_freq_err": max_freq_err,
             "kept": list(kept.index), "chosen": chosen},
    "sweep": io.records(sweep.reset_index()), "sweep_per_seed": io.records(sweep_seeds),
    "free_run": {"per_seed": io.records(free[FREE_COLS])},
    "flip": {"per_seed": io.records(flips[["dc_factor", "seed_set", "seed", "status",
                                           "cycles_to_recover", "recovered_5_cycles",
                                           "recovered_upright", "upright_end"]])},
    "rates": io.records(rates),
    "pushes": {"around_the_cycle": io.records(around),
               "push_starts_s": [t.disturbances[0]["start_s"] for t in PUSH_TESTS],
               "at_3s": {"phase": LITERAL_PHASE, "per_seed": io.records(literal[LITERAL_COLS])}},
    "sensors_cut": io.records(cut[["dc_factor", "seed", "status", "passes", "freq_err_rel",
                                   "nrmse", "distance_ratio"]]),
    "verdict": io.records(verdict.reset_index()), "free_run_tests": tests,
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "18_sensor_dc.json", out)
verdict
