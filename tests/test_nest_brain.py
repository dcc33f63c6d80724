"""NEST as the closed loop's brain (``snn.nest_brain``, ``run_controller(brain="nest")``):
``pytest -m nest``.

A controller trained here (tiny: 27 populations of 10, noise off, 4 s of learning) replayed
closed loop with the reservoir stepped in NEST gives the trace of the torch replay: the same
monitor readouts, sensor values and body, to rounding.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("nest")
pytest.importorskip("pyNN")

from shared_gaits import TEST_WALK  # noqa: E402

from tigrillo_lib import experiments, loop  # noqa: E402
from tigrillo_lib.snn import Reservoir  # noqa: E402
from tigrillo_lib.snn.nest_brain import NestBrain  # noqa: E402

pytestmark = pytest.mark.nest

SMALL = loop.LoopConfig(reservoir=experiments.reservoir_preset(
    "paper", n_populations=27, neurons_per_population=10, neurons_per_input=16, noise_sd_pA=0.0,
    sensor_dc_pA_per_unit=400.0))
PARAMS = TEST_WALK
TEST_GAITS = {"testgait": PARAMS}  # written by the gait_dir fixture (conftest)


@pytest.fixture(scope="module")
def controller(gait_dir, tmp_path_factory):
    exp = experiments.GaitExperiment(gait="testgait", loop=SMALL, open_loop_s=2.0, ramp_s=2.0,
                                     test_s=10.0, disturbances=(), sensors_cut_test=False)
    result = experiments.train_and_test(exp, [0], progress=False)
    path = tmp_path_factory.mktemp("ctrl") / "ctrl"
    experiments.save_controller(path, result)
    return path


def test_nest_brain_replays_as_the_torch_brain(controller):
    a = experiments.run_controller(controller, 1.6, warmup_s=0.4)
    b = experiments.run_controller(controller, 1.6, warmup_s=0.4, brain="nest")
    assert a.status == b.status == "ok" and len(a.frame) == len(b.frame) == 80
    legs = experiments.LEG_COLS
    ya = a.frame[[f"readout_{leg}" for leg in legs]].to_numpy()
    yb = b.frame[[f"readout_{leg}" for leg in legs]].to_numpy()
    assert np.abs(ya).max() > 5.0 and np.ptp(ya, axis=0).min() > 1.0  # the readout moves the hips
    dy = np.abs(ya - yb).max()
    for col in ("sensor", "command", "hip"):
        ca = a.frame[[c for c in a.frame.columns if c.startswith(col + "_")]].to_numpy()
        cb = b.frame[[c for c in b.frame.columns if c.startswith(col + "_")]].to_numpy()
        assert ca.shape[1] >= 4
        np.testing.assert_allclose(cb, ca, rtol=0, atol=1e-8)
    np.testing.assert_allclose(b.frame["torso_x_m"], a.frame["torso_x_m"], rtol=0, atol=1e-9)
    sim_s = 1.6  # the free run (the timing is its run's)
    print(f"NEST brain: max |readout difference| {dy:.3g} deg; network wall time per simulated "
          f"second: torch {a.timing.network_s / sim_s * 1e3:.1f} ms, "
          f"NEST {b.timing.network_s / sim_s * 1e3:.1f} ms")
    assert dy <= 1e-9 * max(1.0, np.abs(ya).max()), dy


def test_nest_brain_monitors_equal_the_kernel():
    """The brain's window against ``Reservoir.run``'s, with new sensor values every window."""
    net = Reservoir.build(SMALL.reservoir, 5)
    brain = NestBrain(Reservoir.build(SMALL.reservoir, 5))
    sa, sb = net.initial_state(), brain.initial_state()
    rng = np.random.default_rng(2)
    worst = 0.0
    for _ in range(40):
        sv = rng.uniform(0.0, 2.0, (1, 4))
        sa, xa = net.run(sa, sv, None, 20)
        sb, xb = brain.run(sb, sv, None, 20)
        worst = max(worst, float((xa - xb).abs().max()))
    assert sb.t_step == 800 and brain.steps == 800
    assert float(xa.std()) > 0.5  # the monitors are driven
    assert worst <= 1e-9, worst
    with pytest.raises(ValueError, match="state is at step 780, this NEST brain at step 800"):
        brain.run(sb._replace(t_step=780), sv, None, 20)
    with pytest.raises(ValueError, match=r"sensor_values must have shape \[batch=1, 4\]"):
        brain.run(sb, np.zeros((1, 3)), None, 20)
    brain.close()
    with pytest.raises(RuntimeError, match="not live"):
        brain.run(sb, sv, None, 20)


def test_bad_brains(controller):
    with pytest.raises(ValueError, match=r"brain = 'spinnaker'; allowed: 'torch', 'nest'"):
        experiments.run_controller(controller, 1.0, brain="spinnaker")
    with pytest.raises(ValueError, match=r"nest_threads = 0; allowed: an integer >= 1"):
        experiments.run_controller(controller, 1.0, brain="nest", nest_threads=0)
    with pytest.raises(ValueError, match=r"net.batch = 2; allowed: 1"):
        NestBrain(Reservoir.build(SMALL.reservoir, 0, batch=2))


def test_compare_brains_side_by_side(controller):
    df = experiments.compare_brains(controller, 7.0, warmup_s=0.4)
    assert df["brain"].tolist() == ["torch", "nest"] and (df["status"] == "ok").all()
    phases = [c for c in df.columns if c.startswith("phase_") and c.endswith("_deg")]
    assert len(phases) == 3 and df["freq_readout_hz"].notna().all()
    nest_row = df.iloc[1]
    print(df[["brain", "freq_readout_hz", *phases, "upright_min", "network_ms_per_sim_s",
              "replay_s_per_sim_s", "diff_freq_rel", "diff_phase_deg"]].to_string())
    # noise off: the same gait (the traces agree to rounding)
    assert nest_row["diff_freq_rel"] == 0.0 and nest_row["diff_phase_deg"] < 1e-6
    assert bool(nest_row["freq_ok"]) and bool(nest_row["phase_ok"])
    assert (df["network_ms_per_sim_s"] > 0).all()
    with pytest.raises(ValueError, match=r"duration_s = 3.0; allowed: >= 7 s"):
        experiments.compare_brains(controller, 3.0)


def test_nest_brain_noise_matches_ours_in_statistics():
    """With noise (``tuned``: 200 pA on every neuron), NEST's noise generator against our
    counter-based noise, 2 s with the sensors held: per population the monitors' mean V over
    the last 1.5 s agree closely across populations, and so do the network mean and the
    fluctuation over time (different realisations of one noise; NEST's seeded, so fixed)."""
    cfg = experiments.reservoir_preset("tuned", n_populations=27, neurons_per_population=10,
                                       neurons_per_input=16)
    net, brain = Reservoir.build(cfg, 1), NestBrain(Reservoir.build(cfg, 1))
    sa, sb = net.initial_state(), brain.initial_state()
    sv = np.array([[0.5, 1.0, 0.2, 0.8]])
    xa, xb = [], []
    for _ in range(100):
        sa, a = net.run(sa, sv, None, 20)
        sb, b = brain.run(sb, sv, None, 20)
        xa.append(a[0].numpy())
        xb.append(b[0].numpy())
    brain.close()
    xa, xb = np.array(xa)[25:], np.array(xb)[25:]
    assert not np.allclose(xa, xb)  # two realisations
    assert abs(xb.mean() - xa.mean()) < 0.05 * abs(xa.mean())
    assert 0.85 < xb.std(0).mean() / xa.std(0).mean() < 1.15
    assert np.corrcoef(xa.mean(0), xb.mean(0))[0, 1] > 0.95
