"""Databases for the TUI tests: one filled by real short runs of the stable experiment, and copies of it.

:func:`real_db` runs ``imitate run stable`` three times as subprocesses (the three methods, small enough to
take a few seconds: similarity 30 generations x 20, mixed 8 x 10, separated 20 + 4 x 10) into one database,
once per test process; tests that change a database work on a :func:`copy_db` of it.
"""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import pytest
from textual.widgets import Static

if TYPE_CHECKING:
    from textual.pilot import Pilot

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent
IMITATE = str(BIN / "imitate")
IMITATE_TUI = str(BIN / "imitate-tui")

RUNS: tuple[tuple[str, ...], ...] = (
    ("--method", "similarity", "--generations", "30", "--population", "20"),
    ("--method", "mixed", "--generations", "8", "--population", "10"),
    ("--method", "separated", "--generations", "20", "--stability-generations", "4", "--population", "10"),
)
"""The runs of the stable experiment in the shared database: jobs 1 (similarity), 2 (mixed), 3 (separated)."""

_built: dict[str, Path] = {}


def imitate(*args: str, cwd: Path | None = None, check: bool = True,
            timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run the real ``imitate`` CLI."""
    p = subprocess.run([IMITATE, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout)
    if check and p.returncode != 0:
        raise AssertionError(f"imitate {' '.join(args)} exited {p.returncode}:\n{p.stdout}\n{p.stderr}")
    return p


def imitate_json(*args: str, cwd: Path | None = None) -> Any:
    return json.loads(imitate(*args, "--json", cwd=cwd).stdout)


def real_db(folder: Path) -> Path:
    """The database of the three real stable runs (built in ``folder`` the first time it is asked for)."""
    if "db" not in _built:
        folder.mkdir(parents=True, exist_ok=True)
        db = folder / "stable.db"
        for run in RUNS:
            imitate("run", "stable", *run, "--db", str(db), "--out", str(folder / "matrices"), "--json",
                    cwd=folder)
        _built["db"] = db
    return _built["db"]


def copy_db(src: Path, dst: Path) -> Path:
    """A consistent copy of a (WAL) database through SQLite's backup API."""
    dst.parent.mkdir(parents=True, exist_ok=True)
    with sqlite3.connect(src) as a, sqlite3.connect(dst) as b:
        a.backup(b)
    a.close()
    b.close()
    return dst


# ---------------------------------------------------------------------------------------------- snapshots
T_JOINTS = ("larm_joint_1", "larm_joint_2", "rarm_joint_1", "rarm_joint_2")
S_JOINTS = ("Left_Shoulder", "Left_Arm1", "Right_Shoulder", "Right_Arm1")
EPOCH = 1_800_000_000.0
"""Every timestamp of the snapshot database is fixed relative to this (2027-01-15)."""


def snapshot_db(path: Path) -> Path:
    """A small database with fixed numbers (so screenshots do not change from run to run): the stable
    experiment's three methods done or running, and a queued job of the unstable one. The rows are
    written through the store like a worker writes them; only the timestamps are then pinned."""
    import math

    import numpy as np

    from db import Store

    spec_base = {"experiment": "stable", "train": ["arm_raise_rotate"], "test": ["arm_test_reach"],
                 "stability": ["arm_raise_rotate"], "teacher_joints": list(T_JOINTS),
                 "student_joints": list(S_JOINTS), "frames": 80, "seed": 0, "ga": {"population": 20}}
    runs = (("similarity", 30, 0, 30, 0.97, False), ("mixed", 30, 0, 22, 0.90, True),
            ("separated", 20, 10, 30, 0.94, True))
    with Store(path) as store:
        for k, (method, gens, stab, done, top, sims) in enumerate(runs):
            spec = {**spec_base, "method": method, "label": method, "generations": gens,
                    "stability_generations": stab or 50}
            job = store.create_job(spec, status="running", worker="daemon:snapshot:1")
            for g in range(done):
                rise = 1 - math.exp(-(g + 1) / (5 + 2 * k))
                train = 100 * top * rise
                test = train * (0.82 + 0.04 * k)
                ttf = (2.0 + 3.9 * rise) if sims else None
                weights = np.array([[math.cos(0.7 * (s + 1) * (t + 1 + k) + g / 40) for t in range(4)]
                                    for s in range(4)]) * (1 + 0.3 * (np.eye(4) - 0.2))
                record = {"generation": g,
                          "phase": "stability" if method == "separated" and g >= gens else method,
                          "training": "arm_raise_rotate", "best_fitness": 1 / (0.01 + (1 - rise) ** 2),
                          "mean_fitness": 0.6 / (0.01 + (1 - rise) ** 2), "std_fitness": 4.0 * rise,
                          "min_fitness": 0.1 / (0.01 + (1 - rise) ** 2), "train_concordance": train,
                          "test_concordance": test, "best_sse": (1 - rise) ** 2, "stability": None,
                          "time_to_fall_s": ttf, "wall_s": 0.25 + 1.5 * sims}
                matrix = {"format": "imitate-conversion-matrix", "version": 1,
                          "teacher": {"robot": "hoap2", "joints": list(T_JOINTS)},
                          "student": {"robot": "khr2hv", "joints": list(S_JOINTS)}, "relative_to_home": True,
                          "weights": weights.tolist(), "bias_rad": None, "meta": {"generation": g}}
                store.commit_generation(job, record, np.zeros((2, 16)), np.zeros(2), {"state": 0},
                                        weights.ravel(), matrix, worker="daemon:snapshot:1")
            if done == gens + (stab if method == "separated" else 0):
                store.finish_job(job, {"matrix": matrix, "train_concordance": train, "test_concordance": test,
                                       "test_time_to_fall_s": ttf if ttf is not None else 5.94,
                                       "test_duration_s": 5.94})
        store.create_job({**spec_base, "experiment": "unstable", "method": "separated", "label": "separated",
                          "train": ["knee_bend_twist"], "test": ["kick"], "generations": 500,
                          "stability_generations": 50})
        with store.conn:
            store.conn.execute("UPDATE jobs SET created_at = ? + id, started_at = ? + id, heartbeat_at = ? + "
                               "60, finished_at = CASE WHEN finished_at IS NULL THEN NULL ELSE ? + 100 + id "
                               "END",
                               (EPOCH, EPOCH, EPOCH, EPOCH))
            store.conn.execute("UPDATE events SET at = ? + id", (EPOCH,))
            store.conn.execute("UPDATE generations SET committed_at = ? + generation", (EPOCH,))
    return path


def add_pair_job(path: Path, teacher: str = "khr2hv", student: str = "hoap2") -> int:
    """Add to a database a done job of another pair than the paper's (default KHR-2HV → HOAP-2, the arms:
    S_JOINTS → T_JOINTS) with three generations, whose result's matrix differs from its last best one's (so a
    reader that shows the best instead of the result is caught). Returns the job's id."""
    import numpy as np

    from db import Store

    tj, sj = (S_JOINTS, T_JOINTS) if (teacher, student) == ("khr2hv", "hoap2") else (T_JOINTS, S_JOINTS)
    spec = {"experiment": "pairs", "method": "similarity", "label": "similarity", "teacher": teacher,
            "student": student, "train": ["arm_raise_rotate"], "test": ["arm_test_reach"],
            "teacher_joints": list(tj), "student_joints": list(sj), "frames": 80, "seed": 0, "generations": 3,
            "ga": {"population": 20}}

    def matrix(w: np.ndarray, g: int) -> dict[str, Any]:
        return {"format": "imitate-conversion-matrix", "version": 1,
                "teacher": {"robot": teacher, "joints": list(tj)},
                "student": {"robot": student, "joints": list(sj)},
                "relative_to_home": True, "weights": w.tolist(), "bias_rad": None, "meta": {"generation": g}}

    with Store(path) as store:
        job = store.create_job(spec, status="running", worker="daemon:snapshot:1")
        for g in range(3):
            w = np.eye(4) * (0.5 + 0.2 * g) - 0.1 * g
            record = {"generation": g, "phase": "similarity", "training": "arm_raise_rotate",
                      "best_fitness": 1.0 + g, "mean_fitness": 0.5, "std_fitness": 0.1, "min_fitness": 0.1,
                      "train_concordance": 50.0 + g, "test_concordance": 40.0 + g, "best_sse": 0.1,
                      "stability": None, "time_to_fall_s": None, "wall_s": 0.2}
            store.commit_generation(job, record, np.zeros((2, 16)), np.zeros(2), {"state": 0}, w.ravel(),
                                    matrix(w, g), worker="daemon:snapshot:1")
        store.finish_job(job, {"matrix": matrix(np.eye(4) * 0.9, 2), "train_concordance": 52.0,
                               "test_concordance": 42.0})
    return job


async def until(pilot: Pilot[Any], cond: Callable[[], object], what: str, timeout_s: float = 20.0) -> None:
    """Let the app run until ``cond()`` holds (workers read in threads, so poll; an exception counts as not
    yet: the widget may not be mounted); on a timeout the failure shows the screen."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        try:
            if cond():
                return
        except Exception:  # the widget may not be mounted yet
            pass
        await pilot.pause(0.05)
    app = pilot.app
    texts = [str(w.render()) for w in app.screen.query(Static) if w.id]
    pytest.fail(f"timed out after {timeout_s:.0f} s waiting for {what}; screen {app.screen!r} says: {texts}")
