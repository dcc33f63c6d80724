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
# # 17 · What moves the knee bound's phase (beyond the paper)
#
# Notebook 16's bounds read from their knees miss issue #5's free run on one criterion only:
# the one-lag NRMSE (readout against target over the 30 s free run, aligned by one lag) is
# above 0.35 in 10-12 of 30 seeds, while the windowed NRMSE (a lag per 3 cycles) is 0.12-0.21
# and the frequency within 1.2 %. A controller running free has no clock, so its phase against
# the target's can only wander, and the one-lag NRMSE measures that wander (notebook 10,
# sections 5 and 10: a copy perfect in waveform with the readout's timing scores within 0.12
# of the readout). Here, on check seeds 100-104 (never used for a verdict):
#
# 1. **Long free runs from two starts**: notebook 16's two bounds (the chosen one and the
#    second search's) and notebook 02's bound (`original`), each learned with the knees as
#    notebook 16 learns (notebook 14's bound is the original's learning), replayed from home
#    for `long_s` after warm-ups of `warmup_s` and `second_warmup_s`; each run's phase against
#    the target cycle by cycle (`phase_wander.cycle_phases`) and its wander, the RMS change of
#    the phase over `spans` cycles (43 cycles: the 30 s test).
# 2. **The loop's lags, cycle by cycle**: the body's (readout to knees), the outer path's
#    (readout to sensor values) and the network's (sensor values to the next cycle's readout),
#    in the free run and with the same controller read while the teacher drives the body
#    (F = 0, `driven_s`), for those bounds and for the original bound sensed at the hips
#    (`hip`: notebook 11's deviation, learned as there), whose free run held its phase in 30
#    of 30 seeds.
# 3. **Learning levers**: the second search's bound (which meets issue #5's disturbance
#    criteria) learned on check seeds with one change at a time (`levers`: the loop's
#    low-pass cut-offs, the teacher's noise, the sensor DC, the RLS regulariser), each
#    replayed from home as notebook 16 replays (the free run as stated) and for `long_s`
#    (the wander).
#
# Disclosed: the long free runs from two starts, the lags' reading and each lever (its
# setting) were first run in scratch this session; the learning runs here are those cache
# entries. The original bound with the knees was added after seeing them, to set the
# hip-sensed bound beside the same gait read from its knees.

# %% tags=["parameters"]
smoke = False
check_seeds = [100, 101, 102, 103, 104]
second_warmup_s = 4.52       # a second start: the same controller, its free run 0.52 s later
long_s = 92.0                # the long free runs (the first 2 s unmeasured)
driven_s = 44.0              # the controller read under the teacher (F 0)
spans = [1, 10, 43]          # cycles of the wander (43: about the 30 s test at 1.44 Hz)
bounds = {"chosen": "bounding-knee", "heavy": "data/results/gait_candidates/bounding-knee-heavy-seed1.json", "original": "bounding"}
hip_gait = "bounding"        # sensed at the hips: notebook 11's learning
levers = ["cond:tuned+lp3+s1.5", "cond:tuned+lp2.5+s2", "cond:tuned+lp2.5+s1.5", "cond:tuned+lp2+s1.5", "teacher:8", "teacher:32", "dc:2", "alpha:5", "alpha:1000"]
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from tigrillo_lib import experiments, plots
from tigrillo_lib.infra import io, paths
from tigrillo_lib.studies import learning_runs, phase_wander, replay
from tigrillo_lib.studies import levers as levers_lib  # the parameter `levers` names the levers run

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
# notebook 16's learning (learning_runs.BOUND_LEARNING)
LEARNING = learning_runs.BOUND_LEARNING_SMOKE if smoke else learning_runs.BOUND_LEARNING
if smoke:
    check_seeds, long_s, driven_s, spans = check_seeds[:1], 12.0, 10.0, [1, 5]
    levers, bounds = levers[:1], {"heavy": bounds["heavy"]}
if not check_seeds:
    raise ValueError("check_seeds = []; allowed: at least one seed")
for name, value in (("long_s", long_s), ("driven_s", driven_s)):
    if not (isinstance(value, int | float) and value >= 10.0):
        raise ValueError(f"{name} = {value!r}; allowed: a number of seconds >= 10")
if "heavy" not in bounds or "hip" in bounds:
    raise ValueError(f"bounds has keys {sorted(bounds)}; allowed: names with 'heavy' among them "
                     "(section 3's bound) and not 'hip' (the hip-sensed bound's)")
# a gait named as in data/gaits, or a gait file given from the repository's root
BOUNDS = {k: (str(paths.resolve(v)) if v.endswith(".json") else v) for k, v in bounds.items()}
FREE = replay.ReplayTest("free_run")
t_start = time.perf_counter()




def experiment(gait, cond=LEARNING.condition, closed_s=LEARNING.closed_learn_s):
    """Notebook 16's learning of ``gait`` on the loop of ``cond``."""
    return LEARNING.experiment(gait, closed_learn_s=closed_s, condition=cond)


for lever in levers:  # each lever checked before anything runs
    levers_lib.with_lever(experiment(BOUNDS["heavy"]), lever)


def learn(exp):
    """The learning run of the check seeds (cached as notebook 16's)."""
    (r,) = LEARNING.learn(exp, check_seeds, batch=len(check_seeds))
    return r


# %% [markdown]
# ## 1 · Long free runs from two starts
#
# Each bound's controllers (seeds 100-104) replayed from home: `warmup_s` of the taught
# target with F = 0, then `long_s` free. The second start warms up `second_warmup_s` instead,
# so the same controller's free run begins 0.52 s (0.75 of a cycle) later, under other noise.
# If a seed's phase drift were its own (a fixed frequency error of the learned loop), both
# starts would drift alike.

# %%
LEARNED = {name: (experiment(gait), (LEARNING.warmup_s, second_warmup_s))
           for name, gait in BOUNDS.items()}
LEARNED["hip"] = (experiment(hip_gait, LEARNING.condition + "+hip", 0.0), (LEARNING.warmup_s,))
runs, results = {}, {}  # name -> its cycles (free and driven), its learning runs
for name, (exp, warmups) in tqdm(LEARNED.items(), desc="bounds"):
    r = results[name] = learn(exp)
    free = phase_wander.cached_cycles(r, long_s, warmups)
    driven = phase_wander.cached_cycles(r, driven_s, (LEARNING.warmup_s,), driven=True)
    runs[name] = pd.concat([free, driven[driven["run"] == "driven"]], ignore_index=True)

RUN_KEYS = ["seed", "warmup_s", "run"]


def knee_steps(c):
    """Per run of ``c``: the SD of the knees' phase step from cycle to cycle."""
    return (c.groupby(RUN_KEYS, dropna=False, sort=False)["knee_deg"]
            .apply(lambda x: float(np.std(np.diff(x)))).rename("knee_step_sd_deg").reset_index())


summaries = pd.concat([phase_wander.summary(c, spans).merge(knee_steps(c), on=RUN_KEYS)
                       .assign(bound=k) for k, c in runs.items()], ignore_index=True)
starts = summaries[(summaries["run"] == "free") & summaries["bound"].isin(list(BOUNDS))]
slopes = []
for (b, s, w), c in pd.concat([c.assign(bound=k) for k, c in runs.items()]).query(
        "run == 'free'").groupby(["bound", "seed", "warmup_s"]):
    fit = np.polyfit(c["time_s"], c["readout_deg"], 1)[0]
    slopes.append({"bound": b, "seed": s, "warmup_s": w,
                   "drift_pct": 100 * fit / 360 / c["freq_hz"].iloc[0]})
drift = pd.DataFrame(slopes).pivot_table(index=["bound", "seed"], columns="warmup_s",
                                         values="drift_pct")
drift.columns = [f"warmup {w:g} s" for w in drift.columns]
wander_cols = [f"wander_{n}_deg" for n in spans]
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
fig, axes = plt.subplots(1, len(BOUNDS), figsize=(5.5 * len(BOUNDS), 3.6), sharey=True,
                         squeeze=False)
axes = axes[0]
for ax, name in zip(axes, BOUNDS, strict=True):
    c = runs[name][runs[name]["run"] == "free"]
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
plots.savefig(fig, FIG / "17_phase_paths.png", close=False)
plt.show()

# %% [markdown]
# **In the committed run**, the drifts fitted to the 90 s paths are a few tenths of a percent
# of the frequency: the chosen bound -0.26 to +0.99 %, the second search's -0.26 to +0.26 %,
# notebook 02's bound with the knees -0.12 to +0.61 %, with the hips -0.12 to +0.07 %. Part
# of it is a seed's own: the chosen bound's seeds differ by 0.41 % (SD) against 0.16 % between
# one controller's two starts (seed 100 runs fast from both, +0.99 and +0.68 %), the
# original's by 0.30 % against 0.12 % (seeds 102 and 103 +0.4 to +0.6 % from both). For the
# second search's bound it is not: 0.13 % between seeds, 0.16 % between starts. Either way a
# controller's drift also moves by 0.12-0.16 % from one start to the next, which is what a
# wandering phase does. The phase moves by 5-9° a cycle (`step_sd_deg`), 16-40° over 10
# cycles and 20-160° over 43 cycles (the 30 s test); for the second search's bound 20-53° over
# 43, where a random walk of its 5.3° steps gives 35°. A perfect copy 0.48 % off its frequency
# (about 74° over the test) already fails the one-lag NRMSE (notebook 10, section 5), so
# whether a seed passes is partly its own drift and partly a draw on how far its phase went in
# that run.

# %% [markdown]
# ## 2 · The loop's lags, cycle by cycle
#
# Per bound and seed (`phase_wander.loop_lags`), in the free run (`long_s` after `warmup_s`)
# and driven by the teacher (F = 0, `driven_s` from home): the SD over the cycles of the
# readout's phase step and of the knees' (under the teacher, the body's own irregularity: its
# command is a clock), of the body's lag (readout to knees), of the outer path's (readout to
# sensor values: the body and the sensor path) and of the network's (sensor values to the
# next cycle's readout); the cycles' forward-speed SD and its correlation with the next step.
# Beside notebook 16's two bounds: notebook 02's bound (`original`), learned with the knees
# the same way (notebook 14's bound), and the same bound with the hips as sensors (`hip`,
# notebook 11's learning). Under the teacher the readout's phase jitters without
# accumulating; running free, each cycle's step stays.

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
plots.savefig(fig, FIG / "17_loop_lags.png", close=False)
plt.show()

# %% [markdown]
# **In the committed run** (means over seeds 100-104). Notebook 02's bound, the same gait and
# body read from the knees or from the hips (each learned as its notebook learns it: the
# knees with 20 s at F = 1 after the ramp, notebook 14's; the hips without, notebook 11's;
# so the readouts differ in their learning too): under the teacher its knees step by 2.6° a
# cycle (the body's own irregularity, the same in both, as the body follows the same clock),
# and a readout of the knees jitters by 5.1° a cycle, one of the hips by 1.3°. Running free
# the knee-read readout steps by 7.4° a cycle, the hip-read one by 1.8°: the loop through the
# hips reads back its own command (its outer lag spreads by 1.6°), the loop through the knees
# reads the body and passes on about twice the knees' own irregularity. Notebook 16's bounds
# have more regular bodies (knees 1.9-2.0° under the teacher) and read jitters of 3.6-4.3°;
# running free they step by 5.2-6.6°, and every lag of the loop spreads more than under the
# teacher (the body's 4.6-5.0° against 3.0-3.3°, the network's 4.9-5.3° against 2.8-3.2°).
# The second search's steps go with the speed (a cycle run faster is followed by a step back,
# correlation -0.49; the chosen bound's -0.19, the original's -0.31, with the hips -0.02;
# at most 0.16 under the teacher), so part of what moves its phase is the body's slow change
# of speed. So the wander enters where the reservoir reads the knees, and running free those
# steps are not undone.

# %% [markdown]
# ## 3 · Learning levers on the second search's bound
#
# Each lever changes one setting of notebook 16's learning of the second search's bound on
# check seeds 100-104; each run is replayed from home as notebook 16 replays (the free run
# as stated: frequency within 5 %, one-lag NRMSE at most 0.35, distance along x at least 60 %
# of the taught target's open loop, phases within 30°) and for `long_s` (the wander).

# %%
lever_rows, lever_wander = [], []
for lever in tqdm(["baseline", *levers], desc="levers"):
    if lever == "baseline":  # section 1's learning and its free runs after warmup_s
        r, c = results["heavy"], runs["heavy"]
        long = c[(c["run"] == "free") & (c["warmup_s"] == LEARNING.warmup_s)]
    else:
        r = learn(levers_lib.with_lever(experiment(BOUNDS["heavy"]), lever))
        long = phase_wander.cached_cycles(r, long_s, (LEARNING.warmup_s,))
    rp = LEARNING.replays(r, [FREE])
    d = experiments.with_passes(rp[rp["test"] == "free_run"])
    w = phase_wander.summary(long, spans)
    lever_wander.append(w.assign(lever=lever))
    lever_rows.append({
        "lever": lever, "passes": int(d["passes"].sum()), "of": len(d),
        "nrmse_max": d["nrmse"].max(), "nrmse_windowed_max": d["nrmse_windowed"].max(),
        "freq_err_max_pct": 100 * d["freq_err_rel"].max(),
        **{f"{c}_rms": float(np.sqrt((w[c] ** 2).mean())) for c in ["step_sd_deg", *wander_cols]},
    })
lever_table = pd.DataFrame(lever_rows).set_index("lever")
lever_wander = pd.concat(lever_wander, ignore_index=True)
lever_table.round(3)

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
names = list(lever_table.index)
for i, lever in enumerate(names):
    w = lever_wander[lever_wander["lever"] == lever]
    axes[0].plot(np.full(len(w), i), w[wander_cols[-1]], "o", color="C0", ms=4)
    axes[1].bar(i, lever_table.loc[lever, "passes"], color="C1")
axes[0].axhline(float(lever_table.loc["baseline", wander_cols[-1] + "_rms"]), color="k",
                lw=0.8, ls="--", label="baseline (RMS over seeds)")
axes[0].set(ylabel=f"wander over {spans[-1]} cycles (deg)", title="each seed's wander",
            yscale="log")
axes[0].legend(fontsize=7)
axes[1].set(ylabel=f"free runs passing (of {len(check_seeds)})", title="free run as stated",
            ylim=(0, len(check_seeds)))
for ax in axes:
    ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=7)
plots.savefig(fig, FIG / "17_levers.png", close=False)
plt.show()

# %% [markdown]
# **In the committed run** no lever steadies the phase. The step stays at 5.1-8.5° a cycle
# (baseline 5.3°) and the wander over 43 cycles at 46-109° RMS over the seeds (baseline 40°);
# only the monitors' low-pass at 2.5 Hz keeps the baseline's step (5.1°), and the sensors'
# low-pass at 1.5 Hz makes it worse (7.5-8.5°). A sensor DC twice as strong breaks the gait
# (steps of 65°, the frequency 7 % off). The free runs passing as stated go from 2 to 4 of 5
# with no relation to the wander: the teacher's noise at 32 deg² and RLS alpha 5 pass 4 of 5
# with steps of 8.1° and 5.7°, larger than the baseline's, which passes 3. On five seeds the
# count is a draw from the walk of section 1, not a measure of a lever.
#
# So what is left for issue #5's bound with the knees is not a setting of the learning tried
# here. Its phase wanders from steps of about 5° a cycle that enter where the reservoir reads
# the knees (3.6-5.1° of jitter under the teacher's clock, the hips' 1.3° on the same gait),
# in a loop that runs through the body; with the hips the loop reads back its own command and
# holds its phase (notebooks 11-12).

# %%
out = {
    "smoke": smoke, "check_seeds": check_seeds,
    **LEARNING.described(second_warmup=second_warmup_s, long=long_s, driven=driven_s),
    "spans_cycles": spans, "bounds": bounds, "hip_gait": hip_gait,
    "starts": io.records(starts), "drift_pct": io.records(drift.reset_index()),
    "drift_spread_pct": io.records(spread.reset_index()),
    "lags": io.records(lag_table.reset_index()), "lags_per_seed": io.records(lags),
    "levers": io.records(lever_table.reset_index()), "levers_per_seed": io.records(lever_wander),
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "17_bound_phase.json", out)
lever_table[["passes", "of", f"{wander_cols[-1]}_rms"]]
