"""KHR-2HV realism gates on Kondo's real motion files (``robots/khr2hv/README.md`` has the full outcome
table).

a. it stands still at home for 10 s; b. Kondo's motions that stand on the real robot stand here, and the two
that go down on purpose get back up; c. perturbed motions that should fall do fall. The motions play under
the RCB reader's strict timing. Gates b and c run at the scene's 2 ms step and at 5 ms (a faster setting the
GA may use).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator

import mujoco
import pytest

import robots
from engine.sim import SimConfig, Simulator
from motions.motion import Motion
from motions.rcb import RcbFile, load_trajectory, read_rcb
from tests.conftest import KONDO_DIR

STANDS = ["2HV011RC_Bow", "2HV012RC_Kick_Left", "2HV013RC_Kick_Right", "2HV019RC_Punch_Right",
          "2HV020RC_Punch_Left", "2HV022RC_Happy", "2HV001RC_Walk_Forward", "2HV005RC_Side_Step_Left",
          "2HV006RC_Side_Step_Right"]
GETS_UP = ["2HV023RC_Unhappy", "2HV018RC_PushUps"]
TIMESTEPS = [0.002, 0.005]

LATERAL_SHIFT = frozenset({10, 14, 16, 20})  # Left_Hip, Left_Foot, Right_Hip, Right_Foot
ANKLE_PITCH = frozenset({13, 19})  # Left_Ankle, Right_Ankle
CENTER = 16384


def held_at_home(f: RcbFile, channels: frozenset[int]) -> RcbFile:
    """``f`` with the given channels of every pose item at 16384 (HomePos); commands are left alone."""
    items = tuple(
        dataclasses.replace(it, channels=tuple(CENTER if c in channels and v < 32768 else v
                                               for c, v in enumerate(it.channels)))
        if it.type == 0 else it
        for it in f.items)
    return dataclasses.replace(f, items=items)


NEGATIVE = {
    # the kick without its weight shift onto the stance foot (hip and ankle roll held): tips over
    "Kick_Left without lateral shift": ("2HV012RC_Kick_Left", LATERAL_SHIFT),
    "Kick_Right without lateral shift": ("2HV013RC_Kick_Right", LATERAL_SHIFT),
    # the bow without its ankle pitch (the hips fold 1.3 rad, the ankles stay at 0): falls forward
    "Bow without ankle pitch": ("2HV011RC_Bow", ANKLE_PITCH),
}


@pytest.fixture(scope="module", params=TIMESTEPS, ids=lambda dt: f"dt{dt * 1000:g}ms")
def sim(request: pytest.FixtureRequest) -> Iterator[Simulator]:
    with Simulator("khr2hv", SimConfig(timestep_s=request.param)) as s:
        yield s


def motion(stem: str) -> Motion:
    return load_trajectory(KONDO_DIR / f"{stem}.RCB")


def test_a_stands_still_at_home_for_10_s() -> None:
    spec = robots.load("khr2hv")
    m = spec.model()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    built = float(d.site("head").xpos[2])  # the model's head height at HomePos
    with Simulator(spec, SimConfig(settle_s=10.0)) as s:
        r = s.run(spec.home_rad[None], 50.0)
    assert r.duration_s == pytest.approx(10.0)
    assert not r.fell
    for h in (r.standing_head_height_m, r.min_head_height_m, r.final_head_height_m):
        assert abs(h - built) <= 0.02 * built


@pytest.mark.parametrize("stem", STANDS)
def test_b_kondo_motion_stands(sim: Simulator, stem: str) -> None:
    r = sim.run_motion(motion(stem))
    assert not r.fell, f"{stem} fell at {r.time_to_fall_s} s (min head {r.min_head_height_m:.3f} m)"
    assert r.ends_standing


@pytest.mark.parametrize("stem", GETS_UP)
def test_b_goes_down_on_purpose_and_ends_standing(sim: Simulator, stem: str) -> None:
    r = sim.run_motion(motion(stem))
    assert r.fell, f"{stem} should take the head below the threshold (min {r.min_head_height_m:.3f} m)"
    assert r.ends_standing, f"{stem} did not get back up (final head {r.final_head_height_m:.3f} m)"


@pytest.mark.parametrize("case", list(NEGATIVE))
def test_c_perturbed_motion_falls(sim: Simulator, case: str) -> None:
    stem, channels = NEGATIVE[case]
    perturbed = load_trajectory(held_at_home(read_rcb(KONDO_DIR / f"{stem}.RCB"), channels))
    original = sim.run_motion(motion(stem))
    r = sim.run_motion(perturbed)
    assert not original.fell
    assert r.fell and not r.ends_standing, f"{case}: min head {r.min_head_height_m:.3f} m"
