"""The conventions ``imitate robots check`` tests a robot folder against, as a table of checks.

Each row of :data:`CHECKS` is a function of the compiled folder (:class:`Folder`) returning its findings
(none when the check does not apply, e.g. actuator names when the actuators are refused); :func:`findings`
runs the table in order. What each convention asks and what breaking it means is the table in
:mod:`robots.conform`'s docstring. A new convention is one function and one row.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from robots.folder import asset_problems, physics_problems
from robots.roles import RoleError, derive_roles
from robots.roles_file import ROLES_FILE, RolesFileError, apply_roles_file

DEFAULT_MAX_VELOCITY_RAD_S = 5.0
"""Servo speed limit (rad/s) given to a model that states none: about a Dynamixel XM430's no-load speed
(46 rpm ≈ 4.8 rad/s, Robotis OP3's servo) rounded up; set ``<numeric name="max_joint_velocity">`` to your
servos' figure."""

STATUSES: tuple[str, ...] = ("ok", "derived", "warning", "refused", "fails")
"""``ok`` kept; ``derived`` fixed by ``robots add``; ``warning`` kept with a default; ``refused`` cannot be
derived (nothing is added); ``fails`` the conformed robot fails a simulated test (``robots check`` exits
1)."""


@dataclass(frozen=True)
class Finding:
    """One convention's outcome, a :data:`STATUSES` value and one line saying why."""

    convention: str
    status: str
    message: str


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int, default: str) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"{default}{i}"


def joint_torque_limit(model: mujoco.MjModel, actuator: int) -> np.ndarray | None:
    """``(2,)`` the ``actuatorfrcrange`` (N·m) of the hinge ``actuator`` drives, or None when it has none."""
    j = int(model.actuator_trnid[actuator, 0])
    if model.actuator_trntype[actuator] != mujoco.mjtTrn.mjTRN_JOINT or not model.jnt_actfrclimited[j]:
        return None
    rng = np.array(model.jnt_actfrcrange[j], dtype=float)
    return rng if rng[1] > 0 else None


@dataclass(frozen=True)
class Folder:
    """A robot folder's parsed scene and compiled model, with the joint facts several checks read."""

    path: Path
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    home_key: str | None

    @functools.cached_property
    def hinges(self) -> list[int]:
        """Joint ids of the hinges, in model order."""
        m = self.model
        return [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]

    @functools.cached_property
    def free(self) -> list[int]:
        """Joint ids of the free joints."""
        m = self.model
        return [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]

    @functools.cached_property
    def jname(self) -> dict[int, str]:
        """Hinge id -> name."""
        return {j: _name(self.model, mujoco.mjtObj.mjOBJ_JOINT, j, "joint") for j in self.hinges}

    @functools.cached_property
    def motors(self) -> list[str]:
        """Names of the joint actuators that are not position servos (torque motors)."""
        m = self.model
        return [_name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a, "actuator") for a in range(m.nu)
                if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                and not (m.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE
                         and m.actuator_biasprm[a, 1] < 0)]

    @functools.cached_property
    def undriven(self) -> list[str]:
        """Hinges without exactly one joint actuator."""
        m = self.model
        driven = [int(m.actuator_trnid[a, 0]) for a in range(m.nu)
                  if m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT]
        return [self.jname[j] for j in self.hinges if driven.count(j) != 1]

    @property
    def servos_ok(self) -> bool:
        """One position servo per hinge and nothing else."""
        return not self.motors and not self.undriven and self.model.nu == len(self.hinges)


Check = Callable[[Folder], list[Finding]]


def _physics(f: Folder) -> list[Finding]:
    problems = physics_problems(f.model)
    if problems:
        return [Finding("physics settings", "refused", "; ".join(problems))]
    return [Finding("physics settings", "ok", f"timestep {f.model.opt.timestep:g} s, "
                    f"{f.model.opt.iterations} solver iterations")]


def _assets(f: Folder) -> list[Finding]:
    problems = asset_problems(f.spec, f.path)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        return [Finding("asset files", "refused", problems[0] + more)]
    return [Finding("asset files", "ok", "every mesh and texture file is inside the folder")]


def _floor(f: Folder) -> list[Finding]:
    m = f.model
    planes = [g for g in range(m.ngeom)
              if m.geom_bodyid[g] == 0 and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    return [Finding("floor", "ok", "a floor plane in the world") if planes else
            Finding("floor", "derived", "no floor plane in the world body: a plane at z = 0 is added")]


def _free_joint(f: Folder) -> list[Finding]:
    return [Finding("free joint", "ok", "the torso floats on a free joint") if f.free else
            Finding("free joint", "refused", "no free joint: imitate needs a floating base (add <freejoint/> "
                    "to the torso body)")]


def _hinges_only(f: Folder) -> list[Finding]:
    others = [j for j in range(f.model.njnt) if j not in f.hinges and j not in f.free]
    if not others:
        return []
    return [Finding("hinges only", "refused", f"{len(others)} joints are neither hinge nor the free joint "
                    "(slide or ball): imitate drives hinges only")]


def _position_actuators(f: Folder) -> list[Finding]:
    if f.motors:
        shown = f"{', '.join(f.motors[:4])}{', ...' if len(f.motors) > 4 else ''}"
        return [Finding("position actuators", "refused",
                        f"{len(f.motors)} actuators are not position servos (torque motors: {shown}); "
                        "imitate plays servo targets and cannot choose gains for you: wrap each hinge in a "
                        "<position> actuator with kp/kv you have checked, then run 'robots check' again")]
    if not f.servos_ok:
        return [Finding("position actuators", "refused", "every hinge needs exactly one actuator; not so "
                        f"for: {', '.join(f.undriven) or '-'} ({f.model.nu} actuators, "
                        f"{len(f.hinges)} hinges)")]
    return [Finding("position actuators", "ok", f"one position servo per hinge ({len(f.hinges)})")]


def _actuator_order(f: Folder) -> list[Finding]:
    if not f.servos_ok:
        return []
    m = f.model
    order = [int(m.actuator_trnid[a, 0]) for a in range(m.nu)]
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(m.nu)]
    if order != f.hinges:
        return [Finding("actuator order", "refused", "actuator k must drive hinge k: reorder the <actuator> "
                        "block to the joints' order")]
    if names != [f.jname[j] for j in f.hinges]:
        return [Finding("actuator names", "derived", "actuators are renamed after their joints "
                        f"(e.g. {names[0]!r} -> {f.jname[f.hinges[0]]!r})")]
    return [Finding("actuator names", "ok", "actuators are named after their joints")]


def _torque_limits(f: Folder) -> list[Finding]:
    if not f.servos_ok:
        return []
    m = f.model
    no_range = [a for a in range(m.nu) if not m.actuator_forcerange[a, 1] > 0]
    from_joint = [a for a in no_range if joint_torque_limit(m, a) is not None]
    if len(from_joint) < len(no_range):
        return [Finding("torque limits", "warning", f"{len(no_range) - len(from_joint)} actuators have no "
                        "forcerange and their joints no actuatorfrcrange: their torque is not limited (it "
                        "reads as 0 N·m in 'robots show'); give each servo its stall torque")]
    if from_joint:
        return [Finding("torque limits", "derived", f"{len(from_joint)} actuators have no forcerange: each "
                        "takes its joint's actuatorfrcrange (the limit MuJoCo already applies)")]
    return []


def _joint_ranges(f: Folder) -> list[Finding]:
    m = f.model
    unlimited = [j for j in f.hinges if not m.jnt_limited[j]]
    if not unlimited:
        return []
    ctrl = {int(m.actuator_trnid[a, 0]) for a in range(m.nu)
            if m.actuator_ctrllimited[a] and m.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT}
    bare = [f.jname[j] for j in unlimited if j not in ctrl]
    if bare:
        return [Finding("joint ranges", "refused", f"hinges without a range and without a servo ctrlrange: "
                        f"{', '.join(bare)}; give each joint its range")]
    return [Finding("joint ranges", "derived", f"{len(unlimited)} hinges have no range: each takes its "
                    "servo's ctrlrange (the targets the servo accepts)")]


def _home_keyframe(f: Folder) -> list[Finding]:
    keys = [mujoco.mj_id2name(f.model, mujoco.mjtObj.mjOBJ_KEY, k) or "" for k in range(f.model.nkey)]
    if "home" in keys:
        return [Finding("home keyframe", "ok", "keyframe 'home'")]
    if f.home_key is not None:
        if f.home_key in keys:
            return [Finding("home keyframe", "derived", f"keyframe {f.home_key!r} is copied as 'home'")]
        return [Finding("home keyframe", "refused", f"no keyframe {f.home_key!r}; keyframes: "
                        f"{', '.join(keys) or 'none'}")]
    hint = f" (keyframes: {', '.join(keys)}; pass --home-key KEY to use one)" if keys else ""
    return [Finding("home keyframe", "derived", "no keyframe 'home': one is derived from the reference pose, "
                    f"upright and lowered onto the floor{hint}")]


def _head_site(f: Folder) -> list[Finding]:
    if mujoco.mj_name2id(f.model, mujoco.mjtObj.mjOBJ_SITE, "head") >= 0:
        return [Finding("head site", "ok", "site 'head'")]
    return [Finding("head site", "derived", "no site 'head': one is put at the top centre of the head body's "
                    "geoms")]


def _speed_limit(f: Folder) -> list[Finding]:
    if mujoco.mj_name2id(f.model, mujoco.mjtObj.mjOBJ_NUMERIC, "max_joint_velocity") >= 0:
        return [Finding("servo speed limit", "ok", "numeric 'max_joint_velocity'")]
    return [Finding("servo speed limit", "warning", "no <numeric name='max_joint_velocity'>: the documented "
                    f"default {DEFAULT_MAX_VELOCITY_RAD_S:g} rad/s is used; set your servos' speed")]


def _roles(f: Folder) -> list[Finding]:
    """The derived limbs (at the home keyframe when there is one) and what the folder's roles file changes."""
    if not f.free:
        return []
    m = f.model
    key = f.home_key if f.home_key is not None else "home"
    has_key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, key) >= 0
    try:
        roles = derive_roles(m, np.array(m.key(key).qpos) if has_key else None)
    except RoleError as e:
        return [Finding("limbs", "refused", str(e))]
    out = [Finding("limbs", "ok", "derived limbs: " + "; ".join(
        f"{limb} {len(c)} hinges" for limb, c in roles.chains.items() if c))]
    path = f.path / ROLES_FILE
    if path.is_file():
        try:
            _, changes = apply_roles_file(roles, path)
        except RolesFileError as e:
            return [*out, Finding("roles file", "refused", str(e))]
        what = "; ".join(changes) if changes else "changes none of the derived roles"
        out.append(Finding("roles file", "ok", f"{ROLES_FILE} present: {what}"))
    return out


CHECKS: tuple[Check, ...] = (_physics, _assets, _floor, _free_joint, _hinges_only, _position_actuators,
                             _actuator_order, _torque_limits, _joint_ranges, _home_keyframe, _head_site,
                             _speed_limit, _roles)
"""Every static convention, in the order ``robots check`` reports them (the standing test comes after)."""


def findings(folder: Folder) -> list[Finding]:
    """The findings of every row of :data:`CHECKS`, in order."""
    return [finding for check in CHECKS for finding in check(folder)]
