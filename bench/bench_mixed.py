"""Paper-scale benchmark of the mixed method: stability simulated for every individual of every generation.

The paper's mixed run (500 generations x population 100 in Webots) took about a week. This runs the same
shape on this machine and prints its wall time, the physics steps it simulated per second, and, measured in
the same run, the raw throughput of ``mj_step`` on the same model on all cores (the ceiling), with the ratio.

    .venv/bin/python -m bench.bench_mixed                      # the paper's scale: 500 x 100
    .venv/bin/python -m bench.bench_mixed --generations 50     # a quicker look
"""

from __future__ import annotations

import argparse
import json
import time

from bench.bench_simulate import rollout_ceiling_steps_per_s
from engine.evolution import Evolution
from engine.experiments import jobs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--generations", type=int, default=500)
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    spec = jobs("stable", method="mixed", generations=args.generations, population=args.population,
                seed=args.seed)[0]
    evo = Evolution(spec)
    t0 = time.perf_counter()
    state, rec = evo.initial()
    while not evo.done(state):
        state, rec = evo.advance(state)
        if not args.json and state.generation % 25 == 0:
            el = time.perf_counter() - t0
            print(f"gen {state.generation:4d}  train {rec.train_concordance:5.1f}%  stab {rec.stability:.3f} "
                  f" {el:7.1f} s", flush=True)
    wall = time.perf_counter() - t0
    steps = evo.simulator.steps_simulated
    sps = steps / wall
    sim = evo.simulator
    base = rollout_ceiling_steps_per_s(sim)  # raw rollout of 100 standing episodes of 2 s, best of 3
    out = {
        "generations": spec.total_generations, "population": spec.ga.population, "wall_s": wall,
        "wall_min": wall / 60, "steps_simulated": steps,
        "steps_per_s": sps, "baseline_steps_per_s": base, "ratio": sps / base,
        "final_train_concordance": rec.train_concordance, "final_stability": rec.stability,
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for k, v in out.items():
            print(f"{k:>24}: {v:.4g}" if isinstance(v, float) else f"{k:>24}: {v}")


if __name__ == "__main__":
    main()
