"""The records the store keeps, defined once: job statuses and the per-generation record.

The SQL migrations (``db/migrations``) create the tables; everything else — the store's inserts, the JSON
shape of ``imitate show --history`` and the engine's :class:`GenerationRecord` — is derived from the
definitions here, and a test checks the migrated tables against them (tests/test_store.py).
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields
from typing import Any

# ---------------------------------------------------------------------------------------------- statuses
STATUSES: tuple[str, ...] = ("queued", "running", "paused", "done", "failed", "cancelled", "interrupted")
"""Every job status (the ``jobs.status`` CHECK constraint of migration 001 lists the same)."""
ENDED: tuple[str, ...] = ("done", "failed", "cancelled")
"""Statuses of a job that will not run again."""
ACTIVE: tuple[str, ...] = tuple(s for s in STATUSES if s not in ENDED)
"""Statuses of a job that has not ended: ``queued``, ``running``, ``paused``, ``interrupted``."""
CLAIMABLE: tuple[str, ...] = ("queued", "interrupted")
"""Statuses a worker may claim (when no pause or cancel is pending): new jobs and jobs to resume."""
REQUESTS: tuple[str, ...] = ("pause", "cancel")
"""Control requests a running job's worker obeys (``jobs.requested``)."""


def sql_list(values: tuple[str, ...]) -> str:
    """``('a', 'b')`` as an SQL list literal, for statuses in queries (the values are our own constants)."""
    return "(" + ", ".join(f"'{v}'" for v in values) + ")"


# ---------------------------------------------------------------------------------------------- generations
@dataclass(frozen=True)
class GenerationRecord:
    """What a run records for every generation (angles rad, times s, concordance %).

    Attributes:
        generation: 0-based generation number.
        phase: the objective of the generation (``similarity``, ``mixed``, ``stability``).
        training: the training motions of the generation, joined with ``+``.
        best_fitness, mean_fitness, std_fitness, min_fitness: fitness statistics of the population.
        train_concordance: the best individual's concordance (%) on the generation's training motions.
        test_concordance: its concordance (%) on the test motions, or None without test motions.
        best_sse: its squared error summed over the training motions (rad²).
        stability: its stability in [0, 1] when the generation simulated, else None.
        time_to_fall_s: its mean time to fall (s) when simulated, else None.
        wall_s: wall time the generation took (s).
        front: the pareto method's first front (JSON, engine.pareto.front_json), else None.
    """

    generation: int
    phase: str
    training: str
    best_fitness: float
    mean_fitness: float
    std_fitness: float
    min_fitness: float
    train_concordance: float
    test_concordance: float | None
    best_sse: float
    stability: float | None
    time_to_fall_s: float | None
    wall_s: float
    front: str | None = None

    def to_json(self) -> dict[str, Any]:
        """The record as a JSON object keyed by :data:`GENERATION_FIELDS` (non-finite floats become None)."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k,
                v in asdict(self).items()}


GENERATION_FIELDS: tuple[str, ...] = tuple(f.name for f in fields(GenerationRecord))
"""The record's fields, in order: the ``generations`` table's columns besides its key and commit time."""
GENERATION_OPTIONAL: tuple[str, ...] = tuple(f.name for f in fields(GenerationRecord)
                                             if f.default is not MISSING)
"""Fields a generation record may leave out (stored as NULL): the pareto method's ``front``."""
GENERATION_COLUMNS: tuple[str, ...] = ("job_id",
                                       *(f for f in GENERATION_FIELDS if f not in GENERATION_OPTIONAL),
                                       "committed_at", *GENERATION_OPTIONAL)
"""Every column of the ``generations`` table, in order (later migrations' columns last); also the keys of a
``show --history`` row."""
