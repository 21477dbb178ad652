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
written to a temporary name and renamed, so a reader never sees half a file; a file that does not read back
is computed again. Retargeting costs about 12 ms (HOAP-2) to 26 ms (OP3) per frame here, 0.5–1 s per corpus
motion (``bench/bench_retarget_cache.py``), once per machine; every later job, fold and resume reads the file
(a few milliseconds), and a process keeps what it read in memory.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import uuid
from pathlib import Path

from motions.motion import Motion, MotionError

CACHE_VERSION = 1
"""Bumped when what a cached file holds changes (part of every key)."""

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
    motion = _read(path, key)
    if motion is None:
        motion = _compute(name, robot, key)
        _write(motion, path)
    _MEMORY[key] = motion
    return motion


def _read(path: Path, key: str) -> Motion | None:
    """The cached motion at ``path``, or None when it is missing, unreadable or not the one ``key`` names."""
    from motions.formats import read_json

    if not path.is_file():
        return None
    try:
        motion = read_json(path)
    except (MotionError, OSError, ValueError):
        return None
    return motion if motion.meta.get("cache_key") == key else None


def _compute(name: str, robot: str, key: str) -> Motion:
    from db.versions import versions
    from motions import library
    from motions.retarget import retarget

    src_robot = source_robot(name)
    src = library.get(name, src_robot)
    motion, report = retarget(src, robot, name=name)
    how = motion.provenance.partition(" by ")[2]  # "matching home-relative directions of <segments>"
    return motion.with_(
        provenance=f"retargeted from {name}.{src_robot} by imitate {versions()['imitate']} "
                   f"('imitate retarget {name}:{src_robot} --student {robot}': {how})",
        meta={"retargeted_from": f"{name}.{src_robot}", "cache_key": key,
              "worst_error_deg": round(float(report.worst_error_deg.max()), 3),
              "mean_error_deg": round(float(report.mean_error_deg.mean()), 3)},
    )


def _write(motion: Motion, path: Path) -> None:
    """Write atomically: a temporary file of a name no other writer uses, renamed over ``path``. A cache
    that cannot be written (read-only or full disk) is skipped: the motion is still returned."""
    from motions.formats import motion_to_json

    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(tmp, "w", encoding="utf-8", newline="") as f:
            f.write(motion_to_json(motion))
        tmp.replace(path)
    except OSError:
        tmp.unlink(missing_ok=True)
