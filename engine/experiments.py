"""The paper's three experiments as presets: each expands to the job specs of its runs.

- ``stable``: the arm training motion, 4 + 4 joints; all three methods.
- ``unstable``: knee_bend_twist for training, the kick converted and simulated; similarity vs separated.
- ``double``: two arm training motions (sequential, as in the paper, and joint), similarity only, scored on
  the arm test motion, against the single-motion result.

The joints an experiment uses are those the library records for its training motion, so the preset and
the motion data cannot disagree.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from engine.contract import METHODS, JobSpecError, check_pair

if TYPE_CHECKING:  # the presets' names load without numpy (the CLI's parser lists them)
    from engine.ga import GAConfig
    from engine.jobspec import JobSpec, SimSettings


@dataclass(frozen=True)
class RunPreset:
    """One run of an experiment, before the user's overrides."""

    label: str
    method: str
    train: tuple[str, ...]
    multi: str = "joint"


@dataclass(frozen=True)
class Experiment:
    name: str
    description: str
    train_motion: str  # whose recorded joints the experiment uses
    test: tuple[str, ...]
    stability: tuple[str, ...]
    runs: tuple[RunPreset, ...]


PRESET_TIMESTEP_S = 0.005
"""Physics step of the presets' stability checks: 5 ms, at which every KHR-2HV realism gate still holds
(tests/test_gates_khr2hv.py runs them at 2 and 5 ms) and 2.5 times faster than the model's 2 ms, so the mixed
method at the paper's scale fits in minutes. ``imitate run --timestep 0.002`` checks at 2 ms."""

ARM_TRAIN = "arm_raise_rotate"
ARM_TRAIN_2 = "arm_wave_cross"
ARM_TEST = "arm_test_reach"
KNEE_TRAIN = "knee_bend_twist"
KICK = "kick"

EXPERIMENTS: dict[str, Experiment] = {
    "stable": Experiment(
        name="stable",
        description="arms raise and rotate (4 + 4 joints); similarity vs mixed vs separated",
        train_motion=ARM_TRAIN,
        test=(ARM_TEST,),
        stability=(ARM_TRAIN,),
        runs=(
            RunPreset("similarity", "similarity", (ARM_TRAIN,)),
            RunPreset("mixed", "mixed", (ARM_TRAIN,)),
            RunPreset("separated", "separated", (ARM_TRAIN,)),
        ),
    ),
    "unstable": Experiment(
        name="unstable",
        description="knee bend and twist for training (7 + 8 joints), the kick converted and simulated",
        train_motion=KNEE_TRAIN,
        test=(KICK,),
        stability=(KNEE_TRAIN, KICK),
        runs=(
            RunPreset("similarity", "similarity", (KNEE_TRAIN,)),
            RunPreset("separated", "separated", (KNEE_TRAIN,)),
        ),
    ),
    "double": Experiment(
        name="double",
        description="two arm training motions (similarity only), scored on the arm test motion vs one motion",
        train_motion=ARM_TRAIN,
        test=(ARM_TEST,),
        stability=(ARM_TRAIN,),
        runs=(
            RunPreset("double-sequential", "similarity", (ARM_TRAIN, ARM_TRAIN_2), multi="sequential"),
            RunPreset("double-joint", "similarity", (ARM_TRAIN, ARM_TRAIN_2), multi="joint"),
            RunPreset("single", "similarity", (ARM_TRAIN,)),
        ),
    ),
}


def names() -> tuple[str, ...]:
    return tuple(EXPERIMENTS)


def get(name: str) -> Experiment:
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise JobSpecError(f"unknown experiment {name!r}; valid experiments: "
                           f"{', '.join(EXPERIMENTS)}") from None


def _joints(motion: str, teacher: str, student: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The teacher's and the student's joints of an experiment whose training motion is ``motion``: for the
    paper's pair those the library records; for another robot those that move in its retargeted version of
    the motion (:func:`motions.library.moving_joints`)."""
    from motions import library

    return library.moving_joints((motion,), teacher), library.moving_joints((motion,), student)


def _ga_config(ga_overrides: dict[str, Any] | None, population: int | None) -> GAConfig:
    """The GA settings of a preset's job: the defaults, then ``ga_overrides``, then ``population``; a bad
    value is a :class:`JobSpecError`."""
    from engine.ga import GAConfig

    ga_kw = dict(ga_overrides or {})
    if population is not None:
        ga_kw["population"] = population
    try:
        return GAConfig(**ga_kw)
    except (TypeError, ValueError) as e:
        raise JobSpecError(str(e)) from None


def jobs(
    name: str,
    method: str | None = None,
    generations: int | None = None,
    stability_generations: int | None = None,
    population: int | None = None,
    seed: int = 0,
    ga_overrides: dict[str, Any] | None = None,
    sim: SimSettings | None = None,
    teacher: str = "hoap2",
    student: str = "khr2hv",
) -> list[JobSpec]:
    """The job specs of an experiment's runs, with the user's overrides (``method`` keeps only that method's
    runs), for the pair ``teacher`` -> ``student`` (any robots found; the paper's by default)."""
    from engine.jobspec import JobSpec, SimSettings

    exp = get(name)
    if method is not None and method not in METHODS:
        raise JobSpecError(f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
    runs = [r for r in exp.runs if method is None or r.method == method]
    if not runs and method == "pareto":  # every experiment with a stability run has a pareto one too
        runs = [dataclasses.replace(r, label="pareto", method="pareto") for r in exp.runs
                if r.method in ("separated", "mixed")][:1]
    if not runs:
        valid = sorted({r.method for r in exp.runs})
        raise JobSpecError(f"experiment {name!r} has no {method} run; its methods: {', '.join(valid)}")
    check_pair(teacher, student)
    tj, sj = _joints(exp.train_motion, teacher, student)
    ga = _ga_config(ga_overrides, population)
    out = []
    for r in runs:
        kw: dict[str, Any] = {}
        if generations is not None:
            kw["generations"] = generations
        if stability_generations is not None:
            kw["stability_generations"] = stability_generations
        out.append(
            JobSpec(
                experiment=name, method=r.method, train=r.train, test=exp.test, stability=exp.stability,
                teacher=teacher, student=student, teacher_joints=tj, student_joints=sj, multi=r.multi,
                seed=seed, ga=ga,
                sim=sim or SimSettings(timestep_s=PRESET_TIMESTEP_S), label=r.label, **kw,
            )
        )
    return out


# ---------------------------------------------------------------------------------------------- corpus
CORPUS = "corpus"
CORPUS_FOLDS = 5
"""Folds of the corpus preset's cross-validation."""
CORPUS_GENERATIONS = 100
"""Similarity generations of the corpus preset's runs: from the seeded start (the closed-form optimum is in
the first population and elitism keeps it) the GA has only the clipping at the joint limits left to improve
on, so 100 generations rather than the paper's 500 (``--generations`` changes it)."""
CORPUS_INIT = "seeded"
"""The corpus preset starts its population around the naive copy and the closed-form optimum
(engine.evolution): hundreds of genes from a uniform start do not get near the optimum in 500 generations."""
CORPUS_OBJECTIVE: dict[str, Any] = {"prior": "naive", "prior_cv": True, "stationary_weight": 1.0}
"""The corpus preset's similarity options (engine.jobspec.ObjectiveSettings): a pull toward the naive copy,
its weight chosen per fold by inner leave-one-motion-out cross-validation over the fold's training motions,
and the stationary-joint penalty (μ = 1). Closed-form fits of this objective held out 0.5–1.5 points better
than least squares over the corpus's folds (README, Results on real motions)."""


def corpus_cv(
    method: str = "separated",
    generations: int | None = None,
    stability_generations: int | None = None,
    population: int | None = None,
    seed: int = 0,
    folds: int = CORPUS_FOLDS,
    final: bool = True,
    motions: tuple[str, ...] | None = None,
    ga_overrides: dict[str, Any] | None = None,
    sim: SimSettings | None = None,
    ridge_lambda: float | None = None,
    teacher: str = "hoap2",
    student: str = "khr2hv",
) -> Any:
    """The corpus preset: a whole-body conversion (every teacher joint that moves in the corpus × every
    student joint that does) cross-validated over the corpus (:mod:`motions.corpus`), ``folds`` folds
    (0: leave one motion out), then, with ``final``, fitted once on the whole corpus. Returns a
    :class:`engine.cv.CvSpec`.

    ``teacher`` -> ``student``: any pair of robots found. A robot other than HOAP-2 and KHR-2HV gets the
    corpus retargeted from Kondo's KHR-2HV motions (:mod:`motions.retarget_cache`, cached), and its joints are
    those that move there (:func:`motions.corpus.joints`); e.g. ``teacher="khr2hv", student="op3"`` learns
    to convert Kondo's real motions to OP3, judged against their retargeted versions."""
    from engine.cv import RIDGE_LAMBDA, CvSpec
    from engine.jobspec import JobSpec, ObjectiveSettings, SimSettings
    from motions import corpus

    if method not in METHODS:
        raise JobSpecError(f"unknown method {method!r}; valid methods: {', '.join(METHODS)}")
    check_pair(teacher, student)
    names = tuple(motions) if motions else corpus.names()
    ga = _ga_config(ga_overrides, population)
    kw: dict[str, Any] = {"generations": CORPUS_GENERATIONS if generations is None else generations}
    if stability_generations is not None:
        kw["stability_generations"] = stability_generations
    job = JobSpec(experiment=CORPUS, method=method, train=names, test=(), teacher=teacher, student=student,
                  teacher_joints=corpus.joints(teacher), student_joints=corpus.joints(student),
                  seed=seed, ga=ga,
                  sim=sim or SimSettings(timestep_s=PRESET_TIMESTEP_S), label=f"cv {method}",
                  init=CORPUS_INIT, objective=ObjectiveSettings(**CORPUS_OBJECTIVE), **kw)
    return CvSpec(job=job, folds=folds, final=final,
                  ridge_lambda=RIDGE_LAMBDA if ridge_lambda is None else ridge_lambda)
