"""The paper pair's hand-typed tables, kept as what the derivation (robots.roles, robots.segments) must
reproduce: the retargeter's limb segments of HOAP-2 and KHR-2HV (once ``motions.retarget.SEGMENTS``), named
by the joints at their ends as the robots' fact sheets name them, and the naive copy's role table (once
``engine.objectives.NAIVE_ROLES``)."""

from __future__ import annotations

import numpy as np

import robots
from robots.segments import Point, Segment

# segment -> (start joint, end joint, end offset in the end joint's body, m); the start is the joint's anchor.
_HOAP2 = {
    "left_upper_arm": ("larm_joint_1", "larm_joint_4", (0.0, 0.0, 0.0)),
    "left_forearm": ("larm_joint_4", "larm_joint_5", (0.0, 0.0, 0.0)),
    "right_upper_arm": ("rarm_joint_1", "rarm_joint_4", (0.0, 0.0, 0.0)),
    "right_forearm": ("rarm_joint_4", "rarm_joint_5", (0.0, 0.0, 0.0)),
    "left_thigh": ("lleg_joint_3", "lleg_joint_4", (0.0, 0.0, 0.0)),
    "left_shank": ("lleg_joint_4", "lleg_joint_5", (0.0, 0.0, 0.0)),
    "left_foot_forward": ("lleg_joint_6", "lleg_joint_6", (0.05, 0.0, 0.0)),
    "left_foot_up": ("lleg_joint_6", "lleg_joint_6", (0.0, 0.0, 0.05)),
    "right_thigh": ("rleg_joint_3", "rleg_joint_4", (0.0, 0.0, 0.0)),
    "right_shank": ("rleg_joint_4", "rleg_joint_5", (0.0, 0.0, 0.0)),
    "right_foot_forward": ("rleg_joint_6", "rleg_joint_6", (0.05, 0.0, 0.0)),
    "right_foot_up": ("rleg_joint_6", "rleg_joint_6", (0.0, 0.0, 0.05)),
}
_KHR2HV = {
    "left_upper_arm": ("Left_Arm1", "Left_Hand", (0.0, 0.0, 0.0)),
    # KHR-2HV has no wrist: its forearm ends at the hand box's lower end, 4 cm below the elbow.
    "left_forearm": ("Left_Hand", "Left_Hand", (0.0, 0.0, -0.04)),
    "right_upper_arm": ("Right_Arm1", "Right_Hand", (0.0, 0.0, 0.0)),
    "right_forearm": ("Right_Hand", "Right_Hand", (0.0, 0.0, -0.04)),
    "left_thigh": ("Left_Leg1", "Left_Leg3", (0.0, 0.0, 0.0)),
    "left_shank": ("Left_Leg3", "Left_Ankle", (0.0, 0.0, 0.0)),
    "left_foot_forward": ("Left_Foot", "Left_Foot", (0.05, 0.0, 0.0)),
    "left_foot_up": ("Left_Foot", "Left_Foot", (0.0, 0.0, 0.05)),
    "right_thigh": ("Right_Leg1", "Right_leg3", (0.0, 0.0, 0.0)),
    "right_shank": ("Right_leg3", "Right_Ankle", (0.0, 0.0, 0.0)),
    "right_foot_forward": ("Right_Foot", "Right_Foot", (0.05, 0.0, 0.0)),
    "right_foot_up": ("Right_Foot", "Right_Foot", (0.0, 0.0, 0.05)),
}
SEGMENT_JOINTS: dict[str, dict[str, tuple[str, str, tuple[float, float, float]]]] = {
    "hoap2": _HOAP2, "khr2hv": _KHR2HV}
"""The hand-typed segments of each robot: segment -> (start joint, end joint, end offset)."""


def segments(robot: str) -> dict[str, Segment]:
    """The hand-typed table of ``robot`` as :class:`robots.segments.Segment` values (body points)."""
    model = robots.load(robot).model()

    def at(joint: str, offset: tuple[float, float, float]) -> Point:
        j = model.joint(joint).id
        local = model.jnt_pos[j] + np.asarray(offset)
        body = model.body(int(model.jnt_bodyid[j])).name
        return Point(body, (float(local[0]), float(local[1]), float(local[2])))

    table = SEGMENT_JOINTS[robot]
    return {s: Segment(at(a, (0.0, 0.0, 0.0)), at(b, off)) for s, (a, b, off) in table.items()}


NAIVE_ROLES: dict[str, str] = {
    # KHR-2HV joint -> HOAP-2 joint with the same role (the naive 1:1 copy)
    "Head": "head_joint_1",
    "Left_Shoulder": "larm_joint_1",
    "Left_Arm1": "larm_joint_2",
    "Left_Hand": "larm_joint_4",
    "Right_Shoulder": "rarm_joint_1",
    "Right_Arm1": "rarm_joint_2",
    "Right_Hand": "rarm_joint_4",
    "Left_Hip": "lleg_joint_2",
    "Left_Leg1": "lleg_joint_3",
    "Left_Leg3": "lleg_joint_4",
    "Left_Ankle": "lleg_joint_5",
    "Left_Foot": "lleg_joint_6",
    "Right_Hip": "rleg_joint_2",
    "Right_Leg1": "rleg_joint_3",
    "Right_leg3": "rleg_joint_4",
    "Right_Ankle": "rleg_joint_5",
    "Right_Foot": "rleg_joint_6",
}
"""Roles shared by the two robots (shoulder pitch, shoulder abduction, elbow, hip roll/pitch, knee, ankles),
as typed by hand: what :func:`robots.roles.naive_map` must derive for the pair."""
