"""Fixtures shared by the test modules."""

from __future__ import annotations

import pytest

from tigrillo_lib import gaits
from tigrillo_lib.infra import paths


@pytest.fixture(scope="module")
def gait_dir(request, tmp_path_factory):
    """A temporary gaits folder holding the requesting module's ``TEST_GAITS`` (a dict
    ``{name: CPGParams}``, one gait file each), set as ``paths.GAITS`` while the module's
    tests run, so that experiments find the gaits by name."""
    specs = getattr(request.module, "TEST_GAITS", None)
    if not specs:
        raise ValueError(f"{request.module.__name__} uses the gait_dir fixture without "
                         "TEST_GAITS = {name: CPGParams}")
    d = tmp_path_factory.mktemp("gaits")
    for name, params in specs.items():
        gaits.save_gait(d / f"{name}.json",
                        gaits.Gait(name=name, params=params, fitness_m=1.0, seed=1))
    old = paths.GAITS
    paths.GAITS = d
    yield d
    paths.GAITS = old
