"""NSGA-II over similarity and the balance score (``method = "pareto"``), with pymoo's sorting.

Both objectives are maximised: the similarity of eq. (1) (engine.objectives) and the balance score
(engine.balance_fitness). One generation is the GA's breeding (engine.ga, no elitism) of ``P`` offspring
from the ``P`` survivors, then NSGA-II's survival: parents and offspring together are sorted into
non-dominated fronts (pymoo's ``NonDominatedSorting``) and, within a front, by crowding distance (pymoo's
``calc_crowding_distance``); the first ``P`` survive. The survivors' scalar fitness is their place in that
order (:func:`selection_fitness`), so the GA's tournament is NSGA-II's crowded-comparison tournament, and the
GA's state (population, fitness, RNG) remains the whole checkpoint: a resumed run is bit for bit the same.

**The matrix taken away** (:func:`chosen_index`): among the first front, the most similar point that stands
on every training (stability) motion on every robot (nominal and perturbed); if no point of the front stands
everywhere, the point with the highest balance score (similarity breaking ties).
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting


def ranks(similarity: np.ndarray, balance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(N,)`` the non-dominated front of each point (0 the best) and ``(N,)`` its crowding distance within
    its front (``inf`` at a front's ends), both objectives maximised."""
    F = -np.column_stack([np.asarray(similarity, dtype=float), np.asarray(balance, dtype=float)])
    rank = np.empty(len(F), dtype=int)
    crowd = np.empty(len(F))
    for r, idx in enumerate(NonDominatedSorting().do(F)):
        idx = np.sort(np.asarray(idx, dtype=int))
        rank[idx] = r
        crowd[idx] = calc_crowding_distance(F[idx]) if len(idx) > 2 else np.inf
    return rank, crowd


def order(similarity: np.ndarray, balance: np.ndarray) -> np.ndarray:
    """``(N,)`` indices in NSGA-II's order: by front, then by decreasing crowding distance (a stable sort, so
    ties keep their index order and the result is deterministic)."""
    rank, crowd = ranks(similarity, balance)
    return np.lexsort((-crowd, rank))


def selection_fitness(n: int) -> np.ndarray:
    """``(n,)`` the scalar fitness of ``n`` survivors listed in NSGA-II's order: ``(n - i) / n`` for the
    ``i``-th, so a tournament picks the best front, then the least crowded."""
    return (n - np.arange(n, dtype=float)) / n


def survive(similarity: np.ndarray, balance: np.ndarray, n: int) -> np.ndarray:
    """``(n,)`` indices of the ``n`` NSGA-II survivors of ``N >= n`` points, in NSGA-II's order."""
    return order(similarity, balance)[:n]


def front(similarity: np.ndarray, balance: np.ndarray) -> np.ndarray:
    """Indices of the first (non-dominated) front, in increasing order."""
    rank, _ = ranks(similarity, balance)
    return np.flatnonzero(rank == 0)


def chosen_index(similarity: np.ndarray, balance: np.ndarray, stands_everywhere: np.ndarray) -> int:
    """The point taken away (module docstring): the most similar point of the first front that stands
    everywhere, else the front's most balanced point. Ties go to the lower index."""
    sim = np.asarray(similarity, dtype=float)
    bal = np.asarray(balance, dtype=float)
    f = front(sim, bal)
    ok = f[np.asarray(stands_everywhere, dtype=bool)[f]]
    if ok.size:
        return int(ok[np.lexsort((-bal[ok], -sim[ok]))[0]])
    return int(f[np.lexsort((-sim[f], -bal[f]))[0]])


def front_json(indices: np.ndarray, similarity: np.ndarray, balance: np.ndarray,
               stands_everywhere: np.ndarray, chosen: int) -> str:
    """The front as stored in a generation record: a JSON list of ``{"index", "similarity", "balance",
    "stands", "chosen"}`` (``index``: the row in that generation's population), by decreasing similarity."""
    rows = sorted(((int(i), float(similarity[i]), float(balance[i]), bool(stands_everywhere[i]))
                   for i in indices), key=lambda r: (-r[1], r[0]))
    return json.dumps([{"index": i, "similarity": s, "balance": b, "stands": st, "chosen": i == chosen}
                       for i, s, b, st in rows])


def read_front(text: str | None) -> list[dict[str, Any]]:
    """The front stored by :func:`front_json` (``[]`` for a generation without one)."""
    return [] if not text else list(json.loads(text))


def dominates(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether point ``a`` (similarity, balance) Pareto-dominates ``b`` (both maximised)."""
    return a[0] >= b[0] and a[1] >= b[1] and (a[0] > b[0] or a[1] > b[1])
