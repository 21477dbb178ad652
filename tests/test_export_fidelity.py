"""An .RCB export that misses its source is refused unless asked for, and its warnings reach ``--json``."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cli import main
from cli.export_cmd import MAX_DURATION_ERROR, MAX_REPLAY_RMS_DEG
from tests.conftest import KONDO_DIR

DEMO_ALL = KONDO_DIR / "demo_all.RCB"
"""Kondo's 75 s demo scenario: as one motion of at most 30 poses it replays 45 deg RMS off, 99 % short."""


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_an_export_within_the_bounds_reports_its_warnings_in_json(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """The library's kick plays 21 % short (it warns) but stays within the bounds: written, and --json
    carries the warning the text output prints."""
    out = tmp_path / "kick.RCB"
    code, stdout, err = _run(capsys, "export", "kick", "-o", str(out), "--json")
    assert code == 0, err
    rep = json.loads(stdout)
    assert out.exists() and rep["path"] == str(out)
    assert rep["rms_deg"] <= MAX_REPLAY_RMS_DEG and abs(rep["duration_error"]) <= MAX_DURATION_ERROR
    assert any("shorter than the source" in w for w in rep["warnings"]), rep
    assert not list(tmp_path.glob(".*partial*"))


def test_an_export_that_misses_its_source_is_refused_and_writes_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "demo.RCB"
    code, stdout, err = _run(capsys, "export", str(DEMO_ALL), "-o", str(out), "--json")
    assert code == 2 and stdout == ""
    assert err.count("\n") == 1 and err.startswith(f"imitate: error: {out}: not written: "), err
    assert "deg RMS from the source (at most 5 deg)" in err and "at most ±25 %" in err, err
    assert "--allow-inaccurate" in err
    assert list(tmp_path.iterdir()) == []  # nothing, not even the temporary file
    # an existing file stays as it was
    out.write_bytes(b"before")
    code, _, err = _run(capsys, "rcb", "export", str(DEMO_ALL), str(out), "--force")
    assert code == 2 and "not written" in err and out.read_bytes() == b"before"
    # asked for, it is written, with its warnings (demo_all's cartwheels also bring the feet together in
    # the collision model, so the export needs --allow-infeasible too: tests/test_check.py)
    code, stdout, err = _run(capsys, "export", str(DEMO_ALL), "-o", str(out), "--json", "--allow-inaccurate",
                             "--allow-infeasible")
    assert code == 0, err
    rep = json.loads(stdout)
    assert rep["rms_deg"] > MAX_REPLAY_RMS_DEG and rep["duration_error"] < -MAX_DURATION_ERROR
    assert any("shorter than the source" in w for w in rep["warnings"]), rep
    assert out.read_bytes().startswith(b"[GraphicalEdit]")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demo.RCB"]
