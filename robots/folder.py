"""What ``imitate robots add`` copies and refuses: the robot's name, the folder's files, the physics settings.

- **Names** (:func:`check_robot_name`): letters, digits, ``.``, ``_``, ``-``, starting with a letter or
  digit, at most 100 characters (the rule of ``imitate import --name``): no path separator, no ``..``, no
  absolute path, no control character.
- **Files** (:func:`copy_folder`): only regular files and folders inside the robot folder are copied; a
  symlink is copied as the file it points to when that file is inside the folder, and skipped otherwise (a
  link out of the folder, a dangling link, a loop); FIFOs, sockets and devices are skipped. The copy goes to a
  temporary folder beside the destination, renamed into place only when complete: a failed add leaves
  nothing behind. At most :data:`MAX_FILES` files and :data:`MAX_BYTES` bytes.
- **Asset paths** (:func:`asset_problems`): every mesh, texture, height field and skin file the scene names
  must lie inside the folder (an absolute ``meshdir`` elsewhere would break the added robot when the source
  moves): refused, naming the file.
- **Physics settings** (:func:`physics_problems`): the ``<option>`` values imitate simulates with must be
  finite and in range (a 1 ns timestep never ends the 10 s standing test; NaN makes MuJoCo diverge).
"""

from __future__ import annotations

import math
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np

from engine.contract import TIMESTEP_RANGE_S

MAX_FILES = 10_000
"""Most files a robot folder may hold (Menagerie's largest humanoid folder holds about 100)."""
MAX_BYTES = 1 << 30
"""Most bytes a robot folder may hold (1 GiB; Menagerie's humanoids are 1-60 MB)."""

_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}")

ITERATIONS_RANGE: tuple[int, int] = (1, 1000)
"""Valid ``<option iterations>`` and ``ls_iterations`` (MuJoCo's defaults are 100 and 50)."""
NOSLIP_RANGE: tuple[int, int] = (0, 1000)
"""Valid ``<option noslip_iterations>`` (default 0)."""
GRAVITY_MAX_MPS2 = 100.0
"""Largest accepted gravity magnitude (m/s², ten times the Earth's)."""


class RobotFolderError(ValueError):
    """A robot name, folder or scene setting that ``robots add`` refuses; the message is one line."""


def check_robot_name(name: str) -> str:
    """``name`` if it can name an added robot, else :class:`RobotFolderError` saying what is allowed (the
    name shown with its control characters escaped)."""
    if not _NAME.fullmatch(name):
        raise RobotFolderError(f"robot name {name!r} is not allowed: use letters, digits, '.', '_' and '-', "
                               "starting with a letter or digit (at most 100 characters)")
    return name


def _inside(path: Path, root: Path) -> bool:
    return path == root or root in path.parents


def _plan(src: Path) -> tuple[list[tuple[Path, Path]], list[str]]:
    """The ``(source file, relative destination)`` pairs to copy and the entries skipped, with why."""
    root = src.resolve()
    files: list[tuple[Path, Path]] = []
    skipped: list[str] = []
    total = 0
    for dirpath, dirnames, filenames in os.walk(root, followlinks=False):
        here = Path(dirpath)
        for d in list(dirnames):
            if (here / d).is_symlink():  # never walked into: a link out, or a loop (``ln -s . loop``)
                dirnames.remove(d)
                skipped.append(f"{(here / d).relative_to(root)} (a symlink to a folder)")
        for f in sorted(filenames):
            p = here / f
            rel = p.relative_to(root)
            st = os.lstat(p)
            if stat.S_ISLNK(st.st_mode):
                target = p.resolve()
                if not (_inside(target, root) and target.is_file()):
                    skipped.append(f"{rel} (a symlink to nothing or out of the folder)")
                    continue
                st = os.stat(target)
                p = target
            elif not stat.S_ISREG(st.st_mode):
                skipped.append(f"{rel} (not a regular file)")
                continue
            files.append((p, rel))
            total += st.st_size
            if len(files) > MAX_FILES or total > MAX_BYTES:
                raise RobotFolderError(f"{src}: more than {MAX_FILES} files or {MAX_BYTES} bytes; a robot "
                                       "folder holds its scene and meshes only")
    return files, skipped


def copy_folder(src: Path, dest: Path,
                prepare: Callable[[Path, list[str]], None] | None = None) -> list[str]:
    """Copy the robot folder ``src`` to ``dest`` (which must not exist) as the module docstring says; returns
    the entries skipped, with why. ``prepare(tmp, skipped)`` may change the complete copy ``tmp`` before it is
    renamed to ``dest``. On any error (``prepare``'s too) nothing is left at ``dest`` or beside it."""
    files, skipped = _plan(src)
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.name}.", suffix=".partial", dir=dest.parent))
    try:
        for path, rel in files:
            out = tmp / rel
            out.parent.mkdir(parents=True, exist_ok=True)
            with path.open("rb") as fi, out.open("wb") as fo:
                shutil.copyfileobj(fi, fo)
        if prepare is not None:
            prepare(tmp, skipped)
        os.rename(tmp, dest)  # fails when dest appeared meanwhile: nothing is overwritten
    except OSError as e:
        shutil.rmtree(tmp, ignore_errors=True)
        raise RobotFolderError(f"{src}: cannot copy to {dest}: {e.strerror or e}") from None
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return skipped


def asset_problems(spec: mujoco.MjSpec, folder: Path) -> list[str]:
    """One line per asset file of ``spec`` (parsed from ``folder/scene.xml``) that lies outside ``folder``."""
    root = folder.resolve()
    kinds = (("mesh", spec.meshes, spec.meshdir), ("texture", spec.textures, spec.texturedir),
             ("hfield", spec.hfields, spec.meshdir), ("skin", spec.skins, spec.meshdir))
    out: list[str] = []
    for kind, items, base in kinds:
        for item in items:
            name = str(getattr(item, "file", "") or "")
            if not name:
                continue
            path = (root / (base or "") / name).resolve()
            if not _inside(path, root):
                out.append(f"{kind} file {path} is outside the folder (meshdir/texturedir {base!r}): copy it "
                           "into the folder and make the path relative")
    return out


def _range_problem(what: str, value: float, lo: float, hi: float) -> str | None:
    if math.isfinite(value) and lo <= value <= hi:
        return None
    return f"<option {what}=\"{value:g}\"> must be in [{lo:g}, {hi:g}]"


def physics_problems(model: mujoco.MjModel) -> list[str]:
    """One line per ``<option>`` value of ``model`` imitate does not simulate with: the value and the
    accepted range."""
    opt = model.opt
    checks = [("timestep", float(opt.timestep), *TIMESTEP_RANGE_S),
              ("iterations", float(opt.iterations), *ITERATIONS_RANGE),
              ("ls_iterations", float(opt.ls_iterations), *ITERATIONS_RANGE),
              ("noslip_iterations", float(opt.noslip_iterations), *NOSLIP_RANGE),
              ("impratio", float(opt.impratio), 1e-6, 1e6),
              ("tolerance", float(opt.tolerance), 0.0, 1.0)]
    out = [p for p in (_range_problem(*c) for c in checks) if p]
    gravity = np.asarray(opt.gravity, dtype=float)
    if not (np.all(np.isfinite(gravity)) and float(np.linalg.norm(gravity)) <= GRAVITY_MAX_MPS2):
        out.append(f"<option gravity=\"{' '.join(f'{g:g}' for g in gravity)}\"> must be finite, at most "
                   f"{GRAVITY_MAX_MPS2:g} m/s²")
    for what in ("wind", "magnetic"):
        if not np.all(np.isfinite(np.asarray(getattr(opt, what), dtype=float))):
            out.append(f"<option {what}> must be finite")
    for what in ("density", "viscosity"):
        if not math.isfinite(float(getattr(opt, what))):
            out.append(f"<option {what}> must be finite")
    return out
