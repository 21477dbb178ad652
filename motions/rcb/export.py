"""Export a KHR-2HV trajectory as a HeartToHeart ``.RCB`` file (keyframe reduction + speed choice).

The RCB board plays a chain of at most 30 pose items; under the timing model (:mod:`motions.rcb.player`)
item ``j`` moves linearly from the previous targets to its own in ``max_delta / rate(speed)`` seconds and
then holds 32 ms. :func:`export_rcb` picks the items and their speeds so that this playback tracks the
source trajectory in time:

1. The source is clipped to the servo range (the model's joint limits); clipped samples are reported,
   never wrapped. Joints the motion lacks stay at HomePos; unused ports carry 32768.
2. If the first frame is not HomePos, a *lead-in* item moves there first (playback always starts from
   HomePos); the comparison with the source starts when the lead-in arrives. If it is HomePos, the
   file may start with a HomePos item (it moves nothing and holds 32 ms, so the first move starts at
   32 ms, like Kondo's files that begin with a SET item); both are tried and the better one is kept.
3. Keyframes are chosen by dynamic programming over candidate frames: the cost of one item moving from
   keyframe ``a`` to ``b`` is its squared replay error against the source over the frames between them
   (hold, then linear move), plus, when no speed can arrive on time, the drift times the squared velocity
   of the rest of the source. The optimum for each item count is replayed for real, and the fewest items
   whose RMS error is within ``tolerance_deg`` of the best win; each keyframe is then nudged a few frames
   either way while that lowers the error.
4. Item ``j`` should *arrive* at its keyframe's source time (the last one so that its hold ends with the
   source). Its speed is the integer 1 … 255 whose move time best meets that arrival, given when the
   previous item actually ended, so rounding of the speed never accumulates into drift.

The written file is read back and replayed under the same timing model for the :class:`ExportReport`
(RMS and worst error over the motion's joints, in degrees, and the duration error).

(About 470 lines: steps 1–4 are one algorithm over one :class:`_Problem` (the clipped source, the timing
model, the lead-in), and :func:`export_rcb` runs them in order and measures the result; a module
per step would import the problem and each other back.)
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import robots
from motions.channels import (
    CENTER_VALUE,
    CHANNELS,
    DEG_PER_UNIT,
    JOINT_CHANNEL,
    KHR2HV_JOINTS,
    UNUSED_VALUE,
)
from motions.motion import Motion, MotionError
from motions.rcb.format import RcbFile, RcbHeader, RcbItem, chain_links, read_rcb, write_rcb
from motions.rcb.player import STRICT, Timing, play, speed_rate_deg_s

MAX_POSES = 30
"""Slots per motion on the real RCB-3 board (longer motions overwrite the next motion's slots)."""

FORBIDDEN_WORDS: tuple[str, ...] = ("Type", "Items", "Links", "Start", "Ctrl")
"""Words the Webots reader matches anywhere in a ``[GraphicalEdit]`` line (``docs/rcb-format.md`` §8)."""

MAX_NAME_BYTES = 32
"""The board stores a motion name in 32 bytes."""

LEAD_IN_SPEED = 30
"""Speed of the lead-in item from HomePos to the first frame (197 °/s)."""

DURATION_WARNING = 0.05
"""Relative duration error above which the report warns."""

HOME_COLOR = 16776960
POSE_COLOR = 16777215

_SPEEDS = np.arange(1, 256)
_RATES = np.array([speed_rate_deg_s(int(s)) for s in _SPEEDS])  # (255,) °/s, decreasing


@dataclass(frozen=True)
class Clipped:
    """Samples of one joint outside the servo range, clipped before export."""

    joint: str
    frames: int
    max_excess_deg: float


@dataclass(frozen=True)
class ExportReport:
    """What :func:`export_rcb` wrote and how well the file replays the source.

    Attributes:
        path: the file written.
        poses: number of pose items (lead-in included).
        rms_deg, max_error_deg: error of the replayed file against the (clipped) source over the motion's
            joints and frames, degrees.
        duration_s: replayed duration from the lead-in's arrival (s); source_duration_s: the motion's.
        duration_error: ``duration_s / source_duration_s - 1`` (0 for a one-frame source).
        lead_in_s: playback time spent reaching the first frame from HomePos (0 if it is HomePos).
        speeds: speed of each item; keyframe_times_s: source time of each item's keyframe.
        clipped: joints whose samples were clipped to the servo range.
        name: the motion name written (forbidden words removed).
        warnings: what the user should know (clipping, a source too slow or too fast for RCB speeds).
    """

    path: Path
    poses: int
    rms_deg: float
    max_error_deg: float
    duration_s: float
    source_duration_s: float
    duration_error: float
    lead_in_s: float
    speeds: tuple[int, ...]
    keyframe_times_s: tuple[float, ...]
    clipped: tuple[Clipped, ...] = field(default_factory=tuple)
    name: str = ""
    warnings: tuple[str, ...] = ()

    def summary(self) -> str:
        """One line (plus a line per warning) for the user."""
        head = (f"{self.path}: {self.poses} poses, RMS {self.rms_deg:.2f} deg (max "
                f"{self.max_error_deg:.2f}), duration {self.duration_s:.3f} s vs "
                f"{self.source_duration_s:.3f} s ({100 * self.duration_error:+.1f}%)")
        return "\n".join([head, *(f"warning: {w}" for w in self.warnings)])


def safe_name(name: str, fallback: str = "motion") -> str:
    """``name`` without the words of :data:`FORBIDDEN_WORDS` (any case), CP932-encodable, <= 32 bytes."""
    out = name
    for w in FORBIDDEN_WORDS:
        out = re.sub(re.escape(w), "", out, flags=re.IGNORECASE)
    out = out.encode("cp932", errors="replace").decode("cp932").replace("\r", " ").replace("\n", " ")
    out = re.sub(r"\s+", " ", out).strip()
    while len(out.encode("cp932")) > MAX_NAME_BYTES:
        out = out[:-1]
    # removing a word may join two halves into another forbidden word
    if any(w.lower() in out.lower() for w in FORBIDDEN_WORDS):
        return safe_name(out, fallback)
    return out.strip() or fallback


def _quantize(deg: np.ndarray) -> np.ndarray:
    """Channel values of angles (any shape)."""
    return np.rint(CENTER_VALUE + np.asarray(deg) / DEG_PER_UNIT).astype(np.int64)


def _dequantize(values: np.ndarray) -> np.ndarray:
    return (np.asarray(values, dtype=float) - CENTER_VALUE) * DEG_PER_UNIT


@dataclass
class _Problem:
    """The source in degrees, ``(frames, joints)`` over the 17 joints in KHR2HV_JOINTS order."""

    t: np.ndarray  # (frames,) s
    q: np.ndarray  # (frames, 17) deg, clipped
    cols: np.ndarray  # columns of the motion's own joints (for errors)
    timing: Timing
    lead_in: bool

    def schedule(self, keys: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Speeds, targets (deg), arrival times and hold-end times of the items for keyframes ``keys``.

        Times are in source time (0 = the source's first frame)."""
        h = self.timing.hold_s
        P = _dequantize(_quantize(self.q[keys]))  # (k, 17)
        speeds, arrive, end = [], [], []
        if self.lead_in:
            prev, start = P[0], h
            speeds.append(LEAD_IN_SPEED)
            arrive.append(0.0)
            end.append(h)
            targets = [P[0]]
        else:
            prev, start = np.zeros(P.shape[1]), 0.0
            targets = []
        last_t = self.t[-1]
        for j in range(1, len(keys)):
            tau = self.t[keys[j]] if j < len(keys) - 1 else max(last_t - h, self.t[keys[j - 1]])
            delta = float(np.max(np.abs(P[j] - prev)))
            if delta > 0:
                moves = delta / _RATES * self.timing.stretch
                s = int(np.argmin(np.abs(moves - (tau - start))))
                move = float(moves[s])
                speed = int(_SPEEDS[s])
            else:
                move, speed = 0.0, 1
            speeds.append(speed)
            arrive.append(start + move)
            end.append(start + move + h)
            targets.append(P[j])
            prev, start = P[j], start + move + h
        if not targets:  # a one-frame source at HomePos: one item holding it
            speeds.append(1)
            arrive.append(0.0)
            end.append(h)
            targets.append(P[0])
        return np.array(speeds), np.stack(targets), np.array(arrive), np.array(end)

    def replay(self, keys: list[int]) -> np.ndarray:
        """``(frames, 17)`` replayed angles (deg) at the source times."""
        _, targets, arrive, end = self.schedule(keys)
        if self.lead_in:
            times = [0.0, end[0]]
            poses = [targets[0], targets[0]]
            first = 1
        else:
            times, poses, first = [0.0], [np.zeros(targets.shape[1])], 0
        for j in range(first, len(targets)):
            times += [arrive[j], end[j]]
            poses += [targets[j], targets[j]]
        tt, pp = np.asarray(times), np.stack(poses)
        return np.stack([np.interp(self.t, tt, pp[:, c]) for c in range(pp.shape[1])], axis=1)

    def errors(self, keys: list[int]) -> np.ndarray:
        """``(frames,)`` worst joint error (deg) at each source frame, over the motion's joints."""
        return np.max(np.abs(self.replay(keys)[:, self.cols] - self.q[:, self.cols]), axis=1)

    def rms(self, keys: list[int]) -> float:
        e = self.replay(keys)[:, self.cols] - self.q[:, self.cols]
        return float(np.sqrt(np.mean(e**2)))


MAX_CANDIDATES = 400
"""Keyframe candidates of the reduction (a longer source is searched on a grid plus its plateau edges)."""

MAX_SEGMENT_S = 2.0
"""Longest stretch of source one item may cover."""


def _candidates(q: np.ndarray) -> np.ndarray:
    """Frames that may become keyframes: all of them for a short source, else a grid plus the first and last
    frame of every plateau (where a piecewise-linear source, e.g. a played RCB file, has its corners)."""
    n = len(q)
    if n <= MAX_CANDIDATES:
        return np.arange(n)
    stride = int(np.ceil(n / MAX_CANDIDATES))
    still = np.all(np.abs(np.diff(q, axis=0)) < 1e-9, axis=1)  # (n-1,) frame i -> i+1 does not move
    edges = np.flatnonzero(np.diff(still.astype(np.int8)) != 0) + 1
    return np.unique(np.concatenate([np.arange(0, n, stride), edges, [n - 1]]))


def _segment_costs(pb: _Problem, cand: np.ndarray) -> np.ndarray:
    """``(C, C)`` squared replay error (deg², summed over frames and the motion's joints) of one item
    moving from keyframe ``cand[a]`` to ``cand[b]``, plus the cost of the drift it leaves when its speed
    cannot meet the arrival time (``drift² · Σ`` squared velocity of the rest); ``inf`` where not allowed."""
    t, q, h = pb.t, pb.q, pb.timing.hold_s
    n, C = len(t), len(cand)
    dt = float(t[1] - t[0])
    qc = q[:, pb.cols]
    vel2 = np.concatenate([np.sum((np.diff(qc, axis=0) / dt) ** 2, axis=1), [0.0]])  # (n,) at frame i
    vsuf = np.concatenate([np.cumsum(vel2[::-1])[::-1][1:], [0.0]]) * 1.0  # Σ_{i>f} velocity² · 1 frame
    fast, slow = _RATES[0] / pb.timing.stretch, _RATES[-1] / pb.timing.stretch  # °/s
    span = int(np.ceil(MAX_SEGMENT_S / dt))
    cost = np.full((C, C), np.inf)
    for a in range(C - 1):
        fa = int(cand[a])
        start = t[fa] + h if (fa > 0 or pb.lead_in) else 0.0
        bs = np.arange(a + 1, C)
        bs = bs[cand[bs] - fa <= span]
        if bs.size == 0:
            bs = np.array([a + 1])
        fb = cand[bs]
        frames = np.arange(fa + 1, int(fb[-1]) + 1)
        tau = np.where(fb == n - 1, t[-1] - h, t[fb])
        tau = np.maximum(tau, start)
        need = tau - start  # (B,) move time that would arrive on time
        D = q[fb] - q[fa]  # (B, 17)
        delta = np.max(np.abs(D), axis=1)
        lo, hi = delta / fast, delta / slow
        move = np.clip(need, lo, hi)  # what the speed range allows
        drift = move - need
        Qa = q[fa, pb.cols] - qc[frames]  # (I, J)
        Dc = D[:, pb.cols]  # (B, J)
        A = np.sum(Qa**2, axis=1)  # (I,)
        Bm = Dc @ Qa.T  # (B, I)
        Cb = np.sum(Dc**2, axis=1)  # (B,)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(move[:, None] > 0, (t[frames][None, :] - start) / move[:, None], 1.0)
        u = np.clip(np.where(t[frames][None, :] >= start, u, 0.0), 0.0, 1.0)
        e = A[None, :] + 2 * u * Bm + u**2 * Cb[:, None]  # (B, I)
        inside = frames[None, :] <= fb[:, None]
        cost[a, bs] = np.sum(np.where(inside, e, 0.0), axis=1) + drift**2 * vsuf[fb]
    return cost


def _dp(cost: np.ndarray, max_segments: int) -> list[list[int]]:
    """Best chain of candidate indices 0 → C-1 with k = 1 … max_segments segments (one chain per k)."""
    C = cost.shape[0]
    best = np.full(C, np.inf)
    best[0] = 0.0
    back: list[np.ndarray] = []
    chains: list[list[int]] = []
    for _ in range(max_segments):
        total = best[:, None] + cost  # (C, C): via a, to b
        arg = np.argmin(total, axis=0)
        best = total[arg, np.arange(C)]
        back.append(arg)
        if np.isfinite(best[-1]):
            chain = [C - 1]
            for k in range(len(back) - 1, -1, -1):
                chain.append(int(back[k][chain[-1]]))
            chains.append(chain[::-1])
        else:
            chains.append([])
    return chains


def _reduce(pb: _Problem, max_items: int, tolerance_deg: float) -> list[int]:
    """Keyframe frames (first and last included): the dynamic-programming optimum of the segment costs
    for each item count, judged by the real replay (drift-compensated speeds); the fewest items whose
    RMS error is within ``tolerance_deg`` of the best, then nudged frame by frame."""
    n = len(pb.t)
    if n == 1:
        return [0]
    cand = _candidates(pb.q)
    max_segments = max_items - (1 if pb.lead_in else 0)
    if max_segments < 1:
        return [0]
    chains = _dp(_segment_costs(pb, cand), max_segments)
    scored = [(pb.rms(keys), keys) for keys in ([int(cand[c]) for c in ch] for ch in chains if ch)]
    if not scored:
        keys = [0, n - 1]
        return _refine(pb, keys, pb.rms(keys))
    floor = min(r for r, _ in scored)
    rms, keys = next((r, k) for r, k in scored if r <= floor + tolerance_deg)
    return _refine(pb, keys, rms)


def _refine(pb: _Problem, keys: list[int], current: float, passes: int = 3, reach: int = 3) -> list[int]:
    """Move each interior keyframe up to ``reach`` frames either way while the RMS error drops."""
    for _ in range(passes):
        improved = False
        for i in range(1, len(keys) - 1):
            for d in (-reach, -2, -1, 1, 2, reach):
                f = keys[i] + d
                if not keys[i - 1] < f < keys[i + 1]:
                    continue
                trial = [*keys[:i], f, *keys[i + 1:]]
                r = pb.rms(trial)
                if r < current - 1e-9:
                    keys, current, improved = trial, r, True
        if not improved:
            break
    return keys


def _pad_end(pb: _Problem, keys: list[int], max_items: int) -> list[int]:
    """Repeat the last keyframe (a 32 ms hold each) while the replay ends early, e.g. for a source that
    holds still longer than its items can: items that do not move take only the hold time."""
    h = pb.timing.hold_s
    if h <= 0:
        return keys
    speeds, _, _, end = pb.schedule(keys)
    short = pb.t[-1] - float(end[-1])
    extra = min(round(float(short) / h), max_items - len(speeds))
    return keys + [keys[-1]] * extra if extra > 0 else keys


def _item_channels(targets_deg: np.ndarray) -> tuple[int, ...]:
    """24 channel values for ``(17,)`` joint targets (KHR2HV_JOINTS order); unused ports 32768."""
    ch = [UNUSED_VALUE] * CHANNELS
    values = _quantize(targets_deg)
    for j, joint in enumerate(KHR2HV_JOINTS):
        ch[JOINT_CHANNEL[joint]] = int(values[j])
    return tuple(ch)


def export_rcb(motion: Motion, path: str | Path, name: str | None = None, max_poses: int = MAX_POSES,
               timing: Timing = STRICT, tolerance_deg: float = 0.05) -> ExportReport:
    """Write a KHR-2HV ``motion`` as an RCB file at ``path`` and report the replay's fidelity.

    Args:
        motion: a ``khr2hv`` motion (any subset of joints; the others stay at HomePos).
        path: the ``.RCB`` file to write (overwritten).
        name: motion name in the file (default: the motion's name); forbidden words are removed.
        max_poses: most pose items to write (1 … 30; the board keeps 30 per motion).
        timing: the timing model the speeds are chosen for, and the replay is measured with.
        tolerance_deg: take the fewest items whose replay RMS error (deg) is within this of the best.
    """
    if motion.robot != "khr2hv":
        raise MotionError(f"RCB files drive the KHR-2HV; motion {motion.name or '(unnamed)'} is for "
                          f"{motion.robot!r} (convert it first)")
    if not 1 <= max_poses <= MAX_POSES:
        raise ValueError(f"max_poses must be 1…{MAX_POSES} (slots of one motion on the RCB-3), got "
                         f"{max_poses}")
    unknown = [j for j in motion.joint_names if j not in KHR2HV_JOINTS]
    if unknown:
        raise MotionError(f"motion {motion.name or '(unnamed)'}: khr2hv has no joint(s) "
                          f"{', '.join(unknown)}; valid joints: {', '.join(KHR2HV_JOINTS)}")
    deg = np.zeros((motion.frames, len(KHR2HV_JOINTS)))
    cols = np.array([KHR2HV_JOINTS.index(j) for j in motion.joint_names], dtype=np.intp)
    deg[:, cols] = np.degrees(motion.angles_rad)
    deg, clipped = _clip_to_servo_range(deg, cols)

    # A first item at frame 0 is needed to reach a first frame away from HomePos; at HomePos it is optional
    # (a 32 ms HomePos hold that lets the first move start at 32 ms, as after Kondo's SET items).
    at_home = bool(np.all(_quantize(deg[0]) == CENTER_VALUE))
    best: tuple[float, int, _Problem, list[int]] | None = None
    for lead_in in ((False, True) if at_home else (True,)):
        pb = _Problem(t=motion.times_s, q=deg, cols=cols, timing=timing, lead_in=lead_in)
        keys = _reduce(pb, max_poses, tolerance_deg)
        n_items = len(pb.schedule(keys)[0])
        score = (pb.rms(keys), n_items, pb, keys)
        if best is None or score[0] < best[0] - 1e-3 or (score[0] <= best[0] + 1e-3 and n_items < best[1]):
            best = score
    assert best is not None
    _, _, pb, keys = best
    lead_in = pb.lead_in
    keys = _pad_end(pb, keys, max_poses)
    speeds, targets, _, _ = pb.schedule(keys)

    title = safe_name(motion.name if name is None else name)
    items = []
    for j, (s, tgt) in enumerate(zip(speeds, targets, strict=True)):
        home = bool(np.all(_quantize(tgt) == CENTER_VALUE))
        label = "HomePos" if home else f"Pose {j + 1:02d}"
        items.append(RcbItem(name=label, speed=int(s), channels=_item_channels(tgt), width=120, height=30,
                             left=10 + 130 * (j // 15), top=10 + 40 * (j % 15),
                             color=HOME_COLOR if home else POSE_COLOR))
    rcb = RcbFile(header=RcbHeader(name=title), items=tuple(items), links=chain_links(len(items)))
    out = Path(path)
    write_rcb(rcb, out)

    key_times = tuple(float(motion.times_s[k]) for k in (keys if lead_in else keys[1:] or keys))
    return _measure(out, motion, deg, cols, timing, lead_in, clipped, key_times, title)


def _clip_to_servo_range(deg: np.ndarray, cols: np.ndarray) -> tuple[np.ndarray, tuple[Clipped, ...]]:
    """Clip ``(frames, 17)`` degrees to the model's joint limits (the servo range); report the clipped
    joints."""
    spec = robots.load("khr2hv")
    idx = [spec.index(j) for j in KHR2HV_JOINTS]
    lo, hi = np.degrees(spec.lower_rad[idx]), np.degrees(spec.upper_rad[idx])
    out = np.clip(deg, lo, hi)
    notes = []
    for c in cols:
        excess = np.maximum(deg[:, c] - hi[c], lo[c] - deg[:, c])
        bad = excess > 1e-9
        if bad.any():
            notes.append(Clipped(KHR2HV_JOINTS[c], int(bad.sum()), float(excess.max())))
    return out, tuple(notes)


def _measure(path: Path, motion: Motion, deg: np.ndarray, cols: np.ndarray, timing: Timing, lead_in: bool,
             clipped: tuple[Clipped, ...], key_times: tuple[float, ...], name: str) -> ExportReport:
    """Read the written file back, replay it and compare with the (clipped) source."""
    rcb = read_rcb(path)
    pbk = play(rcb, timing)
    offset = pbk.steps[0].start_s + pbk.steps[0].move_s if lead_in else 0.0
    times, poses = pbk.breakpoints()
    t = motion.times_s + offset
    replay = np.stack([np.interp(t, times, poses[:, c]) for c in range(poses.shape[1])], axis=1)
    err = replay[:, cols] - deg[:, cols]
    duration = pbk.duration_s - offset
    src = motion.duration_s
    rel = duration / src - 1.0 if src > 0 else 0.0
    warnings = [f"{c.joint}: {c.frames} frame(s) outside the servo range, clipped by up to "
                f"{c.max_excess_deg:.1f} deg" for c in clipped]
    if rel < -DURATION_WARNING:
        warnings.append(f"playback is {-100 * rel:.0f}% shorter than the source: it moves slower than the "
                        f"slowest RCB speed ({_RATES[-1]:.1f} deg/s on the largest joint change) allows "
                        f"with {len(rcb.items)} items of which each holds only {timing.hold_s * 1000:.0f} ms")
    elif rel > DURATION_WARNING:
        warnings.append(f"playback is {100 * rel:.0f}% longer than the source: it moves faster than the "
                        f"fastest RCB speed ({_RATES[0]:.1f} deg/s) allows")
    return ExportReport(
        path=path, poses=len(rcb.items), rms_deg=float(np.sqrt(np.mean(err**2))),
        max_error_deg=float(np.max(np.abs(err))), duration_s=duration, source_duration_s=src,
        duration_error=rel, lead_in_s=offset, speeds=tuple(it.speed for it in rcb.items),
        keyframe_times_s=key_times, clipped=clipped, name=name, warnings=tuple(warnings),
    )
