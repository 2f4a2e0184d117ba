"""Blind terrain: the reference past the designed touchdown (sim/reach.py) and the recovery step
(sim/regulator.py), on the committed gait, in the reference and in MuJoCo."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mjgait.config import ConfigError
from mjgait.design.gait import Gait
from mjgait.physics import model as md
from mjgait.sim import control, disturb, reach, regulator, simulate

REFERENCE = Path(__file__).parent / "baseline"  # the committed reference gait
_FOOT, _HIP = md.POINTS.index("swing_foot"), md.POINTS.index("hip")


def _sim(config, **kw):
    return dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, **kw))


@pytest.fixture(scope="module")
def both(rabbit):
    model, gait = md.build(rabbit.robot), Gait.load(REFERENCE)
    taylor = simulate.controller(model, gait, _sim(rabbit, reach_drop=0.0, placement_at=0.0),
                                 "phase")
    return model, gait, simulate.controller(model, gait, rabbit, "phase"), taylor


def test_up_to_the_grace_the_reference_is_the_gaits_taylor_extension(both):
    _, _, ctl, taylor = both
    s_end = taylor.law.s[-1]
    for s in np.concatenate([np.linspace(taylor.law.s[0], s_end, 9),
                             s_end + np.linspace(0, reach.GRACE, 9)[1:]]):
        for ours, theirs in zip(control.outputs(ctl, s)[:3], control.outputs(taylor, s)[:3]):
            assert np.abs(ours - theirs).max() < 1e-12, s


def test_past_it_the_foot_reaches_down_and_ahead_of_the_hip_and_the_rest_comes_to_rest(rabbit,
                                                                                      both):
    model, gait, ctl, _ = both
    sim = rabbit.simulation
    s0 = ctl.law.s[-1 - 2 * reach.SAMPLES]  # the grace sample: the reach starts here
    h0, h1_0 = control.outputs(ctl, s0)[:2]
    p0 = md.points(model, h0)
    v0 = md.point_jacobian(model.point_coef[_FOOT], h0) @ h1_0  # the foot's d/dθ
    hip_v0 = md.point_jacobian(model.point_coef[_HIP], h0) @ h1_0
    lam, fall, ahead = sim.reach_coast, sim.reach_drop, sim.reach_forward * sim.reach_drop
    legs = rabbit.robot.femur.length + rabbit.robot.tibia.length
    for d in np.linspace(0.0025, 0.2, 40):
        h = control.outputs(ctl, s0 + d)[0]
        p = md.points(model, h)
        c = lam * (1 - np.exp(-d / lam))
        assert p[_HIP, 0] == pytest.approx(s0 + d, abs=1e-6)  # q1 puts the hip at the phase
        leg = np.linalg.norm(p[_FOOT] - p[_HIP])
        if leg < reach.REACH * legs - 1e-4:  # the module docstring's foot, within the reach
            assert p[_FOOT, 1] == pytest.approx(p0[_FOOT, 1] - fall * d + (v0[1] + fall) * c,
                                                abs=5e-5), d
            assert p[_FOOT, 0] - p[_HIP, 0] == pytest.approx(
                p0[_FOOT, 0] - p0[_HIP, 0] + ahead * d + (v0[0] - hip_v0[0] - ahead) * c,
                abs=5e-5), d
        else:  # the leg stretched to the reach, toward that foot
            assert leg == pytest.approx(reach.REACH * legs, abs=2e-4), d
    far = control.outputs(ctl, s0 + 10 * lam)[1]  # the coast's e⁻¹⁰ left
    assert abs(far[1]) < 1e-3 * abs(h1_0[1])  # the stance knee at rest
    assert abs(md.theta(far)[2]) < 1e-3 * abs(md.theta(h1_0)[2])  # and the trunk
    h_end = control.outputs(ctl, ctl.law.s[-1])[0]
    assert md.points(model, h_end)[_FOOT, 1] < -0.15  # the reach goes 15 cm down


def test_a_blind_80_mm_step_down_is_walked_with_the_reach_and_the_recovery_and_not_without(
        rabbit):
    gait = Gait.load(REFERENCE)
    down = disturb.Disturbance(step_height=-0.08)
    ours = simulate.simulate(rabbit, gait, progress=False, disturbance=down)
    assert ours.summary["passed"], ours.summary["survival"]
    for without in ({"reach_drop": 0.0, "placement_at": 0.0},  # the placement needs the reach
                    {"recovery_until": rabbit.simulation.correction_until}):
        theirs = simulate.simulate(_sim(rabbit, **without), gait, progress=False,
                                   disturbance=down)
        assert theirs.summary["verdict"] == "fell", without


def test_the_recovery_step_follows_the_floor_found_at_the_heel_strike(rabbit, both):
    model, gait, ctl, _ = both
    rec = simulate.recovery_of(model, ctl, rabbit)
    plan = regulator.Planner(model, ctl, None, rec, gait.fixed_point(model))
    q = gait.q[-1].copy()
    level = plan(2, gait.T, np.concatenate([q, gait.dq[-1]]))
    q[0] += 0.05  # the stance leg further forward: the swing foot lower than the stance foot
    down = plan(3, 2 * gait.T, np.concatenate([q, gait.dq[-1]]))
    assert plan.floors[1] == pytest.approx(0.0, abs=1e-6)  # the gait lands on its floor
    assert plan.floors[2] == pytest.approx(float(md.swing_height(model, q))) and \
        plan.floors[2] < -rec.height
    assert level.law.par[control.S_UNTIL] == rec.s_normal == ctl.law.par[control.S_UNTIL]
    assert down.law.par[control.S_UNTIL] == rec.s_until > rec.s_normal


@pytest.mark.parametrize("key, value, message", [
    ("reach_drop", -0.1, "reach_drop"), ("reach_coast", 0.0, "reach_coast"),
    ("recovery_until", 0.3, "recovery_until"), ("recovery_height", 0.0, "recovery_height"),
    ("speed_gain", 1.5, "speed_gain"), ("max_lean", 0.0, "max_lean")])
def test_bad_step_to_step_settings_are_one_clear_error(rabbit, key, value, message):
    with pytest.raises(ConfigError, match=message):
        _sim(rabbit, **{key: value}).simulation.check("simulation")


def test_the_robust_design_clears_a_step_up_over_its_window_and_nothing_outside(rabbit):
    from mjgait import config as cfg
    from mjgait.design import constraints as cs
    problem = dataclasses.replace(rabbit.problem, robust=cfg.Robust(step_up=0.05, edge=0.5))
    model, gait = md.build(rabbit.robot), Gait.load(REFERENCE)
    margin = cs.step_clearance(model, problem, gait.q)
    foot = md.points(model, gait.q[1:-1])[:, _FOOT]
    L, ramp = problem.step_length, cs.STEP_RAMP * problem.step_length
    inside = (foot[:, 0] >= 0) & (foot[:, 0] <= 0.5 * L)
    outside = (foot[:, 0] <= -ramp) | (foot[:, 0] >= 0.5 * L + ramp)
    assert inside.any() and outside.any()
    assert np.allclose(margin[inside], foot[inside, 1] - 0.05, atol=1e-15)
    assert np.allclose(margin[outside], foot[outside, 1], atol=1e-15)
    assert margin[inside].min() < 0  # the nominal gait lifts its foot ~20 mm there: it trips
    for bad, message in (({"step_up": 0.0}, "step_up"), ({"step_up": 0.05, "edge": 1.0}, "edge")):
        with pytest.raises(ConfigError, match=message):
            cfg.Robust(**bad).check("problem.robust")
