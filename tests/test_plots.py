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
