"""A static site of the executed notebooks: the engine behind ``nox -s site``.

``python -m tigrillo_lib.infra.site [--src DIR] [--out DIR]``

Renders every executed notebook in ``--src`` (default ``data/results/notebooks/``, where
:mod:`tigrillo_lib.infra.reproduce` keeps the notebooks of its last runs,
:func:`~tigrillo_lib.infra.reproduce.executed_path`; a smoke run into ``DIR`` keeps them in
``DIR/notebooks/``) to one static HTML page each, with nbconvert's HTML exporter (its
``lab`` template; the outputs' images are embedded in the page, as are images a markdown
cell links), into ``--out`` (default ``site/``, git-ignored): ``NN_name.html``, a study's
``studies/name.html``. Its ``index.html`` lists the pages, the paper's notebooks first and
the studies in their own table, each with its number, its title (the notebook's first
markdown heading), when it ran, whether it was a smoke, default or ``--full`` run and its
wall time, all from papermill's record in the notebook. A failed run's notebook
(``*.failed.ipynb``) is rendered too and listed as failed.

The site is built in a scratch folder beside ``--out`` and then put in its place, so a
failed build leaves the previous site as it was. ``--out`` must be new, empty or a site this
module wrote (it holds :data:`MARKER`): the folder is replaced whole.
"""

from __future__ import annotations

import argparse
import html
import re
import shutil
import sys
import tempfile
import time
from pathlib import Path

from tigrillo_lib.infra import paths, reproduce
from tigrillo_lib.infra.io import write_atomic

#: The file that marks a folder as a site this module wrote (and may replace).
MARKER = ".tigrillo-site"
SITE = paths.ROOT / "site"
_HEADING = re.compile(r"^\s{0,3}#{1,6}\s+(.+?)\s*#*\s*$", re.MULTILINE)


def page_info(nb, rel: Path) -> dict:
    """What the index says of the executed notebook ``nb`` (an ``nbformat`` node) kept at
    ``rel`` under the source folder: ``page`` (its page's path under the site), ``study``,
    ``number``, ``title`` (its first markdown heading, else its name), ``ran`` (papermill's
    end time, UTC, to the minute), ``mode`` (smoke, default or --full, from the parameters
    papermill injected), ``seconds`` (papermill's duration) and ``failed``."""
    name = rel.name.removesuffix(".ipynb")
    failed = name.endswith(".failed")
    stem = name.removesuffix(".failed")
    title = next((m.group(1) for cell in nb.cells if cell.cell_type == "markdown"
                  for m in [_HEADING.search(cell.source)] if m), stem)
    pm = nb.metadata.get("papermill") or {}
    params = pm.get("parameters") or {}
    mode = ("smoke" if params.get("smoke") is True else "--full" if params.get("full") is True
            else "default" if pm else "not known")
    ran = str(pm.get("end_time") or "")[:16].replace("T", " ")
    seconds = pm.get("duration")
    number = stem.split("_", 1)[0]
    return {"page": rel.with_suffix(".html").as_posix(), "study": rel.parts[0] == reproduce.STUDIES,
            "number": number if number.isdigit() else "", "title": title, "ran": ran,
            "mode": mode, "seconds": seconds if isinstance(seconds, int | float) else None,
            "failed": failed or bool(pm.get("exception"))}


def _index(pages: list[dict], src: Path) -> str:
    """The index page listing ``pages`` (:func:`page_info`), the studies apart."""
    def table(rows: list[dict]) -> str:
        if not rows:
            return "<p>None rendered.</p>"
        out = ["<table>", "<tr><th>#</th><th>notebook</th><th>ran (UTC)</th><th>run</th>"
               "<th>wall time</th></tr>"]
        for r in rows:
            secs = "" if r["seconds"] is None else f"{r['seconds']:.0f} s"
            failed = ' <strong class="failed">failed</strong>' if r["failed"] else ""
            out.append(f"<tr><td>{html.escape(r['number'])}</td><td><a href=\""
                       f"{html.escape(r['page'])}\">{html.escape(r['title'])}</a>{failed}</td>"
                       f"<td>{html.escape(r['ran'])}</td><td>{html.escape(r['mode'])}</td>"
                       f"<td>{secs}</td></tr>")
        return "\n".join(out + ["</table>"])

    paper = [p for p in pages if not p["study"]]
    studies = [p for p in pages if p["study"]]
    total = sum(p["seconds"] or 0 for p in paper)
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:.3em .6em;"
             "text-align:left}.failed{color:#b00}")
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Tigrillo: the executed notebooks</title>
<style>{style}</style></head><body>
<h1>Tigrillo: the executed notebooks</h1>
<p>Rendered from <code>{html.escape(reproduce._rel(src))}</code> by
<code>python -m tigrillo_lib.infra.site</code>. Each page is a notebook as its last run left
it; the measured values are also in <code>data/results/SUMMARY.md</code>.</p>
<h2>The paper's results</h2>
{table(paper)}
<p>Their wall time in all: {total / 60:.1f} min.</p>
<h2>Studies beyond the paper</h2>
{table(studies)}
</body></html>
"""


def _check_out(out: Path) -> None:
    if out.exists() and (not out.is_dir() or (any(out.iterdir())
                                              and not (out / MARKER).exists())):
        raise ValueError(f"--out {out}: it exists and is not a site this module wrote (no "
                         f"{MARKER} in it), and the site replaces its folder whole; allowed: "
                         "a new or empty folder, or an earlier site")


def render_site(src: Path, out: Path) -> list[dict]:
    """Render every executed notebook under ``src`` into the site ``out`` (module
    docstring); return their :func:`page_info`, in the index's order."""
    import nbformat
    from nbconvert import HTMLExporter

    src, out = Path(src).resolve(), Path(out).resolve()
    if not src.is_dir():
        raise ValueError(f"--src {src}: no such folder; run the notebooks first "
                         "(nox -s reproduce, or nox -s smoke into its scratch folder)")
    found = sorted(src.rglob("*.ipynb"), key=lambda p: (p.relative_to(src).parts[0]
                                                        == reproduce.STUDIES, str(p)))
    found = [p for p in found if not p.name.startswith(".")]  # no one's temporary file
    if not found:
        raise ValueError(f"--src {src}: no executed notebook (*.ipynb) in it; run the "
                         "notebooks first (nox -s reproduce, or nox -s smoke)")
    _check_out(out)
    exporter = HTMLExporter(template_name="lab", embed_images=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    build = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        pages = []
        for path in found:
            rel = path.relative_to(src)
            nb = nbformat.read(path, as_version=4)
            info = page_info(nb, rel)
            body, _ = exporter.from_notebook_node(nb, resources={
                "metadata": {"name": info["title"], "path": str(reproduce.NOTEBOOKS)}})
            write_atomic(build / info["page"], lambda p, b=body: p.write_text(b, encoding="utf-8"))
            pages.append(info)
        index = _index(pages, src)
        write_atomic(build / "index.html", lambda p: p.write_text(index, encoding="utf-8"))
        (build / MARKER).write_text("written by python -m tigrillo_lib.infra.site\n")
        for p in [build, *build.rglob("*")]:  # readable by all, as a served site is
            p.chmod(0o755 if p.is_dir() else 0o644)
        old = None
        if out.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old.", dir=out.parent))
            out.rename(old / "site")
        try:
            build.rename(out)
        except OSError:
            if old is not None:  # the previous site back in its place
                (old / "site").rename(out)
            raise
        finally:
            if old is not None:
                shutil.rmtree(old)
    finally:
        if build.exists():
            shutil.rmtree(build)
    return pages


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.infra.site", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--src", type=Path, default=paths.RESULTS / "notebooks",
                        help="the executed notebooks (default data/results/notebooks)")
    parser.add_argument("--out", type=Path, default=SITE, help="the site (default site/)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    try:
        pages = render_site(args.src, args.out)
    except ValueError as err:
        parser.error(str(err))
    failed = sum(p["failed"] for p in pages)
    print(f"[site] {len(pages)} pages ({failed} of failed runs) in {args.out.resolve()}/"
          f"index.html, in {time.perf_counter() - t0:.1f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
