"""Tests of tigrillo_lib.counter_noise: splitmix64, per-learner streams, distributions."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from tigrillo_lib import counter_noise as cn
from tigrillo_lib.snn import noise as snn_noise


def test_mix64_is_splitmix64_as_in_snn_noise():
    z = np.array([0, 1, 12345, 2**63 + 17, 2**64 - 1], dtype=np.uint64)
    got = cn.mix64(z)
    want = [snn_noise.mix64_int(int(v)) for v in z]
    assert [int(v) for v in got] == want


def test_streams_are_per_learner_and_pure():
    k = cn.learner_keys([3, 4, 5], "sensor")
    k1 = cn.learner_keys([4], "sensor")
    assert k[1] == k1[0] and len(set(k.tolist())) == 3
    assert cn.learner_keys([3], "teacher")[0] != k[0]
    u = cn.uniform(k, 10, 16)
    assert u.shape == (3, 16) and np.array_equal(u[1:2], cn.uniform(k1, 10, 16))
    assert np.array_equal(u, cn.uniform(k.view(np.int64), 10, 16))
    assert not np.array_equal(u, cn.uniform(k, 11, 16))
    with pytest.raises(ValueError, match="stream"):
        cn.learner_keys([0], "motor")
    with pytest.raises(ValueError, match="seeds"):
        cn.learner_keys([-1], "sensor")


def test_uniform_and_normal_distributions():
    k = cn.learner_keys(range(4), "sensor")
    u = np.concatenate([cn.uniform(k, s, 16) for s in range(500)]).ravel()
    assert u.min() > 0 and u.max() < 1
    assert stats.kstest(u, "uniform").pvalue > 1e-3
    g = np.concatenate([cn.normal(k, s, 8) for s in range(500)]).ravel()
    assert abs(g.mean()) < 0.05 and abs(g.std() - 1) < 0.03
    assert stats.kstest(g, "norm").pvalue > 1e-3
