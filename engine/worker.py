"""Run one stored job to its end, committing every generation; resume from the last committed one.

This is the only code that writes results: the foreground ``imitate run`` and the daemon's workers both
call :func:`run_job`. Between any two generations it honours control requests (pause, cancel) and the
caller's stop flag (SIGTERM), so a job stops only at a generation boundary; a crash (SIGKILL) loses at most
the generation in progress, which is recomputed identically on resume.
"""

from __future__ import annotations

import traceback
from collections.abc import Callable
from dataclasses import dataclass

from db import Store
from engine import ga
from engine.evolution import Evolution, GenerationRecord, RunResult
from engine.jobspec import JobSpec

OnGeneration = Callable[[GenerationRecord, "Evolution"], None]


@dataclass(frozen=True)
class JobOutcome:
    """How :func:`run_job` ended: the final status and, when done, the result."""

    job_id: int
    status: str  # done | failed | paused | cancelled | interrupted
    result: RunResult | None = None
    error: str | None = None


def _commit(store: Store, job_id: int, evo: Evolution, state: ga.GAState, rec: GenerationRecord, worker: str) -> None:
    assert state.fitness is not None
    genome = state.best
    store.commit_generation(
        job_id,
        rec.to_json(),
        state.population,
        state.fitness,
        state.rng_state,
        genome,
        evo.problem.matrix(genome, generation=state.generation).to_json(),
        worker=worker,
    )


def run_job(
    store: Store,
    job_id: int,
    worker: str,
    should_stop: Callable[[], bool] = lambda: False,
    on_generation: OnGeneration | None = None,
    evolution: Evolution | None = None,
) -> JobOutcome:
    """Run (or resume) a job that ``worker`` has claimed, until it ends or is asked to stop."""
    try:
        spec = JobSpec.loads(store.job(job_id)["spec"])
        evo = evolution or Evolution(spec)
        ck = store.latest_checkpoint(job_id)
        if ck is None:
            state, rec = evo.initial()
            _commit(store, job_id, evo, state, rec, worker)
            if on_generation:
                on_generation(rec, evo)
        else:
            state = ga.GAState(ck.population, ck.fitness, ck.generation, ga.restore_rng_state(ck.rng_state))
            store.log(job_id, f"resuming after generation {ck.generation}")
        while not evo.done(state):
            req = store.requested(job_id)
            if req == "cancel":
                store.set_status(job_id, "cancelled", f"cancelled after generation {state.generation}")
                return JobOutcome(job_id, "cancelled")
            if req == "pause":
                store.set_status(job_id, "paused", f"paused after generation {state.generation}")
                return JobOutcome(job_id, "paused")
            if should_stop():
                store.set_status(job_id, "interrupted", f"interrupted after generation {state.generation}; "
                                                        "resumes at the next daemon start")
                return JobOutcome(job_id, "interrupted")
            state, rec = evo.advance(state)
            _commit(store, job_id, evo, state, rec, worker)
            if on_generation:
                on_generation(rec, evo)
        result = evo.finish(state)
        store.finish_job(job_id, result.to_json())
        return JobOutcome(job_id, "done", result=result)
    except Exception as e:  # a job's failure is recorded with its reason and touches no other job
        msg = f"{type(e).__name__}: {e}"
        tb = traceback.format_exc(limit=6)
        try:
            store.log(job_id, tb, level="error")
            store.fail_job(job_id, msg)
        except Exception:
            pass
        return JobOutcome(job_id, "failed", error=msg)
