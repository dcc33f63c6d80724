"""The replays of a learning run, cached on the run and the tests.

:func:`cached_replay_tests` is :func:`tigrillo_lib.replay.replay_tests` behind
:func:`tigrillo_lib.cache.cached`: the key holds the run's experiment, its seeds, the
fingerprint of its gait file, the warm-up and the tests, and the code of the modules the
caller names (``replay`` and the module that learned the run: a change to either computes the
replays again). A run whose learning did not finish has no controller to replay: it gives
an empty frame (with the columns ``gait``, ``seed``, ``test``) and says so, where
``replay_tests`` would refuse it.

Used by notebooks 14-16 (``14_closed_learning``, ``15_flip_learning``, ``16_knee_bound``),
whose entries it keys as their own helpers keyed them before it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import pandas as pd

from . import cache, experiments, replay


def cached_replay_tests(result: experiments.GaitResult, tests: Sequence[replay.ReplayTest], *,
                        store: str, code: tuple[str, ...], warmup_s: float = 4.0,
                        ) -> pd.DataFrame:
    """``replay.replay_tests(result, tests, warmup_s=warmup_s)``, cached in ``store`` on the
    run, the tests and the code of the modules ``code`` (module doc)."""
    code = (code,) if isinstance(code, str) else tuple(code)
    if "replay" not in code:
        raise ValueError(f"code = {code!r}; allowed: a tuple of tigrillo_lib modules with "
                         "'replay' in it (the replays are its code)")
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
                        code=code)
