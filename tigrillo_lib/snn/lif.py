"""NEST's ``iaf_psc_exp`` in torch: exact integration, NEST's propagators and update order.

The neuron is a pure function over explicit state (Norse style)::

    props = propagators(params, h_ms=1.0, dtype=torch.float64)   # per-neuron constants
    state = initial_state(props, batch=B)                        # LIFState of [B, n] tensors
    spikes, state = step(state, LIFInput(w_ex, w_in, i_ext), props)

One step from t to t+h, as ``nest::iaf_psc_exp::update`` (NEST 3.10), V relative to E_L:

1. if not refractory: ``V = V P22 + i_ex P21ex + i_in P21in + (I_e + i_0) P20``, else count down;
2. ``i_ex = i_ex P11ex + w_ex``, ``i_in = i_in P11in + w_in``: the weights of the spikes
   arriving in this step act on V from the next step;
3. if ``V >= V_th``: spike, ``V = V_reset``, refractory for ``round(t_ref / h)`` steps;
4. ``i_0 = i_ext``: the current arriving in this step (DC, noise), used from the next step.

Timing convention (the one NEST's recorders show): the value after step ``t`` belongs to time
``(t + 1) h``; a spike detected in step ``t`` has the NEST spike time ``(t + 1) h``. In NEST,
``w_ex[t]`` is a spike_generator spike at time ``t h`` through a synapse of delay ``h``, and
``i_ext[t]`` is a step_current_generator amplitude switched at time ``t h`` with delay ``h``.

``P21`` is NEST's ``IAFPropagatorExp``: ``gamma exp(-h/tau_syn) expm1(h/beta)`` with
``beta = tau_syn tau_m / (tau_m - tau_syn)``, ``gamma = beta / C``; where that is not a
positive normal number (``tau_m == tau_syn`` or nearly), NEST's singular limit ``h/C exp(-h/tau_m)``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import torch

Number = float | int
ArrayLike = Number | Sequence[float] | np.ndarray | torch.Tensor


#: NEST's ``iaf_psc_exp`` parameter name of each :class:`LIFParams` field (the NEST reference
#: and the PyNN export read the fields by these names).
NEST_NAMES = {"E_L": "e_l_mV", "V_th": "v_th_mV", "V_reset": "v_reset_mV", "C_m": "c_m_pF",
              "tau_m": "tau_m_ms", "t_ref": "t_ref_ms", "tau_syn_ex": "tau_syn_ex_ms",
              "tau_syn_in": "tau_syn_in_ms", "I_e": "i_e_pA", "V_m": "v_init_mV"}


@dataclasses.dataclass(frozen=True)
class LIFParams:
    """``iaf_psc_exp`` parameters, NEST units. Fields may be scalars or per-neuron arrays.

    Defaults are the reservoir neuron of the paper (Table 2; PyNN's v_init -65 mV).
    """

    e_l_mV: ArrayLike = -65.0
    v_th_mV: ArrayLike = -50.0
    v_reset_mV: ArrayLike = -75.0
    c_m_pF: ArrayLike = 200.0
    tau_m_ms: ArrayLike = 30.0
    tau_syn_ex_ms: ArrayLike = 0.5
    tau_syn_in_ms: ArrayLike = 0.5
    t_ref_ms: ArrayLike = 2.0
    i_e_pA: ArrayLike = 0.0
    v_init_mV: ArrayLike = -65.0

    def arrays(self, n: int | None = None) -> dict[str, np.ndarray]:
        """Every field as a float64 array of length ``n`` (broadcast), validated."""
        out = {}
        for f in dataclasses.fields(self):
            val = getattr(self, f.name)
            if isinstance(val, torch.Tensor):
                val = val.detach().cpu().double().numpy()
            out[f.name] = np.atleast_1d(np.asarray(val, dtype=np.float64))
        sizes = {a.shape[0] for a in out.values() if a.shape[0] != 1}
        if n is not None:
            sizes.add(n)
        if len(sizes) > 1:
            raise ValueError(f"LIFParams fields have inconsistent lengths {sorted(sizes)}")
        size = sizes.pop() if sizes else 1
        out = {k: np.broadcast_to(v, (size,)).copy() for k, v in out.items()}
        for name in ("c_m_pF", "tau_m_ms", "tau_syn_ex_ms", "tau_syn_in_ms"):
            bad = ~(out[name] > 0) | ~np.isfinite(out[name])
            if bad.any():
                raise ValueError(
                    f"{name} must be finite and > 0, got {out[name][bad][0]!r} (allowed: (0, inf))"
                )
        if (~(out["t_ref_ms"] >= 0) | ~np.isfinite(out["t_ref_ms"])).any():
            raise ValueError(f"t_ref_ms must be finite and >= 0, got {out['t_ref_ms'].min()!r}")
        for name in ("e_l_mV", "v_reset_mV", "i_e_pA", "v_init_mV"):
            if not np.isfinite(out[name]).all():
                raise ValueError(f"{name} must be finite, got {out[name][~np.isfinite(out[name])][0]!r}")
        if np.isnan(out["v_th_mV"]).any() or (out["v_th_mV"] == -np.inf).any():
            raise ValueError("v_th_mV must be a number or +inf (allowed: (-inf, inf])")
        if (out["v_reset_mV"] >= out["v_th_mV"]).any():
            raise ValueError(
                f"v_reset_mV must be below v_th_mV, got v_reset_mV={out['v_reset_mV'].max()!r}"
            )
        return out


class Propagators(NamedTuple):
    """Per-neuron constants of one step, ``[n]`` tensors (``ref_steps`` int32)."""

    p22: torch.Tensor
    p11ex: torch.Tensor
    p11in: torch.Tensor
    p21ex: torch.Tensor
    p21in: torch.Tensor
    p20: torch.Tensor
    i_e: torch.Tensor
    theta: torch.Tensor  # V_th - E_L
    v_reset: torch.Tensor  # V_reset - E_L
    e_l: torch.Tensor
    v_init: torch.Tensor  # V_init - E_L
    ref_steps: torch.Tensor


class LIFState(NamedTuple):
    """State of a batch of neurons, ``[batch, n]`` tensors; ``v`` is relative to E_L."""

    v: torch.Tensor
    i_ex: torch.Tensor
    i_in: torch.Tensor
    i_0: torch.Tensor
    refractory: torch.Tensor  # int32 steps left


class LIFInput(NamedTuple):
    """What arrives in one step: spike weights (pA, split by sign) and external current (pA)."""

    w_ex: torch.Tensor
    w_in: torch.Tensor
    i_ext: torch.Tensor


def check_resolution(h_ms: float) -> float:
    h = float(h_ms)
    if not (h > 0 and math.isfinite(h)):
        raise ValueError(f"h_ms must be finite and > 0, got {h_ms!r} (allowed: (0, inf))")
    return h


def steps_of(ms: float, h_ms: float, name: str, *, minimum: int = 0) -> int:
    """``ms`` as a whole number of steps of ``h_ms`` (NEST rounds; we insist it is a multiple)."""
    n = round(ms / h_ms)
    if not math.isfinite(ms) or abs(n * h_ms - ms) > 1e-9 * max(1.0, abs(ms)):
        raise ValueError(f"{name} must be a multiple of the resolution h_ms={h_ms}, got {ms!r}")
    if n < minimum:
        raise ValueError(f"{name} must be >= {minimum * h_ms} ms ({minimum} steps), got {ms!r}")
    return int(n)


def propagator_21(tau_syn_ms, tau_m_ms, c_m_pF, h_ms: float) -> np.ndarray:
    """NEST 3.10 ``IAFPropagatorExp::evaluate``: synaptic current -> membrane potential.

    Regular case ``gamma exp(-h/tau_syn) expm1(h/beta)``; if that is not a positive normal
    number (tau_m == tau_syn, or so close that it cancels), the singular limit
    ``h/C exp(-h/tau_m)``, exactly as NEST decides it.
    """
    tau_s = np.asarray(tau_syn_ms, dtype=np.float64)
    tau_m = np.asarray(tau_m_ms, dtype=np.float64)
    c_m = np.asarray(c_m_pF, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        beta = tau_s * tau_m / (tau_m - tau_s)
        gamma = beta / c_m
        inv_beta = (tau_m - tau_s) / (tau_s * tau_m)
        regular = gamma * np.exp(-h_ms / tau_s) * np.expm1(h_ms * inv_beta)
    tiny = np.finfo(np.float64).tiny
    ok = np.isfinite(regular) & (regular >= tiny)
    singular = h_ms / c_m * np.exp(-h_ms / tau_m)
    return np.where(ok, regular, singular)


def propagators(
    params: LIFParams, h_ms: float = 1.0, dtype: torch.dtype = torch.float64, n: int | None = None
) -> Propagators:
    """The per-neuron step constants of ``params`` at resolution ``h_ms`` (NEST's calibrate())."""
    h = check_resolution(h_ms)
    if dtype not in (torch.float64, torch.float32):
        raise ValueError(f"dtype must be torch.float64 or torch.float32, got {dtype!r}")
    a = params.arrays(n)
    p22 = np.exp(-h / a["tau_m_ms"])
    ref = np.array([round(t / h) for t in a["t_ref_ms"]], dtype=np.int32)

    def t(x):
        return torch.as_tensor(np.ascontiguousarray(x), dtype=dtype)

    return Propagators(
        p22=t(p22),
        p11ex=t(np.exp(-h / a["tau_syn_ex_ms"])),
        p11in=t(np.exp(-h / a["tau_syn_in_ms"])),
        p21ex=t(propagator_21(a["tau_syn_ex_ms"], a["tau_m_ms"], a["c_m_pF"], h)),
        p21in=t(propagator_21(a["tau_syn_in_ms"], a["tau_m_ms"], a["c_m_pF"], h)),
        p20=t(a["tau_m_ms"] / a["c_m_pF"] * (1.0 - p22)),
        i_e=t(a["i_e_pA"]),
        theta=t(a["v_th_mV"] - a["e_l_mV"]),
        v_reset=t(a["v_reset_mV"] - a["e_l_mV"]),
        e_l=t(a["e_l_mV"]),
        v_init=t(a["v_init_mV"] - a["e_l_mV"]),
        ref_steps=torch.as_tensor(ref, dtype=torch.int32),
    )


def cat_propagators(parts: Sequence[Propagators]) -> Propagators:
    """Concatenate the neurons of several ``Propagators`` (e.g. reservoir then monitors)."""
    return Propagators(*(torch.cat(fs) for fs in zip(*parts, strict=True)))


def initial_state(props: Propagators, batch: int = 1) -> LIFState:
    """Every neuron at its ``v_init``, no current, not refractory."""
    if int(batch) < 1:
        raise ValueError(f"batch must be >= 1, got {batch!r}")
    n = props.p22.shape[0]
    dtype = props.p22.dtype
    z = torch.zeros(batch, n, dtype=dtype)
    return LIFState(
        v=props.v_init.expand(batch, n).clone(),
        i_ex=z,
        i_in=z.clone(),
        i_0=z.clone(),
        refractory=torch.zeros(batch, n, dtype=torch.int32),
    )


def step(state: LIFState, inputs: LIFInput, props: Propagators) -> tuple[torch.Tensor, LIFState]:
    """One resolution step of ``iaf_psc_exp`` (NEST's update order); returns (spikes, state)."""
    v, i_ex, i_in, i_0, refr = state
    free = refr == 0
    v_new = v * props.p22 + i_ex * props.p21ex + i_in * props.p21in + (props.i_e + i_0) * props.p20
    v = torch.where(free, v_new, v)
    refr = torch.where(free, refr, refr - 1)
    i_ex = i_ex * props.p11ex + inputs.w_ex
    i_in = i_in * props.p11in + inputs.w_in
    spikes = v >= props.theta
    v = torch.where(spikes, props.v_reset, v)
    refr = torch.where(spikes, props.ref_steps, refr)
    return spikes, LIFState(v, i_ex, i_in, inputs.i_ext.to(v.dtype), refr)


class NeuronRun(NamedTuple):
    """Result of ``simulate_neurons``: ``v_mV[t]`` is V (absolute) after step t (time (t+1) h)."""

    v_mV: torch.Tensor  # [steps, n]
    spikes: torch.Tensor  # [steps, n] bool
    spike_steps: list[np.ndarray]  # per neuron, the steps t whose update emitted a spike

    def spike_times_ms(self, h_ms: float) -> list[np.ndarray]:
        """NEST's spike times ``(t + 1) h``."""
        return [(s + 1) * h_ms for s in self.spike_steps]


def simulate_neurons(
    params: LIFParams,
    i_ext_pA: ArrayLike | None = None,
    w_ex_pA: ArrayLike | None = None,
    w_in_pA: ArrayLike | None = None,
    h_ms: float = 1.0,
    dtype: torch.dtype = torch.float64,
    *,
    n_steps: int | None = None,
) -> NeuronRun:
    """Run ``n`` independent ``iaf_psc_exp`` neurons on given inputs, one row per step.

    ``i_ext_pA[t, k]``: external current arriving in step t (the i_0 path: acts on V from step
    t+1, like a NEST current generator); ``w_ex_pA[t, k]`` / ``w_in_pA[t, k]``: summed weights of
    excitatory (>= 0) / inhibitory (<= 0) spikes arriving in step t. Missing inputs are zero
    (then give ``n_steps``). ``params`` fields may be per-neuron arrays of length n. Returns V
    after every step and the spike steps (see the module doc for the NEST time mapping).
    """
    h = check_resolution(h_ms)
    given = [x for x in (i_ext_pA, w_ex_pA, w_in_pA) if x is not None]
    shapes = {tuple(torch.as_tensor(x).shape) for x in given}
    if len(shapes) > 1:
        raise ValueError(f"i_ext_pA, w_ex_pA, w_in_pA must have one shape [steps, n], got {shapes}")
    if shapes:
        shape = shapes.pop()
        if len(shape) != 2:
            raise ValueError(f"inputs must be [steps, n], got shape {shape}")
        steps, n = shape
    else:
        if n_steps is None:
            raise ValueError("n_steps is required when no input is given")
        steps, n = int(n_steps), None
    if n_steps is not None and int(n_steps) != steps:
        raise ValueError(f"n_steps={n_steps} disagrees with the inputs' {steps} steps")
    props = propagators(params, h, dtype, n)
    n = props.p22.shape[0]

    def inp(x, name, sign):
        if x is None:
            return torch.zeros(steps, n, dtype=dtype)
        x = torch.as_tensor(x, dtype=dtype)
        if sign and (sign * x < 0).any():
            raise ValueError(f"{name} must be {'>= 0' if sign > 0 else '<= 0'} (NEST routes by sign)")
        return x

    i_ext, w_ex, w_in = inp(i_ext_pA, "i_ext_pA", 0), inp(w_ex_pA, "w_ex_pA", 1), inp(w_in_pA, "w_in_pA", -1)
    state = initial_state(props, 1)
    vs, ss = [], []
    for t in range(steps):
        spk, state = step(state, LIFInput(w_ex[t][None], w_in[t][None], i_ext[t][None]), props)
        vs.append(state.v[0] + props.e_l)
        ss.append(spk[0])
    v = torch.stack(vs) if vs else torch.zeros(0, n, dtype=dtype)
    s = torch.stack(ss) if ss else torch.zeros(0, n, dtype=torch.bool)
    spike_steps = [np.flatnonzero(s[:, k].numpy()) for k in range(n)]
    return NeuronRun(v, s, spike_steps)
