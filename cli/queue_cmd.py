"""The job queue: ``imitate submit``, ``jobs``, ``show``, ``cancel``/``pause``/``resume``, ``logs``; and the
job side of ``imitate export JOB``.

Reads open the database read-only and build their output with db.views, so the CLI and the TUI show the
same numbers; ``submit`` validates everything (experiment or job file, motions, joints, ranges) before it
queues anything. (About 500 lines: the seven commands share their readers and printers, which a module per
command would have to import back from one another.)
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
import json
import math
import select
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cli import CliError
from cli.common import add_db_arg, add_pair_args, fmt, open_store, pair_kwargs, print_json, rich_console
from cli.objective_args import add_objective_args, apply_objective
from cli.remote import STDIN, ships
from db import Store, StoreError, views
from db.text import literal, printable
from engine import experiments
from engine.contract import METHODS, JobSpecError

if TYPE_CHECKING:
    from rich.table import Table

    from engine.jobspec import JobSpec

DEFAULT_KEEP_EVERY = 10
FOLLOW_POLL_S = 0.5


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("submit", help="queue the runs of an experiment, or a job file, for the daemon")
    ships(p.add_argument("target", metavar="EXPERIMENT|JOB.toml",
                         help=f"an experiment ({', '.join(experiments.names())}), corpus (the "
                              "cross-validated corpus preset; also: cv) or a job file (TOML; - reads stdin)"),
          STDIN, suffixes=(".toml",))
    p.add_argument("--method", choices=METHODS,
                   help="only this method's run(s) / override the job file's method")
    p.add_argument("--seed", type=int, help="random seed (default 0, or the job file's)")
    p.add_argument("--generations", type=int, help="generations of the similarity/mixed phase")
    p.add_argument("--stability-generations", type=int,
                   help="generations of the separated method's stability phase")
    p.add_argument("--population", type=int, help="population size")
    p.add_argument("--folds", type=int, help=f"corpus/cv: folds of the cross-validation (default "
                                             f"{experiments.CORPUS_FOLDS}; 0: leave one motion out)")
    add_pair_args(p, job_file=True)
    add_objective_args(p)
    p.add_argument("--keep-every", type=int, metavar="K",
                   help=f"keep the population of every K-th generation, and always the latest (default "
                        f"{DEFAULT_KEEP_EVERY}; 0: only the latest)")
    p.add_argument("--json", action="store_true", help='print {"ids": [...]}')
    p.add_argument("--dry-run", action="store_true",
                   help="validate and print what would be queued and its expected cost, queue nothing "
                        '(--json: {"jobs": [{"experiment", "method", "label", "generations", "population", '
                        '"episodes", "steps", "expected_s"}], "expected_s"})')
    add_db_arg(p)
    p.set_defaults(func=submit)

    j = sub.add_parser("jobs", help="list the jobs: status, progress, best concordance, ETA")
    j.add_argument("--status", action="append", metavar="STATUS",
                   help="only jobs with this status (repeatable)")
    j.add_argument("--json", action="store_true", help="machine-readable output")
    add_db_arg(j)
    j.set_defaults(func=jobs)

    s = sub.add_parser("show", help="one job: spec, progress, best matrix, result")
    s.add_argument("job", type=int, metavar="JOB")
    s.add_argument("--history", action="store_true", help="also every generation's record")
    s.add_argument("--events", action="store_true",
                   help='with --json: also the job\'s log ("events", as `imitate logs --json`), in one call')
    s.add_argument("--json", action="store_true", help="machine-readable output")
    add_db_arg(s)
    s.set_defaults(func=show)

    for action, text in (("cancel", "cancel jobs (a running job stops within one simulation segment)"),
                         ("pause", "pause jobs (a running job stops within one simulation segment and keeps "
                                   "its last committed generation)"),
                         ("resume", "queue paused jobs again (they continue from their last generation)")):
        c = sub.add_parser(action, help=text)
        c.add_argument("jobs", type=int, nargs="+", metavar="JOB")
        c.add_argument("--json", action="store_true", help='print [{"id", "status"}, ...]')
        add_db_arg(c)
        c.set_defaults(func=control, action=action)

    lg = sub.add_parser("logs", help="a job's log (events)")
    lg.add_argument("job", type=int, metavar="JOB")
    lg.add_argument("--follow", "-f", action="store_true",
                    help="keep printing new lines until the job ends, with the newest committed generation's "
                         "progress every half second (text only; --json prints the events alone)")
    lg.add_argument("--json", action="store_true",
                    help="a JSON list of {id, at, level, message}; with --follow one JSON object per line")
    add_db_arg(lg)
    lg.set_defaults(func=logs)


# ---------------------------------------------------------------------------------------------- submit
def _overrides(spec: JobSpec, args: argparse.Namespace) -> JobSpec:
    from engine.ga import GAConfig

    changes: dict[str, Any] = dict(pair_kwargs(args))
    for key in ("method", "seed", "generations", "stability_generations"):
        v = getattr(args, key)
        if v is not None:
            changes[key] = v
    if args.population is not None:
        try:
            changes["ga"] = GAConfig(**{**spec.ga.to_json(), "population": args.population})
        except ValueError as e:
            raise JobSpecError(f"--population {args.population}: {e}") from None
    return spec.with_(**changes) if changes else spec


def is_job_file(target: str) -> bool:
    return target == "-" or target.lower().endswith(".toml") or Path(target).is_file()


def plan(args: argparse.Namespace) -> tuple[list[Any], int]:
    """The validated job specs (a :class:`JobSpec`, or an ``engine.cv.CvSpec`` for a cross-validation) a
    ``submit`` would queue and their population retention."""
    from engine import jobtoml
    from engine.jobspec import check_fits

    keep: int | None = args.keep_every
    specs: list[Any]
    jf: jobtoml.JobFile | None = None
    if is_job_file(args.target):
        jf = jobtoml.load(args.target)
        if jf.cv is not None:
            folds = jf.cv.folds if args.folds is None else args.folds
            specs = [dataclasses.replace(jf.cv, job=_overrides(jf.spec, args), folds=folds)]
        else:
            specs = [_overrides(jf.spec, args)]
        if keep is None:
            keep = jf.keep_every
    elif args.target in (experiments.CORPUS, "cv"):
        specs = [experiments.corpus_cv(method=args.method or "separated", generations=args.generations,
                                       stability_generations=args.stability_generations,
                                       population=args.population,
                                       seed=args.seed or 0, folds=args.folds if args.folds is not None
                                       else experiments.CORPUS_FOLDS, **pair_kwargs(args))]
    elif args.target in experiments.names():
        specs = experiments.jobs(args.target, method=args.method, generations=args.generations,
                                 stability_generations=args.stability_generations, population=args.population,
                                 seed=args.seed or 0, **pair_kwargs(args))
    else:
        raise JobSpecError(f"unknown experiment {args.target!r}; valid experiments: "
                           f"{', '.join(experiments.names())} (or give a job file ending in .toml)")
    specs = [apply_objective(s, args) for s in specs]
    keep = DEFAULT_KEEP_EVERY if keep is None else keep
    if keep < 0:
        raise JobSpecError(f"--keep-every must be >= 0, got {keep}")
    for spec in specs:
        jobtoml.check_motions(getattr(spec, "job", spec), jf)  # a cross-validation: its template job
        check_fits(getattr(spec, "job", spec), where=args.target)
    return specs, keep


def submit(args: argparse.Namespace) -> int:
    from engine import daemon

    specs, keep = plan(args)  # everything is validated before anything is queued
    if args.dry_run:
        return dry_run(specs, args.json)
    with open_store(args) as store:  # one transaction: all the jobs are queued, or none
        ids = store.create_jobs([s.to_json() for s in specs], population_every=keep)
        db_path = store.path
    if args.json:
        print_json({"ids": ids})
    else:
        for i, s in zip(ids, specs, strict=True):
            print(printable(f"queued job {i}: {s.experiment}/{s.label or s.method} ({s.total_generations} "
                            f"generations, seed {s.seed})"))
    if not daemon.status(db_path)["running"]:
        print(f"imitate: note: no daemon is running for {db_path}; the job(s) wait until `imitate daemon "
              "start`",
              file=sys.stderr)
    return 0


def dry_run(specs: list[JobSpec], as_json: bool) -> int:
    """``submit --dry-run``: the jobs a submit would queue and their expected cost (engine.cost)."""
    from engine.cost import cv_cost, job_cost

    jobs = []
    for s in specs:
        job = getattr(s, "job", s)  # a cross-validation (engine.cv.CvSpec): its template job's population
        cost = cv_cost(s) if job is not s else job_cost(s)
        jobs.append({"experiment": s.experiment, "method": s.method, "label": s.label or s.method,
                     "generations": s.total_generations, "population": job.ga.population, **cost.to_json()})
    total = sum(j["expected_s"] for j in jobs)
    if as_json:
        print_json({"jobs": jobs, "expected_s": total})
        return 0
    for j in jobs:
        print(printable(f"would queue {j['experiment']}/{j['label']}: {j['generations']} generations x "
                        f"{j['population']}, {j['episodes']} stability episodes, about "
                        f"{_duration(j['expected_s'])}"))
    print(f"expected computing time: about {_duration(total)} at most (nothing queued: --dry-run)")
    return 0


# ---------------------------------------------------------------------------------------------- reads
def _when(t: float | None) -> str:
    return dt.datetime.fromtimestamp(t).strftime("%Y-%m-%d %H:%M:%S") if t else "—"


def _duration(s: float | None) -> str:
    if s is None or not math.isfinite(s):
        return "—"
    n = round(s)
    return (
        f"{n // 3600}h{n % 3600 // 60:02d}m"
        if n >= 3600
        else f"{n // 60}m{n % 60:02d}s"
        if n >= 60
        else f"{n}s"
    )


def _fall(ttf_s: float | None, stands: bool | None, what: str = "") -> str:
    """``stands`` for a motion that never fell, else its time to fall (after ``what``)."""
    return "stands" if stands else f"{what}{fmt(ttf_s, '.2f', ' s')}"


def _eta(v: dict[str, Any]) -> str:
    """The time left; ``paused`` for a paused job, ``—`` for one that ended."""
    return (
        "paused" if v["status"] == "paused" else "—" if v["status"] in views.ENDED else _duration(v["eta_s"])
    )


def _status(v: dict[str, Any]) -> str:
    req = v.get("requested")
    return f"{v['status']} ({req}ing)" if req and v["status"] == "running" else v["status"]


def jobs(args: argparse.Namespace) -> int:
    with open_store(args, readonly=True) as store:
        rows = views.read_jobs(store, tuple(args.status) if args.status else None)
    if args.json:
        print_json(rows)
        return 0
    if not rows:
        print("no jobs (queue some with `imitate submit`)")
        return 0
    from rich.table import Table

    t = Table()
    for c in ("id", "experiment", "run", "status", "generation", "best conc.", "test conc.", "time to fall",
              "ETA", "worker"):
        t.add_column(c,
                     justify="right" if c in ("id", "generation", "best conc.", "test conc.", "time to fall",
                                                  "ETA") else "left")
    for v in rows:
        t.add_row(str(v["id"]), literal(v["experiment"]), literal(v["label"] or v["method"]),
                  literal(_status(v)),
                  f"{v['generation'] + 1}/{v['generations']}", fmt(v["best_concordance"], ".1f", "%"),
                  fmt(v["test_concordance"], ".1f", "%"), _fall(v["time_to_fall_s"], v.get("stands")),
                  _eta(v), literal(v["worker"] or ""))
    rich_console(width=160).print(t)
    return 0


def _read_job(store: Store, job: int, history: bool = False) -> dict[str, Any]:
    try:
        return views.read_job(store, job, history=history)
    except StoreError as e:
        raise CliError(str(e)) from None


def show(args: argparse.Namespace) -> int:
    with open_store(args, readonly=True) as store:
        v = _read_job(store, args.job, history=args.history)
        if args.events:
            v["events"] = views.read_events(store, args.job)
    if args.json:
        print_json(v)
        return 0
    from rich.table import Table

    from db.versions import describe
    from engine.results import matrix_json

    spec = v["spec"]
    lines = [
        f"job {v['id']}: {v['experiment']}/{v['label'] or v['method']} — {_status(v)}",
        f"  method {v['method']}, seed {spec['seed']}, population {spec['ga']['population']}, "
        f"generation {v['generation'] + 1}/{v['generations']}, ETA {_eta(v)}",
        f"  train {', '.join(spec['train'])}; test {', '.join(spec['test']) or '—'}",
        f"  {spec.get('teacher', 'hoap2')} -> {spec.get('student', 'khr2hv')}: joints "
        f"{len(spec['teacher_joints'])} teacher -> {len(spec['student_joints'])} student",
        f"  created {_when(v['created_at'])}, started {_when(v['started_at'])}, finished "
        f"{_when(v['finished_at'])}"
        + (f", worker {v['worker']}" if v["worker"] else ""),
        f"  versions {describe(v['versions'])}",
    ]
    b = v["best"]
    if b:
        lines.append(
            f"  best (generation {b['generation']}): concordance "
            f"{fmt(b['concordance'], '.1f', '%')}, test {fmt(b['test_concordance'], '.1f', '%')}, "
            f"fitness {fmt(b['fitness'], '.4g')}, "
            f"{_fall(b['time_to_fall_s'], None if v['result'] else v['headline']['stands'], 'time to fall ')}"
        )
    r = v["result"]
    if r:
        lines.append(f"  result: train {fmt(r['train_concordance'], '.1f', '%')} "
                     f"(RMS {fmt(r['train_rms_deg'], '.2f', ' deg')}), test "
                     f"{fmt(r['test_concordance'], '.1f', '%')}, test "
                     f"{_fall(r['test_time_to_fall_s'], v['headline']['stands'], 'time to fall ')}")
    if v["error"]:
        lines.append(f"  error: {v['error']}")
    print(printable("\n".join(lines), newlines=True))
    found = matrix_json(v)
    if found:
        rich_console().print(_matrix_table(*found))
    if args.history:
        t = Table()
        for c in ("gen", "phase", "best fitness", "mean", "train conc.", "test conc.", "stability",
                  "time to fall",
                  "wall"):
            t.add_column(c, justify="left" if c == "phase" else "right")
        for h in v["history"]:
            t.add_row(str(h["generation"]), literal(h["phase"]), fmt(h["best_fitness"], ".4g"),
                      fmt(h["mean_fitness"], ".4g"),
                      fmt(h["train_concordance"], ".1f", "%"), fmt(h["test_concordance"], ".1f", "%"),
                      fmt(h["stability"], ".3f"), fmt(h["time_to_fall_s"], ".2f", " s"),
                      fmt(h["wall_s"], ".2f", " s"))
        rich_console(width=160).print(t)
    return 0


def _matrix_table(matrix: dict[str, Any], which: str) -> Table:
    """The conversion matrix: a row per student joint, a column per teacher joint (weights, dimensionless)."""
    from rich.table import Table

    t = Table(title=literal(f"conversion matrix ({which}): {matrix['student']['robot']} <- "
                            f"{matrix['teacher']['robot']}"))
    t.add_column("student \\ teacher", no_wrap=True)
    for name in matrix["teacher"]["joints"]:
        t.add_column(literal(name), justify="right", overflow="fold")
    bias = matrix.get("bias_rad")
    if bias is not None:
        t.add_column("bias (deg)", justify="right")
    for i, (name, row) in enumerate(zip(matrix["student"]["joints"], matrix["weights"], strict=True)):
        cells = [f"{w:+.2f}" for w in row] + ([f"{math.degrees(bias[i]):+.2f}"] if bias is not None else [])
        t.add_row(literal(name), *cells)
    return t


def control(args: argparse.Namespace) -> int:
    """Act on each job in turn and report each: ``{"id", "status"}`` or ``{"id", "error"}``; exit 2 if any
    job could not be acted on (the others still are)."""
    out: list[dict[str, Any]] = []
    with open_store(args) as store:
        for job in dict.fromkeys(args.jobs):
            try:
                out.append({"id": job, "status": store.request(job, args.action)})
            except StoreError as e:
                out.append({"id": job, "error": str(e)})
    if args.json:
        print_json(out)
    else:
        for o in out:
            if "error" in o:
                print(f"imitate: error: {o['error']}", file=sys.stderr)
            else:
                print(f"job {o['id']}: {o['status']}")
    return 2 if any("error" in o for o in out) else 0


def _print_events(events: list[dict[str, Any]], as_json: bool) -> None:
    for e in events:
        if as_json:
            print(json.dumps(e), flush=True)
        else:
            msg = printable(e["message"].rstrip("\n"), newlines=True).replace("\n", "\n    ")
            print(f"{_when(e['at'])} {e['level']:<7} {msg}", flush=True)


def _print_progress(store: Store, job_id: int, generations: int, shown: int) -> int:
    """A line for the newest generation committed after ``shown`` (one per poll, however many came);
    returns the generation it names (``shown`` if none)."""
    rows = store.generations(job_id, since=shown)
    if not rows:
        return shown
    r = rows[-1]
    test = "" if r["test_concordance"] is None else f", test {r['test_concordance']:.1f} %"
    sim = "" if r["stability"] is None else f", stability {r['stability']:.2f}"
    print(f"{_when(r['committed_at'])} progress generation {r['generation'] + 1}/{generations} "
          f"({printable(r['phase'])}): train {r['train_concordance']:.1f} %{test}{sim}", flush=True)
    return int(r["generation"])


def _reader_gone() -> bool:
    """Whether nobody reads our stdout any more (a closed ssh session, a pipe whose reader exited)."""
    try:
        fd = sys.stdout.fileno()
    except (OSError, ValueError):
        return False
    p = select.poll()
    p.register(fd, select.POLLERR)
    return any(ev & (select.POLLERR | select.POLLHUP) for _, ev in p.poll(0))


def logs(args: argparse.Namespace) -> int:
    with open_store(args, readonly=True) as store:
        try:
            events = views.read_events(store, args.job)
        except StoreError as e:
            raise CliError(str(e)) from None
        if not args.follow:
            if args.json:
                print_json(events)
            else:
                _print_events(events, as_json=False)
            return 0
        _print_events(events, args.json)
        last = events[-1]["id"] if events else 0
        shown = -1  # the last generation a progress line named
        while True:
            job = store.job(args.job)
            ended = job["status"] in views.ENDED
            new = views.read_events(store, args.job, after_id=last)
            if not args.json and (new or not ended):  # a job ended before the follow: nothing to follow
                shown = _print_progress(store, args.job, int(job["total_generations"]), shown)
            _print_events(new, args.json)
            if new:
                last = new[-1]["id"]
            if ended and not new:
                return 0
            if _reader_gone():
                return 0
            time.sleep(FOLLOW_POLL_S)


# ---------------------------------------------------------------------------------------------- export
def export_job(store: Store, job_id: int, motion: str, out: Path, kind: str,
               allow_inaccurate: bool = False, allow_infeasible: bool = False) -> dict[str, Any]:
    """Convert a teacher motion (library name, user motion or file) with a job's matrix and write the student
    motion as ``kind`` (rcb for a KHR-2HV student only; csv, json, npz for any).

    Returns ``{"path", "poses", "rms_deg", "duration_error", "job", "motion", "generation", ...}``: for RCB
    the written file replayed under the timing model against the converted motion, for CSV/JSON poses =
    frames.
    """
    from cli import export_cmd
    from engine.results import NoMatrixError, job_matrix

    try:
        matrix, _, _ = job_matrix(store, job_id)
    except (StoreError, NoMatrixError) as e:
        raise CliError(str(e)) from None
    export_cmd.check_format(kind, matrix.student, out)
    teacher = export_cmd.resolve_source(motion, default_robot=matrix.teacher)
    if teacher.robot != matrix.teacher:
        raise CliError(f"--motion {motion}: job {job_id} converts {matrix.teacher} motions, this is a "
                       f"{teacher.robot} motion")
    student = matrix.apply(teacher).with_(name=f"{teacher.name or Path(motion).stem} job {job_id}")
    out.parent.mkdir(parents=True, exist_ok=True)
    info = export_cmd.write(student, out, kind, allow_inaccurate, allow_infeasible)
    return {**info, "job": job_id, "motion": motion, "generation": matrix.meta.get("generation")}


def export_job_cmd(args: argparse.Namespace) -> int:
    """``imitate export JOB --motion NAME -o OUT``: the job side of the export command."""
    from cli import export_cmd

    job_id = int(args.source)
    with open_store(args, readonly=True) as store:
        spec = _read_job(store, job_id)["spec"]
        kind = export_cmd.output_format(args.output, args.format, spec.get("student", export_cmd.RCB_ROBOT))
        if not args.motion:
            names = list(dict.fromkeys([*spec["test"], *spec["train"]]))
            raise CliError(f"exporting job {job_id} needs --motion NAME, the teacher motion to convert "
                           f"(library name or file; the job's motions: {', '.join(names)})")
        info = export_job(store, job_id, args.motion, args.output, kind, args.allow_inaccurate,
                          args.allow_infeasible)
    if args.json:
        print_json({k: info[k] for k in (*export_cmd.JSON_KEYS, "job", "motion", "generation")})
    else:
        print(printable(f"job {job_id} (generation {info['generation']}): {args.motion} -> {info['path']}: "
                        f"{info['poses']} "
              f"{'poses' if kind == 'rcb' else 'frames'}"
              + (f", replay RMS {info['rms_deg']:.2f} deg, duration {100 * info['duration_error']:+.1f}%"
                 if kind == "rcb" else "")))
        for w in info.get("warnings", []):
            print(printable(f"warning: {w}"))
    return 0
