"""Optimiser speed and results: `python benchmarks/bench_optimise.py [REPEATS]`.

Prints (medians of REPEATS runs, the machine being shared):
- the whole `mjgait optimise` process for the default config (target ≤ 1.2 s), and which heavy
  modules its import pulls in (none of mujoco, rerun, matplotlib);
- level 2 alone from the straight line (target ≤ 0.15 s), beside the same solve with the central
  differences it used before (2D + 1 evaluations a Jacobian): their ratio is load-independent;
- J of the default problem (`rabbit`) and of the paper's (`rabbit-paper`; both Table 4's fixed
  boundary, degree 4), and of the free boundary (`rabbit-free`) at degrees 4 and 6 (target
  ≤ 1.02 J*, J_STAR_FREE), each with its dense constraint check;
- batched M, C, G evaluations per second (target ≥ 10⁶).
"""

from __future__ import annotations

import dataclasses
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from mjgait import config as cfg
from mjgait.design import constraints as cs
from mjgait.design import gait as gt
from mjgait.physics import model as md
from mjgait.design import optimise as op
from mjgait.design import solution
from mjgait.design import trajectory as tj

J_STAR_FREE = 1033.3  # N²·m²·s, issue 9's free-trajectory reference (L = 0.5 m, 1.0 m/s)
_FD_STEP = 1e-6


def _median_time(f, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def bench_process(repeats: int) -> None:
    def run():
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run([sys.executable, "-m", "mjgait.cli", "optimise", "--out",
                            str(Path(tmp) / "run")], check=True, capture_output=True)

    wall, _ = _median_time(run, repeats)
    code = ("import sys; from mjgait import cli; from mjgait.physics import model; "
            "from mjgait.design import gait, optimise, solution, trajectory; "
            "print([m for m in ('mujoco', 'rerun', 'matplotlib') if m in sys.modules])")
    heavy = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True).stdout.strip()
    imports = "from mjgait import cli; from mjgait.design import gait, optimise, solution"
    start_up, _ = _median_time(lambda: subprocess.run([sys.executable, "-c", imports], check=True),
                               repeats)
    print(f"whole `mjgait optimise` process (default config): {wall:.2f} s median of {repeats} "
          f"(target ≤ 1.2 s); of it imports {start_up:.2f} s; heavy modules imported: {heavy}")


class _CentralObjective(op.Objective):
    """The former gradients: one batched evaluation of 2D + 1 points (the baseline)."""

    def jacobians(self, x: np.ndarray):
        D = x.size
        J, g, h = self.evaluate(np.concatenate([x + _FD_STEP * np.eye(D),
                                                x - _FD_STEP * np.eye(D)]))
        d = lambda a: ((a[:D] - a[D:]) / (2 * _FD_STEP)).T  # noqa: E731
        return d(J[:, None])[0], d(g), d(h)


def bench_level2(config: cfg.Config, repeats: int) -> None:
    """Level 2 alone from the straight line (optimise.local_solve), exact Jacobians against
    central differences, each timed with its objective's construction."""
    stage = dataclasses.replace(op.local_stage(config), starts=1)

    def solve(kind):
        obj = kind(config)
        x, nit, _ = op.local_solve(obj, stage, obj.start)
        return nit, float(obj.evaluate(x[None])[0][0])

    exact, (nit, J) = _median_time(lambda: solve(op.Objective), repeats)
    central, (nit_c, J_c) = _median_time(lambda: solve(_CentralObjective), repeats)
    print(f"level 2 alone from the straight line: {exact:.3f} s (target ≤ 0.15 s), "
          f"{nit} iterations, J = {J:.2f}; with central differences "
          f"{central:.3f} s, {nit_c} iterations, J = {J_c:.2f} "
          f"(exact / central = {exact / central:.2f})")


def _dense(config: cfg.Config, result: op.OptimiseResult) -> tuple[float, bool, str]:
    model = md.build(config.robot)
    gait = gt.from_solution(model, tj.of_config(config), config.problem, result.x)
    worst = solution.check(model, config.problem, config.optimiser.formulation, gait)
    unmet = [k for k, v in cs.judge(worst).items() if not v["met"]]
    return float(cs.cost(gait.t, gait.tau)), not unmet, ", ".join(unmet) or "none"


def bench_results() -> None:
    for name, degree, reference in (("rabbit", 4, None), ("rabbit-paper", 4, None),
                                    ("rabbit-free", 4, J_STAR_FREE),
                                    ("rabbit-free", 6, J_STAR_FREE)):
        config = cfg.load(name)
        config = dataclasses.replace(config, optimiser=dataclasses.replace(config.optimiser,
                                                                           degree=degree))
        result = op.optimise(config)
        J, met, unmet = _dense(config, result)
        ratio = f" = {J / reference:.4f} J*" if reference else ""
        stages = ", ".join(f"{s.method} {s.wall_time:.2f} s" for s in result.stages)
        print(f"{name} ({config.problem.boundary} boundary) degree {degree}: J = {J:.2f}{ratio}; "
              f"every constraint met on the dense gait: {met} (unmet: {unmet}); {stages}")


def bench_dynamics(config: cfg.Config, batch: int = 100_000, repeats: int = 5) -> None:
    model = md.build(config.robot)
    rng = np.random.default_rng(0)
    q, dq = rng.uniform(-1, 1, (batch, 5)), rng.uniform(-3, 3, (batch, 5))
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        md.mass_matrix(model, q)
        md.coriolis(model, q, dq)
        md.gravity(model, q)
        best = min(best, time.perf_counter() - start)
    print(f"batched M, C, G: {batch / best:,.0f} states/s (batch {batch}, best of {repeats}; "
          "target ≥ 1,000,000)")


if __name__ == "__main__":
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    default = cfg.load("rabbit")
    bench_process(repeats)
    bench_level2(default, repeats)
    bench_results()
    bench_dynamics(default)
