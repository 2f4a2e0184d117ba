"""Optimiser speed and results: `python benchmarks/bench_optimise.py [REPEATS] [--ipopt PYTHON]`.

Prints (medians of REPEATS runs, the machine being shared):
- the whole `mjgait optimise rabbit-paper` process, and which heavy modules its import pulls in
  (none of mujoco, rerun, matplotlib); with `--ipopt PYTHON` (a Python with casadi and numpy, no
  dependency of mjgait) beside the whole process of an off-the-shelf CasADi/IPOPT collocation of
  the same problem (benchmarks/ipopt_collocation.py), the two run in turn, and their ratio
  (target ≤ 1.0); then the whole `mjgait library rabbit-free --no-simulate` command (10 speeds)
  beside IPOPT's continuation over the same speeds, and their ratio (target ≤ 1.6 s);
- level 2 alone from the straight line (target ≤ 0.15 s), beside the same solve with the central
  differences it used before (2D + 1 evaluations a Jacobian): their ratio is load-independent;
- J of the default problem (`rabbit`) and of the paper's (`rabbit-paper`; both Table 4's fixed
  boundary, degree 4), and of the free boundary (`rabbit-free`) at degrees 4 and 6 (target
  ≤ 1.02 J*, J_STAR_FREE), each with its dense constraint check;
- batched M, C, G evaluations per second (target ≥ 10⁶).
`python benchmarks/bench_optimise.py --problem CONFIG PATH [GRID]` instead writes the collocation's
PROBLEM.json of CONFIG (`problem_data`; GRID nodes, else its optimiser.grid) to PATH.
"""

from __future__ import annotations

import dataclasses
import json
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
from mjgait.physics import boundary as bd
from mjgait.physics import impact as im

J_STAR_FREE = 1033.3  # N²·m²·s, issue 9's free-trajectory reference (L = 0.5 m, 1.0 m/s)
_FD_STEP = 1e-6


def _median_time(f, repeats: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def _wall(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - start


def problem_data(config: cfg.Config, path: Path) -> None:
    """PROBLEM.json of ipopt_collocation.py: the model's constants and the problem (a free
    boundary's q(T) guess as q_final)."""
    model = md.build(config.robot)
    problem = dataclasses.asdict(config.problem)
    if config.problem.boundary == "free":
        problem["q_final"] = bd.guess(model, config.problem).tolist()
    data = {"A": md.A.tolist(), "B": model.B.tolist(), "w": model.w.tolist(),
            "inertia": model.inertia.tolist(), "total_mass": model.total_mass,
            "swing_coef": model.point_coef[md.POINTS.index("swing_foot")].tolist(),
            "gravity": model.gravity, "foot_radius": model.foot_radius, "R": im.R.tolist(),
            "grid": config.optimiser.grid, "problem": problem}
    path.write_text(json.dumps(data))


def _versus(label: str, ours: list[str], theirs: list[str] | None, repeats: int) -> None:
    """Two whole processes run in turn REPEATS times: medians and their ratio."""
    mine, other = [], []
    for _ in range(repeats):
        mine.append(_wall(ours))
        if theirs:
            other.append(_wall(theirs))
    a = statistics.median(mine)
    if not theirs:
        print(f"{label}: {a:.2f} s median of {repeats}; IPOPT: n/a (no --ipopt PYTHON)")
        return
    b = statistics.median(other)
    print(f"{label}: {a:.2f} s against IPOPT's {b:.2f} s, medians of {repeats} in turn "
          f"(ratio {a / b:.2f})")


def bench_process(repeats: int, ipopt: str | None) -> None:
    code = ("import sys; from mjgait import cli; from mjgait.physics import model; "
            "from mjgait.design import gait, optimise, solution, trajectory; "
            "print([m for m in ('mujoco', 'rerun', 'matplotlib') if m in sys.modules])")
    heavy = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True).stdout.strip()
    imports = "from mjgait import cli; from mjgait.design import gait, optimise, solution"
    start_up = statistics.median(_wall([sys.executable, "-c", imports]) for _ in range(repeats))
    print(f"imports of `mjgait optimise`: {start_up:.2f} s median of {repeats}; heavy modules "
          f"imported: {heavy}")
    script = str(Path(__file__).with_name("ipopt_collocation.py"))
    with tempfile.TemporaryDirectory() as tmp:
        paper, free = Path(tmp) / "paper.json", Path(tmp) / "free.json"
        problem_data(cfg.load("rabbit-paper"), paper)
        problem_data(cfg.load("rabbit-free"), free)
        ours = [sys.executable, "-m", "mjgait.cli", "optimise", "rabbit-paper", "--force",
                "--out", str(Path(tmp) / "run")]
        _versus("whole `mjgait optimise rabbit-paper` process (target ratio ≤ 1.0)", ours,
                ipopt and [ipopt, script, str(paper)], repeats)
        speeds = [f"{v:g}" for v in (1.0, 1.1, 1.2, 1.3, 1.4, 0.9, 0.8, 0.7, 0.6, 0.5)]
        ours = [sys.executable, "-m", "mjgait.cli", "library", "rabbit-free", "--no-simulate",
                "--force", "--out", str(Path(tmp) / "library")]
        _versus("whole `mjgait library rabbit-free --no-simulate` (10 speeds; target ≤ 1.6 s)",
                ours, ipopt and [ipopt, script, str(free), *speeds], repeats)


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
    args = sys.argv[1:]
    if args[:1] == ["--problem"]:
        config = cfg.load(args[1])
        if len(args) > 3:
            config = dataclasses.replace(config, optimiser=dataclasses.replace(
                config.optimiser, grid=int(args[3])))
        problem_data(config, Path(args[2]))
        sys.exit(0)
    ipopt = args.pop(args.index("--ipopt") + 1) if "--ipopt" in args else None
    args = [a for a in args if a != "--ipopt"]
    repeats = int(args[0]) if args else 5
    default = cfg.load("rabbit")
    bench_process(repeats, ipopt)
    bench_level2(default, repeats)
    bench_results()
    bench_dynamics(default)
