"""Fuzzing robot folders with hypothesis (seeded, ``derandomize``): mutants of the KHR-2HV's ``scene.xml`` and
of a ``roles.toml``, in folders that may also hold a FIFO and symlinks (to a file inside, out of the folder,
to nothing, a loop). For every mutant

- ``imitate robots check DIR --json`` exits 0 or 1 with a finding per convention, each of a known status, or
  exits 2 with one line; never a traceback;
- ``imitate robots add DIR`` exits 0, and the added folder holds regular files only and loads, or exits 2
  with one line and leaves nothing in the robots folder (no half copy, no temporary folder).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import robots
from cli import main
from robots.conventions import STATUSES
from robots.discovery import user_robots_dir
from tests.test_fuzz_readers import FUZZ, mutated_text

SCENE = (robots.scene_path("khr2hv").parent / "scene.xml").read_text()
ROLES = '[bends]\nleft_arm = "Left_Hand"\n\n[joints]\nHead = { limb = "head", axis = "yaw" }\n'
EXTRAS = ("fifo", "link_in", "link_out", "dangling", "loop")


@pytest.fixture(scope="module")
def work() -> Iterator[Path]:
    """A folder for the mutants and the data folder, the working folder too (MuJoCo's log lands there)."""
    old_cwd, old_env = os.getcwd(), {k: os.environ.get(k) for k in ("IMITATE_DATA_DIR", "IMITATE_ROBOT_PATH")}
    with tempfile.TemporaryDirectory(prefix="imitate-fuzz-robots-") as d:
        os.chdir(d)
        os.environ["IMITATE_DATA_DIR"] = str(Path(d) / "data")
        os.environ.pop("IMITATE_ROBOT_PATH", None)
        robots.load.cache_clear()
        try:
            yield Path(d)
        finally:
            os.chdir(old_cwd)
            for k, v in old_env.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
            robots.load.cache_clear()


def _folder(work: Path, scene: str, roles: str | None, extras: list[str], n: int) -> Path:
    src = work / "src" / f"fz{n}"
    if src.exists():
        shutil.rmtree(src)
    shutil.copytree(robots.scene_path("khr2hv").parent, src)
    (src / "scene.xml").write_text(scene, encoding="utf-8", errors="surrogatepass")
    if roles is not None:
        (src / "roles.toml").write_text(roles, encoding="utf-8", errors="surrogatepass")
    makers = {"fifo": lambda: os.mkfifo(src / "fifo"), "link_in": lambda: (src / "l").symlink_to("LICENSE"),
              "link_out": lambda: (src / "o").symlink_to("/etc/hostname"),
              "dangling": lambda: (src / "d").symlink_to(work / "nothing"),
              "loop": lambda: (src / "loop").symlink_to(".")}
    for e in extras:
        makers[e]()
    return src


def _run(args: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(args)
    return rc, out.getvalue(), err.getvalue()


def _check_oracle(src: Path) -> None:
    rc, out, err = _run(["robots", "check", str(src), "--json"])
    assert "Traceback" not in err
    if rc == 2:
        assert len(err.strip().splitlines()) == 1, err
        return
    assert rc in (0, 1), (rc, err)
    findings = json.loads(out)
    assert findings and all(f["status"] in STATUSES for f in findings)
    assert (rc == 1) == any(f["status"] in ("refused", "fails") for f in findings)


def _add_oracle(src: Path, name: str) -> None:
    rc, _, err = _run(["robots", "add", str(src), "--name", name])
    assert "Traceback" not in err
    dest = user_robots_dir() / name
    if rc == 0:
        assert all(p.is_dir() or (p.is_file() and not p.is_symlink()) for p in dest.rglob("*"))
        assert robots.load(name).dof > 0
        shutil.rmtree(dest)
    else:
        assert rc == 2 and len(err.strip().splitlines()) == 1, err
        assert not dest.exists()
    root = user_robots_dir()
    assert (sorted(p.name for p in root.iterdir()) if root.is_dir() else []) == []  # no half copy left


_counter = iter(range(10**9))


@settings(FUZZ, max_examples=25)
@given(scene=mutated_text(SCENE), roles=st.none() | mutated_text(ROLES),
       extras=st.lists(st.sampled_from(EXTRAS), unique=True, max_size=3))
def test_robot_folder_mutants_are_checked_and_added_or_refused_in_one_line(work: Path, scene: str,
                                                                          roles: str | None,
                                                                          extras: list[str]) -> None:
    n = next(_counter)
    src = _folder(work, scene, roles, extras, n)
    _check_oracle(src)
    _add_oracle(src, f"fz{n}")


def test_the_unmutated_folder_passes_the_oracles(work: Path) -> None:
    """The seed folder is checked ok and added (so a refusal above is the mutation's doing)."""
    src = _folder(work, SCENE, ROLES, list(EXTRAS), 10**9)
    rc, out, _ = _run(["robots", "check", str(src), "--json"])
    assert rc == 0 and {f["status"] for f in json.loads(out)} == {"ok"}
    _add_oracle(src, "seed")
