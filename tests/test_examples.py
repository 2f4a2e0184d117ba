"""examples/: each script run as a researcher starts it, `python examples/X.py --small OUT`, and
judged by what it writes and prints (the files it names, J and the verdicts it prints against the
run files), not by its exit code alone; bad input is one line and exit 2.

The three small runs take 20–35 s each, mostly on one core (the Dask one's cases on its two
workers), so the module starts the selected ones together, each in its own folder, and each test
waits for its own: 49 s on this 2-core machine instead of 79 s one after another (measured)."""

from __future__ import annotations

import importlib.util
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import mjgait

ROOT = Path(__file__).parents[1]
EXAMPLES = ("own_robot", "library_schedule", "dask_campaign")
HAS_DASK = importlib.util.find_spec("distributed") is not None
TIMEOUT = 600  # s, for each example


def _command(name: str, *args: str) -> list[str]:
    return [sys.executable, str(ROOT / "examples" / f"{name}.py"), *args]


@pytest.fixture(scope="module")
def runs(request, tmp_path_factory) -> dict:
    """{name: (OUT, process, stdout file, stderr file)} of the examples whose tests are selected,
    all started at once; their output goes to files (a full pipe would stall one)."""
    selected = {item.name for item in request.session.items if item.path == request.path}
    started = {}
    for name in EXAMPLES:
        if f"test_{name}" not in selected or (name == "dask_campaign" and not HAS_DASK):
            continue
        folder = tmp_path_factory.mktemp(name)
        stdout, stderr = folder / "stdout.txt", folder / "stderr.txt"
        with stdout.open("w") as out, stderr.open("w") as err:
            process = subprocess.Popen(_command(name, "--small", str(folder / "out")),
                                       cwd=folder, stdout=out, stderr=err)
        started[name] = (folder / "out", process, stdout, stderr)
    yield started
    for _, process, _, _ in started.values():
        if process.poll() is None:
            process.kill()


def _finished(runs: dict, name: str) -> tuple[Path, list[str]]:
    """The example's OUT and stdout lines, once it has exited 0."""
    out, process, stdout, stderr = runs[name]
    code = process.wait(timeout=TIMEOUT)
    assert code == 0, f"{name} exited {code}:\n{stderr.read_text()[-3000:]}"
    return out, stdout.read_text().splitlines()


def _line(lines: list[str], pattern: str) -> re.Match:
    """The one printed line matching `pattern` (its groups)."""
    found = [m for m in map(re.compile(pattern).fullmatch, lines) if m]
    assert len(found) == 1, f"{pattern!r}: {len(found)} lines match in\n" + "\n".join(lines)
    return found[0]


def _J(lines: list[str], gait_yaml: Path) -> float:
    m = _line(lines, r"J = ([\d.]+) N²·m²·s, feasible: True")
    J = float(m[1])
    assert math.isfinite(J) and J > 0
    assert J == pytest.approx(yaml.safe_load(gait_yaml.read_text())["J"], abs=0.005)
    return J


def _survived(lines: list[str], stress_yaml: Path, names: list[str]) -> dict:
    """{axis: (survived, failed)} as printed, which are stress.yaml's; the axes the --small
    config names, each bracketed."""
    record = yaml.safe_load(stress_yaml.read_text())
    assert list(record["axes"]) == names and record["quick"] and record["steps"] == 6
    assert record["undisturbed_passes"]
    assert _line(lines, r"stress: (\d+) cases in [\d.]+ s, undisturbed walk survives")[1] == str(
        record["cases"])
    out = {}
    for name in names:
        m = _line(lines, rf"  {name}: survived ([\d.e-]+), failed ([\d.e-]+) .*")
        axis = record["axes"][name]
        assert (float(m[1]), float(m[2])) == pytest.approx((axis["survived"], axis["failed"]),
                                                           rel=1e-3)
        out[name] = (float(m[1]), float(m[2]))
    return out


def test_own_robot(runs):
    out, lines = _finished(runs, "own_robot")
    config = mjgait.load_config(out / "rabbit-payload.yaml")  # the YAML it wrote, loadable
    assert config.name == "rabbit-payload" and config.robot.trunk.mass == 24.0
    assert config.robot.femur == mjgait.load_config("rabbit").robot.femur
    run = out / "run"
    for name in ("gait.yaml", "gait.npz", "sim.yaml", "sim.rrd", "walker.xml",
                 "stress/stress.yaml", "stress/survival.png"):
        assert (run / name).stat().st_size > 0, name
    assert _J(lines, run / "gait.yaml") > 2430.31 * 1.01  # the payload costs torque: above rabbit's
    m = _line(lines, r"MuJoCo: (walked|fell) (\d+) steps at ([\d.]+) m/s, verdict (PASSED|FAILED)"
                     r", max \|λ\| = ([\d.]+)")
    summary = yaml.safe_load((run / "sim.yaml").read_text())["summary"]
    assert (m[1], int(m[2]), m[4]) == (summary["verdict"], summary["steps"], "PASSED") == (
        "walked", 6, "PASSED") and summary["passed"]
    assert abs(float(m[3]) - 1.0) < 0.02 and 0 < float(m[5]) < 1  # the design's speed, stable
    (survived, failed), = _survived(lines, run / "stress" / "stress.yaml", ["mu"]).values()
    assert 0.05 <= failed < survived < 0.7  # a floor slipperier than μ 0.7 that it still walks


def test_library_schedule(runs):
    out, lines = _finished(runs, "library_schedule")
    library = yaml.safe_load((out / "library.yaml").read_text())
    assert library["config"] == "rabbit-library" and library["failed"] == []
    gaits = [_line(lines, rf"gait {v} m/s: J = ([\d.]+) N²·m²·s, not walked alone")
             for v in ("0.70", "0.80")]
    J = [float(m[1]) for m in gaits]
    assert J == pytest.approx([row["J"] for row in library["gaits"]], abs=0.05)
    assert 0 < J[0] < J[1] and all(map(math.isfinite, J))  # faster costs more
    for name in ("library.png", "v0.70/gait.npz", "v0.80/gait.npz", "transition/speed.png",
                 "transition/sim.rrd", "transitions/v0.70-v0.80/gait.yaml"):
        assert (out / name).stat().st_size > 0, name
    record = yaml.safe_load((out / "transition" / "transition.yaml").read_text())
    assert record["schedule"] == [0.7, 0.8] and record["verdict"]["passed"]
    assert [t["from"] for t in record["transition_gaits"]] == [0.7]  # through a transition gait
    _line(lines, r"transition gait 0.7 → 0.8 m/s \(step 1 of 1\): J = [\d.]+ N²·m²·s")
    for seg in record["verdict"]["segments"]:
        m = _line(lines, rf"  segment {seg['scheduled']:g} m/s: walked ([\d.]+) m/s \(.*\), ok")
        assert float(m[1]) == pytest.approx(seg["scheduled"], rel=0.03)
    _line(lines, r"schedule 0.7,0.8 m/s: walked, verdict PASSED; written to .*")


@pytest.mark.skipif(not HAS_DASK, reason="Dask (distributed) is not installed")
def test_dask_campaign(runs):
    out, lines = _finished(runs, "dask_campaign")
    run = out / "run"
    assert _J(lines, run / "gait.yaml") == pytest.approx(2430.31, rel=0.01)  # `rabbit`'s gait
    _line(lines, rf"stress campaign of {re.escape(str(run))} on the Dask scheduler "
                 r"tcp://127\.0\.0\.1:\d+")
    assert (run / "stress" / "survival.png").stat().st_size > 1000
    (survived, failed), = _survived(lines, run / "stress" / "stress.yaml", ["delay"]).values()
    assert 0 < survived < failed <= 0.032  # s: the ladder's 8–64 physics steps of 0.5 ms


@pytest.mark.parametrize("name, args, says", [
    ("own_robot", ["--small", "{tmp}"], "--force"),  # an earlier OUT/run: not overwritten
    ("library_schedule", ["--config", "{tmp}/nope.yaml", "{tmp}/lib"], "cannot read config"),
    ("dask_campaign", ["--run", "{tmp}", "--cluster", "localhost:8786", "{tmp}"],
     "tcp://HOST:PORT"),
    ("dask_campaign", ["--small", "{tmp}"], "needs Dask: pip install 'mjgait[cluster]'")])
def test_bad_input_is_one_line(name, args, says, tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "gait.yaml").write_text("config: {}\n")
    env = None
    if "needs Dask" in says:  # as without the extra: `import distributed` fails
        (tmp_path / "nodask").mkdir()
        (tmp_path / "nodask" / "distributed.py").write_text("raise ImportError('no Dask')\n")
        env = {**os.environ, "PYTHONPATH": str(tmp_path / "nodask")}
    elif name == "dask_campaign" and not HAS_DASK:
        pytest.skip("Dask (distributed) is not installed")
    out = subprocess.run(_command(name, *(a.format(tmp=tmp_path) for a in args)), cwd=tmp_path,
                         capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 2 and out.stdout == ""
    assert len(out.stderr.strip().splitlines()) == 1 and says in out.stderr, out.stderr
    assert out.stderr.startswith(f"{name}: ")
