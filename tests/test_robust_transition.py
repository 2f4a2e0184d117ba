"""The transition solves' safeguards: the adaptive homotopy (transition.homotopy: a step not met is
retried from the last met at half the step) and SLSQP's best iterate kept (optimise.local_solve's
`keep_best`), on a transition the fixed homotopy with plain SLSQP leaves infeasible, checked
against the physics independently of the optimiser's own expressions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mjgait import config as cfg
from mjgait import runio
from mjgait.campaigns import library, transitions
from mjgait.design import constraints as cs
from mjgait.design import gait as gt
from mjgait.design import solution, transition
from mjgait.physics import impact as im
from mjgait.physics import model as md

U, W = 0.8, 0.6  # m/s, in one step. Measured (AMD EPYC): with neither safeguard, infeasible on the
#                  library and on 3 of 5 nudges of it (Haswell kernel: each of the three durations
#                  tried stops 2.4 to 2.8e3 tolerances over); with them, feasible in 16 solves
#                  (Haswell, Sandybridge, Nehalem and Katmai kernels; the library and 3 nudged),
#                  J = 8781–8981: the last step's best iterate kept in 15, a step halved in 9
KEPT = "(kept: the best iterate that met every row)"  # optimise.local_solve's message


def test_a_failed_step_is_retried_from_the_last_met_at_half_the_step():
    """A solve that meets a step only if it moves λ by at most 0.1 from the last point met."""
    asked, model, L = [], md.build(cfg.load("rabbit").robot), 0.5
    origin = np.array([0.2, 0.3, 0.1, 0.4, 0.3, 1.0, 0.0, 0.0, 0.0, 0.0])

    def solve(lam, state, warm):
        last = 0.0 if warm is None else warm
        asked.append(round(lam, 6))
        return (0.5 if lam - last <= 0.1 + 1e-12 else 2.0), lam

    reached, last = transition.homotopy(model, L, origin, origin, 4, solve, halvings=2)
    assert asked[:3] == [0.25, 0.125, 0.0625] and reached == 1.0 and last == 1.0
    assert all(b > a for a, b in zip(asked[2:], asked[3:]))  # on at 1/16 once halved twice
    asked.clear()
    assert transition.homotopy(model, L, origin, origin, 4, solve, halvings=1)[0] == 0.0
    assert asked == [0.25, 0.125]  # halvings spent: it stops, as the fixed homotopy did


def _solved(folder, rows):
    """U → W of the library in `folder`, solved (not read from a cache), and the homotopy
    steps' records (transition.one_step's report)."""
    steps = []
    return transitions.solve(folder, U, W, rows, steps.append), steps


def _safeguards(t, steps) -> set[str]:
    """Which safeguards acted on transition t: its last step's best iterate kept (its record's
    message), a homotopy step halved (a λ off the `transitions.homotopy` grid)."""
    n = t.config.transitions.homotopy
    halved = any(abs(s["homotopy"] * n - round(s["homotopy"] * n)) > 1e-9 for s in steps)
    kept = KEPT in runio.read_yaml(t.folder / runio.GAIT_YAML)["stages"][0]["message"]
    return {name for name, acted in (("kept", kept), ("halved", halved)) if acted}


@pytest.fixture(scope="module")
def small_library(tmp_path_factory):
    """The tests' small library (rabbit-free without its stance-load bound, no walks)."""
    out = tmp_path_factory.mktemp("robust") / "lib"
    free = cfg.load("rabbit-free")
    free = dataclasses.replace(free, problem=dataclasses.replace(free.problem, stance_load_min=0.0))
    record = library.build(free, out, "0.6:0.8:3", simulate=False, progress=False)
    return out, {r["speed"]: r for r in record["gaits"]}


def test_the_transition_the_fixed_homotopy_missed_is_found_by_a_safeguard_and_physical(
        small_library):
    out, rows = small_library
    t, steps = _solved(out, rows)
    assert t.feasible, t.why
    assert _safeguards(t, steps), steps  # kept or halved: the plain solve is not what met it
    (config, a, _), (_, b, _) = (gt.load_run(out / rows[v]["folder"]) for v in (U, W))
    model, p, g = md.build(config.robot), t.config.problem, t.gait
    x_a = im.next_state(model, a.q[-1], a.dq[-1])[0]  # A's post-impact fixed point
    assert np.abs(np.concatenate([g.q[0], g.dq[0]]) - x_a).max() < 1e-3
    after = im.next_state(model, g.q[-1], g.dq[-1])[0]  # its heel strike: onto B's fixed point
    assert np.abs(after - im.next_state(model, b.q[-1], b.dq[-1])[0]).max() < 5e-3
    assert np.abs(solution.zero_dynamics_residual(model, g)).max() < 0.05  # N·m
    assert np.abs(g.tau).max() <= p.tau_max + 0.1 and np.abs(g.dq).max() <= p.dq_max + 0.01
    F = md.ground_reaction(model, g.q, g.dq, g.ddq)
    ratio = np.abs(F[:, 0]) / F[:, 1]
    assert F[:, 1].min() > 0 and ratio.max() <= p.mu_opt + 0.005
    start = g.t <= cs.START_WINDOW * g.T  # just after the heel strike MuJoCo's foot slides
    assert ratio[start].max() <= p.mu * (1 - p.start_friction_margin) + 0.005
    hit = im.heel_strike(model, g.q[-1], g.dq[-1])
    assert abs(hit.impulse[0]) <= (p.mu_opt + 0.005) * hit.impulse[1]
    foot = md.points(model, g.q)[:, md.POINTS.index("swing_foot")]
    s = g.t / g.T
    assert (foot[1:-1, 1] >= p.clearance * 4 * s[1:-1] * (1 - s[1:-1]) - 1e-3).all()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_nudged_library_s_transition_is_found_by_a_safeguard_too(small_library,
                                                                  nudged_library, tmp_path,
                                                                  seed):
    """U → W on the library with its gaits' coefficients nudged (conftest.NUDGE, 1e-10
    relative): feasible, a safeguard having acted (the optimum may differ: J 8781–8981
    measured)."""
    t, steps = _solved(nudged_library(*small_library, seed, tmp_path / "lib"), small_library[1])
    assert t.feasible, t.why
    assert _safeguards(t, steps), steps
