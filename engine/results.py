"""What a job has produced, read from the store: its conversion matrix and a motion converted by it.

**A job's matrix** is defined here once: the result's once the job is done, else the best individual of its
last committed generation (for a done job the two have the same weights: the result is that generation's
best). ``imitate show``, ``imitate export JOB``, ``imitate trajectory`` and therefore the TUI's export and
trajectory screens all take it from :func:`matrix_json` / :func:`job_matrix`.

**The matrix a motion is shown converted by** (:func:`motion_matrix`; ``imitate render JOB``, ``imitate
trajectory`` and through them the TUI): the job's matrix, except for a cross-validation job (``kind = "cv"``),
where a corpus motion is converted by the matrix of the fold that held it out (the fold's GA run never saw
it), so the picture agrees with the job's cross-validation table; ``final`` asks for the fit on all motions
instead. A motion outside the corpus was seen by no run: it gets the all-motions fit (or fold 1's when the
job has none).

:func:`matrix_json` needs neither numpy nor MuJoCo (``imitate show`` stays light); the rest loads them.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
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


@dataclass(frozen=True)
class MotionMatrix:
    """The matrix a motion is converted by (:func:`motion_matrix`) and where it comes from.

    Attributes:
        matrix: the conversion matrix.
        generation: the job's generation it is the best of (a cv job counts its runs' generations on).
        spec: the job's spec (JSON form).
        source: what it is, for a label: ``"result"``, ``"best of generation 12"``, ``"fold 2/5 (held
            out)"``, ``"all motions"``, ...
        fold, folds: the 1-based fold that held the motion out and the job's fold count (None unless cv).
    """

    matrix: ConversionMatrix
    generation: int
    spec: dict[str, Any]
    source: str
    fold: int | None = None
    folds: int | None = None

    def to_json(self) -> dict[str, Any]:
        """``{"source", "fold", "folds", "generation"}`` (what ``--json`` reports say about the matrix)."""
        return {"source": self.source, "fold": self.fold, "folds": self.folds, "generation": self.generation}


def motion_matrix(store: Store, job_id: int, motion: str, final: bool = False,
                  generation: int | None = None) -> MotionMatrix:
    """The matrix ``motion`` is shown converted by (the module docstring's rule).

    ``final``: a cv job's fit on all motions (an error if the job has none); ignored for other jobs.
    ``generation``: that generation's best, for any job (no fold rule). Raises ``StoreError`` for an
    unknown job and :class:`NoMatrixError` when the matrix asked for does not exist (yet)."""
    from db.views import read_job
    from engine.cv import is_cv

    view = read_job(store, job_id)
    spec = view["spec"]
    if generation is not None or not is_cv(spec):
        matrix, gen, _ = job_matrix(store, job_id, generation)
        found = matrix_json(view)
        source = (f"best of generation {gen}" if generation is not None or found is None else found[1])
        return MotionMatrix(matrix, gen, spec, source)
    return _cv_matrix(store, job_id, view, motion, final)


def _cv_matrix(store: Store, job_id: int, view: Mapping[str, Any], motion: str, final: bool
               ) -> MotionMatrix:
    from engine.cv import CvSpec
    from motions.matrix import ConversionMatrix

    cv = CvSpec.from_json(view["spec"], where=f"job {job_id}")
    held = cv.held_out()
    n, T = len(held), cv.run_generations
    done_gen = int(view["generation"])
    if final or motion not in cv.motions:
        if not cv.final:
            if final:
                raise NoMatrixError(f"job {job_id} has no fit on all motions (final = false): leave out "
                                    f"--final to see each motion converted by its fold's matrix")
            fold = 0  # a motion outside the corpus: no fold saw it
        else:
            last = n * T + T - 1
            if done_gen < last:
                raise NoMatrixError(f"job {job_id}'s fit on all motions is not done yet (the job is at "
                                    f"generation {done_gen} of {last}); leave out --final to see the folds")
            return MotionMatrix(_best_matrix(store, job_id, last, ConversionMatrix), last, dict(view["spec"]),
                                "all motions" if final else f"all motions ({motion} is not in the corpus)")
    else:
        fold = next(i for i, h in enumerate(held) if motion in h)
    first, last = fold * T, fold * T + T - 1
    if done_gen < first:
        raise NoMatrixError(f"job {job_id}: {motion} is held out by fold {fold + 1}/{n}, which has not "
                            f"started (the job is at generation {done_gen}; the fold starts at {first})")
    gen = min(done_gen, last)
    source = f"fold {fold + 1}/{n} " + ("(held out)" if motion in cv.motions else
                                         f"({motion} is not in the corpus)")
    if gen < last:
        source += f", best of its generation {gen - first} so far"
    return MotionMatrix(_best_matrix(store, job_id, gen, ConversionMatrix), gen, dict(view["spec"]), source,
                        fold + 1, n)


def _best_matrix(store: Store, job_id: int, generation: int, cls: Any) -> ConversionMatrix:
    row = store.best(job_id, generation)
    if row is None:
        raise NoMatrixError(f"job {job_id} has no best individual for generation {generation}")
    matrix: ConversionMatrix = cls.from_json(json.loads(row["matrix"]),
                                             where=f"job {job_id} generation {generation}")
    return matrix


def trajectory(store: Store, job_id: int, motion: str, generation: int | None = None,
               frames: int | None = None,
               source: MotionSource | None = None, final: bool = False) -> dict[str, Any]:
    """A motion converted by a job's matrix, on one time base with the teacher motion and the ideal imitation.

    The teacher motion is resampled to ``frames`` (default: the job's, as the GA saw it) and the ideal onto
    the teacher's frames, exactly as a run builds its training examples
    (``engine.objectives.Problem.example``); the converted motion is the matrix applied to the teacher motion
    (``motions.matrix``; the matrix of :func:`motion_matrix`: for a cv job the held-out fold's unless
    ``final``), the RMS error per student joint that of ``engine.metrics``. Angles in radians. Returns the
    JSON that ``imitate trajectory --json`` prints (``cli/trajectory_cmd.py`` documents its keys). Raises
    ``ValueError`` for ``frames`` < 2.
    """
    import numpy as np

    import robots
    from engine.metrics import rms_error_deg
    from engine.objectives import Problem
    from motions.io import job_motion
    from motions.motion import Motion

    chosen = motion_matrix(store, job_id, motion, final=final, generation=generation)
    matrix, gen, spec = chosen.matrix, chosen.generation, chosen.spec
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
    example = problem.example(motion, teacher, ideal_motion)
    sj, tj = matrix.student_joints, matrix.teacher_joints
    conv = matrix.apply(teacher).select(sj)
    ideal = example.ideal
    dominant = np.argmax(np.abs(matrix.weights), axis=1)
    return {
        "job": job_id,
        "motion": motion,
        "generation": gen,
        "matrix": chosen.to_json(),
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
