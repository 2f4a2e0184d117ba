"""The closed-form dynamics (model.py) and the heel strike (impact.py) against independent oracles:
MuJoCo (pinned chain and floating walker), energy, momentum, and the paper's Table 4."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mjgait.sim import mjcf
from mjgait.physics import model as md
from mjgait.physics.impact import R, heel_strike, relabel

SWING_FOOT = md.POINTS.index("swing_foot")


def _worst(a, b) -> str:
    i = np.unravel_index(np.argmax(np.abs(a - b)), np.shape(a))
    return f"worst at {tuple(int(k) for k in i)}: {np.asarray(a)[i]!r} vs {np.asarray(b)[i]!r}"


# --- M, C, G ------------------------------------------------------------------------------------

def test_mass_matrix_symmetric_positive_definite(model, states):
    q, dq = states
    M = md.mass_matrix(model, q)
    assert np.allclose(M, np.swapaxes(M, -1, -2), rtol=0, atol=1e-12), "M not symmetric"
    lowest = np.linalg.eigvalsh(M).min(axis=-1)
    assert lowest.min() > 0, \
        f"M not positive definite: eigenvalue {lowest.min()} at q = {q[lowest.argmin()]}"
    for i in range(5):
        for name, batched, single in (
                ("M", M[i], md.mass_matrix(model, q[i])),
                ("C", md.coriolis(model, q, dq)[i], md.coriolis(model, q[i], dq[i])),
                ("G", md.gravity(model, q)[i], md.gravity(model, q[i])),
                ("bias", md.bias(model, q, dq)[i], md.bias(model, q[i], dq[i]))):
            assert np.allclose(batched, single, rtol=1e-13, atol=1e-12), \
                f"batched {name} differs from state {i}'s own: {_worst(batched, single)}"


def test_matches_mujoco_pinned_chain(robot, model, states):
    """M = Sᵀ M_mj S and C q̇ + G = Sᵀ qfrc_bias for MuJoCo's chain hinged at the stance ankle on
    a slide (mjcf.pinned_map: x = r q1, the rolling foot)."""
    S = mjcf.pinned_map(robot)
    m = mujoco.MjModel.from_xml_string(mjcf.pinned_xml(robot))
    d = mujoco.MjData(m)
    M_mj = np.zeros((6, 6))
    for q, dq in zip(*states):
        d.qpos, d.qvel = S @ q, S @ dq
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M_mj)
        M, b = md.mass_matrix(model, q), md.bias(model, q, dq)
        assert np.allclose(M, S.T @ M_mj @ S, rtol=1e-10, atol=1e-10), \
            f"M differs from MuJoCo's at q = {q}: {_worst(M, S.T @ M_mj @ S)}"
        b_mj = S.T @ d.qfrc_bias
        assert np.allclose(b, b_mj, rtol=1e-10, atol=1e-9), \
            f"C q̇ + G differs from qfrc_bias at q = {q}, q̇ = {dq}: {_worst(b, b_mj)}"


def test_coriolis_skew_and_bias(model, states):
    """Ṁ − 2C skew-symmetric (Ṁ by central differences along q̇); C q̇ + G = bias."""
    q, dq = states
    h = 1e-6
    M_dot = (md.mass_matrix(model, q + h * dq) - md.mass_matrix(model, q - h * dq)) / (2 * h)
    N = M_dot - 2 * md.coriolis(model, q, dq)
    scale = np.abs(M_dot).max()
    assert np.allclose(N + np.swapaxes(N, -1, -2), 0, atol=1e-7 * scale), \
        f"Ṁ − 2C not skew-symmetric: {_worst(N, -np.swapaxes(N, -1, -2))}"
    from_parts = np.einsum("...ij,...j->...i", md.coriolis(model, q, dq), dq) + md.gravity(model, q)
    assert np.allclose(from_parts, md.bias(model, q, dq), rtol=1e-12, atol=1e-10), \
        f"C q̇ + G ≠ bias: {_worst(from_parts, md.bias(model, q, dq))}"


def test_energy_conserved_without_torque(model, states):
    """Without torques the energy (the rotors' included) changes only by the work the joints'
    friction takes, W = ∫ q̇ · τ_f dt (none on a robot without drives)."""
    q0, dq0 = states[0][0], states[1][0]

    def rhs(_, x):
        q, dq = x[:5], x[5:10]
        return np.concatenate([dq, md.forward_dynamics(model, q, dq, np.zeros(4)),
                               [dq @ md.joint_friction(model, dq)]])

    sol = solve_ivp(rhs, (0.0, 1.0), np.concatenate([q0, dq0, [0.0]]), method="DOP853",
                    rtol=1e-10, atol=1e-10, dense_output=False)
    assert sol.success, sol.message
    E = md.energy(model, sol.y[:5].T, sol.y[5:10].T) + sol.y[10]
    kinetic0 = 0.5 * dq0 @ md.mass_matrix(model, q0) @ dq0
    drift = np.abs(E - E[0]).max() / kinetic0
    assert drift < 1e-7, \
        f"energy plus friction's work drifted by {drift:.2e} of the initial kinetic energy " \
        f"{kinetic0:.1f} J"
    if model.coulomb.any() or model.viscous.any():
        assert sol.y[10, -1] > 0.01 * kinetic0, "the friction took no work"


# --- the floating walker's inverse dynamics -----------------------------------------------------

def _walker(robot, rabbit):
    xml = mjcf.walker_xml(robot, rabbit.simulation, rabbit.problem.mu, rabbit.problem.tau_max)
    m = mujoco.MjModel.from_xml_string(xml)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT  # the ground force is the unknown
    return m


@pytest.mark.parametrize("stance", mjcf.STANCES)
def test_extended_mass_matrix_matches_mujoco_walker(robot, model, rabbit, states, stance):
    """M_e = S_eᵀ M_walker S_e with S_e = ∂qpos/∂(q, x_foot, z_foot) (the walker's kinetic energy)."""
    m = _walker(robot, rabbit)
    d = mujoco.MjData(m)
    M_mj = np.zeros((m.nv, m.nv))
    S = np.zeros((7, 7))
    S[:2, 5:] = np.eye(2)  # the root translates with the foot
    for q in states[0][:10]:
        for i in range(5):  # column i: qvel for q̇ = e_i (from_paper's qvel is linear in q̇)
            S[:, i] = mjcf.from_paper(model, q, np.eye(5)[i], stance, (0.0, 0.0))[1]
        S[:, 0] -= model.foot_radius * S[:, 5]  # from_paper's ankle rolls; here it is free
        d.qpos = mjcf.from_paper(model, q, np.zeros(5), stance, (0.0, 0.0))[0]
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M_mj)
        Me, Me_mj = md.extended_mass_matrix(model, q), S.T @ M_mj @ S
        assert np.allclose(Me, Me_mj, rtol=1e-10, atol=1e-10), \
            f"extended M differs from the walker's at q = {q}: {_worst(Me, Me_mj)}"


@pytest.mark.parametrize("stance", mjcf.STANCES)
def test_matches_mujoco_inverse_dynamics(robot, model, rabbit, stance):
    """Stance foot rolling, zero ankle torque: mj_inverse's root slide forces are the ground reaction
    and its hinge forces, less the ground force's Jᵀ F, are the motors' torques_to_ctrl(τ): the
    rotors' armature and the viscous friction (damping) included. MuJoCo's Coulomb friction is a
    constraint whose inverse depends on q̈ (test_coulomb_friction_is_mujocos_frictionloss), so
    it is left out of both here."""
    m = _walker(robot, rabbit)
    m.dof_frictionloss[:] = 0.0
    model = dataclasses.replace(model, coulomb=np.zeros(5))
    d = mujoco.MjData(m)
    foot_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{stance}")
    rng = np.random.default_rng(1)
    jacp = np.zeros((3, m.nv))
    for _ in range(10):
        q, dq, ddq = rng.uniform(-1, 1, 5), rng.uniform(-3, 3, 5), rng.uniform(-10, 10, 5)
        row0 = md.mass_matrix(model, q)[0]
        ddq[0] = -(row0[1:] @ ddq[1:] + md.bias(model, q, dq)[0]) / row0[0]  # zero ankle torque
        out = md.inverse_dynamics(model, q, dq, ddq)
        assert abs(out[0]) < 1e-9
        tau, F = out[1:], md.ground_reaction(model, q, dq, ddq)

        foot = np.array([0.3, 0.0])
        d.qpos, d.qvel = mjcf.from_paper(model, q, dq, stance, foot)
        h = 1e-5  # qacc: central difference of from_paper's qvel along q(t) = q + q̇t + q̈t²/2
        qvel = [mjcf.from_paper(model, q + t * dq + t * t / 2 * ddq, dq + t * ddq, stance, foot)[1]
                for t in (h, -h)]
        d.qacc = (qvel[0] - qvel[1]) / (2 * h)
        mujoco.mj_inverse(m, d)
        contact = d.geom_xpos[foot_id] - [0.0, 0.0, model.foot_radius]  # below the rolling ankle
        mujoco.mj_jac(m, d, jacp, None, contact, m.geom_bodyid[foot_id])
        ground = jacp[[0, 2]].T @ F  # generalised force of the ground reaction (Fx, Fz) there

        assert np.allclose(d.qfrc_inverse[:2], F, rtol=1e-7, atol=1e-6), \
            f"root slide forces {d.qfrc_inverse[:2]} ≠ ground reaction {F} at q = {q}"
        motors = d.qfrc_inverse[2:] - ground[2:]
        expected = np.concatenate([[0.0], mjcf.torques_to_ctrl(tau, stance)])
        assert np.allclose(motors, expected, rtol=1e-7, atol=1e-6), \
            f"(rooty, motors) {motors} ≠ (0, torques_to_ctrl(τ)) {expected} at q = {q}"


def test_coulomb_friction_is_mujocos_frictionloss(robot, model, rabbit):
    """A joint turning at 1 rad/s, no torques, contacts off: MuJoCo's frictionloss constraint
    pushes back with the model's Coulomb friction, −τ_c sgn q̇ (model.joint_friction at |q̇| ≫
    COULOMB_SPEED), on each driven joint."""
    m = _walker(robot, rabbit)
    d = mujoco.MjData(m)
    dq = np.array([0.0, 1.0, -1.0, 1.0, -1.0])
    d.qpos, d.qvel = mjcf.from_paper(model, rabbit.problem.q_final, dq, "a", np.zeros(2))
    mujoco.mj_forward(m, d)
    friction = d.qfrc_constraint[3:]  # the hinges hip_a, knee_a, hip_b, knee_b
    expected = -np.sign(d.qvel[3:]) * m.dof_frictionloss[3:]
    assert np.allclose(friction, expected, atol=1e-9), \
        f"MuJoCo's joint friction {friction} ≠ −τ_c sgn q̇ {expected}"
    coulomb = model.coulomb * np.tanh(dq / md.COULOMB_SPEED)
    ours = mjcf.torques_to_ctrl(coulomb[1:], "a")  # the same virtual work in MuJoCo's joints
    assert np.allclose(-friction[[0, 1, 2, 3]], ours, atol=1e-9), \
        f"model.py's Coulomb friction {ours} ≠ MuJoCo's {-friction}"


# --- heel strike --------------------------------------------------------------------------------

def _links(robot, q):
    """Independent of model.py (docs/physics.md's angles, chained from the stance foot at the origin):
    absolute angles (5,), link centres of mass (5, 2), swing foot (2,)."""
    th1 = q[0]
    th2 = th1 - q[1]
    th3 = th2 - q[2]
    th4 = th3 - q[3]
    th5 = th4 + q[4]
    th = np.array([th1, th2, th3, th4, th5])
    e = np.stack([np.sin(th), np.cos(th)], axis=-1)
    tib, fem, tr = robot.tibia, robot.femur, robot.trunk
    knee = tib.length * e[0]
    hip = knee + fem.length * e[1]
    swing_knee = hip - fem.length * e[3]
    coms = np.array([knee - tib.com * e[0], hip - fem.com * e[1], hip + tr.com * e[2],
                     hip - fem.com * e[3], swing_knee - tib.com * e[4]])
    return th, coms, swing_knee - tib.length * e[4]


def _rates(robot, q, dq, h=1e-6):
    """Time derivatives of _links along q̇ (central differences)."""
    ahead, behind = _links(robot, q + h * dq), _links(robot, q - h * dq)
    return tuple((a - b) / (2 * h) for a, b in zip(ahead, behind))


def _momenta(robot, q, dq, foot_vel, point):
    """Linear momentum (2,) and angular momentum about `point` (counter-clockwise; θ grows
    clockwise, toward +x), from link masses, inertias, centres of mass and their velocities."""
    mass = np.array([k.mass for k in robot.links])
    inertia = np.array([k.inertia for k in robot.links])
    _, coms, _ = _links(robot, q)
    dth, vcom, _ = _rates(robot, q, dq)
    v = vcom + foot_vel
    r = coms - point
    angular = np.sum(mass * (r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0])) - inertia @ dth
    return mass @ v, angular


def _impact_states(rabbit):
    rng = np.random.default_rng(2)
    q = np.vstack([rabbit.problem.q_final, rng.uniform(-1, 1, (4, 5))])
    return q, rng.uniform(-3, 3, (5, 5))


def test_heel_strike_conserves_momentum_and_stops_the_foot(robot, model, rabbit):
    """The new stance foot's contact point (the material point of its sphere below the ankle) stops;
    momentum about it is conserved and the linear momentum changes by the impulse. The ankles
    roll: before the impact the old stance ankle moves at (r q̇1⁻, 0)."""
    r = robot.foot_radius
    qs, dqs = _impact_states(rabbit)
    hit = heel_strike(model, qs, dqs)
    for q, dq_minus, dq_plus, impulse, lift in zip(qs, dqs, hit.dq_plus, hit.impulse,
                                                   hit.lift_velocity):
        th, _, foot = _links(robot, q)

        def contact(qq):  # the swing tibia's material point now at foot − (0, r)
            d5 = _links(robot, qq)[0][4] - th[4]
            return _links(robot, qq)[2] + r * np.array([-np.sin(d5), -np.cos(d5)])

        h = 1e-6
        ankle_plus = lift + [r * dq_plus[0], 0.0]  # the old stance ankle: its contact point + roll
        contact_vel = (contact(q + h * dq_plus) - contact(q - h * dq_plus)) / (2 * h) + ankle_plus
        assert np.allclose(contact_vel, 0, atol=1e-7), \
            f"new stance foot's contact point moves at {contact_vel} m/s after the impact at q = {q}"
        point = foot - [0.0, r]
        p_minus, h_minus = _momenta(robot, q, dq_minus, np.array([r * dq_minus[0], 0.0]), point)
        p_plus, h_plus = _momenta(robot, q, dq_plus, ankle_plus, point)
        assert np.isclose(h_plus, h_minus, rtol=1e-7, atol=1e-7), \
            f"angular momentum about the impact point {h_minus} → {h_plus} at q = {q}"
        assert np.allclose(p_plus - p_minus, impulse, rtol=1e-7, atol=1e-6), \
            f"momentum change {p_plus - p_minus} ≠ impulse {impulse} at q = {q}"


def test_heel_strike_is_mujocos_plastic_impact(robot, model, rabbit):
    """The KKT solve on MuJoCo's floating walker (its mass matrix mj_fullM, the rotors' armature
    included; foot b's contact point stopped by the impulse) gives the heel strike's relabelled
    rates and impulse."""
    m = _walker(robot, rabbit)
    d = mujoco.MjData(m)
    M, jacp = np.zeros((m.nv, m.nv)), np.zeros((3, m.nv))
    foot = m.geom("foot_b")
    qs, dqs = _impact_states(rabbit)
    hit = heel_strike(model, qs, dqs)
    for q, dq, dq_next, impulse in zip(qs, dqs, hit.dq_relabelled, hit.impulse):
        d.qpos, d.qvel = mjcf.from_paper(model, q, dq, "a", np.zeros(2))
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        contact = d.geom_xpos[foot.id] - [0.0, 0.0, robot.foot_radius]
        mujoco.mj_jac(m, d, jacp, None, contact, foot.bodyid[0])
        E = jacp[[0, 2]]
        kkt = np.block([[M, -E.T], [E, np.zeros((2, 2))]])
        sol = np.linalg.solve(kkt, np.concatenate([M @ d.qvel, np.zeros(2)]))
        _, dq_plus = mjcf.to_paper(d.qpos.copy(), sol[:m.nv], "b")
        assert np.allclose(dq_plus, dq_next, rtol=1e-9, atol=1e-9), \
            f"post-impact rates {dq_next} ≠ MuJoCo's {dq_plus} at q = {q}"
        assert np.allclose(sol[m.nv:], impulse, rtol=1e-9, atol=1e-9), \
            f"impulse {impulse} ≠ MuJoCo's {sol[m.nv:]} at q = {q}"


def test_relabelling_swaps_the_legs(rabbit):
    assert np.array_equal(R @ R, np.eye(5)), f"R @ R = {R @ R}"
    q = np.random.default_rng(3).uniform(-1, 1, 5)
    th, th_swapped = _links(rabbit.robot, q)[0], _links(rabbit.robot, relabel(q))[0]
    assert np.allclose(th_swapped, th[::-1], atol=1e-15), \
        f"relabelled absolute angles {th_swapped} are not the old ones reversed {th[::-1]}"


def test_table4_is_a_step_on_the_ground(rabbit):
    p, model = rabbit.problem, md.build(rabbit.robot)
    start = md.points(model, np.array(p.q_initial))[SWING_FOOT]
    end = md.points(model, np.array(p.q_final))[SWING_FOOT]
    assert np.allclose(start, [-p.step_length, 0], atol=1e-3), f"swing foot at t = 0: {start}"
    assert np.allclose(end, [p.step_length, 0], atol=1e-3), f"swing foot at t = T: {end}"
    gap = relabel(np.array(p.q_final)) - p.q_initial
    assert np.abs(gap).max() < 1e-3, f"relabel(q_final) − q_initial = {gap}"


def test_symmetric_stance_is_table4_with_its_knees_and_trunk(rabbit):
    from mjgait.physics.boundary import symmetric_stance

    model = md.build(rabbit.robot)
    q = symmetric_stance(model, 0.5, knee=0.3073, trunk=0.1745)
    assert np.allclose(q, rabbit.problem.q_final, atol=1e-4), q
    other = symmetric_stance(model, 0.35)
    assert np.allclose(md.points(model, other)[SWING_FOOT], [0.35, 0.0], atol=1e-12)


@pytest.mark.parametrize("tibia, femur", [(0.5, 0.45), (0.35, 0.5)])
def test_symmetric_stance_is_one_periodic_step_on_unequal_legs(rabbit, tibia, femur):
    """Both knees bent forward by `knee` and the foot a step ahead, whichever link is longer
    (with equal links a leg is its own mirror image, which hid a wrong swing leg: the 0.5/0.45 m
    legs' swing foot stood 4.7 mm off the ground)."""
    from mjgait.physics.boundary import periodicity_error, symmetric_stance

    robot = dataclasses.replace(rabbit.robot,
                                tibia=dataclasses.replace(rabbit.robot.tibia, length=tibia),
                                femur=dataclasses.replace(rabbit.robot.femur, length=femur))
    model = md.build(robot)
    q = symmetric_stance(model, 0.6, knee=0.3)
    assert np.allclose(q[[1, 4]], 0.3, atol=1e-12), q
    assert np.allclose(md.points(model, q)[SWING_FOOT], [0.6, 0.0], atol=1e-12)
    assert periodicity_error(model, relabel(q), q, 0.6) is None


def test_swing_height_is_the_swing_foots_height_and_its_gradient(model, states):
    """One home of the touchdown surface: swing_height is swing_foot's y (batched), its gradient
    the central difference of it."""
    q = states[0]
    y = md.swing_foot(model, q, np.zeros_like(q))[0][..., 1]
    assert np.allclose(md.swing_height(model, q), y, atol=1e-14)
    h = 1e-6
    fd = np.stack([(md.swing_height(model, q + h * e) - md.swing_height(model, q - h * e)) / (2 * h)
                   for e in np.eye(5)], axis=-1)
    assert np.allclose(md.swing_height_gradient(model, q), fd, atol=1e-8)
