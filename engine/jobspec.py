"""A job: everything that defines one GA run, as one frozen value (stored as JSON, written as TOML).

The same job with the same seed gives the same matrix, bit for bit, also after a crash and resume.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any, Literal

from engine.ga import GAConfig

Method = Literal["similarity", "mixed", "separated"]
Multi = Literal["joint", "sequential"]
METHODS: tuple[str, ...] = ("similarity", "mixed", "separated")
MULTI_MODES: tuple[str, ...] = ("joint", "sequential")


class JobSpecError(ValueError):
    """A job specification that is incomplete or has a value out of range; the message says which."""


@dataclass(frozen=True)
class SimSettings:
    """Stability-check settings (see engine.sim.SimConfig)."""

    timestep_s: float | None = None  # None: the model's own timestep
    fall_fraction: float = 0.6
    settle_s: float = 1.0

    def __post_init__(self) -> None:
        if not 0.0 < self.fall_fraction < 1.0:
            raise JobSpecError(f"sim.fall_fraction must be in (0, 1), got {self.fall_fraction}")
        if self.timestep_s is not None and not 0.0001 <= self.timestep_s <= 0.01:
            raise JobSpecError(f"sim.timestep_s must be in [0.0001, 0.01] s, got {self.timestep_s}")
        if not 0.0 <= self.settle_s <= 10.0:
            raise JobSpecError(f"sim.settle_s must be in [0, 10] s, got {self.settle_s}")


@dataclass(frozen=True)
class JobSpec:
    """One GA run.

    Attributes:
        experiment: preset name this job came from (or ``"custom"``).
        method: ``similarity``, ``mixed`` (similarity × stability every generation) or ``separated``
            (similarity for ``generations``, then stability with similarity breaking ties for
            ``stability_generations``).
        train, test: library motion names; ``stability``: motions the stability fitness simulates
            (empty: the training motions).
        multi: with several training motions, ``joint`` sums their errors every generation,
            ``sequential`` trains on each in turn (the paper's double learning), switching evenly.
        generations: generations of the similarity (or mixed) phase, generation 0 included.
        frames: frames per motion (the paper: 80 over 5 s).
    """

    experiment: str
    method: str
    train: tuple[str, ...]
    test: tuple[str, ...]
    teacher_joints: tuple[str, ...]
    student_joints: tuple[str, ...]
    stability: tuple[str, ...] = ()
    teacher: str = "hoap2"
    student: str = "khr2hv"
    multi: str = "joint"
    generations: int = 500
    stability_generations: int = 50
    seed: int = 0
    use_bias: bool = False
    frames: int = 80
    ga: GAConfig = field(default_factory=GAConfig)
    sim: SimSettings = field(default_factory=SimSettings)
    label: str = ""

    def __post_init__(self) -> None:
        problems = []
        if self.method not in METHODS:
            problems.append(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.multi not in MULTI_MODES:
            problems.append(f"multi must be one of {', '.join(MULTI_MODES)}, got {self.multi!r}")
        if not self.train:
            problems.append("train needs at least one motion")
        if not self.teacher_joints or not self.student_joints:
            problems.append("teacher_joints and student_joints must not be empty")
        if not 1 <= self.generations <= 100_000:
            problems.append(f"generations must be in [1, 100000], got {self.generations}")
        if self.method == "separated" and not 1 <= self.stability_generations <= 100_000:
            problems.append(f"stability_generations must be in [1, 100000], got {self.stability_generations}")
        if self.multi == "sequential" and self.generations < 2 * len(self.train):
            problems.append("sequential training needs at least 2 generations per training motion")
        if not 0 <= self.seed < 2**63:
            problems.append(f"seed must be in [0, 2^63), got {self.seed}")
        if not 2 <= self.frames <= 10_000:
            problems.append(f"frames must be in [2, 10000], got {self.frames}")
        if problems:
            raise JobSpecError("invalid job: " + "; ".join(problems))
        for name in ("train", "test", "stability", "teacher_joints", "student_joints"):
            object.__setattr__(self, name, tuple(getattr(self, name)))

    # ------------------------------------------------------------------ derived
    @property
    def stability_motions(self) -> tuple[str, ...]:
        return self.stability or self.train

    @property
    def simulates(self) -> bool:
        return self.method in ("mixed", "separated")

    @property
    def total_generations(self) -> int:
        """Number of generation rows the run records (generation 0 .. total-1)."""
        return self.generations + (self.stability_generations if self.method == "separated" else 0)

    def with_(self, **changes: Any) -> JobSpec:
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ JSON
    def to_json(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        for k in ("train", "test", "stability", "teacher_joints", "student_joints"):
            d[k] = list(d[k])
        return d

    def dumps(self) -> str:
        return json.dumps(self.to_json(), sort_keys=True)

    @classmethod
    def from_json(cls, d: dict[str, Any], where: str = "job") -> JobSpec:
        """Build from the JSON/TOML form; unknown keys and bad values are errors naming ``where``."""
        d = dict(d)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(d) - known)
        if unknown:
            raise JobSpecError(f"{where}: unknown key(s) {', '.join(unknown)}; valid keys: {', '.join(sorted(known))}")
        try:
            for key, table in (("ga", GAConfig), ("sim", SimSettings)):
                if key in d:
                    sub = dict(d[key])
                    bad = sorted(set(sub) - {f.name for f in dataclasses.fields(table)})
                    if bad:
                        raise JobSpecError(f"{where}: unknown [{key}] key(s) {', '.join(bad)}; valid: "
                                           f"{', '.join(f.name for f in dataclasses.fields(table))}")
                    d[key] = table(**sub)
            missing = [f.name for f in dataclasses.fields(cls) if f.name not in d and f.default is dataclasses.MISSING
                       and f.default_factory is dataclasses.MISSING]
            if missing:
                raise JobSpecError(f"{where}: missing key(s) {', '.join(missing)}")
            return cls(**d)
        except JobSpecError:
            raise
        except (TypeError, ValueError) as e:
            raise JobSpecError(f"{where}: {e}") from None

    @classmethod
    def loads(cls, s: str) -> JobSpec:
        return cls.from_json(json.loads(s))
