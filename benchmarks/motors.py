"""RABBIT with its motors (issue 29): the gait designed without them (the paper's way) and with
them, each walked in MuJoCo on the robot as built, and what the armature approximation of the
rotors leaves out.

    python benchmarks/motors.py [CONFIG]        (default rabbit-hardware)

1. Both designs (CONFIG, and CONFIG without robot.actuators, control_period and encoder_counts):
   J, peak |τ|, peak |q̇|, the torque–speed line's least margin.
2. Three walks of simulation.steps: the motorless gait on the motorless robot, the motorless gait
   on the robot as built (its drives, its sampled and quantised controller; `mjgait simulate D
   --on CONFIG`), the gait designed with the drives on it. Verdict, settled duration and length
   errors, orbit error, friction of μ, unloaded and saturated physics steps.
3. The rotors' own rotation. A rotor on stator link s turns at θ̇_s + N φ̇ (φ = θ_c − θ_s its
   joint), so its kinetic energy ½ J (θ̇_s + N φ̇)² has beside MuJoCo's armature ½ J N² φ̇² the
   terms J N θ̇_s φ̇ + ½ J θ̇_s²: a constant matrix M_d in q (θ = A q), a generalised force M_d q̈
   (no Coriolis part). Assumed stators: the hip motors' in the trunk, the knee motors' in the
   femurs. Printed along the designed gait: the peak of M_d q̈ on each joint, on the passive ankle
   (a zero-dynamics residual the armature model does not see), J with it, and the post-impact
   rates' change when M_d joins the impact.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from mjgait import config as cfg
from mjgait.design import gait as gt
from mjgait.design import optimise as op
from mjgait.design import trajectory as tj
from mjgait.design.constraints import simpson_weights
from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.sim import simulate as sm

# (stator link, child link, drive) of the joints q2…q5 (links 1…5 as model.py's, 0-based)
_JOINTS = ((1, 0, "knee"), (2, 1, "hip"), (2, 3, "hip"), (3, 4, "knee"))


def motorless(config: cfg.Config) -> cfg.Config:
    """The config with ideal torque sources and a controller at every physics step on exact
    angles."""
    return dataclasses.replace(
        config, robot=dataclasses.replace(config.robot, actuators=None),
        simulation=dataclasses.replace(config.simulation, control_period=0.0, encoder_counts=0))


def design(config: cfg.Config):
    result = op.optimise(config)
    model = md.build(config.robot)
    return gt.from_solution(model, tj.of_config(config), config.problem, result.x), result


def rotor_coupling(robot: cfg.Robot) -> np.ndarray:
    """M_d (5, 5): the rotors' kinetic energy beyond the armature (module docstring)."""
    M = np.zeros((5, 5))
    for s, c, drive in _JOINTS:
        a = getattr(robot.actuators, drive)
        stator, joint = md.A[s], md.A[c] - md.A[s]
        M += a.rotor_inertia * (a.gear * (np.outer(stator, joint) + np.outer(joint, stator))
                                + np.outer(stator, stator))
    return M


def _design_row(name: str, config: cfg.Config, gait, result) -> None:
    model = md.build(config.robot)
    tau = md.inverse_dynamics(model, gait.q, gait.dq, gait.ddq)[:, 1:]
    low, high = md.torque_limits(model, config.problem.tau_max, gait.dq)
    margin = min((tau - low[:, 1:]).min(), (high[:, 1:] - tau).min())
    J = np.sum(tau**2, 1) @ simpson_weights(gait.t)  # the dense gait's, as `mjgait optimise`'s
    print(f"{name:34s} J {J:9.2f}  peak |τ| {np.abs(tau).max():6.1f} N·m  peak |q̇| "
          f"{np.abs(gait.dq).max():5.2f} rad/s  torque–speed margin {margin:6.1f} N·m")


def _walk_row(name: str, s: dict) -> None:
    print(f"{name:44s} {'PASSED' if s['passed'] else 'FAILED':7s} {s['steps']:3d} steps  "
          f"duration {s['duration_error_settled']:+.4f}  length {s['length_error_settled']:+.4f}  "
          f"orbit q {s['orbit_error_q_settled']:.4f} rad  friction {s['friction_peak_of_mu']:.3f} μ"
          f"  unloaded {s['unloaded_steps']}  saturated {s['saturations']}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", nargs="?", default="rabbit-hardware")
    args = parser.parse_args(argv)
    built = cfg.load(args.config)
    if built.robot.actuators is None:
        raise SystemExit(f"{args.config}: no robot.actuators to compare")
    ideal = motorless(built)
    (g0, r0), (g1, r1) = design(ideal), design(built)
    print(f"designs ({built.name}, seed {built.optimiser.seed}):")
    _design_row("without the motors (the paper's)", ideal, g0, r0)
    _design_row("with them", built, g1, r1)

    print(f"\nwalks of {built.simulation.steps} steps (period {built.simulation.control_period:g} "
          f"s, {built.simulation.encoder_counts} counts a revolution on the robot as built):")
    _walk_row("motorless gait, motorless robot", sm.simulate(ideal, g0, progress=False).summary)
    _walk_row("motorless gait, robot as built", sm.simulate(ideal, g0, progress=False,
                                                            walker=built).summary)
    _walk_row("gait with the motors, robot as built", sm.simulate(built, g1,
                                                                 progress=False).summary)

    model = md.build(built.robot)
    Md = rotor_coupling(built.robot)
    extra = g1.ddq @ Md.T  # M_d q̈, (N, 5)
    tau = md.inverse_dynamics(model, g1.q, g1.dq, g1.ddq)[:, 1:]
    w = simpson_weights(g1.t)
    J, J_full = (np.sum(tau**2, 1) @ w, np.sum((tau + extra[:, 1:]) ** 2, 1) @ w)
    coupled = dataclasses.replace(model, M_const=model.M_const + Md.reshape(25))
    dq_plus = im.heel_strike(model, g1.q[-1], g1.dq[-1]).dq_relabelled
    dq_full = im.heel_strike(coupled, g1.q[-1], g1.dq[-1]).dq_relabelled
    print("\nthe rotors' own rotation, left out (module docstring), along the gait with the motors:")
    print(f"  peak |M_d q̈| on q2…q5 {np.round(np.abs(extra[:, 1:]).max(0), 3).tolist()} N·m "
          f"(peak |τ| {np.abs(tau).max():.1f}); on the passive ankle {np.abs(extra[:, 0]).max():.3f}"
          f" N·m")
    print(f"  J {J:.2f} → {J_full:.2f} with it ({J_full / J - 1:+.2%}); post-impact rates change "
          f"by {np.abs(dq_full - dq_plus).max():.4f} rad/s at most")


if __name__ == "__main__":
    main()
