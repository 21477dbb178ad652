"""The single-run job kind (a GA or CMA-ES job: one :class:`engine.evolution.Evolution`) and
:func:`run_job`, which runs it through the one job loop (:mod:`engine.runner`).

The foreground ``imitate run`` and the daemon's workers call :func:`run_job`; how control requests, the stop
flag, a lost cluster and storage errors end a job is :mod:`engine.runner`'s contract, the same for every
kind. The names the callers import from here (``JobInterruptedError``, ``JobOutcome``, ``StopCheck``,
``REQUEST_POLL_S``) are :mod:`engine.runner`'s.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from db import Store
from engine.evolution import Evolution, GenerationRecord, RunResult, State
from engine.jobspec import JobSpec
from engine.runner import (
    REQUEST_POLL_S,
    JobInterruptedError,
    JobOutcome,
    StopCheck,
    StopFlag,
    run,
)

__all__ = ["REQUEST_POLL_S", "JobInterruptedError", "JobOutcome", "SingleRunJob", "StopCheck", "run_job"]

OnGeneration = Callable[[GenerationRecord, "Evolution"], None]


class SingleRunJob:
    """A job of one run: the :class:`Evolution` of its spec; its result the run's :class:`RunResult`."""

    runs = 1

    def __init__(self, evolution: Evolution) -> None:
        self.evo = evolution
        self._result: RunResult | None = None

    @classmethod
    def from_spec(cls, spec_json: str, **evolution_kw: Any) -> SingleRunJob:
        """The job of a stored spec; ``evolution_kw``: :class:`Evolution`'s (source, simulator, threads)."""
        return cls(Evolution(JobSpec.loads(spec_json), **evolution_kw))

    @property
    def run_generations(self) -> int:
        return self.evo.spec.total_generations

    def stepper(self, run: int) -> Evolution:
        return self.evo

    def run_label(self, run: int) -> str | None:
        return None

    def end_run(self, run: int, stepper: Any, genome: np.ndarray, state: State | None) -> None:
        assert state is not None  # one run: it never ends before a resume
        self._result = self.evo.finish(state)

    def result(self) -> tuple[RunResult, dict[str, Any]]:
        assert self._result is not None
        return self._result, self._result.to_json()


def run_job(
    store: Store,
    job_id: int,
    worker: str,
    should_stop: StopFlag = lambda: False,
    on_generation: OnGeneration | None = None,
    evolution: Evolution | None = None,
    request_poll_s: float = REQUEST_POLL_S,
) -> JobOutcome:
    """Run (or resume) a single-run job that ``worker`` has claimed, until it ends or is asked to stop
    (:func:`engine.runner.run`); ``evolution``: the job's, when the caller built it (else from its spec).

    ``request_poll_s``: inside a generation, how often (s) the job's pause/cancel request is read."""

    def make(spec_json: str) -> SingleRunJob:
        return SingleRunJob(evolution) if evolution is not None else SingleRunJob.from_spec(spec_json)

    return run(store, job_id, worker, make, should_stop=should_stop, on_generation=on_generation,
               request_poll_s=request_poll_s)
