"""One walker in MuJoCo: the walker built, started on the gait's fixed point, walked by the
compiled loop (engine.py), and judged (metrics.py) → SimResult.

The run starts on the gait's post-impact fixed point (rates scaled by 1 + perturb, offset in the
section by a disturbance's basin radius), stance foot a at x = 0. What the loop does physics step
by physics step, what a heel strike, the section and a fall are: engine.py.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass

import mujoco
import numpy as np

from mjgait.sim import (control, disturb, engine, lift, metrics, mjcf, placement, reach,
                        regulator, stability)
from mjgait.physics import model as md
from mjgait import runio
from mjgait.config import Config
from mjgait.design.gait import Gait


@dataclass(frozen=True)
class SimResult:
    """Logged samples (K) and heel strikes (S); paper coordinates unless the name says world."""

    t: np.ndarray  # (K,) s
    qpos: np.ndarray  # (K, nq) MuJoCo's, mjcf.JOINTS order
    qvel: np.ndarray  # (K, nv)
    ctrl: np.ndarray  # (K, nu) mjcf.MOTORS order
    stance: np.ndarray  # (K,) int, 0 = leg a on the ground, 1 = leg b
    q: np.ndarray  # (K, 5) actual, labelled by the stance leg
    dq: np.ndarray  # (K, 5)
    q_ref: np.ndarray  # (K, 5) the gait's q at the controller's phase
    dq_ref: np.ndarray  # (K, 5) the gait's own q̇ there
    tau: np.ndarray  # (K, 4) applied on q2…q5, after saturation [N·m]
    foot_force: np.ndarray  # (K, 2, 2) contact (Fx, Fz) on foot a, foot b, world frame [N]
    stance_foot: np.ndarray  # (K, 2) world (x, z) of the stance foot point [m]
    swing_height: np.ndarray  # (K,) z of the swing foot point (0 = touching) [m]
    q_seen: np.ndarray  # (K, 5) the q the controller saw: delayed, with encoder noise
    touchdown_t: np.ndarray  # (S,) s, the swing foot's height crosses 0: the section
    impact_state: np.ndarray  # (S, 10) (q, q̇) there, pre-impact, labelled by the step it ends
    impact_t: np.ndarray  # (S,) s, end of each heel strike's impact (t_touch + impact_duration)
    physics: np.ndarray  # (steps begun, 5) per step over every physics step: peak |Fx|/Fz of
    #                      a loaded foot in single support and in the impact, physics steps with
    #                      the stance foot unloaded, saturated ones in single support and impact
    steps: tuple  # per-step metric dicts (metrics.per_step)
    summary: dict  # overall metrics and verdict (metrics.summary)
    xml: str  # the MJCF simulated

    def __post_init__(self):
        k, s = len(self.t), len(self.impact_t)
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray) and f.name != "physics":
                n = s if f.name in ("touchdown_t", "impact_state", "impact_t") else k
                if len(value) != n:
                    raise ValueError(f"SimResult.{f.name} has {len(value)} rows, not {n}")


NPZ_FIELDS = tuple(engine.SAMPLES) + ("touchdown_t", "impact_state", "impact_t",
                                      "physics")  # sim.npz


_CONTROLLERS: dict = {}  # controller() by gait and settings: a campaign's worker walks one gait
#                         many times, and building one (its reach's tables) costs ~10 % of a walk
_CACHED = 16  # controllers kept at most (a library's worker walks several gaits)


def _gait_key(gait: Gait) -> str:
    return hashlib.sha1(b"".join(a.tobytes() for a in (gait.t, gait.q, gait.dq, gait.ddq))
                        ).hexdigest()


def controller(model: md.Model, gait: Gait, config: Config, clock: str) -> control.Controller:
    """The config's controller of the gait (its gains, and its reach past the touchdown), made
    once per process for each gait and settings."""
    sim = config.simulation
    past = (reach.Reach(drop=sim.reach_drop, forward=sim.reach_forward, coast=sim.reach_coast)
            if sim.reach_drop else None)
    gain = gains(config)
    key = (_gait_key(gait), repr(config.robot), repr(gain), clock, repr(past), sim.placement_at)
    if key not in _CONTROLLERS:
        if len(_CONTROLLERS) >= _CACHED:
            del _CONTROLLERS[next(iter(_CONTROLLERS))]
        _CONTROLLERS[key] = control.controller(model, gait, gain, clock, past, sim.placement_at)
    return _CONTROLLERS[key]


def gains(config: Config) -> control.Gains:
    sim = config.simulation
    return control.Gains(kp=sim.kp, kd=sim.kd, tau_max=config.problem.tau_max,
                         correction_until=sim.correction_until, friction_guard=sim.friction_guard,
                         mu=config.problem.mu, min_load=sim.min_stance_load)


_RESPONSES: dict = {}  # stability.speed_response and the placement law by gait and controller:
#                       a campaign's worker walks one gait many times


def _law_key(ctl: control.Controller) -> str:
    """A controller's law as a key: its constants and its reference's tables (two controllers
    alike in `par` differ in their reach past the touchdown)."""
    law = ctl.law
    return hashlib.sha1(b"".join(np.ascontiguousarray(a).tobytes() for a in (
        law.par, law.s, law.table, law.linear, law.drive)) + ctl.clock.encode()).hexdigest()


def regulation(model: md.Model, ctl: control.Controller, gait: Gait, config: Config,
               law_key: str | None = None) -> regulator.Regulation | None:
    """The step-to-step regulator's constants for this gait and controller (None when
    simulation.speed_gain is 0). `law_key`: _law_key(ctl), if the caller has it."""
    sim = config.simulation
    if not sim.speed_gain:
        return None
    key = (_gait_key(gait), repr(config.robot), law_key or _law_key(ctl), sim.min_hip_height)
    try:
        if key not in _RESPONSES:
            _RESPONSES[key] = stability.speed_response(model, ctl, gait, sim.min_hip_height)
        pole, S = _RESPONSES[key]
    except RuntimeError as err:
        raise runio.RunError(f"the step-to-step regulator (simulation.speed_gain; 0 turns it "
                             f"off) needs the analytic closed loop's step: {err}") from None
    if not S < 0:
        raise runio.RunError(f"the step-to-step regulator (simulation.speed_gain; 0 turns it "
                             f"off): leaning the trunk back does not slow this gait (settled "
                             f"speed error {S:+.3g} per rad)")
    return regulator.Regulation(gain=sim.speed_gain / -S, max_lean=sim.max_lean, pole=pole,
                                rate=regulator.mean_rate(ctl, gait), sensitivity=S)


def placement_of(model: md.Model, ctl: control.Controller, gait: Gait, config: Config,
                 law_key: str | None = None) -> placement.Placement | None:
    """The foot placement's law for this gait and controller (None when
    simulation.placement_at is 0), made once per process for each; `law_key` as in
    `regulation`."""
    sim = config.simulation
    if not sim.placement_at:
        return None
    key = ("placement", _gait_key(gait), repr(config.robot), law_key or _law_key(ctl),
           sim.placement_limit, sim.placement_deadband)
    try:
        if key not in _RESPONSES:
            _RESPONSES[key] = placement.placement(model, ctl, gait, sim.placement_limit,
                                                  sim.placement_deadband)
    except RuntimeError as err:
        raise runio.RunError(f"the foot placement (simulation.placement_at; 0 turns it off): "
                             f"{err}") from None
    return _RESPONSES[key]


def recovery_of(model: md.Model, ctl: control.Controller, config: Config,
                law_key: str | None = None) -> regulator.Recovery | None:
    """The recovery step's constants (None when simulation.recovery_until is correction_until;
    its lift with simulation.recovery_lift and the phase clock, its passing phase made once per
    process for each controller); `law_key` as in `regulation`."""
    sim = config.simulation
    if sim.recovery_until == sim.correction_until:
        return None
    passing = None
    if sim.recovery_lift and ctl.clock == "phase":
        key = ("passing", repr(config.robot), law_key or _law_key(ctl))
        if key not in _RESPONSES:
            _RESPONSES[key] = lift.passing(model, ctl)
        passing = _RESPONSES[key]
    return regulator.Recovery(height=sim.recovery_height,
                              s_until=control.phase_at(ctl.ref, ctl.T, sim.recovery_until),
                              s_normal=control.phase_at(ctl.ref, ctl.T, sim.correction_until),
                              passing=passing)


def pre_impact_start(gait: Gait, perturb: float) -> np.ndarray:
    """x_0 (10,): the section state whose heel strike starts the walk, (q(T), (1 + perturb)
    q̇(T)) of the gait, before Δ (metrics.py)."""
    return np.concatenate([gait.q[-1], gait.dq[-1] * (1.0 + perturb)])


def start_state(model: md.Model, gait: Gait, perturb: float,
                dist: disturb.Disturbance) -> np.ndarray:
    """The post-impact start (q, q̇) (10,): the gait's fixed point, its rates × (1 + perturb),
    offset in the section by the disturbance's basin radius."""
    x_star = gait.fixed_point(model)
    x0 = np.concatenate([x_star[:5], x_star[5:] * (1.0 + perturb)])
    return disturb.start(model, x0, dist)


def walk_length(config: Config, window: metrics.Window) -> tuple[int, int]:
    """(fewest, most) heel strikes of a disturbed walk whose length is not given: it walks at
    least simulation.steps and 2 LAST steps past the disturbance's last step (the recovery's
    window and the one before it), and at most stress.recovery_steps past it, ending as soon as
    it has recovered (`recovery_stop`)."""
    fewest = max(config.simulation.steps, window.last + 2 * metrics.LAST)
    return fewest, max(fewest, window.last + config.stress.recovery_steps)


def recovery_stop(config: Config, start: np.ndarray, window: metrics.Window, fewest: int):
    """engine.run's `until` for a disturbed walk: from heel strike `fewest` on, stop once
    metrics.recovered holds on the figures the loop has at a touchdown (durations between
    touchdowns, lengths between the stance foot's touchdown points, step-to-step errors from the
    section states, x_0 = `start`); the verdict judges the figures of metrics.per_step."""
    tolerance, floor = config.stress.settle_tolerance, config.simulation.max_step_error

    def until(k: int, touchdown_t, foot_x, states) -> bool:
        if k < fewest:
            return False
        errors = np.linalg.norm(np.diff(np.vstack([start, states]), axis=0), axis=1)
        return metrics.recovered(np.diff(touchdown_t, prepend=0.0), np.diff(foot_x, prepend=0.0),
                                 errors, window.last, tolerance, floor)

    return until


def hardware(world: Config, dist: disturb.Disturbance) -> engine.Hardware:
    """The walker's control period, encoders and amplifier (world.simulation's, the
    disturbance's where it sets them; world.robot's drives)."""
    sim = world.simulation
    period = sim.control_period if dist.period is None else dist.period
    counts = sim.encoder_counts if dist.encoder is None else dist.encoder
    return engine.Hardware(period=max(1, round(period / sim.timestep)),
                           resolution=2 * np.pi / counts if counts else 0.0,
                           drive=md.drives(world.robot),
                           tau_max=world.problem.tau_max)


def simulate(config: Config, gait: Gait, steps: int | None = None, perturb: float = 0.0,
             clock: str | None = None, progress: bool = True,
             disturbance: disturb.Disturbance | None = None,
             model: md.Model | None = None, walker: Config | None = None) -> SimResult:
    """Walk `steps` heel strikes (default config.simulation.steps; under a disturbance, until it
    has recovered within `walk_length`) from the gait's fixed point, its joint rates scaled by
    (1 + perturb), with the `clock` (default the config's), under `disturbance` (disturb.py;
    None: none). With one, summary.passed is the survival verdict (metrics.survival: survived;
    its `regulated` and the disturbance's cost beside it).
    `model`: the analytic model of config.robot, if the caller has built it. `walker`: the robot
    walked, its drives, control period and encoders (None: config's); the controller keeps
    config's model, gains and clock."""
    sim = config.simulation
    clock = sim.clock if clock is None else clock
    dist = disturbance or disturb.NONE
    window = dist.window(config.stress.rough_steps)
    until = None
    if steps is None and dist.active:
        fewest, steps = walk_length(config, window)
        until = recovery_stop(config, pre_impact_start(gait, perturb), window, fewest)
    steps = sim.steps if steps is None else steps
    walker = walker or config
    world = disturb.world(walker, dist)
    model = model or md.build(config.robot)
    scene = disturb.scene(config, dist, steps)
    xml = mjcf.config_xml(world, scene)
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(world, scene, sensors=True))
    d = mujoco.MjData(m)
    ctl = controller(model, gait, config, clock)
    x0 = start_state(model, gait, perturb, dist)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x0[:5], x0[5:], "a", (0.0, 0.0))
    law_key = _law_key(ctl)  # the per-process caches' key of the law, hashed once a walk
    reg = regulation(model, ctl, gait, config, law_key) if steps > 1 else None
    recovery = recovery_of(model, ctl, config, law_key)
    place = placement_of(model, ctl, gait, config, law_key) if steps > 1 else None
    plan = (None if reg is None and recovery is None and place is None else
            regulator.Planner(model, ctl, reg, recovery, x0, place))
    samples, ev = engine.run(m, d, ctl, sim, steps, progress, dist, scene.floor, plan, until,
                             hardware(world, dist), None if place is None else plan.place)
    result = judged(raw_result(samples, ev, xml), config, model, gait, ev, clock, perturb,
                    ev.steps, dist, world)
    if plan is not None:  # the steps the placement turned (φ [rad]) and the lift raised (κ [m])
        for name, field, values in (("placements", "rotation", plan.rotations),
                                    ("lifts", "lift", plan.lifts)):
            changed = [{"step": k, field: x} for k, x in enumerate(values, 1) if x]
            if changed:
                result.summary[name] = changed
    return result


def walk_plan(config: Config, gait_of_step, steps: int, progress: bool = True,
              model: md.Model | None = None) -> SimResult:
    """Walk `steps` heel strikes, step k (1-based) under the controller of gait_of_step(k, t) (a
    Gait; t the time of heel strike k − 1; one controller per distinct gait, the config's clock),
    from the fixed point of gait_of_step(1, 0): a change of gait at a heel strike, each step the
    schedule's gait (no step-to-step regulator, no foot placement). Figures as `judged` against
    the first gait (those comparing with a gait hold only while it is walked; schedule.py
    judges). `model` as in `simulate`."""
    sim = config.simulation
    model = model or md.build(config.robot)
    xml = mjcf.config_xml(config)
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(config, sensors=True))
    d = mujoco.MjData(m)
    controllers: dict[int, control.Controller] = {}

    def plan(k: int, t: float = 0.0, x=None) -> control.Controller:
        gait = gait_of_step(k, t)
        if id(gait) not in controllers:
            controllers[id(gait)] = controller(model, gait, config, sim.clock)
        return controllers[id(gait)]

    first = gait_of_step(1, 0.0)
    x0 = start_state(model, first, 0.0, disturb.NONE)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x0[:5], x0[5:], "a", (0.0, 0.0))
    samples, ev = engine.run(m, d, plan(1), sim, steps, progress, plan=plan,
                             hardware=hardware(config, disturb.NONE))
    return judged(raw_result(samples, ev, xml), config, model, first, ev, sim.clock, 0.0,
                  steps, disturb.NONE)


def raw_result(samples: dict[str, np.ndarray], ev: engine.Events, xml: str) -> SimResult:
    """A loop's samples (engine.run) and events as a SimResult without figures."""
    return SimResult(**samples, touchdown_t=np.array(ev.touchdown_t).reshape(-1),
                     impact_state=np.array(ev.impact_state).reshape(-1, 10),
                     impact_t=np.array(ev.impact_t).reshape(-1),
                     physics=np.array(ev.physics, dtype=float).reshape(-1, 5),
                     steps=(), summary={}, xml=xml)


def judged(raw: SimResult, config: Config, model: md.Model, gait: Gait, ev: engine.Events,
           clock: str, perturb: float, steps: int, dist: disturb.Disturbance,
           world: Config | None = None) -> SimResult:
    """raw with its per-step figures and summary (metrics.py), friction against the floor's μ
    of `world`, the config MuJoCo walked (None: disturb.world of config); under a disturbance,
    summary.passed is metrics.survival's `survived`."""
    world = world or disturb.world(config, dist)
    start = pre_impact_start(gait, perturb)
    outcome = metrics.Outcome(fell=ev.fell, reason=ev.reason, fall_step=ev.fall_step,
                              fall_t=ev.fall_t, start_t=config.simulation.impact_duration,
                              start_state=start, clock=clock, perturb=perturb, steps_asked=steps)
    per_step = metrics.per_step(raw, model, gait, world, outcome)
    summary = metrics.summary(per_step, raw, model, gait, world, outcome)
    if dist.active:
        verdict = metrics.survival(summary, per_step, config,
                                   dist.window(config.stress.rough_steps))
        summary = {**summary, "passed": verdict["survived"], "nominal_passed": summary["passed"],
                   "disturbance": dist.as_dict(), "survival": verdict}
    return dataclasses.replace(raw, steps=tuple(per_step), summary=summary)
