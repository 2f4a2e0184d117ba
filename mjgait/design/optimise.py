"""The paper's two-level optimiser (Fig. 3) as a list of stages, each started from the last; a
stage with `when: infeasible` runs only after one that ended with a row unmet (the shipped
configs: level 2 from the guess, then level 1 and level 2 from its starts if it fails).

Level 1 `differential_evolution`: a population-based global search (scipy, vectorised) on the
penalty function F(x, r) = J(x) + r Σ (max(0, −g_i/s_i)² + (h_j/s_j)²) on a coarse grid. It
collects distinct "feasible-ish" candidates (worst normalised violation ≤ `feasible_ish`) and stops
once it holds `enough_starts` of them: these are level 2's starts.
Level 2 `slsqp` or `trust-constr` (interior point): constraints as constraints on the full grid,
with exact Jacobians (trajectory.motion's forward-mode derivatives, constraints' chain rule).
Feasibility is judged per constraint in its own unit (constraints.TOLERANCE): a violation of 1 is
one tolerance. Same seed, same gait. `refine` is level 2 alone from a given x (a warm start).
"""

from __future__ import annotations

import contextlib
import dataclasses
import sys
import time
from dataclasses import dataclass

import numpy as np
from scipy import optimize

from mjgait.physics import boundary as bd
from mjgait.design import constraints as cs
from mjgait.physics import model as md
from mjgait.design import trajectory as tj
from mjgait.config import Config, ConfigError, Stage

_BIG = 1e12  # penalty for a candidate whose motion is not finite


def penalise_non_finite(J: np.ndarray, g: np.ndarray, h: np.ndarray):
    """(J, g, h) of a batch with every candidate that has a non-finite value set to J = BIG,
    g = −BIG, h = BIG (g, h modified in place)."""
    bad = ~(np.isfinite(J) & np.isfinite(g).all(-1) & np.isfinite(h).all(-1))
    g[bad], h[bad] = -_BIG, _BIG
    return np.where(bad, _BIG, J), g, h


def tolerance_rows(parts, scale: dict[str, float]) -> np.ndarray:
    """Each row's tolerance in the solver's units, TOLERANCE[k]/scale[k], of the constraints
    `parts` ((name, value (..., m)) in order)."""
    return np.concatenate([np.full(v.shape[-1], cs.TOLERANCE[k] / scale[k]) for k, v in parts])


def normalised(parts, scale: dict[str, float], axis: int = -1) -> np.ndarray:
    """The values (or Jacobians, axis 0) of `parts` ((name, array)) divided by their scales
    (constraints.scales), joined in order."""
    return np.concatenate([v / scale[k] for k, v in parts], axis=axis)


@dataclass(frozen=True)
class StageRecord:
    method: str
    nfev: int
    nit: int
    J: float
    max_violation: float  # worst grid violation in tolerances (≤ 1: every constraint met)
    success: bool
    message: str
    wall_time: float
    contribution: dict  # what the stage handed on: level 1 its starts, level 2 each start's fate


@dataclass(frozen=True)
class OptimiseResult:
    x: np.ndarray
    J: float
    max_violation: float
    stages: tuple[StageRecord, ...]
    wall_time: float


class Objective:
    """The problem in the optimiser's terms on a grid of `nodes`: batched evaluation of x,
    margins normalised by constraints.scales, violations measured in tolerances."""

    def __init__(self, config: Config, nodes: int | None = None):
        self.config = config
        self.model = md.build(config.robot)
        self.layout = tj.of_config(config)
        self.nodes = nodes or config.optimiser.grid
        self.scale = cs.scales(self.model, config.problem)
        self.start = tj.straight_line(self.model, self.layout, config.problem)
        self.nfev = 0
        ev = self._evaluation(self.start[None])
        self.g_tol = tolerance_rows(ev.inequalities.items(), self.scale)
        self.h_tol = tolerance_rows(ev.equalities.items(), self.scale)
        self.nfev = 0

    def _evaluation(self, x: np.ndarray, derivatives: bool = False) -> cs.Evaluation:
        p = self.config.problem
        m = tj.motion(self.model, self.layout, p, x, self.nodes, derivatives)
        with np.errstate(all="ignore"):
            return cs.evaluate(self.model, p, self.layout.formulation, m)

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J, g, h) for a batch x (P, D): g ≥ 0 and h = 0 normalised, non-finite → −BIG."""
        self.nfev += x.shape[0]
        ev = self._evaluation(x)
        return penalise_non_finite(ev.J, normalised(ev.inequalities.items(), self.scale),
                                   normalised(ev.equalities.items(), self.scale))

    def gauss_newton(self, x: np.ndarray) -> np.ndarray:
        """J's Gauss–Newton Hessian 2 Σ w ∂τᵀ∂τ at one x, (D, D) (constraints.Evaluation)."""
        return self._evaluation(np.asarray(x, dtype=float), derivatives=True).gauss_newton

    def jacobians(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact (∂J, ∂g, ∂h) at one x (D,): (D,), (m_g, D), (m_h, D), normalised like `evaluate`."""
        ev = self._evaluation(np.asarray(x, dtype=float), derivatives=True)
        jac = ev.jacobians
        return (ev.dJ, normalised(((k, jac[k]) for k in ev.inequalities), self.scale, axis=0),
                normalised(((k, jac[k]) for k in ev.equalities), self.scale, axis=0))

    @staticmethod
    def penalty(J: np.ndarray, g: np.ndarray, h: np.ndarray, r: float) -> np.ndarray:
        """F(x, r) = J + r Σ (min(0, g_i)² + h_j²) of an evaluation (J, g, h)."""
        return J + r * (np.sum(np.minimum(g, 0.0) ** 2, -1) + np.sum(h**2, -1))

    def violation(self, g: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Worst violation in tolerances (≤ 1: every grid constraint met), (P,)."""
        return np.maximum(np.max(-g / self.g_tol, -1, initial=0.0),
                          np.max(np.abs(h) / self.h_tol, -1, initial=0.0))

    @staticmethod
    def scaled_violation(g: np.ndarray, h: np.ndarray) -> np.ndarray:
        """Worst violation in the solver's units (constraints.scales), (P,)."""
        return np.maximum(np.max(-g, -1, initial=0.0), np.max(np.abs(h), -1, initial=0.0))


def _progress(stage: str, it: int, J: float, viol: float) -> None:
    print(f"  [{stage}] iteration {it:4d}  J = {J:10.3f}  worst violation = {viol:.4g} "
          "tolerances", file=sys.stderr, flush=True)


class _StartPool:
    """Distinct feasible-ish candidates seen by level 1: each the best J of its neighbourhood
    (|Δx| ≤ `distinct` × the search box's half-width, in every coordinate)."""

    def __init__(self, stage: Stage, half_width: np.ndarray):
        self.stage, self.half_width = stage, half_width
        self.x, self.J, self.viol = [], [], []

    def offer(self, X: np.ndarray, J: np.ndarray, viol: np.ndarray) -> None:
        for k in np.flatnonzero(viol <= self.stage.feasible_ish):
            near = [i for i, x in enumerate(self.x)
                    if np.max(np.abs(x - X[k]) / self.half_width) <= self.stage.distinct]
            if not near:
                self.x.append(X[k].copy()), self.J.append(J[k]), self.viol.append(viol[k])
            elif J[k] < self.J[near[0]]:
                self.x[near[0]], self.J[near[0]], self.viol[near[0]] = X[k].copy(), J[k], viol[k]

    def best(self) -> list[int]:
        return sorted(range(len(self.x)), key=lambda i: self.J[i])


def search_box(obj: Objective, stage: Stage, centre: np.ndarray) -> np.ndarray:
    """Half-widths of level 1's box about `centre`: knots, q̇1(0), a free q(T)."""
    names = obj.layout.names
    return np.array([stage.rate_range if n.startswith("dq") else
                     stage.boundary_range if n.endswith("(T)") else stage.knot_range
                     for n in names])


def _latin_hypercube(rng: np.random.Generator, n: int, d: int) -> np.ndarray:
    """n points in [0, 1)^d, one in each of n equal slices of every axis (McKay et al. 1979)."""
    return (np.argsort(rng.random((d, n)), axis=1).T + rng.random((n, d))) / n


def _global_search(config: Config, stage: Stage, x0: np.ndarray | None,
                   rng: np.random.Generator):
    """Level 1: scipy's differential evolution on the penalty (coarse grid `stage.grid`) in the
    box about x0 (None: the guess), until `stage.enough_starts` distinct feasible-ish candidates
    are held. → (starts, record parts)."""
    obj = Objective(config, stage.grid)
    centre = obj.start if x0 is None else np.asarray(x0, dtype=float)
    half = search_box(obj, stage, centre)
    lo, hi = centre - half, centre + half
    init = lo + (hi - lo) * _latin_hypercube(rng, stage.population, obj.layout.size)
    init[0] = centre
    pool = _StartPool(stage, half)
    generations = max(1, stage.max_evaluations // stage.population - 1)
    history = []

    def penalty(X):
        J, g, h = obj.evaluate(X.T)
        pool.offer(X.T, J, obj.scaled_violation(g, h))
        return obj.penalty(J, g, h, stage.penalty)

    def callback(intermediate_result):
        history.append(intermediate_result.fun)
        it = len(history)
        if it % 10 == 0 or it == 1:
            print(f"  [differential_evolution] generation {it:4d}  best F = "
                  f"{intermediate_result.fun:11.3f}  distinct feasible-ish starts {len(pool.x)}",
                  file=sys.stderr, flush=True)
        stalled = it > stage.stall_generations and \
            history[-stage.stall_generations - 1] - intermediate_result.fun <= \
            1e-6 * abs(intermediate_result.fun)
        return stalled or len(pool.x) >= stage.enough_starts

    res = optimize.differential_evolution(
        penalty, list(zip(lo, hi)), init=init, maxiter=generations,
        recombination=stage.recombination, mutation=stage.mutation, tol=0.0, atol=0.0,
        polish=False, vectorized=True, updating="deferred", rng=rng, callback=callback)
    order = pool.best()
    starts = [pool.x[i] for i in order]
    origins = [f"level 1 candidate (J = {pool.J[i]:.1f}, scaled violation {pool.viol[i]:.3g})"
               for i in order]
    for k in np.argsort(res.population_energies):  # too few: distinct best of the population
        if len(starts) >= stage.enough_starts:
            break
        x = res.population[k]
        if all(np.max(np.abs(x - s) / half) > stage.distinct for s in starts):
            starts.append(x)
            origins.append(f"level 1 population rank {k + 1} (penalty "
                           f"{res.population_energies[k]:.4g}, not feasible-ish)")
    reason = ("enough distinct feasible-ish starts" if len(pool.x) >= stage.enough_starts
              else "stalled or out of evaluations")
    contribution = {"grid": obj.nodes, "generations": int(res.nit),
                    "feasible_ish_starts": len(pool.x), "stopped": reason,
                    "best_penalty": float(res.fun)}
    return starts, origins, int(res.nit), obj.nfev, contribution


class _Cache:
    """Values and Jacobians once per x for the solver's separate fun/jac/constraint calls."""

    def __init__(self, obj: Objective):
        self.obj = obj
        self.x_value = self.x_jac = None

    def values(self, x):
        if self.x_value is None or not np.array_equal(x, self.x_value):
            J, g, h = self.obj.evaluate(np.asarray(x, float)[None])
            self.x_value, self.v = np.array(x), (J[0], g[0], h[0])
        return self.v

    def jacobians(self, x):
        if self.x_jac is None or not np.array_equal(x, self.x_jac):
            self.x_jac, self.j = np.array(x), self.obj.jacobians(x)
        return self.j


def local_solve(obj: Objective, stage: Stage, x0: np.ndarray, precondition: bool = False,
                keep_best: bool = False):
    """Level 2: constrained gradient-based solve with exact Jacobians; cost scaled by J(x0).
    `precondition`: solved in z with x = x0 + S z, S = L⁻ᵀ for the Cholesky factor L of
    H = H_GN(x0)/J0 + ε·mean(diag)·I (`_GN_REGULARISATION`), so that the quasi-Newton's first
    guess of the Hessian, the identity in z, is J's Gauss–Newton Hessian at x0 (near an optimum,
    as a warm start is, most of the curvature: a few iterations instead of ~D).
    `keep_best` (SLSQP; the transitions'): the result is the iterate of lowest J among those
    that meet every grid constraint (≤ 1 tolerance), if any and unless the last is better, and
    the solve stops as diverged once an iterate is `_DIVERGED` tolerances over after one met
    them all, or as lost after `_LOST` iterations in a row each over `_FAR` times the least
    violation of the iterates before (at least 1), none having met them all.
    Measured (rabbit-free's small library, 0.8 → 0.7 m/s in 2 steps, homotopy 0.75 → 0.78):
    SLSQP met every row at its second iteration, J = 968.1, then stepped |z| = 4.9 away and
    ended 'Inequality constraints incompatible' at J = 72845, 8.45e3 tolerances over; and
    (rabbit-free, 1.4 → 0.8 m/s in 3 steps, the last homotopy step) two solves that met no row
    wandered 300–1e5 tolerances over (its first iterates 78.5 and 21.7) at 1–1.5 s an iteration
    in SLSQP's own QP, and ended after 41 and 46 iterations, 60 s and 88 s; the step halved was
    met in 14 iterations of 0.15 s. Lost after 8 iterations: the chain's 158 s → 53 s, the same
    J; after 5: rabbit-free's whole schedule 0.6, 1.0, 1.4, 0.8 m/s 2 min 2 s → 1 min 29 s, the
    same chains (J within 1.2 %), PASSED both."""
    cache = _Cache(obj)
    x0 = np.asarray(x0, dtype=float)
    J0 = max(float(cache.values(x0)[0]), 1.0)
    scaling = _gauss_newton_scaling(obj, x0, J0) if precondition else None
    x_of = (lambda z: z) if scaling is None else (lambda z: x0 + scaling @ z)
    kept = {"z": None, "J": np.inf, "least": np.inf, "far": 0}

    def best(z):
        J, g, h = cache.values(x_of(z))
        violation = obj.violation(g[None], h[None])[0]
        kept["far"] = kept["far"] + 1 if violation > _FAR * max(1.0, kept["least"]) else 0
        kept["least"] = min(kept["least"], violation)
        if violation <= 1.0 and J < kept["J"]:
            kept.update(z=np.array(z), J=J)
        elif kept["z"] is not None and violation > _DIVERGED:
            raise StopIteration
        elif kept["z"] is None and kept["far"] >= _LOST:
            raise StopIteration

    res = _solve(cache, stage, x0, J0, scaling, best if keep_best else None)
    z, message = res.x, res.message
    if keep_best and kept["z"] is not None:
        with contextlib.suppress(StopIteration):
            best(z)
        if not np.array_equal(kept["z"], z):
            z, message = kept["z"], f"{message} (kept: the best iterate that met every row)"
    return x_of(z), int(res.nit), message


_DIVERGED = 1e3  # tolerances: an iterate this far over after one that met every row has diverged
_FAR, _LOST = 10.0, 5  # a solve that meets no row, _LOST iterations in a row _FAR times its
#                        least violation so far over, is lost
_GN_REGULARISATION = 1e-5  # ε: H_GN is singular in directions J does not see (e.g. a knot of q1)


def _gauss_newton_scaling(obj: Objective, x0: np.ndarray, J0: float) -> np.ndarray:
    """S = L⁻ᵀ with L Lᵀ = H_GN(x0)/J0 + ε·mean(diag)·I (see `local_solve`)."""
    H = obj.gauss_newton(x0) / J0
    H = H + _GN_REGULARISATION * np.trace(H) / len(H) * np.eye(len(H))
    return np.linalg.inv(np.linalg.cholesky(H)).T


def _solve(cache: _Cache, stage: Stage, x0: np.ndarray, J0: float, S: np.ndarray | None,
           callback=None):
    """One SLSQP or trust-constr solve; in z with x = x0 + S z if a scaling S is given;
    callback(z) after each SLSQP iteration, if given (StopIteration stops it)."""
    if S is None:
        x_of, z0, back = (lambda z: z), x0, (lambda a: a)
    else:
        x_of, z0, back = (lambda z: x0 + S @ z), np.zeros_like(x0), (lambda a: a @ S)
    fun, jac = (lambda z: cache.values(x_of(z))[0] / J0), \
        (lambda z: back(cache.jacobians(x_of(z))[0]) / J0)
    g, gjac = (lambda z: cache.values(x_of(z))[1]), (lambda z: back(cache.jacobians(x_of(z))[1]))
    h, hjac = (lambda z: cache.values(x_of(z))[2]), (lambda z: back(cache.jacobians(x_of(z))[2]))
    if stage.method == "slsqp":
        return optimize.minimize(
            fun, z0, jac=jac, method="SLSQP", callback=callback,
            constraints=[{"type": "ineq", "fun": g, "jac": gjac},
                         {"type": "eq", "fun": h, "jac": hjac}],
            options={"maxiter": stage.maxiter, "ftol": stage.tol * 1e-3})
    flat = lambda x, v: np.zeros((x.size, x.size))  # noqa: E731  constraint curvature ignored
    return optimize.minimize(
        fun, z0, jac=jac, method="trust-constr", hess=optimize.BFGS(),
        constraints=[optimize.NonlinearConstraint(g, 0.0, np.inf, jac=gjac, hess=flat),
                     optimize.NonlinearConstraint(h, 0.0, 0.0, jac=hjac, hess=flat)],
        options={"maxiter": stage.maxiter, "gtol": 1e-8, "barrier_tol": 1e-8, "xtol": 1e-10,
                 "verbose": 0})


def _best_local(obj: Objective, stage: Stage, starts, origins, precondition: bool = False,
                keep_best: bool = False):
    """Level 2 from each start; the best feasible result wins (else the least violating)."""
    best, fates = None, []
    for k, (x0, origin) in enumerate(zip(starts, origins)):
        t0 = time.perf_counter()
        J_start, g, h = obj.evaluate(np.asarray(x0, float)[None])
        x, nit, message = local_solve(obj, stage, np.asarray(x0, float), precondition, keep_best)
        J, g2, h2 = obj.evaluate(x[None])
        viol = float(obj.violation(g2, h2)[0])
        fates.append({"start": origin, "J_start": float(J_start[0]),
                      "violation_start": float(obj.violation(g, h)[0]), "J": float(J[0]),
                      "violation": viol, "iterations": nit,
                      "wall_time": time.perf_counter() - t0})
        print(f"  [{stage.method}] start {k + 1}/{len(starts)} ({origin}): J = {J[0]:.3f}, "
              f"worst violation = {viol:.3g} tolerances, {nit} iterations",
              file=sys.stderr, flush=True)
        key = (viol > 1.0, float(J[0]) if viol <= 1.0 else viol)
        if best is None or key < best[0]:
            best = (key, x, nit, message, k)
    _, x, nit, message, k = best
    scaling = "Gauss–Newton Hessian of J at each start" if precondition else "none"
    return x, nit, message, {"starts": fates, "winner": k + 1, "scaling": scaling}


def _winner_violation(contribution: dict) -> float:
    """The worst grid violation of `_best_local`'s result [tolerances], from its record."""
    return contribution["starts"][contribution["winner"] - 1]["violation"]


def optimise(config: Config, x0: np.ndarray | None = None, *, origin: str = "given x0",
             precondition: bool = False, keep_best: bool = False) -> OptimiseResult:
    """Run the stages of `config.optimiser.stages` in order, each from the last's result (level
    1 always about x0 or the guess); a stage with `when: infeasible` only if the stage before it
    ended with a row unmet. The result is the best stage's (feasible, then least J; else least
    violation). Seeded by `optimiser.seed`. `x0`, if given (a neighbour's solution in this
    layout; `origin` says which in the record), centres level 1's search and is its first
    member, or is level 2's start. `precondition`: level 2 in the Gauss–Newton scaling of
    `local_solve` (without it, a level 2 whose every start ends infeasible is solved again in
    that scaling: measured, `rabbit-free` with a 0.15 friction margin, its 1.0 m/s cold solve
    14816 at 1.92e3 tolerances over, scaled 1030.8, met); `keep_best`: its best iterate
    (`local_solve`). Raises ConfigError for a fixed boundary that is not one periodic step."""
    bd.check(config.robot, config.problem)
    rng = np.random.default_rng(config.optimiser.seed)
    lay = tj.of_config(config)
    records, xs, start = [], [], time.perf_counter()
    starts = None if x0 is None else [np.asarray(x0, dtype=float)]
    origins = None if x0 is None else [origin]
    final = Objective(config)
    n = len(config.optimiser.stages)
    for i, stage in enumerate(config.optimiser.stages):
        if stage.when == "infeasible" and records and records[-1].success:
            print(f"stage {i + 1}/{n}: {stage.method} not needed (stage {len(records)} met every "
                  "row)", file=sys.stderr, flush=True)
            continue
        print(f"stage {i + 1}/{n}: {stage.method} ({lay.size} variables, {lay.formulation} "
              f"formulation, {config.problem.boundary} boundary)", file=sys.stderr, flush=True)
        t0 = time.perf_counter()
        if stage.method == "differential_evolution":
            starts, origins, nit, nfev, contribution = _global_search(config, stage, x0, rng)
            x, message = starts[0], "population search finished"
        else:
            final.nfev = 0
            if starts is None:
                starts, origins = [final.start], ["straight line"]
            x, nit, message, contribution = _best_local(final, stage, starts[:stage.starts],
                                                        origins[:stage.starts], precondition,
                                                        keep_best)
            if not precondition and _winner_violation(contribution) > 1.0:  # the scaled solve
                print(f"  [{stage.method}] no start met every row: again in the Gauss–Newton "
                      "scaling", file=sys.stderr, flush=True)
                again = _best_local(final, stage, starts[:stage.starts], origins[:stage.starts],
                                    True, keep_best)
                if _winner_violation(again[3]) <= 1.0:
                    x, nit, message, contribution = again
                    contribution = {**contribution, "unscaled": "no start met every row"}
            nfev = final.nfev
            starts, origins = [x], [f"stage {i + 1}"]
        if stage.when == "infeasible" and records:
            contribution = {**contribution, "ran because": f"stage {len(records)} ended "
                            f"{records[-1].max_violation:.3g} tolerances over"}
        J, g, h = final.evaluate(np.asarray(x, float)[None])
        viol = float(final.violation(g, h)[0])
        records.append(StageRecord(stage.method, nfev, nit, float(J[0]), viol, viol <= 1.0,
                                   str(message), time.perf_counter() - t0, contribution))
        xs.append(np.asarray(x, float))
        _progress(stage.method, nit, float(J[0]), viol)
    k = min(range(len(records)), key=lambda i: (not records[i].success, records[i].J if
                                               records[i].success else records[i].max_violation,
                                               -i))  # ties: the later stage's
    return OptimiseResult(x=xs[k], J=records[k].J, max_violation=records[k].max_violation,
                          stages=tuple(records), wall_time=time.perf_counter() - start)


def local_stage(config: Config) -> Stage:
    """The config's last gradient-based stage (slsqp or trust-constr): a warm start's level 2
    (`refine`, multistep.py's homotopy)."""
    local = [s for s in config.optimiser.stages if s.method != "differential_evolution"]
    if not local:
        raise ConfigError("optimiser.stages: a warm start needs a gradient-based stage "
                          "(slsqp or trust-constr)")
    return dataclasses.replace(local[-1], when="always")


def refine(config: Config, x0: np.ndarray, origin: str = "given x0",
           keep_best: bool = False) -> OptimiseResult:
    """Level 2 alone from x0 (a warm start, e.g. a neighbouring speed's optimum in this layout;
    `origin` names it in the record): the config's last gradient-based stage, from that one
    start, in the Gauss–Newton scaling at x0 (`local_solve`; `keep_best` as there)."""
    return optimise(level2_only(config), x0, origin=origin, precondition=True,
                    keep_best=keep_best)


def level2_only(config: Config) -> Config:
    """`config` with its last gradient-based stage alone, from one start (`local_stage`)."""
    stage = dataclasses.replace(local_stage(config), starts=1)
    return dataclasses.replace(config, optimiser=dataclasses.replace(config.optimiser,
                                                                     stages=(stage,)))
