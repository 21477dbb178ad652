"""Benchmark of the support margin from the GA's rollouts: :meth:`Simulator.time_to_fall_batch` with
``margins=True`` against the same call with ``margins=False``, on the same batch, in the same run.

The batch is :func:`bench.bench_simulate.bench_batch` (KHR-2HV episodes of 4 s at 50 Hz plus the settle,
30 % built to fall). The balance sensors are always compiled in, so the difference is the numpy work of the
margins (hulls of the sole points every 10 ms) and the extra copies. Times are the best of ``repeats``
interleaved rounds (the machine is shared).

    python -m bench.bench_margins [--episodes 100] [--repeats 3] [--threads T] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from bench.bench_simulate import RATE_HZ, bench_batch
from engine.sim import SimConfig, Simulator


def bench_margins(episodes: int = 100, repeats: int = 3, threads: int | None = None) -> dict[str, float]:
    """Best wall times (s) of ``time_to_fall_batch`` without and with margins, and their ratio."""
    with Simulator("khr2hv", SimConfig(threads=threads)) as sim:
        batch = bench_batch(sim.spec, episodes)
        best = {"plain_s": math.inf, "margins_s": math.inf}
        for _ in range(repeats):
            t0 = time.perf_counter()
            plain = sim.time_to_fall_batch(batch, RATE_HZ)
            best["plain_s"] = min(best["plain_s"], time.perf_counter() - t0)
            t0 = time.perf_counter()
            ttf, mins = sim.time_to_fall_batch(batch, RATE_HZ, margins=True)
            best["margins_s"] = min(best["margins_s"], time.perf_counter() - t0)
            if not np.array_equal(plain, ttf):
                raise AssertionError("margins changed the times to fall")
        return {**best, "ratio": best["margins_s"] / best["plain_s"], "episodes": episodes,
                "threads": sim.threads, "min_margin_mm_median": float(np.nanmedian(mins) * 1000)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=100)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    r = bench_margins(args.episodes, args.repeats, args.threads)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"margins: {r['episodes']} KHR-2HV episodes, {r['threads']} threads")
    print(f"  time_to_fall_batch              {r['plain_s']:.3f} s")
    print(f"  time_to_fall_batch margins=True {r['margins_s']:.3f} s")
    print(f"  ratio {r['ratio']:.3f} (1.0 = free)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
