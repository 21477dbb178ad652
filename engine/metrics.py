"""The one definition of the concordance rate, and the RMS joint error beside it."""

from __future__ import annotations

import numpy as np


def concordance(ideal_rad: np.ndarray, converted_rad: np.ndarray, home_rad: np.ndarray) -> float:
    """Concordance rate in percent: ``100 · max(0, 1 − ‖T − S‖_F / ‖T − H‖_F)``.

    Args:
        ideal_rad: ``(frames, joints)`` the ideal imitation T.
        converted_rad: ``(frames, joints)`` the converted motion S (same joints).
        home_rad: ``(joints,)`` the student's home pose H, held for every frame.

    100 means identical to the ideal; 0 means no better than standing still at home.
    """
    t = np.asarray(ideal_rad, dtype=float)
    s = np.asarray(converted_rad, dtype=float)
    if t.shape != s.shape:
        raise ValueError(f"ideal {t.shape} and converted {s.shape} must have the same shape")
    return concordance_from_norms(float(np.linalg.norm(t - s)),
                                  float(np.linalg.norm(t - np.asarray(home_rad, dtype=float))))


def concordance_from_norms(error_norm: float, reference_norm: float) -> float:
    """The concordance rate from ``‖T − S‖_F`` and ``‖T − H‖_F`` (for callers that already have the error,
    e.g. the GA's squared error: ``error_norm = sqrt(sse)``)."""
    if reference_norm == 0.0:
        raise ValueError("the ideal imitation never leaves home: concordance is undefined")
    return 100.0 * max(0.0, 1.0 - error_norm / reference_norm)


def concordance_batch(ideal_rad: np.ndarray, converted_rad: np.ndarray, home_rad: np.ndarray) -> np.ndarray:
    """:func:`concordance` for a population: ``converted_rad`` is ``(P, frames, joints)``; returns
    ``(P,)``."""
    t = np.asarray(ideal_rad, dtype=float)
    ref = float(np.linalg.norm(t - np.asarray(home_rad, dtype=float)))
    if ref == 0.0:
        raise ValueError("the ideal imitation never leaves home: concordance is undefined")
    err = np.sqrt(((np.asarray(converted_rad) - t[None]) ** 2).sum(axis=(1, 2)))
    return 100.0 * np.maximum(0.0, 1.0 - err / ref)


def rms_error_deg(ideal_rad: np.ndarray, converted_rad: np.ndarray) -> float:
    """Root-mean-square joint-angle error in degrees over all frames and joints."""
    d = np.asarray(ideal_rad, dtype=float) - np.asarray(converted_rad, dtype=float)
    return float(np.degrees(np.sqrt(np.mean(d**2))))
