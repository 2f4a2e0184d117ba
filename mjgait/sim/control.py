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
τ = M[1:, 0] q̈1 + M[1:, 1:] q̈_a + (C q̇ + G)[1:] + τ_f, clipped to ±τmax: M with the rotors'
armature and τ_f the joints' friction (model.py), compensated.

Friction guard (`Gains.friction_guard` f; 0: off): q̈ is affine in what the law adds to the gait's
own output acceleration, w = w_gait + α w_x (w_x = v + h_c'' ṡ², the feedback and the
correction), and so is the stance foot's reaction the model predicts, F = m p̈_com + (0, m g)
(model.ground_reaction, `law_ground_reaction`). The law takes the largest α ∈ [0, 1] that keeps
|F_x| ≤ f μ F_z and F_z ≥ min_load, or α = 0 where no α does (the gait's own acceleration
alone): the stance foot is kept in its cone by giving up tracking for as long as tracking would
slide it, rather than by a gain chosen on one robot's walk. On the designed orbit, whose
reaction the optimiser holds within μ (1 − friction_margin) < f μ, α = 1 and the law is
unchanged. The amplifier then gives what the
motor's torque–speed line allows at the joint's speed (`law_amplifier`). On y = 0 the closed loop is the
gait's hybrid zero dynamics: any speed along the designed path, the designed step length exactly.

Post-impact correction (Morris & Grizzle 2009, hybrid invariance): a heel strike leaves y ≠ 0. At the
post-impact section, h_c is set to the cubic in s that starts at (y, dy/ds) and vanishes with its
slope at s1 (the gait's phase at `correction_until` of the step), so no feedback transient follows
the impact. While the soft contact is still absorbing the impact (touchdown → section) the pinned
model does not hold: h_c is re-set at every physics step, so the controller feeds back no error
the impulse creates (the impact-invariant idea of Yang & Posa) and sends the zero dynamics'
torque of the new stance.

The law is compiled (numba, nopython, cached on disk, the cache kept fresh by compiled.py):
`law_*` functions on one state and a `Law`, the controller's constants as a tuple of arrays, so
that the compiled walk (engine.py) and the compiled Poincaré map (stability.py) call it at C
speed. The Python functions below (outputs,
correction, dynamics, command, …) are those same functions on one state, for the tests and callers;
model.py is the batched oracle they are tested against.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mjgait.physics import model as md
from mjgait.config import CLOCKS
from mjgait.design.gait import Gait
from mjgait.sim import reach as rc
from mjgait.sim.compiled import jit

_HIP = md.POINTS.index("hip")
_COULOMB_SPEED = md.COULOMB_SPEED  # a compile-time constant of the law


@dataclass(frozen=True)
class Gains:
    kp: float  # 1/s²
    kd: float  # 1/s
    tau_max: float  # N·m
    correction_until: float  # fraction of the step by which the post-impact correction is gone
    friction_guard: float = 0.0  # f: the predicted stance reaction kept within f μ (0: off)
    mu: float = 0.0  # the design's floor friction μ
    min_load: float = 0.0  # N: the predicted stance reaction's F_z kept at least this


@dataclass(frozen=True)
class Reference:
    """The gait as functions of the phase s, tabulated on the gait's samples: `table[i]` (4, 10)
    maps the interval's Hermite weights (h00, h10, h01, h11 on Δs) to (h, h') (10,) of all five
    joints; `linear` (N, 6) holds h'' and the gait's ṡ, interpolated linearly."""

    s: np.ndarray  # (N,) the gait's phase at its samples, increasing
    table: np.ndarray  # (N − 1, 4, 10)
    linear: np.ndarray  # (N, 6): h'' (5), ṡ
    t: np.ndarray  # (N,) gait time

    @property
    def rate(self) -> np.ndarray:
        """ṡ of the gait at its samples."""
        return self.linear[:, 5]


class Law(NamedTuple):
    """What the compiled law reads: the reference's tables, the model's constants (dynamics'
    formulas) and `par` = (kp, kd, τmax, s_until, c1, c2, m r², 1 for the time clock else 0,
    the trunk's lean δ [rad], the guard's cone f μ (0: off), its least F_z [N], m g [N],
    m r [kg·m], the swing leg's rotation φ [rad] and the phases s_a, s_b it blends in between
    (s_a = ∞: no placement; placement.py), and the recovery step's lift of the swing leg
    (Δq4, Δq5) [rad] at its peak, and the phases s_0, s_m, s_e it rises from, peaks at and is
    gone by (lift.py))."""

    s: np.ndarray  # (N,)
    table: np.ndarray  # (N − 1, 4, 10)
    linear: np.ndarray  # (N, 6)
    A: np.ndarray  # (5, 5) θ = A q
    B: np.ndarray  # (5, 5) model.B
    gw: np.ndarray  # (5,) g·w
    inertia: np.ndarray  # (5,) I
    rw: np.ndarray  # (5,) r·w, the rolling foot's (model.py)
    w: np.ndarray  # (5,) w, m times the centre of mass (model.py)
    par: np.ndarray  # (22,)
    drive: np.ndarray  # (4, 5) the model's armature, viscous, coulomb, no_load_speed (model.drives)


(KP, KD, TAU_MAX, S_UNTIL, C1, C2, MR2, TIME_CLOCK, LEAN, CONE, LOAD, MG, MR, PLACE, PLACE_FROM,
 S_END, LIFT4, LIFT5, LIFT_FROM, LIFT_PEAK, LIFT_TO, LEAN_FROM) = range(22)  # Law.par


@dataclass(frozen=True)
class Controller:
    gains: Gains
    clock: str  # one of config.CLOCKS
    ref: Reference
    T: float  # s, the gait's step duration
    law: Law


@dataclass(frozen=True)
class Correction:
    """h_c(s): the cubic from (y0, dy0 = dy/ds) at s0 to (0, 0) at s1; zero beyond s1."""

    s0: float
    s1: float
    y0: np.ndarray  # (4,)
    dy0: np.ndarray  # (4,)

    def array(self) -> np.ndarray:
        """(s0, s1, y0, dy0) (10,): the compiled law's form."""
        return np.concatenate([[self.s0, self.s1], self.y0, self.dy0])

    @classmethod
    def of(cls, c: np.ndarray) -> "Correction":
        return cls(float(c[0]), float(c[1]), c[2:6].copy(), c[6:10].copy())


NO_CORRECTION = Correction(0.0, 0.0, np.zeros(4), np.zeros(4))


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


def reference(model: md.Model, gait: Gait, clock: str, past: rc.Reach | None = None) -> Reference:
    """The gait's h(s), h'(s) = q̇/ṡ and h''(s) = (q̈ − h' s̈)/ṡ² at its samples; then, given
    `past`, the reach past its touchdown (reach.py; in θ, mapped to the clock's s with ṡ held)."""
    s, ds, dds = _gait_phase(model, gait, clock)
    if np.any(np.diff(s) <= 0) or np.any(ds <= 0):
        what = "θ (hip over the stance foot)" if clock == "phase" else "time"
        raise ValueError(f"the gait's phase {what} does not increase through the step")
    q = gait.q
    h1 = gait.dq / ds[:, None]
    h2 = (gait.ddq - h1 * dds[:, None]) / ds[:, None] ** 2
    t = gait.t
    if past is not None:
        rate = float(md.point_jacobian(model.point_coef[_HIP], q[-1])[0] @ gait.dq[-1])  # θ̇(T)
        in_theta = (h1[-1], h2[-1]) if clock == "phase" else (gait.dq[-1] / rate,
                                                               gait.ddq[-1] / rate**2)
        D, Q, Q1, Q2 = rc.tail(model, past, q[-1], *in_theta)
        scale = 1.0 if clock == "phase" else rate  # ds/dθ
        t = np.concatenate([t, gait.T + D / rate])
        s = np.concatenate([s, s[-1] + D / scale])
        q = np.concatenate([q, Q])
        h1 = np.concatenate([h1, Q1 * scale])
        h2 = np.concatenate([h2, Q2 * scale**2])
        ds = np.concatenate([ds, np.full(len(D), ds[-1])])
    L = np.diff(s)[:, None]
    table = np.zeros((len(s) - 1, 4, 10))
    table[:, 0, :5], table[:, 1, :5] = q[:-1], L * h1[:-1]
    table[:, 2, :5], table[:, 3, :5] = q[1:], L * h1[1:]
    table[:, 0, 5:], table[:, 1, 5:] = h1[:-1], L * h2[:-1]
    table[:, 2, 5:], table[:, 3, 5:] = h1[1:], L * h2[1:]
    return Reference(s=np.ascontiguousarray(s, dtype=float), table=table,
                     linear=np.column_stack([h2, ds]), t=t)


def controller(model: md.Model, gait: Gait, gains: Gains, clock: str,
               past: rc.Reach | None = None, place_at: float = 0.0) -> Controller:
    """The controller of the gait; past its touchdown the reference is the reach `past`
    (reach.py), or None: the Taylor extension of law_outputs. `place_at` (0: never): the
    fraction of the step at whose phase the walk loop asks where to place the swing foot
    (placement.py); the rotation then blends in up to the gait's end."""
    if clock not in CLOCKS:
        raise ValueError(f"clock {clock!r}: must be one of {list(CLOCKS)}")
    if np.any(model.point_coef[_HIP, 2:] != 0):
        raise ValueError("the phase assumes the hip is on links 1 and 2 (model.py's header)")
    ref = reference(model, gait, clock, past)
    s_until = phase_at(ref, gait.T, gains.correction_until)
    c1, c2 = float(model.point_coef[_HIP, 0]), float(model.point_coef[_HIP, 1])
    par = np.array([gains.kp, gains.kd, gains.tau_max, s_until, c1, c2,
                    model.total_mass * model.foot_radius**2, float(clock == "time"), 0.0,
                    gains.friction_guard * gains.mu, gains.min_load,
                    model.total_mass * model.gravity, model.total_mass * model.foot_radius,
                    0.0, phase_at(ref, gait.T, place_at) if place_at else np.inf,
                    phase_at(ref, gait.T, 1.0), 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    law = Law(s=ref.s, table=ref.table, linear=np.ascontiguousarray(ref.linear),
              A=np.ascontiguousarray(md.A, dtype=float), B=np.ascontiguousarray(model.B),
              gw=model.gravity * model.w, inertia=np.ascontiguousarray(model.inertia, dtype=float),
              rw=model.foot_radius * model.w, w=np.ascontiguousarray(model.w, dtype=float),
              par=par, drive=drives(model))
    return Controller(gains=gains, clock=clock, ref=ref, T=gait.T, law=law)


def drives(model: md.Model) -> np.ndarray:
    """The model's drives as the compiled law reads them (Law.drive; model.drives' rows)."""
    return np.ascontiguousarray(np.stack([model.armature, model.viscous, model.coulomb,
                                          model.no_load_speed]), dtype=float)


def leaned(ctl: Controller, lean: float, s_until: float | None = None,
           lean_from: float | None = None) -> Controller:
    """ctl with the trunk leaned back by δ = `lean` rad: q3 + δ, q4 − δ, so θ3 − δ and the legs
    unchanged; blended in over the step from δ0 = `lean_from` (None: δ held from the start),
    δ0 + (δ − δ0) b(s) from the gait's start to its end (law_outputs); and, given, the
    post-impact correction gone by the phase s_until (the step-to-step controller's
    parameters, regulator.py)."""
    par = ctl.law.par.copy()
    par[LEAN] = lean
    par[LEAN_FROM] = lean if lean_from is None else lean_from
    if s_until is not None:
        par[S_UNTIL] = s_until
    return dataclasses.replace(ctl, law=ctl.law._replace(par=par))


def placed(ctl: Controller, rotation: float) -> Controller:
    """ctl with the swing leg rotated forward about the hip by φ = `rotation` rad from the phase
    s_a on, q4 + φ b(s) (θ4 and θ5 − φ b: a leg's angle is that of its foot→hip vector; the
    stance leg and the trunk unchanged; law_outputs)."""
    par = ctl.law.par.copy()
    par[PLACE] = rotation
    return dataclasses.replace(ctl, law=ctl.law._replace(par=par))


def lifted(ctl: Controller, dq4: float, dq5: float, s0: float, sm: float,
           se: float) -> Controller:
    """ctl with the swing leg lifted, (q4, q5) + (Δq4, Δq5) β(s), β rising from 0 at s0 to 1 at
    sm and back to 0 at se, each half the quintic b of law_outputs (the recovery step's,
    lift.py)."""
    par = ctl.law.par.copy()
    par[LIFT4:LIFT_TO + 1] = dq4, dq5, s0, sm, se
    return dataclasses.replace(ctl, law=ctl.law._replace(par=par))


def phase_at(ref: Reference, T: float, fraction: float) -> float:
    """The gait's phase at `fraction` of its step duration T."""
    return float(np.interp(fraction * T, ref.t, ref.s))


# --- the compiled law on one state ----------------------------------------------------------

@jit
def law_phase(law, q, dq, elapsed):
    """(s, ṡ, ∂s/∂q1, ∂s/∂q2, J̇_s q̇) of the phase: the time since the heel strike, or
    s = θ = c1 sin θ1 + c2 sin θ2."""
    if law.par[TIME_CLOCK]:
        return elapsed, 1.0, 0.0, 0.0, 0.0
    c1, c2 = law.par[C1], law.par[C2]
    t1, t2 = q[0], q[0] - q[1]
    w1, w2 = dq[0], dq[0] - dq[1]
    s1, k1, s2, k2 = np.sin(t1), np.cos(t1), np.sin(t2), np.cos(t2)
    j1, j2 = c1 * k1 + c2 * k2, -c2 * k2
    return (c1 * s1 + c2 * s2, j1 * dq[0] + j2 * dq[1], j1, j2,
            -(c1 * s1 * w1 * w1 + c2 * s2 * w2 * w2))


@jit
def law_hip_x(law, q):
    """θ = x of the hip over the stance foot [m] (the phase clock's s)."""
    return law.par[C1] * np.sin(q[0]) + law.par[C2] * np.sin(q[0] - q[1])


@jit
def law_outputs(law, s, out):
    """out (16,) = (h, h', h'') (5 each) and the gait's ṡ at phase s: Hermite inside the gait,
    the second-order Taylor expansion in s at the nearer end outside it (ṡ held); h of q3 and q4
    shifted by ± the lean, blended from the step's start to its end, δ0 + (δ − δ0) b(s); q4 by
    + φ b(s), the swing leg's rotation blended in from s_a to the end (b, law_blend: b′ and b″
    vanish at both ends, so no step in the torques where a blend starts or ends); q4 and q5 by
    + (Δq4, Δq5) β(s), the recovery step's lift (`lifted`)."""
    _gait_outputs(law, s, out)
    end = law.par[S_END]
    d0, dd = law.par[LEAN_FROM], law.par[LEAN] - law.par[LEAN_FROM]
    if dd == 0.0:  # the lean held
        out[2] += d0
        out[3] -= d0
    else:  # a new lean, blended in over the step
        b, d1, d2 = law_blend(law.s[0], end, s)
        for j, sign in ((2, 1.0), (3, -1.0)):
            out[j] += sign * (d0 + dd * b)
            out[5 + j] += sign * dd * d1
            out[10 + j] += sign * dd * d2
    phi = law.par[PLACE]
    if phi != 0.0:
        b, d1, d2 = law_blend(law.par[PLACE_FROM], end, s)
        out[3] += phi * b
        out[8] += phi * d1
        out[13] += phi * d2
    a, m, e = law.par[LIFT_FROM], law.par[LIFT_PEAK], law.par[LIFT_TO]
    if a < s < e:
        beta, d1, d2 = law_lift_bump(a, m, e, s)
        for j, k in ((3, LIFT4), (4, LIFT5)):
            out[j] += law.par[k] * beta
            out[5 + j] += law.par[k] * d1
            out[10 + j] += law.par[k] * d2


@jit
def law_blend(a, b, s):
    """(b, b′, b″) at s of the quintic b = 10u³ − 15u⁴ + 6u⁵, u = (s − a) / (b − a) clipped to
    [0, 1]: 0 before a, 1 after b."""
    if s <= a:
        return 0.0, 0.0, 0.0
    if s >= b:
        return 1.0, 0.0, 0.0
    L = b - a
    u = (s - a) / L
    v = 1.0 - u
    return (u * u * u * (10.0 - 15.0 * u + 6.0 * u * u), 30.0 * u * u * v * v / L,
            60.0 * u * v * (v - u) / (L * L))


@jit
def law_lift_bump(a, m, b, s):
    """(β, β', β'') of the lift at s: law_blend up from a to m, down from m to b, zero outside
    (a, b)."""
    if not a < s < b:
        return 0.0, 0.0, 0.0
    if s < m:
        return law_blend(a, m, s)
    up, d1, d2 = law_blend(m, b, s)
    return 1.0 - up, -d1, -d2


@jit
def _gait_outputs(law, s, out):
    S = law.s
    n = S.shape[0]
    if s <= S[0] or s >= S[n - 1]:
        end, col = (0, 0) if s <= S[0] else (n - 1, 2)
        row = law.table[0 if end == 0 else n - 2, col]
        d = s - S[end]
        for j in range(5):
            h2 = law.linear[end, j]
            out[j] = row[j] + d * row[5 + j] + 0.5 * d * d * h2
            out[5 + j] = row[5 + j] + d * h2
            out[10 + j] = h2
        out[15] = law.linear[end, 5]
        return
    i = np.searchsorted(S, s, side="right") - 1
    u = (s - S[i]) / (S[i + 1] - S[i])
    u2 = u * u
    u3 = u2 * u
    w0, w1, w2, w3 = 2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, 3 * u2 - 2 * u3, u3 - u2
    tab = law.table[i]
    for j in range(10):
        out[j] = w0 * tab[0, j] + w1 * tab[1, j] + w2 * tab[2, j] + w3 * tab[3, j]
    for j in range(6):
        out[10 + j] = (1 - u) * law.linear[i, j] + u * law.linear[i + 1, j]


@jit
def law_correction_terms(c, s, out):
    """out (12,) = (h_c, h_c', h_c'') (4 each) at s of the correction c = (s0, s1, y0, dy0)."""
    s0, s1 = c[0], c[1]
    L = s1 - s0
    out[:] = 0.0
    if L <= 0 or s >= s1:
        return
    if s < s0:  # before the section (the phase fell back): the tangent line
        for j in range(4):
            out[j] = c[2 + j] + c[6 + j] * (s - s0)
            out[4 + j] = c[6 + j]
        return
    u = (s - s0) / L
    u2 = u * u
    for j in range(4):
        y0, dy0 = c[2 + j], L * c[6 + j]
        out[j] = (2 * u2 * u - 3 * u2 + 1) * y0 + (u2 * u - 2 * u2 + u) * dy0
        out[4 + j] = ((6 * u2 - 6 * u) * y0 + (3 * u2 - 4 * u + 1) * dy0) / L
        out[8 + j] = ((12 * u - 6) * y0 + (6 * u - 4) * dy0) / (L * L)


@jit
def law_correction(law, q, dq, elapsed, out):
    """out (10,) = the correction that makes y = 0 and ẏ = 0 at the state (q, q̇)."""
    s, ds = law_phase(law, q, dq, elapsed)[:2]
    o = np.empty(16)
    law_outputs(law, s, o)
    ds = max(ds, 1e-6 * law.linear[0, 5])  # a walker that stopped is caught by the fall checks
    out[0], out[1] = s, max(law.par[S_UNTIL], s)
    for j in range(4):
        out[2 + j] = q[1 + j] - o[1 + j]
        out[6 + j] = dq[1 + j] / ds - o[6 + j]


@jit
def law_dynamics(law, q, dq, M, h):
    """M(q) (5, 5) and h = C q̇ + G (5,) of one state, into M and h: model.mass_matrix and
    model.bias, M = Aᵀ (B ∘ cos(θi − θj) + diag I) A + rolling terms (model.py's header), with
    cos(θi − θj) = ci cj + si sj and sin(θi − θj) = si cj − ci sj."""
    A, B = law.A, law.B
    w = np.zeros((5, 5))  # rows: θ, θ̇, sin θ, cos θ, (B ∘ sin(θi − θj)) θ̇² − g w sin θ
    for i in range(5):
        for j in range(5):
            w[0, i] += A[i, j] * q[j]
            w[1, i] += A[i, j] * dq[j]
    th, dth, sn, cs, inner = w[0], w[1], w[2], w[3], w[4]
    for i in range(5):
        sn[i], cs[i] = np.sin(th[i]), np.cos(th[i])
    X = np.empty((2, 5, 5))  # B ∘ cos(θi − θj) + diag I, in θ; then that times A
    XA = X[1]
    XA[:, :] = 0.0
    for i in range(5):
        acc = -law.gw[i] * sn[i]
        for j in range(5):
            X[0, i, j] = B[i, j] * (cs[i] * cs[j] + sn[i] * sn[j])
            acc += B[i, j] * (sn[i] * cs[j] - cs[i] * sn[j]) * dth[j] * dth[j]
        X[0, i, i] += law.inertia[i]
        inner[i] = acc
    for i in range(5):
        for k in range(5):
            x = X[0, i, k]
            for j in range(5):
                XA[i, j] += x * A[k, j]
    M[:, :] = 0.0
    h0 = 0.0
    for i in range(5):
        hi = 0.0
        for k in range(5):
            a = A[k, i]
            if a != 0.0:
                hi += a * inner[k]
                for j in range(5):
                    M[i, j] += a * XA[k, j]
        h[i] = hi
        h0 += law.rw[i] * sn[i] * dth[i] * dth[i]
    for j in range(5):  # r c_w = (r w ∘ cos θ) A
        roll = 0.0
        for k in range(5):
            roll += law.rw[k] * cs[k] * A[k, j]
        M[0, j] += roll
        M[j, 0] += roll
    M[0, 0] += law.par[MR2]
    h[0] -= h0
    for i in range(5):  # the rotors, reflected through their gears
        M[i, i] += law.drive[0, i]


@jit
def law_friction(drive, i, v):
    """τ_f of joint i at speed v: model.joint_friction."""
    return drive[1, i] * v + drive[2, i] * np.tanh(v / _COULOMB_SPEED)


@jit
def law_amplifier(drive, tau_max, dq, tau):
    """τ (4,) on q2…q5 clipped, in place, to what the amplifier gives at the joints' speeds q̇
    (model.torque_limits); returns whether it clipped."""
    clipped = False
    for i in range(4):
        v = dq[1 + i]
        line = tau_max * min(max(1.0 - abs(v) / drive[3, 1 + i], 0.0), 1.0)
        low = -line if v < 0 else -tau_max
        high = line if v > 0 else tau_max
        if tau[i] > high or tau[i] < low:
            clipped = True
            tau[i] = high if tau[i] > high else low
    return clipped


@jit
def law_ground_reaction(law, q, dq, ddq1, ddqa, d1, da, out):
    """out (2, 2): row 0 the stance foot's reaction (F_x, F_z) [N] at (q, q̇), q̈ = (ddq1, ddqa),
    of the law's model, m p̈_com + (0, m g), the rolling foot's m r q̈1 in F_x
    (model.ground_reaction); row 1 its change for the change (d1, da) of q̈ (linear in q̈)."""
    out[0, 0], out[0, 1] = law.par[MR] * ddq1, law.par[MG]
    out[1, 0], out[1, 1] = law.par[MR] * d1, 0.0
    for i in range(5):
        th, dth, ddth, dd = 0.0, 0.0, law.A[i, 0] * ddq1, law.A[i, 0] * d1
        for j in range(5):
            th += law.A[i, j] * q[j]
            dth += law.A[i, j] * dq[j]
        for j in range(4):
            ddth += law.A[i, 1 + j] * ddqa[j]
            dd += law.A[i, 1 + j] * da[j]
        sn, cs = np.sin(th), np.cos(th)
        out[0, 0] += law.w[i] * (ddth * cs - dth * dth * sn)
        out[0, 1] -= law.w[i] * (ddth * sn + dth * dth * cs)
        out[1, 0] += law.w[i] * dd * cs
        out[1, 1] -= law.w[i] * dd * sn


@jit
def law_guard(law, q, dq, ddq1, ddqa, dx1, dx):
    """The largest α ∈ [0, 1] whose q̈ = (ddq1, ddqa) + α (dx1, dx) keeps the predicted reaction
    (law_ground_reaction) in the cone |F_x| ≤ f μ F_z with F_z ≥ the least load; each bound
    affine in α, c0 + α c1 ≥ 0. A bound already broken at α = 0 leaves α = 0 if more α breaks it
    further (the gait's own acceleration alone), and does not limit α if more α mends it."""
    F = np.empty((2, 2))
    law_ground_reaction(law, q, dq, ddq1, ddqa, dx1, dx, F)
    cone = law.par[CONE]
    alpha = 1.0
    for b in range(3):
        if b == 2:
            c0, c1 = F[0, 1] - law.par[LOAD], F[1, 1]
        else:
            side = 1.0 if b == 0 else -1.0  # cone F_z ∓ F_x ≥ 0
            c0, c1 = cone * F[0, 1] - side * F[0, 0], cone * F[1, 1] - side * F[1, 0]
        if c0 + c1 >= 0.0:
            continue
        if c0 >= 0.0:
            alpha = min(alpha, -c0 / c1)
        elif c1 < 0.0:
            alpha = 0.0
    return max(alpha, 0.0)


@jit
def law_command(law, q, dq, elapsed, corr, tau, ref, M, b):
    """The torques τ (4,) for the state (q, q̇) `elapsed` s after the heel strike, outputs
    corrected by corr (10,): the module docstring's law. ref (10,) gets the gait's q at the phase
    (uncorrected) and the gait's own q̇ there, M (5, 5) and b (5,) the state's M and C q̇ + G.
    Returns whether τ saturated."""
    kp, kd = law.par[KP], law.par[KD]
    s, ds, j1, j2, djs = law_phase(law, q, dq, elapsed)
    work = np.empty(28)  # (h, h', h'', ṡ) of the gait, then (h_c, h_c', h_c'')
    o, hc = work[:16], work[16:]
    law_outputs(law, s, o)
    law_correction_terms(corr, s, hc)
    law_dynamics(law, q, dq, M, b)
    m00 = M[0, 0]
    rows = np.empty((6, 4))
    p1, w, k, ddqa, wx, dx = rows[0], rows[1], rows[2], rows[3], rows[4], rows[5]
    for j in range(4):
        p = o[1 + j] + hc[j]
        p1[j] = o[6 + j] + hc[4 + j]
        v = -kp * (q[1 + j] - p) - kd * (dq[1 + j] - p1[j] * ds)
        wx[j] = v + hc[8 + j] * (ds * ds)  # what the law adds to the gait's own acceleration
        w[j] = o[11 + j] * (ds * ds) + p1[j] * (djs - j1 * b[0] / m00)
        k[j] = -j1 * M[0, 1 + j] / m00  # J_s q̈ = kᵀ q̈_a + const, with q̈1 from row 1
    k[0] += j2
    kw, kx, kp1 = 0.0, 0.0, 0.0
    for j in range(4):
        kw += k[j] * w[j]
        kx += k[j] * wx[j]
        kp1 += k[j] * p1[j]
    f, fx = kw / (1.0 - kp1), kx / (1.0 - kp1)
    ddq1, dx1 = -b[0] / m00, 0.0  # q̈ = (ddq1, ddqa) + α (dx1, dx), affine in α
    for j in range(4):
        ddqa[j] = w[j] + p1[j] * f
        dx[j] = wx[j] + p1[j] * fx
        ddq1 -= M[0, 1 + j] / m00 * ddqa[j]
        dx1 -= M[0, 1 + j] / m00 * dx[j]
    alpha = law_guard(law, q, dq, ddq1, ddqa, dx1, dx) if law.par[CONE] > 0 else 1.0
    ddq1 += alpha * dx1
    for j in range(4):
        ddqa[j] += alpha * dx[j]
    limit = law.par[TAU_MAX]
    saturated = False
    for i in range(4):
        x = M[1 + i, 0] * ddq1 + b[1 + i] + law_friction(law.drive, 1 + i, dq[1 + i])
        for j in range(4):
            x += M[1 + i, 1 + j] * ddqa[j]
        if abs(x) > limit:
            saturated = True
            x = limit if x > 0 else -limit
        tau[i] = x
    rate = o[15]
    for j in range(5):
        ref[j] = o[j]
        ref[5 + j] = o[5 + j] * rate
    return saturated


@jit
def law_closed_loop(law, corr, t, y, out):
    """out (10,) = ẏ of y = (q, q̇) under the law on the model it was built on:
    (q̇, M⁻¹((0, τ) − C q̇ − G − τ_f)), τ through the amplifier, M⁻¹ by Cholesky (M is
    symmetric positive definite)."""
    q, dq = y[:5], y[5:]
    work = np.empty(19)
    tau, ref, r = work[:4], work[4:14], work[14:]
    L = np.empty((5, 5))
    law_command(law, q, dq, t, corr, tau, ref, L, r)  # L holds M, r holds C q̇ + G
    law_amplifier(law.drive, law.par[TAU_MAX], dq, tau)
    r[0] = -r[0]
    for i in range(4):
        r[1 + i] = tau[i] - r[1 + i] - law_friction(law.drive, 1 + i, dq[1 + i])
    for j in range(5):  # M = L Lᵀ, in place (the lower triangle)
        d = L[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, 5):
            x = L[i, j]
            for k in range(j):
                x -= L[i, k] * L[j, k]
            L[i, j] = x / L[j, j]
    for i in range(5):  # L z = r, then Lᵀ q̈ = z
        x = r[i]
        for k in range(i):
            x -= L[i, k] * r[k]
        r[i] = x / L[i, i]
    for i in range(4, -1, -1):
        x = r[i]
        for k in range(i + 1, 5):
            x -= L[k, i] * r[k]
        r[i] = x / L[i, i]
    out[:5] = dq
    out[5:] = r


# --- the same functions in Python terms -----------------------------------------------------

def outputs(ctl: Controller, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """(h, h', h'') (5,) each of all five joints and the gait's ṡ at phase s (law_outputs)."""
    o = np.empty(16)
    law_outputs(ctl.law, float(s), o)
    return o[:5], o[5:10], o[10:15], float(o[15])


def gait_time(ref: Reference, s: float) -> float:
    """The gait time at which the gait's phase is s (linear in s beyond the ends)."""
    if s <= ref.s[0]:
        return ref.t[0] + (s - ref.s[0]) / ref.rate[0]
    if s >= ref.s[-1]:
        return ref.t[-1] + (s - ref.s[-1]) / ref.rate[-1]
    return float(np.interp(s, ref.s, ref.t))


def correction_terms(c: Correction, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h_c, h_c', h_c'') at s (4,) each."""
    o = np.empty(12)
    law_correction_terms(c.array(), float(s), o)
    return o[:4], o[4:8], o[8:]


def phase_state(ctl: Controller, q: np.ndarray, dq: np.ndarray, elapsed: float):
    """(s, ṡ, ∂s/∂q1, ∂s/∂q2, J̇_s q̇) of the controller's phase."""
    return tuple(float(x) for x in law_phase(ctl.law, np.asarray(q, dtype=float),
                                             np.asarray(dq, dtype=float), float(elapsed)))


def correction(ctl: Controller, q: np.ndarray, dq: np.ndarray, elapsed: float) -> Correction:
    """The correction that makes y = 0 and ẏ = 0 at the state (q, q̇)."""
    out = np.empty(10)
    law_correction(ctl.law, np.asarray(q, dtype=float), np.asarray(dq, dtype=float),
                   float(elapsed), out)
    return Correction.of(out)


def dynamics(ctl: Controller, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """M(q) and h = C q̇ + G of one state, as model.mass_matrix and model.bias."""
    M, h = np.empty((5, 5)), np.empty(5)
    law_dynamics(ctl.law, np.asarray(q, dtype=float), np.asarray(dq, dtype=float), M, h)
    return M, h


def ground_reaction(ctl: Controller, q: np.ndarray, dq: np.ndarray,
                    ddq: np.ndarray) -> np.ndarray:
    """(F_x, F_z) (2,) of the law's model at (q, q̇, q̈) (law_ground_reaction; the friction
    guard's), as model.ground_reaction."""
    out, ddq = np.empty((2, 2)), np.asarray(ddq, dtype=float)
    law_ground_reaction(ctl.law, np.asarray(q, dtype=float), np.asarray(dq, dtype=float),
                        float(ddq[0]), np.ascontiguousarray(ddq[1:]), 0.0, np.zeros(4), out)
    return out[0]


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
    tau, ref, M, b = np.empty(4), np.empty(10), np.empty((5, 5)), np.empty(5)
    saturated = law_command(ctl.law, np.asarray(q, dtype=float), np.asarray(dq, dtype=float),
                            float(elapsed), corr.array(), tau, ref, M, b)
    return Command(tau=tau, saturated=bool(saturated), q_ref=ref[:5], dq_ref=ref[5:])
