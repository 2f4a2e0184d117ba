"""Many walkers stepped together: simulate.py's loop over N walkers, the controller batched.

One gait and config, N cases (a disturbance and a perturbation each); each walker has its own
MuJoCo model (its floor, friction, trunk) and data, stepped in lockstep, the controller computed
for all rows at once (batchctl.py), and contacts, forces and foot positions read from sensors
(mjcf's `sensors`) instead of walking d.contact in Python. Otherwise the loop is simulate._loop's,
event for event: the same impact windows, tallies, samples, sections and falls, giving a SimResult
per walker that simulate.judged turns into the same metrics and verdict. A walker's result does
not depend on its batchmates (tests/test_batch.py), and agrees with simulate.simulate to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from mjgait.sim import batchctl as bc
from mjgait.sim import control, disturb, metrics, mjcf
from mjgait.physics import model as md
from mjgait.sim import simulate as sm
from mjgait.config import Config
from mjgait.design.gait import Gait

_TO_Q = np.stack([mjcf.TO_Q[s] for s in mjcf.STANCES])  # (2, 5, 5) by stance leg
_CTRL = np.stack([mjcf.CTRL[s] for s in mjcf.STANCES])  # (2, 4, 4)
# sensordata layout of mjcf._sensors: per foot (found, Fx, Fy, Fz) on the floor, link touches,
# per foot position (x, y, z)
_FOUND, _FORCE, _LINKS, _AT = [0, 4], [[1, 3], [5, 7]], slice(8, 13), [[13, 14, 15], [16, 17, 18]]


@dataclass(frozen=True)
class Walk:
    """One walker of a batch."""

    disturbance: disturb.Disturbance = disturb.NONE
    perturb: float = 0.0


def _paper(states: np.ndarray, stance: np.ndarray) -> np.ndarray:
    """mjcf.to_paper by rows, each with its stance leg: (n, k, 7) walker states → (n, k, 5)."""
    return np.einsum("nij,nkj->nki", _TO_Q[stance], states[:, :, 2:])


class _Walkers:
    """The N MuJoCo models and datas, their state gathered into arrays."""

    def __init__(self, config: Config, gait: Gait, walks: list[Walk], model: md.Model):
        self.xml, self.m, self.d = [], [], []
        self.step_at = [disturb.floor_step(config, w.disturbance) for w in walks]
        for w, step in zip(walks, self.step_at):
            world = disturb.world(config, w.disturbance)
            xml = mjcf.config_xml(world, step)
            m = mujoco.MjModel.from_xml_string(mjcf.config_xml(world, step, sensors=True))
            d = mujoco.MjData(m)
            x0 = sm.start_state(model, gait, w.perturb, w.disturbance)
            d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x0[:5], x0[5:], "a", (0.0, 0.0))
            self.xml.append(xml)
            self.m.append(m)
            self.d.append(d)
        trunk = mujoco.mj_name2id(self.m[0], mujoco.mjtObj.mjOBJ_BODY, "trunk")
        self.xfrc = [d.xfrc_applied[trunk] for d in self.d]

    def state(self) -> np.ndarray:
        """(n, 2, 7): each walker's qpos and qvel."""
        return np.array([(d.qpos, d.qvel) for d in self.d])

    def step(self, rows, ctrl: np.ndarray, push: np.ndarray, state: np.ndarray,
             sensed: np.ndarray) -> None:
        """mj_step the walkers `rows` with their ctrl (and push force); their new state and the
        sensordata of the state stepped from into `state` and `sensed` (other rows as they were)."""
        for i in rows.tolist():
            d = self.d[i]
            d.ctrl[:] = ctrl[i]
            if push[i]:
                self.xfrc[i][0] = push[i]
            mujoco.mj_step(self.m[i], d)
            if push[i]:
                self.xfrc[i][0] = 0.0
            state[i, 0], state[i, 1], sensed[i] = d.qpos, d.qvel, d.sensordata


def walk(config: Config, gait: Gait, walks: list[Walk], steps: int | None = None,
         clock: str | None = None, model: md.Model | None = None) -> list[sm.SimResult]:
    """simulate.simulate of each walk, the walkers stepped together; results in order. `model`:
    the analytic model of config.robot, if the caller has built it."""
    sim = config.simulation
    steps = sim.steps if steps is None else steps
    clock = sim.clock if clock is None else clock
    model = model or md.build(config.robot)
    ctl = control.controller(model, gait, sm.gains(config), clock)
    walkers = _Walkers(config, gait, walks, model)
    logs, events = _loop(walkers, ctl, sim, steps, gait.T, walks)
    out = []
    for i, w in enumerate(walks):
        ev = events[i]
        raw = sm.raw_result(logs[i], ev, walkers.xml[i])
        out.append(sm.judged(raw, config, model, gait, ev, clock, w.perturb, steps,
                             w.disturbance))
    return out


class _Rows:
    """Logged samples of all walkers, chunk by chunk; split by walker at the end."""

    def __init__(self):
        self.who, self.chunks = [], {name: [] for name in sm.Log.NAMES}

    def add(self, rows: np.ndarray, **values) -> None:
        self.who.append(rows)
        for name, value in values.items():
            self.chunks[name].append(value[rows] if np.ndim(value) else np.full(len(rows), value))

    def split(self, n: int) -> list[dict]:
        who = np.concatenate(self.who)
        order = np.argsort(who, kind="stable")
        bounds = np.searchsorted(who[order], np.arange(n + 1))
        columns = {name: np.concatenate(c)[order] for name, c in self.chunks.items()}
        return [{name: col[bounds[i]:bounds[i + 1]] for name, col in columns.items()}
                | {"stance": columns["stance"][bounds[i]:bounds[i + 1]].astype(int)}
                for i in range(n)]


def _loop(walkers: _Walkers, ctl: control.Controller, sim, steps: int, T: float,
          walks: list[Walk]):
    """simulate._loop for every walker at once (its comments hold here row by row)."""
    n = len(walks)
    tab = bc.tables(ctl)
    ev = [sm.Events() for _ in range(n)]
    dt, every, lasting = walkers.m[0].opt.timestep, sim.log_every, sim.impact_duration
    eps = 0.25 * dt
    rows_all = np.arange(n)
    stance = np.zeros(n, dtype=int)
    t_touch, impact = np.zeros(n), np.ones(n, dtype=bool)
    strikes, last, active = np.zeros(n, dtype=int), np.zeros(n, dtype=bool), np.ones(n, bool)
    physics = np.zeros((n, steps + 2, 5))
    row = np.zeros(n, dtype=int)  # each walker's current physics row (= impacts ended)
    corr = bc.Corrections.none(n)
    lag = np.array([w.disturbance.delay_steps(dt) for w in walks])
    floor = disturb.FloorRows(walkers.step_at)
    force_push = np.array([disturb.push_force(w.disturbance, dt) for w in walks])
    pending = force_push != 0
    state = walkers.state()  # (n, 2, 7)
    sensed = np.zeros((n, walkers.m[0].nsensordata))
    depth = int(lag.max()) + 1
    past = np.repeat(state[:, None], depth, 1)  # (n, depth, 2, 7) the delay lines
    prev = None
    next_log, k = 0.0, 0
    log = _Rows()
    while active.any():
        t = walkers.d[int(np.flatnonzero(active)[0])].time
        qpos, qvel = state[:, 0].copy(), state[:, 1].copy()
        if depth > 1:
            past[:, k % depth] = state
            q, dq, seen_q, seen_dq = _paper(np.concatenate(
                [state, past[rows_all, (k - lag) % depth]], axis=1), stance).transpose(1, 0, 2)
        else:
            q, dq = _paper(state, stance).transpose(1, 0, 2)
            seen_q, seen_dq = q, dq
        ending = active & impact & (t >= t_touch + lasting - eps)
        for i in np.flatnonzero(ending & (strikes > 0)):
            ev[i].impact_t.append(t)
        row += ending & (strikes > 0)
        impact &= ~ending
        last |= ending & (strikes == steps)
        fresh = np.flatnonzero(active & impact)
        if len(fresh):
            corr.set(fresh, bc.correction(ctl, tab, seen_q[fresh], seen_dq[fresh],
                                          (t - t_touch)[fresh]))
        cmd = bc.command(ctl, tab, seen_q, seen_dq, t - t_touch, corr)
        ctrl = np.einsum("nij,nj->ni", _CTRL[stance], cmd.tau)
        physics[rows_all, row, np.where(impact, 4, 3)] += cmd.saturated & active
        swing = 1 - stance
        push = (np.where(pending & (strikes == disturb.DISTURBED_STEP - 1) & ~impact
                         & (_hip_x(ctl, q) >= 0) & active, force_push, 0.0)
                if pending.any() else np.zeros(n))
        pending &= push == 0
        walkers.step(np.flatnonzero(active), ctrl, push, state, sensed)
        touch = sensed[:, _FOUND] > 0
        other = (sensed[:, _LINKS] > 0).any(axis=1)
        force = -sensed[:, _FORCE]  # on the foot, from the floor: (n, 2 feet, (Fx, Fz))
        at = sensed[:, _AT]  # (n, 2, 3)
        strike = (active & ~impact & touch[rows_all, swing]
                  & (at[rows_all, swing, 0] > at[rows_all, stance, 0]))
        _tally(physics, row, force, stance, impact | strike, ~impact & ~touch[rows_all, swing],
               t - t_touch > sm.LOAD_SETTLE, sim.min_stance_load, active)
        height = at[rows_all, swing, 2] - floor.ground(at[rows_all, swing, 0])
        on_grid = t >= next_log - eps
        logged = np.flatnonzero(active & (impact | strike | last | on_grid))
        if len(logged):
            log.add(logged, t=t, qpos=qpos, qvel=qvel, ctrl=ctrl, stance=stance, q=q, dq=dq,
                    q_ref=cmd.q_ref, dq_ref=cmd.dq_ref, tau=cmd.tau, foot_force=force,
                    stance_foot=at[rows_all, stance][:, [0, 2]], swing_height=height)
        if on_grid:
            while next_log <= t + eps:
                next_log += every
        fell = active & (other | ~(state[:, 0, 1] >= sim.min_hip_height))
        for i in np.flatnonzero(fell):
            ev[i].fall(sm.fall_reason(walkers.d[i], bool(other[i])), len(ev[i].impact_t) + 1, t)
        active &= ~fell
        active &= ~last
        for i in np.flatnonzero(active & strike):
            ev[i].touchdown_t.append(sm.record_crossing(ev[i], tuple(p[i] for p in prev),
                                                 (t, q[i], dq[i], height[i])))
        hit = active & strike
        strikes += hit
        stance = np.where(hit, swing, stance)
        t_touch = np.where(hit, t, t_touch)
        impact |= hit
        stalled = active & ~hit & (t - t_touch > sm.MAX_STEP * T)
        for i in np.flatnonzero(stalled):
            ev[i].fall("no heel strike", len(ev[i].impact_t) + 1, t)
        active &= ~stalled
        prev = (np.full(n, t), q, dq, height)
        k += 1
    for i in range(n):
        ev[i].physics = physics[i, :row[i] + 1].tolist()
    return log.split(n), ev


def _hip_x(ctl: control.Controller, q: np.ndarray) -> np.ndarray:
    """control.hip_x by rows."""
    c1, c2 = ctl.hip_coef
    return c1 * np.sin(q[:, 0]) + c2 * np.sin(q[:, 0] - q[:, 1])


def _tally(physics, row, force, stance, impact, single, settled, min_load, active) -> None:
    """simulate._tally by rows: each walker's friction peaks and unloaded count of its step."""
    rows = np.arange(len(row))
    loaded = force[:, :, 1] > metrics.LOADED
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(loaded, np.abs(force[:, :, 0]) / force[:, :, 1], -np.inf).max(axis=1)
    col = impact.astype(int)
    has = loaded.any(axis=1) & active
    physics[rows[has], row[has], col[has]] = np.maximum(physics[rows[has], row[has], col[has]],
                                                        ratio[has])
    unloaded = active & single & settled & (force[rows, stance, 1] < min_load)
    physics[rows, row, 2] += unloaded
