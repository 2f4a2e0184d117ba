"""The Python API: `import mjgait` stays cheap, results carry their figures, and bad input raises a
MjgaitError (never SystemExit) with the CLI's message. The README's example and the documented
names are tests/test_docs.py's."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

import mjgait
from mjgait import config as cfg
from mjgait import runio

BASELINE = Path(__file__).parent / "baseline"


def test_import_is_cheap():
    code = ("import sys, mjgait; heavy = ('mujoco', 'rerun', 'matplotlib', 'scipy');"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("given, threads", [(None, "1"), ("2", "2")])
def test_import_sets_one_blas_thread_unless_told(given, threads):
    """The BLAS of a process that imports mjgait first runs on one thread (mjgait/__init__.py),
    and the user's own setting stands."""
    env = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS",
                                                            "MKL_NUM_THREADS")}
    if given is not None:
        env["OPENBLAS_NUM_THREADS"] = given
    code = "import os, mjgait; print(os.environ['OPENBLAS_NUM_THREADS'])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                         check=True)
    assert out.stdout.strip() == threads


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

