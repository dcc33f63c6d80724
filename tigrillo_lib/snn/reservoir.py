"""The spiking population reservoir of Vandesompele et al. 2019 (paper §2.3, SPEC §3).

Usage (what the closed loop does every 20 ms)::

    net = Reservoir.build(ReservoirConfig(), seed=0, batch=B)
    state = net.initial_state()
    state, monitors = net.run(state, sensor_values, control_values, n_steps=20)  # [B, n_pop] mV

Neurons of one network, in this order: the reservoir populations (population ``i`` holds
``n_exc`` excitatory then ``n_inh`` inhibitory neurons), the sensor populations, the control
populations, the noise-input populations (``neurons_per_input`` excitatory neurons each),
then one monitor neuron per reservoir population. Population ``i`` sits at ``x = i mod 3, y = (i div 3) mod 3, z = i div 9``.

Connectivity (every synapse drawn as an independent Bernoulli trial, as PyNN's
``FixedProbabilityConnector``):

* intra-population E->I (p 0.1, +1 nA) and I->E (p 0.1, -1 nA), delay ``intra_delay_ms``;
* intra-population E->E (``p_exc_to_exc``, default 0: none; ``w_exc_to_exc_pA``), a neuron
  onto itself included (PyNN's default), delay ``intra_delay_ms``;
* inter-population E->E, population j -> i != j, p = ``p_inter_max`` exp(-(D / L)^2) (0.3 and
  L = ``inter_length_scale`` = 1 by default, D the Euclidean grid distance; the script's L is
  6.15, SPEC §3b); every synapse of the pair has the weight ``w_res[i, j]`` nA, where ``w_res`` is a P x P standard-normal matrix
  (diagonal zeroed unless ``self_connections``) rescaled so that *its* spectral radius is
  ``spectral_radius``: the radius is that of the population weight matrix, not of the
  neuron-level weights (which also carry connection probabilities and neuron counts). A
  negative weight is an inhibitory current (NEST routes synapses by the sign of the weight).
  Delay ``inter_delay_ms``: fixed, uniform per synapse, or (``inter_delay_per_pair``) uniform
  per population pair, one P x P matrix ``inter_delay_pair_steps``;
* sensor / control / noise-input population s -> every reservoir excitatory neuron, p 0.1,
  weight ``w_in[i, s]`` (``w_control``, ``w_noise_in``) ~ N(0, 1) nA shared by the pair, delay
  ``input_delay_ms``;
* every excitatory neuron of population i -> monitor i, weight 1 nA, delay ``intra_delay_ms``.

Inputs: sensor value ``x`` is a DC of ``sensor_dc_pA_per_unit * x`` into its population,
control value likewise; DC and noise take the i_0 path of ``iaf_psc_exp`` (NEST's
dc_generator / noise_generator): the current of step t acts on V from step t+1. The values
given to ``run`` are delivered from the first step of the window on. Noise: every noisy
neuron gets an independent N(0, noise_sd_pA) current redrawn every ``noise_dt_ms``; noisy are
all but the monitors (``noise_on='all'``) or the reservoir's excitatory and all input neurons
(``'excitatory_and_sensors'``); the noise-input populations get noise and no DC.

Spike delivery: the weights of the spikes arriving in a step are added one by one (synapse
order) onto the decayed synaptic current; NEST first sums them in its ring buffer. The two
differ by rounding only (< 1e-12 pA; tests against NEST hold V to 1e-9 mV). The C++ kernel
reads the synapses as runs (``_run_layout``): all synapses of a (pre neuron, post population)
pair share one weight (and, with per-pair delays, one delay), so a run is one 8-byte word,
a 32-neuron target mask, its base and a weight index, added as masked vector adds; each
target still gets its weights in synapse order, so the bits are those of one synapse at a
time (and of the torch path). ``Reservoir.delivery`` selects that layout or the older
per-synapse ones ('compact', 'plain'), for tests; all give the same bits.

Reproducibility: the network of batch element b is built from ``seeds[b]`` (numpy Generator);
its noise is a pure function of (seeds[b], time step, neuron) (``noise.py``). So a batch
equals the single runs, a run equals the same run cut into other windows, and results do not
depend on the number of threads. The C++ kernel and the pure-torch path give the same bits.
"""

from __future__ import annotations

import dataclasses
import math
import os
import threading
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch

from . import lif, noise
from .lif import LIFParams, LIFState, Propagators

NOISE_TARGETS = ("all", "excitatory_and_sensors")
DTYPES = {"float64": torch.float64, "float32": torch.float32}
MONITOR = LIFParams(
    e_l_mV=0.0,
    v_th_mV=math.inf,
    v_reset_mV=0.0,
    c_m_pF=200.0,
    tau_m_ms=30.0,
    tau_syn_ex_ms=5.5,
    tau_syn_in_ms=5.5,
    t_ref_ms=2.0,
    i_e_pA=0.0,
    v_init_mV=-65.0,
)


@dataclasses.dataclass(frozen=True)
class ReservoirConfig:
    """Every number of the reservoir (paper Tables 2-4, SPEC §3). Units in the names.

    ``inter_delay_ms`` is the paper's fixed 100 ms or, as a tuple ``(lo, hi)``, the code
    template's per-synapse uniform delay (rounded to the grid, as NEST does); with
    ``inter_delay_per_pair`` one such delay per (post, pre) population pair, shared by all
    synapses of the pair (the authors' script, SPEC §3b; with a fixed delay the flag changes
    nothing). ``None`` for ``intra_delay_ms`` / ``input_delay_ms`` means one resolution step,
    NEST's and PyNN's minimum delay (PyNN's default delay when none is given).

    ``inter_length_scale`` L (grid units): inter-population p = p_inter_max exp(-(D / L)^2).
    ``p_exc_to_exc`` / ``w_exc_to_exc_pA``: intra-population E->E (off by default; the script:
    0.59, +0.1 nA), self-synapses included (PyNN ``FixedProbabilityConnector``'s default
    ``allow_self_connections=True``; SPEC says nothing else). ``n_noise_inputs``: input
    populations of the sensor kind that get noise only (no DC) and feed the reservoir like the
    sensors (the script's "high-level input"). The defaults draw the networks of before these
    fields, bit for bit.
    """

    n_populations: int = 300
    neurons_per_population: int = 40
    inhibitory_fraction: float = 0.2
    spectral_radius: float = 1.15
    self_connections: bool = False
    p_inter_max: float = 0.3
    p_exc_to_inh: float = 0.1
    p_inh_to_exc: float = 0.1
    w_exc_to_inh_pA: float = 1000.0
    w_inh_to_exc_pA: float = -1000.0
    inter_weight_pA_per_unit: float = 1000.0
    inter_delay_ms: float | tuple[float, float] = 100.0
    inter_delay_per_pair: bool = False
    inter_length_scale: float = 1.0
    p_exc_to_exc: float = 0.0
    w_exc_to_exc_pA: float = 100.0
    n_noise_inputs: int = 0
    intra_delay_ms: float | None = None
    input_delay_ms: float | None = None
    noise_sd_pA: float = 2000.0
    noise_dt_ms: float = 1.0
    noise_on: str = "all"
    n_sensors: int = 4
    n_control: int = 0
    neurons_per_input: int = 32
    p_input: float = 0.1
    input_weight_pA_per_unit: float = 1000.0
    sensor_dc_pA_per_unit: float = 40.0
    control_dc_pA_per_unit: float = 40.0
    monitor_weight_pA: float = 1000.0
    neuron: LIFParams = LIFParams()
    monitor: LIFParams = MONITOR
    h_ms: float = 1.0
    dtype: str = "float64"

    def __post_init__(self):
        def need(ok, field, value, allowed):
            if not ok:
                raise ValueError(f"ReservoirConfig.{field} = {value!r}; allowed: {allowed}")

        for f in ("n_populations", "neurons_per_population", "neurons_per_input"):
            v = getattr(self, f)
            need(isinstance(v, int | np.integer) and v >= 1, f, v, "an integer >= 1")
        for f in ("n_sensors", "n_control", "n_noise_inputs"):
            v = getattr(self, f)
            need(isinstance(v, int | np.integer) and not isinstance(v, bool) and v >= 0, f, v,
                 "an integer >= 0")
        need(self.n_sensors + self.n_control + self.n_noise_inputs <= 250, "n_control", self.n_control,
             "n_sensors + n_control + n_noise_inputs <= 250")
        ls = self.inter_length_scale
        need(isinstance(ls, int | float | np.floating) and math.isfinite(ls) and ls > 0,
             "inter_length_scale", ls, "(0, inf), finite")
        need(isinstance(self.inter_delay_per_pair, bool | np.bool_), "inter_delay_per_pair",
             self.inter_delay_per_pair, "True or False")
        f = self.inhibitory_fraction
        need(0.0 <= f < 1.0, "inhibitory_fraction", f, "[0, 1)")
        need(self.n_exc >= 1, "inhibitory_fraction", f, "leaving >= 1 excitatory neuron per population")
        need(math.isfinite(self.h_ms) and self.h_ms > 0, "h_ms", self.h_ms, "(0, inf)")
        need(self.dtype in DTYPES, "dtype", self.dtype, sorted(DTYPES))
        need(self.noise_on in NOISE_TARGETS, "noise_on", self.noise_on, NOISE_TARGETS)
        need(math.isfinite(self.spectral_radius) and self.spectral_radius >= 0, "spectral_radius",
             self.spectral_radius, "[0, inf)")
        need(math.isfinite(self.noise_sd_pA) and self.noise_sd_pA >= 0, "noise_sd_pA",
             self.noise_sd_pA, "[0, inf)")
        for f in ("p_inter_max", "p_exc_to_inh", "p_inh_to_exc", "p_exc_to_exc", "p_input"):
            v = getattr(self, f)
            need(0.0 <= v <= 1.0, f, v, "[0, 1]")
        for f in ("w_exc_to_inh_pA", "w_inh_to_exc_pA", "w_exc_to_exc_pA", "inter_weight_pA_per_unit",
                  "input_weight_pA_per_unit", "sensor_dc_pA_per_unit", "control_dc_pA_per_unit",
                  "monitor_weight_pA"):
            v = getattr(self, f)
            need(math.isfinite(v), f, v, "a finite number")
        self._steps("noise_dt_ms", self.noise_dt_ms)
        self._steps("intra_delay_ms", self.intra_delay)
        self._steps("input_delay_ms", self.input_delay)
        d = self.inter_delay_ms
        if isinstance(d, tuple | list):
            need(len(d) == 2 and d[0] <= d[1], "inter_delay_ms", d, "a number or (lo, hi) with lo <= hi")
            need(d[0] >= self.h_ms - 1e-12, "inter_delay_ms", d,
                 f"bounds >= h_ms = {self.h_ms} (one step{', per pair' if self.inter_delay_per_pair else ''})")
            need(math.isfinite(d[1]), "inter_delay_ms", d, "finite bounds")
        else:
            self._steps("inter_delay_ms", d)
        self.neuron.arrays()
        self.monitor.arrays()

    def _steps(self, field, ms):
        try:
            return lif.steps_of(float(ms), self.h_ms, f"ReservoirConfig.{field}", minimum=1)
        except (TypeError, ValueError) as e:
            raise ValueError(f"ReservoirConfig.{field} = {ms!r}; allowed: a multiple of h_ms = "
                             f"{self.h_ms} ms, >= one step ({e})") from None

    @property
    def n_exc(self) -> int:
        return int(round(self.neurons_per_population * (1.0 - self.inhibitory_fraction)))

    @property
    def n_inh(self) -> int:
        return self.neurons_per_population - self.n_exc

    @property
    def intra_delay(self) -> float:
        return self.h_ms if self.intra_delay_ms is None else float(self.intra_delay_ms)

    @property
    def input_delay(self) -> float:
        return self.h_ms if self.input_delay_ms is None else float(self.input_delay_ms)

    @property
    def torch_dtype(self) -> torch.dtype:
        return DTYPES[self.dtype]


class Layout(NamedTuple):
    """Index ranges of one network's neurons."""

    n_reservoir: int
    sensor_start: int
    control_start: int
    noise_input_start: int  # the noise-only input populations (``n_noise_inputs``)
    monitor_start: int
    n: int


def layout(cfg: ReservoirConfig) -> Layout:
    n_res = cfg.n_populations * cfg.neurons_per_population
    s0 = n_res
    c0 = s0 + cfg.n_sensors * cfg.neurons_per_input
    z0 = c0 + cfg.n_control * cfg.neurons_per_input
    m0 = z0 + cfg.n_noise_inputs * cfg.neurons_per_input
    return Layout(n_res, s0, c0, z0, m0, m0 + cfg.n_populations)


def positions(n_populations: int) -> np.ndarray:
    """Grid positions ``[P, 3]``: x = i mod 3, y = (i div 3) mod 3, z = i div 9."""
    i = np.arange(n_populations)
    return np.stack([i % 3, (i // 3) % 3, i // 9], axis=1).astype(np.float64)


def bernoulli_positions(rng: np.random.Generator, n_trials: int, p: float) -> np.ndarray:
    """Sorted indices of the successes among ``n_trials`` independent Bernoulli(p) trials.

    Drawn exactly as: the number of successes ~ Binomial(n_trials, p), then a uniformly random
    subset of that size (cost grows with the successes, not the trials).
    """
    if n_trials <= 0 or p <= 0:
        return np.zeros(0, dtype=np.int64)
    if p >= 1:
        return np.arange(n_trials, dtype=np.int64)
    k = int(rng.binomial(n_trials, p))
    return np.sort(rng.choice(n_trials, size=k, replace=False, shuffle=False)).astype(np.int64)


@dataclasses.dataclass(frozen=True)
class Connectivity:
    """One network's synapses (neuron indices as in ``layout``) and its population matrices."""

    pre: np.ndarray
    post: np.ndarray
    weight_pA: np.ndarray
    delay_steps: np.ndarray
    kind: np.ndarray  # 0 E->I, 1 I->E, 2 inter E->E, 3 sensor, 4 control, 5 monitor, 6 intra E->E, 7 noise input
    w_res: np.ndarray  # [P, P] population weights (nA), post x pre
    w_in: np.ndarray  # [P, n_sensors] (nA)
    w_control: np.ndarray  # [P, n_control] (nA)
    w_noise_in: np.ndarray  # [P, n_noise_inputs] (nA)
    inter_delay_pair_steps: np.ndarray | None  # [P, P] post x pre (inter_delay_per_pair), else None

    KINDS = ("exc_to_inh", "inh_to_exc", "inter", "sensor", "control", "monitor", "exc_to_exc",
             "noise_input")


def build_connectivity(cfg: ReservoirConfig, seed: int) -> Connectivity:
    """Draw one network from ``seed`` (same seed, same network).

    Draw order: w_res, w_in, w_control, E->I, I->E, inter (by squared distance), sensors,
    controls, per-synapse inter delays; then, only when enabled (so the networks of the
    defaults are those of before these options), the per-pair delay matrix (instead of the
    per-synapse delays), intra E->E, w_noise_in and the noise-input synapses.
    """
    rng = np.random.default_rng([int(seed), 0x5EED])
    P, npp, ne, ni = cfg.n_populations, cfg.neurons_per_population, cfg.n_exc, cfg.n_inh
    lay = layout(cfg)
    h = cfg.h_ms
    w = rng.standard_normal((P, P))
    if not cfg.self_connections:
        np.fill_diagonal(w, 0.0)
    rho = float(np.max(np.abs(np.linalg.eigvals(w)))) if P > 0 else 0.0
    w = w * (cfg.spectral_radius / rho) if rho > 0 else w * 0.0
    w_in = rng.standard_normal((P, cfg.n_sensors))
    w_ctrl = rng.standard_normal((P, cfg.n_control))
    pres, posts, ws, ds, kinds = [], [], [], [], []

    def add(pre, post, weight, delay_steps, kind):
        pres.append(pre.astype(np.int64))
        posts.append(post.astype(np.int64))
        ws.append(np.broadcast_to(np.asarray(weight, dtype=np.float64), pre.shape).copy())
        ds.append(np.broadcast_to(np.asarray(delay_steps, dtype=np.int64), pre.shape).copy())
        kinds.append(np.full(pre.shape, kind, dtype=np.int8))

    d_intra = round(cfg.intra_delay / h)
    d_input = round(cfg.input_delay / h)
    # intra-population E -> I and I -> E
    if ni > 0:
        k = bernoulli_positions(rng, P * ne * ni, cfg.p_exc_to_inh)
        pop, e, i = k // (ne * ni), (k // ni) % ne, k % ni
        add(pop * npp + e, pop * npp + ne + i, cfg.w_exc_to_inh_pA, d_intra, 0)
        k = bernoulli_positions(rng, P * ni * ne, cfg.p_inh_to_exc)
        pop, i, e = k // (ni * ne), (k // ne) % ni, k % ne
        add(pop * npp + ne + i, pop * npp + e, cfg.w_inh_to_exc_pA, d_intra, 1)
    # inter-population E -> E, grouped by squared distance (same p)
    pos = positions(P)
    d2 = np.rint(((pos[:, None, :] - pos[None, :, :]) ** 2).sum(-1)).astype(np.int64)
    ls2 = float(cfg.inter_length_scale) ** 2
    for dd in np.unique(d2):
        if dd == 0 and not cfg.self_connections:
            continue
        p = cfg.p_inter_max * math.exp(-float(dd) / ls2)  # D^2 / 1.0 == D^2 exactly: the default
        if p <= 0:
            continue
        post_pop, pre_pop = np.nonzero(d2 == dd)
        if dd == 0:
            keep = post_pop == pre_pop
            post_pop, pre_pop = post_pop[keep], pre_pop[keep]
        k = bernoulli_positions(rng, len(post_pop) * ne * ne, p)
        pair, a, b = k // (ne * ne), (k // ne) % ne, k % ne
        ip, jp = post_pop[pair], pre_pop[pair]
        weight = cfg.inter_weight_pA_per_unit * w[ip, jp]
        add(jp * npp + a, ip * npp + b, weight, 0, 2)
    # sensor and control populations -> every reservoir excitatory neuron
    n_in = cfg.neurons_per_input
    for kind, start, count, wmat in ((3, lay.sensor_start, cfg.n_sensors, w_in),
                                     (4, lay.control_start, cfg.n_control, w_ctrl)):
        for s in range(count):
            k = bernoulli_positions(rng, n_in * P * ne, cfg.p_input)
            a, pop, e = k // (P * ne), (k // ne) % P, k % ne
            add(start + s * n_in + a, pop * npp + e,
                cfg.input_weight_pA_per_unit * wmat[pop, s], d_input, kind)
    # monitors
    pop = np.repeat(np.arange(P), ne)
    e = np.tile(np.arange(ne), P)
    add(pop * npp + e, lay.monitor_start + pop, cfg.monitor_weight_pA, d_intra, 5)

    pre, post = np.concatenate(pres), np.concatenate(posts)
    weight, delay, kind = np.concatenate(ws), np.concatenate(ds), np.concatenate(kinds)
    inter = kind == 2
    d = cfg.inter_delay_ms
    pair_delay = None
    if isinstance(d, tuple | list) and cfg.inter_delay_per_pair:
        ms = rng.uniform(float(d[0]), float(d[1]), (P, P))  # post x pre
        pair_delay = np.maximum(1, np.rint(ms / h)).astype(np.int64)
        delay[inter] = pair_delay[post[inter] // npp, pre[inter] // npp]
    elif isinstance(d, tuple | list):
        ms = rng.uniform(float(d[0]), float(d[1]), int(inter.sum()))
        delay[inter] = np.maximum(1, np.rint(ms / h)).astype(np.int64)
    else:
        delay[inter] = round(float(d) / h)
    pres, posts, ws, ds, kinds = [pre], [post], [weight], [delay], [kind]
    # the options of SPEC §3b, drawn after all of the above (and only when enabled)
    if cfg.p_exc_to_exc > 0:  # intra E -> E, self-synapses included (PyNN's default)
        k = bernoulli_positions(rng, P * ne * ne, cfg.p_exc_to_exc)
        pop, a, b = k // (ne * ne), (k // ne) % ne, k % ne
        add(pop * npp + a, pop * npp + b, cfg.w_exc_to_exc_pA, d_intra, 6)
    w_noise = np.zeros((P, 0))
    if cfg.n_noise_inputs > 0:  # noise-only input populations, wired like the sensors
        w_noise = rng.standard_normal((P, cfg.n_noise_inputs))
        for s in range(cfg.n_noise_inputs):
            k = bernoulli_positions(rng, n_in * P * ne, cfg.p_input)
            a, pop, e = k // (P * ne), (k // ne) % P, k % ne
            add(lay.noise_input_start + s * n_in + a, pop * npp + e,
                cfg.input_weight_pA_per_unit * w_noise[pop, s], d_input, 7)
    if len(pres) > 1:
        pre, post = np.concatenate(pres), np.concatenate(posts)
        weight, delay, kind = np.concatenate(ws), np.concatenate(ds), np.concatenate(kinds)
    return Connectivity(pre, post, weight, delay, kind, w, w_in, w_ctrl, w_noise, pair_delay)


class ReservoirState(NamedTuple):
    """Explicit state of B networks. ``raster[b, t mod L]`` holds the spikes of step t, bit-packed."""

    neurons: LIFState  # [B, n] tensors, V relative to E_L
    raster: torch.Tensor  # int64 [B, L, ceil(n / 64)]
    noise_pA: torch.Tensor  # [B, n] current noise draw
    t_step: int  # steps simulated so far


class RunRecord(NamedTuple):
    """Optional traces of one ``run``: counts always, V and spikes when ``record='full'``."""

    counts: torch.Tensor  # int32 [B, steps, 2P + S + C + Z]: E of pop i, I of pop i, sensor s, control c, noise input z
    v_mV: torch.Tensor | None  # [B, steps, n] absolute V after each step
    spikes: torch.Tensor | None  # uint8 [B, steps, n]


_EXT = None
_EXT_ERROR: str | None = None
_EXT_LOCK = threading.Lock()  # one load per process; build.py's flock orders the processes


def load_kernel(verbose: bool = False):
    """Compile (once, cached in ``TORCH_EXTENSIONS_DIR`` or ~/.cache/tigrillo_ext) and load the
    C++ kernel; returns None (and warns once) if that fails, the torch path is used then. The
    build runs under a lock that a killed build does not leave stuck, and waits at most
    ``TIGRILLO_BUILD_TIMEOUT_S`` (default 600 s) for another process's build (``build.py``;
    ``python -m tigrillo_lib.snn.build`` builds ahead of use). A ``TIGRILLO_SIMD`` or
    ``TIGRILLO_BUILD_TIMEOUT_S`` value that is not one of the allowed ones is a ``ValueError``
    before anything is built (a typo must not silently fall back to the slow path)."""
    global _EXT, _EXT_ERROR
    with _EXT_LOCK:
        if _EXT is not None or _EXT_ERROR is not None:
            return _EXT
        if os.environ.get("TIGRILLO_NO_CPP", "0") not in ("", "0"):
            _EXT_ERROR = "disabled by TIGRILLO_NO_CPP"
            return None
        from . import build

        # outside the try: a bad value is the user's error, not a build failure
        _simd_flags()
        build.build_timeout_s()
        try:
            _EXT = build.build_kernel(verbose=verbose)
        except Exception as e:  # noqa: BLE001 - any build failure means: use the torch path
            _EXT_ERROR = f"{type(e).__name__}: {e}"
            warnings.warn(f"tigrillo snn C++ kernel unavailable, using the torch path: {_EXT_ERROR}",
                          stacklevel=2)
        return _EXT


_AVX2 = ["-mavx2", "-mfma"]
_AVX512 = ["-mavx512f", "-mavx512dq", "-mavx512vl", "-mavx512bw"]


def _simd_flags() -> list[str]:
    """Compiler flags for the instruction sets this CPU has, of AVX2 + FMA (the neuron loop
    vectorises) and AVX-512 F/DQ/VL/BW (the noise hash and ziggurat, 8 pairs at a time). The
    results are the same bits on every set: the arithmetic is IEEE either way and FMA
    contraction is off. ``TIGRILLO_SIMD=generic|avx2|avx512`` caps it (e.g. to test the
    smaller builds)."""
    try:
        flags = next((line.split(":", 1)[1].split() for line in
                      Path("/proc/cpuinfo").read_text().splitlines() if line.startswith("flags")), [])
    except OSError:
        flags = []
    have = set(flags)
    cap = os.environ.get("TIGRILLO_SIMD", "")
    if cap not in ("", "generic", "avx2", "avx512"):
        raise ValueError(f"TIGRILLO_SIMD={cap!r}; allowed: generic, avx2, avx512 (or unset)")
    out = []
    if {"avx2", "fma"} <= have and cap != "generic":
        out += _AVX2
        if {"avx512f", "avx512dq", "avx512vl", "avx512bw"} <= have and cap != "avx2":
            out += _AVX512
    return out


def _simd_name(flags: list[str]) -> str:
    """The build directory of a flag set: one build per instruction set, so that a home
    directory shared by cluster nodes of different CPUs never hands one a build it cannot run."""
    return "avx512" if "-mavx512f" in flags else "avx2" if flags else "generic"


def _compact_synapses(post: np.ndarray, w: np.ndarray, n: int):
    """The kernel's compact synapse layout: 4 bytes a synapse instead of 12 (int32 slot and
    float64 weight), so that paper-scale synapse arrays fit in L2 cache.

    All synapses of a population pair share one weight, so a network has few distinct
    weights. Synapse ``q`` becomes ``post | index << 16`` (two uint16 in an int32) into the
    sorted table of distinct weights; table entries ``< n_neg`` are the negative ones, which
    go to the inhibitory current. Returns ``(syn, table, n_neg)``; with more than 65536
    neurons or distinct weights, empty tensors and ``n_neg = -1``: the kernel then reads the
    plain ``tgt``/``w`` arrays. Same weights, same order: the same bits.
    """
    table, idx = np.unique(w, return_inverse=True)
    if n > 1 << 16 or len(table) > 1 << 16:
        return torch.zeros(0, dtype=torch.int32), torch.zeros(0, dtype=torch.as_tensor(w).dtype), -1
    packed = (post.astype(np.uint32) | (idx.astype(np.uint32) << 16)).view(np.int32)
    n_neg = int(np.searchsorted(table, 0.0, side="left"))
    return torch.from_numpy(packed.copy()), torch.from_numpy(table.copy()), n_neg


RUN_SPAN = 32  # targets of one run lie in [base, base + RUN_SPAN)
RUN_WEIGHTS = 1 << 18  # the run layout's weight index has 18 bits
RUNS_MIN_SYNAPSES = 4.0  # mean synapses per run from which the kernel uses the runs by default


def _huge_page_copy(x: np.ndarray) -> torch.Tensor:
    """``x`` copied into memory that asks for transparent huge pages (``MADV_HUGEPAGE``) where
    that exists: the kernel reads the run array at random places (tens of MB at the code's
    density), and with 4 KB pages nearly every read is a TLB miss as well. Same values."""
    import mmap

    if x.nbytes < 1 << 21 or not hasattr(mmap, "MADV_HUGEPAGE"):
        return torch.from_numpy(np.ascontiguousarray(x).copy())
    align = 1 << 21
    buf = mmap.mmap(-1, x.nbytes + align)
    try:
        buf.madvise(mmap.MADV_HUGEPAGE)
    except OSError:
        pass
    raw = np.frombuffer(buf, dtype=np.uint8)
    skip = (-raw.ctypes.data) % align
    out = raw[skip: skip + x.nbytes].view(x.dtype).reshape(x.shape)
    out[...] = x
    return torch.from_numpy(out)  # keeps buf alive through numpy's base chain


def _run_layout(key: np.ndarray, post: np.ndarray, wi: np.ndarray, table: np.ndarray, n_keys: int,
                hi: np.ndarray, chunk: int):
    """The kernel's run layout: the synapses of one record (target part, delay class, pre
    neuron), in their delivery order, cut into runs of one weight onto increasing targets
    within a window ``[base, base + RUN_SPAN)``, ``base`` a multiple of ``chunk`` (the neurons
    of one 64-byte vector: 8 in float64, 16 in float32). A run is one int64,
    ``mask | (base / 8) << 32 | weight index << 45 | edge << 63`` (bit q of the 32-bit mask:
    target base + q; 13 bits of base / 8 and 18 of weight index: up to 65536 neurons and
    ``RUN_WEIGHTS`` distinct weights, else the kernel uses another layout). The weight table
    is reordered by first use in the runs, so that the weights of one record (those of its
    pre population onto the post populations of one delay class) lie side by side: a record
    reads a few lines of it, not one line of a 0.5 MB table per run. A negative weight goes
    to the inhibitory current (its sign, as in the other layouts). All synapses of a (pre neuron, post population) pair share one weight, so a run
    is typically a whole post population's share: 8 bytes for ~5 synapses at the code's
    density, and the kernel adds it as RUN_SPAN / chunk vector adds of one weight, masked to
    the targets, with no branch on the count. The vectors are loaded and stored whole (the
    untargeted lanes unchanged), so that the next run onto the same neurons gets them by store
    forwarding; ``edge`` marks the runs whose window reaches beyond their part (``hi``, the
    end of the synapse's target part; parts are other threads' neurons), which the kernel adds
    with masked stores instead.

    A run is a maximal stretch of consecutive synapses, so every target sees its weights in
    the order of the synapse arrays (targets within a run are distinct): the same additions
    in the same order as one synapse at a time, the same bits. ``key``: the record of each
    (sorted) synapse; ``wi``: index of each synapse's weight in ``table``. Returns
    ``(runs, ptr, run_table)``: ``ptr[r] .. ptr[r + 1]`` the runs of record r, ``run_table``
    the weights in the order the runs index them.
    """
    m = len(key)
    if m == 0:
        return torch.zeros(0, dtype=torch.int64), torch.zeros(n_keys + 1, dtype=torch.int64), torch.from_numpy(table)
    post = post.astype(np.int64)
    start = np.ones(m, dtype=bool)
    start[1:] = (key[1:] != key[:-1]) | (wi[1:] != wi[:-1]) | (post[1:] <= post[:-1])
    while True:  # cut runs whose span exceeds the window, at the first target beyond it
        first = np.flatnonzero(start)
        rid = np.cumsum(start) - 1
        base = post[first] - post[first] % chunk
        over = post - base[rid] >= RUN_SPAN
        if not over.any():
            break
        q = np.flatnonzero(over)
        _, k = np.unique(rid[q], return_index=True)
        start[q[k]] = True
    bits = np.left_shift(np.uint64(1), (post - base[rid]).astype(np.uint64))
    mask = np.bitwise_or.reduceat(bits, first)
    edge = (base + RUN_SPAN > hi[first]).astype(np.uint64)
    used, first_use = np.unique(wi[first], return_index=True)
    by_use = used[np.argsort(first_use)]
    rank = np.zeros(len(table), dtype=np.int64)
    rank[by_use] = np.arange(len(by_use))
    runs = (mask | ((base // 8).astype(np.uint64) << np.uint64(32))
            | (rank[wi[first]].astype(np.uint64) << np.uint64(45)) | (edge << np.uint64(63)))
    cnt = np.bincount(key[first], minlength=n_keys)
    ptr = np.zeros(n_keys + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(cnt)
    return _huge_page_copy(runs.view(np.int64)), torch.from_numpy(ptr), torch.from_numpy(table[by_use].copy())


def _unpack(rows: torch.Tensor, n: int) -> torch.Tensor:
    """int64 [B, W] bit rows -> bool [B, n]."""
    bits = (rows[..., None] >> torch.arange(64, dtype=torch.int64)) & 1
    return bits.reshape(rows.shape[0], -1)[:, :n].bool()


def _pack(spikes: torch.Tensor, words: int) -> torch.Tensor:
    """bool [B, n] -> int64 [B, W] bit rows."""
    B, n = spikes.shape
    x = torch.zeros(B, words * 64, dtype=torch.int64)
    x[:, :n] = spikes.to(torch.int64)
    return (x.view(B, words, 64) << torch.arange(64, dtype=torch.int64)).sum(-1)


class Reservoir:
    """B independent reservoir networks (built from ``seeds``) and how to run them."""

    def __init__(self, config: ReservoirConfig, seeds: Sequence[int], conns: Sequence[Connectivity],
                 n_parts: int):
        self.config = config
        self.seeds = tuple(int(s) for s in seeds)
        self.connectivity = tuple(conns)
        cfg = config
        self.layout = lay = layout(cfg)
        self.batch = B = len(self.seeds)
        n = lay.n
        dtype = cfg.torch_dtype
        h = cfg.h_ms
        # neuron types: 0 reservoir E, 1 reservoir I, 2.. sensor s, then control c, then noise
        # input z, last monitor; the kernel reads per-type constants, the torch path the same
        # values per neuron
        S, C, Z = cfg.n_sensors, cfg.n_control, cfg.n_noise_inputs
        self.n_types = nty = 3 + S + C + Z
        ntype = np.full(n, nty - 1, dtype=np.uint8)
        r = np.arange(lay.n_reservoir)
        ntype[r] = np.where(r % cfg.neurons_per_population < cfg.n_exc, 0, 1)
        ntype[lay.sensor_start: lay.monitor_start] = 2 + np.arange(lay.monitor_start - lay.sensor_start) // cfg.neurons_per_input
        self.ntype = torch.as_tensor(ntype)
        change = np.flatnonzero(np.diff(ntype.astype(np.int64))) + 1
        self.segments = torch.as_tensor(np.concatenate([[0], change, [n]]), dtype=torch.int64)
        self.type_props: Propagators = lif.cat_propagators([
            lif.propagators(cfg.neuron, h, dtype, nty - 1),
            lif.propagators(cfg.monitor, h, dtype, 1),
        ])
        idx = self.ntype.to(torch.int64)
        self.props = Propagators(*(f[idx] for f in self.type_props))
        sd = np.full(nty, cfg.noise_sd_pA)
        sd[-1] = 0.0
        if cfg.noise_on == "excitatory_and_sensors":
            sd[1] = 0.0
        self.type_sd = torch.as_tensor(sd, dtype=torch.float64)
        self.noise_sd = self.type_sd[idx]
        self.noisy_index = torch.nonzero(self.noise_sd > 0).flatten()
        P = cfg.n_populations
        grp = np.full(n, -1, dtype=np.int32)
        pop = r // cfg.neurons_per_population
        grp[r] = np.where(r % cfg.neurons_per_population < cfg.n_exc, pop, P + pop)
        grp[lay.sensor_start: lay.control_start] = 2 * P + np.arange(lay.control_start - lay.sensor_start) // cfg.neurons_per_input
        grp[lay.control_start: lay.monitor_start] = 2 * P + S + np.arange(lay.monitor_start - lay.control_start) // cfg.neurons_per_input
        self.group = torch.as_tensor(grp)
        self.n_groups = 2 * P + S + C + Z
        self.noise_period = round(cfg.noise_dt_ms / h)
        self.keys = torch.tensor([noise.stream_key(s, 1) for s in self.seeds], dtype=torch.int64)
        # synapses of all B networks, sorted by (target part, delay class, global pre, draw order)
        all_delays = np.unique(np.concatenate([c.delay_steps for c in conns]))
        self.delays = torch.as_tensor(all_delays, dtype=torch.int64)
        self.history = int(all_delays.max()) + 1 if len(all_delays) else 1
        self.words = (n + 63) // 64
        n_parts = max(1, min(int(n_parts), (n + 63) // 64))
        lo = np.array([min(n, int(math.ceil(p * n / n_parts / 64)) * 64) for p in range(n_parts + 1)])
        lo[-1] = n
        self.part_lo = torch.as_tensor(lo, dtype=torch.int64)
        pre_g = np.concatenate([c.pre + b * n for b, c in enumerate(conns)])
        post = np.concatenate([c.post for c in conns])
        wt = np.concatenate([c.weight_pA for c in conns])
        kcls = np.searchsorted(all_delays, np.concatenate([c.delay_steps for c in conns]))
        part = np.searchsorted(lo, post, side="right") - 1
        order = np.lexsort((np.arange(len(pre_g)), pre_g, kcls, part))
        pre_g, post, wt, kcls, part = pre_g[order], post[order], wt[order], kcls[order], part[order]
        K, G = len(all_delays), B * n
        key = (part * K + kcls) * G + pre_g
        cnt = np.bincount(key, minlength=n_parts * K * G).reshape(n_parts * K, G)
        ptr = np.zeros((n_parts * K, G + 1), dtype=np.int64)
        ptr[:, 1:] = np.cumsum(cnt, axis=1)
        block_start = np.concatenate([[0], np.cumsum(cnt.sum(1))[:-1]])
        ptr += block_start[:, None]
        self.ptr = torch.as_tensor(ptr.reshape(n_parts, K, G + 1))
        self.tgt = torch.as_tensor((post + (wt < 0) * n).astype(np.int32))  # slot: + n if inhibitory
        self.w = torch.as_tensor(wt, dtype=dtype)
        self._slot = torch.as_tensor(post + (pre_g // n) * n + (wt < 0) * G, dtype=torch.int64)
        self._syn, self._wtab, self._n_neg = _compact_synapses(post, self.w.numpy(), n)
        # the run layout's weight table: the compact one's, or its own (more than 2^16 weights)
        self._runs = torch.zeros(0, dtype=torch.int64)
        if self._n_neg >= 0:
            wi, self._rtab = self._syn.numpy().view(np.uint32) >> 16, self._wtab
        elif n <= 1 << 16:
            table, wi = np.unique(self.w.numpy(), return_inverse=True)
            self._rtab = torch.from_numpy(table.copy())
        if n <= 1 << 16 and len(self._rtab) <= RUN_WEIGHTS:
            self._runs, self._rptr, self._rtab = _run_layout(key, post, wi, self._rtab.numpy(), n_parts * K * G,
                                                             lo[part + 1], 64 // self.w.element_size())
            rows = np.arange(n_parts * K)[:, None] * G + np.arange(G + 1)[None, :]
            self._rptr = self._rptr[torch.from_numpy(rows.reshape(-1))].view(n_parts, K, G + 1)
        else:
            self._rptr = torch.zeros(n_parts, K, G + 1, dtype=torch.int64)
            self._rtab = torch.zeros(0, dtype=self.w.dtype)
        #: the kernel's synapse layout: 'runs' (_run_layout), 'compact' (_compact_synapses) or
        #: 'plain' (tgt, w), all the same bits. Default: runs when they hold RUNS_MIN_SYNAPSES
        #: synapses or more on average (the code's network: 5.2; twice as fast as compact
        #: there), else compact (the paper's: 2.4, where both are as fast), else plain
        dense = self._runs.numel() > 0 and len(self.w) >= RUNS_MIN_SYNAPSES * self._runs.numel()
        self.delivery = ("runs" if self._runs.numel() and (dense or self._n_neg < 0)
                         else "compact" if self._n_neg >= 0 else "plain")
        kn, wn, fn = noise.ziggurat_tables()
        self._zig = (torch.from_numpy(kn), torch.from_numpy(wn), torch.from_numpy(fn))

    # ------------------------------------------------------------------ construction
    @classmethod
    def build(cls, config: ReservoirConfig, seed: int | Sequence[int], batch: int | None = None,
              *, n_parts: int | None = None) -> Reservoir:
        """B networks: ``seed`` an int gives seeds ``seed, seed+1, ..., seed+B-1``; a sequence
        gives them explicitly (``batch`` then defaults to its length). The kernel's threads
        (``torch.get_num_threads()``) take whole networks. ``n_parts > 1`` also splits each
        network's neurons across threads, at one barrier per step: faster for B = 1 on idle
        cores, much slower on an oversubscribed machine, hence the default 1. It never
        changes a result."""
        if not isinstance(config, ReservoirConfig):
            raise ValueError(f"config must be a ReservoirConfig, got {type(config).__name__}")
        if isinstance(seed, int | np.integer):
            batch = 1 if batch is None else batch
            if int(batch) < 1:
                raise ValueError(f"batch must be >= 1, got {batch!r}")
            seeds = [int(seed) + b for b in range(int(batch))]
        else:
            seeds = [int(s) for s in seed]
            if batch is not None and int(batch) != len(seeds):
                raise ValueError(f"batch={batch} disagrees with {len(seeds)} seeds")
            if not seeds:
                raise ValueError("seed sequence must not be empty")
        conns = [build_connectivity(config, s) for s in seeds]
        return cls(config, seeds, conns, 1 if n_parts is None else n_parts)

    def initial_state(self) -> ReservoirState:
        """Every neuron at v_init (reservoir -65 mV = E_L, monitors -65 mV), nothing in flight."""
        B = self.batch
        neurons = lif.initial_state(self.props, B)
        raster = torch.zeros(B, self.history, self.words, dtype=torch.int64)
        return ReservoirState(neurons, raster, torch.zeros(B, self.layout.n, dtype=self.props.p22.dtype), 0)

    # ------------------------------------------------------------------ inputs
    def dc_table(self, sensor_values=None, control_values=None) -> torch.Tensor:
        """The held DC per neuron type [B, n_types] (pA) for sensor [B, n_sensors] and control
        [B, n_control] values; ``dc_table(...)[:, net.ntype]`` is the DC of every neuron."""
        cfg, B = self.config, self.batch
        dc = np.zeros((B, self.n_types))
        for name, vals, count, start, scale in (
            ("sensor_values", sensor_values, cfg.n_sensors, 2, cfg.sensor_dc_pA_per_unit),
            ("control_values", control_values, cfg.n_control, 2 + cfg.n_sensors, cfg.control_dc_pA_per_unit),
        ):
            if vals is None:
                continue
            # numpy, not torch: this runs every 20 ms of the loop, and small torch ops cost ~10 us
            x = vals.detach().cpu().numpy() if isinstance(vals, torch.Tensor) else vals
            x = np.asarray(x, dtype=np.float64)
            if x.size == 0 and count == 0:
                continue
            if x.shape != (B, count):
                raise ValueError(f"{name} must have shape [batch={B}, {count}], got {tuple(x.shape)}")
            if not np.isfinite(x).all():
                raise ValueError(f"{name} must be finite")
            dc[:, start: start + count] = x * scale
        return torch.from_numpy(dc).to(self.props.p22.dtype)

    # ------------------------------------------------------------------ simulation
    def run(self, state: ReservoirState, sensor_values=None, control_values=None, n_steps: int = 20,
            *, record: bool | str = False, backend: str = "auto", inplace: bool = False,
            threads: int | None = None):
        """Advance ``n_steps`` of h with the sensor/control DC held; return ``(state, monitors)``.

        ``monitors`` is the monitor V [B, n_populations] (mV) after the last step: the reservoir
        state. ``record='counts'`` (or True) also returns a ``RunRecord`` with spike counts per
        population and step; ``record='full'`` adds V and spikes of every neuron and step.
        ``backend``: 'auto' (C++ kernel if it compiles), 'cpp' or 'torch'. Pure: ``state`` is
        not modified, unless ``inplace=True``: then its tensors are advanced in place and
        returned in the new state (the same numbers, no copy of the state per call: the
        closed loop's hot path; ``state`` itself must not be used again). ``threads``: the C++
        kernel's team (default ``torch.get_num_threads()``); the result does not depend on it.
        """
        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        if record not in (False, True, "counts", "full"):
            raise ValueError(f"record must be False, True, 'counts' or 'full', got {record!r}")
        if backend not in ("auto", "cpp", "torch"):
            raise ValueError(f"backend must be 'auto', 'cpp' or 'torch', got {backend!r}")
        if threads is not None and not (isinstance(threads, int) and threads >= 1):
            raise ValueError(f"threads must be an integer >= 1 (or None), got {threads!r}")
        if state.neurons.v.shape != (self.batch, self.layout.n):
            raise ValueError(f"state is for shape {tuple(state.neurons.v.shape)}, this net is "
                             f"[{self.batch}, {self.layout.n}]")
        dc = self.dc_table(sensor_values, control_values)
        ext = None
        if backend in ("auto", "cpp"):
            ext = load_kernel()
            if ext is None and backend == "cpp":
                raise RuntimeError(f"C++ kernel unavailable: {_EXT_ERROR}")
        full = record == "full"
        if ext is not None:
            new, counts, v_rec, s_rec = self._run_cpp(ext, state, dc, n_steps, full, inplace,
                                                      threads or torch.get_num_threads())
        else:
            new, counts, v_rec, s_rec = self._run_torch(state, dc, n_steps, full, inplace)
        monitors = new.neurons.v[:, self.layout.monitor_start:] + self.props.e_l[self.layout.monitor_start:]
        if not record:
            return new, monitors
        if full:
            v_rec = v_rec + self.props.e_l
        return new, monitors, RunRecord(counts, v_rec if full else None, s_rec if full else None)

    def _clone(self, state: ReservoirState, inplace: bool = False):
        if inplace:
            tensors = (*state.neurons, state.raster, state.noise_pA)
            if not all(x.is_contiguous() for x in tensors):
                raise ValueError("inplace=True needs a state of contiguous tensors (as run returns)")
            return state.neurons, state.raster, state.noise_pA
        nr = LIFState(*(x.clone() for x in state.neurons))
        return nr, state.raster.clone(), state.noise_pA.clone()

    def _run_cpp(self, ext, state, dc, n_steps, full, inplace, threads):
        nr, raster, noise_cur = self._clone(state, inplace)
        B, n = self.batch, self.layout.n
        p = self.props
        n_parts = self.part_lo.shape[0] - 1
        counts = torch.zeros(B, n_parts, n_steps, self.n_groups, dtype=torch.int32)
        v_rec = torch.empty(B, n_steps, n, dtype=p.p22.dtype) if full else torch.empty(0, dtype=p.p22.dtype)
        s_rec = torch.empty(B, n_steps, n, dtype=torch.uint8) if full else torch.empty(0, dtype=torch.uint8)
        kn, wn, fn = self._zig
        tp = self.type_props
        if self.delivery not in ("runs", "compact", "plain"):
            raise ValueError(f"delivery must be 'runs', 'compact' or 'plain', got {self.delivery!r}")
        mode = {"plain": 0, "compact": 1, "runs": 2}[self.delivery]
        if mode == 2 and not self._runs.numel():
            mode = 1
        if mode == 1 and self._n_neg < 0:
            mode = 0
        wtab, n_neg = (self._rtab, -1) if mode == 2 else (self._wtab, self._n_neg)
        ext.run_window(nr.v, nr.i_ex, nr.i_in, nr.i_0, nr.refractory, raster, noise_cur, self.ntype,
                       tp.p22, tp.p21ex, tp.p21in, tp.p20, tp.p11ex, tp.p11in, tp.i_e, tp.theta,
                       tp.v_reset, tp.ref_steps, self.type_sd, self.group, self.part_lo, self.ptr,
                       self.tgt, self.w, self._syn, wtab, n_neg, self.delays,
                       dc.contiguous(), self.keys, kn, wn, fn, noise.ZIG_R, int(state.t_step),
                       n_steps, self.noise_period, counts, v_rec, s_rec, threads,
                       self._runs, self._rptr, mode, self.segments)
        new = ReservoirState(nr, raster, noise_cur, int(state.t_step) + n_steps)
        return new, counts[:, 0] if n_parts == 1 else counts.sum(1, dtype=torch.int32), v_rec, s_rec

    def _run_torch(self, state, dc, n_steps, full, inplace=False):
        nr, raster, noise_cur = self._clone(state, inplace)
        B, n = self.batch, self.layout.n
        G = B * n
        dtype = self.props.p22.dtype
        L = self.history
        n_parts, K = self.ptr.shape[0], self.ptr.shape[1]
        counts = torch.zeros(B, n_steps, self.n_groups, dtype=torch.int32)
        v_rec = torch.empty(B, n_steps, n, dtype=dtype) if full else None
        s_rec = torch.empty(B, n_steps, n, dtype=torch.uint8) if full else None
        grp = self.group.to(torch.int64)
        has_grp = grp >= 0
        noisy = self.noisy_index
        sd = self.noise_sd[noisy]
        dc = dc[:, self.ntype.to(torch.int64)]
        zero = torch.zeros(B, n, dtype=dtype)
        for s in range(n_steps):
            t = int(state.t_step) + s
            if t % self.noise_period == 0 and noisy.numel():
                cbase = (t // self.noise_period) * n
                for b in range(B):
                    g = noise.gauss_torch(int(self.keys[b]), cbase + noisy)
                    noise_cur[b, noisy] = (sd * g).to(dtype)
            # the neurons (no input: their currents only decay) ...
            spk, nr = lif.step(nr, lif.LIFInput(zero, zero, dc + noise_cur), self.props)
            # ... then the spikes emitted `delay` steps ago add to the decayed currents
            cur = torch.cat([nr.i_ex.reshape(-1), nr.i_in.reshape(-1)])
            for pp in range(n_parts):
                for k in range(K):
                    d = int(self.delays[k])
                    if t - d < 0:
                        continue
                    g = torch.nonzero(_unpack(raster[:, (t - d) % L], n).reshape(-1)).flatten()
                    if g.numel() == 0:
                        continue
                    start = self.ptr[pp, k, g]
                    lens = self.ptr[pp, k, g + 1] - start
                    total = int(lens.sum())
                    if total == 0:
                        continue
                    base = torch.repeat_interleave(start - (torch.cumsum(lens, 0) - lens), lens)
                    syn = base + torch.arange(total)
                    cur.index_add_(0, self._slot[syn], self.w[syn])
            nr = nr._replace(i_ex=cur[:G].view(B, n), i_in=cur[G:].view(B, n))
            raster[:, t % L] = _pack(spk, self.words)
            sel = spk & has_grp
            counts[:, s].index_add_(1, grp[has_grp], sel[:, has_grp].to(torch.int32))
            if full:
                v_rec[:, s] = nr.v
                s_rec[:, s] = spk.to(torch.uint8)
        return ReservoirState(nr, raster, noise_cur, int(state.t_step) + n_steps), counts, v_rec, s_rec

    # ------------------------------------------------------------------ readout
    @staticmethod
    def readout_potential(w_out: torch.Tensor, monitors: torch.Tensor) -> torch.Tensor:
        """Readout V as the code computes it: ``w_out [B, n_out, P] . monitors [B, P]`` -> [B, n_out]."""
        return torch.einsum("bop,bp->bo", w_out.to(monitors.dtype), monitors)

    def simulate_readout(self, w_out: torch.Tensor, counts: torch.Tensor,
                         v_init_mV: float | torch.Tensor | None = None) -> torch.Tensor:
        """Readout *neurons* (monitor parameters) fed by every excitatory neuron of population j
        with weight ``w_out[b, o, j] * monitor_weight_pA`` and the monitors' delay, simulated by
        ``lif.step`` from the per-step excitatory spike counts ``counts [B, steps, >= P]`` of a
        recorded run from the initial state. Returns V [B, steps, n_out] (mV). With
        ``v_init_mV = w_out . v_init(monitors)`` it equals ``readout_potential`` at every step;
        with the monitor's own v_init the difference decays as exp(-t / tau_m).
        """
        cfg = self.config
        P = cfg.n_populations
        B, steps = counts.shape[:2]
        dtype = self.props.p22.dtype
        w = w_out.to(dtype) * cfg.monitor_weight_pA
        n_out = w.shape[1]
        props = lif.propagators(cfg.monitor, cfg.h_ms, dtype, n_out)
        st = lif.initial_state(props, B)
        if v_init_mV is not None:
            v0 = torch.as_tensor(v_init_mV, dtype=dtype).expand(B, n_out)
            st = st._replace(v=(v0 - props.e_l).clone())
        d = round(cfg.intra_delay / cfg.h_ms)
        c = counts[..., :P].to(dtype)
        out = []
        zero = torch.zeros(B, n_out, dtype=dtype)
        for t in range(steps):
            if t - d >= 0:
                contrib = w * c[:, t - d, None, :]  # [B, n_out, P]
                w_ex = contrib.clamp(min=0).sum(-1)
                w_in = contrib.clamp(max=0).sum(-1)
            else:
                w_ex = w_in = zero
            _, st = lif.step(st, lif.LIFInput(w_ex, w_in, zero), props)
            out.append(st.v + props.e_l)
        return torch.stack(out, 1)
