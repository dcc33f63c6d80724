"""Counter-based Gaussian noise, bit-identical in torch and in the C++ kernel.

Sample ``c`` of stream ``key`` is a pure function of ``(key, c)``, made by Marsaglia & Tsang's
128-strip ziggurat (32-bit variant, RNOR). Its first candidate is one half of the 64-bit word
``mix64(key + (c >> 1) GOLDEN)`` (splitmix64's finaliser; high half for even c, low for odd),
so one hash serves two samples; the rare extra words are ``mix64(key2 + (256 c + a) GOLDEN)``,
``a = 0, 1, ...``, ``key2 = key ^ KEY2_XOR``. The fast path (about 99 % of samples) is integer
work and one multiply, done vectorised in torch;
the rare wedge and tail paths run the very same scalar code (Python ``math``, i.e. the C
library's ``exp``/``log``, as the kernel does), so both paths give the same bits.

Why not ``torch.randn``: at the paper scale the reservoir needs 12 million draws per simulated
second; ``torch.randn`` (float64) costs about 40 ns a draw here, the kernel's ziggurat ~2 ns.
A counter-based stream also makes a run independent of how it is cut into windows.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import torch

GOLDEN = 0x9E3779B97F4A7C15
_M1 = 0xBF58476D1CE4E5B9
_M2 = 0x94D049BB133111EB
_MASK = (1 << 64) - 1
ATTEMPT_STRIDE = 256
ZIG_R = 3.442619855899
KEY2_XOR = 0x5851F42D4C957F2D


def _signed(x: int) -> int:
    x &= _MASK
    return x - (1 << 64) if x >= 1 << 63 else x


def mix64_int(z: int) -> int:
    """splitmix64's finaliser on Python ints (the reference)."""
    z &= _MASK
    z = ((z ^ (z >> 30)) * _M1) & _MASK
    z = ((z ^ (z >> 27)) * _M2) & _MASK
    return z ^ (z >> 31)


def stream_key(seed: int, stream: int = 0) -> int:
    """A 64-bit stream key (as a signed int64) from a user seed and a stream number."""
    return _signed(mix64_int(mix64_int(int(seed) * GOLDEN + 0x1234567) ^ (int(stream) * _M2)))


def _srl(x: torch.Tensor, s: int) -> torch.Tensor:
    """Logical right shift of int64 tensors."""
    return (x >> s) & ((1 << (64 - s)) - 1)


def mix64_torch(z: torch.Tensor) -> torch.Tensor:
    """splitmix64's finaliser on int64 tensors (wrapping arithmetic)."""
    z = (z ^ _srl(z, 30)) * _signed(_M1)
    z = (z ^ _srl(z, 27)) * _signed(_M2)
    return z ^ _srl(z, 31)


@functools.cache
def ziggurat_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Marsaglia & Tsang's RNOR tables ``kn`` (int64), ``wn``, ``fn`` (float64), 128 strips."""
    m1 = 2147483648.0
    dn = tn = ZIG_R
    vn = 9.91256303526217e-3
    kn = np.zeros(128, dtype=np.int64)
    wn = np.zeros(128)
    fn = np.zeros(128)
    q = vn / math.exp(-0.5 * dn * dn)
    kn[0] = int((dn / q) * m1)
    kn[1] = 0
    wn[0] = q / m1
    wn[127] = dn / m1
    fn[0] = 1.0
    fn[127] = math.exp(-0.5 * dn * dn)
    for i in range(126, 0, -1):
        dn = math.sqrt(-2.0 * math.log(vn / dn + math.exp(-0.5 * dn * dn)))
        kn[i + 1] = int((dn / tn) * m1)
        tn = dn
        fn[i] = math.exp(-0.5 * dn * dn)
        wn[i] = dn / m1
    return kn, wn, fn


def _extra(key: int, c: int, a: int) -> int:
    return mix64_int((key ^ KEY2_XOR) + (c * ATTEMPT_STRIDE + a) * GOLDEN)


def _s32(x: int) -> int:
    x &= 0xFFFFFFFF
    return x - (1 << 32) if x >= 1 << 31 else x


def gauss_scalar(key: int, c: int) -> float:
    """Standard normal sample ``c`` of stream ``key`` (the reference; same code as the kernel)."""
    kn, wn, fn = ziggurat_tables()
    w0 = mix64_int(key + (c >> 1) * GOLDEN)
    hz = _s32(w0 if c & 1 else w0 >> 32)
    a = 0
    while True:
        iz = hz & 127
        if abs(hz) < kn[iz]:
            return hz * float(wn[iz])
        z = _extra(key, c, a)
        a += 1
        u = (z & 0xFFFFFFFF) * 2.3283064365386963e-10
        if iz == 0:
            while True:
                z2 = _extra(key, c, a)
                a += 1
                u1 = ((z2 >> 32) + 0.5) * 2.3283064365386963e-10
                u2 = ((z2 & 0xFFFFFFFF) + 0.5) * 2.3283064365386963e-10
                x = -math.log(u1) / ZIG_R
                y = -math.log(u2)
                if y + y >= x * x:
                    return ZIG_R + x if hz > 0 else -(ZIG_R + x)
        x = hz * float(wn[iz])
        if float(fn[iz]) + u * (float(fn[iz - 1]) - float(fn[iz])) < math.exp(-0.5 * x * x):
            return x
        z = _extra(key, c, a)
        a += 1
        hz = _s32(z >> 32)


def gauss_torch(key: int, counters: torch.Tensor) -> torch.Tensor:
    """Standard normal samples (float64) for int64 ``counters`` of stream ``key``."""
    kn, wn, _ = ziggurat_tables()
    c = counters.to(torch.int64)
    z = mix64_torch(key + (c >> 1) * _signed(GOLDEN))
    low = ((z & 0xFFFFFFFF) ^ 0x80000000) - 0x80000000  # signed low half
    hz = torch.where((c & 1).bool(), low, z >> 32)  # z >> 32: the signed high half
    iz = hz & 127
    fast = hz.abs() < torch.from_numpy(kn)[iz]
    out = hz.to(torch.float64) * torch.from_numpy(wn)[iz]
    slow = torch.nonzero(~fast).flatten()
    if slow.numel():
        cs = c[slow].tolist()
        out[slow] = torch.tensor([gauss_scalar(key, ci) for ci in cs], dtype=torch.float64)
    return out
