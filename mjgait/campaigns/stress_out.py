"""What `mjgait stress` writes: stress.yaml, the survival figure, and a rerun log per axis of the
failure nearest its boundary (walked again on the campaign's engine: the same bits as its case)."""

from __future__ import annotations

from pathlib import Path

from mjgait import runio

FOLDER, YAML, FIGURE = "stress", "stress.yaml", "survival.png"  # RUN/stress/stress.yaml, …
LOGS = "logs"  # RUN/stress/logs/AXIS.rrd: the failure nearest each axis's boundary
_COLORS = {True: "tab:green", False: "tab:red"}


def write(run: Path, folder: Path, config, model, gait, data: dict, outcomes: dict) -> list[Path]:
    """stress.yaml, survival.png and logs/AXIS.rrd in `folder`; the paths written."""
    paths = [_logs(folder, config, model, gait, data, outcomes), figure(folder / FIGURE, data)]
    runio.write_yaml(folder / YAML, data)
    return [folder / YAML, paths[1], *paths[0]]


def _failures(data: dict, outcomes: dict) -> dict:
    """Each axis's failed case: its case of the smallest magnitude that did not survive (a
    sampled axis's `failed_seed` there)."""
    out = {}
    for name, entry in data["axes"].items():
        failed = [c for c, o in outcomes.items() if c.axis == name and not o.survived]
        if entry["failed"] is None or not failed:
            continue
        lowest = min(c.magnitude for c in failed)
        seed = f"{name}_seed"
        at = [c for c in failed if c.magnitude == lowest
              and ("failed_seed" not in entry
                   or getattr(c.disturbance, seed) == entry["failed_seed"])]
        out[name] = at[0]
    return out


def _logs(folder: Path, config, model, gait, data: dict, outcomes: dict) -> list[Path]:
    from mjgait.sim import batch
    from mjgait.io import rrlog

    failures = _failures(data, outcomes)
    if not failures:
        return []
    (folder / LOGS).mkdir(exist_ok=True)
    results = batch.walk(config, gait, [batch.Walk(c.disturbance, steps=c.steps)
                                        for c in failures.values()], model=model)
    paths = []
    for name, result in zip(failures, results):
        path = folder / LOGS / f"{name}.rrd"
        rrlog.write_rrd(path, model, gait, result, app_id=f"mjgait-stress-{name}")
        paths.append(path)
    return paths


def figure(path: Path, data: dict) -> Path:
    """Both verdicts against magnitude, one panel per axis: each probe in the row of `survived`
    (upper) and of `regulated` (lower), green where it passed, each bracket shaded in its row; a
    seeded axis's panel the share of its seeds that pass each verdict, and the share required."""
    from mjgait.io import plots

    plt = plots.pyplot()
    axes = data["axes"]
    cols = min(4, len(axes))
    rows = -(-len(axes) // cols)
    fig, panels = plt.subplots(rows, cols, figsize=(3.5 * cols, 3 * rows), squeeze=False,
                               constrained_layout=True)
    for ax in panels.ravel()[len(axes):]:
        ax.set_visible(False)
    for ax, (name, entry) in zip(panels.ravel(), axes.items()):
        if "fractions" in entry:
            _shares(ax, entry)
        else:
            _rows(ax, entry)
        unit = f" [{entry['unit']}]" if entry["unit"] else ""
        ax.set_title(f"{name}: survived {_fmt(entry['survived'])} (failed "
                     f"{_fmt(entry['failed'])})\nregulated {_fmt(entry['regulated'])} (not "
                     f"{_fmt(entry['not_regulated'])})", fontsize=8)
        ax.set_xlabel(f"{entry['flag']}{unit}", fontsize=8)
        ax.grid(alpha=0.3)
    fig.suptitle(f"mjgait stress: {Path(data['run']).name}, seed {data['seed']}"
                 f"{', quick' if data['quick'] else ''} (verdicts over {data['steps']} steps)")
    plots.save(plt, fig, path)
    return path


def _rows(ax, entry: dict) -> None:
    """Each probe as a dot in the `survived` row (y = 1) and the `regulated` row (y = 0)."""
    values = [p[0] for p in entry["probes"]]
    for y, col, lo, hi in ((1, 1, "survived", "failed"), (0, 2, "regulated", "not_regulated")):
        ok = [p[col] for p in entry["probes"]]
        ax.scatter(values, [y] * len(values), c=[_COLORS[v] for v in ok], s=25, zorder=3)
        if entry[lo] is not None and entry[hi] is not None:
            ax.fill_between([min(entry[lo], entry[hi]), max(entry[lo], entry[hi])], y - 0.3,
                            y + 0.3, color="0.85", zorder=1)
    ax.set_yticks([0, 1], ["regulated", "survived"], fontsize=8)
    ax.set_ylim(-0.5, 1.5)


def _shares(ax, entry: dict) -> None:
    """The share of a seeded axis's seeds that pass each verdict, and the share required."""
    values = [f[0] for f in entry["fractions"]]
    for col, label, style in ((1, "survived", "-o"), (2, "regulated", "--s")):
        ax.plot(values, [f[col] for f in entry["fractions"]], style, ms=4, label=label)
    ax.axhline(entry["share"], color="tab:red", lw=0.8, label=f"required {entry['share']:g}")
    ax.set_ylabel(f"share of {entry['samples']} seeds, {entry['walk_steps']} steps", fontsize=8)
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=7)


def _fmt(value) -> str:
    return "—" if value is None else f"{value:.4g}"
