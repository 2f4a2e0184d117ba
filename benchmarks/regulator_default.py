"""Should the step-to-step regulator be on by default? Each run folder's gait walked undisturbed
(its config's steps) with simulation.speed_gain 0 and 0.3: the verdict and the settled duration
and length errors, the step-to-step error and orbit error of each (issue 28: on by default where
it brings the nominal walk nearer the design on every robot; docs/decisions.md).

    python benchmarks/regulator_default.py RUN [RUN …]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from mjgait.sim import validate
from mjgait.sim import simulate as sm


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", type=Path, nargs="+")
    args = parser.parse_args(argv)
    print(f"{'run':18s} {'gain':>4s} {'verdict':8s} {'duration':>9s} {'length':>9s} "
          f"{'step err':>9s} {'orbit q':>8s}")
    for run in args.runs:
        w = validate.walkable(run)
        for gain in (0.0, 0.3):
            sim = dataclasses.replace(w.config.simulation, speed_gain=gain)
            s = sm.simulate(dataclasses.replace(w.config, simulation=sim), w.gait,
                            progress=False, model=w.model).summary
            print(f"{run.name:18s} {gain:4.1f} {'PASSED' if s['passed'] else 'FAILED':8s} "
                  f"{s['duration_error_settled']:+9.5f} {s['length_error_settled']:+9.5f} "
                  f"{s['step_error_last5']:9.5f} {s['orbit_error_q_settled']:8.5f}")


if __name__ == "__main__":
    main()
