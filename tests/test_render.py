"""engine.render and ``imitate render``: real MuJoCo playback and offscreen rendering (EGL), checked on the
images — the robot inside the frame, a fallen frame unlike a standing one, sizes and frame counts, the same
bytes twice — and the CLI's errors.
"""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PIL import GifImagePlugin, Image

import robots
from bench.bench_simulate import LEAN_RAD, bench_episode
from engine import render as rd
from engine.sim import SimConfig, Simulator
from motions import library
from motions.motion import Motion
from tests.tui_support import real_db

BIN = Path(sys.executable).parent
IMITATE = str(BIN / "imitate")
RATE = 50.0
SMALL = rd.RenderOptions(width=160, height=120)


def _motion(angles: np.ndarray, name: str) -> Motion:
    spec = robots.load("khr2hv")
    return Motion(robot="khr2hv", joint_names=spec.joint_names, rate_hz=RATE, angles_rad=angles, name=name)


@pytest.fixture(scope="module")
def falling() -> Motion:
    """A KHR-2HV motion built to fall (a lean held past its balance), 1 s at 50 Hz."""
    return _motion(bench_episode(robots.load("khr2hv"), 1.0, LEAN_RAD), "lean")


@pytest.fixture(scope="module")
def standing() -> Motion:
    return _motion(bench_episode(robots.load("khr2hv"), 1.0, 0.0), "still")


def _cli(*args: str, env: dict[str, str] | None = None,
         cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    e = {k: v for k, v in os.environ.items() if k not in ("IMITATE_HOST", "IMITATE_DB")} | (env or {})
    return subprocess.run([IMITATE, *args], capture_output=True, text=True, env=e, cwd=cwd, timeout=600)


def robot_mask(renderer: rd.Renderer, played: rd.Played, i: int) -> np.ndarray:
    """``(h, w)`` pixels where the robot is: the frame against the same view with the robot moved away."""
    frame = renderer.frame(played, i).astype(int)
    away = played.qpos[i].copy()
    away[2] += 50.0  # lifted far above the view; the camera keeps its target (it follows x, y only)
    empty = renderer._frames[played.robot].render(away).astype(int)
    return np.abs(frame - empty).sum(axis=2) > 30


def bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    ys, xs = np.nonzero(mask)
    return int(ys.min()), int(ys.max()), int(xs.min()), int(xs.max())


# ---------------------------------------------------------------------------------------------- playback
def test_simulated_time_to_fall_is_the_simulators(falling: Motion, standing: Motion) -> None:
    cfg = SimConfig(settle_s=0.5)
    with Simulator("khr2hv", cfg) as sim:
        expected = [sim.run_motion(m).time_to_fall_s for m in (falling, standing)]
    times = rd.sample_times(rd.episode_duration_s([falling], cfg.settle_s), 5)
    got = [rd.play(rd.Track(m.name, m), times, cfg).time_to_fall_s for m in (falling, standing)]
    assert expected[0] is not None and expected[1] is None
    assert got == expected
    # at the model's own 5 ms step too (the presets' setting): same rule, same steps
    cfg5 = SimConfig(timestep_s=0.005, settle_s=0.5)
    with Simulator("khr2hv", cfg5) as sim:
        assert rd.play(rd.Track("", falling), times,
                       cfg5).time_to_fall_s == sim.run_motion(falling).time_to_fall_s


def test_kinematic_play_sets_the_joint_angles_on_the_home_base(falling: Motion) -> None:
    spec = robots.load("khr2hv")
    times = falling.times_s[[0, falling.frames // 2, -1]]
    p = rd.play(rd.Track("", falling), times, SimConfig(settle_s=0.5), kinematic=True)
    assert p.kinematic and p.time_to_fall_s is None and p.qpos.shape == (3, spec.home_qpos.size)
    np.testing.assert_array_equal(p.qpos[:, :7], np.tile(spec.home_qpos[:7], (3, 1)))
    np.testing.assert_allclose(p.qpos[2][spec.qpos_adr], spec.clip(falling.full(spec)[-1]))


# ---------------------------------------------------------------------------------------------- images
@pytest.fixture(scope="module")
def scene(falling: Motion) -> Iterator[tuple[rd.Renderer, list[rd.Played]]]:
    """The HOAP-2 at home and the falling KHR-2HV, 6 samples over the episode."""
    cfg = SimConfig(settle_s=0.5)
    teacher = library.get("arm_raise_rotate", "hoap2")
    times = rd.sample_times(rd.episode_duration_s([falling], cfg.settle_s), 6)
    played = [rd.play(rd.Track("teacher", teacher, "teacher"), times, cfg),
              rd.play(rd.Track("converted", falling, "converted"), times, cfg)]
    with rd.Renderer(played, SMALL) as r:
        yield r, played


def test_robot_inside_the_frame_in_the_first_and_last_frames(scene: tuple[rd.Renderer,
                                                                          list[rd.Played]]) -> None:
    renderer, played = scene
    h, w = SMALL.height, SMALL.width
    for p in played:
        for i in (0, len(p.times_s) - 1):
            mask = robot_mask(renderer, p, i)
            assert mask.sum() > 150, f"{p.track.label} frame {i}: no robot pixels"
            top, bottom, left, right = bbox(mask)
            assert top > 0 and bottom < h - 1 and left > 0 and right < w - 1, \
                f"{p.track.label} frame {i}: the robot touches the border {bbox(mask)}"


def test_each_robot_is_framed_to_its_own_size(scene: tuple[rd.Renderer, list[rd.Played]]) -> None:
    renderer, (teacher, student) = scene
    th = np.ptp(bbox(robot_mask(renderer, teacher, 0))[:2])
    sh = np.ptp(bbox(robot_mask(renderer, student, 0))[:2])
    # HOAP-2 0.50 m and KHR-2HV 0.35 m tall, each the same share of its frame's height
    assert 0.85 < th / sh < 1.15, (th, sh)
    assert sh > 0.5 * SMALL.height, sh


def test_same_scale_shows_the_size_difference(scene: tuple[rd.Renderer, list[rd.Played]]) -> None:
    _, played = scene
    with rd.Renderer(played, dataclasses.replace(SMALL, same_scale=True)) as renderer:
        teacher, student = played
        th = np.ptp(bbox(robot_mask(renderer, teacher, 0))[:2])
        sh = np.ptp(bbox(robot_mask(renderer, student, 0))[:2])
    # HOAP-2 0.50 m against KHR-2HV 0.35 m tall
    assert 1.2 < th / sh < 1.7, (th, sh)


def test_fallen_frame_differs_from_the_standing_one(scene: tuple[rd.Renderer, list[rd.Played]]) -> None:
    renderer, (_, student) = scene
    fell = rd.fall_index(student)
    assert fell is not None and fell > 0
    standing, fallen = robot_mask(renderer, student, 0), robot_mask(renderer, student,
                                                                    len(student.times_s) - 1)
    stand_h, fall_h = np.ptp(bbox(standing)[:2]), np.ptp(bbox(fallen)[:2])
    assert fall_h < 0.75 * stand_h, (stand_h, fall_h)
    assert (standing ^ fallen).sum() > 0.3 * standing.sum()


def test_contact_sheet_and_animation_sizes(scene: tuple[rd.Renderer, list[rd.Played]]) -> None:
    renderer, played = scene
    sheet = rd.contact_sheet(renderer, played)
    title = rd.title_height(SMALL.height)
    assert sheet.size == (6 * SMALL.width, 2 * (title + SMALL.height))
    frames = rd.animation_frames(renderer, played)
    assert len(frames) == 6 and all(f.size == (2 * SMALL.width, title + SMALL.height) for f in frames)
    # the converted row's fallen frame is framed in red, the standing ones are not
    fell = rd.fall_index(played[1])
    assert fell is not None
    y = title + SMALL.height + title + SMALL.height // 2
    red = np.array(rd.FALL_RGB)
    assert np.abs(np.array(sheet.getpixel((fell * SMALL.width + 1, y))) - red).sum() < 30
    assert np.abs(np.array(sheet.getpixel((1, y))) - red).sum() > 100


# ---------------------------------------------------------------------------------------------- the CLI
def test_cli_renders_plain_motions_with_sizes_counts_and_the_same_bytes_twice(tmp_path: Path) -> None:
    outs = []
    for k in range(2):
        r = _cli("render", "kick:hoap2", "kick:khr2hv", "-o", str(tmp_path / f"r{k}"), "--frames", "12",
                 "--sheet-frames", "4", "--size", "160x120", "--json")
        assert r.returncode == 0, r.stderr
        outs.append(json.loads(r.stdout))
    a, b = outs
    assert a["frames"] == 12 and a["sheet_frames"] == 4 and a["size"] == [160, 120]
    assert [t["robot"] for t in a["tracks"]] == ["hoap2", "khr2hv"] and a["time_to_fall_s"] is None
    for key in ("sheet", "animation"):
        assert Path(a[key]).read_bytes() == Path(b[key]).read_bytes(), f"{key} differs between two runs"
    with Image.open(a["animation"]) as gif:
        assert isinstance(gif, GifImagePlugin.GifImageFile)
        assert gif.n_frames == 12 and gif.size == (2 * 160, rd.title_height(120) + 120)
    with Image.open(a["sheet"]) as png:
        assert png.size == (4 * 160, 2 * (rd.title_height(120) + 120))


def test_cli_renders_a_job_teacher_ideal_converted(tmp_path: Path) -> None:
    db = real_db(tmp_path / "db")
    r = _cli("render", "1", "3", "--motion", "arm_test_reach", "--db", str(db), "-o", str(tmp_path / "out"),
             "--no-animation", "--size", "160x120", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert [t["role"] for t in out["tracks"]] == ["teacher", "ideal", "converted", "converted"]
    assert [t["job"] for t in out["tracks"]] == [None, None, 1, 3]
    assert out["animation"] is None and out["frames"] == 0
    assert Path(out["sheet"]).name == "job1-3-arm_test_reach-sheet.png"
    with Image.open(out["sheet"]) as png:
        assert png.size == (6 * 160, 4 * (rd.title_height(120) + 120))
    text = _cli("render", "1", "--motion", "arm_test_reach", "--db", str(db), "-o", str(tmp_path / "out"),
                "--no-animation", "--size", "160x120")
    assert text.returncode == 0 and "stands" in text.stdout and "job1-arm_test_reach-sheet.png" in text.stdout


@pytest.mark.parametrize(("args", "message"), [
    (("render",), "nothing to render"),
    (("render", "kick:hoap2", "--size", "big"), "--size 'big': expected WIDTHxHEIGHT"),
    (("render", "kick:hoap2", "--frames", "0"), "--frames must be in [1, 1000]"),
    (("render", "kick:hoap2", "--times", "99"), "--times 99: the episode lasts 5.94 s"),
    (("render", "7", "--db", "{db}"), "needs --motion NAME"),
    (("render", "kick:hoap2", "--motion", "kick"), "--motion goes with job ids or --matrix"),
    (("render", "no_such_motion:khr2hv"), "no_such_motion"),
])
def test_cli_errors_are_one_line(tmp_path: Path, args: tuple[str, ...], message: str) -> None:
    r = _cli(*(a.replace("{db}", str(tmp_path / "x.db")) for a in args), "-o", str(tmp_path / "out"))
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert message in r.stderr and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, (
        r.stderr
    )


def test_no_offscreen_gl_names_the_backend_and_the_variable(tmp_path: Path) -> None:
    env = {"MUJOCO_GL": "glfw", "DISPLAY": "", "WAYLAND_DISPLAY": ""}
    r = _cli("render", "kick:khr2hv", "-o", str(tmp_path), "--no-animation", env=env)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "no offscreen OpenGL: the glfw backend failed" in r.stderr and ("set "
                                                                           "MUJOCO_GL") in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_mp4_through_ffmpeg_or_a_clear_error(tmp_path: Path) -> None:
    import shutil

    args = ("render", "kick:khr2hv", "--frames", "4", "--sheet-frames", "1", "--size", "96x72", "--mp4",
            "--json")
    if shutil.which("ffmpeg") is None:
        r = _cli(*args, "-o", str(tmp_path))
        assert r.returncode == 2 and "--mp4 needs ffmpeg on PATH" in r.stderr, r.stderr
        return
    outs = []
    for k in range(2):
        r = _cli(*args, "-o", str(tmp_path / f"m{k}"))
        assert r.returncode == 0, r.stderr
        outs.append(Path(json.loads(r.stdout)["video"]))
    data = outs[0].read_bytes()
    assert data[4:8] == b"ftyp" and data == outs[1].read_bytes()


# ---------------------------------------------------------------------------------------------- pictures
def test_the_view_follows_the_motion(standing: Motion) -> None:
    """Auto: the side view for a kick (the legs move forward, toward a front camera), iso for arm motions
    and a still robot; a view asked for is kept."""
    cfg = SimConfig()
    kick = library.get("kick", "khr2hv")
    times = rd.sample_times(kick.duration_s, 12)
    kicked = rd.play(rd.Track("kick", kick, "ideal"), times, cfg, kinematic=True)
    arms = rd.play(rd.Track("arms", library.get("arm_raise_rotate", "khr2hv"), "ideal"), times, cfg,
                   kinematic=True)
    still = rd.play(rd.Track("still", standing, "motion"), times, cfg, kinematic=True)
    with rd.Renderer([kicked, arms], SMALL) as r:
        assert r.view == "side"
    with rd.Renderer([arms, still], SMALL) as r:
        assert r.view == "iso"
    with rd.Renderer([kicked], dataclasses.replace(SMALL, view="front")) as r:
        assert r.view == "front"
    with pytest.raises(rd.RenderError, match="view must be auto or one of front, side, iso"):
        rd.RenderOptions(view="top")


def test_rows_are_tinted_by_role_and_a_still_row_says_so() -> None:
    times = np.zeros(1)
    still = _motion(np.tile(robots.load("khr2hv").home_rad, (50, 1)), "home")
    played = {role: rd.play(rd.Track(role, still, role), times, SimConfig(), kinematic=True)
              for role in ("teacher", "ideal", "converted")}
    with rd.Renderer(list(played.values()), SMALL) as r:
        mean = {}
        for role, p in played.items():
            mask = robot_mask(r, p, 0)
            mean[role] = r.frame(p, 0)[mask].mean(axis=0)  # (3,) RGB of the robot's pixels
        sheet = rd.contact_sheet(r, [played["converted"]])
    assert mean["teacher"][2] > mean["teacher"][0] + 20  # blue
    assert mean["ideal"][1] > max(mean["ideal"][0], mean["ideal"][2]) + 20  # green
    assert mean["converted"][0] > mean["converted"][2] + 40  # orange
    assert not played["converted"].moves and rd.row_title(played["converted"]).endswith("· no joint moves")
    assert sheet.size == (SMALL.width, rd.title_height(SMALL.height) + SMALL.height)
    kick = rd.play(rd.Track("kick", library.get("kick", "khr2hv")), times, SimConfig(), kinematic=True)
    assert kick.moves and "no joint moves" not in rd.row_title(kick)


def test_sky_above_and_a_light_floor_below(scene: tuple[rd.Renderer, list[rd.Played]]) -> None:
    renderer, played = scene
    frame = renderer.frame(played[0], 0).astype(int)
    top, bottom = frame[1, 1], frame[-2, 1]
    assert top[2] > top[0] + 20, top  # the sky is blue at the top
    assert bottom.min() > 170, bottom  # the floor is light


def test_collision_shapes_draw_the_robot_too(scene: tuple[rd.Renderer, list[rd.Played]]) -> None:
    _, played = scene
    with rd.Renderer(played[1:], dataclasses.replace(SMALL, detail="collision")) as r:
        assert r.details == {"khr2hv": "collision"}
        assert robot_mask(r, played[1], 0).sum() > 150
    with rd.Renderer(played[1:], SMALL) as r:
        assert r.details == {"khr2hv": "visual"}  # primitives: far below the triangle budget


def test_ideal_labels_name_their_source() -> None:
    assert library.source_kind("kick", "khr2hv") == "Kondo's original"
    assert library.source_kind("arm_raise_rotate", "khr2hv") == "retargeted"
    assert library.source_kind("kick", "hoap2") == "keyframes"
    assert library.source_kind("walk_forward", "hoap2") == "retargeted"


@pytest.mark.parametrize("value", ["bogus", "off", "x\x1by"])
def test_an_unknown_mujoco_gl_is_one_line(tmp_path: Path, value: str) -> None:
    r = _cli("render", "kick:khr2hv", "-o", str(tmp_path), "--no-animation", env={"MUJOCO_GL": value})
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert "is not an OpenGL backend" in r.stderr and "\x1b" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_osmesa_without_the_library_is_one_clean_line(tmp_path: Path) -> None:
    import ctypes.util

    if ctypes.util.find_library("OSMesa") is not None:
        pytest.skip("OSMesa is installed here: the backend works")
    r = _cli("render", "kick:khr2hv", "-o", str(tmp_path), "--no-animation", env={"MUJOCO_GL": "osmesa"})
    assert r.returncode == 2 and "no offscreen OpenGL: the osmesa backend failed" in r.stderr, r.stderr
    assert "Exception ignored" not in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
