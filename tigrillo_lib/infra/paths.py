"""Where the project's data, results and figures live (one source of truth)."""

from __future__ import annotations

import os
from pathlib import Path

#: The repository root (the package is installed in editable mode by nox).
ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "data"
GAITS = DATA / "gaits"
RESULTS = Path(os.environ.get("TIGRILLO_RESULTS", DATA / "results"))
FIGURES = Path(os.environ.get("TIGRILLO_FIGURES", ROOT / "figures"))


def checkpoints() -> Path:
    """Where interrupted searches keep their state: ``TIGRILLO_CHECKPOINTS``, else
    ``<results>/checkpoints`` (git-ignored)."""
    env = os.environ.get("TIGRILLO_CHECKPOINTS")
    return Path(env) if env else RESULTS / "checkpoints"


def resolve(path: str | os.PathLike) -> Path:
    """Resolve ``path`` against the repository root unless it is absolute."""
    p = Path(path)
    return p if p.is_absolute() else ROOT / p
