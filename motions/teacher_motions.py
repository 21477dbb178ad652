"""The teacher (HOAP-2) motions of the paper's experiments, keyframed by hand.

Every motion lasts 5 s in 80 frames (16 Hz, frames at ``t = 0, 1/16, …, 79/16`` s, as in the paper) and
starts and ends at the robot's ``home`` pose with zero velocity. A motion is a table of :class:`Key` poses,
each an **offset from home in degrees** for some joints (joints a key does not name are at home), joined
by a shape-preserving cubic (:func:`pchip`): the angle never overshoots the keys, and a joint comes to rest
at every key where it turns round.

The joints and the roles (see ``motions/library/README.md`` for the why):

- arm motions, 4 joints: ``larm_joint_1`` / ``rarm_joint_1`` (shoulder pitch, home +90° = arm hanging
  down, 0 = pointing forward, negative = above the horizontal) and ``larm_joint_2`` / ``rarm_joint_2``
  (abduction, home ±10°, positive for the left arm and negative for the right = outward);
- leg motions, 7 joints: the kicking (right) leg's hip pitch ``rleg_joint_3``, knee ``rleg_joint_4`` and
  ankle pitch ``rleg_joint_5`` (all about +y: negative hip pitch raises the thigh forward, positive knee
  bends it, hip + knee + ankle = 0 keeps the foot's pitch), and both hips' and ankles' roll
  ``lleg_joint_2``, ``rleg_joint_2``, ``lleg_joint_6``, ``rleg_joint_6`` (about +x; a negative hip roll with
  the opposite ankle roll on both legs shifts the body to the left, over the left foot).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

import robots
from motions.motion import Motion, MotionError

ROBOT = "hoap2"
RATE_HZ = 16.0
"""Sample rate of every library motion (Hz)."""
FRAMES = 80
"""Frames of every library motion: 0 … 79/16 s."""
END_S = (FRAMES - 1) / RATE_HZ
"""Time of the last frame (s): 4.9375."""

ARM_JOINTS: tuple[str, ...] = ("larm_joint_1", "larm_joint_2", "rarm_joint_1", "rarm_joint_2")
"""The stable and double experiments' teacher joints: both shoulders' pitch and abduction."""

LEG_JOINTS: tuple[str, ...] = (
    "rleg_joint_3", "rleg_joint_4", "rleg_joint_5",
    "lleg_joint_2", "rleg_joint_2", "lleg_joint_6", "rleg_joint_6",
)
"""The unstable experiment's 7 teacher joints: the right leg's hip pitch, knee and ankle pitch, and the
roll of both hips and both ankles (the lateral weight shift onto the left foot)."""


@dataclass(frozen=True)
class Key:
    """One keyframe: at ``t_s`` seconds, these joints are ``offset_deg`` degrees from their home angle.

    ``label`` optionally names the pose (the library's ideal student kick places Kondo's poses by it).
    """

    t_s: float
    offset_deg: Mapping[str, float] = field(default_factory=dict)
    label: str = ""


def pchip(times: np.ndarray, values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Shape-preserving piecewise cubic Hermite interpolation (Fritsch–Carlson slopes, Fritsch–Butland mean).

    Args:
        times: ``(k,)`` strictly increasing key times (s), ``k >= 2``.
        values: ``(k,)`` key values.
        t: ``(n,)`` query times within ``[times[0], times[-1]]``.

    Returns:
        ``(n,)`` values. The slope is zero at the first and last key and wherever the keys turn round (a
        local extremum or a flat step), so the curve never overshoots a key.
    """
    x = np.asarray(times, dtype=float)
    y = np.asarray(values, dtype=float)
    h = np.diff(x)
    d = np.diff(y) / h
    m = np.zeros_like(y)
    for k in range(1, len(y) - 1):
        if d[k - 1] * d[k] > 0:
            w1, w2 = 2 * h[k] + h[k - 1], h[k] + 2 * h[k - 1]
            m[k] = (w1 + w2) / (w1 / d[k - 1] + w2 / d[k])
    tq = np.asarray(t, dtype=float)
    i = np.clip(np.searchsorted(x, tq, side="right") - 1, 0, len(x) - 2)
    s = (tq - x[i]) / h[i]
    h00 = (1 + 2 * s) * (1 - s) ** 2
    h10 = s * (1 - s) ** 2
    h01 = s**2 * (3 - 2 * s)
    h11 = s**2 * (s - 1)
    return h00 * y[i] + h10 * h[i] * m[i] + h01 * y[i + 1] + h11 * h[i] * m[i + 1]


Derive = Callable[[Mapping[str, np.ndarray]], Mapping[str, np.ndarray]]
"""Maps interpolated channel offsets (rad, by channel name) to joint offsets (rad, by joint name)."""


def keyframed(robot: str, joints: Sequence[str], keys: Sequence[Key], name: str, *, provenance: str,
              role: str = "", derive: Derive | None = None, rate_hz: float = RATE_HZ,
              frames: int = FRAMES) -> Motion:
    """A motion over ``joints`` from keyframes given as offsets from the robot's home pose (degrees).

    Keys name joints, or, with ``derive``, *channels* that are interpolated first and turned into joint
    offsets afterwards (so that a relation such as "the foot stays level" holds at every frame, not only at
    the keys). The first key must be at 0 s and the last at the last frame's time, both at home (no
    offsets), so the motion starts and ends at rest at home. Raises :class:`MotionError` naming the key and
    joint at fault.
    """
    spec = robots.load(robot)
    robots.check_joint_names(spec, joints, f"motion {name}")
    end_s = (frames - 1) / rate_hz
    times = np.array([k.t_s for k in keys], dtype=float)
    if len(keys) < 2 or times[0] != 0.0 or abs(times[-1] - end_s) > 1e-9 or np.any(np.diff(times) <= 0):
        raise MotionError(f"motion {name}: key times must rise strictly from 0 to {end_s} s, got "
                          f"{times.tolist()}")
    for k in (keys[0], keys[-1]):
        if any(v != 0.0 for v in k.offset_deg.values()):
            raise MotionError(f"motion {name}: the key at {k.t_s} s must be home (no offsets)")
    channels = sorted({c for k in keys for c in k.offset_deg})
    if derive is None:
        unknown = sorted(set(channels) - set(joints))
        if unknown:
            raise MotionError(f"motion {name}: keys name {', '.join(unknown)}, which the motion does not "
                              f"use; its joints: {', '.join(joints)}")
    t = np.arange(frames) / rate_hz
    curves = {c: pchip(times, np.radians([k.offset_deg.get(c, 0.0) for k in keys]), t) for c in channels}
    offsets = dict(derive(curves)) if derive is not None else curves
    unknown = sorted(set(offsets) - set(joints))
    if unknown:
        raise MotionError(f"motion {name}: derived joints {', '.join(unknown)} are not among "
                          f"{', '.join(joints)}")
    zero = np.zeros(frames)
    cols = [spec.home_rad[spec.index(j)] + offsets.get(j, zero) for j in joints]
    motion = Motion(robot=robot, joint_names=tuple(joints), rate_hz=float(rate_hz),
                    angles_rad=np.stack(cols, axis=1), name=name, role=role, provenance=provenance)
    return motion.validate(spec, where=f"teacher motion {name}")


def _mirror_arms(offsets: Mapping[str, float]) -> dict[str, float]:
    """Left-arm offsets ``{"pitch": …, "abd": …}`` applied to both arms, mirrored (abduction outward on
    both)."""
    p, a = offsets.get("pitch", 0.0), offsets.get("abd", 0.0)
    return {"larm_joint_1": p, "larm_joint_2": a, "rarm_joint_1": p, "rarm_joint_2": -a}


def arm_raise_rotate() -> Motion:
    """The stable experiment's training motion: both arms rise forward to the horizontal, circle twice
    (up, out, down, in: the hands draw a cone about the forward axis), and come down again."""
    circle = [  # quarter points of the circle about (pitch -90 = horizontal, abduction +35 from home)
        {"pitch": -125.0, "abd": 35.0},  # up
        {"pitch": -90.0, "abd": 70.0},   # out
        {"pitch": -55.0, "abd": 35.0},   # down
        {"pitch": -90.0, "abd": 0.0},    # in (arms straight forward)
    ]
    keys = [Key(0.0), Key(1.1, _mirror_arms({"pitch": -90.0}))]
    t = 1.1
    for _ in range(2):
        for q in circle:
            t += 0.4
            keys.append(Key(round(t, 4), _mirror_arms(q)))
    keys.append(Key(END_S))
    return keyframed(ROBOT, ARM_JOINTS, keys, "arm_raise_rotate", role="train",
                     provenance="keyframes in motions/teacher_motions.py (arm_raise_rotate)")


def arm_wave_cross() -> Motion:
    """The double experiment's second training motion: the arms rise sideways, wave up and down in
    opposition (left up while right down), then swing forward and in until the hands meet in front."""
    L1, L2, R1, R2 = ARM_JOINTS
    keys = [
        Key(0.0),
        Key(0.9, {L1: -20.0, L2: 60.0, R1: -20.0, R2: -60.0}),     # arms out to the sides
        Key(1.5, {L1: -45.0, L2: 82.0, R1: 0.0, R2: -35.0}),       # left up and forward, right down
        Key(2.1, {L1: 0.0, L2: 35.0, R1: -45.0, R2: -82.0}),       # left down, right up and forward
        Key(2.7, {L1: -45.0, L2: 82.0, R1: 0.0, R2: -35.0}),
        Key(3.3, {L1: -60.0, L2: 40.0, R1: -90.0, R2: -40.0}),     # swing forward, the right arm first
        Key(3.9, {L1: -100.0, L2: -10.0, R1: -100.0, R2: 10.0}),   # hands together in front, slightly up
        Key(END_S),
    ]
    return keyframed(ROBOT, ARM_JOINTS, keys, "arm_wave_cross", role="train",
                     provenance="keyframes in motions/teacher_motions.py (arm_wave_cross)")


def arm_test_reach() -> Motion:
    """The stable and double experiments' test motion (used in no training): the right arm reaches forward
    and up while the left arm swings out to the side and forward, then they trade places."""
    L1, L2, R1, R2 = ARM_JOINTS
    keys = [
        Key(0.0),
        Key(1.2, {L1: -30.0, L2: 60.0, R1: -130.0, R2: -15.0}),    # right reaches up-forward, left out
        Key(2.2, {L1: -75.0, L2: 20.0, R1: -100.0, R2: -40.0}),
        Key(3.3, {L1: -130.0, L2: 15.0, R1: -30.0, R2: -60.0}),    # traded: left up-forward, right out
        Key(END_S),
    ]
    return keyframed(ROBOT, ARM_JOINTS, keys, "arm_test_reach", role="test",
                     provenance="keyframes in motions/teacher_motions.py (arm_test_reach)")


SHIFT_DEG = 11.0
"""Lateral weight shift of the leg motions: hip roll −11°, ankle roll +11° on both legs puts the HOAP-2's
centre of mass over its left sole (its hips are 3.9 cm off the midline, its ankles 0.19 m below them)."""

LEG_CHANNELS: tuple[str, ...] = ("shift", "hip", "knee", "foot", "abduct")
"""Keyframe channels of the leg motions (offsets from home, degrees): ``shift`` = parallel roll of both legs
toward the left foot (hip roll −shift, ankle roll +shift), ``hip``/``knee`` = the right leg's hip pitch and
knee, ``foot`` = the right foot's pitch against the torso (0 keeps it as at home, i.e. level; negative
points the toes down), ``abduct`` = extra right hip roll that swings the right knee out (positive)."""


def _derive_legs(c: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Joint offsets of the 7 leg joints from the leg channels; the ankle pitch is solved from the foot
    pitch at every frame, so a level foot stays exactly level between keys too."""
    zero = np.zeros_like(next(iter(c.values())))
    shift, hip, knee = c.get("shift", zero), c.get("hip", zero), c.get("knee", zero)
    foot, abduct = c.get("foot", zero), c.get("abduct", zero)
    return {"rleg_joint_3": hip, "rleg_joint_4": knee, "rleg_joint_5": foot - hip - knee,
            "lleg_joint_2": -shift, "rleg_joint_2": -shift - abduct, "lleg_joint_6": shift,
            "rleg_joint_6": shift}


def _leg(shift: float = 0.0, hip: float = 0.0, knee: float = 0.0, foot: float = 0.0,
         abduct: float = 0.0) -> dict[str, float]:
    """A leg key: ``shift`` in units of :data:`SHIFT_DEG`, the other channels in degrees."""
    return {"shift": SHIFT_DEG * shift, "hip": hip, "knee": knee, "foot": foot, "abduct": abduct}


def knee_bend_twist() -> Motion:
    """The unstable experiment's training motion: the weight sways onto the left foot, the right knee
    bends and rises, circles (out, up, in, down) while the leg bends and stretches, and is set down again
    as the weight sways back; twice, the second time with a deeper bend."""
    keys = [
        Key(0.0),
        Key(0.7, _leg(1.0)),                                   # weight over the left foot
        Key(1.1, _leg(1.0, hip=-25.0, knee=35.0)),             # right knee bends, foot lifts
        Key(1.5, _leg(1.0, hip=-35.0, knee=55.0, abduct=8.0)),  # knee out (right hip abducts)
        Key(1.9, _leg(1.0, hip=-15.0, knee=20.0)),             # leg stretches (foot low)
        Key(2.3, _leg(0.2)),                                   # foot down, weight back to the middle
        Key(2.9, _leg(1.0)),
        Key(3.3, _leg(1.0, hip=-45.0, knee=70.0, abduct=6.0)),  # deeper, knee high and out
        Key(3.7, _leg(1.0, hip=-20.0, knee=30.0, abduct=-2.0)),  # knee in, leg stretching
        Key(4.2, _leg(0.6)),
        Key(END_S),
    ]
    return keyframed(ROBOT, LEG_JOINTS, keys, "knee_bend_twist", role="train", derive=_derive_legs,
                     provenance="keyframes in motions/teacher_motions.py (knee_bend_twist)")


KICK_FIRST_SHIFT_DEG = 8.0
"""The kick's quick first weight shift (deg of parallel roll, in 0.21 s); the rest of :data:`SHIFT_DEG`
follows while the knee rises."""

_KICK_POSE = {"hip": -48.0, "knee": -24.0, "foot": -57.0}
"""The kick itself: the thigh swung forward, the knee nearly straight (16° bent), the toes pointed."""

KICK_KEYS: tuple[Key, ...] = (
    Key(0.0, label="start"),
    Key(0.29, label="still"),                                                   # at home until here
    # quick shift onto the left foot
    Key(0.5, _leg(KICK_FIRST_SHIFT_DEG / SHIFT_DEG), label="shift"),
    Key(0.9375, _leg(1.0, hip=-38.0, knee=61.0, foot=2.0), label="knee up"),    # knee up, the shift completed
    # the leg drawn back behind the hip
    Key(1.3125, _leg(1.0, hip=12.0, knee=46.0, foot=26.0), label="wind-up"),
    # swinging through, foot just clear
    Key(1.625, _leg(1.0, hip=-16.0, knee=47.0, foot=23.0), label="swing"),
    Key(2.0, _leg(1.0, **_KICK_POSE), label="kick"),                            # kick: forward, toes pointed
    Key(2.125, _leg(1.0, **_KICK_POSE), label="hold"),
    # the leg drawn back under the hip
    Key(2.625, _leg(1.0, hip=-36.0, knee=56.0), label="draw back"),
    Key(3.0, _leg(1.0), label="foot down"),
    Key(3.5, label="home"),                                                     # weight back, home
    Key(END_S, label="end"),
)
"""The kick's keyframes (labelled; the library's ideal student kick puts Kondo's poses at the labelled times).

A dynamic kick at about Kondo's pace (``2HV013RC_Kick_Right.RCB`` takes 2.46 s, this one 3.21 s from the first
move to home): a quick weight shift (0.21 s), knee up, wind-up (the ankle pointed as far as HOAP-2's goes), a
swing through under the hip into a forward kick, back and down. Every joint stays within HOAP-2's servo speed
(5 rad/s). In the swing HOAP-2's foot, lifted from its crouched stance, passes about 2 cm above the floor
(1.7 cm at the lowest); the same joint offsets from KHR-2HV's straight-legged home lift its foot far less, so
a joint-for-joint copy drives its foot into the floor there (``motions/library/README.md``)."""


def kick() -> Motion:
    """The unstable experiment's kick: HOAP-2 shifts its weight quickly onto the left foot, draws the right
    knee up and the leg back, swings it through under the hip into a forward kick (knee nearly straight, toes
    pointed), draws the leg back, sets the foot down and shifts back, never moving its arms."""
    return keyframed(ROBOT, LEG_JOINTS, KICK_KEYS, "kick", role="test", derive=_derive_legs,
                     provenance="keyframes in motions/teacher_motions.py (kick)")


TEACHER_MOTIONS: dict[str, Callable[[], Motion]] = {
    "arm_raise_rotate": arm_raise_rotate,
    "arm_wave_cross": arm_wave_cross,
    "arm_test_reach": arm_test_reach,
    "knee_bend_twist": knee_bend_twist,
    "kick": kick,
}
"""Every teacher motion of the library by name."""


def teacher_motion(name: str) -> Motion:
    """The keyframed HOAP-2 motion ``name``; the error lists the valid names."""
    try:
        return TEACHER_MOTIONS[name]()
    except KeyError:
        raise MotionError(f"no teacher motion {name!r}; valid names: {', '.join(TEACHER_MOTIONS)}") from None
