"""rrlog: an .rrd written from a small fake gait and simulation reads back with every entity and
the right number of rows; `rerun rrd verify` accepts it."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from mjgait.physics import model as md
from mjgait.io import rrlog
from mjgait.config import load
from mjgait.design.gait import Gait

N, K, DT = 101, 300, 0.002  # gait samples; simulation samples, s
FRAME_EVERY = 5  # samples between drawn walkers: rrlog.ROBOT_DT = 10 ms at DT = 2 ms
FRAMES = 61  # walkers drawn: at 0, 10, …, 590 ms of the 598 ms log, and its last sample


@dataclass(frozen=True)
class FakeSim:
    """The fields of simulate's SimResult that rrlog reads."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    tau: np.ndarray
    foot_force: np.ndarray
    stance: np.ndarray
    stance_foot: np.ndarray
    swing_height: np.ndarray
    impact_t: np.ndarray
    impact_state: np.ndarray
    steps: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)


def fake_gait(problem) -> Gait:
    """A straight-line interpolation of the problem's end configurations, N samples."""
    T = problem.step_length / problem.speed
    t = np.linspace(0.0, T, N)
    q0, q1 = np.array(problem.q_initial), np.array(problem.q_final)
    q = q0 + (q1 - q0) * (t / T)[:, None]
    dq = np.broadcast_to((q1 - q0) / T, q.shape).copy()
    return Gait(t=t, q=q, dq=dq, ddq=np.zeros_like(q), tau=np.sin(np.arange(4) + 5 * t[:, None]))


def fake_sim(model, gait, samples: int = K, dt: float = DT) -> FakeSim:
    """The gait repeated step after step with noise; leg a and b alternate; one step per T."""
    T = gait.T
    ts = np.arange(samples) * dt
    phase = ts % T
    stance = (ts // T).astype(int) % 2
    q_ref, dq_ref, _ = gait.sample(phase)
    rng = np.random.default_rng(0)
    weight = model.total_mass * model.gravity
    force = np.zeros((samples, 2, 2))
    force[np.arange(samples), stance] = np.stack(
        [0.2 * weight * np.sin(ts), np.full(samples, weight)], -1)
    force[:5, :, 1] = 0.0  # no normal force: the friction ratio is undefined there
    swing = 1 - stance
    force[100:110, swing[100:110]] = (0.05 * weight, 0.1 * weight)  # double support: 0.5
    force[110:120, swing[110:120]] = (0.4, 0.5)  # a touch below 1 N: not loaded
    impact_t = np.arange(1, int(ts[-1] // T) + 2) * T
    impact_t[-1] = min(impact_t[-1], ts[-1])
    steps = [{"step": i, "t_start": i * T, "t_end": impact_t[i],  # times: not plotted
              "step_error": 0.1 / (i + 1), "length": 0.5,  # keys that metrics.per_step writes
              "duration": T, "friction_peak": 0.3, "clearance": 0.01}
             for i in range(len(impact_t))]
    steps[0]["verdict"] = "ok"  # not a number: not logged
    if len(steps) > 1:  # missing, None, NaN and bool values
        steps[1] = {"step": 1, "step_error": 0.05, "length": None, "duration": 0.1,
                    "friction_peak": float("nan"), "fell": False}
    return FakeSim(
        t=ts, q=q_ref + 0.01 * rng.standard_normal((samples, 5)), dq=dq_ref, q_ref=q_ref,
        dq_ref=dq_ref, tau=rng.standard_normal((samples, 4)), foot_force=force, stance=stance,
        stance_foot=np.stack([0.5 * (ts // T), np.zeros(samples)], -1),
        swing_height=0.05 * np.sin(np.pi * phase / T), impact_t=impact_t,
        impact_state=rng.standard_normal((len(impact_t), 10)), steps=steps,
        summary={"steps": len(steps), "mu": 0.7, "verdict": "walks"})


@pytest.fixture(scope="module")
def setup():
    config = load("rabbit")
    model = md.build(config.robot)
    gait = fake_gait(config.problem)
    return model, gait, fake_sim(model, gait)


@pytest.fixture(scope="module")
def rrd(setup, tmp_path_factory):
    model, gait, sim = setup
    path = tmp_path_factory.mktemp("run") / "sim.rrd"
    rrlog.write_rrd(path, model, gait, sim)
    return path


def test_entities_and_row_counts(setup, rrd):
    _, gait, sim = setup
    rows = rrlog.read_entities(rrd)
    expected = {f"gait/{kind}/{leaf}{i}": N for kind, leaf, n in
                (("q", "q", 5), ("dq", "dq", 5), ("tau", "tau", 4)) for i in range(1, n + 1)}
    expected |= {"gait/robot/links": N, "gait/robot/joints": N}
    for kind, leaf, n in (("q", "q", 5), ("q_ref", "q", 5), ("dq", "dq", 5),
                          ("dq_ref", "dq", 5), ("tau", "tau", 4)):
        expected |= {f"sim/{kind}/{leaf}{i}": K for i in range(1, n + 1)}
    expected |= {f"sim/contact/{foot}/{c}": K for foot in ("foot_a", "foot_b")
                 for c in ("fx", "fz")}
    expected |= {"sim/contact/friction_ratio": K, "sim/stance": K, "sim/swing_height": K,
                 "sim/orbit/q": K, "sim/orbit/dq": K,
                 "sim/contact/mu": 2, "sim/impacts": len(sim.impact_t), "sim/summary": 1,
                 "world/ground": 1, "/": 1}
    # per-step: only finite numbers are logged, per key
    expected |= {"sim/steps/step_error": 2, "sim/steps/duration": 2,
                 "sim/steps/length": 1, "sim/steps/friction_peak": 1,
                 "sim/steps/clearance": 1, "sim/steps/fell": 1}
    frames = FRAMES
    expected |= {"sim/robot/links": frames, "sim/robot/joints": frames, "sim/robot/follow": frames}
    missing = {k: v for k, v in expected.items() if rows.get(k) != v}
    assert not missing, {k: (v, rows.get(k)) for k, v in missing.items()}
    assert set(rows) == set(expected), set(rows) ^ set(expected)


def test_every_sample_of_the_walker(setup, tmp_path):
    model, gait, sim = setup
    path = tmp_path / "all.rrd"
    rrlog.write_rrd(path, model, gait, sim, robot_dt=None)
    assert rrlog.read_entities(path)["sim/robot/links"] == K


def test_walker_drawn_in_the_world(setup, rrd):
    """Every drawn frame: the six points at model.points + stance foot, in the plane y = 0, of
    the samples at each 10 ms and the last one."""
    model, _, sim = setup
    drawn = np.array(rrlog.read_rows(rrd, "sim/robot/joints", "Points3D:positions"))
    idx = np.append(np.arange(0, K, FRAME_EVERY), K - 1)
    assert len(idx) == FRAMES
    expected = md.points(model, sim.q[idx]) + sim.stance_foot[idx, None, :]
    np.testing.assert_allclose(drawn[..., [0, 2]], expected, atol=1e-6)
    np.testing.assert_allclose(drawn[..., 1], 0.0)


def _scalars(path, entity) -> np.ndarray:
    return np.array([row[0] for row in rrlog.read_rows(path, entity, "Scalars:scalars")])


def test_values_round_trip(setup, rrd):
    model, gait, sim = setup
    np.testing.assert_array_equal(_scalars(rrd, "sim/q/q3"), sim.q[:, 2])
    np.testing.assert_array_equal(_scalars(rrd, "sim/q_ref/q3"), sim.q_ref[:, 2])
    np.testing.assert_array_equal(_scalars(rrd, "sim/tau/tau4"), sim.tau[:, 3])
    np.testing.assert_array_equal(_scalars(rrd, "sim/contact/foot_b/fz"), sim.foot_force[:, 1, 1])
    np.testing.assert_array_equal(_scalars(rrd, "gait/dq/dq2"), gait.dq[:, 1])
    np.testing.assert_array_equal(_scalars(rrd, "sim/steps/step_error"), [0.1, 0.05])


def test_friction_ratio_of_the_loaded_feet(setup, rrd):
    """max |Fx|/Fz over the feet with Fz > 1 N; undefined (NaN) with neither loaded."""
    _, _, sim = setup
    ratio = _scalars(rrd, "sim/contact/friction_ratio")
    expected = []
    for fa, fb in sim.foot_force:
        loaded = [abs(fx) / fz for fx, fz in (fa, fb) if fz > 1.0]
        expected.append(max(loaded) if loaded else np.nan)
    np.testing.assert_allclose(ratio, expected)
    assert np.isnan(ratio[:5]).all() and np.allclose(ratio[100:110], 0.5)
    assert sim.stance.min() == 0 and sim.stance.max() == 1  # both feet take the stance


def test_gait_only_and_atomic(setup, tmp_path):
    model, gait, _ = setup
    path = tmp_path / "gait.rrd"
    rrlog.write_rrd(path, model, gait)
    rows = rrlog.read_entities(path)
    assert rows["gait/q/q1"] == N and not any(k.startswith("sim/") for k in rows)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["gait.rrd"]  # no temporary left




def test_main_prints_entities(rrd, capsys):
    assert rrlog.main([str(rrd)]) == 0
    lines = capsys.readouterr().out.splitlines()
    rows = dict(line.split() for line in lines[1:])
    assert rows == {k: str(v) for k, v in rrlog.read_entities(rrd).items()}
    assert rows["sim/q/q1"] == str(K) and lines[0] == f"{rrd}: {len(rows)} entities"


RERUN = Path(sys.executable).parent / "rerun"  # rerun-sdk's CLI, beside this interpreter


def test_rerun_verifies(rrd):
    assert RERUN.is_file(), f"rerun-sdk installs its CLI at {RERUN}"
    result = subprocess.run([str(RERUN), "rrd", "verify", str(rrd)], capture_output=True,
                            text=True, timeout=120)
    assert result.returncode == 0, result.stdout + result.stderr


class _Failed(Exception):
    """The failure test_a_failed_write_keeps_the_old_file makes."""


def _fail(*args):
    raise _Failed


def test_a_failed_write_keeps_the_old_file(setup, tmp_path, monkeypatch):
    model, gait, sim = setup
    path = tmp_path / "sim.rrd"
    rrlog.write_rrd(path, model, gait)
    before = path.read_bytes()
    with monkeypatch.context() as patch:  # fails once the gait and most of the walk are logged
        patch.setattr(rrlog, "_log_steps", _fail)
        with pytest.raises(_Failed):
            rrlog.write_rrd(path, model, gait, sim)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sim.rrd"]


def test_contact_force_axis_leaves_out_the_heel_strikes(setup):
    """The contact-force view is scaled to single support: a kN impact spike at a stance change
    (and the 10 ms after it) does not set the axis."""
    _, _, sim = setup
    force = np.array(sim.foot_force, dtype=float)
    change = int(np.flatnonzero(np.diff(sim.stance))[0])
    force[change] = (-9000.0, 9000.0)  # the heel strike's first physics step
    force[change + 1:change + 5] = (-5000.0, 5000.0)  # the impact, within 10 ms of the change
    spiked = dataclasses.replace(sim, foot_force=force)
    lo, hi = rrlog._force_range(spiked)
    start = np.concatenate([[0.0], sim.t[1:][np.diff(sim.stance) != 0]])  # each stance's start
    since = sim.t - start[np.searchsorted(start, sim.t, side="right") - 1]
    single = np.asarray(sim.foot_force)[since > 0.01]
    assert lo <= single.min() and single.max() <= hi, (lo, hi)  # single support in view
    assert hi - lo <= 2 * (single.max() - single.min()), (lo, hi)  # the spike is not
