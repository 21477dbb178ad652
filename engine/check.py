"""``imitate check``: what a robot would do with a motion — the kinematic measures of
:mod:`engine.feasibility` and, from one simulated episode (:class:`engine.sim.Simulator`), the feet, the
balance and the time to fall, and the robustness under the seeded perturbation set.

Simulated measures (times from the first frame; everything up to the fall when the robot falls):

- **feet**: a foot is *down* while it touches the floor (its ``contact`` sensor). *Sliding*: within each
  stretch a foot stays down, the largest horizontal distance of its sole's centre from where it was when the
  stretch began (mm). *Ground penetration*: the deepest sole point below the floor while down (mm; MuJoCo's
  soft contact lets a loaded sole sink a little). *Both feet off*: the time no foot touches the floor (s).
- **balance**: the support margins (:mod:`engine.balance`) of the CoM's ground projection and of the ZMP
  (the centre of pressure of the simulated contact forces), every :data:`engine.sim.MARGIN_SAMPLE_S`; their
  minima and when; the time the CoM spends outside the support polygon.
- **robustness**: the episode replayed under each entry of :func:`engine.perturb.perturbation_set`; which
  ones the robot stands through (never below the fall threshold).

The verdicts (:meth:`CheckReport.problems`) and their thresholds are in ``docs/feasibility.md``; the
thresholds of the simulated ones were set from Kondo's own motions, which the real robot performs.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from engine import feasibility as kin
from engine.sim import FallResult, SimConfig, Simulator, perturbation_set
from motions.motion import Motion

SLIDE_MM = 40.0
"""A foot that slides more than this (mm) while down is a problem (Kondo's turns slide a sole 35 mm: the
KHR-2HV has no hip yaw and turns by slipping its feet)."""
COM_OUTSIDE_S = 0.4
"""The CoM may stay outside the support polygon this long (s) at a stretch (dynamic moments: a foot rocking
onto its edge, a step; Kondo's punches lunge with the CoM outside for 0.3 s); longer is a problem."""
AIRBORNE_S = 0.1
"""Both feet off the floor longer than this (s) in all is a problem."""


@dataclass(frozen=True)
class Feet:
    """Feet while the robot stands (see the module docstring); ``slide_mm`` per foot body."""

    slide_mm: dict[str, float]
    penetration_mm: float
    airborne_s: float
    longest_airborne_s: float

    def to_json(self) -> dict[str, Any]:
        return {"slide_mm": self.slide_mm, "penetration_mm": self.penetration_mm,
                "airborne_s": self.airborne_s, "longest_airborne_s": self.longest_airborne_s}


@dataclass(frozen=True)
class Balance:
    """Support margins over time: ``t_s (S,)``, ``com_m (S,)``, ``zmp_m (S,)`` (nan: no foot down)."""

    t_s: np.ndarray
    com_m: np.ndarray
    zmp_m: np.ndarray

    def _min(self, x: np.ndarray) -> tuple[float | None, float | None]:
        if not np.isfinite(x).any():
            return None, None
        i = int(np.nanargmin(x))
        return float(x[i]), float(self.t_s[i])

    @property
    def min_com(self) -> tuple[float | None, float | None]:
        """Smallest CoM margin (m) and its time (s)."""
        return self._min(self.com_m)

    @property
    def min_zmp(self) -> tuple[float | None, float | None]:
        """Smallest ZMP margin (m) and its time (s)."""
        return self._min(self.zmp_m)

    @property
    def _dt(self) -> float:
        return float(self.t_s[1] - self.t_s[0]) if len(self.t_s) > 1 else 0.0

    @property
    def com_outside_s(self) -> float:
        """Time (s) the CoM's projection is outside the support polygon."""
        return float(np.sum(self.com_m < 0) * self._dt)

    @property
    def longest_outside_s(self) -> float:
        """The longest stretch (s) the CoM's projection stays outside the support polygon."""
        return max((e - a for a, e in _stretches(self.com_m < 0)), default=0) * self._dt

    def to_json(self, series: bool = False) -> dict[str, Any]:
        (c, tc), (z, tz) = self.min_com, self.min_zmp
        out: dict[str, Any] = {"min_com_margin_mm": None if c is None else 1000 * c, "min_com_margin_t_s": tc,
                               "min_zmp_margin_mm": None if z is None else 1000 * z, "min_zmp_margin_t_s": tz,
                               "com_outside_s": self.com_outside_s,
                               "longest_com_outside_s": self.longest_outside_s}
        if series:
            out["series"] = {"t_s": self.t_s.tolist(),
                             "com_margin_mm": [None if not np.isfinite(x) else 1000 * x for x in self.com_m],
                             "zmp_margin_mm": [None if not np.isfinite(x) else 1000 * x for x in self.zmp_m]}
        return out


@dataclass(frozen=True)
class Robustness:
    """The perturbation set's outcomes: ``falls`` maps the names of those it falls under to the time."""

    seed: int
    names: tuple[str, ...]
    falls: dict[str, float]

    @property
    def stands(self) -> int:
        return len(self.names) - len(self.falls)

    def to_json(self) -> dict[str, Any]:
        return {"seed": self.seed, "total": len(self.names), "stands": self.stands,
                "falls": [{"perturbation": n, "time_to_fall_s": t} for n, t in self.falls.items()]}


@dataclass(frozen=True)
class CheckReport:
    """Everything ``imitate check`` says about a motion on its robot."""

    motion: str
    robot: str
    frames: int
    rate_hz: float
    limits: kin.JointLimits
    speed: kin.ServoSpeed
    collision: kin.SelfCollision
    fall: FallResult | None = None
    feet: Feet | None = None
    balance: Balance | None = None
    robustness: Robustness | None = None

    def problems(self) -> list[str]:
        """One line per verdict the motion fails (empty: feasible)."""
        out = []
        if self.limits.frames_outside:
            j, (_, x) = max(self.limits.joints.items(), key=lambda kv: kv[1][1])
            out.append(f"{self.limits.frames_outside} frames outside the joint limits ({j} by up to "
                       f"{np.degrees(x):.1f} deg)")
        if self.speed.steps_over:
            j, v = self.speed.peak
            out.append(f"servo speed: {j} at {v:.2f} rad/s, {v / self.speed.limit_rad_s:.1f}x the "
                       f"{self.speed.limit_rad_s:g} rad/s limit; {self.speed.steps_over} frame steps over")
        if self.collision.pairs:
            worst = self.collision.pairs[0]
            out.append(f"self-collision in {self.collision.frames} frames: "
                       + ", ".join(f"{a}-{b} {p.frames} frames up to {1000 * p.max_depth_m:.1f} mm"
                                   for p in self.collision.pairs for a, b in [p.bodies])
                       + f" (worst at frame {worst.worst_frame})")
        if self.fall is not None and self.fall.fell:
            out.append(f"falls at {self.fall.time_to_fall_s:.3f} s")
        out.extend(self._simulated_problems())
        return out

    def _simulated_problems(self) -> list[str]:
        out = []
        if self.feet is not None:
            slid = {f: s for f, s in self.feet.slide_mm.items() if s > SLIDE_MM}
            if slid:
                out.append("a foot slides while down: "
                           + ", ".join(f"{f} {s:.1f} mm" for f, s in slid.items())
                           + f" (at most {SLIDE_MM:g} mm)")
            if self.feet.airborne_s > AIRBORNE_S:
                out.append(f"both feet off the floor for {self.feet.airborne_s:.2f} s (at most "
                           f"{AIRBORNE_S:g} s)")
        if self.balance is not None and self.balance.longest_outside_s > COM_OUTSIDE_S:
            m, t = self.balance.min_com
            out.append(f"the CoM stays outside the feet for {self.balance.longest_outside_s:.2f} s (at most "
                       f"{COM_OUTSIDE_S:g} s at a stretch; deepest {1000 * (m or 0.0):.1f} mm at {t:.2f} s)")
        return out

    def to_json(self, series: bool = False) -> dict[str, Any]:
        return {
            "motion": self.motion, "robot": self.robot, "frames": self.frames, "rate_hz": self.rate_hz,
            "feasible": not self.problems(), "problems": self.problems(),
            "joint_limits": self.limits.to_json(), "servo_speed": self.speed.to_json(),
            "self_collision": self.collision.to_json(),
            "fall": None if self.fall is None else self.fall.to_json(),
            "feet": None if self.feet is None else self.feet.to_json(),
            "balance": None if self.balance is None else self.balance.to_json(series),
            "robustness": None if self.robustness is None else self.robustness.to_json(),
        }


def _stretches(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, end)`` index ranges where ``mask (n,)`` is true."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(), strict=True))


def feet_measures(sim: Simulator, sens: np.ndarray, end: int) -> Feet:
    """:class:`Feet` from one episode's sensor data ``sens (steps, nsensordata)`` up to step ``end``."""
    b = sim.balance
    s = sens[:end]
    down = b.feet_down(s)
    xyz = b.sole_xyz(s)  # (steps, m, 3)
    slide, depth = {}, 0.0
    for f, foot in enumerate(b.feet):
        mine = b.sole_owner == f
        centre = xyz[:, mine, :2].mean(axis=1)
        worst = 0.0
        for a, e in _stretches(down[:, f]):
            worst = max(worst, float(np.linalg.norm(centre[a:e] - centre[a], axis=1).max()))
        slide[foot] = 1000 * worst
        if down[:, f].any():
            depth = max(depth, float(-xyz[down[:, f]][:, mine, 2].min()))
    air = np.asarray(~down.any(axis=1))
    runs = [e - a for a, e in _stretches(air)]
    return Feet(slide_mm=slide, penetration_mm=1000 * max(depth, 0.0), airborne_s=float(air.sum() * sim.dt_s),
                longest_airborne_s=float(max(runs, default=0) * sim.dt_s))


def balance_measures(sim: Simulator, sens: np.ndarray, end: int) -> Balance:
    """:class:`Balance` sampled every ``MARGIN_SAMPLE_S`` of ``sens (steps, nsensordata)`` up to ``end``."""
    stride = sim.margin_stride
    s = sens[:end + 1:stride]
    return Balance(t_s=np.arange(len(s)) * stride * sim.dt_s, com_m=sim.balance.com_margins(s),
                   zmp_m=sim.balance.zmp_margins(s))


def robustness(sim: Simulator, q: np.ndarray, rate_hz: float, seed: int = 0, k: int | None = None
               ) -> Robustness:
    """Play ``q (frames, dof)`` under the named perturbation set drawn from ``seed`` (``k`` entries, default
    all), one single-threaded simulator per perturbation, ``sim.threads`` at a time."""
    ps = perturbation_set(sim.model, seed) if k is None else perturbation_set(sim.model, seed, k)
    config = replace(sim.config, threads=1)

    def one(p: Any) -> float | None:
        """Time to fall under ``p`` (None: stands); a fallen episode stops at its fall."""
        with Simulator(sim.spec, config, perturbation=p) as s:
            t = float(s.time_to_fall_batch(q[None], rate_hz)[0])
            return None if t >= s.episode_duration_s(len(q), rate_hz) - 1e-9 else t

    with ThreadPoolExecutor(max_workers=sim.threads) as pool:  # rollouts release the GIL
        results = list(pool.map(one, ps))
    return Robustness(seed=seed, names=tuple(p.name for p in ps),
                      falls={p.name: t for p, t in zip(ps, results, strict=True) if t is not None})


def check_kinematic(motion: Motion, spec: Any) -> CheckReport:
    """The measures that need no simulation (joint limits, servo speed, self-collision)."""
    q = motion.full(spec)
    return CheckReport(motion=motion.name or "(unnamed)", robot=spec.name, frames=motion.frames,
                       rate_hz=motion.rate_hz, limits=kin.joint_limits(spec, q),
                       speed=kin.servo_speed(spec, q, motion.rate_hz), collision=kin.self_collision(spec, q))


def check_motion(motion: Motion, config: SimConfig | None = None, simulate: bool = True,
                 robust: bool = True, seed: int = 0, sim: Simulator | None = None) -> CheckReport:
    """The whole check of ``motion`` on its robot (``simulate=False``: the kinematic measures only;
    ``robust=False``: no perturbation set)."""
    own = sim is None
    sim = sim or Simulator(motion.robot, config or SimConfig())
    try:
        report = check_kinematic(motion, sim.spec)
        if not simulate:
            return report
        q = motion.full(sim.spec)
        fall, sens = sim.trace(q, motion.rate_hz)
        end = len(sens) if fall.time_to_fall_s is None else round(fall.time_to_fall_s / sim.dt_s) + 1
        return replace(report, fall=fall, feet=feet_measures(sim, sens, end),
                       balance=balance_measures(sim, sens, end),
                       robustness=robustness(sim, q, motion.rate_hz, seed) if robust else None)
    finally:
        if own:
            sim.close()
