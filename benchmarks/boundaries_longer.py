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
from mjgait.sim import disturb, validate
from mjgait.sim import simulate as sm


def _disturbances(name: str, value: float, entry: dict, seeds: list[int]):
    """The disturbances of one magnitude (stress._cases: one, or one a seed)."""
    D = disturb.Disturbance
    if name == "basin":
        return [D(basin_radius=value, basin_seed=s) for s in seeds]
    if name == "rough":
        return [D(rough=value, rough_seed=s) for s in seeds]
    if name == "noise":
        return [D(noise=value, noise_seed=s) for s in seeds]
    return [D(**{stress_axes.FLAGS[name]: value})]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", type=Path)
    parser.add_argument("--factor", type=float, default=3.0)
    args = parser.parse_args(argv)
    data = runio.read_yaml(args.run / "stress" / "stress.yaml")
    walker = validate.walkable(args.run)
    config = walker.config
    settings = config.stress
    quick = data["quick"]
    n_basin = settings.quick_samples if quick else settings.basin_samples
    n_seeded = settings.quick_samples if quick else settings.samples
    basin, seeded = stress.sample_seeds(data["seed"], n_basin), stress.sample_seeds(data["seed"],
                                                                                    n_seeded)
    print(f"{args.run}: each boundary walked {args.factor:g}× the campaign's longest walk of its "
          "axis")
    print(f"{'axis':14s} {'verdict':10s} {'value':>10s} {'steps':>6s} {'passes':>7s} "
          f"{'spread':>8s} {'recovered in':>13s}")
    held = True
    confirm = data["criterion"]["confirm_factor"]
    for name, entry in data["axes"].items():
        for verdict in stress_axes.VERDICTS:
            value, confirmed = entry[verdict], entry["confirmed_steps"][verdict]
            if value is None or confirmed is None:
                continue
            steps = int(math.ceil(args.factor * round(confirmed / confirm)))
            seeds = basin if name == "basin" else seeded
            walks = [sm.simulate(config, walker.gait, steps=steps, progress=False,
                                 disturbance=d, model=walker.model)
                     for d in _disturbances(name, value, entry, seeds)]
            ok = [w.summary["survival"][verdict] for w in walks]
            passes = (sum(ok) >= -(-settings.share * len(ok) // 1) if name in stress_axes.SEEDED
                      else all(ok))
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
