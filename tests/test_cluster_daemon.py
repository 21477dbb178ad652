"""The daemon with ``--cluster``, in real processes on 127.0.0.1: ``imitate scheduler``, ``imitate worker``,
``imitate daemon start --cluster``.

- the scheduler unreachable at start (nothing listening; a listener that never answers): one line, exit 2,
  no daemon, no job changed;
- ``daemon status`` shows the cluster beside the local workers;
- the scheduler killed while a job simulates: the job is interrupted at its last committed generation, and
  when a scheduler is back at the same address (the Dask worker, started once, rejoins it by itself) it
  resumes and ends bit for bit as the same job run locally.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from db import Store
from engine import daemon
from tests.test_daemon import job_spec, job_state, motion_dir, reference, results, wait_for

__all__ = ["motion_dir"]  # the fixture, shared with test_daemon

IMITATE = [sys.executable, "-m", "cli"]


class Proc:
    """A CLI process in its own session, its output in a file; killed (the whole group) at the end."""

    def __init__(self, args: list[str], log: Path) -> None:
        self.log_path = log
        self.log = open(log, "ab")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen([*IMITATE, *args], stdout=self.log, stderr=self.log,
                                     start_new_session=True)

    def text(self) -> str:
        self.log.flush()
        return self.log_path.read_text(errors="replace")

    def json_out(self, timeout: float) -> Any:
        """The JSON object the process prints first (``--json``)."""
        def parsed() -> Any:
            t = self.text()
            i, j = t.find("{\n"), t.find("\n}")
            assert self.proc.poll() is None, t[-3000:]
            return json.loads(t[i:j + 2]) if i >= 0 and j > i else None
        return wait_for(parsed, timeout, poll=0.1)

    def stop(self, sig: int = signal.SIGKILL) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, sig)
        try:
            self.proc.wait(timeout=60)
        finally:
            self.log.close()


@pytest.fixture
def procs() -> Iterator[list[Proc]]:
    started: list[Proc] = []
    yield started
    for p in reversed(started):
        p.stop()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def jobs_and_events(db: Path) -> tuple[list[tuple[Any, ...]], int]:
    conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True)
    try:
        return (conn.execute("SELECT id, status, worker, generation FROM jobs ORDER BY id").fetchall(),
                conn.execute("SELECT count(*) FROM events").fetchone()[0])
    finally:
        conn.close()


def test_an_unreachable_scheduler_at_start_is_one_line_and_changes_nothing(tmp_path: Path, motion_dir: Path):
    db = tmp_path / "u.db"
    with Store(db) as s:
        s.create_job(job_spec(motion_dir).to_json())
        # a job of this host's dead daemon: a start that went ahead would mark it interrupted
        s.create_job(job_spec(motion_dir, seed=5).to_json(), status="running",
                     worker=daemon.worker_name(2 ** 22 + 7))
    before = jobs_and_events(db)
    silent = socket.socket()  # accepts TCP connections (the kernel's backlog) and never says a word
    silent.bind(("127.0.0.1", 0))
    silent.listen(8)
    try:
        for address, mode in ((f"tcp://127.0.0.1:{free_port()}", []),  # nothing listens; a detached start
                              (f"tcp://127.0.0.1:{silent.getsockname()[1]}", ["--foreground"])):
            r = subprocess.run([*IMITATE, "daemon", "start", "--db", str(db), "--cluster", address,
                                "--cluster-timeout", "2", *mode], capture_output=True, text=True, timeout=120)
            assert r.returncode == 2, (r.stdout, r.stderr)
            lines = r.stderr.strip().splitlines()
            assert len(lines) == 1, r.stderr
            assert lines[0].startswith(f"imitate: error: the Dask scheduler at {address} did not answer "
                                       "within 2 s")
            assert "nothing was changed" in lines[0]
            assert not daemon.status(db)["running"]
            assert jobs_and_events(db) == before
    finally:
        silent.close()
    r = subprocess.run([*IMITATE, "daemon", "start", "--db", str(db), "--cluster", "127.0.0.1:8786"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "tcp://HOST:PORT" in r.stderr
    r = subprocess.run([*IMITATE, "worker", "--cluster", f"tcp://127.0.0.1:{free_port()}", "--nworkers", "1",
                        "--timeout", "2"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "imitate: error: the Dask scheduler at" in r.stderr
    assert "Traceback" not in r.stderr
    assert jobs_and_events(db) == before


def test_a_lost_scheduler_interrupts_the_job_which_resumes_bit_for_bit(tmp_path: Path, motion_dir: Path,
                                                                       procs: list[Proc]):
    spec = job_spec(motion_dir).with_(generations=40, stability_generations=6)
    ref = reference(tmp_path, spec)
    port = free_port()
    sched = Proc(["scheduler", "--port", str(port), "--json"], tmp_path / "scheduler.log")
    procs.append(sched)
    address = sched.json_out(60)["address"]
    assert address == f"tcp://127.0.0.1:{port}"
    work = Proc(["worker", "--cluster", address, "--nworkers", "1", "--json"], tmp_path / "worker.log")
    procs.append(work)
    assert len(work.json_out(120)["workers"]) == 1
    db = tmp_path / "c.db"
    with Store(db) as s:
        job = s.create_job(spec.to_json())
    dmn = Proc(["daemon", "start", "--foreground", "--db", str(db), "--workers", "1", "--cluster", address],
               tmp_path / "daemon.log")
    procs.append(dmn)
    wait_for(lambda: daemon.status(db)["worker_pids"] or dmn.proc.poll() is not None, 60, poll=0.1)
    st = daemon.status(db)
    assert st["running"] and st["workers"] == 1, dmn.text()[-3000:]
    assert st["cluster"]["address"] == address and st["cluster"]["connected"]
    assert (st["cluster"]["workers"], st["cluster"]["threads"]) == (1, 1)
    plain = subprocess.run([*IMITATE, "daemon", "status", "--db", str(db)], capture_output=True, text=True,
                           timeout=60)
    assert f"cluster: {address}, 1 worker(s), 1 thread(s)" in plain.stdout

    # the scheduler dies while the job is in its stability phase
    wait_for(lambda: job_state(db, job)[1] >= spec.generations + 1, 300, poll=0.05)
    sched.stop()
    _, g = wait_for(lambda: (st := job_state(db, job))[0] == "interrupted" and st, 60, poll=0.05)
    assert spec.generations + 1 <= g < spec.total_generations - 1
    with Store(db, readonly=True) as s:
        assert any("lost the Dask scheduler" in e["message"] for e in s.events(job))
    time.sleep(1.0)
    assert job_state(db, job) == ("interrupted", g)  # nothing is claimed while the cluster is away
    wait_for(lambda: daemon.status(db)["cluster"]["connected"] is False, 30, poll=0.2)

    # a scheduler is back at the same address: the Dask worker started above rejoins it by itself (started
    # once, never by hand), the daemon's worker reconnects and the job resumes
    sched2 = Proc(["scheduler", "--port", str(port), "--json"], tmp_path / "scheduler2.log")
    procs.append(sched2)
    sched2.json_out(60)
    wait_for(lambda: "rejoined the Dask scheduler" in work.text(), 120, poll=0.1)
    wait_for(lambda: job_state(db, job)[0] == "done", 300, poll=0.1)
    assert work.proc.poll() is None
    with Store(db, readonly=True) as s:
        assert results(s, job) == ref
        assert any("resumed by worker" in e["message"] for e in s.events(job))
    dmn.stop(signal.SIGTERM)
    assert dmn.proc.returncode == 0, dmn.text()[-3000:]
