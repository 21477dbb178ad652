"""Benchmarks: each measures a hot path against a baseline measured in the same run and prints both and their
ratio (absolute figures drift with the machine's load; compare ratios). None of them is a test.

One module per benchmark, ``bench/bench_<name>.py``, each with ``run(args) -> exit code`` and runnable as
``python -m bench.bench_<name>``; the light ones are also ``imitate bench <name>``. :data:`BENCHES` lists them
with their options, which this module defines so that the CLI's parser loads neither numpy nor MuJoCo.
``bench/README.md`` says what each measures against what.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable
from dataclasses import dataclass


@dataclass(frozen=True)
class Bench:
    """One benchmark: its one-line description, its options and the module whose ``run(args)`` runs it."""

    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    module: str

    def run(self, args: argparse.Namespace) -> int:
        """Run the benchmark with the parsed options (printing its report, or JSON with ``--json``)."""
        return int(importlib.import_module(self.module).run(args))


def _simulate_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--episodes", type=int, default=100, metavar="N",
                   help="episodes in the batch (default 100)")
    p.add_argument("--repeats", type=int, default=3, metavar="R",
                   help="interleaved rounds; the best of each side is reported (default 3)")
    p.add_argument("--timestep", type=float, metavar="S",
                   help="physics step in seconds (default: the scene's)")
    p.add_argument("--threads", type=int, metavar="T", help="rollout threads (default: all cores)")


def _ga_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--generations", type=int, default=2000, metavar="N",
                   help="generations per run (default 2000)")
    p.add_argument("--repeats", type=int, default=3, metavar="R",
                   help="rounds; the best of each side is reported")
    p.add_argument("--seed", type=int, default=0)


def _cli_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=int, default=15, metavar="N",
                   help="runs of each command, interleaved; the median is reported (default 15)")
    p.add_argument("--jobs", type=int, default=3, metavar="J",
                   help="finished jobs in the benchmark's database (default 3)")


BENCHES: dict[str, Bench] = {
    "ga": Bench("the similarity GA (imitate's Evolution) against a bare vectorized numpy GA", _ga_args,
                "bench.bench_ga"),
    "simulate": Bench("the simulator's batch path (time to fall, early stop) against raw MuJoCo rollout",
                      _simulate_args, "bench.bench_simulate"),
    "cli": Bench("`imitate jobs --json` (and show, logs, daemon status) against `python -c pass`", _cli_args,
                 "bench.bench_cli"),
}
"""The benchmarks by name (``imitate bench NAME``)."""


def main(name: str, argv: list[str] | None = None) -> int:
    """``python -m bench.bench_<name> [options]``: parse the benchmark's options and run it."""
    bench = BENCHES[name]
    p = argparse.ArgumentParser(prog=f"python -m bench.bench_{name}", description=bench.help)
    bench.add_arguments(p)
    p.add_argument("--json", action="store_true", help="machine-readable output")
    return bench.run(p.parse_args(argv))
