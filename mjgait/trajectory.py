"""Joint trajectories: polynomials in time (paper Eq. 7) with the boundary configurations eliminated.

q_k(t) = Σ_{i=0}^{n} α_{k,i} tⁱ with q_k(0), q_k(T) fixed (constraint 1), leaving n − 1 free
parameters a joint: 5(n − 1) = 15 for n = 4 (paper §5). The free parameters are not the raw α (at
T = 0.5 s the optimum has α_{k,3} ≈ −150 s⁻³, far outside any box a population search could
cover) but the same polynomials' deviations from the straight line q0 → qT at the interior knots
s = t/T = 1/n, …, (n − 1)/n [rad]: a linear, invertible change of variables with physical bounds.

Formulations (config `optimiser.formulation`):
  paper  all five joints polynomial; the zero dynamics (row 1 of Eq. 3) is a grid constraint.
  exact  q2…q5 polynomial; q1(t) integrated from the zero dynamics
         q̈1 = −(Σ_{j≥2} M_1j q̈_j + (C q̇ + G)_1) / M_11 from q1(0) and a free q̇1(0),
         so row 1 holds to integrator tolerance; q1(T) = q1_final becomes an equality.
The decision vector is packed and unpacked by name (`Layout`), batched over candidates.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from mjgait import model as md
from mjgait.config import Problem


@dataclass(frozen=True)
class Layout:
    """Names and order of the decision vector x."""

    formulation: str
    degree: int
    names: tuple[str, ...]

    @property
    def polynomial_joints(self) -> tuple[int, ...]:
        """0-based joint indices given by polynomials."""
        return (0, 1, 2, 3, 4) if self.formulation == "paper" else (1, 2, 3, 4)

    @property
    def size(self) -> int:
        return len(self.names)


def layout(formulation: str, degree: int) -> Layout:
    joints = (1, 2, 3, 4, 5) if formulation == "paper" else (2, 3, 4, 5)
    names = tuple(f"q{k}(s={i}/{degree})" for k in joints for i in range(1, degree))
    if formulation == "exact":
        names += ("dq1(0)",)
    return Layout(formulation, degree, names)


def unpack(lay: Layout, x: np.ndarray) -> dict[str, np.ndarray]:
    """x (..., D) → {name: (...)}."""
    return {name: x[..., i] for i, name in enumerate(lay.names)}


def pack(lay: Layout, values: dict[str, np.ndarray]) -> np.ndarray:
    return np.stack([np.asarray(values[name], dtype=float) for name in lay.names], axis=-1)


def coefficients(lay: Layout, problem: Problem, x: np.ndarray) -> np.ndarray:
    """α_{k,i} of q_k(t) = Σ α_{k,i} tⁱ for the polynomial joints, (..., K, n + 1)."""
    n, T = lay.degree, problem.T
    joints = list(lay.polynomial_joints)
    knots = np.linspace(0.0, 1.0, n + 1)
    deviation = x[..., : len(joints) * (n - 1)].reshape(*x.shape[:-1], len(joints), n - 1)
    q0, qT = np.array(problem.q_initial)[joints], np.array(problem.q_final)[joints]
    values = q0[:, None] + (qT - q0)[:, None] * knots
    values = values + np.pad(deviation, [(0, 0)] * (deviation.ndim - 1) + [(1, 1)])
    beta = values @ np.linalg.inv(np.vander(knots, increasing=True)).T  # q(s) = Σ β_i sⁱ
    return beta / T ** np.arange(n + 1)


def basis(degree: int, t: np.ndarray) -> np.ndarray:
    """Rows tⁱ and their first two time derivatives: (3, len(t), n + 1)."""
    i = np.arange(degree + 1)
    t = np.asarray(t, dtype=float)[:, None]
    V0 = t**i
    V1 = i * np.where(i >= 1, t ** np.maximum(i - 1, 0), 0.0)
    V2 = i * (i - 1) * np.where(i >= 2, t ** np.maximum(i - 2, 0), 0.0)
    return np.stack([V0, V1, V2])


def polynomial_motion(lay: Layout, problem: Problem, x: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(q, q̇, q̈) of the polynomial joints at t: (3, ..., len(t), K)."""
    alpha = coefficients(lay, problem, x)
    return np.einsum("dti,...ki->d...tk", basis(lay.degree, t), alpha)


def zero_dynamics_ddq1(model: md.Model, q, dq, ddq_rest) -> np.ndarray:
    """q̈1 with row 1 of M q̈ + C q̇ + G = 0, given q̈2…q̈5 (the passive ankle)."""
    M = md.mass_matrix(model, q)
    b = md.bias(model, q, dq)
    return -(np.einsum("...j,...j->...", M[..., 0, 1:], ddq_rest) + b[..., 0]) / M[..., 0, 0]


def grid(problem: Problem, nodes: int) -> np.ndarray:
    return np.linspace(0.0, problem.T, nodes)


def motion(model: md.Model, lay: Layout, problem: Problem, x: np.ndarray, nodes: int):
    """(q, q̇, q̈) on `nodes` uniform times, each (..., nodes, 5), for a batch of x.

    `exact`: q1 by classical RK4 with one step per grid interval (the polynomials are evaluated
    at the interval midpoints too)."""
    x = np.asarray(x, dtype=float)
    if lay.formulation == "paper":
        q, dq, ddq = polynomial_motion(lay, problem, x, grid(problem, nodes))
        return q, dq, ddq
    fine = grid(problem, 2 * nodes - 1)
    pq, pdq, pddq = polynomial_motion(lay, problem, x, fine)  # (..., 2N−1, 4)
    h = problem.T / (nodes - 1)

    def accel(j, q1, v1):
        q = np.concatenate([q1[..., None], pq[..., j, :]], axis=-1)
        dq = np.concatenate([v1[..., None], pdq[..., j, :]], axis=-1)
        return zero_dynamics_ddq1(model, q, dq, pddq[..., j, :])

    batch = x.shape[:-1]
    q1 = np.empty((*batch, nodes))
    v1 = np.empty((*batch, nodes))
    a1 = np.empty((*batch, nodes))
    q1[..., 0] = problem.q_initial[0]
    v1[..., 0] = x[..., -1]
    with np.errstate(over="ignore", invalid="ignore"):
        for n in range(nodes - 1):
            y, v, j = q1[..., n], v1[..., n], 2 * n
            k1v = a1[..., n] = accel(j, y, v)
            k2v = accel(j + 1, y + 0.5 * h * v, v + 0.5 * h * k1v)
            k2x = v + 0.5 * h * k1v
            k3v = accel(j + 1, y + 0.5 * h * k2x, v + 0.5 * h * k2v)
            k3x = v + 0.5 * h * k2v
            k4v = accel(j + 2, y + h * k3x, v + h * k3v)
            k4x = v + h * k3v
            q1[..., n + 1] = y + h / 6 * (v + 2 * k2x + 2 * k3x + k4x)
            v1[..., n + 1] = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        a1[..., -1] = accel(2 * nodes - 2, q1[..., -1], v1[..., -1])
    node = slice(0, None, 2)
    q = np.concatenate([q1[..., None], pq[..., node, :]], axis=-1)
    dq = np.concatenate([v1[..., None], pdq[..., node, :]], axis=-1)
    ddq = np.concatenate([a1[..., None], pddq[..., node, :]], axis=-1)
    return q, dq, ddq


def dense_motion(model: md.Model, lay: Layout, problem: Problem, x: np.ndarray, samples: int):
    """(t, q, q̇, q̈) of one decision vector on `samples` uniform times; `exact` integrates q1
    with an adaptive solver (DOP853, rtol 1e-11): the gait that is saved and validated."""
    t = grid(problem, samples)
    pq, pdq, pddq = polynomial_motion(lay, problem, np.asarray(x, dtype=float), t)
    if lay.formulation == "paper":
        return t, pq, pdq, pddq

    def rhs(time, y):
        (rq, rdq, rddq) = polynomial_motion(lay, problem, np.asarray(x, float), np.array([time]))
        q = np.concatenate([[y[0]], rq[0]])
        dq = np.concatenate([[y[1]], rdq[0]])
        return [y[1], zero_dynamics_ddq1(model, q, dq, rddq[0])]

    sol = solve_ivp(rhs, (0.0, problem.T), [problem.q_initial[0], x[-1]], method="DOP853",
                    t_eval=t, rtol=1e-11, atol=1e-12)
    if not sol.success or sol.y.shape[1] != samples:
        raise RuntimeError(f"zero-dynamics integration failed: {sol.message}")
    q = np.concatenate([sol.y[0][:, None], pq], axis=-1)
    dq = np.concatenate([sol.y[1][:, None], pdq], axis=-1)
    ddq1 = zero_dynamics_ddq1(model, q, dq, pddq)
    return t, q, dq, np.concatenate([ddq1[:, None], pddq], axis=-1)


def elevate(lay: Layout, problem: Problem, x: np.ndarray, degree: int) -> tuple[Layout, np.ndarray]:
    """The same trajectories as decision vector `x`, in the layout of a higher `degree`
    (a degree-n polynomial is one of degree m > n): a warm start for a finer parameterisation."""
    if degree < lay.degree:
        raise ValueError(f"cannot lower degree {lay.degree} to {degree}")
    new = layout(lay.formulation, degree)
    knots = np.linspace(0.0, 1.0, degree + 1)[1:-1]
    q = polynomial_motion(lay, problem, x, knots * problem.T)[0]  # (knots, K)
    joints = list(lay.polynomial_joints)
    q0, qT = np.array(problem.q_initial)[joints], np.array(problem.q_final)[joints]
    deviation = (q - (q0 + (qT - q0) * knots[:, None])).T.reshape(-1)
    return new, np.concatenate([deviation, x[len(joints) * (lay.degree - 1):]])
