"""Read a robot's joint table, limits, servos and home pose from its compiled MuJoCo model.

Conventions every robot model follows (:func:`spec_from_model` refuses a model that breaks one; the per-robot
tests ``tests/test_hoap2_model.py`` and ``tests/test_khr2hv_model.py`` load both shipped models):

- one free joint for the base, then only hinge joints, named exactly as the robot's fact sheet;
- one ``position`` actuator per hinge, named after its joint, with ``forcerange`` = the servo torque limit;
- a ``<custom><numeric name="max_joint_velocity" .../></custom>`` with the servo speed limit in rad/s
  (MuJoCo does not enforce it; the code that feeds servo targets must);
- a keyframe named ``home`` standing on the floor, and a site named ``head`` for fall detection.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from robots.catalog import ROBOT_NAMES, UnknownRobotError, scene_path

__all__ = ["ROBOT_NAMES", "RobotSpec", "UnknownJointError", "UnknownRobotError", "check_joint_names", "load",
           "scene_path", "spec_from_model"]


class UnknownJointError(KeyError):
    """A joint name that the robot model does not define."""

    def __str__(self) -> str:
        return str(self.args[0])


@dataclass(frozen=True, eq=False)
class RobotSpec:
    """What the rest of imitate needs to know about a robot, read from its compiled model.

    Arrays are indexed in joint order (``joint_names``), which is the model's hinge order.
    Angles are radians, torques N·m, lengths m.
    """

    name: str
    joint_names: tuple[str, ...]
    lower_rad: np.ndarray  # (njoints,)
    upper_rad: np.ndarray  # (njoints,)
    actuator_names: tuple[str, ...]  # actuator k drives joint k
    torque_limit_nm: np.ndarray  # (njoints,)
    max_velocity_rad_s: float
    home_rad: np.ndarray  # (njoints,) joint angles of the ``home`` keyframe
    home_qpos: np.ndarray  # (nq,) full ``home`` keyframe, base included
    head_site: str
    mass_kg: float
    scene_path: Path
    qpos_adr: np.ndarray = field(repr=False)  # (njoints,) index of each joint in qpos
    dof_adr: np.ndarray = field(repr=False)  # (njoints,) index of each joint in qvel

    @property
    def dof(self) -> int:
        """Number of actuated hinge joints."""
        return len(self.joint_names)

    def index(self, joint: str) -> int:
        """Position of ``joint`` in :attr:`joint_names`; the error lists the valid names."""
        try:
            return self.joint_names.index(joint)
        except ValueError:
            raise UnknownJointError(
                f"{self.name} has no joint {joint!r}; valid joints: {', '.join(self.joint_names)}"
            ) from None

    def indices(self, joints: Iterable[str]) -> np.ndarray:
        """Positions of several joints, as an int array."""
        return np.array([self.index(j) for j in joints], dtype=np.intp)

    def clip(self, angles_rad: np.ndarray) -> np.ndarray:
        """Clip angles ``(..., njoints)`` to the joint limits."""
        return np.clip(angles_rad, self.lower_rad, self.upper_rad)

    def model(self) -> mujoco.MjModel:
        """The compiled model of the scene (robot on the floor), compiled once per process and shared by every
        caller: read it, do not change it (``engine.sim`` compiles a private copy it may change)."""
        return _compiled(str(self.scene_path))

    def joint_table(self) -> list[dict[str, object]]:
        """One row per joint: name, limits (rad), home angle (rad), torque limit (N·m)."""
        return [
            {
                "name": n,
                "lower_rad": float(lo),
                "upper_rad": float(hi),
                "home_rad": float(h),
                "torque_limit_nm": float(t),
                "max_velocity_rad_s": self.max_velocity_rad_s,
            }
            for n, lo, hi, h, t in zip(
                self.joint_names, self.lower_rad, self.upper_rad, self.home_rad, self.torque_limit_nm,
                strict=True,
            )
        ]


@functools.lru_cache(maxsize=8)
def _compiled(path: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(path)


def _names(model: mujoco.MjModel, objtype: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(model, objtype, i) or "" for i in range(count)]


def spec_from_model(name: str, model: mujoco.MjModel, path: Path) -> RobotSpec:
    """Build a :class:`RobotSpec` from a compiled scene; raises ``ValueError`` if a convention is broken."""
    hinge = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    joint_names = tuple(_names(model, mujoco.mjtObj.mjOBJ_JOINT, model.njnt)[j] for j in hinge)
    act_names = tuple(_names(model, mujoco.mjtObj.mjOBJ_ACTUATOR, model.nu))
    problems: list[str] = []
    if act_names != joint_names:
        problems.append(f"actuators {act_names} are not named after the hinges {joint_names} in order")
    trn = [int(model.actuator_trnid[a, 0]) for a in range(model.nu)]
    if trn != hinge:
        problems.append("actuator k must drive hinge k")
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key < 0:
        problems.append("no keyframe named 'home'")
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "head")
    if site < 0:
        problems.append("no site named 'head'")
    num = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "max_joint_velocity")
    if num < 0:
        problems.append("no <numeric name='max_joint_velocity'>")
    from robots.folder import physics_problems  # the settings robots add refuses, for every folder loaded

    problems.extend(physics_problems(model))
    if problems:
        raise ValueError(f"robot model {path} breaks imitate's conventions: " + "; ".join(problems))
    qadr = np.array([model.jnt_qposadr[j] for j in hinge], dtype=np.intp)
    dadr = np.array([model.jnt_dofadr[j] for j in hinge], dtype=np.intp)
    home_qpos = np.array(model.key_qpos[key], dtype=float)
    vel = float(model.numeric_data[model.numeric_adr[num]])
    lower = np.array([model.jnt_range[j, 0] for j in hinge], dtype=float)
    upper = np.array([model.jnt_range[j, 1] for j in hinge], dtype=float)
    torque = np.array([model.actuator_forcerange[a, 1] for a in range(model.nu)], dtype=float)
    body_mass = np.asarray(model.body_mass)
    for arr in (lower, upper, torque, home_qpos):
        arr.setflags(write=False)
    return RobotSpec(
        name=name,
        joint_names=joint_names,
        lower_rad=lower,
        upper_rad=upper,
        actuator_names=act_names,
        torque_limit_nm=torque,
        max_velocity_rad_s=vel,
        home_rad=home_qpos[qadr].copy(),
        home_qpos=home_qpos,
        head_site="head",
        mass_kg=float(body_mass.sum()),
        scene_path=path,
        qpos_adr=qadr,
        dof_adr=dadr,
    )


@functools.lru_cache(maxsize=8)
def load(name: str) -> RobotSpec:
    """Load a robot's :class:`RobotSpec` by name (``"hoap2"``, ``"khr2hv"`` or an added robot)."""
    path = scene_path(name)
    return spec_from_model(name, _compiled(str(path)), path)


def check_joint_names(spec: RobotSpec, joints: Sequence[str], where: str) -> None:
    """Raise a clear error if any of ``joints`` is not a joint of ``spec`` (``where`` names the source)."""
    bad = [j for j in joints if j not in spec.joint_names]
    if bad:
        raise UnknownJointError(
            f"{where}: {spec.name} has no joint(s) {', '.join(map(repr, bad))}; "
            f"valid joints: {', '.join(spec.joint_names)}"
        )
