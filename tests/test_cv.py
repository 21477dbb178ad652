"""Cross-validation over the corpus (engine.cv): the folds, the stored job, resume, job files and the CLI."""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import numpy as np
import pytest

from cli import main
from db import Store
from engine import experiments, jobtoml
from engine.cv import CvOutcome, CvSpec, fold_split, is_cv, run_cv_job
from engine.jobspec import JobSpecError
from motions import corpus

SMALL = ("turn_left", "turn_right", "happy")
"""Three short corpus motions (1.5–2.4 s) for the end-to-end runs."""


def small_spec(folds: int = 0, final: bool = True, generations: int = 4) -> CvSpec:
    return experiments.corpus_cv(method="similarity", generations=generations, population=8, seed=3,
                                 folds=folds,
                                 final=final, motions=SMALL)


def test_every_motion_is_held_out_exactly_once_and_never_trained_on() -> None:
    names = corpus.names()
    for folds in (0, 2, 3, 5, len(names)):
        held = fold_split(names, folds, seed=7)
        assert sorted(m for h in held for m in h) == sorted(names)
        assert max(map(len, held)) - min(map(len, held)) <= 1
    spec = experiments.corpus_cv(folds=5, seed=1)
    runs = spec.runs()
    assert len(runs) == 6 and runs[-1].train == names and runs[-1].test == ()
    for run, held in zip(runs, spec.held_out(), strict=False):
        assert run.test == held
        assert not set(run.train) & set(run.test)  # no training motion leaks into its own test fold
        assert set(run.train) | set(run.test) == set(names)
        assert run.stability_motions == run.train  # the stability phase plays the training motions only


def test_folds_are_seeded() -> None:
    names = corpus.names()
    assert fold_split(names, 5, 0) == fold_split(names, 5, 0)
    assert fold_split(names, 5, 0) != fold_split(names, 5, 1)
    assert fold_split(names, 0, 5) == [(n,) for n in names]  # leave one out: corpus order, no shuffle
    with pytest.raises(JobSpecError, match="folds must be 0"):
        fold_split(names, 1, 0)
    with pytest.raises(JobSpecError, match="folds must be 0"):
        fold_split(names, 15, 0)


def test_spec_round_trips_and_says_its_total() -> None:
    spec = experiments.corpus_cv(method="separated", generations=30, stability_generations=5, folds=4, seed=2)
    d = spec.to_json()
    assert is_cv(d) and d["total_generations"] == 5 * 35 and d["experiment"] == "corpus"
    assert len(d["teacher_joints"]) == 21 and len(d["student_joints"]) == 16
    assert CvSpec.loads(spec.dumps()) == spec
    with pytest.raises(JobSpecError, match="folds must be an integer"):
        CvSpec.from_json({**d, "folds": "5"})


def _run(store: Store, spec: CvSpec, stop_after: int | None = None) -> tuple[int, CvOutcome]:
    job = store.create_job(spec.to_json(), status="running", worker="w")
    seen = {"n": 0}

    def on_gen(_rec: object, _evo: object) -> None:
        seen["n"] += 1

    out = run_cv_job(store, job, "w", should_stop=lambda: stop_after is not None and seen["n"] >= stop_after,
                     on_generation=on_gen)
    return job, out


def test_cv_job_runs_folds_and_resumes_bit_for_bit(tmp_path: Path) -> None:
    spec = small_spec()
    with Store(tmp_path / "a.db") as store:
        job, whole = _run(store, spec)
        assert whole.status == "done", whole.error
        row = store.job(job)
        assert row["total_generations"] == 4 * 4 and row["generation"] == 15
    res = whole.result
    assert res is not None and res["folds"] == 3
    for f in res["fold_reports"]:
        (m,) = f["motions"]
        assert m["motion"] not in f["train"] and len(f["train"]) == 2
        for c in ("method", "naive_copy", "least_squares", "ridge"):
            assert 0.0 <= m[c]["concordance"] <= 100.0 and m[c]["rms_deg"] > 0
            assert (m[c]["time_to_fall_s"] >= m["episode_s"] - 1e-9) == m[c]["stands"]
            # imitate check's kinematic verdicts of the converted motion (engine.cv.feasibility)
            assert m[c]["collision_frames"] >= 0 and m[c]["speed_steps_over"] >= 0
        assert m["original"]["stands"]  # Kondo's own motion stands
    s = res["summary"]
    assert s["original"] == {"stands": 3, "of": 3, "stands_perturbed": None}  # no robustness option
    assert all(0 <= s[c]["collide"] <= 3 and 0 <= s[c]["too_fast"] <= 3 for c in ("method", "ridge"))
    assert s["least_squares"]["mean_concordance"] >= s["least_squares"]["worst_concordance"]
    assert res["matrix"]["meta"]["train"] == list(SMALL)

    # interrupted inside the second fold, resumed: the same report and matrix, bit for bit
    with Store(tmp_path / "b.db") as store:
        job, part = _run(store, spec, stop_after=6)
        assert part.status == "interrupted" and store.job(job)["generation"] == 5
        store.conn.execute("UPDATE jobs SET status = 'running' WHERE id = ?", (job,))
        store.conn.commit()
        again = run_cv_job(store, job, "w")
        assert again.status == "done", again.error
    assert again.result is not None
    assert again.result["fold_reports"] == res["fold_reports"]
    assert again.result["matrix"]["weights"] == res["matrix"]["weights"]


def test_job_file_with_kind_cv(tmp_path: Path) -> None:
    text = ('kind = "cv"\nfolds = 2\nfinal = false\nmethod = "similarity"\ngenerations = 3\n'
            f'train = {json.dumps(list(SMALL))}\ntest = []\n'
            f'teacher_joints = {json.dumps(list(corpus.joints("hoap2")))}\n'
            f'student_joints = {json.dumps(list(corpus.joints("khr2hv")))}\n')
    jf = jobtoml.loads(text, source="cv.toml")
    assert jf.cv is not None and jf.cv.folds == 2 and not jf.cv.final and jf.cv.total_generations == 2 * 3
    with pytest.raises(jobtoml.JobFileError, match=r"cv.toml:2: folds: expected int"):
        jobtoml.loads(text.replace("folds = 2", 'folds = "2"'), source="cv.toml")
    with pytest.raises(jobtoml.JobFileError, match=r"cv.toml:1: kind: expected \"cv\""):
        jobtoml.loads(text.replace('kind = "cv"', 'kind = "grid"'), source="cv.toml")
    with pytest.raises(jobtoml.JobFileError, match="only a cross-validation job"):
        jobtoml.loads(text.replace('kind = "cv"\n', ""), source="cv.toml")


def test_submit_corpus_queues_one_cv_job(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = str(tmp_path / "q.db")
    assert main(["submit", "corpus", "--method", "similarity", "--generations", "20", "--folds", "3",
                 "--db", db, "--json"]) == 0
    (job,) = json.loads(capsys.readouterr().out)["ids"]
    assert main(["jobs", "--db", db, "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert row["id"] == job and row["experiment"] == "corpus" and row["generations"] == 4 * 20
    with Store(db) as store:
        spec = CvSpec.loads(store.job(job)["spec"])
    assert spec.folds == 3 and spec.final and spec.motions == corpus.names()


def test_cv_cli_json_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["cv", "--motions", *SMALL, "--method", "similarity", "--generations", "3", "--population",
                 "6",
                 "--loo", "--final", "--db", str(tmp_path / "c.db"), "--out", str(tmp_path / "out"),
                 "--json"])
    assert code == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["status"] == "done" and Path(rep["matrix_path"]).is_file()
    held = [m["motion"] for f in rep["result"]["fold_reports"] for m in f["motions"]]
    assert held == list(SMALL)
    assert set(rep["result"]["summary"]) == {"method", "naive_copy", "least_squares", "ridge", "original"}
    w = np.array(rep["result"]["matrix"]["weights"])
    assert w.shape == (16, 21)


def test_daemon_runs_a_cv_job_and_resumes_it_after_sigkill(tmp_path: Path) -> None:
    """A real daemon claims the queued cv job; killed (SIGKILL, whole group) inside the second fold, a new
    daemon resumes it and it ends with the report of the same job run in-process, bit for bit."""
    from tests.test_daemon import (  # noqa: F401
        Daemon,
        _no_daemon_outlives_its_test,
        gone,
        job_state,
        wait_for,
    )

    spec = small_spec(generations=40)
    with Store(tmp_path / "ref.db") as store:
        _, ref = _run(store, spec)
    db = tmp_path / "d.db"
    with Store(db) as store:
        job = store.create_job(spec.to_json(), population_every=7)
    d = Daemon(db)
    wait_for(lambda: job_state(db, job)[1] >= 45, 120, poll=0.01)  # fold 2 of 3 (40 generations a run)
    d.kill_group()
    wait_for(lambda: gone(d.worker_pids), 5, poll=0.02)
    assert job_state(db, job)[0] == "running"
    d = Daemon(db)
    wait_for(lambda: job_state(db, job)[0] in ("done", "failed"), 180, poll=0.05)
    os.kill(d.proc.pid, signal.SIGTERM)
    assert d.wait() == 0
    with Store(db, readonly=True) as store:
        row = store.job(job)
    assert row["status"] == "done", row["error"]
    got = json.loads(row["result"])
    assert ref.result is not None
    assert got["fold_reports"] == json.loads(json.dumps(ref.result["fold_reports"]))
    assert got["matrix"]["weights"] == ref.result["matrix"]["weights"]
