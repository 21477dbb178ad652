"""``python bench/bench_retarget_cache.py [--robot NAME] [--motions N] [--json]``: what a corpus job pays for
the retargeted motions of a robot the library has no files for (:mod:`motions.retarget_cache`).

For each corpus motion, in a fresh temporary data folder: the cold cost (retarget from Kondo's KHR-2HV file
and write the cache file), then the warm cost in a cleared process memory (compute the content key, read the
cached file back), against the baseline of reading the library's own file of the same motion with
:func:`motions.formats.read_json` in the same run. ``--robot`` defaults to ``hoap2`` (retargeted directly, the
library build's method, so it runs with the built-in robots only); give an added robot's name (e.g.
``robotis_op3`` after ``imitate robots add``) to measure it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any


def measure(robot: str, motions: int) -> dict[str, Any]:
    """Cold (retarget + write) and warm (key + read) seconds per corpus motion, and the library-file read."""
    from motions import corpus, formats, library, retarget_cache

    names = corpus.names()[:motions]
    rows: list[dict[str, Any]] = []
    for name in names:
        retarget_cache._MEMORY.clear()
        t0 = time.perf_counter()
        m = retarget_cache.retargeted(name, robot)
        cold = time.perf_counter() - t0
        retarget_cache._MEMORY.clear()
        t0 = time.perf_counter()
        retarget_cache.retargeted(name, robot)
        warm = time.perf_counter() - t0
        t0 = time.perf_counter()
        formats.read_json(library.path(name, "khr2hv"))
        base = time.perf_counter() - t0
        rows.append({"motion": name, "frames": m.frames, "cold_s": cold, "warm_s": warm,
                     "library_read_s": base})
    cold_total = sum(r["cold_s"] for r in rows)
    warm_total = sum(r["warm_s"] for r in rows)
    base_total = sum(r["library_read_s"] for r in rows)
    frames = sum(r["frames"] for r in rows)
    return {"robot": robot, "motions": rows, "cold_total_s": cold_total, "warm_total_s": warm_total,
            "library_read_total_s": base_total, "cold_s_per_motion": cold_total / len(rows),
            "cold_s_per_frame": cold_total / frames, "warm_over_library_read": warm_total / base_total}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robot", default="hoap2", help="the robot to retarget the corpus onto (default hoap2)")
    ap.add_argument("--motions", type=int, default=14, help="the first N corpus motions (default all 14)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        robots_dir = Path(os.environ.get("IMITATE_DATA_DIR", "")) / "robots"
        if os.environ.get("IMITATE_DATA_DIR") and robots_dir.is_dir():  # keep the added robots visible
            os.environ["IMITATE_ROBOT_PATH"] = os.pathsep.join(
                p for p in (os.environ.get("IMITATE_ROBOT_PATH"), str(robots_dir)) if p)
        os.environ["IMITATE_DATA_DIR"] = tmp  # a cold cache
        r = measure(args.robot, args.motions)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    print(f"retargeted corpus onto {r['robot']}: {len(r['motions'])} motions")
    for m in r["motions"]:
        print(f"  {m['motion']:16s} {m['frames']:3d} frames  cold {m['cold_s']:6.2f} s  warm "
              f"{m['warm_s'] * 1000:7.1f} ms  library file {m['library_read_s'] * 1000:6.1f} ms")
    print(f"cold: {r['cold_total_s']:.1f} s in all, {r['cold_s_per_motion']:.2f} s per motion, "
          f"{r['cold_s_per_frame'] * 1000:.0f} ms per frame")
    print(f"warm: {r['warm_total_s'] * 1000:.0f} ms in all; ratio warm / reading the library's files "
          f"{r['warm_over_library_read']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
