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

from mjgait import control, metrics, mjcf
from mjgait import model as md
from mjgait import simulate as sm
from mjgait.gait import Gait

BASELINE = Path(__file__).parent / "baseline"


@pytest.fixture(scope="module")
def gait() -> Gait:
    return Gait.load(BASELINE)


@pytest.fixture(scope="module")
def rabbit_model(rabbit) -> md.Model:
    return md.build(rabbit.robot)


@pytest.fixture(scope="module")
def ctl(rabbit, rabbit_model, gait) -> control.Controller:
    sim = rabbit.simulation
    gains = control.Gains(kp=sim.kp, kd=sim.kd, tau_max=rabbit.problem.tau_max)
    return control.controller(rabbit_model, gait, gains, "phase")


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


def test_reference_sample_matches_gait(ctl, gait):
    t = np.random.default_rng(1).uniform(0, gait.T, 200)
    t[:2] = 0.0, gait.T
    want = np.concatenate(gait.sample(t), axis=-1)
    got = np.array([control.sample(ctl.ref, ti) for ti in t])
    assert np.allclose(got, want, rtol=1e-12, atol=1e-10), np.abs(got - want).max()
    tau = np.array([control.feedforward(ctl.ref, ti) for ti in gait.t[::50]])
    assert np.allclose(tau, gait.tau[::50], atol=1e-9)


def test_reference_extrapolates_continuously(ctl, gait):
    """Beyond each end the reference continues the gait: no jump, and the same slope and
    curvature of q from outside as from inside (a sign slip in the Taylor terms fails)."""
    d = 1e-3
    for end, out in ((0.0, -1.0), (gait.T, 1.0)):
        s = [control.sample(ctl.ref, end + k * out * d)[:5] for k in (-2, -1, 0, 1, 2)]
        jump = control.sample(ctl.ref, end + out * 1e-9) - control.sample(ctl.ref, end)
        assert np.abs(jump).max() < 1e-6, f"reference jumps by {np.abs(jump).max()} at t = {end}"
        slope_in, slope_out = (s[2] - s[1]) / d, (s[3] - s[2]) / d
        assert np.allclose(slope_out, slope_in, atol=0.1), (end, slope_in, slope_out)
        curve_in, curve_out = (s[2] - 2 * s[1] + s[0]) / d**2, (s[4] - 2 * s[3] + s[2]) / d**2
        assert np.allclose(curve_out, curve_in, rtol=0.05, atol=1.0), (end, curve_in, curve_out)


def test_phase_clock_recovers_gait_time(ctl, gait):
    for i in range(0, len(gait.t), 37):
        got = control.gait_time(ctl, gait.q[i], elapsed=-1.0)
        assert got == pytest.approx(gait.t[i], abs=1e-9), f"sample {i}"
    beyond = gait.q[-1] + 0.01 * gait.dq[-1]
    assert control.gait_time(ctl, beyond, elapsed=-1.0) == pytest.approx(gait.T + 0.01, abs=1e-3)


def test_computed_torque_linearises_the_actuated_joints(ctl, rabbit_model, states):
    """With τ from the PFL, the model's forward dynamics give q̈2…q̈5 = v exactly."""
    q, dq = states
    ref = np.concatenate([q[::-1], dq[::-1], np.random.default_rng(2).normal(size=q.shape)], 1)
    g = ctl.gains
    for i in range(len(q)):
        tau = control.computed_torque(ctl, q[i], dq[i], ref[i])
        ddq = md.forward_dynamics(rabbit_model, q[i], dq[i], tau)
        v = ref[i, 11:] + g.kd * (ref[i, 6:10] - dq[i, 1:]) + g.kp * (ref[i, 1:5] - q[i, 1:])
        assert np.allclose(ddq[1:], v, rtol=1e-9, atol=1e-8), i


def test_command_saturates_and_says_so(ctl, gait):
    q, dq, _ = gait.sample(0.2)
    tau, saturated, _ = control.command(ctl, q + 0.5, dq, 0.2, impact=False)
    assert saturated and np.abs(tau).max() == ctl.gains.tau_max
    tau, saturated, _ = control.command(ctl, q, dq, 0.2, impact=False)
    assert not saturated and np.abs(tau).max() < ctl.gains.tau_max


# --- the walk ---------------------------------------------------------------------------------

def test_default_gait_walks_and_passes(walk, rabbit):
    s = walk.summary
    assert s["verdict"] == "walked" and s["steps"] == rabbit.simulation.steps, s["reason"]
    failed = {k: c for k, c in s["checks"].items() if not c["ok"]}
    assert s["passed"], f"failed checks: {failed}"
    assert s["step_error_last5"] < rabbit.simulation.max_step_error
    assert s["step_error_last5"] < 0.03, "the limit cycle is noisier than it was when tuned"


def test_post_impact_states_match_the_fixed_point(walk, rabbit_model, gait):
    """The section 3 ms after touchdown: the soft impact and 3 ms of motion separate it from the
    rigid-impact x*, by ≈ 0.02 rad and ≈ 0.35 rad/s (5 % of |q̇*|)."""
    x_star = metrics.fixed_point(rabbit_model, gait)
    err = walk.impact_state - x_star
    dq_norm = np.linalg.norm(x_star[5:])
    for k, e in enumerate(err, start=1):
        assert np.linalg.norm(e[:5]) < 0.05, f"strike {k}: |Δq| = {np.linalg.norm(e[:5]):.3f} rad"
        assert np.linalg.norm(e[5:]) < 0.1 * dq_norm, \
            f"strike {k}: |Δq̇| = {np.linalg.norm(e[5:]):.3f} rad/s of {dq_norm:.2f}"


def test_friction_within_the_cone_margin(walk, rabbit):
    limit = rabbit.simulation.max_friction_ratio
    for s in walk.steps:
        assert s["friction_single_support"] < limit, f"step {s['step']}: {s}"
        assert s["friction_strike_impulse"] < limit, f"step {s['step']}: {s}"
        assert s["friction_strike_peak"] < 1.0, f"step {s['step']}: the heel strike slides"


def test_feet_stick_and_swing_clear(walk, rabbit):
    for s in walk.steps:
        assert s["slip"] <= rabbit.simulation.max_slip, f"step {s['step']}: slip {s['slip']}"
        assert s["swing_load"] == 0.0, f"step {s['step']}: the swing foot scuffs"
        assert s["clearance"] > 0.005, f"step {s['step']}: clearance {s['clearance']}"
    stance_z = walk.stance_foot[:, 1]
    assert np.abs(stance_z).max() < 1e-3, "the stance foot is not on the floor"


def test_steps_match_the_gait(walk, gait, rabbit_model):
    length = metrics.gait_step_length(rabbit_model, gait)
    for s in walk.steps[1:]:
        assert s["duration"] == pytest.approx(gait.T, rel=0.03), f"step {s['step']}"
        assert s["length"] == pytest.approx(length, rel=0.02), f"step {s['step']}"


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
    assert len(touch) == len(walk.impact_t)
    for i in touch:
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

def test_perturbation_decays(perturbed, rabbit):
    s = perturbed.summary
    assert s["verdict"] == "walked", s["reason"]
    assert s["decay_rate"] is not None and s["decay_rate"] < 0.9, s["decay_rate"]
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


def test_bad_cases_fall(rabbit, gait):
    no_gains = sm.simulate(_with(rabbit, kp=1e-9, kd=1e-9), gait, clock="time", progress=False)
    assert no_gains.summary["verdict"] == "fell" and no_gains.summary["fall_step"] >= 1
    shove = sm.simulate(rabbit, gait, perturb=1.0, progress=False)
    assert shove.summary["verdict"] == "fell" and shove.summary["fall_step"] is not None
    assert len(shove.steps) == shove.summary["fall_step"] - 1


def test_divergence_is_named(rabbit):
    """No silent divergence: MuJoCo's bad-state warnings and non-finite states are named."""
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(rabbit))
    d = mujoco.MjData(m)
    assert sm._fall_reason(d, link_on_floor=True) == "a link touched the floor"
    d.qpos[1] = np.nan
    assert sm._fall_reason(d, link_on_floor=False) == "diverged: non-finite state"
    d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number = 1  # as mj_checkAcc leaves it
    assert "mjWARN_BADQACC" in sm._fall_reason(d, link_on_floor=False)
