"""EXPERIMENTAL: a trained controller as a NIR graph (``nir`` 1.0, the ``nir`` extra).

``to_nir(ex)`` turns an :class:`~tigrillo_lib.snn.pynn_export.Exported` network (from
``pynn_export.export_controller`` / ``export_reservoir``) into a ``nir.NIRGraph``;
``write_nir`` / ``read_nir`` store it with ``nir.write`` / ``nir.read``; ``from_nir(graph)``
gives the ``Exported`` back, after checking that the graph is one of ours. The graph:

* nodes ``neurons`` (the reservoir and input populations), ``monitors`` and ``readout``:
  ``CubaLIF`` with ``tau_mem = tau_m``, ``tau_syn``, ``r = tau_m / C_m`` (mV/pA: NIR's
  ``tau_mem dv/dt = (v_leak - v) + r I`` is NEST's ``C dV/dt = -(V - E_L) C / tau_m + I``),
  ``v_leak = E_L``, ``v_threshold = V_th`` (inf for monitors and readout), ``v_reset``,
  ``w_in = 1``;
* per delay class ``d`` (every distinct synaptic delay) a ``Delay`` node ``delay_<d>`` of
  ``d`` ms on every neuron of ``neurons``, and per post group a ``Linear`` node
  ``w_<group>_<d>`` ``[n_post, n_neurons]``: edges ``neurons -> delay_<d> -> w_<group>_<d>
  -> <group>`` (NIR sums a node's incoming edges). NIR's synapse is ``tau_syn dI/dt = -I +
  w_in S`` with S Dirac spikes, so a spike raises I by ``W / tau_syn``: ``W = weight_pA *
  tau_syn`` (pA ms) gives NEST's jump of ``weight_pA``. Synapses of one (pre, post, delay)
  are summed into one entry (the same dynamics); their kind is the smallest of theirs;
* the input ``Input("inputs")`` (sensor then control values) -> ``Affine("input_dc")``
  ``[n_neurons, channels]`` of ``dc_pA_per_unit`` on each input channel's neurons, bias
  ``I_e`` -> ``neurons``; outputs ``Output("monitors")`` and ``Output("readout")``;
* graph metadata: ``format`` / ``format_version`` and the export's JSON header; node
  metadata: the units and what NIR has no field for (below).

What NIR cannot express of this network, and what the export does about each:

1. **The refractory period** (2 ms): CubaLIF has none. Kept as node metadata ``t_ref_ms``
   (``from_nir`` restores it); a NIR backend that ignores it runs the neurons without one.
2. **Per-edge delays**: NIR has no delay on an edge, only the ``Delay`` node (one delay per
   channel). The export groups synapses by delay, one ``Delay`` + ``Linear`` pair per
   class: exact, but NIR's matrices are dense, so the graph holds ``n_post x n_neurons``
   numbers per class and group. ``to_nir`` refuses more than ``max_dense`` entries (the
   paper's full network, 12 128 neurons and 2 delays, needs ~3e8: 2.4 GB in float64).
3. **The noise** (``NoisyCurrentSource``, N(0, sd) redrawn every ``noise_dt_ms`` on the
   noisy neurons): NIR has no noise node. Kept as metadata of ``neurons`` (``noise_sd_pA``,
   ``noise_dt_ms``, the ``noisy`` mask); not simulated by a NIR backend.
4. **Separate excitatory and inhibitory synaptic time constants**: one ``tau_syn`` per
   CubaLIF; the export refuses a network whose ``tau_syn_ex != tau_syn_in`` (ours are equal).
5. **The DC inputs**: NIR inputs go through the synapse (``tau_syn``-filtered), ours straight
   into the membrane's ``i_0`` one step later; a held value gives the same steady current.
6. **Initial potentials** (``V_m``: -65 mV for monitors whose E_L is 0, the readout's
   ``w . V_init``) and **the readout as a potential**: NIR has no initial state and outputs
   spikes; kept as metadata ``v_init_mV``; the ``readout`` output's V (not its spikes, it
   never fires) is the controller's readout (metadata ``output``).
7. **Units and the time grid**: NIR is unitless and continuous; the units are in the
   metadata, and our numbers are NEST's exact integration on the ``h_ms`` grid.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from .pynn_export import KINDS, PARAM_UNITS, Exported, check_exported

FORMAT = "tigrillo_lib nir export"
FORMAT_VERSION = 1
NIR_HINT = "pip install .[nir] (or tigrillo_lib[nir]: nir 1.0)"
GROUPS = ("neurons", "monitors", "readout")
MAX_DENSE = 50_000_000


def import_nir():
    """``nir``, or an ImportError that names the extra to install."""
    try:
        import nir
    except ImportError as e:
        raise ImportError(f"NIR is not installed ({e}); {NIR_HINT}") from e
    return nir


def _delay_name(d: float) -> str:
    return f"{d:g}".replace(".", "p")


def to_nir(ex: Exported, *, max_dense: int = MAX_DENSE):
    """``ex`` as a ``nir.NIRGraph`` (module doc)."""
    nir = import_nir()
    check_exported(ex)
    p = ex.params
    if not np.array_equal(p["tau_syn_ex"], p["tau_syn_in"]):
        k = int(np.flatnonzero(p["tau_syn_ex"] != p["tau_syn_in"])[0])
        raise ValueError(f"neuron {k}: tau_syn_ex = {p['tau_syn_ex'][k]} != tau_syn_in = "
                         f"{p['tau_syn_in'][k]}; allowed for NIR: equal (CubaLIF has one tau_syn)")
    sl = {g: ex.group(g) for g in GROUPS}
    n_pre = sl["neurons"].stop - sl["neurons"].start
    if ex.pre.size and (ex.pre.min() < sl["neurons"].start or ex.pre.max() >= sl["neurons"].stop):
        raise ValueError("export: every presynaptic neuron must be in the group 'neurons'")
    delays = np.unique(ex.delay_ms)
    sizes = {g: s.stop - s.start for g, s in sl.items()}
    dense = sum(sizes[g] * n_pre for g in GROUPS
                for d in delays if ((ex.delay_ms == d) & (ex.post >= sl[g].start) & (ex.post < sl[g].stop)).any())
    if dense > max_dense:
        raise ValueError(f"the NIR graph would hold {dense} dense weights (> max_dense = {max_dense}): "
                         "NIR's Linear is dense; allowed: a smaller network or a larger max_dense")
    units = json.dumps({"time": "ms", "v": "mV", "current": "pA", "r": "mV/pA (= tau_m / C_m)",
                        "linear_weight": "pA ms (weight_pA * tau_syn)", "dc": "pA per unit"})
    nodes: dict[str, Any] = {}
    edges: list[tuple[str, str]] = []
    for g in GROUPS:
        s = sl[g]
        if sizes[g] == 0:
            continue
        meta = {"t_ref_ms": p["t_ref"][s], "v_init_mV": p["V_m"][s], "i_e_pA": p["I_e"][s],
                "units": units, "group": g}
        if g == "neurons":
            meta.update(noise_sd_pA=float(ex.header["noise"]["sd_pA"]),
                        noise_dt_ms=float(ex.header["noise"]["dt_ms"]), noisy=ex.noisy[s].astype(np.int8))
        else:
            meta["output"] = "V (mV) is the output: these neurons never fire (v_threshold = inf)"
        nodes[g] = nir.CubaLIF(tau_syn=p["tau_syn_ex"][s].copy(), tau_mem=p["tau_m"][s].copy(),
                               r=p["tau_m"][s] / p["C_m"][s], v_leak=p["E_L"][s].copy(),
                               v_threshold=p["V_th"][s].copy(), v_reset=p["V_reset"][s].copy(),
                               w_in=np.ones(sizes[g]), metadata=meta)
    for d in delays:
        name = f"delay_{_delay_name(d)}"
        made = False
        for g in GROUPS:
            s = sl[g]
            sel = (ex.delay_ms == d) & (ex.post >= s.start) & (ex.post < s.stop)
            if not sel.any():
                continue
            if not made:
                nodes[name] = nir.Delay(delay=np.full(n_pre, float(d)), metadata={"units": units})
                edges.append(("neurons", name))
                made = True
            post, pre = ex.post[sel] - s.start, ex.pre[sel] - sl["neurons"].start
            w = np.zeros((sizes[g], n_pre))
            np.add.at(w, (post, pre), ex.weight_pA[sel])
            kinds = np.full((sizes[g], n_pre), 127, dtype=np.int8)
            np.minimum.at(kinds, (post, pre), ex.kind[sel])
            nz = w != 0
            w *= p["tau_syn_ex"][s][:, None]
            lin = f"w_{g}_{_delay_name(d)}"
            nodes[lin] = nir.Linear(weight=w, metadata={
                "units": units, "delay_ms": float(d), "post_group": g,
                "kind_codes": np.where(nz, kinds, -1)[nz].astype(np.int8)})
            edges += [(name, lin), (lin, g)]
    n_ch = len(ex.header["inputs"])
    nodes["inputs"] = nir.Input(input_type={"input": np.array([n_ch])})
    ch = ex.input_channel[sl["neurons"]]
    a = np.zeros((n_pre, n_ch))
    for c, inp in enumerate(ex.header["inputs"]):
        a[ch == c, c] = float(inp["dc_pA_per_unit"])
    nodes["input_dc"] = nir.Affine(weight=a, bias=p["I_e"][sl["neurons"]].copy(),
                                   metadata={"units": units, "channels": json.dumps(ex.header["inputs"])})
    edges += [("inputs", "input_dc"), ("input_dc", "neurons")]
    for g in ("monitors", "readout"):
        if sizes[g]:
            nodes[f"out_{g}"] = nir.Output(output_type={"output": np.array([sizes[g]])})
            edges.append((g, f"out_{g}"))
    meta = {"format": FORMAT, "format_version": FORMAT_VERSION, "header_json": json.dumps(ex.header),
            "w_out": ex.w_out, "experimental": "see tigrillo_lib.snn.nir_export"}
    return nir.NIRGraph(nodes=nodes, edges=edges, metadata=meta)


def write_nir(path: str | Path, ex_or_graph) -> Path:
    """``nir.write`` of ``to_nir(ex)`` (or of a graph already made)."""
    nir = import_nir()
    graph = to_nir(ex_or_graph) if isinstance(ex_or_graph, Exported) else ex_or_graph
    path = Path(path)
    nir.write(path, graph)
    return path


def read_nir(path: str | Path):
    """``nir.read``: the graph of a file (check it with :func:`from_nir`)."""
    nir = import_nir()
    if not Path(path).exists():
        raise FileNotFoundError(f"NIR file {path} is missing")
    return nir.read(path)


def _str(x) -> str:
    if isinstance(x, bytes):
        return x.decode()
    if isinstance(x, np.ndarray) and x.shape == ():
        return _str(x[()])
    return str(x)


def _cat(xs, dtype) -> np.ndarray:
    return np.concatenate(xs).astype(dtype) if xs else np.zeros(0, dtype)


def from_nir(graph) -> Exported:
    """The ``Exported`` network of a graph made by :func:`to_nir` (read back or not); a
    graph that is not one of ours is a ValueError saying what it lacks."""
    nir = import_nir()
    if not isinstance(graph, nir.NIRGraph):
        raise ValueError(f"graph must be a nir.NIRGraph, got {type(graph).__name__}")
    meta = graph.metadata if isinstance(graph.metadata, dict) else {}
    fmt = _str(meta["format"]) if "format" in meta else None
    if fmt != FORMAT:
        raise ValueError(f"graph metadata format = {fmt!r}; allowed: {FORMAT!r} (a graph written "
                         "by tigrillo_lib.snn.nir_export.to_nir)")
    version = int(np.asarray(meta.get("format_version", -1)))
    if version != FORMAT_VERSION:
        raise ValueError(f"graph format_version = {version}; this code reads {FORMAT_VERSION}")
    header = json.loads(_str(meta["header_json"]))
    n = int(header["n_neurons"])
    bounds = {g["name"]: slice(int(g["start"]), int(g["stop"])) for g in header["groups"]}
    params = {k: np.full(n, np.nan) for k in PARAM_UNITS}
    noisy = np.zeros(n, dtype=bool)
    for g in GROUPS:
        s = bounds[g]
        if s.stop == s.start:
            continue
        node = graph.nodes.get(g)
        if not isinstance(node, nir.CubaLIF) or np.shape(node.tau_mem) != (s.stop - s.start,):
            raise ValueError(f"graph node {g!r} must be a CubaLIF of {s.stop - s.start} neurons, "
                             f"got {type(node).__name__}")
        m = node.metadata
        params["tau_m"][s] = node.tau_mem
        params["C_m"][s] = node.tau_mem / node.r
        params["E_L"][s] = node.v_leak
        params["V_th"][s] = node.v_threshold
        params["V_reset"][s] = node.v_reset
        params["tau_syn_ex"][s] = params["tau_syn_in"][s] = node.tau_syn
        params["t_ref"][s] = m["t_ref_ms"]
        params["V_m"][s] = m["v_init_mV"]
        params["I_e"][s] = m["i_e_pA"]
        if g == "neurons":
            noisy[s] = np.asarray(m["noisy"]) != 0
    pres, posts, ws, ds, ks = [], [], [], [], []
    for name, node in graph.nodes.items():
        if not name.startswith("w_"):
            continue
        if not isinstance(node, nir.Linear):
            raise ValueError(f"graph node {name!r} must be a Linear, got {type(node).__name__}")
        g, d = _str(node.metadata["post_group"]), float(np.asarray(node.metadata["delay_ms"]))
        s, s0 = bounds[g], bounds["neurons"].start
        tau = params["tau_syn_ex"][s]
        post, pre = np.nonzero(node.weight)
        posts.append(post + s.start)
        pres.append(pre + s0)
        ws.append(node.weight[post, pre] / tau[post])
        ds.append(np.full(post.size, d))
        ks.append(np.asarray(node.metadata["kind_codes"], dtype=np.int8))
        delay_node = graph.nodes.get(f"delay_{_delay_name(d)}")
        if not isinstance(delay_node, nir.Delay) or not np.all(delay_node.delay == d):
            raise ValueError(f"graph node delay_{_delay_name(d)} must be a Delay of {d} ms")
    aff = graph.nodes.get("input_dc")
    if not isinstance(aff, nir.Affine):
        raise ValueError("graph node 'input_dc' must be an Affine")
    s = bounds["neurons"]
    if not np.array_equal(aff.bias, params["I_e"][s]):
        raise ValueError("graph node 'input_dc': its bias is not the neurons' I_e (metadata i_e_pA)")
    channel = np.full(n, -1, dtype=np.int16)
    rows, cols = np.nonzero(aff.weight)
    channel[rows + s.start] = cols
    w_out = np.asarray(meta["w_out"], dtype=np.float64).reshape(int(header["readout"]["n_out"]), -1)
    ex = Exported(header, params, _cat(pres, np.int64), _cat(posts, np.int64), _cat(ws, np.float64),
                  _cat(ds, np.float64), _cat(ks, np.int8), noisy, channel, w_out)
    check_exported(ex, "NIR graph")
    if np.isnan(np.stack(list(params.values()))).any():
        raise ValueError("NIR graph: some neurons have no parameters (a group node is missing)")
    return ex


__all__ = ["FORMAT", "FORMAT_VERSION", "KINDS", "to_nir", "from_nir", "write_nir", "read_nir",
           "import_nir"]
