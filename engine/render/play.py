"""Playing a track: its poses at the sample times, simulated (the time to fall the simulator's) or
kinematic."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from engine.render.options import RenderError
from engine.sim import SimConfig, Simulator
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
