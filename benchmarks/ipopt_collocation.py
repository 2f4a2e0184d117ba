"""The IPOPT baseline of bench_optimise: an off-the-shelf CasADi/IPOPT collocation of the same problem.

`PYTHON benchmarks/ipopt_collocation.py PROBLEM.json [SPEED …]`, PYTHON one with casadi and numpy
(casadi is no dependency of mjgait: a throwaway venv, `python -m venv V && V/bin/pip install casadi
numpy`). PROBLEM.json is what bench_optimise.py's `problem_data` writes from a config: the model's
constants (model.py's B, w, point coefficients, A; impact.py's R) and the problem's bounds. It
imports nothing of mjgait, so the whole process is CasADi's import, the NLP's build and IPOPT.

Trapezoidal direct collocation on the optimiser's grid (N − 1 intervals, N = optimiser.grid):
states q, q̇, the accelerations q̈ and torques τ as variables at the nodes, M q̈ + C q̇ + G = (0, τ)
at every node (model.py's closed forms), the heel strike in extended coordinates (impact.py) as its
KKT equations on 9 more variables; constraints 1–8 of constraints.py on the nodes: knees, clearance, torques,
rates, friction and stance load, impulse cone, lift-off, impact invariance, a free boundary's
touchdown, the trunk bound and the touchdown's vertical velocity bounds, less those of the
problem's `constraints_off`. Cost Σ trapezoidal ‖τ‖². Started from the straight line q(0) → q(T)
(free: the config's q(T) guess). With SPEEDs it solves them in turn, the first from the straight
line, each other warm-started from the nearest solved (a continuation, in continuation.py's
order: the anchor, up, then down), one NLP with T as a parameter. Prints one line a
speed: J on its grid, IPOPT's iterations and status.
"""

from __future__ import annotations

import json
import sys

import casadi as ca
import numpy as np


def _model(d: dict):
    A, B, w = (np.array(d[k]) for k in ("A", "B", "w"))
    inertia, swing = np.array(d["inertia"]), np.array(d["swing_coef"])
    m, g, r = d["total_mass"], d["gravity"], d["foot_radius"]
    Mconst = A.T @ np.diag(inertia) @ A

    def trig(q):
        th = ca.mtimes(A, q)
        return th, ca.sin(th), ca.cos(th)

    def chain_mass(s, c):
        cd = ca.mtimes(c, c.T) + ca.mtimes(s, s.T)
        return ca.mtimes([A.T, B * cd, A]) + Mconst

    def mass(q):
        _, s, c = trig(q)
        roll = r * ca.mtimes(A.T, w * c)
        M = chain_mass(s, c) + ca.mtimes(roll, ca.DM.eye(5)[0, :]) \
            + ca.mtimes(ca.DM.eye(5)[:, 0], roll.T)
        return M + m * r * r * ca.DM(np.outer(np.eye(5)[0], np.eye(5)[0]))

    def bias(q, dq):
        _, s, c = trig(q)
        v2 = ca.mtimes(A, dq) ** 2
        ct = s * ca.mtimes(B, c * v2) - c * ca.mtimes(B, s * v2)
        b = ca.mtimes(A.T, ct - g * w * s)
        return b - ca.DM.eye(5)[:, 0] * r * ca.sum1(w * s * v2)

    def reaction(q, dq, ddq):
        _, s, c = trig(q)
        dth, ddth = ca.mtimes(A, dq), ca.mtimes(A, ddq)
        fx = ca.dot(w, ddth * c - dth**2 * s) + m * r * ddq[0]
        fy = ca.dot(w, -ddth * s - dth**2 * c) + m * g
        return fx, fy

    def point_jacobian(coef, s, c):
        return ca.vertcat((coef * c).T, -(coef * s).T) @ A

    def heel_strike(q, dq_minus, sol):
        """The impact's equations K sol = rhs (impact.py) as residuals, and its parts."""
        _, s, c = trig(q)
        Mc = chain_mass(s, c)
        coupling = point_jacobian(w, s, c)
        Me = ca.blockcat([[Mc, coupling.T], [coupling, m * ca.DM.eye(2)]])
        J = point_jacobian(swing, s, c)
        J = J - ca.vertcat(r * ca.DM(A[4]).T, ca.DM.zeros(1, 5))
        E = ca.horzcat(J, ca.DM.eye(2))
        kkt = ca.blockcat([[Me, -E.T], [E, ca.DM.zeros(2, 2)]])
        P = np.zeros((7, 5))
        P[:5], P[5, 0] = np.eye(5), r
        rhs = ca.vertcat(ca.mtimes([Me, P, dq_minus]), ca.DM.zeros(2))
        return ca.mtimes(kkt, sol) - rhs, sol[:5], sol[7:9], sol[6]

    def swing_foot(q):
        _, s, c = trig(q)
        return ca.dot(swing, s), ca.dot(swing, c)

    return mass, bias, reaction, heel_strike, swing_foot


class _Constraints:
    """g with its bounds, gathered in order."""

    def __init__(self):
        self.g, self.lo, self.hi = [], [], []

    def add(self, g, lo=0.0, hi=0.0):
        g = ca.vec(g)
        self.g.append(g)
        self.lo += [lo] * g.numel()
        self.hi += [hi] * g.numel()


def build(d: dict):
    """The NLP of PROBLEM.json's dict `d`, T its parameter: per-node SX functions mapped over the
    grid (CasADi's usual form), the rest in MX; → (solver, bounds, straight line, parts)."""
    p = d["problem"]
    mass, bias, reaction, heel_strike, swing_foot = _model(d)
    R = np.array(d["R"])
    N = d["grid"]
    mu = p["mu"] * (1.0 - p["friction_margin"])
    off = set(p.get("constraints_off", ()))
    inf = np.inf
    qs, dqs, ddqs, taus = ca.SX.sym("q", 5), ca.SX.sym("dq", 5), ca.SX.sym("ddq", 5), \
        ca.SX.sym("tau", 4)
    fx, fy = reaction(qs, dqs, ddqs)
    node = ca.Function("node", [qs, dqs, ddqs, taus], [ca.vertcat(
        ca.mtimes(mass(qs), ddqs) + bias(qs, dqs) - ca.vertcat(0, taus),
        mu * fy - fx, mu * fy + fx, fy, swing_foot(qs)[1], qs[0] - qs[1] - qs[2])]).map(N)
    h = ca.SX.sym("h")
    q1, dq1, ddq1, q2, dq2, ddq2 = (ca.SX.sym(n, 5) for n in ("q1", "dq1", "ddq1", "q2", "dq2",
                                                               "ddq2"))
    defect = ca.Function("defect", [q1, dq1, ddq1, q2, dq2, ddq2, h], [ca.vertcat(
        q2 - q1 - 0.5 * h * (dq1 + dq2), dq2 - dq1 - 0.5 * h * (ddq1 + ddq2))]).map(N - 1)
    T = ca.MX.sym("T")
    free = p["boundary"] == "free"
    names = ["q", "dq", "ddq", "tau", "strike"] + (["qT"] if free else [])
    sizes = {"q": 5 * N, "dq": 5 * N, "ddq": 5 * N, "tau": 4 * N, "strike": 9, "qT": 5}
    x = ca.MX.sym("x", sum(sizes[n] for n in names))
    split = dict(zip(names, ca.vertsplit(x, np.cumsum([0] + [sizes[n] for n in names]).tolist())))
    q, dq, ddq = (ca.reshape(split[n], 5, N) for n in ("q", "dq", "ddq"))
    tau = ca.reshape(split["tau"], 4, N)
    qT = split["qT"] if free else ca.DM(p["q_final"])
    q0 = ca.mtimes(R, qT) if free else ca.DM(p["q_initial"])
    c = _Constraints()
    c.add(q[:, 0] - q0)
    c.add(q[:, -1] - qT)
    at = node(q, dq, ddq, tau)  # (12, N)
    c.add(at[:5, :])
    if "friction" not in off:
        c.add(at[5:7, :], 0.0, inf)
    if "friction" not in off or p["stance_load_min"] > 0:
        c.add(at[7, :], p["stance_load_min"], inf)
    if "clearance" not in off:
        s = np.linspace(0.0, 1.0, N)[1:-1]
        c.g.append(ca.vec(at[8, 1:-1]))
        c.lo += list(p["clearance"] * 4 * s * (1 - s))
        c.hi += [inf] * (N - 2)
    if p["trunk_lean_max"] is not None:
        c.add(at[9, :], -p["trunk_lean_max"], p["trunk_lean_max"])
    c.add(defect(q[:, :-1], dq[:, :-1], ddq[:, :-1], q[:, 1:], dq[:, 1:], ddq[:, 1:],
                 T / (N - 1)))
    strike = ca.SX.sym("strike", 9)
    qTs, dqTs = ca.SX.sym("qT", 5), ca.SX.sym("dqT", 5)
    residual, dq_plus, impulse, lift_y = heel_strike(qTs, dqTs, strike)
    sx, sy = swing_foot(qTs)
    vy = ca.mtimes(ca.jacobian(sy, qTs), dqTs)  # the swing foot's ẏ at touchdown
    impact = ca.Function("impact", [qTs, dqTs, strike], [ca.vertcat(
        residual, ca.mtimes(R, dq_plus), mu * impulse[1] - impulse[0],
        mu * impulse[1] + impulse[0], lift_y, sx - p["step_length"], sy, vy)])
    hit = impact(qT, dq[:, -1], split["strike"])
    c.add(hit[:9])
    c.add(dq[:, 0] - hit[9:14])
    if "impulse_cone" not in off:
        c.add(hit[14:16], 0.0, inf)
    if "lift_off" not in off:
        c.add(hit[16], 0.0, inf)
    if free:
        c.add(hit[17:19])
    vy_lo, vy_hi = p.get("touchdown_vy_min"), p.get("touchdown_vy_max")
    if vy_lo is not None or vy_hi is not None:
        c.add(hit[19], -inf if vy_lo is None else vy_lo, inf if vy_hi is None else vy_hi)
    weights = np.full(N, 1.0)
    weights[[0, -1]] = 0.5
    cost = T / (N - 1) * ca.dot(ca.DM(weights), ca.sum1(tau**2).T)
    lo, hi = [], []
    for name in names:
        bound = {"dq": p["dq_max"], "tau": p["tau_max"]}.get(name, inf)
        lo_v, hi_v = np.full(sizes[name], -bound), np.full(sizes[name], bound)
        if name == "q":  # knees 0 ≤ q2, q5 ≤ knee_max
            knees = np.zeros((N, 5), bool)
            knees[:, [1, 4]] = True
            lo_v[knees.reshape(-1)], hi_v[knees.reshape(-1)] = 0.0, p["knee_max"]
        lo.append(lo_v), hi.append(hi_v)
    nlp = {"x": x, "p": T, "f": cost, "g": ca.vertcat(*c.g)}
    solver = ca.nlpsol("ipopt", "ipopt", nlp, {"print_time": False, "ipopt": {
        "print_level": 0, "sb": "yes", "max_iter": 500, "tol": 1e-6}})
    guess_T = np.array(p["q_final"])
    guess_0 = R @ guess_T if free else np.array(p["q_initial"])
    q_line = guess_0[:, None] + (guess_T - guess_0)[:, None] * np.linspace(0.0, 1.0, N)
    bounds = {"lbx": np.concatenate(lo), "ubx": np.concatenate(hi), "lbg": c.lo, "ubg": c.hi}
    return solver, bounds, q_line, (N, free, guess_T, ca.Function("J", [x, T], [cost]))


def _start(q_line: np.ndarray, T: float, N: int, free: bool, qT: np.ndarray) -> np.ndarray:
    """x of the straight line (q̇ its slope, q̈ = τ = 0, the impact's solution 0)."""
    dq = np.repeat(((q_line[:, -1] - q_line[:, 0]) / T)[:, None], N, axis=1)
    parts = [q_line.T.reshape(-1), dq.T.reshape(-1), np.zeros(5 * N), np.zeros(4 * N),
             np.zeros(9)] + ([qT] if free else [])
    return np.concatenate(parts)


def main(path: str, speeds: list[float]) -> None:
    d = json.loads(open(path).read())
    solver, bounds, q_line, (N, free, qT, J) = build(d)
    p = d["problem"]
    solved: dict[float, np.ndarray] = {}
    for v in speeds or [p["speed"]]:
        T = p["step_length"] / v
        near = min(solved, key=lambda u: abs(u - v), default=None)
        x0 = _start(q_line, T, N, free, qT) if near is None else solved[near]
        sol = solver(x0=x0, p=T, **bounds)
        stats = solver.stats()
        x = solved[v] = np.array(sol["x"]).reshape(-1)
        print(f"{v:g} m/s: J = {float(J(x, T)):.2f}, {stats['iter_count']} iterations, "
              f"{stats['return_status']}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], [float(a) for a in sys.argv[2:]])
