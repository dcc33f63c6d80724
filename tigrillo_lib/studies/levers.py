"""One change to a learning experiment, written as ``"<key>:<value>"`` (study 11's sensor DC,
``studies/11_knee_bound``, section 7; study 12).

``with_lever(exp, "dc:1.2")`` is ``exp`` with its sensor DC per unit 1.2 times as strong;
the keys (:data:`KEYS`):

- ``cond``: the loop of another condition (:func:`tigrillo_lib.experiments.condition_loop`,
  say ``tuned+lp2.5+s2``: other low-pass cut-offs), built for ``exp``'s gait, band-limited
  target and number of populations;
- ``teacher``: the teacher's noise variance (deg²);
- ``dc``: the sensor DC per unit (pA), times this factor (> 0);
- ``alpha``: RLS's regulariser, P(0) = I / alpha (> 0).

The result is the experiment a notebook would build with that setting, so its learning runs
share their cache entries with any other route to the same experiment.
"""

from __future__ import annotations

import dataclasses
from typing import TypeVar

from tigrillo_lib import experiments
from tigrillo_lib.infra import checks
from tigrillo_lib.infra.cache import family

#: This module's result family (:func:`tigrillo_lib.infra.cache.family`): bump the number
#: in the commit that changes what the module computes.
VERSION = family("levers", 1, experiments.VERSION)

#: The settings a lever changes.
KEYS = ("cond", "teacher", "dc", "alpha")

E = TypeVar("E", bound=experiments.GaitExperiment)


def parse(lever: str) -> tuple[str, str | float]:
    """``(key, value)`` of ``"<key>:<value>"``: the value a string for ``cond``, a number
    otherwise (``teacher`` >= 0, ``dc`` and ``alpha`` > 0). A ValueError names the lever and
    what is allowed."""
    key, _, value = str(lever).partition(":")
    if key not in KEYS or not value:
        raise ValueError(f"lever = {lever!r}; allowed: '<key>:<value>' with key in {KEYS}")
    if key == "cond":
        experiments.parse_condition(value)  # an unknown condition names itself
        return key, value
    try:
        v = float(value)
    except ValueError:
        raise ValueError(f"lever = {lever!r}; allowed: a number after '{key}:'") from None
    return key, checks.number(f"lever {key!r}", v, 0.0, strict=key != "teacher")


def with_lever(exp: E, lever: str) -> E:
    """``exp`` with the one change ``lever`` (:func:`parse`)."""
    key, value = parse(lever)
    loop = exp.loop
    if key == "cond":
        loop = experiments.condition_loop(
            value, gait=exp.gait, target_lowpass_hz=exp.target_lowpass_hz,
            n_populations=loop.reservoir.n_populations)
    elif key == "teacher":
        loop = dataclasses.replace(loop, teacher_noise_var_deg2=value)
    elif key == "dc":
        return experiments.with_sensor_dc(exp, value)
    else:
        loop = dataclasses.replace(loop, rls=dataclasses.replace(loop.rls, alpha=value))
    return dataclasses.replace(exp, loop=loop)
