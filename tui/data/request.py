"""The submit form's request: validated values, and the ``imitate submit`` command line they make."""

from __future__ import annotations

from dataclasses import dataclass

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

    def __post_init__(self) -> None:
        problems = []
        if not self.experiment.strip():
            problems.append("choose an experiment")
        if self.method is not None and self.method not in METHODS:
            problems.append(f"method must be one of {', '.join(METHODS)} (or all), got {self.method!r}")
        if self.generations is not None and not 1 <= self.generations <= 100_000:
            problems.append(f"generations must be in [1, 100000], got {self.generations}")
        if self.population is not None and not 2 <= self.population <= 100_000:
            problems.append(f"population must be in [2, 100000], got {self.population}")
        if not 0 <= self.seed < 2**63:
            problems.append(f"seed must be in [0, 2^63), got {self.seed}")
        if problems:
            raise DataError("; ".join(problems))

    def cli_args(self) -> list[str]:
        """Arguments of ``imitate submit`` for this request."""
        args = ["submit", self.experiment]
        if self.method:
            args += ["--method", self.method]
        if self.generations is not None:
            args += ["--generations", str(self.generations)]
        if self.population is not None:
            args += ["--population", str(self.population)]
        return [*args, "--seed", str(self.seed)]

