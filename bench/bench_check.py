"""Benchmark of ``imitate check`` on corpus motions against one plain rollout of the same motion, in the
same run.

For each motion (library ``NAME:khr2hv``, Kondo's originals): **baseline** one :meth:`Simulator.run` (one
episode: 1 s lead-in reused, the motion, 1 s settle) on an existing simulator; **check** the whole check
without robustness (:func:`engine.check.check_motion` with ``robust=False``) including building the
simulator, as ``imitate check --no-robustness`` does after its imports; **robustness** the perturbation set
alone (:func:`engine.check.robustness`, 12 perturbed simulators, ``threads`` at a time). Wall times are the
best of ``repeats`` interleaved rounds (the machine is shared); CPU time (this process, all threads) beside.

    python -m bench.bench_check [--motions walk_forward,kick_left,punch_left,bow] [--repeats 3] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable
from typing import Any

from engine.check import check_motion, robustness
from engine.sim import Simulator
from motions.io import find_motion

MOTIONS = ("walk_forward", "kick_left", "punch_left", "bow")


def _best(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    wall = cpu = math.inf
    for _ in range(repeats):
        w, c = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = min(wall, time.perf_counter() - w), min(cpu, time.process_time() - c)
    return wall, cpu


def bench_check(motions: tuple[str, ...] = MOTIONS, repeats: int = 3) -> list[dict[str, Any]]:
    """Per motion: wall and CPU seconds of the baseline, the check and the robustness set, and ratios."""
    out = []
    with Simulator("khr2hv") as sim:
        for name in motions:
            m = find_motion(f"{name}:khr2hv")
            q = m.full(sim.spec)
            base = _best(lambda: sim.run(q, m.rate_hz), repeats)  # noqa: B023 - called right here
            check = _best(lambda: check_motion(m, robust=False), repeats)  # noqa: B023
            robust = _best(lambda: robustness(sim, q, m.rate_hz), repeats)  # noqa: B023
            out.append({"motion": name, "baseline_s": base[0], "baseline_cpu_s": base[1],
                        "check_s": check[0], "check_cpu_s": check[1],
                        "robustness_s": robust[0], "robustness_cpu_s": robust[1],
                        "check_ratio": check[0] / base[0], "robustness_ratio": robust[0] / base[0],
                        "robustness_cpu_ratio": robust[1] / base[1],
                        "threads": sim.threads})
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--motions", default=",".join(MOTIONS))
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    rows = bench_check(tuple(args.motions.split(",")), args.repeats)
    if args.json:
        print(json.dumps(rows))
        return 0
    print(f"check: KHR-2HV corpus motions, {rows[0]['threads']} threads, best of {args.repeats}")
    print(f"  {'motion':14} {'1 rollout':>9} {'(cpu)':>7} {'check':>7} {'(cpu)':>7} {'ratio':>6} "
          f"{'robust':>7} {'(cpu)':>7} {'ratio':>6} {'cpu ratio':>9}")
    for r in rows:
        print(f"  {r['motion']:14} {r['baseline_s']:8.3f}s {r['baseline_cpu_s']:6.3f}s {r['check_s']:6.3f}s "
              f"{r['check_cpu_s']:6.3f}s {r['check_ratio']:6.1f} {r['robustness_s']:6.3f}s "
              f"{r['robustness_cpu_s']:6.3f}s {r['robustness_ratio']:6.1f} {r['robustness_cpu_ratio']:9.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
