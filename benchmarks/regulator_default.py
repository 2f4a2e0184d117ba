"""Should the step-to-step regulator be on by default? Each run folder's gait walked undisturbed
`--steps` steps (default 60) with simulation.speed_gain 0 and 0.3: the verdict, the settled
duration and length errors (the last five steps), and the mean |error| of each over the steps
after the first 20 (a longer window: a walk whose pace wanders by a few tenths of a per cent
from five steps to the next is judged by where it stays, not by where its last five fell), the
step-to-step error and orbit error (issue 28: on by default where it brings the nominal walk
nearer the design on every robot; docs/decisions.md).

    python benchmarks/regulator_default.py RUN [RUN …] [--steps 60]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

from mjgait.sim import validate
from mjgait.sim import simulate as sm

SKIP = 20  # steps left out of the long window's mean: the walk's start


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--steps", type=int, default=60)
    args = parser.parse_args(argv)
    print(f"{'run':18s} {'gain':>4s} {'verdict':8s} {'duration':>9s} {'length':>9s} "
          f"{'|dur| >20':>9s} {'|len| >20':>9s} {'step err':>9s} {'orbit q':>8s}  (per cent)")
    for run in args.runs:
        w = validate.walkable(run)
        for gain in (0.0, 0.3):
            sim = dataclasses.replace(w.config.simulation, speed_gain=gain, steps=args.steps)
            r = sm.simulate(dataclasses.replace(w.config, simulation=sim), w.gait,
                            progress=False, model=w.model)
            s, late = r.summary, r.steps[SKIP:]
            long = {k: 100 * float(np.mean([abs(x[k]) for x in late]))
                    for k in ("duration_error", "length_error")}
            print(f"{run.name:18s} {gain:4.1f} {'PASSED' if s['passed'] else 'FAILED':8s} "
                  f"{100 * s['duration_error_settled']:+9.3f} {100 * s['length_error_settled']:+9.3f} "
                  f"{long['duration_error']:9.3f} {long['length_error']:9.3f} "
                  f"{s['step_error_last5']:9.5f} {s['orbit_error_q_settled']:8.5f}", flush=True)


if __name__ == "__main__":
    main()
