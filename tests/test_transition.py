"""Transition gaits (transitions.py): one optimised step from a library gait's fixed point onto
another gait's orbit, checked against the physics independently of the optimiser's own expressions
(boundary states, the passive ankle, every limit, the heel strike), and walked in MuJoCo."""

from __future__ import annotations

import dataclasses
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from mjgait import cli, runio
from mjgait.campaigns import chains, library, schedule, transitions
from mjgait.design import constraints as cs
from mjgait.design import transition
from mjgait import config as cfg
from mjgait.design import gait as gt
from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait.design import solution

LIBRARY = "0.6:0.8:3"  # m/s
U, W = 0.7, 0.8  # m/s: the direct transition between them, feasible on the library and on it
#                  nudged (test_the_transition_solves_on_a_nudged_library)


@pytest.fixture(scope="module")
def small_library(tmp_path_factory):
    """A 3-gait library (rabbit-free, degree 6, no walks) and its transition U → W."""
    out = tmp_path_factory.mktemp("transition") / "lib"
    free = cfg.load("rabbit-free")  # the paper's problem (its stance-load bound: U → W in 2 steps)
    free = dataclasses.replace(free, problem=dataclasses.replace(free.problem, stance_load_min=0.0))
    record = library.build(free, out, LIBRARY, simulate=False, progress=False)
    rows = {r["speed"]: r for r in record["gaits"]}
    chain, why = chains.chain(out, U, W, rows, free.transitions, progress=False)
    return out, rows, chain, why


def _ends(out, rows):
    (_, a, _), (config, b, _) = (gt.load_run(out / rows[v]["folder"]) for v in (U, W))
    return config, a, b


def test_the_transition_starts_on_a_and_ends_on_b(small_library):
    out, rows, chain, why = small_library
    assert why == [] and [(t.u, t.w) for t in chain] == [(U, W)]  # direct: one step
    t = chain[0]
    config, a, b = _ends(out, rows)
    model = md.build(config.robot)
    x_a = im.next_state(model, a.q[-1], a.dq[-1])[0]  # A's post-impact fixed point
    assert np.abs(t.gait.q[0] - x_a[:5]).max() < 1e-9  # set, not optimised
    assert np.abs(t.gait.dq[0] - x_a[5:]).max() < 1e-3
    assert np.abs(t.gait.q[-1] - b.q[-1]).max() < 1e-3
    assert np.abs(t.gait.dq[-1] - b.dq[-1]).max() < 1e-3
    L = config.problem.step_length  # T from the first feasible candidate
    assert any(abs(t.gait.T - L / v) < 1e-9 for v in (0.5 * (U + W), U, W))


def test_its_heel_strike_lands_on_b_s_fixed_point(small_library):
    out, rows, chain, _ = small_library
    config, a, b = _ends(out, rows)
    model = md.build(config.robot)
    after = im.next_state(model, chain[0].gait.q[-1], chain[0].gait.dq[-1])[0]
    b_start = im.next_state(model, b.q[-1], b.dq[-1])[0]
    assert np.abs(after - b_start).max() < 5e-3  # rad, rad/s
    assert np.abs(after - np.concatenate([b.q[0], b.dq[0]])).max() < 5e-3


def test_the_passive_ankle_and_every_limit_hold_on_the_dense_gait(small_library):
    out, rows, chain, _ = small_library
    t = chain[0]
    p, model, g = t.config.problem, md.build(t.config.robot), t.gait
    residual = solution.zero_dynamics_residual(model, g)  # q̈ differentiated from samples
    assert np.abs(residual).max() < 0.05  # N·m, against torques of ~50 N·m
    assert np.abs(g.tau).max() <= p.tau_max and np.abs(g.dq).max() <= p.dq_max + 0.01
    F = md.ground_reaction(model, g.q, g.dq, g.ddq)
    ratio = np.abs(F[:, 0]) / F[:, 1]
    assert F[:, 1].min() > 0 and ratio.max() <= p.mu_opt + 0.005
    start = g.t <= cs.START_WINDOW * g.T  # just after the heel strike MuJoCo's foot slides
    assert ratio[start].max() <= p.mu * (1 - p.start_friction_margin) + 0.005
    knees = g.q[:, [1, 4]]
    assert knees.min() >= -1e-3 and knees.max() <= p.knee_max + 1e-3
    foot = md.points(model, g.q)[:, md.POINTS.index("swing_foot")]
    s = g.t / g.T
    assert (foot[1:-1, 1] >= p.clearance * 4 * s[1:-1] * (1 - s[1:-1]) - 1e-3).all()
    hit = im.heel_strike(model, g.q[-1], g.dq[-1])
    assert abs(hit.impulse[0]) <= p.mu_opt * hit.impulse[1] + 0.005 * hit.impulse[1]
    assert np.abs(md.theta(g.q)[:, 2]).max() <= p.trunk_lean_max + 1e-3
    record = runio.read_yaml(t.folder / runio.GAIT_YAML)  # the dense report agrees
    assert record["feasible"] and record["transition"]["feasible"]
    assert record["constraints"]["boundary_rates"]["value"] < 1e-3
    assert "impact_invariance" not in record["constraints"]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_transition_solves_on_a_nudged_library(small_library, nudged_library, tmp_path, seed):
    """U → W solved again on the library with its gaits' coefficients nudged (conftest.NUDGE,
    1e-10 relative): feasible. Its J is not the same optimum's: the homotopy's path depends on
    the library's last digits (measured: 1123.01 on the library, where SLSQP's divergence guard
    stopped every homotopy step at an iterate 0.5–0.98 tolerances over; 1031.68 on each of three
    nudges, each step converged; docs/library.md#transition-gaits)."""
    out, rows, chain, _ = small_library
    again = transitions.solve(nudged_library(out, rows, seed, tmp_path / "lib"), U, W, rows)
    assert again.feasible, again.why
    assert again.u == U and again.w == W and again.gait.T == pytest.approx(chain[0].gait.T)


def test_a_solved_transition_is_read_back_from_its_run_folder(small_library):
    out, rows, chain, _ = small_library
    again = transitions.solve(out, U, W, rows)
    assert again.folder == chain[0].folder == out / transitions.FOLDER / transitions.folder_name(U, W)
    assert again.J == chain[0].J and np.array_equal(again.gait.q, chain[0].gait.q)
    config, _, _ = gt.load_run(again.folder)
    assert config.problem.boundary == "transition"


def test_a_schedule_through_the_transition_meets_its_speeds_in_mujoco(small_library):
    out, _, _, _ = small_library
    record = schedule.run(out, f"{U},{W}", steps_each=8, progress=False)
    steps, verdict = record["steps"], record["verdict"]
    assert not record["fell"] and record["mode"] == "gaits"
    assert steps[8]["gait"] == transitions.folder_name(U, W)
    assert steps[9]["gait"] == library.folder_name(W)
    for seg in verdict["segments"]:
        assert abs(seg["error"]) <= schedule.SPEED_TOLERANCE, seg
    assert steps[9]["speed"] == pytest.approx(W, rel=0.03)  # on B's orbit from its first step


def test_a_transition_boundary_needs_its_rates():
    data = cfg.to_dict(cfg.load("rabbit"))
    data["problem"]["boundary"] = "transition"
    with pytest.raises(cfg.ConfigError, match="problem.dq_initial: missing key"):
        cfg.from_dict(data)
    data = cfg.to_dict(cfg.load("rabbit"))
    data["problem"]["dq_final"] = [0.0] * 5
    with pytest.raises(cfg.ConfigError, match="only with boundary: transition"):
        cfg.from_dict(data)


def test_a_bad_schedule_is_one_error_line(small_library, capsys):
    out, _, _, _ = small_library
    for argv, says in ((["--schedule", "0.6,0.75"], "not a speed of the library"),
                       (["--schedule", "0.6,x"], "expected speeds"),
                       (["--workers", "2"], "only with --schedule")):
        code = cli.main(["simulate", str(out), *argv, "--force"])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == cli.EXIT_BAD_INPUT and len(err) == 1 and says in err[0]
    with pytest.raises(SystemExit):
        cli.main(["simulate", str(out), "--schedule", "0.6,0.8", "--transition", "bad"])
    assert "invalid choice" in capsys.readouterr().err
    with pytest.raises(cfg.ConfigError, match="mode 'bad'"):
        schedule.run(out, "0.6,0.8", mode="bad", force=True, progress=False)


def test_the_problem_is_the_library_s_with_the_transition_boundary():
    """rabbit-free (degree 6, 51 nodes, SLSQP 200 iterations) with its `transitions` fields set
    off their defaults: degree 6 + 3, 3 × 50 intervals, 5 iterations."""
    config = cfg.load("rabbit-free")
    config = dataclasses.replace(config, transitions=cfg.Transitions(
        extra_degree=3, grid_refine=3, maxiter=5))
    x = np.arange(10.0)
    t = transition.problem(config, x, x + 1, 0.4)
    assert t.problem.boundary == "transition" and t.problem.T == pytest.approx(0.4)
    assert t.problem.dq_initial == tuple(x[5:]) and t.problem.q_final == tuple(x[:5] + 1)
    assert (t.optimiser.degree, t.optimiser.grid) == (9, 151)
    assert {s.maxiter for s in t.optimiser.stages if s.method == "slsqp"} == {5}
    assert t.problem.start_friction_margin == config.transitions.start_friction_margin == 0.8
    same = dataclasses.replace(t.problem, boundary="free", q_initial=None, q_final=None,
                               dq_initial=None, dq_final=None, speed=config.problem.speed,
                               start_friction_margin=None)
    assert same == config.problem  # every limit the library's


def _no_chain(folder, u, w, rows, K, report=None):
    """multistep.solve with no K-step transition feasible."""
    return [transitions.Transition(u, w, folder, None, None, 1.0, False, "no", (k, K))
            for k in range(1, K + 1)]


def _rows(speeds) -> dict:
    """A library's rows ({speed: row}) as the mocked solves need them: their folders."""
    return {v: {"folder": library.folder_name(v)} for v in speeds}


def test_a_chain_tries_the_target_then_two_speeds_on_then_one_and_else_ramps(monkeypatch):
    speeds = [round(0.8 + 0.1 * i, 1) for i in range(7)]  # 0.8 … 1.4
    feasible = {(1.2, 1.0), (1.0, 0.8)}  # nothing leaves 1.4; 1.2 → 0.8 is not feasible
    asked = []

    def solve(folder, u, w, rows, report=None):
        asked.append((u, w))
        ok = (u, w) in feasible
        return transitions.Transition(u, w, folder, None, None, 1.0, ok, "" if ok else "no")

    monkeypatch.setattr(transitions, "solve", solve)
    monkeypatch.setattr(transitions, "solve_chain", _no_chain)
    steps, ramps = chains.chain(Path("lib"), 1.4, 0.8, _rows(speeds), cfg.Transitions(),
                                progress=False, workers=1)
    assert [s if isinstance(s, float) else (s.u, s.w) for s in steps] == [1.2, (1.2, 1.0),
                                                                            (1.0, 0.8)]
    assert asked[:3] == [(1.4, 0.8), (1.4, 1.2), (1.4, 1.3)] and len(ramps) == 1
    assert asked[3:] == [(1.2, 0.8), (1.2, 1.0), (1.0, 0.8)]
    plan = schedule.plan((1.4, 0.8), 8, speeds, "gaits", {(1.4, 0.8): [1.2, (1.2, 1.0),
                                                                          (1.0, 0.8)]})
    assert [g for _, g in plan][8:12] == [1.2, (1.2, 1.0), (1.0, 0.8), 0.8]


def test_a_speed_up_with_no_feasible_transition_switches_to_the_target(monkeypatch):
    def solve(folder, u, w, rows, report=None):
        ok = (u, w) == (0.8, 0.9)
        return transitions.Transition(u, w, folder, None, None, 1.0, ok, "" if ok else "no")

    monkeypatch.setattr(transitions, "solve", solve)
    monkeypatch.setattr(transitions, "solve_chain", _no_chain)
    steps, why = chains.chain(Path("lib"), 0.8, 1.2, _rows((0.8, 0.9, 1.0, 1.1, 1.2)),
                              cfg.Transitions(), progress=False, workers=1)
    assert [(s.u, s.w) for s in steps] == [(0.8, 0.9)] and "the 1.2 m/s gait" in why[0]


@pytest.mark.parametrize("order, asked_ks", [((3, 2), [1, 3, 2]), ((2, 3), [1, 2])])
def test_a_hop_no_one_step_makes_is_tried_in_multistep_steps_before_a_shorter_hop(
        monkeypatch, order, asked_ks):
    """The chains are tried in the order of `transitions.steps` until one is feasible (here only
    the 2-step one is)."""
    asked = []

    def solve(folder, u, w, rows, report=None):
        asked.append((u, w, 1))
        return transitions.Transition(u, w, folder, None, None, 1.0, False, "no")

    def steps(folder, u, w, rows, K, report=None):
        asked.append((u, w, K))
        ok = (u, w, K) == (1.4, 1.2, 2)  # only the last chain tried is feasible
        return [transitions.Transition(u, w, folder, None, None, 1.0, ok, "", (k, K))
                for k in range(1, K + 1)]

    monkeypatch.setattr(transitions, "solve", solve)
    monkeypatch.setattr(transitions, "solve_chain", steps)
    walked, ramps = chains.chain(Path("lib"), 1.4, 1.2, _rows((1.2, 1.3, 1.4)),
                                 cfg.Transitions(steps=order), progress=False, workers=1)
    assert asked == [(1.4, 1.2, K) for K in asked_ks] and ramps == []
    assert [t.key for t in walked] == [(1.4, 1.2, 1, 2), (1.4, 1.2, 2, 2)]
    assert [transitions.label(t.key) for t in walked][1] == "v1.40-v1.20-2steps/step2"


@pytest.fixture(scope="module")
def quick_library(tmp_path_factory):
    """A 2-gait library of the default problem (about 1 s a gait) whose transitions are cheap to
    solve: one homotopy step of at most 2 SLSQP iterations on the library's grid (an infeasible
    result is cached as a feasible one is)."""
    out = tmp_path_factory.mktemp("cache") / "lib"
    config = cfg.load("rabbit")
    config = dataclasses.replace(config, transitions=cfg.Transitions(
        homotopy=1, maxiter=2, grid_refine=1, chain_grid_refine=1))
    record = library.build(config, out, "0.9:1.0:2", simulate=False, progress=False)
    return out, {r["speed"]: r for r in record["gaits"]}


def _solve(out, rows, K):
    """The transition 0.9 → 1.0 m/s of the library in `out`, in K steps."""
    return ([transitions.solve(out, 0.9, 1.0, rows)] if K == 1
            else transitions.solve_chain(out, 0.9, 1.0, rows, K))


def _stamps(steps) -> list:
    """Each step's gait.yaml (inode, mtime): a rewrite (runio's atomic replace) changes it."""
    return [((t.folder / runio.GAIT_YAML).stat().st_ino,
             (t.folder / runio.GAIT_YAML).stat().st_mtime_ns) for t in steps]


@pytest.mark.parametrize("K", [1, 2])
def test_an_unchanged_library_reads_its_cached_transition(quick_library, K):
    out, rows = quick_library
    first = _solve(out, rows, K)
    before = _stamps(first)
    again = _solve(out, rows, K)
    assert _stamps(again) == before  # read, not solved and written again
    assert [t.J for t in again] == [t.J for t in first]
    assert all(np.array_equal(a.gait.q, b.gait.q) for a, b in zip(first, again))


@pytest.mark.parametrize("K", [1, 2])
def test_a_changed_library_gait_is_solved_again(quick_library, tmp_path, K):
    """A's gait.yaml with its `transitions.maxiter` raised from 2 to 3: the cached solve is stale,
    so the transition is solved again, with 3 iterations a homotopy step."""
    out, rows = quick_library
    lib = tmp_path / "lib"
    shutil.copytree(out, lib)
    first = _solve(lib, rows, K)
    keys = [runio.read_yaml(t.folder / runio.GAIT_YAML)["transition"]["key"] for t in first]
    assert [t.config.optimiser.stages[-1].maxiter for t in first] == [2] * K
    path = lib / rows[0.9]["folder"] / runio.GAIT_YAML
    record = runio.read_yaml(path)
    record["config"]["transitions"]["maxiter"] = 3
    runio.write_yaml(path, record)
    before = _stamps(first)
    again = _solve(lib, rows, K)
    stamps = _stamps(again)
    assert all(a != b for a, b in zip(stamps, before))  # every step written again
    assert [t.config.optimiser.stages[-1].maxiter for t in again] == [3] * K
    assert all(runio.read_yaml(t.folder / runio.GAIT_YAML)["transition"]["key"] != k
               for t, k in zip(again, keys))


def test_a_chain_reports_each_candidate_its_homotopy_steps_and_its_outcome(quick_library,
                                                                          tmp_path, capsys):
    """0.9 → 1.0 m/s in the quick library (one homotopy step a solve), solved here into a copy
    without its cache: a line for the change, and for candidate 1 (one step) its start, its
    homotopy step and its outcome, in that order; solved again, it is read from the cache."""
    out, rows = quick_library
    lib = tmp_path / "lib"
    shutil.copytree(out, lib, ignore=shutil.ignore_patterns(transitions.FOLDER))
    settings = gt.load_run(lib / rows[0.9]["folder"])[0].transitions
    chains.chain(lib, 0.9, 1.0, rows, settings, workers=1)
    err = capsys.readouterr().err.splitlines()
    assert err[0] == "transitions 0.9 → 1 m/s: 3 candidates, the first feasible taken"
    head = re.escape("transitions 0.9 → 1 m/s, candidate 1/3: one step: ")
    figures = r"J = \S+, worst violation \S+ tolerances, [\d.]+ s"
    patterns = ("solving", rf"homotopy step 1/1 \(T = [\d.]+ s\): {figures}",
                r"(in)?feasible, J = \S+, [\d.]+ s(: .+)?")
    found = [next(i for i, line in enumerate(err) if re.fullmatch(head + p, line))
             for p in patterns]
    assert found == sorted(found)
    assert any(re.fullmatch(r"transitions 0.9 → 1 m/s, candidate 2/3: 3 steps: homotopy step "
                            rf"1/1 \(from [AB]'s gait\): {figures}", line) for line in err)
    chains.chain(lib, 0.9, 1.0, rows, settings, workers=1)
    err = capsys.readouterr().err.splitlines()
    assert any(re.fullmatch(head + r"(in)?feasible, J = \S+, read from the cache(: .+)?", line)
               for line in err)
    assert not any("homotopy step" in line for line in err)
