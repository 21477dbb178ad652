"""The daemon in real processes: SIGKILL at several points resumes bit for bit, SIGTERM stops cleanly, workers
run jobs side by side, a failing job touches no other, readers never see half a generation. These are
end-to-end checks; they assert no wall-clock bounds (timeouts only keep a broken run from hanging). The
supervisor's timing rules are tested step by step in tests/test_supervisor.py.

The jobs train on motion files the tests write (the synthetic teacher/student motions of conftest), so they
run in the daemon's worker processes exactly as a user's own motions would.
"""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from db import ENDED, Store, transaction
from engine import daemon
from engine.evolution import Evolution
from engine.ga import GAConfig
from engine.jobspec import JobSpec, SimSettings
from engine.sim import SimConfig, Simulator
from engine.worker import run_job
from motions import formats
from motions.io import job_motion
from tests.conftest import ARM_S, ARM_T, synthetic_source

IMITATE = [sys.executable, "-m", "cli"]
SIM_GENERATIONS = 300  # fast similarity generations, then a few slow simulated ones
STAB_GENERATIONS = 6
RESULT_COLUMNS = ("generation", "phase", "training", "best_fitness", "mean_fitness", "std_fitness",
                  "min_fitness",
                  "train_concordance", "test_concordance", "best_sse", "stability", "time_to_fall_s")


@pytest.fixture
def motion_dir(tmp_path: Path) -> Path:
    d = tmp_path / "motions"
    d.mkdir()
    for name in "abc":
        for robot in ("hoap2", "khr2hv"):
            formats.write_json(synthetic_source(name, robot), d / f"{name}.{robot}.json")
    return d


def job_spec(motion_dir: Path, seed: int = 4, train: str = "a", **kw: Any) -> JobSpec:
    return JobSpec(experiment="custom", method="separated", train=(str(motion_dir / f"{train}.hoap2.json"),),
                   test=(str(motion_dir / "b.hoap2.json"),), teacher_joints=ARM_T, student_joints=ARM_S,
                   generations=SIM_GENERATIONS, stability_generations=STAB_GENERATIONS, seed=seed,
                   ga=GAConfig(population=16), sim=SimSettings(timestep_s=0.005, settle_s=0.5), **kw)


def results(store: Store, job: int) -> tuple[list[tuple[Any, ...]], Any, Any]:
    """Every generation row's values (wall times excluded), the final matrix weights and fitness."""
    import json

    rows = [tuple(r[c] for c in RESULT_COLUMNS) for r in store.generations(job)]
    res = json.loads(store.job(job)["result"])
    return rows, res["matrix"]["weights"], res["fitness"]


def reference(tmp_path: Path, spec: JobSpec) -> tuple[list[tuple[Any, ...]], Any, Any]:
    """The job run without interruption, in this process."""
    s = Store(tmp_path / f"reference-{spec.seed}.db")
    job = s.create_job(spec.to_json())
    s.claim_job("reference")
    out = run_job(s, job, "reference", evolution=Evolution(spec, source=job_motion, sim_threads=2))
    assert out.status == "done", out.error
    return results(s, job)


_STARTED: list[subprocess.Popen[bytes]] = []


@pytest.fixture(autouse=True)
def _no_daemon_outlives_its_test() -> Any:
    yield
    while _STARTED:
        p = _STARTED.pop()
        if p.poll() is None:  # a failed test left it running
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


class Daemon:
    """A foreground daemon in its own process group (so the test can kill the whole group)."""

    def __init__(self, db: Path, workers: int = 1, heartbeat_s: float = 2.0) -> None:
        self.db = db
        self.log = open(db.with_suffix(".daemon-test.log"), "ab")  # noqa: SIM115 - closed in wait()
        self.proc = subprocess.Popen(
            [*IMITATE, "daemon", "start", "--foreground", "--db", str(db), "--workers", str(workers),
             "--heartbeat", str(heartbeat_s)],
            stdout=self.log, stderr=self.log, start_new_session=True, cwd=db.parent,
        )
        _STARTED.append(self.proc)
        wait_for(lambda: len(daemon.status(db)["worker_pids"]) == workers or self.proc.poll() is not None, 30)
        assert self.proc.poll() is None, self.log_text()
        self.worker_pids: list[int] = daemon.status(db)["worker_pids"]

    def log_text(self) -> str:
        self.log.flush()
        return self.db.with_suffix(".daemon-test.log").read_text(errors="replace")[-3000:]

    def kill_group(self) -> None:
        os.killpg(self.proc.pid, signal.SIGKILL)
        self.wait()

    def wait(self, timeout: float = 60) -> int:
        try:
            rc = self.proc.wait(timeout=timeout)
        finally:
            self.log.close()
        return rc


def wait_for(pred: Callable[[], Any], timeout: float, poll: float = 0.002) -> Any:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(poll)
    raise AssertionError(f"timed out after {timeout} s waiting for {pred}")


def job_state(db: Path, job: int) -> tuple[str, int]:
    conn = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=10)
    try:
        row = conn.execute("SELECT status, generation FROM jobs WHERE id = ?", (job,)).fetchone()
    finally:
        conn.close()
    return row[0], int(row[1])


def gone(pids: list[int]) -> bool:
    def dead(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        # a zombie (our child's child is reaped by init, but be safe) counts as gone
        try:
            return Path(f"/proc/{pid}/stat").read_text().split(")")[1].split()[0] == "Z"
        except OSError:
            return True
    return all(dead(p) for p in pids)


# ---------------------------------------------------------------------------------------------- determinism
def test_results_do_not_depend_on_the_simulator_thread_count(motion_dir: Path):
    rng = np.random.default_rng(0)
    spec_k = robots_khr2hv_targets(rng)
    one, two = Simulator("khr2hv", SimConfig(timestep_s=0.005, threads=1)), Simulator(
        "khr2hv", SimConfig(timestep_s=0.005, threads=2))
    assert np.array_equal(one.time_to_fall_batch(spec_k, 16.0), two.time_to_fall_batch(spec_k, 16.0))
    assert [r.to_json() for r in one.run_batch(spec_k[:3],
                                               16.0)] == [r.to_json() for r in two.run_batch(spec_k[:3],
                                                                                             16.0)]
    spec = job_spec(motion_dir).with_(generations=3, stability_generations=3)
    runs = []
    for threads in (1, 2):
        evo = Evolution(spec, source=job_motion, sim_threads=threads)
        state, rec = evo.initial()
        recs = [rec]
        while not evo.done(state):
            state, rec = evo.advance(state)
            recs.append(rec)
        runs.append(([(r.best_fitness, r.mean_fitness, r.stability, r.time_to_fall_s) for r in recs],
                     state.population.tobytes()))
    assert runs[0] == runs[1]
    assert runs[0][0][-1][2] is not None  # the stability phase really simulated


def robots_khr2hv_targets(rng: np.random.Generator) -> np.ndarray:
    """``(8, 40, 17)`` servo targets around home, some wild enough to fall."""
    import robots

    spec = robots.load("khr2hv")
    amp = np.linspace(0.05, 1.2, 8)[:, None, None]
    wave = np.sin(np.linspace(0, 3 * np.pi, 40))[None, :, None] * rng.uniform(-1, 1, (8, 1, spec.dof))
    return spec.home_rad + amp * wave


# ---------------------------------------------------------------------------------------------- SIGKILL
def test_sigkill_of_the_whole_daemon_at_several_points_resumes_bit_for_bit(tmp_path: Path, motion_dir: Path):
    spec = job_spec(motion_dir)
    ref = reference(tmp_path, spec)
    db = tmp_path / "k.db"
    with Store(db) as s:
        job = s.create_job(spec.to_json(), population_every=7)
    g_stab = SIM_GENERATIONS  # first stability generation
    kills = [
        ("early, as soon as a worker claims the job", lambda: job_state(db, job)[0] == "running", 0.0),
        ("mid-run, in the similarity phase", lambda: job_state(db, job)[1] >= 100, 0.0),
        ("inside a simulated generation", lambda: job_state(db, job)[1] >= g_stab + 1, 0.15),
        ("right after a commit", lambda: job_state(db, job)[1] >= g_stab + 3, 0.0),
    ]
    seen = []
    for what, when, delay in kills:
        d = Daemon(db)
        wait_for(when, 60)
        time.sleep(delay)
        d.kill_group()
        wait_for(lambda: gone(d.worker_pids), 5, poll=0.02)  # noqa: B023 - called at once
        seen.append((what, *job_state(db, job)))
    assert [st for _, st, _ in seen] == ["running"] * len(kills)  # every kill left the job mid-run
    assert seen[-1][2] < spec.total_generations - 1
    d = Daemon(db)
    wait_for(lambda: job_state(db, job)[0] == "done", 90, poll=0.05)
    os.kill(d.proc.pid, signal.SIGTERM)
    assert d.wait() == 0
    with Store(db, readonly=True) as s:
        got = results(s, job)
        messages = [e["message"] for e in s.events(job)]
    assert got == ref, seen
    assert sum("daemon that ran this job is gone" in m for m in messages) == len(kills)


def test_sigkill_of_a_worker_or_of_the_daemon_alone(tmp_path: Path, motion_dir: Path):
    spec = job_spec(motion_dir, seed=9)
    ref = reference(tmp_path, spec)
    db = tmp_path / "w.db"
    with Store(db) as s:
        job = s.create_job(spec.to_json())
    d = Daemon(db)
    environ = Path(f"/proc/{d.worker_pids[0]}/environ").read_bytes().split(b"\0")
    assert b"OPENBLAS_NUM_THREADS=1" in environ and b"OMP_NUM_THREADS=1" in environ
    assert daemon.status(db)["sim_threads"] == daemon.sim_threads_for(1) == daemon.cores()
    for threshold in (60, SIM_GENERATIONS + 1):  # a worker killed mid-similarity, then mid-simulation
        wait_for(lambda: job_state(db, job)[1] >= threshold, 60)  # noqa: B023 - called at once
        victim = daemon.status(db)["worker_pids"][0]
        os.kill(victim, signal.SIGKILL)
        # the daemon notices, marks the job interrupted and starts a new worker, which resumes it
        wait_for(lambda: (pids := daemon.status(db)["worker_pids"]) and victim not in pids, 30)  # noqa: B023
    wait_for(lambda: job_state(db, job)[1] >= SIM_GENERATIONS + 3, 60)
    workers = daemon.status(db)["worker_pids"]
    os.kill(d.proc.pid, signal.SIGKILL)  # the daemon alone: its workers must not outlive it
    d.wait()
    wait_for(lambda: gone(workers), 5, poll=0.05)
    assert job_state(db, job)[0] == "running"  # nobody marked it: the next start finds it
    d = Daemon(db)
    wait_for(lambda: job_state(db, job)[0] == "done", 90, poll=0.05)
    os.kill(d.proc.pid, signal.SIGTERM)
    assert d.wait() == 0
    with Store(db, readonly=True) as s:
        assert results(s, job) == ref
        messages = [e["message"] for e in s.events(job)]
    assert sum("died (killed by SIGKILL)" in m for m in messages) == 2, messages


# ---------------------------------------------------------------------------------------------- SIGTERM
def test_sigterm_keeps_the_last_committed_generation_and_exits_0_then_resumes(tmp_path: Path,
                                                                              motion_dir: Path):
    spec = job_spec(motion_dir, seed=11).with_(stability_generations=12)
    db = tmp_path / "t.db"
    with Store(db) as s:
        job = s.create_job(spec.to_json())
    d = Daemon(db, heartbeat_s=0.1)
    wait_for(lambda: job_state(db, job)[1] >= SIM_GENERATIONS + 1, 60)
    # the heartbeat beats between commits too (here every 0.1 s, while a simulated generation takes ~0.3 s)
    seen: set[tuple[int, float]] = set()
    with Store(db, readonly=True) as s:
        for _ in range(30):
            row = s.job(job)
            seen.add((row["generation"], row["heartbeat_at"]))
            time.sleep(0.02)
    assert len({hb for _, hb in seen}) >= len({g for g, _ in seen}) + 3, sorted(seen)
    g_signal = job_state(db, job)[1]
    os.kill(d.proc.pid, signal.SIGTERM)
    assert d.wait() == 0
    status, g_end = job_state(db, job)
    assert status == "interrupted"
    assert g_signal <= g_end <= g_signal + 1  # the generation in progress is dropped (or had just committed)
    with Store(db, readonly=True) as s:
        assert any(f"interrupted after generation {g_end}" in e["message"] for e in s.events(job))
    d = Daemon(db)  # resumes from the committed generation, and obeys pause and resume
    wait_for(lambda: job_state(db, job)[1] >= g_end + 2, 60)
    with Store(db) as s:
        assert s.request(job, "pause") == "pausing"
    wait_for(lambda: job_state(db, job)[0] == "paused", 30)
    g_paused = job_state(db, job)[1]
    time.sleep(0.5)
    assert job_state(db, job) == ("paused", g_paused) and g_paused < spec.total_generations - 1
    with Store(db) as s:
        assert s.request(job, "resume") == "queued"
    wait_for(lambda: job_state(db, job)[0] == "done", 90, poll=0.05)
    os.kill(d.proc.pid, signal.SIGTERM)
    os.kill(d.proc.pid, signal.SIGTERM)
    d.wait()
    with Store(db, readonly=True) as s:
        assert results(s, job) == reference(tmp_path, spec)


def test_a_second_signal_stops_at_once(tmp_path: Path, motion_dir: Path):
    spec = job_spec(motion_dir, seed=12).with_(stability_generations=40)
    db = tmp_path / "n.db"
    with Store(db) as s:
        job = s.create_job(spec.to_json())
    d = Daemon(db)
    wait_for(lambda: job_state(db, job)[1] >= SIM_GENERATIONS + 1, 60)
    workers = d.worker_pids
    os.kill(d.proc.pid, signal.SIGINT)  # Ctrl-C, then a SIGTERM
    time.sleep(0.05)
    os.kill(d.proc.pid, signal.SIGTERM)
    assert d.wait() == 1
    wait_for(lambda: gone(workers), 30, poll=0.02)
    assert job_state(db, job)[0] == "interrupted"


# ---------------------------------------------------------------------------------------------- many jobs
def test_jobs_run_side_by_side_a_failure_stays_alone_and_readers_see_whole_generations(
        tmp_path: Path, motion_dir: Path):
    db = tmp_path / "m.db"
    doomed = motion_dir / "c.hoap2.json"
    with Store(db) as s:
        a = s.create_job(job_spec(motion_dir, seed=1).to_json())
        bad = s.create_job(job_spec(motion_dir, seed=2, train="c").to_json())
        c = s.create_job(job_spec(motion_dir, seed=3).to_json())
        # a foreground run that died long ago, and a job of a daemon of this host that was SIGKILLed
        orphan = s.create_job(job_spec(motion_dir, seed=5).to_json(), status="running",
                              worker="foreground:elsewhere:1")
        dead = s.create_job(job_spec(motion_dir, seed=6).to_json(), status="running",
                            worker=daemon.worker_name(999_999_999))
        long = s.create_job(job_spec(motion_dir, seed=7).with_(stability_generations=40).to_json())
        with transaction(s.conn):
            s.conn.execute("UPDATE jobs SET heartbeat_at = heartbeat_at - 1000 WHERE id = ?", (orphan,))
    doomed.unlink()  # the motion file disappears after the job was queued: that job fails, alone
    d = Daemon(db, workers=2)
    checks, cancelled = 0, False
    with Store(db, readonly=True) as r, Store(db) as w:
        while True:
            with transaction(r.conn, immediate=False):
                rows = r.conn.execute(
                    "SELECT j.id, j.generation, j.status, (SELECT MAX(generation) FROM generations g WHERE "
                    "g.job_id = j.id), (SELECT COUNT(*) FROM generations g WHERE g.job_id = j.id), (SELECT "
                    "MAX(generation) FROM best b WHERE b.job_id = j.id), (SELECT MAX(generation) FROM "
                    "populations p WHERE p.job_id = j.id) FROM jobs j").fetchall()
            for job, g, _, gmax, n, bmax, pmax in rows:
                if g >= 0:
                    assert (gmax, n, bmax, pmax) == (g, g + 1, g, g), (job, g, gmax, n, bmax, pmax)
                else:
                    assert (gmax, bmax, pmax) == (None, None, None)
            checks += 1
            if not cancelled and any(j == long and st == "running" and g > 0 for j, g, st, *_ in rows):
                assert w.request(long, "cancel") == "cancelling"  # a running job stops at its next boundary
                cancelled = True
            if all(st in ENDED for _, _, st, *_ in rows):
                break
            assert d.proc.poll() is None, d.log_text()
            time.sleep(0.003)
    os.kill(d.proc.pid, signal.SIGTERM)
    assert d.wait() == 0
    with Store(db, readonly=True) as s:
        jobs = {j["id"]: j for j in s.jobs()}
        assert [jobs[i]["status"] for i in (a, bad, c, orphan, dead, long)] == [
            "done", "failed", "done", "done", "done", "cancelled"]
        assert jobs[long]["generation"] < SIM_GENERATIONS + 40 - 1
        assert any(e["message"].startswith("cancelled after generation") for e in s.events(long))
        assert "c.hoap2.json" in jobs[bad]["error"] and "FileNotFoundError" in jobs[bad]["error"]
        assert any(e["level"] == "error" and "c.hoap2.json" in e["message"] for e in s.events(bad))
        workers = {jobs[i]["worker"] for i in (a, c, orphan, dead)}
        assert len(workers) == 2  # both workers ran jobs
        spans = sorted((jobs[i]["started_at"], jobs[i]["finished_at"]) for i in (a, c))
        assert spans[1][0] < spans[0][1]  # a and c ran at the same time
        assert results(s, a) == reference(tmp_path, job_spec(motion_dir, seed=1))
    assert checks > 50


# ---------------------------------------------------------------------------------------------- costly
# generations
def test_pause_and_sigterm_stop_a_costly_generation_within_a_segment(tmp_path: Path, motion_dir: Path):
    """One stability generation here simulates 600 five-second episodes at 1 ms (millions of steps); pause and
    SIGTERM drop it mid-batch and keep the generation before."""
    spec = job_spec(motion_dir, seed=21).with_(generations=20, stability_generations=3,
                                               ga=GAConfig(population=300),
                                               sim=SimSettings(timestep_s=0.001, settle_s=0.5))
    db = tmp_path / "costly.db"
    with Store(db) as s:
        job = s.create_job(spec.to_json())
    d = Daemon(db)
    wait_for(lambda: job_state(db, job)[1] >= 19, 120, poll=0.001)  # the similarity phase is done
    with Store(db) as s:
        assert s.request(job, "pause") == "pausing"
    wait_for(lambda: job_state(db, job)[0] == "paused", 120, poll=0.05)
    assert job_state(db, job) == ("paused", 19)
    with Store(db) as s:
        messages = [e["message"] for e in s.events(job)]
        assert any(m.startswith("generation 20 abandoned (stopped at") for m in messages), messages
        assert "paused after generation 19" in messages
        assert s.request(job, "resume") == "queued"
    wait_for(lambda: job_state(db, job)[0] == "running", 60, poll=0.01)
    with Store(db, readonly=True) as s:  # wait until the resumed worker is inside generation 20 again
        wait_for(lambda: sum(e["message"].startswith("resuming after generation "
                                                     "19") for e in s.events(job)) == 1, 60)
    os.kill(d.proc.pid, signal.SIGTERM)
    assert d.wait() == 0
    assert job_state(db, job) == ("interrupted", 19)
    with Store(db, readonly=True) as s:
        messages = [e["message"] for e in s.events(job)]
    assert sum(m.startswith("generation 20 abandoned") for m in messages) == 2, messages
    assert messages[-1] == "interrupted after generation 19; resumes at the next daemon start"
