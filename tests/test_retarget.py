"""Kinematic retargeting by limb directions (motions.retarget)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import robots
from cli import main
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
from robots.segments import robot_segments
from tests import paper_tables
from tests.menagerie import menagerie_dir, needs_menagerie
from tests.numeric_compare import LIBRARY_ATOL_RAD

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
    # and the library's ideal is this retargeting (rounded to 1e-10 rad), up to the cross-machine tolerance:
    # the committed file was solved on another machine (tests/numeric_compare.py: LIBRARY_ATOL_RAD)
    np.testing.assert_allclose(library.get("arm_test_reach", "khr2hv").angles_rad, out.angles_rad,
                               atol=LIBRARY_ATOL_RAD)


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


@pytest.mark.parametrize("name", robots.ROBOT_NAMES)
def test_derived_segments_point_where_the_hand_typed_tables_point(name: str) -> None:
    """robots.segments derives the paper pair's hand-typed segments (tests/paper_tables.py): the same
    directions at home and at random poses (the same points but for KHR-2HV's forearm end, taken where the
    hand reaches farthest, 7.4 cm below the elbow, where the table took 4 cm: the same line)."""
    spec = robots.load(name)
    typed = Kinematics(spec, SEGMENT_NAMES, paper_tables.segments(name))
    derived = Kinematics(spec, SEGMENT_NAMES)
    rng = np.random.default_rng(7)
    poses = [spec.clip(spec.home_rad + rng.uniform(-0.6, 0.6, spec.dof)) for _ in range(5)]
    for q in [spec.home_rad, *poses]:
        # unit vectors this close are within 1e-12 rad of each other (arccos cannot resolve it)
        assert np.abs(typed.directions(q) - derived.directions(q)).max() < 1e-12
    same = {s for s, seg in paper_tables.segments(name).items() if robot_segments(name)[s] == seg}
    assert same == set(SEGMENT_NAMES) - ({"left_forearm", "right_forearm"} if name == "khr2hv" else set())


def test_a_corpus_teacher_retargets_the_same_with_derived_and_hand_typed_segments(
        monkeypatch: pytest.MonkeyPatch) -> None:
    teacher = library.get("punch_left", "hoap2")  # the corpus motion the two tables differ most on
    derived, _ = retarget(teacher, "khr2hv")
    monkeypatch.setattr("motions.retarget.robot_segments", paper_tables.segments)
    typed, _ = retarget(teacher, "khr2hv")
    # measured: 1.2e-14 rad at most over the 14 corpus teachers
    assert np.abs(derived.angles_rad - typed.angles_rad).max() < 1e-9


@pytest.fixture
def op3(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[str]:
    """Robotis OP3 from the Menagerie package, added with 'imitate robots add' into a scratch data dir."""
    monkeypatch.setenv("IMITATE_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.delenv("IMITATE_ROBOT_PATH", raising=False)
    robots.load.cache_clear()
    assert main(["robots", "add", str(menagerie_dir() / "robotis_op3"), "--name", "op3"]) == 0
    yield "op3"
    robots.load.cache_clear()


@needs_menagerie
@pytest.mark.parametrize("motion", ["walk_forward", "punch_right", "bow"])
def test_kondos_motions_retarget_onto_an_added_op3(op3: str, motion: str) -> None:
    """KHR-2HV -> OP3: the arms point where KHR-2HV's point (OP3's derived home holds them out sideways, 90
    degrees from KHR-2HV's hanging arms, so they are matched absolutely) and the feet stay flat as
    KHR-2HV's."""
    teacher = library.get(motion, "khr2hv")
    out, rep = retarget(teacher, op3)
    arms = ("left_upper_arm", "left_forearm", "right_upper_arm", "right_forearm")
    assert rep.absolute_segments == arms
    assert rep.worst_error_deg.max() < 0.1  # measured: 0.00 deg on these; 2.1 deg at most on happy
    ts, ss = robots.load("khr2hv"), robots.load(op3)
    segs = (*arms, "left_foot_up", "right_foot_up", "left_shank", "right_shank")
    kt, ks = Kinematics(ts, segs), Kinematics(ss, segs)
    full_t, full_s = teacher.full(ts), out.full(ss)
    for f in range(0, teacher.frames, 5):
        cos = np.sum(kt.directions(full_t[f]) * ks.directions(full_s[f]), axis=1)
        assert np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))).max() < 0.1, f
    assert out.joint_names == tuple(j for j in ss.joint_names if not j.startswith("head_"))
    idx = ss.indices(out.joint_names)
    assert np.all(out.angles_rad >= ss.lower_rad[idx] - 1e-12)
    assert np.all(out.angles_rad <= ss.upper_rad[idx] + 1e-12)
    # and back onto KHR-2HV: Kondo's motion again (measured: within 4e-10 degrees)
    back, _ = retarget(out, "khr2hv")
    want = teacher.angles_rad[:, [teacher.joint_names.index(j) for j in back.joint_names]]
    np.testing.assert_allclose(back.angles_rad, want, atol=1e-8)


def test_default_joints_are_the_arms_and_legs() -> None:
    """The waist or pelvis (the torso limb) and the head are solved only when named: a torso hinge is
    redundant with the hips and lets the solver wander (Booster T1's waist went to -79 degrees on a walk)."""
    out, _ = retarget(library.get("bow", "khr2hv"), "hoap2")
    spec = robots.load("hoap2")
    assert out.joint_names == tuple(j for j in spec.joint_names if j not in ("body_joint_1", "head_joint_1",
                                                                            "head_joint_2"))
    assert retarget(tm.arm_test_reach(), "khr2hv")[0].joint_names == robots.load("khr2hv").joint_names[1:]
