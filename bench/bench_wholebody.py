"""Whole-body convergence: generations each optimizer needs to come within 1 point of least squares.

A whole-body conversion uses every teacher joint that moves in a training motion and every student joint that
moves in an ideal (hundreds of genes). The similarity objective's optimum is known in closed form (least
squares; no optimizer can beat it unless clipping binds), so this runs the similarity method on the training
motions with each optimizer (the GA from a uniform start as in the paper, the GA seeded around the naive copy
and least squares, CMA-ES from the centre of the initial range and from least squares), population 100, and
prints for each the first generation whose best individual's training concordance is within ``--tol`` points
of least squares' (measured in the same run), its final concordance and its seconds per generation.

    .venv/bin/python bench/bench_wholebody.py                       # the corpus if present, else the library
    .venv/bin/python bench/bench_wholebody.py --motions DIR --generations 200 --json

``--motions DIR`` reads ``NAME.hoap2.json`` / ``NAME.khr2hv.json`` pairs from a folder (every pair found).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

TOLERANCE_POINTS = 1.0
MOVING_RAD = 1e-6
RUNS: tuple[tuple[str, str, str], ...] = (
    ("ga", "uniform", "GA, uniform start (the paper)"),
    ("ga", "seeded", "GA, seeded (naive copy + least squares)"),
    ("cma", "uniform", "CMA-ES (diagonal), from the centre"),
    ("cma", "seeded", "CMA-ES (diagonal), from least squares"),
)


def _source(folder: Path | None) -> tuple[Any, list[str]]:
    """A ``(name, robot) -> Motion`` source and the motion names it offers."""
    from motions import library
    from motions.io import load_motion

    if folder is not None:
        names = sorted(p.name[: -len(".hoap2.json")] for p in folder.glob("*.hoap2.json")
                       if (folder / p.name.replace(".hoap2.", ".khr2hv.")).is_file())
        if not names:
            sys.exit(f"{folder}: no NAME.hoap2.json with its NAME.khr2hv.json")
        return (lambda name, robot: load_motion(folder / f"{name}.{robot}.json", robot)), names
    corpus = [e["name"] for e in library.entries() if e.get("role") == "corpus"]
    return library.get, corpus or list(library.names())


def _moving(motions: Sequence[Any], spec: Any) -> tuple[str, ...]:
    """The joints of ``spec`` that move in some motion, in the robot's joint order."""
    moving: set[str] = set()
    for m in motions:
        ptp = np.ptp(m.angles_rad, axis=0)
        moving.update(j for j, r in zip(m.joint_names, ptp, strict=True) if r > MOVING_RAD)
    return tuple(j for j in spec.joint_names if j in moving)


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--motions", type=Path, help="folder of NAME.hoap2.json / NAME.khr2hv.json pairs")
    ap.add_argument("--generations", type=int, default=500)
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--tol", type=float, default=TOLERANCE_POINTS,
                    help="points below least squares (default 1)")
    ap.add_argument("--only", choices=[f"{o}-{i}" for o, i, _ in RUNS], action="append",
                    help="run only these")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)

    import robots
    from engine.evolution import Evolution
    from engine.ga import GAConfig
    from engine.jobspec import JobSpec

    source, names = _source(args.motions)
    teacher, student = robots.load("hoap2"), robots.load("khr2hv")
    tj = _moving([source(n, "hoap2") for n in names], teacher)
    sj = _moving([source(n, "khr2hv") for n in names], student)
    base = JobSpec(experiment="bench-wholebody", method="similarity", train=tuple(names), test=(),
                   teacher_joints=tj, student_joints=sj, generations=args.generations, seed=args.seed,
                   ga=GAConfig(population=args.population))
    first = Evolution(base, source=source)
    p = first.problem
    lsq = p.concordance(p.least_squares(first.train), first.train)
    naive = p.concordance(first.seeds()[1], first.train)
    out: dict[str, Any] = {"motions": names, "teacher_joints": len(tj), "student_joints": len(sj),
                           "genes": p.n_genes, "population": args.population, "generations": args.generations,
                           "seed": args.seed, "tolerance_points": args.tol, "lsq_train_concordance": lsq,
                           "naive_train_concordance": naive, "runs": []}
    if not args.json:
        print(f"{len(names)} motions, {len(tj)} teacher x {len(sj)} student joints = {p.n_genes} genes; "
              f"least squares {lsq:.2f} %, naive copy {naive:.2f} % (training concordance)", flush=True)
    for optimizer, init, label in RUNS:
        if args.only and f"{optimizer}-{init}" not in args.only:
            continue
        evo = Evolution(base.with_(optimizer=optimizer, init=init), source=source)
        t0 = time.perf_counter()
        state, rec = evo.initial()
        reached = 0 if rec.train_concordance >= lsq - args.tol else None
        while not evo.done(state):
            state, rec = evo.advance(state)
            if reached is None and rec.train_concordance >= lsq - args.tol:
                reached = state.generation
        wall = time.perf_counter() - t0
        s_per_gen = wall / (state.generation + 1)
        run = {"optimizer": optimizer, "init": init, "label": label, "generations_to_within_tol": reached,
               "final_train_concordance": rec.train_concordance, "gap_points": lsq - rec.train_concordance,
               "s_per_generation": s_per_gen}
        out["runs"].append(run)
        if not args.json:
            got = f"generation {reached}" if reached is not None else f"not in {args.generations}"
            print(f"{label:<42} within {args.tol:g} point: {got:<18} final {rec.train_concordance:6.2f} % "
                  f"(gap {lsq - rec.train_concordance:+.2f})  {s_per_gen * 1000:7.1f} ms/gen",
                  flush=True)
    if args.json:
        print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
