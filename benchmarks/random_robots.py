"""Do the campaign's margins hold on robots that no setting was tuned on? N robots drawn from a
seed around `rabbit` (each link's mass, inertia and centre of mass × U[0.7, 1.3], its length ×
U[0.85, 1.15], the centre of mass kept inside the link; a free boundary, q(T) found), each
optimised (`mjgait optimise`) and stressed (`mjgait stress --quick` on the default axes, its
undisturbed walk among its cases, on the campaign executor: `--workers` local processes or a Dask
`--cluster`); prints each robot's boundaries and the share of the robots that meet each of issue
28's goals.

    python benchmarks/random_robots.py OUT [--robots 10] [--seed 0] [--workers N]
        [--cluster tcp://HOST:PORT]

OUT/robot-00 … hold each robot's run folder (gait, stress/). A robot whose gait the optimiser
does not find, or whose undisturbed walk is not regulated, counts as meeting no goal.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mjgait  # noqa: F401  first: the BLAS on one thread, as the CLI's (mjgait/__init__.py)
import numpy as np

from mjgait import api
from mjgait import config as cfg

import goals  # benchmarks/goals.py: issue 28's goals

GOALS = {name: goals.GOALS[name] for name in goals.DEFAULT_GOALS}  # the default axes'
LINKS = ("tibia", "femur", "trunk")


def robot(seed: int) -> dict:
    """The config (a dict as the YAML) of the robot drawn from `seed`."""
    rng = np.random.default_rng(seed)
    data = cfg.to_dict(cfg.load("rabbit"))
    data["name"] = f"random-{seed}"
    for link in LINKS:
        part = data["robot"][link]
        for key in ("mass", "inertia"):
            part[key] = float(part[key] * rng.uniform(0.7, 1.3))
        part["length"] = float(part["length"] * rng.uniform(0.85, 1.15))
        part["com"] = float(min(part["com"] * rng.uniform(0.7, 1.3), 0.9 * part["length"]))
    data["problem"]["boundary"] = "free"
    return data


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("--robots", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--cluster", default=None)
    args = parser.parse_args(argv)
    start = time.monotonic()
    met = {name: 0 for name in GOALS}
    print(f"{'robot':10s} {'J':>8s} {'walk':6s} " + " ".join(f"{n:>13s}" for n in GOALS), flush=True)
    for i in range(args.robots):
        folder = args.out / f"robot-{i:02d}"
        gait = api.optimise_gait(robot(args.seed * 1000 + i), out=folder, force=True)
        if not gait.success:
            print(f"robot-{i:02d}  no feasible gait (worst violation {gait.max_violation:.3g})")
            continue
        campaign = api.stress_gait(folder, quick=True, workers=args.workers,
                                   cluster=args.cluster, force=True)
        if not campaign.undisturbed_passes:
            print(f"robot-{i:02d} {gait.J:8.1f} FAILED (its undisturbed walk)")
            continue
        axes = campaign.axes
        cells = []
        for name in GOALS:
            ok = goals.meets(axes, name)
            met[name] += ok
            value = axes[name][GOALS[name][0]]
            cells.append(f"{'n/a' if value is None else format(value, '.4g'):>12s}"
                         f"{'*' if ok else ' '}")
        print(f"robot-{i:02d} {gait.J:8.1f} PASSED " + " ".join(cells), flush=True)
    print(f"share meeting each goal (* above; {args.robots} robots, seed {args.seed}, "
          f"{time.monotonic() - start:.0f} s):")
    for name, (verdict, goal) in GOALS.items():
        print(f"  {name:14s} {verdict:9s} goal {goal:g}: {met[name]} of {args.robots}")


if __name__ == "__main__":
    main()
