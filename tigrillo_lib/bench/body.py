"""Body speed: simulated seconds per wall second, bare ``mj_step`` vs the dm_control task.

``python -m tigrillo_lib.bench body [--seconds S] [--repeats R]``. Both run the same model
(default variant, 1 ms step) from keyframe ``home`` under the same open-loop sine on the
hips, so they simulate the same trajectory (``tests/test_body.py`` checks that stepping the
environment equals ``mujoco.rollout``); the environment runs ``walk`` with 20 ms control steps (observations, reward and the
divergence check once per control step). The target: the environment costs at most 1.5x
the bare stepping per physics step. Single thread. The two are timed in alternation,
``repeats`` times each, and the best run of each counts (the machine may be shared: the
best run is the least disturbed); process CPU time is printed beside wall time.
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from ..body import tigrillo

_AMPLITUDE_DEG = 20.0
_FREQ_HZ = 1.44
_PHASE = np.array([0.0, np.pi, np.pi, 0.0])  # a trot-like pattern, only to load the contacts
_RATIO_TARGET = 1.5


def _targets_deg(t_s: float) -> np.ndarray:
    return _AMPLITUDE_DEG * np.sin(2 * np.pi * _FREQ_HZ * t_s + _PHASE)


def bare_mj_step(seconds: float) -> tuple[float, float]:
    """(wall, CPU) seconds for ``seconds`` of simulation with ``mujoco.mj_step`` (ctrl every
    20 ms)."""
    model = tigrillo.model_from_variant()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(tigrillo.HOME_KEY).id)
    n_sub = round(tigrillo.CONTROL_TIMESTEP_S / model.opt.timestep)
    n_control = round(seconds / tigrillo.CONTROL_TIMESTEP_S)
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n_control):
        data.ctrl[:] = np.radians(_targets_deg(k * tigrillo.CONTROL_TIMESTEP_S))
        mujoco.mj_step(model, data, n_sub)
    return time.perf_counter() - t0, time.process_time() - c0


def environment(seconds: float) -> tuple[float, float]:
    """(wall, CPU) seconds for ``seconds`` of simulation through ``walk``'s ``env.step``."""
    env = tigrillo.load("walk", task_kwargs={"random": 0, "time_limit": seconds + 1.0})
    env.reset()
    with env.physics.reset_context():  # the bare run's start, so both simulate the same motion
        env.physics.data.qpos[:] = tigrillo.home_qpos(env.physics)
        env.physics.data.qvel[:] = 0.0
        env.physics.data.ctrl[:] = 0.0
    n_control = round(seconds / tigrillo.CONTROL_TIMESTEP_S)
    t0, c0 = time.perf_counter(), time.process_time()
    for k in range(n_control):
        env.step(_targets_deg(k * tigrillo.CONTROL_TIMESTEP_S))
    return time.perf_counter() - t0, time.process_time() - c0


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.bench body")
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    runs = {"bare": [], "env": []}
    for _ in range(args.repeats):
        runs["bare"].append(bare_mj_step(args.seconds))
        runs["env"].append(environment(args.seconds))
    (bare, bare_cpu), (env, env_cpu) = (min(runs["bare"]), min(runs["env"]))
    n_steps = round(args.seconds / tigrillo.PHYSICS_TIMESTEP_S)
    ratio = env / bare
    print(f"body: {args.seconds:g} simulated s, 1 ms physics step, 20 ms control step, "
          f"best of {args.repeats} alternating runs")
    for label, wall, cpu in (("bare mj_step       ", bare, bare_cpu),
                             ("dm_control env.step", env, env_cpu)):
        print(f"  {label}: {args.seconds / wall:8.1f} sim s / wall s "
              f"({1e6 * wall / n_steps:.2f} us wall, {1e6 * cpu / n_steps:.2f} us CPU "
              f"per physics step)")
    print(f"  ratio env / bare per physics step: {ratio:.3f} wall, {env_cpu / bare_cpu:.3f} CPU "
          f"(target <= {_RATIO_TARGET}): {'OK' if ratio <= _RATIO_TARGET else 'OVER'}")


if __name__ == "__main__":
    main()
