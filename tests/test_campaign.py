"""The campaign executor: outcomes keyed by their case, in order, the same in this process, on a
local process pool and on a real Dask LocalCluster, with or without a shared payload; a killed
campaign resumes without redoing finished cases; a folder holding outcomes is never mixed into a
new campaign silently."""

from __future__ import annotations

import dataclasses
import hashlib
import os
from pathlib import Path

import pytest
import yaml

from mjgait.campaigns import executor
from mjgait import runio


@dataclasses.dataclass(frozen=True)
class Case:
    x: float
    seed: int
    log: str  # a folder where each evaluation leaves a mark (to count them)


@dataclasses.dataclass(frozen=True)
class Outcome:
    y: float
    draws: tuple


def evaluate(case: Case) -> Outcome:
    """A seeded pure function of its case (and a mark on disk, to count evaluations)."""
    import numpy as np

    Path(case.log, f"{case.x!r}-{case.seed}").touch()
    rng = np.random.default_rng(case.seed)
    return Outcome(y=case.x ** 2 / 3, draws=tuple(rng.random(2).tolist()))


def evaluate_batch(cases: list[Case]) -> list[Outcome]:
    return [evaluate(c) for c in cases]


def scaled(shared: dict, case: Case) -> Outcome:
    """evaluate's outcome, y scaled by the campaign's shared payload."""
    out = evaluate(case)
    return dataclasses.replace(out, y=out.y * shared["scale"])


def scaled_batch(shared: dict, cases: list[Case]) -> list[Outcome]:
    return [scaled(shared, c) for c in cases]


def _cases(tmp_path, n=7):
    marks = tmp_path / "marks"
    marks.mkdir(exist_ok=True)
    return [Case(x=0.1 * i, seed=i, log=str(marks)) for i in range(n)], marks


def test_outcomes_in_order_and_stored_by_key(tmp_path):
    cases, marks = _cases(tmp_path)
    out = executor.run(cases, evaluate, tmp_path / "c", workers=1, progress=None)
    assert out == [evaluate(c) for c in cases]
    files = sorted((tmp_path / "c" / executor.CASES).glob("*.yaml"))
    assert [f.stem for f in files] == sorted(executor.key(c, evaluate) for c in cases)
    stored = runio.read_yaml(files[0])
    assert set(stored) == {"fn", "case", "type", "outcome"}
    assert stored["type"] == "tests.test_campaign:Outcome" or stored["type"].endswith(":Outcome")


def test_key_depends_on_the_case_and_the_function(tmp_path):
    cases, _ = _cases(tmp_path, 2)
    assert executor.key(cases[0], evaluate) == executor.key(dataclasses.replace(cases[0]),
                                                            evaluate)
    assert executor.key(cases[0], evaluate) != executor.key(cases[1], evaluate)
    assert executor.key(cases[0], evaluate) != executor.key(cases[0], evaluate_batch)


def test_the_key_is_that_of_pyyamls_own_text():
    """libyaml writes a case's text as yaml.safe_dump does, so a folder of an earlier version (or
    of a machine without libyaml) resumes."""
    case = {"label": "1.4 → 0.8 m/s", "x": 0.1, "steps": [1, 2], "none": None, "on": True}
    text = yaml.safe_dump({"fn": f"{evaluate.__module__}:{evaluate.__qualname__}", "case": case},
                          sort_keys=True)
    assert executor.key(case, evaluate) == hashlib.sha256(text.encode()).hexdigest()[:16]


def test_resume_redoes_only_the_missing_cases(tmp_path):
    cases, marks = _cases(tmp_path)
    first = executor.run(cases, evaluate, tmp_path / "c", workers=1, progress=None)
    for path in list((tmp_path / "c" / executor.CASES).glob("*.yaml"))[:3]:
        path.unlink()  # as if killed before these finished
    for mark in marks.iterdir():
        mark.unlink()
    with pytest.raises(runio.RunError, match="--resume"):
        executor.run(cases, evaluate, tmp_path / "c", workers=1, progress=None)
    again = executor.run(cases, evaluate, tmp_path / "c", workers=1, resume=True, progress=None)
    assert again == first
    assert len(list(marks.iterdir())) == 3


def test_pool_chunks_and_cluster_agree(tmp_path):
    distributed = pytest.importorskip("distributed")
    cases, _ = _cases(tmp_path, 9)
    here = executor.run(cases, evaluate, tmp_path / "here", workers=1, progress=None)
    pool = executor.run(cases, evaluate, tmp_path / "pool", workers=2, progress=None)
    batched = executor.run(cases, evaluate_batch, tmp_path / "batch", workers=2, chunk=4,
                           progress=None)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0",
                                  processes=True) as cluster:
        remote = executor.run(cases, evaluate, tmp_path / "dask", cluster=cluster.scheduler_address,
                              progress=None)
    assert here == pool == batched == remote


def test_the_shared_payload_reaches_every_worker_and_keep_runs_here(tmp_path):
    """The payload (a dict, which Dask's scatter would spread if not wrapped) reaches fn in this
    process, a local pool, batched and on a LocalCluster; keep runs in the client on every
    answer; the payload is not part of a key."""
    distributed = pytest.importorskip("distributed")
    cases, _ = _cases(tmp_path, 5)
    shared, kept = {"scale": 3.0}, []

    def keep(case, answer):
        kept.append(os.getpid())
        return answer

    def run(name, fn, **where):
        return executor.run(cases, fn, tmp_path / name, shared=shared, keep=keep,
                            progress=None, **where)

    here = run("here", scaled, workers=1)
    pool = run("pool", scaled, workers=2)
    batched = run("batch", scaled_batch, workers=2, chunk=2)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0",
                                  processes=True) as cluster:
        remote = run("dask", scaled, cluster=cluster.scheduler_address)
    assert here == pool == batched == remote == [scaled(shared, c) for c in cases]
    assert kept == [os.getpid()] * 4 * len(cases)
    stored = sorted(p.stem for p in (tmp_path / "here" / executor.CASES).glob("*.yaml"))
    assert stored == sorted(executor.key(c, scaled) for c in cases)


def test_chunks_are_balanced_and_ordered():
    items = list(range(10))
    assert executor._chunks(items, 4, 2) == [[0, 1, 2, 3], [4, 5, 6], [7, 8, 9]]
    assert executor._chunks(items, 100, 2) == [[0, 1, 2, 3, 4], [5, 6, 7, 8, 9]]
    assert executor._chunks(items[:1], 4, 2) == [[0]]
    assert executor._chunks(items[:3], None, 2) == [[0], [1], [2]]


def test_bad_workers_and_unreachable_cluster(tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(executor, "CONNECT_TIMEOUT", 1.0)
    cases, _ = _cases(tmp_path, 1)
    with pytest.raises(runio.RunError, match="workers"):
        executor.run(cases, evaluate, tmp_path / "c", workers=0)
    with pytest.raises(runio.RunError, match="cannot reach"):
        executor.run(cases, evaluate, tmp_path / "d", cluster="tcp://127.0.0.1:9", progress=None)
    with pytest.raises(runio.RunError, match="tcp://HOST:PORT"):
        executor.run(cases, evaluate, tmp_path / "e", cluster="localhost:8786", progress=None)
