"""The GA's operators, its checkpoint/resume, and equality with a bare numpy GA."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench.bench_ga import bare_numpy_ga
from engine import ga
from engine.evolution import Evolution
from engine.jobspec import JobSpec
from tests.conftest import advance_until, arm_job


def _spec(**kw) -> JobSpec:
    return arm_job(**{**dict(generations=40), **kw})


_run = advance_until


def test_tournament_with_whole_population_picks_the_best():
    rng = np.random.default_rng(0)
    fit = np.array([0.1, 5.0, 0.3, 2.0])
    winners = ga.tournament_select(rng, fit, 50, k=40)  # 40 draws of 4: the best is drawn almost surely
    assert (winners == 1).mean() > 0.99


def test_blx_children_stay_in_the_widened_interval():
    rng = np.random.default_rng(1)
    a, b = rng.normal(size=(1000, 5)), rng.normal(size=(1000, 5))
    c = ga.blx_crossover(rng, a, b, alpha=0.3)
    d = np.abs(a - b)
    assert np.all(c >= np.minimum(a, b) - 0.3 * d - 1e-12)
    assert np.all(c <= np.maximum(a, b) + 0.3 * d + 1e-12)


def test_sbx_children_are_centred_on_the_parents():
    rng = np.random.default_rng(2)
    a, b = np.zeros((20000, 1)), np.ones((20000, 1))
    c = ga.sbx_crossover(rng, a, b, eta=15.0)
    assert abs(c.mean() - 0.5) < 0.01


def test_mutation_rate_zero_changes_nothing_and_one_changes_every_gene():
    rng = np.random.default_rng(3)
    x = rng.normal(size=(10, 6))
    assert np.array_equal(ga.gaussian_mutation(rng, x, 0.0, 1.0), x)
    assert np.all(ga.gaussian_mutation(rng, x, 1.0, 1.0) != x)


def test_elites_survive_unchanged():
    cfg = ga.GAConfig(population=10, elitism=3)
    st = ga.init_state(cfg, 4, seed=1)
    fit = np.arange(10.0)
    st = ga.tell(st, st.population, fit)
    off, _ = ga.breed(st, cfg)
    assert np.array_equal(off[:3], st.population[[9, 8, 7]])


@pytest.mark.parametrize("kw, word", [({"population": 1}, "population"), ({"elitism": 100}, "elitism"),
                                      ({"crossover": "uniform"}, "crossover"),
                                      ({"mutation_rate": 2}, "mutation_rate")])
def test_bad_config_names_the_parameter(kw, word):
    with pytest.raises(ValueError, match=word):
        ga.GAConfig(**kw)


def test_resume_from_a_checkpoint_is_bit_for_bit(synth_source):
    evo = Evolution(_spec(generations=10), source=synth_source)
    straight = _run(evo)
    evo2 = Evolution(_spec(generations=10), source=synth_source)
    half = _run(evo2, stop_at=3)  # generations 0..3 done, i.e. "run 4"
    # round-trip the checkpoint through JSON as the store does
    saved = json.loads(json.dumps(half.rng_state))
    resumed_state = ga.GAState(half.population.copy(), half.fitness.copy(), half.generation,
                               ga.restore_rng_state(saved))
    resumed = _run(Evolution(_spec(generations=10), source=synth_source), state=resumed_state)
    assert resumed.generation == straight.generation == 9
    assert np.array_equal(resumed.population, straight.population)
    assert np.array_equal(resumed.fitness, straight.fitness)


def test_same_seed_same_matrix_other_seed_other_matrix(synth_source):
    a = _run(Evolution(_spec(), source=synth_source)).best
    b = _run(Evolution(_spec(), source=synth_source)).best
    c = _run(Evolution(_spec(seed=8), source=synth_source)).best
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_evolution_is_the_bare_numpy_ga(synth_source):
    """imitate's GA does exactly the bare GA's arithmetic: the same final best genome, bit for bit."""
    spec = _spec(generations=60)
    evo = Evolution(spec, source=synth_source)
    ours = _run(evo).best
    p, example = evo.problem, evo.train[0]
    assert example.ideal is not None
    bare = bare_numpy_ga(example.teacher_delta, example.ideal, p.home_s, p.lo_s, p.hi_s, spec.ga,
                         spec.total_generations,
                         spec.seed)
    assert np.array_equal(ours, bare)
    # the benchmark's second bare run (imitate's per-frame layout of the limits) is the same arithmetic too
    again = bare_numpy_ga(example.teacher_delta, example.ideal, p.home_s, p.lo_s, p.hi_s, spec.ga,
                          spec.total_generations, spec.seed, per_frame=True)
    assert np.array_equal(again, bare)


def test_ga_improves_and_never_beats_least_squares_without_clipping(synth_source):
    spec = _spec(generations=300)
    evo = Evolution(spec, source=synth_source)
    st0, _rec0 = evo.initial()
    st = _run(evo, state=st0)
    p = evo.problem
    final_sse = p.sse(st.best, evo.train)[0]
    assert final_sse < p.sse(st0.best, evo.train)[0] / 5
    lsq = p.least_squares(evo.train)
    # the unclipped optimum: compare on the unclipped objective
    X = evo.train[0].teacher_delta
    Y = evo.train[0].ideal - p.home_s
    unclipped = lambda g: float(((X @ g.reshape(4, 4).T - Y) ** 2).sum())  # noqa: E731
    assert unclipped(lsq) <= unclipped(st.best) + 1e-9


def test_a_state_is_a_value_breeding_it_twice_gives_the_same_result():
    cfg = ga.GAConfig(population=12)
    st = ga.init_state(cfg, 5, seed=3)
    st = ga.tell(st, st.population, np.arange(12.0))
    rng_before = json.dumps(st.rng_state)
    off1, st1 = ga.breed(st, cfg)
    off2, st2 = ga.breed(st, cfg)  # the old state again: nothing in it has moved on
    assert np.array_equal(off1, off2)
    assert st1.rng_state == st2.rng_state and st1.generation == st2.generation == 1
    assert json.dumps(st.rng_state) == rng_before
    st1b = ga.tell(st1, off1, np.arange(12.0)[::-1].copy())
    a, _ = ga.breed(st1b, cfg)
    b, _ = ga.breed(ga.tell(st2, off2, np.arange(12.0)[::-1].copy()), cfg)
    assert np.array_equal(a, b)
    with pytest.raises(ValueError):
        st.population[0, 0] = 1.0  # its arrays are read-only


def test_old_state_advanced_twice_by_the_evolution_gives_the_same_generation(synth_source):
    evo = Evolution(_spec(generations=10), source=synth_source)
    st = _run(evo, stop_at=4)
    a, rec_a = evo.advance(st)
    b, rec_b = evo.advance(st)
    assert isinstance(a, ga.GAState) and isinstance(b, ga.GAState)
    assert a.fitness is not None and b.fitness is not None
    assert np.array_equal(a.population, b.population) and np.array_equal(a.fitness, b.fitness)
    assert a.rng_state == b.rng_state and rec_a.best_fitness == rec_b.best_fitness


def test_checkpoint_round_trip_through_json_resumes_bit_for_bit(synth_source):
    evo = Evolution(_spec(generations=10), source=synth_source)
    straight = _run(evo)
    half = _run(Evolution(_spec(generations=10), source=synth_source), stop_at=3)
    ck = evo.checkpoint(half)
    saved = dict(ck, rng_state=json.loads(json.dumps(ck["rng_state"])))  # as the store keeps it
    resumed = _run(Evolution(_spec(generations=10), source=synth_source), state=evo.restore(saved))
    assert np.array_equal(resumed.population, straight.population)
    assert np.array_equal(resumed.fitness, straight.fitness)
