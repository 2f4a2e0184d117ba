"""The joints' drives and the controller's hardware (issue 29): rotors reflected through their
gears, joint friction, the motors' torque–speed line, the sampled controller and the encoders.
The model's side against MuJoCo is in test_model.py (its robots include rabbit-hardware's)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml

from mjgait import config as cfg
from mjgait.campaigns import stress_axes
from mjgait.design import gait as gt
from mjgait.design import optimise as op
from mjgait.design import trajectory as tj
from mjgait.physics import model as md
from mjgait.sim import control, disturb, engine, mjcf
from mjgait.sim import simulate as sm


@pytest.fixture(scope="module")
def hardware():
    return cfg.load("rabbit-hardware")


@pytest.fixture(scope="module")
def motorless(hardware):
    """rabbit-hardware as the paper models it: ideal torque sources, a controller at every
    physics step on exact angles."""
    return dataclasses.replace(
        hardware, robot=dataclasses.replace(hardware.robot, actuators=None),
        simulation=dataclasses.replace(hardware.simulation, control_period=0.0, encoder_counts=0))


def _hardware_yaml() -> dict:
    return yaml.safe_load((cfg.CONFIG_DIR / "rabbit-hardware.yaml").read_text())


@pytest.mark.parametrize("path, value, message", [
    ("robot.actuators.hip.gear", 0.5, "robot.actuators.hip.gear = 0.5: must be in [1, 1000]"),
    ("robot.actuators.knee.rotor_inertia", -1e-4,
     "robot.actuators.knee.rotor_inertia = -0.0001: must be in [0, 0.01]"),
    ("robot.actuators.hip.viscous", -0.1, "robot.actuators.hip.viscous = -0.1: must be ≥ 0"),
    ("robot.actuators.hip.coulomb", 150.0, "robot.actuators.hip.coulomb = 150.0: must be below"),
    ("robot.actuators.hip.no_load_speed", 0.0,
     "robot.actuators.hip.no_load_speed = 0.0: must be positive"),
    ("robot.actuators.hip.torque", 3.0, "robot.actuators.hip.torque: unknown key"),
    ("robot.actuators.knee", None, "robot.actuators.knee: expected a mapping, got None"),
    ("simulation.control_period", 0.0012, "simulation.control_period = 0.0012: must be a whole"),
    ("simulation.control_period", 0.05, "simulation.control_period = 0.05: must be in [0, 0.02]"),
    ("simulation.encoder_counts", 8, "simulation.encoder_counts = 8: must be 0"),
    ("simulation.encoder_counts", 1000.5, "simulation.encoder_counts = 1000.5: expected int"),
])
def test_bad_drives_name_the_key(path, value, message):
    data = _hardware_yaml()
    *head, last = path.split(".")
    node = data
    for key in head:  # copied: the YAML's anchor shares the hip's map with the knee
        node[key] = dict(node[key])
        node = node[key]
    node[last] = value
    with pytest.raises(cfg.ConfigError) as err:
        cfg.from_dict(data)
    assert message in str(err.value)


def test_the_drives_are_off_unless_given(hardware, motorless):
    rabbit = cfg.load("rabbit")
    assert rabbit.robot.actuators is None and rabbit.simulation.control_period == 0
    assert "actuators" not in cfg.to_dict(rabbit)["robot"]  # today's records keep their form
    assert hardware.robot.actuators.hip.armature == pytest.approx(50**2 * 3.32e-4)
    assert 'armature="0.83' in mjcf.config_xml(hardware)
    assert "frictionloss" not in mjcf.config_xml(rabbit)


def test_the_rotors_are_the_armature_on_m_s_diagonal(hardware, motorless, states):
    """M with drives = M without + diag(0, N²J…); the passive ankle's row is untouched, so the
    zero dynamics' form is the same (trajectory.zero_dynamics_coefficients)."""
    q, dq = states
    with_drives, without = md.build(hardware.robot), md.build(motorless.robot)
    J = hardware.robot.actuators.knee.armature
    difference = md.mass_matrix(with_drives, q) - md.mass_matrix(without, q)
    assert np.allclose(difference, np.diag([0.0, J, J, J, J]), atol=1e-12)
    extended = md.extended_mass_matrix(with_drives, q) - md.extended_mass_matrix(without, q)
    assert np.allclose(extended, np.diag([0.0, J, J, J, J, 0.0, 0.0]), atol=1e-12)
    assert np.allclose(md.bias(with_drives, q, dq), md.bias(without, q, dq), atol=1e-12)


def test_the_compiled_drive_is_the_model_s(hardware):
    """law_friction and law_amplifier (the compiled, single-state copies) against
    model.joint_friction and model.torque_limits (the batched oracle), on speeds across the
    line's corners."""
    model = md.build(hardware.robot)
    drive = control.drives(model)
    assert np.array_equal(drive, md.drives(hardware.robot))  # the walker's amplifier reads this
    rng = np.random.default_rng(0)
    tau_max = hardware.problem.tau_max
    for _ in range(200):
        dq = rng.uniform(-12, 12, 5) * rng.choice([1.0, 1e-3], 5)
        tau = rng.uniform(-1.2, 1.2, 4) * tau_max
        friction = [control.law_friction(drive, i, dq[i]) for i in range(5)]
        assert np.allclose(friction, md.joint_friction(model, dq), rtol=1e-13, atol=1e-13)
        low, high = md.torque_limits(model, tau_max, dq)
        clipped = tau.copy()
        hit = control.law_amplifier(drive, tau_max, dq, clipped)
        assert np.allclose(clipped, np.clip(tau, low[1:], high[1:]), rtol=1e-13, atol=1e-12)
        assert hit == bool(np.any((tau < low[1:]) | (tau > high[1:])))
    stopped, backwards = md.torque_limits(model, tau_max, np.array([0, 5.0, -5.0, 10.0, 20.0]))
    assert stopped[1:].tolist() == [-tau_max, -tau_max / 2, -tau_max, -tau_max]  # braking: full
    assert backwards[1:].tolist() == [tau_max / 2, tau_max, 0.0, 0.0]  # driving: the line


def _designed(config):
    result = op.optimise(config)
    assert result.max_violation <= 1.0, f"{config.name}: infeasible by {result.max_violation}"
    return gt.from_solution(md.build(config.robot), tj.of_config(config), config.problem, result.x)


@pytest.fixture(scope="module")
def designed(hardware):
    """rabbit-hardware's gait, designed with its drives."""
    return _designed(hardware)


def test_the_design_pays_for_the_rotors_and_friction(hardware, motorless, designed):
    """The designed torques are the inverse dynamics with the armature and the friction, inside
    the torque–speed line at every sample."""
    model = md.build(hardware.robot)
    g = designed
    tau = md.inverse_dynamics(model, g.q, g.dq, g.ddq)[:, 1:]
    rigid = md.inverse_dynamics(md.build(motorless.robot), g.q, g.dq, g.ddq)
    assert np.abs(tau - rigid[:, 1:]).max() > 10.0, "the drives cost the gait nothing"
    low, high = md.torque_limits(model, hardware.problem.tau_max, g.dq)
    assert np.all(tau >= low[:, 1:] - 0.5) and np.all(tau <= high[:, 1:] + 0.5)


def _walk(config, gait, **kw):
    return sm.simulate(config, gait, steps=3, progress=False, **kw)


def test_the_controller_samples_and_holds(hardware, designed):
    """With a 4 ms period (8 physics steps) the state the controller saw changes only at the
    samples, every 8th physics step from the start; every physics step is logged."""
    period = 8 * hardware.simulation.timestep
    sim = dataclasses.replace(hardware.simulation, log_every=hardware.simulation.timestep,
                              control_period=period, encoder_counts=0)
    r = _walk(dataclasses.replace(hardware, simulation=sim), designed)
    k = np.rint(r.t / sim.timestep).astype(int)
    changed = np.any(np.diff(r.q_seen, axis=0) != 0, axis=1)
    assert changed.any()
    samples_at = k[1:][changed]
    assert np.all(samples_at % 8 == 0), f"the seen state changed between samples at {samples_at[:5]}"


def test_the_encoders_quantise_what_the_controller_sees(hardware, designed):
    """Every angle the controller reads is a whole number of counts (q's rows of mjcf.TO_Q are
    sums of the walker's angles with signs), and the walk differs from the exact encoders'."""
    counts = 4096
    sim = dataclasses.replace(hardware.simulation, encoder_counts=counts)
    r = _walk(dataclasses.replace(hardware, simulation=sim), designed)
    n = r.q_seen / (2 * np.pi / counts)
    assert np.abs(n - np.rint(n)).max() < 1e-6
    exact = _walk(dataclasses.replace(hardware, simulation=dataclasses.replace(
        sim, encoder_counts=0)), designed)
    assert np.abs(exact.q_seen / (2 * np.pi / counts) % 1).max() > 0.1


def test_the_motorless_gait_walked_on_the_motors(hardware, motorless):
    """`walker`: the motorless design's controller on rabbit-hardware as built. Its MJCF has the
    rotors, and the rotors change the walk."""
    gait = _designed(motorless)
    alone = _walk(motorless, gait)
    on = _walk(motorless, gait, walker=hardware)
    assert 'armature="0.83' in on.xml and "armature=\"0.83" not in alone.xml
    assert np.abs(on.impact_state[:2] - alone.impact_state[:2]).max() > 0.05


def test_a_mismatched_model_is_drawn_within_its_spread(hardware):
    spread = 0.1
    base = hardware.robot
    for seed in range(5):
        robot = disturb.mismatched(base, spread, seed)
        for name in ("tibia", "femur", "trunk"):
            a, b = getattr(robot, name), getattr(base, name)
            for key in ("mass", "inertia", "com"):
                ratio = getattr(a, key) / getattr(b, key)
                assert 1 - spread <= ratio <= 1 + spread, (seed, name, key, ratio)
        for name in ("hip", "knee"):
            a, b = getattr(robot.actuators, name), getattr(base.actuators, name)
            assert 1 - spread <= a.rotor_inertia / b.rotor_inertia <= 1 + spread
            assert a.gear == b.gear and a.no_load_speed == b.no_load_speed
    assert disturb.mismatched(base, spread, 1) != disturb.mismatched(base, spread, 2)
    assert disturb.mismatched(base, 0.0, 1) == base


@pytest.mark.parametrize("name, flag", [("period", 0.004), ("encoder", 4096.0), ("model", 0.1)])
def test_the_new_axes_map_magnitudes_to_their_flags(name, flag):
    axis = stress_axes.AXES[name]
    a = axis.magnitude(name, flag, 0.7, 0.0005)
    assert axis.value(name, a, 0.7, 0.0005) == pytest.approx(flag)
    assert stress_axes.requirements([f"{name}={flag}"], 0.7, 0.0005)[name] == pytest.approx(a)


def test_the_hardware_overrides_come_from_the_disturbance(hardware):
    """simulate.hardware: the config's period and encoders unless the disturbance sets them."""
    h = sm.hardware(hardware, disturb.NONE)
    assert h.period == 2 and h.resolution == pytest.approx(2 * np.pi / 200000)
    h = sm.hardware(hardware, disturb.Disturbance(period=0.004, encoder=1000))
    assert h.period == 8 and h.resolution == pytest.approx(2 * np.pi / 1000)
    assert engine.IDEAL.period == 1 and engine.IDEAL.resolution == 0
