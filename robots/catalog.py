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
    """Path of the robot's ``scene.xml`` (robot + floor + light)."""
    if name not in ROBOT_NAMES:
        raise UnknownRobotError(f"unknown robot {name!r}; valid robots: {', '.join(ROBOT_NAMES)}")
    return ROBOTS_DIR / name / "scene.xml"
