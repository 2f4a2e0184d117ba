"""The walk loop, compiled: physics step after physics step, the controller, MuJoCo, the contacts.

The run starts on the state in d, stance foot a, in the impact of a heel strike. Every physics
step: the walker's state labelled by the stance leg (mjcf.TO_Q); once a control period (a
Hardware's `period` physics steps, counted from the start) the state the controller sees (a delay
line of `delay_steps` physics steps, the encoders' quantisation of the walker's five angles
qpos[2:] and their rates as differences of the quantised angles over the period, then the
encoder noise on its q: disturb.py) and the torques (control.law_command), held until the next
sample; the amplifier's torque–speed limit at the joints' true speeds (control.law_amplifier);
a push if one is due, `mj_step`, then the contacts, forces and
foot positions from the walker's sensors (mjcf's `sensors`). A heel strike is a contact of the swing foot with the floor ahead of the stance foot;
MuJoCo's impulse starts in the physics step of the first state in contact, t_touch. From then the
legs swap roles. The soft contact absorbs the impact over `impact_duration` s: meanwhile the
controller feeds back nothing the impulse changes (control.py) and every physics step is logged;
its end, impact_t, closes the step. Otherwise samples are logged every `log_every` s.

The Poincaré section is the touchdown surface, the swing foot's height over the floor = 0:
impact_state is the pre-impact state (q, q̇) there, in the labelling of the step it ends,
interpolated linearly between the two physics steps around the crossing (the state in between is
free flight); the step-to-step plan reads the same of the state the controller sees (delayed,
with the encoders' noise). Every physics step adds to its step's friction peak, of single
support or of the impact (whose first physics step is the one that finds the swing foot in
contact), and stance-load count (metrics.py). A fall ends the run: the hip below
`min_hip_height`, anything but a foot on the floor, a non-finite state, or no heel strike within
MAX_STEP·T.

The loop (`_advance`, numba) calls MuJoCo's C `mj_step` on the raw mjModel/mjData pointers and
returns to Python only at a heel strike (a schedule's change of gait, the progress line), at the
first sample of a step whose phase has reached the law's placement phase s_a (the swing foot's
placement, placement.py; the law of the rest of the step from what the controller sees there),
when its sample buffer is full, and at the end. It is the one loop: a campaign's walkers are
walked one after another through it (simulate.simulate each).
"""

from __future__ import annotations

import ctypes
import dataclasses
import sys
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from mjgait.sim import control, disturb, metrics, mjcf
from mjgait.sim.compiled import jit

MAX_STEP = 3.0  # a step longer than this many gait durations has stalled: a fall
LOAD_SETTLE = 0.01  # s after touchdown before the stance foot's load is judged (issue 7's target)
PUSH_AT = 0.0  # m: a push comes at mid-stance, the hip this far ahead of the stance foot
_BAD_STATE = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
              mujoco.mjtWarning.mjWARN_BADQVEL)
# sensordata of mjcf._sensors: per foot (found, Fx, Fy, Fz) on the floor, link touches, per foot
# its position (x, y, z)
_FOUND, _FX, _FZ, _LINKS, _AT = (0, 4), (1, 5), (3, 7), (8, 13), (13, 16)
# a sample row: name → (first column, width)
SAMPLES = {"t": 1, "qpos": 7, "qvel": 7, "ctrl": 4, "stance": 1, "q": 5, "dq": 5, "q_ref": 5,
           "dq_ref": 5, "tau": 4, "foot_force": 4, "stance_foot": 2, "swing_height": 1,
           "q_seen": 5}
_SHAPES = {"foot_force": (2, 2)}
_COLUMNS = int(sum(SAMPLES.values()))
# what the controller holds between samples (`hold`): the state it saw, the reference, its
# command (mjcf.MOTORS order) and whether that saturated
SEEN_Q, SEEN_DQ, REF, COMMAND, SATURATED, _HOLD = 0, 5, 10, 20, 24, 25
# the loop's state between calls: integers and floats, by name
(STANCE, IMPACT, STRIKES, LAST, K, ROW, NLOG, PENDING, NTOUCH, NIMPACT, PLACED) = range(11)
(T_GAIT, T_NOW, T_TOUCH, NEXT_LOG, PREV_T, PREV_H, PUSH, T_STEP) = range(8)
# what _advance returns
STRIKE, DONE, LINK_DOWN, HIP_DOWN, STALLED, FULL, PLACE = range(7)


def _library() -> ctypes.CDLL:
    """MuJoCo's shared library, the one the mujoco package's bindings have loaded (beside them,
    or wherever the process mapped it from)."""
    here = Path(mujoco.__file__).parent
    found = [*here.glob("libmujoco.so*"), *here.glob("libmujoco*.dylib"), *here.glob("mujoco.dll")]
    maps = Path("/proc/self/maps")
    if not found and maps.is_file():
        found = [Path(line.split()[-1]) for line in maps.read_text().splitlines()
                 if "libmujoco" in line.split()[-1]]
    if not found:
        raise ImportError(f"no MuJoCo shared library beside {here} or mapped in this process")
    return ctypes.CDLL(str(found[0]))


MJ_STEP = ctypes.cast(_library().mj_step, ctypes.c_void_p).value


@intrinsic
def mj_step(typingctx, fn, m, d):
    """mj_step(m, d) through the function pointer fn, all three raw addresses (uint64)."""
    def codegen(context, builder, signature, args):
        void_p = ir.IntType(8).as_pointer()
        fnty = ir.FunctionType(ir.VoidType(), [void_p, void_p])
        f = builder.inttoptr(args[0], fnty.as_pointer())
        builder.call(f, [builder.inttoptr(args[1], void_p), builder.inttoptr(args[2], void_p)])
        return context.get_dummy_value()
    return types.void(types.uint64, types.uint64, types.uint64), codegen


@jit
def _ground(floor_x, floor_z, x):
    """The floor's height [m] at world x: floor_z[i] from floor_x[i − 1] (floor_z[0] before
    floor_x[0])."""
    return floor_z[np.searchsorted(floor_x, x, side="right")]


@jit
def _seed(seed):
    """Seed this thread's generator of the compiled code (numba's own, not numpy's)."""
    np.random.seed(seed)


@jit
def _labelled(X, state, q, dq):
    """(q, q̇) = X (qpos[2:], qvel[2:]) of a walker state (qpos, qvel) (14,): mjcf.to_paper."""
    for i in range(5):
        a, b = 0.0, 0.0
        for j in range(5):
            a += X[i, j] * state[2 + j]
            b += X[i, j] * state[9 + j]
        q[i], dq[i] = a, b


@jit
def _quantised(raw, enc, resolution, period):
    """The walker's angles raw[2:7] rounded to the encoders' `resolution` [rad], their rates
    raw[9:14] the quantised angles' change since the last sample (enc, updated) over `period` s."""
    for i in range(5):
        z = np.round(raw[2 + i] / resolution) * resolution
        raw[9 + i] = (z - enc[i]) / period
        enc[i] = z
        raw[2 + i] = z


@jit
def friction_peak(force):
    """The larger |Fx| / Fz of the feet (2, 2) with Fz > LOADED, −1 where neither is: the
    single-state copy of metrics.friction_ratio."""
    peak = -1.0
    for foot in range(2):
        if force[foot, 1] > metrics.LOADED:
            peak = max(peak, abs(force[foot, 0]) / force[foot, 1])
    return peak


@jit
def _advance(fn, m_addr, d_addr, qpos, qvel, ctrl, sensed, xfrc, law, corr, ist, fst, par,
             to_q, to_ctrl, floor_x, floor_z, ring, prev, log, touchdown_t, impact_state,
             impact_t, physics, hold, enc, drive):
    """Step the walk (module docstring) from the state (ist, fst, corr, prev, ring, hold, enc)
    until a heel strike, the placement phase, the end, a fall or a full `log`; return which
    (STRIKE …). par = (dt, log_every, impact_duration, min_hip_height, min_stance_load, steps,
    delay steps, disturbed step, PUSH_AT, encoder noise RMS, control period in physics steps,
    encoder resolution [rad] (0: exact), the amplifier's tau_max, 1 to stop at the placement
    phase else 0); drive: the walker's (model.drives)."""
    dt, every, lasting, min_hip, min_load = par[0], par[1], par[2], par[3], par[4]
    steps, lag, disturbed, push_at, noise = int(par[5]), int(par[6]), int(par[7]), par[8], par[9]
    period, resolution, tau_max, placing = int(par[10]), par[11], par[12], par[13] > 0
    eps = 0.25 * dt  # tolerance on sums of dt
    q, dq = np.empty(5), np.empty(5)
    seen_q, seen_dq = hold[SEEN_Q:SEEN_Q + 5], hold[SEEN_DQ:SEEN_DQ + 5]
    ref, command = hold[REF:REF + 10], hold[COMMAND:COMMAND + 4]
    tau, now, raw = np.empty(4), np.empty(14), np.empty(14)
    force, M, h = np.empty((2, 2)), np.empty((5, 5)), np.empty(5)
    while True:
        if ist[NLOG] >= log.shape[0]:
            return FULL
        t, stance = fst[T_NOW], ist[STANCE]
        fst[T_STEP] = t
        swing = 1 - stance
        now[:7], now[7:] = qpos, qvel
        _labelled(to_q[stance], now, q, dq)
        sample = ist[K] % period == 0
        if lag:  # the state `lag` physics steps ago
            slot = ist[K] % lag
            raw[:] = ring[slot]
            ring[slot] = now
        else:
            raw[:] = now
        if sample:  # what the controller reads, labelled by today's stance leg
            if resolution > 0:
                _quantised(raw, enc, resolution, period * dt)
            _labelled(to_q[stance], raw, seen_q, seen_dq)
            if noise > 0:  # the encoders' noise, fresh every sample
                for i in range(5):
                    seen_q[i] += noise * np.random.standard_normal()
        impact = ist[IMPACT] == 1
        if impact and t >= fst[T_TOUCH] + lasting - eps:  # the impact is over: single support
            impact = False
            ist[IMPACT] = 0
            if ist[STRIKES]:
                impact_t[ist[NIMPACT]] = t
                ist[NIMPACT] += 1
                ist[ROW] += 1
            ist[LAST] = ist[STRIKES] == steps
        last = ist[LAST] == 1
        elapsed = t - fst[T_TOUCH]
        C = to_ctrl[stance]
        if sample:
            if impact:  # no feedback on what the impulse changes: the outputs start here
                control.law_correction(law, seen_q, seen_dq, elapsed, corr)
            hold[SATURATED] = control.law_command(law, seen_q, seen_dq, elapsed, corr, tau, ref,
                                                  M, h)
            for i in range(4):  # held in the motors' order: a heel strike between samples
                c = 0.0         # relabels the legs, not the amplifiers' inputs
                for j in range(4):
                    c += C[i, j] * tau[j]
                command[i] = c
        for j in range(4):  # today's labelling of the held command (C is a signed permutation)
            c = 0.0
            for i in range(4):
                c += C[i, j] * command[i]
            tau[j] = c
        clipped = control.law_amplifier(drive, tau_max, dq, tau)
        saturated = hold[SATURATED] > 0 or clipped
        for i in range(4):
            c = 0.0
            for j in range(4):
                c += C[i, j] * tau[j]
            ctrl[i] = c
        row = ist[ROW]
        physics[row, 4 if impact else 3] += saturated
        pushed = (ist[PENDING] == 1 and ist[STRIKES] == disturbed - 1 and not impact
                  and control.law_hip_x(law, q) >= push_at)
        if pushed:
            xfrc[0] = fst[PUSH]
            ist[PENDING] = 0
        mj_step(fn, m_addr, d_addr)  # sensors are now those of the state at t
        if pushed:
            xfrc[0] = 0.0
        touch_swing = sensed[_FOUND[swing]] > 0
        other = False
        for i in range(_LINKS[0], _LINKS[1]):
            other = other or sensed[i] > 0
        for foot in range(2):  # on the foot, from the floor
            force[foot, 0], force[foot, 1] = -sensed[_FX[foot]], -sensed[_FZ[foot]]
        at_sw, at_st = _AT[0] + 3 * swing, _AT[0] + 3 * stance
        strike = (not impact and touch_swing and sensed[at_sw] > sensed[at_st])
        # the step's friction peak (single support or impact) and unloaded count
        peak = friction_peak(force)
        col = 1 if (impact or strike) else 0
        if peak >= 0:
            physics[row, col] = max(physics[row, col], peak)
        if (not impact and not touch_swing and elapsed > LOAD_SETTLE
                and force[stance, 1] < min_load):
            physics[row, 2] += 1
        height = sensed[at_sw + 2] - _ground(floor_x, floor_z, sensed[at_sw])
        on_grid = t >= fst[NEXT_LOG] - eps
        if impact or strike or last or on_grid:
            r = log[ist[NLOG]]
            r[0] = t
            r[1:15] = now
            r[15:19] = ctrl
            r[19] = stance
            r[20:25], r[25:30] = q, dq
            r[30:40] = ref
            r[40:44] = tau
            r[44], r[45], r[46], r[47] = force[0, 0], force[0, 1], force[1, 0], force[1, 1]
            r[48], r[49] = sensed[at_st], sensed[at_st + 2]
            r[50] = height
            r[51:56] = seen_q
            ist[NLOG] += 1
            while fst[NEXT_LOG] <= t + eps:
                fst[NEXT_LOG] += every
        ist[K] += 1
        fst[T_NOW] = t + dt  # as mj_step advanced d.time
        if other:
            return LINK_DOWN
        if not qpos[1] >= min_hip:  # also NaN, and MuJoCo's reset to qpos0
            return HIP_DOWN
        if last:
            return DONE
        if strike:  # the section: the swing foot's height crosses 0 since the last physics step
            h0, h1 = fst[PREV_H], height
            a = h0 / (h0 - h1) if h0 > h1 else 1.0
            n = ist[NTOUCH]
            for i in range(5):  # the true state, then the one the controller sees
                impact_state[n, i] = (1 - a) * prev[i] + a * q[i]
                impact_state[n, 5 + i] = (1 - a) * prev[5 + i] + a * dq[i]
                impact_state[n, 10 + i] = (1 - a) * prev[10 + i] + a * seen_q[i]
                impact_state[n, 15 + i] = (1 - a) * prev[15 + i] + a * seen_dq[i]
            touchdown_t[n] = (1 - a) * fst[PREV_T] + a * t
            ist[NTOUCH] += 1
            ist[STRIKES] += 1
            ist[STANCE] = swing
            fst[T_TOUCH] = t
            ist[IMPACT] = 1
            ist[PLACED] = 0
        elif t - fst[T_TOUCH] > MAX_STEP * fst[T_GAIT]:
            return STALLED
        fst[PREV_T], fst[PREV_H] = t, height
        prev[:5], prev[5:10], prev[10:15], prev[15:] = q, dq, seen_q, seen_dq
        if strike:
            return STRIKE
        if (placing and sample and not impact and ist[PLACED] == 0
                and control.law_phase(law, seen_q, seen_dq, elapsed)[0]
                >= law.par[control.PLACE_FROM]):
            ist[PLACED] = 1  # what the controller saw this sample is in hold
            return PLACE


@dataclass(frozen=True)
class Hardware:
    """The walker's controller and drives as the loop runs them (simulate.hardware)."""

    period: int = 1  # physics steps a control period (the torques held between samples)
    resolution: float = 0.0  # rad an encoder count (0: exact angles and rates)
    drive: np.ndarray = dataclasses.field(  # (4, 5) model.drives of the walker's robot
        default_factory=lambda: np.stack([np.zeros(5)] * 3 + [np.full(5, np.inf)]))
    tau_max: float = np.inf  # N·m, the amplifier's limit


IDEAL = Hardware()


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
    steps: int = 0  # heel strikes asked for, an `until` stop included

    def fall(self, reason: str, step: int, t: float) -> None:
        self.fell, self.reason, self.fall_step, self.fall_t = True, reason, step, t


def fall_reason(d, link_on_floor: bool) -> str:
    bad = [w for w in _BAD_STATE if d.warning[w].number]
    if bad:
        return "diverged: MuJoCo " + ", ".join(mujoco.mjtWarning(w).name for w in bad)
    if not np.isfinite(d.qpos).all():
        return "diverged: non-finite state"
    return "a link touched the floor" if link_on_floor else "the hip fell below min_hip_height"


def floor_of(floor: tuple[tuple[float, float], ...]) -> tuple[np.ndarray, np.ndarray]:
    """mjcf.Scene's floor as (edges, heights) for `_ground`."""
    return (np.array([e for e, _ in floor], dtype=float),
            np.array([0.0] + [h for _, h in floor], dtype=float))


def _samples(log: np.ndarray) -> dict[str, np.ndarray]:
    out, col = {}, 0
    for name, width in SAMPLES.items():
        block = log[:, col:col + width]
        col += width
        out[name] = block[:, 0].copy() if width == 1 else \
            block.reshape(len(log), *_SHAPES.get(name, (width,))).copy()
    out["stance"] = out["stance"].astype(int)
    return out


def run(m, d, ctl: control.Controller, sim, steps: int, progress: bool,
        dist: disturb.Disturbance = disturb.NONE, floor: tuple[tuple[float, float], ...] = (),
        plan=None, until=None, hardware: Hardware = IDEAL,
        place=None) -> tuple[dict[str, np.ndarray], Events]:
    """Walk the walker (m, d built with sensors, on `floor`: mjcf.Scene's) until the impact of
    heel strike `steps` is over, or a fall: its samples (SAMPLES, by name) and Events; the
    encoder noise drawn from dist.noise_seed, so a walk repeats. `plan` (None: ctl throughout)
    maps (k, t, x) to the controller of step k ≥ 2, taken at heel strike k − 1: t its touchdown
    time, x its pre-impact state (q, q̇) as the controller sees it (delayed, with the encoders'
    noise) (a schedule, the step-to-step regulator). `until` (None: walk all `steps`) maps (k,
    touchdown times, stance-foot x at each touchdown, pre-impact states (k, 10): views of the
    loop's buffers, to read only) at heel strike k to whether the walk ends with that heel strike's impact (simulate.py: a disturbed walk that
    has recovered); Events.steps is the heel strikes the walk was asked for in the end.
    `hardware`: the control period, the encoders and the amplifier (IDEAL: none of them).
    `place` (None: the step's controller throughout, and no stop) maps (k, elapsed, q, q̇) to the
    controller of the rest of step k, or None to keep it, at the first sample of the step at the
    law's placement phase: q, q̇ as the controller sees them, `elapsed` s after the heel
    strike."""
    dt = m.opt.timestep
    lag = dist.delay_steps(dt)
    trunk = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "trunk")
    ist = np.zeros(11, dtype=np.int64)
    ist[IMPACT], ist[PENDING] = 1, int(bool(dist.push))
    fst = np.array([ctl.T, d.time, 0.0, 0.0, 0.0, 0.0, disturb.push_force(dist, dt), d.time])
    par = np.array([dt, sim.log_every, sim.impact_duration, sim.min_hip_height,
                    sim.min_stance_load, steps, lag, disturb.DISTURBED_STEP, PUSH_AT,
                    dist.noise, hardware.period, hardware.resolution, hardware.tau_max,
                    float(place is not None)], dtype=float)
    hold = np.zeros(_HOLD)
    state = np.concatenate([d.qpos, d.qvel])
    enc = state[2:7] - state[9:14] * hardware.period * dt  # as if it had moved at its rate
    if hardware.resolution:
        enc = np.round(enc / hardware.resolution) * hardware.resolution
    drive = np.ascontiguousarray(hardware.drive, dtype=float)
    to_q = np.stack([mjcf.TO_Q[s] for s in mjcf.STANCES])
    to_ctrl = np.stack([mjcf.CTRL[s] for s in mjcf.STANCES])
    floor_x, floor_z = floor_of(floor)
    if dist.noise:
        _seed(dist.noise_seed)
    ring = np.repeat(np.concatenate([d.qpos, d.qvel])[None], max(lag, 1), axis=0)
    corr, prev = control.NO_CORRECTION.array(), np.zeros(20)
    rows = (steps + 2) * (ctl.T / sim.log_every + sim.impact_duration / dt + 4) + 64
    log = np.empty((int(rows), _COLUMNS))  # grown when full
    touchdown_t, impact_t = np.zeros(steps + 2), np.zeros(steps + 2)
    impact_state, physics = np.zeros((steps + 2, 20)), np.zeros((steps + 2, 5))  # true, seen
    ev = Events()
    report = 1 if steps <= 20 else 10
    xfrc = d.xfrc_applied[trunk]
    foot_x = []  # the new stance foot's x at each heel strike
    while True:
        code = _advance(MJ_STEP, m._address, d._address, d.qpos, d.qvel, d.ctrl, d.sensordata,
                        xfrc, ctl.law, corr, ist, fst, par, to_q, to_ctrl, floor_x, floor_z,
                        ring, prev, log, touchdown_t, impact_state, impact_t, physics, hold,
                        enc, drive)
        if code == FULL:
            log = np.concatenate([log, np.empty_like(log)])
            continue
        if code == PLACE:
            seen = hold[SEEN_Q:SEEN_DQ + 5].copy()
            new = place(int(ist[STRIKES]) + 1, float(fst[T_NOW] - dt - fst[T_TOUCH]), seen[:5],
                        seen[5:])
            ctl = ctl if new is None else new
            continue
        if code != STRIKE:
            break
        strikes, t = int(ist[STRIKES]), float(fst[T_TOUCH])
        foot_x.append(float(d.sensordata[_AT[0] + 3 * ist[STANCE]]))
        if until is not None and strikes < par[5] and until(
                strikes, touchdown_t[:strikes], np.array(foot_x), impact_state[:strikes, :10]):
            par[5] = strikes  # the loop ends when this heel strike's impact is over
        if plan is not None:  # the controller of the step this heel strike begins
            n = ist[NTOUCH] - 1
            ctl = plan(strikes + 1, float(touchdown_t[n]), impact_state[n, 10:].copy())
            fst[T_GAIT] = ctl.T
        if progress and (strikes % report == 0 or strikes == par[5]):
            print(f"step {strikes}/{int(par[5])}: heel strike at t = {t:.4f} s, stance "
                  f"foot at x = {foot_x[-1]:.3f} m", file=sys.stderr)
    ev.steps = int(par[5])
    n_imp = int(ist[NIMPACT])
    n_touch = min(int(ist[NTOUCH]), n_imp)  # a touchdown whose impact a fall cut short ends no step
    ev.touchdown_t = touchdown_t[:n_touch].tolist()
    ev.impact_state = list(impact_state[:n_touch, :10])
    ev.impact_t = impact_t[:n_imp].tolist()
    ev.physics = physics[:ist[ROW] + 1].tolist()
    t = float(fst[T_STEP])  # the time of the state the loop stepped last
    if code in (LINK_DOWN, HIP_DOWN):
        ev.fall(fall_reason(d, code == LINK_DOWN), n_imp + 1, t)
    elif code == STALLED:
        ev.fall("no heel strike", n_imp + 1, t)
    if ev.fell and progress:
        print(f"fell in step {ev.fall_step} at t = {ev.fall_t:.3f} s: {ev.reason}", file=sys.stderr)
    return _samples(log[:ist[NLOG]]), ev
