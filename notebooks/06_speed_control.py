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
# # 06 · Speed control through a control input (paper §3.2)
#
# Paper: "we added an extra control input to the reservoir that serves as a control signal to
# control gait frequency. Similarly to sensor inputs, the control input is implemented as a
# DC current to the reservoir. During training, incremental frequencies of the same gait are
# paired with an incremental control signal. After learning, the control signal can be used
# to alter the frequency. The total learning time for this experiment was 200 seconds."
# The paper shows one figure ("tunable frequency post learning") and no numbers; SPEC §6 asks
# for the produced frequency against the control value (monotonic, fitted slope, R²).
#
# What `control.speed_control` does, and the choices (none of them is in the paper):
#
# - **Eight runs with `full`** (`conditions`: reservoir condition, gait, frequency range; a
#   default run does three: the paper's reservoir and `tuned+lp3` walking, `tuned+lp3`
#   bounding, each over the full span; the text below describes all eight). The paper says
#   "the same gait" without naming it. Walking is run over the full span with both
#   reservoirs and with the tuned one with the monitor low-pass of notebook 05 (`tuned+lp3`:
#   the monitor state low-passed at 3 Hz before the readout,
#   `control.control_loop("tuned+lp3", ...)`), and with `tuned+lp3` over the span the walk
#   can be played at (see Levels). Bounding is run with the tuned reservoir, without and
#   with the monitor low-pass, each over the full span and over the span the bound can be
#   played at.
# - **Two reservoirs** (`experiments.RESERVOIR_PRESETS`, as in notebooks 04-05):
#   `spec`, SPEC §3's numbers literally (noise SD 2 nA, sensor DC 40 pA per unit,
#   inter-population synapses of w_res nA), and `tuned`, the stated deviation (noise SD
#   0.2 nA, sensor DC 0.4 nA per unit, inter-population synapses of 10·w_res nA). With the
#   SPEC's numbers the monitors carry no information about the inputs (held-out R² ≈ 0; the
#   2 nA noise swamps the 40 pA per unit DC), so `paper` is shown as the comparison.
# - **Control input.** One extra input population (32 excitatory neurons, wired like a sensor
#   population: p 0.1 to every reservoir excitatory population, weights N(0, 1) nA), driven
#   by a DC of `control_dc_pA_per_unit` per unit of the control value, plus the same noise as
#   every neuron. The control DC is the preset's sensor DC (`control.control_reservoir`): the
#   population is wired and noised like a sensor population, so a control unit must carry a
#   sensor unit's current to be as visible; 40 pA per unit with `paper`, 400 pA per unit with
#   `tuned` (left at 40 pA it would be a tenth of the tuned sensors' signal).
# - **Levels.** Control values 0, 1, 2, 3, 4 (0-4 sensor units, the range of the processed
#   knee sensors' values) paired with the gait at 0.7, 0.85, 1.0, 1.15, 1.3 × 1.44 Hz (range
#   `full`: 1.01-1.87 Hz, a factor 1.86 centred on the paper's frequency; linear in the
#   control value).
# - **A range the gait can be played at** (range `viable`, section 1). The target gait itself,
#   played open loop from 8 perturbed starts, should not fall at the trained frequencies: a
#   target that falls on its own is no goal for the closed loop. Section 1 plays each gait
#   over 0.70-1.30 × 1.44 Hz in steps of 0.05; the `viable` range is the contiguous part
#   around 1.0 in which no start falls, with the 5 levels spread evenly over it. Played open
#   loop, the bound falls from some start above about 1.6 Hz and the written walk (notebook
#   02) above about 1.5 Hz, so their `viable` runs train a narrower span than `full`
#   (1.01-1.58 and 1.01-1.51 Hz); both spans are run. A gait that falls from some start at
#   its own frequency has no viable span (the walk written before did, from 2 of 8 starts).
# - **Training.** A rising staircase, 10 s per level, repeated: 4 sweeps of 50 s = 200 s
#   (paper's total). Split: 100 s open loop (F = 0, RLS on) then 100 s of mixing (F 0 → 0.95,
#   RLS on), so every level is seen twice open loop and twice while mixing (one rising
#   sequence of 40 s levels would have trained the low frequencies only open loop).
# - **Targets.** One CPG integration over all blocks with a piecewise-constant ω: every
#   block starts from the oscillators' state where the last ended (phase-continuous; no
#   restart of the oscillators at a level change).
# - **Test.** Free running (F = 1, no teacher, RLS off) straight after learning; the control
#   steps through the trained levels and the unseen midpoints 0.5, 1.5, 2.5, 3.5, 10 s each,
#   rising. Values outside the trained range [0, 4] would be flagged
#   (`control_out_of_range`).
# - **Measurements per level**, after 3 s of settling: the FL readout's FFT-peak frequency,
#   the forward torso speed, against the map's frequency at that value (interpolated for
#   unseen values). Per seed: linear fits (slope, R², monotonic) of frequency and of speed
#   against the control value; the largest relative frequency error on trained levels
#   (criterion ≤ 5 %) and unseen ones (≤ 10 %); `works`: frequency monotonic and rising
#   with R² ≥ 0.9, and both error criteria met (issue 6).
#
# Budget: see the last cell (measured wall time of this run, and the estimate for the full
# 300 × 40, 3-seed run on an idle 2-core machine).

# %% tags=["parameters"]
smoke = False          # small, fast run (CI)
seed = 0
n_seeds = 3
# (reservoir condition "<preset>[+lp<Hz>]" as experiments.parse_condition, gait, frequency
# range "full" | "viable"), each run
# None: the paper's reservoir against the best (tuned+lp3) on each gait's full range; with
# full (`nox -s reproduce -- --full`) all eight runs
conditions = None
full = False
frequency_factors = [0.7, 0.85, 1.0, 1.15, 1.3]  # range "full": x 1.44 Hz at control 0..4
viability_factors = [0.7, 1.3, 0.05]  # range "viable": searched over [lo, hi] in steps
n_viability_starts = 8
n_populations = 300
neurons_per_population = 40
block_s = 10.0
open_loop_s = 100.0
ramp_s = 100.0
test_level_s = 10.0
settle_s = 3.0
gaits_dir = "data/gaits"       # relative to the repo root
figures_dir = "figures"        # relative to the repo root
results_dir = "data/results"

# %%
import dataclasses
import time

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from tigrillo_lib import control, experiments, gaits, metrics, plots
from tigrillo_lib.infra import cache, io, notebook

FIG, RES = notebook.setup(figures_dir, results_dir, gaits_dir)
test_levels = (0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
if conditions is None:
    conditions = ([["paper", "walking", "full"], ["tuned", "walking", "full"],
                   ["tuned+lp3", "walking", "full"], ["tuned+lp3", "walking", "viable"],
                   ["tuned", "bounding", "full"], ["tuned+lp3", "bounding", "full"],
                   ["tuned", "bounding", "viable"], ["tuned+lp3", "bounding", "viable"]] if full
                  else [["paper", "walking", "full"], ["tuned+lp3", "walking", "full"],
                        ["tuned+lp3", "bounding", "full"]])
if smoke:
    n_seeds, n_populations, neurons_per_population = 1, 18, 10
    block_s, open_loop_s, ramp_s, test_level_s, settle_s = 1.0, 5.0, 5.0, 4.0, 1.0
    test_levels = (0.0, 1.5, 2.0, 4.0, 5.0)  # 5.0: beyond the trained range, flagged
seeds = [seed + i for i in range(n_seeds)]

# %% [markdown]
# ## 1 · The frequencies each gait can be played at (open loop)
#
# Each gait of `conditions`: its CPG at every factor of `viability_factors` × 1.44 Hz, played
# open loop for 20 s (the search's rollout) from `n_viability_starts` perturbed starts
# (`gaits.perturbed_starts`): how many fall, and the forward distance.

# %%
VIAB_ROLLOUT = gaits.RolloutConfig(duration_s=4.0, settle_s=1.0) if smoke else gaits.RolloutConfig()
if smoke:
    n_viability_starts, viability_factors = 2, [0.8, 1.2, 0.2]
lo_f, hi_f, step_f = viability_factors
grid = np.round(np.arange(lo_f, hi_f + step_f / 2, step_f), 4)


#: The version of this notebook's viability map (bump it when viability() computes otherwise).
VIABILITY = cache.family("nb06_viability", 1, gaits.VERSION)


def viability(name):
    g = gaits.load_gait(gaits.gait_path(name))
    starts = gaits.perturbed_starts(n_viability_starts, seed=seed + 1, body_variant=g.body_variant)
    rows = []
    for k in grid:
        sc = gaits.robustness(g.params.with_frequency(round(1.44 * float(k), 4)), starts,
                              body_variant=g.body_variant, rollout=VIAB_ROLLOUT,
                              cpg_config=g.cpg_config)
        rows.append({"gait": name, "factor": float(k), "frequency_hz": round(1.44 * float(k), 4),
                     "starts_fell": int(sc["fell"].sum()), "n_starts": int(len(starts)),
                     "upright_min": float(sc["upright_min"].min()),
                     "forward_m_mean": float(sc["dx_m"].mean())})
    return rows


viab = pd.concat([pd.DataFrame(cache.cached(
    "gait_viability", {"gait_file": experiments.gait_fingerprint(g), "grid": grid.tolist(),
                       "starts": n_viability_starts, "seed": seed + 1,
                       "rollout": dataclasses.asdict(VIAB_ROLLOUT)},
    lambda g=g: viability(g), version=VIABILITY))
    for g in sorted({c[1] for c in conditions})], ignore_index=True)


def viable_factors(d, n_levels=5):
    """``n_levels`` even factors over the contiguous span around 1.0 in which no start falls;
    None when some start falls at the gait's own frequency (there is no such span)."""
    d = d.sort_values("factor").reset_index(drop=True)
    ok = (d["starts_fell"] == 0).to_numpy()
    i0 = int(np.argmin(np.abs(d["factor"].to_numpy() - 1.0)))
    if not ok[i0]:
        print(f"{d['gait'].iloc[0]}: {d['starts_fell'][i0]} of {d['n_starts'][i0]} starts fall "
              "open loop at its own frequency, so it has no viable range")
        return None
    lo = hi = i0
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < len(d) - 1 and ok[hi + 1]:
        hi += 1
    return [round(float(x), 4) for x in np.linspace(d["factor"][lo], d["factor"][hi], n_levels)]


ranges = {g: {"full": [float(k) for k in frequency_factors],
              "viable": viable_factors(viab[viab.gait == g])} for g in viab.gait.unique()}
print("training factors of 1.44 Hz per gait and range:", ranges)
for _, g, rng in conditions:
    if ranges[g][rng] is None:
        raise ValueError(f"conditions: [{g!r}, {rng!r}]: {g} has no viable range (it falls open "
                         "loop at its own frequency); allowed ranges for it: 'full'")
fig, ax = plt.subplots(1, 2, figsize=(11, 3.2))
for g, d in viab.groupby("gait"):
    line, = ax[0].plot(d.frequency_hz, d.starts_fell / d.n_starts, "o-", label=g)
    ax[1].plot(d.frequency_hz, d.forward_m_mean, "o-", color=line.get_color(), label=g)
    v = ranges[g]["viable"]
    if v is not None:
        ax[0].axvspan(1.44 * v[0], 1.44 * v[-1], alpha=0.08, color=line.get_color())
ax[0].set(xlabel="CPG frequency (Hz)", ylabel="fraction of starts that fall",
          title="open loop: falls (shaded: the viable range)")
ax[1].set(xlabel="CPG frequency (Hz)",
          ylabel=f"mean forward distance (m in {VIAB_ROLLOUT.duration_s - VIAB_ROLLOUT.settle_s:g} s)",
          title="open loop: distance")
ax[0].legend()
plots.savefig(fig, FIG / "06_gait_viability.png")
viab.pivot_table(index="frequency_hz", columns="gait", values="starts_fell")

# %% [markdown]
# ## 2 · The runs

# %%
runs, wall_s, cond_of, range_of = {}, {}, {}, {}  # run name -> result, wall time, condition, range
for cond, gait, rng in conditions:
    name = f"{cond} {gait}" + ("" if rng == "full" else f" {rng}")
    cond_of[name], range_of[name] = cond, rng
    exp = control.SpeedControlExperiment(
        gait=gait, loop=control.control_loop(cond, n_populations, neurons_per_population),
        train_frequencies_hz=tuple(round(1.44 * k, 4) for k in ranges[gait][rng]),
        block_s=block_s, open_loop_s=open_loop_s, ramp_s=ramp_s,
        test_levels=test_levels, test_level_s=test_level_s, settle_s=settle_s)
    t0 = time.perf_counter()
    runs[name] = res = control.cached_speed_control(exp, seeds)
    wall_s[name] = time.perf_counter() - t0
    for df in (res.levels, res.summary):
        df.insert(0, "range", rng)
        df.insert(0, "gait", gait)
        df.insert(0, "reservoir", cond)
    print(name, res.status, f"{wall_s[name]:.0f} s (0 if cached)", res.timing)
lv = pd.concat([r.levels for r in runs.values()], ignore_index=True)
summ = pd.concat([r.summary for r in runs.values()], ignore_index=True)

# %% [markdown]
# ## The paper's figure: frequency under a changing control input
#
# Seed 0, free-running test, one figure per reservoir: the control value (top), the FL
# target and readout (middle; the target is the CPG at the map's frequency, only shown, not
# fed), and the produced frequency per level window against the map (bottom).

# %%
for name, res in runs.items():
    exp = res.experiment
    if res.test.empty:
        print(name, "no test run:", res.status)
        continue
    f = res.test[res.test["learner"] == 0]
    t = f["time_s"].to_numpy() - f["time_s"].iloc[0] + 0.02
    fig, ax = plt.subplots(3, 1, figsize=(10, 5.5), sharex=True,
                           gridspec_kw={"height_ratios": [1, 2, 1.4]})
    ax[0].step(t, f["control_0"], where="post", color="k")
    oor = f["control_out_of_range"].to_numpy()
    if oor.any():
        ax[0].fill_between(t, 0, 1, where=oor, color="tab:red", alpha=0.2,
                           transform=ax[0].get_xaxis_transform(), label="out of trained range")
        ax[0].legend(fontsize=7)
    ax[0].set_ylabel("control")
    ax[1].plot(t, f["target_FL"], color="0.6", lw=0.8, label="target FL")
    ax[1].plot(t, f["readout_FL"], color=plots.LEG_COLORS["FL"], lw=0.9, label="readout FL")
    ax[1].set_ylabel("hip (deg)")
    ax[1].legend(fontsize=7, loc="upper right")
    l0 = res.levels[res.levels["seed"] == seeds[0]]
    starts = exp.test_schedule().boundaries_s
    for _, r in l0.iterrows():
        k = int(r["level"])
        a, b = starts[k] + exp.settle_s, starts[k + 1]
        ax[2].hlines(r["freq_map_hz"], a, b, color="0.5", lw=3, alpha=0.5)
        ax[2].hlines(r["freq_readout_hz"], a, b, color=plots.LEG_COLORS["FL"], lw=2)
    ax[2].set_ylabel("frequency (Hz)")
    ax[2].set_xlabel("time in the free-running test (s)")
    ax[2].set_title(f"{name}. grey: the trained map; colour: produced (FL readout FFT peak)",
                    fontsize=8)
    plots.savefig(fig, FIG / f"06_speed_control_test_{name.replace('+', '-').replace(' ', '_')}.png")

# %% [markdown]
# ## Produced frequency and robot speed against the control value (all seeds)

# %%
if len(lv):
    fig, ax = plt.subplots(len(runs), 2, figsize=(10, 3.4 * len(runs)), squeeze=False,
                           layout="constrained")
    for i, (name, res) in enumerate(runs.items()):
        exp, d_all, s_all = res.experiment, res.levels, res.summary
        if d_all.empty:
            continue
        xs = np.linspace(d_all["control"].min(), d_all["control"].max(), 50)
        ax[i, 0].plot(xs, exp.frequency_for(xs), color="0.5", lw=3, alpha=0.5, label="trained map")
        for s in seeds:
            d = d_all[d_all["seed"] == s]
            row = s_all[s_all["seed"] == s].iloc[0]
            for j, (col, fit) in enumerate((("freq_readout_hz", "freq"), ("speed_mps", "speed"))):
                for trained, mk in ((True, "o"), (False, "^")):
                    dd = d[d["trained"] == trained]
                    ax[i, j].scatter(dd["control"], dd[col], marker=mk, s=22,
                                     label=f"seed {s} {'trained' if trained else 'unseen'}")
                if np.isfinite(row.get(f"{fit}_slope", np.nan)):
                    ax[i, j].plot(xs, row[f"{fit}_slope"] * xs + row[f"{fit}_intercept"],
                                  lw=0.8, ls="--", label=f"seed {s} fit R²={row[f'{fit}_r2']:.2f}")
        ax[i, 0].set_ylabel("produced frequency (Hz)", fontsize=8)
        ax[i, 1].set_ylabel("forward speed (m/s)", fontsize=8)
        dc = exp.loop.reservoir.control_dc_pA_per_unit
        for a in ax[i]:
            a.set_title(name, fontsize=9)
            a.set_xlabel(f"control value (units of {dc:g} pA)")
            a.legend(fontsize=6)
    plots.savefig(fig, FIG / "06_speed_control_curves.png")
lv

# %% [markdown]
# ## Per seed and over seeds

# %%
summ

# %%
keep = ["freq_slope", "freq_r2", "speed_slope", "speed_r2", "trained_max_err_rel",
        "unseen_max_err_rel"]
over = (metrics.summarise_over_seeds(summ, metrics=[k for k in keep if k in summ],
                                     by=["reservoir", "gait", "range"])
        if len(lv) else pd.DataFrame())
counts = {name: {k: int(r.summary[k].sum()) for k in (
    "freq_monotonic", "speed_monotonic", "trained_within_tol", "unseen_within_tol", "works",
    "upright") if k in r.summary} for name, r in runs.items()}
print("seeds meeting each criterion, of", len(seeds), ":", counts)
over

# %% [markdown]
# ## Metrics file and budget
#
# One run (300 × 40, 3 seeds in one batch, 200 s of learning + 90 s of test = 290 s
# simulated) took 291-419 s wall from an empty cache on the 2-core machine on 2026-12-18
# (nothing else running but, for 4 min, a smoke run): learning 199-292 s (of it network
# 62-147 s, physics 51-94 s, RLS 41-79 s), test 70-133 s. The seven runs other than the walk's
# viable span took 42 min in all; each run is cached on its own, so a run added to
# `conditions` costs only its own time. `python -m tigrillo_lib.bench control --populations
# 300 --neurons 40 --batch 3 --preset tuned` measures the learning's cost. Smoke (every run at
# toy size): 133 s wall, beside a full run. The measured wall time of this run is written beside the metrics.

# %%
first = next(iter(runs.values())).experiment
out = {
    "smoke": smoke, "seeds": seeds,
    "sizes": {"n_populations": n_populations, "neurons_per_population": neurons_per_population},
    "conditions": {name: {"gait": r.experiment.gait, "range": range_of[name],
                          "train_frequencies_hz": list(r.experiment.train_frequencies_hz),
                          "reservoir_preset": experiments.RESERVOIR_PRESETS[experiments.parse_condition(cond_of[name])[0]],
                          "control_dc_pA_per_unit": r.experiment.loop.reservoir.control_dc_pA_per_unit,
                          "monitor_filter_hz": r.experiment.loop.monitor_filter_hz}
                   for name, r in runs.items()},
    "durations_s": {"block": block_s, "open_loop": open_loop_s, "ramp": ramp_s,
                    "test_level": test_level_s, "settle": settle_s},
    "train_levels": list(first.train_levels),
    "frequency_factors_full": list(frequency_factors),
    "viability": viab.to_dict(orient="records"),
    "training_factors": ranges,
    "test_levels": list(first.test_levels),
    "criteria": {"trained_tol_rel": control.TRAINED_TOL_REL, "unseen_tol_rel": control.UNSEEN_TOL_REL},
    "status": {p: r.status for p, r in runs.items()},
    "per_level": lv.replace({np.nan: None}).to_dict(orient="records"),
    "per_seed": summ.replace({np.nan: None}).to_dict(orient="records"),
    "over_seeds": over.replace({np.nan: None}).to_dict(orient="records"),
    "seeds_meeting": counts,
    "timing": {p: r.timing for p, r in runs.items()}, "notebook_wall_s": wall_s,
}


def seeds_meeting(name, key):
    """``k/n``: the seeds of run ``name`` meeting criterion ``key`` (0/0: not run)."""
    c = counts.get(name, {})
    return f"{c.get(key, 0)}/{len(seeds) if name in counts else 0}"


def best_run(gait):
    """The non-paper run of ``gait`` whose seeds meet the most criteria (works, then frequency
    monotonic, then within tolerance); None if there is none."""
    names = [n for n in runs if runs[n].experiment.gait == gait and cond_of[n] != "paper"]
    keys = ("works", "freq_monotonic", "trained_within_tol", "unseen_within_tol")
    return max(names, key=lambda n: tuple(counts[n].get(k, 0) for k in keys), default=None)


def reading(name):
    return (f"{name}: works {seeds_meeting(name, 'works')}, frequency monotonic "
            f"{seeds_meeting(name, 'freq_monotonic')}, trained levels within 5 % "
            f"{seeds_meeting(name, 'trained_within_tol')}, upright {seeds_meeting(name, 'upright')}")


# the paper's claim of this section, as SUMMARY.md's claims table shows it: per gait, the
# paper's reservoir (walking only; the paper names no gait) against the best other run
verdict = []
for g in sorted({r.experiment.gait for r in runs.values()}, reverse=True):
    paper_runs = [n for n in runs if runs[n].experiment.gait == g and cond_of[n] == "paper"]
    best = best_run(g)
    verdict.append({
        "claim": f"§3.2 the control input sets the {g} frequency after learning",
        "paper_setup": reading(paper_runs[0]) if paper_runs else "not run",
        "best_setup": reading(best) if best else "not run",
        "deviation": "—" if best is None else experiments.deviation(cond_of[best])
        + ("" if range_of[best] == "full" else f", range {range_of[best]}"),
        "figure": "figures/06_speed_control_curves.png"})
out["verdict"] = verdict
io.write_json(RES / "06_speed_control.json", out)
# the tidy table: one row per run (the condition), seed and test (the speed-control criteria of
# the seed); pandas: io.read_tidy("06_speed_control")
if len(summ):
    io.write_tidy(RES / "06_speed_control.csv", pd.concat(
        [r.summary.assign(condition=name, test="speed_control") for name, r in runs.items()
         if len(r.summary)], ignore_index=True))
