"""What the balance score costs against the raw rollout it is computed from, in the same run.

The first fold of the corpus cross-validation (seed 0, 5 folds: 11 training motions, whole body), its seeded
initial population of ``--population`` genomes (the closed-form optimum, the naive copy and genomes around
them). Timed, each on a fresh simulator so that no cache helps:

1. ``raw``: ``Simulator.time_to_fall_batch`` on every training motion (the paper's time score);
2. ``margins``: the same with ``margins=True`` (the CoM support margin of every sample, engine.balance);
3. ``balance``: ``Evolution.balance`` with ``objective.balance = "margin"`` and ``--robustness K``: the
   nominal run with margins, then the K perturbed robots for the genomes that stood on the nominal one.

Prints the wall times and their ratios to ``raw``, the physics steps each simulated, and how many perturbed
episodes the nominal falls saved. The machine may be shared: compare the ratios, not the seconds.

    .venv/bin/python bench/bench_balance.py --population 20 --robustness 2 --json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from typing import Any

import numpy as np

from engine.evolution import Evolution
from engine.experiments import corpus_cv


def _fold_evolution(population: int, robustness: int, threads: int | None) -> Evolution:
    cv = corpus_cv(method="separated", population=population, seed=0)
    spec = cv.runs()[0]
    spec = spec.with_(objective=dataclasses.replace(spec.objective, balance="margin", robustness=robustness))
    return Evolution(spec, sim_threads=threads)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--population", type=int, default=20)
    ap.add_argument("--robustness", type=int, default=2)
    ap.add_argument("--threads", type=int, default=None, help="rollout threads (default: one per core)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    evo = _fold_evolution(args.population, args.robustness, args.threads)
    pop = evo._start().population
    sim = evo.simulator
    batches = [(evo.problem.student_full(pop, p), p.rate_hz) for p in evo.stab]

    t0 = time.perf_counter()
    raw = [sim.time_to_fall_batch(t, r) for t, r in batches]
    t_raw = time.perf_counter() - t0
    steps_raw = sim.steps_simulated

    t0 = time.perf_counter()
    with_m = [sim.time_to_fall_batch(t, r, margins=True) for t, r in batches]
    t_margin = time.perf_counter() - t0
    assert all(np.array_equal(a, b[0]) for a, b in zip(raw, with_m, strict=True))  # the same rollouts

    fresh = _fold_evolution(args.population, args.robustness, args.threads)
    t0 = time.perf_counter()
    score, _, standing = fresh.balance(pop)
    t_balance = time.perf_counter() - t0
    nominal_stands = sum(int(np.sum(r >= fresh.episode_s(p) - 1e-9)) for r, p in zip(raw, fresh.stab,
                                                                                       strict=True))
    episodes = len(pop) * len(fresh.stab)
    out: dict[str, Any] = {
        "population": len(pop), "motions": len(fresh.stab), "robustness": args.robustness,
        "threads": sim.threads,
        "raw_s": t_raw, "margins_s": t_margin, "balance_s": t_balance,
        "margins_ratio": t_margin / t_raw, "balance_ratio": t_balance / t_raw,
        "steps_raw": steps_raw,
        "steps_balance": fresh.simulator.steps_simulated + sum(s.steps_simulated
                                                              for s in fresh.perturbed_simulators),
        "nominal_episodes": episodes, "nominal_stands": nominal_stands,
        "perturbed_episodes_run": nominal_stands * args.robustness,
        "perturbed_episodes_saved": (episodes - nominal_stands) * args.robustness,
        "stand_everywhere": int(standing.sum()),
        "score_min": float(score.min()), "score_max": float(score.max()),
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    for k, v in out.items():
        print(f"{k:26s} {v:.3f}" if isinstance(v, float) else f"{k:26s} {v}")


if __name__ == "__main__":
    main()
