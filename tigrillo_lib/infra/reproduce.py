"""Execute the notebooks: the engine behind ``nox -s reproduce``, ``studies`` and ``smoke``.

``python -m tigrillo_lib.infra.reproduce [NAMES ...] [--set paper|studies|all] [--force]
[--full] [--smoke] [--out DIR] [--list] [--verify N]``

- Two sets of notebooks: the paper's results, ``notebooks/NN_name.py`` (``--set paper``, the
  default: ``nox -s reproduce``), and the studies beyond the paper, ``notebooks/studies/*.py``
  (``--set studies``: ``nox -s studies``); ``--set all`` is both (``nox -s smoke``). Names
  pick a subset of the set: a number (``01``), a stem (``01_simulation``), a file name
  (``01_simulation.py``) or a path from ``notebooks/`` (``studies/01``, ``studies/name.py``);
  one that names a paper notebook and a study alike is refused as ambiguous.
- A default run (neither ``--smoke`` nor ``--full``) runs the chosen notebooks with
  ``smoke=False``, writing figures to ``figures/``, metrics to ``data/results/`` and the
  executed notebooks to ``data/results/notebooks/`` (a study's to
  ``data/results/notebooks/studies/``). A notebook whose text, parameters, the versions of
  the library's result families it imported and the gait files it read (in ``data/gaits/``)
  are unchanged since its last successful run is skipped; library functions cache their
  heavy results too (:mod:`tigrillo_lib.infra.cache`), keyed on inputs and versions, not on
  code. ``--force`` re-executes and recomputes everything.
- ``--full`` is a default run that also passes ``full=True`` to each notebook declaring a
  ``full`` parameter (False in the notebook: it then runs its larger sets); the others run as
  by default. The stamp records which (``"full"``), and a run of the other kind reruns the
  notebook (its stamp differs): a notebook's results, figures and stamp are those of
  whichever of the two ran last, and SUMMARY.md says which. ``--smoke`` with ``--full`` is an
  error.
- Each successful non-smoke run writes the notebook's stamp to ``data/results/.stamps/``
  (a study's to ``.stamps/studies/``: stamps are keyed on the notebook's path under
  ``notebooks/``), which is committed with the results: what the notebook's text and
  parameters hash to, whether it ran ``--full``, its wall time (``"seconds"``), the version
  map of every result family its kernel registered (the families of the modules it
  imported, :func:`tigrillo_lib.infra.cache.family`), and the fingerprint of each gait file
  its kernel read, taken after the run (so a notebook that writes a gait file is stamped with
  what it wrote). A fresh clone can therefore tell which committed results are still what the
  code computes; a docstring edit or a move of a function changes no stamp, a version bump
  marks the notebooks that import the family as stale.
- Smoke mode (``--smoke``) runs the chosen notebooks at small size into a scratch folder
  (``--out``; its executed notebooks in ``DIR/notebooks/``) and never skips, so CI sees every
  cell run.
- ``--list`` runs nothing: it says which of the notebooks a run (with ``--full``: a
  ``--full`` run) would execute and which it would skip, and why (what changed since its
  results were made, or that only its executed copy is missing), with how long each took
  when it last ran and their total (a notebook that runs again may take far less, its
  library calls being cached), so a long job can be planned.
- ``--verify N`` runs no notebook: it recomputes ``N`` cache entries drawn at random (the
  cheap ones first) in fresh processes with empty caches and fails if any differs from what
  is stored (:func:`tigrillo_lib.infra.cache.verify`): the check that a missed version bump
  cannot hide. With ``--smoke`` (and ``--out``) it verifies the smoke run's scratch caches.

A notebook failing does not stop the others; the exit status is non-zero if any failed.
At the end a non-smoke run writes ``data/results/SUMMARY.md``
(:mod:`tigrillo_lib.infra.summary`) and every run prints the total time.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from tigrillo_lib.infra import cache, paths
from tigrillo_lib.infra.io import atomic_path, gait_fingerprint_json, write_json

NOTEBOOKS = paths.ROOT / "notebooks"
#: The studies' folder, under :data:`NOTEBOOKS`.
STUDIES = "studies"
#: The sets of notebooks ``--set`` chooses from (:func:`discover`).
SETS = ("paper", "studies", "all")
KERNEL = "tigrillo"

#: A full run's kernel appends the gait files it opens for reading to the file this names,
#: one absolute path (symlinks resolved) a line, for those below the folder named by
#: ``READS_UNDER_ENV``. It writes :data:`READS_HEADER` first, when it installs its hook, so
#: a kernel that never ran the hook is told from one that read no gait file.
READS_ENV, READS_UNDER_ENV = "TIGRILLO_GAIT_READS", "TIGRILLO_GAIT_READS_UNDER"
READS_HEADER = "# gait files read by this kernel"

#: The IPython startup file that records them (an audit hook on ``open``; it writes with
#: ``os.open``, whose own audit event names a file outside the folder, and ignores writes).
READS_STARTUP = """\
# Written by tigrillo_lib.infra.reproduce: records the gait files this kernel reads.
def _tigrillo_record_gait_reads():
    import os
    import sys

    out, under = os.environ.get("TIGRILLO_GAIT_READS"), os.environ.get("TIGRILLO_GAIT_READS_UNDER")
    if not out or not under:
        return
    under = os.path.join(os.path.realpath(under), "")
    seen = set()
    with open(out, "a") as f:
        f.write(__HEADER__ + "\\n")

    def hook(event, args):
        if event != "open" or len(args) < 3 or not isinstance(args[0], (str, bytes, os.PathLike)):
            return
        mode, flags = args[1], args[2]
        if isinstance(flags, int) and flags & (os.O_WRONLY | os.O_RDWR):
            return
        if isinstance(mode, str) and any(c in mode for c in "wax+"):
            return
        path = os.path.realpath(os.fsdecode(args[0]))
        if path.startswith(under) and path.endswith(".json") and path not in seen:
            seen.add(path)
            fd = os.open(out, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                os.write(fd, (path + "\\n").encode())
            finally:
                os.close(fd)

    sys.addaudithook(hook)


_tigrillo_record_gait_reads()
del _tigrillo_record_gait_reads
""".replace("__HEADER__", repr(READS_HEADER))


#: The IPython startup file that keeps the figures in the executed notebook, as PNG outputs
#: of the cell that made them: each figure saved as a PNG file (``Figure.savefig``, which
#: :func:`tigrillo_lib.plots.savefig` calls) is shown as that file's bytes, and a figure a
#: cell returns or displays without having saved it is drawn as Jupyter's inline backend
#: would, once. The kernel's backend stays Agg (``MPLBACKEND``) and the files are written as
#: before; only the notebook's outputs gain the images (for the site,
#: :mod:`tigrillo_lib.infra.site`).
FIGURES_STARTUP = """\
# Written by tigrillo_lib.infra.reproduce: the figures a cell saves or shows are kept as PNGs.
def _tigrillo_keep_figures():
    import functools
    import os

    from IPython import get_ipython
    from IPython.core.pylabtools import print_figure
    from IPython.display import Image, display
    from matplotlib.figure import Figure

    shell = get_ipython()
    if shell is None:
        return
    saved = Figure.savefig

    @functools.wraps(saved)
    def savefig(self, fname, *args, **kwargs):
        out = saved(self, fname, *args, **kwargs)
        if isinstance(fname, str | os.PathLike):
            fmt = kwargs.get("format") or os.path.splitext(os.fspath(fname))[1].lstrip(".")
            if str(fmt).lower() == "png":
                with open(fname, "rb") as f:
                    display(Image(data=f.read(), format="png"))
                self._tigrillo_shown = True
        return out

    def png(fig):  # None: no PNG again for a figure shown when it was saved
        return None if getattr(fig, "_tigrillo_shown", False) else print_figure(
            fig, fmt="png", base64=True)

    Figure.savefig = savefig
    shell.display_formatter.formatters["image/png"].for_type(Figure, png)


_tigrillo_keep_figures()
del _tigrillo_keep_figures
"""


def discover(which: str = "paper") -> list[Path]:
    """The project's notebooks of the set ``which`` (:data:`SETS`): ``"paper"``, the paper's
    results, ``NN_name.py`` in ``notebooks/`` in section order; ``"studies"``, the ``*.py`` in
    ``notebooks/studies/`` (but ``_``-prefixed ones) in name order; ``"all"``, both, the
    paper's first."""
    if which not in SETS:
        raise ValueError(f"notebook set {which!r}; allowed: {', '.join(SETS)}")
    paper = sorted(NOTEBOOKS.glob("[0-9][0-9]_*.py"))
    studies = sorted(p for p in (NOTEBOOKS / STUDIES).glob("*.py") if not p.name.startswith("_"))
    return {"paper": paper, "studies": studies, "all": paper + studies}[which]


def key(notebook: Path) -> str:
    """What names ``notebook``'s stamp and executed copy: its path under ``notebooks/``
    without the suffix (``01_simulation``, ``studies/09_free_run``); its stem if it lies
    elsewhere."""
    notebook = Path(notebook)
    try:
        return notebook.resolve().relative_to(NOTEBOOKS.resolve()).with_suffix("").as_posix()
    except ValueError:
        return notebook.stem


def is_study(notebook: Path) -> bool:
    """Whether ``notebook`` is one of the studies (in ``notebooks/studies/``)."""
    return key(notebook).startswith(STUDIES + "/")


def _aliases(notebook: Path) -> set[str]:
    """The names :func:`select` knows ``notebook`` by."""
    k, stem = key(notebook), notebook.stem
    number = stem.split("_", 1)[0]
    folder = k[: len(k) - len(stem)]  # "" or "studies/"
    names = {stem, notebook.name, k, f"{k}.py", f"notebooks/{k}", f"notebooks/{k}.py"}
    return names | ({number, folder + number} if number.isdigit() else set())


def select(names: list[str], which: str = "paper") -> list[Path]:
    """Notebooks of the set ``which`` (:func:`discover`) matching ``names`` (a number, stem,
    file name or path under ``notebooks/``, :func:`_aliases`); all of the set when empty."""
    available = discover(which)
    if not names:
        return available
    chosen: list[Path] = []
    for name in names:
        hits = [p for p in available if name in _aliases(p)]
        if not hits:
            allowed = ", ".join(key(p) for p in available) or "none"
            raise ValueError(f"unknown notebook {name!r} in the set {which!r}; allowed: "
                             f"{allowed} (or their numbers)")
        if len({is_study(h) for h in hits}) > 1:
            raise ValueError(f"notebook {name!r} is ambiguous: it names "
                             f"{', '.join('notebooks/' + key(h) + '.py' for h in hits)}; "
                             f"name one by its path under notebooks/ (say "
                             f"{key(hits[-1])!r})")
        chosen.extend(h for h in hits if h not in chosen)
    return chosen


def declared_parameters(notebook: Path) -> set[str]:
    """The names the cell tagged ``parameters`` of ``notebook`` assigns (what papermill can
    set); empty if it has none."""
    import ast

    import jupytext

    names: set[str] = set()
    for cell in jupytext.read(notebook).cells:
        if cell.cell_type == "code" and "parameters" in cell.metadata.get("tags", []):
            for node in ast.parse(cell.source).body:
                targets = (node.targets if isinstance(node, ast.Assign) else
                           [node.target] if isinstance(node, ast.AnnAssign) else [])
                names.update(t.id for t in targets if isinstance(t, ast.Name))
    return names


def run_parameters(notebook: Path, full: bool = False) -> dict:
    """The parameters that make a non-smoke run of ``notebook`` what it is, hashed into its
    stamp (:func:`stamp_of`): ``{"smoke": False}``, with ``"full": True`` for a ``--full``
    run (``full``) of a notebook that declares ``full`` (:func:`declared_parameters`)."""
    params: dict = {"smoke": False}
    if full and "full" in declared_parameters(notebook):
        params["full"] = True
    return params


def saved_parameters(saved: dict) -> dict:
    """The :func:`run_parameters` of the run that wrote the stamp ``saved`` (a stamp file's
    JSON): a ``--full`` run's if it says ``"full": true``, else a default run's."""
    return {"smoke": False, **({"full": True} if saved.get("full") is True else {})}


def _mode(full: bool) -> str:
    return "--full" if full else "default"


def file_fingerprint(path: Path) -> str:
    """What of a gait file a learning run uses (:func:`tigrillo_lib.infra.io.gait_fingerprint_json`),
    the hash of its bytes where it is not a gait file's JSON object, ``"missing"`` if absent."""
    try:
        raw = Path(path).read_bytes()
    except FileNotFoundError:
        return "missing"
    try:
        d = json.loads(raw)
    except ValueError:
        d = None
    return (gait_fingerprint_json(d) if isinstance(d, dict)
            else "bytes:" + hashlib.sha256(raw).hexdigest()[:16])


def gaits_fingerprint(folder: Path | None = None) -> dict[str, str]:
    """``{file name: fingerprint}`` (:func:`file_fingerprint`) of the gait files in
    ``folder`` (default ``data/gaits``)."""
    folder = paths.GAITS if folder is None else folder
    return {f.name: file_fingerprint(f) for f in sorted(folder.glob("*.json"))}


def stamp_of(notebook: Path, parameters: dict) -> str:
    """What a notebook's outputs depend on besides the gait files it reads and the library's
    result families it imports (kept beside the stamp): its text and its parameters."""
    h = hashlib.sha256()
    h.update(notebook.read_bytes())
    h.update(json.dumps(parameters, sort_keys=True).encode())
    return h.hexdigest()[:20]


def families_read(families_file: Path) -> dict[str, dict[str, int]]:
    """``{family: version map}`` of the result families a kernel registered, as it wrote them
    to ``families_file`` (:data:`tigrillo_lib.infra.cache.FAMILIES_ENV`)."""
    out: dict[str, dict[str, int]] = {}
    if families_file.exists():
        for line in families_file.read_text().splitlines():
            if line.strip():
                out.update(json.loads(line))
    return dict(sorted(out.items()))


@functools.cache
def _library_families() -> dict[str, dict[str, int]]:
    return cache.import_all()


def family_changes(recorded: dict[str, dict[str, int]]) -> list[str]:
    """Which of the ``recorded`` families' versions differ in the library now. A family the
    library does not have is one a notebook registered itself (``nbNN_...``), covered by the
    notebook's text, or one that was removed (said)."""
    now = _library_families()
    out = []
    for name, old in sorted(recorded.items()):
        if name in now and now[name] != old:
            out.append(f"{name}'s version changed ({old} -> {now[name]})")
        elif name not in now and not name.startswith("nb"):
            out.append(f"family {name} is no longer in the library")
    return out


def _rel(path: Path) -> str:
    """``path`` relative to the repository where it lies inside it (stamps name files so)."""
    path, root = Path(path).resolve(), paths.ROOT.resolve()
    return str(path.relative_to(root)) if path.is_relative_to(root) else str(path)


def gait_reads(reads_file: Path) -> dict[str, str]:
    """``{path: fingerprint now}`` of the gait files a kernel recorded in ``reads_file``.

    Fingerprints are taken after the run, so a gait file the notebook wrote is stamped with
    what it wrote. (A file read and then overwritten by the same notebook would be stamped
    with its new contents; no notebook does that.)"""
    lines = reads_file.read_text().splitlines() if reads_file.exists() else []
    if not lines or lines[0] != READS_HEADER:
        raise RuntimeError(f"{reads_file}: the kernel did not record the gait files it read "
                           f"(its IPython startup file did not run: is the kernel IPython's, "
                           f"and does it honour IPYTHONDIR?)")
    return {_rel(Path(p)): file_fingerprint(Path(p)) for p in sorted(set(lines[1:])) if p}


def stale_reasons(notebook: Path, results: Path | None = None, params: dict | None = None
                  ) -> list[str] | None:
    """Why ``notebook``'s results in ``results`` (default ``data/results``) are no longer what
    a non-smoke run with the parameters ``params`` (:func:`run_parameters`; default: a
    default run's) would compute now: ``[]`` if they are, ``None`` if it never succeeded
    there. (Results of a ``--full`` run are stale for a default run and the reverse, said.)"""
    results = paths.RESULTS if results is None else results
    params = {"smoke": False} if params is None else params
    stamp_file = stamp_path(results, notebook)
    if not stamp_file.exists():
        return None
    saved = json.loads(stamp_file.read_text())
    reasons = []
    if saved.get("stamp") != stamp_of(notebook, params):
        full, saved_full = params.get("full") is True, saved.get("full") is True
        if saved_full != full:
            reasons.append(f"its results are from a {_mode(saved_full)} run, this is a "
                           f"{_mode(full)} run")
        if saved_full == full or saved.get("stamp") != stamp_of(notebook, saved_parameters(saved)):
            reasons.append("the notebook's text or its parameters changed")
    families = saved.get("families")
    if not isinstance(families, dict):
        reasons.append("its stamp predates the record of the result families' versions")
    else:
        reasons.extend(family_changes(families))
    read = saved.get("gaits_read")
    if not isinstance(read, dict):
        reasons.append("its stamp predates the record of the gait files read")
    else:
        for p, fp in sorted(read.items()):
            now = file_fingerprint(paths.ROOT / p)
            if now != fp:
                reasons.append(f"{p} is gone" if now == "missing" else f"{p} changed")
    return reasons


def stamp_path(results: Path, notebook: Path) -> Path:
    """Where a non-smoke run keeps ``notebook``'s stamp (and the seconds it took):
    ``results/.stamps/<key>.json`` (:func:`key`: a study's under ``.stamps/studies/``)."""
    return results / ".stamps" / f"{key(notebook)}.json"


def executed_path(folder: Path, notebook: Path) -> Path:
    """Where a run keeps ``notebook`` executed: ``folder/<key>.ipynb`` (:func:`key`), with
    ``folder`` ``data/results/notebooks`` for a non-smoke run, ``DIR/notebooks`` for a smoke
    run into ``DIR``."""
    return folder / f"{key(notebook)}.ipynb"


def run_state(notebook: Path, results: Path | None = None, params: dict | None = None,
              reasons: list[str] | None = None) -> tuple[str, float | None]:
    """What a non-smoke run with ``params`` (:func:`run_parameters`; default: a default
    run's) would do with ``notebook``: ``("skip", s)`` when its results are what the code
    computes now (:func:`stale_reasons` finds nothing) and its executed copy is present,
    ``("run", s)`` otherwise, ``("new", None)`` when it never succeeded in ``results``
    (default ``data/results``). ``s``: the seconds its last successful run took.
    ``reasons``: its :func:`stale_reasons`, if the caller has them."""
    results = paths.RESULTS if results is None else results
    if reasons is None:
        reasons = stale_reasons(notebook, results, params)
    if reasons is None:
        return "new", None
    seconds = json.loads(stamp_path(results, notebook).read_text()).get("seconds")
    executed = executed_path(results / "notebooks", notebook).exists()
    return ("skip" if executed and not reasons else "run"), seconds


def last_seconds(notebooks: list[Path], results: Path | None = None) -> dict[str, float]:
    """``{key: seconds}`` (:func:`key`) of the last successful non-smoke run of each of
    ``notebooks`` that has a stamp in ``results`` (default ``data/results``) with its wall
    time."""
    results = paths.RESULTS if results is None else results
    out = {}
    for nb in notebooks:
        try:
            seconds = json.loads(stamp_path(results, nb).read_text()).get("seconds")
        except (OSError, ValueError):
            continue
        if isinstance(seconds, int | float) and not isinstance(seconds, bool):
            out[key(nb)] = float(seconds)
    return out


def total_line(notebooks: list[Path], results: Path | None = None) -> str:
    """The total of the last runs' wall times of ``notebooks`` (:func:`last_seconds`), and of
    how many of them it counts."""
    seconds = last_seconds(notebooks, results)
    total = sum(seconds.values())
    missing = len(notebooks) - len(seconds)
    return (f"their last runs took {total / 60:.1f} min ({total:.0f} s) in all"
            + (f"; {missing} of the {len(notebooks)} have no recorded time" if missing else ""))


def list_run(notebooks: list[Path], results: Path | None = None, full: bool = False
             ) -> list[str]:
    """Lines saying, for each notebook, what a non-smoke run (with ``full``: a ``--full``
    run) would do (:func:`run_state`) and why (:func:`stale_reasons`), with its last wall
    time."""
    results = paths.RESULTS if results is None else results
    lines = []
    for nb in notebooks:
        name = f"{key(nb)}.py"
        reasons = stale_reasons(nb, results, run_parameters(nb, full))
        state, seconds = run_state(nb, results, reasons=reasons)
        last = "" if seconds is None else f" (its last run: {seconds / 60:.1f} min)"
        if state == "new":
            made = results / f"{nb.stem}.json"
            lines.append(f"{name}: its results have no stamp (made before stamps were "
                         f"recorded), would run" if made.exists() else f"{name}: never run, "
                         f"would run")
        elif state == "skip":
            lines.append(f"{name}: unchanged, would be skipped{last}")
        elif reasons:
            lines.append(f"{name}: its results are stale ({'; '.join(reasons)}), "
                         f"would run{last}")
        else:
            lines.append(f"{name}: its results are up to date, its executed copy is not "
                         f"here, would run{last}")
    return lines


def execute(notebook: Path, output: Path, parameters: dict, kernel: str,
            reads: Path | None = None, families: Path | None = None) -> None:
    """Convert a py:percent notebook and execute it with papermill into ``output``.

    The executed notebook replaces ``output`` only on success; a failed run is kept as
    ``<output stem>.failed.ipynb`` (with the traceback in its cells) for reading. The kernel
    runs from a scratch ``IPYTHONDIR`` (it sees no IPython profile of the user's) whose
    startup files keep the figures the cells save or show (:data:`FIGURES_STARTUP`) and, with
    ``reads``, append the gait files it reads to that file (:data:`READS_STARTUP`).
    ``families``: a file the kernel writes the result families it registers to
    (:data:`tigrillo_lib.infra.cache.FAMILIES_ENV`).
    """
    import jupytext
    import papermill

    nb = jupytext.read(notebook)
    failed = output.with_suffix(".failed.ipynb")
    saved_env = {k: os.environ.get(k)
                 for k in ("IPYTHONDIR", READS_ENV, READS_UNDER_ENV, cache.FAMILIES_ENV)}
    with tempfile.TemporaryDirectory() as tmpdir, atomic_path(output) as out:
        src = Path(tmpdir) / notebook.with_suffix(".ipynb").name
        jupytext.write(nb, src, fmt="ipynb")
        startup = Path(tmpdir) / "ipython" / "profile_default" / "startup"
        startup.mkdir(parents=True)
        (startup / "01-tigrillo-figures.py").write_text(FIGURES_STARTUP)
        if reads is not None:
            (startup / "00-tigrillo-gait-reads.py").write_text(READS_STARTUP)
        try:
            os.environ["IPYTHONDIR"] = str(startup.parents[1])
            if reads is not None:
                os.environ.update({READS_ENV: str(reads), READS_UNDER_ENV: str(paths.GAITS)})
            if families is not None:
                os.environ[cache.FAMILIES_ENV] = str(families)
            papermill.execute_notebook(
                str(src), str(out), parameters=parameters, kernel_name=kernel,
                cwd=str(paths.ROOT), progress_bar=False, log_output=False,
            )
        except BaseException:
            if out.exists():
                os.replace(out, failed)
            raise
        finally:
            for k, v in saved_env.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
    failed.unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.infra.reproduce", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("names", nargs="*", help="notebooks to run (default: all of the set)")
    parser.add_argument("--set", dest="which", choices=SETS, default="paper",
                        help="paper: notebooks/NN_*.py (default); studies: "
                             "notebooks/studies/*.py; all: both")
    parser.add_argument("--force", action="store_true", help="re-execute and recompute caches")
    parser.add_argument("--full", action="store_true",
                        help="pass full=True to the notebooks that declare a `full` parameter")
    parser.add_argument("--smoke", action="store_true", help="small runs into a scratch folder")
    parser.add_argument("--out", type=Path, default=None, help="scratch folder for --smoke")
    parser.add_argument("--kernel", default=KERNEL, help=f"Jupyter kernel (default {KERNEL})")
    parser.add_argument("--list", action="store_true",
                        help="run nothing: say what a run would run or skip")
    parser.add_argument("--verify", type=int, default=None, metavar="N",
                        help="run nothing: recompute N cache entries drawn at random (cheap "
                             "ones first) and fail if any differs (with --smoke: the smoke "
                             "run's caches)")
    parser.add_argument("--verify-seed", type=int, default=None,
                        help="the draw of --verify (default: from the clock, printed)")
    args = parser.parse_args(argv)
    if args.smoke and args.full:
        parser.error("--smoke and --full exclude each other: --smoke runs the notebooks at "
                     "small size into a scratch folder, --full at their larger size into "
                     "data/results; give one of them")
    if args.verify is not None:
        if args.verify < 1:
            parser.error(f"--verify {args.verify}: allowed: a whole number >= 1")
        if args.names or args.force or args.list or args.full:
            parser.error("--verify runs no notebook: it takes no names, --force, --full or "
                         "--list")
        root = ((args.out or paths.ROOT / ".nox" / "smoke-out").resolve() / "results" / "cache"
                if args.smoke else cache.cache_dir())
        return 0 if cache.verify(args.verify, root, seed=args.verify_seed) else 1
    try:
        notebooks = select(args.names, args.which)
    except ValueError as err:
        parser.error(str(err))
    if not notebooks:
        where = {"paper": "notebooks/NN_*.py", "studies": "notebooks/studies/*.py"}
        print(f"[reproduce] no notebooks in the set {args.which!r} "
              f"({where.get(args.which, 'either folder')}): nothing to run", flush=True)
        return 0
    if args.list:
        if args.smoke or args.force:
            parser.error("--list says what a run would do; it takes neither --smoke nor "
                         "--force (--force runs every notebook)")
        for line in list_run(notebooks, full=args.full):
            print(f"[reproduce] {line}")
        print(f"[reproduce] {len(notebooks)} notebooks of the set {args.which!r}: "
              f"{total_line(notebooks)}")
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
        name = f"{key(nb)}.py"
        mode = {"smoke": True} if args.smoke else run_parameters(nb, args.full)
        params = {**mode, "figures_dir": str(figures), "results_dir": str(results)}
        output = executed_path(executed_dir, nb)
        if not args.smoke and not args.force and run_state(nb, results, mode)[0] == "skip":
            print(f"[reproduce] {name}: unchanged, skipped (use --force to rerun)", flush=True)
            continue
        what_run = "smoke" if args.smoke else _mode(mode.get("full", False))
        print(f"[reproduce] {name}: running ({what_run})", flush=True)
        # the stamp of the text that runs: an edit while it runs leaves the results stale
        stamp = None if args.smoke else stamp_of(nb, mode)
        t0 = time.perf_counter()
        reads = None if args.smoke else stamp_path(results, nb).with_suffix(".reads.tmp")
        families = None if args.smoke else stamp_path(results, nb).with_suffix(".families.tmp")
        if reads is not None:
            reads.parent.mkdir(parents=True, exist_ok=True)
            reads.unlink(missing_ok=True)
            families.unlink(missing_ok=True)
        try:
            execute(nb, output, params, args.kernel, reads=reads, families=families)
        except Exception as err:  # report and go on with the other notebooks
            failed.append(name)
            # papermill's error names the failing cell's exception; the executed notebook
            # (with the full traceback) is kept beside the others
            what = (f"{err.ename}: {err.evalue}" if hasattr(err, "ename")
                    else f"{type(err).__name__}: {err}")
            print(f"[reproduce] {name}: FAILED after {time.perf_counter() - t0:.0f} s: "
                  f"{what[:2000]} (see {output.with_suffix('.failed.ipynb')})", flush=True)
            continue
        timings[name] = round(time.perf_counter() - t0, 1)
        print(f"[reproduce] {name}: done in {timings[name]:.0f} s", flush=True)
        if reads is not None:
            try:
                read = gait_reads(reads)
                used = families_read(families)
            except RuntimeError as err:  # its results stand, but unstamped: it runs again
                failed.append(name)
                stamp_path(results, nb).unlink(missing_ok=True)
                print(f"[reproduce] {name}: not stamped: {err}", flush=True)
                continue
            finally:
                reads.unlink(missing_ok=True)
                families.unlink(missing_ok=True)
            write_json(stamp_path(results, nb), {"stamp": stamp, "gaits_read": read,
                                                 "families": used,
                                                 "full": mode.get("full", False),
                                                 "seconds": timings[name]})

    if not args.smoke:
        from tigrillo_lib.infra.summary import write_summary

        print(f"[reproduce] summary: {write_summary(results)}")
    total = time.perf_counter() - t_start
    print(f"[reproduce] {len(notebooks) - len(failed)}/{len(notebooks)} notebooks ok, "
          f"total {total / 60:.1f} min ({total:.0f} s)", flush=True)
    if failed:
        print(f"[reproduce] failed: {', '.join(failed)}", flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
