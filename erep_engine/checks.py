"""Checks of a plan's numbers: the planner before answering, the UAV before flying.

>>> non_finite_fields({"a": 1.0, "b": [2.0, float("inf")], "c": {"d": float("nan")}})
[('b', 1), ('c', 'd')]
"""

from __future__ import annotations

import json
import math
from typing import Any

__all__ = ["non_finite_fields"]


def non_finite_fields(value: Any, loc: tuple[str | int, ...] = ()) -> list[tuple[str | int, ...]]:
    """Locations of the NaN and infinite numbers in a model dump (dicts, lists and floats)."""
    if not loc and _all_finite(value):
        return []  # the common case, found at C speed; the walk below only names the bad ones
    if isinstance(value, float):
        return [] if math.isfinite(value) else [loc]
    if isinstance(value, dict):
        return [bad for k, v in value.items() for bad in non_finite_fields(v, (*loc, k))]
    if isinstance(value, list | tuple):
        return [bad for i, v in enumerate(value) for bad in non_finite_fields(v, (*loc, i))]
    return []


def _all_finite(value: Any) -> bool:
    """Whether a dump holds no NaN or infinity: ``json.dumps`` refuses exactly those floats."""
    try:
        json.dumps(value, allow_nan=False, default=str)
    except ValueError:
        return False
    return True
