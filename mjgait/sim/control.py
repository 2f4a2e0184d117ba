"""The walking controller: virtual constraints in a phase variable, with a post-impact correction.

Outputs (Westervelt, Grizzle et al. 2003; Westervelt et al. 2007, ch. 5): the actuated joints q_a =
q2…q5 follow the gait as functions of a phase s,
    y = q_a − h(s) − h_c(s),      ẏ = q̇_a − (h'(s) + h_c'(s)) ṡ,
with h(s) the gait's q_a at the gait time where the gait's own phase is s, and the phase
  `phase`  s = θ, the hip's x over the stance foot [m] (monotonic through a step), or
  `time`   s = the time since the heel strike [s] (h is then the gait in time, ṡ = 1).
The torques enforce ÿ = −kp y − kd ẏ on the pinned model M q̈ + C q̇ + G = (0, τ) (model.py):
    q̈_a = v + (h'' + h_c'') ṡ² + (h' + h_c') (J_s q̈ + J̇_s q̇),   v = −kp y − kd ẏ,
    q̈1 = −(M[0, 1:] q̈_a + (C q̇ + G)_1) / M[0, 0]                (row 1: the passive ankle),
a linear system in q̈_a that is a rank-one update of the identity (Sherman–Morrison); then
τ = M[1:, 0] q̈1 + M[1:, 1:] q̈_a + (C q̇ + G)[1:], clipped to ±τmax. On y = 0 the closed loop is the
gait's hybrid zero dynamics: any speed along the designed path, the designed step length exactly.

Post-impact correction (Morris & Grizzle 2009, hybrid invariance): a heel strike leaves y ≠ 0. At the
post-impact section, h_c is set to the cubic in s that starts at (y, dy/ds) and vanishes with its
slope at s1 (the gait's phase at `correction_until` of the step), so no feedback transient follows
the impact. While the soft contact is still absorbing the impact (touchdown → section) the pinned
model does not hold: h_c is re-set at every physics step, so the controller feeds back no error
the impulse creates (the impact-invariant idea of Yang & Posa) and sends the zero dynamics'
torque of the new stance.

Everything here works on one state, (5,) arrays, for the simulation loop; model.py is the batched
oracle it is tested against.
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass

import numpy as np

from mjgait.physics import model as md
from mjgait.config import CLOCKS
from mjgait.design.gait import Gait

_HIP = md.POINTS.index("hip")


@dataclass(frozen=True)
class Gains:
    kp: float  # 1/s²
    kd: float  # 1/s
    tau_max: float  # N·m
    correction_until: float  # fraction of the step by which the post-impact correction is gone


@dataclass(frozen=True)
class Reference:
    """The gait as functions of the phase s, tabulated on the gait's samples: `table[i]` (4, 10)
    maps the interval's Hermite weights (h00, h10, h01, h11 on Δs) to (h, h') (10,) of all five
    joints; `linear` (N, 6) holds h'' and the gait's ṡ, interpolated linearly."""

    s: list  # (N,) the gait's phase at its samples, increasing (a list, for bisect)
    table: np.ndarray  # (N − 1, 4, 10)
    linear: np.ndarray  # (N, 6): h'' (5), ṡ
    t: np.ndarray  # (N,) gait time

    @property
    def rate(self) -> np.ndarray:
        """ṡ of the gait at its samples."""
        return self.linear[:, 5]


@dataclass(frozen=True)
class Controller:
    gains: Gains
    clock: str  # one of config.CLOCKS
    ref: Reference
    T: float  # s, the gait's step duration
    s_until: float  # the phase at which the post-impact correction has vanished
    A: np.ndarray  # (5, 5) θ = A q
    AT: np.ndarray  # (5, 5) Aᵀ
    B: np.ndarray  # (5, 5) model.B
    gw: np.ndarray  # (5,) g·w
    inertia: np.ndarray  # (5, 5) diag(I)
    rw: np.ndarray  # (5,) r·w, the rolling foot's (model.py)
    mr2: float  # m r²
    hip_coef: tuple[float, float]  # the hip = c1 e1 + c2 e2


@dataclass(frozen=True)
class Correction:
    """h_c(s): the cubic from (y0, dy0 = dy/ds) at s0 to (0, 0) at s1; zero beyond s1."""

    s0: float
    s1: float
    y0: np.ndarray  # (4,)
    dy0: np.ndarray  # (4,)


NO_CORRECTION = Correction(0.0, 0.0, np.zeros(4), np.zeros(4))


def _phase_of(hip_coef, q, dq) -> tuple[float, float, float, float, float]:
    """(s, ṡ, ∂s/∂q1, ∂s/∂q2, J̇_s q̇) of the phase s = θ = c1 sin θ1 + c2 sin θ2."""
    c1, c2 = hip_coef
    t1, t2 = q[0], q[0] - q[1]
    w1, w2 = dq[0], dq[0] - dq[1]
    s1, k1, s2, k2 = math.sin(t1), math.cos(t1), math.sin(t2), math.cos(t2)
    j1, j2 = c1 * k1 + c2 * k2, -c2 * k2
    return (c1 * s1 + c2 * s2, j1 * dq[0] + j2 * dq[1], j1, j2,
            -(c1 * s1 * w1 * w1 + c2 * s2 * w2 * w2))


def hip_x(ctl: "Controller", q: np.ndarray) -> float:
    """θ = x of the hip over the stance foot [m] of one state (the phase clock's s)."""
    c1, c2 = ctl.hip_coef
    return c1 * math.sin(q[0]) + c2 * math.sin(q[0] - q[1])


def phase(model: md.Model, q: np.ndarray) -> np.ndarray:
    """θ(q) = x of the hip over the stance foot [m], (...)."""
    return md.points(model, q)[..., _HIP, 0]


def _gait_phase(model: md.Model, gait: Gait, clock: str):
    """(s, ṡ, s̈) of the gait at its samples."""
    if clock == "time":
        return gait.t, np.ones_like(gait.t), np.zeros_like(gait.t)
    J = md.point_jacobian(model.point_coef[_HIP], gait.q)[:, 0]  # (N, 5)
    th, dth = md.theta(gait.q), md.theta(gait.dq)
    c = model.point_coef[_HIP]
    ds = np.einsum("nj,nj->n", J, gait.dq)
    dds = np.einsum("nj,nj->n", J, gait.ddq) - (c * np.sin(th) * dth**2).sum(axis=1)
    return phase(model, gait.q), ds, dds


def reference(model: md.Model, gait: Gait, clock: str) -> Reference:
    """The gait's h(s), h'(s) = q̇/ṡ and h''(s) = (q̈ − h' s̈)/ṡ² at its samples."""
    s, ds, dds = _gait_phase(model, gait, clock)
    if np.any(np.diff(s) <= 0) or np.any(ds <= 0):
        what = "θ (hip over the stance foot)" if clock == "phase" else "time"
        raise ValueError(f"the gait's phase {what} does not increase through the step")
    h1 = gait.dq / ds[:, None]
    h2 = (gait.ddq - h1 * dds[:, None]) / ds[:, None] ** 2
    L = np.diff(s)[:, None]
    table = np.zeros((len(s) - 1, 4, 10))
    table[:, 0, :5], table[:, 1, :5] = gait.q[:-1], L * h1[:-1]
    table[:, 2, :5], table[:, 3, :5] = gait.q[1:], L * h1[1:]
    table[:, 0, 5:], table[:, 1, 5:] = h1[:-1], L * h2[:-1]
    table[:, 2, 5:], table[:, 3, 5:] = h1[1:], L * h2[1:]
    return Reference(s=s.tolist(), table=table, linear=np.column_stack([h2, ds]), t=gait.t)


def controller(model: md.Model, gait: Gait, gains: Gains, clock: str) -> Controller:
    if clock not in CLOCKS:
        raise ValueError(f"clock {clock!r}: must be one of {list(CLOCKS)}")
    if np.any(model.point_coef[_HIP, 2:] != 0):
        raise ValueError("the phase assumes the hip is on links 1 and 2 (model.py's header)")
    ref = reference(model, gait, clock)
    return Controller(gains=gains, clock=clock, ref=ref, T=gait.T,
                      s_until=float(np.interp(gains.correction_until * gait.T, ref.t, ref.s)),
                      A=md.A.copy(), AT=md.A.T.copy(), B=model.B, gw=model.gravity * model.w,
                      inertia=np.diag(model.inertia), rw=model.foot_radius * model.w,
                      mr2=model.total_mass * model.foot_radius**2,
                      hip_coef=(float(model.point_coef[_HIP, 0]), float(model.point_coef[_HIP, 1])))


def outputs(ref: Reference, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(h, h', h'') (5,) each of all five joints and the gait's ṡ at phase s: Hermite inside the
    gait, the second-order Taylor expansion in s at the nearer end outside it (ṡ held)."""
    if s <= ref.s[0] or s >= ref.s[-1]:
        end = 0 if s <= ref.s[0] else -1
        row = ref.table[end, 0 if end == 0 else 2]
        h, h1, (h2, rate) = row[:5], row[5:], (ref.linear[end, :5], ref.linear[end, 5])
        d = s - ref.s[end]
        return h + d * h1 + 0.5 * d * d * h2, h1 + d * h2, h2, rate
    i = bisect.bisect_right(ref.s, s) - 1
    u = (s - ref.s[i]) / (ref.s[i + 1] - ref.s[i])
    u2 = u * u
    u3 = u2 * u
    w = np.array([2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, 3 * u2 - 2 * u3, u3 - u2])
    hh = w @ ref.table[i]
    lin = (1 - u) * ref.linear[i] + u * ref.linear[i + 1]
    return hh[:5], hh[5:], lin[:5], float(lin[5])


def gait_time(ref: Reference, s: float) -> float:
    """The gait time at which the gait's phase is s (linear in s beyond the ends)."""
    if s <= ref.s[0]:
        return ref.t[0] + (s - ref.s[0]) / ref.rate[0]
    if s >= ref.s[-1]:
        return ref.t[-1] + (s - ref.s[-1]) / ref.rate[-1]
    return float(np.interp(s, ref.s, ref.t))


def correction_terms(c: Correction, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h_c, h_c', h_c'') at s (4,) each."""
    L = c.s1 - c.s0
    if L <= 0 or s >= c.s1:
        z = np.zeros(4)
        return z, z, z
    if s < c.s0:  # before the section (the phase fell back): the tangent line
        return c.y0 + c.dy0 * (s - c.s0), c.dy0, np.zeros(4)
    u = (s - c.s0) / L
    u2 = u * u
    hc = (2 * u2 * u - 3 * u2 + 1) * c.y0 + (u2 * u - 2 * u2 + u) * L * c.dy0
    hc1 = ((6 * u2 - 6 * u) * c.y0 + (3 * u2 - 4 * u + 1) * L * c.dy0) / L
    hc2 = ((12 * u - 6) * c.y0 + (6 * u - 4) * L * c.dy0) / (L * L)
    return hc, hc1, hc2


def phase_state(ctl: Controller, q: np.ndarray, dq: np.ndarray, elapsed: float):
    """(s, ṡ, ∂s/∂q1, ∂s/∂q2, J̇_s q̇) of the controller's phase."""
    if ctl.clock == "time":
        return elapsed, 1.0, 0.0, 0.0, 0.0
    return _phase_of(ctl.hip_coef, q, dq)


def correction(ctl: Controller, q: np.ndarray, dq: np.ndarray, elapsed: float) -> Correction:
    """The correction that makes y = 0 and ẏ = 0 at the state (q, q̇)."""
    s, ds = phase_state(ctl, q, dq, elapsed)[:2]
    h, h1 = outputs(ctl.ref, s)[:2]
    ds = max(ds, 1e-6 * ctl.ref.rate[0])  # a walker that stopped is caught by the fall checks
    return Correction(s0=s, s1=max(ctl.s_until, s), y0=q[1:] - h[1:], dy0=dq[1:] / ds - h1[1:])


def dynamics(ctl: Controller, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M(q) and h = C q̇ + G of one state, as model.mass_matrix and model.bias (header formulas)."""
    A, AT = ctl.A, ctl.AT
    th, dth = A @ q, A @ dq
    diff = np.subtract.outer(th, th)
    M = AT @ (ctl.B * np.cos(diff) + ctl.inertia) @ A
    h = AT @ ((ctl.B * np.sin(diff)) @ (dth * dth) - ctl.gw * np.sin(th))
    roll = (ctl.rw * np.cos(th)) @ A  # r c_w
    M[0] += roll
    M[:, 0] += roll
    M[0, 0] += ctl.mr2
    h[0] -= ctl.rw @ (np.sin(th) * dth * dth)
    return M, h


@dataclass(frozen=True)
class Command:
    tau: np.ndarray  # (4,) applied, after saturation [N·m]
    saturated: bool
    q_ref: np.ndarray  # (5,) the gait at the phase (uncorrected)
    dq_ref: np.ndarray  # (5,) the gait's own rates there


def command(ctl: Controller, q: np.ndarray, dq: np.ndarray, elapsed: float,
            corr: Correction) -> Command:
    """The torques for the state (q, q̇) `elapsed` s after the heel strike, outputs corrected by
    `corr`: the law of the module docstring."""
    g = ctl.gains
    s, ds, j1, j2, djs = phase_state(ctl, q, dq, elapsed)
    h, h1, h2, rate = outputs(ctl.ref, s)
    hc, hc1, hc2 = correction_terms(corr, s)
    p, p1 = h[1:] + hc, h1[1:] + hc1
    v = -g.kp * (q[1:] - p) - g.kd * (dq[1:] - p1 * ds)
    M, b = dynamics(ctl, q, dq)
    m0 = M[0, 1:] / M[0, 0]
    w = v + (h2[1:] + hc2) * (ds * ds) + p1 * (djs - j1 * b[0] / M[0, 0])
    k = -j1 * m0  # J_s q̈ = kᵀ q̈_a + const, with q̈1 from row 1
    k[0] += j2
    ddqa = w + p1 * ((k @ w) / (1.0 - k @ p1))
    ddq1 = -(m0 @ ddqa + b[0] / M[0, 0])
    tau = M[1:, 0] * ddq1 + M[1:, 1:] @ ddqa + b[1:]
    limit = g.tau_max
    saturated = bool(np.abs(tau).max() > limit)
    if saturated:
        tau = np.clip(tau, -limit, limit)
    return Command(tau=tau, saturated=saturated, q_ref=h, dq_ref=h1 * rate)
