"""Batch studies: seeds, sweeps, jobs, the local pool and a Dask LocalCluster, the command."""

from __future__ import annotations

import argparse
import functools
import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from reactionless_pin.batch import (
    COLUMNS,
    Job,
    SeedsError,
    SweepError,
    apply_params,
    iter_results,
    load_sweep,
    make_jobs,
    parse_seeds,
    results_table,
    run_batch,
    run_job,
    write_table,
)
from reactionless_pin.cli.batch import register
from reactionless_pin.errors import InputError, PlanningFailed, ScenarioError
from reactionless_pin.record import PlanRecord
from reactionless_pin.scenario import BUILTIN_SCENARIOS
from reactionless_pin.trajectory import Trajectory
from reactionless_pin.workers import SchedulerUnreachable

#: A planar dual-arm scenario whose capture positions are 10 m away: solve_capture fails fast.
UNREACHABLE = """
name = "unreachable"
[robot]
urdf = "planar_dual_arm"
end_effectors = ["arm1_ee", "arm2_ee"]
[start]
joints = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]
[capture]
ee_position = [[10.0, 0.0, 0.0], [0.0, 10.0, 0.0]]
[limits]
acceleration = 1.0
jerk = 10.0
"""

#: Columns that depend on the clock, not on the job.
TIMING = ["planning_time", "job_time"]


# ------------------------------------------------------------ a cheap planner for the machinery
def fake_plan(scenario, seed):
    """Stands in for plan_scenario: deterministic in (scenario, seed), fails for seeds 3 and 4."""
    if seed == 3:
        raise PlanningFailed(0.25, 42, 1.5, "time limit")
    if seed == 4:
        raise ValueError("an unexpected bug\nover two lines")
    rng = np.random.default_rng([seed, int(1000 * scenario.planner.goal_bias)])
    q = rng.standard_normal((3, 2))
    base = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (3, 1))
    t = np.array([0.0, 0.01, 0.02])
    traj = Trajectory(t, q, q, q, base, ["j1", "j2"], PlanRecord(seed=seed))
    report = SimpleNamespace(
        max_base_rate=float(abs(q[0, 0])) * 1e-9,
        attitude_change=scenario.planner.goal_bias,
        start_error=0.0,
        capture_error=float(seed),
        min_clearance=None,
    )
    plan = SimpleNamespace(elapsed=0.01, nodes=10 + seed, iterations=20 + seed, best_distance=0.0)
    return SimpleNamespace(plan=plan, report=report, trajectory=traj)


cheap_job = functools.partial(run_job, plan=fake_plan)


def crash_on_seed_1(job: Job) -> dict:
    """A job whose worker process dies (as on a segfault) for seed 1."""
    if job.seed == 1:
        os._exit(3)
    return cheap_job(job)


def sleep_unless_seed_0(job: Job, folder: str) -> dict:
    """Seed 0 returns at once; the others note their process id and sleep for minutes."""
    if job.seed != 0:
        (Path(folder) / f"{job.seed}.pid").write_text(str(os.getpid()))
        time.sleep(300)
    return cheap_job(job)


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


# ------------------------------------------------------------ seeds
@pytest.mark.parametrize(
    ("text", "seeds"),
    [("7", [7]), ("0-3", [0, 1, 2, 3]), ("0,3,5", [0, 3, 5]), ("0-2, 10", [0, 1, 2, 10])],
)
def test_parse_seeds(text, seeds):
    assert parse_seeds(text) == seeds


def test_parse_seeds_0_19_is_twenty_seeds():
    assert parse_seeds("0-19") == list(range(20))


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("", "empty item"),
        ("1,,2", "empty item"),
        ("a", "not an integer"),
        ("-1", "not an integer"),
        ("1.5", "not an integer"),
        ("5-2", "runs backwards"),
        ("0-3,2", "listed twice: [2]"),
    ],
)
def test_parse_seeds_rejects(text, why):
    with pytest.raises(SeedsError, match="--seeds") as info:
        parse_seeds(text)
    assert why in str(info.value)
    assert isinstance(info.value, InputError)
    assert "\n" not in str(info.value)


# ------------------------------------------------------------ sweeps
def test_load_sweep_cartesian_product_in_file_order(tmp_path):
    path = _write(
        tmp_path / "sweep.toml",
        '[sweep]\n"planner.goal_bias" = [0.3, 0.6, 1.0]\nlimits.acceleration = [0.5, 1.0]\n',
    )
    sweep = load_sweep(path)
    assert sweep.keys == ("planner.goal_bias", "limits.acceleration")
    combos = sweep.combinations()
    assert len(combos) == 6
    assert combos[0] == {"planner.goal_bias": 0.3, "limits.acceleration": 0.5}
    assert combos[1] == {"planner.goal_bias": 0.3, "limits.acceleration": 1.0}
    assert combos[5] == {"planner.goal_bias": 1.0, "limits.acceleration": 1.0}


@pytest.mark.parametrize(
    ("text", "why"),
    [
        ("[sweep\n", "not valid TOML"),
        ("x = 1\n", "one [sweep] table"),
        ("[sweep]\n", "one [sweep] table"),
        ('[sweep]\n"planner.goal_bias" = 0.5\n', "non-empty list"),
        ('[sweep]\n"planner.goal_bias" = []\n', "non-empty list"),
        ('[sweep]\n"planner.goal_bias" = [0.5, "x"]\n', "one kind"),
        ('[sweep]\n"planner.seed" = [1, 2]\n', "--seeds"),
        ('[sweep]\n"planner.goal_bias" = [0.5]\n[other]\na = 1\n', "top-level keys"),
    ],
)
def test_load_sweep_rejects(tmp_path, text, why):
    path = _write(tmp_path / "sweep.toml", text)
    with pytest.raises(SweepError) as info:
        load_sweep(path)
    assert why in str(info.value)
    assert str(path) in str(info.value)


def test_load_sweep_missing_file(tmp_path):
    with pytest.raises(SweepError, match="does not exist"):
        load_sweep(tmp_path / "nope.toml")


def test_apply_params_sets_dotted_keys_on_a_copy():
    data = {"planner": {"goal_bias": 1.0}, "obstacles": [{"size": [1, 1, 1]}]}
    out = apply_params(
        data, {"planner.goal_bias": 0.3, "timing.duration": 4.0, "obstacles.0.size": [2, 2, 2]}
    )
    assert out == {
        "planner": {"goal_bias": 0.3},
        "timing": {"duration": 4.0},
        "obstacles": [{"size": [2, 2, 2]}],
    }
    assert data["planner"]["goal_bias"] == 1.0  # the input is untouched


@pytest.mark.parametrize(
    ("key", "why"),
    [("obstacles.1.size", "must index"), ("name.x", "not a table"), ("planner..x", "empty step")],
)
def test_apply_params_rejects(key, why):
    with pytest.raises(KeyError, match=why):
        apply_params({"name": "a", "obstacles": [{}]}, {key: 1})


def test_make_jobs_applies_the_sweep_through_the_scenario_loader(tmp_path):
    sweep = load_sweep(_write(tmp_path / "s.toml", '[sweep]\n"planner.goal_bias" = [0.3, 0.6]\n'))
    jobs = make_jobs(["planar_table1"], [0, 1, 2], sweep=sweep, traj_dir=tmp_path / "traj")
    assert len(jobs) == 6
    assert [(j.sweep_index, j.seed) for j in jobs] == [(i, s) for i in (0, 1) for s in (0, 1, 2)]
    assert [j.spec.planner.goal_bias for j in jobs] == [0.3] * 3 + [0.6] * 3
    assert jobs[4].params == {"planner.goal_bias": 0.6}
    # Everything else is the built-in scenario, urdf resolved against its folder.
    assert jobs[0].spec.robot.urdf == jobs[5].spec.robot.urdf
    assert jobs[0].spec.robot.urdf.is_file()
    assert jobs[4].trajectory == str(tmp_path / "traj" / "planar_table1-sweep1-seed1.npz")
    assert (tmp_path / "traj").is_dir()


def test_make_jobs_without_sweep_is_load_scenario(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    text = (BUILTIN_SCENARIOS / "planar_table1.toml").read_text()
    text = text.replace("../../robots/urdf/planar_dual_arm.urdf", "planar_dual_arm")
    a = _write(tmp_path / "a" / "x.toml", text)
    b = _write(tmp_path / "b" / "x.toml", text)
    jobs = make_jobs([a, b], [5], traj_dir=tmp_path / "traj")
    assert [j.spec.path for j in jobs] == [a, b]
    assert [j.sweep_index for j in jobs] == [0, 0]
    # Same stem twice: the position in the list keeps the file names apart.
    assert [Path(j.trajectory).name for j in jobs] == ["x-0-seed5.npz", "x-1-seed5.npz"]


def test_make_jobs_bad_input(tmp_path):
    with pytest.raises(ScenarioError, match="neither a file nor a built-in"):
        make_jobs(["no_such_scenario"], [0])
    with pytest.raises(InputError, match="listed twice"):
        make_jobs(["planar_table1", "planar_table1"], [0])
    with pytest.raises(InputError, match="does not exist"):
        make_jobs(["planar_table1"], [0], traj_dir=tmp_path / "missing" / "traj")
    typo = load_sweep(_write(tmp_path / "t.toml", '[sweep]\n"planner.goal_bais" = [0.3]\n'))
    with pytest.raises(SweepError, match="goal_bais") as info:
        make_jobs(["planar_table1"], [0], sweep=typo)
    assert "did you mean 'goal_bias'" in str(info.value)
    out_of_range = load_sweep(_write(tmp_path / "r.toml", '[sweep]\n"planner.goal_bias" = [1.5]\n'))
    with pytest.raises(SweepError, match=r"\(0, 1\]") as info:
        make_jobs(["planar_table1"], [0], sweep=out_of_range)
    assert "goal_bias = 1.5" in str(info.value)
    through = load_sweep(_write(tmp_path / "n.toml", '[sweep]\n"name.x" = [1]\n'))
    with pytest.raises(SweepError, match="not a table"):
        make_jobs(["planar_table1"], [0], sweep=through)


# ------------------------------------------------------------ one job
def test_run_job_records(tmp_path):
    (job,) = make_jobs(["planar_table1"], [2], traj_dir=tmp_path)
    rec = run_job(job, plan=fake_plan)
    assert set(rec) == set(COLUMNS)
    assert rec["success"] is True
    assert (rec["reason"], rec["error_type"]) == ("", "")
    assert (rec["nodes"], rec["iterations"], rec["capture_error"]) == (12, 22, 2.0)
    assert rec["min_clearance"] is None
    assert rec["duration"] == pytest.approx(0.02, abs=1e-15)
    assert rec["trajectory"] == job.trajectory
    assert Trajectory.load(rec["trajectory"]).record == PlanRecord(seed=2)


def test_run_job_catches_everything():
    jobs = make_jobs(["planar_table1"], [3, 4])
    failed, bug = (run_job(job, plan=fake_plan) for job in jobs)
    assert failed["success"] is False
    assert failed["error_type"] == "PlanningFailed"
    assert failed["reason"].startswith("planning failed (time limit)")
    # The exception's statistics are kept.
    assert (failed["nodes"], failed["planning_time"], failed["best_distance"]) == (42, 1.5, 0.25)
    assert bug["error_type"] == "ValueError"
    assert bug["reason"] == "an unexpected bug over two lines"
    assert bug["nodes"] is None


# ------------------------------------------------------------ executors
def _cheap_jobs(tmp_path, name):
    sweep = load_sweep(_write(tmp_path / "s.toml", '[sweep]\n"planner.goal_bias" = [0.3, 0.6]\n'))
    return make_jobs(["planar_table1"], range(6), sweep=sweep, traj_dir=tmp_path / name)


def _same_jobs(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """Equal tables but for the timing columns; trajectories equal bit for bit."""
    assert list(a.columns) == list(b.columns)
    keys = [c for c in a.columns if c not in [*TIMING, "trajectory"]]
    pd.testing.assert_frame_equal(a[keys], b[keys])
    assert (a["trajectory"] == "").tolist() == (b["trajectory"] == "").tolist()
    for pa, pb in zip(a["trajectory"], b["trajectory"], strict=True):
        if pa:
            ta, tb = Trajectory.load(pa), Trajectory.load(pb)
            for key in ("t", "q", "qd", "qdd", "base"):
                assert getattr(ta, key).tobytes() == getattr(tb, key).tobytes()
            assert ta.joint_names == tb.joint_names
            # All but the planner's clock.
            assert replace(ta.record, planning_time=None) == replace(tb.record, planning_time=None)


def test_local_pool_and_dask_give_the_same_table(tmp_path, dask_address):
    local = run_batch(_cheap_jobs(tmp_path, "local"), workers=2, job_fn=cheap_job)
    seen = []
    dask = run_batch(
        _cheap_jobs(tmp_path, "dask"),
        scheduler=dask_address,
        job_fn=cheap_job,
        on_result=seen.append,
    )
    assert len(seen) == 12
    _same_jobs(local, dask)
    assert list(local.columns) == [*COLUMNS[:3], "planner.goal_bias", *COLUMNS[3:]]
    assert local[["sweep_index", "seed"]].values.tolist() == [
        [i, s] for i in (0, 1) for s in range(6)
    ]
    assert local["planner.goal_bias"].tolist() == [0.3] * 6 + [0.6] * 6
    # The swept value reached the scenario the planner got.
    ok = local[local["success"]]
    assert ok["attitude_change"].tolist() == ok["planner.goal_bias"].tolist()
    assert local["success"].tolist() == [s not in (3, 4) for s in range(6)] * 2
    assert set(local.loc[~local["success"], "error_type"]) == {"PlanningFailed", "ValueError"}
    assert (local.loc[local["success"], "trajectory"] != "").all()
    assert (local.loc[~local["success"], "trajectory"] == "").all()


def test_a_dead_worker_process_is_recorded_not_raised(tmp_path):
    jobs = make_jobs(["planar_table1"], [0, 1, 2])
    records = list(iter_results(jobs, workers=1, job_fn=crash_on_seed_1))
    assert sorted(r["seed"] for r in records) == [0, 1, 2]
    crashed = next(r for r in records if r["seed"] == 1)
    assert crashed["success"] is False
    assert crashed["error_type"] == "BrokenProcessPool"
    assert crashed["reason"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_stopping_early_terminates_the_local_workers(tmp_path):
    jobs = make_jobs(["planar_table1"], [0, 1, 2])
    job_fn = functools.partial(sleep_unless_seed_0, folder=str(tmp_path))
    results = iter_results(jobs, workers=3, job_fn=job_fn)
    assert next(results)["seed"] == 0
    for _ in range(600):  # the two sleepers have started (at most 60 s)
        if len(list(tmp_path.glob("*.pid"))) == 2:
            break
        time.sleep(0.1)
    pids = [int(p.read_text()) for p in tmp_path.glob("*.pid")]
    assert len(pids) == 2 and all(_running(pid) for pid in pids)
    results.close()  # what an interrupted batch does
    assert not any(_running(pid) for pid in pids)


def test_unreachable_scheduler_is_bad_input():
    jobs = make_jobs(["planar_table1"], [0])
    with pytest.raises(SchedulerUnreachable, match="127.0.0.1:9"):
        list(iter_results(jobs, scheduler="tcp://127.0.0.1:9", job_fn=cheap_job, connect_timeout=1))


# ------------------------------------------------------------ table and command
def test_results_table_order_and_types(tmp_path):
    jobs = make_jobs(["planar_table1"], [4, 0, 3])
    records = [run_job(job, plan=fake_plan) for job in reversed(jobs)]
    df = results_table(records)
    assert df["seed"].tolist() == [0, 3, 4]
    assert str(df["nodes"].dtype) == "Int64"
    assert df["nodes"].isna().tolist() == [False, False, True]
    assert df["min_clearance"].isna().all()
    path = write_table(df, tmp_path / "r.parquet")
    pd.testing.assert_frame_equal(pd.read_parquet(path), df)
    csv = write_table(df, tmp_path / "r.csv")
    assert pd.read_csv(csv)["seed"].tolist() == [0, 3, 4]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "r.parquet"]  # no temp files
    with pytest.raises(InputError, match="does not exist"):
        write_table(df, tmp_path / "missing" / "r.parquet")
    with pytest.raises(InputError, match="unknown table format"):
        write_table(df, tmp_path / "r.xlsx")


def _command(argv: list[str]):
    parser = argparse.ArgumentParser(prog="reactionless")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["batch", *argv])
    return args.func(args)


def test_command_records_failed_jobs_and_exits_0(tmp_path, capsys):
    bad = _write(tmp_path / "unreachable.toml", UNREACHABLE)
    out = tmp_path / "results.parquet"
    code = _command([str(bad), "--seeds", "0-1", "--workers", "2", "--out", str(out), "--quiet"])
    assert code == 0
    stdout = capsys.readouterr().out
    assert stdout.splitlines()[0] == "2 jobs, 0 succeeded, 2 failed"
    assert "CaptureUnreachable" in stdout
    df = pd.read_parquet(out)
    assert df["seed"].tolist() == [0, 1]
    assert df["error_type"].tolist() == ["CaptureUnreachable"] * 2
    assert df["reason"].str.startswith("capture state unreachable").all()


@pytest.mark.parametrize(
    ("argv", "error"),
    [
        (["planar_table1", "--seeds", "0-x"], SeedsError),
        (["no_such_scenario", "--seeds", "0"], ScenarioError),
        (["planar_table1", "--seeds", "0", "--sweep", "missing.toml"], SweepError),
    ],
)
def test_command_bad_input_raises_input_errors(tmp_path, argv, error):
    with pytest.raises(error):
        _command([*argv, "--out", str(tmp_path / "r.parquet")])
    assert not list(tmp_path.iterdir())


def test_command_missing_output_folder(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        _command(["planar_table1", "--seeds", "0", "--out", str(tmp_path / "no" / "r.parquet")])


# ------------------------------------------------------------ the real planner
def test_real_planner_same_results_on_dask_and_local_pool(tmp_path, dask_address):
    """planar_table1 at two goal biases and an unreachable scenario, on both executors."""
    bad = _write(tmp_path / "unreachable.toml", UNREACHABLE)
    sweep = load_sweep(_write(tmp_path / "s.toml", '[sweep]\n"planner.goal_bias" = [1.0, 0.8]\n'))

    def jobs(name):
        return make_jobs(["planar_table1", bad], [1], sweep=sweep, traj_dir=tmp_path / name)

    local = run_batch(jobs("local"), workers=2)
    dask = run_batch(jobs("dask"), scheduler=dask_address)
    _same_jobs(local, dask)
    planned = local[local["scenario"] == "planar_table1"]
    assert planned["success"].all(), planned["reason"].tolist()
    # The verdict's own-plan bounds: base rate at the samples (1e-12 rad/s) and attitude change.
    assert (planned["base_rate"] <= 1e-12).all()
    assert (planned["attitude_change"] <= 1e-5).all()
    # The swept value is the one the planner ran with (recorded in the trajectory's metadata).
    for bias, path in zip(planned["planner.goal_bias"], planned["trajectory"], strict=True):
        record = Trajectory.load(path).record
        assert record.scenario().planner.goal_bias == bias
        assert record.settings["goal_bias"] == bias and record.seed == 1
    failed = local[local["scenario"] == str(bad)]
    assert (~failed["success"]).all()
    assert failed["error_type"].tolist() == ["CaptureUnreachable"] * 2
    assert (failed["trajectory"] == "").all()
