"""The built-in motion library: contents, manifest, reproducible build, and the checks in simulation."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from engine import experiments
from motions import library, library_build
from motions import teacher_motions as tm
from motions.motion import MotionError

NAMES = ("arm_raise_rotate", "arm_wave_cross", "arm_test_reach", "knee_bend_twist", "kick")


def test_library_has_the_papers_motions_for_both_robots() -> None:
    assert library.names() == NAMES
    for e in library.entries():
        assert e["robots"] == ["hoap2", "khr2hv"]
        assert e["frames"] == 80 and e["rate_hz"] == 16.0 and e["duration_s"] == 79 / 16
        assert e["role"] in ("train", "test")
        assert all(e["provenance"][r] for r in e["robots"])
        for robot in e["robots"]:
            m = library.get(e["name"], robot)
            spec = robots.load(robot)
            m.validate(spec)
            assert (m.name, m.robot, m.frames, m.rate_hz, m.role) == (e["name"], robot, 80, 16.0, e["role"])
            used = e["teacher_joints"] if robot == "hoap2" else e["student_joints"]
            assert set(used) <= set(m.joint_names)
            home = spec.home_rad[spec.indices(m.joint_names)]
            np.testing.assert_allclose(m.angles_rad[[0, -1]], [home, home], atol=1e-9)  # starts and ends at home
            assert np.abs(m.angles_rad[1] - home).max() < np.radians(2.0)  # smooth out of home
            assert np.abs(m.angles_rad - home).max() > np.radians(10.0)  # and it does move


def test_joint_counts_per_experiment() -> None:
    counts = {name: (len(library.entry(name)["teacher_joints"]), len(library.entry(name)["student_joints"]))
              for name in NAMES}
    assert counts == {"arm_raise_rotate": (4, 4), "arm_wave_cross": (4, 4), "arm_test_reach": (4, 4),
                      "knee_bend_twist": (7, 8), "kick": (7, 8)}
    for name in experiments.names():
        exp = experiments.get(name)
        for motion in {m for r in exp.runs for m in r.train} | set(exp.test):
            assert name in library.entry(motion)["experiments"]
            assert library.entry(motion)["teacher_joints"] == library.entry(exp.train_motion)["teacher_joints"]
    # the teacher kicks without moving its arms; the student's arm is the 8th joint
    assert not any("arm" in j for j in library.entry("kick")["teacher_joints"])
    assert "Left_Arm1" in library.entry("kick")["student_joints"]


def test_unknown_names_list_what_there_is() -> None:
    with pytest.raises(KeyError, match="arm_raise_rotate, arm_wave_cross"):
        library.get("no_such_motion")
    with pytest.raises(KeyError, match="library robots: hoap2, khr2hv"):
        library.get("kick", "nao")
    assert library.parse_ref("kick") == ("kick", "khr2hv")
    assert library.parse_ref("kick:hoap2") == ("kick", "hoap2")
    assert library.is_library_ref("kick:hoap2") and not library.is_library_ref("kick:nao")


def test_rebuild_reproduces_the_committed_files_byte_for_byte() -> None:
    assert library_build.differences() == []


def test_ideal_kick_is_kondos_kick_retimed_to_the_teacher() -> None:
    ideal = library.get("kick", "khr2hv")
    spec = robots.load("khr2hv")
    assert ideal.joint_names == spec.joint_names  # all 17 joints, Kondo's arms included
    assert ideal.meta["source_rcb"] == library_build.KONDO_KICK
    times = [k.t_s for k in tm.KICK_KEYS[1:]]
    assert ideal.meta["key_times_s"] == times
    # at the teacher's "kick" key the ideal is at Kondo's "Dribble C" pose, which raises the left arm 63°
    f = round(tm.KICK_KEYS[4].t_s * tm.RATE_HZ)
    assert f / tm.RATE_HZ == tm.KICK_KEYS[4].t_s
    assert np.degrees(ideal.angles_rad[f, spec.index("Left_Shoulder")]) == pytest.approx(63.28125)
    assert np.degrees(ideal.angles_rad[f, spec.index("Right_Leg1")]) == pytest.approx(-70.3125)


def test_keyframes_are_checked() -> None:
    ok = [tm.Key(0.0), tm.Key(1.0, {"larm_joint_1": -30.0}), tm.Key(tm.END_S)]
    m = tm.keyframed("hoap2", ("larm_joint_1",), ok, "k", provenance="test")
    off = np.degrees(m.angles_rad[:, 0] - robots.load("hoap2").home_rad[robots.load("hoap2").index("larm_joint_1")])
    assert off.min() == pytest.approx(-30.0) and off.max() <= 1e-12  # no overshoot past the keys
    with pytest.raises(MotionError, match="must be home"):
        tm.keyframed("hoap2", ("larm_joint_1",), [tm.Key(0.0, {"larm_joint_1": 5.0}), tm.Key(tm.END_S)], "k",
                     provenance="test")
    with pytest.raises(MotionError, match="rarm_joint_9"):
        tm.keyframed("hoap2", ("larm_joint_1",), [tm.Key(0.0), tm.Key(1.0, {"rarm_joint_9": 5.0}),
                                                   tm.Key(tm.END_S)], "k", provenance="test")
    with pytest.raises(MotionError, match="outside its range"):
        tm.keyframed("hoap2", ("larm_joint_2",), [tm.Key(0.0), tm.Key(1.0, {"larm_joint_2": 120.0}),
                                                   tm.Key(tm.END_S)], "k", provenance="test")
    with pytest.raises(MotionError, match="valid names"):
        tm.teacher_motion("dance")


def test_teacher_leg_motions_keep_the_foot_level_and_the_shift_parallel() -> None:
    spec = robots.load("hoap2")
    for name in ("knee_bend_twist", "kick"):
        m = library.get(name, "hoap2")
        d = m.angles_rad - spec.home_rad[spec.indices(m.joint_names)]
        c = {j: d[:, i] for i, j in enumerate(m.joint_names)}
        np.testing.assert_allclose(c["lleg_joint_2"], -c["lleg_joint_6"], atol=1e-15)
        np.testing.assert_allclose(c["lleg_joint_6"], c["rleg_joint_6"], atol=1e-15)
        if name == "knee_bend_twist":
            np.testing.assert_allclose(c["rleg_joint_3"] + c["rleg_joint_4"] + c["rleg_joint_5"], 0.0, atol=1e-15)


def test_library_checks_in_simulation() -> None:
    """The facts the experiments rest on (numbers in motions/library/README.md)."""
    from engine.cli.motions_cmd import experiment_checks, stand_checks, unstable_checks

    stand = stand_checks()  # 10 episodes
    assert len(stand) == 10 and not any(r["fell"] for r in stand), stand

    exps = experiment_checks()  # no simulation
    for name, e in exps.items():
        for row in e["least_squares"]:
            for c in row["train_concordance"]:  # the ideals are not exact linear images of the teachers
                assert 85.0 <= c <= 98.0, (name, row)
    double = {tuple(r["train"]): r["test_concordance"] for r in exps["double"]["least_squares"]}
    assert double[("arm_raise_rotate", "arm_wave_cross")] > double[("arm_raise_rotate",)] + 10

    kick = unstable_checks()  # 43 episodes
    assert kick["least_squares"]["kick_fell"], kick
    assert not kick["shift_held"]["kick_fell"], kick
    assert kick["shift_held"]["train_concordance"] > kick["least_squares"]["train_concordance"] - 2.0
    assert kick["neighbourhood"]["best_standing"] is not None
    assert not kick["naive_copy"]["kick_fell"]  # a finding: these models' KHR-2HV stands the copied kick
