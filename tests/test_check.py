"""engine.check / engine.feasibility / ``imitate check``: each verdict with a motion built to break it, and
Kondo's motions (which the real robot performs) passing them."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import robots
from cli import main
from engine.check import SLIDE_MM, check_kinematic, check_motion, robustness
from engine.feasibility import artefact_pairs, load_artefacts
from engine.sim import Simulator, perturbation_set
from motions import formats
from motions.io import find_motion, load_motion
from motions.motion import Motion

SPEC = robots.load("khr2hv")
RATE = 16.0
SOURCES = Path(__file__).resolve().parents[1] / "motions" / "library" / "sources"


@pytest.fixture(scope="module")
def sim() -> Iterator[Simulator]:
    with Simulator("khr2hv") as s:
        yield s


def _ramped(changes: dict[str, float], seconds: float = 3.0, ramp_s: float = 1.0,
            name: str = "test") -> Motion:
    """A KHR-2HV motion from home: each joint moves by its change (rad), ramped in over ``ramp_s``."""
    t = np.arange(0, seconds + 1e-9, 1 / RATE)
    q = np.tile(SPEC.home_rad, (len(t), 1))
    for joint, delta in changes.items():
        q[:, SPEC.index(joint)] += delta * np.clip(t / ramp_s, 0, 1)
    return Motion.from_full(SPEC, q, RATE, name=name)


def test_a_kondo_motion_passes_every_verdict_its_model_artefacts_listed_apart(sim: Simulator) -> None:
    r = check_motion(find_motion("kick_left:khr2hv"), sim=sim, robust=False)
    assert r.problems() == [] and r.fall is not None and not r.fall.fell
    assert r.collision.pairs == ()
    assert {p.bodies for p in r.collision.artefacts} >= {("Left_Leg3", "Left_Foot")}
    assert r.feet is not None and max(r.feet.slide_mm.values()) < SLIDE_MM and r.feet.airborne_s == 0
    assert r.balance is not None and r.balance.min_com[0] is not None and r.balance.min_zmp[0] is not None
    assert r.speed.steps_over == 0 and r.limits.frames_outside == 0


def test_a_leg_crossing_collides_leg_with_leg() -> None:
    r = check_kinematic(_ramped({"Right_Hip": -0.3, "Left_Hip": 0.3}), SPEC)
    crossing = [p for p in r.collision.pairs if {b.split("_")[0] for b in p.bodies} == {"Right", "Left"}]
    assert crossing and max(p.max_depth_m for p in crossing) > 0.005 and r.collision.frames > 10
    assert any(p.startswith("self-collision") for p in r.problems())
    known, how = load_artefacts(SPEC)
    assert not any(tuple(sorted(p.bodies)) in known for p in crossing) and "reference motions" in how


def test_a_too_fast_move_exceeds_the_servo_speed() -> None:
    q = np.tile(SPEC.home_rad, (20, 1))
    q[10:, SPEC.index("Right_Shoulder")] = -1.0  # 1 rad in one 1/16 s frame: 16 rad/s
    r = check_kinematic(Motion.from_full(SPEC, q, RATE, name="jerk"), SPEC)
    assert r.speed.peak == ("Right_Shoulder", pytest.approx(16.0))
    assert r.speed.steps_over == 1 and r.speed.joints_over == {"Right_Shoulder": 1}
    assert any("servo speed" in p and "2.1x" in p for p in r.problems())


def test_a_joint_beyond_its_range_is_reported_by_how_much() -> None:
    q = np.tile(SPEC.home_rad, (10, 1))
    j = SPEC.index("Left_Foot")
    q[3:6, j] = SPEC.upper_rad[j] + 0.2
    r = check_kinematic(Motion.from_full(SPEC, q, RATE), SPEC)
    assert r.limits.frames_outside == 3 and r.limits.joints["Left_Foot"] == (3, pytest.approx(0.2))
    assert any("joint limits" in p for p in r.problems())


def test_spreading_the_legs_with_both_feet_down_slides_the_feet(sim: Simulator) -> None:
    r = check_motion(_ramped({"Right_Hip": 0.3, "Left_Hip": -0.3, "Right_Foot": -0.3, "Left_Foot": 0.3},
                             ramp_s=1.5), sim=sim, robust=False)
    assert r.feet is not None and min(r.feet.slide_mm.values()) > SLIDE_MM
    assert r.fall is not None and not r.fall.fell
    assert [p for p in r.problems() if "slides" in p] and not r.collision.pairs


def test_a_com_moved_past_the_feet_is_outside_the_support_and_falls(sim: Simulator) -> None:
    r = check_motion(_ramped({"Right_Hip": 0.33, "Left_Hip": 0.33, "Right_Foot": -0.33, "Left_Foot": -0.33},
                             ramp_s=0.5), sim=sim, robust=False)
    assert r.balance is not None and r.balance.min_com[0] is not None and r.balance.min_com[0] < -0.05
    assert any("CoM stays outside the feet" in p for p in r.problems())
    assert r.fall is not None and r.fall.fell
    lean = {"Right_Hip": 0.15, "Left_Hip": 0.15, "Right_Foot": -0.15, "Left_Foot": -0.15}
    still = check_motion(_ramped(lean), sim=sim, robust=False)
    assert still.problems() == [] and still.balance is not None and (still.balance.min_com[0] or 0) > 0.02


def test_robustness_is_deterministic_under_a_seed_and_names_what_it_falls_under(sim: Simulator) -> None:
    m = find_motion("kick_left:khr2hv")
    q = m.full(SPEC)
    a = robustness(sim, q, m.rate_hz, seed=2, k=3)
    assert a == robustness(sim, q, m.rate_hz, seed=2, k=3)
    assert a.names == tuple(p.name for p in perturbation_set(sim.model, 2, 3)) and len(a.names) == 3
    assert set(a.falls) <= set(a.names) and a.stands + len(a.falls) == 3


def test_the_artefact_pairs_are_what_kondos_motions_make_collide() -> None:
    refs = [(f.name, load_motion(f).full(SPEC)) for f in sorted(SOURCES.glob("*.RCB"))]
    decided = artefact_pairs(SPEC, refs)
    pairs = {tuple(p["bodies"]) for p in decided["pairs"]}
    stored, _ = load_artefacts(SPEC)
    assert pairs == stored  # the 14 corpus sources alone give the stored pairs (23 files were used)
    assert ("Left_Foot", "Left_Leg3") in pairs and ("Left_Hand", "torso") in pairs
    assert not any({a.split("_")[0], b.split("_")[0]} == {"Left", "Right"} for a, b in pairs)  # no leg-leg


def test_cli_check_json_and_exit_code(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "kick_left", "--no-robustness", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feasible"] and out["robustness"] is None and out["fall"]["fell"] is False
    assert set(out) >= {"joint_limits", "servo_speed", "self_collision", "feet", "balance"}
    bad = formats.write_json(_ramped({"Right_Hip": -0.3, "Left_Hip": 0.3}, name="legs [red]crossed[/]"),
                             tmp_path / "crossed.json")
    assert main(["check", str(bad), "--kinematic"]) == 1
    text = capsys.readouterr().out
    assert "NOT feasible" in text and "legs [red]crossed[/]" in text and "self-collision" in text


def test_export_refuses_an_infeasible_rcb_unless_allowed(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    q = np.tile(SPEC.home_rad, (20, 1))
    q[10:, SPEC.index("Right_Shoulder")] = -1.0  # 16 rad/s
    fast = formats.write_json(Motion.from_full(SPEC, q, RATE, name="jerk"), tmp_path / "jerk.json")
    crossed = formats.write_json(_ramped({"Right_Hip": -0.3, "Left_Hip": 0.3}), tmp_path / "crossed.json")
    for src, what in ((fast, "servo speed"), (crossed, "self-collision")):
        out = tmp_path / f"{src.stem}.RCB"
        assert main(["export", str(src), "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert "not written" in err and what in err and "--allow-infeasible" in err and not out.exists()
        code = main(["export", str(src), "-o", str(out), "--allow-infeasible", "--allow-inaccurate"])
        assert code == 0 and out.exists()
        capsys.readouterr()
    assert main(["export", "kick_left", "-o", str(tmp_path / "kick.RCB")]) == 0  # Kondo's: feasible


def test_check_over_ssh_answers_as_it_does_locally(tmp_path_factory: pytest.TempPathFactory) -> None:
    import os
    import subprocess
    import sys

    from tests.ssh_server import module_sshd

    bin_dir = Path(sys.executable).parent
    cmd = [str(bin_dir / "imitate")] if (bin_dir / "imitate").exists() else [sys.executable, "-m", "cli"]
    env = {k: v for k, v in os.environ.items() if k not in ("IMITATE_HOST", "IMITATE_SSH_COMMAND", "COLUMNS")}
    folder = tmp_path_factory.mktemp("host")
    crossed = formats.write_json(_ramped({"Right_Hip": -0.3, "Left_Hip": 0.3}), folder / "crossed.json")
    for server in module_sshd(tmp_path_factory, bin_dir):  # skips when no sshd can run here
        remote_env = env | {"IMITATE_SSH_COMMAND": server.ssh_command()}
        for args, code in ((["check", "kick_left", "--kinematic", "--json"], 0),
                           (["check", str(crossed), "--kinematic"], 1)):
            local = subprocess.run([*cmd, *args], env=env, capture_output=True, text=True, timeout=120)
            remote = subprocess.run([*cmd, "--host", server.url, *args], env=remote_env, capture_output=True,
                                    text=True, timeout=120)
            assert (remote.returncode, remote.stdout) == (local.returncode, local.stdout), remote.stderr
            assert remote.returncode == code


def test_check_a_jobs_converted_motion(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    from tests.conftest import synthetic_source
    from tests.test_queue_cli import run_queued, toml_job

    motions_dir = tmp_path / "motions"
    motions_dir.mkdir()
    for name in "ab":
        for robot in ("hoap2", "khr2hv"):
            formats.write_json(synthetic_source(name, robot), motions_dir / f"{name}.{robot}.json")
    monkeypatch.setenv("IMITATE_DB", str(tmp_path / "q.db"))
    monkeypatch.delenv("IMITATE_HOST", raising=False)
    (tmp_path / "job.toml").write_text(toml_job(motions_dir, generations=5))
    assert main(["submit", str(tmp_path / "job.toml"), "--json"]) == 0
    job = json.loads(capsys.readouterr().out)["ids"][0]
    run_queued(tmp_path / "q.db", job)
    teacher = str(motions_dir / "b.hoap2.json")
    assert main(["check", str(job), "--motion", teacher, "--no-robustness", "--json"]) in (0, 1)
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "khr2hv" and out["motion"].endswith(f"job {job}") and out["fall"] is not None
    assert main(["check", str(job)]) == 2 and "needs --motion" in capsys.readouterr().err


def test_retarget_prints_the_verdict_of_what_it_made(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bow.khr2hv.json"
    assert main(["retarget", "bow", "-o", str(out), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert set(rep["check"]) == {"feasible", "problems"}
    assert rep["check"]["feasible"] == (not rep["check"]["problems"])
    assert main(["retarget", "bow", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "feasible: khr2hv" in text
