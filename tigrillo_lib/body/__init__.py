"""The Tigrillo body: our own MJCF, its dm_control ``Physics``, tasks, ``SUITE`` and ``load``.

The MJCF is the model folder ``ugent_tigrillo/`` (``MODEL_DIR``: robot, scene, model card).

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
    MODEL_DIR,
    PHYSICS_TIMESTEP_S,
    ROBOT_XML,
    SCENE_XML,
    SUITE,
    VARIANTS,
    BodyVariant,
    Physics,
    home_qpos,
    load,
    make_model,
    model_from_variant,
    physics_from_variant,
    scene_tree,
)

__all__ = [
    "CAMERAS", "CONTROL_TIMESTEP_S", "FEET", "HIP_ACTUATORS", "HIP_JOINTS", "HIP_RANGE_DEG",
    "HIP_RANGE_RAD", "HOME_KEY", "KNEE_JOINTS", "KNEE_LOWER_RAD", "KNEE_REST_DEG",
    "KNEE_UPPER_RAD", "LEGS", "MODEL_DIR", "PHYSICS_TIMESTEP_S", "ROBOT_XML", "SCENE_XML",
    "SUITE", "VARIANTS", "BodyVariant", "Physics", "home_qpos", "load", "make_model",
    "model_from_variant", "physics_from_variant", "scene_tree",
]
