"""The result cache, keyed on what a result is computed from.

A result is stored under ``<cache>/<name>/<key>.pkl`` (``<cache>``: ``data/results/cache``, or
``TIGRILLO_CACHE``), where ``key`` hashes, as canonical JSON, the result's config (frozen
dataclasses, mappings, seeds, the fingerprints of the data files it reads) together with the
*version* of its result family: a map ``{family: int}`` made by :func:`family` from a
constant beside the function that computes it and the versions of what that function runs::

    VERSION = cache.family("gait_experiment", 1, loop.VERSION, metrics.VERSION)

    def cached_train_and_test(exp, seeds):
        return cache.cached("gait_experiment", {"experiment": exp, "seeds": seeds},
                            lambda: train_and_test(exp, seeds), version=VERSION)

Never on source bytes: a docstring or comment edit, or moving a function to another module,
keeps every key (and a module moved whole stays readable in the entries written before:
:data:`MOVED`). **Bump the constant in the commit that changes what the function computes**
(its numbers, not its text); every result family that lists it among its dependencies moves
with it. A forgotten bump is what ``nox -s reproduce -- --verify N`` (:func:`verify`) is for:
each entry keeps a *recipe* beside it (the computation, pickled with cloudpickle, plus its
name, config, version and how long it took), and verification recomputes a random sample of
entries in fresh processes with empty caches and fails on any difference but timings.

Files are written atomically, so an interrupted computation leaves no entry. Set
``TIGRILLO_FORCE=1`` (``nox -s reproduce -- --force`` does) to recompute everything.

While a notebook runs under :mod:`tigrillo_lib.infra.reproduce`, every family registered in
its kernel (that is, of every module it imports) is written to the file ``TIGRILLO_FAMILIES``
names; the notebook's stamp keeps their versions, so a bump marks exactly the notebooks whose
imports it touches as stale.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import os
import pickle
import random
import re
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from tigrillo_lib.infra import paths
from tigrillo_lib.infra.io import atomic_path

T = TypeVar("T")

#: ``{family: version map}`` of every family registered in this process (:func:`family`).
_REGISTRY: dict[str, dict[str, int]] = {}
FAMILIES_ENV = "TIGRILLO_FAMILIES"
_NAME = re.compile(r"^[a-z][a-z0-9_]*$")
#: Modules moved since entries were written, old dotted name -> new: an entry pickled with a
#: class of the old module loads with the new one's (:func:`load`). The keys do not move
#: (module doc); add a row in the commit that moves a module whose objects entries hold.
MOVED = {"tigrillo_lib.studies.closed_learning": "tigrillo_lib.closed_learning",
         "tigrillo_lib.studies.flip_learning": "tigrillo_lib.flip_learning"}


class _Unpickler(pickle.Unpickler):
    """:mod:`pickle`'s, with each module of :data:`MOVED` looked up under its new name."""

    def find_class(self, module: str, name: str) -> Any:
        return super().find_class(MOVED.get(module, module), name)


def load(fh) -> Any:
    """The object pickled in the open binary file ``fh`` (an entry or a recipe), read with the
    moved modules' new names (:data:`MOVED`)."""
    return _Unpickler(fh).load()


def _plain_word(what: str, name: Any) -> str:
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"{what} must be a plain lower-case word (letters, digits, _), "
                         f"got {name!r}")
    return name


def family(name: str, version: int, *deps: Mapping[str, int]) -> dict[str, int]:
    """Register the result family ``name`` at ``version`` and return its version map: ``{name:
    version}`` merged with the maps ``deps`` of the families it runs (sorted by name).

    A family registered twice must come with the same map (a module imported again is
    fine; two modules claiming one name are not). Dependencies that disagree on a family's
    version are an error: they were made from different code.
    """
    _plain_word("family name", name)
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise ValueError(f"family {name!r}: version must be an int >= 1, got {version!r}")
    out: dict[str, int] = {name: version}
    for dep in deps:
        if not isinstance(dep, Mapping):
            raise ValueError(f"family {name!r}: a dependency must be another family's version "
                             f"map, got {dep!r}")
        for k, v in dep.items():
            if k in out and out[k] != v:
                raise ValueError(f"family {name!r}: dependency {k!r} at versions {out[k]} and "
                                 f"{v}")
            out[k] = v
    out = dict(sorted(out.items()))
    if name in _REGISTRY and _REGISTRY[name] != out:
        raise ValueError(f"family {name!r} registered twice with different versions: "
                         f"{_REGISTRY[name]} and {out}")
    _REGISTRY[name] = out
    used = os.environ.get(FAMILIES_ENV)
    if used:
        fd = os.open(used, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, (json.dumps({name: out}, sort_keys=True) + "\n").encode())
        finally:
            os.close(fd)
    return out


def merged(*versions: Mapping[str, int]) -> dict[str, int]:
    """The version maps ``versions`` as one (sorted); an error where two disagree."""
    out: dict[str, int] = {}
    for v in versions:
        for k, n in _check_version(v).items():
            if k in out and out[k] != n:
                raise ValueError(f"version maps disagree on {k!r}: {out[k]} and {n}")
            out[k] = n
    return dict(sorted(out.items()))


def version_of(obj: Any) -> dict[str, int]:
    """The ``VERSION`` map of the module that defines ``type(obj)`` (a learning experiment's
    module, say): what a result computed from ``obj`` was computed by."""
    module = sys.modules.get(type(obj).__module__)
    version = getattr(module, "VERSION", None)
    if version is None:
        raise ValueError(f"{type(obj).__module__}.{type(obj).__qualname__}: its module has no "
                         f"VERSION (a cache.family); allowed: objects of tigrillo_lib modules "
                         f"that define one")
    return _check_version(version)


def registry() -> dict[str, dict[str, int]]:
    """Every family registered in this process so far, ``{name: version map}``."""
    return dict(sorted(_REGISTRY.items()))


def import_all() -> dict[str, dict[str, int]]:
    """Import every module of ``tigrillo_lib`` (not ``bench``, not ``__main__`` modules) and
    return :func:`registry`: the library's families as the code on disk has them."""
    import importlib
    import pkgutil

    import tigrillo_lib

    for mod in pkgutil.walk_packages(tigrillo_lib.__path__, "tigrillo_lib."):
        if mod.name.startswith("tigrillo_lib.bench") or mod.name.endswith("__main__"):
            continue
        importlib.import_module(mod.name)
    return registry()


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"__dataclass__": type(obj).__name__, **_jsonable(dataclasses.asdict(obj))}
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if hasattr(obj, "tolist"):  # numpy scalars and arrays
        return obj.tolist()
    if isinstance(obj, Path):
        return str(obj)
    return obj


def to_jsonable(obj: Any) -> Any:
    """``obj`` (dataclasses, mappings, sequences, numpy values, paths) as plain JSON types.

    The representation :func:`config_hash` hashes; dataclasses carry ``"__dataclass__"``
    (their class name, not their module: moving a class keeps its keys)."""
    return _jsonable(obj)


def _check_version(version: Any) -> dict[str, int]:
    if (not isinstance(version, Mapping) or not version
            or not all(isinstance(k, str) and isinstance(v, int) for k, v in version.items())):
        raise ValueError(f"version must be a family's version map (cache.family(...)), "
                         f"got {version!r}")
    return dict(version)


def config_hash(config: Any, version: Mapping[str, int] | None = None) -> str:
    """The content address of ``config`` (canonical JSON) and, if given, a family's
    ``version`` map."""
    payload: dict[str, Any] = {"config": _jsonable(config)}
    if version is not None:
        payload["version"] = _check_version(version)
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def force_requested() -> bool:
    """True when the user asked to recompute cached results (``TIGRILLO_FORCE=1``)."""
    return os.environ.get("TIGRILLO_FORCE", "0").lower() not in ("", "0", "false", "no")


def cache_dir() -> Path:
    """Where entries live: ``TIGRILLO_CACHE``, else ``<results>/cache``."""
    env = os.environ.get("TIGRILLO_CACHE")
    return Path(env) if env else paths.RESULTS / "cache"


def entry_path(name: str, config: Any, version: Mapping[str, int]) -> Path:
    """The file :func:`cached` keeps ``(name, config)``'s result in at ``version``."""
    _plain_word("cache name", name)
    return cache_dir() / name / f"{config_hash(config, version)}.pkl"


def cached(name: str, config: Any, compute: Callable[[], T], *, version: Mapping[str, int],
           force: bool | None = None) -> T:
    """Return the stored result of ``compute()`` for ``(name, config)`` at ``version``,
    computing and storing it if needed.

    ``compute`` takes no arguments; close over ``config`` in it. ``version``: the result
    family's version map (:func:`family`). The stored value is pickled (a private cache,
    not an exchange format); beside it goes its recipe (module doc) for :func:`verify`.
    """
    path = entry_path(name, config, _check_version(version))
    force = force_requested() if force is None else force
    if path.exists() and not force:
        with open(path, "rb") as fh:
            return load(fh)
    t0 = time.perf_counter()
    result = compute()
    seconds = time.perf_counter() - t0
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            pickle.dump(result, fh, protocol=pickle.HIGHEST_PROTOCOL)
    _write_recipe(path, name, config, version, compute, seconds)
    return result


def _recipe_path(entry: Path) -> Path:
    return entry.with_suffix(".recipe")


def _write_recipe(entry: Path, name, config, version, compute, seconds: float) -> None:
    """The recipe beside ``entry``: its meta data, and ``compute`` pickled by cloudpickle
    (``None`` with the reason where it cannot be pickled; :func:`verify` counts those)."""
    import warnings

    try:
        import cloudpickle

        blob, why = cloudpickle.dumps(compute, protocol=pickle.HIGHEST_PROTOCOL), None
    except Exception as err:  # noqa: BLE001 - an unpicklable closure: no recipe, said
        blob, why = None, f"{type(err).__name__}: {err}"
        warnings.warn(f"cache entry {entry.parent.name}/{entry.name}: its computation cannot "
                      f"be pickled ({why}); verify will skip it", stacklevel=3)
    meta = {"name": name, "config": to_jsonable(config), "version": dict(version),
            "seconds": round(seconds, 3), "python": sys.version.split()[0],
            "compute": blob, "unpicklable": why}
    with atomic_path(_recipe_path(entry)) as tmp:
        with open(tmp, "wb") as fh:
            pickle.dump(meta, fh, protocol=pickle.HIGHEST_PROTOCOL)


# ------------------------------------------------------------------------------ verification
#: Names of fields, keys and columns that hold timings: :func:`differences` skips them.
TIMING = re.compile(r"^(timing|timings|seconds|wall_s|total_wall_s|rest_s|point_cpu_s)$"
                    r"|_wall_s$|^learning_(network|physics|rls|other)_s$")


def differences(a: Any, b: Any, where: str = "result", limit: int = 5) -> list[str]:
    """Where ``a`` and ``b`` differ (at most ``limit`` places), bit for bit (NaN equals NaN),
    skipping :data:`TIMING` names. Knows dataclasses, named tuples, mappings, sequences,
    numpy arrays, torch tensors and pandas frames; other objects by their attributes or
    ``==``."""
    out: list[str] = []
    _diff(a, b, where, out, limit)
    return out


def _diff(a, b, where, out, limit):  # noqa: C901 - one case a type
    import numpy as np

    if len(out) >= limit:
        return
    if type(a) is not type(b):
        out.append(f"{where}: {type(a).__name__} against {type(b).__name__}")
        return
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        for f in dataclasses.fields(a):
            if not TIMING.search(f.name):
                _diff(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}", out, limit)
        return
    if isinstance(a, tuple) and hasattr(a, "_fields"):
        for k in a._fields:
            if not TIMING.search(k):
                _diff(getattr(a, k), getattr(b, k), f"{where}.{k}", out, limit)
        return
    if isinstance(a, Mapping):
        ka = {k for k in a if not (isinstance(k, str) and TIMING.search(k))}
        kb = {k for k in b if not (isinstance(k, str) and TIMING.search(k))}
        if ka != kb:
            out.append(f"{where}: keys {sorted(map(str, ka ^ kb))} in one only")
        for k in sorted(ka & kb, key=str):
            _diff(a[k], b[k], f"{where}[{k!r}]", out, limit)
        return
    if isinstance(a, list | tuple):
        if len(a) != len(b):
            out.append(f"{where}: length {len(a)} against {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _diff(x, y, f"{where}[{i}]", out, limit)
        return
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover
        pd = None
    if pd is not None and isinstance(a, pd.DataFrame | pd.Series):
        if isinstance(a, pd.DataFrame):
            drop = [c for c in a.columns if isinstance(c, str) and TIMING.search(c)]
            a, b = a.drop(columns=drop), b.drop(columns=[c for c in drop if c in b.columns])
        try:
            pd.testing.assert_frame_equal(a, b, check_exact=True) if isinstance(
                a, pd.DataFrame) else pd.testing.assert_series_equal(a, b, check_exact=True)
        except AssertionError as err:
            out.append(f"{where}: {' '.join(str(err).split())[:300]}")
        return
    if type(a).__module__.startswith("torch"):
        a, b = a.detach().cpu().numpy(), b.detach().cpu().numpy()
    if isinstance(a, np.ndarray | np.generic):
        a, b = np.asarray(a), np.asarray(b)
        if a.shape != b.shape or a.dtype != b.dtype:
            out.append(f"{where}: array {a.dtype}{a.shape} against {b.dtype}{b.shape}")
        elif not np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"):
            bad = int(np.sum(~((a == b) | (np.isnan(a) & np.isnan(b)) if a.dtype.kind in "fc"
                               else a == b)))
            out.append(f"{where}: {bad} of {a.size} values differ")
        return
    if isinstance(a, float):
        if not (a == b or (math.isnan(a) and math.isnan(b))):
            out.append(f"{where}: {a!r} against {b!r}")
        return
    if isinstance(a, str | int | bool | bytes | type(None)):
        if a != b:
            out.append(f"{where}: {a!r} against {b!r}")
        return
    if hasattr(a, "__dict__"):
        _diff(vars(a), vars(b), where, out, limit)
        return
    if a != b:
        out.append(f"{where}: {a!r} against {b!r}")


def entries(root: Path | None = None) -> list[Path]:
    """The cache entries under ``root`` (default :func:`cache_dir`), ``<name>/<key>.pkl``."""
    root = cache_dir() if root is None else Path(root)
    return sorted(p for p in root.glob("*/*.pkl"))


def _recipe_seconds(entry: Path) -> float:
    try:
        with open(_recipe_path(entry), "rb") as fh:
            return float(load(fh).get("seconds", math.inf))
    except (OSError, pickle.UnpicklingError, EOFError):
        return math.inf


def choose(n: int, root: Path | None = None, seed: int | None = None) -> list[Path]:
    """``n`` entries drawn at random, the cheap ones first: the draw is from the cheaper half
    of the entries by their recorded compute time (all of them when that half holds fewer
    than ``n``), returned cheapest first. Entries without a recipe are not drawn."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f"verify: n must be an int >= 1, got {n!r}")
    timed = sorted(((_recipe_seconds(e), e) for e in entries(root)), key=lambda t: t[0])
    timed = [t for t in timed if math.isfinite(t[0])]
    pool = timed[: max(n, (len(timed) + 1) // 2)]
    rng = random.Random(seed)
    return [e for _, e in sorted(rng.sample(pool, min(n, len(pool))), key=lambda t: t[0])]


def verify_entry(entry: Path) -> list[str]:
    """Recompute ``entry`` from its recipe in this process and list its differences from the
    stored result (:func:`differences`); run it where caches are empty (:func:`verify`)."""
    with open(_recipe_path(entry), "rb") as fh:
        meta = load(fh)
    if meta.get("compute") is None:
        raise RuntimeError(f"{entry}: no recipe ({meta.get('unpicklable')})")
    compute = load(io.BytesIO(meta["compute"]))
    with open(entry, "rb") as fh:
        stored = load(fh)
    return differences(stored, compute(), where=f"{meta['name']}")


def verify(n: int, root: Path | None = None, seed: int | None = None,
           timeout_s: float | None = None, echo: Callable[[str], None] = print) -> bool:
    """Recompute ``n`` entries (:func:`choose`), each in a fresh process whose caches and
    checkpoints are empty, and say for each whether it equals the stored result. True when
    every one does. ``seed``: the draw (default: from the clock, printed)."""
    root = cache_dir() if root is None else Path(root)
    if seed is None:
        seed = int(time.time()) % 100_000
    chosen = choose(n, root, seed)
    total = len(entries(root))
    echo(f"[verify] {len(chosen)} of {total} entries under {root} (draw seed {seed})")
    if not chosen:
        echo("[verify] nothing to verify: no entry with a recipe")
        return False
    ok = True
    for e in chosen:
        with tempfile.TemporaryDirectory(prefix="tigrillo-verify-") as tmp:
            env = {**os.environ, "TIGRILLO_CACHE": str(Path(tmp) / "cache"),
                   "TIGRILLO_CHECKPOINTS": str(Path(tmp) / "checkpoints"), "TIGRILLO_FORCE": "0"}
            env.pop(FAMILIES_ENV, None)
            t0 = time.perf_counter()
            try:
                run = subprocess.run([sys.executable, "-m", "tigrillo_lib.infra.cache",
                                      str(e)], env=env, capture_output=True, text=True,
                                     timeout=timeout_s)
                code, text = run.returncode, (run.stdout + run.stderr).strip()
            except subprocess.TimeoutExpired:
                code, text = 3, f"timed out after {timeout_s} s"
        took = time.perf_counter() - t0
        label = f"{e.parent.name}/{e.stem}"
        if code == 0:
            echo(f"[verify] {label}: same ({took:.1f} s)")
        else:
            ok = False
            echo(f"[verify] {label}: DIFFERS or failed ({took:.1f} s): {text[-2000:]}")
    return ok


def _main(argv: list[str]) -> int:
    if len(argv) != 1:
        print("usage: python -m tigrillo_lib.infra.cache <entry.pkl>  (recompute one entry)",
              file=sys.stderr)
        return 2
    diffs = verify_entry(Path(argv[0]))
    for d in diffs:
        print(d)
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv[1:]))
