"""Commands the TUI needs from the engine: ``imitate trajectory`` and ``imitate experiments``.

``imitate trajectory``: a library motion converted by a job's best conversion matrix.

It gives, on one time base, the teacher motion (the job's teacher joints), the ideal student imitation
(when the library has one) and the converted student motion (the job's student joints), in radians. The
teacher motion is resampled to the job's frame count, as the GA saw it, and the ideal onto the teacher's
frames. The TUI plots this; ``--json`` prints::

    {"job", "motion", "generation", "rate_hz", "times_s": [...], "student_joints": [...],
     "teacher": {"joints": [...], "angles_rad": [[...], ...]},
     "ideal": {"joints": [...], "angles_rad": [[...], ...]} | null,
     "converted": {"joints": [...], "angles_rad": [[...], ...]},
     "teacher_for": {student joint: teacher joint with the largest |weight|},
     "rms_deg": {student joint: RMS of converted - ideal in degrees} | null}

``imitate experiments``: the paper's experiments that ``imitate submit`` accepts, with their runs and the
defaults of the numbers the submit form asks for; ``--json`` prints ``[{"name", "description", "methods",
"runs", "train", "test", "defaults": {"generations", "stability_generations", "population"}}, ...]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

import robots
from cli import CliError
from cli.common import add_db_arg, fmt, open_store, print_json
from db import Store, StoreError
from db.text import literal
from db.views import read_job
from engine import experiments
from engine.evolution import MotionSource, library_source
from engine.ga import GAConfig
from engine.jobspec import JobSpec
from motions.matrix import ConversionMatrix
from motions.motion import Motion


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("trajectory",
                       help="a motion converted by a job's best matrix: teacher, ideal and converted joint angles")
    p.add_argument("job", type=int, help="job id")
    p.add_argument("--motion", required=True, help="library motion name (e.g. the job's test motion)")
    p.add_argument("--generation", type=int,
                   help="use the best individual of this generation (default: the last committed one)")
    p.add_argument("--frames", type=int, help="frames to sample the motion at (default: the job's, 80 in the paper)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    add_db_arg(p)
    p.set_defaults(func=run)

    e = sub.add_parser("experiments", help="the paper's experiments (what imitate submit accepts) and their runs")
    e.add_argument("--json", action="store_true", help="machine-readable output")
    e.set_defaults(func=list_experiments)


def experiment_table() -> list[dict[str, Any]]:
    """Every experiment preset with its methods, run labels, motions and the defaults of a job."""
    defaults = {"generations": _default(JobSpec, "generations"),
                "stability_generations": _default(JobSpec, "stability_generations"),
                "population": _default(GAConfig, "population")}
    out = []
    for name in experiments.names():
        exp = experiments.get(name)
        out.append({
            "name": exp.name, "description": exp.description,
            "methods": list(dict.fromkeys(r.method for r in exp.runs)), "runs": [r.label for r in exp.runs],
            "train": list(dict.fromkeys(m for r in exp.runs for m in r.train)), "test": list(exp.test),
            "defaults": defaults,
        })
    return out


def _default(cls: type, name: str) -> Any:
    return next(f.default for f in dataclasses.fields(cls) if f.name == name)


def list_experiments(args: argparse.Namespace) -> int:
    table = experiment_table()
    if args.json:
        print_json(table)
        return 0
    t = Table(title="experiments (imitate submit EXPERIMENT)")
    for c in ("experiment", "runs", "description"):
        t.add_column(c)
    for row in table:
        t.add_row(literal(row["name"]), literal(", ".join(row["runs"])), literal(row["description"]))
    Console().print(t)
    return 0


def _matrix(store: Store, job_id: int, generation: int | None) -> tuple[ConversionMatrix, int, dict[str, Any]]:
    try:
        job = read_job(store, job_id)
    except StoreError as e:
        raise CliError(str(e)) from None
    if generation is None:
        best = job["best"]
        if best is None:
            raise CliError(f"job {job_id} has no committed generation yet, so no best matrix; wait for generation 0")
        data, gen = best["matrix"], int(best["generation"])
    else:
        row = store.best(job_id, generation)
        if row is None:
            raise CliError(f"job {job_id} has no best individual for generation {generation} "
                           f"(its generations are 0..{job['generation']})")
        data, gen = json.loads(row["matrix"]), generation
    return ConversionMatrix.from_json(data, where=f"job {job_id} generation {gen}"), gen, job["spec"]


def _series(joints: tuple[str, ...], angles_rad: np.ndarray) -> dict[str, Any]:
    return {"joints": list(joints), "angles_rad": np.asarray(angles_rad, dtype=float).tolist()}


def trajectory(store: Store, job_id: int, motion: str, generation: int | None = None, frames: int | None = None,
               source: MotionSource = library_source) -> dict[str, Any]:
    """The trajectory JSON of ``motion`` converted by job ``job_id``'s best matrix (see the module doc)."""
    matrix, gen, spec = _matrix(store, job_id, generation)
    n = int(frames if frames is not None else spec.get("frames", 80))
    if n < 2:
        raise CliError(f"--frames must be at least 2, got {n}")
    tspec, sspec = robots.load(matrix.teacher), robots.load(matrix.student)
    teacher = source(motion, matrix.teacher).resample_frames(n)
    try:
        ideal: Motion | None = source(motion, matrix.student)
    except LookupError:
        ideal = None  # a motion to convert may have no hand-made imitation (e.g. the kick)
    converted = matrix.apply(teacher)
    sj, tj = matrix.student_joints, matrix.teacher_joints
    conv = converted.select(sj)
    ideal_arr = None
    if ideal is not None:
        if ideal.frames != teacher.frames or ideal.rate_hz != teacher.rate_hz:
            ideal = ideal.resample(teacher.rate_hz, frames=teacher.frames)
        ideal_arr = ideal.select(sj, sspec)
    dominant = np.argmax(np.abs(matrix.weights), axis=1)
    return {
        "job": job_id,
        "motion": motion,
        "generation": gen,
        "rate_hz": teacher.rate_hz,
        "times_s": teacher.times_s.tolist(),
        "student_joints": list(sj),
        "teacher": _series(tj, teacher.select(tj, tspec)),
        "ideal": None if ideal_arr is None else _series(sj, ideal_arr),
        "converted": _series(sj, conv),
        "teacher_for": {s: tj[int(k)] for s, k in zip(sj, dominant, strict=True)},
        "rms_deg": None if ideal_arr is None else {
            s: float(np.degrees(np.sqrt(np.mean((conv[:, i] - ideal_arr[:, i]) ** 2)))) for i, s in enumerate(sj)
        },
    }


def run(args: argparse.Namespace) -> int:
    with open_store(args, readonly=True) as store:
        out = trajectory(store, args.job, args.motion, generation=args.generation, frames=args.frames)
    if args.json:
        print_json(out)
        return 0
    conv = np.degrees(np.asarray(out["converted"]["angles_rad"]))
    t = Table(title=literal(f"job {out['job']} (generation {out['generation']}): {out['motion']}, "
                            f"{len(out['times_s'])} frames at {out['rate_hz']:g} Hz"))
    for c in ("student joint", "main teacher joint", "converted (deg)", "rms vs ideal (deg)"):
        t.add_column(c, justify="left" if "joint" in c else "right")
    for i, s in enumerate(out["student_joints"]):
        rms = out["rms_deg"][s] if out["rms_deg"] else None
        t.add_row(literal(s), literal(out["teacher_for"][s]), f"{conv[:, i].min():.1f}..{conv[:, i].max():.1f}", fmt(rms, ".2f"))
    Console().print(t)
    return 0
