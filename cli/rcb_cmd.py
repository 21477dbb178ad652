"""``imitate rcb``: inspect, copy and export HeartToHeart ``.RCB`` files."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cli.common import print_json, rich_console
from cli.export_cmd import add_allow_inaccurate_arg, export_rcb_checked
from db.text import literal, printable

if TYPE_CHECKING:
    from motions.rcb import Conditions, RcbFile, Timing

ITEM_TYPES = {0: "pose", 1: "command", 2: "branch", 7: "scenario"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("rcb", help="inspect, copy or export HeartToHeart .RCB servo playback files (KHR-2HV)")
    rs = p.add_subparsers(dest="rcb_command", metavar="ACTION")

    info = rs.add_parser("info", help="header, items, playback order and duration of an .RCB file")
    info.add_argument("file", type=Path)
    info.add_argument("--json", action="store_true", help="machine-readable output")
    _timing_args(info)
    info.add_argument("--buttons", type=int, default=None,
                      help="evaluate the command items with this remote button code held "
                           "(default: every condition false, the default path)")
    info.set_defaults(func=run_info)

    copy = rs.add_parser("copy", help="parse an .RCB file and write it back (byte-identical for valid files)")
    copy.add_argument("src", type=Path, metavar="IN")
    copy.add_argument("dst", type=Path, metavar="OUT")
    copy.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    copy.set_defaults(func=run_copy)

    exp = rs.add_parser("export", help="write a KHR-2HV motion (file or library name) as an .RCB file")
    exp.add_argument("motion", help="a motion file (.rcb, .csv, .json, .npz) or a library motion name")
    exp.add_argument("out", type=Path, metavar="OUT")
    exp.add_argument("--name", help="motion name stored in the file (default: the motion's)")
    exp.add_argument("--max-poses", type=int, default=30, help="most pose items (1-30, default 30)")
    exp.add_argument("--force", action="store_true", help="overwrite OUT if it exists")
    exp.add_argument("--json", action="store_true", help="machine-readable report")
    add_allow_inaccurate_arg(exp)
    _timing_args(exp)
    exp.set_defaults(func=run_export)


def _timing_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--stretch", type=float, default=1.0,
                   help="timing model: factor on every move time (default 1.0, the strict model)")


def info_dict(rcb: RcbFile, timing: Timing, conditions: Conditions | None = None) -> dict[str, Any]:
    """What ``imitate rcb info --json`` prints."""
    from motions.rcb import ITEM_POSE, ITEM_SCENARIO, play, playback_order

    order = playback_order(rcb, conditions)
    pb = play(rcb, timing, conditions)
    h = rcb.header
    return {
        "file": rcb.source,
        "name": h.name,
        "type": "scenario" if rcb.is_scenario else "motion",
        "ctrl": h.ctrl,
        "start": h.start,
        "items": [{"index": i, "name": it.name, "type": ITEM_TYPES.get(it.type, str(it.type)),
                   "speed": it.speed} for i, it in enumerate(rcb.items)],
        "links": [{"origin": ln.origin, "final": ln.final, "main": ln.main} for ln in rcb.links],
        "playback": order,
        "poses": sum(1 for i in order if rcb.items[i].type == ITEM_POSE),
        "slots": [rcb.items[i].speed for i in order if rcb.items[i].type == ITEM_SCENARIO] if rcb.is_scenario
        else None,
        "duration_s": round(pb.duration_s, 6),
        "timing": {"stretch": timing.stretch, "hold_s": timing.hold_s},
        "conditions": None if conditions is None else {"buttons": conditions.buttons},
    }


def run_info(args: argparse.Namespace) -> int:
    from motions.rcb import Conditions, Timing, read_rcb

    rcb = read_rcb(args.file)
    cond = Conditions(buttons=args.buttons) if args.buttons is not None else None
    d = info_dict(rcb, Timing(stretch=args.stretch), cond)
    if args.json:
        print_json(d)
        return 0
    from rich.table import Table

    console = rich_console()
    ctrl = "none" if d["ctrl"] == 65535 else str(d["ctrl"])
    console.print(literal(args.file, style="bold") + literal(
        f": {d['type']} {d['name']!r}, {len(d['items'])} items, {len(d['links'])} links, start item "
        f"{d['start']}, remote button {ctrl}"), highlight=False)
    pos = {k: n for n, k in enumerate(d["playback"])}
    t = Table(title="items")
    for col in ("#", "name", "type", "speed", "played"):
        t.add_column(col, justify="right" if col in ("#", "speed", "played") else "left")
    for it in d["items"]:
        played = str(pos[it["index"]] + 1) if it["index"] in pos else "—"
        t.add_row(str(it["index"]), literal(it["name"]), it["type"], str(it["speed"]), played)
    console.print(t)
    path = " → ".join(map(str, d["playback"])) or "(nothing)"
    when = "default path, every condition false" if cond is None else f"buttons {args.buttons}"
    console.print(f"playback ({when}): {path}")
    if d["slots"] is not None:
        console.print(f"motion slots played: {', '.join(map(str, d['slots']))}")
    console.print(f"{d['poses']} pose items played; duration {d['duration_s']:.3f} s "
                  f"(strict timing x{args.stretch:g})")
    return 0


def run_copy(args: argparse.Namespace) -> int:
    if args.dst.exists() and not args.force:
        raise FileExistsError(f"{args.dst} exists; pass --force to overwrite it")
    from motions.rcb import format_rcb, read_rcb

    rcb = read_rcb(args.src)
    data = format_rcb(rcb)
    args.dst.write_bytes(data)
    same = data == args.src.read_bytes()
    print(printable(f"wrote {args.dst} ({len(data)} bytes, {'identical to' if same else 'differs from'} "
                    f"{args.src})"))
    return 0


def run_export(args: argparse.Namespace) -> int:
    from motions.io import find_motion
    from motions.rcb import Timing

    if args.out.exists() and not args.force:
        raise FileExistsError(f"{args.out} exists; pass --force to overwrite it")
    motion = find_motion(args.motion, robot="khr2hv")
    report = export_rcb_checked(motion, args.out, args.allow_inaccurate, name=args.name,
                                max_poses=args.max_poses,
                                timing=Timing(stretch=args.stretch))
    if args.json:
        print_json({
            "path": str(report.path), "name": report.name, "poses": report.poses, "rms_deg": report.rms_deg,
            "max_error_deg": report.max_error_deg, "duration_s": report.duration_s,
            "source_duration_s": report.source_duration_s, "duration_error": report.duration_error,
            "lead_in_s": report.lead_in_s, "speeds": list(report.speeds),
            "clipped": [{"joint": c.joint, "frames": c.frames, "max_excess_deg": c.max_excess_deg}
                        for c in report.clipped],
            "warnings": list(report.warnings),
        })
    else:
        print(printable(report.summary(), newlines=True))
    return 0
