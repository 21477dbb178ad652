"""The daemon: N worker processes that run queued jobs from one database, supervised.

The package: :mod:`engine.daemon.files` (the pid, log and state files, the lock, ``status``),
:mod:`engine.daemon.client` (starting a detached daemon, stopping one) and :mod:`engine.daemon.supervisor`
(the foreground loop that runs and replaces the worker processes). Every name is importable from
``engine.daemon`` as before.

Files, next to the database ``<dir>/<name>.db``:

- ``<dir>/<name>-daemon.pid``: the daemon's pid, locked (``flock``) for as long as it runs, so a second
  daemon for the same database refuses to start, and a stale file after a crash is harmless;
- ``<dir>/<name>-daemon.log``: the log of a background daemon and its workers (appended);
- ``<dir>/<name>-daemon.json``: ``{"pid", "workers", "worker_pids", "sim_threads", "started_at", "db",
  "log", "cluster"}``, rewritten when a worker is replaced or the cluster changes, removed at exit.

Life cycle:

- start: mark the jobs of this host's dead daemon workers, and running jobs whose heartbeat is older than
  ``stale_after_s``, interrupted; start ``workers`` processes (engine.daemon_worker), each with BLAS pinned to
  one thread and ``sim_threads = max(1, cores // workers)`` simulator threads;
- a worker that dies (a crash, SIGKILL) has its job marked interrupted and is replaced; the job resumes from
  its last committed generation on the next free worker (a job whose worker died ``MAX_WORKER_DEATHS`` times
  is failed instead, so a crashing job cannot loop forever);
- the first SIGTERM or SIGINT asks every worker to stop: within one simulation segment (engine.worker) it
  drops the generation in progress, keeps its last committed one and marks its job interrupted; the daemon
  exits 0 when they have. A second signal kills the workers and exits at once (the generations in progress
  are recomputed on the next start). Signal handlers only count signals, except while the daemon waits for
  its Dask scheduler's first answer: then a signal ends the wait and the daemon exits, having changed
  nothing. A background start that gets no report in time stops the detached daemon (SIGTERM, then
  SIGKILL), so it never stays registered as running.
- the database is checked (``PRAGMA quick_check``) before anything starts: the daemon refuses a damaged file
  with a message naming it and what to do. While running, a database error (disk full) never stops the
  daemon: it is logged, and what could not be recorded is caught up by the stale check.
"""

from __future__ import annotations

from engine.daemon.client import start_background, stop
from engine.daemon.files import (
    HEARTBEAT_S,
    MAX_CLUSTER_TIMEOUT_S,
    MAX_WORKER_DEATHS,
    POLL_S,
    READY_MARGIN_S,
    STALE_AFTER_S,
    STALE_CHECK_EVERY_S,
    WORKER_PREFIX,
    DaemonError,
    DaemonFiles,
    acquire_lock,
    cores,
    host_prefix,
    running_pid,
    sim_threads_for,
    status,
    worker_name,
)
from engine.daemon.supervisor import (
    QUICK_DEATH_S,
    Supervisor,
    configure_logging,
    open_checked,
    worker_command,
)

__all__ = ["HEARTBEAT_S", "MAX_CLUSTER_TIMEOUT_S", "MAX_WORKER_DEATHS", "POLL_S", "QUICK_DEATH_S",
           "READY_MARGIN_S", "STALE_AFTER_S", "STALE_CHECK_EVERY_S", "WORKER_PREFIX", "DaemonError",
           "DaemonFiles", "Supervisor", "acquire_lock", "configure_logging", "cores", "host_prefix",
           "open_checked", "running_pid", "sim_threads_for", "start_background", "status", "stop",
           "worker_command", "worker_name"]
