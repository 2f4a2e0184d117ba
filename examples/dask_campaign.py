"""A stress campaign on a Dask cluster: the cases of stress_gait run on the cluster's workers.
Without --cluster it starts a real distributed.LocalCluster (2 worker processes, 1 thread each);
the run folder is the built-in `rabbit` gait optimised into OUT/run, or --run RUN.

    python examples/dask_campaign.py runs/dask                              # default axes, --quick
    python examples/dask_campaign.py --small /tmp/dask                      # 6-step walks, 1 axis
    python examples/dask_campaign.py --cluster tcp://HOST:8786 --run runs/default runs/dask

Dask is an optional extra: pip install 'mjgait[cluster]'. A cluster's workers need mjgait, not
the run folder (docs/stress.md, Campaign executor). Writes RUN/stress (stress.yaml, survival.png).
"""

import argparse
import contextlib
import sys
from pathlib import Path

import yaml

import mjgait

# --small: walks of 6 steps (5 settled), one axis on a coarse ladder: the actuators' delay,
# 8, 16, 32, 64 physics steps of 0.5 ms (quick: bracketed to 32 steps, no bisection)
SMALL = {"simulation": {"steps": 6},
         "stress": {"axes": [{"name": "delay", "first": 8, "top": 64, "resolution": 32}]}}


def optimise(run: Path, small: bool, force: bool) -> Path:
    """The built-in `rabbit` gait (with SMALL's settings) optimised into run folder `run`."""
    data = yaml.safe_load(mjgait.dump_config("rabbit"))
    for section, values in (SMALL if small else {}).items():
        data[section].update(values)
    gait = mjgait.optimise_gait(data, out=run, force=force)
    print(f"J = {gait.J:.2f} N²·m²·s, feasible: {gait.success}")
    return gait.folder


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="folder of the gait it optimises, OUT/run")
    parser.add_argument("--small", action="store_true", help="the test's size (about 20 s; "
                        "shrinks the gait it optimises, not a --run folder's campaign)")
    parser.add_argument("--cluster", help="a running scheduler, tcp://HOST:PORT")
    parser.add_argument("--run", type=Path, help="stress this run folder (not optimising one)")
    parser.add_argument("--force", action="store_true", help="overwrite OUT/run, RUN/stress")
    args = parser.parse_args(argv)
    try:
        import distributed
    except ImportError:
        print("dask_campaign: needs Dask: pip install 'mjgait[cluster]'", file=sys.stderr)
        return 2
    local = None if args.cluster else distributed.LocalCluster(  # up while the gait is optimised
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    try:
        with local if local is not None else contextlib.nullcontext():
            address = args.cluster or local.scheduler_address
            run = args.run or optimise(args.out / "run", args.small, args.force)
            result = mjgait.stress_gait(run, quick=True, cluster=address, force=args.force)
    except mjgait.MjgaitError as err:
        print(f"dask_campaign: {err}", file=sys.stderr)
        return 2
    print(f"stress campaign of {run} on the Dask scheduler {address}")
    print(f"stress: {result.cases} cases in {result.wall_time:.1f} s, undisturbed walk "
          f"{'survives' if result.undisturbed_passes else 'FAILS'}")
    for name, axis in result.axes.items():
        shown = ["—" if v is None else f"{v:.4g}" for v in (axis["survived"], axis["failed"])]
        print(f"  {name}: survived {shown[0]}, failed {shown[1]} {axis['unit']} ({axis['flag']})")
    print(f"written: {' '.join(str(p) for p in result.paths[:2])}")
    return 0 if result.undisturbed_passes else 1


if __name__ == "__main__":
    sys.exit(main())
