"""The gait's reference past its designed touchdown: the swing leg reaches down for a floor lower
than designed (blind: the controller does not know the floor).

The controller's outputs are the gait's as functions of the phase θ (the hip's x over the stance
foot). For GRACE past the gait's end θ_T they are its second-order Taylor extension, as before (a
nominal walk's soft contact is found within 0.6 mm of θ_T, so its walk is unchanged; and the
phase the law computes from encoders with 3 mrad RMS of noise scatters ~3.4 mm, so noise alone
does not start the reach, which at a 2 mm grace it did: docs/decisions.md); a swing foot
that has not found the floor by then follows this reach, over Δ = θ − θ_T − GRACE ≥ 0 (′ = d/dθ
there, x_0 the Taylor extension's value there, λ = `coast`, c(Δ) = λ (1 − e^(−Δ/λ))):
  the stance knee q2 and the trunk's angle θ3 coast to rest,   x(Δ) = x_0 + x′ c(Δ);
  the swing foot descends `drop` m per m of the hip's travel, and its x ahead of the hip grows
  `forward` m per m of descent, its touchdown velocity blended in over λ:
      z(Δ) = z_0 − drop Δ + (z′ + drop) c(Δ)                      (over the stance foot),
      x(Δ) − x_hip = x_0 − x_hip,0 + forward·drop Δ + (x′ − x′_hip − forward·drop) c(Δ);
  q1 from θ (and q2), q3 = θ2 − θ3, and q4, q5 from the foot by Newton's method (the swing leg's
  inverse kinematics), within REACH of the leg's length, or the length it touches down with
  where that is longer (a gait that lands on a straighter leg: the reference would otherwise
  step where the reach begins).
So the reference is C¹, and a foot that lands late lands ahead of the hip, as the design's
geometry has it, rather than behind it. `tail` samples it, q and its θ-derivatives (numerical
past GRACE), for control.reference to append to the gait's tables.
The alternatives measured (the Taylor extension, holding the joints, holding the foot's world x)
are in docs/decisions.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait.physics import model as md

_HIP, _FOOT = md.POINTS.index("hip"), md.POINTS.index("swing_foot")
REACH = 0.995  # of the leg's length (femur + tibia): the knee kept off its singular stretch
GRACE = 0.01  # m of the hip's travel past θ_T on the gait's own Taylor extension
SAMPLES = 40  # over 4λ, and as many again to SPAN
SPAN = 0.5  # of the leg's length: the hip's travel sampled past θ_T (the Taylor extension of
#             the last sample's after it)
NEWTON = 30  # iterations of each inverse kinematics (quadratic: a few suffice)


@dataclass(frozen=True)
class Reach:
    drop: float  # m of foot descent per m of the hip's travel (simulation.reach_drop)
    forward: float  # m of foot advance, relative to the hip, per m of descent
    coast: float  # λ [m of the hip's travel] (simulation.reach_coast)


def stance(model: md.Model, theta: float, q2: float, q1: float) -> float:
    """q1 with the hip's x over the stance foot θ, the stance knee at q2 (Newton from q1)."""
    c1, c2 = model.point_coef[_HIP, 0], model.point_coef[_HIP, 1]
    for _ in range(NEWTON):
        f = c1 * np.sin(q1) + c2 * np.sin(q1 - q2) - theta
        q1 -= f / (c1 * np.cos(q1) + c2 * np.cos(q1 - q2))
        if abs(f) < 1e-14:
            break
    return q1


def _swing_leg(model: md.Model, q: np.ndarray, target: np.ndarray) -> np.ndarray:
    """q with q4, q5 putting the swing foot at `target` (relative to the stance foot)."""
    q = q.copy()
    coef = model.point_coef[_FOOT]
    for _ in range(NEWTON):
        err = md.points(model, q)[_FOOT] - target
        if np.abs(err).max() < 1e-13:
            break
        J = md.point_jacobian(coef, q)[:, 3:]
        q[3:] -= np.linalg.solve(J, err)
    return q


def tail(model: md.Model, reach: Reach, q_T: np.ndarray, h1: np.ndarray,
         h2: np.ndarray) -> tuple[np.ndarray, ...]:
    """(Δθ (m,), q (m, 5), dq/dθ, d²q/dθ²) of the reference past θ_T (module docstring), from the
    gait's end q_T and its derivatives in θ there, h1 and h2 (5,) each; Δθ from θ_T, the first
    sample at GRACE."""
    g = GRACE
    q0, v0 = q_T + h1 * g + 0.5 * h2 * g * g, h1 + h2 * g  # the Taylor extension at GRACE
    coef_hip, coef_foot = model.point_coef[_HIP], model.point_coef[_FOOT]
    points = md.points(model, q0)
    theta0 = float(md.points(model, q_T)[_HIP, 0]) + g  # the Taylor extension's phase
    hip_v = md.point_jacobian(coef_hip, q0) @ v0  # d/dθ: hip_v[0] = 1 on the phase's path
    foot_v = md.point_jacobian(coef_foot, q0) @ v0
    rel0, rel_v = points[_FOOT] - points[_HIP], foot_v - hip_v
    trunk0, trunk_v = md.theta(q0)[2], md.theta(v0)[2]
    legs = np.abs(coef_foot[3:]).sum()
    cap = max(REACH * legs, float(np.linalg.norm(rel0)))  # never shorter than at the touchdown
    lam, fall, ahead = reach.coast, reach.drop, reach.forward * reach.drop
    D = np.concatenate([np.linspace(0.0, 4 * lam, SAMPLES + 1),
                        np.linspace(4 * lam, SPAN * legs, SAMPLES + 1)[1:]])
    Q, q = np.empty((len(D), 5)), q0.copy()
    Q[0] = q0
    for i, d in enumerate(D[1:], 1):
        c = lam * (1.0 - np.exp(-d / lam))
        q2 = q0[1] + v0[1] * c
        q1 = stance(model, theta0 + d, q2, q[0])
        q = np.array([q1, q2, (q1 - q2) - (trunk0 + trunk_v * c), q[3], q[4]])
        hip = md.points(model, q)[_HIP]
        foot = np.array([hip[0] + rel0[0] + ahead * d + (rel_v[0] - ahead) * c,
                         points[_FOOT, 1] - fall * d + (foot_v[1] + fall) * c])
        rel = foot - hip
        Q[i] = q = _swing_leg(model, q, hip + rel * min(1.0, cap / np.linalg.norm(rel)))
    Q1 = np.gradient(Q, D, axis=0, edge_order=2)
    Q1[0] = v0
    Q2 = np.gradient(Q1, D, axis=0, edge_order=2)
    Q2[0] = h2  # the Taylor extension's, so that the reference up to GRACE is that extension
    return g + D, Q, Q1, Q2
