"""The store's commit path: one generation committed per transaction, as a worker does.

:meth:`db.Store.commit_generation` (named-column inserts, the ownership check, the record's field check,
the population retention) against, in the same run and on the same kind of file, a baseline that writes the
same rows with plain positional ``INSERT`` statements in one transaction each. Prints commits per second of
both and their ratio; the cost that matters is the ratio times a generation's wall time (a similarity
generation of the stable experiment takes about 1 ms, a simulated one seconds).

    .venv/bin/python bench/bench_store.py [--generations 500] [--population 100] [--json]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from db import GENERATION_FIELDS, Store, encode_array, transaction


def _record(g: int) -> dict[str, object]:
    rec: dict[str, object] = {k: 0.5 for k in GENERATION_FIELDS}
    rec.update(generation=g, phase="similarity", training="a", test_concordance=None, stability=None,
               time_to_fall_s=None)
    return rec


def bench_store(path: Path, generations: int, population: int, genes: int) -> float:
    """Seconds for ``generations`` commits through the store."""
    with Store(path) as s:
        job = s.create_job({"experiment": "bench", "method": "similarity", "generations": generations,
                            "seed": 0},
                           population_every=10)
        s.claim_job("bench")
        rng = np.random.default_rng(0)
        pop, fit = rng.random((population, genes)), rng.random(population)
        state = dict(rng.bit_generator.state)
        t0 = time.perf_counter()
        for g in range(generations):
            s.commit_generation(job, _record(g), pop, fit, state, pop[0], {"weights": [[0.0]]},
                                worker="bench")
        return time.perf_counter() - t0


def bench_baseline(path: Path, generations: int, population: int, genes: int) -> float:
    """Seconds for the same rows written with positional INSERTs, one transaction per generation."""
    with Store(path) as s:
        job = s.create_job({"experiment": "bench", "method": "similarity", "generations": generations,
                            "seed": 0})
        rng = np.random.default_rng(0)
        pop, fit = rng.random((population, genes)), rng.random(population)
        state = json.dumps(rng.bit_generator.state)
        conn = s.conn
        t0 = time.perf_counter()
        for g in range(generations):
            pb, pd, ps = encode_array(pop)
            fb, fd, fs = encode_array(fit)
            gb, gd, gs = encode_array(pop[0])
            rec = _record(g)
            with transaction(conn):
                conn.execute("INSERT INTO generations VALUES (?, "
                             f"{', '.join('?' for _ in GENERATION_FIELDS)}, ?)",
                             (job, *(rec[c] for c in GENERATION_FIELDS), time.time()))
                conn.execute("INSERT INTO populations VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                             (job, g, pb, pd, ps, fb, fd, fs, state))
                if g > 0 and (g - 1) % 10:
                    conn.execute("DELETE FROM populations WHERE job_id = ? AND generation = ?", (job, g - 1))
                conn.execute("INSERT INTO best VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                             (job, g, gb, gd, gs, '{"weights": [[0.0]]}', 0.5, 0.5, None, None))
                conn.execute("UPDATE jobs SET generation = ?, heartbeat_at = ? WHERE id = ?",
                             (g, time.time(), job))
        return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--generations", type=int, default=500)
    ap.add_argument("--population", type=int, default=100)
    ap.add_argument("--genes", type=int, default=16, help="genes per individual (16: the stable experiment)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        base = bench_baseline(Path(d) / "baseline.db", args.generations, args.population, args.genes)
        store = bench_store(Path(d) / "store.db", args.generations, args.population, args.genes)
    out = {"generations": args.generations, "population": args.population, "genes": args.genes,
           "store_commits_per_s": args.generations / store, "baseline_commits_per_s": args.generations / base,
           "store_ms_per_commit": 1000 * store / args.generations,
           "baseline_ms_per_commit": 1000 * base / args.generations, "ratio": base / store}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"store.commit_generation: {out['store_commits_per_s']:.0f} commits/s "
              f"({out['store_ms_per_commit']:.2f} ms)\npositional INSERTs:      "
              f"{out['baseline_commits_per_s']:.0f} commits/s ({out['baseline_ms_per_commit']:.2f} "
              f"ms)\nratio (store / baseline throughput): {out['ratio']:.2f}")


if __name__ == "__main__":
    main()
