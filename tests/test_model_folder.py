"""The model folder ``tigrillo_lib/body/ugent_tigrillo`` (issue #46): the physics is the single
file's to the bit, the files load in MuJoCo alone, the scene is stable (as the MuJoCo
Menagerie checks its models), and the package ships the folder.

``tests/data/body_model_reference.json`` holds the model as it was before the folder (one
file, ``tigrillo_lib/body/tigrillo.xml``): regenerate it only for a deliberate physics
change, with ``python tests/test_model_folder.py --regenerate`` (and say so in the folder's
CHANGELOG.md).
"""

from __future__ import annotations

import fnmatch
import hashlib
import json
import math
import sys
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from tigrillo_lib.body import tigrillo as T

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = Path(__file__).with_name("data") / "body_model_reference.json"


def model_digests(m: mujoco.MjModel) -> dict[str, str]:
    """sha256[:16] of every array of ``m`` and of every number or array of its opt, vis, stat."""
    out = {}
    for name in sorted(dir(m)):
        v = None if name.startswith("_") else getattr(m, name, None)
        if isinstance(v, np.ndarray):
            out[name] = hashlib.sha256(np.ascontiguousarray(v).tobytes()).hexdigest()[:16]
    for part in ("opt", "vis", "stat"):
        obj = getattr(m, part)
        for f in sorted(dir(obj)):
            v = None if f.startswith("_") else getattr(obj, f, None)
            if isinstance(v, int | float | np.ndarray):
                arr = np.asarray(v, dtype=float if isinstance(v, int | float) else None)
                out[f"{part}.{f}"] = hashlib.sha256(
                    np.ascontiguousarray(arr).tobytes()).hexdigest()[:16]
    return out


def rollout_qpos(m: mujoco.MjModel) -> np.ndarray:
    """qpos after each of 100 loop steps (2 s) from ``home``, the hips on a 1.5 Hz trot sine."""
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(T.HOME_KEY).id)
    qs = []
    phase = np.array([0, np.pi, np.pi, 0])
    for k in range(100):
        t = k * 0.02
        d.ctrl[:] = np.radians(25 * np.sin(2 * np.pi * 1.5 * t + phase))
        mujoco.mj_step(m, d, nstep=20)
        qs.append(d.qpos.copy())
    return np.array(qs)


def _sha16(a: np.ndarray) -> str:
    return hashlib.sha256(a.tobytes()).hexdigest()[:16]


@pytest.fixture(scope="module")
def reference():
    return json.loads(REFERENCE.read_text())


def test_default_model_equals_the_single_file_model_array_by_array(reference):
    ref = reference["default_model"]
    now = model_digests(T.model_from_variant())
    compared = [k for k in ref if k in now]
    assert len(compared) >= 0.95 * len(ref), "most mjModel fields are gone: another MuJoCo?"
    differ = [k for k in compared if now[k] != ref[k]]
    assert not differ, f"mjModel fields changed against {REFERENCE.name}: {differ}"


@pytest.mark.parametrize("variant", sorted(T.VARIANTS))
def test_rollout_of_each_named_variant_is_bit_identical(reference, variant):
    q = rollout_qpos(T.model_from_variant(T.VARIANTS[variant]))
    ref = reference["rollouts"][variant]
    assert q[-1].tolist() == ref["final_qpos"]
    assert _sha16(q) == ref["sha256_16"]


def test_scene_file_loaded_by_mujoco_is_the_library_model():
    by_file = mujoco.MjModel.from_xml_path(str(T.SCENE_XML))
    assert model_digests(by_file) == model_digests(T.model_from_variant())


def test_robot_file_loads_alone_without_the_scene():
    robot = mujoco.MjModel.from_xml_path(str(T.ROBOT_XML))
    names = {robot.geom(i).name for i in range(robot.ngeom)}
    assert "floor" not in names and {*T.FEET} <= names
    cams = {robot.camera(i).name for i in range(robot.ncam)}
    assert cams == set(T.CAMERAS) - {"overview"}  # overview is the scene's
    assert robot.nu == 4 and robot.nkey == 1 and robot.nbody == 10
    np.testing.assert_allclose(robot.body_mass.sum(), T.model_from_variant().body_mass.sum())


def test_scene_from_home_stays_finite_and_upright_for_10_s():
    """The Menagerie's check: the scene simulated from its keyframe for 10 s (hips held at the
    keyframe's targets) stays finite, without MuJoCo warnings, standing upright."""
    m = mujoco.MjModel.from_xml_path(str(T.SCENE_XML))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key(T.HOME_KEY).id)
    torso = m.body(T.TORSO).id
    for _ in range(100):  # 100 x 0.1 s
        mujoco.mj_step(m, d, nstep=100)
        assert np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()
        assert d.xmat[torso, 8] > math.cos(math.radians(T.UPRIGHT_DEG)), d.time
        assert d.xpos[torso, 2] > 0.08, d.time
    assert d.time == pytest.approx(10.0)
    assert all(w.number == 0 for w in d.warning), [w.number for w in d.warning]
    assert np.abs(d.qvel).max() < 1e-2  # it has come to rest


def test_package_data_ships_every_file_of_the_model_folder():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = cfg["tool"]["setuptools"]["package-data"]["tigrillo_lib"]
    pkg = ROOT / "tigrillo_lib"
    files = sorted(p.relative_to(pkg).as_posix() for p in T.MODEL_DIR.iterdir() if p.is_file())
    assert {"body/ugent_tigrillo/" + f for f in ("tigrillo.xml", "scene.xml", "README.md",
                                                 "CHANGELOG.md", "LICENSE", "tigrillo.png")
            } <= set(files)
    # setuptools' globs: '**' spans folders, '*' does not
    unshipped = [f for f in files if not any(
        fnmatch.fnmatch(f, pat.replace("**/", "*")) for pat in patterns)]
    assert not unshipped, f"not in pyproject's package-data: {unshipped}"
    png = (T.MODEL_DIR / "tigrillo.png").stat().st_size
    assert png < 200_000, f"the model card's picture is {png} bytes; keep it small"


def _regenerate() -> None:
    """Write the reference from the model as it is now (a deliberate physics change only)."""
    ref = json.loads(REFERENCE.read_text())
    ref["mujoco"] = mujoco.__version__
    ref["default_model"] = model_digests(T.model_from_variant())
    for name, variant in T.VARIANTS.items():
        q = rollout_qpos(T.model_from_variant(variant))
        ref["rollouts"][name] = {"sha256_16": _sha16(q), "final_qpos": q[-1].tolist()}
    REFERENCE.write_text(json.dumps(ref, indent=1, sort_keys=True))


if __name__ == "__main__" and sys.argv[1:] == ["--regenerate"]:
    _regenerate()
