"""Number tests shared by the readers, the config checks and the figures (one copy each)."""

from __future__ import annotations

import math


def parses_as_float(text: str) -> bool:
    """Whether ``float(text)`` succeeds ('inf', 'nan' included)."""
    try:
        float(text)
    except (TypeError, ValueError):
        return False
    return True


def is_finite_number(value) -> bool:
    """Whether ``value`` converts to a finite float (strings of numbers included, bools excluded)."""
    if isinstance(value, bool):
        return False
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False
