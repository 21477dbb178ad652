"""``imitate run``: run the paper's experiments in the foreground, store them, and report."""

from __future__ import annotations

import argparse
import signal
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cli.common import (
    add_db_arg,
    add_pair_args,
    fmt,
    foreground_worker,
    open_store,
    pair_kwargs,
    print_json,
    progress_bar,
    rich_console,
    stdout_console,
    stop_on_sigint,
)
from cli.objective_args import add_objective_args, apply_objective
from db.text import literal, printable
from engine import experiments
from engine.contract import METHODS, JobSpecError

if TYPE_CHECKING:
    from rich.console import Console
    from rich.table import Table

    from engine.daemon_worker import Heartbeat
    from engine.jobspec import JobSpec


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run",
                       help="run an experiment in the foreground (corpus; the paper's stable, unstable, "
                                   "double)")
    p.add_argument("experiment", nargs="?",
                   help=f"one of: {experiments.CORPUS} (the cross-validated whole-body "
                                                 "conversion on the motion corpus), "
                                                 f"{', '.join(experiments.names())}")
    p.add_argument("--all", action="store_true",
                   help="run the three experiments and print the paper's comparison")
    p.add_argument("--method", choices=METHODS, help="only this method's run(s)")
    p.add_argument("--generations", type=int, help="generations of the similarity/mixed phase (default 500)")
    p.add_argument("--stability-generations", type=int,
                   help="generations of the separated method's stability phase (default 50)")
    p.add_argument("--population", type=int, help="population size (default 100)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--timestep", type=float, help="physics timestep of the stability checks (s)")
    p.add_argument("--out", type=Path, default=Path("imitate-results"),
                   help="folder for the best matrices (default ./imitate-results)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    from cli.cv_cmd import add_cv_args

    add_cv_args(p, with_common=False)  # corpus: --folds, --loo
    add_pair_args(p)
    add_objective_args(p)
    add_db_arg(p)
    p.set_defaults(func=run)


def _specs(args: argparse.Namespace, name: str) -> list[JobSpec]:
    from engine.jobspec import SimSettings

    sim = SimSettings(timestep_s=args.timestep) if args.timestep else None
    return [apply_objective(s, args) for s in experiments.jobs(
        name, method=args.method, generations=args.generations,
        stability_generations=args.stability_generations,
        population=args.population, seed=args.seed, sim=sim, **pair_kwargs(args),
    )]


def run(args: argparse.Namespace) -> int:
    if args.experiment == experiments.CORPUS and not args.all:
        from cli.cv_cmd import run_corpus

        return run_corpus(args)
    if args.all == bool(args.experiment):
        raise JobSpecError(f"give one experiment ({', '.join(experiments.names())}) or --all")

    from db.versions import versions
    from engine.daemon_worker import Heartbeat

    names = list(experiments.names()) if args.all else [args.experiment]
    plans = {n: _specs(args, n) for n in names}  # validate everything before running anything
    console = rich_console(stderr=True)
    worker = foreground_worker()
    stop, old = stop_on_sigint(console)
    reports = []
    try:
        with open_store(args) as store:
            beat = Heartbeat(store.path, worker, parent=None)
            beat.start()
            for name, specs in plans.items():
                runs = [_run_one(store, spec, args, console, stop, worker, beat) for spec in specs]
                reports.append({"experiment": name, "runs": runs, "versions": versions()})
                if stop.is_set():
                    break
    finally:
        signal.signal(signal.SIGINT, old)
    if args.json:
        print_json(reports[0] if not args.all else {"experiments": reports,
                                                    "comparison": _comparison(reports)})
    else:
        out = stdout_console()
        for rep in reports:
            out.print(_table(rep))
        if args.all:
            for line in _comparison(reports)["findings"]:
                out.print(f"• {line}")
    return 130 if stop.is_set() else 0


def _run_one(store: Any, spec: JobSpec, args: argparse.Namespace, console: Console, stop: threading.Event,
             worker: str, beat: Heartbeat) -> dict[str, Any]:
    from db.versions import versions
    from engine.evolution import Evolution, GenerationRecord
    from engine.worker import run_job

    job_id = store.create_job(spec.to_json(), status="running", worker=worker, versions=versions())
    beat.job = job_id
    evo = Evolution(spec)
    t0 = time.perf_counter()
    with progress_bar(console, disable=args.json and not console.is_terminal) as progress:
        title = printable(f"{spec.experiment}/{spec.label or spec.method} #{job_id}")
        task = progress.add_task("run", total=spec.total_generations, title=title, status="")

        def on_gen(rec: GenerationRecord, _evo: Evolution) -> None:
            status = f"train {rec.train_concordance:4.1f}"
            if rec.test_concordance is not None:
                status += f" test {rec.test_concordance:4.1f}"
            if rec.stability is not None:
                status += f" stab {rec.stability:.2f}"
            progress.update(task, completed=rec.generation + 1, status=status)

        try:
            outcome = run_job(store, job_id, worker, should_stop=stop, on_generation=on_gen,
                              evolution=evo)
        finally:
            beat.job = None
    wall = time.perf_counter() - t0
    row: dict[str, Any] = {"job_id": job_id, "teacher": spec.teacher, "student": spec.student,
                           "method": spec.method, "label": spec.label or spec.method,
                           "status": outcome.status, "wall_s": wall, "matrix_path": None}
    if outcome.status == "failed":
        console.print(literal(f"job {job_id} failed: {outcome.error}", style="red"))
    res = outcome.result
    if res is None:
        row.update(train_concordance=None, test_concordance=None, time_to_fall_s=None, lsq_concordance=None)
        return row
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"{spec.experiment}-{spec.label or spec.method}-seed{spec.seed}-job{job_id}.json"
    res.matrix.save(path)
    lsq = next(b for b in res.baselines if b.name == "least_squares")
    naive = next(b for b in res.baselines if b.name == "naive_copy")
    row.update(
        train_concordance=res.train_concordance, test_concordance=res.test_concordance,
        train_rms_deg=res.train_rms_deg, test_rms_deg=res.test_rms_deg,
        time_to_fall_s=res.test_time_to_fall_s, test_duration_s=res.test_duration_s,
        lsq_concordance=lsq.train_concordance, lsq_test_concordance=lsq.test_concordance,
        lsq_time_to_fall_s=lsq.test_time_to_fall_s,
        naive_concordance=naive.train_concordance, naive_test_concordance=naive.test_concordance,
        naive_time_to_fall_s=naive.test_time_to_fall_s,
        generations=spec.total_generations, matrix_path=str(path),
    )
    return row


def _table(rep: dict[str, Any]) -> Table:
    from rich.table import Table

    pairs = sorted({f"{r['teacher']} -> {r['student']}" for r in rep["runs"]})
    t = Table(title=literal(f"experiment {rep['experiment']} ({', '.join(pairs)})"),
              caption="concordance % on the training / test motions; fall: when the converted test motion "
                      "falls (or that it stands); LSQ = least-squares optimum; naive = joint-for-joint copy")
    for c in ("run", "train", "test", "fall", "LSQ tr/te", "naive tr/te", "wall"):
        t.add_column(c, justify="left" if c == "run" else "right")
    for r in rep["runs"]:
        ttf = fmt(r.get("time_to_fall_s"), ".2f", " s")
        if r.get("test_duration_s") is not None and r.get("time_to_fall_s") is not None \
                and r["time_to_fall_s"] >= r["test_duration_s"] - 1e-9:
            ttf = "stands"
        t.add_row(
            literal(f"{r['label']} #{r['job_id']}" + ("" if r["status"] == "done" else f" ({r['status']})")),
            fmt(r.get("train_concordance"), ".1f"),
            fmt(r.get("test_concordance"), ".1f"),
            ttf,
            f"{fmt(r.get('lsq_concordance'), '.1f')}/{fmt(r.get('lsq_test_concordance'), '.1f')}",
            f"{fmt(r.get('naive_concordance'), '.1f')}/{fmt(r.get('naive_test_concordance'), '.1f')}",
            fmt(r.get("wall_s"), ".0f", "s"),
        )
    return t


TIE_CONCORDANCE = 0.05
"""Concordance differences (percentage points) below this are a tie."""
TIE_TIME_S = 0.02
"""Time-to-fall differences (s) below this are a tie (a few physics steps)."""


def _winner(runs: dict[str, dict[str, Any]], key: str, tie: float) -> str:
    """The run with the largest ``key``, or ``"tie (a, b, ...)"`` when the best are within ``tie``."""
    vals: dict[str, float] = {k: float(v[key]) if v.get(key) is not None else float("-inf") for k,
                              v in runs.items()}
    top = max(vals.values())
    best = [k for k, x in vals.items() if top - x < tie]
    return best[0] if len(best) == 1 else f"tie ({', '.join(best)})"


def _comparison(reports: list[dict[str, Any]]) -> dict[str, Any]:
    """The paper's comparison: the similarity winner, the stability winner, and whether two training
    motions generalise better than one."""
    by = {r["experiment"]: {x["label"]: x for x in r["runs"]} for r in reports}
    findings: list[str] = []
    out: dict[str, Any] = {"findings": findings}
    for exp in ("stable", "unstable"):
        done = {k: v for k, v in by.get(exp, {}).items() if v.get("train_concordance") is not None}
        if not done:
            continue
        sim_w = _winner(done, "train_concordance", TIE_CONCORDANCE)
        stab_w = _winner(done, "time_to_fall_s", TIE_TIME_S)
        out[exp] = {"similarity_winner": sim_w, "stability_winner": stab_w}
        conc = ", ".join(f"{k} {v['train_concordance']:.2f}%" for k, v in done.items())
        falls = ", ".join(f"{k} {fmt(v.get('time_to_fall_s'), '.2f')} s" for k, v in done.items())
        findings.append(f"{exp}: on similarity {sim_w} ({conc}); on stability {stab_w} "
                        f"(time to fall of the converted test motion: {falls})")
    dbl = by.get("double", {})
    if dbl.get("single", {}).get("test_concordance") is not None:
        single = dbl["single"]["test_concordance"]
        for k in ("double-sequential", "double-joint"):
            if dbl.get(k, {}).get("test_concordance") is not None:
                d = dbl[k]["test_concordance"]
                verdict = "generalise better" if d > single else "do not generalise better"
                findings.append(f"double: {k} test concordance {d:.1f}% vs one motion {single:.1f}%: two "
                                f"training motions {verdict}")
                out[f"{k}_generalises_better"] = d > single
    return out
