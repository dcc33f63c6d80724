"""A generated markdown summary of the notebooks' results, ``data/results/SUMMARY.md``, at
most :data:`MAX_LINES` lines.

Layout (:func:`render`):

1. **Claims**: every result notebook's ``verdict`` rows (a list of records in its results
   file, ``data/results/NN_name.json``, with the columns of :data:`VERDICT_COLUMNS`: the
   paper's claim, the result under the paper's protocol and under the best protocol found,
   what differs, and a figure under ``figures/``, linked), with the notebook; a note where
   no notebook writes one. (A ``verdict`` none of whose records has a ``claim`` is an older
   notebook's table of counts, not claims.)
2. **Notebooks**: one row per notebook, the paper's and the studies (and any results file no
   notebook claims): its set, the mode of the run that made its results (smoke, default or
   ``--full``), whether they are still what the code computes (its stamp in ``.stamps/``,
   :func:`tigrillo_lib.infra.reproduce.stale_reasons`) and the wall time of that run; then
   the total wall time of the ``reproduce`` set (the paper's notebooks) and of the studies.
3. One compact section per notebook: its tidy table (``NN_name.csv``,
   :func:`tigrillo_lib.infra.io.write_tidy`) aggregated per condition and test (passes / n,
   the median of its first metrics) where it has one, else the pass/success counts found
   in its results file, one line each. Both are cut to fit :data:`MAX_LINES`, saying how
   much was left out; every value stays in the results files.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from tigrillo_lib.infra import paths
from tigrillo_lib.infra.io import read_tidy, write_atomic

#: The summary's length at most, in lines.
MAX_LINES = 300
#: Per notebook at most: pass counts listed, rows of its aggregated tidy table, metric
#: columns in that table (cut further where the summary would exceed :data:`MAX_LINES`).
MAX_COUNTS, MAX_TIDY_ROWS, MAX_TIDY_METRICS = 15, 20, 4
#: The columns of a notebook's ``verdict`` records, and their headers in the claims table.
VERDICT_COLUMNS = {"claim": "the paper's claim", "paper_setup": "under the paper's protocol",
                   "best_setup": "under the best protocol found", "deviation": "what differs",
                   "figure": "figure"}
_PASS = re.compile(r"(^|[._])(n_pass|passes|pass|success|frac_pass|n_ok|n_failed)($|[._])|_pass$|^pass_")

Scalar = int | float | str | bool | None


def _is_scalar(v: Any) -> bool:
    return isinstance(v, int | float | str | bool) or v is None


def _fmt(v: Any) -> str:
    if isinstance(v, bool) or v is None:
        return "—" if v is None else str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "NaN"
        return f"{v:.4g}"
    if isinstance(v, str):
        return v.replace("|", "\\|").replace("\n", " ")
    return str(v)


def _is_records(obj: Any) -> bool:
    """A list of flat-ish dicts (rows of a table)."""
    return (isinstance(obj, list) and len(obj) > 0
            and all(isinstance(r, dict) for r in obj)
            and all(_is_scalar(v) or _scalar_list(v) for r in obj for v in r.values()))


def _scalar_list(v: Any) -> bool:
    return isinstance(v, list) and all(_is_scalar(x) for x in v)


def _flat_scalars(d: dict, prefix: str = "") -> dict[str, Any] | None:
    """A dict of scalars (nested dicts dotted), or None if it holds anything else."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if _is_scalar(v):
            out[f"{prefix}{k}"] = v
        elif isinstance(v, dict):
            sub = _flat_scalars(v, f"{prefix}{k}.")
            if sub is None:
                return None
            out.update(sub)
        else:
            return None
    return out


def _table_children(obj: dict) -> dict[str, dict[str, Any]]:
    """The children of ``obj`` that form a table: >= 2 dicts of scalars sharing most keys."""
    rows = {k: f for k, v in obj.items()
            if isinstance(v, dict) and v and (f := _flat_scalars(v)) is not None}
    if len(rows) < 2:
        return {}
    keys = [set(r) for r in rows.values()]
    common = set.intersection(*keys)
    return rows if len(common) >= max(1, len(set.union(*keys)) // 2) else {}


def _element_labels(items: list) -> list[str]:
    """Names for the elements of a list that is not a table (say, candidates whose ``status``
    is a dict): each dict's string fields other than ``status`` joined, when every element
    has some and no two share them; else the elements' indices."""
    labels = [" ".join(v for k, v in item.items() if isinstance(v, str) and k != "status")
              if isinstance(item, dict) else "" for item in items]
    if all(labels) and len(set(labels)) == len(labels):
        return [_fmt(label) for label in labels]
    return [str(i) for i in range(len(items))]


def _walk(obj: Any, prefix: str = "") -> Iterator[tuple[str, Any]]:
    """(dotted path, node) for every scalar, short list, record list and table.

    A table is yielded as ``{"__table__": {row name: {column: value}}}``."""
    if _is_records(obj):
        yield prefix, obj
    elif isinstance(obj, dict):
        rows = _table_children(obj)
        if rows:
            yield prefix, {"__table__": rows}
        for k, v in obj.items():
            if k not in rows:
                yield from _walk(v, f"{prefix}.{k}" if prefix else str(k))
    elif isinstance(obj, list) and all(_is_scalar(v) for v in obj):
        yield prefix, obj
    elif isinstance(obj, list):
        for label, v in zip(_element_labels(obj), obj, strict=True):
            yield from _walk(v, f"{prefix}[{label}]")
    else:
        yield prefix, obj


def _is_table(node: Any) -> bool:
    return isinstance(node, dict) and "__table__" in node


def _pass_counts(data: Any) -> list[str]:
    """Every scalar pass/success count, and the pass tally of record lists with such a column."""
    found = []
    for path, node in _walk(data):
        if _is_records(node):
            for col in ("passes", "success", "pass"):
                vals = [r.get(col) for r in node if isinstance(r.get(col), bool)]
                if vals:
                    found.append(f"`{path}`: {sum(vals)}/{len(vals)} rows {col}")
        elif _is_table(node):
            for name, row in node["__table__"].items():
                found += [f"`{path}.{name}.{k}` = {_fmt(v)}" for k, v in row.items()
                          if _is_scalar(v) and not isinstance(v, str) and _PASS.search(k)]
        elif _is_scalar(node) and not isinstance(node, str) and _PASS.search(path):
            found.append(f"`{path}` = {_fmt(node)}")
    return found


def _anchor(heading: str) -> str:
    """The anchor GitHub gives a markdown heading."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def _first_existing(candidates: list[Path]) -> Path | None:
    return next((p for p in candidates if p.exists()), None)


def _figure_cell(value: Any, results: Path) -> str:
    """A verdict's figure, a path under ``figures/`` (with or without that prefix), linked
    from the summary in ``results``; said where it is no such path or the file is missing."""
    if not isinstance(value, str) or not value.strip():
        return "(no `figure`)"
    if value.strip() == "—":  # a claim with no figure, said so
        return "—"
    rel = Path(value.strip())
    if rel.parts and rel.parts[0] == "figures":
        rel = Path(*rel.parts[1:])
    if rel.is_absolute() or not rel.parts or ".." in rel.parts:
        return f"`{_fmt(value)}` (not a path under figures/)"
    target = paths.FIGURES / rel
    link = Path(os.path.relpath(target, results)).as_posix()
    return f"[{_fmt(rel.as_posix())}]({link})" + ("" if target.exists() else " (missing)")


def _claims(data: Any) -> list[dict] | None:
    """A results file's ``verdict`` when it is claims: a list of records some of which have a
    ``claim`` (older notebooks write a ``verdict`` table of counts, which is no claim)."""
    verdict = data.get("verdict") if isinstance(data, dict) else None
    if (isinstance(verdict, list) and all(isinstance(r, dict) for r in verdict)
            and any("claim" in r for r in verdict)):
        return verdict
    return None


def _verdict_rows(stem: str, data: Any, results: Path) -> list[str]:
    """The claims table's rows of one notebook's ``verdict`` (:func:`_claims`; none if it
    writes none); a column a record lacks is said in its cell."""
    rows, label = [], f"[{stem}](#{_anchor(stem)})"
    for rec in _claims(data) or []:
        cells = [_figure_cell(rec.get(c), results) if c == "figure"
                 else _fmt(rec[c]) if c in rec else f"(no `{c}`)" for c in VERDICT_COLUMNS]
        rows.append(f"| {label} | " + " | ".join(cells) + " |")
    return rows


def _read_tidy(path: Path) -> Any:
    """The tidy table at ``path`` (:func:`tigrillo_lib.infra.io.read_tidy`), or why not."""
    try:
        return read_tidy(path)
    except (OSError, ValueError) as err:
        return f"{type(err).__name__}: {err}"


def _tidy_section(path: Path, frame: Any, cap: int) -> list[str]:
    """The tidy table ``frame`` read from ``path`` (:func:`_read_tidy`) aggregated per
    condition and test: n rows, passes (its pass column, if it has a boolean one) and the
    median of its first numeric metrics; at most ``cap`` rows."""
    if isinstance(frame, str):
        return [f"Its tidy table `{path.name}` is unreadable: {_fmt(frame)}"]
    metrics = [c for c in frame.columns if c not in ("condition", "seed", "test")]
    flags = [c for c in metrics if frame[c].dtype == bool]
    flag = next((c for c in ("passes", "pass", "success") if c in flags),
                next((c for c in flags if _PASS.search(c)), flags[0] if flags else None))
    numeric = [c for c in metrics if c not in flags and frame[c].dtype.kind in "iuf"]
    numeric = numeric[:MAX_TIDY_METRICS]
    groups = frame.groupby(["condition", "test"], sort=False)
    table = groups.size().rename("n").to_frame()
    if flag is not None:
        table[flag] = groups[flag].sum()
    for c in numeric:
        table[f"median {c}"] = groups[c].median()
    table = table.reset_index()
    heads = ["condition", "test", f"{flag} / n" if flag else "n"] + [f"median {c}" for c in numeric]
    what = (f"{flag} / n" if flag else "n") + (" and medians" if numeric else "")
    lines = [f"From `{path.name}` ({len(frame)} rows): {what} per condition and test.", "",
             "| " + " | ".join(heads) + " |", "|" + "---|" * len(heads)]
    for _, row in table.head(cap).iterrows():
        count = f"{int(row[flag])}/{int(row['n'])}" if flag else str(int(row["n"]))
        cells = [_fmt(row["condition"]), _fmt(row["test"]), count]
        cells += [_fmt(float(row[f"median {c}"])) for c in numeric]
        lines.append("| " + " | ".join(cells) + " |")
    if len(table) > cap:
        lines += ["", f"… and {len(table) - cap} more condition × test rows in `{path.name}`."]
    return lines


def _counts_section(path: Path | None, data: Any, cap: int) -> list[str]:
    """The pass/success counts of a results file (:func:`_pass_counts`), at most ``cap``."""
    if path is None:
        return ["No results yet."]
    counts = _pass_counts({k: v for k, v in data.items() if k != "verdict"}
                          if _claims(data) is not None else data)
    if not counts:
        return [f"No pass counts in `{path.name}`; its metrics are there."]
    if cap == 0:
        return [f"{len(counts)} pass counts in `{path.name}`."]
    lines = [f"Pass counts in `{path.name}`:", ""] + [f"- {c}" for c in counts[:cap]]
    if len(counts) > cap:
        lines.append(f"- … and {len(counts) - cap} more in `{path.name}`")
    return lines


def _status(nb: Path | None, stem: str, data: Any, results: Path) -> tuple[str, str, str]:
    """(mode, up to date with the code, wall time) of a notebook's results, from the results
    file's ``smoke`` flag and its stamp."""
    from tigrillo_lib.infra import reproduce

    if data is None:
        return "—", "no results yet", ""
    if isinstance(data, dict) and data.get("smoke") is True:
        return "**smoke**", "", ""
    stamp = (reproduce.stamp_path(results, nb) if nb is not None
             else results / ".stamps" / f"{stem}.json")
    if not stamp.exists():
        return "default", "not known: no stamp" if nb is not None else "not known: no notebook", ""
    try:
        saved = json.loads(stamp.read_text())
        if not isinstance(saved, dict):
            raise ValueError("not a JSON object")
    except ValueError as err:  # a stamp that does not parse
        return "default", f"not known: its stamp is unreadable ({type(err).__name__})", ""
    secs = saved.get("seconds")
    secs = _fmt(float(secs)) if isinstance(secs, int | float) and not isinstance(secs, bool) else ""
    mode = "--full" if saved.get("full") is True else "default"
    if nb is None:
        return mode, "not known: no notebook", secs
    reasons = reproduce.stale_reasons(nb, results, reproduce.saved_parameters(saved))
    return mode, "yes" if not reasons else "**no**: " + "; ".join(reasons), secs


def _minutes(seconds: dict[str, float], n: int) -> str:
    if n == 0:
        return "(none yet)"
    total = sum(seconds.values())
    missing = f", {n - len(seconds)} without a recorded time" if len(seconds) < n else ""
    return f"{total / 60:.1f} min ({n} notebooks{missing})"


def render(results: Path) -> str:
    """The summary markdown (module docstring) of the results in ``results``."""
    from tigrillo_lib.infra import reproduce

    results = Path(results)
    paper, studies = reproduce.discover("paper"), reproduce.discover("studies")
    entries: list[tuple[str, Path | None, str]] = []  # (name, notebook, set)
    for nb in paper + studies:
        entries.append((reproduce.key(nb), nb, "study" if nb in studies else "paper"))
    claimed: set[Path] = set()
    found: dict[str, tuple[Path | None, Any]] = {}
    for name, nb, _ in entries:
        path = _first_existing([results / f"{name}.json", results / f"{nb.stem}.json"])
        found[name] = (path, None)
        if path is not None:
            claimed.add(path.resolve())
    for f in sorted(results.glob("[0-9][0-9]_*.json")):
        if f.resolve() not in claimed:
            entries.append((f.stem, None, "—"))
            found[f.stem] = (f, None)
    for name, (path, _) in found.items():
        if path is not None:
            try:
                found[name] = (path, json.loads(path.read_text()))
            except ValueError as err:
                found[name] = (path, {"unreadable": f"{type(err).__name__}: {err}"})

    lines = ["# Measured results", "",
             "Generated by `nox -s reproduce` (and `nox -s studies`) from `data/results/`; do "
             "not edit by hand. Every value is in the notebooks' results files "
             "(`data/results/NN_name.json`, and `NN_name.csv` where a notebook writes a tidy "
             "table); how each is obtained is in the notebook of the same name.", ""]
    claims = [row for name, nb, _ in entries
              for row in _verdict_rows(name, found[name][1], results)]
    lines += ["## Claims", ""]
    if claims:
        lines += ["| notebook | " + " | ".join(VERDICT_COLUMNS.values()) + " |",
                  "|" + "---|" * (len(VERDICT_COLUMNS) + 1)] + claims
    else:
        lines.append("No notebook writes a `verdict` yet (a list of records with "
                     + ", ".join(f"`{c}`" for c in VERDICT_COLUMNS)
                     + " in its results file); until one does, the sections below give each "
                     "notebook's counts.")
    lines += ["", "## Notebooks", "",
              "| notebook | set | mode | up to date with the code | wall time (s) |",
              "|---|---|---|---|---|"]
    for name, nb, which in entries:
        mode, current, secs = _status(nb, name, found[name][1], results)
        lines.append(f"| [{name}](#{_anchor(name)}) | {which} | {mode} | {current} | {secs} |")
    lines += ["", "Wall time of the last runs: the `reproduce` set "
              f"{_minutes(reproduce.last_seconds(paper, results), len(paper))}; the studies "
              f"(`nox -s studies`) {_minutes(reproduce.last_seconds(studies, results), len(studies))}. "
              "Each is its notebook's last run: a run that found its learning runs and searches "
              "in the cache takes a fraction of the time from empty caches (the README gives "
              "those).",
              ""]

    tidy = {}
    for name, nb, _ in entries:
        csv = _first_existing([results / f"{name}.csv"]
                              + ([results / f"{nb.stem}.csv"] if nb is not None else []))
        if csv is not None:
            tidy[name] = (csv, _read_tidy(csv))

    def sections(cap: int) -> list[str]:
        out = []
        for name, _, _ in entries:
            path, data = found[name]
            body = (_tidy_section(*tidy[name], min(cap, MAX_TIDY_ROWS)) if name in tidy
                    else _counts_section(path, data, min(cap, MAX_COUNTS)))
            out += [f"### {name}", ""] + body + [""]
        return out

    for cap in range(max(MAX_COUNTS, MAX_TIDY_ROWS), -1, -1):  # cut until it fits
        body = sections(cap)
        if len(lines) + len(body) <= MAX_LINES:
            break
    return "\n".join(lines + body).rstrip("\n") + "\n"


def write_summary(results: Path) -> Path:
    """Write :func:`render` of ``results`` to ``results/SUMMARY.md`` atomically."""
    path = Path(results) / "SUMMARY.md"
    text = render(results)
    return write_atomic(path, lambda p: p.write_text(text))
