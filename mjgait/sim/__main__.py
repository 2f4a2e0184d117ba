"""`python -m mjgait.sim`: compile the walk loop (engine.py), the law (control.py) and the
Poincaré map's integration (stability.py), which numba then keeps in its cache on disk, and say
how long it took. `.ci/install` runs it, so that no walk pays the compile.

It walks the built-in `rabbit` walker under a stand-in gait (the stance leg rotating forward at
1 rad/s) for its first impact and integrates its closed loop for a few milliseconds: the same
compiled functions as any walk and analysis, whatever they do with it.
"""

from __future__ import annotations

import sys
import time

import numpy as np


def main() -> None:
    start = time.perf_counter()
    from mjgait import config as cfg
    from mjgait.design.gait import Gait
    from mjgait.physics import model as md
    from mjgait.sim import simulate, stability

    config = cfg.load("rabbit")
    model = md.build(config.robot)
    t = np.linspace(0.0, 0.4, 9)
    q = np.array([-0.2, 0.3, 0.1, -0.1, 0.3]) + np.outer(t, [1.0, 0, 0, 0, 0])
    v = np.tile([1.0, 0, 0, 0, 0], (len(t), 1))
    gait = Gait(t=t, q=q, dq=v, ddq=0 * v, tau=np.zeros((len(t), 4)))
    simulate.simulate(config, gait, steps=0, progress=False, model=model)
    ctl = simulate.controller(model, gait, config, config.simulation.clock)
    stability.single_step(model, ctl, np.concatenate([q[0], v[0]]), 0.004, -1.0)
    print(f"compiled (or loaded from numba's cache) the walk loop, the law and the Poincaré "
          f"map's integration in {time.perf_counter() - start:.1f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
