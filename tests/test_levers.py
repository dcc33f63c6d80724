"""One change to a learning experiment (levers): each key changes its one setting, gives the
experiment the notebooks would build with it, and bad levers name what is allowed."""

from __future__ import annotations

import dataclasses

import pytest
from shared_gaits import TEST_WALK

from tigrillo_lib import closed_learning
from tigrillo_lib.studies import levers

PARAMS = TEST_WALK
TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)
KW = {"closed_learn_s": 4.0, "n_populations": 18, "open_loop_s": 2.0, "ramp_s": 2.0,
      "test_s": 14.0, "target_lowpass_hz": 2.0}


def build(condition="tuned+lp3+s2"):
    return closed_learning.experiment("testgait", condition, **KW)


def changed(a, b, prefix=""):
    """The dotted names of the fields where the dataclasses ``a`` and ``b`` differ."""
    out = []
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if dataclasses.is_dataclass(x) and dataclasses.is_dataclass(y):
            out += changed(x, y, f"{prefix}{f.name}.")
        elif x != y:
            out.append(prefix + f.name)
    return out


@pytest.mark.parametrize(("lever", "field", "value"), [
    ("dc:1.25", "loop.reservoir.sensor_dc_pA_per_unit", 1.25),
    ("teacher:8", "loop.teacher_noise_var_deg2", None),
    ("alpha:5", "loop.rls.alpha", None),
])
def test_a_numeric_lever_changes_its_one_setting(gait_dir, lever, field, value):
    base = build()
    exp = levers.with_lever(base, lever)
    assert changed(base, exp) == [field]
    got = exp
    for part in field.split("."):
        got = getattr(got, part)
    if value is None:  # set to the lever's number
        assert got == float(lever.split(":")[1])
    else:  # the preset's value times the lever's factor
        assert got == pytest.approx(base.loop.reservoir.sensor_dc_pA_per_unit * value)
    assert type(exp) is type(base) and exp.closed_learn_s == base.closed_learn_s


def test_a_condition_lever_is_the_experiment_built_on_that_condition(gait_dir):
    exp = levers.with_lever(build(), "cond:tuned+lp2.5+s1.5")
    assert dataclasses.asdict(exp) == dataclasses.asdict(build("tuned+lp2.5+s1.5"))
    assert exp.loop.monitor_filter_hz == 2.5 and exp.loop.sensors.cutoff_hz == 1.5


@pytest.mark.parametrize(("lever", "message"), [
    ("gain:2", "with key in"), ("dc", "with key in"), ("dc:", "with key in"),
    ("dc:much", "a number after 'dc:'"), ("dc:0", "lever 'dc' = 0.0; allowed: a finite number > 0"),
    ("alpha:-1", "lever 'alpha' = -1.0"), ("teacher:-2", ">= 0"), ("dc:nan", "finite"),
    ("cond:nonsense", "nonsense"),
])
def test_a_bad_lever_is_refused_by_name(gait_dir, lever, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        levers.with_lever(build(), lever)


def test_teacher_noise_may_be_switched_off(gait_dir):
    assert levers.with_lever(build(), "teacher:0").loop.teacher_noise_var_deg2 == 0.0
