"""NEST as the closed loop's brain: the reservoir stepped in NEST 3.10, 20 ms at a time.

``NestBrain(net)`` takes one ``Reservoir`` network, builds it in NEST through the PyNN
export (:mod:`tigrillo_lib.snn.pynn_export`: the same network and parameters a PyNN user
gets) and then steps NEST itself, as the Neurorobotics Platform did: every loop step set
the sensor DC, simulate 20 ms, read the monitors' V. It has ``Reservoir``'s interface for
the loop (``config``, ``layout``, ``batch``, ``initial_state()``, ``run(state,
sensor_values, control_values, n_steps, inplace=..., threads=...) -> (state, monitors)``),
so :class:`tigrillo_lib.loop.ClosedLoop` takes it as ``loop.net``
(``experiments.run_controller(..., brain="nest")``).

Why NEST directly for the stepping, not PyNN's ``run``: (1) PyNN's first ``run`` simulates
one ``min_delay`` past the time asked for (``pyNN.nest.simulator.State.run``), so the
kernel is always one step ahead of PyNN's clock; (2) every NEST current generator changes
its amplitude one step ahead (``step_current_generator``) or acts one step after it is set
(``dc_generator``), so a DC set between two simulations of 20 ms reaches the neurons one
step later than our kernel's (whose window's values act from its second step: ``lif``
module doc). The brain therefore holds the input DC in the input neurons' ``I_e``, which
enters the membrane update exactly as the generators' current does (``(I_e + i_0) P20``,
NEST's ``iaf_psc_exp::update``): one step of the window with the previous DC (what our
``i_0`` still holds), ``I_e`` set to the new DC, the remaining 19 steps. Between
``nest.Prepare()`` and ``nest.Cleanup()`` a ``nest.Run`` costs little (no per-call set-up),
so the two calls per window are cheap; noise off, the monitors equal ours to rounding (the
tests: 1e-9). Measured on 2 shared cores, 30 populations of 40 (``tuned``), one window:
``Run`` of 1 step 0.1-0.2 ms, setting ``I_e`` of the 128 sensor neurons 1.6-1.8 ms (NEST's
per-node ``set``, ~14 us a node), ``Run`` of 19 steps 1.7 ms (3.0 with noise), reading 30
monitors 0.4 ms. In the closed loop (``python -m tigrillo_lib.bench brains``, with noise):
0.3-0.5 s of wall time per simulated second, where our kernel takes 0.4-1.3 ms. With noise, NEST's ``noise_generator`` (``NoisyCurrentSource``): the same
statistics, other numbers.

The network state lives in the NEST kernel, not in the returned ``ReservoirState`` (a token
with empty tensors and the step count): a brain runs forward only. ``run`` refuses a state
that is not the brain's latest (say, a loop snapshot restored), and one NEST kernel per
process means the last brain built is the live one. ``wall_s`` and ``steps`` sum the time
spent in NEST and the steps simulated.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from . import pynn_export
from .lif import LIFState
from .reservoir import Reservoir, ReservoirState

_LIVE = [0]  # generation of the brain that owns the NEST kernel


class NestBrain:
    """One reservoir network in NEST, stepped window by window (module doc)."""

    def __init__(self, net: Reservoir, *, noise: bool = True, threads: int = 1, rng_seed: int | None = None):
        """``rng_seed`` (default the network's seed) seeds NEST's noise as ``rng_seed + 1``."""
        if not isinstance(net, Reservoir):
            raise ValueError(f"net must be a Reservoir, got {type(net).__name__}")
        if net.batch != 1:
            raise ValueError(f"net.batch = {net.batch}; allowed: 1 (one network per NEST brain)")
        if not (isinstance(threads, int) and threads >= 1):
            raise ValueError(f"threads = {threads!r}; allowed: an integer >= 1")
        self.source = net
        self.config, self.layout, self.batch = net.config, net.layout, 1
        self.noise, self.threads = bool(noise), threads
        # NEST's seeds lie in [1, 2^32 - 2]; ours start at 0
        self.rng_seed = int(net.seeds[0] if rng_seed is None else rng_seed) % (2**32 - 2) + 1
        self.exported = pynn_export.export_reservoir(net)
        self.wall_s = 0.0
        self.steps = 0
        self._gen = 0
        self._t = 0
        self._nest = None

    # -- the NEST network ------------------------------------------------------------------
    def _build(self) -> None:
        sim = pynn_export.import_pynn_nest()
        import nest

        if self._nest is not None and self._gen == _LIVE[0]:
            nest.Cleanup()
        pn = pynn_export.build_pynn(self.exported, sim=sim, noise=self.noise, record_spikes=False,
                                    threads=self.threads, rng_seed=self.rng_seed)
        _LIVE[0] += 1
        self._gen = _LIVE[0]
        self._nest = nest
        nc = pn.neurons.node_collection
        ex = self.exported
        lo = ex.group("neurons").start
        self._inputs = []  # (node collection, base I_e) per input channel
        for c in range(len(ex.header["inputs"])):
            idx = np.flatnonzero(ex.input_channel == c)
            if idx.size:
                if (np.diff(idx) != 1).any():
                    raise ValueError(f"input channel {c}: its neurons are not contiguous")
                self._inputs.append((nc[int(idx[0] - lo): int(idx[-1] - lo) + 1],
                                     ex.params["I_e"][idx].copy()))
            else:
                self._inputs.append(None)
        self._monitors = pn.monitors.node_collection
        self._dc = np.zeros(len(self._inputs))
        self._pn = pn
        nest.Prepare()

    def close(self) -> None:
        """End the NEST simulation (``nest.Cleanup``); a later ``initial_state`` rebuilds."""
        if self._nest is not None and self._gen == _LIVE[0]:
            self._nest.Cleanup()
            _LIVE[0] += 1
        self._nest = None

    def _token(self) -> ReservoirState:
        z = torch.zeros(1, 0, dtype=torch.float64)
        neurons = LIFState(z, z.clone(), z.clone(), z.clone(), torch.zeros(1, 0, dtype=torch.int32))
        return ReservoirState(neurons, torch.zeros(1, 0, 0, dtype=torch.int64), z.clone(), self._t)

    def initial_state(self) -> ReservoirState:
        """The network built afresh in NEST (every neuron at its V_init, nothing in flight)."""
        self._build()
        self._t = 0
        return self._token()

    def monitors(self) -> torch.Tensor:
        """The monitors' V now, [1, P] (mV)."""
        return torch.as_tensor(np.asarray(self._monitors.get("V_m"), dtype=np.float64))[None]

    # -- stepping --------------------------------------------------------------------------
    def run(self, state: ReservoirState, sensor_values=None, control_values=None, n_steps: int = 20,
            *, record: bool | str = False, backend: str = "nest", inplace: bool = False,
            threads: int | None = None):
        """``n_steps`` of h with the sensor/control DC held; ``(state, monitors [1, P])``, as
        ``Reservoir.run`` (``record``, ``backend``, ``threads`` are not used: NEST records
        nothing here, runs on the brain's own threads)."""
        if record:
            raise ValueError(f"record = {record!r}; allowed: False (a NEST brain records nothing)")
        n_steps = int(n_steps)
        if n_steps < 0:
            raise ValueError(f"n_steps must be >= 0, got {n_steps}")
        if self._nest is None or self._gen != _LIVE[0]:
            raise RuntimeError("this NEST brain is not live (closed, or another was built since): "
                               "call initial_state() first")
        if int(state.t_step) != self._t:
            raise ValueError(f"state is at step {state.t_step}, this NEST brain at step {self._t}: "
                             "a NEST brain runs forward only (its state lives in NEST)")
        dc = self.source.dc_table(sensor_values, control_values)[0].double().numpy()  # validates
        new_dc = dc[2: 2 + len(self._inputs)]
        nest, h = self._nest, self.config.h_ms
        tic = time.perf_counter()
        if n_steps:
            nest.Run(h)  # the first step: the previous DC, as our i_0
            for c, item in enumerate(self._inputs):
                if item is not None and new_dc[c] != self._dc[c]:
                    base = item[1]
                    # one value for the whole channel where its neurons share I_e (~20 % faster)
                    item[0].set(I_e=float(base[0] + new_dc[c]) if (base == base[0]).all()
                                else (base + new_dc[c]).tolist())
            self._dc = new_dc.copy()
            if n_steps > 1:
                nest.Run((n_steps - 1) * h)
        x = self.monitors()
        self.wall_s += time.perf_counter() - tic
        self.steps += n_steps
        self._t += n_steps
        return self._token(), x
