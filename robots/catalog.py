"""Which robots imitate ships and where their files are (no MuJoCo needed: the CLI's parser reads this)."""

from __future__ import annotations

from pathlib import Path

ROBOTS_DIR = Path(__file__).resolve().parent
ROBOT_NAMES: tuple[str, ...] = ("hoap2", "khr2hv")
"""Robots shipped with imitate: the teacher (HOAP-2) and the student (KHR-2HV)."""


class UnknownRobotError(KeyError):
    """A robot name that is not one of :data:`ROBOT_NAMES`."""

    def __str__(self) -> str:  # KeyError quotes its message; a user wants plain text
        return str(self.args[0])


def scene_path(name: str) -> Path:
    """Path of the robot's ``scene.xml`` (robot + floor + light): a built-in or an added robot
    (:func:`robots.discovery.robot_dirs`)."""
    if name in ROBOT_NAMES:
        return ROBOTS_DIR / name / "scene.xml"
    from robots.discovery import robot_dirs  # the search path and the user's folder, read on demand

    found = robot_dirs()
    if name not in found:
        raise UnknownRobotError(f"unknown robot {name!r}; valid robots: {', '.join(found)} "
                                "(add one with 'imitate robots add DIR')")
    return found[name] / "scene.xml"
