"""engine.sim: determinism, early stopping, the servo speed cap, FallResult, ``imitate simulate``,
warnings."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest

import robots
from bench.bench_simulate import LEAN_RAD, bench_episode
from cli import main
from engine.sim import FallResult, SimConfig, Simulator
from motions.motion import Motion, MotionError
from tests.conftest import KONDO_DIR

RATE = 50.0


@pytest.fixture(scope="module")
def sim() -> Iterator[Simulator]:
    with Simulator("khr2hv", SimConfig(settle_s=0.5)) as s:
        yield s


@pytest.fixture(scope="module")
def episodes(sim: Simulator) -> np.ndarray:
    """(4, frames, 17): two that stand, two that fall (at different times)."""
    spec = sim.spec
    return np.stack([bench_episode(spec, 0.5, 0.0), bench_episode(spec, 1.0, LEAN_RAD),
                     bench_episode(spec, 1.0, 0.0), bench_episode(spec, 0.4, LEAN_RAD * 0.9)])


def test_batch_outcomes_are_what_they_are_built_for(sim: Simulator, episodes: np.ndarray) -> None:
    fell = [r.fell for r in sim.run_batch(episodes, RATE)]
    assert fell == [False, True, False, True]


def test_deterministic_across_calls_batches_and_threads(sim: Simulator, episodes: np.ndarray) -> None:
    a = sim.run_batch(episodes, RATE)
    assert sim.run_batch(episodes, RATE) == a
    alone = [sim.run(e, RATE) for e in episodes]
    assert alone == a
    reordered = sim.run_batch(episodes[::-1], RATE)[::-1]
    assert reordered == a
    with Simulator("khr2hv", SimConfig(settle_s=0.5, threads=1)) as one:
        assert one.run_batch(episodes, RATE) == a
        np.testing.assert_array_equal(one.time_to_fall_batch(episodes, RATE),
                                      sim.time_to_fall_batch(episodes, RATE))


def test_early_stop_gives_the_same_time_to_fall(sim: Simulator, episodes: np.ndarray) -> None:
    full = sim.run_batch(episodes, RATE)
    before = sim.steps_simulated
    ttf = sim.time_to_fall_batch(episodes, RATE)
    stepped = sim.steps_simulated - before
    nsteps = sim.episode_steps(episodes.shape[1], RATE)
    assert stepped < len(episodes) * nsteps  # the fallen ones stopped early
    expected = [r.time_to_fall_s if r.fell else r.duration_s for r in full]
    np.testing.assert_array_equal(ttf, expected)
    falling = episodes[1]
    assert sim.time_to_fall_batch(falling[None], RATE)[0] == ttf[1]
    assert 0.5 < ttf[1] < 1.5 and ttf[0] == full[0].duration_s


def test_time_to_fall_and_heights_are_consistent(sim: Simulator, episodes: np.ndarray) -> None:
    for r in sim.run_batch(episodes, RATE):
        assert r.duration_s == pytest.approx((episodes.shape[1] - 1) / RATE + 0.5)
        assert r.standing_head_height_m == sim.standing_head_height_m
        assert r.min_head_height_m <= r.final_head_height_m
        if r.fell:
            assert r.time_to_fall_s is not None and 0 <= r.time_to_fall_s <= r.duration_s
            assert r.min_head_height_m < 0.6 * r.standing_head_height_m
        else:
            assert r.time_to_fall_s is None and r.ends_standing
            assert r.min_head_height_m >= 0.6 * r.standing_head_height_m


def test_fall_fraction_moves_the_threshold(sim: Simulator, episodes: np.ndarray) -> None:
    squat = episodes[2]  # the head dips about 2 % in the squats: no fall at 60 %, a fall at 99 %
    assert not sim.run(squat, RATE).fell
    with Simulator("khr2hv", SimConfig(settle_s=0.5, fall_fraction=0.99)) as strict:
        r = strict.run(squat, RATE)
    assert r.fell and r.ends_standing
    assert r.threshold_m == pytest.approx(0.99 * r.standing_head_height_m)


def test_servo_targets_are_speed_capped(sim: Simulator) -> None:
    spec = sim.spec
    jump = np.tile(spec.home_rad, (26, 1))
    j = spec.index("Left_Shoulder")
    jump[:, j] = 1.5  # a step to 1.5 rad at t = 0, then held: needs 0.2 s at 7.48 rad/s
    jump[13:, spec.index("Left_Hand")] = np.linspace(0.0, 1.2, 13)  # 1.2 rad in 0.24 s is 5 rad/s: no cap
    ctrl = sim.servo_targets(jump[None], RATE)[0]
    vmax_step = spec.max_velocity_rad_s * sim.dt_s
    assert np.abs(np.diff(ctrl, axis=0)).max() <= vmax_step * (1 + 1e-12)
    assert abs(ctrl[0, j] - vmax_step) < 1e-12  # the first step moves one step's worth from home
    k_reach = int(np.argmax(ctrl[:, j] >= 1.5))
    assert k_reach * sim.dt_s == pytest.approx(1.5 / spec.max_velocity_rad_s, abs=sim.dt_s)
    slow = np.tile(spec.home_rad, (26, 1))
    slow[:, spec.index("Left_Hand")] = jump[:, spec.index("Left_Hand")]
    t = np.arange(ctrl.shape[0]) * sim.dt_s
    np.testing.assert_allclose(sim.servo_targets(slow[None], RATE)[0][:, spec.index("Left_Hand")],
                               np.interp(t, np.arange(26) / RATE, slow[:, spec.index("Left_Hand")]),
                               atol=1e-12)
    # the physical arm follows the capped target, not the step
    r = sim.run(jump, RATE)
    assert not r.fell


def test_targets_are_clipped_to_the_joint_ranges(sim: Simulator) -> None:
    spec = sim.spec
    t = np.tile(spec.home_rad, (10, 1))
    t[:, spec.index("Head")] = 5.0
    ctrl = sim.servo_targets(t[None], RATE)[0]
    assert ctrl[:, spec.index("Head")].max() == pytest.approx(spec.upper_rad[spec.index("Head")])


def test_bad_inputs_are_reported(sim: Simulator) -> None:
    with pytest.raises(ValueError, match=r"\(batch, frames >= 1, 17\)"):
        sim.run_batch(np.zeros((2, 5, 16)), RATE)
    with pytest.raises(ValueError, match="rate_hz"):
        sim.run(np.zeros((5, 17)), 0.0)
    with pytest.raises(ValueError, match="non-finite"):
        sim.run(np.full((5, 17), np.nan), RATE)
    with pytest.raises(MotionError, match="hoap2"):
        sim.run_motion(Motion("hoap2", ("x",), RATE, np.zeros((3, 1))))
    with pytest.raises(ValueError, match="fall_fraction"):
        SimConfig(fall_fraction=1.5)


def test_run_motion_fills_missing_joints_with_home(sim: Simulator) -> None:
    arm = Motion("khr2hv", ("Left_Shoulder",), RATE, np.linspace(0, 1, 20)[:, None], name="arm")
    full = np.tile(sim.spec.home_rad, (20, 1))
    full[:, sim.spec.index("Left_Shoulder")] = np.linspace(0, 1, 20)
    assert sim.run_motion(arm) == sim.run(full, RATE)


def test_fall_result_json_keys() -> None:
    r = FallResult(fell=True, time_to_fall_s=0.5, duration_s=3.0, min_head_height_m=0.05,
                   final_head_height_m=0.06, standing_head_height_m=0.347)
    assert list(r.to_json()) == ["fell", "time_to_fall_s", "duration_s", "min_head_height_m",
                                 "final_head_height_m", "standing_head_height_m"]
    assert json.loads(json.dumps(r.to_json())) == r.to_json()
    assert not r.ends_standing


def test_cli_simulate_json_on_a_real_file(capsys: pytest.CaptureFixture[str]) -> None:
    path = KONDO_DIR / "2HV023RC_Unhappy.RCB"
    assert main(["simulate", str(path), "--robot", "khr2hv", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"fell", "time_to_fall_s", "duration_s", "min_head_height_m", "final_head_height_m",
                        "standing_head_height_m"}
    # Unhappy goes down on purpose (the head below 60 %) and gets back up
    assert out["fell"] is True and 0.2 < out["time_to_fall_s"] < 1.0
    assert out["final_head_height_m"] > 0.6 * out["standing_head_height_m"]
    assert main(["simulate", str(KONDO_DIR / "2HV011RC_Bow.RCB")]) == 0
    assert "stood throughout" in capsys.readouterr().out


def test_cli_simulate_errors(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert main(["simulate", str(KONDO_DIR / "2HV011RC_Bow.RCB"), "--robot", "hoap2"]) == 2
    assert "holds a khr2hv motion, not hoap2" in capsys.readouterr().err
    bad = tmp_path / "motion.txt"
    bad.write_text("x")
    assert main(["simulate", str(bad)]) == 2
    assert ".rcb" in capsys.readouterr().err
    assert main(["simulate", str(tmp_path / "missing.RCB")]) == 2
    assert "no such motion file" in capsys.readouterr().err


@pytest.mark.parametrize("name", robots.ROBOT_NAMES)
def test_scene_steps_without_warnings(name: str) -> None:
    """Every scene compiles and steps (standing, then swinging every joint) with zero MuJoCo warnings."""
    spec = robots.load(name)
    m = spec.model()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mid = (spec.lower_rad + spec.upper_rad) / 2
    for k in range(1500):  # 1 s standing at home, then joints swing a quarter of the way to mid-range
        s = min(1.0, max(0.0, (k * m.opt.timestep - 1.0) / 1.0))
        d.ctrl[:] = spec.home_rad + 0.25 * s * (mid - spec.home_rad)
        mujoco.mj_step(m, d)
    warnings = {mujoco.mjtWarning(i).name: int(d.warning[i].number) for i in range(len(d.warning))}
    assert not any(warnings.values()), warnings
    assert np.all(np.isfinite(d.qpos))


def test_cli_bench_simulate_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "simulate", "--episodes", "10", "--repeats", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["steps_per_s", "baseline_steps_per_s", "ratio"]
    assert out["steps_per_s"] > 0 and out["baseline_steps_per_s"] > 0
    assert out["ratio"] == pytest.approx(out["steps_per_s"] / out["baseline_steps_per_s"])
