"""The Python API: the README's example runs as written, `import mjgait` stays cheap, and bad input
raises a MjgaitError (never SystemExit) with the CLI's message."""

from __future__ import annotations

import ast
import dataclasses
import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import mjgait
from mjgait import config as cfg
from mjgait import runio

README = Path(__file__).parents[1] / "README.md"
BASELINE = Path(__file__).parent / "baseline"


def _readme_example() -> str:
    """The one Python block under the README's `## Python` heading."""
    section = README.read_text().split("\n## Python\n", 1)[1].split("\n## ", 1)[0]
    (code,) = re.findall(r"```python\n(.*?)```", section, flags=re.S)
    return code


def test_readme_example_runs_as_written(tmp_path):
    pytest.importorskip("matplotlib")
    code = _readme_example()
    assert len(code.strip().splitlines()) <= 10
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    lines = out.stdout.splitlines()
    J = float(re.match(r"J = ([\d.]+) N²·m²·s", lines[0]).group(1))
    assert J == pytest.approx(2430.31, rel=0.01) and "feasible: True" in lines[0]
    assert lines[1].startswith("walked True max |λ| = 0.7")
    folder = tmp_path / "runs" / "notebook"
    assert yaml.safe_load((folder / "sim.yaml").read_text())["summary"]["steps"] == 10
    assert ast.literal_eval(lines[2]) == [p.name for p in sorted(folder.glob("fig*.png"))] + ["report.md"]


def test_import_is_cheap():
    code = ("import sys, mjgait; heavy = ('mujoco', 'rerun', 'matplotlib', 'scipy');"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_every_documented_name_is_exported_and_listed():
    """The names api.py's docstring and the README show (`mjgait.NAME`, the result types) resolve
    on `import mjgait`, and `dir(mjgait)` lists them (a notebook's tab completion)."""
    from mjgait import api

    documented = set(re.findall(r"^    (\w+)\(", api.__doc__, flags=re.M))
    documented |= set(re.findall(r"\bmjgait\.([A-Za-z]\w*)\b", README.read_text()))
    documented |= set(re.findall(r"`(\w+Result)`", README.read_text()))
    documented -= {"cli", "rrlog", "mjcf", "api"}  # modules named in prose, not API names
    assert {"build_library", "walk_schedule", "LibraryResult", "ScheduleResult"} <= documented
    missing = sorted(n for n in documented if not hasattr(mjgait, n))
    assert not missing, f"documented but not exported: {missing}"
    assert documented <= set(dir(mjgait)) and set(mjgait.__all__) <= set(dir(mjgait))
    for name in mjgait.__all__:
        assert getattr(mjgait, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        mjgait.nope


def test_results_carry_the_figures(rabbit, tmp_path):
    """A config built from a dict, optimised without a folder: the result holds its figures and
    nothing is written."""
    data = cfg.to_dict(rabbit)
    stages = data["optimiser"]["stages"]
    stages[0].update(population=40, max_evaluations=400)
    stages[1].update(maxiter=20, starts=1)
    result = mjgait.optimise_gait(data, seed=3)
    assert result.folder is None and result.paths == ()
    assert result.config.optimiser.seed == 3 and result.record["seed"] == 3
    assert result.J == result.record["J"] and set(result.constraints) == set(
        result.record["constraints"])
    assert result.success == result.record["feasible"] and result.success
    assert result.gait.q.shape == (1001, 5)
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.J = 0.0


@pytest.fixture
def fresh_run(tmp_path, rabbit) -> Path:
    """An optimised but not simulated run folder (the committed reference gait)."""
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / runio.GAIT_NPZ).write_bytes((BASELINE / runio.GAIT_NPZ).read_bytes())
    runio.write_yaml(folder / runio.GAIT_YAML, {"config": cfg.to_dict(rabbit)})
    return folder


def _nan_mass(rabbit):
    robot = dataclasses.replace(rabbit.robot, femur=dataclasses.replace(rabbit.robot.femur,
                                                                        mass=math.nan))
    return dataclasses.replace(rabbit, robot=robot)


CASES = {  # id: (call, error type, message)
    "dict with NaN": (lambda r, f: mjgait.load_config(_edit(r, "robot", "gravity", math.inf)),
                      cfg.ConfigError, "robot.gravity = inf: must be a finite number"),
    "not a config": (lambda r, f: mjgait.load_config(42), cfg.ConfigError,
                     "config: expected a name, a path or a mapping, got int"),
    "replaced Config": (lambda r, f: mjgait.optimise_gait(_nan_mass(r)), cfg.ConfigError,
                        "robot.femur.mass = nan: must be a finite number"),
    "seed -1": (lambda r, f: mjgait.optimise_gait(r, seed=-1), cfg.ConfigError,
                "optimiser.seed = -1: must be ≥ 0"),
    "perturb NaN": (lambda r, f: mjgait.simulate_gait(f, perturb=math.nan), cfg.ConfigError,
                    "perturb = nan: must be a finite number > −1"),
    "steps 2.5": (lambda r, f: mjgait.simulate_gait(f, steps=2.5), cfg.ConfigError,
                  "steps = 2.5: must be a whole number ≥ 1"),
    "clock": (lambda r, f: mjgait.simulate_gait(f, clock="sundial"), cfg.ConfigError,
              "clock = 'sundial'"),
    "no run folder": (lambda r, f: mjgait.simulate_gait(f / "nowhere"), runio.RunError,
                      "does not exist"),
    "report unsimulated": (lambda r, f: mjgait.make_report(f), runio.RunError,
                           "has no file sim.yaml, sim.npz"),
}


def _edit(rabbit, section, key, value) -> dict:
    data = cfg.to_dict(rabbit)
    data[section][key] = value
    return data


@pytest.mark.parametrize("case", CASES)
def test_bad_input_raises_one_error_type(case, rabbit, fresh_run):
    call, kind, message = CASES[case]
    before = sorted(p.name for p in fresh_run.iterdir())
    with pytest.raises(mjgait.MjgaitError) as err:
        call(rabbit, fresh_run)
    assert isinstance(err.value, kind) and message in str(err.value)
    assert sorted(p.name for p in fresh_run.iterdir()) == before
