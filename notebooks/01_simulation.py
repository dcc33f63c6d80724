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
# # 01 · The simulated Tigrillo (paper §2.1)
#
# The paper's robot model is a "parametrized stick and box model that mimics the weight
# distribution and physics of the physical robot", simulated in Gazebo/ODE. We rebuilt it as
# our own MJCF (`tigrillo_lib/body/ugent_tigrillo/`, with its model card) from the numbers of the authors' SDF
# (SPEC §1) and wrapped it as a dm_control domain (`tigrillo_lib.body`). This notebook shows
# the model, compares its masses and sizes with the paper model, measures the passive knee
# response (a drop test) and shows what a controller sees from the four knee sensors while the
# hips follow a sine.
#
# **Choices and disagreements** (also in the module docstrings):
#
# - Frames: forward is +x (dm_control); the SDF had forward +y.
# - Knees: joint angle 0 is the SDF's rest pose (the sensor adds 33.807°), which is also the
#   spring reference. The SDF's lower knee stops (0.270–0.395 rad) lie *above* that rest
#   angle, so an unloaded knee rests on its stop with a preload; keyframe `home` puts the knees
#   there (sensor 49.3°, 56.4°, 49.4°, 53.9°).
# - Foot friction 1.5 (Gazebo: mu = 15000, which MuJoCo's pyramid cone cannot mean); feet win
#   every contact through `priority`.
# - Hip servos: MuJoCo `position` actuators, kp 50 N·m/rad (Gazebo PID p = 50), damping ratio 1
#   (ours), force limit 5 N·m (ours; the real RX-24F stalls near 2.6 N·m but the model's legs
#   are four times heavier than the real ones).
# - Joint-limit and contact softness: time constant 5 ms, impedance 0.95 (MuJoCo's default
#   softness is mass-normalised and let the light real-robot tibias sink 7° through their
#   stops). Integrator `implicitfast`, step 1 ms, gravity 9.81.
# - Real-robot masses (0.95 kg in all) are a variant: body boxes and servos as in the model,
#   femur and tibia scaled by one factor (0.078). The default is the paper model (3.915 kg).

# %% tags=["parameters"]
smoke = False
seed = 0  # the walk task's initial-state perturbation in the sine test
figures_dir = "figures"
results_dir = "data/results"

# %%
import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is imported

import math

import matplotlib.pyplot as plt
import mujoco
import numpy as np
import pandas as pd

from tigrillo_lib import plots
from tigrillo_lib.body import tigrillo as T
from tigrillo_lib.infra import io, notebook

FIG, RES = notebook.setup(figures_dir, results_dir)
metrics: dict = {}
DROP_S = 1.0 if smoke else 3.0
SINE_S = 3.0 if smoke else 10.0
IMAGE_PX = (240, 320) if smoke else (480, 640)

# %% [markdown]
# ## The model from two (three) cameras
#
# `side` tracks the torso's centre of mass, `overview` is fixed and looks at the torso, `back`
# follows the torso from behind. The robot stands in keyframe `home` after 2 s of settling with
# the hips held at 0.

# %%
physics = T.physics_from_variant()
physics.set_hip_targets_deg(np.zeros(4))
physics.step(2000)
h, w = IMAGE_PX
fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
for ax, cam in zip(axes, ("side", "overview", "back"), strict=True):
    ax.imshow(physics.render(height=h, width=w, camera_id=cam))
    ax.set_title(f"camera '{cam}'")
    ax.axis("off")
plots.savefig(fig, FIG / "01_model_views.png")
fig

# %% [markdown]
# ## Masses and sizes: our compiled model beside the paper model (SPEC §1)
#
# Computed from the compiled `MjModel` (`body_mass`, `geom_size`); sizes are full extents in
# the SPEC's order width (lateral) x length (forward) x height, and for cylinders radius and
# length.

# %%
SPEC_TABLE = [  # part, geom, size (m) as in SPEC §1, mass (kg)
    ("body front box", "front_box", (0.14, 0.08, 0.03), 0.30),
    ("body middle plate", "middle_plate", (0.05, 0.08, 0.0025), 0.03),
    ("body hind box", "hind_box", (0.09, 0.06, 0.025), 0.10),
    ("servo box (x4)", "FL_servo", (0.036, 0.036, 0.0506), 0.067),
    ("femur (x4)", "FL_femur", (0.004, 0.07), 0.352),
    ("tibia (x4)", "FL_tibia", (0.004, 0.09), 0.452),
    ("foot sphere (x4)", "FL_foot", (0.006,), 0.0),
]


def geom_extent(model, name):
    g = model.geom(name)
    if g.type[0] == mujoco.mjtGeom.mjGEOM_BOX:
        hx, hy, hz = g.size
        return (2 * hy, 2 * hx, 2 * hz)  # width (y), length (x), height (z)
    if g.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return (g.size[0], 2 * g.size[1])
    return (g.size[0],)


def geom_masses(variant=None):
    """Each geom's mass as the model declares it (MjSpec of make_model's XML)."""
    spec = mujoco.MjSpec.from_string(T.make_model(variant))
    return {g.name: float(g.mass) for g in spec.geoms if g.name != "floor"}


base_model = T.model_from_variant()
real_model = T.model_from_variant(mass_model="real_robot")
base_geoms, real_geoms = geom_masses(), geom_masses({"mass_model": "real_robot"})
# The compiled bodies carry exactly the declared geom masses.
for m_, g_ in ((base_model, base_geoms), (real_model, real_geoms)):
    for b in range(1, m_.nbody):
        body = m_.body(b)
        declared = sum(v for k, v in g_.items() if m_.geom(k).bodyid[0] == b)
        assert abs(body.mass[0] - declared) < 1e-9, body.name
rows = []
for part, geom, size, mass in SPEC_TABLE:
    rows.append({
        "part": part, "SPEC size (m)": " x ".join(f"{v:g}" for v in size),
        "our size (m)": " x ".join(f"{v:.4g}" for v in geom_extent(base_model, geom)),
        "SPEC mass (kg)": mass, "our mass (kg)": base_geoms[geom],
        "real-robot variant (kg)": real_geoms[geom],
    })
torso_spec = 0.30 + 0.03 + 0.10 + 4 * 0.067
rows.append({"part": "torso = boxes + 4 servos (one rigid body)", "SPEC size (m)": "",
             "our size (m)": "", "SPEC mass (kg)": torso_spec,
             "our mass (kg)": float(base_model.body("torso").mass[0]),
             "real-robot variant (kg)": float(real_model.body("torso").mass[0])})
rows.append({"part": "total", "SPEC size (m)": "", "our size (m)": "",
             "SPEC mass (kg)": torso_spec + 4 * (0.352 + 0.452),
             "our mass (kg)": float(base_model.body_mass.sum()),
             "real-robot variant (kg)": float(real_model.body_mass.sum())})
mass_table = pd.DataFrame(rows).set_index("part")
metrics["mass_kg"] = {"paper_model": round(float(base_model.body_mass.sum()), 4),
                      "real_robot_variant": round(float(real_model.body_mass.sum()), 4)}
mass_table

# %% [markdown]
# Part masses are the geoms' declared masses (`MjSpec`); the compiled `body_mass` of every
# body equals the sum of its geoms' (checked above): the boxes and servos sit together in the
# torso body (the SDF's fixed joints make them one rigid body). Femur and tibia inertias equal
# the SDF's to 1e-6 (tested in `tests/test_body.py`).
#
# The standing pose: with the hips at 0 the default body settles with its torso at the height
# below, pitched nose-up because the forward-slanting tibias put the feet ahead of the hips and
# the centre of mass over the hind feet (hind feet carry about 70 % of the weight).

# %%
def settle(variant, seconds=5.0):
    p = T.physics_from_variant(variant)
    p.step(int(seconds / p.timestep()))
    return p


stand_rows = {}
for name, variant in T.VARIANTS.items():
    p = settle(variant)
    forces = p.foot_forces()
    stand_rows[name] = {
        "torso height (m)": p.torso_height(),
        "tilt (deg)": math.degrees(math.acos(min(1.0, p.torso_upright()))),
        **{f"{leg} knee sensor (deg)": v for leg, v in zip(T.LEGS, p.knee_angles_deg(), strict=True)},
        "hind share of weight": float(forces[2:].sum() / forces.sum()),
    }
stand_table = pd.DataFrame(stand_rows).T
metrics["standing"] = {k: {c: round(float(v), 4) for c, v in row.items()}
                       for k, row in stand_rows.items()}
stand_table.round(3)

# %% [markdown]
# ## Passive knee response: a drop test
#
# The robot starts in `home` 3 cm above the floor with the hips held at 0 and falls. The knee
# sensors jump on impact, swing and settle on the springs. We measure, per knee: the angle at
# impact, the final angle (mean of the last 0.5 s), the overshoot (largest excursion past the
# final angle, in degrees, and as % of the change from impact to final when that change is at
# least 2°; a knee that returns to its stop has no meaningful percentage) and the settling
# time (the last time after impact at which the sensor is outside ±1° of the final angle).

# %%
DROP_M = 0.03
SETTLE_BAND_DEG = 1.0


def drop_test(variant=None, seconds=DROP_S, height_m=DROP_M):
    p = T.physics_from_variant(variant)
    with p.reset_context():
        p.data.qpos[:] = T.home_qpos(p)
        p.data.qpos[2] += height_m
    dt = p.timestep()
    n = int(round(seconds / dt))
    t = np.empty(n)
    knees = np.empty((n, 4))
    touch = np.empty((n, 4), dtype=bool)
    for i in range(n):
        p.step()
        t[i] = p.time()
        knees[i] = p.knee_angles_deg()
        touch[i] = p.foot_contacts()
    return t, knees, touch


def step_metrics(t, y, t_impact, band=SETTLE_BAND_DEG, tail_s=0.5):
    """Final value, overshoot and settling time of one knee trace after the impact."""
    final = float(y[t >= t[-1] - tail_s].mean())
    after = t >= t_impact
    y0 = float(y[after][0])
    change = final - y0
    # Impacts bend the knees (angles rise), so the overshoot is the excursion above final.
    overshoot = float(max(0.0, (y[after] - final).max()))
    outside = np.abs(y[after] - final) > band
    settle_t = float(t[after][outside][-1] - t_impact) if outside.any() else 0.0
    return {"impact_deg": y0, "final_deg": final, "peak_deg": float(y[after].max()),
            "overshoot_deg": overshoot,
            "overshoot_pct": 100 * overshoot / abs(change) if abs(change) >= 2.0 else None,
            "settling_time_s": settle_t}


drop_rows, drop_traces = {}, {}
for name in ("default", "real_robot_mass", "soft_springs"):
    t, knees, touch = drop_test(T.VARIANTS[name])
    t_impact = float(t[np.argmax(touch.any(axis=1))])
    drop_traces[name] = (t, knees, t_impact)
    for i, leg in enumerate(T.LEGS):
        drop_rows[(name, leg)] = step_metrics(t, knees[:, i], t_impact)
drop_table = pd.DataFrame(drop_rows).T
drop_table.index.names = ["variant", "knee"]
metrics["drop_test"] = {
    "drop_height_m": DROP_M, "settle_band_deg": SETTLE_BAND_DEG,
    **{f"{v}.{leg}": {k: None if x is None else round(float(x), 4) for k, x in row.items()}
       for (v, leg), row in drop_rows.items()},
}
drop_table.round(3)

# %%
fig, axes = plt.subplots(1, 3, figsize=(13, 3.4), sharey=True)
for ax, (name, (t, knees, t_impact)) in zip(axes, drop_traces.items(), strict=True):
    for i, leg in enumerate(T.LEGS):
        ax.plot(t, knees[:, i], color=plots.LEG_COLORS[leg], label=leg)
    ax.axvline(t_impact, color="k", lw=0.8, ls=":")
    ax.set_title(f"drop test: {name}")
    ax.set_xlabel("time (s)")
axes[0].set_ylabel("knee sensor (deg)")
axes[0].legend(ncol=2, fontsize=8)
plots.savefig(fig, FIG / "01_knee_drop_test.png", close=False)
fig

# %% [markdown]
# In the paper model the legs are so heavy (0.8 kg each) that the springs give a lot: the hind
# knees, which carry about 72 % of the weight, settle about 30° past their stops (tibias near
# 80° from vertical), the softer front-left knee 7.5°, and the stiffest (FR, 0.702 N·m/rad)
# stays on its stop; the lightly damped front knees (0.01 N·m·s/rad) take about 1 s to settle.
# With the authors' later 40x softer springs all knees fold until the tibias lie flat (sensor
# 91.4°); with the real robot's lighter legs the knees swing briefly on impact and return to
# their stops within 0.25 s.
#
# ## What a controller sees: knee sensors under a sine on the hips
#
# The hips follow a 1.44 Hz sine of 20° amplitude in a trot pattern (FL and HR in phase, FR and
# HL opposite), set every 20 ms through the `walk` task (actions in degrees); the knee sensors
# are read every 20 ms, as the brain would.

# %%
SINE_AMP_DEG, SINE_HZ = 20.0, 1.44
PHASE = np.array([0.0, np.pi, np.pi, 0.0])
env = T.load("walk", task_kwargs={"random": seed, "time_limit": SINE_S})
ts = env.reset()
log = {"t": [], "target": [], "hip": [], "knee": [], "x": []}
k = 0
while not ts.last():
    target = SINE_AMP_DEG * np.sin(2 * np.pi * SINE_HZ * k * T.CONTROL_TIMESTEP_S + PHASE)
    ts = env.step(target)
    k += 1
    log["t"].append(env.physics.time())
    log["target"].append(target)
    log["hip"].append(ts.observation["hip_angles_deg"])
    log["knee"].append(ts.observation["knee_angles_deg"])
    log["x"].append(env.physics.forward_distance())
log = {key: np.asarray(v) for key, v in log.items()}

fig, axes = plt.subplots(2, 1, figsize=(10, 5), sharex=True)
for i, leg in enumerate(T.LEGS):
    c = plots.LEG_COLORS[leg]
    axes[0].plot(log["t"], log["target"][:, i], color=c, ls=":", lw=0.8)
    axes[0].plot(log["t"], log["hip"][:, i], color=c, label=leg)
    axes[1].plot(log["t"], log["knee"][:, i], color=c, label=leg)
axes[0].set_ylabel("hip angle (deg)\n(dotted: target)")
axes[1].set_ylabel("knee sensor (deg)")
axes[1].set_xlabel("time (s)")
axes[0].legend(ncol=4, fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.0), frameon=False)
plots.savefig(fig, FIG / "01_knee_sensors_sine.png", close=False)
fig

# %%
steady = log["t"] >= 1.0
sine_metrics = {
    "amplitude_deg": SINE_AMP_DEG, "frequency_hz": SINE_HZ, "seconds": SINE_S,
    "hip_tracking_rmse_deg": round(float(np.sqrt(np.mean(
        (log["hip"][steady] - log["target"][steady]) ** 2))), 3),
    "forward_distance_m": round(float(log["x"][-1]), 4),
    **{f"knee_{leg}": {"mean_deg": round(float(log["knee"][steady, i].mean()), 3),
                       "min_deg": round(float(log["knee"][steady, i].min()), 3),
                       "max_deg": round(float(log["knee"][steady, i].max()), 3)}
       for i, leg in enumerate(T.LEGS)},
}
metrics["sine_actuation"] = sine_metrics
# the paper's claim of this section, as the claims table of SUMMARY.md and the README show it
metrics["verdict"] = [{
    "claim": "§2.1 a stick-and-box model with the robot's weight distribution",
    "paper_setup": f"total mass {metrics['mass_kg']['paper_model']:g} kg "
                   f"(SPEC {torso_spec + 4 * (0.352 + 0.452):g} kg); stands, hind share of "
                   f"weight {metrics['standing']['default']['hind share of weight']:.2f}",
    "best_setup": "the same model",
    "deviation": "MuJoCo instead of Gazebo/ODE: our MJCF from the authors' SDF numbers",
    "figure": "figures/01_model_views.png"}]
metrics["smoke"] = bool(smoke)
io.write_json(RES / "01_simulation.json", metrics)
# the tidy table: one row per model variant (the condition), seed and test (standing, each
# leg's drop, the sine drive); the drop and standing tests are deterministic (seed 0), the sine
# drive's seed perturbs its start; pandas: io.read_tidy("01_simulation")
DROP_LEGS = [k for k in metrics["drop_test"] if "." in k]  # "variant.leg"
io.write_tidy(RES / "01_simulation.csv", pd.DataFrame(
    [{"condition": v, "seed": 0, "test": "standing", **r}
     for v, r in metrics["standing"].items()]
    + [{"condition": k.split(".")[0], "seed": 0, "test": f"drop {k.split('.')[1]}",
        "drop_height_m": metrics["drop_test"]["drop_height_m"], **metrics["drop_test"][k]}
       for k in DROP_LEGS]
    + [{"condition": "default", "seed": seed, "test": "sine",
        **{k: v for k, v in sine_metrics.items() if not k.startswith("knee_")},
        **{f"knee_{leg}_{s}": m for leg in T.LEGS
           for s, m in sine_metrics[f"knee_{leg}"].items()}}]))
pd.DataFrame({leg: sine_metrics[f"knee_{leg}"] for leg in T.LEGS}).T

# %% [markdown]
# The knee sensors carry the gait: each knee bends in its leg's stance and returns to (or
# towards) its stop in swing, with a range set by its spring and its share of the weight
# (table above). These four signals, low-pass filtered and scaled (SPEC §4), are the
# reservoir's only view of the body. A plain trot sine does not walk this body (the forward
# distance is in the metrics); finding gaits that do is notebook 02's CMA-ES search.
