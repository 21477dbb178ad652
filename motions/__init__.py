"""Motions: the :class:`Motion` type, file codecs (RCB, HOAP-2 CSV, CSV/JSON/NPZ) and the motion library."""

from motions.io import user_library_dir
from motions.motion import Motion, MotionError

__all__ = ["Motion", "MotionError", "user_library_dir"]
