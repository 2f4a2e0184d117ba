"""Which transitions a library's speed change walks (`chain`), each solved and cached by
transitions.py, the candidates of a speed solved in parallel on executor.py, and their progress.

A speed change walks transitions through library speeds, each to the target or to a library speed
at most two away, each tried as one step and then as chains of `transitions.steps` (3, 2) steps
for a hop straight to the target, the longer first, the change spread thinnest (measured on
rolling feet: 1.0 → 1.4 m/s in 2 steps on `rabbit-free` asks 0.8 μ at 162 N just after its first
heel strike and slides in MuJoCo; where the 3-step chain is feasible the schedule passed;
docs/library.md has the latest walk), and `transitions.steps_via` (2, 3) for a hop to a speed on
the way, the shorter first, so that two hops (rabbit-library's 1.4 → 1.2 → 0.8 m/s: 3 + 3) still
leave steps 5–8 on the target's orbit (measured: 3 + 3 left 0.8 m/s +7.7 %). One step out of
1.4 m/s or into 1.3–1.4 m/s exceeds τmax or the friction cone (measured). From a speed with none
feasible, a speed-up switches to the target's gait, whose zero dynamics converges on it
(schedule.py's `direct` passes), and a slow-down walks one step of the library gait next-but-one
toward the target and goes on from there (a direct switch from 1.4 to 0.8 m/s falls on
`rabbit-library`; ramping to the neighbour leaves too few steps: both measured).
Parallel: the candidates of a speed, in the order above, are solved `workers` at a time (a batch,
each a `Candidate` case of executor.run's function `attempt`, which writes transitions.py's
cache); the first feasible candidate of a batch, in that order, is taken, the one the sequential
search (workers = 1: here, one at a time) would take, so results are the same; the rest of its
batch is solved for nothing (and cached). The executor's own case files are scratch: the cache
is transitions/.
Progress (stderr): a line per speed (its candidates), per candidate as it starts, per homotopy
step (J, worst violation, s) and its outcome (feasible or why not, J, s); on a Dask cluster the
workers' lines go to their logs and a line per batch to this process's stderr.
"""

from __future__ import annotations

import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from mjgait import config as cfg
from mjgait.campaigns import executor
from mjgait.campaigns import transitions
from mjgait.design import gait as gt


@dataclass(frozen=True)
class Candidate:
    """One solve a chain tries: the transition u → w [m/s] in `steps` steps of the library in
    `folder` (its gaits' run folders `from_folder`, `to_folder`), named `label` in progress lines
    (None: silent) with `homotopy` steps a solve."""

    folder: str
    u: float
    w: float
    steps: int
    from_folder: str
    to_folder: str
    label: str | None
    homotopy: int


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _rows(case: Candidate) -> dict:
    """The library.yaml rows a solve reads ({speed: {folder}}) of the candidate's two gaits."""
    return {case.u: {"folder": case.from_folder}, case.w: {"folder": case.to_folder}}


def _homotopy_line(case: Candidate, record: dict) -> str:
    """A homotopy step's progress line (transition.one_step's or multistep.homotopy's record)."""
    where = f"T = {record['T']:.3f} s" if "T" in record else f"from {record['from']}'s gait"
    step = round(record["homotopy"] * case.homotopy, 3)  # a halved step's is a fraction: 2.5/4
    return (f"{case.label}: homotopy step {step:g}/"
            f"{case.homotopy} ({where}): J = {record['J']:.1f}, worst violation "
            f"{record['violation']:.3g} tolerances, {record['wall_time']:.1f} s")


def _solve(case: Candidate) -> list:
    """The candidate's steps (a Transition each), solved or read from the cache by
    transitions.solve / solve_chain, its progress on stderr if it has a label."""
    library_folder, rows, reported = Path(case.folder), _rows(case), []

    def report(record):
        reported.append(record)
        _say(_homotopy_line(case, record))

    hook = None if case.label is None else report
    if case.label is not None:
        _say(f"{case.label}: solving")
    t0 = time.perf_counter()
    steps = ([transitions.solve(library_folder, case.u, case.w, rows, hook)] if case.steps == 1
             else transitions.solve_chain(library_folder, case.u, case.w, rows, case.steps, hook))
    if case.label is not None:
        t, J = steps[0], sum(s.J for s in steps)
        took = ("read from the cache" if not reported and t.gait is not None
                else f"{time.perf_counter() - t0:.1f} s")
        _say(f"{case.label}: {'feasible' if t.feasible else 'infeasible'}, J = {J:.1f}, {took}"
             + ("" if t.feasible else f": {t.why}"))
    return steps


def attempt(case: Candidate) -> dict:
    """executor.run's function: the candidate solved (`_solve`, written to transitions.py's cache)
    → {feasible, why}."""
    t = _solve(case)[0]
    return {"feasible": t.feasible, "why": t.why}


def _read_back(case: Candidate, outcome: dict) -> list:
    """A candidate solved by `attempt` elsewhere: its steps from the cache, or, a solve that
    broke down (not cached), infeasible with the outcome's why."""
    library_folder = Path(case.folder)
    steps = transitions.stored(library_folder, case.u, case.w, _rows(case), case.steps)
    if steps is not None:
        return steps
    config_a = gt.load_run(library_folder / case.from_folder)[0]
    return transitions.broken(library_folder, case.u, case.w, case.steps, config_a,
                              outcome["why"])


def _first_feasible(cases: list, size: int, campaign: executor.Campaign,
                    name: str | None) -> list:
    """The candidates' steps, in order, up to the first feasible one: solved `size` at a time on
    `campaign` (size 1: here, one at a time; module docstring), a line a batch named `name`
    (None: silent)."""
    out = []
    for b in range(0, len(cases), size):
        batch = cases[b:b + size]
        if size == 1:
            solved = [_solve(batch[0])]
        else:
            t0 = time.perf_counter()
            solved = [_read_back(c, o) for c, o in zip(batch, campaign.run(batch))]
            feasible = [b + i + 1 for i, s in enumerate(solved) if s[0].feasible]
            if name is not None:
                _say(f"{name}: candidates {b + 1}–{b + len(batch)} of {len(cases)} solved in "
                     f"{time.perf_counter() - t0:.1f} s: "
                     + (f"candidate {feasible[0]} taken" if feasible else "none feasible"))
        for steps in solved:
            out.append(steps)
            if steps[0].feasible:
                return out
    return out


def _label(name: str, i: int, n: int, w: float, hop: float, K: int) -> str:
    """A candidate's progress label: the change, i of n, its steps and the speed it hops to."""
    steps = "one step" if K == 1 else f"{K} steps"
    return f"{name}, candidate {i}/{n}: {steps}" + ("" if hop == w else f" via {hop:g} m/s")


def chain(library_folder: Path, u: float, w: float, rows: dict, settings: cfg.Transitions,
          progress: bool = True, workers: int | None = None,
          cluster: str | None = None) -> tuple[list, list[str]]:
    """The steps from u to w through library speeds: at each speed the transition gait straight
    to w if feasible, else to the next-but-one library speed toward w, else to the neighbour.
    At a speed with none feasible: speeding up, the chain stops (the walk switches to w's gait,
    as schedule.py's `direct`); slowing down, one step of the library gait next-but-one toward
    w (as `ramp`), and on from there (module docstring). Each hop is tried as one step, then as
    chains of `settings.steps` steps (to w) or `settings.steps_via` (to a speed on the way;
    settings: the library config's `transitions`), the first feasible in that order taken; they
    are solved `workers` at a time (default all cores; 1: here) on this machine or the Dask
    scheduler `cluster` (module docstring). Returns the steps (a Transition, or a library
    speed) and why each stop or ramp step was needed."""
    speeds = sorted(rows)
    here, target, out, ramps = speeds.index(u), speeds.index(w), [], []
    size = workers or executor.cores()
    with tempfile.TemporaryDirectory() as scratch, executor.Campaign(
            scratch, attempt, workers=workers, cluster=cluster, progress=None) as campaign:
        while here != target:
            way = 1 if target > here else -1
            hops = [h for h in dict.fromkeys((target, here + 2 * way, here + way))
                    if 0 < (h - here) * way and (h - target) * way <= 0]
            tries = [(hop, K) for hop in hops
                     for K in (1, *(settings.steps if hop == target else settings.steps_via))]
            name = f"transitions {u:g} → {w:g} m/s" + (f" from {speeds[here]:g} m/s"
                                                       if speeds[here] != u else "")
            if progress:
                _say(f"{name}: {len(tries)} candidates, the first feasible taken"
                     + (f", {size} solved at a time" if size > 1 else ""))
            cases = [Candidate(str(library_folder), speeds[here], speeds[hop], K,
                               rows[speeds[here]]["folder"], rows[speeds[hop]]["folder"],
                               _label(name, i, len(tries), w, speeds[hop], K) if progress
                               else None, settings.homotopy)
                     for i, (hop, K) in enumerate(tries, 1)]
            solved = _first_feasible(cases, size, campaign, name if progress else None)
            tried, steps = [s[0] for s in solved], solved[-1]
            if tried[-1].feasible:
                out += steps
                here = speeds.index(steps[0].w)
                if progress:
                    for t in steps:
                        part = f" (step {t.step[0]} of {t.step[1]})" if t.step[1] > 1 else ""
                        _say(f"transition gait {t.u:g} → {t.w:g} m/s{part}: J = {t.J:.1f} "
                             f"({t.folder})")
                continue
            why = "; ".join(f"{x.u:g} → {x.w:g} m/s in {x.step[1]}: {x.why}" for x in tried)
            if way > 0:
                ramps.append(f"no feasible transition gait from {speeds[here]:g} m/s: the "
                             f"{w:g} m/s gait from there ({why})")
                here = target
            else:
                here = hops[1] if len(hops) > 1 else hops[0]
                out.append(speeds[here])
                ramps.append(f"no feasible transition gait from {tried[0].u:g} m/s: one step of "
                             f"the {speeds[here]:g} m/s gait ({why})")
            if progress:
                _say(ramps[-1])
    return out, ramps
