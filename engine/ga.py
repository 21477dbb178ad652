"""A real-coded genetic algorithm, vectorized over the population.

The population is one ``(P, G)`` array; operators are pure functions of arrays and an explicit
``numpy.random.Generator``. The whole state (population, fitness, generation, RNG state) is one immutable
value, :class:`GAState`: the RNG's state is stored as data and every :func:`breed` makes a fresh generator
from it, so breeding never changes the state it starts from (the same state bred twice gives the same
offspring), and a state saved after any generation resumes bit for bit. :func:`state_to_arrays` /
:func:`state_from_arrays` are its one serialisation (the store's checkpoint and the worker's resume).

One generation is::

    offspring = breed(state)            # tournament selection, crossover, gaussian mutation, elitism
    fitness   = evaluate(offspring)     # the caller's objective, higher is better
    state     = tell(state, offspring, fitness)
"""

from __future__ import annotations

import threading
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np

Crossover = Literal["blx", "sbx"]


@dataclass(frozen=True)
class GAConfig:
    """GA parameters (genes are matrix weights, dimensionless)."""

    population: int = 100
    tournament: int = 3
    crossover: Crossover = "blx"
    crossover_rate: float = 0.9
    blx_alpha: float = 0.3
    sbx_eta: float = 15.0
    mutation_rate: float = 0.1  # probability per gene
    mutation_scale: float = 0.05  # standard deviation of the gaussian step
    elitism: int = 2
    init_low: float = -1.0
    init_high: float = 1.0
    gene_low: float = -3.0  # genes are clipped to [gene_low, gene_high]
    gene_high: float = 3.0

    def __post_init__(self) -> None:
        """Validate every field at once (raises ``ValueError`` listing each problem).

        One function (C901 12): a flat list of independent checks, one or two per field, collected
        so that one error names every problem; split, the pieces would only pass the list along."""
        problems = []
        if self.population < 2:
            problems.append(f"population must be >= 2, got {self.population}")
        if not 1 <= self.tournament <= self.population:
            problems.append(f"tournament must be in [1, population], got {self.tournament}")
        if self.crossover not in ("blx", "sbx"):
            problems.append(f"crossover must be 'blx' or 'sbx', got {self.crossover!r}")
        for name in ("crossover_rate", "mutation_rate"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                problems.append(f"{name} must be in [0, 1], got {v}")
        if self.mutation_scale < 0:
            problems.append(f"mutation_scale must be >= 0, got {self.mutation_scale}")
        if not 0 <= self.elitism < self.population:
            problems.append(f"elitism must be in [0, population), got {self.elitism}")
        if not self.init_low < self.init_high:
            problems.append("init_low must be < init_high")
        if not self.gene_low < self.gene_high:
            problems.append("gene_low must be < gene_high")
        if self.blx_alpha < 0 or self.sbx_eta <= 0:
            problems.append("blx_alpha must be >= 0 and sbx_eta > 0")
        if problems:
            raise ValueError("invalid GA configuration: " + "; ".join(problems))

    def to_json(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, eq=False)
class PopulationState:
    """What every optimizer's checkpoint holds: a generation's genomes and their fitness, read-only.

    Attributes:
        population: ``(P, G)`` genomes of the current generation.
        fitness: ``(P,)`` their fitness (higher is better), or None before evaluation.
        generation: index of the current generation (0 = the initial population).
    """

    population: np.ndarray
    fitness: np.ndarray | None
    generation: int

    def __post_init__(self) -> None:
        for a in (self.population, self.fitness):
            if a is not None and a.flags.writeable:
                a.flags.writeable = False  # the caller handed the array over; a state never changes

    @property
    def best_index(self) -> int:
        """Index of the fittest genome; an error before evaluation."""
        if self.fitness is None:
            raise ValueError("the population has not been evaluated")
        return int(np.argmax(self.fitness))

    @property
    def best(self) -> np.ndarray:
        """``(G,)`` the fittest genome."""
        return self.population[self.best_index]


@dataclass(frozen=True, eq=False)
class GAState(PopulationState):
    """Everything a run needs to continue: the checkpoint. A value: nothing changes it after construction
    (its arrays are read-only and its RNG state is plain data).

    Attributes:
        population: ``(P, G)`` genomes of the current generation.
        fitness: ``(P,)`` their fitness (higher is better), or None before evaluation.
        generation: index of the current generation (0 = the initial population).
        rng_state: ``numpy.random.PCG64`` state after breeding this generation (``bit_generator.state``).
    """

    rng_state: dict[str, Any]

    def rng(self) -> np.random.Generator:
        """A fresh generator positioned at this state's RNG state."""
        bg = np.random.PCG64(0)
        bg.state = self.rng_state  # type: ignore[assignment]
        return np.random.Generator(bg)


_breeding = threading.local()


def _breeding_rng(state: GAState) -> np.random.Generator:
    """This thread's breeding generator, positioned at ``state``'s RNG state: the same draws as
    :meth:`GAState.rng` without building a generator per generation (seeding one costs more than a
    tournament). Only :func:`breed` uses it, and lets no draw escape."""
    rng: np.random.Generator | None = getattr(_breeding, "rng", None)
    if rng is None:
        rng = _breeding.rng = np.random.Generator(np.random.PCG64(0))
    rng.bit_generator.state = state.rng_state
    return rng


def init_state(config: GAConfig, n_genes: int, seed: int, center: np.ndarray | None = None) -> GAState:
    """Generation 0: uniform genomes in ``[init_low, init_high]`` (around ``center`` if given),
    unevaluated."""
    rng = np.random.Generator(np.random.PCG64(seed))
    pop = rng.uniform(config.init_low, config.init_high, size=(config.population, n_genes))
    if center is not None:
        pop = pop + np.asarray(center, dtype=float)[None, :]
    pop = np.clip(pop, config.gene_low, config.gene_high)
    return GAState(population=pop, fitness=None, generation=0,
                   rng_state=_copy_rng_state(rng.bit_generator.state))


def seeded_state(config: GAConfig, centres: np.ndarray, seed: int, spread: float) -> GAState:
    """Generation 0 seeded around ``centres (k, G)``: the first ``k`` rows are the centres themselves, row
    ``i >= k`` is centre ``i mod k`` plus ``N(0, spread²)`` per gene; all clipped to the gene bounds."""
    c = np.atleast_2d(np.asarray(centres, dtype=float))
    if not 1 <= c.shape[0] <= config.population:
        raise ValueError(f"need 1 to {config.population} centres, got {c.shape[0]}")
    rng = np.random.Generator(np.random.PCG64(seed))
    pop = c[np.arange(config.population) % c.shape[0]]
    pop = pop + np.vstack([np.zeros_like(c), rng.normal(0.0, spread, size=(config.population - c.shape[0],
                                                                          c.shape[1]))])
    pop = np.clip(pop, config.gene_low, config.gene_high)
    return GAState(population=pop, fitness=None, generation=0,
                   rng_state=_copy_rng_state(rng.bit_generator.state))


def tell(state: GAState, population: np.ndarray, fitness: np.ndarray) -> GAState:
    """The state after evaluating ``population`` (which :func:`breed` produced from ``state``)."""
    fit = np.asarray(fitness, dtype=float)
    if fit.shape != (population.shape[0],):
        raise ValueError(f"fitness must be ({population.shape[0]},), got {fit.shape}")
    if not np.all(np.isfinite(fit)):
        raise ValueError("fitness contains non-finite values")
    # direct construction: dataclasses.replace costs more than the rest of tell()
    return GAState(population, fit, state.generation, state.rng_state)


def tournament_select(rng: np.random.Generator, fitness: np.ndarray, n: int, k: int) -> np.ndarray:
    """Indices of ``n`` tournament winners, each the fittest of ``k`` uniformly drawn candidates."""
    cand = rng.integers(0, fitness.shape[0], size=(n, k))
    return cand[np.arange(n), np.argmax(fitness[cand], axis=1)]


def blx_crossover(rng: np.random.Generator, a: np.ndarray, b: np.ndarray, alpha: float) -> np.ndarray:
    """BLX-alpha: each child gene uniform in ``[min - alpha d, max + alpha d]``, ``d = |a - b|``."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    d = hi - lo
    return rng.uniform(size=a.shape) * (d * (1 + 2 * alpha)) + (lo - alpha * d)


def sbx_crossover(rng: np.random.Generator, a: np.ndarray, b: np.ndarray, eta: float) -> np.ndarray:
    """Simulated binary crossover (unbounded form): one child per parent pair."""
    u = rng.uniform(size=a.shape)
    beta = np.where(u <= 0.5, (2 * u) ** (1 / (eta + 1)), (1 / (2 * (1 - u))) ** (1 / (eta + 1)))
    sign = np.where(rng.uniform(size=a.shape) < 0.5, 1.0, -1.0)
    return 0.5 * ((a + b) + sign * beta * (a - b))


def gaussian_mutation(rng: np.random.Generator, x: np.ndarray, rate: float, scale: float) -> np.ndarray:
    """Add ``N(0, scale²)`` to each gene with probability ``rate``."""
    mask = rng.uniform(size=x.shape) < rate
    return x + mask * rng.normal(0.0, scale, size=x.shape)


def breed(state: GAState, config: GAConfig) -> tuple[np.ndarray, GAState]:
    """The next generation's population from an evaluated state, and the state with the RNG advanced.

    The ``config.elitism`` best genomes are copied unchanged into the first rows (in fitness order).
    The returned state keeps the *old* population and fitness; pass the offspring's fitness to :func:`tell`.
    ``state`` itself is not changed: breeding it again gives the same offspring and state.
    """
    if state.fitness is None:
        raise ValueError("breed() needs an evaluated population")
    rng = _breeding_rng(state)
    pop, fit = state.population, state.fitness
    P, _ = pop.shape
    n_child = P - config.elitism
    pa = pop[tournament_select(rng, fit, n_child, config.tournament)]
    pb = pop[tournament_select(rng, fit, n_child, config.tournament)]
    if config.crossover == "blx":
        child = blx_crossover(rng, pa, pb, config.blx_alpha)
    else:
        child = sbx_crossover(rng, pa, pb, config.sbx_eta)
    cross = rng.uniform(size=(n_child, 1)) < config.crossover_rate
    child = np.where(cross, child, pa)
    child = gaussian_mutation(rng, child, config.mutation_rate, config.mutation_scale)
    child = np.clip(child, config.gene_low, config.gene_high)
    elite = pop[np.argsort(-fit, kind="stable")[: config.elitism]]
    offspring = np.concatenate([elite, child], axis=0)
    return offspring, GAState(pop, fit, state.generation + 1, _copy_rng_state(rng.bit_generator.state))


def _copy_rng_state(s: Mapping[str, Any]) -> dict[str, Any]:
    """A private copy of a PCG64 state (its nested ``state`` dict included)."""
    return {**s, "state": dict(s["state"])}


# ---------------------------------------------------------------------------- checkpoint encoding
def state_to_arrays(state: GAState) -> dict[str, Any]:
    """The checkpoint form of the state: ``population`` and ``fitness`` arrays (the store keeps them as
    BLOBs), ``generation`` and the JSON-able ``rng_state``; :func:`state_from_arrays` inverts it exactly."""
    return {
        "population": state.population,
        "fitness": state.fitness,
        "generation": state.generation,
        "rng_state": state.rng_state,
    }


def state_from_arrays(d: dict[str, Any]) -> GAState:
    """The state saved by :func:`state_to_arrays` (also after a JSON round trip of ``rng_state``)."""
    fit = d.get("fitness")
    return GAState(
        population=np.asarray(d["population"], dtype=float),
        fitness=None if fit is None else np.asarray(fit, dtype=float),
        generation=int(d["generation"]),
        rng_state=restore_rng_state(d["rng_state"]),
    )


def restore_rng_state(s: dict[str, Any]) -> dict[str, Any]:
    """PCG64 states are ints; JSON may hand them back as ints already, so this only normalises types."""
    st = s["state"]
    return {
        "bit_generator": s["bit_generator"],
        "state": {"state": int(st["state"]), "inc": int(st["inc"])},
        "has_uint32": int(s["has_uint32"]),
        "uinteger": int(s["uinteger"]),
    }
