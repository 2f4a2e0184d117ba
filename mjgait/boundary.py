"""Constraint 1's boundary configurations must describe a periodic step (Table 4 does)."""

from __future__ import annotations

import numpy as np

from mjgait import model as md
from mjgait.impact import relabel

TOL = 1e-3  # rad and m: Table 4 is printed to 4 decimals


def periodicity_error(robot, p) -> str | None:
    """Why `p`'s boundary configurations are not one periodic step of `robot`, or None: the swing
    foot must be on the ground at t = 0 and T, a step length apart, and relabel(q(T)) = q(0)."""
    model = md.build(robot)
    q0, qT = np.array(p.q_initial), np.array(p.q_final)
    for key, q in (("q_initial", q0), ("q_final", qT)):
        height = md.points(model, q)[md.POINTS.index("swing_foot"), 1]
        if abs(height) > TOL:
            return (f"problem.{key} = {q.tolist()}: the swing foot is {height:+.4f} m off the "
                    "ground; a step must start and end with both feet on it")
    x_end = md.points(model, qT)[md.POINTS.index("swing_foot"), 0]
    if abs(x_end - p.step_length) > TOL:
        return (f"problem.q_final = {qT.tolist()}: the swing foot lands at x = {x_end:.4f} m, "
                f"not at the step length {p.step_length} m")
    gap = relabel(qT) - q0
    if np.abs(gap).max() > TOL:
        return (f"problem.q_final = {qT.tolist()}: not periodic, relabel(q_final) − q_initial = "
                f"{np.round(gap, 4).tolist()} (relabel: q1' = θ5, q2' = q5, q3' = −q4, "
                "q4' = −q3, q5' = q2)")
    return None
