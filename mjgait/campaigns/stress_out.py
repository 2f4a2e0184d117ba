"""What `mjgait stress` writes: stress.yaml, the survival figure, and a rerun log per axis of the
failure at its `failed` boundary (walked again on the campaign's engine: the same bits as its
case)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mjgait import runio

FOLDER, YAML, FIGURE = "stress", "stress.yaml", "survival.png"  # RUN/stress/stress.yaml, …
LOGS = "logs"  # RUN/stress/logs/AXIS.rrd: the failure nearest each axis's boundary
_COLORS = {True: "tab:green", False: "tab:red"}
_SPAN = 20  # a panel whose probes span more than this factor is drawn on a symmetric log scale


def write(folder: Path, config, model, gait, data: dict, failures: dict) -> list[Path]:
    """stress.yaml, survival.png and logs/AXIS.rrd (the walk of failures[AXIS], a case) in
    `folder`; the paths written."""
    paths = [_logs(folder, config, model, gait, failures), figure(folder / FIGURE, data)]
    runio.write_yaml(folder / YAML, data)
    return [folder / YAML, paths[1], *paths[0]]


def _logs(folder: Path, config, model, gait, failures: dict) -> list[Path]:
    from mjgait.sim import simulate as sm
    from mjgait.io import rrlog

    if not failures:
        return []
    (folder / LOGS).mkdir(exist_ok=True)
    results = [sm.simulate(config, gait, steps=c.steps, progress=False,
                           disturbance=c.disturbance, model=model) for c in failures.values()]
    paths = []
    for name, result in zip(failures, results):
        path = folder / LOGS / f"{name}.rrd"
        rrlog.write_rrd(path, model, gait, result, app_id=f"mjgait-stress-{name}")
        paths.append(path)
    return paths


def figure(path: Path, data: dict) -> Path:
    """Per axis two panels. Above, both verdicts against magnitude: each probe in the row of
    `survived` (upper) and of `regulated` (lower), green where it passed, each bracket shaded in
    its row; a seeded axis's panel the share of its seeds that pass each verdict, and the share
    required. Below, what each magnitude cost (metrics.cost, the worst over the cases that
    survived): steps to recover, friction of μ ×10, sliding in mm, unloaded stance in ms, on a
    symmetric log scale."""
    from mjgait.io import plots

    plt = plots.pyplot()
    axes = data["axes"]
    cols = min(4, len(axes))
    rows = -(-len(axes) // cols)
    fig, panels = plt.subplots(2 * rows, cols, figsize=(3.5 * cols, 5.2 * rows), squeeze=False,
                               constrained_layout=True, height_ratios=[1, 0.75] * rows)
    for ax in [*panels[0::2].ravel()[len(axes):], *panels[1::2].ravel()[len(axes):]]:
        ax.set_visible(False)
    for ax, below, (name, entry) in zip(panels[0::2].ravel(), panels[1::2].ravel(),
                                        axes.items()):
        if "fractions" in entry:
            _shares(ax, entry)
        else:
            _rows(ax, entry)
        flat = "" if all(entry["monotonic"].values()) else "; not monotonic"
        ax.set_title(f"{name}: survived {_fmt(entry['survived'])} (failed "
                     f"{_fmt(entry['failed'])})\nregulated {_fmt(entry['regulated'])} (not "
                     f"{_fmt(entry['not_regulated'])}){flat}", fontsize=8)
        unit = f" [{entry['unit']}]" if entry["unit"] else ""
        label = f"|{entry['flag']}|{unit}" if _logged(entry) else f"{entry['flag']}{unit}"
        _costs(below, entry)
        below.set_xlabel(label, fontsize=8)
        for panel in (ax, below):
            panel.grid(alpha=0.3)
    fig.suptitle(f"mjgait stress: {Path(data['run']).name}, seed {data['seed']}"
                 f"{', quick' if data['quick'] else ''} (walked until recovered, at least "
                 f"{data['steps']} steps, at most {data['criterion']['recovery_steps']} past the "
                 "disturbance)")
    plots.save(plt, fig, path)
    return path


_COSTS = (("steps_to_recover", 1.0, "steps to recover", "-o"),
          ("friction_of_mu", 10.0, "friction ×10 [of μ]", "-s"),
          ("sliding", 1e3, "sliding [mm]", "-^"),
          ("flight_time", 1e3, "stance unloaded [ms]", "-v"))


def _costs(ax, entry: dict) -> None:
    """Each cost of _COSTS against magnitude (the undisturbed probe left out)."""
    logged = _logged(entry)
    rows = [c for c in entry["costs"] if c["value"]]
    x = [abs(c["value"]) if logged else c["value"] for c in rows]
    for key, scale, label, style in _COSTS:
        y = [np.nan if c[key] is None else c[key] * scale for c in rows]
        ax.plot(x, y, style, ms=3, lw=0.8, label=label)
    ax.set_yscale("symlog", linthresh=1.0)
    if logged:
        _log_x(ax)
    ax.set_ylabel("cost", fontsize=8)
    ax.legend(fontsize=6, loc="upper left")


def _logged(entry: dict) -> bool:
    """Whether a panel's probes span more than _SPAN in size: then drawn by size on a log scale,
    the undisturbed probe left out (a ladder a0·2^j, its steps alike)."""
    sizes = [abs(p[0]) for p in entry["probes"] if p[0]]
    return bool(sizes) and max(sizes) > _SPAN * min(sizes)


def _log_x(ax) -> None:
    """A log x axis labelled at its decades only (> _SPAN spans one at least)."""
    ax.set_xscale("log")
    ax.tick_params(axis="x", which="minor", labelbottom=False)


def _rows(ax, entry: dict) -> None:
    """Each probe as a dot in the `survived` row (y = 1) and the `regulated` row (y = 0)."""
    logged = _logged(entry)
    probes = [p for p in entry["probes"] if p[0] or not logged]
    x = abs if logged else float
    for y, col, lo, hi in ((1, 1, "survived", "failed"), (0, 2, "regulated", "not_regulated")):
        ax.scatter([x(p[0]) for p in probes], [y] * len(probes),
                   c=[_COLORS[p[col]] for p in probes], s=25, zorder=3)
        if entry[lo] is not None and entry[hi] is not None:
            span = sorted((x(entry[lo]), x(entry[hi])))
            ax.fill_between(span, y - 0.3, y + 0.3, color="0.85", zorder=1)
    if logged:
        _log_x(ax)
    ax.set_yticks([0, 1], ["regulated", "survived"], fontsize=8)
    ax.set_ylim(-0.5, 1.5)


def _shares(ax, entry: dict) -> None:
    """The share of a seeded axis's seeds that pass each verdict, and the share required."""
    values = [abs(f[0]) for f in entry["fractions"]]
    for col, label, style in ((1, "survived", "-o"), (2, "regulated", "--s")):
        ax.plot(values, [f[col] for f in entry["fractions"]], style, ms=4, label=label)
    if _logged(entry):
        _log_x(ax)
    ax.axhline(entry["share"], color="tab:red", lw=0.8, label=f"required {entry['share']:g}")
    ax.set_ylabel(f"share of {entry['samples']} seeds, ≤ {entry['walked_steps']} steps",
                  fontsize=8)
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=7)


def _fmt(value) -> str:
    return "—" if value is None else f"{value:.4g}"
