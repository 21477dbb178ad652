"""Render motions of the teacher and student robots side by side: frames, a contact sheet and an animation.

A **track** is one motion of one robot, played either through the project's simulator (:mod:`engine.sim`:
the same servo targets, lead-in, segments and warm starts as the stability check, so a fall shows as a
fall and its time is the simulator's ``time_to_fall_s``) or kinematically (joint angles set directly, the
base held at the home pose). Every track is played over the same episode, ``motion + settle_s``, and its
poses are taken at the sample times the caller asks for.

Frames are rendered offscreen by MuJoCo (``MUJOCO_GL``: ``egl`` unless the user chose another backend) with
shadows, reflections, the skybox and the floor's texture off by default (about 20x faster than with them on
the software renderer), on a plain floor. The camera is the same for every robot — the same field of view,
distance, elevation and azimuth, computed from the tallest robot's standing height — so their size
difference shows; it follows each robot's base horizontally so that a fall stays in view.

Outputs (:func:`contact_sheet`, :func:`animation_frames`) are Pillow images; the same tracks and options
give the same pixels (and :func:`write_gif` / PNG saving the same bytes).
"""

from __future__ import annotations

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

BACKGROUND_RGB = (236, 238, 242)
BACKDROP_M = 6.0
"""Distance (m) behind the camera's target of the plain backdrop that hides the empty sky."""
FLOOR_RGBA = (0.80, 0.81, 0.83, 1.0)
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
        azimuth_deg, elevation_deg: camera direction (MuJoCo's free camera convention; 0 azimuth looks
            along +x, i.e. at the robot's back; 180 at its front).
        margin: the view's height is ``margin`` x the tallest robot's standing height.
    """

    width: int = 320
    height: int = 240
    shadows: bool = False
    samples: int = 0
    azimuth_deg: float = 150.0
    elevation_deg: float = -15.0
    margin: float = 1.7

    def __post_init__(self) -> None:
        if not (16 <= self.width <= 4096 and 16 <= self.height <= 4096):
            raise RenderError(f"frame size must be within 16..4096 pixels, got {self.width}x{self.height}")
        if self.samples not in (0, 2, 4, 8):
            raise RenderError(f"samples must be 0, 2, 4 or 8, got {self.samples}")
        if not 1.0 <= self.margin <= 4.0:
            raise RenderError(f"margin must be in [1, 4], got {self.margin}")


# ---------------------------------------------------------------------------------------------- playing
@dataclass(frozen=True)
class Track:
    """One row of a contact sheet: a motion of one robot and its label.

    Attributes:
        label: shown above the row / panel (user text, drawn literally).
        motion: the motion; joints it does not list stay at home.
        role: ``teacher``, ``ideal``, ``converted`` or ``motion`` (a plain motion file).
        job: the job whose matrix converted it, if any.
    """

    label: str
    motion: Motion
    role: str = "motion"
    job: int | None = None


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

    def fallen_at(self, t_s: float) -> bool:
        """The robot has fallen at or before time ``t_s``."""
        return self.time_to_fall_s is not None and t_s >= self.time_to_fall_s - 1e-9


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


def _gl_context(width: int, height: int) -> Any:
    backend = gl_backend()
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext
        elif backend in ("glfw", "glx"):
            from mujoco.glfw import GLContext
        else:
            raise RenderError(f"{GL_ENV}={backend!r} is not an OpenGL backend MuJoCo knows; "
                              f"set {GL_ENV} to one of {', '.join(BACKENDS)}")
        with warnings.catch_warnings(record=True) as caught:  # glfw reports its failures as warnings
            warnings.simplefilter("always")
            ctx = GLContext(width, height)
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


def _visual_model(model: mujoco.MjModel, opts: RenderOptions) -> mujoco.MjModel:
    """A copy of ``model`` for drawing: plain floor, no textures, the offscreen buffer sized and sampled."""
    m = model.__copy__()
    m.mat_texid[:] = -1
    floor = [i for i in range(m.ngeom) if m.geom_type[i] == mujoco.mjtGeom.mjGEOM_PLANE]
    for g in floor:
        m.geom_matid[g] = -1
        m.geom_rgba[g] = FLOOR_RGBA
        m.geom_size[g, :2] = BACKDROP_M  # drawn up to the backdrop (an infinite plane is drawn small)
    if not opts.shadows:
        m.mat_reflectance[:] = 0.0
    m.vis.global_.offwidth = max(opts.width, int(m.vis.global_.offwidth))
    m.vis.global_.offheight = max(opts.height, int(m.vis.global_.offheight))
    m.vis.quality.offsamples = opts.samples
    return m


def standing_height_m(model: mujoco.MjModel, home_qpos: np.ndarray) -> float:
    """Height (m) of the robot's highest point standing at home: the top of its geoms' bounding spheres,
    floor planes excluded."""
    d = mujoco.MjData(model)
    d.qpos[:] = home_qpos
    mujoco.mj_forward(model, d)
    tops = [d.geom_xpos[i, 2] + model.geom_rbound[i] for i in range(model.ngeom)
            if model.geom_type[i] != mujoco.mjtGeom.mjGEOM_PLANE and model.geom_bodyid[i] != 0]
    return float(max(tops))


class FrameRenderer:
    """Draws one robot model's poses with the shared camera.

    ``view_height_m`` is the height of the view at the robot (the same for every robot of a picture)."""

    def __init__(self, model: mujoco.MjModel, opts: RenderOptions, view_height_m: float) -> None:
        self.opts = opts
        self.model = _visual_model(model, opts)
        self._ctx = _gl_context(opts.width, opts.height)
        self.data = mujoco.MjData(self.model)
        self.scene = mujoco.MjvScene(self.model, maxgeom=1000)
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
        self.camera.azimuth = opts.azimuth_deg
        self.camera.elevation = opts.elevation_deg
        self._lookat_z = 0.55 * view_height_m / opts.margin
        self._buf = np.empty((opts.height, opts.width, 3), dtype=np.uint8)

    def render(self, qpos: np.ndarray) -> np.ndarray:
        """``(height, width, 3)`` uint8 RGB image of the robot at ``qpos (nq,)``."""
        self._ctx.make_current()
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        base = self.data.xpos[1]
        self.camera.lookat[:] = (base[0], base[1], self._lookat_z)
        mujoco.mjv_updateScene(self.model, self.data, self.vopt, self.pert, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self.scene)
        self._add_backdrop()
        mujoco.mjr_render(self.viewport, self.scene, self.context)
        mujoco.mjr_readPixels(self._buf, None, self.viewport, self.context)
        return np.flipud(self._buf).copy()

    def _add_backdrop(self) -> None:
        """A vertical plane of the background colour behind the target, facing the camera, lit by its
        emission only, so the picture has a plain background instead of the black empty sky."""
        if self.scene.ngeom >= self.scene.maxgeom:
            return
        az, el = math.radians(self.camera.azimuth), math.radians(self.camera.elevation)
        fwd = np.array([math.cos(az), math.sin(az), 0.0])
        side = np.array([-math.sin(az), math.cos(az), 0.0])
        normal = -fwd
        up = np.cross(normal, side)
        mat = np.column_stack([side, up, normal])
        pos = np.asarray(self.camera.lookat) + fwd * BACKDROP_M * math.cos(el)
        g = self.scene.geoms[self.scene.ngeom]
        rgba = np.array([*(c / 255 for c in BACKGROUND_RGB), 1.0], dtype=np.float32)
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_PLANE, np.array([BACKDROP_M * 3, BACKDROP_M * 3, 0.1]),
                            pos, mat.flatten(), rgba)
        g.emission = 1.0
        self.scene.ngeom += 1

    def close(self) -> None:
        self.context.free()
        self._ctx.free()


class Renderer:
    """Draws :class:`Played` tracks: one :class:`FrameRenderer` per robot model, a shared scale."""

    def __init__(self, played: Sequence[Played], opts: RenderOptions = RenderOptions()) -> None:
        import robots

        self.opts = opts
        self._models: dict[str, mujoco.MjModel] = {}
        heights = {}
        for p in played:
            if p.robot not in self._models:
                spec = robots.load(p.robot)
                self._models[p.robot] = spec.model()
                heights[p.robot] = standing_height_m(self._models[p.robot], spec.home_qpos)
        self.view_height_m = opts.margin * max(heights.values())
        self._frames = {r: FrameRenderer(m, opts, self.view_height_m) for r, m in self._models.items()}

    def frame(self, p: Played, i: int) -> np.ndarray:
        """``(height, width, 3)`` image of track ``p`` at its sample ``i``."""
        return self._frames[p.robot].render(p.qpos[i])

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


def _time_text(t_s: float) -> str:
    return f"t = {t_s:.2f} s"


def _fall_text(p: Played) -> str:
    if p.kinematic:
        return "kinematic"
    return "stands" if p.time_to_fall_s is None else f"falls at {p.time_to_fall_s:.2f} s"


def row_title(p: Played) -> str:
    """The text above a track's row: its label and, when simulated, whether and when it falls."""
    return f"{p.track.label}: {_fall_text(p)}"


def fall_index(p: Played) -> int | None:
    """Index of the first sample at or after the track's fall, ``None`` if it does not fall."""
    for i, t in enumerate(p.times_s):
        if p.fallen_at(float(t)):
            return i
    return None


def contact_sheet(renderer: Renderer, played: Sequence[Played]) -> Image.Image:
    """One row per track, one column per sample time; each frame labelled with its time, the first frame of
    a fallen robot framed in red and labelled ``fell``.

    The image is ``columns * width`` wide and ``rows * (title + height)`` high (pixels)."""
    w, h = renderer.opts.width, renderer.opts.height
    n = len(played[0].times_s)
    title_h = max(18, h // 10)
    sheet = Image.new("RGB", (n * w, len(played) * (title_h + h)), (255, 255, 255))
    draw = ImageDraw.Draw(sheet)
    f_title, f_time = _font(title_h - 5), _font(max(10, h // 16))
    for r, p in enumerate(played):
        y0 = r * (title_h + h)
        fell = fall_index(p)
        draw.text((6, y0 + 2), row_title(p), fill=FALL_RGB if p.time_to_fall_s is not None else TEXT_RGB,
                  font=f_title)
        for c in range(n):
            x0, y1 = c * w, y0 + title_h
            sheet.paste(Image.fromarray(renderer.frame(p, c)), (x0, y1))
            draw.text((x0 + 5, y1 + 4), _time_text(float(p.times_s[c])), fill=TEXT_RGB, font=f_time)
            if fell is not None and c == fell:
                for k in range(3):
                    draw.rectangle((x0 + k, y1 + k, x0 + w - 1 - k, y1 + h - 1 - k), outline=FALL_RGB)
                draw.text((x0 + 8, y1 + h - 8 - max(10, h // 16) - 4), f"fell at {p.time_to_fall_s:.2f} s",
                          fill=FALL_RGB, font=f_time)
            if c:
                draw.line((x0, y1, x0, y1 + h - 1), fill=(255, 255, 255))
    return sheet


def animation_frames(renderer: Renderer, played: Sequence[Played]) -> list[Image.Image]:
    """The tracks side by side at every sample time, each panel titled, with a time stamp; a fallen robot's
    panel says so from its fall on. Each image is ``len(played) * width`` x ``title + height`` pixels."""
    w, h = renderer.opts.width, renderer.opts.height
    title_h = max(18, h // 10)
    f_title, f_time = _font(title_h - 5), _font(max(12, h // 14))
    out = []
    for i, t in enumerate(played[0].times_s):
        im = Image.new("RGB", (len(played) * w, title_h + h), (255, 255, 255))
        draw = ImageDraw.Draw(im)
        for c, p in enumerate(played):
            im.paste(Image.fromarray(renderer.frame(p, i)), (c * w, title_h))
            draw.text((c * w + 6, 2), p.track.label, fill=TEXT_RGB, font=f_title)
            if p.fallen_at(float(t)):
                draw.text((c * w + 6, title_h + h - max(12, h // 14) - 8),
                          f"fell at {p.time_to_fall_s:.2f} s",
                          fill=FALL_RGB, font=f_time)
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
