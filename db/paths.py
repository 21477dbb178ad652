"""Where imitate keeps its files on this machine (no imports beyond the standard library).

One data folder holds the user's motion library (``motions/``), added robots (``robots/``), caches
(``cache/``) and the database (``imitate.db``): ``$IMITATE_DATA_DIR``, else ``$XDG_DATA_HOME/imitate``, else
``~/.local/share/imitate``. ``IMITATE_DATA``, the name the motion library used first, is read when
``IMITATE_DATA_DIR`` is not set. ``IMITATE_DB`` names the database file alone and wins over the folder
(:func:`db.store.default_db_path`).
"""

from __future__ import annotations

import os
from pathlib import Path

DATA_DIR_ENV = "IMITATE_DATA_DIR"
OLD_DATA_DIR_ENV = "IMITATE_DATA"


def xdg_data_dir() -> Path:
    """``$XDG_DATA_HOME/imitate``, else ``~/.local/share/imitate``."""
    xdg = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(xdg).expanduser() / "imitate"


def user_data_dir() -> Path:
    """The user's imitate data folder (not created here): ``$IMITATE_DATA_DIR``, else ``$IMITATE_DATA``, else
    :func:`xdg_data_dir`."""
    base = os.environ.get(DATA_DIR_ENV) or os.environ.get(OLD_DATA_DIR_ENV)
    return Path(base).expanduser() if base else xdg_data_dir()
