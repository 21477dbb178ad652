"""Motion files: JSON / CSV / NPZ round trips and errors, format detection, the user library, ``imitate
import``."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

import robots
from cli import main
from motions import formats
from motions.formats import MotionFormatError
from motions.io import detect_format, find_motion, import_motion, load_motion, save_motion, user_library_dir
from motions.motion import Motion, MotionError
from tests.conftest import KONDO_DIR

BOW = KONDO_DIR / "2HV011RC_Bow.RCB"


def _motion() -> Motion:
    rng = np.random.default_rng(7)
    angles = rng.uniform(-0.5, 0.5, size=(12, 3))
    return Motion("khr2hv", ("Head", "Left_Leg3", "Right_Arm1"), 40.0, angles, name="probe", role="test",
                  provenance="a unit test", meta={"seed": 7, "note": "ウェーブ"})


def _same(a: Motion, b: Motion) -> None:
    assert (a.robot, a.joint_names, a.rate_hz, a.name, a.role, a.provenance, a.meta) == \
        (b.robot, b.joint_names, b.rate_hz, b.name, b.role, b.provenance, b.meta)
    assert np.array_equal(a.angles_rad, b.angles_rad)  # bit for bit


@pytest.mark.parametrize("suffix", [".json", ".csv", ".npz"])
def test_round_trips_are_exact(tmp_path: Path, suffix: str) -> None:
    m = _motion()
    p = save_motion(m, tmp_path / f"m{suffix}")
    _same(load_motion(p), m)
    assert detect_format(p) == suffix[1:]


def test_json_layout() -> None:
    text = formats.motion_to_json(_motion())
    obj = json.loads(text)
    assert obj["format"] == "imitate-motion" and obj["version"] == 1
    assert set(obj) == {"format", "version", "robot", "joint_names", "rate_hz", "angles_rad", "name", "role",
                        "provenance", "meta"}
    assert len(obj["angles_rad"]) == 12 and len(obj["angles_rad"][0]) == 3


def test_csv_header_states_robot_name_rate_and_units() -> None:
    lines = formats.motion_to_csv(_motion()).splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    assert comments[0] == "# imitate-motion CSV, version 1"
    assert "# robot: khr2hv" in comments and "# name: probe" in comments and "# rate_hz: 40.0" in comments
    assert any("radians" in c and "time_s" in c for c in comments)
    header = lines[len(comments)]
    assert header == "time_s,Head,Left_Leg3,Right_Arm1"
    assert lines[len(comments) + 2].startswith("0.025,")


# ------------------------------------------------------------------------------------------ errors
def _json_error(tmp_path: Path, text: str) -> MotionFormatError:
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(MotionFormatError) as e:
        load_motion(p)
    return e.value


def test_json_syntax_error_names_line_and_column(tmp_path: Path) -> None:
    text = formats.motion_to_json(_motion()).replace('"role": "test"', '"role" "test"')
    e = _json_error(tmp_path, text)
    line = next(i for i, ln in enumerate(text.splitlines(), 1) if '"role" "test"' in ln)
    assert str(e).startswith(f"{tmp_path / 'bad.json'}:{line}:") and e.column > 0


def test_json_short_frame_names_its_line(tmp_path: Path) -> None:
    lines = formats.motion_to_json(_motion()).splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith('  "angles_rad"')) + 4  # frame 3
    lines[k] = re.sub(r", [^,\]]+\]", "]", lines[k])  # drop the frame's last angle
    e = _json_error(tmp_path, "\n".join(lines))
    assert e.line == k + 1 and "frame 3 must have 3 angles" in str(e)


@pytest.mark.parametrize(("old", "new", "message"), [
    ('"robot": "khr2hv"', '"robot": "nao"', "robot must be one of hoap2, khr2hv"),
    ('"Left_Leg3"', '"Left_Knee"', "khr2hv has no joint(s) 'Left_Knee'; valid joints: Head"),
    ('"rate_hz": 40.0', '"rate_hz": 0', "rate_hz must be a number > 0"),
    ('"version": 1', '"version": 2', "version 2 is newer"),
    ('"format": "imitate-motion"', '"format": "other"', "format must be 'imitate-motion'"),
    ('"role": "test"', '"role": "boss"', "role must be one of"),
], ids=["robot", "joint", "rate", "version", "format", "role"])
def test_json_field_errors_name_the_field_line(tmp_path: Path, old: str, new: str, message: str) -> None:
    text = formats.motion_to_json(_motion())
    assert old in text
    bad = text.replace(old, new, 1)
    e = _json_error(tmp_path, bad)
    assert message in str(e)
    key = old.split(":")[0] if old.startswith('"') and ":" in old else '"joint_names"'
    assert e.line == next(i for i, ln in enumerate(bad.splitlines(), 1) if ln.lstrip().startswith(key))


def _csv_error(tmp_path: Path, text: str) -> MotionFormatError:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    with pytest.raises(MotionFormatError) as e:
        formats.read_csv(p)
    return e.value


def test_csv_uneven_time_column_is_an_error(tmp_path: Path) -> None:
    lines = formats.motion_to_csv(_motion()).splitlines()
    k = next(i for i, ln in enumerate(lines) if ln.startswith("0.1,"))
    lines[k] = "0.11," + lines[k].split(",", 1)[1]
    e = _csv_error(tmp_path, "\n".join(lines))
    assert e.line == k + 1 and e.column == 1 and "evenly spaced" in str(e)


def test_csv_bad_number_names_line_and_column(tmp_path: Path) -> None:
    lines = formats.motion_to_csv(_motion()).splitlines()
    k = len(lines) - 2
    fields = lines[k].split(",")
    fields[2] = "abc"
    lines[k] = ",".join(fields)
    e = _csv_error(tmp_path, "\n".join(lines))
    assert (e.line, e.column) == (k + 1, 3) and "Left_Leg3 (radians) must be a number" in str(e)


def test_csv_wrong_field_count_and_missing_header(tmp_path: Path) -> None:
    lines = formats.motion_to_csv(_motion()).splitlines()
    lines[-1] += ",0.0"
    e = _csv_error(tmp_path, "\n".join(lines))
    assert e.line == len(lines) and "expected 4 fields" in str(e)
    no_robot = "\n".join(ln for ln in formats.motion_to_csv(_motion()).splitlines() if not ln.startswith("# "
        "robot"))
    assert "missing header comment(s) # robot" in str(_csv_error(tmp_path, no_robot))


def test_npz_errors(tmp_path: Path) -> None:
    p = tmp_path / "x.npz"
    np.savez(p, angles_rad=np.zeros((3, 2)))
    with pytest.raises(MotionFormatError, match="missing array"):
        load_motion(p)
    p.write_bytes(b"not a zip")
    with pytest.raises(MotionFormatError, match="not an NPZ archive"):
        load_motion(p)


# ------------------------------------------------------------------------------------------ detection and io
def test_load_motion_dispatches_on_content(tmp_path: Path) -> None:
    from motions.hoap2_csv import write_hoap2_csv
    from motions.hoap2_gate_motions import squat

    rcb = load_motion(BOW)
    assert rcb.robot == "khr2hv" and rcb.duration_s == pytest.approx(2.79, abs=0.01)
    h = write_hoap2_csv(squat(1000.0, down_s=0.1, up_s=0.1), tmp_path / "squat.csv")
    assert detect_format(h) == "hoap2-csv"
    assert load_motion(h).robot == "hoap2"
    with pytest.raises(MotionError, match="holds a hoap2 motion, not khr2hv"):
        load_motion(h, robot="khr2hv")
    other = tmp_path / "other.csv"
    other.write_text("a,b,c\n1,2,3\n")
    with pytest.raises(MotionError, match="neither imitate's"):
        load_motion(other)
    (tmp_path / "x.txt").write_text("")
    with pytest.raises(MotionError, match=r"unknown motion file type '\.txt'"):
        load_motion(tmp_path / "x.txt")
    with pytest.raises(FileNotFoundError):
        load_motion(tmp_path / "missing.json")


def test_save_motion_writes_rcb_by_suffix(tmp_path: Path) -> None:
    m = load_motion(BOW)
    p = save_motion(m, tmp_path / "bow.rcb")
    assert load_motion(p).duration_s == pytest.approx(m.duration_s, rel=0.05)


# ------------------------------------------------------------------------------------------ user library
def test_user_library_dir_follows_the_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv("IMITATE_DATA", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert user_library_dir() == tmp_path / "xdg" / "imitate" / "motions"
    monkeypatch.delenv("XDG_DATA_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert user_library_dir() == tmp_path / "home" / ".local" / "share" / "imitate" / "motions"
    monkeypatch.setenv("IMITATE_DATA", str(tmp_path / "data"))
    assert user_library_dir() == tmp_path / "data" / "motions"


def test_import_stores_json_and_never_overwrites_silently(monkeypatch: pytest.MonkeyPatch,
                                                          tmp_path: Path) -> None:
    monkeypatch.setenv("IMITATE_DATA", str(tmp_path))
    dest, m = import_motion(BOW)
    assert dest == tmp_path / "motions" / "2HV011RC_Bow.json"
    _same(formats.read_json(dest), m)
    with pytest.raises(FileExistsError, match="--force"):
        import_motion(BOW)
    import_motion(BOW, force=True)
    _same(find_motion("2HV011RC_Bow"), m)
    assert find_motion(str(BOW)).name == "2HV011RC_Bow"
    with pytest.raises(MotionError, match=r"no motion 'nope'.*2HV011RC_Bow"):
        find_motion("nope")
    with pytest.raises(ValueError, match="not allowed"):
        import_motion(BOW, name="../escape")


def test_import_refuses_out_of_range_motions(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("IMITATE_DATA", str(tmp_path))
    spec = robots.load("khr2hv")
    a = np.zeros((5, 1))
    a[2, 0] = spec.upper_rad[spec.index("Head")] + 0.5
    p = save_motion(Motion("khr2hv", ("Head",), 10.0, a, name="wild"), tmp_path / "wild.json")
    with pytest.raises(MotionError, match="joint Head at frame 2"):
        import_motion(p)
    assert not (tmp_path / "motions" / "wild.json").exists()


def test_import_cli(monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
                    capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("IMITATE_DATA", str(tmp_path))
    assert main(["import", str(BOW), "--name", "my_bow", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["name"] == "my_bow" and out["robot"] == "khr2hv" and Path(out["path"]).is_file()
    assert main(["import", str(BOW), "--name", "my_bow"]) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["import", str(BOW), "--name", "my_bow", "--force"]) == 0
    assert main(["import", str(BOW), "--robot", "hoap2"]) == 2
    assert "not hoap2" in capsys.readouterr().err


# ------------------------------------------------------------------------------------------ the resolver
def test_one_resolver_for_names_and_paths(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """find_motion is what commands and jobs use: files (paired by name for jobs), user and built-in names."""
    from motions.io import MotionNotFoundError, job_motion

    monkeypatch.setenv("IMITATE_DATA", str(tmp_path / "data"))
    assert find_motion("kick").robot == "hoap2"  # a bare built-in name: the teacher version by default
    assert find_motion("kick", default_robot="khr2hv").robot == "khr2hv"  # imitate export's default
    assert find_motion("kick:khr2hv", robot="khr2hv").robot == "khr2hv"
    with pytest.raises(MotionNotFoundError, match=r"unknown robot 'nope'"):
        find_motion("kick:nope")
    with pytest.raises(KeyError):  # a job treats a miss as "no ideal imitation"
        find_motion("kick:hoap2", robot="khr2hv")
    # a user-library motion is a job entry too (the jobs' old resolver read the built-in library only)
    import_motion(BOW, name="my_bow")
    assert job_motion("my_bow", "khr2hv").name == "my_bow"
    with pytest.raises(KeyError, match="user motion 'my_bow' is a khr2hv motion, not hoap2"):
        job_motion("my_bow", "hoap2")
    # a file and its counterpart beside it (jobs pair them; a command refuses the other robot's file)
    t = save_motion(find_motion("kick"), tmp_path / "k.hoap2.json")
    save_motion(find_motion("kick:khr2hv"), tmp_path / "k.khr2hv.json")
    assert job_motion(str(t), "khr2hv").robot == "khr2hv"
    with pytest.raises(MotionError, match=r"holds a hoap2 motion, not khr2hv"):
        find_motion(t, robot="khr2hv")
