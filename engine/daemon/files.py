"""The daemon's files next to the database (pid, log, state), its lock, and ``status`` (see
:mod:`engine.daemon`)."""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from db import Store

HEARTBEAT_S = 2.0
"""How often (s) a worker updates its job's ``heartbeat_at``, besides every commit."""
STALE_AFTER_S = 120.0
"""A running job whose heartbeat is older than this (s) has lost its worker (daemon workers beat every
:data:`HEARTBEAT_S`, a foreground ``imitate run`` as often from its own heartbeat thread)."""
MAX_WORKER_DEATHS = 3
"""A job whose worker process died this many times is failed instead of resumed again."""
POLL_S = 0.2
"""Seconds between two passes of the supervisor's loop (a signal wakes it at once)."""
STALE_CHECK_EVERY_S = 30.0
"""Seconds between two checks for stale jobs while the daemon runs."""
WORKER_PREFIX = "daemon:"
MAX_CLUSTER_TIMEOUT_S = 300.0
"""Longest ``--cluster-timeout`` (s): the daemon waits this long at most for the scheduler's first answer
(a signal ends the wait at once)."""
READY_MARGIN_S = 60.0
"""A background start waits for the daemon's report this long (s) beyond the cluster timeout."""


class DaemonError(RuntimeError):
    """A daemon that cannot be started, stopped or reached (the message says why and what to do)."""


def cores() -> int:
    """CPU cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def sim_threads_for(workers: int) -> int:
    """Simulator threads per worker so that all workers together use every core once."""
    return max(1, cores() // max(1, workers))


def host_prefix() -> str:
    """Start of the names of this host's daemon workers."""
    return f"{WORKER_PREFIX}{socket.gethostname()}:"


def worker_name(pid: int) -> str:
    """The name a worker process claims jobs under (``jobs.worker``)."""
    return f"{host_prefix()}{pid}"


@dataclass(frozen=True)
class DaemonFiles:
    """Where a database's daemon keeps its pid, log and state (next to the database)."""

    db: Path
    pid: Path
    log: Path
    state: Path

    @classmethod
    def for_db(cls, db: str | Path) -> DaemonFiles:
        p = Path(db).expanduser().resolve()
        d, stem = p.parent, p.stem
        return cls(db=p, pid=d / f"{stem}-daemon.pid", log=d / f"{stem}-daemon.log",
                   state=d / f"{stem}-daemon.json")


# ---------------------------------------------------------------------------------------------- the lock
def _try_lock(path: Path) -> int | None:
    """An fd holding the exclusive lock of ``path``, or None if another process holds it."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        return None
    try:  # the file may have been unlinked by an exiting daemon between our open and our lock
        same = os.fstat(fd).st_ino == os.stat(path).st_ino
    except FileNotFoundError:
        same = False
    if not same:
        os.close(fd)
        return _try_lock(path)
    return fd


def _read_pid(path: Path) -> int | None:
    try:
        text = path.read_text().strip()
    except OSError:
        return None
    return int(text) if text.isdigit() else None


def running_pid(files: DaemonFiles) -> int | None:
    """The pid of the daemon running for this database, or None (checks the lock, not just the file)."""
    try:
        fd = os.open(files.pid, os.O_RDONLY)
    except FileNotFoundError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return _read_pid(files.pid) or 0
    else:
        fcntl.flock(fd, fcntl.LOCK_UN)
        return None
    finally:
        os.close(fd)


def acquire_lock(files: DaemonFiles, wait_s: float = 1.0) -> int:
    """Take the database's daemon lock (retrying for ``wait_s``: a status check holds it for microseconds)."""
    deadline = time.monotonic() + wait_s
    while True:
        fd = _try_lock(files.pid)
        if fd is not None:
            return fd
        if time.monotonic() >= deadline:
            pid = _read_pid(files.pid)
            raise DaemonError(f"a daemon is already running for {files.db} (pid {pid or '?'}); "
                              f"stop it with `imitate daemon stop`")
        time.sleep(0.05)


# ---------------------------------------------------------------------------------------------- status
def status(db: str | Path) -> dict[str, Any]:
    """``{"running", "pid", "workers", "worker_pids", "sim_threads", "started_at", "db", "pid_file",
    "log_file", "jobs_running", "cluster"}`` of the database's daemon (``jobs_running``: ids of the jobs its
    workers run; ``cluster``: None, or its Dask cluster as engine.cluster.describe gives it, refreshed every
    few seconds)."""
    files = DaemonFiles.for_db(db)
    pid = running_pid(files)
    state: dict[str, Any] = {}
    if pid is not None:
        with contextlib.suppress(OSError, ValueError):
            state = json.loads(files.state.read_text())
    jobs: list[int] = []
    names = {worker_name(p) for p in state.get("worker_pids", [])}
    if pid is not None and names and files.db.exists():
        with contextlib.suppress(Exception), Store(files.db, readonly=True) as store:
            jobs = [int(r["id"]) for r in store.jobs(("running",)) if r["worker"] in names]
    return {
        "running": pid is not None,
        "pid": pid or None,
        "workers": int(state.get("workers", 0)) if pid is not None else 0,
        "worker_pids": list(state.get("worker_pids", [])) if pid is not None else [],
        "sim_threads": state.get("sim_threads"),
        "started_at": state.get("started_at"),
        "db": str(files.db),
        "pid_file": str(files.pid),
        "log_file": str(files.log),
        "jobs_running": jobs,
        "cluster": state.get("cluster") if pid is not None else None,
    }
