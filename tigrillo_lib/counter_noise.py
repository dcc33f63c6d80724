"""Counter-based noise for the loop's small per-step draws (sensor impulses, teacher noise).

Draw ``j`` of loop step ``k`` for learner ``b`` is a pure function of ``(key_b, k, j)``, with
``key_b`` derived from learner b's own seed and a named stream. So a learner's noise does not
depend on the batch it runs in (as for the reservoir's noise, ``snn.noise``), a run resumes
from a step count alone, and nothing mutable is carried between steps.

The generator is splitmix64 (the finaliser ``mix64`` applied to ``key + counter * GOLDEN``),
the same function as ``snn.noise.mix64_int`` / ``mix64_torch`` (tested equal), here in NumPy
``uint64`` arithmetic: on the loop's ``[B, 4]`` arrays NumPy's per-op cost is about 1 us
against torch's 5-8 us, which makes this ~4x faster than ``mix64_torch`` for these sizes.
Each 64-bit word gives one uniform from its top 53 bits, ``(u + 0.5) / 2^53`` in (0, 1);
normals come from Box-Muller on pairs of uniforms.

Each use draws a fixed number ``n`` of values per step from its own stream; the stream name
separates uses (``STREAMS``), so never draw two different ``n`` from one stream key.

The loop's hot path draws many consecutive steps at once (``uniform_steps``, ``StepUniforms``):
the same 64-bit words, so bit for bit the same uniforms, at a fraction of the per-step cost
(about 20 NumPy calls per step otherwise). Normals are then made per step by
``normal_from_uniform`` from one step's ``[B, 2 n]`` block, the very expression (and array
layout) ``normal`` uses, so they too are the same bits.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from tigrillo_lib.infra.cache import family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("counter_noise", 1)

__all__ = ["STREAMS", "GOLDEN", "mix64", "seed_list", "learner_keys", "uniform", "normal",
           "uniform_steps", "normal_from_uniform", "StepUniforms"]


def _u64(v: int) -> np.ndarray:
    # 0-d arrays, not NumPy scalars: as operands of small arrays they are ~2.5x cheaper
    return np.array(v, dtype=np.uint64)


GOLDEN = _u64(0x9E3779B97F4A7C15)
_M1 = _u64(0xBF58476D1CE4E5B9)
_M2 = _u64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = (_u64(s) for s in (30, 27, 31, 11))
_INV53 = 2.0**-53
#: Stream numbers of the loop's noise sources (kept apart from one another).
STREAMS = {"sensor": 0x5E1, "teacher": 0x7EA}


def mix64(z: np.ndarray) -> np.ndarray:
    """splitmix64's finaliser on a ``uint64`` array (NumPy array integer arithmetic wraps
    silently; no ``errstate`` needed, which would cost more than the arithmetic here)."""
    z = np.asarray(z, dtype=np.uint64)
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


def seed_list(seeds: int | Sequence[int], n_learners: int | None = None) -> list[int]:
    """One seed per learner: a list as given, or an int ``s`` meaning ``s, s+1, ..., s+B-1``
    with ``B = n_learners`` (default 1). Checks the count and that seeds are >= 0."""
    if isinstance(seeds, int | np.integer):
        seeds = [int(seeds) + b for b in range(1 if n_learners is None else n_learners)]
    seeds = [int(s) for s in seeds]
    if n_learners is not None and len(seeds) != n_learners:
        raise ValueError(f"seeds has {len(seeds)} entries, expected n_learners = {n_learners}")
    if not seeds:
        raise ValueError("seeds must name at least one learner, got an empty list")
    if any(s < 0 for s in seeds):
        raise ValueError(f"seeds must be >= 0, got {seeds}")
    return seeds


def learner_keys(seeds: Sequence[int], stream: str) -> np.ndarray:
    """One 64-bit key (``uint64 [B]``) per learner seed, for the named stream."""
    if stream not in STREAMS:
        raise ValueError(f"stream must be one of {sorted(STREAMS)}, got {stream!r}")
    s = np.asarray(list(seeds), dtype=np.int64)
    if s.ndim != 1 or s.size == 0 or np.any(s < 0):
        raise ValueError(f"seeds must be a non-empty list of ints >= 0, got {list(seeds)!r}")
    k = mix64(s.astype(np.uint64) * GOLDEN + _u64(0x2545F4914F6CDD1D))
    return mix64(k ^ np.full_like(k, STREAMS[stream]) * _M2)


def _as_keys(keys) -> np.ndarray:
    k = np.asarray(keys)
    if k.dtype == np.int64:
        k = k.view(np.uint64)
    if k.dtype != np.uint64 or k.ndim != 1:
        raise ValueError(f"keys must be a 1-D uint64 (or int64) array, got {k.dtype} {k.shape}")
    return k


def uniform(keys, step: int, n: int) -> np.ndarray:
    """``[B, n]`` uniforms in (0, 1): draws ``0..n-1`` of loop step ``step`` of each key.

    Draw j of step k uses the word ``mix64(key + (k n + j) GOLDEN)``, its top 53 bits as
    ``(w + 0.5) / 2^53``.
    """
    k = _as_keys(keys)
    ctr = (np.arange(step * n, step * n + n, dtype=np.uint64) * GOLDEN)[None, :]
    z = mix64(k[:, None] + ctr)
    return ((z >> _S11).astype(np.float64) + 0.5) * _INV53


def normal(keys, step: int, n: int) -> np.ndarray:
    """``[B, n]`` standard normals (Box-Muller on ``uniform(keys, step, 2 n)``)."""
    return normal_from_uniform(uniform(keys, step, 2 * n), n)


def normal_from_uniform(u: np.ndarray, n: int) -> np.ndarray:
    """Box-Muller on one step's uniforms ``u[B, 2 n]`` -> ``[B, n]`` normals (as ``normal``)."""
    return np.sqrt(-2.0 * np.log(u[:, :n])) * np.cos(2.0 * np.pi * u[:, n:])


def uniform_steps(keys, step: int, n_steps: int, n: int) -> np.ndarray:
    """``[n_steps, B, n]``: ``uniform(keys, step + i, n)`` for ``i = 0..n_steps-1`` in one go.

    The same words as the per-step calls (integer arithmetic, then the same conversion), so
    bit for bit the same values.
    """
    if step < 0 or n_steps < 0 or n < 1:
        raise ValueError(f"step = {step}, n_steps = {n_steps}, n = {n}; allowed: step >= 0, "
                         "n_steps >= 0, n >= 1")
    k = _as_keys(keys)
    ctr = np.arange(step * n, (step + n_steps) * n, dtype=np.uint64) * GOLDEN
    z = mix64(k[None, :, None] + ctr.reshape(n_steps, 1, n))
    return ((z >> _S11).astype(np.float64) + 0.5) * _INV53


class StepUniforms:
    """``at(step)`` = ``uniform(keys, step, n)`` (``[B, n]``), drawn ``block`` steps at a time.

    For a loop that asks for consecutive steps: one vectorised draw per block instead of about
    20 small NumPy calls per step. Any step may be asked for, in any order (a step outside the
    current block starts a new block there).
    """

    def __init__(self, keys, n: int, block: int = 250):
        if not (isinstance(block, int) and block >= 1):
            raise ValueError(f"block = {block!r}; allowed: an int >= 1")
        self.keys, self.n, self.block = _as_keys(keys), int(n), block
        self._start, self._u = 0, None

    def at(self, step: int) -> np.ndarray:
        i = step - self._start
        if self._u is None or not 0 <= i < self.block:
            self._start, i = step, 0
            self._u = uniform_steps(self.keys, step, self.block, self.n)
        return self._u[i]
