"""One-step transition gaits: the problem of one optimised, non-periodic step from library gait A
(speed u) onto gait B (w), and the homotopy that solves it.

The problem is the library's (same robot, `exact` zero dynamics, every inequality constraint)
with boundary `transition` (trajectory.py, constraints.py):
  q(0), q̇(0) = x_A⁺ = R Δ(q_A(T), q̇_A(T)), A's post-impact fixed point (q̇1(0) set, q̇_a(0)
               equalities),
  q(T), q̇(T) = (q_B(T), q̇_B(T)), B's pre-impact state (q1(T) and all five q̇(T) equalities),
so its heel strike maps exactly onto B's fixed point, x_B⁺ (impact.next_state), and a chain of
transitions ends on B's orbit. Its polynomials are `transitions.extra_degree` higher than the
library's (the rates fixed at both ends take two knots a joint: the same freedom of shape is left),
and its grid `transitions.grid_refine` times finer (config.Transitions; on the library's grid,
1.4 → 1.3 m/s met every limit at the nodes and exceeded τmax between them; 0.6 → 0.8 m/s on
`rabbit-library` is feasible only on the finer one).
Solve: level 2 alone (optimise.refine, exact Jacobians) by homotopy in the end state: A's own knots
solve the problem whose end is A's end and whose T is A's; the end (q, q̇) and T move linearly to
B's and the chosen T in `transitions.homotopy` steps, each solved from the last (the
interpolated end configuration put back on the floor by boundary.place: `homotopy`). From A's or
B's knots directly, SLSQP stalls infeasible for most pairs (measured). A step not met is retried
from the last step met at half the step, at most `transitions.halvings` (3) times in all, and
each SLSQP solve keeps its best iterate that met every grid row (optimise.local_solve's
`keep_best`, stopped once it diverges). Measured on the tests' small `rabbit-free` library (no
stance-load bound), 0.8 → 0.7 m/s in 2 steps, OpenBLAS's Haswell kernel: the fixed homotopy's last
step (λ 0.75 → 1) ended 665 tolerances over (infeasible, 75 s); halving alone did not help (λ
0.78 still 8.5e3 over: SLSQP met every row at its second iteration, then stepped away); with the
best iterate kept, λ = 1 is met (J = 971.3, 0.85 tolerances) and the chain is feasible in 16.6 s
(docs/decisions.md). On today's code that chain is met without either; 0.8 → 0.6 m/s in one
step is infeasible without them (on the library and 3 of 5 libraries nudged by 1e-10) and
feasible with them in 16 of 16 solves over four OpenBLAS kernels
(tests/test_robust_transition.py). On `rabbit-library`, 1.4 → 0.8 m/s in 3 steps from A's gait:
λ = 0.25 ended 5.29e3 tolerances over (312 s), λ = 0.125 was met (6.9 s) and eighths on to
λ = 1, feasible.
The durations tried, the verdict on the dense gait and the cache are campaigns/transitions.py's.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io

import numpy as np

from mjgait import config as cfg
from mjgait.design import optimise as op
from mjgait.design import trajectory as tj
from mjgait.physics import boundary as bd


def problem(config: cfg.Config, start: np.ndarray, end: np.ndarray, T: float,
            refine: int | None = None, stance_load: float = 0.0,
            friction_margin: float = 0.0) -> cfg.Config:
    """`config` (a library gait's) with the transition boundary from post-impact state `start` to
    pre-impact state `end` ((q, q̇) (10,) each) in T s, its polynomials `transitions.extra_degree`
    higher, its grid intervals `refine` (else `transitions.grid_refine`) times finer, its stages'
    SLSQP iterations at most `transitions.maxiter`, its stance load at least `stance_load` N,
    its friction margin at least `friction_margin` and its start's `transitions.
    start_friction_margin` (constraints.start_friction)."""
    settings = config.transitions
    refine = settings.grid_refine if refine is None else refine
    stages = tuple(dataclasses.replace(s, maxiter=min(s.maxiter, settings.maxiter))
                   for s in config.optimiser.stages)
    opt = dataclasses.replace(config.optimiser,
                              degree=config.optimiser.degree + settings.extra_degree,
                              grid=refine * (config.optimiser.grid - 1) + 1, stages=stages)
    p = dataclasses.replace(
        config.problem, boundary="transition", speed=config.problem.step_length / T,
        stance_load_min=max(config.problem.stance_load_min, stance_load),
        friction_margin=max(config.problem.friction_margin, friction_margin),
        start_friction_margin=settings.start_friction_margin,
        q_initial=tuple(map(float, start[:5])), dq_initial=tuple(map(float, start[5:])),
        q_final=tuple(map(float, end[:5])), dq_final=tuple(map(float, end[5:])))
    return dataclasses.replace(config, problem=p, optimiser=opt)


def raised_knots(config: cfg.Config, decision: dict) -> np.ndarray:
    """The polynomial knots of a library gait's decision vector (gait.yaml's `decision`, by
    name), raised by `transitions.extra_degree` (trajectory.elevate: the same trajectories)."""
    lay = tj.of_config(config)
    x = np.array([decision[name] for name in lay.names])
    raised, x = tj.elevate(lay, config.problem, x, lay.degree + config.transitions.extra_degree)
    return x[raised.knots]


def homotopy(model, L: float, origin: np.ndarray, target: np.ndarray, steps: int, solve,
             halvings: int = 0):
    """The homotopy of the module docstring (and multistep.py's): from λ = 0 toward 1 in steps of
    1/`steps`, the state (1 − λ) origin + λ target ((q, q̇) (10,)), its configuration put back on
    the floor (boundary.place), is solved by solve(λ, state, warm) → (worst grid violation in
    tolerances, solution), warm the solution of the last step met (≤ 1; None before the first).
    A step not met is retried from that last solved point with the step halved, at most
    `halvings` times in all (`transitions.halvings`); then it stops. → the λ reached (1.0: every
    step met) and the solution of the last step tried."""
    reached, step, left, warm, tried = 0.0, 1.0 / steps, halvings, None, None
    while reached < 1.0:
        lam = 1.0 if reached + step > 1.0 - 1e-9 else reached + step
        state = (1 - lam) * origin + lam * target
        state[:5] = bd.place(model, state[:5], L)
        violation, tried = solve(lam, state, warm)
        if violation <= 1.0:
            reached, warm = lam, tried
        elif left > 0:
            left, step = left - 1, step / 2
        else:
            break
    return reached, tried


def one_step(config_a, gait_a, gait_b, x_a: np.ndarray, knots: np.ndarray, T: float, model,
             report=None):
    """Level 2 through `transitions.homotopy` end states from A's to B's (module docstring) →
    (config, result) of the last step solved; report(record) after each step if given (record:
    {T, homotopy: λ, J, violation in tolerances, wall_time s})."""
    def solve(lam, end, warm):
        config = problem(config_a, x_a, end, (1 - lam) * gait_a.T + lam * T)
        with contextlib.redirect_stderr(io.StringIO()):  # the caller reports, not the solver
            result = op.refine(config, knots if warm is None else warm[1].x,
                               origin=f"homotopy step {lam:.3g} from A's knots", keep_best=True)
        if report is not None:
            report({"T": T, "homotopy": float(lam), "J": float(result.J),
                    "violation": float(result.max_violation), "wall_time": result.wall_time})
        return result.max_violation, (config, result)

    settings = config_a.transitions
    _, last = homotopy(model, config_a.problem.step_length,
                       np.concatenate([gait_a.q[-1], gait_a.dq[-1]]),
                       np.concatenate([gait_b.q[-1], gait_b.dq[-1]]), settings.homotopy, solve,
                       settings.halvings)
    return last
