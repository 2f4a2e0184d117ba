"""The Python API, for notebooks and scripts; the CLI is a thin shell around it.

    load_config(source)            a checked Config from a built-in name, a YAML path or a mapping
    dump_config(config, path)      its YAML, which load_config reads back to an equal config
    optimise_gait(config, out)     optimise; with `out`, write the run folder
    simulate_gait(run)             walk a run folder's gait in MuJoCo, write its sim files
    stress_gait(run)               disturbance campaign: the largest of each kind survived
    make_report(run)               figures and report.md of a simulated run folder
    build_library(config, out)     gaits over speeds by continuation, each walked (library.py)
    walk_schedule(library, speeds) a speed schedule walked through a library (schedule.py)

Each returns a frozen result carrying its figures; bad input raises one MjgaitError subclass
(ConfigError, RunError, ReportError) with the message the CLI prints, never SystemExit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from mjgait import config as cfg
from mjgait import runio

if TYPE_CHECKING:
    from mjgait.design.gait import Gait

def _figure(value, fmt: str = ".4g") -> str:
    return "n/a" if value is None else format(value, fmt) if isinstance(value, float) else str(value)


class _Table:
    """A result printed as a short table in a terminal and in a notebook, as scipy's
    OptimizeResult: its title and the few figures a user reads first (`_rows`)."""

    def _rows(self) -> list[tuple[str, str]]:
        raise NotImplementedError

    def __repr__(self) -> str:
        rows = self._rows()
        width = max(len(k) for k, _ in rows)
        return "\n".join([type(self).__name__, *(f"  {k:>{width}}: {v}" for k, v in rows)])

    def _repr_html_(self) -> str:
        import html

        cells = "".join(f"<tr><th style='text-align:right'>{html.escape(k)}</th>"
                        f"<td style='text-align:left'>{html.escape(v)}</td></tr>"
                        for k, v in self._rows())
        return f"<table><caption>{type(self).__name__}</caption>{cells}</table>"


@dataclass(frozen=True, repr=False)
class GaitResult(_Table):
    """An optimised gait: J [N²·m²·s], the dense re-check of every constraint, gait.yaml's record."""

    J: float
    max_violation: float
    success: bool  # every constraint met within its own tolerance (gait.yaml `feasible`)
    constraints: dict  # name → {value, bound, unit, violation}
    record: dict  # everything gait.yaml holds
    gait: Gait  # t, q, dq, ddq, tau, densely sampled
    config: cfg.Config
    folder: Path | None  # the run folder written, if any
    paths: tuple[Path, ...]  # files written

    def _rows(self):
        worst = max(self.constraints, key=lambda k: self.constraints[k]["violation"])
        return [("config", self.config.name), ("J", f"{self.J:.2f} N²·m²·s"),
                ("every constraint met", str(self.success)),
                ("worst violation", f"{self.max_violation:.3g} tolerances ({worst})"),
                ("step", f"{self.gait.T:.4g} s"), ("folder", str(self.folder))]


@dataclass(frozen=True, repr=False)
class SimulationResult(_Table):
    """A MuJoCo walk of a run folder's gait: the verdict and everything sim.yaml holds."""

    verdict: str  # "walked" or "fell"
    passed: bool  # walked, and every check of the verdict within its limit
    summary: dict
    steps: tuple[dict, ...]
    stability: dict | None  # Poincaré max |λ| beside MuJoCo's decay rate (None: not analysed)
    folder: Path
    paths: tuple[Path, ...]

    def _rows(self):
        s = self.summary
        failed = [k for k, c in s["checks"].items() if c["ok"] is False]
        rows = [("verdict", f"{'PASSED' if self.passed else 'FAILED'} ({s['verdict']} "
                            f"{s['steps']} steps)"
                 + (f": {', '.join(failed)}" if failed else "")),
                ("settled duration, length error",
                 f"{_figure(s['duration_error_settled'], '+.3%')}, "
                 f"{_figure(s['length_error_settled'], '+.3%')}"),
                ("step-to-step error", _figure(s["step_error_last5"])),
                ("friction", f"{_figure(s['friction_peak_of_mu'], '.3f')} μ"),
                ("max |λ|", "not analysed" if self.stability is None
                 else _figure(self.stability["max_abs_eigenvalue"]))]
        if "survival" in s:
            v = s["survival"]
            rows.insert(1, ("survival", f"{'survived' if v['survived'] else 'did not survive'}"
                                        f", {'regulated' if v['regulated'] else 'not regulated'}"))
        return rows + [("folder", str(self.folder))]


@dataclass(frozen=True, repr=False)
class StressResult(_Table):
    """A stress campaign: per axis {flag, unit, survived, failed, regulated, not_regulated, cases,
    probes}, as stress.yaml."""

    axes: dict
    undisturbed_passes: bool
    cases: int  # distinct cases walked or read back
    wall_time: float  # s
    record: dict  # everything stress.yaml holds
    folder: Path  # RUN/stress
    paths: tuple[Path, ...]
    shortfalls: dict  # axis (or axis:regulated) → why, for each requirement not met ({} if none)

    def _rows(self):
        rows = [("undisturbed walk", "regulated" if self.undisturbed_passes else "NOT regulated"),
                ("cases", f"{self.cases} in {self.wall_time:.0f} s")]
        for name, a in self.axes.items():
            rows.append((name, f"survived {_figure(a['survived'])}, failed {_figure(a['failed'])}"
                               f", regulated {_figure(a['regulated'])} {a['unit']}".rstrip()))
        if self.shortfalls:
            rows.append(("short of --require", "; ".join(f"{k}: {v}"
                                                          for k, v in self.shortfalls.items())))
        return rows + [("folder", str(self.folder))]


@dataclass(frozen=True, repr=False)
class ReportResult(_Table):
    folder: Path
    paths: tuple[Path, ...]  # the figures, then report.md

    def _rows(self):
        return [("folder", str(self.folder)), ("files", ", ".join(p.name for p in self.paths))]


load_config = cfg.resolve


def dump_config(config, path: str | Path | None = None, *, force: bool = False) -> str:
    """The YAML text of `config` (anything load_config takes) that load_config reads back to an
    equal config (config.dump: a built-in as it ships, commented); with `path`, also written
    there atomically, an existing file replaced only with `force`."""
    text = cfg.dump(load_config(config))
    if path is not None:
        path = Path(path)
        if path.exists() and not force:
            raise runio.RunError(f"{str(path)!r} exists; pass force=True to overwrite it")
        runio.write_text(path, text)
    return text


def _with_seed(config: cfg.Config, seed) -> cfg.Config:
    data = cfg.to_dict(config)
    data["optimiser"]["seed"] = seed
    return cfg.from_dict(data)


def optimise_gait(config, out: str | Path | None = None, *, seed: int | None = None,
                  force: bool = False) -> GaitResult:
    """Optimise the gait of `config` (anything load_config takes), seeded by `seed` if given
    (else optimiser.seed). With `out`, write gait.yaml and gait.npz there: a new folder, or an
    earlier run folder with `force`; nothing is written before the gait and its record exist."""
    from mjgait.design import gait as gt
    from mjgait.physics import model as md
    from mjgait.design import optimise as op
    from mjgait.design import solution
    from mjgait.design import trajectory as tj

    config = load_config(config)
    if seed is not None:
        config = _with_seed(config, seed)
    if out is not None:
        runio.check_new(out, force)
    result = op.optimise(config)
    model = md.build(config.robot)
    lay = tj.of_config(config)
    gait = gt.from_solution(model, lay, config.problem, result.x)
    record = solution.record(config, result, gait, model)
    folder, paths = None, ()
    if out is not None:
        folder = runio.new_run(out, force=force)
        gait.save(folder)
        runio.write_yaml(folder / runio.GAIT_YAML, record)
        paths = (folder / runio.GAIT_YAML, folder / runio.GAIT_NPZ)
    return GaitResult(J=record["J"], max_violation=record["max_violation"],
                      success=bool(record["feasible"]),
                      constraints=record["constraints"], record=record, gait=gait, config=config,
                      folder=folder, paths=paths)


def _check_walk(steps, perturb, clock) -> None:
    """The arguments of simulate_gait, each named in its error."""
    if steps is not None and (type(steps) is not int or steps < 1):
        raise cfg.ConfigError(f"steps = {steps!r}: must be a whole number ≥ 1")
    if perturb is not None and (isinstance(perturb, bool) or not isinstance(perturb, (int, float))
                                or not math.isfinite(perturb) or perturb <= -1):
        raise cfg.ConfigError(f"perturb = {perturb!r}: must be a finite number > −1 "
                              "(the joint rates are scaled by 1 + perturb)")
    if clock is not None and clock not in cfg.CLOCKS:
        raise cfg.ConfigError(f"clock = {clock!r}: must be one of {list(cfg.CLOCKS)}")


def simulate_gait(run: str | Path, *, steps: int | None = None, perturb: float | None = 0.0,
                  clock: str | None = None, force: bool = False,
                  disturbance=None, walker=None, analyse: bool = True) -> SimulationResult:
    """Walk the gait of run folder `run` in MuJoCo for `steps` heel strikes (default: its config's),
    joint rates scaled by 1 + perturb (None: the config's simulation.perturb); an unperturbed walk
    gets a perturbed companion. Under `disturbance` (a disturb.Disturbance) `passed` is the
    `survived` verdict of `mjgait stress` (summary.survival: `regulated` too). Writes
    walker.xml, sim.npz, sim.yaml, sim.rrd and gait.yaml's stability; an earlier simulation is
    replaced only with `force`. `walker` (a config, its name or path; None: the run's): the
    robot walked, with its drives, control period and encoders, under the run's controller (the
    gait designed without motors walked on a robot with them). Not `analyse`: the walk alone,
    without its perturbed companion and the Poincaré analysis (`stability` None), for a sweep
    that does not read them."""
    from mjgait.io import simrun
    from mjgait.sim import disturb

    _check_walk(steps, perturb, clock)
    if disturbance is not None and not isinstance(disturbance, disturb.Disturbance):
        raise cfg.ConfigError(f"disturbance: expected a Disturbance, got "
                              f"{type(disturbance).__name__}")
    folder = runio.existing_run(run)
    out = simrun.simulate_run(folder, steps=steps, perturb=perturb, clock=clock, force=force,
                                disturbance=disturbance, walker=walker, analyse=analyse)
    names = (runio.WALKER_XML, runio.SIM_NPZ, runio.SIM_YAML, runio.GAIT_YAML, runio.SIM_RRD)
    summary = out["summary"]
    return SimulationResult(verdict=summary["verdict"], passed=summary["passed"],
                            summary=summary, steps=tuple(out["steps"]),
                            stability=out["stability"], folder=folder,
                            paths=tuple(folder / name for name in names))


def stress_gait(run: str | Path, *, quick: bool = False, seed: int = 0,
                workers: int | None = None, cluster: str | None = None, resume: bool = False,
                force: bool = False, require=(), axes=None) -> StressResult:
    """Bracket and bisect each disturbance axis (stress.py) for run folder `run`'s gait, on
    `workers` local processes (default all cores) or the Dask scheduler `cluster`
    (tcp://HOST:PORT); writes RUN/stress (stress.yaml, survival.png, logs/AXIS.rrd, cases/).
    An earlier campaign is completed with `resume`, replaced with `force`, else an error.
    `require` ({axis: value} or ["axis=value", …], values as stress.yaml's `survived`;
    "axis:regulated=value" for its `regulated`): the boundaries that must reach at least that
    much; those that do not are in `shortfalls`. `axes` (["rough", …] or "rough,noise"; None:
    the config's stress.axes, else stress_axes.DEFAULT): the axes searched."""
    from mjgait.campaigns import stress, stress_out

    data = stress.run_campaign(Path(run), quick=quick, seed=seed, workers=workers,
                               cluster=cluster, resume=resume, force=force, require=require,
                               axes=axes)
    folder = Path(run).resolve() / stress_out.FOLDER
    record = {k: v for k, v in data.items() if k != "wall_time"}
    logs = tuple(sorted((folder / stress_out.LOGS).glob("*.rrd")))
    return StressResult(axes=record["axes"], undisturbed_passes=record["undisturbed_passes"],
                        cases=record["cases"], wall_time=data["wall_time"], record=record,
                        folder=folder,
                        paths=(folder / stress_out.YAML, folder / stress_out.FIGURE) + logs,
                        shortfalls=record.get("shortfalls", {}))


def make_report(run: str | Path) -> ReportResult:
    """Draw Figures 4–8 and report.md into simulated run folder `run` (needs matplotlib)."""
    from mjgait.io import report

    folder = runio.existing_run(run, needs=(runio.GAIT_YAML, runio.GAIT_NPZ, runio.SIM_YAML,
                                            runio.SIM_NPZ))
    return ReportResult(folder=folder, paths=tuple(report.write_report(folder)))


@dataclass(frozen=True, repr=False)
class LibraryResult(_Table):
    """A gait library: library.yaml's record (a row per speed) and the folder."""

    record: dict
    folder: Path
    paths: tuple[Path, ...]

    def _rows(self):
        rec = self.record
        rows = [("config", str(rec["config"])), ("speeds", f"{len(rec['gaits'])}, failed: "
                                                          f"{rec['failed'] or 'none'}")]
        for r in rec["gaits"]:
            walked = "" if "passed" not in r else (", PASSED" if r["passed"] else ", FAILED")
            rows.append((f"{r['speed']:.2f} m/s", r["error"] or f"J {r['J']:.1f}{walked}"))
        return rows + [("folder", str(self.folder))]


@dataclass(frozen=True, repr=False)
class ScheduleResult(_Table):
    """A speed schedule walked through a library: the verdict and schedule.yaml's record."""

    passed: bool
    record: dict
    folder: Path  # the library's transition/ folder

    def _rows(self):
        segments = self.record["verdict"]["segments"]
        return [("verdict", "PASSED" if self.passed else "FAILED"),
                *((f"{s['scheduled']:.2f} m/s", f"walked {_figure(s['speed'], '.4f')} m/s "
                   f"({_figure(s['error'], '+.2%')})") for s in segments),
                ("folder", str(self.folder))]


def build_library(config, out: str | Path, *, speeds="0.5:1.4:10", simulate: bool = True,
                  steps: int | None = None, analyse: bool = True,
                  workers: int | None = None, cluster: str | None = None,
                  force: bool = False) -> LibraryResult:
    """Gaits of `config` at `speeds` (LO:HI:N or a tuple, m/s), one run folder each under `out`,
    each walked in MuJoCo on campaigns/executor.py unless not `simulate` (library.py): `steps`
    heel strikes (None: simulation.steps), each walk's cycle analysed unless not `analyse`."""
    from mjgait.campaigns import library

    _check_walk(steps, None, None)
    record = library.build(config, out, speeds, simulate=simulate, steps=steps, analyse=analyse,
                           workers=workers, cluster=cluster, force=force)
    folder = Path(out)
    return LibraryResult(record=record, folder=folder,
                         paths=(folder / library.LIBRARY_YAML, folder / library.FIGURE))


def walk_schedule(run: str | Path, schedule, *, steps_each: int = 8, mode: str = "gaits",
                  force: bool = False, workers: int | None = None,
                  cluster: str | None = None) -> ScheduleResult:
    """Walk `schedule` (speeds of the library in folder `run`, '0.6,1.0' or a tuple) with
    `steps_each` steps a speed, changing gait at heel strikes (schedule.py); the transition gaits
    it lacks solved on `workers` local processes (default all cores) or the Dask scheduler
    `cluster` (chains.py)."""
    from mjgait.campaigns import schedule as sc

    record = sc.run(run, schedule, steps_each, mode=mode, force=force, workers=workers,
                    cluster=cluster)
    return ScheduleResult(passed=record["verdict"]["passed"], record=record,
                          folder=Path(run) / sc.FOLDER)
