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
# # 04 · Gradual FORCE learning through the body (paper §2.5)
#
# Four readout neurons are trained online with recursive least squares (FORCE, Sussillo &
# Abbott 2009) to reproduce the walking gait's four hip signals from the reservoir state, the
# monitor neurons' membrane potentials. The body is in the loop from the start: every 20 ms the
# body and the network each advance 20 ms, the knee angles feed the sensor populations, and
# the motor command mixes the readout with the noisy teacher (`tigrillo_lib.loop`):
#
# - **open loop** (40 s): F = 0, the motors follow the teacher, RLS learns;
# - **mixing** (40 s): F ramps linearly 0 → 0.95, RLS learns;
# - **closed loop**: F = 1, RLS off, the readout drives the hips alone.
#
# **Choices and disagreements** (SPEC §4; also in `tigrillo_lib/force.py`, `sensors.py`,
# `loop.py`):
#
# - alpha = 50 (paper); the authors' code used 10 (`RLSConfig(alpha=10)`, an ablation in
#   notebook 08). P(0) = I/alpha, the error taken before the update, P in float64.
# - Initial readout weights 0.1·N(0, 1) (code). With monitor potentials of several hundred mV
#   the untrained readout is far off; it does not matter while F = 0, so the divergence check
#   only bounds the readout (|y| ≤ 360°) once it drives the motors.
# - Teacher = target + N(0, 2 deg²) (variance 2 deg², our reading of SPEC), only while learning.
# - Sensor path: (angle − 5)/25 → causal Butterworth (order 3, 3 Hz at 50 Hz) → front
#   (x − 0.2)·3, hind 2x → impulse noise while learning. The authors re-filtered a sliding
#   15-sample window; we stream the filter (SPEC's choice).
# - The command set at t_k acts on the body during [t_k, t_k + 20 ms) while the network runs
#   on the sensors read at t_k: one loop step of latency each way, as on the NRP.

# %% [markdown]
# **Three presets.** Every run is made three times (`experiments.PRESETS`, notebook 03):
# `paper`, SPEC §3's numbers literally (noise SD 2 nA redrawn every ms, sensor DC 0.04 nA per
# unit, inter-population synapses of w_res nA); `code`, the network and loop of the authors'
# brain script (SPEC §3b; its reservoir some 30 times more strongly coupled, alpha 10, teacher
# SD 2°, the command after the RLS update); and `tuned`, a stated deviation (noise SD 0.2 nA,
# sensor DC 0.4 nA per unit, inter-population synapses of 10·w_res nA). Measured in notebook
# 03, the monitors of `paper` and `code` predict the targets with a held-out R² of 0.12 and
# 0.15 (the sensor values alone: 0.87): the 2 nA noise swamps the 40 pA per unit sensor
# drive in both. With `tuned` the R² is 0.95. The paper's "SD 2" has no unit and it gives no
# inter-population weight; the tuned values are the ones at which its own claims (sensor
# populations that "closely reflect the sensor stream", a reservoir with memory) hold.
#
# Measured here (walking, seed 0, 40 s + 40 s): `code` fits its teacher best while the
# motors follow the teacher (RMS error 12° open loop, `paper` 45°, `tuned` 26°; alpha 10 and
# a state of many varying dimensions fit the training steps, as notebook 03's training R² of
# 0.9 does), but run free its readout is 16 % off the target's frequency and the robot falls,
# as with `paper` (20 % off, falls); with `tuned` the frequency comes within 1.5 % and the
# robot stays up (notebook 05 gives every criterion over 5 seeds and both gaits).

# %% tags=["parameters"]
smoke = False
seed = 0
gait = "walking"
n_populations = 300
reservoir_presets = ["paper", "code", "tuned"]  # experiments.PRESETS, each run and compared
open_loop_s = 40.0
ramp_s = 40.0
test_s = 30.0
figures_dir = "figures"
results_dir = "data/results"

# %%
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from tigrillo_lib import experiments, plots
from tigrillo_lib.infra import io, notebook

FIG, RES = notebook.setup(figures_dir, results_dir)
if smoke:  # a small reservoir and short phases: the code path, not the science
    n_populations, open_loop_s, ramp_s, test_s = 30, 4.0, 4.0, 10.0

runs = {}
for preset in reservoir_presets:
    exp = experiments.GaitExperiment(
        gait=gait,
        loop=experiments.preset_loop(
            preset, experiments.reservoir_preset(preset, n_populations=n_populations)),
        open_loop_s=open_loop_s, ramp_s=ramp_s, test_s=test_s,
        disturbances=(), sensors_cut_test=False,
    )
    runs[preset] = experiments.cached_train_and_test(exp, [seed])
    print(preset, runs[preset].status,
          {k: round(v, 1) for k, v in runs[preset].timing.items()})

# %% [markdown]
# ## Error and weights during learning
#
# The error is the readout (before each update) minus the target, RMS over the four legs and
# smoothed over one gait cycle; the weight norm is ‖w‖ over all populations and legs. One
# line per reservoir preset (`experiments.RESERVOIR_PRESETS`: the SPEC's literal numbers, and
# the tuned deviation).

# %%
def leg_error(frame):
    return (frame[[f"readout_{leg}" for leg in plots.LEGS]].to_numpy()
            - frame[[f"target_{leg}" for leg in plots.LEGS]].to_numpy())


cycle = max(1, int(round(50 / 1.44)))
fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
first = next(iter(runs.values())).learning
for ax in axes:
    plots.shade_phases(ax, first)
for preset, r in runs.items():
    t = r.learning["time_s"].to_numpy()
    rms = np.sqrt((leg_error(r.learning) ** 2).mean(axis=1))
    axes[0].semilogy(t, pd.Series(rms).rolling(cycle, min_periods=1).mean(), lw=1.2,
                     label=preset)
    axes[1].plot(t, r.learning["w_norm"], lw=1.0, label=preset)
axes[0].set_ylabel("readout − target\nRMS (deg), 1-cycle mean")
axes[0].legend(fontsize=7, loc="upper right")
axes[1].set_ylabel("‖w‖")
axes[1].set_yscale("log")
axes[2].plot(first["time_s"], first["F"], color="k")
axes[2].set_ylabel("mixing F")
axes[2].set_xlabel("time (s)")
plots.savefig(fig, FIG / "04_learning_error_weights.png")

# %% [markdown]
# ## The phases: target, readout and command around each transition, per preset

# %%
windows = [("open loop", min(5.0, open_loop_s / 2)), ("start of mixing", open_loop_s + 1.0),
           ("end of mixing", open_loop_s + ramp_s - 3.0)]
fig, axes = plt.subplots(len(runs), len(windows) + 1, figsize=(11, 2.6 * len(runs)),
                         sharey=True, squeeze=False)
for row, (preset, r) in zip(axes, runs.items(), strict=True):
    learn, test = r.learning, r.test
    for ax, (name, t0) in zip(row, windows, strict=False):
        f = learn[(learn["time_s"] >= t0) & (learn["time_s"] < t0 + 2.0)]
        ax.plot(f["time_s"], f["target_FL"], "k", lw=1.2, label="target")
        ax.plot(f["time_s"], f["readout_FL"], color=plots.LEG_COLORS["FL"], label="readout")
        ax.plot(f["time_s"], f["command_FL"], "--", color="0.5", lw=0.8, label="command")
        ax.set_title(f"{preset}: {name} (F ≈ {f['F'].mean():.2f})", fontsize=8)
    f = test[test["time_s"] < test["time_s"].iloc[0] + 2.0] if len(test) else test
    if len(f):
        row[-1].plot(f["time_s"], f["target_FL"], "k", lw=1.2, label="target")
        row[-1].plot(f["time_s"], f["readout_FL"], color=plots.LEG_COLORS["FL"], label="readout")
    row[-1].set_title(f"{preset}: closed loop (F = 1)", fontsize=8)
    row[0].set_ylabel("front-left hip (deg)")
    row[0].set_ylim(-100, 100)
axes[0, 0].legend(fontsize=7)
for ax in axes[-1]:
    ax.set_xlabel("time (s)")
plots.savefig(fig, FIG / "04_learning_phases.png")

# %% [markdown]
# ## Measured

# %%
def phase_rms(r, name):
    m = (r.learning["phase"] == name).to_numpy()
    err = leg_error(r.learning)
    return float(np.sqrt(np.mean(err[m] ** 2))) if m.any() else float("nan")


summary = {"gait": gait, "seed": seed, "n_populations": n_populations, "smoke": smoke,
           "open_loop_s": open_loop_s, "ramp_s": ramp_s, "test_s": test_s, "runs": {}}
for preset, r in runs.items():
    m = r.metrics
    free = m[m["test"] == "free_run"].iloc[0].to_dict() if len(m) else {}
    t = r.learning["time_s"].to_numpy()
    err = leg_error(r.learning)
    summary["runs"][preset] = {
        "preset": experiments.PRESETS[preset].as_dict(), "alpha": r.experiment.loop.rls.alpha,
        "status": r.status,
        "rms_error_deg": {"open_loop": phase_rms(r, "open_loop"), "mixing": phase_rms(r, "mixing"),
                          "last_5_s_of_learning": float(np.sqrt(np.mean(err[t > t[-1] - 5] ** 2)))},
        "w_norm_end": float(r.learning["w_norm"].iloc[-1]),
        "free_run": {k: free.get(k) for k in ("freq_target_hz", "freq_readout_hz", "freq_err_rel",
                                              "nrmse", "phase_err_deg", "distance_m",
                                              "open_loop_distance_m", "distance_ratio",
                                              "upright_min")},
        "wall_s": r.timing,
    }


def learned(preset):
    v = summary["runs"].get(preset)
    if v is None:
        return f"{preset}: not run"
    fr, e = v["free_run"], v["rms_error_deg"]
    free = ("no free run" if fr.get("freq_err_rel") is None else
            f"free run {100 * fr['freq_err_rel']:.0f} % off in frequency, NRMSE {fr['nrmse']:.2f}, "
            f"{'upright' if (fr.get('upright_min') or 0) >= experiments.UPRIGHT_MIN else 'falls'}")
    return (f"{preset}: RMS error open loop {e['open_loop']:.0f}°, last 5 s of learning "
            f"{e['last_5_s_of_learning']:.0f}°; {free}")


# the paper's claim of this section, as SUMMARY.md's claims table shows it (seed 0 alone;
# notebook 05 gives the pass counts over 5 seeds)
summary["verdict"] = [{
    "claim": "§2.4 FORCE (RLS) learns the gait's motor signals through the body",
    "paper_setup": " | ".join(learned(p) for p in ("paper", "code") if p in runs),
    "best_setup": learned("tuned"),
    "deviation": "the tuned preset (notebook 03)",
    "figure": "figures/04_learning_error_weights.png"}]
io.write_json(RES / "04_force_learning.json", summary)
# the tidy table: one row per preset (the condition), seed and test (learning: its RMS errors;
# then each test of the learned controller); pandas: io.read_tidy("04_force_learning")
io.write_tidy(RES / "04_force_learning.csv", pd.concat(
    [pd.DataFrame([{"condition": p, "seed": seed, "test": "learning",
                    **{f"rms_error_deg_{k}": e for k, e in v["rms_error_deg"].items()},
                    "w_norm_end": v["w_norm_end"]} for p, v in summary["runs"].items()])]
    + [runs[p].metrics.assign(condition=p) for p in runs if len(runs[p].metrics)],
    ignore_index=True))
pd.DataFrame({p: {**v["rms_error_deg"], **v["free_run"]} for p, v in summary["runs"].items()})
