"""The coupled-oscillator CPG of the paper (§2.2, eqs. 1-3, Table 1), integrated in batches.

Four phase oscillators, one per hip, leg order ``[FL, FR, HL, HR]``::

    dr_i/dt   = gamma (mu_i - r_i^2) r_i                       mu_i = A_i^2   (eq. 1)
    dphi_i/dt = omega + sum_j w sin(phi_j - phi_i - psi_ij)                   (eqs. 1, 3)
    lambda_i  = r_i cos(phi_L(phi_i, d_i)) + o_i          (degrees)           (eqs. 1, 2)

with ``gamma = 0.1 /s`` and ``w = 5 /s`` for all pairs (authors' code), explicit Euler for the
phases at ``dt = 1 ms``, initial state ``r = 1``, ``phi_i = pi d_i`` (code).

Choices, stated once here and in ``notebooks/02_gait_search.py``:

- **Amplitude.** Table 1's "amplitude" ``A`` is the settled amplitude; ``mu = A^2`` (SPEC §2).
- **Phase-offset convention.** ``psi_ij = po_j - po_i`` with ``po_FL = 0`` (SPEC, authors'
  target generator): at the locked state ``phi_i = phi_FL + po_i``, i.e. leg ``i`` *leads* FL
  by ``po_i``. Paper eq. 3 (``sin(phi_FL - phi_FR - po_FR)``) makes FR *lag* by ``po_FR``;
  ``CPGConfig(phase_convention="lag")`` reaches it. The FL-FR relation (walking ~180 deg,
  bounding 0) is the same under both; for the hind legs the two conventions mirror the
  footfall sequence (lead: FL-HL-FR-HR, lag: FL-HR-FR-HL).
- **Radius integrator.** The radius equation is decoupled and has a closed-form flow
  (``u = r^2`` is logistic), which the default ``radius_step="exact"`` uses. Explicit Euler
  on it at 1 ms is stable only while ``2 gamma mu dt < 2``, i.e. ``A < 100 deg``, and
  non-monotone above ``A = 70.7 deg``; Table 1 allows up to 140 deg (the authors' code
  searched ``mu <= 2000``, ``A <= 44.7 deg``, where Euler is fine). ``radius_step="euler"``
  is kept as the ablation and refuses amplitudes where its step overshoots.
- **Stance.** The warped phase ``phi_L`` runs through ``[0, pi)`` during the first fraction
  ``d`` of each cycle ("stance", eq. 2) and through ``[pi, 2 pi)`` in the rest ("swing").

Outputs are hip targets in degrees at 1 ms (sample ``k`` at ``t = k dt``; the physics step
from ``t_k`` to ``t_{k+1}`` uses it) and decimated to 50 Hz (one value per 20 ms loop step,
the value at the start of the step: ``targets_1ms[..., ::20, :]``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from tigrillo_lib.infra.cache import family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("cpg", 1)

#: Leg order everywhere.
LEGS = ("FL", "FR", "HL", "HR")
GAITS = ("walking", "bounding")

#: Paper Table 1: the nine searched parameters and their ranges (physical units).
TABLE1: dict[str, tuple[float, float]] = {
    "amplitude_front_deg": (20.0, 140.0),
    "amplitude_hind_deg": (20.0, 140.0),
    "duty_front": (0.15, 0.85),
    "duty_hind": (0.15, 0.85),
    "offset_front_deg": (-60.0, 60.0),
    "offset_hind_deg": (-60.0, 60.0),
    "po_fr_deg": (150.0, 210.0),
    "po_hl_deg": (240.0, 300.0),
    "po_hr_deg": (60.0, 120.0),
}

#: Bounding (SPEC §2): left and right legs in phase, po_FR = 0 and po_HR = po_HL; the rest
#: free. Table 1's walking range for po_HL does not apply (our choice: the whole circle, so
#: the search picks the front-hind relation; normalised 0.5 = 180 deg, hind pair in
#: anti-phase with the front pair).
BOUNDING_PO_HL_RANGE_DEG = (0.0, 360.0)

#: Frequencies the CPG accepts (not in Table 1; the paper fixes 1.44 Hz, speed control
#: varies it). Our choice of a generous physical range.
FREQUENCY_RANGE_HZ = (0.1, 5.0)
DEFAULT_FREQUENCY_HZ = 1.44
#: Loop period: one target per 20 ms brain-body step (50 Hz). The one definition of the loop's
#: period and sample rate: the body's control step, the loop and the sensor filters read it.
LOOP_PERIOD_MS = 20.0
LOOP_DT_S = LOOP_PERIOD_MS / 1000.0
SAMPLE_HZ = 1000.0 / LOOP_PERIOD_MS


def _check_range(field: str, value: float, lo: float, hi: float) -> None:
    if not (isinstance(value, int | float | np.floating | np.integer) and math.isfinite(value)):
        raise ValueError(f"{field}={value!r} must be a finite number in [{lo}, {hi}]")
    if not lo <= value <= hi:
        raise ValueError(f"{field}={value} is outside its range [{lo}, {hi}]")


@dataclass(frozen=True)
class CPGParams:
    """One gait's CPG parameters (Table 1), validated against the gait's search ranges.

    ``gait="walking"``: all nine fields in Table 1's ranges. ``gait="bounding"``: amplitudes,
    duties and offsets in Table 1's ranges, ``po_fr_deg == 0``, ``po_hr_deg == po_hl_deg``,
    ``po_hl_deg`` in ``BOUNDING_PO_HL_RANGE_DEG``. Values outside raise ``ValueError``.
    """

    amplitude_front_deg: float
    amplitude_hind_deg: float
    duty_front: float
    duty_hind: float
    offset_front_deg: float
    offset_hind_deg: float
    po_fr_deg: float
    po_hl_deg: float
    po_hr_deg: float
    frequency_hz: float = DEFAULT_FREQUENCY_HZ
    gait: str = "walking"

    #: The searched (free) fields of each gait, in normalised-vector order.
    FREE: ClassVar[dict[str, tuple[str, ...]]] = {
        "walking": tuple(TABLE1),
        "bounding": (
            "amplitude_front_deg", "amplitude_hind_deg", "duty_front", "duty_hind",
            "offset_front_deg", "offset_hind_deg", "po_hl_deg",
        ),
    }

    def __post_init__(self) -> None:
        if self.gait not in GAITS:
            raise ValueError(f"gait={self.gait!r} is not one of {GAITS}")
        for name, (lo, hi) in self.ranges(self.gait).items():
            _check_range(name, getattr(self, name), lo, hi)
        _check_range("frequency_hz", self.frequency_hz, *FREQUENCY_RANGE_HZ)
        if self.gait == "bounding":
            if self.po_fr_deg != 0.0:
                raise ValueError(f"po_fr_deg={self.po_fr_deg} must be 0 for gait='bounding'")
            if self.po_hr_deg != self.po_hl_deg:
                raise ValueError(
                    f"po_hr_deg={self.po_hr_deg} must equal po_hl_deg={self.po_hl_deg} "
                    "for gait='bounding'"
                )

    # ----------------------------------------------------------------- ranges and mapping
    @classmethod
    def ranges(cls, gait: str = "walking") -> dict[str, tuple[float, float]]:
        """The free fields of ``gait`` and their (physical) search ranges, in vector order."""
        if gait not in GAITS:
            raise ValueError(f"gait={gait!r} is not one of {GAITS}")
        out = {name: TABLE1[name] for name in cls.FREE[gait]}
        if gait == "bounding":
            out["po_hl_deg"] = BOUNDING_PO_HL_RANGE_DEG
        return out

    @classmethod
    def from_normalised(
        cls, x: Sequence[float] | np.ndarray, gait: str = "walking",
        frequency_hz: float = DEFAULT_FREQUENCY_HZ,
    ) -> CPGParams:
        """Map a normalised vector in ``[0, 1]^n`` (``n`` = free fields of ``gait``) to params."""
        ranges = cls.ranges(gait)
        x = np.asarray(x, dtype=float)
        if x.shape != (len(ranges),):
            raise ValueError(
                f"x has shape {x.shape}; gait={gait!r} needs shape ({len(ranges)},) "
                f"for fields {tuple(ranges)}"
            )
        values = {}
        for xi, (name, (lo, hi)) in zip(x, ranges.items(), strict=True):
            _check_range(f"normalised {name}", float(xi), 0.0, 1.0)
            values[name] = float(lo + xi * (hi - lo))
        if gait == "bounding":
            values["po_fr_deg"] = 0.0
            values["po_hr_deg"] = values["po_hl_deg"]
        return cls(**values, frequency_hz=frequency_hz, gait=gait)

    def to_normalised(self) -> np.ndarray:
        """The free fields mapped to ``[0, 1]`` (inverse of ``from_normalised``)."""
        return np.array(
            [(getattr(self, n) - lo) / (hi - lo) for n, (lo, hi) in self.ranges(self.gait).items()]
        )

    @classmethod
    def midpoint(cls, gait: str = "walking") -> CPGParams:
        """The centre of the search box (CMA-ES's initial mean)."""
        return cls.from_normalised(np.full(len(cls.FREE[gait]), 0.5), gait=gait)

    def with_frequency(self, frequency_hz: float) -> CPGParams:
        return dataclasses.replace(self, frequency_hz=frequency_hz)

    def as_dict(self) -> dict[str, float | str]:
        return dataclasses.asdict(self)

    # ----------------------------------------------------------------- per-leg arrays
    @property
    def omega_rad_per_s(self) -> float:
        return 2.0 * math.pi * self.frequency_hz

    def leg_arrays(self) -> dict[str, np.ndarray]:
        """Per-leg ``[4]`` arrays in leg order: amplitude_deg, duty, offset_deg, po_deg."""
        f, h = "front", "hind"
        return {
            "amplitude_deg": np.array([getattr(self, f"amplitude_{k}_deg") for k in (f, f, h, h)]),
            "duty": np.array([getattr(self, f"duty_{k}") for k in (f, f, h, h)]),
            "offset_deg": np.array([getattr(self, f"offset_{k}_deg") for k in (f, f, h, h)]),
            "po_deg": np.array([0.0, self.po_fr_deg, self.po_hl_deg, self.po_hr_deg]),
        }


@dataclass(frozen=True)
class CPGConfig:
    """Fixed constants of the oscillators and their integration (not searched)."""

    dt_ms: float = 1.0
    gamma_per_s: float = 0.1
    coupling_per_s: float = 5.0
    #: "lead": leg i leads FL by po_i (SPEC, authors' code); "lag": paper eq. 3 literally.
    phase_convention: str = "lead"
    #: "exact": closed-form radius flow; "euler": explicit Euler on eq. 1 (small A only).
    radius_step: str = "exact"

    def __post_init__(self) -> None:
        _check_range("dt_ms", self.dt_ms, 1e-3, 20.0)
        _check_range("gamma_per_s", self.gamma_per_s, 1e-6, 1e3)
        _check_range("coupling_per_s", self.coupling_per_s, 0.0, 1e3)
        if self.phase_convention not in ("lead", "lag"):
            raise ValueError(f"phase_convention={self.phase_convention!r} is not 'lead' or 'lag'")
        if self.radius_step not in ("exact", "euler"):
            raise ValueError(f"radius_step={self.radius_step!r} is not 'exact' or 'euler'")

    @property
    def steps_per_loop(self) -> int:
        n = LOOP_PERIOD_MS / self.dt_ms
        if abs(n - round(n)) > 1e-9:
            raise ValueError(f"dt_ms={self.dt_ms} must divide the {LOOP_PERIOD_MS} ms loop period")
        return int(round(n))


@dataclass(frozen=True)
class CPGTrace:
    """Integrated oscillators: ``[batch, time, legs]`` arrays sampled every ``dt``."""

    t_s: np.ndarray  # [T]
    r: np.ndarray  # [B, T, 4]
    phi_rad: np.ndarray  # [B, T, 4] unwrapped phase
    targets_deg: np.ndarray  # [B, T, 4] hip targets, degrees
    dt_ms: float

    def decimated(self, period_ms: float = LOOP_PERIOD_MS) -> np.ndarray:
        """Targets at one value per ``period_ms`` (50 Hz by default): ``[B, T // k, 4]``."""
        return decimate(self.targets_deg, period_ms / self.dt_ms)


# --------------------------------------------------------------------------- pure pieces
def warp_phase(phi: np.ndarray, duty: np.ndarray) -> np.ndarray:
    """Paper eq. 2: the duty-factor warp ``phi_L`` of a phase (radians, any shape, broadcast).

    ``phi mod 2 pi`` in ``[0, 2 pi d)`` (stance) maps linearly onto ``[0, pi)``; the rest
    (swing) onto ``[pi, 2 pi)``.
    """
    p = np.mod(phi, 2.0 * np.pi)
    duty = np.asarray(duty, dtype=float)
    stance = p / (2.0 * duty)
    swing = (p + 2.0 * np.pi * (1.0 - 2.0 * duty)) / (2.0 * (1.0 - duty))
    return np.where(p < 2.0 * np.pi * duty, stance, swing)


def in_stance(phi: np.ndarray, duty: np.ndarray) -> np.ndarray:
    """True where the warped phase is in stance (``phi_L < pi``)."""
    return np.mod(phi, 2.0 * np.pi) < 2.0 * np.pi * np.asarray(duty, dtype=float)


def decimate(x: np.ndarray, every: float) -> np.ndarray:
    """Every ``every``-th sample along axis -2 (time), starting with the first."""
    k = int(round(every))
    if k < 1 or abs(every - k) > 1e-9:
        raise ValueError(f"every={every} must be a positive integer number of samples")
    return x[..., ::k, :]


def hold(x: np.ndarray, every: int) -> np.ndarray:
    """Zero-order hold: repeat each sample along axis -2 ``every`` times (50 Hz -> 1 ms)."""
    if every < 1:
        raise ValueError(f"every={every} must be >= 1")
    return np.repeat(x, every, axis=-2)


def _check_leg_array(name: str, a: np.ndarray, batch: int | None) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    if a.ndim != 2 or a.shape[1] != 4 or (batch is not None and a.shape[0] != batch):
        want = f"({batch if batch is not None else 'batch'}, 4)"
        raise ValueError(f"{name} has shape {a.shape}; expected {want} [batch, legs]")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} contains non-finite values")
    return a


def integrate_arrays(
    amplitude_deg: np.ndarray,
    duty: np.ndarray,
    offset_deg: np.ndarray,
    po_deg: np.ndarray,
    omega_rad_per_s: np.ndarray,
    n_steps: int,
    config: CPGConfig = CPGConfig(),
    *,
    r0: np.ndarray | None = None,
    phi0_rad: np.ndarray | None = None,
) -> CPGTrace:
    """Integrate ``B`` independent 4-oscillator CPGs for ``n_steps`` samples (incl. t = 0).

    All per-leg inputs are ``[B, 4]`` arrays; ``omega_rad_per_s`` is ``[B]``. ``r0`` and
    ``phi0_rad`` (``[B, 4]``) default to the code's initial state ``r = 1``, ``phi = pi d``.
    Sample 0 is the initial state; sample ``k`` is after ``k`` Euler steps of ``dt``.
    """
    amplitude_deg = _check_leg_array("amplitude_deg", amplitude_deg, None)
    b = amplitude_deg.shape[0]
    duty = _check_leg_array("duty", duty, b)
    offset_deg = _check_leg_array("offset_deg", offset_deg, b)
    po_deg = _check_leg_array("po_deg", po_deg, b)
    omega = np.asarray(omega_rad_per_s, dtype=float)
    if omega.shape != (b,):
        raise ValueError(f"omega_rad_per_s has shape {omega.shape}; expected ({b},)")
    if not (isinstance(n_steps, int | np.integer) and n_steps >= 1):
        raise ValueError(f"n_steps={n_steps!r} must be an integer >= 1")
    if np.any(amplitude_deg <= 0):
        raise ValueError("amplitude_deg must be > 0")
    if np.any((duty <= 0) | (duty >= 1)):
        raise ValueError("duty must be in (0, 1)")
    r0 = np.ones((b, 4)) if r0 is None else _check_leg_array("r0", r0, b)
    if np.any(r0 <= 0):
        raise ValueError("r0 must be > 0")
    phi0 = np.pi * duty if phi0_rad is None else _check_leg_array("phi0_rad", phi0_rad, b)

    dt = config.dt_ms * 1e-3
    gamma, w = config.gamma_per_s, config.coupling_per_s
    mu = amplitude_deg**2
    t = np.arange(n_steps) * dt

    # Radius: decoupled from the phases, so its whole trajectory is computed at once.
    if config.radius_step == "exact":
        # u = r^2 obeys du/dt = 2 gamma (mu - u) u (logistic): closed-form flow.
        u0 = r0**2
        e = np.exp(-2.0 * gamma * mu[:, None, :] * t[None, :, None])
        r = np.sqrt(mu[:, None, :] * u0[:, None, :] / (u0[:, None, :] + (mu - u0)[:, None, :] * e))
    else:
        a_max = math.sqrt(1.0 / (2.0 * gamma * dt))
        if np.any(amplitude_deg >= a_max):
            raise ValueError(
                f"radius_step='euler' overshoots for amplitude_deg >= {a_max:.1f} at "
                f"dt_ms={config.dt_ms}, gamma_per_s={gamma} (got max {amplitude_deg.max():.1f}); "
                "use radius_step='exact'"
            )
        r = np.empty((b, n_steps, 4))
        r[:, 0] = r0
        rk = r0.copy()
        for k in range(1, n_steps):
            rk = rk + dt * gamma * (mu - rk * rk) * rk
            r[:, k] = rk

    # Phases: psi_ij = s (po_j - po_i), s = +1 (lead) or -1 (lag). With a uniform coupling w,
    # sum_j sin(phi_j - phi_i - psi_ij) = sum_j sin(th_j - th_i), th = phi - s po
    # = cos(th_i) S - sin(th_i) C with S = sum_j sin th_j, C = sum_j cos th_j (the j = i term
    # is sin 0 = 0). Same numbers as the double sum, 4x fewer operations per step.
    s = 1.0 if config.phase_convention == "lead" else -1.0
    spo = s * np.deg2rad(po_deg)
    phi = np.empty((n_steps, b, 4))  # time-major while integrating: contiguous writes
    phi[0] = phi0
    drift = np.broadcast_to((dt * omega)[:, None], (b, 4)).copy()
    wdt = w * dt
    # Only elementwise ufuncs (no matmul/BLAS, no reductions): every row of the batch gets
    # bit-identical numbers whatever the batch size, so a gait evaluated alone reproduces
    # its evaluation inside a CMA-ES generation exactly.
    th, sn, cs, a, c, ssum, csum = (np.empty((b, 4)) for _ in range(7))
    ssum1, csum1 = ssum[:, :1], csum[:, :1]
    pk = phi[0]
    for k in range(1, n_steps):  # in-place ufuncs on [B, 4]: a few microseconds per step
        np.subtract(pk, spo, out=th)
        np.sin(th, out=sn)
        np.cos(th, out=cs)
        np.add(sn[:, :1], sn[:, 1:2], out=ssum1)
        ssum1 += sn[:, 2:3]
        ssum1 += sn[:, 3:4]
        np.add(cs[:, :1], cs[:, 1:2], out=csum1)
        csum1 += cs[:, 2:3]
        csum1 += cs[:, 3:4]
        np.multiply(cs, ssum1, out=a)
        np.multiply(sn, csum1, out=c)
        a -= c
        a *= wdt
        a += drift
        np.add(pk, a, out=phi[k])
        pk = phi[k]
    phi = np.ascontiguousarray(phi.transpose(1, 0, 2))

    targets = r * np.cos(warp_phase(phi, duty[:, None, :])) + offset_deg[:, None, :]
    return CPGTrace(t_s=t, r=r, phi_rad=phi, targets_deg=targets, dt_ms=config.dt_ms)


def _stack(params: CPGParams | Sequence[CPGParams]) -> tuple[list[CPGParams], dict]:
    plist = [params] if isinstance(params, CPGParams) else list(params)
    if not plist or not all(isinstance(p, CPGParams) for p in plist):
        raise ValueError("params must be a CPGParams or a non-empty sequence of CPGParams")
    legs = [p.leg_arrays() for p in plist]
    arrays = {k: np.stack([leg[k] for leg in legs]) for k in legs[0]}
    arrays["omega_rad_per_s"] = np.array([p.omega_rad_per_s for p in plist])
    return plist, arrays


def n_samples(duration_s: float, config: CPGConfig = CPGConfig()) -> int:
    """Samples in ``duration_s`` at ``dt`` (a whole number of 20 ms loop steps)."""
    _check_range("duration_s", duration_s, 0.0, 1e5)
    per_loop = config.steps_per_loop
    n_loops = int(round(duration_s * 1000.0 / LOOP_PERIOD_MS))
    if n_loops < 1:
        raise ValueError(f"duration_s={duration_s} must be at least one {LOOP_PERIOD_MS} ms step")
    return n_loops * per_loop


def integrate(
    params: CPGParams | Sequence[CPGParams],
    duration_s: float,
    config: CPGConfig = CPGConfig(),
) -> CPGTrace:
    """Integrate one or many parameter sets for ``duration_s`` (``[B, T, 4]`` outputs)."""
    _, a = _stack(params)
    return integrate_arrays(
        a["amplitude_deg"], a["duty"], a["offset_deg"], a["po_deg"], a["omega_rad_per_s"],
        n_samples(duration_s, config), config,
    )


def targets(
    params: CPGParams | Sequence[CPGParams],
    duration_s: float,
    *,
    rate: str = "1ms",
    config: CPGConfig = CPGConfig(),
) -> np.ndarray:
    """Hip targets in degrees, ``[B, T, 4]``: ``rate="1ms"`` (every ``dt``) or ``"50hz"``."""
    if rate not in ("1ms", "50hz"):
        raise ValueError(f"rate={rate!r} is not '1ms' or '50hz'")
    trace = integrate(params, duration_s, config)
    return trace.targets_deg if rate == "1ms" else trace.decimated()


def targets_at_frequencies(
    params: CPGParams,
    frequencies_hz: Sequence[float],
    duration_s: float,
    *,
    rate: str = "50hz",
    config: CPGConfig = CPGConfig(),
) -> np.ndarray:
    """One gait played at several frequencies (speed control): ``[F, T, 4]`` degrees."""
    if not isinstance(params, CPGParams):
        raise ValueError(f"params must be a CPGParams, got {type(params).__name__}")
    freqs = list(frequencies_hz)
    if not freqs:
        raise ValueError("frequencies_hz must not be empty")
    return targets([params.with_frequency(float(f)) for f in freqs], duration_s,
                   rate=rate, config=config)


def phase_differences_deg(phi_rad: np.ndarray) -> np.ndarray:
    """Phase of each leg relative to FL, wrapped to ``[0, 360)``: ``[..., 4]``."""
    return np.mod(np.rad2deg(phi_rad - phi_rad[..., :1]), 360.0)
