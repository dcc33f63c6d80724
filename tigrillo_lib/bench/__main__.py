"""Run benchmarks by name: ``python -m tigrillo_lib.bench body snn``; no name runs all."""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import time

from . import __path__ as _bench_path


def available() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(_bench_path) if not m.name.startswith("_"))


def main(argv: list[str] | None = None) -> None:
    names = available()
    parser = argparse.ArgumentParser(prog="python -m tigrillo_lib.bench", description=__doc__)
    parser.add_argument("names", nargs="*", help=f"benchmarks to run, from {names}")
    args, rest = parser.parse_known_args(argv)
    unknown = [n for n in args.names if n not in names]
    if unknown:
        parser.error(f"unknown benchmark(s) {unknown}; allowed: {names}")
    for name in args.names or names:
        print(f"=== bench {name} ===", flush=True)
        t0 = time.perf_counter()
        importlib.import_module(f"{__package__}.{name}").main(rest)
        print(f"=== bench {name}: {time.perf_counter() - t0:.1f} s wall ===\n", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
