"""Check a Menagerie-style robot folder against imitate's conventions, and derive what can be derived.

The conventions are those of :mod:`robots.spec`. For each one :func:`check_folder` says whether the model
keeps it, breaks it in a way :func:`conform` derives a fix for, or breaks it in a way that cannot be
derived (then the robot is refused, with what to do):

======================  =================================================================================
convention              when broken
======================  =================================================================================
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
holds home              a warning when the conformed robot, holding ``home``, sinks below
                        :data:`HOLD_FRACTION` of its head height within :data:`HOLD_S` (Booster T1)
torque limits           an actuator without ``forcerange`` takes its joint's ``actuatorfrcrange`` (G1, T1);
                        a warning when neither is given (the torque is then unlimited)
roles file              optional ``roles.toml`` (:mod:`robots.roles_file`): reported with what it changes in
                        the derived roles; refused when a name, limb or axis in it is wrong
======================  =================================================================================
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from robots.roles import RoleError, derive_roles
from robots.roles_file import ROLES_FILE, RolesFileError, apply_roles_file

DEFAULT_MAX_VELOCITY_RAD_S = 5.0
"""Servo speed limit (rad/s) given to a model that states none: about a Dynamixel XM430's no-load speed
(46 rpm ≈ 4.8 rad/s, Robotis OP3's servo) rounded up; set ``<numeric name="max_joint_velocity">`` to your
servos' figure."""

HOLD_S = 10.0
"""Seconds the conformed robot must hold its home pose in ``robots check`` (the 10 s standing test)."""

HOLD_FRACTION = 0.95
"""Holding home, the head must stay above this fraction of its home height (the engine's fall threshold,
0.6, is far lower: this asks that the robot stand still, not merely not fall)."""

FLOOR_CLEARANCE_M = 0.001
"""Gap (m) between the lowest geom and the floor in a derived home keyframe."""


@dataclass(frozen=True)
class Finding:
    """One convention's outcome: ``ok``, ``derived`` (fixed by :func:`conform`), ``warning`` or
    ``refused``."""

    convention: str
    status: str
    message: str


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


def _joint_torque_limit(model: mujoco.MjModel, actuator: int) -> np.ndarray | None:
    """``(2,)`` the ``actuatorfrcrange`` (N·m) of the hinge ``actuator`` drives, or None when it has none."""
    j = int(model.actuator_trnid[actuator, 0])
    if model.actuator_trntype[actuator] != mujoco.mjtTrn.mjTRN_JOINT or not model.jnt_actfrclimited[j]:
        return None
    rng = np.array(model.jnt_actfrcrange[j], dtype=float)
    return rng if rng[1] > 0 else None


def check_folder(folder: Path, home_key: str | None = None) -> list[Finding]:
    """Every convention of the robot in ``folder``, kept or broken; raises :class:`RobotRefusedError` only
    when the folder has no compilable ``scene.xml``. When nothing is refused, the last finding says whether
    the conformed robot holds its home pose (:func:`_holds_home`)."""
    return _check_and_conform(folder, home_key)[0]


def _check_and_conform(folder: Path, home_key: str | None) -> tuple[list[Finding], mujoco.MjSpec | None]:
    """The findings and, unless a convention is refused, the conformed scene (in memory)."""
    findings = _conventions(folder, home_key)
    if any(f.status == "refused" for f in findings):
        return findings, None
    spec = _conformed_spec(folder, home_key, findings)
    findings.append(_holds_home(spec.compile()))
    return findings, spec


def _holds_home(model: mujoco.MjModel) -> Finding:
    """Whether the conformed robot, its servos holding the ``home`` pose, keeps its head within
    :data:`HOLD_FRACTION` of its home height for :data:`HOLD_S` seconds (plain MuJoCo steps at the scene's
    timestep). A robot that cannot is no student: every motion played on it "falls" (Menagerie's Booster T1
    sinks within 2 s from its own ``home`` keyframe)."""
    data = mujoco.MjData(model)
    key = model.key("home")
    mujoco.mj_resetDataKeyframe(model, data, key.id)
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    data.ctrl[:] = [data.qpos[model.jnt_qposadr[j]] for j in hinges]
    mujoco.mj_forward(model, data)
    site = model.site("head").id
    z0 = float(data.site_xpos[site][2])
    steps = round(HOLD_S / model.opt.timestep)
    for k in range(steps):
        mujoco.mj_step(model, data)
        z = float(data.site_xpos[site][2])
        if z < HOLD_FRACTION * z0:
            return Finding("holds home", "warning", f"holding its home pose the head sinks from {z0:.3f} m "
                           f"to {z:.3f} m at {(k + 1) * model.opt.timestep:.2f} s: every motion played on "
                           "this robot falls; pick a standing keyframe (--home-key) or check the servo gains")
    return Finding("holds home", "ok", f"holds its home pose for {HOLD_S:g} s (head at {z0:.3f} m)")


def _conventions(folder: Path, home_key: str | None) -> list[Finding]:
    """The findings of every convention but the last (:func:`check_folder`)."""
    spec = _load(folder)
    model = spec.compile()
    out: list[Finding] = []
    planes = [g for g in range(model.ngeom)
              if model.geom_bodyid[g] == 0 and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
    out.append(Finding("floor", "ok", "a floor plane in the world") if planes else
               Finding("floor", "derived", "no floor plane in the world body: a plane at z = 0 is added"))
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    out.append(Finding("free joint", "ok", "the torso floats on a free joint") if free else
               Finding("free joint", "refused", "no free joint: imitate needs a floating base (add "
                       "<freejoint/> to the torso body)"))
    hinges = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    jname = {j: mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j) or f"joint{j}" for j in hinges}
    others = [j for j in range(model.njnt) if j not in hinges and j not in free]
    if others:
        out.append(Finding("hinges only", "refused", f"{len(others)} joints are neither hinge nor the free "
                           "joint (slide or ball): imitate drives hinges only"))
    driven: dict[int, list[int]] = {}
    motors: list[str] = []
    for a in range(model.nu):
        if model.actuator_trntype[a] != mujoco.mjtTrn.mjTRN_JOINT:
            continue
        driven.setdefault(int(model.actuator_trnid[a, 0]), []).append(a)
        if not (model.actuator_biastype[a] == mujoco.mjtBias.mjBIAS_AFFINE and model.actuator_biasprm[a,
                                                                                                      1] < 0):
            motors.append(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) or f"actuator{a}")
    undriven = [jname[j] for j in hinges if len(driven.get(j, [])) != 1]
    if motors:
        out.append(Finding("position actuators", "refused",
                           f"{len(motors)} actuators are not position servos (torque motors: "
                           f"{', '.join(motors[:4])}{', ...' if len(motors) > 4 else ''}); imitate plays "
                           "servo targets and cannot choose gains for you: wrap each hinge in a <position> "
                           "actuator with kp/kv you have checked, then run 'robots check' again"))
    elif undriven or model.nu != len(hinges):
        out.append(Finding("position actuators", "refused",
                           "every hinge needs exactly one actuator; not so for: "
                           f"{', '.join(undriven) or '-'} ({model.nu} actuators, {len(hinges)} hinges)"))
    else:
        out.append(Finding("position actuators", "ok", f"one position servo per hinge ({len(hinges)})"))
        order = [int(model.actuator_trnid[a, 0]) for a in range(model.nu)]
        names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in range(model.nu)]
        if order != hinges:
            out.append(Finding("actuator order", "refused", "actuator k must drive hinge k: reorder the "
                               "<actuator> block to the joints' order"))
        elif names != [jname[j] for j in hinges]:
            out.append(Finding("actuator names", "derived", "actuators are renamed after their joints "
                               f"(e.g. {names[0]!r} -> {jname[hinges[0]]!r})"))
        else:
            out.append(Finding("actuator names", "ok", "actuators are named after their joints"))
        no_range = [a for a in range(model.nu) if not model.actuator_forcerange[a, 1] > 0]
        from_joint = [a for a in no_range if _joint_torque_limit(model, a) is not None]
        if len(from_joint) < len(no_range):
            out.append(Finding("torque limits", "warning", f"{len(no_range) - len(from_joint)} actuators "
                               "have no forcerange and their joints no actuatorfrcrange: their torque is not "
                               "limited (it reads as 0 N·m in 'robots show'); give each servo its stall "
                               "torque"))
        elif from_joint:
            out.append(Finding("torque limits", "derived", f"{len(from_joint)} actuators have no forcerange: "
                               "each takes its joint's actuatorfrcrange (the limit MuJoCo already applies)"))
    unlimited = [j for j in hinges if not model.jnt_limited[j]]
    if unlimited:
        ctrl = {int(model.actuator_trnid[a, 0]): a for a in range(model.nu)
                if model.actuator_ctrllimited[a] and model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT}
        bare = [jname[j] for j in unlimited if j not in ctrl]
        if bare:
            out.append(Finding("joint ranges", "refused", f"hinges without a range and without a servo "
                               f"ctrlrange: {', '.join(bare)}; give each joint its range"))
        else:
            out.append(Finding("joint ranges", "derived", f"{len(unlimited)} hinges have no range: each "
                               "takes its servo's ctrlrange (the targets the servo accepts)"))
    keys = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_KEY, k) or "" for k in range(model.nkey)]
    if "home" in keys:
        out.append(Finding("home keyframe", "ok", "keyframe 'home'"))
    elif home_key is not None:
        if home_key in keys:
            out.append(Finding("home keyframe", "derived", f"keyframe {home_key!r} is copied as 'home'"))
        else:
            out.append(Finding("home keyframe", "refused", f"no keyframe {home_key!r}; keyframes: "
                               f"{', '.join(keys) or 'none'}"))
    else:
        hint = f" (keyframes: {', '.join(keys)}; pass --home-key KEY to use one)" if keys else ""
        out.append(Finding("home keyframe", "derived",
                           "no keyframe 'home': one is derived from the reference "
                           f"pose, upright and lowered onto the floor{hint}"))
    has_head = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "head") >= 0
    out.append(Finding("head site", "ok", "site 'head'") if has_head else
               Finding("head site", "derived", "no site 'head': one is put at the top centre of the head "
                       "body's geoms"))
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, "max_joint_velocity") >= 0:
        out.append(Finding("servo speed limit", "ok", "numeric 'max_joint_velocity'"))
    else:
        out.append(Finding("servo speed limit", "warning", "no <numeric name='max_joint_velocity'>: the "
                           f"documented default {DEFAULT_MAX_VELOCITY_RAD_S:g} rad/s is used; set your "
                           "servos' speed"))
    if free:
        out.extend(_roles_findings(folder, model, home_key))
    return out


def _roles_findings(folder: Path, model: mujoco.MjModel, home_key: str | None) -> list[Finding]:
    """The derived limbs (at the home keyframe when there is one) and what the folder's roles file changes."""
    key = home_key if home_key is not None else "home"
    has_key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, key) >= 0
    try:
        roles = derive_roles(model, np.array(model.key(key).qpos) if has_key else None)
    except RoleError as e:
        return [Finding("limbs", "refused", str(e))]
    out = [Finding("limbs", "ok", "derived limbs: " + "; ".join(
        f"{limb} {len(c)} hinges" for limb, c in roles.chains.items() if c))]
    path = folder / ROLES_FILE
    if path.is_file():
        try:
            _, changes = apply_roles_file(roles, path)
        except RolesFileError as e:
            return [*out, Finding("roles file", "refused", str(e))]
        what = "; ".join(changes) if changes else "changes none of the derived roles"
        out.append(Finding("roles file", "ok", f"{ROLES_FILE} present: {what}"))
    return out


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
    """Copy the robot folder to ``dest`` and write there a ``scene.xml`` that keeps every convention (the
    original scene is kept as ``scene.orig.xml``). Raises :class:`RobotRefusedError` naming every convention
    that cannot be derived, before anything is written."""
    findings, spec = _check_and_conform(folder, home_key)
    refused = [f for f in findings if f.status == "refused"]
    if refused or spec is None:
        raise RobotRefusedError(f"{folder}: " + "; ".join(f"{f.convention}: {f.message}" for f in refused))
    if dest.exists():
        raise RobotRefusedError(f"{dest} exists already: remove it, or add the robot under another --name")
    xml = spec.to_xml()
    shutil.copytree(folder, dest)
    (dest / "scene.xml").rename(dest / "scene.orig.xml")
    (dest / "scene.xml").write_text(xml)
    return findings


def _conformed_spec(folder: Path, home_key: str | None, findings: list[Finding]) -> mujoco.MjSpec:
    """The folder's scene with every derivable convention fixed (nothing refused in ``findings``)."""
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
        limit = _joint_torque_limit(model, a)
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
