"""The robustness perturbations: seeded changes of the robot and the floor that a
:class:`engine.sim.Simulator` plays its episodes on (re-exported by :mod:`engine.sim`).

Two ways to draw them from a seed, both deterministic (the same arguments give the same perturbations):

- :func:`perturbation_set` — the **named set** of issue 19 (``imitate check``'s robustness, the balance
  fitness): each entry changes one thing and says what in its name:

  ====================================  =====================================================================
  ``servo gain -20%``, ``+20%``          every position servo's stiffness ``kp`` x 0.8 / x 1.2 (damping kept)
  ``floor friction 0.7``, ``1.2``        the floor's sliding friction coefficient (nominal 0.995)
  ``link masses ±10% #1``, ``#2``        each link's mass and inertia x U(0.9, 1.1), seeded
  ``slope +x 2°``, ``-x``, ``+y``, ``-y``  the floor descends by 2° toward +x (the robot's front), -x, +y (its
                                         left), -y: gravity is tilted by 2° (the floor stays the plane z = 0,
                                         so heights and the fall threshold keep their meaning)
  ``push left 0.15 m/s``, ``right``      at a seeded moment (U(0.2, 0.8) of the motion, at the next segment
                                         boundary) the whole robot's sideways velocity changes by ±0.15 m/s
                                         (+y is left): an impulse of 0.24 N s on the 1.62 kg KHR-2HV
  ====================================  =====================================================================

  That is :data:`SET_SIZE` (12) entries; ``k < 12`` takes the first ``k`` of a seeded shuffle of them,
  ``k > 12`` appends ``k - 12`` combined draws of :func:`sample_perturbation` (named ``combined #i``).
- :func:`sample_perturbation` — one **combined** draw that changes everything at once (the job option
  ``objective.robustness``): friction U(0.7, 1.2), each mass x U(0.9, 1.1), each servo's kp x U(0.8, 1.2), a
  2° slope in one of the four directions, a push of ±0.15 m/s at U(0.2, 0.8) of the motion.

The gain range of the combined draw was U(0.9, 1.1) and it had no slope before issue 19, which asks for ±20 %
and the slopes: the same seed now draws a different (harsher) perturbed robot than before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import mujoco
import numpy as np

FRICTION_RANGE = (0.7, 1.2)
"""Range of the floor's sliding friction coefficient under a perturbation."""
MASS_RANGE = (0.9, 1.1)
"""Range of the factor on each link's mass (and inertia) under a perturbation."""
GAIN_RANGE = (0.8, 1.2)
"""Range of the factor on each position servo's stiffness ``kp`` under a perturbation."""
SLOPE_DEG = 2.0
"""The floor slope of a perturbation (degrees)."""
PUSH_MPS = 0.15
"""Size of the lateral push: the change of the whole robot's sideways (world y) velocity, m/s."""
PUSH_AT_RANGE = (0.2, 0.8)
"""When the push comes, as a fraction of the motion's length (then at the next segment boundary)."""
FLOOR_GEOM = "floor"
"""Name of the scene's floor geom (the one whose friction a perturbation changes)."""
SET_SIZE = 12
"""Number of entries of the named set (:func:`perturbation_set`)."""
_PERTURBATION_STREAM = 0x5EED_F10A
"""Mixed into the seed so perturbation draws never coincide with a GA stream of the same seed."""
_SET_STREAM = 0x5EED_5E7


@dataclass(frozen=True)
class Perturbation:
    """One change of the robot and the floor (see the module docstring).

    Attributes:
        floor_friction: the floor's sliding friction coefficient.
        mass_factors: ``(nbody,)`` factors on each body's mass and inertia (the world's is 1).
        gain_factors: ``(nu,)`` factors on each actuator's ``kp``.
        push_mps: signed change of the sideways (world y) velocity of the whole robot (m/s); 0 is no push.
        push_at: when, as a fraction of the motion's length.
        slope_rad: ``(x, y)`` the floor's downhill slope toward +x and toward +y (rad), made by tilting
            gravity.
        name: what it changes, for people ("slope +x 2°").
    """

    floor_friction: float
    mass_factors: tuple[float, ...]
    gain_factors: tuple[float, ...]
    push_mps: float
    push_at: float
    slope_rad: tuple[float, float] = (0.0, 0.0)
    name: str = ""

    def apply(self, model: mujoco.MjModel) -> None:
        """Change ``model`` in place (a compiled copy that nothing else uses)."""
        if len(self.mass_factors) != model.nbody or len(self.gain_factors) != model.nu:
            raise ValueError(f"perturbation for {len(self.mass_factors)} bodies and {len(self.gain_factors)} "
                             f"actuators, model has {model.nbody} and {model.nu}")
        model.geom(FLOOR_GEOM).friction[0] = self.floor_friction
        f = np.asarray(self.mass_factors)
        model.body_mass[:] = model.body_mass * f
        model.body_inertia[:] = model.body_inertia * f[:, None]
        g = np.asarray(self.gain_factors)
        model.actuator_gainprm[:, 0] = model.actuator_gainprm[:, 0] * g
        model.actuator_biasprm[:, 1] = model.actuator_biasprm[:, 1] * g
        if self.slope_rad != (0.0, 0.0):
            down = np.array([math.tan(self.slope_rad[0]), math.tan(self.slope_rad[1]), -1.0])
            model.opt.gravity[:] = np.linalg.norm(model.opt.gravity) * down / np.linalg.norm(down)


def nominal_perturbation(model: mujoco.MjModel, name: str = "nominal") -> Perturbation:
    """The perturbation that changes nothing (the model's own friction, factors 1, no push, flat floor)."""
    return Perturbation(floor_friction=float(model.geom(FLOOR_GEOM).friction[0]),
                        mass_factors=(1.0,) * model.nbody, gain_factors=(1.0,) * model.nu,
                        push_mps=0.0, push_at=0.5, name=name)


def _rng(*key: int) -> np.random.Generator:
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(list(key))))


_SLOPES = (((1.0, 0.0), "+x"), ((-1.0, 0.0), "-x"), ((0.0, 1.0), "+y"), ((0.0, -1.0), "-y"))


def _slope(direction: int) -> tuple[tuple[float, float], str]:
    """Slope ``(x, y)`` (rad) and its name for direction 0..3 = +x, -x, +y, -y."""
    (x, y), where = _SLOPES[direction]
    s = math.radians(SLOPE_DEG)
    return (x * s, y * s), where


def sample_perturbation(model: mujoco.MjModel, seed: int, index: int) -> Perturbation:
    """Combined perturbation number ``index`` drawn from ``seed``: the same arguments give the same
    perturbation, other seeds or indices independent ones (numpy ``SeedSequence([stream, seed, index])``)."""
    rng = _rng(_PERTURBATION_STREAM, seed, index)
    mass = rng.uniform(*MASS_RANGE, size=model.nbody)
    mass[0] = 1.0  # the world body
    friction = float(rng.uniform(*FRICTION_RANGE))
    gains = tuple(float(x) for x in rng.uniform(*GAIN_RANGE, size=model.nu))
    push = float(PUSH_MPS * (1.0 if rng.uniform() < 0.5 else -1.0))
    push_at = float(rng.uniform(*PUSH_AT_RANGE))
    slope, where = _slope(int(rng.integers(4)))
    return Perturbation(floor_friction=friction, mass_factors=tuple(float(x) for x in mass),
                        gain_factors=gains, push_mps=push, push_at=push_at, slope_rad=slope,
                        name=f"combined #{index} (slope {where})")


def _named_set(model: mujoco.MjModel, seed: int) -> list[Perturbation]:
    """The :data:`SET_SIZE` entries of the named set, in their documented order."""
    base = nominal_perturbation(model)
    rng = _rng(_SET_STREAM, seed)
    out = [replace(base, gain_factors=(f,) * model.nu, name=f"servo gain {p:+d}%")
           for f, p in ((0.8, -20), (1.2, 20))]
    out += [replace(base, floor_friction=f, name=f"floor friction {f:g}") for f in FRICTION_RANGE]
    for i in (1, 2):
        mass = rng.uniform(*MASS_RANGE, size=model.nbody)
        mass[0] = 1.0
        out.append(replace(base, mass_factors=tuple(float(x) for x in mass), name=f"link masses ±10% #{i}"))
    for d in range(4):
        slope, where = _slope(d)
        out.append(replace(base, slope_rad=slope, name=f"slope {where} {SLOPE_DEG:g}°"))
    for sign, side in ((1.0, "left"), (-1.0, "right")):
        out.append(replace(base, push_mps=sign * PUSH_MPS, push_at=float(rng.uniform(*PUSH_AT_RANGE)),
                           name=f"push {side} {PUSH_MPS:g} m/s"))
    assert len(out) == SET_SIZE
    return out


def perturbation_set(model: mujoco.MjModel, seed: int, k: int = SET_SIZE) -> list[Perturbation]:
    """``k`` named perturbations drawn from ``seed`` (see the module docstring): the whole named set for
    ``k = 12`` (in its documented order), a seeded choice of it for fewer, combined draws after it for
    more."""
    if k < 0:
        raise ValueError(f"k must be >= 0, got {k}")
    named = _named_set(model, seed)
    if k < SET_SIZE:
        order = _rng(_SET_STREAM, seed, 1).permutation(SET_SIZE)[:k]
        return [named[int(i)] for i in order]
    return named + [sample_perturbation(model, seed, i) for i in range(k - SET_SIZE)]
