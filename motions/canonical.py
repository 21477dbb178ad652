"""Canonical spelling of numbers in the files imitate writes.

Equal numbers must write equal bytes, whatever library version computed them: a library build, a matrix
file or a motion file made with a newer numpy or mujoco must be byte-identical to the committed one when the
values are equal. Two things break that without care:

- **negative zero.** ``-0.0 == 0.0`` but ``repr(-0.0)`` is ``'-0.0'``; a rounding or a sign flip in a new
  library version turns one into the other. Every zero is written as ``0.0``.
- **numpy scalars and arrays** spell themselves differently across numpy versions (``np.float64(1.0)`` in
  numpy 2's ``repr``). Everything is converted to Python ``float`` / ``int`` / ``list`` first.

Floats are otherwise written with Python's shortest round-trip spelling (``repr``), so a file reads back
bit for bit. Rounding, where a writer wants it (the library's ideal imitations), is the writer's choice and
is done before this step with :func:`numpy.round`; this module never rounds.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def canonical_float(x: float) -> float:
    """``x`` as a Python float, with ``-0.0`` made ``0.0``; NaN and infinities pass through."""
    v = float(x)
    return 0.0 if v == 0.0 else v


def float_text(x: float) -> str:
    """The canonical text of one float: shortest round-trip spelling, never ``-0.0``."""
    v = canonical_float(x)
    if not math.isfinite(v):
        raise ValueError(f"cannot write a non-finite number ({v!r})")
    return repr(v)


def canonical(obj: Any) -> Any:
    """A copy of a JSON-like value with every float canonical and numpy values made Python values.

    Dicts keep their key order; tuples become lists (as JSON has them).
    """
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if isinstance(obj, float | np.floating):
        return canonical_float(float(obj))
    if isinstance(obj, int | np.integer):
        return int(obj)
    if isinstance(obj, np.ndarray):
        return canonical(obj.tolist())
    if isinstance(obj, dict):
        return {k: canonical(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [canonical(v) for v in obj]
    return obj


def dumps(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`canonical` ``(obj)``: strict JSON (no NaN), UTF-8 text kept as is."""
    kwargs.setdefault("ensure_ascii", False)
    kwargs.setdefault("allow_nan", False)
    return json.dumps(canonical(obj), **kwargs)
