"""tigrillo_lib: a spiking-population reservoir trained with FORCE controls a simulated Tigrillo.

Reproduction of Vandesompele, Urbain, wyffels, Dambre (2019), Cognitive Systems Research.
Modules, each one idea:

- ``body``: the Tigrillo MJCF, its dm_control ``Physics``, tasks and ``SUITE``.
- ``cpg``, ``gaits``: the coupled-oscillator CPG and the CMA-ES gait search.
- ``snn``: NEST's ``iaf_psc_exp`` in torch and the population reservoir.
- ``force``, ``loop``: RLS/FORCE with gradual mixing, and the 20 ms brain-body loop.
- ``metrics``, ``plots``: measurements and figures (no simulation inside).
- ``sensors``, ``counter_noise``: the sensor path and the loop's counter-based noise.
- ``experiments``, ``control``, ``ablations``: the protocol, presets and criteria, one function
  per paper result; speed control and gait transition; the ablation points.
- ``infra``: the cache (keyed on inputs and version constants), files, paths, checks, sweeps
  and the notebook runner. ``studies``: what serves only the studies; the core never imports it.
"""

import os

# MuJoCo renders offscreen on the CPU unless told otherwise; set before anything imports it
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
