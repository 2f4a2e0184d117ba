"""CI regression: the committed reference gait walks in MuJoCo as it did when the baseline was made.

tests/baseline/gait.npz (the default config's gait) is walked for the default config's steps on
the plain loop (simulate.simulate) from the fixed point and from +10 %, on the campaign engine
(batch.walk) pushed 10 N·s forward in step 3, and its analytic cycle is analysed. The figures of
TOLERANCES, every check of the verdict (its value and its ok, so a check removed or added trips),
and the verdict against limits of zero (STRICT: every check whose figure is not 0 fails, so a
check that drops its |·| trips) are compared with tests/baseline/sim_baseline.yaml, each within
its tolerance in either direction (a figure that moves is a change to look at, better or worse).
The baseline records the versions it was made with; the tolerances hold across patch releases.

Tolerances. The walk is deterministic (runs on one machine agree bit for bit); what moves a
figure is rounding: another mujoco, or the loop's order of operations, amplified ~4× a step by
the settled walk's small chaotic attractor (docs/layout.md "One loop, compiled"). Measured
with `python -m tests.test_regression --show` on mujoco 4.0.1 and 4.1.0 (numpy 2.4.6, scipy
1.17.1, x86_64, OpenBLAS Haswell): the plain walk's figures, and the largest spread over nine
pairs (each of the Python loop and issue 8's batched engine, undisturbed and +10 %, 4.0.1 against
4.1.0; the two against each other on each version; and on 4.1.0 the compiled loop of issue 19
against the Python loop, whose spreads are all within the others': 3.5e-4 in the decay rate,
1.6e-5 in the step error). Each tolerance is 2 × that spread; a figure whose spread is
rounding (< 1e-11: fixed in the first steps, before the attractor) gets 1e-6 in its unit.

    figure (walk)                  4.0.1        4.1.0        largest spread        tolerance
    duration_error_settled         −0.0019494   −0.0018659   5.6e-4 (engine, ver)  1.1e-3
    length_error_settled           −0.000535    −0.000589    1.4e-4 (engine, ver)  3e-4
    orbit_error_q_settled          0.001345     0.001310     2.0e-4 (engine, ver)  4e-4 rad
    orbit_error_dq_settled         0.04104      0.04028      4.4e-3 (engine, ver)  9e-3 rad/s
    step_error_last5               0.001962     0.002106     7.0e-4 (+10 %, 4.0.1) 1.4e-3
    friction_single_support_of_mu  0.242400     0.242400     2.1e-5 (+10 %, ver)   4e-5
    friction_strike_impulse_of_mu  0.471132     0.471132     5.9e-6 (+10 %, ver)   1.2e-5
    slip_max                       4.502e-5     4.502e-5     2.1e-5 (4.1.0, eng.)  4.2e-5 m
    clearance_min                  0.0165783    0.0165783    1e-13                 1e-6 m
    decay_rate (+10 %)             0.7744       0.7688       5.8e-3 (4.0.1, eng.)  0.012
    torque_peak (+10 %)            137.252      137.252      7e-12                 1e-6 N·m
    max_abs_eigenvalue (analytic)  0.763060006  0.763060006  0                     1e-6
    push: disturbed step's duration and impact error, next step error: spread < 1e-12, 1e-6
    counts (saturations, unloaded steps), swing load 0 N, verdicts and survival: exact

What deliberate changes move (4.1.0; one break test each, so each tolerance is below them):
kp × 2: duration −0.00187 → −0.00042, strike impulse 0.47113 → 0.47088; kd × 2: duration
−0.00187 → −0.00440, orbit q̇ 0.040 → 0.050, strike impulse → 0.47056; τmax 115 N·m: 0 → 126
saturated physics steps, +10 % torque peak 137.25 → 115; single-support friction doubled (its
tally): 0.2424 → 0.4848; a verdict check removed or its |·| dropped; the push 2 cm of hip travel
later on the engine's path. Not caught: the plain walk's torque peak (119.6 N·m, 126.4 on the
engine: the attractor's), so it is the +10 % walk's that is compared.

After an intended change, refresh the baseline with
    python -m tests.test_regression --refresh
(from the repository root) and commit the new sim_baseline.yaml.
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import platform
from pathlib import Path

import numpy as np
import pytest
import yaml

from mjgait.sim import batch, disturb, engine, metrics, validate
from mjgait.design import solution
from mjgait.physics import model as md
from mjgait import config as cfg
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

BASELINE = Path(__file__).parent / "baseline"
BASELINE_YAML = BASELINE / "sim_baseline.yaml"
PUSH = disturb.Disturbance(push=10.0)  # N·s forward in step 3 (disturb.DISTURBED_STEP)
TOLERANCES = {  # section: {figure: tolerance in its unit, either direction} (table above)
    "walk": {
        "duration_error_settled": 1.1e-3,  # relative
        "length_error_settled": 3e-4,  # relative
        "orbit_error_q_settled": 4e-4,  # rad
        "orbit_error_dq_settled": 9e-3,  # rad/s
        "step_error_last5": 1.4e-3,  # rad and rad/s
        "friction_single_support_of_mu": 4e-5,  # of μ
        "friction_strike_impulse_of_mu": 1.2e-5,  # of μ
        "slip_max": 4.2e-5,  # m per step
        "clearance_min": 1e-6,  # m
        "swing_load_max": 0.0,  # N
        "unloaded_steps": 0,  # physics steps
        "saturations": 0,  # physics steps
        "passed": 0,
    },
    "perturbed": {"decay_rate": 0.012, "torque_peak": 1e-6, "saturations": 0, "passed": 0},
    "push": {"duration_error_disturbed": 1e-6, "impact_error_disturbed": 1e-6,
             "step_error_after": 1e-6, "slip_max": 1e-6, "saturations": 0, "unloaded_steps": 0,
             "passed": 0},
    "analytic": {"max_abs_eigenvalue": 1e-6},
}
CHECK_TOLERANCES = {  # a verdict check's value: the tolerance of the walk figure it judges
    **{key: TOLERANCES["walk"][key] for key in ("step_error_last5", "duration_error_settled",
                                                "length_error_settled", "orbit_error_q_settled",
                                                "orbit_error_dq_settled")},
    "friction_of_mu": TOLERANCES["walk"]["friction_single_support_of_mu"],
    "slip_per_step": TOLERANCES["walk"]["slip_max"],
    "unloaded_steps": 0, "swing_load": 0.0,
}
STRICT = {key: 1e-300 for key in ("max_step_error", "max_duration_error", "max_length_error",
                                  "max_orbit_error_q", "max_orbit_error_dq", "max_friction_ratio",
                                  "max_slip")} | {"max_swing_load": 0.0}


def versions() -> dict:
    """What the walk's rounding depends on: mujoco, numpy, scipy, python, machine, BLAS kernel."""
    found = solution.versions()
    return {key: found[key] for key in ("mujoco", "numpy", "scipy", "python")} | {
        "machine": platform.machine(), "blas": blas_kernel()}


def blas_kernel() -> str | None:
    """The kernel numpy's OpenBLAS runs (DYNAMIC_ARCH picks it at run time, OPENBLAS_CORETYPE
    overrides it; on this machine Haswell, Sandybridge and Katmai give three digests), None
    when numpy has no OpenBLAS of its own."""
    for lib in (Path(np.__file__).parent.parent / "numpy.libs").glob("*openblas*"):
        so = ctypes.CDLL(str(lib))
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                     "openblas_get_corename64_", "openblas_get_corename"):
            if hasattr(so, name):
                getattr(so, name).restype = ctypes.c_char_p
                return getattr(so, name)().decode()
    return None


def rejudged(res: sm.SimResult, config: cfg.Config, gait: Gait) -> sm.SimResult:
    """A finished undisturbed walk's figures and verdict recomputed under `config`'s limits
    (simulate.judged reads only the fall from the loop's events: none, it walked)."""
    s = res.summary
    return sm.judged(dataclasses.replace(res, steps=(), summary={}), config,
                     md.build(config.robot), gait, engine.Events(), s["clock"], s["perturb"],
                     s["steps"], disturb.NONE)


def walk_figures(res: sm.SimResult, config: cfg.Config, gait: Gait) -> dict:
    """The undisturbed walk's figures, its verdict's checks, and its verdict under STRICT."""
    s = res.summary
    strict = dataclasses.replace(config, simulation=dataclasses.replace(config.simulation,
                                                                        **STRICT))
    return {key: s[key] for key in TOLERANCES["walk"]} | {
        "checks": {key: {"value": c["value"], "ok": c["ok"]} for key, c in s["checks"].items()},
        "strict": {key: c["ok"]
                   for key, c in rejudged(res, strict, gait).summary["checks"].items()}}


def perturbed_figures(res: sm.SimResult) -> dict:
    return {key: res.summary[key] for key in TOLERANCES["perturbed"]}


def push_figures(res: sm.SimResult) -> dict:
    """The pushed walk's disturbed step and the one after it, its counts and survival."""
    s, k = res.summary, disturb.DISTURBED_STEP
    return {"duration_error_disturbed": res.steps[k - 1]["duration_error"],
            "impact_error_disturbed": res.steps[k - 1]["impact_error"],
            "step_error_after": res.steps[k]["step_error"],
            "slip_max": s["slip_max"], "saturations": s["saturations"],
            "unloaded_steps": s["unloaded_steps"], "passed": s["passed"],
            "survival": {key: c["ok"] for key, c in s["survival"]["checks"].items()}}


def _plain(config: cfg.Config, gait: Gait) -> tuple[sm.SimResult, sm.SimResult]:
    return (sm.simulate(config, gait, progress=False),
            sm.simulate(config, gait, perturb=config.simulation.perturb, progress=False))


def _pushed(config: cfg.Config, gait: Gait) -> sm.SimResult:
    """batch.walk of the 10 N·s push (a campaign's walker)."""
    return batch.walk(config, gait, [batch.Walk(PUSH)])[0]


def _figures(config, gait, plain, pushed) -> dict:
    return {"walk": walk_figures(plain[0], config, gait), "perturbed": perturbed_figures(plain[1]),
            "push": push_figures(pushed),
            "analytic": {"max_abs_eigenvalue": validate.analyse(config, gait,
                                                                config.simulation.clock).max_abs}}


def figures(config: cfg.Config | None = None) -> dict:
    """The baseline figures of the committed gait under `config` (default: the built-in one)."""
    config = config or cfg.load("rabbit")
    gait = Gait.load(BASELINE)
    return _plain_floats(_figures(config, gait, _plain(config, gait), _pushed(config, gait)))


def _plain_floats(data):
    """numpy scalars → Python's, for YAML."""
    if isinstance(data, dict):
        return {k: _plain_floats(v) for k, v in data.items()}
    return data.item() if isinstance(data, np.generic) else data


def _off(value, base, tol) -> bool:
    if isinstance(value, bool) or isinstance(base, bool) or value is None or base is None:
        return value != base
    return not abs(value - base) <= tol


def departures(current: dict, base: dict) -> dict[str, str]:
    """The figures of `current`'s sections outside their tolerance of `base`'s, each with what
    it was and is; for the checks, also one missing or new."""
    out = {}
    for section, figs in current.items():
        was = base.get(section, {})
        for key, tol in TOLERANCES[section].items():
            if _off(figs[key], was.get(key), tol):
                out[f"{section}.{key}"] = f"{figs[key]!r}, baseline {was.get(key)!r} (±{tol:g})"
        for group in ("checks", "strict", "survival"):
            if group in figs:
                out |= _check_departures(f"{section}.{group}", figs[group], was.get(group, {}))
    return out


def _check_departures(where: str, now: dict, was: dict) -> dict[str, str]:
    out = {f"{where}.{key}": "missing" for key in set(was) - set(now)}
    out |= {f"{where}.{key}": "new: refresh the baseline" for key in set(now) - set(was)}
    for key in set(now) & set(was):
        a, b = now[key], was[key]
        if isinstance(a, dict):
            tol = CHECK_TOLERANCES.get(key)
            if a["ok"] != b["ok"] or tol is None or _off(a["value"], b["value"], tol):
                out[f"{where}.{key}"] = f"{a}, baseline {b} (±{tol})"
        elif a != b:
            out[f"{where}.{key}"] = f"ok {a}, baseline {b}"
    return out


def _compare(current: dict, base: dict, what: str) -> None:
    bad = departures(current, base)
    assert not bad, (f"{what}: {bad} (after an intended change: "
                     "python -m tests.test_regression --refresh)")


@pytest.fixture(scope="module")
def gait() -> Gait:
    return Gait.load(BASELINE)


@pytest.fixture(scope="module")
def base() -> dict:
    return yaml.safe_load(BASELINE_YAML.read_text())


@pytest.fixture(scope="module")
def plain(rabbit, gait) -> tuple[sm.SimResult, sm.SimResult]:
    return _plain(rabbit, gait)


@pytest.fixture(scope="module")
def pushed(rabbit, gait) -> sm.SimResult:
    return _pushed(rabbit, gait)


@pytest.fixture(scope="module")
def current(rabbit, gait, plain, pushed) -> dict:
    return _figures(rabbit, gait, plain, pushed)


def test_baseline_records_its_versions_and_every_figure(base):
    assert set(base["versions"]) == {"mujoco", "numpy", "scipy", "python", "machine", "blas"}
    for section, figs in TOLERANCES.items():
        missing = set(figs) - set(base["figures"].get(section, {}))
        assert not missing, f"{section}: {missing}: python -m tests.test_regression --refresh"


def test_still_passes(current):
    assert current["walk"]["passed"] and current["perturbed"]["passed"]
    assert current["push"]["passed"], "the engine's 10 N·s push no longer survives"


@pytest.mark.parametrize("section", TOLERANCES)
def test_figures_match_the_baseline(current, base, section):
    _compare({section: current[section]}, base["figures"], f"{section} on {versions()}, "
             f"baseline made on {base['versions']}")


# --- deliberate breaks: each moves a figure beyond its tolerance ------------------------------

def _with(config: cfg.Config, **changes) -> cfg.Config:
    return dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, **changes))


@pytest.mark.parametrize("change", ["kp", "kd"])
def test_a_changed_gain_trips_it(base, rabbit, gait, change):
    """kp × 2 or kd × 2: the settled duration and the impact's friction move (table above)."""
    changed = _with(rabbit, **{change: 2 * getattr(rabbit.simulation, change)})
    walk = walk_figures(sm.simulate(changed, gait, progress=False), changed, gait)
    bad = departures({"walk": walk}, base["figures"])
    assert {"walk.duration_error_settled", "walk.friction_strike_impulse_of_mu"} <= set(bad), bad


def test_a_lower_torque_limit_trips_it(base, rabbit, gait):
    """τmax 115 N·m: the +10 % walk's torque peak (137 N·m) is cut, and it saturates."""
    changed = dataclasses.replace(rabbit, problem=dataclasses.replace(rabbit.problem,
                                                                      tau_max=115.0))
    res = sm.simulate(changed, gait, perturb=rabbit.simulation.perturb, progress=False)
    bad = departures({"perturbed": perturbed_figures(res)}, base["figures"])
    assert {"perturbed.torque_peak", "perturbed.saturations"} <= set(bad), bad


def test_doubled_single_support_friction_trips_it(base, rabbit, gait, plain):
    """The single-support tally doubled (the impact's kept): its own figure trips, though
    max(single support, impulse) moves only 0.014 μ."""
    doubled = dataclasses.replace(plain[0], physics=plain[0].physics * [2.0, 1, 1, 1, 1])
    walk = walk_figures(rejudged(doubled, rabbit, gait), rabbit, gait)
    bad = departures({"walk": walk}, base["figures"])
    assert "walk.friction_single_support_of_mu" in bad, bad


def test_a_removed_check_trips_it(base, rabbit, gait, plain, monkeypatch):
    """The verdict without its unloaded-step check (the same walk, judged again)."""
    summary = metrics.summary

    def without(*args):
        out = summary(*args)
        return out | {"checks": {k: c for k, c in out["checks"].items() if k != "unloaded_steps"}}

    monkeypatch.setattr(metrics, "summary", without)
    walk = walk_figures(rejudged(plain[0], rabbit, gait), rabbit, gait)
    assert "walk.checks.unloaded_steps" in departures({"walk": walk}, base["figures"])


def test_a_check_without_its_absolute_value_trips_it(base, rabbit, gait, plain, monkeypatch):
    """`absolute=True` dropped: the settled duration and length errors are negative, within
    their limits either way; against STRICT's zero limits they pass without |·|."""
    check = metrics.check
    monkeypatch.setattr(metrics, "check", lambda value, limit, absolute=False: check(value, limit))
    walk = walk_figures(rejudged(plain[0], rabbit, gait), rabbit, gait)
    bad = departures({"walk": walk}, base["figures"])
    assert {"walk.strict.duration_error_settled", "walk.strict.length_error_settled"} <= set(bad)


def test_a_later_push_trips_it(base, rabbit, gait, monkeypatch):
    """The push 2 cm of hip travel later than at the hip over the foot (walked to the step
    after the disturbed one: the figures asserted end there)."""
    monkeypatch.setattr(engine, "PUSH_AT", 0.02)
    pushed = batch.walk(rabbit, gait, [batch.Walk(PUSH)], steps=disturb.DISTURBED_STEP + 1)[0]
    bad = departures({"push": push_figures(pushed)}, base["figures"])
    assert {"push.duration_error_disturbed", "push.impact_error_disturbed"} <= set(bad), bad


def _refresh() -> None:
    data = {"note": "written by `python -m tests.test_regression --refresh`; do not edit",
            "versions": versions(), "figures": figures()}
    BASELINE_YAML.write_text(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
    print(f"wrote {BASELINE_YAML}")
    print(yaml.safe_dump(data, sort_keys=False, allow_unicode=True))


def _show() -> None:
    """Print the figures."""
    config, gait = cfg.load("rabbit"), Gait.load(BASELINE)
    data = {"versions": versions(),
            "figures": _figures(config, gait, _plain(config, gait), _pushed(config, gait))}
    print(yaml.safe_dump(_plain_floats(data), sort_keys=False, allow_unicode=True))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--refresh", action="store_true", help="rewrite sim_baseline.yaml")
    parser.add_argument("--show", action="store_true",
                        help="print the figures")
    args = parser.parse_args()
    if args.refresh:
        _refresh()
    elif args.show:
        _show()
    else:
        parser.print_help()
