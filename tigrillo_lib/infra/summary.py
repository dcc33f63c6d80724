"""A generated markdown summary of every measured metric in ``data/results/NN_*.json``.

Layout (``render``): first an overview (each notebook's results file, whether it was a smoke
run, whether it is still what the code computes and its last run time, both from its stamp
in ``.stamps/`` (:func:`tigrillo_lib.infra.reproduce.stale_reasons`), and every pass/success
count found in it), then
one section per results file. Inside a section, scalars are a ``metric | value`` table,
lists of records (per-seed rows, summaries) and dicts of same-shaped dicts (per leg, per
variant) become tables with one row per record, and long number lists are abbreviated to
their length, first values and range.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from tigrillo_lib.infra.io import write_atomic

#: Lists of scalars up to this length are printed whole; longer ones abbreviated.
MAX_INLINE = 12
#: Tables wider than this many columns are split into several tables.
MAX_COLUMNS = 14
_PASS = re.compile(r"(^|[._])(n_pass|passes|pass|success|frac_pass|n_ok|n_failed)($|[._])|_pass$|^pass_")

Scalar = int | float | str | bool | None
#: Columns that identify a row go first in a table, in this order (results files are written
#: with sorted keys, so the files themselves do not keep an order).
KEY_COLUMNS = ("name", "gait", "test", "variant", "seed", "n_populations",
               "neurons_per_population", "alpha", "inter_delay", "noise_on", "level", "status",
               "passes", "success")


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


def _fmt_list(values: list) -> str:
    if len(values) <= MAX_INLINE:
        return ", ".join(_fmt(v) for v in values)
    nums = [v for v in values if isinstance(v, int | float) and not isinstance(v, bool)
            and not (isinstance(v, float) and math.isnan(v))]
    head = ", ".join(_fmt(v) for v in values[:4])
    rng = f"; range {_fmt(min(nums))} … {_fmt(max(nums))}" if nums else ""
    return f"{len(values)} values: {head}, …{rng}"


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


def _table(rows: list[dict], first: str | None = None) -> list[str]:
    cols: list[str] = []
    for r in rows:
        cols.extend(c for c in r if c not in cols)
    keys = [c for c in KEY_COLUMNS if c in cols]
    if first is not None:
        keys = [first] + [c for c in keys if c != first]
    cols = keys + [c for c in cols if c not in keys]
    n_lead = max(1, min(len(keys), MAX_COLUMNS // 2))
    lead, body = cols[:n_lead], cols[n_lead:]
    out: list[str] = []
    width = MAX_COLUMNS - len(lead)
    chunks = [body[i: i + width] for i in range(0, len(body), width)] or [[]]
    for chunk in chunks:
        cs = lead + chunk
        out += ["| " + " | ".join(f"`{c}`" for c in cs) + " |",
                "|" + "---|" * len(cs)]
        for r in rows:
            cells = []
            for c in cs:
                v = r.get(c, "")
                cells.append(_fmt_list(v) if isinstance(v, list) else ("" if c not in r else _fmt(v)))
            out.append("| " + " | ".join(cells) + " |")
        out.append("")
    return out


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


def _section(name: str, data: Any) -> list[str]:
    lines = [f"## {name}", ""]
    scalars: list[tuple[str, str]] = []
    tables: list[tuple[str, list[str]]] = []
    for path, node in _walk(data):
        if _is_records(node):
            tables.append((path, _table(node)))
        elif _is_table(node):
            rows = [{"name": k, **v} for k, v in node["__table__"].items()]
            tables.append((path, _table(rows, first="name")))
        elif isinstance(node, list):
            scalars.append((path, _fmt_list(node)))
        else:
            scalars.append((path, _fmt(node)))
    if scalars:
        lines += ["| metric | value |", "|---|---|"]
        lines += [f"| `{k}` | {v} |" for k, v in scalars]
        lines.append("")
    def order(item):  # summaries first, per-seed / per-point rows last
        last = item[0].rsplit(".", 1)[-1]
        return (0 if last.startswith("summary") else 2 if last.startswith("per_") else 1)

    for path, tab in sorted(tables, key=order):
        lines += [f"**`{path or name}`**", ""] + tab
    if not scalars and not tables:
        lines += ["(no metrics)", ""]
    return lines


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


def render(results: Path) -> str:
    """The summary markdown (module docstring) of the results files in ``results``."""
    results = Path(results)
    lines = ["# Measured results", "",
             "Generated by `nox -s reproduce` from `data/results/*.json`; do not edit by hand.",
             "Figures are in `figures/`; how each number is obtained is in the notebook of the "
             "same number.", ""]
    files = sorted(results.glob("[0-9][0-9]_*.json"))
    if not files:
        lines.append("No results yet: run `nox -s reproduce`.")
        return "\n".join(lines) + "\n"
    loaded = {}
    for f in files:
        try:
            loaded[f.stem] = json.loads(f.read_text())
        except ValueError as err:
            loaded[f.stem] = {"unreadable": f"{type(err).__name__}: {err}"}
    from tigrillo_lib.infra.reproduce import discover, stale_reasons

    notebooks = {nb.stem: nb for nb in discover()}
    lines += ["## Overview", "",
              "| results | run | up to date with the code | last run (s) | pass counts |",
              "|---|---|---|---|---|"]
    for stem, data in loaded.items():
        smoke = isinstance(data, dict) and data.get("smoke") is True
        stamp = results / ".stamps" / f"{stem}.json"
        secs = ""
        current = "" if smoke or stem not in notebooks else "not known: no stamp"
        if stamp.exists():
            try:
                secs = _fmt(float(json.loads(stamp.read_text()).get("seconds")))
            except (ValueError, TypeError):
                secs = ""
            if stem in notebooks and not smoke:
                try:
                    reasons = stale_reasons(notebooks[stem], results)
                    current = "yes" if not reasons else "**no**: " + "; ".join(reasons)
                except ValueError as err:  # a stamp that does not parse
                    current = f"not known: its stamp is unreadable ({type(err).__name__})"
        counts = "<br>".join(_pass_counts(data)) or "—"
        lines.append(f"| [{stem}](#{stem.lower()}) | {'**smoke**' if smoke else 'full'} | "
                     f"{current} | {secs} | {counts} |")
    lines.append("")
    for stem, data in loaded.items():
        lines += _section(stem, data)
    return "\n".join(lines) + "\n"


def write_summary(results: Path) -> Path:
    path = Path(results) / "SUMMARY.md"
    text = render(results)
    return write_atomic(path, lambda p: p.write_text(text))
