"""Atomic file writing: a temporary file beside the target, then ``os.replace``.

An interrupted run never leaves a half-written file that a later run would trust. Also the
fingerprint of a gait file's content, light enough for :mod:`tigrillo_lib.infra.reproduce`.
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
