"""Blind floor steps against the reference past the touchdown and the recovery step
(docs/decisions.md): the committed gait under the default config (or RUN's gait under its
config), a floor step at step 3's touchdown, each variant walked 20 steps; prints, per height, the
verdicts of `mjgait simulate --step-height` (REG: regulated; SURV: survived, not regulated) or how
it failed to survive.

    python benchmarks/blind_steps.py [RUN] [--forward F …]

With --forward, the reach with the recovery at each reach_forward F instead of the variants.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from mjgait import config as cfg
from mjgait.design import gait as gt
from mjgait.design.gait import Gait
from mjgait.sim import disturb, simulate as sm

REFERENCE = Path(__file__).parent.parent / "tests" / "baseline"
HEIGHTS = (-0.015, -0.03, -0.05, -0.08, -0.10, -0.11, 0.02, 0.025)  # m
VARIANTS = {  # name: simulation settings over the default config's
    "taylor": {"reach_drop": 0.0, "recovery_until": 0.5, "placement_at": 0.0},
    "taylor+recovery": {"reach_drop": 0.0, "placement_at": 0.0},
    "reach": {"recovery_until": 0.5},
    "reach+recovery": {},
    "reach+recovery, no lift": {"recovery_lift": False},
    "reach coast 0.05+recovery": {"reach_coast": 0.05},
    "reach drop 1+recovery": {"reach_drop": 1.0},
}


def outcome(summary: dict) -> str:
    """REG (regulated), SURV (survived, not regulated), or how it failed to survive."""
    if summary["survival"]["regulated"]:
        return "REG"
    if summary["survival"]["survived"]:
        return "SURV"
    if summary["verdict"] == "fell":
        return f"fell {summary['fall_step']}"
    failed = [k for k, c in summary["survival"]["checks"].items() if c["ok"] is not True]
    return "x " + ",".join(k.split("_")[0] for k in failed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run", nargs="?", help="a run folder (default: the committed gait)")
    parser.add_argument("--forward", type=float, nargs="+", help="reach_forward values")
    args = parser.parse_args()
    base, gait = ((cfg.load("rabbit"), Gait.load(REFERENCE)) if args.run is None
                  else gt.load_run(Path(args.run))[:2])
    variants = (VARIANTS if args.forward is None else
                {f"reach forward {f:g}+recovery": {"reach_forward": f} for f in args.forward})
    print(f"{'variant':>26} | " + " | ".join(f"{1000 * h:+5.0f} mm" for h in HEIGHTS))
    for name, settings in variants.items():
        config = dataclasses.replace(base, simulation=dataclasses.replace(base.simulation,
                                                                          **settings))
        cells = [outcome(sm.simulate(config, gait, progress=False,
                                     disturbance=disturb.Disturbance(step_height=h)).summary)
                 for h in HEIGHTS]
        print(f"{name:>26} | " + " | ".join(f"{c:>8}" for c in cells), flush=True)


if __name__ == "__main__":
    main()
