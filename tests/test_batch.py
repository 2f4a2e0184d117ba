"""The compiled loop (engine.py): its walk is reproducible bit for bit, a walk does not depend on
what walked before it in the process (a campaign's worker walks case after case), and what it reads
from the walker's sensors is what MuJoCo's own contact functions say."""

from __future__ import annotations

import hashlib
from pathlib import Path

from test_regression import versions

import mujoco
import numba
import numpy as np
import pytest

from mjgait.sim import disturb, mjcf
from mjgait.sim import simulate as sm
from mjgait.design.gait import Gait

BASELINE = Path(__file__).parent / "baseline"
D = disturb.Disturbance
# sha256 of (t, qpos, qvel, ctrl, foot_force, impact_state, physics) of the default 20-step walk
# of tests/baseline/gait.npz (perturb 0 and 0.1), by what its rounding depends on: (mujoco,
# numba, machine). The loop's arithmetic is its own (numba, no BLAS), and the reference a nominal
# walk reaches is elementwise numpy (up to reach.GRACE past the touchdown), so numpy's kernel does
# not enter. On an intended change of the loop, print digest(...) for each key and paste it here
# (last: issue 28's default controller, the regulator and the friction guard on, the lean
# blended over its step).
DIGESTS = {
    ("4.1.0", "0.68.1", "x86_64"): {
        0.0: "d10e582259ac4027146179b73e28e4e5e50b6ef720d0a22190f378a3f1b8c4d7",
        0.1: "3aaa7fa80fa5831eacfb8a25bf0504723b39fee3d3c1c936c91789ad6402c04b"},
}


def digest_key() -> tuple:
    return versions()["mujoco"], numba.__version__, versions()["machine"]


@pytest.fixture(scope="module")
def gait() -> Gait:
    return Gait.load(BASELINE)


def digest(result: sm.SimResult) -> str:
    h = hashlib.sha256()
    for key in ("t", "qpos", "qvel", "ctrl", "foot_force", "impact_state", "physics"):
        h.update(np.ascontiguousarray(getattr(result, key)).tobytes())
    return h.hexdigest()


@pytest.mark.parametrize("perturb", [0.0, 0.1])
def test_the_loop_is_bit_identical_to_before(rabbit, gait, perturb):
    key = digest_key()
    if key not in DIGESTS:
        pytest.skip(f"no digest for (mujoco, numba, machine) = {key}; recorded for "
                    f"{sorted(DIGESTS)}. test_regression.py compares the figures everywhere")
    walk = sm.simulate(rabbit, gait, perturb=perturb, progress=False)
    assert digest(walk) == DIGESTS[key][perturb]


REPEATED = D(push=10.0, noise=0.001, noise_seed=1)
OTHERS = [D(push=-20.0), D(mu=0.45), D(mass_scale=1.4), D(step_height=-0.03),
          D(step_height=0.01), D(delay=0.002), D(noise=0.001, noise_seed=2),
          D(basin_radius=0.1, basin_seed=3)]


def test_a_walk_is_the_same_after_other_walks(rabbit, gait):
    """A pushed walk with encoder noise, after walks of other disturbances (a recovery step, the
    reach, a delay, other noise; each through the same cached controller), is the walk before
    them, bit for bit."""
    def walk(disturbance):
        return sm.simulate(rabbit, gait, steps=4, disturbance=disturbance, progress=False)

    before = walk(REPEATED)
    others = [walk(d) for d in OTHERS]
    after = walk(REPEATED)
    for key in sm.NPZ_FIELDS:
        assert np.array_equal(getattr(before, key), getattr(after, key)), key
    assert before.summary == after.summary and before.xml == after.xml
    for d, other in zip(OTHERS, others):
        n = min(len(other.qpos), len(before.qpos))
        assert np.abs(other.qpos[:n] - before.qpos[:n]).max() > 1e-3, d


def _contact_forces(m, d) -> np.ndarray:
    """World (Fx, Fz) on each foot from mj_contactForce over d.contact, (2, 2)."""
    feet = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{s}") for s in mjcf.STANCES]
    out, f6 = np.zeros((2, 2)), np.zeros(6)
    for i in range(d.ncon):
        con = d.contact[i]
        for leg, gid in enumerate(feet):
            if gid in (con.geom1, con.geom2):
                mujoco.mj_contactForce(m, d, i, f6)
                world = con.frame.reshape(3, 3).T @ f6[:3]  # on geom2, from geom1
                out[leg] += (world if con.geom2 == gid else -world)[[0, 2]]
    return out


def test_the_sensed_forces_and_feet_are_mujocos_contacts(rabbit, gait):
    """The loop's samples (from the sensors) in the impacts and in single support: each
    state forwarded again gives the same foot forces by mj_contactForce, and the stance foot
    where MuJoCo puts the geom."""
    walk = sm.simulate(rabbit, gait, steps=3, progress=False)
    m = mujoco.MjModel.from_xml_string(walk.xml)
    d = mujoco.MjData(m)
    impact = np.zeros(len(walk.t), bool)
    for t0, t1 in zip(walk.touchdown_t, walk.impact_t):
        impact |= (walk.t >= t0) & (walk.t < t1)
    rows = np.concatenate([np.flatnonzero(~impact)[::25], np.flatnonzero(impact)])
    for k in rows:
        d.qpos[:], d.qvel[:], d.ctrl[:] = walk.qpos[k], walk.qvel[k], walk.ctrl[k]
        mujoco.mj_forward(m, d)
        assert np.allclose(_contact_forces(m, d), walk.foot_force[k], atol=1e-6), k
        foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{mjcf.STANCES[walk.stance[k]]}")
        assert np.allclose(d.geom_xpos[foot, [0, 2]], walk.stance_foot[k], atol=1e-12)
    assert (~impact).sum() > 500 and impact[rows].sum() > 10  # single support and impacts
