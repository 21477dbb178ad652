"""``imitate rcb info / copy / export`` on Kondo's files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli import main
from motions.rcb import read_rcb
from tests.conftest import KONDO_DIR

FILES = sorted(KONDO_DIR.glob("*.RCB"))


def test_info_json_of_the_walk(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["rcb", "info", str(KONDO_DIR / "2HV001RC_Walk_Forward.RCB"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["name"] == "Walk (forward)"
    assert d["playback"] == [15, 0, 3, 1, 4, 2, 16, 13, 14, 7]
    assert d["poses"] == 8  # SET[1] and Branch are commands
    assert d["duration_s"] == pytest.approx(2.18, abs=0.006)
    assert len(d["items"]) == 18 and d["items"][15] == {"index": 15, "name": "SET[1]", "type": "command",
                                                        "speed": 1}
    assert {"origin": 16, "final": 10, "main": 1} in d["links"]


def test_info_buttons_and_stretch_change_the_playback(capsys: pytest.CaptureFixture[str]) -> None:
    walk = str(KONDO_DIR / "2HV001RC_Walk_Forward.RCB")
    assert main(["rcb", "info", walk, "--json", "--buttons", "1", "--stretch", "1.2"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["playback"] == [15, 0, 3, 1, 4, 2, 16, 10, 8, 11, 9, 17]
    assert d["timing"]["stretch"] == 1.2


def test_info_text_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["rcb", "info", str(KONDO_DIR / "2HV011RC_Bow.RCB")]) == 0
    out = capsys.readouterr().out
    assert "0 → 3 → 2 → 7 → 4 → 5 → 6 → 1" in out and "2.788 s" in out


def test_copy_is_byte_identical_for_every_kondo_file(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert len(FILES) == 33
    for src in FILES:
        dst = tmp_path / src.name
        assert main(["rcb", "copy", str(src), str(dst)]) == 0
        assert dst.read_bytes() == src.read_bytes(), src.name
    assert main(["rcb", "copy", str(FILES[0]), str(tmp_path / FILES[0].name)]) == 2  # no silent overwrite
    assert "--force" in capsys.readouterr().err


def test_malformed_file_reports_file_and_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.RCB"
    bad.write_bytes((KONDO_DIR / "2HV011RC_Bow.RCB").read_bytes().replace(b"Items=8", b"Items=eight"))
    assert main(["rcb", "info", str(bad)]) == 2
    assert f"{bad}:5: Items must be an integer, got 'eight'" in capsys.readouterr().err


def test_export_cli_writes_a_file_and_reports(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "kick.RCB"
    assert main(["rcb", "export", str(KONDO_DIR / "2HV012RC_Kick_Left.RCB"), str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["rms_deg"] <= 2.0 and abs(d["duration_error"]) <= 0.05 and d["poses"] <= 30
    assert len(read_rcb(out).items) == d["poses"]


def test_info_of_the_scenario_lists_its_slots(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["rcb", "info", str(KONDO_DIR / "demo_all.RCB"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["type"] == "scenario"
    assert d["slots"] == [0, 1, 2, 3, 4, 5, 6, 7, 10, 11, 12, 13, 14, 15, 16, 17, 8, 18, 19, 22, 8, 21, 10]
    assert d["duration_s"] == pytest.approx(75.0, abs=0.5)
