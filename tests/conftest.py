"""Shared fixtures: the robots every physics test runs on, random states, the default config, and
a real Dask cluster whose worker cannot read the client's files."""

from __future__ import annotations

import contextlib
import dataclasses
import os
import subprocess
import sys
import time
from pathlib import Path

# first, before numpy: importing mjgait runs the BLAS on one thread, as the CLI does
from mjgait.config import Robot, load
import numpy as np
import pytest

from mjgait.physics import model as md


@pytest.fixture(scope="session")
def rabbit():
    """The default config (Table 1–4 RABBIT)."""
    return load("rabbit")


BIG_FOOT = 0.05  # m: a rolling foot 25 times the configs', so its terms in the dynamics show


@pytest.fixture(scope="session", params=["rabbit", "rabbit-hardware", "big-foot"])
def robot(request) -> Robot:
    """The robots of the physics tests: two configs' and RABBIT on feet of radius BIG_FOOT."""
    if request.param == "big-foot":
        return dataclasses.replace(load("rabbit").robot, foot_radius=BIG_FOOT)
    return load(request.param).robot


@pytest.fixture(scope="session")
def model(robot) -> md.Model:
    return md.build(robot)


@pytest.fixture(scope="session")
def states() -> tuple[np.ndarray, np.ndarray]:
    """50 random states (q, q̇), (50, 5) each: angles within ±1 rad, rates within ±3 rad/s."""
    rng = np.random.default_rng(0)
    return rng.uniform(-1, 1, (50, 5)), rng.uniform(-3, 3, (50, 5))


NUDGE = 1e-10  # relative: a library's gaits nudged to show that a transition solve is robust


def nudge_library(folder: Path, rows: dict, seed: int, out: Path) -> Path:
    """out: a copy of the library in `folder` (rows: {speed: library.yaml row}) without its
    transitions' cache, each gait's decision vector × (1 + NUDGE·N(0, 1)) (seeded) in its
    gait.yaml and its gait.npz made again from it."""
    import shutil

    from mjgait import runio
    from mjgait.campaigns import transitions
    from mjgait.design import gait as gt
    from mjgait.design import trajectory as tj

    shutil.copytree(folder, out, ignore=shutil.ignore_patterns(transitions.FOLDER))
    rng = np.random.default_rng(seed)
    for row in rows.values():
        config, _, record = gt.load_run(out / row["folder"])
        lay = tj.of_config(config)
        x = np.array([record["decision"][name] for name in lay.names])
        x = x * (1 + NUDGE * rng.standard_normal(x.size))
        runio.write_yaml(out / row["folder"] / runio.GAIT_YAML,
                         record | {"decision": dict(zip(lay.names, map(float, x)))})
        gt.from_solution(md.build(config.robot), lay, config.problem, x).save(
            out / row["folder"])
    return out


@pytest.fixture(scope="session")
def nudged_library():
    """nudge_library, for the tests that solve a library's transitions again on it nudged."""
    return nudge_library


@contextlib.contextmanager
def _dask_cluster(own: Path, preload: Path, env: dict):
    """A real `dask scheduler` and one `dask worker` process (no nanny, one thread) started from
    the venv's `dask` CLI in folder `own`, the worker with `preload` and `env` beside the
    environment: the scheduler's address."""
    distributed = pytest.importorskip("distributed")
    dask = Path(sys.executable).with_name("dask")
    if not dask.is_file():
        pytest.skip(f"no dask CLI beside {sys.executable}")
    code = str(Path(__file__).parents[1])  # the worker runs the mjgait under test
    env = {**os.environ, **env,
           "PYTHONPATH": os.pathsep.join([code, *filter(None, [os.environ.get("PYTHONPATH")])])}
    file = own / "scheduler.json"
    log = open(own / "cluster.log", "w")
    procs = []

    def start(*command) -> None:
        procs.append(subprocess.Popen([str(c) for c in (dask, *command)], cwd=own, env=env,
                                      stdout=log, stderr=log))

    try:
        start("scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", file)
        deadline = time.monotonic() + 60
        while not file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        start("worker", "--scheduler-file", file, "--no-nanny", "--nthreads", "1",
              "--no-dashboard", "--local-directory", own, "--preload", preload)
        with distributed.Client(scheduler_file=str(file), timeout="60s") as client:
            client.wait_for_workers(1, timeout=60)
            address = client.scheduler.address
        yield address
    finally:
        for proc in reversed(procs):
            proc.terminate()
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
        log.close()


@pytest.fixture(scope="session")
def blind_cluster(tmp_path_factory):
    """A real Dask cluster (`_dask_cluster`) whose worker is blind to `disk`, the client's folder
    (tests/blind_worker.py): (scheduler address, disk)."""
    import blind_worker

    disk, own = tmp_path_factory.mktemp("client"), tmp_path_factory.mktemp("worker")
    with _dask_cluster(own, Path(blind_worker.__file__), {blind_worker.ENV: str(disk)}) as address:
        yield address, disk


PATCHED_NUMPY = "0.0.0+patched"  # the numpy version patched_cluster's worker reports


@pytest.fixture(scope="session")
def patched_cluster(tmp_path_factory):
    """A real Dask cluster whose worker reports numpy PATCHED_NUMPY (tests/patched_worker.py,
    a preload the client never imports): the scheduler's address."""
    own = tmp_path_factory.mktemp("patched")
    preload = Path(__file__).with_name("patched_worker.py")
    with _dask_cluster(own, preload, {"MJGAIT_PATCHED_NUMPY": PATCHED_NUMPY}) as address:
        yield address
