"""Renders and trajectories of a cross-validation job show the held-out conversion: each corpus motion
converted by the matrix of the fold that never saw it (``engine.results.motion_matrix``), ``--final`` the fit
on all motions; a job still running has only the folds it reached."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from db import Store
from engine.cv import CvSpec, run_cv_job
from engine.results import NoMatrixError, motion_matrix, trajectory
from tests.test_cv import SMALL, small_spec

IMITATE = str(Path(sys.executable).parent / "imitate")
GENERATIONS = 3


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    env = {k: v for k, v in os.environ.items() if k not in ("IMITATE_HOST", "IMITATE_DB")}
    return subprocess.run([IMITATE, *args], capture_output=True, text=True, env=env, timeout=600)


@pytest.fixture(scope="module")
def cv_db(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, int]:
    """A done leave-one-out cv job on three corpus motions with its fit on all motions."""
    db = tmp_path_factory.mktemp("cv") / "cv.db"
    with Store(db) as store:
        job = store.create_job(small_spec(generations=GENERATIONS).to_json(), status="running", worker="w")
        out = run_cv_job(store, job, "w")
    assert out.status == "done", out.error
    return db, job


def _weights(store: Store, job: int, generation: int) -> np.ndarray:
    row = store.best(job, generation)
    assert row is not None
    return np.asarray(json.loads(row["matrix"])["weights"])


def test_each_motion_is_converted_by_the_fold_that_held_it_out(cv_db: tuple[Path, int]) -> None:
    db, job = cv_db
    with Store(db, readonly=True) as store:
        result = json.loads(store.job(job)["result"])
        final = np.asarray(result["matrix"]["weights"])
        for k, motion in enumerate(SMALL):  # leave one out in corpus order: fold k + 1 holds motion k out
            chosen = motion_matrix(store, job, motion)
            assert (chosen.fold, chosen.folds) == (k + 1, 3) and chosen.source == f"fold {k + 1}/3 (held out)"
            report = result["fold_reports"][k]
            assert report["held_out"] == [motion] and motion not in report["train"]
            last = k * GENERATIONS + GENERATIONS - 1
            assert chosen.generation == last
            np.testing.assert_array_equal(chosen.matrix.weights, _weights(store, job, last))
            assert not np.array_equal(chosen.matrix.weights, final), "fold matrix equals the final fit"
            every = motion_matrix(store, job, motion, final=True)
            assert every.source == "all motions" and every.fold is None
            np.testing.assert_array_equal(every.matrix.weights, final)
        outside = motion_matrix(store, job, "kick")  # in no fold: the fit on all motions, said so
        assert outside.source == "all motions (kick is not in the corpus)"
        np.testing.assert_array_equal(outside.matrix.weights, final)


def test_trajectory_converts_with_the_held_out_matrix(cv_db: tuple[Path, int]) -> None:
    db, job = cv_db
    with Store(db, readonly=True) as store:
        held = trajectory(store, job, "happy")
        every = trajectory(store, job, "happy", final=True)
        fold = motion_matrix(store, job, "happy").matrix
    assert held["matrix"]["source"] == "fold 3/3 (held out)" and every["matrix"]["source"] == "all motions"
    teacher = np.asarray(held["teacher"]["angles_rad"])
    assert held["converted"]["angles_rad"] != every["converted"]["angles_rad"]
    assert teacher.shape[1] == len(fold.teacher_joints)
    r = _cli("trajectory", str(job), "--motion", "happy", "--db", str(db), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["converted"] == held["converted"]
    text = _cli("trajectory", str(job), "--motion", "happy", "--db", str(db))
    assert text.returncode == 0 and "fold 3/3 (held out)" in text.stdout, text.stdout


def test_render_labels_the_fold_and_final_the_all_motions_fit(cv_db: tuple[Path, int],
                                                              tmp_path: Path) -> None:
    db, job = cv_db
    common = ("--motion", "turn_right", "--db", str(db), "--no-animation", "--sheet-frames", "2", "--size",
              "96x72", "--json")
    r = _cli("render", str(job), *common, "-o", str(tmp_path / "held"))
    assert r.returncode == 0, r.stderr
    conv = json.loads(r.stdout)["tracks"][-1]
    assert conv["role"] == "converted" and conv["matrix"]["fold"] == 2 and conv["matrix"]["folds"] == 3
    assert conv["label"] == f"job {job} fold 2/3 (held out): converted KHR-2HV", conv["label"]
    r = _cli("render", str(job), *common, "--final", "-o", str(tmp_path / "final"))
    assert r.returncode == 0, r.stderr
    conv = json.loads(r.stdout)["tracks"][-1]
    assert conv["matrix"]["source"] == "all motions" and conv["label"].startswith(f"job {job} all motions")


def test_a_running_job_has_the_folds_it_reached(tmp_path: Path) -> None:
    spec = small_spec(generations=GENERATIONS)
    with Store(tmp_path / "part.db") as store:
        job = store.create_job(spec.to_json(), status="running", worker="w")
        seen = {"n": 0}

        def on_gen(*_: object) -> None:
            seen["n"] += 1

        out = run_cv_job(store, job, "w", should_stop=lambda: seen["n"] >= GENERATIONS + 2,
                         on_generation=on_gen)
        assert out.status == "interrupted" and store.job(job)["generation"] == GENERATIONS + 1
        done = motion_matrix(store, job, SMALL[0])
        assert done.source == "fold 1/3 (held out)"
        running = motion_matrix(store, job, SMALL[1])
        assert running.source == "fold 2/3 (held out), best of its generation 1 so far"
        assert running.generation == GENERATIONS + 1
        with pytest.raises(NoMatrixError, match=r"held out by fold 3/3, which has not started"):
            motion_matrix(store, job, SMALL[2])
        with pytest.raises(NoMatrixError, match=r"fit on all motions is not done yet"):
            motion_matrix(store, job, SMALL[0], final=True)


def test_final_of_a_job_without_a_final_fit_is_refused(tmp_path: Path) -> None:
    spec: CvSpec = small_spec(final=False, generations=2)
    with Store(tmp_path / "nofinal.db") as store:
        job = store.create_job(spec.to_json(), status="running", worker="w")
        assert run_cv_job(store, job, "w").status == "done"
        with pytest.raises(NoMatrixError, match=r"no fit on all motions \(final = false\)"):
            motion_matrix(store, job, SMALL[0], final=True)
        assert motion_matrix(store, job, SMALL[0]).fold == 1


def test_the_cv_table_names_the_ideals_source_and_warns_when_none_stands(cv_db: tuple[Path, int]) -> None:
    from cli.cv_cmd import ideal_source, summary_lines
    from db.views import originals_warning

    db, job = cv_db
    with Store(db, readonly=True) as store:
        result = json.loads(store.job(job)["result"])
    report = {"job_id": job, "result": result, "matrix_path": None, "wall_s": 1.0}
    assert ideal_source(result) == "Kondo's own motions on the khr2hv"
    assert ideal_source({**result, "student": "op3"}) == "Kondo's KHR-2HV motions retargeted onto the op3"
    assert originals_warning(result) is None and not summary_lines(report)[0].startswith("warning")
    fallen = json.loads(json.dumps(result))
    fallen["summary"]["original"]["stands"] = 0
    warning = originals_warning(fallen)
    assert warning is not None and "none of the 3 ideals stands on khr2hv" in warning
    assert summary_lines({**report, "result": fallen})[0] == warning
    assert originals_warning({"kind": "cv"}) is None and originals_warning(None) is None
