"""Benchmark of the CLI's light commands: ``imitate jobs --json`` (the goal: at most 0.25 s on the project's
machine), ``show``, ``logs`` and ``daemon status``, against ``python -c pass`` in the same run.

The TUI's remote source and its daemon-status poll run these commands every few seconds, so what they cost is
mostly the interpreter's start and the imports: they load neither MuJoCo nor numpy nor the engine's heavy
modules (``tests/test_cli_imports.py`` checks it). Each command runs ``--runs`` times as a fresh process,
interleaved with the baseline so that both see the same load; the medians and their ratio are reported.
The database is a temporary one with ``--jobs`` finished similarity jobs (a few generations each, seeded).

    python -m bench.bench_cli [--runs 15] [--jobs 3] [--json]     (= imitate bench cli)
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

GOAL_S = 0.25
"""``imitate jobs --json`` must take at most this long (s) on the project's 2-core machine."""

COMMANDS: tuple[tuple[str, ...], ...] = (
    ("jobs", "--json"),
    ("show", "1", "--json"),
    ("logs", "1", "--json"),
    ("daemon", "status", "--json"),
)
"""The light commands measured (job 1 exists in the benchmark's database)."""


def imitate_command() -> list[str]:
    """The ``imitate`` console script next to this interpreter, else ``python -m cli`` (the same code)."""
    script = Path(sys.executable).with_name("imitate")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "cli"]


def make_db(path: Path, jobs: int) -> None:
    """A database with ``jobs`` finished similarity jobs of the stable experiment (5 generations,
    population 10, seeds 0..jobs-1), run in this process exactly as a daemon worker runs them."""
    from db import Store
    from engine import experiments
    from engine.worker import run_job

    with Store(path) as store:
        for seed in range(jobs):
            spec = experiments.jobs("stable", method="similarity", generations=5, population=10, seed=seed)[0]
            store.create_job(spec.to_json())
            row = store.claim_job("bench-cli")
            assert row is not None
            outcome = run_job(store, int(row["id"]), "bench-cli")
            if outcome.status != "done":
                raise RuntimeError(f"benchmark job {row['id']} ended {outcome.status}")


def _times_s(cmd: list[str], env: dict[str, str]) -> tuple[float, float]:
    """Wall time and CPU time (user + system, the process and the children it waited for) of one run, s.

    On a loaded machine the wall time includes waiting for a core; the CPU time is about what the wall time
    of these single-threaded commands is on an idle one."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                       check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {p.returncode}: {p.stderr.strip()}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def bench_cli(runs: int = 15, jobs: int = 3) -> dict[str, Any]:
    """Median wall and CPU time (s) of each light command and of ``python -c pass`` over ``runs`` interleaved
    runs."""
    if runs < 1 or jobs < 1:
        raise ValueError(f"runs and jobs must be >= 1, got {runs}, {jobs}")
    with tempfile.TemporaryDirectory(prefix="imitate-bench-cli-") as tmp:
        db = Path(tmp) / "bench.db"
        make_db(db, jobs)
        env = {**os.environ, "IMITATE_DB": str(db)}
        env.pop("IMITATE_HOST", None)
        base = [sys.executable, "-c", "pass"]
        imitate = imitate_command()
        cmds = {"python -c pass": base, **{"imitate " + " ".join(c): [*imitate, *c] for c in COMMANDS}}
        walls: dict[str, list[float]] = {k: [] for k in cmds}
        cpus: dict[str, list[float]] = {k: [] for k in cmds}
        for _ in range(runs):
            for k, cmd in cmds.items():
                wall, cpu = _times_s(cmd, env)
                walls[k].append(wall)
                cpus[k].append(cpu)
    med = {k: statistics.median(v) for k, v in walls.items()}
    med_cpu = {k: statistics.median(v) for k, v in cpus.items()}
    baseline = med.pop("python -c pass")
    baseline_cpu = med_cpu.pop("python -c pass")
    jobs_s = med["imitate jobs --json"]
    return {
        "runs": runs,
        "jobs": jobs,
        "baseline_s": baseline,
        "baseline_cpu_s": baseline_cpu,
        "commands": {k: {"median_s": v, "ratio": v / baseline, "cpu_s": med_cpu[k]} for k, v in med.items()},
        "jobs_json_s": jobs_s,
        "jobs_json_cpu_s": med_cpu["imitate jobs --json"],
        "ratio": jobs_s / baseline,
        "goal_s": GOAL_S,
        "goal_met": jobs_s <= GOAL_S,
        "load_average_1min": os.getloadavg()[0],
    }


def run(args: argparse.Namespace) -> int:
    """Run :func:`bench_cli` with the parsed options and print its report (JSON with ``--json``)."""
    r = bench_cli(runs=args.runs, jobs=args.jobs)
    if args.json:
        print(json.dumps(r))
        return 0
    print(f"cli: light commands as fresh processes, median of {r['runs']} interleaved runs, {r['jobs']} jobs "
          "in the database")
    print(f"  {'':<32} {'wall':>9}  {'ratio':>11}  {'cpu':>9}")
    print(f"  {'python -c pass (baseline)':<32} {r['baseline_s']:7.3f} s  {'':>11}  "
          f"{r['baseline_cpu_s']:7.3f} s")
    for name, c in r["commands"].items():
        print(f"  {name:<32} {c['median_s']:7.3f} s  ratio {c['ratio']:5.2f}  {c['cpu_s']:7.3f} s")
    print(f"  ratio {r['ratio']:.3f} (imitate jobs --json / python -c pass); goal <= {r['goal_s']:g} s: "
          f"{'met' if r['goal_met'] else 'NOT met'} ({r['jobs_json_s']:.3f} s wall, "
          f"{r['jobs_json_cpu_s']:.3f} s cpu; load average {r['load_average_1min']:.2f} — on a loaded "
          "machine the cpu time is about what the wall time is on an idle one)")
    return 0


if __name__ == "__main__":
    from bench import main

    sys.exit(main("cli"))
