"""The robustness gate: the committed gait's quick stress campaigns survive today's figures.

`mjgait stress RUN --quick --require GATE…` on tests/baseline/gait.npz with the default config
(the run folder made here as `mjgait optimise` would leave it) exits 0 only if every axis reaches
at least its GATE value, and 1 naming each that does not (tests/test_stress.py checks that exit on
a small campaign). Measured on mujoco 4.1.0, numpy 2.4.6, numba 0.68.1 with issue 28's verdict
(survived: recovered, each boundary confirmed walked three times as long) and the default
controller since issue 28 (the step-to-step regulator, its new lean blended over its step, the
friction guard and the foot placement on; `mjgait stress RUN --quick`, 160 cases in 45 s;
`mjgait stress RUN --quick --axes rough,slope_up,slope_down,payload,noise`, 212 cases in 143 s,
each with another job beside it; 2026-12-24), survived / regulated where they differ: push
+23.75 / −31.25 N·s, μ 0.375, trunk ×4.906, step −90 / +20 mm, delay 17 ms, basin 0.525; rough
±17.5 mm, slope +2.05° / −2.075°, payload 12.75 kg, noise 2.625 mrad; and (`--axes
model,period,encoder`, 130 cases in 25 s, issue 29) the model off by ±0.594 / ±0.2625, a control
period of 2 ms, encoders of 65 536 counts a revolution (9.59e-5 rad a count). Each GATE is
that figure less one resolution of the quick search (stress_axes.AXES' resolution × 4; the
delay's 2 physics steps), the width of the final bracket: another release's rounding may move a
boundary by a bracket, a loss of robustness moves it further. `AXIS:regulated` gates the
regulated boundary.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from mjgait import cli, runio
from mjgait.campaigns import stress_axes, stress_out
from mjgait import config as cfg

BASELINE = Path(__file__).parent / "baseline"
GATE = {"push_forward": 21.75, "push_backward": -29.25, "mu": 0.415, "trunk_mass": 4.82,
        "trunk_mass:regulated": 4.82, "step_down": -0.082, "step_up": 0.016, "delay": 0.016,
        "delay:regulated": 0.016, "basin": 0.505}  # the default axes
NAMED = {"rough": 0.0135, "slope_up": 2.01, "slope_up:regulated": 2.01, "slope_down": -2.035,
         "slope_down:regulated": -2.035, "payload": 12.55, "payload:regulated": 12.55,
         "noise": 0.002225}  # the axes run when named
HARDWARE = {"model": 0.574, "model:regulated": 0.2425, "period": 0.001,
            "encoder": 112500}  # the controller's hardware and the model's mismatch (issue 29):
#                                  an encoder gate is the finest count it must survive on


def test_every_axis_is_gated():
    assert {k.partition(":")[0] for k in GATE} == set(stress_axes.DEFAULT)
    assert {k.partition(":")[0] for k in (*GATE, *NAMED, *HARDWARE)} == set(stress_axes.AXES)


def _axes(gate: dict) -> tuple[str, str]:
    return "--axes", ",".join(dict.fromkeys(k.partition(":")[0] for k in gate))


@pytest.mark.parametrize("gate, axes", [(GATE, ()), (NAMED, _axes(NAMED)),
                                        (HARDWARE, _axes(HARDWARE))],
                         ids=["default", "named", "hardware"])
def test_the_committed_gait_passes_its_stress_gate(tmp_path, capsys, gate, axes):
    run = tmp_path / "run"
    run.mkdir()
    runio.write_yaml(run / runio.GAIT_YAML, {"config": cfg.to_dict(cfg.load("rabbit"))})
    shutil.copy(BASELINE / runio.GAIT_NPZ, run / runio.GAIT_NPZ)
    code = cli.main(["stress", str(run), "--quick", *axes, "--require",
                     *(f"{name}={value}" for name, value in gate.items())])
    out = capsys.readouterr()
    assert code == 0, out.err[-2000:] + out.out
    record = runio.read_yaml(run / stress_out.FOLDER / stress_out.YAML)
    assert record["shortfalls"] == {} and record["undisturbed_passes"] is True
    assert set(record["required"]) == set(gate)
