"""engine.balance (support polygon, margins, ZMP) and the balance measures of engine.sim's rollouts."""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np
import pytest

from bench.bench_simulate import LEAN_RAD, bench_episode
from engine.balance import (
    floor_contacts,
    support_margin,
    support_margins,
    support_polygon,
    zmp_xy,
)
from engine.sim import SimConfig, Simulator

RATE = 50.0
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def _reference_margin(p: np.ndarray, pts: np.ndarray) -> float:
    """Signed distance by brute force: hull, then distance to each edge segment, inside by cross products."""
    hull = support_polygon(pts)
    if len(hull) == 0:
        return -np.inf
    if len(hull) == 1:
        return -float(np.linalg.norm(p - hull[0]))
    d = np.inf
    inside = len(hull) >= 3
    for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True):
        ab = b - a
        t = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
        d = min(d, float(np.linalg.norm(p - (a + t * ab))))
        inside &= ab[0] * (p[1] - a[1]) - ab[1] * (p[0] - a[0]) > 0
    return d if inside else -d


def test_the_hull_of_a_square_with_inner_points_is_its_corners_counter_clockwise() -> None:
    pts = np.vstack([SQUARE, [[0.5, 0.5], [0.2, 0.7], [1.0, 0.5]]])  # (1, 0.5) is on an edge: dropped
    hull = support_polygon(pts[::-1])
    assert hull.shape == (4, 2) and {tuple(p) for p in hull} == {tuple(p) for p in SQUARE}
    area2 = sum(a[0] * b[1] - a[1] * b[0] for a, b in zip(hull, np.roll(hull, -1, axis=0), strict=True))
    assert area2 == pytest.approx(2.0)  # positive: counter-clockwise
    assert support_polygon(np.array([[0, 0], [1, 1], [2, 2.0]])).shape == (2, 2)
    assert support_polygon(np.array([[3, 4.0], [3, 4.0]])).shape == (1, 2)
    assert support_polygon(np.empty((0, 2))).shape == (0, 2)


def test_margins_are_positive_inside_negative_outside_and_exact() -> None:
    assert support_margin(np.array([0.5, 0.5]), SQUARE) == pytest.approx(0.5)
    assert support_margin(np.array([0.9, 0.5]), SQUARE) == pytest.approx(0.1)
    assert support_margin(np.array([2.0, 0.5]), SQUARE) == pytest.approx(-1.0)
    assert support_margin(np.array([2.0, 2.0]), SQUARE) == pytest.approx(-np.sqrt(2))  # nearest: a vertex
    # degenerate hulls: a segment and a point have no inside
    seg = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert support_margin(np.array([0.5, 0.3]), seg) == pytest.approx(-0.3)
    assert support_margin(np.array([1.5, 0.0]), seg) == pytest.approx(-0.5)
    assert support_margin(np.array([0.5, 0.0]), seg) == 0.0
    assert support_margin(np.array([0.0, 2.0]), np.array([[0.0, 0.0]])) == pytest.approx(-2.0)
    assert support_margin(np.array([0.0, 0.0]), np.empty((0, 2))) == -np.inf


def test_the_vectorised_margins_equal_a_brute_force_reference() -> None:
    rng = np.random.default_rng(7)
    pts = rng.uniform(-0.1, 0.1, size=(300, 8, 2))
    valid = rng.uniform(size=(300, 8)) < 0.6
    p = rng.uniform(-0.15, 0.15, size=(300, 2))
    got = support_margins(pts, valid, p)
    want = [_reference_margin(p[i], pts[i][valid[i]]) for i in range(300)]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    assert (got > 0).any() and (got < 0).any() and np.isinf(got).any() == (~valid.any(axis=1)).any()


def test_the_zmp_is_the_centre_of_pressure_and_moves_with_horizontal_forces_above_the_floor() -> None:
    pts = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0]])
    assert zmp_xy(pts, np.array([[0, 0, 3.0], [0, 0, 1.0]])) == pytest.approx([0.025, 0.0])
    # a horizontal force applied 0.1 m above the floor shifts the ZMP by h * fx / fz
    high = np.array([[0.0, 0.0, 0.1]])
    assert zmp_xy(high, np.array([[1.0, 0.0, 10.0]])) == pytest.approx([-0.01, 0.0])
    assert np.isnan(zmp_xy(pts, np.zeros((2, 3)))).all()


@pytest.fixture(scope="module")
def sim() -> Iterator[Simulator]:
    with Simulator("khr2hv", SimConfig(settle_s=0.5)) as s:
        yield s


def test_the_sensors_give_the_com_and_the_zmp_of_mj_contact_force(sim: Simulator) -> None:
    m = sim.model
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, sim.standing_state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d.ctrl[:] = sim.spec.home_rad
    mujoco.mj_step(m, d)  # sensors describe the state the step started from; re-forward to compare
    sens = d.sensordata.copy()
    mujoco.mj_setState(m, d, sim.standing_state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(m, d)
    pts, frc = floor_contacts(m, d)
    assert len(pts) == 8 and frc[:, 2].sum() == pytest.approx(9.81 * m.body_subtreemass[1], rel=1e-3)
    b = sim._balance
    np.testing.assert_allclose(b.zmp_xy(sens), zmp_xy(pts, frc), atol=1e-6)
    np.testing.assert_allclose(b.com_xy(sens), d.subtree_com[1, :2], atol=1e-9)
    assert list(b.feet_down(sens)) == [True, True]
    # standing at home the CoM is over the middle of the two soles: ~4 cm from the heel/toe edges
    assert 0.03 < float(b.com_margins(sens)) < 0.06 and 0 < float(b.zmp_margins(sens)) < 0.06


def test_standing_keeps_a_margin_and_tipping_over_the_toes_brings_it_to_the_edge(sim: Simulator) -> None:
    spec = sim.spec
    episodes = np.stack([bench_episode(spec, 0.0, 0.0), bench_episode(spec, 0.5, 0.0),
                         bench_episode(spec, 1.0, LEAN_RAD)])
    stand, squat, lean = sim.run_batch(episodes, RATE)
    assert not stand.fell and stand.min_margin_m is not None and stand.min_margin_m > 0.03
    assert not squat.fell and squat.min_margin_m is not None and squat.min_margin_m > 0
    # the robot tips about its toes: at the fall the CoM is at the soles' front edge
    assert lean.fell and lean.min_margin_m is not None and abs(lean.min_margin_m) < 0.01
    assert lean.min_margin_m < squat.min_margin_m < stand.min_margin_m
    assert lean.time_to_fall_s is not None and lean.min_margin_t_s is not None
    assert 0 <= lean.min_margin_t_s <= lean.time_to_fall_s  # up to the fall, not after it
    ttf, mins = sim.time_to_fall_batch(episodes, RATE, margins=True)
    assert np.array_equal(ttf, sim.time_to_fall_batch(episodes, RATE))
    assert mins.tolist() == [r.min_margin_m for r in (stand, squat, lean)]


def test_margins_are_bit_identical_whatever_the_batch_and_the_thread_count(sim: Simulator) -> None:
    spec = sim.spec
    episodes = np.stack([bench_episode(spec, a, lean) for a, lean in
                         ((0.5, 0.0), (1.0, LEAN_RAD), (0.3, 0.0), (0.4, LEAN_RAD * 0.9))])
    _, mins = sim.time_to_fall_batch(episodes, RATE, margins=True)
    _, rev = sim.time_to_fall_batch(episodes[::-1], RATE, margins=True)
    assert np.array_equal(mins, rev[::-1])
    with Simulator("khr2hv", SimConfig(settle_s=0.5, threads=1)) as one:
        _, single = one.time_to_fall_batch(episodes[1:2], RATE, margins=True)
        assert single[0] == mins[1]
        assert one.run_batch(episodes, RATE) == sim.run_batch(episodes, RATE)
