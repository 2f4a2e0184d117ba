"""Does each survived boundary of a campaign hold when walked longer? Every axis's `survived`
(and `regulated`) value of RUN/stress/stress.yaml walked again, FACTOR (default 3) times as many
steps as the campaign walked that boundary's case (stress.yaml's confirmed_steps over the
campaign's confirm_factor; a seeded axis on each of its seeds), judged by the same criterion
(metrics.survival); prints, per axis and verdict, whether it still passes, its last five steps'
spread and the steps it took to recover. At FACTOR 3 it walks again what the campaign's
confirmation walked; a larger FACTOR asks more.

    python benchmarks/boundaries_longer.py RUN [--factor 3]

Issue 28's Done-when: every boundary the docs quote survives, and settles, walked three times as
long as the campaign walked it.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from mjgait import runio
from mjgait.campaigns import stress, stress_axes
from mjgait.sim import validate
from mjgait.sim import simulate as sm


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--factor", type=float, default=3.0)
    args = parser.parse_args(argv)
    data = runio.read_yaml(args.run / "stress" / "stress.yaml")
    walker = validate.walkable(args.run)
    config = walker.config
    mu0, dt = config.problem.mu, config.simulation.timestep
    seeds = stress.samples(config.stress, data["seed"], data["quick"])
    print(f"{args.run}: each boundary walked {args.factor:g}× the campaign's walk of its case")
    print(f"{'axis':14s} {'verdict':10s} {'value':>10s} {'steps':>6s} {'passes':>7s} "
          f"{'spread':>8s} {'recovered in':>13s}")
    held = True
    confirm = data["criterion"]["confirm_factor"]
    for name, entry in data["axes"].items():
        axis = stress_axes.AXES[name]
        for verdict in stress_axes.VERDICTS:
            value, confirmed = entry[verdict], entry["confirmed_steps"][verdict]
            if value is None or confirmed is None:
                continue
            steps = int(math.ceil(args.factor * round(confirmed / confirm)))
            cases = stress.magnitude_cases(name, axis.magnitude(name, value, mu0, dt), "", "",
                                           mu0, dt, seeds)
            walks = [sm.simulate(config, walker.gait, steps=steps, progress=False,
                                 disturbance=c.disturbance, model=walker.model) for c in cases]
            ok = [w.summary["survival"][verdict] for w in walks]
            passes = stress.share_passes(name, ok, seeds.share)
            spread = max((w.summary["survival"]["checks"]["cycle_spread"]["value"] or float("inf"))
                         for w, good in zip(walks, ok) if good or not any(ok))
            recover = [w.summary["survival"]["cost"]["steps_to_recover"] for w in walks]
            worst = max((r for r in recover if r is not None), default=None)
            held = held and passes
            print(f"{name:14s} {verdict:10s} {value:10.4g} {steps:6d} {str(passes):>7s} "
                  f"{spread:8.4f} {'n/a' if worst is None else worst:>13}")
    print("every boundary holds" if held else "a boundary does NOT hold walked longer")
    return 0 if held else 1


if __name__ == "__main__":
    sys.exit(main())
