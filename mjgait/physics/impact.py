"""Heel strike: a fully plastic impact of the swing foot, in extended coordinates, then relabelling.

The paper's Eq. 22 is singular in pinned coordinates; instead (Westervelt et al. 2007, §3.4.2) the
stance ankle's position (x, y) is added, q_e = (q, x, y), and with E the Jacobian of the swing
foot's contact point (the material point of its sphere below the ankle: ∂p_swing/∂q_e less
r ∂θ5/∂q_e in x, model.py's rolling foot)
    M_e (q̇_e⁺ − q̇_e⁻) = Eᵀ F,   E q̇_e⁺ = 0,   q̇_e⁻ = P q̇⁻ = (q̇⁻, r q̇1⁻, 0)
is solved for the post-impact rates and the impulse F on the new stance foot; then the legs swap
roles (R). The old stance foot's post-impact velocity (its contact point's, (ẋ⁺ − r q̇1⁺, ẏ⁺))
must point upward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait.physics import model as md

# Relabelling at heel strike: q1' = θ5, q2' = q5, q3' = −q4, q4' = −q3, q5' = q2 (linear in q).
R = np.array([[1, -1, -1, -1, 1],
              [0, 0, 0, 0, 1],
              [0, 0, 0, -1, 0],
              [0, 0, -1, 0, 0],
              [0, 1, 0, 0, 0]], dtype=float)


@dataclass(frozen=True)
class Impact:
    """Outcome of a heel strike, arrays with the batch shape of the input."""

    dq_plus: np.ndarray  # (..., 5) post-impact rates in the old labelling
    impulse: np.ndarray  # (..., 2) (Fx, Fy) on the new stance foot [N·s]
    lift_velocity: np.ndarray  # (..., 2) the old stance foot's contact point just after [m/s]
    dq_relabelled: np.ndarray  # (..., 5) R q̇⁺, the next step's initial rates


def relabel(q: np.ndarray) -> np.ndarray:
    """Swap the legs' roles: the same matrix R maps angles and rates."""
    return q @ R.T


def _kkt(model: md.Model, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The impact's KKT matrix [[M_e, −Eᵀ], [E, 0]] (..., 9, 9) and M_e (..., 7, 7)."""
    batch = q.shape[:-1]
    Me = md.extended_mass_matrix(model, q)
    J = md.point_jacobian(model.point_coef[md.POINTS.index("swing_foot")], q)
    J[..., 0, :] -= model.foot_radius * md.A[4]  # the contact point: −r θ̇5 in x
    E = np.concatenate([J, np.broadcast_to(np.eye(2), (*batch, 2, 2))], axis=-1)  # (..., 2, 7)
    kkt = np.zeros((*batch, 9, 9))
    kkt[..., :7, :7] = Me
    kkt[..., :7, 7:] = -np.swapaxes(E, -1, -2)
    kkt[..., 7:, :7] = E
    return kkt, Me


def _extend(model: md.Model) -> np.ndarray:
    """P (7, 5): q̇_e = P q̇ for the rolling stance foot, (q̇, r q̇1, 0)."""
    P = np.zeros((7, 5))
    P[:5] = np.eye(5)
    P[5, 0] = model.foot_radius
    return P


def _solve(model: md.Model, q: np.ndarray, dq_minus: np.ndarray):
    """(KKT matrix, M_e, q̇_e⁻, solution (q̇_e⁺, F)) of the impact equations, batched."""
    kkt, Me = _kkt(model, q)
    dqe_minus = dq_minus @ _extend(model).T
    rhs = np.concatenate([np.einsum("...ij,...j->...i", Me, dqe_minus),
                          np.zeros((*q.shape[:-1], 2))], axis=-1)
    return kkt, Me, dqe_minus, np.linalg.solve(kkt, rhs[..., None])[..., 0]


def _impact(model: md.Model, sol: np.ndarray) -> Impact:
    dq_plus = sol[..., :5]
    lift = sol[..., 5:7] - md.ankle_velocity(model, dq_plus)
    return Impact(dq_plus=dq_plus, impulse=sol[..., 7:], lift_velocity=lift,
                  dq_relabelled=relabel(dq_plus))


def heel_strike(model: md.Model, q: np.ndarray, dq_minus: np.ndarray) -> Impact:
    """Plastic impact at configuration q (swing foot on the ground), batched."""
    return _impact(model, _solve(model, q, dq_minus)[-1])


def heel_strike_jacobians(model: md.Model, q: np.ndarray, dq_minus: np.ndarray):
    """The heel strike and ∂z/∂q, ∂z/∂q̇⁻ (..., 9, 5) of its solution z = (q̇⁺, lift-off
    velocity, impulse). Differentiating K z = r: K dz = [dM_e (q̇_e⁻ − q̇_e⁺) + dEᵀ F
    + M_e P dq̇⁻, −dE q̇_e⁺] (E's rolling term is constant), the lift-off rows then those of the
    contact point, (ẋ − r q̇1, ẏ)."""
    kkt, Me, dqe_minus, sol = _solve(model, q, dq_minus)
    u, F, v = dqe_minus - sol[..., :7], sol[..., 7:], sol[..., :5]
    w, swing = model.w, model.point_coef[md.POINTS.index("swing_foot")]
    top = (md.chain_mass_product_jacobian(model, q, u[..., :5])
           + md.point_force_jacobian(w, q, u[..., 5:]) + md.point_force_jacobian(swing, q, F))
    middle = md.point_velocity_jacobian(w, q, u[..., :5])
    bottom = -md.point_velocity_jacobian(swing, q, v)
    rhs_q = np.concatenate([top, middle, bottom], axis=-2)
    rhs_v = np.concatenate([Me @ _extend(model), np.zeros((*q.shape[:-1], 2, 5))], axis=-2)
    d = np.linalg.solve(kkt, np.concatenate([rhs_q, rhs_v], axis=-1))
    d[..., 5, :] -= model.foot_radius * d[..., 0, :]
    return _impact(model, sol), d[..., :5], d[..., 5:]


def next_state(model: md.Model, q: np.ndarray, dq_minus: np.ndarray) -> tuple[np.ndarray, Impact]:
    """The next step's initial state (R q, R q̇⁺), (..., 10), and the heel strike itself."""
    hit = heel_strike(model, q, dq_minus)
    return np.concatenate([relabel(q), hit.dq_relabelled], axis=-1), hit
