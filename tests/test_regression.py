"""CI regression: the committed reference gait walks in MuJoCo as it did when the baseline was made.

tests/baseline/gait.npz (the default config's gait) is walked for the default config's steps, from
the fixed point and from +10 %, and its cycle is analysed; the figures of FIGURES are compared with
tests/baseline/sim_baseline.yaml, each within its tolerance in either direction (a figure that moves
is a change to look at, better or worse). The tolerances are a few times the spread measured
between runs of this machine and the rounding of the platform (the walk is deterministic: runs on
one machine agree bit for bit), and each is well below what a deliberate change moves:
`test_a_deliberate_change_trips_it` walks with kp doubled and checks that the comparison fails.
After an intended change, refresh the baseline with
    python -m tests.test_regression --refresh
(from the repository root) and commit the new sim_baseline.yaml.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import mujoco
import pytest
import yaml

from mjgait import config as cfg
from mjgait import simulate as sm
from mjgait import validate
from mjgait.gait import Gait

BASELINE = Path(__file__).parent / "baseline"
BASELINE_YAML = BASELINE / "sim_baseline.yaml"
FIGURES = {  # figure: tolerance in its unit, either direction
    "duration_error_settled": 0.0005,  # relative: 0.05 %
    "length_error_settled": 0.0005,  # relative
    "orbit_error_q_settled": 0.0003,  # rad
    "orbit_error_dq_settled": 0.005,  # rad/s
    "friction_peak_of_mu": 0.01,  # of μ
    "slip_max": 0.00002,  # m per step
    "step_error_last5": 0.001,  # rad and rad/s
    "decay_rate": 0.02,  # per step, from +10 %
    "max_abs_eigenvalue": 0.005,  # Poincaré map of the analytic closed loop
}


def figures(config: cfg.Config | None = None) -> dict:
    """The baseline figures of the committed gait under `config` (default: the built-in one)."""
    config = config or cfg.load("rabbit")
    gait = Gait.load(BASELINE)
    walk = sm.simulate(config, gait, progress=False).summary
    perturbed = sm.simulate(config, gait, perturb=config.simulation.perturb, progress=False)
    out = {key: walk[key] for key in FIGURES if key in walk}
    out["decay_rate"] = perturbed.summary["decay_rate"]
    out["max_abs_eigenvalue"] = validate.analyse(config, gait, config.simulation.clock).max_abs
    out["passed"] = walk["passed"]
    return {k: (float(v) if isinstance(v, float) else v) for k, v in out.items()}


def departures(current: dict, base: dict) -> dict[str, str]:
    """The figures outside their tolerance, each with what it was and is."""
    out = {}
    for key, tol in FIGURES.items():
        if current[key] is None or base[key] is None or abs(current[key] - base[key]) > tol:
            out[key] = f"{current[key]!r}, baseline {base[key]!r} (tolerance ±{tol:g})"
    return out


@pytest.fixture(scope="module")
def base() -> dict:
    return yaml.safe_load(BASELINE_YAML.read_text())["figures"]


@pytest.fixture(scope="module")
def current() -> dict:
    return figures()


def test_baseline_is_complete(base):
    missing = set(FIGURES) - set(base)
    assert not missing, f"{missing}: refresh with python -m tests.test_regression --refresh"


def test_still_passes(current):
    assert current["passed"]


@pytest.mark.parametrize("key", FIGURES)
def test_figure_matches_the_baseline(current, base, key):
    bad = departures(current, base)
    assert key not in bad, (f"{key} = {bad.get(key)} (after an intended change: "
                            "python -m tests.test_regression --refresh)")


def test_a_deliberate_change_trips_it(base, rabbit):
    """The comparison is sharp enough to see a change of the controller (kp × 2)."""
    changed = dataclasses.replace(rabbit, simulation=dataclasses.replace(
        rabbit.simulation, kp=2 * rabbit.simulation.kp))
    assert departures(figures(changed), base), "kp × 2 moved no figure beyond tolerance"


def _refresh() -> None:
    data = {
        "note": "written by `python -m tests.test_regression --refresh`; do not edit",
        "mujoco": mujoco.__version__,
        "figures": figures(),
    }
    BASELINE_YAML.write_text(yaml.safe_dump(data, sort_keys=False))
    print(f"wrote {BASELINE_YAML}")
    for key, value in data["figures"].items():
        print(f"  {key}: {value}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--refresh", action="store_true", help="rewrite sim_baseline.yaml")
    if parser.parse_args().refresh:
        _refresh()
    else:
        parser.print_help()
