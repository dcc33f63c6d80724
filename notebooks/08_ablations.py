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
# # 08 · Ablations: reservoir size, RLS alpha, delays, noise, sensors cut, training cost
#
# Beyond the paper (which reports one configuration, 300 populations x 40 neurons, alpha 50):
# how the closed-loop quality of a single learned gait depends on the choices SPEC §3-4 fixes,
# and what learning costs as the reservoir grows.
#
# **One point** (`tigrillo_lib.ablations.run_point`) is one seed of one configuration: the
# protocol of notebook 05 (`experiments.train_and_test`) without the push and flip tests: learn
# `open_loop_s` (F = 0) + `ramp_s` (F 0 -> 0.95) through the body, run `test_s` free (F = 1,
# RLS off), run the same `test_s` from the same point with the **sensors cut** (sensor DC held
# at 0), and play the target CPG open loop on the same body (the distance reference). Metrics
# (SPEC §6, notebook 05's criteria): phase-aligned NRMSE of readout vs target, relative
# frequency error of the readout's FFT peak, phase-relation error, distance vs the open-loop
# CPG's, and **success** = all of notebook 05's pass criteria met (frequency within 5%, NRMSE
# <= 0.35, distance >= 60% of the CPG's, phases within 30°, never tipped over). The cost is
# the learning phase's wall time, split into network, physics and RLS.
#
# **The sweeps** run through `tigrillo_lib.infra.sweeps.Sweep`: every point is a content-addressed
# record in `data/results/sweeps/08_ablations/` (a rerun computes only missing points; an
# interrupted run resumes), on a local process pool (one single-threaded worker per core) or a
# Dask cluster (`scheduler` parameter: an address `"tcp://host:8786"` or a cluster spec such as
# `{"kind": "slurm", "jobs": 10, "cores": 2, "memory": "4GB"}`). All sweeps share one folder,
# so a configuration that belongs to several sweeps (the baseline) is computed once.
#
# Choices and disagreements:
#
# - alpha: the paper says 50, the authors' code used 10; both are in the alpha grid.
# - Delays: the paper's 100 ms between populations against the code template's uniform
#   1-10 ms per synapse (`inter_delay`).
# - Noise: the paper puts the 2 nA noise on every neuron; the authors' code fed only the
#   excitatory and sensor neurons (`noise_on`).
# - The readout divergence bound is effectively off (`AblationPoint.max_abs_readout_deg` =
#   1e6 instead of the loop's 360°): the loop applies the bound whenever learning is off, even
#   at F = 0, which stops `train_and_test`'s open-loop CPG reference run at its first step for
#   a 300-population reservoir (the untrained readout is several hundred degrees). A NaN
#   readout still stops a run; the hip command is always clipped to the joint range;
#   `readout_max_abs_deg` shows how far each free run's readout went.
# - **Budget** (measured on the project's 2-core machine, single-threaded points, CPU time
#   because the machine was shared: load average 10-14 while measuring). One point of the
#   paper's size, 300 x 40 with 40 + 40 s learning and a 30 s test, costs 59 s CPU (177 s
#   wall under that load); with 20 + 20 s learning and 10 s tests, 50 x 10 / 100 x 40 /
#   200 x 40 / 300 x 10 cost 7.1 / 12.1 / 17.9 / 13.5 s CPU. A least-squares fit over these,
#   per 60 simulated seconds, is 5.9 s + 1.17e-3 s per neuron + 1.35e-2 s per population
#   (start-up, physics and the loop's Python are the floor; the populations count through
#   the monitors and RLS), and it predicts the 300 x 40 paper point within 3% (a point
#   simulates learning + free run + sensors cut + the open-loop reference). The full
#   grids (populations {50, 100, 200, 300, 600} x neurons {10, 20, 40, 100}, alpha {1, 10, 50, 250,
#   1000} and the two variants at 300 x 40, paper durations, 3 seeds: 78 points) come to
#   about 4300 s CPU by that fit, 36 min on 2 idle cores, more in truth (the synapses grow
#   as neurons-per-population squared and RLS as populations squared), so beyond the
#   ~20 minutes this notebook may take. **The default is reduced**: populations {50, 100,
#   300, 600} x neurons {10, 40}, the alpha grid and the variants at the paper's 300 x 40,
#   3 seeds, the paper's 40 + 40 s learning and 20 s tests (at these durations 300 x 40 and
#   600 x 40 points measured 48 and 83 s CPU, the fit says 51 and 93; 42 points, about 1750 s CPU:
#   15 min on 2 idle cores; on a machine shared with other work, proportionally longer).
#   `full = True` runs the grids (on a cluster: `scheduler`). The cells at the end
#   fit the cost of the run that was made and extrapolate it to the full grids again.

# %% tags=["parameters"]
smoke = False          # small, fast run (CI)
seed = 0               # first seed; each point uses seed, seed + 1, ...
n_seeds = 3
gait = "walking"       # a gait file data/gaits/<gait>.json (notebook 02)
full = False           # True: the full grids and the paper's durations (hours)
# Size sweep (Cartesian product), at the paper's alpha 50:
populations = [50, 100, 300, 600]
neurons_per_population = [10, 40]
# Alpha sweep, at alpha_size = [populations, neurons per population]:
alphas = [1.0, 10.0, 50.0, 250.0, 1000.0]
alpha_size = [300, 40]
# Variants (delays 1-10 ms, noise on excitatory + sensors only) at variant_size, alpha 50;
# the sensors-cut control is measured on every point.
variant_size = [300, 40]
open_loop_s = 40.0     # paper 40
ramp_s = 40.0          # paper 40
test_s = 20.0          # notebook 05: 30
scheduler = None       # None: local process pool; or a Dask address / cluster spec dict
max_workers = None     # local pool size (None: the usable cores)
figures_dir = "figures"        # relative to the repo root
results_dir = "data/results"

# %%
import os
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from tigrillo_lib import ablations, experiments, plots
from tigrillo_lib.ablations import AblationPoint
from tigrillo_lib.infra import io, notebook, sweeps

FIG, RES = notebook.setup(figures_dir, results_dir)
if full:
    populations = [50, 100, 200, 300, 600]
    neurons_per_population = [10, 20, 40, 100]
    alpha_size = variant_size = [300, 40]
    open_loop_s, ramp_s, test_s = 40.0, 40.0, 30.0
if smoke:
    n_seeds, populations, neurons_per_population = 1, [12, 24], [5]
    alphas, alpha_size, variant_size = [10.0, 50.0], [12, 5], [12, 5]
    open_loop_s, ramp_s, test_s = 2.0, 2.0, 10.0
seeds = [seed + i for i in range(n_seeds)]
neurons_per_input = 4 if smoke else 32
base = AblationPoint(gait=gait, open_loop_s=open_loop_s, ramp_s=ramp_s, test_s=test_s,
                     neurons_per_input=neurons_per_input)
print(f"smoke={smoke} full={full} seeds={seeds} durations {open_loop_s}+{ramp_s} s learning, "
      f"{test_s} s test")

# %% [markdown]
# ## The points
#
# Every point sets all swept fields, so one configuration in several sweeps is one record.
# The big points go first (the pool then finishes evenly).

# %%
BASE = {"alpha": 50.0, "inter_delay": "100ms", "noise_on": "all", "reservoir": "tuned"}
groups: dict[str, list[dict]] = {"size": [], "alpha": [], "variants": []}
for P in populations:
    for n in neurons_per_population:
        groups["size"] += [{"n_populations": P, "neurons_per_population": n, **BASE, "seed": s}
                           for s in seeds]
for a in alphas:
    groups["alpha"] += [{"n_populations": alpha_size[0], "neurons_per_population": alpha_size[1],
                         **BASE, "alpha": float(a), "seed": s} for s in seeds]
VARIANTS = {"baseline": {}, "delays 1-10 ms": {"inter_delay": "1-10ms"},
            "noise exc + sensors": {"noise_on": "excitatory_and_sensors"},
            "SPEC literal reservoir": {"reservoir": "paper"}}
for v in VARIANTS.values():
    groups["variants"] += [{"n_populations": variant_size[0],
                            "neurons_per_population": variant_size[1], **BASE, **v, "seed": s}
                           for s in seeds]
FIELDS = ["n_populations", "neurons_per_population", "alpha", "inter_delay", "noise_on",
          "reservoir", "seed"]
unique = list({tuple(p[f] for f in FIELDS): p for g in groups.values() for p in g}.values())
unique.sort(key=lambda p: -p["n_populations"] * (p["neurons_per_population"] + 20))
sweep = sweeps.Sweep(ablations.run_point, base, points=unique, name="ablations",
                     folder=RES / "sweeps" / "08_ablations", inputs=ablations.point_inputs)
print(sweep, {k: len(v) for k, v in groups.items()}, "->", len(unique), "unique points;",
      sweep.status())

# %%
from tigrillo_lib.snn.reservoir import load_kernel

t0 = time.perf_counter()
load_kernel()  # compile the C++ kernel here once (after an edit), not inside a point's timing
print(f"kernel ready in {time.perf_counter() - t0:.1f} s")
t0 = time.perf_counter()
executor = "local" if scheduler is None else scheduler
df = sweep.run(executor, max_workers=max_workers)
sweep_wall_s = time.perf_counter() - t0
run_info = df.attrs.get("run", {})
print(f"sweep: {run_info}, {sweep_wall_s:.0f} s wall, load average now {os.getloadavg()}")
failed = df[df["status"] != "ok"]
if len(failed):
    print(failed[FIELDS + ["status", "error_type", "error_message"]].to_string())
df[FIELDS + ["status", "learning_status", "success", "nrmse", "freq_err_rel", "phase_err_deg",
             "distance_ratio", "sensors_cut_nrmse", "readout_max_abs_deg", "learning_wall_s",
             "point_wall_s"]]

# %% [markdown]
# ## Summaries over seeds
#
# Mean, SD, min and max over the seeds of each configuration (only points that ran; a point
# whose learning diverged ran, with NaN quality metrics and `success` False). `success_rate`
# is the fraction of seeds meeting every pass criterion.

# %%
QUALITY = ["nrmse", "freq_err_rel", "phase_err_deg", "distance_ratio", "sensors_cut_nrmse",
           "sensors_cut_freq_err_rel", "readout_max_abs_deg"]
COST = ["learning_wall_s", "learning_network_s", "learning_physics_s", "learning_rls_s",
        "learning_other_s", "point_wall_s"]
ok = df[df["status"] == "ok"].copy()
for c in ("success", "sensors_cut_success"):
    ok[c] = ok[c].astype(float)


def member(frame: pd.DataFrame, pts: list[dict]) -> pd.DataFrame:
    keys = {tuple(p[f] for f in FIELDS) for p in pts}
    mask = [tuple(r) in keys for r in frame[FIELDS].itertuples(index=False)]
    return frame[np.asarray(mask, dtype=bool)]


def summary_of(frame: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    if frame.empty:
        return pd.DataFrame()
    s = sweeps.summarize(frame, by=by, metrics=QUALITY + COST + ["success", "sensors_cut_success"])
    return s.rename(columns={"success_mean": "success_rate",
                             "sensors_cut_success_mean": "sensors_cut_success_rate"})


size_df = member(ok, groups["size"])
alpha_df = member(ok, groups["alpha"])
var_df = member(ok, groups["variants"])
var_df = var_df.assign(variant=[
    next((k for k, v in VARIANTS.items() if v and all(r[f] == x for f, x in v.items())),
         "baseline") for _, r in var_df.iterrows()])
size_sum = summary_of(size_df, ["n_populations", "neurons_per_population"])
alpha_sum = summary_of(alpha_df, ["alpha"])
var_sum = summary_of(var_df, ["variant"])
show = ["n_ok", "success_rate", "nrmse_mean", "nrmse_std", "freq_err_rel_mean",
        "distance_ratio_mean", "sensors_cut_nrmse_mean", "learning_wall_s_mean"]
size_sum[[c for c in ["n_populations", "neurons_per_population", *show] if c in size_sum]]

# %%
alpha_sum[[c for c in ["alpha", *show] if c in alpha_sum]]

# %%
var_sum[[c for c in ["variant", *show] if c in var_sum]]

# %% [markdown]
# ## Quality against population size and neurons per population
#
# Mean ± SD over seeds (lines), every seed (dots). Dashed: notebook 05's pass thresholds.

# %%
PANELS = [("nrmse", "NRMSE (phase-aligned)", experiments.NRMSE_MAX),
          ("freq_err_rel", "relative frequency error", experiments.FREQ_TOL_REL),
          ("success", "success rate", None),
          ("distance_ratio", "distance / open-loop CPG's", experiments.DISTANCE_RATIO_MIN)]


def quality_panels(frame, x, hue, title, logx=False):
    fig, axes = plt.subplots(1, 4, figsize=(12, 2.8))
    hues = sorted(frame[hue].unique()) if hue else [None]
    for ax, (col, label, thr) in zip(axes, PANELS, strict=True):
        for i, h in enumerate(hues):
            f = frame if h is None else frame[frame[hue] == h]
            g = f.groupby(x)[col]
            m, sd = g.mean(), g.std()
            color = f"C{i}"
            ax.errorbar(m.index, m.to_numpy(), yerr=None if col == "success" else sd.to_numpy(),
                        color=color, marker="o", ms=3, capsize=2,
                        label=f"{h} neurons/pop" if h is not None else None)
            if col != "success":
                ax.scatter(f[x], f[col], s=6, color=color, alpha=0.4)
        if thr is not None:
            ax.axhline(thr, color="k", ls="--", lw=0.8)
        if col == "success":
            ax.set_ylim(-0.05, 1.05)
        if logx:
            xs = frame[x].to_numpy(dtype=float)
            ax.set_xlim(xs.min() / 1.5, xs.max() * 1.5)
            ax.set_xscale("log")
        ax.set_xlabel(x)
        ax.set_title(label, fontsize=9)
    if hue:
        axes[0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


if len(size_df):
    fig = quality_panels(size_df, "n_populations", "neurons_per_population",
                         f"quality vs reservoir size (alpha 50, {len(seeds)} seed(s))",
                         logx=True)
    plots.savefig(fig, FIG / "08_quality_vs_size.png")

# %% [markdown]
# ## Quality against RLS alpha (P(0) = I / alpha; paper 50, code 10)

# %%
if len(alpha_df):
    fig = quality_panels(alpha_df, "alpha", None,
                         f"quality vs alpha ({alpha_size[0]} x {alpha_size[1]}, "
                         f"{len(seeds)} seed(s))", logx=True)
    plots.savefig(fig, FIG / "08_quality_vs_alpha.png")

# %% [markdown]
# ## SPEC variants: delays, noise targets, and the sensors cut
#
# Each variant at `variant_size`, alpha 50. "sensors cut" is the baseline's controller run
# with the sensor DC held at 0 after learning: does the gait need the body's feedback?

# %%
rows = []
for v in VARIANTS:
    f = var_df[var_df["variant"] == v]
    rows += [{"variant": v, "seed": r.seed, "nrmse": r.nrmse, "freq_err_rel": r.freq_err_rel,
              "success": r.success, "distance_ratio": r.distance_ratio} for r in f.itertuples()]
    if v == "baseline":
        rows += [{"variant": "sensors cut", "seed": r.seed, "nrmse": r.sensors_cut_nrmse,
                  "freq_err_rel": r.sensors_cut_freq_err_rel, "success": r.sensors_cut_success,
                  "distance_ratio": r.sensors_cut_distance_ratio} for r in f.itertuples()]
variants_table = pd.DataFrame(rows)
if len(variants_table):
    names = list(dict.fromkeys(variants_table["variant"]))
    fig, axes = plt.subplots(1, 4, figsize=(12, 2.8))
    for ax, (col, label, thr) in zip(axes, PANELS, strict=True):
        for i, v in enumerate(names):
            vals = variants_table.loc[variants_table["variant"] == v, col].to_numpy(dtype=float)
            if col == "success":
                ax.bar(i, np.nanmean(vals) if len(vals) else 0.0, color=f"C{i}")
            else:
                ax.scatter(np.full(len(vals), i) + np.linspace(-0.1, 0.1, len(vals)), vals,
                           s=12, color=f"C{i}")
                ax.plot([i - 0.2, i + 0.2], [np.nanmean(vals)] * 2, color="k", lw=1)
        if thr is not None:
            ax.axhline(thr, color="k", ls="--", lw=0.8)
        if col == "success":
            ax.set_ylim(0.0, 1.05)
        ax.set_xticks(range(len(names)), names, rotation=25, fontsize=7, ha="right")
        ax.set_title(label, fontsize=9)
    fig.suptitle(f"variants ({variant_size[0]} x {variant_size[1]}, alpha 50)", fontsize=10)
    fig.tight_layout()
    plots.savefig(fig, FIG / "08_variants.png")
variants_table.groupby("variant", sort=False).mean(numeric_only=True) if len(
    variants_table) else None

# %% [markdown]
# ## Training cost against size
#
# Per point of the size sweep, against the number of reservoir neurons N: the learning
# phase's wall time and its split (network, physics, RLS), and the whole point's CPU time
# (one single-threaded worker per core). The machine is shared, so wall times are inflated
# by other work (the load average is recorded); CPU time is what a point costs on an idle
# core. Fitted: a power law `t = c N^b` in log-log over the sweep (the exponent says how the
# cost grows over the measured range; a constant floor, physics and Python per step, makes
# it flatter than the network's own growth), and the network and RLS parts on their own:
# the network is O(neurons + synapses) per step, the RLS update O(P^2) in the number of
# populations P (one readout input per population).

# %%
def power_fit(x, y):
    x, y = np.asarray(x, float), np.asarray(y, float)
    keep = np.isfinite(x) & np.isfinite(y) & (x > 0) & (y > 0)
    if keep.sum() < 2 or len(np.unique(x[keep])) < 2:
        return {"exponent": None, "prefactor": None, "n": int(keep.sum())}
    b, a = np.polyfit(np.log(x[keep]), np.log(y[keep]), 1)
    return {"exponent": float(b), "prefactor": float(np.exp(a)), "n": int(keep.sum())}


cost = size_df.copy()
fits = {}
if len(cost):
    fits = {
        "learning_wall_s_vs_neurons": power_fit(cost["n_neurons"], cost["learning_wall_s"]),
        "learning_network_s_vs_neurons": power_fit(cost["n_neurons"], cost["learning_network_s"]),
        "learning_rls_s_vs_populations": power_fit(cost["n_populations"], cost["learning_rls_s"]),
        "point_cpu_s_vs_neurons": power_fit(cost["n_neurons"], cost["point_cpu_s"]),
    }
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.4))
    ax = axes[0]
    for col, label, color in (("learning_wall_s", "learning wall (all)", "k"),
                              ("learning_network_s", "network", "C0"),
                              ("learning_physics_s", "physics", "C1"),
                              ("learning_rls_s", "RLS", "C2"),
                              ("point_cpu_s", "whole point, CPU", "C3")):
        ax.scatter(cost["n_neurons"], cost[col], s=10, color=color, label=label)
    for key, color in (("learning_wall_s_vs_neurons", "k"), ("point_cpu_s_vs_neurons", "C3")):
        fit = fits[key]
        if fit["exponent"] is not None:
            xs = np.geomspace(cost["n_neurons"].min(), cost["n_neurons"].max(), 50)
            ax.plot(xs, fit["prefactor"] * xs ** fit["exponent"], "--", color=color, lw=0.8,
                    label=f"fit: N^{fit['exponent']:.2f}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("reservoir neurons N")
    ax.set_ylabel("seconds")
    ax.set_title(f"{open_loop_s + ramp_s:g} s of learning; point = + {3 * test_s:g} s of tests",
                 fontsize=9)
    ax.legend(fontsize=6)
    ax = axes[1]
    split = cost.groupby(["n_populations", "neurons_per_population"])[
        ["learning_network_s", "learning_physics_s", "learning_rls_s", "learning_other_s"]].mean()
    bottom = np.zeros(len(split))
    labels = [f"{p}x{n}" for p, n in split.index]
    for col, color in zip(split.columns, ("C0", "C1", "C2", "C7"), strict=True):
        ax.bar(labels, split[col].to_numpy(), bottom=bottom, color=color,
               label=col.removeprefix("learning_").removesuffix("_s"))
        bottom += split[col].to_numpy()
    ax.set_ylabel("learning wall s (mean over seeds)")
    ax.set_xlabel("populations x neurons per population")
    ax.tick_params(axis="x", rotation=30, labelsize=7)
    ax.legend(fontsize=7)
    fig.tight_layout()
    plots.savefig(fig, FIG / "08_training_cost.png")
fits

# %% [markdown]
# ## What the budget allows
#
# The full grids at the paper's durations, extrapolated from this run's CPU cost per
# point: a least-squares line `cpu_s = a + k N` over this run's points, scaled by the ratio of
# simulated seconds (learning + free run + sensors cut + open-loop reference; conservative,
# as part of `a` is start-up that does not scale). Sizes beyond those measured are an
# extrapolation (the RLS part grows as P^2 and is not in this linear model).

# %%
sim_s = open_loop_s + ramp_s + 3 * test_s
full_sim_s = 40.0 + 40.0 + 3 * 30.0
estimate = None
if len(ok) >= 3 and ok["n_neurons"].nunique() >= 2:
    k_fit, a_fit = np.polyfit(ok["n_neurons"].to_numpy(float), ok["point_cpu_s"].to_numpy(float), 1)

    def est(P, n):
        return float((a_fit + k_fit * P * n) * full_sim_s / sim_s)

    full_sizes = [(P, n) for P in (50, 100, 200, 300, 600) for n in (10, 20, 40, 100)]
    full_pts = full_sizes + [(300, 40)] * (4 + 3)  # + the other four alphas, + three variants
    cores = os.cpu_count() or 1
    core_s = 3 * sum(est(P, n) for P, n in full_pts)
    estimate = {"model": {"a_cpu_s": float(a_fit), "k_cpu_s_per_neuron": float(k_fit),
                          "simulated_s_per_point": sim_s},
                "this_run_cpu_s": float(ok["point_cpu_s"].sum()),
                "paper_point_300x40_cpu_s": est(300, 40),
                "full_grid_points": 3 * len(full_pts),
                "full_grid_cpu_hours": core_s / 3600,
                "full_grid_hours_on_this_machine": core_s / cores / 3600, "cores": cores}
estimate

# %%
# the JSON (and SUMMARY.md) keep the headline columns; every metric of every point stays in
# the sweep's records (sweeps.read_sweep(RES / "sweeps" / "08_ablations"))
HEAD = ["n_ok", "n_failed", "success_rate", "sensors_cut_success_rate", "nrmse_mean",
        "nrmse_std", "freq_err_rel_mean", "freq_err_rel_std", "phase_err_deg_mean",
        "distance_ratio_mean", "distance_ratio_std", "sensors_cut_nrmse_mean",
        "readout_max_abs_deg_max", "learning_wall_s_mean", "point_cpu_s_mean"]


def head(summary: pd.DataFrame, by: list[str]) -> pd.DataFrame:
    return summary[[c for c in by + HEAD if c in summary]] if len(summary) else summary


POINT_COLS = FIELDS + ["status", "error_type", "learning_status", "success", "nrmse",
                       "freq_err_rel", "phase_err_deg", "distance_ratio", "sensors_cut_nrmse",
                       "readout_max_abs_deg", "learning_wall_s", "point_cpu_s"]
per_point = df[[c for c in POINT_COLS if c in df]].copy()
out = {
    "smoke": smoke, "full": full, "gait": gait, "seeds": seeds,
    "durations_s": {"open_loop": open_loop_s, "ramp": ramp_s, "test": test_s},
    "grids": {"populations": populations, "neurons_per_population": neurons_per_population,
              "alphas": alphas, "alpha_size": alpha_size, "variant_size": variant_size,
              "variants": list(VARIANTS) + ["sensors cut"]},
    "points": {"unique": len(unique), "ok": int((df["status"] == "ok").sum()),
               "failed": int((df["status"] == "failed").sum()),
               "success": int(ok["success"].sum()) if len(ok) else 0},
    "summary_size": io.records(head(size_sum, ["n_populations", "neurons_per_population"])),
    "summary_alpha": io.records(head(alpha_sum, ["alpha"])),
    "summary_variants": io.records(head(var_sum, ["variant"])),
    "variants_sensors_cut": io.records(variants_table.groupby("variant", sort=False)
                                       .mean(numeric_only=True).reset_index())
    if len(variants_table) else [],
    "cost_fits": fits,
    "full_grid_estimate": estimate,
    "sweep": {"executor": str(executor), "wall_s": sweep_wall_s,
              "computed": run_info.get("ok", 0) + run_info.get("failed", 0),
              "cached": run_info.get("cached", 0), "load_average": list(os.getloadavg())},
    "per_point": io.records(per_point),
}


def best_of(summary, by):
    """The row of ``summary`` with the most seeds passing, then the lowest NRMSE."""
    if not len(summary) or "n_ok" not in summary:
        return None
    s = summary.assign(_pass=summary["success_rate"] * summary["n_ok"])
    return s.sort_values(["_pass", "nrmse_mean"], ascending=[False, True]).iloc[0]


def passing(row):
    return "not run" if row is None else (
        f"free run as stated {int(round(row['success_rate'] * row['n_ok']))}/{int(row['n_ok'])}, "
        f"NRMSE {row['nrmse_mean']:.2f}")


paper_size = size_sum[(size_sum["n_populations"] == 300) & (size_sum["neurons_per_population"] == 40)] \
    if len(size_sum) else size_sum
b_size, b_alpha = best_of(size_sum, []), best_of(alpha_sum, [])
# beyond the paper (it reports one configuration): the claims table's rows of this notebook
out["verdict"] = [{
    "claim": "(beyond) learning quality against the reservoir's size (the paper: 300 x 40)",
    "paper_setup": "300 x 40: " + passing(paper_size.iloc[0] if len(paper_size) else None),
    "best_setup": "not run" if b_size is None else
    f"{int(b_size['n_populations'])} x {int(b_size['neurons_per_population'])}: {passing(b_size)}",
    "deviation": f"the ablations' base reservoir ({base.reservoir}), alpha {base.alpha:g}",
    "figure": "figures/08_quality_vs_size.png"}, {
    "claim": "(beyond) learning quality against RLS alpha (the paper: 50; the code: 10)",
    "paper_setup": "alpha 50: " + passing(next((r for _, r in alpha_sum.iterrows()
                                                 if r["alpha"] == 50.0), None)),
    "best_setup": "not run" if b_alpha is None else f"alpha {b_alpha['alpha']:g}: {passing(b_alpha)}",
    "deviation": f"{alpha_size[0]} x {alpha_size[1]}, the ablations' base reservoir ({base.reservoir})",
    "figure": "figures/08_quality_vs_alpha.png"}]
io.write_json(RES / "08_ablations.json", out)
# the tidy table: one row per sweep point (the condition: its reservoir, size, alpha, delays
# and noise), seed and test (the free run after learning); pandas: io.read_tidy("08_ablations")
if len(per_point):
    io.write_tidy(RES / "08_ablations.csv", per_point.assign(
        condition=[f"{r.reservoir} {r.n_populations}x{r.neurons_per_population} alpha "
                   f"{r.alpha:g} delay {r.inter_delay} noise {r.noise_on}"
                   for r in per_point.itertuples()], test="free_run"))
print({k: out[k] for k in ("points", "cost_fits", "full_grid_estimate", "sweep")})
