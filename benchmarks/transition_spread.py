"""How much a transition's J depends on the library's last digits (docs/library.md#transition-gaits).

    python benchmarks/transition_spread.py [--seeds N]

Builds the tests' small library (`rabbit-free` without its stance-load bound, 0.6:0.8:3 m/s, no
walks), then solves one-step transitions between its speeds and the 2-step chain 0.7 → 0.8 m/s,
on the library and on it nudged (tests/conftest.py's nudge_library, 1e-10 relative, seeds
0 … N − 1). Prints each transition's J (per step for the chain), whether it is feasible, and for
a one-step transition each homotopy step's worst violation in tolerances (≤ 1 is met; a solve
that converged ends near 0, one stopped by SLSQP's divergence guard at its best iterate).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parents[1]))

from mjgait import config as cfg  # noqa: E402
from mjgait.campaigns import library, transitions  # noqa: E402
from tests.conftest import nudge_library  # noqa: E402

PAIRS = ((0.7, 0.8), (0.6, 0.7), (0.8, 0.7), (0.7, 0.6))  # m/s


def _cells(chain) -> str:
    return " + ".join(f"{t.J:.2f}" for t in chain) + ("" if all(t.feasible for t in chain)
                                                       else " (infeasible)")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    args = parser.parse_args(argv)
    free = cfg.load("rabbit-free")
    free = dataclasses.replace(free, problem=dataclasses.replace(free.problem,
                                                                 stance_load_min=0.0))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "lib"
        record = library.build(free, out, "0.6:0.8:3", simulate=False, progress=False)
        rows = {r["speed"]: r for r in record["gaits"]}
        libraries = [("library", out)] + [
            (f"nudged, seed {s}", nudge_library(out, rows, s, Path(tmp) / f"nudged{s}"))
            for s in range(args.seeds)]
        for u, w in PAIRS:
            for name, folder in libraries:
                steps = []
                t = transitions.solve(folder, u, w, rows, report=steps.append)
                worst = ", ".join(f"{s['violation']:.2g}" for s in steps)
                print(f"{u:g} → {w:g} m/s, one step, {name:16s} J = {_cells([t])}  (homotopy "
                      f"steps' violations {worst})", flush=True)
        for name, folder in libraries:
            chain = transitions.solve_chain(folder, 0.7, 0.8, rows, 2)
            print(f"0.7 → 0.8 m/s, two steps, {name:16s} J = {_cells(chain)}", flush=True)


if __name__ == "__main__":
    main()
