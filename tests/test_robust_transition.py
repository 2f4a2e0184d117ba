"""The transition solves' safeguards: the adaptive homotopy (transition.homotopy: a step not met is
retried from the last met at half the step) and SLSQP's best iterate kept (optimise.local_solve's
`keep_best`), on a chain the fixed homotopy with plain SLSQP left infeasible, checked against the
physics independently of the optimiser's own expressions."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from mjgait import config as cfg
from mjgait.campaigns import library, transitions
from mjgait.design import gait as gt
from mjgait.design import solution, transition
from mjgait.physics import impact as im
from mjgait.physics import model as md

U, W = 0.8, 0.7  # m/s, in 2 steps: on OpenBLAS's Haswell kernel (a 2-core AMD EPYC) the fixed
#                  homotopy's last step (λ 0.75 → 1) ended 665 tolerances over, and at half and
#                  quarter steps 3.6e4 and 8.5e3 over: SLSQP met every row at its second
#                  iteration, then stepped away; with its best iterate kept: feasible, 16.6 s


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


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """The tests' small library (rabbit-free without its stance-load bound, no walks) and its
    2-step transition U → W."""
    out = tmp_path_factory.mktemp("robust") / "lib"
    free = cfg.load("rabbit-free")
    free = dataclasses.replace(free, problem=dataclasses.replace(free.problem, stance_load_min=0.0))
    record = library.build(free, out, "0.6:0.8:3", simulate=False, progress=False)
    rows = {r["speed"]: r for r in record["gaits"]}
    return out, rows, transitions.solve_chain(out, U, W, rows, 2)


def test_the_chain_the_fixed_homotopy_missed_is_found_and_physical(chain):
    out, rows, steps = chain
    assert all(t.feasible for t in steps), steps[0].why
    (config, a, _), (_, b, _) = (gt.load_run(out / rows[v]["folder"]) for v in (U, W))
    model, p = md.build(config.robot), config.problem
    first, second = (t.gait for t in steps)
    x_a = im.next_state(model, a.q[-1], a.dq[-1])[0]  # A's post-impact fixed point
    assert np.abs(np.concatenate([first.q[0], first.dq[0]]) - x_a).max() < 1e-3
    after = im.next_state(model, first.q[-1], first.dq[-1])[0]  # the middle heel strike
    assert np.abs(after - np.concatenate([second.q[0], second.dq[0]])).max() < 5e-3
    assert np.abs(np.concatenate([second.q[-1] - b.q[-1], second.dq[-1] - b.dq[-1]])).max() < 1e-3
    cones = [p.mu * (1 - config.transitions.friction_margin), p.mu * (1 - p.friction_margin)]
    for g, cone in zip((first, second), cones):
        assert np.abs(solution.zero_dynamics_residual(model, g)).max() < 0.05  # N·m
        assert np.abs(g.tau).max() <= p.tau_max + 0.1 and np.abs(g.dq).max() <= p.dq_max + 0.01
        F = md.ground_reaction(model, g.q, g.dq, g.ddq)
        assert F[:, 1].min() >= config.transitions.stance_load - 1.0
        assert (np.abs(F[:, 0]) / F[:, 1]).max() <= cone + 0.005
        hit = im.heel_strike(model, g.q[-1], g.dq[-1])
        assert abs(hit.impulse[0]) <= (cone + 0.005) * hit.impulse[1]
        foot = md.points(model, g.q)[:, md.POINTS.index("swing_foot")]
        s = g.t / g.T
        assert (foot[1:-1, 1] >= p.clearance * 4 * s[1:-1] * (1 - s[1:-1]) - 1e-3).all()
    fates = steps[0].config and gt.load_run(steps[0].folder)[2]["stages"][0]["contribution"]
    assert fates["homotopy"][-1]["homotopy"] == 1.0  # the homotopy reached λ = 1
