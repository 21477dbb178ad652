"""The stability side of a run (mixed into :class:`engine.evolution.Evolution`): every rollout of a genome's
converted motions on the nominal and the perturbed robots, cached per genome and motion, and the balance
score computed from them (engine.balance_fitness; docs/stability.md)."""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from typing import Any

import numpy as np

from engine import balance_fitness as bf
from engine.balance_fitness import STAND_EPS_S
from engine.jobspec import JobSpec
from engine.objectives import Problem, TrainingExample


class Rollouts:
    """The rollouts and scores of :class:`engine.evolution.Evolution` (which sets the attributes below and
    provides the simulators and episode lengths)."""

    spec: JobSpec
    problem: Problem
    stab: list[TrainingExample]
    # genome -> motion -> (time to fall s, min support margin m) on the nominal robot
    _memo: OrderedDict[bytes, dict[str, tuple[float, float]]]
    # genome -> motion -> (K, 2) the same on the K perturbed robots
    _memo_robust: OrderedDict[bytes, dict[str, np.ndarray]]
    # the kinematic self-collision replay, the student's artefact pairs, genome -> motion -> fraction
    _collisions: tuple[Any, set[tuple[str, str]], OrderedDict[bytes, dict[str, float]]] | None

    @property
    def simulator(self) -> Any:
        """The nominal robot's simulator."""
        raise NotImplementedError

    @property
    def perturbed_simulators(self) -> list[Any]:
        """The robustness option's simulators, one per perturbation."""
        raise NotImplementedError

    def episode_s(self, example: TrainingExample) -> float:
        """Length (s) of a stability episode of ``example``."""
        raise NotImplementedError

    @property
    def _margins(self) -> bool:
        """Whether the job's balance score needs the rollouts' support margins."""
        return self.spec.objective.balance == "margin"

    def _play(self, sim: Any, targets: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
        """``(B,)`` times to fall (s) and ``(B,)`` minimum support margins (m; NaN when the job does not use
        them) of ``targets (B, frames, dof)`` on one simulator."""
        if not self._margins:
            ttf = np.asarray(sim.time_to_fall_batch(targets, rate_hz), dtype=float)
            return ttf, np.full(ttf.shape, np.nan)
        try:
            ttf, margin = sim.time_to_fall_batch(targets, rate_hz, margins=True)
        except TypeError as e:  # a simulator without the support-margin measure
            raise ValueError(f"objective.balance = 'margin' needs a simulator that measures support margins "
                             f"(engine.sim time_to_fall_batch(..., margins=True)): {e}") from None
        return np.asarray(ttf, dtype=float), np.asarray(margin, dtype=float)

    def _nominal(self, keys: list[bytes], pop: np.ndarray, examples: Sequence[TrainingExample]) -> None:
        """Fill the nominal memo (genome -> motion -> (time to fall s, min margin m)) for every genome and
        motion not in it; a cluster simulator gets every motion's batch at once."""
        memo = self._memo
        todo: list[tuple[TrainingExample, dict[bytes, int]]] = []
        for p in examples:
            uniq: dict[bytes, int] = {}
            for i, k in enumerate(keys):
                if p.name not in memo.get(k, {}):
                    uniq.setdefault(k, i)
            if uniq:
                todo.append((p, uniq))
        if not todo:
            return
        sim = self.simulator
        batches = [(self.problem.student_full(pop[list(u.values())], p), p.rate_hz) for p, u in todo]
        if not self._margins:  # a cluster simulator sends every motion's batch at once
            cols = [(np.asarray(c, dtype=float), np.full(len(c), np.nan))
                    for c in sim.time_to_fall_many(batches)]
        else:
            cols = [self._play(sim, t, r) for t, r in batches]
        for (p, uniq), (ttf, margin) in zip(todo, cols, strict=True):
            for r, k in enumerate(uniq):
                memo.setdefault(k, {})[p.name] = (float(ttf[r]), float(margin[r]))

    def _perturbed_runs(self, keys: list[bytes], pop: np.ndarray,
                        examples: Sequence[TrainingExample]) -> None:
        """Fill the robust memo (genome -> motion -> ``(K, 2)`` times to fall and margins on the perturbed
        robots). A genome whose nominal run fell is not run: its nominal result stands for every
        perturbation (the worst over the robots cannot be better than a fall's time anyway)."""
        sims = self.perturbed_simulators
        memo = self._memo_robust
        for p in examples:
            dur = self.episode_s(p)
            uniq: dict[bytes, int] = {}
            for i, k in enumerate(keys):
                if p.name in memo.get(k, {}):
                    continue
                nominal = self._memo[k][p.name]
                if nominal[0] < dur - STAND_EPS_S:
                    memo.setdefault(k, {})[p.name] = np.tile(nominal, (len(sims), 1))
                else:
                    uniq.setdefault(k, i)
            if not uniq:
                continue
            targets = self.problem.student_full(pop[list(uniq.values())], p)
            runs = [self._play(sim, targets, p.rate_hz) for sim in sims]
            for r, k in enumerate(uniq):
                memo.setdefault(k, {})[p.name] = np.array([[t[r], m[r]] for t, m in runs])

    def rollouts(self, pop: np.ndarray, examples: Sequence[TrainingExample],
                 robust: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """``(P, len(examples), S)`` times to fall (s) and minimum support margins (m, NaN when the job does
        not measure them) of each genome's converted motions on S robots: the nominal one, then (``robust``
        with the robustness option) the K perturbed ones. Memoised per genome and motion."""
        pop = np.atleast_2d(pop)
        keys = [g.tobytes() for g in pop]
        self._nominal(keys, pop, examples)
        perturbed = robust and self.spec.objective.robustness > 0
        if perturbed:
            self._perturbed_runs(keys, pop, examples)
        S = 1 + (self.spec.objective.robustness if perturbed else 0)
        out = np.empty((len(keys), len(examples), S, 2))
        for i, k in enumerate(keys):
            for j, p in enumerate(examples):
                out[i, j, 0] = self._memo[k][p.name]
                if perturbed:
                    out[i, j, 1:] = self._memo_robust[k][p.name]
        for memo in (self._memo, self._memo_robust):
            while len(memo) > 20_000:
                memo.popitem(last=False)
        return out[..., 0], out[..., 1]

    def time_to_fall(self, pop: np.ndarray, examples: Sequence[TrainingExample],
                     robust: bool = False) -> np.ndarray:
        """``(P, len(examples))`` time to fall (s) of each genome's converted motions; memoised per genome and
        motion (a genome simulated on the stability motions is simulated again on a test motion).

        ``robust``: with the robustness option, the worst (shortest) time to fall over the nominal and the
        perturbed robots instead of the nominal robot's."""
        ttf, _ = self.rollouts(pop, examples, robust)
        return ttf.min(axis=2)

    def balance(self, pop: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The balance score over the stability motions (engine.balance_fitness): ``(P,)`` the score,
        ``(P, n)`` the worst time to fall (s) of each motion over the robots, and ``(P,)`` whether the
        genome stands on every stability motion on every robot."""
        o = self.spec.objective
        ttf, margin = self.rollouts(pop, self.stab, robust=True)
        dur = np.array([self.episode_s(p) for p in self.stab])
        per = bf.motion_scores(ttf, dur[None, :, None], margin if self._margins else None, o.balance,
                               o.margin_scale_m)
        score = bf.over_perturbations(per, o.robust_quantile)
        if o.speed_penalty > 0:
            st, pop2 = self.problem.student, np.atleast_2d(pop)
            fast = np.stack([bf.speed_over_fraction(self.problem.student_full(pop2, p), p.rate_hz,
                                                    st.lower_rad, st.upper_rad, st.max_velocity_rad_s)
                             for p in self.stab], axis=1)
            score = bf.penalised(score, fast, o.speed_penalty)
        if o.collision_penalty > 0:
            score = bf.penalised(score, self.collision_fractions(pop, self.stab), o.collision_penalty)
        standing = np.asarray(np.all(bf.stands(ttf, dur[None, :, None]), axis=(1, 2)), dtype=bool)
        return bf.over_motions(score, o.stability), ttf.min(axis=2), standing

    def collision_fractions(self, pop: np.ndarray, examples: Sequence[TrainingExample]) -> np.ndarray:
        """``(P, len(examples))`` the fraction of each converted motion's frames with a self-collision that is
        not one of the student's artefact pairs (engine.feasibility; kinematic, memoised per genome)."""
        if self._collisions is None:
            from engine.feasibility import CollisionModel, load_artefacts

            st = self.problem.student
            self._collisions = (CollisionModel(st), load_artefacts(st)[0], OrderedDict())
        cm, known, memo = self._collisions
        pop = np.atleast_2d(pop)
        out = np.empty((len(pop), len(examples)))
        for j, p in enumerate(examples):
            full = self.problem.student_full(pop, p)
            for i, g in enumerate(pop):
                cell = memo.setdefault(g.tobytes(), {})
                if p.name not in cell:
                    cell[p.name] = bf.collision_fraction(cm, known, full[i])
                out[i, j] = cell[p.name]
        while len(memo) > 20_000:
            memo.popitem(last=False)
        return out

    def stability(self, pop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(P,)`` stability and ``(P, n)`` the times to fall (s) over the stability motions.

        With ``objective.balance = "time"`` (the default) each motion's time to fall is taken as a fraction of
        its episode length, in [0, 1]; stability is their mean (``objective.stability = "mean"``, the
        paper's) or their minimum (``"worst"``). With the robustness option each time to fall is the worst
        over the nominal and the perturbed robots. ``"margin"`` scores stands in (1, 2) by their support
        margin (:meth:`balance`)."""
        score, ttf, _ = self.balance(pop)
        return score, ttf

