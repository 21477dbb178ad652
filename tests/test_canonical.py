"""Equal numbers write equal bytes: no negative zero, numpy values spelled as Python's, in every writer."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from motions import canonical
from motions.formats import motion_from_json, motion_to_csv, motion_to_json
from motions.matrix import ConversionMatrix
from motions.motion import Motion


def test_negative_zero_is_written_as_zero() -> None:
    assert canonical.float_text(-0.0) == "0.0"
    assert canonical.float_text(np.float64(-0.0)) == "0.0"
    assert canonical.dumps({"a": [-0.0, np.float32(-0.0), 1.5], "b": np.array([-0.0, 2.0])}) == \
        '{"a": [0.0, 0.0, 1.5], "b": [0.0, 2.0]}'
    assert canonical.float_text(0.1) == "0.1"  # shortest round-trip spelling, no rounding


def test_non_finite_numbers_are_refused() -> None:
    with pytest.raises(ValueError, match="non-finite"):
        canonical.float_text(float("nan"))
    with pytest.raises(ValueError):
        canonical.dumps({"x": float("inf")})


def _motion(sign: float) -> Motion:
    a = np.array([[0.0, 0.25], [0.5, 0.0]]) * sign
    return Motion(robot="khr2hv", joint_names=("Head", "Left_Shoulder"), rate_hz=16.0, angles_rad=a,
                  name="zeros", meta={"offset": 0.0 * sign})


def test_motion_files_do_not_depend_on_the_sign_of_zero() -> None:
    plus = _motion(1.0)
    minus_zero = plus.with_(angles_rad=np.where(plus.angles_rad == 0.0, -0.0, plus.angles_rad),
                            meta={"offset": -0.0})
    assert motion_to_json(minus_zero) == motion_to_json(plus)
    assert motion_to_csv(minus_zero) == motion_to_csv(plus)
    assert "-0.0" not in motion_to_json(minus_zero)
    back = motion_from_json(motion_to_json(plus))
    np.testing.assert_array_equal(back.angles_rad, plus.angles_rad)


def test_matrix_files_do_not_depend_on_the_sign_of_zero(tmp_path: Path) -> None:
    w = np.array([[1.0, -0.0], [0.0, -1.0]])
    m = ConversionMatrix(teacher="hoap2", student="khr2hv", teacher_joints=("larm_joint_1", "larm_joint_2"),
                         student_joints=("Left_Shoulder", "Left_Arm1"), weights=w)
    text = m.save(tmp_path / "m.json").read_text(encoding="utf-8")
    assert "-0.0" not in text
    assert json.loads(text)["weights"] == [[1.0, 0.0], [0.0, -1.0]]
