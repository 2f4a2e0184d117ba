"""Your own robot from a YAML: the built-in `rabbit` carrying a 4 kg payload on its trunk, written
to OUT/rabbit-payload.yaml, then optimised, walked in MuJoCo and stress-tested (--quick).

    python examples/own_robot.py runs/payload          # 20-step walks, the default stress axes
    python examples/own_robot.py --small /tmp/payload  # 6-step walks, the floor-friction axis only

Edit ROBOT for your robot (any link or key of the YAML's `robot:` section). Writes the YAML and
the run folder OUT/run (gait.yaml, gait.npz, sim.yaml, sim.rrd, stress/stress.yaml and
stress/survival.png).
"""

import argparse
import sys
from pathlib import Path

import yaml

import mjgait

# The payload sits 0.3 m above the hip, folded into the trunk link: mass 20 + 4 kg, centre of mass
# (20·0.2 + 4·0.3) / 24 = 0.217 m from the hip, inertia 2.22 + 20·0.017² + 4·0.083² = 2.25 kg·m².
ROBOT = {"trunk": {"mass": 24.0, "inertia": 2.25, "length": 0.625, "com": 0.217}}
# --small: walks of 6 steps (5 settled) and one stress axis, floor friction μ on a coarse ladder
SMALL = {"simulation": {"steps": 6},
         "stress": {"axes": [{"name": "mu", "first": 0.1, "top": 0.6, "resolution": 0.05}]}}


def write_config(path: Path, small: bool) -> Path:
    """`rabbit` as YAML data, with ROBOT's links (and SMALL's settings) in place of its own,
    written to `path` as the YAML mjgait reads back."""
    data = yaml.safe_load(mjgait.dump_config("rabbit"))
    data["name"] = "rabbit-payload"
    data["robot"].update(ROBOT)
    for section, values in (SMALL if small else {}).items():
        data[section].update(values)
    mjgait.dump_config(data, path, force=True)  # checked on the way: a bad edit is one error
    return path


def figure(value) -> str:
    return "—" if value is None else f"{value:.4g}"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="output folder (new, or emptied with --force)")
    parser.add_argument("--small", action="store_true", help="the test's size (about 30 s)")
    parser.add_argument("--force", action="store_true", help="overwrite an earlier OUT/run")
    args = parser.parse_args(argv)
    try:
        args.out.mkdir(parents=True, exist_ok=True)
        config = mjgait.load_config(write_config(args.out / "rabbit-payload.yaml", args.small))
        gait = mjgait.optimise_gait(config, out=args.out / "run", force=args.force)
        print(f"J = {gait.J:.2f} N²·m²·s, feasible: {gait.success}")
        if not gait.success:
            print(f"own_robot: no feasible gait (worst violation {gait.max_violation:.3g})",
                  file=sys.stderr)
            return 1
        walk = mjgait.simulate_gait(gait.folder)
        print(f"MuJoCo: {walk.verdict} {walk.summary['steps']} steps at "
              f"{walk.summary['speed']:.3f} m/s, verdict {'PASSED' if walk.passed else 'FAILED'}, "
              f"max |λ| = {walk.stability['max_abs_eigenvalue']:.3f}")
        stress = mjgait.stress_gait(gait.folder, quick=True, force=args.force,
                                    workers=1 if args.small else None)  # 5 cases: no pool
    except mjgait.MjgaitError as err:
        print(f"own_robot: {err}", file=sys.stderr)
        return 2
    print(f"stress: {stress.cases} cases in {stress.wall_time:.0f} s, undisturbed walk "
          f"{'survives' if stress.undisturbed_passes else 'FAILS'}")
    for name, axis in stress.axes.items():
        print(f"  {name}: survived {figure(axis['survived'])}, failed {figure(axis['failed'])} "
              f"{axis['unit']} ({axis['flag']}); regulated {figure(axis['regulated'])}")
    written = dict.fromkeys((*gait.paths, *walk.paths, *stress.paths[:2]))
    print(f"written: {' '.join(str(p) for p in written)}")
    return 0 if walk.passed and stress.undisturbed_passes else 1


if __name__ == "__main__":
    sys.exit(main())
