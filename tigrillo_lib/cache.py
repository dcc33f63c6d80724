"""Content-addressed result cache.

A result is stored under ``data/results/cache/<name>/<key>.pkl`` where ``key`` hashes the
result's config (any JSON-able mapping) together with the code version (a hash of every
source file of ``tigrillo_lib``). Changing a config value or the library recomputes; nothing
else does. Files are written atomically, so an interrupted computation leaves no entry.

Set ``TIGRILLO_FORCE=1`` (``nox -s reproduce -- --force`` does) to recompute everything.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import pickle
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

from . import paths
from .io import atomic_path

T = TypeVar("T")
_SOURCE_SUFFIXES = (".py", ".xml", ".cpp", ".h")


@functools.cache
def code_version() -> str:
    """A short hash of every source file of ``tigrillo_lib`` (names and contents)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.rglob("*")):
        if f.suffix in _SOURCE_SUFFIXES and "__pycache__" not in f.parts:
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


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


def config_hash(config: Any, *, with_code: bool = True) -> str:
    """The content address of ``config`` (and, by default, the code version)."""
    payload = {"config": _jsonable(config)}
    if with_code:
        payload["code"] = code_version()
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def force_requested() -> bool:
    """True when the user asked to recompute cached results (``TIGRILLO_FORCE=1``)."""
    return os.environ.get("TIGRILLO_FORCE", "0").lower() not in ("", "0", "false", "no")


def cache_dir() -> Path:
    return paths.RESULTS / "cache"


def cached(name: str, config: Any, compute: Callable[[], T], *, force: bool | None = None) -> T:
    """Return the stored result of ``compute()`` for ``(name, config)``, computing it if needed.

    ``compute`` takes no arguments; close over ``config`` in it. The stored value is pickled
    (this is a private cache keyed by the code version, not an exchange format).
    """
    if not name or "/" in name or name.startswith("."):
        raise ValueError(f"cache name must be a plain non-empty word, got {name!r}")
    force = force_requested() if force is None else force
    path = cache_dir() / name / f"{config_hash(config)}.pkl"
    if path.exists() and not force:
        with open(path, "rb") as fh:
            return pickle.load(fh)
    result = compute()
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            pickle.dump(result, fh, protocol=pickle.HIGHEST_PROTOCOL)
    return result


def to_jsonable(obj: Any) -> Any:
    """``obj`` (dataclasses, mappings, sequences, numpy values, paths) as plain JSON types.

    The representation :func:`config_hash` hashes; dataclasses carry ``"__dataclass__"``.
    """
    return _jsonable(obj)
