"""Benchmarks: ``python -m tigrillo_lib.bench [name ...]`` (or ``nox -s bench -- name``).

Each module ``tigrillo_lib/bench/<name>.py`` has ``main(argv: list[str]) -> None`` that prints
its figures (wall times, ratios, memory). Speed targets are checked here, never in unit tests.
"""
