"""The SQLite store: jobs, generations, population checkpoints, best individuals, events.

One writer per job (the worker running it) commits once per generation; readers (CLI, TUI) never block it
(WAL) and never see half a generation (one transaction writes the generation row, the population, the best
individual and the job's progress together). Every public method is one transaction.

Inserts name their columns (:meth:`Store._insert`) in plain SQL, one transaction per generation
(``bench/bench_store.py`` measures a commit against positional inserts); the tests use sqlite-utils to
read the migrated schema back.

Errors: a file that is not an imitate database (empty, truncated, corrupt, another program's) raises
:class:`StoreError` naming the file and what to do, at open or, for damage found later, from any method used
in a ``with Store(...)`` block (``sqlite3.Error`` is translated on exit). :mod:`db.errors` holds the error
type and :func:`~db.errors.is_storage_error`, which tells a failing disk (full, I/O error, locked,
read-only), after which the operation may succeed later, from a bug.

(About 540 lines, most of them :class:`Store`: one class whose methods are each one transaction on one
connection and schema; split by table, a generation's commit, which writes four tables at once, would
span modules.)
"""

from __future__ import annotations

import json
import os
import sqlite3
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from db.errors import StoreError, database_error
from db.migrations import migrate
from db.records import CLAIMABLE, ENDED, GENERATION_FIELDS, GENERATION_OPTIONAL, STATUSES, sql_list

if TYPE_CHECKING:  # numpy loads when arrays are read or written: `imitate jobs` and the TUI's polls read none
    import numpy as np

BUSY_TIMEOUT_MS = 10_000

def default_db_path() -> Path:
    """``$IMITATE_DB``, else ``imitate.db`` in the data folder (:func:`db.paths.user_data_dir`:
    ``$IMITATE_DATA_DIR``, else ``$XDG_DATA_HOME/imitate``, ``~/.local/share`` by default), so one
    ``IMITATE_DATA_DIR`` holds the database beside the motions and robots."""
    env = os.environ.get("IMITATE_DB")
    if env:
        return Path(env).expanduser()
    from db.paths import user_data_dir

    return user_data_dir() / "imitate.db"


def connect(path: str | Path, readonly: bool = False) -> sqlite3.Connection:
    """Open the database with WAL, a busy timeout, foreign keys and ``synchronous=NORMAL``.

    Transactions are explicit (``isolation_level=None``); use :func:`transaction`.
    A read-only connection never creates the file and never migrates.
    """
    p = Path(path)
    if readonly:
        if not p.exists():
            raise FileNotFoundError(f"no imitate database at {p} (run a job or pass --db)")
        conn = sqlite3.connect(f"file:{p}?mode=ro", uri=True, isolation_level=None,
                               timeout=BUSY_TIMEOUT_MS / 1000,
                               check_same_thread=False)
    else:
        p.parent.mkdir(parents=True, exist_ok=True)
        conn = sqlite3.connect(str(p), isolation_level=None, timeout=BUSY_TIMEOUT_MS / 1000,
                               check_same_thread=False)
    conn.row_factory = sqlite3.Row
    conn.text_factory = _text
    conn.execute(f"PRAGMA busy_timeout = {BUSY_TIMEOUT_MS}")
    conn.execute("PRAGMA foreign_keys = ON")
    if not readonly:
        conn.execute("PRAGMA journal_mode = WAL")
        conn.execute("PRAGMA synchronous = NORMAL")
    return conn


def _text(raw: bytes) -> str:
    """A TEXT value; text that is not UTF-8 (a damaged page) is a :class:`sqlite3.DataError`, not a crash."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise sqlite3.DataError(f"the file holds text that is not UTF-8 ({e.reason} at byte "
                                f"{e.start})") from None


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
    import numpy as np

    arr = np.ascontiguousarray(a)
    return arr.tobytes(), arr.dtype.str, json.dumps(list(arr.shape))


def decode_array(blob: bytes, dtype: str, shape: str) -> np.ndarray:
    import numpy as np

    return np.frombuffer(blob, dtype=np.dtype(dtype)).reshape(json.loads(shape)).copy()


@dataclass(frozen=True)
class Checkpoint:
    """The population, fitness and RNG state committed with a generation."""

    job_id: int
    generation: int
    population: np.ndarray
    fitness: np.ndarray
    rng_state: dict[str, Any]


def _rng_to_json(state: Mapping[str, Any]) -> str:
    # PCG64 state integers exceed 64 bits; JSON keeps arbitrary-precision ints exactly.
    return json.dumps(state)


def _zero_length(path: Path) -> bool:
    """An existing file of 0 bytes with no write-ahead log holding anything (a database in WAL mode has its
    header in the main file from its first moment, so this is never a database imitate wrote)."""
    try:
        if path.stat().st_size:
            return False
    except OSError:
        return False
    wal = path.with_name(path.name + "-wal")
    return not (wal.is_file() and wal.stat().st_size)


class Store:
    """All reads and writes of imitate's database.

    Opening checks that the file is an imitate database (a writable store migrates it; a new file becomes
    one); anything else (a zero-length file too) raises :class:`StoreError` naming the file and what to do.
    :func:`db.checked.open_checked` adds ``PRAGMA quick_check``, the rule every command follows.
    """

    def __init__(self, path: str | Path | None = None, readonly: bool = False) -> None:
        self.path = Path(path) if path is not None else default_db_path()
        self.readonly = readonly
        if _zero_length(self.path):  # readers and writers alike: never initialised in place
            raise StoreError(f"database {self.path} is empty, not an imitate database (a file of 0 bytes); "
                             f"pass the right --db (or $IMITATE_DB), or move the file aside so that imitate "
                             f"starts a new one")
        try:
            self.conn = connect(self.path, readonly=readonly)
        except (sqlite3.Error, UnicodeDecodeError) as e:
            raise database_error(self.path, e) from e
        try:
            self._check_schema()
            if not readonly:
                migrate(self.conn)
        # SQLite's message may quote a damaged schema's bytes
        except (sqlite3.Error, UnicodeDecodeError) as e:
            self.conn.close()
            raise database_error(self.path, e) from e
        except StoreError:
            self.conn.close()
            raise

    def _check_schema(self) -> None:
        tables = {r[0] for r in self.conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if "schema_migrations" in tables:
            return
        if self.readonly or tables:
            what = "is empty" if not tables else f"has other tables ({', '.join(sorted(tables)[:5])})"
            raise StoreError(f"database {self.path} {what}, not an imitate database; pass the right --db (or "
                             f"$IMITATE_DB), or move the file aside so that imitate starts a new one")

    def close(self) -> None:
        self.conn.close()

    def _insert(self, table: str, row: dict[str, Any]) -> int:
        """``INSERT INTO table (its keys) VALUES (…)`` inside the caller's transaction; returns the rowid."""
        cols = ", ".join(row)
        cur = self.conn.execute(f"INSERT INTO {table} ({cols}) VALUES ({', '.join('?' for _ in row)})",
                                tuple(row.values()))
        return int(cur.lastrowid or 0)

    def __enter__(self) -> Store:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: object) -> None:
        self.close()
        if isinstance(exc, sqlite3.Error):
            raise database_error(self.path, exc) from exc

    def quick_check(self) -> list[str]:
        """``PRAGMA quick_check``: the problems SQLite finds in the file (empty when it is sound). Reads every
        page, so it takes about as long as reading the file."""
        rows = [str(r[0]) for r in self.conn.execute("PRAGMA quick_check")]
        if rows == ["ok"]:
            return []
        lines = (ln.strip() for r in rows for ln in r.splitlines())
        return [ln for ln in lines if ln and not ln.startswith("*** in database")]

    # ------------------------------------------------------------------ jobs: writing
    def create_job(self, spec_json: dict[str, Any], population_every: int = 10, status: str = "queued",
                   worker: str | None = None, versions: dict[str, str] | None = None) -> int:
        """Queue a job (or create it already ``running`` for a foreground run); returns its id.

        ``versions`` (the libraries the run uses) is recorded for a job created ``running``; a queued job
        gets the versions of the worker that claims it (:meth:`claim_job`).
        """
        return self.create_jobs([spec_json], population_every, status, worker, versions)[0]

    def create_jobs(self, specs_json: Sequence[dict[str, Any]], population_every: int = 10,
                    status: str = "queued",
                    worker: str | None = None, versions: dict[str, str] | None = None) -> list[int]:
        """Queue several jobs in one transaction (all or none); returns their ids (see :meth:`create_job`)."""
        if population_every < 0:
            raise StoreError(f"population_every must be >= 0, got {population_every}")
        if status not in ("queued", "running"):
            raise StoreError(f"a job is created queued or running, not {status!r}")
        now = time.time()
        running = status == "running"
        ids = []
        with transaction(self.conn):
            for spec_json in specs_json:
                total = int(spec_json["total_generations"]) if "total_generations" in spec_json else (
                    int(spec_json["generations"])
                    + (int(spec_json.get("stability_generations",
                                         0)) if spec_json.get("method") == "separated" else 0)
                )  # a spec may say its total (a cross-validation: every fold's generations)
                job_id = self._insert("jobs", {
                    "spec": json.dumps(spec_json, sort_keys=True), "experiment": spec_json["experiment"],
                    "method": spec_json["method"], "label": spec_json.get("label", ""),
                    "seed": int(spec_json.get("seed", 0)), "total_generations": total, "status": status,
                    "population_every": population_every, "created_at": now,
                    "started_at": now if running else None,
                    "heartbeat_at": now if running else None, "worker": worker,
                    "versions": json.dumps(versions, sort_keys=True) if versions and running else None,
                })
                self._event(job_id, "info", f"job created ({status})")
                ids.append(job_id)
        return ids

    def claim_job(self, worker: str, versions: dict[str, str] | None = None) -> sqlite3.Row | None:
        """Atomically take the oldest queued or interrupted job and mark it running for ``worker``.

        ``versions`` (the worker's libraries) replaces the job's recorded versions; a resume under other
        versions than the job ran with so far is logged, since the rest of the run may then differ bit for
        bit.
        """
        now = time.time()
        with transaction(self.conn):
            row = self.conn.execute(
                f"SELECT id, status, versions FROM jobs WHERE status IN {sql_list(CLAIMABLE)} "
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
                                                  f"{row['versions']}, now {new}; later generations may "
                                                  "differ")
            return self.conn.execute("SELECT * FROM jobs WHERE id = ?", (row["id"],)).fetchone()

    def commit_generation(self, job_id: int, record: dict[str, Any], population: np.ndarray,
                          fitness: np.ndarray,
                          rng_state: Mapping[str, Any], best_genome: np.ndarray, best_matrix: dict[str, Any],
                          worker: str | None = None) -> None:
        """Write one generation in one transaction: its record, checkpoint, best individual and progress.

        Keeps the population of every ``population_every``-th generation and always the latest one.
        Refuses (``StoreError``) if the job is no longer owned by ``worker`` (when given).
        """
        missing = [c for c in GENERATION_FIELDS if c not in record and c not in GENERATION_OPTIONAL]
        if missing:
            raise StoreError(f"job {job_id}: the generation record lacks {', '.join(missing)}")
        g = int(record["generation"])
        now = time.time()
        pop_b, pop_dt, pop_sh = encode_array(population)
        fit_b, fit_dt, fit_sh = encode_array(fitness)
        gen_b, gen_dt, gen_sh = encode_array(best_genome)
        with transaction(self.conn):
            job = self.conn.execute("SELECT worker, status, generation, population_every FROM jobs WHERE id "
                                    "= ?",
                                    (job_id,)).fetchone()
            if job is None:
                raise StoreError(f"no job {job_id} in {self.path}")
            if worker is not None and (job["worker"] != worker or job["status"] != "running"):
                raise StoreError(f"job {job_id} is not running under worker {worker} (it is {job['status']} "
                                 f"under {job['worker']})")
            if g != job["generation"] + 1:
                raise StoreError(f"job {job_id}: generation {g} does not follow the committed "
                                 f"{job['generation']}")
            self._insert("generations", {"job_id": job_id, **{c: record.get(c) for c in GENERATION_FIELDS},
                                         "committed_at": now})
            self._insert("populations", {
                "job_id": job_id, "generation": g, "population": pop_b, "population_dtype": pop_dt,
                "population_shape": pop_sh, "fitness": fit_b, "fitness_dtype": fit_dt,
                "fitness_shape": fit_sh,
                "rng_state": _rng_to_json(rng_state),
            })
            prev = job["generation"]
            every = job["population_every"]
            if prev >= 0 and not (every > 0 and prev % every == 0):
                self.conn.execute("DELETE FROM populations WHERE job_id = ? AND generation = ?",
                                  (job_id, prev))
            self._insert("best", {
                "job_id": job_id, "generation": g, "genome": gen_b, "genome_dtype": gen_dt,
                "genome_shape": gen_sh,
                "matrix": json.dumps(best_matrix), "fitness": record["best_fitness"],
                "train_concordance": record["train_concordance"],
                "test_concordance": record["test_concordance"],
                "time_to_fall_s": record["time_to_fall_s"],
            })
            self.conn.execute("UPDATE jobs SET generation = ?, heartbeat_at = ? WHERE id = ?",
                              (g, now, job_id))

    def _end(self, job_id: int, status: str, message: str, level: str, worker: str | None,
             **cols: Any) -> bool:
        """Set a job's status (clearing its request; ``finished_at`` when it ended) and log ``message``;
        with ``worker``, only if that worker still runs the job. Returns whether the job was changed."""
        if status not in STATUSES:
            raise StoreError(f"unknown status {status!r}; valid: {', '.join(STATUSES)}")
        sets = ["status = ?", "requested = NULL", *(f"{c} = ?" for c in cols)]
        values: list[Any] = [status, *cols.values()]
        args: list[Any]
        if status in ENDED:
            sets.append("finished_at = ?")
            values.append(time.time())
        where, args = "id = ?", [job_id]
        if worker is not None:
            where += " AND worker = ? AND status = 'running'"
            args.append(worker)
        with transaction(self.conn):
            changed = self.conn.execute(f"UPDATE jobs SET {', '.join(sets)} WHERE {where}",
                                        (*values, *args)).rowcount
            if changed:
                self._event(job_id, level, message)
            elif worker is not None:
                self._event(job_id, "warning",
                            f"worker {worker} no longer runs this job; not recorded: {message}")
        return bool(changed)

    def finish_job(self, job_id: int, result: dict[str, Any], worker: str | None = None) -> bool:
        """Mark a job done with its result (``worker``: only if it still runs it)."""
        return self._end(job_id, "done", "done", "info", worker, result=json.dumps(result))

    def fail_job(self, job_id: int, error: str, worker: str | None = None) -> bool:
        """Mark a job failed with the reason (``worker``: only if it still runs it)."""
        return self._end(job_id, "failed", f"failed: {error}", "error", worker, error=error)

    def set_status(self, job_id: int, status: str, message: str | None = None, level: str = "info",
                   worker: str | None = None) -> bool:
        """Set a job's status as its worker (paused / cancelled / interrupted), clearing the request
        (``worker``: only if it still runs the job)."""
        return self._end(job_id, status, message or status, level, worker)

    def heartbeat(self, job_id: int, worker: str) -> None:
        with transaction(self.conn):
            self.conn.execute("UPDATE jobs SET heartbeat_at = ? WHERE id = ? AND worker = ?",
                              (time.time(), job_id, worker))

    # ------------------------------------------------------------------ control requests (CLI / TUI)
    def request(self, job_id: int, action: str) -> str:
        """Pause, resume or cancel a job; returns its new status (or the requested action when running)."""
        with transaction(self.conn):
            row = self.conn.execute("SELECT status FROM jobs WHERE id = ?", (job_id,)).fetchone()
            if row is None:
                raise StoreError(f"no job {job_id} in {self.path}")
            st = row["status"]
            if action == "cancel":
                if st in ENDED:
                    raise StoreError(f"job {job_id} is already {st}")
                if st == "running":
                    self.conn.execute("UPDATE jobs SET requested = 'cancel' WHERE id = ?", (job_id,))
                    self._event(job_id, "info", "cancel requested")
                    return "cancelling"
                self.conn.execute("UPDATE jobs SET status = 'cancelled', requested = NULL, finished_at = ? "
                                  "WHERE id = ?",
                                  (time.time(), job_id))
                self._event(job_id, "info", "cancelled")
                return "cancelled"
            if action == "pause":
                if st == "running":
                    self.conn.execute("UPDATE jobs SET requested = 'pause' WHERE id = ?", (job_id,))
                    self._event(job_id, "info", "pause requested")
                    return "pausing"
                if st in CLAIMABLE:
                    self.conn.execute("UPDATE jobs SET status = 'paused', requested = NULL WHERE id = ?",
                                      (job_id,))
                    self._event(job_id, "info", "paused")
                    return "paused"
                raise StoreError(f"job {job_id} is {st}; only queued, interrupted or running jobs can be "
                                 "paused")
            if action == "resume":
                if st != "paused":
                    raise StoreError(f"job {job_id} is {st}; only paused jobs can be resumed")
                self.conn.execute("UPDATE jobs SET status = 'queued', requested = NULL WHERE id = ?",
                                  (job_id,))
                self._event(job_id, "info", "resumed (queued)")
                return "queued"
            raise StoreError(f"unknown action {action!r}; valid: pause, resume, cancel")

    def requested(self, job_id: int) -> str | None:
        row = self.conn.execute("SELECT requested FROM jobs WHERE id = ?", (job_id,)).fetchone()
        return None if row is None else row["requested"]

    def _interrupt(self, rows: Sequence[sqlite3.Row], message: str) -> list[int]:
        """Inside a transaction: end the running jobs ``rows`` (``id``, ``requested``) whose worker is gone.

        A job resumes from its last committed generation (``interrupted``), unless a pause or cancel was
        pending: the request is then applied, as its worker would have (``paused``, so that ``resume`` works;
        ``cancelled``)."""
        ids = []
        for r in rows:
            req = r["requested"]
            status = {"pause": "paused", "cancel": "cancelled"}.get(req, "interrupted")
            self.conn.execute(
                "UPDATE jobs SET status = ?, requested = NULL, finished_at = CASE WHEN ? THEN ? ELSE "
                "finished_at END WHERE id = ?", (status, status in ENDED, time.time(), r["id"]))
            self._event(r["id"], "warning",
                        message if req is None else f"{message.split(':')[0]}: {status} as requested")
            ids.append(int(r["id"]))
        return ids

    def recover_stale(self, stale_after_s: float, alive: set[str] | None = None,
                      now: float | None = None) -> list[int]:
        """End running jobs whose heartbeat is older than ``stale_after_s`` at ``now`` (Unix s, default the
        current time), or whose worker is not in ``alive`` when given: interrupted, so they resume from their
        last committed generation (or paused / cancelled if that was pending)."""
        now = time.time() if now is None else now
        with transaction(self.conn):
            rows = self.conn.execute("SELECT id, worker, heartbeat_at, requested FROM jobs WHERE status = "
                                     "'running'"
                                     ).fetchall()
            stale = [
                r
                for r in rows
                if (r["heartbeat_at"] or 0) < now - stale_after_s
                or (alive is not None and r["worker"] not in alive)
            ]
            return self._interrupt(stale,
                                   "worker gone (stale heartbeat or vanished process): will resume from the "
                                          "last committed generation")

    def interrupt_jobs_of(self, worker: str, message: str, prefix: bool = False) -> list[int]:
        """End the running jobs of ``worker`` (or, with ``prefix``, of every worker whose name starts with
        it): interrupted, so they resume from their last committed generation (paused or cancelled if that
        was pending); returns their ids."""
        with transaction(self.conn):
            if prefix:
                rows = self.conn.execute("SELECT id, requested FROM jobs WHERE status = 'running' "
                                         "AND substr(worker, 1, ?) = ?", (len(worker), worker)).fetchall()
            else:
                rows = self.conn.execute("SELECT id, requested FROM jobs WHERE status = 'running' AND worker "
                                         "= ?",
                                         (worker,)).fetchall()
            return self._interrupt(rows, message)

    def claimable(self) -> bool:
        """Whether a queued or interrupted job waits for a worker (a cheap read before :meth:`claim_job`)."""
        return self.conn.execute(
            f"SELECT 1 FROM jobs WHERE status IN {sql_list(CLAIMABLE)} AND requested IS NULL LIMIT 1"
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
            "SELECT * FROM generations WHERE job_id = ? AND generation > ? ORDER BY generation",
            (job_id, since)
        ).fetchall()

    def best(self, job_id: int, generation: int | None = None) -> sqlite3.Row | None:
        if generation is None:
            return self.conn.execute(
                "SELECT * FROM best WHERE job_id = ? ORDER BY generation DESC LIMIT 1", (job_id,)
            ).fetchone()
        return self.conn.execute("SELECT * FROM best WHERE job_id = ? AND generation = ?",
                                 (job_id, generation)).fetchone()

    def latest_checkpoint(self, job_id: int) -> Checkpoint | None:
        """The committed population of the job's last generation (what a resume continues from)."""
        with transaction(self.conn, immediate=False):
            row = self.conn.execute(
                "SELECT p.* FROM populations p JOIN jobs j ON j.id = p.job_id AND j.generation = "
                "p.generation WHERE p.job_id = ?", (job_id,)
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
