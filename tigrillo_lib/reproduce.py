"""Execute the notebooks: the engine behind ``nox -s reproduce`` and ``nox -s smoke``.

``python -m tigrillo_lib.reproduce [NAMES ...] [--force] [--smoke] [--out DIR] [--list]``

- Full mode (default) runs every notebook in ``notebooks/`` (or those named: ``01``,
  ``01_simulation`` or ``01_simulation.py``) with ``smoke=False``, writing figures to
  ``figures/``, metrics to ``data/results/`` and the executed notebooks to
  ``data/results/notebooks/``. A notebook whose source, library code, parameters and the
  gait files it may learn (``data/gaits/``) are unchanged since its last successful run is
  skipped (its stamp in
  ``data/results/.stamps/``); library functions cache their heavy results too
  (:mod:`tigrillo_lib.cache`). ``--force`` re-executes and recomputes everything.
- Smoke mode (``--smoke``) runs every notebook at small size into a scratch folder and
  never skips, so CI sees every cell run.
- ``--list`` runs nothing: it says which of the notebooks a full run would execute and which
  it would skip, with how long each took when it last ran here (a notebook that runs again
  may take far less, its library calls being cached), so a long job can be planned.

A notebook failing does not stop the others; the exit status is non-zero if any failed.
At the end it writes ``data/results/SUMMARY.md`` (full mode) and prints the total time.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from . import paths
from .cache import code_version_of_source
from .io import atomic_path, gait_fingerprint_json, write_json

NOTEBOOKS = paths.ROOT / "notebooks"
KERNEL = "tigrillo"


def discover() -> list[Path]:
    """The project's notebooks, ``NN_name.py`` in ``notebooks/``, in section order."""
    return sorted(p for p in NOTEBOOKS.glob("[0-9][0-9]_*.py"))


def select(names: list[str]) -> list[Path]:
    """Notebooks matching ``names`` (number, stem or file name); all when empty."""
    available = discover()
    if not names:
        return available
    chosen = []
    for name in names:
        stem = Path(name).stem
        hits = [p for p in available if p.stem == stem or p.stem.split("_", 1)[0] == stem]
        if not hits:
            allowed = ", ".join(p.stem for p in available)
            raise ValueError(f"unknown notebook {name!r}; allowed: {allowed} (or their numbers)")
        chosen.extend(h for h in hits if h not in chosen)
    return chosen


def gaits_fingerprint(folder: Path | None = None) -> dict[str, str]:
    """``{file name: fingerprint}`` of the gait files in ``folder`` (default ``data/gaits``):
    what of each a learning run uses (:func:`tigrillo_lib.io.gait_fingerprint_json`), or the
    hash of its bytes where it is not a gait file's JSON object."""
    folder = paths.GAITS if folder is None else folder
    out = {}
    for f in sorted(folder.glob("*.json")):
        raw = f.read_bytes()
        try:
            d = json.loads(raw)
        except ValueError:
            d = None
        out[f.name] = (gait_fingerprint_json(d) if isinstance(d, dict)
                       else "bytes:" + hashlib.sha256(raw).hexdigest()[:16])
    return out


def stamp_of(notebook: Path, parameters: dict, gaits: dict[str, str] | None = None) -> str:
    """What a notebook's outputs depend on: its text, the code of the library modules it
    imports (and what they import), its parameters and the gait files in ``data/gaits``
    (``gaits``: :func:`gaits_fingerprint`, read now when None). Notebooks 02 and 09 write
    gait files that later notebooks learn: a rerun of 02 that changes a gait makes every
    later notebook run again (and 02 itself once more, from its caches)."""
    h = hashlib.sha256()
    text = notebook.read_bytes()
    h.update(text)
    h.update(code_version_of_source(text.decode()).encode())
    h.update(json.dumps(parameters, sort_keys=True).encode())
    h.update(json.dumps(gaits_fingerprint() if gaits is None else gaits, sort_keys=True).encode())
    return h.hexdigest()[:20]


def stamp_path(results: Path, notebook: Path) -> Path:
    """Where a full run keeps ``notebook``'s stamp (and the seconds it took)."""
    return results / ".stamps" / f"{notebook.stem}.json"


def full_run_state(notebook: Path, results: Path | None = None, stamp: str | None = None
                   ) -> tuple[str, float | None]:
    """What a full run would do with ``notebook``: ``("skip", s)`` when its stamp matches (its
    source, library code, parameters and gait files unchanged since it last succeeded, and its
    executed copy present), ``("run", s)`` when something changed, ``("new", None)`` when it
    never succeeded in ``results`` (default ``data/results``). ``s``: the seconds its last
    successful run took. ``stamp``: its current full-run stamp, if the caller has it
    (:func:`stamp_of` otherwise)."""
    results = paths.RESULTS if results is None else results
    stamp_file = stamp_path(results, notebook)
    if not stamp_file.exists():
        return "new", None
    saved = json.loads(stamp_file.read_text())
    seconds = saved.get("seconds")
    if stamp is None:
        stamp = stamp_of(notebook, {"smoke": False})
    up_to_date = (saved.get("stamp") == stamp
                  and (results / "notebooks" / f"{notebook.stem}.ipynb").exists())
    return ("skip" if up_to_date else "run"), seconds


def list_full_run(notebooks: list[Path], results: Path | None = None) -> list[str]:
    """Lines saying, for each notebook, what a full run would do (:func:`full_run_state`)."""
    lines = []
    for nb in notebooks:
        state, seconds = full_run_state(nb, results)
        last = "" if seconds is None else f" (its last run here: {seconds / 60:.1f} min)"
        lines.append({"skip": f"{nb.name}: unchanged, would be skipped{last}",
                      "run": f"{nb.name}: changed since its last run, would run{last}",
                      "new": f"{nb.name}: never run here, would run"}[state])
    return lines


def execute(notebook: Path, output: Path, parameters: dict, kernel: str) -> None:
    """Convert a py:percent notebook and execute it with papermill into ``output``.

    The executed notebook replaces ``output`` only on success; a failed run is kept as
    ``<output stem>.failed.ipynb`` (with the traceback in its cells) for reading.
    """
    import jupytext
    import papermill

    nb = jupytext.read(notebook)
    failed = output.with_suffix(".failed.ipynb")
    with tempfile.TemporaryDirectory() as tmpdir, atomic_path(output) as out:
        src = Path(tmpdir) / notebook.with_suffix(".ipynb").name
        jupytext.write(nb, src, fmt="ipynb")
        try:
            papermill.execute_notebook(
                str(src), str(out), parameters=parameters, kernel_name=kernel,
                cwd=str(paths.ROOT), progress_bar=False, log_output=False,
            )
        except BaseException:
            if out.exists():
                os.replace(out, failed)
            raise
    failed.unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.reproduce", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("names", nargs="*", help="notebooks to run (default: all)")
    parser.add_argument("--force", action="store_true", help="re-execute and recompute caches")
    parser.add_argument("--smoke", action="store_true", help="small runs into a scratch folder")
    parser.add_argument("--out", type=Path, default=None, help="scratch folder for --smoke")
    parser.add_argument("--kernel", default=KERNEL, help=f"Jupyter kernel (default {KERNEL})")
    parser.add_argument("--list", action="store_true",
                        help="run nothing: say what a full run would run or skip")
    args = parser.parse_args(argv)
    try:
        notebooks = select(args.names)
    except ValueError as err:
        parser.error(str(err))
    if args.list:
        if args.smoke or args.force:
            parser.error("--list says what a full run would do; it takes neither --smoke nor "
                         "--force (--force runs every notebook)")
        for line in list_full_run(notebooks):
            print(f"[reproduce] {line}")
        return 0

    if args.smoke:
        out = (args.out or paths.ROOT / ".nox" / "smoke-out").resolve()
        figures, results = out / "figures", out / "results"
        os.environ["TIGRILLO_RESULTS"] = str(results)  # caches go to scratch too
        executed_dir = out / "notebooks"
    else:
        figures, results = paths.FIGURES, paths.RESULTS
        executed_dir = results / "notebooks"
    if args.force:
        os.environ["TIGRILLO_FORCE"] = "1"  # inherited by the kernels

    t_start = time.perf_counter()
    failed, timings = [], {}
    for nb in notebooks:
        params = {"smoke": bool(args.smoke), "figures_dir": str(figures),
                  "results_dir": str(results)}
        stamp = stamp_of(nb, {k: v for k, v in params.items() if k == "smoke"})
        output = executed_dir / f"{nb.stem}.ipynb"
        if not args.smoke and not args.force and full_run_state(nb, results, stamp)[0] == "skip":
            print(f"[reproduce] {nb.name}: unchanged, skipped (use --force to rerun)", flush=True)
            continue
        print(f"[reproduce] {nb.name}: running ({'smoke' if args.smoke else 'full'})", flush=True)
        t0 = time.perf_counter()
        try:
            execute(nb, output, params, args.kernel)
        except Exception as err:  # report and go on with the other notebooks
            failed.append(nb.name)
            # papermill's error names the failing cell's exception; the executed notebook
            # (with the full traceback) is kept beside the others
            what = (f"{err.ename}: {err.evalue}" if hasattr(err, "ename")
                    else f"{type(err).__name__}: {err}")
            print(f"[reproduce] {nb.name}: FAILED after {time.perf_counter() - t0:.0f} s: "
                  f"{what[:2000]} (see {output.with_suffix('.failed.ipynb')})", flush=True)
            continue
        timings[nb.stem] = round(time.perf_counter() - t0, 1)
        print(f"[reproduce] {nb.name}: done in {timings[nb.stem]:.0f} s", flush=True)
        if not args.smoke:
            write_json(stamp_path(results, nb), {"stamp": stamp, "seconds": timings[nb.stem]})

    if not args.smoke:
        from .summary import write_summary

        print(f"[reproduce] summary: {write_summary(results)}")
    total = time.perf_counter() - t_start
    print(f"[reproduce] {len(notebooks) - len(failed)}/{len(notebooks)} notebooks ok, "
          f"total {total / 60:.1f} min ({total:.0f} s)", flush=True)
    if failed:
        print(f"[reproduce] failed: {', '.join(failed)}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
