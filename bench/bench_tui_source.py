"""What the TUI's local source pays for a connection per read: ``python bench/bench_tui_source.py [--reads
N]``.

It reads the jobs table of a small database (4 jobs, 82 generations: the snapshot tests' database) N times
through :class:`tui.data.LocalSource` (a read-only connection opened and closed per read, in the reading
thread) and, as the baseline in the same run, through one persistent read-only store and the same
:func:`db.views.read_jobs` (what the source did before, sharing one connection between threads). Prints
both (ms per read) and the ratio.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from tui_support import snapshot_db

from db import Store, views
from tui.data import LocalSource


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--reads", type=int, default=300)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        db = snapshot_db(Path(tmp) / "bench.db")
        source = LocalSource(db)
        source.jobs()
        t0 = time.perf_counter()
        for _ in range(args.reads):
            source.jobs()
        per_read = (time.perf_counter() - t0) / args.reads
        with Store(db, readonly=True) as store:
            views.read_jobs(store)
            t0 = time.perf_counter()
            for _ in range(args.reads):
                views.read_jobs(store)
            shared = (time.perf_counter() - t0) / args.reads
    out = {"reads": args.reads, "per_read_connection_ms": 1000 * per_read, "one_connection_ms": 1000 * shared,
           "ratio": per_read / shared}
    if args.json:
        print(json.dumps(out))
    else:
        print(f"LocalSource.jobs(), a connection per read: {out['per_read_connection_ms']:.2f} ms per read")
        print(f"one shared connection (baseline):         {out['one_connection_ms']:.2f} ms per read")
        print(f"ratio {out['ratio']:.2f} ({args.reads} reads; the TUI polls once a second)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
