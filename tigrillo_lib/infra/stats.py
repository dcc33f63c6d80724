"""Pass rates over seeds (studies 09-12): how often a learning passes, and how sure that is.

A count of passes in a few seeds is a draw from a pass rate. :func:`pass_rates` gives, per
group of free runs and per reading of the pass, the rate with its Wilson 95 % interval and
the chance that five seeds drawn at that rate give at least four passes (the issues' "4 of
5"). Computed from the metrics of learning runs, never inside them.
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd
import scipy.stats

from tigrillo_lib.infra.cache import family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("stats", 1)

#: The issues' "in at least 4 of 5 seeds".
SEEDS_ASKED, PASSES_ASKED = 5, 4

RATE_COLUMNS = ["reading", "passes", "n", "rate", "ci_low", "ci_high", "p_4_of_5"]


def wilson_interval(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a rate of ``k`` passes in ``n`` (scipy's)."""
    if not (isinstance(n, int) and n >= 1):
        raise ValueError(f"n = {n!r}; allowed: a whole number of runs >= 1")
    if not (isinstance(k, int) and 0 <= k <= n):
        raise ValueError(f"k = {k!r}; allowed: a whole number of passes in 0..n = 0..{n}")
    ci = scipy.stats.binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def p_at_least(k: int, n: int, rate: float) -> float:
    """The chance of at least ``k`` passes in ``n`` seeds, each passing at ``rate``."""
    if not 0.0 <= rate <= 1.0:
        raise ValueError(f"rate = {rate!r}; allowed: a probability in [0, 1]")
    return float(scipy.stats.binom.sf(k - 1, n, rate))


def pass_rates(free: pd.DataFrame, by: Sequence[str], readings: Sequence[str]) -> pd.DataFrame:
    """Per group of ``by`` (columns of ``free``, one row per free run) and per pass column of
    ``readings`` (booleans, e.g. those of ``experiments.PASS_READINGS``; a missing value counts
    as a miss): ``passes`` and
    ``n``, the ``rate``, its Wilson 95 % interval (``ci_low``, ``ci_high``) and ``p_4_of_5``,
    the chance of at least 4 passes in 5 seeds at that rate. Groups in the order they first
    appear; one row per group and reading."""
    by, readings = list(by), list(readings)
    missing = [c for c in [*by, *readings] if c not in free]
    if missing:
        raise ValueError(f"pass_rates: columns {missing} not in the free runs; allowed: "
                         f"columns of the frame, {list(free.columns)}")
    rows = []
    for key, group in free.groupby(by, sort=False):
        key = key if isinstance(key, tuple) else (key,)
        for col in readings:
            k, n = int(group[col].eq(True).sum()), len(group)  # a missing pass misses
            lo, hi = wilson_interval(k, n)
            rows.append({**dict(zip(by, key, strict=True)), "reading": col, "passes": k, "n": n,
                         "rate": k / n, "ci_low": lo, "ci_high": hi,
                         "p_4_of_5": p_at_least(PASSES_ASKED, SEEDS_ASKED, k / n)})
    return pd.DataFrame(rows, columns=[*by, *RATE_COLUMNS])
