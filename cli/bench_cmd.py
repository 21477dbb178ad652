"""``imitate bench <name>``: the benchmarks of ``bench/`` (each against a baseline measured in the same run).

A thin command: the benchmarks, their options and their reports live in :mod:`bench`.
"""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    from bench import BENCHES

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
