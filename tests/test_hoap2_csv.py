"""Fujitsu's HOAP-2 CSV format: reading, sniffing, writing, and the errors of malformed files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import robots
from motions import Motion, MotionError
from motions.hoap2_csv import (
    CSV_JOINTS,
    PULSE_SIGN,
    Hoap2CsvError,
    driven_joints,
    is_hoap2_csv,
    read_hoap2_csv,
    write_hoap2_csv,
)

# The first row of Fujitsu's walk.csv (HOAP2.md §5): the robot's standing posture.
WALK_ROW_1 = ("1,2,-2,-3,4178,8357,-4598,-3,18807,-2091,-2090,5222,"
              "-2,-3,-4180,-8360,4595,0,-18811,2087,2087,-5228,3,60,R,R,R")

# Its converted angles as HOAP2.md §5 and §6 document them (degrees, rounded there to about 0.1°).
WALK_ROW_1_DEG = {
    "lleg_joint_3": -20.0, "rleg_joint_3": -20.0,
    "lleg_joint_4": 40.0, "rleg_joint_4": 40.0,
    "lleg_joint_5": -22.0, "rleg_joint_5": -22.0,
    "larm_joint_1": 90.0, "rarm_joint_1": 90.0,
    "larm_joint_2": 10.0, "rarm_joint_2": -10.0,
    "larm_joint_3": -10.0, "rarm_joint_3": 10.0,
    "larm_joint_4": -25.0, "rarm_joint_4": -25.0,
    "body_joint_1": 0.014,
    "lleg_joint_1": 0.0, "rleg_joint_1": 0.0, "lleg_joint_2": 0.0, "rleg_joint_2": 0.0,
    "lleg_joint_6": 0.0, "rleg_joint_6": 0.0,
}


def _write_lines(path: Path, lines: list[str]) -> Path:
    path.write_bytes(("\r\n".join(lines) + "\r\n").encode("ascii"))
    return path


def test_first_walk_row_converts_to_its_documented_angles(tmp_path: Path) -> None:
    m = read_hoap2_csv(_write_lines(tmp_path / "walk.csv", [WALK_ROW_1]))
    assert m.robot == "hoap2" and m.frames == 1 and m.rate_hz == 1000.0
    assert set(m.joint_names) == set(WALK_ROW_1_DEG) and len(m.joint_names) == 21
    got = dict(zip(m.joint_names, np.degrees(m.angles_rad[0]), strict=True))
    for joint, deg in WALK_ROW_1_DEG.items():
        assert got[joint] == pytest.approx(deg, abs=0.02), joint


def test_the_reader_is_the_home_keyframe(tmp_path: Path) -> None:
    """HOAP-2's home pose is the first walk row read by this reader; the other four joints are zero."""
    spec = robots.load("hoap2")
    m = read_hoap2_csv(_write_lines(tmp_path / "walk.csv", [WALK_ROW_1]))
    np.testing.assert_allclose(m.full(spec)[0], spec.home_rad, atol=1e-7)
    for j in ("larm_joint_5", "rarm_joint_5", "head_joint_1", "head_joint_2"):
        assert spec.home_rad[spec.index(j)] == 0.0


def test_columns_are_the_driven_joints_in_model_order() -> None:
    spec = robots.load("hoap2")
    joints = driven_joints()
    assert joints == tuple(j for j in spec.joint_names if j in CSV_JOINTS)
    assert sorted(CSV_JOINTS) == sorted(PULSE_SIGN) and len(CSV_JOINTS) == 21


def test_a_written_file_has_fujitsus_layout(tmp_path: Path) -> None:
    spec = robots.load("hoap2")
    t = np.linspace(0.0, 0.05, 51)  # 51 rows of 1 ms
    angles = np.tile(spec.home_rad, (len(t), 1))
    angles[:, spec.index("lleg_joint_4")] += np.radians(10.0) * t / t[-1]
    path = write_hoap2_csv(Motion.from_full(spec, angles, 1000.0, name="bend"), tmp_path / "bend.csv")
    raw = path.read_bytes()
    assert raw.endswith(b"\r\n") and raw.count(b"\r\n") == 51 and raw.count(b"\n") == 51
    rows = raw.decode("ascii").split("\r\n")[:-1]
    assert rows[0] == WALK_ROW_1  # home written back is exactly Fujitsu's row
    fields = rows[-1].split(",")
    assert len(fields) == 27 and fields[:2] == ["1", "2"] and fields[23:] == ["60", "R", "R", "R"]
    # lleg_joint_4 is column 15, sign -209: 50° -> -10450 pulses
    assert int(fields[2 + CSV_JOINTS.index("lleg_joint_4")]) == round(-50.0 * 209)
    assert is_hoap2_csv(path)


def test_round_trip_keeps_angles_to_half_a_pulse(tmp_path: Path) -> None:
    spec = robots.load("hoap2")
    rng = np.random.default_rng(7)
    joints = driven_joints()
    idx = spec.indices(joints)
    lo, hi = spec.lower_rad[idx], spec.upper_rad[idx]
    angles = lo + (hi - lo) * rng.uniform(0.05, 0.95, size=(200, len(joints)))
    m = Motion(robot="hoap2", joint_names=joints, rate_hz=1000.0, angles_rad=angles, name="random")
    back = read_hoap2_csv(write_hoap2_csv(m, tmp_path / "r.csv"))
    assert back.joint_names == joints and back.frames == 200
    assert np.abs(back.angles_rad - angles).max() <= math.radians(0.5 / 209) + 1e-12
    assert np.abs(back.angles_rad - angles).max() > 0  # really quantised to pulses


def test_reading_resamples_and_writing_upsamples(tmp_path: Path) -> None:
    spec = robots.load("hoap2")
    knee = spec.index("rleg_joint_4")
    angles = np.tile(spec.home_rad, (11, 1))  # 0.2 s at 50 Hz
    angles[:, knee] = np.radians(np.linspace(40.0, 60.0, 11))
    path = write_hoap2_csv(Motion.from_full(spec, angles, 50.0), tmp_path / "slow.csv")
    full_rate = read_hoap2_csv(path)
    assert full_rate.frames == 201 and full_rate.rate_hz == 1000.0
    col = full_rate.joint_names.index("rleg_joint_4")
    assert np.degrees(full_rate.angles_rad[100, col]) == pytest.approx(50.0, abs=0.01)
    at_50 = read_hoap2_csv(path, rate_hz=50.0)
    assert at_50.rate_hz == 50.0 and at_50.frames == 11
    np.testing.assert_allclose(at_50.angles_rad[:, col], angles[:, knee], atol=math.radians(0.5 / 209))


def test_sniff(tmp_path: Path) -> None:
    assert is_hoap2_csv(_write_lines(tmp_path / "a.csv", [WALK_ROW_1]))
    assert is_hoap2_csv(_write_lines(tmp_path / "b.csv", ["", WALK_ROW_1]))
    assert not is_hoap2_csv(_write_lines(tmp_path / "c.csv", ["time,knee", "0,1"]))
    assert not is_hoap2_csv(_write_lines(tmp_path / "d.csv", [WALK_ROW_1.replace(",R,R,R", ",0,0,0")]))
    (tmp_path / "e.bin").write_bytes(bytes(range(256)))
    assert not is_hoap2_csv(tmp_path / "e.bin")
    assert not is_hoap2_csv(tmp_path / "missing.csv")
    assert not is_hoap2_csv(tmp_path)
    (tmp_path / "empty.csv").write_bytes(b"")
    assert not is_hoap2_csv(tmp_path / "empty.csv")


def _bad(tmp_path: Path, line: str) -> str:
    path = _write_lines(tmp_path / "bad.csv", [WALK_ROW_1, WALK_ROW_1, line])
    with pytest.raises(Hoap2CsvError) as e:
        read_hoap2_csv(path)
    msg = str(e.value)
    assert str(path) in msg and "line 3" in msg
    return msg


def test_malformed_rows_name_the_file_the_line_and_what_was_expected(tmp_path: Path) -> None:
    fields = WALK_ROW_1.split(",")
    assert "expected 27 comma-separated fields" in _bad(tmp_path, ",".join(fields[:-1]))
    assert "got 28" in _bad(tmp_path, WALK_ROW_1 + ",R")
    pulse = fields.copy()
    pulse[2 + CSV_JOINTS.index("lleg_joint_4")] = "12.5"
    msg = _bad(tmp_path, ",".join(pulse))
    assert "lleg_joint_4 pulses" in msg and "integer" in msg and "'12.5'" in msg
    trailer = fields.copy()
    trailer[-1] = "X"
    assert "R,R,R" in _bad(tmp_path, ",".join(trailer))
    period = fields.copy()
    period[0] = "2"
    assert "sampling period" in _bad(tmp_path, ",".join(period))
    far = fields.copy()
    far[2 + CSV_JOINTS.index("lleg_joint_4")] = str(-150 * 209)  # knee 150°, its limit is 130°
    msg = _bad(tmp_path, ",".join(far))
    assert "lleg_joint_4" in msg and "outside its range" in msg


def test_out_of_range_rows_can_be_read_on_request(tmp_path: Path) -> None:
    fields = WALK_ROW_1.split(",")
    fields[2 + CSV_JOINTS.index("lleg_joint_4")] = str(-150 * 209)
    m = read_hoap2_csv(_write_lines(tmp_path / "far.csv", [",".join(fields)]), check_limits=False)
    assert np.degrees(m.angles_rad[0, m.joint_names.index("lleg_joint_4")]) == pytest.approx(150.0)


def test_files_that_are_not_motions(tmp_path: Path) -> None:
    with pytest.raises(Hoap2CsvError, match="no motion rows"):
        read_hoap2_csv(_write_lines(tmp_path / "blank.csv", ["", "  "]))
    (tmp_path / "latin.csv").write_bytes(WALK_ROW_1.encode() + b"\r\n\xe9\r\n")
    with pytest.raises(Hoap2CsvError, match=r"line 2: not ASCII"):
        read_hoap2_csv(tmp_path / "latin.csv")
    with pytest.raises(Hoap2CsvError, match="cannot read"):
        read_hoap2_csv(tmp_path / "missing.csv")


def test_writer_refuses_what_the_format_cannot_hold(tmp_path: Path) -> None:
    spec = robots.load("hoap2")
    angles = np.tile(spec.home_rad, (3, 1))
    angles[:, spec.index("head_joint_1")] = 0.3
    with pytest.raises(MotionError, match="head_joint_1"):
        write_hoap2_csv(Motion.from_full(spec, angles, 1000.0), tmp_path / "head.csv")
    khr = robots.load("khr2hv")
    with pytest.raises(MotionError, match="khr2hv"):
        write_hoap2_csv(Motion.from_full(khr, np.tile(khr.home_rad, (2, 1)), 50.0), tmp_path / "k.csv")
    assert not (tmp_path / "head.csv").exists() and not (tmp_path / "k.csv").exists()
