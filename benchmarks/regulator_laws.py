"""The step-to-step regulator's law against the alternatives tried (docs/decisions.md).

Walks the committed reference gait (tests/baseline) under the default config, 20 steps, a trunk
×1.5 and ×2 (MuJoCo only) and a start with +10 % joint rates, under each law of the trunk's lean
at heel strikes, and prints the settled duration error, the settled step-to-step error and the
fitted decay per step:
  none        no regulation
  integral    δ += k e_k on the measured step's mean-speed error (k = 0.1 rad)
  pi-duration δ += kp Δe + ki e on the step duration's error T/T_k − 1 (0.3, 0.05 rad)
  pi-preimpact  the same on the pre-impact hip speed's error (0.3, 0.1 rad)
  settled     regulator.py: δ −= g ê∞ / S, ê∞ = (e_k − a e_{k−1}) / (1 − a) (g = 0.3; on this
              gait S = −2.97 / rad, so 0.10 rad per unit error)

    python benchmarks/regulator_laws.py
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np

from mjgait import config as cfg
from mjgait.design.gait import Gait
from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.sim import control, disturb, engine, mjcf, regulator, simulate as sm

REFERENCE = Path(__file__).parent.parent / "tests" / "baseline"


class Law:
    """engine.run's plan: δ from the last steps' errors by one of the module docstring's laws."""

    def __init__(self, name, ctl, reg, x0, T):
        self.name, self.ctl, self.reg, self.T = name, ctl, reg, T
        self.st, self.lean, self.before = regulator.start(ctl, x0), 0.0, 0.0
        self.v_pre = control.phase_state(ctl, x0[:5], x0[5:], 0.0)[1]

    def __call__(self, k, t, x_pre):
        if self.name == "settled":
            self.st = regulator.update(self.ctl, self.reg, self.st, x_pre, t)
            return control.leaned(self.ctl, self.st.lean)
        e_speed = regulator.error(self.ctl, self.reg.rate, self.st, x_pre[:5], t)
        duration = t - self.st.t
        self.st = dataclasses.replace(self.st, t=t, theta=control.law_hip_x(
            self.ctl.law, im.relabel(x_pre[:5])))
        if self.name == "integral":
            self.lean += 0.1 * e_speed
        elif self.name == "pi-duration":
            e = self.T / duration - 1
            self.lean += 0.3 * (e - self.before) + 0.05 * e
            self.before = e
        elif self.name == "pi-preimpact":
            e = control.phase_state(self.ctl, x_pre[:5], x_pre[5:], 0.0)[1] / self.v_star - 1
            self.lean += 0.3 * (e - self.before) + 0.1 * e
            self.before = e
        self.lean = float(np.clip(self.lean, -self.reg.max_lean, self.reg.max_lean))
        return control.leaned(self.ctl, self.lean)


def walk(config, model, gait, law_name, mass_scale, perturb):
    sim = config.simulation
    dist = disturb.Disturbance(mass_scale=mass_scale)
    m = mujoco.MjModel.from_xml_string(mjcf.config_xml(disturb.world(config, dist),
                                                       sensors=True))
    d = mujoco.MjData(m)
    x0 = sm.start_state(model, gait, perturb, dist)
    d.qpos[:], d.qvel[:] = mjcf.from_paper(model, x0[:5], x0[5:], "a", (0.0, 0.0))
    ctl = sm.controller(model, gait, config, sim.clock)
    reg = sm.regulation(model, ctl, gait, config)
    plan = None
    if law_name != "none":
        plan = Law(law_name, ctl, reg, x0, gait.T)
        x_star = np.concatenate([gait.q[-1], gait.dq[-1]])
        plan.v_star = control.phase_state(ctl, x_star[:5], x_star[5:], 0.0)[1]
    samples, ev = engine.run(m, d, ctl, sim, sim.steps, False, dist, (), plan)
    res = sm.judged(sm.raw_result(samples, ev, ""), config, model, gait, ev, sim.clock, perturb,
                    sim.steps, dist)
    return res.summary


def main() -> None:
    base = cfg.load("rabbit")
    config = dataclasses.replace(base, simulation=dataclasses.replace(base.simulation,
                                                                      speed_gain=0.3))
    model, gait = md.build(config.robot), Gait.load(REFERENCE)
    print(f"{'law':>13} | {'walk':>12} | duration settled | step error | decay")
    for name in ("none", "integral", "pi-duration", "pi-preimpact", "settled"):
        for label, scale, perturb in (("trunk ×1.5", 1.5, 0.0), ("trunk ×2", 2.0, 0.0),
                                      ("+10 % rates", 1.0, 0.1)):
            s = walk(config, model, gait, name, scale, perturb)
            dur = s["duration_error_settled"]
            decay = s["decay_rate"]
            print(f"{name:>13} | {label:>12} | "
                  f"{'fell' if dur is None else f'{100 * dur:+.2f} %':>16} | "
                  f"{s['step_error_last5'] or float('nan'):10.4f} | "
                  f"{'n/a' if decay is None else f'{decay:.3f}'}", flush=True)


if __name__ == "__main__":
    main()
