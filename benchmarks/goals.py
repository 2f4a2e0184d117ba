"""Issue 28's goals, robot by robot: each config's gait optimised (`mjgait optimise`) and stressed
on every goal's axis, the default axes (`mjgait stress D`) and the named ones (`mjgait stress D2
--axes rough,slope_up,slope_down,payload,noise`, in a copy D2 of the run folder), full campaigns;
prints each goal's boundary under its verdict and whether it is met (*).

    python benchmarks/goals.py OUT [CONFIG …] [--workers N]

OUT/CONFIG and OUT/CONFIG-named hold the run folders and their campaigns (default configs:
rabbit, rabbit-hardware, rabbit-variant). Run from another checkout (a `git worktree` of an
earlier commit, this file copied there) it measures that commit's controllers: the before
column of docs/stress.md's goals table.
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

from mjgait import api, runio

NAMED = "rough,slope_up,slope_down,payload,noise"
GOALS = {  # axis: (stress.yaml's verdict, goal in the flag's unit; μ at most, the rest at least)
    "step_down": ("survived", 0.08), "step_up": ("survived", 0.05),
    "trunk_mass": ("regulated", 1.5), "push_forward": ("survived", 30.0),
    "push_backward": ("survived", 40.0), "delay": ("survived", 0.005),
    "basin": ("survived", 0.4), "mu": ("survived", 0.37),  # μ: at most, rabbit's 0.369 before
    "rough": ("survived", 0.02),  # ±20 mm in 9 of 10 seeds (stress.share), 100 steps
    "slope_up": ("regulated", 3.0), "slope_down": ("regulated", 3.0),
    "payload": ("regulated", 10.0),
}
DEFAULT_GOALS = tuple(name for name in GOALS if name not in NAMED.split(","))


def meets(axes: dict, name: str) -> bool:
    """Whether stress.yaml's `axes` meet the goal of axis `name`."""
    verdict, goal = GOALS[name]
    value = axes[name][verdict]
    if value is None:
        return False
    return value <= goal if name == "mu" else abs(value) >= goal


def cell(axes: dict, name: str) -> str:
    value = axes[name][GOALS[name][0]] if name in axes else None
    return ("n/a" if value is None else format(value, ".4g")) + ("*" if name in axes
                                                                 and meets(axes, name) else "")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("configs", nargs="*", default=["rabbit", "rabbit-hardware",
                                                       "rabbit-variant"])
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args(argv)
    rows = {}
    for name in args.configs:
        start = time.monotonic()
        folder, named = args.out / name, args.out / f"{name}-named"
        api.optimise_gait(name, out=folder, force=True)
        if named.exists():
            shutil.rmtree(named)
        named.mkdir(parents=True)
        for f in (runio.GAIT_YAML, runio.GAIT_NPZ):
            shutil.copy(folder / f, named / f)
        default = api.stress_gait(folder, workers=args.workers, force=True)
        axes = {**default.axes,
                **api.stress_gait(named, workers=args.workers, axes=NAMED, force=True).axes}
        rows[name] = axes
        print(f"{name}: {time.monotonic() - start:.0f} s, undisturbed walk "
              f"{'regulated' if default.undisturbed_passes else 'NOT regulated'}", flush=True)
    print(f"{'goal':28s} " + " ".join(f"{n:>16s}" for n in rows))
    for name, (verdict, goal) in GOALS.items():
        print(f"{name + ' ' + verdict + ' ' + format(goal, 'g'):28s} "
              + " ".join(f"{cell(axes, name):>16s}" for axes in rows.values()))


if __name__ == "__main__":
    main()
