"""The robustness gate: the committed gait's quick stress campaign survives today's figures.

`mjgait stress RUN --quick --require GATE…` on tests/baseline/gait.npz with the default config
(the run folder made here as `mjgait optimise` would leave it) exits 0 only if every axis survives
at least its GATE value, and 1 naming each that does not (tests/test_stress.py checks that exit on
a small campaign). Measured on mujoco 4.1.0, numpy 2.4.6 (`mjgait stress RUN --quick`, 137 cases):
push +13.75 / −30 N·s, μ 0.375, trunk ×1.25, step −15 / +20 mm, delay 2.5 ms, basin 0.469. Each
GATE is that figure less one resolution of the quick search (stress.AXES' resolution × 4; the
delay's 2 physics steps), the width of the final bracket: another release's rounding may move a
boundary by a bracket, a loss of robustness moves it further.
"""

from __future__ import annotations

import shutil
from pathlib import Path

from mjgait import cli, runio
from mjgait.campaigns import stress, stress_out
from mjgait import config as cfg

BASELINE = Path(__file__).parent / "baseline"
GATE = {"push_forward": 11.75, "push_backward": -28.0, "mu": 0.415, "trunk_mass": 1.17,
        "step_down": -0.007, "step_up": 0.016, "delay": 0.0015, "basin": 0.44}


def test_the_committed_gait_passes_its_stress_gate(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    runio.write_yaml(run / runio.GAIT_YAML, {"config": cfg.to_dict(cfg.load("rabbit"))})
    shutil.copy(BASELINE / runio.GAIT_NPZ, run / runio.GAIT_NPZ)
    assert set(GATE) == set(stress.AXES)  # every axis gated
    code = cli.main(["stress", str(run), "--quick", "--require",
                     *(f"{name}={value}" for name, value in GATE.items())])
    out = capsys.readouterr()
    assert code == 0, out.err[-2000:] + out.out
    record = runio.read_yaml(run / stress_out.FOLDER / stress_out.YAML)
    assert record["shortfalls"] == {} and record["undisturbed_passes"] is True
