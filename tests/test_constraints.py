"""Each row of design/constraints.py on its own, on made-up inputs: its margin at, just inside and
just outside its bound (g ≥ 0 is met), in its own unit; the report's worst values and the
judge's tolerances. The rows' Jacobians against central differences, all together on one motion:
test_derivatives.py."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

from mjgait import config as cfg
from mjgait.design import constraints as cs
from mjgait.physics import model as md


@pytest.fixture(scope="module")
def problem(rabbit):
    return rabbit.problem


def test_two_sided_is_the_distance_to_the_nearer_bound_near_it():
    g = cs.two_sided(np.array([[[-2.0, 0.0, 2.0, 2.1]]]), 2.0)
    assert g.shape == (1, 4)
    assert g[0, 0] == g[0, 2] == 0.0 and g[0, 1] == 1.0 and g[0, 3] < 0
    assert cs.two_sided(np.array([[[1.99]]]), 2.0)[0, 0] == pytest.approx(0.01, rel=0.01)


def test_knees_are_bounded_both_ways(problem):
    q = np.zeros((3, 5))
    q[:, 1] = [0.0, 0.5 * problem.knee_max, problem.knee_max]
    q[:, 4] = [-0.01, problem.knee_max + 0.01, 0.3]
    g = cs.knees(problem, q).reshape(3, 2)
    assert g[0, 0] == 0.0 and g[2, 0] == 0.0 and g[1, 0] > 0  # at either bound: 0
    assert g[0, 1] < 0 and g[1, 1] < 0 and g[2, 1] > 0  # hyperextended, overbent: violated


def test_clearance_is_a_parabola_over_the_inner_nodes(rabbit, problem):
    model = md.build(rabbit.robot)
    t = np.linspace(0.0, problem.T, 5)
    q = np.tile(np.array(problem.q_final), (5, 1))  # swing foot on the ground at every node
    g = cs.clearance(model, problem, t, q)
    s = t[1:-1] / problem.T
    assert g.shape == (3,)
    assert np.allclose(g, -problem.clearance * 4 * s * (1 - s), atol=1e-6)


def test_the_friction_cone_is_two_rows_a_node(problem):
    mu = problem.mu_opt
    F = np.array([[mu * 100.0, 100.0], [-mu * 100.0, 100.0], [0.0, 100.0], [1.0, -1.0]])
    g = cs.friction(problem, F)
    assert g.shape == (8,)
    assert g[0] == 0.0 == g[5] and g[1] > 0 and g[4] > 0  # on the cone, each side
    assert g[2] == g[6] == pytest.approx(mu * 100.0)
    assert min(g[3], g[7]) < 0  # a foot pulled off the floor: never inside (the sum is 2μFy)


def test_the_start_friction_covers_the_first_window_only(problem):
    p = dataclasses.replace(problem, start_friction_margin=0.5)
    n = 41
    assert cs.start_nodes(n) == int(cs.START_WINDOW * (n - 1)) + 1 == 3
    F = np.tile([0.0, 100.0], (n, 1))
    F[3] = [100.0, 100.0]  # outside the start cone, but after the window
    g = cs.start_friction(p, F)
    assert g.shape == (6,) and np.all(g > 0)
    F[2] = [p.mu_start * 100.0, 100.0]
    assert cs.start_friction(p, F)[2] == pytest.approx(0.0, abs=1e-12)


def test_the_impulse_cone(problem):
    mu = problem.mu_opt
    assert np.allclose(cs.impulse_cone(problem, np.array([mu, 1.0])), [0.0, 2 * mu])
    assert np.all(cs.impulse_cone(problem, np.array([0.0, 1.0])) > 0)
    assert cs.impulse_cone(problem, np.array([-mu * 1.01, 1.0]))[1] < 0


def test_the_touchdown_velocity_bounds(problem):
    p = dataclasses.replace(problem, touchdown_vx_max=0.5, touchdown_vy_min=-0.3)
    g = cs.touchdown_velocity(p, np.array([0.5, -0.3]))
    assert np.allclose(g, [0.0, 1.0, 0.0])
    assert np.all(cs.touchdown_velocity(p, np.array([-0.6, -0.4]))[[1, 2]] < 0)
    none = dataclasses.replace(problem, touchdown_vx_max=None, touchdown_vy_min=-0.3)
    assert cs.touchdown_velocity(none, np.array([9.0, 0.0])).tolist() == [0.3]
    assert cs.has_touchdown_bound(p) and not cs.has_touchdown_bound(
        dataclasses.replace(problem, touchdown_vx_max=None, touchdown_vy_min=None))


def test_the_torque_speed_line(rabbit):
    """τ within the motor's line: at rest ±τmax; driving at half the no-load speed half of it;
    braking the whole of it (model.torque_limits)."""
    drives = cfg.load("rabbit-hardware").robot.actuators
    model = md.build(dataclasses.replace(rabbit.robot, actuators=drives))
    problem, w0 = rabbit.problem, drives.hip.no_load_speed
    tau_max = problem.tau_max
    assert cs.has_torque_speed(model) and not cs.has_torque_speed(md.build(rabbit.robot))
    dq = np.zeros((1, 1, 5))
    dq[..., 1:] = [0.0, w0 / 2, -w0 / 2, w0 / 2]
    tau = np.array([[[tau_max, tau_max / 2, -tau_max / 2, -tau_max]]])
    g = cs.torque_speed(model, problem, tau, dq).reshape(2, 4)  # (upper, lower) × joints
    assert np.allclose(g[0], [0.0, 0.0, 2 * tau_max, 1.5 * tau_max])  # driving: on the line
    assert np.allclose(g[1], [2 * tau_max, 2 * tau_max, 0.0, 0.5 * tau_max])
    assert cs.torque_speed(model, problem, tau * 1.01, dq).reshape(2, 4)[0, 1] < 0
    low, high = md.torque_limits(model, tau_max, dq[0, 0])
    assert high[1:].tolist() == [tau_max, tau_max / 2, tau_max, tau_max / 2]
    assert low[1:].tolist() == [-tau_max, -tau_max, -tau_max / 2, -tau_max]


def test_the_boundary_rates_of_a_transition(problem):
    p = dataclasses.replace(problem, boundary="transition", dq_initial=(1, 2, 3, 4, 5),
                            dq_final=(5, 4, 3, 2, 1))
    dq = np.zeros((3, 5))
    dq[0], dq[-1] = p.dq_initial, p.dq_final
    assert np.allclose(cs.boundary_rates(p, "paper", dq), 0.0)
    assert cs.boundary_rates(p, "paper", dq).shape == (10,)
    assert cs.boundary_rates(p, "exact", dq).shape == (9,)  # q̇1(0) is set by the zero dynamics
    dq[0, 0] += 1.0
    assert np.abs(cs.boundary_rates(p, "paper", dq)).max() == 1.0
    assert np.abs(cs.boundary_rates(p, "exact", dq)).max() == 0.0


def test_the_step_clearance_window(problem):
    p = dataclasses.replace(problem, robust=cfg.Robust(step_up=0.05, edge=0.5))
    L = p.step_length
    x = np.array([-0.2 * L, -cs.STEP_RAMP * L, -0.5 * cs.STEP_RAMP * L, 0.0, 0.25 * L, 0.5 * L,
                  (0.5 + cs.STEP_RAMP) * L, 0.9 * L])
    w, dw = cs._window(p, x)
    assert np.allclose(w, [0, 0, 0.5, 1, 1, 1, 0, 0])
    assert dw[2] > 0 and dw[3] == 0 and dw[4] == 0 and dw[0] == dw[7] == 0


def test_simpson_weights_integrate_cubics_exactly():
    """Odd node counts: cubics exactly; even (Cartwright's last interval): quadratics."""
    for n in (5, 51):
        t = np.linspace(0.0, 2.0, n)
        w = cs.simpson_weights(t)
        assert w @ (t**3 - t) == pytest.approx(2.0**4 / 4 - 2.0, rel=1e-12)
        assert np.all(w > 0)
    for n in (6, 8):
        t = np.linspace(1.0, 3.0, n)  # not from 0: the width is t[-1] − t[0]
        w = cs.simpson_weights(t)
        assert w @ (t**2 + 1) == pytest.approx(26 / 3 + 2, rel=1e-12) and np.all(w > 0)
    tau = np.ones((5, 4))
    assert cs.cost(np.linspace(0, 1, 5), tau) == pytest.approx(4.0)


def _documented() -> tuple[dict, dict]:
    """({grid row: (tolerance, unit)}, {dense entry: (tolerance, unit)}) of docs/optimiser.md's
    feasibility table."""
    text = (Path(__file__).parents[1] / "docs" / "optimiser.md").read_text()
    table = text.split("## Feasibility", 1)[1].split("\n\n")[2]
    grid, dense = {}, {}
    for line in table.splitlines()[2:]:
        row, row_tol, entries, entry_tol, _ = (c.strip() for c in line.strip("|").split("|"))
        for names, tol, out in ((row, row_tol, grid), (entries, entry_tol, dense)):
            value, _, unit = tol.partition(" ")
            for name in re.findall(r"`(\w+)`", names):
                out[name] = (float(value), unit)
    return grid, dense


def test_the_tolerances_are_the_documented_ones():
    """Every tolerance in docs/optimiser.md's table, the grid rows' and the dense entries' with
    its unit, and no other: a loosened tolerance is a looser verdict, said where users read it."""
    grid, dense = _documented()
    assert {k: v for k, (v, _) in grid.items()} == cs.TOLERANCE
    assert dense == {k: (tol, unit) for k, (unit, tol) in cs.REPORT.items()}


@pytest.mark.parametrize("name", sorted(cs.REPORT))
def test_each_dense_entry_is_met_up_to_its_tolerance_and_no_further(name):
    tol = cs.REPORT[name][1]
    assert cs.judge({name: {"violation": tol}})[name] == {"tolerance": tol, "met": True}
    assert not cs.judge({name: {"violation": tol * (1 + 1e-9) + 1e-15}})[name]["met"]


def test_the_judge_holds_each_entry_to_its_tolerance():
    worst = {"torque_peak": {"violation": 0.1}, "rate_peak": {"violation": 0.0101}}
    judged = cs.judge(worst)
    assert judged["torque_peak"]["met"] and not judged["rate_peak"]["met"]
    assert not cs.feasible(worst) and cs.feasible({"torque_peak": {"violation": 0.05}})


@pytest.fixture(scope="module")
def designed(rabbit):
    """The default config's gait and gait.yaml's record of it (every constraint on the dense
    gait)."""
    import mjgait

    result = mjgait.optimise_gait(rabbit)
    return result.gait, result.record


def test_the_report_is_each_constraint_s_worst_on_the_dense_gait(rabbit, designed):
    """gait.yaml's constraints recomputed here from the dense gait: each worst value, its bound,
    and its violation, upper-bounded (value − bound) or lower-bounded (bound − value), ≥ 0."""
    from mjgait.physics import impact as im

    gait, record = designed
    p, model = rabbit.problem, md.build(rabbit.robot)
    got = record["constraints"]
    F = md.ground_reaction(model, gait.q, gait.dq, gait.ddq)
    hit = im.heel_strike(model, gait.q[-1], gait.dq[-1])
    velocity = md.swing_foot(model, gait.q[-1], gait.dq[-1])[1]
    knees = gait.q[:, [1, 4]]
    expected = {
        "knee_min": (knees.min(), 0.0), "knee_max": (knees.max(), p.knee_max),
        "torque_peak": (np.abs(gait.tau).max(), p.tau_max),
        "rate_peak": (np.abs(gait.dq).max(), p.dq_max),
        "friction_ratio_peak": ((np.abs(F[:, 0]) / F[:, 1]).max(), p.mu_opt),
        "normal_force_min": (F[:, 1].min(), p.stance_load_min),
        "impulse_ratio": (abs(hit.impulse[0]) / hit.impulse[1], p.mu_opt),
        "impulse_normal": (hit.impulse[1], 0.0),
        "lift_off_velocity": (hit.lift_velocity[1], 0.0),
        "touchdown_vx": (abs(velocity[0]), p.touchdown_vx_max),
    }
    for name, (value, bound) in expected.items():
        entry = got[name]
        assert entry["value"] == pytest.approx(value, rel=1e-6, abs=1e-9), name
        assert entry["bound"] == bound, name
        lower = name in ("knee_min", "normal_force_min", "impulse_normal", "lift_off_velocity")
        assert entry["violation"] == pytest.approx(max(0.0, bound - value if lower
                                                       else value - bound), abs=1e-9), name
    assert got["torque_peak"]["unit"] == "N·m" and got["rate_peak"]["unit"] == "rad/s"
    assert record["feasible"] and all(t["met"] for t in record["tolerances"].values())
    assert record["tolerances"]["torque_peak"]["tolerance"] == 0.1


def test_a_violated_entry_is_judged_against_its_own_tolerance():
    """A lower-bounded entry below its bound by more than its tolerance fails; at it, passes."""
    worst = {"clearance_margin": {"violation": 1e-3}, "normal_force_min": {"violation": 1.01},
             "knee_min": {"violation": 0.0}}
    judged = cs.judge(worst)
    assert judged["clearance_margin"]["met"] and not judged["normal_force_min"]["met"]
    assert judged["knee_min"]["met"] and not cs.feasible(worst)


def test_the_step_clearance_window_s_slope_is_its_derivative(problem):
    """dw/dx against central differences over both ramps, the plateau and beyond."""
    p = dataclasses.replace(problem, robust=cfg.Robust(step_up=0.05, edge=0.5))
    x = np.linspace(-0.2, 0.5, 701) * p.step_length + 1e-4 / 3  # off the ramps' kinks
    h = 1e-7
    w, dw = cs._window(p, x)
    numeric = (cs._window(p, x + h)[0] - cs._window(p, x - h)[0]) / (2 * h)
    assert np.allclose(dw, numeric, atol=1e-5) and np.abs(dw).max() > 1.0


def test_the_start_window_holds_the_nodes_in_the_step_s_first_5_percent():
    """Node j of n lies at j / (n − 1) of the step: those at or before START_WINDOW = 0.05."""
    for n in range(2, 102):
        assert cs.start_nodes(n) == np.count_nonzero(np.arange(n) / (n - 1) <= 0.05 + 1e-12), n


def test_the_friction_ratio_peak_of_a_lightly_pressed_foot():
    assert cs._ratio_peak(np.array([[0.1, 0.5], [-0.3, 0.6]])) == pytest.approx(0.5)
    assert cs._ratio_peak(np.array([[0.0, 0.0], [0.1, 1.0]])) == np.inf  # not 0 / 0


def test_each_joint_s_boundary_rate_is_its_own_row(problem):
    p = dataclasses.replace(problem, boundary="transition", dq_initial=(0.0,) * 5,
                            dq_final=(0.0,) * 5)
    for formulation, joints in (("paper", range(5)), ("exact", range(1, 5))):
        rows = []
        for j in range(5):
            dq = np.zeros((3, 5))
            dq[0, j] = 1.0
            rows.append(np.flatnonzero(cs.boundary_rates(p, formulation, dq)).tolist())
        assert rows == [[i] if j in joints else [] for j, i in
                        zip(range(5), np.cumsum([j in joints for j in range(5)]) - 1)], formulation


def test_the_residual_bound_is_the_formulation_s(problem):
    assert cs.residual_bound(problem, "paper") == problem.zero_dynamics_tol
    assert cs.residual_bound(problem, "exact") == cs.EXACT_RESIDUAL


def test_an_exact_gait_on_a_trunk_0_7_percent_heavier_fails_its_residual(rabbit):
    """The dense re-check sees a model that is off: the committed `exact` gait's residual on its
    own robot is well inside EXACT_RESIDUAL, on a trunk 0.7 % (140 g) heavier it is not (EXACT_RESIDUAL's
    comment: 1 % gives 0.116 N·m)."""
    from mjgait.design import solution
    from mjgait.design.gait import Gait

    gait = Gait.load(Path(__file__).parent / "baseline")
    own = solution.check(md.build(rabbit.robot), rabbit.problem, "exact", gait)
    robot = rabbit.robot
    heavier = dataclasses.replace(robot, trunk=dataclasses.replace(
        robot.trunk, mass=robot.trunk.mass * 1.007))
    off = solution.check(md.build(heavier), rabbit.problem, "exact", gait)
    assert own["zero_dynamics_residual"]["value"] < 0.2 * cs.EXACT_RESIDUAL
    assert cs.judge(own)["zero_dynamics_residual"]["met"]
    assert not cs.judge(off)["zero_dynamics_residual"]["met"], off["zero_dynamics_residual"]


def test_the_evaluation_is_frozen_and_its_rows_follow_the_problem(rabbit):
    """The optional rows appear exactly when their option is set (a stance load floor above 0,
    not at it), each with its margin."""
    from mjgait.design import trajectory as tj
    from mjgait.design.gait import Gait

    gait = Gait.load(Path(__file__).parent / "baseline")
    model = md.build(rabbit.robot)
    m = tj.Motion(gait.t, gait.q, gait.dq, gait.ddq, np.array(rabbit.problem.q_final))
    ev = cs.evaluate(model, rabbit.problem, "exact", m)
    with pytest.raises(dataclasses.FrozenInstanceError):
        ev.J = 0.0
    assert rabbit.problem.stance_load_min == 0.0 and "stance_load" not in ev.inequalities
    loaded = dataclasses.replace(rabbit.problem, stance_load_min=0.5)
    g = cs.evaluate(model, loaded, "exact", m).inequalities["stance_load"]
    F = md.ground_reaction(model, gait.q, gait.dq, gait.ddq)
    assert np.allclose(g, F[:, 1] - 0.5, rtol=1e-12)
    free = dataclasses.replace(rabbit.problem, boundary="free")
    touchdown = cs.evaluate(model, free, "exact", m).equalities["touchdown"]
    foot = md.points(model, gait.q[-1])[md.POINTS.index("swing_foot")]
    assert np.allclose(touchdown, foot - [free.step_length, 0.0], atol=1e-12)
    assert np.abs(touchdown).max() < 1e-3  # the gait lands where its step ends


def test_every_optional_entry_of_the_report(rabbit):
    """The dense report on the committed gait with every option set (a robust step, the trunk,
    both touchdown bounds, the start friction, the drives' torque–speed line; a free boundary;
    a transition's rates), each entry recomputed here: its value, its bound, its violation."""
    from mjgait.design import solution
    from mjgait.design.gait import Gait
    from mjgait.physics import impact as im

    gait = Gait.load(Path(__file__).parent / "baseline")
    drives = cfg.load("rabbit-hardware").robot.actuators
    model = md.build(dataclasses.replace(rabbit.robot, actuators=drives))
    p = dataclasses.replace(rabbit.problem, robust=cfg.Robust(step_up=0.01, edge=0.5),
                            trunk_lean_max=0.05, touchdown_vx_max=0.4, touchdown_vy_min=-0.1,
                            start_friction_margin=0.5, boundary="free")
    got = solution.check(model, p, "exact", gait)
    q, dq, tau = gait.q, gait.dq, md.inverse_dynamics(model, gait.q, gait.dq, gait.ddq)[:, 1:]
    F = md.ground_reaction(model, q, dq, gait.ddq)
    v = md.swing_foot(model, q[-1], dq[-1])[1]
    foot = md.points(model, q[[0, -1]])[:, md.POINTS.index("swing_foot")]
    n = cs.start_nodes(len(q))
    speed = dq[:, 1:] / model.no_load_speed[1:]
    line = np.concatenate([p.tau_max * (1 - speed) - tau, tau + p.tau_max * (1 + speed)])
    x = foot_x = md.points(model, q[1:-1])[:, md.POINTS.index("swing_foot")]
    step = x[:, 1] - 0.01 * cs._window(p, foot_x[:, 0])[0]
    expected = {  # name: (value, bound, lower bounded)
        "configuration": (np.abs(np.concatenate([q[0] - im.relabel(q[-1]), q[-1] - q[-1]])).max(),
                          0.0, False),
        "touchdown_position": (np.abs(foot - [[-p.step_length, 0], [p.step_length, 0]]).max(),
                               0.0, False),
        "trunk_lean_peak": (np.abs(md.theta(q)[:, 2]).max(), 0.05, False),
        "touchdown_vx": (abs(v[0]), 0.4, False),
        "touchdown_vy": (v[1], -0.1, True),
        "start_friction_ratio_peak": ((np.abs(F[:n, 0]) / F[:n, 1]).max(), p.mu_start, False),
        "torque_speed_margin": (line.min(), 0.0, True),
        "step_clearance_margin": (step.min(), 0.0, True),
        "impact_invariance": (np.abs(dq[0] - im.heel_strike(model, q[-1], dq[-1]).dq_relabelled)
                              .max(), 0.0, False),
    }
    for name, (value, bound, lower) in expected.items():
        entry = got[name]
        assert entry["value"] == pytest.approx(value, rel=1e-9, abs=1e-12), name
        assert entry["bound"] == bound, name
        assert entry["violation"] == pytest.approx(max(0.0, bound - value if lower
                                                       else value - bound), abs=1e-12), name
    assert got["trunk_lean_peak"]["violation"] > 0 and got["touchdown_vx"]["violation"] > 0
    for start, end in ((0.3, 0.2), (0.1, 0.2)):  # the larger at either end
        rates = {"dq_initial": tuple(dq[0] + start), "dq_final": tuple(dq[-1] - end)}
        moving = dataclasses.replace(rabbit.problem, boundary="transition", **rates)
        got = solution.check(model, moving, "exact", gait)
        assert got["boundary_rates"]["value"] == pytest.approx(max(start, end), rel=1e-12)
        assert "impact_invariance" not in got and got["boundary_rates"]["violation"] == \
            pytest.approx(max(start, end), rel=1e-12)
    backward = dataclasses.replace(gait, dq=-gait.dq)  # the swing foot landing backward
    v = md.swing_foot(model, q[-1], -dq[-1])[1]
    assert v[0] < 0 and solution.check(model, p, "exact", backward)["touchdown_vx"]["value"] == \
        pytest.approx(-v[0], rel=1e-12)
