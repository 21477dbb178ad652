"""Stability throughput through a Dask LocalCluster against the local threaded simulator, in the same run.

``python bench/bench_cluster.py [--episodes 100] [--repeats 2] [--json]``

**Ours**: :class:`engine.cluster.episodes.ClusterSimulator` (what a daemon started with ``--cluster`` uses) at
the daemon's chunk size (:data:`engine.cluster.CHUNK_EPISODES`), through a ``LocalCluster`` on 127.0.0.1 of
2 worker processes, and of 1, each with one thread; the batch is one generation of ``--episodes`` KHR-2HV
episodes (bench.bench_simulate's: 4 s at 50 Hz plus the 1 s settle, 30 % falling at about 0.85 s) at the
paper's dt of 5 ms.

**Baselines**: :meth:`engine.sim.Simulator.time_to_fall_batch` on the same batch in this process, with 2
threads (against the 2-worker cluster: the goal is a ratio >= 0.9) and with 1 (against the 1-worker cluster:
the cost of going through Dask per worker).

Rates are the best of ``repeats`` interleaved rounds (the machine is shared; best-of is the least noisy).
Every round checks that the cluster's times equal the local ones exactly. From the measured per-episode time
and per-generation overhead the benchmark prints the modelled speed-up of W workers for one generation.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

import numpy as np

import robots
from bench.bench_simulate import RATE_HZ, bench_batch
from engine.cluster import CHUNK_EPISODES, connect
from engine.cluster.episodes import ClusterSimulator, chunk_bounds
from engine.sim import SimConfig, Simulator

TIMESTEP_S = 0.005


def _rate(fn: Any, episodes: int) -> tuple[float, np.ndarray]:
    t0 = time.perf_counter()
    out = fn()
    return episodes / (time.perf_counter() - t0), out


def model_speedup(workers: int, episodes: int, t_episode_s: float, overhead_s: float) -> float:
    """Modelled speed-up of ``workers`` one-thread workers over one, for one generation of ``episodes``: the
    chunks of :func:`chunk_bounds` run in ``ceil(chunks / workers)`` waves, plus a fixed overhead."""
    def gen_s(w: int) -> float:
        b = chunk_bounds(episodes, CHUNK_EPISODES, w)
        waves = math.ceil(len(b) / w)
        return waves * max(hi - lo for lo, hi in b) * t_episode_s + overhead_s
    return gen_s(1) / gen_s(workers)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--episodes", type=int, default=100,
                   help="episodes per generation (default 100: a population)")
    p.add_argument("--repeats", type=int, default=2,
                   help="interleaved rounds; the best is reported (default 2)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    from distributed import LocalCluster

    spec = robots.load("khr2hv")
    batch = bench_batch(spec, args.episodes)
    cfg = SimConfig(timestep_s=TIMESTEP_S)
    best: dict[str, float] = {}
    with Simulator("khr2hv", SimConfig(timestep_s=TIMESTEP_S, threads=2)) as local2, \
            Simulator("khr2hv", SimConfig(timestep_s=TIMESTEP_S, threads=1)) as local1:
        expected = local2.time_to_fall_batch(batch[:2], RATE_HZ)  # warm-up
        clusters = {}
        try:
            for n in (1, 2):
                lc = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, worker_dashboard_address=None)
                client = connect(lc.scheduler_address)
                sim = ClusterSimulator(client, "khr2hv", cfg)
                sim.time_to_fall_batch(batch[: 2 * n], RATE_HZ)  # every worker builds its simulator
                clusters[n] = (lc, client, sim)
            for _ in range(args.repeats):
                for name, fn in (("local_2_threads", lambda: local2.time_to_fall_batch(batch, RATE_HZ)),
                                 ("cluster_2_workers",
                                  lambda: clusters[2][2].time_to_fall_batch(batch, RATE_HZ)),
                                 ("local_1_thread", lambda: local1.time_to_fall_batch(batch, RATE_HZ)),
                                 ("cluster_1_worker",
                                  lambda: clusters[1][2].time_to_fall_batch(batch, RATE_HZ))):
                    rate, times = _rate(fn, args.episodes)
                    if name == "local_2_threads":
                        expected = times
                    elif not np.array_equal(times, expected):
                        print(f"{name}: times differ from the local simulator's", file=sys.stderr)
                        return 1
                    best[name] = max(best.get(name, 0.0), rate)
        finally:
            for lc, client, sim in clusters.values():
                sim.close()
                client.close()
                lc.close()
    t_ep = 1.0 / best["local_1_thread"]
    overhead = max(0.0, args.episodes / best["cluster_1_worker"] - args.episodes * t_ep)
    out: dict[str, Any] = {
        "episodes": args.episodes, "chunk_episodes": CHUNK_EPISODES, "timestep_s": TIMESTEP_S,
        "chunks_2_workers": len(chunk_bounds(args.episodes, CHUNK_EPISODES, 2)),
        "episodes_per_s": best,
        "ratio_cluster2_vs_local2": best["cluster_2_workers"] / best["local_2_threads"],
        "ratio_cluster1_vs_local1": best["cluster_1_worker"] / best["local_1_thread"],
        "speedup_2_workers_vs_1": best["cluster_2_workers"] / best["cluster_1_worker"],
        "episode_s_one_core": t_ep,
        "overhead_s_per_generation": overhead,
        "modelled_speedup": {str(w): model_speedup(w, args.episodes, t_ep, overhead) for w in (1, 2, 4, 8, 13,
                                                                                               16)},
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"{args.episodes} episodes per generation, chunks of <= {CHUNK_EPISODES} "
          f"({out['chunks_2_workers']} tasks with 2 workers), dt {TIMESTEP_S * 1000:g} ms; best of "
          f"{args.repeats}")
    for name, rate in best.items():
        print(f"  {name:18s} {rate:8.2f} episodes/s")
    print(f"ratio cluster (2 workers) / local (2 threads): {out['ratio_cluster2_vs_local2']:.3f}  (goal >= "
          "0.9)")
    print(f"ratio cluster (1 worker) / local (1 thread):   {out['ratio_cluster1_vs_local1']:.3f}")
    print(f"speed-up 2 workers / 1 worker:                 {out['speedup_2_workers_vs_1']:.3f}")
    print(f"one episode {t_ep * 1000:.0f} ms of one core; Dask overhead {overhead * 1000:.0f} ms per "
          "generation")
    print("modelled speed-up of W workers for one generation: "
          + ", ".join(f"{w}: {s:.2f}" for w, s in out["modelled_speedup"].items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
