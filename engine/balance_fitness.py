"""The balance score: a stability fitness that keeps discriminating when every individual stands.

The paper's stability fitness is the time the robot keeps standing (``objective.balance = "time"``): each
stability motion's time to fall as a fraction of its episode, in [0, 1]. Once a population stands on every
training motion it is 1 for everyone and selects nothing. ``objective.balance = "margin"`` adds how well an
individual stands, from the same rollouts:

- a motion the robot **falls** on scores ``t_fall / T`` in [0, 1) (``T``: the episode length, s);
- a motion it **stands** on scores ``1 + (1 + tanh(m / s)) / 2`` in (1, 2), where ``m`` is the minimum over
  the episode of the support margin (m; the distance of the ZMP/CoM projection to the edge of the support
  polygon, negative outside; engine.sim's ``margins=True``) and ``s`` is ``objective.margin_scale_m``.

So a fall ranks below any stand, and two standing individuals are ordered by their margin. Under the
robustness option each motion's score is the worst (or the ``objective.robust_quantile``) over the nominal
robot and its K perturbed copies. Frames over servo speed and self-collision frames lower the score:
``score - speed_penalty * (fraction of frame intervals over the servo speed) - collision_penalty *
(fraction of frames with a non-artefact self-collision)``. The motions' scores are then combined by their
mean or their worst (``objective.stability``).

All functions here are pure numpy on arrays; engine.evolution feeds them the rollouts.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from engine.contract import BALANCES

STAND_EPS_S = 1e-9
"""A motion stands when its time to fall is within this of its episode length (s): the sample times are
rounded to 1 ns (engine.contract.sample_time_s)."""



def top_score(balance: str) -> float:
    """The supremum of a motion's score under ``balance`` (1 for ``time``, 2 for ``margin``)."""
    return 2.0 if balance == "margin" else 1.0


def stands(ttf_s: np.ndarray, duration_s: np.ndarray) -> np.ndarray:
    """Boolean array like ``ttf_s``: whether each episode never fell (``duration_s`` broadcasts over the
    last axis: one length per motion, s)."""
    return np.asarray(ttf_s) >= np.asarray(duration_s) - STAND_EPS_S


def motion_scores(ttf_s: np.ndarray, duration_s: np.ndarray, min_margin_m: np.ndarray | None,
                  balance: str, margin_scale_m: float) -> np.ndarray:
    """Each episode's score, shaped like ``ttf_s`` (any shape whose last axis is the motions).

    Args:
        ttf_s: times to fall (s); the episode length for one that stands.
        duration_s: ``(n_motions,)`` episode lengths (s).
        min_margin_m: the minimum support margin of each episode (m), like ``ttf_s``; needed for
            ``balance = "margin"``, ignored for ``"time"``.
        balance: ``time`` or ``margin`` (:data:`BALANCES`).
        margin_scale_m: the margin (m) at which a standing score is ``1 + (1 + tanh 1) / 2``, about 1.88.
    """
    t = np.asarray(ttf_s, dtype=float)
    dur = np.asarray(duration_s, dtype=float)
    frac = np.clip(t / dur, 0.0, 1.0)
    if balance == "time":
        return frac
    if balance != "margin":
        raise ValueError(f"balance must be one of {', '.join(BALANCES)}, got {balance!r}")
    if min_margin_m is None:
        raise ValueError("the margin balance score needs the rollouts' minimum support margins")
    m = np.asarray(min_margin_m, dtype=float)
    if m.shape != t.shape:
        raise ValueError(f"min_margin_m must be shaped like ttf_s {t.shape}, got {m.shape}")
    standing = 1.0 + 0.5 * (1.0 + np.tanh(np.where(np.isnan(m), -np.inf, m) / margin_scale_m))
    # a fall scores below 1; a stand's score tends to 1 from above as its margin goes to -inf
    above_one = np.maximum(standing, np.nextafter(1.0, 2.0))
    return np.where(stands(t, dur), above_one, np.minimum(frac, 1.0 - 1e-12))


def over_perturbations(scores: np.ndarray, quantile: float) -> np.ndarray:
    """``(P, n)`` from ``(P, n, S)`` scores over S robots (nominal first): the worst (``quantile = 0``) or the
    lower ``quantile`` (numpy's ``lower`` method: always one of the scores, so a stand stays ``>= 1``)."""
    s = np.asarray(scores, dtype=float)
    if quantile <= 0.0:
        return s.min(axis=-1)
    return np.quantile(s, quantile, axis=-1, method="lower")


def over_motions(scores: np.ndarray, how: str) -> np.ndarray:
    """``(P,)`` from ``(P, n)``: the mean (``how = "mean"``) or the worst (``"worst"``) over the motions."""
    s = np.asarray(scores, dtype=float)
    return s.min(axis=1) if how == "worst" else s.mean(axis=1)


def speed_over_fraction(targets_rad: np.ndarray, rate_hz: float, lower_rad: np.ndarray, upper_rad: np.ndarray,
                        max_velocity_rad_s: float) -> np.ndarray:
    """``(P,)`` the fraction of frame intervals in which some joint of the converted motion moves faster than
    the servo speed limit.

    Args:
        targets_rad: ``(P, frames, dof)`` servo targets (rad) as the simulator receives them (clipped here to
            ``[lower_rad, upper_rad]``, ``(dof,)`` each, as the simulator clips them).
        rate_hz: frame rate (Hz).
        max_velocity_rad_s: the servo speed limit (rad/s).
    """
    t = np.clip(np.asarray(targets_rad, dtype=float), lower_rad, upper_rad)
    if t.shape[1] < 2:
        return np.zeros(t.shape[0])
    speed = np.abs(np.diff(t, axis=1)).max(axis=2) * rate_hz  # (P, frames - 1)
    return (speed > max_velocity_rad_s * (1.0 + 1e-9)).mean(axis=1)


def collision_fraction(model: Any, artefacts: set[tuple[str, str]], q_rad: np.ndarray) -> float:
    """The fraction of the frames of ``q_rad (frames, dof)`` (rad, the robot's joint order) in which two of
    the robot's bodies penetrate by more than engine.feasibility's threshold (2 mm), pairs in ``artefacts``
    (sorted body-name pairs: the ones the robot's own reference motions make collide) not counted.
    ``model``: an :class:`engine.feasibility.CollisionModel` of the robot (a kinematic replay, no physics)."""
    names = model.model
    hits = 0
    for pose in np.asarray(q_rad, dtype=float):
        for a, b, _ in model.frame_contacts(pose):
            if tuple(sorted((str(names.body(a).name), str(names.body(b).name)))) not in artefacts:
                hits += 1
                break
    return hits / max(1, len(q_rad))


def penalised(score: np.ndarray, speed_fraction: np.ndarray, speed_penalty: float) -> np.ndarray:
    """``score - speed_penalty * speed_fraction``, elementwise (``speed_fraction`` in [0, 1])."""
    return np.asarray(score, dtype=float) - speed_penalty * np.asarray(speed_fraction, dtype=float)


def mixed_fitness(similarity: np.ndarray, balance: np.ndarray, balance_name: str,
                  weight: float) -> np.ndarray:
    """The mixed method's fitness ``similarity x (balance / top)^weight`` (``top``: :func:`top_score`).

    ``weight`` is the knob that trades balance against similarity: 0 is similarity alone, 1 (the default)
    with ``balance = "time"`` is the paper's ``similarity x stability``; larger weights favour balance. A
    negative balance (a speed penalty larger than the score) counts as 0."""
    b = np.clip(np.asarray(balance, dtype=float) / top_score(balance_name), 0.0, None)
    return np.asarray(similarity, dtype=float) * b**weight
