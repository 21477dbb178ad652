"""``imitate render``: the teacher, the ideal imitation and the converted student drawn side by side.

Three ways to say what to draw:

- ``imitate render JOB [JOB ...] --motion NAME``: the teacher motion NAME (library name or file), its ideal
  imitation when the library has one, and the motion converted by each job's matrix (its result when done,
  else its best so far; for a cross-validation job the matrix of the fold that held NAME out, labelled with
  the fold, or with ``--final`` the fit on all motions: ``engine.results.motion_matrix``), one row each;
  simulated with the (first) job's stability settings.
- ``imitate render --matrix MATRIX.json --motion NAME``: the same with a matrix file (``imitate run``'s).
- ``imitate render MOTION [MOTION ...]``: plain motions (library ``NAME:ROBOT`` or files), one row each.

It writes ``OUT/STEM-sheet.png`` (a contact sheet: one row per robot, frames at ``--sheet-frames`` times
over the episode, the converted row marking the frame where it falls) and ``OUT/STEM.gif`` (the rows side
by side over ``--frames`` frames with a time stamp; with ``--mp4`` also ``OUT/STEM.mp4`` through ffmpeg).
``--json`` prints::

    {"sheet", "animation", "video", "frames", "sheet_frames", "sheet_times_s", "duration_s", "size": [w, h],
     "kinematic", "balance", "time_to_fall_s", "view", "detail": {robot: "visual" | "collision"},
     "tracks": [{"label", "role", "robot", "motion", "job", "matrix", "time_to_fall_s", "fell", "moves"}],
     "wall_s"}

where ``balance`` is null without ``--balance``, else what the frames show: ``["com", "support"]`` (the
centre of mass's floor projection and the support polygon), ``["com"]`` for ``--kinematic`` (no contact
forces, so no support polygon); a converted track's ``matrix`` is
``{"source", "fold", "folds", "generation"}`` (``engine.results.MotionMatrix.to_json``: e.g.
``"fold 2/5 (held out)"``; null for other tracks) and
the top-level ``time_to_fall_s`` is the first converted track's (null if it stands or for plain
motions). With ``--host`` the files are rendered on the host and copied here (cli/remote.py).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from cli import CliError
from cli.common import add_db_arg, print_json
from cli.remote import OUT_DIR, ships

MAX_FRAMES = 1000
MAX_SHEET_FRAMES = 24
MAX_SIZE = (1920, 1080)
ROBOT_TITLE = {"hoap2": "HOAP-2", "khr2hv": "KHR-2HV"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "render", help="draw the teacher, ideal and converted motions side by side (PNG contact sheet, GIF)",
        description="Render motions offscreen with MuJoCo: JOB... --motion NAME (teacher, ideal imitation "
                    "and each job's converted motion), --matrix FILE --motion NAME, or plain motions "
                    "(library NAME:ROBOT or files). Simulated with physics unless --kinematic. Writes "
                    "OUT/STEM-sheet.png and OUT/STEM.gif. MUJOCO_GL selects the OpenGL backend (default "
                    "egl).")
    p.add_argument("sources", nargs="*", metavar="JOB|MOTION",
                   help="job ids, or motions (library NAME:ROBOT or files)")
    p.add_argument("--motion", metavar="NAME", help="with jobs or --matrix: the teacher motion to convert")
    p.add_argument("--matrix", type=Path, metavar="MATRIX.json",
                   help="a conversion matrix file instead of a job")
    p.add_argument("--final", action="store_true",
                   help="cross-validation jobs: convert with the fit on all motions instead of the matrix of "
                        "the fold that held the motion out (the default)")
    ships(p.add_argument("-o", "--output", type=Path, default=Path("imitate-render"), metavar="OUT",
                         help="folder for the files (default: ./imitate-render)"),
          OUT_DIR, report_keys=("sheet", "animation", "video"))
    p.add_argument("--name", metavar="STEM", help="file name stem (default: from the job(s) and motion)")
    p.add_argument("--frames", type=int, default=80, help="animation frames over the episode (default 80)")
    p.add_argument("--sheet-frames", type=int, default=6, help="contact sheet columns (default 6)")
    p.add_argument("--times", type=float, nargs="+", metavar="T",
                   help="contact sheet times in s (default: --sheet-frames evenly over the episode)")
    p.add_argument("--size", default="320x240", metavar="WxH",
                   help="one robot's frame in pixels (default 320x240)")
    p.add_argument("--view", choices=("auto", "front", "side", "iso"), default="auto",
                   help="camera direction (default auto: side when the motion moves forward or backward, "
                        "as a kick or a step does, else iso)")
    p.add_argument("--same-scale", action="store_true",
                   help="frame every robot like the tallest one, so their size difference shows (default: "
                        "each robot framed to its own height)")
    p.add_argument("--detail", choices=("auto", "visual", "collision"), default="auto",
                   help="draw the robots' visual meshes or their collision shapes (default auto: collision "
                        "shapes for a robot whose visual meshes have over 200 000 triangles, e.g. OP3)")
    p.add_argument("--kinematic", action="store_true", help="set the joint angles instead of simulating")
    p.add_argument("--balance", action="store_true",
                   help="draw the centre of mass's floor projection (magenta disc) and the support polygon "
                        "of the feet on the floor (navy outline) in every frame; --kinematic: the CoM only")
    p.add_argument("--shadows", action="store_true",
                   help="shadows and reflections (about 5x slower a frame on a software renderer)")
    p.add_argument("--no-animation", action="store_true", help="only the contact sheet")
    p.add_argument("--mp4", action="store_true", help="also an MP4 of the animation (needs ffmpeg on PATH)")
    p.add_argument("--timestep", type=float, metavar="S",
                   help="the students' physics step in s (default: the job's, else the model's)")
    p.add_argument("--json", action="store_true", help="machine-readable report")
    add_db_arg(p)
    p.set_defaults(func=run)


def parse_size(text: str) -> tuple[int, int]:
    """``"320x240"`` -> ``(320, 240)``, within 16 .. MAX_SIZE."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise CliError(f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 320x240") from None
    if not (16 <= w <= MAX_SIZE[0] and 16 <= h <= MAX_SIZE[1]):
        raise CliError(f"--size {text!r}: width must be in 16..{MAX_SIZE[0]} and height in 16..{MAX_SIZE[1]}")
    return w, h


def _check_counts(args: argparse.Namespace) -> None:
    if not 1 <= args.frames <= MAX_FRAMES:
        raise CliError(f"--frames must be in [1, {MAX_FRAMES}], got {args.frames}")
    if not 1 <= args.sheet_frames <= MAX_SHEET_FRAMES:
        raise CliError(f"--sheet-frames must be in [1, {MAX_SHEET_FRAMES}], got {args.sheet_frames}")
    if args.times is not None and len(args.times) > MAX_SHEET_FRAMES:
        raise CliError(f"--times takes at most {MAX_SHEET_FRAMES} times, got {len(args.times)}")
    if args.timestep is not None and not 0.0001 <= args.timestep <= 0.01:
        raise CliError(f"--timestep must be in [0.0001, 0.01] s, got {args.timestep}")


def _is_job(source: str) -> bool:
    return source.isdigit() and not Path(source).exists()


def _jobs_tracks(args: argparse.Namespace, job_ids: list[int]) -> tuple[list[Any], dict[str, Any], str]:
    """Tracks of the teacher, ideal and each job's converted motion; the first job's sim settings; a stem."""
    from cli import queue_cmd
    from engine.render import Track

    if not args.motion:
        raise CliError("rendering a job needs --motion NAME, the teacher motion to convert (library name or "
                       "file; e.g. the job's test motion)")
    tracks: list[Any] = []
    sim: dict[str, Any] = {}
    frames = 80
    from engine.cv import is_cv
    from engine.results import NoMatrixError, motion_matrix
    from motions import library

    # a library motion by its name (the corpus's names); a file is no corpus motion: its path matches none
    motion_name = args.motion.partition(":")[0] if library.is_library_ref(args.motion) else args.motion
    with _open_store(args) as store:
        for n, job_id in enumerate(job_ids):
            view = queue_cmd._read_job(store, job_id)
            try:
                chosen = motion_matrix(store, job_id, motion_name, final=args.final)
            except NoMatrixError as e:
                raise CliError(str(e)) from None
            matrix = chosen.matrix
            if n == 0:
                sim = dict(view["spec"].get("sim") or {})
                frames = int(view["spec"].get("frames", 80))
                tracks += _teacher_and_ideal(args.motion, matrix, frames)
            run = chosen.source if is_cv(view["spec"]) else (view["label"] or view["method"])
            converted = matrix.apply(tracks[0].motion).with_(name=f"{tracks[0].motion.name} job {job_id}")
            tracks.append(Track(f"job {job_id} {run}: converted "
                                f"{ROBOT_TITLE.get(matrix.student, matrix.student)}",
                                converted, "converted", job=job_id, matrix=chosen.to_json()))
    stem = f"job{'-'.join(str(j) for j in job_ids)}-{_stem(args.motion)}"
    return tracks, sim, stem


def _teacher_and_ideal(motion: str, matrix: Any, frames: int) -> list[Any]:
    """The teacher motion resampled to ``frames`` (as the GA saw it) and the library's ideal imitation."""
    from cli import export_cmd
    from engine.render import Track
    from motions import library

    teacher = export_cmd.resolve_source(motion, default_robot=matrix.teacher)
    if teacher.robot != matrix.teacher:
        raise CliError(f"--motion {motion}: the matrix converts {matrix.teacher} motions, this is a "
                       f"{teacher.robot} motion")
    teacher = teacher.resample_frames(frames)
    out = [Track(f"teacher {ROBOT_TITLE.get(teacher.robot, teacher.robot)}: {teacher.name or _stem(motion)}",
                 teacher, "teacher")]
    if library.is_library_ref(motion) and motion in library.names():
        try:
            ideal = library.get(motion, matrix.student)
        except (KeyError, LookupError):
            ideal = None
        if ideal is not None:
            if ideal.frames != teacher.frames or ideal.rate_hz != teacher.rate_hz:
                ideal = ideal.resample(teacher.rate_hz, frames=teacher.frames)
            name = motion.partition(":")[0]
            out.append(Track(f"ideal {ROBOT_TITLE.get(ideal.robot, ideal.robot)} "
                             f"({library.source_kind(name, ideal.robot)})", ideal, "ideal"))
    return out


def _matrix_tracks(args: argparse.Namespace) -> tuple[list[Any], dict[str, Any], str]:
    from engine.render import Track
    from motions.matrix import ConversionMatrix

    if not args.motion:
        raise CliError("--matrix needs --motion NAME, the teacher motion to convert")
    matrix = ConversionMatrix.load(args.matrix)
    tracks = _teacher_and_ideal(args.motion, matrix, 80)
    converted = matrix.apply(tracks[0].motion)
    tracks.append(Track(f"converted {ROBOT_TITLE.get(matrix.student, matrix.student)} ({args.matrix.stem})",
                        converted, "converted"))
    return tracks, {}, f"{args.matrix.stem}-{_stem(args.motion)}"


def _motion_tracks(args: argparse.Namespace) -> tuple[list[Any], dict[str, Any], str]:
    from cli import export_cmd
    from engine.render import Track

    tracks = []
    for src in args.sources:
        m = export_cmd.resolve_source(src)
        tracks.append(Track(f"{ROBOT_TITLE.get(m.robot, m.robot)}: {m.name or _stem(src)}", m, "motion"))
    return tracks, {}, _stem(args.sources[0])


def _stem(source: str) -> str:
    name = Path(source).name if ("/" in source or "." in source) else source
    for suffix in (".json", ".csv", ".npz", ".rcb", ".RCB"):
        name = name.removesuffix(suffix)
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in name.replace(":", "-")) or "render"


def _open_store(args: argparse.Namespace) -> Any:
    from cli.common import open_store

    return open_store(args, readonly=True)


def _job_sources(args: argparse.Namespace) -> list[str]:
    """The job ids among ``imitate render``'s arguments, after checking the arguments go together (raises
    :class:`CliError` saying what to give instead)."""
    jobs = [s for s in args.sources if _is_job(s)]
    if jobs and len(jobs) != len(args.sources):
        raise CliError("give either job ids or motions, not both")
    if args.matrix is not None and args.sources:
        raise CliError("--matrix takes no JOB or MOTION arguments (use --motion NAME)")
    if not args.sources and args.matrix is None:
        raise CliError("nothing to render: give JOB... --motion NAME, --matrix FILE --motion NAME, or "
                       "motions")
    if args.motion and not (jobs or args.matrix is not None):
        raise CliError("--motion goes with job ids or --matrix; plain motions are given as arguments")
    return jobs


def render(args: argparse.Namespace) -> dict[str, Any]:
    """Do what ``imitate render`` is asked; returns the ``--json`` report."""
    width, height = parse_size(args.size)
    _check_counts(args)
    jobs = _job_sources(args)

    import numpy as np

    check_gl_env()
    from engine import render as rd  # heavy: mujoco, the simulator, Pillow
    from engine.sim import SimConfig

    t0 = time.perf_counter()
    if jobs:
        tracks, sim, stem = _jobs_tracks(args, [int(j) for j in jobs])
    elif args.matrix is not None:
        tracks, sim, stem = _matrix_tracks(args)
    else:
        tracks, sim, stem = _motion_tracks(args)
    stem = args.name or stem
    if args.name is not None and (not args.name or "/" in args.name or args.name.startswith(".")):
        raise CliError(f"--name {args.name!r}: expected a file name stem without '/'")
    timestep = args.timestep if args.timestep is not None else sim.get("timestep_s")
    student_cfg = SimConfig(timestep_s=timestep, fall_fraction=float(sim.get("fall_fraction", 0.6)),
                            settle_s=float(sim.get("settle_s", 1.0)))
    teacher_cfg = SimConfig(fall_fraction=student_cfg.fall_fraction, settle_s=student_cfg.settle_s)
    duration = rd.episode_duration_s([t.motion for t in tracks], student_cfg.settle_s)
    if args.times is not None:
        bad = [t for t in args.times if not 0 <= t <= duration]
        if bad:
            raise CliError(f"--times {bad[0]:g}: the episode lasts {duration:.2f} s (the motion and "
                           f"{student_cfg.settle_s:g} s settle); give times in [0, {duration:.2f}]")
    sheet_times = rd.sample_times(duration, args.sheet_frames) if args.times is None else \
        np.round(np.asarray(args.times, dtype=float), 6)
    anim_times = rd.sample_times(duration, args.frames)
    opts = rd.RenderOptions(width=width, height=height, shadows=args.shadows, view=args.view,
                            same_scale=args.same_scale, detail=args.detail, balance=args.balance)

    def cfg(t: Any) -> Any:
        return teacher_cfg if t.role == "teacher" else student_cfg

    n_sheet = len(sheet_times)
    both = np.concatenate([sheet_times, anim_times]) if not args.no_animation else np.asarray(sheet_times)
    played = [rd.play(t, both, cfg(t), kinematic=args.kinematic, balance=args.balance)
              for t in tracks]  # one simulation each
    sheet_played = [p.take(slice(0, n_sheet)) for p in played]
    out_dir: Path = args.output
    sheet_path = out_dir / f"{stem}-sheet.png"
    anim_path = None if args.no_animation else out_dir / f"{stem}.gif"
    video_path = out_dir / f"{stem}.mp4" if args.mp4 else None
    ffmpeg = rd.mp4_writer() if args.mp4 else None
    if args.mp4 and (args.no_animation or ffmpeg is None):
        raise CliError("--mp4 needs the animation (not --no-animation)" if args.no_animation else
                       "--mp4 needs ffmpeg on PATH (e.g. apt-get install ffmpeg); the GIF needs nothing")
    with rd.Renderer(played, opts) as renderer:
        rd.write_png(rd.contact_sheet(renderer, sheet_played), sheet_path)
        if anim_path is not None:
            anim_played = [p.take(slice(n_sheet, None)) for p in played]
            frame_s = duration / max(1, args.frames - 1)
            images = rd.animation_frames(renderer, anim_played)
            rd.write_gif(images, anim_path, frame_s)
            if video_path is not None and ffmpeg is not None:
                rd.write_mp4(images, video_path, frame_s, ffmpeg)
        view, details = renderer.view, renderer.details
    converted = next((p for p in sheet_played if p.track.role == "converted"), None)
    return {
        "sheet": str(sheet_path),
        "animation": None if anim_path is None else str(anim_path),
        "video": None if video_path is None else str(video_path),
        "frames": 0 if anim_path is None else args.frames,
        "sheet_frames": len(sheet_times),
        "sheet_times_s": [float(t) for t in sheet_times],
        "duration_s": duration,
        "size": [width, height],
        "kinematic": bool(args.kinematic),
        "balance": _balance_drawn(sheet_played) if args.balance else None,
        "view": view,
        "detail": details,
        "time_to_fall_s": None if converted is None else converted.time_to_fall_s,
        "tracks": [{"label": p.track.label, "role": p.track.role, "robot": p.robot,
                    "motion": p.track.motion.name, "job": p.track.job, "matrix": p.track.matrix,
                    "time_to_fall_s": p.time_to_fall_s,
                    "fell": None if p.kinematic else p.time_to_fall_s is not None, "moves": p.moves}
                   for p in sheet_played],
        "wall_s": round(time.perf_counter() - t0, 3),
    }


def _balance_drawn(played: Any) -> list[str]:
    """What the balance marks show: ``com`` (every track) and ``support`` (when some track was simulated)."""
    return ["com"] + (["support"] if any(p.support_xy is not None for p in played) else [])


def summary(report: dict[str, Any]) -> str:
    """The human-readable report (also used by ``--host``, from the host's JSON)."""
    lines = [f"wrote {report['sheet']} ({report['sheet_frames']} frames per row)"]
    for key in ("animation", "video"):
        if report.get(key):
            lines.append(f"wrote {report[key]} ({report['frames']} frames over {report['duration_s']:.2f} s)")
    if report.get("balance"):
        shown = " and the support polygon (navy)" if "support" in report["balance"] else \
            " (kinematic: no support polygon)"
        lines.append(f"  drawn: the centre of mass on the floor (magenta){shown}")
    for robot, drawn in (report.get("detail") or {}).items():
        if drawn == "collision":
            lines.append(f"  {robot} drawn with its collision shapes (--detail visual: its meshes, slower)")
    for t in report["tracks"]:
        state = ("kinematic" if t["fell"] is None else
                 f"falls at {t['time_to_fall_s']:.2f} s" if t["fell"] else "stands")
        still = "" if t.get("moves", True) else " (no joint moves: nothing to see in this row)"
        lines.append(f"  {t['label']}: {state}{still}")
    return "\n".join(lines)


GL_BACKENDS = ("egl", "osmesa", "glfw", "glx")
"""The values of ``MUJOCO_GL`` that render offscreen here (``engine.render.BACKENDS``; glx is glfw's)."""


def check_gl_env() -> None:
    """A clear one-line error for a ``MUJOCO_GL`` that cannot render, before anything imports mujoco (which
    raises on an unknown value as it is imported)."""
    import os

    value = os.environ.get("MUJOCO_GL", "").strip().lower()
    if value and value not in GL_BACKENDS:
        raise CliError(f"MUJOCO_GL={value!r} is not an OpenGL backend that renders offscreen; set MUJOCO_GL "
                       f"to one of {', '.join(GL_BACKENDS[:3])}, or unset it (egl)")


def run(args: argparse.Namespace) -> int:
    check_gl_env()
    from engine.render import RenderError

    try:
        report = render(args)
    except RenderError as e:
        raise CliError(str(e)) from None
    if args.json:
        print_json(report)
    else:
        print(summary(report))
    return 0
