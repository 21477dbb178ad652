"""``imitate motions``: list the built-in motion library (and check it in simulation); ``imitate retarget``.

``imitate motions --check`` runs the checks that decide whether the paper's experiments mean anything on
these models (``motions/library/README.md`` quotes its numbers): that the motions stand, that the ideal
imitations are not exact linear images of the teacher motions, and, for the unstable experiment, whether
the least-squares conversion keeps the student standing through the kick and what stands near it.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

import robots
from cli.common import fmt, print_json
from motions import library

NEIGHBOURHOOD_SAMPLES = 40
"""Conversions sampled around the least-squares matrix for the unstable experiment's check."""

NEIGHBOURHOOD_SEED = 0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("motions", help="list the built-in motion library (teacher motions and ideal imitations)",
                       description="List the built-in motions: name, robots, frames, duration, joints used on "
                                   "each robot, role and provenance. --check plays them in MuJoCo and measures "
                                   "what the experiments depend on (a few seconds).")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument("--check", action="store_true",
                   help="simulate the library's motions and report the per-experiment checks")
    p.set_defaults(func=run_motions)

    r = sub.add_parser("retarget", help="retarget a teacher motion onto the student by matching limb directions",
                       description="Solve, frame by frame, the student joint angles whose upper arms, forearms, "
                                   "thighs, shanks and feet point where the teacher's do (torso frame, relative "
                                   "to each robot's home pose unless --absolute). The output format follows "
                                   "OUT's suffix (.json, .csv, .npz, .RCB).")
    r.add_argument("teacher", metavar="TEACHER_FILE", help="teacher motion: a file or a library motion name")
    r.add_argument("-o", "--output", type=Path, required=True, metavar="STUDENT_FILE", help="file to write")
    r.add_argument("--joints", nargs="+", metavar="JOINT",
                   help="student joints to solve (default: every arm and leg joint); the rest stay at home")
    r.add_argument("--segments", nargs="+", metavar="SEGMENT",
                   help="limb segments to match (default: those the joints turn)")
    r.add_argument("--student", default="khr2hv", choices=robots.ROBOT_NAMES, help="student robot")
    r.add_argument("--absolute", action="store_true", help="match raw directions, not directions from home")
    r.add_argument("--json", action="store_true", help="machine-readable report")
    r.set_defaults(func=run_retarget)


# ---------------------------------------------------------------------------------------------- listing
def rows() -> list[dict[str, Any]]:
    """One object per library motion file (a motion for one robot) with the keys ``imitate motions --json``
    prints: name, robot, frames, duration_s, rate_hz, joints (the joints the experiments use on that robot;
    for a corpus motion, the joints that move in it), teacher_joints, student_joints, role, experiments,
    provenance, description, file, source_rcb (Kondo's file a corpus motion comes from, else null)."""
    out = []
    for e in library.entries():
        for robot in e["robots"]:
            out.append({
                "name": e["name"],
                "robot": robot,
                "frames": e["frames"],
                "duration_s": e["duration_s"],
                "rate_hz": e["rate_hz"],
                "joints": e["teacher_joints"] if robot == "hoap2" else e["student_joints"],
                "teacher_joints": e["teacher_joints"],
                "student_joints": e["student_joints"],
                "role": e["role"],
                "experiments": e["experiments"],
                "provenance": e["provenance"][robot],
                "description": e["description"],
                "file": str(library.path(e["name"], robot)),
                "source_rcb": e.get("source_rcb"),
            })
    return out


def run_motions(args: argparse.Namespace) -> int:
    if args.check:
        report = library_checks()
        if args.json:
            print_json(report)
        else:
            print_checks(report, Console())
        return 0
    data = rows()
    if args.json:
        print_json(data)
        return 0
    console = Console()
    t = Table(title=f"motion library ({library.LIBRARY_DIR})")
    for col in ("name", "robot", "frames", "duration", "joints", "role", "experiments"):
        t.add_column(col)
    for r in data:
        t.add_row(r["name"], r["robot"], str(r["frames"]), f"{r['duration_s']:.2f} s", str(len(r["joints"])),
                  r["role"], ", ".join(r["experiments"]))
    console.print(t)
    for r in data:
        what = "moves" if r["role"] == "corpus" else "uses"
        console.print(f"[bold]{r['name']}[/bold] ({r['robot']}) {what}: {', '.join(r['joints'])}", highlight=False)
        console.print(f"  {r['provenance']}", highlight=False)
    return 0


# ---------------------------------------------------------------------------------------------- checks
def _fall(result: Any) -> dict[str, Any]:
    return {"fell": result.fell, "time_to_fall_s": result.time_to_fall_s,
            "min_head_height_m": round(result.min_head_height_m, 4)}


def stand_checks() -> list[dict[str, Any]]:
    """Every library motion played on its robot: the teacher motions on HOAP-2, the ideals on KHR-2HV."""
    from engine.sim import Simulator

    out = []
    for robot in library.ROBOTS:
        with Simulator(robot) as sim:
            names = [n for n in library.names() if robot in library.entry(n)["files"]]
            motions = {n: library.get(n, robot) for n in names}
            results: dict[str, Any] = {}
            shapes = dict.fromkeys((m.frames, m.rate_hz) for m in motions.values())
            for frames, rate in shapes:  # one batch per length: the corpus motions differ in length
                batch = [n for n, m in motions.items() if (m.frames, m.rate_hz) == (frames, rate)]
                res = sim.run_batch(np.stack([motions[n].full(sim.spec) for n in batch]), rate)
                results.update(zip(batch, res, strict=True))
        out += [{"motion": n, "robot": robot, "role": library.entry(n)["role"], **_fall(results[n])} for n in names]
    return out


def _problem(train_motion: str) -> Any:
    from engine.objectives import Problem

    e = library.entry(train_motion)
    return Problem(robots.load("hoap2"), robots.load("khr2hv"), e["teacher_joints"], e["student_joints"])


def _pairs(problem: Any, names: tuple[str, ...]) -> list[Any]:
    return [problem.pair(n, library.get(n, "hoap2"), library.get(n, "khr2hv")) for n in names]


def experiment_checks() -> dict[str, Any]:
    """Per experiment: concordance of the least-squares optimum (the best any matrix can do on the
    similarity objective) on the training and test motions, and of the naive joint-for-joint copy."""
    from engine import experiments
    from engine.objectives import NAIVE_ROLES

    out: dict[str, Any] = {}
    for name in experiments.names():
        exp = experiments.get(name)
        problem = _problem(exp.train_motion)
        trains = sorted({r.train for r in exp.runs}, key=len)
        test = _pairs(problem, exp.test)
        naive = problem.naive_copy(NAIVE_ROLES)
        rows_ = []
        for train in trains:
            pairs = _pairs(problem, train)
            g = problem.least_squares(pairs)
            rows_.append({"train": list(train),
                          "train_concordance": [round(problem.concordance(g, [p]), 2) for p in pairs],
                          "test_concordance": round(problem.concordance(g, test), 2)})
        out[name] = {"teacher_joints": list(problem.teacher_joints), "student_joints": list(problem.student_joints),
                     "test": list(exp.test), "least_squares": rows_,
                     "naive_copy_test_concordance": round(problem.concordance(naive, test), 2)}
    return out


KICK_STANCE_ROLLS: tuple[str, ...] = ("Left_Hip", "Left_Foot")
"""The student's stance-leg roll joints in the kick (it stands on its left foot)."""
KICK_LEG_PITCH: tuple[str, ...] = ("rleg_joint_3", "rleg_joint_4", "rleg_joint_5")
"""The teacher's kicking-leg pitch joints."""


def unstable_checks() -> dict[str, Any]:
    """The unstable experiment on the kick: the naive copy, the least-squares conversion trained on
    knee_bend_twist, a sample of conversions around it (gaussian steps of the GA's mutation scale on every
    weight), and the least-squares matrix with the stance rolls decoupled from the kicking leg's pitch."""
    from engine import experiments
    from engine.ga import GAConfig
    from engine.objectives import NAIVE_ROLES
    from engine.sim import Simulator

    exp = experiments.get("unstable")
    problem = _problem(exp.train_motion)
    train = _pairs(problem, (exp.train_motion,))
    (kick,) = _pairs(problem, exp.test)
    ls = problem.least_squares(train)
    naive = problem.naive_copy(NAIVE_ROLES)
    ns, nt = problem.ns, problem.nt
    held = ls.reshape(ns, nt).copy()
    for s in KICK_STANCE_ROLLS:
        for t in KICK_LEG_PITCH:
            held[problem.student_joints.index(s), problem.teacher_joints.index(t)] = 0.0
    held_g = held.reshape(-1)
    sigma = GAConfig().mutation_scale
    rng = np.random.default_rng(NEIGHBOURHOOD_SEED)
    near = ls[None] + rng.normal(0.0, sigma, (NEIGHBOURHOOD_SAMPLES, ls.size))
    genomes = np.vstack([ls[None], naive[None], held_g[None], near])
    with Simulator("khr2hv") as sim:
        ttf = sim.time_to_fall_batch(problem.student_full(genomes, kick), kick.rate_hz)
        duration = sim.episode_steps(kick.frames, kick.rate_hz) * sim.dt_s - sim.dt_s
    stands = ttf >= duration - 1e-9
    conc_train = problem.concordance_population(genomes, train)
    conc_kick = problem.concordance_population(genomes, [kick])

    def one(i: int) -> dict[str, Any]:
        return {"kick_fell": bool(not stands[i]), "kick_time_to_fall_s": None if stands[i] else round(float(ttf[i]), 3),
                "train_concordance": round(float(conc_train[i]), 2), "kick_concordance": round(float(conc_kick[i]), 2)}

    near_idx = np.arange(3, len(genomes))
    standing = near_idx[stands[near_idx]]
    best = int(standing[np.argmax(conc_train[standing])]) if standing.size else None
    return {
        "least_squares": one(0),
        "naive_copy": one(1),
        "shift_held": {**one(2), "what": "least squares with the stance rolls (" + ", ".join(KICK_STANCE_ROLLS)
                       + ") decoupled from the kicking leg's pitch (" + ", ".join(KICK_LEG_PITCH) + ")"},
        "neighbourhood": {"samples": NEIGHBOURHOOD_SAMPLES, "sigma": sigma, "seed": NEIGHBOURHOOD_SEED,
                          "standing": int(stands[near_idx].sum()),
                          "best_standing": None if best is None else one(best)},
    }


def library_checks() -> dict[str, Any]:
    """Everything ``imitate motions --check`` reports."""
    return {"stand": stand_checks(), "experiments": experiment_checks(), "unstable_kick": unstable_checks()}


def print_checks(report: dict[str, Any], console: Console) -> None:
    t = Table(title="library motions in MuJoCo (teacher motions on hoap2, ideal imitations on khr2hv)")
    for col in ("motion", "robot", "result", "min head (m)"):
        t.add_column(col)
    for r in report["stand"]:
        res = "stands" if not r["fell"] else f"falls at {r['time_to_fall_s']:.2f} s"
        t.add_row(r["motion"], r["robot"], res, f"{r['min_head_height_m']:.3f}")
    console.print(t)
    t = Table(title="least-squares concordance (%) per experiment (the similarity optimum)")
    for col in ("experiment", "training motions", "on each training motion", "on the test motion", "naive copy (test)"):
        t.add_column(col)
    for name, e in report["experiments"].items():
        for row in e["least_squares"]:
            t.add_row(name, " + ".join(row["train"]), " / ".join(fmt(c, ".2f") for c in row["train_concordance"]),
                      f"{', '.join(e['test'])}: {fmt(row['test_concordance'], '.2f')}",
                      fmt(e["naive_copy_test_concordance"], ".2f"))
    console.print(t)
    u = report["unstable_kick"]
    t = Table(title="unstable experiment: the teacher kick converted onto khr2hv")
    for col in ("conversion", "kick", "concordance knee_bend_twist", "concordance kick"):
        t.add_column(col)

    def add(label: str, r: dict[str, Any]) -> None:
        res = "stands" if not r["kick_fell"] else f"falls at {r['kick_time_to_fall_s']:.2f} s"
        t.add_row(label, res, f"{r['train_concordance']:.2f}", f"{r['kick_concordance']:.2f}")

    add("naive joint-for-joint copy", u["naive_copy"])
    add("least squares (trained on knee_bend_twist)", u["least_squares"])
    add("least squares, stance rolls decoupled", u["shift_held"])
    nb = u["neighbourhood"]
    if nb["best_standing"] is not None:
        add("best standing of the neighbourhood", nb["best_standing"])
    console.print(t)
    console.print(f"neighbourhood of the least-squares matrix (gaussian steps, sigma {nb['sigma']} per weight): "
                  f"{nb['standing']} of {nb['samples']} stand")


# ---------------------------------------------------------------------------------------------- retarget
def run_retarget(args: argparse.Namespace) -> int:
    from motions.io import find_motion, save_motion
    from motions.retarget import retarget

    teacher = find_motion(args.teacher)
    motion, rep = retarget(teacher, args.student, joints=args.joints, segments=args.segments, absolute=args.absolute)
    save_motion(motion, args.output)
    info = {
        "path": str(args.output), "robot": motion.robot, "frames": motion.frames, "rate_hz": motion.rate_hz,
        "joints": list(motion.joint_names), "provenance": motion.provenance,
        "worst_error_deg": round(float(rep.worst_error_deg.max()), 3),
        "mean_error_deg": round(float(rep.mean_error_deg.mean()), 3),
    }
    if args.json:
        print_json(info)
        return 0
    print(f"wrote {args.output}: {motion.robot}, {len(motion.joint_names)} joints, {motion.frames} frames; "
          f"segment direction error mean {info['mean_error_deg']:.2f} deg, worst {info['worst_error_deg']:.2f} deg")
    print(motion.provenance)
    return 0
