"""The paper's constraints 1–8 and the cost, as named pure functions on a sampled motion.

Every inequality returns a margin g in physical units, satisfied when g ≥ 0; every equality a
residual h = 0. Arrays are batched: motion arrays (..., N, 5) on uniform times over [0, T].
  1 configuration   q(0), q(T) (eliminated for polynomial joints; q1(T) for `exact`)   rad
    touchdown       free, chained boundary: swing foot at (L, 0) at t = T              m
  2 knees           0 ≤ q2, q5 ≤ knee_max (Eq. 9; the paper's q4 is a typo for q5)    rad
  3 clearance       y_swing ≥ c·4s(1 − s), s = t/T (Eq. 10 with a margin)              m
  4 torques         |τ| ≤ τmax (Eq. 11)                                                 N·m
    torque–speed    (robot.actuators with no_load_speed) τ within the motor's line at its
                    joint's speed, model.torque_limits: τ ≤ τmax (1 − q̇/ω0), τ ≥ −τmax (1 + q̇/ω0) N·m
  5 rates           |q̇| ≤ q̇max (Eq. 12)                                                 rad/s
  6 friction        |Fx| ≤ μ' Fy, hence Fy > 0 (Eq. 13), μ' = μ(1 − margin)             N
    start friction  (optional, a transition step's) μ' = μ(1 − start_friction_margin) over
                    the step's first START_WINDOW, just after its heel strike               N
  7 zero dynamics   row 1 of Eq. 3: |residual| ≤ tol (`paper`; ≡ 0 for `exact`)         N·m
  8 impact          q̇(0) = R Δ(q(T)) q̇(T) (Eq. 26, in extended coordinates)            rad/s
    boundary rates  `transition` instead of 8: q̇(0) = dq_initial (the polynomial joints;
                    q̇1(0) is set), q̇(T) = dq_final (all five)                            rad/s
                    `chained`: neither; multistep.py joins the steps (8 across them)
  + impulse cone    heel-strike impulse inside the cone                                 N·s
  + lift-off        the old stance foot leaves the ground upward                        m/s
  + touchdown velocity (optional) |ẋ_swing(T)| ≤ vx_max, vy_min ≤ ẏ_swing(T) ≤ vy_max    m/s
  + trunk (optional) |θ3| ≤ trunk_lean_max: a free boundary can otherwise hang the trunk
                    below the hip as a pendulum (J 956 < J* = 1033 at L = 0.5 m, 1 m/s)  rad
  + step clearance (optional, problem.robust) y_swing ≥ h·w(x_swing): over a blind step up of
                    h whose edge is anywhere in [0, edge·L] ahead of the stance foot, w the
                    window 1 there, 0 beyond ramps of STEP_RAMP·L (smoothstep)             m
`problem.constraints_off` leaves out any of constraints 2–6, the impulse cone and the lift-off
(a peer's problem that lacks them), and their entries of the dense report.
Cost J = ∫₀ᵀ ‖τ‖² dt (Eq. 27), τ from rows 2–5 of Eq. 3 (with the drives' armature and friction,
model.py), Simpson's rule.
With the motion's derivatives (`trajectory.Motion.d`) every value comes with its exact Jacobian
with respect to the decision vector, by the chain rule through model.py's closed forms.
Feasibility is judged per constraint in its own unit (`TOLERANCE`, `report`). On the dense gait
the zero-dynamics residual is bounded by `zero_dynamics_tol` for `paper` and by EXACT_RESIDUAL
for `exact` (`residual_bound`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.config import Problem
from mjgait.design.trajectory import Motion

# Violation that still counts as met, in each grid constraint's own unit; each one's reason:
# docs/optimiser.md#feasibility (tests/test_constraints.py holds the two to each other).
TOLERANCE = {"configuration": 1e-3, "touchdown": 1e-3, "knees": 1e-3, "clearance": 1e-3,
             "torques": 0.1, "rates": 0.01, "friction": 1.0, "zero_dynamics": 0.01,
             "impact_invariance": 1e-3, "impulse_cone": 0.01, "lift_off": 1e-3,
             "touchdown_velocity": 1e-3, "trunk": 1e-3, "stance_load": 1.0, "boundary_rates": 1e-3,
             "step_clearance": 1e-3, "start_friction": 1.0, "torque_speed": 0.1}
_SWING = md.POINTS.index("swing_foot")
STEP_RAMP = 0.1  # of the step length: the step clearance window's ramps
START_WINDOW = 0.05  # of the step: its start, where MuJoCo's soft impact leaves the foot sliding
#                      (measured on rabbit-free's schedule: the first step of 1.0 → 1.4 m/s,
#                      designed at 0.65 μ there, slid at μ for 8 ms after the impact, 0.22 mm;
#                      at 0.4 μ still for 5 ms; at 0.2 μ, transitions.start_friction_margin 0.8,
#                      it walked at 0.32 μ: docs/library.md#the-schedule-walked)
EXACT_RESIDUAL = 0.05  # N·m: an `exact` gait's dense residual (integration and differencing error)
#                        is 0.0005–0.0069 on good gaits (measured: the default's 0.0037, library,
#                        transition and chained gaits, tall-biped, rabbit-hardware); the default
#                        gait's samples on a robot with a 1 % heavier trunk give 0.116, 5 %: 0.58


@dataclass(frozen=True)
class Evaluation:
    """Cost, margins and residuals of a batch of motions (each array (..., m)); with the
    motion's derivatives also `dJ` (..., D) and `jacobians` {name: (m, D)}."""

    J: np.ndarray
    inequalities: dict[str, np.ndarray]
    equalities: dict[str, np.ndarray]
    residual: np.ndarray  # (..., N) zero-dynamics residual [N·m]
    tau: np.ndarray  # (..., N, 4)
    hit: im.Impact  # the heel strike at T
    dJ: np.ndarray | None = None
    jacobians: dict[str, np.ndarray] | None = None
    gauss_newton: np.ndarray | None = None  # (D, D): 2 Σ_n w_n ∂τ_nᵀ ∂τ_n, J's Gauss–Newton Hessian


def _flat(a: np.ndarray, lead: int) -> np.ndarray:
    """Merge the last `lead` constraint axes of a margin (or of its Jacobian, D last)."""
    return a.reshape(*a.shape[:a.ndim - lead], -1)


def knees(problem: Problem, q) -> np.ndarray:
    """0 ≤ k ≤ kmax as one smooth margin k (kmax − k)/kmax (≈ the distance to the nearer bound
    there), flattened."""
    k = q[..., [1, 4]]
    return _flat(k * (problem.knee_max - k) / problem.knee_max, 2)


def clearance(model: md.Model, problem: Problem, t, q) -> np.ndarray:
    s = t[1:-1] / problem.T
    height = md.swing_height(model, q[..., 1:-1, :])
    return height - problem.clearance * 4 * s * (1 - s)


def _window(problem: Problem, x):
    """(w, dw/dx) of the step clearance window at the swing foot's x (module docstring)."""
    L, edge = problem.step_length, problem.robust.edge * problem.step_length
    r = STEP_RAMP * L
    rise, fall = np.clip((x + r) / r, 0, 1), np.clip((edge + r - x) / r, 0, 1)
    S, dS = (lambda u: u * u * (3 - 2 * u)), (lambda u: 6 * u * (1 - u))  # dS = 0 where clipped
    return S(rise) * S(fall), (dS(rise) * S(fall) - S(rise) * dS(fall)) / r


def step_clearance(model: md.Model, problem: Problem, q) -> np.ndarray:
    """y_swing − h·w(x_swing) at the inner nodes (module docstring)."""
    foot = md.points(model, q[..., 1:-1, :])[..., _SWING, :]
    return foot[..., 1] - problem.robust.step_up * _window(problem, foot[..., 0])[0]


def two_sided(value, bound) -> np.ndarray:
    """|value| ≤ bound as one smooth margin (bound² − value²)/(2 bound) (≈ bound − |value| near
    the bound), flattened."""
    return _flat((bound**2 - value**2) / (2 * bound), 2)


def has_torque_speed(model: md.Model) -> bool:
    """Whether the drives have a torque–speed line."""
    return bool(np.isfinite(model.no_load_speed).any())


def torque_speed(model: md.Model, problem: Problem, tau, dq) -> np.ndarray:
    """τmax (1 − q̇/ω0) − τ and τ + τmax (1 + q̇/ω0) at each node and joint, flattened: with
    |τ| ≤ τmax, model.torque_limits (linear in τ and q̇)."""
    speed = dq[..., 1:] / model.no_load_speed[1:]
    tau_max = problem.tau_max
    return _flat(np.concatenate([tau_max * (1 - speed) - tau, tau + tau_max * (1 + speed)], -1), 2)


def _cone(mu: float, F) -> np.ndarray:
    """|Fx| ≤ μ Fy at each node of F (..., N, 2), as the margins μ Fy ∓ Fx (..., 2N)."""
    mu_Fy = mu * F[..., 1]
    return np.concatenate([mu_Fy - F[..., 0], mu_Fy + F[..., 0]], axis=-1)


def _ratio_peak(F) -> float:
    """max |Fx| / Fy over the nodes of F (N, 2); inf where the foot is not pressed."""
    return (np.abs(F[:, 0]) / F[:, 1]).max() if F[:, 1].min() > 0 else np.inf


def friction(problem: Problem, F) -> np.ndarray:
    return _cone(problem.mu_opt, F)


def start_nodes(n: int) -> int:
    """How many of n uniform nodes over [0, T] lie in the step's first START_WINDOW."""
    return int(START_WINDOW * (n - 1)) + 1


def start_friction(problem: Problem, F) -> np.ndarray:
    """Constraint 6 at the nodes of the step's first START_WINDOW, the cone
    μ(1 − start_friction_margin)."""
    return _cone(problem.mu_start, F[..., :start_nodes(F.shape[-2]), :])


def impulse_cone(problem: Problem, impulse) -> np.ndarray:
    """The heel-strike impulse inside the optimiser's friction cone."""
    mu_Fy = problem.mu_opt * impulse[..., 1]
    return np.stack([mu_Fy - impulse[..., 0], mu_Fy + impulse[..., 0]], axis=-1)


def touchdown_velocity(problem: Problem, v) -> np.ndarray:
    """Margins of the optional bounds on the swing foot's velocity v (..., 2) at t = T."""
    parts = []
    if problem.touchdown_vx_max is not None:
        parts += [problem.touchdown_vx_max - v[..., 0], problem.touchdown_vx_max + v[..., 0]]
    if problem.touchdown_vy_min is not None:
        parts.append(v[..., 1] - problem.touchdown_vy_min)
    if problem.touchdown_vy_max is not None:
        parts.append(problem.touchdown_vy_max - v[..., 1])
    return np.stack(parts, axis=-1)


def _start_joints(formulation: str) -> list[int]:
    """The joints whose q̇(0) a transition's equality sets: q̇1(0) of `exact` is given."""
    return [0, 1, 2, 3, 4] if formulation == "paper" else [1, 2, 3, 4]


def boundary_rates(problem: Problem, formulation: str, dq) -> np.ndarray:
    """A transition's q̇(0) − dq_initial (its polynomial joints) and q̇(T) − dq_final [rad/s]."""
    start = _start_joints(formulation)
    return np.concatenate([dq[..., 0, start] - np.array(problem.dq_initial)[start],
                           dq[..., -1, :] - np.array(problem.dq_final)], axis=-1)


def has_touchdown_bound(problem: Problem) -> bool:
    return any(b is not None for b in (problem.touchdown_vx_max, problem.touchdown_vy_min,
                                       problem.touchdown_vy_max))


def simpson_weights(t: np.ndarray) -> np.ndarray:
    """Composite Simpson weights (N,) on the uniform grid t, Cartwright's correction on the last
    interval for an even N (scipy.integrate.simpson's rule; tested against it): ∫f = w · f."""
    n = len(t)
    h = (t[-1] - t[0]) / (n - 1)
    odd = n if n % 2 else n - 1
    w = np.zeros(n)
    w[:odd:2], w[1:odd:2] = 2.0, 4.0
    w[0] -= 1.0
    w[odd - 1] -= 1.0
    w *= h / 3
    if n % 2 == 0:
        w[-3:] += np.array([-1.0, 8.0, 5.0]) * h / 12
    return w


def cost(t, tau) -> np.ndarray:
    """J = ∫ ‖τ‖² dt [N²·m²·s] (Simpson)."""
    return np.sum(tau**2, axis=-1) @ simpson_weights(np.asarray(t))


def _linear(f, *tangents):
    """Jacobian of a margin f that is affine in its arguments: f(tangents) − f(0), D moved
    through as a batch axis (f must accept a leading D axis)."""
    moved = [np.moveaxis(d, -1, 0) for d in tangents]
    zero = [np.zeros_like(d[:1]) for d in moved]
    return np.moveaxis(f(*moved) - f(*zero), 0, -1)


def evaluate(model: md.Model, problem: Problem, formulation: str, m: Motion) -> Evaluation:
    """All constraints and the cost of a (batched) motion; with `m.d` (one motion) also their
    exact Jacobians."""
    q, dq, ddq, t = m.q, m.dq, m.ddq, m.t
    generalised = md.inverse_dynamics(model, q, dq, ddq)
    residual, tau = generalised[..., 0], generalised[..., 1:]
    F = md.ground_reaction(model, q, dq, ddq)
    hit = im.heel_strike(model, q[..., -1, :], dq[..., -1, :])
    swing = md.swing_foot(model, q[..., -1, :], dq[..., -1, :])
    rows = {
        "knees": lambda: knees(problem, q),
        "clearance": lambda: clearance(model, problem, t, q),
        "torques": lambda: two_sided(tau, problem.tau_max),
        "rates": lambda: two_sided(dq, problem.dq_max),
        "friction": lambda: friction(problem, F),
        "impulse_cone": lambda: impulse_cone(problem, hit.impulse),
        "lift_off": lambda: hit.lift_velocity[..., 1:],
    }
    inequalities = {k: row() for k, row in rows.items() if k not in problem.constraints_off}
    if has_touchdown_bound(problem):
        inequalities["touchdown_velocity"] = touchdown_velocity(problem, swing[1])
    if has_torque_speed(model):
        inequalities["torque_speed"] = torque_speed(model, problem, tau, dq)
    if problem.trunk_lean_max is not None:
        inequalities["trunk"] = two_sided(md.theta(q)[..., 2:3], problem.trunk_lean_max)
    if problem.stance_load_min > 0:
        inequalities["stance_load"] = F[..., 1] - problem.stance_load_min
    if problem.robust is not None:
        inequalities["step_clearance"] = step_clearance(model, problem, q)
    if problem.start_friction_margin is not None:
        inequalities["start_friction"] = start_friction(problem, F)
    if problem.boundary == "transition":
        equalities = {"boundary_rates": boundary_rates(problem, formulation, dq)}
    elif problem.boundary == "chained":
        equalities = {}
    else:
        equalities = {"impact_invariance": dq[..., 0, :] - hit.dq_relabelled}
    if formulation == "paper":
        inequalities["zero_dynamics"] = two_sided(residual[..., None], problem.zero_dynamics_tol)
    else:
        equalities["configuration"] = q[..., -1, :1] - m.q_end[..., :1]
    if problem.boundary in ("free", "chained"):
        equalities["touchdown"] = swing[0] - np.array([problem.step_length, 0.0])
    ev = Evaluation(J=cost(t, tau), inequalities=inequalities, equalities=equalities,
                    residual=residual, tau=tau, hit=hit)
    return ev if m.d is None else _with_jacobians(model, problem, formulation, m, ev,
                                                  generalised, F)


def _two_sided_jacobian(value, bound, D) -> np.ndarray:
    """∂ of `two_sided(value, bound)` for ∂value = D (..., D)."""
    return (-value[..., None] / bound * D).reshape(-1, D.shape[-1])


def _with_jacobians(model, problem, formulation: str, m: Motion, ev: Evaluation, generalised,
                    F) -> Evaluation:
    """The chain rule for every entry of `ev` (one motion, unbatched)."""
    Dq, Ddq, Dddq, Dend = m.d
    q, dq, ddq = m.q, m.dq, m.ddq

    def chain(jacobians, tangents):
        return sum(j @ d for j, d in zip(jacobians, tangents))

    Df = chain(md.inverse_dynamics_jacobians(model, q, dq, ddq), (Dq, Ddq, Dddq))  # (N, 5, D)
    DF = chain(md.ground_reaction_jacobians(model, q, dq, ddq), (Dq, Ddq, Dddq))
    _, dz_q, dz_v = im.heel_strike_jacobians(model, q[-1], dq[-1])
    Dz = dz_q @ Dq[-1] + dz_v @ Ddq[-1]  # (9, D): q̇⁺, lift-off velocity, impulse
    coef = model.point_coef[_SWING]
    Dpos = md.point_jacobian(coef, q[-1]) @ Dq[-1]
    Dvel = md.point_velocity_jacobian(coef, q[-1], dq[-1]) @ Dq[-1] \
        + md.point_jacobian(coef, q[-1]) @ Ddq[-1]
    inner = slice(1, -1)
    J_inner = md.point_jacobian(coef, q[inner])
    height = np.einsum("nk,nkd->nd", J_inner[:, 1], Dq[inner])

    def step_clearance_jacobian():
        x = md.points(model, q[inner])[:, _SWING, 0]
        dx = np.einsum("nk,nkd->nd", J_inner[:, 0], Dq[inner])
        return height - problem.robust.step_up * _window(problem, x)[1][:, None] * dx

    jac = {
        "knees": lambda: ((1 - 2 * q[:, [1, 4], None] / problem.knee_max)
                          * Dq[:, [1, 4]]).reshape(-1, Dq.shape[-1]),
        "clearance": lambda: height,
        "step_clearance": step_clearance_jacobian,
        "torques": lambda: _two_sided_jacobian(ev.tau, problem.tau_max, Df[:, 1:]),
        "rates": lambda: _two_sided_jacobian(dq, problem.dq_max, Ddq),
        "torque_speed": lambda: _linear(lambda a, v: torque_speed(
            model, problem, a, np.concatenate([np.zeros_like(v[..., :1]), v], -1)),
            Df[:, 1:], Ddq[:, 1:]),
        "friction": lambda: _linear(lambda a: friction(problem, a), DF),
        "start_friction": lambda: _linear(lambda a: start_friction(problem, a), DF),
        "impulse_cone": lambda: _linear(lambda a: impulse_cone(problem, a), Dz[7:]),
        "lift_off": lambda: Dz[6:7],
        "stance_load": lambda: DF[:, 1],
        "touchdown_velocity": lambda: _linear(lambda a: touchdown_velocity(problem, a), Dvel),
        "impact_invariance": lambda: Ddq[0] - im.R @ Dz[:5],
        "boundary_rates": lambda: np.concatenate([Ddq[0, _start_joints(formulation)], Ddq[-1]]),
        "trunk": lambda: _two_sided_jacobian(md.theta(q)[:, 2:3], problem.trunk_lean_max,
                                             np.einsum("k,nkd->nd", md.A[2], Dq)[:, None]),
        "zero_dynamics": lambda: _two_sided_jacobian(ev.residual[:, None], problem.zero_dynamics_tol,
                                                     Df[:, :1]),
        "configuration": lambda: Dq[-1, :1] - Dend[:1],
        "touchdown": lambda: Dpos,
    }
    weights = simpson_weights(m.t)
    dJ = np.einsum("n,nk,nkd->d", weights, 2 * ev.tau, Df[:, 1:])
    root = np.sqrt(2 * weights)[:, None, None] * Df[:, 1:]  # Simpson's weights are positive
    flat = root.reshape(-1, root.shape[-1])
    names = [*ev.inequalities, *ev.equalities]
    return dataclasses.replace(ev, dJ=dJ, jacobians={k: jac[k]() for k in names},
                               gauss_newton=flat.T @ flat)


def scales(model: md.Model, problem: Problem) -> dict[str, float]:
    """Units that make margins comparable in the penalty and the solver: each is one 'unit'.
    They condition the solve only: a row's tolerance is TOLERANCE[k] / scale[k] in the same
    units (optimise.tolerance_rows), so what counts as met does not depend on them."""
    weight = model.total_mass * model.gravity  # pragma: no mutate (conditioning only)
    return {"knees": 0.1, "clearance": 0.01, "torques": problem.tau_max,  # pragma: no mutate
            "rates": problem.dq_max, "friction": 0.1 * weight,  # pragma: no mutate
            "impulse_cone": 1.0, "lift_off": 1.0, "zero_dynamics": 1.0,  # pragma: no mutate
            "touchdown_velocity": 1.0, "trunk": 0.1,  # pragma: no mutate
            "stance_load": 0.1 * weight, "impact_invariance": 0.1,  # pragma: no mutate
            "configuration": 0.01, "touchdown": 0.01, "boundary_rates": 0.1,  # pragma: no mutate
            "step_clearance": 0.01, "start_friction": 0.1 * weight,  # pragma: no mutate
            "torque_speed": problem.tau_max}


# Each entry of the dense report: (unit, tolerance in that unit; its reason as TOLERANCE's);
# bounds are lower for _LOWER_BOUNDED entries, upper otherwise.
REPORT = {"configuration": ("rad", 1e-3), "touchdown_position": ("m", 1e-3),
           "knee_min": ("rad", 1e-3), "knee_max": ("rad", 1e-3),
           "clearance_margin": ("m", 1e-3), "torque_peak": ("N·m", 0.1),
           "rate_peak": ("rad/s", 0.01), "friction_ratio_peak": ("", 0.005),
           "normal_force_min": ("N", 1.0), "zero_dynamics_residual": ("N·m", 0.01),
           "impact_invariance": ("rad/s", 1e-3), "impulse_ratio": ("", 0.005),
           "impulse_normal": ("N·s", 0.0), "lift_off_velocity": ("m/s", 1e-3),
           "touchdown_vx": ("m/s", 1e-3), "touchdown_vy": ("m/s", 1e-3),
           "touchdown_vy_max": ("m/s", 1e-3),
           "trunk_lean_peak": ("rad", 1e-3), "boundary_rates": ("rad/s", 1e-3),
           "step_clearance_margin": ("m", 1e-3), "start_friction_ratio_peak": ("", 0.005),
           "torque_speed_margin": ("N·m", 0.1)}
_LOWER_BOUNDED = {"knee_min", "clearance_margin", "normal_force_min", "impulse_normal",
                  "lift_off_velocity", "touchdown_vy", "step_clearance_margin",
                  "torque_speed_margin"}


_ENTRIES_OF_ROW = {"knees": ("knee_min", "knee_max"), "clearance": ("clearance_margin",),
                   "torques": ("torque_peak",), "rates": ("rate_peak",),
                   "friction": ("friction_ratio_peak",),
                   "impulse_cone": ("impulse_ratio", "impulse_normal"),
                   "lift_off": ("lift_off_velocity",)}  # config.OPTIONAL_ROWS' report entries


def _boundary_rate_entry(problem: Problem, ev: Evaluation, dq) -> dict[str, tuple]:
    """The report's rate condition at the ends: impact invariance, or a transition's given
    rates (all five joints at both ends)."""
    if problem.boundary != "transition":
        return {"impact_invariance": (np.abs(ev.equalities["impact_invariance"]).max(), 0.0)}
    rates = np.concatenate([dq[0] - problem.dq_initial, dq[-1] - problem.dq_final])
    return {"boundary_rates": (np.abs(rates).max(), 0.0)}


def residual_bound(problem: Problem, formulation: str) -> float:
    """The bound of the dense gait's |zero-dynamics residual| [N·m]: `paper`'s zero_dynamics_tol
    (its polynomial ankle), `exact`'s EXACT_RESIDUAL (the ankle is unactuated: only numerical
    error is left)."""
    return problem.zero_dynamics_tol if formulation == "paper" else EXACT_RESIDUAL


def report(model: md.Model, problem: Problem, formulation: str, ev: Evaluation, m: Motion,
           residual: np.ndarray) -> dict[str, dict]:
    """Each constraint's worst value on one motion in physical units, with its bound and its
    violation (≥ 0; `judge` holds it against its tolerance); `residual` is the zero-dynamics
    residual to report [N·m]. A free boundary is checked as found: q(0) = R q(T), feet placed; a
    transition's boundary rates all five at both ends, in place of impact invariance."""
    q, dq, ddq = m.q, m.dq, m.ddq
    F = md.ground_reaction(model, q, dq, ddq)
    hit = ev.hit
    knee = q[:, [1, 4]]
    start = im.relabel(m.q_end) if problem.boundary == "free" else np.array(problem.q_initial)
    feet = md.points(model, q[[0, -1]])[:, _SWING] - [[-problem.step_length, 0.0],
                                                       [problem.step_length, 0.0]]
    velocity = md.swing_foot(model, q[-1], dq[-1])[1]
    entries = {
        "configuration": lambda: (np.abs(np.concatenate([q[0] - start, q[-1] - m.q_end])).max(),
                                  0.0),
        "touchdown_position": lambda: (np.abs(feet).max(), 0.0),
        "knee_min": lambda: (knee.min(), 0.0),
        "knee_max": lambda: (knee.max(), problem.knee_max),
        "clearance_margin": lambda: (ev.inequalities["clearance"].min(), 0.0),
        "torque_peak": lambda: (np.abs(ev.tau).max(), problem.tau_max),
        "rate_peak": lambda: (np.abs(dq).max(), problem.dq_max),
        "friction_ratio_peak": lambda: (_ratio_peak(F), problem.mu_opt),
        "normal_force_min": lambda: (F[:, 1].min(), problem.stance_load_min),
        "zero_dynamics_residual": lambda: (np.abs(residual).max(),
                                           residual_bound(problem, formulation)),
        **{k: (lambda v=v: v) for k, v in _boundary_rate_entry(problem, ev, dq).items()},
        "impulse_ratio": lambda: (_ratio_peak(hit.impulse[None]), problem.mu_opt),
        "impulse_normal": lambda: (hit.impulse[1], 0.0),
        "lift_off_velocity": lambda: (hit.lift_velocity[1], 0.0),
    }
    off = {e for row in problem.constraints_off for e in _ENTRIES_OF_ROW[row]}
    if "friction" in problem.constraints_off and problem.stance_load_min == 0:
        off.add("normal_force_min")  # no row keeps the foot pressed
    entries = {k: entry() for k, entry in entries.items() if k not in off}
    if problem.robust is not None:
        entries["step_clearance_margin"] = (ev.inequalities["step_clearance"].min(), 0.0)
    if has_torque_speed(model):
        entries["torque_speed_margin"] = (torque_speed(model, problem, ev.tau, dq).min(), 0.0)
    if problem.start_friction_margin is not None:
        entries["start_friction_ratio_peak"] = (_ratio_peak(F[:start_nodes(len(F))]),
                                                problem.mu_start)
    if problem.trunk_lean_max is not None:
        entries["trunk_lean_peak"] = (np.abs(md.theta(q)[:, 2]).max(), problem.trunk_lean_max)
    if problem.touchdown_vx_max is not None:
        entries["touchdown_vx"] = (abs(velocity[0]), problem.touchdown_vx_max)
    if problem.touchdown_vy_min is not None:
        entries["touchdown_vy"] = (velocity[1], problem.touchdown_vy_min)
    if problem.touchdown_vy_max is not None:
        entries["touchdown_vy_max"] = (velocity[1], problem.touchdown_vy_max)
    out = {}
    for name, (value, bound) in entries.items():
        value = float(value)
        violation = max(0.0, float(bound - value if name in _LOWER_BOUNDED else value - bound))
        out[name] = {"value": value, "bound": float(bound), "unit": REPORT[name][0],
                     "violation": violation}
    return out


def judge(worst: dict[str, dict]) -> dict[str, dict]:
    """Each `report` entry's tolerance (in its own unit) and whether its violation is within."""
    return {name: {"tolerance": REPORT[name][1],
                   "met": bool(entry["violation"] <= REPORT[name][1])}
            for name, entry in worst.items()}


def feasible(worst: dict[str, dict]) -> bool:
    """Every constraint of a `report` met within its own tolerance."""
    return all(entry["met"] for entry in judge(worst).values())
