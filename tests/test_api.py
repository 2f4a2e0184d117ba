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



@pytest.mark.parametrize("name", cfg.builtin_names())
def test_dump_config_reads_back_equal(name, tmp_path, capsys):
    """dump_config's YAML loads back to an equal config: a built-in's is its commented file, as
    `mjgait config NAME` prints it; an edited one's its keys, written where asked, never over
    a file unless forced."""
    from mjgait import cli

    config = mjgait.load_config(name)
    text = mjgait.dump_config(config)
    assert text == (cfg.CONFIG_DIR / f"{name}.yaml").read_text(encoding="utf-8")
    assert cli.main(["config", name]) == 0 and capsys.readouterr().out == text
    edited = dataclasses.replace(config, name="edited", problem=dataclasses.replace(
        config.problem, speed=config.problem.speed * 0.9))
    path = tmp_path / "edited.yaml"
    text = mjgait.dump_config(edited, path)
    assert path.read_text(encoding="utf-8") == text and mjgait.load_config(path) == edited
    with pytest.raises(runio.RunError, match="exists"):
        mjgait.dump_config(config, path)
    mjgait.dump_config(config, path, force=True)
    assert mjgait.load_config(path) == config


def test_a_walk_without_its_analysis(fresh_run, capsys):
    """analyse=False (`--no-analysis`): the walk alone, sim.yaml saying so, gait.yaml without a
    stability of its own (nor an earlier walk's), the result printing as a short table."""
    from mjgait import cli

    analysed = mjgait.simulate_gait(fresh_run, steps=3)
    assert analysed.stability is not None and "stability" in runio.read_yaml(
        fresh_run / runio.GAIT_YAML)
    walk = mjgait.simulate_gait(fresh_run, steps=3, force=True, analyse=False)
    sim = runio.read_yaml(fresh_run / runio.SIM_YAML)
    assert walk.stability is None and sim["stability"] is None and sim["analysed"] is False
    assert "stability" not in runio.read_yaml(fresh_run / runio.GAIT_YAML)
    assert walk.summary == {**analysed.summary, "decay_rate": walk.summary["decay_rate"]}
    text = repr(walk)
    assert text.startswith("SimulationResult") and "PASSED" in text and "not analysed" in text
    assert "<table>" in walk._repr_html_() and "max |λ|" in walk._repr_html_()
    assert cli.main(["simulate", str(fresh_run), "--force", "--steps", "3",
                     "--no-analysis"]) == 0
    assert "(not analysed)" in capsys.readouterr().out


def test_results_print_as_short_tables(fresh_run):
    gait = mjgait.optimise_gait("rabbit")
    lines = repr(gait).splitlines()
    assert lines[0] == "GaitResult" and len(lines) <= 8
    assert f"{gait.J:.2f} N²·m²·s" in repr(gait) and "every constraint met: True" in repr(gait)
    report_like = mjgait.ReportResult(folder=fresh_run, paths=(fresh_run / "a.png",))
    assert "a.png" in repr(report_like) and "a.png" in report_like._repr_html_()
