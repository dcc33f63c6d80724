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
# # 02 · The CPG and the CMA-ES gait search (paper §2.2, Table 1)
#
# The reservoir is taught to reproduce hip signals that *suit the body*. The paper finds them
# with CMA-ES over a parametrised CPG (Gay et al. 2013): four phase-coupled oscillators, one
# per hip, eqs. 1-3,
#
# $$\dot r = \gamma(\mu - r^2) r,\qquad \dot\phi_i = \omega + \sum_j w \sin(\phi_j - \phi_i - \psi_{ij}),
# \qquad \lambda_i = r\cos\phi_L(\phi_i, d_i) + o_i,$$
#
# with the duty-factor warp $\phi_L$ (eq. 2) making the stance part of each cycle last a
# fraction $d$. CMA-ES searches Table 1's nine parameters (amplitudes, duty factors, offsets
# front/hind, three phase offsets) for walking, and a subset with left and right legs in phase
# for bounding; the frequency stays at 1.44 Hz; the fitness is the distance travelled.
# This notebook illustrates the CPG, runs the searches on our MuJoCo Tigrillo over several
# seeds (for walking also a search judged under hip-command noise), chooses the walk by how
# well the closed loop learns it, and (with `full`) writes the found gaits to `data/gaits/walking.json` and
# `bounding.json`, the targets of every learning notebook. Every walking candidate is kept in
# `data/results/gait_candidates/` (a path to one of them is a valid
# `GaitExperiment(gait=...)`).
#
# **Choices and paper/code disagreements** (also in `tigrillo_lib/cpg.py`, `gaits.py`):
#
# - *Amplitude.* Eq. 1 settles at $r = \sqrt\mu$, so $\mu$ is a squared amplitude; Table 1's
#   "amplitude 20-140°" is taken as the settled amplitude $A$ and $\mu = A^2$ (the authors'
#   code searched $\mu \in [0, 2000]$, i.e. $A \le 44.7°$).
# - *Constants* (code): $\gamma = 0.1$, $w = 5$ for all pairs, explicit Euler at 1 ms for the
#   phases, start $r = 1$, $\phi_i = \pi d_i$ (every leg starts at its offset).
# - *Radius integrator* (ours): Euler on eq. 1 at 1 ms is unstable for $A \ge 100°$ (and
#   overshoots above 70.7°), inside Table 1's range; we step the radius with its exact flow
#   ($r^2$ is logistic). `CPGConfig(radius_step="euler")` is the ablation (small $A$ only).
# - *Phase offsets.* $\psi_{ij} = po_j - po_i$ (SPEC, the authors' target generator): leg
#   $i$ **leads** FL by $po_i$. Paper eq. 3 makes FR *lag* by $po_{FR}$
#   (`CPGConfig(phase_convention="lag")`). FL-FR is the same either way (walking ≈ 180°,
#   bounding 0°); for the hind legs the conventions mirror the footfall order. Measured lags
#   below use the metrics convention "b lags a", so a lead of 270° shows as a lag of 90°.
# - *Bounding space* (ours): $po_{FR} = 0$, $po_{HR} = po_{HL}$ (SPEC); Table 1's walking range
#   for $po_{HL}$ cannot hold a bound, so $po_{HL}$ ranges over the whole circle [0, 360°]
#   (normalised 0.5 = 180°, hind pair in anti-phase with the front pair); 7 free parameters.
# - *Degenerate start.* At the exact centre of either search box the code's start is an
#   (unstable) equilibrium of the coupling and the phases never separate; any other point
#   locks in < 1 s (uniform random parameters; 3000 draws). CMA-ES never samples it exactly.
# - *Controls.* Targets sampled at 50 Hz (one per 20 ms loop step) and held for 20 physics
#   steps: what the dm_control task and the learning loop do (a test checks that the batched
#   `mujoco.rollout` equals stepping `tigrillo_lib.body.load("walk")` bit for bit).
# - *Start.* Keyframe `home`, at rest; no task randomisation during the search.
# - *Fitness* (ours where the paper is silent): 20 s rollouts; the first 2 s are settling
#   (the body lands, the oscillators lock) and are excluded: the displacement is measured from
#   $t = 2$ s to the end. A rollout whose torso tilts beyond 60° (z axis on world z < 0.5)
#   has fallen and scores only the displacement until the fall.
# - *Fitness direction* (ours, a disagreement with the paper): the paper's "distance from the
#   origin" found gaits that walk **backwards** on our model (first search, seed 1: from
#   generation ~10 all 25 individuals moved towards −x; shown again below with a short search).
#   The gaits here maximise the **forward (+x) displacement** instead;
#   `RolloutConfig(fitness="distance")` is the paper's fitness.
# - *CMA-ES*: pycma ask/tell, 25 individuals, x0 = 0.5, σ0 = 0.2, bounds [0, 1], other
#   options default. Its normal draws come from a seeded `numpy.random.Generator` (pycma's
#   `randn` option), so pycma never reseeds the global `np.random`; checkpoints every
#   generation (`data/results/checkpoints/`) make an interrupted search resume exactly.
# - *Walking searched twice* (ours): the plain search above, and one in which every
#   individual is judged under smooth hip-command noise (RMS 4°, section 4's noise; the
#   fitness is the mean over 4 fixed draws, 40 generations). The plain search's walks fall
#   closed loop, because the learned readout's small error tips them over (section 4 and
#   notebook 05); the noise-aware search finds walks with more margin.
# - *Which gait is written* (ours): each seed's best individual is replayed from 8 perturbed
#   starts (the task's own episode initialisation).
#   - Bounding: the candidate with the highest mean forward speed among those that never fell
#     (else the highest mean) is written.
#   - Walking: every candidate (3 plain, 3 noise-aware) is learned closed loop, as notebook 05
#     does, on 20 reservoir seeds that notebooks 04-08 do not use (`check_seeds`, learned 5 at
#     a time); the candidate whose free runs pass most often is written, ties going to the
#     most criteria met (section 3).
# - *Budget*: 3 seeds x 2 gaits x `generations` (20) generations + a 10-generation search with
#   the paper's fitness, 25 x 20 s rollouts each (about 5 s a generation on 2 idle cores; a
#   full 60-generation search is timed by `python -m tigrillo_lib.bench gaits`); the three
#   noise-aware walking searches, 40 generations of 25 x 4 rollouts (about 11 min each); and
#   six closed-loop checks of 20 seeds, about 3.5 min each (67 min in all from empty caches,
#   measured December 2026).

# %% tags=["parameters"]
smoke = False          # small, fast run (CI)
# True (`nox -s reproduce -- --full`, about 67 min): the searches that wrote data/gaits, on
# 3 seeds, and the walk chosen on 20 closed-loop seeds, written to gaits_dir. False (about
# 15 min): one search of each kind per gait and a 5-seed check; the gaits found are written
# beside the results (data/results/02_default/), so notebooks 03-08 keep the full run's gaits
full = False
seed = 0
figures_dir = "figures"        # relative to the repo root
results_dir = "data/results"
gaits_dir = "data/gaits"       # the found gaits, with full (default run: results_dir/02_default)
generations = 20               # per search
n_search_seeds = None          # None: 3 with full, else 1
paper_fitness_generations = 10
n_starts = 8                   # perturbed starts for the robustness replay
noise_sigmas_deg = [0.0, 2.0, 4.0, 6.0, 8.0, 12.0]  # hip-command noise levels (section 4)
noise_draws = 16               # noise draws per gait and level
noise_seed = 1                 # their seed (the noise-aware searches use seed 0)
walk_noise_sigma_deg = 4.0     # the noise-aware walking searches (section 2)
walk_noise_draws = 4           # draws per individual
walk_noise_generations = None  # None: 40 with full, else 20
check_condition = "tuned+lp3"  # the closed-loop check that chooses the walk (section 3)
check_seeds = None             # None: 100-119 with full, else 100-104 (seeds 04-08 do not use)
check_batch = 5                # learned this many at a time

# %%
import dataclasses
import math
import time

import matplotlib.pyplot as plt
import mujoco
import numpy as np
import pandas as pd

from tigrillo_lib import cpg, experiments, gaits, metrics, plots, video
from tigrillo_lib.body import model_from_variant
from tigrillo_lib.cpg import CPGParams
from tigrillo_lib.infra import cache, io, notebook, paths
from tigrillo_lib.studies import command_noise

FIG, RES = notebook.setup(figures_dir, results_dir)
GAITS_OUT = paths.resolve(gaits_dir) if full and not smoke else RES / (
    "gaits" if smoke else "02_default/gaits")
# the gaits shown as clips: those notebooks 03-08 learn (a smoke run's own)
CLIP_GAITS = RES / "gaits" if smoke else paths.resolve(gaits_dir)
if n_search_seeds is None:
    n_search_seeds = 3 if full else 1
if walk_noise_generations is None:
    walk_noise_generations = 40 if full else 20
if check_seeds is None:
    check_seeds = list(range(100, 120 if full else 105))

if smoke:
    generations, paper_fitness_generations, n_search_seeds, n_starts = 2, 1, 3, 2
    noise_sigmas_deg, noise_draws = [0.0, 8.0], 2
    walk_noise_draws, walk_noise_generations, check_seeds, check_batch = 1, 2, check_seeds[:2], 2
    ROLLOUT = gaits.RolloutConfig(duration_s=2.0, settle_s=0.5)
    CHECK = experiments.GaitExperiment(loop=experiments.condition_loop(check_condition, n_populations=30),
                                       open_loop_s=4.0, ramp_s=4.0, test_s=12.0, disturbances=(),
                                       sensors_cut_test=False)
else:
    ROLLOUT = gaits.RolloutConfig()
    # notebook 05's protocol (40 s + 40 s learning, 30 s free run), the free run only
    CHECK = experiments.GaitExperiment(loop=experiments.condition_loop(check_condition),
                                       disturbances=(), sensors_cut_test=False)
SEEDS = [seed + 1 + k for k in range(n_search_seeds)]  # pycma needs positive seeds
GAIT_NAMES = ("walking", "bounding")
t_start = time.perf_counter()
print(f"smoke={smoke} seeds={SEEDS} generations={generations} rollout={ROLLOUT}")

# %% [markdown]
# ## 1 · The CPG
#
# Left: the duty-factor warp (eq. 2) maps the oscillator phase onto $\phi_L$, which passes
# $[0, \pi)$ (stance, shaded) during the fraction $d$ of the cycle; centre: the resulting hip
# signal over one cycle. Right: phase locking. Four oscillators started at random phases
# lock to the requested offsets within about a second ($w = 5$/s); the radius settles at $A$
# within tens of milliseconds.

# %%
phi = np.linspace(0, 2 * np.pi, 721)
fig, ax = plt.subplots(1, 4, figsize=(15, 3.2))
for d, col in zip((0.25, 0.5, 0.8), ("tab:purple", "tab:gray", "tab:orange"), strict=True):
    ax[0].plot(phi, cpg.warp_phase(phi, d), color=col, label=f"d = {d}")
    ax[0].axvspan(0, 2 * np.pi * d, color=col, alpha=0.08)
    ax[1].plot(phi / (2 * np.pi), np.cos(cpg.warp_phase(phi, d)), color=col)
ax[0].axhline(np.pi, color="k", lw=0.5)
ax[0].set(xlabel="oscillator phase φ mod 2π", ylabel="warped phase φ_L", title="duty-factor warp")
ax[0].legend()
ax[1].set(xlabel="cycle fraction", ylabel="cos φ_L", title="hip signal shape (stance first)")

demo = CPGParams.from_normalised([0.3, 0.4, 0.7, 0.6, 0.55, 0.45, 0.6, 0.4, 0.6])
arr = demo.leg_arrays()
phi0 = np.random.default_rng(seed).uniform(0, 2 * np.pi, (1, 4))
trace = cpg.integrate_arrays(arr["amplitude_deg"][None], arr["duty"][None], arr["offset_deg"][None],
                             arr["po_deg"][None], np.array([demo.omega_rad_per_s]), 3000,
                             phi0_rad=phi0)
rel = cpg.phase_differences_deg(trace.phi_rad[0])
for i, leg in enumerate(plots.LEGS[1:], start=1):
    ax[2].plot(trace.t_s, rel[:, i], color=plots.LEG_COLORS[leg], label=f"{leg} − FL")
    ax[2].axhline(arr["po_deg"][i], color=plots.LEG_COLORS[leg], ls=":", lw=1)
ax[2].set(xlabel="time (s)", ylabel="phase lead over FL (deg)", ylim=(0, 360),
          title="locking from a random start (dotted: po)")
ax[2].legend(fontsize=7)
for i, leg in enumerate(plots.LEGS):
    ax[3].plot(trace.t_s[:1500], trace.targets_deg[0, :1500, i], color=plots.LEG_COLORS[leg], label=leg)
ax[3].set(xlabel="time (s)", ylabel="hip target (deg)", title="CPG output, same start")
ax[3].legend(fontsize=7, ncol=2)
_ = plots.savefig(fig, FIG / "02_gait_search_cpg.png")
lock_err = np.abs((rel[-1] - arr["po_deg"] + 180) % 360 - 180).max()
print(f"max phase error after 3 s: {lock_err:.2e} deg; r(50 ms) / A = "
      f"{(trace.r[0, 50] / arr['amplitude_deg']).round(4)}")

# %% [markdown]
# ## 2 · The searches
#
# Each search is wrapped in `cache.cached`, keyed by its config and the version of `gaits`
# (`gaits.VERSION`, which holds the body's and the CPG's; not the reservoir's or the loop's),
# so a rerun is instant; an interrupted one resumes from its checkpoint. The noise-aware walking searches
# (`command_noise.search_noisy_gait`) follow the plain ones.

# %%
def run_search(cfg):
    t0 = time.perf_counter()
    res = cache.cached("gait_search", cfg, lambda: gaits.search_gait(cfg), version=gaits.VERSION)
    print(f"{cfg.gait:8s} seed {cfg.seed}: best {res.cma.best_fitness:6.2f} m  "
          f"(search {res.wall_s:6.1f} s, this call {time.perf_counter() - t0:6.1f} s)")
    return res


searches = {(g, s): run_search(gaits.SearchConfig(gait=g, seed=s, generations=generations,
                                                   rollout=ROLLOUT))
            for g in GAIT_NAMES for s in SEEDS}
paper_cfg = gaits.SearchConfig(gait="walking", seed=SEEDS[0], generations=paper_fitness_generations,
                               rollout=dataclasses.replace(ROLLOUT, fitness="distance"))
paper_search = run_search(paper_cfg)

WALK_NOISE = command_noise.CommandNoise(sigma_deg=walk_noise_sigma_deg, draws=walk_noise_draws, seed=0)


def run_noisy_search(cfg):
    t0 = time.perf_counter()
    res = cache.cached("noisy_gait_search", {"search": cfg, "noise": WALK_NOISE},
                       lambda: command_noise.search_noisy_gait(cfg, WALK_NOISE), version=command_noise.VERSION)
    print(f"walking seed {cfg.seed} under {WALK_NOISE.sigma_deg:g} deg noise: best "
          f"{res.cma.best_fitness:6.2f} m (mean of {WALK_NOISE.draws} draws; search "
          f"{res.wall_s:6.1f} s, this call {time.perf_counter() - t0:6.1f} s)")
    return res


noisy_searches = {s: run_noisy_search(gaits.SearchConfig(gait="walking", seed=s,
                                                         generations=walk_noise_generations,
                                                         rollout=ROLLOUT))
                  for s in SEEDS}
# every candidate search, keyed (gait, search, seed); "noise" = the noise-aware walking searches
all_searches = {**{(g, "plain", s): r for (g, s), r in searches.items()},
                **{("walking", "noise", s): r for s, r in noisy_searches.items()}}

# %%
fig, axes = plt.subplots(1, 3, figsize=(16, 3.6), sharey=True)
panels = [(f"{g}: forward displacement per generation", {s: searches[g, s] for s in SEEDS})
          for g in GAIT_NAMES]
panels.append((f"walking under {walk_noise_sigma_deg:g}° command noise "
               f"(mean of {walk_noise_draws} draws)", noisy_searches))
for ax, (title, runs_by_seed) in zip(axes, panels, strict=True):
    for k, (s, res) in enumerate(runs_by_seed.items()):
        log = res.log
        col = f"C{k}"
        ax.plot(log.generation, log.best, color=col, lw=1.5, label=f"seed {s}: best")
        ax.plot(log.generation, log["mean"], color=col, lw=1, ls="--", label=f"seed {s}: mean ± std")
        ax.fill_between(log.generation, log["mean"] - log["std"], log["mean"] + log["std"],
                        color=col, alpha=0.12)
    ax.set(title=title, xlabel="generation",
           ylabel=f"fitness (m in {ROLLOUT.duration_s - ROLLOUT.settle_s:g} s)")
    ax.legend(fontsize=7, ncol=2)
_ = plots.savefig(fig, FIG / "02_gait_search_fitness.png")

table = pd.DataFrame([{"gait": g, "search": kind, "seed": s, "best_m": r.cma.best_fitness,
                       "last_gen_mean_m": r.log["mean"].iloc[-1], "last_sigma": r.log.sigma.iloc[-1],
                       "search_wall_s": r.wall_s} for (g, kind, s), r in all_searches.items()])
table

# %% [markdown]
# **The paper's fitness on our model.** The distance from the origin does not care about the
# direction. Below, the final generation of the forward-fitness walking search (seed
# `SEEDS[0]`) against a short search with the paper's distance fitness, same seed: each dot is
# one individual's displacement after settling.

# %%
fig, ax = plt.subplots(figsize=(5, 4.2))
for res, label, col in ((searches["walking", SEEDS[0]], "forward fitness (ours)", "tab:green"),
                        (paper_search, "distance fitness (paper)", "tab:red")):
    ex = res.cma.extras[-1]
    ax.scatter(ex["dx_m"], ex["dy_m"], s=14, color=col, alpha=0.7, label=label)
ax.axvline(0, color="k", lw=0.5)
ax.axhline(0, color="k", lw=0.5)
ax.set(xlabel="Δx (m, forward)", ylabel="Δy (m, left)", title="last generation: where the robots went")
ax.legend(fontsize=8)
_ = plots.savefig(fig, FIG / "02_gait_search_direction.png")
paper_ex = paper_search.cma.extras[-1]
paper_backwards = float(np.mean(paper_ex["dx_m"] < 0))
print(f"paper fitness, last generation: {paper_backwards:.0%} of individuals moved backwards; "
      f"best individual dx = {paper_search.best_evaluation['dx_m']:.2f} m, "
      f"dy = {paper_search.best_evaluation['dy_m']:.2f} m")

# %% [markdown]
# ## 3 · The found gaits
#
# Each candidate (each search's best individual) is replayed from `n_starts` perturbed starts
# and once from home, all without noise. The bound written is the candidate with the best
# mean forward speed that never fell (see the choices above).

# %%
STARTS = gaits.perturbed_starts(n_starts, seed=seed + 1)
speed_s = ROLLOUT.duration_s - ROLLOUT.settle_s
rows, home_runs = [], {}  # home_runs: each candidate played from home, kept for section 3's plots
for (g, kind, s), res in all_searches.items():
    rb = gaits.robustness(res.best, STARTS, rollout=ROLLOUT)
    home_runs[g, kind, s] = gaits.play(res.best, rollout=ROLLOUT)
    rows.append({"gait": g, "search": kind, "seed": s, "search_fitness_m": res.cma.best_fitness,
                 "home_start_dx_m": home_runs[g, kind, s].score["dx_m"],
                 "starts_mean_speed_m_per_s": float(rb["dx_m"].mean() / speed_s),
                 "starts_min_speed_m_per_s": float(rb["dx_m"].min() / speed_s),
                 "starts_fell": int(rb["fell"].sum())})
candidates = pd.DataFrame(rows)
bound = candidates[candidates.gait == "bounding"]
ok = bound[bound.starts_fell == 0]
pick = (ok if len(ok) else bound).sort_values("starts_mean_speed_m_per_s").iloc[-1]
chosen = {"bounding": ("plain", int(pick.seed))}  # the walk: after the closed-loop check
candidates

# %% [markdown]
# **The walk: a closed-loop check.** A walk that the body carries open loop can still fall
# under the learned readout's error (section 4, notebook 05). So each walking candidate is
# learned closed loop here, as notebook 05 learns the written gaits: condition
# `check_condition`, 40 s open loop + 40 s ramp, then a 30 s free run, for the 20 reservoir
# seeds `check_seeds` (100-119, learned `check_batch` = 5 at a time). Notebooks 04-08 use
# seeds from 0; 09 and 10 check their own candidates on 100-104, the first five. Each free run is
# judged by #5's five criteria (`experiments.criteria_met`): frequency within 5 %, NRMSE at
# most 0.35, distance at least 60 % of the open-loop CPG's, phase relations within 30°,
# upright. NRMSE and distance are read as notebook 05 reads them beside the stated ones: the
# lag found per window of 3 cycles, and the planar displacement. The candidate with the most
# free runs that meet all five is written; ties go to the most criteria met, then the lowest
# median NRMSE. Twenty seeds, not five: on five the choice is a draw (a perturbation of
# 1e-10 in the bodies' state reorders the candidates; notebook 10, section 9, finds the same
# for pass counts). The table also gives what the first five seeds alone would have chosen.

# %%
# a default run's candidates beside its gaits: the full run's files stay those the studies read
CAND_DIR = RES / "gait_candidates" if full or smoke else RES / "02_default/gait_candidates"


def candidate_gait(g, kind, s, name):
    """The candidate as a gait file's contents; a noise-aware search records its noise."""
    gait = gaits.gait_from_search(all_searches[g, kind, s], name=name)
    extra = {"search_kind": kind}
    if kind == "noise":
        extra["command_noise"] = dataclasses.asdict(WALK_NOISE)
    return dataclasses.replace(gait, evaluation={**gait.evaluation, **extra})


# what experiments.criteria_met and the summary below read of a free run
FREE_RUN_COLS = ["freq_err_rel", "nrmse", "nrmse_windowed", "distance_ratio",
                 "planar_distance_ratio", "phase_err_deg", "upright_min"]
RULE = ["pass", "criteria_met", "nrmse_windowed_median"]  # the order the candidates are ranked in
first = check_seeds[:check_batch]  # what a check on the first batch alone would have said
check_rows, check_runs, met_per_seed, pass_per_seed = [], [], {}, {}
t0 = time.perf_counter()
for (g, kind, s) in all_searches:
    if g != "walking":
        continue
    name = f"walking-{kind}-seed{s}"
    path = gaits.save_gait(CAND_DIR / f"{name}.json", candidate_gait(g, kind, s, name))
    m = experiments.cached_metrics(dataclasses.replace(CHECK, gait=str(path)), check_seeds,
                                   batch=check_batch, progress=False)
    free = m[m.test == "free_run"] if len(m) else pd.DataFrame(columns=["seed", *FREE_RUN_COLS])
    # a seed whose learning diverged has no free run: a row of NaN, nothing met
    free = free.set_index("seed").reindex(check_seeds).rename_axis("seed").reset_index()
    met = experiments.criteria_met(free, nrmse="nrmse_windowed", distance="planar_distance_ratio")
    met_per_seed[kind, s] = met.sum(axis=1).set_axis(check_seeds)
    pass_per_seed[kind, s] = met.all(axis=1).set_axis(check_seeds)
    in_first = free.seed.isin(first).to_numpy()
    check_rows.append({"gait": g, "search": kind, "seed": s, "runs": len(check_seeds),
                       "pass": int(met.all(axis=1).sum()), "criteria_met": int(met.to_numpy().sum()),
                       **{f"{c}_ok": int(met[c].sum()) for c in met.columns},
                       "pass_stated": int(experiments.passes(free).sum()),
                       "nrmse_windowed_median": float(free.nrmse_windowed.median()),
                       "planar_ratio_median": float(free.planar_distance_ratio.median()),
                       "pass_first_batch": int(met[in_first].all(axis=1).sum()),
                       "criteria_met_first_batch": int(met[in_first].to_numpy().sum()),
                       "nrmse_windowed_median_first_batch": float(
                           free.nrmse_windowed[in_first].median())})
    check_runs.append(free.assign(search=kind, search_seed=s, gait="walking"))
walk_check = pd.DataFrame(check_rows)
check_runs = pd.concat(check_runs, ignore_index=True)


def rank(table, suffix=""):
    """The candidates in the rule's order, on the columns ``<key><suffix>``."""
    return table.sort_values([k + suffix for k in RULE], ascending=[False, False, True])


ranked = rank(walk_check)
best, runner_up = ranked.iloc[0], ranked.iloc[1]
chosen["walking"] = (best.search, int(best.seed))
first_best = rank(walk_check, "_first_batch").iloc[0]
print(f"{len(walk_check)} walking candidates x {len(check_seeds)} seeds, closed loop "
      f"({check_condition}), in {time.perf_counter() - t0:.0f} s; written: the "
      f"{best.search} search's seed {int(best.seed)} (on the first {len(first)} seeds alone: "
      f"the {first_best.search} search's seed {int(first_best.seed)})")
walk_check

# %% [markdown]
# **How clear the choice is.** The written walk against the runner-up by the rule, paired
# over the same check seeds. Passes, the rule's first key: the seeds in which only one of
# the two passes, and the two-sided sign test on them. Criteria met, its second key: the
# written walk's count per seed minus the runner-up's, its mean with a bootstrap 95 %
# interval (10 000 resamples of the seeds), and in how many seeds each is ahead. If the
# candidate with the next-most criteria met is another, the same against it.

# %%
def sign_test_p(k, n):
    """Two-sided exact sign test: ``k`` of ``n`` discordant seeds go one way."""
    tail = sum(math.comb(n, j) for j in range(max(k, n - k), n + 1)) / 2 ** n
    return min(1.0, 2 * tail) if n else 1.0


def margin(a, b, n_boot=10_000):
    """Candidate ``a`` against ``b`` (keys of met_per_seed), paired over the check seeds."""
    only_a = int((pass_per_seed[a] & ~pass_per_seed[b]).sum())
    only_b = int((pass_per_seed[b] & ~pass_per_seed[a]).sum())
    d = (met_per_seed[a] - met_per_seed[b]).to_numpy(float)
    boot = np.random.default_rng(seed).choice(d, (n_boot, d.size)).mean(axis=1)
    lo, hi = np.quantile(boot, [0.025, 0.975])
    return {"against": f"{b[0]} {b[1]}", "passes_only_written": only_a, "passes_only_other": only_b,
            "passes_sign_test_p": sign_test_p(only_a, only_a + only_b),
            "criteria_mean_diff": float(d.mean()), "criteria_ci95": [float(lo), float(hi)],
            "ahead": int((d > 0).sum()), "behind": int((d < 0).sum()), "level": int((d == 0).sum())}


def key(r):
    return r.search, int(r.seed)


# the next by criteria met; ties in the rule's order
most_met = ranked.sort_values("criteria_met", ascending=False, kind="stable")
most_met = most_met[most_met.apply(key, axis=1) != key(best)].iloc[0]
margins = [margin(key(best), key(runner_up))]
if key(most_met) != key(runner_up):
    margins.append(margin(key(best), key(most_met)))
pd.DataFrame(margins).round(2)

# %%
fig, axes = plt.subplots(1, 2, figsize=(12, 3.6))
labels = [f"{r.search} {r.seed}" for r in walk_check.itertuples()]
for i, r in enumerate(walk_check.itertuples()):
    d = check_runs[(check_runs.search == r.search) & (check_runs.search_seed == r.seed)]
    up = d.upright_min >= experiments.UPRIGHT_MIN
    jit = np.linspace(-0.15, 0.15, len(d))
    for ax, col in zip(axes, ("nrmse_windowed", "planar_distance_ratio"), strict=True):
        ax.scatter(i + jit[up.to_numpy()], d[col][up], color="tab:green", s=22)
        ax.scatter(i + jit[~up.to_numpy()], d[col][~up], color="tab:red", marker="x", s=26)
axes[0].scatter([], [], color="tab:green", s=22, label="upright")
axes[0].scatter([], [], color="tab:red", marker="x", s=26, label="fell (tilted past 60°)")
axes[0].axhline(experiments.NRMSE_MAX, color="k", lw=0.7, ls=":")
axes[1].axhline(experiments.DISTANCE_RATIO_MIN, color="k", lw=0.7, ls=":")
for ax, yl in zip(axes, ("free-run NRMSE (windowed lag)", "planar distance / open-loop CPG's"),
                  strict=True):
    ax.set_xticks(range(len(labels)), labels)
    ax.set(xlabel="walking candidate (search, seed)", ylabel=yl)
axes[0].set_title(f"closed-loop check ({check_condition}, seeds {check_seeds[0]}-{check_seeds[-1]})")
axes[1].set_title(f"written: {chosen['walking'][0]} search, seed {chosen['walking'][1]}")
axes[0].legend(fontsize=8)
_ = plots.savefig(fig, FIG / "02_gait_search_walk_check.png")

# %% [markdown]
# In the full run (commit e671306, which wrote data/gaits' walk and bound) no candidate passes
# as stated (one-lag NRMSE, distance along x) in any of the 120 free runs. Read with the windowed NRMSE and the planar distance, the noise-aware
# seed 3 walk passes in 5 of the 20 seeds, plain seed 3 in 2, the others in none: noise-aware
# seed 3 is written. It meets 66 of 100 criteria: frequency in 19 seeds, phase in 19, planar
# distance in 11, windowed NRMSE in 9, upright in 8 (it falls in 12 of 20 free runs).
# Noise-aware seed 1 meets 59 and stays upright in 15, but never passes: its planar distance
# reaches 60 % in 4 seeds and its windowed NRMSE 0.35 in 1. On the first five seeds alone the
# rule would have chosen noise-aware seed 3 too (1 pass, 17 of 25 criteria, against seed 1's
# 0 and 16). The margin below: the choice is not clear. Against plain seed 3, the runner-up,
# it passes in 4 seeds where plain 3 fails and fails in 1 where plain 3 passes (sign test
# p = 0.38), and meets 0.55 more criteria per seed (bootstrap 95 % from -0.3 to 1.4; ahead
# in 10 seeds, behind in 5). Against noise-aware seed 1: 5 passes to none (p = 0.06), 0.35
# more criteria (-0.25 to 0.95). The written walk is not the safest open loop either
# (section 4: under 4° of hip-command noise it falls in half of the draws). The closed loop
# starts from home, and its free run from where learning left the robot.

# %%
runs, summary = {}, {}
for g, (kind, s) in chosen.items():
    res = all_searches[g, kind, s]
    runs[g] = run = home_runs[g, kind, s]
    settle = int(ROLLOUT.settle_s * 1000)
    hips50 = run.hip_angles_deg[settle::20]
    targ50 = run.hip_targets_deg[settle::20]
    rel_meas = metrics.gait_phase_relations(hips50, fs=50.0)
    rel_targ = metrics.gait_phase_relations(targ50, fs=50.0)
    sc = run.score
    row = candidates[(candidates.gait == g) & (candidates.search == kind)
                     & (candidates.seed == s)].iloc[0]
    summary[g] = {
        "search": kind, "seed": s, "params": res.best.as_dict(),
        "forward_m": sc["dx_m"], "lateral_m": sc["dy_m"], "distance_m": sc["distance_m"],
        "speed_x_m_per_s": sc["dx_m"] / speed_s, "fell": bool(sc["fell"]),
        "upright_min": sc["upright_min"],
        "phase_lag_measured_deg": rel_meas, "phase_lag_targets_deg": rel_targ,
        "hip_frequency_hz": metrics.dominant_frequency_hz(hips50[:, 0], 50.0),
        "starts_mean_speed_m_per_s": float(row.starts_mean_speed_m_per_s),
        "starts_min_speed_m_per_s": float(row.starts_min_speed_m_per_s),
        "starts_fell": int(row.starts_fell), "n_starts": int(n_starts),
        "meets_speed_target": bool(sc["dx_m"] / speed_s >= 0.1 and not sc["fell"]),
    }
    gait = candidate_gait(g, kind, s, g)
    extra = {k: summary[g][k] for k in ("speed_x_m_per_s", "phase_lag_measured_deg",
                                        "starts_mean_speed_m_per_s", "starts_min_speed_m_per_s",
                                        "starts_fell", "n_starts")}
    if g == "walking":
        extra["closed_loop_check"] = {"condition": check_condition, "seeds": list(check_seeds),
                                      **{k: int(best[k]) for k in ("pass", "criteria_met", "runs")}}
    gait = dataclasses.replace(gait, evaluation={**gait.evaluation, **extra})
    path = gaits.save_gait(GAITS_OUT / f"{g}.json", gait)
    print(f"{g}: {kind} search seed {s}, {sc['dx_m']:.2f} m forward, {sc['dy_m']:+.2f} m lateral "
          f"in {speed_s:g} s ({sc['dx_m'] / speed_s:.3f} m/s), fell={bool(sc['fell'])}, "
          f"upright_min={sc['upright_min']:.2f}; "
          f"measured lags {({k: round(v) for k, v in rel_meas.items()})} -> {path}")
pd.DataFrame(summary).T[["search", "seed", "forward_m", "lateral_m", "speed_x_m_per_s", "fell",
                         "upright_min", "starts_mean_speed_m_per_s", "starts_fell"]]

# %% [markdown]
# The four hip signals of each gait over 2 s (targets solid at 50 Hz, measured joint angles
# dashed) after the settling period.

# %%
fig, axes = plt.subplots(1, 2, figsize=(13, 3.4), sharey=True)
for ax, g in zip(axes, GAIT_NAMES, strict=True):
    run = runs[g]
    i0 = int(ROLLOUT.settle_s * 1000)
    sl = slice(i0, min(i0 + 2000, len(run.t_s)))
    for i, leg in enumerate(plots.LEGS):
        col = plots.LEG_COLORS[leg]
        ax.plot(run.t_s[sl], run.hip_targets_deg[sl, i], color=col, lw=1.4, label=leg)
        ax.plot(run.t_s[sl], run.hip_angles_deg[sl, i], color=col, lw=0.9, ls="--")
    lag = summary[g]["phase_lag_measured_deg"]["FL-FR"]
    ax.set(title=f"{g} ({chosen[g][0]} search, seed {chosen[g][1]}): FL-FR lag {lag:.0f}°",
           xlabel="time (s)",
           ylabel="hip angle (deg, + = foot forward)")
    ax.legend(fontsize=7, ncol=4)
_ = plots.savefig(fig, FIG / "02_gait_search_hips.png")

# %% [markdown]
# A filmstrip of each gait (camera `side`, tracking the robot), one frame every 0.2 s, and the
# distance each gait travels.

# %%
n_frames = 6
model = model_from_variant()
data = mujoco.MjData(model)
renderer = mujoco.Renderer(model, height=200, width=260)
fig, axes = plt.subplots(2, n_frames, figsize=(2.2 * n_frames, 3.8))
for row, g in enumerate(GAIT_NAMES):
    run = runs[g]
    i0 = min(int(ROLLOUT.settle_s * 1000) + 1000, len(run.t_s) - 1 - 200 * (n_frames - 1))
    for k in range(n_frames):
        i = i0 + 200 * k
        data.qpos[:] = run.qpos[i]
        mujoco.mj_forward(model, data)
        renderer.update_scene(data, camera="side")
        axes[row, k].imshow(renderer.render())
        axes[row, k].set_axis_off()
        axes[row, k].set_title(f"{g} t={run.t_s[i]:.1f} s", fontsize=7)
renderer.close()
_ = plots.savefig(fig, FIG / "02_gait_search_filmstrip.png")

fig, ax = plt.subplots(1, 2, figsize=(11, 3.4))
for g, col in zip(GAIT_NAMES, ("tab:green", "tab:purple"), strict=True):
    run = runs[g]
    ax[0].plot(run.t_s, run.torso_xyz_m[:, 0] - run.torso_xyz_m[0, 0], color=col, label=g)
    ax[1].plot(run.torso_xyz_m[:, 0], run.torso_xyz_m[:, 1], color=col, label=g)
ax[0].axvline(ROLLOUT.settle_s, color="k", lw=0.5, ls=":")
ax[0].set(xlabel="time (s)", ylabel="torso x (m)", title="forward displacement (open loop)")
ax[1].set(xlabel="x (m)", ylabel="y (m)", title="torso path", aspect="equal")
ax[0].legend()
_ = plots.savefig(fig, FIG / "02_gait_search_distance.png")

# %% [markdown]
# Clips of the two written gaits, played open loop from home exactly as the search scored
# them (the CPG's targets held for each 20 ms loop step), camera `side` tracking the robot:
# `figures/video_walk_open_loop.gif` and `figures/video_bound_open_loop.gif`
# (`tigrillo_lib.video.gait_clip`; the command line
# `python -m tigrillo_lib.video --gait walking -o walk.gif --seconds 6 --fps 12` makes the
# same clip, as MP4 too).

# %%
CLIP = ({"seconds": 1.0, "fps": 5, "width": 64, "height": 48} if smoke else
        {"seconds": 6.0, "fps": 12, "width": 320, "height": 240})
for g, short in zip(GAIT_NAMES, ("walk", "bound"), strict=True):
    clip_path = video.gait_clip(CLIP_GAITS / f"{g}.json", FIG / f"video_{short}_open_loop.gif",
                                **CLIP)
    print(f"{g}: {io.shown(clip_path)} ({clip_path.stat().st_size / 1e3:.0f} kB)")

# %% [markdown]
# ## 4 · How much controller error each gait tolerates
#
# A learned controller plays its target with an error: in the closed loop of notebook 05 the
# readout differs from the target by a few degrees that change over a few loop steps. A gait
# that falls under such an error cannot be learned, however well the readout fits. Here every
# candidate (each seed's best, both gaits) is played open loop with noise added to its hip
# targets (`tigrillo_lib.studies.command_noise`): Gaussian, RMS $\sigma$, a one-pole low-pass at 3 Hz
# on the 50 Hz loop steps, independent per leg, `noise_draws` fixed draws per level (the same
# draws for every gait, from seed `noise_seed`; the noise-aware searches were judged on draws
# from seed 0, so for them these draws are held out). A draw *falls* when the torso tilts past
# 60° at any time, as in the search. This is a measurement beside the paper (whose fitness is
# the distance alone).

# %%
NOISE_ROLLOUT = ROLLOUT
cand_params = {k: r.best for k, r in all_searches.items()}
# an ordered list: the cached rows name each gait by its position (gait_index)
frag_cfg = {"params": [[" ".join(map(str, k)), p.as_dict()] for k, p in cand_params.items()],
            "sigmas_deg": list(noise_sigmas_deg), "draws": noise_draws, "seed": noise_seed,
            "cutoff_hz": 3.0, "rollout": dataclasses.asdict(NOISE_ROLLOUT)}
t0 = time.perf_counter()
frag_rows = cache.cached("gait_fragility", frag_cfg, lambda: command_noise.fragility(
    list(cand_params.values()), noise_sigmas_deg, draws=noise_draws, seed=noise_seed, cutoff_hz=3.0,
    rollout=NOISE_ROLLOUT), version=command_noise.VERSION)
keys = list(cand_params)
fragility = pd.DataFrame([{"gait": keys[r["gait_index"]][0], "search": keys[r["gait_index"]][1],
                           "seed": keys[r["gait_index"]][2],
                           "chosen": chosen[keys[r["gait_index"]][0]] == keys[r["gait_index"]][1:],
                           **{k: v for k, v in r.items() if k != "gait_index"}} for r in frag_rows])
print(f"{len(cand_params)} gaits x {len(noise_sigmas_deg)} levels x {noise_draws} draws "
      f"in {time.perf_counter() - t0:.1f} s")
fragility.pivot_table(index=["gait", "search", "seed", "chosen"], columns="sigma_deg",
                      values="fell_fraction").round(2)

# %%
fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
for (g, kind, s) in cand_params:
    d = fragility[(fragility.gait == g) & (fragility.search == kind) & (fragility.seed == s)]
    k = SEEDS.index(s)
    col = plt.get_cmap("Greens" if g == "walking" else "Purples")(0.45 + 0.5 * k / max(1, len(SEEDS) - 1))
    style = dict(color=col, lw=2.6 if d.chosen.iloc[0] else 1.0, ls="--" if kind == "noise" else "-",
                 marker="o", label=f"{g} {kind} {s}" + (" (written)" if d.chosen.iloc[0] else ""))
    axes[0].plot(d.sigma_deg, d.fell_fraction, **style)
    axes[1].plot(d.sigma_deg, d.forward_m, **style)
axes[0].set(xlabel="hip-command noise RMS (deg)", ylabel="fraction of draws that fall",
            title="falls under command noise", ylim=(-0.03, 1.03))
axes[1].set(xlabel="hip-command noise RMS (deg)",
            ylabel=f"forward distance to the fall (m in {speed_s:g} s)",
            title="distance under command noise")
axes[1].legend(fontsize=7, ncol=2)
_ = plots.savefig(fig, FIG / "02_gait_search_command_noise.png")


def noise_tolerated_deg(d):
    """The largest level below the first one at which any draw falls."""
    first_fall = d[d.fell_fraction > 0].sigma_deg.min()  # NaN: none falls
    ok = d.sigma_deg if np.isnan(first_fall) else d.sigma_deg[d.sigma_deg < first_fall]
    return float(ok.max()) if len(ok) else float("nan")


tolerance = {f"{g} {kind} seed {s}": noise_tolerated_deg(
    fragility[(fragility.gait == g) & (fragility.search == kind) & (fragility.seed == s)])
    for (g, kind, s) in cand_params}
print("largest noise level with no fall in any draw (deg):", tolerance)

# %% [markdown]
# Read with section 3 and notebook 05. The plain search's walks fall under a smaller
# hip-command error than the bounds do, and closed loop they fall while their readouts keep
# the target's frequency and phase relations. The noise-aware searches give walks that stay
# upright closed loop more often. But this open-loop test ranks the walks only roughly: in
# the full run noise-aware seed 1 falls in a quarter of the draws at 4°, yet stays
# upright closed loop in 15 of 20 check seeds, while noise-aware seed 2, which falls in none
# of them at 4°, stays upright in 8 of 20, and the written walk (seed 3), which falls in half,
# in 8 too. Hence the closed-loop check.

# %%
metrics_out = {
    "smoke": smoke, "seeds": SEEDS, "generations": generations,
    "rollout": dataclasses.asdict(ROLLOUT),
    "searches": table.to_dict(orient="records"),
    "paper_fitness": {"seed": paper_cfg.seed, "generations": paper_fitness_generations,
                      "best_m": paper_search.cma.best_fitness,
                      "best_dx_m": paper_search.best_evaluation["dx_m"],
                      "best_dy_m": paper_search.best_evaluation["dy_m"],
                      "last_generation_backwards_fraction": paper_backwards},
    "candidates": candidates.to_dict(orient="records"),
    "noise_aware_walking": {"sigma_deg": walk_noise_sigma_deg, "draws": walk_noise_draws,
                            "cutoff_hz": WALK_NOISE.cutoff_hz, "noise_seed": WALK_NOISE.seed,
                            "generations": walk_noise_generations},
    "walk_check": {"condition": check_condition, "seeds": list(check_seeds), "batch": check_batch,
                   "rule": RULE, "written": f"{best.search} {int(best.seed)}",
                   "written_on_first_batch": f"{first_best.search} {int(first_best.seed)}",
                   "margin": margins,
                   "open_loop_s": CHECK.open_loop_s, "ramp_s": CHECK.ramp_s, "test_s": CHECK.test_s,
                   "reading": {"nrmse": "nrmse_windowed", "distance": "planar_distance_ratio"},
                   "candidates": walk_check.replace({np.nan: None}).to_dict(orient="records"),
                   "runs": check_runs.drop(columns=["gait"]).replace({np.nan: None})
                            .to_dict(orient="records")},
    "command_noise": {"sigmas_deg": list(noise_sigmas_deg), "draws": noise_draws,
                      "cutoff_hz": 3.0, "seed": noise_seed,
                      "fragility": fragility.to_dict(orient="records"),
                      "no_fall_up_to_deg": {k: (None if np.isnan(v) else v)
                                            for k, v in tolerance.items()}},
    "gaits": summary,
    "cpg_lock_error_deg_after_3s": float(lock_err),
    "notebook_wall_s": time.perf_counter() - t_start,
}
# the paper's claim of this section, as SUMMARY.md's claims table shows it
metrics_out["verdict"] = [{
    "claim": "§2.2 CMA-ES over the CPG's parameters finds a walk and a bound that suit the body",
    "paper_setup": f"fitness the distance from the origin: {paper_backwards:.0%} of the last "
                   f"generation moved backwards (best dx {paper_search.best_evaluation['dx_m']:+.2f} m)",
    "best_setup": "; ".join(
        f"{g}: {summary[g]['speed_x_m_per_s']:.2f} m/s forward, "
        f"{'fell' if summary[g]['fell'] else 'upright'} from home, fell from "
        f"{summary[g]['starts_fell']}/{summary[g]['n_starts']} perturbed starts"
        for g in GAIT_NAMES if g in summary),
    "deviation": "fitness the forward (+x) displacement; the walk chosen by a closed-loop check"
                 + ("" if full or smoke else " (this run's own search: the gaits notebooks 03-08 "
                    "learn are the full run's)"),
    "figure": "figures/02_gait_search_fitness.png"}]
io.write_json(RES / "02_gait_search.json", metrics_out)
# the tidy table: one row per condition, seed and test: each search (the condition: gait and
# fitness; the seed: the search's) as searched and under command noise, and each walk's
# closed-loop check (the condition: the walk and the learning; the seed: the check's);
# pandas: io.read_tidy("02_gait_search")
io.write_tidy(RES / "02_gait_search.csv", pd.concat([
    candidates.assign(condition=candidates["gait"] + " " + candidates["search"], test="search"),
    fragility.assign(condition=fragility["gait"] + " " + fragility["search"],
                     test=[f"command noise {x:g} deg" for x in fragility["sigma_deg"]]),
    check_runs.assign(condition="walking " + check_runs["search"] + " "
                      + check_runs["search_seed"].astype(str) + ", learned " + check_condition)],
    ignore_index=True))
print(f"notebook wall time {metrics_out['notebook_wall_s']:.0f} s")
