"""What the foot placement brings, robot by robot: each config's gait optimised (`mjgait
optimise`), then stressed on the default axes (`mjgait stress D --quick`) with the placement off
(simulation.placement_at 0), on as the config has it, and on at each `--deadband`; prints each
axis's survived boundary (regulated in brackets) per variant.

    python benchmarks/placement.py OUT [CONFIG …] [--deadband X …] [--workers N]

OUT/CONFIG-off, OUT/CONFIG-on and OUT/CONFIG-deadband-X hold the run folders (default configs:
rabbit, rabbit-hardware, rabbit-variant, tall-biped). The gait is the same in each: the
placement is a setting of the walk, not of the design.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from mjgait import api
from mjgait import config as cfg


def variants(name: str, deadbands: list[float]) -> dict[str, dict]:
    """The config (a dict) of each variant of config `name`, by its folder's suffix."""
    base = cfg.to_dict(cfg.load(name))
    changes = [("off", {"placement_at": 0.0}), ("on", {})] + [
        (f"deadband-{d:g}", {"placement_deadband": d}) for d in deadbands]
    return {suffix: {**base, "simulation": {**base["simulation"], **sim}}
            for suffix, sim in changes}


def figure(value) -> str:
    return "n/a" if value is None else format(value, ".5g")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path)
    parser.add_argument("configs", nargs="*", default=["rabbit", "rabbit-hardware",
                                                       "rabbit-variant", "tall-biped"])
    parser.add_argument("--deadband", type=float, nargs="*", default=[])
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args(argv)
    for name in args.configs:
        rows = {}
        for suffix, data in variants(name, args.deadband).items():
            start = time.monotonic()
            folder = args.out / f"{name}-{suffix}"
            api.optimise_gait(data, out=folder, force=True)
            result = api.stress_gait(folder, quick=True, workers=args.workers, force=True)
            rows[suffix] = result.axes
            print(f"{name}-{suffix}: {result.cases} cases, {time.monotonic() - start:.0f} s",
                  flush=True)
        print(f"{name:16s} " + " ".join(f"{s:>20s}" for s in rows))
        for axis in next(iter(rows.values())):
            cells = (f"{figure(a[axis]['survived'])} ({figure(a[axis]['regulated'])})"
                     for a in rows.values())
            print(f"{axis:16s} " + " ".join(f"{c:>20s}" for c in cells), flush=True)


if __name__ == "__main__":
    main()
