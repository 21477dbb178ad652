"""A gate for a Dask worker's chunks, so that a test kills a worker while it holds a chunk by construction,
not by timing: installed on the workers with ``client.run(install, folder)``, every chunk a worker starts
writes ``started.<pid>`` into ``folder`` and waits until the test writes ``open`` there, then simulates as
usual. A worker the nanny restarts after a kill is a new process without the gate.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from engine.cluster import episodes

POLL_S = 0.01
"""How often (s) a gated chunk looks for the ``open`` file."""

_original: list[Any] = []


def install(folder: str) -> int:
    """Gate this worker process's chunks on ``folder``; returns the process id."""
    if not _original:
        _original.append(episodes.simulate_chunk)
    real = _original[0]
    gate = Path(folder)

    def gated(robot: str, config: Any, targets_rad: np.ndarray, rate_hz: float) -> np.ndarray:
        (gate / f"started.{os.getpid()}").touch()
        while not (gate / "open").exists():
            time.sleep(POLL_S)
        return real(robot, config, targets_rad, rate_hz)

    episodes.simulate_chunk = gated
    return os.getpid()


def uninstall() -> None:
    """Put this worker's ``simulate_chunk`` back."""
    if _original:
        episodes.simulate_chunk = _original[0]
