"""Run one stored job to its end, committing every generation; resume from the last committed one.

This is the only code that writes results: the foreground ``imitate run`` and the daemon's workers both
call :func:`run_job`. Control requests (pause, cancel) and the caller's stop flag (SIGTERM) are honoured
between any two generations, and also inside a generation's stability simulation, between two of its
segments (``SimConfig.segment_s``, 0.25 s of simulated time): the generation in progress is then dropped
and the job keeps its last committed one, so a stop takes effect within one segment whatever a generation
costs. A crash (SIGKILL) loses at most the generation in progress, which is recomputed identically on resume.

How a job ends here:

- ``done``, ``paused``, ``cancelled``: as asked;
- ``interrupted``: the caller's stop flag, or a **storage error** (disk full, I/O error, the database locked
  or read-only: :func:`db.is_storage_error`); the job resumes from its last committed generation at the next
  claim, and the reason is in its log;
- ``failed``: anything else (a bad motion, a bug), with the reason and traceback in its log.

If recording the end fails too (the disk is still full), the error is logged on the worker's log (stderr)
and the job stays ``running`` without a heartbeat, so a daemon reclaims it as stale
(``engine.daemon.STALE_AFTER_S``) and it resumes.
"""

from __future__ import annotations

import logging
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

from db import Store, database_error, is_storage_error
from engine.evolution import Evolution, GenerationRecord, RunResult, State
from engine.jobspec import JobSpec

log = logging.getLogger("imitate.worker")

OnGeneration = Callable[[GenerationRecord, "Evolution"], None]

REQUEST_POLL_S = 0.1
"""Inside a generation, the job's control request is read from the database at most this often (s)."""


class JobInterruptedError(Exception):
    """Raised inside a generation by something outside the job (e.g. a lost Dask scheduler): the job is
    marked interrupted, not failed, and resumes from its last committed generation."""


@dataclass(frozen=True)
class JobOutcome:
    """How :func:`run_job` ended: the final status and, when done, the result."""

    job_id: int
    status: str  # done | failed | paused | cancelled | interrupted
    result: RunResult | None = None
    error: str | None = None


class StopCheck:
    """Whether a running job should stop now: the caller's flag (read at every call) or a pause/cancel
    request in the database (read at most every ``poll_s`` seconds of ``clock``, so that the simulator may
    call this before each of its segments)."""

    def __init__(self, store: Store, job_id: int, should_stop: Callable[[], bool],
                 poll_s: float = REQUEST_POLL_S,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.store, self.job_id, self.should_stop = store, job_id, should_stop
        self.poll_s, self.clock = poll_s, clock
        self._read_at = -float("inf")
        self._requested = False

    def __call__(self) -> bool:
        if self.should_stop():
            return True
        now = self.clock()
        if now - self._read_at >= self.poll_s:
            self._read_at = now
            self._requested = self.store.requested(self.job_id) is not None
        return self._requested


def _commit(store: Store, job_id: int, evo: Evolution, state: State, rec: GenerationRecord,
            worker: str) -> None:
    assert state.fitness is not None
    genome = state.best
    ck = evo.checkpoint(state)
    store.commit_generation(
        job_id,
        rec.to_json(),
        ck["population"],
        ck["fitness"],
        ck["rng_state"],
        genome,
        evo.problem.matrix(genome, generation=state.generation).to_json(),
        worker=worker,
    )


def _after(generation: int) -> str:
    return f"after generation {generation}" if generation >= 0 else "before generation 0"


def _obey(store: Store, job_id: int, generation: int, should_stop: Callable[[], bool],
          worker: str) -> str | None:
    """Apply a pending request or the stop flag at a generation boundary; the status it set, or None."""
    req = store.requested(job_id)
    if req == "cancel":
        store.set_status(job_id, "cancelled", f"cancelled {_after(generation)}", worker=worker)
        return "cancelled"
    if req == "pause":
        store.set_status(job_id, "paused", f"paused {_after(generation)}", worker=worker)
        return "paused"
    if should_stop():
        store.set_status(job_id, "interrupted",
                         f"interrupted {_after(generation)}; resumes at the next daemon start",
                         worker=worker)
        return "interrupted"
    return None


def run_job(
    store: Store,
    job_id: int,
    worker: str,
    should_stop: Callable[[], bool] = lambda: False,
    on_generation: OnGeneration | None = None,
    evolution: Evolution | None = None,
    request_poll_s: float = REQUEST_POLL_S,
) -> JobOutcome:
    """Run (or resume) a job that ``worker`` has claimed, until it ends or is asked to stop.

    ``request_poll_s``: inside a generation, how often (s) the job's pause/cancel request is read."""
    from engine.sim import SimulationStopped

    generation = -1
    try:
        spec = JobSpec.loads(store.job(job_id)["spec"])
        evo = evolution or Evolution(spec)
        evo.interrupt_when(StopCheck(store, job_id, should_stop, poll_s=request_poll_s))
        ck = store.latest_checkpoint(job_id)
        state: State | None = None
        if ck is not None:
            state = evo.restore({"population": ck.population, "fitness": ck.fitness,
                                 "generation": ck.generation,
                                 "rng_state": ck.rng_state})
            generation = ck.generation
            store.log(job_id, f"resuming after generation {ck.generation}")
        while state is None or not evo.done(state):
            if (ended := _obey(store, job_id, generation, should_stop, worker)) is not None:
                return JobOutcome(job_id, ended)
            try:
                state, rec = evo.initial() if state is None else evo.advance(state)
            # the generation in progress is dropped; the check above ends the job
            except SimulationStopped as e:
                store.log(job_id, f"generation {generation + 1} abandoned ({e})")
                continue
            _commit(store, job_id, evo, state, rec, worker)
            generation = state.generation
            if on_generation:
                on_generation(rec, evo)
        result = evo.finish(state)
        store.finish_job(job_id, result.to_json())
        return JobOutcome(job_id, "done", result=result)
    except JobInterruptedError as e:
        store.set_status(job_id, "interrupted",
                         f"interrupted: {e}; resumes from its last committed generation")
        return JobOutcome(job_id, "interrupted", error=str(e))
    except Exception as e:  # a job's failure is recorded with its reason and touches no other job
        return _record_end(store, job_id, worker, generation, e)


def _record_end(store: Store, job_id: int, worker: str, generation: int, e: Exception) -> JobOutcome:
    """Interrupt (storage error) or fail the job for ``e``; if the store refuses that too, log it."""
    storage = is_storage_error(e)
    msg = str(database_error(store.path, e)) if storage else f"{type(e).__name__}: {e}"
    status = "interrupted" if storage else "failed"
    try:
        if storage:
            store.set_status(job_id, "interrupted",
                             f"interrupted {_after(generation)} by a storage error ({msg}); "
                                                    "it resumes from there when a worker claims it again",
                             level="warning", worker=worker)
        else:
            store.log(job_id, traceback.format_exc(limit=6), level="error")
            store.fail_job(job_id, msg, worker=worker)
    except Exception as e2:
        log.error("job %d %s (%s), and the database refused to record it (%s: %s); it stays 'running' until "
                  "its heartbeat is stale, then a daemon resumes it from generation %d", job_id, status, msg,
                  type(e2).__name__, e2, generation)
    return JobOutcome(job_id, status, error=msg)
