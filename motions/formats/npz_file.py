"""The NPZ motion file (``.npz``): arrays ``angles_rad`` ``(frames, joints)`` float64, ``joint_names``
(unicode) and ``header`` (a JSON string with the other header fields), read without pickles."""

from __future__ import annotations

import io
import zipfile
import zlib
from pathlib import Path

import numpy as np

from motions import canonical
from motions.formats.header import (
    FORMAT,
    HEADER_KEYS,
    VERSION,
    MotionFormatError,
    check_header,
    check_unknown,
    check_version,
)
from motions.formats.text import json_load
from motions.limits import MAX_FILE_BYTES, read_bounded, short_repr, timing_problem
from motions.motion import Motion

NPZ_HEADER_KEYS: tuple[str, ...] = tuple(k for k in HEADER_KEYS if k != "joint_names")
"""The keys of the ``header`` array's JSON object (the joint names are an array of their own)."""


def write_npz(motion: Motion, path: str | Path) -> Path:
    p = Path(path)
    header = {"format": FORMAT, "version": VERSION, "robot": motion.robot, "rate_hz": motion.rate_hz,
              "name": motion.name, "role": motion.role, "provenance": motion.provenance, "meta": motion.meta}
    buf = io.BytesIO()
    np.savez(buf, angles_rad=np.asarray(motion.angles_rad, dtype=np.float64),
             joint_names=np.array(motion.joint_names, dtype=np.str_),
             header=np.array(canonical.dumps(header), dtype=np.str_))
    p.write_bytes(buf.getvalue())
    return p


def _arrays(raw: bytes, src: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(angles_rad, joint_names, header)`` arrays of the archive ``raw``, its unpacked size bounded before
    anything is decompressed, never with pickles."""
    try:
        with zipfile.ZipFile(io.BytesIO(raw)) as z:
            unpacked = sum(info.file_size for info in z.infolist())
        if unpacked > MAX_FILE_BYTES:
            raise MotionFormatError(src, f"its arrays unpack to {unpacked} bytes, more than the "
                                         f"{MAX_FILE_BYTES // (1024 * 1024)} MiB a motion file may have")
        with np.load(io.BytesIO(raw), allow_pickle=False) as npz:
            missing = [k for k in ("angles_rad", "joint_names", "header") if k not in npz.files]
            if missing:
                raise MotionFormatError(src, f"missing array(s) {', '.join(missing)}; an imitate NPZ holds "
                                             f"angles_rad, joint_names and header")
            return npz["angles_rad"], npz["joint_names"], npz["header"]
    except MotionFormatError:
        raise
    except ValueError as e:
        if "pickle" in str(e):
            raise MotionFormatError(src, "an array needs pickles, which imitate never reads") from None
        raise MotionFormatError(src,
                                f"not an NPZ archive of numpy arrays ({short_repr(str(e), 80)})") from None
    except (OSError, EOFError, KeyError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError,
            UnicodeDecodeError) as e:
        raise MotionFormatError(src, f"not an NPZ archive ({type(e).__name__}: "
                                     f"{short_repr(str(e), 80)})") from None


def read_npz(path: str | Path) -> Motion:
    """Read our NPZ (never with pickles). Bounds: the file and the arrays' total size at most
    :data:`~motions.limits.MAX_FILE_BYTES` (checked before anything is decompressed), and the frames, rate
    and duration of :func:`motions.limits.timing_problem`."""
    p = Path(path)
    src = str(p)
    raw = read_bounded(p, lambda message: MotionFormatError(src, message))
    angles, names, header_array = _arrays(raw, src)
    if header_array.ndim != 0 or header_array.dtype.kind != "U":
        raise MotionFormatError(src, f"array 'header' must be one JSON string, got {header_array.dtype} "
                                     f"{header_array.shape}")
    try:
        header = json_load(str(header_array), src)
    except MotionFormatError as e:
        raise MotionFormatError(src, f"array 'header': {e.message}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise MotionFormatError(src, f"array 'header' must be a JSON object with format {FORMAT!r}")
    check_version(src, header.get("version"), {})
    check_unknown(src, list(header), {}, NPZ_HEADER_KEYS)
    if names.ndim != 1 or names.dtype.kind != "U":
        raise MotionFormatError(src, f"array 'joint_names' must be 1-D text, got {names.dtype} {names.shape}")
    head = check_header(src, {**header, "joint_names": [str(n) for n in names]}, {})
    joints = head.joint_names
    if angles.ndim != 2 or angles.shape[1] != len(joints) or angles.shape[0] < 1 or angles.dtype.kind != "f":
        raise MotionFormatError(src, f"array 'angles_rad' must be float (frames >= 1, {len(joints)}), got "
                                     f"{angles.dtype} {angles.shape}")
    problem = timing_problem(head.rate_hz, angles.shape[0])
    if problem:
        raise MotionFormatError(src, problem)
    angles = angles.astype(float)
    if not np.all(np.isfinite(angles)):
        f, j = map(int, np.argwhere(~np.isfinite(angles))[0])
        raise MotionFormatError(src, f"angles_rad frame {f}, joint {joints[j]} is {angles[f, j]}")
    return Motion(robot=head.robot, joint_names=joints, rate_hz=head.rate_hz, angles_rad=angles,
                  name=head.name, role=head.role, provenance=head.provenance, meta=head.meta)
