"""Do the MuJoCo verdict's figures converge with the contact numerics?
`python benchmarks/contact_convergence.py [RUN_FOLDER] [--config NAME] [--steps N]`

Walks a gait (default: the committed reference, tests/baseline, under the built-in `rabbit`
config) with the numerics changed from the config's, one row at a time:
  rigid path   timestep 1, 0.5, 0.25, 0.125, 0.0625 ms with the contact's time constant τ in the
               config's ratio to the timestep (two timesteps: 1 ms at 0.5 ms) and its damping
               ratio ζ ∝ τ^(-1/2) (`rigid_solref`): the contact stiffens with the timestep toward
               the rigid plastic impact the model assumes, so the figures must converge here (the
               largest change from the default row over the finer rows is printed last);
  compliant    a quarter and a tenth of the config's timestep at its time constant: it resolves
               the config's compliant contact, a different floor, whose creep at heel strike
               (≈ |ẋ_foot⁻| · timeconst / 2) moves the touchdown skid and, for a fast-landing
               foot, the step duration;
  softness     solref ×1.5, ×2; impratio 10, 100; the noslip solver's 20 iterations
               (simulation.noslip_iterations).
The impact's per-physics-step friction peak is printed but not judged (metrics.py). MuJoCo needs
a time constant of at least two timesteps, which every row keeps.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from mjgait import config as cfg
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

_DEFAULT_GAIT = Path(__file__).parents[1] / "tests" / "baseline"
_FIGURES = {  # summary key → (column title, scale, unit)
    "friction_peak_of_mu": ("friction/μ", 1.0, ""),
    "friction_single_support_of_mu": ("single/μ", 1.0, ""),
    "friction_strike_impulse_of_mu": ("impulse/μ", 1.0, ""),
    "friction_strike_peak_of_mu": ("strike pk/μ", 1.0, ""),
    "slip_max": ("slip", 1e3, "mm"),
    "skid_max": ("skid", 1e3, "mm"),
    "unloaded_steps": ("unloaded", 1, ""),
    "duration_error_settled": ("duration", 100.0, "%"),
    "length_error_settled": ("length", 100.0, "%"),
    "orbit_error_dq_settled": ("orbit q̇", 1.0, "rad/s"),
    "step_error_last5": ("step err", 1.0, ""),
}
_UNJUDGED = ("friction_strike_peak_of_mu",)  # printed, left out of the largest changes


def rigid_solref(solref: tuple[float, float], tc: float) -> tuple[float, float]:
    """The contact's (time constant, damping ratio) at time constant tc on the rigid path, from
    the config's (τ0, ζ0): ζ = ζ0 √(τ0 / tc). MuJoCo's normal reference acceleration is
    −b v − k r with b = 2/(dmax τ), k = d/(dmax² τ² ζ²): an impact at v0 sinks the foot r0 ≈ v0/b,
    which the overdamped contact gives back at k r0 / b = d v0 / (4 ζ²), decelerating the leg at
    (k/b)² r0 = d² v0 / (8 dmax τ ζ⁴) and unloading the foot by that times the robot's mass. At
    a fixed ζ that grows as 1/τ; with ζ ∝ τ^(-1/2) the creep and its deceleration both vanish
    with τ, as the rigid plastic impact's (docs/validator.md, contact)."""
    tc0, zeta0 = solref
    return tc, zeta0 * (tc0 / tc) ** 0.5


def variants(sim: cfg.Simulation) -> tuple[dict[str, cfg.Simulation], tuple[str, ...]]:
    """The settings to walk, and the rigid path's rows finer than the config's."""
    tc, ratio = sim.solref
    out, finer = {"default": sim}, []
    for dt in (0.001, 0.0005, 0.00025, 0.000125, 0.0000625):  # the rigid path: tc/dt kept
        if dt == sim.timestep:
            continue
        solref = rigid_solref(sim.solref, max(tc * dt / sim.timestep, 2 * dt))
        label = f"timestep {dt * 1e3:g} ms, tc {solref[0] * 1e3:g} ms, ζ {solref[1]:.3g}"
        out[label] = dataclasses.replace(sim, timestep=dt, solref=solref)
        if dt < sim.timestep:
            finer.append(label)
    for dt in (sim.timestep / 4, sim.timestep / 10):  # compliant: the config's tc resolved
        out[f"compliant {dt * 1e3:g} ms"] = dataclasses.replace(sim, timestep=dt)
    for factor in (1.5, 2.0):
        out[f"solref ×{factor:g}"] = dataclasses.replace(sim, solref=(factor * tc, ratio))
    for impratio in (1.0, 10.0, 100.0):
        if impratio != sim.impratio:
            out[f"impratio {impratio:g}"] = dataclasses.replace(sim, impratio=impratio)
    out["noslip 20"] = dataclasses.replace(sim, noslip_iterations=20)
    return out, tuple(finer)


def walk(config: cfg.Config, gait: Gait, steps: int) -> dict:
    return sm.simulate(config, gait, steps=steps, progress=False).summary


def _cell(value, scale) -> str:
    return f"{'n/a':>10s}" if value is None else f"{value * scale:10.4g}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("gait", nargs="?", default=str(_DEFAULT_GAIT), help="folder of gait.npz")
    parser.add_argument("--config", default="rabbit")
    parser.add_argument("--steps", type=int, default=20)
    args = parser.parse_args()
    config = cfg.load(args.config)
    gait = Gait.load(args.gait)
    print(f"gait {args.gait}, config {config.name}, {args.steps} steps; default "
          f"timestep {config.simulation.timestep * 1e3:g} ms, solref {list(config.simulation.solref)}, "
          f"solimp {list(config.simulation.solimp)}, impratio {config.simulation.impratio:g}")
    print(f"{'setting':24s} {'verdict':8s}" + "".join(
        f"{title + (' ' + unit if unit else ''):>11s}" for title, _, unit in _FIGURES.values()))
    rows, (settings, finer) = {}, variants(config.simulation)
    for label, sim in settings.items():
        s = walk(dataclasses.replace(config, simulation=sim), gait, args.steps)
        rows[label] = s
        verdict = "PASSED" if s["passed"] else ("walked" if s["verdict"] == "walked" else "fell")
        print(f"{label:24s} {verdict:8s}" + "".join(
            " " + _cell(s.get(key), scale) for key, (_, scale, _) in _FIGURES.items()), flush=True)
    base = rows["default"]
    print("largest change from the default along the rigid path (" + "; ".join(finer) + "):")
    for key, (title, scale, unit) in _FIGURES.items():
        if key in _UNJUDGED:
            continue
        changes = [abs(rows[r][key] - base[key]) * scale for r in finer
                   if rows[r].get(key) is not None and base.get(key) is not None]
        if changes:
            print(f"  {title:10s} {max(changes):.4g} {unit}")


if __name__ == "__main__":
    main()
