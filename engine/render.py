"""Render motions of the teacher and student robots side by side: frames, a contact sheet and an animation.

A **track** is one motion of one robot, played either through the project's simulator (:mod:`engine.sim`:
the same servo targets, lead-in, segments and warm starts as the stability check, so a fall shows as a
fall and its time is the simulator's ``time_to_fall_s``) or kinematically (joint angles set directly, the
base held at the home pose). Every track is played over the same episode, ``motion + settle_s``, and its
poses are taken at the sample times the caller asks for.

Frames are rendered offscreen by MuJoCo (``MUJOCO_GL``: ``egl`` unless the user chose another backend) with
shadows, reflections and textures off by default (about 20x faster than with them on the software
renderer): a light floor with a grid (its spacing a round fraction of the robot's height), a sky gradient
behind (composited where the depth buffer is empty) and each row's robot tinted by its role (teacher blue,
ideal green, converted orange; plain motions keep the model's colours). Each robot is framed to its own
size (the camera's distance from its standing height; ``same_scale`` frames every robot like the tallest,
so their size difference shows); the camera follows the base horizontally so that a fall stays in view.
The view is ``front``, ``side`` or ``iso``; ``auto`` (the default) takes the side view when the motion moves
mostly forward or backward (a kick, a step: toward a front camera), else ``iso``.

Outputs (:func:`contact_sheet`, :func:`animation_frames`) are Pillow images; the same tracks and options
give the same pixels (and :func:`write_gif` / PNG saving the same bytes).
"""

from __future__ import annotations

import contextlib
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout
from PIL import Image, ImageDraw, ImageFont

from engine.sim import SimConfig, Simulator
from motions.motion import Motion

GL_ENV = "MUJOCO_GL"
"""Environment variable that selects MuJoCo's OpenGL backend (egl, osmesa, glfw)."""

DEFAULT_GL = "egl"
BACKENDS = ("egl", "osmesa", "glfw")

_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CTRL_SPEC = mujoco.mjtState.mjSTATE_CTRL.value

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
VIEWS: dict[str, tuple[float, float]] = {"front": (180.0, -10.0), "side": (100.0, -10.0),
                                         "iso": (145.0, -16.0)}
"""Camera (azimuth, elevation) in degrees per view (MuJoCo's free camera: azimuth 180 looks at the front of
a robot facing +x, 90 at its right side)."""
MOVE_TOL_RAD = 0.005
"""A track whose every joint's range over the motion is below this (rad, 0.29 deg) does not move."""
FALL_RGB = (200, 30, 30)
TEXT_RGB = (20, 20, 24)


class RenderError(RuntimeError):
    """Rendering is not possible here (no offscreen OpenGL) or an option is out of range."""


# ---------------------------------------------------------------------------------------------- options
@dataclass(frozen=True)
class RenderOptions:
    """How frames are drawn.

    Attributes:
        width, height: size of one robot's frame (pixels).
        shadows: shadows and floor reflections (about 20x slower on a software renderer).
        samples: multisample anti-aliasing samples of the offscreen buffer (0: none, fastest).
        view: ``auto``, ``front``, ``side`` or ``iso`` (:data:`VIEWS`; ``auto``: :func:`choose_view`).
        margin: the view's height is ``margin`` x the robot's standing height.
        same_scale: frame every robot like the tallest one (their size difference shows) instead of each
            to its own height.
        detail: ``auto``, ``visual`` or ``collision`` (:func:`detail_for`).
    """

    width: int = 320
    height: int = 240
    shadows: bool = False
    samples: int = 0
    view: str = "auto"
    margin: float = 1.45
    same_scale: bool = False
    detail: str = "auto"

    def __post_init__(self) -> None:
        if not (16 <= self.width <= 4096 and 16 <= self.height <= 4096):
            raise RenderError(f"frame size must be within 16..4096 pixels, got {self.width}x{self.height}")
        if self.samples not in (0, 2, 4, 8):
            raise RenderError(f"samples must be 0, 2, 4 or 8, got {self.samples}")
        if not 1.0 <= self.margin <= 4.0:
            raise RenderError(f"margin must be in [1, 4], got {self.margin}")
        if self.detail not in ("auto", "visual", "collision"):
            raise RenderError(f"detail must be auto, visual or collision, got {self.detail!r}")
        if self.view != "auto" and self.view not in VIEWS:
            raise RenderError(f"view must be auto or one of {', '.join(VIEWS)}, got {self.view!r}")


# ---------------------------------------------------------------------------------------------- playing
@dataclass(frozen=True)
class Track:
    """One row of a contact sheet: a motion of one robot and its label.

    Attributes:
        label: shown above the row / panel (user text, drawn literally).
        motion: the motion; joints it does not list stay at home.
        role: ``teacher``, ``ideal``, ``converted`` or ``motion`` (a plain motion file).
        job: the job whose matrix converted it, if any.
        matrix: which of the job's matrices (``engine.results.MotionMatrix.to_json``), if any.
    """

    label: str
    motion: Motion
    role: str = "motion"
    job: int | None = None
    matrix: dict[str, Any] | None = None


@dataclass(frozen=True)
class Played:
    """A track's poses at the sample times.

    Attributes:
        track: what was played.
        times_s: ``(n,)`` sample times (s from the first frame).
        qpos: ``(n, nq)`` MuJoCo ``qpos`` of the robot at each sample time (base included).
        kinematic: played by setting the joint angles, not simulated.
        time_to_fall_s: the simulator's time to fall (s), ``None`` if it never fell or was not simulated.
        duration_s: the episode's length (s), the motion plus the settle.
    """

    track: Track
    times_s: np.ndarray
    qpos: np.ndarray
    kinematic: bool
    time_to_fall_s: float | None
    duration_s: float

    @property
    def robot(self) -> str:
        return self.track.motion.robot

    def take(self, index: slice) -> Played:
        """The same track at a subset of its sample times."""
        return Played(self.track, self.times_s[index], self.qpos[index], self.kinematic, self.time_to_fall_s,
                      self.duration_s)

    @property
    def moves(self) -> bool:
        """Some joint of the motion moves (its range over the motion exceeds :data:`MOVE_TOL_RAD`)."""
        return track_moves(self.track)

    def fallen_at(self, t_s: float) -> bool:
        """The robot has fallen at or before time ``t_s``."""
        return self.time_to_fall_s is not None and t_s >= self.time_to_fall_s - 1e-9


def track_moves(track: Track) -> bool:
    """Whether some joint of the track's motion moves (range over its frames above :data:`MOVE_TOL_RAD`)."""
    a = np.asarray(track.motion.angles_rad)
    return bool(a.size) and bool(np.ptp(a, axis=0).max() > MOVE_TOL_RAD)


def episode_duration_s(motions: Sequence[Motion], settle_s: float) -> float:
    """The common episode length (s): the longest motion plus the settle."""
    return max(m.duration_s for m in motions) + settle_s


def sample_times(duration_s: float, n: int) -> np.ndarray:
    """``(n,)`` evenly spaced times over ``[0, duration_s]`` (s), rounded to 1 µs."""
    if n < 1:
        raise RenderError(f"the number of frames must be at least 1, got {n}")
    if n == 1:
        return np.zeros(1)
    return np.round(np.linspace(0.0, duration_s, n), 6)


def play(track: Track, times_s: np.ndarray, config: SimConfig, kinematic: bool = False) -> Played:
    """Play ``track`` and take its poses at ``times_s`` (s, within the episode).

    Simulated: the motion's servo targets go through a :class:`engine.sim.Simulator` built with ``config``
    (its lead-in, interpolation, clipping, speed cap, segment warm starts) and the full state is recorded at
    every physics step; the pose at ``t`` is the state at step ``round(t / dt)``. The time to fall is the
    head-height rule of the simulator at the same steps. Kinematic: the joint angles interpolated at ``t``,
    clipped to the limits, on the home base pose."""
    motion = track.motion
    sim = Simulator(motion.robot, SimConfig(timestep_s=config.timestep_s, fall_fraction=config.fall_fraction,
                                            settle_s=config.settle_s, lead_in_s=config.lead_in_s, threads=1,
                                            segment_s=config.segment_s))
    try:
        spec = sim.spec
        targets = motion.full(spec)
        nsteps = sim.episode_steps(motion.frames, motion.rate_hz)
        duration = round((nsteps - 1) * sim.dt_s, 9)
        times = np.asarray(times_s, dtype=float)
        if kinematic:
            qpos = np.tile(spec.home_qpos, (len(times), 1))
            tt = motion.times_s
            for j in range(spec.dof):
                qpos[:, spec.qpos_adr[j]] = np.interp(times, tt, targets[:, j])
            lo, hi = spec.lower_rad, spec.upper_rad
            qpos[:, spec.qpos_adr] = np.clip(qpos[:, spec.qpos_adr], lo, hi)
            return Played(track, times, qpos, True, None, duration)
        states, heads = _rollout_states(sim, targets, motion.rate_hz, nsteps)
        below = np.flatnonzero(heads < sim.config.fall_fraction * sim.standing_head_height_m)
        ttf = round(int(below[0]) * sim.dt_s, 9) if below.size else None
        k = np.clip(np.round(times / sim.dt_s).astype(np.intp), 0, nsteps - 1)
        nq = sim.model.nq
        return Played(track, times, states[k, 1:1 + nq].copy(), False, ttf, duration)
    finally:
        sim.close()


def _rollout_states(sim: Simulator, targets_rad: np.ndarray, rate_hz: float, nsteps: int
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``(nsteps, nstate)`` full physics states and ``(nsteps,)`` head heights (m) of one episode.

    The episode runs in the simulator's segments from its standing state, the first segment warm-started
    from the lead-in and the later ones from zero, exactly as :meth:`Simulator.run_batch` plays it (a test
    checks that the times to fall agree)."""
    ctrl = sim.servo_targets(targets_rad[None], rate_hz)[0]
    model = sim.model
    data = mujoco.MjData(model)
    nx = mujoco.mj_stateSize(model, _STATE_SPEC)
    states = np.empty((nsteps, nx))
    sens = np.empty((nsteps, model.nsensordata))
    head_adr = int(model.sensor_adr[model.sensor("head_pos").id]) + 2
    state = sim.standing_state
    warm: np.ndarray | None = sim.standing_warmstart
    seg = sim.segment_steps
    with rollout.Rollout(nthread=0) as pool:
        for k0 in range(0, nsteps, seg):
            k1 = min(nsteps, k0 + seg)
            out_state = np.empty((1, k1 - k0, nx))
            out_sens = np.empty((1, k1 - k0, model.nsensordata))
            pool.rollout([model], [data], state[None], np.ascontiguousarray(ctrl[None, k0:k1]),
                         skip_checks=True,
                         nstep=k1 - k0, control_spec=_CTRL_SPEC,
                         initial_warmstart=None if warm is None else warm[None], state=out_state,
                         sensordata=out_sens)
            warm = None
            states[k0:k1] = out_state[0]
            sens[k0:k1] = out_sens[0]
            state = out_state[0, -1].copy()
    return states, sens[:, head_adr]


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


def _sky(width: int, height: int) -> np.ndarray:
    """``(height, width, 3)`` uint8 vertical gradient, :data:`SKY_TOP_RGB` at the top to the horizon's."""
    t = np.linspace(0.0, 1.0, height)[:, None] ** 0.8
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
        self.scene = mujoco.MjvScene(self.model, maxgeom=self.model.ngeom + 4 * (2 * GRID_LINES + 1) + 50)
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
        self._lookat_z = 0.5 * height_m
        self._grid_m = grid_spacing_m(height_m)
        self._buf = np.empty((opts.height, opts.width, 3), dtype=np.uint8)
        self._depth = np.empty((opts.height, opts.width), dtype=np.float32)
        self._sky = _sky(opts.width, opts.height)

    def render(self, qpos: np.ndarray, role: str = "motion") -> np.ndarray:
        """``(height, width, 3)`` uint8 RGB image of the robot at ``qpos (nq,)``, tinted for ``role``."""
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
        image = np.where((self._depth >= 1.0)[..., None], self._sky[::-1], self._buf)
        return np.flipud(image).copy()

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

    def close(self) -> None:
        self.context.free()
        self._ctx.free()


class Renderer:
    """Draws :class:`Played` tracks: one :class:`FrameRenderer` per robot model, one view for all.

    Attributes:
        view: the view drawn (``opts.view``, or :func:`choose_view`'s choice for ``auto``).
        heights_m: each robot's standing height (m).
    """

    def __init__(self, played: Sequence[Played], opts: RenderOptions = RenderOptions()) -> None:
        import robots

        self.opts = opts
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
        """``(height, width, 3)`` image of track ``p`` at its sample ``i``."""
        return self._frames[p.robot].render(p.qpos[i], p.track.role)

    def close(self) -> None:
        for f in self._frames.values():
            f.close()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# ---------------------------------------------------------------------------------------------- pictures
def _font(size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    return ImageFont.load_default(size=size)


def _fitted_font(text: str, width_px: int, size: int) -> ImageFont.ImageFont | ImageFont.FreeTypeFont:
    """The default font at ``size`` pixels, or smaller (down to 9) until ``text`` fits ``width_px``."""
    while size > 9:
        font = _font(size)
        if font.getlength(text) <= width_px:
            return font
        size -= 1
    return _font(9)


def title_height(h: int) -> int:
    """Height (pixels) of the title band above a row or panel of ``h``-pixel frames."""
    return max(22, h // 8)


def _time_text(t_s: float) -> str:
    return f"t = {t_s:.2f} s"


def _fall_text(p: Played) -> str:
    if p.kinematic:
        return "kinematic"
    return "stands" if p.time_to_fall_s is None else f"falls at {p.time_to_fall_s:.2f} s"


NO_MOTION = "no joint moves"


def row_title(p: Played) -> str:
    """The text above a track's row: its label and, when simulated, whether and when it falls; a track whose
    joints do not move says so."""
    still = "" if p.moves else f" · {NO_MOTION}"
    return f"{p.track.label}: {_fall_text(p)}{still}"


def fall_index(p: Played) -> int | None:
    """Index of the first sample at or after the track's fall, ``None`` if it does not fall."""
    for i, t in enumerate(p.times_s):
        if p.fallen_at(float(t)):
            return i
    return None


def _badge(draw: ImageDraw.ImageDraw, xy: tuple[int, int], text: str, font: Any, colour: tuple[int, int, int],
           anchor: str = "la") -> None:
    """``text`` on a white box with a border of ``colour`` (readable on any background)."""
    box = draw.textbbox(xy, text, font=font, anchor=anchor)
    pad = 3
    draw.rectangle((box[0] - pad, box[1] - pad, box[2] + pad, box[3] + pad), fill=(255, 255, 255),
                   outline=colour, width=2)
    draw.text(xy, text, fill=colour, font=font, anchor=anchor)


def contact_sheet(renderer: Renderer, played: Sequence[Played]) -> Image.Image:
    """One row per track, one column per sample time; each frame labelled with its time, the first frame of
    a fallen robot framed in red and labelled ``fell at``; a track whose joints do not move says so on its
    frames.

    The image is ``columns * width`` wide and ``rows * (title + height)`` high (pixels,
    :func:`title_height`)."""
    w, h = renderer.opts.width, renderer.opts.height
    n = len(played[0].times_s)
    title_h = title_height(h)
    sheet = Image.new("RGB", (n * w, len(played) * (title_h + h)), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    f_time, f_badge = _font(max(11, h // 15)), _font(max(12, h // 11))
    for r, p in enumerate(played):
        y0 = r * (title_h + h)
        fell = fall_index(p)
        text = row_title(p)
        draw.text((6, y0 + 2), text, fill=FALL_RGB if p.time_to_fall_s is not None else TEXT_RGB,
                  font=_fitted_font(text, n * w - 12, title_h - 8))
        for c in range(n):
            x0, y1 = c * w, y0 + title_h
            sheet.paste(Image.fromarray(renderer.frame(p, c)), (x0, y1))
            draw.text((x0 + 5, y1 + 4), _time_text(float(p.times_s[c])), fill=TEXT_RGB, font=f_time)
            if not p.moves:
                _badge(draw, (x0 + w - 10, y1 + h - 10), NO_MOTION, f_badge, TEXT_RGB, anchor="rd")
            if fell is not None and c == fell:
                for k in range(3):
                    draw.rectangle((x0 + k, y1 + k, x0 + w - 1 - k, y1 + h - 1 - k), outline=FALL_RGB)
                _badge(draw, (x0 + 10, y1 + h - 10), f"fell at {p.time_to_fall_s:.2f} s", f_badge, FALL_RGB,
                       anchor="ld")
            if c:
                draw.line((x0, y1, x0, y1 + h - 1), fill=(255, 255, 255))
    return sheet


def animation_frames(renderer: Renderer, played: Sequence[Played]) -> list[Image.Image]:
    """The tracks side by side at every sample time, each panel titled, with a time stamp; a fallen robot's
    panel says so from its fall on, a still one that no joint moves. Each image is ``len(played) * width``
    x ``title + height`` pixels (:func:`title_height`)."""
    w, h = renderer.opts.width, renderer.opts.height
    title_h = title_height(h)
    f_time, f_badge = _font(max(12, h // 14)), _font(max(12, h // 11))
    fonts = [_fitted_font(p.track.label, w - 12, title_h - 8) for p in played]
    out = []
    for i, t in enumerate(played[0].times_s):
        im = Image.new("RGB", (len(played) * w, title_h + h), (255, 255, 255))
        draw = ImageDraw.Draw(im)
        for c, p in enumerate(played):
            im.paste(Image.fromarray(renderer.frame(p, i)), (c * w, title_h))
            draw.text((c * w + 6, 2), p.track.label, fill=TEXT_RGB, font=fonts[c])
            if c:
                draw.line((c * w, 0, c * w, title_h + h - 1), fill=(255, 255, 255), width=2)
            if not p.moves:
                _badge(draw, (c * w + w - 10, title_h + h - 10), NO_MOTION, f_badge, TEXT_RGB, anchor="rd")
            if p.fallen_at(float(t)):
                _badge(draw, (c * w + 10, title_h + h - 10), f"fell at {p.time_to_fall_s:.2f} s", f_badge,
                       FALL_RGB, anchor="ld")
        draw.text((len(played) * w - 8, title_h + 4), _time_text(float(t)), fill=TEXT_RGB, font=f_time,
                  anchor="ra")
        out.append(im)
    return out


def write_png(image: Image.Image, path: Path) -> Path:
    """Save ``image`` as PNG (no metadata, so equal pixels give equal bytes), atomically."""
    return _atomic(path, lambda tmp: image.save(tmp, format="PNG", optimize=False))


def write_gif(frames: Sequence[Image.Image], path: Path, frame_s: float) -> Path:
    """Save an animated GIF that loops, ``frame_s`` seconds per frame (GIF counts in 10 ms), atomically."""
    ms = max(20, round(frame_s * 100) * 10)
    palette = _shared_palette(frames)
    pal = [f.quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    return _atomic(path, lambda tmp: pal[0].save(tmp, format="GIF", save_all=True, append_images=pal[1:],
                                                 duration=ms, loop=0, optimize=False, disposal=1))


def mp4_writer() -> str | None:
    """The ``ffmpeg`` executable that writes MP4 files, if one is installed (``$PATH``)."""
    import shutil

    return shutil.which("ffmpeg")


def write_mp4(frames: Sequence[Image.Image], path: Path, frame_s: float, ffmpeg: str) -> Path:
    """Save an H.264 MP4 (yuv420p, one encoder thread and ``-bitexact`` so that the same frames give the
    same bytes) through ``ffmpeg``, ``1 / frame_s`` frames per second, atomically."""
    import subprocess

    w, h = frames[0].size
    w2, h2 = w - w % 2, h - h % 2  # yuv420p needs even sizes
    fps = f"{1.0 / frame_s:.6f}"

    def save(tmp: Path) -> None:
        cmd = [ffmpeg, "-nostdin", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
               "-s", f"{w2}x{h2}", "-r", fps, "-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p",
               "-threads", "1", "-bitexact", "-map_metadata", "-1", "-fflags", "+bitexact",
               "-flags:v", "+bitexact", "-f", "mp4", str(tmp)]
        data = b"".join(f.crop((0, 0, w2, h2)).tobytes() for f in frames)
        done = subprocess.run(cmd, input=data, capture_output=True, check=False)
        if done.returncode != 0:
            last = (done.stderr.decode(errors="replace").strip().splitlines() or ["no message"])[-1]
            raise RenderError(f"{path}: ffmpeg could not write the MP4 ({last})")

    return _atomic(path, save)


def _shared_palette(frames: Sequence[Image.Image], samples: int = 8) -> Image.Image:
    """One 255-colour palette for every frame (no colour flicker, and far faster than a median cut per
    frame): the octree palette of up to ``samples`` frames spread over the animation, the last included."""
    idx = sorted({round(k * (len(frames) - 1) / max(1, samples - 1)) for k in range(samples)})
    w, h = frames[0].size
    strip = Image.new("RGB", (w, h * len(idx)))
    for n, i in enumerate(idx):
        strip.paste(frames[i], (0, n * h))
    return strip.quantize(colors=255, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE)


def _atomic(path: Path, save: Any) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".part")
    try:
        save(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
