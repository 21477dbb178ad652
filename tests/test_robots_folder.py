"""``imitate robots add / check / remove`` on crafted robot folders (KHR-2HV copies edited in the test):
names are validated as ``import --name`` does; only regular files inside the folder are copied (FIFOs,
symlinks out, dangling links and loops are skipped) into a temporary folder renamed into place, so a failed
add leaves nothing; out-of-range physics settings, asset files outside the folder and a deeply nested
``roles.toml`` are refused in one line naming the file; a robot whose state turns NaN at home fails the
check; ``check`` takes a robot's name; ``remove`` deletes added robots only."""

from __future__ import annotations

import json
import os
import re
import shutil
from pathlib import Path

import pytest

import robots
from cli import main
from robots.discovery import robot_dirs, user_robots_dir

TETRA_OBJ = "v 0 0 0\nv 0.01 0 0\nv 0 0.01 0\nv 0 0 0.01\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
"""A 1 cm tetrahedron, the smallest mesh MuJoCo compiles."""


@pytest.fixture
def data_dir(data_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """conftest's fresh data folder, run from ``tmp_path``: MuJoCo writes its warnings (a NaN in the XML)
    to MUJOCO_LOG.TXT in the working folder."""
    monkeypatch.chdir(tmp_path)
    return data_dir


@pytest.fixture
def src(tmp_path: Path) -> Path:
    """A copy of the built-in KHR-2HV folder, to edit."""
    out = tmp_path / "src" / "bot"
    shutil.copytree(robots.scene_path("khr2hv").parent, out)
    return out


def _edit_scene(folder: Path, old: str, new: str) -> None:
    scene = folder / "scene.xml"
    text = scene.read_text()
    assert old in text
    scene.write_text(text.replace(old, new, 1))


def _add_mesh(folder: Path, meshdir: str, file: str) -> None:
    """Give the scene a decorative mesh geom read from ``meshdir/file``."""
    _edit_scene(folder, '<include file="khr2hv.xml"/>',
                f'<include file="khr2hv.xml"/>\n  <compiler meshdir="{meshdir}"/>\n'
                f'  <asset><mesh name="tetra" file="{file}"/></asset>')
    _edit_scene(folder, "<worldbody>", '<worldbody>\n    <geom type="mesh" mesh="tetra" pos="1 1 0" '
                'contype="0" conaffinity="0"/>')


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


def _leftovers(root: Path) -> list[str]:
    return sorted(p.name for p in root.iterdir()) if root.is_dir() else []


@pytest.mark.parametrize("name", ["../../outside", "/tmp/abs-robot", "a/b", "..", "a\x1bb", "a\nb",
                                  ".hidden"])
def test_a_bad_name_is_refused_in_one_line_and_nothing_is_written(name: str, src: Path, data_dir: Path,
                                                                  tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert main(["robots", "add", str(src), "--name", name]) == 2
    err = _one_line_error(capsys)
    assert "is not allowed" in err and "\x1b" not in err
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
    assert not Path("/tmp/abs-robot").exists()


def test_only_regular_files_inside_the_folder_are_copied(src: Path, data_dir: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    outside = tmp_path / "secret"
    outside.mkdir()
    (outside / "key.pem").write_text("not yours")
    os.mkfifo(src / "fifo")
    (src / "ssl").symlink_to(outside)  # a link to a folder out of the robot folder
    (src / "loop").symlink_to(".")  # ln -s . loop
    (src / "dangling").symlink_to(tmp_path / "nothing")
    (src / "out.txt").symlink_to(outside / "key.pem")
    (src / "readme-link.md").symlink_to("README.md")  # inside: copied as the file it points to
    assert main(["robots", "add", str(src), "--name", "bot"]) == 0
    dest = user_robots_dir() / "bot"
    copied = sorted(str(p.relative_to(dest)) for p in dest.rglob("*"))
    builtin = [p.name for p in robots.scene_path("khr2hv").parent.iterdir() if p.is_file()]
    assert copied == sorted([*builtin, "scene.orig.xml", "readme-link.md"])
    assert all(p.is_file() and not p.is_symlink() for p in dest.rglob("*"))
    assert (dest / "readme-link.md").read_text() == (src / "README.md").read_text()
    assert _leftovers(user_robots_dir()) == ["bot"]
    assert robots.load("bot").dof == robots.load("khr2hv").dof


def test_a_failed_copy_leaves_nothing_behind(src: Path, data_dir: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    # the mesh is reached through a symlinked folder, which is not copied: the copy cannot compile
    (src / "real").mkdir()
    (src / "real" / "tetra.obj").write_text(TETRA_OBJ)
    (src / "assets").symlink_to("real")
    _add_mesh(src, "assets", "tetra.obj")
    assert main(["robots", "check", str(src), "--json"]) == 0  # the source itself is fine
    capsys.readouterr()
    assert main(["robots", "add", str(src), "--name", "bot"]) == 2
    err = _one_line_error(capsys)
    assert "does not compile" in err and "assets (a symlink to a folder)" in err
    assert _leftovers(user_robots_dir()) == []
    assert "bot" not in robot_dirs()
    # the same folder with the mesh in place adds, and a second add under the same name is refused
    (src / "assets").unlink()
    (src / "real").rename(src / "assets")
    assert main(["robots", "add", str(src), "--name", "bot"]) == 0
    assert main(["robots", "add", str(src), "--name", "bot"]) == 2
    assert "exists already" in _one_line_error(capsys)


def test_an_absolute_meshdir_outside_the_folder_is_refused(src: Path, data_dir: Path, tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    meshes = tmp_path / "elsewhere"
    meshes.mkdir()
    (meshes / "tetra.obj").write_text(TETRA_OBJ)
    _add_mesh(src, str(meshes), "tetra.obj")
    assert main(["robots", "check", str(src), "--json"]) == 1
    assets = {f["convention"]: f for f in json.loads(capsys.readouterr().out)}["asset files"]
    assert assets["status"] == "refused" and str(meshes / "tetra.obj") in assets["message"]
    assert main(["robots", "add", str(src), "--name", "bot"]) == 2
    err = _one_line_error(capsys)
    assert "outside the folder" in err and str(src / "scene.xml") in err
    assert _leftovers(user_robots_dir()) == []


@pytest.mark.parametrize(("option", "value", "accepted"), [
    ("timestep", "1e-9", "[0.0001, 0.01]"), ("timestep", "nan", "[0.0001, 0.01]"),
    ("timestep", "-0.002", "[0.0001, 0.01]"), ("iterations", "0", "[1, 1000]"),
    ("iterations", "100000000", "[1, 1000]"), ("gravity", "0 0 nan", "finite"),
])
def test_physics_settings_out_of_range_are_refused_naming_file_value_and_range(
        option: str, value: str, accepted: str, src: Path, data_dir: Path,
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    _edit_scene(src, 'timestep="0.002"', f'timestep="0.002" {option}="{value}"' if option != "timestep"
                else f'timestep="{value}"')
    assert main(["robots", "check", str(src), "--json"]) == 1  # refused before any simulation (no hang)
    physics = {f["convention"]: f for f in json.loads(capsys.readouterr().out)}["physics settings"]
    assert physics["status"] == "refused" and accepted in physics["message"] and option in physics["message"]
    assert main(["robots", "add", str(src), "--name", "bot"]) == 2
    err = _one_line_error(capsys)
    assert str(src / "scene.xml") in err and accepted in err
    assert _leftovers(user_robots_dir()) == []
    # a folder on the search path with the same setting is refused when loaded, naming the file
    monkeypatch.setenv("IMITATE_ROBOT_PATH", str(src.parent))
    robots.load.cache_clear()
    with pytest.raises(ValueError, match=re.escape(str(src / "scene.xml")) + ".*" + re.escape(accepted)):
        robots.load("bot")


def test_a_home_pose_whose_state_is_not_finite_fails_the_check(src: Path, data_dir: Path, tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str],
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    # a hinge at 1e11 rad: MuJoCo reports "Nan, Inf or huge value in QPOS" and resets the state itself, so
    # the head height alone would look healthy
    xml = src / "khr2hv.xml"
    home = re.search(r'<key name="home" qpos="([^"]*)"', xml.read_text())
    assert home is not None
    values = home.group(1).split()
    values[7] = "1e11"
    xml.write_text(xml.read_text().replace(home.group(1), " ".join(values)))
    assert main(["robots", "check", str(src)]) == 1
    out = " ".join(capsys.readouterr().out.split())
    assert re.search(r"fails\s+holds home: .*(NaN, Inf or huge value|not finite|nan)", out), out
    assert "fails (holds home)" in out


def test_a_deeply_nested_roles_file_is_one_line(src: Path, data_dir: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    (src / "roles.toml").write_text("[joints]\nx = " + "[" * 20_000 + "]" * 20_000 + "\n")
    assert main(["robots", "check", str(src), "--json"]) == 1
    roles = {f["convention"]: f for f in json.loads(capsys.readouterr().out)}["roles file"]
    assert roles["status"] == "refused" and "nested too deeply" in roles["message"]
    assert str(src / "roles.toml") in roles["message"]
    assert main(["robots", "add", str(src), "--name", "bot"]) == 2
    assert "nested too deeply" in _one_line_error(capsys)


def test_check_takes_a_robot_name_and_remove_deletes_added_robots_only(
        src: Path, data_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    assert main(["robots", "check", "khr2hv", "--json"]) == 0
    assert {f["status"] for f in json.loads(capsys.readouterr().out)} == {"ok"}
    assert main(["robots", "check", "nosuchbot"]) == 2
    assert "not a folder or a robot's name" in _one_line_error(capsys)
    assert main(["robots", "add", str(src), "--name", "bot"]) == 0
    assert main(["robots", "check", "bot", "--json"]) == 0
    capsys.readouterr()
    for name, why in (("khr2hv", "built-in"), ("hoap2", "built-in"), ("nosuchbot", "no robot named")):
        assert main(["robots", "remove", name]) == 2
        assert why in _one_line_error(capsys)
    extra = tmp_path / "path"
    shutil.copytree(src, extra / "pathbot")
    monkeypatch.setenv("IMITATE_ROBOT_PATH", str(extra))
    assert main(["robots", "remove", "pathbot"]) == 2
    assert "IMITATE_ROBOT_PATH" in _one_line_error(capsys)
    assert (extra / "pathbot" / "scene.xml").is_file()
    assert main(["robots", "remove", "bot"]) == 0
    assert "removed bot" in capsys.readouterr().out
    assert "bot" not in robot_dirs() and _leftovers(user_robots_dir()) == []
    assert robots.scene_path("khr2hv").is_file()


def test_a_folder_name_with_control_characters_is_listed_escaped(src: Path, data_dir: Path, tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str],
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    extra = tmp_path / "path"
    shutil.copytree(src, extra / "red\x1b[31mbot")  # made by hand on the search path, not by robots add
    monkeypatch.setenv("IMITATE_ROBOT_PATH", str(extra))
    for args in (["robots"], ["robots", "--names"]):
        assert main(args) == 0
        out = capsys.readouterr().out
        assert "\x1b" not in out and "red\\x1b[31mbot" in " ".join(out.split()), out
