"""The similarity objective over a population of conversion matrices, and its closed-form baselines.

A genome is the row-major flattening of ``W`` ``(n_student, n_teacher)``, followed by the bias
``(n_student,)`` in radians when the problem uses one. Everything is computed for the whole population at
once: ``(P, G)`` genomes give ``(P, frames, n_student)`` converted angles in one batched matrix product.

The similarity options (:class:`Penalties`, both off by default, which leaves the paper's eq. (1)
unchanged) turn the squared error ``E(W) = Σ_m Σ_f Σ_s (ŷ − y)²`` into::

    J(W) = E(W) + μ Σ_m Σ_f Σ_{s still in m} (ŷ − y)²  +  λ F ‖W − W_prior‖²_F        similarity = 1 / J

``s still in m``: student joint ``s`` keeps still in motion ``m``'s ideal (its range is at most a threshold),
so moving it there costs ``1 + μ`` times as much; ``F`` is the number of training frames (summed over the
motions), so that ``λ`` does not depend on how many motions or frames there are; ``W_prior`` is the naive
copy or zero. :meth:`Problem.ridge` is the closed-form minimiser of ``J`` (without the clipping to joint
limits), the baseline of these options, as :meth:`Problem.least_squares` is that of eq. (1);
:func:`choose_prior_weight` picks ``λ`` by leave-one-motion-out cross-validation over the training motions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from engine.metrics import concordance, concordance_batch, concordance_from_norms, rms_error_deg
from motions.matrix import ConversionMatrix
from motions.motion import Motion
from robots import RobotSpec


@dataclass(frozen=True, eq=False)
class TrainingExample:
    """A teacher motion and (when it has one) the ideal student imitation, on the same frames.

    Attributes:
        name: library name of the motion.
        teacher_delta: ``(frames, n_teacher)`` teacher angles of the used joints minus teacher home (rad).
        ideal: ``(frames, n_student)`` ideal student angles of the used joints (rad), or None.
        rate_hz: frame rate shared by both.
    """

    name: str
    teacher_delta: np.ndarray
    ideal: np.ndarray | None
    rate_hz: float
    reference_norm: float = float("nan")  # ‖ideal − home‖_F, the concordance's denominator

    @property
    def frames(self) -> int:
        return int(self.teacher_delta.shape[0])

    def still(self, threshold_rad: float) -> np.ndarray:
        """``(n_student,)`` whether each used student joint keeps still in the ideal: its range over the
        frames (max − min, rad) is at most ``threshold_rad``."""
        if self.ideal is None:
            raise ValueError(f"motion {self.name!r} has no ideal imitation to compare with")
        return np.ptp(self.ideal, axis=0) <= threshold_rad

    @property
    def duration_s(self) -> float:
        return (self.frames - 1) / self.rate_hz


class Problem:
    """Teacher and student robots, the joints the matrix uses, and how genomes become motions."""

    def __init__(
        self,
        teacher: RobotSpec,
        student: RobotSpec,
        teacher_joints: Sequence[str],
        student_joints: Sequence[str],
        use_bias: bool = False,
    ) -> None:
        self.teacher, self.student = teacher, student
        self.teacher_joints, self.student_joints = tuple(teacher_joints), tuple(student_joints)
        self.use_bias = use_bias
        self.t_idx = teacher.indices(self.teacher_joints)
        self.s_idx = student.indices(self.student_joints)
        self.nt, self.ns = len(self.t_idx), len(self.s_idx)
        self.home_t = teacher.home_rad[self.t_idx]
        self.home_s = student.home_rad[self.s_idx]
        self.lo_s = student.lower_rad[self.s_idx]
        self.hi_s = student.upper_rad[self.s_idx]
        self.n_genes = self.ns * self.nt + (self.ns if use_bias else 0)
        self._per_frame: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    # ------------------------------------------------------------------ building examples
    def example(self, name: str, teacher: Motion, ideal: Motion | None) -> TrainingExample:
        """Pair a teacher motion with its ideal imitation (resampled onto the teacher's frames)."""
        t = teacher.select(self.teacher_joints, self.teacher) - self.home_t
        ideal_arr = None
        if ideal is not None:
            if ideal.frames != teacher.frames or ideal.rate_hz != teacher.rate_hz:
                ideal = ideal.resample(teacher.rate_hz, frames=teacher.frames)
            ideal_arr = ideal.select(self.student_joints, self.student)
        ref = float(np.linalg.norm(ideal_arr - self.home_s)) if ideal_arr is not None else float("nan")
        return TrainingExample(name=name, teacher_delta=t, ideal=ideal_arr, rate_hz=teacher.rate_hz,
                          reference_norm=ref)

    # ------------------------------------------------------------------ genomes
    def weights(self, pop: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """``(P, ns, nt)`` weights and ``(P, ns)`` bias (or None) from ``(P, G)`` genomes."""
        pop = np.atleast_2d(pop)
        w = pop[:, : self.ns * self.nt].reshape(-1, self.ns, self.nt)
        b = pop[:, self.ns * self.nt :] if self.use_bias else None
        return w, b

    def _frame_limits(self, frames: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(frames, ns)`` home, lower and upper limits (rad) of the used joints, repeated per frame.

        The GA's hot path: broadcast against ``(P, frames, ns)``, these give numpy one inner loop of
        ``frames · ns`` elements where the ``(ns,)`` vectors give ``frames`` loops of ``ns`` (2.5x faster
        for 4 joints); the values, and so the results, are the same bit for bit."""
        got = self._per_frame.get(frames)
        if got is None:
            h, lo, hi = (np.ascontiguousarray(np.broadcast_to(v, (frames, self.ns)))
                         for v in (self.home_s, self.lo_s, self.hi_s))
            got = self._per_frame[frames] = (h, lo, hi)
        return got

    def convert(self, pop: np.ndarray, example: TrainingExample) -> np.ndarray:
        """``(P, frames, ns)`` student angles of the used joints, clipped to the student's limits."""
        w, b = self.weights(pop)
        out = example.teacher_delta @ w.transpose(0, 2, 1)  # (P, F, ns)
        home, lo, hi = self._frame_limits(out.shape[1])
        out += home
        if b is not None:
            out += b[:, None, :]
        np.clip(out, lo, hi, out=out)
        return out

    def example_sse(self, pop: np.ndarray, examples: Sequence[TrainingExample]) -> np.ndarray:
        """``(P, len(examples))`` squared joint-angle error of each example over its used joints and frames
        (rad²)."""
        out = np.empty((np.atleast_2d(pop).shape[0], len(examples)))
        for k, p in enumerate(examples):
            d = self._error(pop, p)
            out[:, k] = np.einsum("pfs,pfs->p", d, d)
        return out

    def _error(self, pop: np.ndarray, p: TrainingExample) -> np.ndarray:
        """``(P, frames, ns)`` converted minus ideal angles of example ``p`` (rad), in a fresh array."""
        if p.ideal is None:
            raise ValueError(f"motion {p.name!r} has no ideal imitation to compare with")
        d = self.convert(pop, p)
        d -= p.ideal
        return d

    def sse(self, pop: np.ndarray, examples: Sequence[TrainingExample]) -> np.ndarray:
        """``(P,)`` squared joint-angle error summed over the examples, used joints and frames (rad²)."""
        return self.example_sse(pop, examples).sum(axis=1)

    def objective(self, pop: np.ndarray, examples: Sequence[TrainingExample],
                  pen: Penalties) -> tuple[np.ndarray, np.ndarray]:
        """``(P,)`` the penalised error ``J`` (rad², see the module docstring) and ``(P, len(examples))`` the
        plain squared error of each example behind it. With no penalty active, ``J`` is the examples' summed
        error, exactly."""
        if not pen.active:
            example_sse = self.example_sse(pop, examples)
            return example_sse.sum(axis=1), example_sse
        pop = np.atleast_2d(pop)
        example_sse = np.empty((pop.shape[0], len(examples)))
        still_sse = np.zeros(pop.shape[0])
        for k, p in enumerate(examples):
            d = self._error(pop, p)
            example_sse[:, k] = np.einsum("pfs,pfs->p", d, d)
            if pen.stationary_weight > 0:
                m = pen.still[p.name]
                if m.any():
                    ds = d[:, :, m]
                    still_sse += np.einsum("pfs,pfs->p", ds, ds)
        j = example_sse.sum(axis=1) + pen.stationary_weight * still_sse
        if pen.prior_weight > 0:
            frames = sum(p.frames for p in examples)
            dw = pop[:, : self.ns * self.nt] - pen.prior
            j = j + pen.prior_weight * frames * np.einsum("pg,pg->p", dw, dw)
        return j, example_sse

    @staticmethod
    def concordance_from_sse(example_sse: np.ndarray, examples: Sequence[TrainingExample]) -> float:
        """Mean concordance (%) over the examples from one genome's ``(len(examples),)`` squared errors."""
        if len(examples) == 1:
            return concordance_from_norms(math.sqrt(float(example_sse[0])), examples[0].reference_norm)
        return float(np.mean([concordance_from_norms(math.sqrt(float(e)), p.reference_norm)
                              for e, p in zip(example_sse, examples, strict=True)]))

    def concordance(self, genome: np.ndarray, examples: Sequence[TrainingExample]) -> float:
        """Mean concordance (%) of one genome over the examples."""
        vals = [concordance(p.ideal, self.convert(genome, p)[0],
                            self.home_s) for p in examples if p.ideal is not None]
        return float(np.mean(vals)) if vals else float("nan")

    def concordance_population(self, pop: np.ndarray, examples: Sequence[TrainingExample]) -> np.ndarray:
        """``(P,)`` mean concordance (%) of each genome over the examples."""
        vals = [concordance_batch(p.ideal, self.convert(pop, p),
                                  self.home_s) for p in examples if p.ideal is not None]
        return np.mean(vals, axis=0)

    def rms_deg(self, genome: np.ndarray, examples: Sequence[TrainingExample]) -> float:
        vals = [rms_error_deg(p.ideal, self.convert(genome, p)[0]) for p in examples if p.ideal is not None]
        return float(np.mean(vals)) if vals else float("nan")

    def student_full(self, pop: np.ndarray, example: TrainingExample) -> np.ndarray:
        """``(P, frames, student.dof)`` whole-robot servo targets: used joints converted, the rest at home."""
        conv = self.convert(pop, example)
        full = np.broadcast_to(self.student.home_rad, (conv.shape[0], conv.shape[1], self.student.dof)).copy()
        full[:, :, self.s_idx] = conv
        return full

    def matrix(self, genome: np.ndarray, **meta: object) -> ConversionMatrix:
        w, b = self.weights(genome)
        return ConversionMatrix(
            teacher=self.teacher.name,
            student=self.student.name,
            teacher_joints=self.teacher_joints,
            student_joints=self.student_joints,
            weights=w[0],
            bias_rad=None if b is None else b[0],
            meta=dict(meta),
        )

    # ------------------------------------------------------------------ baselines
    def least_squares(self, examples: Sequence[TrainingExample]) -> np.ndarray:
        """The genome minimising the (unclipped) squared error over the examples, in closed form.

        No optimizer can beat it on similarity unless clipping binds, which the report shows.
        """
        X = np.concatenate([p.teacher_delta for p in examples])
        Y = np.concatenate([p.ideal - self.home_s for p in examples if p.ideal is not None])
        if self.use_bias:
            X = np.hstack([X, np.ones((X.shape[0], 1))])
        # Singular values below 1e-9 of the largest are dropped: teacher joints that move in exact lockstep
        # (a parallel leg shift) would otherwise get huge opposite weights from rounding noise.
        sol, *_ = np.linalg.lstsq(X, Y, rcond=1e-9)  # (nt[+1], ns)
        w = sol[: self.nt].T
        genome = w.reshape(-1)
        if self.use_bias:
            genome = np.concatenate([genome, sol[self.nt]])
        return genome

    def ridge(self, examples: Sequence[TrainingExample], pen: Penalties) -> np.ndarray:
        """The genome minimising ``J`` (the penalised error, module docstring) without clipping, in closed
        form.

        For each student joint ``s`` (a row ``w_s`` of ``W``, with its bias if the problem has one), with
        ``c_ms = 1 + μ [s still in m]``::

            (Σ_m c_ms X_mᵀ X_m + λ F I) w_s = Σ_m c_ms X_mᵀ y_ms + λ F w_prior,s

        (the bias is not pulled toward anything). With ``λ = μ = 0`` this is :meth:`least_squares`.
        """
        if not pen.active:
            return self.least_squares(examples)
        nx = self.nt + (1 if self.use_bias else 0)
        frames = sum(p.frames for p in examples)
        w0 = pen.prior.reshape(self.ns, self.nt)
        reg = np.zeros(nx)
        reg[: self.nt] = pen.prior_weight * frames
        grams, moments, weights = [], [], []
        for p in examples:
            if p.ideal is None:
                raise ValueError(f"motion {p.name!r} has no ideal imitation to compare with")
            x = p.teacher_delta
            if self.use_bias:
                x = np.hstack([x, np.ones((x.shape[0], 1))])
            grams.append(x.T @ x)  # (nx, nx)
            moments.append(x.T @ (p.ideal - self.home_s))  # (nx, ns)
            still = pen.still[p.name] if pen.stationary_weight > 0 else np.zeros(self.ns, dtype=bool)
            weights.append(1.0 + pen.stationary_weight * still)  # (ns,) c_ms
        sol = np.empty((self.ns, nx))
        for s in range(self.ns):
            a = np.diag(reg) + sum(c[s] * g for c, g in zip(weights, grams, strict=True))
            b = np.zeros(nx)
            b[: self.nt] = reg[: self.nt] * w0[s]
            b = b + sum(c[s] * m[:, s] for c, m in zip(weights, moments, strict=True))
            # rcond as in least_squares: directions no motion excites (and no prior pins) stay at zero
            sol[s] = np.linalg.lstsq(a, b, rcond=1e-9)[0]
        genome = sol[:, : self.nt].reshape(-1)
        return np.concatenate([genome, sol[:, self.nt]]) if self.use_bias else genome

    def naive_copy(self, role_map: Mapping[str, str] | None = None) -> np.ndarray:
        """The joint-for-joint copy: ``W[s, t] = ±1`` for each student joint mapped to a teacher joint by
        ``role_map`` (student joint -> teacher joint; default :func:`robots.roles.naive_map` of the two
        robots: the joints with the same derived role, for any example).

        The sign is that of the dot product of the two joints' axes in the world frame at home, from
        each model's forward kinematics, so "the same rotation" means the same physical direction.
        """
        if role_map is None:
            from robots.roles import naive_map

            role_map = naive_map(self.teacher.name, self.student.name)
        axes_t = _world_axes(self.teacher)
        axes_s = _world_axes(self.student)
        w = np.zeros((self.ns, self.nt))
        for si, sname in enumerate(self.student_joints):
            tname = role_map.get(sname)
            if tname is None or tname not in self.teacher_joints:
                continue
            ti = self.teacher_joints.index(tname)
            dot = float(axes_s[self.student.index(sname)] @ axes_t[self.teacher.index(tname)])
            w[si, ti] = 1.0 if dot >= 0 else -1.0
        genome = w.reshape(-1)
        return np.concatenate([genome, np.zeros(self.ns)]) if self.use_bias else genome


@dataclass(frozen=True, eq=False)
class Penalties:
    """The similarity options of the objective ``J`` (module docstring); the default is none of them.

    Attributes:
        prior: ``(n_student * n_teacher,)`` the prior matrix ``W_prior`` flattened row-major (dimensionless).
        prior_weight: ``λ >= 0`` of the pull toward it (per training frame, 1/rad² x rad² = dimensionless).
        stationary_weight: ``μ >= 0``, the extra weight of errors of joints that keep still in the ideal.
        still: motion name -> ``(n_student,)`` which used student joints keep still in its ideal.
    """

    prior: np.ndarray = field(default_factory=lambda: np.zeros(0))
    prior_weight: float = 0.0
    stationary_weight: float = 0.0
    still: Mapping[str, np.ndarray] = field(default_factory=dict)

    @property
    def active(self) -> bool:
        return self.prior_weight > 0 or self.stationary_weight > 0

    def with_prior_weight(self, prior_weight: float) -> Penalties:
        return Penalties(self.prior, prior_weight, self.stationary_weight, self.still)


def choose_prior_weight(problem: Problem, examples: Sequence[TrainingExample], pen: Penalties,
                        candidates: Sequence[float]) -> tuple[float, dict[float, float]]:
    """``λ`` by leave-one-motion-out cross-validation over the training ``examples``, and the score of each.

    For each candidate ``λ``, the closed-form :meth:`Problem.ridge` is fitted on all training motions but one
    and the left-out motion's concordance (%) computed; the score is the mean over the left-out motions. The
    best score wins (the smallest ``λ`` on a tie). Deterministic; needs at least two training motions.
    """
    if len(examples) < 2:
        raise ValueError("choosing the prior weight by cross-validation needs at least 2 training motions, "
                         f"got {len(examples)}; set objective.prior_weight instead")
    if not candidates:
        raise ValueError("no candidate prior weights to choose from")
    scores: dict[float, float] = {}
    for lam in sorted(float(c) for c in candidates):
        held = []
        for k, p in enumerate(examples):
            rest = [q for i, q in enumerate(examples) if i != k]
            held.append(problem.concordance(problem.ridge(rest, pen.with_prior_weight(lam)), [p]))
        scores[lam] = float(np.mean(held))
    best = max(scores, key=lambda lam: (scores[lam], -lam))
    return best, scores


def similarity_from_sse(sse: np.ndarray) -> np.ndarray:
    """The paper's eq. (1), ``1 / sse``, guarded against an exact zero."""
    return 1.0 / np.maximum(sse, 1e-12)


def _world_axes(spec: RobotSpec) -> np.ndarray:
    """``(dof, 3)`` unit axes of the hinges in the world frame at the home keyframe."""
    model = spec.model()
    data = mujoco.MjData(model)
    data.qpos[:] = spec.home_qpos
    mujoco.mj_kinematics(model, data)
    jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in spec.joint_names]
    return np.array([data.xaxis[j] for j in jids])
