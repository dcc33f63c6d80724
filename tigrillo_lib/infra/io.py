"""Atomic file writing: a temporary file beside the target, then ``os.replace``.

An interrupted run never leaves a half-written file that a later run would trust. Also the
fingerprint of a gait file's content, light enough for :mod:`tigrillo_lib.infra.reproduce`,
and what the notebooks write into their results: a frame's rows as JSON records
(:func:`records`), a path as their tables show it (:func:`shown`) and a notebook's tidy table,
``data/results/NN_name.csv`` (:func:`write_tidy`, :func:`read_tidy`), which
:mod:`tigrillo_lib.infra.summary` aggregates.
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


#: The columns that name a row of a tidy table (:func:`write_tidy`): one row per condition,
#: seed and test; every other column is a metric.
TIDY_KEYS = ("condition", "seed", "test")


def tidy_path(name_or_path: str | os.PathLike) -> Path:
    """Where a tidy table lives: a bare name (``"05_gait_generation"``, with or without
    ``.csv``) in the results folder (:data:`~tigrillo_lib.infra.paths.RESULTS`), a path with
    a folder as given (a relative one from the repository's root)."""
    if not isinstance(name_or_path, str | os.PathLike) or not str(name_or_path):
        raise ValueError(f"name_or_path = {name_or_path!r}; allowed: a non-empty str or path")
    p = Path(name_or_path)
    if p.suffix == "":
        p = p.with_name(p.name + ".csv")
    if p.suffix != ".csv":
        raise ValueError(f"name_or_path = {str(name_or_path)!r}: a tidy table is a .csv file; "
                         f"allowed: a name like '05_gait_generation' or a path ending in .csv")
    return paths.RESULTS / p if len(p.parts) == 1 else paths.resolve(p)


def check_tidy(frame: pd.DataFrame, what: str = "frame") -> pd.DataFrame:
    """``frame`` checked as a tidy table (one row per condition, seed and test:
    :data:`TIDY_KEYS`, then at least one metric column) and with those columns first; a
    ``ValueError`` naming ``what`` and the column or row that is not."""
    if not isinstance(frame, pd.DataFrame):
        raise ValueError(f"{what} = {type(frame).__name__} {frame!r:.80}; allowed: a pandas "
                         "DataFrame")
    cols = [str(c) for c in frame.columns]
    if len(set(cols)) != len(cols):
        raise ValueError(f"{what}: columns {sorted({c for c in cols if cols.count(c) > 1})} "
                         f"appear twice; a tidy table names each column once")
    required = ", ".join(TIDY_KEYS)
    for col in TIDY_KEYS:
        if col not in cols:
            raise ValueError(f"{what}: no column {col!r}; required: {required} (and at least "
                             f"one metric column); it has: {', '.join(cols) or 'none'}")
    frame = frame.set_axis(cols, axis=1)
    metrics = [c for c in cols if c not in TIDY_KEYS]
    if not metrics:
        raise ValueError(f"{what}: no metric column; required: {required} and at least one "
                         "more (a metric: a pass flag, an error, a distance, ...)")
    for col in TIDY_KEYS:
        if (missing := int(frame[col].isna().sum())):
            raise ValueError(f"{what}: column {col!r} is missing in {missing} of "
                             f"{len(frame)} rows; allowed: a value in every row")
    dup = frame.duplicated(list(TIDY_KEYS), keep=False)
    if dup.any():
        first = frame.loc[dup, list(TIDY_KEYS)].iloc[0].to_dict()
        raise ValueError(f"{what}: {int(dup.sum())} rows share their condition, seed and "
                         f"test (the first: {first}); allowed: one row per condition, seed "
                         "and test")
    return frame[list(TIDY_KEYS) + metrics]


def write_tidy(name_or_path: str | os.PathLike, frame: pd.DataFrame) -> Path:
    """Write ``frame``, a notebook's tidy table (:func:`check_tidy`: one row per condition,
    seed and test, then its metric columns), as CSV to :func:`tidy_path` of
    ``name_or_path`` (``"05_gait_generation"``: ``data/results/05_gait_generation.csv``),
    atomically, without the index; return the path."""
    path = tidy_path(name_or_path)
    frame = check_tidy(frame)
    return write_atomic(path, lambda p: frame.to_csv(p, index=False))


def read_tidy(name_or_path: str | os.PathLike) -> pd.DataFrame:
    """The tidy table :func:`write_tidy` wrote to ``name_or_path``, checked
    (:func:`check_tidy`)."""
    path = tidy_path(name_or_path)
    return check_tidy(pd.read_csv(path), what=str(path))
