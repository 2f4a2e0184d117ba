"""Gait: the optimised single-support trajectory, sampled uniformly and evaluable at any time.

Arrays are in the paper's coordinates (see model.py): t (N,), q, dq, ddq (N, 5), tau (N, 4) on
q2…q5. Between samples q and q̇ are cubic Hermite interpolants (of (q, q̇) and (q̇, q̈)), so the
reference is C¹ and exact at the samples. `load_run` reads a run folder's gait.yaml (its config)
and gait.npz, checked.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mjgait import config as cfg
from mjgait.physics import impact as im
from mjgait.physics import model as md
from mjgait import runio
from mjgait.design import trajectory as tj

ARRAYS = {"t": (("N",), float), "q": (("N", 5), float), "dq": (("N", 5), float),
          "ddq": (("N", 5), float), "tau": (("N", 4), float)}  # gait.npz


@dataclass(frozen=True)
class Gait:
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray

    def __post_init__(self):
        n = len(self.t)
        shapes = {"q": (n, 5), "dq": (n, 5), "ddq": (n, 5), "tau": (n, 4)}
        for key, shape in shapes.items():
            if getattr(self, key).shape != shape:
                raise ValueError(f"gait.{key} has shape {getattr(self, key).shape}, not {shape}")
        if n < 2:
            raise ValueError(f"t has {n} samples: a gait needs at least 2")
        if self.t[0] != 0:
            raise ValueError(f"t[0] = {float(self.t[0])!r}: a gait starts at t = 0")
        if np.any(np.diff(self.t) <= 0):
            i = int(np.flatnonzero(np.diff(self.t) <= 0)[0])
            raise ValueError(f"t does not increase: t[{i + 1}] = {float(self.t[i + 1])!r} ≤ "
                             f"t[{i}] = {float(self.t[i])!r}")

    @property
    def T(self) -> float:
        return float(self.t[-1])

    def sample(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q, q̇, q̈) at times t (clipped to [0, T]); shapes (..., 5)."""
        t = np.clip(np.asarray(t, dtype=float), 0.0, self.T)
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 2)
        h = self.t[i + 1] - self.t[i]
        s = ((t - self.t[i]) / h)[..., None]
        h = h[..., None]
        q = _hermite(self.q[i], self.dq[i], self.q[i + 1], self.dq[i + 1], s, h)
        dq = _hermite(self.dq[i], self.ddq[i], self.dq[i + 1], self.ddq[i + 1], s, h)
        ddq = (1 - s) * self.ddq[i] + s * self.ddq[i + 1]
        return q, dq, ddq

    def heel_strike(self, model: md.Model) -> tuple[np.ndarray, im.Impact]:
        """The heel strike at T (impact.next_state): x⁺ = (R q(T), R q̇⁺(T)) (10,), the periodic
        gait's post-impact state (its fixed point), and the impact (its impulse)."""
        return im.next_state(model, self.q[-1], self.dq[-1])

    def fixed_point(self, model: md.Model) -> np.ndarray:
        """x⁺ (10,) of heel_strike."""
        return self.heel_strike(model)[0]

    def save(self, folder: str | Path) -> None:
        runio.write_npz(Path(folder) / runio.GAIT_NPZ, t=self.t, q=self.q, dq=self.dq,
                        ddq=self.ddq, tau=self.tau)

    @classmethod
    def load(cls, folder: str | Path) -> "Gait":
        """gait.npz of `folder`, checked (runio.RunError naming the file and the array)."""
        path = Path(folder) / runio.GAIT_NPZ
        try:
            return cls(**runio.read_npz(path, ARRAYS))
        except ValueError as err:
            raise runio.RunError(f"{path}: {err}") from None


def load_run(folder: str | Path) -> tuple[cfg.Config, Gait, dict]:
    """(config, gait, gait.yaml's record) of a run folder, every part checked."""
    path = Path(folder) / runio.GAIT_YAML
    record = runio.read_yaml(path)
    try:
        config = cfg.from_dict(runio.need(record, "config", path, dict))
    except cfg.ConfigError as err:
        raise cfg.ConfigError(f"{path}: config: {err}") from None
    return config, Gait.load(folder), record


def _hermite(p0, m0, p1, m1, s, h):
    """Cubic Hermite on one interval of length h, s ∈ [0, 1]."""
    s2, s3 = s * s, s * s * s
    return ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * m0
            + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * m1)


def from_solution(model, lay, problem, x, samples: int = 1001) -> "Gait":
    """The gait of decision vector x, sampled densely (`exact`: q1 by RK4 on the fine grid)."""
    t, q, dq, ddq = tj.dense_motion(model, lay, problem, x, samples)
    tau = md.inverse_dynamics(model, q, dq, ddq)[:, 1:]
    return Gait(t=t, q=q, dq=dq, ddq=ddq, tau=tau)
