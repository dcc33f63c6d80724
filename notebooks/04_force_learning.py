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

# %% tags=["parameters"]
smoke = False
seed = 0
gait = "walking"
n_populations = 300
open_loop_s = 40.0
ramp_s = 40.0
test_s = 30.0
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import torch

from tigrillo_lib import experiments, io, paths, plots
from tigrillo_lib.loop import LoopConfig
from tigrillo_lib.snn.reservoir import ReservoirConfig

torch.set_num_threads(2)
FIG, RES = paths.resolve(figures_dir), paths.resolve(results_dir)
if smoke:  # a small reservoir and short phases: the code path, not the science
    n_populations, open_loop_s, ramp_s, test_s = 30, 4.0, 4.0, 10.0

exp = experiments.GaitExperiment(
    gait=gait,
    loop=LoopConfig(reservoir=ReservoirConfig(n_populations=n_populations)),
    open_loop_s=open_loop_s, ramp_s=ramp_s, test_s=test_s,
    disturbances=(), sensors_cut_test=False,
)
result = experiments.cached_train_and_test(exp, [seed])
learn, test = result.learning, result.test
print(result.status, {k: round(v, 1) for k, v in result.timing.items()})

# %% [markdown]
# ## Error and weights during learning
#
# The error is the readout (before each update) minus the target, RMS over the four legs and
# smoothed over one gait cycle; the weight norm is ‖w‖ over all populations and legs.

# %%
t = learn["time_s"].to_numpy()
err = learn[[f"readout_{leg}" for leg in plots.LEGS]].to_numpy() - \
    learn[[f"target_{leg}" for leg in plots.LEGS]].to_numpy()
rms = np.sqrt((err**2).mean(axis=1))
cycle = max(1, int(round(50 / 1.44)))
rms_smooth = pd.Series(rms).rolling(cycle, min_periods=1).mean().to_numpy()

fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
for ax in axes:
    plots.shade_phases(ax, learn)
axes[0].semilogy(t, rms, color="0.6", lw=0.5, label="per step")
axes[0].semilogy(t, rms_smooth, color="k", lw=1.2, label="one-cycle mean")
axes[0].set_ylabel("readout − target\nRMS (deg)")
axes[0].legend(fontsize=7, loc="upper right")
axes[1].plot(t, learn["w_norm"], color="tab:purple")
axes[1].set_ylabel("‖w‖")
axes[2].plot(t, learn["F"], color="k")
axes[2].set_ylabel("mixing F")
axes[2].set_xlabel("time (s)")
plots.savefig(fig, FIG / "04_learning_error_weights.png")

# %% [markdown]
# ## The phases: target, readout and command around each transition

# %%
t_end = float(t[-1])
windows = [("open loop", min(5.0, open_loop_s / 2)), ("start of mixing", open_loop_s + 1.0),
           ("end of mixing", open_loop_s + ramp_s - 3.0)]
fig, axes = plt.subplots(1, len(windows) + 1, figsize=(11, 2.8), sharey=True)
for ax, (name, t0) in zip(axes, windows, strict=False):
    f = learn[(learn["time_s"] >= t0) & (learn["time_s"] < t0 + 2.0)]
    ax.plot(f["time_s"], f["target_FL"], "k", lw=1.2, label="target")
    ax.plot(f["time_s"], f["readout_FL"], color=plots.LEG_COLORS["FL"], label="readout")
    ax.plot(f["time_s"], f["command_FL"], "--", color="0.5", lw=0.8, label="command")
    ax.set_title(f"{name} (F ≈ {f['F'].mean():.2f})", fontsize=8)
    ax.set_xlabel("time (s)")
f = test[test["time_s"] < test["time_s"].iloc[0] + 2.0] if len(test) else test
ax = axes[-1]
if len(f):
    ax.plot(f["time_s"], f["target_FL"], "k", lw=1.2, label="target")
    ax.plot(f["time_s"], f["readout_FL"], color=plots.LEG_COLORS["FL"], label="readout")
ax.set_title("closed loop (F = 1)", fontsize=8)
ax.set_xlabel("time (s)")
axes[0].set_ylabel("front-left hip (deg)")
axes[0].set_ylim(-100, 100)
axes[0].legend(fontsize=7)
plots.savefig(fig, FIG / "04_learning_phases.png")

# %% [markdown]
# ## Measured

# %%
def phase_rms(name):
    m = learn["phase"] == name
    return float(np.sqrt(np.mean(err[m.to_numpy()] ** 2))) if m.any() else float("nan")


m = result.metrics
free = m[m["test"] == "free_run"].iloc[0].to_dict() if len(m) else {}
summary = {
    "gait": gait, "seed": seed, "n_populations": n_populations, "alpha": exp.loop.rls.alpha,
    "open_loop_s": open_loop_s, "ramp_s": ramp_s, "test_s": test_s, "smoke": smoke,
    "status": result.status,
    "rms_error_deg": {"open_loop": phase_rms("open_loop"), "mixing": phase_rms("mixing"),
                      "last_5_s_of_learning": float(np.sqrt(np.mean(err[t > t_end - 5] ** 2)))},
    "w_norm_end": float(learn["w_norm"].iloc[-1]),
    "free_run": {k: free.get(k) for k in ("freq_target_hz", "freq_readout_hz", "freq_err_rel",
                                          "nrmse", "phase_err_deg", "distance_m",
                                          "distance_ratio", "upright_min")},
    "wall_s": result.timing,
}
io.write_json(RES / "04_force_learning.json", summary)
pd.Series({**summary["rms_error_deg"], **summary["free_run"]})
