"""Library motions for a robot the library has no files for: retargeted from the motion's source version.

The built-in library holds every motion for HOAP-2 and KHR-2HV (:data:`motions.library.ROBOTS`). Any other
robot (an added one such as Robotis OP3) gets a library motion by the retargeter
(:func:`motions.retarget.retarget`: the same home-relative limb directions), applied to the motion's
**source version** (:func:`source_robot`): for a corpus motion the real robot's motion (Kondo's KHR-2HV
file), for the paper's motions their HOAP-2 teacher. So ``library.get("bow", "op3")`` is Kondo's bow as OP3
would make it, and it serves a job as the teacher motion (teacher OP3) or as the ideal imitation (student
OP3).

The result is deterministic (the retargeter has no randomness) and **cached on disk**: one JSON motion file
per motion and robot under :func:`cache_dir`, named by a content hash (:func:`cache_key`) of the source
motion's file, both robots' compiled models (MuJoCo's binary model) and roles files, the retargeter's source
(:data:`CODE_MODULES`) and the versions a result depends on (imitate, mujoco, numpy, python). A changed
model, motion, retargeter or version is a new key, never a stale hit. Files are
written to a temporary name and renamed, so a reader never sees half a file. What is read is verified, not
trusted on its key: the file carries a hash of its own content (:func:`content_digest`: robot, joint names,
rate, shape and every angle), its joints must be the robot's in the model's order, its frames and rate the
source's, its angles within the joints' ranges; a file that fails any of it is computed again and rewritten,
and the process says so once (a warning on the ``imitate.cache`` logger). A cache that cannot be written (a
read-only or full disk, the folder replaced by a file) is skipped.

Retargeting costs about 12 ms (HOAP-2) to 26 ms (OP3) per frame here, 0.5–1 s per corpus
motion (``bench/bench_retarget_cache.py``), once per machine; every later job, fold and resume reads the file
(a few milliseconds), and a process keeps what it read in memory.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import logging
import os
import uuid
from pathlib import Path

import numpy as np

from motions.motion import Motion, MotionError

log = logging.getLogger("imitate.cache")

CACHE_VERSION = 2
"""Bumped when what a cached file holds changes (part of every key). 2: ``meta.content_sha256``."""

ROLES_FILE = "roles.toml"
"""A robot folder's optional corrections to its derived roles; its text is part of the key."""

CODE_MODULES: tuple[str, ...] = ("motions.retarget", "robots.segments", "robots.roles", "robots.roles_file",
                                 "motions.retarget_cache")
"""The modules whose source decides a retargeted motion; their text is part of every key, so a changed
retargeter is a new key even where imitate's version number stays the same (a development checkout)."""


def data_dir() -> Path:
    """The user's imitate data folder (:func:`db.paths.user_data_dir`)."""
    from db.paths import user_data_dir

    return user_data_dir()


def cache_dir() -> Path:
    """Where retargeted library motions are cached: ``<data dir>/cache/retargeted`` (:func:`data_dir`)."""
    return data_dir() / "cache" / "retargeted"


def source_robot(name: str) -> str:
    """The robot of library motion ``name``'s source version, the one other robots' versions are retargeted
    from: ``"khr2hv"`` for a corpus motion (Kondo's real motion; its HOAP-2 teacher is itself retargeted),
    ``"hoap2"`` for the paper's motions (the teacher; their KHR-2HV ideals were made for the experiments'
    joints only)."""
    from motions import corpus, library

    return "khr2hv" if library.entry(name)["role"] == corpus.ROLE else "hoap2"


@functools.lru_cache(maxsize=32)
def _model_digest(scene_path: str) -> str:
    """SHA-256 of the compiled model of ``scene_path`` in MuJoCo's binary format (compiled once per process,
    as :meth:`robots.spec.RobotSpec.model` does)."""
    import mujoco
    import numpy as np

    from robots.spec import _compiled

    model = _compiled(scene_path)
    buf = np.zeros(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return hashlib.sha256(buf.tobytes()).hexdigest()


def cache_key(name: str, robot: str) -> str:
    """The content hash (hex) that names the cached ``robot`` version of library motion ``name``."""
    import robots
    from db.versions import versions
    from motions import library

    src = source_robot(name)
    h = hashlib.sha256()
    h.update(json.dumps({"cache": CACHE_VERSION, "name": name, "source": src, "robot": robot,
                         "versions": versions()}, sort_keys=True).encode())
    h.update(hashlib.sha256(library.path(name, src).read_bytes()).digest())
    for r in (src, robot):
        scene = robots.load(r).scene_path
        h.update(bytes.fromhex(_model_digest(str(scene))))
        overrides = scene.parent / ROLES_FILE  # a robot's corrections to its derived roles
        h.update(hashlib.sha256(overrides.read_bytes() if overrides.is_file() else b"").digest())
    h.update(bytes.fromhex(_code_digest()))
    return h.hexdigest()


@functools.lru_cache(maxsize=1)
def _code_digest() -> str:
    """SHA-256 of the source files of :data:`CODE_MODULES`."""
    import importlib

    h = hashlib.sha256()
    for name in CODE_MODULES:
        h.update(Path(str(importlib.import_module(name).__file__)).read_bytes())
    return h.hexdigest()


_MEMORY: dict[str, Motion] = {}
"""Cache key -> motion: what this process retargeted or read from the disk cache."""


def retargeted(name: str, robot: str) -> Motion:
    """Library motion ``name`` for ``robot`` (a robot the library has no files for), retargeted from its
    :func:`source_robot` version: from this process's memory, the disk cache, or computed and cached."""
    key = cache_key(name, robot)
    hit = _MEMORY.get(key)
    if hit is not None:
        return hit
    path = cache_dir() / f"{name}.{robot}.{key[:24]}.json"
    motion = _read(path, key, name, robot)
    if motion is None:
        motion = _compute(name, robot, key)
        _write(motion, path)
    _MEMORY[key] = motion
    return motion


def content_digest(motion: Motion) -> str:
    """SHA-256 (hex) of what a cached file holds: robot, joint names, rate (Hz), shape and the angles
    (rad, ``(frames, joints)``) as little-endian float64. JSON keeps a float64 exactly, so a file read back
    has the digest it was written with."""
    h = hashlib.sha256(json.dumps({"robot": motion.robot, "joint_names": list(motion.joint_names),
                                   "rate_hz": motion.rate_hz, "shape": list(motion.angles_rad.shape)},
                                  sort_keys=True).encode())
    h.update(np.ascontiguousarray(motion.angles_rad, dtype="<f8").tobytes())
    return h.hexdigest()


_WARNED: set[str] = set()
"""Cache files (and folders) this process has already said something about."""


def _say_once(what: str, message: str) -> None:
    if what not in _WARNED:
        _WARNED.add(what)
        log.warning(message)


def _read(path: Path, key: str, name: str, robot: str) -> Motion | None:
    """The cached motion at ``path``, or None when it is missing, unreadable or not the one ``key`` names
    (then the caller computes it again; a file that is there but fails is said once)."""
    from motions.formats import read_json

    if not path.is_file():
        return None
    try:
        motion = read_json(path)
        why = _mismatch(motion, key, name, robot)
    except (MotionError, OSError, ValueError) as e:
        why = str(e).splitlines()[0] if str(e) else type(e).__name__
    if why is None:
        return motion
    _say_once(str(path), f"imitate: cached retargeted motion {path} not used ({why}); computing it again")
    return None


def _mismatch(motion: Motion, key: str, name: str, robot: str) -> str | None:
    """Why ``motion`` (read from the cache) is not library motion ``name`` retargeted onto ``robot`` under
    ``key``, or None when it is."""
    import robots
    from motions import library

    if motion.meta.get("cache_key") != key:
        return "its cache key is another one"
    if motion.meta.get("content_sha256") != content_digest(motion):
        return "its content does not match the hash it was written with"
    spec = robots.load(robot)
    src = library.get(name, source_robot(name))
    if motion.robot != robot or motion.name != name:
        return f"it is {motion.name}.{motion.robot}, not {name}.{robot}"
    order = [n for n in spec.joint_names if n in set(motion.joint_names)]
    if list(motion.joint_names) != order or len(set(motion.joint_names)) != len(motion.joint_names):
        return f"its joints are not {robot}'s in the model's order"
    if (motion.frames, motion.rate_hz) != (src.frames, src.rate_hz):
        return (f"{motion.frames} frames at {motion.rate_hz:g} Hz, the source has {src.frames} at "
                f"{src.rate_hz:g} Hz")
    motion.validate(spec, where=f"cached {name}.{robot}")  # finite, within the joints' ranges
    return None


def _compute(name: str, robot: str, key: str) -> Motion:
    from db.versions import versions
    from motions import library
    from motions.retarget import retarget

    src_robot = source_robot(name)
    src = library.get(name, src_robot)
    motion, report = retarget(src, robot, name=name)
    how = motion.provenance.partition(" by ")[2]  # "matching home-relative directions of <segments>"
    out = motion.with_(
        provenance=f"retargeted from {name}.{src_robot} by imitate {versions()['imitate']} "
                   f"('imitate retarget {name}:{src_robot} --student {robot}': {how})",
        meta={"retargeted_from": f"{name}.{src_robot}", "cache_key": key,
              "worst_error_deg": round(float(report.worst_error_deg.max()), 3),
              "mean_error_deg": round(float(report.mean_error_deg.mean()), 3)},
    )
    return out.with_(meta={**out.meta, "content_sha256": content_digest(out)})


def _write(motion: Motion, path: Path) -> None:
    """Write atomically: a temporary file of a name no other writer uses, renamed over ``path``. A cache
    that cannot be written (read-only or full disk, the folder replaced by a file) is skipped, said once:
    the motion is still returned."""
    from motions.formats import motion_to_json

    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(motion_to_json(motion))
        tmp.replace(path)
    except OSError as e:
        with contextlib.suppress(OSError):  # no folder to clean up (it is a file, or gone)
            tmp.unlink(missing_ok=True)
        _say_once(str(path.parent), f"imitate: retarget cache {path.parent} not written "
                                    f"({e.strerror or e}); the motion is used without caching it")
