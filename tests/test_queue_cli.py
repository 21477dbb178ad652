"""The queue CLI: submit (experiments and job files, all-or-nothing validation), jobs/show/logs JSON shapes
built by db.views, pause/resume/cancel, job export."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from cli import main
from db import Store, views
from engine.evolution import Evolution
from engine.jobspec import JobSpec
from engine.worker import run_job
from motions import formats
from motions.io import job_motion
from motions.rcb import read_rcb
from tests.conftest import ARM_S, ARM_T, synthetic_source

JOB_KEYS = {"id", "experiment", "method", "label", "status", "generation", "generations", "best_concordance",
            "test_concordance", "time_to_fall_s", "eta_s", "created_at", "started_at", "finished_at",
            "worker", "error"}
SHOW_KEYS = {"id", "status", "experiment", "method", "label", "generation", "generations", "eta_s", "spec",
             "best",
             "result", "error"}
GENERATION_COLUMNS = {"job_id", "generation", "phase", "training", "best_fitness", "mean_fitness",
                      "std_fitness",
                      "min_fitness", "train_concordance", "test_concordance", "best_sse", "stability",
                      "time_to_fall_s",
                      "wall_s", "committed_at", "front"}


def toml_job(motions: Path, **over: Any) -> str:
    d = {"label": "mine", "method": "similarity", "train": [str(motions / "a.hoap2.json")],
         "test": [str(motions / "b.hoap2.json")], "teacher_joints": list(ARM_T),
         "student_joints": list(ARM_S),
         "generations": 25, "seed": 3, **over}
    lines = [f"{k} = {json.dumps(v)}" for k, v in d.items()]
    return "\n".join(lines) + "\n\n[ga]\npopulation = 12\n"


@pytest.fixture
def env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Path]:
    motions = tmp_path / "motions"
    motions.mkdir()
    for name in "ab":
        for robot in ("hoap2", "khr2hv"):
            formats.write_json(synthetic_source(name, robot), motions / f"{name}.{robot}.json")
    db = tmp_path / "q.db"
    monkeypatch.setenv("IMITATE_DB", str(db))
    monkeypatch.delenv("IMITATE_HOST", raising=False)
    job = tmp_path / "job.toml"
    job.write_text(toml_job(motions))
    return {"db": db, "motions": motions, "job": job, "dir": tmp_path}


def cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    code = main(list(args))
    out, err = capsys.readouterr()
    return code, out, err


def cli_json(capsys: pytest.CaptureFixture[str], *args: str) -> Any:
    code, out, err = cli(capsys, *args, "--json")
    assert code == 0, err
    return json.loads(out)


def run_queued(db: Path, job: int) -> None:
    """Run a queued job to its end in this process (what a daemon worker does)."""
    with Store(db) as s:
        row = s.claim_job("test-worker")
        assert row is not None and row["id"] == job
        spec = JobSpec.loads(row["spec"])
        assert run_job(s, job, "test-worker", evolution=Evolution(spec, source=job_motion)).status == "done"


def n_jobs(db: Path) -> int:
    if not db.exists():
        return 0
    with Store(db, readonly=True) as s:
        return len(s.jobs())


def test_submit_a_job_file_then_jobs_show_logs_and_export(env: dict[str, Path],
                                                          capsys: pytest.CaptureFixture[str]):
    out = cli_json(capsys, "submit", str(env["job"]), "--keep-every", "4")
    assert list(out) == ["ids"] and len(out["ids"]) == 1
    job = out["ids"][0]
    (row,) = cli_json(capsys, "jobs")
    assert set(row) >= JOB_KEYS
    assert (row["id"], row["status"], row["label"], row["generation"], row["generations"], row["eta_s"]) == (
        job, "queued", "mine", -1, 25, None)
    run_queued(env["db"], job)

    (row,) = cli_json(capsys, "jobs")
    shown = cli_json(capsys, "show", str(job))
    assert set(shown) >= SHOW_KEYS and "history" not in shown
    with Store(env["db"], readonly=True) as s:
        best = s.best(job)
        assert best is not None
        assert s.job(job)["population_every"] == 4
        assert s.population_generations(job) == [0, 4, 8, 12, 16, 20, 24]
    assert (row["status"], row["generation"], row["eta_s"]) == ("done", 24, 0.0)
    assert row["best_concordance"] == best["train_concordance"] == shown["best"]["concordance"]
    assert row["test_concordance"] == best["test_concordance"]
    assert shown["best"]["matrix"]["format"] == "imitate-conversion-matrix"
    assert shown["result"]["matrix"]["weights"] and shown["spec"]["generations"] == 25
    assert shown["result"]["train_concordance"] == pytest.approx(best["train_concordance"])
    hist = cli_json(capsys, "show", str(job), "--history")["history"]
    assert [h["generation"] for h in hist] == list(range(25)) and set(hist[0]) == GENERATION_COLUMNS

    logs = cli_json(capsys, "logs", str(job))
    assert all(set(e) == {"id", "at", "level", "message"} for e in logs)
    assert logs[0]["message"] == "job created (queued)" and logs[-1]["message"] == "done"
    code, text, _ = cli(capsys, "logs", str(job), "--follow")  # the job has ended: prints all and returns
    assert code == 0 and text.count("\n") == len(logs) and "done" in text.splitlines()[-1]

    code, text, _ = cli(capsys, "jobs")
    assert code == 0 and "mine" in text and "25/25" in text
    code, text, _ = cli(capsys, "show", str(job))
    assert code == 0 and f"job {job}: custom/mine — done" in text

    rcb = env["dir"] / "out" / "b.RCB"
    rep = cli_json(capsys, "export", str(job), "--motion", str(env["motions"] / "b.hoap2.json"), "-o",
                   str(rcb))
    assert {"path", "poses", "rms_deg", "duration_error"} <= set(rep) and rep["path"] == str(rcb)
    assert 1 <= rep["poses"] <= 30 and rep["rms_deg"] < 2.0 and abs(rep["duration_error"]) < 0.05
    assert len(read_rcb(rcb).items) == rep["poses"]
    js = env["dir"] / "out" / "b.json"
    rep = cli_json(capsys, "export", str(job), "--motion", str(env["motions"] / "b.hoap2.json"), "-o",
                   str(js))
    student = formats.read_json(js)
    assert student.robot == "khr2hv" and rep["poses"] == student.frames == 80
    code, _, err = cli(capsys, "export", str(job), "-o", str(js))
    assert code == 2 and "needs --motion" in err and "b.hoap2.json" in err


def test_a_job_whose_student_is_not_the_khr2hv_exports_json_csv_npz_and_refuses_rcb(
        env: dict[str, Path], capsys: pytest.CaptureFixture[str]):
    """Teacher KHR-2HV, student HOAP-2: the export is the converted student motion, HOAP-2's joints named."""
    m = env["motions"]
    env["job"].write_text(toml_job(m, teacher="khr2hv", student="hoap2", train=[str(m / "a.khr2hv.json")],
                                   test=[str(m / "b.khr2hv.json")], teacher_joints=list(ARM_S),
                                   student_joints=list(ARM_T), generations=5))
    (job,) = cli_json(capsys, "submit", str(env["job"]))["ids"]
    code, _, err = cli(capsys, "export", str(job), "--motion", str(m / "b.khr2hv.json"), "-o",
                       str(env["dir"] / "none.json"))
    assert code == 2 and "no committed generation" in err  # the format is known, the matrix not yet
    run_queued(env["db"], job)
    out = env["dir"] / "out"
    rep = cli_json(capsys, "export", str(job), "--motion", str(m / "b.khr2hv.json"), "-o", str(out / "b"))
    student = formats.read_json(out / "b")  # no suffix: JSON, the default for a student other than KHR-2HV
    assert rep["path"] == str(out / "b") and rep["poses"] == student.frames == 80
    assert student.robot == "hoap2" and set(ARM_T) <= set(student.joint_names)  # the whole body, named
    for suffix, read in ((".csv", formats.read_csv), (".npz", formats.read_npz)):
        cli_json(capsys, "export", str(job), "--motion", str(m / "b.khr2hv.json"), "-o",
                 str(out / f"b{suffix}"))
        back = read(out / f"b{suffix}")
        assert back.robot == "hoap2" and back.joint_names == student.joint_names
        assert back.angles_rad.tobytes() == student.angles_rad.tobytes()
    code, text, err = cli(capsys, "export", str(job), "--motion", str(m / "b.khr2hv.json"), "-o",
                          str(out / "b.RCB"))
    assert code == 2 and text == "" and len(err.strip().splitlines()) == 1
    assert "KHR-2HV only" in err and "a hoap2 motion exports as CSV, JSON or NPZ" in err
    assert not (out / "b.RCB").exists()
    traj = cli_json(capsys, "trajectory", str(job), "--motion", str(m / "b.khr2hv.json"))
    assert (traj["teacher_robot"], traj["student_robot"]) == ("khr2hv", "hoap2")
    assert traj["student_joints"] == list(ARM_T) and traj["teacher"]["joints"] == list(ARM_S)


def test_submit_an_experiment_queues_one_job_per_run(env: dict[str, Path],
                                                     capsys: pytest.CaptureFixture[str]):
    ids = cli_json(capsys, "submit", "stable", "--generations", "5", "--population", "10", "--seed",
                   "2")["ids"]
    assert len(ids) == 3
    rows = cli_json(capsys, "jobs")
    assert [r["method"] for r in rows] == ["similarity", "mixed", "separated"]
    assert cli_json(capsys, "submit", "stable", "--method", "mixed", "--generations", "5")["ids"] == [4]
    specs = [cli_json(capsys, "show", str(i))["spec"] for i in (1, 4)]
    assert (specs[0]["seed"], specs[0]["ga"]["population"], specs[0]["generations"]) == (2, 10, 5)
    assert specs[1]["method"] == "mixed"
    code, text, err = cli(capsys, "submit", "double", "--generations", "6")
    assert code == 0 and text.count("queued job") == 3 and "no daemon is running" in err


@pytest.mark.parametrize(("args", "expected"), [
    (["submit", "stabel"], "unknown experiment 'stabel'; valid experiments: stable, unstable, double"),
    (["submit", "stable", "--generations", "0"], "generations must be in [1, 100000], got 0"),
    (["submit", "stable", "--population", "1"], "population must be >= 2"),
    (["submit", "unstable", "--method", "mixed"], "experiment 'unstable' has no mixed run"),
    (["submit", "missing.toml"], "cannot read job file missing.toml"),
])
def test_bad_submissions_exit_2_and_queue_nothing(env: dict[str, Path], capsys: pytest.CaptureFixture[str],
                                                  args: list[str], expected: str):
    code, out, err = cli(capsys, *args)
    assert code == 2 and expected in err, err
    assert out == "" and n_jobs(env["db"]) == 0


@pytest.mark.parametrize(("over", "expected"), [
    ({"test": ["no_such_motion"]}, "no_such_motion"),
    ({"student_joints": ["Left_Elbow", *ARM_S[1:]]}, "khr2hv has no joint 'Left_Elbow'; valid joints:"),
    ({"generations": 0}, "job.toml:7: generations must be in [1, 100000], got 0"),
    ({"seed": "one"}, "job.toml:8: seed: expected an integer, got 'one'"),
    ({"train": ["motions/nowhere.hoap2.json"]}, "nowhere.hoap2.json: no such motion file"),
])
def test_bad_job_files_exit_2_and_queue_nothing(env: dict[str, Path], capsys: pytest.CaptureFixture[str],
                                                over: dict[str, Any], expected: str):
    env["job"].write_text(toml_job(env["motions"], **over).replace(str(env["dir"]) + "/", ""))
    code, _, err = cli(capsys, "submit", str(env["job"]))
    assert code == 2 and expected in err, err
    assert n_jobs(env["db"]) == 0


def test_malformed_toml_names_file_line_and_column(env: dict[str, Path], capsys: pytest.CaptureFixture[str]):
    env["job"].write_text(env["job"].read_text().replace("generations = 25", "generations = = 25"))
    code, _, err = cli(capsys, "submit", str(env["job"]))
    assert code == 2 and f"{env['job']}:7:15: malformed TOML" in err, err
    assert n_jobs(env["db"]) == 0


def test_pause_resume_cancel(env: dict[str, Path], capsys: pytest.CaptureFixture[str]):
    a, b = (cli_json(capsys, "submit", str(env["job"]))["ids"][0] for _ in range(2))
    assert cli_json(capsys, "pause", str(a), str(b)) == [{"id": a, "status": "paused"},
                                                         {"id": b, "status": "paused"}]
    assert cli_json(capsys, "resume", str(a)) == [{"id": a, "status": "queued"}]
    code, out, _ = cli(capsys, "cancel", str(b))
    assert code == 0 and out.strip() == f"job {b}: cancelled"
    code, _, err = cli(capsys, "resume", str(b))
    assert code == 2 and f"job {b} is cancelled; only paused jobs can be resumed" in err
    code, _, err = cli(capsys, "show", "99")
    assert code == 2 and "no job 99" in err
    with Store(env["db"]) as s:  # a running job is asked, and its worker acts between generations
        assert s.claim_job("w")["id"] == a  # type: ignore[index]
    assert cli_json(capsys, "pause", str(a)) == [{"id": a, "status": "pausing"}]
    (row,) = cli_json(capsys, "jobs", "--status", "running")
    assert (row["id"], row["requested"]) == (a, "pause")


def test_eta_is_remaining_generations_times_the_mean_recent_wall_time():
    assert views.eta_s("running", 9, 20, [1.0, 2.0, 3.0]) == pytest.approx(10 * 2.0)
    assert views.eta_s("queued", -1, 20, []) is None
    assert views.eta_s("done", 19, 20, [1.0]) == 0.0
    assert views.eta_s("failed", 3, 20, [1.0]) is None
    assert views.eta_s("running", 5, 20, [float("nan"), 4.0]) == pytest.approx(14 * 4.0)


@pytest.mark.parametrize(("extra_ga", "args", "expected"), [
    ("mutation_scale = nan", [], "ga.mutation_scale must be a finite number, got nan"),
    ("blx_alpha = inf", [], "ga.blx_alpha must be a finite number, got inf"),
    ("sbx_eta = -inf", [], "sbx_eta"),
    ("", ["--population", "1000000000"], "ga.population must be <= 1000000, got 1000000000"),
    ("", ["--population", "900000", "--method", "mixed"], "needs about"),
])
def test_submit_refuses_non_finite_ga_parameters_and_populations_that_cannot_fit(
        env: dict[str, Path], capsys: pytest.CaptureFixture[str], extra_ga: str, args: list[str],
        expected: str):
    env["job"].write_text(env["job"].read_text() + extra_ga + "\n")
    code, out, err = cli(capsys, "submit", str(env["job"]), *args)
    assert code == 2 and expected in err and len(err.strip().splitlines()) == 1, err
    assert out == "" and n_jobs(env["db"]) == 0


def test_submit_refuses_a_joint_listed_twice(env: dict[str, Path], capsys: pytest.CaptureFixture[str]):
    env["job"].write_text(toml_job(env["motions"], student_joints=[ARM_S[0], *ARM_S[:3]]))
    code, _, err = cli(capsys, "submit", str(env["job"]))
    assert code == 2 and f"student_joints lists '{ARM_S[0]}' more than once" in err, err
    assert n_jobs(env["db"]) == 0


def test_the_population_limit_follows_memory():
    from engine.jobspec import (
        POPULATION_MAX,
        JobSpecError,
        bytes_per_individual,
        check_fits,
        population_limit,
    )

    spec = JobSpec(experiment="custom", method="mixed", train=("a",), test=(), teacher_joints=ARM_T,
                   student_joints=ARM_S)
    per = bytes_per_individual(spec)
    assert per > bytes_per_individual(spec.with_(method="similarity"))  # simulating costs memory
    assert population_limit(spec, memory_bytes=2 * per * 1000) == 1000
    assert population_limit(spec, memory_bytes=2**60) == POPULATION_MAX
    check_fits(spec.with_(ga=spec.ga.__class__(population=1000)), memory_bytes=2 * per * 1000)
    with pytest.raises(JobSpecError, match="at most 1000 for this job"):
        check_fits(spec.with_(ga=spec.ga.__class__(population=1001)), memory_bytes=2 * per * 1000)


def test_cancel_acts_on_each_job_and_reports_each(env: dict[str, Path], capsys: pytest.CaptureFixture[str]):
    a, b, c = (cli_json(capsys, "submit", str(env["job"]))["ids"][0] for _ in range(3))
    run_queued(env["db"], a)
    code, out, err = cli(capsys, "cancel", str(a), str(b), str(c), "99")
    assert code == 2
    assert out.splitlines() == [f"job {b}: cancelled", f"job {c}: cancelled"]
    assert f"job {a} is already done" in err and "no job 99" in err
    code, out, _ = cli(capsys, "cancel", str(a), str(b), "--json")
    assert code == 2 and json.loads(out) == [{"id": a, "error": f"job {a} is already done"},
                                             {"id": b, "error": f"job {b} is already cancelled"}]


def test_logs_follow_prints_the_progress_of_a_running_job(env: dict[str, Path],
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    """While the job runs, ``logs --follow`` prints the newest committed generation each poll, before the
    events of that poll; the last line is still the job's ``done``."""
    import threading
    import time

    (job,) = cli_json(capsys, "submit", str(env["job"]))["ids"]

    def work() -> None:
        with Store(env["db"]) as s:
            s.claim_job("test-worker")
            spec = JobSpec.loads(s.job(job)["spec"])
            run_job(s, job, "test-worker", evolution=Evolution(spec, source=job_motion),
                    on_generation=lambda _rec, _evo: time.sleep(0.08))

    t = threading.Thread(target=work)
    t.start()
    try:
        code, text, _ = cli(capsys, "logs", str(job), "--follow")
    finally:
        t.join()
    lines = text.splitlines()
    progress = [ln for ln in lines if " progress generation " in ln]
    assert code == 0 and len(progress) >= 2, text
    assert progress[-1].split(" progress generation ")[1].startswith("25/25 (similarity): train "), text
    assert lines[-1].endswith("done") and lines.index(progress[-1]) < len(lines) - 1
    numbers = [int(ln.split(" progress generation ")[1].split("/")[0]) for ln in progress]
    assert numbers == sorted(set(numbers))  # each generation named once, in order
