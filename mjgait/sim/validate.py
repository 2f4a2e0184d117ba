"""Does MuJoCo walk the designed cycle? A gait walked, its cycle analysed, the two compared.

An unperturbed walk is accompanied by a perturbed one (simulation.perturb) whose decay rate is
compared with the analytic closed loop's max |λ|. A disturbed walk (disturb.py) has no companion:
its verdict is the survival criterion, `mjgait stress`'s on that case bit for bit (one loop,
engine.py). What `mjgait simulate` writes of it: io/simrun.py.
"""

from __future__ import annotations

import concurrent.futures as cf
import sys
from dataclasses import dataclass
from pathlib import Path

from mjgait import config as cfg
from mjgait.sim import control, disturb, stability
from mjgait import runio
from mjgait.design import gait as gt
from mjgait.physics import model as md
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

AGREEMENT = 1.25  # decay rate and max |λ| agree within this factor


@dataclass(frozen=True)
class Walkable:
    """A run folder's gait that the controller can follow, with the model built for it."""

    config: cfg.Config
    model: md.Model
    gait: Gait
    record: dict  # gait.yaml


def walkable(folder: Path) -> Walkable:
    """gait.load_run, the model of its robot, and a check that the controller can follow the
    gait (its phase advancing: control.reference)."""
    config, gait, record = gt.load_run(folder)
    model = md.build(config.robot)
    try:
        control.reference(model, gait, config.simulation.clock)
    except ValueError as err:
        raise runio.RunError(f"{folder / runio.GAIT_NPZ}: {err}") from None
    return Walkable(config, model, gait, record)


def analyse(config: cfg.Config, gait: Gait, clock: str,
            model: md.Model | None = None) -> stability.Stability:
    """Eigenvalues of the analytic closed loop's Poincaré map at the gait's fixed point, the
    step-to-step regulator's lean and error in it when the config has one."""
    model = model or md.build(config.robot)
    ctl = sm.controller(model, gait, config, clock)
    try:
        return stability.analyse(model, ctl, gait.fixed_point(model), gait.T,
                                 config.simulation.min_hip_height,
                                 reg=sm.regulation(model, ctl, gait, config))
    except RuntimeError as err:  # the config's controller cannot walk this gait even on the model
        raise runio.RunError(f"the {clock}-clock closed loop of this run's config and gait: "
                             f"{err}") from None


def comparison(analysis: stability.Stability, decay: float | None) -> dict:
    """Poincaré max |λ| beside MuJoCo's per-step decay of the error; they agree when their ratio
    is within AGREEMENT (MuJoCo's soft impact is not the rigid map)."""
    ratio = None if decay is None else decay / analysis.max_abs
    return {"max_abs_eigenvalue": analysis.max_abs,
            "gait_sensitivity_norm": analysis.sensitivity,
            "eigenvalue_abs": [float(abs(e)) for e in analysis.eigenvalues],
            "mujoco_decay_rate": decay,
            "ratio": ratio,
            "agreement_factor": AGREEMENT,
            "agree": None if ratio is None else bool(1 / AGREEMENT <= ratio <= AGREEMENT)}


def _walk(config, model, gait, steps, perturb, clock, dist: disturb.Disturbance,
          walker) -> sm.SimResult:
    if dist.active:
        print(f"disturbed walk: {dist.as_dict()}", file=sys.stderr)
    return sm.simulate(config, gait, steps=steps, perturb=perturb, clock=clock, model=model,
                       disturbance=dist, walker=walker)


def walker_record(walker: cfg.Config) -> dict:
    """What sim.yaml says of a walker other than the run's own: its config's name, robot and
    controller hardware."""
    sim = walker.simulation
    return {"config": walker.name, "robot": runio.plain(walker.robot), "mu": walker.problem.mu,
            "tau_max": walker.problem.tau_max, "control_period": sim.control_period,
            "encoder_counts": sim.encoder_counts}


@dataclass(frozen=True)
class Validation:
    """A gait walked in MuJoCo and its cycle analysed: what sim.yaml holds (`record`), the walk
    (its samples, for sim.npz and the log), and the analytic closed loop's Poincaré map."""

    record: dict
    result: sm.SimResult
    analysis: stability.Stability | None  # None: not analysed


def validate(config: cfg.Config, model: md.Model, gait: Gait, steps: int | None = None,
             perturb: float = 0.0, clock: str | None = None,
             dist: disturb.Disturbance = disturb.NONE,
             walker: cfg.Config | None = None, analysed: bool = True) -> Validation:
    """Walk the gait (module docstring), an unperturbed walk with its perturbed companion, and
    analyse its cycle; `model` is config.robot's. `walker`: the robot walked, its drives and
    controller hardware (None: config's; simulate.simulate), the analysis staying the design's.
    The three run on threads at once (the compiled loop and integration hold no GIL); the walk
    alone reports its steps. Not `analysed`: the walk alone (no companion, no Poincaré map;
    record["stability"] None)."""
    clock = clock or config.simulation.clock
    beside = analysing = None
    with cf.ThreadPoolExecutor(max_workers=3) as pool:
        walking = pool.submit(_walk, config, model, gait, steps, perturb, clock, dist, walker)
        if analysed and perturb == 0 and not dist.active:
            print(f"perturbed companion run (+{config.simulation.perturb:.0%} joint rates) and "
                  f"the Poincaré map of the analytic closed loop, beside the walk",
                  file=sys.stderr, flush=True)
            beside = pool.submit(sm.simulate, config, gait, steps=steps,
                                 perturb=config.simulation.perturb, clock=clock, model=model,
                                 progress=False, walker=walker)
        if analysed:
            analysing = pool.submit(analyse, config, gait, clock, model)
        result = walking.result()
        analysis = analysing.result() if analysing else None
        companion = beside.result() if beside else None
    out = {"summary": result.summary, "steps": list(result.steps)}
    if analysis is None:
        out.update(stability=None, analysed=False)
    else:
        decay = (companion or result).summary["decay_rate"]
        source = (f"the perturbed companion run (+{config.simulation.perturb:.0%} joint rates)"
                  if companion else "this run")
        out["stability"] = {**comparison(analysis, decay), "decay_measured_in": source}
    if walker is not None:
        out["walker"] = walker_record(walker)
    if companion is not None:
        out["perturbed"] = {"summary": companion.summary,
                            "step_error": [s["step_error"] for s in companion.steps]}
    return Validation(record=out, result=result, analysis=analysis)
