"""``imitate cv``: cross-validate a conversion method over a motion corpus; ``imitate run corpus`` uses it
too.

The engine (engine.cv, engine.evolution, MuJoCo) is imported inside the functions that run a command, so
``imitate --help`` and the light commands stay fast.
"""

from __future__ import annotations

import argparse
import signal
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
from cli.remote import STDIN, ships
from db.text import literal, printable

if TYPE_CHECKING:
    from rich.table import Table

METHOD_CHOICES: tuple[str, ...] = ("similarity", "mixed", "separated", "pareto")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "cv", help="cross-validate a method over the motion corpus (k-fold or leave one motion out)",
        description="Cross-validate a conversion over a motion corpus: per fold a GA run learns the matrix "
                    "on the training motions only, and the held-out motions are scored (concordance, RMS "
                    "error, the converted motion simulated) beside the naive copy, least squares and ridge "
                    "least squares of the same fold. Default: the built-in corpus, whole body, 5 folds.")
    ships(p.add_argument("job", nargs="?", metavar="JOB.toml",
                         help="a job file as the template (its train: the motions to cross-validate; any "
                              "method and options; - reads stdin); default: the corpus preset"),
          STDIN, suffixes=(".toml",))
    add_cv_args(p)
    p.add_argument("--motions", nargs="+", metavar="NAME", help="cross-validate these library motions only")
    p.add_argument("--final", action="store_true",
                   help="also train once on every motion and write that matrix")
    p.add_argument("--out", type=Path, default=Path("imitate-results"),
                   help="folder for the final matrix (default ./imitate-results)")
    p.add_argument("--json", action="store_true", help="the whole report as JSON")
    add_db_arg(p)
    p.set_defaults(func=run_cv)


def add_cv_args(p: argparse.ArgumentParser, with_common: bool = True) -> None:
    """The options ``imitate cv`` shares with ``imitate run corpus`` (``with_common``: also the ones
    ``imitate run`` already has)."""
    if with_common:
        p.add_argument("--method", choices=METHOD_CHOICES,
                       help="the GA method (default: separated, or the job's)")
        p.add_argument("--generations", type=int,
                       help="generations of the similarity/mixed phase (default 500)")
        p.add_argument("--stability-generations", type=int,
                       help="the separated method's stability phase (default 50)")
        p.add_argument("--population", type=int, help="population size (default 100)")
        p.add_argument("--seed", type=int, help="random seed of the folds and the GA (default 0)")
        p.add_argument("--timestep", type=float, help="physics timestep of the stability checks (s)")
        add_pair_args(p, job_file=True)
        add_objective_args(p)
    p.add_argument("--folds", type=int, help="number of folds (default 5); 0: leave one motion out")
    p.add_argument("--loo", action="store_true", help="leave one motion out (the same as --folds 0)")


def cv_spec(args: argparse.Namespace, final: bool) -> Any:
    """The :class:`engine.cv.CvSpec` the arguments describe (validated)."""
    import dataclasses

    from engine import experiments, jobtoml
    from engine.cv import CvSpec
    from engine.jobspec import JobSpecError, SimSettings

    folds = 0 if getattr(args, "loo", False) else args.folds
    job = getattr(args, "job", None)
    jf = None
    if job:
        jf = jobtoml.load(job)
        base = jf.cv.job if jf.cv is not None else jf.spec
        changes: dict[str, Any] = {}
        for key in ("method", "seed", "generations", "stability_generations"):
            if getattr(args, key, None) is not None:
                changes[key] = getattr(args, key)
        if args.population is not None:
            changes["ga"] = dataclasses.replace(base.ga, population=args.population)
        if args.timestep is not None:
            changes["sim"] = dataclasses.replace(base.sim, timestep_s=args.timestep)
        if getattr(args, "motions", None):
            changes["train"] = tuple(args.motions)
        changes.update(pair_kwargs(args))
        spec = CvSpec(
            job=base.with_(**changes),
            folds=folds if folds is not None else (jf.cv.folds if jf.cv else experiments.CORPUS_FOLDS),
            final=final,
            **({"ridge_lambda": jf.cv.ridge_lambda} if jf.cv else {}),
        )
    else:
        sim = SimSettings(timestep_s=args.timestep) if args.timestep else None
        spec = experiments.corpus_cv(
            method=args.method or "separated", generations=args.generations,
            stability_generations=args.stability_generations, population=args.population, seed=args.seed or 0,
            folds=experiments.CORPUS_FOLDS if folds is None else folds, final=final,
            motions=tuple(args.motions) if getattr(args, "motions", None) else None, sim=sim,
            **pair_kwargs(args))
    if not isinstance(spec, CvSpec):
        raise JobSpecError("not a cross-validation")
    spec = apply_objective(spec, args)
    jobtoml.check_motions(spec.job, jf)  # from a job file: the error names its file and line, as submit's
    return spec


def check_out_folder(out: Path) -> None:
    """Before a run with ``--final``: the folder for the final matrix exists (it is made) and takes a file,
    else :class:`cli.CliError`, so that a bad ``--out`` fails before the cross-validation, not after it."""
    import tempfile

    from cli import CliError

    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix=".imitate-probe-"):
            pass
    except OSError as e:
        raise CliError(f"--out {out}: cannot write the final matrix there ({e.strerror or e}); nothing was "
                       f"run") from None


def run_cv(args: argparse.Namespace) -> int:
    spec = cv_spec(args, final=args.final)
    if args.final:
        check_out_folder(args.out)
    report = run_foreground(spec, args)
    return _print(report, args)


def run_corpus(args: argparse.Namespace) -> int:
    """``imitate run corpus``: the corpus preset cross-validated, then trained once on the whole corpus."""
    spec = cv_spec(args, final=True)
    check_out_folder(args.out)
    report = run_foreground(spec, args)
    return _print(report, args)


def _print(report: dict[str, Any], args: argparse.Namespace) -> int:
    if args.json:
        print_json(report)
    else:

        out = stdout_console()
        if report.get("result"):
            out.print(table(report))
            for line in summary_lines(report):
                out.print(literal(line), highlight=False)
        else:
            out.print(literal(f"job {report['job_id']}: {report['status']}"
                              + (f" ({report['error']})" if report.get("error") else "")), highlight=False)
    return {"done": 0, "interrupted": 130}.get(report["status"], 1)


def run_foreground(spec: Any, args: argparse.Namespace) -> dict[str, Any]:
    """Store the cross-validation as a running job and run it here with a progress bar (Ctrl-C: stop after the
    current generation, the job left ``interrupted`` for a daemon to resume). Returns ``{"job_id", "status",
    "wall_s", "matrix_path", "result"}``."""
    from db.versions import versions
    from engine.cv import run_cv_job
    from engine.daemon_worker import Heartbeat

    console = rich_console(stderr=True)
    worker = foreground_worker()
    stop, old = stop_on_sigint(console)
    t0 = time.perf_counter()
    try:
        with open_store(args) as store:
            job_id = store.create_job(spec.to_json(), status="running", worker=worker, versions=versions())
            beat = Heartbeat(store.path, worker, parent=None)
            beat.job = job_id
            beat.start()
            with progress_bar(console, disable=args.json and not console.is_terminal) as progress:
                task = progress.add_task("cv", total=spec.total_generations, status="",
                                         title=printable(f"{spec.experiment}/{spec.label} #{job_id}"))

                def on_gen(rec: Any, _evo: Any) -> None:
                    status = f"{rec.training}: train {rec.train_concordance:4.1f}"
                    if rec.test_concordance is not None:
                        status += f" held-out {rec.test_concordance:4.1f}"
                    if rec.stability is not None:
                        status += f" stab {rec.stability:.2f}"
                    progress.update(task, completed=rec.generation + 1, status=status)

                try:
                    outcome = run_cv_job(store, job_id, worker, should_stop=stop,
                                         on_generation=on_gen)
                finally:
                    beat.job = None
    finally:
        signal.signal(signal.SIGINT, old)
    report: dict[str, Any] = {"job_id": job_id, "status": outcome.status, "error": outcome.error,
                              "wall_s": time.perf_counter() - t0, "matrix_path": None,
                              "result": outcome.result}
    res = outcome.result
    if res is not None and res.get("matrix") is not None:
        from motions.matrix import ConversionMatrix

        args.out.mkdir(parents=True, exist_ok=True)
        path = args.out / f"{spec.experiment}-{spec.method}-seed{spec.seed}-job{job_id}.json"
        ConversionMatrix.from_json(res["matrix"], where=f"job {job_id}").save(path)
        report["matrix_path"] = str(path)
    return report


def _cell(m: dict[str, Any]) -> str:
    return (f"{m['concordance']:.1f}" + ("" if m["stands"] else f" ↓{m['time_to_fall_s']:.1f}s")
            + (f" c{m['collision_frames']}" if m.get("collision_frames") else "")
            + (f" v{m['speed_steps_over']}" if m.get("speed_steps_over") else ""))


CONV_LABELS: dict[str, str] = {"method": "learned", "naive_copy": "naive copy",
                               "least_squares": "least squares",
                               "ridge": "ridge"}


def table(report: dict[str, Any]) -> Table:
    """Per held-out motion: the concordance (%) and simulated outcome of each conversion, then mean /
    worst."""
    from rich.table import Table

    res = report["result"]
    pair = f"{res.get('teacher', 'hoap2')} -> {res.get('student', 'khr2hv')}"
    t = Table(title=literal(f"cross-validation {pair}, job {report['job_id']}: {res['folds']} folds, "
                            f"held-out motions"),
              caption="concordance % of the converted held-out motion; ↓t: it falls at t s in simulation "
                      "(else it stands); cN: self-collision in N frames, vN: N frame steps over the servo "
                      "speed (imitate check); ridge = least squares pulled toward the naive copy; original = "
                      f"the ideal itself ({ideal_source(res)})")
    t.add_column("held out")
    t.add_column("fold", justify="right")
    for c in CONV_LABELS.values():
        t.add_column(c, justify="right")
    t.add_column("original", justify="right")
    for f in res["fold_reports"]:
        for m in f["motions"]:
            t.add_row(literal(m["motion"]), str(f["fold"]), *(_cell(m[c]) for c in CONV_LABELS),
                      "stands" if m["original"]["stands"] else f"↓{m['original']['time_to_fall_s']:.1f}s")
    s = res["summary"]
    t.add_section()
    t.add_row("mean", "", *(fmt(s[c]["mean_concordance"], ".1f") for c in CONV_LABELS), "")
    t.add_row("worst", "", *(fmt(s[c]["worst_concordance"], ".1f") for c in CONV_LABELS), "")
    t.add_row("stand", "", *(f"{s[c]['stands']} of {s[c]['of']}" for c in CONV_LABELS),
              f"{s['original']['stands']} of {s['original']['of']}")
    if s["original"].get("stands_perturbed") is not None:
        t.add_row("stand perturbed", "",
                  *(f"{s[c]['stands_perturbed']} of {s[c]['of']}" for c in CONV_LABELS),
                  f"{s['original']['stands_perturbed']} of {s['original']['of']}")
    if all("collide" in s[c] for c in CONV_LABELS):
        t.add_row("collide", "", *(f"{s[c]['collide']} of {s[c]['of']}" for c in CONV_LABELS), "")
        t.add_row("too fast", "", *(f"{s[c]['too_fast']} of {s[c]['of']}" for c in CONV_LABELS), "")
    return t


def ideal_source(res: dict[str, Any]) -> str:
    """Where the held-out motions' ideals come from, for the table's caption: ``Kondo's own motions on the
    khr2hv`` or ``retargeted onto op3`` (``motions.library.source_kind`` of each, on the student)."""
    from motions import library

    student = str(res.get("student") or "khr2hv")
    names = [m["motion"] for f in res.get("fold_reports") or () for m in f["motions"]]
    kinds = []
    for name in names:
        try:
            kinds.append(library.source_kind(name, student))
        except KeyError:  # a motion the library does not have (a user's corpus file)
            kinds.append("from its file")
    kind = kinds[0] if kinds and len(set(kinds)) == 1 else "of each motion's own source"
    if kind == "Kondo's original":
        return f"Kondo's own motions on the {student}"
    if kind == "retargeted":
        return f"Kondo's KHR-2HV motions retargeted onto the {student}"
    return f"{kind} on the {student}"


def summary_lines(report: dict[str, Any]) -> list[str]:
    from db.views import originals_warning

    res = report["result"]
    s = res["summary"]
    warning = originals_warning(res)
    lines = [*([warning] if warning else []), "worst held-out motion: " + ", ".join(f"{CONV_LABELS[c]} "
                                                   f"{s[c]['worst_motion']}" for c in CONV_LABELS),
             "mean RMS error (deg): " + ", ".join(f"{CONV_LABELS[c]} {res['summary'][c]['mean_rms_deg']:.2f}"
                                                  for c in CONV_LABELS),
             f"training concordance (mean over folds): {res['train_concordance']:.1f}%"]
    if res.get("final"):
        fin = res["final"]
        lines.append(f"trained on every motion: concordance {fin['train_concordance']:.1f}% (least squares "
                     f"{fin['lsq_train_concordance']:.1f}%); matrix {report['matrix_path']}")
    lines.append(f"wall {report['wall_s']:.0f} s")
    return lines
