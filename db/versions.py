"""The versions a result was computed with: recorded with every job and every matrix file.

Reading them loads no library (``importlib.metadata`` reads the installed distributions' metadata), so the
CLI's light commands can call :func:`versions` without importing mujoco.
"""

from __future__ import annotations

import platform
from functools import cache
from importlib import metadata

RECORDED = ("imitate", "mujoco", "numpy")
"""The distributions whose versions decide a result bit for bit (with the Python version)."""


@cache
def versions() -> dict[str, str]:
    """``{"imitate": "0.1.0", "mujoco": "4.1.0", "numpy": "2.4.6", "python": "3.11.7"}``.

    A distribution that is not installed (a source checkout run without ``pip install``) reads
    ``"not installed"``.
    """
    out: dict[str, str] = {}
    for dist in RECORDED:
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[dist] = "not installed"
    out["python"] = platform.python_version()
    return out


def describe(v: dict[str, str] | None) -> str:
    """One line for people: ``imitate 0.1.0, mujoco 4.1.0, numpy 2.4.6, python 3.11.7`` (``—`` if unknown)."""
    if not v:
        return "—"
    return ", ".join(f"{k} {val}" for k, val in v.items())
