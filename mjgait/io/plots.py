"""Figures as PNG through matplotlib's Agg backend: the one home of matplotlib's import, and the
figures of a gait library and of a speed schedule walked through it."""

from __future__ import annotations

import io
from pathlib import Path

from mjgait import runio
from mjgait.errors import MjgaitError

DPI = 100


class ReportError(MjgaitError, RuntimeError):
    """A figure cannot be drawn (matplotlib is missing)."""


def pyplot():
    """matplotlib.pyplot on the Agg backend, or ReportError naming the extra to install."""
    try:
        import matplotlib
    except ImportError:
        raise ReportError("matplotlib is needed for `mjgait report`: "
                          "pip install 'mjgait[report]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def png(plt, fig, dpi: int = DPI) -> bytes:
    """The figure as PNG bytes; the figure is closed."""
    try:
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buffer.getvalue()


def save(plt, fig, path: Path) -> None:
    """The figure written atomically as PNG to `path`; the figure is closed."""
    runio.write_bytes(path, png(plt, fig))


def library_figure(plt, record: dict, path: Path) -> None:
    """J, MuJoCo's cost of transport and peak torque (MuJoCo's and the gait's) against speed;
    a walk that failed its verdict is drawn as an open marker."""
    rows = [r for r in record["gaits"] if "J" in r]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2), dpi=DPI, layout="constrained")
    v = [r["speed"] for r in rows]
    axes[0].plot(v, [r["J"] for r in rows], "o-", color="black")
    axes[0].set(xlabel="speed [m/s]", ylabel="J = ∫‖τ‖² dt [N²·m²·s]", title="cost J")
    walked = [r for r in rows if r.get("cot") is not None]
    for ax, key, label in ((axes[1], "cot", "cost of transport (MuJoCo)"),
                           (axes[2], "torque_peak", "peak |τ| (MuJoCo) [N·m]")):
        ax.plot([r["speed"] for r in walked], [r[key] for r in walked], "-", color="tab:blue")
        for r in walked:
            ax.plot(r["speed"], r[key], "o", color="tab:blue",
                    mfc="tab:blue" if r.get("passed") else "white")
        ax.set(xlabel="speed [m/s]", ylabel=label, title=label.split(" (")[0])
    axes[2].plot(v, [r["torque_peak_gait"] for r in rows], "k--", label="optimised gait")
    axes[2].plot([], [], "o", color="tab:blue", label="MuJoCo, verdict passed")
    axes[2].plot([], [], "o", color="tab:blue", mfc="white", label="MuJoCo, verdict failed")
    axes[2].legend(fontsize=8)
    fig.suptitle(f"gait library of {record['config']}, step length {record['step_length']} m")
    save(plt, fig, path)


def schedule_figure(plt, trace: dict, path: Path) -> None:
    """Each step's speed (length / duration) against time, over the scheduled speed and the
    gait each step walked; the steps the verdict judges are filled."""
    fig, ax = plt.subplots(figsize=(12, 4.5), dpi=DPI, layout="constrained")
    steps = trace["steps"]
    t = [s["t_touchdown"] for s in steps]
    ax.step([s["t_start"] for s in steps] + [t[-1]] if steps else [],
            [s["scheduled"] for s in steps] + [steps[-1]["scheduled"]] if steps else [],
            where="post", color="black", lw=1.5, label="scheduled speed")
    ax.plot(t, [s["gait_speed"] for s in steps], "x", color="tab:orange", label="gait walked")
    ax.plot(t, [s["speed"] for s in steps], "-", color="tab:blue", lw=1)
    for s in steps:
        ax.plot(s["t_touchdown"], s["speed"], "o", color="tab:blue",
                mfc="tab:blue" if s["judged"] else "white")
    ax.plot([], [], "o", color="tab:blue", label="MuJoCo step speed (filled: judged)")
    ax.set(xlabel="time [s]", ylabel="speed [m/s]",
           title=f"schedule {trace['schedule']} m/s, {trace['steps_each']} steps each")
    ax.legend(fontsize=8)
    save(plt, fig, path)
