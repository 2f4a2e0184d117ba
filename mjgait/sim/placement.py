"""Foot placement within the step: the swing foot's touchdown from the measured velocity, by the
capture point.

At the phase s_a of `placement_at` of the step (after a mid-stance push) the controller sees its
state, and from the model its centre of mass's horizontal velocity ẋ (over the stance ankle, the
rolling ankle's r q̇1 added). Against the gait at the same θ (the hip's x over the stance foot),
ẋ*(θ) and the centre of mass's height z*(θ), the linear inverted pendulum moves its capture point
(Pratt, Carff, Drakunov & Goswami, Humanoids 2006: x + ẋ / ω, ω = √(g / z)) by
    Δx = (ẋ − ẋ*(θ)) / ω*(θ),
and the swing foot lands that much further: the swing leg rotated forward about the hip by φ for
the rest of the step (control.placed: θ4 and θ5 − φ b(s), b blending 0 → 1 from s_a to the
gait's end, held past it), φ(Δx) from the reference's own kinematics: the placed reference's
foot comes down through the floor Δx further than the gait's (`landing`: a rotated leg is also
higher or lower, so it lands later or earlier, on the reach past the touchdown or before it).
A faster walker steps longer and a slower one shorter, by the model's pendulum and the
controller's reference, not a gain tuned by walking (Raibert's speed-proportional placement,
its gain √(z / g)). It acts only when |ẋ − ẋ*| > `deadband` ẋ* (a push, not the nominal
walk's jitter: the nominal cycle, its eigenvalues and its regulator are those of the controller
without it), and |Δx| is clipped to `placement_limit` of the step length.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait.design.gait import Gait
from mjgait.physics import model as md
from mjgait.sim import control

_HIP, _FOOT = md.POINTS.index("hip"), md.POINTS.index("swing_foot")
LANDING_SAMPLES = 400  # of the reference from s_a to its end, where a touchdown is looked for
ROTATIONS = 21  # rotations tabulated, and as many shifts


@dataclass(frozen=True)
class Placement:
    theta: np.ndarray  # (N,) the gait's θ at its samples [m], increasing
    com_rate: np.ndarray  # (N,) its centre of mass's ẋ* there [m/s]
    period: np.ndarray  # (N,) 1 / ω* = √(z* / g) there [s]
    shift: np.ndarray  # (K,) Δx of the touchdown foot [m], increasing (`landing`)
    rotation: np.ndarray  # (K,) the φ that lands it there [rad]
    deadband: float  # |ẋ / ẋ* − 1| at or below which the leg is not rotated


def com_state(model: md.Model, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, ...]:
    """(θ, the centre of mass's height z, its ẋ) of states (..., 5): z and ẋ over the stance
    ankle, ẋ with the rolling ankle's r q̇1."""
    com = model.w / model.total_mass
    J = md.point_jacobian(com, q)
    z = np.cos(md.theta(q)) @ com
    rate = np.einsum("...j,...j->...", J[..., 0, :], dq) + md.ankle_velocity(model, dq)[..., 0]
    return md.points(model, q)[..., _HIP, 0], z, rate


def rotation(pl: Placement, model: md.Model, q: np.ndarray, dq: np.ndarray) -> float:
    """φ [rad] for the state (q, q̇) the controller sees at s_a (module docstring): 0 inside the
    deadband."""
    theta, _, rate = com_state(model, q, dq)
    nominal = float(np.interp(theta, pl.theta, pl.com_rate))
    if abs(rate / nominal - 1.0) <= pl.deadband:
        return 0.0
    shift = float(np.interp(theta, pl.theta, pl.period)) * (float(rate) - nominal)
    return float(np.interp(shift, pl.shift, pl.rotation))  # clipped to the table's ends


def landing(model: md.Model, ctl: control.Controller, phi: float) -> float:
    """The swing foot's x over the stance foot where the reference rotated by φ
    (control.placed) first comes down through the floor past the placement phase; the
    crossing between the reference's samples by the secant."""
    turned = control.placed(ctl, phi)
    s = np.linspace(ctl.law.par[control.PLACE_FROM], ctl.law.s[-1], LANDING_SAMPLES)
    q = np.array([control.outputs(turned, x)[0] for x in s])
    height = md.swing_height(model, q)
    down = np.flatnonzero((height[:-1] > 0) & (height[1:] <= 0))
    if not down.size:
        raise RuntimeError(f"the swing foot rotated by {phi:+.3g} rad does not come down on "
                           "the reference")
    i = int(down[0])
    u = height[i] / (height[i] - height[i + 1])
    feet = md.points(model, q[i:i + 2])[:, _FOOT, 0]
    return float((1 - u) * feet[0] + u * feet[1])


def placement(model: md.Model, ctl: control.Controller, gait: Gait, fraction: float,
              deadband: float) -> Placement:
    """The placement law of the gait and its controller (its phase s_a set); the touchdown foot
    moved at most `fraction` of the step length L, its rotation found on ±`fraction` L / ℓ
    (ℓ the hip-to-foot distance at the touchdown) and as far again."""
    p = md.points(model, gait.q[-1])
    reach = float(np.linalg.norm(p[_FOOT] - p[_HIP]))  # ℓ
    limit = fraction * float(p[_FOOT, 0])
    phi = np.linspace(-2 * limit / reach, 2 * limit / reach, ROTATIONS)
    shift = np.array([landing(model, ctl, x) for x in phi]) - landing(model, ctl, 0.0)
    if np.any(np.diff(shift) <= 0):
        raise RuntimeError("the rotated swing foot's touchdown does not move forward with the "
                           "rotation")
    if shift[0] > -limit or shift[-1] < limit:
        raise RuntimeError(f"rotating the swing leg by ±{2 * limit / reach:.3g} rad does not move "
                           f"its touchdown ±{limit:.3g} m")
    grid = np.linspace(-limit, limit, ROTATIONS)
    theta, z, rate = com_state(model, gait.q, gait.dq)
    return Placement(theta=theta, com_rate=rate, period=np.sqrt(z / model.gravity),
                     shift=grid, rotation=np.interp(grid, shift, phi),
                     deadband=deadband)
