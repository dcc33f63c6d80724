# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 03 · The spiking population reservoir (paper §2.3–2.4)
#
# The brain of the paper is a reservoir of 300 populations of 40 leaky integrate-and-fire
# neurons (NEST's `iaf_psc_exp`, Table 2) on a 3 × 3-layer grid, excitatory populations
# connected with probability 0.3 exp(−D²) and one shared random weight per population pair,
# inhibition inside each population, strong white-noise currents on every neuron, four
# sensor populations driven by a DC proportional to the knee sensors, and one *monitor
# neuron* per population (a non-spiking leaky integrator, Table 3) whose membrane potential
# is the reservoir state that FORCE learning reads every 20 ms.
#
# Our implementation is `tigrillo_lib.snn`: the neuron in torch with NEST's exact-integration
# propagators and update order (`lif.py`), the reservoir and a fused C++ window kernel with a
# bit-identical pure-torch fallback (`reservoir.py`). `tests/test_nest_equivalence.py` shows
# that, on the same connectivity, NEST 3.10 gives the same spike steps and V to 1e-9 mV
# (h = 1 and 0.1 ms) and, with noise, the same rates and CVs. This notebook shows the
# structure, how populations respond to their input, a raster with monitor traces (the
# paper's monitor-neuron figure) and what the noise does.
#
# **Choices and disagreements** (also in `ReservoirConfig`'s docstrings):
#
# - 32 excitatory + 8 inhibitory neurons per population (ratio 1 : 4, paper); neurons start at
#   V = −65 mV (PyNN's default), monitors too (E_L = 0 for monitors, so they start 65 mV low
#   and relax with τ_m = 30 ms: skip the first ~150 ms).
# - Inter-population connections exclude a population onto itself ("inter"), drawn as
#   independent Bernoulli trials per neuron pair (PyNN's `FixedProbabilityConnector`).
# - `w_res`: a P × P standard-normal matrix, diagonal zeroed, rescaled so that *its* spectral
#   radius is 1.15 (the population weight matrix, as the authors' code; not the neuron-level
#   matrix, which also carries probabilities and neuron counts). w_res[i, j] nA is the weight
#   of every synapse j → i; negative weights are inhibitory currents (NEST routes by sign).
# - Delays: 100 ms between populations (paper; the code's template used uniform 1–10 ms:
#   `inter_delay_ms=(1.0, 10.0)`); inside a population, to the monitors and from the sensors
#   one resolution step (NEST's/PyNN's minimum delay, PyNN's default when none is given; the
#   paper gives none).
# - Noise: N(0, 2 nA) redrawn every 1 ms on every neuron of the reservoir, sensor and control
#   populations (paper "all neurons"); the code fed only excitatory and sensor neurons:
#   `noise_on="excitatory_and_sensors"`. Our noise is a counter-based stream (a pure function
#   of seed, step and neuron), so batches, window cuts and thread counts never change a run.
# - Sensor DC 0.04 nA per unit of processed sensor value enters like a `dc_generator`: the
#   value held for a 20 ms window reaches V from the window's second step (NEST's i_0 path).
# - Sensor populations: 32 excitatory neurons, Table-2 parameters, each → every reservoir
#   excitatory neuron with p = 0.1 and weight w_in[i, s] ~ N(0, 1) nA (code).

# %% tags=["parameters"]
smoke = False          # small, fast run (CI)
seed = 0
figures_dir = "figures"        # relative to the repo root
results_dir = "data/results"

# %%
from tigrillo_lib.infra import notebook

FIG, RES = notebook.setup(figures_dir, results_dir)

import dataclasses

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from tigrillo_lib import plots
from tigrillo_lib.infra import io
from tigrillo_lib.snn import Reservoir, ReservoirConfig, analysis, positions
from tigrillo_lib.snn.reservoir import load_kernel

CFG = ReservoirConfig(n_populations=27) if smoke else ReservoirConfig()
RATE_MS = 300.0 if smoke else 1000.0
EXAMPLE_MS = 600.0 if smoke else 2000.0
RECORD_MS = 400.0 if smoke else 1000.0
VALUES = np.linspace(0, 20, 6) if smoke else np.linspace(0, 25, 11)
print("C++ kernel:", "yes" if load_kernel() is not None else "no (torch path)")
metrics: dict = {"config": {"n_populations": CFG.n_populations, "neurons_per_population": CFG.neurons_per_population,
                            "h_ms": CFG.h_ms, "seed": seed, "smoke": smoke}}

# %% [markdown]
# ## Structure: the grid, connection probability vs distance, degrees

# %%
net = Reservoir.build(CFG, seed)
conn = net.connectivity[0]
pos = positions(CFG.n_populations)
prob = analysis.connection_probability_by_distance(conn, CFG)
deg = analysis.degrees(conn, CFG)
exc = deg["exc"]
radius = float(np.max(np.abs(np.linalg.eigvals(conn.w_res))))
kinds, counts = np.unique(conn.kind, return_counts=True)
metrics["structure"] = {
    "n_neurons": int(net.layout.n), "n_synapses": int(len(conn.pre)),
    "synapses_by_kind": {conn.KINDS[k]: int(c) for k, c in zip(kinds, counts, strict=True)},
    "spectral_radius_w_res": radius,
    "mean_inter_in_degree_exc": float(deg["in_inter"][exc].mean()),
    "mean_inter_out_degree_exc": float(deg["out_inter"][exc].mean()),
    "p_by_d2": {int(d): {"empirical": float(e), "expected": float(x)}
                for d, e, x in zip(prob["d2"][:6], prob["p_empirical"][:6], prob["p_expected"][:6], strict=True)},
}
print(metrics["structure"])

fig = plt.figure(figsize=(13, 4))
ax = fig.add_subplot(1, 3, 1, projection="3d")
show = min(CFG.n_populations, 45)
w_abs = np.abs(conn.w_res)
ax.scatter(pos[:show, 0], pos[:show, 1], pos[:show, 2], c=pos[:show, 2], cmap="viridis", s=30)
for i in range(show):
    for j in range(show):
        d2 = ((pos[i] - pos[j]) ** 2).sum()
        if i != j and d2 == 1 and w_abs[i, j] > 0.15:
            ax.plot(*zip(pos[j], pos[i], strict=True), color="k", alpha=0.15, lw=0.5)
ax.set(xlabel="x", ylabel="y", zlabel="z (layer)", title=f"populations 0-{show - 1} on the grid")
ax = fig.add_subplot(1, 3, 2)
ax.semilogy(prob["distance"], prob["p_expected"], "k-", label="0.3 exp(-D²)")
ok = prob["n_synapses"] > 0
ax.semilogy(prob["distance"][ok], prob["p_empirical"][ok], "o", color="C1", label="drawn")
ax.set(xlabel="grid distance D", ylabel="P(connect) E→E", title="inter-population connectivity")
ax.legend()
ax = fig.add_subplot(1, 3, 3)
ax.hist(deg["in_inter"][exc], bins=30, alpha=0.6, label="in (from other populations)")
ax.hist(deg["out_inter"][exc], bins=30, alpha=0.6, label="out (to other populations)")
ax.set(xlabel="degree of an excitatory neuron", ylabel="neurons", title="inter-population degrees")
ax.legend()
fig.tight_layout()
plots.savefig(fig, FIG / "03_structure.png")

# %% [markdown]
# Border populations (top and bottom layer, grid edges) have fewer neighbours, which widens
# the degree distributions. Intra-population E→I / I→E degrees are Binomial(8, 0.1) /
# Binomial(32, 0.1); every excitatory neuron also feeds its monitor.

# %% [markdown]
# ## Population responses: rate vs DC input, monitor V vs input
#
# One network (batch elements are copies, same seed), the same value on all four sensors,
# held for `RATE_MS` after 200 ms of warm-up. The noiseless sensor neuron follows the LIF rate
# curve 1 / (t_ref + τ_m ln((V∞ − V_reset)/(V∞ − V_th))) above rheobase (100 pA); the noise
# makes the population respond, graded, already below it.

# %%
rc_noise = analysis.rate_curve(CFG, seed, VALUES, RATE_MS)
rc_quiet = analysis.rate_curve(dataclasses.replace(CFG, noise_sd_pA=0.0), seed, VALUES, RATE_MS)
i = rc_noise["dc_pA"]
v_inf = i * 30.0 / 200.0
with np.errstate(divide="ignore", invalid="ignore"):
    lif_rate = np.where(v_inf > 15.0, 1000.0 / (2.0 + 30.0 * np.log((v_inf + 10.0) / (v_inf - 15.0))), 0.0)
fig, axs = plt.subplots(1, 3, figsize=(13, 3.8))
axs[0].plot(i, rc_noise["sensor_rate_hz"], "o-", label="sensor pop., noise")
axs[0].plot(i, rc_quiet["sensor_rate_hz"], "s--", label="sensor pop., no noise")
axs[0].plot(i, lif_rate, "k:", label="LIF closed form")
axs[0].set(xlabel="sensor DC (pA)", ylabel="rate (Hz)", title="sensor population")
axs[0].legend(fontsize=8)
axs[1].plot(i, rc_noise["exc_rate_hz"], "o-", label="E, noise")
axs[1].plot(i, rc_noise["inh_rate_hz"], "^-", label="I, noise")
axs[1].plot(i, rc_quiet["exc_rate_hz"], "s--", label="E, no noise")
axs[1].plot(i, rc_quiet["inh_rate_hz"], "v--", label="I, no noise")
axs[1].set(xlabel="sensor DC (pA)", ylabel="mean rate (Hz)", title="reservoir neurons")
axs[1].legend(fontsize=8)
axs[2].errorbar(i, rc_noise["monitor_mean_mV"], yerr=rc_noise["monitor_sd_mV"], fmt="o-", label="noise")
axs[2].errorbar(i, rc_quiet["monitor_mean_mV"], yerr=rc_quiet["monitor_sd_mV"], fmt="s--", label="no noise")
axs[2].set(xlabel="sensor DC (pA)", ylabel="monitor V (mV), mean ± SD in time", title="monitor neurons")
axs[2].legend(fontsize=8)
fig.tight_layout()
plots.savefig(fig, FIG / "03_population_response.png")
metrics["rate_curve"] = {
    "dc_pA": i.tolist(),
    "sensor_rate_hz_noise": rc_noise["sensor_rate_hz"].tolist(),
    "sensor_rate_hz_no_noise": rc_quiet["sensor_rate_hz"].tolist(),
    "lif_closed_form_hz": lif_rate.tolist(),
    "exc_rate_hz_noise": rc_noise["exc_rate_hz"].tolist(),
    "exc_rate_hz_no_noise": rc_quiet["exc_rate_hz"].tolist(),
    "monitor_mean_mV_noise": rc_noise["monitor_mean_mV"].tolist(),
}

# %% [markdown]
# ## A raster and monitor traces (the paper's monitor-neuron figure)
#
# Sensors driven by four phase-shifted sines at 1.44 Hz (value 0.5 ± 1, the order of the
# processed knee signals), DC held per 20 ms window as in the closed loop.

# %%
ex = analysis.example_run(CFG, seed, EXAMPLE_MS, RECORD_MS)
sp = ex["spikes_step_neuron"]
h = CFG.h_ms
npp = CFG.neurons_per_population
show_pops = list(range(min(6, CFG.n_populations)))
fig, axs = plt.subplots(3, 1, figsize=(11, 8), sharex=True, gridspec_kw={"height_ratios": [1, 2.5, 2]})
t_win = ex["t_window_ms"]
sel = t_win > EXAMPLE_MS - RECORD_MS
for s in range(CFG.n_sensors):
    axs[0].step(t_win[sel], ex["sensor_values"][sel, s], where="post", color=plots.LEG_COLORS[plots.LEGS[s]],
                label=plots.LEGS[s])
axs[0].set(ylabel="sensor value")
axs[0].legend(ncol=4, fontsize=8)
lo, hi = 0, len(show_pops) * npp
m = (sp[:, 1] >= lo) & (sp[:, 1] < hi)
sens0 = ex["layout"]["sensor_start"]
ms = (sp[:, 1] >= sens0) & (sp[:, 1] < sens0 + CFG.n_sensors * CFG.neurons_per_input)
t_sp = (sp[:, 0] + 1) * h
inh = (sp[:, 1] % npp) >= CFG.n_exc
axs[1].scatter(t_sp[m & ~inh], sp[m & ~inh, 1], s=1, color="C0", label="excitatory")
axs[1].scatter(t_sp[m & inh], sp[m & inh, 1], s=1, color="C3", label="inhibitory")
axs[1].scatter(t_sp[ms], sp[ms, 1] - sens0 + hi + 10, s=1, color="C2", label="sensor populations")
axs[1].set(ylabel="neuron", title=f"raster: populations {show_pops[0]}-{show_pops[-1]} and the sensors")
axs[1].legend(markerscale=6, fontsize=8, loc="upper right")
tt = (ex["trace_t0_step"] + np.arange(ex["monitor_trace_mV"].shape[0]) + 1) * h
for p in show_pops:
    axs[2].plot(tt, ex["monitor_trace_mV"][:, p], lw=0.8, label=f"pop {p}")
axs[2].set(xlabel="time (ms)", ylabel="monitor V (mV)")
axs[2].legend(ncol=6, fontsize=8)
fig.tight_layout()
plots.savefig(fig, FIG / "03_raster_monitors.png")
mon = ex["monitor_mV"][round(200 / 20):]
metrics["example_run"] = {
    "monitor_mean_mV": float(mon.mean()), "monitor_sd_over_time_mV": float(mon.std(0).mean()),
    "monitor_range_mV": [float(mon.min()), float(mon.max())],
    "exc_rate_hz": float(((sp[:, 1] < CFG.n_populations * npp) & ((sp[:, 1] % npp) < CFG.n_exc)).sum()
                         / (CFG.n_populations * CFG.n_exc * RECORD_MS / 1000.0)),
}
print(metrics["example_run"])

# %% [markdown]
# ## What the noise does
#
# Without noise a population is a set of near-identical deterministic neurons: a sensor
# population is silent below rheobase (100 pA, i.e. sensor value 2.5) and then follows the
# LIF curve (at h = 1 ms slightly below the continuous closed form, since every threshold
# crossing waits for the next grid point); the reservoir is silent without input. The 2 nA
# noise (ΔV of ~10 mV per ms) makes every neuron fire irregularly (ISI CV about 1, see
# `tests/test_nest_equivalence.py`): the sensor populations respond, graded, over the whole
# input range including zero and negative values, and the reservoir runs at a spontaneous
# ~25–30 Hz that the sensors modulate (the paper's "important in maintaining a responsive
# population"). The price: the reservoir state is noisy, and the sensor drive modulates the
# noise-driven rates only by a few Hz (figure above). Below: monitor traces of
# the same network and input with and without noise.

# %%
ex_q = analysis.example_run(dataclasses.replace(CFG, noise_sd_pA=0.0), seed, EXAMPLE_MS, RECORD_MS)
fig, axs = plt.subplots(1, 2, figsize=(12, 3.5), sharey=False)
for ax, e, name in ((axs[0], ex, "noise 2 nA"), (axs[1], ex_q, "no noise")):
    t_ms = e["t_window_ms"]
    for p in show_pops:
        ax.plot(t_ms, e["monitor_mV"][:, p], lw=0.8)
    ax.set(xlabel="time (ms)", ylabel="monitor V (mV, every 20 ms)", title=name)
fig.tight_layout()
plots.savefig(fig, FIG / "03_noise.png")
mq = ex_q["monitor_mV"][round(200 / 20):]
metrics["noise"] = {
    "monitor_sd_over_time_mV_noise": float(mon.std(0).mean()),
    "monitor_sd_over_time_mV_no_noise": float(mq.std(0).mean()),
    "active_populations_noise": int((mon.std(0) > 0.1).sum()),
    "active_populations_no_noise": int((mq.std(0) > 0.1).sum()),
}
print(metrics["noise"])

# %% [markdown]
# ## Three reservoirs: the paper's tables, the authors' script, and the tuned deviation
#
# The reservoir above is the preset `paper` (the paper's tables, SPEC §3). The authors' brain
# script overrides several of those numbers before it builds its network (SPEC §3b): an
# inter-population length scale of 6.15 grid units (p = 0.3 exp(−(D/6.15)²), some 780
# inter-population synapses per excitatory neuron instead of about 25), spectral radius 4.13,
# E→E inside each population (p 0.59, +0.1 nA), E→I / I→E at p 0.03 / 0.01, one 1–10 ms delay
# per population pair, monitors with τ_m = 80 ms, noise on excitatory and sensor neurons only,
# and a fifth, noise-only input population. That is the preset `code`. The preset `tuned` is
# our stated deviation from `paper` (noise 0.2 nA, sensor DC ×10, inter-population synapses
# ×10), chosen before the authors' network was read.
#
# For each: the drawn in-degree from other populations against the formula's expectation
# (Σ_j p_ij · n_exc over the other populations j, averaged over the neurons), and the state it
# carries when driven as the closed loop drives it: the sensor values of the walk's target
# played open loop on the body (`experiments.open_loop_drive`), one 20 ms window a step
# (`analysis.state_quality`): the held-out R² of a ridge read of the taught targets from the
# monitors (trained on the first 60 % of the steps), the same read from the sensor values
# alone (a state no better than its input is no reservoir), how well each sensor population's
# rate follows its sensor value (R² per window), and a linear-response estimate of the
# population-rate coupling (`analysis.effective_coupling`: its spectral radius; well below 1,
# little recurrence and so little memory).

# %%
from tigrillo_lib import experiments

PRESETS = ("paper", "code", "tuned")
DRIVE_S = 8.0 if smoke else 40.0
drive = experiments.open_loop_drive("walking", duration_s=DRIVE_S)
preset_rows = []
for name in PRESETS:
    pcfg = experiments.reservoir_preset(name, n_populations=CFG.n_populations)
    pconn = Reservoir.build(pcfg, seed).connectivity[0]
    pdeg = analysis.degrees(pconn, pcfg)
    sq = analysis.state_quality(pcfg, seed, drive["sensor_values"], drive["targets"],
                                warmup_steps=25 if smoke else 50)
    ec = analysis.effective_coupling(pcfg, seed, duration_ms=500.0 if smoke else 2000.0)
    preset_rows.append({
        "preset": name, "n_synapses": int(len(pconn.pre)),
        "inter_in_degree_exc": float(pdeg["in_inter"][pdeg["exc"]].mean()),
        "inter_in_degree_expected": analysis.expected_inter_in_degree(pcfg),
        "exc_rate_hz": sq["exc_rate_hz"], "sensor_rate_hz": sq["sensor_rate_hz"],
        "sensor_rate_r2_mean": float(np.nanmean(sq["sensor_rate_r2"])),
        "monitor_r2_held_out": sq["monitor"]["test_r2_mean"],
        "monitor_r2_train": sq["monitor"]["train_r2_mean"],
        "sensors_only_r2_held_out": sq["sensors"]["test_r2_mean"],
        "coupling_radius": ec["radius"]})
presets_table = pd.DataFrame(preset_rows)
metrics["presets"] = io.records(presets_table)
presets_table

# %%
fig, axs = plt.subplots(1, 3, figsize=(13, 3.6))
xs = np.arange(len(PRESETS))
axs[0].bar(xs - 0.2, presets_table["monitor_r2_held_out"], 0.4, label="from the monitors")
axs[0].bar(xs + 0.2, presets_table["sensors_only_r2_held_out"], 0.4, label="from the sensor values")
axs[0].set(xticks=xs, xticklabels=PRESETS, ylabel="held-out R² of the targets",
           title="the state read for the targets")
axs[0].axhline(0, color="k", lw=0.6)
axs[0].legend(fontsize=8)
axs[1].bar(xs, presets_table["sensor_rate_r2_mean"])
axs[1].set(xticks=xs, xticklabels=PRESETS, ylabel="R² (mean of 4 populations)",
           title="sensor population rate on its value")
axs[2].bar(xs, presets_table["coupling_radius"])
axs[2].axhline(1, color="k", ls="--", lw=0.8)
axs[2].set(xticks=xs, xticklabels=PRESETS, ylabel="spectral radius",
           title="effective rate coupling (linear response)")
fig.tight_layout()
plots.savefig(fig, FIG / "03_presets.png")

# %% [markdown]
# Measured (seed 0, the walk's 40 s drive): the `code` network has the in-degree of SPEC §3b
# (777 synapses from other populations per excitatory neuron against 778 from the formula;
# 7.8 M synapses in all), fires at 46 Hz driven, and its population coupling is some 30 times
# the paper's (radius 0.93 against 0.03; SPEC §3b's estimate: about 0.8). **Yet it carries no
# more of the targets than the paper's network**: a ridge read of the monitors scores a
# held-out R² of 0.15 (0.12 with `paper`, both fitting the training steps at 0.8-0.9: the
# state varies, but not with the gait), below a read of the four sensor values themselves
# (0.87); its sensor populations follow their sensor value as loosely as the paper's (rate
# R² 0.29 and 0.30), since the 2 nA noise and the 40 pA per unit sensor DC are the same. With
# `tuned` (a tenth of the noise, ten times the sensor DC) the sensor populations follow their
# input (R² 0.91) and the monitors carry the targets better than the sensors do (0.95). So the
# authors' stronger coupling does not stand in for what `tuned` changes: the sensor drive is
# lost in the noise before any coupling can use it. (The estimate of `tuned`'s coupling is
# made at the operating point without the inter-population synapses, where its low noise
# leaves the network nearly silent, so it understates that network's coupling.) Notebooks 04
# and 05 learn with all three.

# %%
def state_reading(name):
    r = presets_table.set_index("preset").loc[name]
    return (f"{name}: held-out R² of the targets from the monitors {r['monitor_r2_held_out']:.2f} "
            f"(from the sensor values {r['sensors_only_r2_held_out']:.2f}); sensor-population "
            f"rate R² {r['sensor_rate_r2_mean']:.2f}")


# the paper's claims of this section, as SUMMARY.md's claims table shows them
metrics["verdict"] = [{
    "claim": "§2.3 sensor populations closely reflect the sensor stream; the reservoir holds "
             "a state of it",
    "paper_setup": state_reading("paper") + " | " + state_reading("code"),
    "best_setup": state_reading("tuned"),
    "deviation": "tuned: noise SD 0.2 nA (paper 2), sensor DC 0.4 nA per unit (paper 40 pA), "
                 "inter-population synapses x10",
    "figure": "figures/03_presets.png"}] if {"paper", "code", "tuned"} <= set(PRESETS) else []
io.write_json(RES / "03_neural_network.json", metrics)
# the tidy table: one row per preset (the condition), seed and test (its state quality and
# structure); pandas: io.read_tidy("03_neural_network")
io.write_tidy(RES / "03_neural_network.csv", presets_table.rename(columns={"preset": "condition"})
              .assign(seed=seed, test="state_quality"))
