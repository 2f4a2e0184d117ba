"""End to end: `mjgait run` writes a complete run folder; `simulate` and `report` use it."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
import yaml

from mjgait.design import constraints as cs
from mjgait.io import rrlog
from mjgait import runio

BASELINE = Path(__file__).parent / "baseline"  # the default config's committed gait


def _npz(path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return dict(data)


def _mjgait(*argv, check=True):
    out = subprocess.run([sys.executable, "-m", "mjgait.cli", *argv], capture_output=True,
                         text=True)
    if check:
        assert out.returncode == 0, out.stderr[-2000:]
    return out


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("runs") / "default"
    out = _mjgait("run", "--out", str(folder))
    return folder, out


def test_run_writes_every_file(run):
    folder, out = run
    for name in (runio.GAIT_YAML, runio.GAIT_NPZ, runio.SIM_YAML, runio.SIM_NPZ, runio.SIM_RRD,
                 runio.WALKER_XML):
        assert (folder / name).stat().st_size > 0, name
    gait = runio.read_yaml(folder / runio.GAIT_YAML)
    ours, committed = _npz(folder / runio.GAIT_NPZ), _npz(BASELINE / runio.GAIT_NPZ)
    assert gait["feasible"]  # the committed default gait, found again by the seeded optimiser
    assert np.abs(ours["q"] - committed["q"]).max() < 1e-6
    assert gait["J"] == pytest.approx(cs.cost(committed["t"], committed["tau"]), rel=1e-6)
    assert gait["stability"]["stable"]
    sim = runio.read_yaml(folder / runio.SIM_YAML)
    assert sim["summary"]["verdict"] == "walked" and sim["summary"]["passed"]
    stab = sim["stability"]  # within test_stability's band of the fitted decay
    assert stab["mujoco_decay_rate"] == pytest.approx(stab["max_abs_eigenvalue"], rel=0.03), stab
    assert "MuJoCo: walked 20 steps, phase clock" in out.stdout and "verdict: PASSED" in out.stdout


def test_sim_npz_replays(run):
    folder, _ = run
    data = _npz(folder / runio.SIM_NPZ)
    K = len(data["t"])
    assert data["qpos"].shape == (K, 7) and data["qvel"].shape == (K, 7)
    assert data["ctrl"].shape == (K, 4)
    assert np.diff(data["t"]).max() <= 0.002 + 1e-9, "a logged sample at least every 2 ms"
    assert data["impact_state"].shape == (20, 10) and data["impact_t"].shape == (20,)
    q_end = np.load(folder / "gait.npz")["q"][-1]  # the touchdown section: the gait's q(T)
    assert np.abs(data["impact_state"][-5:, :5] - q_end).max() < 0.01


def test_walker_xml_replays_the_walk(run):
    """walker.xml is the model that was simulated: from each logged state, one MuJoCo step with
    the logged ctrl gives the next logged state (the impacts log every physics step)."""
    folder, _ = run
    m = mujoco.MjModel.from_xml_path(str(folder / runio.WALKER_XML))
    d = mujoco.MjData(m)
    data = _npz(folder / runio.SIM_NPZ)
    t = data["t"]
    pairs = np.flatnonzero(np.isclose(np.diff(t), m.opt.timestep, rtol=1e-6, atol=0))
    assert len(pairs) > 100, "too few consecutive physics steps logged"
    for i in pairs[::len(pairs) // 50]:
        mujoco.mj_resetData(m, d)
        d.time, d.qpos[:], d.qvel[:], d.ctrl[:] = t[i], data["qpos"][i], data["qvel"][i], \
            data["ctrl"][i]
        mujoco.mj_step(m, d)
        assert np.allclose(d.qpos, data["qpos"][i + 1], rtol=0, atol=1e-9), f"sample {i}"
        assert np.allclose(d.qvel, data["qvel"][i + 1], rtol=0, atol=1e-6), f"sample {i}"


def test_rrd_holds_the_walk(run):
    folder, _ = run
    entities = rrlog.read_entities(folder / runio.SIM_RRD)
    K = len(_npz(folder / runio.SIM_NPZ)["t"])
    assert entities["sim/q/q1"] == K and entities["gait/q/q1"] == 1001
    assert any(path.startswith("sim/robot") for path in entities)
    steps = runio.read_yaml(folder / runio.SIM_YAML)["steps"]
    numeric = {k for k, v in steps[0].items() if isinstance(v, (int, float))
               and not isinstance(v, bool) and not k.startswith("t_") and k != "step"}
    logged = {path.removeprefix("sim/steps/") for path in entities if path.startswith("sim/steps/")}
    assert numeric <= logged, f"per-step metrics not in the log: {numeric - logged}"


def test_nothing_is_overwritten_silently(run):
    folder, _ = run
    before = (folder / runio.GAIT_YAML).read_bytes()
    again = _mjgait("run", "--out", str(folder), check=False)
    assert again.returncode == 2 and "exists; pass --force" in again.stderr
    resim = _mjgait("simulate", str(folder), check=False)
    assert resim.returncode == 2 and "--force" in resim.stderr
    assert (folder / runio.GAIT_YAML).read_bytes() == before


def test_report_from_the_run(run):
    pytest.importorskip("matplotlib")
    folder, _ = run
    _mjgait("report", str(folder))
    text = (folder / "report.md").read_text()
    assert "walked" in text
    gait = yaml.safe_load((folder / runio.GAIT_YAML).read_text())
    assert f"{gait['J']:.6g}" in text
    for n in (4, 5, 6, 7, 8):
        assert list(folder.glob(f"fig{n}_*.png")), f"figure {n} missing"
