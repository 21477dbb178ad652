"""Feet on the floor: sole contact points of a foot and the convex support polygon they span.

Used by the balanced retargeter (:mod:`motions.balance_retarget`) to keep the centre of mass over the feet.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

SOLE_TOLERANCE_M = 0.003
"""Corners within this height (m) of a foot's lowest corner at home belong to its sole."""


def subtree(model: mujoco.MjModel, body: int) -> set[int]:
    """Body ``body`` and every body below it."""
    out = {body}
    for b in range(body + 1, model.nbody):
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out


def sole_points(model: mujoco.MjModel, data: mujoco.MjData, foot: int) -> np.ndarray:
    """The sole's corner points ``(n, 3)`` in the foot body's frame (m): the corners of the bounding boxes
    of the foot's colliding geoms (its body and the bodies below it) that lie within
    :data:`SOLE_TOLERANCE_M` of the lowest one, with ``data`` at the home pose after ``mj_kinematics``."""
    bodies = subtree(model, foot)
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
    corners = []
    for g in range(model.ngeom):
        colliding = model.geom_contype[g] or model.geom_conaffinity[g]
        if int(model.geom_bodyid[g]) not in bodies or not colliding:
            continue
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        local = centre + signs * half  # (8, 3) in the geom frame
        corners.append(local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g])
    if not corners:
        raise ValueError(f"body {model.body(foot).name!r} has no colliding geom to stand on")
    world = np.concatenate(corners)
    sole = world[world[:, 2] < world[:, 2].min() + SOLE_TOLERANCE_M]
    r = data.xmat[foot].reshape(3, 3)
    return np.asarray((sole - data.xpos[foot]) @ r)


@dataclass(frozen=True)
class Polygon:
    """A convex polygon as half-planes ``normals @ x <= offsets`` (``normals`` ``(k, 2)`` unit outward,
    ``offsets`` ``(k,)``, m) and its vertices ``(k, 2)`` counter-clockwise."""

    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray

    def margin(self, xy: np.ndarray) -> float:
        """Signed distance (m) of point ``xy`` inside the polygon (negative: outside)."""
        return float(np.min(self.offsets - self.normals @ xy))

    def pull_inside(self, xy: np.ndarray, margin_m: float) -> np.ndarray:
        """``xy`` if it lies at least ``margin_m`` inside; else the point where the segment from ``xy`` to the
        vertex centroid enters the polygon shrunk by ``margin_m`` (the centroid if the margin is too
        wide for the polygon)."""
        if self.margin(xy) >= margin_m:
            return np.asarray(xy, dtype=float)
        c = self.vertices.mean(axis=0)
        d = xy - c
        room = self.offsets - margin_m - self.normals @ c  # >= 0 where the centroid is inside the shrunk set
        if np.any(room < 0):
            return c
        along = self.normals @ d
        t = float(np.min(np.where(along > 1e-15, room / np.where(along > 1e-15, along, 1.0), np.inf)))
        return np.asarray(c + min(t, 1.0) * d)


def convex_hull(points_xy: np.ndarray) -> np.ndarray:
    """Convex hull ``(k, 2)`` of points ``(n, 2)`` (m), counter-clockwise, no repeated vertex.

    Andrew's monotone chain; collinear points are dropped, so a segment gives ``k = 2``, a single point (or
    all points equal) ``k = 1`` and no points ``k = 0``. (:func:`engine.balance.support_polygon` is this.)
    """
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    if len(p) == 0:
        return np.empty((0, 2))
    p = np.unique(p, axis=0)  # sorted by x, then y
    if len(p) <= 2:
        return p

    def chain(pts: np.ndarray) -> list[np.ndarray]:
        out: list[np.ndarray] = []
        for q in pts:
            while len(out) >= 2 and _cross(out[-2], out[-1], q) <= 0:
                out.pop()
            out.append(q)
        return out

    lower, upper = chain(p), chain(p[::-1])
    v = np.array(lower[:-1] + upper[:-1])
    return v if len(v) else p[:1]


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def hull(points: np.ndarray) -> Polygon:
    """Convex hull of ``(n, 2)`` points as a :class:`Polygon` (:func:`convex_hull` of the points rounded to
    1e-12 m); at least three points not on one line."""
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    v = convex_hull(np.array([[round(float(x), 12), round(float(y), 12)] for x, y in pts]))
    if len(v) < 3:
        raise ValueError("support polygon: fewer than three corners not on one line")
    edge = np.roll(v, -1, axis=0) - v
    n = np.stack([edge[:, 1], -edge[:, 0]], axis=1)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return Polygon(v, n, np.sum(n * v, axis=1))
