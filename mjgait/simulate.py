"""The MuJoCo loop: computed torque, heel strikes from contacts, leg swap, falls → SimResult.

The run starts on the gait's fixed point (rates scaled by 1 + perturb), stance foot a at x = 0. A
heel strike is a contact of the swing foot with the floor ahead of the stance foot; its time
t_touch is that of the first state in contact (MuJoCo's impulse starts there, not at the height's
zero crossing inside the physics step). From then the legs swap roles and the reference restarts.
The soft contact absorbs the impact over a few ms: for _IMPACT·solref[0] s (3 ms by default) the
controller sends `control.impact_torque` and every physics step is logged. Its end is the
post-impact Poincaré section, the state at t_touch + _IMPACT·solref[0] (interpolated between physics
steps if it falls between them) in the new labelling: impact_t, impact_state. Otherwise samples are
logged every `log_every` s. A fall ends the run: the hip below `min_hip_height`, anything but a foot
on the floor, a non-finite state, or no heel strike within _MAX_STEP·T.
"""

from __future__ import annotations

import dataclasses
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
    q_ref: np.ndarray  # (K, 5) the reference at the clock's gait time
    dq_ref: np.ndarray  # (K, 5)
    tau: np.ndarray  # (K, 4) applied on q2…q5, after saturation [N·m]
    foot_force: np.ndarray  # (K, 2, 2) contact (Fx, Fz) on foot a, foot b, world frame [N]
    stance_foot: np.ndarray  # (K, 2) world (x, z) of the stance foot point [m]
    swing_height: np.ndarray  # (K,) z of the swing foot point (0 = touching) [m]
    impact_t: np.ndarray  # (S,) time of each heel strike's post-impact section (touchdown + 3 ms)
    impact_state: np.ndarray  # (S, 10) (q, q̇) there, relabelled (the new stance leg is leg 1)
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
    x_star = metrics.fixed_point(model, gait)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x_star[:5], x_star[5:] * (1.0 + perturb), "a",
                                           (0.0, 0.0))
    log, ev = _loop(m, d, ctl, sim, steps, gait.T, progress)
    raw = SimResult(**log.arrays(), impact_t=np.array(ev.impact_t).reshape(-1),
                    impact_state=np.array(ev.impact_state).reshape(-1, 10),
                    steps=(), summary={}, xml=xml)
    outcome = metrics.Outcome(fell=ev.fell, reason=ev.reason, fall_step=ev.fall_step,
                              fall_t=ev.fall_t, start_t=_IMPACT * sim.solref[0],
                              start_state=ev.start_state,
                              saturations=np.array(ev.saturations, dtype=int).reshape(-1, 2),
                              clock=clock, perturb=perturb, steps_asked=steps)
    per_step = metrics.per_step(raw, model, gait, config, outcome)
    summary = metrics.summary(per_step, raw, model, gait, config, outcome)
    return dataclasses.replace(raw, steps=tuple(per_step), summary=summary)


@dataclass
class _Events:
    """What the loop records besides samples."""

    impact_t: list = dataclasses.field(default_factory=list)
    impact_state: list = dataclasses.field(default_factory=list)
    start_state: np.ndarray | None = None  # the start's section, _IMPACT·solref[0] s in
    saturations: list = dataclasses.field(default_factory=lambda: [[0, 0]])  # per step
    fell: bool = False
    reason: str = ""
    fall_step: int | None = None
    fall_t: float | None = None

    def fall(self, reason: str, step: int, t: float) -> None:
        self.fell, self.reason, self.fall_step, self.fall_t = True, reason, step, t


def _contacts(d, foot: tuple[int, int], floor: int) -> tuple[list[bool], bool]:
    """(which feet touch the floor, does anything else)."""
    touch, other = [False, False], False
    for g in d.contact.geom.ravel().tolist():
        if g == foot[0] or g == foot[1]:
            touch[g == foot[1]] = True
        elif g != floor:
            other = True
    return touch, other


def _fall_reason(d, link_on_floor: bool) -> str:
    bad = [w for w in _BAD_STATE if d.warning[w].number]
    if bad:
        return "diverged: MuJoCo " + ", ".join(mujoco.mjtWarning(w).name for w in bad)
    if not np.isfinite(d.qpos).all():
        return "diverged: non-finite state"
    return "a link touched the floor" if link_on_floor else "the hip fell below min_hip_height"


def _loop(m, d, ctl: control.Controller, sim, steps: int, T: float, progress: bool):
    """Step MuJoCo until the impact of heel strike `steps` is over, or a fall."""
    foot = tuple(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{s}") for s in mjcf.STANCES)
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    qpos, qvel, ctrl, xpos = d.qpos, d.qvel, d.ctrl, d.geom_xpos
    log, ev = _Log(), _Events()
    dt, every, lasting = m.opt.timestep, sim.log_every, _IMPACT * sim.solref[0]
    eps = 0.25 * dt  # tolerance on sums of dt
    stance, t_touch, impact, strikes, next_log, last = 0, 0.0, True, 0, 0.0, False
    prev = None
    report = 1 if steps <= 20 else 10
    while True:
        t = d.time
        leg = mjcf.STANCES[stance]
        q, dq = mjcf.to_paper(qpos, qvel, leg)
        if impact and t >= t_touch + lasting - eps:  # the section: interpolate to t_touch + lasting
            impact = False
            t_section = min(t_touch + lasting, t)
            a = (t_section - prev[0]) / dt
            x = np.concatenate([(1 - a) * prev[1] + a * q, (1 - a) * prev[2] + a * dq])
            if strikes:
                ev.impact_t.append(t_section)
                ev.impact_state.append(x)
                ev.saturations.append([0, 0])
                if progress and (strikes % report == 0 or strikes == steps):
                    print(f"step {strikes}/{steps}: heel strike at t = {t_touch:.4f} s, stance "
                          f"foot at x = {xpos[foot[stance], 0]:.3f} m", file=sys.stderr)
            else:  # step 1 starts here, as metrics.py counts it
                ev.start_state, ev.saturations[-1] = x, [0, 0]
            last = strikes == steps
        tau, saturated, ref = control.command(ctl, q, dq, t - t_touch, impact)
        ctrl[:] = mjcf.torques_to_ctrl(tau, leg)
        ev.saturations[-1][impact] += saturated
        state = (qpos.copy(), qvel.copy())
        prev = (t, q, dq)
        mujoco.mj_step(m, d)  # d's contacts, forces and positions are now those of the state at t
        touch, other = _contacts(d, foot, floor)
        swing = 1 - stance
        height = float(xpos[foot[swing], 2])
        strike = not impact and touch[swing] and xpos[foot[swing], 0] > xpos[foot[stance], 0]
        on_grid = t >= next_log - eps
        if impact or strike or last or on_grid:
            log.add(t=t, qpos=state[0], qvel=state[1], ctrl=ctrl.copy(), stance=stance, q=q, dq=dq,
                    q_ref=ref[:5], dq_ref=ref[5:10], tau=tau, foot_force=_foot_forces(m, d, foot),
                    stance_foot=xpos[foot[stance], [0, 2]].copy(), swing_height=height)
            while next_log <= t + eps:
                next_log += every
        if other or not qpos[1] >= sim.min_hip_height:  # also NaN, and MuJoCo's reset to qpos0
            ev.fall(_fall_reason(d, other), len(ev.impact_t) + 1, t)
            break
        if last:
            break
        if strike:
            strikes += 1
            stance, t_touch, impact = swing, t, True
        elif t - t_touch > _MAX_STEP * T:
            ev.fall("no heel strike", len(ev.impact_t) + 1, t)
            break
    if ev.fell and progress:
        print(f"fell in step {ev.fall_step} at t = {ev.fall_t:.3f} s: {ev.reason}", file=sys.stderr)
    return log, ev
