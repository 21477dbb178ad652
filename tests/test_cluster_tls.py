"""A cluster over TLS on 127.0.0.1, set up as in docs/cluster.md (Dask's TLS settings):
``imitate scheduler --tls`` and ``imitate worker`` with certificates of a CA the test makes with openssl; a
client with them simulates, one without them or over plain tcp:// is refused with one line."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import dask
import numpy as np
import pytest

import robots
from bench.bench_simulate import bench_batch
from engine import cluster
from engine.cluster.episodes import ClusterSimulator
from engine.sim import SimConfig, Simulator
from tests.test_cluster_daemon import Proc, procs

__all__ = ["procs"]  # the fixture


def make_certificates(d: Path) -> None:
    """A CA and one node certificate for 127.0.0.1 signed by it (PEM files in ``d``)."""
    openssl = shutil.which("openssl")
    if openssl is None:
        pytest.fail("openssl is needed to make the test's certificates (apt-get install openssl)")

    def run(*args: str) -> None:
        subprocess.run([openssl, *args], cwd=d, check=True, capture_output=True, timeout=60)

    run("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out", "ca.pem", "-days", "2",
        "-subj", "/CN=imitate-test-ca")
    run("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "node.key", "-out", "node.csr", "-subj",
        "/CN=127.0.0.1")
    (d / "ext").write_text("subjectAltName=IP:127.0.0.1\n")
    run("x509", "-req", "-in", "node.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial", "-out",
        "node.pem",
        "-days", "2", "-extfile", "ext")


def tls_settings(d: Path) -> dict[str, object]:
    out: dict[str, object] = {"distributed.comm.require-encryption": True,
                              "distributed.comm.tls.ca-file": str(d / "ca.pem")}
    for role in ("scheduler", "worker", "client"):
        out[f"distributed.comm.tls.{role}.cert"] = str(d / "node.pem")
        out[f"distributed.comm.tls.{role}.key"] = str(d / "node.key")
    return out


def as_env(settings: dict[str, object]) -> dict[str, str]:
    """Dask's configuration as its environment variables (``DASK_DISTRIBUTED__COMM__TLS__CA_FILE``, ...)."""
    return {"DASK_" + k.upper().replace(".", "__").replace("-", "_"): str(v) for k, v in settings.items()}


def test_a_tls_cluster_simulates_and_refuses_clients_without_certificates(tmp_path: Path, procs: list[Proc]):
    make_certificates(tmp_path)
    settings = tls_settings(tmp_path)
    env = as_env(settings)
    assert env["DASK_DISTRIBUTED__COMM__TLS__CA_FILE"] == str(tmp_path / "ca.pem")
    old = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # the CLI processes below inherit the configuration
    try:
        sched = Proc(["scheduler", "--tls", "--port", "0", "--json"], tmp_path / "scheduler.log")
        procs.append(sched)
        address = sched.json_out(60)["address"]
        work = Proc(["worker", "--cluster", address, "--nworkers", "1", "--json"], tmp_path / "worker.log")
        procs.append(work)
        assert work.json_out(120)["workers"][0].startswith("tls://127.0.0.1:")
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    assert address.startswith("tls://127.0.0.1:")
    # without this machine's TLS configuration: refused at once, saying what is missing
    with pytest.raises(cluster.ClusterError, match="TLS configuration"):
        cluster.connect(address, 3)
    # plain tcp:// to the TLS port: no Dask answer
    with pytest.raises(cluster.ClusterError, match="did not answer"):
        cluster.connect(address.replace("tls://", "tcp://"), 3)
    batch = bench_batch(robots.load("khr2hv"), 4)
    cfg = SimConfig(timestep_s=0.005)
    with dask.config.set(settings):
        client = cluster.connect(address, 10)
        try:
            info = cluster.describe(client, address)
            assert (info["workers"], info["threads"]) == (1, 1)
            got = ClusterSimulator(client, "khr2hv", cfg).time_to_fall_batch(batch, 50.0)
        finally:
            client.close()
    with Simulator("khr2hv", cfg) as local:
        assert np.array_equal(got, local.time_to_fall_batch(batch, 50.0))
    r = subprocess.run([sys.executable, "-m", "cli", "daemon", "start", "--db", str(tmp_path / "t.db"),
                        "--cluster", address, "--cluster-timeout", "3"], capture_output=True, text=True,
                        timeout=120,
                       env={k: v for k, v in os.environ.items() if not k.startswith("DASK_")})
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "TLS configuration" in r.stderr, r.stderr
