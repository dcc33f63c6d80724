"""Ablation points: one seed of one reservoir/RLS variant, learned and tested closed loop.

The sweeps of notebook 08 (issue 7) run :func:`run_point` over grids of :class:`AblationPoint`
with :class:`tigrillo_lib.infra.sweeps.Sweep` (one seed a point, the runner's contract)::

    from tigrillo_lib import ablations, sweeps

    sweep = sweeps.Sweep(ablations.run_point, ablations.AblationPoint(),
                         grid={"n_populations": [50, 100, 300], "seed": [0, 1, 2]},
                         name="ablation_size", inputs=ablations.point_inputs)
    df = sweep.run()                 # local process pool; or a Dask address / spec
    sweeps.summarize(df)             # mean and spread over seeds

A point is the protocol of :func:`tigrillo_lib.experiments.train_and_test` for one seed,
with only the free run and the sensors-cut control (no push or flip, to save time): learn
``open_loop_s`` (F = 0) + ``ramp_s`` (F 0 -> 0.95), then ``test_s`` free running, then the
same ``test_s`` from the same point with the sensor DC held at 0, and the target CPG played
open loop on the same body (the distance reference). The metrics are SPEC §6's, flat, plus
the wall-clock cost of learning and its split over network, physics and RLS.

What the swept fields mean (every other number is the SPEC default of
:class:`~tigrillo_lib.snn.reservoir.ReservoirConfig` / :class:`~tigrillo_lib.force.RLSConfig`):

- ``n_populations``, ``neurons_per_population``: reservoir size (paper 300 x 40); the readout
  has one input per population, so RLS's ``P`` is ``n_populations`` squared.
- ``alpha``: ``P(0) = I / alpha`` (paper 50, the authors' code 10).
- ``inter_delay``: ``"100ms"`` (paper) or ``"1-10ms"`` (uniform per synapse, a template of
  the authors' code).
- ``noise_on``: ``"all"`` neurons (paper) or ``"excitatory_and_sensors"`` (the code).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

from tigrillo_lib import cpg
from tigrillo_lib.infra import checks
from tigrillo_lib.infra.cache import family

from . import experiments
from .loop import LoopConfig
from .snn.reservoir import NOISE_TARGETS

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("ablations", 1, experiments.VERSION)

_LEGS = cpg.LEGS
#: ``AblationPoint.inter_delay`` -> ``ReservoirConfig.inter_delay_ms``.
INTER_DELAYS: dict[str, float | tuple[float, float]] = {"100ms": 100.0, "1-10ms": (1.0, 10.0)}

#: The metric keys of :func:`run_point`, in order (the sweep table's column order).
FREE_RUN_KEYS = ("nrmse", "freq_err_rel", "phase_err_deg", "distance_m", "distance_ratio",
                 "upright_min", "freq_readout_hz", "freq_target_hz")
CUT_KEYS = ("nrmse", "freq_err_rel", "phase_err_deg", "distance_ratio", "upright_min")
#: Wall seconds: learning (split into network, physics, RLS, the rest of the loop), then
#: everything else of the point (building the network, the two tests, the open-loop
#: reference run) and the whole point; ``point_cpu_s`` is the point's process CPU time (on a
#: shared machine the better cost measure: with one thread it is what the wall time would be
#: on an idle core).
TIMING_KEYS = ("learning_wall_s", "learning_network_s", "learning_physics_s", "learning_rls_s",
               "learning_other_s", "learning_steps", "rest_s", "point_wall_s", "point_cpu_s")
METRIC_KEYS = (
    "learning_status", "test_status", "success", *FREE_RUN_KEYS, "readout_max_abs_deg",
    "open_loop_distance_m",
    "sensors_cut_success", *(f"sensors_cut_{k}" for k in CUT_KEYS),
    "n_neurons", "n_readout_inputs", *TIMING_KEYS,
)


@dataclass(frozen=True)
class AblationPoint:
    """One ablation point: a reservoir/RLS variant, one seed, the learning and test durations.

    Defaults are the paper's single-gait setup (300 x 40, alpha 50, 100 ms delays, noise on
    all neurons, 40 s + 40 s learning, 30 s test). ``neurons_per_input`` (sensor population
    size, SPEC 32) is there for tiny test configs.
    """

    gait: str = "walking"
    n_populations: int = 300
    neurons_per_population: int = 40
    alpha: float = 50.0
    inter_delay: str = "100ms"
    noise_on: str = "all"
    seed: int = 0
    open_loop_s: float = 40.0
    ramp_s: float = 40.0
    test_s: float = 30.0
    neurons_per_input: int = 32
    #: ``LoopConfig.max_abs_readout_deg`` (the loop's default is 360). 1e6 here, i.e. in
    #: effect only a NaN readout stops a run (the hip command is clipped to the joint range
    #: anyway), so that a poor controller is measured rather than stopped;
    #: ``readout_max_abs_deg`` reports how far the free run's readout went.
    max_abs_readout_deg: float = 1e6
    #: ``experiments.PRESETS``: "tuned" (the measured working deviation, the ablations'
    #: base) or "paper" (SPEC §3 literally, a variant; formerly "spec", which is still read
    #: as "paper" with a FutureWarning). Only a preset that leaves the point's own fields
    #: (sizes, ``inter_delay``, ``noise_on``, ``alpha``, ``max_abs_readout_deg``) to it:
    #: not "code", whose delays, noise and alpha are its own (:data:`POINT_FIELDS`).
    reservoir: str = "tuned"

    def _number(self, name: str, lo: float, *, strict: bool = False,
                integer: bool = False) -> None:
        """Field ``name`` checked by :func:`tigrillo_lib.infra.checks.number`; a whole number
        given as a float (``3.0``) is kept as the int it names."""
        v = checks.number(f"AblationPoint.{name}", getattr(self, name), lo, strict=strict,
                          integer=integer)
        if integer:
            object.__setattr__(self, name, v)

    def __post_init__(self):
        if not isinstance(self.gait, str) or not self.gait:
            raise ValueError(f"AblationPoint.gait = {self.gait!r}; allowed: a gait name "
                             "(a file data/gaits/<name>.json)")
        self._number("n_populations", 1, integer=True)
        self._number("neurons_per_population", 2, integer=True)
        self._number("neurons_per_input", 1, integer=True)
        self._number("alpha", 0, strict=True)
        if self.inter_delay not in INTER_DELAYS:
            raise ValueError(f"AblationPoint.inter_delay = {self.inter_delay!r}; allowed: "
                             f"{sorted(INTER_DELAYS)}")
        if self.noise_on not in NOISE_TARGETS:
            raise ValueError(f"AblationPoint.noise_on = {self.noise_on!r}; allowed: "
                             f"{list(NOISE_TARGETS)}")
        self._number("seed", 0, integer=True)
        object.__setattr__(self, "reservoir", experiments.preset_name(self.reservoir))
        allowed = base_presets()
        if self.reservoir not in allowed:
            clash = (_clashes(experiments.PRESETS[self.reservoir])
                     if self.reservoir in experiments.PRESETS else None)
            why = (f" (it sets {clash}, which an ablation point sets itself)" if clash else "")
            raise ValueError(f"AblationPoint.reservoir = {self.reservoir!r}; allowed: "
                             f"{allowed}{why}")
        if not (isinstance(self.max_abs_readout_deg, int | float)
                and math.isfinite(self.max_abs_readout_deg) and self.max_abs_readout_deg > 0):
            raise ValueError(f"AblationPoint.max_abs_readout_deg = {self.max_abs_readout_deg!r}; "
                             "allowed: a finite number > 0")
        self._number("open_loop_s", 0)
        self._number("ramp_s", 0)
        self._number("test_s", 10)
        if self.open_loop_s + self.ramp_s <= 0:
            raise ValueError(f"AblationPoint.open_loop_s + ramp_s = "
                             f"{self.open_loop_s + self.ramp_s!r}; allowed: > 0 s (something to learn)")
        self.experiment()  # the gait file and the downstream configs' own checks

    def loop_config(self) -> LoopConfig:
        """The preset's loop (:func:`tigrillo_lib.experiments.preset_loop`) with this point's
        fields."""
        res = experiments.reservoir_preset(
            self.reservoir, n_populations=self.n_populations,
            neurons_per_population=self.neurons_per_population,
            inter_delay_ms=INTER_DELAYS[self.inter_delay], noise_on=self.noise_on,
            neurons_per_input=self.neurons_per_input)
        loop = experiments.preset_loop(self.reservoir, res,
                                       max_abs_readout_deg=float(self.max_abs_readout_deg))
        return dataclasses.replace(loop, rls=dataclasses.replace(loop.rls,
                                                                 alpha=float(self.alpha)))

    def experiment(self) -> experiments.GaitExperiment:
        """The :class:`~tigrillo_lib.experiments.GaitExperiment` of this point (no disturbances)."""
        return experiments.GaitExperiment(
            gait=self.gait, loop=self.loop_config(), open_loop_s=float(self.open_loop_s),
            ramp_s=float(self.ramp_s), test_s=float(self.test_s), disturbances=(),
            sensors_cut_test=True)

    @property
    def n_neurons(self) -> int:
        """Reservoir neurons (populations x neurons per population; sensors not counted)."""
        return self.n_populations * self.neurons_per_population


#: The fields of each part of a loop an :class:`AblationPoint` sets itself; a preset that
#: sets one of them is not a base for ablation points (:func:`base_presets`).
POINT_FIELDS = {"reservoir": ("n_populations", "neurons_per_population", "inter_delay_ms",
                              "noise_on", "neurons_per_input"),
                "rls": ("alpha",), "loop": ("max_abs_readout_deg",)}


def _clashes(preset: experiments.Preset) -> list[str]:
    return [f"{part}.{k}" for part, keys in POINT_FIELDS.items() for k in keys
            if k in getattr(preset, part)]


def base_presets() -> list[str]:
    """The presets an :class:`AblationPoint` can start from: those that set none of the
    point's own fields (:data:`POINT_FIELDS`), sorted."""
    return sorted(name for name, p in experiments.PRESETS.items() if not _clashes(p))


def _row(metrics, test: str) -> dict[str, Any] | None:
    if metrics is None or not len(metrics):
        return None
    rows = metrics[metrics["test"] == test]
    return rows.iloc[0].to_dict() if len(rows) else None


def run_point(point: AblationPoint) -> dict[str, bool | int | float | str]:
    """Learn and test ``point`` (module doc); flat metrics, keys :data:`METRIC_KEYS`.

    A run that diverges or fails in physics is not an error: its quality metrics are NaN,
    ``success`` is False and ``learning_status`` / ``test_status`` say what happened.
    ``success`` is :func:`tigrillo_lib.experiments.passes` on the free run (frequency within
    5%, NRMSE <= 0.35, distance >= 60% of the open-loop CPG's, phases within 30 deg, upright).
    """
    import pandas as pd

    t0, c0 = time.perf_counter(), time.process_time()
    exp = point.experiment()
    res = experiments.train_and_test(exp, [point.seed], progress=False)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    nan = float("nan")
    free, cut = _row(res.metrics, "free_run"), _row(res.metrics, "sensors_cut")

    def passes(row) -> bool:
        return bool(row is not None and experiments.passes(pd.DataFrame([row])).iloc[0])

    out: dict[str, Any] = {
        "learning_status": str(res.status.get("learning", "missing")),
        "test_status": str(res.status.get("free_run", "not run")),
        "success": passes(free),
    }
    for k in FREE_RUN_KEYS:
        out[k] = float(free[k]) if free is not None and k in free else nan
    test = res.tests.get("free_run")
    out["readout_max_abs_deg"] = (
        float(test[[f"readout_{leg}" for leg in _LEGS]].abs().to_numpy().max())
        if test is not None and len(test) else nan)
    out["open_loop_distance_m"] = (float(res.metrics["open_loop_distance_m"].iloc[0])
                                   if len(res.metrics) else nan)
    out["sensors_cut_success"] = passes(cut)
    for k in CUT_KEYS:
        out[f"sensors_cut_{k}"] = float(cut[k]) if cut is not None and k in cut else nan
    t = res.timing
    learn = float(t.get("learning_wall_s", nan))
    out.update(
        n_neurons=point.n_neurons, n_readout_inputs=point.n_populations,
        learning_wall_s=learn,
        learning_network_s=float(t.get("learning_network_s", nan)),
        learning_physics_s=float(t.get("learning_physics_s", nan)),
        learning_rls_s=float(t.get("learning_learning_s", nan)),
        learning_other_s=float(t.get("learning_other_s", nan)),
        learning_steps=int(t.get("learning_steps", 0)),
        rest_s=wall - learn if math.isfinite(learn) else nan,
        point_wall_s=wall,
        point_cpu_s=cpu,
    )
    return {k: out[k] for k in METRIC_KEYS}


def point_inputs(point: AblationPoint) -> dict[str, str]:
    """The data file a point reads beyond its config, fingerprinted: its gait
    (:func:`tigrillo_lib.experiments.gait_fingerprint`). For ``Sweep(..., inputs=point_inputs)``,
    so a rewritten gait file reruns the points that learn it."""
    return {f"gait {point.gait}": experiments.gait_fingerprint(point.gait)}


__all__ = ["AblationPoint", "run_point", "point_inputs", "INTER_DELAYS", "METRIC_KEYS",
           "POINT_FIELDS", "base_presets"]
