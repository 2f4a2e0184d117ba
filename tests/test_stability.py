"""The Poincaré map of the analytic closed loop: fixed point, linearisation, stability verdicts."""

from __future__ import annotations

import dataclasses

from pathlib import Path

import numpy as np
import pytest

from mjgait import control, metrics, simulate, stability
from mjgait import model as md
from mjgait.gait import Gait

REFERENCE = Path(__file__).parent / "baseline"  # the committed reference gait of the regression test


HIP = 0.4  # m, the hip height below which the analytic walker has fallen (simulation.min_hip_height)


@pytest.fixture(scope="module")
def setup(rabbit):
    model = md.build(rabbit.robot)
    gait = Gait.load(REFERENCE)
    return model, gait, metrics.fixed_point(model, gait)


def _controller(rabbit, model, gait, clock="phase", kp=None, kd=None):
    gains = simulate.gains(rabbit)
    gains = dataclasses.replace(gains, kp=gains.kp if kp is None else kp,
                                kd=gains.kd if kd is None else kd)
    return control.controller(model, gait, gains, clock)


@pytest.fixture(scope="module")
def phase(rabbit, setup):
    model, gait, x0 = setup
    return stability.analyse(model, _controller(rabbit, model, gait), x0, gait.T, HIP)


def test_fixed_point_is_the_gaits_post_impact_state(phase, setup):
    _, gait, x0 = setup
    assert phase.residual < 1e-9, "Newton did not converge on P(z) = z"
    assert np.abs(phase.fixed_point - x0).max() < 1e-3, "closed-loop cycle ≠ optimised gait"
    assert abs(phase.duration - gait.T) < 1e-3


def test_default_cycle_is_stable(phase):
    assert phase.stable and phase.max_abs < 1.0, f"max |λ| = {phase.max_abs}"


def test_linearisation_does_not_depend_on_the_step(rabbit, setup, phase):
    model, gait, x0 = setup
    ctl = _controller(rabbit, model, gait)
    z = stability.reduce(phase.fixed_point)
    D1 = stability.jacobian(model, ctl, z, phase.fixed_point[0], gait.T, HIP, step=1e-5)
    D2 = stability.jacobian(model, ctl, z, phase.fixed_point[0], gait.T, HIP, step=1e-4)
    assert np.abs(D1 - D2).max() < 0.05 * np.abs(D1).max()
    assert abs(np.abs(np.linalg.eigvals(D2)).max() - phase.max_abs) < 0.01


def test_the_map_is_the_hybrid_zero_dynamics(phase):
    """The post-impact correction puts every step on the designed path by mid-step, so only the
    zero dynamics' speed carries over: DP has rank one (Morris & Grizzle 2009)."""
    mags = np.abs(phase.eigenvalues)
    assert mags[0] > 0.1 and mags[1] < 1e-2, mags[:3]


def test_mujoco_decay_agrees_with_the_largest_eigenvalue(rabbit, setup, phase):
    """A +10 % rate perturbation decays in MuJoCo at the rate the analytic map predicts."""
    from mjgait import validate

    _, gait, _ = setup
    run = simulate.simulate(rabbit, gait, perturb=rabbit.simulation.perturb, progress=False)
    agreement = validate.comparison(phase, run.summary["decay_rate"])
    assert agreement["agree"], agreement
