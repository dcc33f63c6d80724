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
# # 05 · Gait generation: walking and bounding learned closed loop (paper §3.1)
#
# For each gait found by CMA-ES (notebook 02) and each seed (one reservoir, readout, sensor
# and teacher noise stream per seed, run as one batch), `experiments.train_and_test`:
#
# 1. learns for 40 s open loop + 40 s mixing (paper), through the body;
# 2. runs a **free-running test** (F = 1, no teacher, RLS off) continuing from there;
# 3. branches from the same point for the **robustness tests**: a sideways push on the torso
#    (20 N for 0.2 s) and a **flip** onto its back for 3 s, then set back upright (paper:
#    "moving the robot or stopping movement by turning the robot on its back for a while");
# 4. and the control **sensors cut** (sensor DC held at 0 after learning): does the gait
#    survive without body feedback?
#
# What "works" means (issue 5, SPEC §6), per seed, over the free run after a 2 s transient:
# readout frequency within 5% of the target's (FFT peak); phase-aligned NRMSE ≤ 0.35 (one
# lag for all four legs, RMSE / SD of the target, averaged over legs). That NRMSE is measured
# two ways: `nrmse`, one lag over the whole free run (the criterion as stated, and the one
# `passes` judges), and `nrmse_windowed`, a lag per window of 3 target cycles
# (`metrics.windowed_nrmse`). One lag over 30 s charges slow phase drift: the same gait 2 %
# off in frequency, inside the 5 % tolerance, scores 1.3 (0.11 per window). Both are
# reported, and the pass counts are given for both (`free_run_pass`,
# `free_run_pass_windowed`). Forward distance ≥ 60% of the target CPG's played open loop on
# the same body for the same time. Nothing in the loop steers, and a robot that turns while
# keeping its gait travels sideways: the displacement in the ground plane against the CPG's
# (`planar_distance_ratio`) is reported beside it, with a third pass count (windowed NRMSE
# and planar distance, `free_run_pass_windowed_planar`). A robot that walks in an arc covers
# more ground than it is displaced: the length of its path, averaged over each gait cycle so
# that the torso's sway within a stride does not count (`metrics.path_length`), against the
# CPG's path (`path_distance_ratio`), is the third reading of "travels", with a fourth pass
# count (windowed NRMSE and path, `free_run_pass_windowed_path`). The forward distance
# along x also counts where learning left the robot facing when the free run starts, which
# is not the free run's doing: the displacement along the direction the robot walks in over
# its first cycle (`metrics.distance_along_start_heading`), against the CPG's measured the
# same way (`heading_distance_ratio`), gives a fifth count, the criteria as stated with that
# distance (`free_run_pass_heading`). Every distance of the
# closed loop and of the CPG is taken over the same span: the test after its first 2 s
# (`experiments.TRANSIENT_S`). Phase relations
# (FL-FR, FL-HL, FL-HR) within 30° of the target's; torso never more than 60° from upright.
# Recovery: cycles after the disturbance until frequency (±5%) and phase relations (±30°) of
# the readout are back to its own undisturbed free run, within 5 cycles.

# %% [markdown]
# **Six conditions**: five loops (`experiments.condition_loop`) and the best protocol the
# studies found (`best`). A default run learns three of them: the paper's (`paper`) against
# the tuned loop with its monitors low-passed (`tuned+lp3`) and `best`; `full` all six and the
# script's durations (the code network costs about six times the paper's per simulated
# second, and the `l148` rows 3.7 times the learning). Three presets (`experiments.PRESETS`,
# notebook 03): `paper`, SPEC §3's numbers literally (noise SD 2 nA redrawn every ms, sensor
# DC 0.04 nA per unit, inter-population synapses of w_res nA); `code`, the network and loop
# of the authors' brain script (SPEC §3b: inter-population length scale 6.15, spectral
# radius 4.13, E→E inside populations, per-pair delays of 1-10 ms, monitors τ_m 80 ms, a
# noise-only input population, teacher SD 2°, impulses U(−0.5, 4.5), the command after the
# RLS update, alpha 10); and `tuned`, a stated deviation from `paper` (noise SD 0.2 nA, sensor
# DC 0.4 nA per unit, inter-population synapses of 10·w_res nA). Measured in notebook 03 on
# the walk's drive: a ridge read of the monitors predicts the targets with a held-out R² of
# 0.12 (`paper`) and 0.15 (`code`, whose coupling is 30 times the paper's), below the 0.87 of
# the four sensor values alone, and 0.95 with `tuned`: with the paper's noise and sensor DC
# the sensor drive is lost in the noise, whatever the coupling. The paper's "SD 2" has no unit
# and it gives no inter-population weight; the tuned values are the ones at which its own
# claims (sensor populations that "closely reflect the sensor stream", a reservoir with
# memory) hold. `paper`, `code` and `tuned` also learn for the script's durations, 148.26 s
# open loop + 148.26 s mixing (`code_learning`, labelled `l148`).
# The fourth condition, `tuned+lp3`, is the tuned reservoir with the monitor state low-passed
# before the readout (`LoopConfig.monitor_filter_hz` = 3 Hz, a 3rd-order causal Butterworth, in
# learning and testing alike). The readout then learns from a smoother state. This is not in the
# paper: it is the most effective change found (it was measured against 2 and 5 Hz for walking).
#
# The fifth, `tuned+lp4 r120` (run with `full`), changes two more numbers, both stated
# deviations: the monitor low-pass at 4 Hz, and a mixing ramp of 120 s instead of the paper's
# 40 s (`long_ramp_s`; the open-loop phase stays 40 s). It was chosen on walking free runs outside this notebook,
# on these same seeds 0-4, among ramps of 40-200 s and cut-offs of 3-8 Hz (not a full grid;
# RLS alpha 10 and 250, no teacher noise and 600 populations did no better), for the walk
# written before (the noise-aware search's seed 1); it was not chosen again for the present
# walk. For that walk, with 3 Hz the readout lost the harmonics above 3 Hz (the target had
# 5 % of its power there, the learned readout 0.8-1.9 %), which alone can cost up to about
# 0.2 of NRMSE (√0.04); at 5 and 8 Hz, and with ramps of 80 and 200 s, the robot fell in
# some seeds. It was chosen on these seeds; until commit 5b18e3e it was a default condition
# and the held-out seeds' (its numbers below are from then).
#
# The sixth, **`best`, is the best protocol the studies found** (`notebooks/studies/`,
# FINDINGS §2), every change a stated deviation, chosen there on check seeds 100-104, so that
# seeds 0-4 here and the held-out seeds 10-14 are seeds no choice saw. Per gait its own target:
# the walk searched to hold a push at any point of its cycle and to be read from its knees
# (`walking-push`, study 10), the bound searched likewise with its pushes spread over 8 cycles
# (`bounding-push`, study 12). Both are learned on `tuned+lp3+s2` (the tuned preset, monitors
# low-passed at 3 Hz, the sensor path at 2 Hz), taught their CPG low-passed at 2 Hz
# (`GaitExperiment.target_lowpass_hz`, study 09), over 40 s open loop and a 120 s ramp, then
# with RLS on at F = 1 (`closed_learning`, study 10): 60 s for the walk, flipped onto its back
# for 3 s at 5, 20 and 35 s into it (`flip_learning`), 20 s for the bound, whose sensor DC is
# 1.2 times the preset's (study 11). The studies judged it on controllers replayed from home
# (`experiments.run_controller`); here it goes through this notebook's tests as every other
# condition does, continuing from learning.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
gaits_to_run = ["walking", "bounding"]
n_populations = 300
# True (`nox -s reproduce -- --full`): every condition and the script's durations (several
# hours; the code network is the slow one); False: the paper's setup against the best ones
full = False
# experiments.condition_loop's names, or "best" (the best protocol, below); None: ["paper",
# "tuned+lp3", "best"], with full also "code", "tuned" and "tuned+lp4"
conditions = None
open_loop_s = 40.0
ramp_s = 40.0
# conditions run with a longer mixing ramp (a deviation); None: "tuned+lp4" 120 s if it runs
long_ramp_s = None
# the best protocol the studies found (FINDINGS §2), the condition "best": per gait its own
# gait file (the push-aware walk of study 10, the bound read from its knees of study 12),
# taught its CPG low-passed at best_target_lowpass_hz, learned on best_condition's loop with
# a best_ramp_s ramp and then best_closed_learn_s at F = 1 with RLS on (flipped onto its
# back for 3 s at each of best_learning_flips_s into it), the sensor DC times best_sensor_dc
best_gaits = {"walking": "walking-push", "bounding": "bounding-push"}
best_condition = "tuned+lp3+s2"
best_target_lowpass_hz = 2.0
best_ramp_s = 120.0
best_closed_learn_s = {"walking": 60.0, "bounding": 20.0}
best_learning_flips_s = {"walking": [5.0, 20.0, 35.0], "bounding": []}
best_sensor_dc = {"walking": 1.0, "bounding": 1.2}
# conditions also learned for the authors' script's durations (experiments.CODE_LEARNING_S
# open loop, the same mixing: 7413 loop steps each); None: with full ["paper", "code",
# "tuned"], else none
code_learning = None
held_out_condition = "best"  # run again, free run only, on held_out_seeds
# None: 10-14 with full, else none (a default run's seeds 0-4 are already unseen by the best
# protocol's choice, made on seeds 100-104); a smoke run learns one
held_out_seeds = None
# the best condition's controllers of these seeds replayed with NEST as the brain beside ours
# (issue #45; None: the first seed, with full every seed of `seeds`; [] none). NEST steps one
# network at about 1.5-3 s per simulated second: the five seeds of both gaits take 10-17 min
brain_seeds = None
test_s = 30.0
figures_dir = "figures"
results_dir = "data/results"

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from tigrillo_lib import closed_learning, experiments, flip_learning, metrics, plots
from tigrillo_lib.infra import io, notebook

FIG, RES = notebook.setup(figures_dir, results_dir)
code_learning_s = experiments.CODE_LEARNING_S
if conditions is None:
    conditions = (["paper", "code", "tuned", "tuned+lp3", "tuned+lp4", "best"] if full
                  else ["paper", "tuned+lp3", "best"])
if long_ramp_s is None:
    long_ramp_s = {"tuned+lp4": 120.0} if "tuned+lp4" in conditions else {}
if code_learning is None:
    code_learning = ["paper", "code", "tuned"] if full else []
if held_out_seeds is None:
    held_out_seeds = [10, 11, 12, 13, 14] if full or smoke else []
if smoke:
    n_seeds, n_populations, open_loop_s, ramp_s, test_s = 2, 30, 4.0, 4.0, 12.0
    long_ramp_s = {c: 2 * ramp_s for c in long_ramp_s}
    held_out_seeds = held_out_seeds[:1]
    code_learning_s = 2 * ramp_s
    best_ramp_s = 2 * ramp_s
    best_closed_learn_s = {g: 8.0 if best_learning_flips_s.get(g) else 2.0
                           for g in best_closed_learn_s}
    best_learning_flips_s = {g: [1.0] if f else [] for g, f in best_learning_flips_s.items()}
seeds = [seed + i for i in range(n_seeds)]
for name, given in (("long_ramp_s", long_ramp_s), ("code_learning", code_learning)):
    unknown = sorted(set(given) - set(conditions))
    if unknown:
        raise ValueError(f"{name} names {unknown}; allowed: conditions run here, {conditions}")
if "best" in code_learning or "best" in long_ramp_s:
    raise ValueError("code_learning and long_ramp_s name 'best'; allowed: conditions of "
                     "experiments.condition_loop (the best protocol has its own durations)")
if "best" in conditions:
    for name in ("best_gaits", "best_closed_learn_s", "best_learning_flips_s", "best_sensor_dc"):
        missing = sorted(set(gaits_to_run) - set(globals()[name]))
        if missing:
            raise ValueError(f"{name} has no entry for {missing}; allowed: one per gait of "
                             f"gaits_to_run, {gaits_to_run}")
# whether the held-out section runs: a condition to run and seeds to run it on
run_held_out = held_out_condition is not None and bool(held_out_seeds)
if run_held_out and held_out_condition not in conditions:
    raise ValueError(f"held_out_condition = {held_out_condition!r}; allowed: None or one of "
                     f"{conditions} (or no held_out_seeds)")
DISTURBANCES = experiments.NOTEBOOK_DISTURBANCES  # a push and a flip, each at 3 s
NOUN = {"walking": "walk", "bounding": "bound"}  # a gait as the text and the clips name it


def ramp_of(cond):
    return long_ramp_s.get(cond, ramp_s)


def label(cond, learning=None):
    """The condition's name in tables: with its ramp when that is not the paper's, or with
    ``l<s>`` when it learns for ``learning`` seconds open loop and as long mixing."""
    if learning is not None:
        return f"{cond} l{learning:.0f}"
    return cond if ramp_of(cond) == ramp_s else f"{cond} r{ramp_of(cond):g}"


def best_experiment(g, **kw):
    """The best protocol's experiment of gait ``g`` (the parameters' ``best_*``): learning at
    F = 1 after the ramp (`closed_learning`), through flips if it has any (`flip_learning`)."""
    args = dict(closed_learn_s=best_closed_learn_s[g], n_populations=n_populations,
                open_loop_s=open_loop_s, ramp_s=best_ramp_s, test_s=test_s,
                target_lowpass_hz=best_target_lowpass_hz, **kw)
    if best_learning_flips_s[g]:
        exp = flip_learning.experiment(best_gaits[g], best_condition,
                                       learning_flips_s=tuple(best_learning_flips_s[g]), **args)
    else:
        exp = closed_learning.experiment(best_gaits[g], best_condition, **args)
    return experiments.with_sensor_dc(exp, best_sensor_dc[g])


def experiment(cond, g, learning=None, **kw):
    """Notebook 05's experiment: the paper's durations (or the condition's longer ramp), or
    ``learning`` seconds open loop and as long mixing; for ``"best"`` the best protocol's."""
    if cond == "best":
        return best_experiment(g, **kw)
    ol, ramp = (open_loop_s, ramp_of(cond)) if learning is None else (learning, learning)
    return experiments.notebook_experiment(g, cond, n_populations=n_populations,
                                           open_loop_s=ol, ramp_s=ramp, test_s=test_s, **kw)


def train(exp, g, lab, run_seeds):
    """The cached learning run and tests of ``exp`` on ``run_seeds``; its metrics'
    ``reservoir`` is the condition label ``lab``, ``gait`` is ``g``, the gait notebook 05 names
    (``walking``, ``bounding``), and ``gait_file`` the file learned."""
    learn = (closed_learning.cached_train_and_test
             if isinstance(exp, closed_learning.ClosedLearningExperiment)
             else experiments.cached_train_and_test)
    r = learn(exp, run_seeds)
    r.metrics["reservoir"] = lab
    r.metrics["gait_file"], r.metrics["gait"] = r.metrics["gait"], g
    return r


# (condition, learning): learning None for the paper's 40 s + 40 s (or the condition's ramp)
RUNS = [(c, None) for c in conditions] + [(c, code_learning_s) for c in code_learning]
results = {}  # "<condition label>_<gait>" -> GaitResult
for cond, learning in RUNS:
    for g in gaits_to_run:
        lab = label(cond, learning)
        key = f"{lab}_{g}"
        results[key] = r = train(experiment(cond, g, learning, disturbances=DISTURBANCES), g,
                                 lab, seeds)
        print(key, r.status, f"learning wall {r.timing['learning_wall_s']:.0f} s")
metrics_all = pd.concat([r.metrics for r in results.values()], ignore_index=True)

# %% [markdown]
# ## Target against closed-loop readout (the paper's walking and bounding figures)
#
# Top: the target motor signals; bottom: the readout during the free-running test, seed 0.

# %%
for g, r in results.items():
    if r.test.empty:
        print(f"{g}: no free run ({r.status})")
        continue
    t0 = float(r.test["time_s"].iloc[0]) + 2.0
    fig = plots.target_vs_readout(r.test, t0, t0 + 4.0, learner=0,
                                  title=f"{g}: target (top) and closed-loop readout (bottom)")
    plots.savefig(fig, FIG / f"05_{g.replace('+', '-').replace(' ', '-')}_target_vs_readout.png")

# %% [markdown]
# ## Free-running test: every seed

# %%
# the pass columns, one per reading (`experiments.PASS_READINGS`; the first is the criteria
# as stated)
free = experiments.with_passes(metrics_all[metrics_all["test"] == "free_run"])
groups = list(results)
cols = ["reservoir", "gait", "seed", "status", "freq_target_hz", "freq_readout_hz", "freq_err_rel", "nrmse",
        "nrmse_windowed", "phase_err_deg", "distance_m", "open_loop_distance_m", "distance_ratio",
        "planar_distance_ratio", "path_distance_ratio", "heading_distance_ratio", "upright_min"] + [
            c for c, _, _ in experiments.PASS_READINGS]
free[[c for c in cols if c in free]]

# %%
fig, axes = plt.subplots(3, 3, figsize=(12, 9.5), sharex=True, constrained_layout=True)
crit = [(col, thr, op.replace("<=", "≤").replace(">=", "≥"))  # the free-run panels
        for col, (op, thr) in experiments.CRITERIA.items() if col != "cycles_to_recover"]
for ax, (col, thr, op) in zip(axes.flat, crit, strict=True):
    for i, key in enumerate(groups):
        pre, g = key.split("_", 1)
        v = free.loc[(free["gait"] == g) & (free["reservoir"] == pre), col].to_numpy(dtype=float)
        ax.scatter(np.full(len(v), i) + np.linspace(-0.1, 0.1, len(v)), v, s=14)
    ax.axhline(thr, color="k", ls="--", lw=0.8)
    ax.set_title(f"{col} (pass {op} {thr:g})", fontsize=9)
for ax in axes[-1]:
    ax.set_xticks(range(len(groups)), [k.replace("_", " ") for k in groups], fontsize=7,
                  rotation=50, ha="right")
plots.savefig(fig, FIG / "05_free_run_metrics.png")

# %% [markdown]
# **The walk and its margin.** When the plain search's walk was the one written, it fell closed
# loop in every seed and condition of this notebook, while its readouts followed the target's
# frequency and phase relations until the robot went over (`upright_min` below cos 60° = 0.5;
# in notebook 02's check on seeds 100-119 the plain walks stay up in 4 of 60 runs). Played open
# loop with smooth noise on the hip targets (notebook 02, section 4), those walks fall in
# 12-100 % of the draws at 4° RMS, the bounds in at most 6 % up to 6°: a learned readout errs
# by several degrees, so the walk's small margin was the limit. Notebook 02 now also searches
# walks judged under 4° of noise and writes the walking candidate that a closed-loop check
# learns best (on reservoir seeds 100-119, not the seeds here): the noise-aware search's
# seed 3.
#
# With `tuned+lp3` that walk keeps its frequency (within 1.7 %) and phase relations (within
# 6.6°) in 5 of 5 seeds, but falls in 2 of 5. Its windowed NRMSE is 0.29-0.41 (3 of 5 at 0.35
# or less), its path 76-87 % of the open-loop CPG's, its planar displacement 16-77 % (3 of 5 at
# 60 % or more): it passes in 1 of 5 seeds on the windowed NRMSE with the displacement or the
# path. Pushed, its gait is back within half a cycle in 4 of 5 seeds, but the robot tilts past
# 60° in every push test (in 4 of 5 it is upright again at the end); flipped and set back, it
# is back in its gait within half a cycle and ends upright in 5 of 5.
#
# Measured at commit 60e972d, when it was a default condition (now `full` only): with
# `tuned+lp4 r120` the walk keeps its frequency (within 1.2 %) and phases (within 3.2°)
# and stays upright in 5 of 5 seeds, with a windowed NRMSE of 0.22-0.26, a planar displacement
# of 65-81 % and a path of 80-87 % of the CPG's, each in 5 of 5. So it passes in 5 of 5 seeds
# on the windowed NRMSE with the displacement or the path. As stated it passes in none: its
# one-lag NRMSE is 0.37-0.69, and along x it goes 80 % of the CPG's distance in one seed and
# -18 % to 26 % in the others. It walks nearly straight (displaced 75-101 % of its
# stride-averaged path; the walk written before, 14-83 %), but not along x; along its first
# cycle's heading it is displaced -37 % to 78 % of the CPG's (2 of 5 at 60 % or more). It does
# not hold up against the push: it falls in 4 of 5 seeds (its gait is back within 0.75 cycles
# in 2 of 5). Flipped and set back, its gait is back at once in 5 of 5 and it ends upright in
# 3 of 5. On the held-out seeds 10-14 it falls in 2 of 5 free runs and passes in 3 of 5 on the
# windowed NRMSE with the displacement or the path (the walk written before: fell in 3, passed
# in 2 on the path). One held-out seed has a one-lag NRMSE of 0.28, within the criterion, but
# walks away from x.
#
# The bound with `tuned+lp3` keeps frequency (within 2.3 %) and phases (within 1.7°) and stays
# upright in 5 of 5 seeds, with a windowed NRMSE of 0.24-0.30, a planar displacement of 73-82 %
# and a path of 76-81 % of its CPG's: it passes in 5 of 5 seeds on the windowed NRMSE with the
# displacement or the path, and in 3 of 5 with the distance along x (two seeds turned; along
# their first cycle's heading one is displaced 80 % of the CPG's, the other 10 %). After every
# push it is back in its gait at once and upright, after every flip within 1.25 cycles. With
# `tuned+lp4 r120` (at commit 60e972d) it passes in 4 of 5 seeds on each windowed reading, along x too (the fifth
# has a windowed NRMSE of 0.354 and turned away from x), and after every push and flip it is
# back within 1.5 cycles and upright. On the held-out seeds it stays upright in 5 of 5 and
# passes in 4 of 5 on the windowed NRMSE with the path, 2 of 5 with the displacement (46-73 %)
# and 1 of 5 along x. As stated it passes in none, for its one-lag NRMSE (0.77-1.22 with
# `tuned+lp3`, 0.65-1.24 with `tuned+lp4 r120`, 0.69-1.24 held out).
#
# The walk written before walked in arcs. Measured outside the notebooks on `tuned+lp4 r120`,
# seeds 0-4, that came from its learned waveforms, not from where the free runs started: its
# target CPG played open loop from the state where each free run starts went nearly straight
# (displacement 92-98 % of its path), while each seed's readout averaged over its cycles,
# played open loop from home, turned by 136-210° in 28 s in 4 of 5 seeds (the target: 34°).
# Study 09 (Part II) splits a learned walk's waveform error into the part that is the same on
# the left and right legs and the part that differs, and teaches a band-limited target instead,
# as the best protocol does.
#
# **The best protocol** (`best`: the studies' walk and bound, each taught its CPG low-passed at
# 2 Hz, learning on at F = 1 after the ramp, the walk through three flips, the bound at x1.2
# sensor DC; chosen on seeds 100-104, so seeds 0-4 are unseen by it). *The bound* passes every
# free-run criterion as stated in 5 of 5 seeds: frequency within 0.4 %, phases within 1.5°,
# one-lag NRMSE 0.15-0.34 (windowed 0.09-0.11), along x 83-90 % of its CPG's distance, upright
# (held-out seeds, with `full`: 4 of 5). After the push and after the flip its gait is back
# within a quarter cycle and it is upright, in 5 of 5. *The walk* keeps its frequency (within 0.8 %) and
# phases (within 0.6°), upright, with a windowed NRMSE of 0.15-0.17 and 78-85 % of its CPG's
# distance along x (path 77-85 %): every windowed reading passes in 5 of 5, but as stated in
# 1 of 5 (one-lag NRMSE 0.24-0.56: the slow phase drift the windowed reading forgives; held-out
# seeds 2 of 5). Flipped and set back, its gait is back
# within 1.75 cycles and it is upright in 5 of 5; pushed, the gait is back in 4 of 5 (within 2
# cycles), the robot upright throughout in 3 of 5 (seed 0 falls, seed 4 tilts past 60° and
# stands again). So with the best protocol the bound meets issue #5's criteria in this
# notebook's own tests; the walk misses the one-lag NRMSE and, in one seed, the push. The
# studies' verdict on these controllers replayed from home (FINDINGS §2: 25 of 30 as stated
# for the walk) is a different test from this one, which goes on from the end of learning.

# %% [markdown]
# **The authors' network** (`code`; SPEC §3b, issue #42) learns neither gait, at the paper's
# 40 s + 40 s or at the script's 148 s + 148 s. Run with `full` (`nox -s reproduce -- --full`);
# the numbers here are from this notebook run with `conditions: [paper, code, tuned]` and
# `code_learning: [paper, code, tuned]` on seeds 0-4 (`data/results/05_presets/`, whose README
# gives the command). At 40 s + 40 s its readouts fit the teacher while it drives, but run free
# the robot falls in every seed (walking: upright at least once below 60° in 5 of 5, the
# readout 4-33 % off the target's frequency and 8-24° off its phases, windowed NRMSE
# 0.87-1.00; bounding: on its back in 5 of 5, 2-44 % off in frequency, windowed NRMSE
# 0.83-1.02); it comes back upright from none of the pushes and from 1 and 2 of the five
# flips. At 148 s + 148 s it stays upright more often, but it does not learn the gait: the walk
# is upright in 4 of 5 seeds, 0.1-13 % off in frequency and 6-33° off in phase, windowed NRMSE
# 0.75-0.86, and it goes -8 % to 7 % of its CPG's distance along x (a path of 26-32 %); the
# bound is upright in 3 of 5, 0.7-16 % off, windowed NRMSE 0.80-0.89, along x -20 % to 23 %
# (path 28-31 %). Pushed, the walk is back in its gait and upright in 4 of 5, the bound
# upright in none (its gait back in 2); flipped, each is back and upright in 4 of 5. With the sensors cut the bound's readouts diverge within
# 0.5 s in every seed, at either length. No seed passes any reading at either length. The
# paper's preset behaves the same way (at 148 s + 148 s upright in 4 of 5 walks and 3 of 5
# bounds, windowed NRMSE 0.79-0.98, none passing), and `tuned` learns no better in 148 s
# than in 40 s (1 walk of 5 passes windowed with the path at 40 s, none at 148 s). So the
# script's 30-fold coupling and longer learning do not give the reservoir a state to learn
# from at the paper's noise and sensor DC (notebook 03: held-out R² 0.15): `tuned`'s noise
# and sensor DC are still needed. Whether `tuned`'s tenfold coupling is too, given the
# script's stronger one, is not measured (the `code` network with `tuned`'s noise and DC
# would say).

# %% [markdown]
# ## Robustness: pushed, and flipped onto its back for 3 s
#
# The readout's front-left signal and the torso's uprightness around each disturbance, seed 0,
# one row per run (the first 12 s of each test; the disturbance is shaded, the dotted line is
# the fall limit); then the cycles to recover for every seed.

# %%
tests_shown = [t for t in ("push", "flip") if any(t in r.tests for r in results.values())]
SHOWN_S = 12.0  # the first seconds of each test: the disturbance starts at 3 s
# one row per run, two panels per test (FL hip, torso uprightness)
fig, axes = plt.subplots(len(results), 2 * max(1, len(tests_shown)),
                         figsize=(12, 1.5 * len(results) + 0.8), sharex=True, squeeze=False,
                         constrained_layout=True)
for row, (g, r) in enumerate(results.items()):
    axes[row, 0].set_ylabel(g.replace("_", "\n"), fontsize=7)
    for j, name in enumerate(tests_shown):
        a_hip, a_up = axes[row, 2 * j], axes[row, 2 * j + 1]
        a_up.set_ylim(-1.05, 1.05)
        if row == 0:
            a_hip.set_title(f"{name}: FL hip (deg)", fontsize=8)
            a_up.set_title(f"{name}: torso upright", fontsize=8)
        if name not in r.tests:
            continue
        f = r.tests[name]
        f = f[f["learner"] == 0]
        t = f["time_s"].to_numpy() - f["time_s"].iloc[0]
        keep = t <= SHOWN_S
        a_hip.plot(t[keep], f["target_FL"].to_numpy()[keep], "k", lw=0.6, label="target")
        a_hip.plot(t[keep], f["readout_FL"].to_numpy()[keep], color=plots.LEG_COLORS["FL"], lw=0.8,
                   label="readout")
        a_up.plot(t[keep], f["torso_upright"].to_numpy()[keep], color="tab:purple", lw=0.8)
        a_up.axhline(experiments.UPRIGHT_MIN, color="k", ls=":", lw=0.6)
        on = f["disturbance"].astype(str).str.len().to_numpy() > 0
        if on.any():
            for ax in (a_hip, a_up):
                ax.axvspan(t[on].min(), t[on].max(), color="0.85", lw=0)
for ax in axes[-1]:
    ax.set_xlabel("time in test (s)", fontsize=8)
axes[0, 0].legend(fontsize=6, loc="lower left")
plots.savefig(fig, FIG / "05_disturbances.png")

rec = metrics_all[metrics_all["test"].isin(["push", "flip"])]
rec[[c for c in ["reservoir", "gait", "seed", "test", "status", "cycles_to_recover", "recovered_5_cycles",
                 "upright_end", "recovered_upright"] if c in rec]]

# %% [markdown]
# ## Control: the sensors cut after learning
#
# A learner whose readout diverges (NaN, or beyond 360°) leaves the batch; the others go on
# (`ClosedLoop.run(..., on_divergence="mask")`). `diverged_after_s` is when, from the test's
# start; the metrics of a diverged learner are of its steps before that (NaN when fewer than
# 5 s are left after the 2 s transient).

# %%
cut = metrics_all[metrics_all["test"] == "sensors_cut"]
cut[[c for c in ["reservoir", "gait", "seed", "status", "diverged_after_s", "freq_readout_hz",
                 "freq_err_rel", "nrmse", "nrmse_windowed", "phase_err_deg", "distance_ratio",
                 "planar_distance_ratio"] if c in cut]]

# %% [markdown]
# ## Held-out seeds
#
# `held_out_condition` (`best`) learns again, free run only (no disturbances, no sensors cut),
# with reservoir, readout, sensor and teacher noise seeds `held_out_seeds` (10-14 with `full`;
# a default run none, for its time budget), which took no part in any choice of it (nor did
# seeds 0-4: it was chosen on seeds 100-104). Measured at commit 5b18e3e, when it was in the
# default run: the bound passes as stated in 4 of 5 (one-lag NRMSE 0.13-0.37), the walk in 2
# of 5 (0.28-0.44), every windowed reading in 5 of 5 for both.

# %%
held_out = pd.DataFrame()
if run_held_out:
    rows = []
    for g in gaits_to_run:
        r = train(experiment(held_out_condition, g, disturbances=(), sensors_cut_test=False), g,
                  label(held_out_condition), held_out_seeds)
        rows.append(r.metrics)
        print(g, r.status, f"learning wall {r.timing['learning_wall_s']:.0f} s")
    held_out = experiments.with_passes(pd.concat(rows, ignore_index=True))
held_out[[c for c in cols if c in held_out]]

# %% [markdown]
# ## Clips: a learned walk and bound replayed, pushed and flipped
#
# Seed 0's controller of `clip_condition` for each gait, saved (`experiments.save_controller`)
# and replayed from home (`experiments.run_controller`: 4 s of the target, then the readout
# alone), pushed sideways at 1 s of the free run (20 N for 0.2 s) and flipped onto its back at
# 3 s (for 3 s), rendered offscreen (`tigrillo_lib.video.controller_clip`) to a GIF in
# `figures/`. A replay that stops early (a diverged readout) writes no clip and says why.

# %%
import tempfile

from tigrillo_lib import video
from tigrillo_lib.loop import Flip, Push

clip_condition = "tuned+lp3" if "tuned+lp3" in conditions else conditions[-1]
clip_size = dict(fps=5, width=96, height=72) if smoke else dict(fps=10, width=320, height=240)
flip = Flip(1.5, 1.0) if smoke else Flip(3.0)
clips = {}
with tempfile.TemporaryDirectory() as tmp:
    for g in gaits_to_run:
        r = results[f"{label(clip_condition)}_{g}"]
        name = NOUN.get(g, g)
        try:
            ctrl, _ = experiments.save_controller(f"{tmp}/{g}", r)
            out, _ = video.controller_clip(ctrl, FIG / f"video_{name}_closed_loop.gif",
                                           3.0 if smoke else 9.0, [Push(1.0), flip],
                                           seed=seeds[0], **clip_size)
            clips[g] = {"condition": label(clip_condition), "seed": seeds[0],
                        "clip": io.shown(out)}
        except (RuntimeError, ValueError) as e:  # learning or the replay stopped: no clip
            clips[g] = {"condition": label(clip_condition), "seed": seeds[0], "clip": None,
                        "reason": str(e)}
clips

# %% [markdown]
# ## The same controllers on NEST (issue #45)
#
# The best protocol's controllers of each gait (seeds `brain_seeds`: a default run seed 0, with
# `full` all five; the five of both gaits, measured in commit d348ea6: the bound within 5 % and
# 15° of our replay and upright in 5 of 5 seeds, the walk in 3 of 5, where our own replay of
# seed 2 fell and ran 8 % fast while NEST's stayed up, and NEST's of seed 4 fell), saved
# (`experiments.save_controller`) and replayed from home as in the clips, 30 s free, once
# with our kernel as the brain and once with the reservoir stepped in NEST 3.10
# (`experiments.compare_brains`: `run_controller(..., brain="nest")`, the network built
# through the PyNN export, `tigrillo_lib.snn.pynn_export`; every 20 ms the sensor DC set, 20
# steps simulated, the monitors read). With noise the two brains draw different noise
# (NEST's `noise_generator`, our counter-based streams): two realisations of one
# controller. Issue #45's criteria for the NEST replay against ours: frequency within 5 %,
# phase relations within 15°, upright. Noise off the two are the same to rounding (the nest
# session's tests: the same spikes, V within 1e-9 mV). Needs NEST and PyNN (`pip install
# .[pynn]`); without them the section says so.

# %%
def best_label(g):
    """The condition of gait ``g`` passing the most seeds as stated, then windowed with the
    path (the first of a tie in the order run)."""
    f = free[free["gait"] == g]
    scores = {lab: (int(grp["passes"].sum()), int(grp["passes_windowed_path"].sum()))
              for lab, grp in f.groupby("reservoir", sort=False)}
    return max(scores, key=lambda lab: scores[lab]) if scores else None


def shown_best(g):
    """The condition the verdict and the NEST replays show as the best setup of gait ``g``:
    the best protocol where it runs, else :func:`best_label`'s."""
    return "best" if "best" in conditions else best_label(g)


if brain_seeds is None:
    brain_seeds = seeds if full else seeds[:1]
brain_rows = []
try:
    from tigrillo_lib.snn.pynn_export import import_pynn_nest

    import_pynn_nest()
    have_nest = True
except ImportError as e:
    have_nest = False
    print(f"NEST brain comparison skipped: {e}")
if have_nest and brain_seeds:
    with tempfile.TemporaryDirectory() as tmp:
        for g in gaits_to_run:
            lab = shown_best(g)
            r = results[f"{lab}_{g}"]
            if r.status.get("learning") != "ok":
                print(f"{g}: {lab} did not finish learning; no controller to replay")
                continue
            ctrl, _ = experiments.save_controller(f"{tmp}/{g}", r)
            df = experiments.compare_brains(ctrl, test_s, [s for s in brain_seeds if s in seeds],
                                            nest_threads=torch.get_num_threads())
            brain_rows.append(df.assign(gait=g, condition=lab))
brains = pd.concat(brain_rows, ignore_index=True) if brain_rows else pd.DataFrame()
BRAIN_COLS = ["gait", "condition", "seed", "brain", "status", "freq_readout_hz", "upright_min",
              "diff_freq_rel", "diff_phase_deg", "freq_ok", "phase_ok", "upright",
              "network_ms_per_sim_s", "replay_s_per_sim_s"]
brains[[c for c in BRAIN_COLS if c in brains]] if len(brains) else brains

# %% [markdown]
# ## Summary over seeds (mean, SD, count passing)

# %%
summary = metrics.summarise_over_seeds(
    metrics_all, metrics=[k for k in experiments.CRITERIA if k in metrics_all],
    by=["reservoir", "gait", "test"],
    thresholds={k: v for k, v in experiments.CRITERIA.items() if k in metrics_all})


def pass_counts(table, col, keys):
    """Seeds passing (``col`` of a free-run table) for each "<condition label>_<gait>" key (0
    for a run that left no free-run rows, learning having diverged for every seed)."""
    got = table.groupby(["reservoir", "gait"])[col].sum() if len(table) else pd.Series(dtype=int)
    return {k: int(got.get(tuple(k.split("_", 1)), 0)) for k in keys}


held_out_keys = ([] if not run_held_out
                 else [f"{label(held_out_condition)}_{g}" for g in gaits_to_run])


def described(c, learning):
    """What the results file says of condition ``c`` learned for ``learning`` s (or not)."""
    if c == "best":
        cond = experiments.parse_condition(best_condition)
        return {"preset": experiments.PRESETS[cond.preset].as_dict(),
                "condition": best_condition, "monitor_filter_hz": cond.monitor_filter_hz,
                "sensor_filter_hz": cond.sensor_filter_hz, "open_loop_s": open_loop_s,
                "ramp_s": best_ramp_s, "target_lowpass_hz": best_target_lowpass_hz,
                "per_gait": {g: {"gait": best_gaits[g], "closed_learn_s": best_closed_learn_s[g],
                                 "learning_flips_s": best_learning_flips_s[g],
                                 "sensor_dc_factor": best_sensor_dc[g]} for g in gaits_to_run}}
    return {"preset": experiments.PRESETS[experiments.parse_condition(c)[0]].as_dict(),
            "monitor_filter_hz": experiments.parse_condition(c)[1],
            "open_loop_s": open_loop_s if learning is None else learning,
            "ramp_s": ramp_of(c) if learning is None else learning}


out = {
    "seeds": seeds, "n_populations": n_populations, "smoke": smoke,
    "conditions": {label(c, learning): described(c, learning) for c, learning in RUNS},
    "durations_s": {"open_loop": open_loop_s, "ramp": ramp_s, "test": test_s,
                    "transient": experiments.TRANSIENT_S},
    "per_seed": metrics_all.replace({np.nan: None}).to_dict(orient="records"),
    "summary": summary.replace({np.nan: None}).to_dict(orient="records"),
    **{f"free_run_{col.replace('passes', 'pass')}": pass_counts(free, col, groups)
       for col, _, _ in experiments.PASS_READINGS},
    "held_out": {
        "condition": (None if not run_held_out
                      else label(held_out_condition)),
        "seeds": held_out_seeds,
        "per_seed": held_out.replace({np.nan: None}).to_dict(orient="records"),
        **{f"free_run_{col.replace('passes', 'pass')}": pass_counts(held_out, col, held_out_keys)
           for col, _, _ in experiments.PASS_READINGS}},
    "wall_s": {k: r.timing for k, r in results.items()},
    "clips": clips,
    "nest_brain": {"seeds": list(brain_seeds), "replay_s": test_s,
                   "freq_tol_rel": experiments.BRAIN_FREQ_TOL_REL,
                   "phase_tol_deg": experiments.BRAIN_PHASE_TOL_DEG,
                   "rows": brains.replace({np.nan: None}).to_dict(orient="records")},
}


def count(frame, col):
    """``col``'s passes over the seeds of ``frame`` (``k/n``)."""
    return f"{int(frame[col].sum())}/{len(frame)}" if len(frame) else "0/0"


def deviation(g, lab):
    """The verdict's deviation of condition label ``lab`` for gait ``g``."""
    if lab != "best":
        return experiments.deviation(lab)
    flips = best_learning_flips_s[g]
    return (f"beyond the paper: the gait {best_gaits[g]} (searched in the studies), "
            f"{best_condition}'s loop (tuned preset; monitors and sensors low-passed), its "
            f"target low-passed at {best_target_lowpass_hz:g} Hz, a {best_ramp_s:g} s ramp, "
            f"then {best_closed_learn_s[g]:g} s of learning at F = 1"
            + (f" with {len(flips)} flip{'s' if len(flips) > 1 else ''}" if flips else "")
            + (f", the sensor DC x{best_sensor_dc[g]:g}" if best_sensor_dc[g] != 1 else ""))


def disturbed(g, lab):
    m = metrics_all[(metrics_all["gait"] == g) & (metrics_all["reservoir"] == lab)]
    return ", ".join(f"{t} {count(m[m['test'] == t], 'recovered_upright')}"
                     for t in ("push", "flip") if (m["test"] == t).any())


verdict = []
for g in gaits_to_run:
    paper_f = free[(free["gait"] == g) & (free["reservoir"] == label("paper"))]
    best = shown_best(g)
    best_f = free[(free["gait"] == g) & (free["reservoir"] == best)]
    verdict.append({
        "claim": f"§3.1 the learned {NOUN.get(g, g)} runs free (frequency, phases, NRMSE, "
                 "distance)",
        "paper_setup": f"as stated {count(paper_f, 'passes')}, upright "
                       f"{int((paper_f['upright_min'] >= experiments.UPRIGHT_MIN).sum())}"
                       f"/{len(paper_f)}",
        "best_setup": f"{best}: as stated {count(best_f, 'passes')}, windowed with the path "
                      f"{count(best_f, 'passes_windowed_path')}",
        "deviation": deviation(g, best),
        "figure": "figures/05_free_run_metrics.png"})
    verdict.append({
        "claim": f"§3.1 the learned {NOUN.get(g, g)} recovers from a push and a flip",
        "paper_setup": disturbed(g, label("paper")) or "not run",
        "best_setup": f"{best}: {disturbed(g, best)}",
        "deviation": "as above", "figure": "figures/05_disturbances.png"})
cut_rows = metrics_all[metrics_all["test"] == "sensors_cut"]
cut_ok = experiments.with_passes(cut_rows) if len(cut_rows) else cut_rows
verdict.append({
    "claim": "§3.1 with the sensors cut the gait is lost",
    "paper_setup": "no gait passes any reading" if not len(cut_ok) or not any(
        cut_ok[c].any() for c, _, _ in experiments.PASS_READINGS) else
        f"{int(cut_ok['passes_windowed_path'].sum())} of {len(cut_ok)} runs pass windowed",
    "best_setup": f"readouts diverged in {int(cut_rows['diverged_after_s'].notna().sum())} of "
                  f"{len(cut_rows)} runs", "deviation": "—",
    "figure": "figures/05_free_run_metrics.png"})
nest_rows = brains[brains["brain"] == "nest"] if len(brains) else brains
for g in (nest_rows["gait"].unique() if len(nest_rows) else []):
    n = nest_rows[nest_rows["gait"] == g]
    ok = n["freq_ok"].astype(bool) & n["phase_ok"].astype(bool) & n["upright"].astype(bool)
    verdict.append({
        "claim": f"(the paper's simulator) the learned {NOUN.get(g, g)} replayed with NEST as the brain",
        "paper_setup": "—",
        "best_setup": f"{n['condition'].iloc[0]}: NEST within "
                      f"{100 * experiments.BRAIN_FREQ_TOL_REL:g} % and "
                      f"{experiments.BRAIN_PHASE_TOL_DEG:g}° of our replay, upright, "
                      f"in {int(ok.sum())}/{len(n)} seeds",
        "deviation": "—", "figure": "—"})
out["verdict"] = verdict
io.write_json(RES / "05_gait_generation.json", out)
# the tidy table: one row per condition ("<condition label>_<gait>", the keys of `results`),
# seed and test (pandas: io.read_tidy)
tidy = metrics_all.assign(condition=metrics_all["reservoir"] + "_" + metrics_all["gait"])
io.write_tidy(RES / "05_gait_generation.csv",
              tidy[["condition", "seed", "test", *[c for c in tidy if c not in
                                                    ("condition", "seed", "test")]]])
pd.DataFrame(verdict)
