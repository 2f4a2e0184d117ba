"""The controller of control.py over N walkers at once: the same law, numpy over a leading axis.

Every function here is the row-wise copy of its single-state namesake in control.py (outputs,
correction_terms, correction, dynamics, command), which stays the oracle: tests/test_batch.py
checks each against it on random states. Each row's arithmetic depends on that row alone, so a
walker's torques do not depend on which walkers share its batch (also tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait.sim import control


@dataclass(frozen=True)
class Tables:
    """control.Reference as arrays, with the Hermite blocks split by what they multiply."""

    s: np.ndarray  # (N,)
    table: np.ndarray  # (N − 1, 4, 10)
    linear: np.ndarray  # (N, 6): h'' (5), ṡ

    @property
    def rate(self) -> np.ndarray:
        return self.linear[:, 5]


def tables(ctl: control.Controller) -> Tables:
    ref = ctl.ref
    return Tables(s=np.asarray(ref.s), table=ref.table, linear=ref.linear)


@dataclass
class Corrections:
    """control.Correction of each walker (rows)."""

    s0: np.ndarray  # (n,)
    s1: np.ndarray  # (n,)
    y0: np.ndarray  # (n, 4)
    dy0: np.ndarray  # (n, 4)

    @classmethod
    def none(cls, n: int) -> "Corrections":
        return cls(np.zeros(n), np.zeros(n), np.zeros((n, 4)), np.zeros((n, 4)))

    def set(self, rows: np.ndarray, other: "Corrections") -> None:
        self.s0[rows], self.s1[rows] = other.s0, other.s1
        self.y0[rows], self.dy0[rows] = other.y0, other.dy0


def phase_state(ctl: control.Controller, q, dq, elapsed):
    """control.phase_state by rows: (s, ṡ, ∂s/∂q1, ∂s/∂q2, J̇_s q̇), each (n,)."""
    if ctl.clock == "time":
        z = np.zeros(len(q))
        return np.asarray(elapsed, dtype=float), np.ones(len(q)), z, z, z
    c1, c2 = ctl.hip_coef
    t1, t2 = q[:, 0], q[:, 0] - q[:, 1]
    w1, w2 = dq[:, 0], dq[:, 0] - dq[:, 1]
    s1, k1, s2, k2 = np.sin(t1), np.cos(t1), np.sin(t2), np.cos(t2)
    j1, j2 = c1 * k1 + c2 * k2, -c2 * k2
    return (c1 * s1 + c2 * s2, j1 * dq[:, 0] + j2 * dq[:, 1], j1, j2,
            -(c1 * s1 * w1 * w1 + c2 * s2 * w2 * w2))


def outputs(tab: Tables, s: np.ndarray):
    """control.outputs by rows: (h, h', h'') (n, 5) each and ṡ (n,)."""
    n_int = len(tab.s) - 1
    i = np.clip(np.searchsorted(tab.s, s, side="right") - 1, 0, n_int - 1)
    u = (s - tab.s[i]) / (tab.s[i + 1] - tab.s[i])
    u2 = u * u
    u3 = u2 * u
    w = np.stack([2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, 3 * u2 - 2 * u3, u3 - u2], axis=1)
    hh = np.einsum("nk,nkj->nj", w, tab.table[i])
    h, h1 = hh[:, :5], hh[:, 5:]
    lin = (1 - u)[:, None] * tab.linear[i] + u[:, None] * tab.linear[i + 1]
    h2, rate = lin[:, :5], lin[:, 5]
    for end, k, outside in ((0, 0, s <= tab.s[0]), (-1, 2, s >= tab.s[-1])):
        if outside.any():
            row = tab.table[end]
            d = (s[outside] - tab.s[end])[:, None]
            e0, e1, e2 = row[k, :5], row[k, 5:], tab.linear[end, :5]
            h[outside] = e0 + d * e1 + 0.5 * d * d * e2
            h1[outside] = e1 + d * e2
            h2[outside] = e2
            rate[outside] = tab.linear[end, 5]
    return h, h1, h2, rate


def correction_terms(c: Corrections, s: np.ndarray):
    """control.correction_terms by rows: (h_c, h_c', h_c'') (n, 4) each."""
    L = c.s1 - c.s0
    live = (L > 0) & (s < c.s1)
    safe = np.where(live, L, 1.0)
    u = (np.maximum(s - c.s0, 0.0) / safe)[:, None]
    u2 = u * u
    Lc = safe[:, None]
    hc = (2 * u2 * u - 3 * u2 + 1) * c.y0 + (u2 * u - 2 * u2 + u) * Lc * c.dy0
    hc1 = ((6 * u2 - 6 * u) * c.y0 + (3 * u2 - 4 * u + 1) * Lc * c.dy0) / Lc
    hc2 = ((12 * u - 6) * c.y0 + (6 * u - 4) * Lc * c.dy0) / (Lc * Lc)
    before = (live & (s < c.s0))[:, None]
    hc = np.where(before, c.y0 + c.dy0 * (s - c.s0)[:, None], hc)
    hc1 = np.where(before, c.dy0, hc1)
    hc2 = np.where(before, 0.0, hc2)
    off = ~live[:, None]
    return np.where(off, 0.0, hc), np.where(off, 0.0, hc1), np.where(off, 0.0, hc2)


def correction(ctl: control.Controller, tab: Tables, q, dq, elapsed) -> Corrections:
    """control.correction by rows."""
    s, ds = phase_state(ctl, q, dq, elapsed)[:2]
    h, h1 = outputs(tab, s)[:2]
    ds = np.maximum(ds, 1e-6 * tab.rate[0])
    return Corrections(s0=s, s1=np.maximum(ctl.s_until, s), y0=q[:, 1:] - h[:, 1:],
                       dy0=dq[:, 1:] / ds[:, None] - h1[:, 1:])


def dynamics(ctl: control.Controller, q, dq):
    """control.dynamics by rows: M (n, 5, 5) and h = C q̇ + G (n, 5)."""
    A, AT = ctl.A, ctl.AT
    th, dth = q @ AT, dq @ AT
    diff = th[:, :, None] - th[:, None, :]
    M = AT @ (ctl.B * np.cos(diff) + ctl.inertia) @ A
    inner = np.einsum("nij,nj->ni", ctl.B * np.sin(diff), dth * dth) - ctl.gw * np.sin(th)
    h = inner @ A
    roll = (ctl.rw * np.cos(th)) @ A  # r c_w
    M[:, 0] += roll
    M[:, :, 0] += roll
    M[:, 0, 0] += ctl.mr2
    h[:, 0] -= (ctl.rw * np.sin(th) * dth * dth).sum(axis=1)
    return M, h


@dataclass(frozen=True)
class Commands:
    tau: np.ndarray  # (n, 4) after saturation [N·m]
    saturated: np.ndarray  # (n,) bool
    q_ref: np.ndarray  # (n, 5)
    dq_ref: np.ndarray  # (n, 5)


def command(ctl: control.Controller, tab: Tables, q, dq, elapsed, corr: Corrections) -> Commands:
    """control.command by rows (the law of control.py's docstring)."""
    g = ctl.gains
    s, ds, j1, j2, djs = phase_state(ctl, q, dq, elapsed)
    h, h1, h2, rate = outputs(tab, s)
    hc, hc1, hc2 = correction_terms(corr, s)
    p, p1 = h[:, 1:] + hc, h1[:, 1:] + hc1
    v = -g.kp * (q[:, 1:] - p) - g.kd * (dq[:, 1:] - p1 * ds[:, None])
    M, b = dynamics(ctl, q, dq)
    m00 = M[:, 0, 0]
    m0 = M[:, 0, 1:] / m00[:, None]
    w = v + (h2[:, 1:] + hc2) * (ds * ds)[:, None] + p1 * (djs - j1 * b[:, 0] / m00)[:, None]
    k = -j1[:, None] * m0
    k[:, 0] += j2
    kw, kp1 = (k * w).sum(axis=1), (k * p1).sum(axis=1)
    ddqa = w + p1 * (kw / (1.0 - kp1))[:, None]
    ddq1 = -((m0 * ddqa).sum(axis=1) + b[:, 0] / m00)
    tau = M[:, 1:, 0] * ddq1[:, None] + np.einsum("nij,nj->ni", M[:, 1:, 1:], ddqa) + b[:, 1:]
    limit = g.tau_max
    saturated = np.abs(tau).max(axis=1) > limit
    tau = np.clip(tau, -limit, limit)
    return Commands(tau=tau, saturated=saturated, q_ref=h,
                    dq_ref=h1 * rate[:, None])
