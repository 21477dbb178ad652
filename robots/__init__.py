"""Robot models (MJCF) and the :class:`RobotSpec` read from each compiled model.

Every robot is a folder ``robots/<name>/`` in MuJoCo Menagerie's shape: ``<name>.xml`` (the robot),
``scene.xml`` (floor and light, includes the robot) and ``README.md`` (where every number came from).
The joint table of a robot exists once, in its MJCF; :func:`load` reads it back from the compiled model.

``robots.catalog`` (the robot names and files) loads without MuJoCo; the names of ``robots.spec`` load it
on first use, so a command that only needs the names (the CLI's parser) does not pay for MuJoCo.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from robots.catalog import ROBOT_NAMES, ROBOTS_DIR, UnknownRobotError, scene_path

if TYPE_CHECKING:
    from robots.spec import RobotSpec, UnknownJointError, check_joint_names, load

_FROM_SPEC = ("RobotSpec", "UnknownJointError", "check_joint_names", "load")

__all__ = [
    "ROBOTS_DIR",
    "ROBOT_NAMES",
    "RobotSpec",
    "UnknownJointError",
    "UnknownRobotError",
    "check_joint_names",
    "load",
    "scene_path",
]


def __getattr__(name: str) -> Any:
    """The names of :mod:`robots.spec`, imported (with MuJoCo) the first time one is used."""
    if name in _FROM_SPEC:
        return getattr(importlib.import_module("robots.spec"), name)
    raise AttributeError(f"module 'robots' has no attribute {name!r}")
