"""Foot placement within the step (sim/placement.py): the swing leg's rotation in the law's
outputs, the capture-point law on the model, the loop's call at the placement phase, and in
MuJoCo a backward push that stalls without it and is walked with it."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from mjgait.config import ConfigError, from_dict, load, to_dict
from mjgait.design.gait import Gait
from mjgait.physics import model as md
from mjgait.sim import control, disturb, placement, regulator, simulate

REFERENCE = Path(__file__).parent / "baseline"  # the committed reference gait
_FOOT, _HIP = md.POINTS.index("swing_foot"), md.POINTS.index("hip")


def gait_length(gait: Gait) -> float:
    return float(md.points(md.build(load("rabbit").robot), gait.q[-1])[_FOOT, 0])


def _sim(config, **kw):
    return dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, **kw))


@pytest.fixture(scope="module")
def setup(rabbit):
    model, gait = md.build(rabbit.robot), Gait.load(REFERENCE)
    return model, gait, simulate.controller(model, gait, rabbit, "phase")


def test_the_rotation_blends_in_from_the_placement_phase_and_moves_only_the_swing_leg(setup):
    model, gait, ctl = setup
    a, b = ctl.law.par[control.PLACE_FROM], ctl.law.par[control.S_END]
    assert a == pytest.approx(control.phase_at(ctl.ref, gait.T, 0.6)) and \
        b == pytest.approx(float(control.phase(model, gait.q[-1])))
    phi = 0.07
    turned = control.placed(ctl, phi)
    for s in np.concatenate([np.linspace(ctl.law.s[0], a, 5), np.linspace(a, b, 13),
                             b + np.linspace(0.0, 0.1, 5)]):
        h0, h1_0, h2_0, _ = control.outputs(ctl, s)
        h, h1, h2, _ = control.outputs(turned, s)
        u = min(max((s - a) / (b - a), 0.0), 1.0)
        blend = u**3 * (10 - 15 * u + 6 * u**2)
        d_theta = md.theta(h) - md.theta(h0)
        assert np.abs(d_theta[:3]).max() < 1e-14, s  # the stance leg and the trunk
        assert d_theta[3] == pytest.approx(-phi * blend, abs=1e-14)  # the swing leg, turned
        assert d_theta[4] == pytest.approx(-phi * blend, abs=1e-14)  # about the hip
        eps = 1e-7  # the offset's h' and h'' are its derivatives in s

        def offset(x, k):
            return control.outputs(turned, x)[k][3] - control.outputs(ctl, x)[k][3]

        assert h1[3] - h1_0[3] == pytest.approx((offset(s + eps, 0) - offset(s - eps, 0))
                                                / (2 * eps), abs=1e-8)
        assert h2[3] - h2_0[3] == pytest.approx((offset(s + eps, 1) - offset(s - eps, 1))
                                                / (2 * eps), abs=2e-5)
    foot0 = md.points(model, control.outputs(ctl, b)[0])[_FOOT]
    foot = md.points(model, control.outputs(turned, b)[0])[_FOOT]
    assert foot[0] > foot0[0]  # positive φ: forward


def test_the_capture_point_law_on_the_model(rabbit, setup):
    model, gait, ctl = setup
    pl = simulate.placement_of(model, ctl, gait, rabbit)
    t_a = control.gait_time(ctl.ref, float(ctl.law.par[control.PLACE_FROM]))
    q, dq, _ = gait.sample(t_a)
    assert placement.rotation(pl, model, q, dq) == 0.0  # on the gait
    theta, z, rate = placement.com_state(model, q, dq)
    w = model.w / model.total_mass
    assert z == pytest.approx(float(np.cos(md.theta(q)) @ w))
    dt = 1e-7  # ẋ: the centre of mass's x moved along q̇, the rolling ankle's r θ1 with it

    def x(qq):
        return float(np.sin(md.theta(qq)) @ w) + model.foot_radius * qq[0]

    assert rate == pytest.approx((x(q + dt * dq) - x(q - dt * dq)) / (2 * dt), rel=1e-6)
    limit = rabbit.simulation.placement_limit * md.points(model, gait.q[-1])[_FOOT, 0]
    design = placement.landing(model, ctl, 0.0)
    assert design == pytest.approx(md.points(model, gait.q[-1])[_FOOT, 0], abs=1e-3)
    for scale in (1.1, 1.5, 0.6, 2.0, 0.0):
        phi = placement.rotation(pl, model, q, dq * scale)
        if abs(scale - 1) <= rabbit.simulation.placement_deadband:
            assert phi == 0.0
            continue
        shift = (scale - 1) * rate * np.sqrt(z / model.gravity)  # Δx = Δẋ / ω
        shift = float(np.clip(shift, -limit, limit))
        # the rotated reference's foot comes down Δx further (to the table's resolution)
        assert placement.landing(model, ctl, phi) - design == pytest.approx(shift, abs=1e-3)
        assert np.sign(phi) == np.sign(scale - 1)  # faster: a longer step


def test_the_landing_is_the_rotated_references_first_touchdown(setup):
    model, gait, ctl = setup
    for phi in (-0.08, 0.0, 0.05):
        x = placement.landing(model, ctl, phi)
        turned = control.placed(ctl, phi)
        s = np.linspace(ctl.law.par[control.PLACE_FROM], ctl.law.s[-1], 4000)
        q = np.array([control.outputs(turned, v)[0] for v in s])
        i = int(np.flatnonzero(md.swing_height(model, q) <= 0)[0])  # first sample on the floor
        assert md.points(model, q[i - 1])[_FOOT, 0] - 1e-4 <= x <= \
            md.points(model, q[i])[_FOOT, 0] + 1e-4, phi


def test_the_loop_asks_once_a_step_at_the_placement_phase_and_the_nominal_walk_is_unchanged(
        rabbit, setup):
    model, gait, ctl = setup
    asked = []
    real = regulator.Planner.place

    def spy(self, k, elapsed, q, dq):
        asked.append((k, elapsed, control.law_hip_x(ctl.law, q)))
        return real(self, k, elapsed, q, dq)

    regulator.Planner.place = spy
    try:
        ours = simulate.simulate(rabbit, gait, steps=4, progress=False)
    finally:
        regulator.Planner.place = real
    theirs = simulate.simulate(_sim(rabbit, placement_at=0.0), gait, steps=4, progress=False)
    assert [k for k, *_ in asked] == [1, 2, 3, 4]
    a, dt = ctl.law.par[control.PLACE_FROM], rabbit.simulation.timestep
    for _, elapsed, theta in asked:  # the first sample past s_a: within a physics step of it
        assert a <= theta < a + 2.0 * dt and elapsed == pytest.approx(0.6 * gait.T, abs=0.01)
    assert np.array_equal(ours.q, theirs.q) and np.array_equal(ours.tau, theirs.tau)


def test_a_backward_push_that_stalls_without_placement_is_walked_with_it(rabbit):
    gait = Gait.load(REFERENCE)
    push = disturb.Disturbance(push=-31.25)  # N·s; the default gait's boundary is −30.94
    ours = simulate.simulate(rabbit, gait, progress=False, disturbance=push)
    theirs = simulate.simulate(_sim(rabbit, placement_at=0.0), gait, progress=False,
                               disturbance=push)
    assert ours.summary["passed"], ours.summary["survival"]
    assert not theirs.summary["passed"] and theirs.summary["reason"] == "no heel strike"
    placed = ours.summary["placements"]  # sim.yaml's: the pushed step turned back, shorter
    assert placed[0]["step"] == disturb.DISTURBED_STEP and placed[0]["rotation"] < 0
    assert ours.steps[2]["length"] < 0.98 * gait_length(gait)
    assert "placements" not in theirs.summary


@pytest.mark.parametrize("key, value", [("placement_at", 0.3), ("placement_at", 1.0),
                                        ("placement_limit", 0.0), ("placement_limit", 0.6),
                                        ("placement_deadband", -0.1)])
def test_a_placement_setting_out_of_range_is_one_error_naming_it(rabbit, key, value):
    data = to_dict(rabbit)
    data["simulation"][key] = value
    with pytest.raises(ConfigError, match=f"simulation.{key}"):
        from_dict(data)


def test_mjgait_simulate_says_which_steps_it_placed(tmp_path, capsys):
    from mjgait import cli, runio

    run = tmp_path / "run"
    run.mkdir()
    runio.write_yaml(run / runio.GAIT_YAML, {"config": to_dict(load("rabbit"))})
    (run / runio.GAIT_NPZ).write_bytes((REFERENCE / runio.GAIT_NPZ).read_bytes())
    assert cli.main(["simulate", str(run), "--push", "-31.25", "--no-analysis"]) == 0
    out = capsys.readouterr().out
    line = next(x for x in out.splitlines() if "foot placement" in x)
    assert line.strip().startswith(f"foot placement: step {disturb.DISTURBED_STEP} turned -0.")
    assert runio.read_yaml(run / "sim.yaml")["summary"]["placements"][0]["rotation"] < 0


def test_the_placement_without_the_reach_is_one_error_naming_both(rabbit):
    data = to_dict(rabbit)
    data["simulation"]["reach_drop"] = 0.0
    with pytest.raises(ConfigError, match=r"simulation.placement_at .*\(simulation.reach_drop"):
        from_dict(data)
    data["simulation"]["placement_at"] = 0.0
    assert from_dict(data).simulation.reach_drop == 0.0
