"""What a job will cost before it runs: the stability episodes it simulates and about how long it takes.

The model counts what a job computes: every simulated generation (all of ``mixed`` and ``pareto``, the
stability phase of ``separated``) plays each individual on each stability motion on the nominal robot and on
each of the robustness option's K perturbed ones, one episode of
:meth:`~engine.evolution.Evolution.episode_s` seconds in ``episode_s / dt`` physics steps; a similarity
generation simulates nothing. An upper bound: episodes that fall stop early, and elites are not simulated
again, so runs usually take less (500 x 100 stability checks at dt 5 ms took about 11 min with early
stopping and 16 min if nothing falls, measured 2026-12-13 on the project's 2-vCPU machine, mujoco 4.0.1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from engine.jobspec import JobSpec

STEPS_PER_S = 60_000.0
"""Physics steps per second of the batch simulator on both cores of the machine the results were measured on
(raw ``mujoco.rollout`` on both cores of the project's 2-vCPU machines: 57 k on 2026-12-13, 98 k later,
61-82 k on 2026-12-17 with mujoco 4.1.0; ``imitate bench simulate`` measures it); near the lower figure, so
that an estimate errs long."""

SIMILARITY_S_PER_INDIVIDUAL = 2e-5
"""Seconds per individual of a similarity-only generation (README: 500 generations x 100 in 0.5 s)."""


@dataclass(frozen=True)
class Cost:
    """A job's expected work: ``episodes`` simulated, ``steps`` physics steps in all, ``seconds`` of wall
    time at :data:`STEPS_PER_S` (an upper bound: nothing falls)."""

    episodes: int
    steps: int
    seconds: float

    def to_json(self) -> dict[str, Any]:
        return {"episodes": self.episodes, "steps": self.steps, "expected_s": self.seconds}


def job_cost(spec: JobSpec) -> Cost:
    """The cost of ``spec`` (loads its motions and the student model, simulates nothing)."""
    from engine.evolution import Evolution

    population = spec.ga.population
    simulated = {"similarity": 0, "mixed": spec.generations, "pareto": spec.generations,
                 "separated": spec.total_generations - spec.generations}[spec.method]
    similarity = spec.total_generations - (simulated if spec.method == "separated" else 0)
    if not simulated:
        return Cost(0, 0, similarity * population * SIMILARITY_S_PER_INDIVIDUAL)
    evo = Evolution(spec)
    steps_per_individual = sum(round(evo.episode_s(p) / evo.simulator.dt_s) + 1 for p in evo.stab)
    robots_ = 1 + spec.objective.robustness  # the nominal robot and the K perturbed ones (an upper bound)
    episodes = simulated * population * len(evo.stab) * robots_
    steps = simulated * population * steps_per_individual * robots_
    return Cost(episodes, steps, steps / STEPS_PER_S + similarity * population * SIMILARITY_S_PER_INDIVIDUAL)


def cv_cost(spec: Any) -> Cost:
    """The cost of an :class:`engine.cv.CvSpec`: the sum over its runs (the folds, then the final fit); the
    held-out scoring's few episodes per fold are left out."""
    costs = [job_cost(run) for run in spec.runs()]
    return Cost(sum(c.episodes for c in costs), sum(c.steps for c in costs), sum(c.seconds for c in costs))
