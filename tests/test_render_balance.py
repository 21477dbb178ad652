"""``imitate render --balance``: the centre-of-mass ground marker and the support polygon drawn in the frames
(real MuJoCo playback, offscreen EGL), the legend and the JSON; and the renderer's fall rule, the simulator's
(a NaN head is a fall).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

import robots
from bench.bench_simulate import bench_episode
from engine import render as rd
from engine.balance import support_margin
from engine.render.play import _rollout_states
from engine.sim import SimConfig, Simulator, fallen
from tests.test_render import SMALL, _cli, _motion
from tests.test_sim_diverged import _explode

BALANCE = dataclasses.replace(SMALL, balance=True)


@pytest.fixture(scope="module")
def still() -> rd.Played:
    """The KHR-2HV standing 1 s, simulated, with its balance at 3 times."""
    m = _motion(bench_episode(robots.load("khr2hv"), 1.0, 0.0), "still")
    return rd.play(rd.Track("still", m), np.array([0.0, 0.5, 1.0]), SimConfig(settle_s=0.2), balance=True)


def _changed(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.abs(a.astype(int) - b.astype(int)).sum(axis=2) > 30


def test_play_records_the_com_inside_the_support_polygon(still: rd.Played) -> None:
    assert still.com_xy is not None and still.com_xy.shape == (3, 2)
    assert still.support_xy is not None and len(still.support_xy) == 3
    for com, hull in zip(still.com_xy, still.support_xy, strict=True):
        assert len(hull) >= 3  # both feet flat: an area
        assert support_margin(com, hull) > 0.005, (com, hull)  # standing still: well inside
    # a subset of the samples keeps its balance
    part = still.take(slice(1, 3))
    assert part.com_xy is not None and part.support_xy is not None
    np.testing.assert_array_equal(part.com_xy, still.com_xy[1:])
    assert len(part.support_xy) == 2
    # asked for nothing, nothing is recorded
    plain = rd.play(still.track, still.times_s[:1], SimConfig(settle_s=0.2))
    assert plain.com_xy is None and plain.support_xy is None


def test_marks_change_the_pixels_in_their_colours(still: rd.Played) -> None:
    with rd.Renderer([still], BALANCE) as r:
        fr = r._frames["khr2hv"]
        q = still.qpos[0]
        assert still.com_xy is not None and still.support_xy is not None
        bare = fr.render(q, "motion")
        com = fr.render(q, "motion", com_xy=still.com_xy[0])
        outline = fr.render(q, "motion", support_xy=still.support_xy[0])
        both = r.frame(still, 0)
        again = r.frame(still, 0)
    for img, rgba in ((com, rd.COM_RGBA), (outline, rd.SUPPORT_RGBA)):
        mask = _changed(img, bare)
        assert mask.sum() > 20, mask.sum()
        ys = np.nonzero(mask)[0]
        assert ys.min() > SMALL.height // 2  # on the floor, below the camera's target
        mean = img[mask].astype(float).mean(axis=0)
        want = np.asarray(rgba[:3]) * 255
        hue = np.argsort(want)[-1]  # the mark's strongest channel leads in the changed pixels
        assert mean[hue] == mean.max(), (mean, want)
    np.testing.assert_array_equal(both, again)  # the same pixels twice
    assert (_changed(both, bare) >= _changed(com, bare)).all()
    # without the option the same track is drawn bare
    with rd.Renderer([still], SMALL) as r:
        np.testing.assert_array_equal(r.frame(still, 0), bare)


def test_the_sheet_has_a_legend_only_with_the_marks(still: rd.Played) -> None:
    title = rd.title_height(SMALL.height)
    with rd.Renderer([still], BALANCE) as r:
        sheet = rd.contact_sheet(r, [still])
    assert sheet.size == (3 * SMALL.width, 2 * title + SMALL.height)
    legend = np.asarray(sheet)[title + SMALL.height:]
    magenta = np.asarray(rd.COM_RGBA[:3]) * 255
    assert (np.abs(legend.astype(int) - magenta).sum(axis=2) < 40).sum() > 10  # the legend's disc
    with rd.Renderer([still], SMALL) as r:
        assert rd.contact_sheet(r, [still]).size == (3 * SMALL.width, title + SMALL.height)


def test_kinematic_tracks_get_the_com_only(still: rd.Played) -> None:
    k = rd.play(still.track, still.times_s[:1], SimConfig(settle_s=0.2), kinematic=True, balance=True)
    assert k.com_xy is not None and k.support_xy is None
    assert still.com_xy is not None
    # the home pose's CoM, within the settling of the simulated robot
    assert np.linalg.norm(k.com_xy[0] - still.com_xy[0]) < 0.02
    with rd.Renderer([k], BALANCE) as r:
        fr = r._frames["khr2hv"]
        assert _changed(r.frame(k, 0), fr.render(k.qpos[0], "motion")).sum() > 20


@pytest.mark.parametrize(("extra", "drawn"), [((), ["com", "support"]), (("--kinematic",), ["com"])])
def test_cli_json_says_what_was_drawn(tmp_path: Path, extra: tuple[str, ...], drawn: list[str]) -> None:
    args = ("render", "bow:khr2hv", "--size", "96x72", "--sheet-frames", "2", "--no-animation",
            "--json", "-o", str(tmp_path), *extra)
    done = _cli(*args, "--balance", env={"IMITATE_DATA_DIR": str(tmp_path)})
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["balance"] == drawn
    plain = _cli(*args, "--name", "plain", env={"IMITATE_DATA_DIR": str(tmp_path)})
    assert plain.returncode == 0, plain.stderr
    report = json.loads(plain.stdout)
    assert report["balance"] is None
    assert Path(report["sheet"]).stat().st_size != 0
    text = _cli(*[a for a in args if a != "--json"], "--balance", env={"IMITATE_DATA_DIR": str(tmp_path)})
    assert text.returncode == 0, text.stderr
    assert "centre of mass on the floor" in text.stdout
    assert ("support polygon (navy)" in text.stdout) == ("support" in drawn)


# ---------------------------------------------------------------------------------------------- falls
def test_a_nan_head_is_a_fall_for_the_renderer_as_for_the_simulator() -> None:
    heads = np.array([0.30, 0.29, np.nan, 0.30, 0.10])
    np.testing.assert_array_equal(fallen(heads, 0.2), [False, False, True, False, True])
    assert rd.first_fall_s(heads, 0.2, 0.01) == pytest.approx(0.02)
    assert rd.first_fall_s(np.array([0.3, 0.3]), 0.2, 0.01) is None
    assert rd.first_fall_s(np.array([0.3, 0.2]), 0.2, 0.01) is None  # at the threshold still stands


def test_a_diverged_track_is_drawn_as_fallen(still: rd.Played, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """A real divergence (one servo's gain made absurd, as in tests/test_sim_diverged.py): the renderer's
    rollout reads the head as NaN from there, times the fall as the simulator does, and draws it fallen."""
    monkeypatch.chdir(tmp_path)  # MuJoCo writes its warnings to MUJOCO_LOG.TXT in the working folder
    spec = robots.load("khr2hv")
    targets = np.tile(spec.home_rad, (50, 1))
    targets[10:, 0] = 1.0
    with Simulator(spec, SimConfig(threads=1)) as sim:
        _explode(sim, spec.actuator_names[0])
        expected = sim.run_batch(targets[None], 25.0)[0].time_to_fall_s
        _, _, heads = _rollout_states(sim, targets, 25.0, sim.episode_steps(50, 25.0))
        ttf = rd.first_fall_s(heads, sim.config.fall_fraction * sim.standing_head_height_m, sim.dt_s)
    assert np.isnan(heads).any() and expected is not None and expected < 0.1
    assert ttf == expected
    diverged = dataclasses.replace(still, time_to_fall_s=ttf, com_xy=None, support_xy=None)
    assert rd.fall_index(diverged) == 1 and "falls at" in rd.row_title(diverged)
    with rd.Renderer([diverged], SMALL) as r:
        sheet = np.asarray(rd.contact_sheet(r, [diverged]))
    y = rd.title_height(SMALL.height) + SMALL.height // 2
    red = np.asarray(rd.FALL_RGB)
    assert np.abs(sheet[y, SMALL.width + 1].astype(int) - red).sum() < 30  # the fallen frame's red border
    assert np.abs(sheet[y, 1].astype(int) - red).sum() > 100
