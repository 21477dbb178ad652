"""``imitate simulate FILE``: play a motion file on its robot in MuJoCo and report whether it falls."""

from __future__ import annotations

import argparse
import json
from typing import TYPE_CHECKING

from db.text import printable
from engine.contract import FALL_FRACTION

if TYPE_CHECKING:
    from engine.sim import FallResult


def describe(result: FallResult) -> str:
    """One line saying what happened: stood, fell (and when), or went down and got back up."""
    if not result.fell:
        return "stood throughout"
    when = f"at {result.time_to_fall_s:.3f} s"
    if result.ends_standing:
        return f"went below the fall threshold {when} and ended standing"
    return f"fell {when} and ended down"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate",
                       help="play a motion (.RCB, HOAP-2 .csv, imitate CSV/JSON/NPZ, or NAME:ROBOT) in "
                            "MuJoCo and report the fall",
                       description="Play a motion file on its robot in MuJoCo (1 s standing at home, the "
                                   "motion, 1 s holding the last pose) and report whether and when the head "
                                   "dropped below the fall threshold.")
    p.add_argument("file", metavar="FILE",
                   help="motion file: Kondo .RCB (khr2hv), Fujitsu HOAP-2 .csv (hoap2), imitate's CSV, JSON "
                        "or NPZ (any robot), or a library motion NAME:ROBOT (e.g. kick:khr2hv)")
    p.add_argument("--robot", metavar="NAME",
                   help="robot to play it on, built in or added with 'imitate robots add' (default: the "
                        "file's robot; must match it)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--timestep", type=float, metavar="S",
                   help="physics step in seconds (default: the scene's)")
    p.add_argument("--fall-fraction", type=float, default=FALL_FRACTION, metavar="F",
                   help="fallen when the head is below F x standing head height (default %(default)s)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cli.common import check_robot
    from engine.sim import SimConfig, Simulator
    from motions.io import find_motion

    if args.robot is not None:
        check_robot(args.robot)
    motion = find_motion(args.file, robot=args.robot)  # a file (.RCB, CSV, JSON, NPZ) or a library name
    robot = motion.robot
    config = SimConfig(timestep_s=args.timestep, fall_fraction=args.fall_fraction)
    with Simulator(robot, config) as sim:
        result = sim.run_motion(motion)
        dt = sim.dt_s
    if args.json:
        print(json.dumps(result.to_json()))
        return 0
    print(printable(f"{args.file}: {motion.name or '(unnamed)'} on {robot}, {motion.frames} frames at "
                    f"{motion.rate_hz:g} Hz ({motion.duration_s:.2f} s), dt {dt * 1000:g} ms"))
    print(f"  {describe(result)}")
    print(f"  head height: standing {result.standing_head_height_m:.3f} m, threshold "
          f"{result.threshold_m:.3f} m, min {result.min_head_height_m:.3f} m, final "
          f"{result.final_head_height_m:.3f} m (after {result.duration_s:.2f} s)")
    return 0
