"""Per-step and overall figures of a simulated walk, and its verdict (thresholds: config.simulation).

Step k (1…S) runs from heel strike k − 1 (the start, for k = 1) to heel strike k; its post-impact
state x_k is impact_state[k − 1], x_0 the initial state. Measured per step:
  impact_error  ‖x_k − x*‖, x* the gait's fixed point (impact.heel_strike at t = T, relabelled)
  step_error    ‖x_k − x_{k−1}‖ (rad and rad/s together, a 10-vector)
  friction      peak |Fx/Fz| of the stance foot (from touchdown, the heel strike included) / μ
  slip          stance-foot sliding: path length of x_foot − r θ1 (θ1 the stance tibia's angle),
                which removes the rolling of the sphere foot
  clearance     lowest swing-foot point over the middle of the step, s ∈ [0.1, 0.9] of its time
  swing_load    peak Fz on the swing foot once the old stance foot has lifted (should be 0)
  tracking      RMS and peak of |q_ref − q| on q2…q5;  cot = ∫ Σ|τ q̇| dt / (m g · length)
The decay rate is exp(slope) of a least-squares line through log step_error vs k, over the steps
before the error first reaches its floor (twice the mean of the last five).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait import impact
from mjgait import model as md
from mjgait.config import Config
from mjgait.gait import Gait

_MID_STEP = (0.1, 0.9)  # fraction of a step's duration where the swing foot must be clear
_LOADED = 1.0  # N: a foot with less normal force does not count in the friction ratio
_LAST = 5  # steps averaged for the settled step-to-step error


@dataclass(frozen=True)
class Outcome:
    """What the simulation loop knows beyond the logged samples."""

    fell: bool
    reason: str
    fall_step: int | None  # 1-based step in progress when it fell
    fall_t: float | None
    saturations: np.ndarray  # (steps begun, 2) physics steps saturated: single support, impact
    clock: str
    perturb: float
    steps_asked: int


def fixed_point(model: md.Model, gait: Gait) -> np.ndarray:
    """x* = (R q(T), R q̇⁺(T)) (10,): the post-impact state of the periodic gait."""
    imp = impact.heel_strike(model, gait.q[-1], gait.dq[-1])
    return np.concatenate([impact.relabel(gait.q[-1]), imp.dq_relabelled])


def gait_step_length(model: md.Model, gait: Gait) -> float:
    return float(md.swing_foot(model, gait.q[-1], gait.dq[-1])[0][0])


def _windows(res) -> list[tuple[int, int, int]]:
    """(e0, touch, e1) sample indices of each completed step: its start (the previous impact's
    end), the touchdown that ends it (the last sample labelled with its stance), its impact's end."""
    ends = np.concatenate([[0], np.searchsorted(res.t, res.impact_t)])
    touches = np.flatnonzero(np.diff(res.stance))
    return [(int(e0), int(tk), int(e1)) for e0, tk, e1 in zip(ends[:-1], touches, ends[1:])]


def _rolling_free(res, model: md.Model, radius: float) -> np.ndarray:
    """x − r θ_tibia of each foot (K, 2: legs a, b): constant while a sphere foot rolls [m]."""
    p = md.points(model, res.q)
    hip = res.qpos[:, 0] - p[:, md.POINTS.index("hip"), 0]
    own = np.stack([hip, hip + p[:, md.POINTS.index("swing_foot"), 0]], axis=1)
    own = own - radius * np.stack([res.q[:, 0], md.theta(res.q)[:, 4]], axis=1)
    legs = np.empty_like(own)  # columns: stance, swing → legs a, b
    rows = np.arange(len(res.t))
    legs[rows, res.stance], legs[rows, 1 - res.stance] = own[:, 0], own[:, 1]
    return legs


def _path(u: np.ndarray) -> float:
    return float(np.abs(np.diff(u)).sum())


def _friction(force: np.ndarray, mu: float) -> float:
    """Peak |Fx/Fz| over both feet where loaded, as a fraction of mu."""
    fx, fz = force[..., 0].ravel(), force[..., 1].ravel()
    loaded = fz > _LOADED
    return float(np.max(np.abs(fx[loaded] / fz[loaded]), initial=0.0) / mu)


def _work(res, i0: int, i1: int) -> float:
    """∫ Σ|τ_i q̇_{i+1}| dt over [t_i0, t_i1] (trapezoid) [J]."""
    power = np.abs(res.tau[i0:i1 + 1] * res.dq[i0:i1 + 1, 1:]).sum(axis=1)
    return float(np.trapezoid(power, res.t[i0:i1 + 1]))


def per_step(res, model: md.Model, gait: Gait, config: Config, outcome: Outcome) -> list[dict]:
    """The figures above for each completed step (res: a SimResult without metrics)."""
    x_star = fixed_point(model, gait)
    length_gait = gait_step_length(model, gait)
    mu = config.problem.mu
    weight = model.total_mass * model.gravity
    u = _rolling_free(res, model, config.simulation.foot_radius)
    states = np.vstack([np.concatenate([res.q[0], res.dq[0]]), res.impact_state])
    out = []
    ends = np.concatenate([[0.0], res.impact_t])
    for k, (e0, tk, e1) in enumerate(_windows(res), start=1):
        leg = res.stance[e0]
        t0, t1 = float(ends[k - 1]), float(ends[k])
        x, dx = states[k], states[k] - states[k - 1]
        length = float(res.stance_foot[e1, 0] - res.stance_foot[e0, 0])
        swing = slice(e0 + 1, tk)
        s = (res.t[swing] - t0) / (res.t[tk] - t0)
        mid = (s >= _MID_STEP[0]) & (s <= _MID_STEP[1])
        err = np.abs(res.q_ref[e0:tk + 1, 1:] - res.q[e0:tk + 1, 1:])
        out.append({
            "step": k, "t_start": t0, "t_end": t1, "t_touchdown": float(res.t[tk]),
            "duration": t1 - t0, "duration_error": t1 - t0 - gait.T,
            "length": length, "length_error": length - length_gait,
            "impact_error": float(np.linalg.norm(x - x_star)),
            "impact_error_q": float(np.linalg.norm((x - x_star)[:5])),
            "impact_error_dq": float(np.linalg.norm((x - x_star)[5:])),
            "step_error": float(np.linalg.norm(dx)),
            "step_error_q": float(np.linalg.norm(dx[:5])),
            "step_error_dq": float(np.linalg.norm(dx[5:])),
            "friction": _friction(res.foot_force[e0:e1 + 1], mu),
            "slip": _path(u[e0:tk + 1, leg]) + _path(u[tk:e1 + 1, 1 - leg]),
            "clearance": float(res.swing_height[swing][mid].min(initial=np.inf)),
            "swing_load": float(res.foot_force[swing, 1 - leg, 1].max(initial=0.0)),
            "tracking_rms": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
            "tracking_max": float(err.max()),
            "torque_peak": float(np.abs(res.tau[e0:e1 + 1]).max()),
            "saturations": int(outcome.saturations[k - 1].sum()),
            "saturations_impact": int(outcome.saturations[k - 1, 1]),
            "cot": _work(res, e0, e1) / (weight * length) if length > 0 else float("inf"),
        })
    return out


def decay_rate(step_error: np.ndarray) -> float | None:
    """exp(slope) of log step_error vs step over its decaying part; None with < 3 points."""
    if len(step_error) < _LAST + 3:
        return None
    floor = 2 * np.mean(step_error[-_LAST:])
    below = np.flatnonzero(step_error <= floor)
    n = below[0] if len(below) else len(step_error)
    if n < 3:
        return None
    slope = np.polyfit(np.arange(n), np.log(step_error[:n]), 1)[0]
    return float(np.exp(slope))


def summary(steps: list[dict], res, model: md.Model, gait: Gait, config: Config,
            outcome: Outcome) -> dict:
    """Overall figures, the checks against config.simulation's thresholds, and the verdict."""
    sim = config.simulation
    col = {key: np.array([s[key] for s in steps]) for key in steps[0]} if steps else {}

    def worst(key, fn=np.max):
        return float(fn(col[key])) if steps else float("nan")

    settled = float(np.mean(col["step_error"][-_LAST:])) if len(steps) >= _LAST else float("nan")
    distance = float(np.sum(col["length"])) if steps else 0.0
    checks = {
        "step_error_last5": (settled, sim.max_step_error),
        "friction_of_mu": (worst("friction"), sim.max_friction_ratio),
        "slip_per_step": (worst("slip"), sim.max_slip),
        "swing_load": (worst("swing_load"), sim.max_swing_load),
    }
    checks = {name: {"value": v, "limit": lim, "ok": bool(v <= lim)}
              for name, (v, lim) in checks.items()}
    walked = not outcome.fell and len(steps) == outcome.steps_asked
    duration = float(res.impact_t[-1]) if steps else 0.0
    work = sum(s["cot"] * s["length"] for s in steps) * model.total_mass * model.gravity
    return {
        "verdict": "walked" if walked else "fell",
        "reason": outcome.reason if outcome.fell else "",
        "fall_step": outcome.fall_step,
        "passed": walked and all(c["ok"] for c in checks.values()),
        "checks": checks,
        "clock": outcome.clock,
        "perturb": outcome.perturb,
        "steps": len(steps),
        "step_error_last5": settled,
        "impact_error_last": worst("impact_error", lambda a: a[-1]),
        "decay_rate": decay_rate(col["step_error"]) if steps else None,
        "friction_peak_of_mu": worst("friction"),
        "slip_max": worst("slip"),
        "clearance_min": worst("clearance", np.min),
        "swing_load_max": worst("swing_load"),
        "length_mean": worst("length", np.mean),
        "duration_mean": worst("duration", np.mean),
        "speed": distance / duration if duration > 0 else 0.0,
        "tracking_rms_max": worst("tracking_rms"),
        "torque_peak": worst("torque_peak"),
        "saturations": int(outcome.saturations.sum()),
        "saturations_impact": int(outcome.saturations[:, 1].sum()),
        "cot": work / (model.total_mass * model.gravity * distance) if distance > 0 else None,
    }
