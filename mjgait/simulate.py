"""The MuJoCo loop: computed torque, heel strikes from contacts, leg swap, falls → SimResult.

A step starts at a heel strike (the swing foot touches the floor ahead of the stance foot): from the
next physics step the legs swap roles and the reference restarts. The old stance foot stays loaded
for 1–2 ms (double support); while it does, the controller sends feedforward only and every physics
step is logged, and when it lifts the impact is over: that state, in the new labelling, is the
step's post-impact state. Otherwise samples are logged every `log_every` s. A fall ends the run:
the hip below `min_hip_height`, anything but a foot on the floor, or no heel strike within 3 T.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass

import mujoco
import numpy as np

from mjgait import control, metrics, mjcf
from mjgait import model as md
from mjgait.config import Config
from mjgait.gait import Gait

_IMPACT = 1.5  # the impact lasts this many time constants of the foot contact (solref[0])
_MAX_STEP = 3.0  # a step longer than this many gait durations has stalled: a fall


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
    q_ref: np.ndarray  # (K, 5) the reference at the clock's gait time
    dq_ref: np.ndarray  # (K, 5)
    tau: np.ndarray  # (K, 4) applied on q2…q5, after saturation [N·m]
    foot_force: np.ndarray  # (K, 2, 2) contact (Fx, Fz) on foot a, foot b, world frame [N]
    stance_foot: np.ndarray  # (K, 2) world (x, z) of the stance foot point [m]
    swing_height: np.ndarray  # (K,) z of the swing foot point (0 = touching) [m]
    impact_t: np.ndarray  # (S,) time of each heel strike: the first sample with the new stance
    impact_state: np.ndarray  # (S, 10) (q, q̇) when the old stance foot lifts, new labelling
    steps: tuple  # per-step metric dicts (metrics.per_step)
    summary: dict  # overall metrics and verdict (metrics.summary)
    xml: str  # the MJCF simulated

    def __post_init__(self):
        k, s = len(self.t), len(self.impact_t)
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray):
                n = s if f.name.startswith("impact") else k
                if len(value) != n:
                    raise ValueError(f"SimResult.{f.name} has {len(value)} rows, not {n}")


class _Log:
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


def simulate(config: Config, gait: Gait, steps: int | None = None, perturb: float = 0.0,
             clock: str | None = None, progress: bool = True) -> SimResult:
    """Walk `steps` heel strikes (default config.simulation.steps) from the gait's fixed point,
    its joint rates scaled by (1 + perturb), with the `clock` (default the config's)."""
    sim = config.simulation
    steps = sim.steps if steps is None else steps
    clock = sim.clock if clock is None else clock
    model = md.build(config.robot)
    xml = mjcf.config_xml(config)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    gains = control.Gains(kp=sim.kp, kd=sim.kd, tau_max=config.problem.tau_max)
    ctl = control.controller(model, gait, gains, clock)
    x0 = metrics.fixed_point(model, gait)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x0[:5], x0[5:] * (1.0 + perturb), "a", (0.0, 0.0))
    log, events = _loop(m, d, ctl, sim, steps, gait.T, progress)
    raw = SimResult(**log.arrays(), impact_t=np.array(events.impact_t).reshape(-1),
                    impact_state=np.array(events.impact_state).reshape(-1, 10),
                    steps=(), summary={}, xml=xml)
    outcome = metrics.Outcome(fell=events.fell, reason=events.reason,
                              fall_step=events.fall_step, fall_t=events.fall_t,
                              saturations=np.array(events.saturations, dtype=int).reshape(-1, 2),
                              clock=clock, perturb=perturb, steps_asked=steps)
    per_step = metrics.per_step(raw, model, gait, config, outcome)
    summary = metrics.summary(per_step, raw, model, gait, config, outcome)
    return dataclasses.replace(raw, steps=tuple(per_step), summary=summary)


@dataclass
class _Events:
    impact_t: list = dataclasses.field(default_factory=list)
    impact_state: list = dataclasses.field(default_factory=list)
    saturations: list = dataclasses.field(default_factory=lambda: [[0, 0]])  # per step
    fell: bool = False
    reason: str = ""
    fall_step: int | None = None
    fall_t: float | None = None

    def fall(self, reason: str, step: int, t: float) -> None:
        self.fell, self.reason, self.fall_step, self.fall_t = True, reason, step, t


def _loop(m, d, ctl: control.Controller, sim, steps: int, T: float, progress: bool):
    """Step MuJoCo until `steps` heel strikes have completed their impact, or a fall."""
    foot = tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{s}") for s in mjcf.STANCES)
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    qpos, qvel, ctrl, xpos = d.qpos, d.qvel, d.ctrl, d.geom_xpos
    log, ev = _Log(), _Events()
    dt, every, lasting = m.opt.timestep, sim.log_every, _IMPACT * sim.solref[0]
    stance, t_touch, impact, strikes, next_log = 0, 0.0, True, 0, 0.0
    height, prev, last = float(xpos[foot[1], 2]), None, False
    report = 1 if steps <= 20 else 10
    while True:
        t = d.time
        leg = mjcf.STANCES[stance]
        q, dq = mjcf.to_paper(qpos, qvel, leg)
        if impact and t >= t_touch + lasting:  # the impact is over: sample x at t_touch + lasting
            impact = False
            if strikes:
                a = (t_touch + lasting - prev[0]) / dt
                ev.impact_t.append(t_touch + lasting)
                ev.impact_state.append(np.concatenate([(1 - a) * prev[1] + a * q,
                                                       (1 - a) * prev[2] + a * dq]))
                ev.saturations.append([0, 0])
                if progress and (strikes % report == 0 or strikes == steps):
                    print(f"step {strikes}/{steps}: heel strike at t = {t_touch:.4f} s, stance "
                          f"foot at x = {xpos[foot[stance], 0]:.3f} m", file=sys.stderr)
            last = strikes == steps
        tau, saturated, ref = control.command(ctl, q, dq, t - t_touch, impact)
        ctrl[:] = mjcf.torques_to_ctrl(tau, leg)
        ev.saturations[-1][impact] += saturated
        sample = dict(t=t, qpos=qpos.copy(), qvel=qvel.copy(), ctrl=ctrl.copy(), stance=stance,
                      q=q, dq=dq, q_ref=ref[:5], dq_ref=ref[5:10], tau=tau)
        prev = (t, q, dq)
        mujoco.mj_step(m, d)  # contacts and positions in d are now those of the state at t
        touch = [False, False]
        link_on_floor = False
        for g in d.contact.geom.ravel().tolist():
            if g == foot[0] or g == foot[1]:
                touch[g == foot[1]] = True
            elif g != floor:
                link_on_floor = True
        swing = 1 - stance
        height, was = float(xpos[foot[swing], 2]), height
        strike = (not impact and touch[swing] and xpos[foot[swing], 0] > xpos[foot[stance], 0])
        if impact or strike or last or t >= next_log - 1e-9:
            log.add(**sample, foot_force=_foot_forces(m, d, foot),
                    stance_foot=xpos[foot[stance], [0, 2]].copy(), swing_height=height)
            if t >= next_log - 1e-9:
                next_log = (math.floor(t / every + 1e-9) + 1) * every
        if link_on_floor or qpos[1] < sim.min_hip_height or not np.isfinite(qpos).all():
            why = ("a link touched the floor" if link_on_floor else
                   "the hip fell below min_hip_height" if np.isfinite(qpos).all() else "diverged")
            ev.fall(why, strikes + 1, t)
            break
        if last:
            break
        if strike:  # touchdown between t − dt and t, where the foot's height crossed zero
            strikes += 1
            t_touch = t - dt * min(1.0, max(height, 0.0) / max(was - height, 1e-12) if was > 0 else 1.0)
            stance, impact, height = swing, True, float(xpos[foot[stance], 2])
        elif t - t_touch > _MAX_STEP * T:
            ev.fall("no heel strike", strikes + 1, t)
            break
    if ev.fell and progress:
        print(f"fell in step {ev.fall_step} at t = {ev.fall_t:.3f} s: {ev.reason}", file=sys.stderr)
    return log, ev
