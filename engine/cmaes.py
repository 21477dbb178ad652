"""CMA-ES (the ``cma`` package) as the GA's alternative optimizer, with the same step-wise interface.

The state is one immutable value, :class:`CMAState`, like :class:`engine.ga.GAState`: the population and
fitness of the current generation, its index, and the whole ``cma.CMAEvolutionStrategy`` serialised
(``pickle``). The strategy's normal samples come from a ``numpy.random.Generator`` seeded
by the job's seed and stored inside it, never from numpy's global RNG, so the same job and seed give the same
matrix, also after a resume. Each step unpickles a fresh strategy from the state, so stepping never changes
the state it starts from. One generation is, as for the GA::

    offspring, state = breed(state)          # ask
    state = tell(state, offspring, fitness)  # the caller's fitness, higher is better

:func:`rescore` replaces the current generation's fitness without telling the strategy (the separated
method's objective switch): CMA-ES already learnt from that generation.

The checkpoint (:func:`state_to_arrays`) has the GA's keys; its ``rng_state`` is ``{"cma": base64}``.
Reading it back unpickles only classes of ``cma``, ``numpy`` and this module (:class:`_SafeUnpickler`), so
a damaged or foreign database cannot make the worker run arbitrary code.

Defaults: the diagonal ("separable") CMA-ES (``CMA_diagonal``): with hundreds of genes the full covariance's
eigendecomposition costs about 1 s a generation here and its learning rate ~ 1/n² needs thousands of
generations; the diagonal form costs ~30 ms and adapts ~n times faster.
"""

from __future__ import annotations

import base64
import io
import pickle
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from engine.ga import GAConfig, PopulationState


@dataclass(frozen=True, eq=False)
class CMAState(PopulationState):
    """A CMA-ES run's checkpoint; a value (its arrays are read-only).

    Attributes:
        population: ``(P, G)`` genomes of the current generation (in ``[gene_low, gene_high]``).
        fitness: ``(P,)`` their fitness (higher is better), or None before evaluation.
        generation: index of the current generation (0 = the first sampled population).
        strategy: the serialised ``cma.CMAEvolutionStrategy`` (after asking this generation, and after
            telling it once ``fitness`` is set).
    """

    strategy: bytes


class _Normal:
    """The strategy's ``randn(*shape)``: standard normals from its own seeded generator (picklable)."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.Generator(np.random.PCG64(seed))

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


def _cma() -> Any:
    with warnings.catch_warnings():  # cma warns that matplotlib (for its plots) is missing
        warnings.simplefilter("ignore")
        import cma
    return cma


def init_state(config: GAConfig, x0: np.ndarray, sigma0: float, seed: int, diagonal: bool = True) -> CMAState:
    """Generation 0: the first population sampled around ``x0 (G,)`` with step size ``sigma0``, unevaluated.

    The population size is ``config.population`` and genes stay in ``[config.gene_low, config.gene_high]``
    (cma's bound transform)."""
    cma = _cma()
    x0 = np.clip(np.asarray(x0, dtype=float), config.gene_low, config.gene_high)
    opts = {
        "popsize": config.population,
        "bounds": [config.gene_low, config.gene_high],
        "randn": _Normal(seed),
        "seed": seed + 1,  # unused with our randn, but cma then leaves numpy's global RNG alone
        "CMA_diagonal": diagonal,
        "verbose": -9,
        "verb_log": 0,
        "verb_disp": 0,
        "maxiter": np.inf,
        "tolfun": 0,
        "tolx": 0,
        "tolfunhist": 0,
        "tolstagnation": np.inf,
        "tolflatfitness": np.inf,
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        es = cma.CMAEvolutionStrategy(x0, sigma0, opts)
        pop = np.asarray(es.ask(), dtype=float)
    return CMAState(pop, None, 0, _dumps(es))


def breed(state: CMAState) -> tuple[np.ndarray, CMAState]:
    """The next generation's ``(P, G)`` population sampled from the strategy, and the state that asked it.
    The returned state keeps the old population and fitness; pass the offspring's fitness to :func:`tell`."""
    if state.fitness is None:
        raise ValueError("breed() needs an evaluated population")
    es = _loads(state.strategy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pop = np.asarray(es.ask(), dtype=float)
    return pop, CMAState(state.population, state.fitness, state.generation + 1, _dumps(es))


def tell(state: CMAState, population: np.ndarray, fitness: np.ndarray) -> CMAState:
    """The state after the strategy learnt ``fitness (P,)`` of ``population``, which it sampled last."""
    fit = _check_fitness(population, fitness)
    es = _loads(state.strategy)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        es.tell(list(population), list(-fit))  # cma minimises
    return CMAState(population, fit, state.generation, _dumps(es))


def rescore(state: CMAState, fitness: np.ndarray) -> CMAState:
    """The same state with the current population's fitness replaced (the strategy is not told)."""
    return CMAState(state.population, _check_fitness(state.population, fitness), state.generation,
                    state.strategy)


def _check_fitness(population: np.ndarray, fitness: np.ndarray) -> np.ndarray:
    fit = np.asarray(fitness, dtype=float)
    if fit.shape != (population.shape[0],):
        raise ValueError(f"fitness must be ({population.shape[0]},), got {fit.shape}")
    if not np.all(np.isfinite(fit)):
        raise ValueError("fitness contains non-finite values")
    return fit


# ---------------------------------------------------------------------------- checkpoint encoding
def _dumps(es: Any) -> bytes:
    # not compressed: the strategy is mostly float arrays, which zlib shrinks by a few % at a high CPU cost
    return pickle.dumps(es, protocol=pickle.HIGHEST_PROTOCOL)


class _SafeUnpickler(pickle.Unpickler):
    """Rebuilds only what a strategy is made of: cma's classes, numpy arrays, dtypes and generators, and this
    module's sampler (a whitelist: anything else in the data is refused)."""

    _NUMPY: frozenset[tuple[str, str]] = frozenset({
        ("numpy", "dtype"), ("numpy._core.multiarray", "scalar"), ("numpy._core.multiarray", "_reconstruct"),
        ("numpy._core.numeric", "_frombuffer"), ("numpy.core.multiarray", "scalar"),
        ("numpy.core.multiarray", "_reconstruct"), ("numpy.core.numeric", "_frombuffer"),
        ("numpy", "ndarray"),
        ("numpy.linalg", "eigh"), ("numpy.random._pcg64", "PCG64"),
        ("numpy.random._pickle", "__bit_generator_ctor"), ("numpy.random._pickle", "__generator_ctor"),
        ("numpy.random.bit_generator", "SeedSequence"),
        ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence"),
    })

    def find_class(self, module: str, name: str) -> Any:
        if ((module == "cma" or module.startswith("cma.")) and not name.startswith("__")) \
                or (module, name) in self._NUMPY or (module == __name__ and name == "_Normal") \
                or (module == "builtins" and name in ("dict", "list", "tuple", "set", "frozenset", "slice")):
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"a CMA-ES checkpoint may not contain {module}.{name}")


def _loads(blob: bytes) -> Any:
    try:
        return _SafeUnpickler(io.BytesIO(blob)).load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, TypeError) as e:
        raise ValueError(f"the CMA-ES checkpoint cannot be read ({e}); the job must restart") from None


def state_to_arrays(state: CMAState) -> dict[str, Any]:
    """The checkpoint form (the GA's keys): ``population``, ``fitness``, ``generation`` and a JSON-able
    ``rng_state`` ``{"cma": base64 of the serialised strategy}``; :func:`state_from_arrays` inverts it."""
    return {
        "population": state.population,
        "fitness": state.fitness,
        "generation": state.generation,
        "rng_state": {"cma": base64.b64encode(state.strategy).decode("ascii")},
    }


def state_from_arrays(d: dict[str, Any]) -> CMAState:
    """The state saved by :func:`state_to_arrays` (after the store's round trip)."""
    rs = d.get("rng_state")
    if not isinstance(rs, dict) or not isinstance(rs.get("cma"), str):
        raise ValueError("the checkpoint is not a CMA-ES state (was the job started with another optimizer?)")
    fit = d.get("fitness")
    return CMAState(
        population=np.asarray(d["population"], dtype=float),
        fitness=None if fit is None else np.asarray(fit, dtype=float),
        generation=int(d["generation"]),
        strategy=base64.b64decode(rs["cma"]),
    )
