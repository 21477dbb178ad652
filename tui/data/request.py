"""The submit form's request (validated values, and the ``imitate submit`` command line they make) and
the plan ``imitate submit --dry-run`` makes of it: the jobs it would queue and their expected cost."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from tui.data.errors import DataError
from tui.data.outputs import METHODS


@dataclass(frozen=True)
class JobRequest:
    """The submit form's values, validated before anything is queued."""

    experiment: str
    method: str | None  # None: all of the experiment's methods
    generations: int | None  # None: the experiment's default
    population: int | None
    seed: int
    stability_generations: int | None = None  # the separated method's stability phase; None: the default
    teacher: str | None = None  # the teacher robot; None: the experiment's (the paper's HOAP-2)
    student: str | None = None  # the student robot; None: the experiment's (the paper's KHR-2HV)

    limits: Mapping[str, tuple[int, int]] = field(default_factory=dict, compare=False, hash=False)
    """Inclusive ranges of ``generations``, ``stability_generations`` and ``population`` (``imitate
    experiments --json``: the engine's one table); a number without one is left to ``imitate submit``."""

    def __post_init__(self) -> None:
        problems = []
        if not self.experiment.strip():
            problems.append("choose an experiment")
        if self.method is not None and self.method not in METHODS:
            problems.append(f"method must be one of {', '.join(METHODS)} (or all), got {self.method!r}")
        for key, value, name in (("generations", self.generations, "generations"),
                                 ("stability_generations", self.stability_generations,
                                  "stability generations"),
                                 ("population", self.population, "population")):
            if value is not None and key in self.limits:
                lo, hi = self.limits[key]
                if not lo <= value <= hi:
                    problems.append(f"{name} must be in [{lo}, {hi}], got {value}")
        if not 0 <= self.seed < 2**63:
            problems.append(f"seed must be in [0, 2^63), got {self.seed}")
        if problems:
            raise DataError("; ".join(problems))

    def cli_args(self, dry_run: bool = False) -> list[str]:
        """Arguments of ``imitate submit`` for this request (``--dry-run``: plan it, queue nothing)."""
        args = ["submit", self.experiment]
        if self.method:
            args += ["--method", self.method]
        if self.generations is not None:
            args += ["--generations", str(self.generations)]
        if self.stability_generations is not None:
            args += ["--stability-generations", str(self.stability_generations)]
        if self.population is not None:
            args += ["--population", str(self.population)]
        if self.teacher is not None:
            args += ["--teacher", self.teacher]
        if self.student is not None:
            args += ["--student", self.student]
        return [*args, "--seed", str(self.seed), *(["--dry-run"] if dry_run else [])]


@dataclass(frozen=True)
class PlannedJob:
    """One job ``imitate submit`` would queue: its run, size and expected cost (an upper bound)."""

    experiment: str
    label: str
    generations: int  # in all, stability phase included
    population: int
    episodes: int  # stability episodes simulated
    expected_s: float

    @property
    def name(self) -> str:
        return f"{self.experiment}/{self.label}"


@dataclass(frozen=True)
class Plan:
    """What a request would queue (``imitate submit --dry-run --json``) and its expected computing time
    (s)."""

    request: JobRequest
    jobs: tuple[PlannedJob, ...]
    expected_s: float

    @classmethod
    def from_json(cls, request: JobRequest, d: Mapping[str, Any]) -> Plan:
        try:
            jobs = tuple(PlannedJob(experiment=str(j["experiment"]), label=str(j["label"]),
                                    generations=int(j["generations"]), population=int(j["population"]),
                                    episodes=int(j["episodes"]), expected_s=float(j["expected_s"]))
                         for j in d["jobs"])
            return cls(request=request, jobs=jobs, expected_s=float(d["expected_s"]))
        except (KeyError, TypeError, ValueError) as e:
            raise DataError(f"imitate submit --dry-run printed an unexpected plan: {e}") from None
