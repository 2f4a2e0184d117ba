"""report.write_report on a synthetic run folder: five PNGs of the stated sizes, not blank, and a
report.md whose numbers are those of gait.yaml and sim.yaml.

The gait is a smooth motion between the rabbit config's Table 4 configurations (torques from the
inverse dynamics); the "MuJoCo" run repeats it for 3 steps with small noise, legs alternating.
"""

from __future__ import annotations

import math
import struct
import sys

import numpy as np
import pytest

from mjgait import config as cfg
from mjgait.physics import model as md
from mjgait import runio
from mjgait.design import solution
from mjgait.design.gait import Gait

plt_image = pytest.importorskip("matplotlib.image")
from mjgait.io import plots, report  # noqa: E402

SIZES = {"fig4_phase.png": (1600, 1000), "fig5_reaction.png": (1600, 1000),
         "fig6_torques.png": (1600, 1000), "fig7_walking.png": (1600, 700),
         "fig8_swing_foot.png": (1600, 700)}
STEPS, EVERY, DT = 3, 5, 0.002  # simulated steps, gait samples per logged sample, s between steps


def _gait(problem: cfg.Problem, model: md.Model) -> Gait:
    """Straight interpolation of Table 4 plus a swing-knee bend sin(πs), sampled at 1001 times."""
    t = np.linspace(0.0, problem.T, 1001)[:, None]
    w = np.pi / problem.T
    bend = np.array([0, 0, 0, 0, 0.5])
    rate = (np.array(problem.q_final) - np.array(problem.q_initial)) / problem.T
    q = np.array(problem.q_initial) + rate * t + bend * np.sin(w * t)
    dq = rate + bend * w * np.cos(w * t)
    ddq = -bend * w**2 * np.sin(w * t)
    tau = md.inverse_dynamics(model, q, dq, ddq)[:, 1:]
    return Gait(t=t[:, 0], q=q, dq=dq, ddq=ddq, tau=tau)


def _sim(model: md.Model, gait: Gait, fixed: dict, rng) -> dict[str, np.ndarray]:
    """sim.npz arrays: the gait repeated STEPS times with noise, the stance leg alternating."""
    idx = np.arange(0, len(gait.t), EVERY)
    length = float(md.swing_foot(model, gait.q[-1], gait.dq[-1])[0][0])
    rows = {key: [] for key in ("t", "stance", "q", "dq", "q_ref", "dq_ref", "tau", "foot_force",
                                "stance_foot", "swing_height")}
    for k in range(STEPS):
        noise = lambda *shape: 0.005 * (k + 1) * rng.standard_normal((len(idx), *shape))  # noqa: E731
        q, dq = gait.q[idx] + noise(5), gait.dq[idx] + noise(5)
        force = np.zeros((len(idx), 2, 2))
        force[:, k % 2] = md.ground_reaction(model, q, dq, gait.ddq[idx]) * (1 + noise(1))
        rows["t"].append(k * (gait.T + DT) + gait.t[idx])
        rows["stance"].append(np.full(len(idx), k % 2))
        rows["q"].append(q), rows["dq"].append(dq)
        rows["q_ref"].append(gait.q[idx]), rows["dq_ref"].append(gait.dq[idx])
        rows["tau"].append(gait.tau[idx] + 200 * noise(4))
        rows["foot_force"].append(force)
        rows["stance_foot"].append(np.tile([k * length, 0.0], (len(idx), 1)))
        rows["swing_height"].append(np.maximum(md.swing_foot(model, q, dq)[0][:, 1], 0.0))
    sim = {key: np.concatenate(value) for key, value in rows.items()}
    hip = md.points(model, sim["q"])[:, md.POINTS.index("hip")] + sim["stance_foot"]
    sim["qpos"] = np.column_stack([hip, sim["q"]])
    sim["qvel"] = np.column_stack([np.zeros((len(hip), 2)), sim["dq"]])
    sim["ctrl"] = sim["tau"]
    sim["impact_t"] = np.arange(1, STEPS + 1) * (gait.T + DT)
    x_star = np.concatenate([fixed["q"], fixed["dq"]])
    sim["impact_state"] = x_star + 0.01 * rng.standard_normal((STEPS, 10))
    return sim


def _sim_yaml(rng) -> dict:
    steps = [{"step": k, "t_start": (k - 1) * 0.502, "duration": 0.5 + 1e-3 * rng.random(),
              "length": 0.5 - 1e-3 * rng.random(), "impact_error": float(rng.random()),
              "step_error": float(rng.random()), "friction": float(rng.random()),
              "slip": 1e-4 * rng.random(), "clearance": 0.01 * rng.random(), "swing_load": 0.0,
              "tracking_rms": 0.01 * rng.random(), "torque_peak": 100 + rng.random(),
              "saturations": k - 1, "cot": float(rng.random())} for k in range(1, STEPS + 1)]
    summary = {"verdict": "walked", "reason": "", "fall_step": None, "passed": True,
               "checks": {"friction_of_mu": {"value": 0.712345678, "limit": 0.95, "ok": True},
                          "slip_per_step": {"value": 1.23456789e-4, "limit": 1e-3, "ok": True}},
               "steps": STEPS, "step_error_last5": float("nan"), "decay_rate": None,
               "friction_peak_of_mu": 0.712345678, "speed": 0.998765432, "cot": 0.3141592653}
    return {"summary": summary, "steps": steps}


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory, rabbit):
    rng = np.random.default_rng(1)
    folder = tmp_path_factory.mktemp("run")
    model = md.build(rabbit.robot)
    gait = _gait(rabbit.problem, model)
    constraints = solution.check(model, rabbit.problem, "paper", gait)
    fixed = solution.fixed_point(model, gait)
    record = {"config": cfg.to_dict(rabbit), "formulation": "paper", "seed": 7,
              "J": float(np.trapezoid(np.sum(gait.tau**2, axis=1), gait.t)), "J_unit": "N²·m²·s",
              "constraints": constraints,
              "max_violation": max(c["violation"] for c in constraints.values()),
              "fixed_point": fixed, "stages": [],
              "stability": {"eigenvalues": [[0.512345678, 0.1], [0.512345678, -0.1], [-0.02, 0.0]],
                            "max_abs": 0.5219996, "stable": True}}
    gait.save(folder)
    runio.write_yaml(folder / runio.GAIT_YAML, record)
    runio.write_npz(folder / runio.SIM_NPZ, **_sim(model, gait, fixed, rng))
    runio.write_yaml(folder / runio.SIM_YAML, _sim_yaml(rng))
    paths = report.write_report(folder)
    return folder, paths


def _png_size(path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", f"{path.name} is not a PNG"
    assert data[12:16] == b"IHDR", f"{path.name} has no IHDR chunk first"
    return struct.unpack(">II", data[16:24])


def test_writes_the_five_figures_and_the_markdown(run_folder):
    folder, paths = run_folder
    assert paths == [folder / name for name in SIZES] + [folder / "report.md"]
    assert all(p.is_file() for p in paths)


@pytest.mark.parametrize("name", SIZES)
def test_figure_is_a_png_of_the_stated_size_and_not_blank(run_folder, name):
    folder, _ = run_folder
    path = folder / name
    assert _png_size(path) == SIZES[name]
    assert path.stat().st_size > 30_000, f"{name}: {path.stat().st_size} bytes"
    pixels = plt_image.imread(path)[..., :3]
    assert pixels.shape[:2] == SIZES[name][::-1]
    rgb = (pixels * 255).astype(np.uint32)
    colours = np.unique((rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2])
    assert len(colours) > 200, f"{name}: only {len(colours)} distinct colours"
    inked = np.mean(pixels.min(axis=2) < 0.9)
    assert inked > 0.02, f"{name}: only {inked:.1%} of the pixels are not white"


def _section(text: str, heading: str) -> list[list[str]]:
    """Rows (cells) of the table under the markdown heading `heading`, its header first."""
    lines = text.split(f"\n{heading}\n", 1)[1].split("\n#", 1)[0].splitlines()
    rows = [line.strip("|").split(" | ") for line in lines if line.startswith("|")]
    return [[c.strip() for c in row] for row in rows if not row[0].startswith("---")]


def _same(cell: str, value) -> bool:
    """A report.md cell shows a YAML value: numbers to 6 significant digits."""
    if value is None:
        return cell == "n/a"
    if isinstance(value, bool):
        return cell == str(value).lower()
    if isinstance(value, str):
        return cell == (value or "—")
    shown = float(cell)
    if math.isnan(value):
        return math.isnan(shown)
    return shown == value or abs(shown - value) <= 5e-6 * abs(value)


def test_report_numbers_are_those_of_the_yaml_files(run_folder):
    folder, _ = run_folder
    text = (folder / "report.md").read_text()
    gait_yaml = runio.read_yaml(folder / "gait.yaml")
    sim_yaml = runio.read_yaml(folder / "sim.yaml")

    quantities = {row[0]: row[1:] for row in _section(text, "## Optimised gait")}
    assert _same(quantities["J"][0], gait_yaml["J"]) and quantities["J"][1] == gait_yaml["J_unit"]
    assert _same(quantities["max_violation"][0], gait_yaml["max_violation"])

    header, *rows = _section(text, "### Constraints (worst value on the dense gait)")
    assert header == ["constraint", "value", "bound", "unit", "violation"]
    assert [row[0] for row in rows] == list(gait_yaml["constraints"])
    for name, *cells in rows:
        entry = gait_yaml["constraints"][name]
        for key, cell in zip(header[1:], cells):
            assert _same(cell, entry[key]), f"constraint {name}.{key}: {cell} ≠ {entry[key]}"

    stability = gait_yaml["stability"]
    eig = _section(text, "### Stability of the gait (Poincaré map)")
    for (re, im), row in zip(stability["eigenvalues"], eig[1:]):
        assert _same(row[1], re) and _same(row[2], im) and _same(row[3], math.hypot(re, im))
    scalars = {row[0]: row[1] for row in eig if len(row) == 2}
    assert _same(scalars["max_abs"], stability["max_abs"])

    summary = sim_yaml["summary"]
    assert f"Verdict: **{summary['verdict']}** (passed: true;" in text
    metrics = {row[0].split(" [")[0]: row[1] for row in _section(text, "### Overall metrics")}
    flat = {k: v for k, v in summary.items() if not isinstance(v, dict)}
    assert set(metrics) - {"metric"} == set(flat)
    for key, value in flat.items():
        assert _same(metrics[key], value), f"summary.{key}: {metrics[key]} ≠ {value}"
    checks = {row[0]: row[1:] for row in _section(text, "### summary.checks")}
    for name, entry in summary["checks"].items():
        assert [_same(c, v) for c, v in zip(checks[name], entry.values())] == [True] * 3

    header, *rows = _section(text, "### Per step (all per-step metrics are in sim.yaml)")
    keys = [h.split(" [")[0] for h in header]
    assert len(rows) == len(sim_yaml["steps"])
    for row, step in zip(rows, sim_yaml["steps"]):
        for key, cell in zip(keys, row):
            assert _same(cell, step[key]), f"step {step['step']} {key}: {cell} ≠ {step[key]}"

    for name in SIZES:
        assert f"]({name})" in text, f"report.md does not embed {name}"


def test_missing_stability_is_said_not_computed(run_folder):
    import dataclasses

    folder, _ = run_folder
    run = report.read_simulated(folder)
    record = {k: v for k, v in run.record.items() if k != "stability"}
    text = report.markdown(dataclasses.replace(run, record=record), "r")
    assert "not computed" in text.split("### Stability of the gait")[1].split("##")[0]


def test_fmt_uses_six_significant_digits():
    assert report.fmt(1923.0544918289686) == "1923.05"
    assert report.fmt(1.2345678e-7) == "1.23457e-07"
    assert [report.fmt(v) for v in (3, True, None, "", float("inf"))] == [
        "3", "true", "n/a", "—", "inf"]


def test_step_slices_cut_where_the_stance_leg_changes():
    cuts = report.step_slices(np.array([0, 0, 0, 1, 1, 0]))
    assert cuts == [slice(0, 3), slice(3, 5), slice(5, 6)]


def test_missing_matplotlib_is_a_report_error(run_folder, monkeypatch):
    folder, _ = run_folder
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(plots.ReportError, match=r"pip install 'mjgait\[report\]'"):
        report.write_report(folder)
    assert issubclass(plots.ReportError, RuntimeError)
