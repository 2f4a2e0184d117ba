"""Speed changes in MuJoCo: a schedule of speeds walked through a gait library, the gait changed
at heel strikes (`mjgait simulate runs/NAME --schedule 0.6,1.0,1.4,0.8 --steps-each 8`).

Segment i walks `steps_each` steps at the scheduled speed v_i (a speed of the library). How a step
gets its gait (`mode`):
  gaits   (default) optimised transition gaits (transitions.py): each a step from one library
          gait's post-impact fixed point to another's pre-impact state, so its heel strike lands
          on the next gait's orbit. The change v_{i−1} → v_i walks the chain of them (direct, else
          through library speeds, at most two apart; each one step, else 2–3 steps solved
          jointly, multistep.py), one a step, then v_i's gait; they are solved on first use and
          cached in the library's transitions/ (run folders vU-vW/, vU-vW-Ksteps/stepk/).
          At a speed with no feasible transition gait toward v_i, a speed-up switches to v_i's
          gait there (as `direct`) and a slow-down walks one step of the library gait
          next-but-one toward v_i (as `ramp`) and goes on (chains.chain: the candidates
          solved `workers` at a time, each solve's progress on stderr;
          transition.yaml's `ramped` says where and why);
  ramp    the library's own gaits are the transition gaits: a change of more than MAX_CHANGE
          walks n − 1 evenly spaced library gaits first (n = ⌈|v_i − v_{i−1}| / MAX_CHANGE⌉), one
          a step, then v_i;
  direct  v_i's gait from the segment's first step.
At a heel strike the controller takes the new gait's virtual constraints (control.py builds them
from any gait's samples, a transition gait's too); its post-impact correction absorbs the
configuration mismatch. Without transition gaits the new gait's hybrid zero dynamics (|λ| ≈
0.6–0.75 a step) pulls the speed onto the new orbit; a transition gait starts on the old orbit and
ends on the new one.
Verdict: no fall; in each segment the speed over its steps JUDGED (Σ length / Σ duration, section to
section) within SPEED_TOLERANCE of v_i; the friction (simulation.max_friction_ratio) and slip
(simulation.max_slip) limits at every step (metrics.per_step's friction_peak: single support at
every physics step, each heel strike by its impulse), each part also reported.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from mjgait import config as cfg
from mjgait.sim import metrics
from mjgait import runio

FOLDER, TRANSITION_YAML, FIGURE = "transition", "transition.yaml", "speed.png"
JUDGED = (5, 8)  # steps of each segment (1-based, inclusive) whose mean speed is judged
SPEED_TOLERANCE = 0.03
MODES = ("gaits", "ramp", "direct", "feedback")
GAIN = 0.6  # `feedback`: gait speed offset per unit of the last step's speed error
MAX_CHANGE = 0.4  # m/s: `ramp`'s largest change of gait speed at one heel strike


def parse_schedule(text: str) -> tuple[float, ...]:
    """'0.6,1.0,1.4,0.8' → speeds [m/s], or a one-line ConfigError."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except (AttributeError, ValueError):
        values = ()
    if not values or not all(0 < v <= 10 for v in values):
        raise cfg.ConfigError(f"--schedule {text!r}: expected speeds in m/s, e.g. 0.6,1.0,1.4")
    return values


def plan(schedule: tuple[float, ...], steps_each: int, speeds: list[float],
         mode: str = "gaits", chains: dict | None = None) -> list[tuple[int, float | tuple]]:
    """(segment, gait) of every step (module docstring): a library speed, or (u, w) for the
    transition gait u → w; `speeds` the library's, `chains` {(v_{i−1}, v_i): [(u, w), …]} the
    transition gaits of each change (mode `gaits`)."""
    out = []
    for i, v in enumerate(schedule):
        walked = [v] * steps_each
        if mode == "gaits" and i:
            walked = (list(chains[schedule[i - 1], v]) + walked)[:steps_each]
        if mode == "ramp" and i:
            u = schedule[i - 1]
            n = math.ceil(abs(v - u) / MAX_CHANGE - 1e-9)
            via = [min(speeds, key=lambda w: abs(w - (u + k * (v - u) / n))) for k in range(1, n)]
            walked = (via + walked)[:steps_each]
        out += [(i, w) for w in walked]
    return out


class Chooser:
    """The gait of each step (module docstring): from the plan, or in `feedback` mode the
    library gait nearest v_i + GAIN·(v_i − v_last), v_last = L/(duration of the last step)."""

    def __init__(self, schedule, steps_each, speeds, mode, gaits, step_length, chains=None):
        self.schedule, self.steps_each, self.speeds, self.mode = schedule, steps_each, speeds, mode
        self.gaits, self.L = gaits, step_length
        self.fixed = plan(schedule, steps_each, speeds, "direct" if mode == "feedback" else mode,
                          chains)
        self.walked, self.times = [], [0.0]

    def __call__(self, k: int, t: float):
        k = min(k, len(self.fixed))
        if k > len(self.walked):
            if k > 1:
                self.times.append(t)
            segment, v = self.fixed[k - 1]
            if self.mode == "feedback" and len(self.times) >= 2:
                last = self.L / max(self.times[-1] - self.times[-2], 1e-9)
                v = min(self.speeds, key=lambda w: abs(w - (v + GAIN * (v - last))))
            self.walked.append((segment, v))
        return self.gaits[self.walked[k - 1][1]]


def judge(steps: list[dict], schedule: tuple[float, ...], steps_each: int, sim) -> dict:
    """The verdict of the module docstring from the walk's per-step figures (metrics.per_step)."""
    segments = []
    for i, v in enumerate(schedule):
        judged = [s for s in steps if s["segment"] == i and
                  JUDGED[0] <= s["segment_step"] <= JUDGED[1]]
        complete = len(judged) == JUDGED[1] - JUDGED[0] + 1
        speed = (sum(s["length"] for s in judged) / sum(s["duration"] for s in judged)
                 if complete else None)
        error = None if speed is None else speed / v - 1.0
        segments.append({"scheduled": v, "speed": speed, "error": error,
                         "ok": error is not None and abs(error) <= SPEED_TOLERANCE})
    friction, slip = metrics.worst(steps, "friction_peak"), metrics.worst(steps, "slip")
    walked = len(steps) == len(schedule) * steps_each
    checks = {"walked": walked, "speeds": all(s["ok"] for s in segments),  # n/a fails here
              "friction_of_mu": metrics.check(friction, sim.max_friction_ratio)["ok"] is True,
              "slip_per_step": metrics.check(slip, sim.max_slip)["ok"] is True}
    single = metrics.worst(steps, "friction_single_support")
    strike = metrics.worst(steps, "friction_strike_impulse")
    return {"passed": all(checks.values()), "checks": checks, "segments": segments,
            "friction_peak_of_mu": friction, "friction_limit": sim.max_friction_ratio,
            "friction_single_support_of_mu": single, "friction_strike_impulse_of_mu": strike,
            "slip_max": slip, "slip_limit": sim.max_slip, "speed_tolerance": SPEED_TOLERANCE,
            "judged_steps": list(JUDGED)}


def _gaits(folder: Path, speeds_needed: set[float]):
    """(config, its model, {speed: Gait}, the good speeds, {speed: library.yaml row}) of the
    library's gaits at the needed speeds."""
    from mjgait.campaigns import library
    from mjgait.sim import validate

    record = library.read(folder)
    rows = {round(r["speed"], 6): r for r in record["gaits"]}
    known = ", ".join(f"{v:g}" for v in sorted(rows))
    gaits, config, model = {}, None, None
    for v in sorted(speeds_needed):
        row = rows.get(round(v, 6))
        if row is None:
            raise cfg.ConfigError(f"--schedule: {v:g} m/s is not a speed of the library "
                                  f"{str(folder)!r} (speeds: {known})")
        if row.get("error") or not (folder / row["folder"] / runio.GAIT_NPZ).is_file():
            raise runio.RunError(f"{folder / row['folder']}: the library's {v:g} m/s gait "
                                 f"failed ({row.get('error') or 'no gait.npz'})")
        run = validate.walkable(folder / row["folder"])
        config, model, gaits[v] = run.config, run.model, run.gait
    good = {v: r for v, r in rows.items() if not r.get("error")}
    return config, model, gaits, sorted(good), good


def _is_speed(key) -> bool:
    """A plan entry that is a library gait (a speed), not a transition gait."""
    return isinstance(key, (int, float))


def _label(key) -> str:
    """A plan entry's gait by its folder name: v1.00, or v0.60-v0.80 for a transition gait."""
    from mjgait.campaigns import library, transitions

    return library.folder_name(key) if _is_speed(key) else transitions.label(key)


def run(folder: str | Path, schedule: tuple[float, ...] | str, steps_each: int = 8,
        mode: str = "gaits", force: bool = False, progress: bool = True,
        workers: int | None = None, cluster: str | None = None) -> dict:
    """Walk `schedule` through the library in `folder`; write folder/transition/ (sim.npz,
    walker.xml, sim.rrd with the schedule's timeline, transition.yaml, speed.png) and, in mode
    `gaits`, the transition gaits it lacks into folder/transitions/, solved on `workers` local
    processes (default all cores; 1: here) or the Dask scheduler `cluster` (chains.chain).
    Returns what transition.yaml holds."""
    from mjgait.io import plots, rrlog
    from mjgait.sim import simulate as sm
    from mjgait.campaigns import chains as ch
    from mjgait.campaigns import executor

    schedule = parse_schedule(schedule) if isinstance(schedule, str) else tuple(schedule)
    if type(steps_each) is not int or steps_each < JUDGED[1]:
        raise cfg.ConfigError(f"--steps-each {steps_each!r}: must be a whole number ≥ "
                              f"{JUDGED[1]} (the verdict judges steps {JUDGED[0]}–{JUDGED[1]})")
    if mode not in MODES:
        raise cfg.ConfigError(f"mode {mode!r}: must be one of {list(MODES)}")
    executor.check_workers(workers)
    if cluster is not None:
        executor.check_address(cluster)
    folder = Path(folder)
    out = folder / FOLDER
    config, model, gaits, speeds, rows = _gaits(folder, set(schedule))
    if out.exists() and not force:
        raise runio.RunError(f"{out} exists; pass --force to walk the schedule again")
    plt = plots.pyplot()
    chains, ramps = {}, []
    if mode == "gaits":
        for u, v in zip(schedule, schedule[1:]):
            if (u, v) not in chains:
                chains[u, v], why = ch.chain(folder, u, v, rows, config.transitions,
                                             progress, workers, cluster)
                ramps += [{"from": u, "to": v, "why": w} for w in why]
    solved = {t.key: t for chain in chains.values() for t in chain if not _is_speed(t)}
    chains = {key: [t if _is_speed(t) else t.key for t in chain]
              for key, chain in chains.items()}
    steps_plan = plan(schedule, steps_each, speeds, mode, chains)
    needed = set(schedule) | (set(speeds) if mode == "feedback" else
                              {u for _, u in steps_plan if _is_speed(u)})
    _, _, more, _, _ = _gaits(folder, needed - set(gaits))
    gaits.update(more)
    gaits.update({key: t.gait for key, t in solved.items()})
    chooser = Chooser(schedule, steps_each, speeds, mode, gaits, config.problem.step_length,
                      chains)
    result = sm.walk_plan(config, chooser, len(steps_plan), progress, model)
    steps_plan = chooser.walked
    steps = []
    for s in result.steps:
        segment, key = steps_plan[s["step"] - 1]
        gait_speed = (key if _is_speed(key)
                      else round(config.problem.step_length / gaits[key].T, 6))
        steps.append({**s, "segment": segment, "segment_step": s["step"] - segment * steps_each,
                      "scheduled": schedule[segment], "gait_speed": gait_speed,
                      "gait": _label(key),
                      "speed": s["length"] / s["duration"],
                      "judged": JUDGED[0] <= s["step"] - segment * steps_each <= JUDGED[1]})
    verdict = judge(steps, schedule, steps_each, config.simulation)
    record = {"schedule": list(schedule), "steps_each": steps_each, "mode": mode,
              "plan": [_label(u) for _, u in steps_plan], "verdict": verdict,
              "transition_gaits": [{"from": t.u, "to": t.w, "step": list(t.step), "J": t.J,
                                    "duration": t.gait.T,
                                    "folder": str(t.folder)} for t in solved.values()],
              "ramped": ramps,
              "fell": result.summary["verdict"] == "fell", "reason": result.summary["reason"],
              "steps": steps}
    out.mkdir(exist_ok=True)
    runio.write_text(out / runio.WALKER_XML, result.xml)
    runio.write_npz(out / runio.SIM_NPZ, **{k: getattr(result, k) for k in sm.NPZ_FIELDS})
    runio.write_yaml(out / TRANSITION_YAML, record)
    rrlog.write_rrd(out / runio.SIM_RRD, model, gaits[schedule[0]], result,
                    schedule=record)
    plots.schedule_figure(plt, record, out / FIGURE)
    if progress:
        print(f"schedule walked: {'PASSED' if verdict['passed'] else 'FAILED'}", file=sys.stderr)
    return record
