"""Benchmark of the simulator's batch path against raw MuJoCo stepping on the same model, in the same run.

**Ours**: :meth:`Simulator.time_to_fall_batch` (the GA's hot path) on a batch of KHR-2HV episodes of 4 s at
50 Hz plus the 1 s settle: 70 % arm swings with a shallow squat that stand (ten amplitudes), 30 % the same
with an uncompensated forward hip pitch of 1.5 rad ramped in over 1 s, which fall at about 0.85 s, so that
early stopping matters. Only steps actually simulated are counted.

**Baseline**: :mod:`mujoco.rollout` of the same number of steps on the same model with the same threads,
constant servo targets at home, no segments, no early stop, no per-step targets: the machine's ceiling.

Rates are the best of ``repeats`` interleaved rounds (the machines are shared; best-of is the least noisy).
The episode builders are also the test episodes of ``tests/test_sim.py``.

    python -m bench.bench_simulate [--episodes 100] [--timestep S] [--threads T] [--json]
        (= imitate bench simulate)
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import dataclass

import mujoco
import numpy as np

from engine.sim import SimConfig, Simulator
from robots import RobotSpec

RATE_HZ = 50.0
MOTION_S = 4.0
FALLING_SHARE = 0.3
LEAN_RAD = 1.5


def bench_episode(spec: RobotSpec, amplitude: float, lean_rad: float) -> np.ndarray:
    """``(frames, dof)`` targets of one KHR-2HV bench episode: arm swing and squat of ``amplitude`` (0..1),
    plus a forward hip pitch of ``lean_rad`` ramped in over the first second (0 stands, 1.5 falls)."""
    t = np.arange(round(MOTION_S * RATE_HZ) + 1) / RATE_HZ
    out = np.tile(spec.home_rad, (len(t), 1))
    c = (1.0 - np.cos(np.pi * t)) / 2.0  # 0 -> 1 -> 0 every 2 s
    for joint, gain in (("Left_Shoulder", 2.0), ("Right_Shoulder", -2.0), ("Left_Arm1", 0.8),
                        ("Right_Arm1", -0.8)):
        out[:, spec.index(joint)] += gain * amplitude * c
    squat = 0.35 * amplitude * c  # hip, knee, ankle pitch with the foot kept flat
    for joint, gain in (("Left_Leg1", 1), ("Left_Leg3", -2), ("Left_Ankle", -1),
                        ("Right_Leg1", -1), ("Right_leg3", 2), ("Right_Ankle", 1)):
        out[:, spec.index(joint)] += gain * squat
    lean = np.clip(t, 0.0, 1.0) * lean_rad
    out[:, spec.index("Left_Leg1")] += lean
    out[:, spec.index("Right_Leg1")] -= lean
    return out


def bench_batch(spec: RobotSpec, episodes: int) -> np.ndarray:
    """``(episodes, frames, dof)``: every tenth-of-a-batch block has 7 standing and 3 falling episodes."""
    eps = []
    for i in range(episodes):
        amplitude = 0.4 + 0.6 * (i % 10) / 9
        falls = (i % 10) >= round(10 * (1 - FALLING_SHARE))
        eps.append(bench_episode(spec, amplitude, LEAN_RAD if falls else 0.0))
    return np.stack(eps)


@dataclass(frozen=True)
class SimBench:
    """Result of :func:`bench_simulate` (rates in physics steps per second, wall time in s)."""

    steps_per_s: float
    baseline_steps_per_s: float
    episodes: int
    fell: int
    steps: int
    seconds: float
    threads: int
    timestep_s: float

    @property
    def ratio(self) -> float:
        return self.steps_per_s / self.baseline_steps_per_s

    @property
    def episodes_per_s(self) -> float:
        return self.episodes / self.seconds

    def to_json(self) -> dict[str, float]:
        return {"steps_per_s": self.steps_per_s, "baseline_steps_per_s": self.baseline_steps_per_s,
                "ratio": self.ratio}


def bench_simulate(episodes: int = 100, repeats: int = 3, config: SimConfig | None = None) -> SimBench:
    """Time ``episodes`` KHR-2HV episodes through :meth:`Simulator.time_to_fall_batch` and the baseline."""
    if episodes < 1 or repeats < 1:
        raise ValueError(f"episodes and repeats must be >= 1, got {episodes}, {repeats}")
    with Simulator("khr2hv", config or SimConfig()) as sim:
        batch = bench_batch(sim.spec, episodes)
        threads = sim.threads
        pool = mujoco.rollout.Rollout(nthread=threads if threads > 1 else 0)
        try:
            best_ours = best_base = math.inf
            steps = 0
            ttf = np.empty(0)
            for _ in range(repeats):
                before = sim.steps_simulated
                t0 = time.perf_counter()
                ttf = sim.time_to_fall_batch(batch, RATE_HZ)
                best_ours = min(best_ours, time.perf_counter() - t0)
                steps = sim.steps_simulated - before
                best_base = min(best_base, baseline_seconds(sim, pool, episodes, math.ceil(steps / episodes)))
        finally:
            pool.close()
        base_steps = episodes * math.ceil(steps / episodes)
        duration_s = sim.episode_duration_s(batch.shape[1], RATE_HZ)
        return SimBench(
            steps_per_s=steps / best_ours, baseline_steps_per_s=base_steps / best_base, episodes=episodes,
            fell=int(np.sum(ttf < duration_s - 1e-9)), steps=steps, seconds=best_ours,
            threads=threads, timestep_s=sim.dt_s,
        )


def baseline_seconds(sim: Simulator, pool: mujoco.rollout.Rollout, nbatch: int, nstep: int) -> float:
    """Wall time of one raw rollout of ``nbatch`` x ``nstep`` steps from the standing state, ctrl at home."""
    m = sim.model
    nx = mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS.value)
    state0 = np.tile(sim.standing_state, (nbatch, 1))
    ctrl = np.tile(sim.spec.home_rad, (nbatch, nstep, 1))
    out_state = np.empty((nbatch, nstep, nx))
    out_sens = np.empty((nbatch, nstep, m.nsensordata))
    datas = [mujoco.MjData(m) for _ in range(max(1, pool.nthread))]
    t0 = time.perf_counter()
    pool.rollout([m] * nbatch, datas, state0, ctrl, skip_checks=True, nstep=nstep,
                 control_spec=mujoco.mjtState.mjSTATE_CTRL.value, state=out_state, sensordata=out_sens)
    return time.perf_counter() - t0


def rollout_ceiling_steps_per_s(sim: Simulator, episodes: int = 100, steps: int = 1000,
                                repeats: int = 3) -> float:
    """The ceiling a job's simulation is measured against: raw rollouts of ``episodes`` standing episodes of
    ``steps`` steps each on ``sim``'s model and threads, the best of ``repeats`` (steps/s)."""
    pool = mujoco.rollout.Rollout(nthread=sim.threads if sim.threads > 1 else 0)
    try:
        return max(episodes * steps / baseline_seconds(sim, pool, episodes, steps) for _ in range(repeats))
    finally:
        pool.close()


def run(args: argparse.Namespace) -> int:
    """Run :func:`bench_simulate` with the parsed options and print its report (JSON with ``--json``)."""
    r = bench_simulate(args.episodes, args.repeats, SimConfig(timestep_s=args.timestep, threads=args.threads))
    if args.json:
        print(json.dumps(r.to_json()))
        return 0
    print(f"simulate: {r.episodes} KHR-2HV episodes ({FALLING_SHARE:.0%} built to fall; {r.fell} fell), "
          f"dt {r.timestep_s * 1000:g} ms, {r.threads} threads")
    print(f"  time_to_fall_batch   {r.steps_per_s:10,.0f} steps/s  ({r.steps:,} steps in {r.seconds:.2f} s, "
          f"{r.episodes_per_s:.1f} episodes/s)")
    print(f"  raw rollout baseline {r.baseline_steps_per_s:10,.0f} steps/s  (constant ctrl, no early stop)")
    print(f"  ratio {r.ratio:.3f}")
    return 0


if __name__ == "__main__":
    import sys

    from bench import main

    sys.exit(main("simulate"))
