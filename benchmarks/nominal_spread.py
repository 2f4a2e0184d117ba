"""How far apart are an undisturbed walk's steps? The survival verdict's settle tolerance
(stress.settle_tolerance, docs/stress.md) must be met with margin by every robot's own walk: per
run folder, its gait walked STEPS (60) steps undisturbed, and over every window of five steps
from step 10 on the largest and median spread of durations and lengths ((max − min) / mean, the
larger of the two) and the largest step-to-step growth (metrics.recovery), with the margin
settle_tolerance / worst spread. With --noise RAD …: the growth's margin under encoder noise
instead, each level walked on the campaign's 10 noise seeds (seed 0) until recovered and STEPS
long: the largest growth and how many walks pass 1 and metrics.GROWTH.

    python benchmarks/nominal_spread.py RUN [RUN …] [--steps 60] [--noise RAD …]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from mjgait.campaigns import stress
from mjgait.sim import disturb, metrics, validate
from mjgait.sim import simulate as sm


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--steps", type=int, default=60)
    parser.add_argument("--noise", type=float, nargs="*", default=[])
    args = parser.parse_args(argv)
    if args.noise:
        return noisy(args)
    print(f"{'run':18s} {'verdict':8s} {'worst spread':>12s} {'median':>8s} {'growth':>7s} "
          f"{'margin':>7s}")
    for run in args.runs:
        w = validate.walkable(run)
        r = sm.simulate(w.config, w.gait, steps=args.steps, progress=False, model=w.model)
        d, L, e = ([s[key] for s in r.steps] for key in ("duration", "length", "step_error"))
        ends = range(2 * metrics.LAST, len(d) + 1)
        spread = [max(metrics.spread(d[i - metrics.LAST:i]), metrics.spread(L[i - metrics.LAST:i]))
                  for i in ends]
        growth = [metrics.recovery(d[:i], L[:i], e[:i], 0, w.config.simulation.max_step_error)[1]
                  for i in ends]
        print(f"{run.name:18s} {r.summary['verdict']:8s} {max(spread):12.5f} "
              f"{np.median(spread):8.5f} {max(growth):7.3f} "
              f"{w.config.stress.settle_tolerance / max(spread):7.2f}")


def noisy(args) -> None:
    """The step-to-step growth (metrics.recovery) of noisy walks: --noise's levels on 10 seeds."""
    seeds = stress.sample_seeds(0, 10)
    print(f"{'run':18s} {'walks':>5s} {'growth max':>10s} {'> 1':>4s} {'> GROWTH':>8s}")
    for run in args.runs:
        w = validate.walkable(run)
        growth = [sm.simulate(w.config, w.gait, steps=steps, progress=False, model=w.model,
                              disturbance=disturb.Disturbance(noise=noise, noise_seed=seed)
                              ).summary["survival"]["checks"]["step_error_growth"]["value"]
                  for noise in args.noise for seed in seeds for steps in (None, args.steps)]
        growth = [g for g in growth if g is not None]
        print(f"{run.name:18s} {len(growth):5d} {max(growth):10.2f} "
              f"{sum(g > 1 for g in growth):4d} {sum(g > metrics.GROWTH for g in growth):8d}")


if __name__ == "__main__":
    main()
