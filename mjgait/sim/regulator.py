"""Step-to-step control: at each heel strike, the next step's parameters from what the walk
measured. The speed regulator sets the trunk's lean from the walked steps' mean speeds
(event-based, as Westervelt, Grizzle & Canudas de Wit, IEEE TAC 2003, regulate the walking rate
through one parameter of the virtual constraints at each impact); the recovery step answers a
floor found off its designed height.

Step k's mean speed error, measured at its heel strike,
    e_k = (θ⁻_k − θ⁺_{k−1}) / (t_k − t_{k−1}) / v̄ − 1,
θ the hip's x over the stance foot, ⁺ at the step's post-impact start, ⁻ at its touchdown, t the
touchdown times and v̄ = (θ(T) − θ(0)) / T the gait's. On flat ground the hip's travel is the
gait's (the touchdown is the designed configuration), so e_k is the step duration's error; over a
floor step it is the speed walked. The hybrid zero dynamics pulls a transient back by its step
map's slope a per step, so e_k ≈ a e_{k−1} + (1 − a) e∞, and the settled error the walk is
heading for is
    ê∞_k = (e_k − a e_{k−1}) / (1 − a).
Integral action on ê∞ (not on e_k, which would wind up over every transient the gait corrects by
itself) sets the lean δ (control.leaned: θ3 − δ, the trunk back for δ > 0) of step k + 1,
    δ_{k+1} = clip(δ_k − g ê∞_k / S, ±max_lean),   from the second measured step on,
blended in over step k + 1 from δ_k (control.leaned; stepped at the heel strike, a new lean was
the post-impact correction's to make within half a step, at torques past the motors' limit
under a payload: docs/decisions.md),
S the settled error of a lean held (e∞ = S δ; stability.speed_response), so that each step
removes the fraction g (simulation.speed_gain) of the settled error whatever the robot.
A model error that moves the settled speed (a heavier trunk) is integrated away; a start off the
orbit (+10 % rates) leaves ê∞ ≈ 0. A step whose error moved by more than an offset the lean can
cancel moves it in one step, |e_k − e_{k−1}| > (1 − a) |S| max_lean, is a disturbance within the
step (a push: ê∞ of the pushed step alone is no settled error), and the lean holds
(`Regulation.jump`). docs/decisions.md has the laws measured against it.

Recovery (after Park, Ramezani & Grizzle, IEEE T-RO 2013, who estimate a step-down's height at
impact from the joint angles): the floor at the new stance foot, relative to the old one, is the
swing foot's height over the stance foot at the touchdown, md.swing_height(q⁻). When it is more
than `height` off the design's 0, the step that begins takes its post-impact correction over a
longer part of the step (simulation.recovery_until instead of correction_until), so the walker,
off its orbit after the unexpected landing, is not driven back within half a step at torques
past the motors' limit (docs/decisions.md); after a step down, its swing foot is lifted over the
floor it leaves (lift.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait.design.gait import Gait
from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.sim import control
from mjgait.sim import lift as lf
from mjgait.sim import placement as pm


@dataclass(frozen=True)
class Regulation:
    """The law's constants for one gait and controller."""

    gain: float  # rad of lean per unit of settled speed error: simulation.speed_gain / −S
    max_lean: float  # rad (simulation.max_lean)
    pole: float  # a, the zero dynamics' step-map slope (stability.speed_response)
    rate: float  # v̄ [m/s], the gait's mean hip speed over the stance foot
    sensitivity: float  # S [1/rad], the settled speed error of a lean held (speed_response)

    @property
    def jump(self) -> float:
        """(1 − a) |S| max_lean: the most one step's error moves under an offset the lean can
        cancel; a larger move holds the lean."""
        return (1.0 - self.pole) * abs(self.sensitivity) * self.max_lean


@dataclass(frozen=True)
class Recovery:
    height: float  # m: a floor this far off the design's at a heel strike starts a recovery step
    s_until: float  # the recovery step's phase by which its correction is gone
    s_normal: float  # every other step's
    passing: float | None = None  # the gait's phase where its swing foot passes the stance
    #                               foot (lift.passing); None: no lift after a step down


@dataclass(frozen=True)
class State:
    lean: float  # δ of the step being walked [rad]
    error: float  # e of the last measured step
    theta: float  # θ⁺ of the step being walked [m]
    t: float  # its start: the touchdown that began it [s]
    measured: int  # steps measured so far


def mean_rate(ctl: control.Controller, gait: Gait) -> float:
    """v̄ = (θ(T) − θ(0)) / T [m/s]."""
    hip = control.law_hip_x
    return (hip(ctl.law, gait.q[-1]) - hip(ctl.law, gait.q[0])) / gait.T


def start(ctl: control.Controller, x_post: np.ndarray) -> State:
    """The state at the walk's start (post-impact x_post, t = 0)."""
    return State(lean=0.0, error=0.0, theta=control.law_hip_x(ctl.law, x_post[:5]), t=0.0,
                 measured=0)


def error(ctl: control.Controller, rate: float, st: State, q_pre: np.ndarray,
          t: float) -> float:
    """e_k of the step that ends with the touchdown at (q_pre, t), v̄ = `rate`."""
    travel = control.law_hip_x(ctl.law, q_pre) - st.theta
    return travel / (t - st.t) / rate - 1.0


def lean(reg: Regulation, lean_k: float, e: float, e_before: float) -> float:
    """δ_{k+1} from δ_k, e_k and e_{k−1} (the module docstring): held after a jump."""
    if abs(e - e_before) > reg.jump:
        return lean_k
    settled = (e - reg.pole * e_before) / (1.0 - reg.pole)
    return float(np.clip(lean_k + reg.gain * settled, -reg.max_lean, reg.max_lean))


def update(ctl: control.Controller, reg: Regulation, st: State, x_pre: np.ndarray,
           t: float) -> State:
    """The state after the touchdown at (x_pre, t): the next step's lean and start."""
    e = error(ctl, reg.rate, st, x_pre[:5], t)
    new = lean(reg, st.lean, e, st.error) if st.measured >= 1 else st.lean
    return State(lean=new, error=e, theta=control.law_hip_x(ctl.law, im.relabel(x_pre[:5])),
                 t=t, measured=st.measured + 1)


class Planner:
    """engine.run's `plan` and `place`: the controller of each step, leaned by the regulator
    `reg`, recovering after a floor off its height (`recovery`) and its swing leg placed within
    the step (`placement`), each None for none; `leans`, `floors`, `rotations` and `lifts` hold
    every step's δ, the floor found at the heel strike that began it, its swing leg's rotation φ
    and its lift κ [m] (step 1's first: 0, 0, 0, 0)."""

    def __init__(self, model: md.Model, ctl: control.Controller, reg: Regulation | None,
                 recovery: Recovery | None, x_post: np.ndarray,
                 placement: pm.Placement | None = None):
        self.model, self.ctl, self.reg, self.recovery = model, ctl, reg, recovery
        self.placement, self.current = placement, ctl
        self.state = start(ctl, x_post)
        self.leans, self.floors, self.rotations, self.lifts = [0.0], [0.0], [0.0], [0.0]
        self._made: dict[tuple, control.Controller] = {}  # by (δ, s_until, δ0): without
        #                                                  the regulator, two in a whole walk

    def __call__(self, k: int, t: float, x_pre: np.ndarray) -> control.Controller:
        x_pre = np.asarray(x_pre)
        if self.reg is not None:
            self.state = update(self.ctl, self.reg, self.state, x_pre, t)
        floor = float(md.swing_height(self.model, x_pre[:5]))
        self.leans.append(self.state.lean)
        self.floors.append(floor)
        s_until, recovering = None, False
        if self.recovery is not None:
            recovering = abs(floor) > self.recovery.height
            s_until = self.recovery.s_until if recovering else self.recovery.s_normal
        key = (self.state.lean, s_until, self.leans[-2])  # δ blended in from the last step's
        if key not in self._made:
            self._made[key] = control.leaned(self.ctl, *key)
        self.current, kappa = self._made[key], 0.0
        if recovering and self.recovery.passing is not None:
            found = lf.lift(self.model, self.current, x_pre, self.recovery.passing)
            if found is not None:
                kappa = found[0]
                self.current = control.lifted(self.current, *found[1:])
        self.rotations.append(0.0)
        self.lifts.append(kappa)
        return self.current

    def place(self, k: int, elapsed: float, q: np.ndarray,
              dq: np.ndarray) -> control.Controller | None:
        """The controller of the rest of step k from what the controller sees at the placement
        phase (placement.py; engine.run's `place` when the planner has a placement); None: the
        step's own."""
        phi = pm.rotation(self.placement, self.model, q, dq)
        self.rotations[-1] = phi
        return None if phi == 0 else control.placed(self.current, phi)
