"""Build the reservoir's C++ kernel (``_kernels.cpp``), ahead of use or on first use.

Usage (once after installing or after an edit of the kernel, e.g. before tests run)::

    python -m tigrillo_lib.snn.build [--verbose]

compiles the kernel, or finds it built, and prints the file loaded and which SIMD build
(generic, avx2, avx512) it is. Exit status 0 when the kernel loads (or ``TIGRILLO_NO_CPP`` is
set: nothing is built), 1 when the build fails or times out, 2 for a bad ``TIGRILLO_SIMD`` or
``TIGRILLO_BUILD_TIMEOUT_S`` value (then nothing is compiled and no folder is created); the
reason goes to stderr. ``load_kernel`` in ``reservoir.py`` builds through ``build_kernel``.

Build folder: ``TORCH_EXTENSIONS_DIR`` or ~/.cache/tigrillo_ext, one subfolder per SIMD build.

Locking. torch's ``cpp_extension.load`` guards a build folder with a file ``lock`` that holds
no process id: a process killed while building leaves it behind, and every later ``load`` of
that folder waits for it forever. So every build here first takes an ``fcntl.flock`` on
``tigrillo.lock`` in the build folder (which names its owner: process id, host, start time);
the OS releases that lock when its owner exits, however it exits. Then:

* waiting for another live process's lock longer than ``TIGRILLO_BUILD_TIMEOUT_S`` (default
  600 s) raises a ``RuntimeError`` that names the owner, the build folder and the lock files
  to delete (``load_kernel`` warns with it and uses the torch path);
* holding our lock, a torch ``lock`` in the folder cannot belong to a live tigrillo build: it
  is left by a killed one. Processes of that build may still run: ninja when only the Python
  process was killed, the compiler even when its process group was (ninja gives it a group
  of its own). Any process whose working directory is the build folder (but shells, pagers
  and editors) is waited for, under the same timeout. Then the folder is emptied (a killed
  compile can leave a partial object or library) and built anew.

A process that builds in the same folder through torch without this lock (not tigrillo code)
is not seen. The lock needs ``fcntl`` (Linux, macOS); the search for leftover build processes
needs /proc (Linux), elsewhere it finds none.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import socket
import sys
import time
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: build_kernel raises, load_kernel falls back to the torch path
    fcntl = None

NAME = "tigrillo_snn_kernels"
LOCK = "tigrillo.lock"  # ours; torch's is "lock"
TIMEOUT_ENV = "TIGRILLO_BUILD_TIMEOUT_S"
DEFAULT_TIMEOUT_S = 600.0
POLL_S = 0.2
# processes that may sit in a build folder without building (a user looking at it)
NOT_BUILDERS = frozenset({"bash", "sh", "dash", "zsh", "fish", "ksh", "tcsh", "csh", "less",
                          "more", "vi", "vim", "nvim", "emacs", "nano", "tmux", "screen"})


def build_timeout_s() -> float:
    """Seconds to wait for another process's build: ``TIGRILLO_BUILD_TIMEOUT_S`` (a finite
    number > 0), else 600. Any other value is a ``ValueError`` naming it."""
    raw = os.environ.get(TIMEOUT_ENV, "")
    if raw.strip() == "":
        return DEFAULT_TIMEOUT_S
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{TIMEOUT_ENV}={raw!r}; allowed: a number of seconds > 0 and finite "
                         f"(or unset: {DEFAULT_TIMEOUT_S:g})")
    return value


def build_base() -> Path:
    """The folder that holds the builds: ``TORCH_EXTENSIONS_DIR`` or ~/.cache/tigrillo_ext."""
    return Path(os.environ.get("TORCH_EXTENSIONS_DIR") or Path.home() / ".cache" / "tigrillo_ext")


def build_kernel(verbose: bool = False):
    """Compile (or find built) and load the C++ kernel, under the lock described above; returns
    the extension module.

    Raises ``ValueError`` for a bad ``TIGRILLO_SIMD`` or ``TIGRILLO_BUILD_TIMEOUT_S`` before
    anything is created, ``RuntimeError`` on a timeout, and whatever torch raises when the
    compile fails."""
    from .reservoir import _simd_flags, _simd_name

    simd = _simd_flags()
    timeout = build_timeout_s()
    d = build_base() / _simd_name(simd)
    if fcntl is None:
        raise RuntimeError("building the C++ kernel needs fcntl (Linux, macOS)")
    from torch.utils.cpp_extension import load

    d.mkdir(parents=True, exist_ok=True)
    fd = _acquire(d, timeout)
    try:
        torch_lock = d / "lock"
        if torch_lock.exists():  # no live tigrillo build owns it: we hold the lock
            _wait_for_leftover_builders(d, timeout)
            if verbose:
                print(f"removing the leftovers of a killed build in {d}", file=sys.stderr)
            _empty(d)
        src = Path(__file__).with_name("_kernels.cpp")
        ext = load(
            name=NAME,
            sources=[str(src)],
            # no FMA contraction: the same bits as the torch path and NEST's separate products
            extra_cflags=["-O3", "-fopenmp", "-ffp-contract=off", *simd],
            extra_ldflags=["-fopenmp"],
            build_directory=str(d),
            verbose=verbose,
        )
    finally:
        os.ftruncate(fd, 0)  # no owner named any more
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)
    return ext


def _acquire(d: Path, timeout: float) -> int:
    """Take the flock on ``d / LOCK``, waiting up to ``timeout`` s; returns its descriptor."""
    path = d / LOCK
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    start = time.monotonic()
    told = False
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            break
        except BlockingIOError:
            pass
        waited = time.monotonic() - start
        if waited >= timeout:
            os.close(fd)
            raise RuntimeError(
                f"waited {waited:.0f} s ({TIMEOUT_ENV}={timeout:g}) for the C++ kernel build in "
                f"{d}, held by {_owner(path)}. If that process is stuck, end it (its lock goes "
                f"with it); if it no longer runs (e.g. on another machine that went down), "
                f"delete the lock files {path} and {d / 'lock'} (or the whole folder {d}) "
                f"and try again.")
        if not told:
            print(f"tigrillo: waiting for the C++ kernel build in {d} by {_owner(path)} "
                  f"(up to {timeout:g} s, {TIMEOUT_ENV})", file=sys.stderr, flush=True)
            told = True
        time.sleep(POLL_S)
    os.ftruncate(fd, 0)
    stamp = time.strftime("%Y-%m-%d %H:%M:%S")
    os.write(fd, f"process {os.getpid()} on {socket.gethostname()} since {stamp}\n".encode())
    return fd


def _owner(path: Path) -> str:
    try:
        text = path.read_text().strip()
    except OSError:
        text = ""
    return text or "another process"


def builders(d: Path) -> list[tuple[int, str]]:
    """Live processes (pid, name) but this one whose working directory is in ``d``, except
    shells, pagers and editors (``NOT_BUILDERS``): ninja and the compiler of a build there.
    Empty without /proc; processes of other users are not seen."""
    d = d.resolve()
    out = []
    for p in Path("/proc").glob("[0-9]*"):
        try:
            pid = int(p.name)
            cwd = Path(os.readlink(p / "cwd"))
            name = (p / "comm").read_text().strip()
        except (OSError, ValueError):
            continue
        if pid != os.getpid() and (cwd == d or d in cwd.parents) and name not in NOT_BUILDERS:
            out.append((pid, name))
    return sorted(out)


def _wait_for_leftover_builders(d: Path, timeout: float) -> None:
    start = time.monotonic()
    while found := builders(d):
        waited = time.monotonic() - start
        if waited >= timeout:
            procs = ", ".join(f"{pid} ({name})" for pid, name in found)
            raise RuntimeError(
                f"the build folder {d} holds torch's lock file {d / 'lock'} of a build that did "
                f"not finish, and processes {procs} still work in that folder; waited "
                f"{waited:.0f} s ({TIMEOUT_ENV}={timeout:g}). If they are not building, end "
                f"them, or delete {d / 'lock'} (or the whole folder {d}) and try again.")
        time.sleep(POLL_S)


def _empty(d: Path) -> None:
    """Remove everything in ``d`` but our lock file (which others may be waiting on)."""
    for p in d.iterdir():
        if p.name == LOCK:
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.snn.build",
                                     description="Compile (or find built) the C++ kernel.")
    parser.add_argument("--verbose", "-v", action="store_true", help="show the compile")
    args = parser.parse_args(argv)
    if os.environ.get("TIGRILLO_NO_CPP", "0") not in ("", "0"):
        print("TIGRILLO_NO_CPP is set: the C++ kernel is disabled, nothing built")
        return 0
    from .reservoir import _simd_flags, _simd_name

    try:
        simd = _simd_name(_simd_flags())
        build_timeout_s()
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    so = build_base() / simd / f"{NAME}.so"
    before = so.stat().st_mtime_ns if so.exists() else None
    start = time.monotonic()
    try:
        ext = build_kernel(verbose=args.verbose)
    except Exception as e:  # noqa: BLE001 - report any build failure with its reason
        print(f"error: the C++ kernel did not build: {type(e).__name__}: {e}", file=sys.stderr)
        return 1
    took = time.monotonic() - start
    cap = os.environ.get("TIGRILLO_SIMD", "")
    print(f"C++ kernel: {ext.__file__}")
    print(f"SIMD build: {simd} " + (f"(capped by TIGRILLO_SIMD={cap})" if cap else
                                    "(the best this CPU has; TIGRILLO_SIMD unset)"))
    same = before is not None and so.exists() and so.stat().st_mtime_ns == before
    print(f"already built (checked in {took:.1f} s)" if same else f"compiled in {took:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
