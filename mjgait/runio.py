"""The run folder: its layout, atomic writes, no silent overwrite, and checked reads.

runs/NAME/ holds gait.yaml (with the full config used), gait.npz, and after simulation walker.xml, sim.yaml,
sim.npz and sim.rrd; the report adds its PNG figures and report.md. Every file is read through
`read_yaml` / `read_npz` / `need`, which raise a one-line RunError naming the file, the key and the
problem: a file that is unreadable, not YAML or npz, of the wrong type, shape or non-finite.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import yaml

from mjgait.errors import MjgaitError

GAIT_YAML, GAIT_NPZ = "gait.yaml", "gait.npz"
SIM_YAML, SIM_NPZ, SIM_RRD, WALKER_XML = "sim.yaml", "sim.npz", "sim.rrd", "walker.xml"


_UMASK = os.umask(0)
os.umask(_UMASK)


class RunError(MjgaitError, RuntimeError):
    """A run folder that is missing, incomplete, malformed, or would be overwritten."""


def check_new(folder: str | Path, force: bool = False) -> None:
    """Raise RunError if `folder` exists and may not be overwritten: without `force`, or if it is
    a non-empty folder that is not a run folder (no gait.yaml), which `force` never empties."""
    folder = Path(folder)
    if folder.exists() and not force:
        raise RunError(f"run folder {str(folder)!r} exists; pass --force to overwrite it")
    if folder.exists() and not folder.is_dir():
        raise RunError(f"{str(folder)!r} exists and is not a folder")
    if folder.is_dir() and any(folder.iterdir()) and not (folder / GAIT_YAML).is_file():
        raise RunError(f"{str(folder)!r} is not a run folder (no {GAIT_YAML}); not emptying it")


def new_run(folder: str | Path, force: bool = False) -> Path:
    """Create an empty run folder; an existing one is kept unless `force` (then it is emptied)."""
    folder = Path(folder)
    check_new(folder, force)
    try:
        if folder.exists():
            shutil.rmtree(folder)
        folder.mkdir(parents=True)
    except OSError as err:
        raise RunError(f"cannot create run folder {str(folder)!r}: {err.strerror}") from None
    return folder


def existing_run(folder: str | Path, needs: tuple[str, ...] = (GAIT_YAML, GAIT_NPZ)) -> Path:
    """A run folder that holds `needs`, or a RunError naming what is missing."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise RunError(f"run folder {str(folder)!r} is not a folder")
    if not folder.is_dir():
        raise RunError(f"run folder {str(folder)!r} does not exist")
    missing = [name for name in needs if not (folder / name).is_file()]
    if missing:
        raise RunError(f"run folder {str(folder)!r} has no file {', '.join(missing)}")
    return folder


@contextlib.contextmanager
def replacing(path: str | Path):
    """Yield a temporary path in `path`'s folder; on success it replaces `path` atomically, on
    failure it is removed and `path` is left as it was."""
    path = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    except OSError as err:
        raise RunError(f"cannot write {path}: {err.strerror}") from None
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; a run folder is for sharing
        os.replace(tmp, path)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        raise RunError(f"cannot write {path}: {err.strerror}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write atomically: a temporary file in the same folder, then rename."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: str | Path, text: str) -> None:
    write_bytes(path, text.encode())


WHEN_SET = {"recorded": "when set"}  # a dataclass field's metadata: `plain` leaves it out at its
#                                      default (a field added later: the records that leave it
#                                      unset keep their form, and a campaign's case its key)


def plain(value):
    """YAML-safe data: dataclasses as dicts of their fields (less WHEN_SET ones at their default),
    tuples as lists, numpy scalars and arrays as Python numbers and lists."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)
                if not (f.metadata.get("recorded") == WHEN_SET["recorded"]
                        and getattr(value, f.name) == f.default)}
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml's: the same text, ~5× faster
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # and the same data


def yaml_text(data, sort_keys: bool = False, escaped: bool = False) -> str:
    """`data` (plain) as YAML text, by libyaml where it is installed (the same text as PyYAML's);
    `escaped`: non-ASCII characters escaped, as yaml.safe_dump writes them."""
    return yaml.dump(data, Dumper=_DUMPER, sort_keys=sort_keys, allow_unicode=not escaped)


def write_yaml(path: str | Path, data: dict) -> None:
    write_text(path, yaml_text(plain(data)))


def read_yaml(path: str | Path) -> dict:
    """A YAML file holding a mapping."""
    path = Path(path)
    try:
        data = yaml.load(path.read_text(encoding="utf-8"), Loader=_LOADER)
    except OSError as err:
        raise RunError(f"cannot read {path}: {err.strerror}") from None
    except UnicodeDecodeError as err:
        raise RunError(f"{path}: not UTF-8 text ({err.reason} at byte {err.start})") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise RunError(f"{path}: not valid YAML{where}: "
                       f"{getattr(err, 'problem', None) or err}") from None
    if not isinstance(data, dict):
        raise RunError(f"{path}: " + ("empty" if data is None else
                                      f"holds a {type(data).__name__}, not a mapping"))
    return data


def write_npz(path: str | Path, **arrays: np.ndarray) -> None:
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    write_bytes(path, buffer.getvalue())


def read_npz(path: str | Path, spec: dict[str, tuple[tuple, type]]) -> dict[str, np.ndarray]:
    """The arrays of `spec` from an npz file, checked: `spec` maps a key to (shape, float or int),
    a shape's entries are sizes or names bound by their first use ("N": every N the same).
    Floats must be finite. Keys beyond `spec` are ignored."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            if not isinstance(data, np.lib.npyio.NpzFile):
                raise ValueError("not an npz archive")
            missing = [key for key in spec if key not in data.files]
            if missing:
                raise RunError(f"{path}: no array {missing[0]!r} (holds {', '.join(data.files)})")
            raw = {key: data[key] for key in spec}
    except RunError:
        raise
    except OSError as err:
        raise RunError(f"cannot read {path}: {err.strerror or err}") from None
    except (ValueError, EOFError, zipfile.BadZipFile, zipfile.LargeZipFile) as err:
        raise RunError(f"{path}: not a readable npz file ({err})") from None
    sizes: dict[str, int] = {}
    return {key: _checked(path, key, raw[key], shape, kind, sizes)
            for key, (shape, kind) in spec.items()}


def _checked(path: Path, key: str, a: np.ndarray, shape: tuple, kind: type, sizes: dict):
    """Array `a` of npz `path` with `kind` values and `shape` (names bound in `sizes`)."""
    integer = np.issubdtype(a.dtype, np.integer)
    if not (integer or (kind is float and np.issubdtype(a.dtype, np.floating))):
        raise RunError(f"{path}: {key} holds {a.dtype} values, not {kind.__name__}")
    if a.ndim == len(shape):
        for dim, n in zip(shape, a.shape):
            if isinstance(dim, str):
                sizes.setdefault(dim, n)
    expected = tuple(sizes.get(d, d) for d in shape)
    if a.shape != expected:
        bound = ", ".join(f"{d} = {sizes[d]}" for d in dict.fromkeys(shape) if d in sizes)
        raise RunError(f"{path}: {key} has shape {a.shape}, expected {expected}"
                       + (f" ({bound})" if bound else ""))
    if kind is int:
        return a.astype(np.int64)
    a = a.astype(float)
    if not np.isfinite(a).all():
        bad = tuple(np.argwhere(~np.isfinite(a))[0].tolist())
        raise RunError(f"{path}: {key}{list(bad)} = {a[bad]}: not finite")
    return a


_KINDS = {dict: "a mapping", list: "a list", str: "a string", int: "an integer",
          float: "a finite number"}


def need(data: dict, key: str, path: str | Path, kind: type, where: str = ""):
    """data[key], which must be of `kind`: dict, list, str, int, or float (any finite number)."""
    name = f"{where}.{key}" if where else key
    if key not in data:
        raise RunError(f"{path}: no key {name!r}")
    value = data[key]
    number = isinstance(value, (int, float)) and not isinstance(value, bool)
    if (type(value) is kind if kind is not float else number and np.isfinite(value)):
        return value
    text = repr(value)
    raise RunError(f"{path}: {name} = {text if len(text) < 60 else text[:57] + '...'}: "
                   f"expected {_KINDS[kind]}")


def numbers(value, size: int, path: str | Path, name: str) -> np.ndarray:
    """`value` as a list of `size` finite numbers."""
    if not (isinstance(value, list) and len(value) == size and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v)
            for v in value)):
        raise RunError(f"{path}: {name}: expected a list of {size} finite numbers")
    return np.array(value, dtype=float)
