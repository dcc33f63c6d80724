"""Clips (tigrillo_lib.video): a gait open loop and a controller replayed, their frames, the
command line and its errors; rendering a replay leaves its physics as it was."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest

from tigrillo_lib import cpg, experiments, gaits, loop, video
from tigrillo_lib.infra import paths
from tigrillo_lib.snn.reservoir import ReservoirConfig

SMALL = loop.LoopConfig(reservoir=ReservoirConfig(n_populations=18, neurons_per_population=10,
                                                  neurons_per_input=8))
TEST_GAITS = {"testgait": cpg.CPGParams(
    amplitude_front_deg=40.0, amplitude_hind_deg=40.0, duty_front=0.7, duty_hind=0.6,
    offset_front_deg=10.0, offset_hind_deg=0.0, po_fr_deg=175.0, po_hl_deg=265.0,
    po_hr_deg=95.0)}
WALKING = paths.ROOT / "data" / "gaits" / "walking.json"
TINY = {"fps": 10, "width": 64, "height": 48}


@pytest.fixture(scope="module")
def controller(gait_dir, tmp_path_factory):
    """A saved controller as save_controller writes it, its readout untrained (zero: the
    hips hold 0, and the body stands); what matters here is the replay, not the gait."""
    exp = experiments.GaitExperiment(gait="testgait", loop=SMALL, disturbances=(),
                                     sensors_cut_test=False)
    empty = pd.DataFrame()
    result = experiments.GaitResult(
        experiment=exp, seeds=[0], learning=empty, test=empty, tests={}, open_loop=empty,
        metrics=empty, weights=np.zeros((1, SMALL.reservoir.n_populations, 4)),
        status={"learning": "ok"}, gait_json=gaits.load_gait(gait_dir / "testgait.json").to_json())
    npz, _ = experiments.save_controller(tmp_path_factory.mktemp("ctrl") / "ctrl", result)
    return npz


@pytest.mark.parametrize("ext", [".gif", ".mp4"])
def test_a_1_s_gait_clip_has_its_frames_at_its_size(tmp_path, ext):
    out = video.gait_clip(WALKING, tmp_path / f"walk{ext}", seconds=1.0, **TINY)
    frames = iio.imread(out)
    assert frames.shape == (10, 48, 64, 3)
    assert frames.std(axis=0).mean() > 1.0  # the robot moves
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary file left


def test_frames_are_rendered_at_the_ends_of_their_loop_steps():
    np.testing.assert_array_equal(video.Clip(seconds=1.0, fps=10).frame_steps(),
                                  np.arange(5, 51, 5))
    assert video.Clip(seconds=6.0, fps=12).frame_steps().size == 72
    assert video.Clip(seconds=1.0, fps=15).frame_steps()[-1] == 50


def test_rendering_a_replay_leaves_its_trace_as_it_was(controller, tmp_path):
    dist = [loop.Push(start_s=0.2, duration_s=0.2), loop.Flip(start_s=0.5, duration_s=0.3)]
    out, trace = video.controller_clip(controller, tmp_path / "replay.gif", 1.0, dist,
                                       warmup_s=0.4, **TINY)
    plain = experiments.run_controller(controller, 1.0, disturbances=dist, warmup_s=0.4)
    assert trace.status == "ok" and len(trace.frame) == 50
    assert (trace.frame["disturbance"] == "flip").sum() == 15  # the disturbances acted
    assert trace.frame.equals(plain.frame)
    frames = iio.imread(out)
    assert frames.shape == (10, 48, 64, 3)


def test_on_step_sees_every_completed_step_with_its_label(controller):
    seen = []
    dist = [loop.Flip(start_s=0.5, duration_s=0.3)]
    trace = experiments.run_controller(controller, 1.0, disturbances=dist, warmup_s=0.4,
                                       on_step=lambda cl, n, label: seen.append((n, label)))
    assert [n for n, _ in seen] == list(range(1, 71))  # 20 warm-up steps, then 50
    assert [lab for _, lab in seen[20:]] == trace.frame["disturbance"].tolist()
    with pytest.raises(ValueError, match="on_step"):
        experiments.run_controller(controller, 1.0, warmup_s=0.4, on_step=3)


def test_cli_help_documents_the_options(capsys):
    with pytest.raises(SystemExit) as e:
        video.main(["--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    for option in ("--gait", "--controller", "--seconds", "--fps", "--width", "--height",
                   "--camera", "--push", "--flip", "--disturbance", "--output", *video.CAMERAS):
        assert option in text


@pytest.mark.parametrize("argv, message", [
    (["--gait", "walking", "-o", "x.gif", "--seconds", "-1"], "seconds = -1.0; allowed"),
    (["--gait", "walking", "-o", "x.gif", "--camera", "top"], "camera = 'top'; allowed: ["),
    (["--gait", "nosuch", "-o", "x.gif"], "gait = 'nosuch'; allowed: ["),
    (["--gait", "walking", "-o", "x.avi"], "extension '.avi'; allowed: ['.gif', '.mp4']"),
    (["--gait", "walking", "-o", "x.gif", "--fps", "60"], "fps = 60.0; allowed: a number in (0, 50]"),
    (["--gait", "walking", "-o", "x.gif", "--push", "1"], "--push given with --gait"),
    (["--gait", "walking", "-o", "x.gif", "--warmup", "1", "--seed", "3"],
     "--seed, --warmup given with --gait"),
    (["--gait", "walking"], "-o/--output is missing"),
    (["--controller", "c.npz", "-o", "x.gif", "--disturbance", '{"kind": "kick"}'],
     "disturbance kind = 'kick'; allowed: ["),
])
def test_cli_bad_input_names_the_field_its_value_and_what_is_allowed(argv, message, capsys,
                                                                      tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as e:
        video.main(argv)
    assert e.value.code == 2
    assert message in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing written


def test_odd_sizes_are_refused_for_mp4_only(tmp_path):
    with pytest.raises(ValueError, match=r"width = 63; allowed for \.mp4: an even"):
        video.check_output(tmp_path / "x.mp4", video.Clip(width=63))
    video.check_output(tmp_path / "x.gif", video.Clip(width=63))
