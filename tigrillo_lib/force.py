"""FORCE learning: a batched recursive-least-squares readout and the gradual mixing schedule.

Paper §2.5 and SPEC §4. B independent learners, each reading N inputs (the monitor neurons'
membrane potentials, raw mV) and producing M outputs (the four hip targets, degrees). Every
20 ms loop step, for each learner (Sussillo & Abbott 2009)::

    e = w^T x - f                          # the error BEFORE the update
    P = P - P x x^T P / (1 + x^T P x)
    w = w - (P x) e^T                      # with the updated P

with ``P(0) = I / alpha`` (alpha = 50 in the paper, 10 in the authors' code: ``RLSConfig.alpha``)
and ``w(0) ~ 0.1 N(0, 1)`` from a seeded ``torch.Generator`` per learner.

After samples ``x_1..x_T`` (rows of X) with targets ``f_1..f_T`` (rows of F) this recursion
gives exactly the ridge solution regularised towards the initial weights::

    P_T = (alpha I + X^T X)^-1,   w_T = P_T (alpha w_0 + X^T F)
        = argmin_w  sum_t |w^T x_t - f_t|^2 + alpha |w - w_0|^2

(``tests/test_force.py`` checks this to ~1e-8). Implementation notes:

- ``P x`` is computed once per step; since the updated ``P x`` is ``k = P x / (1 + x^T P x)``, the
  weight update is ``w - k e^T``, and ``P`` is downdated as ``P - a a^T`` with
  ``a = P x / sqrt(1 + x^T P x)``. Each entry of ``a a^T`` is one product, so an exactly symmetric
  ``P`` stays exactly symmetric (no symmetrisation pass is needed).
- ``P`` and ``w`` are float64 by default (``RLSConfig.dtype``); inputs are cast to it.
- ``rls_step`` is pure by default: it returns a new state and never modifies its arguments;
  ``inplace=True`` overwrites ``w`` and ``P`` instead (same numbers, far less memory traffic:
  the closed loop's hot path).
- ``torch.bmm`` computes ``P x`` as ``x^T P`` (P is symmetric), ~5x faster for a batch.

The mixing schedule (after Caluwaerts et al. 2013; the authors' code): the motor command is
``u = F * readout + (1 - F) * teacher`` (:func:`motor_command`) with teacher
``f = target + N(0, 2 deg^2)`` (:func:`teacher`; per-learner counter-based noise,
``counter_noise``); ``F = 0`` in the open-loop phase (learning on), a linear ramp
``0 -> f_max = 0.95`` in the mixing phase (learning on), then ``F = 1`` and learning off
(closed loop, the free-running test). Beyond the paper, ``MixingSchedule.closed_learn_s``
inserts a phase of F = 1 with learning still on before the closed loop (0 s by default).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import torch

from tigrillo_lib.infra.cache import family
from tigrillo_lib.infra.io import atomic_path, write_json

from . import counter_noise

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("force", 1, counter_noise.VERSION)

__all__ = [
    "RLSConfig",
    "RLSState",
    "init_rls",
    "rls_step",
    "readout",
    "DivergenceReport",
    "check_divergence",
    "LoadedReadout",
    "save_readout",
    "load_readout",
    "MixingSchedule",
    "PHASES",
    "TEACHER_NOISE_VAR_DEG2",
    "check_teacher_noise_var",
    "teacher",
    "motor_command",
]

_DTYPES = {"float64": torch.float64, "float32": torch.float32}
#: Version of the saved-readout file layout (bumped when the layout changes).
READOUT_FORMAT = 1


# --------------------------------------------------------------------------------------------
# Batched RLS
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RLSConfig:
    """Configuration of the RLS/FORCE readout (SPEC §4).

    alpha: regulariser, ``P(0) = I / alpha``; 50 (paper), 10 (authors' code).
    w_init_scale: initial readout weights ``w_init_scale * N(0, 1)`` (code: 0.1).
    dtype: "float64" (default; SPEC asks for P in float64) or "float32" (an ablation, not
        recommended: the rank-1 downdate of P loses positive definiteness far sooner).
    """

    alpha: float = 50.0
    w_init_scale: float = 0.1
    dtype: str = "float64"

    def __post_init__(self):
        if not (isinstance(self.alpha, int | float) and math.isfinite(self.alpha) and self.alpha > 0):
            raise ValueError(f"RLSConfig.alpha must be a finite number > 0, got {self.alpha!r}")
        if not (
            isinstance(self.w_init_scale, int | float)
            and math.isfinite(self.w_init_scale)
            and self.w_init_scale >= 0
        ):
            raise ValueError(
                f"RLSConfig.w_init_scale must be a finite number >= 0, got {self.w_init_scale!r}"
            )
        if self.dtype not in _DTYPES:
            raise ValueError(f"RLSConfig.dtype must be one of {sorted(_DTYPES)}, got {self.dtype!r}")

    @property
    def torch_dtype(self) -> torch.dtype:
        return _DTYPES[self.dtype]


class RLSState(NamedTuple):
    """State of B independent learners: readout weights ``w[B, N, M]`` and ``P[B, N, N]``."""

    w: torch.Tensor
    P: torch.Tensor


def init_rls(
    config: RLSConfig,
    n_inputs: int,
    n_outputs: int = 4,
    seeds: int | list[int] | tuple[int, ...] = 0,
    n_learners: int | None = None,
) -> RLSState:
    """Initial state of ``B`` learners: ``w ~ w_init_scale * N(0, 1)``, ``P = I / alpha``.

    ``seeds`` is one seed per learner (learner b draws its weights from
    ``torch.Generator().manual_seed(seeds[b])``, so a learner does not depend on the batch it
    is in), or one int ``s`` meaning seeds ``s, s+1, ..., s+B-1`` with ``B = n_learners``
    (default 1).
    """
    for name, v in (("n_inputs", n_inputs), ("n_outputs", n_outputs)):
        if not isinstance(v, int | np.integer) or v < 1:
            raise ValueError(f"{name} must be an int >= 1, got {v!r}")
    seeds = counter_noise.seed_list(seeds, n_learners)
    dt = config.torch_dtype
    ws = []
    for s in seeds:  # initialisation only, not the hot path
        g = torch.Generator().manual_seed(s)
        ws.append(torch.randn(n_inputs, n_outputs, generator=g, dtype=torch.float64))
    w = (config.w_init_scale * torch.stack(ws)).to(dt)
    eye = torch.eye(n_inputs, dtype=dt) / config.alpha
    P = eye.expand(len(seeds), n_inputs, n_inputs).clone()
    return RLSState(w=w, P=P)


def readout(w: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
    """The readout ``y[b] = w[b]^T x[b]``: ``w[B, N, M]``, ``x[B, N]`` -> ``y[B, M]``.

    ``snn.Reservoir.readout_potential`` and ``simulate_readout`` take the weights as
    ``[B, M, N]`` (outputs first): pass ``w.transpose(1, 2)``; both give the same readout.
    """
    return torch.bmm(x.to(w.dtype).unsqueeze(1), w).squeeze(1)


def rls_step(
    state: RLSState,
    x: torch.Tensor,
    f: torch.Tensor,
    learn: bool | torch.Tensor = True,
    inplace: bool = False,
    y_before: torch.Tensor | None = None,
) -> tuple[RLSState, torch.Tensor, torch.Tensor]:
    """One RLS update of every learner; returns ``(new_state, y_before, e)``.

    x: ``[B, N]`` inputs (monitor potentials, mV); f: ``[B, M]`` targets (the noisy teacher).
    learn: True/False for all learners, or a bool mask ``[B]``; learners with learn False keep
        their ``w`` and ``P`` bit for bit (their ``y_before`` and ``e`` are still returned).
    inplace: False (default) leaves ``state`` untouched and returns new tensors (pure). True
        overwrites ``state.w`` and ``state.P`` and returns them: the same numbers, but no new
        ``[B, N, N]`` buffer each step, which halves the memory traffic (for B = 8, N = 300 the
        step is about 3x faster); use it on the closed loop's hot path.
    y_before: ``[B, M]`` readout with the weights before the update; e = y_before - f. As an
        argument: that readout if the caller computed it already (``readout(state.w, x)``, the
        same op), so it is not computed twice.

    Shapes are not re-validated here (this is the 20 ms hot path); a mismatch raises torch's
    own error. Use ``check_divergence`` to watch for blow-ups.
    """
    w, P = state
    if x.dtype != P.dtype:  # (each call, even a no-op one, costs ~3-10 us on the hot path)
        x = x.to(P.dtype)
    x_row = x.unsqueeze(1)  # [B, 1, N]
    y = torch.bmm(x_row, w).squeeze(1) if y_before is None else y_before  # [B, M]
    e = y - (f if f.dtype == w.dtype else f.to(w.dtype))
    if not isinstance(learn, torch.Tensor) or learn.ndim == 0:
        learn = bool(learn)  # numpy bools, 0-d tensors and the like
    if learn is False:
        return state, y, e
    # P is symmetric, so P x = (x^T P)^T; torch's bmm is ~5x faster as [1, N] x [N, N] than as
    # [N, N] x [N, 1] for a batch of learners.
    Px = torch.bmm(x_row, P).squeeze(1)  # [B, N]
    denom = 1.0 + (x * Px).sum(dim=1, keepdim=True)  # [B, 1]
    a = Px * denom.rsqrt()
    k = Px / denom  # = P_new x
    if learn is not True:
        m = learn.to(P.dtype).unsqueeze(1)
        a = a * m
        k = k * m
    a_col, a_row, k_col = a.unsqueeze(2), a.unsqueeze(1), k.unsqueeze(2)
    if k_col.dtype != w.dtype:
        k_col = k_col.to(w.dtype)
    if inplace:
        P.baddbmm_(a_col, a_row, alpha=-1.0)
        w.baddbmm_(k_col, e.unsqueeze(1), alpha=-1.0)
        return state, y, e
    P_new = torch.baddbmm(P, a_col, a_row, alpha=-1.0)
    w_new = torch.baddbmm(w, k_col, e.unsqueeze(1), alpha=-1.0)
    return RLSState(w=w_new, P=P_new), y, e


# --------------------------------------------------------------------------------------------
# Divergence detection
# --------------------------------------------------------------------------------------------


class DivergenceReport(NamedTuple):
    """``diverged[B]`` (bool) and, for each diverged learner index, the reasons found."""

    diverged: torch.Tensor
    reasons: dict[int, list[str]]

    @property
    def any(self) -> bool:
        return bool(self.reasons)

    def indices(self) -> list[int]:
        return sorted(self.reasons)


def check_divergence(
    state: RLSState,
    y: torch.Tensor | None = None,
    max_abs_readout: float = 360.0,
    check_p: bool = True,
) -> DivergenceReport:
    """Flag learners whose weights, ``P`` or readout are NaN/inf, or whose readout is too large.

    y: ``[B, M]`` a readout to check (e.g. ``y_before`` from ``rls_step``); when given, any
        ``|y| > max_abs_readout`` (degrees; default 360, four times the hip range) flags the learner.
    check_p: also check ``P`` for NaN/inf and for a non-positive diagonal (a lost positive
        definiteness shows there first); costs one pass over ``P[B, N, N]``.
    """
    if not (math.isfinite(max_abs_readout) and max_abs_readout > 0):
        raise ValueError(f"max_abs_readout must be a finite number > 0, got {max_abs_readout!r}")
    w, P = state
    B = w.shape[0]
    checks: list[tuple[str, torch.Tensor]] = [
        ("w has NaN", torch.isnan(w).flatten(1).any(1)),
        ("w has inf", torch.isinf(w).flatten(1).any(1)),
    ]
    if check_p:
        checks += [
            ("P has NaN", torch.isnan(P).flatten(1).any(1)),
            ("P has inf", torch.isinf(P).flatten(1).any(1)),
            ("P lost positive definiteness (diagonal <= 0)",
             (torch.diagonal(P, dim1=1, dim2=2) <= 0).any(1)),
        ]
    if y is not None:
        if y.shape[0] != B:
            raise ValueError(f"y has batch size {y.shape[0]}, the state has {B}")
        checks += [
            ("readout is NaN", torch.isnan(y).flatten(1).any(1)),
            ("readout is inf", torch.isinf(y).flatten(1).any(1)),
        ]
        finite_y = torch.where(torch.isfinite(y), y, torch.zeros_like(y))
        big = finite_y.abs().flatten(1).amax(1)
        checks.append((f"|readout| > {max_abs_readout:g}", big > max_abs_readout))
    diverged = torch.zeros(B, dtype=torch.bool)
    for _, flag in checks:
        diverged |= flag
    reasons: dict[int, list[str]] = {}
    for b in torch.nonzero(diverged).flatten().tolist():
        why = [msg for msg, flag in checks if bool(flag[b])]
        if y is not None and "readout" in " ".join(why) and torch.isfinite(big[b]):
            why = [f"{m} (max |readout| {float(big[b]):.4g})" if m.startswith("|readout|") else m
                   for m in why]
        reasons[b] = why
    return DivergenceReport(diverged=diverged, reasons=reasons)


# --------------------------------------------------------------------------------------------
# Saving and loading trained readouts (plain arrays + JSON, never pickles)
# --------------------------------------------------------------------------------------------


class LoadedReadout(NamedTuple):
    """A readout read back by ``load_readout``: ``w[B, N, M]``, ``P`` (or None), config, meta."""

    w: torch.Tensor
    P: torch.Tensor | None
    config: RLSConfig
    meta: dict[str, Any]


def _pair(path: str | os.PathLike) -> tuple[Path, Path]:
    """``(<stem>.npz, <stem>.json)``; a ``.npz``/``.json`` suffix of ``path`` is dropped, any
    other dot stays part of the stem (``walk.alpha10`` -> ``walk.alpha10.npz``)."""
    p = Path(path)
    if p.suffix in (".npz", ".json"):
        p = p.with_suffix("")
    return p.parent / f"{p.name}.npz", p.parent / f"{p.name}.json"


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_readout(
    path: str | os.PathLike,
    state: RLSState | torch.Tensor,
    config: RLSConfig,
    seeds: list[int] | tuple[int, ...] | int,
    *,
    include_p: bool = False,
    extra: dict[str, Any] | None = None,
) -> tuple[Path, Path]:
    """Write a trained readout as ``<stem>.npz`` (arrays) and ``<stem>.json`` (description).

    path: the stem (a ``.npz`` or ``.json`` suffix is dropped). state: an ``RLSState`` or the
    weights ``w[B, N, M]`` alone. include_p: also store ``P`` (needed to resume learning; large:
    8 N^2 bytes per learner). extra: JSON-able facts to keep alongside (gait, durations, ...).
    Both files are written atomically, the JSON last; it records the arrays' sha256, so a pair
    mixed by an interrupted re-save is refused on loading.
    """
    w, P = (state.w, state.P) if isinstance(state, RLSState) else (state, None)
    if w.ndim != 3:
        raise ValueError(f"w must have shape [B, N, M], got {tuple(w.shape)}")
    B, N, M = (int(s) for s in w.shape)
    seeds = counter_noise.seed_list(seeds, B)
    npz, js = _pair(path)
    arrays = {"w": w.detach().cpu().numpy()}
    if include_p:
        if P is None:
            raise ValueError("include_p=True needs an RLSState with P, got weights only")
        arrays["P"] = P.detach().cpu().numpy()
    with atomic_path(npz) as tmp:
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)

    from . import __version__

    meta = {
        "format": "tigrillo_lib.force readout",
        "format_version": READOUT_FORMAT,
        "config": asdict(config),
        "seeds": seeds,
        "n_learners": B,
        "n_inputs": N,
        "n_outputs": M,
        "has_P": include_p,
        "arrays": npz.name,
        "arrays_sha256": _sha256(npz),
        "versions": {
            "tigrillo_lib": __version__,
            "families": dict(VERSION),
            "torch": torch.__version__,
            "numpy": np.__version__,
            "python": platform.python_version(),
        },
        "extra": extra or {},
    }
    write_json(js, meta)
    return npz, js


def load_readout(
    path: str | os.PathLike,
    n_inputs: int | None = None,
    n_outputs: int | None = None,
    n_learners: int | None = None,
) -> LoadedReadout:
    """Read a readout written by ``save_readout`` and check its sizes against the expected ones.

    Raises FileNotFoundError (missing file) or ValueError (malformed file, or sizes that do not
    match ``n_inputs``/``n_outputs``/``n_learners`` when those are given).
    """
    npz, js = _pair(path)
    for f in (js, npz):
        if not f.exists():
            raise FileNotFoundError(f"readout file {f} is missing (expected {js.name} + {npz.name})")
    try:
        meta = json.loads(js.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"readout description {js} is not valid JSON: {exc}") from exc
    need = ("format_version", "config", "n_learners", "n_inputs", "n_outputs", "has_P")
    missing = [k for k in need if not isinstance(meta, dict) or k not in meta]
    if missing:
        raise ValueError(f"readout description {js} lacks the field(s) {missing}")
    if meta["format_version"] != READOUT_FORMAT:
        raise ValueError(
            f"readout {js} has format_version {meta['format_version']!r}; "
            f"this code reads {READOUT_FORMAT}"
        )
    known = {f.name for f in fields(RLSConfig)}
    cfg = meta["config"]
    if not isinstance(cfg, dict) or set(cfg) - known:
        raise ValueError(f"readout {js}: config {cfg!r} is not an RLSConfig (fields {sorted(known)})")
    config = RLSConfig(**cfg)
    B, N, M = meta["n_learners"], meta["n_inputs"], meta["n_outputs"]
    for name, want, have in (
        ("n_inputs", n_inputs, N), ("n_outputs", n_outputs, M), ("n_learners", n_learners, B)
    ):
        if want is not None and want != have:
            raise ValueError(f"readout {js} has {name} = {have}, expected {want}")
    if "arrays_sha256" in meta and meta["arrays_sha256"] != _sha256(npz):
        raise ValueError(
            f"readout arrays {npz} do not match their description {js.name} (sha256 differs: "
            "an interrupted or mixed save?)"
        )
    try:
        with np.load(npz, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (OSError, ValueError, EOFError) as exc:
        raise ValueError(f"readout arrays {npz} cannot be read: {exc}") from exc
    if "w" not in arrays:
        raise ValueError(f"readout arrays {npz} lack 'w' (have {sorted(arrays)})")
    if arrays["w"].shape != (B, N, M):
        raise ValueError(
            f"readout arrays {npz}: w has shape {arrays['w'].shape}, the JSON says {(B, N, M)}"
        )
    P = None
    if meta["has_P"]:
        if "P" not in arrays or arrays["P"].shape != (B, N, N):
            got = arrays["P"].shape if "P" in arrays else None
            raise ValueError(f"readout arrays {npz}: P has shape {got}, expected {(B, N, N)}")
        P = torch.from_numpy(arrays["P"])
    return LoadedReadout(w=torch.from_numpy(arrays["w"]), P=P, config=config, meta=meta)


# --------------------------------------------------------------------------------------------
# The mixing schedule
# --------------------------------------------------------------------------------------------

#: Phase names, in time order (``MixingSchedule.phase_index`` indexes this tuple). The
#: third, learning with the loop closed, lasts ``MixingSchedule.closed_learn_s`` (0 in the paper).
PHASES = ("open_loop", "mixing", "closed_loop_learning", "closed_loop")

#: The teacher's noise, ``f = target + N(0, 2 deg^2)`` (SPEC §4): the default of
#: ``LoopConfig.teacher_noise_var_deg2``, the one setting the loop reads.
TEACHER_NOISE_VAR_DEG2 = 2.0


def check_teacher_noise_var(where: str, v: Any) -> None:
    """``v`` must be a teacher-noise variance: a finite number >= 0 (deg^2)."""
    if not (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
            and v >= 0):
        raise ValueError(f"{where} = {v!r}; allowed: a finite number >= 0")


def teacher(target, uniforms: np.ndarray, var_deg2: float):
    """The teacher ``f = target + N(0, var_deg2)`` of one loop step (SPEC §4).

    target: ``[B, M]`` (a NumPy array or a torch tensor; the result is the same kind).
    uniforms: that step's counter-based uniforms ``[B, 2 M]``
    (``counter_noise.uniform(keys, step, 2 M)``, ``keys`` one per learner from
    ``counter_noise.learner_keys(seeds, "teacher")``), so the noise of learner b at step k
    depends only on (its seed, k), not on the batch; Box-Muller makes the normals.
    The loop calls this only while learning with ``var_deg2 > 0``; replays get the target.
    """
    sd = math.sqrt(var_deg2)
    noise = counter_noise.normal_from_uniform(uniforms, target.shape[1])
    if isinstance(target, torch.Tensor):
        return target + sd * torch.from_numpy(noise).to(target.dtype)
    return target + sd * noise


@dataclass(frozen=True)
class MixingSchedule:
    """Gradual mixing of teacher and readout (SPEC §4; the authors' code).

    Phases, for time t in seconds since the start of learning (boundaries exact), with
    ``t_r = open_loop_s + ramp_s`` the end of the ramp:

    ====================  ==========================================  ===================  ========
    phase                 times                                       F(t)                 learning
    ====================  ==========================================  ===================  ========
    open_loop             0 <= t < open_loop_s                        0                    on
    mixing                open_loop_s <= t < t_r                      f_max (t - t_o)/ramp on
    closed_loop_learning  t_r <= t < t_r + closed_learn_s             1                    on
    closed_loop           t_r + closed_learn_s <= t                   1                    off
    ====================  ==========================================  ===================  ========

    So F is 0 at ``t = open_loop_s`` (the ramp starts there), rises linearly towards f_max and
    jumps from just below f_max to 1 at ``t_r``. The paper's schedule stops learning there
    (``closed_learn_s = 0``, the default: its third phase is empty); beyond the paper,
    ``closed_learn_s > 0`` goes on learning for that long with the loop closed (F = 1; FORCE as
    Sussillo & Abbott 2009 wrote it, :mod:`tigrillo_lib.closed_learning`).
    A time within ``boundary_tol_s`` (1 ns) below a boundary counts as on it, so that the loop
    time ``k * dt_s`` and the integer step version (``at_step``) agree. The closed-loop phase
    is ``test_s`` long (``total_s`` ends it); later times stay closed loop. Negative times raise.

    Durations (paper): 40 s + 40 s for a single gait; 200 s in all for speed control and gait
    transition. ``teacher_noise_var_deg2``: the variance of the teacher's noise for
    :meth:`teacher` (default :data:`TEACHER_NOISE_VAR_DEG2`, SD sqrt(2) = 1.41 deg); the loop
    does not read it (it reads ``LoopConfig.teacher_noise_var_deg2``): the experiments copy
    their loop's value here.
    """

    open_loop_s: float = 40.0
    ramp_s: float = 40.0
    f_max: float = 0.95
    test_s: float = 30.0
    dt_s: float = 0.02
    teacher_noise_var_deg2: float = TEACHER_NOISE_VAR_DEG2
    boundary_tol_s: float = 1e-9
    closed_learn_s: float = 0.0

    def __post_init__(self):
        cls = type(self).__name__

        def num(name, lo, lo_ok=True, hi=None):
            v = getattr(self, name)
            ok = (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                  and (v >= lo if lo_ok else v > lo))
            if hi is not None:
                ok = ok and v <= hi
            if not ok:
                rng = f"{'[' if lo_ok else '('}{lo}, {hi if hi is not None else 'inf'}"
                rng += "]" if hi is not None else ")"
                raise ValueError(f"{cls}.{name} must be a finite number in {rng}, got {v!r}")

        num("open_loop_s", 0.0)
        num("ramp_s", 0.0)
        num("f_max", 0.0, hi=1.0)
        num("test_s", 0.0)
        num("dt_s", 0.0, lo_ok=False)
        num("teacher_noise_var_deg2", 0.0)
        num("boundary_tol_s", 0.0)
        v = self.closed_learn_s
        if not (isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
                and v >= 0):
            raise ValueError(f"{cls}.closed_learn_s = {v!r}; allowed: a number >= 0 s")
        for name in ("open_loop_s", "ramp_s", "closed_learn_s", "test_s"):
            n = getattr(self, name) / self.dt_s
            if abs(n - round(n)) > 1e-6:
                raise ValueError(
                    f"{cls}.{name} = {getattr(self, name)} must be a whole number of "
                    f"loop steps dt_s = {self.dt_s}"
                )

    # -- sizes -------------------------------------------------------------------------------
    @property
    def ramp_end_s(self) -> float:
        """Time at which the ramp ends and F becomes 1."""
        return self.open_loop_s + self.ramp_s

    @property
    def learn_end_s(self) -> float:
        """Time at which learning stops (``closed_learn_s`` after the ramp's end)."""
        return self.ramp_end_s + self.closed_learn_s

    @property
    def total_s(self) -> float:
        return self.learn_end_s + self.test_s

    def _steps(self, seconds: float) -> int:
        return int(round(seconds / self.dt_s))

    @property
    def open_loop_steps(self) -> int:
        return self._steps(self.open_loop_s)

    @property
    def ramp_steps(self) -> int:
        return self._steps(self.ramp_s)

    @property
    def closed_learn_steps(self) -> int:
        return self._steps(self.closed_learn_s)

    @property
    def learn_steps(self) -> int:
        return self.open_loop_steps + self.ramp_steps + self.closed_learn_steps

    @property
    def total_steps(self) -> int:
        return self.learn_steps + self._steps(self.test_s)

    def times_s(self) -> np.ndarray:
        """The loop times ``k * dt_s`` for every step of the schedule."""
        return np.arange(self.total_steps) * self.dt_s

    # -- by time -----------------------------------------------------------------------------
    def _t(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        if not np.all(np.isfinite(t)) or np.any(t < 0):
            bad = t[~(np.isfinite(t) & (t >= 0))].ravel()[:3]
            raise ValueError(f"time t must be finite and >= 0 s, got {bad.tolist()}")
        return t

    def phase_index(self, t):
        """0-3 for :data:`PHASES` at time(s) t (array in, array out)."""
        t = self._t(t)
        tol = self.boundary_tol_s
        idx = (t >= self.open_loop_s - tol).astype(np.int64)
        idx += t >= self.ramp_end_s - tol
        idx += t >= self.learn_end_s - tol
        return idx if idx.ndim else int(idx)

    def phase_name(self, t):
        """A name of :data:`PHASES` at time t (a str, or an array of str)."""
        idx = self.phase_index(t)
        return PHASES[idx] if isinstance(idx, int) else np.asarray(PHASES, dtype=object)[idx]

    def mixing(self, t):
        """F(t): the weight of the readout in the motor command."""
        t = self._t(t)
        idx = np.asarray(self.phase_index(t))
        ramp = self.f_max * (t - self.open_loop_s) / self.ramp_s if self.ramp_s > 0 else 0.0
        F = np.where(idx == 0, 0.0, np.where(idx == 1, np.clip(ramp, 0.0, self.f_max), 1.0))
        return F if F.ndim else float(F)

    def learning(self, t):
        """True while RLS learns (open loop, mixing, closed-loop learning), False after."""
        idx = np.asarray(self.phase_index(t))
        on = idx < 3
        return on if on.ndim else bool(on)

    # -- by loop step (what the loop uses) -------------------------------------------------------
    def at_step(self, k: int) -> tuple[float, bool]:
        """``(F, learning)`` at loop step k (time ``k * dt_s``), from integer step counts."""
        if k < 0:
            raise ValueError(f"loop step k must be >= 0, got {k}")
        if k < self.open_loop_steps:
            return 0.0, True
        if k < self.open_loop_steps + self.ramp_steps:
            return self.f_max * (k - self.open_loop_steps) / self.ramp_steps, True
        return 1.0, k < self.learn_steps

    # -- the teacher -------------------------------------------------------------------------
    def teacher(self, target: torch.Tensor, keys, step: int) -> torch.Tensor:
        """``target[B, M] + N(0, teacher_noise_var_deg2)`` at loop step ``step``
        (:func:`teacher`, the loop's, on ``counter_noise.uniform(keys, step, 2 M)``).

        keys: one per learner, ``counter_noise.learner_keys(seeds, "teacher")``; the noise of
        learner b at step k depends only on (its seed, k), not on the batch (counter-based).
        """
        if target.ndim != 2 or target.shape[0] != len(keys):
            raise ValueError(
                f"target must have shape [B={len(keys)}, M], got {tuple(target.shape)}"
            )
        return teacher(target, counter_noise.uniform(keys, step, 2 * target.shape[1]),
                       self.teacher_noise_var_deg2)


def motor_command(F, readout_deg, teacher_deg):
    """``u = F * readout + (1 - F) * teacher``; F a number or a per-learner ``[B]`` array/tensor.

    NumPy arrays in, a NumPy array out (the closed loop's hot path; the caller clips it to
    the hip range); torch tensors in, a tensor out.
    """
    if isinstance(readout_deg, np.ndarray):
        if isinstance(F, np.ndarray) and F.ndim == 1:
            F = F[:, None]
        return F * readout_deg + (1.0 - F) * teacher_deg
    if isinstance(F, torch.Tensor) and F.ndim == 1:
        F = F.to(readout_deg.dtype).unsqueeze(1)
    return F * readout_deg + (1 - F) * teacher_deg.to(readout_deg.dtype)
