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
to the decision vector and sets q0 = R qT (the swing foot's touchdown is a constraint);
`transition` takes q0, qT and q̇1(0) from the config (one gait's start, another's end: transition.py),
so its decision vector is the knots alone, and its boundary rates are equalities (constraints.py);
`chained` (a step of a multi-step transition, multistep.py; not a config boundary) adds q̇1(0),
q1(0)…q5(0) and q1(T)…q5(T) to the knots, the steps being joined by multistep.py's equalities.
The decision vector is packed and unpacked by name (`Layout`), batched over candidates. The motion
is affine in the polynomial parameters, and `motion_jacobian` carries the exact derivatives of the
`exact` formulation's RK4 rollout (forward mode).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from mjgait.physics import boundary as bd
from mjgait.physics import model as md
from mjgait.config import Problem
from mjgait.physics.impact import relabel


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
    def start(self) -> slice:
        """q1(0)…q5(0) of a chained boundary."""
        return slice(self.index("q1(0)"), self.index("q5(0)") + 1)

    @property
    def end(self) -> slice:
        """q1(T)…q5(T) of a free or chained boundary."""
        return slice(self.index("q1(T)"), self.index("q5(T)") + 1)


def layout(formulation: str, degree: int, boundary: str = "fixed") -> Layout:
    joints = (1, 2, 3, 4, 5) if formulation == "paper" else (2, 3, 4, 5)
    names = tuple(f"q{k}(s={i}/{degree})" for k in joints for i in range(1, degree))
    if formulation == "exact" and boundary != "transition":
        names += ("dq1(0)",)
    if boundary == "chained":
        names += tuple(f"q{k}(0)" for k in range(1, 6))
    if boundary in ("free", "chained"):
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
    """(q(0), q(T)) of decision vectors x, (..., 5) each: the config's (fixed, transition),
    q(0) = R q(T) free, or both decided (chained)."""
    if lay.boundary == "free":
        qT = x[..., lay.end]
        return relabel(qT), qT
    if lay.boundary == "chained":
        return x[..., lay.start], x[..., lay.end]
    shape = (*x.shape[:-1], 5)
    return (np.broadcast_to(np.array(problem.q_initial, dtype=float), shape),
            np.broadcast_to(np.array(problem.q_final, dtype=float), shape))


def straight_line(model: md.Model, lay: Layout, problem: Problem) -> np.ndarray:
    """x of the straight line q(0) → q(T) (no knot deviations), a free q(T) at `boundary.guess`,
    and an `exact` q̇1(0) at the line's rate (q1(T) − q1(0))/T: started at rest, the stance leg
    of `tall-biped` fell back and level 2 from it ended infeasible (J 473.26 from the line's
    rate; benchmarks/seeds.py, docs/decisions.md)."""
    x = np.zeros(lay.size)
    if lay.boundary == "free":
        x[lay.end] = bd.guess(model, problem)
    if "dq1(0)" in lay.names:
        q0, qT = boundary_configurations(lay, problem, x)
        x[lay.index("dq1(0)")] = (qT[0] - q0[0]) / problem.T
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
    beta = values @ _knot_inverse(n)  # q(s) = Σ β_i sⁱ
    return beta / T ** np.arange(n + 1)


@functools.lru_cache(maxsize=16)
def _knot_inverse(degree: int) -> np.ndarray:
    """V⁻ᵀ of the Vandermonde matrix V of the knots s = i/n (constant a degree). Read-only."""
    knots = np.linspace(0.0, 1.0, degree + 1)
    out = np.linalg.inv(np.vander(knots, increasing=True)).T
    out.setflags(write=False)
    return out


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


@functools.lru_cache(maxsize=64)
def _grid_basis(degree: int, T: float, nodes: int) -> np.ndarray:
    """`basis` on `nodes` uniform times over [0, T] (constant for a motion's grid). Read-only."""
    out = basis(degree, np.linspace(0.0, T, nodes))
    out.setflags(write=False)
    return out


def _grid_motion(lay: Layout, problem: Problem, x: np.ndarray, nodes: int) -> np.ndarray:
    """`polynomial_motion` on `grid(problem, nodes)`, its basis cached."""
    alpha = coefficients(lay, problem, x)
    return np.einsum("dti,...ki->d...tk", _grid_basis(lay.degree, problem.T, nodes), alpha)


def zero_dynamics_ddq1(model: md.Model, q, dq, ddq_rest) -> np.ndarray:
    """q̈1 with row 1 of M q̈ + C q̇ + G = 0, given q̈2…q̈5 (the passive ankle)."""
    M = md.mass_matrix(model, q)
    b = md.bias(model, q, dq)
    return -(np.einsum("...j,...j->...", M[..., 0, 1:], ddq_rest) + b[..., 0]) / M[..., 0, 0]


def zero_dynamics_coefficients(model: md.Model, pq, pdq, pddq) -> tuple[np.ndarray, ...]:
    """k = (n0, n1, s0, s1, s2, c0, c1, c2, ds, dc) of the zero dynamics given q2…q5 and their
    rates (row 1 of M q̈ + C q̇ + G = 0, as in `zero_dynamics_ddq1`), in `ankle_acceleration`'s
    form: q̈1 = N(q1, q̇1) / D(q1).

    The chain's part (the model at r = 0) is affine in q̇1 and in (sin q1, cos q1): its M and
    velocity terms depend only on differences θi − θj (q1 adds to every θ), gravity on sin θ, and
    the q̇1² term is Σ_ij B_ij sin(θi − θj) = 0; M once and the bias at four (q1, q̇1) give it,
    N_c = M_c,11 (k0 + k1 q̇1 + ks sin q1 + kc cos q1). The rolling foot adds (model.py)
    r (q̈1 c_w,1 + F_x) to row 1, with θ_j = q1 + φ_j: D = M_c,11 + m r² + 2r (α cos q1 − β sin q1)
    and N = N_c + r [sin q1 (Q + α₂ + 2α₁ q̇1 + α q̇1²) + cos q1 (β₂ − P + 2β₁ q̇1 + β q̇1²)],
    (α, β)ₙ = Σ_j w_j φ̇_jⁿ (cos, sin) φ_j, (P, Q) = Σ_j w_j φ̈_j (cos, sin) φ_j; all / D's constant."""
    chain = dataclasses.replace(model, foot_radius=0.0)
    one = np.ones_like(pq[..., :1])
    M = md.mass_matrix(chain, np.concatenate([0 * one, pq], -1))

    def ddq1(q1, v1):
        b = md.bias(chain, np.concatenate([q1 * one, pq], -1), np.concatenate([v1 * one, pdq], -1))
        return -(np.einsum("...j,...j->...", M[..., 0, 1:], pddq) + b[..., 0]) / M[..., 0, 0]

    f0, f_pi, f_half, f_rate = ddq1(0.0, 0.0), ddq1(np.pi, 0.0), ddq1(np.pi / 2, 0.0), ddq1(0.0, 1.0)
    k0 = 0.5 * (f0 + f_pi)
    k = (k0, f_rate - f0, f_half - k0, 0.5 * (f0 - f_pi))
    r, w = model.foot_radius, model.w
    phi, dphi, ddphi = (md.A[:, 1:] @ p[..., None] for p in (pq, pdq, pddq))  # (..., 5, 1)
    cos, sin = np.cos(phi[..., 0]), np.sin(phi[..., 0])

    def sums(rate):
        return (w * rate * cos).sum(-1), (w * rate * sin).sum(-1)

    (a, b), (a1, b1), (a2, b2) = (sums(dphi[..., 0] ** n) for n in (0, 1, 2))
    P, Q = sums(ddphi[..., 0])
    m11 = M[..., 0, 0]
    d0 = m11 + model.total_mass * r * r
    n0, n1, s0, c0 = (m11 * c for c in k)
    return tuple(c / d0 for c in (n0, n1, s0 + r * (Q + a2), 2 * r * a1, r * a, c0 + r * (b2 - P),
                                  2 * r * b1, r * b, -2 * r * b, 2 * r * a))


def ankle_acceleration(k, sin_q1, cos_q1, dq1):
    """q̈1 = (n0 + n1 q̇1 + (s0 + s1 q̇1 + s2 q̇1²) sin q1 + (c0 + c1 q̇1 + c2 q̇1²) cos q1)
    / (1 + ds sin q1 + dc cos q1), k as `zero_dynamics_coefficients` gives (arrays or floats)."""
    n0, n1, s0, s1, s2, c0, c1, c2, ds, dc = k
    v = dq1
    return ((n0 + n1 * v + (s0 + (s1 + s2 * v) * v) * sin_q1 + (c0 + (c1 + c2 * v) * v) * cos_q1)
            / (1.0 + ds * sin_q1 + dc * cos_q1))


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
    """Classical RK4 of q̈1 = F(j, q1, q̇1) (`ankle_acceleration` of the coefficients k at fine
    index j), one step per grid interval (nodes at even j). Returns node values q1, q̇1, q̈1
    (..., N) and the stage states (..., N − 1, 4) at which F was evaluated (for the derivatives)."""
    nodes = (k[0].shape[-1] + 1) // 2
    batch = np.broadcast_shapes(k[0].shape[:-1], np.shape(q1_0))
    if math.prod(batch) == 1:  # one rollout: plain floats are several times faster than arrays
        out = _rk4_one([c.reshape(-1).tolist() for c in k], float(np.reshape(q1_0, -1)[0]),
                       float(np.reshape(v1_0, -1)[0]), h, nodes)
        return tuple(np.array(o).reshape(*batch, *np.shape(o)) for o in out)
    q1, v1, a1 = (np.full((*batch, nodes), np.nan) for _ in range(3))
    stage = np.full((2, *batch, nodes - 1, 4), np.nan)
    kj = [np.moveaxis(c, -1, 0) for c in k]
    y, v = np.broadcast_to(q1_0, batch), np.broadcast_to(v1_0, batch)

    def F(j, y, v):
        return ankle_acceleration([c[j] for c in kj], np.sin(y), np.cos(y), v)

    q1[..., 0], v1[..., 0] = y, v
    with np.errstate(over="ignore", invalid="ignore"):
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
    return q1, v1, a1, stage[0], stage[1]


def _rk4_one(k, y: float, v: float, h: float, nodes: int):
    """`_rk4` of one rollout in plain floats, as lists; a diverged rollout's rest is NaN."""
    kj = list(zip(*k))  # the coefficients at each fine index
    sin, cos, half, sixth, F = math.sin, math.cos, 0.5 * h, h / 6, ankle_acceleration
    q1, v1, a1, sy, sv = [y], [v], [], [], []
    try:
        for n in range(nodes - 1):
            j = 2 * n
            a = F(kj[j], sin(y), cos(y), v)
            y2, v2 = y + half * v, v + half * a
            b = F(kj[j + 1], sin(y2), cos(y2), v2)
            y3, v3 = y + half * v2, v + half * b
            c = F(kj[j + 1], sin(y3), cos(y3), v3)
            y4, v4 = y + h * v3, v + h * c
            d = F(kj[j + 2], sin(y4), cos(y4), v4)
            a1.append(a), sy.append((y, y2, y3, y4)), sv.append((v, v2, v3, v4))
            y, v = y + sixth * (v + 2 * v2 + 2 * v3 + v4), v + sixth * (a + 2 * b + 2 * c + d)
            q1.append(y), v1.append(v)
        a1.append(F(kj[2 * nodes - 2], sin(y), cos(y), v))
    except (ValueError, OverflowError, ZeroDivisionError):  # math.sin(inf): a diverged rollout
        pass
    nan4 = (math.nan,) * 4
    pad = lambda rows, n, fill: rows + [fill] * (n - len(rows))  # noqa: E731
    return (pad(q1, nodes, math.nan), pad(v1, nodes, math.nan), pad(a1, nodes, math.nan),
            pad(sy, nodes - 1, nan4), pad(sv, nodes - 1, nan4))


def _rk4_tangent(dF_q1, dF_v1, dF_x, Y, V, h: float):
    """The RK4 of `_rk4` differentiated, for one rollout: stage slopes
    ∂F = dF_q1 δq1 + dF_v1 δq̇1 + dF_x, with dF_q1, dF_v1 (N − 1, 4) and dF_x (N − 1, 4, D) at
    the stage states; (Y, V) (D,) the initial tangents. Returns the node tangents of q1, q̇1
    (N, D) and of q̈1 at the first N − 1 nodes (N − 1, D).

    A step is linear in (δq1, δq̇1) and the four dF_x rows: its coefficients, 6 a stage, are
    found for all steps at once, leaving the recursion s_{n+1} = Φ_n s_n + Γ_n dF_x[n] on
    s = (δq1, δq̇1) (2, D)."""
    p, r = dF_q1[..., None], dF_v1[..., None]  # (N − 1, 4, 1)
    basis = np.eye(6)  # coefficients on (δq1, δq̇1, dF_x[n, 0…3])
    y, v = basis[0], basis[1]
    a = p[:, 0] * y + r[:, 0] * v + basis[2]
    y2, v2 = y + 0.5 * h * v, v + 0.5 * h * a
    b = p[:, 1] * y2 + r[:, 1] * v2 + basis[3]
    y3, v3 = y + 0.5 * h * v2, v + 0.5 * h * b
    c = p[:, 2] * y3 + r[:, 2] * v3 + basis[4]
    y4, v4 = y + h * v3, v + h * c
    d = p[:, 3] * y4 + r[:, 3] * v4 + basis[5]
    step = np.stack([y + h / 6 * (v + 2 * v2 + 2 * v3 + v4),
                     v + h / 6 * (a + 2 * b + 2 * c + d)], axis=1)  # (N − 1, 2, 6)
    phi, forced = step[..., :2], np.einsum("nsk,nkd->nsd", step[..., 2:], dF_x)
    s = np.empty((len(step) + 1, 2, Y.size))
    s[0] = Y, V
    for n in range(len(step)):
        s[n + 1] = phi[n] @ s[n] + forced[n]
    A = dF_q1[:, :1] * s[:-1, 0] + dF_v1[:, :1] * s[:-1, 1] + dF_x[:, 0]
    return s[:, 0], s[:, 1], A


def initial_ankle_rate(lay: Layout, problem: Problem, x: np.ndarray) -> np.ndarray:
    """q̇1(0) of `exact` decision vectors (...): a decision variable, or a transition's given."""
    if lay.boundary == "transition":
        return np.full(x.shape[:-1], problem.dq_initial[0])
    return x[..., lay.index("dq1(0)")]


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
    if lay.formulation == "paper":
        pm = _grid_motion(lay, problem, x, nodes)
        d = None
        if derivatives:
            dp, _, d_end = _linear_jacobians(lay, problem, nodes)
            d = (*dp, d_end)
        return Motion(t, *pm, q_end, d)
    pm = _grid_motion(lay, problem, x, 2 * nodes - 1)  # (3, ..., 2N−1, 4)
    h = problem.T / (nodes - 1)
    k = zero_dynamics_coefficients(model, *pm)
    q1_0 = boundary_configurations(lay, problem, x)[0][..., 0]
    rollout = _rk4(k, q1_0, initial_ankle_rate(lay, problem, x), h)
    node = slice(0, None, 2)
    q, dq, ddq = (np.concatenate([r[..., None], p[..., node, :]], axis=-1)
                  for r, p in zip(rollout[:3], pm))
    if not derivatives:
        return Motion(t, q, dq, ddq, q_end)
    d = _exact_derivatives(model, lay, problem, pm, k, rollout, h)
    return Motion(t, q, dq, ddq, q_end, d + (_linear_jacobians(lay, problem, nodes)[2],))


@functools.lru_cache(maxsize=64)
def _linear_jacobians(lay: Layout, problem: Problem, samples: int):
    """The parts of the motion that are affine in x, differentiated once for a layout, a problem
    and `samples` uniform times (they do not depend on x): ∂(q, q̇, q̈) of the polynomial joints
    (3, samples, K, D), ∂q(0) and ∂q(T) (5, D) each. Read-only."""
    zero = np.zeros(lay.size)
    t = grid(problem, samples)
    out = (_affine_derivative(lambda X: polynomial_motion(lay, problem, X, t), zero, 1),
           *(_affine_derivative(lambda X: boundary_configurations(lay, problem, X)[i], zero)
             for i in (0, 1)))
    for a in out:
        a.setflags(write=False)
    return out


def _exact_derivatives(model, lay, problem, pm, k, rollout, h):
    """∂q, ∂q̇, ∂q̈ (N, 5, D) of one `exact` motion: the polynomial joints are affine in x; q1
    follows the RK4 tangent, the zero dynamics differentiated at every stage state (and the last
    node) by the implicit function theorem, ∂q̈1 = −∂f_1 / M_11 with f = M q̈ + C q̇ + G; `k` are
    the rollout's zero-dynamics coefficients on the fine grid."""
    q1, v1, a1, sq, sv = rollout
    nodes = q1.shape[-1]
    dp, d_start, _ = _linear_jacobians(lay, problem, 2 * nodes - 1)  # (3, 2N−1, 4, D)
    idx = np.append(_fine_indices(nodes).reshape(-1), 2 * nodes - 2)
    at = [np.append(sq.reshape(-1), q1[-1]), np.append(sv.reshape(-1), v1[-1])]
    at.append(ankle_acceleration([c[idx] for c in k], np.sin(at[0]), np.cos(at[0]), at[1]))
    state = [np.concatenate([a[:, None], p[idx]], axis=-1) for a, p in zip(at, pm)]
    jac = md.inverse_dynamics_jacobians(model, *state)  # the last, ∂f/∂q̈, is M
    rows = [f[:, 0, :] / -jac[2][:, :1, 0] for f in jac]
    dF_x = sum(np.einsum("pk,pkd->pd", r[:, 1:], dp[i][idx]) for i, r in enumerate(rows))
    dF_q1, dF_v1 = rows[0][:, 0], rows[1][:, 0]
    split = lambda a: a[:-1].reshape(nodes - 1, 4, *a.shape[1:])  # noqa: E731
    Y0 = d_start[0]
    V0 = (np.zeros(lay.size) if lay.boundary == "transition"
          else np.eye(lay.size)[lay.index("dq1(0)")])
    Y, V, A = _rk4_tangent(split(dF_q1), split(dF_v1), split(dF_x), Y0, V0, h)
    A = np.concatenate([A, (dF_q1[-1] * Y[-1] + dF_v1[-1] * V[-1] + dF_x[-1])[None]])
    node = slice(0, None, 2)
    return tuple(np.concatenate([r[:, None, :], p[node]], axis=1) for r, p in zip((Y, V, A), dp))


def dense_motion(model: md.Model, lay: Layout, problem: Problem, x: np.ndarray, samples: int):
    """(t, q, q̇, q̈) of one decision vector on `samples` uniform times, the gait that is saved
    and validated: `motion` on that fine grid (`exact`: RK4 steps of T/(samples − 1), within
    1e-10 rad of an adaptive DOP853 at rtol 1e-11 for 1001 samples; tests/test_model.py)."""
    m = motion(model, lay, problem, np.asarray(x, dtype=float), samples)
    return m.t, m.q, m.dq, m.ddq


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
