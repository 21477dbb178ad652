"""Drawing a robot's poses offscreen: the OpenGL context, the scene (floor, grid, sky, tints), the camera."""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from engine.render.options import BACKENDS, DEFAULT_GL, GL_ENV, VIEWS, RenderError, RenderOptions
from engine.render.play import Played

SKY_TOP_RGB = (178, 202, 230)
SKY_HORIZON_RGB = (240, 244, 249)
"""The sky gradient, top of the frame to the horizon (drawn where nothing was rendered)."""
FLOOR_M = 12.0
"""Half size (m) of the drawn floor, at least (a bigger robot: 10 x its height)."""
FLOOR_RGBA = (0.92, 0.92, 0.90, 1.0)
FLOOR_EMISSION = 0.55
MAX_VISUAL_FACES = 200_000
"""Above this many visual mesh triangles a robot is drawn with its collision shapes (``detail = "auto"``):
OP3's 929 166 take about 0.1 s a frame on a software renderer, its 6 284 collision ones 0.01 s."""
COLLISION_RGBA = (0.62, 0.63, 0.66, 1.0)
GRID_RGBA = (0.60, 0.62, 0.66, 1.0)
HEADLIGHT_AMBIENT = (0.45, 0.45, 0.45)
HEADLIGHT_DIFFUSE = (0.55, 0.55, 0.55)
"""The camera's headlight (MuJoCo's default: 0.1 ambient, 0.4 diffuse), brighter for a light picture."""
GRID_LINES = 12
"""Grid lines each side of the robot, each way."""
ROLE_RGB: dict[str, tuple[float, float, float]] = {
    "teacher": (0.30, 0.47, 0.80), "ideal": (0.28, 0.66, 0.40), "converted": (0.95, 0.52, 0.16)}
"""The robot's tint per row role (a ``motion`` row keeps the model's colours)."""
TINT = 0.7
"""Share of the role's colour in a tinted geom (the rest: the model's own colour)."""
COM_RGBA = (0.86, 0.08, 0.56, 1.0)
"""The centre-of-mass ground marker's colour (magenta: no row tint, the floor or the grid is near it)."""
SUPPORT_RGBA = (0.05, 0.22, 0.62, 1.0)
"""The support polygon's outline colour (navy: darker than the grid, unlike a black sole)."""
COM_RADIUS = 0.035
"""Radius of the centre-of-mass disc, as a share of the robot's standing height."""
SUPPORT_LINE_PX = 3.0
"""Width (pixels) of the support polygon's outline."""
MARK_Z_M = 0.002
"""Height (m) above the floor of the balance marks (above the grid, below a sole's thickness)."""
HIDDEN_MARK_ALPHA = 0.6
"""Opacity of a balance mark where the robot hides it (drawn through the robot)."""
MAX_MARK_GEOMS = 64
"""User geoms of the balance marks' scene: the CoM disc and the support polygon's edges."""

# ---------------------------------------------------------------------------------------------- drawing
def gl_backend() -> str:
    """The OpenGL backend to use: ``$MUJOCO_GL`` if set, else ``egl`` (and ``MUJOCO_GL`` is set to it)."""
    backend = os.environ.get(GL_ENV, "").strip().lower()
    if not backend:
        os.environ[GL_ENV] = backend = DEFAULT_GL
    return backend


def _context_class(backend: str) -> Any:
    """The backend's ``GLContext`` class, made safe to collect half-built: a context whose constructor failed
    (no OSMesa library, no EGL device) would otherwise print "Exception ignored in GLContext.__del__"."""
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    elif backend in ("glfw", "glx"):
        from mujoco.glfw import GLContext
    else:
        raise RenderError(f"{GL_ENV}={backend!r} is not an OpenGL backend MuJoCo knows; "
                          f"set {GL_ENV} to one of {', '.join(BACKENDS)}")

    class SafeContext(GLContext):
        def __del__(self) -> None:
            with contextlib.suppress(Exception):  # a half-built context has nothing to free
                super().__del__()

    return SafeContext


def _gl_context(width: int, height: int) -> Any:
    backend = gl_backend()
    try:
        cls = _context_class(backend)
        with warnings.catch_warnings(record=True) as caught:  # glfw reports its failures as warnings
            warnings.simplefilter("always")
            ctx = cls(width, height)
            ctx.make_current()
    except RenderError:
        raise
    except Exception as e:  # each backend fails in its own way (ImportError, RuntimeError, GLError, ...)
        raise _no_gl(backend, e) from None
    failed = [w for w in caught if w.category.__name__ == "GLFWError"]
    if failed:
        raise _no_gl(backend, RuntimeError(str(failed[0].message)))
    return ctx


def _no_gl(backend: str, e: BaseException) -> RenderError:
    others = ", ".join(b for b in BACKENDS if b != backend)
    first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return RenderError(f"no offscreen OpenGL: the {backend} backend failed ({first}); set {GL_ENV} to "
                       f"select another backend ({others})")


def _robot_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Indices of the robot's geoms (not the world's: floor, walls)."""
    return np.flatnonzero(model.geom_bodyid != 0)


def visual_faces(model: mujoco.MjModel) -> int:
    """Triangles of the robot's visual-only meshes (geoms that collide with nothing)."""
    robot = _robot_geoms(model)
    vis = robot[(model.geom_contype[robot] == 0) & (model.geom_conaffinity[robot] == 0)
                & (model.geom_type[robot] == mujoco.mjtGeom.mjGEOM_MESH)]
    return int(sum(int(model.mesh_facenum[model.geom_dataid[g]]) for g in vis))


def detail_for(model: mujoco.MjModel, detail: str) -> str:
    """What to draw of the robot: ``visual`` (its visual geoms, as the model shows it) or ``collision``
    (its collision shapes); ``auto``: collision when the visual meshes have more than
    :data:`MAX_VISUAL_FACES` triangles (a software renderer draws them slowly), else visual."""
    if detail != "auto":
        return detail
    return "collision" if visual_faces(model) > MAX_VISUAL_FACES else "visual"


def _visual_model(model: mujoco.MjModel, opts: RenderOptions, height_m: float, detail: str
                  ) -> mujoco.MjModel:
    """A copy of ``model`` for drawing: a light floor, no textures, the robot's geoms coloured by their own
    rgba (materials dropped, so a tint is one array write) or, for ``detail = "collision"``, its collision
    shapes in grey with the visual geoms hidden; the offscreen buffer sized and sampled."""
    m = model.__copy__()
    m.mat_texid[:] = -1
    robot = _robot_geoms(m)
    has_mat = m.geom_matid[robot] >= 0
    m.geom_rgba[robot[has_mat]] = m.mat_rgba[m.geom_matid[robot[has_mat]]]
    m.geom_matid[robot] = -1
    if detail == "collision":
        colliding = (m.geom_contype[robot] != 0) | (m.geom_conaffinity[robot] != 0)
        m.geom_rgba[robot[~colliding], 3] = 0.0  # MuJoCo draws no geom of alpha 0
        m.geom_rgba[robot[colliding]] = COLLISION_RGBA
        m.geom_group[robot[colliding]] = 0  # a group drawn by default
    floor = [i for i in range(m.ngeom) if m.geom_type[i] == mujoco.mjtGeom.mjGEOM_PLANE]
    for g in floor:
        # lit by its own emission: at a low camera the headlight grazes the floor, which would look dark
        mat = int(m.geom_matid[g]) if m.geom_matid[g] >= 0 else (0 if m.nmat else -1)
        m.geom_matid[g] = mat
        m.geom_rgba[g] = FLOOR_RGBA
        if mat >= 0:
            m.mat_rgba[mat] = FLOOR_RGBA
            m.mat_emission[mat] = FLOOR_EMISSION
            m.mat_specular[mat] = 0.0
        m.geom_size[g, :2] = max(FLOOR_M, 10 * height_m)  # an infinite plane is drawn small
    if not opts.shadows:
        m.mat_reflectance[:] = 0.0
    m.vis.rgba.haze[:] = (*(c / 255 for c in SKY_HORIZON_RGB), 1.0)
    m.vis.headlight.ambient[:] = HEADLIGHT_AMBIENT  # a light floor stays light at a grazing view
    m.vis.headlight.diffuse[:] = HEADLIGHT_DIFFUSE
    m.vis.global_.offwidth = max(opts.width, int(m.vis.global_.offwidth))
    m.vis.global_.offheight = max(opts.height, int(m.vis.global_.offheight))
    m.vis.quality.offsamples = opts.samples
    return m


def role_colours(model: mujoco.MjModel) -> dict[str, np.ndarray]:
    """``(ngeom, 4)`` geom colours per row role: the model's own (``motion``) and each role's tint."""
    base = np.asarray(model.geom_rgba, dtype=np.float32).copy()
    robot = _robot_geoms(model)
    out = {"motion": base}
    for role, rgb in ROLE_RGB.items():
        c = base.copy()
        c[robot, :3] = (1 - TINT) * base[robot, :3] + TINT * np.asarray(rgb, dtype=np.float32)
        out[role] = c
    return out


def standing_height_m(model: mujoco.MjModel, home_qpos: np.ndarray) -> float:
    """Height (m) of the robot's highest point standing at home: the top of its geoms' bounding spheres,
    floor planes excluded."""
    d = mujoco.MjData(model)
    d.qpos[:] = home_qpos
    mujoco.mj_forward(model, d)
    tops = [d.geom_xpos[i, 2] + model.geom_rbound[i] for i in range(model.ngeom)
            if model.geom_type[i] != mujoco.mjtGeom.mjGEOM_PLANE and model.geom_bodyid[i] != 0]
    return float(max(tops))


def grid_spacing_m(height_m: float) -> float:
    """The floor grid's spacing (m): the round length (1, 2, 2.5 or 5 x a power of ten) nearest a third of
    the robot's height."""
    target = height_m / 3
    power = 10.0 ** math.floor(math.log10(target))
    return min((k * power for k in (1.0, 2.0, 2.5, 5.0, 10.0)), key=lambda v: abs(math.log(v / target)))


def leg_extent_m(model: mujoco.MjModel, qpos: np.ndarray, height_m: float) -> tuple[float, float]:
    """How far the robot's lower bodies (those below 40 % of its height in the first pose: legs and feet)
    move forward-backward (x) and sideways (y), in metres, over the poses ``qpos (n, nq)``: the largest
    range of such a body's position relative to the root body."""
    d = mujoco.MjData(model)
    pos = np.empty((len(qpos), model.nbody, 3))
    low = np.zeros(0, dtype=np.intp)
    for i, q in enumerate(qpos):
        d.qpos[:] = q
        mujoco.mj_kinematics(model, d)
        if i == 0:
            low = np.flatnonzero(d.xpos[:, 2] < 0.4 * height_m)
            low = low[low > 0]
        pos[i] = d.xpos - d.xpos[1]
    if low.size == 0:
        return 0.0, 0.0
    span = np.ptp(pos[:, low, :2], axis=0)  # (bodies, 2)
    return float(span[:, 0].max()), float(span[:, 1].max())


def choose_view(played: Sequence[Played], models: dict[str, mujoco.MjModel],
                heights_m: dict[str, float]) -> str:
    """``side`` when some track's legs move forward-backward more than sideways and by more than a tenth of
    the robot's height (a kick or a step, which move toward a front camera); else ``iso``."""
    for p in played:
        dx, dy = leg_extent_m(models[p.robot], p.qpos, heights_m[p.robot])
        if dx > 1.2 * dy and dx > 0.1 * heights_m[p.robot]:
            return "side"
    return "iso"


def _sky(width: int, height: int, horizon: int) -> np.ndarray:
    """``(height, width, 3)`` uint8 vertical gradient: :data:`SKY_TOP_RGB` at the top row to
    :data:`SKY_HORIZON_RGB` at row ``horizon`` (and below), so the sky meets the hazy floor's far edge."""
    t = np.clip(np.arange(height) / max(1, horizon), 0.0, 1.0)[:, None] ** 0.8
    top, bottom = np.asarray(SKY_TOP_RGB, float), np.asarray(SKY_HORIZON_RGB, float)
    rows = np.round(top + (bottom - top) * t).astype(np.uint8)  # (height, 3)
    return np.ascontiguousarray(np.broadcast_to(rows[:, None, :], (height, width, 3)))


class FrameRenderer:
    """Draws one robot model's poses with its camera.

    ``view_height_m`` is the height of the view at the robot; ``height_m`` the robot's standing height (the
    camera's target height and the grid's spacing come from it); ``view`` a key of :data:`VIEWS`."""

    def __init__(self, model: mujoco.MjModel, opts: RenderOptions, view_height_m: float, height_m: float,
                 view: str) -> None:
        self.opts = opts
        self.detail = detail_for(model, opts.detail)
        self.model = _visual_model(model, opts, height_m, self.detail)
        self._colours = role_colours(self.model)
        self._ctx = _gl_context(opts.width, opts.height)
        self.data = mujoco.MjData(self.model)
        self.scene = mujoco.MjvScene(self.model, maxgeom=self.model.ngeom + 4 * (2 * GRID_LINES + 1) + 100)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = opts.shadows
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = opts.shadows
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = False
        self.vopt = mujoco.MjvOption()
        self.pert = mujoco.MjvPerturb()
        try:
            self.context = mujoco.MjrContext(self.model, mujoco.mjtFontScale.mjFONTSCALE_100)
        except mujoco.FatalError as e:  # a backend whose context "succeeded" without a usable OpenGL
            self._ctx.free()
            raise _no_gl(gl_backend(), e) from None
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self.context)
        self.viewport = mujoco.MjrRect(0, 0, opts.width, opts.height)
        fovy = math.radians(float(self.model.vis.global_.fovy))
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.distance = (view_height_m / 2) / math.tan(fovy / 2)
        self.camera.azimuth, self.camera.elevation = VIEWS[view]
        self._lookat_z = 0.55 * height_m
        self._grid_m = grid_spacing_m(height_m)
        self._com_r = COM_RADIUS * height_m
        self._buf = np.empty((opts.height, opts.width, 3), dtype=np.uint8)
        self._depth = np.empty((opts.height, opts.width), dtype=np.float32)
        self._skies: dict[int, np.ndarray] = {}
        """Sky gradients by horizon row (top-down), made when first needed."""
        self._marks: mujoco.MjvScene | None = None
        """The balance marks' scene (:meth:`_overlay_marks`), made when first needed."""
        self._mbuf, self._mdepth = self._buf, self._depth

    def render(self, qpos: np.ndarray, role: str = "motion", com_xy: np.ndarray | None = None,
               support_xy: np.ndarray | None = None) -> np.ndarray:
        """``(height, width, 3)`` uint8 RGB image of the robot at ``qpos (nq,)``, tinted for ``role``; with
        the centre of mass's ground projection ``com_xy (2,)`` (m) as a disc on the floor and the support
        polygon ``support_xy (k, 2)`` (m) as its outline, when given."""
        self._ctx.make_current()
        self.model.geom_rgba[:] = self._colours.get(role, self._colours["motion"])
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        base = self.data.xpos[1]
        self.camera.lookat[:] = (base[0], base[1], self._lookat_z)
        mujoco.mjv_updateScene(self.model, self.data, self.vopt, self.pert, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self.scene)
        self._add_grid(float(base[0]), float(base[1]))
        mujoco.mjr_render(self.viewport, self.scene, self.context)
        mujoco.mjr_readPixels(self._buf, self._depth, self.viewport, self.context)
        if com_xy is not None or support_xy is not None:
            self._overlay_marks(com_xy, support_xy)
        sky = np.flipud(self._depth >= 1.0)  # (height, width) nothing drawn: the sky, top row first
        rows = np.flatnonzero(sky.any(axis=1))
        if rows.size == 0:
            return np.flipud(self._buf).copy()
        horizon = int(rows[-1])
        if horizon not in self._skies:
            self._skies[horizon] = _sky(self.opts.width, self.opts.height, horizon)
        return np.where(sky[..., None], self._skies[horizon], np.flipud(self._buf))

    def _add_grid(self, x_m: float, y_m: float) -> None:
        """Grid lines on the floor, fixed in the world, :data:`GRID_LINES` each side of the robot's base."""
        s, n = self._grid_m, GRID_LINES
        cx, cy = round(x_m / s) * s, round(y_m / s) * s
        z = 0.0005
        rgba = np.asarray(GRID_RGBA, dtype=np.float32)
        lo, hi = -n * s, n * s
        for k in range(-n, n + 1):
            for a, b in (((cx + k * s, cy + lo, z), (cx + k * s, cy + hi, z)),
                         ((cx + lo, cy + k * s, z), (cx + hi, cy + k * s, z))):
                if self.scene.ngeom >= self.scene.maxgeom:
                    return
                g = self.scene.geoms[self.scene.ngeom]
                mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.zeros(9),
                                    rgba)
                mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, 1.0, np.asarray(a), np.asarray(b))
                self.scene.ngeom += 1

    def _overlay_marks(self, com_xy: np.ndarray | None, support_xy: np.ndarray | None) -> None:
        """Draw the balance marks over the frame in ``self._buf``: a second scene with the same camera and
        lights holds only them (user geoms, ``mjv_initGeom`` / ``mjv_connector``); where the robot hides
        them (their depth behind the frame's) they are blended at :data:`HIDDEN_MARK_ALPHA`, so a CoM under
        the body or an outline under a sole still shows."""
        if self._marks is None:
            self._marks = mujoco.MjvScene(self.model, maxgeom=MAX_MARK_GEOMS)
            for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION,
                         mujoco.mjtRndFlag.mjRND_SKYBOX):
                self._marks.flags[flag] = False
            self._mbuf = np.empty_like(self._buf)
            self._mdepth = np.empty_like(self._depth)
        mujoco.mjv_updateScene(self.model, self.data, self.vopt, self.pert, self.camera, 0, self._marks)
        if support_xy is not None:
            self._add_support(np.asarray(support_xy, dtype=float).reshape(-1, 2))
        if com_xy is not None:
            self._add_com(np.asarray(com_xy, dtype=float))
        if self._marks.ngeom == 0:
            return
        mujoco.mjr_render(self.viewport, self._marks, self.context)
        mujoco.mjr_readPixels(self._mbuf, self._mdepth, self.viewport, self.context)
        drawn = self._mdepth < 1.0
        shown = drawn & (self._mdepth <= self._depth)
        hidden = drawn & ~shown
        self._buf[shown] = self._mbuf[shown]
        a = HIDDEN_MARK_ALPHA
        self._buf[hidden] = np.round(a * self._mbuf[hidden] + (1 - a) * self._buf[hidden]).astype(np.uint8)

    def _new_geom(self) -> Any:
        """The marks scene's next free user geom, ``None`` if it is full."""
        scene = self._marks
        if scene is None or scene.ngeom >= scene.maxgeom:
            return None
        scene.ngeom += 1
        return scene.geoms[scene.ngeom - 1]

    def _add_com(self, xy: np.ndarray) -> None:
        """A flat disc (:data:`COM_RGBA`) on the floor at the CoM's ground projection ``xy (2,)`` (m)."""
        g = self._new_geom() if np.isfinite(xy).all() else None
        if g is None:
            return
        size = np.array([self._com_r, self._com_r, MARK_Z_M / 2])
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CYLINDER, size, np.array([xy[0], xy[1], MARK_Z_M]),
                            np.eye(3).ravel(), np.asarray(COM_RGBA, dtype=np.float32))

    def _add_support(self, hull: np.ndarray) -> None:
        """The outline (:data:`SUPPORT_RGBA`) of the support polygon ``hull (k, 2)`` (m) on the floor: its
        edges closed, a segment for ``k = 2``, a dot for ``k = 1``, nothing for ``k = 0``."""
        rgba = np.asarray(SUPPORT_RGBA, dtype=np.float32)
        k = len(hull)
        if k == 0 or not np.isfinite(hull).all():
            return
        if k == 1:
            hull = np.vstack([hull, hull + 1e-4])
        pts = np.column_stack([hull, np.full(len(hull), MARK_Z_M)])
        edges = len(pts) if len(pts) > 2 else 1
        for i in range(edges):
            g = self._new_geom()
            if g is None:
                return
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3), np.zeros(9), rgba)
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, SUPPORT_LINE_PX, pts[i],
                                 pts[(i + 1) % len(pts)])

    def close(self) -> None:
        self.context.free()
        self._ctx.free()


class Renderer:
    """Draws :class:`Played` tracks: one :class:`FrameRenderer` per robot model, one view for all.

    Attributes:
        view: the view drawn (``opts.view``, or :func:`choose_view`'s choice for ``auto``).
        heights_m: each robot's standing height (m).
    """

    def __init__(self, played: Sequence[Played], opts: RenderOptions | None = None) -> None:
        import robots

        self.opts = opts = opts or RenderOptions()
        self._models: dict[str, mujoco.MjModel] = {}
        self.heights_m: dict[str, float] = {}
        for p in played:
            if p.robot not in self._models:
                spec = robots.load(p.robot)
                self._models[p.robot] = spec.model()
                self.heights_m[p.robot] = standing_height_m(self._models[p.robot], spec.home_qpos)
        self.view = opts.view if opts.view != "auto" else choose_view(played, self._models, self.heights_m)
        tallest = max(self.heights_m.values())
        self._frames = {
            r: FrameRenderer(m, opts, opts.margin * (tallest if opts.same_scale else self.heights_m[r]),
                             self.heights_m[r], self.view)
            for r, m in self._models.items()}

    @property
    def details(self) -> dict[str, str]:
        """What is drawn of each robot: ``visual`` or ``collision`` (:func:`detail_for`)."""
        return {r: f.detail for r, f in self._frames.items()}

    def frame(self, p: Played, i: int) -> np.ndarray:
        """``(height, width, 3)`` image of track ``p`` at its sample ``i`` (with its balance marks when
        ``opts.balance`` and the track has them)."""
        com = p.com_xy[i] if self.opts.balance and p.com_xy is not None else None
        support = p.support_xy[i] if self.opts.balance and p.support_xy is not None else None
        return self._frames[p.robot].render(p.qpos[i], p.track.role, com, support)

    def close(self) -> None:
        for f in self._frames.values():
            f.close()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
