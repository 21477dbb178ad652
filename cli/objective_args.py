"""The stability-score options ``run``, ``cv`` and ``submit`` share: they change a job's ``[objective]``
table (engine.jobspec.ObjectiveSettings; the score is engine.balance_fitness's)."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from engine.contract import BALANCES

OPTIONS: tuple[tuple[str, str], ...] = (
    ("balance", "balance"), ("robustness", "robustness"), ("balance_weight", "balance_weight"),
    ("speed_penalty", "speed_penalty"), ("robust_quantile", "robust_quantile"),
    ("margin_scale", "margin_scale_m"), ("collision_penalty", "collision_penalty"))
"""``(argparse destination, ObjectiveSettings field)`` of each option."""


def add_objective_args(p: argparse.ArgumentParser) -> None:
    """``--balance``, ``--robustness``, ``--balance-weight``, ``--speed-penalty``, ``--collision-penalty``,
    ``--robust-quantile``, ``--margin-scale``."""
    g = p.add_argument_group("stability score (docs/stability.md)")
    g.add_argument("--balance", choices=BALANCES,
                   help="time: the paper's time to fall; margin: time to fall for falls, the minimum "
                        "support margin for stands (default: the job's, time)")
    g.add_argument("--robustness", type=int, metavar="K",
                   help="also play each individual on K seeded perturbed robots and score the worst")
    g.add_argument("--balance-weight", type=float, metavar="W",
                   help="mixed method: similarity x (balance/top)^W (default 1, the paper's product)")
    g.add_argument("--speed-penalty", type=float, metavar="W",
                   help="subtract W x the fraction of frame intervals over servo speed (default 0)")
    g.add_argument("--collision-penalty", type=float, metavar="W",
                   help="subtract W x the fraction of frames with a non-artefact self-collision (default 0)")
    g.add_argument("--robust-quantile", type=float, metavar="Q",
                   help="with --robustness: the lower Q-quantile over the robots instead of the worst")
    g.add_argument("--margin-scale", type=float, metavar="M",
                   help="margin (m) at which a stand scores 1 + (1 + tanh 1)/2 (default 0.01)")


def objective_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The ObjectiveSettings fields the command line sets (empty when none)."""
    return {field: getattr(args, dest) for dest, field in OPTIONS if getattr(args, dest, None) is not None}


def apply_objective(spec: Any, args: argparse.Namespace) -> Any:
    """``spec`` (a JobSpec, or an engine.cv.CvSpec whose template job changes) with the options applied."""
    changes = objective_overrides(args)
    if not changes:
        return spec
    job = getattr(spec, "job", None)
    if job is not None:
        return dataclasses.replace(spec, job=apply_objective(job, args))
    return spec.with_(objective=dataclasses.replace(spec.objective, **changes))
