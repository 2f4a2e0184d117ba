"""Campaigns: a pure function over many cases, on a local process pool or a Dask cluster, each
finished outcome stored atomically as its own file keyed by a hash of the case.

    outcomes = executor.run(cases, fn, folder, workers=None, cluster=None, resume=False,
                            progress="stress", shared=None, keep=None)

A case and its outcome are small YAML-able records: frozen dataclasses (fields of numbers, strings,
bools, None, and tuples, lists or dicts of those) or plain dicts. `fn` is a picklable top-level
function case → outcome that is pure: the same case gives the same outcome wherever it runs (a
random case carries its own seed). With `chunk=K`, fn instead takes a list of up to K cases and
returns their outcomes in order (a batched simulator); chunks are formed from the cases still to
run and must not change any outcome.

The workers need not see the client's disk: whatever fn needs beyond its cases (a config, a gait)
travels as `shared`, a picklable payload sent once to each worker (to a local process by the pool's
initializer, to a Dask cluster by `client.scatter(..., broadcast=True)`), and fn is called
fn(shared, case) (or fn(shared, chunk)). The payload is not part of a key: a case names what it
depends on (its gait's digest, say). Only the client writes files: each outcome, and through
`keep(case, answer) → outcome`, called here on each answer of fn before its outcome is stored, the
case's own files (a walk's logs).

`folder/cases/<key>.yaml` holds {fn, case, type, outcome}; key = the first 16 hex digits of the
SHA-256 of fn's qualified name and the case's canonical YAML. Every outcome is returned as read
back from its file (a dataclass rebuilt with lists as tuples), in the order of `cases`, so a fresh,
a resumed, a local and a remote campaign return equal values. A campaign that is killed keeps the
files it finished; `resume=True` reuses them. Without it, a folder that already holds outcomes is an
error, never silently mixed in. Where cases run is the only thing this module decides (modelled on
concurrent.futures, Dask's `Client.submit`/`as_completed`, and pytest's cache).

Every worker must run the client's versions of the packages an outcome depends on (VERSIONED:
another mujoco or numpy gives other figures); each worker's are read when the pool starts, and a
worker whose differ is refused before any case runs, one RunError naming it and them.
`Campaign.where()` is what a campaign's record says of where it ran: the executor, its workers
and their versions.
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import dataclasses
import functools
import hashlib
import importlib
import multiprocessing
import os
import re
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from mjgait import runio

CASES = "cases"  # subfolder of the campaign folder holding one file per finished case
VERSIONED = ("mjgait", "mujoco", "numpy", "scipy", "numba")  # what an outcome depends on
_KEY_HEX = 16  # hex digits of the case key: 64 bits, no collision among millions of cases
CONNECT_TIMEOUT = 10.0  # s to reach a Dask scheduler before giving up
_ADDRESS = re.compile(r"(tcp|tls)://[A-Za-z0-9_.\-\[\]:]+:[0-9]{1,5}")


def _name(obj) -> str:
    return f"{obj.__module__}:{obj.__qualname__}"


def plain(record) -> Any:
    """A case or outcome as plain YAML data (a dataclass as a dict of its fields: runio.plain)."""
    return runio.plain(record)


def key(case, fn: Callable) -> str:
    """The file key of `case` run by `fn`: a hash of both, independent of where it runs."""
    text = runio.yaml_text({"fn": _name(fn), "case": plain(case)}, sort_keys=True, escaped=True)
    return hashlib.sha256(text.encode()).hexdigest()[:_KEY_HEX]


def _tuples(value):
    """Lists as tuples, recursively (a frozen dataclass's sequences)."""
    if isinstance(value, list):
        return tuple(_tuples(v) for v in value)
    if isinstance(value, dict):
        return {k: _tuples(v) for k, v in value.items()}
    return value


def _rebuild(kind: str, data, path: Path):
    """The outcome of type `kind` ("dict" or "module:qualname" of a dataclass) from plain data."""
    if kind == "dict":
        return data
    module, _, qualname = kind.partition(":")
    try:
        cls = importlib.import_module(module)
        for part in qualname.split("."):
            cls = getattr(cls, part)
    except (ImportError, AttributeError):
        raise runio.RunError(f"{path}: outcome type {kind!r} cannot be imported") from None
    if not (dataclasses.is_dataclass(cls) and isinstance(data, dict)):
        raise runio.RunError(f"{path}: outcome type {kind!r} is not a dataclass of its fields")
    try:
        return cls(**{k: _tuples(v) for k, v in data.items()})
    except (TypeError, ValueError) as err:
        raise runio.RunError(f"{path}: outcome does not fit {kind!r}: {err}") from None


def _kind(outcome) -> str:
    if isinstance(outcome, dict):
        return "dict"
    if dataclasses.is_dataclass(outcome) and not isinstance(outcome, type):
        return _name(type(outcome))
    raise TypeError(f"an outcome must be a dataclass or a dict, got {type(outcome).__name__}")


class _Progress:
    """A one-line progress bar on stderr (redrawn on a terminal, a line per tenth otherwise)."""

    WIDTH = 30

    def __init__(self, label: str | None, total: int, done: int):
        self.label, self.total, self.done, self.start = label, total, done, time.monotonic()
        self.tty = sys.stderr.isatty()
        self.shown = -1
        if label and total:
            self.draw()

    def advance(self, n: int) -> None:
        self.done += n
        if self.label and self.total:
            self.draw()

    def draw(self) -> None:
        tenth = 10 * self.done // self.total
        if not self.tty and tenth == self.shown:
            return
        self.shown = tenth
        filled = self.WIDTH * self.done // self.total
        bar = "#" * filled + "." * (self.WIDTH - filled)
        end = "\n" if not self.tty or self.done == self.total else ""
        print(f"\r{self.label} [{bar}] {self.done}/{self.total} cases, "
              f"{time.monotonic() - self.start:.0f} s", end=end, file=sys.stderr, flush=True)


def versions() -> dict[str, str]:
    """This process's versions of VERSIONED: each module's own __version__ (mjgait's from its
    installed metadata)."""
    from importlib import metadata

    out = {}
    for name in VERSIONED:
        if name == "mjgait":
            try:
                out[name] = metadata.version("mjgait")
            except metadata.PackageNotFoundError:
                out[name] = "not installed"
        else:
            out[name] = str(getattr(importlib.import_module(name), "__version__", "unknown"))
    return out


def check_versions(workers: dict[str, dict], own: dict[str, str]) -> None:
    """A RunError naming the first worker whose versions differ from `own` (the client's)."""
    for worker, theirs in sorted(workers.items()):
        differ = [f"{k} {theirs.get(k)} (this client: {v})" for k, v in own.items()
                  if theirs.get(k) != v]
        if differ:
            raise runio.RunError(f"worker {worker} runs {', '.join(differ)}: a campaign's "
                                 f"workers must run the client's versions of "
                                 f"{', '.join(VERSIONED)}; refused before any case ran")


def check_workers(workers) -> None:
    """None (all cores) or a whole number ≥ 1 of local processes; else a one-line RunError."""
    if workers is not None and (type(workers) is not int or workers < 1):
        raise runio.RunError(f"workers = {workers!r}: must be a whole number ≥ 1")


def _chunks(items: list, size: int | None, workers: int) -> list[list]:
    """`items` in order, in at most-`size` chunks, at least one per worker while there are items;
    sizes differ by at most one."""
    if size is None:
        return [[item] for item in items]
    n = max(-(-len(items) // size), min(workers, len(items)))
    q, r = divmod(len(items), n) if n else (0, 0)
    out, i = [], 0
    for j in range(n):
        out.append(items[i:i + q + (j < r)])
        i += q + (j < r)
    return out


def check_address(address: str) -> None:
    """A Dask scheduler address tcp://HOST:PORT (or tls://), else a one-line RunError."""
    if not isinstance(address, str) or not _ADDRESS.fullmatch(address):
        raise runio.RunError(f"cluster address {address!r}: expected tcp://HOST:PORT")


def cores() -> int:
    """The cores this process may run on."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


class Campaign:
    """A campaign folder and the workers its cases run on; `run(cases)` may be called many times
    (an adaptive search, round after round) on the same pool or cluster, which holds `shared`
    from the first round to `close`. A context manager."""

    def __init__(self, folder: str | Path, fn: Callable, *, workers: int | None = None,
                 cluster: str | None = None, resume: bool = False,
                 progress: str | None = "campaign", chunk: int | None = None,
                 shared: Any = None, keep: Callable | None = None):
        check_workers(workers)
        if chunk is not None and (type(chunk) is not int or chunk < 1):
            raise ValueError(f"chunk = {chunk!r}: must be a whole number ≥ 1 or None")
        self.folder = Path(folder) / CASES
        self.fn, self.cluster, self.progress, self.chunk = fn, cluster, progress, chunk
        self.shared, self.keep = shared, keep
        self.workers = workers or cores()
        self.worker_versions: dict | None = None  # read when the pool starts
        finished = sorted(self.folder.glob("*.yaml")) if self.folder.is_dir() else []
        if finished and not resume:
            raise runio.RunError(f"{self.folder} holds {len(finished)} finished cases; pass "
                                 "--resume to complete the campaign or --force to start again")
        self._pool = None

    def __enter__(self) -> "Campaign":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None

    def where(self) -> dict:
        """Where the campaign's cases ran: the executor (this process, local processes and
        their count, or the Dask scheduler's address), the client's versions and each worker's
        (None where no case ran in this session)."""
        if self.cluster is not None:
            executor = {"kind": "dask", "scheduler": self.cluster}
        elif self.workers > 1:
            executor = {"kind": "local processes", "workers": self.workers}
        else:
            executor = {"kind": "this process", "workers": 1}
        return {**executor, "versions": versions(), "worker_versions": self.worker_versions}

    def path(self, case) -> Path:
        return self.folder / f"{key(case, self.fn)}.yaml"

    def _read(self, case):
        """The stored outcome of `case`, or None if it has not finished."""
        path = self.path(case)
        if not path.is_file():
            return None
        data = runio.read_yaml(path)
        if data.get("case") != plain(case) or data.get("fn") != _name(self.fn):
            raise runio.RunError(f"{path}: holds another case than its key says; delete it")
        return _rebuild(runio.need(data, "type", path, str), data.get("outcome"), path)

    def _write(self, case, answer) -> None:
        outcome = answer if self.keep is None else self.keep(case, answer)
        runio.write_yaml(self.path(case), {"fn": _name(self.fn), "case": plain(case),
                                           "type": _kind(outcome), "outcome": plain(outcome)})

    def run(self, cases: Sequence) -> list:
        """The outcome of every case, in order: stored ones read back, the others run (each
        written as soon as it finishes)."""
        cases = list(cases)
        self.folder.mkdir(parents=True, exist_ok=True)
        keys = [key(c, self.fn) for c in cases]
        unique = {k: c for k, c in zip(keys, cases)}
        todo = [c for k, c in unique.items() if not (self.folder / f"{k}.yaml").is_file()]
        if todo and self._pool is None:  # its workers' versions checked before any output
            self._pool = _Pool(self.workers, self.cluster, self.shared)
            self.worker_versions = self._pool.worker_versions
        bar = _Progress(self.progress, len(unique), len(unique) - len(todo))
        if todo:
            for chunk, answers in self._pool.map(self.fn, self.chunk is not None,
                                                 _chunks(todo, self.chunk, self.workers)):
                if len(answers) != len(chunk):
                    raise RuntimeError(f"{_name(self.fn)} returned {len(answers)} outcomes "
                                       f"for {len(chunk)} cases")
                for case, answer in zip(chunk, answers):
                    self._write(case, answer)
                bar.advance(len(chunk))
        return [self._read(c) for c in cases]


_PAYLOAD = None  # in a local pool's worker process: the campaign's shared payload (_install)


class _Installed:
    """Stands, in a task, for the payload the pool's initializer put in the worker process."""


def _install(shared) -> None:
    global _PAYLOAD
    _PAYLOAD = shared


def _task(fn: Callable, shared, batched: bool, chunk: list) -> list:
    """fn's answers on one chunk (batched) or on its one case, as a list; the shared payload
    first unless there is none (None), _Installed meaning this process's."""
    args = () if shared is None else (_PAYLOAD if shared is _Installed else shared,)
    try:
        return list(fn(*args, chunk)) if batched else [fn(*args, chunk[0])]
    finally:
        _trim()


def _trim() -> None:
    """Hand the heap a task freed back to the OS (glibc's malloc_trim, as Dask advises for its
    workers; elsewhere nothing), so that a worker's resident memory stays at one task's peak
    however many tasks it runs: without it a 50-walk chunk left it ~5 MB higher each time
    (docs/benchmarks.md#bench_memory)."""
    try:
        ctypes.CDLL(None).malloc_trim(0)
    except (OSError, AttributeError):
        pass


class _Pool:
    """Where tasks run: this process (one worker), a local process pool, or a Dask cluster; the
    shared payload sent to each worker once."""

    def __init__(self, workers: int, cluster: str | None, shared):
        self.client = self.executor = None
        self.shared = shared
        own = versions()
        if cluster is not None:
            self.client = _connect(cluster)
            try:
                self.worker_versions = self.client.run(versions)
                check_versions(self.worker_versions, own)
            except runio.RunError:
                self.client.close()
                raise
            if shared is not None:  # in a list: scatter spreads a dict's values
                [self.shared] = self.client.scatter([shared], broadcast=True, hash=False)
        elif workers > 1:
            self.executor = cf.ProcessPoolExecutor(
                max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                initializer=None if shared is None else _install, initargs=(shared,))
            self.shared = None if shared is None else _Installed
            theirs = self.executor.submit(versions).result()  # spawned from this interpreter
            self.worker_versions = {"local processes": theirs}
            check_versions(self.worker_versions, own)
        else:
            self.worker_versions = {"this process": own}

    def map(self, fn: Callable, batched: bool, chunks: list[list]):
        """Yield (chunk, answers) as each chunk finishes, in any order; a finished task's
        future is dropped as it is yielded (its answer held nowhere else)."""
        if self.client is None and self.executor is None:
            for chunk in chunks:
                yield chunk, _task(fn, self.shared, batched, chunk)
            return
        submit = self.executor.submit if self.client is None else functools.partial(
            self.client.submit, pure=False)
        futures = {submit(_task, fn, self.shared, batched, chunk): chunk for chunk in chunks}
        if self.client is not None:
            from distributed import as_completed

            done = as_completed(futures)
        else:
            done = cf.as_completed(futures)
        try:
            for future in done:
                yield futures.pop(future), future.result()
        finally:
            for future in futures:
                future.cancel()

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
        if self.executor is not None:
            self.executor.shutdown(cancel_futures=True)


def _connect(cluster: str):
    """A Dask client of the scheduler at `cluster`, or a one-line RunError."""
    check_address(cluster)
    try:
        from distributed import Client
    except ImportError:
        raise runio.RunError("--cluster needs Dask: pip install 'mjgait[cluster]'") from None
    try:
        return Client(cluster, timeout=f"{CONNECT_TIMEOUT}s")
    except (OSError, TimeoutError, ValueError) as err:
        raise runio.RunError(f"cannot reach the Dask scheduler {cluster!r}: "
                             f"{str(err).splitlines()[0]}") from None


def run(cases: Sequence, fn: Callable, folder: str | Path, *, workers: int | None = None,
        cluster: str | None = None, resume: bool = False, progress: str | None = "campaign",
        chunk: int | None = None, shared: Any = None, keep: Callable | None = None) -> list:
    """The outcomes of `cases` under `fn`, in order, stored in folder/cases (module docstring):
    on `workers` local processes (default all cores; 1 runs here), or on the Dask scheduler at
    `cluster` (tcp://HOST:PORT); `resume` reuses stored outcomes; `progress` labels the bar;
    `shared` is sent to every worker once, `keep` turns each answer into its outcome here."""
    with Campaign(folder, fn, workers=workers, cluster=cluster, resume=resume,
                  progress=progress, chunk=chunk, shared=shared, keep=keep) as campaign:
        return campaign.run(cases)
