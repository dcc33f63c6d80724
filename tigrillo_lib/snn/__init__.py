"""Spiking population reservoir: NEST's ``iaf_psc_exp`` in torch (``lif``), the reservoir
of Vandesompele et al. 2019 (``reservoir``), counter-based noise (``noise``). Beside them,
imported on demand (they need PyNN, NEST or NIR): a controller as a PyNN network and a file
(``pynn_export``, ``pynn_standalone``), NEST as the closed loop's brain (``nest_brain``), and
as a NIR graph (``nir_export``, experimental)."""

from tigrillo_lib.infra.cache import family

from .lif import (
    LIFInput,
    LIFParams,
    LIFState,
    NeuronRun,
    Propagators,
    initial_state,
    propagators,
    simulate_neurons,
    step,
)
from .reservoir import (
    MONITOR,
    Connectivity,
    Reservoir,
    ReservoirConfig,
    ReservoirState,
    RunRecord,
    build_connectivity,
    load_kernel,
    positions,
)

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("snn", 1)

__all__ = [
    "MONITOR",
    "Connectivity",
    "LIFInput",
    "LIFParams",
    "LIFState",
    "NeuronRun",
    "Propagators",
    "Reservoir",
    "ReservoirConfig",
    "ReservoirState",
    "RunRecord",
    "build_connectivity",
    "initial_state",
    "load_kernel",
    "positions",
    "propagators",
    "simulate_neurons",
    "step",
]
