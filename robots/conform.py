"""Check a Menagerie-style robot folder against imitate's conventions, and derive what can be derived.

The conventions are those of :mod:`robots.spec`. For each one :func:`check_folder` says whether the model
keeps it, breaks it in a way :func:`conform` derives a fix for, or breaks it in a way that cannot be
derived (then the robot is refused, with what to do). The static checks are the table
:data:`robots.conventions.CHECKS`; the standing test (``holds home``) runs last on the conformed robot:

======================  =================================================================================
convention              when broken
======================  =================================================================================
physics settings        refused when an ``<option>`` value is out of range (:mod:`robots.folder`: timestep
                        0.1-10 ms, 1-1000 solver iterations, finite gravity ...), naming the value and range
asset files             refused when a mesh or texture file lies outside the folder (an absolute meshdir)
a floor                 derived: a plane at z = 0 is added to the scene
a free joint (base)     refused: the torso cannot be found
position actuators      refused when an actuator is a torque motor (Unitree H1) or a hinge has none: wrap
                        each hinge in a ``<position>`` servo with gains you have checked, then add again
actuator k drives       actuators are renamed after their joints; refused when their order is not the
hinge k, named after it  hinges' order
joint ranges            a hinge without a range takes its servo's ``ctrlrange``; refused when it has none
``home`` keyframe       ``--home-key KEY`` copies keyframe KEY; otherwise derived: the model's reference
                        pose (``qpos0``, clipped to the joint ranges), upright, lowered onto the floor
``head`` site           derived: on the head's body (from :mod:`robots.roles`; when the model has no head
                        limb, the body whose geoms reach highest at home), at the top centre of its geoms
servo speed limit       derived with a warning: :data:`DEFAULT_MAX_VELOCITY_RAD_S`
holds home              ``fails`` (``robots check`` exits 1) when the conformed robot, holding ``home``,
                        sinks below :data:`HOLD_FRACTION` of its head height within :data:`HOLD_S` (Booster
                        T1), or its state turns NaN/Inf (the simulation diverges)
torque limits           an actuator without ``forcerange`` takes its joint's ``actuatorfrcrange`` (G1, T1);
                        a warning when neither is given (the torque is then unlimited)
roles file              optional ``roles.toml`` (:mod:`robots.roles_file`): reported with what it changes in
                        the derived roles; refused when a name, limb or axis in it is wrong
======================  =================================================================================
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from robots.conventions import DEFAULT_MAX_VELOCITY_RAD_S, Finding, Folder, findings, joint_torque_limit
from robots.folder import RobotFolderError, copy_folder
from robots.roles import derive_roles

__all__ = ["DEFAULT_MAX_VELOCITY_RAD_S", "FLOOR_CLEARANCE_M", "HOLD_FRACTION", "HOLD_S", "Finding",
           "RobotRefusedError", "check_folder", "conform"]

HOLD_S = 10.0
"""Seconds the conformed robot must hold its home pose in ``robots check`` (the 10 s standing test)."""

HOLD_FRACTION = 0.95
"""Holding home, the head must stay above this fraction of its home height (the engine's fall threshold,
0.6, is far lower: this asks that the robot stand still, not merely not fall)."""

FLOOR_CLEARANCE_M = 0.001
"""Gap (m) between the lowest geom and the floor in a derived home keyframe."""


class RobotRefusedError(ValueError):
    """A model that breaks a convention imitate cannot derive a fix for."""


def _scene_file(folder: Path) -> Path:
    scene = folder / "scene.xml"
    if not scene.is_file():
        raise RobotRefusedError(f"{folder}: no scene.xml (a Menagerie robot folder has one: robot + floor + "
                                "light)")
    return scene


def _load(folder: Path) -> mujoco.MjSpec:
    scene = _scene_file(folder)
    try:
        spec = mujoco.MjSpec.from_file(str(scene))
        spec.compile()
    except Exception as e:  # mujoco raises ValueError with the parser's message
        raise RobotRefusedError(f"{scene}: does not compile with mujoco {mujoco.__version__}: {e}") from None
    return spec


_BOX_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)


def _geom_points(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> np.ndarray:
    """``(n, 3)`` world points bounding geom ``g`` tightly: a mesh's vertices, else its bounding box's
    corners."""
    R = data.geom_xmat[g].reshape(3, 3)
    if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH and model.geom_dataid[g] >= 0:
        mesh = int(model.geom_dataid[g])
        adr, n = int(model.mesh_vertadr[mesh]), int(model.mesh_vertnum[mesh])
        local = np.asarray(model.mesh_vert[adr: adr + n], dtype=float)
    else:
        c, h = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        local = _BOX_SIGNS * h + c
    return local @ R.T + data.geom_xpos[g]


def _lowest_point_z(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Lowest world z (m) of any collision geom's bounding box; the floor plane excluded."""
    low = np.inf
    for g in range(model.ngeom):
        if model.geom_bodyid[g] == 0 or model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE:
            continue
        if model.geom_contype[g] == 0 and model.geom_conaffinity[g] == 0:
            continue
        c, h = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        corners = (_BOX_SIGNS * h + c) @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g]
        low = min(low, float(corners[:, 2].min()))
    return float(low)


def _top_of_body(model: mujoco.MjModel, data: mujoco.MjData, body: int) -> np.ndarray:
    """``(3,)`` point in ``body``'s frame at the top centre of its geoms: the height of the highest mesh
    vertex or primitive bounding-box corner, above the centre of their extent in x and y (a bounding sphere
    would put the point in the air: 4 cm above Robotis OP3's head)."""
    points = [_geom_points(model, data, g) for g in range(model.ngeom) if model.geom_bodyid[g] == body]
    if points:
        allp = np.vstack(points)
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        world = np.array([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), hi[2]])
    else:
        world = data.xpos[body]
    R = data.xmat[body].reshape(3, 3)
    return R.T @ (world - data.xpos[body])


def check_folder(folder: Path, home_key: str | None = None) -> list[Finding]:
    """Every convention of the robot in ``folder``, kept or broken; raises :class:`RobotRefusedError` only
    when the folder has no compilable ``scene.xml``. When nothing is refused, the last finding says whether
    the conformed robot holds its home pose (:func:`_holds_home`)."""
    return _check_and_conform(folder, home_key)[0]


def _check_and_conform(folder: Path, home_key: str | None) -> tuple[list[Finding], mujoco.MjSpec | None]:
    """The findings and, unless a convention is refused, the conformed scene (in memory)."""
    spec = _load(folder)
    found = findings(Folder(folder, spec, spec.compile(), home_key))
    if any(f.status == "refused" for f in found):
        return found, None
    conformed = _conformed_spec(folder, home_key, found)
    found.append(_holds_home(conformed.compile()))
    return found, conformed


_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
              mujoco.mjtWarning.mjWARN_BADQACC)


def _diverged(data: mujoco.MjData) -> bool:
    """Whether MuJoCo met a NaN, Inf or huge value in the state since ``data`` was reset (it then resets the
    state itself, so the head height alone would look healthy)."""
    return any(data.warning[int(w)].number > 0 for w in _BAD_STATE)


def _holds_home(model: mujoco.MjModel) -> Finding:
    """Whether the conformed robot, its servos holding the ``home`` pose, keeps its head within
    :data:`HOLD_FRACTION` of its home height for :data:`HOLD_S` seconds (plain MuJoCo steps at the scene's
    timestep). A robot that cannot is no student: every motion played on it "falls" (Menagerie's Booster T1
    sinks within 2 s from its own ``home`` keyframe): status ``fails``. A non-finite head height or state is
    a failure too, named as such."""
    data = mujoco.MjData(model)
    key = model.key("home")
    mujoco.mj_resetDataKeyframe(model, data, key.id)
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    data.ctrl[:] = [data.qpos[model.jnt_qposadr[j]] for j in hinges]
    mujoco.mj_forward(model, data)
    site = model.site("head").id
    z0 = float(data.site_xpos[site][2])
    if not np.isfinite(z0) or _diverged(data):
        return Finding("holds home", "fails", f"at the home pose the head height is {z0} m (the home "
                       "keyframe holds a NaN, Inf or huge value): fix the keyframe or pass --home-key")
    steps = round(HOLD_S / model.opt.timestep)
    for k in range(steps):
        mujoco.mj_step(model, data)
        z = float(data.site_xpos[site][2])
        t = (k + 1) * model.opt.timestep
        if not np.isfinite(z) or _diverged(data):
            return Finding("holds home", "fails", "holding its home pose the simulation diverges at "
                           f"{t:.2f} s (MuJoCo: NaN, Inf or huge value in the state): check the servo gains, "
                           "masses and timestep")
        if not z >= HOLD_FRACTION * z0:
            return Finding("holds home", "fails", f"holding its home pose the head sinks from {z0:.3f} m "
                           f"to {z:.3f} m at {t:.2f} s: every motion played on this robot falls; pick a "
                           "standing keyframe (--home-key) or check the servo gains")
    return Finding("holds home", "ok", f"holds its home pose for {HOLD_S:g} s (head at {z0:.3f} m)")


def _derive_home(spec: mujoco.MjSpec, model: mujoco.MjModel) -> np.ndarray:
    """``(nq,)`` reference pose, hinges clipped to range, base upright and lowered onto the floor."""
    qpos = np.array(model.qpos0, dtype=float)
    free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
    for j in range(model.njnt):
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE and model.jnt_limited[j]:
            a = model.jnt_qposadr[j]
            qpos[a] = np.clip(qpos[a], *model.jnt_range[j])
    adr = model.jnt_qposadr[free]
    qpos[adr + 3: adr + 7] = (1.0, 0.0, 0.0, 0.0)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    qpos[adr + 2] += FLOOR_CLEARANCE_M - _lowest_point_z(model, data)
    return qpos


def conform(folder: Path, dest: Path, home_key: str | None = None) -> list[Finding]:
    """Copy the robot folder to ``dest`` (:func:`robots.folder.copy_folder`: regular files inside the folder
    only, into a temporary folder renamed into place when complete) and write there a ``scene.xml`` that
    keeps every convention (the original scene is kept as ``scene.orig.xml``). Raises
    :class:`RobotRefusedError` naming every convention that cannot be derived, or the copy's problem, with
    nothing left at ``dest``."""
    found, spec = _check_and_conform(folder, home_key)
    refused = [f for f in found if f.status == "refused"]
    if refused or spec is None:
        raise RobotRefusedError(f"{folder / 'scene.xml'}: "
                                + "; ".join(f"{f.convention}: {f.message}" for f in refused))
    if dest.exists():
        raise RobotRefusedError(f"{dest} exists already: remove it, or add the robot under another --name")
    xml = spec.to_xml()

    def write_scene(tmp: Path, skipped: list[str]) -> None:
        (tmp / "scene.xml").rename(tmp / "scene.orig.xml")
        (tmp / "scene.xml").write_text(xml)
        try:
            mujoco.MjModel.from_xml_path(str(tmp / "scene.xml"))
        except ValueError as e:
            why = f" (skipped: {', '.join(skipped)})" if skipped else ""
            text = " ".join(str(e).split())
            raise RobotRefusedError(f"{folder}: the copied scene does not compile{why}: {text}") from None

    try:
        copy_folder(folder, dest, write_scene)
    except RobotFolderError as e:
        raise RobotRefusedError(str(e)) from None
    return found


def _conformed_spec(folder: Path, home_key: str | None, findings: list[Finding]) -> mujoco.MjSpec:
    """The folder's scene with every derivable convention fixed (nothing refused in ``findings``).

    One function (C901 14): the fixes edit one ``MjSpec`` in order (actuator names, joint ranges, force
    limits, floor, home keyframe, head site, velocity limit), and the head site is placed on the model
    compiled again with the home keyframe just added."""
    spec = _load(folder)
    model = spec.compile()
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    for a, j in zip(spec.actuators, hinges, strict=True):
        a.name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or a.name
    for a in range(model.nu):
        j = int(model.actuator_trnid[a, 0])
        if not model.jnt_limited[j] and model.actuator_ctrllimited[a]:
            joint = spec.joint(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j))
            joint.range = model.actuator_ctrlrange[a].copy()
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    for a in range(model.nu):
        limit = joint_torque_limit(model, a)
        if not model.actuator_forcerange[a, 1] > 0 and limit is not None:
            spec.actuators[a].forcerange = limit
            spec.actuators[a].forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    if not any(f.convention == "floor" and f.status == "ok" for f in findings):
        spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05])
    keys = {k.name: k for k in spec.keys}
    if "home" not in keys:
        if home_key is not None:
            src = model.key(home_key)
            spec.add_key(name="home", qpos=np.array(src.qpos), ctrl=np.array(src.ctrl))
        else:
            qpos = _derive_home(spec, model)
            ctrl = np.array([qpos[model.jnt_qposadr[j]] for j in hinges])
            spec.add_key(name="home", qpos=qpos, ctrl=ctrl)
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "head") < 0:
        model = spec.compile()
        data = mujoco.MjData(model)
        data.qpos[:] = model.key("home").qpos
        mujoco.mj_kinematics(model, data)
        roles = derive_roles(model, np.array(model.key("home").qpos))
        leaf = roles.leaves.get("head")
        if leaf is None:  # no head limb (G1's head is a mesh of its torso): the body reaching highest at home
            tops: dict[int, float] = {}
            for g in range(model.ngeom):
                b = int(model.geom_bodyid[g])
                if b > 0:
                    tops[b] = max(tops.get(b, -np.inf), float(_geom_points(model, data, g)[:, 2].max()))
            body = max(tops, key=lambda b: tops[b])
        else:
            body = model.body(leaf).id
        top = _top_of_body(model, data, body)
        spec.body(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)).add_site(name="head", pos=top)
    if not any(n.name == "max_joint_velocity" for n in spec.numerics):
        spec.add_numeric(name="max_joint_velocity", data=[DEFAULT_MAX_VELOCITY_RAD_S])
    spec.compile()
    return spec
