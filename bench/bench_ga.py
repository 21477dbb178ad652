"""Benchmark of the similarity GA: imitate's Evolution against a bare vectorized numpy GA in the same run.

Both run the same operators (tournament selection, BLX-alpha crossover, gaussian mutation, elitism) on the
same problem (the stable experiment's 4 x 4 matrix over 80 frames). The bare GA is the floor of what numpy
can do per generation written plainly; a second bare run with imitate's memory layout (the student's home
and limits repeated per frame, ``Problem.convert``) isolates what imitate's bookkeeping (per-generation
records, concordance of the best, state objects) costs. The bare GA is also the independent reference that
``tests/test_ga.py`` checks imitate's GA against, genome for genome.

    python -m bench.bench_ga [--generations 2000] [--repeats 3] [--json]     (= imitate bench ga)
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from engine import ga
from engine.evolution import Evolution
from engine.jobspec import JobSpec


def bare_numpy_ga(teacher_delta: np.ndarray, ideal: np.ndarray, home: np.ndarray, lo: np.ndarray,
                  hi: np.ndarray,
                  cfg: ga.GAConfig, generations: int, seed: int, per_frame: bool = False) -> np.ndarray:
    """The same GA written as one loop over plain arrays; returns the final best genome.

    ``per_frame``: broadcast ``home``, ``lo`` and ``hi`` (``(ns,)``, rad) as ``(frames, ns)`` arrays, the
    layout imitate's ``Problem.convert`` uses (one long inner loop for numpy; the same values)."""
    rng = np.random.default_rng(seed)
    ns, nt = ideal.shape[1], teacher_delta.shape[1]
    if per_frame:
        home, lo, hi = (np.ascontiguousarray(np.broadcast_to(v, ideal.shape)) for v in (home, lo, hi))
    P, E = cfg.population, cfg.elitism
    pop = rng.uniform(cfg.init_low, cfg.init_high, size=(P, ns * nt))

    def fitness(x: np.ndarray) -> np.ndarray:
        conv = np.clip(teacher_delta @ x.reshape(-1, ns, nt).transpose(0, 2, 1) + home, lo, hi)
        d = conv - ideal
        return 1.0 / np.maximum(np.einsum("pfs,pfs->p", d, d), 1e-12)

    fit = fitness(pop)
    n = P - E
    for _ in range(generations - 1):
        ca = rng.integers(0, P, size=(n, cfg.tournament))
        cb = rng.integers(0, P, size=(n, cfg.tournament))
        a = pop[ca[np.arange(n), np.argmax(fit[ca], axis=1)]]
        b = pop[cb[np.arange(n), np.argmax(fit[cb], axis=1)]]
        lo_, hi_ = np.minimum(a, b), np.maximum(a, b)
        d = hi_ - lo_
        child = rng.uniform(size=a.shape) * (d * (1 + 2 * cfg.blx_alpha)) + (lo_ - cfg.blx_alpha * d)
        child = np.where(rng.uniform(size=(n, 1)) < cfg.crossover_rate, child, a)
        child = child + (rng.uniform(size=child.shape) < cfg.mutation_rate) * rng.normal(0,
                                                                                         cfg.mutation_scale,
                                                                                         child.shape)
        child = np.clip(child, cfg.gene_low, cfg.gene_high)
        pop = np.concatenate([pop[np.argsort(-fit, kind="stable")[:E]], child])
        fit = fitness(pop)
    return pop[int(np.argmax(fit))]


def bench_ga(generations: int = 2000, repeats: int = 3, seed: int = 0,
             spec: JobSpec | None = None) -> dict[str, Any]:
    """Generations per second of imitate's similarity GA and of the bare GA (best of ``repeats``)."""
    if spec is None:
        from engine.experiments import jobs

        spec = jobs("stable", method="similarity", generations=generations, seed=seed)[0]
    evo = Evolution(spec)
    example = evo.train[0]
    assert example.ideal is not None
    p = evo.problem
    ours: list[float] = []
    bare: list[float] = []
    same: list[float] = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        state, _ = evo.initial()
        while not evo.done(state):
            state, _ = evo.advance(state)
        ours.append(spec.total_generations / (time.perf_counter() - t0))
        for per_frame, out in ((False, bare), (True, same)):
            t0 = time.perf_counter()
            bare_numpy_ga(example.teacher_delta, example.ideal, p.home_s, p.lo_s, p.hi_s, spec.ga,
                          spec.total_generations, seed, per_frame=per_frame)
            out.append(spec.total_generations / (time.perf_counter() - t0))
    g, b, s = max(ours), max(bare), max(same)
    return {"gens_per_s": g, "baseline_gens_per_s": b, "ratio": g / b,
            "same_layout_gens_per_s": s, "same_layout_ratio": g / s,
            "generations": spec.total_generations, "population": spec.ga.population}


def run(args: argparse.Namespace) -> int:
    """Run :func:`bench_ga` with the parsed options and print its report (JSON with ``--json``)."""
    r = bench_ga(generations=args.generations, repeats=args.repeats, seed=args.seed)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"ga: the stable experiment's similarity GA, population {r['population']}, {r['generations']} "
          "generations")
    print(f"  imitate Evolution    {r['gens_per_s']:10,.0f} generations/s")
    print(f"  bare numpy GA        {r['baseline_gens_per_s']:10,.0f} generations/s  (same operators, same "
          "problem)")
    print(f"  bare, imitate's layout {r['same_layout_gens_per_s']:8,.0f} generations/s  (limits per frame)")
    print(f"  ratio {r['ratio']:.3f} (bare), {r['same_layout_ratio']:.3f} (same layout: bookkeeping only)")
    return 0


if __name__ == "__main__":
    import sys

    from bench import main

    sys.exit(main("ga"))
