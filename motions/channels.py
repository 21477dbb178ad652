"""The KHR-2HV's RCB-3 channel map and servo value scaling (``docs/khr2hv-rcb.md``).

An RCB ``Prm=`` line carries a speed and 24 channel values ``ch0 … ch23``. Seventeen channels drive the
KHR-2HV's joints; ports 4, 8, 9, 15, 21, 22 and 23 are unused. A channel value ``v < 32768`` is a position,
``deg = (v − 16384) · 90 / 256``; values ``>= 32768`` are not positions (32768 = unused / no change,
32770 = servo free, command codes in ch0) and leave the joint's target where it was.

There is no per-channel sign or offset: left/right mirroring lives in the model's joint axes.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING, Any

import robots

if TYPE_CHECKING:
    KHR2HV_JOINTS: tuple[str, ...]
    """The 17 joints in the model's hinge order (:func:`khr2hv_joint_names`; also the Webots simulator's
    order)."""

CHANNELS = 24
"""Servo ports of the RCB-3 board."""

CENTER_VALUE = 16384
"""Channel value of 0 degrees (the HomePos)."""

UNUSED_VALUE = 32768
"""Channel value of an unused port; every value at or above it is not a position."""

DEG_PER_UNIT = 90.0 / 256.0
"""Degrees per channel unit (0.3515625)."""

CHANNEL_JOINT: tuple[str | None, ...] = (
    "Head", "Left_Shoulder", "Left_Arm1", "Left_Hand", None,
    "Right_Shoulder", "Right_Arm1", "Right_Hand", None, None,
    "Left_Hip", "Left_Leg1", "Left_Leg3", "Left_Ankle", "Left_Foot", None,
    "Right_Hip", "Right_Leg1", "Right_leg3", "Right_Ankle", "Right_Foot", None, None, None,
)
"""Joint driven by each of the 24 channels (``None`` = unused port)."""

UNUSED_CHANNELS: tuple[int, ...] = tuple(c for c, j in enumerate(CHANNEL_JOINT) if j is None)
"""Ports the KHR-2HV does not use: (4, 8, 9, 15, 21, 22, 23)."""

MAPPED_CHANNELS: tuple[int, ...] = tuple(c for c, j in enumerate(CHANNEL_JOINT) if j is not None)
"""The 17 channels that drive a joint, in channel order."""

JOINT_CHANNEL: dict[str, int] = {j: c for c, j in enumerate(CHANNEL_JOINT) if j is not None}
"""Channel of each joint."""


def value_to_deg(value: int) -> float:
    """Angle in degrees of a position value (``value < 32768``)."""
    return (float(value) - CENTER_VALUE) * DEG_PER_UNIT


def deg_to_value(deg: float) -> int:
    """Nearest channel value of an angle in degrees; raises ``ValueError`` if it is not representable."""
    v = round(CENTER_VALUE + deg / DEG_PER_UNIT)
    if not 0 <= v < UNUSED_VALUE:
        raise ValueError(f"{deg:.2f} deg is outside the range of RCB position values "
                         f"[{value_to_deg(0):.1f}, {value_to_deg(UNUSED_VALUE - 1):.1f}] deg")
    return v


@functools.cache
def khr2hv_joint_names() -> tuple[str, ...]:
    """The KHR-2HV's 17 joints in the model's hinge order, read from the compiled model (``robots.load``):
    the order of every ``(…, 17)`` joint array of the RCB modules (:data:`KHR2HV_JOINTS`). Raises
    ``ValueError`` if the model's joints are not the ones the channel map drives."""
    names = robots.load("khr2hv").joint_names
    mapped = [j for j in CHANNEL_JOINT if j is not None]
    if sorted(names) != sorted(mapped):
        raise ValueError(f"the khr2hv model's joints ({', '.join(names)}) are not the RCB channel map's "
                         f"({', '.join(mapped)})")
    return names


def __getattr__(name: str) -> Any:
    """``KHR2HV_JOINTS``: :func:`khr2hv_joint_names`, read from the model when first used (the joint table
    exists once, in the MJCF)."""
    if name == "KHR2HV_JOINTS":
        return khr2hv_joint_names()
    raise AttributeError(f"module 'motions.channels' has no attribute {name!r}")
