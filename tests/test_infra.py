"""The plumbing: atomic writes, the result cache, notebook selection, the summary."""

from __future__ import annotations

import json

import pytest

from tigrillo_lib import cache, io, reproduce, summary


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


def test_cached_computes_once_per_config(tmp_path, monkeypatch):
    monkeypatch.setattr(cache.paths, "RESULTS", tmp_path)
    monkeypatch.delenv("TIGRILLO_FORCE", raising=False)
    calls = []

    def compute(x):
        calls.append(x)
        return {"x": x}

    assert cache.cached("t", {"x": 1}, lambda: compute(1)) == {"x": 1}
    assert cache.cached("t", {"x": 1}, lambda: compute(1)) == {"x": 1}
    assert cache.cached("t", {"x": 2}, lambda: compute(2)) == {"x": 2}
    assert calls == [1, 2]
    monkeypatch.setenv("TIGRILLO_FORCE", "1")
    cache.cached("t", {"x": 1}, lambda: compute(1))
    assert calls == [1, 2, 1]


def test_config_hash_depends_on_values_not_key_order():
    assert cache.config_hash({"a": 1, "b": 2}) == cache.config_hash({"b": 2, "a": 1})
    assert cache.config_hash({"a": 1}) != cache.config_hash({"a": 2})
    assert len(cache.code_version()) == 16


def test_module_code_version_follows_imports_only(tmp_path, monkeypatch):
    pkg = tmp_path / "tigrillo_lib"
    (pkg / "sub").mkdir(parents=True)
    files = {"__init__.py": "", "a.py": "from . import b\n", "b.py": "def f():\n    from .sub import c\n",
             "sub/__init__.py": "", "sub/c.py": "from .. import cache\n", "sub/k.cpp": "int x;",
             "cache.py": "", "d.py": "import numpy\n"}
    for name, text in files.items():
        (pkg / name).write_text(text)
    monkeypatch.setattr(cache, "_ROOT", pkg)
    cache.code_version.cache_clear()
    nb = "import os\nfrom tigrillo_lib import a\n"

    def versions():
        cache.code_version.cache_clear()
        return cache.code_version("a"), cache.code_version(), cache.code_version_of_source(nb)

    v0 = versions()
    assert v0[0] == v0[2] != v0[1]  # the notebook's version is that of what it imports
    (pkg / "d.py").write_text("import numpy as np\n")  # not imported by a: only "all" changes
    v1 = versions()
    assert v1[0] == v0[0] and v1[2] == v0[2] and v1[1] != v0[1]
    for name in ("sub/c.py", "sub/k.cpp", "cache.py"):  # imported (inside a function, too)
        (pkg / name).write_text(files[name] + "\n// edit\n" if name.endswith("cpp") else files[name] + "x = 1\n")
        v2 = versions()
        assert v2[0] != v1[0] and v2[2] != v1[2], name
        v1 = v2
    (pkg / "b.py").write_text("def f(:\n")  # unparsable: falls back to every file
    cache.code_version.cache_clear()
    assert cache.code_version("a") == cache.code_version()
    cache.code_version.cache_clear()


def test_cached_rejects_unknown_code_modules(tmp_path, monkeypatch):
    monkeypatch.setattr(cache.paths, "RESULTS", tmp_path)
    with pytest.raises(ValueError, match="nope"):
        cache.cached("t", {}, dict, code=("nope",))
    assert cache.cached("t", {}, dict, code=("gaits",)) == {}


def test_cached_rejects_bad_names():
    with pytest.raises(ValueError, match="cache name"):
        cache.cached("../x", {}, dict)


def test_select_notebooks_by_number_and_name():
    available = reproduce.discover()
    if not available:
        pytest.skip("no notebooks yet")
    first = available[0]
    assert reproduce.select([first.stem[:2]]) == [first]
    assert reproduce.select([first.name]) == [first]
    with pytest.raises(ValueError, match="unknown notebook"):
        reproduce.select(["99_nope"])


def test_summary_lists_every_scalar(tmp_path):
    io.write_json(tmp_path / "01_sim.json", {"stand": {"height_m": 0.123456, "ok": True}})
    text = summary.render(tmp_path)
    assert "## 01_sim" in text and "`stand.height_m` | 0.1235" in text and "`stand.ok` | True" in text


def test_summary_names_list_elements_by_their_labels(tmp_path):
    # candidates whose status is a dict are not a table: each is named by its string fields
    cands = [{"gait": "walking", "schedule": "r120", "status": {"learning": "ok"}, "passes": 2},
             {"gait": "walking", "schedule": "r240", "status": {"learning": "ok"}, "passes": 5}]
    same = [{"gait": "walking", "status": {}, "passes": 1}, {"gait": "walking", "status": {}, "passes": 3}]
    io.write_json(tmp_path / "10_x.json", {"candidates": cands, "same": same})
    text = summary.render(tmp_path)
    assert "`candidates[walking r240].passes` = 5" in text  # the overview
    assert "`candidates[walking r120].passes` | 2" in text  # the section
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
    assert reproduce.full_run_state(nb, tmp_path) == ("new", None)
    assert reproduce.stale_reasons(nb, tmp_path) is None
    assert reproduce.list_full_run([nb], tmp_path) == [f"{nb.name}: never run, would run"]
    io.write_json(tmp_path / f"{nb.stem}.json", {"x": 1})  # results from before the stamps
    assert reproduce.list_full_run([nb], tmp_path) == [
        f"{nb.name}: its results have no stamp (made before stamps were recorded), would run"]
    stamps, executed = tmp_path / ".stamps", tmp_path / "notebooks"
    stamps.mkdir()
    executed.mkdir()
    monkeypatch.setattr(reproduce.paths, "ROOT", tmp_path)  # stamps name gait files from here
    gait = tmp_path / "walking.json"
    gait.write_text(json.dumps({"params": {"frequency_hz": 1.44}}))
    stamp = reproduce.stamp_of(nb, {"smoke": False})
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": stamp, "seconds": 120.0,
                                               "gaits_read": {"walking.json": reproduce.file_fingerprint(gait)}})
    assert reproduce.stale_reasons(nb, tmp_path) == []
    assert reproduce.full_run_state(nb, tmp_path) == ("run", 120.0)  # its executed copy is gone
    assert reproduce.list_full_run([nb], tmp_path) == [
        f"{nb.name}: its results are up to date, its executed copy is not here, would run "
        f"(its last run: 2.0 min)"]
    (executed / f"{nb.stem}.ipynb").write_text("{}")
    assert reproduce.full_run_state(nb, tmp_path) == ("skip", 120.0)
    assert reproduce.list_full_run([nb], tmp_path) == [
        f"{nb.name}: unchanged, would be skipped (its last run: 2.0 min)"]
    # a gait file it read is rewritten with other parameters, or removed
    gait.write_text(json.dumps({"params": {"frequency_hz": 1.5}}))
    assert reproduce.stale_reasons(nb, tmp_path) == ["walking.json changed"]
    assert reproduce.full_run_state(nb, tmp_path) == ("run", 120.0)
    gait.unlink()
    assert reproduce.stale_reasons(nb, tmp_path) == ["walking.json is gone"]
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": "something else", "seconds": 90.0})
    assert reproduce.list_full_run([nb], tmp_path) == [
        f"{nb.name}: its results are stale (the notebook, its library code or its parameters "
        f"changed; its stamp predates the record of the gait files read), would run (its last "
        f"run: 1.5 min)"]
    # the command runs nothing and says so for each notebook named
    assert reproduce.main(["--list", nb.stem[:2]]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"[reproduce] {nb.name}: ") and "would" in out and "notebooks ok" not in out
    with pytest.raises(SystemExit):
        reproduce.main(["--list", "--smoke"])
    assert "neither --smoke nor --force" in capsys.readouterr().err


def test_the_summary_says_which_results_are_still_what_the_code_computes(tmp_path):
    nb = reproduce.discover()[0]
    io.write_json(tmp_path / f"{nb.stem}.json", {"smoke": False, "x": 1})
    assert f"| [{nb.stem}](#{nb.stem.lower()}) | full | not known: no stamp |  |" in summary.render(
        tmp_path)
    stamps = tmp_path / ".stamps"
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": reproduce.stamp_of(nb, {"smoke": False}),
                                               "gaits_read": {}, "seconds": 12.0})
    row = f"| [{nb.stem}](#{nb.stem.lower()}) | full | yes | 12 |"
    assert row in summary.render(tmp_path)
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": "old", "gaits_read": {}, "seconds": 12.0})
    assert ("| full | **no**: the notebook, its library code or its parameters changed | 12 |"
            in summary.render(tmp_path))
    (stamps / f"{nb.stem}.json").write_text("{broken")
    assert "| full | not known: its stamp is unreadable (JSONDecodeError) |  |" in summary.render(
        tmp_path)


def test_a_run_whose_kernel_recorded_no_reads_is_reported_and_left_unstamped(tmp_path, monkeypatch,
                                                                             capsys):
    monkeypatch.setattr(reproduce.paths, "RESULTS", tmp_path / "results")
    monkeypatch.setattr(reproduce.paths, "FIGURES", tmp_path / "figures")
    nb = reproduce.discover()[0]
    old = reproduce.stamp_path(tmp_path / "results", nb)
    io.write_json(old, {"stamp": "an earlier run", "gaits_read": {}, "seconds": 1.0})

    def kernel_without_hook(notebook, output, parameters, kernel, reads=None):
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text("{}")  # it ran, but its startup file did not

    monkeypatch.setattr(reproduce, "execute", kernel_without_hook)
    assert reproduce.main([nb.stem[:2]]) == 1  # its stamp is stale: it runs
    out = capsys.readouterr().out
    assert f"{nb.name}: not stamped:" in out and "did not record the gait files" in out
    assert not old.exists() and not list(old.parent.glob("*.tmp"))
