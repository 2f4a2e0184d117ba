"""`mjgait stress`: how large a disturbance of each kind a gait and its controller survive.

For each axis a magnitude a ≥ 0 maps to a Disturbance (disturb.py; the axes: stress_axes.py).
The search per axis:
bracket, probing the ladder a0·2^j up to the axis's maximum at once, then bisect the bracket with
`stress.probes` interior points a round until it is narrower than the axis's resolution, once for
each of the two verdicts (metrics.survival): `survived` (no fall, back on a cycle after the
disturbance, friction and slip limits outside the disturbed steps) and `regulated` (survived, and
the settled duration and length within simulation.survival_error of the design). Each verdict's
boundary is the largest magnitude that passed below the smallest that failed, and stands once its
cases pass again walked stress.confirm_factor times as long (else it counts as failed and the
bisection goes on). Each case walks until it has recovered (simulate.walk_length). The run's
config section `stress:` (config.Stress) names
the axes searched (`--axes` overrides), their ladders (default: AXES's), the seeded samples and
the --quick coarsening.

Sampled axes: a basin radius passes when every one of its seeded directions does; a rough floor's
height or a noise level when at least ⌈share · n⌉ of its n seeds (stress.samples) do, a rough
floor walked rough_steps (100) steps (Byl & Tedrake's metastable walking: the share of floors
survived, and the mean steps to the first fall of those that fall).

The cases run on executor.py (a process pool or a Dask cluster), each walked by simulate.simulate;
the campaign folder is RUN/stress/cases. A case names its run folder (the client's path, never read
by a worker) and the digest of its gait files; the config and gait travel to the workers as the
campaign's shared payload, so no worker reads the run folder. Same seed, same stress.yaml, wherever
the cases ran and however often the campaign was resumed.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mjgait.campaigns import executor, stress_axes, stress_out
from mjgait.campaigns.stress_axes import AXES, FLAGS, SEEDED, VERDICTS, Axis
from mjgait.sim import disturb
from mjgait.io import plots
from mjgait import runio
from mjgait.sim import validate
from mjgait.config import ConfigError


@dataclass(frozen=True)
class Case:
    run: str  # absolute path of the run folder on the client
    digest: str  # of its gait.yaml and gait.npz: a changed gait is a new case
    axis: str  # "" for the undisturbed walk
    magnitude: float
    disturbance: disturb.Disturbance = field(default_factory=disturb.Disturbance)
    steps: int | None = field(default=None, metadata=runio.WHEN_SET)  # None: until recovered
    #                                                                    (simulate.walk_length)


@dataclass(frozen=True)
class Outcome:
    survived: bool  # metrics.survival's two verdicts
    regulated: bool
    verdict: str  # walked / fell
    reason: str
    steps: int  # steps walked
    duration_error_settled: float | None
    length_error_settled: float | None
    friction_outside: float | None  # of μ
    slip_outside: float | None  # m
    recovered: bool  # back on a cycle after the disturbance (metrics.recovery)
    cost: dict  # what the disturbance cost (metrics.cost)
    failed: tuple = ()  # the checks that failed


@dataclass(frozen=True)
class Samples:
    """The seeds of a campaign's sampled axes, from its --seed."""

    basin: tuple[int, ...]  # one direction each
    seeds: tuple[int, ...]  # one floor or noise each (SEEDED axes)
    share: float  # of them a magnitude's walks must pass
    rough_steps: int


def digest(folder: Path) -> str:
    h = hashlib.sha256()
    for name in (runio.GAIT_YAML, runio.GAIT_NPZ):
        h.update((folder / name).read_bytes())
    return h.hexdigest()[:16]


def _changed(run) -> runio.RunError:
    """The error of a case whose gait is not the one the campaign began with."""
    return runio.RunError(f"{run}: its gait changed since the campaign began; rerun it with "
                          "--force")


def walk_cases(walkers: dict[str, validate.Walkable], cases: list[Case]) -> list[Outcome]:
    """The survival outcome of each case (one gait, `walkers[case.digest]`: the campaign's shared
    payload), the cases walked one after another."""
    from mjgait.sim import metrics
    from mjgait.sim import simulate as sm

    if cases[0].digest not in walkers:
        raise _changed(cases[0].run)
    walker = walkers[cases[0].digest]
    config, model, gait = walker.config, walker.model, walker.gait
    undisturbed = sm.walk_length(config, metrics.Window())[0]  # judged as a disturbed walk is
    results = [sm.simulate(config, gait, steps=undisturbed if (
        c.steps is None and not c.disturbance.active) else c.steps, progress=False,
        disturbance=c.disturbance, model=model) for c in cases]
    out = []
    for case, r in zip(cases, results):
        v = metrics.survival(r.summary, list(r.steps), config,
                             case.disturbance.window(config.stress.rough_steps))
        c = v["checks"]
        out.append(Outcome(
            survived=v["survived"], regulated=v["regulated"], verdict=r.summary["verdict"],
            reason=r.summary["reason"], steps=r.summary["steps"],
            duration_error_settled=c["duration_error_settled"]["value"],
            length_error_settled=c["length_error_settled"]["value"],
            friction_outside=c["friction_of_mu_outside"]["value"],
            slip_outside=c["slip_per_step_outside"]["value"],
            recovered=v["recovered"],
            cost=v["cost"],
            failed=tuple(k if x["ok"] is False else f"{k} n/a" for k, x in c.items()
                         if x["ok"] is not True)
            + (("fell",) if r.summary["verdict"] != "walked" else ())))
    return out


def passes(name: str, outcomes: list[Outcome], verdict: str, share: float) -> bool:
    """Whether a magnitude passes `verdict` (VERDICTS) from its cases' outcomes (`share_passes`)."""
    return share_passes(name, [getattr(o, verdict) for o in outcomes], share)


def share_passes(name: str, ok: list[bool], share: float) -> bool:
    """Whether a magnitude passes from its cases' verdicts `ok`: a SEEDED axis's when a share of
    at least `share` of its n seeds do (⌈share · n⌉ of them; k / n is rounded as `share` is, so
    7 of 10 meet 0.7), any other when every case does."""
    if name in SEEDED:
        return sum(ok) / len(ok) >= share
    return all(ok)


_LEAST = ("clearance_min",)  # a cost whose worst is its smallest


def worst_cost(outcomes: list[Outcome]) -> dict:
    """The worst of each cost (metrics.cost) over a magnitude's cases that survived (over all of
    them when none did): the largest, the least clearance; None where a case has none."""
    kept = [o for o in outcomes if o.survived] or outcomes
    out = {}
    for key in kept[0].cost:
        values = [o.cost[key] for o in kept]
        out[key] = (None if any(v is None for v in values)
                    else (min if key in _LEAST else max)(values))
    return out


def monotonic(results: dict[float, bool]) -> bool:
    """Whether an axis's verdicts fall in one bracket: no magnitude passed above one that
    failed."""
    failed = min((a for a, ok in results.items() if not ok), default=math.inf)
    return all(a < failed for a, ok in results.items() if ok)


def first_passage(outcomes: list[Outcome]) -> float | None:
    """The mean steps walked before the fall, over the cases that fall (None: none falls)."""
    fell = [o.steps for o in outcomes if o.verdict != "walked"]
    return float(np.mean(fell)) if fell else None


class _Search:
    """Bracket then bisect one axis: which magnitudes to probe next, from what passed."""

    def __init__(self, axis: Axis, resolution: float, top: float, probes: int):
        self.axis, self.resolution, self.top, self.interior = axis, resolution, top, probes
        self.results: dict[float, bool] = {0.0: True}
        self.started = False

    def _round(self, a: float) -> float:
        return float(round(a)) if self.axis.whole else float(round(a, 10))

    def bounds(self) -> tuple[float | None, float | None]:
        """(largest passed below the smallest failed, smallest failed)."""
        failed = min((a for a, ok in self.results.items() if not ok), default=None)
        below = [a for a, ok in self.results.items() if ok and (failed is None or a < failed)]
        return (max(below) if below else None), failed

    def probes(self) -> list[float]:
        if not self.started:
            self.started = True
            ladder, a = [], self.axis.first
            while a < self.top:
                ladder.append(self._round(a))
                a *= 2
            return ladder + [self._round(self.top)]
        lo, hi = self.bounds()
        if hi is None or lo is None or hi - lo <= self.resolution:
            return []
        n = self.interior  # lo and hi are walked: a point that rounds onto either is left out
        points = {self._round(lo + (hi - lo) * (j + 1) / (n + 1)) for j in range(n)}
        return sorted(p for p in points if p not in self.results)


def magnitude_cases(name: str, a: float, run: str, dig: str, mu0: float, dt: float,
           samples: Samples) -> list[Case]:
    axis = AXES[name]
    value = axis.value(name, a, mu0, dt)
    if a == 0:
        return [Case(run, dig, "", 0.0)]
    D = disturb.Disturbance
    if name == "basin":
        return [Case(run, dig, name, a, D(basin_radius=value, basin_seed=s))
                for s in samples.basin]
    if name == "rough":
        return [Case(run, dig, name, a, D(rough=value, rough_seed=s)) for s in samples.seeds]
    if name == "noise":
        return [Case(run, dig, name, a, D(noise=value, noise_seed=s)) for s in samples.seeds]
    if name == "model":
        return [Case(run, dig, name, a, D(model=value, model_seed=s)) for s in samples.seeds]
    if name == "encoder":
        return [Case(run, dig, name, a, D(encoder=int(value)))]
    return [Case(run, dig, name, a, D(**{FLAGS[name]: value}))]


def _unconfirmed(searches, confirmed, outcomes, run, dig, mu0, dt, samples, factor):
    """The longer walks that confirm each verdict's boundary not yet confirmed: (axis, verdict,
    a) → the cases of magnitude a walked `factor` times as many steps as its longest walk in the
    search (issue 28: a boundary holds walked three times as long)."""
    out = {}
    for (name, verdict), search in searches.items():
        a = search.bounds()[0]
        if not a or confirmed.get((name, verdict), (None,))[0] == a:
            continue
        cases = magnitude_cases(name, a, run, dig, mu0, dt, samples)
        steps = int(math.ceil(factor * max(outcomes[c].steps for c in cases)))
        out[name, verdict, a] = [dataclasses.replace(c, steps=steps) for c in cases]
    return out


def sample_seeds(seed: int, n: int) -> list[int]:
    """The first n sample seeds of a campaign seed (a longer list begins as a shorter one)."""
    return [int(s) for s in np.random.SeedSequence(seed).generate_state(n)]


def samples(settings, seed: int, quick: bool) -> Samples:
    """The sampled axes' seeds: --quick walks stress.quick_samples basin directions and seeds."""
    n_basin = settings.quick_samples if quick else settings.basin_samples
    n_seeded = settings.quick_samples if quick else settings.samples
    return Samples(basin=tuple(sample_seeds(seed, n_basin)),
                   seeds=tuple(sample_seeds(seed, n_seeded)), share=settings.share,
                   rough_steps=settings.rough_steps)


def check_args(seed, workers) -> None:
    if type(seed) is not int or seed < 0:
        raise ConfigError(f"seed = {seed!r}: must be a whole number ≥ 0")
    executor.check_workers(workers)


def prepare(run: Path, resume: bool, force: bool) -> Path:
    """RUN/stress, made ready: kept for a resume, emptied with force, else it must not exist."""
    folder = run / stress_out.FOLDER
    if folder.exists() and not folder.is_dir():
        raise runio.RunError(f"{folder} exists and is not a folder")
    if folder.is_dir() and force:
        if any(folder.iterdir()) and not ((folder / executor.CASES).is_dir()
                                          or (folder / stress_out.YAML).is_file()):
            raise runio.RunError(f"{folder} is not a stress folder; not emptying it")
        shutil.rmtree(folder)
    elif folder.is_dir() and not resume:
        raise runio.RunError(f"{folder} exists; pass --resume to complete the campaign or "
                             "--force to start again")
    return folder


def run_campaign(run: Path, *, quick: bool = False, seed: int = 0, workers: int | None = None,
                 cluster: str | None = None, resume: bool = False, force: bool = False,
                 require=(), axes=None) -> dict:
    """Search the axes (`searched`; module docstring); write RUN/stress; what stress.yaml
    holds, with `required` and `shortfalls` (`requirements`, `shortfalls`) when `require` names
    axes."""
    check_args(seed, workers)
    if resume and force:
        raise ConfigError("--resume keeps the campaign and --force discards it: pass one")
    if cluster is not None:
        executor.check_address(cluster)
    run = runio.existing_run(run).resolve()
    dig = digest(run)
    walker = validate.walkable(run)
    config, gait = walker.config, walker.gait
    settings = config.stress
    axes = stress_axes.searched(settings, axes)
    mu0, dt = config.problem.mu, config.simulation.timestep
    required = stress_axes.requirements(require, mu0, dt, axes)
    plots.pyplot()  # a missing matplotlib is bad input, before any walk
    folder = prepare(run, resume, force)
    coarse = settings.quick_coarser if quick else 1.0
    seeds = samples(settings, seed, quick)
    searches = {(name, verdict): _Search(axis, axis.resolution * coarse if not axis.whole
                                         else max(1.0, round(axis.resolution * coarse / 2)),
                                         min(axis.top, mu0 - 0.05) if name == "mu" else axis.top,
                                         settings.probes)
                for name, axis in axes.items() for verdict in VERDICTS}
    outcomes: dict[Case, Outcome] = {}
    confirmed: dict[tuple[str, str], tuple[float, int]] = {}  # (axis, verdict): (a, steps)
    unconfirmed: dict[tuple[str, str], set] = {}  # (axis, verdict): the a not held walked longer
    start = time.monotonic()
    with executor.Campaign(folder, walk_cases, workers=workers, cluster=cluster, resume=True,
                           progress="stress", chunk=64, shared={dig: walker}) as camp:
        nominal = Case(str(run), dig, "", 0.0)
        while True:
            probes = dict.fromkeys((n, a) for (n, _), s in searches.items() for a in s.probes())
            todo = {(n, a): magnitude_cases(n, a, str(run), dig, mu0, dt, seeds)
                    for n, a in probes}
            if not todo:
                longer = _unconfirmed(searches, confirmed, outcomes, str(run), dig, mu0, dt,
                                      seeds, settings.confirm_factor)
                if not longer:
                    break
                for c, o in zip(cases := [c for cs in longer.values() for c in cs],
                                camp.run(cases)):
                    outcomes[c] = o
                for (n, verdict, a), cs in longer.items():
                    if passes(n, [outcomes[c] for c in cs], verdict, seeds.share):
                        confirmed[n, verdict] = (a, cs[0].steps)
                    else:  # not held walked longer: a failure, and the search goes on below it
                        for v in VERDICTS[VERDICTS.index(verdict):]:
                            searches[n, v].results[a] = False
                            unconfirmed.setdefault((n, v), set()).add(a)
                continue
            cases = [nominal] + [c for cs in todo.values() for c in cs]
            for c, o in zip(cases, camp.run(cases)):
                outcomes[c] = o
            for (n, a), cs in todo.items():
                for verdict in VERDICTS:  # both searches learn from every case
                    searches[n, verdict].results[a] = passes(
                        n, [outcomes[c] for c in cs], verdict, seeds.share)
        where = camp.where()
    if digest(run) != dig:  # the gait walked is not the one the files now hold
        raise _changed(run)
    failures = {}  # each axis's first case that did not survive at its failed magnitude (of
    #                its search's walks, else of the longer walks that did not confirm it)
    for name in axes:
        hi = searches[name, "survived"].bounds()[1]
        if hi is not None:
            failures[name] = min((c for c in outcomes if c.axis == name and c.magnitude == hi
                                  and not outcomes[c].survived),
                                 key=lambda c: (c.steps is not None, c.steps or 0))
    data = _summary(config, axes, searches, outcomes, nominal, seeds, seed, quick, mu0, dt,
                    failures, confirmed, unconfirmed, walker.model.total_mass)
    data["executor"] = where
    if required:
        data["required"] = {k: AXES[k.partition(":")[0]].value(k.partition(":")[0], a, mu0, dt)
                            for k, a in required.items()}
        data["shortfalls"] = stress_axes.shortfalls(data, required, mu0, dt)

    stress_out.write(folder, config, walker.model, gait, data, failures)
    return {**data, "wall_time": time.monotonic() - start}


def _summary(config, axes, searches, outcomes, nominal, seeds, seed, quick, mu0, dt,
             failures, confirmed, unconfirmed, mass) -> dict:
    out = {}
    for name, axis in axes.items():
        (lo, hi), (r_lo, r_hi) = (searches[name, v].bounds() for v in VERDICTS)
        tried = searches[name, "survived"].results
        regulated = searches[name, "regulated"].results

        def value(a):
            return None if a is None else axis.value(name, a, mu0, dt)

        def cases(a):
            return magnitude_cases(name, a, nominal.run, nominal.digest, mu0, dt, seeds)

        def cost(a):
            return worst_cost([outcomes[c] for c in cases(a)])

        entry = {"flag": axis.flag, "unit": axis.unit,
                 "survived": value(lo), "failed": value(hi),
                 "regulated": value(r_lo), "not_regulated": value(r_hi),
                 "survived_cost": None if lo is None else cost(lo),
                 "monotonic": {v: monotonic(searches[name, v].results) and monotonic(
                     {a: passes(name, [outcomes[c] for c in cases(a)], v, seeds.share)
                      for a in tried}) for v in VERDICTS},  # after the longer walks, and before
                 "not_held_longer": {v: [value(a) for a in sorted(unconfirmed.get((name, v), ()))]
                                     for v in VERDICTS},
                 "confirmed_steps": {v: confirmed[name, v][1] if (name, v) in confirmed else None
                                     for v in VERDICTS},
                 "cases": sum(len(cases(a)) for a in tried if a),
                 "walked_steps": max(outcomes[c].steps for a in tried for c in cases(a)),
                 "probes": [[value(a), ok, regulated[a]] for a, ok in sorted(tried.items())],
                 "costs": [{"value": value(a), **cost(a)} for a in sorted(tried)]}
        if name.startswith("push"):  # the impulse in the walker's own unit, m √(g L)
            robot = config.robot
            unit = mass * math.sqrt(robot.gravity * (robot.tibia.length + robot.femur.length))
            entry["normalised"] = {"unit": f"m √(g L) = {unit:.4g} N·s (L the leg)",
                                   **{v: None if entry[v] is None else entry[v] / unit
                                      for v in ("survived", "failed")}}
        if name in ("basin", *SEEDED):
            entry["samples"] = len(cases(axis.first))
            if name in failures:
                entry["failed_seed"] = getattr(failures[name].disturbance, f"{name}_seed")
        if name in SEEDED:
            entry["share"] = seeds.share
            entry["fractions"] = [  # value, share survived, share regulated, first passage
                [value(a), *(float(np.mean([getattr(outcomes[c], v) for c in cases(a)]))
                             for v in VERDICTS), first_passage([outcomes[c] for c in cases(a)])]
                for a in sorted(tried) if a]
        out[name] = entry
    nom = outcomes[nominal]
    sim = config.simulation
    return {"run": nominal.run, "seed": seed, "quick": quick, "steps": sim.steps,
            "criterion": {"survival_error": sim.survival_error,
                          "max_friction_ratio": sim.max_friction_ratio, "max_slip": sim.max_slip,
                          "settle_tolerance": config.stress.settle_tolerance,
                          "recovery_steps": config.stress.recovery_steps,
                          "confirm_factor": config.stress.confirm_factor,
                          "exempt": {"push, step": disturb.DISTURBED_STEP,
                                     "basin": disturb.START_STEP,
                                     "rough": f"{disturb.DISTURBED_STEP}–{seeds.rough_steps}"},
                          "share": seeds.share},
            "search": runio.plain(dataclasses.asdict(config.stress)),
            "undisturbed_passes": nom.regulated,
            "cases": len(outcomes),
            "axes": out}
