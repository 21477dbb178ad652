"""imitate's own motion files: :class:`~motions.motion.Motion` to and from JSON, CSV and NPZ, one module per
format (``json_file``, ``csv_file``, ``npz_file``) and one header contract for all three (``header``).

- **JSON** (``.json``): one object with the header fields and ``angles_rad`` ``(frames, joints)`` in
  radians, written one frame per line.
- **CSV** (``.csv``): ``#`` comment lines stating the header fields, then the row ``time_s,<joint>,...``
  and one row per frame: the time in seconds (``i / rate_hz``), then the joint angles in **radians**.
- **NPZ** (``.npz``): arrays ``angles_rad`` ``(frames, joints)`` float64, ``joint_names`` (unicode) and
  ``header`` (a JSON string with the other header fields), read without pickles.

The header (:mod:`motions.formats.header`): ``format`` and ``version`` (1 … :data:`VERSION`), ``robot``,
``joint_names``, ``rate_hz``, and optional ``name``, ``role``, ``provenance``, ``meta``. Every reader
checks it with :func:`~motions.formats.header.check_header`, with the same rules and messages, placed on the
file's line where the format has lines.

Floats are written canonically (:mod:`motions.canonical`: shortest round-trip spelling, no negative zero),
so a motion reads back bit for bit and equal values write equal bytes. Every reader validates and raises
:class:`MotionFormatError` naming the file, the line (and column) and what was expected. Joint names are
checked against the robot's model; angle limits are not (use :meth:`Motion.validate`). Every reader reads
a regular file of bounded size only (:func:`motions.limits.read_bounded`).
"""

from motions.formats.csv_file import (
    CSV_TIME_COLUMN,
    TIME_TOLERANCE_S,
    is_our_csv,
    motion_from_csv,
    motion_to_csv,
    read_csv,
    write_csv,
)
from motions.formats.header import FORMAT, VERSION, Header, MotionFormatError, check_header
from motions.formats.json_file import motion_from_json, motion_to_json, read_json, write_json
from motions.formats.npz_file import read_npz, write_npz
from motions.formats.text import MAX_JSON_INT_DIGITS

__all__ = [
    "CSV_TIME_COLUMN",
    "FORMAT",
    "MAX_JSON_INT_DIGITS",
    "TIME_TOLERANCE_S",
    "VERSION",
    "Header",
    "MotionFormatError",
    "check_header",
    "is_our_csv",
    "motion_from_csv",
    "motion_from_json",
    "motion_to_csv",
    "motion_to_json",
    "read_csv",
    "read_json",
    "read_npz",
    "write_csv",
    "write_json",
    "write_npz",
]
