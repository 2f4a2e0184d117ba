"""numba's cache of the compiled code kept fresh (sim/compiled.py): an edit to the law alone
(control.py) is walked, not the loop cached before it; the stamp covers every source the
compiled code reads."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from mjgait.sim import compiled

ROOT = Path(__file__).parents[1]
# a walk of the committed reference gait: the touchdown times it prints differ with the law
WALK = """
import numpy as np
from mjgait import config as cfg, runio
from mjgait.design.gait import Gait
from mjgait.sim import simulate
npz = np.load({npz!r})
gait = Gait(**{{k: npz[k] for k in ("t", "q", "dq", "ddq", "tau")}})
r = simulate.simulate(cfg.load("rabbit"), gait, steps=2, progress=False)
print(repr(r.touchdown_t.tolist()))
"""


def _walk(package: Path) -> str:
    code = WALK.format(npz=str(ROOT / "tests" / "baseline" / "gait.npz"))
    env = {**os.environ, "PYTHONPATH": str(package)}
    out = subprocess.run([sys.executable, "-c", code], cwd=package, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.strip()


def test_an_edit_to_the_law_is_walked(tmp_path):
    """A copy of the package with its numba cache (copied as it is, so numba takes it as its
    own); the law's position gain halved in control.py alone: the walk changes, as compiled
    afresh (without compiled.py numba loads the cached loop, engine.py being unchanged)."""
    package = tmp_path / "copy"
    shutil.copytree(ROOT / "mjgait", package / "mjgait")  # copy2: the files' times kept
    before = _walk(package)
    law = package / "mjgait" / "sim" / "control.py"
    text = law.read_text()
    line = "    kp, kd = law.par[KP], law.par[KD]\n"
    assert line in text
    law.write_text(text.replace(line, "    kp, kd = 0.5 * law.par[KP], law.par[KD]\n"))
    assert _walk(package) != before, "the walk did not see the edited law"


def test_the_stamp_covers_the_compiled_sources(tmp_path):
    """Every module whose functions are compiled, and the other modules' constants they read,
    are in the digest; a changed source or constant empties the cache folder of the compiled
    entries."""
    from mjgait.physics import model
    from mjgait.sim import metrics

    for name in compiled.COMPILED:
        assert f"sim/{name}.py" in compiled.SOURCES
    for name in compiled.SOURCES:
        assert (compiled.ROOT / name).is_file()
    assert compiled.constants() == {"metrics.LOADED": metrics.LOADED,
                                    "model.COULOMB_SPEED": model.COULOMB_SPEED}
    root = tmp_path / "pkg"
    for name in compiled.SOURCES:
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(f"# {name}\n")
    cache = tmp_path / "cache"
    cache.mkdir()
    entry = cache / "engine._advance-137.py311.nbi"
    other = cache / "somebody_else.f-1.py311.nbi"
    entry.write_text("x")
    other.write_text("x")
    assert compiled.fresh(cache, root) and not entry.exists() and other.exists()
    entry.write_text("x")
    assert not compiled.fresh(cache, root) and entry.exists()  # stamped: kept
    (root / "sim" / "engine.py").write_text("# another loop\n")
    assert compiled.fresh(cache, root) and not entry.exists()
    entry.write_text("x")
    values = {**compiled.constants(), "metrics.LOADED": 2.0}
    assert compiled.fresh(cache, root, values) and not entry.exists()
