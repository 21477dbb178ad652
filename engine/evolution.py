"""One GA run of a :class:`JobSpec`, generation by generation, with the paper's three methods.

The run is driven step by step so that the caller (the foreground CLI or a daemon worker) can commit
every generation and stop between any two. Everything but the :class:`GAState` is derived from the job
spec, so a saved state resumes bit for bit::

    evo = Evolution(spec)
    state, rec = evo.initial()            # generation 0
    while state.generation < spec.total_generations - 1:
        state, rec = evo.advance(state)   # generation g + 1
    result = evo.finish(state)
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

import robots
from db.records import GenerationRecord
from engine import ga
from engine.jobspec import JobSpec
from engine.objectives import NAIVE_ROLES, MotionPair, Problem, similarity_from_sse
from engine.versions import versions
from motions.io import job_motion
from motions.matrix import ConversionMatrix
from motions.motion import Motion

TIE_BREAK = 1e-6
"""Weight of similarity in the separated method's stability phase: below one simulation step's worth of
time-to-fall fraction, so similarity only breaks ties between equally stable individuals."""

MotionSource = Callable[[str, str], Motion]
"""``(motion name, robot name) -> Motion``; by default :func:`motions.io.job_motion` (a file and the ideal beside
it, a user-library or a built-in motion)."""


@dataclass(frozen=True, eq=False)
class Evaluation:
    """A population's scores in one generation: fitness ``(P,)``, squared error per training pair
    ``(P, n_pairs)`` (rad²), and when simulated stability ``(P,)`` and times to fall ``(P, n_motions)`` (s)."""

    fitness: np.ndarray
    pair_sse: np.ndarray
    stability: np.ndarray | None
    time_to_fall: np.ndarray | None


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


class Evolution:
    """Runs one job. Construction loads motions and robots; stepping is pure given the state."""

    def __init__(self, spec: JobSpec, source: MotionSource | None = None, simulator: Any = None,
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
        self._pairs: dict[str, MotionPair] = {}
        for name in dict.fromkeys((*spec.train, *spec.test, *spec.stability_motions)):
            teacher = src(name, spec.teacher).resample_frames(spec.frames)
            try:
                ideal: Motion | None = src(name, spec.student)
            except KeyError:
                ideal = None
            if ideal is None and (name in spec.train):
                raise ValueError(f"training motion {name!r} has no ideal {spec.student} imitation")
            self._pairs[name] = self.problem.pair(name, teacher, ideal)
        self.train = [self._pairs[n] for n in spec.train]
        self.test = [self._pairs[n] for n in spec.test if self._pairs[n].ideal is not None]
        self.test_all = [self._pairs[n] for n in spec.test]
        self.stab = [self._pairs[n] for n in spec.stability_motions]
        self._sim = simulator
        self._stop_check: Callable[[], bool] | None = None
        self._memo: OrderedDict[bytes, np.ndarray] = OrderedDict()
        self._test_cache: tuple[bytes, float] = (b"", float("nan"))

    # ------------------------------------------------------------------ phases
    def phase(self, generation: int) -> tuple[str, list[MotionPair]]:
        """The objective (``similarity``, ``mixed`` or ``stability``) and training pairs of a generation."""
        s = self.spec
        if s.method == "separated" and generation >= s.generations:
            kind = "stability"
        elif s.method == "mixed":
            kind = "mixed"
        else:
            kind = "similarity"
        if s.multi == "sequential" and len(self.train) > 1:
            per = s.generations / len(self.train)
            k = min(int(min(generation, s.generations - 1) // per), len(self.train) - 1)
            return kind, [self.train[k]]
        return kind, self.train

    @property
    def simulator(self) -> Any:
        """The stability simulator: an :class:`engine.sim.Simulator` of :func:`sim_config`, built on first use,
        or the one given (e.g. an :class:`engine.cluster.ClusterSimulator`)."""
        if self._sim is None:
            from engine.sim import Simulator

            self._sim = Simulator(self.spec.student, sim_config(self.spec, self.sim_threads))
            self._sim.should_stop = self._stop_check
        return self._sim

    def interrupt_when(self, check: Callable[[], bool] | None) -> None:
        """Abandon a generation's stability simulation between two segments once ``check()`` is true:
        :meth:`initial` and :meth:`advance` then raise ``engine.sim.SimulationStopped`` and the state the
        caller holds (the last committed generation) stays valid. ``None`` removes the check."""
        self._stop_check = check
        if self._sim is not None:
            self._sim.should_stop = check

    # ------------------------------------------------------------------ stability
    def time_to_fall(self, pop: np.ndarray, pairs: Sequence[MotionPair]) -> np.ndarray:
        """``(P, len(pairs))`` time to fall (s) of each genome's converted motions; memoised per genome."""
        pop = np.atleast_2d(pop)
        keys = [g.tobytes() for g in pop]
        missing = [i for i, k in enumerate(keys) if k not in self._memo]
        uniq: dict[bytes, int] = {}
        for i in missing:
            uniq.setdefault(keys[i], i)
        if uniq:
            rows = list(uniq.values())
            sub = pop[rows]
            batches = [(self.problem.student_full(sub, p), p.rate_hz) for p in pairs]
            many = getattr(self.simulator, "time_to_fall_many", None)  # a cluster sends every motion's at once
            cols = many(batches) if many else [self.simulator.time_to_fall_batch(t, r) for t, r in batches]
            ttf = np.stack([np.asarray(c, dtype=float) for c in cols], axis=1)
            for r, k in enumerate(uniq):
                self._memo[k] = ttf[r]
            while len(self._memo) > 20_000:
                self._memo.popitem(last=False)
        return np.stack([self._memo[k] for k in keys])

    def stability(self, pop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(P,)`` stability (mean over stability motions of time to fall / episode length, in [0, 1]) and
        ``(P, n)`` the times to fall (s)."""
        ttf = self.time_to_fall(pop, self.stab)
        dur = np.array([self.episode_s(p) for p in self.stab])
        return np.clip(ttf / dur, 0.0, 1.0).mean(axis=1), ttf

    def episode_s(self, pair: MotionPair) -> float:
        """Length (s) of a stability episode: the motion plus the settle time, in whole physics steps; a
        converted motion that never falls has this time to fall."""
        return float(self.simulator.episode_duration_s(pair.frames, pair.rate_hz))

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, pop: np.ndarray, generation: int) -> Evaluation:
        """Fitness ``(P,)`` under the generation's objective, the per-pair squared errors behind it, and
        stability and times to fall if simulated."""
        kind, pairs = self.phase(generation)
        pair_sse = self.problem.pair_sse(pop, pairs)
        sim_ = similarity_from_sse(pair_sse.sum(axis=1))
        if kind == "similarity":
            return Evaluation(sim_, pair_sse, None, None)
        stab, ttf = self.stability(pop)
        if kind == "mixed":
            return Evaluation(sim_ * stab, pair_sse, stab, ttf)
        return Evaluation(stab + TIE_BREAK * sim_ / (1.0 + sim_), pair_sse, stab, ttf)

    def _record(self, state: ga.GAState, ev: Evaluation, wall_s: float) -> GenerationRecord:
        assert state.fitness is not None
        g = state.generation
        kind, pairs = self.phase(g)
        fit = state.fitness
        best = int(fit.argmax())
        test = None
        if self.test:
            key = state.population[best].tobytes()
            if self._test_cache[0] != key:  # elitism keeps the best for many generations: score it once
                sse = self.problem.pair_sse(state.population[best], self.test)[0]
                self._test_cache = (key, self.problem.concordance_from_sse(sse, self.test))
            test = self._test_cache[1]
        mean = float(fit.sum()) / fit.shape[0]
        dev = fit - mean
        return GenerationRecord(
            generation=g,
            phase=kind,
            training="+".join(p.name for p in pairs),
            best_fitness=float(fit[best]),
            mean_fitness=mean,
            std_fitness=math.sqrt(float(dev @ dev) / fit.shape[0]),
            min_fitness=float(fit.min()),
            train_concordance=self.problem.concordance_from_sse(ev.pair_sse[best], pairs),
            test_concordance=test,
            best_sse=float(ev.pair_sse[best].sum()),
            stability=None if ev.stability is None else float(ev.stability[best]),
            time_to_fall_s=None if ev.time_to_fall is None else float(ev.time_to_fall[best].mean()),
            wall_s=wall_s,
        )

    def initial(self) -> tuple[ga.GAState, GenerationRecord]:
        """Generation 0: a seeded random population, evaluated."""
        t0 = time.perf_counter()
        state = ga.init_state(self.spec.ga, self.problem.n_genes, self.spec.seed)
        ev = self.evaluate(state.population, 0)
        state = ga.tell(state, state.population, ev.fitness)
        return state, self._record(state, ev, time.perf_counter() - t0)

    def advance(self, state: ga.GAState) -> tuple[ga.GAState, GenerationRecord]:
        """Breed and evaluate the next generation.

        When the objective changes (the separated method's switch to stability, or sequential training
        switching motions), the current population is re-scored under the new objective before selection,
        so that "the final population continues" under it.
        """
        t0 = time.perf_counter()
        g_next = state.generation + 1
        if self.phase(g_next) != self.phase(state.generation):
            state = ga.tell(state, state.population, self.evaluate(state.population, g_next).fitness)
        offspring, state = ga.breed(state, self.spec.ga)
        ev = self.evaluate(offspring, g_next)
        state = ga.tell(state, offspring, ev.fitness)
        return state, self._record(state, ev, time.perf_counter() - t0)

    def done(self, state: ga.GAState) -> bool:
        return state.generation >= self.spec.total_generations - 1

    # ------------------------------------------------------------------ results
    def _test_ttf(self, genome: np.ndarray) -> tuple[float | None, float | None]:
        if not self.test_all:
            return None, None
        ttf = self.time_to_fall(genome, self.test_all)[0]
        return float(ttf.mean()), float(np.mean([self.episode_s(p) for p in self.test_all]))

    def baselines(self) -> tuple[Baseline, ...]:
        """The least-squares optimum of the similarity objective and the naive joint-for-joint copy."""
        out = []
        for name, genome in (
            ("least_squares", self.problem.least_squares(self.train)),
            ("naive_copy", self.problem.naive_copy(NAIVE_ROLES)),
        ):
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

    def finish(self, state: ga.GAState, with_baselines: bool = True) -> RunResult:
        """Score the last generation's best individual on training and test motions."""
        assert state.fitness is not None
        genome = state.best
        ttf, dur = self._test_ttf(genome)
        s = self.spec
        return RunResult(
            matrix=self.problem.matrix(
                genome, experiment=s.experiment, method=s.method, seed=s.seed, generation=state.generation,
                train=list(s.train), test=list(s.test), versions=versions(),
            ),
            fitness=float(state.fitness[state.best_index]),
            train_concordance=self.problem.concordance(genome, self.train),
            test_concordance=self.problem.concordance(genome, self.test) if self.test else None,
            train_rms_deg=self.problem.rms_deg(genome, self.train),
            test_rms_deg=self.problem.rms_deg(genome, self.test) if self.test else None,
            test_time_to_fall_s=ttf,
            test_duration_s=dur,
            baselines=self.baselines() if with_baselines else (),
        )
