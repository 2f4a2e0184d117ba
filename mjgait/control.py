"""Computed torque on q2…q5 with the passive ankle, and the clocks that index the gait.

Partial feedback linearisation of the pinned model M q̈ + h = (0, τ), h = C q̇ + G (model.py):
    v  = q̈_ref + kd (q̇_ref − q̇) + kp (q_ref − q)           desired q̈2…q̈5
    q̈1 = −(M[0, 1:] v + h[0]) / M[0, 0]                       row 1, the zero dynamics (unactuated)
    τ  = M[1:, 0] q̈1 + M[1:, 1:] v + h[1:],  then clipped to ±τmax.
Clocks: `time` indexes the gait by the time since the heel strike; `phase` by the gait time τ(θ) at
which the gait's own θ equals θ(q), θ = the hip's horizontal position over the stance foot
(monotonic through a step); beyond the gait's ends both extrapolate it (Taylor, second order).
The pinned model does not hold for the few ms after touchdown while the contact absorbs the impact
(the computed torque then saturates): there `impact_torque` sends τ_ref plus a joint-wise PD.
Everything here works on one state, (5,) arrays, for the simulation loop; model.py is the batched
oracle it is tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mjgait import model as md
from mjgait.config import CLOCKS
from mjgait.gait import Gait

_HIP = md.POINTS.index("hip")


@dataclass(frozen=True)
class Gains:
    kp: float  # 1/s²
    kd: float  # 1/s
    tau_max: float  # N·m


@dataclass(frozen=True)
class Reference:
    """The gait on its uniform grid, for scalar look-ups: `table[i]` (6, 15) maps the interval
    weights (Hermite h00, h10, h01, h11; linear 1 − s, s) to (q, q̇, q̈) as gait.sample does."""

    h: float  # s, grid spacing
    T: float  # s, step duration
    table: np.ndarray  # (N − 1, 6, 15)
    tau: np.ndarray  # (N, 4) feedforward
    theta: np.ndarray  # (N,) the gait's phase θ(q(t)), increasing
    t: np.ndarray  # (N,)
    ends: np.ndarray  # (2, 3, 5) (q, q̇, q̈) at t = 0 and t = T
    rate: tuple[float, float]  # θ̇ at t = 0 and t = T [m/s]


@dataclass(frozen=True)
class Controller:
    gains: Gains
    clock: str  # one of config.CLOCKS
    ref: Reference
    A: np.ndarray  # (5, 5) θ = A q
    AT: np.ndarray  # (5, 5) Aᵀ
    B: np.ndarray  # (5, 5) model.B
    gw: np.ndarray  # (5,) g·w
    inertia: np.ndarray  # (5, 5) diag(I)
    hip_coef: tuple[float, ...]  # (5,) hip = Σ c_j e_j


def reference(model: md.Model, gait: Gait) -> Reference:
    """Tables of `gait` for `sample`; the gait must be on a uniform grid and θ must increase."""
    h = float(gait.t[1] - gait.t[0])
    if not np.allclose(np.diff(gait.t), h, rtol=1e-9, atol=0):
        raise ValueError("the gait is not on a uniform time grid")
    theta = phase(model, gait.q)
    if np.any(np.diff(theta) <= 0):
        raise ValueError("the gait's phase θ (hip over the stance foot) does not increase")
    n = len(gait.t) - 1
    table = np.zeros((n, 6, 15))
    for block, (x, dx) in enumerate(((gait.q, gait.dq), (gait.dq, gait.ddq))):
        cols = slice(5 * block, 5 * block + 5)
        table[:, 0, cols], table[:, 1, cols] = x[:-1], h * dx[:-1]
        table[:, 2, cols], table[:, 3, cols] = x[1:], h * dx[1:]
    table[:, 4, 10:], table[:, 5, 10:] = gait.ddq[:-1], gait.ddq[1:]
    ends = np.array([[gait.q[i], gait.dq[i], gait.ddq[i]] for i in (0, -1)])
    hip = model.point_coef[_HIP]
    rate = tuple(float(md.point_jacobian(hip, gait.q[i])[0] @ gait.dq[i]) for i in (0, -1))
    return Reference(h=h, T=gait.T, table=table, tau=gait.tau, theta=theta, t=gait.t, ends=ends,
                     rate=rate)


def controller(model: md.Model, gait: Gait, gains: Gains, clock: str) -> Controller:
    if clock not in CLOCKS:
        raise ValueError(f"clock {clock!r}: must be one of {list(CLOCKS)}")
    if np.any(model.point_coef[_HIP, 2:] != 0):
        raise ValueError("gait_time assumes the hip is on links 1 and 2 (model.py's header)")
    return Controller(gains=gains, clock=clock, ref=reference(model, gait), A=md.A.copy(),
                      AT=md.A.T.copy(), B=model.B, gw=model.gravity * model.w,
                      inertia=np.diag(model.inertia),
                      hip_coef=tuple(float(c) for c in model.point_coef[_HIP]))


def phase(model: md.Model, q: np.ndarray) -> np.ndarray:
    """θ(q) = x of the hip over the stance foot [m], (...)."""
    return md.points(model, q)[..., _HIP, 0]


def sample(ref: Reference, tau: float) -> np.ndarray:
    """(q, q̇, q̈) of the gait at time tau, stacked (15,): gait.sample inside [0, T], the
    second-order Taylor expansion at the nearer end outside it."""
    if tau < 0.0 or tau > ref.T:  # beyond the gait: its Taylor expansion at the nearer end
        q, dq, ddq = ref.ends[int(tau > 0.0)]
        d = tau if tau < 0.0 else tau - ref.T
        return np.concatenate([q + d * dq + 0.5 * d * d * ddq, dq + d * ddq, ddq])
    x = tau / ref.h
    i = min(int(x), len(ref.table) - 1)
    s = x - i
    s2 = s * s
    s3 = s2 * s
    w = np.array([2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, 3 * s2 - 2 * s3, s3 - s2, 1 - s, s])
    return w @ ref.table[i]


def feedforward(ref: Reference, tau: float) -> np.ndarray:
    """The gait's τ1…τ4 at time tau (clipped to [0, T]), linear between samples (4,)."""
    x = min(max(tau, 0.0), ref.T) / ref.h
    i = min(int(x), len(ref.tau) - 2)
    s = x - i
    return (1 - s) * ref.tau[i] + s * ref.tau[i + 1]


def gait_time(ctl: Controller, q: np.ndarray, elapsed: float) -> float:
    """The clock: time since the heel strike, or τ(θ(q)) by inverting the gait's θ(t)."""
    if ctl.clock == "time":
        return elapsed
    c = ctl.hip_coef  # the hip is on links 1 and 2 only: θ1 = q1, θ2 = q1 − q2
    theta = c[0] * math.sin(q[0]) + c[1] * math.sin(q[0] - q[1])
    ref = ctl.ref
    if theta < ref.theta[0]:
        return (theta - ref.theta[0]) / ref.rate[0]
    if theta > ref.theta[-1]:
        return ref.T + (theta - ref.theta[-1]) / ref.rate[1]
    return float(np.interp(theta, ref.theta, ref.t))


def dynamics(ctl: Controller, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M(q) and h = C q̇ + G of one state, as model.mass_matrix and model.bias (header formulas)."""
    A, AT = ctl.A, ctl.AT
    th, dth = A @ q, A @ dq
    diff = np.subtract.outer(th, th)
    M = AT @ (ctl.B * np.cos(diff) + ctl.inertia) @ A
    h = AT @ ((ctl.B * np.sin(diff)) @ (dth * dth) - ctl.gw * np.sin(th))
    return M, h


def computed_torque(ctl: Controller, q: np.ndarray, dq: np.ndarray,
                    ref: np.ndarray) -> np.ndarray:
    """Unsaturated τ1…τ4 (4,) for reference ref = (q, q̇, q̈) stacked (15,): the PFL above."""
    g = ctl.gains
    v = ref[11:] + g.kd * (ref[6:10] - dq[1:]) + g.kp * (ref[1:5] - q[1:])
    M, h = dynamics(ctl, q, dq)
    ddq1 = -(M[0, 1:] @ v + h[0]) / M[0, 0]
    return M[1:, 0] * ddq1 + M[1:, 1:] @ v + h[1:]


def impact_torque(ctl: Controller, q: np.ndarray, dq: np.ndarray, tau_g: float,
                  ref: np.ndarray) -> np.ndarray:
    """During the heel strike: τ_ref + diag(M)[1:] (kp e + kd ė), joint by joint (4,). The pinned
    model does not hold while the contact is still absorbing the impact; its inertia only sets
    the scale of the gains."""
    g = ctl.gains
    M, _ = dynamics(ctl, q, dq)
    pd = g.kd * (ref[6:10] - dq[1:]) + g.kp * (ref[1:5] - q[1:])
    return feedforward(ctl.ref, tau_g) + np.diag(M)[1:] * pd


def command(ctl: Controller, q: np.ndarray, dq: np.ndarray, elapsed: float,
            impact: bool) -> tuple[np.ndarray, bool, np.ndarray]:
    """(τ applied (4,), saturated?, reference (15,)) for the state (q, q̇) `elapsed` s after the
    heel strike: computed torque, or `impact_torque` while the impact lasts; clipped to ±τmax."""
    tau_g = gait_time(ctl, q, elapsed)
    ref = sample(ctl.ref, tau_g)
    tau = impact_torque(ctl, q, dq, tau_g, ref) if impact else computed_torque(ctl, q, dq, ref)
    limit = ctl.gains.tau_max
    saturated = bool(np.abs(tau).max() > limit)
    if saturated:
        tau = np.clip(tau, -limit, limit)
    return tau, saturated, ref
