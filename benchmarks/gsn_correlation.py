"""Does the gait sensitivity norm predict the stress campaign? For each config: its gait
optimised and simulated (`mjgait run CONFIG`: the gait sensitivity norm and max |λ| of sim.yaml),
then stressed on the default axes (`mjgait stress`); prints each robot's figures and, for each
axis, the rank (Spearman) and linear (Pearson) correlation of the survived boundary's magnitude
with the GSN and with max |λ| over the robots. A predictor of robustness correlates negatively
(a more sensitive gait survives less), on μ positively (its boundary is the least μ survived).

    python benchmarks/gsn_correlation.py [CONFIG ...] [--quick] [--workers N]

Default configs: rabbit, rabbit-hardware, rabbit-variant, rabbit-robust, tall-biped.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import mjgait  # noqa: F401  first: the BLAS on one thread, as the CLI's (mjgait/__init__.py)
import numpy as np
from scipy import stats

from mjgait import api
from mjgait import config as cfg

CONFIGS = ("rabbit", "rabbit-hardware", "rabbit-variant", "rabbit-robust", "tall-biped")


def figures(name: str, root: Path, quick: bool, workers: int | None) -> dict:
    """{gsn, max_abs, axis: |survived| …} of one config's gait."""
    run = api.optimise_gait(cfg.load(name), out=root / name).folder
    sim = api.simulate_gait(run)
    stab = sim.stability
    out = {"gsn": stab["gait_sensitivity_norm"]["norm"], "max_abs": stab["max_abs_eigenvalue"],
           "passed": sim.passed}
    campaign = api.stress_gait(run, quick=quick, workers=workers)
    for axis, entry in campaign.axes.items():
        value = entry["survived"]
        out[axis] = abs(value) if isinstance(value, (int, float)) else float("nan")
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("configs", nargs="*", default=list(CONFIGS))
    parser.add_argument("--quick", action="store_true", help="the quick campaigns")
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    rows, start = {}, time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.configs:
            rows[name] = figures(name, Path(tmp), args.quick, args.workers)
            print(f"{name}: " + ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}"
                                          for k, v in rows[name].items()), flush=True)
    axes = [k for k in rows[args.configs[0]] if k not in ("gsn", "max_abs", "passed")]
    print(f"\n{len(rows)} robots, {'quick' if args.quick else 'full'} campaigns, "
          f"{time.perf_counter() - start:.0f} s; correlation of |survived| with:")
    print(f"{'axis':16s} {'GSN: Spearman':>14s} {'Pearson':>8s} {'max|λ|: Spearman':>17s} "
          f"{'Pearson':>8s}")
    for axis in axes:
        y = np.array([rows[n][axis] for n in args.configs])
        cells = []
        for key in ("gsn", "max_abs"):
            x = np.array([rows[n][key] for n in args.configs])
            ok = np.isfinite(y)
            if ok.sum() < 3 or np.ptp(y[ok]) == 0:
                cells += [float("nan"), float("nan")]
                continue
            cells += [stats.spearmanr(x[ok], y[ok])[0], stats.pearsonr(x[ok], y[ok])[0]]
        print(f"{axis:16s} {cells[0]:14.2f} {cells[1]:8.2f} {cells[2]:17.2f} {cells[3]:8.2f}")


if __name__ == "__main__":
    main()
