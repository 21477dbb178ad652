"""A job: everything that defines one GA run, as one frozen value (stored as JSON, written as TOML).

The same job with the same seed gives the same matrix, bit for bit, also after a crash and resume.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

from engine.contract import (
    BALANCES,
    FALL_FRACTION,
    METHODS,
    MULTI_MODES,
    SETTLE_S,
    JobSpecError,
    sim_problems,
)
from engine.ga import GAConfig

POPULATION_MAX = 1_000_000
"""Largest population any job may have; :func:`population_limit` is usually lower (memory)."""
LIMITS: dict[str, tuple[int, int]] = {"generations": (1, 100_000), "stability_generations": (1, 100_000),
                                      "population": (2, POPULATION_MAX)}
"""The ranges (inclusive) of a job's numbers that a user types: the one table the CLI, job files and the
TUI's submit form (through ``imitate experiments --json``) check against."""
MEMORY_FRACTION = 0.5
"""Share of this machine's physical memory one job's population may take (:func:`population_limit`)."""


@dataclass(frozen=True)
class SimSettings:
    """Stability-check settings (see engine.sim.SimConfig; their valid ranges are engine.contract's)."""

    timestep_s: float | None = None  # None: the model's own timestep
    fall_fraction: float = FALL_FRACTION
    settle_s: float = SETTLE_S

    def __post_init__(self) -> None:
        problems = sim_problems(self.timestep_s, self.fall_fraction, self.settle_s)
        if problems:
            raise JobSpecError(f"sim.{problems[0]}")


PRIORS: tuple[str, ...] = ("naive", "zero")
STABILITY_SCORES: tuple[str, ...] = ("mean", "worst")
OPTIMIZERS: tuple[str, ...] = ("ga", "cma")
INITS: tuple[str, ...] = ("uniform", "seeded")
MAX_PERTURBATIONS = 16
"""Bound of the robustness option's K: each perturbed robot is a simulator with its own thread pool, and a
generation costs K times the nominal simulation."""
DEFAULT_PRIOR_WEIGHTS: tuple[float, ...] = (0.0, 0.001, 0.003, 0.01, 0.03, 0.1, 0.3, 1.0)


@dataclass(frozen=True)
class ObjectiveSettings:
    """The similarity options and how stability is scored; the defaults are the paper's objective.

    See engine.objectives for the formula ``J = E + μ E_still + λ F ‖W − W_prior‖²``.

    Attributes:
        prior: ``naive`` (the joint-for-joint copy) or ``zero``: the matrix ``W_prior`` pulled toward.
        prior_weight: ``λ >= 0``; 0 is off.
        prior_cv: choose ``λ`` among ``prior_weights`` by leave-one-motion-out cross-validation over the
            training motions (closed-form fits; needs 2 or more training motions); ``prior_weight`` is
            ignored.
        stationary_weight: ``μ >= 0``, the stationary-joint penalty; 0 is off.
        stationary_threshold_deg: a joint keeps still in an ideal if its range there is at most this (deg).
        stability: ``mean`` or ``worst``: how the stability fitness combines the stability motions' times to
            fall (each a fraction of its episode).
        robustness: ``K >= 0``: simulate each individual under K perturbations of the robot and the floor
            (engine.perturb.perturbation_set of the job's seed: servo gain, friction, masses, slopes, a
            push) and score the worst over them and the nominal robot; 0 is off
            (the nominal robot only). A perturbation whose nominal run already fell is not run.
        balance: ``time`` (the paper: time to fall) or ``margin`` (time to fall for falls, the minimum
            support margin for stands; engine.balance_fitness).
        margin_scale_m: the margin (m) that scores a standing motion ``1 + (1 + tanh 1) / 2``.
        balance_weight: the knob trading balance against similarity in the mixed method:
            ``similarity x (balance / top)^balance_weight`` (1: the paper's product; 0: similarity alone).
        robust_quantile: with robustness, each motion's score over the nominal and perturbed robots is
            their lower ``robust_quantile`` (0: the worst).
        speed_penalty: subtracted from the balance score per unit fraction of frame intervals over the
            servo speed (0: off).
        collision_penalty: subtracted from the balance score per unit fraction of frames in which the
            converted motion makes two of the robot's bodies collide (kinematic replay, engine.feasibility;
            the robot's artefact pairs not counted; 0: off).
    """

    prior: str = "naive"
    prior_weight: float = 0.0
    prior_cv: bool = False
    prior_weights: tuple[float, ...] = DEFAULT_PRIOR_WEIGHTS
    stationary_weight: float = 0.0
    stationary_threshold_deg: float = 0.5
    stability: str = "mean"
    robustness: int = 0
    balance: str = "time"
    margin_scale_m: float = 0.01
    balance_weight: float = 1.0
    robust_quantile: float = 0.0
    speed_penalty: float = 0.0
    collision_penalty: float = 0.0

    def __post_init__(self) -> None:
        """Validate every field at once (raises ``JobSpecError`` listing each problem).

        One function (C901 12): a flat list of independent checks, one or two per field, collected
        so that one error names every problem; split, the pieces would only pass the list along."""
        object.__setattr__(self, "prior_weights", tuple(float(w) for w in self.prior_weights))
        problems = []
        if self.prior not in PRIORS:
            problems.append(f"objective.prior must be one of {', '.join(PRIORS)}, got {self.prior!r}")
        for name in ("prior_weight", "stationary_weight", "stationary_threshold_deg"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v <= 1e6):
                problems.append(f"objective.{name} must be a number in [0, 1e6], got {v!r}")
        if self.prior_cv and not self.prior_weights:
            problems.append("objective.prior_weights must list at least one candidate when prior_cv is on")
        if not all(math.isfinite(w) and 0 <= w <= 1e6 for w in self.prior_weights):
            problems.append("objective.prior_weights must be numbers in [0, 1e6], got "
                            f"{list(self.prior_weights)}")
        if self.stability not in STABILITY_SCORES:
            problems.append(f"objective.stability must be one of {', '.join(STABILITY_SCORES)}, "
                            f"got {self.stability!r}")
        if self.balance not in BALANCES:
            problems.append(f"objective.balance must be one of {', '.join(BALANCES)}, got {self.balance!r}")
        for name, lo, hi in (("margin_scale_m", 1e-6, 1.0), ("balance_weight", 0.0, 100.0),
                             ("robust_quantile", 0.0, 1.0), ("speed_penalty", 0.0, 100.0),
                             ("collision_penalty", 0.0, 100.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
                problems.append(f"objective.{name} must be a number in [{lo:g}, {hi:g}], got {v!r}")
        if not 0 <= self.robustness <= MAX_PERTURBATIONS:
            problems.append(f"objective.robustness must be in [0, {MAX_PERTURBATIONS}] perturbations, "
                            f"got {self.robustness}")
        if problems:
            raise JobSpecError("invalid job: " + "; ".join(problems))

    @property
    def penalised(self) -> bool:
        """Whether the similarity objective differs from the paper's eq. (1)."""
        return self.prior_cv or self.prior_weight > 0 or self.stationary_weight > 0


@dataclass(frozen=True)
class JobSpec:
    """One GA run.

    Attributes:
        experiment: preset name this job came from (or ``"custom"``).
        method: ``similarity``, ``mixed`` (similarity × stability every generation), ``separated``
            (similarity for ``generations``, then stability with similarity breaking ties for
            ``stability_generations``) or ``pareto`` (NSGA-II over similarity and the balance score for
            ``generations``; engine.pareto).
        train, test: library motion names; ``stability``: motions the stability fitness simulates
            (empty: the training motions).
        multi: with several training motions, ``joint`` sums their errors every generation,
            ``sequential`` trains on each in turn (the paper's double learning), switching evenly.
        generations: generations of the similarity (or mixed) phase, generation 0 included.
        frames: frames per motion (the paper: 80 over 5 s).
        optimizer: ``ga`` (the paper's GA, configured by ``ga``) or ``cma`` (CMA-ES from the ``cma`` package,
            population ``ga.population``, genes bounded to ``[ga.gene_low, ga.gene_high]``).
        init: ``uniform`` (the paper: genes uniform in ``[ga.init_low, ga.init_high]``) or ``seeded``
            (around the naive copy and the closed-form optimum; see engine.evolution).
        objective: the similarity options and the stability score (:class:`ObjectiveSettings`).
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
    optimizer: str = "ga"
    init: str = "uniform"
    objective: ObjectiveSettings = field(default_factory=ObjectiveSettings)

    def __post_init__(self) -> None:
        """Validate every field at once (raises ``JobSpecError`` listing each problem).

        One function (C901 23): a flat list of independent checks, one or two per field, collected
        so that one error names every problem; split, the pieces would only pass the list along."""
        problems = []
        if self.method not in METHODS:
            problems.append(f"method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.multi not in MULTI_MODES:
            problems.append(f"multi must be one of {', '.join(MULTI_MODES)}, got {self.multi!r}")
        if not self.train:
            problems.append("train needs at least one motion")
        if not self.teacher_joints or not self.student_joints:
            problems.append("teacher_joints and student_joints must not be empty")
        lo, hi = LIMITS["generations"]
        if not lo <= self.generations <= hi:
            problems.append(f"generations must be in [{lo}, {hi}], got {self.generations}")
        lo, hi = LIMITS["stability_generations"]
        if self.method == "separated" and not lo <= self.stability_generations <= hi:
            problems.append(f"stability_generations must be in [{lo}, {hi}], got "
                            f"{self.stability_generations}")
        if self.multi == "sequential" and self.generations < 2 * len(self.train):
            problems.append("sequential training needs at least 2 generations per training motion")
        if not 0 <= self.seed < 2**63:
            problems.append(f"seed must be in [0, 2^63), got {self.seed}")
        if not 2 <= self.frames <= 10_000:
            problems.append(f"frames must be in [2, 10000], got {self.frames}")
        for name in ("teacher_joints", "student_joints", "train", "test", "stability"):
            seen = list(getattr(self, name))
            twice = sorted({j for j in seen if seen.count(j) > 1})
            if twice:
                problems.append(f"{name} lists {', '.join(map(repr, twice))} more than once")
        for f in dataclasses.fields(self.ga):
            v = getattr(self.ga, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                problems.append(f"ga.{f.name} must be a finite number, got {v}")
        if self.ga.population > LIMITS["population"][1]:
            problems.append(f"ga.population must be <= {LIMITS['population'][1]}, got {self.ga.population}")
        for name in ("timestep_s", "fall_fraction", "settle_s"):
            v = getattr(self.sim, name)
            if isinstance(v, float) and not math.isfinite(v):
                problems.append(f"sim.{name} must be a finite number, got {v}")
        if self.optimizer not in OPTIMIZERS:
            problems.append(f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        if self.method == "pareto" and self.optimizer != "ga":
            problems.append("method 'pareto' (NSGA-II) breeds with the GA: optimizer must be 'ga'")
        if self.init not in INITS:
            problems.append(f"init must be one of {', '.join(INITS)}, got {self.init!r}")
        if self.objective.prior_cv and len(self.train) < 2:
            problems.append("objective.prior_cv needs at least 2 training motions")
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
        return self.method in ("mixed", "separated", "pareto")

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
            raise JobSpecError(f"{where}: unknown key(s) {', '.join(unknown)}; valid keys: "
                               f"{', '.join(sorted(known))}")
        try:
            for key, table in (("ga", GAConfig), ("sim", SimSettings), ("objective", ObjectiveSettings)):
                if key in d:
                    sub = dict(d[key])
                    bad = sorted(set(sub) - {f.name for f in dataclasses.fields(table)})
                    if bad:
                        raise JobSpecError(f"{where}: unknown [{key}] key(s) {', '.join(bad)}; valid: "
                                           f"{', '.join(f.name for f in dataclasses.fields(table))}")
                    d[key] = table(**sub)
            missing = [
                f.name
                for f in dataclasses.fields(cls)
                if f.name not in d
                and f.default is dataclasses.MISSING
                and f.default_factory is dataclasses.MISSING
            ]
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


# ---------------------------------------------------------------------------------------------- resources
def physical_memory_bytes() -> int:
    """This machine's physical memory (bytes), or 0 if the system does not say."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 0


def bytes_per_individual(spec: JobSpec) -> int:
    """Estimated peak memory (bytes) one individual of ``spec``'s population costs while a generation runs.

    float64 arrays: the GA's population, offspring and selection copies (6 x genes); the converted training
    motion and its error temporaries (4 x frames x student joints); and for a simulated job the servo targets
    (3 x frames x student dof) and one rollout segment's states, sensor data and targets
    (``segment_s / timestep`` steps x (state size + sensors + 4 x dof)). Loads the student model.
    """
    import mujoco

    import robots
    from engine.sim import SimConfig

    student = robots.load(spec.student)
    genes = len(spec.student_joints) * (len(spec.teacher_joints) + (1 if spec.use_bias else 0))
    floats = 6 * genes + 4 * spec.frames * len(spec.student_joints)
    if spec.simulates:
        model = student.model()
        nx = int(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS.value))
        dt = spec.sim.timestep_s or float(model.opt.timestep)
        steps = max(1, round(SimConfig().segment_s / dt))
        floats += (
            3 * spec.frames * student.dof
            + steps * (nx + int(model.nsensordata) + 3 + 4 * student.dof)
            + 3 * nx
        )
    return 8 * floats


def population_limit(spec: JobSpec, memory_bytes: int | None = None) -> int:
    """The largest population ``spec`` may have here: :data:`MEMORY_FRACTION` of ``memory_bytes`` (default:
    this machine's physical memory) over :func:`bytes_per_individual`, and at most :data:`POPULATION_MAX`."""
    memory = physical_memory_bytes() if memory_bytes is None else memory_bytes
    if memory <= 0:
        return POPULATION_MAX
    return max(2, min(POPULATION_MAX, int(MEMORY_FRACTION * memory) // bytes_per_individual(spec)))


def check_fits(spec: JobSpec, memory_bytes: int | None = None, where: str = "job") -> None:
    """:class:`JobSpecError` if ``spec``'s population exceeds :func:`population_limit` (a submit checks
    this before it queues anything)."""
    limit = population_limit(spec, memory_bytes)
    if spec.ga.population > limit:
        memory = physical_memory_bytes() if memory_bytes is None else memory_bytes
        need = spec.ga.population * bytes_per_individual(spec)
        raise JobSpecError(f"{where}: ga.population {spec.ga.population} needs about {need / 2**30:.1f} GiB; "
                           f"this machine allows at most {limit} for this job ({MEMORY_FRACTION:.0%} of its "
                           f"{memory / 2**30:.1f} GiB of memory)")
