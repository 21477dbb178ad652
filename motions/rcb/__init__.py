"""HeartToHeart ``.RCB`` files of the KHR-2HV: read, play back into a :class:`Motion`, write.

The package: :mod:`motions.rcb.format` parses and writes the file's sections, :mod:`motions.rcb.player`
plays them (order and timing), :mod:`motions.rcb.export` turns a trajectory into a file; this module is the
front door (import from ``motions.rcb``; ``export`` loads the robot model, so it is imported on its own).

- :func:`read_rcb` / :func:`parse_rcb` → :class:`RcbFile` (typed sections; see :mod:`motions.rcb.format`);
  :func:`write_rcb` gives back the same bytes for every file read.
- :func:`load_trajectory` plays a file under a :class:`Timing` model (:mod:`motions.rcb.player`) and samples
  the joint targets at a fixed rate into a ``khr2hv`` :class:`Motion` in radians.
- ``export_rcb`` (:mod:`motions.rcb.export`) writes a KHR-2HV trajectory as an RCB file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path

import numpy as np

from motions.channels import KHR2HV_JOINTS, khr2hv_joint_names
from motions.limits import MAX_DURATION_S, MAX_RATE_HZ, MIN_RATE_HZ, timing_problem
from motions.motion import Motion
from motions.rcb.format import (
    FILE_MOTION,
    FILE_SCENARIO,
    ITEM_BRANCH,
    ITEM_COMMAND,
    ITEM_POSE,
    ITEM_SCENARIO,
    RcbFile,
    RcbFormatError,
    RcbHeader,
    RcbItem,
    RcbLayout,
    RcbLink,
    format_rcb,
    parse_rcb,
    read_rcb,
    write_rcb,
)
from motions.rcb.player import (
    STRICT,
    Conditions,
    Playback,
    Step,
    Timing,
    kondo_slots,
    play,
    playback_order,
    speed_rate_deg_s,
)

__all__ = [
    "FILE_MOTION",
    "FILE_SCENARIO",
    "ITEM_BRANCH",
    "ITEM_COMMAND",
    "ITEM_POSE",
    "ITEM_SCENARIO",
    "STRICT",
    "Conditions",
    "Playback",
    "RcbFile",
    "RcbFormatError",
    "RcbHeader",
    "RcbItem",
    "RcbLayout",
    "RcbLink",
    "Step",
    "Timing",
    "format_rcb",
    "kondo_slots",
    "load_trajectory",
    "parse_rcb",
    "play",
    "playback_order",
    "playback_to_motion",
    "read_rcb",
    "speed_rate_deg_s",
    "write_rcb",
]


def playback_to_motion(pb: Playback, rate_hz: float = 100.0, name: str = "", provenance: str = "",
                       meta: Mapping[str, object] | None = None) -> Motion:
    """Sample a :class:`Playback` at ``rate_hz`` into a ``khr2hv`` motion (all 17 joints, model order,
    rad)."""
    deg = pb.sample(rate_hz)  # (frames, 17) in KHR2HV_JOINTS order
    names = khr2hv_joint_names()
    cols = [KHR2HV_JOINTS.index(j) for j in names if j in KHR2HV_JOINTS]
    names = tuple(j for j in names if j in KHR2HV_JOINTS)
    return Motion(robot="khr2hv", joint_names=names, rate_hz=float(rate_hz),
                  angles_rad=np.radians(deg[:, cols]),
                  name=name, provenance=provenance, meta=dict(meta or {}))


def load_trajectory(rcb: str | Path | RcbFile, rate_hz: float = 100.0, timing: Timing = STRICT,
                    conditions: Conditions | None = None,
                    slots: Mapping[int, RcbFile] | None = None) -> Motion:
    """Play an RCB file and sample its joint targets into a KHR-2HV :class:`Motion`.

    Args:
        rcb: a path or a parsed :class:`RcbFile`.
        rate_hz: sample rate of the result; frame 0 is HomePos (0 rad on every joint) at t = 0, the last
            frame is the end of the last item's hold.
        timing: the timing model (default: strict, see :mod:`motions.rcb.player`).
        conditions: ``None`` plays the default path (every condition false); see :class:`Conditions`.
        slots: motions by slot for a scenario file (default: Kondo's files beside it).

    Bounds: a file that plays longer than :data:`~motions.limits.MAX_DURATION_S` (600 s) is refused, and so
    is a ``rate_hz`` outside the limits of :func:`motions.limits.timing_problem`.

    Returns:
        a motion of robot ``"khr2hv"`` over all 17 joints in radians; ``meta`` holds the playback order
        (``"playback"``, item indices), the end time of each move (``"keyframe_times_s"``), the item
        targets in degrees (``"keyframes_deg"``, ``(poses, 17)`` in ``joint_names`` order), the timing
        model and the file's motion name.
    """
    f = rcb if isinstance(rcb, RcbFile) else read_rcb(rcb)
    where = f.source or "RCB file"
    if not (math.isfinite(rate_hz) and MIN_RATE_HZ <= rate_hz <= MAX_RATE_HZ):
        raise ValueError(f"{where}: rate_hz must be in [{MIN_RATE_HZ:g}, {MAX_RATE_HZ:g}] Hz, got "
                         f"{rate_hz!r}")
    pb = play(f, timing, conditions, slots)
    if not pb.steps:
        raise ValueError(f"{where}: nothing to play (no items)")
    if not pb.duration_s <= MAX_DURATION_S:  # also NaN (a --stretch of nan)
        raise RcbFormatError(where, 0,
                             f"plays {pb.duration_s:.6g} s, longer than the {MAX_DURATION_S:g} s imitate "
                                       f"simulates (Kondo's longest file plays 75 s)")
    problem = timing_problem(rate_hz, round(pb.duration_s * rate_hz) + 1)
    if problem:
        raise ValueError(f"{where}: sampled at {rate_hz:g} Hz: {problem}")
    stem = Path(f.source).stem if f.source and not f.source.startswith("<") else (f.header.name or "rcb")
    names = khr2hv_joint_names()
    cols = [KHR2HV_JOINTS.index(j) for j in names if j in KHR2HV_JOINTS]
    meta: dict[str, object] = {
        "source_format": "rcb",
        "rcb_name": f.header.name,
        "playback": pb.order,
        "keyframe_times_s": [round(s.start_s + s.move_s, 6) for s in pb.steps],
        "keyframes_deg": [[round(float(x), 6) for x in s.targets_deg[cols]] for s in pb.steps],
        "timing": asdict(timing),
        "conditions": asdict(conditions) if conditions is not None else None,
        "rcb_duration_s": round(pb.duration_s, 6),
    }
    src = f.source if f.source else "RCB value"
    return playback_to_motion(pb, rate_hz, name=stem, provenance=f"played from {src} "
                              f"(strict timing x{timing.stretch:g})", meta=meta)
