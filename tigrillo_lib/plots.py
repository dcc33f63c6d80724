"""Figure helpers: a consistent style and deterministic, atomic figure files.

No simulation happens here; functions take measured data and draw it.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt  # noqa: E402

from .io import atomic_path  # noqa: E402

#: Leg order everywhere: front left, front right, hind left, hind right.
LEGS = ("FL", "FR", "HL", "HR")
#: The paper's colours for the four legs (red, blue, green, cyan).
LEG_COLORS = {"FL": "tab:red", "FR": "tab:blue", "HL": "tab:green", "HR": "tab:cyan"}

plt.rcParams.update(
    {
        "figure.dpi": 100,
        "savefig.dpi": 120,
        "axes.spines.top": False,
        "axes.spines.right": False,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "font.size": 9,
        "svg.hashsalt": "tigrillo",
    }
)


def savefig(fig, path: str | os.PathLike, close: bool = True) -> Path:
    """Save ``fig`` to ``path`` deterministically (no timestamps or versions) and atomically.

    The format follows the suffix (``.png``, ``.svg``, ``.pdf``).
    """
    path = Path(path)
    fmt = path.suffix.lstrip(".") or "png"
    meta = {"png": {"Software": None}, "svg": {"Date": None, "Creator": None},
            "pdf": {"CreationDate": None, "Creator": None, "Producer": None}}.get(fmt)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt, metadata=meta, bbox_inches="tight")
    if close:
        plt.close(fig)
    return path
