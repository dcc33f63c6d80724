"""tigrillo_lib: a spiking-population reservoir trained with FORCE controls a simulated Tigrillo.

Reproduction of Vandesompele, Urbain, wyffels, Dambre (2019), Cognitive Systems Research.
Modules, each one idea:

- ``body``: the Tigrillo MJCF, its dm_control ``Physics``, tasks and ``SUITE``.
- ``cpg``, ``gaits``: the coupled-oscillator CPG and the CMA-ES gait search.
- ``snn``: NEST's ``iaf_psc_exp`` in torch and the population reservoir.
- ``force``, ``loop``: RLS/FORCE with gradual mixing, and the 20 ms brain-body loop.
- ``metrics``, ``plots``: measurements and figures (no simulation inside).
- ``cache``, ``sweeps``, ``experiments``: cached results, sweeps, one function per result.
"""

__version__ = "0.1.0"
