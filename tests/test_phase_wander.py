"""phase_wander: a trace's phases cycle by cycle, the loop's lags, the wander of a phase
path, and the cached long replays of a small learned controller."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from test_closed_learning import PARAMS, SMALL

from tigrillo_lib import experiments
from tigrillo_lib.infra import paths
from tigrillo_lib.studies import phase_wander

TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)
FS = experiments.FS_HZ
LEG_SHIFT = np.radians([0.0, 180.0, 90.0, 270.0])


def legs(t, f, ahead_deg, amp=1.0):
    """Four legs of a sine at ``f`` with the gait's leg offsets, ``ahead_deg`` ahead."""
    return amp * np.sin(2 * np.pi * f * t[:, None] + LEG_SHIFT + np.radians(ahead_deg))


def frame(f=1.25, seconds=20.0, readout=20.0, knee=-80.0, sensor=-120.0, vx=None):
    t = np.arange(int(seconds * FS)) / FS
    cols = {}
    for name, ahead in (("target", 0.0), ("readout", readout), ("knee", knee),
                        ("sensor", sensor)):
        a = legs(t, f, ahead, amp=3.0 if name == "knee" else 1.0)
        cols.update({f"{name}_{leg}": a[:, j] for j, leg in enumerate(experiments.LEG_COLS)})
    cols["torso_vx_mps"] = np.full(len(t), 0.3) if vx is None else vx
    cols["torso_upright"] = np.linspace(1.0, 0.9, len(t))
    return pd.DataFrame(cols)


def test_cycle_phases_reads_each_signals_phase():
    c = phase_wander.cycle_phases(frame(), freq_hz=1.25, skip_s=2.0)
    assert list(c.columns) == list(phase_wander.CYCLE_COLUMNS)
    assert len(c) == 22  # 18 s at 1.25 Hz: 22 whole cycles
    np.testing.assert_allclose(c["readout_deg"], 20.0, atol=1e-6)
    np.testing.assert_allclose(c["knee_deg"], -80.0, atol=1e-6)
    np.testing.assert_allclose(c["sensor_deg"], -120.0, atol=1e-6)
    np.testing.assert_allclose(c["time_s"], 2.0 + np.arange(22) / 1.25)
    assert c["upright_min"].is_monotonic_decreasing and c["vx_mps"].eq(0.3).all()
    # the frequency found from the target when not given
    d = phase_wander.cycle_phases(frame(), skip_s=2.0)
    assert d["freq_hz"].iloc[0] == pytest.approx(1.25, rel=1e-3)


def test_loop_lags_of_steady_phases():
    lags = phase_wander.loop_lags(phase_wander.cycle_phases(frame(), freq_hz=1.25))
    assert lags["body_lag_deg"] == pytest.approx(100.0, abs=1e-6)   # readout -> knees
    assert lags["outer_lag_deg"] == pytest.approx(140.0, abs=1e-6)  # readout -> sensors
    assert lags["network_lag_deg"] == pytest.approx(220.0, abs=1e-6)  # -140 mod 360
    for k in ("step_sd_deg", "body_lag_sd_deg", "outer_lag_sd_deg", "network_lag_sd_deg"):
        assert lags[k] == pytest.approx(0.0, abs=1e-6)
    assert np.isnan(lags["step_speed_corr"])  # nothing varies


def test_loop_lags_steps_and_speed():
    """A readout whose phase steps follow the speed of the cycle before."""
    c = pd.DataFrame({"readout_deg": [0.0, 4.0, 2.0, 8.0, 8.0], "knee_deg": [-100.0] * 5,
                      "sensor_deg": [-140.0] * 5, "vx_mps": [0.4, 0.2, 0.6, 0.3, 0.5]})
    lags = phase_wander.loop_lags(c)
    steps = np.array([4.0, -2.0, 6.0, 0.0])
    assert lags["step_sd_deg"] == pytest.approx(np.std(steps))
    assert lags["body_lag_sd_deg"] == pytest.approx(np.std([100, 104, 102, 108, 108]))
    assert lags["step_speed_corr"] == pytest.approx(np.corrcoef(steps, [0.4, 0.2, 0.6, 0.3])[0, 1])
    assert lags["speed_sd_mps"] == pytest.approx(np.std([0.4, 0.2, 0.6, 0.3]))
    with pytest.raises(ValueError, match="cycles lacks columns"):
        phase_wander.loop_lags(c.iloc[:2])


def test_wander_of_steady_and_alternating_paths():
    assert phase_wander.wander_deg(3.0 * np.arange(50), 10) == pytest.approx(30.0)
    alternating = np.tile([0.0, 5.0], 20)
    assert phase_wander.wander_deg(alternating, 2) == pytest.approx(0.0)
    assert phase_wander.wander_deg(alternating, 1) == pytest.approx(5.0)


@pytest.mark.parametrize("path, cycles, match", [
    (np.arange(10.0), 0, "cycles = 0; allowed: an integer >= 1"),
    (np.arange(10.0), 2.5, "cycles = 2.5; allowed: an integer"),
    (np.arange(10.0), 10, "fewer than the path's 10 cycles"),
    ([0.0, np.nan, 1.0], 1, "a finite 1-D phase path"),
])
def test_wander_bad_input(path, cycles, match):
    with pytest.raises(ValueError, match=match):
        phase_wander.wander_deg(path, cycles)


def test_cycle_phases_bad_input():
    with pytest.raises(ValueError, match=r"frame lacks columns \['sensor_FL'"):
        phase_wander.cycle_phases(frame().drop(columns=["sensor_FL"]))
    with pytest.raises(ValueError, match="skip_s = -1.0; allowed"):
        phase_wander.cycle_phases(frame(), skip_s=-1.0)
    with pytest.raises(ValueError, match="freq_hz = 0; allowed: a finite number > 0"):
        phase_wander.cycle_phases(frame(), freq_hz=0)


@pytest.mark.parametrize("kw, match", [
    ({"duration_s": 2.0}, "duration_s = 2.0; allowed: a finite number >= 5"),
    ({"warmups_s": ()}, "warmups_s = \\(\\); allowed"),
    ({"warmups_s": (-1.0,)}, r"warmups_s\[\] = -1.0"),
    ({"skip_s": 7.0}, "skip_s = 7.0; allowed: at most duration_s - 4 s"),
])
def test_cached_cycles_bad_input(gait_dir, kw, match):
    args = {"duration_s": 10.0, **kw}
    with pytest.raises(ValueError, match=match):
        phase_wander.cached_cycles(_unfinished(), **args)


def _unfinished():
    exp = experiments.GaitExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0,
                                     test_s=10.0, disturbances=())
    empty = pd.DataFrame()
    return experiments.GaitResult(experiment=exp, seeds=[0], learning=empty, test=empty,
                                  tests={}, open_loop=empty, metrics=empty,
                                  weights=np.zeros((1, 18, 4)),
                                  status={"learning": "diverged at 1.0 s"})


def test_cached_cycles_refuses_an_unfinished_run(gait_dir):
    with pytest.raises(ValueError, match="result.status\\['learning'\\] = 'diverged at 1.0 s'"):
        phase_wander.cached_cycles(_unfinished(), 10.0)


def test_cached_cycles_of_a_learned_controller(gait_dir, tmp_path, monkeypatch):
    """Free runs from two warm-ups and the driven run, each phased; the second call is the
    cache's; the free run from the first warm-up is run_controller's, cycle for cycle."""
    monkeypatch.setattr(paths, "RESULTS", tmp_path)
    exp = experiments.GaitExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0,
                                     test_s=10.0, disturbances=(), sensors_cut_test=False)
    r = experiments.train_and_test(exp, [3], progress=False)
    c = phase_wander.cached_cycles(r, 8.0, (1.0, 1.5), driven=True)
    assert list(c.columns) == ["seed", "warmup_s", "run", *phase_wander.CYCLE_COLUMNS]
    runs = c.groupby(["warmup_s", "run"], dropna=False).size()
    whole = int(np.floor(6.0 * c["freq_hz"].iloc[0]))  # 8 s less the 2 s transient
    assert len(runs) == 3 and set(runs) == {whole} and set(c["run"]) == {"free", "driven"}
    assert c.loc[c.run == "driven", "warmup_s"].isna().all()
    assert (c["seed"] == 3).all()
    def not_again(*args):
        raise AssertionError("computed again: the entry was not stored")

    with pytest.MonkeyPatch.context() as m:
        m.setattr(phase_wander, "_cycles", not_again)
        again = phase_wander.cached_cycles(r, 8.0, (1.0, 1.5), driven=True)
    pd.testing.assert_frame_equal(c, again)
    npz, _ = experiments.save_controller(tmp_path / "ctl", r)
    direct = phase_wander.cycle_phases(
        experiments.run_controller(npz, 8.0, seed=3, warmup_s=1.0).learner(0),
        skip_s=experiments.TRANSIENT_S)
    first = c[(c.warmup_s == 1.0) & (c.run == "free")].reset_index(drop=True)
    pd.testing.assert_frame_equal(first[list(phase_wander.CYCLE_COLUMNS)], direct)
    s = phase_wander.summary(c, spans=(1, 3, 10))
    assert len(s) == 3 and s["wander_10_deg"].isna().all() and s["wander_3_deg"].notna().all()
