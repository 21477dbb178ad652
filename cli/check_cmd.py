"""``imitate check SOURCE``: what the robot would do with a motion (joint limits, servo speed,
self-collision, feet, balance, time to fall, robustness); see ``docs/feasibility.md``.

SOURCE is a motion file, a library motion (``NAME`` = its KHR-2HV version, ``NAME:ROBOT``), or a job id
with ``--motion NAME`` (the teacher motion converted by the job's best matrix). Exit code 0 when the motion
is feasible, 1 when a verdict fails (the problems are printed, and are in ``--json``), 2 on bad input.
Over ``--host`` it runs on the host like every command (files, library names and jobs are the host's).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from cli import CliError
from cli.common import add_db_arg, open_store, print_json
from db.text import printable

if TYPE_CHECKING:
    from engine.check import CheckReport
    from motions.motion import Motion


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("check", help="what a robot would do with a motion: limits, servo speed, "
                                     "self-collision, feet, balance, fall, robustness",
                       description="Check a motion on its robot: joint limits, servo speed, self-collision "
                                   "(artefact pairs of the collision model apart), feet (sliding, ground "
                                   "penetration, both off the floor), balance (support margin of the CoM "
                                   "and of the ZMP over time), time to fall, and the seeded perturbation "
                                   "set. Exit 1 if a verdict fails.")
    p.add_argument("source", metavar="SOURCE",
                   help="motion file, library motion (NAME or NAME:ROBOT), or a job id (with --motion)")
    p.add_argument("--motion", metavar="NAME",
                   help="with a job id: the teacher motion to convert with the job's best matrix")
    p.add_argument("--robot", metavar="NAME", help="the robot of a library NAME (default khr2hv)")
    add_db_arg(p)
    p.add_argument("--no-robustness", action="store_true",
                   help="skip the perturbation set (about 10x one simulation)")
    p.add_argument("--kinematic", action="store_true",
                   help="joint limits, servo speed and self-collision only (no simulation)")
    p.add_argument("--seed", type=int, default=0, help="seed of the perturbation set (default 0)")
    p.add_argument("--timestep", type=float, metavar="S",
                   help="physics step in seconds (default: the scene's)")
    p.add_argument("--series", action="store_true", help="with --json: the support margins over time too")
    p.add_argument("--json", action="store_true", help="print the report as JSON")
    p.set_defaults(func=run)


def resolve(args: argparse.Namespace) -> Motion:
    """The motion SOURCE names (a job's converted motion with a job id)."""
    from motions.io import find_motion

    if args.source.isdigit() and not Path(args.source).exists():
        from cli.queue_cmd import _read_job
        from db import StoreError
        from engine.results import NoMatrixError, job_matrix

        job = int(args.source)
        with open_store(args, readonly=True) as store:
            spec = _read_job(store, job)["spec"]
            if not args.motion:
                names = list(dict.fromkeys([*spec["test"], *spec["train"]]))
                raise CliError(f"checking job {job} needs --motion NAME, the teacher motion to convert "
                               f"(the job's motions: {', '.join(names)})")
            try:
                matrix, _, _ = job_matrix(store, job)
            except (StoreError, NoMatrixError) as e:
                raise CliError(str(e)) from None
        teacher = find_motion(args.motion, default_robot=matrix.teacher)
        if teacher.robot != matrix.teacher:
            raise CliError(f"--motion {args.motion}: job {job} converts {matrix.teacher} motions, this is a "
                           f"{teacher.robot} motion")
        return matrix.apply(teacher).with_(name=f"{teacher.name or Path(args.motion).stem} job {job}")
    if args.motion:
        raise CliError("--motion is for a job id SOURCE")
    return find_motion(args.source, robot=args.robot, default_robot="khr2hv")


def verdict_lines(report: CheckReport) -> list[str]:
    """The verdict in a few lines: feasible or the problems, then the headline numbers."""
    lines = [f"{'feasible' if not report.problems() else 'NOT feasible'}: {report.robot} {report.motion}"]
    lines += [f"  problem: {p}" for p in report.problems()]
    return lines


def verdict(motion: Motion) -> tuple[list[str], dict[str, object]]:
    """The check verdict of a motion just made (``convert``, ``retarget``): its lines and
    ``{"feasible", "problems"}`` for JSON (the check without the perturbation set)."""
    from engine.check import check_motion

    report = check_motion(motion, robust=False)
    return verdict_lines(report), {"feasible": not report.problems(), "problems": report.problems()}


def describe(report: CheckReport) -> list[str]:
    """The human report, one measure a line."""
    out = [f"{report.motion} on {report.robot}: {report.frames} frames at {report.rate_hz:g} Hz"]
    lim = report.limits
    out.append(f"  joint limits: {lim.frames_outside} frames outside"
               + "".join(f"; {j} {n} frames, up to {x * 57.29577951308232:.1f} deg"
                         for j, (n, x) in lim.joints.items()))
    j, v = report.speed.peak
    out.append(f"  servo speed: peak {j} {v:.2f} rad/s (limit {report.speed.limit_rad_s:g}), "
               f"{report.speed.steps_over} frame steps over")
    c = report.collision
    out.append(f"  self-collision (> 2 mm): {len(c.pairs)} pairs in {c.frames} frames"
               + "".join(f"; {p.bodies[0]}-{p.bodies[1]} {p.frames} frames up to "
                         f"{1000 * p.max_depth_m:.1f} mm" for p in c.pairs))
    if c.artefacts:
        out.append("    artefact pairs (" + (c.artefact_source or "stored") + "): "
                   + "; ".join(f"{p.bodies[0]}-{p.bodies[1]} {p.frames} frames up to "
                               f"{1000 * p.max_depth_m:.1f} mm" for p in c.artefacts))
    if report.fall is not None:
        f = report.fall
        what = f"fell at {f.time_to_fall_s:.3f} s" if f.fell else "stood throughout"
        out.append(f"  fall: {what} (episode {f.duration_s:.2f} s)")
    if report.feet is not None:
        ft = report.feet
        out.append("  feet: slide " + ", ".join(f"{k} {v:.1f} mm" for k, v in ft.slide_mm.items())
                   + f"; ground penetration {ft.penetration_mm:.1f} mm; both off {ft.airborne_s:.2f} s")
    if report.balance is not None:
        (cm, ct), (zm, zt) = report.balance.min_com, report.balance.min_zmp
        out.append("  balance: min CoM margin "
                   + ("n/a" if cm is None else f"{1000 * cm:.1f} mm at {ct:.2f} s")
                   + ", min ZMP margin " + ("n/a" if zm is None else f"{1000 * zm:.1f} mm at {zt:.2f} s")
                   + f"; CoM outside the feet {report.balance.com_outside_s:.2f} s (longest "
                     f"{report.balance.longest_outside_s:.2f} s)")
    if report.robustness is not None:
        r = report.robustness
        out.append(f"  robustness (seed {r.seed}): stands under {r.stands} of {len(r.names)} perturbations"
                   + ("" if not r.falls else "; falls under " + ", ".join(
                       f"{n} ({t:.2f} s)" for n, t in r.falls.items())))
    return out + verdict_lines(report)


def run(args: argparse.Namespace) -> int:
    from engine.check import check_motion
    from engine.sim import SimConfig

    motion = resolve(args)
    report = check_motion(motion, SimConfig(timestep_s=args.timestep), simulate=not args.kinematic,
                          robust=not (args.no_robustness or args.kinematic), seed=args.seed)
    if args.json:
        print_json(report.to_json(series=args.series))
    else:
        for line in describe(report):
            print(printable(line))
    return 1 if report.problems() else 0
