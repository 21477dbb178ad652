"""``imitate run``: the paper's experiments from the CLI, stored, reported and reproducible."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

from db import Store
from motions.matrix import ConversionMatrix

SMALL = ["--generations", "20", "--population", "12", "--stability-generations", "2"]


def _run(tmp: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "cli", "run", *args, "--db", str(tmp / "r.db"),
                           "--out", str(tmp / "out"), "--json"], capture_output=True, text=True, timeout=600)


def test_run_stores_reports_and_writes_matrices(tmp_path: Path):
    p = _run(tmp_path, "stable", *SMALL)
    assert p.returncode == 0, p.stderr
    rep = json.loads(p.stdout)
    assert rep["experiment"] == "stable"
    assert [r["method"] for r in rep["runs"]] == ["similarity", "mixed", "separated"]
    for r in rep["runs"]:
        assert {"method", "train_concordance", "test_concordance", "time_to_fall_s", "lsq_concordance",
                "wall_s",
                "matrix_path"} <= set(r)
        assert 0 <= r["train_concordance"] <= 100 and r["train_concordance"] <= r["lsq_concordance"] + 1.0
        m = ConversionMatrix.load(r["matrix_path"])
        assert m.weights.shape == (4, 4) and m.teacher == "hoap2" and m.student == "khr2hv"
    with Store(tmp_path / "r.db", readonly=True) as s:
        jobs = s.jobs()
        assert [j["status"] for j in jobs] == ["done"] * 3
        assert [len(s.generations(j["id"])) for j in jobs] == [20, 20, 22]
        # the mixed run simulated every generation; the separated run only its last two
        assert all(g["stability"] is not None for g in s.generations(jobs[1]["id"]))
        sep = s.generations(jobs[2]["id"])
        assert [g["phase"] for g in sep[-3:]] == ["similarity", "stability", "stability"]


def test_same_seed_same_matrix_other_seed_other(tmp_path: Path):
    a = json.loads(_run(tmp_path, "double", "--method", "similarity", *SMALL, "--seed", "4").stdout)
    b = json.loads(_run(tmp_path, "double", "--method", "similarity", *SMALL, "--seed", "4").stdout)
    c = json.loads(_run(tmp_path, "double", "--method", "similarity", *SMALL, "--seed", "5").stdout)
    w = [[ConversionMatrix.load(r["matrix_path"]).weights for r in x["runs"]] for x in (a, b, c)]
    assert all(np.array_equal(x, y) for x, y in zip(w[0], w[1], strict=True))
    assert not any(np.array_equal(x, y) for x, y in zip(w[0], w[2], strict=True))


def test_bad_input_is_an_error_and_runs_nothing(tmp_path: Path):
    p = _run(tmp_path, "stabel")
    assert p.returncode == 2 and "unknown experiment 'stabel'" in p.stderr and "stable" in p.stderr
    p = _run(tmp_path, "unstable", "--method", "mixed")
    assert p.returncode == 2 and "no mixed run" in p.stderr
    p = _run(tmp_path, "stable", "--population", "1")
    assert p.returncode == 2 and "population" in p.stderr
    assert not (tmp_path / "out").exists()


def test_unstable_separated_keeps_the_kick_standing_where_similarity_falls(tmp_path: Path):
    """The paper's unstable experiment, scaled down: similarity's converted kick falls, separated's stands
    longer, at a small cost in concordance."""
    p = _run(tmp_path, "unstable", "--generations", "200", "--stability-generations", "20", "--population",
             "60")
    assert p.returncode == 0, p.stderr
    runs = {r["method"]: r for r in json.loads(p.stdout)["runs"]}
    sim, sep = runs["similarity"], runs["separated"]
    assert sim["time_to_fall_s"] < sim["test_duration_s"]  # similarity's kick falls
    assert sep["time_to_fall_s"] > sim["time_to_fall_s"] + 0.5
    assert sim["train_concordance"] - 5.0 < sep["train_concordance"] <= sim["train_concordance"] + 0.5
