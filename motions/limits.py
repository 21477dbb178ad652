"""What imitate accepts from a file: the bounds of a motion, and helpers every reader shares.

Every reader refuses a file beyond these bounds with a one-line error naming the file (and line), and
:class:`motions.motion.Motion` refuses them too, so no code path builds such a motion. The bounds are far
beyond any real motion (Kondo's longest file, the scenario ``demo_all.RCB``, plays 75 s; Fujitsu's HOAP-2
files are sampled at 1 kHz) and keep one simulation bounded: a 600 s episode is 120 000 physics steps at
5 ms, seconds of one core, where a 14 000 s motion would hold a GA worker for hours per generation.

This module imports nothing heavy (no numpy, no mujoco): the RCB parser uses it.
"""

from __future__ import annotations

import math
import os
import stat
from collections.abc import Callable
from pathlib import Path

MAX_DURATION_S = 600.0
"""Longest motion accepted (s): 8 x Kondo's longest real file."""
MAX_FRAMES = 600_001
"""Most frames accepted: 600 s at 1 kHz, the HOAP-2 CSV's rate (``(frames, 25)`` float64 is 120 MB)."""
MIN_RATE_HZ = 0.01
"""Slowest sample rate accepted (Hz): 100 s between frames (80 frames over 600 s, what a job resamples a
teacher motion to, are 0.13 Hz); a HOAP-2 CSV period of at most 100 000 ms."""
MAX_RATE_HZ = 1_000_000.0
"""Fastest sample rate accepted (Hz): 1 us between frames (a resampled 80-frame copy of Kondo's shortest
file, 0.03 s, is 2.6 kHz)."""
MAX_FILE_BYTES = 128 * 1024 * 1024
"""Largest motion file read (bytes): a 25-joint JSON motion of about 230 000 frames, a HOAP-2 CSV of about
1 M rows; it bounds the memory a crafted file can take."""


def short_repr(value: object, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters: how an error shows a value read from a file (one line,
    escapes visible, bounded whatever the file holds)."""
    try:
        text = repr(value)
    except RecursionError:
        return f"<a {type(value).__name__} nested too deeply to show>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_bounded(path: str | Path, error: Callable[[str], Exception], limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, else ``error(message)`` (the reader's own error
    type, naming the file); never reads more than ``limit + 1`` bytes, whatever the file is, and never waits
    on a FIFO, a terminal or a device (opened without blocking, refused unless it is a regular file)."""
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    with os.fdopen(fd, "rb") as f:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise error(f"is not a regular file but {_kind(mode)}; expected a file")
        data = f.read(limit + 1)
    if len(data) > limit:
        size = f"{limit // (1024 * 1024)} MiB" if limit >= 1024 * 1024 else f"{limit // 1024} KiB"
        raise error(f"larger than the {size} a file of this kind may have")
    return data


def _kind(mode: int) -> str:
    kinds = ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISDIR, "a folder"), (stat.S_ISCHR, "a character device"),
             (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))
    return next((name for test, name in kinds if test(mode)), "another kind of file")


def timing_problem(rate_hz: float, frames: int) -> str | None:
    """What is wrong with a motion of ``frames`` samples at ``rate_hz`` against the bounds above, or ``None``.

    The message says the bound and why, for a reader to prefix with its file and line."""
    if not (math.isfinite(rate_hz) and MIN_RATE_HZ <= rate_hz <= MAX_RATE_HZ):
        return (f"rate_hz must be a sample rate in [{MIN_RATE_HZ:g}, {MAX_RATE_HZ:g}] Hz, got {rate_hz!r}")
    if frames > MAX_FRAMES:
        return f"{frames} frames is more than the {MAX_FRAMES} imitate reads (600 s at 1 kHz)"
    duration_s = (frames - 1) / rate_hz
    if duration_s > MAX_DURATION_S:
        return (f"the motion lasts {duration_s:.6g} s ({frames} frames at {rate_hz:g} Hz), longer than the "
                f"{MAX_DURATION_S:g} s imitate simulates")
    return None
