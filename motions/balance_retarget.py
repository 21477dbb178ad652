"""Balanced retargeting: the kinematic retarget (:mod:`motions.retarget`) corrected so the student can stand.

The kinematic retarget matches limb directions in the torso frame and knows nothing of the floor. This module
takes its joint angles as the **reference** and solves, frame by frame, a differential inverse kinematics
problem on the student's MuJoCo model with a floating base (``mink``, QP solver ``daqp``):

- **stance feet** (:class:`mink.FrameTask`, high cost) stay where they landed, flat (their home orientation
  turned about the vertical), at their home height: no sliding;
- the **swing foot** goes where the reference puts it relative to the stance foot, but not lower than
  :data:`CLEARANCE_FRACTION` of the leg length above its home height;
- the **centre of mass** (:class:`mink.ComTask`, horizontal only) is pulled to the reference's CoM moved
  onto the support polygon shrunk by a margin (the convex hull of the stance soles, quasi-static): inside
  that, the target *is* the reference, so balance costs nothing where none is needed;
- a **posture task** towards the reference angles takes the rest (every hinge weighted alike, so the hips,
  ankles and trunk move as little as the feet and the CoM allow);
- **limits**: joint ranges (:class:`mink.ConfigurationLimit`), servo speed (:class:`mink.VelocityLimit`,
  :data:`SPEED_FRACTION` of the robot's limit, over the frame period), and no contact between the two legs or
  between an arm and the trunk (:class:`mink.CollisionAvoidanceLimit`).

Which feet are on the floor comes from the reference: with one stance foot (the *anchor*) pinned, the other
foot lifts when the reference raises it more than :data:`LIFT_FRACTION` of the leg length and lands when it
comes back within :data:`LAND_FRACTION`; if it goes below the floor by the lift height, the anchor is the
foot that lifts. Everything is deterministic (no random numbers; same input, same machine, same bits).

**Froude time scaling**: between robots of different size the motion's duration is scaled by
``sqrt(student leg length / teacher leg length)`` (dynamic similarity), on by default when the student's legs
are longer; the output then has more frames at the same rate (:func:`froude_scale`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mink
import mujoco
import numpy as np

import robots
from motions.motion import Motion
from motions.retarget import RetargetReport, retarget
from motions.support import Polygon, hull, sole_points, subtree
from robots import RobotSpec
from robots.roles import Roles, roles_of_spec

__all__ = ["BalanceReport", "balanced_retarget", "froude_scale", "leg_length_m", "resample_time"]

SOLVER = "daqp"
ITERATIONS = 4
"""Differential IK steps per frame (each over a quarter of the frame period)."""
SPEED_FRACTION = 0.95
"""Fraction of the robot's servo speed limit the solver may use."""
MARGIN_FRACTION = 0.25
"""Support-polygon margin as a fraction of the narrowest sole's width."""
LIFT_FRACTION, LAND_FRACTION = 0.02, 0.01
"""A foot lifts / lands when the reference raises it above / brings it within this fraction of the leg
length of the floor."""
CLEARANCE_FRACTION = 0.01
"""Lowest height of a swing foot above its home height, as a fraction of the leg length."""
DELAY_LIFTS = True
"""Delay a foot's lift until the planned CoM is over the other foot (the foot stays down meanwhile)."""
COLLISION_GAP_M = 0.002
INTERNAL_GAP_M = 0.002
LEG_TRUNK = False
"""Smallest distance the collision limit keeps between two legs or an arm and the trunk (m)."""
FOOT_COST, COM_COST, POSTURE_COST, HELD_COST = (100.0, 30.0), 100.0, 1.0, 1e3
"""Task costs: foot (position per m, orientation per rad), CoM (per m), posture (per rad), joints not
retargeted (held at home, per rad)."""


@dataclass(frozen=True)
class BalanceReport:
    """What the balance correction did.

    ``correction_rms_deg`` per output joint: RMS over frames of (balanced − kinematic) angle (deg);
    ``com_moved_frames``: frames whose CoM target differs from the reference's CoM (it left the margin);
    ``single_support_frames``: frames with one foot on the floor; ``time_scale``: the Froude factor applied
    (1.0: none); ``kinematic``: the kinematic retarget's report.
    """

    correction_rms_deg: dict[str, float]
    com_moved_frames: int
    single_support_frames: int
    time_scale: float
    kinematic: RetargetReport

    @property
    def overall_rms_deg(self) -> float:
        v = np.array(list(self.correction_rms_deg.values()))
        return float(np.sqrt(np.mean(v**2))) if v.size else 0.0


# ---------------------------------------------------------------------------------------------- time
def leg_length_m(spec: RobotSpec) -> float:
    """Mean distance (m) at home from each leg's first hinge to its foot body's origin."""
    model = spec.model()
    data = mujoco.MjData(model)
    data.qpos[:] = spec.home_qpos
    mujoco.mj_kinematics(model, data)
    roles = roles_of_spec(spec)
    lengths = []
    for side in ("left_leg", "right_leg"):
        hip = model.joint(roles.chains[side][0]).id
        foot = model.body(roles.leaves[side]).id
        data_anchor = data.xanchor[hip]
        lengths.append(float(np.linalg.norm(data.xpos[foot] - data_anchor)))
    return float(np.mean(lengths))


def froude_scale(teacher: str, student: str) -> float:
    """The Froude time factor ``sqrt(L_student / L_teacher)`` (leg lengths, :func:`leg_length_m`)."""
    return math.sqrt(leg_length_m(robots.load(student)) / leg_length_m(robots.load(teacher)))


def resample_time(m: Motion, scale: float) -> Motion:
    """``m`` played ``scale`` times slower at the same rate: ``round((frames - 1) * scale) + 1`` frames,
    joint angles linearly interpolated (rad)."""
    frames = round((m.frames - 1) * scale) + 1
    src = np.arange(m.frames, dtype=float)
    at = np.arange(frames, dtype=float) / scale
    cols = [np.interp(at, src, m.angles_rad[:, j]) for j in range(len(m.joint_names))]
    return m.with_(angles_rad=np.stack(cols, axis=1) if cols else np.empty((frames, 0)))


# ---------------------------------------------------------------------------------------------- poses
def _pose(data: mujoco.MjData, body: int) -> tuple[np.ndarray, np.ndarray]:
    return data.xmat[body].reshape(3, 3).copy(), data.xpos[body].copy()


def _yaw(r: np.ndarray) -> float:
    return math.atan2(r[1, 0], r[0, 0])


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _se3(r: np.ndarray, p: np.ndarray) -> mink.SE3:
    return mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(r), p)


class _Robot:
    """The student's model for the IK: feet, soles, collision pairs and limits."""

    def __init__(self, spec: RobotSpec, joints: Sequence[str]) -> None:
        self.spec = spec
        self.model = spec.model()
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = spec.home_qpos
        mujoco.mj_kinematics(self.model, self.data)
        roles = roles_of_spec(spec)
        self.feet = [self.model.body(roles.leaves[s]).id for s in ("left_leg", "right_leg")]
        self.foot_names = [roles.leaves[s] for s in ("left_leg", "right_leg")]
        self.home_feet = [_pose(self.data, b) for b in self.feet]
        self.soles = [sole_points(self.model, self.data, b) for b in self.feet]
        # the collision limit only checks geoms whose contype/conaffinity would collide; some models mark
        # their robot geoms as non-colliding with each other (KHR-2HV), so this IK copy lets them all
        self._sim_type = self.model.geom_contype.copy(), self.model.geom_conaffinity.copy()
        colliding = (self.model.geom_contype > 0) | (self.model.geom_conaffinity > 0)
        self.model.geom_conaffinity[colliding] = 1
        self.model.geom_contype[colliding] = 1
        widths = [float(np.ptp(p[:, 1])) for p in self.soles]
        self.margin_m = MARGIN_FRACTION * min(widths)
        self.leg_m = leg_length_m(spec)
        self.root = int(self.model.body_rootid[self.feet[0]])
        self.held = [j for j in spec.joint_names if j not in set(joints)]
        self.limits = self._limits(roles)

    def _subtree_geoms(self, joints: Sequence[str]) -> list[int]:
        bodies = {int(self.model.jnt_bodyid[self.model.joint(j).id]) for j in joints}
        out = []
        for g in range(self.model.ngeom):
            b = int(self.model.geom_bodyid[g])
            while b > 0 and b not in bodies:
                b = int(self.model.body_parentid[b])
            if b in bodies:
                out.append(g)
        return out

    def _simulated(self, a: int, b: int) -> bool:
        """Whether the simulator would make contact between geoms ``a`` and ``b`` (their own contype and
        conaffinity, the model's excluded body pairs)."""
        ct, ca = self._sim_type
        if not (ct[a] & ca[b] or ct[b] & ca[a]):
            return False
        ba, bb = int(self.model.geom_bodyid[a]), int(self.model.geom_bodyid[b])
        signatures = {int(x) for x in self.model.exclude_signature}
        return ((min(ba, bb) << 16) + max(ba, bb)) not in signatures

    def _home_distance(self, a: int, b: int) -> float:
        return float(mujoco.mj_geomDistance(self.model, self.data, a, b, 1.0, np.zeros(6)))

    def _limits(self, roles: Roles) -> list[mink.Limit]:
        """Joint ranges, servo speed, and two collision limits: every leg-leg and arm-trunk pair
        (:data:`COLLISION_GAP_M`), and the pairs the simulator itself collides between a foot and the rest
        of its leg and between a leg and the trunk (:data:`INTERNAL_GAP_M`; a pair closer than that at
        home is left out: the model's own home pose is not a collision to avoid)."""
        chains = roles.chains
        left, right = self._subtree_geoms(chains["left_leg"]), self._subtree_geoms(chains["right_leg"])
        limbs = {g for c in chains.values() for g in self._subtree_geoms(c)}
        torso = [g for g in range(self.model.ngeom)
                 if g not in limbs and self.model.geom_bodyid[g] != 0]
        pairs: list[tuple[list[int], list[int]]] = [(left, right)]
        for arm in ("left_arm", "right_arm"):
            # the arm's outer geoms (not its shoulder, which is mounted on the trunk)
            outer = self._subtree_geoms(chains[arm][1:]) if len(chains[arm]) > 1 else []
            if outer and torso:
                pairs.append((outer, torso))
        internal: list[tuple[int, int]] = []
        for leg, geoms in (("left_leg", left), ("right_leg", right)):
            # a foot into its own shank, a thigh into the trunk: the simulator's contact then fights the
            # servos (hundreds of N in HOAP-2's crouched walk); mink leaves out parent-child body pairs
            foot = subtree(self.model, self.model.body(roles.leaves[leg]).id)
            foot_geoms = [g for g in geoms if int(self.model.geom_bodyid[g]) in foot]
            above = [g for g in geoms if g not in foot_geoms]
            internal += [(a, b) for a in foot_geoms for b in above]
            if LEG_TRUNK:
                internal += [(a, b) for a in geoms for b in torso]
        internal = [(a, b) for a, b in internal
                    if self._simulated(a, b) and self._home_distance(a, b) > INTERNAL_GAP_M]
        vmax = SPEED_FRACTION * self.spec.max_velocity_rad_s
        limits: list[mink.Limit] = [
            mink.ConfigurationLimit(self.model),
            mink.VelocityLimit(self.model, {j: vmax for j in self.spec.joint_names}),
            mink.CollisionAvoidanceLimit(self.model, pairs, minimum_distance_from_collisions=COLLISION_GAP_M,
                                         collision_detection_distance=0.01)]
        if internal:
            limits.append(mink.CollisionAvoidanceLimit(
                self.model, [([a], [b]) for a, b in internal],
                minimum_distance_from_collisions=INTERNAL_GAP_M,
                collision_detection_distance=INTERNAL_GAP_M + 0.01))
        return limits


# ---------------------------------------------------------------------------------------------- frames
@dataclass
class _Stance:
    """Which feet are on the floor and where (rotation, position of each stance foot body)."""

    on: list[bool]
    anchor: int
    poses: list[tuple[np.ndarray, np.ndarray]]


def _reference(rb: _Robot, qpos: np.ndarray, st: _Stance) -> tuple[np.ndarray, list, np.ndarray]:
    """The reference pose with its anchor foot moved onto the anchor's stance pose: base qpos ``(nq,)``,
    both feet's world poses and the CoM ``(3,)``."""
    d = rb.data
    d.qpos[:] = qpos
    mujoco.mj_kinematics(rb.model, d)
    mujoco.mj_comPos(rb.model, d)
    ra, pa = _pose(d, rb.feet[st.anchor])
    rt, pt = st.poses[st.anchor]
    g_r = rt @ ra.T
    g_p = pt - g_r @ pa
    feet = [(g_r @ r, g_r @ p + g_p) for r, p in (_pose(d, b) for b in rb.feet)]
    com = g_r @ d.subtree_com[rb.root] + g_p
    out = qpos.copy()
    out[:3] = g_r @ qpos[:3] + g_p
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, (g_r @ d.xmat[rb.root].reshape(3, 3)).reshape(-1))
    out[3:7] = quat
    return out, feet, com


def _flat(rb: _Robot, foot: int, r: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Foot ``foot`` flat on the floor under pose (r, p): its home orientation turned by r's yaw."""
    rh, ph = rb.home_feet[foot]
    yaw = _yaw(r @ rh.T)
    return _rz(yaw) @ rh, np.array([p[0], p[1], ph[2]])


def _update_stance(rb: _Robot, st: _Stance, feet: list) -> None:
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


def _support(rb: _Robot, st: _Stance, only: int | None = None) -> Polygon:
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


def _stances(rb: _Robot, kin: Motion) -> tuple[list, list[_Stance], np.ndarray, float]:
    """Per frame from the reference: (reference qpos, feet poses), the stance, the CoM ``(f, 3)`` (m) and
    the mean CoM height above the feet (m)."""
    spec = rb.spec
    idx = spec.indices(kin.joint_names)
    st = _Stance([True, True], 0, list(rb.home_feet))
    ref_q = spec.home_qpos.copy()
    refs, stances, coms, heights = [], [], [], []
    for f in range(kin.frames):
        ref_q[spec.qpos_adr[idx]] = kin.angles_rad[f]
        _, ref_feet, _ = _reference(rb, ref_q, st)
        _update_stance(rb, st, ref_feet)
        ref, ref_feet, com = _reference(rb, ref_q, st)
        refs.append((ref, ref_feet))
        stances.append(_Stance(list(st.on), st.anchor, list(st.poses)))
        coms.append(com)
        heights.append(com[2] - rb.home_feet[st.anchor][1][2])
    return refs, stances, np.array(coms), float(np.mean(heights))


def _zmp_targets(rb: _Robot, stances: list[_Stance], coms: np.ndarray) -> np.ndarray:
    """Per frame ``(f, 2)``: the reference CoM moved inside the support polygon shrunk by the margin."""
    return np.array([_support(rb, st).pull_inside(c[:2], rb.margin_m) for st, c in zip(stances, coms,
                                                                                        strict=True)])


def _plan(rb: _Robot, kin: Motion) -> _Plan:
    """Stance feet from the reference, the ZMP targets and the CoM path that realises them; a foot lifts
    only once the planned CoM is over the other foot (its lift is delayed otherwise, the foot kept down)."""
    refs, stances, coms, height = _stances(rb, kin)
    for _ in range(kin.frames if DELAY_LIFTS else 1):
        zmp = _zmp_targets(rb, stances, coms)
        com = com_for_zmp(zmp, height, kin.rate_hz)
        late = next((f for f in range(1, len(stances)) if all(stances[f - 1].on) and not all(stances[f].on)
                     and _support(rb, stances[f]).margin(com[f]) < 0.5 * rb.margin_m), None)
        if late is None or not DELAY_LIFTS:
            break
        st = stances[late]
        stances[late] = _Stance([True, True], st.anchor, list(stances[late - 1].poses))
    moved = int(np.sum(np.linalg.norm(zmp - coms[:, :2], axis=1) > 1e-9))
    return _Plan(refs, stances, zmp, com, moved)


def _track(rb: _Robot, kin: Motion, plan: _Plan) -> np.ndarray:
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
    for f in range(kin.frames):
        st, (ref, ref_feet) = plan.stances[f], plan.refs[f]
        for i, task in enumerate(feet):
            if st.on[i]:
                task.set_target(_se3(*st.poses[i]))
            else:
                r, p = ref_feet[i]
                floor = rb.home_feet[i][1][2] + CLEARANCE_FRACTION * rb.leg_m
                task.set_target(_se3(r, np.array([p[0], p[1], max(p[2], floor)])))
        com_task.set_target(np.array([plan.com[f, 0], plan.com[f, 1], 0.0]))
        posture.set_target(ref)
        for _ in range(ITERATIONS):
            v = mink.solve_ik(cfg, tasks, dt, SOLVER, damping=1e-6, limits=rb.limits)
            cfg.integrate_inplace(v, dt)
        out[f] = cfg.q
    return out


def compliance_offsets(rb: _Robot, qpos: np.ndarray, stances: Sequence[_Stance]) -> np.ndarray:
    """Servo-target offsets ``(frames, dof)`` (rad) that make the model's position servos hold each static
    pose ``qpos`` ``(frames, nq)`` against gravity: the joint torques of static equilibrium with the stance
    feet carrying the weight (the feet's contact wrenches from the free joint's six equations, least norm
    over two feet), divided by each servo's stiffness ``kp`` (N m / rad)."""
    spec, model = rb.spec, rb.model
    d = mujoco.MjData(model)
    kp = model.actuator_gainprm[: spec.dof, 0]
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    out = np.zeros((len(qpos), spec.dof))
    for f, (q, st) in enumerate(zip(qpos, stances, strict=True)):
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(model, d)
        jac = []
        for i, b in enumerate(rb.feet):
            if st.on[i]:
                mujoco.mj_jacBody(model, d, jp, jr, b)
                jac.append(np.vstack([jp, jr]))
        j = np.vstack(jac)  # (6 x stance feet, nv)
        wrench = np.linalg.lstsq(j[:, :6].T, d.qfrc_bias[:6], rcond=None)[0]
        tau = d.qfrc_bias - j.T @ wrench
        out[f] = tau[spec.dof_adr] / kp
    return out


def _damping_lead(rb: _Robot, angles: np.ndarray, rate_hz: float, idx: np.ndarray) -> np.ndarray:
    """Servo-target lead ``(frames, n)`` (rad) that cancels each position servo's damping at the planned
    joint speed: ``kd / kp x dq/dt`` (central differences of ``angles`` ``(frames, n)`` at ``rate_hz``)."""
    model = rb.model
    kp = model.actuator_gainprm[idx, 0]
    kd = -model.actuator_biasprm[idx, 2]
    if len(angles) < 2:
        return np.zeros_like(angles)
    speed = np.gradient(angles, 1.0 / rate_hz, axis=0)
    return np.asarray(speed * (kd / kp))


def _rate_limit(angles: np.ndarray, step: float) -> np.ndarray:
    """``angles`` ``(frames, n)`` with every frame-to-frame change capped to ``step`` (rad)."""
    out = angles.copy()
    for f in range(1, len(out)):
        out[f] = out[f - 1] + np.clip(out[f] - out[f - 1], -step, step)
    return out


def _solve(rb: _Robot, kin: Motion, compliance: bool = True) -> tuple[np.ndarray, int, int]:
    """Balanced joint angles ``(frames, len(kin.joint_names))`` (rad), frames whose CoM was moved and
    frames on one foot."""
    spec = rb.spec
    idx = spec.indices(kin.joint_names)
    plan = _plan(rb, kin)
    qpos = _track(rb, kin, plan)
    out = qpos[:, spec.qpos_adr[idx]]
    if compliance:
        lead = _damping_lead(rb, out, kin.rate_hz, idx)
        out = out + compliance_offsets(rb, qpos, plan.stances)[:, idx] + lead
    out = np.clip(out, spec.lower_rad[idx], spec.upper_rad[idx])
    out = _rate_limit(out, SPEED_FRACTION * spec.max_velocity_rad_s / kin.rate_hz)
    single = sum(1 for st in plan.stances if not all(st.on))
    return out, plan.moved, single


def balanced_retarget(teacher: Motion, student: str = "khr2hv", joints: Sequence[str] | None = None,
                      segments: Sequence[str] | None = None, *, absolute: bool = False,
                      froude: bool | None = None, name: str | None = None) -> tuple[Motion, BalanceReport]:
    """Retarget ``teacher`` onto ``student`` (:func:`motions.retarget.retarget`) and correct it for balance.

    Args:
        teacher, student, joints, segments, absolute, name: as for :func:`motions.retarget.retarget`.
        froude: scale time by :func:`froude_scale`; ``None`` (default): only when the student's legs are
            longer than the teacher's.

    Returns:
        the balanced student motion over the kinematic retarget's joints (rad, the teacher's rate; more
        frames when time is scaled) and a :class:`BalanceReport`.
    """
    kin, krep = retarget(teacher, student, joints=joints, segments=segments, absolute=absolute, name=name)
    spec = robots.load(student)
    scale = froude_scale(teacher.robot, student)
    use = scale > 1.0 if froude is None else froude
    if use and abs(scale - 1.0) > 1e-12:
        kin = resample_time(kin, scale)
    else:
        scale = 1.0
    rb = _Robot(spec, kin.joint_names)
    angles, moved, single = _solve(rb, kin)
    diff = np.degrees(angles - kin.angles_rad)
    rms = {j: round(float(np.sqrt(np.mean(diff[:, k] ** 2))), 4) for k, j in enumerate(kin.joint_names)}
    rep = BalanceReport(rms, moved, single, scale, krep)
    prov = (f"{kin.provenance}; balanced on {student} (mink differential IK, daqp): stance feet fixed and "
            f"flat, CoM kept {rb.margin_m * 1000:.1f} mm inside the support polygon, no leg-leg or "
            f"arm-trunk contact, servo speed <= {SPEED_FRACTION:g} x {spec.max_velocity_rad_s:g} rad/s; "
            f"correction {rep.overall_rms_deg:.2f} deg RMS over joints, CoM moved in {moved} of "
            f"{kin.frames} frames"
            + (f"; time scaled x{scale:.3f} (Froude, leg length ratio {scale**2:.3f})" if scale != 1.0
               else ""))
    meta = dict(kin.meta)
    meta.update({"balance_correction_rms_deg": rms, "balance_time_scale": round(scale, 6)})
    motion = kin.with_(angles_rad=angles, provenance=prov, meta=meta)
    return motion.validate(spec), rep
