"""`mjgait stress` end to end on a small campaign (two axes, a 6-step criterion): the same
stress.yaml in this process, on a real Dask LocalCluster and after resuming a campaign that lost
cases; survived and failed reproduced by `simulate` with the axis's flag; both verdicts'
boundaries, `--axes`, a seeded axis's share and first passage reproduced walk by walk; the
earlier axes' cases keep their keys; bad input one error."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import shutil
from pathlib import Path

import pytest
import yaml

from mjgait import api, cli, runio
from mjgait.campaigns import executor, stress, stress_axes, stress_out
from mjgait import config as cfg
from mjgait.sim import disturb, metrics, validate

BASELINE = Path(__file__).parent / "baseline"


SMALL = {"axes": [{"name": "push_forward", "first": 2.0, "top": 32.0, "resolution": 2.0},
                  {"name": "basin", "first": 0.2, "top": 0.4, "resolution": 0.1}],
         "basin_samples": 2, "quick_samples": 3}  # two axes, coarse: push forward and the basin
MORE = {"axes": [*SMALL["axes"],
                 {"name": "trunk_mass", "first": 0.25, "top": 4.0, "resolution": 0.125},
                 {"name": "rough", "first": 0.01, "top": 0.04, "resolution": 0.02}],
        "basin_samples": 2, "samples": 3, "share": 0.6, "rough_steps": 8, "recovery_steps": 20}
MORE_RECOVERY = 20
# the ladders of two more axes, each searched only when --axes names it: rough on 3 floors of 8
# steps, a height passing when ⌈0.6 · 3⌉ = 2 of them do; trunk_mass to 0.125, where ×1.3125 is
# regulated in its search's walk and not in one 3× as long (at 0.25 no such case is probed)
TINY = {"axes": [{"name": "mu", "first": 0.1, "top": 0.2, "resolution": 0.15}]}
# one round: the undisturbed walk and μ 0.1 and 0.2 below the floor's, the bracket then final,
# and the survived boundary confirmed by a walk three times as long


def tiny(run: Path) -> Path:
    """`run` with the TINY search and 1-step walks (a campaign of three short cases)."""
    config = runio.read_yaml(run / runio.GAIT_YAML)["config"]
    config = {**config, "stress": TINY, "simulation": {**config["simulation"], "steps": 1}}
    runio.write_yaml(run / runio.GAIT_YAML, {"config": config})
    return run


def _run(folder: Path, rabbit, search: dict, **simulation) -> Path:
    """A run folder of the reference gait whose walks are 6 steps (5 settled), searched by
    `search` (the run config's stress section), its simulation settings changed by
    `simulation`."""
    folder.mkdir()
    config = dataclasses.replace(rabbit, simulation=dataclasses.replace(rabbit.simulation,
                                                                        steps=6, **simulation))
    data = cfg.to_dict(config) | {"stress": search}
    runio.write_yaml(folder / runio.GAIT_YAML, {"config": data})
    shutil.copy(BASELINE / runio.GAIT_NPZ, folder / runio.GAIT_NPZ)
    return folder


@pytest.fixture()
def run(tmp_path, rabbit) -> Path:
    return _run(tmp_path / "run", rabbit, SMALL)


@pytest.fixture()
def more(tmp_path, rabbit) -> Path:
    """Without the step-to-step regulator: a heavier trunk then walks on far past where it keeps
    the design's pace, so its axis has two boundaries."""
    return _run(tmp_path / "more", rabbit, MORE, speed_gain=0.0)


def _record(run: Path) -> tuple[dict, dict]:
    """stress.yaml without its `executor`, and that."""
    data = runio.read_yaml(run / stress_out.FOLDER / stress_out.YAML)
    return data, data.pop("executor")


def test_local_cluster_and_resumed_campaigns_agree(run):
    """The same stress.yaml here, on a LocalCluster and resumed on two local processes, but for
    where it says it ran, each worker at the client's versions."""
    distributed = pytest.importorskip("distributed")
    here = api.stress_gait(run, workers=1)
    text, where = _record(run)
    assert where["kind"] == "this process" and where["worker_versions"] == {
        "this process": executor.versions()}
    axes = here.axes
    assert 0 < axes["push_forward"]["failed"] - axes["push_forward"]["survived"] <= 2.0
    assert axes["basin"]["samples"] == 2 and set(axes["basin"]) >= {"flag", "unit", "cases"}
    assert (run / stress_out.FOLDER / stress_out.FIGURE).stat().st_size > 1000
    logs = {p.name for p in (run / stress_out.FOLDER / stress_out.LOGS).iterdir()}
    assert "push_forward.rrd" in logs  # its bracket has a failed case: its log is written
    assert logs == {f"{name}.rrd" for name, a in axes.items() if a["failed"] is not None}
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0",
                                  processes=True) as cluster:
        api.stress_gait(run, cluster=cluster.scheduler_address, force=True)
        data, where = _record(run)
        assert data == text and where["kind"] == "dask"
        assert where["scheduler"] == cluster.scheduler_address
        assert sorted(where["worker_versions"]) == sorted(cluster.scheduler_info["workers"])
        assert all(v == executor.versions() for v in where["worker_versions"].values())
    cases = sorted((run / stress_out.FOLDER / "cases").glob("*.yaml"))
    for path in cases[::2]:  # killed before these finished
        path.unlink()
    (run / stress_out.FOLDER / stress_out.YAML).unlink()
    with pytest.raises(runio.RunError, match="--resume"):
        api.stress_gait(run, workers=1)
    api.stress_gait(run, workers=2, resume=True)
    data, where = _record(run)
    assert data == text and (where["kind"], where["workers"]) == ("local processes", 2)
    assert where["worker_versions"] == {"local processes": executor.versions()}


def test_a_cluster_worker_never_reads_the_run_folder(run, blind_cluster):
    """On a real scheduler and worker (`dask scheduler`, `dask worker`) whose worker runs in a
    folder of its own and cannot open anything in the client's folder, the campaign's cases run
    on the gait and config sent with it (that a cluster's campaign is the local one's:
    test_local_cluster_and_resumed_campaigns_agree)."""
    distributed = pytest.importorskip("distributed")
    address, disk = blind_cluster
    run = tiny(Path(shutil.copytree(run, disk / "stress-run")))
    with distributed.Client(address) as client:  # the worker is blind to the run folder
        with pytest.raises(PermissionError, match="blind worker"):
            client.submit(Path.read_bytes, run / runio.GAIT_NPZ, pure=False).result()
    result = api.stress_gait(run, cluster=address)  # and the survived boundary walked 3× as long
    assert result.cases == 4 and len(list((run / stress_out.FOLDER / "cases").iterdir())) == 4
    assert (run / stress_out.FOLDER / stress_out.YAML).is_file()
    assert result.record["executor"]["scheduler"] == address


def test_a_worker_with_other_versions_is_refused(run, patched_cluster, capsys):
    """A `dask worker` that reports another numpy (tests/patched_worker.py) is refused before
    any case runs: one error line naming the worker and both versions, no case written."""
    import numpy
    from conftest import PATCHED_NUMPY

    code = cli.main(["stress", str(run), "--cluster", patched_cluster])
    err = capsys.readouterr().err
    assert code == cli.EXIT_BAD_INPUT and len(err.strip().splitlines()) == 1, err
    assert f"numpy {PATCHED_NUMPY} (this client: {numpy.__version__})" in err
    assert "worker tcp://127.0.0.1:" in err
    assert not list((run / stress_out.FOLDER).rglob("*.yaml"))


def test_survived_and_failed_reproduce_with_the_simulate_flag(run, capsys):
    axes = api.stress_gait(run, workers=1).axes
    push, basin = axes["push_forward"], axes["basin"]["survived"]
    assert push["flag"] == "--push" and push["failed"] is not None
    # the gate: the survived value is met, anything between it and the failed one is not; the
    # resumed campaign reads every case back, so these walk nothing
    gate = ["stress", str(run), "--resume", "--workers", "1", "--require"]
    assert cli.main([*gate, f"push_forward={push['survived']}"]) == 0
    assert "FAILED" not in capsys.readouterr().err
    short = 0.5 * (push["survived"] + push["failed"])
    assert basin is not None and basin > 0
    assert cli.main([*gate, f"push_forward={short}", f"basin={basin}"]) == cli.EXIT_FAILED
    err = capsys.readouterr().err
    assert f"push_forward survived {push['survived']:.4g}, required {short:.4g}" in err
    assert "basin" not in err  # it survives its required radius: only the short axis is named
    record = runio.read_yaml(run / stress_out.FOLDER / stress_out.YAML)
    assert record["required"] == {"push_forward": short, "basin": basin}
    assert list(record["shortfalls"]) == ["push_forward"]
    for value, passes in ((push["survived"], True), (push["failed"], False)):
        code = cli.main(["simulate", str(run), "--force", "--push", str(value)])
        assert code == (0 if passes else cli.EXIT_FAILED)
        summary = runio.read_yaml(run / runio.SIM_YAML)["summary"]
        assert summary["passed"] is passes
        assert summary["disturbance"]["push"] == value


@pytest.mark.parametrize("argv, message", [
    (["--workers", "0"], "not a positive whole number"),
    (["--cluster", "localhost"], "tcp://HOST:PORT"),
    (["--resume", "--force"], "pass one"),
    (["--seed", "-1"], "seed = -1"),
    (["--require", "nope=3"], "no axis 'nope'"),
    (["--require", "push_forward"], "AXIS=VALUE"),
    (["--require", "push_forward=nan"], "not a disturbance"),
    (["--require", "push_forward=-2"], "not a disturbance"),
    (["--require", "push_forward=2", "push_forward=3"], "given twice"),
    (["--require", "push_forward:bogus=3"], "is no verdict"),
    (["--require", "push_forward:regulated=3", "push_forward:regulated=4"], "given twice"),
    (["--axes", "nope"], "--axes 'nope': no such axis"),
    (["--axes", "mu,mu"], "name each axis once"),
    (["--axes", "mu", "--require", "push_forward=3"], "no axis 'push_forward' in this campaign")])
def test_bad_input_is_one_line_and_writes_nothing(run, capsys, argv, message):
    try:
        code = cli.main(["stress", str(run), *argv])
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (run / stress_out.FOLDER).exists()


def test_an_earlier_campaign_is_not_overwritten(run, capsys):
    (run / stress_out.FOLDER).mkdir()
    (run / stress_out.FOLDER / "note.txt").write_text("mine")
    assert cli.main(["stress", str(run)]) == cli.EXIT_BAD_INPUT
    assert "--resume" in capsys.readouterr().err
    assert cli.main(["stress", str(run), "--force"]) == cli.EXIT_BAD_INPUT
    assert "not a stress folder" in capsys.readouterr().err
    assert (run / stress_out.FOLDER / "note.txt").read_text() == "mine"


def test_a_case_of_a_changed_gait_is_refused(run, monkeypatch):
    """A case is keyed by its gait's digest: a worker given another gait refuses it, and a
    campaign whose gait files changed while it ran writes no stress.yaml."""
    stale = "0" * 16
    assert stress.digest(run) != stale
    with pytest.raises(runio.RunError, match="changed since the campaign began"):
        stress.walk_cases({stress.digest(run): validate.walkable(run)},
                          [stress.Case(str(run), stale, "", 0.0)])
    walkable = validate.walkable

    def load_then_edit(folder):  # the gait re-optimised while its campaign runs
        loaded = walkable(folder)
        with open(folder / runio.GAIT_YAML, "a") as f:
            f.write("# edited\n")
        return loaded

    monkeypatch.setattr(validate, "walkable", load_then_edit)
    with pytest.raises(runio.RunError, match="changed since the campaign began"):
        api.stress_gait(tiny(run), workers=1)
    assert not (run / stress_out.FOLDER / stress_out.YAML).exists()


def test_the_axes_the_config_names_are_stress_s():
    """config.py (data only) names the axes a `stress:` section may search: they are AXES's."""
    assert cfg.STRESS_AXES == tuple(stress_axes.AXES)


def test_a_group_names_both_directions_of_its_flag():
    """--axes push, step and slope are both directions of their flag, in order; named twice
    through a group, an axis is the same error as named twice."""
    settings = cfg.load("rabbit").stress
    assert list(stress_axes.searched(settings, "rough,slope,payload,noise")) == [
        "rough", "slope_up", "slope_down", "payload", "noise"]
    assert list(stress_axes.searched(settings, ["push", "step"])) == [
        "push_forward", "push_backward", "step_down", "step_up"]
    with pytest.raises(cfg.ConfigError, match="name each axis once"):
        stress_axes.searched(settings, "slope,slope_up")


def test_the_search_is_the_run_config_s_and_recorded(run):
    """The campaign searches exactly the config's axes with their ladders and basin directions,
    and stress.yaml records the search it ran."""
    record = api.stress_gait(run, workers=1, quick=True).record
    assert list(record["axes"]) == ["push_forward", "basin"]
    assert record["axes"]["basin"]["samples"] == SMALL["quick_samples"] == 3
    assert record["search"]["axes"] == SMALL["axes"]
    probes = [a for a, *_ in record["axes"]["push_forward"]["probes"]]
    assert probes[:4] == [0.0, 2.0, 4.0, 8.0] and 16.0 in probes  # its ladder: first·2^j up to
    #                                                                  top, then bisections


def _walk(run: Path, *flags) -> dict:
    """`mjgait simulate RUN FLAGS` (exit 0 exactly when it survives): its summary."""
    code = cli.main(["simulate", str(run), "--force", *map(str, flags)])
    summary = runio.read_yaml(run / runio.SIM_YAML)["summary"]
    assert code == (0 if summary["survival"]["survived"] else cli.EXIT_FAILED)
    return summary


def test_survived_and_regulated_are_two_boundaries_each_reproduced(more, capsys):
    """A heavier trunk walks on well past where it settles at the designed pace: on `--axes
    trunk_mass` (the config's ladder) both verdicts' boundaries are found, the regulated one
    lower, and each value passes or fails its verdict when walked alone and three times as long
    (the campaign's confirmation; a magnitude it did not confirm passes alone and fails longer);
    `--require` gates `survived` by default and `regulated` when asked."""
    record = api.stress_gait(more, workers=1, axes="trunk_mass").record
    assert list(record["axes"]) == ["trunk_mass"]
    t = record["axes"]["trunk_mass"]
    assert None not in (t["survived"], t["failed"], t["regulated"], t["not_regulated"])
    assert t["regulated"] < t["survived"]
    for value, verdict, passes in ((t["survived"], "survived", True),
                                   (t["failed"], "survived", False),
                                   (t["regulated"], "regulated", True),
                                   (t["not_regulated"], "regulated", False)):
        if value == 1.0:  # the undisturbed walk: nothing to walk alone
            assert passes
            continue
        alone = _walk(more, "--mass-scale", value)
        longer = _walk(more, "--mass-scale", value, "--steps",
                       math.ceil(3.0 * alone["steps"]))  # the campaign's confirming walk
        held = alone["survival"][verdict] and longer["survival"][verdict]
        assert held is passes, (verdict, value)
    probes = {p[0]: p[1:] for p in t["probes"]}
    assert probes[t["survived"]][0] is True and probes[t["failed"]][0] is False
    assert probes[t["regulated"]] == [True, True] and probes[t["not_regulated"]][1] is False
    assert t["confirmed_steps"]["survived"] >= 3 * 2 * metrics.LAST
    assert t["not_held_longer"]["regulated"], "no confirmation failed: the check below is idle"
    for value in t["not_held_longer"]["regulated"][:1]:  # passed its search, not 3× as long
        alone = _walk(more, "--mass-scale", value)
        longer = _walk(more, "--mass-scale", value, "--steps", math.ceil(3.0 * alone["steps"]))
        assert alone["survival"]["regulated"] and not longer["survival"]["regulated"], value
    gate = ["stress", str(more), "--resume", "--workers", "1", "--axes", "trunk_mass",
            "--require"]
    assert cli.main([*gate, f"trunk_mass={t['survived']}"]) == 0
    capsys.readouterr()
    assert cli.main([*gate, f"trunk_mass:regulated={t['survived']}"]) == cli.EXIT_FAILED
    err = capsys.readouterr().err
    assert f"trunk_mass:regulated regulated {t['regulated']:.4g}, required" in err
    assert runio.read_yaml(more / stress_out.FOLDER / stress_out.YAML)["shortfalls"].keys() == \
        {"trunk_mass:regulated"}


def test_a_seeded_axis_passes_by_its_share_of_seeds(more):
    """The rough floor: each height walked on `samples` seeded floors rough for `rough_steps`
    steps, then level until the walk has recovered, passing when ⌈share · n⌉ survive; its shares
    and mean steps to the first fall are those of the same walks alone, `--rough H
    --rough-seed N`."""
    r = api.stress_gait(more, workers=1, axes=["rough"]).record["axes"]["rough"]
    assert (r["samples"], r["share"]) == (3, 0.6)
    assert 8 + 2 * metrics.LAST <= r["walked_steps"] <= 8 + MORE_RECOVERY
    seeds, passed = stress.sample_seeds(0, 3), {p[0]: p[1] for p in r["probes"]}
    assert r["failed"] is not None and r["failed_seed"] in seeds
    fell = False
    for value, share_survived, share_regulated, passage in r["fractions"]:
        walks = [_walk(more, "--rough", value, "--rough-seed", s) for s in seeds]
        survived = [w["survival"]["survived"] for w in walks]
        assert share_survived == pytest.approx(sum(survived) / 3)
        assert share_regulated == pytest.approx(sum(w["survival"]["regulated"]
                                                    for w in walks) / 3)
        assert passed[value] is (sum(survived) >= math.ceil(0.6 * 3))
        steps = [w["steps"] for w in walks if w["verdict"] == "fell"]
        assert passage == (sum(steps) / len(steps) if steps else None)
        fell = fell or bool(steps)
    assert fell, "no height of the ladder fell: the first passage is untested"
    failed = _walk(more, "--rough", r["failed"], "--rough-seed", r["failed_seed"])
    assert not failed["survival"]["survived"]


def test_the_earlier_axes_cases_keep_their_keys():
    """A case of the earlier axes is keyed as before issue 18: the new Disturbance and Case
    fields at their defaults are left out of its record (runio.WHEN_SET), and written when set."""
    case = stress.Case("/runs/x", "0123456789abcdef", "push_forward", 10.0,
                       disturb.Disturbance(push=10.0))
    before = {"run": "/runs/x", "digest": "0123456789abcdef", "axis": "push_forward",
              "magnitude": 10.0,
              "disturbance": {"push": 10.0, "mu": None, "mass_scale": 1.0, "step_height": 0.0,
                              "delay": 0.0, "basin_radius": 0.0, "basin_seed": 0}}
    text = yaml.safe_dump({"fn": "mjgait.campaigns.stress:walk_cases", "case": before},
                          sort_keys=True)
    assert executor.key(case, stress.walk_cases) == hashlib.sha256(text.encode()).hexdigest()[:16]
    rough = stress.Case("/runs/x", "0123456789abcdef", "rough", 0.01,
                        disturb.Disturbance(rough=0.01, rough_seed=3), steps=100)
    record = executor.plain(rough)
    assert record["steps"] == 100 and record["disturbance"]["rough_seed"] == 3
    assert "noise" not in record["disturbance"]


HARDWARE = {"axes": [{"name": "period", "first": 2.0, "top": 32.0, "resolution": 8.0},
                     {"name": "encoder", "first": 6.283185307179586 / 2**18,
                      "top": 6.283185307179586 / 2**8, "resolution": 0.005}]}
# the controller's sample period (physics steps) and the encoders' count (rad), each coarse


def test_the_hardware_axes_run_and_gate(tmp_path, rabbit, capsys):
    """`mjgait stress D --axes period,encoder` (issue 29) and `--require` on them: the survived
    period is met, the failed one is not; each boundary reproduces with its simulate flag."""
    run = _run(tmp_path / "hardware", rabbit, HARDWARE)
    axes = api.stress_gait(run, workers=1, axes="period,encoder").axes
    period, encoder = axes["period"], axes["encoder"]
    assert period["flag"] == "--period" and encoder["flag"] == "--encoder"
    assert period["survived"] is not None and period["failed"] is not None
    assert encoder["survived"] > encoder["failed"] > 0  # coarser encoders fail: fewer counts
    gate = ["stress", str(run), "--resume", "--workers", "1", "--axes", "period,encoder",
            "--require"]
    assert cli.main([*gate, f"period={period['survived']}",
                     f"encoder={encoder['survived']:.0f}"]) == 0
    assert cli.main([*gate, f"period={period['failed']}"]) == cli.EXIT_FAILED
    assert "period survived" in capsys.readouterr().err
    for flag, value, passes in (("--period", period["survived"], True),
                                ("--period", period["failed"], False),
                                ("--encoder", f"{encoder['survived']:.0f}", True)):
        code = cli.main(["simulate", str(run), "--force", flag, str(value)])
        assert code == (0 if passes else cli.EXIT_FAILED), (flag, value)
