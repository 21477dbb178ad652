"""The cluster side of stability episodes: chunks of a batch sent to Dask workers, and the worker's
simulators.

:class:`ClusterSimulator` stands in for :class:`engine.sim.Simulator` in :class:`engine.evolution.Evolution`;
:func:`simulate_chunk` is the task a Dask worker runs, with one simulator per robot and configuration per
worker thread, built on its first chunk and reused.
"""

from __future__ import annotations

import itertools
import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from engine.cluster import CHUNK_EPISODES
from engine.runner import JobInterruptedError

if TYPE_CHECKING:
    from distributed import Client

    from engine.sim import SimConfig, Simulator


STOP_POLL_S = 0.05
"""How often (s) a stop request is checked while a generation's chunks are on the cluster."""


class ClusterLostError(JobInterruptedError):
    """The scheduler went away while a generation's episodes were out: the job resumes later."""


# ---------------------------------------------------------------------------------------------- worker side
_local = threading.local()
_builds: dict[tuple[str, SimConfig], int] = {}
_builds_lock = threading.Lock()


def _simulator(robot: str, config: SimConfig) -> Simulator:
    """This worker thread's simulator of ``robot`` under ``config`` (one thread), built once."""
    cache: dict[tuple[str, SimConfig], Simulator] | None = getattr(_local, "simulators", None)
    if cache is None:
        cache = _local.simulators = {}
    key = (robot, config)
    sim = cache.get(key)
    if sim is None:
        from engine.sim import Simulator

        sim = cache[key] = Simulator(robot, config)
        with _builds_lock:
            _builds[key] = _builds.get(key, 0) + 1
    return sim


def simulate_chunk(robot: str, config: SimConfig, targets_rad: np.ndarray, rate_hz: float) -> np.ndarray:
    """Run on a Dask worker: ``(k,)`` times to fall (s) of ``(k, frames, dof)`` servo targets (rad)."""
    return _simulator(robot, replace(config, threads=1)).time_to_fall_batch(targets_rad, rate_hz)


def simulators_built() -> list[tuple[str, int]]:
    """``[(robot, times built), ...]`` per configuration in this process: a worker with one thread builds each
    once, however many chunks it runs."""
    with _builds_lock:
        return [(robot, n) for (robot, _), n in _builds.items()]


# ---------------------------------------------------------------------------------------------- client side
def chunk_bounds(n: int, chunk_episodes: int, slots: int) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` of the chunks of a batch of ``n`` episodes: at most ``chunk_episodes`` each,
    their number a multiple of ``slots`` (the cluster's worker threads) where ``n`` allows, sizes differing by
    at most one, so that every worker gets the same share of a generation."""
    if n <= 0:
        return []
    count = math.ceil(n / chunk_episodes)
    if slots > 1:
        count = math.ceil(count / slots) * slots
    count = min(count, n)
    edges = [n * i // count for i in range(count + 1)]
    return list(itertools.pairwise(edges))


class ClusterSimulator:
    """The part of :class:`engine.sim.Simulator` that :class:`engine.evolution.Evolution` uses, with the
    episodes run on a Dask cluster in chunks of ``chunk_episodes``.

    ``dt_s``, :meth:`episode_steps` and :meth:`episode_duration_s` come from a local one-thread simulator of
    the same configuration (built once; it simulates nothing but its lead-in)."""

    def __init__(self, client: Client, robot: str, config: SimConfig,
                 chunk_episodes: int = CHUNK_EPISODES) -> None:
        if chunk_episodes < 1:
            raise ValueError(f"chunk_episodes must be >= 1, got {chunk_episodes}")
        self.client, self.robot, self.chunk_episodes = client, robot, chunk_episodes
        from engine.sim import Simulator

        self.config = replace(config, threads=1)
        self._local = Simulator(robot, self.config)
        self.dt_s = self._local.dt_s
        self.model = self._local.model  # the compiled robot, for whoever derives other models from it
        self.address = str(getattr(client.scheduler, "address", "?"))
        self.chunks_sent = 0
        self.should_stop: Callable[[], bool] | None = None
        """Checked every :data:`STOP_POLL_S` while chunks are out (set by ``Evolution.interrupt_when``); true
        cancels them and raises ``engine.sim.SimulationStopped``, as the local simulator does between
        segments."""

    def episode_steps(self, frames: int, rate_hz: float) -> int:
        return self._local.episode_steps(frames, rate_hz)

    def episode_duration_s(self, frames: int, rate_hz: float) -> float:
        """Length (s) of an episode of ``frames`` frames, as the local simulator's."""
        return self._local.episode_duration_s(frames, rate_hz)

    def time_to_fall_batch(self, targets_rad: np.ndarray, rate_hz: float) -> np.ndarray:
        """``(batch,)`` time to fall (s) of ``(batch, frames, dof)`` trajectories, as Simulator's."""
        return self.time_to_fall_many([(targets_rad, rate_hz)])[0]

    def time_to_fall_many(self, batches: Sequence[tuple[np.ndarray, float]]) -> list[np.ndarray]:
        """:meth:`time_to_fall_batch` of several ``(targets (batch, frames, dof), rate_hz)`` at once: every
        chunk of every batch is out on the cluster at the same time."""
        from distributed import CancelledError

        try:
            slots = sum(self.client.nthreads().values())
        except (OSError, TimeoutError) as e:
            raise ClusterLostError(f"lost the Dask scheduler {self.address} ({type(e).__name__}: "
                                   f"{e})") from None
        plan: list[list[Any]] = []
        for targets, rate_hz in batches:
            t = np.ascontiguousarray(targets, dtype=float)
            if t.ndim != 3:
                raise ValueError(f"targets_rad must be (batch, frames, dof), got shape {t.shape}")
            futures = [self.client.submit(simulate_chunk, self.robot, self.config, t[a:b], float(rate_hz),
                                          pure=False)
                       for a, b in chunk_bounds(len(t), self.chunk_episodes, slots)]
            self.chunks_sent += len(futures)
            plan.append(futures)
        flat = [f for futures in plan for f in futures]
        while self.should_stop is not None and not all(f.done() for f in flat):
            if self.should_stop():  # a stop, pause or cancel: drop the generation in progress at once
                from engine.sim import SimulationStopped

                self.client.cancel(flat)
                raise SimulationStopped("stopped while the generation's chunks were on the cluster")
            time.sleep(STOP_POLL_S)
        try:
            parts = self.client.gather(flat)
        except (CancelledError, OSError, TimeoutError) as e:
            reason = str(e).splitlines()[0] if str(e) else ""
            raise ClusterLostError(f"lost the Dask scheduler {self.address} during a generation "
                                   f"({type(e).__name__}: {reason})") from None
        except Exception:
            if self.client.status not in ("running", "connecting"):
                raise ClusterLostError(f"lost the Dask scheduler {self.address} during a generation") \
                    from None
            raise
        out, k = [], 0
        for (targets, _), futures in zip(batches, plan, strict=True):
            got = parts[k:k + len(futures)]
            k += len(futures)
            out.append(np.concatenate(got) if got else np.empty(0))
            assert len(out[-1]) == len(targets)
        return out

    def close(self) -> None:
        self._local.close()
