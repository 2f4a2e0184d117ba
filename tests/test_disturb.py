"""Each disturbance does what it says, checked on the physics: the push at mid-stance of step 3
in the direction of its sign, friction and trunk mass in MuJoCo only, the floor step under the
landing foot, the controller fed the delayed state, the basin start on the post-impact section."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjgait.sim import control, disturb, metrics, mjcf
from mjgait.campaigns import schedule
from mjgait.physics import model as md
from mjgait.sim import simulate as sm
from mjgait.config import ConfigError
from mjgait.design.gait import Gait

BASELINE = Path(__file__).parent / "baseline"
D = disturb.Disturbance


@pytest.fixture(scope="module")
def gait() -> Gait:
    return Gait.load(BASELINE)


def _walk(config, gait, steps=4, **kw):
    return sm.simulate(config, gait, steps=steps, progress=False, disturbance=D(**kw))


def _every_step(config):
    """config with every physics step logged."""
    sim = dataclasses.replace(config.simulation, log_every=config.simulation.timestep)
    return dataclasses.replace(config, simulation=sim)


def _momentum_x(m, d, qpos, qvel, v) -> tuple[float, float]:
    """(row rootx of M(q) v, the bias force on rootx) at state (qpos, qvel): rootx is a slide
    along x of the root, so M[rootx] v is the walker's total linear momentum in x [N·s] for
    velocities v, and M[rootx] (v' − v) = dt (Σ external Fx − bias) over one physics step."""
    d.qpos[:], d.qvel[:] = qpos, qvel
    mujoco.mj_forward(m, d)
    M = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, M)
    return float(M[0] @ v), float(d.qfrc_bias[0])


@pytest.fixture(scope="module")
def nominal(rabbit, gait):
    return sm.simulate(_every_step(rabbit), gait, steps=3, progress=False)


@pytest.mark.parametrize("push", [5.0, -5.0])
def test_push_is_the_impulse_on_the_trunk_at_the_step_the_hip_passes_the_foot(rabbit, gait,
                                                                              nominal, push):
    """Logged at every physics step, the pushed walk leaves the nominal one in exactly one step:
    step 3's first single-support step with the hip (the trunk's origin, qpos[0]) at or ahead of
    the stance foot. Over it the walker's x momentum changes by the push plus the contact's
    response, dt ΔFx (MuJoCo's semi-implicit step balances momentum to rounding); the steps
    before and after balance with the contact alone: the push acts once."""
    r = sm.simulate(_every_step(rabbit), gait, steps=3, progress=False,
                    disturbance=D(push=push))
    dt = rabbit.simulation.timestep
    assert np.allclose(np.diff(r.t), dt, rtol=0, atol=1e-9), "not every physics step logged"
    n = min(len(r.t), len(nominal.t))
    j = int(np.flatnonzero((r.qvel[:n] != nominal.qvel[:n]).any(axis=1))[0])
    i = j - 1  # the pushed physics step takes sample i to sample j
    ahead = r.qpos[:, 0] - r.stance_foot[:, 0] >= 0
    single_3 = (r.t >= r.impact_t[1] - dt / 4) & (r.t < r.touchdown_t[2])
    assert i == np.flatnonzero(ahead & single_3)[0]
    m = mujoco.MjModel.from_xml_string(r.xml)
    d = mujoco.MjData(m)
    change, _ = _momentum_x(m, d, r.qpos[i], r.qvel[i], r.qvel[j] - nominal.qvel[j])
    response = float((r.foot_force[i, :, 0] - nominal.foot_force[i, :, 0]).sum()) * dt
    assert change == pytest.approx(push + response, abs=1e-9)
    assert abs(response) < 0.1 * abs(push), "the floor's friction took most of the push"
    for k in (i - 1, j, j + 1):  # no push in the steps around it
        step, bias = _momentum_x(m, d, r.qpos[k], r.qvel[k], r.qvel[k + 1] - r.qvel[k])
        assert step == pytest.approx(dt * (r.foot_force[k, :, 0].sum() - bias), abs=1e-9), k


def test_mu_and_trunk_mass_change_mujoco_only(rabbit, gait):
    world = disturb.world(rabbit, D(mu=0.4, mass_scale=1.5))
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(world))
    trunk = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    assert m.body_mass[trunk] == pytest.approx(1.5 * rabbit.robot.trunk.mass)
    assert m.body_inertia[trunk][1] == pytest.approx(1.5 * rabbit.robot.trunk.inertia)
    assert m.geom_friction[floor][0] == pytest.approx(0.4)
    trunk = rabbit.robot.trunk  # nothing else changes
    assert dataclasses.replace(world.robot, trunk=trunk) == rabbit.robot
    assert dataclasses.replace(world.robot.trunk, mass=trunk.mass, inertia=trunk.inertia) == trunk
    r = _walk(rabbit, gait, steps=2, mu=0.4)  # friction is judged against the floor's μ
    f = r.foot_force[r.foot_force[:, :, 1] > 1.0]
    peak = np.max(np.abs(f[:, 0]) / f[:, 1])
    tallied = max(r.summary["friction_single_support_of_mu"], r.summary["friction_strike_peak_of_mu"])
    assert tallied == pytest.approx(peak / 0.4, rel=0.05)


@pytest.mark.parametrize("height", [-0.01, 0.008])
def test_floor_step_is_under_the_landing_of_step_3(rabbit, gait, height):
    r = _walk(rabbit, gait, steps=4, step_height=height)
    assert r.summary["verdict"] == "walked"
    foot = r.stance_foot
    at = [foot[np.searchsorted(r.t, t) + 2, 1] for t in r.touchdown_t]  # just after each strike
    assert at[0] == pytest.approx(0.0, abs=1e-3) and at[1] == pytest.approx(0.0, abs=1e-3)
    assert at[2] == pytest.approx(height, abs=1e-3) and at[3] == pytest.approx(height, abs=1e-3)


def test_delay_feeds_the_controller_the_state_of_n_steps_ago(rabbit, gait):
    r = _walk(rabbit, gait, steps=1, delay=0.001)  # 2 physics steps
    model = md.build(rabbit.robot)
    ctl = control.controller(model, gait, sm.gains(rabbit), rabbit.simulation.clock)
    window = np.flatnonzero(r.t < rabbit.simulation.impact_duration - 1e-6)  # every physics step
    assert np.allclose(np.diff(r.t[window]), rabbit.simulation.timestep)
    for k in window[3:]:
        q, dq = mjcf.to_paper(r.qpos[k - 2], r.qvel[k - 2], "a")
        cmd = control.command(ctl, q, dq, r.t[k], control.correction(ctl, q, dq, r.t[k]))
        assert np.allclose(r.ctrl[k], mjcf.torques_to_ctrl(cmd.tau, "a"), atol=1e-9)
    q, dq = mjcf.to_paper(r.qpos[0], r.qvel[0], "a")  # before the line fills: the start
    cmd = control.command(ctl, q, dq, r.t[1], control.correction(ctl, q, dq, r.t[1]))
    assert np.allclose(r.ctrl[1], mjcf.torques_to_ctrl(cmd.tau, "a"), atol=1e-9)


@pytest.mark.parametrize("seed", [0, 7])
def test_basin_start_is_on_the_section_at_the_radius(rabbit, gait, seed):
    model = md.build(rabbit.robot)
    x_plus = gait.fixed_point(model)
    x0 = disturb.start(model, x_plus, D(basin_radius=0.05, basin_seed=seed))
    assert md.swing_foot(model, x0[:5], x0[5:])[0][1] == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(x0 - x_plus) == pytest.approx(0.05, rel=0.02)
    again = disturb.start(model, x_plus, D(basin_radius=0.05, basin_seed=seed))
    assert np.array_equal(x0, again)
    assert not np.array_equal(x0, disturb.start(model, x_plus, D(basin_radius=0.05,
                                                                 basin_seed=seed + 1)))


@pytest.mark.parametrize("kw, message", [
    ({"push": float("nan")}, "push = nan"), ({"mu": 0.0}, "mu = 0.0"),
    ({"mass_scale": -1.0}, "mass_scale"), ({"step_height": 2.0}, "step_height"),
    ({"delay": 0.0007}, "whole number of physics steps"), ({"delay": -0.001}, "delay"),
    ({"basin_radius": 2.0}, "basin_radius"), ({"basin_seed": -1}, "basin_seed")])
def test_bad_disturbance_is_one_clear_error(rabbit, kw, message):
    with pytest.raises(ConfigError, match=message):
        D(**kw).check(rabbit)


def test_survival_exempts_only_the_disturbed_step():
    assert D(push=1.0).exempt_steps() == (disturb.DISTURBED_STEP,)
    assert D(step_height=-0.01).exempt_steps() == (disturb.DISTURBED_STEP,)
    assert D(basin_radius=0.1).exempt_steps() == (disturb.START_STEP,)
    assert D(mu=0.5, mass_scale=1.2, delay=0.001).exempt_steps() == ()
    assert not D().active and not D(basin_seed=4).active and D(mu=0.7).active


def test_the_three_verdicts_judge_friction_and_slip_alike(rabbit, nominal):
    """The walk's verdict (metrics.summary), a campaign's (metrics.survival) and a schedule's
    (schedule.judge) take the same worst friction and slip from the same steps: the largest
    per-step figure over the steps each judges, and the same limits."""
    steps, summary, sim = list(nominal.steps), nominal.summary, rabbit.simulation
    friction = [s["friction_peak"] for s in steps]
    slip = [s["slip"] for s in steps]
    assert len(steps) == 3 and len(set(friction)) == 3  # distinct: which steps count shows
    checks = summary["checks"]
    assert (checks["friction_of_mu"]["value"], checks["slip_per_step"]["value"]) == \
        (max(friction), max(slip))
    kept = metrics.survival(summary, steps, rabbit, ())["checks"]
    assert (kept["friction_of_mu_outside"], kept["slip_per_step_outside"]) == \
        (checks["friction_of_mu"], checks["slip_per_step"])
    exempt = metrics.survival(summary, steps, rabbit, (2,))["checks"]
    assert exempt["friction_of_mu_outside"]["value"] == max(friction[0], friction[2])
    assert exempt["slip_per_step_outside"]["value"] == max(slip[0], slip[2])
    segment = [{**s, "segment": 0, "segment_step": s["step"]} for s in steps]
    judged = schedule.judge(segment, (rabbit.problem.speed,), len(steps), sim)
    assert (judged["friction_peak_of_mu"], judged["slip_max"]) == (max(friction), max(slip))
    assert judged["checks"]["friction_of_mu"] is checks["friction_of_mu"]["ok"]
    assert judged["checks"]["slip_per_step"] is checks["slip_per_step"]["ok"]
