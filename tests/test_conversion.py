"""The conversion ``home_s + W · (t − home_t) (+ b)``, clipped to the student's limits, is computed twice: for
a whole population at once by the GA (engine.objectives.Problem.convert) and for one matrix file by export and
convert (motions.matrix.ConversionMatrix.apply_full). These tests pin the two to each other."""

from __future__ import annotations

import numpy as np
import pytest

import robots
from engine.objectives import Problem
from motions import library


@pytest.mark.parametrize("use_bias", [False, True])
@pytest.mark.parametrize("motion", ["arm_raise_rotate", "knee_bend_twist"])
def test_population_conversion_equals_the_matrix_files(motion: str, use_bias: bool) -> None:
    entry = library.entry(motion)
    teacher_spec, student_spec = robots.load("hoap2"), robots.load("khr2hv")
    problem = Problem(teacher_spec, student_spec, entry["teacher_joints"], entry["student_joints"],
                      use_bias=use_bias)
    teacher = library.get(motion, "hoap2")
    example = problem.example(motion, teacher, library.get(motion, "khr2hv"))
    rng = np.random.default_rng(7)
    pop = rng.normal(0.0, 1.5, size=(16, problem.n_genes))  # large weights: the limits bind
    if use_bias:
        pop[:, problem.ns * problem.nt:] = rng.normal(0.0, 0.5, size=(16, problem.ns))
    batch = problem.convert(pop, example)  # (P, frames, ns)
    full_teacher = teacher.full(teacher_spec)
    clipped = 0
    for i, genome in enumerate(pop):
        one = problem.matrix(genome).apply_full(full_teacher)  # (frames, student dof)
        np.testing.assert_allclose(batch[i], one[:, problem.s_idx], rtol=0.0, atol=1e-12)
        others = np.setdiff1d(np.arange(student_spec.dof), problem.s_idx)
        np.testing.assert_array_equal(one[:, others], np.broadcast_to(student_spec.home_rad[others],
                                                                      (len(one), len(others))))
        clipped += int(np.sum((one[:, problem.s_idx] == problem.lo_s) | (one[:,
                                                                             problem.s_idx] == problem.hi_s)))
    assert clipped > 0  # the clipping was exercised, not only the linear part


def test_student_full_is_the_matrix_applied_to_the_motion() -> None:
    """What the stability check simulates (Problem.student_full) is the motion a user exports."""
    entry = library.entry("knee_bend_twist")
    problem = Problem(robots.load("hoap2"), robots.load("khr2hv"), entry["teacher_joints"],
                      entry["student_joints"])
    teacher = library.get("kick", "hoap2").resample_frames(80)
    example = problem.example("kick", teacher, None)
    genome = problem.least_squares([problem.example("knee_bend_twist",
                                                    library.get("knee_bend_twist", "hoap2"),
                                                    library.get("knee_bend_twist", "khr2hv"))])
    student = problem.matrix(genome).apply(teacher)
    np.testing.assert_allclose(problem.student_full(genome, example)[0], student.full(problem.student),
                               rtol=0.0, atol=1e-12)
