"""Load and save motions in any format imitate knows, and find motions by name or path.

Formats, chosen by suffix (case-insensitive) and, for ``.csv``, by content:

======================  ======================================================================
``.rcb``                HeartToHeart RCB file, played under the strict timing model (khr2hv)
``.csv``                our CSV (first line ``# imitate-motion CSV``) or Fujitsu's HOAP-2 CSV
                        (27-field rows ending ``R,R,R``; :mod:`motions.hoap2_csv`)
``.json``               our JSON (:mod:`motions.formats`)
``.npz``                our NPZ
======================  ======================================================================

The *user library* is a folder of our JSON files, one per motion, named ``<name>.json``:
``motions/`` in the user's data folder: ``$IMITATE_DATA_DIR/motions`` if ``IMITATE_DATA_DIR`` is set, else
``$XDG_DATA_HOME/imitate/motions`` (``~/.local/share/imitate/motions`` by default; :mod:`db.paths`).
The built-in library (``motions.library``) is read-only.
"""

from __future__ import annotations

import os
import re
from collections.abc import Callable
from pathlib import Path

from motions import formats
from motions.motion import Motion, MotionError

FORMATS: tuple[str, ...] = ("rcb", "json", "csv", "npz", "hoap2-csv")
"""Names accepted by ``save_motion(format=...)`` and reported by :func:`detect_format`."""

MOTION_SUFFIXES: tuple[str, ...] = (".rcb", ".csv", ".json", ".npz")
"""Suffixes of motion files (case-insensitive); a reference ending in one is a path, not a name."""

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")


def detect_format(path: str | Path) -> str:
    """The format of a motion file (one of :data:`FORMATS`); raises ``MotionError`` if it is none of them."""
    p = Path(path)
    if p.exists() and not p.is_file():  # stat only: a FIFO is never opened (opening it would wait)
        raise MotionError(f"{p}: is not a regular file; expected a motion file")
    suffix = p.suffix.lower()
    if suffix == ".rcb":
        return "rcb"
    if suffix == ".json":
        return "json"
    if suffix == ".npz":
        return "npz"
    if suffix == ".csv":
        if formats.is_our_csv(p):
            return "csv"
        from motions import hoap2_csv

        if hoap2_csv.is_hoap2_csv(p):
            return "hoap2-csv"
        raise MotionError(f"{p}: a CSV that is neither imitate's (first line '# imitate-motion CSV, version "
                          "1') nor Fujitsu's HOAP-2 format (27 fields per row ending R,R,R)")
    raise MotionError(f"{p}: unknown motion file type {p.suffix or '(no suffix)'!r}; "
                      f"known: .rcb, .csv (imitate or HOAP-2), .json, .npz")


def load_motion(path: str | Path, robot: str | None = None) -> Motion:
    """Read a motion file of any known format (see the module docstring).

    Args:
        path: the file.
        robot: if given, the robot the motion must be for (a mismatch is an error naming both).
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such motion file")
    kind = detect_format(p)  # a FIFO, folder or device: refused there, never opened
    motion: Motion
    if kind == "rcb":
        from motions.rcb import load_trajectory

        motion = load_trajectory(p)
    elif kind == "hoap2-csv":
        from motions.hoap2_csv import read_hoap2_csv

        motion = read_hoap2_csv(p)
    elif kind == "json":
        motion = formats.read_json(p)
    elif kind == "csv":
        motion = formats.read_csv(p)
    else:
        motion = formats.read_npz(p)
    if robot is not None and motion.robot != robot:
        raise MotionError(
            f"{p} holds a {motion.robot} motion, not {robot} ({kind} files are for "
            f"{'khr2hv' if kind == 'rcb' else 'hoap2' if kind == 'hoap2-csv' else 'the robot they name'})"
        )
    return motion


def save_motion(motion: Motion, path: str | Path, fmt: str | None = None) -> Path:
    """Write ``motion`` to ``path`` in ``fmt`` (one of :data:`FORMATS`; default: from the suffix, ``.csv``
    meaning our CSV).

    An ``.rcb`` file is written by :func:`motions.rcb.export.export_rcb` (khr2hv motions only).
    """
    p = Path(path)
    kind = fmt or {".rcb": "rcb", ".json": "json", ".csv": "csv", ".npz": "npz"}.get(p.suffix.lower(), "")
    writers: dict[str, Callable[[Motion, Path], object]] = {
        "json": formats.write_json, "csv": formats.write_csv, "npz": formats.write_npz,
    }
    if kind == "rcb":
        from motions.rcb.export import export_rcb

        export_rcb(motion, p)
    elif kind == "hoap2-csv":
        from motions.hoap2_csv import write_hoap2_csv

        write_hoap2_csv(motion, p)
    elif kind in writers:
        writers[kind](motion, p)
    else:
        raise MotionError(f"{p}: cannot tell the format from {p.suffix or '(no suffix)'!r}; "
                          "use a .rcb, .json, .csv or .npz suffix or one of the formats "
                          f"{', '.join(FORMATS)}")
    return p


# ---------------------------------------------------------------------------------------------- libraries
def user_library_dir() -> Path:
    """The user's motion library folder (not created here): ``motions/`` in the user's data folder
    (:func:`db.paths.user_data_dir`: ``$IMITATE_DATA_DIR``, else ``$XDG_DATA_HOME/imitate``)."""
    from db.paths import user_data_dir

    return user_data_dir() / "motions"


def check_motion_name(name: str) -> str:
    """``name`` if it can name a library motion (letters, digits, ``.``, ``_``, ``-``; starts with a letter
    or digit; at most 100 characters), else a ``ValueError`` saying so."""
    if not _NAME.fullmatch(name) or name.endswith(".json"):
        raise ValueError(f"motion name {name!r} is not allowed: use letters, digits, '.', '_' and '-', "
                         f"starting with a letter or digit (at most 100 characters, no .json suffix)")
    return name


def default_motion_name(source: str | Path, motion: Motion) -> str:
    """A library name for an imported file: the motion's name if allowed, else the file's stem, cleaned."""
    for candidate in (motion.name, Path(source).stem):
        cleaned = re.sub(r"[^A-Za-z0-9._-]+", "_", candidate).strip("._-")[:100]
        if cleaned:
            return cleaned
    return "motion"


def user_motion_names() -> list[str]:
    """Names of the motions in the user library, sorted."""
    d = user_library_dir()
    return sorted(p.stem for p in d.glob("*.json")) if d.is_dir() else []


def builtin_motion_names() -> list[str]:
    """Names of the built-in library's motions."""
    from motions import library

    return sorted(library.names())


class MotionNotFoundError(MotionError, KeyError):
    """No motion by that name or path for the robot asked. A ``KeyError`` too: a job asks for a motion's
    ideal student imitation and treats a lookup miss as "this motion has none"."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


def is_motion_path(ref: str | Path) -> bool:
    """Whether a motion reference is a file path rather than a library name: a :class:`~pathlib.Path`, or
    text with a path separator or a motion-file suffix (:data:`MOTION_SUFFIXES`)."""
    s = str(ref)
    return isinstance(ref, Path) or os.sep in s or "/" in s or s.lower().endswith(MOTION_SUFFIXES)


def counterpart(path: Path, robot: str, other: str) -> Path | None:
    """The file of the same motion for ``other``: ``<name>.<robot><suffix>`` -> ``<name>.<other><suffix>``
    (the library's naming); ``None`` if the name has no ``.<robot>.`` part."""
    marker = f".{robot}."
    i = path.name.rfind(marker)
    if i < 0:
        return None
    return path.with_name(path.name[:i] + f".{other}." + path.name[i + len(marker):])


def find_motion(ref: str | Path, robot: str | None = None, *, default_robot: str = "hoap2",
                pair: bool = False) -> Motion:
    """A motion by name or path: the one resolver of every command and job.

    Tried in this order:

    1. a file (:func:`is_motion_path`, or an existing file): read with :func:`load_motion`. If ``robot``
       is given and the file holds another robot's motion, then with ``pair`` the same motion for ``robot``
       is the file beside it named by :func:`counterpart` (``wave.hoap2.json`` -> ``wave.khr2hv.json``, how a
       job finds a file's ideal imitation); without ``pair`` it is an error naming both robots.
    2. a user-library name (:func:`user_library_dir`).
    3. a built-in library reference ``NAME`` or ``NAME:ROBOT``; ``NAME`` alone means the ``robot`` version,
       else the ``default_robot`` one (``"hoap2"``, the teacher; ``imitate export`` asks for ``"khr2hv"``).

    Raises:
        MotionNotFoundError: no such motion, or none for ``robot`` (a ``KeyError`` and a ``MotionError``);
            the message lists the names there are.
        MotionError: a file that cannot be read (its reader's one-line error, naming the file).
    """
    s = str(ref)
    p = Path(s).expanduser()
    if is_motion_path(ref) or p.is_file():
        return _file_motion(p, robot, pair)
    user = user_library_dir() / f"{s}.json"
    if _NAME.fullmatch(s) and user.is_file():
        return _check_robot(formats.read_json(user), robot, f"user motion {s!r}")
    from motions import library

    name, _, ref_robot = s.partition(":")
    if name in library.names():
        try:
            motion = library.get(name, ref_robot or robot or default_robot)
        except library.UnknownMotionError as e:
            raise MotionNotFoundError(str(e)) from None
        return _check_robot(motion, robot, f"built-in motion {s!r}")
    user_names = user_motion_names()
    raise MotionNotFoundError(
        f"no motion {s!r}: not a file, not in the user library ({user_library_dir()}: "
        f"{', '.join(user_names) or 'empty'}) nor built in ({', '.join(builtin_motion_names()) or 'none'})"
    )


def job_motion(name: str, robot: str) -> Motion:
    """``(motion entry, robot) -> Motion`` of a job (an :data:`engine.evolution.MotionSource`):
    :func:`find_motion` with file pairing, so a teacher file finds its ideal beside it."""
    return find_motion(name, robot, pair=True)


def _file_motion(path: Path, robot: str | None, pair: bool) -> Motion:
    # without pair, a robot mismatch is load_motion's error
    motion = load_motion(path, None if pair else robot)
    if robot is None or motion.robot == robot:
        return motion
    other = counterpart(path, motion.robot, robot)
    if other is None:
        raise MotionNotFoundError(
            f"{path} is a {motion.robot} motion and its name has no '.{motion.robot}.' part, so there is no "
            f"{robot} motion for it (name files <name>.{motion.robot}.json and <name>.{robot}.json)")
    if not other.is_file():
        raise MotionNotFoundError(f"no {robot} motion for {path}: expected the file {other} (the retargeter "
                                  f"makes one: imitate retarget {path} --student {robot} -o {other})")
    paired = load_motion(other)
    if paired.robot != robot:
        raise MotionNotFoundError(f"{other} should be a {robot} motion (to pair with {path}), but it is for "
                                  f"{paired.robot}")
    return paired


def _check_robot(motion: Motion, robot: str | None, what: str) -> Motion:
    if robot is not None and motion.robot != robot:
        raise MotionNotFoundError(f"{what} is a {motion.robot} motion, not {robot}")
    return motion


def import_motion(path: str | Path, robot: str | None = None, name: str | None = None,
                  force: bool = False) -> tuple[Path, Motion]:
    """Read ``path`` (any format), check it against its robot and store it in the user library as JSON.

    Returns the library file and the stored motion. Refuses to overwrite an existing user motion unless
    ``force``, and refuses names of built-in motions (the built-in library is read-only and wins).
    """
    import robots

    motion = load_motion(path, robot)
    spec = robots.load(motion.robot)
    motion.validate(spec, where=str(path))
    lib_name = check_motion_name(name) if name else default_motion_name(path, motion)
    if lib_name in builtin_motion_names():
        raise ValueError(f"{lib_name!r} is a built-in motion; choose another name with --name")
    dest = user_library_dir() / f"{lib_name}.json"
    if dest.exists() and not force:
        raise FileExistsError(f"{dest} already exists: the user library has a motion {lib_name!r}; "
                              f"pass --force to replace it or --name to choose another name")
    stored = motion.with_(name=lib_name, provenance=motion.provenance or f"imported from {Path(path).name}",
                          meta={**motion.meta, "imported_from": str(Path(path).resolve())})
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_suffix(".json.tmp")
    formats.write_json(stored, tmp)
    tmp.replace(dest)
    return dest, stored
