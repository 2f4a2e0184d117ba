"""The compiled code's decorator, `jit`, and numba's cache of it kept fresh.

numba caches each compiled function beside its module (`__pycache__`, or under NUMBA_CACHE_DIR)
and checks only that module's own file. The walk loop (engine.py) is compiled with the law
(control.py) and constants of other modules (metrics.LOADED, model.COULOMB_SPEED) inside it, so
after an edit to control.py alone numba would load the old loop with the old law. Here the cache
is keyed by every source the compiled code reads: the compiled modules' files (SOURCES) and the
values of the other modules' constants compiled into them (`constants`). Their digest is stamped
in numba's cache folder, and where the stamp differs the compiled modules' entries are deleted
before any is loaded (on the import of this module, before control.py compiles anything).
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numba

ROOT = Path(__file__).parents[1]  # the mjgait package
SOURCES = ("sim/compiled.py", "sim/control.py", "sim/engine.py", "sim/stability.py")
COMPILED = ("compiled", "control", "engine", "stability")  # the modules with cached functions
STAMP = "mjgait-sources.sha256"  # in numba's cache folder: the digest its entries were made of

jit = numba.njit(cache=True, nogil=True, error_model="numpy")


def constants() -> dict[str, float]:
    """The other modules' constants compiled into the loop and the law, by name."""
    from mjgait.physics import model
    from mjgait.sim import metrics

    return {"metrics.LOADED": metrics.LOADED, "model.COULOMB_SPEED": model.COULOMB_SPEED}


def digest(root: Path = ROOT, values: dict | None = None) -> str:
    """SHA-256 of SOURCES' bytes under `root`, in order, and of `values` (default
    `constants()`)."""
    h = hashlib.sha256()
    for name in SOURCES:
        h.update(name.encode() + b"\0" + (root / name).read_bytes() + b"\0")
    h.update(repr(sorted((constants() if values is None else values).items())).encode())
    return h.hexdigest()


def fresh(folder: Path, root: Path = ROOT, values: dict | None = None) -> bool:
    """Delete the COMPILED modules' entries in numba's cache `folder` unless its stamp is the
    sources' digest, then stamp it; whether anything was deleted. A folder it cannot write is
    left as it is (numba then compiles where it can)."""
    want = digest(root, values)
    stamp = folder / STAMP
    try:
        if stamp.is_file() and stamp.read_text() == want:
            return False
        old = [p for m in COMPILED for ext in ("nbi", "nbc") for p in folder.glob(f"{m}.*.{ext}")]
        for path in old:
            path.unlink(missing_ok=True)
        folder.mkdir(parents=True, exist_ok=True)
        stamp.write_text(want)
        return bool(old)
    except OSError:
        return False


@jit
def _probe():
    """A compiled function whose cache says where numba keeps this package's entries."""
    return 0


fresh(Path(_probe._cache._cache_path))
