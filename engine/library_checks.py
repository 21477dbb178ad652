"""The checks behind ``imitate motions --check``: whether the paper's experiments mean anything on these
models.

``motions/library/README.md`` quotes their numbers: that the library's motions stand, that the ideal
imitations are not exact linear images of the teacher motions (the least-squares optimum's concordance is
below 100 %), and, for the unstable experiment, whether the least-squares conversion keeps the student
standing through the kick and what stands near it. Every check is deterministic (explicit seeds).
"""

from __future__ import annotations

from typing import Any

import numpy as np

import robots
from motions import library

NEIGHBOURHOOD_SAMPLES = 40
"""Conversions sampled around the least-squares matrix for the unstable experiment's check."""

NEIGHBOURHOOD_SEED = 0


def _fall(result: Any) -> dict[str, Any]:
    return {"fell": result.fell, "time_to_fall_s": result.time_to_fall_s,
            "min_head_height_m": round(result.min_head_height_m, 4)}


def stand_checks() -> list[dict[str, Any]]:
    """Every library motion played on its robot: the teacher motions on HOAP-2, the ideals on KHR-2HV."""
    from engine.sim import Simulator

    out = []
    for robot in library.ROBOTS:
        with Simulator(robot) as sim:
            names = [n for n in library.names() if robot in library.entry(n)["files"]]
            motions = {n: library.get(n, robot) for n in names}
            results: dict[str, Any] = {}
            shapes = dict.fromkeys((m.frames, m.rate_hz) for m in motions.values())
            for frames, rate in shapes:  # one batch per length: the corpus motions differ in length
                batch = [n for n, m in motions.items() if (m.frames, m.rate_hz) == (frames, rate)]
                res = sim.run_batch(np.stack([motions[n].full(sim.spec) for n in batch]), rate)
                results.update(zip(batch, res, strict=True))
        out += [{"motion": n, "robot": robot, "role": library.entry(n)["role"],
                 **_fall(results[n])} for n in names]
    return out


def _problem(train_motion: str) -> Any:
    from engine.objectives import Problem

    e = library.entry(train_motion)
    return Problem(robots.load("hoap2"), robots.load("khr2hv"), e["teacher_joints"], e["student_joints"])


def _examples(problem: Any, names: tuple[str, ...]) -> list[Any]:
    return [problem.example(n, library.get(n, "hoap2"), library.get(n, "khr2hv")) for n in names]


def experiment_checks() -> dict[str, Any]:
    """Per experiment: concordance of the least-squares optimum (the best any matrix can do on the
    similarity objective) on the training and test motions, and of the naive joint-for-joint copy."""
    from engine import experiments

    out: dict[str, Any] = {}
    for name in experiments.names():
        exp = experiments.get(name)
        problem = _problem(exp.train_motion)
        trains = sorted({r.train for r in exp.runs}, key=len)
        test = _examples(problem, exp.test)
        naive = problem.naive_copy()
        rows_ = []
        for train in trains:
            examples = _examples(problem, train)
            g = problem.least_squares(examples)
            rows_.append({"train": list(train),
                          "train_concordance": [round(problem.concordance(g, [p]), 2) for p in examples],
                          "test_concordance": round(problem.concordance(g, test), 2)})
        out[name] = {"teacher_joints": list(problem.teacher_joints),
                     "student_joints": list(problem.student_joints),
                     "test": list(exp.test), "least_squares": rows_,
                     "naive_copy_test_concordance": round(problem.concordance(naive, test), 2)}
    return out


KICK_STANCE_ROLLS: tuple[str, ...] = ("Left_Hip", "Left_Foot")
"""The student's stance-leg roll joints in the kick (it stands on its left foot)."""
KICK_LEG_PITCH: tuple[str, ...] = ("rleg_joint_3", "rleg_joint_4", "rleg_joint_5")
"""The teacher's kicking-leg pitch joints."""


def unstable_checks() -> dict[str, Any]:
    """The unstable experiment on the kick: the naive copy, the least-squares conversion trained on
    knee_bend_twist, a sample of conversions around it (gaussian steps of the GA's mutation scale on every
    weight), and the least-squares matrix with the stance rolls decoupled from the kicking leg's pitch."""
    from engine import experiments
    from engine.ga import GAConfig
    from engine.sim import Simulator

    exp = experiments.get("unstable")
    problem = _problem(exp.train_motion)
    train = _examples(problem, (exp.train_motion,))
    (kick,) = _examples(problem, exp.test)
    ls = problem.least_squares(train)
    naive = problem.naive_copy()
    ns, nt = problem.ns, problem.nt
    held = ls.reshape(ns, nt).copy()
    for s in KICK_STANCE_ROLLS:
        for t in KICK_LEG_PITCH:
            held[problem.student_joints.index(s), problem.teacher_joints.index(t)] = 0.0
    held_g = held.reshape(-1)
    sigma = GAConfig().mutation_scale
    rng = np.random.default_rng(NEIGHBOURHOOD_SEED)
    near = ls[None] + rng.normal(0.0, sigma, (NEIGHBOURHOOD_SAMPLES, ls.size))
    genomes = np.vstack([ls[None], naive[None], held_g[None], near])
    with Simulator("khr2hv") as sim:
        ttf = sim.time_to_fall_batch(problem.student_full(genomes, kick), kick.rate_hz)
        duration = sim.episode_duration_s(kick.frames, kick.rate_hz)
    stands = ttf >= duration - 1e-9
    conc_train = problem.concordance_population(genomes, train)
    conc_kick = problem.concordance_population(genomes, [kick])

    def one(i: int) -> dict[str, Any]:
        return {"kick_fell": bool(not stands[i]),
                "kick_time_to_fall_s": None if stands[i] else round(float(ttf[i]), 3),
                "train_concordance": round(float(conc_train[i]), 2),
                "kick_concordance": round(float(conc_kick[i]), 2)}

    near_idx = np.arange(3, len(genomes))
    standing = near_idx[stands[near_idx]]
    best = int(standing[np.argmax(conc_train[standing])]) if standing.size else None
    return {
        "least_squares": one(0),
        "naive_copy": one(1),
        "shift_held": {**one(2),
                       "what": "least squares with the stance rolls (" + ", ".join(KICK_STANCE_ROLLS)
                       + ") decoupled from the kicking leg's pitch (" + ", ".join(KICK_LEG_PITCH) + ")"},
        "neighbourhood": {"samples": NEIGHBOURHOOD_SAMPLES, "sigma": sigma, "seed": NEIGHBOURHOOD_SEED,
                          "standing": int(stands[near_idx].sum()),
                          "best_standing": None if best is None else one(best)},
    }


def library_checks() -> dict[str, Any]:
    """Everything ``imitate motions --check`` reports."""
    return {"stand": stand_checks(), "experiments": experiment_checks(), "unstable_kick": unstable_checks()}
