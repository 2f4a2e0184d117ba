"""The Poincaré map of the analytic closed loop: fixed point, linearisation, stability verdicts."""

from __future__ import annotations

import dataclasses

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mjgait.sim import control, metrics, simulate, stability
from mjgait.physics import impact
from mjgait.physics import model as md
from mjgait.design.gait import Gait

REFERENCE = Path(__file__).parent / "baseline"  # the committed reference gait of the regression test


HIP = 0.4  # m, the hip height below which the analytic walker has fallen (simulation.min_hip_height)


@pytest.fixture(scope="module")
def setup(rabbit):
    model = md.build(rabbit.robot)
    gait = Gait.load(REFERENCE)
    return model, gait, gait.fixed_point(model)


def _controller(rabbit, model, gait, clock="phase", kp=None, kd=None):
    gains = simulate.gains(rabbit)
    gains = dataclasses.replace(gains, kp=gains.kp if kp is None else kp,
                                kd=gains.kd if kd is None else kd)
    return control.controller(model, gait, gains, clock)


@pytest.fixture(scope="module")
def phase(rabbit, setup):
    model, gait, x0 = setup
    return stability.analyse(model, _controller(rabbit, model, gait), x0, gait.T, HIP)


def _independent_step(model, ctl, x: np.ndarray, T: float) -> np.ndarray:
    """The closed loop's step from post-impact x (10,) by another route than stability.py's:
    scipy's adaptive DOP853 on model.forward_dynamics, the touchdown by its event on the swing
    foot's height (model.swing_foot, after a quarter step), then the plastic impact."""
    corr = control.correction(ctl, x[:5], x[5:], 0.0)

    def rhs(t, y):
        tau = control.command(ctl, y[:5], y[5:], t, corr).tau
        return np.concatenate([y[5:], md.forward_dynamics(model, y[:5], y[5:], tau)])

    def height(t, y):
        return md.swing_foot(model, y[:5], y[5:])[0][1]

    height.terminal, height.direction = True, -1
    tol = dict(method="DOP853", rtol=1e-8, atol=1e-10)
    first = solve_ivp(rhs, (0.0, T / 4), x, **tol)
    rest = solve_ivp(rhs, (T / 4, 3 * T), first.y[:, -1], events=height, **tol)
    y = rest.y_events[0][0]
    return impact.next_state(model, y[:5], y[5:])[0]


@pytest.fixture(scope="module")
def independent(rabbit, setup, phase):
    """(P̃(x*), P̃(x* + δ), P̃(P̃(x* + δ))) with x* stability's fixed point and δ its rates × 1e-3
    (on the section: q unchanged)."""
    model, gait, _ = setup
    ctl = _controller(rabbit, model, gait)
    x = phase.fixed_point
    pushed = x + np.concatenate([np.zeros(5), 1e-3 * x[5:]])
    once = _independent_step(model, ctl, pushed, gait.T)
    return (_independent_step(model, ctl, x, gait.T), once,
            _independent_step(model, ctl, once, gait.T))


def test_fixed_point_is_the_gaits_post_impact_state(phase, setup, independent):
    """stability's fixed point is one of the independent map, to its integration tolerance
    (measured 9e-8); it is the gait's post-impact state to the reference's interpolation
    (measured 2.4e-5 rad, rad/s; the step 5e-7 s longer than T)."""
    _, gait, x0 = setup
    assert np.abs(independent[0] - phase.fixed_point).max() < 1e-6, "P̃(x*) ≠ x*"
    assert np.abs(phase.fixed_point - x0).max() < 1e-4, "closed-loop cycle ≠ optimised gait"
    assert abs(phase.duration - gait.T) < 1e-5


def test_largest_eigenvalue_is_the_independent_maps_contraction(phase, independent):
    """DP has rank one (below), so after one step a deviation lies along its eigenvector and
    the next step shrinks it by |λ1|: the secant ratio of the independent map over a 1e-3
    deviation (its nonlinearity and DOP853's error: 3e-4 measured) is stability's max |λ|."""
    fixed, once, twice = independent
    ratio = np.linalg.norm(twice - fixed) / np.linalg.norm(once - fixed)
    assert ratio == pytest.approx(phase.max_abs, rel=2e-3)
    assert phase.stable


def test_linearisation_does_not_depend_on_the_step(rabbit, setup, phase):
    """Central differences of step 1e-5 and 1e-4 at the fixed point (measured: DP within
    2.1e-3 of its largest entry, max |λ| within 2.6e-4 of the one at x0)."""
    model, gait, x0 = setup
    ctl = _controller(rabbit, model, gait)
    z = stability.reduce(phase.fixed_point)
    D1 = stability.jacobian(model, ctl, z, phase.fixed_point[0], gait.T, HIP, step=1e-5)[0]
    D2 = stability.jacobian(model, ctl, z, phase.fixed_point[0], gait.T, HIP, step=1e-4)[0]
    assert np.abs(D1 - D2).max() < 0.01 * np.abs(D1).max()
    assert abs(np.abs(np.linalg.eigvals(D2)).max() - phase.max_abs) < 1e-3


def test_the_section_jacobian_is_the_reduced_maps_own(rabbit, setup):
    """DP = R A L through the section's chart equals central differences of P on the section
    itself, z ± 1e-5 e_j, to the differences' own noise (measured: 9e-4 of DP's largest entry,
    as between steps 1e-5 and 1e-4; max |λ| to 6e-10)."""
    model, gait, x0 = setup
    ctl = _controller(rabbit, model, gait)
    z = stability.reduce(x0)
    D = stability.jacobian(model, ctl, z, x0[0], gait.T, HIP)[0]
    E = 1e-5 * np.eye(9)
    direct = np.array([stability.poincare(model, ctl, z + e, x0[0], gait.T, HIP)[0]
                       - stability.poincare(model, ctl, z - e, x0[0], gait.T, HIP)[0]
                       for e in E]).T / 2e-5
    assert np.abs(D - direct).max() < 5e-3 * np.abs(direct).max()
    assert np.abs(np.linalg.eigvals(D)).max() == pytest.approx(
        np.abs(np.linalg.eigvals(direct)).max(), abs=1e-6)


def test_the_map_is_the_hybrid_zero_dynamics(phase):
    """The post-impact correction puts every step on the designed path by mid-step, so only the
    zero dynamics' speed carries over: DP has rank one (Morris & Grizzle 2009); the rest of its
    spectrum is below 1e-3 (measured 2.7e-5 at x0, 2.3e-4 at the fixed point)."""
    mags = np.abs(phase.eigenvalues)
    assert mags[0] > 0.1 and mags[1] < 1e-3, mags[:3]


def test_mujoco_decay_agrees_with_the_largest_eigenvalue(rabbit, setup, phase):
    """A +10 % rate perturbation decays in MuJoCo at the rate the analytic map predicts. While
    the deviation is large (its first four steps, ‖x_k − x_∞‖ 0.49 → 0.16 against x_∞'s
    uncertainty, the settled step error ≈ 0.003) each step's ratio is |λ1| to 1.5 %; metrics'
    fit, down to its floor of 3 settled step errors, to 3 % (measured: 0.4 % and 0.8 %)."""
    _, gait, _ = setup
    run = simulate.simulate(rabbit, gait, perturb=rabbit.simulation.perturb, progress=False)
    x = run.impact_state
    dist = np.linalg.norm(x - x[-metrics.LAST:].mean(axis=0), axis=1)
    early = (dist[4] / dist[0]) ** (1 / 4)
    assert early == pytest.approx(phase.max_abs, rel=0.015), dist[:5]
    assert run.summary["decay_rate"] == pytest.approx(phase.max_abs, rel=0.03)


def test_the_gait_sensitivity_norm_is_the_walks_response_to_a_floor_step(rabbit, setup, phase):
    """Hobbelen & Wisse's norm, linearised, against the analytic walk itself: the floor 0.1 mm
    lower at one touchdown, then flat; the 2-norm of the step durations' and lengths' deviations
    over the steps, per m (at 1 mm the length's is 5.5 % lower: not linear)."""
    model, gait, _ = setup
    ctl = _controller(rabbit, model, gait)
    x, h = phase.fixed_point, -1e-4
    T0 = phase.duration
    L0 = md.points(model, stability.single_step(model, ctl, x, gait.T, HIP)[2][:5])[-1, 0]
    dT, dL = [], []
    for k in range(60):
        x, T, x_pre = stability.single_step(model, ctl, x, gait.T, HIP, h if k == 0 else 0.0)
        dT.append(T - T0)
        dL.append(md.points(model, x_pre[:5])[-1, 0] - L0)
    gsn = phase.sensitivity
    assert gsn["duration"] == pytest.approx(np.linalg.norm(dT) / abs(h), rel=0.02)
    assert gsn["length"] == pytest.approx(np.linalg.norm(dL) / abs(h), rel=0.02)
    assert gsn["norm"] == pytest.approx(np.hypot(gsn["duration"], gsn["length"]))
