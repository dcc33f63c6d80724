"""The experimental NIR export (``snn.nir_export``): write, read back, every weight, delay and
parameter the same; a graph that is not ours refused. Fast, no NEST."""

from __future__ import annotations

import numpy as np
import pytest

nir = pytest.importorskip("nir")

from tigrillo_lib import experiments  # noqa: E402
from tigrillo_lib.snn import Reservoir  # noqa: E402
from tigrillo_lib.snn import nir_export as ne  # noqa: E402
from tigrillo_lib.snn import pynn_export as pe  # noqa: E402


def _export(preset):
    cfg = experiments.reservoir_preset(preset, n_populations=12, neurons_per_population=10,
                                       neurons_per_input=8)
    net = Reservoir.build(cfg, 4)
    w = np.random.default_rng(1).normal(0.0, 0.5, (12, 4))
    return cfg, net, pe.export_reservoir(net, w)


def _synapses(ex):
    """Synapses summed per (pre, post, delay): {(pre, post, delay): (weight, smallest kind)}."""
    out = {}
    for a, b, d, w, k in zip(ex.pre.tolist(), ex.post.tolist(), ex.delay_ms.tolist(),
                             ex.weight_pA.tolist(), ex.kind.tolist(), strict=True):
        w0, k0 = out.get((a, b, d), (0.0, 127))
        out[(a, b, d)] = (w0 + w, min(k0, k))
    return out


@pytest.mark.parametrize("preset", ["paper", "code"])
def test_nir_round_trip(tmp_path, preset):
    cfg, net, ex = _export(preset)
    graph = ne.to_nir(ex)
    # the graph: CubaLIF groups, one Delay + Linear pair per delay class and post group
    assert isinstance(graph.nodes["neurons"], nir.CubaLIF)
    delays = np.unique(ex.delay_ms)
    assert {n for n in graph.nodes if n.startswith("delay_")} == {f"delay_{d:g}" for d in delays}
    assert len(delays) == (2 if preset == "paper" else 10)
    path = ne.write_nir(tmp_path / "ctrl.nir", graph)
    back = ne.from_nir(ne.read_nir(path))
    assert back.header == ex.header
    # every parameter, exactly (C_m through r = tau_m / C_m to rounding)
    for k in pe.PARAM_UNITS:
        if k == "C_m":
            np.testing.assert_allclose(back.params[k], ex.params[k], rtol=1e-15)
        else:
            np.testing.assert_array_equal(back.params[k], ex.params[k], err_msg=k)
    np.testing.assert_array_equal(back.noisy, ex.noisy)
    np.testing.assert_array_equal(back.input_channel, ex.input_channel)
    np.testing.assert_array_equal(back.w_out, ex.w_out)
    # every synapse: weight, delay and kind
    a, b = _synapses(ex), _synapses(back)
    assert len(a) == ex.pre.size  # no (pre, post, delay) repeats in these networks
    assert a.keys() == b.keys()
    keys = sorted(a)
    wa = np.array([a[k][0] for k in keys])
    wb = np.array([b[k][0] for k in keys])
    np.testing.assert_allclose(wb, wa, rtol=1e-15, atol=0)
    assert [a[k][1] for k in keys] == [b[k][1] for k in keys]
    assert {pe.KINDS[k] for k in back.kind} >= {"monitor", "readout", "sensor", "inter"}
    # NIR's synapse: a spike raises I by W / tau_syn, so W = weight * tau_syn
    lin = graph.nodes["w_monitors_1"]
    assert lin.weight.max() == cfg.monitor_weight_pA * cfg.monitor.tau_syn_ex_ms
    # the refractory period and the noise travel as metadata
    assert (graph.nodes["neurons"].metadata["t_ref_ms"] == 2.0).all()
    assert graph.nodes["neurons"].metadata["noise_sd_pA"] == cfg.noise_sd_pA


def test_graphs_that_are_not_ours_are_refused(tmp_path):
    g = nir.NIRGraph.from_list(nir.Input(input_type=np.array([3])),
                               nir.Linear(weight=np.ones((2, 3))), nir.Output(output_type=np.array([2])))
    with pytest.raises(ValueError, match="metadata format = None; allowed: 'tigrillo_lib nir export'"):
        ne.from_nir(g)
    with pytest.raises(ValueError, match="must be a nir.NIRGraph"):
        ne.from_nir({"nodes": {}})
    _, _, ex = _export("paper")
    graph = ne.to_nir(ex)
    graph.metadata["format_version"] = 7
    with pytest.raises(ValueError, match="format_version = 7; this code reads 1"):
        ne.from_nir(graph)
    graph = ne.to_nir(ex)
    del graph.nodes["monitors"]
    with pytest.raises(ValueError, match="node 'monitors' must be a CubaLIF of 12 neurons"):
        ne.from_nir(graph)
    with pytest.raises(ValueError, match=r"dense weights \(> max_dense = 1000\)"):
        ne.to_nir(ex, max_dense=1000)
    p = dict(ex.params, tau_syn_in=ex.params["tau_syn_in"] * 2)
    with pytest.raises(ValueError, match="tau_syn_ex = 0.5 != tau_syn_in = 1.0"):
        ne.to_nir(ex._replace(params=p))
    with pytest.raises(FileNotFoundError):
        ne.read_nir(tmp_path / "none.nir")


@pytest.mark.parametrize("module,call,message", [
    ("nir", lambda: ne.import_nir(), r"NIR is not installed .*pip install \.\[nir\]"),
    ("nest", lambda: pe.import_pynn_nest(), r"NEST is not installed .*pip install \.\[pynn\]"),
])
def test_a_missing_package_names_the_extra(monkeypatch, module, call, message):
    import builtins

    real = builtins.__import__

    def without(name, *a, **k):
        if name == module or name.startswith(module + "."):
            raise ImportError(f"No module named {module!r}")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", without)
    with pytest.raises(ImportError, match=message):
        call()
