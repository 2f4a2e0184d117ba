"""Transition gaits: one optimised, non-periodic step from library gait A (speed u) onto gait B (w).

The problem is the library's (same robot, `exact` zero dynamics, every inequality constraint)
with boundary `transition` (trajectory.py, constraints.py):
  q(0), q̇(0) = x_A⁺ = R Δ(q_A(T), q̇_A(T)), A's post-impact fixed point (q̇1(0) set, q̇_a(0)
               equalities),
  q(T), q̇(T) = (q_B(T), q̇_B(T)), B's pre-impact state (q1(T) and all five q̇(T) equalities),
so its heel strike maps exactly onto B's fixed point, x_B⁺ (impact.next_state), and a chain of
transitions ends on B's orbit. Its polynomials are `transitions.extra_degree` higher than the
library's (the rates fixed at both ends take two knots a joint: the same freedom of shape is left),
and its grid `transitions.grid_refine` times finer (config.Transitions; on the library's grid,
1.4 → 1.3 m/s met every limit at the nodes and exceeded τmax between them; 0.6 → 0.8 m/s on
`rabbit-library` is feasible only on the finer one).
Duration: T = L/((u + w)/2), else L/u, else L/w: the first that is feasible. T is not free in the
polynomials (the knots are in s = t/T); we measured that L/mean(u, w) alone leaves 1.0 → 1.1 m/s
infeasible on `rabbit-free` while A's own T solves it (the passive ankle starts at A's q̇1(0)).
Solve: level 2 alone (optimise.refine, exact Jacobians) by homotopy in the end state: A's own knots
solve the problem whose end is A's end and whose T is A's; the end (q, q̇) and T move linearly to
B's and the chosen T in `transitions.homotopy` steps, each solved from the last (the
interpolated end configuration put back on the floor by boundary.place: `homotopy`). From A's or
B's knots directly, SLSQP stalls infeasible for most pairs (measured). Feasible means every
constraint met on the dense gait (solution.check) and a phase θ that increases through the step
(control.reference).
Chains (`chain`): a speed change walks transitions through library speeds, each to the target or
to a library speed at most two away, each tried as one step and then as multistep.py's chains of
2 or 3 steps solved jointly (one step out of 1.4 m/s or into 1.3–1.4 m/s exceeds τmax or the
friction cone, measured). From a speed with none feasible, a speed-up switches to the target's
gait, whose zero dynamics converges on it (the accelerations of README's `direct` pass), and a
slow-down walks one step of the library gait next-but-one toward the target and goes on from
there (a direct switch from 1.4 to 0.8 m/s falls on `rabbit-library`; ramping to the neighbour
leaves too few steps: both measured).
Cache: LIB/transitions/vU-vW/ is a normal run folder (gait.yaml, with `transition`: from, to,
feasible, why, key, depends_on; gait.npz), infeasible pairs included; a K-step transition's steps
are vU-vW-Ksteps/step1/ … (multistep.py). A cached solve is read only if its `key` is the digest
of what it depends on now (`cache_key`: the two library gaits' files, which hold their config
with its `transitions` section, the solve's source modules, numpy's and scipy's versions);
else it is solved again and replaced.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import io
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjgait.physics import boundary as bd
from mjgait import config as cfg
from mjgait import runio

FOLDER = "transitions"
_CODE = ("boundary", "config", "constraints", "control", "gait", "impact", "model", "multistep",
         "optimise", "solution", "trajectory", "transition_gait")  # the modules a solve runs


@dataclass(frozen=True)
class Transition:
    """A solved transition u → w [m/s]: its run folder, config, gait and dense verdict."""

    u: float
    w: float
    folder: Path
    config: cfg.Config
    gait: object  # gait.Gait
    J: float
    feasible: bool
    why: str  # "" if feasible, else the unmet constraints or the phase's problem
    step: tuple[int, int] = (1, 1)  # (k, K): step k of a K-step transition (multistep.py)

    @property
    def key(self) -> tuple:
        """The plan's name of this step: (u, w), or (u, w, k, K) of a multi-step transition."""
        return (self.u, self.w) if self.step == (1, 1) else (self.u, self.w, *self.step)


def folder_name(u: float, w: float) -> str:
    from mjgait.campaigns import library

    return f"{library.folder_name(u)}-{library.folder_name(w)}"


def label(key: tuple) -> str:
    """A Transition.key's folder under transitions/: vU-vW, or vU-vW-Ksteps/stepk."""
    from mjgait.design import multistep

    return folder_name(*key) if len(key) == 2 else multistep.folder_name(*key)


def problem(config: cfg.Config, start: np.ndarray, end: np.ndarray, T: float,
            refine: int | None = None, stance_load: float = 0.0,
            friction_margin: float = 0.0) -> cfg.Config:
    """`config` (a library gait's) with the transition boundary from post-impact state `start` to
    pre-impact state `end` ((q, q̇) (10,) each) in T s, its polynomials `transitions.extra_degree`
    higher, its grid intervals `refine` (else `transitions.grid_refine`) times finer, its stages'
    SLSQP iterations at most `transitions.maxiter`, its stance load at least `stance_load` N and
    its friction margin at least `friction_margin`."""
    settings = config.transitions
    refine = settings.grid_refine if refine is None else refine
    stages = tuple(dataclasses.replace(s, maxiter=min(s.maxiter, settings.maxiter))
                   for s in config.optimiser.stages)
    opt = dataclasses.replace(config.optimiser,
                              degree=config.optimiser.degree + settings.extra_degree,
                              grid=refine * (config.optimiser.grid - 1) + 1, stages=stages)
    p = dataclasses.replace(
        config.problem, boundary="transition", speed=config.problem.step_length / T,
        stance_load_min=max(config.problem.stance_load_min, stance_load),
        friction_margin=max(config.problem.friction_margin, friction_margin),
        q_initial=tuple(map(float, start[:5])), dq_initial=tuple(map(float, start[5:])),
        q_final=tuple(map(float, end[:5])), dq_final=tuple(map(float, end[5:])))
    return dataclasses.replace(config, problem=p, optimiser=opt)


def _knots(run: Path, config: cfg.Config) -> np.ndarray:
    """The polynomial knots of a library gait's decision vector (gait.yaml), raised by
    `transitions.extra_degree` (trajectory.elevate: the same trajectories)."""
    from mjgait.design import trajectory as tj

    lay = tj.of_config(config)
    decision = runio.need(runio.read_yaml(run / runio.GAIT_YAML), "decision", run, dict)
    x = np.array([decision[name] for name in lay.names])
    raised, x = tj.elevate(lay, config.problem, x, lay.degree + config.transitions.extra_degree)
    return x[raised.knots]


def homotopy(model, L: float, origin: np.ndarray, target: np.ndarray, steps: int, solve) -> None:
    """The homotopy of the module docstring (and multistep.py's): for λ = 1/steps, …, 1 the state
    (1 − λ) origin + λ target ((q, q̇) (10,)), its configuration put back on the floor
    (boundary.place), is solved by solve(λ, state) → worst grid violation in tolerances; it stops
    at the first step not met (> 1)."""
    for lam in np.linspace(0.0, 1.0, steps + 1)[1:]:
        state = (1 - lam) * origin + lam * target
        state[:5] = bd.place(model, state[:5], L)
        if solve(lam, state) > 1.0:
            break


def _homotopy(config_a, gait_a, gait_b, x_a: np.ndarray, knots: np.ndarray, T: float, model):
    """Level 2 through `transitions.homotopy` end states from A's to B's (module docstring) →
    (config, result) of the last step solved."""
    from mjgait.design import optimise as op

    last = {"x": knots}

    def solve(lam, end):
        config = problem(config_a, x_a, end, (1 - lam) * gait_a.T + lam * T)
        with contextlib.redirect_stderr(io.StringIO()):  # one line a transition, not a solve
            result = op.refine(config, last["x"], origin=f"homotopy step {lam:.2f} from A's knots")
        last.update(x=result.x, config=config, result=result)
        return result.max_violation

    homotopy(model, config_a.problem.step_length, np.concatenate([gait_a.q[-1], gait_a.dq[-1]]),
             np.concatenate([gait_b.q[-1], gait_b.dq[-1]]), config_a.transitions.homotopy, solve)
    return last["config"], last["result"]


def cache_key(library_folder: Path, rows: dict, u: float, w: float, steps: int = 1) -> dict:
    """What the transition u → w in `steps` steps depends on ({file or part: sha256}) and its
    `key`, the sha256 of them all: the two library gaits' gait.yaml (their config, `transitions`
    section included, and decision vector) and gait.npz (the end states), the source of every
    module a solve runs (_CODE: its formulas and solver constants), numpy's and scipy's versions."""
    from mjgait.design import solution

    def sha(data: bytes) -> str:
        return hashlib.sha256(data).hexdigest()

    parts = {f"{rows[v]['folder']}/{name}": sha((library_folder / rows[v]["folder"] / name)
                                                 .read_bytes())
             for v in (u, w) for name in (runio.GAIT_YAML, runio.GAIT_NPZ)}
    here = Path(__file__).parent
    parts["code"] = sha(b"".join((here / f"{m}.py").read_bytes() for m in _CODE))
    versions = solution.versions()
    parts |= {name: versions[name] for name in ("numpy", "scipy")}
    parts["steps"] = str(steps)
    return {"key": sha(json.dumps(parts, sort_keys=True).encode()), "depends_on": parts}


def cached(out: Path, key: str) -> bool:
    """Whether `out` holds a solved transition whose key is `key` (a stale one is not read)."""
    path = out / runio.GAIT_YAML
    if not path.is_file():
        return False
    info = runio.read_yaml(path).get("transition")
    return isinstance(info, dict) and info.get("key") == key


def _verdict(model, config, result, gait) -> tuple[dict, bool, str]:
    """gait.yaml's record, and whether the transition is usable (module docstring) and why not."""
    from mjgait.sim import control
    from mjgait.design import solution

    record = solution.record(config, result, gait, model)
    unmet = [k for k, v in record["tolerances"].items() if not v["met"]]
    why = f"constraints not met on the dense gait: {', '.join(unmet)}" if unmet else ""
    try:
        control.reference(model, gait, "phase")
    except ValueError as err:
        why = why or str(err)
    return record, not why, why


def solve(library_folder: Path, u: float, w: float, rows: dict) -> Transition:
    """The transition u → w of the library (rows: {speed: library.yaml row}), read from its cache
    folder if its key is today's (`cache_key`) or solved and written there; a solve that breaks
    down (a diverged rollout) is an infeasible transition, not cached."""
    from mjgait.design import gait as gt
    from mjgait.physics import impact as im
    from mjgait.physics import model as md
    from mjgait.design import trajectory as tj

    out = library_folder / FOLDER / folder_name(u, w)
    key = cache_key(library_folder, rows, u, w)
    if cached(out, key["key"]):
        return _read(out, u, w)
    config_a, gait_a, _ = gt.load_run(library_folder / rows[u]["folder"])
    _, gait_b, _ = gt.load_run(library_folder / rows[w]["folder"])
    model = md.build(config_a.robot)
    x_a = im.next_state(model, gait_a.q[-1], gait_a.dq[-1])[0]
    knots = _knots(library_folder / rows[u]["folder"], config_a)
    L = config_a.problem.step_length
    for T in (2 * L / (u + w), L / u, L / w):
        try:
            config, result = _homotopy(config_a, gait_a, gait_b, x_a, knots, T, model)
            gait = gt.from_solution(model, tj.of_config(config), config.problem, result.x)
        except (ArithmeticError, RuntimeError, ValueError) as err:
            config, gait, ok, why = None, None, False, f"the solve broke down: {err}"
            continue
        record, ok, why = _verdict(model, config, result, gait)
        if ok:
            break
    if gait is None:
        return Transition(u, w, out, config_a, None, float("nan"), False, why)
    record["transition"] = {"from": u, "to": w, "feasible": ok, "why": why,
                            "from_folder": rows[u]["folder"], "to_folder": rows[w]["folder"],
                            **key}
    folder = runio.new_run(out, force=True)
    gait.save(folder)
    runio.write_yaml(folder / runio.GAIT_YAML, record)
    return Transition(u, w, folder, config, gait, record["J"], ok, why)


def _read(out: Path, u: float, w: float, step: tuple[int, int] = (1, 1)) -> Transition:
    from mjgait.design import gait as gt

    config, gait, record = gt.load_run(out)
    info = runio.need(record, "transition", out / runio.GAIT_YAML, dict)
    return Transition(u, w, out, config, gait, float(record["J"]), bool(info["feasible"]),
                      str(info["why"]), step)


def chain(library_folder: Path, u: float, w: float, rows: dict, settings: cfg.Transitions,
          progress: bool = True) -> tuple[list, list[str]]:
    """The steps from u to w through library speeds: at each speed the transition gait straight
    to w if feasible, else to the next-but-one library speed toward w, else to the neighbour.
    At a speed with none feasible: speeding up, the chain stops (the walk switches to w's gait,
    as transition.py's `direct`); slowing down, one step of the library gait next-but-one toward
    w (as `ramp`), and on from there (module docstring). Each hop is tried as one step, then as
    chains of `settings.steps` steps (to w) or `settings.steps_via` (to a speed on the way;
    settings: the library config's `transitions`). Returns the steps (a Transition, or a library
    speed) and why each stop or ramp step was needed."""
    from mjgait.design import multistep

    speeds = sorted(rows)
    here, target, out, ramps = speeds.index(u), speeds.index(w), [], []
    while here != target:
        way = 1 if target > here else -1
        hops = [h for h in dict.fromkeys((target, here + 2 * way, here + way))
                if 0 < (h - here) * way and (h - target) * way <= 0]
        tried = []
        for hop in hops:
            for K in (1, *(settings.steps if hop == target else settings.steps_via)):
                steps = ([solve(library_folder, speeds[here], speeds[hop], rows)] if K == 1
                         else multistep.solve(library_folder, speeds[here], speeds[hop], rows, K))
                tried.append(steps[0])
                if steps[0].feasible:
                    break
            if tried[-1].feasible:
                break
        if tried[-1].feasible:
            out += steps
            here = speeds.index(steps[0].w)
            if progress:
                for t in steps:
                    part = f" (step {t.step[0]} of {t.step[1]})" if t.step[1] > 1 else ""
                    print(f"transition gait {t.u:g} → {t.w:g} m/s{part}: J = {t.J:.1f} "
                          f"({t.folder})", file=sys.stderr, flush=True)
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
            print(ramps[-1], file=sys.stderr, flush=True)
    return out, ramps
