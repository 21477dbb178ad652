"""The cluster recovers and stops, in real processes and signals on 127.0.0.1:

- ``imitate worker`` rejoins a scheduler restarted at the same address (the same process, never restarted by
  hand), and exits 2 with one line when the scheduler stays away longer than ``--rejoin``;
- a daemon waiting for a silent scheduler stops on SIGTERM at once, changing nothing; ``--cluster-timeout``
  is bounded; a background start that gets no report in time leaves no daemon registered as running;
- ``scheduler`` and ``worker`` refuse bad options in one line, before Dask's own output.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from engine import cluster, daemon
from tests.test_cluster_daemon import IMITATE, Proc, free_port, procs
from tests.test_daemon import wait_for

__all__ = ["procs"]  # the fixture, shared with test_cluster_daemon


@pytest.fixture
def silent() -> Iterator[str]:
    """The address of a listener that accepts TCP connections (the kernel's backlog) and never answers."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)
    try:
        yield f"tcp://127.0.0.1:{s.getsockname()[1]}"
    finally:
        s.close()


def _no_tls_env() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if not k.startswith("DASK_")}


def _one_line_error(args: list[str], timeout: float = 120) -> str:
    r = subprocess.run([*IMITATE, *args], capture_output=True, text=True, timeout=timeout, env=_no_tls_env())
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("imitate: error: "), r.stderr
    return lines[0]


def test_bad_scheduler_and_worker_options_are_one_line(tmp_path: Path) -> None:
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen(1)
    try:
        port = taken.getsockname()[1]
        assert "Address already in use" in _one_line_error(["scheduler", "--port", str(port)])
    finally:
        taken.close()
    assert "--tls needs Dask's TLS configuration" in _one_line_error(["scheduler", "--port", "0", "--tls"])
    assert "not of the form HOST:PORT" in _one_line_error(["scheduler", "--port", "0", "--dashboard",
                                                           "127.0.0.1:abc"])
    address = f"tcp://127.0.0.1:{free_port()}"
    for option, value, says in (("--nworkers", "1000000", "--nworkers must be in 1.."),
                                ("--nworkers", "0", "--nworkers must be in 1.."),
                                ("--nthreads", "100000", "--nthreads must be in 1..64"),
                                ("--timeout", "1e9", "--timeout must be in"),
                                ("--rejoin", "-1", "--rejoin must be in")):
        assert says in _one_line_error(["worker", "--cluster", address, option, value])
    # an unreachable scheduler: our line only, none of Dask's INFO lines before it
    line = _one_line_error(["worker", "--cluster", address, "--nworkers", "1", "--timeout", "2"])
    assert f"the Dask scheduler at {address} did not answer within 2 s" in line


def _workers_seen(address: str) -> int:
    client = cluster.connect(address, 10)
    try:
        client.wait_for_workers(1, timeout=60)
        return int(cluster.describe(client, address)["workers"])
    finally:
        client.close()


def test_a_worker_rejoins_a_restarted_scheduler_and_gives_up_after_rejoin_s(tmp_path: Path,
                                                                            procs: list[Proc]) -> None:
    port = free_port()
    sched = Proc(["scheduler", "--port", str(port), "--json"], tmp_path / "scheduler.log")
    procs.append(sched)
    address = sched.json_out(60)["address"]
    work = Proc(["worker", "--cluster", address, "--nworkers", "1", "--timeout", "5", "--rejoin", "20",
                 "--json"], tmp_path / "worker.log")
    procs.append(work)
    assert len(work.json_out(120)["workers"]) == 1
    sched.stop()  # SIGKILL
    wait_for(lambda: "rejoining" in work.text(), 60, poll=0.1)
    sched2 = Proc(["scheduler", "--port", str(port), "--json"], tmp_path / "scheduler2.log")
    procs.append(sched2)
    sched2.json_out(60)
    wait_for(lambda: "rejoined the Dask scheduler" in work.text(), 60, poll=0.1)
    assert work.proc.poll() is None  # the same process, started once
    assert _workers_seen(address) == 1
    # the scheduler gone for good: after --rejoin seconds the worker exits 2 with one line
    sched2.stop()
    assert work.proc.wait(timeout=120) == 2
    last = work.text().strip().splitlines()[-1]
    assert last.startswith("imitate: error: lost the Dask scheduler") and "within 20 s" in last
    assert "Traceback" not in work.text()


def test_a_worker_waiting_to_rejoin_stops_on_sigterm(tmp_path: Path, procs: list[Proc]) -> None:
    port = free_port()
    sched = Proc(["scheduler", "--port", str(port), "--json"], tmp_path / "scheduler.log")
    procs.append(sched)
    address = sched.json_out(60)["address"]
    work = Proc(["worker", "--cluster", address, "--nworkers", "1", "--timeout", "5", "--json"],
                tmp_path / "worker.log")
    procs.append(work)
    work.json_out(120)
    sched.stop()
    wait_for(lambda: "rejoining" in work.text(), 60, poll=0.1)
    os.killpg(work.proc.pid, signal.SIGTERM)
    assert work.proc.wait(timeout=30) == 0


def test_a_daemon_waiting_for_a_silent_scheduler_stops_on_sigterm(tmp_path: Path, silent: str) -> None:
    db = tmp_path / "s.db"
    log = tmp_path / "daemon.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen([*IMITATE, "daemon", "start", "--foreground", "--db", str(db), "--workers",
                                 "1", "--cluster", silent, "--cluster-timeout", "300"],
                                stdout=out, stderr=out)
    try:
        wait_for(lambda: daemon.status(db)["running"], 60, poll=0.05)
        time.sleep(0.5)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=20) == 2
        assert time.monotonic() - t0 < 10  # not the 300 s of --cluster-timeout
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    lines = log.read_text().strip().splitlines()
    assert lines == [f"imitate: error: stopped by SIGTERM while waiting for the Dask scheduler at {silent}; "
                     "nothing was changed"]
    assert not daemon.status(db)["running"]


def test_daemon_stop_now_ends_a_detached_daemon_waiting_for_its_scheduler(tmp_path: Path,
                                                                         silent: str) -> None:
    db = tmp_path / "d.db"
    start = subprocess.Popen([*IMITATE, "daemon", "start", "--db", str(db), "--workers", "1", "--cluster",
                              silent, "--cluster-timeout", "300"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: daemon.status(db)["running"], 60, poll=0.05)
        r = subprocess.run([*IMITATE, "daemon", "stop", "--now", "--timeout", "20", "--db", str(db)],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, (r.stdout, r.stderr)
        _, err = start.communicate(timeout=60)
    finally:
        if start.poll() is None:
            start.kill()
    assert start.returncode == 2 and "stopped by SIGTERM while waiting for the Dask scheduler" in err
    assert not daemon.status(db)["running"]


def test_a_background_start_without_a_report_leaves_no_daemon_registered(tmp_path: Path,
                                                                        silent: str) -> None:
    db = tmp_path / "b.db"
    with pytest.raises(daemon.DaemonError, match="did not report ready within 3 s"):
        daemon.start_background(db, 1, timeout_s=3.0, extra=["--cluster", silent, "--cluster-timeout", "300"])
    assert not daemon.status(db)["running"]
    assert "Traceback" not in daemon.DaemonFiles.for_db(db).log.read_text()


def test_cluster_timeout_is_bounded(tmp_path: Path, silent: str) -> None:
    line = _one_line_error(["daemon", "start", "--db", str(tmp_path / "t.db"), "--cluster", silent,
                            "--cluster-timeout", "1e9"])
    assert "--cluster-timeout must be in (0, 300] s" in line
    with pytest.raises(daemon.DaemonError, match="--cluster-timeout must be in"):
        daemon.Supervisor(tmp_path / "t.db", workers=1, cluster=silent, cluster_timeout_s=float("nan"))
