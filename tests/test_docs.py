"""The front page and the findings: their size limits (issue #44) and that every file they
link to exists (a figure renamed or a notebook moved must not leave a dead link)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LIMITS = {"README.md": 15_000, "FINDINGS.md": 40_000}
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


@pytest.mark.parametrize("name", sorted(LIMITS))
def test_size_limit(name):
    size = (ROOT / name).stat().st_size
    assert size <= LIMITS[name], f"{name} is {size} bytes; the limit is {LIMITS[name]}"


@pytest.mark.parametrize("name", sorted(LIMITS))
def test_relative_links_exist(name):
    text = (ROOT / name).read_text()
    targets = [t for t in LINK.findall(text) if "://" not in t]
    assert targets, f"{name} links nothing"
    missing = [t for t in targets if not (ROOT / t).exists()]
    assert not missing, f"{name} links files that do not exist: {missing}"
