"""Figure helpers: a consistent style and deterministic, atomic figure files.

No simulation happens here; functions take measured data and draw it.
"""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use(os.environ.get("MPLBACKEND", "Agg"))
import matplotlib.pyplot as plt  # noqa: E402

from tigrillo_lib import cpg
from tigrillo_lib.infra.cache import family
from tigrillo_lib.infra.io import atomic_path  # noqa: E402

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("plots", 1)

#: Leg order everywhere: front left, front right, hind left, hind right.
LEGS = cpg.LEGS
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


#: Where :func:`per_seed_panel` draws a disturbed gait that never recovered.
NEVER_RECOVERED_CYCLES = 12.0


def per_seed_panel(ax, m, col: str, threshold: float, *, set_col: str, sets, group_col: str,
                   colors: dict, title: str = "", legend: bool = False):
    """One dot per seed of column ``col`` of metrics rows ``m`` (one test's), side by side for
    each seed set (values of ``set_col``, in the order of ``sets``) and, within it, each group
    (values of ``group_col``, the keys of ``colors``, drawn in their colour), with the
    criterion's ``threshold`` dotted. ``cycles_to_recover`` that is NaN (the gait never came
    back), or later than :data:`NEVER_RECOVERED_CYCLES`, is drawn there, at the top of the
    panel (not off it)."""
    sets, groups = list(sets), list(colors)
    n = len(groups)
    never = col == "cycles_to_recover"
    for i, set_name in enumerate(sets):
        for j, group in enumerate(groups):
            v = m.loc[(m[set_col] == set_name) & (m[group_col] == group), col].to_numpy(float)
            if never:
                v = np.minimum(np.where(np.isnan(v), NEVER_RECOVERED_CYCLES, v),
                               NEVER_RECOVERED_CYCLES)
            x = n * i + j + np.linspace(-0.15, 0.15, max(len(v), 1))[: len(v)]
            ax.plot(x, v, "o", color=colors[group], ms=4,
                    label=group if legend and i == 0 else None)
    ax.axhline(threshold, color="k", ls=":", lw=0.8)
    ax.set_xticks([n * i + (n - 1) / 2 for i in range(len(sets))], sets, fontsize=7)
    if title:
        ax.set_title(title, fontsize=8)
    if never:
        ax.set_ylim(-0.5, NEVER_RECOVERED_CYCLES + 0.5)
        ax.set_ylabel(f"cycles ({NEVER_RECOVERED_CYCLES:g}: later or never)", fontsize=7)
    if legend:
        ax.legend(fontsize=7)
    return ax


def torso_paths(ax, frame, **plot_kw):
    """Each learner's torso path in the ground plane (x, y) in ``frame``, from where it
    starts (so the paths of several seeds share an origin)."""
    for _, f in frame.groupby("learner"):
        ax.plot(f["torso_x_m"] - f["torso_x_m"].iloc[0], f["torso_y_m"] - f["torso_y_m"].iloc[0],
                **{"lw": 0.8, **plot_kw})
    ax.set_xlabel("x (m)")
    return ax


def search_progress(ax, found, start_fitness: float, start_label: str) -> None:
    """On ``ax``: each search of ``found`` (name -> a search result with a ``log`` of
    ``generation``, ``best_so_far`` and ``mean``) as its best so far (dots and line) and its
    generations' mean (dotted, the same colour), and the start's fitness ``start_fitness`` as
    a dashed black line labelled ``start_label``."""
    if isinstance(start_fitness, bool) or not isinstance(start_fitness, int | float) or \
            not np.isfinite(start_fitness):
        raise ValueError(f"start_fitness = {start_fitness!r}; allowed: a finite number")
    for name, r in found.items():
        line, = ax.plot(r.log["generation"], r.log["best_so_far"], ".-",
                        label=f"{name}: best so far")
        ax.plot(r.log["generation"], r.log["mean"], ":", color=line.get_color(),
                label=f"{name}: mean")
    ax.axhline(start_fitness, color="k", ls="--", lw=0.8, label=start_label)


def candidates_replayed(axes, free, pushed, by: str, chosen: str, nrmse_max: float) -> None:
    """Candidates' replays, one colour each (in the order they first appear in ``by``): on
    ``axes[0]`` each free run's one-lag NRMSE (``free``, a column per seed spread about the
    candidate's place) under the line ``nrmse_max``; on ``axes[1]`` the share of seeds whose
    gait is back within 5 cycles at each push phase (``pushed``,
    :func:`~tigrillo_lib.studies.replay_verdict.push_rows`' rows), the ``chosen`` one bold."""
    if len(axes) != 2 or not isinstance(by, str) or by not in free or by not in pushed:
        raise ValueError(f"axes = {len(axes)} axes, by = {by!r}; allowed: two axes and a "
                         "column of both frames")
    for i, (_, d) in enumerate(free.groupby(by, sort=False)):
        x = np.full(len(d), i) + np.linspace(-0.15, 0.15, len(d))
        axes[0].plot(x, d["nrmse"], "o", color=f"C{i}", alpha=0.8)
    for i, (name, d) in enumerate(pushed.groupby(by, sort=False)):
        back = d.groupby("phase")["recovered_5_cycles"].mean()
        axes[1].plot(back.index, back.to_numpy(), "o-", color=f"C{i}",
                     lw=2 if name == chosen else 1,
                     label=f"{name} (chosen)" if name == chosen else name)
    axes[0].axhline(nrmse_max, color="k", ls=":", lw=0.8)
    axes[0].set_ylabel("one-lag NRMSE (free run, 30 s)")
