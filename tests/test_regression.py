"""CI regression: the committed reference gait walks in MuJoCo no worse than the committed baseline.

tests/baseline/gait.npz (a gait of the default config) is walked for the default config's steps and
its figures are compared with tests/baseline/sim_baseline.yaml: a figure worse than its baseline by
more than the tolerance in TOLERANCES fails. After an intended change, refresh the baseline with
    python -m tests.test_regression --refresh
(from the repository root) and commit the new sim_baseline.yaml.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import mujoco
import pytest
import yaml

from mjgait import config as cfg
from mjgait import simulate as sm
from mjgait.gait import Gait

BASELINE = Path(__file__).parent / "baseline"
BASELINE_YAML = BASELINE / "sim_baseline.yaml"
# summary key: (which way is better, tolerance in the key's unit)
TOLERANCES = {
    "step_error_last5": ("lower", 0.01),  # rad and rad/s
    "length_error_mean": ("lower", 0.002),  # m, mean |step length − the gait's|
    "friction_peak_of_mu": ("lower", 0.02),  # the verdict's friction figure
    "friction_strike_peak_of_mu": ("lower", 0.02),  # the heel strike's instantaneous peak
    "clearance_min": ("higher", 0.001),  # m
    "slip_max": ("lower", 0.0002),  # m per step
}


def figures() -> dict:
    """The baseline figures of the committed gait under the default config."""
    result = sm.simulate(cfg.load("rabbit"), Gait.load(BASELINE), progress=False)
    s = result.summary
    out = {key: float(s[key]) for key in TOLERANCES if key in s}  # all but length_error_mean
    out["length_error_mean"] = float(
        sum(abs(step["length_error"]) for step in result.steps) / len(result.steps))
    out["verdict"] = s["verdict"]
    return out


def _worse_by(direction: str, value: float, base: float) -> float:
    return value - base if direction == "lower" else base - value


@pytest.fixture(scope="module")
def current() -> dict:
    return figures()


def test_baseline_is_committed():
    base = yaml.safe_load(BASELINE_YAML.read_text())
    missing = set(TOLERANCES) - set(base["figures"])
    assert not missing, f"{missing}: refresh with python -m tests.test_regression --refresh"


def test_still_walks(current):
    assert current["verdict"] == "walked"


@pytest.mark.parametrize("key", TOLERANCES)
def test_no_worse_than_baseline(current, key):
    base = yaml.safe_load(BASELINE_YAML.read_text())["figures"][key]
    direction, tol = TOLERANCES[key]
    worse = _worse_by(direction, current[key], base)
    assert worse <= tol, (f"{key} = {current[key]:.6g}, baseline {base:.6g}: worse by {worse:.3g} "
                          f"> {tol:g} (after an intended change: python -m tests.test_regression "
                          f"--refresh)")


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
