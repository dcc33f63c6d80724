"""The plumbing: atomic writes, the result cache, notebook selection, the summary."""

from __future__ import annotations

import json
import pickle

import pytest

from tigrillo_lib import gaits
from tigrillo_lib.infra import cache, io, notebook, paths, reproduce, summary


def test_write_json_is_atomic_and_leaves_no_temp(tmp_path):
    target = tmp_path / "sub" / "r.json"
    io.write_json(target, {"b": 1, "a": [1.5, 2]})
    assert json.loads(target.read_text()) == {"a": [1.5, 2], "b": 1}
    assert [p.name for p in target.parent.iterdir()] == ["r.json"]


def test_failed_write_keeps_old_file(tmp_path):
    target = tmp_path / "r.txt"
    target.write_text("old")

    def boom(p):
        p.write_text("half")
        raise RuntimeError("interrupted")

    with pytest.raises(RuntimeError):
        io.write_atomic(target, boom)
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["r.txt"]


V1 = {"t_family": 1}


def test_cached_computes_once_per_config_and_version(tmp_path, monkeypatch):
    monkeypatch.setenv("TIGRILLO_CACHE", str(tmp_path))
    monkeypatch.delenv("TIGRILLO_FORCE", raising=False)
    calls = []

    def compute(x):
        calls.append(x)
        return {"x": x}

    assert cache.cached("t", {"x": 1}, lambda: compute(1), version=V1) == {"x": 1}
    assert cache.cached("t", {"x": 1}, lambda: compute(1), version=V1) == {"x": 1}
    assert cache.cached("t", {"x": 2}, lambda: compute(2), version=V1) == {"x": 2}
    assert calls == [1, 2]
    cache.cached("t", {"x": 1}, lambda: compute(1), version={"t_family": 2})  # a bump
    assert calls == [1, 2, 1]
    monkeypatch.setenv("TIGRILLO_FORCE", "1")
    cache.cached("t", {"x": 1}, lambda: compute(1), version=V1)
    assert calls == [1, 2, 1, 1]
    assert sorted(p.suffix for p in (tmp_path / "t").iterdir()) == [".pkl", ".pkl", ".pkl",
                                                                   ".recipe", ".recipe", ".recipe"]


def test_config_hash_depends_on_values_and_version_not_key_order():
    assert cache.config_hash({"a": 1, "b": 2}) == cache.config_hash({"b": 2, "a": 1})
    assert cache.config_hash({"a": 1}) != cache.config_hash({"a": 2})
    assert cache.config_hash({"a": 1}, V1) != cache.config_hash({"a": 1}, {"t_family": 2})
    assert cache.config_hash({"a": 1}, V1) != cache.config_hash({"a": 1})


def test_a_dataclass_is_keyed_by_its_fields_and_class_name_not_its_module():
    import dataclasses

    @dataclasses.dataclass(frozen=True)
    class Exp:
        seed: int = 0

    moved = dataclasses.make_dataclass("Exp", [("seed", int, 0)], frozen=True)
    moved.__module__ = "tigrillo_lib.somewhere_else"
    assert cache.config_hash(Exp(), V1) == cache.config_hash(moved(), V1)
    assert cache.config_hash(Exp(1), V1) != cache.config_hash(Exp(), V1)


def test_family_merges_its_dependencies_and_refuses_contradictions():
    a = cache.family("t_dep_a", 1)
    b = cache.family("t_dep_b", 3, a)
    assert b == {"t_dep_a": 1, "t_dep_b": 3}
    assert cache.family("t_dep_b", 3, a) == b  # registered again, the same: fine
    assert cache.registry()["t_dep_b"] == b
    with pytest.raises(ValueError, match="registered twice with different versions"):
        cache.family("t_dep_b", 4, a)
    with pytest.raises(ValueError, match="dependency 't_dep_a' at versions 1 and 2"):
        cache.family("t_dep_c", 1, a, {"t_dep_a": 2})
    for bad in (0, -1, 1.5, True, "1"):
        with pytest.raises(ValueError, match="version must be an int >= 1"):
            cache.family("t_dep_d", bad)
    with pytest.raises(ValueError, match="family name must be a plain lower-case word"):
        cache.family("Bad Name", 1)
    assert cache.merged(a, b) == b
    with pytest.raises(ValueError, match="disagree on 't_dep_a'"):
        cache.merged(a, {"t_dep_a": 2})


def test_cached_rejects_bad_names_and_versions(tmp_path, monkeypatch):
    monkeypatch.setenv("TIGRILLO_CACHE", str(tmp_path))
    with pytest.raises(ValueError, match="cache name"):
        cache.cached("../x", {}, dict, version=V1)
    for bad in ({}, "1", {"a": "1"}, None):
        with pytest.raises(ValueError, match="version must be a family's version map"):
            cache.cached("t", {}, dict, version=bad)
    with pytest.raises(TypeError):
        cache.cached("t", {}, dict)  # a version is required


def test_version_of_names_the_module_of_an_objects_class():
    from tigrillo_lib import closed_learning, experiments

    kw = dict(n_populations=18, open_loop_s=1.0, ramp_s=1.0, test_s=20.0)
    exp = experiments.notebook_experiment("walking", "tuned", **kw)
    assert cache.version_of(exp) == experiments.VERSION
    closed = closed_learning.experiment("walking", "tuned", closed_learn_s=1.0, **kw)
    assert cache.version_of(closed) == closed_learning.VERSION
    assert {"closed_learning", "experiments", "loop"} <= set(closed_learning.VERSION)
    with pytest.raises(ValueError, match="its module has no VERSION"):
        cache.version_of(object())


def test_an_entry_written_before_its_module_moved_loads_under_the_new_name(tmp_path, monkeypatch):
    from tigrillo_lib import closed_learning, experiments

    monkeypatch.setenv("TIGRILLO_CACHE", str(tmp_path))
    exp = closed_learning.experiment("walking", "tuned", closed_learn_s=1.0, n_populations=18,
                                     open_loop_s=1.0, ramp_s=1.0, test_s=20.0)
    old = "tigrillo_lib.studies.closed_learning"  # where the class lived when it was written
    assert cache.MOVED[old] == closed_learning.__name__
    # protocol 0 names each class's module in plain text: write the entry as the old code did
    blob = pickle.dumps(exp, protocol=0).replace(closed_learning.__name__.encode(), old.encode())
    assert old.encode() in blob
    with pytest.raises(ModuleNotFoundError):
        pickle.loads(blob)  # plain pickle cannot read it any more
    path = cache.entry_path("closed_learning", {"x": 1}, closed_learning.VERSION)
    path.parent.mkdir(parents=True)
    path.write_bytes(blob)
    got = cache.cached("closed_learning", {"x": 1}, lambda: pytest.fail("recomputed"),
                       version=closed_learning.VERSION)
    assert type(got) is closed_learning.ClosedLearningExperiment and got == exp
    assert isinstance(got, experiments.GaitExperiment)


# A copy of the library, edited, in a fresh process: what its families and keys are there.
_PROBE = """
import json, sys
from tigrillo_lib.infra import cache
import tigrillo_lib
assert tigrillo_lib.__file__.startswith(sys.argv[1]), tigrillo_lib.__file__
fam = cache.import_all()
print(json.dumps({"file": tigrillo_lib.__file__, "families": fam,
                  "keys": {n: cache.config_hash({"probe": 1}, v) for n, v in fam.items()}}))
"""


def _probe(root):
    import subprocess
    import sys

    run = subprocess.run([sys.executable, "-c", _PROBE, str(root)], capture_output=True,
                         text=True, cwd=root, env={**reproduce.os.environ, "PYTHONPATH": str(root)})
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_docstring_edits_and_moves_keep_every_key_a_bump_moves_exactly_its_dependents(tmp_path):
    import shutil

    src = reproduce.paths.ROOT / "tigrillo_lib"
    lib = tmp_path / "tigrillo_lib"
    shutil.copytree(src, lib, ignore=shutil.ignore_patterns("__pycache__"))
    before = _probe(tmp_path)
    assert {"experiments", "loop", "gaits", "closed_learning"} <= set(before["families"])
    # a docstring and a comment in every module, and a function moved to another module
    for f in lib.rglob("*.py"):
        text = f.read_text()
        f.write_text(text.replace('"""', '"""Edited. ', 1) + "\n# a comment added\n")
    exp = lib / "experiments.py"
    text = exp.read_text()
    head, sep, rest = text.partition("def gait_fingerprint(")
    body, sep2, tail = rest.partition("\ndef ")
    (lib / "fingerprints.py").write_text("from tigrillo_lib.infra.io import "
                                         "gait_fingerprint_json  # noqa: F401\n"
                                         "from pathlib import Path  # noqa: F401\n"
                                         "import json  # noqa: F401\n\n\ndef gait_fingerprint("
                                         + body)
    exp.write_text(head + "from tigrillo_lib.fingerprints import gait_fingerprint  # noqa\n"
                   + sep2 + tail)
    edited = _probe(tmp_path)
    assert edited["families"] == before["families"] and edited["keys"] == before["keys"]
    # a bump of one family: exactly the keys of the families that list it change
    exp.write_text(exp.read_text().replace('VERSION = family("experiments", 1,',
                                           'VERSION = family("experiments", 2,', 1))
    bumped = _probe(tmp_path)
    moved = {n for n in before["keys"] if bumped["keys"][n] != before["keys"][n]}
    assert moved == {n for n, v in before["families"].items() if "experiments" in v}
    assert {"experiments", "control", "closed_learning", "flip_learning"} <= moved
    assert not {"gaits", "loop", "cpg", "body", "snn"} & moved


def test_verify_recomputes_entries_and_catches_a_missed_bump(tmp_path, monkeypatch, capsys):
    import functools
    import pickle

    monkeypatch.setenv("TIGRILLO_CACHE", str(tmp_path))
    monkeypatch.delenv("TIGRILLO_FORCE", raising=False)
    for n in range(3):  # a library function, so the recipe pickles by reference
        cache.cached("t", {"n": n}, functools.partial(cache.to_jsonable, {"n": n, "wall_s": n}),
                     version=V1)
    assert len(cache.entries()) == 3
    assert cache.choose(2, seed=1) == cache.choose(2, seed=1) and len(cache.choose(5)) == 3
    assert cache.verify(3, seed=0)
    out = capsys.readouterr().out
    assert out.count(": same (") == 3
    # a result that is no longer what its recipe computes (the code changed, no bump)
    entry = cache.entry_path("t", {"n": 1}, V1)
    entry.write_bytes(pickle.dumps({"n": 2, "wall_s": 1}))
    assert not cache.verify(3, seed=0)
    assert "t/" + entry.stem + ": DIFFERS" in capsys.readouterr().out
    with pytest.raises(ValueError, match="n must be an int >= 1"):
        cache.choose(0)


def test_differences_are_bit_for_bit_and_skip_timings():
    import numpy as np
    import pandas as pd

    a = {"x": np.array([1.0, np.nan]), "wall_s": 1.0, "df": pd.DataFrame({"m": [1.0], "rest_s": [2]})}
    b = {"x": np.array([1.0, np.nan]), "wall_s": 9.0, "df": pd.DataFrame({"m": [1.0], "rest_s": [5]})}
    assert cache.differences(a, b) == []
    b["x"] = np.array([1.0 + 1e-15, np.nan])
    assert cache.differences(a, b) == ["result['x']: 1 of 2 values differ"]
    b["x"], b["df"] = a["x"], pd.DataFrame({"m": [1.5], "rest_s": [5]})
    assert "result['df']" in cache.differences(a, b)[0]


def test_select_notebooks_by_number_and_name():
    available = reproduce.discover()
    if not available:
        pytest.skip("no notebooks yet")
    first = available[0]
    assert reproduce.select([first.stem[:2]]) == [first]
    assert reproduce.select([first.name]) == [first]
    with pytest.raises(ValueError, match="unknown notebook"):
        reproduce.select(["99_nope"])


def test_summary_gives_a_results_files_pass_counts(tmp_path):
    io.write_json(tmp_path / "01_sim.json", {"stand": {"height_m": 0.123456, "n_pass": 3},
                                             "rows": [{"seed": 0, "passes": True},
                                                      {"seed": 1, "passes": False}]})
    text = summary.render(tmp_path)
    assert "### 01_sim" in text and "- `stand.n_pass` = 3" in text
    assert "- `rows`: 1/2 rows passes" in text and "height_m" not in text


def test_summary_names_list_elements_by_their_labels(tmp_path):
    # candidates whose status is a dict are not a table: each is named by its string fields
    cands = [{"gait": "walking", "schedule": "r120", "status": {"learning": "ok"}, "passes": 2},
             {"gait": "walking", "schedule": "r240", "status": {"learning": "ok"}, "passes": 5}]
    same = [{"gait": "walking", "status": {}, "passes": 1}, {"gait": "walking", "status": {}, "passes": 3}]
    io.write_json(tmp_path / "10_x.json", {"candidates": cands, "same": same})
    text = summary.render(tmp_path)
    assert "`candidates[walking r240].passes` = 5" in text
    assert "`candidates[walking r120].passes` = 2" in text
    assert "`same[1].passes` = 3" in text  # labels that do not tell elements apart: indices


def test_a_gait_file_is_fingerprinted_by_what_learning_uses(tmp_path):
    folder = tmp_path / "gaits"
    folder.mkdir()
    gait = {"gait": "walking", "params": {"frequency_hz": 1.44}, "cpg_config": {},
            "body_variant": {}, "search": {"wall_s": 1.0}}
    f = folder / "walking.json"
    f.write_text(json.dumps(gait))
    a = reproduce.file_fingerprint(f)
    # the search log or timings of a rewritten file leave the fingerprint as it was ...
    f.write_text(json.dumps({**gait, "search": {"wall_s": 2.0}}))
    assert reproduce.file_fingerprint(f) == a
    # ... what a learning run uses, a broken file or none at all do not
    f.write_text(json.dumps({**gait, "params": {"frequency_hz": 1.5}}))
    b = reproduce.file_fingerprint(f)
    (folder / "bounding.json").write_text("{not json")
    assert len({a, b}) == 2 and reproduce.file_fingerprint(folder / "bounding.json").startswith("bytes:")
    assert reproduce.file_fingerprint(folder / "nope.json") == "missing"
    assert reproduce.gaits_fingerprint(folder) == {"bounding.json": reproduce.file_fingerprint(
        folder / "bounding.json"), "walking.json": b}
    # the project's own gait files are read by default
    assert set(reproduce.gaits_fingerprint()) >= {"walking.json", "bounding.json"}


def test_the_kernel_records_the_gait_files_it_reads_and_not_those_it_writes(tmp_path, monkeypatch):
    pytest.importorskip("papermill")
    import nbformat

    gaits_dir = tmp_path / "gaits"
    gaits_dir.mkdir()
    for name in ("walking", "bounding", "unread"):
        (gaits_dir / f"{name}.json").write_text("{}")
    (tmp_path / "elsewhere.json").write_text("{}")
    monkeypatch.setattr(reproduce.paths, "GAITS", gaits_dir)
    code = (f"import json, pathlib\n"
            f"g = pathlib.Path({str(gaits_dir)!r})\n"
            f"json.loads((g / 'walking.json').read_text())\n"
            f"open(g / 'bounding.json', 'rb').read()\n"
            f"open(g / 'written.json', 'w').write('{{}}')\n"
            f"pathlib.Path({str(tmp_path / 'elsewhere.json')!r}).read_text()\n")
    nb = tmp_path / "99_probe.py"
    nb.write_text("# %%\n" + code)
    reads = tmp_path / "reads.tmp"
    env_before = {k: reproduce.os.environ.get(k)
                  for k in ("IPYTHONDIR", reproduce.READS_ENV, reproduce.READS_UNDER_ENV)}
    reproduce.execute(nb, tmp_path / "out.ipynb", {}, "python3", reads=reads)
    header, *lines = reads.read_text().splitlines()
    assert header == reproduce.READS_HEADER
    real = gaits_dir.resolve()  # recorded with symlinks resolved
    assert sorted(lines) == [str(real / "bounding.json"), str(real / "walking.json")]
    monkeypatch.setattr(reproduce.paths, "ROOT", tmp_path)
    assert reproduce.gait_reads(reads) == {
        "gaits/bounding.json": reproduce.file_fingerprint(gaits_dir / "bounding.json"),
        "gaits/walking.json": reproduce.file_fingerprint(gaits_dir / "walking.json")}
    assert nbformat.read(tmp_path / "out.ipynb", as_version=4).cells
    assert {k: reproduce.os.environ.get(k) for k in env_before} == env_before  # set back
    # without `reads` nothing is recorded; a kernel that recorded nothing is an error, not
    # "read no gait file"
    reads.unlink()
    reproduce.execute(nb, tmp_path / "out.ipynb", {}, "python3")
    assert not reads.exists()
    with pytest.raises(RuntimeError, match="did not record the gait files it read"):
        reproduce.gait_reads(reads)
    # a failing notebook sets the environment back too
    nb.write_text("# %%\nraise SystemError('boom')\n")
    with pytest.raises(Exception, match="boom"):
        reproduce.execute(nb, tmp_path / "out.ipynb", {}, "python3", reads=reads)
    assert {k: reproduce.os.environ.get(k) for k in env_before} == env_before


def test_list_says_what_a_full_run_would_run_and_why_without_running_it(tmp_path, capsys,
                                                                        monkeypatch):
    nb = reproduce.discover()[0]
    assert reproduce.run_state(nb, tmp_path) == ("new", None)
    assert reproduce.stale_reasons(nb, tmp_path) is None
    assert reproduce.list_run([nb], tmp_path) == [f"{nb.name}: never run, would run"]
    io.write_json(tmp_path / f"{nb.stem}.json", {"x": 1})  # results from before the stamps
    assert reproduce.list_run([nb], tmp_path) == [
        f"{nb.name}: its results have no stamp (made before stamps were recorded), would run"]
    stamps, executed = tmp_path / ".stamps", tmp_path / "notebooks"
    stamps.mkdir()
    executed.mkdir()
    monkeypatch.setattr(reproduce.paths, "ROOT", tmp_path)  # stamps name gait files from here
    gait = tmp_path / "walking.json"
    gait.write_text(json.dumps({"params": {"frequency_hz": 1.44}}))
    stamp = reproduce.stamp_of(nb, {"smoke": False})
    families = {"gaits": dict(gaits.VERSION), "nb01_own": {"nb01_own": 1}}
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": stamp, "seconds": 120.0,
                                               "families": families,
                                               "gaits_read": {"walking.json": reproduce.file_fingerprint(gait)}})
    assert reproduce.stale_reasons(nb, tmp_path) == []
    assert reproduce.run_state(nb, tmp_path) == ("run", 120.0)  # its executed copy is gone
    assert reproduce.list_run([nb], tmp_path) == [
        f"{nb.name}: its results are up to date, its executed copy is not here, would run "
        f"(its last run: 2.0 min)"]
    (executed / f"{nb.stem}.ipynb").write_text("{}")
    assert reproduce.run_state(nb, tmp_path) == ("skip", 120.0)
    assert reproduce.list_run([nb], tmp_path) == [
        f"{nb.name}: unchanged, would be skipped (its last run: 2.0 min)"]
    # a gait file it read is rewritten with other parameters, or removed
    gait.write_text(json.dumps({"params": {"frequency_hz": 1.5}}))
    assert reproduce.stale_reasons(nb, tmp_path) == ["walking.json changed"]
    assert reproduce.run_state(nb, tmp_path) == ("run", 120.0)
    gait.unlink()
    assert reproduce.stale_reasons(nb, tmp_path) == ["walking.json is gone"]
    # a family it imported was bumped since (the notebook's own family is its text's business)
    stale = {**families, "gaits": {**gaits.VERSION, "gaits": gaits.VERSION["gaits"] - 1}}
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": stamp, "seconds": 120.0,
                                               "families": stale, "gaits_read": {}})
    assert reproduce.stale_reasons(nb, tmp_path) == [
        f"gaits's version changed ({stale['gaits']} -> {dict(gaits.VERSION)})"]
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": "something else", "seconds": 90.0})
    assert reproduce.list_run([nb], tmp_path) == [
        f"{nb.name}: its results are stale (the notebook's text or its parameters changed; its "
        f"stamp predates the record of the result families' versions; its stamp predates the "
        f"record of the gait files read), would run (its last run: 1.5 min)"]
    # the command runs nothing and says so for each notebook named
    assert reproduce.main(["--list", nb.stem[:2]]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"[reproduce] {nb.name}: ") and "would" in out and "notebooks ok" not in out
    with pytest.raises(SystemExit):
        reproduce.main(["--list", "--smoke"])
    assert "neither --smoke nor --force" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        reproduce.main(["--smoke", "--full", nb.stem[:2]])
    assert "--smoke and --full exclude each other" in capsys.readouterr().err


def test_the_summary_says_which_results_are_still_what_the_code_computes(tmp_path):
    nb = reproduce.discover()[0]
    io.write_json(tmp_path / f"{nb.stem}.json", {"smoke": False, "x": 1})
    head = f"| [{nb.stem}](#{nb.stem.lower()}) | paper |"
    assert f"{head} default | not known: no stamp |  |" in summary.render(tmp_path)
    stamps = tmp_path / ".stamps"
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": reproduce.stamp_of(nb, {"smoke": False}),
                                               "gaits_read": {}, "families": {},
                                               "seconds": 12.0})
    assert f"{head} default | yes | 12 |" in summary.render(tmp_path)
    # a --full run's results are up to date as what a --full run computes
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": reproduce.stamp_of(
        nb, {"smoke": False, "full": True}), "full": True, "gaits_read": {}, "families": {},
        "seconds": 30.0})
    assert f"{head} --full | yes | 30 |" in summary.render(tmp_path)
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": "old", "gaits_read": {}, "families": {},
                                               "seconds": 12.0})
    assert ("| default | **no**: the notebook's text or its parameters changed | 12 |"
            in summary.render(tmp_path))
    (stamps / f"{nb.stem}.json").write_text("{broken")
    assert "| default | not known: its stamp is unreadable (JSONDecodeError) |  |" in summary.render(
        tmp_path)
    io.write_json(tmp_path / f"{nb.stem}.json", {"smoke": True, "x": 1})
    assert f"{head} **smoke** |  |  |" in summary.render(tmp_path)


def test_a_run_whose_kernel_recorded_no_reads_is_reported_and_left_unstamped(tmp_path, monkeypatch,
                                                                             capsys):
    monkeypatch.setattr(reproduce.paths, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(reproduce.paths, "FIGURES", tmp_path / "figures")
    nb = reproduce.discover()[0]
    old = reproduce.stamp_path(tmp_path / "results", nb)
    io.write_json(old, {"stamp": "an earlier run", "gaits_read": {}, "seconds": 1.0})

    def kernel_without_hook(notebook, output, parameters, kernel, reads=None, families=None):
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text("{}")  # it ran, but its startup file did not

    monkeypatch.setattr(reproduce, "execute", kernel_without_hook)
    assert reproduce.main([nb.stem[:2]]) == 1  # its stamp is stale: it runs
    out = capsys.readouterr().out
    assert f"{nb.name}: not stamped:" in out and "did not record the gait files" in out
    assert not old.exists() and not list(old.parent.glob("*.tmp"))


def test_a_notebook_edited_while_it_runs_is_stamped_with_the_text_that_ran(tmp_path, monkeypatch):
    root = _notebooks(tmp_path, monkeypatch, {"01_a.py": PARAMS})
    a = root / "01_a.py"
    results = tmp_path / "results"
    monkeypatch.setattr(reproduce.paths, "RESULTS", results)
    monkeypatch.setattr(reproduce.paths, "FIGURES", tmp_path / "figures")
    before = reproduce.stamp_of(a, {"smoke": False})

    def edited_while_running(notebook, output, parameters, kernel, reads=None, families=None):
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text("{}")
        reads.write_text(reproduce.READS_HEADER + "\n")
        io.write_json(results / f"{notebook.stem}.json", {"smoke": False})
        notebook.write_text(notebook.read_text() + "\n# %%\nprint('added while it ran')\n")

    monkeypatch.setattr(reproduce, "execute", edited_while_running)
    assert reproduce.main([]) == 0
    saved = json.loads(reproduce.stamp_path(results, a).read_text())
    assert saved["stamp"] == before != reproduce.stamp_of(a, {"smoke": False})
    assert reproduce.run_state(a, results, {"smoke": False})[0] != "skip"  # the edit runs next


def test_the_core_never_imports_the_studies():
    import ast

    root = reproduce.paths.ROOT / "tigrillo_lib"
    offenders = []
    for f in sorted(root.rglob("*.py")):
        if "studies" in f.relative_to(root).parts:
            continue
        for node in ast.walk(ast.parse(f.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import) else
                     [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            names += ([f"{node.module}.{a.name}" for a in node.names]
                      if isinstance(node, ast.ImportFrom) and node.module else [])
            names += ([a.name for a in node.names]  # from . import studies
                      if isinstance(node, ast.ImportFrom) and node.level else [])
            if any(n.startswith("tigrillo_lib.studies") or n == "studies" for n in names):
                offenders.append(f"{f.relative_to(root)}:{node.lineno}")
    assert offenders == []


def test_records_write_every_missing_value_as_null_and_numbers_as_pythons():
    import numpy as np
    import pandas as pd

    frame = pd.DataFrame({"x": [1.5, np.nan], "n": pd.array([3, None], dtype="Int64"),
                          "k": np.array([1, 2], dtype=np.int64), "s": ["a", None]})
    rows = io.records(frame)
    assert rows == [{"x": 1.5, "n": 3, "k": 1, "s": "a"},
                    {"x": None, "n": None, "k": 2, "s": None}]
    assert type(rows[0]["k"]) is int and type(rows[0]["n"]) is int
    json.dumps(rows, allow_nan=False)  # what write_json would refuse, had a NaN stayed
    assert io.records(frame.iloc[:0]) == []
    with pytest.raises(ValueError, match="frame = list .*allowed: a pandas DataFrame"):
        io.records([{"x": 1}])


def test_shown_is_relative_inside_the_repository_and_absolute_outside(tmp_path):
    from tigrillo_lib.infra import paths

    assert io.shown("data/gaits/bounding.json") == "data/gaits/bounding.json"
    assert io.shown(paths.ROOT / "notebooks" / "x.py") == "notebooks/x.py"
    assert io.shown(tmp_path / "g.json") == str(tmp_path / "g.json")
    for bad in ("", None, 3):
        with pytest.raises(ValueError, match="path = .*allowed: a non-empty str or path"):
            io.shown(bad)


def _notebooks(tmp_path, monkeypatch, texts: dict[str, str]):
    """Temporary notebooks (``{path under notebooks/: text}``) in place of the project's."""
    root = tmp_path / "notebooks"
    for rel, text in texts.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    monkeypatch.setattr(reproduce, "NOTEBOOKS", root)
    return root


PARAMS = '# %% tags=["parameters"]\nsmoke = False\n'
PARAMS_FULL = '# %% tags=["parameters"]\nsmoke = False\nfull: bool = False\n'


def test_the_studies_are_a_set_apart_named_by_their_path(tmp_path, monkeypatch, capsys):
    root = _notebooks(tmp_path, monkeypatch, {
        "01_sim.py": PARAMS, "02_gait.py": PARAMS, "notes.py": PARAMS,
        "studies/01_robust.py": PARAMS, "studies/push_walk.py": PARAMS,
        "studies/_helpers.py": "x = 1\n"})
    paper = [root / "01_sim.py", root / "02_gait.py"]
    studies = [root / "studies/01_robust.py", root / "studies/push_walk.py"]
    assert reproduce.discover() == reproduce.discover("paper") == paper
    assert reproduce.discover("studies") == studies
    assert reproduce.discover("all") == paper + studies
    with pytest.raises(ValueError, match="notebook set 'both'; allowed: paper, studies, all"):
        reproduce.discover("both")
    assert [reproduce.key(p) for p in studies] == ["studies/01_robust", "studies/push_walk"]
    assert [reproduce.is_study(p) for p in paper + studies] == [False, False, True, True]
    # by number, stem, file name or path; within its set
    assert reproduce.select(["02", "01_sim.py"]) == [paper[1], paper[0]]
    assert reproduce.select(["push_walk", "01"], "studies") == [studies[1], studies[0]]
    assert reproduce.select(["studies/01", "notebooks/02_gait.py"], "all") == [studies[0], paper[1]]
    with pytest.raises(ValueError, match="unknown notebook '02' in the set 'studies'; allowed: "
                                         "studies/01_robust, studies/push_walk"):
        reproduce.select(["02"], "studies")
    with pytest.raises(ValueError, match="'01' is ambiguous: it names notebooks/01_sim.py, "
                                         "notebooks/studies/01_robust.py"):
        reproduce.select(["01"], "all")
    # their stamps and executed copies do not collide with the paper's
    res = tmp_path / "results"
    assert reproduce.stamp_path(res, studies[0]) == res / ".stamps/studies/01_robust.json"
    assert reproduce.stamp_path(res, paper[0]) == res / ".stamps/01_sim.json"
    assert (reproduce.executed_path(res / "notebooks", studies[0])
            == res / "notebooks/studies/01_robust.ipynb")
    # a set with no notebook runs nothing, and says so
    monkeypatch.setattr(reproduce, "NOTEBOOKS", tmp_path / "none")
    assert reproduce.main(["--set", "studies"]) == 0
    assert ("no notebooks in the set 'studies' (notebooks/studies/*.py): nothing to run"
            in capsys.readouterr().out)


def test_full_is_passed_to_the_notebooks_that_declare_it_and_stamped(tmp_path, monkeypatch,
                                                                     capsys):
    root = _notebooks(tmp_path, monkeypatch, {"01_a.py": PARAMS_FULL, "02_b.py": PARAMS,
                                              "studies/s.py": PARAMS_FULL})
    a, b, s = root / "01_a.py", root / "02_b.py", root / "studies/s.py"
    assert reproduce.declared_parameters(a) == {"smoke", "full"}
    assert reproduce.declared_parameters(b) == {"smoke"}
    assert reproduce.run_parameters(a, full=True) == {"smoke": False, "full": True}
    assert reproduce.run_parameters(b, full=True) == reproduce.run_parameters(a) == {"smoke": False}
    results = tmp_path / "results"
    monkeypatch.setattr(reproduce.paths, "RESULTS", results)
    monkeypatch.setattr(reproduce.paths, "FIGURES", tmp_path / "figures")
    ran = []

    def fake_execute(notebook, output, parameters, kernel, reads=None, families=None):
        ran.append((reproduce.key(notebook), parameters.get("full")))
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text("{}")
        reads.write_text(reproduce.READS_HEADER + "\n")
        io.write_json(results / f"{notebook.stem}.json", {"smoke": False})

    monkeypatch.setattr(reproduce, "execute", fake_execute)
    assert reproduce.main(["--full"]) == 0
    assert ran == [("01_a", True), ("02_b", None)]
    stamps = {k: json.loads(reproduce.stamp_path(results, nb).read_text()) for k, nb in
              (("a", a), ("b", b))}
    assert stamps["a"]["full"] is True and stamps["b"]["full"] is False
    assert isinstance(stamps["a"]["seconds"], float)
    assert stamps["a"]["stamp"] == reproduce.stamp_of(a, {"smoke": False, "full": True})
    assert stamps["b"]["stamp"] == reproduce.stamp_of(b, {"smoke": False})
    # a default run reruns what ran --full, and only that; a --full run again reruns nothing
    assert reproduce.stale_reasons(a, results) == [
        "its results are from a --full run, this is a default run"]
    assert reproduce.list_run([a, b], results)[0] == (
        "01_a.py: its results are stale (its results are from a --full run, this is a default "
        "run), would run (its last run: 0.0 min)")
    ran.clear()
    assert reproduce.main([]) == 0 and ran == [("01_a", None)]
    assert reproduce.stale_reasons(a, results, reproduce.run_parameters(a, full=True)) == [
        "its results are from a default run, this is a --full run"]
    ran.clear()
    assert reproduce.main([]) == 0 and ran == []
    # the studies: their own set, stamps beside the paper's
    assert reproduce.main(["--set", "studies", "--full"]) == 0 and ran == [("studies/s", True)]
    assert reproduce.stamp_path(results, s) == results / ".stamps" / "studies" / "s.json"
    assert reproduce.stamp_path(results, s).exists()
    capsys.readouterr()
    assert reproduce.main(["--list", "--set", "all"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "[reproduce] 01_a.py: unchanged, would be skipped (its last run: 0.0 min)"
    assert out[2].startswith("[reproduce] studies/s.py: its results are stale (its results "
                             "are from a --full run")
    assert out[3].startswith("[reproduce] 3 notebooks of the set 'all': their last runs took ")
    text = (results / "SUMMARY.md").read_text()
    assert "| [studies/s](#studiess) | study | --full | yes |" in text
    assert "Wall time of the last runs: the `reproduce` set 0.0 min (2 notebooks)" in text


def test_the_figures_a_cell_saves_or_shows_are_kept_in_the_executed_notebook(tmp_path,
                                                                            monkeypatch):
    pytest.importorskip("papermill")
    import base64

    import nbformat

    monkeypatch.setenv("MPLBACKEND", "Agg")  # as every session runs the kernels
    saved = tmp_path / "saved.png"
    nb = tmp_path / "99_fig.py"
    nb.write_text("# %%\nimport matplotlib.pyplot as plt\nfrom tigrillo_lib import plots\n"
                  "fig, ax = plt.subplots()\nax.plot([0, 1])\n"
                  f"plots.savefig(fig, {str(saved)!r}, close=False)\nfig\n\n"
                  "# %%\nfig2, ax2 = plt.subplots()\nfig2.savefig("
                  f"{str(tmp_path / 'f.svg')!r})\nfig2\n\n"
                  "# %%\nplt.figure()  # made, not shown\nNone\n")
    reproduce.execute(nb, tmp_path / "out.ipynb", {}, "python3")
    cells = nbformat.read(tmp_path / "out.ipynb", as_version=4).cells
    kinds = [[sorted(o.get("data", {})) for o in c.outputs] for c in cells]
    # the saved PNG once (the file's bytes), not again when returned; an unsaved one drawn
    assert kinds == [[["image/png", "text/plain"], ["text/plain"]],
                     [["image/png", "text/plain"]], []]
    assert base64.b64decode(cells[0].outputs[0].data["image/png"]) == saved.read_bytes()


def test_write_tidy_writes_one_row_per_condition_seed_and_test(tmp_path, monkeypatch):
    import pandas as pd

    monkeypatch.setattr(io.paths, "RESULTS", tmp_path)
    frame = pd.DataFrame({"passes": [True, False], "test": ["free run"] * 2, "seed": [0, 1],
                          "condition": ["tuned", "tuned"], "error": [0.25, 1.0 / 3]})
    path = io.write_tidy("05_gait", frame)
    assert path == tmp_path / "05_gait.csv" and io.tidy_path("05_gait.csv") == path
    assert io.tidy_path("data/results/x.csv") == io.paths.ROOT / "data/results/x.csv"
    assert path.read_text().splitlines()[0] == "condition,seed,test,passes,error"
    back = io.read_tidy("05_gait")
    pd.testing.assert_frame_equal(back, frame[["condition", "seed", "test", "passes", "error"]])
    assert [p.name for p in tmp_path.iterdir()] == ["05_gait.csv"]
    with pytest.raises(ValueError, match="frame: no column 'seed'; required: condition, seed, "
                                         "test .* it has: passes, test, condition, error"):
        io.write_tidy("05_gait", frame.drop(columns="seed"))
    with pytest.raises(ValueError, match="no metric column"):
        io.write_tidy("05_gait", frame[["condition", "seed", "test"]])
    with pytest.raises(ValueError, match="2 rows share their condition, seed and test"):
        io.write_tidy("05_gait", frame.assign(seed=0))
    with pytest.raises(ValueError, match="column 'condition' is missing in 1 of 2 rows"):
        io.write_tidy("05_gait", frame.assign(condition=["tuned", None]))
    with pytest.raises(ValueError, match="a tidy table is a .csv file"):
        io.write_tidy("05_gait.json", frame)
    with pytest.raises(ValueError, match="frame = list"):
        io.write_tidy("05_gait", [{"condition": "a"}])
    assert back.equals(io.read_tidy(path))  # the file untouched by the refused writes


def test_the_summary_aggregates_a_tidy_table_and_links_a_verdicts_figure(tmp_path, monkeypatch):
    import pandas as pd

    figures = tmp_path / "figures"
    figures.mkdir()
    (figures / "05_walk.png").write_bytes(b"png")
    monkeypatch.setattr(summary.paths, "FIGURES", figures)
    results = tmp_path / "data" / "results"
    verdict = [{"claim": "walking is learned closed loop", "paper_setup": "0/5 pass",
                "best_setup": "4/5 pass", "deviation": "a low-pass target",
                "figure": "figures/05_walk.png"},
               {"claim": "bounding too", "figure": "../elsewhere.png"}]
    io.write_json(results / "05_gait.json", {"verdict": verdict, "n_pass": 3})
    text = summary.render(results)
    assert ("| [05_gait](#05_gait) | walking is learned closed loop | 0/5 pass | 4/5 pass | "
            "a low-pass target | [05_walk.png](../../figures/05_walk.png) |") in text
    assert ("| [05_gait](#05_gait) | bounding too | (no `paper_setup`) | (no `best_setup`) | "
            "(no `deviation`) | `../elsewhere.png` (not a path under figures/) |") in text
    assert "No notebook writes a `verdict` yet" not in text
    assert "- `n_pass` = 3" in text
    rows = [{"condition": c, "seed": s, "test": t, "passes": s < k, "error": 0.1 * s}
            for c, k in (("spec", 1), ("tuned", 4)) for t in ("free run", "push")
            for s in range(5)]
    io.write_tidy(results / "05_gait.csv", pd.DataFrame(rows))
    text = summary.render(results)
    assert "From `05_gait.csv` (20 rows): passes / n and medians per condition and test." in text
    assert "| condition | test | passes / n | median error |" in text
    assert "| tuned | push | 4/5 | 0.2 |" in text and "| spec | free run | 1/5 | 0.2 |" in text
    assert "n_pass" not in text  # the tidy table stands for the counts


def test_the_summary_fits_its_lines_and_says_what_it_cut(tmp_path):
    for i in range(30):
        io.write_json(tmp_path / f"{50 + i}_x.json",
                      {"c": {f"k{j}": {"passes": j} for j in range(40)}})
    text = summary.render(tmp_path)
    assert len(text.splitlines()) <= summary.MAX_LINES
    assert "more in `50_x.json`" in text or "40 pass counts in `50_x.json`." in text


def test_the_summary_of_the_projects_results_fits_in_its_lines():
    text = summary.render(reproduce.paths.ROOT / "data" / "results")
    assert len(text.splitlines()) <= summary.MAX_LINES
    assert text.index("## Claims") < text.index("## Notebooks") < text.index("### ")
    for nb in reproduce.discover("all"):
        assert f"| [{reproduce.key(nb)}](#" in text


def _executed(path, title, params, duration):
    import nbformat

    nb = nbformat.v4.new_notebook()
    png = ("iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk+M9QDwADhgGA"
           "WjR9awAAAABJRU5ErkJggg==")
    nb.cells = [nbformat.v4.new_markdown_cell(f"Intro.\n\n# {title}\n\nText."),
                nbformat.v4.new_code_cell("fig", outputs=[nbformat.v4.new_output(
                    "display_data", data={"image/png": png, "text/plain": "<Figure>"})])]
    nb.metadata["papermill"] = {"parameters": params, "duration": duration,
                                "end_time": "2026-12-25T01:02:03.456+00:00", "exception": None}
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, path)
    return png


def test_the_site_renders_each_executed_notebook_and_lists_it(tmp_path, capsys):
    pytest.importorskip("nbconvert")
    from tigrillo_lib.infra import site

    src, out = tmp_path / "notebooks", tmp_path / "site"
    png = _executed(src / "07_walk.ipynb", "07 · A walk & a <bound>",
                    {"smoke": True, "results_dir": "x"}, 61.2)
    _executed(src / "studies" / "push.ipynb", "A push study", {"smoke": False, "full": True}, 5)
    assert site.main(["--src", str(src), "--out", str(out)]) == 0
    assert "[site] 2 pages (0 of failed runs)" in capsys.readouterr().out
    page = (out / "07_walk.html").read_text()
    assert f"data:image/png;base64,{png}" in page and "<title>07 · A walk &amp; a &lt;bound&gt;" in page
    assert (out / "studies" / "push.html").exists()
    assert {oct(p.stat().st_mode & 0o777) for p in [out, *out.rglob("*")]} == {"0o755", "0o644"}
    index = (out / "index.html").read_text()
    paper, studies = index.split("<h2>Studies beyond the paper</h2>")
    assert ('<tr><td>07</td><td><a href="07_walk.html">07 · A walk &amp; a &lt;bound&gt;</a>'
            '</td><td>2026-12-25 01:02</td><td>smoke</td><td>61 s</td></tr>') in paper
    assert '<a href="studies/push.html">A push study</a>' in studies and "--full" in studies
    # rendered again over its own site; a failed run is listed as failed
    _executed(src / "07_walk.failed.ipynb", "07 · A walk", {"smoke": True}, 3)
    pages = site.render_site(src, out)
    assert [(p["page"], p["failed"]) for p in pages] == [
        ("07_walk.failed.html", True), ("07_walk.html", False), ("studies/push.html", False)]
    assert "failed</strong>" in (out / "index.html").read_text()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no scratch left
    # it replaces no folder it did not write, and needs executed notebooks
    other = tmp_path / "mine"
    other.mkdir()
    (other / "keep.txt").write_text("x")
    with pytest.raises(ValueError, match="is not a site this module wrote"):
        site.render_site(src, other)
    assert (other / "keep.txt").exists()
    with pytest.raises(ValueError, match="no such folder; run the notebooks first"):
        site.render_site(tmp_path / "nope", out)
    with pytest.raises(ValueError, match=r"no executed notebook \(\*.ipynb\)"):
        site.render_site(other, out)


def test_notebook_setup_resolves_folders_sets_gaits_and_threads(tmp_path, monkeypatch):
    import torch

    monkeypatch.setattr(paths, "GAITS", paths.GAITS)  # restored after the test
    before = torch.get_num_threads()
    try:
        fig, res = notebook.setup("figures", tmp_path / "r", "data/gaits", threads=1)
        assert (fig, res) == (paths.ROOT / "figures", tmp_path / "r")
        assert paths.GAITS == paths.ROOT / "data/gaits" and torch.get_num_threads() == 1
        other = tmp_path / "g"
        notebook.setup(gaits_dir=other, threads=1)
        assert paths.GAITS == other
    finally:
        torch.set_num_threads(before)


@pytest.mark.parametrize("kwargs, message", [
    ({"figures_dir": ""}, "figures_dir = ''; allowed: a non-empty path"),
    ({"results_dir": 3}, "results_dir = 3; allowed: a non-empty path"),
    ({"gaits_dir": ""}, "gaits_dir = ''; allowed: a non-empty path"),
    ({"threads": 0}, "threads = 0; allowed: an int >= 1"),
    ({"threads": True}, "threads = True; allowed: an int >= 1"),
])
def test_notebook_setup_bad_input_names_the_field(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(")):
        notebook.setup(**kwargs)
