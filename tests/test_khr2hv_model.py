"""The KHR-2HV MJCF against its fact sheet (the numbers of robots/khr2hv/README.md, from the Webots PROTO it
cites) and imitate's model conventions."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

import robots
from motions.rcb import load_trajectory
from tests.conftest import KONDO_DIR

# The sheet's §3 (sim order, parent, axis, anchor in the parent frame).
SHEET = [
    ("Head", "torso", (0, 0, -1), (0.008, 0, 0.0802)),
    ("Right_Shoulder", "torso", (0, 1, 0), (0, -0.0606, 0.08)),
    ("Right_Arm1", "Right_Shoulder", (1, 0, 0), (0, -0.0217, 0)),
    ("Right_Hand", "Right_Arm1", (1, 0, 0), (0, 0, -0.0593)),
    ("Left_Shoulder", "torso", (0, -1, 0), (0, 0.0606, 0.08)),
    ("Left_Arm1", "Left_Shoulder", (1, 0, 0), (0, 0.0217, 0)),
    ("Left_Hand", "Left_Arm1", (1, 0, 0), (0, 0, -0.0593)),
    ("Right_Hip", "torso", (-1, 0, 0), (0, -0.023, 0.014)),
    ("Right_Leg1", "Right_Hip", (0, 1, 0), (0.0064, 0, -0.045)),
    ("Right_leg3", "Right_Leg1", (0, 1, 0), (0, 0, -0.059)),
    ("Right_Ankle", "Right_leg3", (0, -1, 0), (0, 0, -0.0583)),
    ("Right_Foot", "Right_Ankle", (-1, 0, 0), (-0.0064, 0, -0.0442)),
    ("Left_Hip", "torso", (-1, 0, 0), (0, 0.023, 0.014)),
    ("Left_Leg1", "Left_Hip", (0, -1, 0), (0.0064, 0, -0.045)),
    ("Left_Leg3", "Left_Leg1", (0, -1, 0), (0, 0, -0.059)),
    ("Left_Ankle", "Left_Leg3", (0, 1, 0), (0, 0, -0.0583)),
    ("Left_Foot", "Left_Ankle", (-1, 0, 0), (-0.0064, 0, -0.0442)),
]

# §5 "Observed range per channel", raw units (v - 16384) of 90/256 degrees.
OBSERVED_RAW = {
    "Head": (-180, 180), "Left_Shoulder": (0, 528), "Right_Shoulder": (-528, 0), "Left_Arm1": (0, 522),
    "Right_Arm1": (-522, 0), "Left_Hand": (-340, 261), "Right_Hand": (-261, 340), "Left_Hip": (-261, 40),
    "Right_Hip": (-40, 261), "Left_Leg1": (-306, 261), "Right_Leg1": (-261, 306), "Left_Leg3": (-360, 140),
    "Right_leg3": (-140, 360), "Left_Ankle": (-215, 270), "Right_Ankle": (-270, 215), "Left_Foot": (-60, 80),
    "Right_Foot": (-80, 60),
}
MARGIN_DEG = 5.0

# §4 masses (kg) and, for a few links, CoM (m) and inertia (Ixx Iyy Izz Ixy Ixz Iyz, kg m^2).
MASSES = {"torso": 0.52, "Head": 0.09, "Left_Hip": 0.01, "Left_Leg1": 0.096, "Left_Leg3": 0.17,
          "Left_Ankle": 0.012,
          "Left_Foot": 0.09, "Left_Shoulder": 0.01, "Left_Arm1": 0.059, "Left_Hand": 0.06, "Right_Hip": 0.01,
          "Right_Leg1": 0.096, "Right_leg3": 0.17, "Right_Ankle": 0.012, "Right_Foot": 0.09,
          "Right_Shoulder": 0.01, "Right_Arm1": 0.059, "Right_Hand": 0.06}
INERTIAS = {
    "torso": ((0.002944, 0, 0.038),
              (0.000973016, 0.000994242, 0.00088622, -1.50411e-07, 0.000138619, -1.94996e-07)),
    "Left_Leg3": ((0.007016, 0.00834, -0.03388),
                  (0.000130058, 0.000143687, 5.31506e-05, 7.48218e-07, -1.76766e-06, 1.35974e-06)),
    "Right_Hand": ((-0.005629, -0.000675, -0.017378),
                   (2.03338e-05, 2.39518e-05, 9.66407e-06, 9.85891e-08, -1.31239e-06, -1.0281e-06)),
}
BOXES_PER_LINK = {"torso": 6, "Head": 1, "Hip": 6, "Leg1": 4, "Leg3": 1, "leg3": 1, "Ankle": 5, "Foot": 2,
                  "Shoulder": 3, "Arm1": 4, "Hand": 5}


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return robots.load("khr2hv").model()


@pytest.fixture(scope="module")
def home(model: mujoco.MjModel) -> mujoco.MjData:
    d = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, d, model.key("home").id)
    mujoco.mj_forward(model, d)
    return d


def test_spec_loads_with_sheet_joint_order() -> None:
    spec = robots.load("khr2hv")
    assert spec.joint_names == tuple(j for j, *_ in SHEET)
    assert spec.actuator_names == spec.joint_names
    assert spec.dof == 17
    assert spec.max_velocity_rad_s == pytest.approx(7.48)
    np.testing.assert_array_equal(spec.torque_limit_nm, 2.0)
    np.testing.assert_array_equal(spec.home_rad, 0.0)
    assert spec.mass_kg == pytest.approx(1.624, abs=1e-9)


@pytest.mark.parametrize(("joint", "parent", "axis", "anchor"), SHEET, ids=[s[0] for s in SHEET])
def test_joint_axis_anchor_and_nesting(model: mujoco.MjModel, joint: str, parent: str,
                                       axis: tuple[float, ...], anchor: tuple[float, ...]) -> None:
    j = model.joint(joint)
    body = model.body(int(j.bodyid[0]))
    assert body.name == joint  # each body is named after the joint that moves it
    assert model.body(int(body.parentid[0])).name == parent
    np.testing.assert_allclose(j.axis, axis)
    np.testing.assert_allclose(j.pos, 0.0)
    np.testing.assert_allclose(body.pos, anchor)
    np.testing.assert_allclose(body.quat, (1, 0, 0, 0))


def test_joint_positions_at_zero_pose(model: mujoco.MjModel, home: mujoco.MjData) -> None:
    torso = home.body("torso").xpos
    rel = {model.joint(j).name: home.xanchor[model.joint(j).id] - torso for j, *_ in SHEET}
    np.testing.assert_allclose(rel["Left_Foot"], (0, 0.023, -0.1925), atol=1e-9)
    np.testing.assert_allclose(rel["Right_Ankle"], (0.0064, -0.023, -0.1483), atol=1e-9)
    np.testing.assert_allclose(rel["Left_Hand"], (0, 0.0823, 0.0207), atol=1e-9)


def test_joint_ranges_are_observed_plus_margin(model: mujoco.MjModel) -> None:
    for joint, (lo, hi) in OBSERVED_RAW.items():
        rng = np.degrees(model.joint(joint).range)
        np.testing.assert_allclose(rng, (lo * 90 / 256 - MARGIN_DEG, hi * 90 / 256 + MARGIN_DEG), atol=1e-4,
                                   err_msg=joint)
    assert np.degrees(model.joint("Head").range[1]) == pytest.approx(63.28125 + MARGIN_DEG, abs=1e-4)


@pytest.mark.parametrize("path", sorted(KONDO_DIR.glob("2HV*.RCB")), ids=lambda p: p.stem)
def test_every_kondo_motion_fits_the_joint_ranges(path: Path) -> None:
    load_trajectory(path).validate(robots.load("khr2hv"), where=path.name)


def test_masses_and_full_inertias(model: mujoco.MjModel) -> None:
    for body, mass in MASSES.items():
        assert model.body(body).mass[0] == pytest.approx(mass), body
    spec = mujoco.MjSpec.from_file(str(robots.scene_path("khr2hv")))
    for body, (com, inertia) in INERTIAS.items():
        b = spec.body(body)
        np.testing.assert_allclose(b.ipos, com, err_msg=body)
        np.testing.assert_allclose(b.fullinertia, inertia, err_msg=body)


def test_collision_boxes(model: mujoco.MjModel) -> None:
    robot_geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0]
    assert all(model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX for g in robot_geoms)
    per_body: dict[str, int] = {}
    for g in robot_geoms:
        name = model.body(int(model.geom_bodyid[g])).name
        per_body[name] = per_body.get(name, 0) + 1
    for body, n in per_body.items():
        assert n == BOXES_PER_LINK[body.split("_")[-1]], body
    assert len(robot_geoms) == 67
    # the rotated hand box (Webots Pose rotation -0.362875 0.362875 0.85828 1.72303 on the left)
    rotated = [g for g in robot_geoms if not np.allclose(model.geom_quat[g], (1, 0, 0, 0))]
    assert sorted(model.body(int(model.geom_bodyid[g])).name for g in rotated) == ["Left_Hand", "Right_Hand"]
    # Webots box sizes are full extents: the sole is 0.1 x 0.061 x 0.007811 m
    np.testing.assert_allclose(model.geom("left_sole").size, (0.05, 0.0305, 0.0039055))
    np.testing.assert_allclose(model.geom("right_sole").pos, (0.0128, -0.01, -0.0125))


def test_robot_collides_with_the_floor_only(model: mujoco.MjModel) -> None:
    floor = model.geom("floor").id
    robot = [g for g in range(model.ngeom) if g != floor]
    for g in robot:
        assert model.geom_contype[g] & model.geom_conaffinity[floor], "robot geoms must touch the floor"
    for a in robot:
        for b in robot:
            assert not (model.geom_contype[a] & model.geom_conaffinity[b]), "no self-collision"
    assert model.geom_priority[floor] > 0
    np.testing.assert_allclose(model.geom_friction[floor], (0.995, 0.005, 0.0001))


def test_home_keyframe_stands_on_the_floor(model: mujoco.MjModel, home: mujoco.MjData) -> None:
    for sole in ("left_sole", "right_sole"):
        g = model.geom(sole).id
        bottom = home.geom_xpos[g][2] - model.geom_size[g][2]
        assert 0.0 <= bottom < 0.5e-3, sole
    head = home.site("head").xpos[2]
    assert head == pytest.approx(0.2089 + 0.1385, abs=1e-3)
    assert home.sensordata[model.sensor_adr[model.sensor("head_pos").id] + 2] == pytest.approx(head)


def test_actuators_are_servos(model: mujoco.MjModel) -> None:
    for a in range(model.nu):
        j = int(model.actuator_trnid[a, 0])
        assert model.actuator(a).name == model.joint(j).name
        np.testing.assert_allclose(model.actuator_forcerange[a], (-2, 2))
        np.testing.assert_allclose(model.actuator_ctrlrange[a], model.jnt_range[j])
        kp = model.actuator_gainprm[a, 0]
        assert kp > 0 and model.actuator_biasprm[a, 1] == -kp and model.actuator_biasprm[a, 2] < 0
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.timestep == pytest.approx(0.002)
