"""Playing a track: its poses at the sample times, simulated (the time to fall the simulator's) or
kinematic."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from engine.balance import com_xy, support_polygon
from engine.render.options import RenderError
from engine.sim import SimConfig, Simulator, _diverged_as_nan, fallen
from motions.motion import Motion

_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CTRL_SPEC = mujoco.mjtState.mjSTATE_CTRL.value

MOVE_TOL_RAD = 0.005
"""A track whose every joint's range over the motion is below this (rad, 0.29 deg) does not move."""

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
        com_xy: ``(n, 2)`` ground projection of the centre of mass (m, world) at each sample time, if the
            balance was asked for (:func:`play`'s ``balance``).
        support_xy: each sample's support polygon ``(k, 2)`` (m, world, counter-clockwise; ``k = 0`` when
            nothing presses on the floor), if the balance was asked for and the track was simulated.
    """

    track: Track
    times_s: np.ndarray
    qpos: np.ndarray
    kinematic: bool
    time_to_fall_s: float | None
    duration_s: float
    com_xy: np.ndarray | None = None
    support_xy: tuple[np.ndarray, ...] | None = None

    @property
    def robot(self) -> str:
        return self.track.motion.robot

    def take(self, index: slice) -> Played:
        """The same track at a subset of its sample times."""
        return Played(self.track, self.times_s[index], self.qpos[index], self.kinematic, self.time_to_fall_s,
                      self.duration_s, None if self.com_xy is None else self.com_xy[index],
                      None if self.support_xy is None else self.support_xy[index])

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


def first_fall_s(heads_m: np.ndarray, threshold_m: float, dt_s: float) -> float | None:
    """Time (s) of the first of the per-step head heights ``heads_m (nsteps,)`` (m) at which the robot has
    fallen by the simulator's rule (:func:`engine.sim.fallen`: a NaN head is a fall), ``None`` if none."""
    below = np.flatnonzero(fallen(heads_m, threshold_m))
    return round(int(below[0]) * dt_s, 9) if below.size else None


def play(track: Track, times_s: np.ndarray, config: SimConfig, kinematic: bool = False,
         balance: bool = False) -> Played:
    """Play ``track`` and take its poses at ``times_s`` (s, within the episode).

    Simulated: the motion's servo targets go through a :class:`engine.sim.Simulator` built with ``config``
    (its lead-in, interpolation, clipping, speed cap, segment warm starts) and the full state is recorded at
    every physics step; the pose at ``t`` is the state at step ``round(t / dt)``. The time to fall is the
    head-height rule of the simulator at the same steps. Kinematic: the joint angles interpolated at ``t``,
    clipped to the limits, on the home base pose.

    ``balance``: also record the centre of mass's ground projection at each sample and, simulated, the
    support polygon: the convex hull (:func:`engine.balance.support_polygon`) of the sole points of the feet
    that touch the floor, read from the simulator's balance sensors in the played state
    (:class:`engine.balance.BalanceSensors`, the polygon of :attr:`engine.sim.FallResult.min_margin_m`).
    A kinematic track has no contacts, so it gets the CoM only (:func:`engine.balance.com_xy`)."""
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
            com = _kinematic_com(sim.model, qpos) if balance else None
            return Played(track, times, qpos, True, None, duration, com)
        states, sens, heads = _rollout_states(sim, targets, motion.rate_hz, nsteps)
        ttf = first_fall_s(heads, sim.config.fall_fraction * sim.standing_head_height_m, sim.dt_s)
        k = np.clip(np.round(times / sim.dt_s).astype(np.intp), 0, nsteps - 1)
        nq = sim.model.nq
        com, support = _balance(sim, sens[k]) if balance else (None, None)
        return Played(track, times, states[k, 1:1 + nq].copy(), False, ttf, duration, com, support)
    finally:
        sim.close()


def _kinematic_com(model: mujoco.MjModel, qpos: np.ndarray) -> np.ndarray:
    """``(n, 2)`` CoM ground projections (m) of the poses ``qpos (n, nq)``."""
    data = mujoco.MjData(model)
    out = np.empty((len(qpos), 2))
    for i, q in enumerate(qpos):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        out[i] = com_xy(model, data)
    return out


def _balance(sim: Simulator, sens: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, ...]]:
    """CoM ground projections ``(n, 2)`` (m) and support polygons (each ``(k, 2)``, m) from the simulator's
    balance sensors ``sens (n, nsensordata)`` (:class:`engine.balance.BalanceSensors`): the hull of the sole
    points of the feet touching the floor, the polygon the simulator's support margin is measured against."""
    bal = sim.balance
    pts, down = bal.sole_points(sens)
    return np.array(bal.com_xy(sens)), tuple(support_polygon(p[d]) for p, d in zip(pts, down, strict=True))


def _rollout_states(sim: Simulator, targets_rad: np.ndarray, rate_hz: float, nsteps: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(nsteps, nstate)`` full physics states, ``(nsteps, nsensordata)`` sensor values and ``(nsteps,)``
    head heights (m) of one episode; the head is NaN from a step where the simulation diverged (MuJoCo resets
    such a state, which would otherwise read as the robot standing at its reference pose;
    :func:`engine.sim._diverged_as_nan`).

    The episode runs in the simulator's segments from its standing state, the first segment warm-started
    from the lead-in and the later ones from zero, exactly as :meth:`Simulator.run_batch` plays it (a test
    checks that the times to fall agree)."""
    ctrl = sim.servo_targets(targets_rad[None], rate_hz)[0]
    model = sim.model
    data = mujoco.MjData(model)
    nx = mujoco.mj_stateSize(model, _STATE_SPEC)
    states = np.empty((nsteps, nx))
    sens = np.empty((nsteps, model.nsensordata))
    heads = np.empty(nsteps)
    head_adr = int(model.sensor_adr[model.sensor("head_pos").id]) + 2
    state = sim.standing_state
    warm: np.ndarray | None = sim.standing_warmstart
    seg = sim.segment_steps
    diverged, only = np.zeros(1, dtype=bool), np.zeros(1, dtype=np.intp)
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
            heads[k0:k1] = _diverged_as_nan(state[:1], out_state[:, :, 0], out_sens[:, :, head_adr],
                                                     diverged, only)[0]
            state = out_state[0, -1].copy()
    return states, sens, heads
