"""A simulation whose state turns NaN, Inf or huge is a failure, never a stand: MuJoCo resets such a state to
the model's reference pose (its time back to 0), which read as a standing head. The episode falls at the
step it diverged; a robot that diverges standing at home is refused naming its scene."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import robots
from engine.sim import SimConfig, Simulator


@pytest.fixture
def in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT in the working folder
    robots.load.cache_clear()
    yield tmp_path
    robots.load.cache_clear()


def _explode(sim: Simulator, actuator: str) -> None:
    """Make one servo's gain absurd (1e9 N·m/rad, torque unlimited): the next steps diverge."""
    a = sim.model.actuator(actuator).id
    sim.model.actuator_gainprm[a, 0] = 1e9
    sim.model.actuator_biasprm[a, 1] = -1e9
    sim.model.actuator_forcerange[a] = [-1e12, 1e12]


def test_an_episode_that_diverges_falls_at_that_step(in_tmp: Path) -> None:
    spec = robots.load("khr2hv")
    sim = Simulator(spec, SimConfig(threads=1))
    targets = np.tile(spec.home_rad, (2, 50, 1))
    targets[:, 10:, 0] = 1.0
    healthy = sim.run_batch(targets, 25.0)[0]
    assert not healthy.fell and np.isfinite(healthy.min_head_height_m)
    _explode(sim, spec.actuator_names[0])
    results = sim.run_batch(targets, 25.0)
    for r in results:
        assert r.fell and r.time_to_fall_s is not None and r.time_to_fall_s < 0.1
        assert np.isnan(r.min_head_height_m)
    times = sim.time_to_fall_batch(targets, 25.0)
    assert times.tolist() == [r.time_to_fall_s for r in results]


def test_a_robot_that_diverges_standing_at_home_is_refused(in_tmp: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    folder = in_tmp / "path" / "boom"
    shutil.copytree(robots.scene_path("khr2hv").parent, folder)
    xml = folder / "khr2hv.xml"
    old = '<position class="khr2hv" name="Head" joint="Head"/>'
    assert old in xml.read_text()
    xml.write_text(xml.read_text().replace(old, '<position class="khr2hv" name="Head" joint="Head" kp="1e9" '
                                                'kv="0" forcerange="-1e12 1e12"/>'))
    monkeypatch.setenv("IMITATE_ROBOT_PATH", str(in_tmp / "path"))
    with pytest.raises(ValueError, match=f"{folder / 'scene.xml'}: standing at home the simulation diverges"):
        Simulator("boom", SimConfig(threads=1))
