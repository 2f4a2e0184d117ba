"""`mjgait simulate`: a run folder's gait walked in MuJoCo, its cycle analysed, everything written.

Writes walker.xml (the exact MJCF), sim.npz (every logged sample and each heel strike), sim.yaml
(per-step and overall metrics, the verdict, and the Poincaré eigenvalues beside MuJoCo's decay),
sim.rrd (rerun), and adds `stability` to gait.yaml. An unperturbed run is accompanied by a
perturbed one (simulation.perturb) whose decay rate is compared with max |λ|. A disturbed walk
(disturb.py) runs on the campaign's engine (batch.py), so its verdict is `mjgait stress`'s on that
case bit for bit (simulate.simulate is that engine's reference, tests/test_batch.py), and has no
companion: its verdict is the survival criterion.
"""

from __future__ import annotations

import sys
from pathlib import Path

from mjgait import config as cfg
from mjgait.sim import control, disturb, metrics, stability
from mjgait.io import rrlog
from mjgait import runio
from mjgait.design import gait as gt
from mjgait.physics import model as md
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

AGREEMENT = 1.25  # decay rate and max |λ| agree within this factor


def load_run(folder: Path) -> tuple[cfg.Config, Gait, dict]:
    """gait.load_run, and a gait the controller can follow (its phase advancing)."""
    config, gait, record = gt.load_run(folder)
    try:
        control.reference(md.build(config.robot), gait, config.simulation.clock)
    except ValueError as err:
        raise runio.RunError(f"{folder / runio.GAIT_NPZ}: {err}") from None
    return config, gait, record


def analyse(config: cfg.Config, gait: Gait, clock: str) -> stability.Stability:
    """Eigenvalues of the analytic closed loop's Poincaré map at the gait's fixed point."""
    model = md.build(config.robot)
    ctl = control.controller(model, gait, sm.gains(config), clock)
    try:
        return stability.analyse(model, ctl, metrics.fixed_point(model, gait), gait.T,
                                 config.simulation.min_hip_height)
    except RuntimeError as err:  # the config's controller cannot walk this gait even on the model
        raise runio.RunError(f"the {clock}-clock closed loop of this run's config and gait: "
                             f"{err}") from None


def comparison(analysis: stability.Stability, decay: float | None) -> dict:
    """Poincaré max |λ| beside MuJoCo's per-step decay of the error; they agree when their ratio
    is within AGREEMENT (MuJoCo's soft impact is not the rigid map)."""
    ratio = None if decay is None else decay / analysis.max_abs
    return {"max_abs_eigenvalue": analysis.max_abs,
            "eigenvalue_abs": [float(abs(e)) for e in analysis.eigenvalues],
            "mujoco_decay_rate": decay,
            "ratio": ratio,
            "agreement_factor": AGREEMENT,
            "agree": None if ratio is None else bool(1 / AGREEMENT <= ratio <= AGREEMENT)}


def _walk(config, gait, steps, perturb, clock, dist: disturb.Disturbance) -> sm.SimResult:
    """The plain loop, or for a disturbance the campaign's engine."""
    if not dist.active:
        return sm.simulate(config, gait, steps=steps, perturb=perturb, clock=clock)
    from mjgait.sim import batch

    print(f"disturbed walk: {dist.as_dict()}", file=sys.stderr)
    return batch.walk(config, gait, [batch.Walk(dist, perturb)], steps=steps, clock=clock)[0]


def simulate_run(folder: Path, steps: int | None = None, perturb: float | None = 0.0,
                 clock: str | None = None, force: bool = False,
                 disturbance: disturb.Disturbance | None = None) -> dict:
    """Simulate the run in `folder` (perturb None: the config's); what sim.yaml holds."""
    config, gait, record = load_run(folder)
    dist = disturbance or disturb.NONE
    dist.check(config)
    if (folder / runio.SIM_YAML).exists() and not force:
        raise runio.RunError(f"{folder} was simulated already; pass --force to simulate again")
    clock = clock or config.simulation.clock
    perturb = config.simulation.perturb if perturb is None else perturb
    result = _walk(config, gait, steps, perturb, clock, dist)
    companion = None
    if perturb == 0 and not dist.active:
        print(f"perturbed companion run (+{config.simulation.perturb:.0%} joint rates)",
              file=sys.stderr)
        companion = sm.simulate(config, gait, steps=steps, perturb=config.simulation.perturb,
                                clock=clock)
    print("Poincaré map of the analytic closed loop …", file=sys.stderr, flush=True)
    analysis = analyse(config, gait, clock)
    decay = (companion or result).summary["decay_rate"]
    source = (f"the perturbed companion run (+{config.simulation.perturb:.0%} joint rates)"
              if companion else "this run")
    out = {"summary": result.summary, "steps": list(result.steps),
           "stability": {**comparison(analysis, decay), "decay_measured_in": source}}
    if companion is not None:
        out["perturbed"] = {"summary": companion.summary,
                            "step_error": [s["step_error"] for s in companion.steps]}
    runio.write_text(folder / runio.WALKER_XML, result.xml)
    runio.write_npz(folder / runio.SIM_NPZ, **{k: getattr(result, k) for k in sm.NPZ_FIELDS})
    runio.write_yaml(folder / runio.SIM_YAML, out)
    runio.write_yaml(folder / runio.GAIT_YAML,
                     {**record, "stability": {"clock": clock, **analysis.as_dict()}})
    rrlog.write_rrd(folder / runio.SIM_RRD, md.build(config.robot), gait, result)
    return out


def _figure(value, fmt: str = "10.4g") -> str:
    return "n/a".rjust(10) if value is None else format(value, fmt)


def print_summary(s: dict, stab: dict, folder: Path) -> None:
    how = (f"walked {s['steps']} steps" if s["verdict"] == "walked"
           else f"fell in step {s['fall_step']} ({s['reason']})")
    print(f"MuJoCo: {how}, {s['clock']} clock, perturb {s['perturb']:+.0%}")
    for name, c in s["checks"].items():
        flag = {True: "ok", False: "!!", None: "--"}[c["ok"]]
        print(f"  {flag} {name:24s} {_figure(c['value'])}  (limit {c['limit']:g})")
    if "survival" in s:
        v = s["survival"]
        print(f"  survival (disturbance {', '.join(f'{k} {x}' for k, x in s['disturbance'].items() if x != disturb.NONE.as_dict()[k])}; "
              f"exempt steps {v['exempt_steps'] or 'none'}):")
        for name, c in v["checks"].items():
            flag = {True: "ok", False: "!!", None: "--"}[c["ok"]]
            print(f"  {flag} {name:24s} {_figure(c['value'])}  (limit {c['limit']:g})")
    if s["steps"]:
        print(f"  step length {s['length_mean']:.4f} m, duration {s['duration_mean']:.4f} s, "
              f"speed {s['speed']:.3f} m/s, clearance min {s['clearance_min'] * 1e3:.1f} mm, "
              f"skid max {s['skid_max'] * 1e3:.3f} mm, sliding max {s['sliding_max'] * 1e3:.3f} mm")
        print(f"  peak torque {s['torque_peak']:.1f} N·m, saturations {s['saturations']}, "
              f"cost of transport {_figure(s['cot'], '.4g')}")
    decay = stab["mujoco_decay_rate"]
    print("  Poincaré |λ| = " + ", ".join(f"{e:.3g}" for e in stab["eigenvalue_abs"][:4]) + " …")
    print(f"  max |λ| = {stab['max_abs_eigenvalue']:.4f}; MuJoCo decay per step = "
          + (f"{decay:.4f} (ratio {stab['ratio']:.3f}, agree within ×{AGREEMENT}: "
             f"{stab['agree']})" if decay is not None else "not measured"))
    print(f"  verdict: {'PASSED' if s['passed'] else 'FAILED'}; written to {folder}/")
