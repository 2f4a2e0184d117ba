"""Simulation throughput: `python benchmarks/bench_simulate.py [GAIT_FOLDER] [--steps N]`.

Walks the gait (default: the committed reference, tests/baseline/gait.npz) for N heel strikes
(default: the config's 20) with the controller in the loop, every physics step, and prints
simulated seconds per wall-clock second (target ≥ 5× real time), then what the loop's parts cost
per physics step: MuJoCo's mj_step alone and the controller alone. Then the campaign engine
(batch.py): BATCH walkers stepped together on this one core, aggregate simulated seconds per
wall second (issue 8's target ≥ 20× real time per core), against the plain loop measured in the
same run (the ratio).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco
import numpy as np

from mjgait import config as cfg
from mjgait.sim import control, mjcf
from mjgait.physics import model as md
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

_DEFAULT_GAIT = Path(__file__).parents[1] / "tests" / "baseline"


def bench_walk(config: cfg.Config, gait: Gait, steps: int, repeats: int) -> float:
    """The plain loop's real-time factor."""
    best, result = np.inf, None
    for _ in range(repeats):
        start = time.perf_counter()
        result = sm.simulate(config, gait, steps=steps, progress=False)
        best = min(best, time.perf_counter() - start)
    simulated = float(result.t[-1])
    s = result.summary
    print(f"walk {steps} steps ({config.name}, {s['clock']} clock): {simulated:.2f} s simulated in "
          f"{best:.2f} s wall (best of {repeats}) = {simulated / best:.1f}× real time "
          f"(target ≥ 5×); {simulated / config.simulation.timestep / best:,.0f} physics steps/s")
    error = s["step_error_last5"]  # None for a walk too short to have 5 settled steps
    print(f"  verdict {s['verdict']}, passed {s['passed']}, step error (last 5) "
          f"{'n/a' if error is None else f'{error:.4f}'}, {len(result.t)} samples")
    return simulated / best


def bench_parts(config: cfg.Config, gait: Gait, n: int = 20_000) -> None:
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(config))
    d = mujoco.MjData(m)
    model = md.build(config.robot)
    x = gait.fixed_point(model)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x[:5], x[5:], "a", (0.0, 0.0))
    start = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    step = (time.perf_counter() - start) / n
    ctl = control.controller(model, gait, sm.gains(config), config.simulation.clock)
    q, dq, _ = gait.sample(np.linspace(0, gait.T, n))
    start = time.perf_counter()
    for i in range(n):
        control.command(ctl, q[i], dq[i], 0.0, control.NO_CORRECTION)
    command = (time.perf_counter() - start) / n
    print(f"  per physics step: mj_step {step * 1e6:.1f} µs ({1 / step:,.0f} steps/s, a falling "
          f"walker), control.command {command * 1e6:.1f} µs")


def bench_batch(config: cfg.Config, gait: Gait, steps: int, n: int, plain: float) -> None:
    """n walkers (rates perturbed by 0…+5 %, so they all walk) in one batch."""
    from mjgait.sim import batch

    walks = [batch.Walk(perturb=0.05 * i / max(n - 1, 1)) for i in range(n)]
    start = time.perf_counter()
    results = batch.walk(config, gait, walks, steps=steps)
    wall = time.perf_counter() - start
    simulated = sum(float(r.t[-1]) for r in results)
    walked = sum(r.summary["verdict"] == "walked" for r in results)
    print(f"batch of {n} walkers, {steps} steps: {simulated:.1f} s simulated in {wall:.2f} s wall "
          f"= {simulated / wall:.1f}× real time on one core (target ≥ 20×), "
          f"{simulated / wall / plain:.2f}× the plain loop; {walked}/{n} walked")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(_DEFAULT_GAIT), help="folder of gait.npz")
    parser.add_argument("--config", default="rabbit")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--batch", type=int, nargs="*", default=[16, 32, 64],
                        help="batch sizes of the campaign engine")
    args = parser.parse_args()
    config = cfg.load(args.config)
    gait = Gait.load(args.gait)
    steps = args.steps or config.simulation.steps
    walk = bench_walk(config, gait, steps, args.repeats)
    bench_parts(config, gait)
    for n in args.batch:
        bench_batch(config, gait, steps, n, walk)
