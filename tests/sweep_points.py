"""Cheap deterministic point functions for ``tests/test_sweeps.py``.

They live in an importable module (not in the test file) because worker processes import a
point function by name.
"""

from __future__ import annotations

import dataclasses
import os
import time
import uuid
from pathlib import Path

import numpy as np

from tigrillo_lib.infra.cache import family

#: The points' result family: sweeps key on it (and workers check it).
VERSION = family("sweep_points_test", 1)


@dataclasses.dataclass(frozen=True)
class PointConfig:
    seed: int = 0
    n: int = 40
    scale: float = 1.0
    sleep_s: float = 0.0
    fail_seeds: tuple[int, ...] = ()
    crash_seeds: tuple[int, ...] = ()
    hang_seeds: tuple[int, ...] = ()
    marker_dir: str = ""

    def __post_init__(self):
        if not isinstance(self.n, int) or self.n < 1:
            raise ValueError(f"n={self.n!r} must be an integer >= 1")
        if self.sleep_s < 0:
            raise ValueError(f"sleep_s={self.sleep_s!r} must be >= 0")


@dataclasses.dataclass(frozen=True)
class OuterConfig:
    inner: PointConfig = PointConfig()
    gain: float = 1.0


def point(config: PointConfig) -> dict:
    """A seeded numpy computation; records each call as a marker file when asked to."""
    if config.marker_dir:
        name = f"{config.seed}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        (Path(config.marker_dir) / name).touch()
    if config.sleep_s:
        time.sleep(config.sleep_s)
    if config.seed in config.hang_seeds:
        time.sleep(3600)  # as a deadlocked simulator would
    if config.seed in config.crash_seeds:
        os._exit(13)  # the worker process dies, as in a segfault
    if config.seed in config.fail_seeds:
        raise RuntimeError(f"seed {config.seed} is configured to fail")
    rng = np.random.default_rng(config.seed)
    a = rng.standard_normal((config.n, config.n)) * config.scale
    return {
        "spectral_radius": float(np.max(np.abs(np.linalg.eigvals(a)))),
        "frobenius": float(np.linalg.norm(a)),
        "n_positive": int((a > 0).sum()),
        "label": f"seed{config.seed}",
        "pid": os.getpid(),
    }


def outer_point(config: OuterConfig) -> dict:
    m = point(config.inner)
    return {**m, "gained": m["frobenius"] * config.gain}


def nonfinite_point(config: PointConfig) -> dict:
    return {"nan": float("nan"), "inf": np.float64(np.inf), "neg_inf": -np.inf, "ok": 1.0}


def bad_return_point(config: PointConfig) -> dict:
    return {"array": np.zeros(3)}


def torch_threads_point(config: PointConfig) -> dict:
    import torch  # imported here, as a point function's module might do at any time

    return {"torch_threads": torch.get_num_threads(),
            "omp_num_threads": os.environ.get("OMP_NUM_THREADS", "")}


def inputs(config: PointConfig) -> dict[str, str]:
    """A stand-in for a data file's fingerprint: the value of ``SWEEP_TEST_INPUT``."""
    return {"data": os.environ.get("SWEEP_TEST_INPUT", "a")}


def bad_inputs(config: PointConfig):
    return {"data": 3}
