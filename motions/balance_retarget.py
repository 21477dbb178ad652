"""Balanced retargeting: the kinematic retarget (:mod:`motions.retarget`) corrected so the student can stand.

The kinematic retarget matches limb directions in the torso frame and knows nothing of the floor. This module
takes its joint angles as the **reference** and solves, frame by frame, a differential inverse kinematics
problem on the student's MuJoCo model with a floating base (``mink``, QP solver ``daqp``;
:mod:`motions.balance_model` holds the model, its limits and the servo compensation):

- **stance feet** (:class:`mink.FrameTask`, high cost) stay where they landed, flat (their home orientation
  turned about the vertical), at their home height: no sliding;
- the **swing foot** goes where the reference puts it relative to the stance foot, but not lower than
  :data:`CLEARANCE_FRACTION` of the leg length above its home height;
- the **centre of mass** (:class:`mink.ComTask`, horizontal only) follows a path planned for the whole
  motion first: the ZMP wanted at each frame is the reference's CoM moved onto the support polygon (the
  convex hull of the stance soles) shrunk by a margin — inside it, the reference's own CoM, so balance costs
  nothing where none is needed — and the CoM path is the one whose cart-table ZMP is that
  (:func:`com_for_zmp`, one linear solve: the offline form of preview control);
- a **posture task** towards the reference angles takes the rest (every hinge weighted alike, so the hips,
  ankles and trunk move as little as the feet and the CoM allow);
- **limits**: joint ranges, servo speed (over the frame period) and collisions: none between the legs or an
  arm and the trunk, nor between a foot and its own leg where the simulator collides them.

Which feet are on the floor comes from the reference: with one stance foot (the *anchor*) pinned, the other
foot lifts when the reference raises it more than :data:`LIFT_FRACTION` of the leg length and lands when it
comes back within :data:`LAND_FRACTION`; if it goes below the floor by the lift height, the anchor is the
foot that lifts.

The servo targets written are the balanced pose plus the **servo compensation** of
:mod:`motions.balance_model` (static load and damping over the servo's stiffness), capped to the joint
ranges and the servo speed. Everything is deterministic (no random numbers; same input, same machine, same
bits).

**Froude time scaling**: between robots of different size the motion's duration is scaled by
``sqrt(student leg length / teacher leg length)`` (dynamic similarity), on by default when the student's legs
are longer; the output then has more frames at the same rate (:func:`motions.balance_model.froude_scale`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mink
import mujoco
import numpy as np

import robots
from motions.balance_model import (
    MARGIN_FRACTION,
    SPEED_FRACTION,
    StudentModel,
    compliance_offsets,
    damping_lead,
    froude_scale,
    pose_of,
    resample_time,
)
from motions.motion import Motion
from motions.retarget import RetargetReport, retarget
from motions.support import Polygon, hull

__all__ = ["BalanceReport", "BalancedPoses", "balanced_poses", "balanced_retarget", "com_for_zmp",
           "source_contacts"]

SOLVER = "daqp"
ITERATIONS = 4
"""Differential IK steps per frame (each over a quarter of the frame period)."""
LIFT_FRACTION, LAND_FRACTION = 0.02, 0.01
"""A foot lifts / lands when the reference raises it above / brings it within this fraction of the leg
length of the floor."""
CLEARANCE_FRACTION = 0.01
LIFT_BLEND_S = 0.25
"""A lifted foot's target starts where the foot stood and blends linearly into the reference's swing over
this time (s): the reference, pinned to the other foot from that frame on, may put it centimetres away."""
"""Lowest height of a swing foot above its home height, as a fraction of the leg length."""
CONTACTS = ("reference", "source")
"""Where :func:`balanced_retarget` takes which feet are on the floor from: the reference's foot heights on
the student (default), or the source motion on its own robot (:func:`source_contacts`: the student's other
proportions can leave a foot the source puts down centimetres up, or push it through the floor)."""
FOOT_COST, COM_COST, POSTURE_COST, HELD_COST = (1e4, 3e3), 100.0, 1.0, 1e3
"""Task costs: foot (position per m, orientation per rad), CoM (per m), posture (per rad), joints not
retargeted (held at home, per rad)."""


@dataclass(frozen=True)
class BalanceReport:
    """What the balance correction did.

    ``correction_rms_deg`` per output joint: RMS over frames of (balanced pose − kinematic) angle (deg);
    ``compensation_rms_deg``: RMS of (servo target written − balanced pose) (deg, :func:`compliance_offsets`
    and the damping lead); ``com_moved_frames``: frames whose ZMP target differs from the reference's CoM
    (it left the margin); ``single_support_frames``: frames with one foot on the floor; ``time_scale``: the
    Froude factor applied (1.0: none); ``kinematic``: the kinematic retarget's report.
    """

    correction_rms_deg: dict[str, float]
    compensation_rms_deg: dict[str, float]
    com_moved_frames: int
    single_support_frames: int
    time_scale: float
    kinematic: RetargetReport

    @property
    def overall_rms_deg(self) -> float:
        """RMS over joints of :attr:`correction_rms_deg` (deg)."""
        return _overall(self.correction_rms_deg)

    @property
    def compensation_overall_rms_deg(self) -> float:
        """RMS over joints of :attr:`compensation_rms_deg` (deg)."""
        return _overall(self.compensation_rms_deg)


def _overall(per_joint: dict[str, float]) -> float:
    v = np.array(list(per_joint.values()))
    return float(np.sqrt(np.mean(v**2))) if v.size else 0.0


# ---------------------------------------------------------------------------------------------- frames
def _yaw(r: np.ndarray) -> float:
    return math.atan2(r[1, 0], r[0, 0])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _se3(r: np.ndarray, p: np.ndarray) -> mink.SE3:
    return mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(r), p)


@dataclass
class _Stance:
    """Which feet are on the floor and where (rotation, position of each stance foot body)."""

    on: list[bool]
    anchor: int
    poses: list[tuple[np.ndarray, np.ndarray]]


def _reference(rb: StudentModel, qpos: np.ndarray, st: _Stance) -> tuple[np.ndarray, list, np.ndarray]:
    """The reference pose with its anchor foot moved onto the anchor's stance pose: base qpos ``(nq,)``,
    both feet's world poses and the CoM ``(3,)``."""
    d = rb.data
    d.qpos[:] = qpos
    mujoco.mj_kinematics(rb.model, d)
    mujoco.mj_comPos(rb.model, d)
    ra, pa = pose_of(d, rb.feet[st.anchor])
    rt, pt = st.poses[st.anchor]
    g_r = rt @ ra.T
    g_p = pt - g_r @ pa
    feet = [(g_r @ r, g_r @ p + g_p) for r, p in (pose_of(d, b) for b in rb.feet)]
    com = g_r @ d.subtree_com[rb.root] + g_p
    out = qpos.copy()
    out[:3] = g_r @ qpos[:3] + g_p
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (g_r @ d.xmat[rb.root].reshape(3, 3)).reshape(-1))
    out[3:7] = quat
    return out, feet, com


def _flat(rb: StudentModel, foot: int, r: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Foot ``foot`` flat on the floor under pose (r, p): its home orientation turned by r's yaw."""
    rh, ph = rb.home_feet[foot]
    yaw = _yaw(r @ rh.T)
    return _rz(yaw) @ rh, np.array([p[0], p[1], ph[2]])


def _update_stance(rb: StudentModel, st: _Stance, feet: list) -> None:
    """Lift or land the non-anchor foot from its reference height above the floor."""
    o = 1 - st.anchor
    h = feet[o][1][2] - rb.home_feet[o][1][2]
    lift, land = LIFT_FRACTION * rb.leg_m, LAND_FRACTION * rb.leg_m
    if st.on[o] and h > lift:
        st.on[o] = False
    elif st.on[o] and h < -lift:
        st.on[st.anchor] = False
        st.anchor = o
    elif not st.on[o] and h < land:
        st.on[o] = True
        st.poses[o] = _flat(rb, o, *feet[o])


def _follow_contacts(rb: StudentModel, st: _Stance, feet: list, on: np.ndarray) -> None:
    """Set the stance to the source's contacts ``on`` ``(2,)`` (left, right): a foot that lands is put flat
    on the floor under the reference's foot; the anchor moves to the other foot when it lifts. A frame with
    neither foot down keeps the stance it had."""
    if not on.any():
        return
    for i in range(2):
        if on[i] and not st.on[i]:
            st.poses[i] = _flat(rb, i, *feet[i])
    st.on = [bool(on[0]), bool(on[1])]
    if not st.on[st.anchor]:
        st.anchor = 1 - st.anchor


def _support(rb: StudentModel, st: _Stance, only: int | None = None) -> Polygon:
    """The support polygon of the stance feet (or of foot ``only``), world xy (m)."""
    feet = [i for i in range(2) if st.on[i] and (only is None or i == only)]
    pts = [(st.poses[i][0] @ rb.soles[i].T).T + st.poses[i][1] for i in feet]
    return hull(np.concatenate(pts)[:, :2])


@dataclass(frozen=True)
class _Plan:
    """Per frame: the reference pose, the stance, the quasi-static CoM target (the ZMP wanted, ``(f, 2)``)
    and the CoM path that puts the ZMP there (``(f, 2)``, m)."""

    refs: list[tuple[np.ndarray, list]]
    stances: list[_Stance]
    zmp: np.ndarray
    com: np.ndarray
    moved: int


def com_for_zmp(zmp: np.ndarray, height_m: float, rate_hz: float, gravity: float = 9.81) -> np.ndarray:
    """The CoM path ``(f, 2)`` whose cart-table ZMP ``c - (h / g) c''`` is ``zmp`` ``(f, 2)`` (m) at every
    frame, with ``c = zmp`` at the first and last frame (second differences over the frame period; one
    linear solve, the offline form of preview control: the CoM moves ahead of a change of support)."""
    n = len(zmp)
    if n < 3:
        return np.asarray(zmp, dtype=float).copy()
    a = height_m / gravity * rate_hz**2
    m = np.zeros((n, n))
    i = np.arange(1, n - 1)
    m[i, i] = 1.0 + 2.0 * a
    m[i, i - 1] = m[i, i + 1] = -a
    m[0, 0] = m[-1, -1] = 1.0
    return np.asarray(np.linalg.solve(m, zmp))


def _stances(rb: StudentModel, kin: Motion, contacts: np.ndarray | None = None
             ) -> tuple[list, list[_Stance], np.ndarray, float]:
    """Per frame from the reference: (reference qpos, feet poses), the stance, the CoM ``(f, 3)`` (m) and
    the mean CoM height above the feet (m). ``contacts`` ``(f, 2)``: which feet are down (left, right),
    e.g. the source's (:func:`source_contacts`); ``None``: from the reference's own foot heights."""
    spec = rb.spec
    idx = spec.indices(kin.joint_names)
    st = _Stance([True, True], 0, list(rb.home_feet))
    ref_q = spec.home_qpos.copy()
    refs, stances, coms, heights = [], [], [], []
    for f in range(kin.frames):
        ref_q[spec.qpos_adr[idx]] = kin.angles_rad[f]
        _, ref_feet, _ = _reference(rb, ref_q, st)
        if contacts is None:
            _update_stance(rb, st, ref_feet)
        else:
            _follow_contacts(rb, st, ref_feet, contacts[f])
        ref, ref_feet, com = _reference(rb, ref_q, st)
        refs.append((ref, ref_feet))
        stances.append(_Stance(list(st.on), st.anchor, list(st.poses)))
        coms.append(com)
        heights.append(com[2] - rb.home_feet[st.anchor][1][2])
    return refs, stances, np.array(coms), float(np.mean(heights))


def _zmp_targets(rb: StudentModel, stances: list[_Stance], coms: np.ndarray) -> np.ndarray:
    """Per frame ``(f, 2)``: the reference CoM moved inside the support polygon shrunk by the margin."""
    return np.array([_support(rb, st).pull_inside(c[:2], rb.margin_m) for st, c in zip(stances, coms,
                                                                                        strict=True)])


def source_contacts(source: Motion) -> np.ndarray | None:
    """Which feet ``(frames, 2)`` (left, right) the source motion puts on the floor on its own robot (the
    lift/land rule of the module docstring, applied to the source's own model, where its feet are where its
    author put them); ``None`` if the source's robot has no two feet to find."""
    spec = robots.load(source.robot)
    try:
        rb = StudentModel(spec, source.joint_names)
    except (KeyError, ValueError):
        return None
    _, stances, _, _ = _stances(rb, source)
    return np.array([st.on for st in stances], dtype=bool)


def _plan(rb: StudentModel, kin: Motion, contacts: np.ndarray | None = None) -> _Plan:
    """Stance feet (from ``contacts`` if given, else from the reference), the ZMP targets and the CoM path
    that realises them."""
    refs, stances, coms, height = _stances(rb, kin, contacts)
    zmp = _zmp_targets(rb, stances, coms)
    com = com_for_zmp(zmp, height, kin.rate_hz)
    moved = int(np.sum(np.linalg.norm(zmp - coms[:, :2], axis=1) > 1e-9))
    return _Plan(refs, stances, zmp, com, moved)


def _track(rb: StudentModel, kin: Motion, plan: _Plan) -> np.ndarray:
    """The IK's full configurations ``(frames, nq)`` (free joint included) following ``plan``."""
    spec, model = rb.spec, rb.model
    cfg = mink.Configuration(model, spec.home_qpos.copy())
    feet = [mink.FrameTask(n, "body", position_cost=FOOT_COST[0], orientation_cost=FOOT_COST[1])
            for n in rb.foot_names]
    com_task = mink.ComTask(cost=np.array([COM_COST, COM_COST, 0.0]))
    cost = np.full(model.nv, POSTURE_COST)
    cost[spec.dof_adr[spec.indices(rb.held)]] = HELD_COST
    posture = mink.PostureTask(model, cost=cost)
    tasks = [*feet, com_task, posture]
    dt = 1.0 / kin.rate_hz / ITERATIONS
    out = np.empty((kin.frames, model.nq))
    blend = max(1, round(LIFT_BLEND_S * kin.rate_hz))
    lifted: list[tuple[int, np.ndarray]] = [(0, np.zeros(3))] * 2  # (lift frame, offset m) per foot
    for f in range(kin.frames):
        st, (ref, ref_feet) = plan.stances[f], plan.refs[f]
        for i, task in enumerate(feet):
            if st.on[i]:
                task.set_target(_se3(*st.poses[i]))
                continue
            r, p = ref_feet[i]
            if f > 0 and plan.stances[f - 1].on[i]:
                lifted[i] = (f, plan.stances[f - 1].poses[i][1] - p)
            f0, offset = lifted[i]
            p = p + offset * max(0.0, 1.0 - (f - f0) / blend)
            floor = rb.home_feet[i][1][2] + CLEARANCE_FRACTION * rb.leg_m
            task.set_target(_se3(r, np.array([p[0], p[1], max(p[2], floor)])))
        com_task.set_target(np.array([plan.com[f, 0], plan.com[f, 1], 0.0]))
        posture.set_target(ref)
        for _ in range(ITERATIONS):
            v = mink.solve_ik(cfg, tasks, dt, SOLVER, damping=1e-6, limits=rb.limits)
            cfg.integrate_inplace(v, dt)
        out[f] = cfg.q
    return out


def _rate_limit(angles: np.ndarray, step: float) -> np.ndarray:
    """``angles`` ``(frames, n)`` with every frame-to-frame change capped to ``step`` (rad)."""
    out = angles.copy()
    for f in range(1, len(out)):
        out[f] = out[f - 1] + np.clip(out[f] - out[f - 1], -step, step)
    return out


@dataclass(frozen=True)
class BalancedPoses:
    """The solver's result for one motion: ``qpos`` ``(frames, nq)`` the balanced poses (free joint
    included: where the model stands, m and quaternion), ``on`` ``(frames, 2)`` whether the left and right
    foot are stance feet, ``pose_rad`` ``(frames, n)`` the posed joint angles of the motion's joints and
    ``targets_rad`` ``(frames, n)`` the servo targets written (the pose plus the servo compensation, capped
    to the joint ranges and the servo speed), ``zmp`` ``(frames, 2)`` the planned ZMP and ``com_path``
    ``(frames, 2)`` the CoM path planned for it (world xy, m)."""

    qpos: np.ndarray
    on: np.ndarray
    pose_rad: np.ndarray
    targets_rad: np.ndarray
    com_moved_frames: int
    zmp: np.ndarray
    com_path: np.ndarray


def balanced_poses(kin: Motion, compensate: bool = True, contacts: np.ndarray | None = None
                   ) -> BalancedPoses:
    """Solve the balanced poses of the kinematic retarget ``kin`` (on its robot); ``compensate``: add the
    servo compensation (:func:`compliance_offsets`, the damping lead) to the targets; ``contacts``
    ``(frames, 2)``: which feet are down (the source's, :func:`source_contacts`), else from ``kin``."""
    spec = robots.load(kin.robot)
    rb = StudentModel(spec, kin.joint_names)
    idx = spec.indices(kin.joint_names)
    if contacts is not None and contacts.shape != (kin.frames, 2):
        raise ValueError(f"contacts: expected shape ({kin.frames}, 2), got {contacts.shape}")
    plan = _plan(rb, kin, contacts)
    qpos = _track(rb, kin, plan)
    pose = qpos[:, spec.qpos_adr[idx]].copy()
    out = pose.copy()
    on = np.array([st.on for st in plan.stances], dtype=bool)
    if compensate:
        lead = damping_lead(rb, pose, kin.rate_hz, idx)
        out = pose + compliance_offsets(rb, qpos, on)[:, idx] + lead
    kept = np.isin(np.asarray(kin.joint_names), rb.held)
    pose[:, kept] = out[:, kept] = kin.angles_rad[:, kept]  # exactly the reference, no compensation
    out = np.clip(out, spec.lower_rad[idx], spec.upper_rad[idx])
    out = _rate_limit(out, SPEED_FRACTION * spec.max_velocity_rad_s / kin.rate_hz)
    return BalancedPoses(qpos, on, pose, out, plan.moved, plan.zmp, plan.com)


def _rms_deg(diff_rad: np.ndarray, joints: Sequence[str]) -> dict[str, float]:
    d = np.degrees(diff_rad)
    return {j: round(float(np.sqrt(np.mean(d[:, k] ** 2))), 4) for k, j in enumerate(joints)}


def balanced_retarget(teacher: Motion, student: str = "khr2hv", joints: Sequence[str] | None = None,
                      segments: Sequence[str] | None = None, *, absolute: bool = False,
                      froude: bool | None = None, name: str | None = None, contacts: str = "reference"
                      ) -> tuple[Motion, BalanceReport]:
    """Retarget ``teacher`` onto ``student`` (:func:`motions.retarget.retarget`) and correct it for balance.

    Args:
        teacher, student, joints, segments, absolute, name: as for :func:`motions.retarget.retarget`.
        froude: scale time by :func:`froude_scale`; ``None`` (default): only when the student's legs are
            longer than the teacher's.
        contacts: one of :data:`CONTACTS`: which feet are down from the reference (default) or from the
            source on its own robot.

    Returns:
        the balanced student motion over the kinematic retarget's joints (rad, the teacher's rate; more
        frames when time is scaled) and a :class:`BalanceReport`.
    """
    if contacts not in CONTACTS:
        raise ValueError(f"contacts: expected one of {', '.join(CONTACTS)}, got {contacts!r}")
    kin, krep = retarget(teacher, student, joints=joints, segments=segments, absolute=absolute, name=name)
    spec = robots.load(student)
    scale = froude_scale(teacher.robot, student)
    use = scale > 1.0 if froude is None else froude
    source = teacher
    if use and abs(scale - 1.0) > 1e-12:
        kin = resample_time(kin, scale)
        source = resample_time(teacher, scale)
    else:
        scale = 1.0
    sol = balanced_poses(kin, contacts=source_contacts(source) if contacts == "source" else None)
    single = int(np.sum(~sol.on.all(axis=1)))
    rep = BalanceReport(_rms_deg(sol.pose_rad - kin.angles_rad, kin.joint_names),
                        _rms_deg(sol.targets_rad - sol.pose_rad, kin.joint_names), sol.com_moved_frames,
                        single, scale, krep)
    margin_mm = MARGIN_FRACTION * 1000 * min(float(np.ptp(p[:, 1])) for p in StudentModel.soles_of(spec))
    prov = (f"{kin.provenance}; balanced on {student} (mink differential IK, daqp): stance feet fixed and "
            f"flat, CoM path keeping the ZMP {margin_mm:.1f} mm inside the support polygon, no leg-leg or "
            f"arm-trunk contact, servo speed <= {SPEED_FRACTION:g} x {spec.max_velocity_rad_s:g} rad/s; "
            f"pose correction {rep.overall_rms_deg:.2f} deg RMS over joints, servo compensation "
            f"{rep.compensation_overall_rms_deg:.2f} deg RMS; CoM moved in {sol.com_moved_frames} of "
            f"{kin.frames} frames"
            + (f"; feet's contacts from the source on {teacher.robot}" if contacts == "source" else "")
            + (f"; time scaled x{scale:.3f} (Froude, leg length ratio {scale**2:.3f})" if scale != 1.0
               else ""))
    meta = dict(kin.meta)
    meta.update({"balance_correction_rms_deg": rep.correction_rms_deg,
                 "servo_compensation_rms_deg": rep.compensation_rms_deg,
                 "balance_time_scale": round(scale, 6)})
    motion = kin.with_(angles_rad=sol.targets_rad, provenance=prov, meta=meta)
    return motion.validate(spec), rep
