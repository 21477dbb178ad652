"""``imitate motions``: list the built-in motion library (and check it in simulation); ``imitate retarget``.

``imitate motions --check`` prints the checks of :mod:`engine.library_checks` (whether the paper's experiments
mean anything on these models).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cli.common import fmt, print_json, rich_console
from db.text import literal, printable
from engine.contract import robot_names

if TYPE_CHECKING:
    from rich.console import Console


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("motions",
                       help="list the built-in motion library (teacher motions and ideal imitations)",
                       description="List the built-in motions: name, robots, frames, duration, joints used "
                                   "on each robot, role and provenance. --check plays them in MuJoCo and "
                                   "measures what the experiments depend on (a few seconds).")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--check", action="store_true",
                   help="simulate the library's motions and report the per-experiment checks")
    p.set_defaults(func=run_motions)

    r = sub.add_parser("retarget",
                       help="retarget a teacher motion onto the student, balanced on the student's feet",
                       description="Solve, frame by frame, the student joint angles whose upper arms, "
                                   "forearms, thighs, shanks and feet point where the teacher's do (torso "
                                   "frame, relative to each robot's home pose unless --absolute), then "
                                   "correct them so the stance feet stay put and flat and the centre of mass "
                                   "stays over the feet, without leg-leg or arm-trunk contact and within the "
                                   "servo speed (--kinematic: the direction match only). The output format "
                                   "follows OUT's suffix (.json, .csv, .npz, .RCB).")
    r.add_argument("teacher", metavar="TEACHER_FILE", help="teacher motion: a file or a library motion name")
    r.add_argument("-o", "--output", type=Path, required=True, metavar="STUDENT_FILE", help="file to write")
    r.add_argument("--joints", nargs="+", metavar="JOINT",
                   help="student joints to solve (default: every arm and leg joint); the rest stay at home")
    r.add_argument("--segments", nargs="+", metavar="SEGMENT",
                   help="limb segments to match (default: those the joints turn)")
    names = robot_names()
    r.add_argument("--student", default="khr2hv", choices=names, metavar="ROBOT",
                   help=f"student robot (default khr2hv): any robot in 'imitate robots' (here "
                        f"{', '.join(names)})")
    r.add_argument("--absolute", action="store_true", help="match raw directions, not directions from home")
    r.add_argument("--kinematic", action="store_true",
                   help="match limb directions only (no balance correction: stance feet may slide and the "
                        "centre of mass may leave the feet)")
    froude = r.add_mutually_exclusive_group()
    froude.add_argument("--froude", dest="froude", action="store_true", default=None,
                        help="scale time by sqrt(student leg length / teacher leg length) (default: only "
                             "when the student's legs are longer)")
    froude.add_argument("--no-froude", dest="froude", action="store_false",
                        help="keep the teacher's timing")
    r.add_argument("--contacts", choices=("reference", "source"), default="reference",
                   help="which feet are on the floor: from the retargeted reference's foot heights "
                        "(default) or from the teacher motion on its own robot")
    r.add_argument("--json", action="store_true", help="machine-readable report")
    r.set_defaults(func=run_retarget)


# ---------------------------------------------------------------------------------------------- listing
def rows() -> list[dict[str, Any]]:
    """One object per library motion file (a motion for one robot) with the keys ``imitate motions --json``
    prints: name, robot, frames, duration_s, rate_hz, joints (the joints the experiments use on that robot;
    for a corpus motion, the joints that move in it), teacher_joints, student_joints, role, experiments,
    provenance, description, file, source_rcb (Kondo's file a corpus motion comes from, else null)."""
    from motions import library

    out = []
    for e in library.entries():
        for robot in e["robots"]:
            out.append({
                "name": e["name"],
                "robot": robot,
                "frames": e["frames"],
                "duration_s": e["duration_s"],
                "rate_hz": e["rate_hz"],
                "joints": e["teacher_joints"] if robot == "hoap2" else e["student_joints"],
                "teacher_joints": e["teacher_joints"],
                "student_joints": e["student_joints"],
                "role": e["role"],
                "experiments": e["experiments"],
                "provenance": e["provenance"][robot],
                "description": e["description"],
                "file": str(library.path(e["name"], robot)),
                "source_rcb": e.get("source_rcb"),
            })
    return out


def run_motions(args: argparse.Namespace) -> int:
    from rich.table import Table

    from motions import library

    if args.check:
        from engine.library_checks import library_checks

        report = library_checks()
        if args.json:
            print_json(report)
        else:
            print_checks(report, rich_console())
        return 0
    data = rows()
    if args.json:
        print_json(data)
        return 0
    console = rich_console()
    t = Table(title=literal(f"motion library ({library.LIBRARY_DIR})"))
    for col in ("name", "robot", "frames", "duration", "joints", "role", "experiments"):
        t.add_column(col)
    for r in data:
        t.add_row(literal(r["name"]), literal(r["robot"]), str(r["frames"]), f"{r['duration_s']:.2f} s",
                  str(len(r["joints"])),
                  literal(r["role"]), literal(", ".join(r["experiments"])))
    console.print(t)
    for r in data:
        what = "moves" if r["role"] == "corpus" else "uses"
        console.print(literal(r["name"],
                              style="bold") + literal(f" ({r['robot']}) {what}: {', '.join(r['joints'])}"),
                      highlight=False)
        console.print(literal(f"  {r['provenance']}"), highlight=False)
    return 0


def print_checks(report: dict[str, Any], console: Console) -> None:
    from rich.table import Table

    t = Table(title="library motions in MuJoCo (teacher motions on hoap2, ideal imitations on khr2hv)")
    for col in ("motion", "robot", "result", "min head (m)"):
        t.add_column(col)
    for r in report["stand"]:
        res = "stands" if not r["fell"] else f"falls at {r['time_to_fall_s']:.2f} s"
        t.add_row(r["motion"], r["robot"], res, f"{r['min_head_height_m']:.3f}")
    console.print(t)
    t = Table(title="least-squares concordance (%) per experiment (the similarity optimum)")
    for col in ("experiment", "training motions", "on each training motion", "on the test motion",
                "naive copy (test)"):
        t.add_column(col)
    for name, e in report["experiments"].items():
        for row in e["least_squares"]:
            t.add_row(name, " + ".join(row["train"]),
                      " / ".join(fmt(c, ".2f") for c in row["train_concordance"]),
                      f"{', '.join(e['test'])}: {fmt(row['test_concordance'], '.2f')}",
                      fmt(e["naive_copy_test_concordance"], ".2f"))
    console.print(t)
    u = report["unstable_kick"]
    t = Table(title="unstable experiment: the teacher kick converted onto khr2hv")
    for col in ("conversion", "kick", "concordance knee_bend_twist", "concordance kick"):
        t.add_column(col)

    def add(label: str, r: dict[str, Any]) -> None:
        res = "stands" if not r["kick_fell"] else f"falls at {r['kick_time_to_fall_s']:.2f} s"
        t.add_row(label, res, f"{r['train_concordance']:.2f}", f"{r['kick_concordance']:.2f}")

    add("naive joint-for-joint copy", u["naive_copy"])
    add("least squares (trained on knee_bend_twist)", u["least_squares"])
    add("least squares, stance rolls decoupled", u["shift_held"])
    nb = u["neighbourhood"]
    if nb["best_standing"] is not None:
        add("best standing of the neighbourhood", nb["best_standing"])
    console.print(t)
    console.print(f"neighbourhood of the least-squares matrix (gaussian steps, sigma {nb['sigma']} per "
                  f"weight): {nb['standing']} of {nb['samples']} stand")


# ---------------------------------------------------------------------------------------------- retarget
def run_retarget(args: argparse.Namespace) -> int:
    from motions.io import find_motion, save_motion

    teacher = find_motion(args.teacher)
    balance = None
    if args.kinematic:
        from motions.retarget import retarget

        motion, rep = retarget(teacher, args.student, joints=args.joints, segments=args.segments,
                               absolute=args.absolute)
    else:
        from motions.balance_retarget import balanced_retarget

        motion, balance = balanced_retarget(teacher, args.student, joints=args.joints,
                                            segments=args.segments, absolute=args.absolute,
                                            froude=args.froude, contacts=args.contacts)
        rep = balance.kinematic
    save_motion(motion, args.output)
    info: dict[str, Any] = {
        "path": str(args.output), "robot": motion.robot, "frames": motion.frames, "rate_hz": motion.rate_hz,
        "joints": list(motion.joint_names), "provenance": motion.provenance,
        "worst_error_deg": round(float(rep.worst_error_deg.max()), 3),
        "mean_error_deg": round(float(rep.mean_error_deg.mean()), 3),
        "balanced": balance is not None,
    }
    if balance is not None:
        info.update({"time_scale": round(balance.time_scale, 6),
                     "correction_rms_deg": balance.correction_rms_deg,
                     "correction_overall_rms_deg": round(balance.overall_rms_deg, 4),
                     "servo_compensation_rms_deg": balance.compensation_rms_deg,
                     "servo_compensation_overall_rms_deg": round(balance.compensation_overall_rms_deg, 4),
                     "contacts": args.contacts,
                     "com_moved_frames": balance.com_moved_frames,
                     "single_support_frames": balance.single_support_frames})
    from cli.check_cmd import verdict

    lines, info["check"] = verdict(motion)
    if args.json:
        print_json(info)
        return 0
    print(f"wrote {args.output}: {motion.robot}, {len(motion.joint_names)} joints, {motion.frames} frames; "
          f"segment direction error mean {info['mean_error_deg']:.2f} deg, worst "
          f"{info['worst_error_deg']:.2f} deg")
    if balance is not None:
        scale = (f"time scaled x{balance.time_scale:.3f} (Froude)" if balance.time_scale != 1.0
                 else "timing kept")
        print(f"balance correction: {balance.overall_rms_deg:.2f} deg RMS over joints (servo compensation "
              f"{balance.compensation_overall_rms_deg:.2f} deg RMS on top), CoM moved in "
              f"{balance.com_moved_frames} frames, {balance.single_support_frames} frames on one foot, "
              f"{scale}")
        big = sorted(balance.correction_rms_deg.items(), key=lambda kv: -kv[1])[:6]
        print("  largest per joint (deg RMS): " + ", ".join(f"{printable(j)} {v:.2f}" for j, v in big))
    print(printable(motion.provenance, newlines=True))
    for line in lines:
        print(printable(line))
    return 0
