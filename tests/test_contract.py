"""engine.contract: which stability settings are valid and what is said about each invalid one (a table),
that a job's settings and the simulator's use that one rule, and that an episode's length is one number
wherever it is used."""

from __future__ import annotations

import itertools
from typing import Any

import pytest

from engine.contract import (
    FALL_FRACTION,
    SETTLE_RANGE_S,
    SETTLE_S,
    TIMESTEP_RANGE_S,
    episode_duration_s,
)
from engine.jobspec import JobSpecError, SimSettings
from engine.sim import SimConfig, Simulator

OK = None
CASES: list[tuple[float | None, float, float, str | None]] = [
    # (timestep_s, fall_fraction, settle_s), the simulator's message (the job's: "sim." + it), None: valid
    (None, 0.6, 1.0, OK),  # the defaults; None: the model's own step
    (0.0001, 0.6, 1.0, OK),  # the timestep range's ends are included
    (0.002, 0.6, 1.0, OK),
    (0.01, 0.6, 1.0, OK),
    (0.0, 0.6, 1.0, "timestep_s must be in [0.0001, 0.01] s, got 0.0"),
    (0.00005, 0.6, 1.0, "timestep_s must be in [0.0001, 0.01] s, got 5e-05"),
    (0.0100001, 0.6, 1.0, "timestep_s must be in [0.0001, 0.01] s, got 0.0100001"),
    (0.05, 0.6, 1.0, "timestep_s must be in [0.0001, 0.01] s, got 0.05"),
    (None, 0.01, 1.0, OK),
    (None, 0.99, 1.0, OK),
    (None, 0.0, 1.0, "fall_fraction must be in (0, 1), got 0.0"),  # the fall range's ends are excluded
    (None, 1.0, 1.0, "fall_fraction must be in (0, 1), got 1.0"),
    (None, 1.5, 1.0, "fall_fraction must be in (0, 1), got 1.5"),
    (None, 0.6, 0.0, OK),  # the settle range's ends are included
    (None, 0.6, 10.0, OK),
    (None, 0.6, -0.1, "settle_s must be in [0, 10] s, got -0.1"),
    (None, 0.6, 10.5, "settle_s must be in [0, 10] s, got 10.5"),
    (0.05, 1.5, 10.5, "fall_fraction must be in (0, 1), got 1.5"),  # several wrong: the first is named
    (0.05, 0.6, 10.5, "timestep_s must be in [0.0001, 0.01] s, got 0.05"),
]


def _messages(kw: dict[str, Any]) -> tuple[str | None, str | None]:
    """The job's (SimSettings) and the simulator's (SimConfig) error message for ``kw``; None: accepted."""
    out: list[str | None] = []
    for make, error in ((SimSettings, JobSpecError), (SimConfig, ValueError)):
        try:
            make(**kw)
            out.append(None)
        except error as e:
            out.append(str(e))
    return out[0], out[1]


@pytest.mark.parametrize(("timestep_s", "fall_fraction", "settle_s", "message"), CASES)
def test_valid_settings_and_the_message_for_each_invalid_one(timestep_s: float | None, fall_fraction: float,
                                                             settle_s: float, message: str | None) -> None:
    job, sim = _messages({"timestep_s": timestep_s, "fall_fraction": fall_fraction, "settle_s": settle_s})
    assert sim == message
    assert job == (None if message is None else f"sim.{message}")


def test_the_job_and_the_simulator_use_the_same_rule() -> None:
    """Around every end of the valid ranges (engine.contract's constants), the job accepts what the
    simulator accepts and says the same thing about what it refuses."""
    lo, hi = TIMESTEP_RANGE_S
    s_lo, s_hi = SETTLE_RANGE_S
    timesteps = (None, lo * 0.999, lo, hi, hi * 1.001)
    falls = (0.0, 1e-9, FALL_FRACTION, 1 - 1e-9, 1.0)
    settles = (s_lo - 1e-9, s_lo, SETTLE_S, s_hi, s_hi + 1e-9)
    for timestep_s, fall_fraction, settle_s in itertools.product(timesteps, falls, settles):
        job, sim = _messages({"timestep_s": timestep_s, "fall_fraction": fall_fraction, "settle_s": settle_s})
        assert job == (None if sim is None else f"sim.{sim}"), (timestep_s, fall_fraction, settle_s)


def test_the_episode_length_is_the_time_to_fall_of_a_motion_that_stands() -> None:
    with Simulator("khr2hv", SimConfig(timestep_s=0.005, settle_s=0.5, threads=1)) as sim:
        home = sim.spec.home_rad[None, None].repeat(41, axis=1)  # 41 frames at home: stands
        ttf = sim.time_to_fall_batch(home, 20.0)
        (result,) = sim.run_batch(home, 20.0)
        assert (
            ttf[0]
            == result.duration_s
            == sim.episode_duration_s(41, 20.0)
            == episode_duration_s(41, 20.0, 0.5, 0.005)
            == 2.5
        )
