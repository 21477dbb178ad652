"""Crafted files and streams, generated here (seeded): RCB mutants of Kondo's kick with control characters in
a name or values outside RCB_FORMAT.md's ranges are refused with the file, the line and what is expected;
``rcb info`` on a FIFO answers at once; a closed stdout ends a command quietly.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from motions.rcb import RcbFormatError, parse_rcb, read_rcb
from tests.test_damaged_db import run_cli

ROOT = Path(__file__).resolve().parent.parent
KONDO_KICK = ROOT / "motions" / "library" / "sources" / "2HV013RC_Kick_Right.RCB"
CONTROL = ("\x00", "\x1b", "\x07")
"""NUL, ESC and BEL: what turned a terminal red when a name reached it raw."""


def _name_mutants(seed: int = 18) -> list[tuple[str, bytes, int]]:
    """10 kicks with NUL, ESC or BEL somewhere in the motion name or an item name: ``(label, bytes, line)``,
    the line of the ``Name=`` that holds it."""
    rng = np.random.default_rng(seed)
    lines = KONDO_KICK.read_bytes().split(b"\r\n")
    names = [i for i, ln in enumerate(lines) if ln.startswith(b"Name=")]
    out = []
    for k in range(10):
        at = int(names[0] if k < 4 else rng.choice(names[1:]))
        ch = CONTROL[k % 3]
        text = lines[at][5:].decode("cp932")
        pos = int(rng.integers(0, len(text) + 1))
        bad = text[:pos] + (ch + "[31m" if ch == "\x1b" else ch) + text[pos:]
        mutated = [*lines[:at], b"Name=" + bad.encode("cp932"), *lines[at + 1:]]
        out.append((f"{ord(ch):02x}@{at + 1}", b"\r\n".join(mutated), at + 1))
    return out


@pytest.mark.parametrize("label,data,line", _name_mutants(), ids=lambda v: v if isinstance(v, str) else "")
def test_a_control_character_in_a_name_is_refused_with_file_and_line(tmp_path: Path, label: str,
                                                                       data: bytes, line: int) -> None:
    path = tmp_path / "mutant.RCB"
    path.write_bytes(data)
    with pytest.raises(RcbFormatError, match="Name must be printable text, got the control character U\\+00"):
        read_rcb(path)
    try:
        read_rcb(path)
    except RcbFormatError as e:
        assert e.line == line and str(e).startswith(f"{path}:{line}: ")
        assert not any(c in str(e) for c in CONTROL)  # shown escaped (repr), never raw
    code, out, err = run_cli("rcb", "info", str(path))
    assert code == 2 and not any(c in out + err for c in CONTROL), (out, err)
    assert len(err.strip().splitlines()) == 1 and f"{path}:{line}:" in err


HEADER_MUTANTS: tuple[tuple[str, str, str], ...] = (
    ("Type=0", "Type=9", "Type (the file kind) must be one of 0, 7, got 9"),
    ("Ctrl=80", "Ctrl=70000", "Ctrl (a 16-bit mask of the remote's buttons) must be 0…65535, got 70000"),
    ("Ctrl=80", "Ctrl=-1", "Ctrl (a 16-bit mask of the remote's buttons) must be 0…65535, got -1"),
    ("Port=16777215", "Port=-1", "Port (a mask of the 24 servo ports) must be 0…16777215, got -1"),
    ("Port=16777215", "Port=16777216",
     "Port (a mask of the 24 servo ports) must be 0…16777215, got 16777216"),
)


@pytest.mark.parametrize("old,new,expected", HEADER_MUTANTS, ids=[m[1] for m in HEADER_MUTANTS])
def test_header_values_outside_their_range_are_refused_with_the_line(old: str, new: str,
                                                                      expected: str) -> None:
    data = KONDO_KICK.read_bytes()
    lines = data.split(b"\r\n")
    line = lines.index(old.encode()) + 1
    with pytest.raises(RcbFormatError) as e:
        parse_rcb(data.replace(old.encode() + b"\r\n", new.encode() + b"\r\n", 1), "kick.RCB")
    assert str(e.value) == f"kick.RCB:{line}: {expected}"


def _item_mutant(seed: int, change: str) -> tuple[bytes, int, str]:
    """Kondo's kick with one seeded item's ``Type`` or speed changed: ``(bytes, line, expected)``."""
    rng = np.random.default_rng(seed)
    lines = KONDO_KICK.read_bytes().split(b"\r\n")
    prms = [i for i, ln in enumerate(lines) if ln.startswith(b"Prm=")]
    at = int(rng.choice(prms))
    if change == "speed 0":
        lines[at] = b"Prm=0," + lines[at].split(b",", 1)[1]
        expected = "Prm speed (first value) must be 1…255 for an item of Type 0, got 0"
    elif change == "speed 256":
        lines[at] = b"Prm=256," + lines[at].split(b",", 1)[1]
        expected = "Prm speed (first value) must be 1…255 for an item of Type 0, got 256"
    else:
        at -= 1
        assert lines[at] == b"Type=0"
        lines[at] = b"Type=9"
        expected = "Type (pose 0, command 1, branch 2, scenario entry 7) must be one of 0, 1, 2, 7, got 9"
    return b"\r\n".join(lines), at + 1, expected


@pytest.mark.parametrize("seed", [1, 2])
@pytest.mark.parametrize("change", ["speed 0", "speed 256", "item type 9"])
def test_item_values_outside_their_range_are_refused_with_the_line(seed: int, change: str) -> None:
    data, line, expected = _item_mutant(seed, change)
    with pytest.raises(RcbFormatError) as e:
        parse_rcb(data, "kick.RCB")
    assert str(e.value) == f"kick.RCB:{line}: {expected}"


def test_every_kondo_file_still_reads_and_a_scenario_may_play_motion_slot_0() -> None:
    from tests.conftest import SHARED

    files = sorted((SHARED / "data" / "kondo-rcb").glob("*.RCB")) + sorted(KONDO_KICK.parent.glob("*.RCB"))
    assert len(files) >= 40
    slots = [it.speed for f in files for it in read_rcb(f).items if it.type == 7]
    assert 0 in slots  # demo_all's first entry plays slot 0 (Walk_Forward): not a speed


def test_rcb_info_on_a_fifo_answers_at_once_instead_of_waiting(tmp_path: Path) -> None:
    fifo = tmp_path / "kick.RCB"
    os.mkfifo(fifo)
    result: dict[str, tuple[int, str, str]] = {}
    th = threading.Thread(target=lambda: result.update(r=run_cli("rcb", "info", str(fifo))), daemon=True)
    t0 = time.monotonic()
    th.start()
    th.join(30)
    if th.is_alive():  # unblock the reader before failing, so the test run does not hang
        with open(fifo, "wb"):
            pass
        pytest.fail("rcb info blocked on a FIFO")
    code, _, err = result["r"]
    assert code == 2 and f"{fifo}: is not a regular file but a FIFO; expected a file" in err, err
    assert time.monotonic() - t0 < 30


def test_a_closed_stdout_ends_the_command_quietly() -> None:
    """``imitate motions --json | head -1``: the reader is gone before the command writes (the pipe's read end
    is closed first, so the write fails every time): no "Broken pipe", no traceback, status 141."""
    r, w = os.pipe()
    os.close(r)
    try:
        proc = subprocess.run([sys.executable, "-m", "cli", "motions", "--json"], stdout=w,
                              stderr=subprocess.PIPE, text=True, timeout=120, cwd=ROOT)
    finally:
        os.close(w)
    assert proc.stderr == "" and proc.returncode == 141, proc.stderr


@pytest.mark.parametrize("suffix", [".csv", ".json", ".npz", ".RCB"])
def test_loading_a_fifo_as_a_motion_is_refused_at_once(tmp_path: Path, suffix: str) -> None:
    from motions.io import load_motion
    from motions.motion import MotionError

    fifo = tmp_path / f"motion{suffix}"
    os.mkfifo(fifo)
    result: dict[str, BaseException] = {}

    def load() -> None:
        try:
            load_motion(fifo)
        except BaseException as e:  # reported below
            result["e"] = e

    th = threading.Thread(target=load, daemon=True)
    th.start()
    th.join(30)
    if th.is_alive():
        with open(fifo, "wb"):
            pass
        pytest.fail(f"loading a FIFO named {fifo.name} blocked")
    assert isinstance(result.get("e"), MotionError | ValueError), result
    assert str(fifo) in str(result["e"]) and "regular file" in str(result["e"]), result["e"]
