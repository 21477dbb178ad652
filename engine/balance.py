"""Balance measures: the support polygon, the support margin, the ZMP and the centre of mass (numpy + mujoco).

All positions are in the world frame in metres; the floor is the plane z = 0 (a floor slope is modelled by
tilting gravity, :mod:`engine.perturb`), so "ground projection" means dropping z.

- The **support polygon** is the convex hull of the points that support the robot, projected on the floor.
  In the simulator (:class:`BalanceSensors`) these are the sole points of the feet that touch the floor.
- The **support margin** of a point (the CoM's ground projection, or the ZMP) is its signed distance (m) to
  the edge of that polygon: positive inside, negative outside. A degenerate polygon (one point, or points on
  a line) has no inside, so every point gets minus its distance to it (0 on it). No point at all: ``-inf``.
- The **ZMP** (zero moment point) is the point of the floor about which the contact forces have no moment
  parallel to the floor; for contacts on the floor it is the centre of pressure, the normal-force-weighted
  mean of the contact points. :func:`zmp_xy` computes it from the contact points and the world-frame contact
  forces that MuJoCo's ``mj_contactForce`` gives (:func:`floor_contacts`).

:func:`support_margins` is the vectorised form the simulator uses on every sampled step of a batch at once: it
takes the contact points as a padded array with a validity mask and needs no explicit hull. For a point ``p``
and a point set ``S`` the signed distance to the edge of ``conv(S)`` is ``min over unit u of (h(u) - u.p)``,
``h(u) = max over s in S of u.s`` (inside: the nearest edge's normal attains it; outside: the direction from
the nearest point of the hull to ``p``, by duality). That nearest feature is an edge or a vertex, so the
minimum over the normals of every pair of points and the directions from every point to ``p`` is exact.
"""

from __future__ import annotations

import mujoco
import numpy as np

from motions.support import convex_hull

_EPS = 1e-12


def support_polygon(points_xy: np.ndarray) -> np.ndarray:
    """Convex hull ``(k, 2)`` of contact points ``(n, 2)`` (m), counter-clockwise, no repeated vertex; a
    segment gives ``k = 2``, a single point ``k = 1``, no points ``k = 0``
    (:func:`motions.support.convex_hull`, the one hull the retargeter uses too)."""
    return convex_hull(points_xy)


def support_margin(point_xy: np.ndarray, hull: np.ndarray) -> float:
    """Signed distance (m) from ``point_xy (2,)`` to the edge of the convex polygon ``hull (k, 2)``: positive
    inside, negative outside; a degenerate hull (``k <= 2``) gives minus the distance to it; ``k = 0`` gives
    ``-inf``. ``hull`` may be any point set: its convex hull is meant."""
    h = np.asarray(hull, dtype=float).reshape(-1, 2)
    return float(support_margins(h[None], np.ones((1, len(h)), dtype=bool),
                                 np.asarray(point_xy, dtype=float).reshape(1, 2))[0])


def support_margins(points_xy: np.ndarray, valid: np.ndarray, point_xy: np.ndarray) -> np.ndarray:
    """Vectorised :func:`support_margin`: ``(...)`` margins (m) of ``point_xy (..., 2)`` to the convex hulls
    of the valid rows of ``points_xy (..., n, 2)`` (``valid (..., n)`` bool; invalid rows are ignored).

    Exact (see the module docstring); cost ``O(n^3)`` per point, meant for the few contact points of a robot's
    feet (n <= 8 or so).
    """
    pts = np.asarray(points_xy, dtype=float)
    ok = np.asarray(valid, dtype=bool)
    p = np.asarray(point_xy, dtype=float)
    n = pts.shape[-2]
    if n == 0:
        return np.full(p.shape[:-1], -np.inf)
    q = pts - p[..., None, :]  # the points seen from p: h(u) - u.p = max over points of u.q
    qx, qy = q[..., 0], q[..., 1]
    i, j = np.triu_indices(n, 1)
    # pair normals (ey, -ex): the margin along +n is max_m n.q_m, along -n it is -min_m n.q_m
    nx = qy[..., j] - qy[..., i]
    ny = qx[..., i] - qx[..., j]
    length = np.sqrt(nx * nx + ny * ny)
    pair_ok = ok[..., i] & ok[..., j] & (length > _EPS)
    dots = nx[..., :, None] * qx[..., None, :] + ny[..., :, None] * qy[..., None, :]
    hi = np.where(ok[..., None, :], dots, -np.inf).max(axis=-1)
    lo = np.where(ok[..., None, :], dots, np.inf).min(axis=-1)
    inv = 1.0 / np.where(pair_ok, length, 1.0)
    edge = np.where(pair_ok, np.minimum(hi, -lo) * inv, np.inf).min(axis=-1, initial=np.inf)
    # directions from each point to p (u = -q/|q|): value max_m (-q_n.q_m)/|q_n|
    r2 = qx * qx + qy * qy
    vok = ok & (r2 > _EPS * _EPS)
    vd = -(qx[..., :, None] * qx[..., None, :] + qy[..., :, None] * qy[..., None, :])
    vmax = np.where(ok[..., None, :], vd, -np.inf).max(axis=-1) / np.sqrt(np.where(vok, r2, 1.0))
    vert = np.where(vok, vmax, np.inf).min(axis=-1)
    val = np.minimum(edge, vert)
    # no usable direction: no point at all (-inf), or every point is p itself (0)
    any_pt = ok.any(axis=-1)
    return np.where(np.isinf(val) & (val > 0), np.where(any_pt, 0.0, -np.inf), val)


def zmp_xy(points: np.ndarray, forces: np.ndarray, floor_z_m: float = 0.0) -> np.ndarray:
    """ZMP ``(2,)`` (m) on the plane ``z = floor_z_m`` of point contact forces ``forces (n, 3)`` (N, world
    frame, acting on the robot) at ``points (n, 3)`` (m, world frame); ``(nan, nan)`` if the total vertical
    force is not positive (no support).

    The moment of the forces about a point ``(x, y, floor_z_m)`` has no horizontal component at
    ``x = sum(f_z p_x - (p_z - z0) f_x) / sum(f_z)``, ``y = sum(f_z p_y - (p_z - z0) f_y) / sum(f_z)``.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    f = np.asarray(forces, dtype=float).reshape(-1, 3)
    fz = f[:, 2].sum()
    if not fz > 0:
        return np.array([np.nan, np.nan])
    h = p[:, 2] - floor_z_m
    return np.array([(f[:, 2] * p[:, 0] - h * f[:, 0]).sum() / fz,
                     (f[:, 2] * p[:, 1] - h * f[:, 1]).sum() / fz])


def floor_contacts(model: mujoco.MjModel, data: mujoco.MjData, floor_geom: str = "floor"
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The robot-floor contacts of ``data`` (after ``mj_forward`` or ``mj_step``): points ``(n, 3)`` (m) and
    the forces on the robot ``(n, 3)`` (N), world frame (``mj_contactForce`` rotated out of the contact
    frame). Contacts with no normal force (within the margin, not pressing) are left out."""
    floor = model.geom(floor_geom).id
    pts, frc = [], []
    f6 = np.zeros(6)
    for k in range(data.ncon):
        c = data.contact[k]
        g0, g1 = int(c.geom[0]), int(c.geom[1])
        if floor not in (g0, g1):
            continue
        mujoco.mj_contactForce(model, data, k, f6)
        if f6[0] <= 0:
            continue
        world = np.asarray(c.frame).reshape(3, 3).T @ f6[:3]  # on geom 1, normal from geom 0 to geom 1
        pts.append(np.array(c.pos))
        frc.append(world if g0 == floor else -world)
    return np.array(pts).reshape(-1, 3), np.array(frc).reshape(-1, 3)


def com_xy(model: mujoco.MjModel, data: mujoco.MjData, root_body: int = 1) -> np.ndarray:
    """Ground projection ``(2,)`` (m) of the centre of mass of ``root_body``'s subtree (the whole robot for
    the floating base) in ``data`` (after ``mj_forward`` or ``mj_kinematics`` + ``mj_comPos``)."""
    return np.array(data.subtree_com[root_body, :2])


# ------------------------------------------------------------------------------------ simulator sensors
COM_SENSOR = "imitate_com"
"""``subtreecom`` sensor of the floating base: the robot's centre of mass (m, world)."""
COP_SENSOR = "imitate_floor_cop"
"""``contact`` sensor, robot subtree against the floor, reduced to the net force: its position is the
centre of pressure of the floor contacts (the ZMP on the floor)."""
FOOT_SENSOR = "imitate_foot_{}"
"""Per foot: a ``contact`` sensor (found) of the foot body against the floor; its sole points are sites
``imitate_foot_{body}_{i}`` with ``framepos`` sensors of the same name."""
_DATA_FOUND, _DATA_FOUND_FORCE_POS = 1, 1 | 2 | 16  # mjtConDataField bits: found, force, pos
_REDUCE_NETFORCE = 3
_SOLE_TOL_M = 1e-4  # home contact points closer than this are one sole point


def find_feet(model: mujoco.MjModel, data: mujoco.MjData, floor_geom: str) -> dict[str, np.ndarray]:
    """The robot's feet: every body that touches the floor in ``data`` (the robot standing at home, after
    ``mj_forward``), with its **sole points** ``(m, 3)``: its floor contact points there, in the body's frame
    (m). A foot that touches the floor later supports the robot over the hull of its sole points."""
    floor = model.geom(floor_geom).id
    feet: dict[str, list[np.ndarray]] = {}
    for k in range(data.ncon):
        c = data.contact[k]
        g0, g1 = int(c.geom[0]), int(c.geom[1])
        if floor not in (g0, g1) or g0 == g1:
            continue
        body = int(model.geom_bodyid[g1 if g0 == floor else g0])
        local = data.xmat[body].reshape(3, 3).T @ (np.asarray(c.pos) - data.xpos[body])
        feet.setdefault(str(model.body(body).name), []).append(local)
    out = {}
    for name, pts in feet.items():
        p = np.array(pts)
        keep = [i for i in range(len(p))
                if not any(np.linalg.norm(p[i] - p[j]) < _SOLE_TOL_M for j in range(i))]
        out[name] = p[keep]
    return out


def add_balance_sensors(spec: mujoco.MjSpec, root_body: str, floor_geom: str,
                        feet: dict[str, np.ndarray]) -> None:
    """Add the sensors above to ``spec`` (before compiling): ``root_body`` is the floating base (its subtree
    is the robot), ``floor_geom`` the floor plane, ``feet`` as :func:`find_feet` gives them."""
    spec.add_sensor(name=COM_SENSOR, type=mujoco.mjtSensor.mjSENS_SUBTREECOM,
                    objtype=mujoco.mjtObj.mjOBJ_BODY, objname=root_body)
    cop = spec.add_sensor(name=COP_SENSOR, type=mujoco.mjtSensor.mjSENS_CONTACT,
                          objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=root_body,
                          reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=floor_geom)
    cop.intprm[:3] = [_DATA_FOUND_FORCE_POS, _REDUCE_NETFORCE, 1]
    for body, pts in feet.items():
        name = FOOT_SENSOR.format(body)
        s = spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_CONTACT,
                            objtype=mujoco.mjtObj.mjOBJ_BODY, objname=body,
                            reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=floor_geom)
        s.intprm[:3] = [_DATA_FOUND, 0, 1]
        b = spec.body(body)
        for i, p in enumerate(pts):
            b.add_site(name=f"{name}_{i}", pos=[float(x) for x in p])
            spec.add_sensor(name=f"{name}_{i}", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=f"{name}_{i}")


class BalanceSensors:
    """Where the balance sensors are in ``sensordata``, and the margins computed from it.

    The **support polygon** of a step is the convex hull of the sole points of the feet that touch the floor
    (a foot on its toe edge still spans its sole: the CoM margin says whether the CoM is over the feet; the
    ZMP margin says whether a foot is tipping). Contacts of other bodies (hands, knees) are not support.

    Attributes:
        com: sensordata index of the CoM's x (then y, z).
        cop: index of the centre-of-pressure sensor (found, force, pos).
        feet: foot body names.
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        self.com = int(model.sensor_adr[model.sensor(COM_SENSOR).id])
        self.cop = int(model.sensor_adr[model.sensor(COP_SENSOR).id])
        prefix = FOOT_SENSOR.format("")
        self.feet: list[str] = []
        found, sites, owner = [], [], []
        for i in range(model.nsensor):
            name = model.sensor(i).name
            if name.startswith(prefix) and model.sensor_type[i] == mujoco.mjtSensor.mjSENS_CONTACT:
                self.feet.append(name[len(prefix):])
                found.append(int(model.sensor_adr[i]))
        for f, foot in enumerate(self.feet):
            k = 0
            while (sid := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR,
                                            f"{FOOT_SENSOR.format(foot)}_{k}")) >= 0:
                sites.append(int(model.sensor_adr[sid]))
                owner.append(f)
                k += 1
        self._found = np.array(found, dtype=np.intp)
        self._site = np.array(sites, dtype=np.intp)
        self._owner = np.array(owner, dtype=np.intp)

    def feet_down(self, sens: np.ndarray) -> np.ndarray:
        """``(..., feet)`` whether each foot touches the floor."""
        return sens[..., self._found] > 0

    def sole_points(self, sens: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sole points ``(..., m, 2)`` (m, xy world) of every foot and whether their foot is down ``(..., m)``
        from ``sens (..., nsensordata)``."""
        xy = np.stack([sens[..., self._site], sens[..., self._site + 1]], axis=-1)
        return xy, self.feet_down(sens)[..., self._owner]

    def sole_xyz(self, sens: np.ndarray) -> np.ndarray:
        """Sole points ``(..., m, 3)`` (m, world) of every foot (the foot of point ``i`` is
        ``feet[sole_owner[i]]``)."""
        return np.stack([sens[..., self._site + i] for i in range(3)], axis=-1)

    @property
    def sole_owner(self) -> np.ndarray:
        """``(m,)`` index in :attr:`feet` of each sole point's foot."""
        return self._owner.copy()

    def com_xy(self, sens: np.ndarray) -> np.ndarray:
        """``(..., 2)`` ground projection of the CoM (m)."""
        return sens[..., self.com:self.com + 2]

    def zmp_xy(self, sens: np.ndarray) -> np.ndarray:
        """``(..., 2)`` centre of pressure (m) = the ZMP on the flat floor; nan where nothing touches."""
        found = sens[..., self.cop] > 0
        return np.where(found[..., None], sens[..., self.cop + 4:self.cop + 6], np.nan)

    def com_margins(self, sens: np.ndarray) -> np.ndarray:
        """``(...)`` CoM support margins (m) of ``sens (..., nsensordata)``; nan where no foot is down."""
        pts, valid = self.sole_points(sens)
        m = support_margins(pts, valid, self.com_xy(sens))
        return np.where(valid.any(axis=-1), m, np.nan)

    def zmp_margins(self, sens: np.ndarray) -> np.ndarray:
        """``(...)`` ZMP support margins (m); nan where no foot is down or nothing presses on the floor."""
        pts, valid = self.sole_points(sens)
        z = self.zmp_xy(sens)
        m = support_margins(pts, valid, np.nan_to_num(z))
        return np.where(valid.any(axis=-1) & ~np.isnan(z[..., 0]), m, np.nan)
