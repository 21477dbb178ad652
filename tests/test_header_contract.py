"""One header contract for the three motion formats (motions/formats/header.py): the same bad header field
gives the same message from the JSON, the CSV and the NPZ reader (placed on its line where the format has
lines), and the one rule is what every reader calls."""

from __future__ import annotations

import ast
import io
import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from motions import formats
from motions.motion import Motion

ROOT = Path(__file__).resolve().parent.parent
JOINTS = ("larm_joint_1", "larm_joint_2")


def _motion() -> Motion:
    angles = np.array([[0.1, -0.2], [0.15, -0.25], [0.2, -0.3]])
    return Motion(robot="hoap2", joint_names=JOINTS, rate_hz=16.0, angles_rad=angles, name="m", role="train",
                  provenance="test", meta={"k": 1})


def _json(path: Path, change: dict[str, Any]) -> Path:
    doc = json.loads(formats.motion_to_json(_motion()))
    doc.update(change)
    path = path.with_suffix(".json")
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def _csv(path: Path, change: dict[str, Any]) -> Path:
    text = formats.motion_to_csv(_motion())
    for key, value in change.items():
        if key == "version":
            text = text.replace(f"CSV, version {formats.VERSION}", f"CSV, version {value}")
        elif key == "joint_names":
            text = text.replace(f"time_s,{','.join(JOINTS)}", "time_s," + ",".join(value))
        else:
            spelled = json.dumps(value) if key == "meta" else str(value)
            text = re.sub(rf"^# {key}: .*$", f"# {key}: {spelled}", text, flags=re.M)
    path = path.with_suffix(".csv")
    path.write_text(text, encoding="utf-8")
    return path


def _npz(path: Path, change: dict[str, Any]) -> Path:
    m = _motion()
    header = {"format": formats.FORMAT, "version": formats.VERSION, "robot": m.robot, "rate_hz": m.rate_hz,
              "name": m.name, "role": m.role, "provenance": m.provenance, "meta": m.meta}
    names = list(m.joint_names)
    for key, value in change.items():
        if key == "joint_names":
            names = list(value)
        else:
            header[key] = value
    buf = io.BytesIO()
    np.savez(buf, angles_rad=m.angles_rad, joint_names=np.array(names, dtype=np.str_),
             header=np.array(json.dumps(header), dtype=np.str_))
    path = path.with_suffix(".npz")
    path.write_bytes(buf.getvalue())
    return path


WRITERS: dict[str, tuple[Callable[[Path, dict[str, Any]], Path], Callable[[Path], Motion]]] = {
    "json": (_json, formats.read_json), "csv": (_csv, formats.read_csv), "npz": (_npz, formats.read_npz)}

CASES: tuple[tuple[dict[str, Any], str], ...] = (
    ({"version": 0}, "version must be an integer >= 1, got 0"),
    ({"version": 2}, "version 2 is newer than this imitate reads (1); upgrade imitate"),
    ({"robot": "nao"}, "robot must be one of "),
    ({"joint_names": ["larm_joint_1", "larm_joint_1"]}, "joint_names lists 'larm_joint_1' more than once"),
    ({"joint_names": ["larm_joint_1", "wing"]}, "hoap2 has no joint(s) 'wing'; valid joints: "),
    ({"rate_hz": 0}, "rate_hz must be a number > 0 (samples per second), got 0"),
    ({"rate_hz": 1e-9}, "rate_hz must be a sample rate in [0.01, 1e+06] Hz"),
    ({"role": "boss"}, "role must be one of "),
    ({"meta": [1, 2]}, "meta must be a JSON object, got [1, 2]"),
)


@pytest.mark.parametrize("change,expected", CASES, ids=[next(iter(c)) + "=" + str(next(iter(c.values())))
                                                        for c, _ in CASES])
def test_a_bad_header_field_gets_the_same_message_from_every_reader(tmp_path: Path, change: dict[str, Any],
                                                                    expected: str) -> None:
    said = {}
    for fmt, (write, read) in WRITERS.items():
        path = write(tmp_path / "m", change)
        with pytest.raises(formats.MotionFormatError) as e:
            read(path)
        assert e.value.source == str(path) and expected in e.value.message, (fmt, str(e.value))
        said[fmt] = e.value.message
        if fmt != "npz":  # the text formats place it on the field's line
            assert e.value.line >= 1, (fmt, str(e.value))
    assert len(set(said.values())) == 1, said


@pytest.mark.parametrize("fmt", list(WRITERS))
def test_a_sound_header_reads_back_the_same_motion(tmp_path: Path, fmt: str) -> None:
    write, read = WRITERS[fmt]
    m = read(write(tmp_path / "m", {}))
    want = _motion()
    assert (m.robot, m.joint_names, m.rate_hz, m.name, m.role, m.provenance, m.meta) == (
        want.robot, want.joint_names, want.rate_hz, want.name, want.role, want.provenance, want.meta)
    assert np.array_equal(m.angles_rad, want.angles_rad)


def test_json_and_npz_refuse_an_unknown_header_key(tmp_path: Path) -> None:
    for write, read in (WRITERS["json"], WRITERS["npz"]):
        with pytest.raises(formats.MotionFormatError,
                           match="unknown key 'rate'; valid keys: format, version"):
            read(write(tmp_path / "m", {"rate": 16.0}))


def test_every_reader_calls_the_one_header_check() -> None:
    for name in ("json_file", "csv_file", "npz_file"):
        tree = ast.parse((ROOT / "motions" / "formats" / f"{name}.py").read_text(encoding="utf-8"))
        called = {n.func.id for n in ast.walk(tree)
                  if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
        assert {"check_header", "check_version"} <= called, (name, sorted(called))
