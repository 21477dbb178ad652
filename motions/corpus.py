"""The corpus of real motions: Kondo's on-feet KHR-2HV sample motions, each with a synthetic HOAP-2 teacher.

Every corpus motion is one of Kondo's own ``.RCB`` files (``motions/library/sources/``, Apache-2.0, see the
``LICENSE`` and ``README.md`` there), motions the real KHR-2HV performs on its feet. Its **ideal imitation**
(``<name>.khr2hv.json``) is that file played under the strict RCB timing model and sampled at
:data:`RATE_HZ`: the real robot's motion. Its **teacher** (``<name>.hoap2.json``) is synthetic: the ideal
retargeted onto HOAP-2 by the project's retargeter (:func:`motions.retarget.retarget`, what ``imitate retarget
--student hoap2`` does: the same limb directions relative to each robot's home pose). So the corpus asks a
conversion matrix to undo a retargeting it never sees, on motions that really work on the student.

The library build (:mod:`tools.library_build`, run from a checkout) writes the files; :mod:`motions.library`
lists them with ``role == "corpus"``. This module is only the table of what the corpus holds and the questions
asked of it (which motions, which joints move); it imports nothing heavy.
"""

from __future__ import annotations

from dataclasses import dataclass

ROLE = "corpus"
"""The library role of every corpus motion."""

RATE_HZ = 16.0
"""Frame rate of the corpus files (the paper's 16 Hz)."""

MOVING_TOLERANCE_RAD = 1e-6
"""A joint *moves* in a motion when its angle's range over the frames exceeds this (rad)."""


@dataclass(frozen=True)
class CorpusMotion:
    """One corpus motion: its library name, Kondo's file it comes from, and what it is."""

    name: str
    rcb: str
    description: str


CORPUS: tuple[CorpusMotion, ...] = (
    CorpusMotion("walk_forward", "2HV001RC_Walk_Forward.RCB", "walking forward"),
    CorpusMotion("step_back", "2HV002RC_Step_Back.RCB", "stepping back"),
    CorpusMotion("walk_left_diag", "2HV003RC_Walk_Left_Diag.RCB", "walking diagonally forward, to the left"),
    CorpusMotion("walk_right_diag", "2HV004RC_Walk_Right_Diag.RCB",
                 "walking diagonally forward, to the right"),
    CorpusMotion("side_step_left", "2HV005RC_Side_Step_Left.RCB", "a side step to the left"),
    CorpusMotion("side_step_right", "2HV006RC_Side_Step_Right.RCB", "a side step to the right"),
    CorpusMotion("turn_left", "2HV007RC_Turn_Left.RCB", "a turn on the spot to the left"),
    CorpusMotion("turn_right", "2HV008RC_Turn_Right.RCB", "a turn on the spot to the right"),
    CorpusMotion("bow", "2HV011RC_Bow.RCB", "a bow"),
    CorpusMotion("kick_left", "2HV012RC_Kick_Left.RCB", "a kick with the left leg"),
    CorpusMotion("kick_right", "2HV013RC_Kick_Right.RCB",
                 "a kick with the right leg (the paper kick's source)"),
    CorpusMotion("punch_right", "2HV019RC_Punch_Right.RCB", "a punch with the right arm"),
    CorpusMotion("punch_left", "2HV020RC_Punch_Left.RCB", "a punch with the left arm"),
    CorpusMotion("happy", "2HV022RC_Happy.RCB", "a happy gesture (the arms; the legs stay still)"),
)
"""Kondo's files that the real robot plays on its feet, one motion each (the remote-control ``RC`` set).

Left out: the stand-ups, cartwheels, push-ups and "Sorry" (the robot lies down or turns over), the start-up
and "Free" poses (no motion), the demo scenario (a sequence of the others), and the five files without ``RC``
(``2HV001_Walk_forward``, ``2HV002_Walk_backward``, ``2HV003_Walk_oblique_left``, ``2HV006_SideStep_Right``,
``2HV012_Kick_Left``): earlier versions of motions that are here, which would put near copies of a motion on
both sides of a cross-validation fold."""


def names() -> tuple[str, ...]:
    """The corpus motions' library names, in corpus order."""
    return tuple(c.name for c in CORPUS)


def get(name: str) -> CorpusMotion:
    """The corpus entry ``name``; the error lists the corpus."""
    for c in CORPUS:
        if c.name == name:
            return c
    raise KeyError(f"no corpus motion {name!r}; corpus motions: {', '.join(names())}")


NOT_CARRIED: tuple[str, ...] = ("Head",)
"""Student joints that move in some ideal but in no teacher: the retargeter aims limbs, not the head, so the
synthetic teachers keep their heads still and no matrix can learn Kondo's head moves. Left out of the
whole-body conversion (they stay at home, and the concordance does not count them)."""


def joints(robot: str) -> tuple[str, ...]:
    """The joints of ``robot`` that move in some corpus motion, in the robot's joint order, less
    :data:`NOT_CARRIED`: the whole-body conversion's joints (21 HOAP-2 teacher × 16 KHR-2HV student). For
    HOAP-2 and KHR-2HV they come from the library manifest, whichever is teacher; for another robot (an added
    one) from its retargeted corpus motions (:func:`motions.library.moving_joints`)."""
    import robots
    from motions import library

    moving = set(library.moving_joints(names(), robot, MOVING_TOLERANCE_RAD)) - set(NOT_CARRIED)
    return tuple(j for j in robots.load(robot).joint_names if j in moving)
