"""Cross-validation over a motion corpus: does a conversion work on motions it was not trained on?

A :class:`CvSpec` is a template :class:`~engine.jobspec.JobSpec` (method, GA and simulation options, joints;
its ``train`` is the whole corpus) plus how to split it: ``folds = k`` splits the motions into ``k`` folds
after a shuffle seeded by the job's seed (``folds = 0``: leave one motion out). Fold ``i`` is one GA run
trained on every motion **not** in fold ``i`` and scored on the motions of fold ``i`` (held out). With
``final`` set, one more run trains on the whole corpus: the matrix a user takes away.

Beside every fold's GA result the same held-out motions are scored for three closed-form conversions of
the same fold (no optimizer, no seed):

- ``naive_copy``: the joint-for-joint copy (:func:`robots.roles.naive_map`: joints of the same derived role);
- ``least_squares``: the least-squares optimum on the fold's training motions;
- ``ridge``: least squares pulled toward the naive copy, ``W = argmin E + λ F ‖W − W_naive‖²_F``
  (:meth:`engine.objectives.Problem.ridge`: ``E`` the squared error over the ``F`` training frames, λ per
  frame, :data:`RIDGE_LAMBDA` by default).

Per held-out motion: concordance (%), RMS joint error (deg), and the converted motion's simulated time to
fall (s; ``stands`` when it never falls in the episode); then per conversion the mean and worst concordance
and how many stand, next to how many of the corpus ideals (Kondo's originals) stand.

**Stored as one job** (``kind = "cv"``): its runs (the folds, then the final fit) are committed generation by
generation in one sequence, run ``r``'s local generation ``g`` as the job's generation ``r · T + g`` (``T``
generations per run), so ``imitate jobs`` shows the progress, a daemon runs it, and a resume continues
inside the fold it stopped in, bit for bit. A finished run's matrix is its last generation's best genome
(the ``best`` table), from which its held-out scores are recomputed on resume. It runs through the one job
loop (:mod:`engine.runner`, kind :class:`CvJob`): pause, cancel, a stop, a lost cluster and a storage error
end it as they end every job.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from engine.jobspec import JobSpec, JobSpecError
from engine.runner import REQUEST_POLL_S, JobOutcome, OnGeneration, StopFlag, run

KIND = "cv"
RIDGE_LAMBDA = 0.001
"""Default pull of the ridge baseline toward the naive copy, per training frame (the issue's probe's λ = 1
over its ~1000 training frames)."""

CV_KEYS: tuple[str, ...] = ("kind", "folds", "final", "ridge_lambda", "total_generations")
"""Keys a cv job's JSON adds to its template job's."""

CONVERSIONS: tuple[str, ...] = ("method", "naive_copy", "least_squares", "ridge")
"""The conversions scored on every held-out motion ("method": the GA's result)."""


def fold_split(motions: Sequence[str], folds: int, seed: int) -> list[tuple[str, ...]]:
    """The held-out motions of each fold: ``folds`` groups after a shuffle seeded by ``seed`` (round robin
    over the shuffled order, so fold sizes differ by at most one); ``folds = 0`` or ``len(motions)``: leave
    one motion out, in corpus order. Every motion is held out exactly once."""
    names = list(dict.fromkeys(motions))
    if len(names) != len(motions):
        raise JobSpecError("cross-validation motions must be distinct")
    if folds == 0 or folds == len(names):
        return [(n,) for n in names]
    if not 2 <= folds <= len(names):
        raise JobSpecError(f"folds must be 0 (leave one motion out) or in [2, {len(names)}] for {len(names)} "
                           f"motions, got {folds}")
    order = np.random.default_rng(seed).permutation(len(names))
    groups: list[list[str]] = [[] for _ in range(folds)]
    for i, k in enumerate(order):
        groups[i % folds].append(names[int(k)])
    return [tuple(g) for g in groups]


@dataclass(frozen=True)
class CvSpec:
    """A cross-validation job: the template ``job`` (its ``train``: every corpus motion; its ``test``:
    ignored), the fold count (0: leave one out), whether to fit once more on everything, the ridge λ."""

    job: JobSpec
    folds: int = 5
    final: bool = True
    ridge_lambda: float = RIDGE_LAMBDA

    def __post_init__(self) -> None:
        if len(self.job.train) < 2:
            raise JobSpecError("cross-validation needs at least 2 motions")
        if self.job.multi != "joint":
            raise JobSpecError("cross-validation trains on its folds jointly (multi = \"joint\")")
        if not 0.0 <= self.ridge_lambda <= 1e6:
            raise JobSpecError(f"ridge_lambda must be in [0, 1e6], got {self.ridge_lambda}")
        fold_split(self.job.train, self.folds, self.job.seed)  # raises on a bad fold count

    @property
    def motions(self) -> tuple[str, ...]:
        return self.job.train

    @property
    def experiment(self) -> str:
        return self.job.experiment

    @property
    def method(self) -> str:
        return self.job.method

    @property
    def label(self) -> str:
        return self.job.label

    @property
    def seed(self) -> int:
        return self.job.seed

    def held_out(self) -> list[tuple[str, ...]]:
        """The held-out motions of each fold."""
        return fold_split(self.job.train, self.folds, self.job.seed)

    def runs(self) -> list[JobSpec]:
        """The GA runs in order: one per fold (trained on the others), then the final fit on everything."""
        out = []
        held = self.held_out()
        for i, h in enumerate(held):
            train = tuple(m for m in self.job.train if m not in h)
            out.append(self.job.with_(train=train, test=h, stability=(), label=f"fold {i + 1}/{len(held)}"))
        if self.final:
            out.append(self.job.with_(test=(), stability=(), label="all motions"))
        return out

    @property
    def run_generations(self) -> int:
        """Generations of each run (T)."""
        return self.job.total_generations

    @property
    def total_generations(self) -> int:
        return self.run_generations * len(self.runs())

    def to_json(self) -> dict[str, Any]:
        return {**self.job.to_json(), "kind": KIND, "folds": self.folds, "final": self.final,
                "ridge_lambda": self.ridge_lambda, "total_generations": self.total_generations}

    def dumps(self) -> str:
        return json.dumps(self.to_json(), sort_keys=True)

    @classmethod
    def from_json(cls, d: dict[str, Any], where: str = "job") -> CvSpec:
        d = dict(d)
        if d.pop("kind", KIND) != KIND:
            raise JobSpecError(f"{where}: not a cross-validation job (kind must be \"{KIND}\")")
        kw: dict[str, Any] = {}
        for k in ("folds", "final", "ridge_lambda"):
            if k in d:
                kw[k] = d.pop(k)
        d.pop("total_generations", None)
        if "folds" in kw and (isinstance(kw["folds"], bool) or not isinstance(kw["folds"], int)):
            raise JobSpecError(f"{where}: folds must be an integer, got {kw['folds']!r}")
        if "final" in kw and not isinstance(kw["final"], bool):
            raise JobSpecError(f"{where}: final must be true or false, got {kw['final']!r}")
        job = JobSpec.from_json(d, where=where)
        try:
            return cls(job=job, **kw)
        except JobSpecError as e:
            raise JobSpecError(f"{where}: {e}") from None

    @classmethod
    def loads(cls, s: str) -> CvSpec:
        return cls.from_json(json.loads(s))


def is_cv(spec_json: str | dict[str, Any]) -> bool:
    """Whether a stored job spec is a cross-validation job."""
    d = json.loads(spec_json) if isinstance(spec_json, str) else spec_json
    return isinstance(d, dict) and d.get("kind") == KIND


# ---------------------------------------------------------------------------------------------- scoring
def ridge(problem: Any, examples: Sequence[Any], prior: np.ndarray, lam: float) -> np.ndarray:
    """The ridge baseline: :meth:`engine.objectives.Problem.ridge` pulled toward ``prior`` (a genome) with
    weight ``lam`` per training frame, no stationary penalty."""
    from engine.objectives import Penalties

    return np.asarray(problem.ridge(examples,
                                    Penalties(prior=prior[: problem.ns * problem.nt], prior_weight=lam)))


def feasibility(evo: Any, genomes: np.ndarray, example: Any, collision: Any) -> list[dict[str, int]]:
    """Per genome of ``genomes (G, genes)``: the kinematic verdicts of ``imitate check`` on ``example``
    converted by it (:mod:`engine.feasibility`): frames with a self-collision of a non-artefact pair and
    frame steps over the servo speed."""
    from engine import feasibility as kin

    student = evo.problem.student
    conv = np.asarray(evo.problem.convert(genomes, example))
    full = np.broadcast_to(student.home_rad, (len(conv), example.frames, student.dof)).copy()
    full[:, :, evo.problem.s_idx] = conv
    out = []
    for q in full:
        q = np.clip(q, student.lower_rad, student.upper_rad)
        out.append({"collision_frames": kin.self_collision(student, q, collision).frames,
                    "speed_steps_over": kin.servo_speed(student, q, example.rate_hz).steps_over})
    return out


def score_held_out(evo: Any, genomes: dict[str, np.ndarray]) -> list[dict[str, Any]]:
    """Every held-out motion of ``evo`` (its test motions) converted by each genome: concordance (%), RMS
    error (deg), time to fall (s), whether it stands (never falls in its episode), its self-collision
    frames and frame steps over the servo speed (:func:`feasibility`), and with the job's robustness option
    whether it also stands on every perturbed robot (``stands_perturbed``; None without the option)."""
    from engine.feasibility import CollisionModel

    names = list(genomes)
    pop = np.stack([genomes[n] for n in names])
    examples = evo.test
    # (conversions, motions), nominal robot, memoised per genome and motion
    ttf = evo.time_to_fall(pop, examples)
    robust = evo.time_to_fall(pop, examples, robust=True) if evo.spec.objective.robustness > 0 else None
    collision = CollisionModel(evo.problem.student)
    out = []
    for j, p in enumerate(examples):
        ep = evo.episode_s(p)
        row: dict[str, Any] = {"motion": p.name, "episode_s": ep}
        feas = feasibility(evo, pop, p, collision)
        for i, n in enumerate(names):
            t = float(ttf[i, j])
            row[n] = {"concordance": evo.problem.concordance(genomes[n], [p]),
                      "rms_deg": evo.problem.rms_deg(genomes[n], [p]),
                      "time_to_fall_s": t, "stands": t >= ep - 1e-9, **feas[i],
                      "stands_perturbed": None if robust is None else bool(robust[i, j] >= ep - 1e-9)}
        out.append(row)
    return out


def originals_stand(evo: Any) -> list[dict[str, Any]]:
    """The held-out motions' ideals played on the student (the corpus on KHR-2HV: Kondo's originals; on
    another robot: their retargeted versions); with the job's robustness option also on every perturbed
    robot."""
    out = []
    for p in evo.test:
        full = np.broadcast_to(evo.problem.student.home_rad, (1, p.frames, evo.problem.student.dof)).copy()
        full[0][:, evo.problem.s_idx] = p.ideal
        t = float(evo.simulator.time_to_fall_batch(full, p.rate_hz)[0])
        ep = evo.episode_s(p)
        robust = None
        if evo.spec.objective.robustness > 0:
            worst = min([t] + [float(s.time_to_fall_batch(full, p.rate_hz)[0])
                               for s in evo.perturbed_simulators])
            robust = worst >= ep - 1e-9
        out.append({"motion": p.name, "time_to_fall_s": t, "stands": t >= ep - 1e-9,
                    "stands_perturbed": robust})
    return out


def fold_report(evo: Any, genome: np.ndarray, ridge_lambda: float) -> dict[str, Any]:
    """One fold: its training concordance and every held-out motion under the GA's genome and the
    baselines."""
    pr = evo.problem
    naive = pr.naive_copy()
    genomes = {"method": genome, "naive_copy": naive, "least_squares": pr.least_squares(evo.train),
               "ridge": ridge(pr, evo.train, naive, ridge_lambda)}
    held = score_held_out(evo, genomes)
    orig = {o["motion"]: o for o in originals_stand(evo)}
    for row in held:
        row["original"] = {k: orig[row["motion"]][k]
                           for k in ("time_to_fall_s", "stands", "stands_perturbed")}
    return {"train": [p.name for p in evo.train], "held_out": [p.name for p in evo.test],
            "train_concordance": pr.concordance(genome, evo.train),
            "train_rms_deg": pr.rms_deg(genome, evo.train),
            "lsq_train_concordance": pr.concordance(genomes["least_squares"], evo.train),
            "prior_weight": float(evo.penalties.prior_weight),
            "stationary_weight": float(evo.penalties.stationary_weight),
            "motions": held}


def summarize(folds: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean and worst held-out concordance, mean RMS and the number that stand, per conversion; and how many
    of the originals stand."""
    rows = [m for f in folds for m in f["motions"]]
    out: dict[str, Any] = {}
    for c in CONVERSIONS:
        conc = [r[c]["concordance"] for r in rows]
        worst = int(np.argmin(conc))
        out[c] = {"mean_concordance": float(np.mean(conc)), "worst_concordance": float(conc[worst]),
                  "worst_motion": rows[worst]["motion"],
                  "mean_rms_deg": float(np.mean([r[c]["rms_deg"] for r in rows])),
                  "stands": sum(bool(r[c]["stands"]) for r in rows), "of": len(rows),
                  "stands_perturbed": _count_perturbed([r[c] for r in rows]),
                  "collide": sum(r[c].get("collision_frames", 0) > 0 for r in rows),
                  "too_fast": sum(r[c].get("speed_steps_over", 0) > 0 for r in rows)}
    out["original"] = {"stands": sum(bool(r["original"]["stands"]) for r in rows), "of": len(rows),
                       "stands_perturbed": _count_perturbed([r["original"] for r in rows])}
    return out


def _count_perturbed(cells: Sequence[dict[str, Any]]) -> int | None:
    """How many of the cells stand on every perturbed robot too (None when they were not played on any)."""
    flags = [c.get("stands_perturbed") for c in cells]
    return None if any(f is None for f in flags) else sum(bool(f) for f in flags)


# ---------------------------------------------------------------------------------------------- running
CvOutcome = JobOutcome
"""How :func:`run_cv_job` ended (the one loop's :class:`engine.runner.JobOutcome`; ``result``: the report)."""


def _result(spec: CvSpec, fold_reports: list[dict[str, Any]], final: dict[str, Any] | None, wall_s: float,
            versions: dict[str, str]) -> dict[str, Any]:
    summ = summarize(fold_reports)
    rows = [m for f in fold_reports for m in f["motions"]]
    ttf = [r["method"]["time_to_fall_s"] for r in rows]
    return {
        "kind": KIND,
        "teacher": spec.job.teacher,
        "student": spec.job.student,
        "folds": len(fold_reports),
        "fold_reports": fold_reports,
        "summary": summ,
        # the headline keys every job result has (db.views.headline): the held-out numbers of the method
        "train_concordance": float(np.mean([f["train_concordance"] for f in fold_reports])),
        "train_rms_deg": float(np.mean([f["train_rms_deg"] for f in fold_reports])),
        "test_concordance": summ["method"]["mean_concordance"],
        "test_rms_deg": summ["method"]["mean_rms_deg"],
        "test_time_to_fall_s": float(np.mean(ttf)),
        "test_duration_s": float(np.mean([r["episode_s"] for r in rows])),
        "ridge_lambda": spec.ridge_lambda,
        "final": final,
        "matrix": None if final is None else final["matrix"],
        "wall_s": wall_s,
        "versions": versions,
        "baselines": [],
    }


class CvJob:
    """The cross-validation job kind (:mod:`engine.runner`): one run per fold, then the final fit; a fold's
    end scores its held-out motions, the final fit's end builds the matrix a user takes away.

    ``simulator``: the stability simulator of every run (e.g. an ``engine.cluster`` one); None: the first
    run that simulates builds a local one, which every later run shares (one lead-in)."""

    def __init__(self, spec: CvSpec, job_id: int, source: Any = None, simulator: Any = None,
                 sim_threads: int | None = None, log: Callable[[str], None] = lambda _msg: None) -> None:
        """``log``: where a fold's held-out summary goes (the job's log when run by :func:`run_cv_job`)."""
        self.spec, self.job_id, self.log = spec, job_id, log
        self.source, self.sim, self.sim_threads = source, simulator, sim_threads
        self._runs = spec.runs()
        self.n_folds = len(spec.held_out())
        self.reports: list[dict[str, Any]] = []
        self.final: dict[str, Any] | None = None
        self.t0 = time.perf_counter()

    @property
    def runs(self) -> int:
        return len(self._runs)

    @property
    def run_generations(self) -> int:
        return self.spec.run_generations

    def stepper(self, run: int) -> Any:
        from engine.evolution import Evolution

        return Evolution(self._runs[run], source=self.source, simulator=self.sim,
                         sim_threads=self.sim_threads)

    def run_label(self, run: int) -> str:
        return self._runs[run].label

    def end_run(self, run: int, evo: Any, genome: np.ndarray, state: Any | None) -> None:
        """A fold: its report (held-out motions simulated); the final fit: its matrix and scores."""
        from db.versions import versions

        spec = self._runs[run]
        if spec.simulates or run < self.n_folds:
            self.sim = evo.simulator  # one simulator (and its lead-in) for every run
        if run < self.n_folds:
            report = {"fold": run + 1, **fold_report(evo, genome, self.spec.ridge_lambda)}
            self.reports[run:] = [report]  # a stopped and retried end replaces its report
            held = ", ".join(f"{m['motion']} {m['method']['concordance']:.1f}%" for m in report["motions"])
            self.log(f"{spec.label}: held-out concordance {held}")
            return
        pr = evo.problem
        matrix = pr.matrix(genome, experiment=spec.experiment, method=spec.method, seed=spec.seed,
                           generation=self.run_generations - 1, train=list(spec.train), test=[],
                           versions=versions(), cross_validation={"folds": self.n_folds, "job": self.job_id})
        self.final = {"train_concordance": pr.concordance(genome, evo.train),
                      "train_rms_deg": pr.rms_deg(genome, evo.train),
                      "lsq_train_concordance": pr.concordance(pr.least_squares(evo.train), evo.train),
                      "matrix": matrix.to_json()}

    def result(self) -> tuple[dict[str, Any], dict[str, Any]]:
        from db.versions import versions

        res = _result(self.spec, self.reports, self.final, time.perf_counter() - self.t0, versions())
        return res, res


def run_cv_job(store: Any, job_id: int, worker: str, should_stop: StopFlag = lambda: False,
               on_generation: OnGeneration | None = None, source: Any = None, simulator: Any = None,
               sim_threads: int | None = None, request_poll_s: float = REQUEST_POLL_S) -> JobOutcome:
    """Run (or resume) a claimed cross-validation job to its end through the one job loop
    (:func:`engine.runner.run`: pause, cancel, stop, a lost cluster and storage errors as for every job),
    committing every generation of every run; ``result``: the report (the job's stored result)."""

    def make(spec_json: str) -> CvJob:
        return CvJob(CvSpec.loads(spec_json), job_id, source=source, simulator=simulator,
                     sim_threads=sim_threads, log=lambda msg: store.log(job_id, msg))

    return run(store, job_id, worker, make, should_stop=should_stop, on_generation=on_generation,
               request_poll_s=request_poll_s)
