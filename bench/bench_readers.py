"""``python bench/bench_readers.py [--frames 10000,100000] [--json]``: how the JSON motion reader scales.

For each size, a 25-joint HOAP-2 motion is written as imitate JSON and read back with
:func:`motions.formats.read_json`; the baseline is plain ``json.loads`` of the same text in the same run (the
least any JSON reader does). A linear reader keeps the ratio about constant as the frames grow; the old one
(it counted lines from the start of the text for every frame) took 350 s for 10 000 frames where this one
takes 4 s, both on the loaded 2-core machine in one run.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np


def measure(frames: int, folder: Path) -> dict[str, float]:
    """Seconds to read ``frames`` frames with imitate's reader and with ``json.loads``, and their ratio."""
    import robots
    from motions import formats
    from motions.motion import Motion

    spec = robots.load("hoap2")
    rng = np.random.default_rng(0)
    motion = Motion("hoap2", spec.joint_names, 1000.0, rng.uniform(-0.1, 0.1, (frames, spec.dof)))
    path = formats.write_json(motion, folder / f"{frames}.json")
    text = path.read_text()
    t0 = time.perf_counter()
    json.loads(text)
    base_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    formats.read_json(path)
    read_s = time.perf_counter() - t0
    return {"frames": frames, "bytes": len(text), "json_loads_s": base_s, "read_json_s": read_s,
            "ratio": read_s / base_s}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", default="10000,100000", help="comma-separated frame counts")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        rows = [measure(int(n), Path(d)) for n in args.frames.split(",")]
    if args.json:
        print(json.dumps(rows))
        return 0
    for r in rows:
        print(f"{r['frames']:>8} frames ({r['bytes'] / 1e6:.1f} MB): read_json {r['read_json_s']:.2f} s, "
              f"json.loads {r['json_loads_s']:.2f} s, ratio {r['ratio']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
