"""An optimised gait's record: what gait.yaml holds, and the dense re-check of every constraint.

The check evaluates constraints 1–8 on the saved, densely sampled gait (1001 samples; `exact`
re-integrated on that grid, 20 times finer than the optimiser's, within 1e-9 rad of an adaptive
DOP853: tests/test_optimise.py), not on the optimiser's grid.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import platform

import numpy as np

from mjgait.physics import boundary as bd
from mjgait import config as cfg
from mjgait.design import constraints as cs
from mjgait.physics import model as md
from mjgait.design import trajectory as tj
from mjgait.design.gait import Gait
from mjgait.design.optimise import OptimiseResult


def zero_dynamics_residual(model: md.Model, gait: Gait) -> np.ndarray:
    """Row 1 of M q̈ + C q̇ + G [N·m] with q̈ differentiated from the sampled q̇ (2nd-order central
    differences), not taken from the zero-dynamics right-hand side: an honest residual for both
    formulations (`exact`: integrator plus differencing error; `paper`: the polynomial's)."""
    ddq = np.gradient(gait.dq, gait.t, axis=0, edge_order=2)
    return md.inverse_dynamics(model, gait.q, gait.dq, ddq)[:, 0]


def check(model: md.Model, problem, formulation: str, gait: Gait) -> dict[str, dict]:
    """Worst value of every constraint on the dense gait (physical units, own tolerances); a
    free boundary is the gait's own q(T)."""
    q_end = np.array(gait.q[-1] if problem.boundary == "free" else problem.q_final, dtype=float)
    m = tj.Motion(gait.t, gait.q, gait.dq, gait.ddq, q_end)
    ev = cs.evaluate(model, problem, formulation, m)
    return cs.report(model, problem, formulation, ev, m, zero_dynamics_residual(model, gait))


def found_boundary(model: md.Model, problem, gait: Gait) -> dict:
    """The boundary the gait walks: q(0), q(T), the swing foot's touchdown velocity, and whether
    it is one periodic step (boundary.periodicity_error, the check a fixed config gets)."""
    error = bd.periodicity_error(model, gait.q[0], gait.q[-1], problem.step_length,
                                 names=("boundary.q_initial", "boundary.q_final"))
    return {"mode": problem.boundary, "q_initial": gait.q[0].tolist(),
            "q_final": gait.q[-1].tolist(),
            "touchdown_velocity": md.swing_foot(model, gait.q[-1], gait.dq[-1])[1].tolist(),
            "periodic": error is None, "periodicity_error": error}


def fixed_point(model: md.Model, gait: Gait) -> dict[str, list[float]]:
    """gait.yaml's record of Gait.heel_strike: the post-impact state and the impulse."""
    x, hit = gait.heel_strike(model)
    return {"q": x[:5].tolist(), "dq": x[5:].tolist(),
            "impulse": hit.impulse.tolist()}


@functools.cache
def _versions() -> tuple[tuple[str, str], ...]:
    """The installed versions, looked up once a process (a library records them ten times)."""
    names = ("mjgait", "numpy", "scipy", "mujoco", "pyyaml", "rerun-sdk")
    out = {"python": platform.python_version()}
    for name in names:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return tuple(out.items())


def versions() -> dict[str, str]:
    return dict(_versions())


def record(config: cfg.Config, result: OptimiseResult, gait: Gait, model: md.Model) -> dict:
    """Everything gait.yaml holds: config, solution, constraint values, solver records."""
    lay = tj.of_config(config)
    alpha = tj.coefficients(lay, config.problem, result.x)
    worst = check(model, config.problem, lay.formulation, gait)
    J_dense = float(cs.cost(gait.t, gait.tau))
    return {
        "config": cfg.to_dict(config),
        "formulation": lay.formulation,
        "seed": config.optimiser.seed,
        "J": J_dense,
        "J_unit": "N²·m²·s",
        "J_optimiser_grid": result.J,
        "decision": {name: float(v) for name, v in zip(lay.names, result.x)},
        "coefficients": {f"q{k + 1}": a.tolist() for k, a in zip(lay.polynomial_joints, alpha)},
        "coefficients_note": "q_k(t) = Σ_i α_i tⁱ, t in s; q1 of `exact` is integrated",
        "boundary": found_boundary(model, config.problem, gait),
        "constraints": worst,
        "tolerances": cs.judge(worst),
        "feasible": cs.feasible(worst),
        "max_violation": max(v["violation"] for v in worst.values()),
        "max_violation_note": "the largest violation in its own unit; `feasible` judges each "
                              "constraint against its own tolerance",
        "fixed_point": fixed_point(model, gait),
        "stages": [dataclasses.asdict(s) for s in result.stages],
        "wall_time": result.wall_time,
        "versions": versions(),
    }
