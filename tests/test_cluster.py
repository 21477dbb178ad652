"""Stability episodes on a real Dask cluster on 127.0.0.1: the same results as a local run, a worker killed
mid-chunk changes nothing, every socket is on loopback, the worker keeps one simulator per configuration.

The cluster is a real ``distributed.LocalCluster`` with two worker processes (one thread each), started once
for the module and closed at its end. The daemon-level faults (unreachable or lost scheduler) are in
tests/test_cluster_daemon.py.
"""

from __future__ import annotations

import itertools
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import psutil
import pytest

import robots
from bench.bench_simulate import bench_batch
from db import Store
from engine import cluster
from engine.cluster.episodes import ClusterSimulator, chunk_bounds, simulators_built
from engine.evolution import Evolution, sim_config
from engine.sim import SimConfig, Simulator
from engine.worker import run_job
from motions.io import job_motion
from tests.test_daemon import job_spec, motion_dir, reference, results

__all__ = ["motion_dir"]  # the fixture, shared with test_daemon


@pytest.fixture(scope="module")
def local_cluster() -> Iterator[Any]:
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, worker_dashboard_address=None) as lc:
        yield lc


@pytest.fixture(scope="module")
def client(local_cluster: Any) -> Iterator[Any]:
    c = cluster.connect(local_cluster.scheduler_address)
    yield c
    c.close()


def test_chunks_cover_the_batch_evenly_in_multiples_of_the_worker_threads():
    for n in (1, 2, 7, 16, 40, 100, 101):
        for slots in (1, 2, 3, 8):
            b = chunk_bounds(n, 8, slots)
            assert b[0][0] == 0 and b[-1][1] == n and all(x[1] == y[0] for x, y in itertools.pairwise(b))
            sizes = [hi - lo for lo, hi in b]
            assert max(sizes) <= 8 and max(sizes) - min(sizes) <= 1 and min(sizes) >= 1
            if n >= slots * 8:
                assert len(b) % slots == 0
    assert chunk_bounds(0, 8, 2) == []
    assert chunk_bounds(100, 8, 2) == [(i * 100 // 14, (i + 1) * 100 // 14) for i in range(14)]


def test_addresses_are_checked_with_a_message_naming_the_form():
    assert cluster.parse_address("tcp://127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    assert cluster.parse_address("tls://lab-pc.example:8786") == "tls://lab-pc.example:8786"
    assert cluster.parse_address("local") is None and cluster.parse_address("") is None
    for bad in ("127.0.0.1:8786", "tcp://host", "http://host:80", "tcp://h:99999", "tcp://a b:1"):
        with pytest.raises(cluster.ClusterError, match=r"tcp://HOST:PORT"):
            cluster.parse_address(bad)


def test_every_socket_of_the_cluster_listens_on_loopback_only(local_cluster: Any, client: Any):
    info = cluster.describe(client, local_cluster.scheduler_address)
    assert info["connected"] and info["workers"] == 2 and info["threads"] == 2
    assert all(w["host"] == "127.0.0.1" for w in info["worker_list"])
    pids = [os.getpid(), *client.run(os.getpid).values()]
    listening = [(pid, c.laddr) for pid in pids for c in psutil.Process(pid).net_connections(kind="inet")
                 if c.status == psutil.CONN_LISTEN]
    assert len(listening) >= 3  # the scheduler, and each worker
    assert all(addr.ip == "127.0.0.1" for _, addr in listening), listening


def test_a_separated_job_on_the_cluster_equals_the_local_run_generation_by_generation(
        tmp_path: Path, motion_dir: Path, client: Any):
    spec = job_spec(motion_dir).with_(generations=40, stability_generations=4)
    ref_rows, ref_weights, ref_fitness = reference(tmp_path, spec)
    s = Store(tmp_path / "cluster.db")
    job = s.create_job(spec.to_json())
    s.claim_job("cluster")
    sim = ClusterSimulator(client, spec.student, sim_config(spec))
    out = run_job(s, job, "cluster", evolution=Evolution(spec, source=job_motion, simulator=sim))
    assert out.status == "done", out.error
    rows, weights, fitness = results(s, job)
    assert rows == ref_rows  # every generation's fitness statistics, concordance, stability, time to fall
    assert weights == ref_weights and fitness == ref_fitness
    assert rows[-1][10] is not None and sim.chunks_sent >= 5  # the stability phase really ran on the cluster
    # each worker process built its simulator once, however many chunks it ran
    assert all(built == [("khr2hv", 1)] for built in client.run(simulators_built).values())


def test_a_worker_killed_mid_chunk_is_recomputed_and_the_times_are_unchanged(client: Any):
    spec = robots.load("khr2hv")
    targets = bench_batch(spec, 16)
    cfg = SimConfig(timestep_s=0.005)
    with Simulator("khr2hv", cfg) as local:
        expected = local.time_to_fall_batch(targets, 50.0)
    assert 0 < int((expected < expected.max()).sum()) < len(expected)  # some fall, some stand
    sim = ClusterSimulator(client, "khr2hv", cfg)
    pids = client.run(os.getpid)
    got: dict[str, Any] = {}

    def run() -> None:
        try:
            got["times"] = sim.time_to_fall_batch(targets, 50.0)
        except BaseException as e:  # reported by the assertion below
            got["error"] = e

    th = threading.Thread(target=run)
    th.start()
    deadline = time.monotonic() + 60
    busy: list[str] = []
    while time.monotonic() < deadline and not busy:
        busy = [w for w, keys in client.processing().items() if keys]
        time.sleep(0.01)
    assert busy, "no chunk started"
    time.sleep(0.3)  # well inside the chunk (8 episodes of 5 s at dt 5 ms: seconds of work)
    assert any(client.processing().values()), "the chunks finished before the kill"
    victim = pids[busy[0]]
    os.kill(victim, signal.SIGKILL)
    th.join(180)
    assert not th.is_alive()
    assert "error" not in got, got.get("error")
    assert np.array_equal(got["times"], expected)
    assert not psutil.pid_exists(victim) or psutil.Process(victim).status() == psutil.STATUS_ZOMBIE


def test_a_stop_request_drops_the_generation_while_its_chunks_are_out(client: Any):
    from engine.sim import SimulationStopped

    targets = bench_batch(robots.load("khr2hv"), 16)
    sim = ClusterSimulator(client, "khr2hv", SimConfig(timestep_s=0.005))
    asked: list[bool] = []  # one entry per call from the moment the chunks are out: True, stop

    def stop() -> bool:
        if asked or any(client.processing().values()):
            asked.append(True)
        return bool(asked)

    sim.should_stop = stop
    with pytest.raises(SimulationStopped):
        sim.time_to_fall_batch(targets, 50.0)
    # asked while chunks were out, and obeyed at that very check: the simulator did not wait for them
    # (a bound in checks, not in seconds, so that it holds on a loaded machine)
    assert asked == [True]
    sim.should_stop = None
    with Simulator("khr2hv", SimConfig(timestep_s=0.005)) as local:  # the cluster still works afterwards
        assert np.array_equal(sim.time_to_fall_batch(targets[:4], 50.0),
                              local.time_to_fall_batch(targets[:4], 50.0))
