"""The Tigrillo body: our own MJCF, its dm_control ``Physics``, tasks, ``SUITE`` and ``load``.

See :mod:`tigrillo_lib.body.tigrillo` for the conventions (leg order, angle signs, units).
"""

from .tigrillo import (
    CAMERAS,
    CONTROL_TIMESTEP_S,
    FEET,
    HIP_ACTUATORS,
    HIP_JOINTS,
    HIP_RANGE_DEG,
    HIP_RANGE_RAD,
    HOME_KEY,
    KNEE_JOINTS,
    KNEE_LOWER_RAD,
    KNEE_REST_DEG,
    KNEE_UPPER_RAD,
    LEGS,
    PHYSICS_TIMESTEP_S,
    SUITE,
    VARIANTS,
    BodyVariant,
    Physics,
    home_qpos,
    load,
    make_model,
    model_from_variant,
    physics_from_variant,
)

__all__ = [
    "CAMERAS", "CONTROL_TIMESTEP_S", "FEET", "HIP_ACTUATORS", "HIP_JOINTS", "HIP_RANGE_DEG",
    "HIP_RANGE_RAD", "HOME_KEY", "KNEE_JOINTS", "KNEE_LOWER_RAD", "KNEE_REST_DEG",
    "KNEE_UPPER_RAD", "LEGS", "PHYSICS_TIMESTEP_S", "SUITE", "VARIANTS", "BodyVariant",
    "Physics", "home_qpos", "load", "make_model", "model_from_variant", "physics_from_variant",
]
