"""robots.discovery and robots.conform through ``imitate robots check/add``: Robotis OP3 from the Menagerie
package is added (deriving its home keyframe, head site, speed limit, actuator names and joint ranges), then
passes the check and stands at home for 10 s in the simulator; Unitree H1 (torque motors) and Berkeley
Humanoid (no arms) are refused with the reason."""

from __future__ import annotations

import json
import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import robots
from cli import main
from engine.sim import SimConfig, Simulator
from robots.discovery import robot_dirs, user_robots_dir
from tests.menagerie import menagerie_dir, needs_menagerie


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    monkeypatch.setenv("IMITATE_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.delenv("IMITATE_ROBOT_PATH", raising=False)
    robots.load.cache_clear()
    yield tmp_path / "data"
    robots.load.cache_clear()


def test_builtins_are_found_first_and_a_search_path_adds_folders(tmp_path: Path, data_dir: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    assert list(robot_dirs()) == ["hoap2", "khr2hv"]
    extra = tmp_path / "extra"
    shutil.copytree(robots.scene_path("khr2hv").parent, extra / "mykhr")
    shutil.copytree(robots.scene_path("hoap2").parent, extra / "hoap2")  # shadowed by the built-in
    (extra / "not_a_robot").mkdir()
    monkeypatch.setenv("IMITATE_ROBOT_PATH", str(extra))
    found = robot_dirs()
    assert list(found) == ["hoap2", "khr2hv", "mykhr"]
    assert found["hoap2"] == robots.scene_path("hoap2").parent
    assert robots.load("mykhr").joint_names == robots.load("khr2hv").joint_names


def test_unknown_robot_names_the_valid_ones(data_dir: Path) -> None:
    with pytest.raises(robots.UnknownRobotError, match="valid robots: hoap2, khr2hv"):
        robots.scene_path("op3")


def test_check_of_a_folder_without_scene_is_one_line(tmp_path: Path, data_dir: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", "check", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no scene.xml" in err and str(tmp_path) in err


def test_builtin_robots_pass_the_check(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    for name in robots.ROBOT_NAMES:
        assert main(["robots", "check", str(robots.scene_path(name).parent), "--json"]) == 0
        findings = json.loads(capsys.readouterr().out)
        assert {f["status"] for f in findings} == {"ok"}, findings


@needs_menagerie
def test_op3_added_passes_the_check_and_stands_at_home_for_10_s(data_dir: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    src = menagerie_dir() / "robotis_op3"
    assert main(["robots", "check", str(src), "--json"]) == 0
    before = {f["convention"]: f["status"] for f in json.loads(capsys.readouterr().out)}
    assert before["home keyframe"] == before["head site"] == before["actuator names"] == "derived"
    assert before["servo speed limit"] == "warning"
    assert main(["robots", "add", str(src), "--name", "op3"]) == 0
    capsys.readouterr()
    assert robot_dirs()["op3"] == user_robots_dir() / "op3"
    assert main(["robots", "check", str(user_robots_dir() / "op3"), "--json"]) == 0
    after = json.loads(capsys.readouterr().out)
    assert {f["status"] for f in after} == {"ok"}, after
    spec = robots.load("op3")
    assert spec.dof == 20 and spec.actuator_names == spec.joint_names
    assert np.all(spec.lower_rad < spec.upper_rad)
    with Simulator(spec, SimConfig()) as sim:
        frames = int(10.0 * 50)
        [res] = sim.run_batch(np.tile(spec.home_rad, (1, frames, 1)), 50.0)
    assert not res.fell and res.duration_s >= 10.0
    assert res.final_head_height_m > 0.95 * res.standing_head_height_m
    assert main(["robots", "add", str(src), "--name", "op3"]) == 2  # the name is taken
    assert "exists already" in capsys.readouterr().err


@needs_menagerie
def test_g1_home_key_copies_its_stand_keyframe(data_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = menagerie_dir() / "unitree_g1"
    assert main(["robots", "check", str(src), "--home-key", "nope", "--json"]) == 1
    home = {f["convention"]: f for f in json.loads(capsys.readouterr().out)}["home keyframe"]
    assert home["status"] == "refused" and "keyframes: stand" in home["message"]
    assert main(["robots", "add", str(src), "--name", "g1", "--home-key", "stand"]) == 0
    import mujoco

    model = mujoco.MjModel.from_xml_path(str(src / "scene.xml"))
    assert np.array_equal(robots.load("g1").home_qpos, model.key("stand").qpos)


@needs_menagerie
@pytest.mark.parametrize(("folder", "reason"), [("unitree_h1", "torque motors"),
                                                ("berkeley_humanoid", "2 hinged limb ends")])
def test_underivable_models_are_refused_with_the_reason(folder: str, reason: str, data_dir: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    src = menagerie_dir() / folder
    assert main(["robots", "check", str(src), "--json"]) == 1
    refused = [f for f in json.loads(capsys.readouterr().out) if f["status"] == "refused"]
    assert len(refused) == 1 and reason in refused[0]["message"]
    assert main(["robots", "add", str(src)]) == 2
    err = capsys.readouterr().err
    assert reason in err and len(err.strip().splitlines()) == 1
    assert not (user_robots_dir() / folder).exists()
