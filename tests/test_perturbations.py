"""The robustness perturbations (engine.sim) and stability over several motions (engine.evolution)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from engine import sim as simmod
from engine.evolution import Evolution
from engine.ga import GAConfig
from engine.jobspec import JobSpec, ObjectiveSettings
from engine.sim import FLOOR_GEOM, Perturbation, Simulator, sample_perturbation
from tests.conftest import arm_job


@pytest.fixture(scope="module")
def nominal() -> Simulator:
    return Simulator("khr2hv")


def _read_back(s: Simulator, nominal: Simulator) -> tuple[float, np.ndarray, np.ndarray]:
    """Floor friction, mass factors and kp factors of a perturbed simulator's model, read from the model."""
    m, m0 = s.model, nominal.model
    mass = m.body_mass[1:] / m0.body_mass[1:]
    kp = m.actuator_gainprm[:, 0] / m0.actuator_gainprm[:, 0]
    assert np.allclose(m.body_inertia[1:] / m0.body_inertia[1:], mass[:, None])
    assert np.array_equal(m.actuator_biasprm[:, 1], -m.actuator_gainprm[:, 0])  # still a position servo
    assert np.array_equal(m.actuator_biasprm[:, 2], m0.actuator_biasprm[:, 2])  # damping kept
    return float(m.geom(FLOOR_GEOM).friction[0]), mass, kp


def test_perturbations_are_deterministic_under_a_seed_and_differ_across_seeds(nominal):
    a = sample_perturbation(nominal.model, 5, 0)
    assert a == sample_perturbation(nominal.model, 5, 0)
    others = [sample_perturbation(nominal.model, 6, 0), sample_perturbation(nominal.model, 5, 1)]
    for o in others:
        assert o.floor_friction != a.floor_friction and o.mass_factors != a.mass_factors
        assert o.gain_factors != a.gain_factors and o.push_at != a.push_at


def test_perturbed_models_are_within_the_documented_ranges(nominal):
    frictions, signs = [], []
    for seed in range(3):
        for i in range(4):
            p = sample_perturbation(nominal.model, seed, i)
            s = Simulator("khr2hv", perturbation=p, config=simmod.SimConfig(threads=1))
            friction, mass, kp = _read_back(s, nominal)
            assert (
                friction == p.floor_friction
                and simmod.FRICTION_RANGE[0] <= friction <= simmod.FRICTION_RANGE[1]
            )
            assert np.all((mass >= simmod.MASS_RANGE[0]) & (mass <= simmod.MASS_RANGE[1]))
            assert np.all((kp >= simmod.GAIN_RANGE[0] - 1e-12) & (kp <= simmod.GAIN_RANGE[1] + 1e-12))
            assert np.allclose(mass, p.mass_factors[1:]) and np.allclose(kp, p.gain_factors)
            assert (
                abs(p.push_mps) == simmod.PUSH_MPS
                and simmod.PUSH_AT_RANGE[0] <= p.push_at <= simmod.PUSH_AT_RANGE[1]
            )
            frictions.append(friction)
            signs.append(np.sign(p.push_mps))
            s.close()
    assert len(set(frictions)) == len(frictions) and set(signs) == {-1.0, 1.0}
    # the nominal model is untouched by the perturbed copies
    assert nominal.model.geom(FLOOR_GEOM).friction[0] == pytest.approx(0.995)


def test_the_push_changes_the_episode_from_its_moment_on(nominal):
    dof = nominal.spec.dof
    push_only = Perturbation(floor_friction=float(nominal.model.geom(FLOOR_GEOM).friction[0]),
                             mass_factors=(1.0,) * nominal.model.nbody,
                             gain_factors=(1.0,) * nominal.model.nu,
                             push_mps=0.6, push_at=0.5)
    pushed = Simulator("khr2hv", perturbation=push_only)
    home = np.broadcast_to(nominal.spec.home_rad, (1, 33, dof)).copy()  # 2 s standing still at 16 Hz
    h0, _ = nominal._simulate(home, 16.0, stop_at_fall=False)
    h1, _ = pushed._simulate(home, 16.0, stop_at_fall=False)
    k = pushed.push_step(33, 16.0)
    assert k is not None and k % round(nominal.config.segment_s / nominal.dt_s) == 0
    assert k * pushed.dt_s >= 0.5 * 2.0
    assert np.array_equal(h0[0][:k], h1[0][:k])  # the same robot until the push
    assert not np.array_equal(h0[0][k + 5:], h1[0][k + 5:])
    pushed.close()


def _spec(**kw: Any) -> JobSpec:
    base = dict(method="separated", train=("a", "b"), test=(), generations=2, stability_generations=1, seed=3,
                ga=GAConfig(population=6))
    return arm_job(**{**base, **kw})


def test_robust_stability_scores_the_worst_perturbation_and_is_cached(synth_source):
    evo = Evolution(_spec(objective=ObjectiveSettings(robustness=2, stability="worst")), source=synth_source,
                    sim_threads=1)
    pop = np.random.default_rng(0).uniform(-1.5, 1.5, size=(6, evo.problem.n_genes))
    pop[3] = pop[1]  # an identical genome is simulated once
    stab, ttf = evo.stability(pop)
    sims = evo.perturbed_simulators
    assert len(sims) == 2 and all(s.perturbation is not None for s in sims)
    for k, p in enumerate(evo.stab):
        each = [s.time_to_fall_batch(evo.problem.student_full(pop, p), p.rate_hz) for s in sims]
        assert np.array_equal(ttf[:, k], np.minimum(*each))
    dur = np.array([evo.episode_s(p) for p in evo.stab])
    assert np.array_equal(stab, np.clip(ttf / dur, 0, 1).min(axis=1))
    steps = [s.steps_simulated for s in sims]
    again, _ = evo.stability(pop)
    assert np.array_equal(again, stab) and [s.steps_simulated for s in sims] == steps  # from the cache
    # mean scoring of the nominal robot is the paper's
    plain = Evolution(_spec(), source=synth_source, sim_threads=1)
    s_plain, t_plain = plain.stability(pop)
    assert plain.perturbed_simulators == []
    assert np.array_equal(s_plain, np.clip(t_plain / dur, 0, 1).mean(axis=1))


def test_a_robust_job_interrupted_in_the_store_resumes_bit_for_bit(tmp_path, synth_source):
    from db import Store
    from engine.worker import run_job

    spec = _spec(generations=3, stability_generations=3,
                 objective=ObjectiveSettings(robustness=1, stability="worst"))
    s = Store(tmp_path / "robust.db")
    a = s.create_job(spec.to_json())
    s.claim_job("w")
    def stop_in_the_stability_phase() -> bool:  # also asked between simulation segments: read the store
        return s.job(a)["generation"] >= 3

    out = run_job(s, a, "w", should_stop=stop_in_the_stability_phase,
                  evolution=Evolution(spec, source=synth_source, sim_threads=1))
    assert out.status == "interrupted" and s.job(a)["generation"] == 3
    s.claim_job("w2")
    out2 = run_job(s, a, "w2", evolution=Evolution(spec, source=synth_source, sim_threads=1))
    b = s.create_job(spec.to_json())
    s.claim_job("w3")
    out3 = run_job(s, b, "w3", evolution=Evolution(spec, source=synth_source, sim_threads=1))
    assert out2.result is not None and out3.result is not None
    assert np.array_equal(out2.result.matrix.weights, out3.result.matrix.weights)
    gens_a, gens_b = s.generations(a), s.generations(b)
    assert [r["stability"] for r in gens_a] == [r["stability"] for r in gens_b]
    assert [r["phase"] for r in gens_a][-3:] == ["stability"] * 3


def test_the_genome_cache_is_per_motion_a_test_motion_is_not_answered_from_the_stability_ones():
    from engine.experiments import jobs

    spec = next(j for j in jobs("unstable", generations=2, population=4, seed=1) if j.method == "separated")
    assert spec.stability_motions != spec.test  # (knee_bend_twist, kick) against the kick
    evo = Evolution(spec, sim_threads=1)
    p = evo.problem
    pop = np.stack([p.least_squares(evo.train), np.random.default_rng(3).uniform(-1, 1, p.n_genes)])
    stab = evo.time_to_fall(pop, evo.stab)
    test = evo.time_to_fall(pop, evo.test_all)
    fresh = Evolution(spec, sim_threads=1).time_to_fall(pop, evo.test_all)
    assert np.array_equal(test, fresh)
    kick = [n.name for n in evo.stab].index(spec.test[0])
    assert np.array_equal(test[:, 0], stab[:, kick])  # the same motion gives the same time, from the cache
    steps = evo.simulator.steps_simulated
    evo.time_to_fall(pop[::-1], evo.stab)
    assert evo.simulator.steps_simulated == steps


def test_the_named_set_is_deterministic_complete_and_each_entry_changes_what_it_says(nominal):
    from engine.sim import SET_SIZE, perturbation_set

    m = nominal.model
    full = perturbation_set(m, 3)
    assert full == perturbation_set(m, 3) and len(full) == SET_SIZE == 12
    names = [p.name for p in full]
    assert names == ["servo gain -20%", "servo gain +20%", "floor friction 0.7", "floor friction 1.2",
                     "link masses ±10% #1", "link masses ±10% #2", "slope +x 2°", "slope -x 2°",
                     "slope +y 2°", "slope -y 2°", "push left 0.15 m/s", "push right 0.15 m/s"]
    other = perturbation_set(m, 4)
    assert [p.name for p in other] == names and other[4].mass_factors != full[4].mass_factors
    assert other[0] == full[0]  # what is not drawn does not depend on the seed
    # a seeded choice for fewer, combined draws after the set for more
    few = perturbation_set(m, 3, 5)
    assert len({p.name for p in few}) == 5 and all(p in full for p in few)
    assert few == perturbation_set(m, 3, 5)
    more = perturbation_set(m, 3, 14)
    assert more[:12] == full and more[12] == sample_perturbation(m, 3, 0)
    g = -np.linalg.norm(m.opt.gravity)
    for p in full:
        s = Simulator("khr2hv", perturbation=p, config=simmod.SimConfig(threads=1))
        friction, mass, kp = _read_back(s, nominal)
        changed = {"gain": not np.allclose(kp, 1), "friction": friction != pytest.approx(0.995),
                   "mass": not np.allclose(mass, 1), "push": p.push_mps != 0,
                   "slope": not np.allclose(s.model.opt.gravity, m.opt.gravity)}
        want = {"servo": "gain", "floor": "friction", "link": "mass", "push": "push",
                "slope": "slope"}[p.name.split()[0]]
        assert [k for k, v in changed.items() if v] == [want], p.name
        if want == "slope":  # 2 degrees, downhill toward the named direction
            gx, gy, gz = s.model.opt.gravity
            assert np.degrees(np.arctan2(np.hypot(gx, gy), -gz)) == pytest.approx(2.0)
            axis = {"+x": gx, "-x": -gx, "+y": gy, "-y": -gy}[p.name.split()[1]]
            assert axis > 0 and np.linalg.norm(s.model.opt.gravity) == pytest.approx(-g)
        if want == "push":
            assert np.sign(p.push_mps) == (1 if "left" in p.name else -1)
        s.close()
