"""Peak memory against a campaign's size: `python benchmarks/bench_memory.py [N …] [--workers W]
[--steps S] [--cluster]` (default 100 1000, 2 workers, 1 step).

A campaign of N is N stress cases (basin starts of radius 0.01 rad and rad/s, seeds 0 … N−1) of
the committed reference gait (tests/baseline/gait.npz, the default config) walked S steps, run as
`mjgait stress` runs its rounds: executor.Campaign, chunks of 64, the gait the shared payload,
each outcome written to its file. Each N runs in a fresh process of its own, which then reports
its own peak resident set (the client's) and the largest of its reaped descendants' (a worker
process's; getrusage RUSAGE_CHILDREN, over the local pool's processes or, with --cluster, a
distributed.LocalCluster's nannies and workers). Memory is flat when the ratio to the smallest
N is near 1.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from mjgait import config as cfg
from mjgait import runio
from mjgait.campaigns import executor, stress
from mjgait.sim import disturb, validate

_GAIT = Path(__file__).parents[1] / "tests" / "baseline" / runio.GAIT_NPZ
_CHUNK = 50  # cases a task (run_campaign: 64, which would split 100 and 1000 cases unequally)
_RADIUS = 0.01  # rad and rad/s: a basin start near the cycle


def _run_folder(folder: Path, steps: int) -> Path:
    """A run folder of the reference gait whose walks are `steps` steps."""
    config = cfg.load("rabbit")
    config = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation,
                                                                        steps=steps))
    folder.mkdir()
    runio.write_yaml(folder / runio.GAIT_YAML, {"config": cfg.to_dict(config)})
    shutil.copy(_GAIT, folder / runio.GAIT_NPZ)
    return folder


def _campaign(n: int, workers: int, steps: int, cluster: bool) -> dict:
    """One campaign of n cases in a temporary folder; its time and peak resident sets (kB)."""
    with tempfile.TemporaryDirectory() as tmp:
        run = _run_folder(Path(tmp) / "run", steps)
        dig, walker = stress.digest(run), validate.walkable(run)
        cases = [stress.Case(str(run), dig, "basin", _RADIUS,
                             disturb.Disturbance(basin_radius=_RADIUS, basin_seed=seed))
                 for seed in range(n)]
        local = None
        if cluster:
            import distributed

            local = distributed.LocalCluster(n_workers=workers, threads_per_worker=1,
                                             dashboard_address=None, processes=True)
        t0 = time.perf_counter()
        with executor.Campaign(run / "stress", stress.walk_cases, workers=workers,
                               cluster=None if local is None else local.scheduler_address,
                               progress=None, chunk=_CHUNK, shared={dig: walker}) as campaign:
            outcomes = campaign.run(cases)
        seconds = time.perf_counter() - t0
        if local is not None:
            local.close()
        assert len(outcomes) == n and len(list((run / "stress" / "cases").iterdir())) == n
    return {"cases": n, "seconds": seconds,
            "client_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,
            "worker_kb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sizes", nargs="*", type=int, default=[100, 1000])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--steps", type=int, default=1)
    parser.add_argument("--cluster", action="store_true", help="on a Dask LocalCluster")
    parser.add_argument("--one", action="store_true", help=argparse.SUPPRESS)  # a child's run
    args = parser.parse_args(argv)
    if args.one:
        print(json.dumps(_campaign(args.sizes[0], args.workers, args.steps, args.cluster)))
        return
    where = "a Dask LocalCluster" if args.cluster else "a local process pool"
    print(f"{where}, {args.workers} workers, {args.steps}-step walks, chunks of {_CHUNK}:")
    print(f"  {'cases':>6} {'wall s':>8} {'worker peak MB':>15} {'client peak MB':>15}")
    rows = []
    for n in args.sizes:
        flags = ["--workers", str(args.workers), "--steps", str(args.steps)]
        child = subprocess.run([sys.executable, __file__, str(n), "--one", *flags]
                               + (["--cluster"] if args.cluster else []),
                               stdout=subprocess.PIPE, text=True, check=True)
        rows.append(json.loads(child.stdout.strip().splitlines()[-1]))
        r = rows[-1]
        print(f"  {n:6d} {r['seconds']:8.1f} {r['worker_kb'] / 1024:15.1f} "
              f"{r['client_kb'] / 1024:15.1f}", flush=True)
    for r in rows[1:]:
        print(f"  ratio {r['cases']}/{rows[0]['cases']}: worker "
              f"{r['worker_kb'] / rows[0]['worker_kb']:.3f}, client "
              f"{r['client_kb'] / rows[0]['client_kb']:.3f}")


if __name__ == "__main__":
    main()
