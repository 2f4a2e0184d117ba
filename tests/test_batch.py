"""The fast path against the plain one: batchctl.py against control.py on random states, batch.py
against simulate.simulate on disturbed walks, batchmates that change nothing, and the plain
loop bit-identical to before issue 8 (its digest, where one is recorded for the versions; over 20
steps on every platform: tests/test_regression.py::test_the_engine_matches_the_plain_loop)."""

from __future__ import annotations

import hashlib
from pathlib import Path

from test_regression import versions

import numpy as np
import pytest

from mjgait.sim import batch, control
from mjgait.sim import batchctl as bc
from mjgait.sim import disturb
from mjgait.physics import model as md
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

BASELINE = Path(__file__).parent / "baseline"
D = disturb.Disturbance
# sha256 of (t, qpos, qvel, ctrl, foot_force, impact_state, physics) of the default 20-step walk
# of tests/baseline/gait.npz (perturb 0 and 0.1), by what its rounding depends on: (mujoco, numpy,
# machine, numpy's OpenBLAS kernel). Measured on an AMD EPYC (2026-05): each of mujoco 4.0.1 and
# 4.1.0 gives its own, and so does each kernel (OPENBLAS_CORETYPE=Sandybridge or Prescott on
# 4.1.0: two more pairs). On an intended change of the plain loop, print digest(...) for each key
# and paste it here.
DIGESTS = {
    ("4.1.0", "2.4.6", "x86_64", "Haswell"): {
        0.0: "4082444be4b0c730711f9b969a4f762d2f9ce231018ea0011efc9f679a6802e2",
        0.1: "088ed92f4afb2cadca0b4a4d361f81e472c091df9f449e1eb027ba9e97c00e6a"},
    ("4.0.1", "2.4.6", "x86_64", "Haswell"): {
        0.0: "db268b971a3ac991d4cd8390b0c22a2240b4895cefb018e67779f093eaf9abf5",
        0.1: "ee660ab895e49cd73161058931f34fb07453c0ab6cd98b5d6ded864f443b4ba2"},
}


def digest_key() -> tuple:
    v = versions()
    return v["mujoco"], v["numpy"], v["machine"], v["blas"]


@pytest.fixture(scope="module")
def gait() -> Gait:
    return Gait.load(BASELINE)


def digest(result: sm.SimResult) -> str:
    h = hashlib.sha256()
    for key in ("t", "qpos", "qvel", "ctrl", "foot_force", "impact_state", "physics"):
        h.update(np.ascontiguousarray(getattr(result, key)).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("perturb", [0.0, 0.1])
def test_plain_loop_is_bit_identical_to_before(rabbit, gait, perturb):
    key = digest_key()
    if key not in DIGESTS:
        pytest.skip(f"no digest for (mujoco, numpy, machine, BLAS) = {key}; recorded for "
                    f"{sorted(DIGESTS)}. test_regression.py compares engine and plain loop here")
    walk = sm.simulate(rabbit, gait, perturb=perturb, progress=False)
    assert digest(walk) == DIGESTS[key][perturb]


@pytest.mark.parametrize("clock", ["phase", "time"])
def test_batched_controller_matches_the_single_state_one(rabbit, gait, clock):
    model = md.build(rabbit.robot)
    ctl = control.controller(model, gait, sm.gains(rabbit), clock)
    tab = bc.tables(ctl)
    rng = np.random.default_rng(1)
    n = 120
    q, dq, _ = gait.sample(rng.uniform(-0.1, gait.T + 0.1, n))  # ends included: the extrapolation
    q, dq = q + rng.normal(0, 0.05, q.shape), dq + rng.normal(0, 0.3, dq.shape)
    t0, t = rng.uniform(0, 0.5, n), rng.uniform(-0.05, 0.6, n)
    corr = bc.correction(ctl, tab, q, dq, t0)
    corr.s0[::3] = corr.s1[::3] = 0.0  # some rows without a correction
    cmd = bc.command(ctl, tab, q, dq, t, corr)
    for i in range(n):
        one = control.correction(ctl, q[i], dq[i], t0[i])
        if i % 3 == 0:
            one = control.NO_CORRECTION
        else:
            assert np.allclose(one.y0, corr.y0[i], rtol=1e-13, atol=1e-13)
        ref = control.command(ctl, q[i], dq[i], t[i], one)
        assert np.allclose(ref.tau, cmd.tau[i], rtol=1e-11, atol=1e-9), i
        assert ref.saturated == cmd.saturated[i]
        assert np.allclose(ref.q_ref, cmd.q_ref[i], rtol=1e-13, atol=1e-13)
        assert np.allclose(ref.dq_ref, cmd.dq_ref[i], rtol=1e-12, atol=1e-12)


WALKS = [batch.Walk(), batch.Walk(perturb=0.1), batch.Walk(D(push=10.0)),
         batch.Walk(D(push=-20.0)), batch.Walk(D(mu=0.45)), batch.Walk(D(mass_scale=1.4)),
         batch.Walk(D(step_height=-0.03)), batch.Walk(D(step_height=0.01)),
         batch.Walk(D(delay=0.002)), batch.Walk(D(basin_radius=0.1, basin_seed=3))]


@pytest.fixture(scope="module")
def fast(rabbit, gait):
    return batch.walk(rabbit, gait, WALKS, steps=4)


@pytest.mark.parametrize("i", range(len(WALKS)))
def test_fast_walk_matches_the_plain_loop(rabbit, gait, fast, i):
    """Four steps (the disturbed step 3 and after): the same samples, events and verdict, the
    states to rounding (the walk amplifies rounding ~4× a step, so not over 20 steps)."""
    w = WALKS[i]
    plain = sm.simulate(rabbit, gait, steps=4, perturb=w.perturb, disturbance=w.disturbance,
                        progress=False)
    r = fast[i]
    assert np.array_equal(plain.t, r.t) and np.array_equal(plain.stance, r.stance)
    assert np.abs(plain.qpos - r.qpos).max() < 1e-7
    assert np.abs(plain.foot_force - r.foot_force).max() < 3e-3  # N, of ~400: rounding × k ≈ m/tc²
    assert np.allclose(plain.touchdown_t, r.touchdown_t, atol=1e-10)
    assert np.allclose(plain.physics, r.physics, atol=1e-6)
    assert plain.summary["passed"] == r.summary["passed"]
    assert plain.summary["verdict"] == r.summary["verdict"]
    assert plain.xml == r.xml


def test_a_walker_does_not_depend_on_its_batchmates(rabbit, gait, fast):
    """The pushed walker alone and among nine others: the same samples and events, the states to
    rounding. Not bit for bit: numpy's BLAS kernels (OpenBLAS picks one per processor) may sum a
    batched product of 10 rows in another order than of 1, and the walk amplifies rounding ~4× a
    step (Haswell's does, measured). A batchmate that leaked into a walker (a shared buffer, a
    wrong row) moves it by far more than these bounds: the other walks differ from it by
    centimetres within the 4 steps."""
    alone = batch.walk(rabbit, gait, [WALKS[2]], steps=4)[0]
    assert np.array_equal(alone.t, fast[2].t) and np.array_equal(alone.stance, fast[2].stance)
    assert np.allclose(alone.touchdown_t, fast[2].touchdown_t, atol=1e-10)
    # bounds ~100× the differences measured on mujoco 4.1.0, numpy 2.4.6, Haswell kernel:
    # qpos 6e-13, qvel 6e-10, ctrl 7e-9 N·m, foot force 1.3e-5 N, impact state 6e-13, physics 4e-11
    for key, atol in (("qpos", 1e-10), ("qvel", 1e-7), ("ctrl", 1e-6), ("foot_force", 2e-3),
                      ("impact_state", 1e-10), ("physics", 1e-8)):
        assert np.allclose(getattr(alone, key), getattr(fast[2], key), rtol=0, atol=atol), key
    assert np.abs(fast[1].qpos[:len(alone.qpos)] - alone.qpos[:len(fast[1].qpos)]).max() > 1e-3