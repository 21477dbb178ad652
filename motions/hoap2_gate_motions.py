"""Generated HOAP-2 test motions: a flat-footed squat and a two-arm sweep, both starting and ending at home.

They exercise the HOAP-2 model in its realism gates (``tests/test_gates_hoap2.py``) and can serve as teacher
motions. Angles are radians in the model's joint convention; every joint a motion does not list stays at
its ``home`` angle. Lengths are read from the compiled model, so the squat follows the model's kinematics.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from motions.motion import Motion, MotionError
from robots import RobotSpec, load

ROBOT = "hoap2"
LEGS = ("lleg", "rleg")
HIP_PITCH, KNEE, ANKLE_PITCH = "joint_3", "joint_4", "joint_5"
SQUAT_JOINTS: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEGS for j in (HIP_PITCH, KNEE, ANKLE_PITCH))
"""Columns of :func:`squat`: hip pitch, knee, ankle pitch of the left leg, then of the right leg."""
ARM_JOINTS: tuple[str, ...] = ("larm_joint_1", "larm_joint_2", "rarm_joint_1", "rarm_joint_2")
"""Columns of :func:`arm_sweep`: shoulder pitch and abduction of the left arm, then of the right arm."""


def _ramp(n: int) -> np.ndarray:
    """``(n,)`` smooth 0 → 1 profile (half cosine: zero velocity at both ends)."""
    if n < 2:
        return np.ones(max(n, 0))
    return 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, n))


def _segments(rate_hz: float, durations_s: tuple[float, ...]) -> list[int]:
    if rate_hz <= 0:
        raise MotionError(f"rate_hz must be > 0, got {rate_hz}")
    if any(d <= 0 for d in durations_s):
        raise MotionError(f"segment durations must be > 0 s, got {durations_s}")
    return [max(2, round(d * rate_hz) + 1) for d in durations_s]


def _leg_lengths(spec: RobotSpec, leg: str) -> tuple[float, float]:
    """Thigh (hip → knee) and shank (knee → ankle) lengths in m, from the model's joint anchors."""
    model = spec.model()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)  # zero pose: the legs hang straight
    anchor = {j: data.xanchor[model.joint(f"{leg}_{j}").id] for j in (HIP_PITCH, KNEE, ANKLE_PITCH)}
    return (float(np.linalg.norm(anchor[KNEE] - anchor[HIP_PITCH])),
            float(np.linalg.norm(anchor[ANKLE_PITCH] - anchor[KNEE])))


def _base_pitch_rad(spec: RobotSpec) -> float:
    """Forward pitch of the torso in the ``home`` keyframe (rotation about +y, rad)."""
    w, x, y, z = spec.home_qpos[3:7]
    return math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))


def flat_foot_leg_angles(spec: RobotSpec, leg: str, knee_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hip and ankle pitch ``(n,)`` for knee angles ``(n,)`` that keep the sole at its home orientation and
    the hip at its home horizontal offset over the ankle (torso orientation held at home).

    In the sagittal plane a leg segment at absolute pitch ``phi`` points along ``(-sin phi, -cos phi)``
    (x forward, z up). With thigh pitch ``phi1 = pelvis pitch + hip`` and shank pitch ``phi1 + knee``, the
    ankle's offset behind the hip is ``L1 sin phi1 + L2 sin(phi1 + knee)``, held at its home value; the foot
    keeps its home pitch if ``hip + knee + ankle`` does.
    """
    L1, L2 = _leg_lengths(spec, leg)
    i_hip, i_knee, i_ankle = (spec.index(f"{leg}_{j}") for j in (HIP_PITCH, KNEE, ANKLE_PITCH))
    hip0, knee0, ankle0 = spec.home_rad[[i_hip, i_knee, i_ankle]]
    # body_joint_1 turns about -y: it pitches the pelvis back relative to the torso.
    pelvis_pitch = _base_pitch_rad(spec) - spec.home_rad[spec.index("body_joint_1")]
    phi0 = pelvis_pitch + hip0
    offset = L1 * math.sin(phi0) + L2 * math.sin(phi0 + knee0)
    knee = np.asarray(knee_rad, dtype=float)
    a = L1 + L2 * np.cos(knee)
    b = L2 * np.sin(knee)
    r = np.hypot(a, b)
    if np.any(np.abs(offset) > r):
        raise MotionError(f"{leg}: knee angles too large to keep the hip over the ankle")
    phi1 = np.arcsin(offset / r) - np.arctan2(b, a)  # a sin(phi1) + b cos(phi1) = offset
    hip = phi1 - pelvis_pitch
    ankle = ankle0 - (hip - hip0) - (knee - knee0)
    return hip, ankle


def squat(rate_hz: float, knee_deg: float = 60.0, down_s: float = 2.0, up_s: float = 2.0,
          hold_s: float = 0.0) -> Motion:
    """A slow squat from home: both knees from their home angle (40°) to ``knee_deg`` and back.

    Hip and ankle pitch follow from :func:`flat_foot_leg_angles`, so the soles stay flat and the hips stay
    over the feet; the upper body sinks straight down. Each phase is a half-cosine ramp (zero velocity at
    its ends); ``hold_s`` holds the bottom pose between them.

    Returns:
        A :class:`Motion` of robot ``"hoap2"`` over :data:`SQUAT_JOINTS`, ``(frames, 6)`` radians.
    """
    spec = load(ROBOT)
    segs = _segments(rate_hz, (down_s, up_s) if hold_s <= 0 else (down_s, hold_s, up_s))
    knee_target = math.radians(knee_deg)
    lo, hi = spec.lower_rad[spec.index("lleg_joint_4")], spec.upper_rad[spec.index("lleg_joint_4")]
    if not lo <= knee_target <= hi:
        raise MotionError(f"knee_deg {knee_deg} is outside the knee range [{math.degrees(lo):.1f}, "
                          f"{math.degrees(hi):.1f}] deg")
    cols = []
    for leg in LEGS:
        knee0 = spec.home_rad[spec.index(f"{leg}_{KNEE}")]
        down = knee0 + (knee_target - knee0) * _ramp(segs[0])
        parts = [down]
        if hold_s > 0:
            parts.append(np.full(segs[1] - 1, knee_target))
        parts.append((knee_target + (knee0 - knee_target) * _ramp(segs[-1]))[1:])
        knee = np.concatenate(parts)
        hip, ankle = flat_foot_leg_angles(spec, leg, knee)
        cols += [hip, knee, ankle]
    return Motion(
        robot=ROBOT, joint_names=SQUAT_JOINTS, rate_hz=float(rate_hz), angles_rad=np.stack(cols, axis=1),
        name="hoap2_squat", provenance="generated: motions.hoap2_gate_motions.squat",
        meta={"knee_deg": knee_deg, "down_s": down_s, "up_s": up_s, "hold_s": hold_s},
    ).validate(spec)


def arm_sweep(rate_hz: float, raise_deg: float = 80.0, forward_deg: float = -30.0,
              segment_s: float = 2.0) -> Motion:
    """Both arms through a wide range, mirrored: a side raise, then a forward raise, each out and back.

    From home (arms down, shoulder pitch 90°, abduction ±10°): abduction out to ±``raise_deg`` (arms out
    to the sides) and back, then shoulder pitch from 90° to ``forward_deg`` (0° is horizontal forward,
    negative above it) and back. Each of the four moves lasts ``segment_s`` with a half-cosine profile.

    Returns:
        A :class:`Motion` of robot ``"hoap2"`` over :data:`ARM_JOINTS`, ``(frames, 4)`` radians.
    """
    spec = load(ROBOT)
    segs = _segments(rate_hz, (segment_s,) * 4)
    home = spec.home_rad[spec.indices(ARM_JOINTS)]  # (4,) L pitch, L abduction, R pitch, R abduction
    raise_rad = math.radians(raise_deg)
    forward_rad = math.radians(forward_deg)
    side = home.copy()
    side[1], side[3] = raise_rad, -raise_rad
    front = home.copy()
    front[0] = front[2] = forward_rad
    keys = [home, side, home, front, home]
    parts = [keys[0][None, :]]
    for k, n in enumerate(segs):
        s = _ramp(n)[1:, None]
        parts.append(keys[k] + (keys[k + 1] - keys[k]) * s)
    return Motion(
        robot=ROBOT, joint_names=ARM_JOINTS, rate_hz=float(rate_hz), angles_rad=np.concatenate(parts),
        name="hoap2_arm_sweep", provenance="generated: motions.hoap2_gate_motions.arm_sweep",
        meta={"raise_deg": raise_deg, "forward_deg": forward_deg, "segment_s": segment_s},
    ).validate(spec)
