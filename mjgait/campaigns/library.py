"""`mjgait library`: gaits over speeds at one step length, each a run folder, each walked in MuJoCo.

runs/NAME/ holds one normal run folder per speed (v0.50/, v0.60/, …: gait.yaml, gait.npz and,
walked, the sim files of `mjgait simulate`), library.yaml (a row per speed: folder, J, MuJoCo's
cost of transport and peak torque, the verdict, the optimiser's wall time; a failed speed says
why) and library.png (J, cost of transport and peak torque against speed). The gaits come from
continuation.py; the walks are cases of executor.py (a local pool or a Dask cluster), stored in
runs/NAME/cases/, the gaits their shared payload; the client writes each walk's sim files. This
module builds the cases and reads the outcomes; it runs nothing itself.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import shutil
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from mjgait import config as cfg
from mjgait import runio

LIBRARY_YAML, FIGURE = "library.yaml", "library.png"
DEFAULT_SPEEDS = "0.5:1.4:10"
_SPEEDS = re.compile(r"\s*([0-9.eE+-]+)\s*:\s*([0-9.eE+-]+)\s*:\s*([0-9]+)\s*")
MAX_GAITS = 200


def parse_speeds(text: str) -> tuple[float, ...]:
    """LO:HI:N → N speeds from LO to HI m/s, or a one-line ConfigError."""
    from mjgait.design import continuation

    match = _SPEEDS.fullmatch(text) if isinstance(text, str) else None
    try:
        lo, hi, n = (float(match[1]), float(match[2]), int(match[3])) if match else (0, 0, 0)
    except ValueError:
        match = None
    if not match:
        raise cfg.ConfigError(f"--speeds {text!r}: expected LO:HI:N, e.g. {DEFAULT_SPEEDS}")
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi <= 10):
        raise cfg.ConfigError(f"--speeds {text!r}: need 0 < LO ≤ HI ≤ 10 m/s")
    if not 1 <= n <= MAX_GAITS or (n == 1) != (lo == hi):
        raise cfg.ConfigError(f"--speeds {text!r}: N must be 1 (with LO = HI) to {MAX_GAITS}")
    return continuation.speeds(lo, hi, n)


def folder_name(speed: float) -> str:
    return f"v{speed:.2f}" if round(speed, 2) == speed else f"v{speed:.6g}"


def check_speeds(values) -> tuple[float, ...]:
    """The speeds of a library: finite, in (0, 10] m/s, increasing, at most MAX_GAITS, each with
    its own folder name; else a one-line ConfigError."""
    try:
        values = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise cfg.ConfigError(f"speeds {values!r}: expected numbers in m/s") from None
    if not 1 <= len(values) <= MAX_GAITS:
        raise cfg.ConfigError(f"speeds: {len(values)} of them; 1 to {MAX_GAITS} allowed")
    if not all(math.isfinite(v) and 0 < v <= 10 for v in values):
        raise cfg.ConfigError(f"speeds {list(values)}: each must be in (0, 10] m/s")
    if any(b <= a for a, b in zip(values, values[1:])):
        raise cfg.ConfigError(f"speeds {list(values)}: must increase")
    if len({folder_name(v) for v in values}) < len(values):
        raise cfg.ConfigError(f"speeds {list(values)}: two of them share a folder name "
                              f"({', '.join(folder_name(v) for v in values)})")
    return values


def check_new(out: str | Path, force: bool) -> None:
    """A new library folder, or with `force` an earlier library (library.yaml) to replace."""
    out = Path(out)
    if out.exists() and not force:
        raise runio.RunError(f"library folder {str(out)!r} exists; pass --force to overwrite it")
    earlier = (out / LIBRARY_YAML).is_file() or (out / "cases").is_dir() or any(
        out.glob(f"v*/{runio.GAIT_YAML}"))  # a library, or one whose build was stopped
    if out.exists() and not earlier and (not out.is_dir() or any(out.iterdir())):
        raise runio.RunError(f"{str(out)!r} is not a gait library (no {LIBRARY_YAML}); "
                             "not emptying it")


@dataclass(frozen=True)
class WalkCase:
    """One gait of the library walked in MuJoCo as `mjgait simulate FOLDER --steps STEPS`."""

    folder: str  # the gait's run folder on the client, its key in the campaign's payload
    steps: int
    analyse: bool = dataclasses.field(default=True, metadata=runio.WHEN_SET)  # its cycle too


def _walkable(folder: Path):
    """The run folder's gait ready to walk (validate.Walkable), or why it cannot be walked."""
    from mjgait.sim import validate

    try:
        return validate.walkable(folder)
    except (ArithmeticError, RuntimeError, ValueError) as err:
        return str(err)


def _failed(err) -> dict:
    return {"passed": False, "verdict": "error", "error": str(err).splitlines()[0]}


def walk(walkers: dict, case: WalkCase) -> tuple[dict, object]:
    """The walk's verdict and figures (MuJoCo is deterministic: the same case, the same outcome)
    and its validate.Validation (None for an error), of the gait `walkers[case.folder]`."""
    from mjgait.sim import validate

    w = walkers[case.folder]
    if isinstance(w, str):
        return _failed(w), None
    try:
        v = validate.validate(w.config, w.model, w.gait, case.steps, analysed=case.analyse)
    except (ArithmeticError, RuntimeError, ValueError) as err:
        return _failed(err), None
    s = v.record["summary"]
    return {"passed": bool(s["passed"]), "verdict": s["verdict"], "error": "",
            "cot": s["cot"], "torque_peak": s["torque_peak"], "speed": s["speed"],
            "steps": s["steps"], "friction_peak_of_mu": s["friction_peak_of_mu"],
            "slip_max": s["slip_max"],
            "failed": sorted(k for k, c in s["checks"].items() if c["ok"] is False)}, v


def _keep(walkers: dict, case: WalkCase, answer: tuple) -> dict:
    """A walk's outcome, its sim files written into its folder here, on the client, like
    `mjgait simulate --force`."""
    from mjgait.io import simrun

    outcome, v = answer
    if v is not None:
        w = walkers[case.folder]
        simrun.write(Path(case.folder), w, v, w.config.simulation.clock)
    return outcome


def walk_gaits(folders: list[Path], steps: int, out: Path, *, workers: int | None = None,
               cluster: str | None = None, progress: str | None = None,
               analyse: bool = True) -> tuple[list[dict], dict]:
    """Each run folder's gait walked `steps` steps (its cycle analysed unless not `analyse`), its
    sim files written as by `mjgait simulate --force`: the outcomes in order, cases of
    executor.py stored in out/cases, the gaits sent to the workers with the campaign and the
    files written here; and where they ran (executor.Campaign.where)."""
    from mjgait.campaigns import executor

    cases = [WalkCase(str(f), steps, analyse) for f in folders]
    walkers = {c.folder: _walkable(Path(c.folder)) for c in cases}
    with executor.Campaign(out, walk, workers=workers, cluster=cluster, progress=progress,
                           shared=walkers, keep=functools.partial(_keep, walkers)) as camp:
        return camp.run(cases), camp.where()


def _gait_folder(out: Path, solved, model) -> tuple[dict, Path | None]:
    """Write one solved speed's run folder (if it has a gait); its library.yaml row."""
    from mjgait.design import gait as gt
    from mjgait.design import solution
    from mjgait.design import trajectory as tj

    row = {"speed": solved.speed, "folder": folder_name(solved.speed), "origin": solved.origin,
           "error": solved.error}
    if solved.result is None:
        return row, None
    config, result = solved.config, solved.result
    try:
        gait = gt.from_solution(model, tj.of_config(config), config.problem, result.x)
    except RuntimeError as err:
        return {**row, "error": f"dense gait: {err}"}, None
    record = solution.record(config, result, gait, model)
    record["continuation"] = {"speed": solved.speed, "start": solved.origin,
                              "library": str(out)}
    folder = runio.new_run(out / row["folder"])
    gait.save(folder)
    runio.write_yaml(folder / runio.GAIT_YAML, record)
    peak = record["constraints"]["torque_peak"]["value"]
    row.update(J=record["J"], feasible=bool(record["feasible"]), torque_peak_gait=peak,
               wall_time=result.wall_time)
    if not record["feasible"] and not row["error"]:
        row["error"] = "a constraint is not met on the dense gait"
    return row, folder


def build(config, out: str | Path, speeds: tuple[float, ...] | str = DEFAULT_SPEEDS, *,
          simulate: bool = True, steps: int | None = None, analyse: bool = True,
          workers: int | None = None, cluster: str | None = None,
          force: bool = False, progress: bool = True) -> dict:
    """The library of `config` (anything config.resolve takes) at `speeds` (a tuple or LO:HI:N)
    into folder `out`, each gait walked `steps` steps (None: simulation.steps) and its cycle
    analysed unless not `analyse`; every argument is checked before anything is written.
    Returns what library.yaml holds."""
    from mjgait.campaigns import executor
    from mjgait.design import continuation
    from mjgait.io import plots
    from mjgait.physics import model as md

    config = cfg.resolve(config)
    steps = config.simulation.steps if steps is None else steps
    values = check_speeds(parse_speeds(speeds) if isinstance(speeds, str) else speeds)
    executor.check_workers(workers)
    if cluster is not None:
        executor.check_address(cluster)
    out = Path(out)
    check_new(out, force)
    plt = plots.pyplot()  # before any work: a missing matplotlib is bad input, not a crash
    start = time.perf_counter()
    sweep = continuation.sweep(config, values, progress)
    optimiser_time = time.perf_counter() - start
    if out.exists():
        shutil.rmtree(out)
    out.mkdir(parents=True)
    model = md.build(config.robot)
    rows, folders = zip(*(_gait_folder(out, s, model) for s in sweep))
    rows = list(rows)
    walk_time = where = None
    if simulate:
        walked = [i for i, f in enumerate(folders) if f is not None and rows[i]["feasible"]]
        t0 = time.perf_counter()
        outcomes, where = walk_gaits([folders[i] for i in walked], steps, out,
                              workers=workers, cluster=cluster,
                              progress="library walks" if progress else None, analyse=analyse)
        walk_time = time.perf_counter() - t0
        for i, outcome in zip(walked, outcomes):
            rows[i].update(walk=outcome, cot=outcome.get("cot"),
                           torque_peak=outcome.get("torque_peak"), verdict=outcome["verdict"],
                           passed=outcome["passed"])
    record = {"config": config.name, "step_length": config.problem.step_length,
              "speeds": list(values), "simulated": simulate,
              **({"steps": steps, "analysed": analyse, "executor": where} if simulate else {}),
              "optimiser_wall_time": optimiser_time, "walk_wall_time": walk_time,
              "gaits": rows, "failed": [r["speed"] for r in rows if r["error"]
                                        or r.get("passed") is False]}
    runio.write_yaml(out / LIBRARY_YAML, record)
    plots.library_figure(plt, record, out / FIGURE)
    if progress:
        print(f"library: {len(values)} speeds optimised in {optimiser_time:.2f} s"
              + (f", walked in {walk_time:.1f} s" if walk_time is not None else ""),
              file=sys.stderr)
    return record


def read(folder: str | Path) -> dict:
    """library.yaml of a library folder, checked enough to walk it."""
    folder = Path(folder)
    path = folder / LIBRARY_YAML
    if not path.is_file():
        raise runio.RunError(f"{str(folder)!r} is not a gait library (no {LIBRARY_YAML})")
    data = runio.read_yaml(path)
    gaits = runio.need(data, "gaits", path, list)
    for i, row in enumerate(gaits):
        if not isinstance(row, dict):
            raise runio.RunError(f"{path}: gaits[{i}]: expected a mapping")
        runio.need(row, "speed", path, float, f"gaits[{i}]")
        runio.need(row, "folder", path, str, f"gaits[{i}]")
    return data
