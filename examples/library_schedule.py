"""A gait library over speeds and a speed schedule walked through it in MuJoCo: build_library
solves `rabbit-library` (the library default) at each speed by continuation and walks each gait;
walk_schedule then changes speed at heel strikes through optimised transition gaits.

    python examples/library_schedule.py runs/lib          # 0.6, 0.7, 0.8 m/s, each walked 20 steps
    python examples/library_schedule.py --small /tmp/lib  # 0.7 and 0.8 m/s, not walked alone

Both walk the schedule 8 steps a speed (0.6 → 0.7 → 0.8 m/s; --small 0.7 → 0.8 m/s). Writes the
library OUT (library.yaml, library.png, a run folder a speed: v0.70/ …), the transition gaits
(OUT/transitions/) and the schedule's walk (OUT/transition/transition.yaml, speed.png, sim.rrd).
"""

import argparse
import sys
from pathlib import Path

import mjgait

FULL = {"speeds": "0.6:0.8:3", "schedule": "0.6,0.7,0.8", "simulate": True}
SMALL = {"speeds": "0.7:0.8:2", "schedule": "0.7,0.8", "simulate": False}  # walking both: +30 s


def verdict(row: dict) -> str:
    if row["error"]:
        return f"failed: {row['error']}"
    if "passed" not in row:
        return "not walked alone"
    failed = row["walk"].get("failed") or [row["walk"].get("error")]
    return f"{row['verdict']}, PASSED" if row["passed"] else f"{row['verdict']}, FAILED {failed}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="library folder (new, or replaced with --force)")
    parser.add_argument("--small", action="store_true", help="the test's size (about 30 s)")
    parser.add_argument("--config", default="rabbit-library", help="built-in name or YAML path")
    parser.add_argument("--force", action="store_true", help="overwrite an earlier library")
    args = parser.parse_args(argv)
    case = SMALL if args.small else FULL
    try:
        library = mjgait.build_library(args.config, args.out, speeds=case["speeds"],
                                       simulate=case["simulate"], force=args.force)
        for row in library.record["gaits"]:
            print(f"gait {row['speed']:.2f} m/s: J = {row.get('J', float('nan')):.1f} N²·m²·s, "
                  f"{verdict(row)}")
        walk = mjgait.walk_schedule(args.out, case["schedule"], steps_each=8, force=args.force)
    except mjgait.MjgaitError as err:
        print(f"library_schedule: {err}", file=sys.stderr)
        return 2
    record = walk.record
    for t in record["transition_gaits"]:
        print(f"transition gait {t['from']:g} → {t['to']:g} m/s (step {t['step'][0]} of "
              f"{t['step'][1]}): J = {t['J']:.1f} N²·m²·s")
    for seg in record["verdict"]["segments"]:
        got = "n/a" if seg["speed"] is None else f"{seg['speed']:.3f} m/s ({seg['error']:+.2%})"
        print(f"  segment {seg['scheduled']:g} m/s: walked {got}, {'ok' if seg['ok'] else '!!'}")
    print(f"schedule {case['schedule']} m/s: {'fell' if record['fell'] else 'walked'}, verdict "
          f"{'PASSED' if walk.passed else 'FAILED'}; written to {library.folder}, {walk.folder}")
    return 0 if walk.passed and not library.record["failed"] else 1


if __name__ == "__main__":
    sys.exit(main())
