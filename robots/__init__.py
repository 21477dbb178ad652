"""Robot models (MJCF) and the :class:`RobotSpec` read from each compiled model.

Every robot is a folder ``robots/<name>/`` in MuJoCo Menagerie's shape: ``<name>.xml`` (the robot),
``scene.xml`` (floor and light, includes the robot) and ``README.md`` (where every number came from).
The joint table of a robot exists once, in its MJCF; :func:`load` reads it back from the compiled model.
"""

from robots.spec import (
    ROBOT_NAMES,
    RobotSpec,
    UnknownJointError,
    UnknownRobotError,
    check_joint_names,
    load,
    scene_path,
)

__all__ = [
    "ROBOT_NAMES",
    "RobotSpec",
    "UnknownJointError",
    "UnknownRobotError",
    "check_joint_names",
    "load",
    "scene_path",
]
