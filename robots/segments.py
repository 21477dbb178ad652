"""The retargeter's limb segments of any robot, built from its derived roles (:mod:`robots.roles`).

A **segment** is a direction between two points, each fixed to a body of the model; the retargeter
(:mod:`motions.retarget`) makes the student's segments point where the teacher's point. Every robot has the
same twelve (:data:`SEGMENT_NAMES`), found from the model at its home pose:

- **upper arm / thigh**: from the shoulder / hip to the elbow / knee anchor. The shoulder (hip) is the anchor
  of the hinge before the bend nearest to the point where those hinges' axes cross (least squares): KHR-2HV's
  shoulder roll, where its pitch axis crosses the roll axis, not the pitch's own anchor 2 cm inside; on
  HOAP-2, whose three shoulder hinges share one anchor, the pitch hinge's;
- **forearm / shank**: from the elbow / knee anchor to the wrist / ankle: the anchor of the first later hinge
  that is not next to the bend (at least :data:`NEXT_JOINT_MIN_FRACTION` of the upper segment's length away;
  a forearm twist right below the elbow turns the forearm about itself, it does not end it); a limb without
  one ends where its leaf's geoms reach farthest along the line of the upper segment when it is straight at
  home (KHR-2HV's and OP3's hands), else at the leaf's farthest point (H1's forearms, bent forward at home),
  fixed to the bend's body;
- **foot forward / up**: the torso's forward axis at home made level, and the floor's normal (world z at home,
  where the sole lies flat on the floor), both fixed to the last leg hinge's body (the ankle roll's); each is
  that body's own frame axis when one lies within :data:`FOOT_FRAME_TOLERANCE_DEG` of it (Apollo's foot
  frame is 17° off level at its ``stand`` keyframe, so its foot axes are the world's).

Points are resolved by body name and a body-frame offset, so a segment is a value a test can compare.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from robots.roles import RoleError, Roles

if TYPE_CHECKING:
    from robots.spec import RobotSpec

NEXT_JOINT_MIN_FRACTION = 0.25
"""A hinge after the bend ends the lower segment (forearm, shank) only when its anchor is at least this
fraction of the upper segment's length from the bend's anchor."""

STRAIGHT_LIMB_DEG = 30.0
"""A limb without a wrist whose leaf reaches farthest within this angle (deg) of the upper segment's line is
straight at home: its lower segment continues that line (KHR-2HV's hand, 13° off it, OP3's, 15°)."""

FOOT_AXIS_M = 0.05
"""Length (m) of the foot-axis segments (only their direction counts)."""

FOOT_FRAME_TOLERANCE_DEG = 5.0
"""A foot axis within this angle (deg) of an axis of the foot body's frame at home is taken as that axis."""

SEGMENT_NAMES: tuple[str, ...] = tuple(
    f"{side}_{seg}" for side in ("left", "right") for seg in ("upper_arm", "forearm")
) + tuple(f"{side}_{seg}" for side in ("left", "right")
          for seg in ("thigh", "shank", "foot_forward", "foot_up"))
"""The limb segments of every robot, by the same names."""

PARENT: dict[str, str] = {
    f"{side}_{child}": f"{side}_{parent}"
    for side in ("left", "right")
    for child, parent in (("forearm", "upper_arm"), ("shank", "thigh"), ("foot_forward", "shank"),
                          ("foot_up", "shank"))
}
"""The segment each segment hangs from (upper arms and thighs hang from the torso)."""


@dataclass(frozen=True)
class Point:
    """A point fixed to body ``body``, at ``local_m`` (m) in that body's frame."""

    body: str
    local_m: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Segment:
    """A direction on one robot: from ``start`` to ``end``."""

    start: Point
    end: Point


def _tuple3(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


class _Home:
    """A model's kinematics at its home pose, with points expressed in body frames."""

    def __init__(self, model: mujoco.MjModel, home_qpos: np.ndarray | None) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        if home_qpos is not None:
            self.data.qpos[:] = home_qpos
        mujoco.mj_kinematics(model, self.data)

    def joint(self, name: str) -> int:
        return int(self.model.joint(name).id)

    def body_name(self, body: int) -> str:
        return mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY, body) or f"body{body}"

    def point(self, body: int, world: np.ndarray) -> Point:
        """The world point ``world`` (3,) at home, fixed to ``body``."""
        R = self.data.xmat[body].reshape(3, 3)
        return Point(self.body_name(body), _tuple3(R.T @ (world - self.data.xpos[body])))

    def anchor(self, joint: int) -> Point:
        """A joint's anchor, fixed to the joint's body (exactly the model's ``jnt_pos``)."""
        return Point(self.body_name(int(self.model.jnt_bodyid[joint])), _tuple3(self.model.jnt_pos[joint]))


def _centre(home: _Home, joints: list[int]) -> np.ndarray:
    """``(3,)`` world point nearest (least squares) to the lines of the hinges' axes at home; of the points
    equally near (parallel axes), the one nearest the last hinge's anchor."""
    d = home.data
    ref = d.xanchor[joints[-1]]
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for j in joints:
        a = d.xaxis[j] / np.linalg.norm(d.xaxis[j])
        P = np.eye(3) - np.outer(a, a)
        A += P
        b += P @ (d.xanchor[j] - ref)
    delta = np.linalg.lstsq(A, b, rcond=1e-9)[0]
    return np.asarray(ref + delta)


_TIE_ORDER = {"pitch": 0, "roll": 1, "yaw": 2}
"""Of hinges whose anchors are equally near the shoulder or hip centre (HOAP-2's three share one), the segment
starts at the pitch hinge's, then the roll's."""


def _subtree_geoms(model: mujoco.MjModel, body: int) -> list[int]:
    """Geoms of ``body`` and of its descendants that no hinge moves relative to it."""
    bodies = {body}
    for b in range(body + 1, model.nbody):  # MuJoCo numbers a body's descendants after it
        if int(model.body_parentid[b]) in bodies and model.body_jntnum[b] == 0:
            bodies.add(b)
    return [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in bodies]


def _hand_end(home: _Home, leaf: int, bend_at: np.ndarray, line: np.ndarray) -> np.ndarray:
    """``(3,)`` world point where a limb without a wrist ends: where its leaf's geoms (their bounding boxes)
    reach farthest along the upper segment's unit ``line`` when the limb is straight at home (the farthest
    geom point within :data:`STRAIGHT_LIMB_DEG` of that line), else that farthest point (a limb bent at home:
    H1's forearms point forward)."""
    m, d = home.model, home.data
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    geoms = _subtree_geoms(m, leaf)
    if not geoms:
        return np.asarray(d.xpos[leaf])
    corners = np.vstack([(signs * m.geom_aabb[g, 3:] + m.geom_aabb[g, :3]) @ d.geom_xmat[g].reshape(3, 3).T
                         + d.geom_xpos[g] for g in geoms])
    far = corners[int(np.argmax(np.linalg.norm(corners - bend_at, axis=1)))]
    v = far - bend_at
    if float(v @ line) >= np.cos(np.radians(STRAIGHT_LIMB_DEG)) * float(np.linalg.norm(v)):
        return np.asarray(bend_at + line * float(((corners - bend_at) @ line).max()))
    return np.asarray(far)


def _limb_segments(home: _Home, roles: Roles, side: str, kind: str) -> dict[str, Segment]:
    """The upper and lower segment (and for a leg the foot axes) of ``side``'s arm or leg."""
    m, d = home.model, home.data
    limb = f"{side}_{kind}"
    upper, lower = ("upper_arm", "forearm") if kind == "arm" else ("thigh", "shank")
    chain = [home.joint(j) for j in roles.chains[limb]]
    bends = [home.joint(r.joint) for r in roles.joints if r.limb == limb and r.axis in ("elbow", "knee")]
    if len(bends) != 1:
        raise RoleError(f"{limb} has {len(bends)} elbow/knee hinges; its segments need exactly one")
    bend = bends[0]
    k = chain.index(bend)
    before, after = chain[:k], chain[k + 1:]
    if not before:
        raise RoleError(f"{limb}: its bend {roles.chains[limb][k]!r} is its first hinge, so it has no "
                        f"{upper.replace('_', ' ')}; fix the bend in the robot's roles.toml")
    centre = _centre(home, before)
    kinds = {r.joint: r.axis for r in roles.joints}
    names = roles.chains[limb]
    nearest = min(before, key=lambda j: (round(float(np.linalg.norm(d.xanchor[j] - centre)), 9),
                                         _TIE_ORDER.get(kinds[names[chain.index(j)]], 3)))
    root = np.asarray(d.xanchor[nearest])
    bend_at = d.xanchor[bend]
    out = {f"{side}_{upper}": Segment(home.anchor(nearest), home.anchor(bend))}
    upper_len = float(np.linalg.norm(bend_at - root))
    ends = [j for j in after if np.linalg.norm(d.xanchor[j] - bend_at) >= NEXT_JOINT_MIN_FRACTION * upper_len]
    if ends:
        out[f"{side}_{lower}"] = Segment(home.anchor(bend), home.anchor(ends[0]))
    else:
        line = (bend_at - root) / upper_len
        end = _hand_end(home, m.body(roles.leaves[limb]).id, bend_at, line)
        out[f"{side}_{lower}"] = Segment(home.anchor(bend), home.point(int(m.jnt_bodyid[bend]), end))
    if kind == "leg":
        foot = int(m.jnt_bodyid[chain[-1]])
        R = d.xmat[foot].reshape(3, 3)
        up = np.array([0.0, 0.0, 1.0])
        free = next(j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
        torso = int(m.jnt_bodyid[free])
        fwd = d.xmat[torso].reshape(3, 3)[:, 0].copy()
        fwd -= up * fwd[2]
        fwd /= np.linalg.norm(fwd)
        start = home.anchor(chain[-1])
        for name, world in (("foot_forward", fwd), ("foot_up", up)):
            local = np.asarray(start.local_m) + FOOT_AXIS_M * _frame_axis_near(R.T @ world)
            out[f"{side}_{name}"] = Segment(start, Point(start.body, _tuple3(local)))
    return out


def _frame_axis_near(v: np.ndarray) -> np.ndarray:
    """Unit ``v`` (3,) given in a body frame, or that frame's axis (±x, ±y, ±z) when one lies within
    :data:`FOOT_FRAME_TOLERANCE_DEG` of it: a model's foot frame is built along its sole, and a home keyframe
    may leave the foot a hair off level (HOAP-2's by 0.02°)."""
    k = int(np.argmax(np.abs(v)))
    if abs(float(v[k])) >= np.cos(np.radians(FOOT_FRAME_TOLERANCE_DEG)):
        axis = np.zeros(3)
        axis[k] = np.sign(v[k])
        return axis
    return np.asarray(v / np.linalg.norm(v))


def derive_segments(model: mujoco.MjModel, home_qpos: np.ndarray | None, roles: Roles) -> dict[str, Segment]:
    """The twelve limb segments (:data:`SEGMENT_NAMES`, module docstring) of ``model`` at ``home_qpos``
    ``(nq,)`` (``qpos0`` when ``None``), from its ``roles``; raises :class:`RoleError` for a limb whose
    bend is missing or is its first hinge."""
    home = _Home(model, home_qpos)
    out: dict[str, Segment] = {}
    for side in ("left", "right"):
        for kind in ("arm", "leg"):
            out.update(_limb_segments(home, roles, side, kind))
    return {s: out[s] for s in SEGMENT_NAMES}


def robot_segments(name: str) -> dict[str, Segment]:
    """The segments of robot ``name`` (built-in or added) at its ``home`` keyframe, from its roles with its
    ``roles.toml`` applied (:func:`robots.roles.robot_roles`)."""
    import robots

    return _segments_of(robots.load(name))


@functools.lru_cache(maxsize=32)
def _segments_of(spec: RobotSpec) -> dict[str, Segment]:
    from robots.roles import roles_of_spec

    return derive_segments(spec.model(), spec.home_qpos, roles_of_spec(spec))
