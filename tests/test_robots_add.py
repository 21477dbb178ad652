"""robots.discovery and robots.conform through ``imitate robots check/add``: Robotis OP3 from the Menagerie
package is added (deriving its home keyframe, head site, speed limit, actuator names and joint ranges), then
passes the check and stands at home for 10 s in the simulator; Unitree H1 (torque motors) and Berkeley
Humanoid (no arms) are refused with the reason."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

import robots
from cli import main
from engine.sim import SimConfig, Simulator
from robots.discovery import robot_dirs, user_robots_dir
from tests.menagerie import menagerie_dir, needs_menagerie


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
    # G1 has no head limb (its head is a mesh of torso_link): the site goes on the body that reaches highest,
    # at its highest vertex (Unitree gives G1's height as 1.32 m), not on a shoulder that turns with the arm
    g1 = robots.load("g1")
    conformed = g1.model()
    data = mujoco.MjData(conformed)
    data.qpos[:] = g1.home_qpos
    mujoco.mj_kinematics(conformed, data)
    site = conformed.site("head")
    assert conformed.body(int(site.bodyid[0])).name == "torso_link"
    assert float(data.site_xpos[site.id][2]) == pytest.approx(_highest_vertex_z(conformed, data), abs=1e-6)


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


def _highest_vertex_z(model: mujoco.MjModel, data: mujoco.MjData, body: int | None = None) -> float:
    """Highest world z (m) of the mesh vertices of ``body``'s geoms (every body's when None)."""
    top = -np.inf
    for g in range(model.ngeom):
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH:
            continue
        if body is not None and model.geom_bodyid[g] != body:
            continue
        mesh = int(model.geom_dataid[g])
        adr, n = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        verts = model.mesh_vert[adr: adr + n] @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        top = max(top, float(verts[:, 2].max()))
    return top


@needs_menagerie
def test_op3_head_site_is_on_top_of_its_head_not_above_it(data_dir: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", "add", str(menagerie_dir() / "robotis_op3"), "--name", "op3"]) == 0
    spec = robots.load("op3")
    model = spec.model()
    data = mujoco.MjData(model)
    data.qpos[:] = spec.home_qpos
    mujoco.mj_kinematics(model, data)
    site = model.site("head")
    head_z = float(data.site_xpos[site.id][2])
    # the highest vertex of the head's meshes, which is the robot's highest point: Robotis gives OP3's
    # height as "about 510 mm"; a bounding sphere put the site 4 cm above the head (0.555 m)
    assert head_z == pytest.approx(_highest_vertex_z(model, data, int(site.bodyid[0])), abs=1e-6)
    assert head_z == pytest.approx(_highest_vertex_z(model, data), abs=1e-6)
    assert head_z == pytest.approx(0.51, rel=0.03)


@needs_menagerie
def test_t1_torque_limits_come_from_its_joints_actuatorfrcrange(data_dir: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    src = menagerie_dir() / "booster_t1"
    assert main(["robots", "check", str(src), "--json"]) == 1  # it fails the standing test (below)
    before = {f["convention"]: f for f in json.loads(capsys.readouterr().out)}
    torque = before["torque limits"]
    assert torque["status"] == "derived" and "actuatorfrcrange" in torque["message"]
    assert main(["robots", "add", str(src), "--name", "t1"]) == 0
    capsys.readouterr()
    assert main(["robots", "check", "t1", "--json"]) == 1  # by name, as well as by folder
    after = {f["convention"]: f for f in json.loads(capsys.readouterr().out)}
    # Menagerie's T1 cannot hold its own home keyframe (it sinks within 2 s in plain MuJoCo): every motion
    # played on it falls, so the check fails (exit 1) instead of passing with a warning
    holds = after.pop("holds home")
    assert holds["status"] == "fails" and "every motion played on this robot falls" in holds["message"]
    assert {f["status"] for f in after.values()} == {"ok"}
    model = mujoco.MjModel.from_xml_path(str(src / "scene.xml"))
    joint_limit = [float(model.jnt_actfrcrange[model.joint(n).id][1]) for n in robots.load("t1").joint_names]
    assert robots.load("t1").torque_limit_nm.tolist() == joint_limit
    assert min(joint_limit) == 7.0 and max(joint_limit) == 60.0  # head 7 N·m .. knees 60 N·m
