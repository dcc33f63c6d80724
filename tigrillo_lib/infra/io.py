"""Atomic file writing: a temporary file beside the target, then ``os.replace``.

An interrupted run never leaves a half-written file that a later run would trust. Also the
fingerprint of a gait file's content, light enough for :mod:`tigrillo_lib.infra.reproduce`,
and what the notebooks write into their results: a frame's rows as JSON records
(:func:`records`) and a path as their tables show it (:func:`shown`).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import pandas as pd

from tigrillo_lib.infra import paths


@contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path in the target's folder; on success rename it onto ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_atomic(path: str | os.PathLike, writer: Callable[[Path], Any]) -> Path:
    """Call ``writer(tmp_path)`` and move the result onto ``path`` atomically."""
    with atomic_path(path) as tmp:
        writer(tmp)
    return Path(path)


def write_json(path: str | os.PathLike, obj: Any) -> Path:
    """Write ``obj`` as indented, key-sorted JSON, atomically."""
    text = json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n"
    return write_atomic(path, lambda p: p.write_text(text))


#: What of a gait file (``data/gaits/*.json``) a learning run uses: not its search log,
#: evaluation, timings or versions.
GAIT_LEARNED_FIELDS = ("gait", "params", "cpg_config", "body_variant")


def gait_fingerprint_json(gait_json: Mapping[str, Any]) -> str:
    """A hash of the :data:`GAIT_LEARNED_FIELDS` of a gait file's JSON (absent ones as null)."""
    used = {k: gait_json.get(k) for k in GAIT_LEARNED_FIELDS}
    return hashlib.sha256(json.dumps(used, sort_keys=True).encode()).hexdigest()[:16]


def records(frame: pd.DataFrame) -> list[dict[str, Any]]:
    """``frame``'s rows as JSON records (one dict a row, column -> value), every missing
    value (NaN, None, ``pd.NA``: a missing count too) as null, numbers as Python's; what the
    notebooks write into their results files."""
    if not isinstance(frame, pd.DataFrame):
        raise ValueError(f"frame = {type(frame).__name__} {frame!r:.80}; allowed: a pandas "
                         "DataFrame")
    return frame.astype(object).where(frame.notna(), None).to_dict(orient="records")


def shown(path: str | os.PathLike) -> str:
    """``path`` as the notebooks' tables show it: relative to the repository's root when it is
    inside it, otherwise absolute (a relative ``path`` is taken from the root,
    :func:`~tigrillo_lib.infra.paths.resolve`)."""
    if not isinstance(path, str | os.PathLike) or not str(path):
        raise ValueError(f"path = {path!r}; allowed: a non-empty str or path")
    path = paths.resolve(path)
    return str(path.relative_to(paths.ROOT)) if path.is_relative_to(paths.ROOT) else str(path)
