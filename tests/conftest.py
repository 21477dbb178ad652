"""Shared test fixtures: paths to the real data and a small synthetic teacher/student motion source."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pytest

import robots
from motions.motion import Motion

if TYPE_CHECKING:
    from engine.evolution import Evolution
    from engine.jobspec import JobSpec

ROOT = Path(__file__).resolve().parent.parent
SHARED = Path(os.environ.get("IMITATE_SHARED", ROOT.parent / "shared"))
KONDO_DIR = SHARED / "data" / "kondo-rcb"

def _forget_robots_and_cache() -> None:
    from motions import retarget_cache

    robots.load.cache_clear()
    retarget_cache._MEMORY.clear()
    retarget_cache._WARNED.clear()


@pytest.fixture
def data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A fresh user data folder (``IMITATE_DATA_DIR``: added robots, the retarget cache, the motion library)
    for one test, with no ``IMITATE_ROBOT_PATH``; the robot table and the in-memory retarget cache are
    forgotten before and after."""
    monkeypatch.setenv("IMITATE_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.delenv("IMITATE_ROBOT_PATH", raising=False)
    _forget_robots_and_cache()
    yield tmp_path / "data"
    _forget_robots_and_cache()


ARM_T = ("larm_joint_1", "larm_joint_2", "rarm_joint_1", "rarm_joint_2")
ARM_S = ("Left_Shoulder", "Left_Arm1", "Right_Shoulder", "Right_Arm1")


def arm_job(**kw: Any) -> JobSpec:
    """A custom similarity job on the four shoulder joints (:data:`ARM_T` -> :data:`ARM_S`), train ``a``,
    test ``b`` (motions of :func:`synthetic_source`), seed 7; ``kw`` overrides any field."""
    from engine.jobspec import JobSpec

    base: dict[str, Any] = dict(experiment="custom", method="similarity", train=("a",), test=("b",),
                                teacher_joints=ARM_T, student_joints=ARM_S, seed=7)
    base.update(kw)
    return JobSpec(**base)


def advance_until(evo: Evolution, state: Any = None, stop_at: int | None = None) -> Any:
    """Advance ``evo`` from ``state`` (its initial state when None) to its end or to generation
    ``stop_at``."""
    if state is None:
        state, _ = evo.initial()
    while not evo.done(state) and (stop_at is None or state.generation < stop_at):
        state, _ = evo.advance(state)
    return state


def synthetic_source(name: str, robot: str) -> Motion:
    """Smooth 5 s / 80-frame arm motions; the student's is a non-linear image of the teacher's."""
    t = np.arange(80) / 16.0
    env = np.sin(np.pi * t / 5.0)[:, None]
    ph = {"a": 0.0, "b": 1.0, "c": 2.0}[name]
    if robot == "hoap2":
        spec = robots.load("hoap2")
        base = spec.home_rad[spec.indices(ARM_T)]
        a = base + 0.6 * env * np.stack(
            [-np.sin(t + ph), np.sin(2 * t + ph) ** 2, -np.sin(t + ph), -np.sin(2 * t) ** 2], axis=1)
        return Motion("hoap2", ARM_T, 16.0, a, name=name)
    spec = robots.load("khr2hv")
    idx = spec.indices(ARM_S)
    teacher = synthetic_source(name, "hoap2")
    tspec = robots.load("hoap2")
    d = teacher.angles_rad - tspec.home_rad[tspec.indices(ARM_T)]
    mix = np.array([[-0.9, 0.2, 0.0, 0.0], [0.1, 1.0, 0.0, 0.0], [0.0, 0.0, 0.9, -0.2],
                    [0.0, 0.0, 0.1, -1.0]])
    a = d @ mix.T + 0.08 * np.sin(3 * t)[:, None] * env  # a little the teacher cannot explain linearly
    return Motion("khr2hv", ARM_S, 16.0, np.clip(a, spec.lower_rad[idx], spec.upper_rad[idx]), name=name)


@pytest.fixture
def synth_source():
    return synthetic_source


@pytest.fixture
def kondo_dir() -> Path:
    if not KONDO_DIR.is_dir():
        pytest.fail(f"the real Kondo files are expected at {KONDO_DIR} (set IMITATE_SHARED)")
    return KONDO_DIR
