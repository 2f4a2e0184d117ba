"""Step-to-step speed regulation: at each heel strike, the trunk's lean for the next step from the
walked steps' mean speeds (event-based, as Westervelt, Grizzle & Canudas de Wit, IEEE TAC 2003,
regulate the walking rate through one parameter of the virtual constraints at each impact).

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
S the settled error of a lean held (e∞ = S δ; stability.speed_response), so that each step
removes the fraction g (simulation.speed_gain) of the settled error whatever the robot.
A model error that moves the settled speed (a heavier trunk) is integrated away; a start off the
orbit (a push, +10 % rates) leaves ê∞ ≈ 0. docs/decisions.md has the laws measured against it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mjgait.design.gait import Gait
from mjgait.physics import impact as im
from mjgait.sim import control


@dataclass(frozen=True)
class Regulation:
    """The law's constants for one gait and controller."""

    gain: float  # rad of lean per unit of settled speed error: simulation.speed_gain / −S
    max_lean: float  # rad (simulation.max_lean)
    pole: float  # a, the zero dynamics' step-map slope (stability.speed_response)
    rate: float  # v̄ [m/s], the gait's mean hip speed over the stance foot
    sensitivity: float  # S [1/rad], the settled speed error of a lean held (speed_response)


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
    """δ_{k+1} from δ_k, e_k and e_{k−1} (the module docstring)."""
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
    """engine.run's `plan`: the controller of each step, leaned by the regulator; `leans` holds
    every step's δ (step 1's first)."""

    def __init__(self, ctl: control.Controller, reg: Regulation, x_post: np.ndarray):
        self.ctl, self.reg, self.state = ctl, reg, start(ctl, x_post)
        self.leans = [0.0]

    def __call__(self, k: int, t: float, x_pre: np.ndarray) -> control.Controller:
        self.state = update(self.ctl, self.reg, self.state, np.asarray(x_pre), t)
        self.leans.append(self.state.lean)
        return control.leaned(self.ctl, self.state.lean)
