"""``imitate import``: bring a motion file into the user's motion library."""

from __future__ import annotations

import argparse
from pathlib import Path

from cli.common import check_robot, print_json
from db.text import printable


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "import",
        help="import a motion file (.RCB, HOAP-2 CSV, imitate CSV/JSON/NPZ) into the user motion library",
        description="Read a motion file, check it against its robot and store it as imitate JSON in the user "
                    "library ($IMITATE_DATA_DIR/motions if set, else $XDG_DATA_HOME/imitate/motions, by "
                    "default ~/.local/share/imitate/motions). The built-in library is read-only.",
    )
    p.add_argument("file", type=Path, metavar="FILE")
    p.add_argument("--robot", metavar="NAME",
                   help="the robot the motion must be for (built in or added with 'imitate robots add')")
    p.add_argument("--name", help="library name (default: the motion's name or the file name)")
    p.add_argument("--force", action="store_true", help="replace a user motion of the same name")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from motions.io import import_motion

    if args.robot is not None:
        check_robot(args.robot)
    dest, motion = import_motion(args.file, robot=args.robot, name=args.name, force=args.force)
    if args.json:
        print_json({"name": motion.name, "robot": motion.robot, "path": str(dest), "frames": motion.frames,
                    "rate_hz": motion.rate_hz, "duration_s": motion.duration_s,
                    "joints": list(motion.joint_names)})
        return 0
    print(printable(f"imported {motion.name!r}: {motion.robot}, {len(motion.joint_names)} joints, "
                    f"{motion.frames} frames at {motion.rate_hz:g} Hz ({motion.duration_s:.2f} s) -> {dest}"))
    return 0
