"""The RCB reader, writer and player on Kondo's real files (``../shared/data/kondo-rcb``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motions.channels import KHR2HV_JOINTS, UNUSED_CHANNELS, deg_to_value, value_to_deg
from motions.rcb import (
    Conditions,
    RcbFile,
    RcbFormatError,
    RcbHeader,
    RcbItem,
    RcbLink,
    Timing,
    format_rcb,
    load_trajectory,
    parse_rcb,
    play,
    playback_order,
    read_rcb,
    speed_rate_deg_s,
    write_rcb,
)
from tests.conftest import KONDO_DIR

KONDO = KONDO_DIR
FILES = sorted(KONDO.glob("*.RCB"))
BOW = KONDO / "2HV011RC_Bow.RCB"
WALK = KONDO / "2HV001RC_Walk_Forward.RCB"
KICK = KONDO / "2HV012RC_Kick_Left.RCB"


def test_the_kondo_set_is_there() -> None:
    assert len(FILES) == 33, f"expected Kondo's 33 .RCB files in {KONDO}"


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.stem)
def test_every_kondo_file_parses_and_writes_back_byte_identical(path: Path) -> None:
    data = path.read_bytes()
    rcb = parse_rcb(data, str(path))
    assert format_rcb(rcb) == data
    assert len(rcb.items) == data.count(b"[Item")
    assert len(rcb.links) == data.count(b"[Link")
    assert all(len(it.prm) == 25 for it in rcb.items)


def test_parsed_values_of_bow() -> None:
    rcb = read_rcb(BOW)
    h = rcb.header
    assert (h.name, h.type, h.width, h.height, h.start, h.port, h.ctrl) == ("Bow", 0, 200, 400, 0, 16777215,
                                                                            16)
    it = rcb.items[1]
    assert (it.name, it.width, it.height, it.left, it.top, it.color, it.type, it.speed) == \
        ("HomePos", 50, 30, 50, 321, 16776960, 0, 20)
    assert it.channels[4] == 32768 and it.channels[0] == 16384
    assert rcb.links[0] == RcbLink(origin=rcb.links[0].origin, final=rcb.links[0].final, main=0, point=())


def test_japanese_names_decode_from_cp932() -> None:
    rcb = read_rcb(KONDO / "2HV012_Kick_Left.RCB")
    assert rcb.header.name == "キック（左）"
    assert rcb.items[1].name == "キック（左）_01"


def test_negative_colour_and_bend_points_parse() -> None:
    walk = read_rcb(WALK)
    assert any(ln.point == (275, 265, 275, 65, 355, 65) and ln.main == 1 for ln in walk.links)
    colours = {it.color for f in FILES for it in read_rcb(f).items}
    assert -2147483633 in colours


# ------------------------------------------------------------------------------------------ playback
def test_playback_orders_follow_the_default_links() -> None:
    assert playback_order(read_rcb(WALK)) == [15, 0, 3, 1, 4, 2, 16, 13, 14, 7]
    assert playback_order(read_rcb(BOW)) == [0, 3, 2, 7, 4, 5, 6, 1]
    assert playback_order(read_rcb(KICK)) == [0, 8, 9, 10, 11, 1, 3, 2]


def test_held_button_takes_the_walk_loop_and_stops_before_it_repeats() -> None:
    order = playback_order(read_rcb(WALK), Conditions(buttons=1))
    assert order == [15, 0, 3, 1, 4, 2, 16, 10, 8, 11, 9, 17]
    # another button is a false condition: the default path
    assert playback_order(read_rcb(WALK), Conditions(buttons=2)) == playback_order(read_rcb(WALK))


@pytest.mark.parametrize(("path", "expected_s"), [(WALK, 2.18), (BOW, 2.79), (KICK, 2.46)],
                         ids=["walk", "bow", "kick"])
def test_predicted_durations_under_the_strict_timing(path: Path, expected_s: float) -> None:
    assert play(read_rcb(path)).duration_s == pytest.approx(expected_s, abs=0.006)
    m = load_trajectory(path, rate_hz=100.0)
    assert m.duration_s == pytest.approx(expected_s, abs=0.006)
    assert m.robot == "khr2hv" and set(m.joint_names) == set(KHR2HV_JOINTS)


def test_speed_table_points() -> None:
    assert speed_rate_deg_s(1) == pytest.approx(275.14)
    assert speed_rate_deg_s(2) == pytest.approx(270.6, abs=0.05)
    assert speed_rate_deg_s(60) == pytest.approx(97.0, abs=0.05)
    assert speed_rate_deg_s(255) == pytest.approx(24.91)
    assert speed_rate_deg_s(0) == speed_rate_deg_s(1)


def test_trajectory_values_follow_the_channel_map_and_scaling() -> None:
    rcb = read_rcb(WALK)
    m = load_trajectory(rcb, rate_hz=200.0)
    # item 3 "Raise left foot" (4th played): ch12 = 16094 → Left_Leg3 −102°, ch18 = 16554 → Right_leg3 +59.8°
    pb = play(rcb)
    step = pb.steps[2]
    assert step.item == 3
    k = round((step.start_s + step.move_s) * 200.0)
    col_l, col_r = m.joint_names.index("Left_Leg3"), m.joint_names.index("Right_leg3")
    assert np.degrees(m.angles_rad[k, col_l]) == pytest.approx(value_to_deg(16094), abs=1.0)
    assert np.degrees(m.angles_rad[k, col_r]) == pytest.approx(59.77, abs=1.0)
    assert np.allclose(m.angles_rad[0], 0.0)  # HomePos at t = 0
    # the last frame is the final HomePos item
    assert np.allclose(m.angles_rad[-1], 0.0)


def test_moves_are_linear_synchronised_and_timed_by_the_largest_change() -> None:
    rcb = read_rcb(BOW)
    pb = play(rcb)
    first = pb.steps[0]
    delta = np.max(np.abs(first.targets_deg))
    assert first.move_s == pytest.approx(delta / speed_rate_deg_s(first.speed))
    m = load_trajectory(rcb, rate_hz=1000.0)
    half = round(first.move_s / 2 * 1000.0)
    order = [KHR2HV_JOINTS.index(j) for j in m.joint_names]
    assert np.degrees(m.angles_rad[half]) == pytest.approx(
        first.targets_deg[order] * half / 1000.0 / first.move_s, abs=0.05
    )


def test_timing_stretch_scales_the_moves_only() -> None:
    rcb = read_rcb(KICK)
    strict, slow = play(rcb), play(rcb, Timing(stretch=1.5))
    holds = 0.032 * len(strict.steps)
    assert slow.duration_s - holds == pytest.approx(1.5 * (strict.duration_s - holds))


def test_values_at_or_above_32768_keep_the_previous_target() -> None:
    home = [16384] * 24
    moved = list(home)
    moved[0] = 16384 + 256  # Head +90°
    keep = [32768] * 24
    free = [32770] * 24
    items = [RcbItem("a", 30, tuple(moved)), RcbItem("b", 30, tuple(keep)), RcbItem("c", 30, tuple(free))]
    rcb = RcbFile(RcbHeader(name="t"), tuple(items), tuple(RcbLink(k, k + 1) for k in range(2)))
    pb = play(rcb)
    head = KHR2HV_JOINTS.index("Head")
    assert [s.targets_deg[head] for s in pb.steps] == [90.0, 90.0, 90.0]
    assert pb.steps[1].move_s == 0.0 and pb.steps[1].end_s - pb.steps[1].start_s == pytest.approx(0.032)


def test_unused_channels_are_ignored() -> None:
    ch = [16384] * 24
    for c in UNUSED_CHANNELS:
        ch[c] = 0  # would be -5760° if it were mapped
    pb = play(RcbFile(RcbHeader(name="u"), (RcbItem("x", 10, tuple(ch)),)))
    assert np.all(pb.steps[0].targets_deg == 0.0) and pb.steps[0].move_s == 0.0


def test_scenario_plays_the_slots_from_the_folder() -> None:
    pb = play(read_rcb(KONDO / "demo_all.RCB"))
    slots = [s.slot for s in pb.steps if s.slot is not None]
    seen = list(dict.fromkeys(slots))
    assert seen[:5] == [0, 1, 2, 3, 4]
    assert pb.duration_s == pytest.approx(75.0, abs=0.5)


def test_value_scaling_round_trips() -> None:
    for v in (16384, 16094, 16912, 15856, 0, 32767):
        assert deg_to_value(value_to_deg(v)) == v
    with pytest.raises(ValueError, match="outside the range"):
        deg_to_value(6000.0)


# ------------------------------------------------------------------------------------------ writer
def test_a_value_built_from_scratch_writes_kondo_structure_and_reads_back() -> None:
    ch = [16384] * 24
    for c in UNUSED_CHANNELS:
        ch[c] = 32768
    rcb = RcbFile(RcbHeader(name="お辞儀 test"),
                  (RcbItem("HomePos", 20, tuple(ch), color=16776960), RcbItem("p", 30, tuple(ch))),
                  (RcbLink(0, 1),))
    data = write_rcb(rcb)
    text = data.decode("cp932")
    assert text.startswith("[GraphicalEdit]\r\nType=0\r\nWidth=1276\r\nHeight=960\r\nItems=2\r\nLinks=1\r\n"
                           "Start=0\r\nName=お辞儀 test\r\nPort=16777215\r\nCtrl=65535\r\n\r\n[Item0]\r\n")
    assert text.endswith("[Link0]\r\nMain=0\r\nOrigin=0\r\nFinal=1\r\nPoint=\r\n\r\n")
    back = parse_rcb(data)
    assert back == rcb.__class__(rcb.header, rcb.items, rcb.links, source="<bytes>")
    assert format_rcb(back) == data


def test_writer_refuses_names_cp932_cannot_encode() -> None:
    rcb = RcbFile(RcbHeader(name="snow ☃\u2603\U0001f600"), ())
    with pytest.raises(ValueError, match="CP932"):
        format_rcb(rcb)


def test_non_canonical_numbers_and_lf_round_trip() -> None:
    data = BOW.read_bytes().replace(b"Width=200", b"Width=+0200").replace(b"\r\n", b"\n")
    rcb = parse_rcb(data)
    assert rcb.header.width == 200
    assert format_rcb(rcb) == data


# ------------------------------------------------------------------------------------------ malformed files
def _broken(tmp_path: Path, old: bytes, new: bytes, src: Path = BOW) -> Path:
    data = src.read_bytes()
    assert old in data
    p = tmp_path / "x.RCB"
    p.write_bytes(data.replace(old, new, 1))
    return p


def _line_of(path: Path, needle: bytes) -> int:
    data = path.read_bytes()
    return data[: data.index(needle)].count(b"\n") + 1


@pytest.mark.parametrize(("old", "new", "needle", "message"), [
    (b",32768\r\n\r\n[Item1]", b"\r\n\r\n[Item1]", b"Prm=30", "Prm must have 25 integers"),
    (b"Prm=30,", b"Prm=3x,", b"Prm=3x", "comma-separated integers"),
    (b"Width=120", b"Width=wide", b"Width=wide", "Width must be an integer"),
    (b"Items=8", b"Items=9", b"Items=9", "Items=9 but the file has 8"),
    (b"Links=7", b"Links=6", b"Links=6", "Links=6 but the file has 7"),
    (b"Start=0", b"Start=12", b"Start=12", "Start must be an item index"),
    (b"[Item2]", b"[Item5]", b"[Item5]", "expected [Item2]"),
    (b"Top=49", b"Depth=49", b"Depth=49", "unknown key 'Depth'"),
    (b"Top=49\r\n", b"", b"[Item0]", "lacks the key Top"),
    (b"Height=30\r\n", b"Height=30\r\nHeight=30\r\n", b"Height=30\r\nLeft", "appears twice"),
    (b"Origin=0", b"Origin=99", b"Origin=99", "Origin must be an item index"),
    (b"Bow 01", b"Bow\r01", b"Bow\r01", "mixed line endings"),
    (b"Name=Bow 01", b"Name=\x82", b"Name=\x82", "not valid CP932"),
    (b"[GraphicalEdit]", b"[Graphical]", b"[Graphical]", "expected [GraphicalEdit]"),
    (b"Type=0\r\nPrm=30", b"Type=0\r\nno equals\r\nPrm=30", b"no equals", "expected Key=Value"),
    (b"Point=", b"Point=1,2,3", b"Point=1,2,3", "x,y pairs"),
], ids=["prm-count", "prm-int", "int", "items", "links", "start", "section-order", "unknown-key",
        "missing-key", "duplicate-key", "link-end", "line-endings", "encoding", "first-section",
        "no-equals", "point-pairs"])
def test_malformed_files_name_the_file_and_line(tmp_path: Path, old: bytes, new: bytes, needle: bytes,
                                                message: str) -> None:
    p = _broken(tmp_path, old, new)
    with pytest.raises(RcbFormatError) as e:
        read_rcb(p)
    assert str(e.value).startswith(f"{p}:{_line_of(p, needle)}: ")
    assert message in str(e.value)
    assert e.value.line == _line_of(p, needle)


def test_command_items_take_32_ms_and_move_nothing() -> None:
    moved = [16384 + 256] * 24  # +90° on every channel, but in a command item
    items = (RcbItem("SET", 1, tuple([40966] * 24), type=1), RcbItem("odd", 1, tuple(moved), type=2))
    pb = play(RcbFile(RcbHeader(name="c"), items, (RcbLink(0, 1),)))
    assert [s.move_s for s in pb.steps] == [0.0, 0.0]
    assert pb.duration_s == pytest.approx(0.064)
    assert all(np.all(s.targets_deg == 0.0) for s in pb.steps)
