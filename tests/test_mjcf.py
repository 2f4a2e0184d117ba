"""The MJCF walker against the model: mass properties, kinematics, the coordinate maps, contacts."""

from __future__ import annotations

import dataclasses
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from mjgait import config as cfg
from mjgait.sim import mjcf
from mjgait.physics import model as md

FOOT = np.array([0.3, 0.0])  # stance foot point (x, z) [m]


@pytest.fixture(scope="session")
def walker(robot, rabbit):
    xml = mjcf.walker_xml(robot, rabbit.simulation, rabbit.problem.mu, rabbit.problem.tau_max)
    m = mujoco.MjModel.from_xml_string(xml)
    return m, mujoco.MjData(m)


def _xz(p):
    """World (x, z): the model's (x, y)."""
    return p[[0, 2]]


def _id(m, kind, name):
    return mujoco.mj_name2id(m, kind, name)


def test_compiled_mass_properties(robot, walker):
    m, _ = walker
    links = {"trunk": (robot.trunk, robot.trunk.com)}
    for side in mjcf.STANCES:
        links[f"femur_{side}"] = (robot.femur, -robot.femur.com)
        links[f"tibia_{side}"] = (robot.tibia, -robot.tibia.com)
    assert m.nbody == 1 + len(links), f"bodies: {[m.body(i).name for i in range(m.nbody)]}"
    for name, (link, z) in links.items():
        b = m.body(name)
        got = (b.mass[0], b.inertia[1], *b.ipos)
        want = (link.mass, link.inertia, 0.0, 0.0, z)
        assert got == want, f"{name}: (mass, I_y, ipos) = {got}, the robot's {want}"
        assert np.array_equal(b.iquat, [1, 0, 0, 0]), f"{name}: inertia frame rotated, {b.iquat}"
        I = b.inertia
        assert I[0] + I[2] >= I[1] and I.min() > 0, f"{name}: inertia {I} breaks the triangle rule"


def test_joint_and_motor_order(rabbit, walker):
    m, _ = walker
    joints = tuple(m.joint(i).name for i in np.argsort(m.jnt_qposadr))
    assert joints == mjcf.JOINTS, f"qpos order {joints}, expected {mjcf.JOINTS}"
    motors = tuple(m.actuator(i).name for i in range(m.nu))
    assert motors == mjcf.MOTORS, f"ctrl order {motors}"
    for i, name in enumerate(mjcf.MOTORS):
        assert m.actuator_trnid[i, 0] == _id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
    assert np.all(m.actuator_gear[:, 0] == 1)
    tau = rabbit.problem.tau_max
    assert np.all(m.actuator_ctrlrange == [-tau, tau]), f"ctrlrange {m.actuator_ctrlrange}"
    assert np.all(m.actuator_ctrllimited == 1)


def test_committed_xml_is_generated(rabbit):
    committed = mjcf.XML_PATH.read_text()
    assert committed == mjcf.config_xml(rabbit), \
        f"{mjcf.XML_PATH} is stale: regenerate it with `python -m mjgait.mjcf`"


@pytest.mark.parametrize("stance", mjcf.STANCES)
def test_round_trip(model, states, stance):
    q, dq = states
    qpos, qvel = mjcf.from_paper(model, q, dq, stance, FOOT)
    q_back, dq_back = mjcf.to_paper(qpos, qvel, stance)
    assert np.allclose(q_back, q, atol=1e-14), f"q changed by {np.abs(q_back - q).max()}"
    assert np.allclose(dq_back, dq, atol=1e-14), f"q̇ changed by {np.abs(dq_back - dq).max()}"
    assert np.allclose(qpos[:, 2], md.theta(q)[:, 2], atol=1e-15), "qpos[2] is not θ3"


@pytest.mark.parametrize("stance", mjcf.STANCES)
def test_kinematics_match_model(model, walker, states, stance):
    """MuJoCo's foot, knee and hip positions and link centres of mass are the model's, the stance
    ankle at FOOT; the stance foot's contact point is at rest (it rolls), its ankle moves at
    model.ankle_velocity and the swing ankle at that plus model.swing_foot's."""
    m, d = walker
    swing = "b" if stance == "a" else "a"
    geom, body = mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_BODY
    jacp = np.zeros((3, m.nv))
    for q, dq in zip(*(s[:10] for s in states)):
        d.qpos, d.qvel = mjcf.from_paper(model, q, dq, stance, FOOT)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)  # for the Jacobians
        points = FOOT + md.points(model, q)
        got = {"stance_foot": d.geom_xpos[_id(m, geom, f"foot_{stance}")],
               "stance_knee": d.xpos[_id(m, body, f"tibia_{stance}")],
               "hip": d.site_xpos[_id(m, mujoco.mjtObj.mjOBJ_SITE, "hip")],
               "swing_knee": d.xpos[_id(m, body, f"tibia_{swing}")],
               "swing_foot": d.geom_xpos[_id(m, geom, f"foot_{swing}")]}
        for name, pos in got.items():
            want = points[md.POINTS.index(name)]
            assert np.allclose(_xz(pos), want, atol=1e-12) and abs(pos[1]) < 1e-15, \
                f"{name} (stance {stance}) at {pos} in MuJoCo, {want} in the model, q = {q}"
        bodies = (f"tibia_{stance}", f"femur_{stance}", "trunk", f"femur_{swing}", f"tibia_{swing}")
        coms = FOOT + md.com_positions(model, q)
        for k, name in enumerate(bodies):
            assert np.allclose(_xz(d.xipos[_id(m, body, name)]), coms[k], atol=1e-12), \
                f"centre of mass of {name} at {d.xipos[_id(m, body, name)]}, model {coms[k]}"

        velocity = {}
        for side in mjcf.STANCES:
            mujoco.mj_jacGeom(m, d, jacp, None, _id(m, geom, f"foot_{side}"))
            velocity[side] = _xz(jacp @ d.qvel)
        foot = _id(m, geom, f"foot_{stance}")
        mujoco.mj_jac(m, d, jacp, None, d.geom_xpos[foot] - [0, 0, model.foot_radius],
                      m.geom_bodyid[foot])
        assert np.allclose(_xz(jacp @ d.qvel), 0, atol=1e-12), \
            f"stance foot's contact point moves at {_xz(jacp @ d.qvel)} m/s after from_paper"
        ankle = md.ankle_velocity(model, dq)
        assert np.allclose(velocity[stance], ankle, atol=1e-12), \
            f"stance ankle at {velocity[stance]} m/s, the model's {ankle}"
        want = md.swing_foot(model, q, dq)[1] + ankle
        assert np.allclose(velocity[swing], want, atol=1e-12), \
            f"swing foot velocity {velocity[swing]} in MuJoCo, {want} in the model"


@pytest.mark.parametrize("stance", mjcf.STANCES)
def test_torques_to_ctrl_does_the_same_work(model, states, stance):
    """Virtual power: ctrl · (motor joint rates) = τ · (q̇2…q̇5) for any τ and q̇."""
    tau = np.random.default_rng(4).uniform(-100, 100, (len(states[1]), 4))
    _, qvel = mjcf.from_paper(model, *states, stance, FOOT)
    motor_power = np.sum(mjcf.torques_to_ctrl(tau, stance) * qvel[:, 3:], axis=-1)
    paper_power = np.sum(tau * states[1][:, 1:], axis=-1)
    assert np.allclose(motor_power, paper_power, rtol=1e-12, atol=1e-9), \
        f"motor power {motor_power[:3]} ≠ paper power {paper_power[:3]}"


def _contacts(m, d):
    """{(geom, geom): contact} for the active contacts, names sorted."""
    return {tuple(sorted((m.geom(c.geom1).name, m.geom(c.geom2).name))): c
            for c in d.contact[:d.ncon]}


@pytest.mark.parametrize("stance", mjcf.STANCES)
def test_feet_touch_the_floor(model, rabbit, walker, stance):
    """At Table 4's start both feet touch the floor (signed distance ≈ 0); pressed 1 µm in, the
    stance foot's contact has the configured stiffness and friction, and nothing else touches: the
    links, which overlap at the hip, ignore each other, and the shin capsules clear the floor."""
    m, d = walker
    sim, q0 = rabbit.simulation, np.array(rabbit.problem.q_initial)
    floor = _id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    d.qpos, d.qvel = mjcf.from_paper(model, q0, np.zeros(5), stance, FOOT)
    mujoco.mj_kinematics(m, d)
    for side, tol in ((stance, 1e-12), ("b" if stance == "a" else "a", 1e-3)):  # Table 4: 4 digits
        dist = mujoco.mj_geomDistance(m, d, _id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{side}"),
                                      floor, 1.0, None)
        assert abs(dist) < tol, f"foot_{side} is {dist} m from the floor at Table 4's start"

    d.qpos, d.qvel = mjcf.from_paper(model, q0, np.zeros(5), stance, FOOT - [0, 1e-6])
    mujoco.mj_forward(m, d)
    contacts = _contacts(m, d)
    assert set(contacts) <= {("floor", "foot_a"), ("floor", "foot_b")}, \
        f"contacts: {list(contacts)}"
    contact = contacts.get(("floor", f"foot_{stance}"))
    assert contact is not None, "the stance foot pressed 1 µm into the floor makes no contact"
    assert np.isclose(contact.dist, -1e-6, rtol=1e-6), f"contact distance {contact.dist}"
    assert np.array_equal(contact.solref, sim.solref), \
        f"solref {contact.solref}, config {sim.solref}"
    assert contact.friction[0] == rabbit.problem.mu, f"friction {contact.friction}"
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and m.opt.impratio == sim.impratio
    assert m.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON and m.opt.timestep == sim.timestep


def test_a_fall_is_a_link_contact(model, walker):
    """The trunk lying on the floor makes a trunk/floor contact."""
    m, d = walker
    d.qpos = 0
    d.qpos[1], d.qpos[2] = 0.01 - model.foot_radius, np.pi / 2  # 1 cm above the floor, horizontal
    mujoco.mj_forward(m, d)
    assert ("floor", "trunk") in _contacts(m, d), f"contacts: {list(_contacts(m, d))}"


def _dropped_foot(config: cfg.Config, v0: float, mass: float = 32.0, t_end: float = 0.006):
    """A body of the robot's mass on the walker's foot (its MJCF's option and foot geom, from
    `mjcf.config_xml`), landing on the floor at v0: (t, z, ż, Fz) every physics step, and m g."""
    root = ET.fromstring(mjcf.config_xml(config))
    attrs = lambda a: " ".join(f'{k}="{v}"' for k, v in a.items())  # noqa: E731
    geom = {**root.find("default/geom").attrib,
            **root.find(".//default[@class='foot']/geom").attrib}
    xml = f"""<mujoco><option {attrs(root.find("option").attrib)}/><worldbody>
      <geom name="floor" type="plane" size="1 1 0.1"/>
      <body pos="0 0 {geom['size']}"><joint type="slide" axis="0 0 1"/>
        <inertial pos="0 0 0" mass="{mass}" diaginertia="1 1 1"/><geom {attrs(geom)}/></body>
    </worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d, f, rows = mujoco.MjData(m), np.zeros(6), []
    d.qvel[0] = -v0
    while d.time < t_end:
        mujoco.mj_step(m, d)
        fz = 0.0
        for i in range(d.ncon):
            mujoco.mj_contactForce(m, d, i, f)
            fz += f[0]
        rows.append((d.time, d.qpos[0], d.qvel[0], fz))
    return np.array(rows), -mass * m.opt.gravity[2]


@pytest.mark.parametrize("name", ["rabbit-library", "rabbit-free"])
def test_a_heel_strike_keeps_the_foot_loaded(name):
    """A foot landing at 0.8 m/s (the fast library gaits') on the configs' contact carries m g
    within 5 % from 1 ms on: the overdamped contact gives back the impact's penetration at
    d v0 / (4 ζ²) (benchmarks/contact_convergence.py's `rigid_solref`), within 10 %, too slowly
    to unload it. At ζ = 3 the same contact creeps out at 4× that and carries 0.6 m g."""
    config, v0 = cfg.load(name), 0.8
    (tc, zeta), dmax = config.simulation.solref, config.simulation.solimp[1]
    for z, loaded in ((zeta, True), (3.0, False)):
        sim = dataclasses.replace(config.simulation, solref=(tc, z))
        rows, mg = _dropped_foot(dataclasses.replace(config, simulation=sim), v0)
        t, _, dz, fz = rows.T
        after = t >= 0.001
        load = fz[after].min() / mg
        assert (load >= 0.95) == loaded, f"{name}, ζ = {z}: the foot carries {load:.3f} m g"
        creep = dz.max()  # the give-back's speed, as the impact ends
        assert np.isclose(creep, dmax * v0 / (4 * z ** 2), rtol=0.1), \
            f"{name}, ζ = {z}: creep {creep * 1e3:.2f} mm/s, formula {dmax * v0 / (4 * z ** 2) * 1e3:.2f}"
