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
# # 09 · Running free as stated, and judged from home (beyond the paper)
#
# **The question.** What does a controller learned as in notebook 05 need to meet issue #5's
# free-run criteria as stated (frequency within 5 % of the target's, phase-aligned one-lag
# NRMSE at most 0.35, forward distance along x at least 60 % of the target's played open loop,
# phase relations within tolerance, in 4 of 5 seeds), and how is a controller to be judged
# against them?
#
# **The answer**, measured at commit c398dd9 (former notebooks 09, 10 and 12; this notebook
# has not been run at full size yet):
#
# 1. **A walk with a margin** (Part I). Open loop, the written walk (notebook 02) falls in 7
#    of 16 command-noise draws at 4°. Refined around it by CMA-ES under 5° noise from
#    perturbed starts (`data/gaits/walking-refined.json`), it falls in 0 of 16. Learned with
#    notebook 05's `tuned+lp4 r120`, the refined walk keeps every free run up (10 of 10 seeds,
#    the written walk 8), but as stated it passes in none: it turns.
# 2. **A target the readout can follow** (Part II). The readout loses the CPG's harmonics
#    above about 3 Hz, and that loss, common to left and right, is what turns the walk
#    (sections 4-5). Taught the CPG low-passed at 2 Hz (causal, chosen on seeds 100-104), the
#    refined walk passes as stated in 5 of 5 seeds 0-4, 1 of 5 held-out seeds and 15 of 20
#    seeds 200-219 (rate 0.75, 95 % interval 0.53-0.89). The written walk still walks in arcs
#    (0 of 20) and the bound fails the one-lag NRMSE in every seed.
# 3. **The one-lag NRMSE is a test of timing** (sections 8 and 10): a perfect copy of a target
#    run 0.41-0.49 % off its frequency already reaches 0.35, and a free run's one-lag NRMSE is,
#    within about 0.1, what its readout's timing alone costs. The bound's phase wanders two to
#    three times as much from cycle to cycle as the walks'.
# 4. **A steadier loop** (section 11): the sensors low-passed at 2 Hz and the monitors at 3 Hz
#    (`tuned+lp3+s2`, chosen on seeds 100-104) cut the bound's wander by about 40 %, and it
#    passes as stated in 9 of 20 seeds 200-219 (0 before); the refined walk stays at 15 of 20.
# 5. **Judged from home** (Part III). Going on from learning, the distance along x measures
#    where learning left the robot facing (r = 0.90 over 180 free runs). Replayed from home
#    with `experiments.run_controller` (issue #5's public API: facing x, 4 s of the target,
#    then the readout alone), the refined walk with the knees passes as stated in 18 of 20
#    seeds 200-219 (rate 0.90, 0.70-0.97; going on 15) and in 25 of all 30 seeds; the bound
#    with its sensors on the hips in 30 of 30. Where in the cycle the 20 N push lands decides
#    whether a walk stands: pushed at 8 points of its cycle, the refined walk's gait comes
#    back in 8 of 10 seeds at 5 of them, and its robot stays up too at 2.
#
# What a controller needs, then: a gait with room for the readout's error and a target
# without the harmonics the readout cannot follow (the refined walk); for a gait whose phase
# wanders, a loop filtered below the authors' 3 Hz (the bound, which with the knees still
# passes in only 9 of 30 replayed); and a test that starts it from home. None of these is the
# paper's method.
#
# Part I is the former notebook 09, Part II the former notebook 10 (without its dead ends:
# see `FINDINGS.md`), Part III the former notebook 12. Sensors on the hips (`+hip`, a former
# notebook 11, now a `FINDINGS.md` paragraph) are replayed in Part III beside the knees, as
# there. Every setting that was chosen was chosen on reservoir seeds 100-104 by a rule fixed
# before its run; the tests use seeds 0-4, held-out 10-14 and 200-219.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
check_seeds = [100, 101, 102, 103, 104]  # every choice below (notebook 02's check seeds)
n_populations = 300
condition = "tuned+lp4"        # Parts I-II: experiments.condition_loop, notebook 05's fourth
open_loop_s = 40.0
ramp_s = 120.0                 # notebook 05's long_ramp_s for that condition
test_s = 30.0
# Part I: the refinement
refine_sigma_deg = 5.0         # command noise RMS of the refinement's plays
refine_draws = 8               # plays per individual (noise draw d from perturbed start d)
refine_noise_seed = 0
refine_starts_seed = 7
refine_fall_penalty_m = 5.0
refine_generations = 20
refine_popsize = 16
refine_sigma0 = 0.05
refine_seeds = [1, 2, 3]       # one refinement per CMA-ES seed; one is chosen closed loop
refine_duration_s = 30.0
check_sigmas_deg = [0.0, 4.0, 6.0, 8.0]  # open-loop check on draws the refinement never saw
check_draws = 16
check_noise_seed = 1
check_starts = 8
check_starts_seed = 3
gaits_dir = "data/gaits"
# Part II: the band-limited target and the loop's filters
cutoffs_hz = [2.0, 3.0, 4.0, 6.0]  # section 6: band limits compared on check_seeds
analysed_gait = "walking-refined"  # sections 4-6
gaits_to_run = ["walking-refined", "walking", "bounding"]  # sections 7, 8, 10
rate_gaits = ["walking-refined", "walking", "bounding"]  # section 9: the pass rate of these
filter_choice_gait = "bounding"       # section 11: the gait the filters are chosen for
sensor_cutoffs_hz = [3.0, 2.5, 2.0]   # section 11: the sensor path's low-pass (3 Hz: SPEC)
monitor_cutoffs_hz = [4.0, 3.0, 2.0]  # section 11: the monitors' low-pass (4 Hz: `condition`)
filter_gaits = ["walking-refined", "walking", "bounding"]  # section 11: tested with the choice
filter_rate_gaits = ["walking-refined", "bounding"]  # section 11: and their pass rate on rate_seeds
rate_seeds = list(range(200, 220))  # sections 9, 11 and 14: on these seeds,
rate_batch = 10                     # learned in batches of this many
n_harmonics = 6
bins = 50
# Part III: the replays from home
replay_condition = "tuned+lp3+s2"  # section 11's filters
target_lowpass_hz = 2.0     # section 6's band-limited target
warmup_s = 4.0              # experiments.run_controller's default
late_push_s = 10.0          # section 13: the push again, this far into the replayed free run
push_phases = 8             # section 13: the open-loop target pushed at this many points
                            # of its cycle
replay_gaits = ["walking-refined", "walking", "bounding"]
figures_dir = "figures"
results_dir = "data/results"

# %%
import dataclasses
import inspect
import math
import tempfile
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from tigrillo_lib import cpg, experiments, gaits, metrics, plots
from tigrillo_lib.infra import cache, io, notebook, paths, stats
from tigrillo_lib.loop import ClosedLoop
from tigrillo_lib.studies import command_noise, replay, replay_verdict, waveform

FIG, RES = notebook.setup(figures_dir, results_dir)
if smoke:
    n_seeds, n_populations, open_loop_s, ramp_s, test_s = 2, 30, 4.0, 8.0, 12.0
    held_out_seeds, check_seeds = held_out_seeds[:1], check_seeds[:1]
    # Part I
    refine_draws, refine_generations, refine_popsize, refine_duration_s = 2, 1, 4, 2.0
    check_sigmas_deg, check_draws, check_starts = [0.0, 8.0], 2, 2
    refine_seeds = refine_seeds[:2]
    # Part II
    cutoffs_hz = [3.0]
    rate_seeds, rate_batch = rate_seeds[:2], 2
    sensor_cutoffs_hz, monitor_cutoffs_hz = [3.0, 2.0], [4.0]
    gaits_to_run = filter_gaits = rate_gaits = ["walking-refined", "bounding"]
    filter_rate_gaits = ["bounding"]
    # Part III: every cell runs with one gait
    replay_gaits = replay_gaits[-1:]
    late_push_s = 5.0  # ends 4 s before the short free run does
    push_phases = 2
for name, value in (("push_phases", push_phases), ("rate_batch", rate_batch)):
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} = {value!r}; allowed: an integer >= 1")
# Part I's written walk is read from gaits_dir; a smoke run writes its refined walk beside
# its results
GAITS_OUT = RES / "gaits" if smoke else paths.resolve(gaits_dir)
seeds = [seed + i for i in range(n_seeds)]
LEGS = experiments.LEG_COLS
FS = experiments.FS_HZ
SEED_SETS = experiments.seed_sets(seeds, held_out_seeds)  # 0-4 every test, held-out no flip
t_start = time.perf_counter()


def experiment(gait, lowpass_hz=None, filters=None, **kw):
    """Parts I and II's experiment: ``gait`` learned with notebook 05's ``condition`` (taught
    the CPG, so a run of Part I is notebook 05's cache entry), with the target optionally
    band-limited at ``lowpass_hz`` or ``filters = (sensor cut-off, monitor cut-off)`` in Hz
    (section 11: the condition's preset with ``+lp<monitor>+s<sensor>``, the monitors'
    low-pass ``LoopConfig.monitor_filter_hz`` and the sensor path's ``SensorConfig.cutoff_hz``);
    ``kw`` are further :class:`GaitExperiment` fields."""
    cond = condition
    if filters is not None:
        sensor_hz, monitor_hz = filters
        cond = f"{experiments.parse_condition(condition).preset}+lp{monitor_hz:g}+s{sensor_hz:g}"
    return experiments.notebook_experiment(gait, cond, n_populations=n_populations,
                                           open_loop_s=open_loop_s, ramp_s=ramp_s,
                                           test_s=test_s, target_lowpass_hz=lowpass_hz, **kw)


def free_span(frame, learner):
    """One learner's free run after its transient (what the metrics measure)."""
    f = frame[frame["learner"] == learner]
    return f[f["time_s"] >= f["time_s"].iloc[0] + experiments.TRANSIENT_S]


print(f"smoke={smoke} seeds={seeds} held-out={held_out_seeds} check={check_seeds} "
      f"condition={condition} ramp={ramp_s} s cut-offs={cutoffs_hz} Hz")

# %% [markdown]
# # Part I · A walk with a margin (the former notebook 09)
#
# In notebook 05 the walk learned with `tuned+lp4 r120` keeps its gait in the free run on
# seeds 0-4, but it falls on 2 of 5 held-out seeds and after 4 of 5 pushes. The learned
# readout is the target plus an error of a few degrees, and the written walk
# (`data/gaits/walking.json`, notebook 02) has little room for that: played open loop for
# 20 s in notebook 02, it falls in 2 of 16 command-noise draws at 2° and in half of them at
# 4° (though from none of 8 perturbed starts without noise).
#
# Part I searches around the written walk for one with a margin (`command_noise.refine_gait`).
# CMA-ES starts at the written walk's parameters (σ0 = 0.05 in the normalised space, 16
# individuals, 20 generations). Each individual is played 8 times for 30 s: play d under
# smooth hip-command noise draw d (RMS 5°, 3 Hz low-pass, as in notebook 02) from perturbed
# start d (the `walk` task's own start randomisation). Its fitness is the forward displacement
# averaged over the 8 plays, where a play that falls loses 5 m, so no distance walked before a
# fall outweighs staying up. The frequency stays the written walk's (1.44 Hz). The paper's
# CMA-ES judges the distance alone, from one start.
#
# The refinement runs from three CMA-ES seeds. As in notebook 02, the walk that is kept is
# chosen by a closed-loop check on reservoir seeds 100-104, which the tests do not use. Then
# the written walk and the chosen refined walk are learned closed loop with notebook 05's
# `tuned+lp4 r120` (40 s open loop, a 120 s mixing ramp, monitor low-pass at 4 Hz) and tested
# as there: on seeds 0-4 the 30 s free run, a sideways push, a flip, the sensors cut; on
# held-out seeds 10-14 the free run and the push; with notebook 05's four readings of the pass
# (as stated, windowed NRMSE, windowed NRMSE with the planar displacement, windowed NRMSE with
# the path). The refinement's settings were the first tried (outside the notebooks, in one
# scratch run). No setting was tuned.

# %% [markdown]
# ## 1 · The refinement, from three search seeds
#
# Each search is cached on its settings and `command_noise.VERSION` (which holds the
# versions of what it runs); an interrupted one resumes from its checkpoint.

# %%
t_part = time.perf_counter()  # Part I's wall time
written_path = paths.resolve(gaits_dir) / "walking.json"
written = gaits.load_gait(written_path)
NOISE = command_noise.CommandNoise(sigma_deg=refine_sigma_deg, draws=refine_draws,
                                   seed=refine_noise_seed)
ROLLOUT = gaits.RolloutConfig(duration_s=refine_duration_s,
                              settle_s=min(2.0, refine_duration_s / 4))


def refine_settings(search_seed):
    return dict(starts_seed=refine_starts_seed, fall_penalty_m=refine_fall_penalty_m,
                generations=refine_generations, popsize=refine_popsize, sigma0=refine_sigma0,
                seed=search_seed, rollout=ROLLOUT)


def refine(search_seed):
    cfg = refine_settings(search_seed)
    t0 = time.perf_counter()
    res = cache.cached("gait_refine", {"gait": written.to_json(), "noise": NOISE, **cfg},
                       lambda: command_noise.refine_gait(written, NOISE, **cfg),
                       version=command_noise.VERSION)
    print(f"refinement seed {search_seed}: best {res.cma.best_fitness:.2f} (search "
          f"{res.wall_s:.0f} s, this call {time.perf_counter() - t0:.0f} s)")
    return res


def finite_or_none(d):
    """A score's values as JSON takes them (NaN, say the time of a fall that did not happen,
    as None)."""
    return {k: (bool(v) if isinstance(v, bool | np.bool_) else float(v) if np.isfinite(v) else None)
            for k, v in d.items()}


refinements = {s: refine(s) for s in refine_seeds}
# the written walk judged the same way (it is not one of the searches' samples)
with command_noise.margin_evaluator(written, NOISE, starts_seed=refine_starts_seed,
                                    fall_penalty_m=refine_fall_penalty_m, rollout=ROLLOUT) as ev:
    start_score = finite_or_none({k: v[0] for k, v in ev.evaluate([written.params]).items()})
scores = {"written": start_score,
          **{f"walking-refined-seed{s}": finite_or_none(r.best_evaluation)
             for s, r in refinements.items()}}
score_cols = ["fitness", "dx_m", "fell", "upright_min"]
pd.DataFrame({k: {c: v[c] for c in score_cols} for k, v in scores.items()}).T

# %%
fig, ax = plt.subplots(figsize=(6, 3.2), constrained_layout=True)
for s, r in refinements.items():
    line, = ax.plot(r.log["generation"], r.log["best_so_far"], ".-", label=f"seed {s}: best so far")
    ax.plot(r.log["generation"], r.log["mean"], ":", color=line.get_color(), label=f"seed {s}: mean")
ax.axhline(start_score["fitness"], color="k", ls="--", lw=0.8, label="written walk")
ax.set_xlabel("generation")
ax.set_ylabel(f"fitness (m; a fall costs {refine_fall_penalty_m:g} m)")
ax.set_title(f"refinement: {refine_draws} plays of {refine_duration_s:g} s, "
             f"{refine_sigma_deg:g}° noise, perturbed starts", fontsize=9)
ax.legend(fontsize=6, ncol=2)
plots.savefig(fig, FIG / "09_refinement.png")

# %% [markdown]
# ### Which refined walk: a closed-loop check on notebook 02's check seeds
#
# Each refined walk (and the written one, for reference) is learned with `tuned+lp4 r120`
# on reservoir seeds 100-104 (notebook 02's check seeds, not used below) and tested in the
# free run and after a push. The rule, fixed before the run: the refined walk with the most
# seeds that stay upright in both tests, then the most free runs that pass on the windowed
# NRMSE and the path, then the lowest median windowed NRMSE. It is written to
# `data/gaits/walking-refined.json`; every candidate is kept in
# `data/results/gait_candidates/`.

# %%
DISTURBANCES = experiments.NOTEBOOK_DISTURBANCES  # notebook 05's: a push and a flip, at 3 s


def upright(table):
    """Per seed: the torso never more than 60° from upright in that test."""
    return table.set_index("seed")["upright_min"] >= experiments.UPRIGHT_MIN


CAND_DIR = RES / "gait_candidates"
candidates = gaits.save_candidates(  # name -> (gait, path of its file)
    {f"walking-refined-seed{s}": r for s, r in refinements.items()}, CAND_DIR,
    search_kind="refine", refined_from=io.shown(written_path),
    command_noise=dataclasses.asdict(NOISE), starts_seed=refine_starts_seed,
    fall_penalty_m=refine_fall_penalty_m)

check_rows = []
for name, gait in [("written", "walking"), *[(n, str(p)) for n, (_, p) in candidates.items()]]:
    r = experiments.cached_train_and_test(
        experiment(gait, disturbances=DISTURBANCES[:1], sensors_cut_test=False), check_seeds,
        progress=False)
    m = r.metrics
    fr, pu = m[m["test"] == "free_run"], m[m["test"] == "push"]
    check_rows.append({
        "walk": name, "status": dict(r.status),
        "upright_both": int((upright(fr) & upright(pu)).sum()),
        "free_upright": int(upright(fr).sum()), "push_upright": int(upright(pu).sum()),
        "push_recovered_5_cycles": int(pu["recovered_5_cycles"].sum()),
        "passes_windowed_path": int(experiments.passes(fr, "nrmse_windowed", "path_distance_ratio").sum()),
        "passes_windowed_planar": int(experiments.passes(fr, "nrmse_windowed", "planar_distance_ratio").sum()),
        "median_nrmse_windowed": float(fr["nrmse_windowed"].median()),
        "nrmse_windowed": [round(float(v), 3) for v in fr["nrmse_windowed"]]})
check = pd.DataFrame(check_rows)
ranked = check[check["walk"] != "written"].sort_values(
    ["upright_both", "passes_windowed_path", "median_nrmse_windowed"],
    ascending=[False, False, True], kind="stable")
chosen = ranked["walk"].iloc[0]
chosen_row = next(row for row in check_rows if row["walk"] == chosen)
refined = dataclasses.replace(candidates[chosen][0], name="walking-refined", evaluation={
    **candidates[chosen][0].evaluation, "chosen_from": list(candidates), "closed_loop_check": {
        "condition": f"{condition} r{ramp_s:g}", "seeds": check_seeds,
        **{k: v for k, v in chosen_row.items() if k not in ("walk", "status")}}})
refined_path = gaits.save_gait(GAITS_OUT / "walking-refined.json", refined)
print(f"chosen: {chosen}; wrote {io.shown(refined_path)}")
check

# %%
params = pd.DataFrame({"written": dataclasses.asdict(written.params),
                       **{n: dataclasses.asdict(g.params) for n, (g, _) in candidates.items()}}
                      ).drop(["gait"])
params

# %% [markdown]
# ## 2 · Open loop, on draws and starts the refinement never saw
#
# Every walk played open loop for 30 s: from home under command-noise draws of another seed
# (16 per level), and without noise from perturbed starts of another seed.

# %%
walks = {"written": written, **{n: g for n, (g, _) in candidates.items()}}
frag = pd.DataFrame(command_noise.fragility([g.params for g in walks.values()], check_sigmas_deg,
                                            draws=check_draws, seed=check_noise_seed,
                                            rollout=ROLLOUT))
frag["walk"] = [list(walks)[i] for i in frag["gait_index"]]
starts = gaits.perturbed_starts(check_starts, check_starts_seed)
start_rows = []
for name, g in walks.items():
    sc = gaits.robustness(g.params, starts, rollout=ROLLOUT)
    start_rows.append({"walk": name, "starts": check_starts, "starts_fell": int(sc["fell"].sum()),
                       "forward_m_mean": float(sc["dx_m"].mean()),
                       "forward_m_min": float(sc["dx_m"].min())})
starts_table = pd.DataFrame(start_rows)
display_frag = frag.pivot(index="walk", columns="sigma_deg", values="fell_fraction")
display_frag.columns = [f"falls at {s:g}°" for s in display_frag.columns]
pd.concat([display_frag, frag.pivot(index="walk", columns="sigma_deg", values="forward_m")
           .add_prefix("forward m at ").rename(columns=lambda c: f"{c}°"),
           starts_table.set_index("walk")], axis=1)

# %%
fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), constrained_layout=True)
for name, f in frag.groupby("walk", sort=False):
    axes[0].plot(f["sigma_deg"], f["fell_fraction"], "o-",
                 label=f"{name} (chosen)" if name == chosen else name)
    axes[1].plot(f["sigma_deg"], f["forward_m"], "o-", label=name)
axes[0].set_ylabel("fraction of draws that fall")
axes[1].set_ylabel(f"forward displacement in {refine_duration_s:g} s (m)")
for ax in axes:
    ax.set_xlabel("command noise RMS (deg)")
axes[0].legend(fontsize=7)
plots.savefig(fig, FIG / "09_open_loop_margin.png")

# %% [markdown]
# ## 3 · Closed loop: the written walk and the chosen refined walk, `tuned+lp4 r120`
#
# The written walk's runs on seeds 0-4 are the very experiment of notebook 05 (same
# configuration, so the same cache entry in a full reproduce), and Part II's runs of both
# walks taught the CPG are these.

# %%
# in data/gaits the refined walk is a gait name like the others; a smoke run's is a path
GAIT_OF = {"written": "walking",
           "refined": str(refined_path) if smoke else refined_path.stem}
runs, rows = {}, []
for walk, gait in GAIT_OF.items():
    for set_name, (set_seeds, kw) in SEED_SETS.items():
        r = experiments.cached_train_and_test(experiment(gait, **kw), set_seeds)
        runs[walk, set_name] = r
        rows.append(r.metrics.assign(walk=walk, seed_set=set_name))
        print(f"{walk:8s} {set_name:9s} {r.status}  learning wall {r.timing['learning_wall_s']:.0f} s")
metrics_all = pd.concat(rows, ignore_index=True)

# notebook 05's readings of the pass, one column each (`experiments.PASS_READINGS`)
free = experiments.with_passes(metrics_all[metrics_all["test"] == "free_run"])
cols = ["walk", "seed_set", "seed", "status", "freq_err_rel", "nrmse", "nrmse_windowed",
        "phase_err_deg", "upright_min", "distance_ratio", "planar_distance_ratio",
        "path_distance_ratio", "heading_distance_ratio"] + [c for c, _, _ in experiments.PASS_READINGS]
free[cols]

# %%
# recovered_upright (`experiments.recovery_metrics`): back in its gait within 5 cycles and
# upright (pushed: never past 60° in the test; flipped, on its back by design: at the end)
dist = metrics_all[metrics_all["test"].isin(["push", "flip"])]
dist[["walk", "seed_set", "seed", "test", "status", "cycles_to_recover", "recovered_5_cycles",
      "upright_min", "upright_end", "recovered_upright"]]

# %%
cut = metrics_all[metrics_all["test"] == "sensors_cut"]
cut[["walk", "seed", "status", "diverged_after_s", "freq_err_rel", "phase_err_deg", "upright_min"]]

# %% [markdown]
# ### Counts: seeds meeting each criterion (of 5 in each set in a full run)
#
# "recovered": frequency and phase relations back within tolerance within 5 cycles (issue 5's
# criterion); "recovered upright": that, and the torso never more than 60° from upright in
# the test (after the flip, which puts it on its back: upright at the end of the test). The
# held-out seeds have no flip: their flip counts are empty.

# %%
counts = experiments.criterion_counts(metrics_all, ["walk", "seed_set"])
counts

# %% [markdown]
# ### Measured at commit c398dd9 (former notebook 09)
#
# **The refinement.** The three searches end at 8.6-9.5 m on their own score, none of their
# best walk's 8 plays falling; the written walk scores -3.3 there, every one of its 8 plays
# falling. The closed-loop check on seeds 100-104 chooses seed 2: it stays upright in the
# free run and after the push in 4 of 5 seeds and passes the free run on the windowed NRMSE
# and the path in 5 of 5 (refinement seed 1: 2 and 4; seed 3: 0 and 1; the written walk: 1
# and 3). All three refinements raise the hips' offsets, the front by 14-32° and the hind by
# 7-13°; the chosen one most in front (from 27° to 59°), with its amplitudes up by 7° (front)
# and 10° (hind). Duty factors change by at most 0.045 and phase offsets by at most 9°
# (table above).
#
# **Open loop**, on draws and starts none of the searches saw, the chosen walk falls in 0,
# 2 and 8 of 16 draws at 4°, 6° and 8° (the written walk: 7, 16 and 16) and, like the
# written walk, from none of 8 perturbed starts. From home it walks 9.7 m in 30 s without
# noise and 9.5 m under 4° (the written walk: 9.3 and 3.4 m). The score does not pin the
# heading: refinement seed 3's walk stays up from every perturbed start but gets only 0.1 m
# forward from one of them (10.1 m from home).
#
# **Closed loop, seeds 0-4** (the refined walk against the written one):
# - free run: frequency within 1.1 % (the written walk: 1.1 %), phases within 2.4° (3.2°),
#   upright in 5 of 5 (5), windowed NRMSE 0.24-0.31 (0.22-0.26) and a path of 93-98 % of
#   the CPG's (80-87 %), so it passes on the windowed NRMSE with the path in 5 of 5 (the
#   written walk: also 5 of 5). But it is displaced only 17-85 % of the CPG's displacement
#   (3 of 5 at 60 % or more; the written walk 65-81 %, 5 of 5): it walks the stride's
#   length and turns (the paths below);
# - pushed, it is back in its gait at once and upright in 3 of 5 seeds (the written walk: 1
#   of 5); in the other two it tilts past 60° and its gait takes 29 and 34 cycles to come
#   back. Flipped, it is back within 1.25 cycles and upright at the end in 5 of 5 (the
#   written walk: back at once in 5, upright at the end in 3);
# - as stated it passes in none (the written walk: none): one-lag NRMSE 0.52-0.99, forward
#   distance -85 % to 36 % of the CPG's, and along the heading of its first cycle -56 % to
#   58 %;
# - with the sensors cut, the readout diverges within 0.16-0.30 s in 4 of 5 seeds; the fifth
#   runs 18 % off in frequency and 22° off in phase (the written walk: 3 of 5 diverge
#   within 0.12-0.16 s, the other two run 39-85 % off in frequency).
#
# **Held-out seeds 10-14:** upright in 5 of 5 free runs (the written walk: 3 of 5), windowed
# NRMSE 0.21-0.24 and path 98-105 %, so it passes on the windowed NRMSE with the path in 5
# of 5 (the written walk: 3) and with the displacement in 4 of 5 (3). After the push its
# gait is back within half a cycle in 5 of 5, but the robot tilts past 60° in two of them:
# back and upright in 3 of 5 (the written walk: 4 of 5).
#
# So over the ten seeds the margin keeps every free run up (10 of 10, against 8 for the
# written walk) and passing on the windowed NRMSE with the path (10 against 8), and every
# flipped robot ends upright (5 against 3). After the push it is not clearly better (back
# and upright in 6 of 10 against 5), and as stated it passes in none, like the written walk:
# it turns more than the written walk does (its displacement 17-97 % of the CPG's against
# 23-84 %, while its path is 93-105 % against 25-87 %). These are counts of 5 and 10 seeds;
# a difference of one or two is within what another draw of seeds gives (10 of 10 against 8
# of 10: Fisher's exact test p = 0.47). What turns it, and a target that does not, are
# Part II.

# %%
fig, axes = plt.subplots(3, 3, figsize=(12, 9), constrained_layout=True)
panels = [("free_run", "nrmse_windowed", experiments.NRMSE_MAX, "windowed NRMSE"),
          ("free_run", "path_distance_ratio", experiments.DISTANCE_RATIO_MIN, "path ratio"),
          ("free_run", "planar_distance_ratio", experiments.DISTANCE_RATIO_MIN, "planar ratio"),
          ("free_run", "distance_ratio", experiments.DISTANCE_RATIO_MIN, "forward ratio"),
          ("free_run", "heading_distance_ratio", experiments.DISTANCE_RATIO_MIN,
           "along the start heading: ratio"),
          ("free_run", "upright_min", experiments.UPRIGHT_MIN, "free run: upright_min"),
          ("push", "upright_min", experiments.UPRIGHT_MIN, "push: upright_min"),
          ("push", "cycles_to_recover", experiments.RECOVERY_CYCLES_MAX,
           f"push: cycles to recover (later than {plots.NEVER_RECOVERED_CYCLES:g}: at the top)"),
          ("flip", "cycles_to_recover", experiments.RECOVERY_CYCLES_MAX,
           "flip: cycles to recover (no flip on held-out)")]
colors = {"written": "tab:gray", "refined": "tab:green"}
for k, (ax, (test, col, thr, title)) in enumerate(zip(axes.flat, panels, strict=True)):
    plots.per_seed_panel(ax, metrics_all[metrics_all["test"] == test], col, thr,
                         set_col="seed_set", sets=SEED_SETS, group_col="walk", colors=colors,
                         title=title, legend=k == 0)
plots.savefig(fig, FIG / "09_refined_closed_loop.png")

# %%
fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), constrained_layout=True)
for ax, walk in zip(axes, GAIT_OF, strict=True):
    for set_name in SEED_SETS:
        plots.torso_paths(ax, runs[walk, set_name].test, ls="--" if set_name == "held-out" else "-")
    ax.set_title(f"{walk} walk: torso in the free run (dashed: held-out seeds)", fontsize=9)
lims = np.array([[*ax.get_xlim(), *ax.get_ylim()] for ax in axes])  # one scale for both panels
lo, hi = lims.min(), lims.max()
for ax in axes:
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal", adjustable="box")
axes[0].set_ylabel("y (m)")
plots.savefig(fig, FIG / "09_refined_paths.png")

# %% [markdown]
# ### Part I: summary over seeds (mean, SD, count passing)

# %%
summary = metrics.summarise_over_seeds(metrics_all, metrics=list(experiments.CRITERIA),
                                       by=["walk", "seed_set", "test"],
                                       thresholds=experiments.CRITERIA)

robust_walk_out = {
    "smoke": smoke, "seeds": seeds, "held_out_seeds": held_out_seeds,
    "n_populations": n_populations, "condition": condition,
    "durations_s": {"open_loop": open_loop_s, "ramp": ramp_s, "test": test_s},
    "refinement": {"command_noise": dataclasses.asdict(NOISE), "seeds": refine_seeds,
                   **{k: v for k, v in refine_settings(None).items() if k not in ("rollout", "seed")},
                   "rollout": dataclasses.asdict(ROLLOUT),
                   "wall_s": {str(s): r.wall_s for s, r in refinements.items()},
                   "scores": scores},
    "choice": {"condition": f"{condition} r{ramp_s:g}", "seeds": check_seeds,
               "rule": ["upright_both", "passes_windowed_path", "-median_nrmse_windowed"],
               "candidates": check_rows, "chosen": chosen, "gait_file": io.shown(refined_path)},
    "parameters": {w: dataclasses.asdict(g.params) for w, g in walks.items()},
    "open_loop_check": {"noise_seed": check_noise_seed, "draws": check_draws,
                        "fragility": frag.drop(columns="gait_index").replace({np.nan: None})
                        .to_dict(orient="records"),
                        "starts_seed": check_starts_seed,
                        "perturbed_starts": starts_table.to_dict(orient="records")},
    "per_seed": metrics_all.replace({np.nan: None}).to_dict(orient="records"),
    "summary": summary.replace({np.nan: None}).to_dict(orient="records"),
    "pass_counts": [{"walk": w, "seed_set": s,
                     **{k: None if pd.isna(v) else int(v) for k, v in row.items()}}
                    for (w, s), row in counts.iterrows()],
    "wall_s": {f"{w} {s}": r.timing for (w, s), r in runs.items()},
    "total_wall_s": time.perf_counter() - t_part,
}
summary

# %% [markdown]
# # Part II · A target the readout can follow, and a steadier loop (the former notebook 10)
#
# Learned with `tuned+lp4 r120`, the refined walk keeps its frequency and its phase relations
# in the free run, but it walks in arcs: its forward distance fails the criterion, although
# the target CPG, played open loop, goes nearly straight. Part II measures why and changes
# what is taught, then the loop's filters:
#
# - **4. What the readout gets wrong**, harmonic by harmonic (`tigrillo_lib.studies.waveform`),
#   split into what the left and right leg of a pair share (*common*) and what differs
#   between them (*asymmetric*).
# - **5. Which part turns the robot**: each part put back on the target and played open loop.
# - **6. A band-limited target**: the gait's CPG output through a causal low-pass (3rd-order
#   Butterworth, `experiments.band_limited`, `GaitExperiment.target_lowpass_hz`), which a robot
#   could run online after its CPG; the cut-off chosen among 2, 3, 4 and 6 Hz on seeds 100-104.
# - **7. Notebook 05's tests** for the refined walk, the written walk and the bound, taught the
#   band-limited target, against the same runs taught the CPG (Part I's for the walks). A
#   band-limited run is judged against the target it was taught (the readout's NRMSE, and the
#   distance the band-limited target walks open loop), and also against the CPG (the columns
#   ending `_vs_cpg`).
# - **8. What the one-lag NRMSE asks of the frequency**: a perfect copy of each target run a
#   little off its frequency, scored as the free runs are.
# - **9. The pass rate over 20 more seeds** (200-219).
# - **10. What the one-lag NRMSE measures**: the free run's phase against its target, cycle by
#   cycle, and a copy perfect in waveform played with the readout's timing.
# - **11. A steadier loop**: the sensor path's and the monitors' low-pass cut-offs, chosen for
#   the bound on seeds 100-104, tested on all three gaits and over seeds 200-219.
#
# The paper teaches the CPG's output as it is. The idea came from the measurements of
# sections 4-5, made first outside the notebooks. Before the rule of section 6 was fixed,
# 3 Hz and 4 Hz were tried on the walk refined before (Part I has since refined another, from
# another written walk) with seeds 0-4, and 3 Hz also on the held-out seeds 10-14, the bound
# and the written walk. The levers the former notebook 10 measured that did not help are
# paragraphs of `FINDINGS.md`: a longer mixing ramp or a ramp to F = 0.99, a longer open-loop
# phase, for the bound a reservoir twice as large or with half the noise, and section 11's
# filters with the longer ramp.

# %% [markdown]
# ## 4 · What the readout gets wrong, harmonic by harmonic
#
# The refined walk taught the CPG (Part I's runs, seeds 0-4). For each seed, the free
# run's readout (folded on its own frequency) against the target (on its own). The table
# gives each harmonic's error magnitude in degrees, as RMS over the seeds, for the pair of
# front legs and the pair of hind legs. For scale, the target's own magnitudes are given too.

# %%
t_part = time.perf_counter()  # Part II's wall time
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
plots.savefig(fig, FIG / "09_harmonic_error.png")

# %% [markdown]
# ## 5 · Which part turns the robot: each part played open loop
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
turns = pd.DataFrame([{"seed": s, "played": v, **row} for (s, v), row in
                       zip(variants, play_50hz(list(variants.values())), strict=True)])
free_cl = base.metrics[base.metrics["test"] == "free_run"].set_index("seed")
for b, s in enumerate(base.seeds):
    f = free_span(base.test, b)
    turns.loc[len(turns)] = {
        "seed": s, "played": "closed loop (free run)",
        "forward_m": float(free_cl.loc[s, "distance_m"]),
        "planar_m": float(free_cl.loc[s, "planar_distance_m"]),
        "heading_change_deg": metrics.heading_change_deg(
            f[["torso_x_m", "torso_y_m"]].to_numpy(), experiments.cycle_samples(f_gait)),
        "fell": bool(free_cl.loc[s, "upright_min"] < experiments.UPRIGHT_MIN)}
turns_table = turns.pivot(index="played", columns="seed", values="heading_change_deg")
turns_table = turns_table.loc[list(dict.fromkeys(turns["played"]))]
turns_table.assign(median_abs=turns_table.abs().median(axis=1)).round(1)

# %%
fig, ax = plt.subplots(figsize=(8, 3.4), constrained_layout=True)
order = list(dict.fromkeys(turns["played"]))
for i, v in enumerate(order):
    h = turns[turns["played"] == v]["heading_change_deg"].abs().to_numpy()
    ax.plot(np.full(len(h), i) + np.linspace(-0.15, 0.15, len(h)), h, "o", ms=5)
ax.set_xticks(range(len(order)), [o.replace(" + ", "\n+ ").replace(" (", "\n(") for o in order],
              fontsize=7)
ax.set_ylabel("|heading change| over 28 s (deg)")
ax.set_title(f"{analysed_gait}: what turns the robot (one dot per seed)", fontsize=9)
plots.savefig(fig, FIG / "09_what_turns.png")

# %% [markdown]
# ## 6 · The cut-off: chosen on seeds 100-104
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
# ## 7 · Taught the band-limited target: notebook 05's tests
#
# Each gait taught the CPG (notebook 05's and Part I's runs) and the CPG low-passed at the chosen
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
# Measured at commit c398dd9 (former notebook 10): 5 cycles after the push both walks taught the 2 Hz target are back in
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
# ### Sections 4-7, measured at commit c398dd9 (former notebook 10)
#
# **The readout's error** (section 4, the refined walk taught the CPG, seeds 0-4). At the
# fundamental (1.44 Hz) the error is 8.0° (front) and 6.0° (hind), against the target's 60°
# and 47°. At the 2nd harmonic (2.9 Hz) it is 4.9° and 6.7° (target 11° and 16°), at the 3rd
# (4.3 Hz) 3.4° and 7.1° (target 3.7° and 9.0°). From the 4th (5.8 Hz) on, it is as large as
# the target's own magnitude or larger: those harmonics are missing from the readout. Nearly
# all of the error is common to the left and right legs. The asymmetric part is at most 1.2°
# in any harmonic (0.7-0.8° in the offset).
#
# **What turns the robot** (section 5, played open loop from home, heading change over 28 s).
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
# **The cut-off** (section 6, seeds 100-104, refined walk, free run):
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
# **Taught the CPG low-passed at 2 Hz** (section 7; CPG-taught in brackets):
# - **The refined walk** (Part I) passes as stated in 5 of 5 seeds (0) and 1 of 5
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
# as stated and recovers from every push and flip, which are the issue's criteria for a walk.
# On the held-out seeds it walks as straight, but it passes as stated in only 1 of 5, because
# the distance is counted along x and four robots face away from it when learning ends.
# Section 9 measures its pass rate over 20 more seeds. For the written walk the band-limited
# target gives the waveform but not a straight walk, so the harmonics are not all that turns
# it. The bound fails the one-lag NRMSE in every seed (section 8). The price of the band limit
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
plots.savefig(fig, FIG / "09_band_limited_closed_loop.png")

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
plots.savefig(fig, FIG / "09_band_limited_paths.png")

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
plots.savefig(fig, FIG / "09_readout_vs_target.png")

# %% [markdown]
# ## 8 · What the one-lag NRMSE asks of the frequency
#
# The criteria allow the readout's frequency to be 5 % off the target's, and ask for a
# phase-aligned NRMSE of at most 0.35. Measured with one lag over the whole free run (28 s
# after the transient, about 40 cycles), a readout a little off in frequency drifts in phase
# against its target, and the drift alone costs NRMSE. Here a perfect copy of each taught
# target, run at a relative frequency error `e` (time-stretched by 1 + e), is scored against
# the target over the free run's span, with one lag and with a lag per 3 cycles. The dots
# are the free runs of section 7 (seeds 0-4 and held-out), at their measured frequency error.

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
plots.savefig(fig, FIG / "09_drift.png")

# %% [markdown]
# Measured at commit c398dd9 (former notebook 10), a perfect waveform reaches the one-lag NRMSE of 0.35 at a frequency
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
# ## 9 · The pass rate over 20 more seeds
#
# The counts above are of 5 seeds, and each learning draws a seed's frequency error anew
# (`FINDINGS.md`: no seed ranks alike under different learnings). A count of 5 is then a
# draw from a pass rate. Here is section 7's
# learning of the refined walk, the written walk and the bound (`rate_gaits`), taught the
# 2 Hz target, free run only, on seeds not used above (`rate_seeds`, learned in batches of
# `rate_batch`). (The refined walk was added after section 7's runs of 2026-12-19, in which
# it passed in 5 of 5 seeds but 1 of 5 held-out seeds.) For each reading of the
# pass: the rate with its Wilson 95 % interval, and the chance that 5 seeds drawn at that
# rate give at least 4 passes, the issue's "4 of 5". Below it, how many seeds miss each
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
# **Measured at commit c398dd9 (former notebook 10).** Over seeds 200-219:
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
# So section 7's counts of 5 are draws. The refined walk's 5 of 5 and 1 of 5 (section 7)
# sit either side of a rate of about three quarters: taught the 2 Hz target it passes the
# issue's free-run criteria as stated in 23 of the 35 seeds learned in this notebook (2 of 5
# check seeds in section 6, 6 of 10 in section 7, 15 of 20 here). Of the 9 that fail in
# sections 7 and 9, 7 miss on the distance along x (they face away from x) and 4 on the
# one-lag NRMSE (2 miss both); none misses the frequency criterion. The written walk turns
# whatever the target, and for the bound the one-lag NRMSE stands in the way on every seed.

# %% [markdown]
# ## 10 · What the one-lag NRMSE measures: the free run's timing
#
# Section 8 asked what a steady frequency error costs. A free run's phase need not be steady.
# Here the readout's phase against its target is measured cycle by cycle over each free run
# of section 7 (28 s after the transient, 40 cycles; `waveform.phase_path`: the phase of the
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
plots.savefig(fig, FIG / "09_phase_paths.png")

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 10).** The one-lag NRMSE is, to within about 0.1, what the readout's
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
# ## 11 · A steadier loop: the sensors' and the monitors' low-pass, chosen on seeds 100-104
#
# Two low-pass filters sit in the loop. The sensor path filters the knee angles (3rd-order
# Butterworth, 3 Hz in SPEC §4, from the authors' code), and `condition` filters the monitor
# state before the readout (3rd order, 4 Hz; notebook 05's deviation). The taught target is
# low-passed at 2 Hz (section 6), so the loop need pass little above that. Here the bound,
# taught the 2 Hz target, is learned on check seeds 100-104 (free run only) with each pair of
# cut-offs below, and the pair is chosen by a rule fixed before these runs (`CHOICE_RULE`): the
# most seeds passing as stated, then the most passing as stated along the first cycle's
# heading, then the lowest median one-lag NRMSE. (The idea, and these candidates, came from
# runs on these check seeds outside the notebook: of the bound with 6 of the 9 pairs, with
# other sensor cut-offs, 1.5-6 Hz, with other sensor gains and RLS alphas, and of both walks
# with the sensors at 2 Hz.) Each candidate's row also gives section 10's timing measures, and
# the readout's cycle-to-cycle phase SD over the last 20 s of the open-loop phase, under the
# teacher (`teacher_jitter`). The chosen pair is then tested on all three gaits as in section
# 7 (seeds 0-4 and the held-out seeds), against section 7's runs, and for the refined walk and
# the bound over section 9's seeds. It is the learning Part III replays.

# %%
CHOICE_RULE = ["passes", "passes_heading", "-median_nrmse"]  # section 11's choice, fixed before its runs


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


def test_chosen(g, group_col, label, **exp_kw):
    """Gait ``g`` taught the chosen cut-off with ``exp_kw``, on each seed set as in section 7;
    ``({seed set: run}, metrics rows labelled group_col = label)``."""
    got, tables = {}, []
    for set_name, (set_seeds, kw) in SEED_SETS.items():
        r = experiments.cached_train_and_test(experiment(g, cutoff_hz, **exp_kw, **kw), set_seeds)
        got[set_name] = r
        tables.append(r.metrics.assign(gait=g, seed_set=set_name, **{group_col: label}))
        print(f"{g:10s} {label:12s} {set_name:10s} {r.status}  "
              f"learning wall {r.timing['learning_wall_s']:.0f} s")
    return got, tables


def beside_section7(tables, group_col, label, gaits_shown):
    """``tables`` after section 7's runs of ``gaits_shown`` taught the cut-off (labelled
    ``label`` in ``group_col``)."""
    base = metrics_all[(metrics_all["taught"] != "CPG") & metrics_all["gait"].isin(gaits_shown)]
    return pd.concat([base.drop(columns="taught").assign(**{group_col: label}), *tables],
                     ignore_index=True)


COMPARED = ["seed_set", "seed", "status", "freq_err_rel", "nrmse", "nrmse_windowed",
            "phase_err_deg", "upright_min", "distance_ratio", "heading_distance_ratio",
            "planar_distance_ratio"]  # the free-run columns section 11 shows


panels6 = [("free_run", "freq_err_rel", experiments.FREQ_TOL_REL / 10, "free run: frequency error "
            "(dotted: 0.5 %)"),
           ("free_run", "nrmse", experiments.NRMSE_MAX, "free run: NRMSE (one lag)"),
           ("free_run", "heading_distance_ratio", experiments.DISTANCE_RATIO_MIN,
            "free run: along start heading"),
           ("push", "cycles_to_recover", experiments.RECOVERY_CYCLES_MAX,
            f"push: cycles to recover (>{plots.NEVER_RECOVERED_CYCLES:g}: at the top)")]


def against_section7_figure(m, group_col, colors, path, gaits_shown):
    """Section 11's figure: per gait of ``gaits_shown`` (a row), the panels of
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


def free_errors(frame, learning):
    """The free runs of ``frame``: gait, learning, seed, |frequency error| and the readout's
    frequency against the target's (+ faster), in %."""
    fr = frame[frame["test"] == "free_run"]
    return pd.DataFrame({"gait": fr["gait"], "learning": learning, "seed": fr["seed"],
                         "freq_err_pct": 100 * fr["freq_err_rel"].abs(),
                         "faster_pct": 100 * (fr["freq_readout_hz"] / fr["freq_target_hz"] - 1)})


def faster_rows(free_by_gait, learning):
    """:func:`free_errors` of each gait's free runs (``{gait: rows with the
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


base_exp = experiment(filter_choice_gait, cutoff_hz, disturbances=(), sensors_cut_test=False)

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
            experiment(filter_choice_gait, cutoff_hz, disturbances=(), sensors_cut_test=False,
                       filters=(sensor_hz, monitor_hz)), check_seeds, progress=False)
        filter_rows.append(timed_check_row(filter_choice_gait, r,
                                           filters=filters_label(sensor_hz, monitor_hz),
                                           sensor_hz=sensor_hz, monitor_hz=monitor_hz))
filter_sweep = pd.DataFrame(filter_rows)
best = choose(filter_sweep)[filter_choice_gait]
chosen_filters = (float(best["sensor_hz"]), float(best["monitor_hz"]))
print(f"{filter_choice_gait}: chosen {best['filters']} (section 7: {filters_label(*base_filters)})")
filter_sweep.drop(columns=["gait", "status", "sensor_hz", "monitor_hz"]).set_index("filters").round(4)

# %% [markdown]
# The chosen pair on seeds 0-4 (free run, push, flip, sensors cut) and the held-out seeds
# (free run, push), for each gait, against section 7's runs (the same learning with the
# sensors at 3 Hz and the monitors at 4 Hz); and the free runs' timing as in section 10.

# %%
filter_tables, filter_runs = [], {}
if chosen_filters != base_filters:
    for g in filter_gaits:
        got, tables = test_chosen(g, "filters", filters_label(*chosen_filters), filters=chosen_filters)
        filter_runs.update({(g, k): r for k, r in got.items()})
        filter_tables += tables
base_filters_label = filters_label(*base_filters) + " (section 7)"
filter_metrics = beside_section7(filter_tables, "filters", base_filters_label, filter_gaits)
filter_counts = experiments.criterion_counts(filter_metrics, ["gait", "filters", "seed_set"])
filter_free = filter_metrics[filter_metrics["test"] == "free_run"]
filter_free[["gait", "filters", *COMPARED]].round(3)

# %%
filter_counts

# %%
# section 10's timing rows of section 7's runs taught the cut-off, then the chosen pair's
filter_timing = pd.concat(
    [timing[(timing["taught"] != "CPG") & timing["gait"].isin(filter_gaits)].drop(
        columns="taught").assign(filters=base_filters_label),
     tested_timing(filter_runs, "filters", lambda g: filters_label(*chosen_filters))],
    ignore_index=True)
timing_table(filter_timing, "filters")

# %%
against_section7_figure(
    filter_metrics, "filters",
    {g: {base_filters_label: "tab:blue",
         **({filters_label(*chosen_filters): "tab:red"} if chosen_filters != base_filters else {})}
     for g in filter_gaits}, FIG / "09_filters.png", gaits_shown=filter_gaits)

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 10).** On the check seeds every pair with a lower cut-off than section
# 4's lowers the bound's median cycle-to-cycle phase SD, from 13.4° to 6.9-9.4°, and its
# median windowed NRMSE, from 0.32 to 0.19-0.29. Not every one lowers the median one-lag
# NRMSE (0.81; sensors 3 Hz with monitors 3 Hz: 1.01, sensors 2.5 Hz with monitors 4 Hz:
# 0.90). The rule takes the sensors at 2 Hz with the monitors at 3 Hz. It passed as stated in 3 of 5 there (median
# one-lag NRMSE 0.34); two other pairs passed in 2 and section 7's pair in none.
#
# On the test seeds (section 7's runs in brackets; seeds 0-4 and held-out together):
# - **The bound's phase moves about 40 % less** (median 8.5° a cycle against 13.9°; seed by
#   seed 0.44-0.66 of section 7's): 6.7-9.1° a cycle (11.8-19.6°), a span of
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
# and the bound; section 9's rates (section 7's filters) beside them.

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
# **Measured at commit c398dd9 (former notebook 10).** Over seeds 200-219 with the sensors at 2 Hz and the monitors at
# 3 Hz:
# - **The bound passes as stated in 9 of 20**, a rate of 0.45 (95 % interval 0.26-0.66;
#   section 9, with section 7's filters: 0 of 20). Every one of the 11 misses is the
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
# 30 with section 7's filters. The lower cut-offs make the bound a gait that passes in about
# two seeds of five; the issue's 4 of 5 asks for more than that.

# %% [markdown]
# ### Where the bound's misses come from: its readout runs fast
#
# With these filters the bound holds its waveform over seeds 200-219 (every seed passes on
# the windowed NRMSE), and every miss is the one-lag NRMSE, which section 8 reads as the
# frequency. Below, for the 20 free runs of each gait there, the readout's frequency against
# the target's (`free_errors`, + faster), the seeds that pass as stated and those that miss
# apart.

# %%
label11 = filters_label(*chosen_filters) if chosen_filters != base_filters else base_filters_label
faster11 = faster_rows(filter_rate_free, f"11: {label11}") if filter_rate_free else None
faster_table(faster11).round(2) if faster11 is not None else None

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 10).** With these filters (and the 120 s ramp
# to F = 0.95), the bound runs faster than its target over seeds 200-219 by +0.45 % ± 0.52
# (mean ± SD; 15 of 20 faster). The 9 seeds that pass as stated lie within -0.26 % to
# +0.27 %; the 11 that miss all run faster, by 0.38-1.59 %. The refined walk has no such bias
# (-0.00 % ± 0.28). Section 11's learning (the sensors at 2 Hz, the monitors at 3 Hz, the
# 2 Hz target) is the one Part III replays from home. Section 11's filters with a 240 s ramp
# to F = 0.99, chosen on the check seeds, did not carry over (`FINDINGS.md`).
#
# ### Part II: summary over seeds (mean, SD, count passing)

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


faster_per_seed = (faster11 if faster11 is not None else pd.DataFrame(
    columns=["gait", "learning", "seed", "freq_err_pct", "faster_pct", "passes"]))
band_limited_out = {
    "smoke": smoke, "seeds": seeds, "held_out_seeds": held_out_seeds, "check_seeds": check_seeds,
    "n_populations": n_populations, "condition": f"{condition} r{ramp_s:g}",
    "durations_s": {"open_loop": open_loop_s, "ramp": ramp_s, "test": test_s},
    "filter": {"kind": "causal Butterworth low-pass", "order": experiments.TARGET_FILTER_ORDER},
    "harmonic_error": harm.to_dict(orient="records"),
    "replays": turns.to_dict(orient="records"),
    "cutoff_choice": {"rule": ["passes", "passes_windowed_planar", "-median_nrmse_windowed"],
                      "gait": analysed_gait, "candidates": io.records(sweep),
                      "chosen_hz": cutoff_hz},
    "after_push": {"cycles_after": experiments.RECOVERY_CYCLES_MAX,
                   "per_seed": io.records(push_state)},
    "drift": {"span_s": test_s - experiments.TRANSIENT_S,
              "perfect_waveform": drift.to_dict(orient="records"),
              "freq_err_rel_at_nrmse_max": [{"gait": g, "taught": t, "freq_err_rel": v}
                                            for (g, t), v in drift_limit.items()]},
    "timing": {"summary": timing_summary.reset_index().to_dict(orient="records"),
               "per_seed": timing.to_dict(orient="records")},
    "filters": {"rule": CHOICE_RULE, "gait": filter_choice_gait, "seeds": check_seeds,
                "section4": {"sensor_hz": base_filters[0], "monitor_hz": base_filters[1]},
                "candidates": io.records(filter_sweep),
                "chosen": {"sensor_hz": chosen_filters[0], "monitor_hz": chosen_filters[1]},
                "per_seed": (io.records(pd.concat(filter_tables, ignore_index=True))
                             if filter_tables else []),
                "pass_counts": count_records(filter_counts, ["gait", "filters", "seed_set"]),
                "timing": filter_timing.to_dict(orient="records"),
                "pass_rate": rate_record(filter_rate, filter_rate_free)},
    "filters_schedule": {  # the former notebook 10's section 12 keeps only its first table
        "faster": {"per_seed": io.records(faster_per_seed),
                   "summary": io.records(faster_table(faster_per_seed).reset_index())}},
    "pass_rate": {"seeds": rate_seeds, "rates": pass_rate.to_dict(orient="records"),
                  "misses": misses.reset_index().to_dict(orient="records"),
                  "per_seed": io.records(pd.concat(
                      [fr.assign(gait=g) for g, fr in rate_free.items()], ignore_index=True))},
    "per_seed": io.records(metrics_all),
    "summary": io.records(summary),
    "summary_vs_cpg": io.records(summary_vs_cpg),
    "pass_counts": count_records(counts, ["gait", "taught", "seed_set"]),
    "wall_s": {**{" ".join(k): r.timing for k, r in runs.items()},
               **{f"{g} {filters_label(*chosen_filters)} {s}": r.timing
                  for (g, s), r in filter_runs.items()}},
    "total_wall_s": time.perf_counter() - t_part,
}
summary

# %% [markdown]
# # Part III · The controllers replayed from home (the former notebook 12)
#
# In notebook 05 and Parts I-II a controller's tests go on from where its learning ended:
# after 160 s of walking under the mixing schedule the robot faces wherever its walk turned
# it, and the free run's distance along world x counts that heading. The refined walk learned
# as in section 11 misses as stated mostly on that distance: over seeds 200-219 it passes as
# stated in 15, and with the distance along the heading of its free run's first cycle in 18.
# Here:
#
# - **12. Where the robot faces when learning ends**, and when it turned: at the end of the
#   open-loop phase (F = 0: the readout does not act yet, the motors follow the noisy
#   teacher) and at the end of learning; and how the distance along x of the free run that
#   goes on from there follows that heading.
# - **13. The same controllers replayed from home**, as `experiments.run_controller` replays a
#   saved one (the public API of issue #5: a fresh reservoir of the seed the readout was
#   trained on, the body at home facing x, 4 s of the taught target with F = 0, then the
#   readout alone, F = 1, for 30 s). The tests of notebook 05 on seeds 0-4 (free run, push,
#   flip, sensors cut) and held-out seeds 10-14 (free run, push), measured as there and
#   against the same reference (the taught target played open loop from home). Section 13
#   also asks when and where a push topples a walk: replays pushed later and at another point
#   of the cycle, the target itself pushed open loop at 8 points of its cycle, and the
#   replays pushed at those same 8 points.
# - **14. The pass rate over seeds 200-219**, replayed, free run only.
# - **15. Issue #5's criteria on the replays.**
#
# The controllers are section 11's learning (`tuned`, 300 populations, sensors low-passed at
# 2 Hz, monitors at 3 Hz, the CPG low-passed at 2 Hz taught, 40 s open loop + 120 s ramp to
# F = 0.95) for the refined walk, the written walk and the bound, with the sensors on the knees
# (the paper) and, beside them, on the hips (`replay_condition + "+hip"`: each hip angle mapped
# per leg to the knee's mean and SD under the teacher, `experiments.hip_sensor_map`; a
# deviation measured in a former notebook 11, see `FINDINGS.md`).
#
# Not a choice made on these seeds: the idea came from a scratch replay of the refined walk
# with the knees on five of seeds 200-219 (200, 201, 202, 218, 219; four of them misses of
# the pass rates of Part II), which passed as stated in 4 of 5 replayed (1 of 5 going on from
# learning). No parameter was chosen on them: the replay is `run_controller` with its
# defaults.

# %%
t_part = time.perf_counter()  # Part III's wall time
JOINTS = {"knee": replay_condition, "hip": f"{replay_condition}+hip"}  # the sensors' condition names
RATE = f"seeds {rate_seeds[0]}-{rate_seeds[-1]}"
START_COLORS = {"going on": "tab:gray", "from home": "tab:green"}


def replay_experiment(g, joint, **kw):
    """Section 11's learning of gait ``g`` with the sensors on ``joint``."""
    return experiments.notebook_experiment(g, JOINTS[joint], n_populations=n_populations,
                                           open_loop_s=open_loop_s, ramp_s=ramp_s, test_s=test_s,
                                           target_lowpass_hz=target_lowpass_hz, **kw)


def frequency_hz(g):
    """Gait ``g``'s frequency (its gait file's)."""
    return gaits.load_gait(experiments.gait_file(g)).params.frequency_hz


def batches():
    """Every learning run: ``(gait, joint, seed set, experiment, seeds)``; the pass-rate seeds
    in batches of ``rate_batch``, free run only."""
    rate_kw = {"disturbances": (), "sensors_cut_test": False}
    for g in replay_gaits:
        for joint in JOINTS:
            for set_name, (set_seeds, kw) in SEED_SETS.items():
                yield g, joint, set_name, replay_experiment(g, joint, **kw), set_seeds
            for i in range(0, len(rate_seeds), rate_batch):
                yield g, joint, RATE, replay_experiment(g, joint, **rate_kw), rate_seeds[i: i + rate_batch]


RUNS = list(batches())

# %% [markdown]
# ## 12 · Where the robot faces when learning ends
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
g0, j0 = replay_gaits[0], "knee"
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
plots.savefig(fig, FIG / "09_heading.png")

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 12): the walks turn before their free run starts; the bound does not.** When learning ends the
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
# ## 13 · Replayed from home: the tests of notebook 05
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


#: The version of this notebook's replay rows (replay_rows and the others passed as ``rows``;
#: its name is the former notebook 12's, a cache key).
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
REPLAY_COMPARED = ["seed_set", "seed", "status", "passes", "freq_err_rel", "nrmse", "nrmse_windowed",
            "phase_err_deg", "upright_min", "distance_ratio", "heading_distance_ratio"]
free_home[["gait", "sensors", *REPLAY_COMPARED]].round(3)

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
    the target itself is pushed open loop below, and the replays in section 13's sweep)."""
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
    for g in replay_gaits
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
for g in replay_gaits:
    loop_cfg = replay_experiment(g, "knee", disturbances=()).loop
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
combos = [(g, j) for g in replay_gaits for j in JOINTS]
fig, axes = plt.subplots(len(combos), len(panels), figsize=(12, 2.4 * len(combos)),
                         constrained_layout=True, squeeze=False)
for row, (g, joint) in zip(axes, combos, strict=True):
    for ax, (col, thr, title) in zip(row, panels, strict=True):
        m = both[(both["gait"] == g) & (both["sensors"] == joint)]
        plots.per_seed_panel(ax, m, col, thr, set_col="seed_set", sets=SETS, group_col="start",
                             colors=START_COLORS, title=f"{g}, {joint}s: free run, {title}",
                             legend=ax is row[0])
    row[1].set_yscale("log")
plots.savefig(fig, FIG / "09_replay_tests.png")

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 12). Replayed from home, the refined walk
# passes as stated in 4 of 5 seeds 0-4 and 3 of 5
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
# point, over the 10 seeds: the gait back within 5 cycles (the issue's criterion), the robot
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
# A check: the first point is section 13's first push, at 3 s, each replay run again: the same
# outcomes seed by seed.

# %%
KEYS = ["gait", "sensors", "seed_set", "seed"]
first = around[around["point"] == 0].set_index(KEYS)
at_3s = pushes[pushes["pushed"] == "from home, at 3 s"].set_index(KEYS)
same = (first[["recovered_5_cycles", "recovered_upright"]]
        == at_3s.loc[first.index, ["recovered_5_cycles", "recovered_upright"]]).all(axis=1)
print(f"the first point's outcomes equal the push at 3 s in {int(same.sum())} of "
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
# where at least 4 in 5 of the seeds are back (the issue's criterion), and back and upright.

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
fig, axes = plt.subplots(1, len(replay_gaits), figsize=(4.2 * len(replay_gaits), 3.2),
                         constrained_layout=True, squeeze=False)
SENSOR_COLORS = {"knee": "tab:blue", "hip": "tab:orange"}
for ax, g in zip(axes[0], replay_gaits, strict=True):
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
plots.savefig(fig, FIG / "09_push_phase.png")

# %% [markdown]
# **Around the cycle, the replays' gait comes back where their target stays up, and most
# robots fall where it falls** (measured at commit c398dd9, former notebook 12). Over the 10 seeds per point (0-4 and 10-14; the first point
# repeats the push at 3 s above, with the same outcome in 60 of 60 replays):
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
# 0.21 in 7 (knees) and 6 (hips) of 10. The issue's criterion at a point (the gait back in at least 4 of 5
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
# ## 14 · The pass rate over seeds 200-219, replayed
#
# Per reading of the pass (`experiments.PASS_READINGS`): the rate, its 95 % Wilson interval
# and the chance of passing in at least 4 of 5 seeds at that rate, replayed from home and
# going on from learning (section 12's runs).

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
plots.savefig(fig, FIG / "09_replay_rate.png")

# %% [markdown]
# Which criterion each replayed miss fails (as stated; a NaN misses), over the 20 seeds.

# %%
rate_home = both[(both["seed_set"] == RATE) & (both["start"] == "from home")]
misses = pd.concat([(~experiments.criteria_met(fr)).sum().astype(int).rename((g, joint))
                    for (g, joint), fr in rate_home.groupby(["gait", "sensors"], sort=False)],
                   axis=1).T
misses

# %% [markdown]
# **Measured at commit c398dd9 (former notebook 12). Replayed from home, the refined walk
# passes as stated in 18 of 20 seeds with the knees and
# 18 of 20 with the hips** (rate 0.90, 95 % interval 0.70-0.97; the chance of 4 of 5 at that
# rate 0.92). Going on from learning: 15 and 11. With the knees both misses are the one-lag
# NRMSE; with the hips two robots fall. The bound with the hips passes in 20 of 20 either way;
# with the knees in 6 of 20 from home (9 going on), every miss the one-lag NRMSE. The written
# walk passes in 9 of 20 with the knees (4 going on) and 6 with the hips (2), still missing
# on the distance along x (8 and 13 of 20). Over all 30 seeds, from home: the refined walk 25
# with either sensor (going on 20 and 14), the bound 30 with the hips and 9 with the knees,
# the written walk 10 and 8.

# %% [markdown]
# ## 15 · Issue #5's criteria on the replays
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
# Against issue #5's criteria, replayed from home (measured at commit c398dd9, former
# notebook 12):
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
# ### In short (Part III)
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
# ### Part III: summary over seeds (mean, SD, count passing), replayed

# %%
summary = metrics.summarise_over_seeds(
    replayed, metrics=list(experiments.CRITERIA), by=["gait", "sensors", "seed_set", "test"],
    thresholds=experiments.CRITERIA)


replay_out = {
    "smoke": smoke, "seeds": seeds, "held_out_seeds": held_out_seeds, "rate_seeds": rate_seeds,
    "n_populations": n_populations, "conditions": JOINTS, "gaits": replay_gaits,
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
               "replay_pushes_s": {g: replay_pushes(g) for g in replay_gaits},
               "summary": io.records(push_summary.reset_index()),
               "phase": io.records(push_phase), "per_seed": io.records(pushes),
               "open_loop_target": io.records(open_loop_pushed),
               "around_the_cycle": {
                   "starts_s": {g: phase_push_starts(g) for g in replay_gaits},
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
    "total_wall_s": time.perf_counter() - t_part,
}
summary

# %% [markdown]
# ## Verdict
#
# Measured at commit c398dd9 (former notebooks 09, 10 and 12); seeds 0-4, held-out 10-14 and
# 200-219 unless said; "as stated": issue #5's free-run criteria as written.
#
# | claim | setup | result | deviation | figure |
# |---|---|---|---|---|
# | A refined walk has a margin open loop | CMA-ES around `walking.json` under 5° noise from perturbed starts, 3 searches, chosen on seeds 100-104; played 30 s on unseen draws | falls in 0, 2, 8 of 16 draws at 4°, 6°, 8° (written walk 7, 16, 16); from 0 of 8 starts | fitness under noise and from perturbed starts (the paper: distance from one start) | `09_open_loop_margin.png` |
# | ... and closed loop it stays up | `tuned+lp4 r120`, taught the CPG | free run upright in 10 of 10 (written 8), windowed NRMSE with the path 10 of 10 (8); as stated 0 of 10 (0): it turns | notebook 05's condition | `09_refined_closed_loop.png`, `09_refined_paths.png` |
# | The harmonics the readout loses turn the walk | the refined walk taught the CPG, seeds 0-4; each part of the error played open loop | error as large as the target from the 4th harmonic (5.8 Hz); the common part turns it by up to 96° (median 82°), the asymmetric by at most 17° | none | `09_harmonic_error.png`, `09_what_turns.png` |
# | Taught the CPG low-passed at 2 Hz, the refined walk passes as stated | cut-off chosen on seeds 100-104 | 5 of 5, 1 of 5, 15 of 20 (rate 0.75, 0.53-0.89); written walk 0, 0, 0 of 20; bound 0, 0, 0 of 20 | the taught target is band-limited (the paper: the CPG) | `09_band_limited_closed_loop.png`, `09_readout_vs_target.png` |
# | The one-lag NRMSE asks for the frequency within about 0.5 % | perfect copies of each target, time-stretched | 0.35 reached at 0.48-0.49 % (2 Hz targets), 0.41-0.46 % (CPGs) | none | `09_drift.png` |
# | The one-lag NRMSE measures the readout's timing | phase paths; the target played on them | the copy within -0.12 to +0.07 of the readout in 59 of 60 free runs; the bound's phase changes 13.9° a cycle (median) against the walks' 4.8-6.3° | none | `09_phase_paths.png` |
# | A loop filtered below 3 Hz steadies the bound | sensors 2 Hz, monitors 3 Hz, chosen on seeds 100-104 | bound's phase moves about 40 % less; as stated 1 of 5, 2 of 5, 9 of 20 (0, 0, 0); refined walk 2 of 5, 3 of 5, 15 of 20 | sensor low-pass 2 Hz (SPEC: 3 Hz), monitors low-passed | `09_filters.png` |
# | Going on, the distance along x measures the heading | the direction when learning ends | r = 0.90 over 180 free runs; the refined walk faces more than 45° off x in 6 of 30 (knees), the written walk in 26 of 30 already before the ramp | none | `09_heading.png` |
# | Replayed from home, the refined walk runs free as stated | `run_controller` (home, 4 s of the target, then alone), section 11's learning, knees | 4 of 5, 3 of 5, 18 of 20 (rate 0.90, 0.70-0.97; going on 15 of 20); flip 5 of 5 | none (the replay is issue #5's API) | `09_replay_tests.png`, `09_replay_rate.png` |
# | ... and the bound with the hips | the same, sensors on the hips | 5 of 5, 5 of 5, 20 of 20; gait back after every push and flip | sensors on the hips (the paper: knees) | `09_replay_rate.png` |
# | Where the push lands decides a walk's fall | replays pushed 20 N at 8 points of the target's cycle, 10 seeds each | refined walk, knees: gait back in 8 of 10 at 5 of 8 points, back and upright at 2; the target open loop falls where most replays fall | none | `09_push_phase.png` |
# | Cut sensors | DC held at 0, seeds 0-4 | no gait survives, replayed or going on | none | - |

# %%
# one key per part, each the former notebook's output (without its dead ends' entries)
io.write_json(RES / "09_free_run.json", {"robust_walk": robust_walk_out,
                                         "band_limited_target": band_limited_out,
                                         "replay_from_home": replay_out})
# the tidy table: one row per condition, seed and test of Part I's learned walks and Part
# III's replays from home (pandas: io.read_tidy("09_free_run"))
io.write_tidy(RES / "09_free_run.csv", replay_verdict.tidy({
    "Part I": (pd.DataFrame(robust_walk_out["per_seed"]), ["walk", "seed_set"]),
    "Part III, replayed from home": (replayed, ["gait", "sensors", "seed_set"])}))
print(f"total wall {time.perf_counter() - t_start:.0f} s")
