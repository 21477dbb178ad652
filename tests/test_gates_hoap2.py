"""HOAP-2's realism gates: it stands, squats and sweeps its arms in MuJoCo, and the scene is warning-free.

a. standing still at home for 10 s, the head height stays within 2 %;
d. a slow flat-footed squat (knees 40° -> 60° -> 40°, 2 s each way) and a wide two-arm sweep, without falling;
e. the scene compiles and steps with zero MuJoCo warnings.
A negative control shows that the same measure does see a fall on this model.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import mujoco
import numpy as np
import pytest

import robots
from engine.sim import SimConfig, Simulator
from motions import Motion
from motions.hoap2_gate_motions import ARM_JOINTS, SQUAT_JOINTS, arm_sweep, squat

pytestmark = pytest.mark.slow

RATE_HZ = 50.0


@pytest.fixture(scope="module")
def spec() -> robots.RobotSpec:
    return robots.load("hoap2")


@pytest.fixture(scope="module")
def sim() -> Iterator[Simulator]:
    with Simulator("hoap2") as s:
        yield s


def _home_head_height(spec: robots.RobotSpec) -> float:
    """Head height (m) of the ``home`` keyframe as built, before any simulation."""
    model = spec.model()
    d = mujoco.MjData(model)
    d.qpos[:] = spec.home_qpos
    mujoco.mj_forward(model, d)
    return float(d.site("head").xpos[2])


def _head_over_soles(spec: robots.RobotSpec, angles_rad: np.ndarray) -> float:
    """Height (m) of the head site over the soles' centres with the joints at ``angles_rad`` ``(dof,)``."""
    model = spec.model()
    d = mujoco.MjData(model)
    d.qpos[:] = spec.home_qpos
    d.qpos[spec.qpos_adr] = angles_rad
    mujoco.mj_kinematics(model, d)
    soles = [model.body(s).id for s in ("left_sole", "right_sole")]
    return float(d.site("head").xpos[2] - d.xpos[soles, 2].mean())


# ---------------------------------------------------------------------------------------------- the motions
def test_squat_keeps_the_feet_flat_and_the_hips_over_them(spec: robots.RobotSpec) -> None:
    m = squat(RATE_HZ)
    assert m.joint_names == SQUAT_JOINTS and m.duration_s == pytest.approx(4.0)
    full = m.full(spec)
    np.testing.assert_allclose(full[0], spec.home_rad, atol=1e-12)
    np.testing.assert_allclose(full[-1], spec.home_rad, atol=1e-12)
    knee = np.degrees(m.select(["lleg_joint_4", "rleg_joint_4"]))
    assert knee.max() == pytest.approx(60.0) and np.argmax(knee[:, 0]) == round(2.0 * RATE_HZ)
    model = spec.model()
    d = mujoco.MjData(model)
    sole_pitch: dict[str, list[float]] = {"lleg": [], "rleg": []}
    offset: dict[str, list[float]] = {"lleg": [], "rleg": []}
    for frame in full[:: 10]:
        d.qpos[:] = spec.home_qpos
        d.qpos[spec.qpos_adr] = frame
        mujoco.mj_kinematics(model, d)
        for leg, sole in (("lleg", "left_sole"), ("rleg", "right_sole")):
            axis = d.xmat[model.body(sole).id].reshape(3, 3)[:, 0]  # the sole plate's normal
            sole_pitch[leg].append(math.degrees(math.atan2(axis[0], -axis[2])))
            hip = d.xanchor[model.joint(f"{leg}_joint_3").id]
            ankle = d.xanchor[model.joint(f"{leg}_joint_5").id]
            offset[leg].append(hip[0] - ankle[0])
    for leg in ("lleg", "rleg"):
        # flat, as at home
        assert np.ptp(sole_pitch[leg]) < 1e-6 and np.abs(sole_pitch[leg]).max() < 0.02, leg
        assert np.ptp(offset[leg]) < 1e-9, leg  # the hips stay where they were over the ankles


def test_arm_sweep_covers_a_wide_range(spec: robots.RobotSpec) -> None:
    m = arm_sweep(RATE_HZ)
    assert m.joint_names == ARM_JOINTS and m.duration_s == pytest.approx(8.0)
    np.testing.assert_allclose(m.full(spec)[[0, -1]], np.tile(spec.home_rad, (2, 1)), atol=1e-12)
    deg = np.degrees(m.angles_rad)
    assert deg[:, 0].min() == pytest.approx(-30.0) and deg[:, 0].max() == pytest.approx(90.0, abs=0.01)
    assert deg[:, 1].max() == pytest.approx(80.0) and deg[:, 3].min() == pytest.approx(-80.0)
    np.testing.assert_allclose(deg[:, 0], deg[:, 2], atol=0.02)  # mirrored
    m.validate(spec)


# ---------------------------------------------------------------------------------------------- gate a
def test_gate_a_stands_still_at_home_for_10_s(spec: robots.RobotSpec) -> None:
    """From the keyframe itself (no lead-in): 10 s of home targets, head within 2 % all the time."""
    h0 = _home_head_height(spec)
    with Simulator("hoap2", SimConfig(lead_in_s=0.0, settle_s=0.0)) as s:
        r = s.run(np.tile(spec.home_rad, (2, 1)), 0.1)  # two frames 10 s apart
    assert r.duration_s == pytest.approx(10.0)
    assert not r.fell
    assert r.min_head_height_m >= 0.98 * h0
    assert abs(r.final_head_height_m - h0) <= 0.02 * h0
    assert r.final_head_height_m == pytest.approx(r.min_head_height_m, abs=1e-3)  # settled, not sinking


# ---------------------------------------------------------------------------------------------- gate d
def test_gate_d_slow_squat(spec: robots.RobotSpec, sim: Simulator) -> None:
    m = squat(RATE_HZ)
    r = sim.run_motion(m)
    standing = sim.standing_head_height_m
    assert not r.fell and r.ends_standing
    assert abs(r.final_head_height_m - standing) <= 0.02 * standing
    # it really squatted: the head sank as far as the kinematics say (14.7 mm), within 3 mm
    bottom = m.full(spec)[round(2.0 * RATE_HZ)]
    depth = _head_over_soles(spec, spec.home_rad) - _head_over_soles(spec, bottom)
    assert depth > 0.01
    assert standing - r.min_head_height_m == pytest.approx(depth, abs=0.003)


def test_gate_d_arm_sweep(spec: robots.RobotSpec, sim: Simulator) -> None:
    r = sim.run_motion(arm_sweep(RATE_HZ))
    standing = sim.standing_head_height_m
    assert not r.fell and r.ends_standing
    assert r.min_head_height_m >= 0.98 * standing
    assert abs(r.final_head_height_m - standing) <= 0.02 * standing


def test_gate_d_mass_and_height_match_the_published_robot(spec: robots.RobotSpec, sim: Simulator) -> None:
    """HOAP2.md §1: 7 kg and 48-50 cm published; 7.1599 kg computed from the Webots model."""
    assert spec.mass_kg == pytest.approx(7.1599, abs=1e-4)
    assert abs(spec.mass_kg - 7.0) / 7.0 < 0.03
    assert 0.48 <= sim.standing_head_height_m <= 0.50


def test_negative_control_bending_the_waist_falls(spec: robots.RobotSpec, sim: Simulator) -> None:
    """Folding the waist to 86° in 0.3 s throws the robot forward: the measure is not blind to falls."""
    targets = np.tile(spec.home_rad, (2, 1))
    targets[1, spec.index("body_joint_1")] = 1.5
    r = sim.run(targets, 1 / 0.3)
    assert r.fell and not r.ends_standing
    assert r.time_to_fall_s is not None and r.time_to_fall_s < 1.0


# ---------------------------------------------------------------------------------------------- gate e
def _play(model: mujoco.MjModel, spec: robots.RobotSpec, motion: Motion) -> tuple[mujoco.MjData, float,
                                                                                  float]:
    """Step ``motion`` (1 s at home before, 1 s hold after) with our own loop.

    Returns the final data, the largest sole tilt (deg) and the largest horizontal slip of a sole (m).
    """
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    full = motion.full(spec)
    soles = [model.body(s).id for s in ("left_sole", "right_sole")]
    mujoco.mj_forward(model, d)
    start = d.xpos[soles, :2].copy()
    dt = model.opt.timestep
    lead, n = 1.0, round((motion.duration_s + 2.0) / dt)
    tilt, slip = 0.0, 0.0
    t_frames = motion.times_s
    for k in range(n):
        t = k * dt - lead
        d.ctrl[:] = [np.interp(t, t_frames, full[:, j]) for j in range(spec.dof)]
        mujoco.mj_step(model, d)
        normals = d.xmat[soles].reshape(-1, 3, 3)[:, :, 0]
        tilt = max(tilt, float(np.degrees(np.arccos(np.clip(np.abs(normals[:, 2]), 0, 1))).max()))
        slip = max(slip, float(np.linalg.norm(d.xpos[soles, :2] - start, axis=1).max()))
    return d, tilt, slip


def test_gate_e_scene_compiles_and_steps_without_warnings(spec: robots.RobotSpec) -> None:
    messages: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(messages.append)
    try:
        model = mujoco.MjModel.from_xml_path(str(robots.scene_path("hoap2")))
        assert model.opt.timestep == 0.002 and model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        for motion in (squat(RATE_HZ), arm_sweep(RATE_HZ)):
            d, tilt, slip = _play(model, spec, motion)
            counts = {mujoco.mjtWarning(i).name: w.number for i, w in enumerate(d.warning) if w.number}
            assert not counts, f"{motion.name}: MuJoCo warnings {counts}"
            # flat-footed and planted: the soles neither tip nor slide
            assert tilt < 1.0, f"{motion.name}: a sole tilted {tilt:.2f} deg"
            assert slip < 0.002, f"{motion.name}: a sole slid {slip * 1000:.1f} mm"
            assert np.all(np.isfinite(d.qpos))
    finally:
        mujoco.set_mju_user_warning(previous)
    assert messages == []
