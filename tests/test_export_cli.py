"""``imitate export``, ``imitate convert``, ``imitate retarget`` and ``imitate motions``, end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import robots
from cli import main
from motions import formats, library
from motions.matrix import ConversionMatrix
from motions.rcb import load_trajectory, read_rcb

ARM_T = ("larm_joint_1", "larm_joint_2", "rarm_joint_1", "rarm_joint_2")
ARM_S = ("Left_Shoulder", "Left_Arm1", "Right_Shoulder", "Right_Arm1")


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict:
    code, out, err = _run(capsys, *argv)
    assert code == 0, err
    return json.loads(out)


def _rms_against(rcb: Path, motion) -> float:
    """RMS (deg) of the RCB file played back at the motion's rate against the motion, over its joints."""
    spec = robots.load("khr2hv")
    played = load_trajectory(rcb, rate_hz=motion.rate_hz)
    n = min(played.frames, motion.frames)
    a = played.select(motion.joint_names, spec)[:n]
    return float(np.degrees(np.sqrt(np.mean((a - motion.angles_rad[:n]) ** 2))))


def test_export_library_motion_as_rcb(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "arm.RCB"
    rep = _json(capsys, "export", "arm_raise_rotate", "--format", "rcb", "-o", str(out), "--json")
    assert set(rep) == {"path", "poses", "rms_deg", "duration_error", "warnings"}
    assert rep["path"] == str(out) and 2 <= rep["poses"] <= 30
    assert rep["rms_deg"] < 3.0 and abs(rep["duration_error"]) < 0.05
    rcb = read_rcb(out)
    assert len(rcb.items) == rep["poses"] and rcb.header.name == "arm_raise_rotate"
    # the file's own replay matches the report, and the ideal it came from
    assert _rms_against(out, library.get("arm_raise_rotate", "khr2hv")) < 5.0


def test_export_csv_and_json_are_the_motion_itself(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    ideal = library.get("kick", "khr2hv")
    for fmt in ("csv", "json"):
        out = tmp_path / f"kick.{fmt}"
        rep = _json(capsys, "export", "kick", "-o", str(out), "--json")  # format from the suffix
        assert rep == {"path": str(out), "poses": 80, "rms_deg": 0.0, "duration_error": 0.0, "warnings": []}
        back = formats.read_csv(out) if fmt == "csv" else formats.read_json(out)
        assert back.joint_names == ideal.joint_names
        np.testing.assert_array_equal(back.angles_rad, ideal.angles_rad)
    out = tmp_path / "teacher.json"
    _json(capsys, "export", "kick:hoap2", "--format", "json", "-o", str(out), "--json")
    assert formats.read_json(out).robot == "hoap2"


def test_a_motion_of_another_robot_exports_as_csv_json_or_npz_never_rcb(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    teacher = library.get("kick", "hoap2")
    out = tmp_path / "kick.npz"
    _json(capsys, "export", "kick:hoap2", "-o", str(out), "--json")
    back = formats.read_npz(out)
    assert (back.robot, back.joint_names) == ("hoap2", teacher.joint_names)
    np.testing.assert_array_equal(back.angles_rad, teacher.angles_rad)
    bare = tmp_path / "kick-no-suffix"  # no --format, no known suffix: JSON for a robot other than KHR-2HV
    _json(capsys, "export", "kick:hoap2", "-o", str(bare), "--json")
    assert formats.read_json(bare).robot == "hoap2"
    assert formats.motion_to_json(teacher) == bare.read_text()  # canonical numbers, robot and joints named
    for argv in (("-o", str(tmp_path / "k.RCB")), ("--format", "rcb", "-o", str(tmp_path / "k.json"))):
        code, out_text, err = _run(capsys, "export", "kick:hoap2", *argv)
        assert code == 2 and out_text == "" and len(err.strip().splitlines()) == 1
        assert "KHR-2HV only" in err and "a hoap2 motion exports as CSV, JSON or NPZ" in err
    assert not (tmp_path / "k.RCB").exists() and not (tmp_path / "k.json").exists()


def test_export_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(capsys, "export", "kick:hoap2", "-o", str(tmp_path / "t.RCB"))
    assert code == 2 and "convert it first" in err
    code, _, err = _run(capsys, "export", "kick", "-o", str(tmp_path / "t.txt"))
    assert code == 2 and "--format rcb|csv|json|npz" in err
    code, _, err = _run(capsys, "export", "kick:nao", "-o", str(tmp_path / "t.json"))
    assert code == 2 and "hoap2, khr2hv" in err
    code, _, err = _run(capsys, "export", "no_such", "-o", str(tmp_path / "t.json"))
    assert code == 2 and "arm_raise_rotate" in err


def test_convert_applies_the_matrix(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    w = np.array([[-0.9, 0.1, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, -0.9, -0.1], [0.0, 0.0, 0.0, 1.0]])
    m = ConversionMatrix("hoap2", "khr2hv", ARM_T, ARM_S, w, meta={"made_by": "test"})
    mpath = m.save(tmp_path / "m.json")
    teacher = library.get("arm_test_reach", "hoap2")
    want = m.apply(teacher)

    out = tmp_path / "student.json"
    rep = _json(capsys, "convert", "--matrix", str(mpath), "--input", "arm_test_reach", "-o", str(out),
                "--json")
    assert rep["poses"] == 80 and rep["rms_deg"] == 0.0 and rep["student_robot"] == "khr2hv"
    np.testing.assert_array_equal(formats.read_json(out).angles_rad, want.angles_rad)

    # a teacher motion file works as input too, and .RCB output replays the conversion
    tfile = tmp_path / "teacher.csv"
    _json(capsys, "export", "arm_test_reach:hoap2", "-o", str(tfile), "--json")
    rcb = tmp_path / "student.RCB"
    rep = _json(capsys, "convert", "--matrix", str(mpath), "--input", str(tfile), "-o", str(rcb), "--json")
    assert rep["path"] == str(rcb) and 2 <= rep["poses"] <= 30 and rep["rms_deg"] < 3.0
    assert _rms_against(rcb, want.with_(angles_rad=want.select(ARM_S), joint_names=ARM_S)) < 5.0

    code, _, err = _run(capsys, "convert", "--matrix", str(mpath), "--input", "arm_test_reach:khr2hv",
                        "-o", str(out))
    assert code == 2 and "converts hoap2 motions" in err
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something-else"}')
    code, _, err = _run(capsys, "convert", "--matrix", str(bad), "--input", "arm_test_reach", "-o", str(out))
    assert code == 2 and str(bad) in err and "imitate-conversion-matrix" in err


def test_retarget_cli_reproduces_the_library_ideal(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "wave.json"
    # the library's arm ideals are the kinematic retarget (the arms only: no balance to keep)
    rep = _json(capsys, "retarget", "arm_wave_cross", "-o", str(out), "--joints", *ARM_S, "--kinematic",
                "--json")
    assert rep["joints"] == list(ARM_S) and rep["frames"] == 80 and rep["worst_error_deg"] < 1.0
    np.testing.assert_allclose(formats.read_json(out).angles_rad,
                               library.get("arm_wave_cross", "khr2hv").angles_rad, atol=1e-9)
    code, _, err = _run(capsys, "retarget", "arm_wave_cross", "-o", str(out), "--joints", "Left_Elbow")
    assert code == 2 and "valid joints" in err


def test_motions_lists_the_library(capsys: pytest.CaptureFixture[str]) -> None:
    rows = _json(capsys, "motions", "--json")
    assert len([r for r in rows if r["role"] != "corpus"]) == 10  # the paper's five motions, for both robots
    # Kondo's 14 on-feet motions, for both robots
    assert len([r for r in rows if r["role"] == "corpus"]) == 28
    keys = {"name", "robot", "frames", "duration_s", "joints", "role", "provenance"}
    assert all(keys <= set(r) for r in rows)
    kick = {r["robot"]: r for r in rows if r["name"] == "kick"}
    assert len(kick["hoap2"]["joints"]) == 7 and len(kick["khr2hv"]["joints"]) == 8
    assert "2HV013RC_Kick_Right.RCB" in kick["khr2hv"]["provenance"]
    code, out, _ = _run(capsys, "motions")
    assert code == 0 and "knee_bend_twist" in out
