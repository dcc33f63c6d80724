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
# # 11 · Sensors on the hips (beyond the paper)
#
# In the paper the four sensor populations are driven by the knee angles: the knees are
# passive and compliant, so they carry what the body does. With notebook 10's best learning
# (section 11: the CPG band-limited at 2 Hz, the sensor path's low-pass at 2 Hz, the monitors'
# at 3 Hz) the bound still passes as stated in only 12 of 30 seeds, and its misses are all
# the one-lag NRMSE, its readout running a little off its target's frequency, mostly fast
# (notebook 10, sections 11 and 12). Here the sensor populations read the four hip angles instead,
# with everything else as that learning.
#
# 1. **The hip map.** A hip swings over a wider range than a knee and about another mean. The
#    sensor path was made for knees (SPEC §4: normalise, low-pass, per-leg map), so each hip
#    angle first becomes a knee-equivalent angle: a per-leg linear map that gives it, under
#    the teacher, the knee's mean and SD (`experiments.hip_sensor_map`: the gait's target
#    played open loop from home, measured over 20-40 s). The sensor populations then work
#    over the range the knees give them.
# 2. **The tests of notebook 10 section 4** (30 s free run, push, flip, sensors cut on seeds
#    0-4; free run and push on held-out seeds 10-14) for the refined walk, the written walk
#    and the bound, with the hips and with the knees (the knee runs are notebook 10 section
#    11's).
# 3. **The pass rate over seeds 200-219**, free run only, with the hips and with the knees.
# 4. **What a hip sensor carries.** A hip follows its servo, and the servo follows the
#    readout's own command. How much of a hip sensor's signal is that command, and how much
#    of a knee sensor's.
#
# This is not the paper's method, and not a choice made on these seeds. The idea came from
# runs outside the notebooks, made before this notebook existed: the bound and the walks with
# hip sensors, on reservoir seeds 300-309 (used by no notebook) and, for the bound, on seeds
# 200-209, the first half of section 3's seeds. Those runs mapped the hips with numbers from
# the bound's learning runs (the teacher in the loop, seeds 100-104) for every gait (and, for
# the written walk, also with its own); this notebook maps each gait with its own. Seeds
# 0-4, 10-14 and 210-219 had not been run with hip sensors before.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
n_populations = 300
condition = "tuned+lp3+s2"  # experiments.condition_loop: notebook 10 section 11's filters
open_loop_s = 40.0
ramp_s = 120.0
test_s = 30.0
target_lowpass_hz = 2.0     # notebook 10's band-limited target
gaits_to_run = ["walking-refined", "walking", "bounding"]
rate_seeds = list(range(200, 220))  # notebook 10 section 9's seeds
rate_batch = 10                     # learned in batches of this many
command_lags = 50                   # section 4: lags searched for the best fit (loop steps:
                                    # 1 s, more than a cycle of every gait)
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

from tigrillo_lib import experiments, metrics, plots
from tigrillo_lib.infra import io, paths, stats
from tigrillo_lib.sensors import SensorPath

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
if smoke:
    n_seeds, n_populations, open_loop_s, ramp_s, test_s = 2, 30, 4.0, 8.0, 12.0
    held_out_seeds, rate_seeds, rate_batch = held_out_seeds[:1], rate_seeds[:2], 2
seeds = [seed + i for i in range(n_seeds)]
LEGS = experiments.LEG_COLS
SEED_SETS = experiments.seed_sets(seeds, held_out_seeds)  # notebooks 09 and 10's
JOINTS = {"knee": condition, "hip": f"{condition}+hip"}  # the sensors' condition names
COLORS = {"knee": "tab:gray", "hip": "tab:purple"}
t_start = time.perf_counter()


def experiment(g, joint, **kw):
    """Notebook 10 section 11's learning of gait ``g`` (so the knee runs are its cache
    entries), with the sensors on ``joint``."""
    return experiments.notebook_experiment(g, JOINTS[joint], n_populations=n_populations,
                                           open_loop_s=open_loop_s, ramp_s=ramp_s, test_s=test_s,
                                           target_lowpass_hz=target_lowpass_hz, **kw)


# %% [markdown]
# ## 1 · The hip map
#
# Per gait and leg: the knee's and the hip's mean and SD under the teacher (its target, 2 Hz
# band-limited, played open loop from home, 20-40 s), and the map
# `knee-equivalent = shift + gain * hip` that gives the hip the knee's mean and SD.

# %%
hip_maps = {g: experiments.hip_sensor_map(g, experiment(g, "knee", disturbances=()).loop,
                                          target_lowpass_hz) for g in gaits_to_run}
for g in gaits_to_run:  # the experiment with '+hip' carries that map
    s = experiment(g, "hip", disturbances=()).loop.sensors
    assert (s.joint, s.hip_gain, s.hip_shift_deg) == ("hip", hip_maps[g]["hip_gain"],
                                                      hip_maps[g]["hip_shift_deg"])
MAP_COLS = ["knee_mean_deg", "knee_sd_deg", "hip_mean_deg", "hip_sd_deg", "hip_gain",
            "hip_shift_deg"]
hip_map_table = pd.DataFrame([{"gait": g, "leg": leg, **{c: m[c][j] for c in MAP_COLS}}
                              for g, m in hip_maps.items() for j, leg in enumerate(LEGS)])
hip_map_table.set_index(["gait", "leg"]).round(3)

# %% [markdown]
# A hip swings 1.3 to 6 times as far as its knee (SD 26-65° against 6-20°), so the gains
# are 0.17-0.79. The map differs between gaits: the bound swings its hind hips with an SD of
# 65°, the walks theirs with 26-32°.

# %% [markdown]
# ## 2 · The tests of notebook 10 section 4, with the hips and with the knees

# %%
def faster_pct(m):
    """The readout's frequency against its target's, in % (positive: faster)."""
    return 100 * (m["freq_readout_hz"] / m["freq_target_hz"] - 1)


runs, tables = {}, []
for g in gaits_to_run:
    for joint in JOINTS:
        for set_name, (set_seeds, kw) in SEED_SETS.items():
            r = experiments.cached_train_and_test(experiment(g, joint, **kw), set_seeds)
            runs[g, joint, set_name] = r
            tables.append(r.metrics.assign(gait=g, sensors=joint, seed_set=set_name))
            print(f"{g:16s} {joint:5s} {set_name:10s} {r.status}  "
                  f"learning wall {r.timing['learning_wall_s']:.0f} s")
metrics_all = pd.concat(tables, ignore_index=True)
metrics_all["faster_pct"] = faster_pct(metrics_all)
counts = experiments.criterion_counts(metrics_all, ["gait", "sensors", "seed_set"])
free = experiments.with_passes(metrics_all[metrics_all["test"] == "free_run"])
COMPARED = ["seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse", "nrmse_windowed",
            "phase_err_deg", "upright_min", "distance_ratio", "heading_distance_ratio"]
free[["gait", "sensors", *COMPARED]].round(3)

# %%
counts

# %% [markdown]
# After the push and the flip: the cycles until the gait is back (frequency and phase
# relations within tolerance) and whether the robot stays upright; with the sensors cut
# (DC held at 0): the frequency error and the one-lag NRMSE.

# %%
disturbed = metrics_all[metrics_all["test"] != "free_run"]
disturbed[["gait", "sensors", "test", "seed_set", "seed", "status", "cycles_to_recover",
           "recovered_5_cycles", "recovered_upright", "freq_err_rel", "nrmse"]].round(3)

# %%
panels = [("free_run", "nrmse", experiments.NRMSE_MAX, "free run: one-lag NRMSE"),
          ("free_run", "freq_err_rel", experiments.FREQ_TOL_REL,
           "free run: frequency error (relative)"),
          ("free_run", "distance_ratio", experiments.DISTANCE_RATIO_MIN,
           "free run: distance along x / open loop"),
          ("push", "cycles_to_recover", experiments.RECOVERY_CYCLES_MAX,
           "push: cycles until the gait is back")]
fig, axes = plt.subplots(len(gaits_to_run), len(panels), figsize=(12, 2.5 * len(gaits_to_run)),
                         constrained_layout=True, squeeze=False)
for row, g in zip(axes, gaits_to_run, strict=True):
    for ax, (test, col, thr, title) in zip(row, panels, strict=True):
        m = metrics_all[(metrics_all["gait"] == g) & (metrics_all["test"] == test)]
        plots.per_seed_panel(ax, m, col, thr, set_col="seed_set", sets=SEED_SETS,
                             group_col="sensors", colors=COLORS, title=f"{g}: {title}",
                             legend=ax is row[0])
    row[1].set_yscale("log")
plots.savefig(fig, FIG / "11_hip_tests.png")

# %% [markdown]
# **The bound passes every free-run criterion as stated in 5 of 5 seeds 0-4 and 5 of 5
# held-out seeds** with the hips (with the knees: 1 and 2). Its one-lag NRMSE is 0.06-0.15
# (knees 0.26-0.78) and its windowed NRMSE 0.05-0.06 (0.15-0.22); it runs within 0.23 % of
# its target's frequency (knees: up to 1.08 % off) and travels 106-113 % of its target's
# distance along x. Pushed, its gait is back at once and it stays upright in 10 of 10
# (knees: back within a cycle, upright in 10 of 10); flipped, its gait is back at once in 5
# of 5 (knees: after 0.25-3.25 cycles). Measured against the CPG itself rather than the
# band-limited target it was taught, it passes in 3 and 2 of 5 (knees: none).
#
# **The walks gain little or lose.** The written walk's waveform is closer in 7 of 10 seeds
# (windowed NRMSE 0.06-0.08, knees 0.12-0.13 in all 10) and worse in 3 (0.15-0.88); its
# one-lag NRMSE meets 0.35 in 8 of 10, as with the knees. It still walks in arcs: the
# distance along x fails in 8 of 10, and it passes as stated in 2 of 5 and none of 5 (knees:
# 1 and 0). The refined walk passes in none of 5 and 3 of 5 (knees: 2 and 3): in its free
# run it falls (torso more than 60° from vertical) in 3 of 5 seeds 0-4 and 1 of 5 held-out
# seeds, which it never does with the knees, and after the push it is upright in 6 of 10
# (knees 9 of 10).
#
# With the sensors cut (DC held at 0) no gait survives, with the hips as with the knees:
# each run diverges (5 of 15 with the knees, 3 of 15 with the hips) or its robot nearly stands
# still (one-lag NRMSE 1.13-1.44, at most 8 % of its target's distance along x; 4 of those
# 22 robots fall).

# %% [markdown]
# ## 3 · The pass rate over seeds 200-219
#
# Free run only, learned in batches of 10, with the hips and with the knees. Per reading of
# the pass (`experiments.PASS_READINGS`): the rate, its 95 % Wilson interval, and the chance of
# passing in at least 4 of 5 seeds at that rate (what the issue asks).

# %%
def free_rate_runs(g, joint):
    """Gait ``g`` with the sensors on ``joint`` on ``rate_seeds``, free run only: its free-run
    rows with the passes and ``faster_pct``."""
    fr = experiments.cached_metrics(experiment(g, joint, disturbances=(), sensors_cut_test=False),
                                    rate_seeds, batch=rate_batch)
    fr = experiments.with_passes(fr[fr["test"] == "free_run"])
    return fr.assign(gait=g, sensors=joint, faster_pct=faster_pct(fr))


rate_free = pd.concat([free_rate_runs(g, joint) for g in gaits_to_run for joint in JOINTS],
                      ignore_index=True)
pass_rate = stats.pass_rates(rate_free, ["gait", "sensors"],
                             [c for c, _, _ in experiments.PASS_READINGS])
pass_rate.set_index(["gait", "sensors", "reading"]).round(3)

# %% [markdown]
# Which criterion each miss fails (as stated; a NaN misses), and the readout's frequency
# against the target's over the 20 seeds (`faster_pct`, mean and SD; positive: faster).

# %%
miss_rows = []
for (g, joint), fr in rate_free.groupby(["gait", "sensors"], sort=False):
    missed = ~experiments.criteria_met(fr)
    miss_rows.append({"gait": g, "sensors": joint, "n": len(fr),
                      **missed.sum().astype(int).to_dict(),
                      "faster_mean_pct": fr["faster_pct"].mean(),
                      "faster_sd_pct": fr["faster_pct"].std(),
                      "n_faster": int((fr["faster_pct"] > 0).sum())})
misses = pd.DataFrame(miss_rows).set_index(["gait", "sensors"])
misses.round(3)

# %%
fig, ax = plt.subplots(figsize=(7, 3.2), constrained_layout=True)
shown = pass_rate[pass_rate["reading"] == "passes"]
for i, g in enumerate(gaits_to_run):
    for j, joint in enumerate(JOINTS):
        r = shown[(shown["gait"] == g) & (shown["sensors"] == joint)].iloc[0]
        x = 3 * i + j
        ax.errorbar(x, r["rate"], yerr=[[r["rate"] - r["ci_low"]], [r["ci_high"] - r["rate"]]],
                    fmt="o", color=COLORS[joint], capsize=3,
                    label=f"sensors on the {joint}s" if i == 0 else None)
        ax.annotate(f"{r['passes']}/{r['n']}", (x, r["rate"]), xytext=(6, -3),
                    textcoords="offset points", fontsize=7)
ax.axhline(0.8, color="k", ls=":", lw=0.8)
ax.set_xticks([3 * i + 0.5 for i in range(len(gaits_to_run))], gaits_to_run)
ax.set_ylim(-0.05, 1.2)
ax.set_ylabel("passes as stated (95 % Wilson)")
ax.set_title(f"free run, seeds {rate_seeds[0]}-{rate_seeds[-1]}; dotted: 4 of 5", fontsize=9)
ax.legend(fontsize=7, loc="upper center", ncol=2)
plots.savefig(fig, FIG / "11_hip_rate.png")

# %% [markdown]
# **The bound with the hips passes as stated in 20 of 20 seeds** (rate 1.00, 95 % interval
# 0.84-1.00; with the knees 9 of 20, 0.45). Every reading of the pass is met in every seed:
# one-lag NRMSE 0.06-0.15, windowed 0.05-0.06, distance along x 106-113 %. Its frequency
# bias is gone: -0.02 % ± 0.12 (mean ± SD; knees +0.45 % ± 0.52, 15 of 20 faster). Over
# the 30 test seeds of sections 2 and 3 it passes in 30 (knees 12). Of these seeds, 200-209
# had been used for the bound with hip sensors before this notebook (with another map); on
# the 20 that had not (0-4, 10-14, 210-219) it passes in 20.
#
# **The walks do not gain.** The refined walk passes in 11 of 20 (knees 15 of 20): of its 9
# misses, 8 fail the distance along x and 3 the one-lag NRMSE; 2 of these free runs fall and
# fail all three (with the knees none falls). The written walk passes in 2 of 20 (knees 4
# of 20): it keeps its frequency (-0.06 % ± 0.22) but walks in arcs (17 misses on the
# distance along x).

# %% [markdown]
# ## 4 · What a hip sensor carries
#
# In the free run of seeds 0-4 (the sensors' input and the motor command are both in the
# trace): each leg's sensed angle (the knee, or the hip as knee-equivalent) fitted linearly by
# the same leg's motor command some loop steps earlier (the best of 0-50 steps, up to 1 s,
# more than one cycle of every gait), after the first 2 s. R² near 1: the sensor carries the
# readout's own command, delayed.

# %%
def sensed(r, f):
    """The angles ``[T, 4]`` run ``r``'s sensor path took in frame ``f``: the knees, or the
    hips as knee-equivalent angles (``SensorPath.knee_equivalent``, the identity for knees)."""
    cfg = r.experiment.loop.sensors
    return SensorPath(cfg).knee_equivalent(f[[f"{cfg.joint}_{leg}" for leg in LEGS]].to_numpy())


def command_fit(r, b, max_lag):
    """Per leg: the best R² of run ``r``'s sensed angle on the command ``lag`` steps before,
    and that lag (learner ``b``'s free run after its transient)."""
    f = r.tests["free_run"].query("learner == @b")
    f = f[f["time_s"] >= f["time_s"].iloc[0] + experiments.TRANSIENT_S]
    out = []
    for leg, s in zip(LEGS, sensed(r, f).T, strict=True):
        u = f[f"command_{leg}"].to_numpy()
        fits = [(np.corrcoef(u[: len(u) - lag], s[lag:])[0, 1] ** 2, lag)
                for lag in range(max_lag + 1)]
        out.append(max(fits))
    return out


fit_rows = []
for g in gaits_to_run:
    for joint in JOINTS:
        r = runs[g, joint, next(iter(SEED_SETS))]
        for b, s in enumerate(r.seeds):
            if r.tests["free_run"].query("learner == @b").empty:
                continue
            for leg, (r2, lag) in zip(LEGS, command_fit(r, b, command_lags), strict=True):
                fit_rows.append({"gait": g, "sensors": joint, "seed": s, "leg": leg,
                                 "r2": r2, "lag_steps": lag})
command_fits = pd.DataFrame(fit_rows)
fit_summary = command_fits.groupby(["gait", "sensors"], sort=False).agg(
    r2_median=("r2", "median"), r2_min=("r2", "min"), r2_max=("r2", "max"),
    lag_median_steps=("lag_steps", "median"))
fit_summary.round(3)

# %% [markdown]
# A hip sensor is the command: one loop step (20 ms) later, the command explains 98-100 %
# of a hip's variance in every leg and seed of every gait (R² 0.984-0.999). A knee sensor is
# not, at any delay up to 1 s: R² 0.22-0.89. So with the hips the readout mostly reads back
# its own output, delayed and low-passed by the servo and the sensor path, much as in
# Sussillo and Abbott's FORCE network, whose output is fed back to it; what is left for the
# body is at most the 0.1-1.6 % of a hip's variance the command does not explain. We read this as
# the loop closing mostly through the readout's output rather than through the body, which
# may be why the bound's frequency holds; that reading is not tested further here. It does
# not keep the walks from walking in arcs, and with the hips the refined walk falls more
# often. The knees, the paper's sensors, carry far more of the body's answer to the command.

# %%
fig, axes = plt.subplots(len(gaits_to_run), 2, figsize=(10, 2.3 * len(gaits_to_run)),
                         constrained_layout=True, squeeze=False, sharex=True)
for row, g in zip(axes, gaits_to_run, strict=True):
    for ax, joint in zip(row, JOINTS, strict=True):
        r = runs[g, joint, next(iter(SEED_SETS))]
        f = r.tests["free_run"].query("learner == 0")
        t = f["time_s"].to_numpy() - f["time_s"].iloc[0]
        keep = (t >= 10) & (t <= 13)
        plots.leg_lines(ax, t[keep], sensed(r, f)[keep])
        ax.set_title(f"{g}, seed {r.seeds[0]}: sensors on the {joint}s "
                     f"({'knee-equivalent ' if joint == 'hip' else ''}deg)", fontsize=8)
    row[0].legend(ncol=4, fontsize=6, loc="upper right")
for ax in axes[-1]:
    ax.set_xlabel("time in the free run (s)")
plots.savefig(fig, FIG / "11_hip_signals.png")

# %% [markdown]
# ## In short
#
# - With sensors on the hips (a deviation from the paper: its sensors are the knees) and
#   notebook 10 section 11's learning, **the bound passes every free-run criterion as stated
#   in 30 of 30 seeds** (knees: 12 of 30), recovers its gait at once after every push and
#   flip, and stays upright after every push.
# - The walks do not gain: the refined walk passes in 14 of 30 (knees 20 of 30) and falls
#   more often, the written walk in 4 of 30 (knees 5 of 30).
# - A hip sensor carries the readout's own command (R² above 0.98 one step later; a knee at
#   most 0.89 at any delay up to 1 s): with the hips the loop feeds the readout mostly its own
#   output back.
# - With the sensors cut no gait survives, with either sensor.
#
# ## Summary over seeds (mean, SD, count passing)

# %%
summary = metrics.summarise_over_seeds(
    metrics_all, metrics=list(experiments.CRITERIA), by=["gait", "sensors", "seed_set", "test"],
    thresholds=experiments.CRITERIA)


out = {
    "smoke": smoke, "seeds": seeds, "held_out_seeds": held_out_seeds,
    "n_populations": n_populations, "conditions": JOINTS,
    "durations_s": {"open_loop": open_loop_s, "ramp": ramp_s, "test": test_s},
    "target_lowpass_hz": target_lowpass_hz,
    "hip_map": {"span_s": list(experiments.HIP_MAP_SPAN_S), "per_leg": io.records(hip_map_table)},
    "per_seed": io.records(metrics_all),
    "pass_counts": [{"gait": g, "sensors": j, "seed_set": s,
                     **{k: None if pd.isna(v) else int(v) for k, v in row.items()}}
                    for (g, j, s), row in counts.iterrows()],
    "pass_rate": {"seeds": rate_seeds, "rates": io.records(pass_rate),
                  "misses": io.records(misses.reset_index()), "per_seed": io.records(rate_free)},
    "command_fit": {"max_lag_steps": command_lags, "summary": io.records(fit_summary.reset_index()),
                    "per_leg": io.records(command_fits)},
    "summary": io.records(summary),
    "wall_s": {" ".join(k): r.timing for k, r in runs.items()},
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "11_hip_sensors.json", out)
summary
