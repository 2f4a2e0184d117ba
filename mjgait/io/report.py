"""Figures like the paper's Figs. 4–8 and report.md, from a simulated run folder.

Reads gait.yaml, gait.npz, sim.yaml and sim.npz; writes the PNGs of FIGURES (sizes in pixels at
DPI) and report.md beside them. MuJoCo's samples are cut into steps where the stance leg changes:
"time since heel strike" counts from a step's first sample, and q, q̇, τ are in the paper's
coordinates relative to the current stance leg, so every step overlays the optimised gait.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjgait import config as cfg
from mjgait.design import gait as gt
from mjgait.sim import metrics
from mjgait.physics import model as md
from mjgait import runio
from mjgait.io import plots
from mjgait.design.gait import Gait

FIGURES = {  # file → (width, height) in pixels at plots.DPI
    "fig4_phase.png": (1600, 1000),
    "fig5_reaction.png": (1600, 1000),
    "fig6_torques.png": (1600, 1000),
    "fig7_walking.png": (1600, 700),
    "fig8_swing_foot.png": (1600, 700),
}
REPORT_MD = "report.md"
_JOINTS = ("stance tibia (absolute)", "stance knee", "stance hip", "swing hip", "swing knee")
_TORQUES = ("stance knee", "stance hip", "swing hip", "swing knee")  # τ1…τ4 act on q2…q5
_IMPACT_VIEW = 0.01  # s after heel strike left out of the force axes' range (impact peaks)
_STRIP_STEPS = 5  # MuJoCo steps in the walking strip
_FRAMES = 4  # stick figures per step
_GAIT = dict(color="black", lw=2.8, zorder=5)
_STEP_COLUMNS = ("step", "t_start", "duration", "length", "impact_error", "step_error",
                 "orbit_error_q_rms", "orbit_error_dq_rms", "friction_peak", "skid", "sliding",
                 "unloaded_steps", "clearance", "swing_load", "torque_peak", "saturations", "cot")
_UNITS = {"t_start": "s", "t_end": "s", "t_touchdown": "s", "duration": "s", "length": "m",
          "slip": "m", "skid": "m", "sliding": "m",
          "clearance": "m", "swing_load": "N", "orbit_error_q_rms": "rad",
          "orbit_error_q_max": "rad", "orbit_error_dq_rms": "rad/s", "orbit_error_dq_max": "rad/s",
          "torque_peak": "N·m", "friction_peak": "of μ", "speed": "m/s", "length_mean": "m",
          "duration_mean": "s", "slip_max": "m", "skid_max": "m", "sliding_max": "m",
          "clearance_min": "m", "swing_load_max": "N", "orbit_error_q_settled": "rad",
          "orbit_error_dq_settled": "rad/s", "friction_peak_of_mu": "of μ"}


SIM_ARRAYS = {  # the arrays of sim.npz the report draws (io/simrun.py writes them)
    "t": (("K",), float), "stance": (("K",), int), "q": (("K", 5), float),
    "dq": (("K", 5), float), "tau": (("K", 4), float), "foot_force": (("K", 2, 2), float),
    "stance_foot": (("K", 2), float), "swing_height": (("K",), float),
    "impact_t": (("S",), float), "impact_state": (("S", 10), float)}


@dataclass(frozen=True)
class Run:
    """A simulated run folder, loaded."""

    record: dict  # gait.yaml
    sim_record: dict  # sim.yaml
    gait: Gait
    sim: dict[str, np.ndarray]  # sim.npz
    problem: cfg.Problem
    model: md.Model

    @property
    def steps(self) -> list[slice]:
        """MuJoCo sample ranges of constant stance leg, in order."""
        return step_slices(self.sim["stance"])


def read_simulated(folder: Path) -> Run:
    """gait.yaml, gait.npz, sim.yaml and sim.npz of `folder`, each checked for what the report
    reads, and the model of its config."""
    folder = Path(folder)
    config, gait, record = gt.load_run(folder)
    _check_record(record, folder / runio.GAIT_YAML)
    sim_record = runio.read_yaml(folder / runio.SIM_YAML)
    _check_sim_record(sim_record, folder / runio.SIM_YAML)
    path = folder / runio.SIM_NPZ
    sim = runio.read_npz(path, SIM_ARRAYS)
    if len(sim["t"]) < 2 or np.any(np.diff(sim["t"]) <= 0):
        raise runio.RunError(f"{path}: t must hold at least 2 increasing times")
    if not np.isin(sim["stance"], (0, 1)).all():
        raise runio.RunError(f"{path}: stance must be 0 (leg a) or 1 (leg b)")
    return Run(record=record, sim_record=sim_record, gait=gait, sim=sim,
               problem=config.problem, model=md.build(config.robot))


def _check_record(record: dict, path: Path) -> None:
    """The parts of gait.yaml the report shows."""
    for key, kind in (("formulation", str), ("seed", int), ("J", float), ("J_unit", str),
                      ("max_violation", float)):
        runio.need(record, key, path, kind)
    for name, entry in runio.need(record, "constraints", path, dict).items():
        if not isinstance(entry, dict):
            raise runio.RunError(f"{path}: constraints.{name}: expected a mapping")
    fixed = runio.need(record, "fixed_point", path, dict)
    for key in ("q", "dq"):
        runio.numbers(runio.need(fixed, key, path, list, "fixed_point"), 5, path,
                      f"fixed_point.{key}")
    stability = record.get("stability")
    if stability is not None:
        if not isinstance(stability, dict):
            raise runio.RunError(f"{path}: stability: expected a mapping")
        for i, pair in enumerate(runio.need(stability, "eigenvalues", path, list, "stability")):
            runio.numbers(pair, 2, path, f"stability.eigenvalues[{i}]")


def _check_sim_record(sim_record: dict, path: Path) -> None:
    """The parts of sim.yaml the report shows."""
    runio.need(runio.need(sim_record, "summary", path, dict), "verdict", path, str, "summary")
    for i, step in enumerate(sim_record.get("steps") or []):
        if not isinstance(step, dict):
            raise runio.RunError(f"{path}: steps[{i}]: expected a mapping")
    if not isinstance(sim_record.get("stability") or {}, dict):
        raise runio.RunError(f"{path}: stability: expected a mapping")


def step_slices(stance: np.ndarray) -> list[slice]:
    """Slices of `stance` (K,) over which it is constant."""
    cuts = [0, *(np.flatnonzero(np.diff(stance)) + 1).tolist(), len(stance)]
    return [slice(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def write_report(folder: Path) -> list[Path]:
    """Write FIGURES and report.md into a simulated run folder; their paths, report.md last.
    Everything is loaded and drawn before the first file is written."""
    plt = plots.pyplot()
    folder = Path(folder)
    run = read_simulated(folder)
    draw = {"fig4_phase.png": fig4_phase, "fig5_reaction.png": fig5_reaction,
            "fig6_torques.png": fig6_torques, "fig7_walking.png": fig7_walking,
            "fig8_swing_foot.png": fig8_swing_foot}
    files = {}
    for name, (width, height) in FIGURES.items():
        fig = plt.figure(figsize=(width / plots.DPI, height / plots.DPI), dpi=plots.DPI,
                         layout="constrained")
        try:
            draw[name](fig, run)
        except BaseException:
            plt.close(fig)
            raise
        files[folder / name] = plots.png(plt, fig)
    files[folder / REPORT_MD] = markdown(run, folder.name).encode()
    for path, data in files.items():
        runio.write_bytes(path, data)
    return list(files)


# ---- figures ---------------------------------------------------------------------------------

def _step_colours(fig, run: Run) -> list:
    """One colour per MuJoCo step (viridis, early → late), with a colour bar."""
    from matplotlib import cm, colors

    n = len(run.steps)
    mappable = cm.ScalarMappable(colors.Normalize(0.5, n + 0.5), "viridis")
    fig.colorbar(mappable, ax=fig.axes, label="MuJoCo step (stance phase; 1 = first)", shrink=0.8,
                 ticks=np.unique(np.linspace(1, n, min(n, 6)).round()))
    return [mappable.to_rgba(k + 1) for k in range(n)]


def _legend_proxies(ax, colour) -> None:
    """Legend entries for the per-step MuJoCo lines and the gait."""
    ax.plot([], [], color=colour, lw=1, label="MuJoCo, one line per step\n(colour: step number)")
    ax.plot([], [], **_GAIT, label="optimised gait")


def _since_strike(run: Run, sl: slice) -> np.ndarray:
    t = run.sim["t"][sl]
    return t - t[0]


def fig4_phase(fig, run: Run) -> None:
    """Fig. 4: q_k against q̇_k, every MuJoCo step and the gait, with the heel-strike jumps."""
    axes = fig.subplots(2, 3).ravel()
    sim, g, fixed = run.sim, run.gait, run.record["fixed_point"]
    colours = _step_colours(fig, run)
    steps = run.steps
    for k, ax in enumerate(axes[:5]):
        for i, sl in enumerate(steps):
            ax.plot(sim["q"][sl, k], sim["dq"][sl, k], color=colours[i], lw=0.8, alpha=0.8)
            if i + 1 < len(steps):  # relabelling at heel strike: last sample → next step's first
                j0, j1 = sl.stop - 1, sl.stop
                ax.plot(sim["q"][[j0, j1], k], sim["dq"][[j0, j1], k], ":", color=colours[i],
                        lw=0.8)
        touchdown = sim["impact_state"]
        ax.plot(touchdown[:, k], touchdown[:, 5 + k], "o", ms=3, color="tab:red", zorder=6,
                label="touchdown section (MuJoCo)")
        ax.plot(g.q[:, k], g.dq[:, k], **_GAIT)
        ax.plot([g.q[-1, k], fixed["q"][k]], [g.dq[-1, k], fixed["dq"][k]], "--",
                color="black", lw=1.5, label="gait heel strike:\nimpact map + relabelling")
        ax.plot(fixed["q"][k], fixed["dq"][k], "*", ms=14, color="gold", mec="black", zorder=7,
                label="post-impact fixed point (gait)")
        ax.plot(g.q[-1, k], g.dq[-1, k], "s", ms=7, color="white", mec="black", zorder=7,
                label="touchdown x* (gait)")
        ax.set(xlabel=f"q{k + 1} [rad]", ylabel=f"q̇{k + 1} [rad/s]",
               title=f"q{k + 1}: {_JOINTS[k]}")
        ax.grid(alpha=0.3)
    axes[5].axis("off")
    _legend_proxies(axes[0], colours[len(colours) // 2])
    axes[0].plot([], [], ":", color="grey",
                 label="MuJoCo heel strike: relabelling\n(dotted), then the impact (steep)")
    handles, labels = axes[0].get_legend_handles_labels()
    axes[5].legend(handles, labels, loc="center", fontsize=11)
    fig.suptitle("Fig. 4 — phase portraits of the joints, relative to the stance leg: gait "
                 f"(thick) and MuJoCo ({len(sim['impact_t'])} heel strikes, thin)", fontsize=14)


def _stance_force(run: Run) -> np.ndarray:
    """(Fx, Fz) on the current stance foot [N], (K, 2)."""
    force, stance = run.sim["foot_force"], run.sim["stance"]
    return force[np.arange(len(stance)), stance]


def _clip_view(ax, run: Run, model_curve: np.ndarray, sim_values: np.ndarray) -> str:
    """y-range over the gait and MuJoCo outside _IMPACT_VIEW after heel strike; the clipped
    extremes as text."""
    since = np.concatenate([_since_strike(run, sl) for sl in run.steps])
    shown = np.concatenate([model_curve, sim_values[since >= _IMPACT_VIEW]])
    pad = 0.1 * (np.ptp(shown) or 1.0)
    lo, hi = shown.min() - pad, shown.max() + pad
    ax.set_ylim(lo, hi)
    clipped = [f"{word} {v:.4g} N" for word, v, off in
               (("down to", sim_values.min(), sim_values.min() < lo),
                ("up to", sim_values.max(), sim_values.max() > hi)) if off]
    return f" — impact peaks off scale, {', '.join(clipped)}" if clipped else ""


def fig5_reaction(fig, run: Run) -> None:
    """Fig. 5: stance-foot reaction Fx, Fy and the friction ratio |Fx|/Fy, gait and MuJoCo."""
    axes = fig.subplots(3, 1, sharex=True)
    g, p = run.gait, run.problem
    F_gait = md.ground_reaction(run.model, g.q, g.dq, g.ddq)
    F_sim = _stance_force(run)
    colours = _step_colours(fig, run)
    ratio_sim = metrics.friction_ratio(F_sim)
    for i, sl in enumerate(run.steps):
        t = _since_strike(run, sl)
        for ax, y in zip(axes, (F_sim[sl, 0], F_sim[sl, 1], ratio_sim[sl])):
            ax.plot(t, y, color=colours[i], lw=0.8, alpha=0.8)
    names = ("Fx: horizontal", "Fy: vertical (MuJoCo's Fz)")
    for c, ax in enumerate(axes[:2]):
        ax.plot(g.t, F_gait[:, c], **_GAIT)
        note = _clip_view(ax, run, F_gait[:, c], F_sim[:, c])
        ax.set(ylabel=f"{names[c][:2]} [N]", title=f"{names[c]} reaction on the stance foot{note}")
    ax = axes[2]
    ax.plot(g.t, np.abs(F_gait[:, 0]) / F_gait[:, 1], **_GAIT)
    ax.axhline(p.mu, color="tab:red", lw=1.5, label=f"μ = {p.mu:g}")
    ax.axhline(p.mu_opt, color="tab:red", ls="--", lw=1.5,
               label=f"optimiser's cone μ(1 − margin) = {p.mu_opt:g}")
    ax.set(ylim=(0, 1.25 * p.mu), xlabel="time since heel strike [s]", ylabel="|Fx| / Fy [–]",
           title=f"friction ratio (MuJoCo drawn where Fy > {metrics.LOADED:g} N)")
    _legend_proxies(axes[0], colours[len(colours) // 2])
    axes[0].legend(loc="best", fontsize=9)
    ax.legend(loc="upper right", fontsize=9)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 5 — ground reaction and friction of the stance foot", fontsize=14)


def fig6_torques(fig, run: Run) -> None:
    """Fig. 6: τ1…τ4 of the gait and applied in MuJoCo, against ±τmax."""
    axes = fig.subplots(2, 2, sharex=True).ravel()
    g, tau_max = run.gait, run.problem.tau_max
    colours = _step_colours(fig, run)
    for k, ax in enumerate(axes):
        for i, sl in enumerate(run.steps):
            ax.plot(_since_strike(run, sl), run.sim["tau"][sl, k], color=colours[i], lw=0.8,
                    alpha=0.8)
        ax.plot(g.t, g.tau[:, k], **_GAIT)
        for sign in (1, -1):
            ax.axhline(sign * tau_max, color="tab:red", ls="--", lw=1.5,
                       label=f"±τmax = ±{tau_max:g} N·m" if sign > 0 else None)
        ax.set(ylim=(-1.15 * tau_max, 1.15 * tau_max), ylabel=f"τ{k + 1} [N·m]",
               title=f"τ{k + 1} on q{k + 2}: {_TORQUES[k]}")
        ax.grid(alpha=0.3)
    for ax in axes[2:]:
        ax.set_xlabel("time since heel strike [s]")
    _legend_proxies(axes[0], colours[len(colours) // 2])
    axes[0].legend(loc="lower left", fontsize=9)
    fig.suptitle("Fig. 6 — joint torques: optimised gait vs applied in MuJoCo", fontsize=14)


def _world_points(run: Run) -> np.ndarray:
    """MuJoCo's POINTS in world (x, z) [m], (K, 6, 2)."""
    return md.points(run.model, run.sim["q"]) + run.sim["stance_foot"][:, None, :]


def fig7_walking(fig, run: Run) -> None:
    """Fig. 7: stick figures of the first MuJoCo steps in world coordinates."""
    ax = fig.subplots()
    pts, sim = _world_points(run), run.sim
    steps = run.steps[:_STRIP_STEPS]
    legs = ("tab:blue", "tab:orange")  # leg a, leg b
    for sl in steps:
        t = sim["t"][sl]
        frames = sl.start + np.searchsorted(t, t[0] + np.arange(_FRAMES) * (t[-1] - t[0]) / _FRAMES)
        for j in frames:
            p, stance = pts[j], int(sim["stance"][j])
            ax.plot(p[[0, 1, 2], 0], p[[0, 1, 2], 1], color=legs[stance], lw=2)
            ax.plot(p[[2, 4, 5], 0], p[[2, 4, 5], 1], color=legs[1 - stance], lw=2)
            ax.plot(p[[2, 3], 0], p[[2, 3], 1], color="black", lw=2.5)
            ax.plot(*p[3], "o", color="black", ms=5)
    span = slice(steps[0].start, steps[-1].stop)
    hip, head = md.POINTS.index("hip"), md.POINTS.index("head")
    ax.plot(pts[span, hip, 0], pts[span, hip, 1], color="grey", lw=1, label="hip path")
    ax.plot(pts[span, head, 0], pts[span, head, 1], color="grey", ls=":", lw=1, label="head path")
    ax.plot(pts[span, 5, 0], pts[span, 5, 1], color="tab:green", lw=1, label="swing-foot path")
    ax.axhline(0.0, color="saddlebrown", lw=2, label="ground (z = 0)")
    for colour, name in zip(legs, ("leg a", "leg b")):
        ax.plot([], [], color=colour, lw=2, label=name)
    ax.plot([], [], color="black", lw=2.5, label="trunk")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x (world) [m]", ylabel="z (world) [m]")
    fig.legend(loc="outside lower center", ncols=7, fontsize=10)
    ax.grid(alpha=0.3)
    ax.set_title(f"Fig. 7 — walking in MuJoCo: steps 1–{len(steps)}, {_FRAMES} frames per step",
                 fontsize=14)


def fig8_swing_foot(fig, run: Run) -> None:
    """Fig. 8: swing-foot height over time with the clearance bound, and its path (x, height)."""
    ax_t, ax_x = fig.subplots(1, 2)
    g, p, sim = run.gait, run.problem, run.sim
    foot_gait = md.swing_foot(run.model, g.q, g.dq)[0]
    x_sim = md.swing_foot(run.model, sim["q"], sim["dq"])[0][:, 0]
    colours = _step_colours(fig, run)
    for i, sl in enumerate(run.steps):
        ax_t.plot(_since_strike(run, sl), sim["swing_height"][sl], color=colours[i], lw=0.8)
        ax_x.plot(x_sim[sl], sim["swing_height"][sl], color=colours[i], lw=0.8)
    s = g.t / g.T
    bound = p.clearance * 4 * s * (1 - s)
    for ax, x in ((ax_t, g.t), (ax_x, foot_gait[:, 0])):
        ax.plot(x, foot_gait[:, 1], **_GAIT)
        ax.plot(x, bound, color="tab:red", ls="--", lw=1.5,
                label=f"clearance bound c·4s(1 − s), c = {p.clearance:g} m")
        ax.axhline(0.0, color="saddlebrown", lw=1.5, label="ground")
        ax.grid(alpha=0.3)
    ax_t.set(xlabel="time since heel strike [s]", ylabel="swing-foot height [m]",
             title="swing-foot height (s = t / T)")
    ax_x.set(xlabel="swing-foot x relative to the stance foot [m]",
             ylabel="swing-foot height [m]",
             title="swing-foot path (MuJoCo x from its joint angles; bound along the gait's x)")
    _legend_proxies(ax_t, colours[len(colours) // 2])
    ax_t.legend(loc="upper right", fontsize=9)
    fig.suptitle("Fig. 8 — swing-leg foot: optimised gait vs MuJoCo", fontsize=14)


# ---- report.md -------------------------------------------------------------------------------

def fmt(value) -> str:
    """A YAML value as report.md shows it: floats to 6 significant digits (`.6g`)."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(fmt(v) for v in value) + "]"
    if isinstance(value, dict):
        return "; ".join(f"{k}: {fmt(v)}" for k, v in value.items())
    return str(value).replace("|", "\\|") or "—"


def _table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _named(key: str) -> str:
    return f"{key} [{_UNITS[key]}]" if key in _UNITS else key


def _dict_table(first: str, entries: dict[str, dict]) -> str:
    """One row per entry, one column per key of the entries."""
    keys = list(dict.fromkeys(k for e in entries.values() for k in e))
    return _table([first, *keys], [[name, *(e.get(k) for k in keys)] for name, e in entries.items()])


def _scalars_table(values: dict) -> str:
    return _table(["metric", "value"], [[_named(k), v] for k, v in values.items()])


def _stability(stability: dict | None) -> str:
    if not stability:
        return "Eigenvalues of the Poincaré map: not computed.\n"
    rows = [[i + 1, re, im, float(np.hypot(re, im))]
            for i, (re, im) in enumerate(stability.get("eigenvalues", []))]
    rest = {k: v for k, v in stability.items() if k != "eigenvalues"}
    return (_table(["eigenvalue", "Re λ", "Im λ", "abs λ"], rows) + "\n"
            + _scalars_table(rest))


def _steps_table(steps: list[dict]) -> str:
    if not steps:
        return "No step was completed.\n"
    keys = [k for k in _STEP_COLUMNS if k in steps[0]] or list(steps[0])
    return _table([_named(k) for k in keys], [[s.get(k) for k in keys] for s in steps])


def markdown(run: Run, name: str) -> str:
    """report.md: the figures, and every number of gait.yaml's and sim.yaml's summaries."""
    rec, simrec = run.record, run.sim_record
    summary = simrec["summary"]
    scalars = {k: v for k, v in summary.items() if not isinstance(v, dict)}
    nested = {k: v for k, v in summary.items() if isinstance(v, dict)}
    parts = [
        f"# Run {name}\n",
        f"Formulation `{rec['formulation']}`, seed {fmt(rec['seed'])}. Numbers are those of "
        "gait.yaml and sim.yaml, to 6 significant digits.\n",
        "## Optimised gait\n",
        _table(["quantity", "value", "unit"], [["J", rec["J"], rec["J_unit"]],
                                              ["max_violation", rec["max_violation"], ""]]),
        "### Constraints (worst value on the dense gait)\n",
        _dict_table("constraint", rec["constraints"]),
        "### Stability of the gait (Poincaré map)\n",
        _stability(rec.get("stability")),
        "## MuJoCo\n",
        f"Verdict: **{fmt(summary.get('verdict'))}** (passed: {fmt(summary.get('passed'))}; "
        f"reason: {fmt(summary.get('reason'))}; fall step: {fmt(summary.get('fall_step'))})\n",
        "### Overall metrics\n",
        _scalars_table(scalars),
    ]
    for key, entries in nested.items():
        parts += [f"### summary.{key}\n",
                  _dict_table(key, entries) if all(isinstance(e, dict) for e in entries.values())
                  else _scalars_table(entries)]
    if simrec.get("stability"):
        parts += ["### Stability, simulated vs predicted\n", _scalars_table(simrec["stability"])]
    parts += ["### Per step (all per-step metrics are in sim.yaml)\n",
              _steps_table(simrec.get("steps") or []), "## Figures\n"]
    captions = ("Phase portraits of the joints", "Ground reaction and friction ratio",
                "Joint torques", "Walking motion", "Swing-leg foot")
    for (file, (w, h)), caption in zip(FIGURES.items(), captions):
        parts.append(f"![Fig. {file[3]}: {caption} ({w}×{h} px)]({file})\n")
    return "\n".join(parts)
