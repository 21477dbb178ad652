"""Hand-made crafted files: the bounds of what the readers accept, and inputs that used to raise tracebacks
(``RecursionError``, ``OverflowError``, ``IndexError``) or were accepted as garbage.

Each case is a file a user (or an attacker) could hand to ``imitate``; each must give a one-line error that
names the file (and line), or, for the bounds' good side, read as before.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest

from cli import main
from engine import jobtoml
from motions import formats
from motions.channels import CHANNEL_JOINT, JOINT_CHANNEL, UNUSED_VALUE, deg_to_value
from motions.formats import MotionFormatError
from motions.hoap2_csv import Hoap2CsvError, read_hoap2_csv, write_hoap2_csv
from motions.io import find_motion, load_motion
from motions.limits import MAX_DURATION_S, MAX_FILE_BYTES
from motions.motion import Motion, MotionError
from motions.rcb import RcbFile, RcbFormatError, RcbHeader, RcbItem, load_trajectory, read_rcb, write_rcb
from motions.rcb.format import MAX_RCB_BYTES, chain_links

ROOT = Path(__file__).resolve().parent.parent
KONDO_KICK = ROOT / "motions" / "library" / "sources" / "2HV013RC_Kick_Right.RCB"


def one_line(err: BaseException, path: Path, line: int | None = None) -> str:
    text = str(err)
    assert "\n" not in text and str(path) in text, text
    if line is not None:
        assert f"{path}:{line}" in text or f"{path}, line {line}" in text, text
    return text


def _json(tmp_path: Path, **over: object) -> Path:
    doc = json.loads(formats.motion_to_json(find_motion("kick")))
    doc.update(over)
    p = tmp_path / "m.json"
    p.write_text(json.dumps(doc, indent=1))
    return p


# ---------------------------------------------------------------------------------------------- duration,
# rate
def test_hoap2_csv_period_of_a_million_ms_is_refused(tmp_path: Path) -> None:
    kick = find_motion("kick")
    p = write_hoap2_csv(kick.with_(rate_hz=1000.0, angles_rad=kick.angles_rad[:3]), tmp_path / "slow.csv")
    p.write_text(p.read_text().replace("1,2,", "1000000,2,"))
    with pytest.raises(Hoap2CsvError) as e:
        read_hoap2_csv(p)
    assert "sampling period must be 1 to 100000 ms" in one_line(e.value, p, 1)


@pytest.mark.parametrize("rate", [0.001, 1e-300, 1e300])
def test_json_rate_out_of_bounds_is_refused_on_its_line(tmp_path: Path, rate: float) -> None:
    p = _json(tmp_path, rate_hz=rate)
    line = next(n for n, t in enumerate(p.read_text().splitlines(), 1) if '"rate_hz"' in t)
    with pytest.raises(MotionFormatError) as e:
        formats.read_json(p)
    one_line(e.value, p, line)


def test_simulate_at_1e300_hz_is_a_one_line_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    p = _json(tmp_path, rate_hz=1e300)
    assert main(["simulate", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"imitate: error: {p}:") and err.count("\n") == 1 and "rate_hz" in err, err
    with pytest.raises(MotionError, match="rate_hz must be a sample rate"):  # nor can code build one
        Motion("khr2hv", ("Head",), 1e300, np.zeros((3, 1)))
    with pytest.raises(MotionError, match="resampled"):
        find_motion("kick").resample(1e300)


def _long_rcb(tmp_path: Path, seconds: float) -> Path:
    """An RCB file whose strict playback lasts about ``seconds``: Left_Shoulder swings +-80 deg at the
    slowest speed (255, 24.9 deg/s), 6.4 s per item."""
    per_item_s = 160.0 / 24.91 + 0.032
    n = int(seconds / per_item_s) + 1
    items = []
    for k in range(n):
        ch = [UNUSED_VALUE if j is None else deg_to_value(0.0) for j in CHANNEL_JOINT]
        ch[JOINT_CHANNEL["Left_Shoulder"]] = deg_to_value(80.0 if k % 2 else -80.0)
        items.append(RcbItem(name=f"p{k}", speed=255, channels=tuple(ch)))
    rcb = RcbFile(RcbHeader(name="long"), tuple(items), chain_links(n))
    p = tmp_path / f"long{int(seconds)}.RCB"
    write_rcb(rcb, p)
    return p


@pytest.mark.parametrize("seconds", [1000.0, 14000.0])
def test_rcb_files_playing_1000_to_14000_s_are_refused(tmp_path: Path, seconds: float) -> None:
    p = _long_rcb(tmp_path, seconds)
    with pytest.raises(RcbFormatError) as e:
        load_trajectory(p)
    assert f"longer than the {MAX_DURATION_S:g} s" in one_line(e.value, p)
    ok = _long_rcb(tmp_path, 60.0)  # a minute, like Kondo's demo (75 s), reads
    assert 55.0 < load_motion(ok).duration_s < 70.0


# ---------------------------------------------------------------------------------------------- crafted files
def test_json_nested_100000_deep_is_a_one_line_error(tmp_path: Path) -> None:
    for text in ("[" * 100_000 + "]" * 100_000, '{"meta": ' + '{"a": ' * 100_000 + "1" + "}" * 100_001):
        p = tmp_path / "deep.json"
        p.write_text(text)
        with pytest.raises(MotionFormatError) as e:
            load_motion(p)
        assert "nested too deeply" in one_line(e.value, p, 1)


def test_toml_nested_100000_deep_is_a_one_line_error(tmp_path: Path) -> None:
    p = tmp_path / "deep.toml"
    p.write_text('label = "x"\ntrain = ' + "[" * 100_000 + "]" * 100_000 + "\n")
    with pytest.raises(jobtoml.JobFileError) as e:
        jobtoml.load(p)
    assert "nested" in one_line(e.value, p, 2)


@pytest.mark.parametrize("key", ["rate_hz", "angle", "meta"])
def test_400_digit_integers_in_json_are_refused(tmp_path: Path, key: str) -> None:
    p = _json(tmp_path)
    text = p.read_text()
    big = "9" * 400
    if key == "rate_hz":
        text = text.replace('"rate_hz": 16.0', f'"rate_hz": {big}')
    elif key == "angle":
        text = text.replace('"angles_rad": [\n  [\n   ', f'"angles_rad": [\n  [\n   {big}, ', 1)
    else:
        text = text.replace('"meta": {', f'"meta": {{"seed": {big},', 1)
    assert big in text
    p.write_text(text)
    line = next(n for n, t in enumerate(text.splitlines(), 1) if big in t)
    with pytest.raises(MotionFormatError) as e:
        formats.read_json(p)
    assert "more than 20 digits" in one_line(e.value, p, line)


def test_400_digit_integers_and_infinities_in_a_job_file_are_refused(tmp_path: Path) -> None:
    for line2, expected in ((f"generations = {'9' * 400}", "beyond 64 bits"),
                            ("[sim]\ntimestep_s = inf", "got inf"),
                            ("[ga]\nmutation_rate = nan", "got nan")):
        p = tmp_path / "job.toml"
        p.write_text(f'label = "x"\n{line2}\n')
        with pytest.raises(jobtoml.JobFileError) as e:
            jobtoml.load(p)
        assert expected in one_line(e.value, p)


def test_hoap2_csv_pulse_of_1e30_is_refused_on_its_line(tmp_path: Path) -> None:
    kick = find_motion("kick")
    p = write_hoap2_csv(kick.with_(rate_hz=1000.0, angles_rad=kick.angles_rad[:3]), tmp_path / "big.csv")
    lines = p.read_text().splitlines()
    fields = lines[1].split(",")
    fields[5] = "1" + "0" * 30
    lines[1] = ",".join(fields)
    p.write_text("\r\n".join(lines) + "\r\n")
    with pytest.raises(Hoap2CsvError) as e:
        read_hoap2_csv(p)
    one_line(e.value, p, 2)


@pytest.mark.parametrize("token", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_numbers_anywhere_in_json_are_refused(tmp_path: Path, token: str) -> None:
    for place in ('"meta": {', '"angles_rad": [\n  [\n   '):
        p = _json(tmp_path)
        text = p.read_text().replace(place, place + ('"x": ' if place.startswith('"meta"') else "") + token
                                     + ",", 1)
        text = text.replace('{"x": ' + token + ",}", '{"x": ' + token + "}")
        p.write_text(text)
        with pytest.raises(MotionFormatError) as e:
            formats.read_json(p)
        one_line(e.value, p)


@pytest.mark.parametrize("token", ["nan", "inf", "-inf", "1_0", "１", "0x10"])
def test_our_csv_takes_finite_ascii_decimals_only(tmp_path: Path, token: str) -> None:
    text = formats.motion_to_csv(find_motion("kick")).splitlines()
    fields = text[10].split(",")
    fields[1] = token
    text[10] = ",".join(fields)
    p = tmp_path / "m.csv"
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(MotionFormatError) as e:
        formats.read_csv(p)
    one_line(e.value, p, 11)


@pytest.mark.parametrize(("old", "new"), [(b"Items=13", "Items=１３".encode("cp932")),
                                          (b"Prm=25,", "Prm=２５,".encode("cp932")),
                                          (b"Start=0", "Start=０".encode("cp932"))])
def test_rcb_refuses_non_ascii_digits(tmp_path: Path, old: bytes, new: bytes) -> None:
    data = KONDO_KICK.read_bytes()
    assert old in data
    p = tmp_path / "wide.RCB"
    p.write_bytes(data.replace(old, new, 1))
    line = data[: data.index(old)].count(b"\n") + 1
    with pytest.raises(RcbFormatError) as e:
        read_rcb(p)
    one_line(e.value, p, line)


def test_oversized_files_are_refused_before_they_are_read(tmp_path: Path) -> None:
    rcb = tmp_path / "huge.RCB"
    rcb.write_bytes(KONDO_KICK.read_bytes() + b"\r\n" * MAX_RCB_BYTES)
    with pytest.raises(RcbFormatError, match="larger than the 1 MiB"):
        read_rcb(rcb)
    big = tmp_path / "huge.json"
    with big.open("wb") as f:  # sparse: costs no disk
        f.truncate(MAX_FILE_BYTES + 1)
    with pytest.raises(MotionFormatError, match="larger than the 128 MiB"):
        load_motion(big)


# ---------------------------------------------------------------------------------------------- linear time
def test_the_json_reader_is_linear_in_the_frames(tmp_path: Path) -> None:
    """200 000 frames read in a few seconds (the old reader took over 120 s: it counted lines from the start
    of the text for every frame), and ten times the frames take about ten times as long, not a hundred."""
    def read_s(frames: int) -> float:
        m = Motion("khr2hv", ("Head",), 1000.0, np.linspace(0.0, 0.1, frames)[:, None])
        p = formats.write_json(m, tmp_path / f"{frames}.json")
        t0 = time.perf_counter()
        assert formats.read_json(p).frames == frames
        return time.perf_counter() - t0

    small = min(read_s(20_000) for _ in range(2))
    large = read_s(200_000)
    assert large < 60.0, f"200 000 frames took {large:.1f} s"
    assert large / small < 35.0, f"10x the frames took {large / small:.1f}x the time: not linear"
