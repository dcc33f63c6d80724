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
# # 09 · A walk with a margin: the written walk refined for robustness (beyond the paper)
#
# In notebook 05 the walk learned with `tuned+lp4 r120` keeps its gait in the free run on
# seeds 0-4, but it falls on 2 of 5 held-out seeds and after 4 of 5 pushes. The learned
# readout is the target plus an error of a few degrees, and the written walk
# (`data/gaits/walking.json`, notebook 02) has little room for that: played open loop for
# 20 s in notebook 02, it falls in 2 of 16 command-noise draws at 2° and in half of them at
# 4° (though from none of 8 perturbed starts without noise).
#
# This notebook searches around the written walk for one with a margin
# (`command_noise.refine_gait`). CMA-ES starts at the written walk's parameters (σ0 = 0.05
# in the normalised space, 16 individuals, 20 generations). Each individual is played 8
# times for 30 s: play d under smooth hip-command noise draw d (RMS 5°, 3 Hz low-pass, as
# in notebook 02) from perturbed start d (the `walk` task's own start randomisation). Its
# fitness is the forward displacement averaged over the 8 plays, where a play that falls
# loses 5 m, so no distance walked before a fall outweighs staying up. The frequency stays
# the written walk's (1.44 Hz). The paper's CMA-ES judges the distance alone, from one start.
#
# The refinement runs from three CMA-ES seeds. As in notebook 02, the walk that is kept is
# chosen by a closed-loop check on reservoir seeds 100-104, which the tests below do not use.
# Then the written walk and the chosen refined walk are learned closed loop with notebook
# 05's `tuned+lp4 r120` (40 s open loop, a 120 s mixing ramp, monitor low-pass at 4 Hz) and
# tested the same way as there:
#
# - seeds 0-4: the 30 s free run, a sideways push, a flip, the sensors cut;
# - held-out seeds 10-14: the free run and the push.
#
# The criteria are notebook 05's, with its four readings of the pass (as stated, windowed
# NRMSE, windowed NRMSE with the planar displacement, windowed NRMSE with the path).
#
# The refinement's settings were the first tried (outside the notebooks, in one scratch
# run). No setting was tuned.

# %% tags=["parameters"]
smoke = False
seed = 0
n_seeds = 5
held_out_seeds = [10, 11, 12, 13, 14]
n_populations = 300
condition = "tuned+lp4"        # experiments.condition_loop, as notebook 05's fourth
open_loop_s = 40.0
ramp_s = 120.0                 # notebook 05's long_ramp_s for that condition
test_s = 30.0
refine_sigma_deg = 5.0         # command noise RMS of the refinement's plays
refine_draws = 8               # plays per individual (noise draw d from perturbed start d)
refine_noise_seed = 0
refine_starts_seed = 7
refine_fall_penalty_m = 5.0
refine_generations = 20
refine_popsize = 16
refine_sigma0 = 0.05
refine_seeds = [1, 2, 3]       # one refinement per CMA-ES seed; one is chosen closed loop
check_seeds = [100, 101, 102, 103, 104]  # reservoir seeds of the choice (notebook 02's)
refine_duration_s = 30.0
check_sigmas_deg = [0.0, 4.0, 6.0, 8.0]  # open-loop check on draws the refinement never saw
check_draws = 16
check_noise_seed = 1
check_starts = 8
check_starts_seed = 3
gaits_dir = "data/gaits"
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import dataclasses
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from tigrillo_lib import experiments, gaits, metrics, plots
from tigrillo_lib.infra import cache, io, paths
from tigrillo_lib.studies import command_noise

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
if smoke:
    n_seeds, n_populations, open_loop_s, ramp_s, test_s = 2, 30, 4.0, 8.0, 12.0
    held_out_seeds = held_out_seeds[:1]
    refine_draws, refine_generations, refine_popsize, refine_duration_s = 2, 1, 4, 2.0
    check_sigmas_deg, check_draws, check_starts = [0.0, 8.0], 2, 2
    refine_seeds, check_seeds = refine_seeds[:2], check_seeds[:1]
# the written walk is read from gaits_dir; a smoke run writes its refined walk beside its results
GAITS_OUT = RES / "gaits" if smoke else paths.resolve(gaits_dir)
seeds = [seed + i for i in range(n_seeds)]
t_start = time.perf_counter()


print(f"smoke={smoke} seeds={seeds} held-out={held_out_seeds} condition={condition} ramp={ramp_s} s")

# %% [markdown]
# ## 1 · The refinement, from three search seeds
#
# Each search is cached on its settings and `command_noise.VERSION` (which holds the
# versions of what it runs); an interrupted one resumes from its checkpoint.

# %%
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


def experiment(gait, **kw):
    return experiments.notebook_experiment(gait, condition, n_populations=n_populations,
                                           open_loop_s=open_loop_s, ramp_s=ramp_s,
                                           test_s=test_s, **kw)


def upright(table):
    """Per seed: the torso never more than 60° from upright in that test."""
    return table.set_index("seed")["upright_min"] >= experiments.UPRIGHT_MIN


CAND_DIR = RES / "gait_candidates"
candidates = {}  # name -> (gait, path of its file)
for s, r in refinements.items():
    name = f"walking-refined-seed{s}"
    g = gaits.gait_from_search(r, name=name)
    g = dataclasses.replace(g, evaluation={
        **g.evaluation, "search_kind": "refine", "refined_from": io.shown(written_path),
        "command_noise": dataclasses.asdict(NOISE), "starts_seed": refine_starts_seed,
        "fall_penalty_m": refine_fall_penalty_m})
    candidates[name] = (g, gaits.save_gait(CAND_DIR / f"{name}.json", g))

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
# configuration, so the same cache entry in a full reproduce).

# %%
# in data/gaits the refined walk is a gait name like the others; a smoke run's is a path
GAIT_OF = {"written": "walking",
           "refined": str(refined_path) if smoke else refined_path.stem}
SEED_SETS = experiments.seed_sets(seeds, held_out_seeds)  # 0-4 every test, held-out no flip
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
# ### What the committed run shows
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
# of 10: Fisher's exact test p = 0.47). (Notebook 10
# measured what turned the walk refined before, the harmonics above about 3 Hz that the
# readout loses, and teaches a target without them; it has not been rerun for this walk.)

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
plots.savefig(fig, FIG / "09_closed_loop.png")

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
plots.savefig(fig, FIG / "09_free_run_paths.png")

# %% [markdown]
# ## Summary over seeds (mean, SD, count passing)

# %%
summary = metrics.summarise_over_seeds(metrics_all, metrics=list(experiments.CRITERIA),
                                       by=["walk", "seed_set", "test"],
                                       thresholds=experiments.CRITERIA)

out = {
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
    "total_wall_s": time.perf_counter() - t_start,
}
io.write_json(RES / "09_robust_walk.json", out)
summary
