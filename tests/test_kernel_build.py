"""The C++ kernel build (``snn/build.py``): a killed build does not leave the next one waiting,
a live build is waited for at most ``TIGRILLO_BUILD_TIMEOUT_S``, bad settings fail before any
compile. Every test builds in its own temporary ``TORCH_EXTENSIONS_DIR``."""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tigrillo_lib.snn import build, reservoir

SETTINGS = ("TIGRILLO_SIMD", "TIGRILLO_NO_CPP", "TIGRILLO_BUILD_TIMEOUT_S", "TORCH_EXTENSIONS_DIR")
LOAD = """
from tigrillo_lib.snn import load_kernel
ext = load_kernel()
assert ext is not None, "the kernel did not load"
print(ext.__file__)
"""


def _env(base: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in SETTINGS}
    return {**env, "TORCH_EXTENSIONS_DIR": str(base), "OMP_NUM_THREADS": "1", **extra}


def _cli(base: Path, timeout: float = 120, **extra: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tigrillo_lib.snn.build"], env=_env(base, **extra),
                          capture_output=True, text=True, timeout=timeout)


def _simd() -> str:
    with pytest.MonkeyPatch.context() as mp:
        mp.delenv("TIGRILLO_SIMD", raising=False)
        return reservoir._simd_name(reservoir._simd_flags())


def _session(sid: int) -> list[int]:
    """Live processes of session ``sid`` (the killed build: python, ninja, the compiler)."""
    out = []
    for p in Path("/proc").glob("[0-9]*"):
        try:
            fields = (p / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[3]) == sid and fields[0] != "Z":
            out.append(int(p.name))
    return out


@pytest.fixture
def settings(monkeypatch, tmp_path):
    """In-process builds into ``tmp_path / "ext"``, nothing cached in ``reservoir``."""
    for k in SETTINGS:
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setenv("TORCH_EXTENSIONS_DIR", str(tmp_path / "ext"))
    monkeypatch.setattr(reservoir, "_EXT", None)
    monkeypatch.setattr(reservoir, "_EXT_ERROR", None)
    return tmp_path / "ext"


@pytest.fixture
def fake_load(monkeypatch):
    """Replaces torch's ``load``: records the build folder's files at the call, builds nothing."""
    import torch.utils.cpp_extension as cpp

    calls = []

    def load(**kw):
        d = Path(kw["build_directory"])
        calls.append(sorted(p.name for p in d.iterdir()))
        return "ext"

    monkeypatch.setattr(cpp, "load", load)
    return calls


@pytest.fixture(scope="module")
def killed_build(tmp_path_factory):
    """A first build killed (SIGKILL to all its processes) while compiling, then
    ``load_kernel`` in a new process. Returns (build folder, that process, its seconds)."""
    base = tmp_path_factory.mktemp("killed") / "ext"
    d = base / _simd()
    log = open(base.parent / "first.log", "w")
    first = subprocess.Popen([sys.executable, "-c", LOAD], env=_env(base), stdout=log,
                             stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        # the compile has started: torch's lock is there and a compiler works in the folder
        while not ((d / "lock").exists()
                   and any(name != "ninja" for _, name in build.builders(d))):
            assert first.poll() is None, "the first build ended before it could be killed"
            assert time.monotonic() < deadline, "the first build did not start compiling"
            time.sleep(0.1)
        time.sleep(1.0)
    finally:
        # ninja runs the compiler in a process group of its own: kill the whole session
        while pids := _session(first.pid):
            for pid in pids:
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
            time.sleep(0.05)
            first.poll()
        first.wait()
        log.close()
    assert (d / "lock").exists(), "the killed build should leave torch's lock behind"
    assert not (d / f"{build.NAME}.so").exists(), "killed too late: the library was linked"
    start = time.monotonic()
    try:
        second = subprocess.run([sys.executable, "-c", LOAD], env=_env(base),
                                capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        pytest.fail("load_kernel after a killed build was still waiting after 120 s")
    return d, second, time.monotonic() - start


@pytest.mark.slow
def test_a_build_killed_midway_does_not_block_the_next(killed_build):
    """The issue: a build killed while compiling left torch's lock, and every later
    load_kernel waited forever. Now the next process finds the lock stale, rebuilds, loads."""
    d, second, seconds = killed_build
    assert second.returncode == 0, second.stdout + second.stderr
    assert second.stdout.strip() == str(d / f"{build.NAME}.so")
    assert "unavailable" not in second.stderr  # no fallback warning
    assert not (d / "lock").exists()  # torch released its own lock this time
    assert seconds < 120


@pytest.mark.slow
def test_the_command_finds_the_build_and_names_it(killed_build):
    d, second, _ = killed_build
    assert second.returncode == 0
    so = d / f"{build.NAME}.so"
    mtime = so.stat().st_mtime_ns
    r = _cli(d.parent)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == f"C++ kernel: {so}"
    assert lines[1].startswith(f"SIMD build: {d.name} ")
    assert lines[2].startswith("already built")
    assert so.stat().st_mtime_ns == mtime  # found, not compiled again


def _hold_lock(d: Path) -> int:
    """Take our lock on ``d`` as a live build would (torch's lock with it); returns the fd."""
    d.mkdir(parents=True)
    fd = os.open(d / build.LOCK, os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    os.write(fd, b"process 4242 on testhost since now\n")
    (d / "lock").touch()
    return fd


def test_a_live_build_is_waited_for_then_a_timeout_names_what_to_delete(settings, fake_load,
                                                                        monkeypatch):
    d = settings / _simd()
    fd = _hold_lock(d)
    try:
        # the command, in another process
        start = time.monotonic()
        r = _cli(settings, timeout=60, TIGRILLO_BUILD_TIMEOUT_S="2")
        took = time.monotonic() - start
        assert r.returncode == 1
        msg = " ".join(r.stderr.split())
        for part in (f"in {d}", "process 4242 on testhost", f"{d / build.LOCK}",
                     f"{d / 'lock'}", "TIGRILLO_BUILD_TIMEOUT_S=2"):
            assert part in msg, (part, r.stderr)
        assert 2 <= took < 30
        # load_kernel, in this process (another open file: flock excludes it too)
        monkeypatch.setenv("TIGRILLO_BUILD_TIMEOUT_S", "0.5")
        with pytest.warns(UserWarning, match=r"RuntimeError: waited .* held by process 4242"):
            assert reservoir.load_kernel() is None
        assert fake_load == []  # nothing built
        # the live owner's lock files are untouched
        assert (d / "lock").exists()
        assert (d / build.LOCK).read_text() == "process 4242 on testhost since now\n"
    finally:
        os.close(fd)


def test_a_stale_torch_lock_is_removed_and_the_folder_emptied(settings, fake_load):
    """Our lock free, torch's lock there: a killed build's. Its leftovers go, the build runs."""
    d = settings / _simd()
    d.mkdir(parents=True)
    (d / "lock").touch()
    (d / "_kernels.o").write_bytes(b"\x7fELF half")
    assert build.build_kernel() == "ext"
    assert fake_load == [[build.LOCK]]  # torch's lock and the partial object gone before load
    assert (d / build.LOCK).read_text() == ""  # released: no owner named


def test_a_process_still_working_in_a_stale_folder_is_waited_for(settings, fake_load, monkeypatch):
    """Only the Python process of a build killed: its compiler may run on in the folder. It is
    waited for (then the build goes on), or named in the timeout error (the folder untouched)."""
    d = settings / _simd()
    d.mkdir(parents=True)
    (d / "lock").touch()
    (d / "_kernels.o").write_bytes(b"\x7fELF half")
    orphan = subprocess.Popen(["sleep", "30"], cwd=d)
    try:
        monkeypatch.setenv("TIGRILLO_BUILD_TIMEOUT_S", "1")
        with pytest.raises(RuntimeError, match=rf"processes {orphan.pid} \(sleep\) still work"):
            build.build_kernel()
        assert fake_load == []
        assert sorted(p.name for p in d.iterdir()) == sorted(["_kernels.o", "lock", build.LOCK])
    finally:
        orphan.kill()
        orphan.wait()
    orphan = subprocess.Popen(["sleep", "1.5"], cwd=d)
    monkeypatch.setenv("TIGRILLO_BUILD_TIMEOUT_S", "30")
    assert build.build_kernel() == "ext"
    assert orphan.poll() == 0  # load ran after the orphan had finished
    assert fake_load == [[build.LOCK]]


def test_a_bad_simd_value_fails_before_any_build(settings, fake_load, monkeypatch):
    r = _cli(settings, TIGRILLO_SIMD="avx3")
    assert r.returncode == 2
    assert "TIGRILLO_SIMD='avx3'; allowed: generic, avx2, avx512" in r.stderr
    assert not settings.exists()
    monkeypatch.setenv("TIGRILLO_SIMD", "avx3")
    with pytest.raises(ValueError, match=r"TIGRILLO_SIMD='avx3'; allowed: generic, avx2, avx512"):
        reservoir.load_kernel()
    assert reservoir._EXT is None and reservoir._EXT_ERROR is None  # nothing cached: fixable
    assert fake_load == [] and not settings.exists()


@pytest.mark.parametrize("value", ["0", "-3", "ten", "nan", "inf"])
def test_a_bad_timeout_value_is_an_error(settings, fake_load, monkeypatch, value):
    monkeypatch.setenv("TIGRILLO_BUILD_TIMEOUT_S", value)
    match = rf"TIGRILLO_BUILD_TIMEOUT_S={value!r}; allowed: a number of seconds > 0 and finite"
    with pytest.raises(ValueError, match=match):
        reservoir.load_kernel()
    with pytest.raises(ValueError, match=match):
        build.build_kernel()
    assert reservoir._EXT is None and reservoir._EXT_ERROR is None
    assert fake_load == [] and not settings.exists()


def test_the_command_with_a_bad_timeout_compiles_nothing(settings):
    r = _cli(settings, TIGRILLO_BUILD_TIMEOUT_S="0")
    assert r.returncode == 2
    assert "TIGRILLO_BUILD_TIMEOUT_S='0'; allowed: a number of seconds > 0" in r.stderr
    assert not settings.exists()


def test_timeout_default_and_value(monkeypatch):
    monkeypatch.delenv("TIGRILLO_BUILD_TIMEOUT_S", raising=False)
    assert build.build_timeout_s() == 600.0
    monkeypatch.setenv("TIGRILLO_BUILD_TIMEOUT_S", " 2.5 ")
    assert build.build_timeout_s() == 2.5
