"""Content-addressed result cache.

A result is stored under ``data/results/cache/<name>/<key>.pkl`` where ``key`` hashes the
result's config (any JSON-able mapping) together with the code version: a hash of the source
files of ``tigrillo_lib`` that computed it (the modules named in ``cached(..., code=...)``
and everything they import; by default every file). Changing a config value or that code
recomputes; nothing else does. Files are written atomically, so an interrupted computation leaves no entry.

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


_ROOT = Path(__file__).resolve().parent


def _module_file(name: str) -> Path | None:
    """``"snn.reservoir"`` -> its file (module or package ``__init__``), or None."""
    base = _ROOT.joinpath(*name.split(".")) if name else _ROOT
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def _imports(source: str, package: str) -> set[str]:
    """The ``tigrillo_lib`` modules a source text imports (relative to ``package``, its own
    package as a dotted name below tigrillo_lib, '' for the top). None if it does not parse."""
    import ast

    try:
        tree = ast.parse(source)
    except SyntaxError:
        return None
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".") if package else []
                parts = parts[: len(parts) - (node.level - 1)] if node.level > 1 else parts
                base = ".".join([*parts, *(node.module.split(".") if node.module else [])])
                names = [f"tigrillo_lib.{base}" if base else "tigrillo_lib"]
            else:
                names = [node.module or ""]
            # `from pkg import submodule` imports the submodule too
            names += [f"{names[0]}.{a.name}" for a in node.names]
        else:
            continue
        for n in names:
            if n == "tigrillo_lib" or n.startswith("tigrillo_lib."):
                out.add(n[len("tigrillo_lib."):] if n != "tigrillo_lib" else "")
    return out


def _closure(modules) -> list[Path] | None:
    """The source files of ``modules`` and of every in-package module they import, transitively,
    plus the non-Python sources (MJCF, C++) beside each. None if one of them does not parse."""
    files: set[Path] = set()
    todo = list(modules)
    seen: set[str] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        f = _module_file(name)
        if f is None:
            continue  # `from pkg import function`: not a module
        files.add(f)
        files.update(g for g in f.parent.iterdir() if g.suffix in _SOURCE_SUFFIXES[1:])
        package = name if f.name == "__init__.py" else name.rpartition(".")[0]
        deps = _imports(f.read_text(), package)
        if deps is None:
            return None
        # a submodule's package __init__ runs first when it is imported
        parts = name.split(".")
        deps |= {".".join(parts[:i]) for i in range(1, len(parts))}
        todo.extend(deps - seen)
    return sorted(files)


def _hash_files(files) -> str:
    h = hashlib.sha256()
    for f in files:
        h.update(str(f.relative_to(_ROOT)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


@functools.cache
def code_version(*modules: str) -> str:
    """A short hash of the library's source files (names and contents).

    With no argument: every source file of ``tigrillo_lib``. With module names (dotted, below
    ``tigrillo_lib``: ``"gaits"``, ``"snn.analysis"``): only those modules and the in-package
    modules they import, transitively (found by reading their import statements), with the
    MJCF/C++ files beside them. A result cached under ``code_version("gaits")`` survives an
    edit of the reservoir, which the gait search never runs. Falls back to every file when a
    source does not parse.
    """
    if modules:
        files = _closure(modules)
        if files is not None:
            return _hash_files(files)
    return _hash_files(sorted(f for f in _ROOT.rglob("*")
                              if f.suffix in _SOURCE_SUFFIXES and "__pycache__" not in f.parts))


def code_version_of_source(source: str) -> str:
    """:func:`code_version` of the ``tigrillo_lib`` modules a script or notebook (its Python
    text) imports; every file when it does not parse or imports none."""
    mods = _imports(source, "")
    if not mods:
        return code_version()
    return code_version(*sorted(mods))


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


def config_hash(config: Any, *, with_code: bool = True, code: tuple[str, ...] = ()) -> str:
    """The content address of ``config`` (and, by default, the code version: of the whole
    library, or of the ``code`` modules and what they import, see :func:`code_version`)."""
    payload = {"config": _jsonable(config)}
    if with_code:
        payload["code"] = code_version(*code)
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def force_requested() -> bool:
    """True when the user asked to recompute cached results (``TIGRILLO_FORCE=1``)."""
    return os.environ.get("TIGRILLO_FORCE", "0").lower() not in ("", "0", "false", "no")


def cache_dir() -> Path:
    return paths.RESULTS / "cache"


def cached(name: str, config: Any, compute: Callable[[], T], *, force: bool | None = None,
           code: tuple[str, ...] = ()) -> T:
    """Return the stored result of ``compute()`` for ``(name, config)``, computing it if needed.

    ``compute`` takes no arguments; close over ``config`` in it. The stored value is pickled
    (this is a private cache keyed by the code version, not an exchange format). ``code``:
    the modules ``compute`` runs (e.g. ``("gaits",)``); the key then holds only their code
    version (and that of what they import), so unrelated edits keep the entry. Default: the
    whole library.
    """
    if not name or "/" in name or name.startswith("."):
        raise ValueError(f"cache name must be a plain non-empty word, got {name!r}")
    force = force_requested() if force is None else force
    if isinstance(code, str):
        code = (code,)
    for m in code:
        if _module_file(m) is None:
            raise ValueError(f"cached(code=...) module {m!r} is not a tigrillo_lib module")
    path = cache_dir() / name / f"{config_hash(config, code=tuple(code))}.pkl"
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
