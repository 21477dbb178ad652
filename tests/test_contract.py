"""engine.contract: a job's stability settings and the simulator's accept exactly the same values, and an
episode's length is one number wherever it is used."""

from __future__ import annotations

import itertools
from typing import Any

import pytest

from engine.contract import TIMESTEP_RANGE_S, episode_duration_s
from engine.jobspec import JobSpecError, SimSettings
from engine.sim import SimConfig, Simulator

TIMESTEPS = (None, 0.0, 0.00005, TIMESTEP_RANGE_S[0], 0.002, 0.005, TIMESTEP_RANGE_S[1], 0.0100001, 0.02,
             0.05)
FALL_FRACTIONS = (0.0, 0.01, 0.6, 0.99, 1.0, 1.5)
SETTLES = (-0.1, 0.0, 1.0, 10.0, 10.5)


@pytest.mark.parametrize(("timestep_s", "fall_fraction", "settle_s"),
                         list(itertools.product(TIMESTEPS, FALL_FRACTIONS, SETTLES)))
def test_job_and_simulator_accept_the_same_settings(timestep_s: float | None, fall_fraction: float,
                                                    settle_s: float) -> None:
    kw: dict[str, Any] = {"timestep_s": timestep_s, "fall_fraction": fall_fraction, "settle_s": settle_s}
    try:
        SimSettings(**kw)
        job_ok, job_msg = True, ""
    except JobSpecError as e:
        job_ok, job_msg = False, str(e)
    try:
        SimConfig(**kw)
        sim_ok, sim_msg = True, ""
    except ValueError as e:
        sim_ok, sim_msg = False, str(e)
    assert job_ok == sim_ok, (job_msg, sim_msg)
    assert job_msg == (f"sim.{sim_msg}" if sim_msg else "")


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
