"""A daemon worker process: claims queued jobs one at a time and runs them to their end.

Started by the daemon (engine.daemon) as ``python -m engine.daemon_worker --db DB --threads T --parent PID``
with a control pipe as standard input:

- a ``stop`` line, or SIGTERM: finish the current generation, commit it, mark the job interrupted, exit 0
  (:data:`STOP`, the job loop's ``should_stop``). A second SIGTERM ends the process at once (default
  disposition restored).
- end of the control input (the daemon is gone, even after SIGKILL): exit at once. On Linux the kernel also
  kills the worker when the daemon dies (``PR_SET_PDEATHSIG``), and the heartbeat thread checks the parent
  pid.
- SIGINT is ignored: a Ctrl-C in the daemon's terminal reaches the whole process group, and the daemon
  decides.

While a job runs, a heartbeat thread (its own connection) updates ``jobs.heartbeat_at`` every
:data:`HEARTBEAT_S`, also during long generations; every commit updates it too.

After a storage error (disk full: the job was interrupted, see engine.runner) the worker waits before it
claims again, :data:`STORAGE_BACKOFF_S` doubling up to :data:`STORAGE_BACKOFF_MAX_S`, so a full disk does not
turn into a loop of claims and failures; a stop request ends the wait at once.
"""

from __future__ import annotations

import argparse
import ctypes
import logging
import os
import signal
import sqlite3
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from types import FrameType
from typing import Any

from db import Store, StoreError, is_storage_error
from engine import cluster, runner
from engine.daemon import HEARTBEAT_S, configure_logging, worker_name
from engine.evolution import Evolution, sim_config
from engine.jobspec import JobSpec
from engine.versions import versions
from engine.worker import JobOutcome, SingleRunJob
from motions.io import job_motion

log = logging.getLogger("imitate.worker")

IDLE_POLL_S = 0.5
STORAGE_BACKOFF_S = 2.0
STORAGE_BACKOFF_MAX_S = 60.0
EXIT_ORPHANED = 3
_PR_SET_PDEATHSIG = 1


STOP = threading.Event()
"""Set by SIGTERM or a ``stop`` line on the control pipe: finish the job's generation and exit. The main
thread only reads it (``is_set``): the signal handler, which runs on the main thread, may then ``set`` it
without waiting for a lock the main thread holds."""


def die_with_parent() -> None:
    """Ask Linux to SIGKILL this process when its parent dies (no-op elsewhere)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):
        log.warning("PR_SET_PDEATHSIG unavailable; relying on the control pipe and the parent pid check")


class Heartbeat(threading.Thread):
    """Beats for the current job every ``period_s``; exits the process if the daemon (``parent``) is gone.

    With ``parent=None`` (a foreground ``imitate run``) it only beats, so that a daemon started meanwhile
    never takes a live run's job for one whose worker died.
    """

    def __init__(self, db: Path, worker: str, parent: int | None, period_s: float = HEARTBEAT_S) -> None:
        super().__init__(name="heartbeat", daemon=True)
        self.db, self.worker, self.parent, self.period_s = db, worker, parent, period_s
        self.job: int | None = None

    def run(self) -> None:
        store: Store | None = None
        while True:
            time.sleep(self.period_s)
            if self.parent is not None and os.getppid() != self.parent:
                log.error("the daemon (pid %d) is gone; exiting", self.parent)
                os._exit(EXIT_ORPHANED)
            job = self.job
            if job is None:
                continue
            try:
                store = store or Store(self.db)
                store.heartbeat(job, self.worker)
            except (sqlite3.Error, StoreError) as e:
                log.warning("heartbeat of job %d failed: %s", job, e)


def _control(stop: threading.Event) -> None:
    """Read the daemon's control pipe: ``stop`` lines; end of input means the daemon died."""
    for line in sys.stdin:
        if line.strip() == "stop":
            stop.set()
    log.error("the daemon closed the control pipe; exiting")
    os._exit(EXIT_ORPHANED)


def _on_sigterm(_signum: int, _frame: FrameType | None) -> None:
    STOP.set()
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # a second SIGTERM ends the process at once


def run_claimed(store: Store, job_id: int, spec_json: str, worker: str, threads: int,
                client: Any = None) -> JobOutcome:
    """Run one claimed job through the one job loop (engine.runner; failures are recorded on the job);
    returns how it ended. With a Dask ``client`` its stability episodes run on that cluster
    (engine.cluster), whatever its kind (a cross-validation, ``kind = "cv"``, runs its folds one after the
    other in this worker)."""
    from engine import cv

    def simulator(spec: JobSpec) -> Any:
        if client is None:
            return None
        from engine.cluster.episodes import ClusterSimulator

        return ClusterSimulator(client, spec.student, sim_config(spec))

    def make(spec_json: str) -> runner.JobKind:
        if cv.is_cv(spec_json):
            spec = cv.CvSpec.loads(spec_json)
            return cv.CvJob(spec, job_id, source=job_motion, simulator=simulator(spec.job),
                            sim_threads=threads, log=lambda msg: store.log(job_id, msg))
        job = JobSpec.loads(spec_json)
        return SingleRunJob(Evolution(job, source=job_motion, sim_threads=threads, simulator=simulator(job)))

    return runner.run(store, job_id, worker, make, should_stop=STOP)


def _wait(seconds: float) -> None:
    """Sleep ``seconds``, returning early when asked to stop."""
    deadline = time.monotonic() + seconds
    while not STOP.is_set() and time.monotonic() < deadline:
        time.sleep(min(IDLE_POLL_S, max(0.0, deadline - time.monotonic())))


def serve(db: Path, threads: int, parent: int, heartbeat_s: float = HEARTBEAT_S) -> int:
    """The worker loop: claim, run, repeat, until asked to stop."""
    name = worker_name(os.getpid())
    hb = Heartbeat(db, name, parent, heartbeat_s)
    hb.start()
    store = Store(db)
    address = cluster.address_from_env()
    conn = cluster.Connection(address) if address else None
    log.info("worker %s ready (%s)", name, f"stability on the Dask cluster {address}" if address
             else f"{threads} simulator thread(s)")
    backoff = STORAGE_BACKOFF_S
    while not STOP.is_set():
        client = conn.get() if conn else None
        if conn and client is None:  # no job is claimed while the cluster is away: they wait, resumable
            time.sleep(IDLE_POLL_S)
            continue
        try:
            row = store.claim_job(name, versions()) if store.claimable() else None
        except sqlite3.Error as e:
            log.warning("cannot claim a job: %s; retrying in %.0f s", e, backoff)
            _wait(backoff)
            backoff = min(STORAGE_BACKOFF_MAX_S, 2 * backoff) if is_storage_error(e) else backoff
            continue
        if row is None:
            time.sleep(IDLE_POLL_S)
            continue
        job_id = int(row["id"])
        log.info("job %d claimed (generation %d committed so far)", job_id, row["generation"])
        hb.job = job_id
        try:
            outcome = run_claimed(store, job_id, row["spec"], name, threads, client)
        finally:
            hb.job = None
        log.info("job %d: %s%s", job_id, outcome.status, f" ({outcome.error})" if outcome.error else "")
        if conn and client is not None and client.status != "running":
            conn.drop()  # the cluster was lost (the job is interrupted): reconnect before the next claim
        elif outcome.status == "interrupted" and outcome.error is not None:  # a storage error
            log.warning("storage error: waiting %.0f s before claiming again", backoff)
            _wait(backoff)
            backoff = min(STORAGE_BACKOFF_MAX_S, 2 * backoff)
        else:
            backoff = STORAGE_BACKOFF_S
    log.info("worker %s stopping", name)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m engine.daemon_worker", description=__doc__.splitlines()[0])
    p.add_argument("--db", type=Path, required=True)
    p.add_argument("--threads", type=int, default=1, help="simulator threads")
    p.add_argument("--parent", type=int, required=True,
                   help="pid of the daemon; the worker exits when it is gone")
    p.add_argument("--heartbeat", type=float, default=HEARTBEAT_S, help="seconds between heartbeats")
    args = p.parse_args(argv)
    configure_logging()
    die_with_parent()
    if os.getppid() != args.parent:  # the daemon died before prctl took effect
        return EXIT_ORPHANED
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_sigterm)
    threading.Thread(target=_control, args=(STOP,), name="control", daemon=True).start()
    return serve(args.db, args.threads, args.parent, args.heartbeat)


if __name__ == "__main__":
    sys.exit(main())
