"""The built-in motion library: contents, manifest, reproducible build, and the checks in simulation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robots
from engine import experiments
from motions import corpus, library
from motions import teacher_motions as tm
from motions.motion import MotionError
from tests.numeric_compare import LIBRARY_ATOL_RAD, LIBRARY_ROUNDED, folder_report
from tools import library_build

NAMES = ("arm_raise_rotate", "arm_wave_cross", "arm_test_reach", "knee_bend_twist", "kick")


def test_library_has_the_papers_motions_for_both_robots() -> None:
    assert library.names() == NAMES + corpus.names()
    for e in library.entries()[: len(NAMES)]:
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
            # starts and ends at home
            np.testing.assert_allclose(m.angles_rad[[0, -1]], [home, home], atol=1e-9)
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
            assert (
                library.entry(motion)["teacher_joints"] == library.entry(exp.train_motion)["teacher_joints"]
            )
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


def test_rebuild_reproduces_the_committed_files(tmp_path: Path) -> None:
    """A fresh build equals the committed library: every name, joint, string and count exactly, every number
    within LIBRARY_ATOL_RAD (or one rounding unit of a rounded report); the failure names the largest
    difference by file, frame and joint. The same under another numeric path: tests/test_numeric_paths.py."""
    written = library_build.build(tmp_path)
    report = folder_report(library.LIBRARY_DIR, tmp_path, [p.name for p in written], LIBRARY_ATOL_RAD,
                           LIBRARY_ROUNDED)
    assert report.files == len(library.entries()) * 2 + 1
    assert report.ok, report.message()


def test_ideal_kick_is_kondos_kick_retimed_to_the_teacher() -> None:
    ideal = library.get("kick", "khr2hv")
    spec = robots.load("khr2hv")
    assert ideal.joint_names == spec.joint_names  # all 17 joints, Kondo's arms included
    assert ideal.meta["source_rcb"] == library_build.KONDO_KICK
    labelled = {k.label: k.t_s for k in tm.KICK_KEYS}
    times = [labelled[lab] for lab in library_build.KONDO_AT_KICK_KEY]
    assert ideal.meta["key_times_s"] == times and times == sorted(times)
    assert [t for t, item in library_build.ideal_kick_keys() if item] == times
    # at the teacher's "kick" key the ideal is at Kondo's "Dribble C" pose, which raises the left arm 63°
    f = round(labelled["kick"] * tm.RATE_HZ)
    assert f / tm.RATE_HZ == labelled["kick"]
    assert np.degrees(ideal.angles_rad[f, spec.index("Left_Shoulder")]) == pytest.approx(63.28125)
    assert np.degrees(ideal.angles_rad[f, spec.index("Right_Leg1")]) == pytest.approx(-70.3125)


def test_ideal_kick_rejects_an_unknown_teacher_key(monkeypatch: pytest.MonkeyPatch) -> None:
    keys = tuple(tm.Key(k.t_s, k.offset_deg,
                        "flourish" if k.label == "swing" else k.label) for k in tm.KICK_KEYS)
    monkeypatch.setattr(tm, "KICK_KEYS", keys)
    with pytest.raises(ValueError, match="'flourish'; known labels: shift, knee up"):
        library_build.ideal_kick_keys()


def test_teacher_kick_is_quick_within_the_servo_speed() -> None:
    spec = robots.load("hoap2")
    m = library.get("kick", "hoap2")
    speed = np.abs(np.diff(m.angles_rad, axis=0)).max() * m.rate_hz
    assert 0.8 * spec.max_velocity_rad_s < speed <= spec.max_velocity_rad_s  # 5 rad/s, and close to it
    keys = {k.label: k.t_s for k in tm.KICK_KEYS}
    assert keys["shift"] - keys["still"] < 0.25  # a quick weight shift, as Kondo's 0.2 s
    assert keys["home"] - keys["still"] < 1.5 * 2.46  # the whole kick at about Kondo's pace (2.46 s)
    assert m.joint_names == tm.LEG_JOINTS  # the arms (not listed) stay at home


def test_keyframes_are_checked() -> None:
    ok = [tm.Key(0.0), tm.Key(1.0, {"larm_joint_1": -30.0}), tm.Key(tm.END_S)]
    m = tm.keyframed("hoap2", ("larm_joint_1",), ok, "k", provenance="test")
    off = np.degrees(
        m.angles_rad[:, 0] - robots.load("hoap2").home_rad[robots.load("hoap2").index("larm_joint_1")]
    )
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
            np.testing.assert_allclose(c["rleg_joint_3"] + c["rleg_joint_4"] + c["rleg_joint_5"], 0.0,
                                       atol=1e-15)


def test_library_checks_in_simulation() -> None:
    """The facts the experiments rest on (numbers in motions/library/README.md)."""
    from engine.library_checks import experiment_checks, stand_checks, unstable_checks

    stand = stand_checks()  # 10 episodes of the paper's motions, 28 of the corpus
    paper = [r for r in stand if r["role"] != corpus.ROLE]
    assert len(paper) == 10 and not any(r["fell"] for r in paper), paper
    # Kondo's originals, the corpus ideals, stand on the KHR-2HV (the probe: 14 of 14)
    ideals = [r for r in stand if r["role"] == corpus.ROLE and r["robot"] == "khr2hv"]
    assert len(ideals) == 14 and not any(r["fell"] for r in ideals), ideals

    exps = experiment_checks()  # no simulation
    for name, e in exps.items():
        for row in e["least_squares"]:
            for c in row["train_concordance"]:  # the ideals are not exact linear images of the teachers
                assert 85.0 <= c <= 98.0, (name, row)
    double = {tuple(r["train"]): r["test_concordance"] for r in exps["double"]["least_squares"]}
    assert double[("arm_raise_rotate", "arm_wave_cross")] > double[("arm_raise_rotate",)] + 10

    kick = unstable_checks()  # 43 episodes
    # the motions issue: the teacher kick copied joint for joint onto the student falls ...
    assert kick["naive_copy"]["kick_fell"], kick
    # ... so does the least-squares conversion trained on knee_bend_twist, while conversions near it stand
    assert kick["least_squares"]["kick_fell"], kick
    assert not kick["shift_held"]["kick_fell"], kick
    assert kick["shift_held"]["train_concordance"] > kick["least_squares"]["train_concordance"] - 2.0
    assert kick["neighbourhood"]["best_standing"] is not None


def test_the_ideal_kick_needs_its_arms() -> None:
    """The ideal kick stands (test_library_checks_in_simulation) and falls with its arms held at home."""
    from engine.sim import Simulator

    spec = robots.load("khr2hv")
    ideal = library.get("kick", "khr2hv")
    arms = spec.indices(["Left_Shoulder", "Left_Arm1", "Left_Hand", "Right_Shoulder", "Right_Arm1",
                         "Right_Hand"])
    with_arms = ideal.full(spec)
    arms_home = with_arms.copy()
    arms_home[:, arms] = spec.home_rad[arms]
    assert np.abs(with_arms - arms_home).max() > np.radians(30.0)  # Kondo's arms do move
    with Simulator("khr2hv") as sim:
        stands, falls = sim.run_batch(np.stack([with_arms, arms_home]), ideal.rate_hz)
    assert not stands.fell and falls.fell, (stands, falls)


# ---------------------------------------------------------------------------------------------- the corpus
def test_corpus_ships_kondos_files_with_their_licence() -> None:
    sources = library_build.SOURCES_DIR
    assert "Apache License" in (sources / "LICENSE").read_text(encoding="utf-8")
    readme = (sources / "README.md").read_text(encoding="utf-8")
    assert len(corpus.CORPUS) == 14
    for c in corpus.CORPUS:
        assert (sources / c.rcb).is_file() and c.rcb in readme
        e = library.entry(c.name)
        assert e["role"] == corpus.ROLE and e["source_rcb"] == c.rcb and e["rate_hz"] == corpus.RATE_HZ
        assert "synthetic" in e["provenance"]["hoap2"] and c.rcb in e["provenance"]["khr2hv"]


def test_corpus_ideal_is_kondos_motion_and_teacher_is_its_retargeting() -> None:
    from motions.rcb import load_trajectory

    khr, hoap = robots.load("khr2hv"), robots.load("hoap2")
    for name in ("bow", "happy"):
        e = library.entry(name)
        ideal, teacher = library.get(name, "khr2hv"), library.get(name, "hoap2")
        played = load_trajectory(library_build.SOURCES_DIR / e["source_rcb"], rate_hz=corpus.RATE_HZ)
        np.testing.assert_allclose(ideal.angles_rad, played.select(khr.joint_names, khr), atol=1e-9)
        assert teacher.frames == ideal.frames and teacher.rate_hz == ideal.rate_hz
        # the entry's joints are exactly those that move
        for m, spec, key in ((ideal, khr, "student_joints"), (teacher, hoap, "teacher_joints")):
            span = np.ptp(m.select(spec.joint_names, spec), axis=0)
            assert e[key] == [j for j, x in zip(spec.joint_names, span,
                                                strict=True) if x > corpus.MOVING_TOLERANCE_RAD]
    # the teacher follows the ideal: its right shoulder pitch moves when Kondo's does in the punch
    assert "rarm_joint_1" in library.entry("punch_right")["teacher_joints"]
    assert len(corpus.joints("hoap2")) == 21 and len(corpus.joints("khr2hv")) == 16
    # Kondo moves the head, the retargeted teachers never do: not part of the whole-body conversion
    assert any("Head" in library.entry(n)["student_joints"] for n in corpus.names())
    assert not any(j.startswith("head") for n in corpus.names() for j in library.entry(n)["teacher_joints"])
    assert "Head" not in corpus.joints("khr2hv")


def test_paper_motions_are_not_in_the_corpus() -> None:
    assert not set(NAMES) & set(corpus.names())
    for name in NAMES:
        assert library.entry(name)["role"] != corpus.ROLE


def test_corpus_teacher_keeps_the_contact_schedule_that_stands() -> None:
    """walk_left_diag falls with the reference's contacts and stands with Kondo's (measured 2026-12-22);
    the build keeps the one that stands, and the committed teacher is that one."""
    from engine.sim import SimConfig, Simulator

    ref, _ = library_build._balanced_teacher("walk_left_diag", "reference")
    kept = library_build.corpus_teacher("walk_left_diag")
    assert kept.meta["balance_contacts"] == "source"
    with Simulator("hoap2", SimConfig()) as sim:
        assert sim.trace(ref.full(sim.spec), ref.rate_hz)[0].fell
        assert not sim.trace(kept.full(sim.spec), kept.rate_hz)[0].fell
    committed = library.get("walk_left_diag", "hoap2")
    assert np.allclose(committed.angles_rad, kept.angles_rad, atol=1e-9)
