"""Motions: the :class:`Motion` type, file codecs (RCB, HOAP-2 CSV, CSV/JSON/NPZ) and the motion library.

What lives here: ``motion.py`` (the type), ``library/`` (the built-in motions and their manifest),
``io.py`` (finding, loading, saving and importing motion files), the codecs (``formats/``: one module per
format and their one header contract; ``hoap2_csv.py``,
the RCB modules), ``matrix.py`` (the conversion matrix as a file and its application to a motion),
``channels.py`` (the KHR-2HV's RCB servo channels), ``retarget.py`` and the builders of the library's motions.

Importing the package loads nothing heavy; :class:`Motion`, :class:`MotionError` and
:func:`user_library_dir` load their modules (and numpy) on first use.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from motions.io import user_library_dir
    from motions.motion import Motion, MotionError

_LAZY = {"Motion": "motions.motion", "MotionError": "motions.motion", "user_library_dir": "motions.io"}

__all__ = ["Motion", "MotionError", "user_library_dir"]


def __getattr__(name: str) -> Any:
    """The package's names, each imported from its module the first time it is used."""
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'motions' has no attribute {name!r}")
