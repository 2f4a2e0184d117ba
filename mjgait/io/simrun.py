"""`mjgait simulate`'s files: a run folder's gait validated (sim/validate.py), everything written.

Writes walker.xml (the exact MJCF), sim.npz (every logged sample and each heel strike), sim.yaml
(per-step and overall metrics, the verdict, and the Poincaré eigenvalues beside MuJoCo's decay),
sim.rrd (rerun), and adds `stability` to gait.yaml.
"""

from __future__ import annotations

import concurrent.futures as cf
from pathlib import Path

from mjgait import config as cfg
from mjgait import runio
from mjgait.io import rrlog
from mjgait.sim import disturb, validate
from mjgait.sim import simulate as sm


def simulate_run(folder: Path, steps: int | None = None, perturb: float | None = 0.0,
                 clock: str | None = None, force: bool = False,
                 disturbance: disturb.Disturbance | None = None, walker=None,
                 analyse: bool = True) -> dict:
    """Simulate the run in `folder` (perturb None: the config's) on `walker` (a config, its name
    or path; None: the run's own robot), with its cycle's analysis unless not `analyse`; what
    sim.yaml holds."""
    run = validate.walkable(folder)
    config, gait = run.config, run.gait
    walker = None if walker is None else cfg.resolve(walker)
    dist = disturbance or disturb.NONE
    dist.check(walker or config)
    if (folder / runio.SIM_YAML).exists() and not force:
        raise runio.RunError(f"{folder} was simulated already; pass --force to simulate again")
    clock = clock or config.simulation.clock
    perturb = config.simulation.perturb if perturb is None else perturb
    v = validate.validate(config, run.model, gait, steps, perturb, clock, dist, walker, analyse)
    write(folder, run, v, clock)
    return v.record


def write(folder: Path, run: validate.Walkable, v: validate.Validation, clock: str) -> None:
    """The files of validation `v` of the run in `folder` (module docstring); sim.npz is
    compressed on a thread beside the rest (zlib runs without the GIL)."""
    runio.write_text(folder / runio.WALKER_XML, v.result.xml)
    with cf.ThreadPoolExecutor(max_workers=1) as pool:
        npz = pool.submit(runio.write_npz, folder / runio.SIM_NPZ,
                          **{k: getattr(v.result, k) for k in sm.NPZ_FIELDS})
        runio.write_yaml(folder / runio.SIM_YAML, v.record)
        record = {k: x for k, x in run.record.items() if k != "stability"}  # none stale
        if v.analysis is not None:
            record["stability"] = {"clock": clock, **v.analysis.as_dict()}
        runio.write_yaml(folder / runio.GAIT_YAML, record)
        rrlog.write_rrd(folder / runio.SIM_RRD, run.model, run.gait, v.result)
        npz.result()
