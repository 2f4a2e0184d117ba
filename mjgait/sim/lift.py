"""The recovery step's swing foot kept over the floor it leaves (issue 28: from the model's
kinematics and the floor measured at the heel strike, not a setting chosen by walking).

A heel strike on a floor lower than the old stance foot's by h = −md.swing_height(q⁻) > 0
leaves the new swing foot on the upper floor, whose edge lies somewhere between it and the new
stance foot. The corrected reference (the gait's outputs and the post-impact correction,
control.py) brings the swing foot back to the gait's path, which clears the stance floor by the
gait's own height z_g(s): over the upper floor it comes down on the edge. The lift raises the
foot along d = J⁻¹ (0, 1): (q4, q5) + κ d β(s), β rising from the post-impact phase s0 to 1 at
s_m, where the gait's foot passes the stance foot, and gone by the recovery step's s_e
(control.lifted); J is the swing foot's Jacobian in (q4, q5) halfway from s0 to s_m, where the
leg is bent (at s_m a near-straight leg's J is near singular: a lift along it saturated the
torques and slid the stance foot, docs/decisions.md). κ keeps the foot at h + z_g(s) or above
while it is behind the stance foot, from where the lift is half risen (before it the foot is
still leaving the upper floor, as the gait's leaves its own), checked along the reference by the
model's kinematics (q1 from the phase θ and q2: the phase clock). κ is the least lift that meets
it: linearised updates from 0 (each the largest ratio of a sample's deficit to its rate dz/dκ)
bracket it, and Brent's method finds it within KAPPA_TOLERANCE. The updates alone overshoot where
the foot rises faster than linearly in κ: on `tall-biped` they lifted twice as far, and its
step-down fell to −20 mm (docs/decisions.md).
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.sim import control
from mjgait.sim import reach as rc

_FOOT = md.POINTS.index("swing_foot")
SAMPLES = 60  # of the phase from s0 to s_m
UPDATES = 6  # linearised updates of κ at most
TOLERANCE = 1e-4  # m of a deficit that needs no lift
KAPPA_TOLERANCE = 1e-6  # m of κ from the least


def path(model: md.Model, ctl: control.Controller, corr: control.Correction,
         S: np.ndarray, q1: float) -> tuple[np.ndarray, np.ndarray]:
    """(q (n, 5), swing foot (n, 2) over the stance foot) along the reference of `ctl` corrected
    by `corr` at the phases S (θ, increasing), q1 from its guess `q1` at S[0] on."""
    Q = np.empty((len(S), 5))
    for i, s in enumerate(S):
        qa = control.outputs(ctl, s)[0][1:] + control.correction_terms(corr, s)[0]
        q1 = rc.stance(model, float(s), float(qa[0]), q1)
        Q[i] = np.concatenate([[q1], qa])
    return Q, md.points(model, Q)[:, _FOOT]


def passing(model: md.Model, ctl: control.Controller) -> float:
    """s_m: the gait's phase where its swing foot passes over the stance foot (x = 0)."""
    S = np.linspace(ctl.ref.s[0], ctl.ref.s[-1], 4 * SAMPLES)
    _, foot = path(model, ctl, control.NO_CORRECTION, S, float(ctl.ref.table[0, 0, 0]))
    i = int(np.flatnonzero((foot[:-1, 0] < 0) & (foot[1:, 0] >= 0))[0])  # the first crossing
    return float(np.interp(0.0, foot[i:i + 2, 0], S[i:i + 2]))


def lift(model: md.Model, ctl: control.Controller, x_pre: np.ndarray,
         s_m: float) -> tuple[float, float, float, float, float, float] | None:
    """(κ [m], Δq4, Δq5, s0, s_m, s_e), the last five control.lifted's, for the step that the
    heel strike at the pre-impact state x_pre (10,) begins under `ctl` (its s_until the
    recovery's s_e), its post-impact state from the model's impact map; None where the floor is
    not lower, the phase clock is not used or s_m is not between s0 and s_e."""
    h = -float(md.swing_height(model, x_pre[:5]))
    if h <= 0 or ctl.clock != "phase":
        return None
    x_post, _ = im.next_state(model, x_pre[:5], x_pre[5:])
    corr = control.correction(ctl, x_post[:5], x_post[5:], 0.0)
    s0, s_e = corr.s0, corr.s1
    if not s0 < s_m < s_e:
        return None
    S = np.linspace(s0, s_m, SAMPLES + 1)
    Q, foot = path(model, ctl, corr, S, float(x_post[0]))
    _, gait = path(model, ctl, control.NO_CORRECTION, S, float(x_post[0]))
    beta = np.array([control.law_lift_bump(s0, s_m, s_e, s)[0] for s in S])
    behind = (foot[:, 0] < 0) & (beta >= 0.5)  # before, the foot is still leaving the floor
    J = md.point_jacobian(model.point_coef[_FOOT], Q[SAMPLES // 2])[:, 3:]
    d = np.linalg.solve(J, [0.0, 1.0])  # where the lift is half risen: a bent leg
    gain = md.point_jacobian(model.point_coef[_FOOT], Q)[:, 1, 3:] @ d * beta

    def deficit_of(swing: np.ndarray) -> np.ndarray:
        """The deficit of each sample behind the stance foot (−∞ elsewhere) [m]."""
        return np.where(behind, h + gait[:, 1] - swing[:, 1], -np.inf)

    def shortfall(kappa: float) -> np.ndarray:
        """deficit_of the path lifted by κ."""
        up = control.lifted(ctl, kappa * d[0], kappa * d[1], s0, s_m, s_e)
        return deficit_of(path(model, up, corr, S, float(x_post[0]))[1])

    kappa, deficit = 0.0, deficit_of(foot)  # the unlifted path, walked above
    if deficit.max() <= TOLERANCE:
        return None
    for _ in range(UPDATES):  # linearised updates up to a κ that meets it: a bracket
        use = (deficit > 0) & (gain > 0)
        if not use.any():
            break
        low, kappa = kappa, kappa + float(np.max(deficit[use] / gain[use]))
        deficit = shortfall(kappa)
        if deficit.max() <= 0:  # met: the least κ lies in (low, κ]
            kappa = optimize.brentq(lambda k: shortfall(k).max(), low, kappa, xtol=KAPPA_TOLERANCE)
            break
    if kappa == 0.0:
        return None
    return kappa, kappa * d[0], kappa * d[1], s0, s_m, s_e
