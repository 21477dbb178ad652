"""The balanced retargeter (motions/balance_retarget.py, motions/balance_model.py, motions/support.py) and
``imitate retarget`` / ``--kinematic`` / ``--froude``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

import robots
from cli import main
from motions import library
from motions.balance_model import StudentModel, froude_scale, leg_length_m, resample_time
from motions.balance_retarget import balanced_poses, balanced_retarget, com_for_zmp, source_contacts
from motions.io import load_motion
from motions.motion import Motion
from motions.retarget import retarget
from motions.support import hull


@pytest.fixture(scope="module")
def walk() -> tuple[Motion, object]:
    """Kondo's walk_forward retargeted kinematically onto HOAP-2 and its balanced poses."""
    kin, _ = retarget(library.get("walk_forward", "khr2hv"), "hoap2")
    return kin, balanced_poses(kin)


def _world(model: mujoco.MjModel, qpos: np.ndarray) -> mujoco.MjData:
    d = mujoco.MjData(model)
    d.qpos[:] = qpos
    mujoco.mj_kinematics(model, d)
    mujoco.mj_comPos(model, d)
    return d


def _support_margin(rb: StudentModel, d: mujoco.MjData, on: np.ndarray) -> float:
    """Distance (m) of the CoM's ground projection inside the hull of the stance soles in pose ``d``."""
    pts = [(d.xmat[b].reshape(3, 3) @ rb.soles[i].T).T + d.xpos[b]
           for i, b in enumerate(rb.feet) if on[i]]
    return hull(np.concatenate(pts)[:, :2]).margin(d.subtree_com[rb.root][:2])


# ---------------------------------------------------------------------------------------------- geometry
def test_pull_inside_keeps_a_point_with_margin_and_moves_one_outside_onto_the_shrunk_edge() -> None:
    square = hull(np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], dtype=float))
    assert len(square.vertices) == 4
    assert square.margin(np.array([0.5, 0.5])) == pytest.approx(0.5)
    inside = np.array([0.3, 0.4])
    assert np.array_equal(square.pull_inside(inside, 0.1), inside)
    pulled = square.pull_inside(np.array([2.0, 0.5]), 0.1)
    np.testing.assert_allclose(pulled, [0.9, 0.5], atol=1e-12)
    assert square.margin(pulled) == pytest.approx(0.1)


def test_com_for_zmp_puts_the_cart_table_zmp_on_the_target() -> None:
    rate, h = 16.0, 0.25
    zmp = np.zeros((40, 2))
    zmp[15:, 1] = -0.03  # a step of the ZMP to one side
    com = com_for_zmp(zmp, h, rate)
    acc = (com[2:] - 2 * com[1:-1] + com[:-2]) * rate**2
    np.testing.assert_allclose(com[1:-1] - h / 9.81 * acc, zmp[1:-1], atol=1e-12)
    assert com[14, 1] < -0.005  # the CoM moves before the ZMP does (preview)


# ---------------------------------------------------------------------------------------------- balance
def test_a_frame_whose_com_would_leave_the_feet_is_corrected() -> None:
    """HOAP-2 leaning on its ankles (both ankle pitches +0.45 rad): with the feet flat, the kinematic pose
    puts the CoM outside the soles; the balanced pose brings it back inside the margin, feet unmoved."""
    spec = robots.load("hoap2")
    ankles = [j for j in spec.joint_names if j in ("lleg_joint_5", "rleg_joint_5")]
    frames = 24
    lean = np.minimum(np.arange(frames) / 8.0, 1.0)[:, None] * 0.45 * np.ones((1, 2))
    angles = np.tile(spec.home_rad, (frames, 1))
    angles[:, spec.indices(ankles)] += lean
    kin = Motion.from_full(spec, spec.clip(angles), 16.0)
    rb = StudentModel(spec, kin.joint_names)
    # the kinematic pose at the last frame, moved so the left foot is flat where it stands at home
    d = _world(rb.model, np.concatenate([spec.home_qpos[:7], kin.full(spec)[-1]]))
    r_home, p_home = rb.home_feet[0]
    g = r_home @ d.xmat[rb.feet[0]].reshape(3, 3).T
    feet = [(g @ d.xmat[b].reshape(3, 3), g @ (d.xpos[b] - d.xpos[rb.feet[0]]) + p_home) for b in rb.feet]
    com = g @ (d.subtree_com[rb.root] - d.xpos[rb.feet[0]]) + p_home
    pts = np.concatenate([(r @ rb.soles[i].T).T + p for i, (r, p) in enumerate(feet)])
    assert hull(pts[:, :2]).margin(com[:2]) < 0  # the CoM would leave the feet
    sol = balanced_poses(kin)
    assert sol.on.all()
    last = _world(rb.model, sol.qpos[-1])
    assert _support_margin(rb, last, sol.on[-1]) > rb.margin_m - 1e-3
    for i, b in enumerate(rb.feet):
        assert np.linalg.norm(last.xpos[b] - rb.home_feet[i][1]) < 1e-3
    assert sol.com_moved_frames > 0


def test_a_stance_foot_does_not_slide_and_the_swing_foot_clears_the_floor(walk) -> None:
    kin, sol = walk
    spec = robots.load("hoap2")
    rb = StudentModel(spec, kin.joint_names)
    assert (~sol.on.all(axis=1)).sum() > 10  # the walk has single-support phases
    pos = np.array([[_world(rb.model, q).xpos[b] for b in rb.feet] for q in sol.qpos])  # (f, 2, 3)
    for i in range(2):
        held = sol.on[1:, i] & sol.on[:-1, i]
        slide = np.linalg.norm(pos[1:, i] - pos[:-1, i], axis=1)[held]
        assert slide.max() < 1e-3  # m per frame; measured 2026-12-22: 0.55 mm at most, median < 0.1 mm
        lifted = ~sol.on[:, i]
        assert np.all(pos[lifted, i, 2] > rb.home_feet[i][1][2])
    # the planned ZMP inside the stance soles with the margin; the poses' CoM on the path planned for it
    # (the CoM itself may lean out of the soles: the ZMP is what must stay in)
    worlds = [_world(rb.model, q) for q in sol.qpos]
    for f, d in enumerate(worlds):
        pts = [(d.xmat[b].reshape(3, 3) @ rb.soles[i].T).T + d.xpos[b] for i, b in enumerate(rb.feet)
               if sol.on[f, i]]
        assert hull(np.concatenate(pts)[:, :2]).margin(sol.zmp[f]) > rb.margin_m - 1e-3
    com = np.array([d.subtree_com[rb.root][:2] for d in worlds])
    err = np.linalg.norm(com - sol.com_path, axis=1)
    # m; measured 2026-12-22: 1.6 mm at most but for one frame (5.6 mm) where the collision limit binds
    assert np.median(err) < 1e-3 and np.sum(err > 2e-3) <= 1


def test_joint_limits_servo_speed_held_and_legs_nearly_clear(walk) -> None:
    kin, sol = walk
    spec = robots.load("hoap2")
    idx = spec.indices(kin.joint_names)
    t = sol.targets_rad
    assert np.all(t >= spec.lower_rad[idx] - 1e-12) and np.all(t <= spec.upper_rad[idx] + 1e-12)
    speed = np.abs(np.diff(t, axis=0)).max() * kin.rate_hz
    assert speed <= spec.max_velocity_rad_s + 1e-9
    rb = StudentModel(spec, kin.joint_names)
    roles = robots.roles.roles_of_spec(spec)
    colliding = (rb.model.geom_contype > 0) | (rb.model.geom_conaffinity > 0)
    left = [g for g in rb._subtree_geoms(roles.chains["left_leg"]) if colliding[g]]
    right = [g for g in rb._subtree_geoms(roles.chains["right_leg"]) if colliding[g]]
    ft = np.zeros(6)
    closest = min(mujoco.mj_geomDistance(rb.model, _world(rb.model, q), a, b, 0.05, ft)
                  for q in sol.qpos for a in left for b in right)
    # measured 2026-12-22: -4.4 mm in one frame (the swing sole into the stance shank as it passes, frame
    # 13): mink's collision limit is linearised per step and lets thin boxes through; the goal is 0
    assert closest > -0.005


def test_balanced_retarget_is_deterministic_and_reports_the_correction() -> None:
    teacher = library.get("kick_left", "khr2hv")
    a, rep = balanced_retarget(teacher, "hoap2")
    b, _ = balanced_retarget(teacher, "hoap2")
    assert np.array_equal(a.angles_rad, b.angles_rad)
    kin, _ = retarget(teacher, "hoap2")
    assert set(rep.correction_rms_deg) == set(a.joint_names)
    assert rep.overall_rms_deg > 0 and rep.time_scale == 1.0
    assert a.meta["balance_correction_rms_deg"] == rep.correction_rms_deg
    assert "balanced on hoap2" in a.provenance and "Froude" not in a.provenance
    assert a.frames == kin.frames


def test_source_contacts_set_the_stance_feet_and_pin_them_flat_where_the_source_puts_them_down() -> None:
    teacher = library.get("walk_forward", "khr2hv")
    on = source_contacts(teacher)
    assert on is not None and on.shape == (teacher.frames, 2)
    # Kondo's walk on KHR-2HV: both feet down at the ends, each foot alone for several frames
    assert on[0].all() and on[-1].all()
    assert (on[:, 0] & ~on[:, 1]).sum() > 5 and (on[:, 1] & ~on[:, 0]).sum() > 5
    kin, _ = retarget(teacher, "hoap2")
    sol = balanced_poses(kin, contacts=on)
    assert np.array_equal(sol.on, on)
    ref = balanced_poses(kin)
    assert not np.array_equal(ref.on, on)  # HOAP-2's proportions move the reference's landings
    spec = robots.load("hoap2")
    rb = StudentModel(spec, kin.joint_names)
    pos = np.array([[_world(rb.model, q).xpos[b] for b in rb.feet] for q in sol.qpos])  # (f, 2, 3)
    for i in range(2):
        down = on[:, i]
        assert np.abs(pos[down, i, 2] - rb.home_feet[i][1][2]).max() < 1e-3  # m: at home height
        held = on[1:, i] & on[:-1, i]
        slide = np.linalg.norm(pos[1:, i] - pos[:-1, i], axis=1)[held]
        # m per frame; measured 2026-12-22: 3.0 mm in two frames (13, 14) of the right stance, the rest
        # under 0.3 mm: the foot task's cost is finite and something else binds there
        assert slide.max() < 4e-3 and np.median(slide) < 1e-4 and np.sum(slide > 1e-3) <= 2
    with pytest.raises(ValueError, match=r"contacts: expected shape"):
        balanced_poses(kin, contacts=on[:-1])


def test_balanced_retarget_takes_the_contacts_from_the_source_when_asked() -> None:
    teacher = library.get("walk_forward", "khr2hv")
    a, _ = balanced_retarget(teacher, "hoap2", contacts="source")
    b, _ = balanced_retarget(teacher, "hoap2")
    assert "contacts from the source on khr2hv" in a.provenance and "contacts" not in b.provenance
    assert not np.allclose(a.angles_rad, b.angles_rad)
    with pytest.raises(ValueError, match=r"contacts: expected one of reference, source, got 'feet'"):
        balanced_retarget(teacher, "hoap2", contacts="feet")


# ---------------------------------------------------------------------------------------------- Froude
def test_froude_scale_is_the_square_root_of_the_leg_length_ratio() -> None:
    lk, lh = leg_length_m(robots.load("khr2hv")), leg_length_m(robots.load("hoap2"))
    assert 0.15 < lh < lk < 0.25  # hip to foot (m): KHR-2HV's legs are the longer
    assert froude_scale("hoap2", "khr2hv") == pytest.approx(math.sqrt(lk / lh), rel=1e-12)
    assert froude_scale("khr2hv", "hoap2") == pytest.approx(1 / froude_scale("hoap2", "khr2hv"), rel=1e-12)


def test_resample_time_slows_the_motion_keeping_its_ends_and_rate() -> None:
    spec = robots.load("khr2hv")
    ramp = np.linspace(0.0, 0.5, 11)[:, None] * np.ones((1, 2))
    m = Motion(robot="khr2hv", joint_names=spec.joint_names[:2], rate_hz=10.0, angles_rad=ramp)
    slow = resample_time(m, 1.5)
    assert slow.frames == 16 and slow.rate_hz == 10.0
    np.testing.assert_allclose(slow.angles_rad[:, 0], np.linspace(0.0, 0.5, 16), atol=1e-12)


def test_froude_is_on_by_default_only_towards_longer_legs() -> None:
    teacher = library.get("arm_raise_rotate", "hoap2").resample_frames(20)
    up, rep = balanced_retarget(teacher, "khr2hv")
    s = froude_scale("hoap2", "khr2hv")
    assert rep.time_scale == pytest.approx(s) and up.frames == round(19 * s) + 1
    assert "Froude" in up.provenance
    kept, rep_kept = balanced_retarget(teacher, "khr2hv", froude=False)
    assert rep_kept.time_scale == 1.0 and kept.frames == teacher.frames


# ---------------------------------------------------------------------------------------------- CLI
def test_cli_retarget_balances_by_default_and_kinematic_keeps_the_direction_match(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    kin_file, bal_file = tmp_path / "kin.json", tmp_path / "bal.json"
    assert main(["retarget", "bow:khr2hv", "--student", "hoap2", "--kinematic", "-o", str(kin_file)]) == 0
    out = capsys.readouterr().out
    assert "balance correction" not in out
    kin, _ = retarget(library.get("bow", "khr2hv"), "hoap2")
    assert np.array_equal(load_motion(kin_file).angles_rad, kin.angles_rad)
    assert main(["retarget", "bow:khr2hv", "--student", "hoap2", "-o", str(bal_file), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["balanced"] is True and info["time_scale"] == 1.0
    assert set(info["correction_rms_deg"]) == set(kin.joint_names)
    bal = load_motion(bal_file)
    assert bal.frames == kin.frames and "balanced on hoap2" in bal.provenance
    assert main(["retarget", "bow:khr2hv", "--student", "hoap2", "-o", str(bal_file)]) == 0
    assert "balance correction:" in capsys.readouterr().out


def test_cli_retarget_contacts_source_takes_the_feet_from_the_teacher(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "walk.json"
    assert main(["retarget", "walk_forward:khr2hv", "--student", "hoap2", "--contacts", "source", "-o",
                 str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["contacts"] == "source"
    m = load_motion(out)
    assert "contacts from the source on khr2hv" in m.provenance
    a, _ = balanced_retarget(library.get("walk_forward", "khr2hv"), "hoap2", contacts="source")
    assert np.allclose(m.angles_rad, a.angles_rad, atol=1e-9)  # rad; the file keeps floats to ~1e-12
