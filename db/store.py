"""The SQLite store: jobs, generations, population checkpoints, best individuals, events.

One writer per job (the worker running it) commits once per generation; readers (CLI, TUI) never block it
(WAL) and never see half a generation (one transaction writes the generation row, the population, the best
individual and the job's progress together). Every public method is one transaction.
"""

from __future__ import annotations

import json
import os
import sqlite3
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import sqlite_utils

from db.migrations import migrate

STATUSES = ("queued", "running", "paused", "done", "failed", "cancelled", "interrupted")
ACTIVE = ("queued", "running", "paused", "interrupted")
"""Statuses of a job that has not ended."""
RESUMABLE = ("queued", "interrupted")
"""Statuses a worker may claim."""

BUSY_TIMEOUT_MS = 10_000


class StoreError(RuntimeError):
    """A store operation that cannot be done (unknown job, a job in the wrong state)."""


def default_db_path() -> Path:
    """``$IMITATE_DB``, else ``$XDG_DATA_HOME/imitate/imitate.db`` (``~/.local/share`` by default)."""
    env = os.environ.get("IMITATE_DB")
    if env:
        return Path(env).expanduser()
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "imitate" / "imitate.db"


def connect(path: str | Path, readonly: bool = False) -> sqlite3.Connection:
    """Open the database with WAL, a busy timeout, foreign keys and ``synchronous=NORMAL``.

    Transactions are explicit (``isolation_level=None``); use :func:`transaction`.
    A read-only connection never creates the file and never migrates.
    """
    p = Path(path)
    if readonly:
        if not p.exists():
            raise FileNotFoundError(f"no imitate database at {p} (run a job or pass --db)")
        conn = sqlite3.connect(f"file:{p}?mode=ro", uri=True, isolation_level=None, timeout=BUSY_TIMEOUT_MS / 1000,
                               check_same_thread=False)
    else:
        p.parent.mkdir(parents=True, exist_ok=True)
        conn = sqlite3.connect(str(p), isolation_level=None, timeout=BUSY_TIMEOUT_MS / 1000,
                               check_same_thread=False)
    conn.row_factory = sqlite3.Row
    conn.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
    conn.execute("PRAGMA foreign_keys = ON")
    if not readonly:
        conn.execute("PRAGMA journal_mode = WAL")
        conn.execute("PRAGMA synchronous = NORMAL")
    return conn


@contextmanager
def transaction(conn: sqlite3.Connection, immediate: bool = True) -> Iterator[sqlite3.Connection]:
    """``BEGIN IMMEDIATE`` (or deferred) … ``COMMIT``, rolled back on any exception."""
    conn.execute("BEGIN IMMEDIATE" if immediate else "BEGIN")
    try:
        yield conn
    except BaseException:
        conn.execute("ROLLBACK")
        raise
    conn.execute("COMMIT")


def encode_array(a: np.ndarray) -> tuple[bytes, str, str]:
    """``(bytes, dtype, shape JSON)`` of a C-contiguous copy of ``a``."""
    arr = np.ascontiguousarray(a)
    return arr.tobytes(), arr.dtype.str, json.dumps(list(arr.shape))


def decode_array(blob: bytes, dtype: str, shape: str) -> np.ndarray:
    return np.frombuffer(blob, dtype=np.dtype(dtype)).reshape(json.loads(shape)).copy()


@dataclass(frozen=True)
class Checkpoint:
    """The population, fitness and RNG state committed with a generation."""

    job_id: int
    generation: int
    population: np.ndarray
    fitness: np.ndarray
    rng_state: dict[str, Any]


def _rng_to_json(state: dict[str, Any]) -> str:
    # PCG64 state integers exceed 64 bits; JSON keeps arbitrary-precision ints exactly.
    return json.dumps(state)


class Store:
    """All reads and writes of imitate's database."""

    def __init__(self, path: str | Path | None = None, readonly: bool = False) -> None:
        self.path = Path(path) if path is not None else default_db_path()
        self.readonly = readonly
        self.conn = connect(self.path, readonly=readonly)
        if not readonly:
            migrate(self.conn)
        self.db = sqlite_utils.Database(self.conn)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ jobs: writing
    def create_job(self, spec_json: dict[str, Any], population_every: int = 10, status: str = "queued",
                   worker: str | None = None, versions: dict[str, str] | None = None) -> int:
        """Queue a job (or create it already ``running`` for a foreground run); returns its id.

        ``versions`` (the libraries the run uses) is recorded for a job created ``running``; a queued job
        gets the versions of the worker that claims it (:meth:`claim_job`).
        """
        if population_every < 0:
            raise StoreError(f"population_every must be >= 0, got {population_every}")
        now = time.time()
        total = int(spec_json["generations"]) + (
            int(spec_json.get("stability_generations", 0)) if spec_json.get("method") == "separated" else 0
        )
        with transaction(self.conn):
            cur = self.conn.execute(
                "INSERT INTO jobs (spec, experiment, method, label, seed, total_generations, status, "
                "population_every, created_at, started_at, heartbeat_at, worker, versions) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    json.dumps(spec_json, sort_keys=True), spec_json["experiment"], spec_json["method"],
                    spec_json.get("label", ""), int(spec_json.get("seed", 0)), total, status, population_every,
                    now, now if status == "running" else None, now if status == "running" else None, worker,
                    json.dumps(versions, sort_keys=True) if versions and status == "running" else None,
                ),
            )
            job_id = int(cur.lastrowid or 0)
            self._event(job_id, "info", f"job created ({status})")
        return job_id

    def claim_job(self, worker: str, versions: dict[str, str] | None = None) -> sqlite3.Row | None:
        """Atomically take the oldest queued or interrupted job and mark it running for ``worker``.

        ``versions`` (the worker's libraries) replaces the job's recorded versions; a resume under other
        versions than the job ran with so far is logged, since the rest of the run may then differ bit for bit.
        """
        now = time.time()
        with transaction(self.conn):
            row = self.conn.execute(
                "SELECT id, status, versions FROM jobs WHERE status IN ('queued', 'interrupted') "
                "AND requested IS NULL ORDER BY (status = 'interrupted') DESC, id LIMIT 1"
            ).fetchone()
            if row is None:
                return None
            new = json.dumps(versions, sort_keys=True) if versions else row["versions"]
            self.conn.execute(
                "UPDATE jobs SET status = 'running', worker = ?, heartbeat_at = ?, "
                "started_at = COALESCE(started_at, ?), error = NULL, versions = ? WHERE id = ?",
                (worker, now, now, new, row["id"]),
            )
            verb = "resumed" if row["status"] == "interrupted" else "started"
            self._event(row["id"], "info", f"{verb} by worker {worker}")
            if row["versions"] and new != row["versions"]:
                self._event(row["id"], "warning", f"resumed with other versions than before: was "
                                                  f"{row['versions']}, now {new}; later generations may differ")
            return self.conn.execute("SELECT * FROM jobs WHERE id = ?", (row["id"],)).fetchone()

    def commit_generation(self, job_id: int, record: dict[str, Any], population: np.ndarray, fitness: np.ndarray,
                          rng_state: dict[str, Any], best_genome: np.ndarray, best_matrix: dict[str, Any],
                          worker: str | None = None) -> None:
        """Write one generation in one transaction: its record, checkpoint, best individual and progress.

        Keeps the population of every ``population_every``-th generation and always the latest one.
        Refuses (``StoreError``) if the job is no longer owned by ``worker`` (when given).
        """
        g = int(record["generation"])
        now = time.time()
        pop_b, pop_dt, pop_sh = encode_array(population)
        fit_b, fit_dt, fit_sh = encode_array(fitness)
        gen_b, gen_dt, gen_sh = encode_array(best_genome)
        with transaction(self.conn):
            job = self.conn.execute("SELECT worker, status, generation, population_every FROM jobs WHERE id = ?",
                                    (job_id,)).fetchone()
            if job is None:
                raise StoreError(f"no job {job_id}")
            if worker is not None and (job["worker"] != worker or job["status"] != "running"):
                raise StoreError(f"job {job_id} is not running under worker {worker} (it is {job['status']} "
                                 f"under {job['worker']})")
            if g != job["generation"] + 1:
                raise StoreError(f"job {job_id}: generation {g} does not follow the committed {job['generation']}")
            cols = ("generation", "phase", "training", "best_fitness", "mean_fitness", "std_fitness", "min_fitness",
                    "train_concordance", "test_concordance", "best_sse", "stability", "time_to_fall_s", "wall_s")
            self.conn.execute(
                f"INSERT INTO generations (job_id, {', '.join(cols)}, committed_at) "
                f"VALUES (?, {', '.join('?' for _ in cols)}, ?)",
                (job_id, *(record.get(c) for c in cols), now),
            )
            self.conn.execute(
                "INSERT INTO populations VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (job_id, g, pop_b, pop_dt, pop_sh, fit_b, fit_dt, fit_sh, _rng_to_json(rng_state)),
            )
            prev = job["generation"]
            every = job["population_every"]
            if prev >= 0 and not (every > 0 and prev % every == 0):
                self.conn.execute("DELETE FROM populations WHERE job_id = ? AND generation = ?", (job_id, prev))
            self.conn.execute(
                "INSERT INTO best VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (job_id, g, gen_b, gen_dt, gen_sh, json.dumps(best_matrix), record["best_fitness"],
                 record.get("train_concordance"), record.get("test_concordance"), record.get("time_to_fall_s")),
            )
            self.conn.execute("UPDATE jobs SET generation = ?, heartbeat_at = ? WHERE id = ?", (g, now, job_id))

    def finish_job(self, job_id: int, result: dict[str, Any]) -> None:
        with transaction(self.conn):
            self.conn.execute(
                "UPDATE jobs SET status = 'done', finished_at = ?, result = ?, requested = NULL WHERE id = ?",
                (time.time(), json.dumps(result), job_id),
            )
            self._event(job_id, "info", "done")

    def fail_job(self, job_id: int, error: str) -> None:
        with transaction(self.conn):
            self.conn.execute(
                "UPDATE jobs SET status = 'failed', finished_at = ?, error = ?, requested = NULL WHERE id = ?",
                (time.time(), error, job_id),
            )
            self._event(job_id, "error", f"failed: {error}")

    def set_status(self, job_id: int, status: str, message: str | None = None) -> None:
        """Set a job's status as its worker (paused / cancelled / interrupted), clearing the request."""
        if status not in STATUSES:
            raise StoreError(f"unknown status {status!r}; valid: {', '.join(STATUSES)}")
        with transaction(self.conn):
            ended = status in ("done", "failed", "cancelled")
            self.conn.execute(
                "UPDATE jobs SET status = ?, requested = NULL, finished_at = CASE WHEN ? THEN ? ELSE finished_at END "
                "WHERE id = ?",
                (status, ended, time.time(), job_id),
            )
            self._event(job_id, "info", message or status)

    def heartbeat(self, job_id: int, worker: str) -> None:
        with transaction(self.conn):
            self.conn.execute("UPDATE jobs SET heartbeat_at = ? WHERE id = ? AND worker = ?", (time.time(), job_id, worker))

    # ------------------------------------------------------------------ control requests (CLI / TUI)
    def request(self, job_id: int, action: str) -> str:
        """Pause, resume or cancel a job; returns its new status (or the requested action when running)."""
        with transaction(self.conn):
            row = self.conn.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None:
                raise StoreError(f"no job {job_id}")
            st = row["status"]
            if action == "cancel":
                if st in ("done", "failed", "cancelled"):
                    raise StoreError(f"job {job_id} is already {st}")
                if st == "running":
                    self.conn.execute("UPDATE jobs SET requested = 'cancel' WHERE id = ?", (job_id,))
                    self._event(job_id, "info", "cancel requested")
                    return "cancelling"
                self.conn.execute("UPDATE jobs SET status = 'cancelled', requested = NULL, finished_at = ? WHERE id = ?",
                                  (time.time(), job_id))
                self._event(job_id, "info", "cancelled")
                return "cancelled"
            if action == "pause":
                if st == "running":
                    self.conn.execute("UPDATE jobs SET requested = 'pause' WHERE id = ?", (job_id,))
                    self._event(job_id, "info", "pause requested")
                    return "pausing"
                if st in ("queued", "interrupted"):
                    self.conn.execute("UPDATE jobs SET status = 'paused', requested = NULL WHERE id = ?", (job_id,))
                    self._event(job_id, "info", "paused")
                    return "paused"
                raise StoreError(f"job {job_id} is {st}; only queued, interrupted or running jobs can be paused")
            if action == "resume":
                if st != "paused":
                    raise StoreError(f"job {job_id} is {st}; only paused jobs can be resumed")
                self.conn.execute("UPDATE jobs SET status = 'queued', requested = NULL WHERE id = ?", (job_id,))
                self._event(job_id, "info", "resumed (queued)")
                return "queued"
            raise StoreError(f"unknown action {action!r}; valid: pause, resume, cancel")

    def requested(self, job_id: int) -> str | None:
        row = self.conn.execute("SELECT requested FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return None if row is None else row["requested"]

    def recover_stale(self, stale_after_s: float, alive: set[str] | None = None) -> list[int]:
        """Mark running jobs whose heartbeat is older than ``stale_after_s`` (or whose worker is not in
        ``alive``, when given) as interrupted, so they resume from their last committed generation."""
        now = time.time()
        with transaction(self.conn):
            rows = self.conn.execute("SELECT id, worker, heartbeat_at FROM jobs WHERE status = 'running'").fetchall()
            ids = [
                r["id"] for r in rows
                if (r["heartbeat_at"] or 0) < now - stale_after_s or (alive is not None and r["worker"] not in alive)
            ]
            for i in ids:
                self.conn.execute("UPDATE jobs SET status = 'interrupted' WHERE id = ?", (i,))
                self._event(i, "warning", "worker gone (stale heartbeat or vanished process): will resume from the "
                                          "last committed generation")
        return ids

    def interrupt_jobs_of(self, worker: str, message: str, prefix: bool = False) -> list[int]:
        """Mark the running jobs of ``worker`` (or, with ``prefix``, of every worker whose name starts with
        it) interrupted, so they resume from their last committed generation; returns their ids."""
        with transaction(self.conn):
            if prefix:
                rows = self.conn.execute("SELECT id FROM jobs WHERE status = 'running' AND substr(worker, 1, ?) = ?",
                                         (len(worker), worker)).fetchall()
            else:
                rows = self.conn.execute("SELECT id FROM jobs WHERE status = 'running' AND worker = ?",
                                         (worker,)).fetchall()
            ids = [int(r["id"]) for r in rows]
            for i in ids:
                self.conn.execute("UPDATE jobs SET status = 'interrupted' WHERE id = ?", (i,))
                self._event(i, "warning", message)
        return ids

    def claimable(self) -> bool:
        """Whether a queued or interrupted job waits for a worker (a cheap read before :meth:`claim_job`)."""
        return self.conn.execute(
            "SELECT 1 FROM jobs WHERE status IN ('queued', 'interrupted') AND requested IS NULL LIMIT 1"
        ).fetchone() is not None

    # ------------------------------------------------------------------ events
    def _event(self, job_id: int | None, level: str, message: str) -> None:
        self.conn.execute("INSERT INTO events (job_id, at, level, message) VALUES (?, ?, ?, ?)",
                          (job_id, time.time(), level, message))

    def log(self, job_id: int | None, message: str, level: str = "info") -> None:
        with transaction(self.conn):
            self._event(job_id, level, message)

    def events(self, job_id: int, after_id: int = 0, limit: int = 1000) -> list[sqlite3.Row]:
        return self.conn.execute(
            "SELECT * FROM events WHERE job_id = ? AND id > ? ORDER BY id LIMIT ?", (job_id, after_id, limit)
        ).fetchall()

    # ------------------------------------------------------------------ reads
    def job(self, job_id: int) -> sqlite3.Row:
        row = self.conn.execute("SELECT * FROM jobs WHERE id = ?", (job_id,)).fetchone()
        if row is None:
            raise StoreError(f"no job {job_id} in {self.path}")
        return row

    def jobs(self, statuses: tuple[str, ...] | None = None) -> list[sqlite3.Row]:
        if statuses:
            q = f"SELECT * FROM jobs WHERE status IN ({', '.join('?' for _ in statuses)}) ORDER BY id"
            return self.conn.execute(q, statuses).fetchall()
        return self.conn.execute("SELECT * FROM jobs ORDER BY id").fetchall()

    def generations(self, job_id: int, since: int = -1) -> list[sqlite3.Row]:
        return self.conn.execute(
            "SELECT * FROM generations WHERE job_id = ? AND generation > ? ORDER BY generation", (job_id, since)
        ).fetchall()

    def best(self, job_id: int, generation: int | None = None) -> sqlite3.Row | None:
        if generation is None:
            return self.conn.execute(
                "SELECT * FROM best WHERE job_id = ? ORDER BY generation DESC LIMIT 1", (job_id,)
            ).fetchone()
        return self.conn.execute("SELECT * FROM best WHERE job_id = ? AND generation = ?", (job_id, generation)).fetchone()

    def latest_checkpoint(self, job_id: int) -> Checkpoint | None:
        """The committed population of the job's last generation (what a resume continues from)."""
        with transaction(self.conn, immediate=False):
            row = self.conn.execute(
                "SELECT p.* FROM populations p JOIN jobs j ON j.id = p.job_id AND j.generation = p.generation "
                "WHERE p.job_id = ?", (job_id,)
            ).fetchone()
        if row is None:
            return None
        return Checkpoint(
            job_id=job_id,
            generation=int(row["generation"]),
            population=decode_array(row["population"], row["population_dtype"], row["population_shape"]),
            fitness=decode_array(row["fitness"], row["fitness_dtype"], row["fitness_shape"]),
            rng_state=json.loads(row["rng_state"]),
        )

    def population_generations(self, job_id: int) -> list[int]:
        return [int(r[0]) for r in self.conn.execute(
            "SELECT generation FROM populations WHERE job_id = ? ORDER BY generation", (job_id,))]

    def snapshot(self, job_id: int) -> dict[str, Any]:
        """A consistent view of one job (job row, all generations, latest best) read in one transaction."""
        with transaction(self.conn, immediate=False):
            job = self.job(job_id)
            gens = self.generations(job_id)
            best = self.best(job_id)
        return {"job": job, "generations": gens, "best": best}
