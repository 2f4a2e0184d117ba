"""Transition gaits of a library, solved and cached: which steps carry a speed change from library
gait A (speed u) to gait B (w), each found by design/transition.py (one step) or
design/multistep.py (K steps solved jointly), judged on its dense gait and kept in the library.

Duration of a one-step transition: T = L/((u + w)/2), else L/u, else L/w: the first that is
feasible. T is not free in the polynomials (the knots are in s = t/T); we measured that
L/mean(u, w) alone leaves 1.0 → 1.1 m/s infeasible on `rabbit-free` while A's own T solves it (the
passive ankle starts at A's q̇1(0)). Feasible means every constraint met on the dense gait
(solution.check) and a phase θ that increases through the step (control.reference). A K-step
chain's steps are each checked as a one-step transition between the chain's states (boundary
`transition`); the chain is feasible if every step is.
Which transitions a speed change walks, and the progress lines of their solves: chains.py.
Cache: LIB/transitions/vU-vW/ is a normal run folder (gait.yaml, with `transition`: from, to,
feasible, why, key, depends_on; gait.npz), infeasible pairs included; a K-step transition's steps
are vU-vW-Ksteps/step1/ …. A cached solve is read only if its `key` is the digest of what it
depends on now (`cache_key`: the two library gaits' files, which hold their config with its
`transitions` section, the solve's source modules, numpy's and scipy's versions); else it is
solved again and replaced.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjgait import config as cfg
from mjgait import runio
from mjgait.campaigns import library
from mjgait.design import gait as gt
from mjgait.design import multistep
from mjgait.design import optimise as op
from mjgait.design import solution
from mjgait.design import trajectory as tj
from mjgait.design import transition as tr
from mjgait.physics import model as md
from mjgait.sim import control

FOLDER = "transitions"
_PACKAGE = Path(__file__).parents[1]
_CODE = ("config.py", "physics/boundary.py", "physics/impact.py", "physics/model.py",
         "design/constraints.py", "design/gait.py", "design/multistep.py", "design/optimise.py",
         "design/solution.py", "design/trajectory.py", "design/transition.py", "sim/control.py",
         "campaigns/transitions.py")  # the modules a solve runs, under mjgait/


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
    """transitions/ subfolder of the one-step transition u → w: vU-vW."""
    return f"{library.folder_name(u)}-{library.folder_name(w)}"


def label(key: tuple) -> str:
    """A Transition.key's folder under transitions/: vU-vW, or vU-vW-Ksteps/stepk."""
    return folder_name(*key) if len(key) == 2 else chain_folder_name(*key)










def cache_key(library_folder: Path, rows: dict, u: float, w: float, steps: int = 1) -> dict:
    """What the transition u → w in `steps` steps depends on ({file or part: sha256}) and its
    `key`, the sha256 of them all: the two library gaits' gait.yaml (their config, `transitions`
    section included, and decision vector) and gait.npz (the end states), the source of every
    module a solve runs (_CODE: its formulas and solver constants), numpy's and scipy's versions."""
    def sha(data: bytes) -> str:
        return hashlib.sha256(data).hexdigest()

    parts = {f"{rows[v]['folder']}/{name}": sha((library_folder / rows[v]["folder"] / name)
                                                 .read_bytes())
             for v in (u, w) for name in (runio.GAIT_YAML, runio.GAIT_NPZ)}
    parts["code"] = sha(b"".join((_PACKAGE / m).read_bytes() for m in _CODE))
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


def _outs(library_folder: Path, u: float, w: float, K: int) -> list[Path]:
    """The cache folders of the transition u → w in K steps (a folder a step)."""
    root = library_folder / FOLDER
    return ([root / folder_name(u, w)] if K == 1 else
            [root / chain_folder_name(u, w, k, K) for k in range(1, K + 1)])


def stored(library_folder: Path, u: float, w: float, rows: dict, K: int = 1) -> list | None:
    """The K steps (a Transition each) of the transition u → w read from their cache folders if
    their key is today's (`cache_key`), else None."""
    outs, key = _outs(library_folder, u, w, K), cache_key(library_folder, rows, u, w, K)["key"]
    if not all(cached(o, key) for o in outs):
        return None
    return [_read(o, u, w, (k, K)) for k, o in enumerate(outs, 1)]


def broken(library_folder: Path, u: float, w: float, K: int, config_a, why: str) -> list:
    """The K steps of the transition u → w whose solve broke down (not cached): infeasible, no
    gait, `why` the error."""
    return [Transition(u, w, o, config_a, None, float("nan"), False, why, (k, K))
            for k, o in enumerate(_outs(library_folder, u, w, K), 1)]


def _verdict(model, config, result, gait) -> tuple[dict, bool, str]:
    """gait.yaml's record, and whether the transition is usable (module docstring) and why not."""
    record = solution.record(config, result, gait, model)
    unmet = [k for k, v in record["tolerances"].items() if not v["met"]]
    why = f"constraints not met on the dense gait: {', '.join(unmet)}" if unmet else ""
    try:
        control.reference(model, gait, "phase")
    except ValueError as err:
        why = why or str(err)
    return record, not why, why


def _knots(run: Path, config: cfg.Config) -> np.ndarray:
    """A library gait's knots raised for its transitions (transition.raised_knots)."""
    decision = runio.need(runio.read_yaml(run / runio.GAIT_YAML), "decision", run, dict)
    return tr.raised_knots(config, decision)


def _ends(library_folder: Path, rows: dict, u: float, w: float):
    """(A's config, A's gait, B's gait, the model of A's robot) of the transition u → w."""
    config_a, gait_a, _ = gt.load_run(library_folder / rows[u]["folder"])
    _, gait_b, _ = gt.load_run(library_folder / rows[w]["folder"])
    return config_a, gait_a, gait_b, md.build(config_a.robot)


def solve(library_folder: Path, u: float, w: float, rows: dict, report=None) -> Transition:
    """The transition u → w of the library (rows: {speed: library.yaml row}), read from its cache
    folder if its key is today's (`cache_key`) or solved and written there; a solve that breaks
    down (a diverged rollout) is an infeasible transition, not cached. report(record): each
    homotopy step's, as transition.one_step's."""
    if (hit := stored(library_folder, u, w, rows)) is not None:
        return hit[0]
    out, key = library_folder / FOLDER / folder_name(u, w), cache_key(library_folder, rows, u, w)
    config_a, gait_a, gait_b, model = _ends(library_folder, rows, u, w)
    x_a = gait_a.fixed_point(model)
    knots = _knots(library_folder / rows[u]["folder"], config_a)
    L = config_a.problem.step_length
    for T in (2 * L / (u + w), L / u, L / w):
        try:
            config, result = tr.one_step(config_a, gait_a, gait_b, x_a, knots, T, model, report)
            gait = gt.from_solution(model, tj.of_config(config), config.problem, result.x)
        except (ArithmeticError, RuntimeError, ValueError) as err:
            config, gait, ok, why = None, None, False, f"the solve broke down: {err}"
            continue
        record, ok, why = _verdict(model, config, result, gait)
        if ok:
            break
    if gait is None:
        return broken(library_folder, u, w, 1, config_a, why)[0]
    record["transition"] = {"from": u, "to": w, "feasible": ok, "why": why,
                            "from_folder": rows[u]["folder"], "to_folder": rows[w]["folder"],
                            **key}
    folder = runio.new_run(out, force=True)
    gait.save(folder)
    runio.write_yaml(folder / runio.GAIT_YAML, record)
    return Transition(u, w, folder, config, gait, record["J"], ok, why)


def _read(out: Path, u: float, w: float, step: tuple[int, int] = (1, 1)) -> Transition:
    """A cached transition step's Transition."""
    config, gait, record = gt.load_run(out)
    info = runio.need(record, "transition", out / runio.GAIT_YAML, dict)
    return Transition(u, w, out, config, gait, float(record["J"]), bool(info["feasible"]),
                      str(info["why"]), step)


def chain_folder_name(u: float, w: float, k: int, K: int) -> str:
    """transitions/ subfolder of step k (1-based) of the K-step transition u → w."""
    return f"{folder_name(u, w)}-{K}steps/step{k}"


def solve_chain(library_folder: Path, u: float, w: float, rows: dict, K: int,
                report=None) -> list:
    """The K steps (a Transition each) of the K-step transition u → w of the library
    (multistep.py), read from their cache folders if their key is today's (`cache_key`)
    or solved and written there; feasible only if every step is (each Transition's `feasible` is
    the chain's, its `why` names the failing steps). report(record): each homotopy step's, as
    multistep.homotopy's."""
    if (hit := stored(library_folder, u, w, rows, K)) is not None:
        return hit
    outs, key = _outs(library_folder, u, w, K), cache_key(library_folder, rows, u, w, K)
    config_a, gait_a, gait_b, model = _ends(library_folder, rows, u, w)
    x_a = gait_a.fixed_point(model)
    Ts = multistep.durations(config_a.problem.step_length, u, w, K)
    settings = config_a.transitions
    raised = tr.problem(config_a, x_a, np.concatenate([gait_b.q[-1], gait_b.dq[-1]]), Ts[0],
                        settings.chain_grid_refine, settings.stance_load)
    t0, fates = time.perf_counter(), []
    try:
        for origin in ((0, 1) if u > w else (1, 0)):  # the faster gait first
            speed = (u, w)[origin]
            knots = _knots(library_folder / rows[speed]["folder"], config_a)
            obj, x, tried = multistep.homotopy(raised, (gait_a, gait_b), knots, Ts, model, origin,
                                               report)
            fates += tried
            if tried[-1]["homotopy"] == 1.0 and tried[-1]["violation"] <= 1.0:
                break
        steps = obj.steps(x)
    except (ArithmeticError, RuntimeError, ValueError, np.linalg.LinAlgError) as err:
        return broken(library_folder, u, w, K, config_a, f"the solve broke down: {err}")
    wall = time.perf_counter() - t0
    parts = [_check(model, config_a, obj, x, k, m, ev, fates, wall)
             for k, (m, ev) in enumerate(steps)]
    whys = [f"step {k + 1}: {why}" for k, (*_, why) in enumerate(parts) if why]
    ok, why = all(p[3] for p in parts), "; ".join(whys)
    out = []
    for k, (o, (config, gait, record, _, _)) in enumerate(zip(outs, parts), 1):
        record["transition"] = {"from": u, "to": w, "feasible": ok, "why": why,
                                "step": k, "steps": K,
                                "from_folder": rows[u]["folder"], "to_folder": rows[w]["folder"],
                                **key}
        folder = runio.new_run(o, force=True)
        gait.save(folder)
        runio.write_yaml(folder / runio.GAIT_YAML, record)
        out.append(Transition(u, w, folder, config, gait, record["J"], ok, why, (k, K)))
    return out


def _check(model, config_a, obj: multistep.Objective, x, k: int, m, ev, fates: list, wall: float):
    """Step k of the solved chain as a one-step transition between its states (module
    docstring): (config, dense gait, gait.yaml record, usable, why not)."""
    start, end = np.concatenate([m.q[0], m.dq[0]]), np.concatenate([m.q_end, m.dq[-1]])
    settings = config_a.transitions
    config = tr.problem(config_a, start, end, obj.problems[k].T, settings.chain_grid_refine,
                        settings.stance_load, obj.problems[k].friction_margin)
    knots = obj.step(x, k)[obj.layout.knots]
    gait = gt.from_solution(model, tj.of_config(config), config.problem, knots)
    last = fates[-1]
    met = last["homotopy"] == 1.0 and last["violation"] <= 1.0
    stage = op.StageRecord(method=op.local_stage(config).method, nfev=0,
                           nit=sum(f["iterations"] for f in fates), J=float(ev.J),
                           max_violation=last["violation"], success=met,
                           message=last["message"], wall_time=wall,
                           contribution={"chain": f"step {k + 1} of {len(obj.problems)}, "
                                                  "solved jointly", "homotopy": fates})
    result = op.OptimiseResult(x=knots, J=float(ev.J), max_violation=last["violation"],
                               stages=(stage,), wall_time=wall)
    record, ok, why = _verdict(model, config, result, gait)
    if not met:
        ok, why = False, why or (f"homotopy stopped at {last['homotopy']:.2f}, worst violation "
                                 f"{last['violation']:.3g} tolerances")
    return config, gait, record, ok, why
