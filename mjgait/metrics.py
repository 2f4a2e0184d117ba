"""Per-step and overall figures of a simulated walk, and its verdict (config.simulation's limits).

x_k (k ≥ 1) is the post-impact section of heel strike k (impact_state[k − 1], see simulate.py),
x_0 the same section of the start. Step k runs from x_{k−1} to x_k: single support on one foot, then
heel strike k of the other, its impact included. Measured per step:
  impact_error   ‖x_k − x*‖, x* the gait's fixed point (impact.heel_strike at t = T, relabelled)
  step_error     ‖x_k − x_{k−1}‖ (rad and rad/s together, a 10-vector)
  friction       max(friction_single_support, friction_strike_impulse), the verdict's figure:
    friction_single_support   peak |Fx/Fz| / μ of any loaded foot outside the impact
    friction_strike_impulse   |∫Fx| / ∫Fz / μ of the new stance foot over the impact (Coulomb's
                              condition for an impact, the optimiser's constraint 7)
    friction_strike_peak      peak |Fx/Fz| / μ inside the impact: the soft contact's first ms,
                              reported, not judged
  slip           sliding path of x_foot − r θ_tibia (rolling of the sphere foot removed) of the
                 stance foot, plus the new stance foot's during the impact
  clearance      lowest swing-foot point over s ∈ [0.1, 0.9] of the single support
  swing_load     peak Fz on the swing foot once the impact is over (scuffing; should be 0)
  tracking       RMS and peak of |q_ref − q| on q2…q5 in single support
  work, cot      mechanical work ∫ Σ|τ q̇| dt [J] and cost of transport work / (m g · length)
decay_rate: exp(slope) of a least-squares line through log ‖x_k − x_∞‖ vs k (x_∞ the mean of the
last five sections), over the steps before that error first falls below its noise floor (three
times the settled step_error); None when fewer than three steps decay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait import impact
from mjgait import model as md
from mjgait.config import Config
from mjgait.gait import Gait

_MID_STEP = (0.1, 0.9)  # fraction of the single support where the swing foot must be clear
_LOADED = 1.0  # N: a foot with less normal force has no friction ratio
_LAST = 5  # steps averaged for the settled step-to-step error and the limit cycle x_∞
_FLOOR = 3.0  # noise floor of the decay fit, in settled step-to-step errors


@dataclass(frozen=True)
class Outcome:
    """What the simulation loop knows beyond the logged samples."""

    fell: bool
    reason: str
    fall_step: int | None  # 1-based step in progress when it fell
    fall_t: float | None
    start_t: float  # s, time of x_0
    start_state: np.ndarray | None  # x_0 (10,), None if the run fell before it
    saturations: np.ndarray  # (steps begun, 2) physics steps saturated: single support, impact
    clock: str
    perturb: float
    steps_asked: int


def fixed_point(model: md.Model, gait: Gait) -> np.ndarray:
    """x* = (R q(T), R q̇⁺(T)) (10,): the post-impact state of the periodic gait."""
    return impact.next_state(model, gait.q[-1], gait.dq[-1])[0]


def gait_step_length(model: md.Model, gait: Gait) -> float:
    return float(md.swing_foot(model, gait.q[-1], gait.dq[-1])[0][0])


def _windows(res, start_t: float) -> list[tuple[int, int, int]]:
    """(e0, tk, e1) sample indices of each completed step: its first sample at or after x_{k−1},
    its touchdown (the last sample labelled with its stance), its first at or after x_k."""
    ends = np.searchsorted(res.t, np.concatenate([[start_t], res.impact_t]))
    touches = np.flatnonzero(np.diff(res.stance))
    return [(int(e0), int(tk), int(e1)) for e0, tk, e1 in zip(ends[:-1], touches, ends[1:])]


def _rolling_free(res, model: md.Model, radius: float) -> np.ndarray:
    """x − r θ_tibia of each foot (K, 2: legs a, b): constant while a sphere foot rolls [m]."""
    p = md.points(model, res.q)
    hip = res.qpos[:, 0] - p[:, md.POINTS.index("hip"), 0]
    own = np.stack([hip, hip + p[:, md.POINTS.index("swing_foot"), 0]], axis=1)
    own = own - radius * np.stack([res.q[:, 0], md.theta(res.q)[:, 4]], axis=1)
    legs = np.empty_like(own)  # columns stance, swing → legs a, b
    rows = np.arange(len(res.t))
    legs[rows, res.stance], legs[rows, 1 - res.stance] = own[:, 0], own[:, 1]
    return legs


def _path(u: np.ndarray) -> float:
    return float(np.abs(np.diff(u)).sum())


def _peak_ratio(force: np.ndarray) -> float:
    """Peak |Fx/Fz| over loaded feet of force (..., 2)."""
    fx, fz = force[..., 0].ravel(), force[..., 1].ravel()
    loaded = fz > _LOADED
    return float(np.max(np.abs(fx[loaded] / fz[loaded]), initial=0.0))


def _impulse_ratio(force: np.ndarray) -> float:
    """|Σ Fx| / Σ Fz of one foot's forces (n, 2) over equal physics steps."""
    fx, fz = force.sum(axis=0)
    return float(abs(fx) / fz) if fz > 0 else float("inf")


def _work(res, i0: int, i1: int) -> float:
    """∫ Σ|τ_i q̇_{i+1}| dt over samples i0…i1 (trapezoid) [J]."""
    power = np.abs(res.tau[i0:i1 + 1] * res.dq[i0:i1 + 1, 1:]).sum(axis=1)
    return float(np.trapezoid(power, res.t[i0:i1 + 1]))


def per_step(res, model: md.Model, gait: Gait, config: Config, outcome: Outcome) -> list[dict]:
    """The figures above for each completed step (res: a SimResult without metrics)."""
    x_star = fixed_point(model, gait)
    length_gait = gait_step_length(model, gait)
    mu = config.problem.mu
    weight = model.total_mass * model.gravity
    u = _rolling_free(res, model, config.simulation.foot_radius)
    ends = np.concatenate([[outcome.start_t], res.impact_t])
    out = []
    for k, (e0, tk, e1) in enumerate(_windows(res, outcome.start_t), start=1):
        leg, new = int(res.stance[e0]), 1 - int(res.stance[e0])
        x = res.impact_state[k - 1]
        x_prev = outcome.start_state if k == 1 else res.impact_state[k - 2]
        length = float(res.stance_foot[e1, 0] - res.stance_foot[e0, 0])
        single = slice(e0, tk)  # single support: no impact, the swing foot in the air
        s = (res.t[single] - res.t[e0]) / (res.t[tk] - res.t[e0])
        mid = (s >= _MID_STEP[0]) & (s <= _MID_STEP[1])
        strike = res.foot_force[tk:e1, new]  # the new stance foot over the impact
        err = np.abs(res.q_ref[single, 1:] - res.q[single, 1:])
        friction = {"friction_single_support": _peak_ratio(res.foot_force[single]) / mu,
                    "friction_strike_impulse": _impulse_ratio(strike) / mu,
                    "friction_strike_peak": _peak_ratio(strike) / mu}
        step = {
            "step": k, "t_start": float(ends[k - 1]), "t_end": float(ends[k]),
            "t_touchdown": float(res.t[tk]),
            "duration": float(ends[k] - ends[k - 1]),
            "duration_error": float(ends[k] - ends[k - 1] - gait.T),
            "length": length, "length_error": length - length_gait,
            "impact_error": float(np.linalg.norm(x - x_star)),
            "impact_error_q": float(np.linalg.norm((x - x_star)[:5])),
            "impact_error_dq": float(np.linalg.norm((x - x_star)[5:])),
            "step_error": float(np.linalg.norm(x - x_prev)),
            "step_error_q": float(np.linalg.norm((x - x_prev)[:5])),
            "step_error_dq": float(np.linalg.norm((x - x_prev)[5:])),
            "friction": max(friction["friction_single_support"],
                            friction["friction_strike_impulse"]),
            **friction,
            "slip": _path(u[e0:tk + 1, leg]) + _path(u[tk:e1 + 1, new]),
            "clearance": float(res.swing_height[single][mid].min(initial=np.inf)),
            "swing_load": float(res.foot_force[e0 + 1:tk, new, 1].max(initial=0.0)),
            "tracking_rms": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
            "tracking_max": float(err.max()),
            "torque_peak": float(np.abs(res.tau[e0:e1 + 1]).max()),
            "saturations": int(outcome.saturations[k - 1].sum()),
            "saturations_impact": int(outcome.saturations[k - 1, 1]),
            "work": _work(res, e0, e1),
        }
        step["cot"] = step["work"] / (weight * length) if length > 0 else None
        out.append(step)
    return out


def decay_rate(states: np.ndarray, step_error: np.ndarray) -> tuple[float | None, int]:
    """(rate per step, steps fitted) of ‖x_k − x_∞‖ for sections states (S + 1, 10)."""
    if len(step_error) < 2 * _LAST:
        return None, 0
    dist = np.linalg.norm(states - states[-_LAST:].mean(axis=0), axis=1)
    below = np.flatnonzero(dist < _FLOOR * np.mean(step_error[-_LAST:]))
    n = int(below[0]) if len(below) else len(dist)
    if n < 3:
        return None, n
    return float(np.exp(np.polyfit(np.arange(n), np.log(dist[:n]), 1)[0])), n


def summary(steps: list[dict], res, model: md.Model, gait: Gait, config: Config,
            outcome: Outcome) -> dict:
    """Overall figures, the checks against config.simulation's thresholds, and the verdict."""
    sim = config.simulation
    col = {key: np.array([s[key] for s in steps]) for key in steps[0]} if steps else {}

    def over(key, fn=np.max):
        return float(fn(col[key])) if steps else float("nan")

    settled = float(np.mean(col["step_error"][-_LAST:])) if len(steps) >= _LAST else float("nan")
    checks = {
        "step_error_last5": (settled, sim.max_step_error),
        "friction_of_mu": (over("friction"), sim.max_friction_ratio),
        "slip_per_step": (over("slip"), sim.max_slip),
        "swing_load": (over("swing_load"), sim.max_swing_load),
    }
    checks = {name: {"value": v, "limit": lim, "ok": bool(v <= lim)}
              for name, (v, lim) in checks.items()}
    walked = not outcome.fell and len(steps) == outcome.steps_asked
    distance = float(col["length"].sum()) if steps else 0.0
    duration = float(res.impact_t[len(steps) - 1] - outcome.start_t) if steps else 0.0
    work = float(col["work"].sum()) if steps else 0.0
    rate, fitted = (decay_rate(np.vstack([outcome.start_state, res.impact_state[:len(steps)]]),
                               col["step_error"]) if steps else (None, 0))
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
        "impact_error_last": over("impact_error", lambda a: a[-1]),
        "decay_rate": rate,
        "decay_steps_fitted": fitted,
        "friction_peak_of_mu": over("friction"),
        "friction_single_support_of_mu": over("friction_single_support"),
        "friction_strike_impulse_of_mu": over("friction_strike_impulse"),
        "friction_strike_peak_of_mu": over("friction_strike_peak"),
        "slip_max": over("slip"),
        "clearance_min": over("clearance", np.min),
        "swing_load_max": over("swing_load"),
        "length_mean": over("length", np.mean),
        "duration_mean": over("duration", np.mean),
        "speed": distance / duration if duration > 0 else 0.0,
        "tracking_rms_max": over("tracking_rms"),
        "torque_peak": over("torque_peak"),
        "saturations": int(outcome.saturations.sum()),
        "saturations_impact": int(outcome.saturations[:, 1].sum()),
        "cot": work / (model.total_mass * model.gravity * distance) if distance > 0 else None,
    }
