"""Derive each hinge's role from a compiled humanoid model: its limb, side and axis at home.

The derivation reads only the kinematic tree and the home pose (no joint names):

- the **torso** is the body of the free joint;
- a **limb** is the chain of hinges from the torso to a leaf body (a body with hinges and no hinged
  descendant); the two leaves whose lowest point is lowest are the **feet** (their chains are the legs),
  of the rest the two farthest from the torso's sagittal plane are the **hands** (arms), the highest
  remaining leaf is the **head**; any other hinge belongs to the ``torso`` limb;
- **left/right** from the side of the torso's sagittal (x-z) plane the leaf lies on at home (MuJoCo's
  and Menagerie's convention: x forward, y left, z up in the torso frame);
- an arm's **elbow** and a leg's **knee** are, of the limb's hinges that do not twist it (axis more than 45°
  from the limb's line at home), the one nearest half-way along the limb, whatever its axis (KHR-2HV's elbow
  turns about x, HOAP-2's about y);
- each other hinge's **axis** at home in the torso frame is called ``pitch`` (mostly y), ``roll`` (mostly x)
  or ``yaw`` (mostly z); its **ordinal** counts the hinges of the same axis before it in its chain, from the
  torso out.

A joint's role is ``(limb, axis, ordinal)``, e.g. ``("left_leg", "pitch", 1)`` is the left ankle pitch on a
leg whose hinges are hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll, and ``("left_leg", "knee",
0)`` is its knee. Two robots' joints with the
same role make the naive joint-for-joint copy (:func:`naive_roles`).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

if TYPE_CHECKING:
    from robots.spec import RobotSpec

LIMBS: tuple[str, ...] = ("head", "left_arm", "right_arm", "left_leg", "right_leg", "torso")
AXES: tuple[str, ...] = ("roll", "pitch", "yaw")  # torso-frame x, y, z
BENDS: tuple[str, ...] = ("elbow", "knee")  # the middle hinge of an arm or a leg, whatever its axis


class RoleError(ValueError):
    """A model whose limbs cannot be derived (no free joint, fewer than four limb chains)."""


@dataclass(frozen=True)
class JointRole:
    """The role of one hinge: limb, axis kind and ordinal, with its home axis in the torso frame."""

    joint: str
    limb: str
    axis: str
    ordinal: int
    axis_torso: tuple[float, float, float]  # unit axis at home, torso frame

    @property
    def key(self) -> tuple[str, str, int]:
        """``(limb, axis, ordinal)``: what two robots' joints must share to be copied one to one."""
        return (self.limb, self.axis, self.ordinal)


@dataclass(frozen=True)
class Roles:
    """The derived roles of one robot model; ``chains`` maps a limb to its hinges from the torso out."""

    joints: tuple[JointRole, ...]
    chains: dict[str, tuple[str, ...]]
    leaves: dict[str, str]  # limb -> name of its leaf body (foot, hand, head)

    def by_key(self) -> dict[tuple[str, str, int], str]:
        """Role key -> joint name."""
        return {r.key: r.joint for r in self.joints}

    def role(self, joint: str) -> JointRole:
        """The role of ``joint``; the error lists the joints."""
        for r in self.joints:
            if r.joint == joint:
                return r
        raise KeyError(f"no joint {joint!r}; joints: {', '.join(r.joint for r in self.joints)}")


def _home_data(model: mujoco.MjModel, home_qpos: np.ndarray | None) -> mujoco.MjData:
    data = mujoco.MjData(model)
    if home_qpos is not None:
        data.qpos[:] = home_qpos
    mujoco.mj_kinematics(model, data)
    return data


def _hinges_of(model: mujoco.MjModel, body: int) -> list[int]:
    return [j for j in range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body])
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]


TWIST_COS = float(np.cos(np.radians(45.0)))
"""A hinge whose axis lies within 45° of its limb's line (``|cos| > TWIST_COS``) turns the limb about itself
(an upper-arm or forearm twist, a hip yaw): it cannot be the limb's elbow or knee."""


def _bend_joint(model: mujoco.MjModel, data: mujoco.MjData, owner: dict[int, str], limb: str,
                leaf: int) -> int:
    """The elbow or knee of ``limb``: of its hinges that are not twists (axis farther than 45° from the
    limb's line, :data:`TWIST_COS`), the one whose anchor lies nearest half-way along the limb, from its first
    hinge's anchor to the farthest geom centre of its leaf body; -1 when the chain has no hinge.

    The twist rule is what keeps H1's shoulder yaw (half-way down its upper arm) and Apollo's wrist roll
    (half-way along its long arm and hand) from being taken for the elbow."""
    js = sorted(j for j, o in owner.items() if o == limb)
    if not js:
        return -1
    start = data.xanchor[js[0]]
    ends = [data.geom_xpos[g] for g in range(model.ngeom) if model.geom_bodyid[g] == leaf]
    ends = ends or [data.xpos[leaf]]
    end = max(ends, key=lambda e: float(np.linalg.norm(e - start)))
    length = float(np.linalg.norm(end - start))
    line = (end - start) / length if length > 0 else np.zeros(3)
    bends = [j for j in js if abs(float(data.xaxis[j] @ line)) < TWIST_COS] or js
    return min(bends, key=lambda j: abs(float(np.linalg.norm(data.xanchor[j] - start)) - 0.5 * length))


def derive_roles(model: mujoco.MjModel, home_qpos: np.ndarray | None = None) -> Roles:
    """Roles of every hinge of ``model`` at ``home_qpos`` ``(nq,)`` (``qpos0`` when ``None``).

    One function (C901 19): one derivation in steps (limb ends, which end is a foot, hand or head, the chains,
    each hinge's kind) that all work in the torso's frame at home, through the closures over it
    (``local``, ``ancestors``); split, each step would take that frame and the model's home data along."""
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if not free:
        raise RoleError("the model has no free joint: its torso (the floating base) cannot be found")
    torso = int(model.jnt_bodyid[free[0]])
    data = _home_data(model, home_qpos)
    R = data.xmat[torso].reshape(3, 3)  # torso -> world
    p0 = data.xpos[torso]

    def local(x: np.ndarray) -> np.ndarray:
        return R.T @ (x - p0)

    def ancestors(b: int) -> list[int]:
        out = []
        while b != torso and b != 0:
            out.append(b)
            b = int(model.body_parentid[b])
        return out[::-1] if b == torso else []

    hinged = {b for b in range(model.nbody) if _hinges_of(model, b)}
    under = {b for b in hinged if ancestors(b)}
    # a body is not a leaf if any of its descendants is hinged
    nonleaf: set[int] = set()
    for b in under:
        for a in ancestors(b)[:-1]:
            nonleaf.add(a)
    leaves = sorted(b for b in under if b not in nonleaf)
    if len(leaves) < 4:
        raise RoleError(f"found {len(leaves)} hinged limb ends under the torso; a humanoid needs at least 4")

    def lowest_z(b: int) -> float:
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b]
        if not geoms:
            return float(local(data.xpos[b])[2])
        return min(float(local(data.geom_xpos[g])[2]) - float(model.geom_rbound[g]) for g in geoms)

    pos = {b: local(data.xpos[b]) for b in leaves}
    feet = sorted(leaves, key=lowest_z)[:2]
    rest = [b for b in leaves if b not in feet]
    hands = sorted(rest, key=lambda b: -abs(pos[b][1]))[:2]
    rest = [b for b in rest if b not in hands]
    head = max(rest, key=lambda b: pos[b][2]) if rest else None
    limb_of: dict[int, str] = {}
    for pair, kind in ((feet, "leg"), (hands, "arm")):
        a, b = sorted(pair, key=lambda x: -pos[x][1])  # larger y is left
        limb_of[a], limb_of[b] = f"left_{kind}", f"right_{kind}"
    if head is not None:
        limb_of[head] = "head"

    chains: dict[str, tuple[str, ...]] = {}
    owner: dict[int, str] = {}
    for leaf, limb in limb_of.items():
        js: list[int] = []
        for b in ancestors(leaf):
            js.extend(_hinges_of(model, b))
        # a joint shared by two chains (a waist under both arms) belongs to neither limb: it is the torso's
        for j in js:
            owner[j] = limb if j not in owner else "torso"
    for limb in LIMBS:
        chains[limb] = ()
    bend = {_bend_joint(model, data, owner, limb, leaf): limb for leaf, limb in limb_of.items()
            if limb.endswith(("_arm", "_leg"))}
    roles: list[JointRole] = []
    counts: dict[tuple[str, str], int] = {}
    for j in range(model.njnt):
        if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
            continue
        limb = owner.get(j, "torso")
        axis_w = data.xaxis[j]
        a = R.T @ axis_w
        kind = AXES[int(np.argmax(np.abs(a)))]
        if j in bend:
            kind = "elbow" if limb.endswith("_arm") else "knee"
        n = counts.get((limb, kind), 0)
        counts[(limb, kind)] = n + 1
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}"
        roles.append(JointRole(name, limb, kind, n, (float(a[0]), float(a[1]), float(a[2]))))
        chains[limb] = (*chains[limb], name)
    leaf_names = {limb: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or f"body{b}"
                  for b, limb in limb_of.items()}
    return Roles(joints=tuple(roles), chains=chains, leaves=leaf_names)


def naive_roles(teacher: Roles, student: Roles, limbs: Sequence[str] = LIMBS) -> dict[str, str]:
    """Student joint -> teacher joint with the same role (the naive 1:1 copy), for the student's joints
    whose role the teacher has."""
    t = teacher.by_key()
    return {r.joint: t[r.key] for r in student.joints if r.limb in limbs and r.key in t}


def robot_roles(name: str) -> Roles:
    """The derived roles of robot ``name`` (a built-in or an added robot) at its ``home`` keyframe, with the
    fixes of its folder's ``roles.toml`` applied when it has one (:mod:`robots.roles_file`)."""
    import robots  # the robot's spec compiles its scene; imported here so this module stays a leaf

    return roles_of_spec(robots.load(name))


@functools.lru_cache(maxsize=32)
def roles_of_spec(spec: RobotSpec) -> Roles:
    """:func:`robot_roles` of a loaded robot (cached per spec: a reloaded robot is derived again)."""
    from robots.roles_file import ROLES_FILE, apply_roles_file

    roles = derive_roles(spec.model(), spec.home_qpos)
    path = spec.scene_path.parent / ROLES_FILE
    if path.is_file():
        roles, _ = apply_roles_file(roles, path)
    return roles


def naive_map(teacher: str, student: str) -> dict[str, str]:
    """Student joint -> teacher joint with the same derived role, for robots ``teacher`` and ``student`` by
    name: the naive joint-for-joint copy of any pair (for the paper's pair it is the hand-typed table the
    tests keep)."""
    return naive_roles(robot_roles(teacher), robot_roles(student))
