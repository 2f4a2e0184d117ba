"""How often each way of running the optimiser finds the optimum, over seeds (issue 31).

    python benchmarks/seeds.py [CONFIG …] [--seeds N] [--free-speeds 0.8,1.0,1.2]

For each config (default: every shipped one, and rabbit-free at the free-speed list) and seeds
1 … N, five methods:
  default      the config's stages as shipped (level 2 from the guess; the two levels after it
               only if it ends infeasible)
  both         the two levels: level 1 (the config's differential evolution), then level 2 from
               its starts, whatever level 2 alone would have found
  level2       level 2 alone from the default guess (the straight line): LEVEL2_RUNS runs, as
               it does not depend on the seed
  random       level 2 from random starts in level 1's search box, one after another, until the
               median wall time of `both` on that config is spent; the best feasible kept
  annealing    scipy's dual_annealing on level 1's penalty in the same box and budget of
               evaluations, then level 2 from its best point
Per config and method it prints the share of seeds that end feasible (every row within its
tolerance) with J within 1 % of the best J any run found, the feasible J's range and the median
wall time. The optimiser's own progress lines are silenced.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import time

import numpy as np
from scipy import optimize

from mjgait import config as cfg
from mjgait.design import optimise as op

WITHIN = 0.01  # of the best J: a run that found the optimum
LEVEL2_RUNS = 3  # level 2 alone does not depend on the seed: its time is the median of 3 runs


@dataclasses.dataclass(frozen=True)
class Run:
    J: float
    feasible: bool
    seconds: float


def _quiet(f, *args, **kwargs):
    with contextlib.redirect_stderr(io.StringIO()):
        return f(*args, **kwargs)


def _seeded(config: cfg.Config, seed: int) -> cfg.Config:
    return dataclasses.replace(config, optimiser=dataclasses.replace(config.optimiser, seed=seed))


def _with_stages(config: cfg.Config, stages) -> cfg.Config:
    return dataclasses.replace(config, optimiser=dataclasses.replace(config.optimiser,
                                                                     stages=tuple(stages)))


def _two_levels(config: cfg.Config) -> cfg.Config:
    """The config's stages from its level 1 on, each run whatever the stage before found."""
    stages = config.optimiser.stages
    first = [s.method for s in stages].index("differential_evolution")
    return _with_stages(config, [dataclasses.replace(s, when="always") for s in stages[first:]])


def _timed(config: cfg.Config, x0=None, origin: str = "given x0") -> Run:
    t = time.perf_counter()
    r = _quiet(op.optimise, config, x0, origin=origin)
    return Run(float(r.J), bool(r.max_violation <= 1.0), time.perf_counter() - t)


def default(config: cfg.Config, seed: int, budget: float) -> Run:
    return _timed(_seeded(config, seed))


def both(config: cfg.Config, seed: int, budget: float) -> Run:
    return _timed(_seeded(_two_levels(config), seed))


def level2(config: cfg.Config, seed: int, budget: float) -> Run:
    return _timed(op.level2_only(config))


def _box(config: cfg.Config):
    """(lo, hi) of level 1's search box about the straight line, level 1's stage and its
    objective (on level 1's grid)."""
    stage = _two_levels(config).optimiser.stages[0]
    obj = op.Objective(config, stage.grid)
    half = op.search_box(obj, stage, obj.start)
    return obj.start - half, obj.start + half, stage, obj


def random_starts(config: cfg.Config, seed: int, budget: float) -> Run:
    rng = np.random.default_rng(seed)
    lo, hi, _, _ = _box(config)
    one, t, best = op.level2_only(config), time.perf_counter(), None
    while best is None or time.perf_counter() - t < budget:
        run = _timed(one, lo + (hi - lo) * rng.random(lo.size), origin="random")
        if best is None or (run.feasible, -run.J) > (best.feasible, -best.J):
            best = run
    return dataclasses.replace(best, seconds=time.perf_counter() - t)


def annealing(config: cfg.Config, seed: int, budget: float) -> Run:
    t = time.perf_counter()
    lo, hi, stage, obj = _box(config)

    def penalty(x):
        J, g, h = obj.evaluate(x[None])
        return float(obj.penalty(J, g, h, stage.penalty)[0])

    res = optimize.dual_annealing(penalty, list(zip(lo, hi)), maxfun=stage.max_evaluations,
                                  rng=np.random.default_rng(seed), no_local_search=True)
    r = _timed(op.level2_only(config), res.x, origin="dual annealing")
    return dataclasses.replace(r, seconds=time.perf_counter() - t)


METHODS = {"default": default, "both": both, "level2": level2, "random": random_starts,
           "annealing": annealing}


def _configs(names: list[str], free_speeds: list[float]) -> dict[str, cfg.Config]:
    out = {name: cfg.load(name) for name in names}
    free = cfg.load("rabbit-free")
    for v in free_speeds:
        problem = dataclasses.replace(free.problem, speed=v)
        out[f"rabbit-free at {v:g} m/s"] = dataclasses.replace(free, problem=problem)
    return out


def study(config: cfg.Config, seeds: int) -> dict[str, list[Run]]:
    runs = {name: [METHODS[name](config, s, 0.0) for s in range(1, seeds + 1)]
            for name in ("default", "both")}
    budget = float(np.median([r.seconds for r in runs["both"]]))
    runs["level2"] = [level2(config, 0, budget) for _ in range(LEVEL2_RUNS)]  # deterministic
    for name in ("random", "annealing"):
        runs[name] = [METHODS[name](config, s, budget) for s in range(1, seeds + 1)]
    return runs


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configs", nargs="*", default=cfg.builtin_names())
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--free-speeds", default="0.8,1.0,1.2")
    args = parser.parse_args(argv)
    speeds = [float(v) for v in args.free_speeds.split(",") if v]
    print(f"{'config':28s} {'method':10s} {'found':>7s} {'J min':>10s} {'J max':>10s} "
          f"{'median s':>9s}")
    for name, config in _configs(args.configs, speeds).items():
        runs = study(config, args.seeds)
        feasible = [r.J for rs in runs.values() for r in rs if r.feasible]
        best = min(feasible, default=np.inf)
        for method, rs in runs.items():
            ok = [r.J for r in rs if r.feasible]
            found = sum(r.feasible and r.J <= best * (1 + WITHIN) for r in rs)
            span = (f"{min(ok):10.2f} {max(ok):10.2f}" if ok else f"{'-':>10s} {'-':>10s}")
            print(f"{name:28s} {method:10s} {found:3d}/{len(rs):<3d} {span} "
                  f"{np.median([r.seconds for r in rs]):9.2f}", flush=True)


if __name__ == "__main__":
    main()
