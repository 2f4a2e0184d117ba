"""Simulation throughput against bare MuJoCo, in one run:
`python benchmarks/bench_simulate.py [GAIT_FOLDER] [--config NAME] [--steps N] [--repeats N]
[--walkers N] [--whole]`.

Bare MuJoCo: `mj_step` alone on the walk's own states (each logged sample's qpos, qvel and ctrl
loaded, then one mj_step, in a compiled loop: the contacts the walk meets, nothing of Python), as
physics steps per second and its real-time factor. Against it, each as a ratio:
  - the control law alone a physics step (control.law_command on the same states, compiled):
    the goal is ≤ 1 × mj_step; and the same law called from Python, one call a state;
  - one walker, simulate.simulate (the compiled loop, the verdict's figures): goal ≥ 30 × real time
    at 0.5 ms;
  - the campaign engine, N walkers (rates perturbed 0…+5 %) walked one after another on this core:
    goal ≥ 45 × real time and ≥ 0.7 of bare MuJoCo;
  - with --whole, `mjgait simulate` as a whole on a fresh run folder of the gait (the walk, its
    companion, the Poincaré analysis, the rerun log; api.simulate_gait): goal ≥ 0.35 of bare
    MuJoCo's real-time factor.
Each figure is the median of `repeats` runs (the engine's ratio: of at least 3 runs, each over a bare
figure timed right after it); the compile is done (and cached) before timing.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import mujoco
import numba
import numpy as np

from mjgait import config as cfg
from mjgait.sim import control, engine, mjcf
from mjgait.physics import model as md
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

_DEFAULT_GAIT = Path(__file__).parents[1] / "tests" / "baseline"


@numba.njit
def _replay(fn, m_addr, d_addr, qpos, qvel, ctrl, d_qpos, d_qvel, d_ctrl, reps):
    """mj_step once from each (qpos, qvel, ctrl) row, `reps` times over."""
    for _ in range(reps):
        for k in range(qpos.shape[0]):
            d_qpos[:], d_qvel[:], d_ctrl[:] = qpos[k], qvel[k], ctrl[k]
            engine.mj_step(fn, m_addr, d_addr)


@numba.njit
def _law(law, q, dq, corr, reps):
    tau, ref, M, b = np.empty(4), np.empty(10), np.empty((5, 5)), np.empty(5)
    for _ in range(reps):
        for k in range(q.shape[0]):
            control.law_command(law, q[k], dq[k], 0.1, corr, tau, ref, M, b)


def law_from_python(config: cfg.Config, gait: Gait, walk: sm.SimResult, repeats: int) -> float:
    """Seconds per control.law_command called from Python (numba's dispatch included)."""
    law_, corr = _law_and_correction(config, gait, walk)
    tau, ref, M, b = np.empty(4), np.empty(10), np.empty((5, 5)), np.empty(5)
    rows = list(zip(walk.q, walk.dq))

    def run():
        for q, dq in rows:
            control.law_command(law_, q, dq, 0.1, corr, tau, ref, M, b)

    run()
    return median_time(run, repeats) / len(rows)


def median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def bare(config: cfg.Config, walk: sm.SimResult, repeats: int) -> float:
    """Seconds per bare mj_step on the walk's states, the walker as the loop steps it (with its
    sensors)."""
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(config, sensors=True))
    d = mujoco.MjData(m)
    rows = (walk.qpos, walk.qvel, walk.ctrl)
    run = lambda: _replay(engine.MJ_STEP, m._address, d._address, *rows,  # noqa: E731
                          d.qpos, d.qvel, d.ctrl, 10)
    run()
    return median_time(run, repeats) / (10 * len(walk.t))


def _law_and_correction(config: cfg.Config, gait: Gait, walk: sm.SimResult):
    """The walk's Law and the correction at its first sample."""
    ctl = sm.controller(md.build(config.robot), gait, config, config.simulation.clock)
    return ctl.law, control.correction(ctl, walk.q[0], walk.dq[0], 0.0).array()


def law(config: cfg.Config, gait: Gait, walk: sm.SimResult, repeats: int) -> float:
    """Seconds per control.law_command on the walk's states."""
    law_, corr = _law_and_correction(config, gait, walk)
    run = lambda: _law(law_, walk.q, walk.dq, corr, 10)  # noqa: E731
    run()
    return median_time(run, repeats) / (10 * len(walk.t))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(_DEFAULT_GAIT), help="folder of gait.npz")
    parser.add_argument("--config", default="rabbit")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--walkers", type=int, default=32, help="the campaign engine's walkers")
    parser.add_argument("--whole", action="store_true", help="time `mjgait simulate` as a whole")
    args = parser.parse_args()
    config = cfg.load(args.config)
    gait = Gait.load(args.gait)
    steps = args.steps or config.simulation.steps
    dt = config.simulation.timestep
    start = time.perf_counter()
    walk = sm.simulate(config, gait, steps=steps, progress=False)
    print(f"first walk (compiles or loads the cached loop): {time.perf_counter() - start:.1f} s; "
          f"numba {numba.__version__}, mujoco {mujoco.__version__}, timestep {dt * 1e3:g} ms, "
          f"{config.name}, {steps} steps, medians of {args.repeats}")
    simulated = float(walk.t[-1])
    step = bare(config, walk, args.repeats)
    rt_bare = dt / step
    print(f"bare mj_step on the walk's states: {step * 1e6:.2f} µs = {rt_bare:.1f}× real time")
    cost = law(config, gait, walk, args.repeats)
    print(f"control law alone: {cost * 1e6:.2f} µs a physics step = {cost / step:.2f}× mj_step "
          f"(goal ≤ 1); called from Python instead: "
          f"{law_from_python(config, gait, walk, args.repeats) * 1e6:.2f} µs")
    wall = median_time(lambda: sm.simulate(config, gait, steps=steps, progress=False),
                       args.repeats)
    print(f"one walker (simulate.simulate, {simulated:.2f} s simulated): {wall:.3f} s = "
          f"{simulated / wall:.1f}× real time (goal ≥ 30), {simulated / wall / rt_bare:.2f} of "
          f"bare MuJoCo; verdict {walk.summary['verdict']}, passed {walk.summary['passed']}")
    n = args.walkers
    rates = [0.05 * i / max(n - 1, 1) for i in range(n)]
    model = md.build(config.robot)
    results, pairs = [], []
    for _ in range(max(3, args.repeats // 2)):  # each beside its own bare figure: a shared
        start = time.perf_counter()             # host's load moves both alike
        results.append([sm.simulate(config, gait, steps=steps, perturb=p, progress=False,
                                    model=model) for p in rates])
        wall = time.perf_counter() - start
        pairs.append((wall, dt / bare(config, walk, 1)))
    total = sum(float(r.t[-1]) for r in results[-1])
    walked = sum(r.summary["verdict"] == "walked" for r in results[-1])
    wall = statistics.median(w for w, _ in pairs)
    ratio = statistics.median(total / w / rt for w, rt in pairs)
    print(f"campaign engine, {n} walkers on one core: {total:.1f} s simulated in {wall:.2f} s = "
          f"{total / wall:.1f}× real time (goal ≥ 45), {ratio:.2f} of bare MuJoCo timed beside "
          f"each run (goal ≥ 0.7); {walked}/{n} walked")
    if args.whole:
        from mjgait import api
        with tempfile.TemporaryDirectory() as tmp:
            run = api.optimise_gait(config, out=Path(tmp) / "run").folder
            wall = median_time(lambda: api.simulate_gait(run, steps=steps, force=True),
                               args.repeats)
            sim = api.simulate_gait(run, steps=steps, force=True)
        walked_s = 2 * float(sim.steps[-1]["t_end"])  # the companion walks as many steps
        print(f"`mjgait simulate` as a whole (walk + companion, ≈{walked_s:.1f} s simulated, the "
              f"analysis, the log): {wall:.2f} s = {walked_s / wall:.1f}× real time, "
              f"{walked_s / wall / rt_bare:.2f} of bare MuJoCo (goal ≥ 0.35)")


if __name__ == "__main__":
    main()
