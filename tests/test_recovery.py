"""The survival verdict on its own (metrics.recovery, recovered, steps_to_recover, cost,
survival), on made-up per-step figures: each limit at, just inside and just outside its bound,
n/a where the walk is too short, each tier; then on MuJoCo walks, that a disturbed walk ends once
it has recovered, that walking it three times as long keeps it settled, and that a walk that only
has not fallen yet (a slope whose steps slow) does not survive; a campaign's cost per magnitude
and its monotonic flag."""

from __future__ import annotations

import dataclasses

from pathlib import Path

import numpy as np
import pytest

from mjgait.campaigns import stress
from mjgait.sim import disturb, metrics
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

BASELINE = Path(__file__).parent / "baseline"
W = metrics.Window
TOL = 0.01


def _steps(n: int, duration=0.5, length=0.5, error=1e-3, **per_step) -> list[dict]:
    """n made-up steps: each key a constant or a list of n values."""
    base = {"duration": duration, "length": length, "step_error": error, "friction_peak": 0.5,
            "slip": 1e-5, "unloaded_steps": 0, "saturations": 0, "clearance": 0.02,
            "trunk_error": 1e-3, **per_step}
    return [{"step": k + 1, **{key: v[k] if isinstance(v, list) else v
                               for key, v in base.items()}} for k in range(n)]


def _summary(steps, fell=False, duration_error=0.0, length_error=0.0) -> dict:
    return {"verdict": "fell" if fell else "walked", "duration_error_settled": duration_error,
            "length_error_settled": length_error}


def _column(steps, key):
    return [s[key] for s in steps]


def _recovery(steps, last=0, floor=0.01):
    return metrics.recovery(_column(steps, "duration"), _column(steps, "length"),
                            _column(steps, "step_error"), last, floor)


@pytest.mark.parametrize("key", ["duration", "length"])
def test_the_cycle_spread_is_judged_inclusively_on_durations_and_lengths(key):
    """(max − min) / mean of the last five steps, for the durations and the lengths alike, the
    steps before them left out; recovered at the tolerance and inside it, not just outside."""
    values = [0.9] * 5 + [0.5, 0.5, 0.5, 0.505, 0.5]
    steps = _steps(10, **{key: values})
    settled, growth = _recovery(steps)
    assert settled == pytest.approx(0.005 / 0.501) and growth == pytest.approx(0.1)
    columns = (_column(steps, "duration"), _column(steps, "length"), _column(steps, "step_error"))
    for tolerance, ok in ((settled, True), (settled * 1.001, True),
                          (np.nextafter(settled, 0.0), False)):
        assert metrics.recovered(*columns, 0, tolerance, 0.01) is ok, tolerance


@pytest.mark.parametrize("after, ok", [(1.99, True), (2.0, True), (2.01, False)])
def test_a_growing_step_error_is_not_recovered(after, ok):
    """The last five steps' mean step error over the five before (above the floor): a ratio
    above metrics.GROWTH (2) grows, at it it does not."""
    assert metrics.GROWTH == 2.0
    errors = [0.05] * 5 + [0.05 * after] * 5
    steps = _steps(10, error=errors)
    assert _recovery(steps)[1] == pytest.approx(after)
    assert metrics.recovered([0.5] * 10, [0.5] * 10, errors, 0, TOL, 0.01) is ok


def test_an_error_below_the_floor_is_not_growing():
    """A settled walk's step error jitters at its noise: over the floor it does not grow."""
    errors = [1e-4] * 5 + [2e-4] * 5
    assert _recovery(_steps(10, error=errors), floor=0.01)[1] == pytest.approx(0.02)
    assert _recovery(_steps(10, error=errors), floor=1e-5)[1] == pytest.approx(2.0)


@pytest.mark.parametrize("n, last, measured", [(9, 0, False), (10, 0, True), (12, 8, False),
                                               (13, 8, True), (12, 3, True)])
def test_recovery_is_n_a_until_five_steps_follow_the_disturbance(n, last, measured):
    """Five steps after the disturbance's last, and ten in all (the five before them), or n/a."""
    settled, growth = _recovery(_steps(n), last=last)
    assert (settled is not None) is measured and (growth is not None) is measured
    assert metrics.recovered([0.5] * n, [0.5] * n, [1e-3] * n, last, TOL, 0.01) is measured


def test_steps_to_recover_counts_from_the_disturbance():
    """The first step from which every duration and length is within the tolerance of the last
    five's mean, counted from the disturbance's last step (1: the next step is on it)."""
    on = _steps(20)
    assert metrics.steps_to_recover(on, 3, TOL) == 1
    durations = [0.5] * 3 + [0.6, 0.55, 0.52, 0.5049] + [0.5] * 13
    assert metrics.steps_to_recover(_steps(20, duration=durations), 3, TOL) == 4  # from step 7
    lengths = [0.5] * 3 + [0.5] * 6 + [0.5052] + [0.5] * 10
    assert metrics.steps_to_recover(_steps(20, length=lengths), 3, TOL) == 8  # step 10 is off
    assert metrics.steps_to_recover(_steps(7), 3, TOL) is None  # four steps after it


def test_the_cost_is_the_worst_from_the_first_disturbed_step_on():
    """Steps before the disturbance count not; sliding and the counts add up, the rest are the
    worst of the steps (the least clearance)."""
    steps = _steps(6, friction_peak=[0.99, 0.5, 0.8, 0.6, 0.4, 0.4],
                   slip=[0.5, 0.0, 0.08, 0.001, 0.0, 0.0], unloaded_steps=[9, 0, 20, 4, 0, 0],
                   saturations=[7, 0, 100, 5, 0, 0], clearance=[0.0, 0.02, 0.01, 0.015, 0.02, 0.02],
                   trunk_error=[0.5, 0.0, 0.1, 0.05, 0.0, 0.0])
    c = metrics.cost(steps, W(first=3, last=3), TOL, 0.0005)
    assert c["friction_of_mu"] == 0.8 and c["slip_max"] == 0.08
    assert c["sliding"] == pytest.approx(0.081) and c["flight_time"] == pytest.approx(0.012)
    assert c["saturations"] == 105 and c["clearance_min"] == 0.01 and c["trunk_error_max"] == 0.1
    assert metrics.cost([], W(), TOL, 0.0005)["friction_of_mu"] is None


def _tiers(config, steps, window=W(), **summary):
    v = metrics.survival(_summary(steps, **summary), steps, config, window)
    return v["survived"], v["regulated"]


def test_the_tiers(rabbit):
    """survived needs no fall, the limits outside the exempt steps and a recovered cycle;
    regulated needs survived and the settled pace within survival_error, both n/a-strict."""
    sim = rabbit.simulation
    assert rabbit.stress.settle_tolerance == TOL
    good = _steps(20)
    assert _tiers(rabbit, good) == (True, True)
    assert _tiers(rabbit, good, fell=True) == (False, False)
    assert _tiers(rabbit, good, duration_error=sim.survival_error * 1.01) == (True, False)
    assert _tiers(rabbit, good, length_error=-sim.survival_error) == (True, True)
    assert _tiers(rabbit, good, duration_error=None) == (True, False)  # n/a fails regulated
    drifting = _steps(20, duration=list(np.linspace(0.5, 0.6, 20)))  # 2 % over the last five
    assert _tiers(rabbit, drifting) == (False, False)
    assert _tiers(rabbit, _steps(9)) == (False, False)  # too short to tell: n/a fails
    slid = _steps(20, slip=[0.0] * 2 + [0.08] + [0.0] * 17)
    assert _tiers(rabbit, slid) == (False, False)
    assert _tiers(rabbit, slid, W(first=3, last=3, exempt=(3,))) == (True, True)
    at_cone = _steps(20, friction_peak=[0.5] * 4 + [sim.max_friction_ratio] + [0.5] * 15)
    assert _tiers(rabbit, at_cone) == (True, True)  # the limit is inclusive
    over = _steps(20, friction_peak=[0.5] * 4 + [sim.max_friction_ratio + 1e-9] + [0.5] * 15)
    assert _tiers(rabbit, over) == (False, False)
    assert _tiers(rabbit, over, W(first=3, last=5, exempt=(3, 4, 5))) == (True, True)
    # a recovery judged only on steps after the disturbance: too few follow it
    assert _tiers(rabbit, good, W(first=3, last=16, exempt=(3,))) == (False, False)


@pytest.fixture(scope="module")
def gait() -> Gait:
    return Gait.load(BASELINE)


def test_a_disturbed_walk_ends_once_recovered_and_stays_so(rabbit, gait):
    """The pushed walk ends at its fewest steps once recovered; its recovery and cost are the
    same walked three times as long, whose last five steps are still on the cycle."""
    dist = disturb.Disturbance(push=10.0)
    fewest, most = sm.walk_length(rabbit, dist.window(rabbit.stress.rough_steps))
    assert (fewest, most) == (20, 3 + 40)
    r = sm.simulate(rabbit, gait, progress=False, disturbance=dist)
    v = r.summary["survival"]
    assert v["survived"] and fewest <= len(r.steps) < most
    long = sm.simulate(rabbit, gait, steps=3 * len(r.steps), progress=False, disturbance=dist)
    lv = long.summary["survival"]
    assert lv["survived"] and lv["checks"]["cycle_spread"]["value"] <= TOL
    for key in ("friction_of_mu", "saturations", "trunk_error_max"):
        assert lv["cost"][key] == v["cost"][key], key  # the same walk, the later steps settled
    assert lv["cost"]["steps_to_recover"] == pytest.approx(v["cost"]["steps_to_recover"], abs=3)


def test_a_slope_walk_that_has_not_fallen_yet_does_not_survive(rabbit, gait):
    """Uphill at 1.21° the default gait without its regulator slows step by step, from 0.5 s toward 1.5 s a step: 20
    steps of it do not fall, within the friction and slip limits (the verdict before issue 28
    called that survived), but its last five steps are not one cycle. Walked on until it
    recovers, it stalls, or settles on a cycle near three times the design's step: survived at
    best, never regulated."""
    dist = disturb.Disturbance(slope=1.21)
    rabbit = dataclasses.replace(rabbit, simulation=dataclasses.replace(
        rabbit.simulation, speed_gain=0.0, placement_at=0.0))  # without the regulator and
    #                                                            the foot placement
    short = sm.simulate(rabbit, gait, steps=20, progress=False, disturbance=dist)
    v = short.summary["survival"]
    assert short.summary["verdict"] == "walked"
    assert v["checks"]["friction_of_mu_outside"]["ok"] and v["checks"]["slip_per_step_outside"]["ok"]
    assert v["checks"]["cycle_spread"]["value"] > 5 * TOL and not v["survived"]
    r = sm.simulate(rabbit, gait, progress=False, disturbance=dist)
    assert not r.summary["survival"]["regulated"]
    assert r.summary["verdict"] == "fell" or r.summary["duration_error_settled"] > 1.0


def _outcome(survived=True, **cost) -> stress.Outcome:
    base = {"steps_to_recover": 3, "friction_of_mu": 0.5, "slip_max": 1e-4, "sliding": 1e-3,
            "flight_time": 0.0, "saturations": 0, "clearance_min": 0.02, "trunk_error_max": 0.01}
    return stress.Outcome(survived=survived, regulated=survived, verdict="walked", reason="",
                          steps=20, duration_error_settled=0.0, length_error_settled=0.0,
                          friction_outside=0.5, slip_outside=1e-4, recovered=survived,
                          cost={**base, **cost})


def test_a_magnitude_costs_the_worst_of_its_surviving_cases():
    """Per magnitude: the largest of each cost, the least clearance, over the cases that
    survived; over all when none did; None where a case could not measure it."""
    cases = [_outcome(friction_of_mu=0.7, clearance_min=0.01),
             _outcome(friction_of_mu=0.6, saturations=9, clearance_min=0.015),
             _outcome(False, friction_of_mu=1.0, clearance_min=0.0)]
    worst = stress.worst_cost(cases)
    assert (worst["friction_of_mu"], worst["saturations"], worst["clearance_min"]) == \
        (0.7, 9, 0.01)
    assert stress.worst_cost(cases[2:])["friction_of_mu"] == 1.0
    assert stress.worst_cost([_outcome(steps_to_recover=None), _outcome()])[
        "steps_to_recover"] is None


def test_an_axis_is_monotonic_when_nothing_passes_above_a_failure():
    assert stress.monotonic({0.0: True, 1.0: True, 2.0: False, 4.0: False})
    assert stress.monotonic({0.0: True, 1.0: True})
    assert not stress.monotonic({0.0: True, 1.0: False, 2.0: True})
    assert stress.monotonic({0.0: False, 1.0: False})
