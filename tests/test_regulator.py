"""The step-to-step speed regulator (sim/regulator.py): the lean it sets, its settled-error
estimate, the whole step map it makes, and what it does to a heavier trunk in MuJoCo."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mjgait.design.gait import Gait
from mjgait.physics import model as md
from mjgait.sim import control, disturb, regulator, simulate, stability, validate

REFERENCE = Path(__file__).parent / "baseline"  # the committed reference gait


GAIN = 0.3  # the fraction of the settled speed error removed a step (docs/decisions.md)


def _gain(config, gain: float):
    return dataclasses.replace(config, simulation=dataclasses.replace(config.simulation,
                                                                      speed_gain=gain))


@pytest.fixture(scope="module")
def regulated(rabbit):
    return _gain(rabbit, GAIN)


@pytest.fixture(scope="module")
def setup(regulated):
    model = md.build(regulated.robot)
    gait = Gait.load(REFERENCE)
    ctl = control.controller(model, gait, simulate.gains(regulated), regulated.simulation.clock)
    return model, gait, ctl, simulate.regulation(model, ctl, gait, regulated)


def test_the_default_config_walks_with_it_and_zero_turns_it_off(rabbit, setup):
    model, gait, ctl, _ = setup
    assert rabbit.simulation.speed_gain == GAIN  # on by default (issue 28, decisions.md)
    assert simulate.regulation(model, ctl, gait, rabbit) is not None
    assert simulate.regulation(model, ctl, gait, _gain(rabbit, 0.0)) is None


def test_the_constants_are_each_controllers_own(rabbit, setup):
    """Made once per process and controller: one with the reach past the touchdown and one
    without share every `par` entry but differ in their reference, and get their own (a, S)."""
    model, gait, taylor, _ = setup  # no reach
    reached = simulate.controller(model, gait, dataclasses.replace(rabbit, simulation=(
        dataclasses.replace(rabbit.simulation, placement_at=0.0))), rabbit.simulation.clock)
    assert np.array_equal(taylor.law.par, reached.law.par)
    first = simulate.regulation(model, taylor, gait, rabbit)
    second = simulate.regulation(model, reached, gait, rabbit)
    a, S = stability.speed_response(model, reached, gait, rabbit.simulation.min_hip_height)
    assert (second.pole, second.sensitivity) == (a, S) != (first.pole, first.sensitivity)


def test_a_lean_turns_the_trunk_back_and_leaves_the_legs(setup):
    model, gait, ctl, _ = setup
    lean = 0.05
    for s in np.linspace(ctl.ref.s[0] - 0.02, ctl.ref.s[-1] + 0.02, 7):  # and beyond the ends
        h, dh, ddh, _ = control.outputs(ctl, s)
        hl, dhl, ddhl, _ = control.outputs(control.leaned(ctl, lean), s)
        assert np.allclose(hl - h, [0, 0, lean, -lean, 0], atol=1e-15)
        assert np.array_equal(dhl, dh) and np.array_equal(ddhl, ddh)
        th, thl = md.theta(h), md.theta(hl)
        assert thl[2] == pytest.approx(th[2] - lean, abs=1e-15)  # the trunk, back
        assert np.allclose(np.delete(thl, 2), np.delete(th, 2), atol=1e-15)  # the legs kept


def test_a_new_lean_blends_in_over_the_step_from_the_last(setup):
    """δ0 at the gait's start, δ from its end on (and past it, in the reach), a smooth quintic
    between whose rates are the h′ and h″ of q3 and q4; the legs as without a lean."""
    model, gait, ctl, _ = setup
    d0, d = 0.02, 0.07
    blended = control.leaned(ctl, d, lean_from=d0)
    a, b = ctl.ref.s[0], blended.law.par[control.S_END]
    for s, want in ((a - 0.01, d0), (a, d0), (b, d), (b + 0.01, d), (ctl.ref.s[-1], d)):
        h, dh, ddh, _ = control.outputs(blended, s)
        hd, dhd, ddhd, _ = control.outputs(control.leaned(ctl, want), s)
        assert np.allclose(h, hd, atol=1e-15) and np.allclose(dh, dhd, atol=1e-12)
        assert np.allclose(ddh, ddhd, atol=1e-9)
    mid = 0.5 * (a + b)
    h, dh, ddh, _ = control.outputs(blended, mid)
    h0 = control.outputs(ctl, mid)[0]
    assert (h - h0)[2] == pytest.approx(0.5 * (d0 + d), abs=1e-15)  # b(½) = ½
    assert np.allclose(np.delete(md.theta(h), 2), np.delete(md.theta(h0), 2), atol=1e-15)
    step = 1e-6
    up, down = (control.outputs(blended, mid + e) for e in (step, -step))
    assert np.allclose(dh, (up[0] - down[0]) / (2 * step), atol=1e-7)
    assert np.allclose(ddh, (up[1] - down[1]) / (2 * step), atol=1e-5)
    assert (dh - control.outputs(ctl, mid)[1])[2] == pytest.approx(1.875 * (d - d0) / (b - a))


def test_the_settled_estimate_ignores_a_decaying_transient_and_integrates_an_offset(setup):
    reg = setup[3]
    e0 = -0.12
    assert regulator.lean(reg, 0.01, reg.pole * e0, e0) == pytest.approx(0.01, abs=1e-15)
    assert regulator.lean(reg, 0.01, 0.02, 0.02) == pytest.approx(0.01 + reg.gain * 0.02)
    small = 0.5 * reg.jump  # an error that moved less than an offset the lean cancels can move it
    assert regulator.lean(reg, 0.0, small, small) == pytest.approx(reg.gain * small)
    big = reg.max_lean / reg.gain + reg.jump  # a settled error beyond what the lean can cancel
    assert regulator.lean(reg, 0.0, big, big - 0.5 * reg.jump) == reg.max_lean  # clipped
    assert regulator.lean(reg, 0.01, 10.0, 0.0) == 0.01  # a jump (a push) holds the lean
    assert regulator.lean(reg, 0.01, -10.0, 0.0) == 0.01  # either way
    at = regulator.lean(reg, 0.0, reg.jump, 0.0)  # a move of exactly the jump is no jump
    assert at == pytest.approx(min(reg.gain * reg.jump / (1 - reg.pole), reg.max_lean)) != 0
    assert reg.jump == pytest.approx((1 - reg.pole) * -reg.sensitivity * reg.max_lean)


def test_the_zero_dynamics_slope_is_the_step_maps_leading_eigenvalue(rabbit, setup):
    model, gait, ctl, reg = setup
    plain = stability.analyse(model, ctl, gait.fixed_point(model), gait.T,
                              rabbit.simulation.min_hip_height)
    assert reg.pole == pytest.approx(plain.max_abs, rel=5e-3)


def test_the_settled_sensitivity_is_that_of_a_lean_held_for_many_steps(rabbit, setup):
    model, gait, ctl, reg = setup
    lean, x = 0.01, gait.fixed_point(model)
    for _ in range(40):  # 0.76⁴⁰ ≈ 2e-5 of the transient left
        start = x
        x, duration, x_pre = stability.single_step(model, control.leaned(ctl, lean), start,
                                                   gait.T, rabbit.simulation.min_hip_height)
    e = regulator.error(ctl, reg.rate, regulator.start(ctl, start), x_pre[:5], duration)
    assert e / lean == pytest.approx(reg.sensitivity, rel=0.02)  # measured 1.2 % apart
    assert reg.sensitivity < 0 and reg.gain == pytest.approx(GAIN / -reg.sensitivity)


def test_the_whole_step_map_is_stable_with_the_lean_near_zero_on_the_model(regulated, setup):
    model, gait, ctl, reg = setup
    whole = validate.analyse(regulated, gait, regulated.simulation.clock, model)
    assert len(whole.eigenvalues) == 12 and whole.stable
    assert abs(whole.lean) < 2e-3  # the analytic closed loop walks its own gait's speed
    assert whole.residual < 1e-8
    # the regulator's one measured error on the cycle is the gait's own speed
    x = whole.fixed_point
    out = stability.single_step(model, control.leaned(ctl, whole.lean), x, gait.T,
                                regulated.simulation.min_hip_height)
    e = regulator.error(ctl, reg.rate, regulator.start(ctl, x), out[2][:5], out[1])
    assert abs(e) < 1e-6


def test_a_heavier_trunk_walks_the_designed_duration_only_with_the_regulator(rabbit, regulated):
    gait = Gait.load(REFERENCE)
    heavy = disturb.Disturbance(mass_scale=1.5)
    on = simulate.simulate(regulated, gait, progress=False, disturbance=heavy)
    off = simulate.simulate(_gain(rabbit, 0.0), gait, progress=False, disturbance=heavy)
    assert on.summary["verdict"] == off.summary["verdict"] == "walked"
    assert abs(on.summary["duration_error_settled"]) < 0.01, on.summary
    assert off.summary["duration_error_settled"] < -0.03, off.summary  # the model's error
    assert on.summary["survival"]["regulated"] and not off.summary["survival"]["regulated"]
    assert off.summary["survival"]["survived"]  # it walks, friction and slip within limits


def test_a_2_degree_downhill_is_regulated_only_with_the_lean_up_to_max_lean(rabbit):
    """The committed gait down a 2° slope (`mjgait stress`'s slope axis): the lean, up to the
    default max_lean (0.3 rad), brings the pace back within survival_error; held within the
    0.15 rad it was, it saturates and the walk settles 14 % fast (docs/decisions.md)."""
    gait = Gait.load(REFERENCE)
    down = disturb.Disturbance(slope=-2.0)
    narrow = dataclasses.replace(rabbit, simulation=dataclasses.replace(rabbit.simulation,
                                                                        max_lean=0.15))
    assert rabbit.simulation.max_lean == 0.3
    wide = simulate.simulate(rabbit, gait, steps=30, progress=False, disturbance=down)
    held = simulate.simulate(narrow, gait, steps=30, progress=False, disturbance=down)
    assert wide.summary["survival"]["regulated"], wide.summary["survival"]
    assert abs(wide.summary["duration_error_settled"]) < rabbit.simulation.survival_error
    assert held.summary["duration_error_settled"] < -rabbit.simulation.survival_error


def test_the_planner_leans_each_step_from_what_it_measured(setup):
    model, gait, ctl, reg = setup
    x0 = gait.fixed_point(model)
    plan = regulator.Planner(model, ctl, reg, None, x0)
    x_pre = np.concatenate([gait.q[-1], gait.dq[-1]])
    slow = 1.1 * gait.T  # steps 10 % long: too slow, so lean forward (δ < 0)
    for k in (2, 3, 4):
        law = plan(k, (k - 1) * slow, x_pre)
    assert plan.leans[:2] == [0.0, 0.0] and plan.leans[2] < 0  # from the second measured step
    assert plan.leans[2] == pytest.approx(reg.gain * (1 / 1.1 - 1), rel=1e-4)
    assert plan.leans[3] < plan.leans[2]
    assert law.law.par[control.LEAN] == plan.leans[-1]


def _walk_with_plan(config, model, gait, dist, steps=12):
    """engine.run as simulate.simulate calls it, with a plan that records the pre-impact state
    it is handed at each heel strike and keeps the controller."""
    import mujoco
    from mjgait.sim import engine, mjcf
    scene = disturb.scene(config, dist, steps)
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(disturb.world(config, dist), scene,
                                                       sensors=True))
    d = mujoco.MjData(m)
    ctl = simulate.controller(model, gait, config, config.simulation.clock)
    x0 = simulate.start_state(model, gait, 0.0, dist)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x0[:5], x0[5:], "a", (0.0, 0.0))
    handed = []

    def plan(k, t, x):
        handed.append(x)
        return ctl

    _, ev = engine.run(m, d, ctl, config.simulation, steps, False, dist, scene.floor, plan)
    return np.array(handed), np.array(ev.impact_state)[:len(handed)]


def test_the_plan_reads_the_encoders_not_the_true_state(rabbit, setup):
    """The step-to-step plan (the regulator, the recovery step's floor) is handed the pre-impact
    state the controller sees: the true one without noise, bit for bit; with σ = 3 mrad encoder
    noise on q, q off the true by σ·√((1 − a)² + a²) RMS (the crossing's interpolation between
    two physics steps' draws: between σ/√2 and σ; measured 2.16 mrad over 12 strikes) and q̇
    the true (the noise is on q alone)."""
    model, gait, _, _ = setup
    handed, true = _walk_with_plan(rabbit, model, gait, disturb.NONE)
    assert np.array_equal(handed, true)
    sigma = 0.003
    handed, true = _walk_with_plan(rabbit, model, gait,
                                   disturb.Disturbance(noise=sigma, noise_seed=1))
    rms = np.sqrt(np.mean((handed[:, :5] - true[:, :5]) ** 2))
    assert sigma / np.sqrt(2) * 0.8 < rms < sigma * 1.2, rms
    assert np.array_equal(handed[:, 5:], true[:, 5:])


def test_the_regulator_starts_level_and_counts_its_steps(setup):
    """The walk starts with no lean, no error, at t = 0; each touchdown measures one step; the
    first measured step sets no lean (it has no step before it); the records are frozen."""
    model, gait, ctl, reg = setup
    x_post = gait.fixed_point(model)
    st = regulator.start(ctl, x_post)
    assert (st.lean, st.error, st.t, st.measured) == (0.0, 0.0, 0.0, 0)
    x_pre = np.concatenate([gait.q[-1], 1.1 * gait.dq[-1]])
    one = regulator.update(ctl, reg, st, x_pre, 0.9 * gait.T)  # fast: e > 0
    assert one.measured == 1 and one.lean == 0.0 and one.error > 0 and one.t == 0.9 * gait.T
    two = regulator.update(ctl, reg, one, x_pre, one.t + 0.9 * gait.T)
    assert two.measured == 2 and two.lean > 0  # fast: lean back
    for record in (st, reg):
        with pytest.raises(dataclasses.FrozenInstanceError):
            record.lean = 1.0 if record is st else None
    with pytest.raises(dataclasses.FrozenInstanceError):
        regulator.Recovery(height=0.005, s_until=0.1, s_normal=0.0).height = 0.0


def test_a_recovery_step_follows_a_floor_off_its_height_either_way(setup):
    """The planner's recovery step starts where the floor found at a heel strike is more than
    `height` off the design's, above or below (|floor| > height, exclusive); the first step's
    lean and floor are recorded as 0."""
    model, gait, ctl, _ = setup
    q = gait.q[-1].copy()
    x0 = gait.fixed_point(model)
    normal, until = ctl.ref.s[0], ctl.ref.s[-1]

    def floor_at(dq5):
        qq = q + np.array([0, 0, 0, 0, dq5])
        return qq, float(md.swing_height(model, qq))

    up, h_up = floor_at(-0.05)
    down, h_down = floor_at(0.05)
    assert h_up * h_down < 0
    for qq, h in ((up, h_up), (down, h_down)):
        for height, recovering in ((abs(h) / 2, True), (abs(h), False)):
            rec = regulator.Recovery(height=height, s_until=until, s_normal=normal)
            plan = regulator.Planner(model, ctl, None, rec, x0)
            assert plan.leans == [0.0] and plan.floors == [0.0]
            c = plan(2, 0.5, np.concatenate([qq, gait.dq[-1]]))
            assert plan.floors[-1] == pytest.approx(h)
            assert c.law.par[control.S_UNTIL] == (until if recovering else normal), (h, height)


def test_the_planner_places_nothing_on_the_gaits_own_speed_and_records_each_step(rabbit):
    model, gait = md.build(rabbit.robot), Gait.load(REFERENCE)
    ctl = simulate.controller(model, gait, rabbit, "phase")
    place = simulate.placement_of(model, ctl, gait, rabbit)
    plan = regulator.Planner(model, ctl, None, None, gait.fixed_point(model), place)
    assert plan.rotations == plan.lifts == plan.floors == plan.leans == [0.0]
    i = int(np.searchsorted(gait.t, 0.6 * gait.T))
    plan.rotations[0] = 1.0  # a stale value, overwritten by step 1's
    assert plan.place(1, gait.t[i], gait.q[i], gait.dq[i]) is None  # within the deadband
    assert plan.rotations == [0.0]
    nxt = plan(1, gait.T, np.concatenate([gait.q[-1], gait.dq[-1]]))
    assert plan.rotations == [0.0, 0.0] and plan.lifts == [0.0, 0.0] and nxt is plan.current
    fast = gait.dq[i] * 2.0  # twice the gait's speed: past the deadband, turned forward
    turned = plan.place(2, gait.t[i], gait.q[i], fast)
    assert turned is not None and plan.rotations[-1] > 0
    assert turned.law.par[control.PLACE] == plan.rotations[-1]


def test_a_payload_is_regulated_within_the_cone_only_with_the_lean_blended(rabbit, monkeypatch):
    """10 kg at the trunk's top (MuJoCo only): the lean blended over each step walks it back to
    the design's pace inside the verdict's 0.9 μ; the same leans stepped at each heel strike
    (the post-impact correction makes them) reach 1.0 μ (docs/decisions.md)."""
    gait = Gait.load(REFERENCE)
    load = disturb.Disturbance(payload=10.0)
    blended = simulate.simulate(rabbit, gait, progress=False, disturbance=load)
    assert blended.summary["survival"]["regulated"], blended.summary["survival"]
    assert max(st["friction_peak"] for st in blended.steps) < 0.9
    stepped = control.leaned
    monkeypatch.setattr(control, "leaned", lambda ctl, lean, s_until=None, lean_from=None:
                        stepped(ctl, lean, s_until))
    held = simulate.simulate(rabbit, gait, progress=False, disturbance=load)
    assert max(st["friction_peak"] for st in held.steps) > 0.99
    assert not held.summary["survival"]["survived"]
