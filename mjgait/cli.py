"""Command line: `mjgait config | optimise | simulate | run | stress | library | report`. Thin:
parse, call,
print.

Bad input (config, run folder) is one line on stderr and exit code 2, no traceback; a failed
walking verdict is exit code 1.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mjgait import api
from mjgait import config as cfg
from mjgait import runio
from mjgait.campaigns import schedule
from mjgait.errors import MjgaitError

EXIT_BAD_INPUT, EXIT_FAILED = 2, 1


def cmd_config(args) -> int:
    if args.name not in cfg.builtin_names():
        raise cfg.ConfigError(
            f"no built-in config {args.name!r} (built-in: {', '.join(cfg.builtin_names())})")
    print(api.dump_config(args.name), end="")
    return 0


def _optimise(args) -> api.GaitResult:
    result = api.optimise_gait(args.config, args.out, seed=args.seed, force=args.force)
    _print_gait_summary(result.record, result.folder)
    return result


def _print_gait_summary(record: dict, folder: Path) -> None:
    print(f"gait: {record['formulation']} formulation, degree {record['config']['optimiser']['degree']}, "
          f"{record['boundary']['mode']} boundary, seed {record['seed']}, "
          f"{record['wall_time']:.2f} s")
    print(f"  J = {record['J']:.2f} {record['J_unit']}   every constraint met: "
          f"{'yes' if record['feasible'] else 'NO'}")
    for name, c in record["constraints"].items():
        tol = record["tolerances"][name]
        flag = "  " if tol["met"] else "!!"
        print(f"  {flag} {name:24s} {c['value']:12.5g} {c['unit']:6s} (bound {c['bound']:g}, "
              f"tolerance {tol['tolerance']:g})")
    if record["boundary"]["mode"] == "free":
        print(f"  found q(T) = {[round(v, 4) for v in record['boundary']['q_final']]} rad")
    for s in record["stages"]:
        print(f"  {s['method']:24s} {s['wall_time']:.2f} s, J = {s['J']:.2f}, "
              f"worst violation {s['max_violation']:.3g} tolerances")
    print(f"  written to {folder}/{runio.GAIT_YAML}, {runio.GAIT_NPZ}")


def cmd_optimise(args) -> int:
    return 0 if _optimise(args).success else EXIT_FAILED


def _disturbance(args):
    """The Disturbance of the simulate flags, or None without any."""
    from mjgait.sim import disturb

    given = {k: getattr(args, k) for k in _DISTURBANCE if getattr(args, k, None) is not None}
    return disturb.Disturbance(**given) if given else None


_DISTURBANCE = ("push", "mu", "mass_scale", "step_height", "delay", "basin_radius", "basin_seed",
                "rough", "rough_seed", "slope", "payload", "payload_at", "noise", "noise_seed",
                "period", "encoder", "model", "model_seed")


def _point(text: str) -> tuple[float, float]:
    """X,Z [m] → (x, z)."""
    try:
        x, z = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Z (two numbers in m, e.g. "
                                         "0.1,0.3)") from None
    return x, z


def _simulate(folder, args, force: bool) -> int:
    result = api.simulate_gait(folder, steps=args.steps, perturb=args.perturb, clock=args.clock,
                               force=force, disturbance=_disturbance(args),
                               walker=getattr(args, "on", None), analyse=not args.no_analysis)
    _print_sim_summary(result.summary, result.stability, result.folder)
    return 0 if result.passed else EXIT_FAILED


def _figure(value, fmt: str = "10.4g") -> str:
    return "n/a".rjust(10) if value is None else format(value, fmt)


def _print_sim_summary(s: dict, stab: dict, folder: Path) -> None:
    from mjgait.sim import disturb

    how = (f"walked {s['steps']} steps" if s["verdict"] == "walked"
           else f"fell in step {s['fall_step']} ({s['reason']})")
    print(f"MuJoCo: {how}, {s['clock']} clock, perturb {s['perturb']:+.0%}")
    for name, c in s["checks"].items():
        flag = {True: "ok", False: "!!", None: "--"}[c["ok"]]
        print(f"  {flag} {name:24s} {_figure(c['value'])}  (limit {c['limit']:g})")
    if "survival" in s:
        v = s["survival"]
        steps = v["exempt_steps"]
        exempt = (f"{steps[0]}–{steps[-1]}" if len(steps) > 2 else steps) if steps else "none"
        print(f"  survival (disturbance {', '.join(f'{k} {x}' for k, x in s['disturbance'].items() if x != disturb.NONE.as_dict()[k])}; "
              f"exempt steps {exempt}): {'survived' if v['survived'] else 'did NOT survive'}, "
              f"{'regulated' if v['regulated'] else 'NOT regulated'}")
        for name, c in v["checks"].items():
            flag = {True: "ok", False: "!!", None: "--"}[c["ok"]]
            print(f"  {flag} {name:24s} {_figure(c['value'])}  (limit {c['limit']:g})")
        c = v["cost"]
        if c["friction_of_mu"] is not None:
            first, last = v["disturbed_steps"]
            print(f"  cost from step {first}: recovered "
                  + ("n/a" if c["steps_to_recover"] is None else
                     f"{c['steps_to_recover']} steps after step {last}")
                  + f", friction {c['friction_of_mu']:.3f} μ, sliding {c['sliding'] * 1e3:.2f} mm "
                  f"(worst step {c['slip_max'] * 1e3:.2f}), stance unloaded "
                  f"{c['flight_time'] * 1e3:.1f} ms, {c['saturations']} saturated physics steps, "
                  f"clearance {c['clearance_min'] * 1e3:.1f} mm, trunk pitch ±"
                  f"{c['trunk_error_max']:.3f} rad")
    if s.get("placements"):
        print("  foot placement: " + ", ".join(f"step {p['step']} turned {p['rotation']:+.3f} rad"
                                               for p in s["placements"]))
    if s.get("lifts"):
        print("  recovery lift: " + ", ".join(f"step {p['step']} lifted {1000 * p['lift']:.1f} mm"
                                              for p in s["lifts"]))
    if s["steps"]:
        print(f"  step length {s['length_mean']:.4f} m, duration {s['duration_mean']:.4f} s, "
              f"speed {s['speed']:.3f} m/s, clearance min {s['clearance_min'] * 1e3:.1f} mm, "
              f"skid max {s['skid_max'] * 1e3:.3f} mm, sliding max {s['sliding_max'] * 1e3:.3f} mm")
        print(f"  peak torque {s['torque_peak']:.1f} N·m, saturations {s['saturations']}, "
              f"cost of transport {_figure(s['cot'], '.4g')}")
    if stab is None:
        print(f"  verdict: {'PASSED' if s['passed'] else 'FAILED'} (not analysed); written to "
              f"{folder}/")
        return
    decay = stab["mujoco_decay_rate"]
    print("  Poincaré |λ| = " + ", ".join(f"{e:.3g}" for e in stab["eigenvalue_abs"][:4]) + " …")
    print(f"  max |λ| = {stab['max_abs_eigenvalue']:.4f}; MuJoCo decay per step = "
          + (f"{decay:.4f} (ratio {stab['ratio']:.3f}, agree within ×{stab['agreement_factor']}: "
             f"{stab['agree']})" if decay is not None else "not measured"))
    gsn = stab.get("gait_sensitivity_norm")
    if gsn:
        print(f"  gait sensitivity norm to the floor's height at a touchdown: {gsn['norm']:.3g} "
              f"(step duration {gsn['duration']:.3g} s/m, length {gsn['length']:.3g} m/m)")
    print(f"  verdict: {'PASSED' if s['passed'] else 'FAILED'}; written to {folder}/")


def cmd_simulate(args) -> int:
    if args.schedule is not None:
        return _schedule(args)
    given = [f"--{k}" for k in ("workers", "cluster") if getattr(args, k) is not None]
    if given:
        raise cfg.ConfigError(f"{', '.join(given)} solve a schedule's transition gaits: only "
                              "with --schedule")
    return _simulate(args.run, args, args.force)


def _g(value) -> str:
    """A figure to three digits, or n/a."""
    return "n/a" if value is None else f"{value:.3g}"


def _schedule(args) -> int:
    ignored = [f"--{k.replace('_', '-')}" for k in ("steps", "clock", "on", *_DISTURBANCE)
               if getattr(args, k, None) is not None]
    ignored += ["--no-analysis"] if args.no_analysis else []
    ignored += ["--perturb"] if args.perturb != 0.0 else []
    if ignored:
        raise cfg.ConfigError(f"--schedule walks the library's own plan: {', '.join(ignored)} "
                              "cannot be combined with it")
    result = api.walk_schedule(args.run, args.schedule, steps_each=args.steps_each,
                               mode=args.transition, force=args.force, workers=args.workers,
                               cluster=args.cluster)
    v = result.record["verdict"]
    print(f"schedule {result.record['schedule']} m/s, {args.steps_each} steps each, "
          f"{result.record['mode']} transitions: "
          + ("fell: " + result.record["reason"] if result.record["fell"] else "walked"))
    for seg in v["segments"]:
        got = "n/a" if seg["speed"] is None else f"{seg['speed']:.3f} m/s ({seg['error']:+.1%})"
        print(f"  {'ok' if seg['ok'] else '!!'} {seg['scheduled']:g} m/s: steps "
              f"{v['judged_steps'][0]}–{v['judged_steps'][1]} at {got}")
    print(f"  {'ok' if v['checks']['friction_of_mu'] else '!!'} friction peak "
          f"{_g(v['friction_peak_of_mu'])} of mu (limit {v['friction_limit']:g}: single support "
          f"{_g(v['friction_single_support_of_mu'])}, heel-strike impulse "
          f"{_g(v['friction_strike_impulse_of_mu'])}); "
          f"{'ok' if v['checks']['slip_per_step'] else '!!'} slip max {_g(v['slip_max'])} m "
          f"(limit {v['slip_limit']:g})")
    print(f"  verdict: {'PASSED' if result.passed else 'FAILED'}; written to {result.folder}/")
    return 0 if result.passed else EXIT_FAILED


def cmd_library(args) -> int:
    if args.no_simulate and (args.steps is not None or args.no_analysis):
        raise cfg.ConfigError("--steps and --no-analysis are the walks': not with --no-simulate")
    result = api.build_library(args.config, args.out, speeds=args.speeds,
                               simulate=not args.no_simulate, steps=args.steps,
                               analyse=not args.no_analysis, workers=args.workers,
                               cluster=args.cluster, force=args.force)
    rec = result.record
    print(f"library of {rec['config']}: {len(rec['gaits'])} speeds optimised in "
          f"{rec['optimiser_wall_time']:.2f} s" + (f", walked in {rec['walk_wall_time']:.1f} s"
                                                   if rec["walk_wall_time"] else ""))
    print(f"  {'v m/s':>6} {'J':>9} {'CoT':>7} {'τ peak':>7}  verdict")
    for r in rec["gaits"]:
        cot = "" if r.get("cot") is None else f"{r['cot']:.4f}"
        tau = "" if r.get("torque_peak") is None else f"{r['torque_peak']:.1f}"
        verdict = r["error"] or ("" if "passed" not in r else
                                 "passed" if r["passed"] else "FAILED " + (", ".join(
                                     r["walk"].get("failed", [])) or r["walk"].get("error", "")))
        print(f"  {r['speed']:6.2f} {r.get('J', float('nan')):9.1f} {cot:>7} {tau:>7}  {verdict}")
    print(f"  written to {result.folder}/ ({', '.join(p.name for p in result.paths)})")
    return EXIT_FAILED if rec["failed"] else 0


def cmd_run(args) -> int:
    gait = _optimise(args)
    if not gait.success:
        print("the optimiser did not meet every constraint; not simulating", file=sys.stderr)
        return EXIT_FAILED
    return _simulate(gait.folder, args, force=True)


def cmd_stress(args) -> int:
    result = api.stress_gait(args.run, quick=args.quick, seed=args.seed, workers=args.workers,
                             cluster=args.cluster, resume=args.resume, force=args.force,
                             require=args.require, axes=args.axes)
    print(f"stress: {result.cases} cases in {result.wall_time:.0f} s; undisturbed walk "
          f"{'is regulated' if result.undisturbed_passes else 'FAILS the criterion'}")
    print(f"  {'axis':14s} {'flag':14s} {'survived':>10s} {'failed':>10s} {'regulated':>10s} "
          f"{'not reg.':>10s} {'cases':>6s}  at the survived boundary: recovered in, worst "
          "friction, sliding, stance unloaded, saturated physics steps")
    for name, a in result.axes.items():
        print(f"  {name:14s} {a['flag']:14s} {_value(a['survived'])} {_value(a['failed'])} "
              f"{_value(a['regulated'])} {_value(a['not_regulated'])} {a['cases']:6d}  "
              f"{a['unit']}{_cost(a['survived_cost'])}"
              + ("" if all(a["monotonic"].values()) else "  (not monotonic)"))
    print(f"  written to {result.folder}/")
    if not result.undisturbed_passes:
        print("stress: FAILED: the undisturbed walk fails the survival criterion", file=sys.stderr)
    for name, why in result.shortfalls.items():
        print(f"stress: FAILED: {name} {why}", file=sys.stderr)
    return EXIT_FAILED if result.shortfalls or not result.undisturbed_passes else 0


def _cost(c: dict | None) -> str:
    """A survived case's cost (metrics.cost) on one line."""
    if not c:
        return ""
    steps = "n/a" if c["steps_to_recover"] is None else f"{c['steps_to_recover']} steps"
    return (f"; {steps}, {c['friction_of_mu']:.2f} μ, {c['sliding'] * 1e3:.1f} mm, "
            f"{c['flight_time'] * 1e3:.0f} ms, {c['saturations']}")


def _value(v) -> str:
    return f"{'—' if v is None else format(v, '.4g'):>10s}"


def cmd_report(args) -> int:
    for path in api.make_report(args.run).paths:
        print(f"  wrote {path}")
    return 0


def _positive(text: str) -> int:
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a positive whole number")
    return int(text)


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line, like every other bad input."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"mjgait: error: {message} (see `{self.prog} --help`)\n")


def parser() -> argparse.ArgumentParser:
    """The `mjgait` command line: every subcommand and flag (the docs are checked against it)."""
    p = _Parser(prog="mjgait", description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)

    c = sub.add_parser("config", help="print a built-in config as YAML, to copy and edit")
    c.add_argument("name", nargs="?", default="rabbit")
    c.set_defaults(func=cmd_config)

    def gait_args(q):
        q.add_argument("config", nargs="?", default="rabbit",
                       help="YAML file or built-in name (default: rabbit)")
        q.add_argument("--out", required=True, help="run folder, e.g. runs/NAME")
        q.add_argument("--force", action="store_true", help="overwrite an existing run folder")
        q.add_argument("--seed", type=int, help="override optimiser.seed")

    def sim_args(q):
        q.add_argument("--steps", type=_positive,
                       help="heel strikes to simulate (default: the config's; a disturbed walk: "
                            "until it has recovered, stress.recovery_steps past the "
                            "disturbance at most)")
        q.add_argument("--perturb", type=float, nargs="?", const=None, default=0.0,
                       help="start with the joint rates scaled by 1 + P "
                            "(no value: the config's simulation.perturb)")
        q.add_argument("--clock", choices=cfg.CLOCKS, help="reference clock (default: config)")
        q.add_argument("--no-analysis", action="store_true",
                       help="the walk alone: no perturbed companion, no Poincaré analysis")

    def disturbance_args(q):
        g = q.add_argument_group("disturbances (the controller does not know them; with any, the "
                                 "verdict is `mjgait stress`'s survival criterion)")
        g.add_argument("--push", type=float, metavar="NS",
                       help="horizontal impulse on the trunk's centre of mass at mid-stance of "
                            "step 3 [N·s], + forward")
        g.add_argument("--mu", type=float, help="floor friction")
        g.add_argument("--mass-scale", type=float, metavar="S",
                       help="trunk mass and inertia × S in MuJoCo only")
        g.add_argument("--step-height", type=float, metavar="M",
                       help="the floor from step 3's touchdown on raised (+) or lowered (−) [m]")
        g.add_argument("--delay", type=float, metavar="S",
                       help="measurement delay of the controller [s], whole physics steps")
        g.add_argument("--basin", type=float, metavar="R", dest="basin_radius",
                       help="start offset in the post-impact section, radius R (rad and rad/s)")
        g.add_argument("--basin-seed", type=int, metavar="N",
                       help="seed of the --basin direction (default 0)")
        g.add_argument("--rough", type=float, metavar="H",
                       help="rough floor from step 3 on: its height changes by U[−H, H] at "
                            "every step [m]")
        g.add_argument("--rough-seed", type=int, metavar="N",
                       help="seed of the --rough floor (default 0)")
        g.add_argument("--slope", type=float, metavar="DEG",
                       help="uniform slope [degrees], + uphill (gravity turned in MuJoCo)")
        g.add_argument("--payload", type=float, metavar="KG",
                       help="point mass on the trunk in MuJoCo only [kg] (default at its top)")
        g.add_argument("--payload-at", type=_point, metavar="X,Z",
                       help="where: from the trunk's centre of mass, z up the trunk [m]")
        g.add_argument("--noise", type=float, metavar="RAD",
                       help="Gaussian encoder noise on the q the controller sees, RMS [rad]")
        g.add_argument("--noise-seed", type=int, metavar="N",
                       help="seed of the --noise (default 0)")
        g.add_argument("--period", type=float, metavar="S",
                       help="the controller's sample period [s] (default: the config's)")
        g.add_argument("--encoder", type=int, metavar="COUNTS",
                       help="encoder counts per revolution (default: the config's)")
        g.add_argument("--model", type=float, metavar="X",
                       help="the walker's masses, inertias, centres of mass, rotors and friction "
                            "each off the design's by a factor in [1 − X, 1 + X]")
        g.add_argument("--model-seed", type=int, metavar="N",
                       help="seed of the --model draw (default 0)")

    o = sub.add_parser("optimise", help="optimise a gait into runs/NAME")
    gait_args(o)
    o.set_defaults(func=cmd_optimise)

    s = sub.add_parser("simulate", help="walk a run's gait in MuJoCo")
    s.add_argument("run", help="run folder holding gait.yaml and gait.npz")
    s.add_argument("--force", action="store_true", help="replace an earlier simulation's files")
    s.add_argument("--on", metavar="CONFIG",
                   help="walk the run's gait and controller on this config's robot, drives, "
                        "control period and encoders (a built-in name or a YAML path)")
    sim_args(s)
    disturbance_args(s)
    s.add_argument("--schedule", help="a gait library's speeds to walk in turn, e.g. 0.6,1.0,1.4")
    s.add_argument("--steps-each", type=_positive, default=8, help="steps a speed (default 8)")
    s.add_argument("--transition", choices=schedule.MODES, default="gaits",
                   help="how the gait changes between speeds (default gaits: optimised "
                   "transition gaits; schedule.py)")
    s.add_argument("--workers", type=_positive,
                   help="--schedule: local processes solving its transition gaits "
                        "(default: all cores)")
    s.add_argument("--cluster", metavar="ADDRESS",
                   help="--schedule: Dask scheduler tcp://HOST:PORT solving them")
    s.set_defaults(func=cmd_simulate)

    r = sub.add_parser("run", help="optimise, then simulate")
    gait_args(r)
    sim_args(r)
    r.set_defaults(func=cmd_run)

    st = sub.add_parser("stress", help="disturbance campaign: the largest survived on each axis")
    st.add_argument("run", help="run folder holding gait.yaml and gait.npz")
    st.add_argument("--quick", action="store_true", help="coarser search, fewer basin samples")
    st.add_argument("--workers", type=_positive, help="local processes (default: all cores)")
    st.add_argument("--cluster", metavar="ADDRESS",
                    help="Dask scheduler tcp://HOST:PORT (needs mjgait[cluster])")
    st.add_argument("--resume", action="store_true", help="complete a campaign that was stopped")
    st.add_argument("--force", action="store_true", help="discard an earlier campaign")
    st.add_argument("--seed", type=int, default=0, help="seed of the basin's directions")
    st.add_argument("--require", nargs="+", default=(), metavar="AXIS=VALUE",
                    help="exit 1 if an axis survives less than VALUE (its flag's unit, as the "
                         "survived column), e.g. push_forward=13 mu=0.4; AXIS:regulated=VALUE "
                         "gates the regulated column")
    st.add_argument("--axes", metavar="A,B,C",
                    help="search only these axes; push, step and slope name both directions "
                         "(default: the config's stress.axes, else the default set)")
    st.set_defaults(func=cmd_stress)
    lb = sub.add_parser("library", help="gaits over speeds, each walked in MuJoCo")
    lb.add_argument("config", nargs="?", default="rabbit-library",
                    help="YAML file or built-in name (default: rabbit-library)")
    lb.add_argument("--out", required=True, help="library folder, e.g. runs/NAME")
    lb.add_argument("--speeds", default="0.5:1.4:10", help="LO:HI:N m/s (default 0.5:1.4:10)")
    lb.add_argument("--no-simulate", action="store_true", help="optimise only")
    lb.add_argument("--steps", type=_positive, help="heel strikes each gait is walked "
                    "(default: the config's)")
    lb.add_argument("--no-analysis", action="store_true",
                    help="the walks alone: no perturbed companion, no Poincaré analysis")
    lb.add_argument("--workers", type=_positive, help="local processes (default: all cores)")
    lb.add_argument("--cluster", help="Dask scheduler tcp://HOST:PORT")
    lb.add_argument("--force", action="store_true", help="overwrite an earlier library")
    lb.set_defaults(func=cmd_library)

    rp = sub.add_parser("report", help="figures and report.md of a simulated run")
    rp.add_argument("run")
    rp.set_defaults(func=cmd_report)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except MjgaitError as err:
        print(f"mjgait: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("mjgait: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

