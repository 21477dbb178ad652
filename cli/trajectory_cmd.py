"""Commands the TUI needs from the engine: ``imitate trajectory`` and ``imitate experiments``.

``imitate trajectory``: a library motion converted by a job's conversion matrix (``engine.results``: the
result's once done, else the best so far; for a cross-validation job the matrix of the fold that held the
motion out, or with ``--final`` the fit on all motions; ``--generation G`` that generation's best).

It works for any teacher/student pair (the job's robots, named in the output); it gives, on one time
base, the teacher motion (the job's teacher joints), the ideal student imitation
(when the library has one) and the converted student motion (the job's student joints), in radians. The
teacher motion is resampled to the job's frame count, as the GA saw it, and the ideal onto the teacher's
frames. The TUI plots this; ``--json`` prints::

    {"job", "motion", "generation", "matrix": {"source", "fold", "folds", "generation"}, "teacher_robot",
     "student_robot", "rate_hz", "times_s": [...],
     "student_joints": [...],
     "teacher": {"joints": [...], "angles_rad": [[...], ...]},
     "ideal": {"joints": [...], "angles_rad": [[...], ...]} | null,
     "converted": {"joints": [...], "angles_rad": [[...], ...]},
     "teacher_for": {student joint: teacher joint with the largest |weight|},
     "rms_deg": {student joint: RMS of converted - ideal in degrees} | null}

``imitate experiments``: the paper's experiments that ``imitate submit`` accepts, with their runs and the
defaults of the numbers the submit form asks for; ``--json`` prints ``[{"name", "description", "methods",
"runs", "train", "test", "defaults": {"generations", "stability_generations", "population"}, "limits":
{"generations": [lo, hi], "stability_generations": [lo, hi], "population": [lo, hi]}}, ...]`` (the ranges
of ``engine.jobspec.LIMITS``, inclusive).
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from cli import CliError
from cli.common import add_db_arg, fmt, open_store, print_json, rich_console
from db import StoreError
from db.text import literal
from engine import experiments


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("trajectory",
                       help="a motion converted by a job's best matrix: teacher, ideal and converted joint "
                            "angles")
    p.add_argument("job", type=int, help="job id")
    p.add_argument("--motion", required=True, help="library motion name (e.g. the job's test motion)")
    p.add_argument("--generation", type=int,
                   help="use the best individual of this generation (default: the last committed one)")
    p.add_argument("--frames", type=int,
                   help="frames to sample the motion at (default: the job's, 80 in the paper)")
    p.add_argument("--final", action="store_true",
                   help="cross-validation jobs: the fit on all motions instead of the matrix of the fold "
                        "that held the motion out (the default)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    add_db_arg(p)
    p.set_defaults(func=run)

    e = sub.add_parser("experiments",
                       help="the paper's experiments (what imitate submit accepts) and their runs")
    e.add_argument("--json", action="store_true", help="machine-readable output")
    e.set_defaults(func=list_experiments)


def experiment_table() -> list[dict[str, Any]]:
    """Every experiment preset with its methods, run labels, motions and the defaults of a job."""
    from engine.ga import GAConfig
    from engine.jobspec import LIMITS, JobSpec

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
            "defaults": defaults, "limits": {k: list(v) for k, v in LIMITS.items()},
        })
    return out


def _default(cls: type, name: str) -> Any:
    return next(f.default for f in dataclasses.fields(cls) if f.name == name)


def list_experiments(args: argparse.Namespace) -> int:
    table = experiment_table()
    if args.json:
        print_json(table)
        return 0
    from rich.table import Table

    t = Table(title="experiments (imitate submit EXPERIMENT)")
    for c in ("experiment", "runs", "description"):
        t.add_column(c)
    for row in table:
        t.add_row(literal(row["name"]), literal(", ".join(row["runs"])), literal(row["description"]))
    rich_console().print(t)
    return 0


def run(args: argparse.Namespace) -> int:
    from engine.results import NoMatrixError, trajectory

    with open_store(args, readonly=True) as store:
        try:
            out = trajectory(store, args.job, args.motion, generation=args.generation, frames=args.frames,
                             final=args.final)
        except (StoreError, NoMatrixError) as e:
            raise CliError(str(e)) from None
    if args.json:
        print_json(out)
        return 0
    import numpy as np
    from rich.table import Table

    conv = np.degrees(np.asarray(out["converted"]["angles_rad"]))
    t = Table(title=literal(f"job {out['job']} ({out['matrix']['source']}, {out['teacher_robot']} -> "
                            f"{out['student_robot']}): {out['motion']}, {len(out['times_s'])} frames at "
                            f"{out['rate_hz']:g} Hz"))
    for c in ("student joint", "main teacher joint", "converted (deg)", "rms vs ideal (deg)"):
        t.add_column(c, justify="left" if "joint" in c else "right")
    for i, s in enumerate(out["student_joints"]):
        rms = out["rms_deg"][s] if out["rms_deg"] else None
        t.add_row(literal(s), literal(out["teacher_for"][s]),
                  f"{conv[:, i].min():.1f}..{conv[:, i].max():.1f}", fmt(rms, ".2f"))
    rich_console().print(t)
    return 0
