"""Configs load into checked dataclasses; bad ones fail with one clear message naming the key."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

from mjgait.physics import boundary as bd
from mjgait import config as cfg


def _default() -> dict:
    return yaml.safe_load((cfg.CONFIG_DIR / "rabbit.yaml").read_text())


def test_builtin_configs_load_and_round_trip():
    assert {"rabbit", "rabbit-hardware"} <= set(cfg.builtin_names())
    for name in cfg.builtin_names():
        config = cfg.load(name)
        assert cfg.from_dict(cfg.to_dict(config)) == config
    rabbit = cfg.load("rabbit")
    assert rabbit.problem.T == pytest.approx(0.5)
    assert rabbit.problem.mu_opt == pytest.approx(0.63)
    assert rabbit.robot.trunk.mass == 20.0 and rabbit.robot.femur.com == 0.163
    assert cfg.load("rabbit-hardware").robot.trunk.mass == 12.0


def _edit(path: str, value):
    data = _default()
    *head, last = path.split(".")
    node = data
    for key in head:
        node = node[key] if not key.isdigit() else node[int(key)]
    if value is _DELETE:
        del node[last]
    elif last.isdigit():
        node[int(last)] = value
    else:
        node[last] = value
    return data


_DELETE = object()


@pytest.mark.parametrize("path, value, message", [
    ("robot.tibia.massa", 3.2, "robot.tibia.massa: unknown key"),
    ("problem.speed", _DELETE, "problem.speed: missing key"),
    ("problem.tau_max", "a lot", "problem.tau_max = 'a lot': expected float"),
    ("robot.femur.mass", -6.8, "robot.femur.mass = -6.8: must be positive"),
    ("robot.trunk.inertia", 0.0, "robot.trunk.inertia = 0.0: must be positive"),
    ("robot.tibia.com", 0.5, "robot.tibia.com = 0.5: the centre of mass must lie on the link"),
    ("problem.friction_margin", 1.0, "problem.friction_margin = 1.0"),
    ("optimiser.formulation", "magic", "optimiser.formulation = 'magic'"),
    ("optimiser.stages.0.method", "ga", "optimiser.stages[0].method = 'ga'"),
    ("problem.constraints_off", ["frction"], "problem.constraints_off = ['frction']: each "
     "once, of ['knees', 'clearance'"),
    ("problem.constraints_off", ["knees", "knees"], "problem.constraints_off = ['knees', "
     "'knees']: each once"),
    ("optimiser.stages.1.when", "sometimes", "optimiser.stages[1].when = 'sometimes': must be "
     "one of ['always', 'infeasible']"),
    ("optimiser.stages.0.when", "infeasible", "optimiser.stages[0].when = 'infeasible': the "
     "first stage has no stage before it"),
    ("simulation.timestep", 0.01, "simulation.timestep = 0.01: must be in [1e-05, 0.001] s"),
    ("problem.boundary", "loose", "problem.boundary = 'loose': must be one of"),
    ("problem.q_final", _DELETE, "problem.q_final: missing key (needed with boundary: fixed)"),
    ("problem.q_initial", [0.1, 0.2], "problem.q_initial = [0.1, 0.2]: needs 5 angles"),
    ("problem.touchdown_vx_max", -1.0, "problem.touchdown_vx_max = -1.0: must be positive"),
    ("problem.stance_load_min", -5.0, "problem.stance_load_min = -5.0: must be ≥ 0"),
    ("optimiser.stages.1.grid", 5, "optimiser.stages[1].grid = 5: must be ≥ 11 nodes"),
    ("robot.foot_radius", 0.0, "robot.foot_radius = 0.0: must be in (0, 0.02] m"),
    ("robot.foot_radius", 0.05, "robot.foot_radius = 0.05: must be in (0, 0.02] m"),
    ("simulation.foot_radius", 0.002, "simulation.foot_radius: moved to robot.foot_radius"),
    ("transitions.steps", [1, 2], "transitions.steps = [1, 2]: must be distinct step counts"),
    ("transitions.steps_via", [2, 2], "transitions.steps_via = [2, 2]: must be distinct"),
    ("transitions.steps", [2.0], "transitions.steps[0] = 2.0: expected int"),
    ("transitions.homotopy", 0, "transitions.homotopy = 0: must be in [1, 100]"),
    ("transitions.grid_refine", 0, "transitions.grid_refine = 0: must be in [1, 8]"),
    ("transitions.maxiter", 0, "transitions.maxiter = 0: must be in [1, 1000]"),
    ("transitions.stance_load", -1.0, "transitions.stance_load = -1.0: must be ≥ 0 N"),
    ("transitions.stance_load", float("nan"), "transitions.stance_load = nan: must be a finite"),
    ("transitions.friction_margin", 1.0, "transitions.friction_margin = 1.0: must be in [0, 1)"),
    ("transitions.start_friction_margin", -0.1,
     "transitions.start_friction_margin = -0.1: must be in [0, 1)"),
    ("problem.start_friction_margin", 1.5, "problem.start_friction_margin = 1.5: must be in"),
    ("transitions.sweeps", 2, "transitions.sweeps: unknown key"),
    ("stress.basin_samples", 0, "stress.basin_samples = 0: must be in [1, 1024]"),
    ("stress.probes", 2.5, "stress.probes = 2.5: expected int"),
    ("stress.quick_coarser", float("inf"), "stress.quick_coarser = inf: must be a finite"),
    ("stress.quick_coarser", 0.5, "stress.quick_coarser = 0.5: must be in [1, 100]"),
    ("stress.axes", [{"name": "push", "first": 1.0, "top": 2.0, "resolution": 0.5}],
     "stress.axes[0].name = 'push': no such axis"),
    ("stress.axes", [{"name": "mu", "first": 0.3, "top": 0.2, "resolution": 0.01}],
     "stress.axes[0]: first = 0.3, top = 0.2: must be 0 < first < top"),
    ("stress.axes", [{"name": "mu", "first": 0.1, "top": 0.2, "resolution": 0.0}],
     "stress.axes[0].resolution = 0.0: must be in (0, top)"),
    ("stress.axes", [{"name": "mu", "first": 0.1, "top": 0.2}], "stress.axes[0].resolution: "
     "missing key"),
    ("stress.axes", [{"name": "mu", "first": 0.1, "top": 0.2, "resolution": 0.01}] * 2,
     "names an axis twice"),
])
def test_bad_values_name_the_key(path, value, message):
    with pytest.raises(cfg.ConfigError) as err:
        cfg.from_dict(_edit(path, value))
    assert message in str(err.value)


def _physics_check(data: dict) -> None:
    config = cfg.from_dict(data)  # the data is fine; the physics is checked where it is used
    bd.check(config.robot, config.problem)


def test_trunk_not_periodic_is_reported():
    data = _edit("problem.q_final.2", 0.0936)  # trunk leans 0.1 rad further back at T...
    data["problem"]["q_final"][3] = 0.5499  # ...the swing femur unchanged: feet stay put
    with pytest.raises(cfg.ConfigError, match="problem.q_final = .*not periodic, relabel"):
        _physics_check(data)


def test_swing_foot_off_the_ground_is_reported():
    for key, value in (("problem.q_initial.1", 0.5), ("problem.q_initial.0", -0.3)):
        with pytest.raises(cfg.ConfigError, match="problem.q_initial = .*off the ground"):
            _physics_check(_edit(key, value))


def test_a_free_boundary_needs_no_table4_and_is_not_checked_as_one():
    data = _edit("problem.boundary", "free")
    del data["problem"]["q_initial"], data["problem"]["q_final"]
    config = cfg.from_dict(data)
    assert config.problem.q_initial is None and config.problem.q_final is None
    bd.check(config.robot, config.problem)  # nothing to check before the optimiser finds it
    assert cfg.from_dict(cfg.to_dict(config)) == config
    guess_with_wrong_trunk = _edit("problem.boundary", "free")
    guess_with_wrong_trunk["problem"]["q_final"][2] = 0.3  # a guess need not be a step
    bd.check(cfg.from_dict(guess_with_wrong_trunk).robot,
             cfg.from_dict(guess_with_wrong_trunk).problem)


def test_config_does_not_import_the_physics():
    code = ("import sys, mjgait.config; bad = [m for m in sys.modules if m.startswith("
            "('mjgait.physics', 'mjgait.design', 'mjgait.sim'))]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_cli_not_periodic_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_edit("problem.q_initial.1", 0.5), allow_unicode=True))
    out = subprocess.run([sys.executable, "-m", "mjgait.cli", "optimise", str(bad), "--out",
                          str(tmp_path / "run")], capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mjgait: error: problem.q_initial = ")
    assert "off the ground" in lines[0] and not (tmp_path / "run").exists()


def test_cli_bad_config_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(_edit("robot.femur.mass", -1.0)))
    out = subprocess.run([sys.executable, "-m", "mjgait.cli", "optimise", str(bad), "--out",
                          str(tmp_path / "run")], capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        f"mjgait: error: {bad}: robot.femur.mass = -1.0: must be positive"]
    assert not (tmp_path / "run").exists()


def test_cli_missing_run_folder_and_missing_file(tmp_path):
    for argv, text in ((["simulate", str(tmp_path / "nope")], "does not exist"),
                       (["optimise", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "r")],
                        "cannot read config")):
        out = subprocess.run([sys.executable, "-m", "mjgait.cli", *argv], capture_output=True,
                             text=True)
        assert out.returncode == 2 and "Traceback" not in out.stderr
        assert text in out.stderr


@pytest.mark.parametrize("module", ["mjgait.cli", "mjgait"])  # `python -m mjgait` too
def test_cli_config_prints_loadable_yaml(tmp_path, module):
    out = subprocess.run([sys.executable, "-m", module, "config", "rabbit-hardware"],
                         capture_output=True, text=True, check=True)
    path = tmp_path / "copy.yaml"
    path.write_text(out.stdout)
    assert cfg.load(path) == cfg.load("rabbit-hardware")


def test_transition_settings_default_to_the_measured_ones_and_are_recorded():
    """A config without a `transitions` section (a run folder made before it) gets the defaults;
    the section is recorded with the rest (gait.yaml's `config`) and read back."""
    data = _default()
    del data["transitions"]
    config = cfg.from_dict(data)
    assert config.transitions == cfg.load("rabbit").transitions
    data = _edit("transitions.steps", [2])
    assert cfg.from_dict(cfg.to_dict(cfg.from_dict(data))).transitions.steps == (2,)
