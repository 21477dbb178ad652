"""``imitate robots`` and ``imitate simulate`` with added robots: a broken added folder is one row of the
list (saying what is wrong, the file named) and the others are still listed; ``robots show`` of an added
robot prints its joint table and of the broken one fails with one line; ``simulate --robot`` takes added
robots (validated at run time, the valid names in the error) and a home-hold motion of Robotis OP3 stands
for 10 s."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

import robots
from cli import main
from motions import formats
from motions.motion import Motion
from robots.discovery import user_robots_dir
from tests.menagerie import menagerie_dir, needs_menagerie
from tests.test_cli_imports import probe

BROKEN_XML = "<mujoco>\n  <worldbody>\n    <bogus/>\n  </worldbody>\n</mujoco>\n"


@pytest.fixture
def data_dir(data_dir: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """conftest's fresh data folder, also as the user motion library's older variable (for import)."""
    monkeypatch.setenv("IMITATE_DATA", str(data_dir))
    return data_dir


@pytest.fixture
def added(data_dir: Path) -> Path:
    """A good added robot (a copy of KHR-2HV named ``mykhr``) and a broken one (``broken``)."""
    shutil.copytree(robots.scene_path("khr2hv").parent, user_robots_dir() / "mykhr")
    broken = user_robots_dir() / "broken"
    broken.mkdir(parents=True)
    (broken / "scene.xml").write_text(BROKEN_XML)
    return broken / "scene.xml"


def test_the_list_shows_every_robot_and_says_what_is_wrong_with_a_broken_one(
        added: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", "--json"]) == 0
    rows = {r["name"]: r for r in json.loads(capsys.readouterr().out)}
    assert list(rows) == ["hoap2", "khr2hv", "broken", "mykhr"]
    assert rows["mykhr"]["dof"] == 17 and "error" not in rows["mykhr"]
    err = rows["broken"]["error"]
    assert str(added) in err and "bogus" in err and "\n" not in err
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "mykhr" in out and "broken" in out and "bogus" in out


def test_show_of_the_broken_robot_fails_with_one_line_and_of_an_added_one_works(
        added: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", "show", "broken"]) == 2
    cap = capsys.readouterr()
    assert cap.out == "" and len(cap.err.strip().splitlines()) == 1
    assert str(added) in cap.err and "bogus" in cap.err
    assert main(["robots", "show", "mykhr", "--json"]) == 0
    shown = json.loads(capsys.readouterr().out)
    assert shown["name"] == "mykhr" and [j["name"] for j in shown["joints"]] == list(
        robots.load("khr2hv").joint_names)
    assert main(["robots", "show", "nosuch"]) == 2
    assert "valid robots: hoap2, khr2hv, broken, mykhr" in capsys.readouterr().err


def test_robots_names_lists_the_folders_and_loads_nothing_heavy(added: Path, tmp_path: Path) -> None:
    """What the TUI's submit form reads: every robot found, without compiling a model."""
    r = probe(tmp_path / "none.db", "robots", "--names", "--json")
    assert r["code"] == 0 and r["heavy"] == []
    assert json.loads(r["stdout"]) == ["hoap2", "khr2hv", "broken", "mykhr"]


def test_simulate_names_the_valid_robots_for_an_unknown_one(added: Path,
                                                            capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["simulate", "bow", "--robot", "op3"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert "--robot 'op3'" in err and "valid robots: hoap2, khr2hv, broken, mykhr" in err
    assert main(["import", "nosuch.json", "--robot", "op3"]) == 2
    assert "valid robots: hoap2, khr2hv, broken, mykhr" in capsys.readouterr().err


@needs_menagerie
def test_a_home_hold_motion_of_op3_stands_10_s(data_dir: Path, tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", "add", str(menagerie_dir() / "robotis_op3"), "--name", "op3"]) == 0
    capsys.readouterr()
    spec = robots.load("op3")
    hold = Motion("op3", spec.joint_names, 10.0, np.tile(spec.home_rad, (101, 1)), name="home hold")
    path = formats.write_json(hold, tmp_path / "op3_home.json")
    assert formats.read_json(path).robot == "op3"  # a motion file of an added robot reads back
    assert main(["simulate", str(path), "--robot", "op3", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["fell"] is False and result["duration_s"] >= 10.0
    assert result["min_head_height_m"] > 0.95 * result["standing_head_height_m"]
    assert main(["simulate", str(path), "--robot", "khr2hv"]) == 2  # the file's robot must match
    assert "op3" in capsys.readouterr().err
    assert main(["import", str(path), "--robot", "op3", "--json"]) == 0  # into the user library
    imported = json.loads(capsys.readouterr().out)
    assert imported["robot"] == "op3" and Path(imported["path"]).is_relative_to(data_dir)
