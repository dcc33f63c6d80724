"""The sweep runner: one point function over a grid of configs, on this machine or a Dask cluster.

An ablation is a *point function* ``fn(config) -> dict[str, float | int | str | bool]``
(train and test one controller for one config and seed, return its metrics) run over many
configs. ``fn`` must be a module-level function (workers import it by name) and ``config``
a frozen dataclass; all randomness of a point must come from its config (e.g. a ``seed``
field), so that a point's result is a function of its config and the code alone::

    sweep = Sweep(run_closed_loop, LoopConfig(),
                  grid={"reservoir.n_populations": [50, 100, 300], "alpha": [10, 50], "seed": [0, 1, 2]})
    df = sweep.run()                          # local process pool, one worker per core
    df = sweep.run("tcp://scheduler:8786")    # or a Dask cluster (address, Client, cluster, spec)

The grid is a Cartesian product over fields of the base config (``points=[{...}, ...]``
gives an explicit list instead); dotted names reach into nested config dataclasses. Every
point is built with ``dataclasses.replace`` (so the config's own validation runs) before any
work starts.

Results. Each point is content-addressed: ``key = cache.config_hash`` of its config, the
point function's name and the version of what it runs: the ``VERSION`` of the point
function's module (a :func:`tigrillo_lib.infra.cache.family`, which holds the versions of what
the module runs), never the bytes of its source, so a docstring edit or a move keeps the
results and a version bump recomputes them. ``Sweep(..., code_version="...")`` pins it
instead (a function whose module has no ``VERSION`` needs it). Its record is one JSON
file ``<folder>/<key>.json`` (default folder ``data/results/sweeps/<name>/``) holding the
config, the grid values, ``status``
(``"ok"``/``"failed"``), the metrics, or the error's type, message and traceback, timing,
host, pid and versions. Non-finite floats are stored as ``{"__float__": "nan"}`` so the files
stay strict JSON; :func:`read_record` decodes them. A rerun computes only points whose record
is missing or failed (``retry_failed=False`` keeps failures, ``force=True`` or
``TIGRILLO_FORCE=1`` recomputes all). A point that raises is recorded as failed and the sweep
goes on. Results come back as a tidy :class:`pandas.DataFrame`: one row per point, the swept
fields first, then every other config field (dotted), ``status``, the metrics, and
``error_type``, ``error_message``, ``wall_s``, ``host``, ``key``; :func:`summarize` gives
each metric's mean and spread over seeds, :func:`read_sweep` the table of a whole folder
(results made elsewhere, older code versions).

Crash safety. Records are written atomically (temporary file, then rename), by the worker
when it sees the driver's sweep folder (the driver leaves a hidden marker file there for the
run, so a node-local copy of the same path does not count), and always verified by the
driver, which writes the record itself when the file is absent or differs; so a Dask worker
on a host that cannot see the driver's disk works (it creates nothing, it returns the
record). A sweep killed at
any moment loses only the points in flight; temporary files it leaves are ignored and
removed by a later run once older than a minute. Local pool workers exit by themselves when
the driver dies. A worker process that dies (segfault, out of memory) breaks a local pool:
the points that were running are rerun one at a time, and the one that kills its worker again
is recorded as failed with ``error_type`` ``"WorkerCrashed"``; the rest go on. With
``timeout_s`` (local pool) a point running longer has its worker killed and is recorded as
``"PointTimeout"``, so one hanging point cannot stall a sweep. On Dask a point
whose workers keep dying is recorded with the scheduler's ``KilledWorker``. An interrupt
(Ctrl-C, a notebook's stop button) stops the run at once and keeps every finished record;
run again to resume.

Executors (``Sweep.run(executor=...)``):

- ``"local"`` (default): :class:`concurrent.futures.ProcessPoolExecutor` with the
  ``forkserver`` start method (``spawn`` where there is none), ``max_workers`` defaulting to
  the cores this process may use. Each worker runs with ``threads_per_worker`` threads
  (default 1): ``OMP_NUM_THREADS``/``MKL_NUM_THREADS``/``OPENBLAS_NUM_THREADS`` are set in the
  worker before the point function's module is imported and ``torch.set_num_threads`` is
  called before each point if torch is imported, so N workers do not oversubscribe N cores.
  Scripts using it need the usual ``if __name__ == "__main__":`` guard; functions defined
  in a notebook cannot be sent to worker processes (use ``"serial"`` or Dask).
- ``"serial"``: in this process, one point after another (debugging, tiny sweeps);
  torch's thread count is set to ``threads_per_worker`` for the run and restored.
- a Dask scheduler address (``"tcp://host:port"``, or ``"host:port"``): checked with a TCP
  connect within ``connect_timeout_s`` before anything runs (:class:`SchedulerUnreachable`);
  on Dask, ``threads_per_worker`` sets torch's threads per point; BLAS/OpenMP threads are the
  workers' environment (Dask's nanny sets ``OMP_NUM_THREADS=1`` and friends by default), and
  a worker with several threads runs several points at once;
- a :class:`distributed.Client` (used, not closed), a cluster object with
  ``scheduler_address`` (e.g. ``LocalCluster``, ``dask_jobqueue.SLURMCluster``; a client is
  opened and closed, the cluster is left running);
- a spec dict ``{"kind": "local" | "slurm" | "pbs" | "sge" | "lsf" | "htcondor" | "moab" |
  "oar", **cluster_kwargs}``, with optional ``"jobs"`` (``cluster.scale(jobs=...)``) or
  ``"adapt"`` (``cluster.adapt(**adapt)``): the cluster is created for the run and closed
  after. The batch-system kinds need ``dask-jobqueue`` (not a dependency; imported only then).

  With Dask, the scheduler and the workers need the driver's environment: the point
  function's module and the config class must be importable there (Dask unpickles the tasks
  on the scheduler too). An error of that kind is recorded per point, not raised.

Workers must run the code the keys name: each worker reads the point function's module
``VERSION`` as it imported it, and a point is recorded as failed (``"CodeVersionMismatch"``)
when that differs from the sweep's. This catches cluster nodes with another release and
long-lived Dask workers still holding modules imported before a version bump
(``client.restart()`` them). With a pinned ``code_version`` there is no check; the record still
stores the worker's actual version.
Two drivers running the same sweep at once would compute shared points twice (no lock).
"""

from __future__ import annotations

import collections
import concurrent.futures as cf
import dataclasses
import functools
import importlib.metadata
import inspect
import itertools
import json
import logging
import math
import multiprocessing as mp
import os
import platform
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any
from urllib.parse import urlsplit

from tigrillo_lib.infra import cache, paths
from tigrillo_lib.infra.io import write_json

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

log = logging.getLogger(__name__)

#: Bumped when the layout of a record file changes.
RECORD_SCHEMA = 1
#: Types a metric value may have (numpy scalars are converted with ``.item()``).
METRIC_TYPES = (bool, int, float, str)
#: Temporary files older than this (seconds) are leftovers of a killed run and are removed.
STALE_TMP_S = 60.0
#: Driver marker files older than this (seconds) are removed (a run that old, if still going,
#: then has the driver write its records, which is always correct).
STALE_MARKER_S = 86400.0
#: Batch-system cluster classes of ``dask_jobqueue`` by spec ``kind``.
JOBQUEUE_KINDS = {
    "slurm": "SLURMCluster",
    "pbs": "PBSCluster",
    "sge": "SGECluster",
    "lsf": "LSFCluster",
    "htcondor": "HTCondorCluster",
    "moab": "MoabCluster",
    "oar": "OARCluster",
}
CLUSTER_KINDS = ("local", *JOBQUEUE_KINDS)
_META_COLUMNS = ("status", "error_type", "error_message", "wall_s", "host", "key")
_THREAD_ENV = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")


class SchedulerUnreachable(ConnectionError):
    """The Dask scheduler given to :meth:`Sweep.run` could not be reached."""


# --------------------------------------------------------------------------------------------
# Grid expansion


def config_fields(config: Any) -> list[str]:
    """Every field name of the dataclass ``config``, nested ones dotted (``"reservoir.n"``)."""
    names = []
    for f in dataclasses.fields(config):
        names.append(f.name)
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            names.extend(f"{f.name}.{sub}" for sub in config_fields(value))
    return names


def _replace(config: Any, overrides: Mapping[str, Any]) -> Any:
    """``dataclasses.replace`` with dotted names for fields of nested dataclasses."""
    direct: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for name, value in overrides.items():
        head, _, rest = name.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            direct[name] = value
    for head, sub in nested.items():
        if head in direct:
            raise ValueError(f"grid sets both {head!r} and its fields {sorted(sub)}; pick one")
        direct[head] = _replace(getattr(config, head), sub)
    return dataclasses.replace(config, **direct)


def _plain(value: Any) -> Any:
    """numpy scalars (e.g. from ``np.linspace``) as Python numbers, so configs hold plain values."""
    if hasattr(value, "item") and getattr(value, "ndim", None) == 0:
        return value.item()
    return value


def _check_base(base_config: Any) -> None:
    if not dataclasses.is_dataclass(base_config) or isinstance(base_config, type):
        raise ValueError(
            f"base_config must be a frozen dataclass instance, got {type(base_config).__name__}"
        )
    if not type(base_config).__dataclass_params__.frozen:
        raise ValueError(
            f"base_config must be a frozen dataclass (@dataclass(frozen=True)); "
            f"{type(base_config).__name__} is mutable"
        )


def _check_names(base_config: Any, names: Iterable[str]) -> None:
    allowed = config_fields(base_config)
    unknown = [n for n in names if n not in allowed]
    if unknown:
        raise ValueError(
            f"unknown grid field(s) {unknown} for {type(base_config).__name__}; "
            f"allowed fields: {allowed}"
        )


def expand_grid(
    base_config: Any,
    grid: Mapping[str, Iterable[Any]] | None = None,
    points: Sequence[Mapping[str, Any]] | None = None,
) -> list[tuple[dict[str, Any], Any]]:
    """The sweep's points as ``(overrides, config)`` pairs, every config built and validated.

    ``grid`` maps field names to value lists and expands to their Cartesian product (the
    last field varies fastest); ``points`` is an explicit list of override dicts. Exactly
    one of them is given. Raises ``ValueError`` for an empty grid, an empty value list, an
    unknown field, a value the config rejects, or two points with the same config.
    """
    _check_base(base_config)
    if (grid is None) == (points is None):
        raise ValueError("give exactly one of grid={field: [values]} or points=[{field: value}]")
    if grid is not None:
        if not isinstance(grid, Mapping):
            raise ValueError(f"grid must be a mapping field -> values, got {type(grid).__name__}")
        if not grid:
            raise ValueError("grid is empty: give at least one field with a list of values")
        _check_names(base_config, grid)
        values = {}
        for name, vals in grid.items():
            if isinstance(vals, str | bytes) or not isinstance(vals, Iterable):
                raise ValueError(
                    f"grid[{name!r}] must be a list of values, got {type(vals).__name__} {vals!r}"
                )
            values[name] = [_plain(v) for v in vals]
            if not values[name]:
                raise ValueError(f"grid[{name!r}] is an empty list of values")
        overrides = [dict(zip(values, combo, strict=True))
                     for combo in itertools.product(*values.values())]
    else:
        if isinstance(points, Mapping) or not isinstance(points, Sequence) or not points:
            raise ValueError("points must be a non-empty list of {field: value} dicts")
        for i, p in enumerate(points):
            if not isinstance(p, Mapping):
                raise ValueError(f"points[{i}] must be a dict of field -> value, got {p!r}")
            _check_names(base_config, p)
        overrides = [{k: _plain(v) for k, v in p.items()} for p in points]
    out = []
    for i, ov in enumerate(overrides):
        try:
            config = _replace(base_config, ov)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"sweep point {i} {ov}: {exc}") from exc
        out.append((ov, config))
    return out


# --------------------------------------------------------------------------------------------
# Records: strict JSON with non-finite floats tagged


def _encode(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return {"__float__": repr(obj)}  # 'nan', 'inf', '-inf'
    if isinstance(obj, Mapping):
        return {str(k): _encode(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_encode(v) for v in obj]
    return obj


def _strict(record: dict[str, Any]) -> dict[str, Any]:
    """``record`` as strict JSON types (non-finite floats tagged, unknown objects as str)."""
    return json.loads(json.dumps(_encode(record), default=str, allow_nan=False))


def _decode(obj: Any) -> Any:
    if isinstance(obj, dict):
        if set(obj) == {"__float__"}:
            return float(obj["__float__"])
        return {k: _decode(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_decode(v) for v in obj]
    return obj


def read_record(path: str | os.PathLike) -> dict[str, Any] | None:
    """The record in ``path`` (non-finite floats restored), or ``None`` if absent or unreadable."""
    try:
        with open(path) as fh:
            record = json.load(fh)
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        log.warning("ignoring unreadable sweep record %s: %s", path, exc)
        return None
    if not isinstance(record, dict) or "status" not in record or "key" not in record:
        log.warning("ignoring %s: not a sweep record", path)
        return None
    return _decode(record)


def _is_record_file(p: Path) -> bool:
    return p.suffix == ".json" and not p.name.startswith(".")


def _clean_stale_tmp(folder: Path, older_than_s: float = STALE_TMP_S,
                     marker_older_than_s: float = STALE_MARKER_S) -> list[Path]:
    """Remove temporary files of interrupted writes (``.<name>.*.tmp``) and driver markers
    (``.driver-*``) of killed runs, older than their limits."""
    removed = []
    if not folder.is_dir():
        return removed
    now = time.time()
    for pattern, limit in ((".*.tmp", older_than_s), (".driver-*", marker_older_than_s)):
        for p in folder.glob(pattern):
            try:
                if now - p.stat().st_mtime > limit:
                    p.unlink()
                    removed.append(p)
            except FileNotFoundError:
                pass
    return removed


@functools.cache
def _package_version() -> str:
    try:  # the installed distribution (also when the package is imported as a namespace)
        return importlib.metadata.version("tigrillo_lib")
    except importlib.metadata.PackageNotFoundError:
        return str(getattr(sys.modules.get("tigrillo_lib"), "__version__", "unknown"))


def _versions() -> dict[str, str]:
    out = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "tigrillo_lib": _package_version(),
    }
    for mod in ("numpy", "torch", "mujoco", "dm_control", "dask", "distributed"):
        m = sys.modules.get(mod)
        if m is not None and hasattr(m, "__version__"):
            out[mod] = str(m.__version__)
    return out


def _utc_now() -> str:
    return datetime.now(UTC).isoformat(timespec="milliseconds")


def _check_metrics(metrics: Any) -> dict[str, bool | int | float | str]:
    if not isinstance(metrics, Mapping):
        raise TypeError(
            f"the point function must return a dict of metrics, got {type(metrics).__name__}"
        )
    out = {}
    for name, value in metrics.items():
        if not isinstance(name, str) or not name:
            raise TypeError(f"metric names must be non-empty strings, got {name!r}")
        if hasattr(value, "item") and getattr(value, "ndim", None) == 0:
            value = value.item()  # numpy / torch scalar
        if not isinstance(value, METRIC_TYPES):
            raise TypeError(
                f"metric {name!r} has type {type(value).__name__}; allowed: "
                f"{[t.__name__ for t in METRIC_TYPES]}"
            )
        out[name] = value
    return out


# --------------------------------------------------------------------------------------------
# Running one point (in a worker process, a Dask worker, or in-process)

# Set in local pool workers by ``_init_local_worker``.
_STARTED_QUEUE: Any = None


@dataclasses.dataclass(frozen=True)
class _Task:
    """What a worker needs to run one point (picklable)."""

    index: int
    key: str
    fn: Callable[[Any], Mapping[str, Any]]
    config: Any
    overrides: dict[str, Any]
    sweep: str
    folder: str
    code_version: str
    check_code: bool
    threads: int | None
    worker_writes: bool | None  # None: write when the driver's folder is visible here
    executor: str
    marker: str | None = None  # the driver's marker file in the folder, proof it is visible
    inputs_fn: Callable[[Any], Mapping[str, str]] | None = None  # Sweep(inputs=...)
    inputs: Mapping[str, str] | None = None  # its value for this point on the driver


def _set_torch_threads(threads: int | None) -> int | None:
    """Set torch's intra-op threads if torch is imported; return the previous value."""
    torch = sys.modules.get("torch")
    if torch is None or threads is None:
        return None
    previous = torch.get_num_threads()
    if previous != threads:
        torch.set_num_threads(threads)
    return previous


def execute_point(task: _Task) -> dict[str, Any]:
    """Run ``task.fn(task.config)`` and return its record (never raises for a failing point).

    Where the sweep folder is visible (and ``worker_writes`` allows) the record is also
    written there, atomically; the driver verifies it either way.
    """
    if _STARTED_QUEUE is not None:
        _STARTED_QUEUE.put((task.key, os.getpid()))
    _set_torch_threads(task.threads)
    record: dict[str, Any] = {**_record_head(task, socket.gethostname(), os.getpid()),
                              "started_utc": _utc_now()}
    t0 = time.perf_counter()
    try:
        here = _fn_version(task.fn, strict=task.check_code)
        if task.check_code and here != task.code_version:
            raise _CodeVersionMismatch(
                f"this worker ({record['host']}, pid {record['pid']}) runs tigrillo_lib code "
                f"version {here}, the sweep's keys use {task.code_version}: the package was "
                f"edited or differs between driver and workers. Restart the driver (kernel) "
                f"and the Dask workers on the same code, then rerun"
            )
        if task.inputs_fn is not None:
            here_inputs = _check_inputs(task.inputs_fn, task.config)
            if here_inputs != dict(task.inputs or {}):
                raise _InputsMismatch(
                    f"this worker ({record['host']}, pid {record['pid']}) sees inputs "
                    f"{here_inputs}, the sweep's keys use {dict(task.inputs or {})}: a data file "
                    f"the point reads differs between driver and worker (or changed during the "
                    f"run). Put the same files on every host, then rerun")
        metrics = _check_metrics(task.fn(task.config))
    except Exception as exc:  # a failing point is a result, not a crash of the sweep
        record.update(status="failed", metrics={}, error={
            "type": type(exc).__name__.lstrip("_"),
            "message": str(exc),
            "traceback": traceback.format_exc(),
        })
    else:
        # The JSON file sorts keys; metric_order keeps the point function's column order.
        record.update(status="ok", metrics=metrics, metric_order=list(metrics), error=None)
    record["wall_s"] = time.perf_counter() - t0
    record["finished_utc"] = _utc_now()
    # After the point: the modules it imported (torch, mujoco, ...) are listed too.
    record["versions"] = {**_versions(), "code_version": _fn_version(task.fn, strict=False)}
    record = _strict(record)
    folder = Path(task.folder)
    visible = folder.is_dir() and (task.marker is None or (folder / task.marker).exists())
    if task.worker_writes is not False and visible:
        try:
            write_json(folder / f"{task.key}.json", record)
        except (OSError, ValueError) as exc:  # the driver writes it then
            log.warning("worker could not write %s: %s", task.key, exc)
    return record


class _CodeVersionMismatch(RuntimeError):
    pass


def _record_head(task: _Task, host: str | None, pid: int | None) -> dict[str, Any]:
    """What every record of ``task`` says of the point: its key, sweep, function, config,
    where it ran (``host``, ``pid``; None for a record the driver makes) and its version."""
    return {
        "schema": RECORD_SCHEMA,
        "key": task.key,
        "sweep": task.sweep,
        "fn": _fn_name(task.fn),
        "config_type": f"{type(task.config).__module__}.{type(task.config).__qualname__}",
        "config": cache.to_jsonable(task.config),
        "overrides": cache.to_jsonable(task.overrides),
        "host": host,
        "pid": pid,
        "executor": task.executor,
        "code_version_key": task.code_version,
        "inputs": None if task.inputs is None else dict(task.inputs),
    }


def _crash_record(task: _Task, error_type: str, message: str) -> dict[str, Any]:
    """The record of a point whose worker died (made by the driver)."""
    now = _utc_now()
    return _strict({
        **_record_head(task, None, None),
        "versions": _versions(),
        "started_utc": None,
        "status": "failed",
        "metrics": {},
        "error": {"type": error_type, "message": message, "traceback": None},
        "wall_s": None,
        "finished_utc": now,
    })


class _InputsMismatch(RuntimeError):
    pass


def _check_inputs(inputs_fn: Callable[[Any], Mapping[str, str]], config: Any) -> dict[str, str]:
    got = inputs_fn(config)
    if not isinstance(got, Mapping) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in got.items()):
        raise ValueError(f"Sweep inputs function {_fn_name(inputs_fn)} returned {got!r} for "
                         f"{config!r}; allowed: a mapping of str names to str fingerprints")
    return dict(sorted(got.items()))


def _fn_name(fn: Callable) -> str:
    return f"{getattr(fn, '__module__', '?')}:{getattr(fn, '__qualname__', repr(fn))}"


def _fn_version(fn: Callable, strict: bool = True) -> str:
    """The ``VERSION`` of the module defining ``fn`` (its result family), as canonical JSON.
    A module without one: ``ValueError`` (``strict``) or ``"none"``."""
    module = sys.modules.get(getattr(fn, "__module__", "") or "")
    version = getattr(module, "VERSION", None)
    if version is None:
        if not strict:
            return "none"
        raise ValueError(f"point function {_fn_name(fn)}: its module has no VERSION "
                         f"(tigrillo_lib.infra.cache.family); define one beside it, or pass "
                         f"Sweep(..., code_version='...')")
    return json.dumps(dict(version), sort_keys=True)


# --------------------------------------------------------------------------------------------
# Executors


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # macOS, Windows
        return os.cpu_count() or 1


def _watch_driver(lifeline: Any) -> None:
    """Exit this worker when the driver dies: its end of ``lifeline`` closes (EOF)."""
    try:
        lifeline.recv()
    except (EOFError, OSError):
        pass
    os._exit(70)


def _init_local_worker(threads: int | None, started_queue: Any, lifeline: Any) -> None:
    global _STARTED_QUEUE
    _STARTED_QUEUE = started_queue
    if threads is not None:
        for var in _THREAD_ENV:
            os.environ[var] = str(threads)
    # Not the parent pid: forkserver workers hold the forkserver alive, so it outlives the
    # driver. The lifeline's write end exists only in the driver.
    threading.Thread(target=_watch_driver, args=(lifeline,), daemon=True).start()


def _start_method() -> str:
    return "forkserver" if "forkserver" in mp.get_all_start_methods() else "spawn"


def _check_importable(obj: Any, what: str) -> None:
    """Fail early when worker processes could not import ``obj`` by name."""
    module = getattr(obj, "__module__", None)
    qualname = getattr(obj, "__qualname__", "")
    if "<locals>" in qualname or "<lambda>" in qualname:
        raise ValueError(
            f"{what} {qualname!r} must be defined at module level so worker processes can "
            f"import it (use executor='serial' to run it in this process)"
        )
    main = sys.modules.get("__main__")
    if module == "__main__" and not getattr(main, "__file__", None):
        raise ValueError(
            f"{what} {qualname!r} is defined in an interactive session (notebook); worker "
            f"processes cannot import it. Move it into a module, or use executor='serial' "
            f"or a Dask executor (which sends it by value)"
        )


def _run_serial(tasks: list[_Task], on_record: Callable[[_Task, dict], None]) -> None:
    threads = tasks[0].threads if tasks else None
    previous = _set_torch_threads(threads)
    try:
        for task in tasks:
            on_record(task, execute_point(task))
    finally:
        _set_torch_threads(previous)


def _started_queue(ctx: Any) -> Any:
    """The pipe through which pool workers announce the points they start."""
    return ctx.SimpleQueue()


def _run_local(
    tasks: list[_Task], max_workers: int, on_record: Callable[[_Task, dict], None],
    timeout_s: float | None = None,
) -> None:
    """A process pool; a point over ``timeout_s`` has its worker killed and is recorded as
    ``PointTimeout``; after an unexplained worker death the points in flight rerun alone."""
    ctx = mp.get_context(_start_method())
    threads = tasks[0].threads if tasks else None
    lifelines: list[Any] = []

    def make_pool(n: int) -> tuple[cf.ProcessPoolExecutor, Any]:
        started = _started_queue(ctx)
        reader, writer = ctx.Pipe(duplex=False)
        lifelines.extend((reader, writer))  # closed when the run ends
        pool = cf.ProcessPoolExecutor(max_workers=n, mp_context=ctx,
                                      initializer=_init_local_worker,
                                      initargs=(threads, started, reader))
        return pool, started

    pending, suspects = list(tasks), []
    try:
        while pending or suspects:
            if suspects:  # isolate: a crash now is this point's own
                _local_round([suspects.pop(0)], 1, make_pool, on_record, timeout_s, alone=True)
            else:
                batch, pending = pending, []
                left, suspect = _local_round(batch, max_workers, make_pool, on_record,
                                             timeout_s, alone=False)
                pending += left
                suspects += suspect
    finally:
        for conn in lifelines:
            conn.close()


#: How often (seconds) the driver looks for points over their timeout.
_POLL_S = 0.25


def _local_round(batch: list[_Task], max_workers: int, make_pool: Callable,
                 on_record: Callable[[_Task, dict], None], timeout_s: float | None, *,
                 alone: bool) -> tuple[list[_Task], list[_Task]]:
    """Run ``batch`` in one pool until it finishes or breaks.

    Returns ``(to_rerun, suspects)``: after a break caused by a timeout kill the other
    unfinished points are innocent (to rerun); after an unexplained break the points that
    had started are suspects (to rerun alone), or all unfinished points if none had. With
    ``alone`` (one point), a break is that point's crash and is recorded.
    """
    pool, started = make_pool(min(max_workers, len(batch)))
    futures = {pool.submit(execute_point, t): t for t in batch}
    done: set[str] = set()
    seen: dict[str, tuple[int, float]] = {}  # key -> (worker pid, when first seen running)
    timed_out: set[str] = set()
    broken = False

    def finish(task: _Task, record: dict) -> None:
        done.add(task.key)
        on_record(task, record)

    try:
        not_done = set(futures)
        while not_done and not broken:
            finished, not_done = cf.wait(not_done, timeout=_POLL_S if timeout_s else None,
                                         return_when=cf.FIRST_COMPLETED)
            _drain(started, seen)
            for fut in finished:
                task = futures[fut]
                try:
                    finish(task, fut.result())
                except cf.process.BrokenProcessPool:
                    broken = True
                except Exception as exc:  # e.g. the task or its result would not pickle
                    finish(task, _crash_record(task, type(exc).__name__, str(exc)))
            if timeout_s and not broken:
                now = time.monotonic()
                for key, (pid, t0) in seen.items():
                    if key not in done and key not in timed_out and now - t0 > timeout_s:
                        timed_out.add(key)
                        _kill(pid)
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    to_rerun: list[_Task] = []
    suspects: list[_Task] = []
    if broken:
        _drain(started, seen)
        left = []
        for fut, task in futures.items():
            if task.key in done:
                continue
            exc = fut.exception() if fut.done() else None
            if fut.done() and not isinstance(exc, cf.process.BrokenProcessPool):
                finish(task, fut.result() if exc is None  # made it back before the break
                       else _crash_record(task, type(exc).__name__, str(exc)))
            elif task.key in timed_out:
                finish(task, _crash_record(
                    task, "PointTimeout", f"the point ran longer than timeout_s={timeout_s} s; "
                    f"its worker process was killed"))
            else:
                left.append(task)
        if alone:
            for task in left:
                finish(task, _crash_record(task, "WorkerCrashed",
                                           "the worker process died while running this point "
                                           "(alone), e.g. a segfault or out of memory"))
        elif timed_out:
            to_rerun = left  # the break is explained: the others were innocent
        else:
            running = [t for t in left if t.key in seen]
            # No point had started (the worker died before running one): isolate them all,
            # so that the loop ends whatever the cause.
            suspects = running or left
            to_rerun = [t for t in left if running and t not in running]
            log.warning("a worker process died; rerunning %d point(s) that were running, "
                        "one at a time", len(suspects))
    pool.shutdown(wait=True, cancel_futures=True)
    return to_rerun, suspects


def _kill(pid: int) -> None:
    try:
        os.kill(pid, getattr(signal, "SIGKILL", signal.SIGTERM))
    except ProcessLookupError:
        pass


def _drain(started: Any, into: dict[str, tuple[int, float]]) -> None:
    """Workers announce each point they start (key, pid); note when the driver saw it, and
    keep the pipe from filling."""
    while not started.empty():
        key, pid = started.get()
        into.setdefault(key, (pid, time.monotonic()))


def _parse_address(address: str) -> tuple[str, str, int | None]:
    """``(scheme, host, port)`` of a scheduler address (``tcp://host:port`` or ``host:port``)."""
    text = address if "://" in address else f"tcp://{address}"
    parts = urlsplit(text)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme in ("tcp", "tls") and (not parts.hostname or port is None):
        raise ValueError(
            f"Dask scheduler address {address!r} must look like 'tcp://host:port' "
            f"(e.g. 'tcp://10.0.0.5:8786')"
        )
    return parts.scheme, parts.hostname or "", port


def _check_reachable(address: str, timeout_s: float) -> None:
    scheme, host, port = _parse_address(address)
    if scheme not in ("tcp", "tls"):
        return  # inproc://, ws://, ...: let distributed connect
    try:
        with socket.create_connection((host, port), timeout=timeout_s):
            pass
    except OSError as exc:
        raise SchedulerUnreachable(
            f"Dask scheduler {address!r} is unreachable (no TCP connection within "
            f"{timeout_s} s: {exc}). Start one (`dask scheduler`) or check the address; "
            f"executor='local' runs on this machine"
        ) from exc


def _cluster_from_spec(spec: Mapping[str, Any]) -> Any:
    spec = dict(spec)
    kind = spec.pop("kind", None)
    jobs = spec.pop("jobs", None)
    adapt = spec.pop("adapt", None)
    if kind not in CLUSTER_KINDS:
        raise ValueError(f"cluster spec kind={kind!r} is not one of {list(CLUSTER_KINDS)}")
    if kind == "local":
        from distributed import LocalCluster

        cluster = LocalCluster(**spec)
    else:
        try:
            import dask_jobqueue
        except ImportError as exc:
            raise ImportError(
                f"cluster spec kind={kind!r} needs the package 'dask-jobqueue' "
                f"(pip install dask-jobqueue), which is not installed"
            ) from exc
        cluster = getattr(dask_jobqueue, JOBQUEUE_KINDS[kind])(**spec)
    if adapt is not None:
        cluster.adapt(**adapt)
    elif jobs is not None:
        if kind == "local":
            cluster.scale(jobs)
        else:
            cluster.scale(jobs=jobs)
    return cluster


class _DaskTarget:
    """Opens (and afterwards closes whatever it opened) a ``distributed.Client``."""

    def __init__(self, executor: Any, connect_timeout_s: float):
        self.executor = executor
        self.timeout = connect_timeout_s
        self.client = None
        self._own_client = False
        self._own_cluster = None
        self.label = "dask"

    def __enter__(self):
        from distributed import Client

        ex = self.executor
        if isinstance(ex, str):
            _check_reachable(ex, self.timeout)
            address = ex if "://" in ex else f"tcp://{ex}"
            try:
                self.client = Client(address, timeout=self.timeout)
            except Exception as exc:  # refused, timed out, or something else is listening
                raise SchedulerUnreachable(
                    f"could not connect a Dask client to {address!r} within {self.timeout} s "
                    f"({type(exc).__name__}: {exc}); is a Dask scheduler listening there?"
                ) from exc
            self._own_client = True
            self.label = f"dask:{address}"
        elif isinstance(ex, Client):
            self.client = ex
            self.label = f"dask:{ex.scheduler.address}"
        elif isinstance(ex, Mapping):
            self._own_cluster = _cluster_from_spec(ex)
            self.client = Client(self._own_cluster)
            self._own_client = True
            self.label = f"dask:{ex.get('kind')}"
        elif hasattr(ex, "scheduler_address"):
            self.client = Client(ex)
            self._own_client = True
            self.label = f"dask:{ex.scheduler_address}"
        else:
            raise ValueError(f"unsupported executor {ex!r}")
        return self

    def __exit__(self, *exc):
        if self._own_client and self.client is not None:
            self.client.close()
        if self._own_cluster is not None:
            self._own_cluster.close()


def _run_dask(
    client: Any, tasks: list[_Task], on_record: Callable[[_Task, dict], None]
) -> None:
    from distributed import as_completed

    futures = {}
    for task in tasks:
        fut = client.submit(execute_point, task, pure=False,
                            key=f"sweep-{task.sweep}-{task.key}-{os.urandom(4).hex()}")
        futures[fut] = task
    try:
        for fut in as_completed(list(futures)):
            task = futures[fut]
            try:
                record = fut.result()
            except Exception as exc:  # KilledWorker, lost worker, cancelled
                record = _crash_record(task, type(exc).__name__, f"{exc}")
            on_record(task, record)
    except BaseException:
        client.cancel(list(futures))
        raise


def _executor_kind(executor: Any) -> str:
    """``"local"``, ``"serial"`` or ``"dask"``; ``ValueError`` for anything else."""
    if isinstance(executor, str):
        if executor in ("local", "serial"):
            return executor
        if ":" in executor:
            _parse_address(executor)
            return "dask"
    elif isinstance(executor, Mapping) or hasattr(executor, "scheduler_address"):
        return "dask"
    else:
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover
            Client = ()
        if isinstance(executor, Client):
            return "dask"
    raise ValueError(
        f"executor={executor!r} is not supported: use 'local', 'serial', a Dask scheduler "
        f"address 'tcp://host:port', a distributed.Client, a cluster object or a cluster "
        f"spec dict {{'kind': one of {list(CLUSTER_KINDS)}, ...}}"
    )


# --------------------------------------------------------------------------------------------
# The sweep


class Sweep:
    """A point function over a grid of configs, with resumable content-addressed results.

    Parameters
    ----------
    fn:
        ``fn(config) -> dict[str, float | int | str | bool]``, a module-level function whose
        result depends only on ``config`` (seed included) and the code.
    base_config:
        A frozen dataclass instance; every point is ``dataclasses.replace(base_config, ...)``.
    grid:
        ``{field: [values]}``, expanded as a Cartesian product (last field fastest). Dotted
        names (``"reservoir.n_populations"``) reach into nested config dataclasses.
    points:
        Instead of ``grid``: an explicit list of ``{field: value}`` dicts.
    name:
        The sweep's name (a plain word), default ``fn.__name__``; names the default folder.
    folder:
        Where the records go; default ``paths.RESULTS / "sweeps" / name``. Relative paths are
        taken from the repository root.
    code_version:
        The version the keys use; default: the ``VERSION`` of ``fn``'s module (its
        :func:`~tigrillo_lib.infra.cache.family`, checked on every worker). A string pins it
        and turns the check off.
    inputs:
        ``inputs(config) -> {name: fingerprint}``, a module-level function naming the data
        files a point reads that its config does not hold (a gait file, say:
        :func:`tigrillo_lib.ablations.point_inputs`). The fingerprints join the point's key,
        so a rewritten file reruns its points instead of being answered from records of the
        old one; each worker computes them again and refuses a point whose files differ
        from the driver's (recorded as failed, ``InputsMismatch``).

    All points are built (running the config's own validation) and hashed here, so bad
    input raises ``ValueError`` before any work.
    """

    def __init__(
        self,
        fn: Callable[[Any], Mapping[str, Any]],
        base_config: Any,
        grid: Mapping[str, Iterable[Any]] | None = None,
        *,
        points: Sequence[Mapping[str, Any]] | None = None,
        name: str | None = None,
        folder: str | os.PathLike | None = None,
        code_version: str | None = None,
        inputs: Callable[[Any], Mapping[str, str]] | None = None,
    ):
        if not inspect.isfunction(fn):
            raise ValueError(
                f"fn must be a plain function fn(config) -> dict (module level for worker "
                f"processes), got {fn!r}; put parameters into the config, not a partial"
            )
        name = fn.__name__ if name is None else name
        if not name or not isinstance(name, str) or "/" in name or name.startswith("."):
            raise ValueError(f"sweep name must be a plain non-empty word, got {name!r}")
        self.fn = fn
        self.base_config = base_config
        self.name = name
        self.folder = (paths.RESULTS / "sweeps" / name if folder is None
                       else paths.resolve(folder))
        pairs = expand_grid(base_config, grid, points)
        self.swept = list(grid) if grid is not None else list(
            dict.fromkeys(k for ov in pairs for k in ov[0]))
        self.overrides = [ov for ov, _ in pairs]
        self.configs = [cfg for _, cfg in pairs]
        if code_version is not None and (not isinstance(code_version, str) or not code_version):
            raise ValueError(f"code_version must be None or a non-empty string, "
                             f"got {code_version!r}")
        self.code_version = _fn_version(fn) if code_version is None else code_version
        self.check_code = code_version is None
        if inputs is not None and not inspect.isfunction(inputs):
            raise ValueError(f"inputs must be None or a plain function inputs(config) -> "
                             f"{{name: fingerprint}} (module level for workers), got {inputs!r}")
        self.inputs_fn = inputs
        self.inputs = [None if inputs is None else _check_inputs(inputs, cfg)
                       for cfg in self.configs]
        fn_id = {"fn": _fn_name(fn), "code": self.code_version}
        # without inputs the key is what it always was, so existing records stay valid
        self.keys = [cache.config_hash({**fn_id, "config": cfg,
                                        **({} if ins is None else {"inputs": ins})},
)
                     for cfg, ins in zip(self.configs, self.inputs, strict=True)]
        seen: dict[str, int] = {}
        for i, k in enumerate(self.keys):
            if k in seen:
                raise ValueError(
                    f"sweep points {seen[k]} {self.overrides[seen[k]]} and {i} "
                    f"{self.overrides[i]} give the same config; remove the duplicate"
                )
            seen[k] = i

    def __len__(self) -> int:
        return len(self.configs)

    def __repr__(self) -> str:
        return (f"Sweep({_fn_name(self.fn)}, {len(self)} points over {self.swept}, "
                f"folder={str(self.folder)!r})")

    def path(self, i: int) -> Path:
        """The record file of point ``i``."""
        return self.folder / f"{self.keys[i]}.json"

    def records(self) -> list[dict[str, Any] | None]:
        """Each point's stored record (``None`` where there is none yet)."""
        out = []
        for i, key in enumerate(self.keys):
            rec = read_record(self.path(i))
            out.append(rec if rec is not None and rec.get("key") == key else None)
        return out

    def status(self) -> dict[str, int]:
        """How many points are ``ok``, ``failed`` and ``missing`` on disk."""
        counts = {"ok": 0, "failed": 0, "missing": 0}
        for rec in self.records():
            counts["missing" if rec is None else rec["status"]] += 1
        return counts

    def todo(self, *, retry_failed: bool = True, force: bool | None = None) -> list[int]:
        """Indices of the points a :meth:`run` would compute."""
        force = cache.force_requested() if force is None else force
        return [i for i, rec in enumerate(self.records())
                if force or rec is None or (retry_failed and rec["status"] != "ok")]

    def run(
        self,
        executor: Any = "local",
        *,
        max_workers: int | None = None,
        threads_per_worker: int | None = 1,
        retry_failed: bool = True,
        force: bool | None = None,
        worker_writes: bool | None = None,
        timeout_s: float | None = None,
        connect_timeout_s: float = 5.0,
        progress: bool = True,
    ) -> pd.DataFrame:
        """Compute the points that are missing (or failed) and return all results.

        ``executor``: ``"local"`` (process pool), ``"serial"``, a Dask scheduler address,
        ``distributed.Client``, cluster object or cluster spec dict (see the module doc).
        ``max_workers`` (local only) defaults to the usable cores. ``threads_per_worker``
        sets the BLAS/torch threads of each point (``None`` leaves them alone).
        ``worker_writes``: ``None`` lets a worker write the record when it sees the sweep
        folder, ``False`` leaves all writing to the driver. ``timeout_s`` (local pool only): a
        point running longer has its worker killed and is recorded as failed
        (``"PointTimeout"``; a rerun tries it again). Interrupting keeps every record
        already written; run again to resume. The executor is contacted only when some point
        needs computing.

        Returns :meth:`results`; ``df.attrs["run"]`` holds the run's counts and wall time.
        """
        if max_workers is not None and (not isinstance(max_workers, int) or max_workers < 1):
            raise ValueError(f"max_workers must be an integer >= 1, got {max_workers!r}")
        if threads_per_worker is not None and (
                not isinstance(threads_per_worker, int) or threads_per_worker < 1):
            raise ValueError(
                f"threads_per_worker must be None or an integer >= 1, got {threads_per_worker!r}")
        if connect_timeout_s <= 0:
            raise ValueError(f"connect_timeout_s must be > 0, got {connect_timeout_s!r}")
        kind = _executor_kind(executor)
        if timeout_s is not None:
            if not (isinstance(timeout_s, int | float) and timeout_s > 0):
                raise ValueError(f"timeout_s must be None or a number > 0, got {timeout_s!r}")
            if kind != "local":
                raise ValueError(
                    f"timeout_s needs executor='local' (a process per point can be killed); "
                    f"a point in this process or on a Dask worker cannot be stopped, got "
                    f"executor={executor!r}")
        dask = kind == "dask"
        if kind == "local":
            _check_importable(self.fn, "the point function")
            _check_importable(type(self.base_config), "the config class")
        t0 = time.perf_counter()
        todo = self.todo(retry_failed=retry_failed, force=force)
        stats = {"ok": 0, "failed": 0, "cached": len(self) - len(todo),
                 "written_by_driver": 0}
        if todo:
            if dask:
                with _DaskTarget(executor, connect_timeout_s) as target:
                    self._execute(todo, "dask", stats, threads_per_worker, worker_writes,
                                  progress, client=target.client, label=target.label)
            else:
                self._execute(todo, executor, stats, threads_per_worker, worker_writes,
                              progress, max_workers=max_workers, timeout_s=timeout_s)
        df = self.results()
        df.attrs["run"] = {**stats, "wall_s": time.perf_counter() - t0}
        return df

    def _execute(self, todo, executor, stats, threads, worker_writes, progress, *,
                 client=None, label=None, max_workers=None, timeout_s=None) -> None:
        from tqdm import tqdm  # the text bar: readable in papermill logs, no widget needed

        if executor not in ("local", "serial", "dask"):
            raise ValueError(f"executor must be 'local', 'serial' or a Dask target, got "
                             f"{executor!r}")
        self.folder.mkdir(parents=True, exist_ok=True)
        _clean_stale_tmp(self.folder)
        marker = f".driver-{socket.gethostname()}-{os.getpid()}-{os.urandom(4).hex()}"
        (self.folder / marker).write_text(f"{_utc_now()} sweep {self.name}\n")
        tasks = [_Task(index=i, key=self.keys[i], fn=self.fn, config=self.configs[i],
                       overrides=self.overrides[i], sweep=self.name, folder=str(self.folder),
                       code_version=self.code_version, check_code=self.check_code,
                       inputs_fn=self.inputs_fn, inputs=self.inputs[i],
                       threads=threads, worker_writes=worker_writes,
                       executor=label or executor, marker=marker)
                 for i in todo]
        bar = tqdm(total=len(self), initial=stats["cached"], desc=f"sweep {self.name}",
                   unit="pt", disable=not progress, dynamic_ncols=True)
        bar.set_postfix(ok=0, failed=0, cached=stats["cached"])

        errors: collections.Counter[str] = collections.Counter()

        def on_record(task: _Task, record: dict) -> None:
            if self._collect(task, record):
                stats["written_by_driver"] += 1
            stats[record["status"]] += 1
            if record["status"] == "failed":
                err = record.get("error") or {}
                first_line = (err.get("message") or "").strip().splitlines()[:1]
                errors[f"{err.get('type')}: {''.join(first_line)[:200]}"] += 1
            bar.set_postfix(ok=stats["ok"], failed=stats["failed"], cached=stats["cached"],
                            refresh=False)
            bar.update(1)

        try:
            if executor == "serial":
                _run_serial(tasks, on_record)
            elif executor == "local":
                _run_local(tasks, max_workers or _cores(), on_record, timeout_s)
            else:
                _run_dask(client, tasks, on_record)
        finally:
            bar.close()
            (self.folder / marker).unlink(missing_ok=True)
            if errors:
                common = "; ".join(f"{n} x {e}" for e, n in errors.most_common(3))
                log.warning("sweep %s: %d of %d point(s) failed in this run (%s). Their records "
                            "hold the tracebacks; a rerun retries them.", self.name,
                            sum(errors.values()), len(tasks), common)

    def _collect(self, task: _Task, record: dict) -> bool:
        """Verify the record on the driver's disk, writing it if absent or different.

        Returns True when the driver wrote it."""
        if record.get("key") != task.key:
            raise RuntimeError(f"worker returned record {record.get('key')} for {task.key}")
        path = self.folder / f"{task.key}.json"
        try:
            on_disk = json.loads(path.read_text())
        except (OSError, ValueError):
            on_disk = None
        if on_disk == json.loads(json.dumps(record)):
            return False
        write_json(path, record)
        return True

    def results(self) -> pd.DataFrame:
        """The tidy table of this sweep's points as stored now (``status`` ``"missing"``
        for points without a record)."""
        rows = []
        for i, rec in enumerate(self.records()):
            rows.append(_row(_flat_config(self.configs[i]), rec, self.keys[i]))
        return _frame(rows, list(_flat_config(self.base_config)), self.swept)


def _flat_config(config: Any, prefix: str = "") -> dict[str, Any]:
    out = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out.update(_flat_config(value, f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = value
    return out


def _flat_dict(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out = {}
    for k, v in d.items():
        if k == "__dataclass__":
            continue
        if isinstance(v, Mapping):
            out.update(_flat_dict(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _row(config_cols: dict[str, Any], rec: dict | None, key: str) -> dict[str, Any]:
    row = dict(config_cols)
    if rec is None:
        row.update(status="missing", error_type=None, error_message=None, wall_s=None,
                   host=None, key=key)
        return row
    err = rec.get("error") or {}
    metrics = rec.get("metrics") or {}
    order = [m for m in rec.get("metric_order") or [] if m in metrics]
    for name in order + [m for m in metrics if m not in order]:
        value = metrics[name]
        col = name if name not in row and name not in _META_COLUMNS else f"metric.{name}"
        row[col] = value
    row.update(status=rec["status"], error_type=err.get("type"),
               error_message=err.get("message"), wall_s=rec.get("wall_s"),
               host=rec.get("host"), key=key)
    return row


def _frame(rows: list[dict[str, Any]], config_cols: Sequence[str],
           swept: Sequence[str]) -> pd.DataFrame:
    """Columns: swept fields, other config fields, status, metrics, then bookkeeping."""
    import pandas as pd

    df = pd.DataFrame(rows)
    if df.empty:
        return df
    config_cols = [c for c in dict.fromkeys(config_cols) if c in df.columns]
    first = [c for c in swept if c in config_cols]
    tail = [c for c in ("error_type", "error_message", "wall_s", "host", "key",
                        "code_version", "fn") if c in df.columns]
    metric_cols = [c for c in df.columns
                   if c not in config_cols and c != "status" and c not in tail]
    rest = [c for c in config_cols if c not in first]
    df = df[first + rest + ["status"] + metric_cols + tail]
    df.attrs.update(swept=first, metrics=metric_cols)
    return df


def summarize(
    df: pd.DataFrame,
    over: str | Sequence[str] = "seed",
    *,
    by: Sequence[str] | None = None,
    metrics: Sequence[str] | None = None,
) -> pd.DataFrame:
    """Mean and spread of each metric over ``over`` (default the seeds), per group.

    ``by`` defaults to the swept fields except ``over`` (``df.attrs["swept"]``), ``metrics``
    to the numeric metric columns. Only ``ok`` points enter the statistics; ``n_ok`` and
    ``n_failed`` count the points of each group. Columns ``<metric>_mean``, ``_std``
    (ddof 1, NaN for one point), ``_min``, ``_max``.
    """
    import pandas as pd

    over = [over] if isinstance(over, str) else list(over)
    if by is None:
        by = [c for c in df.attrs.get("swept", []) if c not in over]
    by = list(by)
    if metrics is None:
        metrics = [c for c in df.attrs.get("metrics", [])
                   if pd.api.types.is_numeric_dtype(df[c]) and not pd.api.types.is_bool_dtype(df[c])]
    missing = [c for c in [*by, *metrics, "status"] if c not in df.columns]
    if missing:
        raise ValueError(f"summarize: columns {missing} are not in the table; "
                         f"columns: {list(df.columns)}")
    key = by if by else (lambda _: 0)
    groups = df.groupby(key, sort=False, dropna=False)
    out = groups["status"].agg(n_ok=lambda s: int((s == "ok").sum()),
                               n_failed=lambda s: int((s == "failed").sum()))
    ok = df[df["status"] == "ok"]
    if metrics and not ok.empty:
        stats = ok.groupby(key, sort=False, dropna=False)[list(metrics)]
        stats = stats.agg(["mean", "std", "min", "max"])
        stats.columns = [f"{m}_{stat}" for m, stat in stats.columns]
        out = out.join(stats)
    out = out.reset_index(drop=not by)
    return out


def read_sweep(folder: str | os.PathLike) -> pd.DataFrame:
    """Every record in a sweep folder as a table (whatever code version made it), e.g. to
    look at results computed elsewhere. Adds ``code_version`` (the one its key used) and
    ``fn`` columns."""
    folder = paths.resolve(folder)
    rows = []
    swept: list[str] = []
    config_cols: list[str] = []
    for p in sorted(folder.glob("*.json")):
        if not _is_record_file(p):
            continue
        rec = read_record(p)
        if rec is None:
            continue
        config = _flat_dict(rec.get("config") or {})
        config_cols.extend(c for c in config if c not in config_cols)
        for name in rec.get("overrides") or {}:
            if name not in swept:
                swept.append(name)
        row = _row(config, rec, rec["key"])
        row["code_version"] = rec.get("code_version_key")
        row["fn"] = rec.get("fn")
        rows.append(row)
    if not rows:
        import pandas as pd

        return pd.DataFrame()
    return _frame(rows, config_cols, swept)
