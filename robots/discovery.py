"""Where robot folders are found: the built-ins, the user's data directory, and ``IMITATE_ROBOT_PATH``.

A robot folder is named after the robot and holds ``scene.xml`` (robot + floor) that follows imitate's
conventions (see :mod:`robots.spec`; ``imitate robots add`` makes such a folder from a Menagerie-style one).
Search order, first match wins: the built-in robots (``robots/<name>/``), then each directory of
``IMITATE_ROBOT_PATH`` (``os.pathsep``-separated, each holding robot folders), then the user's robots
directory :func:`user_robots_dir`.
"""

from __future__ import annotations

import os
from pathlib import Path

from robots.catalog import ROBOT_NAMES as BUILTIN_NAMES
from robots.catalog import ROBOTS_DIR as BUILTIN_DIR

ROBOT_PATH_ENV = "IMITATE_ROBOT_PATH"


def user_robots_dir() -> Path:
    """``robots/`` in the user's data folder (:func:`db.paths.user_data_dir`): ``$IMITATE_DATA_DIR/robots``,
    else ``$XDG_DATA_HOME/imitate/robots``, else ``~/.local/share/imitate/robots``."""
    from db.paths import user_data_dir

    return user_data_dir() / "robots"


def search_dirs() -> list[Path]:
    """The directories searched for user robot folders, in order."""
    env = [Path(p) for p in os.environ.get(ROBOT_PATH_ENV, "").split(os.pathsep) if p]
    return [*env, user_robots_dir()]


def robot_dirs() -> dict[str, Path]:
    """Every robot found: name -> folder (built-ins first, then the search directories, first match wins)."""
    found = {n: BUILTIN_DIR / n for n in BUILTIN_NAMES}
    for d in search_dirs():
        if not d.is_dir():
            continue
        for sub in sorted(d.iterdir()):
            if sub.name.startswith("."):  # a copy under way or a removal (robots.folder), never a robot
                continue
            if sub.is_dir() and (sub / "scene.xml").is_file() and sub.name not in found:
                found[sub.name] = sub
    return found
