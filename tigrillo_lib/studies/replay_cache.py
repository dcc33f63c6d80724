"""The replays of a learning run, cached on the run and the tests.

:func:`cached_replay_tests` is :func:`tigrillo_lib.studies.replay.replay_tests` behind
:func:`tigrillo_lib.infra.cache.cached`: the key holds the run's experiment, its seeds, the
fingerprint of its gait file, the warm-up and the tests, and the versions of
:mod:`~tigrillo_lib.studies.replay` and of the module that learned the run (the module of its
experiment's class: :func:`tigrillo_lib.infra.cache.version_of`); a bump of either computes
the replays again. A run whose learning did not finish has no controller to replay: it gives
an empty frame (with the columns ``gait``, ``seed``, ``test``) and says so, where
``replay_tests`` would refuse it.

Used by studies 10 and 11 (``10_walk_disturbances``, ``11_knee_bound``), whose entries it keys as their own helpers keyed them before it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import pandas as pd

from tigrillo_lib import experiments
from tigrillo_lib.infra import cache
from tigrillo_lib.studies import replay


def cached_replay_tests(result: experiments.GaitResult, tests: Sequence[replay.ReplayTest], *,
                        store: str, warmup_s: float = 4.0,
                        ) -> pd.DataFrame:
    """``replay.replay_tests(result, tests, warmup_s=warmup_s)``, cached in ``store`` on the
    run, the tests and the versions of ``replay`` and of what learned the run (module doc)."""
    if result.status.get("learning") != "ok":
        print(f"{result.experiment.gait}, seeds {list(result.seeds)}: learning "
              f"{result.status.get('learning')!r}, nothing to replay")
        return pd.DataFrame(columns=["gait", "seed", "test"])
    tests = list(tests)
    cfg = {"experiment": dataclasses.asdict(result.experiment),
           "seeds": [int(s) for s in result.seeds],
           "gait_file": experiments.gait_fingerprint(result.experiment.gait),
           "warmup_s": warmup_s, "tests": [dataclasses.asdict(t) for t in tests]}
    return cache.cached(store, cfg, lambda: replay.replay_tests(result, tests,
                                                                warmup_s=warmup_s),
                        version=cache.merged(replay.VERSION,
                                             cache.version_of(result.experiment)))
