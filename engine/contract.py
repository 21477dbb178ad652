"""What a job and its stability check must agree on, defined once and importable without numpy or MuJoCo.

:class:`engine.jobspec.JobSpec` / ``SimSettings`` (the job as stored), :class:`engine.sim.SimConfig` (the
simulator) and the CLI's parser (choices and defaults) all read these names, so the methods, the fall
threshold, the settle time, the timestep's valid range and the length of an episode cannot disagree.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any, Protocol

if TYPE_CHECKING:
    import numpy as np

METHODS: tuple[str, ...] = ("similarity", "mixed", "separated", "pareto")
"""The paper's three methods: similarity only; similarity x stability every generation; similarity, then
stability with similarity breaking ties; and NSGA-II over similarity and the balance score (engine.pareto)."""
BALANCES: tuple[str, ...] = ("time", "margin")
"""The stability scores (engine.balance_fitness): ``time``, the paper's time-to-fall fraction; ``margin``,
time to fall for falls and the minimum support margin for stands."""
MULTI_MODES: tuple[str, ...] = ("joint", "sequential")
"""How several training motions are combined: errors summed every generation, or one motion after another."""


class JobSpecError(ValueError):
    """A job specification that is incomplete or has a value out of range; the message says which."""


def robot_names() -> tuple[str, ...]:
    """Every robot a job may name as teacher or student: the built-ins and the added robots found
    (:func:`robots.discovery.robot_dirs`; reads folders, loads no model)."""
    from robots.discovery import robot_dirs

    return tuple(robot_dirs())


def check_pair(teacher: str, student: str, where: str = "") -> None:
    """:class:`JobSpecError` naming the robot and listing the valid ones when ``teacher`` or ``student`` is
    not a robot found (``where``: a prefix such as ``"job.toml:3: "``)."""
    valid = robot_names()
    for role, name in (("teacher", teacher), ("student", student)):
        if name not in valid:
            raise JobSpecError(f"{where}{role}: unknown robot {name!r}; valid robots: {', '.join(valid)} "
                               f"(add one with 'imitate robots add DIR')")


FALL_FRACTION = 0.6
"""Fallen when the head is below this fraction of its standing height."""
SETTLE_S = 1.0
"""Seconds the servos hold the last targets after the last frame of an episode."""
TIMESTEP_RANGE_S: tuple[float, float] = (0.0001, 0.01)
"""Valid physics steps (s), ends included: below 0.1 ms a run takes hours; above 10 ms the KHR-2HV's contacts
are no longer resolved (its realism gates hold at 2 and 5 ms, ``tests/test_gates_khr2hv.py``)."""
SETTLE_RANGE_S: tuple[float, float] = (0.0, 10.0)
"""Valid settle times (s), ends included."""


def sim_problems(timestep_s: float | None, fall_fraction: float, settle_s: float) -> list[str]:
    """What is wrong with a stability check's settings (empty if nothing), one phrase per setting that names
    it.

    ``timestep_s`` None means the model's own step (2 ms for both shipped robots) and is always valid.
    """
    out = []
    if not 0.0 < fall_fraction < 1.0:
        out.append(f"fall_fraction must be in (0, 1), got {fall_fraction}")
    lo, hi = TIMESTEP_RANGE_S
    if timestep_s is not None and not lo <= timestep_s <= hi:
        out.append(f"timestep_s must be in [{lo:g}, {hi:g}] s, got {timestep_s}")
    lo, hi = SETTLE_RANGE_S
    if not lo <= settle_s <= hi:
        out.append(f"settle_s must be in [{lo:g}, {hi:g}] s, got {settle_s}")
    return out


def episode_steps(frames: int, rate_hz: float, settle_s: float, dt_s: float) -> int:
    """Head-height samples (= physics steps, the one at t = 0 included) of an episode: ``frames`` frames at
    ``rate_hz`` then ``settle_s`` holding the last pose, in whole physics steps of ``dt_s`` seconds."""
    return round(((frames - 1) / rate_hz + settle_s) / dt_s) + 1


def episode_duration_s(frames: int, rate_hz: float, settle_s: float, dt_s: float) -> float:
    """Length (s) of an episode, the time of its last sample: the time to fall of a motion that stands.

    Rounded to 1 ns like every sample time (``engine.sim``), so a standing motion's stability is exactly 1.
    """
    return sample_time_s(episode_steps(frames, rate_hz, settle_s, dt_s) - 1, dt_s)


def sample_time_s(k: int, dt_s: float) -> float:
    """Time (s) of physics sample ``k``, rounded to 1 ns so that JSON shows 0.472, not 0.47200000000000003."""
    return round(k * dt_s, 9)


class StabilitySimulator(Protocol):
    """What a job's evolution (engine.evolution, engine.cv) needs of a stability simulator:
    :class:`engine.sim.Simulator` on this machine, ``engine.cluster.episodes.ClusterSimulator`` on a Dask
    cluster. Times are in s, targets ``(batch, frames, dof)`` servo angles (rad)."""

    dt_s: float
    """The physics timestep (s)."""
    model: Any
    """The compiled robot (``mujoco.MjModel``), from which the robustness option derives perturbed ones."""
    should_stop: Callable[[], bool] | None
    """Checked between two simulation segments; true abandons the batch (``engine.sim.SimulationStopped``)."""

    def episode_duration_s(self, frames: int, rate_hz: float) -> float:
        """Length of an episode: the motion plus the settle time, in whole physics steps."""
        ...

    def time_to_fall_batch(self, targets_rad: np.ndarray, rate_hz: float) -> np.ndarray:
        """``(batch,)`` time to fall of each trajectory (the episode length for one that stands)."""
        ...

    def time_to_fall_many(self, batches: Sequence[tuple[np.ndarray, float]]) -> list[np.ndarray]:
        """:meth:`time_to_fall_batch` of several ``(targets, rate_hz)`` (a cluster runs them at once)."""
        ...
