"""The model card (``tigrillo_lib/body/ugent_tigrillo/README.md``) says what the MJCF is: its
tables (bodies, joints, actuators, sensors, physics) are read and checked against the
compiled scene, so a number changed in one and not the other fails here."""

from __future__ import annotations

import re

import mujoco
import numpy as np
import pytest

from tigrillo_lib.body import tigrillo as T

CARD = T.MODEL_DIR / "README.md"
COLUMNS = {
    "bodies": ["body", "mass_kg", "inertia_kg_m2", "source"],
    "joints": ["joint", "type", "range_rad", "stiffness_Nm_per_rad", "damping_Nms_per_rad",
               "source"],
    "actuators": ["actuator", "joint", "kp_Nm_per_rad", "force_range_Nm", "ctrl_range_rad",
                  "damping_Nms_per_rad", "source"],
    "sensors": ["sensor", "type", "object", "dim", "source"],
    "physics": ["quantity", "value", "source"],
}


def card_tables(text: str) -> dict[str, list[dict[str, str]]]:
    """Every table after a ``<!-- table: NAME -->`` line: its rows as ``{column: cell}``."""
    tables = {}
    for m in re.finditer(r"<!-- table: (\w+) -->\n((?:\|.*\|\n)+)", text):
        lines = [ln.strip().strip("|").split("|") for ln in m.group(2).splitlines()]
        header = [c.strip() for c in lines[0]]
        rows = [dict(zip(header, (c.strip() for c in ln), strict=True)) for ln in lines[2:]]
        tables[m.group(1)] = [header, rows]
    return tables


def nums(cell: str) -> np.ndarray:
    return np.array([float(x) for x in cell.split()])


@pytest.fixture(scope="module")
def tables():
    return card_tables(CARD.read_text())


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_path(str(T.SCENE_XML))


def _close(card_value: str, model_value, what: str) -> None:
    """The card's number(s) equal the model's to the digits the card shows."""
    got = nums(card_value)
    want = np.atleast_1d(np.asarray(model_value, dtype=float))
    assert got.shape == want.shape, f"{what}: card {card_value!r}, model {want}"
    np.testing.assert_allclose(got, want, rtol=5e-4, atol=1e-6, err_msg=what)


def test_the_card_has_every_table_with_fixed_columns(tables):
    assert sorted(tables) == sorted(COLUMNS)
    for name, (header, rows) in tables.items():
        assert header == COLUMNS[name], name
        assert rows and all(r["source"] for r in rows), f"{name}: a row without its source"


def test_bodies_masses_and_inertias(tables, model):
    rows = tables["bodies"][1]
    assert [r["body"] for r in rows] == [model.body(i).name for i in range(1, model.nbody)]
    for r in rows:
        b = model.body(r["body"])
        _close(r["mass_kg"], b.mass, f"{r['body']} mass")
        _close(r["inertia_kg_m2"], b.inertia, f"{r['body']} inertia")


def test_joints_ranges_springs_and_dampers(tables, model):
    rows = tables["joints"][1]
    assert [r["joint"] for r in rows] == [model.joint(i).name for i in range(model.njnt)]
    kinds = {mujoco.mjtJoint.mjJNT_FREE: "free", mujoco.mjtJoint.mjJNT_HINGE: "hinge"}
    for r in rows:
        j = model.joint(r["joint"])
        assert kinds[mujoco.mjtJoint(j.type[0])] == r["type"], r["joint"]
        if r["range_rad"] == "-":
            assert not j.limited[0], r["joint"]
        else:
            assert j.limited[0], r["joint"]
            _close(r["range_rad"], j.range, f"{r['joint']} range")
        _close(r["stiffness_Nm_per_rad"], j.stiffness, f"{r['joint']} stiffness")
        _close(r["damping_Nms_per_rad"], model.dof_damping[j.dofadr[0]], f"{r['joint']} damping")


def test_actuators_gains_and_ranges(tables, model):
    rows = tables["actuators"][1]
    assert [r["actuator"] for r in rows] == [model.actuator(i).name for i in range(model.nu)]
    for r in rows:
        a = model.actuator(r["actuator"])
        assert model.joint(int(a.trnid[0])).name == r["joint"]
        kp = a.gainprm[0]
        assert a.biasprm[1] == -kp  # a position servo: force = kp (ctrl - q) - kv qdot
        _close(r["kp_Nm_per_rad"], kp, f"{r['actuator']} kp")
        _close(r["force_range_Nm"], a.forcerange, f"{r['actuator']} force range")
        _close(r["ctrl_range_rad"], a.ctrlrange, f"{r['actuator']} ctrl range")
        _close(r["damping_Nms_per_rad"], -a.biasprm[2], f"{r['actuator']} damping")


def test_sensor_list(tables, model):
    rows = tables["sensors"][1]
    assert [r["sensor"] for r in rows] == [model.sensor(i).name for i in range(model.nsensor)]
    for r in rows:
        s = model.sensor(r["sensor"])
        kind = mujoco.mjtSensor(s.type[0]).name.removeprefix("mjSENS_").lower()
        assert kind == r["type"], r["sensor"]
        if r["type"] == "touch":  # a touch sensor is on a site: the card names its foot
            assert model.site(int(s.objid[0])).name == r["object"]
        else:
            obj = mujoco.mjtObj(s.objtype[0])
            assert mujoco.mj_id2name(model, obj, int(s.objid[0])) == r["object"], r["sensor"]
        assert int(r["dim"]) == s.dim[0], r["sensor"]


def test_physics_and_contacts(tables, model):
    v = {r["quantity"]: r["value"] for r in tables["physics"][1]}
    _close(v["timestep_s"], model.opt.timestep, "timestep")
    _close(v["gravity_m_per_s2"], model.opt.gravity, "gravity")
    assert mujoco.mjtIntegrator(model.opt.integrator).name == "mjINT_" + v["integrator"].upper()
    feet = [model.geom(f) for f in T.FEET]
    for f in feet:
        _close(v["foot_friction"], f.friction, f"{f.name} friction")
        assert f.priority[0] == 1
    _close(v["floor_friction"], model.geom("floor").friction, "floor friction")
    robot = [i for i in range(model.ngeom) if model.geom_bodyid[i] != 0]
    cc = {(int(model.geom_contype[i]), int(model.geom_conaffinity[i])) for i in robot}
    assert cc == {tuple(int(x) for x in v["robot_contype_conaffinity"].split())}
