"""The one job loop: every job kind runs through :func:`run`, which owns control, interruption and status.

The foreground ``imitate run`` / ``imitate cv`` and the daemon's workers all end up here; a kind only says
what its runs are and what to do with their results. This is the only code that commits generations.

**A job kind** (see :class:`JobKind`; :class:`engine.worker.SingleRunJob` and :class:`engine.cv.CvJob` are
the two there are) is a sequence of ``runs`` optimisation runs of ``run_generations`` generations each
(``T``), committed in one sequence: run ``r``'s local generation ``g`` is the job's generation ``r · T + g``.
It supplies:

- ``stepper(r)``: run ``r``'s :class:`Stepper` (an :class:`engine.evolution.Evolution` is one), built when
  the loop reaches it, including for runs finished before a resume (their result is recomputed);
- ``run_label(r)``: the name of run ``r`` in records and messages (e.g. ``fold 2/5``), or None for a
  single-run job (the generation record keeps its own ``training``);
- ``end_run(r, stepper, genome, state)``: run ``r`` reached its last generation: ``genome`` is its best,
  ``state`` its optimizer state, or None when the run had ended before this resume (only its best genome
  is kept, from the ``best`` table). It may simulate (held-out scoring): the stop check applies there too;
- ``result()``: after the last run, ``(object returned in JobOutcome.result, JSON stored as the result)``.

Everything a kind computes must follow from the job spec and the committed states, so that a resume is bit
for bit the run never stopped. A kind is built by the ``make_kind(spec_json)`` given to :func:`run`,
inside the loop's error handling: a job that cannot even be set up fails alone with its reason.

**What the runner guarantees, the same for every kind:**

- control (pause, cancel) and the caller's stop flag (SIGTERM, Ctrl-C) are obeyed before every generation
  and before a run's end, and inside them between two simulation segments (``SimConfig.segment_s``): the
  stepper raises ``engine.sim.SimulationStopped``, the work in progress is dropped and the job keeps its
  last committed generation. A crash (SIGKILL) loses at most the generation in progress.
- How a job ends: ``done``, ``paused``, ``cancelled`` as asked; ``interrupted`` by the stop flag, by a
  :class:`JobInterruptedError` (e.g. a lost Dask scheduler, ``engine.cluster.episodes.ClusterLostError``)
  or by a **storage error** (disk full, I/O error, the database locked or read-only:
  :func:`db.is_storage_error`): it resumes from its last committed generation at the next claim, the reason
  in its log; ``failed``: anything else (a bad motion, a bug), with the reason and traceback in its log.
- If recording the end fails too (the disk is still full), the error is logged on the worker's log
  (stderr) and the job stays ``running`` without a heartbeat, so a daemon reclaims it as stale
  (``engine.daemon.STALE_AFTER_S``) and it resumes.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from db import Store, database_error, is_storage_error
from db.records import GenerationRecord

log = logging.getLogger("imitate.worker")

REQUEST_POLL_S = 0.1
"""Inside a generation, the job's control request is read from the database at most this often (s)."""

OnGeneration = Callable[[GenerationRecord, Any], None]
"""``(record with the job's generation, the run's stepper)`` after every committed generation."""


class JobInterruptedError(Exception):
    """Raised inside a generation by something outside the job (e.g. a lost Dask scheduler): the job is
    marked interrupted, not failed, and resumes from its last committed generation."""


@dataclass(frozen=True)
class JobOutcome:
    """How :func:`run` ended: the final status and, when done, the kind's result object."""

    job_id: int
    status: str  # done | failed | paused | cancelled | interrupted
    result: Any = None
    error: str | None = None


class Stepper(Protocol):
    """One optimisation run driven generation by generation (:class:`engine.evolution.Evolution`)."""

    def initial(self) -> tuple[Any, GenerationRecord]:
        """Generation 0: ``(state, record)``."""
        ...

    def advance(self, state: Any) -> tuple[Any, GenerationRecord]:
        """The next generation from ``state``."""
        ...

    def done(self, state: Any) -> bool:
        """Whether ``state`` is the run's last generation."""
        ...

    def checkpoint(self, state: Any) -> dict[str, Any]:
        """``population``, ``fitness``, ``generation`` and a JSON-able ``rng_state``."""
        ...

    def restore(self, saved: dict[str, Any]) -> Any:
        """The state :meth:`checkpoint` saved, exactly."""
        ...

    def committed(self, state: Any, generation: int) -> tuple[np.ndarray, dict[str, Any]]:
        """``(best genome (G,), its matrix as JSON)`` stored with the job's generation ``generation``."""
        ...

    def interrupt_when(self, check: Callable[[], bool] | None) -> None:
        """Raise ``engine.sim.SimulationStopped`` between two simulation segments once ``check()``."""
        ...


class JobKind(Protocol):
    """What a job kind supplies to :func:`run` (the module docstring says when each is called)."""

    @property
    def runs(self) -> int: ...

    @property
    def run_generations(self) -> int: ...

    def stepper(self, run: int) -> Stepper: ...

    def run_label(self, run: int) -> str | None: ...

    def end_run(self, run: int, stepper: Any, genome: np.ndarray, state: Any | None) -> None: ...

    def result(self) -> tuple[Any, dict[str, Any]]: ...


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


StopFlag = Callable[[], bool] | threading.Event
"""The caller's stop flag: a ``threading.Event`` (set: stop) or a function returning True to stop."""


def _stop_function(flag: StopFlag) -> Callable[[], bool]:
    return flag.is_set if isinstance(flag, threading.Event) else flag


def _after(generation: int, label: str | None) -> str:
    where = f"after generation {generation}" if generation >= 0 else "before generation 0"
    return f"{where} ({label})" if label else where


def _obey(store: Store, job_id: int, generation: int, label: str | None, should_stop: Callable[[], bool],
          worker: str) -> str | None:
    """Apply a pending request or the stop flag; the status it set, or None to go on."""
    req = store.requested(job_id)
    if req == "cancel":
        store.set_status(job_id, "cancelled", f"cancelled {_after(generation, label)}", worker=worker)
        return "cancelled"
    if req == "pause":
        store.set_status(job_id, "paused", f"paused {_after(generation, label)}", worker=worker)
        return "paused"
    if should_stop():
        store.set_status(job_id, "interrupted",
                         f"interrupted {_after(generation, label)}; resumes at the next daemon start",
                         worker=worker)
        return "interrupted"
    return None


@dataclass
class _Loop:
    """One :func:`run` call's job, kind and position (the last committed generation)."""

    store: Store
    job_id: int
    worker: str
    kind: JobKind
    should_stop: Callable[[], bool]
    on_generation: OnGeneration | None
    request_poll_s: float = REQUEST_POLL_S
    generation: int = -1

    def obey(self, label: str | None) -> str | None:
        return _obey(self.store, self.job_id, self.generation, label, self.should_stop, self.worker)

    def run_steps(self, r: int, stepper: Stepper, state: Any) -> tuple[Any, str | None]:
        """Run ``r`` from ``state`` (None: from its start) to its last generation, committing each:
        ``(final state, None)``, or ``(None, status)`` when the job was stopped."""
        from engine.sim import SimulationStopped

        T, label = self.kind.run_generations, self.kind.run_label(r)
        while state is None or not stepper.done(state):
            if (ended := self.obey(label)) is not None:
                return None, ended
            try:
                state, rec = stepper.initial() if state is None else stepper.advance(state)
            except SimulationStopped as e:  # the generation in progress is dropped; obey() ends the job
                self.store.log(self.job_id, f"generation {self.generation + 1} abandoned ({e})")
                continue
            rec = dataclasses.replace(rec, generation=r * T + rec.generation,
                                      training=rec.training if label is None else label)
            genome, matrix = stepper.committed(state, rec.generation)
            ck = stepper.checkpoint(state)
            self.store.commit_generation(self.job_id, rec.to_json(), ck["population"], ck["fitness"],
                                         ck["rng_state"], genome, matrix, worker=self.worker)
            self.generation = rec.generation
            if self.on_generation:
                self.on_generation(rec, stepper)
        return state, None

    def end_run(self, r: int, stepper: Stepper, genome: np.ndarray, state: Any | None) -> str | None:
        """The kind's end of run ``r``, obeying a stop inside it; the status if the job was stopped."""
        from engine.sim import SimulationStopped

        label = self.kind.run_label(r)
        while (ended := self.obey(label)) is None:
            try:
                self.kind.end_run(r, stepper, genome, state)
                return None
            except SimulationStopped as e:
                self.store.log(self.job_id, f"the end of {label or 'the run'} abandoned ({e})")
        return ended

    def best_of(self, generation: int) -> np.ndarray:
        from db.store import decode_array

        row = self.store.best(self.job_id, generation)
        if row is None:
            raise ValueError(f"job {self.job_id} has no best genome of its generation {generation}")
        return decode_array(row["genome"], row["genome_dtype"], row["genome_shape"])

    def __call__(self) -> JobOutcome:
        T = self.kind.run_generations
        ck = self.store.latest_checkpoint(self.job_id)
        start_run, saved = 0, None
        if ck is not None:
            self.generation = ck.generation
            start_run, local = divmod(ck.generation, T)
            saved = {"population": ck.population, "fitness": ck.fitness, "generation": local,
                     "rng_state": ck.rng_state}
            label = self.kind.run_label(start_run)
            self.store.log(self.job_id, f"resuming after generation {ck.generation}"
                                        + (f" ({label}, its generation {local})" if label else ""))
        for r in range(self.kind.runs):
            stepper = self.kind.stepper(r)
            stepper.interrupt_when(StopCheck(self.store, self.job_id, self.should_stop,
                                             poll_s=self.request_poll_s))
            state: Any = None
            if r < start_run:  # ended before this resume: its best genome of its last generation
                genome = self.best_of(r * T + T - 1)
            else:
                start = stepper.restore(saved) if saved is not None and r == start_run else None
                state, ended = self.run_steps(r, stepper, start)
                if ended is not None:
                    return JobOutcome(self.job_id, ended)
                genome = stepper.committed(state, r * T + T - 1)[0]
            if (ended := self.end_run(r, stepper, genome, state)) is not None:
                return JobOutcome(self.job_id, ended)
        obj, stored = self.kind.result()
        self.store.finish_job(self.job_id, stored)
        return JobOutcome(self.job_id, "done", result=obj)


def run(store: Store, job_id: int, worker: str, make_kind: Callable[[str], JobKind],
        should_stop: StopFlag = lambda: False, on_generation: OnGeneration | None = None,
        request_poll_s: float = REQUEST_POLL_S) -> JobOutcome:
    """Run (or resume) a job that ``worker`` has claimed, until it ends or is asked to stop.

    ``make_kind(spec_json)``: the job's kind from its stored spec; ``should_stop``: the caller's flag;
    ``on_generation``: called after every committed generation; ``request_poll_s``: inside a generation,
    how often (s) the job's pause/cancel request is read."""
    stop = _stop_function(should_stop)
    loop: _Loop | None = None
    try:
        kind = make_kind(store.job(job_id)["spec"])
        loop = _Loop(store, job_id, worker, kind, stop, on_generation, request_poll_s)
        return loop()
    except Exception as e:  # a job's end is recorded with its reason and touches no other job
        return _record_end(store, job_id, worker, -1 if loop is None else loop.generation, e)


def _record_end(store: Store, job_id: int, worker: str, generation: int, e: Exception) -> JobOutcome:
    """Interrupt (:class:`JobInterruptedError`, a storage error) or fail the job for ``e``; if the store
    refuses that too, log it."""
    storage = is_storage_error(e)
    lost = isinstance(e, JobInterruptedError)
    msg = str(e) if lost else str(database_error(store.path, e)) if storage else f"{type(e).__name__}: {e}"
    status = "interrupted" if storage or lost else "failed"
    try:
        if lost:
            store.set_status(job_id, "interrupted",
                             f"interrupted: {e}; resumes from its last committed generation", worker=worker)
        elif storage:
            store.set_status(job_id, "interrupted",
                             f"interrupted {_after(generation, None)} by a storage error ({msg}); "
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
