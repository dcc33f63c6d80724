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


def test_a_notebook_stamp_follows_the_gait_files(tmp_path):
    nb = reproduce.discover()[0]
    folder = tmp_path / "gaits"
    folder.mkdir()
    gait = {"gait": "walking", "params": {"frequency_hz": 1.44}, "cpg_config": {},
            "body_variant": {}, "search": {"wall_s": 1.0}}
    (folder / "walking.json").write_text(json.dumps(gait))
    fp = reproduce.gaits_fingerprint(folder)
    a = reproduce.stamp_of(nb, {"smoke": False}, fp)
    # the search log or timings of a rewritten file leave the stamp as it was ...
    (folder / "walking.json").write_text(json.dumps({**gait, "search": {"wall_s": 2.0}}))
    assert reproduce.stamp_of(nb, {"smoke": False}, reproduce.gaits_fingerprint(folder)) == a
    # ... what a learning run uses, a new gait file, or a broken one do not
    (folder / "walking.json").write_text(json.dumps({**gait, "params": {"frequency_hz": 1.5}}))
    b = reproduce.stamp_of(nb, {"smoke": False}, reproduce.gaits_fingerprint(folder))
    (folder / "walking.json").write_text(json.dumps(gait))
    (folder / "bounding.json").write_text("{not json")
    c = reproduce.stamp_of(nb, {"smoke": False}, reproduce.gaits_fingerprint(folder))
    assert len({a, b, c}) == 3
    assert reproduce.gaits_fingerprint(folder)["bounding.json"].startswith("bytes:")
    # the project's own gait files are read by default
    assert set(reproduce.gaits_fingerprint()) >= {"walking.json", "bounding.json"}


def test_list_says_what_a_full_run_would_run_without_running_it(tmp_path, capsys):
    nb = reproduce.discover()[0]
    assert reproduce.full_run_state(nb, tmp_path) == ("new", None)
    stamps, executed = tmp_path / ".stamps", tmp_path / "notebooks"
    stamps.mkdir()
    executed.mkdir()
    io.write_json(stamps / f"{nb.stem}.json",
                  {"stamp": reproduce.stamp_of(nb, {"smoke": False}), "seconds": 120.0})
    assert reproduce.full_run_state(nb, tmp_path) == ("run", 120.0)  # its executed copy is gone
    (executed / f"{nb.stem}.ipynb").write_text("{}")
    assert reproduce.full_run_state(nb, tmp_path) == ("skip", 120.0)
    assert reproduce.list_full_run([nb], tmp_path) == [
        f"{nb.name}: unchanged, would be skipped (its last run here: 2.0 min)"]
    io.write_json(stamps / f"{nb.stem}.json", {"stamp": "something else", "seconds": 90.0})
    assert reproduce.list_full_run([nb], tmp_path) == [
        f"{nb.name}: changed since its last run, would run (its last run here: 1.5 min)"]
    # the command runs nothing and says so for each notebook named
    assert reproduce.main(["--list", nb.stem[:2]]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"[reproduce] {nb.name}: ") and "would" in out and "notebooks ok" not in out
    with pytest.raises(SystemExit):
        reproduce.main(["--list", "--smoke"])
    assert "neither --smoke nor --force" in capsys.readouterr().err
