"""The sweep runner: grids, content-addressed records, resume, failures, local pool vs Dask."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tigrillo_lib.infra import cache, paths, sweeps
from tigrillo_lib.infra.sweeps import Sweep

sys.path.insert(0, str(Path(__file__).parent))
import sweep_points as sp  # noqa: E402

TESTS = Path(__file__).resolve().parent
VOLATILE = {"pid"}  # metrics that legitimately differ between runs
# Sweeps run in other processes may pin the version; the default, checked one (the point
# module's VERSION) is covered by the serial tests and the mismatch test.
PIN = "pinned-for-tests"


def metrics_by_seed(df):
    cols = [c for c in df.columns if c in ("spectral_radius", "frobenius", "n_positive", "label")]
    return {row.seed: tuple(getattr(row, c) for c in cols) for row in df.itertuples()}


def markers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir()) if folder.exists() else []


def record_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*.json") if not p.name.startswith("."))


# ---------------------------------------------------------------------------- grid and input


def test_grid_is_a_cartesian_product_in_field_order(tmp_path):
    s = Sweep(sp.point, sp.PointConfig(), grid={"seed": [0, 1, 2], "n": [5, 7]}, folder=tmp_path)
    assert len(s) == 6
    assert s.overrides == [{"seed": a, "n": b} for a in (0, 1, 2) for b in (5, 7)]
    assert [(c.seed, c.n) for c in s.configs] == [(a, b) for a in (0, 1, 2) for b in (5, 7)]
    assert all(c.scale == 1.0 for c in s.configs)  # the base config's other fields stay
    assert len(set(s.keys)) == 6
    # The key is a function of config and point function: same sweep again -> same keys.
    again = Sweep(sp.point, sp.PointConfig(), grid={"seed": [0, 1, 2], "n": [5, 7]},
                  folder=tmp_path)
    assert again.keys == s.keys
    other_fn = Sweep(sp.nonfinite_point, sp.PointConfig(), grid={"seed": [0, 1, 2], "n": [5, 7]},
                     folder=tmp_path)
    assert not set(other_fn.keys) & set(s.keys)


def test_points_list_and_dotted_nested_fields(tmp_path):
    s = Sweep(sp.outer_point, sp.OuterConfig(),
              points=[{"inner.seed": 3, "gain": 2.0}, {"inner.seed": 4, "inner.n": 6}],
              folder=tmp_path)
    assert [(c.inner.seed, c.inner.n, c.gain) for c in s.configs] == [(3, 40, 2.0), (4, 6, 1.0)]
    df = s.run("serial", progress=False)
    assert list(df.columns[:3]) == ["inner.seed", "gain", "inner.n"]
    assert list(df["status"]) == ["ok", "ok"]
    assert df["gained"][0] == pytest.approx(2.0 * df["frobenius"][0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"grid": {}}, "grid is empty"),
        ({"grid": {"seed": []}}, r"grid\['seed'\] is an empty list"),
        ({"grid": {"seed": [0], "n_neurons": [1, 2]}}, r"unknown grid field\(s\) \['n_neurons'\].*allowed fields: \['seed', 'n'"),
        ({"grid": {"seed": "012"}}, "must be a list of values"),
        ({"grid": {"n": [5, 0]}}, r"sweep point 1 \{'n': 0\}: n=0 must be an integer >= 1"),
        ({"grid": {"seed": [1, 1]}}, "give the same config"),
        ({"points": []}, "non-empty list"),
        ({"points": [{"seed": 1}, {"sed": 2}]}, r"unknown grid field\(s\) \['sed'\]"),
        ({}, "exactly one of grid"),
        ({"grid": {"seed": [1]}, "points": [{"seed": 1}]}, "exactly one of grid"),
    ],
)
def test_bad_grid_fails_before_any_work(tmp_path, kwargs, match):
    folder = tmp_path / "sweep"
    with pytest.raises(ValueError, match=match):
        Sweep(sp.point, sp.PointConfig(), folder=folder, **kwargs)
    assert not folder.exists()


def test_base_config_must_be_a_frozen_dataclass(tmp_path):
    @dataclasses.dataclass
    class Mutable:
        seed: int = 0

    with pytest.raises(ValueError, match="frozen dataclass"):
        Sweep(sp.point, Mutable(), grid={"seed": [0]}, folder=tmp_path)
    with pytest.raises(ValueError, match="frozen dataclass instance"):
        Sweep(sp.point, {"seed": 0}, grid={"seed": [0]}, folder=tmp_path)


def test_unreachable_scheduler_fails_before_any_work(tmp_path):
    folder = tmp_path / "sweep"
    s = Sweep(sp.point, sp.PointConfig(), grid={"seed": [0, 1]}, folder=folder)
    with socket.socket() as sock:  # a port nobody listens on
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    with pytest.raises(sweeps.SchedulerUnreachable, match=f"tcp://127.0.0.1:{port}.*unreachable"):
        s.run(f"tcp://127.0.0.1:{port}", connect_timeout_s=1.0, progress=False)
    with pytest.raises(ConnectionError):  # a non-routable address: the short timeout applies
        s.run("tcp://10.255.255.1:8786", connect_timeout_s=0.3, progress=False)
    with pytest.raises(ValueError, match="must look like 'tcp://host:port'"):
        s.run("tcp://nohost", progress=False)
    assert not folder.exists()


def test_cluster_specs_fail_clearly(tmp_path):
    s = Sweep(sp.point, sp.PointConfig(), grid={"seed": [0]}, folder=tmp_path / "sweep")
    with pytest.raises(ValueError, match=r"kind='k8s' is not one of \['local', 'slurm'"):
        s.run({"kind": "k8s"}, progress=False)
    try:
        import dask_jobqueue  # noqa: F401
    except ImportError:
        with pytest.raises(ImportError, match="needs the package 'dask-jobqueue'"):
            s.run({"kind": "slurm", "cores": 1, "memory": "1GB"}, progress=False)
    assert not (tmp_path / "sweep").exists()


def test_local_pool_rejects_functions_workers_cannot_import(tmp_path):
    with pytest.raises(ValueError, match="its module has no VERSION"):
        Sweep(lambda c: {"x": 1}, sp.PointConfig(), grid={"seed": [0]}, name="lam",
              folder=tmp_path)
    s = Sweep(lambda c: {"x": 1}, sp.PointConfig(), grid={"seed": [0]}, name="lam",
              folder=tmp_path, code_version="interactive")
    with pytest.raises(ValueError, match="module level"):
        s.run(progress=False)
    assert s.run("serial", progress=False)["x"].tolist() == [1]  # in-process is fine


def test_bad_run_arguments(tmp_path):
    s = Sweep(sp.point, sp.PointConfig(), grid={"seed": [0]}, folder=tmp_path)
    with pytest.raises(ValueError, match="max_workers must be an integer >= 1, got 0"):
        s.run(max_workers=0)
    with pytest.raises(ValueError, match="threads_per_worker"):
        s.run(threads_per_worker=0)


# ----------------------------------------------------------------------- records and resume


def test_local_pool_writes_records_and_a_rerun_computes_nothing(tmp_path):
    calls = tmp_path / "calls"
    calls.mkdir()
    folder = tmp_path / "sweep"
    base = sp.PointConfig(n=12, marker_dir=str(calls))
    s = Sweep(sp.point, base, grid={"seed": [0, 1, 2], "scale": [0.5, 2.0]}, folder=folder,
              code_version=PIN)
    df = s.run(max_workers=2, progress=False)
    assert df.attrs["run"]["ok"] == 6 and df.attrs["run"]["cached"] == 0
    assert df.attrs["run"]["written_by_driver"] == 0  # same disk: the workers wrote
    assert [p.name for p in folder.iterdir() if p.name.startswith(".")] == []  # marker gone
    assert len(markers(calls)) == 6
    assert list(df.columns[:2]) == ["seed", "scale"]
    assert df.attrs["metrics"] == ["spectral_radius", "frobenius", "n_positive", "label", "pid"]
    assert {"status", "spectral_radius", "frobenius", "label", "wall_s", "host", "key"} <= set(df)
    assert set(df["pid"]) != {os.getpid()}  # ran in worker processes
    files = record_files(folder)
    assert sorted(p.stem for p in files) == sorted(s.keys)
    rec = json.loads(s.path(3).read_text())
    assert rec["status"] == "ok" and rec["error"] is None
    assert rec["config"]["seed"] == 1 and rec["config"]["scale"] == 2.0
    assert rec["overrides"] == {"seed": 1, "scale": 2.0}
    assert rec["fn"] == "sweep_points:point"
    assert rec["code_version_key"] == PIN
    assert json.loads(rec["versions"]["code_version"]) == sp.VERSION  # the worker's own
    assert {"python", "numpy", "tigrillo_lib"} <= set(rec["versions"])
    assert rec["wall_s"] >= 0 and rec["host"] == socket.gethostname()
    assert rec["metrics"]["frobenius"] == df["frobenius"][3]

    again = s.run(max_workers=2, progress=False)
    assert len(markers(calls)) == 6  # nothing recomputed
    assert again.attrs["run"] == {**again.attrs["run"], "ok": 0, "failed": 0, "cached": 6}
    assert metrics_by_seed(again) == metrics_by_seed(df)
    # A bigger grid computes only the new points.
    bigger = Sweep(sp.point, base, grid={"seed": [0, 1, 2, 3], "scale": [0.5, 2.0]},
                   folder=folder, code_version=PIN)
    assert bigger.todo() == [6, 7]
    bigger.run(max_workers=2, progress=False)
    assert len(markers(calls)) == 8


def test_same_seeds_give_identical_metrics_across_runs_and_executors(tmp_path):
    grid = {"seed": [0, 1, 2, 3]}
    base = sp.PointConfig(n=30)
    a = Sweep(sp.point, base, grid=grid, folder=tmp_path / "a", code_version=PIN).run(
        max_workers=2, progress=False)
    b = Sweep(sp.point, base, grid=grid, folder=tmp_path / "b", code_version=PIN).run(
        max_workers=1, progress=False)
    c = Sweep(sp.point, base, grid=grid, folder=tmp_path / "c").run("serial", progress=False)
    assert metrics_by_seed(a) == metrics_by_seed(b) == metrics_by_seed(c)
    assert len(set(a["spectral_radius"])) == 4  # the seeds do matter


def test_failing_point_is_recorded_and_only_it_is_retried(tmp_path):
    calls = tmp_path / "calls"
    calls.mkdir()
    folder = tmp_path / "sweep"
    s = Sweep(sp.point, sp.PointConfig(n=8, fail_seeds=(2,), marker_dir=str(calls)),
              grid={"seed": [0, 1, 2, 3]}, folder=folder, code_version=PIN)
    df = s.run(max_workers=2, progress=False)
    assert list(df["status"]) == ["ok", "ok", "failed", "ok"]
    assert df["error_type"][2] == "RuntimeError"
    assert df["error_message"][2] == "seed 2 is configured to fail"
    assert df["frobenius"].isna().tolist() == [False, False, True, False]
    rec = json.loads(s.path(2).read_text())
    assert rec["status"] == "failed" and rec["metrics"] == {}
    assert "configured to fail" in rec["error"]["traceback"]
    assert "Traceback" in rec["error"]["traceback"]
    assert s.status() == {"ok": 3, "failed": 1, "missing": 0}

    before = markers(calls)
    assert s.todo() == [2] and s.todo(retry_failed=False) == []
    s.run(max_workers=2, progress=False)
    new = sorted(set(markers(calls)) - set(before))
    assert [m.split("-")[0] for m in new] == ["2"]  # only the failed point ran again
    s.run(max_workers=2, retry_failed=False, progress=False)
    assert len(markers(calls)) == len(before) + 1
    s.run("serial", force=True, progress=False)
    assert len(markers(calls)) == len(before) + 5


def test_bad_return_value_and_nonfinite_metrics(tmp_path):
    s = Sweep(sp.bad_return_point, sp.PointConfig(), grid={"seed": [0]}, folder=tmp_path / "a")
    df = s.run("serial", progress=False)
    assert df["status"][0] == "failed" and df["error_type"][0] == "TypeError"
    assert "metric 'array' has type ndarray" in df["error_message"][0]

    s = Sweep(sp.nonfinite_point, sp.PointConfig(), grid={"seed": [0]}, folder=tmp_path / "b")
    df = s.run("serial", progress=False)
    text = s.path(0).read_text()
    json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert df["nan"].isna()[0] and df["inf"][0] == float("inf") and df["neg_inf"][0] < 0
    assert df["ok"][0] == 1.0


def test_worker_crash_is_recorded_and_the_rest_finish(tmp_path):
    s = Sweep(sp.point, sp.PointConfig(n=8, crash_seeds=(2,), sleep_s=0.05),
              grid={"seed": [0, 1, 2, 3, 4]}, folder=tmp_path, code_version=PIN)
    df = s.run(max_workers=2, progress=False)
    assert list(df["status"]) == ["ok", "ok", "failed", "ok", "ok"]
    assert df["error_type"][2] == "WorkerCrashed"
    assert df.attrs["run"]["written_by_driver"] >= 1  # the crash record is the driver's


@pytest.mark.skipif(sys.platform != "linux", reason="uses /proc to see the worker killed")
def test_a_hanging_point_times_out_and_the_rest_finish(tmp_path):
    calls = tmp_path / "calls"
    calls.mkdir()
    s = Sweep(sp.point, sp.PointConfig(n=8, hang_seeds=(1,), sleep_s=0.2, marker_dir=str(calls)),
              grid={"seed": [0, 1, 2, 3, 4]}, folder=tmp_path / "sweep", code_version=PIN)
    df = s.run(max_workers=2, timeout_s=1.5, progress=False)
    assert list(df["status"]) == ["ok", "failed", "ok", "ok", "ok"]
    assert df["error_type"][1] == "PointTimeout"
    assert "timeout_s=1.5" in df["error_message"][1]
    hung_pid = int(next(m for m in markers(calls) if m.startswith("1-")).split("-")[1])
    assert not _alive(hung_pid)
    assert sorted(int(m.split("-")[0]) for m in markers(calls)).count(1) == 1  # not rerun
    with pytest.raises(ValueError, match="timeout_s needs executor='local'"):
        s.run("serial", timeout_s=1.0, progress=False)
    with pytest.raises(ValueError, match="timeout_s must be None or a number > 0"):
        s.run(timeout_s=0, progress=False)


def test_a_worker_that_cannot_see_the_folder_returns_its_record(tmp_path):
    """As on another host without the driver's disk: nothing is created, the driver writes."""
    s = Sweep(sp.point, sp.PointConfig(n=6), grid={"seed": [5]}, folder=tmp_path / "sweep")
    task = sweeps._Task(index=0, key=s.keys[0], fn=s.fn, config=s.configs[0],
                        overrides=s.overrides[0], sweep=s.name,
                        folder=str(tmp_path / "elsewhere" / "sweep"), code_version=s.code_version,
                        check_code=True, threads=1, worker_writes=None, executor="test")
    record = sweeps.execute_point(task)
    assert record["status"] == "ok" and not (tmp_path / "elsewhere").exists()
    # The same path exists on the worker (say a node-local clone) but not the driver's marker.
    s.folder.mkdir()
    local_copy = dataclasses.replace(task, folder=str(s.folder), marker=".driver-elsewhere")
    assert sweeps.execute_point(local_copy)["status"] == "ok"
    assert record_files(s.folder) == []
    (s.folder / ".driver-elsewhere").touch()  # now it is the driver's folder: the worker writes
    assert sweeps.execute_point(local_copy)["status"] == "ok"
    assert record_files(s.folder) == [s.path(0)]
    s.path(0).unlink()
    assert s._collect(task, record) is True  # the driver wrote it
    assert s._collect(task, record) is False  # and now verifies it
    assert s.status() == {"ok": 1, "failed": 0, "missing": 0}
    assert s.results()["frobenius"][0] == record["metrics"]["frobenius"]


def test_keys_carry_the_code_version_and_workers_check_it(tmp_path):
    s = Sweep(sp.point, sp.PointConfig(n=6), grid={"seed": [5]}, folder=tmp_path)
    assert json.loads(s.code_version) == sp.VERSION and s.check_code  # the module's VERSION
    from tigrillo_lib import ablations

    lib = Sweep(ablations.run_point, ablations.AblationPoint(), grid={"seed": [0]}, folder=tmp_path / "l")
    assert json.loads(lib.code_version) == ablations.VERSION
    assert {"ablations", "experiments", "loop", "snn", "body"} <= set(ablations.VERSION)
    pinned = Sweep(sp.point, sp.PointConfig(n=6), grid={"seed": [5]}, folder=tmp_path,
                   code_version="0" * 16)
    assert not pinned.check_code and pinned.keys != s.keys
    with pytest.raises(ValueError, match="code_version must be None or a non-empty string"):
        Sweep(sp.point, sp.PointConfig(), grid={"seed": [5]}, folder=tmp_path, code_version="")

    def task(check_code):
        return sweeps._Task(index=0, key=pinned.keys[0], fn=s.fn, config=s.configs[0],
                            overrides=s.overrides[0], sweep=s.name, folder=str(tmp_path),
                            code_version="0" * 16, check_code=check_code, threads=1,
                            worker_writes=False, executor="test")

    record = sweeps.execute_point(task(True))  # a worker running other code than the keys name
    assert record["status"] == "failed"
    assert record["error"]["type"] == "CodeVersionMismatch"
    assert "0000000000000000" in record["error"]["message"]
    assert record_files(tmp_path) == []  # worker_writes=False: the worker wrote nothing
    record = sweeps.execute_point(task(False))  # pinned: no check, the truth is recorded
    assert record["status"] == "ok"
    assert record["code_version_key"] == "0" * 16
    assert json.loads(record["versions"]["code_version"]) == sp.VERSION


def test_inputs_join_the_keys_and_workers_check_them(tmp_path, monkeypatch):
    plain = Sweep(sp.point, sp.PointConfig(n=6), grid={"seed": [5, 6]}, folder=tmp_path)
    monkeypatch.setenv("SWEEP_TEST_INPUT", "a")
    a = Sweep(sp.point, sp.PointConfig(n=6), grid={"seed": [5, 6]}, folder=tmp_path,
              inputs=sp.inputs)
    assert a.inputs == [{"data": "a"}] * 2
    # without inputs a key is the function's name, its module's version and the config
    fn_id = {"fn": sweeps._fn_name(sp.point), "code": plain.code_version}
    assert plain.keys == [cache.config_hash({**fn_id, "config": c}) for c in plain.configs]
    assert set(a.keys).isdisjoint(plain.keys)
    monkeypatch.setenv("SWEEP_TEST_INPUT", "b")  # the data file was rewritten
    b = Sweep(sp.point, sp.PointConfig(n=6), grid={"seed": [5, 6]}, folder=tmp_path,
              inputs=sp.inputs)
    assert set(b.keys).isdisjoint(a.keys)

    def task(sweep):
        return sweeps._Task(index=0, key=sweep.keys[0], fn=sweep.fn, config=sweep.configs[0],
                            overrides=sweep.overrides[0], sweep=sweep.name, folder=str(tmp_path),
                            code_version=sweep.code_version, check_code=True, threads=1,
                            worker_writes=False, executor="test", inputs_fn=sweep.inputs_fn,
                            inputs=sweep.inputs[0])

    record = sweeps.execute_point(task(a))  # this worker sees "b", the keys say "a"
    assert record["status"] == "failed" and record["error"]["type"] == "InputsMismatch"
    assert "{'data': 'b'}" in record["error"]["message"]
    record = sweeps.execute_point(task(b))
    assert record["status"] == "ok" and record["inputs"] == {"data": "b"}
    with pytest.raises(ValueError, match="inputs must be None or a plain function"):
        Sweep(sp.point, sp.PointConfig(), grid={"seed": [5]}, folder=tmp_path, inputs="data")
    with pytest.raises(ValueError, match=r"returned \{'data': 3\}.*allowed: a mapping of str"):
        Sweep(sp.point, sp.PointConfig(), grid={"seed": [5]}, folder=tmp_path,
              inputs=sp.bad_inputs)


def test_stale_temp_files_are_removed_and_broken_records_recomputed(tmp_path):
    s = Sweep(sp.point, sp.PointConfig(n=6), grid={"seed": [0, 1]}, folder=tmp_path)
    stale = tmp_path / f".{s.keys[0]}.json.abc123.tmp"
    stale.write_text('{"half": ')
    old = time.time() - 3600
    os.utime(stale, (old, old))
    fresh = tmp_path / f".{s.keys[1]}.json.def456.tmp"  # maybe another run's write in flight
    fresh.write_text('{"half": ')
    old_marker = tmp_path / ".driver-host-1-abcd"  # of a driver killed days ago
    old_marker.touch()
    os.utime(old_marker, (old - 86400 * 2, old - 86400 * 2))
    s.path(1).write_text('{"status": "ok", "key": ')  # not a complete record: recomputed
    assert s.todo() == [0, 1]
    df = s.run("serial", progress=False)
    assert list(df["status"]) == ["ok", "ok"]
    assert not stale.exists() and fresh.exists() and not old_marker.exists()
    assert [p.name for p in record_files(tmp_path)] == sorted(f"{k}.json" for k in s.keys)


def test_results_before_running_and_read_sweep(tmp_path):
    s = Sweep(sp.point, sp.PointConfig(n=6), grid={"seed": [0, 1, 2]}, folder=tmp_path)
    pending = s.results()
    assert list(pending["status"]) == ["missing"] * 3
    assert list(pending["seed"]) == [0, 1, 2]
    df = s.run("serial", progress=False)
    table = sweeps.read_sweep(tmp_path).sort_values("seed").reset_index(drop=True)
    assert metrics_by_seed(table) == metrics_by_seed(df)
    assert set(table["code_version"]) == {json.dumps(sp.VERSION)}
    assert list(table.columns[:1]) == ["seed"]


def test_default_folder_is_under_results(monkeypatch, tmp_path):
    monkeypatch.setattr(paths, "RESULTS", tmp_path)
    s = Sweep(sp.point, sp.PointConfig(), grid={"seed": [0]})
    assert s.folder == tmp_path / "sweeps" / "point"
    assert Sweep(sp.point, sp.PointConfig(), grid={"seed": [0]}, name="abl").folder.name == "abl"
    with pytest.raises(ValueError, match="plain non-empty word"):
        Sweep(sp.point, sp.PointConfig(), grid={"seed": [0]}, name="../x")


# --------------------------------------------------------------------------------- kill, Dask

KILL_SCRIPT = """
import sys
import sweep_points as sp
from tigrillo_lib.infra.sweeps import Sweep

if __name__ == "__main__":
    base = sp.PointConfig(n=8, sleep_s=0.4, marker_dir=sys.argv[2])
    Sweep(sp.point, base, grid={"seed": list(range(8))}, folder=sys.argv[1],
          code_version=sys.argv[3]).run(max_workers=2, progress=False)
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


@pytest.mark.skipif(sys.platform != "linux", reason="uses /proc to see workers exit")
def test_sigkill_halfway_then_resume_loses_nothing(tmp_path):
    folder, calls = tmp_path / "sweep", tmp_path / "calls"
    calls.mkdir()
    script = tmp_path / "run_sweep.py"
    script.write_text(KILL_SCRIPT)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(TESTS), str(paths.ROOT)])}
    proc = subprocess.Popen([sys.executable, str(script), str(folder), str(calls), PIN],
                            cwd=paths.ROOT, env=env)
    try:
        deadline = time.monotonic() + 60
        while len(record_files(folder)) < 3:
            assert proc.poll() is None, "the sweep ended before it could be killed"
            assert time.monotonic() < deadline, "no results appeared"
            time.sleep(0.05)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait()
    # The driver is gone; its pool workers notice and exit instead of lingering.
    worker_pids = {int(m.split("-")[1]) for m in markers(calls)}
    deadline = time.monotonic() + 20
    while any(_alive(p) for p in worker_pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not any(_alive(p) for p in worker_pids), "orphaned workers kept running"

    # Only complete records on disk (temporary files, if any, are hidden and ignored).
    files = record_files(folder)
    assert 3 <= len(files) < 8
    for p in files:
        assert json.loads(p.read_text())["status"] == "ok"
    s = Sweep(sp.point, sp.PointConfig(n=8, sleep_s=0.4, marker_dir=str(calls)),
              grid={"seed": list(range(8))}, folder=folder, code_version=PIN)
    missing = s.todo()
    assert len(missing) == 8 - len(files)
    before = set(markers(calls))
    df = s.run(max_workers=2, progress=False)
    new = set(markers(calls)) - before
    assert sorted(int(m.split("-")[0]) for m in new) == sorted(missing)
    assert list(df["status"]) == ["ok"] * 8
    assert len(record_files(folder)) == 8


def test_dask_local_cluster_gives_the_same_results_as_the_local_pool(tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    # Dask worker processes import the point function's module by name.
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [str(TESTS), str(paths.ROOT), os.environ.get("PYTHONPATH", "")]))
    grid = {"seed": [0, 1, 2, 3, 4], "scale": [1.0, 3.0]}
    base = sp.PointConfig(n=20, fail_seeds=(4,))
    local = Sweep(sp.point, base, grid=grid, folder=tmp_path / "local", code_version=PIN).run(
        max_workers=2, progress=False)

    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                     dashboard_address=None, silence_logs=50) as cluster:
        on_cluster = Sweep(sp.point, base, grid=grid, folder=tmp_path / "dask", code_version=PIN)
        df = on_cluster.run(cluster, progress=False)
        assert df.attrs["run"]["written_by_driver"] == 0  # shared disk: the workers wrote
        again = on_cluster.run(cluster.scheduler_address, progress=False).attrs["run"]
        assert (again["cached"], again["failed"]) == (8, 2)  # only the failures rerun
        # A point that kills its Dask worker is recorded (KilledWorker); the others finish.
        crashing = Sweep(sp.point, sp.PointConfig(n=5, crash_seeds=(1,), sleep_s=0.2),
                         grid={"seed": [0, 1, 2]}, folder=tmp_path / "crash", code_version=PIN)
        crashed = crashing.run(cluster, progress=False)
        assert list(crashed["status"]) == ["ok", "failed", "ok"]
        assert crashed["error_type"][1] == "KilledWorker"

    keep = [c for c in local.columns if c not in VOLATILE | {"wall_s", "host"}]
    assert df[keep].equals(local[keep])
    assert list(df["status"]).count("failed") == 2
    assert set(df["pid"].dropna()) & {os.getpid()} == set()

    # A cluster spec, with the driver doing all the writing (a worker without the disk).
    spec = {"kind": "local", "n_workers": 1, "processes": False, "dashboard_address": None}
    remote = Sweep(sp.point, base, grid=grid, folder=tmp_path / "spec", code_version=PIN)
    df2 = remote.run(spec, worker_writes=False, progress=False)
    assert df2.attrs["run"]["written_by_driver"] == 10
    assert df2[keep].equals(local[keep])
    rec = json.loads(remote.path(0).read_text())
    assert rec["executor"].startswith("dask")


def test_pool_workers_run_points_single_threaded(tmp_path):
    torch = pytest.importorskip("torch")
    s = Sweep(sp.torch_threads_point, sp.PointConfig(), grid={"seed": [0]}, folder=tmp_path / "a",
              code_version=PIN)
    df = s.run(max_workers=1, progress=False)
    assert (df["torch_threads"][0], df["omp_num_threads"][0]) == (1, "1")
    previous = torch.get_num_threads()
    s = Sweep(sp.torch_threads_point, sp.PointConfig(), grid={"seed": [0]}, folder=tmp_path / "b")
    df = s.run("serial", threads_per_worker=2, progress=False)
    assert df["torch_threads"][0] == 2
    assert torch.get_num_threads() == previous  # the driver's setting is restored


def test_executor_and_function_checks(tmp_path):
    s = Sweep(sp.point, sp.PointConfig(), grid={"seed": [0]}, folder=tmp_path / "s")
    for bad in ("locl", 3, None):
        with pytest.raises(ValueError, match="is not supported: use 'local', 'serial'"):
            s.run(bad, progress=False)
    import functools

    with pytest.raises(ValueError, match="plain function"):
        Sweep(functools.partial(sp.point), sp.PointConfig(), grid={"seed": [0]}, name="p")
    np = pytest.importorskip("numpy")
    s = Sweep(sp.point, sp.PointConfig(), grid={"scale": np.linspace(0.5, 1.0, 2)},
              folder=tmp_path / "s")
    assert [type(c.scale) for c in s.configs] == [float, float]
    assert not (tmp_path / "s").exists()


def test_summarize_gives_mean_and_spread_over_seeds(tmp_path):
    s = Sweep(sp.point, sp.PointConfig(n=6, fail_seeds=(2,)),
              grid={"scale": [1.0, 2.0], "seed": [0, 1, 2]}, folder=tmp_path)
    df = s.run("serial", progress=False)
    assert df.attrs["swept"] == ["scale", "seed"]
    summary = sweeps.summarize(df)
    assert list(summary["scale"]) == [1.0, 2.0]
    assert list(summary["n_ok"]) == [2, 2] and list(summary["n_failed"]) == [1, 1]
    ok = df[(df["scale"] == 2.0) & (df["status"] == "ok")]["frobenius"]
    row = summary[summary["scale"] == 2.0].iloc[0]
    assert row["frobenius_mean"] == pytest.approx(ok.mean())
    assert row["frobenius_std"] == pytest.approx(ok.std(ddof=1))
    assert row["frobenius_max"] == ok.max()
    # Same seeds, twice the scale: twice the norm.
    assert row["frobenius_mean"] == pytest.approx(2 * summary["frobenius_mean"][0])
    assert "label_mean" not in summary  # strings are not averaged
    whole = sweeps.summarize(df, ["seed", "scale"], metrics=["spectral_radius"])
    assert len(whole) == 1 and whole["n_ok"][0] == 4
    with pytest.raises(ValueError, match=r"columns \['nope'\] are not in the table"):
        sweeps.summarize(df, metrics=["nope"])


def test_failures_are_summarized_in_a_warning(tmp_path, caplog):
    s = Sweep(sp.point, sp.PointConfig(n=5, fail_seeds=(0, 2)), grid={"seed": [0, 1, 2]},
              folder=tmp_path)
    with caplog.at_level("WARNING", logger="tigrillo_lib.infra.sweeps"):
        s.run("serial", progress=False)
    assert "2 of 3 point(s) failed" in caplog.text
    assert "RuntimeError: seed 0 is configured to fail" in caplog.text


@pytest.mark.timeout(120)  # a regression hangs
@pytest.mark.skipif(not hasattr(__import__("fcntl"), "F_SETPIPE_SZ"), reason="Linux pipes")
def test_many_points_do_not_stall_the_pool(tmp_path, monkeypatch):
    """Workers announce each point they start through a pipe (to blame crashes exactly); an
    undrained pipe deadlocked the pool once more announcements than it holds were made
    (64 KiB, about 1700 points). Here the pipe holds one page, about 100 announcements."""
    import fcntl

    def small_queue(ctx):
        queue = ctx.SimpleQueue()
        fcntl.fcntl(queue._writer.fileno(), fcntl.F_SETPIPE_SZ, 4096)
        return queue

    monkeypatch.setattr(sweeps, "_started_queue", small_queue)
    s = Sweep(sp.point, sp.PointConfig(n=1), grid={"seed": list(range(250))}, folder=tmp_path,
              code_version=PIN)
    df = s.run(max_workers=2, progress=False)
    assert df.attrs["run"]["ok"] == 250
