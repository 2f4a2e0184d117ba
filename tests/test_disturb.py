"""Each disturbance does what it says, checked on the physics: the push at mid-stance of step 3
in the direction of its sign, friction and trunk mass in MuJoCo only, the floor step under the
landing foot, the controller fed the delayed state, the basin start on the post-impact section;
the rough floor's seeded heights in MuJoCo's geoms and the loop's floor alike and under each
landing foot, the slope's gravity, the payload's mass properties against MuJoCo's own merging of
a point body, and the encoder noise's RMS, independence and seed on the state the controller
saw."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjgait import cli
from mjgait.sim import control, disturb, engine, metrics, mjcf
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
    ({"basin_radius": 2.0}, "basin_radius"), ({"basin_seed": -1}, "basin_seed"),
    ({"rough": -0.01}, "rough = -0.01"), ({"rough": float("inf")}, "rough = inf"),
    ({"rough_seed": 1.5}, "rough_seed"), ({"slope": 50.0}, "slope = 50.0"),
    ({"slope": float("nan")}, "slope = nan"), ({"payload": -1.0}, "payload = -1.0"),
    ({"payload": 2.0, "payload_at": (2.0, 0.0)}, "within the trunk's length"),
    ({"payload": 2.0, "payload_at": (0.1,)}, "payload_at"),
    ({"payload": 2.0, "payload_at": (0.1, float("nan"))}, "payload_at = nan"),
    ({"noise": 2.0}, "noise = 2.0"), ({"noise": -0.001}, "noise"),
    ({"noise_seed": 2 ** 32}, "noise_seed")])
def test_bad_disturbance_is_one_clear_error(rabbit, kw, message):
    with pytest.raises(ConfigError, match=message):
        D(**kw).check(rabbit)


def test_the_window_is_the_disturbed_steps_and_what_survival_exempts():
    W = metrics.Window
    step = disturb.DISTURBED_STEP
    assert D(push=1.0).window(100) == W(first=step, last=step, exempt=(step,))
    assert D(step_height=-0.01).window(100) == W(first=step, last=step, exempt=(step,))
    assert D(basin_radius=0.1).window(100) == W(first=1, last=1, exempt=(disturb.START_STEP,))
    assert D(mu=0.5, mass_scale=1.2, delay=0.001, slope=1.0, payload=2.0,
             noise=0.01).window(100) == W(first=1, last=0, exempt=())
    # each step of a rough floor lands on a new height, up to its last: level after it
    assert D(rough=0.01).window(7) == W(first=step, last=7, exempt=(3, 4, 5, 6, 7))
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
    kept = metrics.survival(summary, steps, rabbit, metrics.Window())["checks"]
    assert (kept["friction_of_mu_outside"], kept["slip_per_step_outside"]) == \
        (checks["friction_of_mu"], checks["slip_per_step"])
    exempt = metrics.survival(summary, steps, rabbit, metrics.Window(exempt=(2,)))["checks"]
    assert exempt["friction_of_mu_outside"]["value"] == max(friction[0], friction[2])
    assert exempt["slip_per_step_outside"]["value"] == max(slip[0], slip[2])
    segment = [{**s, "segment": 0, "segment_step": s["step"]} for s in steps]
    judged = schedule.judge(segment, (rabbit.problem.speed,), len(steps), sim)
    assert (judged["friction_peak_of_mu"], judged["slip_max"]) == (max(friction), max(slip))
    assert judged["checks"]["friction_of_mu"] is checks["friction_of_mu"]["ok"]
    assert judged["checks"]["slip_per_step"] is checks["slip_per_step"]["ok"]


@pytest.mark.parametrize("seed", [0, 11])
def test_the_rough_floor_is_the_seeded_walk_in_mujoco_and_in_the_loop(rabbit, seed):
    """Edges at (k − ½) L from k = 3, heights a random walk of increments within ±h, drawn from
    the seed (a longer walk's floor begins as the shorter one's); MuJoCo's floor, cast down by
    rays, is at those heights, and so is the loop's `_ground` everywhere."""
    h, L, r = 0.02, rabbit.problem.step_length, rabbit.robot.foot_radius
    floor = disturb.floor(rabbit, D(rough=h, rough_seed=seed), 8)
    edges, heights = map(np.array, zip(*floor))
    assert np.allclose(edges, (np.arange(3, 10) - 0.5) * L)
    steps = np.diff(np.concatenate([[0.0], heights]))
    assert np.all(np.abs(steps) <= h) and np.ptp(steps) > 0.5 * h  # spread over the range
    assert floor == disturb.floor(rabbit, D(rough=h, rough_seed=seed), 8)
    assert disturb.floor(rabbit, D(rough=h, rough_seed=seed), 20)[:len(floor)] == floor
    assert disturb.floor(rabbit, D(rough=h, rough_seed=seed + 1), 8) != floor
    scene = disturb.scene(rabbit, D(rough=h, rough_seed=seed), 8)
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(rabbit, scene))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    floor_x, floor_z = engine.floor_of(scene.floor)
    geom = np.zeros(1, np.int32)
    xs = np.concatenate([np.linspace(-2.0, 6.0, 161) + 0.013, edges - 1e-3, edges + 1e-3])
    for x in xs:  # beside the walker (y = 0.3 m), straight down from 1 m
        depth = mujoco.mj_ray(m, d, np.array([x, 0.3, 1.0]), np.array([0.0, 0.0, -1.0]), None,
                              1, -1, geom)
        ground = float(engine._ground(floor_x, floor_z, x))
        assert 1.0 - depth + r == pytest.approx(ground, abs=1e-12), x
        i = int(np.searchsorted(edges, x, side="right"))
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, geom[0]) == f"floor_{i}"


def test_each_step_lands_on_the_rough_floor_s_height(rabbit, gait):
    """On a seeded ±5 mm floor, the stance foot after each heel strike stands on the floor's
    height where it landed."""
    dist = D(rough=0.005, rough_seed=2)
    r = _walk(rabbit, gait, steps=6, rough=0.005, rough_seed=2)
    assert r.summary["verdict"] == "walked"
    floor_x, floor_z = engine.floor_of(disturb.floor(rabbit, dist, 6))
    assert len(set(floor_z[:6])) == 6  # a new height under each of these landings
    for t in r.touchdown_t:
        x, z = r.stance_foot[np.searchsorted(r.t, t) + 2]
        assert z == pytest.approx(float(engine._ground(floor_x, floor_z, x)), abs=1e-3)


@pytest.mark.parametrize("slope", [3.0, -3.0])
def test_a_slope_turns_gravity_in_the_sagittal_plane(rabbit, gait, slope):
    """MuJoCo's gravity is g (−sin α, 0, −cos α) on the level floor; walked, downhill steps are
    quicker and uphill ones slower than the design's."""
    g, a = rabbit.robot.gravity, np.radians(slope)
    m = mujoco.MjModel.from_xml_string(
        mjcf.config_xml(rabbit, disturb.scene(rabbit, D(slope=slope), 4)))
    assert np.allclose(m.opt.gravity, [-g * np.sin(a), 0.0, -g * np.cos(a)], rtol=0, atol=1e-12)
    assert np.linalg.norm(m.opt.gravity) == pytest.approx(g)
    level = mujoco.MjModel.from_xml_string(mjcf.config_xml(rabbit))
    assert np.array_equal(level.opt.gravity, [0.0, 0.0, -g])
    r = _walk(rabbit, gait, steps=2, slope=slope / 6)
    duration = r.steps[1]["duration_error"]
    assert (duration < -0.005) if slope < 0 else (duration > 0.005), duration


def _body(m, name):
    return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)


@pytest.mark.parametrize("at", [None, (0.1, -0.05)])
def test_the_payload_is_a_point_mass_merged_into_the_trunk(rabbit, at):
    """The trunk's mass, centre of mass and moment about y are the trunk's and the point's by the
    parallel-axis theorem, and MuJoCo walks them exactly as it walks the point as a body of its
    own fixed to the trunk: the same mass matrix and bias forces at any state."""
    p, trunk = 7.5, rabbit.robot.trunk
    dist = D(payload=p, payload_at=at)
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(rabbit,
                                                       disturb.scene(rabbit, dist, 4)))
    dx, dz = at if at is not None else (0.0, trunk.length - trunk.com)  # from the trunk's COM
    i = _body(m, "trunk")
    mass = trunk.mass + p
    com = np.array([p * dx, trunk.com * mass + p * dz]) / mass  # (x, z) in the trunk's frame
    iyy = (trunk.inertia + trunk.mass * (com[0] ** 2 + (trunk.com - com[1]) ** 2)
           + p * ((dx - com[0]) ** 2 + (trunk.com + dz - com[1]) ** 2))
    assert m.body_mass[i] == pytest.approx(mass)
    assert np.allclose(m.body_ipos[i], [com[0], 0.0, com[1]], atol=1e-12)
    assert m.body_inertia[i][1] == pytest.approx(iyy, rel=1e-12)
    assert np.allclose(m.body_iquat[i], [1, 0, 0, 0])
    xml = mjcf.config_xml(rabbit)  # the oracle: the point a body fixed at its place
    point = (f'<body name="load" pos="{dx} 0 {trunk.com + dz}"><inertial pos="0 0 0" '
             f'mass="{p}" diaginertia="1e-12 1e-12 1e-12"/></body>')
    one = mujoco.MjModel.from_xml_string(xml.replace('<site name="hip"', point + '<site name="hip"'))
    rng = np.random.default_rng(1)
    for _ in range(5):
        qpos = np.concatenate([[0.3, 0.8], rng.uniform(-1, 1, 5)])
        qvel = rng.uniform(-2, 2, 7)
        got = []
        for model in (m, one):
            data = mujoco.MjData(model)
            data.qpos[:], data.qvel[:] = qpos, qvel
            mujoco.mj_forward(model, data)
            M = np.zeros((model.nv, model.nv))
            mujoco.mj_fullM(model, data, M)
            got.append((M, data.qfrc_bias.copy(), data.subtree_com[_body(model, "trunk")]))
        assert np.allclose(got[0][0], got[1][0], rtol=1e-10, atol=1e-9)
        assert np.allclose(got[0][1], got[1][1], rtol=1e-10, atol=1e-8)
        assert np.allclose(got[0][2], got[1][2], atol=1e-12)


def test_noise_is_gaussian_on_the_seen_q_afresh_each_step_and_seeded(rabbit, gait):
    """Logged at every physics step: what the controller saw, less the walker's q, is zero-mean
    noise of the asked RMS on each of the five angles, uncorrelated from one physics step to the
    next; the torques are the law's on (seen q, clean q̇); the same seed repeats the walk bit for
    bit, another seed does not."""
    sigma, config = 0.004, _every_step(rabbit)
    walk = sm.simulate(config, gait, steps=1, progress=False,
                       disturbance=D(noise=sigma, noise_seed=5))
    e = walk.q_seen - walk.q
    assert len(e) > 800
    assert np.allclose(np.sqrt(np.mean(e ** 2, axis=0)), sigma, rtol=0.08)
    assert np.all(np.abs(e.mean(axis=0)) < 4 * sigma / np.sqrt(len(e)))
    assert np.all(np.abs([np.corrcoef(e[1:, i], e[:-1, i])[0, 1] for i in range(5)]) < 0.1)
    model = md.build(rabbit.robot)
    ctl = control.controller(model, gait, sm.gains(rabbit), rabbit.simulation.clock)
    window = np.flatnonzero(walk.t < rabbit.simulation.impact_duration - 1e-6)
    for k in window[1:]:  # in the impact the correction follows what is seen, step by step
        q, dq = walk.q_seen[k], walk.dq[k]
        cmd = control.command(ctl, q, dq, walk.t[k], control.correction(ctl, q, dq, walk.t[k]))
        assert np.allclose(walk.ctrl[k], mjcf.torques_to_ctrl(cmd.tau, "a"), atol=1e-9)
    again = sm.simulate(config, gait, steps=1, progress=False,
                        disturbance=D(noise=sigma, noise_seed=5))
    other = sm.simulate(config, gait, steps=1, progress=False,
                        disturbance=D(noise=sigma, noise_seed=6))
    assert np.array_equal(again.q_seen, walk.q_seen) and np.array_equal(again.qpos, walk.qpos)
    assert not np.array_equal(other.q_seen[:50], walk.q_seen[:50])
    plain = sm.simulate(config, gait, steps=1, progress=False)
    assert np.array_equal(plain.q_seen, plain.q)  # no noise: the controller sees the walker


def test_a_heavier_trunk_is_survived_and_regulated_by_the_default_controller(rabbit, gait):
    """Trunk mass × 1.5 on the default gait: it walks within the friction and slip limits and
    comes back to a cycle (survived), its step-to-step regulator (on by default) holding the
    settled pace within 2 % of the design's (regulated; without the regulator it settles about
    4 % quicker: tests/test_regulator.py); a disturbed walk's `passed` is the survived verdict."""
    r = sm.simulate(rabbit, gait, progress=False, disturbance=D(mass_scale=1.5))
    v = r.summary["survival"]
    assert rabbit.simulation.speed_gain > 0
    assert r.summary["verdict"] == "walked" and v["survived"] and v["regulated"]
    assert r.summary["passed"] is True
    assert abs(r.summary["duration_error_settled"]) < rabbit.simulation.survival_error
    assert v["checks"]["friction_of_mu_outside"]["ok"] and v["checks"]["slip_per_step_outside"]["ok"]


def test_the_friction_guard_carries_a_push_the_full_law_slides_under(rabbit, gait):
    """15 N·s forward on the default gait: the full law (friction_guard 0) asks more of the floor
    than μ in step 4, the step after the push (measured 1.0 μ), and does not survive; the
    guarded law keeps that step within 0.9 μ (measured 0.56) and survives. Step 3, the pushed
    step, slides at the cone in both: the push itself, exempt. Both without the foot placement
    and the regulator, which change the steps after the push (test_placement.py; with the lean
    to 0.3 rad the guarded law's step 4 reaches 1.0 μ too: docs/decisions.md)."""
    placeless = dataclasses.replace(rabbit, simulation=dataclasses.replace(
        rabbit.simulation, placement_at=0.0, speed_gain=0.0))
    guardless = dataclasses.replace(placeless, simulation=dataclasses.replace(
        placeless.simulation, friction_guard=0.0))
    walks = {name: sm.simulate(c, gait, progress=False, disturbance=D(push=15.0))
             for name, c in (("full", guardless), ("guarded", placeless))}
    full, guarded = (walks[k].summary["survival"] for k in ("full", "guarded"))
    assert not full["survived"] and guarded["survived"]
    assert full["checks"]["friction_of_mu_outside"]["value"] > 0.99
    assert guarded["checks"]["friction_of_mu_outside"]["value"] <= rabbit.simulation.max_friction_ratio
    assert walks["guarded"].steps[2]["friction_single_support"] > 0.99  # the pushed step


@pytest.mark.parametrize("argv, message", [
    (["--slope", "60"], "slope = 60.0"), (["--payload-at", "0.1"], "is not X,Z"),
    (["--noise", "nan"], "noise = nan"), (["--rough", "0.01", "--rough-seed", "-3"],
                                          "rough_seed = -3")])
def test_a_bad_flag_is_one_line(tmp_path, rabbit, capsys, argv, message):
    from mjgait import runio
    from mjgait import config as cfg
    import shutil

    run = tmp_path / "run"
    run.mkdir()
    runio.write_yaml(run / runio.GAIT_YAML, {"config": cfg.to_dict(rabbit)})
    shutil.copy(BASELINE / runio.GAIT_NPZ, run / runio.GAIT_NPZ)
    try:
        code = cli.main(["simulate", str(run), "--steps", "2", *argv])
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    err = capsys.readouterr().err
    assert code == cli.EXIT_BAD_INPUT and message in err and len(err.strip().splitlines()) == 1
    assert not (run / runio.SIM_YAML).exists()
