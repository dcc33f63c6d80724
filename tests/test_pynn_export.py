"""The PyNN export of a controller (``snn.pynn_export``) on NEST 3.10: ``pytest -m nest``.

Noise off, small networks, random readout weights: the network built by PyNN from the
saved export file alone gives the same spike steps and V (1e-9 mV) as our kernel for 2
simulated seconds of sensor values changed every 20 ms, and its readout neurons' V is the
monitor readout ``w^T x``. Plus the file's round trip and the errors of bad input.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

pytest.importorskip("nest")
pytest.importorskip("pyNN")

from tigrillo_lib import experiments, force, loop  # noqa: E402
from tigrillo_lib.snn import Reservoir  # noqa: E402
from tigrillo_lib.snn import pynn_export as pe  # noqa: E402

pytestmark = pytest.mark.nest

SIM_MS = 2000.0
WINDOW = 20


def _controller(tmp_path, preset, seed=3, n_out=4, **overrides):
    """A controller file as ``experiments.save_controller`` writes it (the readout and its
    loop config), with random readout weights, noise off."""
    res = experiments.reservoir_preset(preset, n_populations=27, neurons_per_population=10,
                                       neurons_per_input=16, noise_sd_pA=0.0, **overrides)
    cfg = loop.LoopConfig(reservoir=res)
    w = torch.from_numpy(np.random.default_rng(seed).normal(0.0, 0.3, (1, 27, n_out)))
    force.save_readout(tmp_path / "ctrl", w, cfg.rls, [seed], extra={"loop_config": cfg.as_dict()})
    return cfg, w[0].numpy()


def _ours(net, values, steps, control=None):
    """Our kernel: one step of zero input, then each row of ``values`` (and ``control``) for
    20 steps (the last for what remains of ``steps``)."""
    st = net.initial_state()
    C = net.config.n_control
    st, _, r = net.run(st, np.zeros((1, 4)), np.zeros((1, C)) if C else None, 1, record="full")
    vs, ss = [r.v_mV], [r.spikes]
    for k, row in enumerate(values):
        st, _, r = net.run(st, row[None], None if control is None else control[k][None],
                           min(WINDOW, steps - 1 - WINDOW * k), record="full")
        vs.append(r.v_mV)
        ss.append(r.spikes)
    return torch.cat(vs, 1)[0].numpy(), torch.cat(ss, 1)[0].numpy()


@pytest.mark.parametrize("preset", ["paper", "code", "paper+control"])
def test_export_on_nest_equals_our_kernel(tmp_path, preset):
    control = preset.endswith("+control")
    cfg, w = _controller(tmp_path, preset.split("+")[0], **({"n_control": 2} if control else {}))
    ex = pe.export_controller(tmp_path / "ctrl")
    path = pe.save_exported(tmp_path / "export", ex)
    assert path.name == "export.npz"
    loaded = pe.load_exported(path)  # the builder sees only the file
    h = cfg.reservoir.h_ms
    n_steps = int(round(SIM_MS / h))
    n_win = -(-(n_steps - 1) // WINDOW)
    rng = np.random.default_rng(11)
    values = rng.uniform(4.0, 16.0, (n_win, 4))  # 160-640 pA, a new value every 20 ms
    ctrl = rng.uniform(0.0, 20.0, (n_win, 2)) if control else None
    pn = pe.build_pynn(loaded, input_steps=1 + WINDOW * np.arange(n_win), sensor_values=values,
                       control_values=ctrl, record_v=True)
    pn.sim.run(SIM_MS)
    got = pe.read_pynn(pn)

    net = Reservoir.build(cfg.reservoir, 3)
    v, spk = _ours(net, values, n_steps, ctrl)
    steps = v.shape[0]
    assert steps == n_steps == 2000 and got.v_mV.shape[0] == steps
    lay = net.layout
    tt, ii = np.nonzero(spk)
    mine = sorted(zip(ii.tolist(), np.round((tt + 1) * h, 6).tolist(), strict=True))
    sel = got.spike_times_ms <= steps * h + 1e-9
    theirs = sorted(zip(got.spike_senders[sel].tolist(),
                        np.round(got.spike_times_ms[sel], 6).tolist(), strict=True))
    res = ii < lay.n_reservoir
    assert res.sum() > 2000 and len(np.unique(ii[res] // cfg.reservoir.neurons_per_population)) >= 12
    assert (ii >= lay.sensor_start).sum() > 500  # the sensor populations follow the inputs
    if control:
        assert ((ii >= lay.control_start) & (ii < lay.noise_input_start)).sum() > 200
    assert mine == theirs
    dv = np.abs(v - got.v_mV[:steps, : lay.n])
    assert np.isfinite(dv).all()
    print(f"{preset}: {len(mine)} spikes equal, max |dV| = {dv.max():.3g} mV")
    assert dv.max() <= 1e-9, dv.max()
    # the readout neurons are the trained readout of the monitors, w^T x, at every step
    y = v[:, lay.monitor_start:] @ w
    assert np.abs(y).max() > 10.0
    np.testing.assert_allclose(got.v_mV[:steps, lay.n:], y, rtol=0, atol=1e-9 * np.abs(y).max())


def test_the_file_round_trip_and_what_it_holds(tmp_path):
    cfg, w = _controller(tmp_path, "code", n_out=3)
    ex = pe.export_controller(tmp_path / "ctrl")
    back = pe.load_exported(pe.save_exported(tmp_path / "e.npz", ex))
    assert back.header == json.loads(json.dumps(ex.header))
    for k in ("pre", "post", "weight_pA", "delay_ms", "kind", "noisy", "input_channel", "w_out"):
        np.testing.assert_array_equal(getattr(back, k), getattr(ex, k))
    for k in pe.PARAM_UNITS:
        np.testing.assert_array_equal(back.params[k], ex.params[k])
    # read without this package: numpy and json
    with np.load(tmp_path / "e.npz", allow_pickle=False) as z:
        header = json.loads(str(z["header_json"][()]))
        assert header["format_version"] == pe.FORMAT_VERSION and header["units"]["weight"] == "pA"
        assert z["pre"].shape == ex.pre.shape
    # every synapse of ours, then the readout: every excitatory neuron of population j onto
    # readout o with w[j, o] * monitor weight and the monitors' delay
    net = Reservoir.build(cfg.reservoir, 3)
    c = net.connectivity[0]
    m = c.pre.size
    np.testing.assert_array_equal(ex.pre[:m], c.pre)
    np.testing.assert_array_equal(ex.weight_pA[:m], c.weight_pA)
    np.testing.assert_array_equal(ex.delay_ms[:m], c.delay_steps * cfg.reservoir.h_ms)
    ro = ex.kind == pe.KINDS.index("readout")
    assert ro.sum() == ex.pre.size - m == 27 * 3 * cfg.reservoir.n_exc
    npp = cfg.reservoir.neurons_per_population
    assert (ex.pre[ro] % npp < cfg.reservoir.n_exc).all()
    o = ex.post[ro] - net.layout.n
    np.testing.assert_array_equal(ex.weight_pA[ro], w[ex.pre[ro] // npp, o] * cfg.reservoir.monitor_weight_pA)
    assert ex.group("readout") == slice(net.layout.n, net.layout.n + 3)
    # the monitors' and readout neurons' parameters; the readout starts at w^T V_init
    mon = ex.group("monitors")
    assert (ex.params["tau_m"][mon] == 80.0).all() and (ex.params["tau_m"][ex.group("readout")] == 80.0).all()
    np.testing.assert_allclose(ex.params["V_m"][ex.group("readout")], -65.0 * w.sum(0))
    # noise and inputs: the code's noisy neurons, the sensors' DC channels
    np.testing.assert_array_equal(np.flatnonzero(ex.noisy), net.noisy_index.numpy())
    assert [i["dc_pA_per_unit"] for i in ex.header["inputs"]] == [40.0] * 4
    s0 = ex.group("sensor_2")
    assert (ex.input_channel[s0] == 2).all() and (ex.input_channel[ex.group("noise_input_0")] == -1).all()


def test_bad_input(tmp_path):
    cfg, _ = _controller(tmp_path, "paper")
    # a readout saved without its loop config
    force.save_readout(tmp_path / "bare", torch.zeros(1, 27, 4), cfg.rls, [3])
    with pytest.raises(ValueError, match="no 'loop_config'"):
        pe.export_controller(tmp_path / "bare")
    with pytest.raises(ValueError, match=r"seed = 9; allowed: the seeds the readout was trained with \[3\]"):
        pe.export_controller(tmp_path / "ctrl", seed=9)
    net = Reservoir.build(cfg.reservoir, 3)
    with pytest.raises(ValueError, match=r"w_out has shape \(4, 27\); allowed: \[P=27, n_out\]"):
        pe.export_reservoir(net, np.zeros((4, 27)))
    ex = pe.export_reservoir(net, np.zeros((27, 4)))
    with pytest.raises(ValueError, match=r"weight_pA has shape"):
        pe.check_exported(ex._replace(weight_pA=ex.weight_pA[:-1]))
    with pytest.raises(ValueError, match=r"input_steps = \[0\]; allowed: increasing integers >= 1"):
        pe.build_pynn(ex, input_steps=[0], sensor_values=np.ones((1, 4)))
    with pytest.raises(ValueError, match=r"sensor_values has shape \(1, 3\)"):
        pe.build_pynn(ex, input_steps=[1], sensor_values=np.ones((1, 3)))
    p = pe.save_exported(tmp_path / "x", ex)
    with np.load(p) as z:
        d = dict(z)
    hdr = json.loads(str(d["header_json"][()]))
    np.savez(tmp_path / "v2.npz", **{**d, "header_json": np.array(json.dumps({**hdr, "format_version": 2}))})
    with pytest.raises(ValueError, match="format_version = 2; this code reads 1"):
        pe.load_exported(tmp_path / "v2.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ValueError, match="no header_json"):
        pe.load_exported(tmp_path / "other.npz")


def test_missing_pynn_names_the_extra(monkeypatch):
    import builtins

    real = builtins.__import__

    def no_pynn(name, *a, **k):
        if name.startswith("pyNN"):
            raise ImportError("No module named 'pyNN'")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", no_pynn)
    with pytest.raises(ImportError, match=r"PyNN is not installed .*pip install \.\[pynn\]"):
        pe.import_pynn_nest()


def test_the_standalone_builder_runs_without_this_package(tmp_path):
    """``pynn_standalone.py`` copied alone into a folder, run by an isolated interpreter
    (``-I``: no PYTHONPATH, no working directory on the path), builds the exported file in
    PyNN and gives our kernel's spikes; ``tigrillo_lib`` is never imported there."""
    import shutil
    import subprocess
    import sys

    from tigrillo_lib.snn import pynn_standalone

    cfg, _ = _controller(tmp_path, "paper")
    pe.save_exported(tmp_path / "export.npz", pe.export_controller(tmp_path / "ctrl"))
    lone = tmp_path / "lone"
    lone.mkdir()
    shutil.copy(pynn_standalone.__file__, lone / "pynn_standalone.py")
    sv = [12.0, 9.0, 15.0, 10.0]
    script = (
        "import sys; sys.path.insert(0, sys.argv[1])\n"
        "import numpy as np, pynn_standalone as ps\n"
        "ex = ps.load_exported(sys.argv[2])\n"
        f"pn = ps.build_pynn(ex, input_steps=[1], sensor_values=[{sv}])\n"
        "pn.sim.run(300.0)\n"
        "r = ps.read_pynn(pn)\n"
        "assert not [m for m in sys.modules if m.startswith('tigrillo_lib')]\n"
        "np.savez(sys.argv[3], s=r.spike_senders, t=r.spike_times_ms)\n")
    env = {k: v for k, v in __import__("os").environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-I", "-c", script, str(lone), str(tmp_path / "export.npz"),
                          str(tmp_path / "spikes.npz")], capture_output=True, text=True, env=env,
                         cwd=lone, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    got = np.load(tmp_path / "spikes.npz")
    net = Reservoir.build(cfg.reservoir, 3)
    st = net.initial_state()
    st, _, r1 = net.run(st, np.zeros((1, 4)), None, 1, record="full")
    _, _, r2 = net.run(st, np.asarray(sv)[None], None, 299, record="full")
    tt, ii = np.nonzero(torch.cat([r1.spikes, r2.spikes], 1)[0].numpy())
    sel = got["t"] <= 300.0
    assert len(tt) > 300
    assert sorted(zip(ii.tolist(), ((tt + 1) * 1.0).tolist(), strict=True)) == sorted(
        zip(got["s"][sel].tolist(), got["t"][sel].tolist(), strict=True))
