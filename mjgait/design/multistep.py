"""Multi-step transition gaits: K consecutive steps from library gait A (speed u) onto gait B (w),
optimised jointly, for the changes no one-step transition gait (transition.py) can make.

A one-step transition meets all of B's pre-impact state in one step; out of and into the fast
gaits that exceeds the limits (1.4 → 1.3 m/s on `rabbit-library`: τ 156 N·m > τmax 150, q̇ 5.03
rad/s). Here the intermediate pre-impact states are free, so the change is spread over K steps.
Step k is the library's problem with boundary `chained` (trajectory.py: q(0), q̇1(0), q(T)
decided with the knots; every inequality, its own heel strike's impulse cone and lift-off
included; its swing foot at (L, 0) at T), and equalities join the steps:
  start  q_1(0) = q_A⁺, q̇_1(0) = q̇_A⁺                               A's post-impact fixed point
  link   q_{k+1}(0) = R q_k(T), q̇_{k+1}(0) = R Δ(q_k(T)) q̇_k(T)     Eq. 26 across the heel strike
  end    q_K(T) = q_B(T), q̇_K(T) = q̇_B(T)                           B's pre-impact state
Its grid is `transitions.chain_grid_refine` (4) times finer than the library's and its stance
load at least `transitions.stance_load` (30 N; config.Transitions), or the problem's bound:
measured on `rabbit-library`, 1.4 → 1.3 m/s in two steps otherwise lets the load fall to 1.1 N,
where the cone met at every node is exceeded between them (1.9×); with 30 N on transition.py's
grid (twice the library's) it is still exceeded by 1 % between nodes (0.565 against 0.56), on
the 4× grid it is met. The library's own 1.4 m/s gait has 29.6 N.
The friction cone of every step but the last keeps `transitions.friction_margin` (0.2), or the
problem's if larger: on
`rabbit-free` (cone 0.9 μ, the verdict's limit) MuJoCo's single support reached 1.0 μ just after
the first heel strike of 1.0 → 1.4 m/s and 0.94 μ in the second step of 1.4 → 0.8 m/s, the
walker being a little off the designed states. The last step keeps the library's cone: its heel
strike is B's own (B's impulse ratio, 0.9 μ at 1.4 m/s on `rabbit-free`). Every step's first 5 %,
where MuJoCo's foot still slides from the heel strike, is inside `transitions.
start_friction_margin`'s cone (constraints.start_friction; docs/decisions.md).
Cost Σ_k J_k, with exact Jacobians (each step's from constraints.py, the links' through
impact.heel_strike_jacobians). Durations T_k = L/((v_{k−1} + v_k)/2), v_k = u + (w − u) k/K.
Solve: transition.py's homotopy from K copies of the faster gait's: from A's (A's end and T)
the end state and the durations move to the chain's in `transitions.homotopy` steps, SLSQP
(level 2, the config's last gradient-based stage, its best iterate kept) each, a step not
met retried at half the step (transition.homotopy, `transitions.halvings`);
from B's, the start moves to A's fixed point; if that stops, from the other. Measured on
`rabbit-library`: from the slower gait the homotopy stalls at its first step (1.0 → 1.2 m/s in
two steps: SLSQP's line search fails with the durations shortened, and succeeds with the end
state moved alone), and 1.2 → 1.4 m/s in two steps is feasible from B's gait. Which chains are
tried: campaigns/chains.py; how each solved step is checked and cached: campaigns/transitions.py.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import time

import numpy as np
from scipy.linalg import block_diag

from mjgait.design import constraints as cs
from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.design import optimise as op
from mjgait.design import trajectory as tj
from mjgait.design import transition

class Objective:
    """The chained problem in optimise's terms (optimise.local_solve): batched (J, g, h) with
    margins normalised by constraints.scales, violations in tolerances, exact Jacobians at one x.
    x is the K steps' `chained` decision vectors end to end. optimise.Objective's twin for K
    steps joined by heel strikes (their shared parts are optimise's functions; a 1-step chain is
    checked against it: tests/test_multistep.py)."""

    def __init__(self, config, start: np.ndarray, end: np.ndarray, durations):
        self.model = md.build(config.robot)
        L = config.problem.step_length
        base = dataclasses.replace(config.problem, boundary="chained", q_initial=None,
                                   q_final=None, dq_initial=None, dq_final=None)
        inner = max(base.friction_margin, config.transitions.friction_margin)
        self.problems = [dataclasses.replace(base, speed=L / T, friction_margin=inner)
                         for T in durations[:-1]]
        self.problems.append(dataclasses.replace(base, speed=L / durations[-1]))
        self.layout = tj.layout(config.optimiser.formulation, config.optimiser.degree, "chained")
        self.nodes = config.optimiser.grid
        self.scale = cs.scales(self.model, config.problem)
        self.start, self.end = np.asarray(start, float), np.asarray(end, float)
        self.size = len(self.problems) * self.layout.size
        _, g, h, _ = self._terms(np.zeros((1, self.size)))
        self.g_tol = op.tolerance_rows(((k, v) for k, v, _ in g), self.scale)
        self.h_tol = op.tolerance_rows(((k, v) for k, v, _ in h), self.scale)

    def step(self, x: np.ndarray, k: int) -> np.ndarray:
        """Step k's decision vector of x (..., K·D)."""
        D = self.layout.size
        return x[..., k * D:(k + 1) * D]

    def _block(self, k: int, jac: np.ndarray) -> np.ndarray:
        """Step k's Jacobian (m, D) in the columns of the whole x (m, K·D)."""
        out = np.zeros((jac.shape[0], self.size))
        out[:, k * self.layout.size:(k + 1) * self.layout.size] = jac
        return out

    def steps(self, x: np.ndarray, derivatives: bool = False):
        """(motion, evaluation) of each step of x on the grid."""
        out = []
        for k, p in enumerate(self.problems):
            m = tj.motion(self.model, self.layout, p, self.step(x, k), self.nodes, derivatives)
            with np.errstate(all="ignore"):
                out.append((m, cs.evaluate(self.model, p, self.layout.formulation, m)))
        return out

    def _terms(self, x: np.ndarray, derivatives: bool = False):
        """J (...), the inequalities and equalities as (name, value (..., m), Jacobian (m, K·D)
        or None) in the module docstring's order, and the steps' (motion, evaluation)."""
        lay, K, steps = self.layout, len(self.problems), self.steps(x, derivatives)
        d = derivatives
        pick = np.eye(lay.size)
        g, h = [], []
        for k, (m, ev) in enumerate(steps):
            g += [(n, v, self._block(k, ev.jacobians[n]) if d else None)
                  for n, v in ev.inequalities.items()]
            h += [(n, v, self._block(k, ev.jacobians[n]) if d else None)
                  for n, v in ev.equalities.items() if not (k == K - 1 and n == "touchdown")]
            q0, dq0 = m.q[..., 0, :], m.dq[..., 0, :]
            if k == 0:
                h += [("configuration", q0 - self.start[:5],
                       self._block(0, pick[lay.start]) if d else None),
                      ("boundary_rates", dq0 - self.start[5:],
                       self._block(0, m.d[1][0]) if d else None)]
                continue
            before, hit = self.step(x, k - 1)[..., lay.end], steps[k - 1][1].hit
            h += [("configuration", q0 - im.relabel(before),
                   self._block(k, pick[lay.start]) - self._block(k - 1, im.R @ pick[lay.end])
                   if d else None),
                  ("boundary_rates", dq0 - hit.dq_relabelled,
                   self._block(k, m.d[1][0]) - self._block(k - 1, im.R @ self._strike(
                       steps[k - 1][0])) if d else None)]
        m = steps[-1][0]
        h += [("configuration", m.q_end - self.end[:5],
               self._block(K - 1, pick[lay.end]) if d else None),
              ("boundary_rates", m.dq[..., -1, :] - self.end[5:],
               self._block(K - 1, m.d[1][-1]) if d else None)]
        return sum(ev.J for _, ev in steps), g, h, steps

    def _strike(self, m) -> np.ndarray:
        """∂q̇⁺/∂x (5, D) of a step's heel strike at T (impact.heel_strike_jacobians)."""
        Dq, Ddq = m.d[0][-1], m.d[1][-1]
        _, dz_q, dz_v = im.heel_strike_jacobians(self.model, m.q[-1], m.dq[-1])
        return (dz_q @ Dq + dz_v @ Ddq)[:5]

    def _normalised(self, terms, jacobian: bool = False) -> np.ndarray:
        if jacobian:
            return op.normalised(((n, j) for n, _, j in terms), self.scale, axis=0)
        return op.normalised(((n, v) for n, v, _ in terms), self.scale)

    def evaluate(self, x: np.ndarray):
        """(J, g, h) of a batch x (P, K·D), as optimise.Objective.evaluate."""
        J, g, h, _ = self._terms(x)
        return op.penalise_non_finite(J, self._normalised(g), self._normalised(h))

    def jacobians(self, x: np.ndarray):
        """Exact (∂J, ∂g, ∂h) at one x, normalised like `evaluate`."""
        _, g, h, steps = self._terms(np.asarray(x, dtype=float), derivatives=True)
        dJ = np.concatenate([ev.dJ for _, ev in steps])
        return dJ, self._normalised(g, True), self._normalised(h, True)

    def gauss_newton(self, x: np.ndarray) -> np.ndarray:
        """Σ_k J_k's Gauss–Newton Hessian at one x: block diagonal, a block a step."""
        steps = self.steps(np.asarray(x, dtype=float), derivatives=True)
        return block_diag(*(ev.gauss_newton for _, ev in steps))

    violation = op.Objective.violation  # worst violation in tolerances, from g_tol, h_tol


def durations(L: float, u: float, w: float, K: int) -> list[float]:
    """T_k = L/((v_{k−1} + v_k)/2), v_k = u + (w − u) k/K [s] (module docstring)."""
    v = u + (w - u) * np.arange(K + 1) / K
    return [float(2 * L / (a + b)) for a, b in zip(v, v[1:])]


def homotopy(config, gaits, knots: np.ndarray, Ts, model, origin: int, report=None):
    """Level 2 through `transitions.homotopy` problems from `origin`'s gait (0: A, 1: B) to the
    chain's (module docstring; transition.homotopy) → (objective, x, solver record) of the
    last step solved; report(each step's record) as it is solved, if given. `gaits` (A, B), `knots` the origin's, `config` with the transition's degree
    and grid. From A the end state moves to B's; from B the start moves to A's (the pre-impact
    state before it interpolated, placed and struck: impact.next_state)."""
    K = len(Ts)
    stage = op.local_stage(config)
    ends = [np.concatenate([g.q[-1], g.dq[-1]]) for g in gaits]
    lay = tj.layout(config.optimiser.formulation, config.optimiser.degree, "chained")
    x_o = im.next_state(model, *np.split(ends[origin], 2))[0]
    one = np.zeros(lay.size)
    one[lay.knots], one[lay.index("dq1(0)")] = knots, x_o[5]
    one[lay.start], one[lay.end] = x_o[:5], ends[origin][:5]
    first, fates = np.tile(one, K), []

    def solve(lam, state, warm):
        before, end = (ends[0], state) if origin == 0 else (state, ends[1])
        start = im.next_state(model, *np.split(before, 2))[0]
        obj = Objective(config, start, end, [(1 - lam) * gaits[origin].T + lam * T for T in Ts])
        t0 = time.perf_counter()
        with contextlib.redirect_stderr(io.StringIO()):
            x, nit, message = op.local_solve(obj, stage, first if warm is None else warm[1],
                                             precondition=True, keep_best=True)
        J, g, h = obj.evaluate(x[None])
        violation = float(obj.violation(g, h)[0])
        fates.append({"from": "AB"[origin], "homotopy": float(lam), "J": float(J[0]),
                      "violation": violation, "iterations": nit, "message": str(message),
                      "wall_time": time.perf_counter() - t0})
        if report is not None:
            report(fates[-1])
        return violation, (obj, x)

    _, (obj, x) = transition.homotopy(model, config.problem.step_length, ends[origin],
                                      ends[1 - origin], config.transitions.homotopy, solve,
                                      config.transitions.halvings)
    return obj, x, fates
