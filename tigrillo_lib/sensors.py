"""The sensor path: knee angles (degrees) -> the DC values driving the four sensor populations.

SPEC §4 (the authors' code), every 20 ms loop step, for each of the four knees [FL, FR, HL, HR]:

1. ``x = (angle_deg - 5) / 25``;
2. a causal low-pass Butterworth filter, order 3, cut-off 3 Hz at 50 Hz sampling, streamed
   one sample at a time with an explicit per-channel state;
3. front legs ``(x - 0.2) * 3``, hind legs ``x * 2``;
4. during learning only, impulse noise: each channel, with probability 0.01 per step, gets a
   value uniform in [-0.5, 0.5] plus a small Gaussian (SD 0.05, our choice: "small" in SPEC);
   the authors' script drew U(-0.5, 4.5) + N(0, 0.01^2) instead (SPEC §3b; the ``code``
   preset, ``SensorConfig.impulse_low`` / ``impulse_high`` / ``impulse_gauss_sd``);
5. the result is the DC value of the sensor population (the reservoir converts it to a current,
   0.04 nA per unit, in its own config).

Beyond the paper (study 09, section 13; FINDINGS §2), ``SensorConfig.joint = "hip"`` reads the four hips instead:
each hip angle ``a`` first becomes a knee-equivalent angle ``hip_shift_deg + hip_gain * a``
(per leg), then takes the path above unchanged. The map is fixed per gait so that, under the
teacher, the knee-equivalent angle has the knee's mean and SD
(``experiments.hip_sensor_map``): the sensor populations then work at the operating point
the paper's knees give them.

The filter is designed once with ``scipy.signal.butter`` and streamed in the transposed direct
form II of ``scipy.signal.lfilter``, written as a state-space step ``z' = z A^T + k b_z``,
``y = b_0 k + z_0``, so a streamed run equals ``lfilter`` on the whole signal (to rounding;
tested). Because the filter is linear with unit DC gain, it runs on the raw knee angle ``k``
and the normalisation ``(y - 5) / 25`` is folded into the per-leg map after it (one fused op):
that is exactly the SPEC's order (normalise, then filter), since filtering ``(k - 5) / 25`` from
state ``z_x`` equals ``(filter(k) - 5) / 25`` from state ``z = 25 z_x + 5 zi`` (``zi`` the
steady state for a unit input). So ``SensorState.z[B, 4, order]`` is lfilter's ``zi`` for the
knee-angle signal, in degrees; a "zero" start (``init_state`` without ``knee_deg``) is the
normalised signal's zero state, as lfilter's default. This keeps the step to a handful of torch
ops (it sits on the 20 ms loop's hot path).

Difference from the authors' filtering. Their loop re-filtered a sliding window of the last 15
raw samples every step and kept the window's last output. Read as ``lfilter`` from a zero state
over the window (our reading), that is a 15-tap FIR truncation of the Butterworth impulse
response: its DC gain is ``sum(h[:15]) = 1.073`` (the window ends near the step response's 8.4 %
overshoot), so a constant knee angle comes out 7.3 % too large; at the 1.44 Hz gait frequency
it passes 0.970 of the amplitude with 61.5 deg of lag, against 0.995 and 56.9 deg for the causal
filter (``tests/test_sensors.py`` recomputes these numbers). Our causal filter has unit DC gain
and no window edge; it is the SPEC's choice.

Noise is counter-based (``counter_noise``): the draws of loop step k for learner b are a pure
function of (learner b's seed, k), so ``step`` is a pure function of its arguments, a learner's
noise does not depend on the batch it is in, and a saved state (filter state, keys, step count)
resumes the same stream. The step count advances every step, learning or not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import scipy.signal
import torch

from tigrillo_lib import cpg
from tigrillo_lib.infra.cache import family

from . import counter_noise

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("sensors", 1, counter_noise.VERSION)

__all__ = ["SensorConfig", "SensorState", "SensorPath", "N_SENSORS", "JOINTS"]

#: One sensor per leg, leg order [FL, FR, HL, HR].
N_SENSORS = 4
LEG_ORDER = cpg.LEGS
#: The joints a sensor can read (``SensorConfig.joint``); "knee" is the paper's.
JOINTS = ("knee", "hip")
_DTYPES = {"float64": torch.float64, "float32": torch.float32}


@dataclass(frozen=True)
class SensorConfig:
    """Numbers of the sensor path (SPEC §4; all from the authors' code unless marked)."""

    knee_offset_deg: float = 5.0
    knee_scale_deg: float = 25.0
    filter_order: int = 3
    cutoff_hz: float = 3.0
    sample_hz: float = cpg.SAMPLE_HZ  # one sample per 20 ms loop step
    front_shift: float = 0.2  # front legs: (x - front_shift) * front_gain
    front_gain: float = 3.0
    hind_gain: float = 2.0  # hind legs: x * hind_gain
    impulse_prob: float = 0.01  # per channel and step, during learning only
    #: The impulse is uniform in [impulse_low, impulse_high) (SPEC §4's "+-0.5"; the authors'
    #: script: -0.5, 4.5) ...
    impulse_low: float = -0.5
    impulse_high: float = 0.5
    impulse_gauss_sd: float = 0.05  # ... plus N(0, sd^2) (choice: "small Gaussian"; script 0.01)
    dtype: str = "float64"
    #: The joints the sensors read: "knee" (the paper) or "hip" (beyond the paper: each hip
    #: angle a as the knee-equivalent ``hip_shift_deg + hip_gain * a``, per leg [FL, FR, HL,
    #: HR]; the map applies only to "hip" and is left at its identity default for "knee").
    joint: str = "knee"
    hip_gain: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    hip_shift_deg: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        def check(name, ok, allowed):
            if not ok:
                raise ValueError(f"SensorConfig.{name} must be {allowed}, got {getattr(self, name)!r}")

        def finite(name):
            v = getattr(self, name)
            return isinstance(v, int | float) and math.isfinite(v)

        check("knee_scale_deg", finite("knee_scale_deg") and self.knee_scale_deg != 0,
              "a finite non-zero number")
        for name in ("knee_offset_deg", "front_shift", "front_gain", "hind_gain"):
            check(name, finite(name), "a finite number")
        check("filter_order", isinstance(self.filter_order, int) and 1 <= self.filter_order <= 8,
              "an int in [1, 8]")
        check("sample_hz", finite("sample_hz") and self.sample_hz > 0, "a finite number > 0")
        check("cutoff_hz", finite("cutoff_hz") and 0 < self.cutoff_hz < self.sample_hz / 2,
              f"in (0, sample_hz / 2 = {self.sample_hz / 2})")
        check("impulse_prob", finite("impulse_prob") and 0 <= self.impulse_prob <= 1, "in [0, 1]")
        check("impulse_low", finite("impulse_low"), "a finite number")
        check("impulse_high", finite("impulse_high") and self.impulse_high >= self.impulse_low,
              f"a finite number >= impulse_low = {self.impulse_low!r}")
        check("impulse_gauss_sd", finite("impulse_gauss_sd") and self.impulse_gauss_sd >= 0,
              "a finite number >= 0")
        check("dtype", self.dtype in _DTYPES, f"one of {sorted(_DTYPES)}")
        check("joint", self.joint in JOINTS, f"one of {list(JOINTS)}")

        def legs(name, ok, allowed):
            v = getattr(self, name)
            try:
                vals = tuple(float(x) for x in v if not isinstance(x, bool | str))
                good = len(vals) == len(v) == N_SENSORS and all(math.isfinite(x) and ok(x)
                                                                for x in vals)
            except (TypeError, ValueError):
                good = False
            check(name, good, f"{N_SENSORS} {allowed}, one per leg {list(LEG_ORDER)}")
            object.__setattr__(self, name, vals)  # lists (a JSON round trip) as tuples

        legs("hip_gain", lambda x: x != 0, "finite non-zero numbers")
        legs("hip_shift_deg", lambda x: True, "finite numbers")
        if self.joint == "knee":
            for name in ("hip_gain", "hip_shift_deg"):
                default = SensorConfig.__dataclass_fields__[name].default
                check(name, getattr(self, name) == default,
                      f"the default {default} when joint = 'knee' (the map applies to 'hip' only)")

    def butter(self) -> tuple[np.ndarray, np.ndarray]:
        """The filter's ``(b, a)`` from ``scipy.signal.butter`` (low-pass, digital)."""
        b, a = scipy.signal.butter(self.filter_order, self.cutoff_hz, btype="low", fs=self.sample_hz)
        return b, a


class SensorState(NamedTuple):
    """Filter state ``z[B, 4, order]`` (lfilter's zi of the knee angle, degrees), the noise keys
    ``keys[B]`` (int64, one per learner seed) and the loop step count ``step``."""

    z: torch.Tensor
    keys: torch.Tensor
    step: int


class LowPass:
    """A causal digital Butterworth low-pass (``scipy.signal.butter``) streamed one sample at a
    time over any number of channels: lfilter's transposed direct form II as the state-space
    step of the module docstring. State ``z[..., order]``; :meth:`steady_state` is lfilter's
    ``zi * x`` (the state after a constant input ``x`` forever)."""

    def __init__(self, order: int, cutoff_hz: float, sample_hz: float,
                 dtype: torch.dtype = torch.float64):
        b, a = scipy.signal.butter(order, cutoff_hz, btype="low", fs=sample_hz)
        self.b, self.a = b, a
        A = np.zeros((order, order))
        A[:, 0] = -a[1:]
        A[np.arange(order - 1), np.arange(1, order)] = 1.0
        self._AT = torch.tensor(A.T, dtype=dtype)
        self._bz = torch.tensor(b[1:] - a[1:] * b[0], dtype=dtype)
        self._b0 = float(b[0])
        self.zi = torch.tensor(scipy.signal.lfilter_zi(b, a), dtype=dtype)

    def steady_state(self, x: torch.Tensor) -> torch.Tensor:
        return x.unsqueeze(-1) * self.zi

    def step(self, z: torch.Tensor, k: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One sample ``k[...]`` of every channel: ``(z_new, y)``."""
        y = torch.add(z[..., 0], k, alpha=self._b0)
        z_new = torch.addcmul(z @ self._AT, k.unsqueeze(-1), self._bz)
        return z_new, y


class SensorPath:
    """The sensor path for B learners; holds only constants (the state is explicit).

    ``init_state(B, seeds)`` -> SensorState; ``step(state, knee_deg[B, 4], learning)`` ->
    ``(state, values[B, 4])``. ``learning`` is a bool for all learners or a bool mask ``[B]``;
    noise is drawn only when some learner learns and added only where it does.
    """

    def __init__(self, config: SensorConfig | None = None):
        self.config = cfg = config or SensorConfig()
        self.dtype = _DTYPES[cfg.dtype]
        self._lp = lp = LowPass(cfg.filter_order, cfg.cutoff_hz, cfg.sample_hz, self.dtype)
        self.b, self.a = lp.b, lp.a
        self._AT, self._bz, self._b0, self._zi = lp._AT, lp._bz, lp._b0, lp.zi
        front = np.array([1.0, 1.0, 0.0, 0.0])
        gain = front * cfg.front_gain + (1 - front) * cfg.hind_gain
        shift = -front * cfg.front_shift * cfg.front_gain
        self._gain = torch.tensor(gain, dtype=self.dtype)
        self._shift = torch.tensor(shift, dtype=self.dtype)
        # the normalisation folded into the leg map: v = y_knee * out_gain + out_shift
        off, scale = cfg.knee_offset_deg, cfg.knee_scale_deg
        self._out_gain = torch.tensor(gain / scale, dtype=self.dtype)
        self._out_shift = torch.tensor(shift - gain * off / scale, dtype=self.dtype)

        self._hip_gain = np.asarray(cfg.hip_gain, dtype=float)
        self._hip_shift = np.asarray(cfg.hip_shift_deg, dtype=float)

    # -- pieces, each usable alone ----------------------------------------------------------
    def knee_equivalent(self, angle_deg: np.ndarray) -> np.ndarray:
        """The sensed joints' angles ``[..., 4]`` (degrees) as the knee angles the path takes:
        the knees as they are (``joint = "knee"``), or each hip ``a`` as
        ``hip_shift_deg + hip_gain * a`` (``joint = "hip"``)."""
        if self.config.joint == "knee":
            return angle_deg
        return self._hip_shift + self._hip_gain * np.asarray(angle_deg, dtype=float)

    def normalise(self, knee_deg: torch.Tensor) -> torch.Tensor:
        """``x = (angle - knee_offset_deg) / knee_scale_deg``."""
        return (knee_deg.to(self.dtype) - self.config.knee_offset_deg) / self.config.knee_scale_deg

    def leg_map(self, x: torch.Tensor) -> torch.Tensor:
        """Front legs ``(x - front_shift) * front_gain``, hind legs ``x * hind_gain``."""
        return torch.addcmul(self._shift, x, self._gain)

    @property
    def dc_gain(self) -> float:
        """The filter's gain at 0 Hz (1 for a Butterworth low-pass)."""
        return float(np.sum(self.b) / np.sum(self.a))

    # -- state -------------------------------------------------------------------------------
    def init_state(
        self,
        n_learners: int,
        seeds: int | list[int] | tuple[int, ...] = 0,
        knee_deg: torch.Tensor | float | None = None,
    ) -> SensorState:
        """A fresh state for ``n_learners``: seeds one per learner, or an int ``s`` meaning
        ``s, s+1, ...`` (as ``force.init_rls``). The filter starts at the normalised signal's
        zero state, or, given ``knee_deg`` (a number, ``[4]`` or ``[B, 4]``), at the steady
        state for that constant angle (no start-up transient)."""
        if not isinstance(n_learners, int) or n_learners < 1:
            raise ValueError(f"n_learners must be an int >= 1, got {n_learners!r}")
        keys = counter_noise.learner_keys(counter_noise.seed_list(seeds, n_learners), "sensor")
        shape = (n_learners, N_SENSORS)
        # state in knee-angle units: the steady state for a constant angle (the offset itself
        # for the normalised signal's zero state)
        k = self.config.knee_offset_deg if knee_deg is None else knee_deg
        k = torch.as_tensor(k, dtype=self.dtype)
        try:
            k = torch.broadcast_to(k, shape)
        except RuntimeError as exc:
            raise ValueError(
                f"knee_deg must be a number, [4] or [{n_learners}, 4], got {tuple(k.shape)}"
            ) from exc
        z = k.unsqueeze(-1) * self._zi
        return SensorState(z=z.contiguous(), keys=torch.from_numpy(keys.view(np.int64)), step=0)

    #: Uniforms per learner and step the impulse noise draws (fire, amplitude, 2 for Box-Muller).
    DRAWS_PER_STEP = 4 * N_SENSORS

    def impulse_noise(self, state: SensorState, learning: bool | torch.Tensor,
                      draws: np.ndarray | None = None) -> np.ndarray | None:
        """The impulse noise ``[B, 4]`` of this step (None when no impulse fires).

        draws: this step's uniforms ``counter_noise.uniform(keys, state.step, DRAWS_PER_STEP)``
        if the caller drew them already (``counter_noise.StepUniforms``, many steps at once);
        the same numbers either way.
        """
        cfg = self.config
        n = N_SENSORS
        u = (counter_noise.uniform(state.keys.numpy(), state.step, self.DRAWS_PER_STEP)
             if draws is None else draws)
        fire = u[:, :n] < cfg.impulse_prob
        if learning is not True:
            fire &= np.asarray(learning, dtype=bool).reshape(-1, 1)
        if not fire.any():
            return None
        lo, hi = cfg.impulse_low, cfg.impulse_high
        g = np.sqrt(-2.0 * np.log(u[:, 2 * n : 3 * n])) * np.cos(2.0 * np.pi * u[:, 3 * n :])
        a = u[:, n : 2 * n]
        # U(lo, hi): a range symmetric about 0 keeps the half-width form (2a - 1) w, so every
        # range a half width could give draws the numbers it always did (for (-0.5, 0.5) the
        # general form gives the same bits too; for other widths it differs in the last bits)
        uni = (2.0 * a - 1.0) * hi if lo == -hi else lo + (hi - lo) * a
        amp = uni + cfg.impulse_gauss_sd * g  # U(lo, hi) + N(0, sd^2)
        return np.where(fire, amp, 0.0)

    # -- the step ----------------------------------------------------------------------------
    def filter_step(self, z: torch.Tensor, k: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """One sample of the low-pass for every channel: ``(z_new, y)``; k ``[B, 4]``."""
        return self._lp.step(z, k)

    def step(
        self, state: SensorState, knee_deg: torch.Tensor, learning: bool | torch.Tensor = False,
        draws: np.ndarray | None = None,
    ) -> tuple[SensorState, torch.Tensor]:
        """Knee angles ``[B, 4]`` (degrees; tensor or array) -> ``(new_state, values[B, 4])``. Pure.

        ``values = leg_map(normalise(lowpass(knee)))`` plus, where learning, impulse noise
        (``draws``: this step's uniforms if already drawn, see :meth:`impulse_noise`).
        """
        z, y = self.filter_step(state.z, torch.as_tensor(knee_deg, dtype=self.dtype))
        v = torch.addcmul(self._out_shift, y, self._out_gain)
        nxt = SensorState(z=z, keys=state.keys, step=state.step + 1)
        if learning is False:
            return nxt, v
        noise = self.impulse_noise(state, learning, draws)
        if noise is not None:
            v.add_(torch.from_numpy(noise).to(self.dtype))
        return nxt, v
