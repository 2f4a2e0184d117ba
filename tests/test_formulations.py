"""The options beside the default solve: the `paper` formulation, the trust-constr level 2, and
`trajectory.elevate` (the degree sweep's warm start)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mjgait.design import constraints as cs
from mjgait.design import gait as gt
from mjgait.physics import model as md
from mjgait.design import optimise as op
from mjgait.config import load
from mjgait.design import solution
from mjgait.design import trajectory as tj

BASELINE = Path(__file__).parent / "baseline"
J_PAPER = 3302.0  # N²·m²·s, README: the `paper` formulation, degree 4, residual bound 2 N·m


def _with_optimiser(config, **changes):
    return dataclasses.replace(config, optimiser=dataclasses.replace(config.optimiser, **changes))


def test_paper_formulation_uses_the_ankle_it_is_allowed():
    """All five joints polynomial: the grid keeps |row-1 residual| ≤ zero_dynamics_tol, so the
    gait leans on an ankle torque of about that bound (README), and J is the README's."""
    config = _with_optimiser(load("rabbit-paper"), formulation="paper")
    result = op.optimise(config)
    assert result.max_violation <= 0.01
    assert result.J == pytest.approx(J_PAPER, rel=0.01)
    model = md.build(config.robot)
    gait = gt.from_solution(model, tj.layout("paper", 4), config.problem, result.x)
    residual = solution.check(model, config.problem, "paper", gait)["zero_dynamics_residual"]
    tol = config.problem.zero_dynamics_tol
    assert 0.75 * tol < residual["value"] <= 1.1 * tol, residual


def _baseline_x(config) -> np.ndarray:
    """The decision vector of the committed reference gait (the default optimum): its knot
    deviations from the straight line and q̇1(0), packed by name."""
    gait = gt.Gait.load(BASELINE)
    p, lay = config.problem, tj.layout("exact", config.optimiser.degree)
    q0, qT = np.array(p.q_initial), np.array(p.q_final)
    values = {"dq1(0)": gait.dq[0, 0]}
    for i in range(1, lay.degree):
        s = i / lay.degree
        q = gait.q[round(s * (len(gait.t) - 1))]
        values |= {f"q{k}(s={i}/{lay.degree})": q[k - 1] - q0[k - 1] - s * (qT - q0)[k - 1]
                   for k in range(2, 6)}
    return tj.pack(lay, values)


def test_trust_constr_restores_feasibility(rabbit):
    """trust-constr alone, from the default optimum disturbed by 0.01 rad per knot (violation
    ≈ 11), returns to the optimum: feasible, J within 1 % of the committed gait's (measured:
    +0.02 % in 30 iterations; 15 stop feasible at +14 %)."""
    stage = dataclasses.replace(rabbit.optimiser.stages[-1], method="trust-constr", starts=1,
                                maxiter=30)
    config = _with_optimiser(rabbit, stages=(stage,))
    obj = op.Objective(config)
    best = _baseline_x(rabbit)
    J_best, g, h = obj.evaluate(best[None])
    assert obj.violation(g, h)[0] < 1e-4, "the reference gait is the default optimum"
    x0 = best + 0.01 * np.random.default_rng(0).standard_normal(best.size)
    _, g, h = obj.evaluate(x0[None])
    assert obj.violation(g, h)[0] > 1.0, "the start must be infeasible"
    result = op.optimise(config, x0=x0)
    assert result.stages[0].method == "trust-constr"
    assert result.max_violation <= stage.tol
    assert result.J <= 1.01 * J_best[0]


@pytest.mark.parametrize("formulation", ["exact", "paper"])
def test_elevate_keeps_the_trajectories(rabbit, formulation):
    """The same polynomials in a finer layout: equal at any time, the other variables kept."""
    p = rabbit.problem
    lay = tj.layout(formulation, 4)
    x = np.random.default_rng(3).uniform(-0.3, 0.3, lay.size)
    t = np.random.default_rng(4).uniform(0.0, p.T, 40)
    for degree in (4, 6, 9):
        new, y = tj.elevate(lay, p, x, degree)
        assert new.degree == degree and y.size == new.size
        np.testing.assert_allclose(tj.polynomial_motion(new, p, y, t),
                                   tj.polynomial_motion(lay, p, x, t), atol=1e-8)
        if formulation == "exact":
            assert y[-1] == x[-1], "q̇1(0) is carried over"
    with pytest.raises(ValueError, match="cannot lower degree"):
        tj.elevate(tj.layout(formulation, 6), p, np.zeros(tj.layout(formulation, 6).size), 4)


def test_exact_residual_bound_fails_a_gait_checked_on_the_wrong_robot(rabbit):
    """The committed default gait meets the `exact` bound on its own robot (0.0037 N·m); its
    samples on a robot with a 1 % heavier trunk leave 0.116 N·m at the unactuated ankle, which
    the `paper` bound (zero_dynamics_tol, 2 N·m) would pass and the `exact` bound fails."""
    gait = gt.Gait.load(BASELINE)
    heavy = dataclasses.replace(rabbit.robot, trunk=dataclasses.replace(
        rabbit.robot.trunk, mass=1.01 * rabbit.robot.trunk.mass))
    verdicts = []
    for robot in (rabbit.robot, heavy):
        worst = solution.check(md.build(robot), rabbit.problem, "exact", gait)
        entry = worst["zero_dynamics_residual"]
        assert entry["unit"] == "N·m" and entry["bound"] < rabbit.problem.zero_dynamics_tol
        assert entry["value"] < rabbit.problem.zero_dynamics_tol  # the paper's bound: both pass
        verdicts.append(cs.judge(worst)["zero_dynamics_residual"]["met"])
    assert verdicts == [True, False]
