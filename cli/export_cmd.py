"""``imitate export``: write a motion as an .RCB, CSV, JSON or NPZ file; ``imitate convert``: apply a
conversion matrix to a teacher motion and write the student motion.

RCB (the Kondo servo playback file) is the KHR-2HV's format only; a motion of any other robot (a job whose
student is HOAP-2 or an added robot) is written as imitate's CSV, JSON or NPZ (``motions.formats``: the
robot, the joint names and the units in the file, canonical numbers). The format is ``--format``, else OUT's
suffix, else JSON for a robot other than the KHR-2HV.

An .RCB file is written only if its replay (the file played back under the strict timing model) stays within
:data:`MAX_REPLAY_RMS_DEG` of the source and its duration within :data:`MAX_DURATION_ERROR`; otherwise the
command fails (exit 2) and writes nothing, unless ``--allow-inaccurate`` is given. The warnings of the
replay (clipped joints, a playback shorter or longer than the source) are printed, and are in ``--json``.

An .RCB file is also refused (exit 2, nothing written) if the motion asks a servo for more than its speed
limit or makes the robot collide with itself (pairs of the collision model's artefacts excepted): the
kinematic verdicts of ``imitate check`` (:func:`feasibility_problems`), unless ``--allow-infeasible``.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cli import CliError
from cli.common import add_db_arg, print_json
from db.text import printable

if TYPE_CHECKING:
    from motions.motion import Motion
    from motions.rcb.export import ExportReport

EXPORT_FORMATS: tuple[str, ...] = ("rcb", "csv", "json", "npz")
_SUFFIX_FORMAT = {".rcb": "rcb", ".csv": "csv", ".json": "json", ".npz": "npz"}
RCB_ROBOT = "khr2hv"
"""The one robot an .RCB file drives."""
OTHER_FORMATS: tuple[str, ...] = ("csv", "json", "npz")
"""The formats of every robot's motions (the default, for a robot other than :data:`RCB_ROBOT`, first)."""
DEFAULT_OTHER_FORMAT = "json"

MAX_REPLAY_RMS_DEG = 5.0
"""Largest RMS angle error (degrees) of an .RCB file's replay against its source that is written without
``--allow-inaccurate``. The library's ideal motions replay within 1.4 deg; a file 5 deg off on average no
longer does the motion (re-exporting Kondo's 75 s demo_all scenario as one motion: 45 deg)."""

MAX_DURATION_ERROR = 0.25
"""Largest relative duration error (a fraction) of an .RCB file's replay written without
``--allow-inaccurate``. Above 5 % the export warns; the library's kick plays 21 % short (the slowest RCB
speed with 30 poses), which is kept with its warning; an export 81 % short is refused."""

JSON_KEYS = ("path", "poses", "rms_deg", "duration_error", "warnings")
"""What ``--json`` prints of an export, whatever the format (``warnings`` is empty for CSV, JSON, NPZ)."""


def register(sub: argparse._SubParsersAction) -> None:
    e = sub.add_parser("export", help="write a motion (library name, file or job) as an .RCB, CSV, JSON or "
                                      "NPZ file",
                       description="Write a motion as a KHR-2HV .RCB servo playback file, or as imitate CSV, "
                                   "JSON or NPZ (any robot: the robot, joint names and units are in the "
                                   "file). SOURCE is a library motion name (its ideal KHR-2HV imitation; "
                                   "NAME:hoap2 for the teacher motion), a motion file, or a job id (with "
                                   "--motion). OUT is overwritten.")
    e.add_argument("source", metavar="SOURCE",
                   help="library motion (NAME or NAME:ROBOT), motion file, or a job id")
    e.add_argument("--motion", metavar="NAME",
                   help="with a job id: the teacher motion to convert with the job's best matrix (name or "
                        "file)")
    add_db_arg(e)
    e.add_argument("--format", choices=EXPORT_FORMATS,
                   help="output format (default: from OUT's suffix, else json for a robot other than the "
                        "KHR-2HV; rcb is the KHR-2HV's only)")
    e.add_argument("-o", "--output", type=Path, required=True, metavar="OUT", help="file to write")
    e.add_argument("--json", action="store_true",
                   help='print {"path", "poses", "rms_deg", "duration_error", "warnings"} (the RCB replay '
                        'against the source)')
    add_allow_inaccurate_arg(e)
    add_allow_infeasible_arg(e)
    e.set_defaults(func=run_export)

    c = sub.add_parser("convert",
                       help="apply a conversion matrix to a teacher motion and write the student motion",
                       description="Convert a teacher motion with a conversion matrix (JSON, format "
                                   "imitate-conversion-matrix) and write the student motion; the format "
                                   "follows OUT's suffix: .RCB (KHR-2HV playback file), .csv, .json or .npz "
                                   "(else json for a student other than the KHR-2HV).")
    c.add_argument("--matrix", type=Path, required=True, metavar="MATRIX.json", help="conversion matrix file")
    c.add_argument("--input", required=True, metavar="TEACHER_FILE",
                   help="teacher motion: a file or a library motion name")
    c.add_argument("-o", "--output", type=Path, required=True, metavar="STUDENT_FILE", help="file to write")
    c.add_argument("--json", action="store_true", help="machine-readable report")
    add_allow_inaccurate_arg(c)
    add_allow_infeasible_arg(c)
    c.set_defaults(func=run_convert)


def add_allow_infeasible_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-infeasible", action="store_true",
                   help="write an .RCB file even if the motion exceeds the servo speed or collides with "
                        "itself (see imitate check)")


def feasibility_problems(motion: Motion) -> list[str]:
    """The servo-speed and self-collision verdicts of ``imitate check`` that ``motion`` fails (none: fine)."""
    import robots
    from engine.check import check_kinematic

    report = check_kinematic(motion, robots.load(motion.robot))
    return [p for p in report.problems() if p.startswith(("servo speed", "self-collision"))]


def add_allow_inaccurate_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--allow-inaccurate", action="store_true",
                   help=f"write an .RCB file even if its replay misses the source by more than "
                        f"{MAX_REPLAY_RMS_DEG:g} deg RMS or {100 * MAX_DURATION_ERROR:g} %% in duration")


def fidelity_problems(report: ExportReport) -> list[str]:
    """Why an .RCB export is too far from its source to write without ``--allow-inaccurate`` (none: fine)."""
    problems = []
    if not report.rms_deg <= MAX_REPLAY_RMS_DEG:
        problems.append(f"its replay is {report.rms_deg:.1f} deg RMS from the source (at most "
                        f"{MAX_REPLAY_RMS_DEG:g} deg)")
    if not abs(report.duration_error) <= MAX_DURATION_ERROR:
        problems.append(f"it plays {report.duration_s:.2f} s for a {report.source_duration_s:.2f} s source "
                        f"({100 * report.duration_error:+.1f} %, at most ±{100 * MAX_DURATION_ERROR:g} %)")
    return problems


def export_rcb_checked(motion: Motion, out: Path, allow_inaccurate: bool = False,
                       infeasible: list[str] | None = None, **options: Any) -> ExportReport:
    """:func:`motions.rcb.export.export_rcb` into ``out`` only if :func:`fidelity_problems` finds none (or
    ``allow_inaccurate``) and ``infeasible`` (the motion's :func:`feasibility_problems`, when they count) is
    empty; otherwise raise :class:`CliError` naming all of them and leave ``out`` as it was.

    The file is written next to ``out`` under a temporary name, measured, then renamed over ``out``."""
    import dataclasses

    from motions.rcb.export import export_rcb

    tmp = out.with_name(f".{out.stem}.partial-{os.getpid()}{out.suffix}")
    try:
        report = export_rcb(motion, tmp, **options)
        problems = [] if allow_inaccurate else fidelity_problems(report)
        if problems or infeasible:
            flags = [f for f, p in (("--allow-inaccurate", problems), ("--allow-infeasible", infeasible))
                     if p]
            raise CliError(f"{out}: not written: {'; and '.join([*problems, *(infeasible or [])])}"
                           + "".join(f"; warning: {w}" for w in report.warnings)
                           + f"; pass {' and '.join(flags)} to write it anyway")
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    return dataclasses.replace(report, path=out)


def output_format(out: Path, fmt: str | None, robot: str = RCB_ROBOT) -> str:
    """The export format of a ``robot`` motion: ``fmt`` if given, else from ``out``'s suffix
    (case-insensitive), else :data:`DEFAULT_OTHER_FORMAT` for a robot other than the KHR-2HV; an RCB format
    for another robot is refused (:func:`check_format`)."""
    kind = fmt or _SUFFIX_FORMAT.get(out.suffix.lower())
    if kind is None:
        if robot != RCB_ROBOT:
            return DEFAULT_OTHER_FORMAT
        raise CliError(f"{out}: cannot tell the format from the suffix {out.suffix or '(none)'!r}; "
                       f"use .RCB, .csv, .json or .npz, or --format {'|'.join(EXPORT_FORMATS)}")
    check_format(kind, robot, out)
    return kind


def formats_for(robot: str) -> tuple[str, ...]:
    """The formats a ``robot`` motion exports as (RCB only for the KHR-2HV)."""
    return EXPORT_FORMATS if robot == RCB_ROBOT else OTHER_FORMATS


def check_format(kind: str, robot: str, out: Path) -> None:
    """Refuse, in one line, an RCB file of a robot other than the KHR-2HV, naming the formats it gets."""
    if kind == "rcb" and robot != RCB_ROBOT:
        raise CliError(f"{out}: an .RCB file drives the KHR-2HV only; a {robot} motion exports as "
                       f"{', '.join(OTHER_FORMATS[:-1]).upper()} or {OTHER_FORMATS[-1].upper()} (OUT ending "
                       f"in {', '.join('.' + f for f in OTHER_FORMATS)}, or --format "
                       f"{'|'.join(OTHER_FORMATS)}); for an RCB file, convert it first (to a {RCB_ROBOT} "
                       "motion)")


def resolve_source(source: str, default_robot: str = "khr2hv") -> Motion:
    """The motion SOURCE names (:func:`motions.io.find_motion`; a bare library ``NAME`` means its
    ``default_robot`` version).

    A SOURCE that is a whole number is a job id of the daemon's store, which this command does not read.
    """
    from motions import library

    if source.isdigit() and not Path(source).exists():
        raise CliError(f"SOURCE {source!r} looks like a job id; this command exports library motions and "
                       f"files only (library motions: {', '.join(library.names())})")
    from motions.io import find_motion

    return find_motion(source, default_robot=default_robot)


def write(motion: Motion, out: Path, kind: str, allow_inaccurate: bool = False,
          allow_infeasible: bool = False) -> dict[str, Any]:
    """Write ``motion`` to ``out`` as ``kind``; returns ``{"path", "poses", "rms_deg", "duration_error",
    "warnings", ...}`` (for an RCB file: the file replayed under the strict timing model against the motion;
    an RCB file too far from the motion is not written, see :func:`export_rcb_checked`, nor one that fails
    :func:`feasibility_problems` unless ``allow_infeasible``; an RCB file of a robot other than the KHR-2HV
    is refused, see :func:`check_format`)."""
    check_format(kind, motion.robot, out)
    if kind == "rcb":
        infeasible = [] if allow_infeasible else feasibility_problems(motion)
        report = export_rcb_checked(motion, out, allow_inaccurate, infeasible=infeasible)
        return {"path": str(report.path), "poses": report.poses, "rms_deg": report.rms_deg,
                "duration_error": report.duration_error, "max_error_deg": report.max_error_deg,
                "duration_s": report.duration_s, "source_duration_s": report.source_duration_s,
                "warnings": list(report.warnings)}
    from motions import formats

    writer = {"csv": formats.write_csv, "json": formats.write_json, "npz": formats.write_npz}[kind]
    writer(motion, out)
    return {"path": str(out), "poses": motion.frames, "rms_deg": 0.0, "duration_error": 0.0, "warnings": []}


def _print(info: dict[str, Any], motion: Motion) -> None:
    if "max_error_deg" in info:
        print(printable(f"wrote {info['path']}: {info['poses']} poses, replay RMS {info['rms_deg']:.2f} deg "
                        f"(max {info['max_error_deg']:.2f}), duration {info['duration_s']:.3f} s vs "
                        f"{info['source_duration_s']:.3f} s ({100 * info['duration_error']:+.1f}%)"))
        for w in info["warnings"]:
            print(printable(f"warning: {w}"))
    else:
        print(printable(f"wrote {info['path']}: {motion.robot} motion {motion.name or '(unnamed)'}, "
                        f"{motion.frames} frames at {motion.rate_hz:g} Hz, {len(motion.joint_names)} joints"))


def run_export(args: argparse.Namespace) -> int:
    if args.source.isdigit() and not Path(args.source).exists():  # a job id: the queue CLI's job export
        from cli.queue_cmd import export_job_cmd

        return export_job_cmd(args)
    motion = resolve_source(args.source)
    kind = output_format(args.output, args.format, motion.robot)
    info = write(motion, args.output, kind, args.allow_inaccurate, args.allow_infeasible)
    if args.json:
        print_json({k: info[k] for k in JSON_KEYS})
    else:
        _print(info, motion)
    return 0


def run_convert(args: argparse.Namespace) -> int:
    from motions.matrix import ConversionMatrix

    matrix = ConversionMatrix.load(args.matrix)
    kind = output_format(args.output, None, matrix.student)
    teacher = resolve_source(args.input, default_robot=matrix.teacher)
    student = matrix.apply(teacher)
    info = write(student, args.output, kind, args.allow_inaccurate, args.allow_infeasible)
    from cli.check_cmd import verdict

    lines, checked = verdict(student)
    if args.json:
        print_json({**{k: info[k] for k in JSON_KEYS},
                    "teacher": teacher.name, "student_robot": student.robot, "frames": student.frames,
                    "rate_hz": student.rate_hz, "matrix": str(args.matrix), "check": checked})
    else:
        print(printable(f"converted {teacher.robot} motion {teacher.name or args.input!r} with {args.matrix} "
                        f"({len(matrix.student_joints)} x {len(matrix.teacher_joints)} weights)"))
        _print(info, student)
        for line in lines:
            print(printable(line))
    return 0
