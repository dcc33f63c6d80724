from __future__ import annotations

import numpy as np
import pandas as pd

from tigrillo_lib import plots


def test_per_seed_panel_places_each_set_and_group():
    m = pd.DataFrame({"set": ["a", "a", "b", "b", "a"], "g": ["x", "y", "x", "y", "x"],
                      "cycles_to_recover": [1.0, np.nan, 3.0, 40.0, 2.0]})
    fig, ax = plots.plt.subplots()
    plots.per_seed_panel(ax, m, "cycles_to_recover", 5.0, set_col="set", sets=["a", "b"],
                         group_col="g", colors={"x": "r", "y": "b"}, legend=True)
    lines = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    got = {(round(float(np.mean(ln.get_xdata()))), tuple(ln.get_ydata())) for ln in lines}
    # set a: x at 0 (two seeds), y at 1 (never recovered: drawn at the top); set b: 2 and 3
    # (40 cycles, later than the top: drawn at the top, not off the panel)
    top = plots.NEVER_RECOVERED_CYCLES
    assert got == {(0, (1.0, 2.0)), (1, (top,)), (2, (3.0,)), (3, (top,))}
    assert [t.get_text() for t in ax.get_xticklabels()] == ["a", "b"]
    assert ax.get_ylim()[1] > plots.NEVER_RECOVERED_CYCLES
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["x", "y"]
    plots.plt.close(fig)


def test_torso_paths_start_at_the_origin():
    f = pd.DataFrame({"learner": [0, 0, 1, 1], "torso_x_m": [1.0, 2.0, 5.0, 5.0],
                      "torso_y_m": [3.0, 3.5, -1.0, 0.0]})
    fig, ax = plots.plt.subplots()
    plots.torso_paths(ax, f, ls="--")
    xy = [np.column_stack(ln.get_data()) for ln in ax.get_lines()]
    np.testing.assert_array_equal(xy[0], [[0.0, 0.0], [1.0, 0.5]])
    np.testing.assert_array_equal(xy[1], [[0.0, 0.0], [0.0, 1.0]])
    assert all(ln.get_linestyle() == "--" for ln in ax.get_lines())
    plots.plt.close(fig)


def test_search_progress_draws_each_search_and_the_start():
    class Run:
        def __init__(self, best, mean):
            self.log = pd.DataFrame({"generation": [0, 1], "best_so_far": best, "mean": mean})

    fig, ax = plots.plt.subplots()
    plots.search_progress(ax, {"s1": Run([1.0, 2.0], [0.5, 1.0]), "s2": Run([0.0, 3.0],
                                                                            [0.0, 0.5])},
                          -1.5, "the start")
    lines = ax.get_lines()
    assert [ln.get_label() for ln in lines] == ["s1: best so far", "s1: mean",
                                                "s2: best so far", "s2: mean", "the start"]
    assert lines[0].get_color() == lines[1].get_color() != lines[2].get_color()
    assert list(lines[4].get_ydata()) == [-1.5, -1.5]
    try:
        plots.search_progress(ax, {}, float("nan"), "x")
    except ValueError as e:
        assert "start_fitness = nan; allowed: a finite number" in str(e)
    else:
        raise AssertionError("a NaN start fitness was drawn")
    plots.plt.close(fig)


def test_candidates_replayed_one_colour_each_the_chosen_bold():
    free = pd.DataFrame({"c": ["a", "a", "b"], "nrmse": [0.1, 0.2, 0.5]})
    pushed = pd.DataFrame({"c": ["a", "a", "b", "b"], "phase": [0.0, 0.5, 0.0, 0.0],
                           "recovered_5_cycles": [True, False, True, False]})
    fig, axes = plots.plt.subplots(1, 2)
    plots.candidates_replayed(axes, free, pushed, "c", "b", 0.35)
    a0, b0, limit = axes[0].get_lines()
    assert a0.get_color() == "C0" and b0.get_color() == "C1"
    assert list(a0.get_ydata()) == [0.1, 0.2] and list(limit.get_ydata()) == [0.35, 0.35]
    a1, b1 = axes[1].get_lines()
    assert list(a1.get_ydata()) == [1.0, 0.0] and list(b1.get_ydata()) == [0.5]
    assert (a1.get_linewidth(), b1.get_linewidth(), b1.get_label()) == (1, 2, "b (chosen)")
    plots.plt.close(fig)
