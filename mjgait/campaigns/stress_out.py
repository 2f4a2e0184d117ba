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
    """Each axis's failed case: its failing case of the smallest magnitude (the basin's sample
    `failed_seed` there)."""
    out = {}
    for name, entry in data["axes"].items():
        failed = [c for c, o in outcomes.items() if c.axis == name and not o.passed]
        if entry["failed"] is None or not failed:
            continue
        lowest = min(c.magnitude for c in failed)
        at = [c for c in failed if c.magnitude == lowest
              and (name != "basin" or c.disturbance.basin_seed == entry["failed_seed"])]
        out[name] = at[0]
    return out


def _logs(folder: Path, config, model, gait, data: dict, outcomes: dict) -> list[Path]:
    from mjgait.sim import batch
    from mjgait.io import rrlog

    failures = _failures(data, outcomes)
    if not failures:
        return []
    (folder / LOGS).mkdir(exist_ok=True)
    results = batch.walk(config, gait, [batch.Walk(c.disturbance) for c in failures.values()],
                         model=model)
    paths = []
    for name, result in zip(failures, results):
        path = folder / LOGS / f"{name}.rrd"
        rrlog.write_rrd(path, model, gait, result, app_id=f"mjgait-stress-{name}")
        paths.append(path)
    return paths


def figure(path: Path, data: dict) -> Path:
    """Success against magnitude, one panel per axis, the bracket shaded."""
    from mjgait.io import plots

    plt = plots.pyplot()
    axes = data["axes"]
    fig, panels = plt.subplots(2, 4, figsize=(14, 6), constrained_layout=True)
    for ax, (name, entry) in zip(panels.ravel(), axes.items()):
        values = [p[0] for p in entry["probes"]]
        ok = [p[1] for p in entry["probes"]]
        ax.scatter(values, [int(v) for v in ok], c=[_COLORS[v] for v in ok], s=25, zorder=3)
        if entry["survived"] is not None and entry["failed"] is not None:
            ax.axvspan(min(entry["survived"], entry["failed"]),
                       max(entry["survived"], entry["failed"]), color="0.85", zorder=1)
        unit = f" [{entry['unit']}]" if entry["unit"] else ""
        ax.set_title(f"{name}: survived {_fmt(entry['survived'])}, failed {_fmt(entry['failed'])}",
                     fontsize=9)
        ax.set_xlabel(f"{entry['flag']}{unit}", fontsize=8)
        ax.set_yticks([0, 1], ["failed", "survived"], fontsize=8)
        ax.set_ylim(-0.3, 1.3)
        ax.grid(alpha=0.3)
    fig.suptitle(f"mjgait stress: {Path(data['run']).name}, seed {data['seed']}"
                 f"{', quick' if data['quick'] else ''} (survival over {data['steps']} steps)")
    plots.save(plt, fig, path)
    return path


def _fmt(value) -> str:
    return "—" if value is None else f"{value:.4g}"
