"""The SQLite store: migrations, connection settings, atomic claims, per-generation commits, readers."""

from __future__ import annotations

import multiprocessing as mp
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from db import Store, StoreError, connect, transaction
from db.migrations import available, current_version, migrate
from engine.evolution import Evolution
from engine.jobspec import JobSpec
from engine.worker import run_job
from tests.conftest import ARM_S, ARM_T, ROOT

SPEC = JobSpec(experiment="custom", method="similarity", train=("a",), test=("b",), teacher_joints=ARM_T,
               student_joints=ARM_S, generations=30, seed=5)


def _rec(g: int) -> dict:
    return {"generation": g, "phase": "similarity", "training": "a", "best_fitness": 1.0 + g,
            "mean_fitness": 0.5,
            "std_fitness": 0.1, "min_fitness": 0.0, "train_concordance": 50.0, "test_concordance": None,
            "best_sse": 1.0, "stability": None, "time_to_fall_s": None, "wall_s": 0.01}


def _commit(store: Store, job: int, g: int, worker: str = "w") -> None:
    rng = np.random.default_rng(g)
    store.commit_generation(job, _rec(g), rng.random((6, 4)), rng.random(6), rng.bit_generator.state,
                            np.zeros(4), {"m": g}, worker=worker)


def test_connection_settings_and_migrations(tmp_path: Path):
    s = Store(tmp_path / "a.db")
    assert s.conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    assert s.conn.execute("PRAGMA foreign_keys").fetchone()[0] == 1
    assert s.conn.execute("PRAGMA busy_timeout").fetchone()[0] >= 1000
    assert current_version(s.conn) == len(available())
    assert migrate(s.conn) == []  # idempotent
    rows = s.conn.execute("SELECT version, name FROM schema_migrations").fetchall()
    assert [r[0] for r in rows] == [v for v, _, _ in available()]


def test_readonly_store_refuses_a_missing_file(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="no imitate database"):
        Store(tmp_path / "missing.db", readonly=True)


def test_failed_migration_leaves_no_trace(tmp_path: Path, monkeypatch):
    conn = connect(tmp_path / "m.db")
    bad = tmp_path / "001_initial.sql"
    bad.write_text("CREATE TABLE half_done (x INTEGER);\nTHIS IS NOT SQL;\n")
    import db.migrations as mig

    monkeypatch.setattr(mig, "available", lambda: [(1, "initial", bad)])
    with pytest.raises(Exception, match="syntax"):
        mig.migrate(conn)
    assert conn.execute("SELECT name FROM sqlite_master WHERE name = 'half_done'").fetchone() is None
    assert mig.applied(conn) == []


def test_population_retention_keeps_every_kth_and_the_latest(tmp_path: Path):
    s = Store(tmp_path / "r.db")
    job = s.create_job(SPEC.to_json(), population_every=5, status="running", worker="w")
    for g in range(13):
        _commit(s, job, g)
    assert s.population_generations(job) == [0, 5, 10, 12]
    ck = s.latest_checkpoint(job)
    assert ck is not None and ck.generation == 12
    assert len(s.generations(job)) == 13


def test_commit_is_refused_for_another_worker_or_a_gap(tmp_path: Path):
    s = Store(tmp_path / "w.db")
    job = s.create_job(SPEC.to_json(), status="running", worker="w")
    with pytest.raises(StoreError, match="not running under worker"):
        _commit(s, job, 0, worker="intruder")
    _commit(s, job, 0)
    with pytest.raises(StoreError, match="does not follow"):
        _commit(s, job, 2)
    assert [r["generation"] for r in s.generations(job)] == [0]  # nothing half-written


def _claim_all(path: str, out: mp.Queue) -> None:
    s = Store(path)
    got = []
    while (row := s.claim_job(f"worker-{mp.current_process().pid}")) is not None:
        got.append(row["id"])
    out.put(got)


def test_claims_are_atomic_across_processes(tmp_path: Path):
    path = str(tmp_path / "c.db")
    s = Store(path)
    ids = [s.create_job(SPEC.to_json()) for _ in range(40)]
    q: mp.Queue = mp.Queue()
    procs = [mp.Process(target=_claim_all, args=(path, q)) for _ in range(3)]
    for p in procs:
        p.start()
    got = [q.get(timeout=60) for _ in procs]
    for p in procs:
        p.join(timeout=60)
    claimed = sorted(i for g in got for i in g)
    assert claimed == sorted(ids)  # every job once, none twice


def test_control_requests(tmp_path: Path):
    s = Store(tmp_path / "q.db")
    a = s.create_job(SPEC.to_json())
    assert s.request(a, "pause") == "paused"
    assert s.claim_job("w") is None  # paused jobs are not claimed
    assert s.request(a, "resume") == "queued"
    row = s.claim_job("w")
    assert row is not None and row["id"] == a
    assert s.request(a, "cancel") == "cancelling"
    assert s.requested(a) == "cancel"
    with pytest.raises(StoreError, match="only paused"):
        s.request(a, "resume")


def test_stale_running_jobs_become_interrupted(tmp_path: Path):
    s = Store(tmp_path / "s.db")
    a = s.create_job(SPEC.to_json())
    s.claim_job("dead-worker")
    with transaction(s.conn):
        s.conn.execute("UPDATE jobs SET heartbeat_at = heartbeat_at - 100 WHERE id = ?", (a,))
    assert s.recover_stale(stale_after_s=30) == [a]
    assert s.job(a)["status"] == "interrupted"


def test_run_job_resumes_after_interruption_bit_for_bit(tmp_path: Path, synth_source):
    s = Store(tmp_path / "j.db")
    a = s.create_job(SPEC.to_json())
    s.claim_job("w")
    n = {"gens": 0}

    def stop_after_some() -> bool:
        n["gens"] += 1
        return n["gens"] > 11

    out = run_job(s, a, "w", should_stop=stop_after_some, evolution=Evolution(SPEC, source=synth_source))
    assert out.status == "interrupted" and s.job(a)["generation"] < SPEC.total_generations - 1
    s.claim_job("w2")
    out2 = run_job(s, a, "w2", evolution=Evolution(SPEC, source=synth_source))
    assert out2.status == "done"
    b = s.create_job(SPEC.to_json())
    s.claim_job("w3")
    out3 = run_job(s, b, "w3", evolution=Evolution(SPEC, source=synth_source))
    assert out2.result is not None and out3.result is not None
    assert np.array_equal(out2.result.matrix.weights, out3.result.matrix.weights)
    assert [r["best_fitness"] for r in s.generations(a)] == [r["best_fitness"] for r in s.generations(b)]


def test_a_failing_job_records_why_and_touches_no_other(tmp_path: Path, synth_source):
    s = Store(tmp_path / "f.db")
    bad = SPEC.with_(train=("no_such_motion",))
    a = s.create_job(bad.to_json())
    b = s.create_job(SPEC.to_json())
    s.claim_job("w")
    out = run_job(s, a, "w", evolution=None)
    assert out.status == "failed"
    assert "no_such_motion" in (s.job(a)["error"] or "")
    assert s.job(b)["status"] == "queued"


WRITER = textwrap.dedent(
    """
    import sys
    sys.path.insert(0, {root!r})
    from db import Store
    from engine.evolution import Evolution
    from engine.jobspec import JobSpec
    from engine.worker import run_job
    from tests.conftest import synthetic_source
    s = Store({path!r})
    spec = JobSpec.loads(s.job({job})["spec"])
    s.claim_job("writer")
    run_job(s, {job}, "writer", evolution=Evolution(spec, source=synthetic_source))
    """
)


def test_a_polling_reader_never_sees_half_a_generation(tmp_path: Path):
    path = tmp_path / "rw.db"
    s = Store(path)
    spec = SPEC.with_(generations=400)
    job = s.create_job(spec.to_json(), population_every=0)
    proc = subprocess.Popen([sys.executable, "-c", WRITER.format(root=str(ROOT), path=str(path), job=job)])
    reader = Store(path, readonly=True)
    seen = set()
    deadline = time.time() + 120
    try:
        while proc.poll() is None and time.time() < deadline:
            with transaction(reader.conn, immediate=False):
                g = reader.conn.execute("SELECT generation FROM jobs WHERE id = ?", (job,)).fetchone()[0]
                n_gen = reader.conn.execute("SELECT COUNT(*), MAX(generation) FROM generations WHERE job_id "
                                            "= ?",
                                            (job,)).fetchone()
                n_best = reader.conn.execute("SELECT MAX(generation) FROM best WHERE job_id = ?",
                                             (job,)).fetchone()[0]
                pops = reader.conn.execute("SELECT generation FROM populations WHERE job_id = ?",
                                           (job,)).fetchall()
            if g >= 0:
                assert n_gen[0] == g + 1 and n_gen[1] == g and n_best == g
                assert [r[0] for r in pops] == [g]
                seen.add(g)
    finally:
        proc.wait(timeout=120)
    assert proc.returncode == 0
    assert len(seen) > 3  # the reader really overlapped the writer
    assert reader.job(job)["status"] == "done"


def test_a_job_records_the_versions_it_ran_with_and_a_resume_under_others_is_logged(tmp_path: Path):
    from db import views
    from db.versions import describe, versions

    s = Store(tmp_path / "v.db")
    queued = s.create_job(SPEC.to_json())
    assert views.read_job(s, queued)["versions"] is None  # not run yet
    mine = versions()
    assert set(mine) == {"imitate", "mujoco", "numpy", "python"}
    claimed = s.claim_job("w1", mine)
    assert claimed is not None and claimed["id"] == queued
    assert views.read_job(s, queued)["versions"] == mine
    s.set_status(queued, "interrupted")
    other = {**mine, "mujoco": "0.0.1"}
    s.claim_job("w2", other)
    assert views.read_job(s, queued)["versions"] == other
    assert any("other versions" in e["message"] for e in views.read_events(s, queued))
    fg = s.create_job(SPEC.to_json(), status="running", worker="fg", versions=mine)
    assert views.read_job(s, fg)["versions"] == mine
    assert describe(mine).startswith(f"imitate {mine['imitate']}, mujoco {mine['mujoco']}")


def test_the_migrated_tables_match_the_records_defined_once(tmp_path: Path):
    """db/records.py defines the statuses and the generation record; the SQL migrations, the TUI's own
    reader and the views must agree with it (sqlite-utils reads the schema back)."""
    import dataclasses
    import re

    import sqlite_utils

    from db import CLAIMABLE, ENDED, GENERATION_COLUMNS, GENERATION_FIELDS, STATUSES, GenerationRecord
    from tui.data import Generation

    s = Store(tmp_path / "schema.db")
    db = sqlite_utils.Database(s.conn)
    assert tuple(db.table("generations").columns_dict) == GENERATION_COLUMNS
    assert db.table("generations").pks == ["job_id", "generation"]
    check = re.search(r"CHECK \(status IN \(([^)]*)\)\)", db.table("jobs").schema)
    assert check is not None and tuple(re.findall(r"'(\w+)'", check.group(1))) == STATUSES
    assert set(ENDED) | {"running", "paused"} | set(CLAIMABLE) == set(STATUSES)
    assert tuple(f.name for f in dataclasses.fields(GenerationRecord)) == GENERATION_FIELDS
    # the TUI reads the same
    assert tuple(f.name for f in dataclasses.fields(Generation)) == GENERATION_FIELDS
    job = s.create_job(SPEC.to_json())
    s.claim_job("w")
    _commit(s, job, 0)
    from db import views

    (row,) = views.read_job(s, job, history=True)["history"]
    assert tuple(row) == GENERATION_COLUMNS


def test_a_record_missing_a_field_is_refused(tmp_path: Path):
    s = Store(tmp_path / "r.db")
    job = s.create_job(SPEC.to_json())
    s.claim_job("w")
    rec = _rec(0)
    del rec["best_sse"]
    rng = np.random.default_rng(0)
    with pytest.raises(StoreError, match="lacks best_sse"):
        s.commit_generation(job, rec, rng.random((6, 4)), rng.random(6), rng.bit_generator.state, np.zeros(4),
                            {},
                            worker="w")
    assert s.generations(job) == []


def test_one_data_folder_holds_the_database_unless_imitate_db_names_it(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch):
    from db import default_db_path

    monkeypatch.delenv("IMITATE_DB", raising=False)
    monkeypatch.delenv("IMITATE_DATA", raising=False)
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    monkeypatch.delenv("IMITATE_DATA_DIR", raising=False)
    assert default_db_path() == tmp_path / "xdg" / "imitate" / "imitate.db"
    monkeypatch.setenv("IMITATE_DATA_DIR", str(tmp_path / "data"))
    assert default_db_path() == tmp_path / "data" / "imitate.db"
    monkeypatch.setenv("IMITATE_DB", str(tmp_path / "elsewhere.db"))
    assert default_db_path() == tmp_path / "elsewhere.db"
