"""The run folder: its layout, atomic writes, and no silent overwrite.

runs/NAME/ holds gait.yaml (with the full config used), gait.npz, and after simulation walker.xml, sim.yaml,
sim.npz and sim.rrd; the report adds its PNG figures and report.md.
"""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np
import yaml

GAIT_YAML, GAIT_NPZ = "gait.yaml", "gait.npz"
SIM_YAML, SIM_NPZ, SIM_RRD, WALKER_XML = "sim.yaml", "sim.npz", "sim.rrd", "walker.xml"


_UMASK = os.umask(0)
os.umask(_UMASK)


class RunError(RuntimeError):
    """A run folder that is missing, incomplete, or would be overwritten."""


def check_new(folder: str | Path, force: bool = False) -> None:
    """Raise RunError if `folder` exists and may not be overwritten."""
    folder = Path(folder)
    if folder.exists() and not force:
        raise RunError(f"run folder {str(folder)!r} exists; pass --force to overwrite it")
    if folder.exists() and not folder.is_dir():
        raise RunError(f"{str(folder)!r} exists and is not a folder")


def new_run(folder: str | Path, force: bool = False) -> Path:
    """Create an empty run folder; an existing one is kept unless `force` (then it is emptied)."""
    folder = Path(folder)
    check_new(folder, force)
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    return folder


def existing_run(folder: str | Path, needs: tuple[str, ...] = (GAIT_YAML, GAIT_NPZ)) -> Path:
    """A run folder that holds `needs`, or a RunError naming what is missing."""
    folder = Path(folder)
    if not folder.is_dir():
        raise RunError(f"run folder {str(folder)!r} does not exist")
    missing = [name for name in needs if not (folder / name).is_file()]
    if missing:
        raise RunError(f"run folder {str(folder)!r} has no {', '.join(missing)}")
    return folder


@contextlib.contextmanager
def replacing(path: str | Path):
    """Yield a temporary path in `path`'s folder; on success it replaces `path` atomically, on
    failure it is removed and `path` is left as it was."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; a run folder is for sharing
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write atomically: a temporary file in the same folder, then rename."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | Path, text: str) -> None:
    write_bytes(path, text.encode())


def plain(value):
    """YAML-safe data: tuples as lists, numpy scalars and arrays as Python numbers and lists."""
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


def write_yaml(path: str | Path, data: dict) -> None:
    write_text(path, yaml.safe_dump(plain(data), sort_keys=False, allow_unicode=True))


def read_yaml(path: str | Path) -> dict:
    return yaml.safe_load(Path(path).read_text())


def write_npz(path: str | Path, **arrays: np.ndarray) -> None:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_bytes(path, buffer.getvalue())


def read_npz(path: str | Path) -> dict[str, np.ndarray]:
    with np.load(path) as data:
        return {key: data[key] for key in data.files}
