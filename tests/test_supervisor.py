"""The daemon's supervisor driven step by step in this process, with its own clocks: heartbeat staleness,
the retry count of a job whose worker keeps dying, restart delays and shutdown, without sleeping.

Its workers are real processes, but tiny ones (a Python that reads the control pipe and exits on ``stop``),
so the test decides exactly when one dies.
"""

from __future__ import annotations

import signal
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from db import Store, transaction
from engine import daemon
from engine.jobspec import JobSpec
from tests.conftest import ARM_S, ARM_T

SPEC = JobSpec(experiment="custom", method="similarity", train=("a",), test=(), teacher_joints=ARM_T,
               student_joints=ARM_S, generations=5, seed=1)
LISTENER = "import sys\nfor line in sys.stdin:\n    if line.strip() == 'stop':\n        break\n"


class Clock:
    """A clock the test moves by hand."""

    def __init__(self, t: float) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


@pytest.fixture
def sup(tmp_path: Path) -> Iterator[tuple[daemon.Supervisor, Store, Clock, Clock]]:
    mono, wall = Clock(1000.0), Clock(1.7e9)
    s = daemon.Supervisor(tmp_path / "sup.db", workers=1, stale_after_s=60, heartbeat_s=1, clock=mono,
                          wall=wall,
                          command=lambda slot: [sys.executable, "-c", LISTENER])
    store = Store(s.db)
    yield s, store, mono, wall
    s.kill_all()
    store.close()


def _wait_dead(s: daemon.Supervisor) -> None:
    for w in s._procs:
        w.proc.wait(timeout=30)


def _claim_for_worker(store: Store, s: daemon.Supervisor, job: int, heartbeat_at: float) -> str:
    name = daemon.worker_name(s.worker_pids[0])
    row = store.claim_job(name)
    assert row is not None and row["id"] == job
    with transaction(store.conn):
        store.conn.execute("UPDATE jobs SET heartbeat_at = ? WHERE id = ?", (heartbeat_at, job))
    return name


def test_a_job_whose_heartbeat_goes_stale_is_interrupted_at_the_next_check(sup):
    s, store, mono, wall = sup
    s.start(store)
    job = store.create_job(SPEC.to_json())
    store.claim_job("daemon:elsewhere:1")  # another host's worker, which stopped beating
    with transaction(store.conn):
        store.conn.execute("UPDATE jobs SET heartbeat_at = ? WHERE id = ?", (wall.t, job))
    wall.t += 61  # stale now, but the stale check runs every STALE_CHECK_EVERY_S
    mono.t += daemon.STALE_CHECK_EVERY_S - 1
    assert s.step(store) is None and store.job(job)["status"] == "running"
    mono.t += 1
    assert s.step(store) is None and store.job(job)["status"] == "interrupted"
    assert any("stale heartbeat" in e["message"] for e in store.events(job))


def test_a_fresh_heartbeat_is_not_stale(sup):
    s, store, mono, wall = sup
    s.start(store)
    job = store.create_job(SPEC.to_json())
    store.claim_job("daemon:elsewhere:1")
    with transaction(store.conn):
        store.conn.execute("UPDATE jobs SET heartbeat_at = ? WHERE id = ?", (wall.t - 59, job))
    mono.t += daemon.STALE_CHECK_EVERY_S
    assert s.step(store) is None and store.job(job)["status"] == "running"


def test_a_job_whose_worker_dies_is_resumed_until_the_retry_limit_then_failed(sup):
    s, store, mono, wall = sup
    s.start(store)
    job = store.create_job(SPEC.to_json())
    for death in range(1, daemon.MAX_WORKER_DEATHS + 1):
        assert len(s.worker_pids) == 1
        _claim_for_worker(store, s, job, wall.t)
        s._procs[0].proc.send_signal(signal.SIGKILL)
        _wait_dead(s)
        mono.t += daemon.QUICK_DEATH_S + 1  # not a quick death: restarted without delay
        assert s.step(store) is None
        status = store.job(job)["status"]
        if death < daemon.MAX_WORKER_DEATHS:
            assert status == "interrupted", death
        else:
            assert status == "failed"
            assert f"died {death} times" in store.job(job)["error"]


def test_a_worker_that_dies_at_once_is_restarted_after_a_growing_delay(sup):
    s, store, mono, _ = sup
    s.start(store)
    delays = []
    for _ in range(3):
        s._procs[0].proc.kill()
        _wait_dead(s)
        died_at = mono.t
        assert s.step(store) is None and s.worker_pids == []  # reaped; the restart waits
        while not s.worker_pids:
            mono.t += 0.5
            s.step(store)
        delays.append(mono.t - died_at)
    assert delays == [2.0, 4.0, 8.0]


def test_a_pause_pending_when_the_worker_dies_leaves_the_job_paused_and_resumable(sup):
    s, store, mono, wall = sup
    s.start(store)
    job = store.create_job(SPEC.to_json())
    _claim_for_worker(store, s, job, wall.t)
    assert store.request(job, "pause") == "pausing"
    s._procs[0].proc.kill()
    _wait_dead(s)
    mono.t += daemon.QUICK_DEATH_S + 1
    s.step(store)
    assert store.job(job)["status"] == "paused" and store.job(job)["requested"] is None
    assert store.request(job, "resume") == "queued"
    assert store.claimable()


def test_a_cancel_pending_when_the_heartbeat_goes_stale_cancels(sup):
    s, store, mono, wall = sup
    s.start(store)
    job = store.create_job(SPEC.to_json())
    store.claim_job("daemon:elsewhere:1")
    store.request(job, "cancel")
    with transaction(store.conn):
        store.conn.execute("UPDATE jobs SET heartbeat_at = ? WHERE id = ?", (wall.t - 100, job))
    mono.t += daemon.STALE_CHECK_EVERY_S
    s.step(store)
    assert store.job(job)["status"] == "cancelled" and store.job(job)["finished_at"] is not None


def test_one_signal_stops_the_workers_cleanly_two_kill_them(sup, tmp_path: Path):
    s, store, mono, _ = sup
    s.start(store)
    s.signals = 1
    rc = s.step(store)
    while rc is None:  # the listener exits on "stop"; no clock is involved
        _wait_dead(s)
        rc = s.step(store)
    assert rc == 0 and s.worker_pids == []

    s2 = daemon.Supervisor(tmp_path / "sup.db", workers=2, stale_after_s=60, heartbeat_s=1, clock=mono,
                           command=lambda slot: [sys.executable, "-c", "import time; time.sleep(600)"])
    s2.start(store)
    procs = [w.proc for w in s2._procs]
    s2.signals = 2
    assert s2.step(store) == 1
    assert all(p.poll() is not None for p in procs)
