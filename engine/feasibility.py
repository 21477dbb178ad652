"""What a motion asks of its robot, kinematically: joint limits, servo speed and self-collision.

A motion is ``(frames, dof)`` joint angles (rad, the robot's joint order) at ``rate_hz``; nothing here
simulates physics (:mod:`engine.check` does the rest of ``imitate check``).

- **Joint limits**: frames where a joint is outside its range (the simulator clips it), and by how much.
- **Servo speed**: per joint, the peak of ``|q[k+1] - q[k]| * rate_hz`` (rad/s) against the robot's servo
  speed limit (``RobotSpec.max_velocity_rad_s``; the simulator caps the servo targets to it, so a motion over
  it is not played as written); the frame steps over it.
- **Self-collision**: a kinematic replay of every frame (joints clipped to their ranges, base at home) on a
  copy of the model in which the robot's collision geoms collide with each other (the floor is off; MuJoCo's
  rule excludes geoms of one body and of a parent and its child). A pair of bodies collides in a frame when
  their geoms penetrate by more than :data:`PENETRATION_M` (2 mm). Pairs that the robot's own reference
  motions (those the real robot performs, e.g. Kondo's KHR-2HV files) already make collide are **artefacts**
  of the collision model, listed apart and not held against a motion (:func:`artefact_pairs`, stored per
  robot in ``robots/<robot>/collision_artefacts.json``).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from robots import RobotSpec

PENETRATION_M = 0.002
"""Penetration (m) above which two bodies count as colliding in a frame."""
ARTEFACTS_FILE = "collision_artefacts.json"
"""Per robot folder: the body pairs its reference motions make collide (:func:`artefact_pairs`)."""


@dataclass(frozen=True)
class JointLimits:
    """Frames outside the joint ranges. ``joints``: name -> (frames outside, largest excess in rad)."""

    frames_outside: int
    joints: dict[str, tuple[int, float]]

    def to_json(self) -> dict[str, Any]:
        return {"frames_outside": self.frames_outside,
                "joints": {j: {"frames": n, "max_excess_deg": float(np.degrees(x))}
                           for j, (n, x) in self.joints.items()}}


@dataclass(frozen=True)
class ServoSpeed:
    """Servo speed: ``peak_rad_s`` per joint name, the limit, and the frame steps over it (any joint)."""

    limit_rad_s: float
    peak_rad_s: dict[str, float]
    steps_over: int
    joints_over: dict[str, int]

    @property
    def peak(self) -> tuple[str, float]:
        """The fastest joint and its peak speed (rad/s)."""
        j = max(self.peak_rad_s, key=lambda k: self.peak_rad_s[k])
        return j, self.peak_rad_s[j]

    def to_json(self) -> dict[str, Any]:
        return {"limit_rad_s": self.limit_rad_s, "peak_rad_s": self.peak_rad_s, "steps_over": self.steps_over,
                "joints_over": self.joints_over}


@dataclass(frozen=True)
class PairCollision:
    """One body pair: frames where it penetrates more than :data:`PENETRATION_M`, deepest (m) and where."""

    bodies: tuple[str, str]
    frames: int
    max_depth_m: float
    worst_frame: int

    def to_json(self) -> dict[str, Any]:
        return {"bodies": list(self.bodies), "frames": self.frames, "max_depth_mm": 1000 * self.max_depth_m,
                "worst_frame": self.worst_frame}


@dataclass(frozen=True)
class SelfCollision:
    """Colliding pairs, the artefact ones apart; ``frames`` counts frames with a non-artefact collision."""

    pairs: tuple[PairCollision, ...]
    artefacts: tuple[PairCollision, ...]
    frames: int
    artefact_source: str = ""

    def to_json(self) -> dict[str, Any]:
        return {"frames": self.frames, "pairs": [p.to_json() for p in self.pairs],
                "artefacts": [p.to_json() for p in self.artefacts],
                "artefacts_decided_by": self.artefact_source,
                "penetration_threshold_mm": 1000 * PENETRATION_M}


def joint_limits(spec: RobotSpec, q: np.ndarray) -> JointLimits:
    """Frames of ``q (frames, dof)`` (rad) outside the joint ranges."""
    excess = np.maximum(q - spec.upper_rad, spec.lower_rad - q)
    out = excess > 1e-9
    joints = {spec.joint_names[j]: (int(out[:, j].sum()), float(excess[:, j].max()))
              for j in np.flatnonzero(out.any(axis=0))}
    return JointLimits(frames_outside=int(out.any(axis=1).sum()), joints=joints)


def servo_speed(spec: RobotSpec, q: np.ndarray, rate_hz: float) -> ServoSpeed:
    """Peak joint speeds of ``q (frames, dof)`` at ``rate_hz`` against the servo speed limit."""
    v = np.abs(np.diff(q, axis=0)) * rate_hz if len(q) > 1 else np.zeros((1, spec.dof))
    lim = spec.max_velocity_rad_s
    over = v > lim * (1 + 1e-9)
    return ServoSpeed(limit_rad_s=lim,
                      peak_rad_s={n: float(v[:, j].max()) for j, n in enumerate(spec.joint_names)},
                      steps_over=int(over.any(axis=1).sum()),
                      joints_over={spec.joint_names[j]: int(over[:, j].sum())
                                   for j in np.flatnonzero(over.any(axis=0))})


@dataclass
class CollisionModel:
    """A copy of the robot's model for the kinematic self-collision replay (see the module docstring)."""

    spec: RobotSpec
    model: mujoco.MjModel = field(init=False)
    data: mujoco.MjData = field(init=False)

    def __post_init__(self) -> None:
        m = mujoco.MjModel.from_xml_path(str(self.spec.scene_path))
        solid = (m.geom_contype != 0) | (m.geom_conaffinity != 0)
        robot = m.geom_bodyid != 0
        m.geom_contype[:] = np.where(solid & robot, 2, 0)
        m.geom_conaffinity[:] = np.where(solid & robot, 2, 0)
        m.geom_margin[:] = 0.0
        for b in range(m.nbody):  # the broad phase filters bodies by the union of their geoms' bits
            mine = m.geom_bodyid == b
            m.body_contype[b] = np.bitwise_or.reduce(m.geom_contype[mine]) if mine.any() else 0
            m.body_conaffinity[b] = np.bitwise_or.reduce(m.geom_conaffinity[mine]) if mine.any() else 0
        self.model, self.data = m, mujoco.MjData(m)

    def frame_contacts(self, q: np.ndarray) -> list[tuple[int, int, float]]:
        """``(body1, body2, depth m)`` of the pairs penetrating more than :data:`PENETRATION_M` in pose
        ``q (dof,)`` (deepest contact of each pair; body ids in model order)."""
        m, d = self.model, self.data
        d.qpos[:] = self.spec.home_qpos
        d.qpos[self.spec.qpos_adr] = np.clip(q, self.spec.lower_rad, self.spec.upper_rad)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_collision(m, d)
        deepest: dict[tuple[int, int], float] = {}
        for k in range(d.ncon):
            c = d.contact[k]
            if -c.dist <= PENETRATION_M:
                continue
            b1, b2 = sorted((int(m.geom_bodyid[c.geom[0]]), int(m.geom_bodyid[c.geom[1]])))
            deepest[(b1, b2)] = max(deepest.get((b1, b2), 0.0), float(-c.dist))
        return [(a, b, x) for (a, b), x in sorted(deepest.items())]

    def replay(self, q: np.ndarray) -> list[PairCollision]:
        """Every colliding pair of the frames of ``q (frames, dof)``, deepest first."""
        found: dict[tuple[int, int], list[tuple[int, float]]] = {}
        for k, pose in enumerate(q):
            for a, b, depth in self.frame_contacts(pose):
                found.setdefault((a, b), []).append((k, depth))
        out = []
        for (a, b), hits in found.items():
            worst = max(hits, key=lambda h: h[1])
            out.append(PairCollision(bodies=(str(self.model.body(a).name), str(self.model.body(b).name)),
                                     frames=len(hits), max_depth_m=worst[1], worst_frame=worst[0]))
        return sorted(out, key=lambda p: -p.max_depth_m)


def artefacts_path(spec: RobotSpec) -> Path:
    """Where the robot's artefact pairs are stored (beside its model)."""
    return spec.scene_path.parent / ARTEFACTS_FILE


def load_artefacts(spec: RobotSpec) -> tuple[set[tuple[str, str]], str]:
    """The robot's artefact pairs (sorted body-name pairs) and how they were decided ("" if none stored)."""
    path = artefacts_path(spec)
    if not path.is_file():
        return set(), ""
    data = json.loads(path.read_text())
    pairs = {(str(a), str(b)) for a, b in (sorted(p["bodies"]) for p in data["pairs"])}
    return pairs, str(data.get("decided_by", ""))


def self_collision(spec: RobotSpec, q: np.ndarray, model: CollisionModel | None = None,
                   artefacts: tuple[set[tuple[str, str]], str] | None = None) -> SelfCollision:
    """The self-collisions of ``q (frames, dof)``, artefact pairs (default: the robot's stored ones) apart."""
    cm = model or CollisionModel(spec)
    known, source = artefacts if artefacts is not None else load_artefacts(spec)
    pairs = cm.replay(q)
    real = tuple(p for p in pairs if tuple(sorted(p.bodies)) not in known)
    art = tuple(p for p in pairs if tuple(sorted(p.bodies)) in known)
    frames: set[int] = set()
    if real:
        names = {tuple(sorted(p.bodies)) for p in real}
        for k, pose in enumerate(q):
            if any(tuple(sorted((str(cm.model.body(a).name), str(cm.model.body(b).name)))) in names
                   for a, b, _ in cm.frame_contacts(pose)):
                frames.add(k)
    return SelfCollision(pairs=real, artefacts=art, frames=len(frames), artefact_source=source)


def artefact_pairs(spec: RobotSpec, motions: Iterable[tuple[str, np.ndarray]]) -> dict[str, Any]:
    """Decide the artefact pairs from reference motions ``(name, q (frames, dof))`` the real robot performs:
    every pair that collides (> :data:`PENETRATION_M`) in one of them, with its deepest penetration and the
    motions that show it. The JSON that :func:`load_artefacts` reads."""
    cm = CollisionModel(spec)
    seen: dict[tuple[str, str], dict[str, Any]] = {}
    names = []
    for name, q in motions:
        names.append(name)
        for p in cm.replay(q):
            key = tuple(sorted(p.bodies))
            entry = seen.setdefault(key, {"bodies": list(key), "max_depth_mm": 0.0, "motions": []})  # type: ignore[arg-type]
            entry["max_depth_mm"] = round(max(entry["max_depth_mm"], 1000 * p.max_depth_m), 2)
            entry["motions"].append(name)
    return {"robot": spec.name,
            "decided_by": (f"pairs colliding by more than {1000 * PENETRATION_M:g} mm in the kinematic "
                           f"replay of {len(names)} reference motions the real robot performs"),
            "reference_motions": names,
            "pairs": sorted(seen.values(), key=lambda e: -e["max_depth_mm"])}


def main(argv: list[str] | None = None) -> int:
    """``python -m engine.feasibility ROBOT FILE...``: decide ``ROBOT``'s artefact pairs from the reference
    motion files and write ``robots/<ROBOT>/collision_artefacts.json``."""
    import argparse

    import robots
    from motions.io import load_motion

    p = argparse.ArgumentParser(description=main.__doc__)
    p.add_argument("robot")
    p.add_argument("files", nargs="+", type=Path)
    p.add_argument("--note", default="", help="why these reference motions (stored in the file)")
    args = p.parse_args(argv)
    spec = robots.load(args.robot)
    motions = [(f.name, load_motion(f).full(spec)) for f in sorted(args.files)]
    data = artefact_pairs(spec, motions)
    if args.note:
        data["note"] = args.note
    artefacts_path(spec).write_text(json.dumps(data, indent=1, ensure_ascii=False) + "\n")
    print(f"{artefacts_path(spec)}: {len(data['pairs'])} pairs from {len(motions)} motions")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
