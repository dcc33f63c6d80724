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
# # 10 · A target the readout can follow: the CPG band-limited (beyond the paper)
#
# In notebooks 05 and 09 the walk learned with `tuned+lp4 r120` keeps its frequency and its
# phase relations in the free run, but it walks in arcs: its forward distance fails the
# criterion in most seeds, although the target CPG, played open loop, goes nearly straight.
# This notebook measures why, and tries a change of target (and then three of the learning
# schedule).
#
# 1. **What the readout gets wrong.** The free run's readout and target are each averaged
#    over their own cycle, and compared harmonic by harmonic (`tigrillo_lib.studies.waveform`). The
#    error splits into what the left and right leg of a pair share (*common*) and what
#    differs between them (*asymmetric*).
# 2. **Which part turns the robot.** Each part is put back on the target and played open loop
#    on the body from home.
# 3. **A band-limited target.** The gait's CPG output passed through a causal low-pass (3rd
#    order Butterworth, `experiments.band_limited`) is taught instead of the CPG itself
#    (`GaitExperiment.target_lowpass_hz`). The filter is causal, so a robot could run it
#    online after its CPG. The cut-off is chosen among 2, 3, 4 and 6 Hz on reservoir seeds
#    100-104, which the tests below do not use.
# 4. **The tests of notebook 05** (30 s free run, push, flip, sensors cut on seeds 0-4; free
#    run and push on held-out seeds 10-14) for the refined walk (notebook 09), the written
#    walk and the bound, each taught the band-limited target, against the same runs taught the
#    CPG. A band-limited run is judged against the target it was taught (the readout's NRMSE,
#    and the distance the band-limited target walks open loop). It is also judged against the
#    CPG itself (the columns ending `_vs_cpg`).
# 5. **What the one-lag NRMSE asks of the frequency.** A perfect copy of each target, run a
#    little off its frequency, scored as the free runs are.
# 6. **A learning schedule for a tighter frequency.** A longer mixing ramp and a ramp to a
#    higher final F, chosen on seeds 100-104 for the written walk and the bound, then tested
#    as in section 4.
# 7. **A longer open-loop phase.** RLS learns longer with the body driven by the target alone
#    (F = 0) before the ramp: chosen on seeds 100-104 by section 6's rule, then tested as in
#    section 4.
# 8. **Is a seed's frequency error its own?** Whether the seeds rank alike, nearest to farthest
#    from the target's frequency, under every learning of sections 4, 6 and 7.
# 9. **The pass rate over 20 more seeds.** Section 4's learning of both walks and the bound,
#    taught the band-limited target, free run only, on seeds 200-219: how often each reading
#    of the pass is met.
# 10. **What the one-lag NRMSE measures.** The free run's phase against its target, cycle by
#     cycle, and a copy of the target perfect in waveform played with the readout's timing,
#     scored as the readout is; and for the bound, whether a reservoir twice as large or
#     with half the noise holds the phase more steadily.
# 11. **A steadier loop.** The sensor path's and the monitors' low-pass cut-offs, chosen for
#     the bound on seeds 100-104, then tested on all three gaits as in section 4, and the
#     pass rate with them over section 9's seeds.
# 12. **Section 11's filters with section 6's schedules.** The readout's frequency in section
#     11's pass-rate runs, then section 6's schedules again with section 11's filters, chosen
#     for the refined walk and the bound on seeds 100-104 and tested as in section 11.
#
# This is not the paper's method. The paper teaches the CPG's output as it is.
#
# The idea came from the measurements of sections 1-2, made first outside the notebooks.
# Before the rule below was fixed, 3 Hz and 4 Hz were tried on the refined walk of that time
# (notebook 09 has since refined another, from another written walk) with seeds 0-4, and
# 3 Hz also on the held-out seeds 10-14, the bound and the written walk. The choice in
# section 3 is made on seeds 100-104 by a rule fixed before it ran.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
check_seeds = [100, 101, 102, 103, 104]  # the choice of cut-off (notebooks 02 and 09's)
n_populations = 300
condition = "tuned+lp4"        # experiments.condition_loop, as notebooks 05 and 09
open_loop_s = 40.0
ramp_s = 120.0                 # as notebooks 05 and 09 for that condition
test_s = 30.0
cutoffs_hz = [2.0, 3.0, 4.0, 6.0]  # band limits compared on check_seeds
analysed_gait = "walking-refined"  # sections 1-3
gaits_to_run = ["walking-refined", "walking", "bounding"]
schedule_gaits = ["walking", "bounding"]  # section 6
schedule_ramps_s = [120.0, 240.0]          # section 6: mixing ramps compared on check_seeds
schedule_f_max = [0.95, 0.99]              # section 6: F at the end of the ramp
open_loop_candidates_s = [40.0, 120.0, 240.0]  # section 7: open-loop phases on check_seeds
rate_gaits = ["walking-refined", "walking", "bounding"]  # section 9: the pass rate of these
variant_gait = "bounding"  # section 10: learned with a larger reservoir and with less noise
sensor_cutoffs_hz = [3.0, 2.5, 2.0]   # section 11: the sensor path's low-pass (3 Hz: SPEC)
monitor_cutoffs_hz = [4.0, 3.0, 2.0]  # section 11: the monitors' low-pass (4 Hz: `condition`)
filter_gaits = ["walking-refined", "walking", "bounding"]  # section 11: tested with the choice
filter_rate_gaits = ["walking-refined", "bounding"]  # section 11: and their pass rate on rate_seeds
rate_seeds = list(range(200, 220))  # on these seeds,
rate_batch = 10                     # learned in batches of this many
n_harmonics = 6
bins = 50
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
import inspect
import time

import matplotlib.pyplot as plt
import matplotlib.ticker as mticker
import numpy as np
import pandas as pd
import torch

from tigrillo_lib import cpg, experiments, gaits, metrics, plots
from tigrillo_lib.infra import io, paths, stats
from tigrillo_lib.studies import waveform

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
if smoke:
    n_seeds, n_populations, open_loop_s, ramp_s, test_s = 2, 30, 4.0, 8.0, 12.0
    held_out_seeds, check_seeds, cutoffs_hz = held_out_seeds[:1], check_seeds[:1], [3.0]
    schedule_ramps_s = [ramp_s, 2 * ramp_s]
    open_loop_candidates_s = [open_loop_s, 3 * open_loop_s]
    rate_seeds, rate_batch = rate_seeds[:2], 2
    sensor_cutoffs_hz, monitor_cutoffs_hz = [3.0, 2.0], [4.0]
    gaits_to_run = filter_gaits = rate_gaits = ["walking-refined", "bounding"]
    schedule_gaits = filter_rate_gaits = ["bounding"]
seeds = [seed + i for i in range(n_seeds)]
LEGS = experiments.LEG_COLS
FS = experiments.FS_HZ
SEED_SETS = experiments.seed_sets(seeds, held_out_seeds)  # notebook 09's: held-out, no flip
t_start = time.perf_counter()


def experiment(gait, lowpass_hz=None, ramp=None, open_loop=None, filters=None, **kw):
    """Notebook 09's experiment (so a CPG-taught run is the same cache entry), with the
    target optionally band-limited, and another mixing ramp (section 6), open-loop phase
    (section 7) or ``filters = (sensor cut-off, monitor cut-off)`` in Hz (section 11: the
    condition's preset with ``+lp<monitor>+s<sensor>``, the monitors' low-pass
    ``LoopConfig.monitor_filter_hz`` and the sensor path's ``SensorConfig.cutoff_hz``)."""
    cond = condition
    if filters is not None:
        sensor_hz, monitor_hz = filters
        cond = f"{experiments.parse_condition(condition).preset}+lp{monitor_hz:g}+s{sensor_hz:g}"
    return experiments.notebook_experiment(gait, cond, n_populations=n_populations,
                                           open_loop_s=open_loop_s if open_loop is None else open_loop,
                                           ramp_s=ramp_s if ramp is None else ramp,
                                           test_s=test_s, target_lowpass_hz=lowpass_hz, **kw)


def free_span(frame, learner):
    """One learner's free run after its transient (what the metrics measure)."""
    f = frame[frame["learner"] == learner]
    return f[f["time_s"] >= f["time_s"].iloc[0] + experiments.TRANSIENT_S]


print(f"smoke={smoke} seeds={seeds} held-out={held_out_seeds} check={check_seeds} "
      f"condition={condition} ramp={ramp_s} s cut-offs={cutoffs_hz} Hz")

# %% [markdown]
# ## 1 · What the readout gets wrong, harmonic by harmonic
#
# The refined walk taught the CPG (notebook 09's runs, seeds 0-4). For each seed, the free
# run's readout (folded on its own frequency) against the target (on its own). The table
# gives each harmonic's error magnitude in degrees, as RMS over the seeds, for the pair of
# front legs and the pair of hind legs. For scale, the target's own magnitudes are given too.

# %%
base = experiments.cached_train_and_test(experiment(analysed_gait, **SEED_SETS[
    f"seeds {seeds[0]}-{seeds[-1]}"][1]), seeds)
f_gait = gaits.load_gait(experiments.gait_file(analysed_gait)).params.frequency_hz


def error_parts(frame, b):
    f = free_span(frame, b)
    r = waveform.harmonic_errors(f[[f"readout_{k}" for k in LEGS]].to_numpy(),
                                 f[[f"target_{k}" for k in LEGS]].to_numpy(), FS,
                                 n_harmonics=n_harmonics, bins=bins)
    common, asym = waveform.left_right_split(r["error"])
    return r, common, asym


parts = {s: error_parts(base.test, b) for b, s in enumerate(base.seeds)}


def rms_over_seeds(values):
    return float(np.sqrt(np.mean(np.abs(np.stack(values)) ** 2)))


rows = []
for pair, cols in (("front", [0, 1]), ("hind", [2, 3])):
    for h in range(n_harmonics + 1):
        rows.append({
            "pair": pair, "harmonic": h,
            "frequency_hz": h * parts[base.seeds[0]][0]["f_target_hz"],
            "target_deg": rms_over_seeds([r["target"][h, cols] for r, _, _ in parts.values()]),
            "error_deg": rms_over_seeds([r["error"][h, cols] for r, _, _ in parts.values()]),
            "common_deg": rms_over_seeds([c[h, cols] for _, c, _ in parts.values()]),
            "asymmetric_deg": rms_over_seeds([a[h, cols] for _, _, a in parts.values()])})
harm = pd.DataFrame(rows)
harm.round(2)

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 3.4), constrained_layout=True, sharey=True)
for ax, (pair, h) in zip(axes, harm.groupby("pair", sort=False), strict=True):
    x = h["harmonic"].to_numpy()
    ax.bar(x - 0.3, h["target_deg"], 0.2, color="0.75", label="target")
    ax.bar(x - 0.1, h["error_deg"], 0.2, color="tab:red", label="readout error")
    ax.bar(x + 0.1, h["common_deg"], 0.2, color="tab:purple", label="common to L and R")
    ax.bar(x + 0.3, h["asymmetric_deg"], 0.2, color="tab:orange", label="L-R asymmetric")
    ax.set_xticks(x, [f"{k}\n{f:.1f} Hz" for k, f in zip(x, h["frequency_hz"], strict=True)],
                  fontsize=7)
    ax.set_title(f"{pair} legs: magnitude per harmonic (RMS over seeds)", fontsize=9)
    ax.set_yscale("log")
    ax.set_ylim(0.05, 80)
axes[0].set_ylabel("deg")
axes[0].legend(fontsize=7)
plots.savefig(fig, FIG / "10_harmonic_error.png")

# %% [markdown]
# ## 2 · Which part turns the robot: each part played open loop
#
# For each seed, 30 s played open loop from home (the search's body and controls, 50 Hz held),
# with the heading change over the span after the first 2 s (`metrics.heading_change_deg`,
# stride-averaged):
#
# - the target's cycle, played as it is;
# - the target with the full periodic error (the readout's cycle);
# - the target with only the common part of the error;
# - the target with only the asymmetric part;
# - the free run's recorded motor commands (from home, not from where the free run was).
#
# The closed loop's own heading change in its free run is given beside them.

# %%
n_play = int(round(test_s * FS)) + 1


def play_50hz(signals_deg):
    """Each ``[T, 4]`` 50 Hz signal (deg) played open loop from home for ``test_s``:
    forward and planar displacement, heading change, fell."""
    with gaits.RolloutEvaluator(None, gaits.RolloutConfig(duration_s=test_s)) as ev:
        per = ev.cpg_config.steps_per_loop
        ctrl = np.deg2rad(np.stack([cpg.hold(np.asarray(s)[None], per)[0][:ev.n_steps]
                                    for s in signals_deg]))
        states = ev.rollout(ctrl).copy()
        sc = ev.score(states)
        # the torso's x, y in mujoco's full physics state [time, qpos, ...]
        m = ev.model
        q = 1 + int(m.jnt_qposadr[m.body("torso").jntadr[0]])
        xy = states[:, :, q:q + 2]
    skip = int(experiments.TRANSIENT_S * 1000 / ev.cpg_config.dt_ms)
    cyc = int(round(1000 / ev.cpg_config.dt_ms / f_gait))
    return [{"forward_m": float(sc["dx_m"][i]), "planar_m": float(sc["distance_m"][i]),
             "heading_change_deg": metrics.heading_change_deg(xy[i, skip:], cyc),
             "fell": bool(sc["fell"][i])} for i in range(len(signals_deg))]


variants = {}
for s, (r, common, asym) in parts.items():
    c_t = r["target"]
    variants[s, "target"] = waveform.synthesise(c_t, r["f_target_hz"], FS, n_play)
    variants[s, "target + full error"] = waveform.synthesise(
        waveform.with_error(c_t, r["error"]), r["f_target_hz"], FS, n_play)
    variants[s, "target + common"] = waveform.synthesise(
        waveform.with_error(c_t, common), r["f_target_hz"], FS, n_play)
    variants[s, "target + asymmetric"] = waveform.synthesise(
        waveform.with_error(c_t, asym), r["f_target_hz"], FS, n_play)
    f = base.test[base.test["learner"] == base.seeds.index(s)]
    cmd = f[[f"command_{k}" for k in LEGS]].to_numpy()
    variants[s, "recorded commands"] = np.concatenate(
        [cmd, np.repeat(cmd[-1:], max(0, n_play - len(cmd)), axis=0)])[:n_play]
replay = pd.DataFrame([{"seed": s, "played": v, **row} for (s, v), row in
                       zip(variants, play_50hz(list(variants.values())), strict=True)])
free_cl = base.metrics[base.metrics["test"] == "free_run"].set_index("seed")
for b, s in enumerate(base.seeds):
    f = free_span(base.test, b)
    replay.loc[len(replay)] = {
        "seed": s, "played": "closed loop (free run)",
        "forward_m": float(free_cl.loc[s, "distance_m"]),
        "planar_m": float(free_cl.loc[s, "planar_distance_m"]),
        "heading_change_deg": metrics.heading_change_deg(
            f[["torso_x_m", "torso_y_m"]].to_numpy(), experiments.cycle_samples(f_gait)),
        "fell": bool(free_cl.loc[s, "upright_min"] < experiments.UPRIGHT_MIN)}
replay_table = replay.pivot(index="played", columns="seed", values="heading_change_deg")
replay_table = replay_table.loc[list(dict.fromkeys(replay["played"]))]
replay_table.assign(median_abs=replay_table.abs().median(axis=1)).round(1)

# %%
fig, ax = plt.subplots(figsize=(8, 3.4), constrained_layout=True)
order = list(dict.fromkeys(replay["played"]))
for i, v in enumerate(order):
    h = replay[replay["played"] == v]["heading_change_deg"].abs().to_numpy()
    ax.plot(np.full(len(h), i) + np.linspace(-0.15, 0.15, len(h)), h, "o", ms=5)
ax.set_xticks(range(len(order)), [o.replace(" + ", "\n+ ").replace(" (", "\n(") for o in order],
              fontsize=7)
ax.set_ylabel("|heading change| over 28 s (deg)")
ax.set_title(f"{analysed_gait}: what turns the robot (one dot per seed)", fontsize=9)
plots.savefig(fig, FIG / "10_what_turns.png")

# %% [markdown]
# ## 3 · The cut-off: chosen on seeds 100-104
#
# The refined walk is taught the CPG low-passed at each cut-off, on reservoir seeds 100-104,
# free run only. The rule, fixed before the run: the cut-off with the most seeds passing as
# stated, then the most passing on the windowed NRMSE with the planar displacement, then
# the lowest median windowed NRMSE. (CPG: the same runs taught the CPG itself, for reference.)

# %%
sweep_rows = []
for hz in [None, *cutoffs_hz]:
    r = experiments.cached_train_and_test(
        experiment(analysed_gait, hz, disturbances=(), sensors_cut_test=False), check_seeds,
        progress=False)
    fr = experiments.with_passes(r.metrics[r.metrics["test"] == "free_run"])
    sweep_rows.append({
        "taught": "CPG" if hz is None else f"low-pass {hz:g} Hz", "cutoff_hz": hz,
        "status": dict(r.status),
        **{c: int(fr[c].sum()) for c, _, _ in experiments.PASS_READINGS},
        "upright": int((fr["upright_min"] >= experiments.UPRIGHT_MIN).sum()),
        "median_nrmse": float(fr["nrmse"].median()),
        "median_nrmse_windowed": float(fr["nrmse_windowed"].median()),
        "median_planar_ratio": float(fr["planar_distance_ratio"].median()),
        "open_loop_distance_m": float(fr["open_loop_distance_m"].iloc[0]),
        "wall_s": r.timing.get("learning_wall_s")})
sweep = pd.DataFrame(sweep_rows)
ranked = sweep.dropna(subset=["cutoff_hz"]).sort_values(
    ["passes", "passes_windowed_planar", "median_nrmse_windowed"],
    ascending=[False, False, True], kind="stable")
cutoff_hz = float(ranked["cutoff_hz"].iloc[0])
print(f"chosen cut-off: {cutoff_hz:g} Hz")
sweep.drop(columns=["status", "cutoff_hz"]).set_index("taught")

# %% [markdown]
# ## 4 · Taught the band-limited target: notebook 05's tests
#
# Each gait taught the CPG (notebooks 05 and 09's runs) and the CPG low-passed at the chosen
# cut-off, on seeds 0-4 (free run, push, flip, sensors cut) and on held-out seeds 10-14
# (free run, push).

# %%
runs, tables = {}, []
for g in gaits_to_run:
    for taught, hz in (("CPG", None), (f"low-pass {cutoff_hz:g} Hz", cutoff_hz)):
        for set_name, (set_seeds, kw) in SEED_SETS.items():
            r = experiments.cached_train_and_test(experiment(g, hz, **kw), set_seeds)
            runs[g, taught, set_name] = r
            tables.append(r.metrics.assign(gait=g, taught=taught, seed_set=set_name))
            print(f"{g:16s} {taught:16s} {set_name:10s} {r.status}  "
                  f"learning wall {r.timing['learning_wall_s']:.0f} s")
metrics_all = pd.concat(tables, ignore_index=True)
free = metrics_all[metrics_all["test"] == "free_run"]
cols = ["gait", "taught", "seed_set", "seed", "status", "freq_err_rel", "nrmse", "nrmse_windowed",
        "phase_err_deg", "upright_min", "distance_ratio", "planar_distance_ratio",
        "path_distance_ratio", "heading_distance_ratio", "nrmse_vs_cpg", "nrmse_windowed_vs_cpg",
        "distance_ratio_vs_cpg", "planar_distance_ratio_vs_cpg", "heading_distance_ratio_vs_cpg"]
free[cols].round(3)

# %%
dist = metrics_all[metrics_all["test"].isin(["push", "flip"])]
dist[["gait", "taught", "seed_set", "seed", "test", "status", "cycles_to_recover",
      "recovered_5_cycles", "upright_min", "upright_end", "recovered_upright"]]

# %%
cut = metrics_all[metrics_all["test"] == "sensors_cut"]
cut[["gait", "taught", "seed", "status", "diverged_after_s", "freq_err_rel", "phase_err_deg",
     "upright_min"]]

# %% [markdown]
# ### Counts: seeds meeting each criterion (of 5 in each set in a full run)
#
# The readings of notebook 05 (`passes`: as stated; `_windowed`: a lag per 3 cycles;
# `_planar`, `_path`: the displacement in the plane, the stride-averaged path; `_heading`:
# as stated, with the displacement along the heading of the free run's first cycle), against
# the taught target, and for the band-limited runs against the CPG (`_vs_cpg`). "recovered":
# frequency and phase relations back within 5 cycles; "recovered upright": that, and never
# more than 60° from upright in the test (after the flip, which puts the robot on its back:
# upright at the end of the test). Empty: not run (no flip on the held-out seeds) or not
# applicable (a run taught the CPG is judged against it already).

# %%
counts = experiments.criterion_counts(metrics_all, ["gait", "taught", "seed_set"])
counts

# %% [markdown]
# ### After the push: which of the recovery's conditions is missed
#
# `cycles_to_recover` asks each 3-cycle window after the push for the readout's frequency
# within 5 % of its own free run's, its phase relations within 30°, and every leg's amplitude
# (SD) at least half the free run's. Here are the three, per seed, in the window that starts
# 5 cycles after the push ends (the last start that counts as recovered within 5 cycles).

# %%
PUSH_END_S = experiments.NOTEBOOK_DISTURBANCES[0]["start_s"] + experiments.NOTEBOOK_DISTURBANCES[0]["duration_s"]
readout_cols = [f"readout_{k}" for k in LEGS]
# the window `cycles_to_recover` judges (its default, which `recovery_metrics` uses)
RECOVERY_WINDOW_CYCLES = inspect.signature(metrics.cycles_to_recover).parameters[
    "window_cycles"].default


def after_push(r, cycles_after=experiments.RECOVERY_CYCLES_MAX):
    """Per seed of run ``r``: the readout's amplitude, frequency and phase relations
    (`metrics.gait_deviation`) in the 3-cycle window ``cycles_after`` cycles after the push,
    against its own free run."""
    out = []
    for b, s in enumerate(r.seeds):
        f0, f1 = r.tests["free_run"], r.tests["push"]
        y0 = f0.loc[f0["learner"] == b, readout_cols].to_numpy()
        y1 = f1.loc[f1["learner"] == b, readout_cols].to_numpy()
        row = {"seed": s, **dict.fromkeys(metrics.GaitDeviation._fields, np.nan)}
        try:
            ref = metrics.gait_reference(y0[int(experiments.TRANSIENT_S * FS):], FS)
            win = int(round(RECOVERY_WINDOW_CYCLES * FS / ref.freq_hz))
            start = int(round((PUSH_END_S + cycles_after / ref.freq_hz) * FS))
            x = y1[start:start + win]
            if len(x) == win and np.isfinite(x).all():
                row.update(metrics.gait_deviation(x, FS, ref)._asdict())
        except ValueError:  # no free-run gait to compare with (a flat or diverged readout)
            pass
        out.append(row)
    return pd.DataFrame(out)


push_state = pd.concat(
    [after_push(r).assign(gait=g, taught=t, seed_set=sn) for (g, t, sn), r in runs.items()
     if "push" in r.tests], ignore_index=True)
push_state = push_state.merge(
    metrics_all.loc[metrics_all["test"] == "push",
                    ["gait", "taught", "seed_set", "seed", "cycles_to_recover", "recovered_upright"]],
    on=["gait", "taught", "seed_set", "seed"])
push_state[["gait", "taught", "seed_set", "seed", "cycles_to_recover", "recovered_upright",
            "amplitude_min_frac", "freq_err_rel", "phase_dev_max_deg"]].round(3)

# %% [markdown]
# In the committed run, 5 cycles after the push both walks taught the 2 Hz target are back in
# their gait in 10 of 10 seeds: their legs swing 93-104 % of their free-run amplitude, within
# 2.8 % of its frequency and 2.7° of its phase relations. (The walk refined before this one
# did not: taught the same target, it fell into a second, smaller and faster limit cycle of
# the closed loop in 8 of 10 seeds.) Where a walk misses the recovery here, it has tipped
# over: taught the CPG, the written walk's seeds 0-2 and the refined walk's seeds 2 and 4
# swing 8-12 % of their amplitude 5 cycles after the push, and of them only the refined
# walk's two get up and back into their gait, after 29 and 34 cycles. The bound taught the
# 2 Hz target misses it on held-out seeds 13 and 14 the same way, as does the bound taught
# the CPG on held-out seed 13.

# %% [markdown]
# ### What the committed run shows
#
# **The readout's error** (section 1, the refined walk taught the CPG, seeds 0-4). At the
# fundamental (1.44 Hz) the error is 8.0° (front) and 6.0° (hind), against the target's 60°
# and 47°. At the 2nd harmonic (2.9 Hz) it is 4.9° and 6.7° (target 11° and 16°), at the 3rd
# (4.3 Hz) 3.4° and 7.1° (target 3.7° and 9.0°). From the 4th (5.8 Hz) on, it is as large as
# the target's own magnitude or larger: those harmonics are missing from the readout. Nearly
# all of the error is common to the left and right legs. The asymmetric part is at most 1.2°
# in any harmonic (0.7-0.8° in the offset).
#
# **What turns the robot** (section 2, played open loop from home, heading change over 28 s).
# - The target's cycle: -7°.
# - With the asymmetric part of the error: -17° to 12°.
# - With the common part: -11° to 96° (median magnitude 82°); it also cuts the forward
#   distance from 9.2 m to 2.4-8.0 m.
# - With the full error: -3° to 221°; the recorded commands: 6-204°; the closed loop's own
#   free runs: 74-269°.
#
# So the harmonics the readout loses turn this walk more than its left-right differences do.
# The same loss on both sides can turn it because the walk is not exactly mirror-symmetric
# (FR 174° after FL; the hind leg leads the front one by 62° on the left, by 54° on the
# right). The open-loop replays start from home, not from where each free run is, so they do
# not reproduce each seed's turn. They show which part of the error can turn it. (Notebook 05
# had put the arcs down to left-right differences. That was from replays of the whole error,
# before it was split.)
#
# **The cut-off** (section 3, seeds 100-104, refined walk, free run):
#
# | taught | passes as stated | windowed NRMSE (median) | target's open-loop distance |
# |---|---|---|---|
# | the CPG | 0 | 0.27 | 9.8 m |
# | 2 Hz | 2 | 0.13 | 7.5 m |
# | 3 Hz | 0 | 0.14 | 8.1 m |
# | 4 Hz | 0 | 0.18 | 9.3 m |
# | 6 Hz | 0 | 0.27 | 9.5 m |
#
# The rule takes 2 Hz, the only cut-off with passes as stated. The lower the cut-off, the
# closer the readout stays to what it is taught, and the straighter the robot walks (the
# median planar displacement rises from 62 % of the target's, taught the CPG, to 95 % at
# 2 Hz). But the target also walks less far open loop.
#
# **Taught the CPG low-passed at 2 Hz** (section 4; CPG-taught in brackets):
# - **The refined walk** (notebook 09) passes as stated in 5 of 5 seeds (0) and 1 of 5
#   held-out seeds (0).
#   - On seeds 0-4: its frequency within 0.5 %, its phases within 0.9°, one-lag NRMSE
#     0.23-0.33, windowed 0.13-0.14, forward distance along x 92-103 % of its target's.
#     Against the CPG itself it passes in 4 of 5 (one-lag NRMSE 0.32-0.40, distance 70-79 %
#     of the CPG's).
#   - On the held-out seeds it walks as straight (planar displacement 90-96 %, along its first
#     cycle's heading 89-97 %), but four of the five robots face away from x when learning
#     ends (along x -11 % to 35 %). Along the first cycle's heading (`passes_heading`) it
#     passes in 4 of 5 (the fifth: one-lag NRMSE 0.39).
#   - Pushed, it is back in its gait within half a cycle and upright in 5 of 5 seeds and 5 of
#     5 held-out seeds (3 and 3). Flipped, back and upright in 5 of 5 (5).
#   - Taught the CPG it turns (planar displacement 17-97 % of the CPG's) and its one-lag NRMSE
#     is 0.44-0.99. Its 2 Hz target walks 7.5 m open loop in 28 s, its CPG 9.8 m.
# - **The written walk** passes as stated in none (0 and 0).
#   - It holds its waveform: windowed NRMSE 0.12-0.14 (0.22-0.78), frequency within 1.1 %.
#     Its 2 Hz target walks 4.9 m open loop in 28 s, its CPG 9.6 m.
#   - But it walks in arcs: its path is 100-112 % of its target's, its planar displacement
#     17-87 %, along x -86 % to 86 %. On the windowed NRMSE with the planar displacement it
#     passes in 2 of 5 and 3 of 5 (5 and 3). (The walk written before went straight taught
#     the same target: planar displacement 94-104 %.)
#   - Pushed, back in its gait within a quarter of a cycle in 10 of 10, upright in 4 of 5 and
#     5 of 5 (1 and 4); flipped, in 5 of 5 (3).
# - **The bound** passes on the windowed NRMSE with the forward distance in 5 of 5 seeds and
#   4 of 5 held-out seeds (4 and 1), forward 75-89 % of its target's. It passes as stated in
#   none: its one-lag NRMSE is 0.37-1.21, from frequency errors of up to 2.2 %. Pushed, it
#   recovers upright in 5 of 5 and 3 of 5 (5 and 4); flipped, in 5 of 5. Its 2 Hz target
#   bounds 13.0 m open loop against the CPG's 23.7 m, so against the CPG it passes in none
#   (planar 41-49 %).
# - **Sensors cut**: the readout keeps running in 2 of 5 seeds for the refined walk and 4 of 5
#   for the written walk taught the 2 Hz target, but 20-79 % off in frequency. The others, and
#   every bound, diverge within 0.26 s.
#
# So teaching a target without the harmonics the readout cannot follow makes the refined walk
# hold its waveform, go straight and recover: on seeds 0-4 it meets every free-run criterion
# as stated and recovers from every push and flip, which are the criteria for a walk.
# On the held-out seeds it walks as straight, but it passes as stated in only 1 of 5, because
# the distance is counted along x and four robots face away from it when learning ends.
# Section 9 measures its pass rate over 20 more seeds. For the written walk the band-limited
# target gives the waveform but not a straight walk, so the harmonics are not all that turns
# it. The bound fails the one-lag NRMSE in every seed (section 5). The price of the band limit
# is a target that walks less far than its CPG.

# %%
fig, axes = plt.subplots(len(gaits_to_run), 5, figsize=(17, 3.0 * len(gaits_to_run)),
                         constrained_layout=True, squeeze=False)
panels = [("free_run", "nrmse", experiments.NRMSE_MAX, "free run: NRMSE (one lag)"),
          ("free_run", "distance_ratio", experiments.DISTANCE_RATIO_MIN, "free run: forward ratio"),
          ("free_run", "planar_distance_ratio", experiments.DISTANCE_RATIO_MIN, "free run: planar ratio"),
          ("free_run", "heading_distance_ratio", experiments.DISTANCE_RATIO_MIN,
           "free run: along start heading"),
          ("push", "cycles_to_recover", experiments.RECOVERY_CYCLES_MAX,
           f"push: cycles to recover (>{plots.NEVER_RECOVERED_CYCLES:g}: at the top)")]
colors = {"CPG": "tab:gray", f"low-pass {cutoff_hz:g} Hz": "tab:blue"}

for row, g in zip(axes, gaits_to_run, strict=True):
    for ax, (test, col, thr, title) in zip(row, panels, strict=True):
        plots.per_seed_panel(ax, metrics_all[(metrics_all["test"] == test)
                                             & (metrics_all["gait"] == g)],
                             col, thr, set_col="seed_set", sets=SEED_SETS, group_col="taught",
                             colors=colors, title=f"{g} · {title}", legend=ax is row[0])
plots.savefig(fig, FIG / "10_closed_loop.png")

# %%
fig, axes = plt.subplots(2, len(gaits_to_run), figsize=(4.2 * len(gaits_to_run), 8),
                         constrained_layout=True, squeeze=False)
for col, g in enumerate(gaits_to_run):
    for row, taught in enumerate(colors):
        ax = axes[row, col]
        for set_name in SEED_SETS:
            plots.torso_paths(ax, runs[g, taught, set_name].test,
                              ls="--" if set_name == "held-out" else "-")
        ax.set_title(f"{g}, taught {taught}", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
    axes[0, col].set_ylabel("y (m)")
fig.suptitle("torso in the free run, from where learning left it (dashed: held-out seeds)",
             fontsize=10)
plots.savefig(fig, FIG / "10_free_run_paths.png")

# %%
r = runs[analysed_gait, f"low-pass {cutoff_hz:g} Hz", f"seeds {seeds[0]}-{seeds[-1]}"]
t0 = float(r.test["time_s"].iloc[0]) + experiments.TRANSIENT_S
f = r.test[(r.test["learner"] == 0) & (r.test["time_s"] >= t0) & (r.test["time_s"] <= t0 + 3.0)]
n_all = r.experiment.schedule.total_steps + experiments.steps(test_s)
cpg_t = experiments.gait_targets(gaits.load_gait(experiments.gait_file(analysed_gait)), n_all)
fig, axes = plt.subplots(4, 1, figsize=(7, 7), sharex=True, constrained_layout=True)
for ax, k in zip(axes, LEGS, strict=True):
    ax.plot(f["time_s"], cpg_t[f["step"].to_numpy(), LEGS.index(k)], color="0.6", lw=1,
            label="CPG")
    ax.plot(f["time_s"], f[f"target_{k}"], "k--", lw=1, label=f"taught: low-pass {cutoff_hz:g} Hz")
    ax.plot(f["time_s"], f[f"readout_{k}"], color=plots.LEG_COLORS[k], lw=1.2, label="readout")
    ax.set_ylabel(f"{k} (deg)")
axes[0].legend(fontsize=7, ncol=3)
axes[-1].set_xlabel("time (s)")
axes[0].set_title(f"{analysed_gait}, seed {r.seeds[0]}: free run, closed loop", fontsize=9)
plots.savefig(fig, FIG / "10_readout_vs_target.png")

# %% [markdown]
# ## 5 · What the one-lag NRMSE asks of the frequency
#
# The criteria allow the readout's frequency to be 5 % off the target's, and ask for a
# phase-aligned NRMSE of at most 0.35. Measured with one lag over the whole free run (28 s
# after the transient, about 40 cycles), a readout a little off in frequency drifts in phase
# against its target, and the drift alone costs NRMSE. Here a perfect copy of each taught
# target, run at a relative frequency error `e` (time-stretched by 1 + e), is scored against
# the target over the free run's span, with one lag and with a lag per 3 cycles. The dots
# are the free runs of section 4 (seeds 0-4 and held-out), at their measured frequency error.

# %%
drift_errs = np.array([0.0, 0.001, 0.002, 0.003, 0.004, 0.005, 0.0075, 0.01, 0.0125, 0.015, 0.02])
span = int(round((test_s - experiments.TRANSIENT_S) * FS))


def drifted(y, start, e):
    """``y[start:start + span]`` played (1 + e) times as fast (linear interpolation)."""
    at = start + np.arange(span) * (1.0 + e)
    return np.stack([np.interp(at, np.arange(len(y)), y[:, k]) for k in range(y.shape[1])], axis=1)


drift_rows = []
for g in gaits_to_run:
    gait = gaits.load_gait(experiments.gait_file(g))
    f_g = gait.params.frequency_hz
    for taught, hz in (("CPG", None), (f"low-pass {cutoff_hz:g} Hz", cutoff_hz)):
        r = runs[g, taught, f"seeds {seeds[0]}-{seeds[-1]}"]
        start = r.experiment.schedule.total_steps + int(round(experiments.TRANSIENT_S * FS))
        y = experiments.gait_targets(gait, start + 2 * span, lowpass_hz=hz)
        ref = y[start:start + span]
        for e in drift_errs:
            d = drifted(y, start, e)
            drift_rows.append({
                "gait": g, "taught": taught, "freq_err_rel": e,
                "nrmse": float(metrics.phase_aligned_nrmse(d, ref, FS).value),
                "nrmse_windowed": float(metrics.windowed_nrmse(
                    d, ref, FS, window_cycles=experiments.NRMSE_WINDOW_CYCLES, freq_hz=f_g).value)})
drift = pd.DataFrame(drift_rows)


def largest_err(t):
    """The frequency error at which a perfect waveform's one-lag NRMSE reaches NRMSE_MAX."""
    v = t["nrmse"].to_numpy()
    if not (v > experiments.NRMSE_MAX).any():  # not reached within drift_errs
        return float("nan")
    k = int(np.argmax(v > experiments.NRMSE_MAX))
    return float(np.interp(experiments.NRMSE_MAX, v[k - 1:k + 1], t["freq_err_rel"].to_numpy()[k - 1:k + 1]))


drift_limit = drift.groupby(["gait", "taught"], sort=False).apply(largest_err, include_groups=False)
print("frequency error at which a perfect waveform's one-lag NRMSE reaches "
      f"{experiments.NRMSE_MAX}:")
print((100 * drift_limit).round(2).astype(str) + " %")
drift.pivot_table(index=["gait", "taught"], columns="freq_err_rel", values="nrmse", sort=False).round(2)

# %%
fig, axes = plt.subplots(1, len(gaits_to_run), figsize=(4.2 * len(gaits_to_run), 3.6),
                         constrained_layout=True, squeeze=False, sharey=True)
for ax, g in zip(axes[0], gaits_to_run, strict=True):
    for taught, c in colors.items():
        t = drift[(drift["gait"] == g) & (drift["taught"] == taught)]
        ax.plot(100 * t["freq_err_rel"], t["nrmse"], "-", color=c, lw=1,
                label=f"perfect waveform, {taught}")
        fr = free[(free["gait"] == g) & (free["taught"] == taught)]
        ax.plot(100 * fr["freq_err_rel"], fr["nrmse"], "o", color=c, ms=4, alpha=0.8,
                label=f"free runs, taught {taught}")
    ax.axhline(experiments.NRMSE_MAX, color="k", ls=":", lw=0.8)
    x_max = 100 * 1.25 * drift_errs.max()
    beyond = int((100 * free.loc[free["gait"] == g, "freq_err_rel"] > x_max).sum())
    ax.set_xlim(-0.05, x_max)
    ax.set_xlabel("readout frequency error (%)")
    ax.set_title(g + (f" ({beyond} free run(s) beyond the axis)" if beyond else ""), fontsize=9)
axes[0, 0].set_ylabel("one-lag NRMSE over 28 s")
axes[0, 0].legend(fontsize=6)
plots.savefig(fig, FIG / "10_drift.png")

# %% [markdown]
# In the committed run, a perfect waveform reaches the one-lag NRMSE of 0.35 at a frequency
# error of 0.48-0.49 % for the 2 Hz targets, and 0.41-0.46 % for the CPGs (their sharper
# waveforms lose more to the same phase shift). Passing the NRMSE as stated therefore asks the
# readout to hold its target's frequency about ten times more closely than the 5 % that the
# frequency criterion allows. The bound's free runs lie near the perfect-waveform curve: its
# one-lag failures are mostly drift from frequency errors of up to 2.2 %, on top of a
# waveform error of 0.29-0.38 (its windowed NRMSE). The walks taught the 2 Hz target that
# fail the one-lag NRMSE drift as well: the refined walk's held-out seed 10 (0.39, 0.5 %
# off) and the written walk's seeds 1, 10 and 13 (0.60-0.75, 0.8-1.1 % off). A run can lie
# below the curve when its frequency is not steady over the free run: the FFT peak gives one
# frequency for all 28 s.

# %% [markdown]
# ## 6 · A learning schedule for a tighter frequency: chosen on seeds 100-104
#
# Section 5 asks the readout to hold its target's frequency within about 0.5 %. Two settings
# of the learning schedule could tighten it: a longer mixing ramp (240 s instead of 120 s,
# `ramp_s`), so that RLS learns longer while the body is driven more and more by the readout;
# and a ramp to F = 0.99 instead of 0.95 (`GaitExperiment.f_max`), so that the last step to
# the free run, F = 1, is smaller. Both are deviations from the paper (its ramp is 40 s to
# 0.95). The written walk and the bound, taught the 2 Hz target, are learned with each of the
# four combinations on reservoir seeds 100-104, free run only. The rule, fixed before these
# runs and before any run on seeds 0-4 or 10-14: for each gait, the most seeds passing as
# stated, then the most passing as stated with the distance along the first cycle's heading
# (`passes_heading`), then the lowest median one-lag NRMSE. (The idea and the rule came from
# runs on these check seeds outside the notebook, of three of the four combinations.)
# The chosen schedule is then tested as in section 4, on seeds 0-4 and the held-out seeds.

# %%
def schedule_label(ramp, f_max):
    return f"r{ramp:g} F{f_max:g}"


CHOICE_RULE = ["passes", "passes_heading", "-median_nrmse"]  # sections 6 and 7


def check_row(g, r, **labels):
    """A candidate's row on the check seeds (free run only): what the rule reads, and more."""
    fr = experiments.with_passes(r.metrics[r.metrics["test"] == "free_run"])
    return {"gait": g, **labels, "status": dict(r.status), "passes": int(fr["passes"].sum()),
            "passes_heading": int(fr["passes_heading"].sum()),
            "median_nrmse": float(fr["nrmse"].median()),
            "median_nrmse_windowed": float(fr["nrmse_windowed"].median()),
            "median_freq_err_rel": float(fr["freq_err_rel"].median()),
            "freq_err_rel": [round(float(v), 4) for v in fr["freq_err_rel"]],
            "upright": int((fr["upright_min"] >= experiments.UPRIGHT_MIN).sum())}


def choose(table):
    """Per gait, the candidate row first by :data:`CHOICE_RULE`, in the table's order on ties."""
    cols = [c.lstrip("-") for c in CHOICE_RULE]
    return {g: t.sort_values(cols, ascending=[c.startswith("-") for c in CHOICE_RULE],
                             kind="stable").iloc[0]
            for g, t in table.groupby("gait", sort=False)}


# (gait, open_loop_s, ramp_s, f_max) -> run: each check-seed learning once (section 8)
check_results = {}


def check_run(g, **exp_kw):
    """Gait ``g`` (taught the chosen cut-off) learned on the check seeds, free run only."""
    exp = experiment(g, cutoff_hz, disturbances=(), sensors_cut_test=False, **exp_kw)
    r = experiments.cached_train_and_test(exp, check_seeds, progress=False)
    check_results[(g, exp.open_loop_s, exp.ramp_s, exp.f_max)] = r
    return r


sched = pd.DataFrame([check_row(g, check_run(g, ramp=ramp, f_max=f_max),
                                schedule=schedule_label(ramp, f_max), ramp_s=ramp, f_max=f_max)
                      for g in schedule_gaits for ramp in schedule_ramps_s
                      for f_max in schedule_f_max])
chosen_schedule = {}
for g, best in choose(sched).items():
    chosen_schedule[g] = (float(best["ramp_s"]), float(best["f_max"]))
    print(f"{g}: chosen {best['schedule']}")
sched.drop(columns=["status", "ramp_s", "f_max"]).set_index(["gait", "schedule"]).round(4)

# %% [markdown]
# The chosen schedule on seeds 0-4 (free run, push, flip, sensors cut) and the held-out seeds
# (free run, push), against section 4's runs (the 2 Hz target with `tuned+lp4 r120`, F to
# 0.95).

# %%
def test_chosen(g, group_col, label, **exp_kw):
    """Gait ``g`` taught the chosen cut-off with ``exp_kw``, on each seed set as in section 4;
    ``({seed set: run}, metrics rows labelled group_col = label)``."""
    got, tables = {}, []
    for set_name, (set_seeds, kw) in SEED_SETS.items():
        r = experiments.cached_train_and_test(experiment(g, cutoff_hz, **exp_kw, **kw), set_seeds)
        got[set_name] = r
        tables.append(r.metrics.assign(gait=g, seed_set=set_name, **{group_col: label}))
        print(f"{g:10s} {label:12s} {set_name:10s} {r.status}  "
              f"learning wall {r.timing['learning_wall_s']:.0f} s")
    return got, tables


def beside_section4(tables, group_col, label, gaits_shown=schedule_gaits):
    """``tables`` after section 4's runs of ``gaits_shown`` taught the cut-off (labelled
    ``label`` in ``group_col``)."""
    base = metrics_all[(metrics_all["taught"] != "CPG") & metrics_all["gait"].isin(gaits_shown)]
    return pd.concat([base.drop(columns="taught").assign(**{group_col: label}), *tables],
                     ignore_index=True)


sched_tables, sched_runs = [], {}
for g, (ramp, f_max) in chosen_schedule.items():
    got, tables = test_chosen(g, "schedule", schedule_label(ramp, f_max), ramp=ramp, f_max=f_max)
    sched_runs.update({(g, k): r for k, r in got.items()})
    sched_tables += tables
base_label = schedule_label(ramp_s, 0.95)
sched_metrics = beside_section4(sched_tables, "schedule", base_label + " (section 4)")
sched_counts = experiments.criterion_counts(sched_metrics, ["gait", "schedule", "seed_set"])
sched_free = sched_metrics[sched_metrics["test"] == "free_run"]
COMPARED = ["seed_set", "seed", "status", "freq_err_rel", "nrmse", "nrmse_windowed",
            "phase_err_deg", "upright_min", "distance_ratio", "heading_distance_ratio",
            "planar_distance_ratio"]  # the free-run columns sections 6 and 7 show
sched_free[["gait", "schedule", *COMPARED]].round(3)

# %%
sched_counts

# %%
panels6 = [("free_run", "freq_err_rel", experiments.FREQ_TOL_REL / 10, "free run: frequency error "
            "(dotted: 0.5 %)"),
           ("free_run", "nrmse", experiments.NRMSE_MAX, "free run: NRMSE (one lag)"),
           ("free_run", "heading_distance_ratio", experiments.DISTANCE_RATIO_MIN,
            "free run: along start heading"),
           ("push", "cycles_to_recover", experiments.RECOVERY_CYCLES_MAX,
            f"push: cycles to recover (>{plots.NEVER_RECOVERED_CYCLES:g}: at the top)")]


def against_section4_figure(m, group_col, colors, path, gaits_shown=schedule_gaits):
    """Section 6, 7 or 11's figure: per gait of ``gaits_shown`` (a row), the panels of
    ``panels6``, each seed of ``m`` coloured by its ``group_col`` (``colors[gait]``: label ->
    colour)."""
    fig, axes = plt.subplots(len(gaits_shown), len(panels6),
                             figsize=(14, 3.0 * len(gaits_shown)), constrained_layout=True,
                             squeeze=False)
    for row, g in zip(axes, gaits_shown, strict=True):
        for ax, (test, col, thr, title) in zip(row, panels6, strict=True):
            mg = m[(m["test"] == test) & (m["gait"] == g)]
            plots.per_seed_panel(ax, mg, col, thr, set_col="seed_set", sets=SEED_SETS,
                                 group_col=group_col, colors=colors[g], title=f"{g} · {title}",
                                 legend=ax is row[0])
    plots.savefig(fig, path)


against_section4_figure(
    sched_metrics, "schedule",
    {g: {base_label + " (section 4)": "tab:blue", schedule_label(*chosen_schedule[g]): "tab:purple"}
     for g in schedule_gaits}, FIG / "10_schedule.png")

# %% [markdown]
# **In the committed run.** On the check seeds the rule takes, for the written walk, the 240 s
# ramp to 0.95: it passed as stated in 1 of 5 there (as did the 120 s ramp to 0.95; along the
# first cycle's heading no schedule passed in any), with the lowest median one-lag NRMSE
# (0.31) and frequency errors of 0.26-0.50 % (120 s: 0.07-1.57 %). For the bound it takes
# the 120 s ramp to 0.99: frequency errors of 0.21-0.90 % (to 0.95: 0.51-2.57 %), though no
# schedule passed as stated in any check seed.
#
# On the test seeds neither gain holds (section 4's runs in brackets).
# - **The written walk, 240 s ramp**: frequency errors of 0.00-0.62 % on seeds 0-4 and
#   0.23-1.02 % held-out (0.04-0.94 % and 0.04-1.13 %). As stated it passes in 1 of 5 and 0
#   of 5 (0 and 0), along the first cycle's heading in none (none). It still walks in arcs:
#   planar displacement 37-90 % of its target's, passing on the windowed NRMSE with it in 5
#   of 5 and 2 of 5 (2 and 3). Pushed, it recovers upright in 3 of 5 and 2 of 5 (4 and 5);
#   flipped, in 5 of 5. With the sensors cut all five keep running, 19-86 % off in frequency.
# - **The bound, ramp to 0.99**: frequency errors of 0.24-3.34 % and 0.84-1.54 % (0.00-2.22 %
#   and 0.59-1.03 %), one-lag NRMSE 0.47-1.19; as stated in none. On the windowed NRMSE with
#   the forward distance it passes in 4 of 5 and 5 of 5 (5 and 4). Pushed, upright in 4 of 5
#   and 5 of 5 (5 and 3); flipped, 5 of 5. With the sensors cut, all five diverge within
#   0.18 s.
#
# So the frequency errors on five check seeds did not predict those on ten others: the
# schedule does not tighten the readout's frequency in a way that carries over. Sections 4
# and 6 together give, taught the 2 Hz target, a written walk that passes as stated in at
# most 1 of 5 seeds and a bound that passes in none.

# %% [markdown]
# ## 7 · A longer open-loop phase: chosen on seeds 100-104
#
# Before the ramp, RLS learns for `open_loop_s` (40 s, the paper's) with F = 0: the body is
# driven by the target alone and the readout learns the state that gives. Here that phase
# lasts 40, 120 or 240 s (a deviation from the paper), the ramp as in section 4 (120 s to
# 0.95), for the written walk and the bound taught the 2 Hz target, on seeds 100-104, free run
# only. The choice is section 6's rule (fixed there); a choice of 40 s is section 4's runs.
# (The idea came from runs of these check seeds outside the notebook, of all six candidates.)

# %%
def open_loop_label(ol):
    return f"open loop {ol:g} s"


ol_sched = pd.DataFrame([check_row(g, check_run(g, open_loop=ol), open_loop=open_loop_label(ol),
                                   open_loop_s=ol)
                         for g in schedule_gaits for ol in open_loop_candidates_s])
chosen_open_loop = {}
for g, best in choose(ol_sched).items():
    chosen_open_loop[g] = float(best["open_loop_s"])
    print(f"{g}: chosen {best['open_loop']}")
ol_sched.drop(columns=["status", "open_loop_s"]).set_index(["gait", "open_loop"]).round(4)

# %% [markdown]
# The chosen open-loop phase on seeds 0-4 and the held-out seeds, against section 4's runs.

# %%
ol_tables, ol_runs = [], {}
for g, ol in chosen_open_loop.items():
    if ol == open_loop_s:
        print(f"{g}: chosen {open_loop_label(ol)}, section 4's runs")
        continue
    got, tables = test_chosen(g, "open_loop", open_loop_label(ol), open_loop=ol)
    ol_runs.update({(g, k): r for k, r in got.items()})
    ol_tables += tables
ol_metrics = beside_section4(ol_tables, "open_loop", open_loop_label(open_loop_s) + " (section 4)")
ol_counts = experiments.criterion_counts(ol_metrics, ["gait", "open_loop", "seed_set"])
ol_free = ol_metrics[ol_metrics["test"] == "free_run"]
ol_free[["gait", "open_loop", *COMPARED]].round(3)

# %%
ol_counts

# %%
against_section4_figure(
    ol_metrics, "open_loop",
    {g: {open_loop_label(open_loop_s) + " (section 4)": "tab:blue",
         **({open_loop_label(chosen_open_loop[g]): "tab:green"}
            if chosen_open_loop[g] != open_loop_s else {})} for g in schedule_gaits},
    FIG / "10_open_loop.png")

# %% [markdown]
# **In the committed run.** On the check seeds the rule takes, for the written walk, 240 s of
# open loop: it passed as stated in 1 of 5 there and along the first cycle's heading in 1 of 5
# (40 s: 1 and 0; 120 s: 0 and 0), with frequency errors of 0.06-0.63 % (40 s: 0.07-1.57 %;
# 120 s: 0.17-0.84 %). For the bound it keeps 40 s, section 4's runs: a longer open-loop phase
# made its frequency worse there (0.51-2.57 % at 40 s, 0.78-2.99 % at 120 s, 1.32-2.65 % at
# 240 s), and none passed as stated in any check seed.
#
# The written walk with 240 s, on seeds 0-4 and the held-out seeds (section 4's 40 s in
# brackets):
# - frequency errors of 0.03-0.38 % and 0.10-0.86 % (0.04-0.94 % and 0.04-1.13 %); one-lag
#   NRMSE 0.27-0.39 and 0.21-0.49 (0.20-0.62 and 0.21-0.75);
# - as stated it passes in 0 of 5 and 0 of 5 (0 and 0); along the first cycle's heading in 0
#   of 5 and 2 of 5 (0 and 0): it still walks in arcs (planar displacement 33-106 % of its
#   target's);
# - pushed, it recovers upright in 4 of 5 and 4 of 5 (4 and 5); flipped, in 5 of 5 (5).
#
# So on seeds 0-4 the frequency is a little tighter than with 40 s, but what keeps this walk
# from passing is that it turns, and a longer open-loop phase does not change that.

# %% [markdown]
# ## 8 · Is a seed's frequency error its own?
#
# Sections 6 and 7 each chose, on the five check seeds, a learning that tightened the frequency
# there; on the ten test seeds it did not. One reading: each seed's network has a frequency
# error of its own, which no learning chosen on other seeds can remove. Then the seeds would
# rank alike, from nearest the target's frequency to farthest, under every learning they were
# run with. Below: each seed's free-run frequency error under each learning of this notebook,
# and how well the ranks agree. The measure is the mean, over the pairs of learnings, of the
# rank (Spearman) correlation between them, with a one-sided permutation p-value: how often
# the seeds, shuffled within each learning on their own (10 000 times), agree at least as
# well. No new runs: these are the runs of sections 4, 6 and 7.

# %%
N_PERMUTATIONS = 1_000 if smoke else 10_000


def rank_agreement(wide, n_perm=N_PERMUTATIONS, rng_seed=0):
    """``(mean Spearman correlation over the pairs of columns, one-sided permutation p)`` of
    ``wide`` (seeds x learnings, no gaps); NaN with fewer than 3 seeds or 2 learnings."""
    if len(wide) < 3 or wide.shape[1] < 2:
        return float("nan"), float("nan")
    ranks = wide.rank().to_numpy()
    pairs = np.triu_indices(ranks.shape[1], 1)

    def mean_rho(r):
        return float(np.corrcoef(r, rowvar=False)[pairs].mean())

    observed = mean_rho(ranks)
    rng = np.random.default_rng(rng_seed)
    null = np.array([mean_rho(np.column_stack([rng.permutation(c) for c in ranks.T]))
                     for _ in range(n_perm)])
    return observed, float((1 + np.sum(null >= observed - 1e-12)) / (1 + n_perm))


def free_errors(frame, learning):
    """The free runs of ``frame``: gait, learning, seed, |frequency error| and the readout's
    frequency against the target's (+ faster), in %."""
    fr = frame[frame["test"] == "free_run"]
    return pd.DataFrame({"gait": fr["gait"], "learning": learning, "seed": fr["seed"],
                         "freq_err_pct": 100 * fr["freq_err_rel"].abs(),
                         "faster_pct": 100 * (fr["freq_readout_hz"] / fr["freq_target_hz"] - 1)})


test_errs = pd.concat(
    [free_errors(metrics_all[metrics_all["taught"] == t], f"4: taught {t}")
     for t in metrics_all["taught"].unique()]
    + [free_errors(t, f"6: {t['schedule'].iloc[0]}") for t in sched_tables
       if t["schedule"].iloc[0] != base_label]  # a schedule chosen as section 4's is its runs
    + [free_errors(t, f"7: {t['open_loop'].iloc[0]}") for t in ol_tables], ignore_index=True)
check_errs = pd.concat(
    [free_errors(r.metrics.assign(gait=g), f"{open_loop_label(ol)}, {schedule_label(ramp, f)}")
     for (g, ol, ramp, f), r in check_results.items()], ignore_index=True)
agreement = []
for seed_group, errs in (("test seeds", test_errs), ("check seeds", check_errs)):
    for g, e in errs.groupby("gait", sort=False):
        wide = e.pivot(index="seed", columns="learning", values="freq_err_pct").dropna()
        rho, p = rank_agreement(wide)
        agreement.append({"gait": g, "seeds": seed_group, "n_seeds": len(wide),
                          "n_learnings": wide.shape[1], "mean_spearman": rho, "p_permutation": p})
agreement = pd.DataFrame(agreement)
agreement.round(3)

# %% [markdown]
# Whether the errors have a common direction as well (a bias every seed shares, which a rank
# does not see): the readout's frequency against the target's, on the test seeds.

# %%
bias = test_errs.groupby(["gait", "learning"], sort=False)["faster_pct"].agg(
    mean_pct="mean", sd_pct="std", n_faster=lambda v: int((v > 0).sum()), n="count")
bias.round(2)

# %% [markdown]
# The test seeds' frequency errors, one line per seed across the learnings (log scale). The
# dashed line is the error at which a perfect copy of the band-limited target reaches the
# one-lag NRMSE of 0.35 (section 5).

# %%
n_gaits = test_errs["gait"].nunique()
fig, axes = plt.subplots(1, n_gaits, figsize=(4.6 * n_gaits, 3.8), squeeze=False)
for ax, (g, e) in zip(axes[0], test_errs.groupby("gait", sort=False), strict=True):
    wide = e.pivot(index="seed", columns="learning", values="freq_err_pct")[e["learning"].unique()]
    for s_, row in wide.iterrows():
        ax.plot(range(wide.shape[1]), row.to_numpy(), marker="o", lw=1,
                color="tab:blue" if s_ in seeds else "tab:orange", alpha=0.8)
    limit = drift_limit.get((g, f"low-pass {cutoff_hz:g} Hz"), np.nan)
    if np.isfinite(limit):
        ax.axhline(100 * limit, color="k", ls="--", lw=0.8)
    ax.set_xticks(range(wide.shape[1]), wide.columns, rotation=20, ha="right", fontsize=8)
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(mticker.StrMethodFormatter("{x:g}"))
    ax.yaxis.set_minor_formatter(mticker.NullFormatter())
    ax.set_title(g)
axes[0][0].set_ylabel("|frequency error| (%)")
axes[0][0].plot([], [], color="tab:blue", label=f"seeds {seeds[0]}-{seeds[-1]}")
axes[0][0].plot([], [], color="tab:orange", label="held-out")
axes[0][0].plot([], [], color="k", ls="--", lw=0.8, label="a perfect copy's one-lag NRMSE = 0.35")
axes[0][0].legend(fontsize=8)
plots.savefig(fig, FIG / "10_seed_effect.png")

# %% [markdown]
# **In the committed run.** The ranks do not agree. Over the ten test seeds the mean rank
# correlation between learnings is 0.36 for the refined walk (2 learnings, p = 0.16), -0.09
# for the written walk (4 learnings, p = 0.73) and -0.03 for the bound (3 learnings,
# p = 0.53); over the five check seeds, -0.15 for the walk (6 learnings, p = 0.94) and 0.12
# for the bound (p = 0.17). Over the test seeds no pair of learnings agrees well: the
# closest are the refined walk taught the CPG and the 2 Hz target (0.36) and the written walk
# taught the CPG and learned with 240 s of open loop (0.26). (Over the five check seeds some
# of the 15 pairs reach 0.9 and one -1.0; with five seeds such values come by chance.) A seed
# close to the target's frequency under one learning is no closer than the others under the
# next. So the frequency error is not a property of a seed's network that a choice on other
# seeds failed to see: it is set anew by each learning, and five check seeds cannot tell a
# learning that tightens it from one that was lucky there.
#
# The direction is shared where the target is hard to follow. Taught the CPG, the readout runs
# faster than its target in 9 of 10 seeds for the refined walk (+0.59 % ± 0.64) and 10 of 10
# for the bound (+1.37 % ± 0.97); the written walk, in 6 of 10 (+0.27 % ± 1.04). Taught the
# 2 Hz target, the refined walk has no bias (-0.08 % ± 0.33, 3 of 10 faster), but the bound
# still runs faster (+0.65 % ± 0.87, 7 of 10; ramped to F = 0.99, +1.18 % ± 1.11, 9 of 10;
# with a longer open-loop phase, 10 of 10 check seeds, by 0.8-3.0 %). The bound's spread
# alone, an SD of 0.9 %, is about twice the 0.49 % at which a perfect copy of its target
# reaches the one-lag NRMSE of 0.35 (section 5), so removing the bias would not be enough.

# %% [markdown]
# ## 9 · The pass rate over 20 more seeds
#
# The counts above are of 5 seeds, and section 8 says that each learning draws a seed's
# frequency error anew. A count of 5 is then a draw from a pass rate. Here is section 4's
# learning of the refined walk, the written walk and the bound (`rate_gaits`), taught the
# 2 Hz target, free run only, on seeds not used above (`rate_seeds`, learned in batches of
# `rate_batch`). (The refined walk was added after section 4's runs of 2026-12-19, in which
# it passed in 5 of 5 seeds but 1 of 5 held-out seeds.) For each reading of the
# pass: the rate with its Wilson 95 % interval, and the chance that 5 seeds drawn at that
# rate give at least 4 passes, the "4 of 5". Below it, how many seeds miss each
# criterion as stated.

# %%
READINGS = [c for c, _, _ in experiments.PASS_READINGS]  # the pass columns


def pass_rates(free_by_gait):
    """Per gait (``{gait: free-run rows with the passes}``) and reading of the pass: the rate
    with its Wilson interval, and the chance of at least 4 passes in 5 seeds at that rate
    (`stats.pass_rates`)."""
    frames = [fr.assign(gait=g) for g, fr in free_by_gait.items()]
    free = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(
        columns=["gait", *READINGS])
    return stats.pass_rates(free, ["gait"], READINGS)


def free_rate_runs(g, **exp_kw):
    """Gait ``g`` taught the chosen cut-off (:func:`experiment` with ``exp_kw``) on
    ``rate_seeds``, free run only, learned in batches of ``rate_batch``: its free-run rows
    with the passes."""
    fr = experiments.cached_metrics(
        experiment(g, cutoff_hz, disturbances=(), sensors_cut_test=False, **exp_kw),
        rate_seeds, batch=rate_batch)
    return experiments.with_passes(fr[fr["test"] == "free_run"])


rate_free = {g: free_rate_runs(g) for g in rate_gaits}

pass_rate = pass_rates(rate_free)
miss_rows = []
for g, fr in rate_free.items():
    # seeds missing each criterion as stated (a NaN misses), and the distance along the heading
    missed = ~experiments.criteria_met(fr)
    missed["distance along the heading"] = ~experiments.criteria_met(
        fr, distance="heading_distance_ratio")["distance"]
    miss_rows.append({"gait": g, "n": len(fr), **missed.sum().astype(int).to_dict()})
misses = pd.DataFrame(miss_rows).set_index("gait")
pass_rate.round(3)

# %%
misses

# %%
pd.concat({g: fr[["seed", "freq_err_rel", "nrmse", "nrmse_windowed", "distance_ratio",
                  "heading_distance_ratio", "planar_distance_ratio"]]
           for g, fr in rate_free.items()}).round(3)

# %% [markdown]
# **In the committed run.** Over seeds 200-219:
# - **The refined walk** passes as stated in 15 of 20, a rate of 0.75 (95 % interval
#   0.53-0.89). At that rate, 5 seeds give 4 or 5 passes with a chance of 0.63. It misses on
#   the distance along x in 3 seeds and on the one-lag NRMSE in 3 (0.39-0.47; one seed misses
#   both). All 20 walk straight on: 79-103 % of their target's distance along the first
#   cycle's heading, planar displacement 90-101 %. Along x 17 go 80-107 % and 3 go -18 % to
#   -4 % (they face across x when learning ends). Along the heading it passes in 17 of 20
#   (0.85, 0.64-0.95; 4 of 5 with a chance of 0.84); on the windowed NRMSE with the planar
#   distance in 20 of 20.
# - **The written walk** passes as stated in none of the 20 (0-0.16). It misses on the
#   distance along x in all 20 (-83 % to 56 % of its target's) and on the one-lag NRMSE in
#   11. It holds its waveform (windowed NRMSE 0.12-0.15) but walks in arcs: on the windowed
#   NRMSE with the planar distance it passes in 8 of 20.
# - **The bound** passes as stated in none of the 20: its one-lag NRMSE is above 0.35 in
#   all 20 (0.57-1.18). On the windowed NRMSE with the planar distance it passes in 16 of 20.
#
# So sections 4-7's counts of 5 are draws. The refined walk's 5 of 5 and 1 of 5 (section 4)
# sit either side of a rate of about three quarters: taught the 2 Hz target it passes the
# issue's free-run criteria as stated in 23 of the 35 seeds learned in this notebook (2 of 5
# check seeds in section 3, 6 of 10 in section 4, 15 of 20 here). Of the 9 that fail in
# sections 4 and 9, 7 miss on the distance along x (they face away from x) and 4 on the
# one-lag NRMSE (2 miss both); none misses the frequency criterion. The written walk turns
# whatever the target, and for the bound the one-lag NRMSE stands in the way on every seed.

# %% [markdown]
# ## 10 · What the one-lag NRMSE measures: the free run's timing
#
# Section 5 asked what a steady frequency error costs. A free run's phase need not be steady.
# Here the readout's phase against its target is measured cycle by cycle over each free run
# of section 4 (28 s after the transient, 40 cycles; `waveform.phase_path`: the phase of the
# fundamental, over all four legs). The target's own cycle is then played along that path
# (`waveform.on_phase_path`): a copy perfect in waveform that keeps the readout's timing. Its
# one-lag NRMSE is what the timing alone costs. Per gait and taught target, over the free
# runs of seeds 0-4 and the held-out seeds: how many readouts and how many of their perfect
# copies reach a one-lag NRMSE of at most 0.35, and the medians of the readout's and the
# copy's NRMSE, of the phase's spread over the run (largest minus smallest), of its wander
# about a straight line (the SD of what a steady frequency error leaves), and of its change
# from one cycle to the next (SD).

# %%
def learned_frequency_hz(r):
    """The frequency of the gait ``r`` learned (its gait file as it was then)."""
    return r.gait_json["params"]["frequency_hz"]


def free_run_timing(r, b):
    """Learner ``b``'s free-run phase path (``waveform.phase_path``) and its measures, with
    the one-lag NRMSE of the target's cycle played along it; None if it has no free run."""
    f_g = learned_frequency_hz(r)
    f = free_span(r.test, b)
    y = f[[f"readout_{leg}" for leg in LEGS]].to_numpy()
    tgt = f[[f"target_{leg}" for leg in LEGS]].to_numpy()
    m = r.metrics[(r.metrics["test"] == "free_run") & (r.metrics["seed"] == r.seeds[b])].iloc[0]
    if m["status"] != "ok" or not np.isfinite(y).all():
        return None  # a learner that diverged has no free run to time
    path = waveform.phase_path(y, tgt, FS, f_g)
    copy = waveform.on_phase_path(tgt, FS, f_g, path)
    cycle = np.arange(len(path))
    slope, icpt = np.polyfit(cycle, path, 1)
    return path, {
        "nrmse": float(m["nrmse"]), "nrmse_windowed": float(m["nrmse_windowed"]),
        "copy_nrmse": float(metrics.phase_aligned_nrmse(copy, tgt, FS).value),
        "copy_nrmse_windowed": float(metrics.windowed_nrmse(
            copy, tgt, FS, window_cycles=experiments.NRMSE_WINDOW_CYCLES, freq_hz=f_g).value),
        "drift_deg_per_cycle": float(slope), "spread_deg": float(np.ptp(path)),
        "wander_deg": float(np.std(path - (slope * cycle + icpt))),
        "step_sd_deg": float(np.std(np.diff(path)))}


timing_rows, phase_paths = [], {}
for (g, taught, set_name), r in runs.items():
    for b, s in enumerate(r.seeds):
        if (timed := free_run_timing(r, b)) is None:
            continue
        phase_paths[g, taught, set_name, s] = timed[0]
        timing_rows.append({"gait": g, "taught": taught, "seed_set": set_name, "seed": s, **timed[1]})
timing = pd.DataFrame(timing_rows, columns=[
    "gait", "taught", "seed_set", "seed", "nrmse", "nrmse_windowed", "copy_nrmse",
    "copy_nrmse_windowed", "drift_deg_per_cycle", "spread_deg", "wander_deg", "step_sd_deg"])
timing_summary = timing.groupby(["gait", "taught"], sort=False).agg(
    runs=("seed", "size"),
    readout_passes=("nrmse", lambda v: int((v <= experiments.NRMSE_MAX).sum())),
    copy_passes=("copy_nrmse", lambda v: int((v <= experiments.NRMSE_MAX).sum())),
    nrmse=("nrmse", "median"), copy_nrmse=("copy_nrmse", "median"),
    copy_nrmse_windowed=("copy_nrmse_windowed", "median"), spread_deg=("spread_deg", "median"),
    wander_deg=("wander_deg", "median"), step_sd_deg=("step_sd_deg", "median"))
timing_summary.round(3)

# %%
timing.round(3)

# %%
fig, axes = plt.subplots(1, len(gaits_to_run), figsize=(4.2 * len(gaits_to_run), 3.6),
                         constrained_layout=True, squeeze=False, sharey=True)
band = f"low-pass {cutoff_hz:g} Hz"
for ax, g in zip(axes[0], gaits_to_run, strict=True):
    for (g_, taught, set_name, s), path in phase_paths.items():
        if g_ != g or taught != band:
            continue
        held = set_name == "held-out"
        ax.plot(path, ls="--" if held else "-", lw=1, alpha=0.8,
                label=f"{'held-out ' if held else ''}seed {s}")
    ax.axhline(0.0, color="k", lw=0.6)
    ax.set_xlabel("cycle of the free run")
    ax.set_title(f"{g}, taught {band}", fontsize=9)
axes[0, 0].set_ylabel("readout phase against target (°)")
axes[0, 0].legend(fontsize=6, ncol=2)
plots.savefig(fig, FIG / "10_phase_paths.png")

# %% [markdown]
# **In the committed run.** The one-lag NRMSE is, to within about 0.1, what the readout's
# timing alone costs: the perfect copy on each free run's phase path scores from 0.12 below
# to 0.07 above the readout in 59 of the 60 runs. (The exception, the written walk taught
# the CPG on held-out seed 12, runs 2.5 % off and falls; its phase moves too far in a cycle
# to be followed.) Every readout that meets the one-lag NRMSE has a copy that does. Two
# copies meet it whose readouts do not (the bound's seed 2 taught the 2 Hz target, 0.25
# against 0.37, and the written walk's seed 1 taught the CPG, 0.32 against 0.37): there the
# waveform error tips the balance. With a lag per 3 cycles the copies score 0.04-0.21
# (0.67 for the exception): the copy's waveform is right, and only its timing is the
# readout's.
#
# Taught the 2 Hz target, the walks' phase changes from one cycle to the next with an SD of
# 3.8-6.9° and wanders 3.4-14.0° (SD) about a steady drift; over the 28 s it spans 38-62°
# for the refined walk and 37-145° for the written walk. The bound's changes by 11.8-19.6°
# a cycle, wanders 13.9-46.2° and spans 64-233°: its copies meet the NRMSE in 1 of 10, its
# readouts in none. Taught the CPG the bound's phase does the same (10.5-32.6°, 13.9-76.3°,
# 133-330°; no copy meets it). So the bound's one-lag failures are its timing. Its phase
# changes from cycle to cycle two to three times as much as the walks' taught the 2 Hz target
# (medians 13.9° against 4.8° and 6.3°), and 1.6-2.1 times as much taught the CPG (13.9°
# against 6.7° and 8.7°). A steady frequency would not save it: its seed 2, whose phase drifts
# by only 0.3° a cycle, still spans 64°.

# %% [markdown]
# ### Under the teacher's drive: how precisely the readout tracks the phase
#
# The same timing over the last 20 s of the open-loop phase of each learning of section 4
# (F = 0: the body is driven by the teacher, the target plus noise, and RLS learns): of the
# readout and of the knee angles (the sensors' source) against the target. Nothing here can
# drift, so the cycle-to-cycle SD is the jitter of each signal's phase around the clock it
# is driven by; the median and range over the learnings.

# %%
def teacher_jitter(r, b, span_s=20.0):
    """The cycle-to-cycle SD of the readout's and the knees' phase against the target over the
    last ``span_s`` of learner ``b``'s open-loop phase; None if its readout diverged there."""
    f_g = learned_frequency_hz(r)
    t_ol = r.experiment.open_loop_s
    f = r.learning[r.learning["learner"] == b]
    f = f[(f["time_s"] > t_ol - span_s) & (f["time_s"] <= t_ol)]
    tgt = f[[f"target_{leg}" for leg in LEGS]].to_numpy()
    signals = {c: f[[f"{c}_{leg}" for leg in LEGS]].to_numpy() for c in ("readout", "knee")}
    if not np.isfinite(signals["readout"]).all():
        return None
    return {f"{c}_step_sd_deg": float(np.std(np.diff(waveform.phase_path(y, tgt, FS, f_g))))
            for c, y in signals.items()}


drive_rows = []
for (g, taught, set_name), r in runs.items():
    for b, s in enumerate(r.seeds):
        if (jit := teacher_jitter(r, b)) is not None:
            drive_rows.append({"gait": g, "taught": taught, "seed_set": set_name, "seed": s, **jit})
drive = pd.DataFrame(drive_rows)
drive.groupby(["gait", "taught"], sort=False)[["readout_step_sd_deg", "knee_step_sd_deg"]].agg(
    ["median", "min", "max"]).round(1)

# %% [markdown]
# **In the committed run.** Driven by the teacher, the bound's readout already holds its
# phase less closely than the walks' do: a cycle-to-cycle SD of 4.8-8.2° taught the 2 Hz
# target, against 2.6-4.2° for the walks. (Taught the CPG the ranges overlap, 4.1-9.3°
# against 2.9-5.5°, and the medians differ: 5.9° against 3.8° and 4.3°.) Yet its knee
# angles follow the drive more regularly than the walks' do: 2.0-3.0° against 3.4-6.8°
# (taught the CPG 1.3-2.1° against 5.3-19.9°). So the bound's extra jitter under the teacher
# does not come from how its body follows the drive: the readout's reading of its phase is
# noisier. Whether that noisier reading is what makes the free run wander is tested next.

# %% [markdown]
# ### Is it the reading? A reservoir twice as large, and half the noise (check seeds 100-104)
#
# If the free run's wander came from a noisy reading of the phase, a reservoir that reads it
# better should wander less. The bound taught the 2 Hz target on check seeds 100-104 (free
# run only): with section 4's reservoir (section 6's runs), with twice the populations, and
# with the reservoir's noise halved (SD 0.1 nA, while learning and after). Per variant, over
# the five seeds: the readout's cycle-to-cycle phase SD under the teacher (as above) and in
# the free run, the phase's span in the free run, and the free-run measures.

# %%
base_exp = experiment(variant_gait, cutoff_hz, disturbances=(), sensors_cut_test=False)
half_noise_pA = base_exp.loop.reservoir.noise_sd_pA / 2
variants = {
    f"{n_populations} populations": base_exp,
    f"{2 * n_populations} populations": dataclasses.replace(
        base_exp, loop=experiments.condition_loop(condition, n_populations=2 * n_populations)),
    f"noise SD {half_noise_pA / 1000:g} nA": dataclasses.replace(
        base_exp, loop=experiments.condition_loop(condition, n_populations=n_populations,
                                                  noise_sd_pA=half_noise_pA)),
}
def learner_timing(r):
    """Per seed of run ``r`` (indexed by seed): the readout's cycle-to-cycle phase SD under the
    teacher (:func:`teacher_jitter`) and in the free run, and the free run's phase span
    (:func:`free_run_timing`); NaN where a learner has none."""
    rows = {}
    for b, s in enumerate(r.seeds):
        timed, jit = free_run_timing(r, b), teacher_jitter(r, b)
        rows[s] = {"teacher_step_sd_deg": np.nan if jit is None else jit["readout_step_sd_deg"],
                   "step_sd_deg": np.nan if timed is None else timed[1]["step_sd_deg"],
                   "spread_deg": np.nan if timed is None else timed[1]["spread_deg"]}
    return pd.DataFrame.from_dict(rows, orient="index")


variant_rows = []
for name, exp in variants.items():
    r = experiments.cached_train_and_test(exp, check_seeds, progress=False)
    timed = learner_timing(r)
    for s in r.seeds:
        m = r.metrics[(r.metrics["test"] == "free_run") & (r.metrics["seed"] == s)].iloc[0]
        variant_rows.append({
            "variant": name, "seed": s, "status": m["status"], **timed.loc[s].to_dict(),
            **{k: float(m[k]) for k in ("freq_err_rel", "nrmse", "nrmse_windowed",
                                        "distance_ratio", "upright_min")}})
variant_table = pd.DataFrame(variant_rows)
variant_table.groupby("variant", sort=False)[[
    "teacher_step_sd_deg", "step_sd_deg", "spread_deg", "freq_err_rel", "nrmse",
    "nrmse_windowed"]].agg(["median", "min", "max"]).round(3)

# %%
variant_table.round(3)

# %% [markdown]
# **In the committed run.** No. Twice the populations read the bound's phase under the
# teacher three times as steadily (a cycle-to-cycle SD of 1.6-3.0° against 3.5-9.2°, median
# 1.8° against 5.4°). Yet in the free run its phase moves about as much (13.2-25.7° a cycle
# against 10.6-15.4°, medians 14.6° and 13.4°; a span of 89-353° against 111-287°), and the
# windowed NRMSE is a little worse (0.33-0.41 against 0.28-0.34, medians 0.36 and 0.32).
# Half the noise changes neither (5.4-6.9° under the teacher; 11.7-18.0° a cycle and a span
# of 101-272° in the free run), though its windowed NRMSE is a little lower (0.26-0.33). No
# variant meets the one-lag NRMSE in any seed (0.49-1.36). So on these five seeds the bound's
# wander does not follow how noisily the reservoir reads its phase under the teacher: it is
# made once the loop is closed. What in the loop makes it (the body's contacts fed back
# through the sensors, or a loop that holds its phase only weakly) is not measured here;
# section 11 changes the filters the loop passes its signals through.

# %% [markdown]
# ## 11 · A steadier loop: the sensors' and the monitors' low-pass, chosen on seeds 100-104
#
# Two low-pass filters sit in the loop. The sensor path filters the knee angles (3rd-order
# Butterworth, 3 Hz in SPEC §4, from the authors' code), and `condition` filters the monitor
# state before the readout (3rd order, 4 Hz; notebook 05's deviation). The taught target is
# low-passed at 2 Hz (section 3), so the loop need pass little above that. Here the bound,
# taught the 2 Hz target, is learned on check seeds 100-104 (free run only) with each pair
# of cut-offs below, and the pair is chosen by section 6's rule (fixed there): the most seeds
# passing as stated, then the most passing as stated along the first cycle's heading, then
# the lowest median one-lag NRMSE. (The idea, and these candidates, came from runs on these
# check seeds outside the notebook: of the bound with 6 of the 9 pairs, with other sensor
# cut-offs, 1.5-6 Hz, with other sensor gains and RLS alphas, and of both walks with the
# sensors at 2 Hz.) Each candidate's row also gives the timing measures of section 10. The
# chosen pair is then tested on all three gaits as in section 4 (seeds 0-4 and the held-out
# seeds), against section 4's runs, and for the refined walk and the bound over section 9's
# seeds.

# %%
def filters_label(sensor_hz, monitor_hz):
    return f"sensors {sensor_hz:g} Hz, monitors {monitor_hz:g} Hz"


def timed_check_row(g, r, **labels):
    """:func:`check_row` with the medians over the seeds of section 10's timing
    (:func:`learner_timing`)."""
    return {**check_row(g, r, **labels),
            **{f"median_{k}": float(v) for k, v in learner_timing(r).median().items()}}


def tested_timing(runs, label_col, label_of):
    """Section 10's free-run timing (as ``timing``) of every learner of ``runs`` (``{(gait,
    seed set): run}``, as :func:`test_chosen` gives), labelled ``label_col = label_of(gait)``."""
    columns = [c for c in timing.columns if c != "taught"]
    return pd.DataFrame([{"gait": g, "seed_set": set_name, "seed": s, **t[1], label_col: label_of(g)}
                         for (g, set_name), r in runs.items() for b, s in enumerate(r.seeds)
                         if (t := free_run_timing(r, b)) is not None], columns=[*columns, label_col])


def timing_table(rows, group_col):
    """Median, min and max of the free runs' timing and NRMSEs, per gait and ``group_col``."""
    return rows.groupby(["gait", group_col], sort=False)[[
        "step_sd_deg", "spread_deg", "nrmse", "nrmse_windowed"]].agg(["median", "min", "max"]).round(3)


base_filters = (float(base_exp.loop.sensors.cutoff_hz), float(base_exp.loop.monitor_filter_hz))
filter_rows = []
for sensor_hz in sensor_cutoffs_hz:
    for monitor_hz in monitor_cutoffs_hz:
        r = experiments.cached_train_and_test(
            experiment(variant_gait, cutoff_hz, disturbances=(), sensors_cut_test=False,
                       filters=(sensor_hz, monitor_hz)), check_seeds, progress=False)
        filter_rows.append(timed_check_row(variant_gait, r,
                                           filters=filters_label(sensor_hz, monitor_hz),
                                           sensor_hz=sensor_hz, monitor_hz=monitor_hz))
filter_sweep = pd.DataFrame(filter_rows)
best = choose(filter_sweep)[variant_gait]
chosen_filters = (float(best["sensor_hz"]), float(best["monitor_hz"]))
print(f"{variant_gait}: chosen {best['filters']} (section 4: {filters_label(*base_filters)})")
filter_sweep.drop(columns=["gait", "status", "sensor_hz", "monitor_hz"]).set_index("filters").round(4)

# %% [markdown]
# The chosen pair on seeds 0-4 (free run, push, flip, sensors cut) and the held-out seeds
# (free run, push), for each gait, against section 4's runs (the same learning with the
# sensors at 3 Hz and the monitors at 4 Hz); and the free runs' timing as in section 10.

# %%
filter_tables, filter_runs = [], {}
if chosen_filters != base_filters:
    for g in filter_gaits:
        got, tables = test_chosen(g, "filters", filters_label(*chosen_filters), filters=chosen_filters)
        filter_runs.update({(g, k): r for k, r in got.items()})
        filter_tables += tables
base_filters_label = filters_label(*base_filters) + " (section 4)"
filter_metrics = beside_section4(filter_tables, "filters", base_filters_label, filter_gaits)
filter_counts = experiments.criterion_counts(filter_metrics, ["gait", "filters", "seed_set"])
filter_free = filter_metrics[filter_metrics["test"] == "free_run"]
filter_free[["gait", "filters", *COMPARED]].round(3)

# %%
filter_counts

# %%
# section 10's timing rows of section 4's runs taught the cut-off, then the chosen pair's
filter_timing = pd.concat(
    [timing[(timing["taught"] != "CPG") & timing["gait"].isin(filter_gaits)].drop(
        columns="taught").assign(filters=base_filters_label),
     tested_timing(filter_runs, "filters", lambda g: filters_label(*chosen_filters))],
    ignore_index=True)
timing_table(filter_timing, "filters")

# %%
against_section4_figure(
    filter_metrics, "filters",
    {g: {base_filters_label: "tab:blue",
         **({filters_label(*chosen_filters): "tab:red"} if chosen_filters != base_filters else {})}
     for g in filter_gaits}, FIG / "10_filters.png", gaits_shown=filter_gaits)

# %% [markdown]
# **In the committed run.** On the check seeds every pair with a lower cut-off than section
# 4's lowers the bound's median cycle-to-cycle phase SD, from 13.4° to 6.9-9.4°, and its
# median windowed NRMSE, from 0.32 to 0.19-0.29. Not every one lowers the median one-lag
# NRMSE (0.81; sensors 3 Hz with monitors 3 Hz: 1.01, sensors 2.5 Hz with monitors 4 Hz:
# 0.90). The rule takes the sensors at 2 Hz with the monitors at 3 Hz. It passed as stated in 3 of 5 there (median
# one-lag NRMSE 0.34); two other pairs passed in 2 and section 4's pair in none.
#
# On the test seeds (section 4's runs in brackets; seeds 0-4 and held-out together):
# - **The bound's phase moves about 40 % less** (median 8.5° a cycle against 13.9°; seed by
#   seed 0.44-0.66 of section 4's): 6.7-9.1° a cycle (11.8-19.6°), a span of
#   45-148° over the 28 s (64-233°). Its one-lag NRMSE is 0.26-0.78 (0.37-1.21), its
#   windowed NRMSE 0.15-0.22 (0.29-0.38). It travels 96-105 % of its target's distance along
#   x (75-89 %), within 0.2-1.1 % of its frequency (0.0-2.2 %). **It passes as stated in 1
#   of 5 and 2 of 5** (0 and 0): every miss is the one-lag NRMSE alone. Pushed, it recovers
#   upright in 5 of 5 and 5 of 5 (5 and 3); flipped, in 5 of 5. With the sensors cut, 2 of
#   5 diverge within 0.18 s and 3 keep running 3-57 % off in frequency (all 5 diverged).
# - **The refined walk's phase moves a little more**: 4.5-7.4° a cycle (3.8-5.5°), one-lag
#   NRMSE 0.16-0.40 (0.23-0.39), windowed 0.13-0.18 (0.13-0.15). It passes as stated in 2
#   of 5 and 3 of 5 (5 and 1). Of its five misses, three are the distance along x of a
#   robot that faces away when learning ends (3 %, 9 % and 59 %; along the first cycle's
#   heading 81-96 %) and two the one-lag NRMSE (0.38 and 0.40).
# - **The written walk**'s free run is much as it was: one-lag NRMSE 0.16-0.54 (0.20-0.75),
#   passing as stated in 1 of 5 and 0 of 5 (0 and 0). It still walks in arcs (planar
#   displacement 20-93 % of its target's). Pushed, it recovers upright in 5 of 5 and 2 of 5
#   (4 and 5): 7 of 10 against 9 of 10.
#
# So filtering the loop below the authors' 3 Hz helps the bound most, the gait whose phase
# wandered most, and lets it pass as stated for the first time, in 3 of 10 seeds. That is
# still short of 4 of 5. The refined walk gains nothing from them: it passes in 5 of 10
# against 6 of 10, one seed, and the difference runs both ways (2 against 5 on seeds 0-4, 3
# against 1 held-out); its windowed NRMSE is a little worse (median 0.16 against 0.14). Why
# the lower cut-offs steady the bound's loop is not measured here. Outside the notebook, on
# the check seeds under the teacher, the bound's knees and sensors carried no more harmonic
# content than the walks' (harmonic 2 at 0.58 of the fundamental in the knees and 0.44 in
# the sensors, against 0.53-0.69 and 0.40-0.52 for the walks). So the lower cut-offs do not
# work by removing a second harmonic only the bound has.

# %% [markdown]
# ### The pass rate with the chosen filters over section 9's 20 seeds
#
# As in section 9 (seeds 200-219, free run only), with the chosen pair, for the refined walk
# and the bound; section 9's rates (section 4's filters) beside them.

# %%
filter_rate_free = ({g: free_rate_runs(g, filters=chosen_filters) for g in filter_rate_gaits}
                    if chosen_filters != base_filters else {})
filter_rate = pass_rates(filter_rate_free)
pd.concat({filters_label(*chosen_filters): filter_rate.set_index(["gait", "reading"]),
           base_filters_label: pass_rate[pass_rate["gait"].isin(filter_rate_gaits)].set_index(
               ["gait", "reading"])}, names=["filters"]).round(3)

# %%
pd.concat({g: fr[["seed", "freq_err_rel", "nrmse", "nrmse_windowed", "distance_ratio",
                  "heading_distance_ratio", "planar_distance_ratio"]]
           for g, fr in filter_rate_free.items()}).round(3) if filter_rate_free else None

# %% [markdown]
# **In the committed run.** Over seeds 200-219 with the sensors at 2 Hz and the monitors at
# 3 Hz:
# - **The bound passes as stated in 9 of 20**, a rate of 0.45 (95 % interval 0.26-0.66;
#   section 9, with section 4's filters: 0 of 20). Every one of the 11 misses is the
#   one-lag NRMSE alone (0.40-0.96; the passes 0.24-0.34). All 20 keep their frequency
#   within 1.6 % and travel 92-107 % of their target's distance along x, and all pass on
#   the windowed NRMSE (0.17-0.23). At a rate of 0.45, 5 seeds give 4 or 5 passes with a
#   chance of 0.13.
# - **The refined walk passes in 15 of 20**, the same count as in section 9, though only 2
#   of the 5 seeds that miss are the same (202 and 218). It misses on the distance
#   along x in 4 seeds (5-24 %; they face away when learning ends) and on the one-lag NRMSE
#   in 2 (0.44 and 0.47; one seed misses both).
#
# Over the 30 test seeds of this section the bound passes as stated in 12, against none of
# 30 with section 4's filters. The lower cut-offs make the bound a gait that passes in about
# two seeds of five; the 4 of 5 asks for more than that.

# %% [markdown]
# ## 12 · Section 11's filters with section 6's schedules, chosen again on seeds 100-104
#
# With section 11's filters the bound holds its waveform over seeds 200-219 (every seed
# passes on the windowed NRMSE), and every miss is the one-lag NRMSE, which section 5 reads
# as the frequency. Below, for the 20 free runs of each gait there, the readout's frequency
# against the target's (section 8's measure, + faster), the seeds that pass as stated and
# those that miss apart.

# %%
def faster_rows(free_by_gait, learning):
    """Section 8's ``free_errors`` of each gait's free runs (``{gait: rows with the
    passes}``), with whether each passes as stated."""
    return pd.concat([free_errors(fr.assign(gait=g), learning).assign(passes=fr["passes"])
                      for g, fr in free_by_gait.items()], ignore_index=True)


def faster_table(rows):
    """Per gait and learning: the mean and SD of ``faster_pct`` and how many run faster; and
    the range of ``faster_pct`` over the seeds that pass as stated and over those that miss."""
    by = ["gait", "learning"]
    out = rows.groupby(by, sort=False)["faster_pct"].agg(
        mean_pct="mean", sd_pct="std", n_faster=lambda v: int((v > 0).sum()), n="count")
    for passed, name in ((True, "passing"), (False, "missing")):
        part = rows[rows["passes"] == passed].groupby(by, sort=False)["faster_pct"]
        out[f"n_{name}"] = part.count().reindex(out.index).fillna(0).astype(int)
        out[f"{name}_min_pct"], out[f"{name}_max_pct"] = part.min(), part.max()
    return out


label11 = filters_label(*chosen_filters) if chosen_filters != base_filters else base_filters_label
faster11 = faster_rows(filter_rate_free, f"11: {label11}") if filter_rate_free else None
faster_table(faster11).round(2) if faster11 is not None else None

# %% [markdown]
# Section 6's schedules (ramps of `schedule_ramps_s` to F = `schedule_f_max`), now with
# section 11's filters, for the refined walk and the bound (`filter_rate_gaits`) taught the
# 2 Hz target, on check seeds 100-104, free run only, chosen by section 6's rule. The 120 s
# ramp to 0.95 is section 11's learning. (The idea came from runs of the bound on these check
# seeds outside the notebook, with these filters: the 240 s ramp to 0.95, a 120 s ramp to
# F = 1 and RLS alpha 200.) The chosen schedule is then tested as in section 4 and over
# section 9's seeds, against section 11's runs.

# %%
base_schedule = (base_exp.ramp_s, base_exp.f_max)  # section 11's (and section 4's) schedule
fs_rows = []
for g in filter_rate_gaits:
    for ramp in schedule_ramps_s:
        for f_max in schedule_f_max:
            r = experiments.cached_train_and_test(
                experiment(g, cutoff_hz, ramp=ramp, f_max=f_max, filters=chosen_filters,
                           disturbances=(), sensors_cut_test=False), check_seeds, progress=False)
            fs_rows.append(timed_check_row(g, r, schedule=schedule_label(ramp, f_max),
                                           ramp_s=ramp, f_max=f_max))
fs_sweep = pd.DataFrame(fs_rows)
fs_chosen = {}
for g, best in choose(fs_sweep).items():
    fs_chosen[g] = (float(best["ramp_s"]), float(best["f_max"]))
    print(f"{g}: chosen {best['schedule']}")
fs_sweep.drop(columns=["status", "ramp_s", "f_max"]).set_index(["gait", "schedule"]).round(4)

# %% [markdown]
# The chosen schedule with section 11's filters on seeds 0-4 (free run, push, flip, sensors
# cut) and the held-out seeds (free run, push), against section 11's runs (the 120 s ramp to
# 0.95), and the free runs' timing as in section 10.

# %%
label11_schedule = f"{schedule_label(*base_schedule)} (section 11)"
fs_tables, fs_runs = [], {}
for g, sched_g in fs_chosen.items():
    if sched_g != base_schedule:
        got, tables = test_chosen(g, "schedule", schedule_label(*sched_g), ramp=sched_g[0],
                                  f_max=sched_g[1], filters=chosen_filters)
        fs_runs.update({(g, k): r for k, r in got.items()})
        fs_tables += tables
fs_metrics = pd.concat(
    [filter_metrics[(filter_metrics["filters"] == label11)
                    & filter_metrics["gait"].isin(filter_rate_gaits)]
     .drop(columns="filters").assign(schedule=label11_schedule), *fs_tables], ignore_index=True)
fs_counts = experiments.criterion_counts(fs_metrics, ["gait", "schedule", "seed_set"])
fs_metrics[fs_metrics["test"] == "free_run"][["gait", "schedule", *COMPARED]].round(3)

# %%
fs_counts

# %%
fs_timing = pd.concat(
    [filter_timing[(filter_timing["filters"] == label11)
                   & filter_timing["gait"].isin(filter_rate_gaits)]
     .drop(columns="filters").assign(schedule=label11_schedule),
     tested_timing(fs_runs, "schedule", lambda g: schedule_label(*fs_chosen[g]))],
    ignore_index=True)
timing_table(fs_timing, "schedule")

# %%
against_section4_figure(
    fs_metrics, "schedule",
    {g: {label11_schedule: "tab:red",
         **({schedule_label(*fs_chosen[g]): "tab:green"} if fs_chosen[g] != base_schedule
            else {})}
     for g in filter_rate_gaits}, FIG / "10_filters_schedule.png", gaits_shown=filter_rate_gaits)

# %% [markdown]
# ### The pass rate over section 9's 20 seeds
#
# As in sections 9 and 11 (seeds 200-219, free run only), with section 11's filters and the
# chosen schedule; section 11's rates beside them, and the frequencies as above.

# %%
fs_rate_free = {g: free_rate_runs(g, ramp=ramp, f_max=f_max, filters=chosen_filters)
                for g, (ramp, f_max) in fs_chosen.items() if (ramp, f_max) != base_schedule}
fs_rate = pass_rates(fs_rate_free)
pd.concat({"chosen schedule": fs_rate.set_index(["gait", "reading"]),
           label11_schedule: filter_rate.set_index(["gait", "reading"])},
          names=["schedule"]).round(3)

# %%
fs_faster = [f for f in (faster11, *(faster_rows({g: fr}, f"12: {schedule_label(*fs_chosen[g])}")
                                     for g, fr in fs_rate_free.items())) if f is not None]
fs_faster = (pd.concat(fs_faster, ignore_index=True) if fs_faster else pd.DataFrame(
    columns=["gait", "learning", "seed", "freq_err_pct", "faster_pct", "passes"]))
faster_table(fs_faster).round(2)

# %%
pd.concat({g: fr[["seed", "freq_err_rel", "nrmse", "nrmse_windowed", "distance_ratio",
                  "heading_distance_ratio", "planar_distance_ratio"]]
           for g, fr in fs_rate_free.items()}).round(3) if fs_rate_free else None

# %% [markdown]
# **In the committed run.** With section 11's learning (the 120 s ramp to 0.95), the bound
# runs faster than its target over seeds 200-219 by +0.45 % ± 0.52 (mean ± SD; 15 of 20
# faster). The 9 seeds that pass as stated lie within -0.26 % to +0.27 %; the 11 that miss
# all run faster, by 0.38-1.59 %. The refined walk has no such bias (-0.00 % ± 0.28).
#
# On the check seeds the rule takes the 240 s ramp to F = 0.99 for both gaits. There the
# bound passed as stated in 5 of 5 (section 11's schedule: 3 of 5), the refined walk in 4 of
# 5 (3 of 5).
#
# On the test seeds (section 11's runs in brackets; seeds 0-4 and held-out):
# - **The bound's frequency** is within 0.02-0.87 % (0.22-1.08 %), and its phase moves a
#   little less: 6.0-8.9° a cycle (6.7-9.1°). Its one-lag NRMSE is 0.20-0.67 (0.26-0.78),
#   its windowed NRMSE 0.15-0.20 (0.15-0.22).
#   - **It passes as stated in 1 of 5 and 2 of 5**, the same counts as section 11's (1 and
#     2), on other seeds.
#   - **Pushed, it stays upright in 1 of 5 and 2 of 5** (5 and 5): three robots of seeds 0-4
#     turn over onto their backs, and a fourth tips past its side and takes 13.5 cycles to
#     get its gait back. Flipped, it recovers in 5 of 5 (5).
#   - With the sensors cut, 4 of 5 diverge (2 of 5).
# - **The refined walk** passes as stated in 3 of 5 and 3 of 5 (2 and 3). Its one-lag NRMSE
#   is 0.19-0.50 (0.16-0.40), its windowed NRMSE 0.13-0.16 (0.13-0.18). Pushed, it stays
#   upright in 4 of 5 and 0 of 5 (4 and 5); flipped, it recovers in 5 of 5 (5).
#
# Over seeds 200-219:
# - **The bound passes as stated in 10 of 20**: 0.50, 95 % interval 0.30-0.70 (section 11:
#   9 of 20). Every miss is the one-lag NRMSE alone (0.36-0.56). Its bias is smaller,
#   +0.14 % ± 0.42 (14 of 20 faster). Under this schedule the seeds that pass and those
#   that miss overlap in frequency (-0.36 % to +0.40 % against -0.78 % to +0.76 %). At 0.50,
#   5 seeds give 4 or 5 passes with a chance of 0.19.
# - **The refined walk passes in 11 of 20** (section 11: 15 of 20). Of its 9 misses, 8 are
#   the distance along x (robots facing away when learning ends) and 1 the one-lag NRMSE
#   (0.35). Along the first cycle's heading it passes in 19 of 20 (18 of 20).
#
# So the schedule that passed in 5 of 5 check seeds does not carry over, as in section 6. On
# the 30 test seeds the bound passes as stated in 13 (section 11's schedule: 12). Both gaits
# now fall after far more pushes: upright after 3 and 4 of 10 (10 and 9), back in their gait
# within 5 cycles after 5 and 8 of 10 (10 and 10). On balance section 11's 120 s ramp to
# 0.95 stays the better learning: with it the bound passes in about as many seeds and stays
# upright after far more pushes, and the refined walk passes more often. The bound's rate
# stays at about one half.

# %% [markdown]
# ## Summary over seeds (mean, SD, count passing)

# %%
summary = metrics.summarise_over_seeds(
    metrics_all, metrics=list(experiments.CRITERIA), by=["gait", "taught", "seed_set", "test"],
    thresholds=experiments.CRITERIA)
summary_vs_cpg = metrics.summarise_over_seeds(
    metrics_all[metrics_all["taught"] != "CPG"], metrics=list(experiments.CRITERIA_VS_CPG),
    by=["gait", "taught", "seed_set", "test"], thresholds=experiments.CRITERIA_VS_CPG)


def count_records(counts, names):
    """``experiments.criterion_counts`` rows as JSON records: the index levels by ``names``,
    the counts as ints (null where the test was not run)."""
    return [{**dict(zip(names, key, strict=True)),
             **{k: None if pd.isna(v) else int(v) for k, v in row.items()}}
            for key, row in counts.iterrows()]


def rate_record(rates, free_by_gait):
    """A pass rate as JSON: the seeds, the rates and each gait's free runs."""
    return {"seeds": rate_seeds, "rates": rates.to_dict(orient="records"),
            "per_seed": [r for g, fr in free_by_gait.items()
                         for r in io.records(fr.assign(gait=g))]}


out = {
    "smoke": smoke, "seeds": seeds, "held_out_seeds": held_out_seeds, "check_seeds": check_seeds,
    "n_populations": n_populations, "condition": f"{condition} r{ramp_s:g}",
    "durations_s": {"open_loop": open_loop_s, "ramp": ramp_s, "test": test_s},
    "filter": {"kind": "causal Butterworth low-pass", "order": experiments.TARGET_FILTER_ORDER},
    "harmonic_error": harm.to_dict(orient="records"),
    "replays": replay.to_dict(orient="records"),
    "cutoff_choice": {"rule": ["passes", "passes_windowed_planar", "-median_nrmse_windowed"],
                      "gait": analysed_gait, "candidates": io.records(sweep),
                      "chosen_hz": cutoff_hz},
    "after_push": {"cycles_after": experiments.RECOVERY_CYCLES_MAX,
                   "per_seed": io.records(push_state)},
    "drift": {"span_s": test_s - experiments.TRANSIENT_S,
              "perfect_waveform": drift.to_dict(orient="records"),
              "freq_err_rel_at_nrmse_max": [{"gait": g, "taught": t, "freq_err_rel": v}
                                            for (g, t), v in drift_limit.items()]},
    "schedule": {"rule": CHOICE_RULE, "seeds": check_seeds,
                 "candidates": io.records(sched),
                 "chosen": {g: {"ramp_s": r_, "f_max": f_} for g, (r_, f_) in chosen_schedule.items()},
                 "per_seed": io.records(pd.concat(sched_tables, ignore_index=True)),
                 "pass_counts": count_records(sched_counts, ["gait", "schedule", "seed_set"])},
    "open_loop": {"rule": CHOICE_RULE, "seeds": check_seeds,
                  "candidates": io.records(ol_sched),
                  "chosen_s": chosen_open_loop,
                  "per_seed": (io.records(pd.concat(ol_tables, ignore_index=True))
                               if ol_tables else []),
                  "pass_counts": count_records(ol_counts, ["gait", "open_loop", "seed_set"])},
    "seed_effect": {"n_permutations": N_PERMUTATIONS,
                    "agreement": io.records(agreement),
                    "faster": io.records(bias.reset_index()),
                    "test_seeds": io.records(test_errs),
                    "check_seeds": io.records(check_errs)},
    "timing": {"summary": timing_summary.reset_index().to_dict(orient="records"),
               "per_seed": timing.to_dict(orient="records"),
               "under_teacher": drive.to_dict(orient="records"),
               "variants": {"gait": variant_gait, "seeds": check_seeds,
                            "per_seed": io.records(variant_table)}},
    "filters": {"rule": CHOICE_RULE, "gait": variant_gait, "seeds": check_seeds,
                "section4": {"sensor_hz": base_filters[0], "monitor_hz": base_filters[1]},
                "candidates": io.records(filter_sweep),
                "chosen": {"sensor_hz": chosen_filters[0], "monitor_hz": chosen_filters[1]},
                "per_seed": (io.records(pd.concat(filter_tables, ignore_index=True))
                             if filter_tables else []),
                "pass_counts": count_records(filter_counts, ["gait", "filters", "seed_set"]),
                "timing": filter_timing.to_dict(orient="records"),
                "pass_rate": rate_record(filter_rate, filter_rate_free)},
    "filters_schedule": {
        "rule": CHOICE_RULE, "gaits": filter_rate_gaits, "seeds": check_seeds,
        "filters": {"sensor_hz": chosen_filters[0], "monitor_hz": chosen_filters[1]},
        "candidates": io.records(fs_sweep),
        "chosen": {g: {"ramp_s": r_, "f_max": f_} for g, (r_, f_) in fs_chosen.items()},
        "per_seed": io.records(pd.concat(fs_tables, ignore_index=True)) if fs_tables else [],
        "pass_counts": count_records(fs_counts, ["gait", "schedule", "seed_set"]),
        "timing": fs_timing.to_dict(orient="records"),
        "pass_rate": rate_record(fs_rate, fs_rate_free),
        "faster": {"per_seed": io.records(fs_faster),
                   "summary": io.records(faster_table(fs_faster).reset_index())}},
    "pass_rate": {"seeds": rate_seeds, "rates": pass_rate.to_dict(orient="records"),
                  "misses": misses.reset_index().to_dict(orient="records"),
                  "per_seed": io.records(pd.concat(
                      [fr.assign(gait=g) for g, fr in rate_free.items()], ignore_index=True))},
    "per_seed": io.records(metrics_all),
    "summary": io.records(summary),
    "summary_vs_cpg": io.records(summary_vs_cpg),
    "pass_counts": count_records(counts, ["gait", "taught", "seed_set"]),
    "wall_s": {**{" ".join(k): r.timing for k, r in runs.items()},
               **{f"{g} {schedule_label(*chosen_schedule[g])} {s}": r.timing
                  for (g, s), r in sched_runs.items()},
               **{f"{g} {open_loop_label(chosen_open_loop[g])} {s}": r.timing
                  for (g, s), r in ol_runs.items()},
               **{f"{g} {filters_label(*chosen_filters)} {s}": r.timing
                  for (g, s), r in filter_runs.items()},
               **{f"{g} {filters_label(*chosen_filters)} {schedule_label(*fs_chosen[g])} {s}":
                  r.timing for (g, s), r in fs_runs.items()}},
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "10_band_limited_target.json", out)
summary
