"""What the TUI knows of a job: its summary row, detail, generations, best matrix and log lines.

Each value is built from the JSON shapes of :mod:`db.views` (``imitate jobs/show/logs --json``), whichever
source read it. Units: concordance in percent, times in seconds (Unix seconds for timestamps), angles in
radians.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from db.views import DEFAULT_PAIR, ENDED
from tui.data.errors import DataError


def _f(v: Any) -> float | None:
    return None if v is None else float(v)


@dataclass(frozen=True)
class JobSummary:
    """One row of the jobs table (``imitate jobs --json``); ``generation`` is the last committed one."""

    id: int
    experiment: str
    method: str
    label: str
    status: str
    requested: str | None
    generation: int
    generations: int
    best_concordance: float | None  # % on the training motions, best individual of the last generation
    test_concordance: float | None  # %
    time_to_fall_s: float | None
    eta_s: float | None
    created_at: float | None
    started_at: float | None
    finished_at: float | None
    worker: str | None
    error: str | None
    stands: bool | None = None  # the time to fall is the whole episode: it never fell (None: not simulated)
    teacher: str = DEFAULT_PAIR["teacher"]  # the robots: the teacher motion's and the student's
    student: str = DEFAULT_PAIR["student"]

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> JobSummary:
        return cls(
            id=int(d["id"]), experiment=str(d["experiment"]), method=str(d["method"]),
            label=str(d.get("label") or ""),
            status=str(d["status"]), requested=d.get("requested"), generation=int(d["generation"]),
            generations=int(d["generations"]), best_concordance=_f(d.get("best_concordance")),
            test_concordance=_f(d.get("test_concordance")), time_to_fall_s=_f(d.get("time_to_fall_s")),
            eta_s=_f(d.get("eta_s")), created_at=_f(d.get("created_at")), started_at=_f(d.get("started_at")),
            finished_at=_f(d.get("finished_at")), worker=d.get("worker"), error=d.get("error"),
            stands=None if d.get("stands") is None else bool(d["stands"]),
            teacher=str(d.get("teacher") or DEFAULT_PAIR["teacher"]),
            student=str(d.get("student") or DEFAULT_PAIR["student"]),
        )

    @property
    def name(self) -> str:
        """``experiment/label`` (the label is the method unless the experiment names its runs)."""
        return f"{self.experiment}/{self.label or self.method}"

    @property
    def pair(self) -> str:
        """``teacher→student``, the robots of the job."""
        return f"{self.teacher}→{self.student}"

    @property
    def paper_pair(self) -> bool:
        """Whether the job converts the paper's pair (HOAP-2 → KHR-2HV)."""
        return (self.teacher, self.student) == (DEFAULT_PAIR["teacher"], DEFAULT_PAIR["student"])

    @property
    def done_generations(self) -> int:
        """Generations committed so far (generation numbers start at 0)."""
        return self.generation + 1

    @property
    def ended(self) -> bool:
        return self.status in ENDED


@dataclass(frozen=True)
class Generation:
    """One generation's record: fitness statistics, concordance (%), time to fall (s), wall time (s)."""

    generation: int
    phase: str
    training: str
    best_fitness: float | None
    mean_fitness: float | None
    std_fitness: float | None
    min_fitness: float | None
    train_concordance: float | None
    test_concordance: float | None
    best_sse: float | None
    stability: float | None
    time_to_fall_s: float | None
    wall_s: float | None
    front: str | None = None  # the pareto method's first front (JSON, engine.pareto.front_json)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Generation:
        return cls(
            generation=int(d["generation"]), phase=str(d.get("phase") or ""),
            training=str(d.get("training") or ""),
            **{k: _f(d.get(k)) for k in ("best_fitness", "mean_fitness", "std_fitness", "min_fitness",
                                         "train_concordance", "test_concordance", "best_sse", "stability",
                                         "time_to_fall_s", "wall_s")},
            front=None if d.get("front") is None else str(d["front"]),
        )


@dataclass(frozen=True)
class Matrix:
    """A conversion matrix: ``weights[s][t]`` maps teacher joint ``t`` to student joint ``s``
    (angles relative to home, radians per radian)."""

    teacher: str
    student: str
    teacher_joints: tuple[str, ...]
    student_joints: tuple[str, ...]
    weights: tuple[tuple[float, ...], ...]  # (n_student, n_teacher)

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Matrix:
        """Parse the ``imitate-conversion-matrix`` JSON form (see motions/matrix.py)."""
        try:
            t, s = d["teacher"], d["student"]
            w = tuple(tuple(float(x) for x in row) for row in d["weights"])
            m = cls(teacher=str(t["robot"]), student=str(s["robot"]), teacher_joints=tuple(t["joints"]),
                    student_joints=tuple(s["joints"]), weights=w)
        except (KeyError, TypeError, ValueError) as e:
            raise DataError(f"malformed conversion matrix: {e}") from None
        if len(w) != len(m.student_joints) or any(len(r) != len(m.teacher_joints) for r in w):
            raise DataError(f"malformed conversion matrix: weights are not {len(m.student_joints)} x "
                            f"{len(m.teacher_joints)} (student x teacher)")
        return m


@dataclass(frozen=True)
class Best:
    """The best individual of the last committed generation."""

    generation: int
    concordance: float | None
    test_concordance: float | None
    fitness: float | None
    time_to_fall_s: float | None
    matrix: Matrix

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Best:
        return cls(generation=int(d["generation"]), concordance=_f(d.get("concordance")),
                   test_concordance=_f(d.get("test_concordance")), fitness=_f(d.get("fitness")),
                   time_to_fall_s=_f(d.get("time_to_fall_s")), matrix=Matrix.from_json(d["matrix"]))


@dataclass(frozen=True)
class JobDetail:
    """One job (``imitate show JOB --json --history``): summary, spec, best individual, result, history."""

    summary: JobSummary
    spec: dict[str, Any]
    best: Best | None
    result: dict[str, Any] | None
    history: tuple[Generation, ...]

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> JobDetail:
        best = d.get("best") or {}
        spec = d.get("spec") or {}
        summary = JobSummary.from_json({
            **{k: spec.get(k) for k in DEFAULT_PAIR if isinstance(spec, dict)},
            **d,
            # db.views.headline: the result's numbers once done, the best individual's before
            **(d.get("headline") or {
                "best_concordance": best.get("concordance"),
                "test_concordance": best.get("test_concordance"),
                "time_to_fall_s": best.get("time_to_fall_s"),
                "stands": None,
            }),
        })
        return cls(summary=summary, spec=dict(d.get("spec") or {}),
                   best=None if d.get("best") is None else Best.from_json(d["best"]),
                   result=d.get("result"),
                   history=tuple(Generation.from_json(g) for g in d.get("history") or ()))

    @property
    def matrix(self) -> tuple[Matrix, str] | None:
        """The job's conversion matrix and which it is: the result's once done (``"result"``), else the best
        individual's of the last committed generation (``"best of generation N"``); None before generation 0.

        The same rule as ``engine.results.matrix_json`` (which the TUI cannot import; a test pins the two
        together on one database)."""
        result = self.result
        if isinstance(result, Mapping) and result.get("matrix"):
            return Matrix.from_json(result["matrix"]), "result"
        if self.best is not None:
            return self.best.matrix, f"best of generation {self.best.generation}"
        return None

    @property
    def motions(self) -> tuple[str, ...]:
        """The job's motions: training, then test, then stability-only ones, without repeats."""
        s = self.spec
        return tuple(dict.fromkeys([*s.get("train", ()), *s.get("test", ()), *s.get("stability", ())]))

    @property
    def wall_s(self) -> float | None:
        """Computing time so far: the sum of the generations' wall times (None before the first one)."""
        return sum(g.wall_s or 0.0 for g in self.history) if self.history else None


@dataclass(frozen=True)
class Event:
    """One line of a job's log."""

    id: int
    at: float
    level: str
    message: str

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Event:
        return cls(id=int(d["id"]), at=float(d["at"]), level=str(d["level"]), message=str(d["message"]))

