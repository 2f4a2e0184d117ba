"""Configs load into checked dataclasses; bad ones fail with one clear message naming the key."""

from __future__ import annotations

import subprocess
import sys

import pytest
import yaml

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
    ("simulation.timestep", 0.01, "simulation.timestep = 0.01: must be in [1e-05, 0.001] s"),
    ("problem.q_initial.0", -0.3, "problem.q_initial"),  # swing foot off the ground
])
def test_bad_values_name_the_key(path, value, message):
    with pytest.raises(cfg.ConfigError) as err:
        cfg.from_dict(_edit(path, value))
    assert message in str(err.value)


def test_trunk_not_periodic_is_reported():
    data = _edit("problem.q_final.2", 0.0936)  # trunk leans 0.1 rad further back at T...
    data["problem"]["q_final"][3] = 0.5499  # ...the swing femur unchanged: feet stay put
    with pytest.raises(cfg.ConfigError, match="not periodic, relabel"):
        cfg.from_dict(data)


def test_swing_foot_off_the_ground_is_reported():
    with pytest.raises(cfg.ConfigError, match="off the ground"):
        cfg.from_dict(_edit("problem.q_initial.1", 0.5))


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


def test_cli_config_prints_loadable_yaml(tmp_path):
    out = subprocess.run([sys.executable, "-m", "mjgait.cli", "config", "rabbit-hardware"],
                         capture_output=True, text=True, check=True)
    path = tmp_path / "copy.yaml"
    path.write_text(out.stdout)
    assert cfg.load(path) == cfg.load("rabbit-hardware")
