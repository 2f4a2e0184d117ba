"""The gait library (continuation over speeds, run folders, library.yaml) and speed schedules in
MuJoCo (gait changes at heel strikes): against issue 9's free-trajectory optimum J*, the
single-gait simulator bit for bit, and the schedule's own measure of speed."""

from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from mjgait import cli, runio
from mjgait.design import continuation
from mjgait.campaigns import library, schedule
from mjgait.io import rrlog
from mjgait import config as cfg
from mjgait.design import optimise as op
from mjgait.design import gait as gt
from mjgait.sim import simulate as sm

J_STAR = {0.9: 764.3, 1.0: 1033.3, 1.1: 1357.8}  # N²·m²·s, issue 9 (L = 0.5 m)


def test_speeds_order_and_secant_predictor():
    v = continuation.speeds(0.5, 1.4, 10)
    assert v[0] == 0.5 and v[3] == 0.8 and v[-1] == 1.4
    assert continuation.order(v, 1.0) == [5, 6, 7, 8, 9, 4, 3, 2, 1, 0]
    line = {0.8: np.array([1.0, 2.0]), 0.9: np.array([2.0, 4.0])}  # x affine in v: exact
    x, origin = continuation.predictor(1.1, line)
    assert np.allclose(x, [4.0, 8.0]) and "secant" in origin
    x, origin = continuation.predictor(0.85, {0.9: np.array([2.0, 4.0])})
    assert np.array_equal(x, [2.0, 4.0]) and "secant" not in origin


@pytest.fixture(scope="module")
def free_library(tmp_path_factory):
    out = tmp_path_factory.mktemp("lib") / "free"
    return out, library.build("rabbit-free", out, "0.9:1.1:3", simulate=False, progress=False)


def test_library_gaits_reach_the_free_trajectory_optimum(free_library):
    out, record = free_library
    assert record["failed"] == [] and [r["speed"] for r in record["gaits"]] == [0.9, 1.0, 1.1]
    for row in record["gaits"]:
        assert row["feasible"] and row["J"] <= 1.03 * J_STAR[row["speed"]]
        config, gait, rec = gt.load_run(out / row["folder"])  # a normal run folder
        assert config.problem.speed == row["speed"] and abs(gait.T - 0.5 / row["speed"]) < 1e-12
        assert rec["continuation"]["start"] == row["origin"]
        load = rec["constraints"]["normal_force_min"]  # the config's stance-load bound, met
        assert load["bound"] == config.problem.stance_load_min > 0
        assert load["value"] >= load["bound"] - 1.0, load
    anchor, warm = record["gaits"][1], record["gaits"][0]
    assert "anchor" in anchor["origin"] and "warm start" in warm["origin"]
    stages = runio.read_yaml(out / warm["folder"] / runio.GAIT_YAML)["stages"]
    assert [s["method"] for s in stages] == ["slsqp"]  # level 1 skipped for a warm start
    assert "Gauss–Newton" in stages[0]["contribution"]["scaling"]
    assert (out / library.FIGURE).stat().st_size > 10_000


@pytest.mark.parametrize("argv, says", [
    (["--speeds", "1.4:0.5:10"], "LO ≤ HI"), (["--speeds", "0.5:1.4"], "LO:HI:N"),
    (["--speeds", "0.5:1.4:0"], "N must be"), (["--workers", "0"], "positive whole"),
    (["--cluster", "localhost"], "tcp://HOST:PORT")])
def test_bad_library_arguments_write_nothing(argv, says, tmp_path, capsys):
    out = tmp_path / "lib"
    with pytest.raises(SystemExit) if argv[0] == "--workers" else _no_raise() as _:
        code = cli.main(["library", "rabbit-free", "--out", str(out), "--no-simulate", *argv])
        assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and says in err and not out.exists()


class _no_raise:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def test_library_is_not_overwritten_silently(free_library, capsys):
    out, _ = free_library
    assert cli.main(["library", "rabbit-free", "--out", str(out), "--no-simulate"]) == 2
    assert "--force" in capsys.readouterr().err


def test_a_plan_of_one_gait_is_the_single_gait_walk_bit_for_bit(free_library):
    out, record = free_library
    config, gait, _ = gt.load_run(out / record["gaits"][1]["folder"])
    config = dataclasses.replace(config, simulation=dataclasses.replace(
        config.simulation, speed_gain=0.0))  # a schedule's steps are its gaits': no regulator
    one = sm.simulate(config, gait, steps=4, progress=False)
    plan = sm.walk_plan(config, lambda k, t: gait, 4, progress=False)
    for name in ("t", "qpos", "qvel", "ctrl", "tau", "foot_force", "impact_state", "physics"):
        assert np.array_equal(getattr(one, name), getattr(plan, name)), name
    assert one.summary == plan.summary


def test_plan_ramps_through_library_gaits():
    speeds = [round(0.5 + 0.1 * i, 1) for i in range(10)]
    steps = schedule.plan((0.6, 1.4, 0.8), 8, speeds, "ramp")
    gaits = [v for _, v in steps]
    assert gaits[:8] == [0.6] * 8 and gaits[8:10] == [1.0, 1.4] and gaits[16:18] == [1.1, 0.8]
    assert [v for _, v in schedule.plan((0.6, 1.0), 8, speeds, "direct")][8] == 1.0


def test_schedule_walks_changes_speed_and_logs_its_timeline(tmp_path):
    out = tmp_path / "lib"
    library.build("rabbit-library", out, "0.9:1.0:2", simulate=False, progress=False)
    record = schedule.run(out, "0.9,1.0", steps_each=8, mode="ramp", progress=False)
    steps, verdict = record["steps"], record["verdict"]
    assert not record["fell"] and len(steps) == 16
    assert [s["gait_speed"] for s in steps] == [0.9] * 8 + [1.0] * 8
    for seg, v in zip(verdict["segments"], (0.9, 1.0)):  # speed = Σ length / Σ duration
        judged = [s for s in steps if s["scheduled"] == v and s["judged"]]
        assert len(judged) == 4
        assert seg["speed"] == pytest.approx(sum(s["length"] for s in judged)
                                             / sum(s["duration"] for s in judged))
        assert abs(seg["error"]) <= schedule.SPEED_TOLERANCE
    assert steps[8]["speed"] < 0.97  # the walker needs steps to speed up: not set by fiat
    entities = rrlog.read_entities(out / schedule.FOLDER / runio.SIM_RRD)
    assert entities["schedule/scheduled"] == 16
    with pytest.raises(runio.RunError, match="--force"):
        schedule.run(out, "0.9,1.0", steps_each=8, progress=False)
    with pytest.raises(Exception, match="not a speed of the library"):
        schedule.run(out, "0.9,1.2", steps_each=8, force=True, progress=False)
    with pytest.raises(Exception, match="not a speed of the library"):  # feedback mode too
        schedule.run(out, "0.9,0.95", steps_each=8, mode="feedback", force=True,
                       progress=False)


@pytest.mark.parametrize("speeds, says", [
    ((1.0, 0.9), "must increase"), ((1.000001, 1.000002), "share a folder name"),
    ((0.5, float("nan")), "(0, 10]"), ((), "1 to")])
def test_bad_speed_lists_write_nothing(speeds, says, tmp_path):
    out = tmp_path / "lib"
    with pytest.raises(cfg.ConfigError, match=re.escape(says)):
        library.build("rabbit-free", out, speeds, simulate=False, progress=False)
    assert not out.exists()


def test_a_stopped_build_can_be_replaced_with_force(tmp_path):
    out = tmp_path / "lib"
    (out / "v1.00").mkdir(parents=True)
    (out / "v1.00" / runio.GAIT_YAML).write_text("config: {}\n")  # as a build killed midway
    library.check_new(out, force=True)  # a library folder: --force may replace it
    with pytest.raises(runio.RunError, match="--force"):
        library.check_new(out, force=False)


def test_a_warm_start_needs_a_gradient_stage():
    config = cfg.load("rabbit-free")
    only_de = dataclasses.replace(config, optimiser=dataclasses.replace(
        config.optimiser, stages=tuple(s for s in config.optimiser.stages
                                       if s.method == "differential_evolution")))
    with pytest.raises(cfg.ConfigError, match="gradient-based stage"):
        op.refine(only_de, np.zeros(3))


def test_a_schedule_refuses_flags_it_would_ignore(capsys):
    code = cli.main(["simulate", "runs/none", "--schedule", "0.6,1.0", "--push", "5"])
    err = capsys.readouterr().err.strip()
    assert code == cli.EXIT_BAD_INPUT and "--push" in err and len(err.splitlines()) == 1


def test_a_library_walks_its_steps_without_the_analysis(tmp_path):
    """build_library(steps=N, analyse=False) (`mjgait library --steps N --no-analysis`): each
    gait walked N steps alone, library.yaml recording both and where the walks ran."""
    import mjgait

    result = mjgait.build_library("rabbit-free", tmp_path / "lib", speeds="1.0:1.0:1", steps=3,
                                  analyse=False, workers=1)
    record = result.record
    assert (record["steps"], record["analysed"]) == (3, False)
    assert record["executor"]["kind"] == "this process"
    (row,) = record["gaits"]
    assert row["walk"]["steps"] == 3 and row["passed"] is True
    sim = runio.read_yaml(tmp_path / "lib" / row["folder"] / runio.SIM_YAML)
    assert sim["analysed"] is False and sim["stability"] is None
    assert "1.00 m/s" in repr(result) and "PASSED" in repr(result)
