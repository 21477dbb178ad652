"""One fold of the corpus preset's separated run: what one fold of ``imitate run corpus`` costs.

The first fold of the corpus cross-validation (seed 0, 5 folds: 11 training motions, whole body 21 × 16), the
separated method: ``--generations`` similarity generations, then ``--stability-generations`` generations in
which every individual plays every training motion in MuJoCo (at the preset's 5 ms). Prints the wall time of
each phase, the physics steps simulated per second and, measured in the same run, the raw throughput of
``mujoco.rollout`` on the same model and threads (the ceiling), with the ratio. With fewer stability
generations than 50 it also extrapolates the stability phase to 50 (linearly in its population evaluations,
one more than its generations: each simulates about the same number of new individuals, the cache aside).

    .venv/bin/python bench/bench_cv_fold.py                                  # population 100, 500 + 50
    .venv/bin/python bench/bench_cv_fold.py --stability-generations 5 --json # reduced, extrapolated to 50
"""

from __future__ import annotations

import argparse
import json
import time

from bench.bench_simulate import rollout_ceiling_steps_per_s
from engine.evolution import Evolution
from engine.experiments import corpus_cv

FULL_STABILITY_GENERATIONS = 50


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--generations", type=int, default=500, help="similarity generations (default 500)")
    ap.add_argument("--stability-generations", type=int, default=FULL_STABILITY_GENERATIONS)
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cv = corpus_cv(method="separated", generations=args.generations,
                   stability_generations=args.stability_generations,
                   population=args.population, seed=args.seed)
    spec = cv.runs()[0]
    evo = Evolution(spec)
    t0 = time.perf_counter()
    state, rec = evo.initial()
    t_sim_phase = None
    while not evo.done(state):
        if state.generation == spec.generations - 1:
            t_sim_phase = time.perf_counter()
        state, rec = evo.advance(state)
        if not args.json and (state.generation % 50 == 0 or state.generation >= spec.generations):
            print(f"gen {state.generation:4d} {rec.phase:10s} train {rec.train_concordance:5.1f}%  "
                  f"stab {fmt(rec.stability)}  {time.perf_counter() - t0:7.1f} s", flush=True)
    wall = time.perf_counter() - t0
    t_sim_phase = t_sim_phase or t0
    sim_wall = t_sim_phase - t0
    stab_wall = wall - sim_wall
    steps = evo.simulator.steps_simulated
    sps = steps / stab_wall
    sim = evo.simulator
    base = rollout_ceiling_steps_per_s(sim)  # raw rollout of 100 standing episodes of 2 s, best of 3
    # the stability phase evaluates the population once more than it has generations: at the switch the final
    # similarity population is re-scored under stability before the first stability generation is bred
    evaluations = args.stability_generations + 1
    per_eval_s, per_eval_steps = stab_wall / evaluations, steps / evaluations
    out = {
        "fold": 1, "train_motions": len(spec.train), "genes": evo.problem.n_genes,
        "population": spec.ga.population, "similarity_generations": spec.generations,
        "stability_generations": args.stability_generations, "timestep_s": sim.dt_s,
        "similarity_wall_s": sim_wall, "stability_wall_s": stab_wall, "wall_s": wall,
        "steps_simulated": steps, "steps_per_s": sps, "baseline_steps_per_s": base, "ratio": sps / base,
        "extrapolated_steps_at_50": per_eval_steps * (FULL_STABILITY_GENERATIONS + 1),
        "extrapolated_wall_s_at_50": sim_wall + per_eval_s * (FULL_STABILITY_GENERATIONS + 1),
        "final_train_concordance": rec.train_concordance, "final_stability": rec.stability,
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:>28}: {v:.4g}" if isinstance(v, float) else f"{k:>28}: {v}")


def fmt(x: float | None) -> str:
    return "  -  " if x is None else f"{x:.3f}"


if __name__ == "__main__":
    main()
