"""JSON output of the package's results: one sanitiser for every command and report.

JSON has no NaN or infinity: NaN (a statistic that could not be computed) is written as ``null``,
an infinite value (a step that never settled, an unbounded interval) as the string ``"inf"`` or
``"-inf"``, so that "never" is not read as "unknown". numpy scalars and arrays become Python numbers
and lists; objects with a ``to_json()`` method are written through it.
"""
from __future__ import annotations

import json
import math

import numpy as np


def to_jsonable(obj):
    """``obj`` with every value JSON can hold (see module docstring).

    Parameters
    ----------
    obj : object
        Dicts, lists, tuples, numbers, numpy values and arrays, strings, None, or objects with
        ``to_json()``.

    Returns
    -------
    object
        The same structure with plain Python values.
    """
    if hasattr(obj, "to_json") and callable(obj.to_json):
        return to_jsonable(obj.to_json())
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if math.isfinite(v) else (None if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    return obj


def dumps(obj, indent: int | None = 2) -> str:
    """``json.dumps`` of :func:`to_jsonable` of ``obj``."""
    return json.dumps(to_jsonable(obj), indent=indent)


def write_json(path: str, obj, indent: int | None = 2) -> None:
    """Write :func:`to_jsonable` of ``obj`` to ``path`` (UTF-8)."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(dumps(obj, indent) + "\n")
