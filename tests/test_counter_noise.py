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


def test_blocks_of_steps_are_the_per_step_draws_bit_for_bit():
    k = cn.learner_keys([2, 9, 4], "teacher")
    blk = cn.uniform_steps(k, 37, 60, 8)
    assert blk.shape == (60, 3, 8)
    per = np.stack([cn.uniform(k, 37 + i, 8) for i in range(60)])
    assert np.array_equal(blk.view(np.uint64), per.view(np.uint64))
    # normals from one step's block are those of `normal`
    for i in (0, 17, 59):
        assert np.array_equal(cn.normal_from_uniform(blk[i], 4), cn.normal(k, 37 + i, 4))
    # the streaming helper: blocks restart wherever asked, any order
    s = cn.StepUniforms(k, 8, block=7)
    for step in [0, 1, 6, 7, 8, 30, 3, 3, 100, 99]:
        assert np.array_equal(s.at(step), cn.uniform(k, step, 8))
    assert cn.uniform_steps(k, 5, 0, 8).shape == (0, 3, 8)
    with pytest.raises(ValueError, match="n_steps"):
        cn.uniform_steps(k, 0, -1, 8)
    with pytest.raises(ValueError, match="block"):
        cn.StepUniforms(k, 8, block=0)
