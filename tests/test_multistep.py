"""Multi-step transition gaits (multistep.py): K steps solved jointly from a library gait's fixed
point onto another's pre-impact state, checked against the physics independently of the
optimiser's own expressions (each heel strike by impact.next_state, every limit on the dense
gaits), and the chained problem's Jacobians against central differences."""

from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from mjgait.campaigns import chains, library, schedule, transitions
from mjgait.design import multistep, solution, transition
from mjgait import runio
from mjgait import config as cfg
from mjgait.design import gait as gt
from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.design import optimise as op

BASELINE = Path(__file__).parent / "baseline"
LIBRARY = "0.6:0.8:3"  # m/s
U, W = 0.7, 0.8  # m/s: a speed-up in the small library in 2 steps, feasible on the library and
#                  on it nudged (test_the_chain_solves_on_a_nudged_library)


@pytest.fixture(scope="module")
def two_steps(tmp_path_factory):
    """A 3-gait library (rabbit-free without its stance-load bound, its chains 2 steps only, no
    walks) and its 2-step transition U → W."""
    out = tmp_path_factory.mktemp("multistep") / "lib"
    free = cfg.load("rabbit-free")
    free = dataclasses.replace(free, problem=dataclasses.replace(free.problem, stance_load_min=0.0),
                               transitions=dataclasses.replace(free.transitions, steps=(2,)))
    record = library.build(free, out, LIBRARY, simulate=False, progress=False)
    rows = {r["speed"]: r for r in record["gaits"]}
    return out, rows, transitions.solve_chain(out, U, W, rows, 2)


def _gaits(out, rows):
    (config, a, _), (_, b, _) = (gt.load_run(out / rows[v]["folder"]) for v in (U, W))
    return md.build(config.robot), a, b


def test_the_chain_starts_on_a_lands_each_step_on_the_next_and_ends_on_b(two_steps):
    out, rows, steps = two_steps
    assert [t.key for t in steps] == [(U, W, 1, 2), (U, W, 2, 2)]
    assert all(t.feasible for t in steps), steps[0].why
    model, a, b = _gaits(out, rows)
    x_a = im.next_state(model, a.q[-1], a.dq[-1])[0]
    first, second = (t.gait for t in steps)
    assert np.abs(np.concatenate([first.q[0], first.dq[0]]) - x_a).max() < 1e-3
    after = im.next_state(model, first.q[-1], first.dq[-1])[0]  # the middle heel strike
    assert np.abs(after - np.concatenate([second.q[0], second.dq[0]])).max() < 5e-3
    assert np.abs(second.q[-1] - b.q[-1]).max() < 1e-3
    assert np.abs(second.dq[-1] - b.dq[-1]).max() < 1e-3
    L = steps[0].config.problem.step_length
    foot = md.points(model, first.q[-1])[md.POINTS.index("swing_foot")]
    assert np.abs(foot - [L, 0.0]).max() < 1e-3  # the middle step lands a step length on
    # T_k = L / mean speed of step k, the speeds U → (U + W)/2 → W
    means = [(3 * U + W) / 4, (U + 3 * W) / 4]
    assert [t.gait.T for t in steps] == pytest.approx([L / v for v in means], rel=1e-12)


def test_every_step_meets_the_limits_and_the_passive_ankle_on_its_dense_gait(two_steps):
    """The library config's figures, on each dense gait: the stance load at least
    `transitions.stance_load` (30 N), the first step's friction (every physics sample and its
    heel strike) inside the cone μ(1 − `transitions.friction_margin`) = 0.8 μ, the last step's
    inside the library's own (its heel strike is B's)."""
    out, rows, steps = two_steps
    library = gt.load_run(out / rows[U]["folder"])[0]
    p, settings = library.problem, library.transitions
    cones = [p.mu * (1 - settings.friction_margin), p.mu * (1 - p.friction_margin)]
    for t, cone in zip(steps, cones):
        model, g = md.build(t.config.robot), t.gait
        assert np.abs(solution.zero_dynamics_residual(model, g)).max() < 0.05  # N·m
        assert np.abs(g.tau).max() <= p.tau_max + 0.1 and np.abs(g.dq).max() <= p.dq_max + 0.01
        F = md.ground_reaction(model, g.q, g.dq, g.ddq)
        assert F[:, 1].min() >= settings.stance_load - 1.0
        assert (np.abs(F[:, 0]) / F[:, 1]).max() <= cone + 0.005
        hit = im.heel_strike(model, g.q[-1], g.dq[-1])
        assert abs(hit.impulse[0]) <= (cone + 0.005) * hit.impulse[1]
        assert hit.lift_velocity[1] >= -1e-3
        record = runio.read_yaml(t.folder / runio.GAIT_YAML)
        assert record["feasible"] and record["transition"]["steps"] == 2


@pytest.mark.parametrize("seed", [0, 1])  # two chains (4–9 s each); the one step's: three
def test_the_chain_solves_on_a_nudged_library(two_steps, nudged_library, tmp_path, seed):
    """U → W in 2 steps solved again on the library with its gaits' coefficients nudged
    (conftest.NUDGE, 1e-10 relative): feasible, at the chain's cost to 1 %. Not each step's: the
    path splits the cost between the steps by the library's last digits (measured: 464.06 +
    575.37 on the library, 469.83 + 568.75 on both nudges, totals 0.08 % apart;
    docs/library.md#transition-gaits)."""
    out, rows, steps = two_steps
    again = transitions.solve_chain(nudged_library(out, rows, seed, tmp_path / "lib"), U, W,
                                    rows, 2)
    assert all(t.feasible for t in again), again[0].why
    assert sum(t.J for t in again) == pytest.approx(sum(t.J for t in steps), rel=0.01)


def test_a_solved_chain_is_read_back_from_its_run_folders(two_steps):
    out, rows, steps = two_steps
    again = transitions.solve_chain(out, U, W, rows, 2)
    assert [t.folder for t in again] == [
        out / transitions.FOLDER / transitions.chain_folder_name(U, W, k, 2) for k in (1, 2)]
    assert [t.key for t in again] == [t.key for t in steps]
    assert np.array_equal(again[1].gait.q, steps[1].gait.q)


def test_the_chained_jacobians_are_the_central_differences(two_steps):
    out, rows, _ = two_steps
    model, a, b = _gaits(out, rows)
    config = gt.load_run(out / rows[U]["folder"])[0]
    x_a = im.next_state(model, a.q[-1], a.dq[-1])[0]
    end = np.concatenate([b.q[-1], b.dq[-1]])
    coarse = dataclasses.replace(config, optimiser=dataclasses.replace(config.optimiser, grid=11))
    obj = multistep.Objective(coarse, x_a, end, multistep.durations(0.5, U, W, 2))
    lay = obj.layout
    one = np.zeros(lay.size)
    one[lay.index("dq1(0)")], one[lay.start], one[lay.end] = x_a[5], x_a[:5], a.q[-1]
    x = np.tile(one, 2) + 1e-2 * np.random.default_rng(0).standard_normal(obj.size)
    dJ, dg, dh = obj.jacobians(x)
    eps = 1e-6
    plus, minus = (obj.evaluate(x + s * eps * np.eye(obj.size)) for s in (1, -1))
    for exact, p, m in zip((dJ, dg.T, dh.T), plus, minus):
        central = (p - m) / (2 * eps)
        assert np.abs(central - exact).max() <= 1e-5 * max(1.0, np.abs(exact).max())


def test_a_schedule_walks_the_two_steps_onto_b_s_orbit_in_mujoco(two_steps, monkeypatch):
    out, _, steps = two_steps

    def no_one_step(folder, u, w, rows, report=None):  # the walk is to take the 2-step chain
        return transitions.Transition(u, w, folder, None, None, float("nan"), False, "no")

    monkeypatch.setattr(transitions, "solve", no_one_step)  # the library's chains: 2 steps
    record = schedule.run(out, f"{U},{W}", steps_each=8, progress=False,
                          workers=1)  # one process: the mock is this one's
    walked, verdict = record["steps"], record["verdict"]
    assert not record["fell"] and record["ramped"] == []
    assert [s["gait"] for s in walked[8:11]] == [
        transitions.chain_folder_name(U, W, 1, 2), transitions.chain_folder_name(U, W, 2, 2),
        library.folder_name(W)]
    for s, t in zip(walked[8:10], steps):  # each step walks its design's speed
        assert s["speed"] == pytest.approx(t.config.problem.step_length / t.gait.T, rel=0.02)
    assert walked[10]["speed"] == pytest.approx(W, rel=0.01)  # on B's orbit at once
    for seg in verdict["segments"]:
        assert abs(seg["error"]) <= schedule.SPEED_TOLERANCE, seg


def test_a_one_step_chain_is_optimise_s_transition_problem():
    """multistep.Objective stays optimise.Objective's twin (K steps joined by heel strikes, their
    Jacobians assembled a block a step): with K = 1, from the default gait's post-impact state
    to its pre-impact state, its q(0), q̇1(0), q(T) set to them and the same (disturbed) knots,
    it is the `transition` problem: the same J, margins, worst violation and ∂J, ∂g."""
    config = cfg.load("rabbit")
    model, gait = md.build(config.robot), gt.Gait.load(BASELINE)
    end = np.concatenate([gait.q[-1], gait.dq[-1]])
    start = im.next_state(model, gait.q[-1], gait.dq[-1])[0]
    one = transition.problem(config, start, end, gait.T)
    single = op.Objective(one)
    chained = multistep.Objective(one, start, end, [gait.T])
    x = single.start + 0.01 * np.random.default_rng(1).standard_normal(single.layout.size)
    lay = chained.layout
    y = np.zeros(lay.size)
    y[lay.knots], y[lay.index("dq1(0)")], y[lay.start], y[lay.end] = x, start[5], start[:5], end[:5]
    (J1, g1, h1), (J2, g2, h2) = single.evaluate(x[None]), chained.evaluate(y[None])
    assert J1 == pytest.approx(J2, rel=1e-12) and np.allclose(g1, g2, rtol=1e-10, atol=1e-12)
    assert single.violation(g1, h1) == pytest.approx(chained.violation(g2, h2), rel=1e-10)
    assert single.violation(g1, h1)[0] > 1.0  # a disturbed start: the equalities count
    big = np.sort(np.abs(h2[0]))[-h1.shape[-1]:]  # the chain's extra rows are 0: set, not moved
    assert np.allclose(np.sort(np.abs(h1[0])), big, rtol=1e-10, atol=1e-12)
    (dJ1, dg1, _), (dJ2, dg2, _) = single.jacobians(x), chained.jacobians(y)
    n = single.layout.size
    assert np.allclose(dJ1, dJ2[:n], rtol=1e-10, atol=1e-9)
    assert np.allclose(dg1, dg2[:, :n], rtol=1e-10, atol=1e-9)


def test_the_parallel_search_takes_the_chain_the_sequential_one_takes(two_steps, tmp_path,
                                                                      capfd):
    """U → W tried as one step, then in 2 steps (the fixture's chains), each time into a copy of
    the library without its cache: one at a time here, and both at once on two worker
    processes (executor.py). Both take the first candidate, the one step (feasible), with the
    same J and dense gait to rounding: a worker process may sum in another order (7.6e-11 of J
    measured)."""
    out, rows, _ = two_steps
    settings = gt.load_run(out / rows[U]["folder"])[0].transitions
    walked = {}
    for workers in (1, 2):
        lib = tmp_path / f"workers{workers}"
        shutil.copytree(out, lib, ignore=shutil.ignore_patterns(transitions.FOLDER))
        walked[workers] = lib, *chains.chain(lib, U, W, rows, settings, workers=workers)
    (lib_1, one, why_1), (lib_2, two, why_2) = walked[1], walked[2]
    assert why_1 == why_2 == [] and [(t.key, t.feasible) for t in one] == [((U, W), True)]
    assert [(t.key, t.feasible) for t in two] == [((U, W), True)]
    a, b = one[0], two[0]
    assert b.J == pytest.approx(a.J, rel=1e-8)
    assert b.folder.relative_to(lib_2) == a.folder.relative_to(lib_1)
    assert np.allclose(a.gait.q, b.gait.q, atol=1e-7) and np.allclose(a.gait.dq, b.gait.dq,
                                                                       atol=1e-6)
    err = capfd.readouterr().err  # the workers' lines too
    assert "candidate 2/2: 2 steps: solving" in err
    assert re.search(r"candidates 1–2 of 2 solved in [\d.]+ s: candidate 1 taken", err)
