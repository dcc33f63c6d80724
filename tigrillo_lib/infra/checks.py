"""Argument checks whose errors name the field, its value and the allowed range.

``number`` is the one check of a plain number. (Older modules keep private copies of it,
``ablations._number``, ``push_search._number``, ``flip_learning._number``: moving them here
changes those modules' code and so recomputes their notebooks' caches; they move when those
modules change next.)
"""

from __future__ import annotations

import math
from typing import Any


def is_number(value: Any) -> bool:
    """A finite int or float, not a bool."""
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def number(name: str, value: Any, least: float, *, strict: bool = False,
           integer: bool = False) -> float | int:
    """``value`` checked as a finite number (not a bool) ``>= least`` (``> least`` with
    ``strict``; a whole number with ``integer``), returned as float (int with ``integer``).
    Otherwise a ValueError naming ``name``, the value and the allowed range."""
    ok = is_number(value) and (value > least if strict else value >= least)
    if integer:
        ok = ok and float(value).is_integer()
    if not ok:
        kind = "an integer" if integer else "a finite number"
        raise ValueError(f"{name} = {value!r}; allowed: {kind} {'>' if strict else '>='} {least:g}")
    return int(value) if integer else float(value)
