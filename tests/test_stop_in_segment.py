"""Stop, pause and cancel take effect within one simulation segment, whatever a generation costs: the
generation in progress is dropped, the job keeps its last committed one, and a resume gives the same result
bit for bit as a run never stopped. Real simulations (engine.sim), a real database, in this process."""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import Any

import pytest

from db import Store
from engine.evolution import Evolution
from engine.ga import GAConfig
from engine.jobspec import JobSpec, SimSettings
from engine.worker import run_job
from tests.conftest import ARM_S, ARM_T

# every generation simulates (mixed); one generation = 12 episodes of 5.5 s = 22 segments of 0.25 s each
SPEC = JobSpec(experiment="custom", method="mixed", train=("a",), test=("b",), teacher_joints=ARM_T,
               student_joints=ARM_S, generations=5, seed=3, ga=GAConfig(population=12),
               sim=SimSettings(timestep_s=0.005, settle_s=0.5))


def _evo(synth_source: Any) -> Evolution:
    return Evolution(SPEC, source=synth_source, sim_threads=1)


def _segment_steps(evo: Evolution) -> int:
    return int(evo.simulator._segment_steps)


def _weights(store: Store, job: int) -> Any:
    import json

    return json.loads(store.job(job)["result"])["matrix"]["weights"], [r["best_fitness"] for r in
                                                                        store.generations(job)]


def test_a_stop_inside_a_generation_drops_it_at_the_next_segment_and_resumes_bit_for_bit(tmp_path: Path,
                                                                                         synth_source: Any):
    store = Store(tmp_path / "s.db")
    ref_job = store.create_job(SPEC.to_json())
    store.claim_job("ref")
    assert run_job(store, ref_job, "ref", evolution=_evo(synth_source)).status == "done"

    job = store.create_job(SPEC.to_json())
    store.claim_job("w")
    evo = _evo(synth_source)
    seen: dict[str, int] = {}

    def stop_in_generation_2() -> bool:  # called at every generation boundary and before every segment
        committed = store.job(job)["generation"]
        steps = evo.simulator.steps_simulated if evo._sim is not None else 0
        if committed == 1 and "start" not in seen:
            seen["start"] = steps
        if committed == 1 and steps >= seen["start"] + 3 * 12 * _segment_steps(evo) and "stop" not in seen:
            seen["stop"] = steps
        return "stop" in seen

    out = run_job(store, job, "w", should_stop=stop_in_generation_2, evolution=evo)
    assert out.status == "interrupted"
    assert store.job(job)["generation"] == 1  # generation 2 was dropped mid-simulation
    assert evo.simulator.steps_simulated == seen["stop"]  # not one step after the check said stop
    messages = [e["message"] for e in store.events(job)]
    assert any(m.startswith("generation 2 abandoned (stopped at") for m in messages), messages
    assert "interrupted after generation 1; resumes at the next daemon start" in messages

    store.claim_job("w2")
    assert run_job(store, job, "w2", evolution=_evo(synth_source)).status == "done"
    assert _weights(store, job) == _weights(store, ref_job)


@pytest.mark.parametrize("action, status", [("pause", "paused"), ("cancel", "cancelled")])
def test_pause_and_cancel_requested_mid_generation_take_effect_within_one_segment(tmp_path: Path,
                                                                                  synth_source: Any,
                                                                                 action: str, status: str):
    path = tmp_path / f"{action}.db"
    store = Store(path)
    job = store.create_job(SPEC.with_(generations=50).to_json())
    store.claim_job("w")
    evo = _evo(synth_source)
    result: dict[str, Any] = {}
    worker = threading.Thread(target=lambda: result.update(
        out=run_job(Store(path), job, "w", evolution=evo, request_poll_s=0.0)))
    worker.start()
    control = Store(path)
    try:
        while control.job(job)["generation"] < 1:  # wait for a generation to start simulating
            assert worker.is_alive()
            time.sleep(0.001)
        steps_at_commit = evo.simulator.steps_simulated
        while evo.simulator.steps_simulated < steps_at_commit + 2 * _segment_steps(evo):
            time.sleep(0.001)
        g_request = control.job(job)["generation"]
        control.request(job, action)
        steps_at_request = evo.simulator.steps_simulated
    finally:
        worker.join(timeout=300)
    assert result["out"].status == status
    assert control.job(job)["status"] == status and control.job(job)["requested"] is None
    assert control.job(job)["generation"] in (g_request, g_request + 1)
    # the check before every segment reads the request: at most the segment in progress ends after it
    assert evo.simulator.steps_simulated - steps_at_request <= 12 * _segment_steps(evo)
