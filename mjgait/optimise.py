"""The paper's two-level optimiser (Fig. 3) as a list of stages, each started from the last.

Level 1 `differential_evolution`: a population-based global search (scipy, vectorised) on the
penalty function F(x, r) = J(x) + r Σ (max(0, −g_i/s_i)² + (h_j/s_j)²), Table 2's settings.
Level 2 `trust-constr` (interior point) or `slsqp`: constraints as constraints, gradients by
batched central differences. Same seed, same gait.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass

import numpy as np
from scipy import optimize
from scipy.stats import qmc

from mjgait import constraints as cs
from mjgait import model as md
from mjgait import trajectory as tj
from mjgait.config import Config, Stage

_FD_STEP = 1e-6  # central-difference step on x (coefficients in rad/sⁱ)
_BIG = 1e12  # penalty for a candidate whose motion is not finite


@dataclass(frozen=True)
class StageRecord:
    method: str
    nfev: int
    nit: int
    J: float
    max_violation: float
    success: bool
    message: str
    wall_time: float


@dataclass(frozen=True)
class OptimiseResult:
    x: np.ndarray
    J: float
    max_violation: float
    stages: tuple[StageRecord, ...]
    wall_time: float


class Objective:
    """The problem in the optimiser's terms: batched evaluation of x, normalised margins."""

    def __init__(self, config: Config):
        self.config = config
        self.model = md.build(config.robot)
        opt = config.optimiser
        self.layout = tj.layout(opt.formulation, opt.degree)
        self.t = tj.grid(self.config.problem, opt.grid)
        self.scale = cs.scales(self.model, self.config.problem)
        self.nfev = 0

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J, g, h) for a batch x (P, D): g ≥ 0 and h = 0 normalised, non-finite → −BIG."""
        self.nfev += x.shape[0]
        p = self.config.problem
        q, dq, ddq = tj.motion(self.model, self.layout, p, x, self.config.optimiser.grid)
        with np.errstate(all="ignore"):
            ev = cs.evaluate(self.model, p, self.layout.formulation, self.t, q, dq, ddq)
            g = np.concatenate([v / self.scale[k] for k, v in ev.inequalities.items()], axis=-1)
            h = np.concatenate([v / self.scale[k] for k, v in ev.equalities.items()], axis=-1)
        bad = ~(np.isfinite(ev.J) & np.isfinite(g).all(-1) & np.isfinite(h).all(-1))
        g[bad], h[bad] = -_BIG, _BIG
        J = np.where(bad, _BIG, ev.J)
        return J, g, h

    def penalty(self, x: np.ndarray, r: float) -> np.ndarray:
        J, g, h = self.evaluate(x)
        return J + r * (np.sum(np.minimum(g, 0.0) ** 2, -1) + np.sum(h**2, -1))

    @staticmethod
    def violation(g: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Worst normalised violation, (P,)."""
        return np.maximum(np.max(-g, -1, initial=0.0), np.max(np.abs(h), -1, initial=0.0))


def _progress(stage: str, it: int, fun: float, J: float, viol: float) -> None:
    print(f"  [{stage}] iteration {it:4d}  best F = {fun:11.3f}  J = {J:10.3f}  "
          f"worst violation = {viol:.4g}", file=sys.stderr, flush=True)


def _global_search(obj: Objective, stage: Stage, x0: np.ndarray, rng: np.random.Generator):
    """Level 1: scipy differential evolution, population `stage.population` (Latin hypercube)."""
    D = obj.layout.size
    hi = np.array([stage.rate_range if name.startswith("dq") else stage.knot_range
                   for name in obj.layout.names])
    lo = -hi
    bounds = list(zip(lo, hi))
    init = qmc.scale(qmc.LatinHypercube(d=D, rng=rng).random(stage.population), lo, hi)
    if x0 is not None:
        init[0] = np.clip(x0, lo, hi)
    generations = max(1, stage.max_evaluations // stage.population - 1)
    history = []

    def callback(intermediate_result):
        res = intermediate_result
        history.append(res.fun)
        it = len(history)
        if it % 5 == 0 or it == 1:  # the best's J and violation, evaluated only to be shown
            J, g, h = obj.evaluate(res.x[None])
            _progress("differential_evolution generation", it, res.fun, J[0], obj.violation(g, h)[0])
        stalled = it > stage.stall_generations and \
            history[-stage.stall_generations - 1] - res.fun <= 1e-6 * abs(res.fun)
        return stalled

    res = optimize.differential_evolution(
        lambda X: obj.penalty(X.T, stage.penalty), bounds, init=init, maxiter=generations,
        recombination=stage.recombination, mutation=stage.mutation, tol=0.0, atol=0.0,
        polish=False, vectorized=True, updating="deferred", rng=rng, callback=callback)
    order = np.argsort(res.population_energies)
    return res.population[order], res.nit


def _central_jacobian(obj: Objective, x: np.ndarray):
    """(J, g, h) at x and their Jacobians from one batched evaluation of 2D + 1 points."""
    D = x.size
    X = np.concatenate([x[None], x + _FD_STEP * np.eye(D), x - _FD_STEP * np.eye(D)])
    J, g, h = obj.evaluate(X)
    d = lambda a: ((a[1:D + 1] - a[D + 1:]) / (2 * _FD_STEP)).T  # noqa: E731
    return (J[0], g[0], h[0]), (d(J[:, None])[0], d(g), d(h))


class _Cache:
    """Evaluate once per x for the solver's separate fun/jac/constraint calls."""

    def __init__(self, obj: Objective):
        self.obj, self.x, self.values = obj, None, None

    def __call__(self, x):
        if self.x is None or not np.array_equal(x, self.x):
            self.x, self.values = np.array(x), _central_jacobian(self.obj, np.asarray(x, float))
        return self.values


def _local_solve(obj: Objective, stage: Stage, x0: np.ndarray):
    """Level 2: constrained gradient-based solve; cost scaled by its starting value."""
    cache = _Cache(obj)
    J0 = max(float(obj.evaluate(x0[None])[0][0]), 1.0)
    fun = lambda x: cache(x)[0][0] / J0  # noqa: E731
    jac = lambda x: cache(x)[1][0] / J0  # noqa: E731
    g, gjac = (lambda x: cache(x)[0][1]), (lambda x: cache(x)[1][1])
    h, hjac = (lambda x: cache(x)[0][2]), (lambda x: cache(x)[1][2])
    it = [0]

    def callback(*args):
        it[0] += 1
        (J, gv, hv) = cache(cache.x)[0]
        if it[0] % 10 == 0 or it[0] == 1:
            _progress(stage.method, it[0], J, J, obj.violation(gv[None], hv[None])[0])

    if stage.method == "slsqp":
        res = optimize.minimize(
            fun, x0, jac=jac, method="SLSQP", callback=callback,
            constraints=[{"type": "ineq", "fun": g, "jac": gjac},
                         {"type": "eq", "fun": h, "jac": hjac}],
            options={"maxiter": stage.maxiter, "ftol": stage.tol * 1e-3})
    else:
        flat = lambda x, v: np.zeros((x.size, x.size))  # noqa: E731  constraint curvature ignored
        res = optimize.minimize(
            fun, x0, jac=jac, method="trust-constr", callback=callback,
            hess=optimize.BFGS(),
            constraints=[optimize.NonlinearConstraint(g, 0.0, np.inf, jac=gjac, hess=flat),
                         optimize.NonlinearConstraint(h, 0.0, 0.0, jac=hjac, hess=flat)],
            options={"maxiter": stage.maxiter, "gtol": 1e-8, "barrier_tol": 1e-8,
                     "xtol": 1e-10, "verbose": 0})
    return res.x, int(res.nit), res.message


def _best_local(obj: Objective, stage: Stage, starts: np.ndarray):
    """Level 2 from each start (level 1's best candidates); the best feasible result wins."""
    best = None
    for k, x0 in enumerate(starts):
        x, nit, message = _local_solve(obj, stage, x0)
        J, g, h = obj.evaluate(x[None])
        viol = float(obj.violation(g, h)[0])
        print(f"  [{stage.method}] start {k + 1}/{len(starts)}: J = {J[0]:.3f}, "
              f"worst violation = {viol:.3g}, {nit} iterations", file=sys.stderr, flush=True)
        key = (viol > stage.tol, float(J[0]) if viol <= stage.tol else viol)
        if best is None or key < best[0]:
            best = (key, x, nit, message)
    return best[1:]


def optimise(config: Config, x0: np.ndarray | None = None) -> OptimiseResult:
    """Run every stage of `config.optimiser.stages` in order; seeded by `optimiser.seed`.
    `x0`, if given, starts the first stage (a member of level 1's population, or level 2's start)."""
    obj = Objective(config)
    rng = np.random.default_rng(config.optimiser.seed)
    x, records, start = x0, [], time.perf_counter()
    ranked = None if x0 is None else np.asarray(x0, dtype=float)[None]
    for i, stage in enumerate(config.optimiser.stages):
        print(f"stage {i + 1}/{len(config.optimiser.stages)}: {stage.method} "
              f"({obj.layout.size} variables, {obj.layout.formulation} formulation)",
              file=sys.stderr, flush=True)
        t0, nfev0 = time.perf_counter(), obj.nfev
        if stage.method == "differential_evolution":
            ranked, nit = _global_search(obj, stage, x, rng)
            x, message = ranked[0], "population search finished"
        else:
            starts = [np.zeros(obj.layout.size)] if ranked is None else ranked[:stage.starts]
            x, nit, message = _best_local(obj, stage, starts)
            ranked = x[None]
        J, g, h = obj.evaluate(x[None])
        viol = float(obj.violation(g, h)[0])
        records.append(StageRecord(stage.method, obj.nfev - nfev0, nit, float(J[0]), viol,
                                   viol <= stage.tol, str(message), time.perf_counter() - t0))
        _progress(stage.method, nit, float(J[0]), float(J[0]), viol)
    last = records[-1]
    return OptimiseResult(x=x, J=last.J, max_violation=last.max_violation,
                          stages=tuple(records), wall_time=time.perf_counter() - start)
