"""One job loop (engine.runner) for every kind: a pause or cancel inside a generation, a full disk and a lost
Dask scheduler end a cross-validation job (engine.cv) exactly as they end a single-run GA job, and both
resume bit for bit. Real simulations, a real database, a real tmpfs, a real scheduler process on 127.0.0.1.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from db import Store
from engine import cluster
from engine.cv import CvSpec, run_cv_job
from engine.evolution import Evolution, sim_config
from engine.ga import GAConfig
from engine.jobspec import JobSpec, SimSettings
from engine.runner import JobOutcome
from engine.sim import Simulator
from engine.worker import run_job
from tests.conftest import arm_job, synthetic_source
from tests.test_cluster_daemon import Proc, free_port
from tests.test_storage_errors import small_disk

__all__ = ["small_disk"]  # the fixture, shared with test_storage_errors

KINDS = ("ga", "cv")

SIM = SimSettings(timestep_s=0.005, settle_s=0.5)
# every generation simulates (mixed): 6 individuals x 2 motions of 5.5 s = 22 segments of 0.25 s each
GA_SPEC = arm_job(method="mixed", train=("a", "b"), test=(), generations=4, ga=GAConfig(population=6),
                  sim=SIM)
# leave one out over 3 motions, then the final fit: 4 runs of 3 generations, each trained on 2 or 3 motions
CV_SPEC = CvSpec(job=GA_SPEC.with_(train=("a", "b", "c"), generations=3), folds=0)


def spec_json(kind: str, generations: int | None = None) -> dict[str, Any]:
    if kind == "ga":
        return (GA_SPEC if generations is None else GA_SPEC.with_(generations=generations)).to_json()
    job = CV_SPEC.job if generations is None else CV_SPEC.job.with_(generations=generations)
    return CvSpec(job=job, folds=0).to_json()


def start(kind: str, store: Store, job: int, simulator: Any = None, **kw: Any) -> JobOutcome:
    """Run a claimed job of ``kind`` through its entry point (engine.worker.run_job, engine.cv.run_cv_job)."""
    if kind == "cv":
        return run_cv_job(store, job, "w", source=synthetic_source, simulator=simulator, **kw)
    spec = JobSpec.loads(store.job(job)["spec"])
    return run_job(store, job, "w", evolution=Evolution(spec, source=synthetic_source, simulator=simulator),
                   **kw)


def result(store: Store, job: int) -> tuple[Any, list[float]]:
    """The job's final matrix weights and every generation's best fitness."""
    return (json.loads(store.job(job)["result"])["matrix"]["weights"],
            [r["best_fitness"] for r in store.generations(job)])


_REFERENCES: dict[tuple[str, int | None, int], tuple[Any, list[float]]] = {}


def reference(tmp_path: Path, kind: str, generations: int | None = None, population: int = 6) -> Any:
    """The job run without interruption (computed once per module run)."""
    key = (kind, generations, population)
    if key not in _REFERENCES:
        with Store(tmp_path / f"ref-{kind}.db") as s:
            d = spec_json(kind, generations)
            d["ga"]["population"] = population
            job = s.create_job(d)
            s.claim_job("w")
            assert start(kind, s, job).status == "done"
            _REFERENCES[key] = result(s, job)
    return _REFERENCES[key]


def wait_for(pred: Callable[[], bool], timeout: float = 300.0) -> None:
    deadline = time.monotonic() + timeout
    while not pred():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.001)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(("action", "status"), [("pause", "paused"), ("cancel", "cancelled")])
def test_pause_and_cancel_inside_a_generation_take_effect_within_one_segment(tmp_path: Path, kind: str,
                                                                           action: str, status: str):
    path = tmp_path / "j.db"
    store = Store(path)
    job = store.create_job(spec_json(kind))
    store.claim_job("w")
    sim = Simulator("khr2hv", sim_config(GA_SPEC, threads=1))
    segment = int(sim._segment_steps)
    got: dict[str, JobOutcome] = {}
    runner = threading.Thread(target=lambda: got.update(
        out=start(kind, Store(path), job, simulator=sim, request_poll_s=0.0)))
    runner.start()
    control = Store(path)
    try:
        wait_for(lambda: control.job(job)["generation"] >= 1 or not runner.is_alive())
        steps = sim.steps_simulated
        wait_for(lambda: sim.steps_simulated >= steps + 2 * segment or not runner.is_alive())
        g_request = control.job(job)["generation"]
        control.request(job, action)
        steps_at_request = sim.steps_simulated
    finally:
        runner.join(timeout=300)
    assert got["out"].status == status
    row = control.job(job)
    assert row["status"] == status and row["requested"] is None and row["generation"] in (g_request,
                                                                                          g_request + 1)
    # the check before every segment reads the request: at most the segment in progress ends after it
    assert sim.steps_simulated - steps_at_request <= 12 * segment
    assert any(e["message"].startswith(f"{status} after generation") for e in control.events(job))
    if action == "pause":  # resumed: the same job as one never paused
        control.request(job, "resume")
        control.claim_job("w")
        assert start(kind, control, job).status == "done"
        assert result(control, job) == reference(tmp_path, kind)


@pytest.mark.parametrize("kind", KINDS)
def test_a_full_disk_interrupts_the_job_which_resumes_bit_for_bit(tmp_path: Path, small_disk: Path,
                                                                  kind: str):
    # similarity only, a big population, every population kept: ~55 kB a generation fills 2 MiB in fewer
    # generations than the job has (120; the cv job: 4 runs of 40)
    d = spec_json(kind, generations=120 if kind == "ga" else 40)
    d.update(method="similarity")
    d["ga"]["population"] = 400
    store = Store(small_disk / "full.db")
    job = store.create_job(d, population_every=1)
    store.claim_job("w")
    out = start(kind, store, job)
    assert out.status == "interrupted" and out.error is not None and "disk is full" in out.error, out
    row = store.job(job)
    assert row["status"] == "interrupted" and 0 < row["generation"] < row["total_generations"] - 1
    assert any("storage error" in e["message"] and "disk is full" in e["message"] for e in store.events(job))
    store.close()

    import subprocess

    subprocess.run(["mount", "-o", "remount,size=64m", str(small_disk)], check=True)  # room again
    with Store(small_disk / "full.db") as s:
        assert s.claim_job("w")["id"] == job  # type: ignore[index]
        assert start(kind, s, job).status == "done"
        with Store(tmp_path / "ref.db") as ref:
            r = ref.create_job(d)
            ref.claim_job("w")
            assert start(kind, ref, r).status == "done"
            assert result(s, job) == result(ref, r)


@pytest.fixture
def scheduler(tmp_path: Path) -> Iterator[tuple[Proc, Any]]:
    """A scheduler process and one worker process on 127.0.0.1, and a client of the scheduler."""
    port = free_port()
    sched = Proc(["scheduler", "--port", str(port), "--json"], tmp_path / "scheduler.log")
    work = None
    client = None
    try:
        address = sched.json_out(60)["address"]
        work = Proc(["worker", "--cluster", address, "--nworkers", "1", "--json"], tmp_path / "worker.log")
        work.json_out(120)
        client = cluster.connect(address)
        yield sched, client
    finally:
        if client is not None:
            client.close()
        for p in (work, sched):
            if p is not None:
                p.stop()


@pytest.mark.parametrize("kind", KINDS)
def test_a_lost_scheduler_interrupts_the_job_which_resumes_bit_for_bit(tmp_path: Path, kind: str,
                                                                       scheduler: tuple[Proc, Any]):
    from engine.cluster.episodes import ClusterSimulator

    sched, client = scheduler
    store = Store(tmp_path / "c.db")
    job = store.create_job(spec_json(kind))
    store.claim_job("w")
    sim = ClusterSimulator(client, "khr2hv", sim_config(GA_SPEC))

    def kill_after_generation_1(rec: Any, _stepper: Any) -> None:
        if rec.generation == 1:
            sched.stop()  # SIGKILL, and waited for

    out = start(kind, store, job, simulator=sim, on_generation=kill_after_generation_1)
    assert out.status == "interrupted" and "lost the Dask scheduler" in (out.error or ""), out
    row = store.job(job)
    assert row["status"] == "interrupted" and row["generation"] == 1
    assert any("lost the Dask scheduler" in e["message"] for e in store.events(job))
    assert sim.chunks_sent > 0  # generations 0 and 1 really simulated on the cluster
    store.claim_job("w")  # resumed on this machine
    assert start(kind, store, job).status == "done"
    assert result(store, job) == reference(tmp_path, kind)
    assert any("resuming after generation 1" in e["message"] for e in store.events(job))
