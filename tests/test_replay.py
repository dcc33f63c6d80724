"""Replays from home (replay): the plans refused unless the first is the free run, and the
distance ratios as the replays (forward only) and study 09 (plain quotients) give them."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tigrillo_lib import experiments
from tigrillo_lib.studies import replay


def rows():
    """Replay rows with every distance reading and its references: one reference going
    forward (2 m), one backward (-1 m)."""
    m = pd.DataFrame({"seed": [0, 1]})
    for k in experiments.DISTANCE_READINGS:
        base = k.removesuffix("_ratio")
        m[f"{base}_m"] = [1.0, 0.5]
        m[f"open_loop_{base}_m"] = [2.0, -1.0]
        m[f"open_loop_cpg_{base}_m"] = [4.0, 1.0]
    return m


def test_distance_ratios_forward_only_or_plain():
    k = experiments.DISTANCE_READINGS[0]
    fwd = replay.with_distance_ratios(rows())
    assert fwd[k].iloc[0] == 0.5 and np.isnan(fwd[k].iloc[1])
    assert list(fwd[f"{k}_vs_cpg"]) == [0.25, 0.5]
    plain = replay.with_distance_ratios(rows(), forward_only=False)
    assert list(plain[k]) == [0.5, -0.5] and list(plain[f"{k}_vs_cpg"]) == [0.25, 0.5]
    without_cpg = replay.with_distance_ratios(rows().filter(regex="^(?!open_loop_cpg_)"))
    assert not any(c.endswith("_vs_cpg") for c in without_cpg)
    with pytest.raises(ValueError, match="forward_only = 'no'; allowed: True or False"):
        replay.with_distance_ratios(rows(), forward_only="no")


@pytest.mark.parametrize("plans", [
    [], [("push", (experiments.disturbance_from_dict(experiments.NOTEBOOK_DISTURBANCES[0]),),
          False)], [("cut", (), True)]])
def test_the_first_plan_must_be_the_free_run(plans):
    with pytest.raises(ValueError, match="plans\\[0\\] = .*allowed: the free run"):
        replay.replay_plans(None, plans)
