"""Play joint-angle trajectories on a robot in MuJoCo and measure its time to fall (the paper's stability).

An **episode** is one trajectory of servo targets ``(frames, dof)`` at ``rate_hz``, played from a robot that
has stood still at home for ``SimConfig.lead_in_s`` (that lead-in is simulated once per :class:`Simulator`
and its end state reused for every episode). Time ``t = 0`` is the first frame. The servo targets are
linearly interpolated between frames at the physics rate, clipped to the joint ranges and rate-limited to
``RobotSpec.max_velocity_rad_s`` (MuJoCo does not enforce a servo speed; this module does). After the last
frame the servos hold the last targets for ``SimConfig.settle_s``. The episode lasts
``duration_s = (frames - 1) / rate_hz + settle_s`` (rounded to whole physics steps).

The head height (z of the model's ``head`` site, m) is sampled at every physics step ``t_k = k * dt``,
``k = 0 .. duration_s / dt``; the threshold is ``fall_fraction * standing_head_height_m``, where the standing
height is the head height at the end of the lead-in.

- ``time_to_fall_s``: the first sample time whose head height is below the threshold (the paper's measure:
  the stability fitness stops growing the moment the neck drops below a threshold). ``None`` if it never
  drops; the batch form :meth:`Simulator.time_to_fall_batch` returns ``duration_s`` then.
- ``fell``: the head dropped below the threshold at some sample, during the motion or the settle.
- ``final_head_height_m``: the head height at the end of the settle. The robot **ends standing** (see
  :attr:`FallResult.ends_standing`) if it is at or above the threshold; a motion that goes down on purpose
  and gets back up (Kondo's Unhappy, PushUps) has ``fell=True`` and ``ends_standing=True``.

Speed: episodes of a batch run in :mod:`mujoco.rollout` (a C thread pool, ``SimConfig.threads`` threads) in
fixed segments of ``SimConfig.segment_s``; the per-step servo targets of each segment are computed in numpy
for the whole batch. :meth:`Simulator.time_to_fall_batch` drops fallen episodes between segments (the GA's hot
path); :meth:`Simulator.run_batch` plays every episode to its end, because the final head height is part of
its result. Results are deterministic and bit-identical for an episode whatever batch it is in, and whatever
the thread count: each episode runs on one thread from the same state, with segment boundaries at the same
times, and the constraint solver's warm start is the lead-in's at ``t = 0`` and zero at every later boundary.

Stopping: a batch can take long (many episodes, long motions). Before every segment the simulator calls its
:attr:`Simulator.should_stop` (when set); if it returns true the batch is abandoned with
:class:`SimulationStopped`, so a caller that runs generation by generation (engine.worker) can stop within
one segment and keep its last committed generation.

**Perturbations** (robustness): a :class:`Simulator` built with a :class:`Perturbation` plays its episodes on
a changed robot and floor (servo gains, floor friction, link masses, a floor slope made by tilting gravity, a
lateral push at a segment boundary); :mod:`engine.perturb` defines them and draws them from a seed
(:func:`perturbation_set`, the named set; :func:`sample_perturbation`, one combined draw). The perturbed robot
stands through its own lead-in; everything else (timing, fall threshold from its own standing head height,
early stop, determinism) is as for the nominal robot.

**Balance** (:mod:`engine.balance`): the compiled model carries sensors of the centre of mass, the floor's
centre of pressure and each foot's floor contact and sole points, so the same rollouts give the support margin
of the centre of mass (:attr:`FallResult.min_margin_m`, ``time_to_fall_batch(..., margins=True)``) at no extra
simulation.

(About 610 lines: :class:`Simulator`'s lead-in, per-segment servo targets and batch loop share one compiled
model, its state buffers and the timing rules above, and the batch loop is the GA's hot path; the
perturbations and the balance sensors already live in :mod:`engine.perturb` and :mod:`engine.balance`.)
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal, overload

import mujoco
import numpy as np
from mujoco import rollout

import robots
from engine.balance import BalanceSensors, add_balance_sensors, find_feet
from engine.contract import (
    FALL_FRACTION,
    SETTLE_S,
    episode_duration_s,
    episode_steps,
    sample_time_s,
    sim_problems,
)
from engine.perturb import (  # noqa: F401 - re-exported: engine.sim is where callers find them
    FLOOR_GEOM,
    FRICTION_RANGE,
    GAIN_RANGE,
    MASS_RANGE,
    PUSH_AT_RANGE,
    PUSH_MPS,
    SET_SIZE,
    SLOPE_DEG,
    Perturbation,
    nominal_perturbation,
    perturbation_set,
    sample_perturbation,
)
from motions.motion import Motion, MotionError
from robots import RobotSpec

HEAD_SENSOR = "head_pos"
"""Name of the ``framepos`` sensor of the ``head`` site that the simulator reads (added if a model lacks
it)."""

_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CTRL_SPEC = mujoco.mjtState.mjSTATE_CTRL.value
_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
              mujoco.mjtWarning.mjWARN_BADQACC)


def _diverged_as_nan(t0: np.ndarray, times: np.ndarray, head: np.ndarray, diverged: np.ndarray,
                     alive: np.ndarray) -> np.ndarray:
    """``(len(alive), n)`` head heights with NaN from the step where an episode diverged on: MuJoCo resets a
    state holding NaN, Inf or huge values (its simulation time restarts at 0), which would otherwise read as
    a robot standing at its reference pose. ``t0 (len(alive),)`` the segment's start times, ``times
    (len(alive), n)`` the simulation time after each step; ``diverged (batch,)`` is updated in place."""
    steps = np.diff(np.concatenate([t0[:, None], times], axis=1), axis=1)
    bad = ~(steps > 0) | diverged[alive][:, None]
    if not bad.any():
        return head
    head = head.copy()
    head[np.cumsum(bad, axis=1) > 0] = np.nan
    diverged[alive] |= bad.any(axis=1)
    return head

def fallen(head_m: np.ndarray, threshold_m: float) -> np.ndarray:
    """Where the robot counts as fallen: ``(...)`` bool of head heights ``head_m (...)`` (m) not at or above
    ``threshold_m`` (m). A NaN head (a diverged simulation, :func:`_diverged_as_nan`) is a fall; every fall
    test (the simulator's, the renderer's) uses this rule."""
    return ~(np.asarray(head_m) >= threshold_m)


MARGIN_SAMPLE_S = 0.01
"""The support margin is computed at the physics steps ``k`` with ``k % round(MARGIN_SAMPLE_S / dt) == 0``
(every 5th step at dt 2 ms): the contact points move little in 10 ms and the hull is the costly part."""


class SimulationStopped(Exception):  # noqa: N818 - a request honoured, not an error
    """A batch abandoned between two segments because :attr:`Simulator.should_stop` returned true."""


@dataclass(frozen=True)
class SimConfig:
    """How an episode is simulated and judged.

    The valid ranges of ``timestep_s``, ``fall_fraction`` and ``settle_s`` are those of a job's
    (:func:`engine.contract.sim_problems`).

    Attributes:
        timestep_s: physics step (s); ``None`` uses the scene's own ``<option timestep>`` (2 ms for the
            KHR-2HV, see ``robots/khr2hv/README.md``).
        fall_fraction: fallen when the head height is below ``fall_fraction`` x the standing head height.
        settle_s: after the last frame the servos hold the final targets this long (s), then the final head
            height is read.
        lead_in_s: standing at home before the motion starts (s); simulated once, the state reused.
        threads: threads of the rollout pool; ``None`` means ``os.cpu_count()``.
        segment_s: length of the rollout segments (s) between which fallen episodes are dropped.
    """

    timestep_s: float | None = None
    fall_fraction: float = FALL_FRACTION
    settle_s: float = SETTLE_S
    lead_in_s: float = 1.0
    threads: int | None = None
    segment_s: float = 0.25

    def __post_init__(self) -> None:
        problems = sim_problems(self.timestep_s, self.fall_fraction, self.settle_s)
        if problems:
            raise ValueError(problems[0])
        if self.lead_in_s < 0:
            raise ValueError(f"lead_in_s must be >= 0, got {self.lead_in_s}")
        if self.threads is not None and self.threads < 1:
            raise ValueError(f"threads must be >= 1, got {self.threads}")
        if not self.segment_s > 0:
            raise ValueError(f"segment_s must be > 0, got {self.segment_s}")


@dataclass(frozen=True)
class FallResult:
    """Outcome of one episode (heights in m, times in s from the first frame).

    ``min_margin_m`` is the smallest support margin (m) of the centre of mass's ground projection to the
    polygon of the robot's floor contacts (:mod:`engine.balance`; positive inside) over the margin samples
    from ``t = 0`` to the fall (the first sample below the threshold, included) or the end, and
    ``min_margin_t_s`` its time; samples where nothing touches the floor are skipped (both None if nothing
    ever does). Margins are sampled every :data:`MARGIN_SAMPLE_S`.
    """

    fell: bool
    time_to_fall_s: float | None
    duration_s: float
    min_head_height_m: float
    final_head_height_m: float
    standing_head_height_m: float
    fall_fraction: float = FALL_FRACTION
    min_margin_m: float | None = None
    min_margin_t_s: float | None = None

    @property
    def threshold_m(self) -> float:
        """Head height below which the robot counts as fallen."""
        return self.fall_fraction * self.standing_head_height_m

    @property
    def ends_standing(self) -> bool:
        """The head is at or above the threshold at the end of the settle."""
        return self.final_head_height_m >= self.threshold_m

    def to_json(self) -> dict[str, Any]:
        """The result as a JSON object with exactly the six documented keys."""
        return {
            "fell": self.fell,
            "time_to_fall_s": self.time_to_fall_s,
            "duration_s": self.duration_s,
            "min_head_height_m": self.min_head_height_m,
            "final_head_height_m": self.final_head_height_m,
            "standing_head_height_m": self.standing_head_height_m,
        }


def _root_body(mjspec: mujoco.MjSpec) -> str:
    """Name of the floating base (the body of the free joint; else the world's first child)."""
    for b in mjspec.bodies:
        if any(j.type == mujoco.mjtJoint.mjJNT_FREE for j in b.joints):
            return str(b.name)
    return str(mjspec.worldbody.first_body().name)


_COMPILED: dict[tuple[str, float, str], tuple[mujoco.MjModel, int]] = {}
"""Compiled scenes by (scene path, its modification time, head site): a perturbed simulator copies it."""


def _compile_with_head_sensor(spec: RobotSpec) -> tuple[mujoco.MjModel, int]:
    """A private compiled copy of the robot's scene and the sensordata index of the head height (z).

    The balance sensors of :func:`engine.balance.add_balance_sensors` are added too (sensors do not change
    the physics); the feet are the bodies that touch the floor after standing 1 s at home. Compiled once per
    process and scene file; every call returns its own copy."""
    key = (str(spec.scene_path), spec.scene_path.stat().st_mtime, spec.head_site)
    if key not in _COMPILED:
        _COMPILED[key] = _compile(spec)
    model, adr = _COMPILED[key]
    return copy.copy(model), adr


def _compile(spec: RobotSpec) -> tuple[mujoco.MjModel, int]:
    mjspec = mujoco.MjSpec.from_file(str(spec.scene_path))
    if not any(s.name == HEAD_SENSOR for s in mjspec.sensors):
        mjspec.add_sensor(name=HEAD_SENSOR, type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                          objtype=mujoco.mjtObj.mjOBJ_SITE, objname=spec.head_site)
    plain = mjspec.compile()
    d = mujoco.MjData(plain)
    mujoco.mj_resetDataKeyframe(plain, d, plain.key("home").id)
    d.ctrl[:] = spec.home_rad
    mujoco.mj_step(plain, d, round(1.0 / plain.opt.timestep))
    mujoco.mj_forward(plain, d)
    add_balance_sensors(mjspec, _root_body(mjspec), FLOOR_GEOM, find_feet(plain, d, FLOOR_GEOM))
    model = mjspec.compile()
    sensor = model.sensor(HEAD_SENSOR)
    if model.sensor_objid[sensor.id] != model.site(spec.head_site).id:
        raise ValueError(f"{spec.scene_path}: sensor {HEAD_SENSOR!r} must be a framepos of site "
                         f"{spec.head_site!r}")
    return model, int(model.sensor_adr[sensor.id]) + 2


def _lateral_velocity_index(model: mujoco.MjModel) -> int:
    """Index in the ``mjSTATE_FULLPHYSICS`` state of the free joint's world-y linear velocity."""
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if len(free) != 1:
        raise ValueError("a push needs exactly one free joint (the floating base), the model has "
                         f"{len(free)}")
    qvel0 = mujoco.mj_stateSize(model,
                                mujoco.mjtState.mjSTATE_TIME.value | mujoco.mjtState.mjSTATE_QPOS.value)
    return int(qvel0 + model.jnt_dofadr[free[0]] + 1)


class Simulator:
    """Plays servo-target trajectories on one robot and measures time to fall.

    Attributes:
        spec: the robot.
        config: the simulation settings.
        model: this simulator's own compiled scene (timestep applied).
        dt_s: physics step (s).
        threads: threads of the rollout pool.
        standing_head_height_m: head height at the end of the lead-in at home (m).
        should_stop: called before every segment of a batch (when set); true abandons the batch with
            :class:`SimulationStopped`. It must be cheap: it runs every ``segment_s`` of simulated time.
    """

    def __init__(self, robot: str | RobotSpec, config: SimConfig = SimConfig(),
                 perturbation: Perturbation | None = None) -> None:
        """``perturbation``: play every episode on the robot and floor it changes (None: the nominal ones)."""
        self.spec: RobotSpec = robots.load(robot) if isinstance(robot, str) else robot
        self.config = config
        self.perturbation = perturbation
        self.model, self._head_adr = _compile_with_head_sensor(self.spec)
        if config.timestep_s is not None:
            self.model.opt.timestep = config.timestep_s
        if perturbation is not None:
            perturbation.apply(self.model)
        self._push_adr = _lateral_velocity_index(self.model) if perturbation is not None else -1
        self.dt_s = float(self.model.opt.timestep)
        self.threads: int = config.threads or os.cpu_count() or 1
        self._datas = [mujoco.MjData(self.model) for _ in range(self.threads)]
        self._pool = rollout.Rollout(nthread=self.threads if self.threads > 1 else 0)
        self._segment_steps = max(1, round(config.segment_s / self.dt_s))
        self._vmax_step = self.spec.max_velocity_rad_s * self.dt_s
        self._home_ctrl = np.asarray(self.spec.home_rad, dtype=float)
        self._balance = BalanceSensors(self.model)
        self._margin_stride = max(1, round(MARGIN_SAMPLE_S / self.dt_s))
        self._state0, self._warm0, self.standing_head_height_m = self._lead_in()
        self._threshold = config.fall_fraction * self.standing_head_height_m
        self._steps_total = 0
        self.should_stop: Callable[[], bool] | None = None

    # ------------------------------------------------------------------ setup
    def _lead_in(self) -> tuple[np.ndarray, np.ndarray, float]:
        """Stand at home for ``lead_in_s``; returns the end state, its warm start and the head height."""
        m, d = self.model, self._datas[0]
        mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
        d.ctrl[:] = self._home_ctrl
        nstep = round(self.config.lead_in_s / self.dt_s)
        if nstep:
            mujoco.mj_step(m, d, nstep)
        mujoco.mj_forward(m, d)
        if any(d.warning[int(w)].number for w in _BAD_STATE):
            raise ValueError(f"{self.spec.scene_path}: standing at home the simulation diverges (MuJoCo: "
                             "NaN, Inf or huge value in the state); run 'imitate robots check' on the folder")
        state = np.empty(mujoco.mj_stateSize(m, _STATE_SPEC))
        mujoco.mj_getState(m, d, state, _STATE_SPEC)
        return state, d.qacc_warmstart.copy(), float(d.sensordata[self._head_adr])

    def push_step(self, frames: int, rate_hz: float) -> int | None:
        """The physics step at whose start the perturbation's push comes (a segment boundary), or None."""
        if self.perturbation is None or self.perturbation.push_mps == 0:
            return None
        k = self.perturbation.push_at * (frames - 1) / rate_hz / self.dt_s
        seg = self._segment_steps
        return math.ceil(k / seg) * seg

    @property
    def standing_state(self) -> np.ndarray:
        """``(nstate,)`` full physics state (``mjSTATE_FULLPHYSICS``) at the end of the lead-in; every
        episode starts from it."""
        return self._state0.copy()

    @property
    def standing_warmstart(self) -> np.ndarray:
        """``(nv,)`` the constraint solver's warm start (``qacc_warmstart``) at the end of the lead-in; an
        episode's first segment starts from it, every later segment from zero."""
        return self._warm0.copy()

    @property
    def segment_steps(self) -> int:
        """Physics steps per rollout segment (the warm start is reset at every segment boundary)."""
        return self._segment_steps

    def close(self) -> None:
        """Stop the rollout thread pool (also done when the simulator is garbage-collected)."""
        if self._pool.rollout_ is not None:
            self._pool.close()

    def __enter__(self) -> Simulator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ public API
    def episode_steps(self, frames: int, rate_hz: float) -> int:
        """Number of head-height samples (= physics steps) of an episode of ``frames`` frames."""
        return episode_steps(frames, rate_hz, self.config.settle_s, self.dt_s)

    def episode_duration_s(self, frames: int, rate_hz: float) -> float:
        """Length (s) of an episode of ``frames`` frames: the time to fall of one that never falls."""
        return episode_duration_s(frames, rate_hz, self.config.settle_s, self.dt_s)

    def run(self, targets_rad: np.ndarray, rate_hz: float) -> FallResult:
        """Play one trajectory ``(frames, dof)`` of servo targets (rad, spec joint order) at ``rate_hz``."""
        t = np.asarray(targets_rad, dtype=float)
        if t.ndim != 2:
            raise ValueError(f"targets_rad must be (frames, {self.spec.dof}), got shape {t.shape}")
        return self.run_batch(t[None], rate_hz)[0]

    def run_motion(self, motion: Motion) -> FallResult:
        """Play a :class:`Motion` of this robot; joints it does not list stay at home."""
        if motion.robot != self.spec.name:
            raise MotionError(f"motion {motion.name or '(unnamed)'} is for robot {motion.robot!r}, "
                              f"not {self.spec.name!r}")
        return self.run(motion.full(self.spec), motion.rate_hz)

    def run_batch(self, targets_rad: np.ndarray, rate_hz: float) -> list[FallResult]:
        """Play ``(batch, frames, dof)`` trajectories to their end on all threads; one result each."""
        balance: list[list[np.ndarray]] = []
        heads, duration = self._simulate(targets_rad, rate_hz, stop_at_fall=False, balance=balance)
        return [self._result(h, b, duration) for h, b in zip(heads, balance, strict=True)]

    def _result(self, h: np.ndarray, b: list[np.ndarray], duration: float) -> FallResult:
        """The :class:`FallResult` of head heights ``h (steps,)`` and margin chunks ``b``."""
        below = np.flatnonzero(fallen(h, self._threshold))  # a NaN head (diverged) is a fall
        margin, k_margin = self._min_margin(b, int(below[0]) if below.size else len(h))
        return FallResult(
            fell=bool(below.size),
            time_to_fall_s=self._time(int(below[0])) if below.size else None,
            duration_s=duration,
            min_head_height_m=float(h.min()),
            final_head_height_m=float(h[-1]),
            standing_head_height_m=self.standing_head_height_m,
            fall_fraction=self.config.fall_fraction,
            min_margin_m=margin,
            min_margin_t_s=None if k_margin is None else self._time(k_margin),
        )

    @overload
    def time_to_fall_batch(self, targets_rad: np.ndarray, rate_hz: float,
                           *, margins: Literal[False] = False) -> np.ndarray: ...

    @overload
    def time_to_fall_batch(self, targets_rad: np.ndarray, rate_hz: float,
                           *, margins: Literal[True]) -> tuple[np.ndarray, np.ndarray]: ...

    def time_to_fall_batch(self, targets_rad: np.ndarray, rate_hz: float, *, margins: bool = False
                           ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """``(batch,)`` time to fall (s) of ``(batch, frames, dof)`` trajectories; ``duration_s`` for those
        that never fall. Fallen episodes stop early; the times equal :meth:`run_batch`'s exactly.

        ``margins=True`` returns ``(time_to_fall_s, min_margin_m)``, both ``(batch,)``: the second is
        :attr:`FallResult.min_margin_m` (m, up to and including the fall; nan where the robot never touched
        the floor), equal to :meth:`run_batch`'s exactly."""
        balance: list[list[np.ndarray]] | None = [] if margins else None
        heads, duration = self._simulate(targets_rad, rate_hz, stop_at_fall=True, balance=balance)
        out = np.full(len(heads), duration)
        mins = np.full(len(heads), np.nan)
        for i, h in enumerate(heads):
            below = np.flatnonzero(fallen(h, self._threshold))
            if below.size:
                out[i] = self._time(int(below[0]))
            if balance is not None:
                m, _ = self._min_margin(balance[i], int(below[0]) if below.size else len(h))
                mins[i] = np.nan if m is None else m
        return (out, mins) if margins else out

    def trace(self, targets_rad: np.ndarray, rate_hz: float) -> tuple[FallResult, np.ndarray]:
        """Play one trajectory ``(frames, dof)`` to its end; its :class:`FallResult` and the sensor data of
        every physics step ``(steps, nsensordata)`` (step ``k`` describes the state at ``t = k * dt``; read it
        with :attr:`balance` and :attr:`head_index`)."""
        t = np.asarray(targets_rad, dtype=float)
        if t.ndim != 2:
            raise ValueError(f"targets_rad must be (frames, {self.spec.dof}), got shape {t.shape}")
        record: list[list[np.ndarray]] = []
        balance: list[list[np.ndarray]] = []
        heads, duration = self._simulate(t[None], rate_hz, stop_at_fall=False, balance=balance, record=record)
        return self._result(heads[0], balance[0], duration), np.concatenate(record[0])

    @property
    def balance(self) -> BalanceSensors:
        """Where the balance sensors are in the sensor data (:mod:`engine.balance`)."""
        return self._balance

    @property
    def margin_stride(self) -> int:
        """Physics steps between two support-margin samples (``MARGIN_SAMPLE_S / dt``)."""
        return self._margin_stride

    @property
    def head_index(self) -> int:
        """Index of the head height (z, m) in the sensor data."""
        return self._head_adr

    def _min_margin(self, chunks: list[np.ndarray], k_end: int) -> tuple[float | None, int | None]:
        """Smallest CoM support margin (m) and its step among the margin samples ``k <= k_end`` of one
        episode (``chunks``: ``(2, S)`` arrays of steps and margins); None if none touches the floor."""
        if not chunks:
            return None, None
        ks, ms = np.concatenate(chunks, axis=1)
        use = (ks <= k_end) & ~np.isnan(ms)
        if not use.any():
            return None, None
        i = int(np.argmin(np.where(use, ms, np.inf)))
        return float(ms[i]), int(ks[i])

    def time_to_fall_many(self, batches: Sequence[tuple[np.ndarray, float]]) -> list[np.ndarray]:
        """:meth:`time_to_fall_batch` of several ``(targets (batch, frames, dof), rate_hz)``, one after the
        other (``engine.contract.StabilitySimulator``; a cluster's simulator runs them at once)."""
        return [self.time_to_fall_batch(t, r) for t, r in batches]

    # ------------------------------------------------------------------ the engine
    def _time(self, k: int) -> float:
        """Time (s) of sample ``k`` (:func:`engine.contract.sample_time_s`)."""
        return sample_time_s(k, self.dt_s)

    def _check(self, targets_rad: np.ndarray, rate_hz: float) -> np.ndarray:
        t = np.asarray(targets_rad, dtype=float)
        if t.ndim != 3 or t.shape[2] != self.spec.dof or t.shape[1] < 1:
            raise ValueError(f"targets_rad must be (batch, frames >= 1, {self.spec.dof}) for "
                             f"{self.spec.name}, got shape {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ValueError("targets_rad has non-finite values")
        if not (rate_hz > 0 and math.isfinite(rate_hz)):
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        return np.clip(t, self.spec.lower_rad, self.spec.upper_rad)

    def _needs_cap(self, t: np.ndarray, rate_hz: float) -> np.ndarray:
        """``(batch,)`` whether an episode's targets ever move faster than the servo speed limit."""
        fast = np.zeros(len(t), dtype=bool)
        if t.shape[1] > 1:
            fast |= (np.abs(np.diff(t, axis=1)).max(axis=(1, 2)) * rate_hz) > self.spec.max_velocity_rad_s
        fast |= np.abs(t[:, 0] - self._home_ctrl).max(axis=1) > self._vmax_step
        return fast

    def _targets(self, t: np.ndarray, rate_hz: float, k0: int, k1: int) -> np.ndarray:
        """``(batch, k1 - k0, dof)`` linearly interpolated targets at steps ``k0 .. k1 - 1``."""
        u = np.arange(k0, k1) * (self.dt_s * rate_hz)
        last = t.shape[1] - 1
        i = np.minimum(np.floor(u).astype(np.intp), last)
        frac = np.where(i < last, u - i, 0.0)[None, :, None]
        j = np.minimum(i + 1, last)
        return t[:, i] * (1.0 - frac) + t[:, j] * frac

    def _rate_limit(self, ctrl: np.ndarray, prev: np.ndarray) -> None:
        """Cap ``ctrl (batch, steps, dof)`` in place to ``max_velocity`` x dt per step, starting from
        ``prev``."""
        v = self._vmax_step
        for k in range(ctrl.shape[1]):
            prev = prev + np.clip(ctrl[:, k] - prev, -v, v)
            ctrl[:, k] = prev

    def _segment_ctrl(self, t: np.ndarray, rate_hz: float, k0: int, k1: int, alive: np.ndarray,
                      capped: np.ndarray, prev_ctrl: np.ndarray) -> np.ndarray:
        """``(len(alive), k1 - k0, dof)`` servo targets of the episodes ``alive`` at steps ``k0 .. k1 - 1``.

        Episodes flagged in ``capped`` are rate-limited from their previous targets ``prev_ctrl`` (updated in
        place); the others are the interpolated targets unchanged (so an episode's targets never depend on
        the rest of its batch)."""
        ctrl = self._targets(t[alive], rate_hz, k0, k1)
        cap = capped[alive]
        if cap.any():
            sub = ctrl[cap]
            self._rate_limit(sub, prev_ctrl[alive[cap]])
            ctrl[cap] = sub
            prev_ctrl[alive[cap]] = sub[:, -1]
        return ctrl

    def servo_targets(self, targets_rad: np.ndarray, rate_hz: float) -> np.ndarray:
        """``(batch, steps, dof)`` servo targets (rad) sent at each physics step of the episodes of
        ``targets_rad (batch, frames, dof)``: interpolated, clipped to the joint ranges, speed-capped."""
        t = self._check(targets_rad, rate_hz)
        nsteps = self.episode_steps(t.shape[1], rate_hz)
        capped = self._needs_cap(t, rate_hz)
        prev_ctrl = np.tile(self._home_ctrl, (len(t), 1))
        alive = np.arange(len(t))
        return np.concatenate([self._segment_ctrl(t, rate_hz, k0, min(nsteps, k0 + self._segment_steps),
                                                  alive,
                                                  capped, prev_ctrl)
                               for k0 in range(0, nsteps, self._segment_steps)], axis=1)

    def _simulate(self, targets_rad: np.ndarray, rate_hz: float, stop_at_fall: bool,
                  balance: list[list[np.ndarray]] | None = None,
                  record: list[list[np.ndarray]] | None = None) -> tuple[list[np.ndarray], float]:
        """Head heights ``(steps,)`` of each episode (shorter for episodes stopped at their fall).

        ``balance``: if given, filled with one list per episode of ``(2, S)`` arrays, the steps and CoM
        support margins of each segment's margin samples. ``record``: if given, filled with one list per
        episode of its segments' sensor data ``(steps, nsensordata)``.

        One function (C901 13): the GA's hot path, one loop over segments whose state (the live episodes,
        their physics state, the warm start, the outputs) changes together every segment; it stays whole
        so that the loop body is read, and profiled, in one place."""
        t = self._check(targets_rad, rate_hz)
        nbatch = len(t)
        nsteps = self.episode_steps(t.shape[1], rate_hz)
        duration = self.episode_duration_s(t.shape[1], rate_hz)
        if nbatch == 0:
            return [], duration
        capped = self._needs_cap(t, rate_hz)
        prev_ctrl = np.tile(self._home_ctrl, (nbatch, 1))
        state = np.tile(self._state0, (nbatch, 1))
        warm: np.ndarray | None = np.tile(self._warm0, (nbatch, 1))
        alive = np.arange(nbatch)
        chunks: list[list[np.ndarray]] = [[] for _ in range(nbatch)]
        diverged = np.zeros(nbatch, dtype=bool)
        nx = state.shape[1]
        push = self.push_step(t.shape[1], rate_hz)
        if balance is not None:
            balance[:] = [[] for _ in range(nbatch)]
        if record is not None:
            record[:] = [[] for _ in range(nbatch)]
        for k0 in range(0, nsteps, self._segment_steps):
            if self.should_stop is not None and self.should_stop():
                raise SimulationStopped(f"stopped at {self._time(k0)} s of a {duration} s batch of {nbatch} "
                                        "episodes")
            if k0 == push and self.perturbation is not None:
                state[alive, self._push_adr] += self.perturbation.push_mps
            k1 = min(nsteps, k0 + self._segment_steps)
            n = k1 - k0
            ctrl = self._segment_ctrl(t, rate_hz, k0, k1, alive, capped, prev_ctrl)
            nb = len(alive)
            out_state = np.empty((nb, n, nx))
            out_sens = np.empty((nb, n, self.model.nsensordata))
            self._pool.rollout(
                [self.model] * nb, self._datas, np.ascontiguousarray(state[alive]),
                np.ascontiguousarray(ctrl), skip_checks=True, nstep=n, control_spec=_CTRL_SPEC,
                initial_warmstart=None if warm is None else np.ascontiguousarray(warm[alive]),
                state=out_state, sensordata=out_sens,
            )
            warm = None
            self._steps_total += nb * n
            head = _diverged_as_nan(state[alive, 0], out_state[:, :, 0], out_sens[:, :, self._head_adr],
                                    diverged, alive)
            state[alive] = out_state[:, -1]
            for row, ep in enumerate(alive):
                chunks[ep].append(head[row].copy())
                if record is not None:
                    record[ep].append(out_sens[row].copy())
            if balance is not None:
                first = -k0 % self._margin_stride
                com = self._balance.com_margins(out_sens[:, first::self._margin_stride])
                ks = np.arange(k0 + first, k1, self._margin_stride, dtype=float)
                for row, ep in enumerate(alive):
                    balance[ep].append(np.stack([ks, com[row]]))
            if stop_at_fall:
                alive = alive[~fallen(head, self._threshold).any(axis=1)]
                if not alive.size:
                    break
        return [np.concatenate(c) for c in chunks], duration

    @property
    def steps_simulated(self) -> int:
        """Physics steps simulated by this simulator's episodes so far (lead-in excluded)."""
        return self._steps_total
