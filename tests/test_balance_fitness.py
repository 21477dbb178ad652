"""The balance score (engine.balance_fitness), its robustness and penalties in engine.evolution, and the
NSGA-II pareto method (engine.pareto)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import pytest

from engine import balance_fitness as bf
from engine import experiments, pareto
from engine.contract import JobSpecError
from engine.evolution import Evolution
from engine.ga import GAConfig
from engine.jobspec import JobSpec, ObjectiveSettings
from tests.conftest import arm_job

DUR = np.array([5.0, 3.0])


# ---------------------------------------------------------------------------------------------- the score
def test_two_standing_individuals_are_ordered_by_their_margin():
    ttf = np.array([[5.0, 3.0], [5.0, 3.0], [5.0, 3.0]])
    margin = np.array([[0.004, 0.010], [0.006, 0.011], [-0.002, 0.02]])
    s = bf.motion_scores(ttf, DUR, margin, "margin", 0.01)
    assert np.all((s > 1.0) & (s < 2.0))
    assert s[1, 0] > s[0, 0] > s[2, 0] and s[2, 1] > s[1, 1] > s[0, 1]
    assert bf.over_motions(s, "worst")[1] > bf.over_motions(s, "worst")[0]
    # the paper's time score cannot tell them apart
    assert np.all(bf.motion_scores(ttf, DUR, margin, "time", 0.01) == 1.0)


def test_a_fall_ranks_below_any_stand():
    rng = np.random.default_rng(4)
    ttf = rng.uniform(0.0, 5.0, size=(200, 1))
    ttf[::2] = 5.0  # every other one stands
    margin = rng.uniform(-1.0, 1.0, size=(200, 1))
    margin[::4] = -np.inf  # a stand with the worst margin there is
    s = bf.motion_scores(ttf, DUR[:1], margin, "margin", 0.01)[:, 0]
    standing = bf.stands(ttf, DUR[:1])[:, 0]
    assert standing.sum() == 100
    assert s[~standing].max() < 1.0 < s[standing].min()
    # a fall is scored by how long it stood, as in the paper
    fell = ~standing
    assert np.allclose(s[fell], ttf[fell, 0] / 5.0)


def test_robust_quantile_is_one_of_the_robots_scores_and_zero_is_the_worst():
    s = np.array([[[1.5, 0.2, 1.9, 1.7, 1.6]]])
    assert bf.over_perturbations(s, 0.0)[0, 0] == 0.2
    q = bf.over_perturbations(s, 0.5)[0, 0]
    assert q in s and q == 1.6


def test_frames_over_servo_speed_are_counted_and_lower_the_score():
    lo, hi = np.full(2, -3.0), np.full(2, 3.0)
    t = np.zeros((2, 11, 2))
    t[1, 5:, 1] = 1.0  # one jump of 1 rad in 1/16 s: 16 rad/s, one of ten intervals
    frac = bf.speed_over_fraction(t, 16.0, lo, hi, 7.48)
    assert frac.tolist() == [0.0, 0.1]
    assert bf.penalised(np.array([1.5, 1.5]), frac, 2.0).tolist() == [1.5, 1.3]
    # within the joint range as the simulator clips it: a jump beyond the range counts only up to it
    assert bf.speed_over_fraction(t * 100.0, 16.0, lo, np.full(2, 0.2), 7.48).tolist() == [0.0, 0.0]


def test_the_mixed_knob_trades_balance_against_similarity():
    sim = np.array([0.5, 0.4])
    bal = np.array([1.0, 1.8])  # margin scores
    assert np.array_equal(bf.mixed_fitness(sim, bal, "margin", 0.0), sim)
    assert bf.mixed_fitness(sim, bal, "margin", 0.0).argmax() == 0
    assert bf.mixed_fitness(sim, bal, "margin", 3.0).argmax() == 1
    t = np.array([0.3, 1.0])
    assert np.array_equal(bf.mixed_fitness(sim, t, "time", 1.0), sim * t)  # the paper's product


def test_objective_options_are_validated_and_read_from_a_job_file(tmp_path):
    from engine.jobtoml import load

    with pytest.raises(JobSpecError, match=r"objective\.balance must be one of time, margin"):
        ObjectiveSettings(balance="zmp")
    with pytest.raises(JobSpecError, match=r"objective.robust_quantile must be a number in \[0, 1\]"):
        ObjectiveSettings(robust_quantile=1.5)
    with pytest.raises(JobSpecError, match="optimizer must be 'ga'"):
        arm_job(method="pareto", optimizer="cma")
    job = arm_job(method="pareto", objective=ObjectiveSettings(balance="margin", margin_scale_m=0.02,
                                                                balance_weight=2.0, robust_quantile=0.25,
                                                                speed_penalty=0.5, robustness=3))
    assert JobSpec.loads(job.dumps()) == job
    f = tmp_path / "job.toml"
    f.write_text("\n".join([
        'method = "pareto"', 'train = ["arm_raise_rotate"]', 'test = []',
        'teacher_joints = ["larm_joint_1"]', 'student_joints = ["Left_Shoulder"]', '[objective]',
        'balance = "margin"', 'margin_scale_m = 0.02', 'balance_weight = 2', 'speed_penalty = 0.5', '']))
    o = load(f).spec.objective
    assert (o.balance, o.margin_scale_m, o.balance_weight, o.speed_penalty) == ("margin", 0.02, 2.0, 0.5)


# ---------------------------------------------------------------------------------------------- robustness
def _knee(**kw: Any) -> JobSpec:
    """The unstable preset's knee job (7 + 8 joints, its motions fall easily), small."""
    spec = next(j for j in experiments.jobs("unstable", seed=1) if j.method == "separated")
    base: dict[str, Any] = dict(ga=GAConfig(population=8), stability=("knee_bend_twist",), generations=2,
                                stability_generations=1, test=())
    return spec.with_(**{**base, **kw})


def test_a_perturbation_whose_nominal_run_fell_is_not_run():
    evo = Evolution(_knee(objective=ObjectiveSettings(robustness=2)), sim_threads=1)
    pop = np.random.default_rng(0).uniform(-1.0, 1.0, size=(8, evo.problem.n_genes))
    pop[0] = evo.seeds()[0]  # the closed-form optimum stands
    score, ttf, standing = evo.balance(pop)
    p = evo.stab[0]
    nominal = evo.simulator.time_to_fall_batch(evo.problem.student_full(pop, p), p.rate_hz)
    dur = evo.episode_s(p)
    up = nominal >= dur - 1e-9
    assert 1 <= up.sum() < len(pop)  # some stand, some fall
    one = evo.simulator.episode_steps(p.frames, p.rate_hz)
    for s in evo.perturbed_simulators:  # only the standing genomes were played on the perturbed robots
        assert s.steps_simulated == up.sum() * one
    each = [s.time_to_fall_batch(evo.problem.student_full(pop[up], p), p.rate_hz) for s in
            evo.perturbed_simulators]
    assert np.array_equal(ttf[up, 0], np.minimum(nominal[up], np.minimum(*each)))
    assert np.array_equal(ttf[~up, 0], nominal[~up])
    assert np.array_equal(standing, ttf[:, 0] >= dur - 1e-9)
    assert np.array_equal(score, np.clip(ttf[:, 0] / dur, 0, 1))


def test_the_margin_score_of_a_job_orders_standing_genomes_by_the_simulated_margin():
    evo = Evolution(_knee(objective=ObjectiveSettings(balance="margin")), sim_threads=1)
    s0, naive = evo.seeds()
    pop = np.stack([s0, naive, 0.9 * s0])
    score, ttf, standing = evo.balance(pop)
    assert standing.all() and np.all((score > 1.0) & (score < 2.0))  # all stand: the paper's score is 1
    p = evo.stab[0]
    t, m = evo.simulator.time_to_fall_batch(evo.problem.student_full(pop, p), p.rate_hz, margins=True)
    assert np.array_equal(ttf[:, 0], t)
    assert np.array_equal(score, bf.motion_scores(t, np.array([evo.episode_s(p)]), m, "margin", 0.01))
    assert len(set(m.tolist())) == 3 and np.array_equal(np.argsort(score), np.argsort(m))


def test_perturbed_scores_are_deterministic_under_a_seed(synth_source):
    def scores(seed: int) -> np.ndarray:
        spec = arm_job(method="mixed", train=("a",), test=(), generations=2, seed=seed,
                       ga=GAConfig(population=4), objective=ObjectiveSettings(robustness=2))
        evo = Evolution(spec, source=synth_source, sim_threads=1)
        pop = np.random.default_rng(1).uniform(-1.5, 1.5, size=(4, evo.problem.n_genes))
        ttf, _ = evo.rollouts(pop, evo.stab, robust=True)
        return ttf

    a = scores(5)
    assert np.array_equal(a, scores(5))
    assert a.shape == (4, 1, 3)


# ---------------------------------------------------------------------------------------------- pareto
def test_nsga_order_puts_fronts_first_and_the_front_is_non_dominated():
    rng = np.random.default_rng(2)
    sim, bal = rng.uniform(size=60), rng.uniform(size=60)
    bal[:10] = 1.0  # ties
    f = pareto.front(sim, bal)
    pts = list(zip(sim, bal, strict=True))
    assert not any(pareto.dominates(pts[i], pts[j]) for i in f for j in f)
    assert all(any(pareto.dominates(pts[i], pts[j]) for i in f) for j in set(range(60)) - set(f))
    rank, _ = pareto.ranks(sim, bal)
    o = pareto.order(sim, bal)
    assert np.all(np.diff(rank[o]) >= 0)
    assert np.array_equal(pareto.survive(sim, bal, 20), o[:20])
    fit = pareto.selection_fitness(20)
    assert fit[0] == 1.0 and np.all(np.diff(fit) < 0)


def test_the_point_taken_away_is_the_most_similar_that_stands_everywhere():
    sim = np.array([0.9, 0.8, 0.5, 0.3, 0.85])
    bal = np.array([0.4, 1.2, 1.5, 1.9, 0.3])
    stands_ = bal >= 1.0
    assert pareto.chosen_index(sim, bal, stands_) == 1
    # nothing stands: the most balanced point of the front
    assert pareto.chosen_index(sim, bal, np.zeros(5, dtype=bool)) == 3


def _pareto_job(**kw: Any) -> JobSpec:
    return _knee(method="pareto", generations=4, seed=2, **kw)


def test_a_pareto_run_stores_non_dominated_fronts_and_resumes_bit_for_bit(tmp_path):
    from db import Store
    from engine.worker import run_job

    spec = _pareto_job(objective=ObjectiveSettings(balance="margin", robustness=1))
    s = Store(tmp_path / "pareto.db")
    a = s.create_job(spec.to_json(), population_every=1)
    s.claim_job("w")
    out = run_job(s, a, "w", should_stop=lambda: s.job(a)["generation"] >= 1,
                  evolution=Evolution(spec, sim_threads=1))
    assert out.status == "interrupted" and s.job(a)["generation"] == 1
    s.claim_job("w2")
    out2 = run_job(s, a, "w2", evolution=Evolution(spec, sim_threads=1))
    b = s.create_job(spec.to_json(), population_every=1)
    s.claim_job("w3")
    out3 = run_job(s, b, "w3", evolution=Evolution(spec, sim_threads=1))
    assert out2.result is not None and out3.result is not None
    assert np.array_equal(out2.result.matrix.weights, out3.result.matrix.weights)
    ga_, gb = s.generations(a), s.generations(b)
    assert [r["front"] for r in ga_] == [r["front"] for r in gb]
    assert [r["phase"] for r in gb] == ["pareto"] * 4
    sizes = []
    for r in gb:
        front = pareto.read_front(r["front"])
        pts = [(p["similarity"], p["balance"]) for p in front]
        assert pts and not any(pareto.dominates(x, y) for x in pts for y in pts)
        chosen = [p for p in front if p["chosen"]]
        assert len(chosen) == 1 and chosen[0]["index"] == 0  # the state's best
        ok = [p for p in front if p["stands"]]
        if ok:
            assert chosen[0]["similarity"] == max(p["similarity"] for p in ok)
        sizes.append(len(front))
    assert max(sizes) > 1  # similarity and balance conflict on the knee motion
    # the best stored per generation is the chosen point
    last = json.loads(gb[-1]["front"])
    best = s.best(b)
    chosen_sim = next(p["similarity"] for p in last if p["chosen"])
    assert best is not None and best["fitness"] == pytest.approx(chosen_sim)


# ---------------------------------------------------------------------------------------------- CLI
def test_run_a_pareto_job_then_list_and_export_its_front(tmp_path):
    import subprocess
    import sys

    from motions.matrix import ConversionMatrix

    def cli(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-m", "cli", *args, "--db", str(tmp_path / "r.db")],
                              capture_output=True, text=True, timeout=600)

    p = cli("run", "unstable", "--method", "pareto", "--generations", "3", "--population", "6",
            "--balance", "margin", "--out", str(tmp_path / "out"), "--json")
    assert p.returncode == 0, p.stderr
    (run,) = json.loads(p.stdout)["runs"]
    assert run["method"] == "pareto"
    f = cli("front", "1", "--json", "--out", str(tmp_path / "front"))
    assert f.returncode == 0, f.stderr
    rep = json.loads(f.stdout)
    assert rep["generation"] == 2 and rep["front"]
    pts = [(q["similarity"], q["balance"]) for q in rep["front"]]
    assert not any(pareto.dominates(a, b) for a in pts for b in pts)
    chosen = [q for q in rep["front"] if q["chosen"]]
    assert len(chosen) == 1
    # the chosen point's matrix is the one the run took away
    m = ConversionMatrix.load(chosen[0]["matrix_path"])
    assert np.array_equal(m.weights, ConversionMatrix.load(run["matrix_path"]).weights)
    assert len(list((tmp_path / "front").glob("*.json"))) == len(pts)
    plain = cli("front", "1")
    assert plain.returncode == 0 and "point(s) on the first front" in plain.stdout
    bad = cli("front", "1", "--generation", "1", "--out", str(tmp_path / "g1"))
    assert bad.returncode != 0 and "population of generation 1 was not kept" in bad.stderr


def test_a_pareto_cross_validation_with_robustness_reports_stands_under_perturbations(tmp_path):
    import dataclasses

    from db import Store
    from engine.cv import run_cv_job

    cv = experiments.corpus_cv(method="pareto", generations=2, population=6, seed=3, folds=0, final=False,
                               motions=("turn_left", "turn_right", "happy"))
    cv = dataclasses.replace(cv, job=cv.job.with_(objective=dataclasses.replace(
        cv.job.objective, balance="margin", robustness=1)))
    with Store(tmp_path / "cv.db") as store:
        job = store.create_job(cv.to_json(), status="running", worker="w")
        out = run_cv_job(store, job, "w")
        assert out.status == "done", out.error
        assert all(r["front"] for r in store.generations(job))
    s = out.result["summary"]
    for c in ("method", "naive_copy", "least_squares", "ridge", "original"):
        assert s[c]["stands_perturbed"] is not None and 0 <= s[c]["stands_perturbed"] <= s[c]["stands"]
    for f in out.result["fold_reports"]:
        for m in f["motions"]:
            for c in ("method", "ridge"):
                assert m[c]["speed_steps_over"] >= 0 and m[c]["collision_frames"] >= 0
                assert not m[c]["stands_perturbed"] or m[c]["stands"]


def test_self_collision_frames_lower_the_balance_score_and_artefact_pairs_do_not():
    import robots
    from engine.feasibility import CollisionModel, load_artefacts

    spec = robots.load("khr2hv")
    q = np.tile(spec.home_rad, (20, 1))
    q[10:, spec.index("Right_Hip")] = -0.3  # legs crossed in the last 10 frames
    q[10:, spec.index("Left_Hip")] = 0.3
    cm = CollisionModel(spec)
    known, _ = load_artefacts(spec)
    assert bf.collision_fraction(cm, known, np.tile(spec.home_rad, (5, 1))) == 0.0
    frac = bf.collision_fraction(cm, known, q)
    assert frac == 0.5
    every: set[tuple[str, str]] = set()
    for a, b, _ in cm.frame_contacts(q[-1]):
        x, y = sorted((str(cm.model.body(a).name), str(cm.model.body(b).name)))
        every.add((x, y))
    assert bf.collision_fraction(cm, known | every, q) == 0.0  # every pair an artefact: nothing counts

    evo = Evolution(_knee(objective=ObjectiveSettings(collision_penalty=2.0)), sim_threads=1)
    plain = Evolution(_knee(), sim_threads=1)
    pop = evo.seeds()
    coll = evo.collision_fractions(pop, evo.stab)
    assert np.array_equal(evo.balance(pop)[0], plain.balance(pop)[0] - 2.0 * coll[:, 0])


def test_the_cost_estimate_counts_pareto_generations_and_every_perturbed_robot():
    from engine.cost import job_cost

    plain = job_cost(_pareto_job())
    robust = job_cost(_pareto_job(objective=ObjectiveSettings(robustness=2)))
    evo = Evolution(_pareto_job(), sim_threads=1)
    per = sum(evo.simulator.episode_steps(p.frames, p.rate_hz) for p in evo.stab)
    assert plain.episodes == 4 * 8 * len(evo.stab) and plain.steps == 4 * 8 * per
    assert (robust.episodes, robust.steps) == (3 * plain.episodes, 3 * plain.steps)
    assert job_cost(_knee(method="similarity")).episodes == 0
