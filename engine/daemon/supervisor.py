"""The supervisor: the daemon's foreground loop, its worker processes and its cluster (see
:mod:`engine.daemon`)."""

from __future__ import annotations

import contextlib
import json
import logging
import os
import select
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import FrameType
from typing import Any

from db import Store, StoreError
from engine.cluster import CONNECT_TIMEOUT_S, ClusterError, Monitor
from engine.cluster import ENV_VAR as CLUSTER_ENV
from engine.daemon.files import (
    HEARTBEAT_S,
    MAX_CLUSTER_TIMEOUT_S,
    MAX_WORKER_DEATHS,
    POLL_S,
    STALE_AFTER_S,
    STALE_CHECK_EVERY_S,
    DaemonError,
    DaemonFiles,
    acquire_lock,
    cores,
    host_prefix,
    sim_threads_for,
    worker_name,
)

log = logging.getLogger("imitate.daemon")

# ---------------------------------------------------------------------------------------------- supervisor
@dataclass
class _Worker:
    slot: int
    proc: subprocess.Popen[bytes]
    started: float

    @property
    def name(self) -> str:
        return worker_name(self.proc.pid)


@dataclass
class _Slot:
    quick_deaths: int = 0
    spawn_at: float = 0.0


QUICK_DEATH_S = 5.0
"""A worker that dies sooner than this (s) after its start is restarted with a growing delay (2, 4, … 30
s)."""


def worker_command(db: Path, threads: int, parent: int, heartbeat_s: float) -> list[str]:
    """The command line of a daemon worker process (engine.daemon_worker)."""
    return [sys.executable, "-m", "engine.daemon_worker", "--db", str(db), "--threads", str(threads),
            "--parent", str(parent), "--heartbeat", str(heartbeat_s)]


@dataclass
class Supervisor:
    """Runs the daemon in the current process until it is told to stop (foreground mode).

    :meth:`run` takes the lock, checks the database, calls :meth:`start` (the workers), then :meth:`step`
    every :data:`POLL_S` until it returns an exit code. Tests drive :meth:`start` and :meth:`step` directly
    with their own clocks and worker commands, without sleeping.

    Attributes:
        db: the database path.
        workers: number of worker processes.
        stale_after_s: heartbeat age after which another process's running job counts as abandoned.
        heartbeat_s: how often a worker beats for its job (s), also during a long generation.
        ready_fd: a pipe to report ``ok <pid>`` or ``error: <message>`` to (background start).
        clock: monotonic seconds, for restart delays and the stale-check period (default ``time.monotonic``).
        wall: Unix seconds, compared with the jobs' ``heartbeat_at`` (default ``time.time``).
        command: ``(slot) -> argv`` of a worker process (default :func:`worker_command`).
        signals: SIGTERM/SIGINT received so far (the handlers only count them).
        cluster: a Dask scheduler address (engine.cluster): the workers simulate there; checked at start,
            waiting at most ``cluster_timeout_s`` for an answer.
    """

    db: Path
    workers: int = field(default_factory=cores)
    stale_after_s: float = STALE_AFTER_S
    heartbeat_s: float = HEARTBEAT_S
    ready_fd: int | None = None
    clock: Callable[[], float] = time.monotonic
    wall: Callable[[], float] = time.time
    command: Callable[[int], list[str]] | None = None
    cluster: str | None = None
    cluster_timeout_s: float = CONNECT_TIMEOUT_S
    signals: int = 0
    stopping: bool = False
    _procs: list[_Worker] = field(default_factory=list)
    _slots: dict[int, _Slot] = field(default_factory=dict)
    _deaths: dict[int, int] = field(default_factory=dict)
    _last_stale_check: float = 0.0

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise DaemonError(f"--workers must be >= 1, got {self.workers}")
        if not 0 < self.cluster_timeout_s <= MAX_CLUSTER_TIMEOUT_S:
            raise DaemonError(f"--cluster-timeout must be in (0, {MAX_CLUSTER_TIMEOUT_S:g}] s, got "
                              f"{self.cluster_timeout_s}")
        if not 0 < self.heartbeat_s < self.stale_after_s:
            raise DaemonError(f"the heartbeat ({self.heartbeat_s} s) must be > 0 and shorter than the stale "
                              f"age ({self.stale_after_s} s)")
        self.files = DaemonFiles.for_db(self.db)
        self.sim_threads = sim_threads_for(self.workers)
        self.started_at = self.wall()
        self._monitor: Monitor | None = None
        self._cluster_written: Any = None
        self._connecting = False

    # ------------------------------------------------------------------ signals
    def _on_signal(self, signum: int, _frame: FrameType | None) -> None:
        self.signals += 1
        if self._connecting:  # nothing has changed yet: end the wait for the scheduler at once
            self._connecting = False
            raise DaemonError(f"stopped by {signal.Signals(signum).name} while waiting for the Dask "
                              f"scheduler at {self.cluster}; nothing was changed")

    # ------------------------------------------------------------------ workers
    @property
    def worker_pids(self) -> list[int]:
        return [w.proc.pid for w in self._procs]

    def _spawn(self, slot: int) -> _Worker:
        env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1",
                   NUMEXPR_NUM_THREADS="1")
        env.pop(CLUSTER_ENV, None)
        if self.cluster:
            env[CLUSTER_ENV] = self.cluster
        cmd = (self.command(slot) if self.command is not None
               else worker_command(self.files.db, self.sim_threads, os.getpid(), self.heartbeat_s))
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, env=env)
        w = _Worker(slot, proc, self.clock())
        self._procs.append(w)
        log.info("worker %d started: pid %d, %d simulator thread(s)", slot, proc.pid, self.sim_threads)
        return w

    def _tell(self, w: _Worker, line: str) -> None:
        with contextlib.suppress(BrokenPipeError, OSError, ValueError):
            assert w.proc.stdin is not None
            w.proc.stdin.write(line.encode() + b"\n")
            w.proc.stdin.flush()

    def _reap(self, store: Store) -> None:
        for w in list(self._procs):
            rc = w.proc.poll()
            if rc is None:
                continue
            self._procs.remove(w)
            with contextlib.suppress(OSError):
                assert w.proc.stdin is not None
                w.proc.stdin.close()
            how = f"killed by {signal.Signals(-rc).name}" if rc < 0 else f"exit code {rc}"
            (log.info if rc == 0 and self.stopping else log.warning)("worker %d (pid %d) ended: %s", w.slot,
                                                                      w.proc.pid, how)
            self._jobs_of_dead_worker(store, w, how)
            if not self.stopping:
                s = self._slots.setdefault(w.slot, _Slot())
                quick = self.clock() - w.started < QUICK_DEATH_S
                s.quick_deaths = s.quick_deaths + 1 if quick else 0
                s.spawn_at = self.clock() + (min(30.0, 2.0 ** s.quick_deaths) if quick else 0.0)

    def _jobs_of_dead_worker(self, store: Store, w: _Worker, how: str) -> None:
        """Interrupt the jobs a dead worker ran (failing one whose workers died :data:`MAX_WORKER_DEATHS`
        times). If the database refuses, the jobs keep their stale heartbeat and a later stale check
        (:meth:`step`) interrupts them."""
        try:
            jobs = store.interrupt_jobs_of(w.name, f"worker {w.name} died ({how}): will resume from the last "
                                                   "committed generation")
            for job in jobs:
                self._deaths[job] = n = self._deaths.get(job, 0) + 1
                if n >= MAX_WORKER_DEATHS:
                    store.fail_job(job, f"its worker process died {n} times while running it (last: {how})")
                    log.error("job %d failed: worker died %d times", job, n)
                else:
                    log.warning("job %d interrupted by the death of worker pid %d; it will resume", job,
                                w.proc.pid)
        except (sqlite3.Error, StoreError) as e:
            log.error("cannot record the death of worker pid %d in %s (%s); its job is resumed once its "
                      "heartbeat is stale (%.0f s)", w.proc.pid, self.files.db, e, self.stale_after_s)

    def _respawn(self) -> bool:
        busy = {w.slot for w in self._procs}
        changed = False
        for slot in range(self.workers):
            s = self._slots.setdefault(slot, _Slot())
            if slot not in busy and self.clock() >= s.spawn_at:
                self._spawn(slot)
                changed = True
        return changed

    def _write_state(self) -> None:
        state = {"pid": os.getpid(), "workers": self.workers, "worker_pids": self.worker_pids,
                 "sim_threads": self.sim_threads, "started_at": self.started_at, "db": str(self.files.db),
                 "log": str(self.files.log), "cluster": self._monitor.info if self._monitor else None}
        self._cluster_written = state["cluster"]
        tmp = self.files.state.with_suffix(".json.tmp")
        try:
            tmp.write_text(json.dumps(state))
            os.replace(tmp, self.files.state)
        except OSError as e:  # a full disk: `daemon status` shows stale worker pids until the next rewrite
            log.warning("cannot write %s: %s", self.files.state, e)

    def _recover_stale(self, store: Store) -> list[int]:
        try:
            return store.recover_stale(self.stale_after_s, now=self.wall())
        except (sqlite3.Error, StoreError) as e:
            log.warning("cannot check %s for stale jobs (%s); retrying in %.0f s", self.files.db, e,
                        STALE_CHECK_EVERY_S)
            return []

    def _ready(self, message: str) -> None:
        if self.ready_fd is not None:
            with contextlib.suppress(OSError):
                os.write(self.ready_fd, (message + "\n").encode())
                os.close(self.ready_fd)
            self.ready_fd = None

    # ------------------------------------------------------------------ the loop, step by step
    def start(self, store: Store) -> None:
        """Interrupt the jobs of this host's dead daemon and the stale ones, then start the workers."""
        ids = store.interrupt_jobs_of(host_prefix(),
                                      "the daemon that ran this job is gone: will resume from the "
                                                     "last committed generation", prefix=True)
        ids += store.recover_stale(self.stale_after_s, now=self.wall())
        if ids:
            log.info("jobs to resume: %s", ", ".join(map(str, sorted(set(ids)))))
        self._last_stale_check = self.clock()
        for slot in range(self.workers):
            self._spawn(slot)
        self._write_state()

    def step(self, store: Store) -> int | None:
        """One pass of the loop: obey the signals, reap dead workers (interrupting their jobs), restart
        them, and every :data:`STALE_CHECK_EVERY_S` interrupt stale jobs. Returns the exit code once the
        daemon should exit (0 after a clean stop, 1 after a second signal), else None."""
        if self.signals >= 2:
            log.warning("second signal: killing the workers now")
            self.stopping = True
            self.kill_all()
            self._reap(store)
            return 1
        if self.signals == 1 and not self.stopping:
            self.stopping = True
            log.info("stopping: workers stop within one simulation segment and keep their last committed "
                     "generation")
            for w in self._procs:
                self._tell(w, "stop")
        n = len(self._procs)
        self._reap(store)
        if self.stopping:
            if not self._procs:
                log.info("daemon stopped")
                return 0
            return None
        if (self._respawn() or len(self._procs) != n
                or (self._monitor and self._monitor.info != self._cluster_written)):
            self._write_state()
        if self.clock() - self._last_stale_check >= STALE_CHECK_EVERY_S:
            self._last_stale_check = self.clock()
            if ids := self._recover_stale(store):
                log.warning("stale jobs (no heartbeat for %.0f s) to resume: %s", self.stale_after_s, ids)
        return None

    def run(self) -> int:
        """Supervise until stopped; returns the exit code (0 after a clean stop, 1 after a forced one)."""
        try:
            lock = acquire_lock(self.files)
        except DaemonError as e:
            self._ready(f"error: {e}")
            raise
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
        # The loop waits on this pipe, which the C-level handler writes to, so a signal wakes it at once.
        self._wake_r, wake_w = os.pipe()
        for fd in (self._wake_r, wake_w):
            os.set_blocking(fd, False)
        old_wakeup = signal.set_wakeup_fd(wake_w)
        try:
            os.ftruncate(lock, 0)
            os.pwrite(lock, f"{os.getpid()}\n".encode(), 0)
            if self.cluster:  # before anything changes: an unreachable scheduler leaves every job as it was
                self._connecting = True
                try:
                    self._monitor = _cluster_monitor(self.cluster, self.cluster_timeout_s)
                finally:
                    self._connecting = False
            with open_checked(self.files.db) as store:
                self.start(store)
                log.info("daemon started: pid %d, %d worker(s), db %s", os.getpid(), self.workers,
                         self.files.db)
                self._ready(f"ok {os.getpid()}")
                while (rc := self.step(store)) is None:
                    self._sleep(POLL_S)
                return rc
        except BaseException as e:
            self._ready(f"error: {e}")
            self.kill_all()
            raise
        finally:
            signal.set_wakeup_fd(old_wakeup)
            for s, h in old.items():
                signal.signal(s, h)
            os.close(self._wake_r)
            os.close(wake_w)
            if self._monitor:
                self._monitor.close()
            with contextlib.suppress(OSError):
                self.files.state.unlink()
            with contextlib.suppress(OSError):
                self.files.pid.unlink()
            os.close(lock)

    def _sleep(self, seconds: float) -> None:
        """Wait up to ``seconds``, less if a signal arrives."""
        ready, _, _ = select.select([self._wake_r], [], [], seconds)
        if ready:
            with contextlib.suppress(BlockingIOError):
                os.read(self._wake_r, 4096)

    def kill_all(self) -> None:
        """SIGKILL every worker and wait for them."""
        for w in self._procs:
            with contextlib.suppress(ProcessLookupError):
                w.proc.kill()
        for w in self._procs:
            with contextlib.suppress(Exception):
                w.proc.wait(timeout=10)


def open_checked(db: Path) -> Store:
    """Open the database for the daemon after ``PRAGMA quick_check`` (:func:`db.checked.open_checked`, the
    rule every command follows); :class:`DaemonError` naming the file and what to do if it cannot be opened
    or is damaged."""
    from db.checked import open_checked as checked

    try:
        return checked(db)
    except StoreError as e:
        raise DaemonError(str(e)) from None


def _cluster_monitor(address: str, timeout_s: float) -> Monitor:
    """The daemon's view of its Dask cluster; :class:`DaemonError` if the scheduler does not answer."""
    try:
        return Monitor(address, timeout_s)
    except ClusterError as e:
        raise DaemonError(f"{e}; nothing was changed") from None


def configure_logging() -> None:
    """Log lines ``time name[pid] LEVEL message`` on stderr (the log file of a background daemon)."""
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s[%(process)d] %(levelname)s %(message)s"))
    root = logging.getLogger("imitate")
    if not root.handlers:
        root.addHandler(handler)
    root.setLevel(logging.INFO)
