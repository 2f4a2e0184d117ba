"""Is the walking cycle stable? The Poincaré map of the analytic hybrid model under the controller
of the MuJoCo run (control.py), its fixed point and the eigenvalues of its linearisation.

Section: just after a heel strike, relabelled. Reduced state on it (the post-impact surface, both
feet on the ground): z = (q2…q5, q̇1…q̇5), 9 numbers; q1 follows from the swing foot being on the
ground. P(z): integrate single support M q̈ + C q̇ + G = (0, τ(q, q̇, t)) from z, the controller's
post-impact correction fitted to z as in MuJoCo, until the swing foot comes down through the
ground (after a quarter step), apply the plastic impact and relabel (impact.py). The fixed point
solves P(z) = z by Newton's method; DP = R A L, A the whole step map's Jacobian in the full
state by central differences, L and R the section's chart and its inverse's derivatives. The
integration is compiled (numba, with the law of control.py).
With the step-to-step regulator (regulator.py) the map carries its leans (the last step's, which
the step blends from, and its own) and last error too: the eigenvalues are the whole step map's.
The foot placement (placement.py) acts only outside its deadband, so near the cycle the map is
the one without it. The cycle is locally exponentially stable iff every |λ(DP)| < 1
(Westervelt et al. 2007, §4.3).
"""

from __future__ import annotations

import concurrent.futures as cf
import os
from dataclasses import dataclass

import numpy as np
from mjgait.design.gait import Gait
from mjgait.sim import control, regulator
from mjgait.sim.compiled import jit
from mjgait.physics import impact as im
from mjgait.physics import model as md

STEP = 1e-5  # central-difference step on z [rad, rad/s]
FLOOR_STEP = 1e-4  # m, the central difference in the floor's height
SENSITIVITY_STEPS = 200  # steps of the response summed at most (it decays as max |λ|^k)
SLOPE_STEP = 0.01  # relative rate change, and lean [rad], for the zero dynamics' response
_STEPS = 1000  # RK4 steps per gait duration
_FOOT = md.POINTS.index("swing_foot")
_HIP = md.POINTS.index("hip")


@dataclass(frozen=True)
class Stability:
    fixed_point: np.ndarray  # (10,) post-impact (q, q̇) of the closed loop
    eigenvalues: np.ndarray  # (9,) complex, by decreasing magnitude; (12,) with the regulator
    max_abs: float
    step: float  # finite-difference step used
    residual: float  # ‖P(z*) − z*‖ at the fixed point found
    duration: float  # s, step time of the closed-loop cycle
    lean: float | None = None  # rad, the regulator's lean on the cycle (None: no regulator)
    sensitivity: dict | None = None  # gait_sensitivity's norms

    @property
    def stable(self) -> bool:
        return self.max_abs < 1.0

    def as_dict(self) -> dict:
        out = {"eigenvalues": [[float(e.real), float(e.imag)] for e in self.eigenvalues],
               "max_abs": self.max_abs, "stable": self.stable, "fd_step": self.step,
               "fixed_point": self.fixed_point.tolist(), "fixed_point_residual": self.residual,
               "step_duration": self.duration, "gait_sensitivity_norm": self.sensitivity,
               "section": "post-impact, reduced z = (q2…q5, q̇1…q̇5)"}
        if self.lean is not None:  # the regulator's
            out |= {"lean": self.lean,
                    "section": out["section"] + (", the regulator's leans δ_{k−1}, δ_k and last "
                                                 "error e")}
        return out


def on_ground(model: md.Model, z: np.ndarray, q1_guess: float) -> np.ndarray:
    """Post-impact configuration from z: q1 by Newton so that the swing foot height is 0."""
    q = np.concatenate([[q1_guess], z[:4]])
    for _ in range(20):
        y = float(md.swing_height(model, q))
        dy = md.swing_height_gradient(model, q)[0]
        q[0] -= y / dy
        if abs(y) < 1e-13:
            break
    return q


def reduce(x: np.ndarray) -> np.ndarray:
    return np.concatenate([x[1:5], x[5:]])


@jit
def _rk4_to_touchdown(law, corr, x, T, h, hip_coef, foot_coef, hip_fallen, floor):
    """Classical RK4 of the closed loop (control.law_closed_loop) from x with step h, until the
    swing foot comes down through the floor (`floor` m over the stance foot's) after a quarter
    step: (1, t, y, f, y1, f1) of the step that crosses, or (0, …) if the hip falls below
    hip_fallen or 3T pass."""
    k = np.empty((6, 10))  # f, k2, k3, k4, f1 and the stage's state
    f, k2, k3, k4, f1, z = k[0], k[1], k[2], k[3], k[4], k[5]
    y, y1 = x.copy(), np.empty(10)
    control.law_closed_loop(law, corr, 0.0, y, f)
    t = 0.0
    while t < 3.0 * T:
        z[:] = y + h / 2 * f
        control.law_closed_loop(law, corr, t + h / 2, z, k2)
        z[:] = y + h / 2 * k2
        control.law_closed_loop(law, corr, t + h / 2, z, k3)
        z[:] = y + h * k3
        control.law_closed_loop(law, corr, t + h, z, k4)
        y1[:] = y + h / 6 * (f + 2 * k2 + 2 * k3 + k4)
        control.law_closed_loop(law, corr, t + h, y1, f1)
        hip, foot = 0.0, 0.0
        for i in range(5):  # heights: Σ coef_i cos θ_i, θ = A q
            th = 0.0
            for j in range(5):
                th += law.A[i, j] * y1[j]
            hip += hip_coef[i] * np.cos(th)
            foot += foot_coef[i] * np.cos(th)
        if hip < hip_fallen:
            return 0, t, y, f, y1, f1
        if t + h > 0.25 * T and foot <= floor:
            return 1, t, y, f, y1, f1
        t = t + h
        y[:], f[:] = y1, f1
    return 0, t, y, f, y1, f1


def single_step(model: md.Model, ctl: control.Controller, x: np.ndarray, T: float,
                hip_fallen: float, floor: float = 0.0):
    """Post-impact state x (10,) → (next post-impact state (10,), step duration, pre-impact state
    (10,)), or None if the hip falls below `hip_fallen` [m] or the foot does not come down within
    3T; the touchdown where the swing foot is `floor` m over the stance foot. Classical RK4
    with a fixed step (so that P is a smooth function of x for the finite differences), compiled;
    the touchdown is located on the step's cubic Hermite interpolant."""
    h = T / _STEPS
    x = np.asarray(x, dtype=float)
    corr = control.correction(ctl, x[:5], x[5:], 0.0).array()
    found, t, y, f, y1, f1 = _rk4_to_touchdown(ctl.law, corr, x, T, h, model.point_coef[_HIP],
                                               model.point_coef[_FOOT], hip_fallen, floor)
    if not found:
        return None
    s = _crossing(model, y, f, y1, f1, h, floor)
    yc = _hermite(y, f, y1, f1, h, s)
    return im.next_state(model, yc[:5], yc[5:])[0], t + s * h, yc


def speed_response(model: md.Model, ctl: control.Controller, gait: Gait,
                   hip_fallen: float) -> tuple[float, float]:
    """(a, S) of the closed loop at the gait's fixed point, for the regulator. a: the zero
    dynamics' step-map slope, d(next post-impact θ̇) / d(post-impact θ̇), by central differences
    of two steps with the rates × (1 ± SLOPE_STEP). S [1/rad]: the settled speed error
    (regulator.error) of a lean held, e∞ = S δ, by central differences in δ = ± SLOPE_STEP, each
    e∞ from three steps: the first brings the trunk onto the leaned constraints, then the zero
    dynamics' e_k − e∞ shrinks by a a step, so e∞ = (e_3 − a e_2) / (1 − a)."""
    x = gait.fixed_point(model)
    rate = control.phase_state(ctl, x[:5], x[5:], 0.0)[1]
    v_bar = regulator.mean_rate(ctl, gait)

    def step(law, start):
        out = single_step(model, law, start, gait.T, hip_fallen)
        if out is None:
            raise RuntimeError("the analytic closed loop fell within one step")
        x_next, duration, x_pre = out
        return x_next, regulator.error(ctl, v_bar, regulator.start(ctl, start), x_pre[:5],
                                       duration)

    h = SLOPE_STEP
    r = []
    for sign in (1.0, -1.0):
        y = step(ctl, np.concatenate([x[:5], x[5:] * (1 + sign * h)]))[0]
        r.append(control.phase_state(ctl, y[:5], y[5:], 0.0)[1] / rate)
    a = (r[0] - r[1]) / (2 * h)
    settled = []
    for sign in (1.0, -1.0):
        law, y, e = control.leaned(ctl, sign * h), x, []
        for _ in range(3):
            y, e_k = step(law, y)
            e.append(e_k)
        settled.append((e[2] - a * e[1]) / (1 - a))
    return float(a), float((settled[0] - settled[1]) / (2 * h))


def _hermite(y0, f0, y1, f1, h, s):
    return ((2 * s**3 - 3 * s**2 + 1) * y0 + (s**3 - 2 * s**2 + s) * h * f0
            + (-2 * s**3 + 3 * s**2) * y1 + (s**3 - s**2) * h * f1)


def _crossing(model, y0, f0, y1, f1, h, floor) -> float:
    """s ∈ [0, 1] where the swing foot height on the interpolant is `floor` (secant-bisection)."""
    lo, hi = 0.0, 1.0
    g_lo = float(md.swing_height(model, y0[:5])) - floor
    g_hi = float(md.swing_height(model, y1[:5])) - floor
    for _ in range(60):
        s = lo - g_lo * (hi - lo) / (g_hi - g_lo) if g_hi != g_lo else 0.5 * (lo + hi)
        if not lo < s < hi:
            s = 0.5 * (lo + hi)
        g = float(md.swing_height(model, _hermite(y0, f0, y1, f1, h, s)[:5])) - floor
        if abs(g) < 1e-14:
            break
        if g > 0:
            lo, g_lo = s, g
        else:
            hi, g_hi = s, g
    return s


def poincare(model: md.Model, ctl: control.Controller, z: np.ndarray, q1_guess: float, T: float,
             hip_fallen: float, reg: regulator.Regulation | None = None):
    """P(z) on the reduced section, with the full next state and the step duration. With the
    regulator, z carries (δ_{k−1}, δ_k, e_{k−1}) after the 9 section coordinates and P updates
    them."""
    x = np.concatenate([on_ground(model, z[:9], q1_guess), z[4:9]])
    w, (duration, _) = _full_step(model, ctl, np.concatenate([x, z[9:]]), T, hip_fallen, reg, 0.0)
    return np.concatenate([reduce(w[:10]), w[10:]]), w[:10], duration


@dataclass(frozen=True)
class StepDerivatives:
    """The whole step map's derivatives at w (_full_step): w' ≈ w'* + A δw + B δh and the gait
    indicators (duration, length) ≈ g* + C δw + D δh, δh the floor's height at the touchdown."""
    A: np.ndarray  # (n, n)
    B: np.ndarray  # (n,)
    C: np.ndarray  # (2, n)
    D: np.ndarray  # (2,)


def step_derivatives(model, ctl, w, T, hip_fallen, reg=None, step: float = STEP) -> StepDerivatives:
    """A, B, C, D by central differences (`step` in w, FLOOR_STEP in the floor), the 2n + 2 maps
    on a thread each core (the compiled integration runs without the GIL)."""
    E = step * np.eye(w.size)
    cases = ([(w + e, 0.0) for e in E] + [(w - e, 0.0) for e in E]
             + [(w, FLOOR_STEP), (w, -FLOOR_STEP)])
    with cf.ThreadPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        out = list(pool.map(lambda c: _full_step(model, ctl, c[0], T, hip_fallen, reg, c[1]),
                            cases))
    n = w.size
    ws, gs = np.array([o[0] for o in out]), np.array([o[1] for o in out])
    return StepDerivatives(A=(ws[:n] - ws[n:2 * n]).T / (2 * step),
                           B=(ws[-2] - ws[-1]) / (2 * FLOOR_STEP),
                           C=(gs[:n] - gs[n:2 * n]).T / (2 * step),
                           D=(gs[-2] - gs[-1]) / (2 * FLOOR_STEP))


def section_chart(model: md.Model, x: np.ndarray, extra: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(L, R) at a post-impact x on the section: L = ∂w/∂z (the chart z ↦ w, q1 from the swing
    foot on the ground: ∂q1/∂q_j = −(∂y/∂q_j)/(∂y/∂q1)) and R = ∂z/∂w (reduce), with `extra`
    coordinates (the regulator's) carried through; so DP = R A L (the chain rule)."""
    dy = md.swing_height_gradient(model, x[:5])
    L = np.zeros((10 + extra, 9 + extra))
    L[0, :4] = -dy[1:] / dy[0]
    L[1:, :] = np.eye(9 + extra)
    R = np.zeros((9 + extra, 10 + extra))
    R[:, 1:] = np.eye(9 + extra)
    return L, R


def jacobian(model, ctl, z, q1_guess, T, hip_fallen, step: float = STEP,
             reg: regulator.Regulation | None = None) -> tuple[np.ndarray, StepDerivatives]:
    """DP(z) = R A L (section_chart) from the whole step map's derivatives at the state on the
    section, and those derivatives."""
    x = np.concatenate([on_ground(model, z[:9], q1_guess), z[4:9]])
    derivs = step_derivatives(model, ctl, np.concatenate([x, z[9:]]), T, hip_fallen, reg, step)
    L, R = section_chart(model, x, z.size - 9)
    return R @ derivs.A @ L, derivs


def analyse(model: md.Model, ctl: control.Controller, x0: np.ndarray, T: float,
            hip_fallen: float, step: float = STEP, newton: int = 4,
            reg: regulator.Regulation | None = None) -> Stability:
    """Fixed point of P near the post-impact state x0 (10,) by chord-Newton steps with DP(x0),
    the eigenvalues of DP there and the gait sensitivity norm from the same derivatives (x0 is
    the gait's fixed point: they move by O(‖z* − z0‖)). With the regulator `reg` the map is the
    whole step's: the section, the two leans and the last error (12 eigenvalues), started at
    δ = e = 0."""
    z = reduce(x0) if reg is None else np.concatenate([reduce(x0), [0.0, 0.0, 0.0]])
    q1 = float(x0[0])
    D, derivs = jacobian(model, ctl, z, q1, T, hip_fallen, step, reg)
    for _ in range(newton):
        Pz, x_next, duration = poincare(model, ctl, z, q1, T, hip_fallen, reg)
        if np.linalg.norm(Pz - z) < 1e-10:
            break
        z = z - np.linalg.solve(D - np.eye(z.size), Pz - z)
    Pz, x_next, duration = poincare(model, ctl, z, q1, T, hip_fallen, reg)
    eig = np.linalg.eigvals(D)
    eig = eig[np.argsort(-np.abs(eig))]
    return Stability(fixed_point=x_next, eigenvalues=eig, max_abs=float(np.abs(eig[0])),
                     step=step, residual=float(np.linalg.norm(Pz - z)), duration=duration,
                     lean=None if reg is None else float(z[10]),
                     sensitivity=gait_sensitivity(derivs))


def _full_step(model, ctl, w, T, hip_fallen, reg, floor):
    """The whole step map on w = (post-impact x (10,), and with the regulator δ_{k−1}, δ_k,
    e_{k−1}: the step blends its lean δ_k in from δ_{k−1}),
    the floor `floor` m over the stance foot's at the touchdown: (next w, (duration [s],
    length [m]: the swing ankle's x over the stance ankle at the touchdown))."""
    x = w[:10]
    if reg is not None:
        lean_from, lean, e_before = w[10:13]
    law = ctl if reg is None else control.leaned(ctl, lean, lean_from=lean_from)
    out = single_step(model, law, x, T, hip_fallen, floor)
    if out is None:
        raise RuntimeError("the analytic closed loop fell within one step")
    x_next, duration, x_pre = out
    indicators = np.array([duration, md.points(model, x_pre[:5])[_FOOT, 0]])
    if reg is None:
        return x_next, indicators
    e = regulator.error(ctl, reg.rate, regulator.start(ctl, x), x_pre[:5], duration)
    return np.concatenate([x_next, [lean, regulator.lean(reg, lean, e, e_before), e]]), indicators


def gait_sensitivity(derivs: StepDerivatives) -> dict:
    """The gait sensitivity norm (Hobbelen & Wisse, IEEE T-RO 2007) of the cycle: the 2-norm of
    the gait indicators' response g_k, over the disturbed step and every step after, to the floor
    at one touchdown raised by 1 m, linearised: g_0 = D, g_k = C A^(k−1) B (step_derivatives).
    Step duration [s/m], step length [m/m], and both."""
    g, v = [derivs.D], derivs.B
    for _ in range(SENSITIVITY_STEPS):
        g.append(derivs.C @ v)
        v = derivs.A @ v
        if np.linalg.norm(v) < 1e-9 * np.linalg.norm(derivs.B):
            break
    g = np.array(g)
    return {"duration": float(np.linalg.norm(g[:, 0])), "length": float(np.linalg.norm(g[:, 1])),
            "norm": float(np.linalg.norm(g)), "steps": len(g),
            "disturbance": "the floor's height at one touchdown [m]",
            "indicators": "step duration [s], step length [m]"}
