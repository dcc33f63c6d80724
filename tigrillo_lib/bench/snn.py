"""Speed of the reservoir: wall seconds per simulated second and peak memory, ours vs NEST vs Brian2.

``python -m tigrillo_lib.bench snn [--quick] [--seconds S] [--threads T] [--skip-nest] [--skip-brian2]``

Every scenario runs in its own subprocess (so peak RSS is its own), on the same network spec
and the same connectivity (NEST and Brian2 are built from our synapse lists), with the paper's
noise (N(0, 2 nA) redrawn every ms on all neurons; ``code``: its config's), monitors, and the sensor DC held (value
1.0 on every sensor). Our numbers are the C++ kernel stepping the closed loop's way (20 ms
windows through ``Reservoir.run(..., inplace=True)``); one network is split into ``--parts``
(default: one per thread; a batch gives whole networks to threads). Timed: the simulation only
(not building, not compiling), best of ``--repeats``. ``cpu`` is the process CPU time per simulated second (robust when the
machine is shared); ``load`` the 1-min load average seen at the start.

Brian2 lives in ``/work/venv-brian2`` (it needs numpy < 2.4); set ``TIGRILLO_BRIAN2_PYTHON``
to another interpreter; it is 'skipped' when absent. Targets (one network, 2 threads, s per
simulated second): paper scale <= 0.05; 8 networks batched <= 0.02 per network;
600 x 100 <= 0.3; paper scale at h = 0.1 ms <= 0.5; ``code`` (the authors' script's network,
the ``code`` preset's reservoir, SPEC §3b: 7.8 M synapses, ~36 Hz, noise on excitatory and input neurons
only) <= 0.25 and >= 20 times faster than NEST on the same network and threads.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SCENARIOS = {
    "code": dict(P=300, npp=40, h=1.0, B=1, target=0.25, nest_ratio=20.0, preset="code"),
    "paper": dict(P=300, npp=40, h=1.0, B=1, target=0.05),
    "batch8": dict(P=300, npp=40, h=1.0, B=8, target=0.02),
    "big": dict(P=600, npp=100, h=1.0, B=1, target=0.3),
    "fine": dict(P=300, npp=40, h=0.1, B=1, target=0.5),
}
BRIAN2_PYTHON = os.environ.get("TIGRILLO_BRIAN2_PYTHON", "/work/venv-brian2/bin/python")


def _rss_mb() -> float:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _config(sc):
    from tigrillo_lib.snn import ReservoirConfig

    if "preset" in sc:  # the preset's reservoir (experiments.PRESETS), at the scenario's size
        from tigrillo_lib import experiments

        return experiments.reservoir_preset(sc["preset"], n_populations=sc["P"],
                                            neurons_per_population=sc["npp"], h_ms=sc["h"])
    return ReservoirConfig(n_populations=sc["P"], neurons_per_population=sc["npp"], h_ms=sc["h"])


def _parts(sc, threads, parts):
    """Parts per network: given, or (auto) the threads for one network (it is split across
    them, one barrier per step), 1 for a batch (whole networks per thread)."""
    return parts if parts else (threads if sc["B"] == 1 else 1)


def _worker_ours(sc, seconds, threads, repeats, dtype, parts=0):
    import dataclasses

    import torch

    from tigrillo_lib.snn import Reservoir, load_kernel

    torch.set_num_threads(threads)
    load_kernel()
    base = _rss_mb()
    cfg = dataclasses.replace(_config(sc), dtype=dtype)
    t0 = time.perf_counter()
    net = Reservoir.build(cfg, 0, batch=sc["B"], n_parts=_parts(sc, threads, parts))
    build = time.perf_counter() - t0
    sv = torch.ones(sc["B"], cfg.n_sensors)
    win = round(20.0 / cfg.h_ms)
    n_win = max(1, round(seconds * 1000.0 / 20.0))
    st = net.initial_state()
    st, _ = net.run(st, sv, None, win * 5)
    best, best_cpu, spikes = float("inf"), float("inf"), 0
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        for _ in range(n_win):
            st, mon, rec = net.run(st, sv, None, win, record="counts", inplace=True)
            spikes += int(rec.counts.sum())
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        best, best_cpu = min(best, wall), min(best_cpu, cpu)
    sim_s = n_win * 0.02
    rate = spikes / (repeats * sim_s * sc["B"] * net.layout.monitor_start)
    return dict(wall=best / sim_s, cpu=best_cpu / sim_s, build_s=build, rss_mb=_rss_mb(), base_mb=base,
                rate_hz=rate, synapses=int(net.w.numel()))


def _worker_nest(sc, seconds, threads, repeats):
    from tigrillo_lib.snn import Reservoir
    from tigrillo_lib.snn.nest_ref import simulate_nest

    cfg = _config(sc)
    net = Reservoir.build(cfg, 0, n_parts=1)
    import nest  # noqa: F401

    base = _rss_mb()
    best = float("inf")
    c_best = float("inf")
    for _ in range(repeats):
        r = simulate_nest(net, 0, [1.0] * cfg.n_sensors, sim_ms=seconds * 1000.0, noise=True, threads=threads)
        best = min(best, r.wall_s)
        c_best = min(c_best, r.cpu_s)
    rate = len(r.spike_times_ms) / (seconds * net.layout.monitor_start)
    return dict(wall=best / seconds, cpu=c_best / seconds, rss_mb=_rss_mb(), base_mb=base, rate_hz=rate)


BRIAN2_SCRIPT = r'''
import json, sys, time, resource
import numpy as np
args = json.loads(sys.argv[1])
d = np.load(args["npz"])
import brian2 as b2
from brian2 import ms, mV, pA, pF
b2.prefs.codegen.target = "cython"
b2.set_device("runtime")
b2.defaultclock.dt = args["h"] * ms
b2.seed(1)
n = int(d["n"])
eqs = """
dv/dt = (E_L - v) / tau_m + (I_ex + I_in + I_dc + I_noise) / C_m : volt (unless refractory)
dI_ex/dt = -I_ex / tau_ex : amp
dI_in/dt = -I_in / tau_in : amp
E_L : volt
V_th : volt
V_reset : volt
tau_m : second
tau_ex : second
tau_in : second
C_m : farad
t_ref : second
I_dc : amp
I_noise : amp
sd : amp
"""
g = b2.NeuronGroup(n, eqs, threshold="v >= V_th", reset="v = V_reset", refractory="t_ref",
                   method="exact")
for k in ("E_L", "V_th", "V_reset"):
    setattr(g, k, d[k] * mV)
g.tau_m = d["tau_m"] * ms; g.tau_ex = d["tau_ex"] * ms; g.tau_in = d["tau_in"] * ms
g.C_m = d["C_m"] * pF; g.t_ref = d["t_ref"] * ms; g.I_dc = d["dc"] * pA; g.sd = d["sd"] * pA
g.v = d["v0"] * mV
g.run_regularly("I_noise = sd * randn()", dt=1 * ms)
w = d["w"]
syn = []
for name, sel in (("ex", w >= 0), ("in", w < 0)):
    s = b2.Synapses(g, g, "w : amp", on_pre=f"I_{name}_post += w")
    s.connect(i=d["pre"][sel], j=d["post"][sel])
    s.w = w[sel] * pA
    s.delay = d["delay"][sel] * ms
    syn.append(s)
mon = b2.SpikeMonitor(g)
net = b2.Network(g, *syn, mon)
t0 = time.perf_counter(); net.run(20 * ms); warm = time.perf_counter() - t0
best = 1e9
for _ in range(args["repeats"]):
    t0 = time.perf_counter(); net.run(args["seconds"] * 1000 * ms); best = min(best, time.perf_counter() - t0)
rate = mon.num_spikes / ((args["repeats"] * args["seconds"] + 0.02) * int(d["n_spiking"]))
print("RESULT" + json.dumps(dict(wall=best / args["seconds"], warmup_s=warm, rate_hz=float(rate),
      rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, version=b2.__version__)))
'''


def _brian2_inputs(sc, path):
    import numpy as np

    from tigrillo_lib.snn import Reservoir

    cfg = _config(sc)
    net = Reservoir.build(cfg, 0, n_parts=1)
    c = net.connectivity[0]
    a = {}
    n_sp = net.layout.monitor_start
    for f, key in (("e_l_mV", "E_L"), ("v_th_mV", "V_th"), ("v_reset_mV", "V_reset"), ("tau_m_ms", "tau_m"),
                   ("tau_syn_ex_ms", "tau_ex"), ("tau_syn_in_ms", "tau_in"), ("c_m_pF", "C_m"),
                   ("t_ref_ms", "t_ref"), ("v_init_mV", "v0")):
        x = np.concatenate([np.broadcast_to(np.asarray(getattr(cfg.neuron, f), float), (n_sp,)),
                            np.broadcast_to(np.asarray(getattr(cfg.monitor, f), float), (cfg.n_populations,))])
        a[key] = np.where(np.isinf(x), 1e9, x)  # Brian2: a huge threshold for the monitors
    dc = net.dc_table(np.ones((1, cfg.n_sensors)))[0].double().numpy()[net.ntype.numpy()]
    np.savez(path, n=net.layout.n, n_spiking=n_sp, pre=c.pre, post=c.post, w=c.weight_pA,
             delay=c.delay_steps * cfg.h_ms, dc=dc, sd=net.noise_sd.numpy(), **a)


def _worker_brian2(sc, seconds, repeats):
    if not Path(BRIAN2_PYTHON).exists():
        return None
    with tempfile.TemporaryDirectory() as tmp:
        npz = str(Path(tmp) / "net.npz")
        _brian2_inputs(sc, npz)
        script = Path(tmp) / "b2.py"
        script.write_text(BRIAN2_SCRIPT)
        env = dict(os.environ, OMP_NUM_THREADS="1")
        out = subprocess.run([BRIAN2_PYTHON, str(script), json.dumps(dict(npz=npz, h=sc["h"], seconds=seconds,
                              repeats=repeats))], capture_output=True, text=True, env=env, cwd=tmp, timeout=3600)
    for line in out.stdout.splitlines():
        if line.startswith("RESULT"):
            return json.loads(line[6:])
    return dict(error=(out.stderr or out.stdout)[-500:])


def _spawn(kind, name, seconds, threads, repeats, dtype="float64", parts=0):
    code = ("import json,sys; from tigrillo_lib.bench import snn; "
            f"print('RESULT'+json.dumps(snn._dispatch({kind!r}, {name!r}, {seconds}, {threads}, {repeats}, "
            f"{dtype!r}, {parts})))")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=3600)
    for line in out.stdout.splitlines():
        if line.startswith("RESULT"):
            return json.loads(line[6:])
    return dict(error=(out.stderr or out.stdout)[-800:])


def _dispatch(kind, name, seconds, threads, repeats, dtype, parts=0):
    sc = SCENARIOS[name]
    if kind == "ours":
        return _worker_ours(sc, seconds, threads, repeats, dtype, parts)
    if kind == "nest":
        return _worker_nest(sc, seconds, threads, repeats)
    return _worker_brian2(sc, seconds, repeats)


def _fmt(r, per_net=1):
    if r is None:
        return "skipped"
    if "error" in r:
        return "error: " + r["error"].strip().splitlines()[-1][:120]
    s = f"{r['wall'] / per_net:.4f} s/s"
    if "cpu" in r:
        s += f" (cpu {r['cpu'] / per_net:.4f})"
    s += f", peak {r['rss_mb']:.0f} MB"
    if "base_mb" in r:
        s += f" (after imports {r['base_mb']:.0f})"
    s += f", {r['rate_hz']:.1f} Hz"
    return s


def main(argv: list[str]) -> None:
    p = argparse.ArgumentParser(prog="python -m tigrillo_lib.bench snn", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--quick", action="store_true", help="paper scale only, 1 simulated second")
    p.add_argument("--seconds", type=float, default=None, help="simulated seconds per timing")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--scenarios", nargs="*", default=None, choices=sorted(SCENARIOS))
    p.add_argument("--skip-nest", action="store_true")
    p.add_argument("--skip-brian2", action="store_true")
    p.add_argument("--float32", action="store_true", help="also time ours in float32")
    p.add_argument("--parts", type=int, default=0,
                   help="split each network across this many parts (0: auto = threads for one "
                        "network, 1 for a batch)")
    a = p.parse_args(argv)
    names = a.scenarios or (["paper"] if a.quick else list(SCENARIOS))
    print(f"threads {a.threads}, repeats {a.repeats} (best), load {os.getloadavg()[0]:.2f} on "
          f"{os.cpu_count()} cores", flush=True)
    for name in names:
        sc = SCENARIOS[name]
        secs = a.seconds or (1.0 if (a.quick or name in ("big", "fine", "code")) else 2.0)
        head = (f"[{name}] {sc['P']} pops x {sc['npp']}, h={sc['h']} ms, batch {sc['B']}, {secs:g} s simulated, "
                f"target <= {sc['target']} s/s{' per network' if sc['B'] > 1 else ''}; load {os.getloadavg()[0]:.2f}")
        print(head, flush=True)
        r = _spawn("ours", name, secs, a.threads, a.repeats, parts=a.parts)
        ok = "" if "error" in r else ("  MET" if r["wall"] / sc["B"] <= sc["target"] else "  NOT MET")
        print(f"  ours (C++ kernel, float64, {_parts(sc, a.threads, a.parts)} part(s)): {_fmt(r, sc['B'])}{ok}",
              flush=True)
        if sc["B"] > 1 and "error" not in r:
            print(f"    whole batch: {r['wall']:.4f} s/s", flush=True)
        if a.float32:
            r32 = _spawn("ours", name, secs, a.threads, a.repeats, "float32", a.parts)
            print(f"  ours (C++ kernel, float32): {_fmt(r32, sc['B'])}", flush=True)
        if sc["B"] > 1:
            continue  # NEST/Brian2: one network (the per-network figure is the paper row)
        if not a.skip_nest:
            rn = _spawn("nest", name, secs, a.threads, 1)
            print(f"  NEST 3.10 ({a.threads} threads): {_fmt(rn)}", flush=True)
            if "error" not in r and "error" not in rn:
                ratio = rn["wall"] / r["wall"]
                want = sc.get("nest_ratio")
                met = "" if want is None else f" (target >= {want:g}x: {'MET' if ratio >= want else 'NOT MET'})"
                print(f"  ours / NEST: {ratio:.1f}x faster (wall), {rn['cpu'] / r['cpu']:.1f}x less cpu{met}",
                      flush=True)
        if not a.skip_brian2:
            b = _dispatch("brian2", name, secs, 1, 1, "float64")
            tag = f"Brian2 {b.get('version', '')} (cython, 1 thread)" if b and "version" in b else "Brian2"
            print(f"  {tag}: {_fmt(b)}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
