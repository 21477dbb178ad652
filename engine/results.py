"""What a job has produced, read from the store: its conversion matrix and a motion converted by it.

**A job's matrix** is defined here once: the result's once the job is done, else the best individual of its
last committed generation (for a done job the two have the same weights: the result is that generation's
best). ``imitate show``, ``imitate export JOB``, ``imitate trajectory`` and therefore the TUI's export and
trajectory screens all take it from :func:`matrix_json` / :func:`job_matrix`.

:func:`matrix_json` needs neither numpy nor MuJoCo (``imitate show`` stays light); the rest loads them.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from db import Store
    from engine.evolution import MotionSource
    from motions.matrix import ConversionMatrix


class NoMatrixError(ValueError):
    """A job that has no conversion matrix (yet, or at the generation asked for); the message says which."""


def matrix_json(view: Mapping[str, Any]) -> tuple[dict[str, Any], str] | None:
    """The conversion matrix (its JSON form) of a job's detail view (``db.views.read_job``) and which it is,
    ``"result"`` or ``"best of generation N"``; None before the job's first committed generation."""
    result, best = view.get("result"), view.get("best")
    if result is not None and result.get("matrix"):
        return result["matrix"], "result"
    if best is not None and best.get("matrix"):
        return best["matrix"], f"best of generation {best['generation']}"
    return None


def job_matrix(store: Store, job_id: int, generation: int | None = None
               ) -> tuple[ConversionMatrix, int, dict[str, Any]]:
    """A job's conversion matrix, the generation it comes from and the job's spec (JSON form).

    ``generation`` None: the job's matrix (see the module docstring); else the best individual of that
    generation. Raises ``StoreError`` for an unknown job and :class:`NoMatrixError` if there is no matrix.
    """
    from db.views import read_job
    from motions.matrix import ConversionMatrix

    view = read_job(store, job_id)
    if generation is None:
        found = matrix_json(view)
        if found is None:
            raise NoMatrixError(f"job {job_id} has no committed generation yet, so no matrix (it is "
                                f"{view['status']}; wait for generation 0)")
        data = found[0]
        gen = int(data.get("meta", {}).get("generation", view["generation"]))
    else:
        row = store.best(job_id, generation)
        if row is None:
            raise NoMatrixError(f"job {job_id} has no best individual for generation {generation} "
                                f"(its generations are 0..{view['generation']})")
        data, gen = json.loads(row["matrix"]), generation
    return ConversionMatrix.from_json(data, where=f"job {job_id} generation {gen}"), gen, view["spec"]


def trajectory(store: Store, job_id: int, motion: str, generation: int | None = None,
               frames: int | None = None,
               source: MotionSource | None = None) -> dict[str, Any]:
    """A motion converted by a job's matrix, on one time base with the teacher motion and the ideal imitation.

    The teacher motion is resampled to ``frames`` (default: the job's, as the GA saw it) and the ideal onto
    the teacher's frames, exactly as a run pairs them (``engine.objectives.Problem.pair``); the converted
    motion is the matrix applied to the teacher motion (``motions.matrix``), the RMS error per student joint
    that of ``engine.metrics``. Angles in radians. Returns the JSON that ``imitate trajectory --json``
    prints (``cli/trajectory_cmd.py`` documents its keys). Raises ``ValueError`` for ``frames`` < 2.
    """
    import numpy as np

    import robots
    from engine.metrics import rms_error_deg
    from engine.objectives import Problem
    from motions.io import job_motion
    from motions.motion import Motion

    matrix, gen, spec = job_matrix(store, job_id, generation)
    n = int(frames if frames is not None else spec.get("frames", 80))
    if n < 2:
        raise ValueError(f"--frames must be at least 2, got {n}")
    src = source or job_motion
    problem = Problem(robots.load(matrix.teacher), robots.load(matrix.student), matrix.teacher_joints,
                      matrix.student_joints)
    teacher = src(motion, matrix.teacher).resample_frames(n)
    try:
        ideal_motion: Motion | None = src(motion, matrix.student)
    except LookupError:
        ideal_motion = None  # a motion to convert may have no hand-made imitation (e.g. the kick)
    pair = problem.pair(motion, teacher, ideal_motion)
    sj, tj = matrix.student_joints, matrix.teacher_joints
    conv = matrix.apply(teacher).select(sj)
    ideal = pair.ideal
    dominant = np.argmax(np.abs(matrix.weights), axis=1)
    return {
        "job": job_id,
        "motion": motion,
        "generation": gen,
        "teacher_robot": matrix.teacher,
        "student_robot": matrix.student,
        "rate_hz": teacher.rate_hz,
        "times_s": teacher.times_s.tolist(),
        "student_joints": list(sj),
        "teacher": _series(tj, teacher.select(tj, problem.teacher)),
        "ideal": None if ideal is None else _series(sj, ideal),
        "converted": _series(sj, conv),
        "teacher_for": {s: tj[int(k)] for s, k in zip(sj, dominant, strict=True)},
        "rms_deg": None if ideal is None else {
            s: rms_error_deg(ideal[:, i], conv[:, i]) for i, s in enumerate(sj)
        },
    }


def _series(joints: tuple[str, ...], angles_rad: Any) -> dict[str, Any]:
    import numpy as np

    return {"joints": list(joints), "angles_rad": np.asarray(angles_rad, dtype=float).tolist()}
