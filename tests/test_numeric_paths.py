"""Cross-machine reproducibility: the library rebuilt under another numeric path (numpy's SIMD restricted,
OpenBLAS on another core type) matches the committed files within the stated tolerance, and the comparison
(tests/numeric_compare.py) fails where it must, naming the file, frame and joint.

Same seed on the same machine stays bit for bit (tests/test_ga.py, test_daemon.py, test_cv.py ...); only a
file committed on one machine and recomputed on another is compared with a tolerance.
"""

from __future__ import annotations

import copy
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from motions import library
from tests.numeric_compare import LIBRARY_ATOL_RAD, LIBRARY_ROUNDED, folder_report, json_differences
from tools import library_build

RESTRICTED_ENV = {"NPY_DISABLE_CPU_FEATURES": "X86_V3 X86_V4", "OPENBLAS_CORETYPE": "Sandybridge"}
"""Another numeric path on an x86-64 machine: numpy without its AVX2/FMA3 (x86-64-v3) and AVX-512 kernels,
OpenBLAS's Sandy Bridge kernels. numpy >= 2.4 groups its features as X86_V2/V3/V4 and ignores the older names
(``AVX2 FMA3``) silently, so the subprocess reports what it actually ran with."""

_PROBE = """
import ctypes, glob, json, os, sys
import numpy as np
from numpy._core._multiarray_umath import __cpu_features__ as features
import {module} as build
build.build(sys.argv[1])
libs = glob.glob(os.path.join(os.path.dirname(np.__file__) + ".libs", "libscipy_openblas*"))
core = None
if libs:
    f = ctypes.CDLL(libs[0]).scipy_openblas_get_corename64_
    f.restype = ctypes.c_char_p
    core = f().decode()
print(json.dumps({{"X86_V3": features.get("X86_V3"), "openblas_core": core}}))
"""


def _motion_doc(seed: int, frames: int = 6) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    joints = ["larm_joint_1", "larm_joint_2", "rarm_joint_1"]
    return {"format": "imitate-motion", "version": 1, "robot": "hoap2", "joint_names": joints,
            "rate_hz": 16.0, "name": "m", "role": "corpus", "provenance": "test",
            "meta": {"retarget_worst_error_deg": 15.77, "flag": True},
            "angles_rad": np.round(rng.uniform(-1, 1, (frames, len(joints))), 10).tolist()}


def test_a_difference_within_the_tolerance_passes_and_the_largest_is_reported() -> None:
    a = _motion_doc(1)
    b = copy.deepcopy(a)
    b["angles_rad"][4][2] += 0.5 * LIBRARY_ATOL_RAD
    b["angles_rad"][1][0] += 1e-10
    rep = json_differences(a, b, LIBRARY_ATOL_RAD, "m.hoap2.json", rounded=LIBRARY_ROUNDED)
    assert rep.ok, rep.message()
    assert rep.largest == pytest.approx(0.5 * LIBRARY_ATOL_RAD, rel=1e-6)
    assert rep.largest_at == "m.hoap2.json: angles_rad[frame 4][joint rarm_joint_1]"


def test_a_difference_beyond_the_tolerance_names_file_frame_and_joint() -> None:
    a = _motion_doc(2)
    b = copy.deepcopy(a)
    b["angles_rad"][3][1] += 3 * LIBRARY_ATOL_RAD
    rep = json_differences(a, b, LIBRARY_ATOL_RAD, "m.hoap2.json", rounded=LIBRARY_ROUNDED)
    assert not rep.ok and len(rep.mismatches) == 1
    msg = rep.message()
    assert "m.hoap2.json: angles_rad[frame 3][joint larm_joint_2]:" in msg and "> tolerance 1e-06" in msg
    assert "largest numeric difference 3e-06 at m.hoap2.json: angles_rad[frame 3][joint larm_joint_2]" in msg


@pytest.mark.parametrize("change", ["joint name", "frame count", "provenance", "bool", "key", "int"])
def test_what_is_not_a_computed_float_must_be_equal(change: str) -> None:
    a = _motion_doc(3)
    b = copy.deepcopy(a)
    if change == "joint name":
        b["joint_names"][1] = "larm_joint_3"
    elif change == "frame count":
        b["angles_rad"].pop()
    elif change == "provenance":
        b["provenance"] = "test "
    elif change == "bool":
        b["meta"]["flag"] = 1
    elif change == "key":
        b["meta"]["extra"] = 0
    else:
        b["version"] = 2
    assert not json_differences(a, b, LIBRARY_ATOL_RAD, "f").ok


def test_a_rounded_report_may_flip_one_unit_of_its_last_decimal_not_two() -> None:
    a = _motion_doc(4)
    b = copy.deepcopy(a)
    b["meta"]["retarget_worst_error_deg"] = 15.78  # 15.775 rounded on either side
    assert json_differences(a, b, LIBRARY_ATOL_RAD, "f", rounded=LIBRARY_ROUNDED).ok
    b["meta"]["retarget_worst_error_deg"] = 15.79
    assert not json_differences(a, b, LIBRARY_ATOL_RAD, "f", rounded=LIBRARY_ROUNDED).ok
    assert not json_differences(a, b, LIBRARY_ATOL_RAD, "f").ok  # not a rounded key: the plain tolerance


def test_copied_files_are_compared_byte_for_byte(tmp_path: Path) -> None:
    old, new = tmp_path / "old", tmp_path / "new"
    old.mkdir()
    new.mkdir()
    doc = _motion_doc(5)
    (old / "m.json").write_text(json.dumps(doc), encoding="utf-8")
    (new / "m.json").write_text(json.dumps(doc, indent=1), encoding="utf-8")  # other bytes, same content
    (old / "k.RCB").write_bytes(b"[GraphicalEdit]\r\n")
    (new / "k.RCB").write_bytes(b"[GraphicalEdit]\n")
    rep = folder_report(old, new, ["m.json", "k.RCB", "gone.json"], LIBRARY_ATOL_RAD)
    assert [(m.file, m.what) for m in rep.mismatches] == [
        ("k.RCB", "bytes differ (a copied file, compared exactly)"), ("gone.json", "not committed")]
    rep = folder_report(old, new, ["m.json"], LIBRARY_ATOL_RAD, exact=["m.json"])
    assert not rep.ok


def test_the_library_rebuilt_under_another_numeric_path_matches_within_the_tolerance(tmp_path: Path) -> None:
    """The rebuild in a subprocess with numpy's SIMD restricted and OpenBLAS on Sandy Bridge kernels (the
    machine's own path is tests/test_library.py). The subprocess reports the path it ran, so that an
    environment variable numpy or OpenBLAS no longer honours cannot make this test pass vacuously."""
    env = {**os.environ, **RESTRICTED_ENV}
    code = _PROBE.format(module=library_build.__name__)
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path)], env=env, capture_output=True,
                          text=True, timeout=300, cwd=Path(__file__).resolve().parent.parent)
    assert proc.returncode == 0, proc.stderr[-2000:]
    ran = json.loads(proc.stdout.splitlines()[-1])
    assert ran["X86_V3"] is not True, ran  # None: not an x86-64 machine, no such path to restrict
    assert ran["openblas_core"] in (None, "Sandybridge"), ran  # None: numpy without its bundled OpenBLAS
    names = sorted(p.name for p in tmp_path.iterdir())
    assert len(names) == len(library.entries()) * 2 + 1
    report = folder_report(library.LIBRARY_DIR, tmp_path, names, LIBRARY_ATOL_RAD, LIBRARY_ROUNDED)
    assert report.ok, report.message()
    print(report.message())
