"""One run of a :class:`JobSpec`, generation by generation, with the paper's three methods.

The optimizer is the paper's GA (engine.ga) or CMA-ES (engine.cmaes); the objective the paper's eq. (1) or
its penalised form (engine.objectives), and the stability fitness plays every stability motion, optionally
on K perturbed robots (engine.sim). The run is driven step by step so that the caller (the foreground CLI
or a daemon worker) can commit every generation and stop between any two. Everything but the optimizer's
state (:data:`State`, saved by :meth:`Evolution.checkpoint`) is derived from the job spec, so a saved state
resumes bit for bit::

    evo = Evolution(spec)
    state, rec = evo.initial()            # generation 0
    while state.generation < spec.total_generations - 1:
        state, rec = evo.advance(state)   # generation g + 1
    result = evo.finish(state)

(About 480 lines: one class, :class:`Evolution`, whose methods share the state a run derives from its job
spec (the problem, the training examples, the simulators, the memo of rollouts); the rollouts themselves
already live in :mod:`engine.rollouts`.)
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

import robots
from db.records import GenerationRecord
from db.versions import versions
from engine import balance_fitness as bf
from engine import cmaes, ga, pareto
from engine.contract import StabilitySimulator
from engine.jobspec import JobSpec
from engine.objectives import (
    Penalties,
    Problem,
    TrainingExample,
    choose_prior_weight,
    similarity_from_sse,
)
from engine.rollouts import Rollouts
from motions.io import job_motion
from motions.matrix import ConversionMatrix
from motions.motion import Motion

TIE_BREAK = 1e-6
"""Weight of similarity in the separated method's stability phase: below one simulation step's worth of
time-to-fall fraction, so similarity only breaks ties between equally stable individuals."""

State = ga.GAState | cmaes.CMAState
"""An optimizer's state: the GA's (``optimizer = "ga"``) or CMA-ES's (``"cma"``); both are values with
``population``, ``fitness``, ``generation`` and ``best``."""

SEED_SPREAD = 0.1
"""Standard deviation of the genes around their centre in a seeded initial population (dimensionless)."""

MotionSource = Callable[[str, str], Motion]
"""``(motion name, robot name) -> Motion``; by default :func:`motions.io.job_motion` (a file and the ideal
beside it, a user-library or a built-in motion)."""


@dataclass(frozen=True, eq=False)
class Evaluation:
    """A population's scores in one generation: fitness ``(P,)``, squared error per training example
    ``(P, n_pairs)`` (rad²), and when simulated stability ``(P,)`` and times to fall ``(P, n_motions)``
    (s)."""

    fitness: np.ndarray
    example_sse: np.ndarray
    stability: np.ndarray | None
    time_to_fall: np.ndarray | None
    similarity: np.ndarray | None = None  # (P,) eq. (1)'s similarity, for the pareto method
    standing: np.ndarray | None = None  # (P,) stands on every stability motion on every robot (pareto)


@dataclass(frozen=True)
class Baseline:
    """A fixed conversion (least squares or the naive copy) scored like the GA's result."""

    name: str
    matrix: ConversionMatrix
    train_concordance: float
    test_concordance: float | None
    test_time_to_fall_s: float | None


@dataclass(frozen=True)
class RunResult:
    """The outcome of a finished run: the last generation's best matrix and its scores."""

    matrix: ConversionMatrix
    fitness: float
    train_concordance: float
    test_concordance: float | None
    train_rms_deg: float
    test_rms_deg: float | None
    test_time_to_fall_s: float | None  # mean over the test motions of the converted motion's time to fall
    test_duration_s: float | None  # episode length (motion + settle): the time to fall of one that stands
    baselines: tuple[Baseline, ...]

    def to_json(self) -> dict[str, Any]:
        return {
            "matrix": self.matrix.to_json(),
            "fitness": self.fitness,
            "train_concordance": self.train_concordance,
            "test_concordance": self.test_concordance,
            "train_rms_deg": self.train_rms_deg,
            "test_rms_deg": self.test_rms_deg,
            "test_time_to_fall_s": self.test_time_to_fall_s,
            "test_duration_s": self.test_duration_s,
            "baselines": [
                {
                    "name": b.name,
                    "train_concordance": b.train_concordance,
                    "test_concordance": b.test_concordance,
                    "test_time_to_fall_s": b.test_time_to_fall_s,
                    "matrix": b.matrix.to_json(),
                }
                for b in self.baselines
            ],
        }


def sim_config(spec: JobSpec, threads: int | None = None) -> Any:
    """The :class:`engine.sim.SimConfig` of a job's stability checks (``threads``: None, one per core)."""
    from engine.sim import SimConfig  # imported late: MuJoCo is loaded only by jobs that simulate

    st = spec.sim
    cfg_kw: dict[str, Any] = {"fall_fraction": st.fall_fraction, "settle_s": st.settle_s, "threads": threads}
    if st.timestep_s is not None:
        cfg_kw["timestep_s"] = st.timestep_s
    return SimConfig(**cfg_kw)


class Evolution(Rollouts):
    """Runs one job. Construction loads motions and robots; stepping is pure given the state."""

    def __init__(self, spec: JobSpec, source: MotionSource | None = None,
                 simulator: StabilitySimulator | None = None,
                 sim_threads: int | None = None) -> None:
        """``sim_threads``: threads of the stability simulator (None: one per core); results do not depend
        on it (engine.sim runs each episode on one thread from the same state)."""
        self.spec = spec
        self.sim_threads = sim_threads
        src = source or job_motion
        self.problem = Problem(
            robots.load(spec.teacher), robots.load(spec.student), spec.teacher_joints, spec.student_joints,
            use_bias=spec.use_bias,
        )
        self._examples: dict[str, TrainingExample] = {}
        for name in dict.fromkeys((*spec.train, *spec.test, *spec.stability_motions)):
            teacher = src(name, spec.teacher).resample_frames(spec.frames)
            try:
                ideal: Motion | None = src(name, spec.student)
            except KeyError:
                ideal = None
            if ideal is None and (name in spec.train):
                raise ValueError(f"training motion {name!r} has no ideal {spec.student} imitation")
            self._examples[name] = self.problem.example(name, teacher, ideal)
        self.train = [self._examples[n] for n in spec.train]
        self.test = [self._examples[n] for n in spec.test if self._examples[n].ideal is not None]
        self.test_all = [self._examples[n] for n in spec.test]
        self.stab = [self._examples[n] for n in spec.stability_motions]
        self.penalties, self.prior_cv_scores = self._penalties()
        self._sim = simulator
        self._stop_check: Callable[[], bool] | None = None
        self._perturbed: list[StabilitySimulator] | None = None
        # genome -> motion -> (time to fall s, min support margin m) on the nominal robot
        self._memo: OrderedDict[bytes, dict[str, tuple[float, float]]] = OrderedDict()
        # genome -> motion -> (K, 2) the same on the K perturbed robots
        self._memo_robust: OrderedDict[bytes, dict[str, np.ndarray]] = OrderedDict()
        self._test_cache: tuple[bytes, float] = (b"", float("nan"))
        # the kinematic self-collision replay, the student's artefact pairs, genome -> motion -> fraction
        self._collisions: tuple[Any, set[tuple[str, str]], OrderedDict[bytes, dict[str, float]]] | None = None

    def _penalties(self) -> tuple[Penalties, dict[float, float] | None]:
        """The similarity options of the job (none for the paper's objective) and, when ``λ`` was chosen by
        inner cross-validation, each candidate's held-out concordance (%)."""
        o = self.spec.objective
        if not o.penalised:
            return Penalties(), None
        still = {p.name: p.still(math.radians(o.stationary_threshold_deg)) for p in self.train}
        p = self.problem
        prior = (p.naive_copy()[: p.ns * p.nt] if o.prior == "naive" else np.zeros(p.ns * p.nt))
        pen = Penalties(prior, o.prior_weight, o.stationary_weight, still)
        if not o.prior_cv:
            return pen, None
        lam, scores = choose_prior_weight(p, self.train, pen, o.prior_weights)
        return pen.with_prior_weight(lam), scores

    # ------------------------------------------------------------------ phases
    def phase(self, generation: int) -> tuple[str, list[TrainingExample]]:
        """The objective (``similarity``, ``mixed`` or ``stability``) and training examples of a
        generation."""
        s = self.spec
        if s.method == "separated" and generation >= s.generations:
            kind = "stability"
        elif s.method in ("mixed", "pareto"):
            kind = s.method
        else:
            kind = "similarity"
        if s.multi == "sequential" and len(self.train) > 1:
            per = s.generations / len(self.train)
            k = min(int(min(generation, s.generations - 1) // per), len(self.train) - 1)
            return kind, [self.train[k]]
        return kind, self.train

    @property
    def simulator(self) -> Any:
        """The stability simulator: an :class:`engine.sim.Simulator` of :func:`sim_config`, built on first
        use, or the one given; only its :class:`engine.contract.StabilitySimulator` part is used here."""
        if self._sim is None:
            from engine.sim import Simulator

            sim = Simulator(self.spec.student, sim_config(self.spec, self.sim_threads))
            sim.should_stop = self._stop_check
            self._sim = sim
        return self._sim

    def interrupt_when(self, check: Callable[[], bool] | None) -> None:
        """Abandon a generation's stability simulation between two segments once ``check()`` is true:
        :meth:`initial` and :meth:`advance` then raise ``engine.sim.SimulationStopped`` and the state the
        caller holds (the last committed generation) stays valid. ``None`` removes the check. It applies
        to the nominal simulator and to the robustness option's perturbed ones."""
        self._stop_check = check
        for sim in ([self._sim] if self._sim is not None else []) + (self._perturbed or []):
            sim.should_stop = check

    def _sim_config(self) -> Any:
        return sim_config(self.spec, self.sim_threads)

    @property
    def perturbed_simulators(self) -> list[Any]:
        """The robustness option's ``K`` simulators, one per perturbation of the named set
        (:func:`engine.perturb.perturbation_set` of the job's seed and K), built on first use; empty when the
        option is off. They obey :meth:`interrupt_when` like the nominal one."""
        if self._perturbed is None:
            from engine.sim import Simulator, perturbation_set

            k = self.spec.objective.robustness
            cfg = self._sim_config()
            model = self.simulator.model
            self._perturbed = [Simulator(self.spec.student, cfg, p)
                               for p in perturbation_set(model, self.spec.seed, k)]
            for sim in self._perturbed:
                sim.should_stop = self._stop_check
        return self._perturbed

    def episode_s(self, example: TrainingExample) -> float:
        """Length (s) of a stability episode: the motion plus the settle time, in whole physics steps; a
        converted motion that never falls has this time to fall."""
        return float(self.simulator.episode_duration_s(example.frames, example.rate_hz))

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, pop: np.ndarray, generation: int) -> Evaluation:
        """Fitness ``(P,)`` under the generation's objective, the per-example squared errors behind it, and
        stability and times to fall if simulated."""
        kind, examples = self.phase(generation)
        j, example_sse = self.problem.objective(pop, examples, self.penalties)
        sim_ = similarity_from_sse(j)
        if kind == "similarity":
            return Evaluation(sim_, example_sse, None, None)
        stab, ttf, standing = self.balance(pop)
        if kind == "pareto":  # the fitness is the survivors' place in NSGA-II's order (:meth:`_survive`)
            return Evaluation(sim_, example_sse, stab, ttf, sim_, standing)
        if kind == "mixed":
            o = self.spec.objective
            return Evaluation(bf.mixed_fitness(sim_, stab, o.balance, o.balance_weight), example_sse, stab,
                              ttf)
        return Evaluation(stab + TIE_BREAK * sim_ / (1.0 + sim_), example_sse, stab, ttf)

    def _record(self, state: State, ev: Evaluation, wall_s: float) -> GenerationRecord:
        """The generation's record; for the pareto method the fitness statistics are the population's
        similarity (its selection fitness is only an order) and ``front`` its first front."""
        assert state.fitness is not None
        g = state.generation
        kind, examples = self.phase(g)
        fit = state.fitness
        best = int(fit.argmax())
        front = None
        if kind == "pareto":
            assert ev.similarity is not None and ev.stability is not None and ev.standing is not None
            fit = ev.similarity
            front = pareto.front_json(pareto.front(ev.similarity, ev.stability), ev.similarity, ev.stability,
                                      ev.standing, best)
        test = None
        if self.test:
            key = state.population[best].tobytes()
            if self._test_cache[0] != key:  # elitism keeps the best for many generations: score it once
                sse = self.problem.example_sse(state.population[best], self.test)[0]
                self._test_cache = (key, self.problem.concordance_from_sse(sse, self.test))
            test = self._test_cache[1]
        mean = float(fit.sum()) / fit.shape[0]
        dev = fit - mean
        return GenerationRecord(
            generation=g,
            phase=kind,
            training="+".join(p.name for p in examples),
            best_fitness=float(fit[best]),
            mean_fitness=mean,
            std_fitness=math.sqrt(float(dev @ dev) / fit.shape[0]),
            min_fitness=float(fit.min()),
            train_concordance=self.problem.concordance_from_sse(ev.example_sse[best], examples),
            test_concordance=test,
            best_sse=float(ev.example_sse[best].sum()),
            stability=None if ev.stability is None else float(ev.stability[best]),
            time_to_fall_s=None if ev.time_to_fall is None else float(ev.time_to_fall[best].mean()),
            wall_s=wall_s,
            front=front,
        )

    def _survive(self, state: ga.GAState, pop: np.ndarray, ev: Evaluation) -> tuple[ga.GAState, Evaluation]:
        """NSGA-II's survival (engine.pareto) of the evaluated ``pop`` (``(N, G)``, ``N >=`` the population):
        the state of the survivors in NSGA-II's order, except that the point taken away
        (:func:`engine.pareto.chosen_index`) comes first, so that it is the state's best; and their
        evaluation in that order."""
        assert ev.similarity is not None and ev.stability is not None and ev.standing is not None
        n = self.spec.ga.population
        idx = pareto.survive(ev.similarity, ev.stability, n)
        c = pareto.chosen_index(ev.similarity[idx], ev.stability[idx], ev.standing[idx])
        idx = np.concatenate([idx[c:c + 1], np.delete(idx, c)])
        assert ev.time_to_fall is not None
        sub = Evaluation(ev.fitness[idx], ev.example_sse[idx], ev.stability[idx], ev.time_to_fall[idx],
                         ev.similarity[idx], ev.standing[idx])
        out = ga.GAState(pop[idx], pareto.selection_fitness(n), state.generation, state.rng_state)
        return out, sub

    @staticmethod
    def _join(a: Evaluation, b: Evaluation) -> Evaluation:
        """Two pareto evaluations as one (rows of ``a`` first)."""
        def cat(x: np.ndarray | None, y: np.ndarray | None) -> np.ndarray:
            assert x is not None and y is not None
            return np.concatenate([x, y])
        return Evaluation(cat(a.fitness, b.fitness), cat(a.example_sse, b.example_sse),
                          cat(a.stability, b.stability), cat(a.time_to_fall, b.time_to_fall),
                          cat(a.similarity, b.similarity), cat(a.standing, b.standing))

    def initial(self) -> tuple[State, GenerationRecord]:
        """Generation 0: a seeded initial population (uniform, or around the naive copy and the closed-form
        optimum with ``init = "seeded"``), evaluated."""
        t0 = time.perf_counter()
        state = self._start()
        ev = self.evaluate(state.population, 0)
        if self.spec.method == "pareto":
            assert isinstance(state, ga.GAState)
            state, ev = self._survive(state, state.population, ev)
        else:
            state = self._tell(state, state.population, ev.fitness)
        return state, self._record(state, ev, time.perf_counter() - t0)

    def seeds(self) -> np.ndarray:
        """``(2, G)`` the centres of a seeded start: the closed-form optimum of the job's similarity objective
        (least squares, or ridge with the similarity options) and the naive copy."""
        p = self.problem
        return np.stack([p.ridge(self.train, self.penalties), p.naive_copy()])

    def _start(self) -> State:
        s, cfg = self.spec, self.spec.ga
        if s.optimizer == "cma":
            if s.init == "seeded":  # around the closed-form optimum, a step of the seeded GA's spread
                return cmaes.init_state(cfg, self.seeds()[0], SEED_SPREAD, s.seed)
            mid = np.full(self.problem.n_genes, (cfg.init_low + cfg.init_high) / 2)
            return cmaes.init_state(cfg, mid, (cfg.init_high - cfg.init_low) / 4, s.seed)
        if s.init == "seeded":
            return ga.seeded_state(cfg, self.seeds(), s.seed, SEED_SPREAD)
        return ga.init_state(cfg, self.problem.n_genes, s.seed)

    def _tell(self, state: State, population: np.ndarray, fitness: np.ndarray) -> State:
        if isinstance(state, cmaes.CMAState):
            return cmaes.tell(state, population, fitness)
        return ga.tell(state, population, fitness)

    def advance(self, state: State) -> tuple[State, GenerationRecord]:
        """Breed and evaluate the next generation.

        When the objective changes (the separated method's switch to stability, or sequential training
        switching motions), the current population is re-scored under the new objective before selection,
        so that "the final population continues" under it (CMA-ES, which already learnt from that
        population, only has its recorded fitness replaced).
        """
        t0 = time.perf_counter()
        g_next = state.generation + 1
        if self.spec.method == "pareto":
            assert isinstance(state, ga.GAState)
            return self._advance_pareto(state, t0)
        if self.phase(g_next) != self.phase(state.generation):
            fit = self.evaluate(state.population, g_next).fitness
            state = (cmaes.rescore(state, fit) if isinstance(state, cmaes.CMAState)
                     else ga.tell(state, state.population, fit))
        offspring: np.ndarray
        if isinstance(state, cmaes.CMAState):
            offspring, state = cmaes.breed(state)
        else:
            offspring, state = ga.breed(state, self.spec.ga)
        ev = self.evaluate(offspring, g_next)
        state = self._tell(state, offspring, ev.fitness)
        return state, self._record(state, ev, time.perf_counter() - t0)

    def _advance_pareto(self, state: ga.GAState, t0: float) -> tuple[State, GenerationRecord]:
        """One NSGA-II generation (engine.pareto): ``P`` offspring bred without elitism, then the survival
        of parents and offspring together (the parents' rollouts come from the cache)."""
        g_next = state.generation + 1
        children, bred = ga.breed(state, dataclasses.replace(self.spec.ga, elitism=0))
        both = np.concatenate([state.population, children])
        ev = self._join(self.evaluate(state.population, g_next), self.evaluate(children, g_next))
        new, ev = self._survive(bred, both, ev)
        return new, self._record(new, ev, time.perf_counter() - t0)

    # ------------------------------------------------------------------ checkpoints
    def checkpoint(self, state: State) -> dict[str, Any]:
        """The state as the store keeps it (``population``, ``fitness``, ``generation``, JSON-able
        ``rng_state``); :meth:`restore` inverts it exactly, so a resumed run continues bit for bit."""
        if isinstance(state, cmaes.CMAState):
            return cmaes.state_to_arrays(state)
        return ga.state_to_arrays(state)

    def restore(self, saved: dict[str, Any]) -> State:
        """The state :meth:`checkpoint` saved (after the store's round trip), for this job's optimizer."""
        if self.spec.optimizer == "cma":
            return cmaes.state_from_arrays(saved)
        return ga.state_from_arrays(saved)

    def done(self, state: State) -> bool:
        return state.generation >= self.spec.total_generations - 1

    def committed(self, state: State, generation: int) -> tuple[np.ndarray, dict[str, Any]]:
        """``(best genome (G,), its matrix JSON)`` as stored with the job's generation ``generation``."""
        return state.best, self.problem.matrix(state.best, generation=generation).to_json()

    # ------------------------------------------------------------------ results
    def _test_ttf(self, genome: np.ndarray) -> tuple[float | None, float | None]:
        if not self.test_all:
            return None, None
        ttf = self.time_to_fall(genome, self.test_all)[0]
        return float(ttf.mean()), float(np.mean([self.episode_s(p) for p in self.test_all]))

    def baselines(self) -> tuple[Baseline, ...]:
        """The least-squares optimum of the similarity objective and the naive joint-for-joint copy."""
        out = []
        fixed = [("least_squares", self.problem.least_squares(self.train)),
                 ("naive_copy", self.problem.naive_copy())]
        if self.penalties.active:  # the closed-form optimum of the penalised objective
            fixed.insert(1, ("ridge", self.problem.ridge(self.train, self.penalties)))
        for name, genome in fixed:
            ttf, _ = self._test_ttf(genome)
            out.append(
                Baseline(
                    name=name,
                    matrix=self.problem.matrix(genome, method=name),
                    train_concordance=self.problem.concordance(genome, self.train),
                    test_concordance=self.problem.concordance(genome, self.test) if self.test else None,
                    test_time_to_fall_s=ttf,
                )
            )
        return tuple(out)

    def finish(self, state: State, with_baselines: bool = True) -> RunResult:
        """Score the last generation's best individual on training and test motions."""
        assert state.fitness is not None
        genome = state.best
        ttf, dur = self._test_ttf(genome)
        s = self.spec
        meta: dict[str, Any] = dict(experiment=s.experiment, method=s.method, seed=s.seed,
                                    generation=state.generation, train=list(s.train), test=list(s.test),
                                    versions=versions())
        if s.objective.penalised:
            meta.update(prior=s.objective.prior, prior_weight=self.penalties.prior_weight,
                        stationary_weight=self.penalties.stationary_weight)
        return RunResult(
            matrix=self.problem.matrix(genome, **meta),
            fitness=float(state.fitness[state.best_index]),
            train_concordance=self.problem.concordance(genome, self.train),
            test_concordance=self.problem.concordance(genome, self.test) if self.test else None,
            train_rms_deg=self.problem.rms_deg(genome, self.train),
            test_rms_deg=self.problem.rms_deg(genome, self.test) if self.test else None,
            test_time_to_fall_s=ttf,
            test_duration_s=dur,
            baselines=self.baselines() if with_baselines else (),
        )
