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


def leg_lines(ax, t, signals, *, style="-", label_prefix="", alpha=1.0, lw=1.0):
    """Four leg signals ``[T, 4]`` against ``t`` in the paper's leg colours."""
    for j, leg in enumerate(LEGS):
        ax.plot(t, signals[:, j], style, color=LEG_COLORS[leg], alpha=alpha, lw=lw,
                label=f"{label_prefix}{leg}")
    return ax


def target_vs_readout(frame, t_from_s: float, t_to_s: float, learner: int = 0, title: str = ""):
    """The paper's gait figure: target motor signals (top), closed-loop readout (bottom)."""
    f = frame[(frame["learner"] == learner) & (frame["time_s"] >= t_from_s)
              & (frame["time_s"] <= t_to_s)]
    t = f["time_s"].to_numpy()
    fig, axes = plt.subplots(2, 1, figsize=(7, 4.2), sharex=True, sharey=True)
    leg_lines(axes[0], t, f[[f"target_{leg}" for leg in LEGS]].to_numpy())
    leg_lines(axes[1], t, f[[f"readout_{leg}" for leg in LEGS]].to_numpy())
    axes[0].set_ylabel("target (deg)")
    axes[1].set_ylabel("readout (deg)")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(ncol=4, fontsize=7, loc="upper right")
    if title:
        axes[0].set_title(title)
    return fig


def shade_phases(ax, frame, learner: int = 0):
    """Shade the open-loop and mixing phases of a learning trace."""
    f = frame[frame["learner"] == learner]
    colours = {"open_loop": "0.85", "mixing": "#fde0c5"}
    for phase, colour in colours.items():
        t = f.loc[f["phase"] == phase, "time_s"]
        if len(t):
            ax.axvspan(t.min(), t.max(), color=colour, alpha=0.6, lw=0, label=phase.replace("_", " "))
