"""The HOAP-2 MJCF model against its fact sheet (../shared/reference/HOAP2.md §1-§4, §6)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

import robots

# HOAP2.md §3, in the sheet's table order: axis, joint position in the torso frame at zero pose (m),
# range (rad).
SHEET: dict[str, tuple[tuple[float, float, float], tuple[float, float, float], tuple[float, float]]] = {
    "body_joint_1": ((0, -1, 0), (0, 0, 0), (-0.017453, 1.5708)),
    "lleg_joint_1": ((0, 0, 1), (-0.034, 0.039, -0.055), (-0.541052, 1.58825)),
    "lleg_joint_3": ((0, 1, 0), (-0.034, 0.039, -0.055), (-1.43117, 1.23918)),
    "lleg_joint_2": ((1, 0, 0), (-0.034, 0.039, -0.055), (-0.36652, 0.541052)),
    "lleg_joint_4": ((0, 1, 0), (-0.034, 0.039, -0.155), (-0.017453, 2.26893)),
    "lleg_joint_5": ((0, 1, 0), (-0.034, 0.039, -0.255), (-1.06465, 1.06465)),
    "lleg_joint_6": ((1, 0, 0), (-0.034, 0.039, -0.255), (-0.43633, 0.43633)),
    "rleg_joint_1": ((0, 0, 1), (-0.034, -0.039, -0.055), (-1.58825, 0.541052)),
    "rleg_joint_3": ((0, 1, 0), (-0.034, -0.039, -0.055), (-1.43117, 1.23918)),
    "rleg_joint_2": ((1, 0, 0), (-0.034, -0.039, -0.055), (-0.541052, 0.36652)),
    "rleg_joint_4": ((0, 1, 0), (-0.034, -0.039, -0.155), (-0.017453, 2.26893)),
    "rleg_joint_5": ((0, 1, 0), (-0.034, -0.039, -0.255), (-1.06465, 1.06465)),
    "rleg_joint_6": ((1, 0, 0), (-0.034, -0.039, -0.255), (-0.43633, 0.43633)),
    "larm_joint_1": ((0, 1, 0), (-0.034, 0.0995, 0.09), (-1.5882, 2.6354)),
    "larm_joint_2": ((0, 0, 1), (-0.034, 0.0995, 0.09), (-0.0175, 1.6755)),
    "larm_joint_3": ((1, 0, 0), (-0.034, 0.0995, 0.09), (-1.5882, 1.5882)),
    "larm_joint_4": ((0, 1, 0), (0.067, 0.0995, 0.09), (-2.0071, 0.01745)),
    "larm_joint_5": ((1, 0, 0), (0.167, 0.0995, 0.09), (-1.0472, 1.0472)),
    "rarm_joint_1": ((0, 1, 0), (-0.034, -0.0995, 0.09), (-1.5882, 2.6354)),
    "rarm_joint_2": ((0, 0, 1), (-0.034, -0.0995, 0.09), (-1.6755, 0.0175)),
    "rarm_joint_3": ((1, 0, 0), (-0.034, -0.0995, 0.09), (-1.5882, 1.5882)),
    "rarm_joint_4": ((0, 1, 0), (0.067, -0.0995, 0.09), (-2.0071, 0.01745)),
    "rarm_joint_5": ((1, 0, 0), (0.167, -0.0995, 0.09), (-1.0472, 1.0472)),
    "head_joint_1": ((0, 0, 1), (-0.034, 0, 0.09), (-1.0472, 1.0472)),
    "head_joint_2": ((0, 1, 0), (-0.026, 0, 0.171), (-0.2618, 1.0472)),
}

# Parent joint of each hinge (the sheet's nesting; None: the torso).
PARENT: dict[str, str | None] = {
    "body_joint_1": None,
    **{f"{s}leg_joint_1": "body_joint_1" for s in "lr"},
    **{f"{s}leg_joint_3": f"{s}leg_joint_1" for s in "lr"},
    **{f"{s}leg_joint_2": f"{s}leg_joint_3" for s in "lr"},
    **{f"{s}leg_joint_4": f"{s}leg_joint_2" for s in "lr"},
    **{f"{s}leg_joint_5": f"{s}leg_joint_4" for s in "lr"},
    **{f"{s}leg_joint_6": f"{s}leg_joint_5" for s in "lr"},
    **{f"{s}arm_joint_1": None for s in "lr"},
    **{f"{s}arm_joint_{k}": f"{s}arm_joint_{k - 1}" for s in "lr" for k in range(2, 6)},
    "head_joint_1": None,
    "head_joint_2": "head_joint_1",
}


@pytest.fixture(scope="module")
def spec() -> robots.RobotSpec:
    return robots.load("hoap2")


@pytest.fixture(scope="module")
def model(spec: robots.RobotSpec) -> mujoco.MjModel:
    return spec.model()


def _at(model: mujoco.MjModel, qpos: np.ndarray) -> mujoco.MjData:
    d = mujoco.MjData(model)
    d.qpos[:] = qpos
    mujoco.mj_forward(model, d)
    return d


def _zero_pose(model: mujoco.MjModel) -> mujoco.MjData:
    """All hinges at 0, torso origin at the world origin, upright."""
    q = np.zeros(model.nq)
    q[3] = 1.0
    return _at(model, q)


def test_joint_table_is_the_sheets(spec: robots.RobotSpec, model: mujoco.MjModel) -> None:
    assert spec.joint_names == tuple(SHEET)  # model order = the sheet's table order (1, 3, 2 in the legs)
    assert spec.actuator_names == spec.joint_names
    d = _zero_pose(model)
    for name, (axis, anchor, (lo, hi)) in SHEET.items():
        j = model.joint(name).id
        np.testing.assert_allclose(d.xaxis[j], axis, atol=1e-9, err_msg=name)
        np.testing.assert_allclose(d.xanchor[j], anchor, atol=1e-9, err_msg=name)
        assert (spec.lower_rad[spec.index(name)], spec.upper_rad[spec.index(name)]) == (lo, hi), name


def test_nesting_is_the_sheets(model: mujoco.MjModel) -> None:
    for name, parent in PARENT.items():
        body = model.jnt_bodyid[model.joint(name).id]
        b = model.body_parentid[body]
        while model.body_jntnum[b] == 0 and b > 0:  # walk up through welded bodies
            b = model.body_parentid[b]
        joint = model.body_jntadr[b]
        found = None if model.jnt_type[joint] == mujoco.mjtJoint.mjJNT_FREE else model.joint(joint).name
        assert found == parent, name


def test_servos(spec: robots.RobotSpec, model: mujoco.MjModel) -> None:
    assert np.all(spec.torque_limit_nm == 9.0)
    assert np.all(model.actuator_forcerange[:, 0] == -9.0) and np.all(model.actuator_forcelimited)
    assert spec.max_velocity_rad_s == 5.0
    np.testing.assert_array_equal(model.actuator_gainprm[:, 0], 100.0)  # kp, N·m/rad
    np.testing.assert_array_equal(model.actuator_biasprm[:, 1], -100.0)
    np.testing.assert_array_equal(model.actuator_biasprm[:, 2], -2.0)  # kv, N·m·s/rad
    hinge_dofs = spec.dof_adr
    np.testing.assert_array_equal(model.dof_armature[hinge_dofs], 0.01)
    np.testing.assert_array_equal(model.dof_damping[hinge_dofs], 0.05)
    np.testing.assert_allclose(model.actuator_ctrlrange, np.c_[spec.lower_rad, spec.upper_rad], atol=1e-12)


def _group_mass(model: mujoco.MjModel, root: str) -> float:
    b0 = model.body(root).id
    return float(sum(model.body_mass[b] for b in range(model.nbody)
                     if b == b0 or _descends(model, b, b0)))


def _descends(model: mujoco.MjModel, b: int, ancestor: int) -> bool:
    while b > 0:
        b = model.body_parentid[b]
        if b == ancestor:
            return True
    return False


def test_masses_are_the_sheets(spec: robots.RobotSpec, model: mujoco.MjModel) -> None:
    assert spec.mass_kg == pytest.approx(7.1599, abs=1e-4)  # §1: sum of the 28 Webots Physics nodes
    assert spec.mass_kg == pytest.approx(7.0, rel=0.03)  # published
    legs = _group_mass(model, "left_hip_yaw") + _group_mass(model, "right_hip_yaw")
    arms = _group_mass(model, "left_shoulder_pitch") + _group_mass(model, "right_shoulder_pitch")
    assert legs == pytest.approx(2.5287, abs=1e-4)
    assert arms == pytest.approx(1.6694, abs=1e-4)
    assert _group_mass(model, "neck") == pytest.approx(0.0879, abs=1e-4)
    assert model.body("torso").mass[0] == pytest.approx(2.37622)
    assert model.body("pelvis").mass[0] == pytest.approx(0.49768)
    # full inertias as given: the torso's off-diagonal terms survive compilation
    i = model.body("torso").id
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.body_iquat[i])
    r = rot.reshape(3, 3)
    full = r @ np.diag(model.body_inertia[i]) @ r.T
    np.testing.assert_allclose(full[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]],
                               [0.008602, 0.011272, 0.009781, -0.000016, 0.000478, -0.000003], atol=1e-9)
    assert np.all(model.body_inertia[1:] > 0)


def test_zero_pose_height_and_arms(model: mujoco.MjModel) -> None:
    d = _zero_pose(model)
    head_top = d.site("head").xpos[2]
    sole_bottom = min(_box_corners(model, d, g)[:, 2].min() for g in ("left_sole", "right_sole"))
    assert head_top == pytest.approx(0.202, abs=1e-4)
    assert sole_bottom == pytest.approx(-0.2955, abs=1e-4)
    assert head_top - sole_bottom == pytest.approx(0.4975, abs=2e-4)  # §1; published 0.48-0.50 m
    # arms point forward at zero pose: the hand box ends 0.247 m ahead of the shoulder (§6)
    hand_tip = _box_corners(model, d, "left_hand")[:, 0].max()
    assert hand_tip - (-0.034) == pytest.approx(0.247, abs=1e-3)


def _box_corners(model: mujoco.MjModel, d: mujoco.MjData, geom: str) -> np.ndarray:
    g = model.geom(geom).id
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    rot = d.geom_xmat[g].reshape(3, 3)
    return d.geom_xpos[g] + (signs * model.geom_size[g]) @ rot.T


def test_home_stands_flat_on_the_floor(spec: robots.RobotSpec, model: mujoco.MjModel) -> None:
    d = _at(model, spec.home_qpos)
    for sole in ("left_sole", "right_sole"):
        corners = _box_corners(model, d, sole)
        bottom = np.sort(corners[:, 2])[:4]
        assert np.ptp(bottom) < 2e-4, sole  # flat within 0.2 mm over the 94 mm sole
        assert abs(bottom.mean()) < 1e-4, sole  # on the floor
    w, _, y, _ = spec.home_qpos[3:7]
    assert math.degrees(2 * math.atan2(y, w)) == pytest.approx(2.0, abs=0.1)  # §6: about 2° forward lean
    assert d.site("head").xpos[2] == pytest.approx(0.4849, abs=5e-4)  # §6
    assert 0.48 <= d.site("head").xpos[2] <= 0.50  # published standing height 48-50 cm
    # the centre of mass lies over the soles
    com = d.subtree_com[model.body("torso").id]
    sole = d.geom("left_sole").xpos
    assert abs(com[0] - sole[0]) < 0.01 and abs(com[1]) < 0.005
    # knees bent forward, 34 mm ahead of the hip-ankle line; arms down, hand tips 0.23 m below the shoulders
    hip, knee, ankle = (d.xanchor[model.joint(f"lleg_joint_{k}").id] for k in (3, 4, 5))
    assert knee[0] - (hip[0] + ankle[0]) / 2 == pytest.approx(0.034, abs=0.003)
    shoulder = d.xanchor[model.joint("larm_joint_1").id]
    assert shoulder[2] - _box_corners(model, d, "left_hand")[:, 2].min() == pytest.approx(0.23, abs=0.005)


def test_left_and_right_mirror(spec: robots.RobotSpec, model: mujoco.MjModel) -> None:
    d = _at(model, spec.home_qpos)
    for left in ("left_foot", "left_hand", "left_forearm", "left_shank"):
        lp = d.xpos[model.body(left).id]
        rp = d.xpos[model.body(left.replace("left", "right")).id]
        np.testing.assert_allclose(rp, lp * [1, -1, 1], atol=1e-4, err_msg=left)


def test_collision_only_floor_at_home_and_zero_pose(spec: robots.RobotSpec, model: mujoco.MjModel) -> None:
    """With self-collision on, no pair of robot geoms touches at home or at zero pose: the only overlapping
    pairs (shank and foot boxes) are excluded in the model."""
    floor = model.geom("floor").id
    for qpos in (spec.home_qpos, np.r_[0, 0, 1.0, 1, 0, 0, 0, np.zeros(spec.dof)]):
        d = _at(model, qpos)
        pairs = {(model.geom(c.geom1).name, model.geom(c.geom2).name) for c in d.contact[: d.ncon]}
        assert all(floor in (model.geom(a).id, model.geom(b).id) for a, b in pairs), pairs
    excluded = {tuple(sorted((model.body(int(s >> 16)).name, model.body(int(s & 0xFFFF)).name)))
                for s in model.exclude_signature}
    assert excluded == {("left_foot", "left_shank"), ("right_foot", "right_shank")}
    # the robot does collide with itself elsewhere: legs crossed inward touch each other
    q = spec.home_qpos.copy()
    q[2] = 1.0  # in the air
    q[spec.qpos_adr[spec.index("lleg_joint_2")]] = -0.3
    q[spec.qpos_adr[spec.index("rleg_joint_2")]] = 0.3
    d = _at(model, q)
    pairs = {(model.geom(c.geom1).name, model.geom(c.geom2).name) for c in d.contact[: d.ncon]}
    assert ("left_foot", "right_foot") in pairs and ("left_shank", "right_shank") in pairs, pairs


def test_head_site_and_sensor(spec: robots.RobotSpec, model: mujoco.MjModel) -> None:
    d = _at(model, spec.home_qpos)
    sensor = model.sensor("head_pos")
    assert model.sensor_type[sensor.id] == mujoco.mjtSensor.mjSENS_FRAMEPOS
    assert model.sensor_objid[sensor.id] == model.site("head").id
    adr = model.sensor_adr[sensor.id]
    np.testing.assert_allclose(d.sensordata[adr:adr + 3], d.site("head").xpos)
    head = model.geom("head")
    top = d.geom_xpos[head.id][2] + head.size[0]
    assert d.site("head").xpos[2] == pytest.approx(top, abs=2e-3)  # on top of the head (2° lean)
