"""Joint trajectories: polynomials in time (paper Eq. 7) with the boundary configurations eliminated.

q_k(t) = Σ_{i=0}^{n} α_{k,i} tⁱ with q_k(0), q_k(T) the boundary (constraint 1), leaving n − 1 free
parameters a joint: 5(n − 1) = 15 for n = 4 (paper §5). The free parameters are not the raw α (at
T = 0.5 s the optimum has α_{k,3} ≈ −150 s⁻³, far outside any box a population search could
cover) but the same polynomials' deviations from the straight line q0 → qT at the interior knots
s = t/T = 1/n, …, (n − 1)/n [rad]: a linear, invertible change of variables with physical bounds.

Formulations (config `optimiser.formulation`):
  paper  all five joints polynomial; the zero dynamics (row 1 of Eq. 3) is a grid constraint.
  exact  q2…q5 polynomial; q1(t) integrated from the zero dynamics
         q̈1 = −(Σ_{j≥2} M_1j q̈_j + (C q̇ + G)_1) / M_11 from q1(0) and a free q̇1(0),
         so row 1 holds to integrator tolerance; q1(T) = q1_final becomes an equality.
Boundaries (config `problem.boundary`): `fixed` takes q0, qT from the config; `free` adds q1(T)…q5(T)
to the decision vector and sets q0 = R qT (the swing foot's touchdown is a constraint).
The decision vector is packed and unpacked by name (`Layout`), batched over candidates. The motion
is affine in the polynomial parameters, and `motion_jacobian` carries the exact derivatives of the
`exact` formulation's RK4 rollout (forward mode).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from mjgait import boundary as bd
from mjgait import model as md
from mjgait.config import Problem
from mjgait.impact import relabel


@dataclass(frozen=True)
class Layout:
    """Names and order of the decision vector x."""

    formulation: str
    degree: int
    boundary: str
    names: tuple[str, ...]

    @property
    def polynomial_joints(self) -> tuple[int, ...]:
        """0-based joint indices given by polynomials."""
        return (0, 1, 2, 3, 4) if self.formulation == "paper" else (1, 2, 3, 4)

    @property
    def size(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        return self.names.index(name)

    @property
    def knots(self) -> slice:
        """The knot deviations of the polynomial joints, joint by joint."""
        return slice(0, len(self.polynomial_joints) * (self.degree - 1))

    @property
    def end(self) -> slice:
        """q1(T)…q5(T) of a free boundary."""
        return slice(self.index("q1(T)"), self.index("q5(T)") + 1)


def layout(formulation: str, degree: int, boundary: str = "fixed") -> Layout:
    joints = (1, 2, 3, 4, 5) if formulation == "paper" else (2, 3, 4, 5)
    names = tuple(f"q{k}(s={i}/{degree})" for k in joints for i in range(1, degree))
    if formulation == "exact":
        names += ("dq1(0)",)
    if boundary == "free":
        names += tuple(f"q{k}(T)" for k in range(1, 6))
    return Layout(formulation, degree, boundary, names)


def of_config(config) -> Layout:
    """The layout of a config's problem and optimiser."""
    opt = config.optimiser
    return layout(opt.formulation, opt.degree, config.problem.boundary)


def unpack(lay: Layout, x: np.ndarray) -> dict[str, np.ndarray]:
    """x (..., D) → {name: (...)}."""
    return {name: x[..., i] for i, name in enumerate(lay.names)}


def pack(lay: Layout, values: dict[str, np.ndarray]) -> np.ndarray:
    return np.stack([np.asarray(values[name], dtype=float) for name in lay.names], axis=-1)


def boundary_configurations(lay: Layout, problem: Problem, x: np.ndarray):
    """(q(0), q(T)) of decision vectors x, (..., 5) each: the config's, or q(0) = R q(T) free."""
    if lay.boundary == "free":
        qT = x[..., lay.end]
        return relabel(qT), qT
    shape = (*x.shape[:-1], 5)
    return (np.broadcast_to(np.array(problem.q_initial, dtype=float), shape),
            np.broadcast_to(np.array(problem.q_final, dtype=float), shape))


def straight_line(model: md.Model, lay: Layout, problem: Problem) -> np.ndarray:
    """x of the straight line q(0) → q(T), q̇1(0) = 0; a free q(T) at `boundary.guess`."""
    x = np.zeros(lay.size)
    if lay.boundary == "free":
        x[lay.end] = bd.guess(model, problem)
    return x


def coefficients(lay: Layout, problem: Problem, x: np.ndarray) -> np.ndarray:
    """α_{k,i} of q_k(t) = Σ α_{k,i} tⁱ for the polynomial joints, (..., K, n + 1)."""
    n, T = lay.degree, problem.T
    joints = list(lay.polynomial_joints)
    knots = np.linspace(0.0, 1.0, n + 1)
    deviation = x[..., lay.knots].reshape(*x.shape[:-1], len(joints), n - 1)
    q0, qT = (q[..., joints] for q in boundary_configurations(lay, problem, x))
    values = q0[..., None] + (qT - q0)[..., None] * knots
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


def zero_dynamics_coefficients(model: md.Model, pq, pdq, pddq) -> tuple[np.ndarray, ...]:
    """(k0, k1, ks, kc) with q̈1 = k0 + k1 q̇1 + ks sin q1 + kc cos q1 given q2…q5 and their rates
    (row 1 of M q̈ + C q̇ + G = 0, as in `zero_dynamics_ddq1`).

    The zero dynamics is affine in q̇1 and in (sin q1, cos q1): M and the velocity terms depend only
    on differences θi − θj (q1 adds to every θ), gravity on sin θ, and the q̇1² term is
    Σ_ij B_ij sin(θi − θj) = 0. M once and the bias at four (q1, q̇1) give the coefficients."""
    one = np.ones_like(pq[..., :1])
    M = md.mass_matrix(model, np.concatenate([0 * one, pq], -1))

    def ddq1(q1, v1):
        b = md.bias(model, np.concatenate([q1 * one, pq], -1), np.concatenate([v1 * one, pdq], -1))
        return -(np.einsum("...j,...j->...", M[..., 0, 1:], pddq) + b[..., 0]) / M[..., 0, 0]

    f0, f_pi, f_half, f_rate = ddq1(0.0, 0.0), ddq1(np.pi, 0.0), ddq1(np.pi / 2, 0.0), ddq1(0.0, 1.0)
    k0 = 0.5 * (f0 + f_pi)
    return k0, f_rate - f0, f_half - k0, 0.5 * (f0 - f_pi)


def grid(problem: Problem, nodes: int) -> np.ndarray:
    return np.linspace(0.0, problem.T, nodes)


@dataclass(frozen=True)
class Motion:
    """(q, q̇, q̈) on the times t, (..., N, 5) each, and the boundary q(T) the decision sets
    (..., 5). With derivatives, `d` holds ∂q, ∂q̇, ∂q̈ (..., N, 5, D) and ∂q(T) (..., 5, D)
    with respect to the decision vector."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    q_end: np.ndarray
    d: tuple[np.ndarray, ...] | None = None


def _affine_derivative(f, x: np.ndarray, batch_axis: int = 0) -> np.ndarray:
    """∂f/∂x (..., D) of a function affine in x (D,): f(x + e_k) − f(x), exact; f's output has
    the batch of x at `batch_axis`."""
    X = x + np.concatenate([np.zeros((1, x.size)), np.eye(x.size)])
    F = np.moveaxis(f(X), batch_axis, 0)
    return np.moveaxis(F[1:] - F[:1], 0, -1)


def _rk4(k, q1_0, v1_0, h: float):
    """Classical RK4 of q̈1 = F(j, q1, q̇1) = k0 + k1 q̇1 + ks sin q1 + kc cos q1 at fine index j,
    one step per grid interval (nodes at even j). Returns node values q1, q̇1, q̈1 (..., N) and
    the stage states (..., N − 1, 4) at which F was evaluated (for the derivatives)."""
    nodes = (k[0].shape[-1] + 1) // 2
    batch = np.broadcast_shapes(k[0].shape[:-1], np.shape(q1_0))
    q1, v1, a1 = (np.full((*batch, nodes), np.nan) for _ in range(3))
    stage = np.full((2, *batch, nodes - 1, 4), np.nan)
    if not batch:  # one rollout: plain floats are several times faster than 0-d arrays
        k0, k1, ks, kc = (c.tolist() for c in k)
        sin, cos, y, v = math.sin, math.cos, float(q1_0), float(v1_0)
    else:
        k0, k1, ks, kc = (np.moveaxis(c, -1, 0) for c in k)
        sin, cos, y, v = np.sin, np.cos, np.broadcast_to(q1_0, batch), np.broadcast_to(v1_0, batch)

    def F(j, y, v):
        return k0[j] + k1[j] * v + ks[j] * sin(y) + kc[j] * cos(y)

    q1[..., 0], v1[..., 0] = y, v
    with np.errstate(over="ignore", invalid="ignore"):
        try:
            for n in range(nodes - 1):
                j = 2 * n
                a = a1[..., n] = F(j, y, v)
                y2, v2 = y + 0.5 * h * v, v + 0.5 * h * a
                b = F(j + 1, y2, v2)
                y3, v3 = y + 0.5 * h * v2, v + 0.5 * h * b
                c = F(j + 1, y3, v3)
                y4, v4 = y + h * v3, v + h * c
                d = F(j + 2, y4, v4)
                for i, (sy, sv) in enumerate(((y, v), (y2, v2), (y3, v3), (y4, v4))):
                    stage[0][..., n, i], stage[1][..., n, i] = sy, sv
                y, v = y + h / 6 * (v + 2 * v2 + 2 * v3 + v4), v + h / 6 * (a + 2 * b + 2 * c + d)
                q1[..., n + 1], v1[..., n + 1] = y, v
            a1[..., -1] = F(2 * nodes - 2, y, v)
        except (ValueError, OverflowError):  # math.sin(inf): a diverged rollout stays NaN
            pass
    return q1, v1, a1, stage[0], stage[1]


def _rk4_tangent(dF_q1, dF_v1, dF_x, Y, V, h: float):
    """The RK4 of `_rk4` differentiated: stage slopes ∂F = dF_q1 δq1 + dF_v1 δq̇1 + dF_x, with
    dF_* at the stage states (..., N − 1, 4[, D]); (Y, V) (..., D) the initial tangents.
    Returns the node tangents of q1, q̇1 and q̈1 at the first N − 1 nodes, (..., N[−1], D)."""
    steps = dF_x.shape[-3]
    Ys, Vs, As = [Y], [V], []

    def slope(n, i, y, v):
        return dF_q1[..., n, i, None] * y + dF_v1[..., n, i, None] * v + dF_x[..., n, i, :]

    for n in range(steps):
        a = slope(n, 0, Y, V)
        y2, v2 = Y + 0.5 * h * V, V + 0.5 * h * a
        b = slope(n, 1, y2, v2)
        y3, v3 = Y + 0.5 * h * v2, V + 0.5 * h * b
        c = slope(n, 2, y3, v3)
        y4, v4 = Y + h * v3, V + h * c
        d = slope(n, 3, y4, v4)
        Y, V = Y + h / 6 * (V + 2 * v2 + 2 * v3 + v4), V + h / 6 * (a + 2 * b + 2 * c + d)
        Ys.append(Y), Vs.append(V), As.append(a)
    return np.stack(Ys, -2), np.stack(Vs, -2), np.stack(As, -2)


def _fine_indices(nodes: int) -> np.ndarray:
    """Fine-grid index of each RK4 stage, (N − 1, 4)."""
    n = 2 * np.arange(nodes - 1)[:, None]
    return n + np.array([0, 1, 1, 2])


def motion(model: md.Model, lay: Layout, problem: Problem, x: np.ndarray, nodes: int,
           derivatives: bool = False) -> Motion:
    """The motion of decision vectors x (..., D) on `nodes` uniform times.

    `exact`: q1 by classical RK4 with one step per grid interval (the polynomials are evaluated
    at the interval midpoints too). `derivatives` (one x, (D,)): also ∂/∂x, exact for the RK4."""
    x = np.asarray(x, dtype=float)
    t = grid(problem, nodes)
    q_end = boundary_configurations(lay, problem, x)[1]
    d_end = _affine_derivative(lambda X: boundary_configurations(lay, problem, X)[1], x) \
        if derivatives else None
    if lay.formulation == "paper":
        pm = polynomial_motion(lay, problem, x, t)
        d = None
        if derivatives:
            d = tuple(_affine_derivative(lambda X: polynomial_motion(lay, problem, X, t), x, 1))
            d += (d_end,)
        return Motion(t, *pm, q_end, d)
    fine = grid(problem, 2 * nodes - 1)
    pm = polynomial_motion(lay, problem, x, fine)  # (3, ..., 2N−1, 4)
    h = problem.T / (nodes - 1)
    k = zero_dynamics_coefficients(model, *pm)
    q1_0 = boundary_configurations(lay, problem, x)[0][..., 0]
    rollout = _rk4(k, q1_0, x[..., lay.index("dq1(0)")], h)
    node = slice(0, None, 2)
    q, dq, ddq = (np.concatenate([r[..., None], p[..., node, :]], axis=-1)
                  for r, p in zip(rollout[:3], pm))
    if not derivatives:
        return Motion(t, q, dq, ddq, q_end)
    d = _exact_derivatives(model, lay, problem, x, pm, rollout, h)
    return Motion(t, q, dq, ddq, q_end, d + (d_end,))


def _exact_derivatives(model, lay, problem, x, pm, rollout, h):
    """∂q, ∂q̇, ∂q̈ (N, 5, D) of one `exact` motion: the polynomial joints are affine in x; q1
    follows the RK4 tangent, the zero dynamics differentiated at every stage state (and the last
    node) by the implicit function theorem, ∂q̈1 = −∂f_1 / M_11 with f = M q̈ + C q̇ + G."""
    q1, v1, a1, sq, sv = rollout
    nodes = q1.shape[-1]
    fine = grid(problem, 2 * nodes - 1)
    dp = _affine_derivative(lambda X: polynomial_motion(lay, problem, X, fine), x, 1)  # (3, 2N−1, 4, D)
    idx = np.append(_fine_indices(nodes).reshape(-1), 2 * nodes - 2)
    at = [np.append(sq.reshape(-1), q1[-1]), np.append(sv.reshape(-1), v1[-1])]
    coef = zero_dynamics_coefficients(model, *(p[idx] for p in pm))
    at.append(coef[0] + coef[1] * at[1] + coef[2] * np.sin(at[0]) + coef[3] * np.cos(at[0]))
    state = [np.concatenate([a[:, None], p[idx]], axis=-1) for a, p in zip(at, pm)]
    M11 = md.mass_matrix(model, state[0])[:, 0, 0, None]
    rows = [f[:, 0, :] / -M11 for f in md.inverse_dynamics_jacobians(model, *state)]
    dF_x = sum(np.einsum("pk,pkd->pd", r[:, 1:], dp[i][idx]) for i, r in enumerate(rows))
    dF_q1, dF_v1 = rows[0][:, 0], rows[1][:, 0]
    split = lambda a: a[:-1].reshape(nodes - 1, 4, *a.shape[1:])  # noqa: E731
    Y0 = _affine_derivative(lambda X: boundary_configurations(lay, problem, X)[0][..., 0], x)
    V0 = np.eye(lay.size)[lay.index("dq1(0)")]
    Y, V, A = _rk4_tangent(split(dF_q1), split(dF_v1), split(dF_x), Y0, V0, h)
    A = np.concatenate([A, (dF_q1[-1] * Y[-1] + dF_v1[-1] * V[-1] + dF_x[-1])[None]])
    node = slice(0, None, 2)
    return tuple(np.concatenate([r[:, None, :], p[node]], axis=1) for r, p in zip((Y, V, A), dp))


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

    start = [boundary_configurations(lay, problem, x)[0][0], x[lay.index("dq1(0)")]]
    sol = solve_ivp(rhs, (0.0, problem.T), start, method="DOP853",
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
    new = layout(lay.formulation, degree, lay.boundary)
    knots = np.linspace(0.0, 1.0, degree + 1)[1:-1]
    q = polynomial_motion(lay, problem, x, knots * problem.T)[0]  # (knots, K)
    joints = list(lay.polynomial_joints)
    q0, qT = (q[joints] for q in boundary_configurations(lay, problem, x))
    deviation = (q - (q0 + (qT - q0) * knots[:, None])).T.reshape(-1)
    return new, np.concatenate([deviation, x[lay.knots.stop:]])
