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
# # 12 · The controllers replayed from home
#
# In notebooks 05 and 09-11 a controller's tests go on from where its learning ended: after
# 160 s of walking under the mixing schedule the robot faces wherever its walk turned it, and
# the free run's distance along world x counts that heading. The refined walk taught its CPG
# low-passed at 2 Hz (notebook 10 section 11) misses as stated mostly on that distance: over
# 20 seeds it passes as stated in 15, and with the distance along the heading of its free
# run's first cycle in 18 (notebook 10). Here:
#
# 1. **Where the robot faces when learning ends**, and when it turned: at the end of the
#    open-loop phase (F = 0: the readout does not act yet, the motors follow the noisy
#    teacher) and at the end of learning; and how the distance along x of the free run
#    that goes on from there follows that heading.
# 2. **The same controllers replayed from home**, as `experiments.run_controller` replays a
#    saved one (the public API of issue #5: a fresh reservoir of the seed the readout was
#    trained on, the body at home facing x, 4 s of the taught target with F = 0, then the
#    readout alone, F = 1, for 30 s). The tests of notebook 05 on seeds 0-4 (free run, push,
#    flip, sensors cut) and held-out seeds 10-14 (free run, push), measured as there and
#    against the same reference (the taught target played open loop from home).
# 3. **The pass rate over seeds 200-219**, replayed, free run only.
# 4. **Issue #5's criteria on the replays.**
#
# Section 2 also asks when and where a push topples a walk: replays pushed later and at
# another point of the cycle, the target itself pushed open loop at 8 points of its cycle,
# and the replays pushed at those same 8 points.
#
# The controllers are notebook 11's (the same cache entries): notebook 10 section 11's
# learning (`tuned`, 300 populations, sensors low-passed at 2 Hz, monitors at 3 Hz, the CPG
# low-passed at 2 Hz taught, 40 s open loop + 120 s ramp to F = 0.95), with the sensors on the
# knees (the paper) and on the hips (notebook 11), for the refined walk, the written walk and
# the bound.
#
# Not a choice made on these seeds: the idea came from a scratch replay of the refined walk
# with the knees on five of seeds 200-219 (200, 201, 202, 218, 219; four of them the misses
# of notebook 10's pass rate), which passed as stated in 4 of 5 replayed (1 of 5 going on
# from learning). No parameter was chosen on them: the replay is `run_controller` with its
# defaults.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
n_populations = 300
condition = "tuned+lp3+s2"  # notebook 10 section 11's filters (notebook 11's knee runs)
open_loop_s = 40.0
ramp_s = 120.0
test_s = 30.0
target_lowpass_hz = 2.0     # notebook 10's band-limited target
warmup_s = 4.0              # experiments.run_controller's default
late_push_s = 10.0          # section 2: the push again, this far into the replayed free run
push_phases = 8              # section 2: the open-loop target pushed at this many points
                             # of its cycle
gaits_to_run = ["walking-refined", "walking", "bounding"]
rate_seeds = list(range(200, 220))  # notebook 10 section 9's seeds
rate_batch = 10                     # learned in batches of this many (notebook 11's)
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
import math
import tempfile
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch
from tqdm.auto import tqdm

from tigrillo_lib import experiments, gaits, metrics, plots
from tigrillo_lib.infra import cache, io, paths, stats
from tigrillo_lib.loop import ClosedLoop
from tigrillo_lib.studies import replay

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
if smoke:
    n_seeds, n_populations, open_loop_s, ramp_s, test_s = 2, 30, 4.0, 8.0, 12.0
    held_out_seeds, rate_seeds, rate_batch = held_out_seeds[:1], rate_seeds[:2], 2
    gaits_to_run = gaits_to_run[-1:]  # every cell runs with one gait
    late_push_s = 5.0  # ends 4 s before the short free run does
    push_phases = 2
for name, value in (("push_phases", push_phases), ("rate_batch", rate_batch)):
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} = {value!r}; allowed: an integer >= 1")
seeds = [seed + i for i in range(n_seeds)]
SEED_SETS = experiments.seed_sets(seeds, held_out_seeds)  # notebooks 09-11's
JOINTS = {"knee": condition, "hip": f"{condition}+hip"}  # the sensors' condition names
RATE = f"seeds {rate_seeds[0]}-{rate_seeds[-1]}"
START_COLORS = {"going on": "tab:gray", "from home": "tab:green"}
t_start = time.perf_counter()


def experiment(g, joint, **kw):
    """Notebook 11's learning of gait ``g`` with the sensors on ``joint`` (its cache entries)."""
    return experiments.notebook_experiment(g, JOINTS[joint], n_populations=n_populations,
                                           open_loop_s=open_loop_s, ramp_s=ramp_s, test_s=test_s,
                                           target_lowpass_hz=target_lowpass_hz, **kw)


def frequency_hz(g):
    """Gait ``g``'s frequency (its gait file's)."""
    return gaits.load_gait(experiments.gait_file(g)).params.frequency_hz


def batches():
    """Every learning run: ``(gait, joint, seed set, experiment, seeds)``; the pass-rate seeds
    in notebook 11's batches, free run only."""
    rate_kw = {"disturbances": (), "sensors_cut_test": False}
    for g in gaits_to_run:
        for joint in JOINTS:
            for set_name, (set_seeds, kw) in SEED_SETS.items():
                yield g, joint, set_name, experiment(g, joint, **kw), set_seeds
            for i in range(0, len(rate_seeds), rate_batch):
                yield g, joint, RATE, experiment(g, joint, **rate_kw), rate_seeds[i: i + rate_batch]


RUNS = list(batches())

# %% [markdown]
# ## 1 · Where the robot faces when learning ends
#
# The walking direction at a time: from the torso's mean position over one cycle to its mean
# over the next, the two cycles before that time (stride-averaged, as `metrics.path_length`),
# in degrees from +x. Per controller: at the end of the open-loop phase and at the end of
# learning, and the free run's distance along x (going on from there) against its distance
# along the heading of its first cycle.

# %%
def direction_deg(f, t_end, cycle_s):
    """The direction (deg from +x, counter-clockwise) the torso of frame ``f`` moved in over
    the two cycles before ``t_end``: from its mean position over the first to the second."""
    t = f["time_s"].to_numpy()
    xy = f[["torso_x_m", "torso_y_m"]].to_numpy()
    a = xy[(t > t_end - 2 * cycle_s) & (t <= t_end - cycle_s)].mean(axis=0)
    b = xy[(t > t_end - cycle_s) & (t <= t_end)].mean(axis=0)
    return math.degrees(math.atan2(b[1] - a[1], b[0] - a[0]))


def direction_track(f, cycle_s):
    """The direction over time of frame ``f``: ``(times, degrees)`` at every cycle's end,
    unwrapped."""
    t = f["time_s"].to_numpy()
    ends = np.arange(t[0] + 2 * cycle_s, t[-1], cycle_s)
    return ends, np.degrees(np.unwrap(np.radians([direction_deg(f, e, cycle_s) for e in ends])))


results, going_on, tracks, head_rows = {}, [], {}, []
for g, joint, set_name, exp, set_seeds in tqdm(RUNS, desc="learning runs"):
    r = experiments.cached_train_and_test(exp, set_seeds, progress=False)
    results[g, joint, set_name, set_seeds[0]] = r
    going_on.append(r.metrics.assign(gait=g, sensors=joint, seed_set=set_name))
    cycle_s = 1.0 / frequency_hz(g)
    for b, s in enumerate(r.seeds):
        f = r.learning[r.learning["learner"] == b]
        tracks[g, joint, s] = direction_track(f, cycle_s)
        head_rows.append({"gait": g, "sensors": joint, "seed_set": set_name, "seed": s,
                          "dir_open_loop_end_deg": direction_deg(f, open_loop_s, cycle_s),
                          "dir_learning_end_deg": direction_deg(f, open_loop_s + ramp_s,
                                                                cycle_s)})
going_on = experiments.with_passes(pd.concat(going_on, ignore_index=True).query(
    "test == 'free_run'"))
headings = pd.DataFrame(head_rows).merge(
    going_on[["gait", "sensors", "seed", "distance_ratio", "heading_distance_ratio", "passes",
              "passes_heading"]], on=["gait", "sensors", "seed"], how="left")
heading_summary = headings.groupby(["gait", "sensors"], sort=False).agg(
    n=("seed", "size"),
    median_abs_open_loop_end_deg=("dir_open_loop_end_deg", lambda v: v.abs().median()),
    median_abs_learning_end_deg=("dir_learning_end_deg", lambda v: v.abs().median()),
    away_45_open_loop_end=("dir_open_loop_end_deg", lambda v: int((v.abs() > 45).sum())),
    away_45_learning_end=("dir_learning_end_deg", lambda v: int((v.abs() > 45).sum())),
    passes=("passes", "sum"), passes_heading=("passes_heading", "sum"))
# going on, the distance along x should be the distance along the free run's first heading
# times the cosine of the direction the robot faced when learning ended
cos_heading = np.cos(np.radians(headings["dir_learning_end_deg"])) * headings[
    "heading_distance_ratio"]
measured = np.isfinite(cos_heading) & np.isfinite(headings["distance_ratio"])
along_x_r = float(np.corrcoef(cos_heading[measured], headings["distance_ratio"][measured])[0, 1])
print(f"distance along x against cos(direction) x distance along the first heading: "
      f"r = {along_x_r:.3f} over {int(measured.sum())} of {len(headings)} free runs")
heading_summary

# %%
fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(11, 3.6), constrained_layout=True)
g0, j0 = gaits_to_run[0], "knee"
for s in rate_seeds:
    if (g0, j0, s) in tracks:
        t, d = tracks[g0, j0, s]
        ax0.plot(t, d, lw=0.8)
for x in (open_loop_s, open_loop_s + ramp_s):
    ax0.axvline(x, color="k", ls=":", lw=0.8)
ax0.set_xlabel("time in learning (s); dotted: ramp starts, learning ends")
ax0.set_ylabel("walking direction (deg from +x)")
ax0.set_title(f"{g0}, sensors on the {j0}s, seeds {rate_seeds[0]}-{rate_seeds[-1]}", fontsize=8)
for (g, joint), h in headings.groupby(["gait", "sensors"], sort=False):
    ax1.plot(h["dir_learning_end_deg"], h["distance_ratio"], "o", ms=4,
             label=f"{g}, {joint}s", alpha=0.8)
a = np.linspace(-180, 180, 361)
ax1.plot(a, np.cos(np.radians(a)), "k-", lw=0.6, label="cos(direction)")
ax1.axhline(experiments.DISTANCE_RATIO_MIN, color="k", ls=":", lw=0.8)
ax1.set_xlabel("walking direction when learning ends (deg from +x)")
ax1.set_ylabel("free run going on: distance along x / open loop")
ax1.legend(fontsize=7)
plots.savefig(fig, FIG / "12_heading.png")

# %% [markdown]
# **The walks turn before their free run starts; the bound does not.** When learning ends the
# refined walk faces more than 45° away from x in 6 of its 30 controllers with the knees (10
# of 30 with the hips); 5 of those 6 still faced within 45° of x when the ramp began, so
# they turned while the readout took over. The written walk turns under its teacher
# already: at the end of the open-loop phase, before the readout acts, it faces more than 45°
# away in 26 of 30 (median 111°). The bound stays near x (median 3-7°, never past 45°).
# Going on from there, the free run's distance along x follows its distance along its first
# heading times the cosine of that direction (left panel: the refined walk's direction over
# learning, knees, seeds 200-219; right: every free run going on; r = 0.90 over the 180, the
# bound's near-1 cosines weighing in; per gait and sensor 0.45 for the written walk with the
# knees to 0.98). So where the distance along x misses going on, it mostly measures where
# learning left the robot, not how far the controller walks.

# %% [markdown]
# ## 2 · Replayed from home: the tests of notebook 05
#
# Each seed's readout saved (`experiments.save_controller`) and replayed with
# `experiments.run_controller` for each test: the free run, then each disturbance of the
# seed set (times from the start of the free run, as in notebook 05) and, on seeds 0-4, the
# sensors cut. Measured by `experiments.free_run_metrics` and, after a disturbance,
# `experiments.recovery_metrics` against the replayed free run's gait; distances against the
# same open-loop reference as the run going on (the taught target from home, over the free
# run's span after its first 2 s). Each seed set's replays are cached.

# %%
def replay_rows(r, exp):
    """Run ``r``'s controllers replayed from home under each test of ``exp`` (the free run,
    each of its disturbances named by its kind, the sensors cut if it has that test), one row
    per (seed, test), with the columns of ``r.metrics``; distances as plain quotients of
    their references (``replay.with_distance_ratios(..., forward_only=False)``)."""
    plans = [("free_run", (), False)]
    plans += [(d.__class__.__name__.lower(), (d,), False) for d in exp.disturbance_events()]
    if exp.sensors_cut_test:
        plans.append(("sensors_cut", (), True))
    m = replay.replay_plans(r, plans, duration_s=exp.test_s, warmup_s=warmup_s)
    return replay.with_distance_ratios(m, forward_only=False)


#: The version of this notebook's replay rows (replay_rows and the others passed as ``rows``).
REPLAY_ROWS = cache.family("nb12_replay_rows", 1, experiments.VERSION)


def cached_replays(g, joint, set_name, exp, set_seeds, rows=replay_rows,
                   store="controller_replay"):
    """``rows(r, exp)`` (default :func:`replay_rows`) of one learning run ``r``, cached in
    ``store`` on the run, the replay, the name of ``rows`` and :data:`REPLAY_ROWS` (bump it
    when ``rows`` computes otherwise).
    A run whose learning stopped (its batch diverged) saved no controller: no rows, and a
    line says so."""
    r = results[g, joint, set_name, set_seeds[0]]
    if r.status.get("learning") != "ok":
        print(f"{g}, {joint}s, {set_name} {list(set_seeds)}: learning "
              f"{r.status.get('learning')!r}, nothing to replay")
        return pd.DataFrame(columns=["gait", "seed", "test", "sensors", "seed_set"])
    cfg = {"experiment": dataclasses.asdict(exp), "seeds": [int(s) for s in set_seeds],
           "gait_file": experiments.gait_fingerprint(g), "warmup_s": warmup_s,
           "rows": rows.__name__}
    m = cache.cached(store, cfg, lambda: rows(r, exp), version=REPLAY_ROWS)
    return m.assign(sensors=joint, seed_set=set_name)


replayed = pd.concat([cached_replays(*run) for run in tqdm(RUNS, desc="replays")],
                     ignore_index=True)
tested = replayed[replayed["seed_set"] != RATE]
counts = experiments.criterion_counts(tested, ["gait", "sensors", "seed_set"])
counts_going_on = experiments.criterion_counts(
    pd.concat([r.metrics.assign(gait=g, sensors=j, seed_set=s)
               for (g, j, s, _), r in results.items() if s != RATE], ignore_index=True),
    ["gait", "sensors", "seed_set"])
pd.concat({"from home": counts, "going on": counts_going_on}, axis=1).swaplevel(axis=1)[
    [(c, k) for c in ["passes", "passes_heading", "upright (free run)"]
     for k in ("going on", "from home")]]

# %%
free_home = experiments.with_passes(tested[tested["test"] == "free_run"])
COMPARED = ["seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse", "nrmse_windowed",
            "phase_err_deg", "upright_min", "distance_ratio", "heading_distance_ratio"]
free_home[["gait", "sensors", *COMPARED]].round(3)

# %% [markdown]
# After the push and the flip (replayed): cycles until the gait is back and whether the
# robot stays upright; with the sensors cut: the frequency error and the one-lag NRMSE.

# %%
disturbed = tested[tested["test"] != "free_run"]
disturbed[["gait", "sensors", "test", "seed_set", "seed", "status", "cycles_to_recover",
           "recovered_5_cycles", "recovered_upright", "freq_err_rel", "nrmse",
           "distance_ratio"]].round(3)

# %% [markdown]
# **When and from where the push comes.** Replayed, the push comes 3 s after the readout took
# over from the teacher all at once (F from 0 to 1 after the warm-up); going on from
# learning, 3 s after F went from 0.95 to 1, and at another point of the gait's cycle. So
# each replay is pushed twice more, each a cached replay of its own (the free run and that
# push): later, at `late_push_s` into its free run, and at the point of the cycle where the
# push going on comes (the taught target's phase then; `push_phase` below). And the push is
# 20 N along world y (`experiments.NOTEBOOK_DISTURBANCES`): sideways to a robot that faces
# x, as a replayed one does, but going on from learning the robot faces where its learning
# left it. Per push going on: the walking direction over the two cycles before it and the
# share of the push across that direction (|cos(direction)|: 1 sideways, 0 from behind or
# ahead); "across" below is |cos| >= 0.71 (within 45° of sideways).

# %%
PUSH = experiments.NOTEBOOK_DISTURBANCES[0]
GOING_ON_PUSH_S = open_loop_s + ramp_s + PUSH["start_s"]  # since home, going on


def replay_pushes(g):
    """The further pushes of gait ``g``'s replays, ``{name: start in the free run (s)}``:
    later, and at the target's phase of the push going on."""
    f = frequency_hz(g)
    same_phase = PUSH["start_s"] + ((GOING_ON_PUSH_S - warmup_s - PUSH["start_s"]) * f % 1.0) / f
    return {f"from home, at {late_push_s:g} s": late_push_s,
            "from home, at the going-on phase": round(same_phase, 6)}


def phase_push_starts(g):
    """Gait ``g``'s pushes around its cycle: starts in the free run (s), ``k / push_phases``
    of the target's cycle after the replays' first push, for k = 0 .. push_phases - 1 (where
    the target itself is pushed open loop below, and the replays in section 2's sweep)."""
    f = frequency_hz(g)
    return [PUSH["start_s"] + k / (push_phases * f) for k in range(push_phases)]


extra_pushes = []
for g, joint, set_name, exp, set_seeds in tqdm(RUNS, desc="more pushes"):
    if set_name == RATE:
        continue
    for name, start in replay_pushes(g).items():
        pushed = dataclasses.replace(exp, disturbances=({**PUSH, "start_s": start},),
                                     sensors_cut_test=False)
        m = cached_replays(g, joint, set_name, pushed, set_seeds)
        extra_pushes.append(m[m["test"] == "push"].assign(pushed=name))
push_rows = []
for (g, joint, set_name, _), r in results.items():
    if "push" not in r.tests:
        continue
    push = next(d for d in r.experiment.disturbance_events() if d.__class__.__name__ == "Push")
    cycle_s = 1.0 / frequency_hz(g)
    rec = r.metrics[r.metrics["test"] == "push"].set_index("seed")
    for b, s in enumerate(r.seeds):
        f = r.tests["push"][r.tests["push"]["learner"] == b]
        t0 = float(f["time_s"].iloc[0]) - experiments.LOOP_DT_S
        d = direction_deg(f, t0 + push.start_s, cycle_s)
        push_rows.append({"gait": g, "sensors": joint, "seed_set": set_name, "seed": s,
                          "pushed": "going on, at 3 s", "direction_deg": d,
                          "across": abs(math.cos(math.radians(d))),
                          **rec.loc[s, ["recovered_5_cycles", "recovered_upright"]].to_dict()})
PUSH_COLS = ["gait", "sensors", "seed_set", "seed", "pushed", "recovered_5_cycles",
             "recovered_upright"]
pushes = pd.concat([pd.DataFrame(push_rows),
                    disturbed[disturbed["test"] == "push"].assign(
                        pushed="from home, at 3 s")[PUSH_COLS],
                    *[m[PUSH_COLS] for m in extra_pushes]], ignore_index=True)
pushes["side"] = np.where(pushes["across"].isna(), "facing x",
                          np.where(pushes["across"] >= math.cos(math.radians(45)),
                                   "across", "along"))
push_summary = pushes.groupby(["gait", "sensors", "pushed", "side"], sort=False).agg(
    n=("seed", "size"), recovered_5_cycles=("recovered_5_cycles", "sum"),
    recovered_upright=("recovered_upright", "sum"))
push_summary

# %% [markdown]
# Where in its cycle the gait is when each push starts: the taught target's cycles since it
# began (at home, t = 0), the same in every seed of a protocol. Its fraction is the target's
# phase at the push (0 to 1).

# %%
push_phase = pd.DataFrame([
    {"gait": g, "pushed": name, "time_since_home_s": t, "target_cycles": t * frequency_hz(g)}
    for g in gaits_to_run
    for name, t in {"going on, at 3 s": GOING_ON_PUSH_S,
                    "from home, at 3 s": warmup_s + PUSH["start_s"],
                    **{k: warmup_s + v for k, v in replay_pushes(g).items()}}.items()])
push_phase["target_phase"] = push_phase["target_cycles"] % 1.0
push_phase.round(3)

# %% [markdown]
# **The target itself, pushed.** Is a phase of the cycle one this body cannot take the push
# at, whoever drives it? Each gait's taught target played open loop from home (F = 0, as
# the open-loop reference; the network does not act), pushed once at one of `push_phases`
# points of the cycle after the replays' first push (7 s since home), one run per point:
# the least uprightness over the 5 s from the push, and whether it stays within 60° of
# upright.

# %%
ol_rows = []
for g in gaits_to_run:
    loop_cfg = experiment(g, "knee", disturbances=()).loop
    gait = gaits.load_gait(experiments.gait_file(g))
    f = frequency_hz(g)
    for k, start in enumerate(phase_push_starts(g)):
        t = warmup_s + start  # since home
        n = experiments.steps(t + 5.0)
        targets = experiments.gait_targets(gait, n, lowpass_hz=target_lowpass_hz)  # n + 1 rows
        ol = ClosedLoop(loop_cfg, [seeds[0]])
        _, tr = ol.run(ol.reset(), targets, np.zeros(n), np.zeros(n, dtype=bool),
                       disturbances=[experiments.Push(start_s=t, duration_s=PUSH["duration_s"],
                                                      force_N=tuple(PUSH["force_N"]))])
        up = tr.frame.loc[tr.frame["time_s"] >= t, "torso_upright"].min()
        ol_rows.append({"gait": g, "point": k, "time_since_home_s": t,
                        "target_phase": (t * f) % 1.0,
                        "upright_min_after": float(up),
                        "upright": bool(up >= experiments.UPRIGHT_MIN)})
open_loop_pushed = pd.DataFrame(ol_rows)
open_loop_pushed.round(3)

# %%
both = pd.concat([going_on.assign(start="going on"),
                  experiments.with_passes(replayed[replayed["test"] == "free_run"]).assign(
                      start="from home")], ignore_index=True)
SETS = [*SEED_SETS, RATE]
panels = [("nrmse", experiments.NRMSE_MAX, "one-lag NRMSE"),
          ("freq_err_rel", experiments.FREQ_TOL_REL, "frequency error (relative)"),
          ("distance_ratio", experiments.DISTANCE_RATIO_MIN, "distance along x / open loop")]
combos = [(g, j) for g in gaits_to_run for j in JOINTS]
fig, axes = plt.subplots(len(combos), len(panels), figsize=(12, 2.4 * len(combos)),
                         constrained_layout=True, squeeze=False)
for row, (g, joint) in zip(axes, combos, strict=True):
    for ax, (col, thr, title) in zip(row, panels, strict=True):
        m = both[(both["gait"] == g) & (both["sensors"] == joint)]
        plots.per_seed_panel(ax, m, col, thr, set_col="seed_set", sets=SETS, group_col="start",
                             colors=START_COLORS, title=f"{g}, {joint}s: free run, {title}",
                             legend=ax is row[0])
    row[1].set_yscale("log")
plots.savefig(fig, FIG / "12_replay_tests.png")

# %% [markdown]
# **Replayed from home, the refined walk passes as stated in 4 of 5 seeds 0-4 and 3 of 5
# held-out seeds, with the knees as with the hips** (going on: 2 and 3 with the knees, 0 and
# 3 with the hips). With the knees it keeps to x (distance along x 90-106 % of its target's)
# and every miss is the one-lag NRMSE (0.37-0.70); with the hips one robot falls in each
# set (and held-out seed 11 misses the one-lag NRMSE, 0.355). The bound with the hips passes
# in 5 of 5 and 5 of 5 again (knees: 2 and 1, every miss the one-lag NRMSE). The written
# walk still walks in arcs (0 and 1 with the knees, 1 and 1 with the hips; distance along x
# -50 % to 110 %).
#
# **Pushed 3 s into the replayed free run, the walks fall.** ("Upright" after a push: never
# more than 60° from upright in the test.) The refined walk is upright with its gait back
# after none of its 10 pushes, with the knees or the hips (going on: 9 and 6 of 10); its
# gait is back within 5 cycles after 3 of 10 with the knees and 10 of 10 with the hips, and
# 3 of the 10 robots with the knees and 9 with the hips end the run upright again. The
# written walk is upright after 2 of 10 with either sensor; the bound after 7 (knees) and 9
# (hips) of 10. Pushed later, at 10 s, the refined walk is upright after none of its pushes
# either (gait back in 6 of 10 with the knees, 10 with the hips), the written walk with the
# knees after 6 of 10. Pushed at the point of the cycle where the push going on came, the
# refined walk is upright with its gait back in 10 of 10 with the knees (8 of 10 with the
# hips), and so are the written walk with the knees and the bound with either sensor (10
# of 10). So whether the 20 N push topples a walk depends on where in its cycle it lands:
# the replays' pushes land at 0.08 and 0.16 of the target's cycle, the push going on at
# 0.72. The target itself, played open loop and pushed once at each of 8 points of its
# cycle (one run per point), stays up at 3 of 8 for the refined walk (0.46-0.71) and 4 of 8
# for the written walk (0.46-0.83); both fall at 0.08, where the replays first push, and at
# 0.21 (0.16, the second, lies between two points where the target falls). The bound's
# target falls at 0.33 and 0.46 only. So where the replayed walks fall, the body walking its
# own target open loop falls too. The push's direction does not tell the going-on outcomes
# apart: with the knees 8 of the refined walk's 10 pushes going on came within 45° of
# sideways, and 7 of those 8 robots stayed up (with the hips 5 of 7 across, 1 of 3 along).
#
# Flipped (replayed), the gait is back within 5 cycles and the robot upright in 5 of 5 for
# the refined walk with the knees (upright 4 of 5 with the hips), 4 of 5 and 5 of 5 for the
# bound with the knees and the hips. With the sensors cut no gait survives, from home as
# going on: each readout diverges (10 of 30 runs) or its robot goes nowhere (one-lag NRMSE
# 1.13-1.43; none moves forward more than 1 % of its target's distance along x, one bound
# 10 % backwards; 6 of these 20 robots tip past 60°).

# %% [markdown]
# **The push at every point of the cycle, replayed.** Each controller of seeds 0-4 and
# held-out 10-14 replayed from home and pushed once at each of the `push_phases` points where
# its target was pushed open loop (the same times since home: `phase_push_starts`), one
# replay per push, cached per seed set (the free run and its pushes). Per gait, sensors and
# point, over the 10 seeds: the gait back within 5 cycles (the criterion), the robot
# never more than 60° from upright (`upright`, gait back or not), and both; beside it whether
# the target itself, open loop, stayed up there.

# %%
around_rows = []
for g, joint, set_name, exp, set_seeds in tqdm(RUNS, desc="pushes around the cycle"):
    if set_name == RATE:
        continue
    starts = phase_push_starts(g)
    swept = dataclasses.replace(exp, disturbances=tuple({**PUSH, "start_s": t} for t in starts),
                                sensors_cut_test=False)
    m = cached_replays(g, joint, set_name, swept, set_seeds)
    p = m[m["test"] == "push"].copy()
    p["point"] = p.groupby("seed").cumcount()  # replay_rows keeps the disturbances' order
    if len(p) and (p.groupby("seed").size() != len(starts)).any():
        raise RuntimeError(f"{g}, {joint}s, {set_name}: not one row per push and seed")
    p["start_s"] = [starts[k] for k in p["point"]]
    around_rows.append(p)
around = pd.concat(around_rows, ignore_index=True)
around["target_phase"] = ((warmup_s + around["start_s"])
                          * around["gait"].map(frequency_hz)) % 1.0
target_up = open_loop_pushed.set_index(["gait", "point"])["upright"].rename("target_upright")
around = around.join(target_up, on=["gait", "point"])
around["upright"] = around["upright_min"] >= experiments.UPRIGHT_MIN  # gait back or not
around_summary = around.groupby(["gait", "sensors", "point"], sort=False).agg(
    target_phase=("target_phase", "first"), target_upright=("target_upright", "first"),
    n=("seed", "size"), recovered_5_cycles=("recovered_5_cycles", "sum"),
    upright=("upright", "sum"), recovered_upright=("recovered_upright", "sum")).reset_index()
around_summary.round(3)

# %% [markdown]
# A check: the first point is section 2's push at 3 s, each replay run again: the same
# outcomes seed by seed.

# %%
KEYS = ["gait", "sensors", "seed_set", "seed"]
first = around[around["point"] == 0].set_index(KEYS)
at_3s = pushes[pushes["pushed"] == "from home, at 3 s"].set_index(KEYS)
same = (first[["recovered_5_cycles", "recovered_upright"]]
        == at_3s.loc[first.index, ["recovered_5_cycles", "recovered_upright"]]).all(axis=1)
print(f"the first point's outcomes equal section 2's push at 3 s in {int(same.sum())} of "
      f"{len(same)} replays")

# %% [markdown]
# The points are the target's clock since home. Is the readout at that point of its own
# cycle? Per controller, replayed from home: the lag at which its readout best matches the
# taught target (least mean squared difference over the four legs) over the free run's first
# 3 s, before any push (from half a cycle in; lags up to half a cycle either way, in loop
# steps of 20 ms, 0.029 of a cycle); positive: the readout trails the clock. Cached per seed
# set.


# %%
def takeover_lags(r, exp):
    """Per seed of run ``r``: the lag (cycles) by which its readout, replayed from home, trails
    the taught target over the free run's first ``PUSH["start_s"]`` seconds."""
    f, fs = frequency_hz(exp.gait), experiments.FS_HZ
    half = int(round(fs / f / 2))
    a, b = half, int(PUSH["start_s"] * fs)
    lags = np.arange(-half, half + 1)  # the readout trails by L steps: y[k] ~ target[k - L]
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        npz, _ = experiments.save_controller(f"{tmp}/controller", r)
        for s in r.seeds:
            tr = experiments.run_controller(npz, PUSH["start_s"] + 1.0, seed=s,
                                            warmup_s=warmup_s)
            y, target = tr.leg_array("readout", 0), tr.leg_array("target", 0)
            err = [float(np.mean((y[a:b] - target[a - L:b - L]) ** 2)) for L in lags]
            out.append({"gait": exp.gait, "seed": s,
                        "lag_cycles": float(lags[int(np.argmin(err))]) * f / fs})
    return pd.DataFrame(out)


lag_rows = [cached_replays(g, joint, set_name, exp, set_seeds, rows=takeover_lags,
                           store="controller_lag")
            for g, joint, set_name, exp, set_seeds in RUNS if set_name != RATE]
takeover = pd.concat(lag_rows, ignore_index=True)
lag_summary = takeover.groupby(["gait", "sensors"], sort=False)["lag_cycles"].agg(
    ["min", "median", "max", "size"])
lag_summary.round(3)

# %% [markdown]
# Per gait and sensors, over the points where the target itself stays up and where it falls:
# the replays back within 5 cycles, and back and upright, of all pushes there; and the points
# where at least 4 in 5 of the seeds are back (the criterion), and back and upright.

# %%
for col in ("recovered_5_cycles", "recovered_upright"):
    around_summary[f"{col}_4_of_5"] = around_summary[col] >= 0.8 * around_summary["n"]
where = around_summary.assign(
    target=np.where(around_summary["target_upright"], "target stays up", "target falls"))
around_by_target = where.groupby(["gait", "sensors", "target"], sort=False).agg(
    points=("point", "size"), pushes=("n", "sum"),
    recovered_5_cycles=("recovered_5_cycles", "sum"),
    recovered_upright=("recovered_upright", "sum"),
    points_back_4_of_5=("recovered_5_cycles_4_of_5", "sum"),
    points_upright_4_of_5=("recovered_upright_4_of_5", "sum"))
around_by_target

# %%
fig, axes = plt.subplots(1, len(gaits_to_run), figsize=(4.2 * len(gaits_to_run), 3.2),
                         constrained_layout=True, squeeze=False)
SENSOR_COLORS = {"knee": "tab:blue", "hip": "tab:orange"}
for ax, g in zip(axes[0], gaits_to_run, strict=True):
    sub = around_summary[around_summary["gait"] == g]
    width = 1.0 / push_phases
    for _, r in sub.drop_duplicates("point").iterrows():
        if not r["target_upright"]:
            ax.axvspan(r["target_phase"] - width / 2, r["target_phase"] + width / 2,
                       color="0.88", lw=0)
    for joint, color in SENSOR_COLORS.items():
        s = sub[sub["sensors"] == joint].sort_values("target_phase")
        if s.empty:
            continue
        ax.plot(s["target_phase"], s["recovered_5_cycles"] / s["n"], "o--", color=color,
                mfc="none", label=f"{joint}s: gait back")
        ax.plot(s["target_phase"], s["recovered_upright"] / s["n"], "o-", color=color,
                label=f"{joint}s: back and upright")
    going_on = push_phase[(push_phase["gait"] == g) & (push_phase["pushed"] == "going on, at 3 s")]
    for ph in going_on["target_phase"]:
        ax.axvline(ph, color="k", ls=":", lw=0.8)
    ax.axhline(0.8, color="k", lw=0.5)
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("the target's phase at the push")
    ax.set_title(f"{g}: pushed replays ({int(sub['n'].max()) if len(sub) else 0} seeds)",
                 fontsize=9)
axes[0][0].set_ylabel("share of seeds")
fig.legend(*axes[0][0].get_legend_handles_labels(), loc="outside lower center", ncol=4,
           fontsize=7)
fig.suptitle("20 N push around the cycle; grey: the target open loop falls there; "
             "dotted: the push going on", fontsize=9)
plots.savefig(fig, FIG / "12_push_phase.png")

# %% [markdown]
# **Around the cycle, the replays' gait comes back where their target stays up, and most
# robots fall where it falls.** Over the 10 seeds per point (0-4 and 10-14; the first point
# repeats section 2's push at 3 s, with the same outcome in 60 of 60 replays):
#
# | back within 5 cycles (back and upright), of 10 | 0.08 | 0.21 | 0.33 | 0.46 | 0.58 | 0.71 | 0.83 | 0.96 |
# |---|---|---|---|---|---|---|---|---|
# | refined walk, knees | 3 (0) | 7 (0) | 8 (0) | 10 (4) | 10 (10) | 10 (10) | 9 (7) | 4 (1) |
# | refined walk, hips | 10 (0) | 10 (0) | 10 (0) | 10 (4) | 10 (8) | 10 (8) | 10 (4) | 10 (1) |
# | written walk, knees | 2 (2) | 7 (2) | 10 (6) | 10 (10) | 10 (10) | 10 (10) | 10 (10) | 6 (6) |
# | written walk, hips | 9 (2) | 8 (0) | 9 (1) | 8 (6) | 9 (9) | 8 (8) | 8 (8) | 9 (2) |
# | bound, knees | 9 (7) | 6 (3) | 3 (0) | 5 (1) | 9 (9) | 10 (10) | 9 (9) | 8 (7) |
# | bound, hips | 10 (9) | 10 (4) | 10 (0) | 10 (0) | 10 (9) | 10 (10) | 10 (10) | 10 (9) |
#
# The target open loop falls at 0.08-0.33 and 0.83-0.96 (refined walk), 0.08-0.33 and 0.96
# (written walk), 0.33-0.46 (bound). Where it stays up, the replays' gait is back within 5
# cycles in 30 of 30 pushes for the refined walk (knees or hips), 40 of 40 and 33 of 40 for
# the written walk (knees, hips), 51 of 60 and 60 of 60 for the bound (knees, hips); the
# robot is back and upright in 24, 20, 40, 31, 45 and 51 of them. Where it falls, most
# robots fall too (upright after 8 of 50 and 5 of 50 pushes for the refined walk, 16 of 40
# and 7 of 40 for the written walk, 1 and 0 of 20 for the bound), while with the hips the
# readout's gait comes back all the same (50 of 50, 35 of 40, 20 of 20): a hip reads back
# the readout's own command, whether the robot stands or lies. Neither way round is exact:
# pushed at 0.83, where its target falls, the refined walk with the knees stays up in 7 of
# 10, and the written walk with the knees at 0.33 and 0.96 in 6 of 10; at 0.46, where its
# target stays up, the refined walk falls in 6 of 10 with either sensor, and the bound at
# 0.21 in 7 (knees) and 6 (hips) of 10. The criterion at a point (the gait back in at least 4 of 5
# seeds, here 8 of 10) holds at every one of the 8 points with the hips, for each gait; with
# the knees at 5 of 8 (the refined walk 0.33-0.83, the written walk 0.33-0.83, the bound
# 0.08 and 0.58-0.96), among them every point where the target stays up but the bound's
# 0.21. Back and upright in 8 of 10: the refined walk at 2 of 8 points with either sensor
# (0.58, 0.71), the written walk at 4 (knees) and 3 (hips), the bound at 3 (knees) and 5
# (hips). The points are the target's clock since home, and the readouts keep to it: over
# the free run's first 3 s each readout best matches its target within one loop step (0.029
# of a cycle) for the refined walk and the bound, within two (0.058) for the written walk
# with the knees, at no lag with the hips. Over these free runs the refined walk's and the
# bound's readouts run within 1 % of the target's frequency, so by the last point, about 5
# cycles after the readout took over, the clock has drifted from them by less than 0.05 of a
# cycle; the written walk's run up to 1.5 % off (knees) and 6.5 % (hips, one seed), up to
# about 0.08 and 0.34 of a cycle by then.

# %% [markdown]
# ## 3 · The pass rate over seeds 200-219, replayed
#
# Per reading of the pass (`experiments.PASS_READINGS`): the rate, its 95 % Wilson interval
# and the chance of passing in at least 4 of 5 seeds at that rate, replayed from home and
# going on from learning (notebook 11's numbers).

# %%
pass_rate = stats.pass_rates(both[both["seed_set"] == RATE], ["gait", "sensors", "start"],
                             [c for c, _, _ in experiments.PASS_READINGS])
pass_rate.pivot(index=["gait", "sensors", "reading"], columns="start",
                values=["passes", "p_4_of_5"]).round(3)

# %%
fig, ax = plt.subplots(figsize=(8, 3.2), constrained_layout=True)
shown = pass_rate[pass_rate["reading"] == "passes"]
for i, (g, joint) in enumerate(combos):
    for j, start in enumerate(START_COLORS):
        r = shown[(shown["gait"] == g) & (shown["sensors"] == joint) & (shown["start"] == start)]
        if r.empty:
            continue
        r, x = r.iloc[0], 3 * i + j
        ax.errorbar(x, r["rate"], yerr=[[r["rate"] - r["ci_low"]], [r["ci_high"] - r["rate"]]],
                    fmt="o", color=START_COLORS[start], capsize=3, label=start if i == 0 else None)
        ax.annotate(f"{r['passes']}/{r['n']}", (x, r["rate"]), xytext=(6, -3),
                    textcoords="offset points", fontsize=7)
ax.axhline(0.8, color="k", ls=":", lw=0.8)
ax.set_xticks([3 * i + 0.5 for i in range(len(combos))], [f"{g}\n{j}s" for g, j in combos],
              fontsize=7)
ax.set_ylim(-0.05, 1.2)
ax.set_ylabel("passes as stated (95 % Wilson)")
ax.set_title(f"free run, {RATE}: going on from learning or replayed from home; dotted: 4 of 5",
             fontsize=9)
ax.legend(fontsize=7, loc="upper center", ncol=2)
plots.savefig(fig, FIG / "12_replay_rate.png")

# %% [markdown]
# Which criterion each replayed miss fails (as stated; a NaN misses), over the 20 seeds.

# %%
rate_home = both[(both["seed_set"] == RATE) & (both["start"] == "from home")]
misses = pd.concat([(~experiments.criteria_met(fr)).sum().astype(int).rename((g, joint))
                    for (g, joint), fr in rate_home.groupby(["gait", "sensors"], sort=False)],
                   axis=1).T
misses

# %% [markdown]
# **Replayed from home, the refined walk passes as stated in 18 of 20 seeds with the knees and
# 18 of 20 with the hips** (rate 0.90, 95 % interval 0.70-0.97; the chance of 4 of 5 at that
# rate 0.92). Going on from learning: 15 and 11. With the knees both misses are the one-lag
# NRMSE; with the hips two robots fall. The bound with the hips passes in 20 of 20 either way;
# with the knees in 6 of 20 from home (9 going on), every miss the one-lag NRMSE. The written
# walk passes in 9 of 20 with the knees (4 going on) and 6 with the hips (2), still missing
# on the distance along x (8 and 13 of 20). Over all 30 seeds, from home: the refined walk 25
# with either sensor (going on 20 and 14), the bound 30 with the hips and 9 with the knees,
# the written walk 10 and 8.

# %% [markdown]
# ## 4 · Issue #5's criteria on the replays
#
# Per gait and sensors, replayed from home: the free run as stated (frequency within 5 %,
# one-lag NRMSE at most 0.35, distance along x at least 60 % of the open-loop target's, phase
# relations within tolerance) on seeds 0-4, held-out 10-14 and 200-219; the gait back within
# 5 cycles after the push (seeds 0-4 and 10-14) and the flip (seeds 0-4); the sensors cut.

# %%
cut = tested[tested["test"] == "sensors_cut"]
verdict = counts[["passes"]].unstack("seed_set").droplevel(0, axis=1)[list(SEED_SETS)]
verdict = verdict.join(pass_rate.query("start == 'from home' and reading == 'passes'")
                       .set_index(["gait", "sensors"])[["passes", "n"]]
                       .rename(columns={"passes": f"passes {RATE}", "n": f"n {RATE}"}))
for test in ("push", "flip"):
    verdict[f"{test}: back within 5 cycles"] = counts[f"{test}: recovered_5_cycles"].groupby(
        ["gait", "sensors"], sort=False).sum(min_count=1)
    verdict[f"{test}: runs"] = disturbed[disturbed["test"] == test].groupby(
        ["gait", "sensors"], sort=False).size()
verdict["sensors cut: passes"] = experiments.with_passes(cut).groupby(
    ["gait", "sensors"], sort=False)["passes"].sum()
verdict

# %% [markdown]
# Against issue #5's criteria, replayed from home:
#
# - **The refined walk with the knees** (the paper's sensors) meets the free-run criteria in 4
#   of 5 seeds 0-4 and at a rate of 0.90 over seeds 200-219, but in 3 of 5 held-out seeds.
#   After the flip its gait is back within 5 cycles in 5 of 5. After the push at 3 s it is
#   back in 1 of 5 seeds 0-4 (2 of 5 held-out) and the robot tips past 60° every time; pushed
#   at the point of the cycle where the push going on came, it is back and upright in 10 of
#   10. Pushed at each of 8 points of its cycle (10 seeds each), its gait is back in at
#   least 8 of 10 at 5 of them (0.33-0.83), every point where its target open loop stays up
#   among them (at 0.33 every robot falls, as its target does); the robot back and upright
#   in 8 of 10 at 2 (0.58, 0.71; at 0.46 it falls in 6 of 10).
# - **The bound with the hips** meets every criterion of the issue: the free run in 5 of 5, 5
#   of 5 and 20 of 20; its gait back within 5 cycles after every push and flip. Its robot
#   stays upright after 9 of 10 pushes and every flip. Around the cycle its gait is back
#   after all 80 pushes; the robot falls where its target does (0.33, 0.46), at 0.21 in 6 of
#   10, and in 1 of 10 at 0.08, 0.58 and 0.96.
#
# So a start facing x removes the walks' misses along x. What is left between the refined
# walk and the issue is the one-lag NRMSE in some seeds and a push at a point of the cycle
# where its own target falls too. The issue does not say where in the cycle the push
# comes; a push at one fixed phase is one draw of it, and around the cycle the refined walk's
# gait with the knees comes back (in 8 of 10) at 5 of 8 points, its robot upright too at 2.
#
# ## In short
#
# - Going on from learning, the walks' distance along x measures where learning left the
#   robot facing: the refined walk faces more than 45° from x in 6 of 30 controllers (knees)
#   when learning ends, the written walk in 25, the bound in none.
# - Replayed from home with `run_controller` (facing x, 4 s of the target, then alone), the
#   refined walk passes every free-run criterion as stated in 25 of 30 seeds with the knees
#   (going on 20) and 25 with the hips (14); the bound with the hips in 30 of 30.
# - The 20 N push at a fixed time lands at a fixed point of the cycle. Where the replays
#   push at 3 s (0.08 of the cycle), the walks fall (the refined walk in 10 of 10), as the
#   body walking their own target open loop does; pushed at the point of the cycle where the
#   tests going on push (0.72), both walks with the knees stay up with their gait back in
#   10 of 10 (8 of 10 with the hips).
# - Pushed at 8 points of the cycle, the replays' gait comes back where their target played
#   open loop stays up (in 8 of 10 seeds at every such point but one, the bound's with the
#   knees at 0.21), and most robots fall where it falls: where the target stays up the
#   refined walk's gait is back in 30 of 30 pushes (knees), the robot also upright in 24
#   (at 0.46 it falls in 6 of 10); where it falls, upright in 8 of 50. With the hips the readout's gait comes back at every point,
#   the robot standing or not.
# - With the sensors cut no gait survives.
#
# ## Summary over seeds (mean, SD, count passing), replayed

# %%
summary = metrics.summarise_over_seeds(
    replayed, metrics=list(experiments.CRITERIA), by=["gait", "sensors", "seed_set", "test"],
    thresholds=experiments.CRITERIA)


out = {
    "smoke": smoke, "seeds": seeds, "held_out_seeds": held_out_seeds, "rate_seeds": rate_seeds,
    "n_populations": n_populations, "conditions": JOINTS, "gaits": gaits_to_run,
    "durations_s": {"open_loop": open_loop_s, "ramp": ramp_s, "test": test_s,
                    "warmup": warmup_s},
    "target_lowpass_hz": target_lowpass_hz,
    "headings": {"summary": io.records(heading_summary.reset_index()), "along_x_r": along_x_r,
                 "per_seed": io.records(headings)},
    "per_seed": io.records(replayed),
    "pass_counts": [{"gait": g, "sensors": j, "seed_set": s,
                     **{k: None if pd.isna(v) else int(v) for k, v in row.items()}}
                    for (g, j, s), row in counts.iterrows()],
    "pass_rate": {"rates": io.records(pass_rate), "misses": io.records(misses.rename_axis(
        ["gait", "sensors"]).reset_index())},
    "pushes": {"late_push_s": late_push_s,
               "replay_pushes_s": {g: replay_pushes(g) for g in gaits_to_run},
               "summary": io.records(push_summary.reset_index()),
               "phase": io.records(push_phase), "per_seed": io.records(pushes),
               "open_loop_target": io.records(open_loop_pushed),
               "around_the_cycle": {
                   "starts_s": {g: phase_push_starts(g) for g in gaits_to_run},
                   "summary": io.records(around_summary),
                   "by_target": io.records(around_by_target.reset_index()),
                   "first_point_as_section_2": {"same": int(same.sum()), "n": len(same)},
                   "takeover_lag_cycles": {"summary": io.records(lag_summary.reset_index()),
                                           "per_seed": io.records(takeover)},
                   "per_seed": io.records(around[[*KEYS, "point", "start_s", "target_phase",
                                                  "target_upright", "cycles_to_recover",
                                                  "recovered_5_cycles", "upright_min",
                                                  "upright", "recovered_upright",
                                                  "upright_end"]])}},
    "verdict": io.records(verdict.reset_index()),
    "summary": io.records(summary),
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "12_replay_from_home.json", out)
summary
