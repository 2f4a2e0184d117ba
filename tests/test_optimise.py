"""The optimised gait meets constraints 1–8, checked independently of the optimiser's penalty.

The oracle is MuJoCo: torques, the ankle (zero-dynamics) residual and the ground reaction come
from `mj_inverse` and `mj_rnePostConstraint` on the pinned chain of `mjcf.pinned_xml`, the
swing foot from MuJoCo's kinematics, and the heel strike from MuJoCo's floating-walker mass matrix
and foot Jacobian. None of it calls model.py or constraints.py.
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from mjgait.physics import boundary as bd
from mjgait.design import constraints as cs
from mjgait.design import gait as gt
from mjgait.sim import mjcf
from mjgait.physics import model as md
from mjgait.design import optimise as op
from mjgait.design import solution
from mjgait.design import trajectory as tj
from mjgait.config import load
from mjgait.physics.impact import heel_strike, relabel

J_STAR = 1823.0  # N²·m²·s, free-trajectory direct collocation of the same problem (issue 2)


@pytest.fixture(scope="module")
def rabbit():
    """The paper's problem (`rabbit-paper`): the figures of issue 2 (J = 1925.83 on its 2 mm
    rolling feet, 1.06 J*) are its; the default `rabbit` adds the touchdown-velocity bound."""
    return load("rabbit-paper")


@pytest.fixture(scope="module")
def solved(rabbit):
    result = op.optimise(rabbit)
    model = md.build(rabbit.robot)
    lay = tj.layout(rabbit.optimiser.formulation, rabbit.optimiser.degree)
    return result, gt.from_solution(model, lay, rabbit.problem, result.x)


def _pinned_inverse(robot, gait):
    """(generalised forces in q order (N, 5), ground reaction (N, 2), swing foot xz (N, 2))."""
    m = mujoco.MjModel.from_xml_string(mjcf.pinned_xml(robot))
    d = mujoco.MjData(m)
    S = mjcf.pinned_map(robot)
    forces, reaction, foot = [], [], []
    tip = np.array([0.0, 0.0, -robot.tibia.length])
    for q, dq, ddq in zip(gait.q, gait.dq, gait.ddq):
        d.qpos[:], d.qvel[:], d.qacc[:] = S @ q, S @ dq, S @ ddq
        mujoco.mj_inverse(m, d)
        mujoco.mj_rnePostConstraint(m, d)
        forces.append(S.T @ d.qfrc_inverse)
        reaction.append(d.cfrc_int[1][[3, 5]])  # force of the world on the stance tibia
        b = m.body("swing_tibia").id
        ankle = d.xpos[m.body("stance_tibia").id]  # the slide's roll, r q1
        foot.append((d.xpos[b] + d.xmat[b].reshape(3, 3) @ tip - ankle)[[0, 2]])
    return np.array(forces), np.array(reaction), np.array(foot)


def test_default_gait_meets_every_constraint(rabbit, solved):
    result, gait = solved
    p = rabbit.problem
    forces, F, foot = _pinned_inverse(rabbit.robot, gait)
    tau, ankle = forces[:, 1:], forces[:, 0]
    s = gait.t / p.T
    assert np.abs(ankle).max() < 1.0, f"ankle torque up to {np.abs(ankle).max():.3g} N·m"
    assert np.abs(tau - gait.tau).max() < 1e-6
    assert np.abs(tau).max() <= p.tau_max + 0.01
    assert np.abs(gait.dq).max() <= p.dq_max + 0.01
    knees = gait.q[:, [1, 4]]
    assert knees.min() >= -0.01 and knees.max() <= p.knee_max + 0.01
    assert F[:, 1].min() > 0, "the stance foot must be pressed on the ground"
    ratio = np.abs(F[:, 0]) / F[:, 1]
    assert ratio.max() <= p.mu_opt + 0.01, f"friction ratio {ratio.max():.3f} > {p.mu_opt}"
    inner = slice(1, -1)
    margin = foot[inner, 1] - p.clearance * 4 * s[inner] * (1 - s[inner])
    assert margin.min() > -1e-3, f"swing foot {-margin.min():.2e} m under the clearance bound"
    assert abs(foot[0, 0] + p.step_length) < 1e-3 and abs(foot[-1, 0] - p.step_length) < 1e-3
    assert np.abs(foot[[0, -1], 1]).max() < 1e-3
    cost = np.trapezoid(np.sum(tau**2, axis=1), gait.t)
    assert abs(cost - result.J) < 1e-3 * result.J
    assert cost <= 1.06 * J_STAR, f"J = {cost:.1f} > 1.06 J* = {1.06 * J_STAR:.1f}"


def _mujoco_heel_strike(config, q, dq):
    """Plastic impact computed on MuJoCo's floating walker (leg a stance, its ankle at the origin,
    rolling): the impulse acts at, and stops, foot b's contact point, r below its ankle."""
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(config))
    d = mujoco.MjData(m)
    model = md.build(config.robot)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, q, dq, "a", np.zeros(2))
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    jacp = np.zeros((3, m.nv))
    foot = m.geom("foot_b")
    contact = d.geom_xpos[foot.id] - [0.0, 0.0, config.robot.foot_radius]
    mujoco.mj_jac(m, d, jacp, None, contact, foot.bodyid[0])
    E = jacp[[0, 2]]
    kkt = np.block([[M, -E.T], [E, np.zeros((2, 2))]])
    sol = np.linalg.solve(kkt, np.concatenate([M @ d.qvel, np.zeros(2)]))
    return m, d, sol[: m.nv], sol[m.nv:]


def test_heel_strike_is_periodic_and_inside_the_cone(rabbit, solved):
    _, gait = solved
    m, d, qvel_plus, impulse = _mujoco_heel_strike(rabbit, gait.q[-1], gait.dq[-1])
    # after the impact leg b is the stance leg: read the rates in the paper's coordinates
    _, dq_plus = mjcf.to_paper(d.qpos.copy(), qvel_plus, "b")
    assert np.abs(dq_plus - gait.dq[0]).max() < 0.01, "impact invariance q̇(0) = R Δ q̇(T)"
    assert impulse[1] > 0 and abs(impulse[0]) <= rabbit.problem.mu_opt * impulse[1] + 1e-3
    jacp = np.zeros((3, m.nv))
    old = m.geom("foot_a")
    mujoco.mj_jac(m, d, jacp, None, d.geom_xpos[old.id], old.bodyid[0])
    assert (jacp @ qvel_plus)[2] > 0, "the old stance foot must lift off"


def _level1(config, **changes):
    """The config's level 1 as a stage that always runs, with `changes`."""
    de = next(s for s in config.optimiser.stages if s.method == "differential_evolution")
    return dataclasses.replace(de, **{"when": "always", **changes})


def test_same_seed_same_gait(rabbit):
    stages = (_level1(rabbit, population=40, max_evaluations=400),
              dataclasses.replace(op.local_stage(rabbit), maxiter=15, starts=2))
    small = dataclasses.replace(rabbit, optimiser=dataclasses.replace(
        rabbit.optimiser, seed=7, stages=stages))
    a, b = op.optimise(small), op.optimise(small)
    assert np.array_equal(a.x, b.x)
    assert [s.nfev for s in a.stages] == [s.nfev for s in b.stages]
    fates = lambda r: [{k: v for k, v in f.items() if k != "wall_time"}  # noqa: E731
                       for f in r.stages[1].contribution["starts"]]
    assert fates(a) == fates(b)
    other = op.optimise(dataclasses.replace(small, optimiser=dataclasses.replace(
        small.optimiser, seed=8)))
    # level 1's best is its first member, the guess, in both (level 2 from it is as good as
    # any): the seed shows in the rest of the population it hands on
    assert fates(a)[1]["J_start"] != fates(other)[1]["J_start"], "the seed must matter"


J_STAR_FREE = 1033.3  # N²·m²·s, free-trajectory collocation with a free boundary (issue 9)
POINT_FOOT = 1e-6  # m: a foot radius at which the rolling terms are nil, J*'s problem


def _level2_only(config, degree):
    one = op.level2_only(config)
    return dataclasses.replace(one, optimiser=dataclasses.replace(one.optimiser, degree=degree))


def _solve_and_check(config):
    result = op.optimise(config)
    model = md.build(config.robot)
    gait = gt.from_solution(model, tj.of_config(config), config.problem, result.x)
    worst = solution.check(model, config.problem, config.optimiser.formulation, gait)
    return result, gait, worst, solution.found_boundary(model, config.problem, gait)


def test_free_boundary_reaches_the_free_trajectory_optimum():
    """J* is the paper's problem's: point feet, no stance-load margin (rabbit-free's 2 mm rolling
    feet change it: README's Results)."""
    free = load("rabbit-free")
    free = dataclasses.replace(free, problem=dataclasses.replace(free.problem, stance_load_min=0.0),
                               robot=dataclasses.replace(free.robot, foot_radius=POINT_FOOT))
    config = _level2_only(free, 6)
    result, gait, worst, found = _solve_and_check(config)
    J = float(cs.cost(gait.t, gait.tau))
    assert cs.feasible(worst), {k: v for k, v in cs.judge(worst).items() if not v["met"]}
    assert found["periodic"], found["periodicity_error"]
    assert 0.999 * J_STAR_FREE <= J <= 1.02 * J_STAR_FREE, f"J = {J:.1f}"
    assert abs(J - result.J) < 1e-3 * J


def test_a_level_2_that_meets_nothing_is_solved_again_in_the_gauss_newton_scaling(monkeypatch):
    """rabbit-free with level 2's unscaled solve made to meet nothing by construction: it
    returns its start, the straight line (over its tolerances, asserted), after 0 iterations.
    The same start is then solved in the Gauss–Newton scaling, which meets every row, on the
    optimum rabbit-free's own unscaled solve reaches (J = 1030.443 on its grid), to SLSQP's
    stopping tolerance (ftol of J/J(x0), x0 the start); the two levels after it do not run."""
    local_solve, calls = op.local_solve, []

    def unscaled_meets_nothing(obj, stage, x0, precondition=False, keep_best=False):
        calls.append(precondition)
        if not precondition:
            return np.asarray(x0, float), 0, "no iterations (the test's)"
        return local_solve(obj, stage, x0, precondition, keep_best)

    monkeypatch.setattr(op, "local_solve", unscaled_meets_nothing)
    config = load("rabbit-free")
    result = op.optimise(config)
    assert [s.method for s in result.stages] == ["slsqp"]
    level2 = result.stages[0].contribution
    assert calls == [False, True]
    assert all(f["violation_start"] > 1.0 for f in level2["starts"])  # the unscaled result
    assert level2["unscaled"] == "no start met every row"
    assert level2["scaling"] == "Gauss–Newton Hessian of J at each start"
    ftol = 1e-3 * op.local_stage(config).tol  # of J/J(x0): SLSQP's stopping tolerance
    J0 = level2["starts"][level2["winner"] - 1]["J_start"]
    assert result.max_violation <= 1.0 and abs(result.J - 1030.443) <= ftol * J0


J_STAR_OPTIMTRAJ = 469.65  # N²·m²·s: the free-trajectory collocation of configs/optimtraj.yaml's
#   problem (benchmarks/ipopt_collocation.py, trapezoidal, N = 51 / 101 / 201 / 401 nodes: 470.69
#   / 469.92 / 469.72 / 469.67, second order: the limit 469.65)


def test_the_peers_problem_reaches_its_free_trajectory_optimum():
    """OptimTraj's five-link biped demo (configs/optimtraj.yaml): the rows it lacks are left out,
    and their dense entries; what it bounds holds on the dense gait, checked here from the
    gait: the knees never hyperextend, |u| ≤ 100 N·m, the swing foot rises at lift-off and falls
    at touchdown; J at the collocation's limit (degree 8: 469.70)."""
    config = load("optimtraj")
    result, gait, worst, found = _solve_and_check(config)
    rows = op.Objective(config)._evaluation(result.x[None]).inequalities
    assert not {"friction", "impulse_cone", "clearance"} & set(rows)
    assert {"knees", "torques", "lift_off", "touchdown_velocity", "trunk"} <= set(rows)
    assert not {"friction_ratio_peak", "impulse_ratio", "impulse_normal", "clearance_margin",
                "normal_force_min"} & set(worst)
    assert cs.feasible(worst) and found["periodic"]
    model = md.build(config.robot)
    assert gait.q[:, [1, 4]].min() >= -1e-3 and np.abs(gait.tau).max() <= 100.0 + 0.1
    assert md.swing_foot(model, gait.q[-1], gait.dq[-1])[1][1] <= 1e-3
    assert heel_strike(model, gait.q[-1], gait.dq[-1]).lift_velocity[1] >= -1e-3
    J = float(cs.cost(gait.t, gait.tau))
    assert 0.9995 * J_STAR_OPTIMTRAJ <= J <= 1.001 * J_STAR_OPTIMTRAJ, f"J = {J:.2f}"


def test_free_boundary_of_another_geometry_is_one_step():
    tall = load("tall-biped")  # its geometry; the touchdown bound (for MuJoCo) needs level 1
    tall = dataclasses.replace(tall, problem=dataclasses.replace(tall.problem,
                                                                 touchdown_vx_max=None))
    config = _level2_only(tall, 4)
    _, gait, worst, found = _solve_and_check(config)
    model = md.build(config.robot)
    assert cs.feasible(worst), {k: v for k, v in cs.judge(worst).items() if not v["met"]}
    feet = md.points(model, gait.q[[0, -1]])[:, md.POINTS.index("swing_foot")]
    L = config.problem.step_length
    assert np.allclose(feet, [[-L, 0.0], [L, 0.0]], atol=1e-4), feet
    assert np.allclose(relabel(gait.q[-1]), gait.q[0], atol=1e-4)
    assert found["periodic"]
    guess = bd.symmetric_stance(model, L)
    assert np.abs(gait.q[-1] - guess).max() > 0.05, "the boundary was found, not kept"


def test_level_2_from_the_guess_needs_no_level_1(rabbit, solved):
    """The paper's problem, as shipped: level 2 from the straight line meets every row, so the two
    levels after it (`when: infeasible`) do not run; its J on the grid (the dense gait's,
    gait.yaml's and the README's: 1925.83) to SLSQP's stopping tolerance, ftol·J(x0)."""
    result = solved[0]
    assert [s.method for s in rabbit.optimiser.stages] == ["slsqp", "differential_evolution",
                                                           "slsqp"]
    (level2,) = result.stages
    (fate,) = level2.contribution["starts"]
    assert fate["start"] == "straight line" and fate["violation_start"] > 1.0
    ftol = 1e-3 * rabbit.optimiser.stages[0].tol
    assert abs(result.J - 1925.834) <= ftol * fate["J_start"]


def test_levels_run_after_a_level_2_that_ended_infeasible(rabbit):
    """Level 2 stopped after one iteration from the straight line (many tolerances over, by
    construction): level 1 then searches about the guess, not about that stopped point, and
    level 2 from its starts meets every row; each says why it ran, and the result is the best
    stage's."""
    first = dataclasses.replace(rabbit.optimiser.stages[0], maxiter=1)
    stages = (first, _level1(rabbit, when="infeasible"),
              dataclasses.replace(rabbit.optimiser.stages[2], starts=1))
    config = dataclasses.replace(rabbit, optimiser=dataclasses.replace(rabbit.optimiser,
                                                                       stages=stages))
    result = op.optimise(config)
    stopped, level1, level2 = result.stages
    assert stopped.max_violation > 10.0 and not stopped.success
    reason = f"stage 1 ended {stopped.max_violation:.3g} tolerances over"
    assert level1.contribution["ran because"] == reason
    assert level2.contribution["ran because"] == "stage 2 ended " \
        f"{level1.max_violation:.3g} tolerances over" or level1.success
    assert level1.contribution["grid"] == config.optimiser.stages[1].grid
    fates = level2.contribution["starts"]
    assert fates[0]["start"].startswith("level 1")
    assert level2.success and result.J == level2.J and result.max_violation <= 1.0
    assert abs(result.J - 1925.834) <= 1e-3 * stages[2].tol * fates[0]["J_start"]


def test_a_stage_after_one_that_met_every_row_is_skipped(rabbit, capsys):
    stages = (rabbit.optimiser.stages[0], _level1(rabbit, when="infeasible"))
    config = dataclasses.replace(rabbit, optimiser=dataclasses.replace(rabbit.optimiser,
                                                                       stages=stages))
    result = op.optimise(config)
    assert [s.method for s in result.stages] == ["slsqp"] and result.max_violation <= 1.0
    assert "stage 2/2: differential_evolution not needed (stage 1 met every row)" in \
        capsys.readouterr().err


@pytest.mark.parametrize("n", [11, 12, 51, 1000, 1001])
def test_simpson_weights_are_scipys_rule(n):
    from scipy.integrate import simpson

    t = np.linspace(0.0, 0.5, n)
    f = np.random.default_rng(n).normal(size=n)
    assert cs.simpson_weights(t) @ f == pytest.approx(simpson(f, x=t), abs=1e-14)


def test_dense_gait_matches_an_adaptive_integrator(rabbit, solved):
    """The saved gait's q1 (RK4 on the fine grid) against DOP853 at rtol 1e-11: the zero
    dynamics integrated independently of mjgait's own stepping."""
    from scipy.integrate import solve_ivp

    result, gait = solved
    model = md.build(rabbit.robot)
    lay = tj.of_config(rabbit)
    poly = lambda time: tj.polynomial_motion(lay, rabbit.problem, result.x,  # noqa: E731
                                             np.atleast_1d(time))

    def rhs(time, y):
        pq, pdq, pddq = (a[0] for a in poly(time))
        q, dq = np.concatenate([[y[0]], pq]), np.concatenate([[y[1]], pdq])
        return [y[1], tj.zero_dynamics_ddq1(model, q, dq, pddq)]

    sol = solve_ivp(rhs, (0.0, gait.T), [gait.q[0, 0], gait.dq[0, 0]], method="DOP853",
                    t_eval=gait.t, rtol=1e-11, atol=1e-12)
    assert sol.success
    assert np.abs(sol.y[0] - gait.q[:, 0]).max() < 1e-9
    assert np.abs(sol.y[1] - gait.dq[:, 0]).max() < 1e-8
