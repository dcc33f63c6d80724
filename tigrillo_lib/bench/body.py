"""Body speed: simulated seconds per wall second, bare ``mj_step`` vs the dm_control task.

``python -m tigrillo_lib.bench body [--seconds S] [--repeats R]``. Both run the same model
(default variant, 1 ms step) from keyframe ``home`` under the same open-loop sine on the
hips; the environment runs ``walk`` with 20 ms control steps (observations, reward and the
divergence check once per control step). The target: the environment costs at most 1.5x
the bare stepping per physics step. Single thread; best of ``repeats``.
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


def bare_mj_step(seconds: float) -> float:
    """Wall seconds for ``seconds`` of simulation with ``mujoco.mj_step`` (ctrl every 20 ms)."""
    model = tigrillo.model_from_variant()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(tigrillo.HOME_KEY).id)
    n_sub = round(tigrillo.CONTROL_TIMESTEP_S / model.opt.timestep)
    n_control = round(seconds / tigrillo.CONTROL_TIMESTEP_S)
    t0 = time.perf_counter()
    for k in range(n_control):
        data.ctrl[:] = np.radians(_targets_deg(k * tigrillo.CONTROL_TIMESTEP_S))
        mujoco.mj_step(model, data, n_sub)
    return time.perf_counter() - t0


def environment(seconds: float) -> float:
    """Wall seconds for ``seconds`` of simulation through ``walk``'s ``env.step``."""
    env = tigrillo.load("walk", task_kwargs={"random": 0, "time_limit": seconds + 1.0})
    env.reset()
    n_control = round(seconds / tigrillo.CONTROL_TIMESTEP_S)
    t0 = time.perf_counter()
    for k in range(n_control):
        env.step(_targets_deg(k * tigrillo.CONTROL_TIMESTEP_S))
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.bench body")
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    bare = min(bare_mj_step(args.seconds) for _ in range(args.repeats))
    env = min(environment(args.seconds) for _ in range(args.repeats))
    n_steps = round(args.seconds / tigrillo.PHYSICS_TIMESTEP_S)
    ratio = env / bare
    print(f"body: {args.seconds:g} simulated s, 1 ms physics step, 20 ms control step, "
          f"best of {args.repeats}")
    print(f"  bare mj_step        : {args.seconds / bare:8.1f} sim s / wall s "
          f"({1e6 * bare / n_steps:.2f} us per physics step)")
    print(f"  dm_control env.step : {args.seconds / env:8.1f} sim s / wall s "
          f"({1e6 * env / n_steps:.2f} us per physics step)")
    print(f"  ratio env / bare per physics step: {ratio:.3f} (target <= {_RATIO_TARGET}): "
          f"{'OK' if ratio <= _RATIO_TARGET else 'OVER'}")


if __name__ == "__main__":
    main()
