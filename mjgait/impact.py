"""Heel strike: a fully plastic impact of the swing foot, in extended coordinates, then relabelling.

The paper's Eq. 22 is singular in pinned coordinates; instead (Westervelt et al. 2007, §3.4.2) the
stance foot's position (x, y) is added, q_e = (q, x, y), and with E = ∂p_swing/∂q_e
    M_e (q̇_e⁺ − q̇_e⁻) = Eᵀ F,   E q̇_e⁺ = 0,   q̇_e⁻ = (q̇⁻, 0, 0)
is solved for the post-impact rates and the impulse F on the new stance foot; then the legs swap
roles (R). The old stance foot's post-impact velocity (the last two rates) must point upward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait import model as md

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
    lift_velocity: np.ndarray  # (..., 2) velocity of the old stance foot just after [m/s]
    dq_relabelled: np.ndarray  # (..., 5) R q̇⁺, the next step's initial rates


def relabel(q: np.ndarray) -> np.ndarray:
    """Swap the legs' roles: the same matrix R maps angles and rates."""
    return q @ R.T


def heel_strike(model: md.Model, q: np.ndarray, dq_minus: np.ndarray) -> Impact:
    """Plastic impact at configuration q (swing foot on the ground), batched."""
    batch = q.shape[:-1]
    Me = md.extended_mass_matrix(model, q)
    J = md.point_jacobian(model.point_coef[md.POINTS.index("swing_foot")], q)
    E = np.concatenate([J, np.broadcast_to(np.eye(2), (*batch, 2, 2))], axis=-1)  # (..., 2, 7)
    kkt = np.zeros((*batch, 9, 9))
    kkt[..., :7, :7] = Me
    kkt[..., :7, 7:] = -np.swapaxes(E, -1, -2)
    kkt[..., 7:, :7] = E
    dqe_minus = np.concatenate([dq_minus, np.zeros((*batch, 2))], axis=-1)
    rhs = np.concatenate([np.einsum("...ij,...j->...i", Me, dqe_minus), np.zeros((*batch, 2))],
                         axis=-1)
    sol = np.linalg.solve(kkt, rhs[..., None])[..., 0]
    dq_plus = sol[..., :5]
    return Impact(dq_plus=dq_plus, impulse=sol[..., 7:], lift_velocity=sol[..., 5:7],
                  dq_relabelled=relabel(dq_plus))


def next_state(model: md.Model, q: np.ndarray, dq_minus: np.ndarray) -> tuple[np.ndarray, Impact]:
    """The next step's initial state (R q, R q̇⁺), (..., 10), and the heel strike itself."""
    hit = heel_strike(model, q, dq_minus)
    return np.concatenate([relabel(q), hit.dq_relabelled], axis=-1), hit
