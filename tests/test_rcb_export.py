"""Exporting KHR-2HV trajectories as .RCB files: structure of the written file and replay fidelity."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robots
from motions.channels import CENTER_VALUE, JOINT_CHANNEL, UNUSED_CHANNELS, UNUSED_VALUE
from motions.motion import Motion, MotionError
from motions.rcb import Timing, load_trajectory, parse_rcb, playback_order, read_rcb
from motions.rcb.export import FORBIDDEN_WORDS, MAX_POSES, export_rcb, safe_name
from tests.conftest import KONDO_DIR

KONDO = KONDO_DIR
REAL = ["2HV001RC_Walk_Forward", "2HV011RC_Bow", "2HV012RC_Kick_Left", "2HV018RC_PushUps",
        "2HV019RC_Punch_Right", "2HV016RC_Wheel_Left"]


def _smooth(duration_s: float = 5.0, rate_hz: float = 100.0, name: str = "smooth wave") -> Motion:
    """A smooth 5 s whole-body motion: arms raise and lower, knees bend twice, the head turns."""
    spec = robots.load("khr2hv")
    t = np.arange(0.0, duration_s + 1e-9, 1.0 / rate_hz)
    a = np.zeros((len(t), spec.dof))
    bump = 0.5 - 0.5 * np.cos(2 * np.pi * t / duration_s)
    twice = 0.5 - 0.5 * np.cos(4 * np.pi * t / duration_s)
    a[:, spec.index("Right_Shoulder")] = -np.radians(90) * bump
    a[:, spec.index("Left_Shoulder")] = np.radians(60) * twice
    a[:, spec.index("Left_Leg3")] = -np.radians(40) * twice
    a[:, spec.index("Right_leg3")] = np.radians(40) * twice
    a[:, spec.index("Head")] = np.radians(30) * np.sin(2 * np.pi * t / (duration_s / 2))
    return Motion.from_full(spec, a, rate_hz, name=name)


@pytest.mark.parametrize("stem", REAL)
def test_real_kondo_motions_re_export_within_2_deg_and_5_percent(tmp_path: Path, stem: str) -> None:
    source = load_trajectory(KONDO / f"{stem}.RCB", rate_hz=100.0)
    report = export_rcb(source, tmp_path / "out.RCB")
    assert report.rms_deg <= 2.0, report.summary()
    assert abs(report.duration_error) <= 0.05, report.summary()
    assert 1 <= report.poses <= MAX_POSES
    assert report.clipped == ()


def test_smooth_5s_motion_exports_within_2_deg_and_5_percent(tmp_path: Path) -> None:
    report = export_rcb(_smooth(), tmp_path / "smooth.RCB")
    assert report.rms_deg <= 2.0, report.summary()
    assert abs(report.duration_error) <= 0.05, report.summary()
    assert report.poses <= MAX_POSES
    assert report.warnings == ()


def test_the_report_is_measured_on_the_file_read_back(tmp_path: Path) -> None:
    """Replaying the written file with load_trajectory gives the report's numbers independently."""
    source = _smooth(rate_hz=50.0)
    report = export_rcb(source, tmp_path / "s.RCB")
    replay = load_trajectory(tmp_path / "s.RCB", rate_hz=50.0)
    n = min(replay.frames, source.frames)
    err = np.degrees(replay.select(source.joint_names)[:n] - source.angles_rad[:n])
    assert float(np.sqrt(np.mean(err**2))) == pytest.approx(report.rms_deg, abs=0.05)
    assert replay.duration_s == pytest.approx(report.duration_s, abs=0.021)
    assert report.lead_in_s == 0.0


def test_written_file_has_kondo_structure(tmp_path: Path) -> None:
    path = tmp_path / "w.RCB"
    report = export_rcb(_smooth(name="ウェーブ wave"), path)
    data = path.read_bytes()
    text = data.decode("cp932")
    assert "\n" not in text.replace("\r\n", "") and "\r" not in text.replace("\r\n", "")
    assert data.endswith(b"\r\n\r\n") and not data.endswith(b"\r\n\r\n\r\n")
    sections = text.split("\r\n\r\n")[:-1]
    assert [s.split("\r\n")[0] for s in sections] == (
        ["[GraphicalEdit]"]
        + [f"[Item{i}]" for i in range(report.poses)]
        + [f"[Link{i}]" for i in range(report.poses - 1)]
    )
    assert [ln.split("=")[0] for ln in sections[0].split("\r\n")[1:]] == \
        ["Type", "Width", "Height", "Items", "Links", "Start", "Name", "Port", "Ctrl"]
    assert [ln.split("=")[0] for ln in sections[1].split("\r\n")[1:]] == \
        ["Name", "Width", "Height", "Left", "Top", "Color", "Type", "Prm"]
    assert [ln.split("=")[0] for ln in sections[-1].split("\r\n")[1:]] == ["Main", "Origin", "Final", "Point"]
    rcb = parse_rcb(data)
    assert rcb.header.name == "ウェーブ wave" and rcb.header.port == 16777215 and rcb.header.ctrl == 65535
    assert playback_order(rcb) == list(range(report.poses))
    for it in rcb.items:
        assert it.type == 0 and 1 <= it.speed <= 255 and len(it.prm) == 25
        assert all(it.channels[c] == UNUSED_VALUE for c in UNUSED_CHANNELS)
        assert all(0 <= v < UNUSED_VALUE for c, v in enumerate(it.channels) if c not in UNUSED_CHANNELS)


def test_forbidden_words_are_kept_out_of_names(tmp_path: Path) -> None:
    export_rcb(_smooth(name="Start Type Items Links Ctrl kick"), tmp_path / "f.RCB")
    text = (tmp_path / "f.RCB").read_bytes().decode("cp932")
    name_lines = [ln for ln in text.split("\r\n") if ln.startswith("Name=")]
    for ln in name_lines:
        for w in FORBIDDEN_WORDS:
            assert w.lower() not in ln.lower()
    assert name_lines[0] == "Name=kick"
    assert safe_name("StaStartrt") == "motion"  # removing a word must not leave another
    assert safe_name("x" * 40) == "x" * 32


def test_angles_outside_the_servo_range_are_clipped_and_reported(tmp_path: Path) -> None:
    spec = robots.load("khr2hv")
    m = _smooth()
    a = np.array(m.angles_rad)
    head = m.joint_names.index("Head")
    a[:, head] = np.radians(100.0) * np.sin(2 * np.pi * m.times_s / 5.0)  # beyond the ±68° head range
    report = export_rcb(m.with_(angles_rad=a), tmp_path / "c.RCB")
    assert [c.joint for c in report.clipped] == ["Head"]
    assert report.clipped[0].max_excess_deg == pytest.approx(
        100.0 - np.degrees(spec.upper_rad[spec.index("Head")]), abs=0.1
    )
    assert any("Head" in w and "clipped" in w for w in report.warnings)
    values = [it.channels[0] for it in read_rcb(tmp_path / "c.RCB").items]
    limit = np.degrees(spec.upper_rad[spec.index("Head")])
    assert max(values) <= CENTER_VALUE + limit * 256 / 90 + 0.5  # clipped, not wrapped
    assert min(values) >= CENTER_VALUE - limit * 256 / 90 - 0.5


def test_a_motion_away_from_home_gets_a_lead_in(tmp_path: Path) -> None:
    t = np.arange(0, 3.0 + 1e-9, 0.01)
    a = np.zeros((len(t), 1))
    a[:, 0] = -np.radians(20 + 30 * (0.5 - 0.5 * np.cos(2 * np.pi * t / 1.5)))
    m = Motion("khr2hv", ("Left_Leg3",), 100.0, a, name="knee")
    report = export_rcb(m, tmp_path / "k.RCB")
    assert report.lead_in_s > 0.05
    assert report.rms_deg <= 2.0 and abs(report.duration_error) <= 0.05, report.summary()
    first = read_rcb(tmp_path / "k.RCB").items[0]
    assert JOINT_CHANNEL["Left_Leg3"] == 12
    assert first.channels[12] == round(CENTER_VALUE - 20 * 256 / 90)  # ch12 = Left_Leg3 at -20°


def test_max_poses_is_respected_and_timing_is_a_setting(tmp_path: Path) -> None:
    few = export_rcb(_smooth(), tmp_path / "few.RCB", max_poses=6)
    assert few.poses <= 6
    slow = export_rcb(_smooth(), tmp_path / "slow.RCB", timing=Timing(stretch=1.3))
    assert abs(slow.duration_error) <= 0.05 and slow.rms_deg <= 2.0, slow.summary()
    with pytest.raises(ValueError, match="max_poses"):
        export_rcb(_smooth(), tmp_path / "x.RCB", max_poses=31)


def test_a_motion_too_slow_for_rcb_speeds_is_reported(tmp_path: Path) -> None:
    t = np.arange(0, 5.0 + 1e-9, 0.01)
    a = np.radians(10) * (0.5 - 0.5 * np.cos(2 * np.pi * t / 5.0))[:, None]
    report = export_rcb(Motion("khr2hv", ("Left_Shoulder",), 100.0, a), tmp_path / "s.RCB")
    assert report.duration_error < -0.05
    assert any("slower than the slowest RCB speed" in w for w in report.warnings)


def test_only_khr2hv_motions_export(tmp_path: Path) -> None:
    m = Motion("hoap2", ("body_joint_1",), 100.0, np.zeros((5, 1)))
    with pytest.raises(MotionError, match="KHR-2HV"):
        export_rcb(m, tmp_path / "h.RCB")
