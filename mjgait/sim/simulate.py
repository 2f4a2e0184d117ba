"""The MuJoCo loop: the controller, heel strikes from contacts, leg swap, falls → SimResult.

The run starts on the gait's post-impact fixed point (rates scaled by 1 + perturb), stance foot a
at x = 0. A heel strike is a contact of the swing foot with the floor ahead of the stance foot;
MuJoCo's impulse starts in the physics step of the first state in contact, t_touch. From then the
legs swap roles. The soft contact absorbs the impact over `impact_duration` s: meanwhile the
controller feeds back nothing the impulse changes (control.py) and every physics step is logged;
its end, impact_t, closes the step. Otherwise samples are logged every `log_every` s.

The Poincaré section is the touchdown surface, the swing foot's height = 0: impact_state is the
pre-impact state (q, q̇) there, in the labelling of the step it ends, interpolated linearly between
the two physics steps around the crossing (the state in between is free flight). It compares with
the gait's (q(T), q̇(T)) and does not depend on how the soft contact spreads the impulse.
Every physics step adds to its step's friction peak, of single support or of the impact (whose first
physics step is the one that finds the swing foot in contact), and stance-load count (metrics.py). A fall ends
the run: the hip below `min_hip_height`, anything but a foot on the floor, a non-finite state, or
no heel strike within MAX_STEP·T.
"""

from __future__ import annotations

import collections
import dataclasses
import sys
from dataclasses import dataclass

import mujoco
import numpy as np

from mjgait.sim import control, disturb, metrics, mjcf
from mjgait.physics import model as md
from mjgait.config import Config
from mjgait.design.gait import Gait

MAX_STEP = 3.0  # a step longer than this many gait durations has stalled: a fall
LOAD_SETTLE = 0.01  # s after touchdown before the stance foot's load is judged (issue 7's target)
_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
              mujoco.mjtWarning.mjWARN_BADQVEL)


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


class Log:
    """Sample buffers: lists of rows, stacked once at the end."""

    NAMES = ("t", "qpos", "qvel", "ctrl", "stance", "q", "dq", "q_ref", "dq_ref", "tau",
             "foot_force", "stance_foot", "swing_height")

    def __init__(self):
        self.rows = {name: [] for name in self.NAMES}

    def add(self, **row):
        for name, value in row.items():
            self.rows[name].append(value)

    def arrays(self) -> dict[str, np.ndarray]:
        out = {name: np.array(rows) for name, rows in self.rows.items()}
        out["stance"] = out["stance"].astype(int)
        return out


NPZ_FIELDS = Log.NAMES + ("touchdown_t", "impact_state", "impact_t", "physics")  # sim.npz


def _foot_forces(m, d, foot_ids) -> np.ndarray:
    """World (Fx, Fz) on each foot from mj_contactForce, (2, 2)."""
    out = np.zeros((2, 2))
    f6 = np.zeros(6)
    for i in range(d.ncon):
        con = d.contact[i]
        for leg, gid in enumerate(foot_ids):
            if gid in (con.geom1, con.geom2):
                mujoco.mj_contactForce(m, d, i, f6)
                world = con.frame.reshape(3, 3).T @ f6[:3]  # on geom2, from geom1
                out[leg] += (world if con.geom2 == gid else -world)[[0, 2]]
    return out


def gains(config: Config) -> control.Gains:
    sim = config.simulation
    return control.Gains(kp=sim.kp, kd=sim.kd, tau_max=config.problem.tau_max,
                         correction_until=sim.correction_until)


def start_state(model: md.Model, gait: Gait, perturb: float,
                dist: disturb.Disturbance) -> np.ndarray:
    """The post-impact start (q, q̇) (10,): the gait's fixed point, its rates × (1 + perturb),
    offset in the section by the disturbance's basin radius."""
    x_star = gait.fixed_point(model)
    x0 = np.concatenate([x_star[:5], x_star[5:] * (1.0 + perturb)])
    return disturb.start(model, x0, dist)


def simulate(config: Config, gait: Gait, steps: int | None = None, perturb: float = 0.0,
             clock: str | None = None, progress: bool = True,
             disturbance: disturb.Disturbance | None = None,
             model: md.Model | None = None) -> SimResult:
    """Walk `steps` heel strikes (default config.simulation.steps) from the gait's fixed point,
    its joint rates scaled by (1 + perturb), with the `clock` (default the config's), under
    `disturbance` (disturb.py; None: none). With one, summary.passed is the survival verdict.
    `model`: the analytic model of config.robot, if the caller has built it."""
    sim = config.simulation
    steps = sim.steps if steps is None else steps
    clock = sim.clock if clock is None else clock
    dist = disturbance or disturb.NONE
    world = disturb.world(config, dist)
    model = model or md.build(config.robot)
    xml = mjcf.config_xml(world, disturb.floor_step(config, dist))
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    ctl = control.controller(model, gait, gains(config), clock)
    x0 = start_state(model, gait, perturb, dist)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x0[:5], x0[5:], "a", (0.0, 0.0))
    log, ev = _loop(m, d, ctl, sim, steps, gait.T, progress, dist,
                    disturb.floor_step(config, dist))
    return judged(raw_result(log.arrays(), ev, xml), config, model, gait, ev, clock, perturb,
                  steps, dist)


def walk_plan(config: Config, gait_of_step, steps: int, progress: bool = True,
              model: md.Model | None = None) -> SimResult:
    """Walk `steps` heel strikes, step k (1-based) under the controller of gait_of_step(k, t) (a
    Gait; t the time of heel strike k − 1; one controller per distinct gait, the config's clock),
    from the fixed point of gait_of_step(1, 0): a change of gait at a heel strike. Figures as `judged` against the first
    gait (those comparing with a gait hold only while it is walked; schedule.py judges).
    `model` as in `simulate`."""
    sim = config.simulation
    model = model or md.build(config.robot)
    xml = mjcf.config_xml(config)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    controllers: dict[int, control.Controller] = {}

    def plan(k: int, t: float = 0.0) -> control.Controller:
        gait = gait_of_step(k, t)
        if id(gait) not in controllers:
            controllers[id(gait)] = control.controller(model, gait, gains(config), sim.clock)
        return controllers[id(gait)]

    first = gait_of_step(1, 0.0)
    x0 = start_state(model, first, 0.0, disturb.NONE)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x0[:5], x0[5:], "a", (0.0, 0.0))
    log, ev = _loop(m, d, plan(1), sim, steps, first.T, progress, plan=plan)
    return judged(raw_result(log.arrays(), ev, xml), config, model, first, ev, sim.clock, 0.0,
                  steps, disturb.NONE)


def raw_result(samples: dict[str, np.ndarray], ev: "Events", xml: str) -> SimResult:
    """A loop's samples (Log.arrays()) and events as a SimResult without figures."""
    return SimResult(**samples, touchdown_t=np.array(ev.touchdown_t).reshape(-1),
                     impact_state=np.array(ev.impact_state).reshape(-1, 10),
                     impact_t=np.array(ev.impact_t).reshape(-1),
                     physics=np.array(ev.physics, dtype=float).reshape(-1, 5),
                     steps=(), summary={}, xml=xml)


def judged(raw: SimResult, config: Config, model: md.Model, gait: Gait, ev: "Events",
           clock: str, perturb: float, steps: int, dist: disturb.Disturbance) -> SimResult:
    """raw with its per-step figures and summary (metrics.py), friction against the floor's μ;
    under a disturbance, summary.passed is the survival verdict (metrics.survival)."""
    world = disturb.world(config, dist)
    start = np.concatenate([gait.q[-1], gait.dq[-1] * (1.0 + perturb)])  # x_0 before Δ
    outcome = metrics.Outcome(fell=ev.fell, reason=ev.reason, fall_step=ev.fall_step,
                              fall_t=ev.fall_t, start_t=config.simulation.impact_duration,
                              start_state=start, clock=clock, perturb=perturb, steps_asked=steps)
    per_step = metrics.per_step(raw, model, gait, world, outcome)
    summary = metrics.summary(per_step, raw, model, gait, world, outcome)
    if dist.active:
        verdict = metrics.survival(summary, per_step, config, dist.exempt_steps())
        summary = {**summary, "passed": verdict["passed"], "nominal_passed": summary["passed"],
                   "disturbance": dist.as_dict(), "survival": verdict}
    return dataclasses.replace(raw, steps=tuple(per_step), summary=summary)


@dataclass
class Events:
    """What the loop records besides samples."""

    touchdown_t: list = dataclasses.field(default_factory=list)
    impact_state: list = dataclasses.field(default_factory=list)
    impact_t: list = dataclasses.field(default_factory=list)
    physics: list = dataclasses.field(default_factory=lambda: [[0.0, 0.0, 0, 0, 0]])  # per step
    fell: bool = False
    reason: str = ""
    fall_step: int | None = None
    fall_t: float | None = None

    def fall(self, reason: str, step: int, t: float) -> None:
        self.fell, self.reason, self.fall_step, self.fall_t = True, reason, step, t


def _contacts(d, foot: tuple[int, int], floor: tuple[int, ...]) -> tuple[list[bool], bool]:
    """(which feet touch the floor, does anything else); `floor`: the floor's geoms."""
    touch, other = [False, False], False
    for g in d.contact.geom.ravel().tolist():
        if g == foot[0] or g == foot[1]:
            touch[g == foot[1]] = True
        elif g not in floor:
            other = True
    return touch, other


class _DelayLine:
    """What the controller measures: the walker's state `n` physics steps ago (n = 0: now)."""

    def __init__(self, qpos: np.ndarray, qvel: np.ndarray, n: int):
        self.n = n
        self.past = collections.deque([(qpos.copy(), qvel.copy())] * n, maxlen=n) if n else None

    def measure(self, qpos, qvel, leg: str, now: tuple) -> tuple:
        """(q, q̇) seen by the controller, labelled by today's stance leg `leg`; `now` = the
        current (q, q̇)."""
        if not self.n:
            return now
        seen = self.past[0]
        self.past.append((qpos.copy(), qvel.copy()))
        return mjcf.to_paper(seen[0], seen[1], leg)


class _Push:
    """The push: a force on the trunk's centre of mass for the one physics step at mid-stance of
    step disturb.DISTURBED_STEP (the hip over or ahead of the stance foot)."""

    def __init__(self, m, d, dist: disturb.Disturbance):
        self.xfrc = d.xfrc_applied[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk")]
        self.force = disturb.push_force(dist, m.opt.timestep)
        self.pending = bool(dist.push)

    def before_step(self, ctl, q, strikes: int, impact: bool) -> None:
        if self.pending and strikes == disturb.DISTURBED_STEP - 1 and not impact \
                and control.hip_x(ctl, q) >= 0:
            self.xfrc[0], self.pending = self.force, False

    def after_step(self) -> None:
        self.xfrc[0] = 0.0


def fall_reason(d, link_on_floor: bool) -> str:
    bad = [w for w in _BAD_STATE if d.warning[w].number]
    if bad:
        return "diverged: MuJoCo " + ", ".join(mujoco.mjtWarning(w).name for w in bad)
    if not np.isfinite(d.qpos).all():
        return "diverged: non-finite state"
    return "a link touched the floor" if link_on_floor else "the hip fell below min_hip_height"


def _tally(physics: list, force: np.ndarray, stance: int, impact: bool, single: bool,
           settled: bool, min_load: float) -> None:
    """Add one physics step's contact forces to its step's peaks and counts."""
    loaded = force[:, 1] > metrics.LOADED
    if loaded.any():
        ratio = float(np.max(np.abs(force[loaded, 0]) / force[loaded, 1]))
        physics[impact] = max(physics[impact], ratio)
    if single and settled and force[stance, 1] < min_load:
        physics[2] += 1


def floor_geoms(m) -> tuple[int, ...]:
    """The geoms a foot may stand on: the floor, and a floor step if there is one."""
    ids = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name) for name in ("floor", "step"))
    return tuple(i for i in ids if i >= 0)


def _loop(m, d, ctl: control.Controller, sim, steps: int, T: float, progress: bool,
          dist: disturb.Disturbance = disturb.NONE, step: tuple[float, float] | None = None,
          plan=None):
    """Step MuJoCo until the impact of heel strike `steps` is over, or a fall. `plan` (None: ctl
    throughout) maps (k, t) to the controller of step k ≥ 2, taken at heel strike k − 1 at time
    t (campaigns/schedule.py)."""
    foot = tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{s}") for s in mjcf.STANCES)
    floor = floor_geoms(m)
    qpos, qvel, ctrl, xpos = d.qpos, d.qvel, d.ctrl, d.geom_xpos
    line, push = _DelayLine(qpos, qvel, dist.delay_steps(m.opt.timestep)), _Push(m, d, dist)
    log, ev = Log(), Events()
    dt, every, lasting = m.opt.timestep, sim.log_every, sim.impact_duration
    eps = 0.25 * dt  # tolerance on sums of dt
    stance, t_touch, impact, strikes, next_log, last = 0, 0.0, True, 0, 0.0, False
    corr, prev = control.NO_CORRECTION, None
    report = 1 if steps <= 20 else 10
    while True:
        t = d.time
        leg = mjcf.STANCES[stance]
        q, dq = mjcf.to_paper(qpos, qvel, leg)
        seen = line.measure(qpos, qvel, leg, (q, dq))
        if impact and t >= t_touch + lasting - eps:  # the impact is over: single support
            impact = False
            if strikes:
                ev.impact_t.append(t)
                ev.physics.append([0.0, 0.0, 0, 0, 0])
            last = strikes == steps
        if impact:  # no feedback on what the impulse changes: the outputs start here
            corr = control.correction(ctl, *seen, t - t_touch)
        cmd = control.command(ctl, *seen, t - t_touch, corr)
        ctrl[:] = mjcf.torques_to_ctrl(cmd.tau, leg)
        ev.physics[-1][4 if impact else 3] += cmd.saturated
        state = (qpos.copy(), qvel.copy())
        swing = 1 - stance
        push.before_step(ctl, q, strikes, impact)
        mujoco.mj_step(m, d)  # d's contacts, forces and positions are now those of the state at t
        push.after_step()
        touch, other = _contacts(d, foot, floor)
        force = _foot_forces(m, d, foot)
        strike = bool(not impact and touch[swing] and xpos[foot[swing], 0] > xpos[foot[stance], 0])
        _tally(ev.physics[-1], force, stance, impact or strike, not impact and not touch[swing],
               t - t_touch > LOAD_SETTLE, sim.min_stance_load)
        height = float(xpos[foot[swing], 2]) - disturb.ground(step, xpos[foot[swing], 0])
        on_grid = t >= next_log - eps
        if impact or strike or last or on_grid:
            log.add(t=t, qpos=state[0], qvel=state[1], ctrl=ctrl.copy(), stance=stance, q=q, dq=dq,
                    q_ref=cmd.q_ref, dq_ref=cmd.dq_ref, tau=cmd.tau, foot_force=force,
                    stance_foot=xpos[foot[stance], [0, 2]].copy(), swing_height=height)
            while next_log <= t + eps:
                next_log += every
        if other or not qpos[1] >= sim.min_hip_height:  # also NaN, and MuJoCo's reset to qpos0
            ev.fall(fall_reason(d, other), len(ev.impact_t) + 1, t)
            break
        if last:
            break
        if strike:
            ev.touchdown_t.append(record_crossing(ev, prev, (t, q, dq, height)))
            strikes += 1
            stance, t_touch, impact = swing, t, True
            if plan is not None:  # the gait of the step this heel strike begins
                ctl = plan(strikes + 1, t)
                T = ctl.T
            if progress and (strikes % report == 0 or strikes == steps):
                print(f"step {strikes}/{steps}: heel strike at t = {t:.4f} s, stance "
                      f"foot at x = {xpos[foot[swing], 0]:.3f} m", file=sys.stderr)
        elif t - t_touch > MAX_STEP * T:
            ev.fall("no heel strike", len(ev.impact_t) + 1, t)
            break
        prev = (t, q, dq, height)
    if ev.fell and progress:
        print(f"fell in step {ev.fall_step} at t = {ev.fall_t:.3f} s: {ev.reason}", file=sys.stderr)
    return log, ev


def record_crossing(ev: Events, before, at) -> float:
    """Record the state where the swing foot's height crosses 0 between the physics steps
    `before` and `at` (each (t, q, q̇, height)); return the crossing time."""
    (t0, q0, dq0, h0), (t1, q1, dq1, h1) = before, at
    a = h0 / (h0 - h1) if h0 > h1 else 1.0
    ev.impact_state.append(np.concatenate([(1 - a) * q0 + a * q1, (1 - a) * dq0 + a * dq1]))
    return (1 - a) * t0 + a * t1
