"""``imitate bench <name>``: benchmarks that measure a hot path against a baseline in the same run.

Each benchmark is one entry of :data:`BENCHES`: a function that adds its options to its own sub-parser and a
function that runs it from the parsed arguments (printing a report, or JSON with ``--json``) and returns an
exit code. Add a benchmark by adding an entry.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Bench:
    """One ``imitate bench`` sub-command."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


# ---------------------------------------------------------------------------------------------- simulate
def _simulate_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episodes", type=int, default=100, metavar="N", help="episodes in the batch (default 100)")
    p.add_argument("--repeats", type=int, default=3, metavar="R",
                   help="interleaved rounds; the best of each side is reported (default 3)")
    p.add_argument("--timestep", type=float, metavar="S", help="physics step in seconds (default: the scene's)")
    p.add_argument("--threads", type=int, metavar="T", help="rollout threads (default: all cores)")


def _simulate_run(args: argparse.Namespace) -> int:
    from engine.sim import SimConfig
    from engine.sim_bench import FALLING_SHARE, bench_simulate

    r = bench_simulate(args.episodes, args.repeats, SimConfig(timestep_s=args.timestep, threads=args.threads))
    if args.json:
        print(json.dumps(r.to_json()))
        return 0
    print(f"simulate: {r.episodes} KHR-2HV episodes ({FALLING_SHARE:.0%} built to fall; {r.fell} fell), "
          f"dt {r.timestep_s * 1000:g} ms, {r.threads} threads")
    print(f"  time_to_fall_batch   {r.steps_per_s:10,.0f} steps/s  ({r.steps:,} steps in {r.seconds:.2f} s, "
          f"{r.episodes_per_s:.1f} episodes/s)")
    print(f"  raw rollout baseline {r.baseline_steps_per_s:10,.0f} steps/s  (constant ctrl, no early stop)")
    print(f"  ratio {r.ratio:.3f}")
    return 0


# ---------------------------------------------------------------------------------------------- ga
def _ga_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--generations", type=int, default=2000, metavar="N", help="generations per run (default 2000)")
    p.add_argument("--repeats", type=int, default=3, metavar="R", help="rounds; the best of each side is reported")
    p.add_argument("--seed", type=int, default=0)


def _ga_run(args: argparse.Namespace) -> int:
    from engine.bench_ga import bench_ga

    r = bench_ga(generations=args.generations, repeats=args.repeats, seed=args.seed)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"ga: the stable experiment's similarity GA, population {r['population']}, {r['generations']} generations")
    print(f"  imitate Evolution    {r['gens_per_s']:10,.0f} generations/s")
    print(f"  bare numpy GA        {r['baseline_gens_per_s']:10,.0f} generations/s  (same operators, same problem)")
    print(f"  ratio {r['ratio']:.3f}")
    return 0


BENCHES: dict[str, Bench] = {
    "ga": Bench("the similarity GA (imitate's Evolution) against a bare vectorized numpy GA", _ga_args, _ga_run),
    "simulate": Bench("the simulator's batch path (time to fall, early stop) against raw MuJoCo rollout",
                      _simulate_args, _simulate_run),
}
"""The benchmarks by sub-command name."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="benchmarks (each against a baseline measured in the same run)")
    bsub = p.add_subparsers(dest="bench", metavar="BENCH")
    for name, bench in BENCHES.items():
        bp = bsub.add_parser(name, help=bench.help, description=bench.help)
        bench.add_arguments(bp)
        bp.add_argument("--json", action="store_true", help="machine-readable output")
        bp.set_defaults(func=bench.run)
    p.set_defaults(func=lambda args: _no_bench(p))


def _no_bench(p: argparse.ArgumentParser) -> int:
    p.print_help()
    return 2
