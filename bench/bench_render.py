"""Benchmark of ``imitate render``'s work: a 5 s motion, three robots, 80 frames at 320 x 240.

``python bench/bench_render.py [--frames 80] [--size 320x240] [--robots R R R] [--detail D] [--balance]
[--json]``

``--robots`` plays the kick on each robot named (library motion, retargeted for an added robot such as
``op3``, as plain rows) instead of the teacher / ideal / converted tracks; ``--detail`` is passed to
:class:`engine.render.RenderOptions` (``visual`` draws OP3's 929 166-triangle meshes); ``--balance``
records and draws the centre-of-mass marker and the support polygon (``imitate render --balance``).

Measured in one run, on the kick (HOAP-2 teacher; the library's ideal KHR-2HV imitation; the teacher
converted by the naive joint-for-joint copy, which falls):

- **whole**: what ``imitate render`` does for the animation — simulate the three tracks (the lead-in, the
  episode, the poses at 80 times), render 3 x 80 frames, compose them and write the GIF;
- **render alone** (the baseline): the same 3 x 80 frames rendered from the poses already simulated;
- **CPU time** of both (all threads of the process): on a shared machine the wall time waits for the
  other processes, the CPU time much less;
- **shadows on**: a few frames with shadows and reflections, per frame, against the same frames without.

It prints the seconds of each and the ratios whole / render alone and shadows on / off per frame. The goal
is whole <= 10 s on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any


def tracks() -> list[Any]:
    """Teacher, ideal and converted (naive copy) tracks of the kick."""
    import robots
    from engine.objectives import Problem
    from engine.render import Track
    from motions import library
    from robots.roles import naive_map

    teacher = library.get("kick", "hoap2").resample_frames(80)
    ideal = library.get("kick", "khr2hv")
    roles = naive_map("hoap2", "khr2hv")
    problem = Problem(robots.load("hoap2"), robots.load("khr2hv"), tuple(roles.values()), tuple(roles),
                      use_bias=False)
    converted = problem.matrix(problem.naive_copy()).apply(teacher)
    return [Track("teacher HOAP-2", teacher, "teacher"), Track("ideal KHR-2HV", ideal, "ideal"),
            Track("naive copy KHR-2HV", converted, "converted")]


def robot_tracks(robot_names: list[str]) -> list[Any]:
    """The kick on each robot, a plain row each."""
    from engine.render import Track
    from motions import library

    return [Track(f"kick {r}", library.get("kick", r), "motion") for r in robot_names]


def bench(frames: int = 80, width: int = 320, height: int = 240, shadow_frames: int = 4,
          robot_names: list[str] | None = None, detail: str = "auto", balance: bool = False
          ) -> dict[str, Any]:
    from engine import render as rd
    from engine.sim import SimConfig

    ts = robot_tracks(robot_names) if robot_names else tracks()
    cfg = SimConfig(timestep_s=0.005)
    teacher_cfg = SimConfig()
    opts = rd.RenderOptions(width=width, height=height, detail=detail, balance=balance)
    duration = rd.episode_duration_s([t.motion for t in ts], cfg.settle_s)
    times = rd.sample_times(duration, frames)

    with tempfile.TemporaryDirectory() as tmp:
        t0, c0 = time.perf_counter(), time.process_time()
        played = [rd.play(t, times, teacher_cfg if t.role == "teacher" else cfg, balance=balance) for t in ts]
        t_sim = time.perf_counter() - t0
        with rd.Renderer(played, opts) as renderer:
            drawn = renderer.details
            images = rd.animation_frames(renderer, played)
            rd.write_gif(images, Path(tmp) / "bench.gif", duration / max(1, frames - 1))
            whole, whole_cpu = time.perf_counter() - t0, time.process_time() - c0

            t1, c1 = time.perf_counter(), time.process_time()
            for i in range(frames):
                for p in played:
                    renderer.frame(p, i)
            alone, alone_cpu = time.perf_counter() - t1, time.process_time() - c1

            t2 = time.perf_counter()
            for i in range(shadow_frames):
                renderer.frame(played[0], i)
            off = (time.perf_counter() - t2) / shadow_frames
        with rd.Renderer(played[:1], rd.RenderOptions(width=width, height=height, shadows=True)) as shadowed:
            shadowed.frame(played[0], 0)
            t3 = time.perf_counter()
            for i in range(shadow_frames):
                shadowed.frame(played[0], i)
            on = (time.perf_counter() - t3) / shadow_frames
    return {
        "frames": frames, "robots": len(ts), "size": [width, height], "duration_s": duration,
        "whole_s": round(whole, 3), "simulate_s": round(t_sim, 3), "render_alone_s": round(alone, 3),
        "ratio_whole_to_render": round(whole / alone, 3),
        "whole_cpu_s": round(whole_cpu, 3), "render_alone_cpu_s": round(alone_cpu, 3),
        "ratio_cpu_whole_to_render": round(whole_cpu / alone_cpu, 3),
        "frame_s_shadows_off": round(off, 4), "frame_s_shadows_on": round(on, 4),
        "ratio_shadows_on_to_off": round(on / off, 2),
        "converted_time_to_fall_s": played[-1].time_to_fall_s, "detail": drawn, "balance": balance,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=80)
    ap.add_argument("--size", default="320x240")
    ap.add_argument("--robots", nargs="+", help="the kick on these robots instead of teacher/ideal/converted")
    ap.add_argument("--detail", default="auto", choices=("auto", "visual", "collision"))
    ap.add_argument("--balance", action="store_true", help="draw the CoM marker and the support polygon")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.split("x"))
    r = bench(args.frames, w, h, robot_names=args.robots, detail=args.detail, balance=args.balance)
    if args.json:
        print(json.dumps(r, indent=2))
        return 0
    n = r["frames"] * r["robots"]
    print(f"render: {r['robots']} robots x {r['frames']} frames at {w}x{h}, a {r['duration_s']:.2f} s "
          "episode")
    print(f"  whole (simulate {r['simulate_s']:.2f} s + render + compose + GIF): {r['whole_s']:.2f} s")
    print(f"  render alone ({n} frames):                        {r['render_alone_s']:.2f} s "
          f"({1000 * r['render_alone_s'] / n:.1f} ms/frame)")
    print(f"  ratio whole / render alone: {r['ratio_whole_to_render']:.2f}  (goal: whole <= 10 s)")
    print(f"  CPU time (all threads): whole {r['whole_cpu_s']:.2f} s, render alone "
          f"{r['render_alone_cpu_s']:.2f} s, ratio {r['ratio_cpu_whole_to_render']:.2f}")
    print(f"  shadows and reflections on: {1000 * r['frame_s_shadows_on']:.1f} ms/frame vs "
          f"{1000 * r['frame_s_shadows_off']:.1f} off, ratio {r['ratio_shadows_on_to_off']:.1f}")
    print(f"  drawn: {', '.join(f'{k} {v}' for k, v in r['detail'].items())}")
    print(f"  the last row's kick falls at {r['converted_time_to_fall_s']} "
          "s" if r["converted_time_to_fall_s"]
          else "  the last row's kick stands")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
