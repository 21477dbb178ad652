"""Kinematic retargeting by limb directions (motions.retarget)."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from motions import library
from motions import teacher_motions as tm
from motions.motion import Motion
from motions.retarget import (
    SEGMENT_NAMES,
    Kinematics,
    RetargetError,
    _min_rotation,
    default_segments,
    driving_joints,
    retarget,
)

ARM_S = ("Left_Shoulder", "Left_Arm1", "Right_Shoulder", "Right_Arm1")


def _smooth_student_motion() -> Motion:
    """A KHR-2HV motion moving arms and legs well inside their limits (no segment along a joint axis)."""
    spec = robots.load("khr2hv")
    t = np.arange(40) / 16.0
    joints = ("Left_Shoulder", "Left_Arm1", "Left_Hand", "Right_Shoulder", "Right_Arm1",
              "Right_Leg1", "Right_leg3", "Right_Ankle", "Right_Hip", "Right_Foot")
    amp = np.radians([60, 30, -40, -50, -25, -40, 60, 25, 8, -6])
    base = np.radians([20, 15, -20, -20, -10, -10, 20, 10, 3, -2])
    env = np.sin(np.pi * t / t[-1])[:, None] ** 2
    a = base + env * amp * np.sin(1.3 * t[:, None] + np.arange(len(joints))[None, :])
    a = np.clip(a, spec.lower_rad[spec.indices(joints)], spec.upper_rad[spec.indices(joints)])
    return Motion("khr2hv", joints, 16.0, a, name="probe")


def test_retarget_onto_the_same_robot_recovers_the_joint_angles() -> None:
    m = _smooth_student_motion()
    out, rep = retarget(m, "khr2hv", joints=m.joint_names)
    np.testing.assert_allclose(out.angles_rad, m.angles_rad, atol=1e-6)
    assert rep.worst_error_deg.max() < 1e-4
    absolute, _ = retarget(m, "khr2hv", joints=m.joint_names, absolute=True)  # same robot: the same
    np.testing.assert_allclose(absolute.angles_rad, m.angles_rad, atol=1e-6)


def test_retargeted_arms_point_where_the_teachers_point() -> None:
    teacher = tm.arm_test_reach()
    out, rep = retarget(teacher, "khr2hv", joints=ARM_S)
    assert rep.worst_error_deg.max() < 1e-3
    ts, ss = robots.load("hoap2"), robots.load("khr2hv")
    segs = ("left_upper_arm", "right_upper_arm")
    kt, ks = Kinematics(ts, segs), Kinematics(ss, segs)
    rot = [_min_rotation(a, b) for a,
           b in zip(kt.directions(ts.home_rad), ks.directions(ss.home_rad), strict=True)]
    full_t, full_s = teacher.full(ts), out.full(ss)
    for f in range(0, teacher.frames, 7):
        want = np.array([r @ d for r, d in zip(rot, kt.directions(full_t[f]), strict=True)])
        np.testing.assert_allclose(ks.directions(full_s[f]), want, atol=1e-6)
    # the teacher at home maps to the student at home; raising the arm forward raises it forward
    np.testing.assert_allclose(out.angles_rad[0], ss.home_rad[ss.indices(ARM_S)], atol=1e-9)
    peak = int(np.argmax(np.abs(teacher.angles_rad[:, 2] - ts.home_rad[ts.index("rarm_joint_1")])))
    assert np.degrees(out.angles_rad[peak, ARM_S.index("Right_Shoulder")]) < -90  # right arm up (axis +y)
    # and the library's ideal is exactly this retargeting (rounded to 1e-10 rad)
    np.testing.assert_allclose(library.get("arm_test_reach", "khr2hv").angles_rad, out.angles_rad, atol=1e-9)


def test_joint_limits_hold_where_a_direction_is_out_of_reach() -> None:
    # KHR-2HV's shoulder cannot swing back: a HOAP-2 arm swung back is clipped at the limit
    keys = [tm.Key(0.0), tm.Key(2.0, {"larm_joint_1": 40.0}), tm.Key(tm.END_S)]
    teacher = tm.keyframed("hoap2", ("larm_joint_1",), keys, "back", provenance="test")
    out, rep = retarget(teacher, "khr2hv", joints=("Left_Shoulder", "Left_Arm1"))
    ss = robots.load("khr2hv")
    lo = ss.lower_rad[ss.indices(out.joint_names)]
    assert np.all(out.angles_rad >= lo - 1e-12)
    assert out.angles_rad[32, 0] == pytest.approx(lo[0])
    assert rep.worst_error_deg.max() > 20  # and the report says the direction was not reached


def test_segments_and_their_joints() -> None:
    own = driving_joints(robots.load("khr2hv"))
    assert set(own) == set(SEGMENT_NAMES)
    assert own["left_upper_arm"] == ("Left_Shoulder", "Left_Arm1")
    assert own["left_forearm"] == ("Left_Hand",)
    assert own["right_thigh"] == ("Right_Hip", "Right_Leg1")
    assert own["right_shank"] == ("Right_leg3",)
    assert own["right_foot_up"] == ("Right_Ankle", "Right_Foot")
    assert default_segments(robots.load("khr2hv"), ARM_S) == ("left_upper_arm", "right_upper_arm")


def test_bad_requests_name_what_is_valid() -> None:
    with pytest.raises(RetargetError, match="valid joints: Head"):
        retarget(tm.arm_test_reach(), "khr2hv", joints=("Left_Elbow",))
    with pytest.raises(RetargetError, match="valid: left_upper_arm"):
        retarget(tm.arm_test_reach(), "khr2hv", joints=ARM_S, segments=("left_wing",))
    with pytest.raises(RetargetError, match="turn no limb segment"):
        retarget(tm.arm_test_reach(), "khr2hv", joints=("Head",))
