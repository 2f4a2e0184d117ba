"""The boundary configurations of a step: is (q(0), q(T)) one periodic step, and a first guess.
A `transition` step (transition.py) need not be periodic, only one step: both feet down.

A step starts and ends with both feet on the ground, the swing foot landing a step length ahead,
and relabelling the end gives the start: q(0) = R q(T) (constraint 1). `fixed` boundaries come
from the config (Table 4) and are checked here, where the physics is; `free` ones are found by
the optimiser from `guess` and checked the same way in the dense report.
"""

from __future__ import annotations

import numpy as np

from mjgait.physics import model as md
from mjgait.config import ConfigError, Problem, Robot
from mjgait.physics.impact import relabel

TOL = 1e-3  # rad and m: Table 4 is printed to 4 decimals
_KNEE_GUESS = 0.3  # rad, both knees of the symmetric-stance guess
_TRUNK_GUESS = 0.1  # rad, trunk lean θ3 of the guess (forward)


def placement_error(model: md.Model, q0, qT, step_length: float,
                    names=("problem.q_initial", "problem.q_final")) -> str | None:
    """Why (q0, qT) is not one step of length `step_length`, or None: the swing foot on the
    ground at t = 0 and T, landing a step length ahead. `names` label q0, qT."""
    q0, qT = np.asarray(q0, dtype=float), np.asarray(qT, dtype=float)
    foot = md.POINTS.index("swing_foot")
    for key, q in zip(names, (q0, qT)):
        height = md.swing_height(model, q)
        if abs(height) > TOL:
            return (f"{key} = {q.tolist()}: the swing foot is {height:+.4f} m off the "
                    "ground; a step must start and end with both feet on it")
    x_end = md.points(model, qT)[foot, 0]
    if abs(x_end - step_length) > TOL:
        return (f"{names[1]} = {qT.tolist()}: the swing foot lands at x = {x_end:.4f} m, "
                f"not at the step length {step_length} m")
    return None


def periodicity_error(model: md.Model, q0, qT, step_length: float,
                      names=("problem.q_initial", "problem.q_final")) -> str | None:
    """Why (q0, qT) is not one periodic step of length `step_length`, or None: `placement_error`
    and relabel(qT) = q0. `names` label q0, qT."""
    error = placement_error(model, q0, qT, step_length, names)
    if error:
        return error
    q0, qT = np.asarray(q0, dtype=float), np.asarray(qT, dtype=float)
    gap = relabel(qT) - q0
    if np.abs(gap).max() > TOL:
        return (f"{names[1]} = {qT.tolist()}: not periodic, relabel({names[1].split('.')[-1]}) − "
                f"{names[0].split('.')[-1]} = {np.round(gap, 4).tolist()} (relabel: q1' = θ5, "
                "q2' = q5, q3' = −q4, q4' = −q3, q5' = q2)")
    return None


def check(robot: Robot, p: Problem) -> None:
    """ConfigError naming the key if a `fixed` boundary is not one periodic step of `robot`, or
    a `transition` one not one step (both feet down, a step length apart)."""
    error = None
    if p.boundary == "fixed":
        error = periodicity_error(md.build(robot), p.q_initial, p.q_final, p.step_length)
    elif p.boundary == "transition":
        error = placement_error(md.build(robot), p.q_initial, p.q_final, p.step_length)
    if error:
        raise ConfigError(error)


def symmetric_stance(model: md.Model, step_length: float, knee: float = _KNEE_GUESS,
                     trunk: float = _TRUNK_GUESS) -> np.ndarray:
    """q(T) with both legs bent forward by `knee`, their chords (foot to hip) leaning ±ψ, feet
    at (0, 0) and (step_length, 0), trunk at θ3 = `trunk`. Chord c² = l1² + l2² + 2 l1 l2
    cos(knee), ψ = asin(L / 2c); each tibia leans β = asin(l2 sin(knee)/c) ahead of its chord."""
    l1, l2 = model.length[0], model.length[1]
    chord = np.sqrt(l1**2 + l2**2 + 2 * l1 * l2 * np.cos(knee))
    if step_length >= 2 * chord:
        raise ConfigError(f"problem.step_length = {step_length!r}: the legs reach at most "
                          f"{2 * chord:.3f} m with knees bent by {knee} rad")
    psi, beta = np.arcsin(step_length / (2 * chord)), np.arcsin(l2 * np.sin(knee) / chord)
    th = np.array([psi + beta, psi + beta - knee, trunk, beta - psi - knee, beta - psi])
    return np.array([th[0], th[0] - th[1], th[1] - th[2], th[2] - th[3], th[4] - th[3]])


def guess(model: md.Model, p: Problem) -> np.ndarray:
    """The starting q(T) of a free boundary: q_final, else R q_initial, else a symmetric stance."""
    if p.q_final is not None:
        return np.array(p.q_final, dtype=float)
    if p.q_initial is not None:
        return relabel(np.array(p.q_initial, dtype=float))
    return symmetric_stance(model, p.step_length)


def place(model: md.Model, q, step_length: float, iterations: int = 5) -> np.ndarray:
    """q moved least (Gauss–Newton, minimum-norm steps) so the swing foot is at (step_length, 0):
    a configuration between two steps' ends made one step's end again."""
    q = np.array(q, dtype=float)
    coef = model.point_coef[md.POINTS.index("swing_foot")]
    for _ in range(iterations):
        gap = md.points(model, q)[md.POINTS.index("swing_foot")] - [step_length, 0.0]
        q -= np.linalg.pinv(md.point_jacobian(coef, q)) @ gap
    return q
