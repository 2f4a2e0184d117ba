"""The paper's constraints 1–8 and the cost, as named pure functions on a sampled motion.

Every inequality returns a margin g in physical units, satisfied when g ≥ 0; every equality a
residual h = 0. Arrays are batched: motion arrays (..., N, 5) on uniform times over [0, T].
  1 configuration   q(0), q(T) (eliminated for polynomial joints; q1(T) for `exact`)   rad
  2 knees           0 ≤ q2, q5 ≤ knee_max (Eq. 9; the paper's q4 is a typo for q5)    rad
  3 clearance       y_swing ≥ c·4s(1 − s), s = t/T (Eq. 10 with a margin)              m
  4 torques         |τ| ≤ τmax (Eq. 11)                                                 N·m
  5 rates           |q̇| ≤ q̇max (Eq. 12)                                                 rad/s
  6 friction        |Fx| ≤ μ' Fy, hence Fy > 0 (Eq. 13), μ' = μ(1 − margin)             N
  7 zero dynamics   row 1 of Eq. 3: |residual| ≤ tol (`paper`; ≡ 0 for `exact`)         N·m
  8 impact          q̇(0) = R Δ(q(T)) q̇(T) (Eq. 26, in extended coordinates)            rad/s
  + impact validity impulse inside the cone, old stance foot lifting off              N·s, m/s
Cost J = ∫₀ᵀ ‖τ‖² dt (Eq. 27), τ from rows 2–5 of Eq. 3, Simpson's rule.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import simpson

from mjgait import impact as im
from mjgait import model as md
from mjgait.config import Problem


@dataclass(frozen=True)
class Evaluation:
    """Cost, margins and residuals of a batch of motions (each array (..., m))."""

    J: np.ndarray
    inequalities: dict[str, np.ndarray]
    equalities: dict[str, np.ndarray]
    residual: np.ndarray  # (..., N) zero-dynamics residual [N·m]
    tau: np.ndarray  # (..., N, 4)
    hit: im.Impact  # the heel strike at T


def knees(problem: Problem, q) -> np.ndarray:
    k = q[..., [1, 4]]
    return np.concatenate([k, problem.knee_max - k], axis=-2).reshape(*q.shape[:-2], -1)


def clearance(model: md.Model, problem: Problem, t, q) -> np.ndarray:
    s = t[1:-1] / problem.T
    height = md.swing_foot(model, q[..., 1:-1, :], np.zeros_like(q[..., 1:-1, :]))[0][..., 1]
    return height - problem.clearance * 4 * s * (1 - s)


def two_sided(value, bound) -> np.ndarray:
    """bound − |value| as two smooth margins, flattened."""
    return np.concatenate([bound - value, bound + value], axis=-1).reshape(*value.shape[:-2], -1)


def friction(model: md.Model, problem: Problem, q, dq, ddq) -> np.ndarray:
    F = md.ground_reaction(model, q, dq, ddq)
    mu_Fy = problem.mu_opt * F[..., 1]
    return np.concatenate([mu_Fy - F[..., 0], mu_Fy + F[..., 0]], axis=-1)


def impact_invariance(model: md.Model, q, dq) -> tuple[np.ndarray, im.Impact]:
    """q̇(0) − R Δ(q(T)) q̇(T) and the heel strike at T."""
    hit = im.heel_strike(model, q[..., -1, :], dq[..., -1, :])
    return dq[..., 0, :] - hit.dq_relabelled, hit


def impact_validity(problem: Problem, hit: im.Impact) -> np.ndarray:
    """Impulse inside the friction cone; the old stance foot leaves the ground upward."""
    Fx, Fy = hit.impulse[..., 0], hit.impulse[..., 1]
    mu_Fy = problem.mu_opt * Fy
    return np.stack([mu_Fy - Fx, mu_Fy + Fx, hit.lift_velocity[..., 1]], axis=-1)


def cost(t, tau) -> np.ndarray:
    """J = ∫ ‖τ‖² dt [N²·m²·s]."""
    return simpson(np.sum(tau**2, axis=-1), x=t, axis=-1)


def evaluate(model: md.Model, problem: Problem, formulation: str, t, q, dq, ddq) -> Evaluation:
    """All constraints and the cost of a (batched) motion sampled at times t."""
    generalised = md.inverse_dynamics(model, q, dq, ddq)
    residual, tau = generalised[..., 0], generalised[..., 1:]
    invariance, hit = impact_invariance(model, q, dq)
    inequalities = {
        "knees": knees(problem, q),
        "clearance": clearance(model, problem, t, q),
        "torques": two_sided(tau, problem.tau_max),
        "rates": two_sided(dq, problem.dq_max),
        "friction": friction(model, problem, q, dq, ddq),
        "impact_validity": impact_validity(problem, hit),
    }
    equalities = {"impact_invariance": invariance}
    if formulation == "paper":
        inequalities["zero_dynamics"] = two_sided(residual[..., None], problem.zero_dynamics_tol)
    else:
        equalities["configuration"] = q[..., -1, :1] - problem.q_final[0]
    return Evaluation(J=cost(t, tau), inequalities=inequalities, equalities=equalities,
                      residual=residual, tau=tau, hit=hit)


def scales(model: md.Model, problem: Problem) -> dict[str, float]:
    """Units that make margins comparable in the penalty and the solver: each is one 'unit'."""
    weight = model.total_mass * model.gravity
    return {"knees": 0.1, "clearance": 0.01, "torques": problem.tau_max, "rates": problem.dq_max,
            "friction": 0.1 * weight, "impact_validity": 1.0, "zero_dynamics": 1.0,
            "impact_invariance": 0.1, "configuration": 0.01}


def report(model: md.Model, problem: Problem, ev: Evaluation, q, dq, ddq,
           residual: np.ndarray) -> dict[str, dict]:
    """Each constraint's worst value in physical units, with its bound and violation (≥ 0);
    `residual` is the zero-dynamics residual to report [N·m]."""
    F = md.ground_reaction(model, q, dq, ddq)
    hit = ev.hit
    knee = q[:, [1, 4]]
    clear = ev.inequalities["clearance"]
    ratio = np.abs(F[:, 0]) / F[:, 1]
    imp_ratio = abs(hit.impulse[0]) / hit.impulse[1]
    entries = {
        "configuration": (np.abs(np.concatenate([q[0] - problem.q_initial,
                                                 q[-1] - problem.q_final])).max(), 0.0, "rad"),
        "knee_min": (knee.min(), 0.0, "rad"),
        "knee_max": (knee.max(), problem.knee_max, "rad"),
        "clearance_margin": (clear.min(), 0.0, "m"),
        "torque_peak": (np.abs(ev.tau).max(), problem.tau_max, "N·m"),
        "rate_peak": (np.abs(dq).max(), problem.dq_max, "rad/s"),
        "friction_ratio_peak": (ratio.max() if F[:, 1].min() > 0 else np.inf, problem.mu_opt, ""),
        "normal_force_min": (F[:, 1].min(), 0.0, "N"),
        "zero_dynamics_residual": (np.abs(residual).max(),
                                   problem.zero_dynamics_tol, "N·m"),
        "impact_invariance": (np.abs(ev.equalities["impact_invariance"]).max(), 0.0, "rad/s"),
        "impulse_ratio": (imp_ratio if hit.impulse[1] > 0 else np.inf, problem.mu_opt, ""),
        "impulse_normal": (hit.impulse[1], 0.0, "N·s"),
        "lift_off_velocity": (hit.lift_velocity[1], 0.0, "m/s"),
    }
    lower_bounded = {"knee_min", "clearance_margin", "normal_force_min", "impulse_normal",
                     "lift_off_velocity"}
    out = {}
    for name, (value, bound, unit) in entries.items():
        value = float(value)
        violation = bound - value if name in lower_bounded else value - bound
        out[name] = {"value": value, "bound": float(bound), "unit": unit,
                     "violation": max(0.0, float(violation))}
    return out
