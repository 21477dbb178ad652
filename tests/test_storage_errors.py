"""Storage errors interrupt a job instead of failing it: a real full disk (a small tmpfs mounted for the
test), and a database locked by another connection past the busy timeout. The job resumes from its last
committed generation to the same result bit for bit; ``submit`` on a full disk says so in one line and queues
nothing. If even the interruption cannot be recorded, the job is logged and reclaimed as stale."""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from db import Store
from engine.evolution import Evolution
from engine.ga import GAConfig
from engine.worker import run_job
from motions import formats
from tests.conftest import ARM_S, ARM_T, synthetic_source
from tests.test_store import SPEC

BIG = SPEC.with_(generations=120, ga=GAConfig(population=400))  # ~55 kB per kept generation


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 2 MiB tmpfs mounted at a fresh folder (the test runs as root, as .ci/run does)."""
    if os.geteuid() != 0:
        pytest.fail("the disk-full tests mount a small tmpfs and need root (.ci/run runs as root)")
    mnt = tmp_path / "disk"
    mnt.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mnt)], check=True)
    try:
        yield mnt
    finally:
        subprocess.run(["umount", "-l", str(mnt)], check=False)


def _result(store: Store, job: int) -> tuple[Any, list[float]]:
    return (json.loads(store.job(job)["result"])["matrix"]["weights"],
            [r["best_fitness"] for r in store.generations(job)])


def _reference(tmp_path: Path) -> tuple[Any, list[float]]:
    with Store(tmp_path / "reference.db") as s:
        job = s.create_job(BIG.to_json(), population_every=1)
        s.claim_job("ref")
        assert run_job(s, job, "ref", evolution=Evolution(BIG, source=synthetic_source)).status == "done"
        return _result(s, job)


def test_a_full_disk_interrupts_the_job_which_resumes_bit_for_bit(tmp_path: Path, small_disk: Path):
    store = Store(small_disk / "full.db")
    job = store.create_job(BIG.to_json(), population_every=1)  # keeps every population: the disk fills up
    store.claim_job("w")
    out = run_job(store, job, "w", evolution=Evolution(BIG, source=synthetic_source))
    assert out.status == "interrupted" and out.error is not None and "disk is full" in out.error, out
    row = store.job(job)
    assert row["status"] == "interrupted" and 0 < row["generation"] < BIG.total_generations - 1
    assert any("storage error" in e["message"] and "disk is full" in e["message"] for e in store.events(job))
    store.close()

    subprocess.run(["mount", "-o", "remount,size=64m", str(small_disk)], check=True)  # room again
    with Store(small_disk / "full.db") as s:
        assert s.claim_job("w2")["id"] == job  # type: ignore[index]
        assert run_job(s, job, "w2", evolution=Evolution(BIG, source=synthetic_source)).status == "done"
        assert _result(s, job) == _reference(tmp_path)


def _fill(folder: Path) -> None:
    """Write a file until the disk is full."""
    with open(folder / "filler", "wb") as f:
        try:
            while True:
                f.write(b"\0" * 65536)
                f.flush()
        except OSError:
            pass


def test_submit_on_a_full_disk_says_so_in_one_line_and_queues_nothing(tmp_path: Path, small_disk: Path):
    motions = tmp_path / "motions"
    motions.mkdir()
    for robot in ("hoap2", "khr2hv"):
        formats.write_json(synthetic_source("a", robot), motions / f"a.{robot}.json")
    job = tmp_path / "job.toml"
    job.write_text(f'train = ["{motions / "a.hoap2.json"}"]\ntest = []\nteacher_joints = '
                   f'{json.dumps(list(ARM_T))}\nstudent_joints = {json.dumps(list(ARM_S))}\nmethod = '
                   '"similarity"\ngenerations = 5\n')
    db = small_disk / "q.db"
    with Store(db) as s:
        s.log(None, "created")
    _fill(small_disk)
    env = {k: v for k, v in os.environ.items() if k not in ("IMITATE_HOST", "IMITATE_DB")}
    r = subprocess.run([sys.executable, "-m", "cli", "submit", str(job), "--db", str(db)],
                       capture_output=True,
                       text=True, timeout=120, env=env)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert str(db) in lines[0] and "full" in lines[0] and "free space" in lines[0], lines[0]
    (small_disk / "filler").unlink()
    with Store(db, readonly=True) as s:
        assert s.jobs() == []


def test_a_job_whose_end_cannot_be_recorded_is_logged_and_reclaimed_as_stale(tmp_path: Path, caplog: Any):
    path = tmp_path / "locked.db"
    spec = SPEC.with_(generations=12)
    store = Store(path)
    store.conn.execute("PRAGMA busy_timeout = 300")  # the worker gives up on the lock after 0.3 s
    job = store.create_job(spec.to_json())
    store.claim_job("w")
    other = Store(path)  # another process's connection that takes the write lock and keeps it

    def lock_after_generation_3(rec: Any, _evo: Evolution) -> None:
        if rec.generation == 3:
            other.conn.execute("BEGIN IMMEDIATE")

    with caplog.at_level(logging.ERROR, logger="imitate.worker"):
        out = run_job(store, job, "w", on_generation=lock_after_generation_3,
                      evolution=Evolution(spec, source=synthetic_source))
    other.conn.execute("ROLLBACK")
    assert out.status == "interrupted" and "locked" in (out.error or "") and str(path) in (out.error or "")
    assert store.job(job)["status"] == "running" and store.job(job)["generation"] == 3  # nothing recorded
    assert any(f"job {job} interrupted" in r.getMessage() and "refused to record it" in r.getMessage()
               for r in caplog.records), [r.getMessage() for r in caplog.records]
    heartbeat = store.job(job)["heartbeat_at"]
    assert store.recover_stale(120, now=heartbeat + 119) == []
    assert store.recover_stale(120, now=heartbeat + 121) == [job]
    assert store.claim_job("w2")["id"] == job  # type: ignore[index]
    assert run_job(store, job, "w2", evolution=Evolution(spec, source=synthetic_source)).status == "done"
    with Store(tmp_path / "ref.db") as ref:
        r = ref.create_job(spec.to_json())
        ref.claim_job("ref")
        run_job(ref, r, "ref", evolution=Evolution(spec, source=synthetic_source))
        assert _result(store, job) == _result(ref, r)
