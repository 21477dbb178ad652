"""Play an RCB file: the order its items run in (``docs/rcb-format.md`` §6) and when (§7), as joint targets.

**Playback order.** From ``Start``, execute the item, then take the first link in file order whose
``Origin`` is the current item and whose ``Main`` is 0 (the default edge), or non-zero when the item's
condition fired. By default (``conditions=None``) *every condition is false*: the robot plays the motion's
default path, as with no button held. Playback stops when no link matches, or before an item would run a
second time. With a :class:`Conditions` value the command codes in ch0 are evaluated as the Webots player
does (compare register, loop counter, button branches, optional AD values) and playback stops before the
same (item, register, counter) state would repeat.

**Timing (the strict model, :class:`Timing`).** Every item sets the targets of the mapped channels whose
value is below 32768 (other values keep the previous target; unused ports are ignored; command and branch
items, Type 1 and 2, carry codes and set no target — in Kondo's files their channels are all >= 32768
anyway, so this agrees with the Webots player, which ignores the type). Its move lasts
``max_delta / rate(speed) · stretch`` seconds, where ``max_delta`` is the largest target change over the
17 joints in degrees and ``rate`` the piecewise-linear speed → °/s table of the Webots player, and all joints
move linearly and arrive together; then it holds ``hold_s`` (32 ms). A command item moves nothing, so it
takes 32 ms. The first item is timed from 0° (HomePos) on every joint. Speed 0 (not allowed by the board)
is timed as speed 1.

**Scenarios** (``Type=7`` files): each entry plays the motion in slot ``Prm[0]`` (see :func:`kondo_slots`),
from the targets the previous motion left, then waits ``between_motions_s``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from motions.channels import CHANNEL_JOINT, KHR2HV_JOINTS, UNUSED_VALUE, value_to_deg
from motions.rcb.format import ITEM_BRANCH, ITEM_COMMAND, ITEM_SCENARIO, RcbFile, read_rcb

SPEED_TABLE: tuple[tuple[int, float], ...] = (
    (1, 275.14), (10, 234.38), (25, 226.0), (35, 168.75), (50, 105.47),
    (75, 84.38), (100, 69.16), (150, 43.05), (200, 31.64), (255, 24.91),
)
"""Measured (speed value, angular rate in °/s) points of the Webots player; linear in between."""

_JOINT_COL: tuple[int, ...] = tuple(KHR2HV_JOINTS.index(j) if j else -1 for j in CHANNEL_JOINT)


def speed_rate_deg_s(speed: int) -> float:
    """Angular rate (°/s) of an RCB speed value 1 … 255 (values below 1 count as 1)."""
    s = min(max(int(speed), 1), SPEED_TABLE[-1][0])
    xs, ys = zip(*SPEED_TABLE, strict=True)
    return float(np.interp(s, xs, ys))


@dataclass(frozen=True)
class Timing:
    """The timing model of playback (defaults: the strict model of the Webots player's prediction).

    Attributes:
        stretch: factor on every move time (1.0 = strict; > 1 slows the moves, not the holds).
        hold_s: hold after every item (s); also the whole time of an item that moves nothing.
        between_motions_s: pause between the motions of a scenario (s).
    """

    stretch: float = 1.0
    hold_s: float = 0.032
    between_motions_s: float = 0.1

    def __post_init__(self) -> None:
        if not (self.stretch > 0 and np.isfinite(self.stretch)):
            raise ValueError(f"timing stretch must be > 0, got {self.stretch}")
        if self.hold_s < 0 or self.between_motions_s < 0:
            raise ValueError(f"timing holds must be >= 0, got hold_s={self.hold_s}, "
                             f"between_motions_s={self.between_motions_s}")

    def move_s(self, max_delta_deg: float, speed: int) -> float:
        """Time (s) to move the largest joint change ``max_delta_deg`` at ``speed``."""
        return abs(max_delta_deg) / speed_rate_deg_s(speed) * self.stretch


STRICT = Timing()
"""The default timing model."""


@dataclass(frozen=True)
class Conditions:
    """Inputs for evaluating the command items instead of taking every default edge.

    Attributes:
        buttons: remote-control button code held during the whole motion (0 = none).
        ad: AD1, AD2, AD3 readings for the "branch if ADn <= register" items; ``None`` makes them false.
            Branches on AD changes since a latched origin are always false here.
    """

    buttons: int = 0
    ad: tuple[int, int, int] | None = None


@dataclass
class _Registers:
    register: int = 0
    counter: int = 0


def _condition(code: int, regs: _Registers, cond: Conditions) -> bool:
    """Execute the ch0 command ``code``; True if the item's condition fired (the Webots player's rules)."""
    if 33287 <= code <= 33542:
        regs.counter = code - 33287
    elif 33543 <= code <= 33798:
        regs.counter -= code - 33543 + 1
        return regs.counter != 0
    elif 35846 <= code <= 36613:
        return cond.ad is not None and cond.ad[(code - 35846) // 256] <= regs.register
    elif 39430 <= code <= 39685:
        return cond.buttons == regs.register
    elif 39686 <= code <= 39941:
        return (cond.buttons & regs.register) != 0
    elif 39942 <= code <= 57348:
        regs.register = code - 40965
    return False


def playback_order(rcb: RcbFile, conditions: Conditions | None = None) -> list[int]:
    """Indices of the items in the order they play (see the module docstring)."""
    if not rcb.items:
        return []
    order: list[int] = []
    seen: set[tuple[int, int, int]] = set()
    regs = _Registers()
    current: int | None = rcb.header.start
    while current is not None:
        state = (current, regs.register, regs.counter) if conditions is not None else (current, 0, 0)
        if state in seen:
            break
        seen.add(state)
        order.append(current)
        fired = False
        if conditions is not None:
            fired = _condition(rcb.items[current].channels[0], regs, conditions)
        current = next((ln.final for ln in rcb.links
                        if ln.origin == current and (ln.main != 0) == fired), None)
    return order


@dataclass(frozen=True)
class Step:
    """One executed item.

    Attributes:
        item: index of the item in its file; name, speed: the item's.
        start_s: when the item starts (s from the beginning of playback).
        move_s: duration of its move (0 if nothing moves); hold_s: the hold after it (s).
        targets_deg: ``(17,)`` joint targets after the item, in :data:`KHR2HV_JOINTS` order (degrees).
        moves: whether any target changed (False for commands and repeated poses).
        slot: in a scenario, the motion slot this item belongs to (``None`` for a plain motion; in a
            scenario the entry items themselves, which only pause between motions, also have ``None``).
    """

    item: int
    name: str
    speed: int
    start_s: float
    move_s: float
    hold_s: float
    targets_deg: np.ndarray
    moves: bool
    slot: int | None = None

    @property
    def end_s(self) -> float:
        return self.start_s + self.move_s + self.hold_s


@dataclass(frozen=True)
class Playback:
    """The executed items of a motion (or scenario) and their timing."""

    steps: tuple[Step, ...]
    timing: Timing
    initial_deg: np.ndarray = field(default_factory=lambda: np.zeros(len(KHR2HV_JOINTS)))

    @property
    def duration_s(self) -> float:
        return self.steps[-1].end_s if self.steps else 0.0

    @property
    def order(self) -> list[int]:
        return [s.item for s in self.steps]

    def sample(self, rate_hz: float) -> np.ndarray:
        """``(frames, 17)`` joint angles in degrees (:data:`KHR2HV_JOINTS` order) at ``rate_hz``,
        frames at ``i / rate_hz`` for ``i = 0 … round(duration · rate)``, linear within each move."""
        times, poses = self.breakpoints()
        n = round(self.duration_s * rate_hz) + 1
        t = np.minimum(np.arange(n) / rate_hz, self.duration_s)
        return np.stack([np.interp(t, times, poses[:, j]) for j in range(poses.shape[1])], axis=1)

    def breakpoints(self) -> tuple[np.ndarray, np.ndarray]:
        """Times ``(k,)`` (s, non-decreasing) and poses ``(k, 17)`` (deg) of the piecewise-linear
        trajectory."""
        times = [0.0]
        poses = [self.initial_deg]
        for s in self.steps:
            if s.moves and s.move_s > 0:
                times.append(s.start_s + s.move_s)
                poses.append(s.targets_deg)
            elif s.moves:  # an instantaneous jump (zero-length move)
                times.append(s.start_s)
                poses.append(s.targets_deg)
            times.append(s.end_s)
            poses.append(s.targets_deg)
        return np.asarray(times), np.stack(poses)


def _play_items(rcb: RcbFile, order: Sequence[int], timing: Timing, start_s: float, prev: np.ndarray,
                slot: int | None) -> list[Step]:
    steps: list[Step] = []
    t = start_s
    for k in order:
        it = rcb.items[k]
        targets = prev.copy()
        if it.type not in (ITEM_COMMAND, ITEM_BRANCH):
            for c, v in enumerate(it.channels):
                col = _JOINT_COL[c]
                if col >= 0 and v < UNUSED_VALUE:
                    targets[col] = value_to_deg(v)
        delta = float(np.max(np.abs(targets - prev)))
        move = timing.move_s(delta, it.speed) if delta > 0 else 0.0
        steps.append(Step(item=k, name=it.name, speed=it.speed, start_s=t, move_s=move, hold_s=timing.hold_s,
                          targets_deg=targets, moves=delta > 0, slot=slot))
        t += move + timing.hold_s
        prev = targets
    return steps


def play(rcb: RcbFile, timing: Timing = STRICT, conditions: Conditions | None = None,
         slots: Mapping[int, RcbFile] | None = None) -> Playback:
    """Execute ``rcb`` under ``timing``; a scenario needs its motions by slot (default :func:`kondo_slots`
    of the scenario file's folder)."""
    order = playback_order(rcb, conditions)
    prev = np.zeros(len(KHR2HV_JOINTS))
    if not rcb.is_scenario:
        return Playback(tuple(_play_items(rcb, order, timing, 0.0, prev, None)), timing)
    if slots is None:
        slots = kondo_slots(Path(rcb.source).parent) if rcb.source and Path(rcb.source).exists() else {}
    steps: list[Step] = []
    t = 0.0
    for k in order:
        it = rcb.items[k]
        if it.type != ITEM_SCENARIO:
            continue
        slot = it.speed
        if slot not in slots:
            raise ValueError(f"{rcb.source or 'scenario'}: item {k} ({it.name!r}) plays motion slot {slot}, "
                             f"which is not available; slots: {', '.join(map(str, sorted(slots))) or 'none'}")
        motion = slots[slot]
        if motion.is_scenario:
            raise ValueError(f"{rcb.source or 'scenario'}: slot {slot} holds a scenario, not a motion")
        sub = _play_items(motion, playback_order(motion, conditions), timing, t, prev, slot)
        if sub:
            steps.extend(sub)
            prev = sub[-1].targets_deg
            t = sub[-1].end_s
        steps.append(Step(item=k, name=it.name, speed=it.speed, start_s=t, move_s=0.0,
                          hold_s=timing.between_motions_s, targets_deg=prev, moves=False, slot=None))
        t += timing.between_motions_s
    return Playback(tuple(steps), timing)


def kondo_slots(folder: str | Path) -> dict[int, RcbFile]:
    """The motion slots of Kondo's sample set, as the Webots demo loads them: slot ``k`` is the file
    ``2HV{k+1:03d}AC_*.RCB`` if there is one, else ``2HV{k+1:03d}RC_*.RCB`` (slots 0 … 23)."""
    folder = Path(folder)
    out: dict[int, RcbFile] = {}
    for k in range(80):
        for tag in ("AC", "RC"):
            found = sorted(folder.glob(f"2HV{k + 1:03d}{tag}_*.RCB"))
            if found:
                out[k] = read_rcb(found[0])
                break
    return out
