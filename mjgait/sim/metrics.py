"""Per-step and overall figures of a simulated walk, and its verdict (config.simulation's limits).

x_k (k ≥ 1) is the Poincaré section of heel strike k: the pre-impact state on the touchdown
surface (impact_state[k − 1], simulate.py); x_0 = (q(T), (1 + perturb) q̇(T)) of the gait, the
state whose heel strike is the run's start. Step k runs from x_{k−1} to x_k: the impact of its
stance foot, its single support, and heel strike k (whose impact ends at impact_t[k − 1]; the
forces and sliding of that impact are step k's). Measured per step:
  duration, length   section to section, and stance foot to stance foot (the sphere foot's
                     rolling included); their errors relative to the gait's T and step length
                     (`gait_step_length`: its rolling included too)
  impact_error       ‖x_k − x*‖, x* = (q(T), q̇(T)) of the gait: the same section
  step_error         ‖x_k − x_{k−1}‖ (rad and rad/s together, a 10-vector)
  orbit_error_*      q − q_gait and q̇ − q̇_gait at the same phase θ (the gait's own rates, so a
                     walker that is slower or faster than the gait shows it), RMS and peak of the
                     5-vector norm over the logged single support after the impact
  friction_peak      the judged friction: the larger of friction_single_support (peak |Fx/Fz| / μ
                     of a loaded foot at the physics steps of single support) and
                     friction_strike_impulse (|∫Fx| / ∫Fz / μ of the new stance foot over the
                     impact: Coulomb's condition for an impact, the optimiser's impulse cone)
  friction_strike_peak  peak |Fx/Fz| / μ at the impact's physics steps: reported, not judged. A
                     soft contact's first instants are a regularised transient (dmin, R) that
                     reaches the cone for a fast-landing foot at any timestep, while the impulse
                     converges (docs/validator.md, heel strike)
  skid, sliding      path of x_foot − r θ_tibia (the sphere foot's rolling removed): the new
                     stance foot's during the impact (touchdown skid), the stance foot's in
                     single support; slip = skid + sliding. The skid vanishes as the contact
                     stiffens toward the rigid impact (timeconst = 2 timesteps → 0); at a fixed
                     timeconst a finer timestep resolves a compliant contact's creep instead,
                     ≈ |ẋ_foot⁻| · timeconst / 2 (docs/validator.md, heel strike)
  unloaded_steps     single-support physics steps more than simulate.LOAD_SETTLE after
                     touchdown with the stance foot's Fz below min_stance_load (contact chatter)
  clearance          lowest swing-foot point over s ∈ [0.1, 0.9] of the single support
  trunk_error        peak |θ3 − θ3_gait| of the trunk's pitch at the same phase [rad]
  swing_load         peak Fz on the swing foot once the impact is over (scuffing; should be 0)
  work, cot          mechanical work ∫ Σ|τ q̇| dt [J] and cost of transport work / (m g · length)
Settled figures are means over the last five steps, None ("n/a") for a shorter walk.
A disturbed walk's recovery (`recovered`, `survival`, issue 28): the last five steps after the
disturbance on one cycle (durations and lengths within stress.settle_tolerance of each other, the
step-to-step error not growing: at most GROWTH times the five steps' before), and what the
disturbance cost from its first step on.
decay_rate: exp(slope) of a least-squares line through log ‖x_k − x_∞‖ vs k (x_∞ the mean of the
last five sections), over the steps before that error first falls below its noise floor (three
times the settled step_error); None when fewer than three steps decay.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait.physics import model as md
from mjgait.config import Config
from mjgait.design.gait import Gait

LOADED = 1.0  # N: a foot with less normal force has no friction ratio (tallies, rrlog, report)
LAST = 5  # steps averaged for the settled figures and the limit cycle x_∞
_MID_STEP = (0.1, 0.9)  # fraction of the single support where the swing foot must be clear
_FLOOR = 3.0  # noise floor of the decay fit, in settled step-to-step errors
GROWTH = 2.0  # recovered: the last five steps' mean step-to-step error at most this many times
#               the five before's (or the floor). Under encoder noise the error is a stationary
#               process whose two five-step means differ by chance, so the ratio passes 1 in a
#               quarter to half of noisy walks and reaches 1.33–2.09 on four robots (stress.md);
#               a walk whose error grows by λ a step shows λ⁵


@dataclass(frozen=True)
class Outcome:
    """What the simulation loop knows beyond the logged samples."""

    fell: bool
    reason: str
    fall_step: int | None  # 1-based step in progress when it fell
    fall_t: float | None
    start_t: float  # s, end of the start's impact window
    start_state: np.ndarray  # x_0 (10,)
    clock: str
    perturb: float
    steps_asked: int


def section_point(gait: Gait) -> np.ndarray:
    """x* = (q(T), q̇(T)) (10,): the gait on the Poincaré section (touchdown, pre-impact)."""
    return np.concatenate([gait.q[-1], gait.dq[-1]])


def gait_step_length(model: md.Model, gait: Gait) -> float:
    """Contact point to contact point [m]: the swing ankle's x at T plus the stance ankle's roll
    r (q1(T) − q1(0)) (model.py)."""
    roll = model.foot_radius * (gait.q[-1, 0] - gait.q[0, 0])
    return float(md.points(model, gait.q[-1])[md.POINTS.index("swing_foot"), 0] + roll)


def _windows(res, start_t: float) -> list[tuple[int, int, int]]:
    """(a, b, c) sample indices of each completed step: its first sample at or after the end of
    the previous impact, its touchdown (the last sample labelled with its stance), its first
    sample at or after the end of its heel strike's impact (the last sample if the walk fell
    before one was logged after it: the loop logs on its grid, and a fall ends the log)."""
    ends = np.minimum(np.searchsorted(res.t, np.concatenate([[start_t], res.impact_t])),
                      len(res.t) - 1)
    touches = np.flatnonzero(np.diff(res.stance))
    return [(int(a), int(b), int(c)) for a, b, c in zip(ends[:-1], touches, ends[1:])]


def _rolling_free(res, model: md.Model) -> np.ndarray:
    """x − r θ_tibia of each foot (K, 2: legs a, b): constant while a sphere foot rolls [m]."""
    p = md.points(model, res.q)
    hip = res.qpos[:, 0] - p[:, md.POINTS.index("hip"), 0]
    own = np.stack([hip, hip + p[:, md.POINTS.index("swing_foot"), 0]], axis=1)
    own = own - model.foot_radius * np.stack([res.q[:, 0], md.theta(res.q)[:, 4]], axis=1)
    legs = np.empty_like(own)  # columns stance, swing → legs a, b
    rows = np.arange(len(res.t))
    legs[rows, res.stance], legs[rows, 1 - res.stance] = own[:, 0], own[:, 1]
    return legs


def friction_ratio(force: np.ndarray) -> np.ndarray:
    """|Fx| / Fz of each foot's force (..., 2), NaN where Fz ≤ LOADED (no friction ratio); the
    walk loop's per-physics-step copy: engine.friction_peak."""
    force = np.asarray(force, dtype=float)
    loaded = force[..., 1] > LOADED
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(loaded, np.abs(force[..., 0]) / force[..., 1], np.nan)


def mid_step(s: np.ndarray) -> np.ndarray:
    """Whether each phase s of the single support lies in _MID_STEP, ends included."""
    return (s >= _MID_STEP[0]) & (s <= _MID_STEP[1])


def _path(u: np.ndarray) -> float:
    return float(np.abs(np.diff(u)).sum())


def _impulse_ratio(force: np.ndarray) -> float:
    """|Σ Fx| / Σ Fz of one foot's forces (n, 2) over equal physics steps."""
    fx, fz = force.sum(axis=0)
    return float(abs(fx) / fz) if fz > 0 else float("inf")


def _work(res, i0: int, i1: int) -> float:
    """∫ Σ|τ_i q̇_{i+1}| dt over samples i0…i1 (trapezoid) [J]."""
    power = np.abs(res.tau[i0:i1 + 1] * res.dq[i0:i1 + 1, 1:]).sum(axis=1)
    return float(np.trapezoid(power, res.t[i0:i1 + 1]))


def _rms_max(err: np.ndarray) -> tuple[float, float]:
    norm = np.linalg.norm(err, axis=1)
    return (float(np.sqrt(np.mean(norm**2))), float(norm.max())) if len(norm) else (0.0, 0.0)


def per_step(res, model: md.Model, gait: Gait, config: Config, outcome: Outcome) -> list[dict]:
    """The figures above for each completed step (res: a SimResult without metrics)."""
    x_star = section_point(gait)
    length_gait = gait_step_length(model, gait)
    mu = config.problem.mu
    weight = model.total_mass * model.gravity
    u = _rolling_free(res, model)
    sections = np.vstack([outcome.start_state[None], res.impact_state])
    touchdowns = np.concatenate([[0.0], res.touchdown_t])
    out = []
    for k, (a, b, c) in enumerate(_windows(res, outcome.start_t), start=1):
        leg, new = int(res.stance[a]), 1 - int(res.stance[a])
        x, x_prev = sections[k], sections[k - 1]
        length = float(res.stance_foot[c, 0] - res.stance_foot[a, 0])
        duration = float(touchdowns[k] - touchdowns[k - 1])
        single = slice(a, b + 1)  # single support after the impact, up to the touchdown
        s = (res.t[single] - res.t[a]) / (res.t[b] - res.t[a])
        mid = mid_step(s)
        orbit_q = _rms_max(res.q[single] - res.q_ref[single])
        orbit_dq = _rms_max(res.dq[single] - res.dq_ref[single])
        skid, sliding = _path(u[b:c + 1, new]), _path(u[a:b + 1, leg])
        physics = res.physics[k - 1]
        strike_impulse = _impulse_ratio(res.foot_force[b:c, new]) / mu
        step = {
            "step": k, "t_start": float(touchdowns[k - 1]), "t_touchdown": float(touchdowns[k]),
            "t_end": float(res.impact_t[k - 1]),
            "duration": duration, "duration_error": duration / gait.T - 1.0,
            "length": length, "length_error": length / length_gait - 1.0,
            "impact_error": float(np.linalg.norm(x - x_star)),
            "impact_error_q": float(np.linalg.norm((x - x_star)[:5])),
            "impact_error_dq": float(np.linalg.norm((x - x_star)[5:])),
            "step_error": float(np.linalg.norm(x - x_prev)),
            "step_error_q": float(np.linalg.norm((x - x_prev)[:5])),
            "step_error_dq": float(np.linalg.norm((x - x_prev)[5:])),
            "orbit_error_q_rms": orbit_q[0], "orbit_error_q_max": orbit_q[1],
            "orbit_error_dq_rms": orbit_dq[0], "orbit_error_dq_max": orbit_dq[1],
            "friction_peak": max(float(physics[0]) / mu, strike_impulse),
            "friction_single_support": float(physics[0]) / mu,
            "friction_strike_peak": float(physics[1]) / mu,
            "friction_strike_impulse": strike_impulse,
            "skid": skid, "sliding": sliding, "slip": skid + sliding,
            "unloaded_steps": int(physics[2]),
            "clearance": float(res.swing_height[single][mid].min(initial=np.inf)),
            "trunk_error": float(np.abs(md.theta(res.q[a:c + 1])[:, 2]
                                        - md.theta(res.q_ref[a:c + 1])[:, 2]).max()),
            "swing_load": float(res.foot_force[a:b, new, 1].max(initial=0.0)),
            "torque_peak": float(np.abs(res.tau[a:c + 1]).max()),
            "saturations": int(physics[3] + physics[4]),
            "saturations_impact": int(physics[4]),
            "work": _work(res, a, c),
        }
        step["cot"] = step["work"] / (weight * length) if length > 0 else None
        out.append(step)
    return out


def decay_rate(states: np.ndarray, step_error: np.ndarray) -> tuple[float | None, int]:
    """(rate per step, steps fitted) of ‖x_k − x_∞‖ for sections states (S + 1, 10)."""
    if len(step_error) < 2 * LAST:
        return None, 0
    dist = np.linalg.norm(states - states[-LAST:].mean(axis=0), axis=1)
    below = np.flatnonzero(dist < _FLOOR * np.mean(step_error[-LAST:]))
    n = int(below[0]) if len(below) else len(dist)
    if n < 3:
        return None, n
    return float(np.exp(np.polyfit(np.arange(n), np.log(dist[:n]), 1)[0])), n


def _settled(col: dict, key: str, fn=np.mean) -> float | None:
    """Mean of the last five steps' `key`, or None for a shorter walk."""
    return float(fn(col[key][-LAST:])) if key in col and len(col[key]) >= LAST else None


def check(value, limit: float, absolute: bool = False) -> dict:
    """A verdict line; a figure the walk could not measure (None) is n/a, not a failure."""
    if value is None:
        return {"value": None, "limit": limit, "ok": None}
    return {"value": value, "limit": limit, "ok": bool((abs(value) if absolute else value) <= limit)}


def worst(steps: list[dict], key: str, exempt: tuple[int, ...] = ()) -> float | None:
    """The largest per-step `key` over the steps not in `exempt` (step numbers); None for none."""
    return max((s[key] for s in steps if s["step"] not in exempt), default=None)


def passed(walked: bool, checks: dict, strict: bool = False) -> bool:
    """The verdict: walked, and no check failed; n/a is not a failure, unless `strict`."""
    return walked and all(c["ok"] is True or (c["ok"] is None and not strict)
                          for c in checks.values())


def summary(steps: list[dict], res, model: md.Model, gait: Gait, config: Config,
            outcome: Outcome) -> dict:
    """Overall figures, the checks against config.simulation's thresholds, and the verdict."""
    sim = config.simulation
    col = {key: np.array([s[key] for s in steps]) for key in steps[0]} if steps else {}

    def over(key, fn=np.max):
        return float(fn(col[key])) if steps else None

    settled = {key: _settled(col, key) for key in
               ("step_error", "duration_error", "length_error", "orbit_error_q_rms",
                "orbit_error_dq_rms")}
    checks = {
        "step_error_last5": check(settled["step_error"], sim.max_step_error),
        "duration_error_settled": check(settled["duration_error"], sim.max_duration_error, True),
        "length_error_settled": check(settled["length_error"], sim.max_length_error, True),
        "orbit_error_q_settled": check(settled["orbit_error_q_rms"], sim.max_orbit_error_q),
        "orbit_error_dq_settled": check(settled["orbit_error_dq_rms"], sim.max_orbit_error_dq),
        "friction_of_mu": check(over("friction_peak"), sim.max_friction_ratio),
        "slip_per_step": check(over("slip"), sim.max_slip),
        "unloaded_steps": check(over("unloaded_steps"), 0),
        "swing_load": check(over("swing_load"), sim.max_swing_load),
    }
    walked = not outcome.fell and len(steps) == outcome.steps_asked
    distance = float(col["length"].sum()) if steps else 0.0
    rate, fitted = (decay_rate(np.vstack([outcome.start_state, res.impact_state[:len(steps)]]),
                               col["step_error"]) if steps else (None, 0))
    return {
        "verdict": "walked" if walked else "fell",
        "reason": outcome.reason if outcome.fell else "",
        "fall_step": outcome.fall_step,
        "passed": passed(walked, checks),
        "checks": checks,
        "clock": outcome.clock,
        "perturb": outcome.perturb,
        "steps": len(steps),
        "step_error_last5": settled["step_error"],
        "duration_error_settled": settled["duration_error"],
        "length_error_settled": settled["length_error"],
        "orbit_error_q_settled": settled["orbit_error_q_rms"],
        "orbit_error_dq_settled": settled["orbit_error_dq_rms"],
        "impact_error_last": over("impact_error", lambda a: a[-1]),
        "decay_rate": rate,
        "decay_steps_fitted": fitted,
        "friction_peak_of_mu": over("friction_peak"),
        "friction_single_support_of_mu": over("friction_single_support"),
        "friction_strike_peak_of_mu": over("friction_strike_peak"),
        "friction_strike_impulse_of_mu": over("friction_strike_impulse"),
        "skid_max": over("skid"),
        "sliding_max": over("sliding"),
        "slip_max": over("slip"),
        "unloaded_steps": int(col["unloaded_steps"].sum()) if steps else 0,
        "clearance_min": over("clearance", np.min),
        "swing_load_max": over("swing_load"),
        "length_mean": over("length", np.mean),
        "duration_mean": over("duration", np.mean),
        "speed": distance / float(res.touchdown_t[len(steps) - 1]) if steps else 0.0,
        "torque_peak": over("torque_peak"),
        "saturations": int(res.physics[:, 3:].sum()),
        "saturations_impact": int(res.physics[:, 4].sum()),
        "cot": (float(col["work"].sum()) / (model.total_mass * model.gravity * distance)
                if distance > 0 else None),
    }


@dataclass(frozen=True)
class Window:
    """The steps a disturbance acts on (disturb.Disturbance.window): `first` … `last` (1-based;
    last 0 for a disturbance that acts on every step alike, from the start), and the steps whose
    friction and sliding the survival criterion exempts."""

    first: int = 1
    last: int = 0
    exempt: tuple[int, ...] = ()


def spread(values) -> float:
    """(max − min) / |mean| of `values`: how far a cycle's steps are from each other."""
    values = np.asarray(values, dtype=float)
    mean = abs(values.mean())
    return float((values.max() - values.min()) / mean) if mean > 0 else float("inf")


def recovery(durations, lengths, step_errors, last: int, floor: float) -> tuple[float | None, float | None]:
    """(spread, growth) of a walk's last LAST steps, or (None, None) when fewer than LAST steps
    follow step `last`. spread: the larger of their durations' and lengths' (`spread`);
    growth: their mean step-to-step error over that of the LAST steps before them, or over
    `floor` if larger (a walk whose error sits at the floor is not growing)."""
    n = len(durations)
    if n - last < LAST or n < 2 * LAST:
        return None, None
    settled = max(spread(durations[-LAST:]), spread(lengths[-LAST:]))
    before = max(float(np.mean(step_errors[-2 * LAST:-LAST])), floor)
    return settled, float(np.mean(step_errors[-LAST:])) / before


def recovered(durations, lengths, step_errors, last: int, tolerance: float,
              floor: float) -> bool:
    """Whether the walk is back on a cycle after step `last`: `recovery`'s spread ≤ tolerance
    and growth ≤ GROWTH."""
    settled, growth = recovery(durations, lengths, step_errors, last, floor)
    return bool(settled is not None and settled <= tolerance and growth <= GROWTH)


def steps_to_recover(steps: list[dict], last: int, tolerance: float) -> int | None:
    """Steps after step `last` until the walk is on its settled cycle: the first step from which
    every duration and length is within `tolerance` of the last LAST steps' means, counted from
    `last` (1: the step after the disturbance is already on it); None for a walk too short."""
    after = [s for s in steps if s["step"] > last]
    if len(after) < LAST:
        return None
    cycle = {key: np.mean([s[key] for s in after[-LAST:]]) for key in ("duration", "length")}
    ok = [all(abs(s[key] / mean - 1.0) <= tolerance for key, mean in cycle.items())
          for s in after]
    off = [i for i, good in enumerate(ok) if not good]
    return (off[-1] + 1 if off else 0) + 1


def cost(steps: list[dict], window: Window, tolerance: float, timestep: float) -> dict:
    """What a disturbance cost, over its first step and every step after it: the steps to
    recover, the worst friction (of μ) and per-step slip, the sliding in all (Σ slip) [m], the
    stance foot's time unloaded [s], the saturated physics steps, the least clearance [m] and the
    largest trunk pitch error [rad]. None where no step was walked."""
    after = [s for s in steps if s["step"] >= window.first]
    if not after:
        return dict.fromkeys(("steps_to_recover", "friction_of_mu", "slip_max", "sliding",
                              "flight_time", "saturations", "clearance_min", "trunk_error_max"))
    return {
        "steps_to_recover": steps_to_recover(steps, window.last, tolerance),
        "friction_of_mu": max(s["friction_peak"] for s in after),
        "slip_max": max(s["slip"] for s in after),
        "sliding": float(sum(s["slip"] for s in after)),
        "flight_time": float(sum(s["unloaded_steps"] for s in after) * timestep),
        "saturations": int(sum(s["saturations"] for s in after)),
        "clearance_min": min(s["clearance"] for s in after),
        "trunk_error_max": max(s["trunk_error"] for s in after),
    }


def survival(summary: dict, steps: list[dict], config: Config, window: Window) -> dict:
    """The campaign's verdicts on a disturbed walk (issues 8, 18, 28). `survived`: no fall over
    the steps walked, recovered (`recovery`: back on a cycle after the disturbance, within
    stress.settle_tolerance), and the verdict's friction and slip limits at every step but the
    exempt ones (the disturbed steps). `regulated`: survived, and the settled (last LAST steps)
    duration and length within simulation.survival_error of the design. A figure the walk cannot
    measure is n/a, and fails: a verdict is claimed only for what was measured. `cost`: what the
    disturbance cost (`cost`)."""
    sim, tolerance = config.simulation, config.stress.settle_tolerance
    friction = worst(steps, "friction_peak", window.exempt)
    slip = worst(steps, "slip", window.exempt)
    settled, growth = recovery([s["duration"] for s in steps], [s["length"] for s in steps],
                               [s["step_error"] for s in steps], window.last,
                               sim.max_step_error)
    limits = {
        "friction_of_mu_outside": check(friction, sim.max_friction_ratio),
        "slip_per_step_outside": check(slip, sim.max_slip),
        "cycle_spread": check(settled, tolerance),
        "step_error_growth": check(growth, GROWTH),
    }
    pace = {
        "duration_error_settled": check(summary["duration_error_settled"], sim.survival_error,
                                         True),
        "length_error_settled": check(summary["length_error_settled"], sim.survival_error, True),
    }
    walked = summary["verdict"] == "walked"
    survived = passed(walked, limits, strict=True)
    return {"survived": survived, "regulated": survived and passed(walked, pace, strict=True),
            "recovered": all(limits[k]["ok"] is True for k in ("cycle_spread",
                                                                 "step_error_growth")),
            "checks": {**pace, **limits}, "exempt_steps": list(window.exempt),
            "disturbed_steps": [window.first, window.last],
            "cost": cost(steps, window, tolerance, sim.timestep)}
