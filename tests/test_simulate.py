"""The controller against the model, and the MuJoCo walk against the gait: one test per requirement.

The walks use the committed reference gait (tests/baseline/gait.npz) and the default config; each
20-step run takes 1–2 s. The fast controller path is checked against model.py's batched oracle.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np
import pytest

from mjgait.sim import control, disturb, engine, metrics, mjcf, validate
from mjgait.physics import impact
from mjgait.physics import model as md
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

BASELINE = Path(__file__).parent / "baseline"


@pytest.fixture(scope="module")
def gait() -> Gait:
    return Gait.load(BASELINE)


@pytest.fixture(scope="module")
def rabbit_model(rabbit) -> md.Model:
    return md.build(rabbit.robot)


@pytest.fixture(scope="module")
def ctl(rabbit, rabbit_model, gait) -> control.Controller:
    return control.controller(rabbit_model, gait, sm.gains(rabbit), "phase")


@pytest.fixture(scope="module")
def walk(rabbit, gait) -> sm.SimResult:
    return sm.simulate(rabbit, gait, progress=False)


@pytest.fixture(scope="module")
def perturbed(rabbit, gait) -> sm.SimResult:
    return sm.simulate(rabbit, gait, perturb=rabbit.simulation.perturb, progress=False)


def _with(config, **changes):
    return dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, **changes))


# --- the controller's single-state path against model.py --------------------------------------

def test_single_state_dynamics_match_model(ctl, rabbit_model, states):
    q, dq = states
    for i in range(len(q)):
        M, h = control.dynamics(ctl, q[i], dq[i])
        assert np.allclose(M, md.mass_matrix(rabbit_model, q[i]), rtol=1e-12, atol=1e-12), i
        assert np.allclose(h, md.bias(rabbit_model, q[i], dq[i]), rtol=1e-12, atol=1e-9), i


def test_outputs_match_the_gait_at_its_phase(ctl, gait, rabbit_model):
    """h(θ_gait(t)) = q(t) and h'(θ) θ̇_gait(t) = q̇(t) at and between the gait's samples."""
    theta = control.phase(rabbit_model, gait.q)
    rate = np.einsum("nj,nj->n", md.point_jacobian(rabbit_model.point_coef[2], gait.q)[:, 0],
                     gait.dq)
    for i in range(0, len(gait.t), 23):
        h, h1, _ = control.outputs(ctl, theta[i])[:3]
        assert np.allclose(h, gait.q[i], atol=1e-12) and np.allclose(h1 * rate[i], gait.dq[i])
    t = np.random.default_rng(1).uniform(0, gait.T, 50)
    q, dq, _ = gait.sample(t)
    for i in range(len(t)):
        s = float(control.phase(rabbit_model, q[i]))
        h, h1, _ = control.outputs(ctl, s)[:3]
        assert np.allclose(h, q[i], atol=1e-7), np.abs(h - q[i]).max()
        assert control.gait_time(ctl.ref, s) == pytest.approx(t[i], abs=1e-6)


def test_outputs_extrapolate_with_slope_and_curvature(ctl):
    """Beyond the gait's ends h follows its second-order Taylor expansion in θ: continuous with
    its slope, and curving as h'' says (not a tangent line, not a jump)."""
    ref = ctl.ref
    for end, sign in ((0, -1.0), (-1, 1.0)):
        s_end = ref.s[end]
        h0, h1, h2 = control.outputs(ctl, s_end)[:3]
        d = sign * 0.01
        h, g1, g2 = control.outputs(ctl, s_end + d)[:3]
        assert np.allclose(h, h0 + d * h1 + 0.5 * d * d * h2, atol=1e-12)
        assert np.allclose(g1, h1 + d * h2) and np.allclose(g2, h2)
        assert np.abs(h2).max() > 0.1, "the curvature term is what this test checks"
        inside = control.outputs(ctl, s_end - sign * 1e-7)[0]
        assert np.abs(inside - h0).max() < 1e-5


def _pinned_outputs(m, d, S, ctl, corr, q):
    """y = q_a − h(θ) − h_c(θ) at q, θ the hip's x over the stance ankle where MuJoCo's pinned
    chain (mjcf.pinned_xml, qpos = S q) puts them."""
    d.qpos[:] = S @ q
    mujoco.mj_kinematics(m, d)
    theta = d.xpos[m.body("trunk").id, 0] - d.xpos[m.body("stance_tibia").id, 0]
    return q[1:] - control.outputs(ctl, theta)[0][1:] - control.correction_terms(corr, theta)[0]


def test_the_law_linearises_the_outputs(ctl, rabbit, gait):
    """Unsaturated, the torques make ÿ = −kp y − kd ẏ: q̈ from MuJoCo's pinned chain under them
    (M, C q̇ + G by mj_fullM, qfrc_bias; RABBIT has no drives, so no τ_f), ẏ and ÿ central
    differences of y along q + t q̇ + ½ t² q̈ (not the law's h', h'', phase rates or dynamics)."""
    m = mujoco.MjModel.from_xml_string(mjcf.pinned_xml(rabbit.robot))
    d, S, M = mujoco.MjData(m), mjcf.pinned_map(rabbit.robot), np.zeros((m.nv, m.nv))
    rng = np.random.default_rng(2)
    q, dq, _ = gait.sample(rng.uniform(0.05, 0.45, 20))
    corr = control.correction(ctl, gait.q[0] + 0.003, gait.dq[0] - 0.05, 0.0)
    eps = 1e-5  # s
    for i in range(len(q)):
        qi, dqi = q[i] + rng.normal(0, 0.003, 5), dq[i] + rng.normal(0, 0.03, 5)
        cmd = control.command(ctl, qi, dqi, 0.0, corr)
        assert not cmd.saturated
        d.qpos[:], d.qvel[:] = S @ qi, S @ dqi
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M)
        ddq = np.linalg.solve(S.T @ M @ S, np.r_[0.0, cmd.tau] - S.T @ d.qfrc_bias)
        y, ahead, behind = (_pinned_outputs(m, d, S, ctl, corr, qi + t * dqi + 0.5 * t * t * ddq)
                            for t in (0.0, eps, -eps))
        ddy, want = (ahead - 2 * y + behind) / eps**2, \
            -ctl.gains.kp * y - ctl.gains.kd * (ahead - behind) / (2 * eps)
        # the law's tabulated h', h'' are d/ds of its Hermite h to ~2e-4 rad/s² here
        assert np.allclose(ddy, want, rtol=1e-4, atol=1e-3), (i, np.abs(ddy - want).max())


def test_the_correction_zeroes_the_outputs_and_vanishes_by_mid_step(ctl, gait):
    q, dq = gait.q[0] + [0.0, 0.02, -0.01, 0.03, -0.02], gait.dq[0] * 1.1
    corr = control.correction(ctl, q, dq, 0.0)
    s, ds = control.phase_state(ctl, q, dq, 0.0)[:2]
    h, h1, _ = control.outputs(ctl, s)[:3]
    hc, hc1, _ = control.correction_terms(corr, s)
    assert np.allclose(q[1:] - h[1:] - hc, 0, atol=1e-12)
    assert np.allclose(dq[1:] - (h1[1:] + hc1) * ds, 0, atol=1e-10)
    for beyond in (corr.s1, corr.s1 + 0.1):
        assert all(np.all(v == 0) for v in control.correction_terms(corr, beyond))
    assert corr.s1 == pytest.approx(np.interp(0.5 * gait.T, gait.t, ctl.ref.s))
    near = control.correction_terms(corr, corr.s1 - 1e-6)
    assert np.abs(near[0]).max() < 1e-9 and np.abs(near[1]).max() < 1e-4


def test_command_saturates_and_says_so(ctl, gait):
    q, dq, _ = gait.sample(0.2)
    far = control.command(ctl, q + 0.5, dq, 0.2, control.NO_CORRECTION)
    assert far.saturated and np.abs(far.tau).max() == ctl.gains.tau_max
    near = control.command(ctl, q, dq, 0.2, control.NO_CORRECTION)
    assert not near.saturated and np.abs(near.tau).max() < ctl.gains.tau_max


def test_on_the_orbit_the_law_sends_the_gaits_torques(ctl, gait):
    """On y = 0 the closed loop is the gait's zero dynamics: τ = the optimised τ(t)."""
    for i in range(10, len(gait.t) - 10, 97):
        cmd = control.command(ctl, gait.q[i], gait.dq[i], gait.t[i], control.NO_CORRECTION)
        assert np.allclose(cmd.tau, gait.tau[i], atol=0.05), (i, cmd.tau - gait.tau[i])


def test_the_laws_ground_reaction_is_the_models(ctl, rabbit_model, states):
    q, dq = states
    ddq = np.random.default_rng(3).uniform(-20, 20, q.shape)
    for i in range(len(q)):
        assert np.allclose(control.ground_reaction(ctl, q[i], dq[i], ddq[i]),
                           md.ground_reaction(rabbit_model, q[i], dq[i], ddq[i]),
                           rtol=1e-12, atol=1e-9), i


def _reaction(model, q, dq, tau):
    """The model's stance reaction under τ: q̈ = M⁻¹((0, τ) − C q̇ − G) (RABBIT: no drives)."""
    ddq = np.linalg.solve(md.mass_matrix(model, q), np.r_[0.0, tau] - md.bias(model, q, dq))
    return md.ground_reaction(model, q, dq, ddq)


def test_the_friction_guard_keeps_the_stance_foot_in_its_cone(rabbit, rabbit_model, gait):
    """Off the orbit, where the full law would ask more than f μ of the floor, the guarded law's
    torques put the model's reaction on the cone's edge (or F_z on its least load); where no α
    keeps it inside, they are the gait's own acceleration alone (the law with no feedback and no
    correction, α = 0) or the full law's (every broken bound mended by more of it); where the
    full law asks less, they are the full law's, bit for bit."""
    gains = dataclasses.replace(sm.gains(rabbit), tau_max=1e9)  # unsaturated: τ is the law's
    free, guarded, bare = (control.controller(rabbit_model, gait, g, "phase") for g in (
        dataclasses.replace(gains, friction_guard=0.0), gains,
        dataclasses.replace(gains, kp=0.0, kd=0.0)))
    cone = rabbit.simulation.friction_guard * rabbit.problem.mu
    assert cone > 0
    rng = np.random.default_rng(4)
    tally = {"inside": 0, "edge": 0, "alone or full": 0}
    for t in rng.uniform(0.02, 0.48, 200):
        q, dq, _ = gait.sample(t)
        size = rng.uniform(0.1, 2.0)
        q, dq = q + rng.normal(0, 0.05 * size, 5), dq + rng.normal(0, size, 5)
        full, kept, alone = (control.command(c, q, dq, t, control.NO_CORRECTION)
                             for c in (free, guarded, bare))
        fx, fz = _reaction(rabbit_model, q, dq, full.tau)
        if abs(fx) <= cone * fz and fz >= rabbit.simulation.min_stance_load:
            assert np.array_equal(kept.tau, full.tau)
            tally["inside"] += 1
            continue
        gx, gz = _reaction(rabbit_model, q, dq, kept.tau)
        if (min(abs(gx - cone * gz), abs(gx + cone * gz)) < 1e-9 * (1 + abs(gz))
                or gz == pytest.approx(rabbit.simulation.min_stance_load, abs=1e-9)):
            tally["edge"] += 1
        else:
            assert np.array_equal(kept.tau, full.tau) or np.allclose(
                kept.tau, alone.tau, rtol=1e-12, atol=1e-9), (gx, gz)
            tally["alone or full"] += 1
    assert tally["inside"] >= 3 and tally["edge"] >= 3, tally


# --- the walk ---------------------------------------------------------------------------------

def test_default_gait_walks_and_passes(walk, rabbit):
    s = walk.summary
    assert s["verdict"] == "walked" and s["steps"] == rabbit.simulation.steps, s["reason"]
    failed = {k: c for k, c in s["checks"].items() if not c["ok"]}
    assert s["passed"], f"failed checks: {failed}"
    assert s["step_error_last5"] < rabbit.simulation.max_step_error


def test_sections_match_the_gaits_touchdown(walk, gait):
    """The touchdown section of every heel strike against the gait's (q(T), q̇(T)): the walker
    lands where and as the gait does."""
    x_star = metrics.section_point(gait)
    err = walk.impact_state - x_star
    for k, e in enumerate(err, start=1):
        assert np.linalg.norm(e[:5]) < 0.01, f"strike {k}: |Δq| = {np.linalg.norm(e[:5]):.4f} rad"
        assert np.linalg.norm(e[5:]) < 0.03 * np.linalg.norm(x_star[5:]), \
            f"strike {k}: |Δq̇| = {np.linalg.norm(e[5:]):.4f} rad/s"


def test_friction_within_the_cone_margin(walk, rabbit):
    """The judged friction within the cone's margin; the loop's single-support tally (every
    physics step) against the logged contact forces (every log_every): at least their peak
    |Fx|/Fz, and within 5 % of it."""
    limit, mu = rabbit.simulation.max_friction_ratio, rabbit.problem.mu
    ends = np.searchsorted(walk.t, np.concatenate([[rabbit.simulation.impact_duration],
                                                   walk.impact_t]))
    touches = np.flatnonzero(np.diff(walk.stance))
    for s, a, b in zip(walk.steps, ends, touches):
        assert s["friction_single_support"] <= limit, f"step {s['step']}"
        assert s["friction_strike_impulse"] <= limit, f"step {s['step']}"
        fx, fz = walk.foot_force[a:b, walk.stance[a]].T  # single support, before the strike
        logged = np.max(np.abs(fx) / fz) / mu
        assert logged <= s["friction_single_support"] + 1e-12, (s["step"], logged)
        assert logged >= 0.95 * s["friction_single_support"], (s["step"], logged)


def test_heel_strike_impulse_is_the_plastic_impacts(walk, rabbit, rabbit_model, gait):
    """MuJoCo's |∫Fx| / ∫Fz over each impact against the rigid plastic impact's |Fx/Fy| at the
    gait's touchdown (impact.py): the soft contact spreads the same impulse over time."""
    hit = impact.heel_strike(rabbit_model, gait.q[-1], gait.dq[-1])
    rigid = abs(hit.impulse[0] / hit.impulse[1]) / rabbit.problem.mu
    for s in walk.steps:
        assert s["friction_strike_impulse"] == pytest.approx(rigid, rel=0.1), s["step"]


def test_judged_figures_converge_toward_the_rigid_impact(rabbit, gait):
    """A quarter of the timestep, the contact's time constant kept at two timesteps (stiffer,
    toward the rigid plastic impact): the judged friction (single support, the impact's
    impulse) moves by < 0.02 μ and the touchdown skid shrinks."""
    tc, ratio = rabbit.simulation.solref
    coarse, fine = (sm.simulate(_with(rabbit, timestep=dt, log_every=dt,
                                      solref=(tc * dt / rabbit.simulation.timestep, ratio)),
                                gait, steps=3, progress=False).steps
                    for dt in (rabbit.simulation.timestep, rabbit.simulation.timestep / 4))
    for a, b in zip(coarse, fine):
        for key in ("friction_single_support", "friction_strike_impulse"):
            assert abs(a[key] - b[key]) < 0.02, (key, a["step"], a[key], b[key])
        assert b["skid"] < a["skid"], (a["step"], a["skid"], b["skid"])


def test_feet_stick_stay_loaded_and_swing_clear(walk, rabbit):
    for s in walk.steps:
        assert s["slip"] <= rabbit.simulation.max_slip, f"step {s['step']}: slip {s['slip']}"
        assert s["unloaded_steps"] == 0, f"step {s['step']}: the stance foot chatters"
        assert s["swing_load"] == 0.0, f"step {s['step']}: the swing foot scuffs"
        assert s["clearance"] > 0.005, f"step {s['step']}: clearance {s['clearance']}"
    stance_z = walk.stance_foot[:, 1]
    assert np.abs(stance_z).max() < 1e-3, "the stance foot is not on the floor"


def test_steps_and_orbit_match_the_gait(walk, gait, rabbit_model, rabbit):
    sim = rabbit.simulation
    length = metrics.gait_step_length(rabbit_model, gait)
    for s in walk.steps[1:]:
        assert s["duration"] == pytest.approx(gait.T, rel=sim.max_duration_error), s["step"]
        assert s["length"] == pytest.approx(length, rel=sim.max_length_error), s["step"]
        assert s["orbit_error_q_rms"] < sim.max_orbit_error_q, s["step"]
        assert s["orbit_error_dq_rms"] < sim.max_orbit_error_dq, s["step"]


def test_contact_forces_balance_gravity(walk, rabbit_model):
    """Over a periodic step the contact impulse is m g T upward and 0 along x (momentum returns).
    A sample's force acts until the next sample (MuJoCo holds it over the physics step)."""
    fx, fz = walk.foot_force.sum(axis=1).T
    weight = rabbit_model.total_mass * rabbit_model.gravity
    ends = np.searchsorted(walk.t, walk.impact_t)
    for k in range(5, len(ends) - 1):
        rows = slice(ends[k], ends[k + 1])
        dt = np.diff(walk.t[ends[k]:ends[k + 1] + 1])
        span = dt.sum()
        assert np.sum(fz[rows] * dt) == pytest.approx(weight * span, rel=0.02), k
        assert abs(np.sum(fx[rows] * dt)) < 0.02 * weight * span, k


def test_heel_strikes_come_from_contacts(walk):
    touch = np.flatnonzero(np.diff(walk.stance))
    assert len(touch) == len(walk.impact_t) == len(walk.touchdown_t)
    for i, t in zip(touch, walk.touchdown_t):
        assert walk.t[i - 1] <= t <= walk.t[i], "the section lies between the two physics steps"
        new = walk.stance[i + 1]
        assert walk.foot_force[i, new, 1] > 0, f"sample {i}: no contact at the heel strike"
        assert walk.swing_height[i] < 0.0 < walk.swing_height[i - 1]


def test_result_arrays_are_consistent(walk, rabbit):
    k = len(walk.t)
    shapes = {"qpos": (k, 7), "qvel": (k, 7), "ctrl": (k, 4), "stance": (k,), "q": (k, 5),
              "dq": (k, 5), "q_ref": (k, 5), "dq_ref": (k, 5), "tau": (k, 4),
              "foot_force": (k, 2, 2), "stance_foot": (k, 2), "swing_height": (k,)}
    for name, shape in shapes.items():
        assert getattr(walk, name).shape == shape, name
    assert walk.impact_state.shape == (len(walk.impact_t), 10)
    assert walk.physics.shape == (len(walk.impact_t) + 1, 5)
    gaps = np.diff(walk.t)
    assert gaps.min() > 0 and gaps.max() <= rabbit.simulation.log_every + 1e-9, gaps.max()
    assert np.all(np.diff(walk.impact_t) > 0) and set(np.unique(walk.stance)) == {0, 1}
    for i in range(0, k, 97):
        leg = mjcf.STANCES[walk.stance[i]]
        q, dq = mjcf.to_paper(walk.qpos[i], walk.qvel[i], leg)
        assert np.allclose(q, walk.q[i]) and np.allclose(dq, walk.dq[i]), i
        assert np.allclose(mjcf.torques_to_ctrl(walk.tau[i], leg), walk.ctrl[i]), i
    assert np.abs(walk.tau).max() <= rabbit.problem.tau_max
    assert len(walk.steps) == len(walk.impact_t) == rabbit.simulation.steps


def test_runs_repeat_exactly_and_logging_does_not_change_them(rabbit, gait):
    a, b = (sm.simulate(rabbit, gait, steps=2, progress=False) for _ in range(2))
    assert np.array_equal(a.qpos, b.qpos) and np.array_equal(a.impact_state, b.impact_state)
    dense = sm.simulate(_with(rabbit, log_every=rabbit.simulation.timestep), gait, steps=2,
                        progress=False)
    assert len(dense.t) > 3 * len(a.t)
    assert np.array_equal(dense.impact_state, a.impact_state)


def test_progress_goes_to_stderr(rabbit, gait, capsys):
    sm.simulate(rabbit, gait, steps=1)
    out, err = capsys.readouterr()
    assert out == "" and "step 1/1" in err


# --- a limit cycle, not a replay --------------------------------------------------------------

def test_perturbation_decays(perturbed, rabbit, gait):
    """MuJoCo's decay per step from +10 % is the analytic Poincaré map's max |λ| (stability.py),
    within 5 % (the soft impact is not the rigid map; 0.769 against 0.763 on mujoco 4.1.0)."""
    s = perturbed.summary
    assert s["verdict"] == "walked", s["reason"]
    lam = validate.analyse(rabbit, gait, rabbit.simulation.clock).max_abs
    assert s["decay_rate"] == pytest.approx(lam, rel=0.05), (s["decay_rate"], lam)
    assert s["decay_steps_fitted"] >= 3
    errors = np.array([step["step_error"] for step in perturbed.steps])
    assert errors[-5:].max() < 0.1 * errors[0], errors
    x_inf = perturbed.impact_state[-5:].mean(axis=0)
    dist = np.linalg.norm(perturbed.impact_state - x_inf, axis=1)
    assert dist[5] < 0.5 * dist[0] and dist[10] < 0.5 * dist[5], dist


def test_time_clock_falls_where_the_phase_clock_walks(rabbit, gait, perturbed):
    """+10 % on the rates: the time clock drifts off the gait and falls; the phase clock walks."""
    timed = sm.simulate(rabbit, gait, perturb=rabbit.simulation.perturb, clock="time",
                        progress=False)
    assert timed.summary["verdict"] == "fell" and not timed.summary["passed"]
    assert 1 <= timed.summary["fall_step"] <= 10 and timed.summary["reason"]
    assert perturbed.summary["verdict"] == "walked"


def test_a_shove_falls(rabbit, gait):
    shove = sm.simulate(rabbit, gait, perturb=1.0, progress=False)
    assert shove.summary["verdict"] == "fell" and shove.summary["fall_step"] is not None
    assert len(shove.steps) == shove.summary["fall_step"] - 1
    assert not shove.summary["passed"]


def test_a_short_walk_passes_with_settled_figures_not_available(rabbit, gait):
    """Three steps cannot give the five-step settled figures: n/a (None), not a NaN failure."""
    s = sm.simulate(rabbit, gait, steps=3, progress=False).summary
    assert s["verdict"] == "walked" and s["steps"] == 3 and s["passed"]
    settled = [k for k, c in s["checks"].items() if c["ok"] is None]
    assert set(settled) == {"step_error_last5", "duration_error_settled", "length_error_settled",
                            "orbit_error_q_settled", "orbit_error_dq_settled"}
    assert all(s["checks"][k]["value"] is None for k in settled)
    assert all(c["ok"] for k, c in s["checks"].items() if k not in settled)


def test_divergence_is_named(rabbit):
    """No silent divergence: MuJoCo's bad-state warnings and non-finite states are named."""
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(rabbit))
    d = mujoco.MjData(m)
    assert engine.fall_reason(d, link_on_floor=True) == "a link touched the floor"
    d.qpos[1] = np.nan
    assert engine.fall_reason(d, link_on_floor=False) == "diverged: non-finite state"
    d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 1  # as mj_checkAcc leaves it
    assert "mjWARN_BADQACC" in engine.fall_reason(d, link_on_floor=False)


def test_a_fall_before_the_grid_logs_after_an_impact_still_gives_each_steps_figures(rabbit):
    """A walk that ends (a fall) within log_every of a heel strike's impact end has no sample at
    or after that end: the step's figures take its last sample (a traceback in a campaign, once)."""
    gait = Gait.load(Path(__file__).parent / "baseline")
    model = md.build(rabbit.robot)
    walk = sm.simulate(rabbit, gait, steps=3, progress=False)
    cut = int(np.searchsorted(walk.t, walk.impact_t[-1])) - 1  # the last sample before it
    short = dataclasses.replace(walk, **{name: getattr(walk, name)[:cut]
                                         for name in engine.SAMPLES})
    assert short.t[-1] < short.impact_t[-1]
    start = np.concatenate([gait.q[-1], gait.dq[-1]])
    outcome = metrics.Outcome(fell=True, reason="a link touched the floor", fall_step=4,
                              fall_t=float(short.t[-1]), start_t=rabbit.simulation.impact_duration,
                              start_state=start, clock="phase", perturb=0.0, steps_asked=3)
    steps = metrics.per_step(short, model, gait, rabbit, outcome)
    assert len(steps) == 3 and steps[2]["length"] == pytest.approx(walk.steps[2]["length"],
                                                                    abs=0.01)


def test_a_fall_inside_a_heel_strikes_impact_ends_the_walk_at_the_step_before(rabbit, gait):
    """A 38 N·s forward push: the walker falls within the impact of its fifth heel strike, whose
    touchdown then ends no step (it was a traceback: 5 touchdowns against 4 impacts)."""
    walk = sm.simulate(rabbit, gait, steps=12, progress=False,
                       disturbance=disturb.Disturbance(push=38.0))
    s = walk.summary
    assert s["verdict"] == "fell" and not s["passed"]
    assert len(walk.touchdown_t) == len(walk.impact_t) == len(walk.impact_state)
    assert walk.touchdown_t[-1] < walk.impact_t[-1] < walk.t[-1]
    assert len(walk.steps) == s["fall_step"] - 1
