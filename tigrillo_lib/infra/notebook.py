"""A notebook's first step, written once: its folders resolved and the machine's settings.

``FIG, RES = notebook.setup(figures_dir, results_dir, gaits_dir)`` in the cell after the
parameters: the figures and results folders resolved against the repository's root (as the
parameters give them: relative to the root or absolute), the gaits folder, when given, made
the one :func:`tigrillo_lib.gaits.gait_path` reads (``paths.GAITS``), and torch's intra-op
threads set (2: the machine's cores, the count the timings in the README were measured
with). MuJoCo's offscreen backend (``MUJOCO_GL=egl`` unless set) is the package's own
default (``tigrillo_lib/__init__.py``), set before anything imports MuJoCo.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from tigrillo_lib.infra import paths


def setup(figures_dir: str | os.PathLike = "figures",
          results_dir: str | os.PathLike = "data/results",
          gaits_dir: str | os.PathLike | None = None, *, threads: int = 2) -> tuple[Path, Path]:
    """The figures and results folders of a notebook's parameters, resolved (module doc);
    with ``gaits_dir``, ``paths.GAITS`` set to it; torch's threads set to ``threads``."""
    given = {"figures_dir": figures_dir, "results_dir": results_dir}
    if gaits_dir is not None:
        given["gaits_dir"] = gaits_dir
    for name, value in given.items():
        if not isinstance(value, str | os.PathLike) or not str(value):
            raise ValueError(f"{name} = {value!r}; allowed: a non-empty path (relative to the "
                             "repository's root, or absolute)")
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads = {threads!r}; allowed: an int >= 1")
    torch.set_num_threads(threads)
    if gaits_dir is not None:
        paths.GAITS = paths.resolve(gaits_dir)
    return paths.resolve(figures_dir), paths.resolve(results_dir)
