"""``imitate front``: the Pareto front a ``method = "pareto"`` job stored, and its points' matrices."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from cli import CliError
from cli.common import add_db_arg, open_store, print_json
from db.text import printable


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "front", help="the Pareto front of a pareto job (similarity, balance) and its points' matrices",
        description="List the first front a pareto job (NSGA-II over similarity and the balance score) "
                    "stored for a generation (default: its last committed one): each point's "
                    "similarity, balance score, whether it stands on every training motion on every "
                    "robot, and which one the job takes away. --out writes every point's conversion "
                    "matrix (JSON) into a folder; the population of that generation must be kept (the "
                    "last one always is; submit --keep-every keeps others). For a cross-validation job: "
                    "its last run.")
    p.add_argument("job", type=int, metavar="JOB")
    p.add_argument("--generation", type=int, metavar="G", help="this generation instead of the last")
    p.add_argument("--out", type=Path, metavar="DIR", help="write each point's matrix to DIR")
    p.add_argument("--json", action="store_true",
                   help='print {"job", "generation", "front": [{"index", "similarity", "balance", '
                        '"stands", "chosen", "matrix_path"}]}')
    add_db_arg(p)
    p.set_defaults(func=front)


def _problem(spec_json: str) -> Any:
    """The job's :class:`engine.objectives.Problem` (its robots and joints; no motion is loaded)."""
    import robots
    from engine.cv import CvSpec, is_cv
    from engine.jobspec import JobSpec
    from engine.objectives import Problem

    spec = CvSpec.loads(spec_json).job if is_cv(spec_json) else JobSpec.loads(spec_json)
    return Problem(robots.load(spec.teacher), robots.load(spec.student), spec.teacher_joints,
                   spec.student_joints, use_bias=spec.use_bias)


def _population(store: Any, job_id: int, generation: int) -> Any:
    """``(P, G)`` the committed population of ``generation`` of the job (a clear error if it was not kept)."""
    from db.store import decode_array

    row = store.conn.execute("SELECT population, population_dtype, population_shape FROM populations "
                             "WHERE job_id = ? AND generation = ?", (job_id, generation)).fetchone()
    if row is None:
        raise CliError(f"job {job_id}: the population of generation {generation} was not kept (the last "
                       "generation's always is; submit --keep-every K keeps every K-th)")
    return decode_array(row["population"], row["population_dtype"], row["population_shape"])


def front(args: argparse.Namespace) -> int:
    from engine.pareto import read_front

    with open_store(args, readonly=True) as store:
        job = store.job(args.job)
        rows = store.generations(args.job)
        if args.generation is not None:
            rows = [r for r in rows if r["generation"] == args.generation]
        rows = [r for r in rows if r["front"]]
        if not rows:
            which = f"generation {args.generation}" if args.generation is not None else "any generation"
            raise CliError(f"job {args.job} stored no Pareto front for {which} (only method = \"pareto\" "
                           "jobs do)")
        row = rows[-1]
        points = read_front(row["front"])
        g = int(row["generation"])
        if args.out is not None:
            pop = _population(store, args.job, g)
            problem = _problem(job["spec"])
            args.out.mkdir(parents=True, exist_ok=True)
            for p in points:
                m = problem.matrix(pop[p["index"]], method="pareto", job=args.job, generation=g,
                                   similarity=p["similarity"], balance=p["balance"], stands=p["stands"],
                                   chosen=p["chosen"])
                p["matrix_path"] = str(m.save(args.out / f"front-job{args.job}-g{g}-{p['index']:03d}.json"))
    if args.json:
        print_json({"job": args.job, "generation": g, "front": points})
        return 0
    print(printable(f"job {args.job}, generation {g}: {len(points)} point(s) on the first front"))
    print(f"{'index':>5}  {'similarity':>10}  {'balance':>8}  stands  chosen")
    for p in points:
        print(printable(f"{p['index']:>5}  {p['similarity']:>10.4f}  {p['balance']:>8.4f}  "
                        f"{'yes' if p['stands'] else 'no':>6}  {'*' if p['chosen'] else '':>6}"
                        + (f"  {p['matrix_path']}" if "matrix_path" in p else "")))
    return 0
