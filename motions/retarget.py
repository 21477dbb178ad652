"""Kinematic retargeting: a student motion whose limbs point where the teacher's limbs point.

For every frame, both models' forward kinematics give the direction of each limb segment — upper arm,
forearm, thigh, shank, and the foot's forward and up axes — in the robot's **torso frame** (the free
joint's body). The student's joint angles are then solved so that its segments point the same way:
damped least squares (Levenberg–Marquardt) on the direction errors, started from the previous frame's
solution, each step projected onto the joint limits.

**Relative to home** (the default). HOAP-2 stands crouched (knees 40°) with its arms 10° out and its
elbows bent 25°; KHR-2HV stands straight with its arms hanging. Matching absolute directions would put the
student into the teacher's crouch at frame 0. Instead each teacher direction is first turned by the fixed
rotation that takes the teacher's home direction of that segment onto the student's (the smallest such
rotation), so the teacher at home maps to the student at home and every move away from home is copied as a
change of direction, except for a segment whose two home directions are more than :data:`HOME_MISMATCH_DEG`
apart (then its raw direction is matched). ``absolute=True`` matches raw directions.

The segments of every robot are derived from its model (:mod:`robots.segments`, from the roles of
:mod:`robots.roles` with the robot's ``roles.toml`` applied), so any robot with two arms and two legs can be
teacher or student; the paper's pair's hand-typed tables live on in the tests as what the derivation must
reproduce.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

import robots
from motions.motion import Motion, MotionError
from robots import RobotSpec
from robots.roles import RoleError, roles_of_spec
from robots.segments import PARENT, SEGMENT_NAMES, Point, Segment, robot_segments

__all__ = ["HOME_MISMATCH_DEG", "LIMB_CHAINS", "PARENT", "SEGMENT_NAMES", "Kinematics", "Point",
           "RetargetError", "RetargetReport", "Segment", "default_segments", "driving_joints", "retarget"]


LIMB_CHAINS: tuple[str, ...] = ("left_arm", "right_arm", "left_leg", "right_leg")
"""The limbs whose hinges :func:`retarget` solves by default (:mod:`robots.roles`)."""

HOME_MISMATCH_DEG = 45.0
"""A segment whose home directions on teacher and student lie more than this (deg) apart is matched
absolutely even in home-relative mode: the two homes then do not mean the same pose (Robotis OP3's arms held
out sideways at its derived home against KHR-2HV's hanging arms, 90° apart), and turning the teacher's
directions by that rotation would swing a raised arm across the body. The paper's pair is at most 28° apart
(HOAP-2's bent elbows)."""


class RetargetError(MotionError):
    """A retargeting request that cannot be carried out (unknown joint or segment, wrong robot)."""


class Kinematics:
    """Forward kinematics of one robot for segment directions in its torso frame.

    ``directions(q)`` and ``jacobian(q)`` take ``q`` = all hinge angles ``(dof,)`` in the spec's joint order;
    the free joint stays at the home keyframe (the torso frame does not depend on the hinges).
    """

    def __init__(self, spec: RobotSpec, segments: Sequence[str],
                 table: dict[str, Segment] | None = None) -> None:
        self.spec = spec
        self.model = spec.model()
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = spec.home_qpos
        if table is None:
            try:
                table = robot_segments(spec.name)
            except RoleError as e:
                raise RetargetError(f"{spec.name}: no limb segments: {e}") from None
        unknown = [s for s in segments if s not in table]
        if unknown:
            raise RetargetError(f"unknown segment(s) {', '.join(unknown)}; valid: {', '.join(table)}")
        self.segments = tuple(segments)
        ends = [(self._resolve(table[s].start), self._resolve(table[s].end)) for s in segments]
        # every segment end as (body, local point); the Jacobian is taken once per distinct body
        self._body = np.array([b for pair in ends for b, _ in pair], dtype=np.intp)  # (2 * segments,)
        self._local = np.array([p for pair in ends for _, p in pair]).reshape(-1, 3)  # (2 * segments, 3)
        self._bodies = np.unique(self._body)
        self._slot = np.searchsorted(self._bodies, self._body)
        free = [j for j in range(self.model.njnt) if self.model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        self._torso = int(self.model.jnt_bodyid[free[0]]) if free else 0
        self._jacp = np.zeros((3, self.model.nv))
        self._jacr = np.zeros((3, self.model.nv))

    def _resolve(self, p: Point) -> tuple[int, np.ndarray]:
        try:
            body = self.model.body(p.body).id
        except KeyError:
            raise RetargetError(f"{self.spec.name} has no body {p.body!r} (segment table)") from None
        return int(body), np.asarray(p.local_m, dtype=float)

    def _forward(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Forward kinematics at ``q``; the torso's world-to-torso rotation ``(3, 3)`` and every segment end's
        world position ``(2 * segments, 3)``."""
        self.data.qpos[self.spec.qpos_adr] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        xmat = self.data.xmat[self._body].reshape(-1, 3, 3)
        world = self.data.xpos[self._body] + np.einsum("nij,nj->ni", xmat, self._local)
        return self.data.xmat[self._torso].reshape(3, 3).T, world

    def directions(self, q: np.ndarray) -> np.ndarray:
        """``(segments, 3)`` unit directions in the torso frame at joint angles ``q`` (rad)."""
        rt, world = self._forward(q)
        v = (world[1::2] - world[0::2]) @ rt.T
        return np.asarray(v / np.linalg.norm(v, axis=1, keepdims=True))

    def jacobian(self, q: np.ndarray, joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Directions ``(segments, 3)`` and their derivatives ``(segments, 3, len(joints))`` w.r.t. the hinge
        angles at positions ``joints`` of the spec's joint order."""
        rt, world = self._forward(q)
        dofs = self.spec.dof_adr[joints]
        jp = np.empty((len(self._bodies), 3, len(joints)))
        jr = np.empty((len(self._bodies), 3, len(joints)))
        for k, b in enumerate(self._bodies):
            mujoco.mj_jacBody(self.model, self.data, self._jacp, self._jacr, int(b))
            jp[k], jr[k] = self._jacp[:, dofs], self._jacr[:, dofs]
        # a point p on body b moves at  v_b + w_b x (p - x_b):  jacp - [p - x_b]x jacr
        r = world - self.data.xpos[self._body]
        jpt = jp[self._slot] - np.cross(r[:, :, None], jr[self._slot], axis=1)  # (2 * segments, 3, joints)
        v = (world[1::2] - world[0::2]) @ rt.T
        n = np.linalg.norm(v, axis=1)
        d = v / n[:, None]
        dv = np.einsum("ij,njk->nik", rt, jpt[1::2] - jpt[0::2])
        jac = (dv - d[:, :, None] * np.einsum("ni,nik->nk", d, dv)[:, None, :]) / n[:, None, None]
        return d, jac


def _min_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation ``(3, 3)`` taking unit vector ``a`` onto unit vector ``b``."""
    v = np.cross(a, b)
    c = float(a @ b)
    s = float(np.linalg.norm(v))
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        # opposite: turn half a turn about any axis perpendicular to a
        axis = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    k = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + k + k @ k * ((1 - c) / s**2)


def _turning(kin: Kinematics, spec: RobotSpec) -> np.ndarray:
    """``(segments, dof)`` whether each hinge turns each segment (tested at home and at a bent pose, since at
    home a segment may lie along a joint's axis)."""
    idx = np.arange(spec.dof)
    turns = np.zeros((len(kin.segments), spec.dof), dtype=bool)
    for q in (spec.home_rad, spec.clip(spec.home_rad + 0.3)):
        _, jac = kin.jacobian(q, idx)
        turns |= np.abs(jac).max(axis=1) > 1e-9
    return turns


def driving_joints(spec: RobotSpec) -> dict[str, tuple[str, ...]]:
    """For each segment, the joints that turn it relative to the segment it hangs from (its "own" joints:
    shoulder pitch and roll for an upper arm, the elbow for a forearm, the knee for a shank, …)."""
    kin = Kinematics(spec, SEGMENT_NAMES)
    turns = _turning(kin, spec)
    row = {s: i for i, s in enumerate(SEGMENT_NAMES)}
    out = {}
    for s in SEGMENT_NAMES:
        own = turns[row[s]] & ~(turns[row[PARENT[s]]] if s in PARENT else False)
        out[s] = tuple(j for j, o in zip(spec.joint_names, own, strict=True) if o)
    return out


def default_segments(student: RobotSpec, joints: Sequence[str]) -> tuple[str, ...]:
    """The segments whose own joints (:func:`driving_joints`) include one of ``joints``: an animator aims the
    limbs that the chosen joints move, not the ones that merely ride along."""
    chosen = set(joints)
    return tuple(s for s, own in driving_joints(student).items() if chosen & set(own))


@dataclass(frozen=True)
class RetargetReport:
    """How well the student's segments follow the targets: per-frame worst angle error (deg) and the
    iterations the solver took."""

    worst_error_deg: np.ndarray  # (frames,)
    mean_error_deg: np.ndarray  # (frames,)
    iterations: np.ndarray  # (frames,)
    absolute_segments: tuple[str, ...] = ()  # matched absolutely: home directions too far apart


def retarget(teacher: Motion, student: str = "khr2hv", joints: Sequence[str] | None = None,
             segments: Sequence[str] | None = None, *, absolute: bool = False, damping: float = 0.01,
             max_iterations: int = 100, tolerance_rad: float = 1e-10,
             name: str | None = None) -> tuple[Motion, RetargetReport]:
    """Retarget a teacher motion onto the student by matching segment directions, frame by frame.

    Args:
        teacher: the teacher motion (any robot whose roles derive, :mod:`robots.segments`).
        student: the student robot's name (a built-in or an added robot).
        joints: student joints to solve (default: the arms' and legs' hinges, :data:`LIMB_CHAINS`); the
            others stay at home. A waist or pelvis hinge (the ``torso`` limb) is redundant with the hips or
            shoulders and lets the solver wander (Booster T1's waist yaw went to -79° on a walk); name it to
            solve it.
        segments: segments to match (default: every segment that ``joints`` can turn).
        absolute: match raw directions instead of directions relative to home (module docstring).
        damping: the Levenberg–Marquardt damping λ (rad); larger is steadier near singular poses.
        max_iterations, tolerance_rad: per-frame stopping rule (largest joint step below the tolerance).
        name: the result's name (default: the teacher's).

    Returns:
        the student motion over ``joints`` (radians, the teacher's rate and frames, clipped to the limits)
        and a :class:`RetargetReport`.
    """
    ts, ss = robots.load(teacher.robot), robots.load(student)
    teacher.validate(ts)
    if joints is None:
        limbs = roles_of_spec(ss).chains
        ours = {j for limb in LIMB_CHAINS for j in limbs[limb]}
        joints = tuple(j for j in ss.joint_names if j in ours)
    try:
        robots.check_joint_names(ss, joints, "retarget --joints")
    except KeyError as e:
        raise RetargetError(str(e)) from None
    joints = tuple(joints)
    segs = tuple(segments) if segments is not None else default_segments(ss, joints)
    if not segs:
        raise RetargetError(f"joints {', '.join(joints)} turn no limb segment; segments: "
                            f"{', '.join(SEGMENT_NAMES)}")
    kt, ks = Kinematics(ts, segs), Kinematics(ss, segs)
    idx = ss.indices(joints)
    rot = [np.eye(3)] * len(segs)
    far: tuple[str, ...] = ()
    if not absolute:
        home_t, home_s = kt.directions(ts.home_rad), ks.directions(ss.home_rad)
        apart = np.degrees(np.arccos(np.clip(np.sum(home_t * home_s, axis=1), -1.0, 1.0)))
        far = tuple(s for s, a in zip(segs, apart, strict=True) if a > HOME_MISMATCH_DEG)
        rot = [np.eye(3) if s in far else _min_rotation(a, b)
               for s, a, b in zip(segs, home_t, home_s, strict=True)]
    full_t = teacher.full(ts)
    q = ss.home_rad.copy()
    lo, hi = ss.lower_rad[idx], ss.upper_rad[idx]
    out = np.empty((teacher.frames, len(idx)))
    worst = np.empty(teacher.frames)
    mean = np.empty(teacher.frames)
    iters = np.zeros(teacher.frames, dtype=int)
    lam2 = damping**2
    for f in range(teacher.frames):
        target = np.array([r @ d for r, d in zip(rot, kt.directions(full_t[f]), strict=True)])
        for it in range(max_iterations):
            dirs, jac = ks.jacobian(q, idx)
            r = (dirs - target).reshape(-1)
            J = jac.reshape(-1, len(idx))
            step = np.linalg.solve(J.T @ J + lam2 * np.eye(len(idx)), -J.T @ r)
            new = np.clip(q[idx] + step, lo, hi)
            moved = float(np.max(np.abs(new - q[idx])))
            q[idx] = new
            iters[f] = it + 1
            if moved < tolerance_rad:
                break
        dirs = ks.directions(q)
        err = np.degrees(np.arccos(np.clip(np.sum(dirs * target, axis=1), -1.0, 1.0)))
        worst[f], mean[f] = float(err.max()), float(err.mean())
        out[f] = q[idx]
    motion = Motion(
        robot=ss.name, joint_names=joints, rate_hz=teacher.rate_hz, angles_rad=out,
        name=teacher.name if name is None else name, role=teacher.role,
        provenance=(f"retargeted from {teacher.robot} motion {teacher.name or '(unnamed)'} by matching "
                    f"{'absolute' if absolute else 'home-relative'} directions of {', '.join(segs)}"
                    + (f" (absolute for {', '.join(far)}: home directions over "
                       f"{HOME_MISMATCH_DEG:g} deg apart)" if far else "")),
    )
    return motion.validate(ss), RetargetReport(worst, mean, iters, far)
