import math

import numpy as np
import pandas as pd
import pytest

from tigrillo_lib.infra import stats


def test_wilson_interval_matches_the_closed_form():
    # Wilson (1927): (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)
    z = 1.959963984540054
    for k, n in [(0, 5), (3, 5), (15, 20), (20, 20), (7, 30)]:
        p, d = k / n, 1 + z * z / n
        c, h = p + z * z / (2 * n), z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
        lo, hi = stats.wilson_interval(k, n)
        assert lo == pytest.approx(max(0.0, (c - h) / d), abs=1e-12)
        assert hi == pytest.approx(min(1.0, (c + h) / d), abs=1e-12)


def test_p_at_least_sums_the_binomial_tail():
    for rate in (0.0, 0.3, 0.75, 1.0):
        want = sum(math.comb(5, j) * rate ** j * (1 - rate) ** (5 - j) for j in (4, 5))
        assert stats.p_at_least(4, 5, rate) == pytest.approx(want, abs=1e-15)
    assert stats.p_at_least(4, 5, 0.8) == pytest.approx(0.73728)


def test_pass_rates_per_group_and_reading():
    free = pd.DataFrame({"gait": ["a"] * 4 + ["b"] * 2, "sensors": ["knee"] * 6,
                         "passes": [True, True, False, True, False, False],
                         "passes_heading": [True, True, True, True, np.nan, True]})
    r = stats.pass_rates(free, ["gait", "sensors"], ["passes", "passes_heading"])
    assert list(r.columns) == ["gait", "sensors", *stats.RATE_COLUMNS]
    assert r[["gait", "reading", "passes", "n"]].values.tolist() == [
        ["a", "passes", 3, 4], ["a", "passes_heading", 4, 4],
        ["b", "passes", 0, 2], ["b", "passes_heading", 1, 2]]  # the NaN counts as a miss
    row = r.iloc[0]
    assert row["rate"] == 0.75
    assert (row["ci_low"], row["ci_high"]) == stats.wilson_interval(3, 4)
    assert row["p_4_of_5"] == pytest.approx(stats.p_at_least(4, 5, 0.75))


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="columns \\['nope'\\]"):
        stats.pass_rates(pd.DataFrame({"passes": [True]}), ["nope"], ["passes"])
    with pytest.raises(ValueError, match="k = 6"):
        stats.wilson_interval(6, 5)
    with pytest.raises(ValueError, match="n = 0"):
        stats.wilson_interval(0, 0)
    with pytest.raises(ValueError, match="rate = 1.5"):
        stats.p_at_least(4, 5, 1.5)
