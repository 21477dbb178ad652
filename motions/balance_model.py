"""The student's model for the balanced retargeter (:mod:`motions.balance_retarget`): feet, soles, leg length,
the IK limits, the Froude time scale and the servo compensation.

Servo compensation: the simulator's (and a real robot's) position servos are springs with damping; a servo
target equal to the wanted angle leaves it short by the joint's static load over the stiffness and by the
damping at the wanted speed. :func:`compliance_offsets` adds the static part (joint torques of static
equilibrium with the stance feet carrying the weight, over ``kp``) and :func:`damping_lead` the damping part
(``kd / kp x dq/dt``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mink
import mujoco
import numpy as np

import robots
from motions.motion import Motion
from motions.retarget import driving_joints
from motions.support import sole_points, subtree
from robots import RobotSpec
from robots.roles import Roles, roles_of_spec

SPEED_FRACTION = 0.95
"""Fraction of the robot's servo speed limit the solver may use."""
MARGIN_FRACTION = 0.25
"""Support-polygon margin as a fraction of the narrowest sole's width."""
COLLISION_GAP_M = 0.002
"""Smallest distance the collision limit keeps between two legs or an arm and the trunk (m)."""
INTERNAL_GAP_M = 0.002
DETECTION_M = 0.03
"""Distance (m) within which a collision pair constrains the solver (wide enough that a fast swing foot
meets it before it reaches the other leg within one step)."""
"""Smallest distance kept between a foot and the rest of its leg where the simulator collides them (m)."""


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


def pose_of(data: mujoco.MjData, body: int) -> tuple[np.ndarray, np.ndarray]:
    return data.xmat[body].reshape(3, 3).copy(), data.xpos[body].copy()


class StudentModel:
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
        self.home_feet = [pose_of(self.data, b) for b in self.feet]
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
        # joints the solver leaves at the reference: those not retargeted (at home) and those that turn no
        # limb segment (a head: the kinematic retarget never moves it, nor does the balance)
        driving = {j for own in driving_joints(spec).values() for j in own}
        self.held = [j for j in spec.joint_names if j not in set(joints) or j not in driving]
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

    @staticmethod
    def soles_of(spec: RobotSpec) -> list[np.ndarray]:
        """Both soles' corner points (:func:`motions.support.sole_points`) of ``spec``'s model."""
        model = spec.model()
        data = mujoco.MjData(model)
        data.qpos[:] = spec.home_qpos
        mujoco.mj_kinematics(model, data)
        roles = roles_of_spec(spec)
        return [sole_points(model, data, model.body(roles.leaves[s]).id) for s in ("left_leg", "right_leg")]

    def _home_distance(self, a: int, b: int) -> float:
        return float(mujoco.mj_geomDistance(self.model, self.data, a, b, 1.0, np.zeros(6)))

    def _limits(self, roles: Roles) -> list[mink.Limit]:
        """Joint ranges, servo speed, and two collision limits: every leg-leg and arm-trunk pair
        (:data:`COLLISION_GAP_M`), and the pairs the simulator itself collides between a foot and the rest
        of its leg (:data:`INTERNAL_GAP_M`; a pair closer than that at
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
            # a foot into its own shank: the simulator's contact then fights the ankle servo (hundreds of
            # N in HOAP-2's crouched walk); mink leaves out parent-child body pairs
            foot = subtree(self.model, self.model.body(roles.leaves[leg]).id)
            foot_geoms = [g for g in geoms if int(self.model.geom_bodyid[g]) in foot]
            above = [g for g in geoms if g not in foot_geoms]
            internal += [(a, b) for a in foot_geoms for b in above]
        internal = [(a, b) for a, b in internal
                    if self._simulated(a, b) and self._home_distance(a, b) > INTERNAL_GAP_M]
        vmax = SPEED_FRACTION * self.spec.max_velocity_rad_s
        limits: list[mink.Limit] = [
            mink.ConfigurationLimit(self.model),
            mink.VelocityLimit(self.model, {j: vmax for j in self.spec.joint_names}),
            mink.CollisionAvoidanceLimit(self.model, pairs, minimum_distance_from_collisions=COLLISION_GAP_M,
                                         collision_detection_distance=DETECTION_M)]
        if internal:
            limits.append(mink.CollisionAvoidanceLimit(
                self.model, [([a], [b]) for a, b in internal],
                minimum_distance_from_collisions=INTERNAL_GAP_M,
                collision_detection_distance=INTERNAL_GAP_M + 0.01))
        return limits


def compliance_offsets(rb: StudentModel, qpos: np.ndarray, on: np.ndarray) -> np.ndarray:
    """Servo-target offsets ``(frames, dof)`` (rad) that make the model's position servos hold each static
    pose ``qpos`` ``(frames, nq)`` against gravity: the joint torques of static equilibrium with the stance
    feet (``on`` ``(frames, 2)``, left and right) carrying the weight (the feet's contact wrenches from the
    free joint's six equations, least norm over two feet), divided by each servo's stiffness ``kp``
    (N m / rad)."""
    spec, model = rb.spec, rb.model
    d = mujoco.MjData(model)
    kp = model.actuator_gainprm[: spec.dof, 0]
    jp, jr = np.zeros((3, model.nv)), np.zeros((3, model.nv))
    out = np.zeros((len(qpos), spec.dof))
    for f, (q, feet) in enumerate(zip(qpos, on, strict=True)):
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(model, d)
        jac = []
        for i, b in enumerate(rb.feet):
            if feet[i]:
                mujoco.mj_jacBody(model, d, jp, jr, b)
                jac.append(np.vstack([jp, jr]))
        j = np.vstack(jac)  # (6 x stance feet, nv)
        wrench = np.linalg.lstsq(j[:, :6].T, d.qfrc_bias[:6], rcond=None)[0]
        tau = d.qfrc_bias - j.T @ wrench
        out[f] = tau[spec.dof_adr] / kp
    return out


def damping_lead(rb: StudentModel, angles: np.ndarray, rate_hz: float, idx: np.ndarray) -> np.ndarray:
    """Servo-target lead ``(frames, n)`` (rad) that cancels each position servo's damping at the planned
    joint speed: ``kd / kp x dq/dt`` (central differences of ``angles`` ``(frames, n)`` at ``rate_hz``)."""
    model = rb.model
    kp = model.actuator_gainprm[idx, 0]
    kd = -model.actuator_biasprm[idx, 2]
    if len(angles) < 2:
        return np.zeros_like(angles)
    speed = np.gradient(angles, 1.0 / rate_hz, axis=0)
    return np.asarray(speed * (kd / kp))
