"""CI regression: the committed reference gait walks in MuJoCo as it did when the baseline was made.

tests/baseline/gait.npz (the default config's gait) is walked for the default config's steps on
simulate.simulate from the fixed point and from +10 %, on a campaign's walker pushed
10 N·s forward in step 3, and its analytic cycle is analysed. The figures of TOLERANCES, every
check of the verdict (its value and its ok, so a check removed or added trips) and the verdict
against limits of zero (STRICT: every check whose figure is not 0 fails, so a check that drops
its |·| trips) are compared with tests/baseline/sim_baseline.yaml, each within its tolerance in
either direction (a figure that moves is a change to look at, better or worse).

Tolerances: TOLERANCES, each figure's with its reason. A run is deterministic on one machine;
what moves a figure else is rounding (another BLAS kernel, compiler, mujoco or order of
operations), which the settled walk's small chaotic attractor amplifies ~4× a step. R, a figure's
rounding spread, is its largest departure from the committed gait's walk over 96 walks of that
gait with its arrays nudged by 1e-15, 1e-14 and 1e-13 relative (32 seeds each, a few to a
thousand ulps: `--spread 32`), and over OpenBLAS's Haswell, Sandybridge, Nehalem and
Katmai kernels and mujoco 4.1.0 and 4.2.0 (the two bit for bit the same; numpy 2.4.6, scipy
1.17.1, x86_64). A tolerance is 2R rounded up, or says why not; one test per deliberate break
shows the break moves a figure past its tolerance. R was measured again for issue 28's default
controller (the step-to-step regulator and the friction guard on: `--spread 32` on Haswell and
mujoco 4.1.0, 2026-12-24, and again with the lean to 0.3 rad and with it blended over its step;
the other kernels and mujoco 4.2.0 not walked again). The refresh
(`python -m tests.test_regression`, docs/layout.md) prints what moved and by how much.
"""

from __future__ import annotations

import argparse
import ctypes
import dataclasses
import platform
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from mjgait import config as cfg
from mjgait import runio
from mjgait.design import solution
from mjgait.design.gait import Gait
from mjgait.physics import model as md
from mjgait.sim import disturb, engine, metrics, validate
from mjgait.sim import simulate as sm

BASELINE = Path(__file__).parent / "baseline"
BASELINE_YAML = BASELINE / "sim_baseline.yaml"
PUSH = disturb.Disturbance(push=10.0)  # N·s forward in step 3 (disturb.DISTURBED_STEP)
NUDGES = (1e-15, 1e-14, 1e-13)  # relative: the gait's arrays nudged to measure R (docstring)
TOLERANCES = {  # section: {figure: (tolerance in its unit, either direction; its reason)}
    "walk": {
        "duration_error_settled": (5.8e-3, "2R, R 2.87e-3: the attractor's (the regulator's "
                                   "lean follows it)"),
        "length_error_settled": (4.9e-4, "2R, R 2.43e-4: the attractor's"),
        "orbit_error_q_settled": (1.2e-3, "rad; 2R, R 5.8e-4: the attractor's"),
        "orbit_error_dq_settled": (0.026, "rad/s; 2R, R 0.0127: the attractor's"),
        "step_error_last5": (5.2e-3, "2R, R 2.56e-3 (it is 3.8e-3): only a noisier walk trips "
                             "it"),
        "friction_single_support_of_mu": (7.1e-4, "2R, R 3.5e-4 (its peak is an early step's "
                                          "unless a late one passes it)"),
        "friction_strike_impulse_of_mu": (1.6e-3, "2R, R 7.7e-4"),
        "slip_max": (4.1e-5, "m; 2R, R 2.0e-5: a late step's slip passes the early 4.5e-5"),
        "clearance_min": (6e-5, "m; 2R, R 2.6e-5"),
        "swing_load_max": (0.0, "N; 0 in every walk: the swing foot never touches the floor"),
        "unloaded_steps": (0, "physics steps; 0 in every walk"),
        "saturations": (0, "physics steps; 0 in every walk (τmax 115 N·m: 123)"),
        "passed": (0, "the verdict, in every walk"),
    },
    "perturbed": {
        "decay_rate": (0.03, "2R, R 0.0144: the attractor's"),
        "torque_peak": (0.06, "N·m; 2R, R 0.029: its first steps' peak, 137.252 or 137.223 "
                        "(two branches; the undisturbed walk's peak is the attractor's)"),
        "saturations": (0, "physics steps; 0 in every walk (τmax 115 N·m: 482)"),
        "passed": (0, "the verdict, in every walk"),
    },
    "push": {
        "duration_error_disturbed": (2.5e-4, "2R, R 1.2e-4 (two branches)"),
        "impact_error_disturbed": (1.6e-3, "2R, R 6.4e-4"),
        "step_error_after": (2.6e-3, "2R, R 1.29e-3"),
        "slip_max": (1.6e-5, "m; 2R, R 7.7e-6"),
        "friction_peak_of_mu": (1e-3, "the judged friction; single support at the cone (1 μ: "
                                "the pushed foot slides) in every walk, the impulse's 0.49"),
        "saturations": (6, "physics steps; 2R, R 3 with the lean blended over its step (R 6 "
                        "stepped at the heel strike, 2 within 0.15 rad)"),
        "unloaded_steps": (0, "physics steps; the same in every walk"),
        "passed": (0, "the survival verdict, in every walk"),
    },
    "analytic": {"max_abs_eigenvalue": (1e-8, "2R, R 4.7e-9")},
}
CHECK_TOLERANCES = {  # a verdict check's value: the tolerance of the walk figure it judges
    **{key: TOLERANCES["walk"][key][0] for key in ("step_error_last5", "duration_error_settled",
                                                   "length_error_settled",
                                                   "orbit_error_q_settled",
                                                   "orbit_error_dq_settled")},
    "friction_of_mu": max(TOLERANCES["walk"][key][0] for key in (  # the larger of the two
        "friction_single_support_of_mu", "friction_strike_impulse_of_mu")),
    "slip_per_step": TOLERANCES["walk"]["slip_max"][0],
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
    overrides it; on this machine Haswell, Sandybridge, Nehalem and Katmai give four walks),
    None when numpy has no OpenBLAS of its own."""
    for lib in (Path(np.__file__).parent.parent / "numpy.libs").glob("*openblas*"):
        so = ctypes.CDLL(str(lib))
        for name in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                     "openblas_get_corename64_", "openblas_get_corename"):
            if hasattr(so, name):
                getattr(so, name).restype = ctypes.c_char_p
                return getattr(so, name)().decode()
    return None


def nudged(gait: Gait, scale: float, seed: int) -> Gait:
    """The gait with q, q̇, q̈, τ each × (1 + scale·N(0, 1)) (seeded; t kept): a change of
    rounding in its input."""
    rng = np.random.default_rng(seed)
    return Gait(t=gait.t, **{key: a * (1 + scale * rng.standard_normal(a.shape)) for key, a in
                             (("q", gait.q), ("dq", gait.dq), ("ddq", gait.ddq),
                              ("tau", gait.tau))})


def rejudged(res: sm.SimResult, config: cfg.Config, gait: Gait,
             dist: disturb.Disturbance = disturb.NONE) -> sm.SimResult:
    """A finished walk's figures and verdict recomputed under `config`'s limits (simulate.judged
    reads only the fall from the loop's events: none, it walked)."""
    s = res.summary
    return sm.judged(dataclasses.replace(res, steps=(), summary={}), config,
                     md.build(config.robot), gait, engine.Events(), s["clock"], s["perturb"],
                     s["steps"], dist)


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
    """The pushed walk's disturbed step and the one after it, its judged friction, its counts
    and survival."""
    s, k = res.summary, disturb.DISTURBED_STEP
    return {"duration_error_disturbed": res.steps[k - 1]["duration_error"],
            "impact_error_disturbed": res.steps[k - 1]["impact_error"],
            "step_error_after": res.steps[k]["step_error"],
            **{key: s[key] for key in ("slip_max", "friction_peak_of_mu", "saturations",
                                       "unloaded_steps", "passed")},
            "survival": {key: c["ok"] for key, c in s["survival"]["checks"].items()}}


def _plain(config: cfg.Config, gait: Gait) -> tuple[sm.SimResult, sm.SimResult]:
    return (sm.simulate(config, gait, progress=False),
            sm.simulate(config, gait, perturb=config.simulation.perturb, progress=False))


def _pushed(config: cfg.Config, gait: Gait) -> sm.SimResult:
    """The 10 N·s push, walked as a campaign's walker is."""
    return sm.simulate(config, gait, progress=False, disturbance=PUSH)


def _figures(config, gait, plain, pushed) -> dict:
    return _plain_floats({
        "walk": walk_figures(plain[0], config, gait), "perturbed": perturbed_figures(plain[1]),
        "push": push_figures(pushed),
        "analytic": {"max_abs_eigenvalue": validate.analyse(config, gait,
                                                            config.simulation.clock).max_abs}})


def figures(gait: Gait | None = None) -> dict:
    """The baseline figures of `gait` (default: the committed one) under the built-in config."""
    config, gait = cfg.load("rabbit"), gait or Gait.load(BASELINE)
    return _figures(config, gait, _plain(config, gait), _pushed(config, gait))


def _plain_floats(data):
    """numpy scalars → Python's, for YAML."""
    if isinstance(data, dict):
        return {k: _plain_floats(v) for k, v in data.items()}
    return data.item() if isinstance(data, np.generic) else data


def _off(value, base, tol) -> bool:
    if isinstance(value, bool) or isinstance(base, bool) or value is None or base is None:
        return value != base
    return not abs(value - base) <= tol


def compared(current: dict, base: dict) -> list[tuple]:
    """Every figure of `current`'s sections against `base`'s: (name, baseline, now, tolerance
    (None: exact), within); a check's value and ok as one entry, one missing or new not within."""
    out = []
    for section, figs in current.items():
        was = base.get(section, {})
        out += [(f"{section}.{key}", was.get(key), figs[key], tol,
                 not _off(figs[key], was.get(key), tol))
                for key, (tol, _) in TOLERANCES[section].items()]
        for group in ("checks", "strict", "survival"):
            if group in figs:
                out += _group(f"{section}.{group}", figs[group], was.get(group, {}))
    return out


def _group(where: str, now: dict, was: dict) -> list[tuple]:
    out = []
    for key in [*now, *(k for k in was if k not in now)]:
        a, b = now.get(key), was.get(key)
        if isinstance(a, dict) or isinstance(b, dict):  # a check: its value and its ok
            tol = CHECK_TOLERANCES.get(key)
            within = (a is not None and b is not None and tol is not None
                      and a["ok"] == b["ok"] and not _off(a["value"], b["value"], tol))
            out.append((f"{where}.{key}", b, a, tol, within))
        else:
            out.append((f"{where}.{key}", b, a, None, a is not None and a == b))
    return out


def departures(current: dict, base: dict) -> dict[str, str]:
    """The entries of `compared` not within their tolerance, each with what it was and is."""
    return {name: ("new" if was is None else "missing" if now is None else
                   f"{now!r}, baseline {was!r}" + ("" if tol is None else f" (±{tol:g})"))
            for name, was, now, tol, within in compared(current, base) if not within}


REFRESH = "python -m tests.test_regression"  # prints what moved; `--write` rewrites the baseline


def _compare(current: dict, base: dict, what: str) -> None:
    bad = departures(current, base)
    assert not bad, f"{what}: {bad} (what moved; after an intended change the refresh: {REFRESH})"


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
        assert not missing, f"{section}: {missing}: {REFRESH} --write"


def test_still_passes(current):
    assert current["walk"]["passed"] and current["perturbed"]["passed"]
    assert current["push"]["passed"], "the engine's 10 N·s push no longer survives"


@pytest.mark.parametrize("section", TOLERANCES)
def test_figures_match_the_baseline(current, base, section):
    _compare({section: current[section]}, base["figures"], f"{section} on {versions()}, "
             f"baseline made on {base['versions']}")


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_nudged_gait_matches_the_baseline_too(base, seed):
    """The committed gait's arrays nudged by 1e-14 relative (a change of rounding, as another
    kernel or compiler makes): every figure still within its tolerance."""
    _compare(figures(nudged(Gait.load(BASELINE), 1e-14, seed)), base["figures"],
             f"nudged 1e-14, seed {seed}")


# --- deliberate breaks: each moves a figure beyond its tolerance ------------------------------

def _with(config: cfg.Config, **changes) -> cfg.Config:
    return dataclasses.replace(config, simulation=dataclasses.replace(config.simulation, **changes))


@pytest.mark.parametrize("change", ["kp", "kd"])
def test_a_changed_gain_trips_it(base, rabbit, gait, change):
    """kp × 2 or kd × 2: the +10 % walk's torque peak moves 0.23 or 0.22 N·m and max |λ| 1.1e-6
    or 2.0e-6 (TOLERANCES; the settled figures move less than the attractor does)."""
    changed = _with(rabbit, **{change: 2 * getattr(rabbit.simulation, change)})
    res = sm.simulate(changed, gait, perturb=rabbit.simulation.perturb, progress=False)
    analytic = {"max_abs_eigenvalue": validate.analyse(changed, gait,
                                                       rabbit.simulation.clock).max_abs}
    bad = departures({"perturbed": perturbed_figures(res), "analytic": analytic},
                     base["figures"])
    assert {"perturbed.torque_peak", "analytic.max_abs_eigenvalue"} <= set(bad), bad


def test_a_lower_torque_limit_trips_it(base, rabbit, gait):
    """τmax 115 N·m: the +10 % walk's torque peak (137 N·m) is cut, and it saturates."""
    changed = dataclasses.replace(rabbit, problem=dataclasses.replace(rabbit.problem,
                                                                      tau_max=115.0))
    res = sm.simulate(changed, gait, perturb=rabbit.simulation.perturb, progress=False)
    bad = departures({"perturbed": perturbed_figures(res)}, base["figures"])
    assert {"perturbed.torque_peak", "perturbed.saturations"} <= set(bad), bad


def test_a_heavier_trunk_trips_it(base, rabbit, gait):
    """MuJoCo's trunk 1 % heavier than the controller's model (an MJCF mass 1 % off): the +10 %
    walk's torque peak moves 0.92 N·m."""
    trunk = dataclasses.replace(rabbit.robot.trunk, mass=1.01 * rabbit.robot.trunk.mass)
    walker = dataclasses.replace(rabbit, robot=dataclasses.replace(rabbit.robot, trunk=trunk))
    res = sm.simulate(rabbit, gait, perturb=rabbit.simulation.perturb, progress=False,
                      walker=walker)
    assert "perturbed.torque_peak" in departures({"perturbed": perturbed_figures(res)},
                                                 base["figures"])


def test_doubled_single_support_friction_trips_it(base, rabbit, gait, plain):
    """The single-support tally doubled (the impact's kept): its own figure trips, though
    max(single support, impulse) moves only 0.014 μ."""
    doubled = dataclasses.replace(plain[0], physics=plain[0].physics * [2.0, 1, 1, 1, 1])
    walk = walk_figures(rejudged(doubled, rabbit, gait), rabbit, gait)
    bad = departures({"walk": walk}, base["figures"])
    assert "walk.friction_single_support_of_mu" in bad, bad


def test_judged_friction_without_single_support_trips_it(base, rabbit, gait, pushed,
                                                         monkeypatch):
    """Each step's judged friction its impulse's alone (the same pushed walk, judged again): the
    undisturbed walk's is its impulse's either way (0.471 against 0.242 μ), the pushed walk's
    falls from its sliding single support's 1 μ to 0.49."""
    per_step = metrics.per_step

    def impulse_only(*args):
        return [s | {"friction_peak": s["friction_strike_impulse"]} for s in per_step(*args)]

    monkeypatch.setattr(metrics, "per_step", impulse_only)
    push = push_figures(rejudged(pushed, rabbit, gait, PUSH))
    assert set(departures({"push": push}, base["figures"])) == {"push.friction_peak_of_mu"}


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
    pushed = sm.simulate(rabbit, gait, steps=disturb.DISTURBED_STEP + 1, progress=False,
                         disturbance=PUSH)
    bad = departures({"push": push_figures(pushed)}, base["figures"])
    assert {"push.duration_error_disturbed", "push.impact_error_disturbed"} <= set(bad), bad


# --- the refresh ------------------------------------------------------------------------------

def _cell(value) -> str:
    if isinstance(value, dict):
        return f"{_cell(value['value'])} ({'ok' if value['ok'] else 'fails'})"
    if isinstance(value, float):
        return f"{value:.10g}"
    return "—" if value is None else str(value)


def refresh(write: bool) -> int:
    """Print each figure's baseline, new value, change and whether it is within its tolerance;
    with `write`, replace the baseline by the new figures. → exit status: 1 if a figure is
    outside its tolerance and the baseline was not written, else 0."""
    base = yaml.safe_load(BASELINE_YAML.read_text())
    now = figures()
    print(f"baseline made on {base['versions']}\nnow on           {versions()}")
    print(f"{'figure':48s} {'baseline':>22s} {'now':>22s} {'change':>10s} {'tolerance':>9s}")
    rows = compared(now, base["figures"])
    for name, was, new, tol, within in rows:
        numbers = [v["value"] if isinstance(v, dict) else v for v in (was, new)]
        change = (f"{numbers[1] - numbers[0]:+.2e}" if all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in numbers) else "")
        print(f"{name:48s} {_cell(was):>22s} {_cell(new):>22s} {change:>10s} "
              f"{'exact' if not tol else f'±{tol:g}':>9s}  {'within' if within else 'OUT'}")
    out = sum(not r[-1] for r in rows)
    print(f"{out} of {len(rows)} outside their tolerance")
    if write:
        data = {"note": f"written by `{REFRESH} --write`; do not edit",
                "versions": versions(), "figures": now}
        runio.write_text(BASELINE_YAML, yaml.safe_dump(data, sort_keys=False, allow_unicode=True))
        print(f"wrote {BASELINE_YAML}")
    return int(bool(out) and not write)


def spread(n: int) -> None:
    """Print R of each number figure (module docstring), its largest departure from the
    committed gait's walk over n walks at each of NUDGES, and in how many walks each exact
    entry moved."""
    gait = Gait.load(BASELINE)
    ref, R, moved = figures(gait), {}, {}
    for scale in NUDGES:
        for seed in range(n):
            for name, was, now, tol, _ in compared(figures(nudged(gait, scale, seed)), ref):
                was, now = ((v["value"] if isinstance(v, dict) else v) for v in (was, now))
                if tol is None or isinstance(was, bool):
                    moved[name] = moved.get(name, 0) + (was != now)
                else:
                    R[name] = max(R.get(name, 0.0), abs(now - was))
            print(f"nudged {scale:g}, seed {seed}", file=sys.stderr, flush=True)
    for name, r in R.items():
        print(f"{name:48s} R {r:.3g}")
    for name, count in moved.items():
        print(f"{name:48s} moved in {count} of {n * len(NUDGES)} walks")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="The regression baseline's refresh: "
                                     "each figure's baseline, new value, change and tolerance")
    parser.add_argument("--write", action="store_true",
                        help="replace tests/baseline/sim_baseline.yaml by the new figures")
    parser.add_argument("--spread", type=int, metavar="N",
                        help="instead, measure each figure's rounding spread R over N nudged "
                             "walks at each of 1e-15, 1e-14, 1e-13")
    args = parser.parse_args()
    if args.spread:
        spread(args.spread)
    else:
        sys.exit(refresh(args.write))
