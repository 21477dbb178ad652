"""The similarity options: the pull toward a prior matrix, the stationary-joint penalty, their closed form,
and the prior weight chosen by inner cross-validation."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import robots
from engine.evolution import Evolution
from engine.jobspec import JobSpec, JobSpecError, ObjectiveSettings
from engine.objectives import Penalties, Problem, choose_prior_weight
from motions.motion import Motion
from tests.conftest import ARM_S, ARM_T, arm_job, synthetic_source
from tests.paper_tables import NAIVE_ROLES

STILL = "Right_Arm1"


def still_source(name: str, robot: str) -> Motion:
    """The synthetic motions, but in motion ``a`` the student's Right_Arm1 keeps still (at 0.2 rad)."""
    m = synthetic_source(name, robot)
    if robot != "khr2hv" or name != "a":
        return m
    a = m.angles_rad.copy()
    a[:, ARM_S.index(STILL)] = 0.2
    return Motion(m.robot, m.joint_names, m.rate_hz, a, name=name)


def _problem() -> Problem:
    return Problem(robots.load("hoap2"), robots.load("khr2hv"), ARM_T, ARM_S)


def _examples(p: Problem, names=("a", "b", "c")):
    return [p.example(n, still_source(n, "hoap2"), still_source(n, "khr2hv")) for n in names]


def _pen(p: Problem, examples, lam=0.0, mu=0.0, prior="naive") -> Penalties:
    prior_w = p.naive_copy(NAIVE_ROLES) if prior == "naive" else np.zeros(p.n_genes)
    return Penalties(prior_w, lam, mu, {q.name: q.still(np.radians(0.5)) for q in examples})


def test_still_joints_are_those_whose_ideal_does_not_move():
    p = _problem()
    a, b, _ = _examples(p)
    assert a.still(np.radians(0.5)).tolist() == [s == STILL for s in ARM_S]
    assert not b.still(np.radians(0.5)).any()


def test_without_options_the_objective_is_the_papers_error_exactly():
    p = _problem()
    examples = _examples(p)
    pop = np.random.default_rng(0).uniform(-1, 1, size=(9, p.n_genes))
    j, example_sse = p.objective(pop, examples, Penalties())
    assert np.array_equal(example_sse, p.example_sse(pop, examples))
    assert np.array_equal(j, p.example_sse(pop, examples).sum(axis=1))


def test_penalised_objective_is_its_formula():
    p = _problem()
    examples = _examples(p)
    pen = _pen(p, examples, lam=0.05, mu=2.0)
    pop = np.random.default_rng(1).uniform(-1, 1, size=(5, p.n_genes))
    j, example_sse = p.objective(pop, examples, pen)
    si = ARM_S.index(STILL)
    for i, g in enumerate(pop):
        err = sum(float(((p.convert(g, q)[0] - q.ideal) ** 2).sum()) for q in examples)
        still = float(((p.convert(g, examples[0])[0][:, si] - examples[0].ideal[:, si]) ** 2).sum())
        prior = 0.05 * 240 * float(((g - pen.prior) ** 2).sum())  # F = 3 motions x 80 frames
        assert j[i] == pytest.approx(err + 2.0 * still + prior, rel=1e-12)
        assert example_sse[i].sum() == pytest.approx(err, rel=1e-12)


def test_a_genome_moving_a_still_joint_pays_more_than_one_keeping_it():
    p = _problem()
    examples = _examples(p)
    pen = _pen(p, examples, mu=5.0)
    keep = p.ridge(examples, pen)
    move = keep.copy()
    move[ARM_S.index(STILL) * p.nt] += 0.3  # the still joint now follows the teacher's first joint
    j_keep, j_move = p.objective(np.stack([keep, move]), examples, pen)[0]
    e_keep, e_move = p.objective(np.stack([keep, move]), examples, Penalties())[0]
    assert j_move - j_keep > (e_move - e_keep)  # the penalty weighs the still joint's error more


def _unclipped_j(p: Problem, g: np.ndarray, examples, pen: Penalties) -> float:
    """``J`` of the module docstring with the conversion not clipped to the joint limits."""
    w = g.reshape(p.ns, p.nt)
    j = 0.0
    for q in examples:
        d = q.teacher_delta @ w.T + p.home_s - q.ideal
        c = 1.0 + pen.stationary_weight * pen.still[q.name]
        j += float((c * d**2).sum())
    return j + pen.prior_weight * sum(q.frames for q in examples) * float(((g - pen.prior) ** 2).sum())


@pytest.mark.parametrize("lam, mu", [(0.0, 3.0), (0.02, 0.0), (0.1, 1.0)])
def test_ridge_is_the_minimiser_of_the_penalised_objective(lam, mu):
    p = _problem()
    examples = _examples(p)
    pen = _pen(p, examples, lam, mu)
    r = p.ridge(examples, pen)
    j0 = _unclipped_j(p, r, examples, pen)
    for step in np.random.default_rng(2).normal(0, 1e-3, size=(50, p.n_genes)):
        assert _unclipped_j(p, r + step, examples, pen) > j0


def test_ridge_without_options_is_least_squares_and_a_strong_pull_gives_the_prior():
    p = _problem()
    examples = _examples(p)
    assert np.array_equal(p.ridge(examples, Penalties()), p.least_squares(examples))
    for prior in ("naive", "zero"):
        pen = _pen(p, examples, lam=1e6, prior=prior)
        assert np.allclose(p.ridge(examples, pen), pen.prior, atol=1e-4)


def test_prior_weight_by_cross_validation_scores_each_left_out_motion_unseen():
    p = _problem()
    examples = _examples(p)
    pen = _pen(p, examples, mu=1.0)
    lam, scores = choose_prior_weight(p, examples, pen, [0.3, 0.0, 0.01])
    assert list(scores) == [0.0, 0.01, 0.3] and lam in scores
    assert scores[lam] == max(scores.values())
    # the score of λ is the mean over left-out motions of a fit that never saw that motion
    for cand in scores:
        held = [p.concordance(p.ridge([q for q in examples if q is not left], pen.with_prior_weight(cand)),
                              [left])
                for left in examples]
        assert scores[cand] == pytest.approx(float(np.mean(held)), rel=1e-12)
    assert choose_prior_weight(p, examples, pen, [0.3, 0.0, 0.01]) == (lam, scores)  # deterministic
    with pytest.raises(ValueError, match="at least 2 training motions"):
        choose_prior_weight(p, examples[:1], pen, [0.0, 1.0])


def _spec(**kw: Any) -> JobSpec:
    return arm_job(**{**dict(train=("a", "b"), test=("c",), generations=15, seed=4), **kw})


def test_a_job_with_the_options_uses_them_and_reports_its_closed_form_baseline():
    spec = _spec(objective=ObjectiveSettings(prior="naive", prior_cv=True, stationary_weight=2.0))
    evo = Evolution(spec, source=still_source)
    lam, _ = choose_prior_weight(evo.problem, evo.train, evo.penalties, spec.objective.prior_weights)
    assert evo.penalties.prior_weight == lam and evo.penalties.stationary_weight == 2.0
    assert evo.prior_cv_scores is not None and set(evo.prior_cv_scores) == set(spec.objective.prior_weights)
    state, _ = evo.initial()
    j = evo.problem.objective(state.population, evo.train, evo.penalties)[0]
    assert state.fitness is not None and np.array_equal(state.fitness, 1.0 / j)
    while not evo.done(state):
        state, _ = evo.advance(state)
    res = evo.finish(state)
    assert [b.name for b in res.baselines] == ["least_squares", "ridge", "naive_copy"]
    assert res.matrix.meta["prior_weight"] == lam and res.matrix.meta["stationary_weight"] == 2.0
    # the paper's objective: no ridge baseline, no option in the matrix's metadata
    plain = Evolution(_spec(), source=still_source)
    st, _ = plain.initial()
    assert not plain.penalties.active and plain.prior_cv_scores is None
    out = plain.finish(st)
    assert [b.name for b in out.baselines] == ["least_squares",
                                               "naive_copy"] and "prior_weight" not in out.matrix.meta


@pytest.mark.parametrize("kw, word", [
    ({"prior": "identity"}, "objective.prior"), ({"prior_weight": -1.0}, "objective.prior_weight"),
    ({"stationary_weight": float("nan")}, "objective.stationary_weight"),
    ({"stability": "best"}, "stability"),
    ({"robustness": 100}, "robustness"), ({"prior_weights": (0.1, -2.0)}, "prior_weights"),
])
def test_bad_objective_settings_name_the_setting(kw, word):
    with pytest.raises(JobSpecError, match=word):
        ObjectiveSettings(**kw)


def test_prior_cv_with_one_training_motion_is_refused_before_running():
    with pytest.raises(JobSpecError, match="prior_cv needs at least 2 training motions"):
        _spec(train=("a",), objective=ObjectiveSettings(prior_cv=True))


def test_objective_settings_round_trip_through_json():
    spec = _spec(objective=ObjectiveSettings(prior="zero", prior_weight=0.25, stationary_weight=1.5,
                                             prior_weights=(0.0, 1.0), stability="worst", robustness=3))
    assert JobSpec.loads(spec.dumps()) == spec


def test_a_job_file_sets_the_options_and_a_bad_one_names_its_line():
    from engine import jobtoml

    text = "\n".join([
        'method = "similarity"', 'train = ["arm_raise_rotate", "arm_wave_cross"]', 'test = []',
        'teacher_joints = ["larm_joint_1", "larm_joint_2"]',
        'student_joints = ["Left_Shoulder", "Left_Arm1"]',
        'optimizer = "cma"', 'init = "seeded"', '', '[objective]', 'prior = "zero"', 'prior_cv = true',
        'prior_weights = [0, 0.5]', 'stationary_weight = 2', 'stability = "worst"', 'robustness = 2', ''])
    spec = jobtoml.loads(text, "job.toml").spec
    assert (spec.optimizer, spec.init) == ("cma", "seeded")
    assert spec.objective == ObjectiveSettings(prior="zero", prior_cv=True, prior_weights=(0.0, 0.5),
                                               stationary_weight=2.0, stability="worst", robustness=2)
    assert jobtoml.loads(jobtoml.dumps(spec), "again.toml").spec == spec
    with pytest.raises(jobtoml.JobFileError, match=r"^job\.toml:14: objective\.stability must be one of"):
        jobtoml.loads(text.replace('"worst"', '"best"'), "job.toml")
    with pytest.raises(jobtoml.JobFileError,
                       match=r"^job\.toml:13: \[objective\] stationary_weight: expected a number"):
        jobtoml.loads(text.replace("stationary_weight = 2", 'stationary_weight = "lots"'), "job.toml")
