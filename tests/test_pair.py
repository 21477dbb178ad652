"""Any teacher/student pair (issue 14): the job-making commands take ``--teacher``/``--student``, the corpus
and the presets pick the pair's joints, library motions for a robot the library has no files for are
retargeted and cached (motions.retarget_cache), and a corpus job KHR-2HV -> HOAP-2, and KHR-2HV -> Robotis
OP3 (an added robot, from the Menagerie package), runs end to end."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import robots
from cli import main
from db import Store
from engine import experiments, jobtoml
from engine.jobspec import JobSpecError
from motions import corpus, library, retarget_cache
from tests.menagerie import menagerie_dir, needs_menagerie

SMALL = ("turn_left", "turn_right", "happy")
"""Three short corpus motions (1.5–2.4 s)."""



def _cli_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    capsys.readouterr()
    assert main(list(args)) == 0
    return json.loads(capsys.readouterr().out)


# ---------------------------------------------------------------------------------------------- retargeted
def test_retargeted_motion_is_the_library_build_and_is_cached_atomically(data_dir: Path) -> None:
    """``retarget_cache.retargeted`` (here for HOAP-2, which needs no added robot) is the retargeter's result
    for the source version (Kondo's KHR-2HV motion) to the bit, says where it came from, is cached on disk,
    read back without recomputing, and recomputed when the cached file is damaged."""
    from motions.retarget import retarget

    m = retarget_cache.retargeted("turn_left", "hoap2")
    direct, _ = retarget(library.get("turn_left", "khr2hv"), "hoap2")
    assert m.joint_names == direct.joint_names and np.array_equal(m.angles_rad, direct.angles_rad)
    assert m.provenance.startswith("retargeted from turn_left.khr2hv by imitate ")
    files = list(retarget_cache.cache_dir().iterdir())
    key = retarget_cache.cache_key('turn_left', 'hoap2')
    assert [f.name for f in files] == [f"turn_left.hoap2.{key[:24]}.json"]
    stamp = files[0].stat().st_mtime_ns
    retarget_cache._MEMORY.clear()
    again = retarget_cache.retargeted("turn_left", "hoap2")
    assert np.array_equal(again.angles_rad, m.angles_rad) and again.joint_names == m.joint_names
    assert files[0].stat().st_mtime_ns == stamp  # read, not written again
    text = files[0].read_text(encoding="utf-8")
    files[0].write_text(text[: len(text) // 2], encoding="utf-8")  # a damaged file is never used
    retarget_cache._MEMORY.clear()
    fixed = retarget_cache.retargeted("turn_left", "hoap2")
    assert np.array_equal(fixed.angles_rad, m.angles_rad)
    assert files[0].read_text(encoding="utf-8") == text
    # no temporary left
    assert sorted(f.name for f in retarget_cache.cache_dir().iterdir()) == [files[0].name]


def test_cache_key_depends_on_motion_and_robot(data_dir: Path) -> None:
    keys = {retarget_cache.cache_key(n, r) for n in ("turn_left", "kick") for r in ("hoap2", "khr2hv")}
    assert len(keys) == 4
    assert retarget_cache.source_robot("turn_left") == "khr2hv"
    assert retarget_cache.source_robot("kick") == "hoap2"


def test_unknown_robot_lists_the_robots_found(data_dir: Path) -> None:
    with pytest.raises(KeyError, match="any robot found: hoap2, khr2hv"):
        library.get("kick", "nao")
    with pytest.raises(JobSpecError, match="student: unknown robot 'nao'; valid robots: hoap2, khr2hv"):
        experiments.corpus_cv(student="nao")
    with pytest.raises(JobSpecError, match="teacher: unknown robot 'nao'"):
        experiments.jobs("stable", teacher="nao")


def test_job_file_robot_keys_are_checked_with_their_line(data_dir: Path) -> None:
    text = 'method = "similarity"\nteacher = "khr2hv"\nstudent = "nao"\ntrain = ["happy"]\ntest = []\n' \
           'teacher_joints = ["Left_Shoulder"]\nstudent_joints = ["larm_joint_1"]\n'
    with pytest.raises(jobtoml.JobFileError,
                       match=r"^job.toml:3: student: unknown robot 'nao'; valid robots: hoap2, khr2hv"):
        jobtoml.loads(text, source="job.toml")


def test_pair_options_refuse_unknown_robots_naming_the_valid_ones(data_dir: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    commands = (["cv"], ["run", "corpus"], ["submit", "corpus", "--dry-run"],
                ["retarget", "kick", "-o", "x.json"])
    for cmd in commands:
        with pytest.raises(SystemExit) as e:
            main([*cmd, "--student", "nao"])
        assert e.value.code == 2
        err = capsys.readouterr().err
        assert "invalid choice: 'nao'" in err and "'hoap2', 'khr2hv'" in err


# ---------------------------------------------------------------------------------------------- the pair
def test_corpus_preset_for_the_reversed_pair_takes_each_robots_moving_joints(data_dir: Path) -> None:
    paper = experiments.corpus_cv(folds=0, motions=SMALL)
    rev = experiments.corpus_cv(folds=0, motions=SMALL, teacher="khr2hv", student="hoap2")
    assert (rev.job.teacher, rev.job.student) == ("khr2hv", "hoap2")
    assert rev.job.teacher_joints == paper.job.student_joints == corpus.joints("khr2hv")
    assert rev.job.student_joints == paper.job.teacher_joints == corpus.joints("hoap2")
    stable = experiments.jobs("stable", method="similarity", teacher="khr2hv", student="hoap2")[0]
    e = library.entry("arm_raise_rotate")
    assert stable.teacher_joints == tuple(e["student_joints"])
    assert stable.student_joints == tuple(e["teacher_joints"])


def test_cv_khr2hv_to_hoap2_end_to_end(data_dir: Path, tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    """A tiny corpus cross-validation with Kondo's real motions as teacher and HOAP-2 as student, through the
    CLI: the job, its result, its matrix file and ``show`` say the pair, and the naive copy of the pair (from
    the derived roles) is a real conversion, not zeros."""
    db = tmp_path / "jobs.db"
    rep = _cli_json(capsys, "cv", "--teacher", "khr2hv", "--student", "hoap2", "--motions", *SMALL, "--loo",
                    "--method", "similarity", "--generations", "3", "--population", "6", "--final",
                    "--db", str(db), "--out", str(tmp_path / "out"), "--json")
    assert rep["status"] == "done"
    res = rep["result"]
    assert (res["teacher"], res["student"]) == ("khr2hv", "hoap2")
    assert [m["motion"] for f in res["fold_reports"] for m in f["motions"]] == list(SMALL)
    assert res["summary"]["naive_copy"]["mean_concordance"] > 0.0
    matrix = json.loads(Path(rep["matrix_path"]).read_text(encoding="utf-8"))
    assert matrix["teacher"]["robot"] == "khr2hv" and matrix["student"]["robot"] == "hoap2"
    assert matrix["teacher"]["joints"] == list(corpus.joints("khr2hv"))
    with Store(db, readonly=True) as store:
        spec = json.loads(store.job(rep["job_id"])["spec"])
    assert (spec["teacher"], spec["student"]) == ("khr2hv", "hoap2")
    capsys.readouterr()
    assert main(["show", str(rep["job_id"]), "--db", str(db)]) == 0
    assert "khr2hv -> hoap2: joints 16 teacher -> 21 student" in capsys.readouterr().out


def test_run_paper_preset_for_the_reversed_pair(data_dir: Path, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    rep = _cli_json(capsys, "run", "stable", "--method", "similarity", "--teacher", "khr2hv",
                    "--student", "hoap2", "--generations", "3", "--population", "6",
                    "--db", str(tmp_path / "j.db"), "--out", str(tmp_path / "out"), "--json")
    [row] = rep["runs"]
    assert row["status"] == "done" and (row["teacher"], row["student"]) == ("khr2hv", "hoap2")
    matrix = json.loads(Path(row["matrix_path"]).read_text(encoding="utf-8"))
    assert (matrix["teacher"]["robot"], matrix["student"]["robot"]) == ("khr2hv", "hoap2")


# ---------------------------------------------------------------------------------------------- OP3
@needs_menagerie
def test_cv_khr2hv_to_added_op3_simulates_on_op3(data_dir: Path, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """Robotis OP3 added from the Menagerie package is the student of a tiny separated corpus job: its ideals
    are Kondo's motions retargeted onto OP3 (cached under the data folder), its joints those that move
    there, the stability phase simulates OP3, and the result, matrix and ``show`` say the pair."""
    assert main(["robots", "add", str(menagerie_dir() / "robotis_op3")]) == 0
    db = tmp_path / "jobs.db"
    rep = _cli_json(capsys, "cv", "--teacher", "khr2hv", "--student", "robotis_op3", "--motions", *SMALL,
                    "--loo", "--method", "separated", "--generations", "2", "--stability-generations", "1",
                    "--population", "4", "--final", "--db", str(db), "--out", str(tmp_path / "out"), "--json")
    assert rep["status"] == "done", rep.get("error")
    res = rep["result"]
    assert (res["teacher"], res["student"]) == ("khr2hv", "robotis_op3")
    matrix = json.loads(Path(rep["matrix_path"]).read_text(encoding="utf-8"))
    assert (matrix["teacher"]["robot"], matrix["student"]["robot"]) == ("khr2hv", "robotis_op3")
    op3 = robots.load("robotis_op3")
    joints = corpus.joints("robotis_op3")
    assert joints and set(joints) <= set(op3.joint_names)
    ideal = library.get("turn_left", "robotis_op3")
    assert ideal.robot == "robotis_op3" and "retargeted from turn_left.khr2hv by imitate" in ideal.provenance
    # the preset's joints are those that move anywhere in the corpus: every corpus motion was retargeted once
    cached = sorted(retarget_cache.cache_dir().glob("*.robotis_op3.*.json"))
    assert len(cached) == len(corpus.names())
    stamps = [f.stat().st_mtime_ns for f in cached]
    retarget_cache._MEMORY.clear()
    assert np.array_equal(library.get("turn_left", "robotis_op3").angles_rad, ideal.angles_rad)
    assert corpus.joints("robotis_op3") == joints  # read back from the files, none computed again
    assert [f.stat().st_mtime_ns for f in cached] == stamps
    for m in (m for f in res["fold_reports"] for m in f["motions"]):
        assert m["episode_s"] > 0.0 and 0.0 <= m["method"]["time_to_fall_s"] <= m["episode_s"] + 1e-9
    assert res["summary"]["original"]["of"] == len(SMALL)
    with Store(db, readonly=True) as store:
        assert json.loads(store.job(rep["job_id"])["spec"])["student"] == "robotis_op3"
    capsys.readouterr()
    assert main(["show", str(rep["job_id"]), "--db", str(db)]) == 0
    assert f"khr2hv -> robotis_op3: joints 16 teacher -> {len(joints)} student" in capsys.readouterr().out
    # the presets' stability check on OP3: 1 s of lead-in at 5 ms is enough to stand still at home
    from engine.evolution import sim_config
    from engine.sim import Simulator

    preset = experiments.corpus_cv(teacher="khr2hv", student="robotis_op3", motions=SMALL, folds=0)
    cfg = sim_config(preset.job)
    heights = []
    for lead in (cfg.lead_in_s, 3 * cfg.lead_in_s):
        with Simulator("robotis_op3", dataclasses.replace(cfg, lead_in_s=lead)) as sim:
            heights.append(sim.standing_head_height_m)
    assert cfg.timestep_s == experiments.PRESET_TIMESTEP_S and abs(heights[0] - heights[1]) < 1e-3
    # imitate retarget onto the added robot: --kinematic is what the derived corpus ideals are; the default
    # balances and, OP3's legs being longer than KHR-2HV's, scales time by Froude (more frames)
    out = _cli_json(capsys, "retarget", "bow:khr2hv", "--student", "robotis_op3", "--kinematic",
                    "-o", str(tmp_path / "b.json"), "--json")
    assert out["robot"] == "robotis_op3" and library.get("bow", "robotis_op3").frames == out["frames"]
    out = _cli_json(capsys, "retarget", "bow:khr2hv", "--student", "robotis_op3",
                    "-o", str(tmp_path / "b.json"), "--json")
    assert out["balanced"] and out["time_scale"] > 1.05
    assert out["frames"] == round((library.get("bow", "robotis_op3").frames - 1) * out["time_scale"]) + 1
    # a job file naming the pair: validated (its motions retargeted, from the cache) and costed for the daemon
    job = tmp_path / "op3.toml"
    job.write_text(f'method = "separated"\nteacher = "khr2hv"\nstudent = "robotis_op3"\n'
                   f'train = ["turn_left", "happy"]\ntest = ["turn_right"]\n'
                   f'teacher_joints = {json.dumps(list(corpus.joints("khr2hv")))}\n'
                   f'student_joints = {json.dumps(list(joints))}\n'
                   f'generations = 2\nstability_generations = 1\n[ga]\npopulation = 4\n', encoding="utf-8")
    plan = _cli_json(capsys, "submit", str(job), "--dry-run", "--json", "--db", str(db))
    assert plan["jobs"][0]["method"] == "separated" and plan["jobs"][0]["episodes"] > 0


def test_submit_corpus_dry_run_costs_every_run_of_the_pair(data_dir: Path, tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    """``submit corpus --dry-run`` for a pair: the cross-validation's runs (2 folds and the final fit) each
    cost their stability phase (it used to fail on the cross-validation's spec)."""
    plan = _cli_json(capsys, "submit", "corpus", "--teacher", "khr2hv", "--student", "hoap2", "--folds", "2",
                     "--generations", "2", "--stability-generations", "1", "--population", "3", "--dry-run",
                     "--json", "--db", str(tmp_path / "j.db"))
    [job] = plan["jobs"]
    assert job["generations"] == 3 * 3 and job["population"] == 3
    assert job["episodes"] == 3 * 1 * (len(corpus.names()) // 2) * 2 + 3 * len(corpus.names())  # folds, final


def test_a_teacher_file_without_its_ideal_says_how_to_make_it(data_dir: Path, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    """A job's teacher file of one robot has no ideal for another: the error gives the ``imitate retarget``
    command, and once it has run the job finds the ideal beside the file."""
    from motions import formats
    from motions.io import MotionNotFoundError, job_motion

    teacher = tmp_path / "turn.khr2hv.json"
    formats.write_json(library.get("turn_left", "khr2hv"), teacher)
    with pytest.raises(MotionNotFoundError, match="imitate retarget") as e:
        job_motion(str(teacher), "hoap2")
    command = str(e.value).rpartition("makes one: imitate ")[2].rstrip(")").split()
    assert command[:2] == ["retarget", str(teacher)]
    capsys.readouterr()
    assert main(command) == 0
    assert job_motion(str(teacher), "hoap2").robot == "hoap2"
