"""The JSON shapes the CLI (``imitate jobs/show/logs --json``) and the TUI show, built from store rows.

The ``*_view`` functions are pure: they take rows (``sqlite3.Row`` or any mapping with the table's columns)
and return plain dicts of JSON values. The ``read_*`` functions fetch the rows a view needs from a
:class:`~db.store.Store` in one read transaction (so a view never mixes two generations) and build it.

Shapes (times are Unix seconds, durations seconds, concordance in percent):

- job summary (``imitate jobs``): ``{"id", "experiment", "method", "label", "status", "requested",
  "generation", "generations", "best_concordance", "test_concordance", "time_to_fall_s", "stands", "eta_s",
  "created_at", "started_at", "finished_at", "worker", "error"}``; ``generation`` is the last committed one
  (-1 before generation 0), ``generations`` the total the job will record, ``requested`` a pending
  ``pause``/``cancel`` or null.
- job detail (``imitate show``): ``{"id", "status", "requested", "experiment", "method", "label",
  "generation", "generations", "eta_s", "population_every", "created_at", "started_at", "finished_at",
  "worker", "spec": {...}, "best": {"generation", "concordance", "test_concordance", "fitness",
  "time_to_fall_s", "matrix": {...}} | null, "headline": {"best_concordance", "test_concordance",
  "time_to_fall_s", "stands"} (see :func:`headline`: the result's numbers once done), "result": {...} | null,
  "error"}``, plus ``"history"``: one dict per generation row with all its columns, when asked for.
- event (``imitate logs``): ``{"id", "at", "level", "message"}``.
"""

from __future__ import annotations

import json
import math
import sqlite3
from collections.abc import Mapping, Sequence
from typing import Any

from db.errors import StoreError
from db.records import ENDED, GENERATION_COLUMNS
from db.store import Store, transaction

Row = Mapping[str, Any] | sqlite3.Row

ETA_WINDOW = 10
"""ETA uses the mean wall time of this many most recent generations."""

__all__ = ["ENDED"]  # re-exported: callers test ``status in views.ENDED``


def _num(v: Any) -> float | None:
    """A finite float or None (NaN and infinities are not JSON)."""
    if v is None:
        return None
    f = float(v)
    return f if math.isfinite(f) else None


def eta_s(status: str, generation: int, generations: int, recent_wall_s: Sequence[float]) -> float | None:
    """Seconds of computing left: remaining generations x the mean wall time of ``recent_wall_s``.

    ``0.0`` for a finished job, ``None`` for a failed or cancelled one or when no generation has run yet.
    """
    if status == "done":
        return 0.0
    if status in ENDED:
        return None
    walls = [w for w in (_num(x) for x in recent_wall_s) if w is not None]
    if not walls:
        return None
    remaining = max(0, generations - 1 - generation)
    return remaining * (sum(walls) / len(walls))


def _job_eta(job: Row, recent_wall_s: Sequence[float]) -> float | None:
    """:func:`eta_s` of a job; unknown (None) while a separated job is still in its similarity phase, whose
    generations say nothing of what the stability generations ahead will cost."""
    spec = json.loads(job["spec"])
    if (job["status"] not in ENDED and spec.get("method") == "separated"
            and int(job["generation"]) < int(spec.get("generations", 0)) - 1):
        return None
    return eta_s(job["status"], int(job["generation"]), int(job["total_generations"]), recent_wall_s)


def best_view(best: Row | None) -> dict[str, Any] | None:
    """The best individual of the job's last committed generation, or None before generation 0."""
    if best is None:
        return None
    return {
        "generation": int(best["generation"]),
        "concordance": _num(best["train_concordance"]),
        "test_concordance": _num(best["test_concordance"]),
        "fitness": _num(best["fitness"]),
        "time_to_fall_s": _num(best["time_to_fall_s"]),
        "matrix": json.loads(best["matrix"]),
    }


STANDS_TOLERANCE = 1e-9
"""A time to fall within this (s, or as a stability fraction) of the episode's length is one that stands."""


def headline(job: Row, best: Row | None) -> dict[str, float | bool | None]:
    """A job's headline numbers: ``best_concordance``, ``test_concordance``, ``time_to_fall_s``, and
    ``stands``: whether that time to fall is the whole episode (the motion never fell; null if not simulated).

    While a job runs they are its best individual's in the last committed generation (time to fall only
    when that generation was simulated). Once it is done they are its result's: concordance over all
    training motions and on the test motions, and the time to fall of the converted test motion — the
    numbers ``imitate run`` reports.
    """
    result = json.loads(job["result"]) if job["result"] else None
    if job["status"] == "done" and result is not None:
        ttf, episode = _num(result.get("test_time_to_fall_s")), _num(result.get("test_duration_s"))
        return {"best_concordance": _num(result.get("train_concordance")),
                "test_concordance": _num(result.get("test_concordance")), "time_to_fall_s": ttf,
                "stands": None if ttf is None or episode is None else ttf >= episode - STANDS_TOLERANCE}
    if best is None:
        return {"best_concordance": None, "test_concordance": None, "time_to_fall_s": None, "stands": None}
    # the generation's stability is the mean over its motions of time to fall / episode length: 1 if all stand
    stability = _num(best["stability"]) if "stability" in best.keys() else None  # noqa: SIM118 - a Row
    return {"best_concordance": _num(best["train_concordance"]),
            "test_concordance": _num(best["test_concordance"]),
            "time_to_fall_s": _num(best["time_to_fall_s"]),
            "stands": None if stability is None or best["time_to_fall_s"] is None
            else stability >= 1.0 - STANDS_TOLERANCE}


def job_summary_view(job: Row, best: Row | None, recent_wall_s: Sequence[float] = ()) -> dict[str, Any]:
    """One row of ``imitate jobs`` (its numbers: :func:`headline`)."""
    return {
        "id": int(job["id"]),
        "experiment": job["experiment"],
        "method": job["method"],
        "label": job["label"],
        "status": job["status"],
        "requested": job["requested"],
        "generation": int(job["generation"]),
        "generations": int(job["total_generations"]),
        **job_pair(job),
        **headline(job, best),
        "eta_s": _job_eta(job, recent_wall_s),
        "created_at": job["created_at"],
        "started_at": job["started_at"],
        "finished_at": job["finished_at"],
        "worker": job["worker"],
        "error": job["error"],
    }


DEFAULT_PAIR = {"teacher": "hoap2", "student": "khr2hv"}
"""The robots of a job whose spec names none (the paper's pair; ``engine.jobspec.JobSpec``'s defaults)."""


def job_pair(job: Row) -> dict[str, str]:
    """``{"teacher", "student"}``: the robots of a job, from its spec."""
    try:
        spec = json.loads(job["spec"])
    except (TypeError, ValueError):
        return dict(DEFAULT_PAIR)
    if not isinstance(spec, dict):
        return dict(DEFAULT_PAIR)
    return {k: str(spec.get(k) or v) for k, v in DEFAULT_PAIR.items()}


def generation_view(row: Row) -> dict[str, Any]:
    """One generation row: the keys of :data:`db.records.GENERATION_COLUMNS` (non-finite floats become
    None)."""
    return {k: (_num(row[k]) if isinstance(row[k], float) else row[k]) for k in GENERATION_COLUMNS}


def job_detail_view(job: Row, best: Row | None, recent_wall_s: Sequence[float] = (),
                    history: Sequence[Row] | None = None) -> dict[str, Any]:
    """``imitate show``: the job, its spec, its best individual, its result; ``history`` when given."""
    out: dict[str, Any] = {
        "id": int(job["id"]),
        "status": job["status"],
        "requested": job["requested"],
        "experiment": job["experiment"],
        "method": job["method"],
        "label": job["label"],
        "generation": int(job["generation"]),
        "generations": int(job["total_generations"]),
        "eta_s": _job_eta(job, recent_wall_s),
        "population_every": int(job["population_every"]),
        "created_at": job["created_at"],
        "started_at": job["started_at"],
        "finished_at": job["finished_at"],
        "worker": job["worker"],
        "spec": json.loads(job["spec"]),
        "best": best_view(best),
        "headline": headline(job, best),
        "result": None if job["result"] is None else json.loads(job["result"]),
        "error": job["error"],
        "versions": None if job["versions"] is None else json.loads(job["versions"]),
    }
    if history is not None:
        out["history"] = [generation_view(r) for r in history]
    return out


def event_view(row: Row) -> dict[str, Any]:
    """One line of a job's log."""
    return {"id": int(row["id"]), "at": float(row["at"]), "level": str(row["level"]),
            "message": _text(row["message"])}


def _text(v: Any) -> str:
    """A TEXT column's value as text, even if damage turned it into a BLOB or a number."""
    return v.decode("utf-8", errors="replace") if isinstance(v, bytes) else str(v)


# ---------------------------------------------------------------------------------------------- reads
def _recent_wall(store: Store, job_id: int) -> list[float]:
    # Only generations of the latest phase: the separated method's stability generations cost thousands
    # of times its similarity generations, so mixing the two would make the ETA meaningless.
    return [float(r[0]) for r in store.conn.execute(
        "SELECT wall_s FROM generations WHERE job_id = ? AND phase = (SELECT phase FROM generations "
        "WHERE job_id = ? ORDER BY generation DESC LIMIT 1) ORDER BY generation DESC LIMIT ?",
        (job_id, job_id, ETA_WINDOW))]


def _best_at(store: Store, job_id: int, generation: int) -> sqlite3.Row | None:
    # The best row of the job's last committed generation: committed in the same transaction as
    # jobs.generation. with the generation's stability, which says whether its time to fall is one that stands
    row: sqlite3.Row | None = store.conn.execute(
        "SELECT b.*, g.stability FROM best b LEFT JOIN generations g ON g.job_id = b.job_id "
        "AND g.generation = b.generation WHERE b.job_id = ? AND b.generation = ?",
        (job_id, generation)).fetchone()
    return row


_DAMAGE = (ValueError, KeyError, TypeError, IndexError, AttributeError)
"""What building a view from rows a damaged file garbled can raise (a BLOB where text was, bad JSON, …)."""


def _unreadable(store: Store, what: str, e: Exception) -> StoreError:
    return StoreError(f"database {store.path}: {what} has unreadable data ({type(e).__name__}: {e}); the "
                      f"file may be damaged: check it with `sqlite3 {store.path} 'PRAGMA integrity_check'` "
                      "and restore a backup")


def read_jobs(store: Store, statuses: tuple[str, ...] | None = None) -> list[dict[str, Any]]:
    """Every job (or those with one of ``statuses``) as job summaries, oldest first, in one read."""
    with transaction(store.conn, immediate=False):
        try:
            return [job_summary_view(j, _best_at(store, j["id"], j["generation"]),
                                     _recent_wall(store, j["id"]))
                    for j in store.jobs(statuses)]
        except _DAMAGE as e:
            raise _unreadable(store, "a job", e) from e


def read_job(store: Store, job_id: int, history: bool = False) -> dict[str, Any]:
    """One job's detail view (raises ``StoreError`` naming the database if there is no such job)."""
    with transaction(store.conn, immediate=False):
        job = store.job(job_id)
        try:
            return job_detail_view(job, _best_at(store, job_id, job["generation"]),
                                   _recent_wall(store, job_id),
                                   store.generations(job_id) if history else None)
        except _DAMAGE as e:
            raise _unreadable(store, f"job {job_id}", e) from e


def read_events(store: Store, job_id: int, after_id: int = 0, limit: int = 1000) -> list[dict[str, Any]]:
    """A job's log lines after event ``after_id`` (for ``--follow``: pass the last id seen)."""
    store.job(job_id)  # a clear error for an unknown job
    try:
        return [event_view(r) for r in store.events(job_id, after_id=after_id, limit=limit)]
    except _DAMAGE as e:
        raise _unreadable(store, f"the log of job {job_id}", e) from e


def originals_warning(result: Mapping[str, Any] | None) -> str | None:
    """The warning a cross-validation result needs when none of its held-out motions' ideals (Kondo's
    originals on the KHR-2HV, their retargeted versions on another robot) stands on the student: a
    conversion cannot be judged by standing where the ideal itself falls. None otherwise (also for a result
    that is not a cv one)."""
    if not isinstance(result, Mapping) or result.get("kind") != "cv":
        return None
    orig = (result.get("summary") or {}).get("original") or {}
    of, stands = orig.get("of"), orig.get("stands")
    if not isinstance(of, int) or of <= 0 or stands != 0:
        return None
    student = _text(result.get("student") or "khr2hv")
    return (f"warning: none of the {of} ideals stands on {student} (0 of {of}), so its stability numbers "
            f"mean nothing: even the motion itself falls on this robot; judge the conversions by concordance")
