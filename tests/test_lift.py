"""The recovery step's lift (sim/lift.py) and the reach's length (sim/reach.py): the lift's
bump in the law's outputs, its height from the model's kinematics after a step down, none on a
level or higher floor, and a reach that never shortens a leg that lands straighter than the
reach's own limit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mjgait.config import ConfigError, from_dict, to_dict
from mjgait.design.gait import Gait
from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.sim import control, disturb, lift, reach, simulate

REFERENCE = Path(__file__).parent / "baseline"  # the committed reference gait
_FOOT, _HIP = md.POINTS.index("swing_foot"), md.POINTS.index("hip")


@pytest.fixture(scope="module")
def setup(rabbit):
    model, gait = md.build(rabbit.robot), Gait.load(REFERENCE)
    ctl = simulate.controller(model, gait, rabbit, "phase")
    rec = simulate.recovery_of(model, ctl, rabbit)
    return model, gait, control.leaned(ctl, 0.0, rec.s_until), rec


def _stepped_down(gait: Gait, dq1: float) -> np.ndarray:
    """The gait's pre-impact state with the stance leg dq1 further forward: the swing foot
    lower than the stance foot (a floor found lower)."""
    q = gait.q[-1].copy()
    q[0] += dq1
    return np.concatenate([q, gait.dq[-1]])


def test_the_lift_is_a_bump_from_s0_to_se_with_its_derivatives_and_only_in_q4_q5(setup):
    model, gait, ctl, rec = setup
    s0, sm, se = -0.2, 0.0, 0.15
    up = control.lifted(ctl, 0.2, 0.5, s0, sm, se)
    S = np.linspace(-0.3, 0.3, 601)
    diff = np.array([np.concatenate(control.outputs(up, s)[:3]) -
                     np.concatenate(control.outputs(ctl, s)[:3]) for s in S])
    h, h1, h2 = diff[:, :5], diff[:, 5:10], diff[:, 10:]
    assert np.all(h[:, :3] == 0) and np.all(h1[:, :3] == 0) and np.all(h2[:, :3] == 0)
    assert np.all(h[(S <= s0) | (S >= se)] == 0)
    peak = np.argmin(np.abs(S - sm))
    assert h[peak, 3:] == pytest.approx([0.2, 0.5]) and h1[peak, 3:] == pytest.approx([0, 0])
    assert np.allclose(h[:, 4], 2.5 * h[:, 3]) and h[:, 4].min() >= 0
    ds = S[1] - S[0]
    assert np.allclose(np.gradient(h[:, 3:], ds, axis=0), h1[:, 3:], atol=0.5 * 30 * ds)
    smooth = np.all([np.abs(S - k) > 1.5 * ds for k in (s0, sm, se)], axis=0)  # h'' kinks
    assert np.allclose(np.gradient(h1[:, 3:], ds, axis=0)[smooth], h2[smooth, 3:],
                       atol=1e-2 * abs(h2).max())


@pytest.mark.parametrize("dq1", [0.06, 0.18])  # floors found 30 and 90 mm lower
def test_after_a_step_down_the_swing_foot_is_kept_over_the_floor_it_leaves(setup, dq1):
    model, gait, ctl, rec = setup
    x_pre = _stepped_down(gait, dq1)
    h = -float(md.swing_height(model, x_pre[:5]))
    assert h > 0.025  # the floor found this far down
    found = lift.lift(model, ctl, x_pre, rec.passing)
    assert found is not None
    kappa, dq4, dq5, s0, sm, se = found
    x_post, _ = im.next_state(model, x_pre[:5], x_pre[5:])
    corr = control.correction(ctl, x_post[:5], x_post[5:], 0.0)
    assert (s0, sm, se) == (corr.s0, rec.passing, ctl.law.par[control.S_UNTIL]) and kappa > 0
    up = control.lifted(ctl, dq4, dq5, s0, sm, se)
    for S, slack in ((np.linspace(s0, sm, lift.SAMPLES + 1), lift.TOLERANCE),  # its own grid
                     (np.linspace(s0, sm, 301), 2e-3)):  # and between its samples
        beta = np.array([control.law_lift_bump(s0, sm, se, s)[0] for s in S])
        _, gait_foot = lift.path(model, ctl, control.NO_CORRECTION, S, float(x_post[0]))
        Q, before = lift.path(model, ctl, corr, S, float(x_post[0]))
        _, after = lift.path(model, up, corr, S, float(x_post[0]))
        need = h + gait_foot[:, 1]  # the gait's own height, over the upper floor
        behind = (beta >= 0.5) & (before[:, 0] < 0)
        assert np.any(before[behind, 1] < need[behind] - 0.005)  # unlifted, it comes down on it
        assert np.all(after[behind, 1] >= need[behind] - slack)
        assert np.all(after[:, 1] >= before[:, 1] - 1e-9)  # the lift only raises the foot
    S = np.linspace(s0, sm, lift.SAMPLES + 1)
    Q, before = lift.path(model, ctl, corr, S, float(x_post[0]))
    J = md.point_jacobian(model.point_coef[_FOOT], Q[lift.SAMPLES // 2])[:, 3:]
    assert J @ np.array([dq4, dq5]) == pytest.approx([0.0, kappa], abs=1e-12)  # halfway: up
    # κ is the least lift that meets it: the lowest sample is on its requirement, and a lift
    # 0.1 mm shorter leaves one below it
    beta = np.array([control.law_lift_bump(s0, sm, se, s)[0] for s in S])
    _, gait_foot = lift.path(model, ctl, control.NO_CORRECTION, S, float(x_post[0]))
    behind = (beta >= 0.5) & (before[:, 0] < 0)

    def lowest(k):  # the largest deficit behind the stance foot lifted by k, m
        _, foot = lift.path(model, control.lifted(ctl, k * dq4 / kappa, k * dq5 / kappa, s0, sm,
                                                  se), corr, S, float(x_post[0]))
        return np.max((h + gait_foot[:, 1] - foot[:, 1])[behind])

    assert abs(lowest(kappa)) < 1e-5 and lowest(kappa - 1e-4) > 2e-5


def test_the_path_is_on_the_phase_and_passing_is_where_the_gaits_foot_passes(setup):
    model, gait, ctl, rec = setup
    S = np.linspace(-0.2, 0.2, 41)
    Q, foot = lift.path(model, ctl, control.NO_CORRECTION, S, float(gait.q[0, 0]))
    assert np.allclose([control.law_hip_x(ctl.law, q) for q in Q], S, atol=1e-12)
    assert np.allclose(Q[:, 1:], [control.outputs(ctl, s)[0][1:] for s in S], atol=0)
    assert np.allclose(foot, md.points(model, Q)[:, _FOOT])
    sm = rec.passing
    Q, foot = lift.path(model, ctl, control.NO_CORRECTION, np.array([sm - 1e-3, sm, sm + 1e-3]),
                        float(gait.q[0, 0]))
    assert foot[0, 0] < 0 < foot[2, 0] and abs(foot[1, 0]) < 1e-4
    assert ctl.ref.s[0] < sm < ctl.ref.s[-1]


def test_no_lift_with_the_passing_phase_outside_the_correction_or_on_the_time_clock(
        rabbit, setup):
    model, gait, ctl, rec = setup
    x_pre = _stepped_down(gait, 0.12)
    x_post, _ = im.next_state(model, x_pre[:5], x_pre[5:])
    s0 = control.correction(ctl, x_post[:5], x_post[5:], 0.0).s0
    se = ctl.law.par[control.S_UNTIL]
    assert lift.lift(model, ctl, x_pre, 0.5 * (s0 + se)) is not None
    for s_m in (s0, s0 - 0.01, se, se + 0.01):
        assert lift.lift(model, ctl, x_pre, s_m) is None, s_m
    timed = dataclasses.replace(ctl, clock="time")
    assert lift.lift(model, timed, x_pre, rec.passing) is None
    assert simulate.recovery_of(model, simulate.controller(model, gait, rabbit, "time"),
                                rabbit).passing is None


@pytest.mark.parametrize("dq1", [0.0, -0.04])  # a level floor, a floor found higher
def test_no_lift_where_the_floor_is_not_lower(setup, dq1):
    model, gait, ctl, rec = setup
    assert lift.lift(model, ctl, _stepped_down(gait, dq1), rec.passing) is None


def test_the_planner_lifts_only_a_recovery_step_after_a_step_down(rabbit, setup):
    model, gait, _, _ = setup
    from mjgait.sim import regulator

    base = simulate.controller(model, gait, rabbit, "phase")
    rec = simulate.recovery_of(model, base, rabbit)
    plan = regulator.Planner(model, base, None, rec, gait.fixed_point(model))
    level = plan(2, gait.T, np.concatenate([gait.q[-1], gait.dq[-1]]))
    down = plan(3, 2 * gait.T, _stepped_down(gait, 0.06))
    assert plan.lifts[1] == 0 and level.law.par[control.LIFT4] == 0
    kappa, *par = lift.lift(model, control.leaned(base, 0.0, rec.s_until),
                            _stepped_down(gait, 0.06), rec.passing)
    assert plan.lifts == [0.0, 0.0, kappa] and kappa > 0
    assert list(down.law.par[control.LIFT4:control.LIFT_TO + 1]) == par
    off = dataclasses.replace(rabbit, simulation=dataclasses.replace(rabbit.simulation,
                                                                     recovery_lift=False))
    assert simulate.recovery_of(model, base, off).passing is None


def test_the_nominal_walk_is_unchanged_by_the_lift(rabbit):
    gait = Gait.load(REFERENCE)
    off = dataclasses.replace(rabbit, simulation=dataclasses.replace(rabbit.simulation,
                                                                     recovery_lift=False))
    ours = simulate.simulate(rabbit, gait, steps=4, progress=False)
    theirs = simulate.simulate(off, gait, steps=4, progress=False)
    assert np.array_equal(ours.q, theirs.q) and "lifts" not in ours.summary


def test_recovery_lift_must_be_true_or_false(rabbit):
    data = to_dict(rabbit)
    data["simulation"]["recovery_lift"] = 1
    with pytest.raises(ConfigError, match="simulation.recovery_lift = 1: expected bool"):
        from_dict(data)


def test_the_reach_never_shortens_a_leg_that_lands_straighter_than_its_limit(rabbit):
    """A touchdown on a leg longer than reach.REACH of its length (a free boundary's gait lands
    on straight legs): the reach's first samples follow on from the touchdown, with no step in
    the swing leg's joints where the reach begins."""
    model, gait = md.build(rabbit.robot), Gait.load(REFERENCE)
    legs = np.abs(model.point_coef[_FOOT, 3:]).sum()
    q_T = gait.q[-1].copy()
    q_T[4] = 0.02  # the swing knee nearly straight at the touchdown
    P = md.points(model, q_T)
    assert np.linalg.norm(P[_FOOT] - P[_HIP]) > reach.REACH * legs
    rate = float(md.point_jacobian(model.point_coef[_HIP], q_T)[0] @ gait.dq[-1])
    D, Q, Q1, _ = reach.tail(model, reach.Reach(drop=0.5, forward=0.5, coast=0.02), q_T,
                             gait.dq[-1] / rate, gait.ddq[-1] / rate**2)
    taylor = Q[0] + Q1[0] * (D[1] - D[0])  # the reference's own continuation, 2 mm on
    assert np.abs(Q[1] - taylor).max() < 0.01  # rad (0.154 clipped to the reach's limit)


def test_in_mujoco_the_lifted_step_clears_the_floor_it_leaves_and_simulate_says_so(
        rabbit, tmp_path, capsys):
    """The committed gait blind over a 90 mm step down (its survived boundary): the step after
    it, lifted, clears the floor by more than without the lift, and sim.yaml and the CLI say
    which step was lifted and by how much."""
    from mjgait import cli, runio

    gait = Gait.load(REFERENCE)
    down = dataclasses.replace(disturb.NONE, step_height=-0.09)
    off = dataclasses.replace(rabbit, simulation=dataclasses.replace(rabbit.simulation,
                                                                     recovery_lift=False))
    ours = simulate.simulate(rabbit, gait, steps=6, progress=False, disturbance=down)
    theirs = simulate.simulate(off, gait, steps=6, progress=False, disturbance=down)
    lifted = ours.summary["lifts"]
    assert [x["step"] for x in lifted] == [disturb.DISTURBED_STEP + 1] and \
        0.02 < lifted[0]["lift"] < 0.2  # m
    assert "lifts" not in theirs.summary
    k = disturb.DISTURBED_STEP  # steps[k] is the step after the step down
    assert ours.steps[k]["clearance"] > theirs.steps[k]["clearance"] + 0.003
    run = tmp_path / "run"
    run.mkdir()
    runio.write_yaml(run / runio.GAIT_YAML, {"config": to_dict(rabbit)})
    (run / runio.GAIT_NPZ).write_bytes((REFERENCE / runio.GAIT_NPZ).read_bytes())
    cli.main(["simulate", str(run), "--step-height", "-0.09", "--no-analysis", "--steps", "6"])
    line = next(x for x in capsys.readouterr().out.splitlines() if "recovery lift" in x)
    assert line.strip().startswith(f"recovery lift: step {disturb.DISTURBED_STEP + 1} lifted ")
