"""Single-support dynamics of the planar 5-link biped, a passive ankle on a rolling foot (Lagrange).

Naming (used everywhere in mjgait):
  links 1…5   stance tibia, stance femur, trunk, swing femur, swing tibia
  theta_k     absolute angle of link k from the vertical, positive toward the walking direction
              (+x). Each leg link's angle is that of the vector pointing up the leg (foot→knee,
              knee→hip); the trunk's that of hip→head.
  q           relative angles (the paper's Table 4): theta1 = q1, theta2 = theta1 − q2,
              theta3 = theta2 − q3, theta4 = theta3 − q4, theta5 = theta4 + q5; q2, q5 are knees.
  e_k         (sin theta_k, cos theta_k), the unit vector of link k; x forward, y up, stance foot
              at the origin.
  M, C, G     M(q) q̈ + C(q, q̇) q̇ + G(q) = (0, τ1…τ4)  (paper Eq. 3); row 1 is the zero dynamics
              (Eq. 5), the angular-momentum balance about the stance foot.

With every point a constant combination p = Σ_j a_j e_j, the absolute-angle Lagrangian gives
  M_θ[i,j] = B_ij cos(θ_i − θ_j) + δ_ij I_i,  C_θ[i,j] = B_ij sin(θ_i − θ_j) θ̇_j,
  G_θ[j] = −g w_j sin θ_j,  B_ij = Σ_k m_k a_ki a_kj,  w_j = Σ_k m_k a_kj,
and, θ = A q being linear, M = Aᵀ M_θ A, C = Aᵀ C_θ A, G = Aᵀ G_θ: the chain with its stance
ankle fixed (subscript c below; `extended_mass_matrix` adds the ankle's position (x, y)).

The foot (robot.foot_radius r; r = 0 is the paper's point foot) is a disc centred on the ankle, as
the MJCF's foot sphere, and rolls without slipping: the stance ankle stays at height r and moves
x = r θ1 (its contact point at rest). That is the extended model under the constant map
q_e = P q, P = [I; r e1ᵀ; 0], so M = Pᵀ M_e P and C q̇ + G = Pᵀ(C_e q̇_e + G_e) (Ṗ = 0):
  M = M_c + r (e1 c_wᵀ + c_w e1ᵀ) + m r² e1 e1ᵀ,   c_w = ∂x_w/∂q = Aᵀ (w ∘ cos θ),
  C = C_c − r e1 (w ∘ sin θ ∘ θ̇)ᵀ A,   G = G_c,
  f = M q̈ + C q̇ + G = f_c + r (q̈1 c_w + e1 F_x),   F_x = m ẍ_com, the ground reaction's x,
with x_w = Σ_j w_j sin θ_j (m times the centre of mass ahead of the ankle).

The joints' drives (robot.actuators; none: ideal torque sources) add, on q2…q5 (knee, hip, hip,
knee), each rotor reflected through its gear as a constant armature N² J_rotor on M's diagonal
(in M_e too, so the rotors take part in the heel strike), and the joint friction
τ_f = b q̇ + τ_c tanh(q̇ / COULOMB_SPEED) to the torques (`inverse_dynamics`): what MuJoCo's
`armature`, `damping` and `frictionloss` model. The rotor's spin from its stator link's own
rotation (the cross term J N θ̇_stator q̇ and J θ̇_stator²) is left out, as by MuJoCo's armature;
docs/physics.md#the-motors gives what that costs. Row 1 (the passive ankle) has neither. Points are given
relative to the stance ankle. All functions take a batch of states (..., 5) and are plain numpy;
nothing of any particular robot is hard-coded.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from mjgait.config import Robot

# θ = A q (the coordinates above)
A = np.array([[1, 0, 0, 0, 0],
              [1, -1, 0, 0, 0],
              [1, -1, -1, 0, 0],
              [1, -1, -1, -1, 0],
              [1, -1, -1, -1, 1]], dtype=float)

COULOMB_SPEED = 0.01  # rad/s: the joint speed over which Coulomb friction's tanh turns over
DRIVES = (None, "knee", "hip", "hip", "knee")  # robot.actuators of q1…q5 (q1: the passive ankle)
POINTS = ("stance_foot", "stance_knee", "hip", "head", "swing_knee", "swing_foot")


@dataclass(frozen=True)
class Model:
    """Constants of the closed-form dynamics, built once from a Robot by `build`."""

    m: np.ndarray  # (5,) link masses
    inertia: np.ndarray  # (5,) about the centres of mass
    length: np.ndarray  # (5,)
    gravity: float
    com_coef: np.ndarray  # (5, 5): centre of mass k = Σ_j com_coef[k, j] e_j
    point_coef: np.ndarray  # (6, 5): POINTS, same form
    B: np.ndarray  # (5, 5)
    w: np.ndarray  # (5,)
    K_M: np.ndarray  # (25, 25): vec(Aᵀ X A) = K_M vec(X) for X = B ∘ (anything)
    M_const: np.ndarray  # (25,): vec(Aᵀ diag(I) A)
    foot_radius: float  # r [m]: the stance foot rolls, x_ankle = r θ1 (header)
    armature: np.ndarray  # (5,) N² J_rotor on q1…q5 [kg·m²] (0 on the passive ankle)
    viscous: np.ndarray  # (5,) b [N·m·s/rad]
    coulomb: np.ndarray  # (5,) τ_c [N·m]
    no_load_speed: np.ndarray  # (5,) [rad/s], inf: no torque–speed line (`torque_limits`)

    @property
    def total_mass(self) -> float:
        return float(self.m.sum())


def build(robot: Robot) -> Model:
    """Model constants for `robot` (link order 1…5 as in the naming header)."""
    links = robot.links
    m = np.array([k.mass for k in links])
    inertia = np.array([k.inertia for k in links])
    length = np.array([k.length for k in links])
    l1, l2, l3, l4, l5 = length
    d1, d2, d3, d4, d5 = (k.com for k in links)
    hip = np.array([l1, l2, 0, 0, 0])
    com_coef = np.array([
        [l1 - d1, 0, 0, 0, 0],  # stance tibia: d1 below the knee
        [l1, l2 - d2, 0, 0, 0],  # stance femur: d2 below the hip
        hip + [0, 0, d3, 0, 0],  # trunk: d3 above the hip
        hip - [0, 0, 0, d4, 0],  # swing femur
        hip - [0, 0, 0, l4, d5],  # swing tibia: d5 below the swing knee
    ])
    point_coef = np.array([
        np.zeros(5),
        [l1, 0, 0, 0, 0],
        hip,
        hip + [0, 0, l3, 0, 0],
        hip - [0, 0, 0, l4, 0],
        hip - [0, 0, 0, l4, l5],
    ])
    B = np.einsum("k,ki,kj->ij", m, com_coef, com_coef)
    w = m @ com_coef
    K = np.kron(A.T, A.T)  # vec(Aᵀ X A) = (Aᵀ ⊗ Aᵀ) vec(X), row-major vec
    armature, viscous, coulomb, no_load = drives(robot)
    return Model(m=m, inertia=inertia, length=length, gravity=robot.gravity,
                 com_coef=com_coef, point_coef=point_coef, B=B, w=w,
                 K_M=K * B.reshape(1, 25),
                 M_const=K @ np.diag(inertia).reshape(25) + np.diag(armature).reshape(25),
                 foot_radius=robot.foot_radius, armature=armature, viscous=viscous,
                 coulomb=coulomb, no_load_speed=no_load)


def drives(robot: Robot) -> np.ndarray:
    """The drives of q1…q5 (DRIVES) as rows (armature N² J_rotor, viscous b, coulomb τ_c,
    no_load_speed), (4, 5): 0 and inf where there is none (the ankle; no robot.actuators)."""
    out = np.zeros((4, 5))
    out[3] = np.inf
    for i, joint in enumerate(DRIVES):
        a = None if joint is None or robot.actuators is None else getattr(robot.actuators, joint)
        if a is not None:
            out[:, i] = (a.armature, a.viscous, a.coulomb,
                         np.inf if a.no_load_speed is None else a.no_load_speed)
    return out


def theta(q: np.ndarray) -> np.ndarray:
    """Absolute link angles θ = A q."""
    return q @ A.T


def _outer(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a_i b_j flattened row-major: (..., 25)."""
    return (a[..., :, None] * b[..., None, :]).reshape(*a.shape[:-1], 25)


def _chain_mass_matrix(model: Model, s: np.ndarray, c: np.ndarray) -> np.ndarray:
    """M_c at (sin θ, cos θ), the chain's with its ankle fixed, the armature on its diagonal
    (in M_const), (..., 5, 5); cos(θi − θj) = cᵢcⱼ + sᵢsⱼ."""
    vec = (_outer(c, c) + _outer(s, s)) @ model.K_M.T + model.M_const
    return vec.reshape(*s.shape[:-1], 5, 5)


def mass_matrix(model: Model, q: np.ndarray) -> np.ndarray:
    """M(q) = M_c + r (e1 c_wᵀ + c_w e1ᵀ) + m r² e1 e1ᵀ, (..., 5, 5), symmetric positive definite;
    c_w = Aᵀ (w ∘ cos θ)."""
    th, r = theta(q), model.foot_radius
    s, c = np.sin(th), np.cos(th)
    M, roll = _chain_mass_matrix(model, s, c), (r * model.w * c) @ A
    M[..., 0, :] += roll
    M[..., :, 0] += roll
    M[..., 0, 0] += model.total_mass * r * r
    return M


def coriolis(model: Model, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C(q, q̇) with Ṁ − 2C skew-symmetric, (..., 5, 5); sin(θi − θj) θ̇ⱼ = sᵢ(cⱼθ̇ⱼ) − cᵢ(sⱼθ̇ⱼ)."""
    th, dth = theta(q), theta(dq)
    s, c = np.sin(th), np.cos(th)
    vec = (_outer(s, c * dth) - _outer(c, s * dth)) @ model.K_M.T
    C = vec.reshape(*q.shape[:-1], 5, 5)
    C[..., 0, :] -= model.foot_radius * ((model.w * s * dth) @ A)
    return C


def gravity(model: Model, q: np.ndarray) -> np.ndarray:
    """G(q) = ∂V/∂q, (..., 5)."""
    return (-model.gravity * model.w * np.sin(theta(q))) @ A


def bias(model: Model, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """C(q, q̇) q̇ + G(q), (..., 5): the bias forces, MuJoCo's qfrc_bias for the pinned chain."""
    th, dth = theta(q), theta(dq)
    s, c = np.sin(th), np.cos(th)
    v2 = dth**2  # Σ_j B_ij sin(θi − θj) θ̇j² = sᵢ Σ_j B_ij cⱼθ̇ⱼ² − cᵢ Σ_j B_ij sⱼθ̇ⱼ²
    c_theta = s * ((c * v2) @ model.B) - c * ((s * v2) @ model.B)
    b = (c_theta - model.gravity * model.w * s) @ A
    b[..., 0] -= model.foot_radius * (model.w * s * v2).sum(axis=-1)
    return b


def joint_friction(model: Model, dq) -> np.ndarray:
    """τ_f = b q̇ + τ_c tanh(q̇ / COULOMB_SPEED), (..., 5): what the drives lose (0 on the ankle)."""
    return model.viscous * dq + model.coulomb * np.tanh(dq / COULOMB_SPEED)


def joint_friction_rate_jacobian(model: Model, dq) -> np.ndarray:
    """∂τ_f/∂q̇, the diagonal (..., 5)."""
    return model.viscous + model.coulomb * (1 - np.tanh(dq / COULOMB_SPEED) ** 2) / COULOMB_SPEED


def inverse_dynamics(model: Model, q, dq, ddq) -> np.ndarray:
    """M q̈ + C q̇ + G + τ_f, (..., 5): entry 0 is the zero-dynamics residual [N·m], 1…4 are the
    drives' torques τ1…τ4."""
    return (np.einsum("...ij,...j->...i", mass_matrix(model, q), ddq) + bias(model, q, dq)
            + joint_friction(model, dq))


def forward_dynamics(model: Model, q, dq, tau) -> np.ndarray:
    """q̈ = M⁻¹((0, τ) − C q̇ − G − τ_f) for torques τ (..., 4) on q2…q5."""
    u = np.concatenate([np.zeros_like(tau[..., :1]), tau], axis=-1) - joint_friction(model, dq)
    return np.linalg.solve(mass_matrix(model, q), (u - bias(model, q, dq))[..., None])[..., 0]


def torque_limits(model: Model, tau_max: float, dq) -> tuple[np.ndarray, np.ndarray]:
    """(lowest, highest) torque (..., 5) the amplifier gives at joint speed q̇: ±tau_max, and
    where the motor drives (τ q̇ > 0) the line tau_max (1 − |q̇| / no_load_speed), never below 0."""
    line = tau_max * np.clip(1 - np.abs(dq) / model.no_load_speed, 0.0, 1.0)
    return np.where(dq < 0, -line, -tau_max), np.where(dq > 0, line, tau_max)


def energy(model: Model, q, dq) -> np.ndarray:
    """Kinetic plus potential energy [J], (...), the potential's zero at the stance ankle's height."""
    kinetic = 0.5 * np.einsum("...i,...ij,...j->...", dq, mass_matrix(model, q), dq)
    return kinetic + model.gravity * np.cos(theta(q)) @ model.w


def _unit(th):
    return np.stack([np.sin(th), np.cos(th)], axis=-1)


def points(model: Model, q: np.ndarray) -> np.ndarray:
    """Positions of POINTS relative to the stance ankle, (..., 6, 2)."""
    return np.einsum("pj,...jc->...pc", model.point_coef, _unit(theta(q)))


def com_positions(model: Model, q: np.ndarray) -> np.ndarray:
    """Link centres of mass, (..., 5, 2)."""
    return np.einsum("kj,...jc->...kc", model.com_coef, _unit(theta(q)))


def point_jacobian(coef: np.ndarray, q: np.ndarray) -> np.ndarray:
    """∂p/∂q for p = Σ_j coef_j e_j, (..., 2, 5)."""
    th = theta(q)
    J_theta = np.stack([coef * np.cos(th), -coef * np.sin(th)], axis=-2)
    return J_theta @ A


def swing_foot(model: Model, q, dq) -> tuple[np.ndarray, np.ndarray]:
    """Swing-ankle position and velocity relative to the stance ankle, (..., 2) each."""
    coef = model.point_coef[POINTS.index("swing_foot")]
    pos = np.einsum("j,...jc->...c", coef, _unit(theta(q)))
    vel = np.einsum("...cj,...j->...c", point_jacobian(coef, q), dq)
    return pos, vel


def swing_height(model: Model, q) -> np.ndarray:
    """The swing ankle's height over the stance ankle [m], (...): swing_foot's second coordinate,
    the one home of the touchdown surface's function (0 at touchdown)."""
    coef = model.point_coef[POINTS.index("swing_foot")]
    return np.einsum("j,...j->...", coef, np.cos(theta(q)))


def swing_height_gradient(model: Model, q) -> np.ndarray:
    """∂ swing_height / ∂q, (..., 5)."""
    return point_jacobian(model.point_coef[POINTS.index("swing_foot")], q)[..., 1, :]


def ankle_velocity(model: Model, dq: np.ndarray) -> np.ndarray:
    """The rolling stance ankle's velocity (r q̇1, 0) [m/s], (..., 2)."""
    return np.stack([model.foot_radius * dq[..., 0], np.zeros_like(dq[..., 0])], axis=-1)


def ground_reaction(model: Model, q, dq, ddq) -> np.ndarray:
    """Stance-foot reaction (Fx, Fy) [N] = m p̈_com + (0, m g), the ankle's r q̈1 in ẍ, (..., 2)."""
    th, dth, ddth = theta(q), theta(dq), theta(ddq)
    s, c = np.sin(th), np.cos(th)
    fx = (ddth * c - dth**2 * s) @ model.w + model.total_mass * model.foot_radius * ddq[..., 0]
    fy = (-ddth * s - dth**2 * c) @ model.w + model.total_mass * model.gravity
    return np.stack([fx, fy], axis=-1)


def extended_mass_matrix(model: Model, q: np.ndarray) -> np.ndarray:
    """M_e for (q, x, y), (x, y) the stance ankle: the chain with its stance foot free, (..., 7, 7)."""
    th = theta(q)
    M = _chain_mass_matrix(model, np.sin(th), np.cos(th))
    coupling = point_jacobian(model.w, q)  # Σ_k m_k ∂p_Gk/∂q, (..., 2, 5)
    top = np.concatenate([M, np.swapaxes(coupling, -1, -2)], axis=-1)
    mI = np.broadcast_to(model.total_mass * np.eye(2), (*q.shape[:-1], 2, 2))
    bottom = np.concatenate([coupling, mI], axis=-1)
    return np.concatenate([top, bottom], axis=-2)


# Closed-form derivatives (each checked against central differences in tests/test_model.py).
# In absolute angles, with C_ij = B_ij cos(θi − θj), S_ij = B_ij sin(θi − θj), the generalised
# forces f_θ = M_θ θ̈ + C_θ θ̇ + G_θ have
#   ∂f_θi/∂θk = δ_ik [Σ_j (−S_ij θ̈_j + C_ij θ̇_j²) − g w_i cos θ_i] + S_ik θ̈_k − C_ik θ̇_k²,
#   ∂f_θi/∂θ̇k = 2 S_ik θ̇_k,   ∂f_θi/∂θ̈k = M_θ[i, k],
# and f = Aᵀ f_θ, θ = A q, so ∂f/∂q = Aᵀ (∂f_θ/∂θ) A, and the same for q̇, q̈.

def _cos_sin_products(model: Model, th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(C_ij, S_ij) = B_ij (cos, sin)(θi − θj), (..., 5, 5) each."""
    s, c = np.sin(th), np.cos(th)
    cos_d = c[..., :, None] * c[..., None, :] + s[..., :, None] * s[..., None, :]
    sin_d = s[..., :, None] * c[..., None, :] - c[..., :, None] * s[..., None, :]
    return model.B * cos_d, model.B * sin_d


def _to_q(X_theta: np.ndarray) -> np.ndarray:
    """Aᵀ X A: a θ-space Jacobian in q coordinates."""
    return A.T @ X_theta @ A


def inverse_dynamics_jacobians(model: Model, q, dq, ddq) -> tuple[np.ndarray, ...]:
    """∂f/∂q, ∂f/∂q̇, ∂f/∂q̈ of f = M q̈ + C q̇ + G + τ_f (`inverse_dynamics`), (..., 5, 5) each: the
    chain's above, the friction's ∂τ_f/∂q̇, plus the rolling foot's r (q̈1 ∂c_w/∂q + e1 ∂F_x), ∂c_w/∂q = Aᵀ diag(−w ∘ sin θ) A."""
    th, dth, ddth = theta(q), theta(dq), theta(ddq)
    Cm, Sm = _cos_sin_products(model, th)
    v2 = dth**2
    diag = (-Sm @ ddth[..., None] + Cm @ v2[..., None])[..., 0] - model.gravity * model.w * np.cos(th)
    d_theta = _diag(diag) + Sm * ddth[..., None, :] - Cm * v2[..., None, :]
    d_q, d_rate = _to_q(d_theta), _to_q(2 * Sm * dth[..., None, :])
    r = model.foot_radius
    dF_q, dF_rate, _ = ground_reaction_jacobians(model, q, dq, ddq)
    d_q += r * ddq[..., 0, None, None] * _to_q(_diag(-model.w * np.sin(th)))
    d_q[..., 0, :] += r * dF_q[..., 0, :]
    d_rate[..., 0, :] += r * dF_rate[..., 0, :]
    d_rate += _diag(joint_friction_rate_jacobian(model, dq))
    return d_q, d_rate, mass_matrix(model, q)


def chain_mass_product_jacobian(model: Model, q, a) -> np.ndarray:
    """∂(M_c(q) a)/∂q for a fixed vector a, M_c the chain's (the q block of M_e), (..., 5, 5)."""
    ath = theta(a)
    _, Sm = _cos_sin_products(model, theta(q))
    return _to_q(_diag(-(Sm @ ath[..., None])[..., 0]) + Sm * ath[..., None, :])


def _diag(v: np.ndarray) -> np.ndarray:
    return v[..., :, None] * np.eye(v.shape[-1])


def point_velocity_jacobian(coef: np.ndarray, q, dq) -> np.ndarray:
    """∂(J(q) q̇)/∂q for p = Σ_j coef_j e_j, J = ∂p/∂q, (..., 2, 5):
    ṗ = Σ_j coef_j (cos θ_j, −sin θ_j) θ̇_j."""
    th, dth = theta(q), theta(dq)
    return np.stack([-coef * np.sin(th) * dth, -coef * np.cos(th) * dth], axis=-2) @ A


def point_force_jacobian(coef: np.ndarray, q, F) -> np.ndarray:
    """∂(J(q)ᵀ F)/∂q for a fixed force F (..., 2) at p = Σ_j coef_j e_j, (..., 5, 5)."""
    th = theta(q)
    d = -coef * (np.sin(th) * F[..., :1] + np.cos(th) * F[..., 1:])
    return _to_q(_diag(d))


def ground_reaction_jacobians(model: Model, q, dq, ddq) -> tuple[np.ndarray, ...]:
    """∂F/∂q, ∂F/∂q̇, ∂F/∂q̈ of the stance-foot reaction (`ground_reaction`), (..., 2, 5) each."""
    th, dth, ddth = theta(q), theta(dq), theta(ddq)
    s, c, w = np.sin(th), np.cos(th), model.w
    d_theta = np.stack([w * (-ddth * s - dth**2 * c), w * (-ddth * c + dth**2 * s)], axis=-2)
    d_rate = np.stack([-2 * w * dth * s, -2 * w * dth * c], axis=-2)
    d_acc = np.stack([w * c, -w * s], axis=-2) @ A
    d_acc[..., 0, 0] += model.total_mass * model.foot_radius
    return d_theta @ A, d_rate @ A, d_acc
