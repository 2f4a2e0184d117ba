"""Optimising a gait library: `python benchmarks/bench_library.py [CONFIG] [RUNS]`.

The 10 speeds 0.5 … 1.4 m/s of CONFIG (default `rabbit-free`, degree 6) by continuation.sweep
(the anchor by the config's stages, the rest warm-started in the Gauss–Newton scaling) against a
baseline measured in the same run: every speed solved cold by the config's stages, as
`mjgait optimise` would. Prints the median of RUNS (default 3) wall times, their ratio, and J of
each speed (issue 10's target: ≤ 1.5 s for the sweep on this 2-core machine).
"""

from __future__ import annotations

import statistics
import sys
import time

from mjgait import config as cfg
from mjgait.design import continuation
from mjgait.design import optimise as op


def main(name: str = "rabbit-free", runs: int = 3) -> None:
    config = cfg.load(name)
    speeds = continuation.speeds(0.5, 1.4, 10)
    sweep, cold = [], []
    for _ in range(runs):
        t0 = time.perf_counter()
        solved = continuation.sweep(config, speeds, progress=False)
        sweep.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        baseline = [op.optimise(continuation.at_speed(config, v)) for v in speeds]
        cold.append(time.perf_counter() - t0)
    a, b = statistics.median(sweep), statistics.median(cold)
    print(f"{name}, degree {config.optimiser.degree}, {len(speeds)} speeds, median of {runs}:")
    print(f"  library sweep (continuation)  {a:6.2f} s   [{', '.join(f'{t:.2f}' for t in sweep)}]")
    print(f"  baseline (each speed cold)    {b:6.2f} s   [{', '.join(f'{t:.2f}' for t in cold)}]")
    print(f"  ratio sweep / baseline        {a / b:6.3f}")
    print(f"  {'v m/s':>6} {'J sweep':>9} {'J cold':>9} {'iterations':>10}  start")
    for s, c in zip(solved, baseline):
        print(f"  {s.speed:6.2f} {s.result.J:9.2f} {c.J:9.2f} {s.result.stages[-1].nit:10d}  "
              f"{s.origin}")


if __name__ == "__main__":
    main(*(a if i == 0 else int(a) for i, a in enumerate(sys.argv[1:])))
