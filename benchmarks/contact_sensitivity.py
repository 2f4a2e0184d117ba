"""How much do the MuJoCo verdict's figures depend on the contact model's numerics?
`python benchmarks/contact_sensitivity.py`

Walks the committed reference gait (tests/baseline) under the default config with the timestep
and the foot contact's time constant varied one at a time, and prints the step-to-step error,
stance-foot slip and the friction figures. The 1 mm slip criterion holds at the default 0.5 ms
step; finer steps resolve more of the heel strike's sliding.
"""

from __future__ import annotations

import dataclasses

from mjgait import config as cfg
from mjgait import simulate as sm
from mjgait.gait import Gait

VARIANTS = {"timestep": (0.0005, 0.00025), "solref": ((0.002, 1.0), (0.003, 1.0), (0.004, 1.0))}


def main() -> None:
    config = cfg.load("rabbit")
    gait = Gait.load("tests/baseline")
    print(f"{'setting':24s} {'verdict':8s} {'step err':>9s} {'slip mm':>8s} "
          f"{'strike peak/μ':>14s} {'impulse/μ':>10s} {'single/μ':>9s}")
    for key, values in VARIANTS.items():
        for value in values:
            sim = dataclasses.replace(config.simulation, **{key: value})
            s = sm.simulate(dataclasses.replace(config, simulation=sim), gait,
                            progress=False).summary
            print(f"{key + ' = ' + str(value):24s} {s['verdict']:8s} "
                  f"{s['step_error_last5']:9.4f} {s['slip_max'] * 1e3:8.3f} "
                  f"{s['friction_strike_peak_of_mu']:14.3f} "
                  f"{s['friction_strike_impulse_of_mu']:10.3f} "
                  f"{s['friction_single_support_of_mu']:9.3f}")


if __name__ == "__main__":
    main()
