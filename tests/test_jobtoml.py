"""The job file format: parsing, located errors, motion files and their pairing, validation before
queueing."""

from __future__ import annotations

from pathlib import Path

import pytest

from engine import jobtoml
from engine.jobspec import JobSpecError
from motions import formats
from motions.io import MotionNotFoundError, job_motion
from tests.conftest import ARM_S, ARM_T, synthetic_source

GOOD = f"""\
label = "arms"
method = "separated"
train = ["motions/a.hoap2.json"]
test = ["motions/b.hoap2.json", "arm_test_reach"]
teacher_joints = {list(ARM_T)!r}
student_joints = {list(ARM_S)!r}
generations = 40
stability_generations = 5
seed = 7
keep_every = 3

[ga]
population = 20
mutation_rate = 0.2

[sim]
timestep_s = 0.005
""".replace("'", '"')


@pytest.fixture
def job_dir(tmp_path: Path) -> Path:
    (tmp_path / "motions").mkdir()
    for name in "ab":
        for robot in ("hoap2", "khr2hv"):
            formats.write_json(synthetic_source(name, robot), tmp_path / "motions" / f"{name}.{robot}.json")
    (tmp_path / "job.toml").write_text(GOOD)
    return tmp_path


def test_a_job_file_parses_with_motion_files_relative_to_it(job_dir: Path):
    jf = jobtoml.load(job_dir / "job.toml")
    s = jf.spec
    assert (s.experiment, s.label, s.method, s.seed, s.generations, s.stability_generations) == (
        "custom", "arms", "separated", 7, 40, 5)
    assert s.train == (str(job_dir / "motions" / "a.hoap2.json"),)
    assert s.test == (str(job_dir / "motions" / "b.hoap2.json"), "arm_test_reach")
    assert (s.ga.population, s.ga.mutation_rate, s.sim.timestep_s) == (20, 0.2, 0.005)
    assert jf.keep_every == 3
    jobtoml.check_motions(s)  # the files, the library motion and the joints all resolve
    again = jobtoml.loads(jobtoml.dumps(s, keep_every=3), "dumped.toml")
    assert again.spec == s and again.keep_every == 3


def _error(text: str) -> str:
    with pytest.raises(JobSpecError) as e:
        jobtoml.loads(text, "job.toml")
    return str(e.value)


@pytest.mark.parametrize(("change", "expected"), [
    (("generations = 40", "generations = 40 x"), "job.toml:7:18: malformed TOML: Expected newline"),
    (("generations = 40", "generations = \"forty\""),
     "job.toml:7: generations: expected an integer, got 'forty'"),
    (("generations = 40", "generations = 0"), "job.toml:7: generations must be in [1, 100000], got 0"),
    (("seed = 7", "seed = 7\nspeed = 3"), "job.toml:10: speed: unknown key; valid keys: experiment, frames"),
    (("population = 20", "population = 1"), "job.toml:13: [ga] population must be >= 2, got 1"),
    (("mutation_rate = 0.2", "mutaton_rate = 0.2"),
     "job.toml:14: [ga] mutaton_rate: unknown key; valid keys of [ga]"),
    (("timestep_s = 0.005", "timestep_s = 0.5"),
     "job.toml:17: sim.timestep_s must be in [0.0001, 0.01] s, got 0.5"),
    (("method = \"separated\"", "method = \"best\""),
     "job.toml:2: method must be one of similarity, mixed, separated, pareto, got 'best'"),
    (("keep_every = 3", "keep_every = -1"), "job.toml:10: keep_every: expected an integer >= 0, got -1"),
    (("train = [\"motions/a.hoap2.json\"]\n", ""), "job.toml: missing key(s) train"),
])
def test_errors_name_the_file_the_line_and_the_key(change: tuple[str, str], expected: str):
    assert change[0] in GOOD
    msg = _error(GOOD.replace(*change))
    assert expected in msg, msg


def test_method_value_is_checked_by_type_before_range():
    msg = _error(GOOD.replace('method = "separated"', 'method = 3'))
    assert msg.startswith("job.toml:2: method: expected a string, got 3"), msg


def test_an_unreadable_file_says_so(tmp_path: Path):
    with pytest.raises(JobSpecError, match=r"cannot read job file .*nope.toml"):
        jobtoml.load(tmp_path / "nope.toml")


def test_motion_files_pair_teacher_and_student_by_name(job_dir: Path):
    a = str(job_dir / "motions" / "a.hoap2.json")
    assert job_motion(a, "hoap2").robot == "hoap2"
    student = job_motion(a, "khr2hv")
    assert student.robot == "khr2hv" and student.joint_names == ARM_S
    # the entry may name the student file too
    assert job_motion(str(job_dir / "motions" / "a.khr2hv.json"), "hoap2").robot == "hoap2"
    (job_dir / "motions" / "b.khr2hv.json").unlink()
    with pytest.raises(MotionNotFoundError, match=r"no khr2hv motion for .*b.hoap2.json: expected the file "
                                                          r".*b.khr2hv.json"):
        job_motion(str(job_dir / "motions" / "b.hoap2.json"), "khr2hv")
    formats.write_json(synthetic_source("a", "hoap2"), job_dir / "lonely.json")
    with pytest.raises(MotionNotFoundError, match=r"has no '\.hoap2\.' part"):
        job_motion(str(job_dir / "lonely.json"), "khr2hv")


def test_a_test_motion_needs_no_ideal_but_a_training_motion_does(job_dir: Path):
    (job_dir / "motions" / "b.khr2hv.json").unlink()
    jf = jobtoml.load(job_dir / "job.toml")
    jobtoml.check_motions(jf.spec)  # b is only a test motion: converted and simulated, not scored
    with pytest.raises(ValueError, match="no ideal khr2hv imitation"):
        jobtoml.check_motions(jf.spec.with_(train=jf.spec.test[:1]))


def test_check_motions_rejects_unknown_motions_and_joints(job_dir: Path):
    spec = jobtoml.load(job_dir / "job.toml").spec
    with pytest.raises(Exception, match="no_such_motion"):
        jobtoml.check_motions(spec.with_(test=("no_such_motion",)))
    with pytest.raises(JobSpecError,
                       match=r"khr2hv has no joint 'Left_Elbow'; valid joints: .*Left_Shoulder"):
        jobtoml.check_motions(spec.with_(student_joints=("Left_Elbow", *ARM_S[1:])))
    with pytest.raises(FileNotFoundError, match=r"gone\.hoap2\.json"):
        jobtoml.check_motions(spec.with_(test=(str(job_dir / "gone.hoap2.json"),)))
