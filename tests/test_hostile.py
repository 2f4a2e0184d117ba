"""Hostile input: every kind gives exit code 2, a short message naming the file, the key and the
problem, no traceback, and no new or changed file anywhere under the working folder.

The commands run in-process through `cli.main` (an exception escaping it would fail the test: that
is the traceback a user would see); `test_real_cli_*` run the installed entry point in a subprocess.
The run folders are copies of one real run: the committed reference gait, simulated for 2 steps.
"""

from __future__ import annotations

import hashlib
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from mjgait import api, cli, runio
from mjgait.design import solution
from mjgait import config as cfg
from mjgait.physics import model as md
from mjgait.design.gait import Gait

BASELINE = Path(__file__).parent / "baseline"


@pytest.fixture(scope="module")
def simulated(tmp_path_factory, rabbit) -> tuple[Path, int]:
    """A simulated run folder (gait.yaml, gait.npz, walker.xml, sim.yaml, sim.npz, sim.rrd) and
    how many times its `simulate_gait` built the analytic model."""
    folder = tmp_path_factory.mktemp("base") / "run"
    folder.mkdir()
    model = md.build(rabbit.robot)
    gait = Gait.load(BASELINE)
    gait.save(folder)
    constraints = solution.check(model, rabbit.problem, "exact", gait)
    runio.write_yaml(folder / runio.GAIT_YAML, {
        "config": cfg.to_dict(rabbit), "formulation": "exact", "seed": 0,
        "J": float(np.trapezoid(np.sum(gait.tau**2, axis=1), gait.t)), "J_unit": "N²·m²·s",
        "constraints": constraints,
        "max_violation": max(c["violation"] for c in constraints.values()),
        "fixed_point": solution.fixed_point(model, gait)})
    built, build = [], md.build
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(md, "build", lambda robot: built.append(robot) or build(robot))
        api.simulate_gait(folder, steps=2)
    return folder, len(built)


@pytest.fixture(scope="module")
def base(simulated) -> Path:
    return simulated[0]


def test_one_simulate_builds_the_model_once(simulated):
    """What a command builds travels down its calls: the walk, its companion, the Poincaré
    analysis and the log of one `simulate_gait` share one analytic model."""
    assert simulated[1] == 1


def _snapshot(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): "dir" if p.is_dir() else
            hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(root.rglob("*"))}


def _fails_cleanly(argv: list[str], root: Path, message: str, capsys) -> str:
    """Run the CLI in `root`; assert exit 2, one line naming `message`, nothing written."""
    before = _snapshot(root)
    try:
        code = cli.main(argv)
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert code == 2, f"exit {code}: {err}"
    assert message in err, err
    assert len(lines) == 1 and len(lines[0]) < 300, err
    assert _snapshot(root) == before, "a failed command wrote or changed a file"
    return err


def _npz(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return dict(data)


def _with_array(name: str, change):
    """A mutation of run/<name>.npz: `change(arrays)` edits the dict of arrays in place."""
    def mutate(run: Path):
        arrays = _npz(run / name)
        change(arrays)
        with open(run / name, "wb") as f:
            np.savez(f, **arrays)
    return mutate


def _write(name: str, data: bytes | str):
    def mutate(run: Path):
        path = run / name
        if path.is_dir():
            path.rmdir()
        path.write_bytes(data.encode() if isinstance(data, str) else data)
    return mutate


def _yaml_edit(name: str, change):
    def mutate(run: Path):
        record = yaml.safe_load((run / name).read_text())
        change(record)
        (run / name).write_text(yaml.safe_dump(record, allow_unicode=True))
    return mutate


def _truncate(name: str):
    def mutate(run: Path):
        data = (run / name).read_bytes()
        (run / name).write_bytes(data[: len(data) // 2])
    return mutate


def _replace_by_folder(name: str):
    def mutate(run: Path):
        (run / name).unlink()
        (run / name).mkdir()
    return mutate


def _nan_at(key, index):
    def change(a):
        a[key] = a[key].astype(float)
        a[key][index] = np.nan
    return change


def _set(key, value):
    def change(a):
        a[key] = value(a[key]) if callable(value) else value
    return change


def _drop(key):
    return lambda a: a.pop(key)


def _swap_t(a):
    a["t"][[3, 4]] = a["t"][[4, 3]]


def _config_set(path: str, value):
    def change(record):
        node = record["config"]
        *head, last = path.split(".")
        for key in head:
            node = node[int(key)] if key.isdigit() else node[key]
        node[int(last) if last.isdigit() else last] = value
    return change


# --- the config file: every value finite, typed and in range ------------------------------------

def _default() -> dict:
    return yaml.safe_load((cfg.CONFIG_DIR / "rabbit.yaml").read_text())


CONFIG_CASES = {  # id: (path in the YAML, value, message)
    "nan mass": ("robot.femur.mass", float("nan"), "robot.femur.mass = nan: must be a finite"),
    "inf tau_max": ("problem.tau_max", float("inf"), "problem.tau_max = inf: must be a finite"),
    "nan in q_initial": ("problem.q_initial.0", float("nan"), "problem.q_initial[0] = nan"),
    "nan timestep": ("simulation.timestep", float("nan"), "simulation.timestep = nan"),
    "huge integer": ("robot.gravity", 10**400, "robot.gravity = 1000000"),
    "gravity out of range": ("robot.gravity", 1e-300, "robot.gravity = 1e-300: must be in [0.1, 100]"),
    "mass out of range": ("robot.trunk.mass", 1e300, "robot.trunk.mass = 1e+300: must be ≤ 1000 kg"),
    "negative seed": ("optimiser.seed", -1, "optimiser.seed = -1: must be ≥ 0"),
    "population scipy rejects": ("optimiser.stages.1.population", 4,
                                 "optimiser.stages[1].population = 4: must be in [5, 100000]"),
    "mutation 2": ("optimiser.stages.1.mutation", [0.5, 2.0],
                   "optimiser.stages[1].mutation = [0.5, 2.0]: must be [min, max]"),
    "mutation negative": ("optimiser.stages.1.mutation", [-0.1, 1.0],
                          "optimiser.stages[1].mutation = [-0.1, 1.0]"),
    "mutation one value": ("optimiser.stages.1.mutation", [0.5],
                           "optimiser.stages[1].mutation = [0.5]: must be [min, max]"),
    "solref below 2 timesteps": ("simulation.solref", [0.0005, 1.0],
                                 "simulation.solref = [0.0005, 1.0]: the time constant must be ≥ 2"),
    "name with a quote": ("name", 'rab"bit', "name = 'rab\"bit': must be"),
    "empty name": ("name", "", "name = '': must be"),
    "bool seed": ("optimiser.seed", True, "optimiser.seed = True: expected int"),
    "fractional degree": ("optimiser.degree", 4.5, "optimiser.degree = 4.5: expected int"),
    "q_final a string": ("problem.q_final", "abc", "problem.q_final = 'abc': expected a list"),
    "four angles": ("problem.q_initial", [0.1, 0.2, 0.3, 0.4], "problem.q_initial = [0.1, 0.2, 0.3, 0.4]: needs 5 angles"),
    "link a list": ("robot.tibia", [1, 2], "robot.tibia: expected a mapping"),
    "inertia MuJoCo rejects": ("robot.tibia.inertia", 1e-9, "robot.tibia.inertia = 1e-09: must be ≥"),
    "log_every below timestep": ("simulation.log_every", 1e-9, "simulation.log_every = 1e-09: must be in [timestep = 0.0005, 0.01] s"),
    "hip limit out of reach": ("simulation.min_hip_height", 2.0,
                               "simulation.min_hip_height = 2.0: must be below the legs' reach"),
    "grid too large": ("optimiser.grid", 10**7, "optimiser.grid = 10000000: must be in [11, 10001]"),
    "no stages": ("optimiser.stages", [], "optimiser.stages: at least one stage"),
    "unknown clock": ("simulation.clock", "sundial", "simulation.clock = 'sundial'"),
    "perturb zero": ("simulation.perturb", 0.0, "simulation.perturb = 0.0: must be in (0, 1]"),
    "non-string key": ("robot.1", 2.0, "robot.1: unknown key"),
}


def _edited(path: str, value) -> dict:
    data = _default()
    *head, last = path.split(".")
    node = data
    for key in head:
        node = node[int(key)] if key.isdigit() else node[key]
    node[int(last) if last.isdigit() else last] = value
    return data


@pytest.mark.parametrize("case", CONFIG_CASES)
def test_bad_config_value(case, tmp_path, monkeypatch, capsys):
    path, value, message = CONFIG_CASES[case]
    monkeypatch.chdir(tmp_path)
    Path("bad.yaml").write_text(yaml.safe_dump(_edited(path, value), allow_unicode=True))
    err = _fails_cleanly(["optimise", "bad.yaml", "--out", "run"], tmp_path, message, capsys)
    assert err.startswith("mjgait: error: bad.yaml: ")
    with pytest.raises(cfg.ConfigError, match="^" + re.escape(message)):
        api.load_config(_edited(path, value))


CONFIG_FILES = {  # id: (file content, or a folder; message)
    "empty": ("", "bad.yaml: config: expected a mapping, got None"),
    "YAML syntax": ("robot: [1, 2\n", "bad.yaml: not valid YAML"),
    "not UTF-8": (b"name: rabbit\xff\xfe\n", "bad.yaml: not UTF-8 text"),
    "a list": ("- 1\n- 2\n", "bad.yaml: config: expected a mapping, got [1, 2]"),
    "python tag": ("!!python/object/apply:os.system ['echo hi']\n", "bad.yaml: not valid YAML"),
    "a folder": (None, "cannot read config 'bad.yaml': Is a directory"),
}


@pytest.mark.parametrize("case", CONFIG_FILES)
def test_bad_config_file(case, tmp_path, monkeypatch, capsys):
    content, message = CONFIG_FILES[case]
    monkeypatch.chdir(tmp_path)
    if content is None:
        Path("bad.yaml").mkdir()
    else:
        Path("bad.yaml").write_bytes(content if isinstance(content, bytes) else content.encode())
    _fails_cleanly(["optimise", "bad.yaml", "--out", "run"], tmp_path, message, capsys)


# --- the run folder: every file read is checked --------------------------------------------------

SIMULATE_CASES = {  # id: (mutation of the run folder, message)
    "truncated gait.npz": (_truncate("gait.npz"), "run/gait.npz: not a readable npz file"),
    "empty gait.npz": (_write("gait.npz", b""), "run/gait.npz: not a readable npz file"),
    "text gait.npz": (_write("gait.npz", "t, q\n"), "run/gait.npz: not a readable npz file"),
    "gait.npz a folder": (_replace_by_folder("gait.npz"), "has no file gait.npz"),
    "no tau": (_with_array("gait.npz", _drop("tau")), "run/gait.npz: no array 'tau'"),
    "q of the wrong shape": (_with_array("gait.npz", _set("q", lambda q: q[:, :4])),
                             "run/gait.npz: q has shape (1001, 4), expected (1001, 5)"),
    "q of strings": (_with_array("gait.npz", _set("q", lambda q: q.astype(str))),
                     "run/gait.npz: q holds <U"),
    "complex tau": (_with_array("gait.npz", _set("tau", lambda x: x + 1j)),
                    "run/gait.npz: tau holds complex128 values, not float"),
    "pickled objects": (_with_array("gait.npz", _set("dq", lambda x: x.astype(object))),
                        "run/gait.npz: not a readable npz file"),
    "t not from 0": (_with_array("gait.npz", _set("t", lambda t: t + 0.1)),
                     "run/gait.npz: t[0] = 0.1: a gait starts at t = 0"),
    "t not increasing": (_with_array("gait.npz", _swap_t), "run/gait.npz: t does not increase"),
    "one sample": (_with_array("gait.npz", lambda a: a.update({k: v[:1] for k, v in a.items()})),
                   "run/gait.npz: t has 1 samples"),
    "NaN in q": (_with_array("gait.npz", _nan_at("q", (3, 2))), "run/gait.npz: q[3, 2] = nan"),
    "NaN in tau": (_with_array("gait.npz", _nan_at("tau", (500, 1))),
                   "run/gait.npz: tau[500, 1] = nan: not finite"),
    "a standing gait": (_with_array("gait.npz", _set("q", lambda q: q * 0 + q[0])),
                        "run/gait.npz: the gait's phase θ (hip over the stance foot) does not"),
    "gait.yaml syntax": (_write("gait.yaml", "config: {robot: [\n"), "run/gait.yaml: not valid YAML"),
    "gait.yaml not UTF-8": (_write("gait.yaml", b"config: \xff\n"), "run/gait.yaml: not UTF-8 text"),
    "gait.yaml empty": (_write("gait.yaml", ""), "run/gait.yaml: empty"),
    "gait.yaml a list": (_write("gait.yaml", "- config\n"), "run/gait.yaml: holds a list"),
    "gait.yaml no config": (_yaml_edit("gait.yaml", lambda r: r.pop("config")),
                            "run/gait.yaml: no key 'config'"),
    "gait.yaml config a string": (_yaml_edit("gait.yaml", lambda r: r.update(config="rabbit")),
                                  "run/gait.yaml: config = 'rabbit': expected a mapping"),
    "gait.yaml NaN mass": (_yaml_edit("gait.yaml", _config_set("robot.femur.mass", float("nan"))),
                           "run/gait.yaml: config: robot.femur.mass = nan: must be a finite"),
    "gait.yaml bad solref": (_yaml_edit("gait.yaml", _config_set("simulation.solref", [1e-4, 1.0])),
                             "run/gait.yaml: config: simulation.solref = [0.0001, 1.0]"),
    "no gait.yaml": (lambda run: (run / "gait.yaml").unlink(), "has no file gait.yaml"),
}


def _copy(base: Path, root: Path, mutate) -> None:
    shutil.copytree(base, root / "run")
    mutate(root / "run")


@pytest.mark.parametrize("case", SIMULATE_CASES)
def test_bad_run_folder_for_simulate(case, base, tmp_path, monkeypatch, capsys):
    mutate, message = SIMULATE_CASES[case]
    monkeypatch.chdir(tmp_path)
    _copy(base, tmp_path, mutate)
    _fails_cleanly(["simulate", "run", "--force"], tmp_path, message, capsys)


REPORT_CASES = {
    "sim.yaml empty": (_write("sim.yaml", ""), "run/sim.yaml: empty"),
    "sim.yaml no summary": (_yaml_edit("sim.yaml", lambda r: r.pop("summary")),
                            "run/sim.yaml: no key 'summary'"),
    "sim.yaml no verdict": (_yaml_edit("sim.yaml", lambda r: r["summary"].pop("verdict")),
                            "run/sim.yaml: no key 'summary.verdict'"),
    "sim.yaml steps not mappings": (_yaml_edit("sim.yaml", lambda r: r.update(steps=[1, 2])),
                                    "run/sim.yaml: steps[0]: expected a mapping"),
    "sim.npz no stance": (_with_array("sim.npz", _drop("stance")), "run/sim.npz: no array 'stance'"),
    "sim.npz stance 2": (_with_array("sim.npz", _set("stance", lambda s: s + 2)),
                         "run/sim.npz: stance must be 0 (leg a) or 1 (leg b)"),
    "sim.npz float stance": (_with_array("sim.npz", _set("stance", lambda s: s + 0.5)),
                             "run/sim.npz: stance holds float64 values, not int"),
    "sim.npz NaN in q": (_with_array("sim.npz", _nan_at("q", (0, 0))), "run/sim.npz: q[0, 0] = nan"),
    "sim.npz impact_state shape": (_with_array("sim.npz", _set("impact_state", lambda x: x[:, :5])),
                                   "run/sim.npz: impact_state has shape"),
    "sim.npz truncated": (_truncate("sim.npz"), "run/sim.npz: not a readable npz file"),
    "no sim.npz": (lambda run: (run / "sim.npz").unlink(), "has no file sim.npz"),
    "gait.yaml no fixed_point": (_yaml_edit("gait.yaml", lambda r: r.pop("fixed_point")),
                                 "run/gait.yaml: no key 'fixed_point'"),
    "gait.yaml short fixed point": (
        _yaml_edit("gait.yaml", lambda r: r["fixed_point"].update(q=[0.1] * 4)),
        "run/gait.yaml: fixed_point.q: expected a list of 5 finite numbers"),
    "gait.yaml J a string": (_yaml_edit("gait.yaml", lambda r: r.update(J="lots")),
                             "run/gait.yaml: J = 'lots': expected a finite number"),
    "gait.yaml J NaN": (_yaml_edit("gait.yaml", lambda r: r.update(J=float("nan"))),
                        "run/gait.yaml: J = nan: expected a finite number"),
    "gait.yaml eigenvalues": (
        _yaml_edit("gait.yaml", lambda r: r["stability"].update(eigenvalues=[[1.0]])),
        "run/gait.yaml: stability.eigenvalues[0]: expected a list of 2 finite numbers"),
    "NaN in the gait's tau": (_with_array("gait.npz", _nan_at("tau", (0, 0))),
                              "run/gait.npz: tau[0, 0] = nan"),
}


@pytest.mark.parametrize("case", REPORT_CASES)
def test_bad_run_folder_for_report(case, base, tmp_path, monkeypatch, capsys):
    pytest.importorskip("matplotlib")
    mutate, message = REPORT_CASES[case]
    monkeypatch.chdir(tmp_path)
    _copy(base, tmp_path, mutate)
    _fails_cleanly(["report", "run"], tmp_path, message, capsys)


# --- arguments ---------------------------------------------------------------------------------

ARGUMENT_CASES = {  # id: (argv, message)
    "perturb nan": (["simulate", "run", "--force", "--perturb", "nan"], "perturb = nan: must be a"),
    "perturb inf": (["simulate", "run", "--force", "--perturb", "inf"], "perturb = inf: must be a"),
    "perturb -1": (["simulate", "run", "--force", "--perturb", "-1"], "perturb = -1.0: must be"),
    "steps 0": (["simulate", "run", "--force", "--steps", "0"], "'0' is not a positive whole"),
    "clock": (["simulate", "run", "--force", "--clock", "sundial"], "invalid choice: 'sundial'"),
    "simulated already": (["simulate", "run"], "was simulated already; pass --force"),
    "run folder a file": (["simulate", "run/sim.yaml"], "'run/sim.yaml' is not a folder"),
    "no run folder": (["simulate", "nowhere"], "run folder 'nowhere' does not exist"),
    "seed -1": (["optimise", "rabbit", "--out", "new", "--seed", "-1"], "optimiser.seed = -1"),
    "seed 1.5": (["optimise", "rabbit", "--out", "new", "--seed", "1.5"], "invalid int value"),
    "out exists": (["optimise", "rabbit", "--out", "run"], "exists; pass --force"),
    "force on a folder that is no run": (["optimise", "rabbit", "--out", "other", "--force"],
                                         "'other' is not a run folder (no gait.yaml)"),
    "out a file": (["optimise", "rabbit", "--out", "other/notes.txt", "--force"],
                   "'other/notes.txt' exists and is not a folder"),
    "no such built-in": (["config", "rabbbit"], "no built-in config 'rabbbit'"),
    "report of an unsimulated run": (["report", "fresh"], "has no file sim.yaml, sim.npz"),
}


@pytest.mark.parametrize("case", ARGUMENT_CASES)
def test_bad_argument(case, base, tmp_path, monkeypatch, capsys):
    argv, message = ARGUMENT_CASES[case]
    monkeypatch.chdir(tmp_path)
    shutil.copytree(base, tmp_path / "run")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("not a run\n")
    (tmp_path / "fresh").mkdir()
    for name in (runio.GAIT_YAML, runio.GAIT_NPZ):
        shutil.copy(base / name, tmp_path / "fresh" / name)
    _fails_cleanly(argv, tmp_path, message, capsys)


def test_real_cli_exits_2_without_traceback(base, tmp_path):
    """The installed `mjgait` script, as a user runs it: one line on stderr, exit 2, nothing
    written. It is beside this interpreter (CI installs the package), or the test fails."""
    script = Path(sys.executable).parent / "mjgait"
    assert script.is_file(), f"no installed mjgait script beside {sys.executable}: pip install -e ."
    shutil.copytree(base, tmp_path / "run")
    _with_array("gait.npz", _nan_at("tau", (10, 3)))(tmp_path / "run")
    before = _snapshot(tmp_path)
    for argv, message in ((["simulate", "run", "--force"], "run/gait.npz: tau[10, 3] = nan"),
                          (["simulate", "run", "--perturb", "nan"], "perturb = nan")):
        out = subprocess.run([script, *argv], cwd=tmp_path, capture_output=True, text=True)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2 and len(lines) == 1, out.stderr
        assert lines[0].startswith("mjgait: error: ") and message in lines[0]
    assert _snapshot(tmp_path) == before
