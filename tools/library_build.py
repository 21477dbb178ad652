"""Rebuild the motion library (``motions/library/``) from its sources, byte for byte.

``python -m tools.library_build`` writes every ``<name>.<robot>.json`` and ``manifest.json``;
``--out DIR`` writes them elsewhere and ``--check`` compares a fresh build with the committed files (exit
status 1 and the differing files named if they differ).

Sources, all in the repository:

- teacher (HOAP-2) motions: the keyframes of :mod:`motions.teacher_motions`;
- ideal student (KHR-2HV) imitations of the arm motions and of ``knee_bend_twist``: the teacher motion
  retargeted with :func:`motions.retarget.retarget` (what ``imitate retarget`` does), then, for
  ``knee_bend_twist``, the adjustment of :func:`one_foot_adjustment`;
- the ideal student kick: Kondo's ``2HV013RC_Kick_Right.RCB`` (``library/sources/``), its keyframes put at
  the times of the teacher kick's matching keys (:func:`ideal_kick`);
- the corpus (:mod:`motions.corpus`): each ideal is one of Kondo's files in ``library/sources/`` played under
  the strict timing model at 16 Hz (:func:`corpus_ideal`), each teacher that ideal retargeted onto HOAP-2
  with the balanced retargeter (:func:`corpus_teacher`), a synthetic teacher.

The ideal imitations' angles are rounded to :data:`DECIMALS` decimals of a radian before writing, so that
a last-bit difference between two machines' linear algebra (the retargeting's solves) does not change the
files; so are the corpus teachers, which are retargeted too. The paper's teacher motions are not rounded: they
are plain IEEE arithmetic on the keyframes, the same on every machine, and rounding them would break the exact
relations between their columns (a level foot: hip + knee + ankle pitch = 0; a parallel weight shift: equal
hip and ankle rolls), which a least-squares fit must see as exact.

(About 550 lines: one build script, each ideal's recipe beside the table and the build loop that write it,
so that the library's provenance reads in one file; nothing at run time imports it.)
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

import robots
from engine.sim import SimConfig, Simulator
from motions import canonical
from motions import corpus as corpus_table
from motions import teacher_motions as tm
from motions.balance_retarget import CONTACTS, balanced_retarget
from motions.channels import KHR2HV_JOINTS
from motions.formats import motion_to_json
from motions.library import LIBRARY_DIR, MANIFEST, MANIFEST_FORMAT, MANIFEST_VERSION
from motions.motion import Motion
from motions.rcb import load_trajectory, play, read_rcb
from motions.retarget import retarget

DECIMALS = 10
"""Decimals of a radian kept in the ideal imitations' files (1e-10 rad)."""
BALANCED_TEACHERS = True
"""Build the corpus teachers with the balanced retargeter (:func:`corpus_teacher`); False: the kinematic
retarget they were built with until 2026-12-22 (:func:`corpus_teacher_kinematic`; the corpus numbers of
``docs/retargeting.md`` compare the two)."""

SOURCES_DIR = LIBRARY_DIR / "sources"
KONDO_KICK = "2HV013RC_Kick_Right.RCB"
"""Kondo's right kick (the teacher kicks with its right leg, as in the paper): the basis of the ideal kick."""

ARM_STUDENT_JOINTS: tuple[str, ...] = ("Left_Shoulder", "Left_Arm1", "Right_Shoulder", "Right_Arm1")
"""The arm experiments' student joints: both shoulders' pitch and roll (abduction)."""

LEG_STUDENT_JOINTS: tuple[str, ...] = (
    "Right_Leg1", "Right_leg3", "Right_Ankle", "Left_Hip", "Right_Hip", "Left_Foot", "Right_Foot",
    "Left_Arm1",
)
"""The unstable experiment's 8 student joints: the same roles as the teacher's 7 (right hip pitch, knee,
ankle pitch; both hip rolls and ankle rolls) and the left arm's roll, the balancing arm of Kondo's kick
(KHR-2HV abducts it while its right foot is off the floor)."""

FOOT_CLEAR_M = 0.01
"""Right-sole clearance (m) above which the KHR-2HV counts as standing on its left foot alone."""


@dataclass(frozen=True)
class LibraryMotion:
    """One library motion: what it is for and which joints its experiments use."""

    name: str
    role: str
    experiments: tuple[str, ...]
    teacher_joints: tuple[str, ...]
    student_joints: tuple[str, ...]
    description: str


LIBRARY: tuple[LibraryMotion, ...] = (
    LibraryMotion("arm_raise_rotate", "train", ("stable", "double"), tm.ARM_JOINTS, ARM_STUDENT_JOINTS,
                  "both arms rise forward and circle twice (the stable experiment's training motion)"),
    LibraryMotion("arm_wave_cross", "train", ("double",), tm.ARM_JOINTS, ARM_STUDENT_JOINTS,
                  "arms out to the sides, wave in opposition, swing forward until the hands meet"),
    LibraryMotion("arm_test_reach", "test", ("stable", "double"), tm.ARM_JOINTS, ARM_STUDENT_JOINTS,
                  "one arm reaches up and forward while the other swings out, then they trade (test only)"),
    LibraryMotion("knee_bend_twist", "train", ("unstable",), tm.LEG_JOINTS, LEG_STUDENT_JOINTS,
                  "weight onto the left foot, the right knee rises, circles, bends and stretches, twice"),
    LibraryMotion("kick", "test", ("unstable",), tm.LEG_JOINTS, LEG_STUDENT_JOINTS,
                  "a right-leg kick; HOAP-2 keeps its arms still, KHR-2HV balances with its left arm"),
)


def _rounded(m: Motion) -> Motion:
    return m.with_(angles_rad=np.round(m.angles_rad, DECIMALS))


def teacher(name: str) -> Motion:
    """The teacher motion ``name``, as stored in the library."""
    if name in corpus_table.names():
        return corpus_teacher(name)
    return tm.teacher_motion(name)


# ---------------------------------------------------------------------------------------------- arms
def ideal_arm(name: str) -> Motion:
    """The ideal student version of an arm motion: the retargeted upper-arm directions, unadjusted.

    KHR-2HV's shoulder (pitch, then roll) points its upper arm exactly where HOAP-2's (pitch, then
    abduction) points, within the limits, so the retargeted arms need no correction.
    """
    t = tm.teacher_motion(name)
    m, rep = retarget(t, "khr2hv", joints=ARM_STUDENT_JOINTS)
    prov = (f"retargeted from {name}.hoap2 with 'imitate retarget --joints {' '.join(ARM_STUDENT_JOINTS)}' "
            f"(home-relative upper-arm directions); not adjusted")
    return _rounded(m.with_(provenance=prov,
                            meta={"retarget_worst_error_deg": round(float(rep.worst_error_deg.max()), 2)}))


# ---------------------------------------------------------------------------------------------- knee
def _kondo_steps() -> dict[str, np.ndarray]:
    """Target pose (deg, khr2hv joint order) after each played item of Kondo's kick, by item name."""
    pb = play(read_rcb(SOURCES_DIR / KONDO_KICK))
    spec = robots.load("khr2hv")
    cols = [KHR2HV_JOINTS.index(j) for j in spec.joint_names]
    return {s.name: s.targets_deg[cols] for s in pb.steps}


ONE_FOOT_JOINTS: tuple[str, ...] = ("Left_Hip", "Left_Foot", "Right_Hip", "Right_Foot")


def kondo_one_foot_deltas() -> dict[str, float]:
    """How Kondo's kick changes the roll joints when the right foot leaves the floor (deg): item "Dribble A"
    (right knee up) minus item "Kick Right 01" (weight shifted, both feet down)."""
    steps = _kondo_steps()
    spec = robots.load("khr2hv")
    d = steps["Dribble A"] - steps["Kick Right 01"]
    return {j: round(float(d[spec.index(j)]), 6) for j in ONE_FOOT_JOINTS}


def right_foot_clearance_m(motion: Motion) -> np.ndarray:
    """``(frames,)`` height (m) of the right sole above the left sole along the torso's up axis at the home
    orientation (the lowest corner of each sole box, geoms ``right_sole`` / ``left_sole``; either robot)."""
    spec = robots.load(motion.robot)
    model = spec.model()
    data = mujoco.MjData(model)
    data.qpos[:] = spec.home_qpos
    full = motion.full(spec)
    soles = [model.geom(g).id for g in ("left_sole", "right_sole")]
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    out = np.empty(motion.frames)
    for f in range(motion.frames):
        data.qpos[spec.qpos_adr] = full[f]
        mujoco.mj_kinematics(model, data)
        low = []
        for g in soles:
            pts = data.geom_xpos[g] + (corners * model.geom_size[g]) @ data.geom_xmat[g].reshape(3, 3).T
            low.append(float(pts[:, 2].min()))
        out[f] = low[1] - low[0]
    return out


def leg_length_m(robot: str) -> float:
    """Hip-pitch axis to ankle-pitch axis of the right leg at the zero pose (m)."""
    spec = robots.load(robot)
    model = spec.model()
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    hip, ankle = {"hoap2": ("rleg_joint_3", "rleg_joint_5"), "khr2hv": ("Right_Leg1", "Right_Ankle")}[robot]
    return float(np.linalg.norm(data.xanchor[model.joint(hip).id] - data.xanchor[model.joint(ankle).id]))


RIGHT_LEG_PITCH: tuple[str, ...] = ("Right_Leg1", "Right_leg3", "Right_Ankle")


def foot_lift_adjustment(student: Motion, teacher: Motion) -> tuple[Motion, dict[str, Any]]:
    """Bend the student's right leg further where its foot would clear the floor less, in proportion to its
    leg length, than the teacher's does.

    Why: matching directions relative to home copies how far each segment turns, but HOAP-2 turns its
    thigh and shank from a crouch (hip −20°, knee 40°) and KHR-2HV from straight legs, and the same turn
    lifts a foot much less from straight: the retargeted KHR-2HV foot clears the floor by a third or less
    of what its leg length calls for. An animator lifts it. Per frame, the right leg's three pitch angles
    (offsets from home; scaling all three keeps the foot's pitch) are scaled by the factor ``1 <= s <= 4``
    that makes the clearance ``teacher clearance × (student leg / teacher leg)``, found by bisection (where
    even ``s = 4`` falls short, at the very start of a lift, ``s = 4``).
    """
    ratio = leg_length_m(student.robot) / leg_length_m(teacher.robot)
    target = np.maximum(right_foot_clearance_m(teacher), 0.0) * ratio
    spec = robots.load(student.robot)
    cols = [student.joint_names.index(j) for j in RIGHT_LEG_PITCH]
    home = spec.home_rad[spec.indices(RIGHT_LEG_PITCH)]
    lo, hi = spec.lower_rad[spec.indices(RIGHT_LEG_PITCH)], spec.upper_rad[spec.indices(RIGHT_LEG_PITCH)]
    a = student.angles_rad.copy()

    def scaled(f: int, k: float) -> np.ndarray:
        return np.clip(home + k * (student.angles_rad[f, cols] - home), lo, hi)

    def clearance(f: int, k: float) -> float:
        row = student.angles_rad[f].copy()
        row[cols] = scaled(f, k)
        return float(right_foot_clearance_m(student.with_(angles_rad=row[None]))[0])

    factors = np.ones(student.frames)
    now = right_foot_clearance_m(student)
    for f in range(student.frames):
        if target[f] <= now[f] or target[f] <= 0.0:
            continue
        k_lo, k_hi = 1.0, 4.0
        if clearance(f, k_hi) < target[f]:
            k_lo = k_hi
        else:
            for _ in range(40):
                mid = 0.5 * (k_lo + k_hi)
                k_lo, k_hi = (mid, k_hi) if clearance(f, mid) < target[f] else (k_lo, mid)
        factors[f] = k_lo
        a[f, cols] = scaled(f, k_lo)
    note = {"leg_length_ratio": round(ratio, 4), "max_lift_factor": round(float(factors.max()), 3),
            "teacher_max_clearance_m": round(float(target.max() / ratio), 4)}
    return student.with_(angles_rad=a), note


def one_foot_adjustment(motion: Motion) -> tuple[Motion, dict[str, Any]]:
    """Give a retargeted KHR-2HV leg motion Kondo's one-foot stance: while the right foot is in the air,
    the roll joints move by :func:`kondo_one_foot_deltas`, scaled by ``u = smoothstep(clearance / 1 cm)``.

    Why: the retargeting copies HOAP-2's parallel weight shift, which keeps both feet parallel to the
    floor even when the right foot is off it. Kondo's animators do otherwise: once the foot is up, the
    stance ankle rolls further out and the stance hip rolls back (the torso leans over the stance foot),
    and the lifted foot relaxes its roll. A careful animator of this robot does what its maker does.
    """
    deltas = kondo_one_foot_deltas()
    clear = right_foot_clearance_m(motion)
    x = np.clip(clear / FOOT_CLEAR_M, 0.0, 1.0)
    u = x * x * (3 - 2 * x)
    a = motion.angles_rad.copy()
    for j, dd in deltas.items():
        a[:, motion.joint_names.index(j)] += np.radians(dd) * u
    note = {"one_foot_deltas_deg": deltas, "foot_clear_m": FOOT_CLEAR_M,
            "frames_on_one_foot": int((u > 0.5).sum())}
    return motion.with_(angles_rad=a), note


def ideal_knee_bend_twist() -> Motion:
    """The ideal student ``knee_bend_twist``: the leg directions retargeted onto the 7 leg joints, then
    :func:`foot_lift_adjustment` and :func:`one_foot_adjustment`; the left arm (the 8th joint) stays at home,
    as the teacher's arms do."""
    t = tm.knee_bend_twist()
    legs = LEG_STUDENT_JOINTS[:-1]
    m, rep = retarget(t, "khr2hv", joints=legs)
    spec = robots.load("khr2hv")
    arm = np.full((m.frames, 1), spec.home_rad[spec.index("Left_Arm1")])
    m8 = m.with_(joint_names=LEG_STUDENT_JOINTS, angles_rad=np.hstack([m.angles_rad, arm]))
    lifted, lift_note = foot_lift_adjustment(m8, t)
    adjusted, note = one_foot_adjustment(lifted)
    prov = (f"retargeted from knee_bend_twist.hoap2 with 'imitate retarget --joints {' '.join(legs)}' "
            f"(home-relative thigh, shank and foot directions), then adjusted: the right foot lifted in "
            f"proportion to the leg length (tools.library_build.foot_lift_adjustment) and Kondo's one-foot "
            f"stance from {KONDO_KICK} (one_foot_adjustment); Left_Arm1 at home")
    meta = {"retarget_worst_error_deg": round(float(rep.worst_error_deg.max()), 2), **lift_note, **note}
    return _rounded(adjusted.validate(spec).with_(provenance=prov, meta=meta))


# ---------------------------------------------------------------------------------------------- kick
KONDO_KICK_ITEMS: tuple[str, ...] = (
    "Kick Right 01", "Dribble A", "Dribble B", "Dribble C", "Dribble D", "Kick Right 02", "Kick Right 03",
    "HomePos",
)
"""Kondo's kick items in playback order."""

KONDO_AT_KICK_KEY: dict[str, str] = {
    "shift": "Kick Right 01",   # weight shifted, both feet down
    "knee up": "Dribble A",     # right knee up, the left arm out
    "wind-up": "Dribble B",     # (Kondo holds the knee-up pose)
    "kick": "Dribble C",        # the kick, the left arm forward
    "hold": "Dribble D",
    "draw back": "Kick Right 02",
    "foot down": "Kick Right 03",
    "home": "HomePos",
}
"""The Kondo pose the ideal kick takes at each labelled key of the teacher kick
(:data:`motions.teacher_motions.KICK_KEYS`), in playback order."""

KICK_HOME_KEYS: tuple[str, ...] = ("start", "still", "end")
"""Teacher kick keys at which the ideal is at home too."""

KICK_TEACHER_ONLY_KEYS: tuple[str, ...] = ("swing",)
"""Teacher kick keys with no Kondo counterpart (the teacher's swing through under the hip): the ideal
interpolates across them."""


def ideal_kick_keys() -> list[tuple[float, str]]:
    """``(time s, Kondo item or "" for home)`` of the ideal kick's keys, from the teacher kick's labelled
    keys; raises ``ValueError`` naming a label this mapping does not know or an item out of Kondo's order."""
    out: list[tuple[float, str]] = []
    for k in tm.KICK_KEYS:
        if k.label in KONDO_AT_KICK_KEY:
            out.append((k.t_s, KONDO_AT_KICK_KEY[k.label]))
        elif k.label in KICK_HOME_KEYS:
            out.append((k.t_s, ""))
        elif k.label not in KICK_TEACHER_ONLY_KEYS:
            known = (*KONDO_AT_KICK_KEY, *KICK_HOME_KEYS, *KICK_TEACHER_ONLY_KEYS)
            raise ValueError(f"teacher kick key at {k.t_s} s has label {k.label!r}; known labels: "
                             f"{', '.join(known)}")
    items = tuple(i for _, i in out if i)
    if items != KONDO_KICK_ITEMS:
        raise ValueError(f"the teacher kick's labelled keys give Kondo's items in the order {items}, "
                         f"expected {KONDO_KICK_ITEMS}")
    return out


def ideal_kick() -> Motion:
    """The ideal student kick: Kondo's Kick_Right, every one of its 8 played poses put at the time of the
    matching labelled teacher kick key (:data:`KONDO_AT_KICK_KEY`: weight shift, knee up, wind-up, kick,
    hold, draw back, foot down, home), home where the teacher is at home, and joined by the same
    interpolation as the teacher's keyframes (:func:`motions.teacher_motions.pchip`). All 17 joints, Kondo's
    arms included."""
    spec = robots.load("khr2hv")
    pb = play(read_rcb(SOURCES_DIR / KONDO_KICK))
    names = tuple(s.name for s in pb.steps)
    if names != KONDO_KICK_ITEMS:
        raise ValueError(f"{SOURCES_DIR / KONDO_KICK}: expected the items {KONDO_KICK_ITEMS}, played {names}")
    cols = [KHR2HV_JOINTS.index(j) for j in spec.joint_names]
    pose = {s.name: np.radians(s.targets_deg[cols]) for s in pb.steps}
    keys = ideal_kick_keys()
    key_times = np.array([t for t, _ in keys])
    poses = np.array([pose[i] if i else np.zeros(len(cols)) for _, i in keys])
    t = np.arange(tm.FRAMES) / tm.RATE_HZ
    angles = np.stack([tm.pchip(key_times, poses[:, j], t) for j in range(spec.dof)], axis=1)
    prov = (f"Kondo's {KONDO_KICK} (sample motion of the real KHR-2HV, from the Webots repository, "
            "Apache-2.0): its 8 played poses placed at the times of the teacher kick's matching keys and "
            "joined by the teacher's interpolation (tools.library_build.ideal_kick)")
    meta = {"source_rcb": KONDO_KICK, "kondo_items": list(KONDO_KICK_ITEMS),
            "key_times_s": [round(float(x), 6) for x, i in keys if i],
            "kondo_duration_s": round(float(pb.duration_s), 6)}
    m = Motion(robot="khr2hv", joint_names=spec.joint_names, rate_hz=tm.RATE_HZ, angles_rad=angles,
               name="kick", role="test", provenance=prov, meta=meta)
    return _rounded(m.validate(spec))


IDEALS: dict[str, Callable[[], Motion]] = {
    "arm_raise_rotate": lambda: ideal_arm("arm_raise_rotate"),
    "arm_wave_cross": lambda: ideal_arm("arm_wave_cross"),
    "arm_test_reach": lambda: ideal_arm("arm_test_reach"),
    "knee_bend_twist": ideal_knee_bend_twist,
    "kick": ideal_kick,
}
"""The builder of each motion's ideal student imitation."""


def ideal(name: str) -> Motion:
    """The ideal student imitation of library motion ``name``, as stored in the library."""
    if name in corpus_table.names():
        return corpus_ideal(name)
    if name not in IDEALS:
        raise KeyError(f"no ideal imitation of {name!r}; motions: "
                       f"{', '.join((*IDEALS, *corpus_table.names()))}")
    return IDEALS[name]()


# ---------------------------------------------------------------------------------------------- corpus
def corpus_ideal(name: str) -> Motion:
    """The corpus motion ``name``'s ideal imitation: Kondo's file played under the strict RCB timing model
    (:func:`motions.rcb.load_trajectory`) and sampled at :data:`motions.corpus.RATE_HZ`, all 17 joints (rad),
    from HomePos at t = 0 to the end of the last item's hold. Not adjusted: the real robot's motion."""
    c = corpus_table.get(name)
    spec = robots.load("khr2hv")
    m = load_trajectory(SOURCES_DIR / c.rcb, rate_hz=corpus_table.RATE_HZ)
    angles = m.select(spec.joint_names, spec)
    prov = (f"Kondo's {c.rcb} (sample motion of the real KHR-2HV, from the Webots repository, Apache-2.0) "
            f"played under the strict RCB timing model and sampled at {corpus_table.RATE_HZ:g} Hz; not "
            "adjusted")
    meta = {"source_rcb": c.rcb, "rcb_name": m.meta["rcb_name"], "rcb_duration_s": m.meta["rcb_duration_s"],
            "keyframe_times_s": m.meta["keyframe_times_s"]}
    out = Motion(robot="khr2hv", joint_names=spec.joint_names, rate_hz=corpus_table.RATE_HZ,
                 angles_rad=angles,
                 name=name, role=corpus_table.ROLE, provenance=prov, meta=meta)
    return _rounded(out.validate(spec))


def _balanced_teacher(name: str, contacts: str) -> tuple[Motion, float]:
    """The balanced HOAP-2 teacher of ``name`` with the feet's contacts from ``contacts`` (one of
    :data:`motions.balance_retarget.CONTACTS`), rounded, and its pose correction (deg RMS over joints)."""
    spec = robots.load("hoap2")
    m, rep = balanced_retarget(corpus_ideal(name), "hoap2", joints=spec.joint_names, froude=False,
                               contacts=contacts)
    full = Motion.from_full(spec, m.full(spec), m.rate_hz)
    prov = (f"synthetic: {name}.khr2hv (Kondo's {corpus_table.get(name).rcb}) retargeted onto HOAP-2 with "
            f"'imitate retarget --student hoap2 --no-froude' solving all 25 joints, the pelvis pitch "
            f"body_joint_1 too (home-relative directions of the arm and leg segments, then balanced with the "
            f"feet's contacts from the {contacts}: pose correction {rep.overall_rms_deg:.2f} deg RMS over "
            f"joints, servo compensation {rep.compensation_overall_rms_deg:.2f} deg RMS, per joint in meta)")
    kin = rep.kinematic
    meta = {"retarget_worst_error_deg": round(float(kin.worst_error_deg.max()), 2),
            "retarget_mean_error_deg": round(float(kin.mean_error_deg.mean()), 3),
            "balance_contacts": contacts,
            "balance_correction_rms_deg": {j: round(v, 2) for j, v in rep.correction_rms_deg.items()},
            "servo_compensation_rms_deg": {j: round(v, 2) for j, v in rep.compensation_rms_deg.items()}}
    out = _rounded(full.with_(name=name, role=corpus_table.ROLE, provenance=prov, meta=meta).validate(spec))
    return out, rep.overall_rms_deg


def corpus_teacher(name: str) -> Motion:
    """The corpus motion ``name``'s synthetic HOAP-2 teacher: its ideal retargeted onto HOAP-2 with the
    balanced retargeter :func:`motions.balance_retarget.balanced_retarget` (``imitate retarget --student
    hoap2 --no-froude``: every arm and leg segment's direction relative to home, then stance feet fixed, the
    ZMP kept inside the soles, collision and servo limits, the servo compensation), solving all 25 joints
    (the pelvis pitch too), at the ideal's timing (no Froude scaling: teacher and ideal are frame pairs),
    rounded to :data:`DECIMALS` like the ideals.

    Built twice, with the feet's contacts from the reference and from Kondo's motion on KHR-2HV
    (:data:`motions.balance_retarget.CONTACTS`); kept: the one that stands in the nominal simulation
    (:class:`engine.sim.Simulator`, HOAP-2's defaults), and of two that both stand or both fall the smaller
    pose correction (ties: the reference's)."""
    if not BALANCED_TEACHERS:
        return corpus_teacher_kinematic(name)
    built = [_balanced_teacher(name, c) for c in CONTACTS]
    with Simulator("hoap2", SimConfig()) as sim:
        falls = [sim.trace(m.full(sim.spec), m.rate_hz)[0].fell for m, _ in built]
    best = min(range(len(built)), key=lambda i: (falls[i], built[i][1], i))
    return built[best][0]


def corpus_teacher_kinematic(name: str) -> Motion:
    """The corpus teacher as built before the balanced retargeter (``BALANCED_TEACHERS = False``): Kondo's
    motion retargeted kinematically (:func:`motions.retarget.retarget`, all 25 joints), rounded."""
    spec = robots.load("hoap2")
    m, rep = retarget(corpus_ideal(name), "hoap2", joints=spec.joint_names)
    full = Motion.from_full(spec, m.full(spec), m.rate_hz)
    prov = (f"synthetic: {name}.khr2hv (Kondo's {corpus_table.get(name).rcb}) retargeted onto HOAP-2 with "
            f"'imitate retarget --student hoap2' solving all 25 joints, the pelvis pitch body_joint_1 too "
            f"(home-relative directions of the arm and leg segments)")
    meta = {"retarget_worst_error_deg": round(float(rep.worst_error_deg.max()), 2),
            "retarget_mean_error_deg": round(float(rep.mean_error_deg.mean()), 3)}
    return _rounded(full.with_(name=name, role=corpus_table.ROLE, provenance=prov, meta=meta).validate(spec))


def moving_joints(m: Motion) -> tuple[str, ...]:
    """The joints of ``m`` whose angle's range exceeds :data:`motions.corpus.MOVING_TOLERANCE_RAD`."""
    span = np.ptp(m.angles_rad, axis=0)
    return tuple(j for j, s in zip(m.joint_names, span, strict=True) if s > corpus_table.MOVING_TOLERANCE_RAD)


# ---------------------------------------------------------------------------------------------- build
def file_name(name: str, robot: str) -> str:
    return f"{name}.{robot}.json"


def build(out_dir: str | Path = LIBRARY_DIR) -> list[Path]:
    """Write every library motion and the manifest into ``out_dir``; returns the files written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    rows: list[dict[str, Any]] = []
    for lm in LIBRARY:
        motions = {"hoap2": teacher(lm.name), "khr2hv": ideal(lm.name)}
        for robot, m in motions.items():
            m = m.with_(name=lm.name, role=lm.role)
            p = out / file_name(lm.name, robot)
            p.write_text(motion_to_json(m), encoding="utf-8")
            written.append(p)
        t = motions["hoap2"]
        rows.append({
            "name": lm.name,
            "description": lm.description,
            "role": lm.role,
            "experiments": list(lm.experiments),
            "robots": list(motions),
            "files": {r: file_name(lm.name, r) for r in motions},
            "frames": t.frames,
            "duration_s": t.duration_s,
            "rate_hz": t.rate_hz,
            "teacher_joints": list(lm.teacher_joints),
            "student_joints": list(lm.student_joints),
            "provenance": {r: m.provenance for r, m in motions.items()},
        })
    for c in corpus_table.CORPUS:
        ideal_m = corpus_ideal(c.name)
        teacher_m = corpus_teacher(c.name)
        motions = {"hoap2": teacher_m, "khr2hv": ideal_m}
        for robot, m in motions.items():
            p = out / file_name(c.name, robot)
            p.write_text(motion_to_json(m), encoding="utf-8")
            written.append(p)
        rows.append({
            "name": c.name,
            "description": c.description,
            "role": corpus_table.ROLE,
            "experiments": ["corpus"],
            "robots": list(motions),
            "files": {r: file_name(c.name, r) for r in motions},
            "frames": ideal_m.frames,
            "duration_s": ideal_m.duration_s,
            "rate_hz": ideal_m.rate_hz,
            "teacher_joints": list(moving_joints(teacher_m)),
            "student_joints": list(moving_joints(ideal_m)),
            "source_rcb": c.rcb,
            "provenance": {r: m.provenance for r, m in motions.items()},
        })
    manifest = {"format": MANIFEST_FORMAT, "version": MANIFEST_VERSION,
                "built_by": "python -m tools.library_build", "motions": rows}
    mp = out / MANIFEST
    mp.write_text(canonical.dumps(manifest, indent=2) + "\n", encoding="utf-8")
    written.append(mp)
    return written


def differences(committed: str | Path = LIBRARY_DIR) -> list[str]:
    """Names of the library files a fresh build would change (empty: the committed files are reproduced)."""
    with tempfile.TemporaryDirectory() as tmp:
        fresh = build(tmp)
        diff = []
        for p in fresh:
            old = Path(committed) / p.name
            if not old.is_file() or old.read_bytes() != p.read_bytes():
                diff.append(p.name)
        return diff


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.library_build", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=LIBRARY_DIR, help=f"folder to write (default: {LIBRARY_DIR})")
    ap.add_argument("--check", action="store_true", help="compare a fresh build with the committed files")
    args = ap.parse_args(argv)
    if args.check:
        diff = differences(args.out)
        if diff:
            print("library files a rebuild would change: " + ", ".join(diff), file=sys.stderr)
            return 1
        print(f"{args.out}: every library file is reproduced byte for byte")
        return 0
    for p in build(args.out):
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
