"""CMA-ES as a method option and the seeded initial population: reproducible, resumable bit for bit."""

from __future__ import annotations

import base64
import json
import pickle

import numpy as np
import pytest

from engine import cmaes, ga
from engine.evolution import SEED_SPREAD, Evolution
from engine.jobspec import JobSpec, JobSpecError
from tests.conftest import advance_until, arm_job


def _spec(**kw) -> JobSpec:
    return arm_job(**{**dict(generations=12, optimizer="cma", ga=ga.GAConfig(population=16)), **kw})


_run = advance_until


def test_cma_same_seed_same_matrix_other_seed_other_matrix_whatever_numpys_global_rng(synth_source):
    np.random.seed(1)
    a = _run(Evolution(_spec(), source=synth_source))
    np.random.seed(2)
    b = _run(Evolution(_spec(), source=synth_source))
    c = _run(Evolution(_spec(seed=8), source=synth_source))
    assert isinstance(a, cmaes.CMAState) and a.fitness is not None and b.fitness is not None
    assert np.array_equal(a.population, b.population) and np.array_equal(a.fitness, b.fitness)
    assert not np.array_equal(a.best, c.best)


def test_cma_resumes_from_a_stored_checkpoint_bit_for_bit(synth_source):
    evo = Evolution(_spec(), source=synth_source)
    straight = _run(evo)
    half = _run(Evolution(_spec(), source=synth_source), stop_at=5)
    ck = evo.checkpoint(half)
    assert set(ck) == {"population", "fitness", "generation", "rng_state"}
    saved = dict(ck, rng_state=json.loads(json.dumps(ck["rng_state"])))  # as the store keeps it
    resumed = _run(Evolution(_spec(), source=synth_source), state=evo.restore(saved))
    assert resumed.generation == straight.generation == 11
    assert np.array_equal(resumed.population, straight.population)
    assert np.array_equal(resumed.fitness, straight.fitness)


def test_a_cma_state_advanced_twice_gives_the_same_generation(synth_source):
    evo = Evolution(_spec(), source=synth_source)
    st = _run(evo, stop_at=3)
    a, _ = evo.advance(st)
    b, _ = evo.advance(st)
    assert a.fitness is not None and b.fitness is not None
    assert np.array_equal(a.population, b.population) and np.array_equal(a.fitness, b.fitness)
    # the strategies differ only in cma's wall-clock timer; they continue alike
    a2, b2 = evo.advance(a)[0], evo.advance(b)[0]
    assert np.array_equal(a2.population, b2.population)


def test_cma_improves_the_similarity(synth_source):
    evo = Evolution(_spec(generations=60), source=synth_source)
    st0, _ = evo.initial()
    st = _run(evo, state=st0)
    assert evo.problem.sse(st.best, evo.train)[0] < evo.problem.sse(st0.best, evo.train)[0] / 5
    assert np.all(st.population >= evo.spec.ga.gene_low) and np.all(st.population <= evo.spec.ga.gene_high)


def test_a_cma_checkpoint_with_foreign_code_is_refused():
    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    blob = base64.b64encode(pickle.dumps(Evil())).decode()
    state = cmaes.state_from_arrays({"population": np.zeros((2, 2)), "fitness": np.zeros(2), "generation": 0,
                                     "rng_state": {"cma": blob}})
    with pytest.raises(ValueError, match=r"cannot be read.*may not contain builtins\.print"):
        cmaes.breed(state)
    with pytest.raises(ValueError, match="not a CMA-ES state"):
        cmaes.state_from_arrays({"population": np.zeros((2, 2)), "fitness": None, "generation": 0,
                                 "rng_state": {"state": {}}})


def test_seeded_population_starts_at_least_squares_and_the_naive_copy(synth_source):
    evo = Evolution(_spec(optimizer="ga", init="seeded"), source=synth_source)
    st, rec = evo.initial()
    seeds = evo.seeds()
    assert np.array_equal(st.population[:2], np.clip(seeds, evo.spec.ga.gene_low, evo.spec.ga.gene_high))
    spread = st.population[2:] - seeds[np.arange(2, 16) % 2]
    assert 0.5 * SEED_SPREAD < spread.std() < 1.5 * SEED_SPREAD
    lsq = evo.problem.concordance(evo.problem.least_squares(evo.train), evo.train)
    assert rec.train_concordance == pytest.approx(lsq, abs=1e-9) or rec.train_concordance > lsq
    again, _ = Evolution(_spec(optimizer="ga", init="seeded"), source=synth_source).initial()
    assert np.array_equal(again.population, st.population)


def test_cma_seeded_starts_from_least_squares(synth_source):
    evo = Evolution(_spec(init="seeded"), source=synth_source)
    st, _ = evo.initial()
    centre = evo.seeds()[0]
    assert np.abs(st.population - centre).mean() < 2 * SEED_SPREAD


def test_separated_cma_switches_to_stability_without_telling_twice(synth_source):
    spec = _spec(method="separated", generations=3, stability_generations=2, ga=ga.GAConfig(population=6))
    evo = Evolution(spec, source=synth_source, sim_threads=1)
    st = _run(evo)
    assert st.generation == 4 and evo.phase(4)[0] == "stability"
    assert st.fitness is not None and np.all((st.fitness >= 0) & (st.fitness <= 1 + 1e-6))


def test_unknown_optimizer_or_init_is_refused():
    with pytest.raises(JobSpecError, match="optimizer must be one of ga, cma"):
        _spec(optimizer="pso")
    with pytest.raises(JobSpecError, match="init must be one of uniform, seeded"):
        _spec(init="random")


def test_a_cma_job_interrupted_in_the_store_resumes_bit_for_bit(tmp_path, synth_source):
    from db import Store
    from engine.worker import run_job

    spec = _spec(generations=10, method="separated", stability_generations=2, ga=ga.GAConfig(population=6))
    s = Store(tmp_path / "cma.db")
    a = s.create_job(spec.to_json())
    s.claim_job("w")
    n = {"gens": 0}

    def stop_after_some() -> bool:
        n["gens"] += 1
        return n["gens"] > 5

    out = run_job(s, a, "w", should_stop=stop_after_some, evolution=Evolution(spec, source=synth_source,
                                                                            sim_threads=1))
    assert out.status == "interrupted" and s.job(a)["generation"] < spec.total_generations - 1
    s.claim_job("w2")
    out2 = run_job(s, a, "w2", evolution=Evolution(spec, source=synth_source, sim_threads=1))
    b = s.create_job(spec.to_json())
    s.claim_job("w3")
    out3 = run_job(s, b, "w3", evolution=Evolution(spec, source=synth_source, sim_threads=1))
    assert out2.status == out3.status == "done", (out2.error, out3.error)
    assert out2.result is not None and out3.result is not None
    assert np.array_equal(out2.result.matrix.weights, out3.result.matrix.weights)
    assert [r["best_fitness"] for r in s.generations(a)] == [r["best_fitness"] for r in s.generations(b)]
