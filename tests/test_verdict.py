"""The nominal verdict on its own (metrics.check, passed, worst, per_step's judged friction,
summary's limits) and the campaign's boundary search (stress._Search, share_passes), on made-up
figures and on one real walk whose recorded figures are changed: each limit at, just inside and
just outside its bound, n/a, inclusive against exclusive. The survival tiers: test_recovery.py."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from mjgait.campaigns import stress, stress_axes
from mjgait.design.gait import Gait
from mjgait.physics import model as md
from mjgait.sim import metrics
from mjgait.sim import simulate as sm

BASELINE = Path(__file__).parent / "baseline"


def test_check_is_inclusive_absolute_when_asked_and_n_a_for_none():
    assert metrics.check(0.9, 0.9)["ok"] is True
    assert metrics.check(np.nextafter(0.9, 1.0), 0.9)["ok"] is False
    assert metrics.check(-5.0, 0.9)["ok"] is True  # signed: only the upper bound
    assert metrics.check(-0.9, 0.9, absolute=True)["ok"] is True
    assert metrics.check(-0.9000001, 0.9, absolute=True)["ok"] is False
    assert metrics.check(None, 0.9) == {"value": None, "limit": 0.9, "ok": None}


def test_passed_needs_the_walk_and_every_check():
    ok, bad, na = ({"ok": True}, {"ok": False}, {"ok": None})
    assert metrics.passed(True, {"a": ok, "b": na}) is True
    assert metrics.passed(True, {"a": ok, "b": na}, strict=True) is False
    assert metrics.passed(True, {"a": ok, "b": bad}) is False
    assert metrics.passed(False, {"a": ok}) is False
    assert metrics.passed(True, {}) is True


def test_worst_leaves_out_the_exempt_steps():
    steps = [{"step": k, "x": x} for k, x in enumerate([0.1, 0.9, 0.3], start=1)]
    assert metrics.worst(steps, "x") == 0.9
    assert metrics.worst(steps, "x", exempt=(2,)) == 0.3
    assert metrics.worst(steps, "x", exempt=(1, 2, 3)) is None


@pytest.fixture(scope="module")
def walk(rabbit):
    """A real 6-step walk of the reference gait, its raw samples and what judges them."""
    gait = Gait.load(BASELINE)
    model = md.build(rabbit.robot)
    r = sm.simulate(rabbit, gait, steps=6, progress=False, model=model)
    assert r.summary["passed"]
    outcome = metrics.Outcome(fell=False, reason="", fall_step=None, fall_t=None,
                              start_t=rabbit.simulation.impact_duration,
                              start_state=sm.pre_impact_start(gait, 0.0), clock="phase",
                              perturb=0.0, steps_asked=6)
    return r, model, gait, outcome


def _judged(rabbit, walk, physics=None):
    r, model, gait, outcome = walk
    raw = r if physics is None else dataclasses.replace(r, physics=physics)
    steps = metrics.per_step(raw, model, gait, rabbit, outcome)
    return steps, metrics.summary(steps, raw, model, gait, rabbit, outcome)


@pytest.mark.parametrize("column, judged", [(0, True), (1, False)])
def test_single_support_friction_is_judged_and_the_strike_peak_is_not(rabbit, walk, column,
                                                                     judged):
    """The loop's per-step peaks (physics columns: single support, the impact's physics steps):
    a single-support peak at 0.95 μ in step 3 fails the verdict's friction (0.9 μ); the impact's
    transient peak is reported, not judged (metrics.py). At the limit itself it passes."""
    mu, limit = rabbit.problem.mu, rabbit.simulation.max_friction_ratio
    physics = walk[0].physics.copy()
    physics[2, column] = 0.95 * mu
    steps, s = _judged(rabbit, walk, physics)
    key = "friction_single_support" if column == 0 else "friction_strike_peak"
    assert steps[2][key] == pytest.approx(0.95)
    assert (steps[2]["friction_peak"] == pytest.approx(0.95)) is judged
    assert s["checks"]["friction_of_mu"]["ok"] is (not judged) and s["passed"] is (not judged)
    physics[2, column] = limit * mu
    assert _judged(rabbit, walk, physics)[1]["passed"]


def test_an_unloaded_stance_foot_fails_the_walk(rabbit, walk):
    physics = walk[0].physics.copy()
    physics[4, 2] = 1  # one physics step of single support below min_stance_load
    steps, s = _judged(rabbit, walk, physics)
    assert steps[4]["unloaded_steps"] == 1 and s["checks"]["unloaded_steps"]["ok"] is False
    assert not s["passed"]


def test_saturations_are_counted_not_judged(rabbit, walk):
    physics = walk[0].physics.copy()
    physics[1, 3], physics[1, 4] = 7, 2
    steps, s = _judged(rabbit, walk, physics)
    assert steps[1]["saturations"] == 9 and steps[1]["saturations_impact"] == 2
    assert s["saturations"] == 9 + int(walk[0].physics[:, 3:].sum()) and s["passed"]


def _shifted(rabbit, walk, key, value):
    """summary of the walk's per-step figures with `key` of every step set to `value`."""
    r, model, gait, outcome = walk
    steps = [{**s, key: value} for s in metrics.per_step(r, model, gait, rabbit, outcome)]
    return metrics.summary(steps, r, model, gait, rabbit, outcome)


@pytest.mark.parametrize("key, check, limit, absolute", [
    ("duration_error", "duration_error_settled", "max_duration_error", True),
    ("length_error", "length_error_settled", "max_length_error", True),
    ("step_error", "step_error_last5", "max_step_error", False),
    ("orbit_error_q_rms", "orbit_error_q_settled", "max_orbit_error_q", False),
    ("orbit_error_dq_rms", "orbit_error_dq_settled", "max_orbit_error_dq", False),
    ("slip", "slip_per_step", "max_slip", False),
    ("swing_load", "swing_load", "max_swing_load", False)])
def test_each_limit_at_and_just_outside_its_bound(rabbit, walk, key, check, limit, absolute):
    bound = getattr(rabbit.simulation, limit)
    for value, ok in ((bound, True), (bound * (1 + 1e-6) + 1e-12, False)):
        s = _shifted(rabbit, walk, key, value)
        assert s["checks"][check]["ok"] is ok and s["passed"] is ok, (key, value)
    if absolute:
        assert _shifted(rabbit, walk, key, -bound)["checks"][check]["ok"] is True
        assert _shifted(rabbit, walk, key, -bound * 1.001)["checks"][check]["ok"] is False


def test_a_walk_too_short_to_settle_is_n_a_not_failed(rabbit, walk):
    r, model, gait, outcome = walk
    steps = metrics.per_step(r, model, gait, rabbit, outcome)[:4]
    s = metrics.summary(steps, r, model, gait, rabbit, dataclasses.replace(outcome,
                                                                             steps_asked=4))
    assert s["checks"]["duration_error_settled"]["ok"] is None and s["passed"]
    s = metrics.summary(steps, r, model, gait, rabbit, outcome)  # 6 asked, 4 walked
    assert not s["passed"] and s["verdict"] == "fell"


AXIS = stress_axes.Axis("--push", "N·s", 1.0, 16.0, 0.5)


def _search(truth, axis=AXIS, top=16.0, probes=3):
    """Run a _Search to its end against the pass/fail rule `truth` (magnitude → bool)."""
    s = stress._Search(axis, axis.resolution, top, probes)
    rounds = 0
    while probes_ := s.probes():
        for a in probes_:
            s.results[a] = truth(a)
        rounds += 1
        assert rounds < 100, "the search does not end"
    return s, rounds


@pytest.mark.parametrize("boundary", [0.3, 1.0, 5.3, 15.9, 40.0])
def test_the_search_brackets_then_bisects_to_its_resolution(boundary):
    """The ladder first·2^j up to top, then bisection: the survived boundary is a probed
    magnitude that passed, below the smallest that failed, within one resolution of it."""
    s, rounds = _search(lambda a: a <= boundary)
    lo, hi = s.bounds()
    assert {0.0, 1.0, 2.0, 4.0, 8.0, 16.0} <= set(s.results)  # the whole ladder, first
    if boundary >= 16.0:
        assert (lo, hi, rounds) == (16.0, None, 1)
        return
    assert s.results[lo] and not s.results[hi] and lo <= boundary < hi
    assert hi - lo <= AXIS.resolution


def test_a_whole_number_axis_bisects_in_whole_steps():
    axis = stress_axes.AXES["delay"]
    s, _ = _search(lambda a: a <= 13, axis=axis, top=128.0)
    assert s.bounds() == (13.0, 14.0) and all(float(a).is_integer() for a in s.results)


@pytest.mark.parametrize("passed, n, share, ok", [(9, 10, 0.9, True), (8, 10, 0.9, False),
                                                  (10, 10, 1.0, True), (3, 4, 0.9, False),
                                                  (4, 4, 0.9, True), (2, 3, 0.6, True),
                                                  (7, 10, 0.7, True), (6, 10, 0.7, False)])
def test_a_seeded_magnitude_passes_by_its_share_rounded_up(passed, n, share, ok):
    verdicts = [True] * passed + [False] * (n - passed)
    assert stress.share_passes("noise", verdicts, share) is ok
    assert stress.share_passes("push_forward", verdicts, share) is (passed == n)
    assert math.ceil(share * n - 1e-9) <= n


def test_the_first_probes_are_the_ladder_once():
    s = stress._Search(AXIS, AXIS.resolution, 16.0, 3)
    assert s.probes() == [1.0, 2.0, 4.0, 8.0, 16.0]  # first·2^j below top, then top, once
    s = stress._Search(AXIS, AXIS.resolution, 12.0, 3)
    assert s.probes() == [1.0, 2.0, 4.0, 8.0, 12.0]


def test_the_interior_probes_split_the_bracket_evenly():
    """After the ladder, `probes` interior points split (lo, hi) into probes + 1 equal parts."""
    s = stress._Search(AXIS, AXIS.resolution, 16.0, 3)
    for a in s.probes():
        s.results[a] = a <= 5.3
    assert s.bounds() == (4.0, 8.0)
    assert s.probes() == [5.0, 6.0, 7.0]


def test_the_search_stops_when_the_bracket_is_its_resolution():
    """A bracket as wide as the resolution is final (inclusive): not bisected again."""
    axis = stress_axes.Axis("--push", "N·s", 1.0, 16.0, 1.0)
    s, _ = _search(lambda a: a <= 1.5, axis=axis)
    assert s.bounds() == (1.0, 2.0)
    s, _ = _search(lambda a: a <= 5.3)  # resolution 0.5: stops at the first bracket ≤ 0.5
    lo, hi = s.bounds()
    assert AXIS.resolution / 4 < hi - lo <= AXIS.resolution


def test_a_whole_number_axis_probes_no_magnitude_twice():
    s = stress._Search(stress_axes.AXES["delay"], 1.0, 128.0, 3)
    s.started = True
    s.results.update({12.0: True, 14.0: False})
    assert s.probes() == [13.0]  # 12.5 and 13.5 round onto 12 and 14, already walked


def test_bounds_ignore_a_pass_above_the_first_failure():
    s = stress._Search(AXIS, AXIS.resolution, 16.0, 3)
    s.results.update({1.0: True, 2.0: False, 3.0: True, 4.0: False})
    assert s.bounds() == (1.0, 2.0)
    assert not stress.monotonic(s.results)
    assert stress.monotonic({0.0: True, 1.0: True, 2.0: False, 4.0: False})
    assert not stress.monotonic({0.0: True, 2.0: False, 3.0: True, 4.0: False})
    assert stress.monotonic({0.0: True, 1.0: True})


def _outcome(verdict="walked", steps=20, survived=True):
    return stress.Outcome(survived=survived, regulated=survived, verdict=verdict, reason="",
                          steps=steps, duration_error_settled=0.0, length_error_settled=0.0,
                          friction_outside=0.5, slip_outside=0.0, recovered=survived,
                          cost={"clearance_min": 0.01, "sliding": 0.001})


def test_first_passage_is_the_mean_steps_of_the_falls():
    assert stress.first_passage([_outcome(), _outcome()]) is None
    falls = [_outcome("fell", 4, False), _outcome("fell", 8, False), _outcome(steps=40)]
    assert stress.first_passage(falls) == 6.0


def test_each_step_s_figures_from_the_samples(rabbit, walk):
    """per_step's figures recomputed here from the walk's own samples and sections: durations
    and errors between sections, the step lengths adding up to the stance foot's travel, the
    work and the cost of transport, the torque peak, the mid-step clearance, the orbit and trunk
    errors over each step's samples."""
    r, model, gait, outcome = walk
    steps = metrics.per_step(r, model, gait, rabbit, outcome)
    assert [s["step"] for s in steps] == list(range(1, 7))
    sections = np.vstack([outcome.start_state, r.impact_state])
    x_star = np.concatenate([gait.q[-1], gait.dq[-1]])
    touchdowns = np.concatenate([[0.0], r.touchdown_t])
    L = metrics.gait_step_length(model, gait)
    assert L == pytest.approx(float(md.points(model, gait.q[-1])[-1, 0]) + model.foot_radius
                              * (gait.q[-1, 0] - gait.q[0, 0]), abs=1e-12)
    weight = model.total_mass * model.gravity
    ends = []
    for k, s in enumerate(steps, start=1):
        d = sections[k] - sections[k - 1]
        assert s["duration"] == pytest.approx(touchdowns[k] - touchdowns[k - 1], abs=1e-12)
        assert s["t_start"] == touchdowns[k - 1] and s["t_touchdown"] == touchdowns[k]
        assert s["t_end"] == r.impact_t[k - 1]
        assert s["duration_error"] == pytest.approx(s["duration"] / gait.T - 1, abs=1e-12)
        assert s["length_error"] == pytest.approx(s["length"] / L - 1, abs=1e-12)
        assert s["step_error"] == pytest.approx(np.linalg.norm(d), abs=1e-12)
        assert s["step_error_q"] == pytest.approx(np.linalg.norm(d[:5]), abs=1e-12)
        assert s["step_error_dq"] == pytest.approx(np.linalg.norm(d[5:]), abs=1e-12)
        e = sections[k] - x_star
        assert s["impact_error"] == pytest.approx(np.linalg.norm(e), abs=1e-12)
        assert s["impact_error_q"] == pytest.approx(np.linalg.norm(e[:5]), abs=1e-12)
        assert s["impact_error_dq"] == pytest.approx(np.linalg.norm(e[5:]), abs=1e-12)
        assert 0.49 < s["length"] < 0.51 and s["slip"] == s["skid"] + s["sliding"]
        assert s["cot"] == pytest.approx(s["work"] / (weight * s["length"]), rel=1e-12)
        # the step's samples: from the end of the impact before it to the end of its own
        start = outcome.start_t if k == 1 else r.impact_t[k - 2]
        a = int(np.searchsorted(r.t, start))
        c = min(int(np.searchsorted(r.t, r.impact_t[k - 1])), len(r.t) - 1)
        b = a + int(np.flatnonzero(r.stance[a:] != r.stance[a])[0]) - 1  # its touchdown
        ends.append((a, c))
        assert s["length"] == r.stance_foot[c, 0] - r.stance_foot[a, 0]
        power = np.abs(r.tau[a:c + 1] * r.dq[a:c + 1, 1:]).sum(axis=1)
        assert s["work"] == pytest.approx(np.trapezoid(power, r.t[a:c + 1]), rel=1e-12)
        assert s["torque_peak"] == np.abs(r.tau[a:c + 1]).max()
        frac = (r.t[a:b + 1] - r.t[a]) / (r.t[b] - r.t[a])
        middle = r.swing_height[a:b + 1][(frac >= 0.1) & (frac <= 0.9)]
        assert s["clearance"] == middle.min() and 0.005 < s["clearance"] < 0.05
        dq_err = np.linalg.norm(r.dq[a:b + 1] - r.dq_ref[a:b + 1], axis=1)
        assert s["orbit_error_dq_rms"] == pytest.approx(np.sqrt(np.mean(dq_err**2)), rel=1e-12)
        assert s["orbit_error_dq_max"] == dq_err.max()
        q_err = np.linalg.norm(r.q[a:b + 1] - r.q_ref[a:b + 1], axis=1)
        assert s["orbit_error_q_rms"] == pytest.approx(np.sqrt(np.mean(q_err**2)), rel=1e-12)
        trunk = md.theta(r.q[a:c + 1])[:, 2] - md.theta(r.q_ref[a:c + 1])[:, 2]
        assert s["trunk_error"] == np.abs(trunk).max()
        new = 1 - int(r.stance[a])
        assert s["swing_load"] == r.foot_force[a:b, new, 1].max(initial=0.0)
    travel = r.stance_foot[ends[-1][1], 0] - r.stance_foot[ends[0][0], 0]
    assert sum(s["length"] for s in steps) == pytest.approx(travel, abs=1e-9)
    assert all(c == a_next for (_, c), (a_next, _) in zip(ends, ends[1:]))  # they tile the walk
    summary = metrics.summary(steps, r, model, gait, rabbit, outcome)
    last = steps[-5:]
    assert summary["duration_error_settled"] == pytest.approx(
        np.mean([s["duration_error"] for s in last]), abs=1e-15)
    assert summary["step_error_last5"] == pytest.approx(
        np.mean([s["step_error"] for s in last]), abs=1e-15)
    assert summary["speed"] == pytest.approx(travel / r.touchdown_t[5], rel=1e-9)
    assert summary["length_mean"] == pytest.approx(travel / 6, rel=1e-9)
    assert summary["cot"] == pytest.approx(sum(s["work"] for s in steps) / (weight * travel))
    assert summary["clearance_min"] == min(s["clearance"] for s in steps)
    assert summary["torque_peak"] == max(s["torque_peak"] for s in steps)


def test_the_decay_rate_is_the_error_s_geometric_rate():
    """‖x_k − x_∞‖ = c λ^k down to its floor: rate λ from the steps above three settled step
    errors; too few steps, or too few above the floor, give None."""
    k = np.arange(16)
    dist = 0.5 * 0.6**k
    states = np.zeros((16, 10))
    states[:, 0] = dist
    states[-5:, 0] = 0.0  # the settled x_∞
    errors = np.abs(np.diff(states[:, 0]))
    errors[-5:] = 1e-6
    rate, n = metrics.decay_rate(states, errors)
    assert rate == pytest.approx(0.6, rel=1e-9) and n == 11
    assert metrics.decay_rate(states[:10], errors[:9]) == (None, 0)  # fewer than 10 steps
    flat = np.zeros((16, 10))
    assert metrics.decay_rate(flat, np.full(15, 1e-3))[0] is None  # nothing above the floor


def test_a_walk_with_no_step_has_its_figures_n_a(rabbit, walk):
    """A walk that fell in its first step: no settled figure, no speed, no cost of transport,
    nothing counted; the verdict fails."""
    r, model, gait, outcome = walk
    fell = dataclasses.replace(outcome, fell=True, reason="a link touched the floor",
                               fall_step=1)
    s = metrics.summary([], r, model, gait, rabbit, fell)
    assert (s["verdict"], s["reason"], s["passed"], s["steps"]) == (
        "fell", "a link touched the floor", False, 0)
    assert s["speed"] == 0.0 and s["cot"] is None and s["decay_rate"] is None
    assert s["unloaded_steps"] == 0 and s["impact_error_last"] is None
    assert s["checks"]["friction_of_mu"]["ok"] is None
    steps = metrics.per_step(r, model, gait, rabbit, outcome)
    assert metrics.summary(steps, r, model, gait, rabbit, outcome)["impact_error_last"] == \
        steps[-1]["impact_error"] and metrics.summary(steps, r, model, gait, rabbit,
                                                      outcome)["reason"] == ""


def test_the_growth_compares_the_last_five_with_the_five_before_them():
    """Of a 25-step walk: the mean error of steps 21–25 over that of 16–20, the steps before
    those left out."""
    errors = [0.01] * 10 + [1.0] * 5 + [0.05] * 5 + [0.075] * 5
    _, growth = metrics.recovery([0.5] * 25, [0.5] * 25, errors, 0, 1e-3)
    assert growth == pytest.approx(1.5)


def test_a_spread_is_relative_to_the_mean_s_size():
    assert metrics.spread([-1.0, -1.01]) == pytest.approx(0.01 / 1.005)
    assert metrics.spread([0.0, 0.0]) == math.inf
    assert metrics.spread([0.5, 0.5]) == 0.0


def test_steps_to_recover_at_its_bounds():
    """Five steps after the disturbance are enough to tell; a step exactly at the tolerance is
    on the cycle, one as far below the mean beyond it is not."""
    def steps(durations):
        return [{"step": k + 1, "duration": d, "length": 0.5} for k, d in enumerate(durations)]

    assert metrics.steps_to_recover(steps([0.5] * 8), 3, 0.01) == 1  # five after step 3
    mean = 0.5
    on = steps([0.5] * 3 + [mean * 1.01] + [mean] * 4)  # the mean moves by 1/5 of its 1 %
    assert metrics.steps_to_recover(on, 3, 0.0125) == 1
    below = steps([0.5] * 3 + [mean * 0.98] + [mean] * 10)
    assert metrics.steps_to_recover(below, 3, 0.01) == 2


def test_the_pace_is_judged_both_ways_and_recovered_needs_both_limits(rabbit):
    """regulated: the settled duration and length within ±survival_error (a slow walk fails as
    a fast one does); `recovered`: the cycle's spread and its error's growth, both."""
    err = rabbit.simulation.survival_error
    good = [{"step": k + 1, "duration": 0.5, "length": 0.5, "step_error": 1e-3,
             "friction_peak": 0.5, "slip": 1e-5, "unloaded_steps": 0, "saturations": 0,
             "clearance": 0.02, "trunk_error": 1e-3} for k in range(20)]

    def verdict(steps, duration=0.0, length=0.0):
        summary = {"verdict": "walked", "duration_error_settled": duration,
                   "length_error_settled": length}
        return metrics.survival(summary, steps, rabbit, metrics.Window())

    for d, l in ((-1.01 * err, 0.0), (0.0, -1.01 * err), (1.01 * err, 0.0)):
        v = verdict(good, d, l)
        assert v["survived"] and not v["regulated"], (d, l)
    assert verdict(good, -err, err)["regulated"]
    assert verdict(good)["recovered"]
    spread = [dict(s, duration=0.5 + 0.01 * (s["step"] % 2)) for s in good]
    assert not verdict(spread)["recovered"]
    growing = [dict(s, step_error=1e-3 if s["step"] <= 15 else 0.1) for s in good]
    assert not verdict(growing)["recovered"]


def _step_samples(r, outcome, k: int) -> tuple[int, int, int]:
    """(a, b, c) of step k: its first sample after the impact before it, its touchdown, its
    first sample after its own impact (as test_each_step_s_figures finds them)."""
    start = outcome.start_t if k == 1 else r.impact_t[k - 2]
    a = int(np.searchsorted(r.t, start))
    c = min(int(np.searchsorted(r.t, r.impact_t[k - 1])), len(r.t) - 1)
    b = a + int(np.flatnonzero(r.stance[a:] != r.stance[a])[0]) - 1
    return a, b, c


def _per_step(rabbit, walk, **changed):
    r, model, gait, outcome = walk
    return metrics.per_step(dataclasses.replace(r, **changed), model, gait, rabbit, outcome)


def test_the_strike_impulse_ratio_is_over_the_impact_s_samples(rabbit, walk):
    """friction_strike_impulse: |Σ Fx| / Σ Fz / μ of the new stance foot from the touchdown to
    the end of its impact, as measured by the loop."""
    r, _, _, outcome = walk
    steps = _per_step(rabbit, walk)
    for k, s in enumerate(steps, start=1):
        a, b, c = _step_samples(r, outcome, k)
        F = r.foot_force[b:c, 1 - int(r.stance[a])].sum(axis=0)
        assert s["friction_strike_impulse"] == pytest.approx(
            abs(F[0]) / F[1] / rabbit.problem.mu, rel=1e-12)


def test_the_impulse_ratio_of_a_foot():
    """|Σ Fx| / Σ Fz, a backward impulse as a forward one; an unpressed foot: inf."""
    assert metrics._impulse_ratio(np.array([[-3.0, 10.0], [-1.0, 10.0]])) == pytest.approx(0.2)
    assert metrics._impulse_ratio(np.array([[0.1, 0.3], [0.0, 0.2]])) == pytest.approx(0.2)
    assert metrics._impulse_ratio(np.array([[1.0, 0.0]])) == math.inf
    assert metrics._impulse_ratio(np.array([[0.0, 0.0]])) == math.inf  # not 0 / 0


def test_a_foot_is_loaded_above_one_newton_in_the_verdict_and_the_loop():
    """metrics.friction_ratio: no ratio at or below LOADED (1 N); the walk loop's copy
    (engine.friction_peak) gives the feet's larger one, −1 for none."""
    from mjgait.sim import engine

    force = np.array([[[3.0, 1.5], [0.2, 1.0]], [[-0.5, 0.25], [9.0, 0.0]],
                      [[-1.0, 4.0], [2.0, 2.0]]])
    ratio = metrics.friction_ratio(force)
    assert ratio[0, 0] == 2.0 and np.isnan(ratio[[0, 1, 1], [1, 0, 1]]).all()
    assert ratio[2].tolist() == [0.25, 1.0]
    for each, pair in zip(ratio, force):
        want = np.nanmax(each) if np.isfinite(each).any() else -1.0
        assert engine.friction_peak(pair) == want


def test_the_mid_step_window_includes_its_ends():
    s = np.array([0.0, 0.0999, 0.1, 0.5, 0.9, 0.9001, 1.0])
    assert metrics.mid_step(s).tolist() == [False, False, True, True, True, False, False]


def test_a_figure_over_no_samples_is_zero():
    assert metrics._rms_max(np.zeros((0, 5))) == (0.0, 0.0)
    assert metrics._rms_max(np.array([[3.0, 4.0, 0, 0, 0], [0.0] * 5])) == (
        pytest.approx(math.sqrt(12.5)), 5.0)


def test_the_windows_of_the_torque_peak_skid_and_sliding(rabbit, walk):
    """A spike in one sample: the torque peak of step k is over a…c (ends included), the skid
    the new stance foot's path over b…c, the sliding the stance foot's over a…b; a sample just
    outside a window is not in it (a hip moved at one sample moves both feet's x there)."""
    r, _, _, outcome = walk
    k = 3
    a, b, c = _step_samples(r, outcome, k)
    plain = _per_step(rabbit, walk)
    for j, in_k in ((a, True), (c, True), (c + 1, False)):
        tau = r.tau.copy()
        tau[j, 1] = 1e4
        steps = _per_step(rabbit, walk, tau=tau)
        assert (steps[k - 1]["torque_peak"] == 1e4) is in_k, j
    for j, key, in_k in ((b, "skid", True), (c, "skid", True), (c + 1, "skid", False),
                         (b - 1, "skid", False), (a, "sliding", True), (b, "sliding", True),
                         (b + 1, "sliding", False), (a - 1, "sliding", False)):
        qpos = r.qpos.copy()
        qpos[j, 0] += 1e-3
        moved = _per_step(rabbit, walk, qpos=qpos)[k - 1][key] != plain[k - 1][key]
        assert moved is in_k, (key, j - a)


def test_a_step_of_no_length_has_no_cost_of_transport(rabbit, walk):
    r, _, _, outcome = walk
    a, _, c = _step_samples(r, outcome, 2)
    foot = r.stance_foot.copy()
    foot[c] = foot[a]
    steps = _per_step(rabbit, walk, stance_foot=foot)
    assert steps[1]["length"] == 0.0 and steps[1]["cot"] is None


def test_a_log_that_ends_inside_the_last_impact(rabbit, walk):
    """A walk whose log stops after its last touchdown but before that impact ended (a fall
    ends the log): the last step ends at the last sample."""
    r, model, gait, outcome = walk
    _, b, _ = _step_samples(r, outcome, 6)
    K = b + 3
    cut = {f.name: getattr(r, f.name)[:K] for f in dataclasses.fields(r)
           if isinstance(getattr(r, f.name), np.ndarray) and len(getattr(r, f.name)) == len(r.t)}
    short = dataclasses.replace(r, **cut)
    assert short.impact_t[-1] > short.t[-1]
    steps = metrics.per_step(short, model, gait, rabbit, outcome)
    a, _, _ = _step_samples(r, outcome, 6)
    assert steps[-1]["length"] == short.stance_foot[K - 1, 0] - short.stance_foot[a, 0]


def test_one_step_and_five_steps_are_summarised(rabbit, walk):
    """A walk of one step has a speed and a cost of transport; of five, its settled figures
    (the means of all five)."""
    r, model, gait, outcome = walk
    steps = metrics.per_step(r, model, gait, rabbit, outcome)
    one = metrics.summary(steps[:1], r, model, gait, rabbit,
                          dataclasses.replace(outcome, steps_asked=1))
    assert one["speed"] == pytest.approx(steps[0]["length"] / r.touchdown_t[0])
    assert one["cot"] == pytest.approx(steps[0]["work"] / (
        model.total_mass * model.gravity * steps[0]["length"]))
    five = metrics.summary(steps[:5], r, model, gait, rabbit,
                           dataclasses.replace(outcome, steps_asked=5))
    assert five["duration_error_settled"] == pytest.approx(
        np.mean([s["duration_error"] for s in steps[:5]]))
    fell = metrics.summary([], r, model, gait, rabbit, dataclasses.replace(outcome, fell=True))
    assert fell["decay_steps_fitted"] == 0 and fell["speed"] == 0.0


def test_the_outcome_and_the_window_are_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        metrics.Window().first = 2
    outcome = metrics.Outcome(fell=False, reason="", fall_step=None, fall_t=None, start_t=0.0,
                              start_state=np.zeros(10), clock="phase", perturb=0.0,
                              steps_asked=1)
    with pytest.raises(dataclasses.FrozenInstanceError):
        outcome.fell = True


def _cycle(durations, friction=None):
    return [{"step": k + 1, "duration": d, "length": 0.5, "step_error": 1e-3,
             "friction_peak": 0.5 if friction is None else friction[k], "slip": 1e-5,
             "unloaded_steps": 0, "saturations": 0, "clearance": 0.02, "trunk_error": 1e-3}
            for k, d in enumerate(durations)]


def test_an_undisturbed_window_judges_from_the_first_step():
    """Window(): the cost over every step from step 1, the steps to recover counted from the
    start (an off first step: 2)."""
    steps = _cycle([0.6] + [0.5] * 9, friction=[0.8] + [0.5] * 9)
    cost = metrics.cost(steps, metrics.Window(), 0.01, 1e-3)
    assert cost["friction_of_mu"] == 0.8 and cost["steps_to_recover"] == 2


def test_the_cycle_spread_is_the_last_five_steps():
    """Steps far off before the last five do not count; the last five alone are the cycle."""
    durations = [0.5] * 5 + [0.7, 0.3] * 5 + [0.5] * 5
    spread, _ = metrics.recovery(durations, [0.5] * 20, [1e-3] * 20, 0, 1e-3)
    assert spread == 0.0
    spread, _ = metrics.recovery([0.5] * 20, durations, [1e-3] * 20, 0, 1e-3)  # the lengths'
    assert spread == 0.0


def test_a_step_exactly_at_the_tolerance_is_on_the_cycle():
    steps = [{"step": k + 1, "duration": d, "length": 0.5}
             for k, d in enumerate([0.5] * 3 + [0.625] + [0.5] * 5)]
    assert metrics.steps_to_recover(steps, 3, 0.25) == 1  # 0.625 / 0.5 − 1 = 0.25 exactly
    assert metrics.steps_to_recover(steps, 3, 0.2) == 2


def test_the_decay_fit_s_edges():
    """From ten steps on; x_∞ any point (not the origin); an error at exactly three settled step
    errors is not below the floor (six would be); three decaying steps are enough for a fit."""
    e = 2.0**-20  # exact in binary: the floor 3e too
    off = np.linspace(1.0, 2.0, 10)  # x_∞ away from the origin
    dist = [0.5, 0.25, 0.125, 4 * e, 3 * e, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    states = off + np.outer(dist, np.eye(10)[0])
    errors = np.full(10, e)
    rate, n = metrics.decay_rate(states, errors)  # ten errors: the fewest that fit
    assert n == 5 and rate == pytest.approx(np.exp(np.polyfit(np.arange(5), np.log(dist[:5]),
                                                              1)[0]))
    dist[3] = 0.0  # below the floor from step 3: three steps fitted
    rate, n = metrics.decay_rate(off + np.outer(dist, np.eye(10)[0]), errors)
    assert n == 3 and rate is not None
