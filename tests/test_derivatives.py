"""Exact derivatives against central differences: the closed forms of model.py and impact.py,
the forward-mode RK4 of trajectory.py, and every constraint's Jacobian in the optimiser's terms.
The fast RK4 is also checked against a plain RK4 of `zero_dynamics_ddq1` (the oracle)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.design import constraints as cs
from mjgait.design import optimise as op
from mjgait.design import trajectory as tj
from mjgait import config as cfg

_H = 1e-6


def _central(f, x):
    """∂f/∂x by central differences, f's output shape + (len(x),)."""
    return np.stack([(f(x + _H * e) - f(x - _H * e)) / (2 * _H) for e in np.eye(x.size)], -1)


def test_model_closed_form_derivatives(model, states):
    q, dq = states[0][0], states[1][0]
    ddq = np.linspace(-4, 4, 5)
    for closed, f in (
            (md.inverse_dynamics_jacobians(model, q, dq, ddq),
             lambda i: (lambda z: md.inverse_dynamics(model, *[z if k == i else a for k, a in
                                                               enumerate((q, dq, ddq))])))
            , (md.ground_reaction_jacobians(model, q, dq, ddq),
               lambda i: (lambda z: md.ground_reaction(model, *[z if k == i else a for k, a in
                                                                enumerate((q, dq, ddq))])))):
        for i, arg in enumerate((q, dq, ddq)):
            assert np.allclose(closed[i], _central(f(i), arg), atol=1e-6, rtol=1e-7)
    coef = model.point_coef[md.POINTS.index("swing_foot")]
    assert np.allclose(md.point_velocity_jacobian(coef, q, dq),
                       _central(lambda z: md.swing_foot(model, z, dq)[1], q), atol=1e-7)


def test_heel_strike_derivatives(model, states):
    q, dq = states[0][1], states[1][1]
    _, dz_q, dz_v = im.heel_strike_jacobians(model, q, dq)

    def z(qq, vv):
        hit = im.heel_strike(model, qq, vv)
        return np.concatenate([hit.dq_plus, hit.lift_velocity, hit.impulse])

    assert np.allclose(dz_q, _central(lambda a: z(a, dq), q), atol=1e-6, rtol=1e-6)
    assert np.allclose(dz_v, _central(lambda a: z(q, a), dq), atol=1e-6, rtol=1e-6)


def test_zero_dynamics_coefficients_are_the_zero_dynamics(model, states):
    q, dq = states
    ddq_rest = np.linspace(-3, 3, 4) * np.ones((len(q), 1))
    k = tj.zero_dynamics_coefficients(model, q[:, 1:], dq[:, 1:], ddq_rest)
    direct = tj.zero_dynamics_ddq1(model, q, dq, ddq_rest)
    fast = tj.ankle_acceleration(k, np.sin(q[:, 0]), np.cos(q[:, 0]), dq[:, 0])
    assert np.allclose(fast, direct, atol=1e-10), np.abs(fast - direct).max()


def _plain_rk4(model, lay, problem, x, nodes):
    """The oracle: RK4 of `zero_dynamics_ddq1` itself, one step per interval."""
    fine = tj.grid(problem, 2 * nodes - 1)
    pq, pdq, pddq = tj.polynomial_motion(lay, problem, x, fine)
    h = problem.T / (nodes - 1)

    def a(j, y, v):
        return tj.zero_dynamics_ddq1(model, np.r_[y, pq[j]], np.r_[v, pdq[j]], pddq[j])

    y, v = tj.boundary_configurations(lay, problem, x)[0][0], x[lay.index("dq1(0)")]
    out = [y]
    for n in range(nodes - 1):
        j = 2 * n
        k1 = a(j, y, v)
        k2 = a(j + 1, y + h / 2 * v, v + h / 2 * k1)
        k3 = a(j + 1, y + h / 2 * (v + h / 2 * k1), v + h / 2 * k2)
        k4 = a(j + 2, y + h * (v + h / 2 * k2), v + h * k3)
        y, v = (y + h / 6 * (v + 2 * (v + h / 2 * k1) + 2 * (v + h / 2 * k2) + v + h * k3),
                v + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4))
        out.append(y)
    return np.array(out)


@pytest.mark.parametrize("boundary", ["fixed", "free"])
def test_fast_rollout_matches_the_plain_one(rabbit, boundary):
    model, lay = md.build(rabbit.robot), tj.layout("exact", 4, boundary)
    x = tj.straight_line(model, lay, rabbit.problem) + np.random.default_rng(2).uniform(
        -0.2, 0.2, lay.size)
    fast = tj.motion(model, lay, rabbit.problem, x, 21)
    batch = tj.motion(model, lay, rabbit.problem, np.stack([x, x]), 21)
    assert np.allclose(fast.q[:, 0], _plain_rk4(model, lay, rabbit.problem, x, 21), atol=1e-12)
    assert np.allclose(batch.q[1], fast.q, atol=1e-12) and np.allclose(batch.ddq[0], fast.ddq)


@pytest.mark.parametrize("formulation", ["exact", "paper"])
@pytest.mark.parametrize("boundary", ["fixed", "free", "transition"])
def test_every_jacobian_matches_central_differences(rabbit, formulation, boundary):
    rates = {"dq_initial": (0.5, -1.0, 0.3, 0.2, -0.4), "dq_final": (1.0, 0.5, -0.3, 2.0, 0.1)}
    problem = dataclasses.replace(rabbit.problem, boundary=boundary, touchdown_vx_max=0.5,
                                  touchdown_vy_min=-0.3, touchdown_vy_max=0.4,
                                  trunk_lean_max=0.5, stance_load_min=50.0,
                                  robust=cfg.Robust(step_up=0.05), start_friction_margin=0.6,
                                  **(rates if boundary == "transition" else {}))
    drives = cfg.load("rabbit-hardware").robot.actuators  # armature, friction, torque–speed rows
    config = dataclasses.replace(rabbit, problem=problem, optimiser=dataclasses.replace(
        rabbit.optimiser, formulation=formulation, grid=21),
        robot=dataclasses.replace(rabbit.robot, actuators=drives))
    obj = op.Objective(config)
    x = obj.start + np.random.default_rng(1).uniform(-0.1, 0.1, obj.layout.size)
    exact = obj.jacobians(x)
    for k, (closed, part) in enumerate(zip(exact, ("J", "g", "h"))):
        numeric = _central(lambda z: obj.evaluate(z[None])[k][0], x)
        scale = np.abs(numeric).max()
        assert np.abs(closed - numeric).max() <= 1e-6 * scale, f"∂{part}"
    names = set(obj._evaluation(x[None]).inequalities) | set(obj._evaluation(x[None]).equalities)
    rate = "boundary_rates" if boundary == "transition" else "impact_invariance"
    assert {"touchdown_velocity", "trunk", "stance_load", "step_clearance", "start_friction",
            "torque_speed", rate} <= names
    assert ("touchdown" in names) == (boundary == "free")


def test_the_heel_strike_s_map_and_derivatives_are_batched(model, states):
    """heel_strike_jacobians and next_state on a batch of states: each row its own state's
    (the single-state results), next_state = (R q, R q̇⁺); the Impact is frozen."""
    q, dq = states[0][:4], states[1][:4]
    hit, dz_q, dz_v = im.heel_strike_jacobians(model, q, dq)
    x, alone = im.next_state(model, q, dq)
    assert x.shape == (4, 10)
    for i in range(4):
        one, one_q, one_v = im.heel_strike_jacobians(model, q[i], dq[i])
        assert np.allclose(dz_q[i], one_q, rtol=1e-12, atol=1e-12)
        assert np.allclose(dz_v[i], one_v, rtol=1e-12, atol=1e-12)
        assert np.allclose(hit.dq_plus[i], one.dq_plus, rtol=1e-12, atol=1e-12)
        single = im.next_state(model, q[i], dq[i])[0]
        assert np.allclose(x[i], single, rtol=1e-12, atol=1e-12)
        assert np.allclose(single, np.concatenate([im.relabel(q[i]), one.dq_relabelled]))
    with pytest.raises(dataclasses.FrozenInstanceError):
        alone.impulse = None


def test_the_gauss_newton_hessian_is_twice_the_weighted_torque_jacobians(rabbit):
    """Evaluation.gauss_newton = 2 Σ_n w_n ∂τ_nᵀ ∂τ_n (Simpson's weights w), with ∂τ here by
    central differences: J's Hessian without the τ ∂²τ terms, symmetric and positive
    semi-definite."""
    config = dataclasses.replace(rabbit, optimiser=dataclasses.replace(rabbit.optimiser, grid=21))
    obj = op.Objective(config)
    x = obj.start + np.random.default_rng(3).uniform(-0.1, 0.1, obj.layout.size)
    H = obj.gauss_newton(x)
    ev = obj._evaluation(x[None])
    w = cs.simpson_weights(tj.grid(config.problem, 21))
    assert ev.tau.shape[1] == len(w)
    Dtau = _central(lambda z: obj._evaluation(z[None]).tau[0], x)  # (N, 4, D)
    expected = 2 * np.einsum("n,nkd,nke->de", w, Dtau, Dtau)
    assert np.abs(H - expected).max() <= 1e-6 * np.abs(expected).max()
    assert np.allclose(H, H.T) and np.linalg.eigvalsh(H).min() > -1e-9 * np.abs(H).max()
