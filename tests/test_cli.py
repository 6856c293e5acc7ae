"""End-to-end tests through the `reactionless` command: success paths, exit codes, bad input."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from reactionless_pin.cli import main
from reactionless_pin.scenario import BUILTIN_SCENARIOS
from reactionless_pin.trajectory import Trajectory

from .urdf_factory import OTHER_PLANAR, dual_arm_urdf

TABLE1 = (BUILTIN_SCENARIOS / "planar_table1.toml").read_text()
URDF = (
    Path(__file__).resolve().parent.parent / "robots" / "urdf" / "planar_dual_arm.urdf"
).as_posix()


def scenario(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text.replace('"../../robots/urdf/planar_dual_arm.urdf"', f'"{URDF}"'))
    return path


def run_cli(*args: str) -> subprocess.CompletedProcess:
    """The installed console script, as a user runs it."""
    exe = Path(sys.executable).with_name("reactionless")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, env=env, timeout=600)


@pytest.fixture(scope="module")
def planned(tmp_path_factory):
    out = tmp_path_factory.mktemp("plan") / "traj.npz"
    proc = run_cli("plan", "planar_table1", "--out", str(out), "--json")
    assert proc.returncode == 0, proc.stderr
    return out, json.loads(proc.stdout)


def test_plan_builtin_writes_the_contract_and_reports(planned):
    out, summary = planned
    traj = Trajectory.load(out)
    # DESIGN's bounds for own plans (round-off of exactly reactionless knots; exact ends)
    assert summary["check"]["ok"] and summary["check"]["max_base_rate"] <= 1e-12
    assert summary["check"]["max_base_rate_between"] <= 1e-6
    assert summary["planner"]["start_error"] <= 1e-9 and summary["planner"]["nodes"] > 1
    record = traj.record
    assert record.seed == 0 and record.scenario_table["name"] == "planar-table1"
    assert None not in (record.version, record.urdf, record.planning_time, record.settings)
    assert [p.name for p in out.parent.iterdir()] == ["traj.npz"]


def test_check_command(planned):
    out, _ = planned
    proc = run_cli("check", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "base rate at samples" in proc.stdout
    assert proc.stdout.splitlines()[-1] == "verdict           ok"
    report = json.loads(run_cli("check", str(out), "--json", "--robot", URDF).stdout)
    assert report["start_error"] == 0.0 and report["min_clearance"] > 0


def test_same_seed_same_file_contents(planned, tmp_path):
    out, _ = planned
    assert main(["plan", "planar_table1", "--out", str(tmp_path / "again.npz"), "--quiet"]) == 0
    a, b = Trajectory.load(out), Trajectory.load(tmp_path / "again.npz")
    for key in ("t", "q", "qd", "qdd", "base"):
        assert np.array_equal(getattr(a, key), getattr(b, key))


def test_a_generated_problem_plans_the_same_bytes_in_separate_processes(tmp_path):
    """Bit-for-bit determinism across processes, not only within one: ProxQP's point and
    memory layout vary between runs, and a plan that depended on them (a tree that differed
    by 3.6e-13 rad from node 7, on this problem in 2 of 6 runs, before every extend QP's
    answer was made a function of its inputs) passed the in-process tests and the digests.
    Three processes catch a 1-in-3 divergence two times in three."""
    suite = tmp_path / "suite"
    assert main(["generate", "--count", "1", "--seed", "100", "--out", str(suite), "--quiet"]) == 0
    (folder,) = [p for p in suite.iterdir() if p.is_dir()]
    outs = [tmp_path / f"run{i}.npz" for i in range(3)]
    for out in outs:
        proc = run_cli("plan", str(folder / "scenario.toml"), "--out", str(out), "--quiet")
        assert proc.returncode == 0, proc.stderr
    first = Trajectory.load(outs[0])
    for out in outs[1:]:
        again = Trajectory.load(out)
        for key in ("t", "q", "qd", "qdd", "base"):
            assert np.array_equal(getattr(first, key), getattr(again, key)), (out.name, key)


def test_seed_override(tmp_path, capsys):
    text = TABLE1.replace("goal_bias = 1.0", "goal_bias = 0.6")
    path = scenario(tmp_path, text)
    assert (
        main(["plan", str(path), "--out", str(tmp_path / "s5.npz"), "--seed", "5", "--json"]) == 0
    )
    record = Trajectory.load(tmp_path / "s5.npz").record
    assert record.seed == 5 and record.settings["seed"] == 5 and record.scenario().planner.seed == 5


def test_info(capsys):
    assert main(["info", "planar_dual_arm"]) == 0
    out = capsys.readouterr().out
    assert "null space   dimension 5" in out and "joint6" in out and "472.000 kg" in out
    assert main(["info", "planar_dual_arm", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["null_space_dimension"] == 5


def test_a_planar_robot_never_tuned_for(tmp_path):
    """Other masses, lengths, asymmetric mounts, other frame names: the scenario file alone."""
    urdf = tmp_path / "other.urdf"
    urdf.write_text(dual_arm_urdf(**OTHER_PLANAR))
    text = """
name = "other"
[robot]
urdf = "other.urdf"
end_effectors = ["left_gripper", "right_gripper"]
[start]
joints = [1.9, -1.2, -1.0, -1.7, 1.3, 0.9]
[capture]
joints = [0.9, -0.5, 0.4, -0.9, 0.8, 0.3]
ee_velocity = [[0.01, 0.01, 0.0], [-0.01, 0.012, 0.0]]
[limits]
acceleration = 0.8
jerk = 8.0
"""
    path = tmp_path / "other.toml"
    path.write_text(text)
    out = tmp_path / "other.npz"
    assert main(["plan", str(path), "--out", str(out), "--quiet"]) == 0
    traj = Trajectory.load(out)
    from reactionless_pin.robot import SpaceRobot

    report = traj.check(SpaceRobot.from_urdf(urdf))
    assert report.ok, report.format()  # DESIGN's bounds: the plan records them
    assert report.max_base_rate <= 1e-12 and report.attitude_change <= 1e-5
    assert report.start_error <= 1e-9 and report.start_speed == 0.0
    assert report.capture_error <= 1e-9


BAD_SCENARIOS = {
    "malformed": ("name = [unclosed", "line 1"),
    "unknown key": (TABLE1.replace("goal_bias", "goal_bais"), "goal_bais"),
    "nan": (TABLE1.replace("acceleration = 1.0", "acceleration = nan"), "acceleration"),
    "wrong length": (
        TABLE1.replace(
            "joints = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]", "joints = [1.0, 2.0]"
        ),
        "start.joints",
    ),
    "unknown frame": (TABLE1.replace('"arm2_ee"]', '"arm3_ee"]'), "arm1_ee"),
    "start outside limits": (
        TABLE1.replace("joints = [2.3562, -1.5708, -1.5708,", "joints = [4.0, -1.5708, -1.5708,"),
        "joint1",
    ),
    "velocity needs base rotation": (
        TABLE1.replace(
            "ee_velocity = [[0.01, -0.02, 0.0], [0.0, 0.015, 0.0]]",
            "ee_velocity = [[0.01, -0.02, 0.3], [0.0, 0.015, 0.0]]",
        ),
        "plane",
    ),
    "goal tolerance": (
        TABLE1.replace("goal_tolerance = 0.01", "goal_tolerance = 0.0"),
        "goal_tolerance",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_SCENARIOS))
def test_bad_scenarios_exit_2_with_one_line_and_no_file(case, tmp_path, capsys):
    text, needle = BAD_SCENARIOS[case]
    path = scenario(tmp_path, text)
    out = tmp_path / "out.npz"
    assert main(["plan", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("reactionless: error: "), err
    assert needle in err
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == ["s.toml"]


def bad_robot_scenario(tmp_path, urdf_text, joints="[0.1, 0.2]"):
    (tmp_path / "r.urdf").write_text(urdf_text)
    return scenario(
        tmp_path,
        f"""
[robot]
urdf = "r.urdf"
end_effectors = ["a_tip"]
[start]
joints = {joints}
[capture]
joints = {joints}
[limits]
acceleration = 1.0
jerk = 10.0
""",
    )


@pytest.mark.parametrize(
    "urdf_text, needle",
    [
        ("<robot", "does not parse"),
        ('<robot name="r"><link name="a"/></robot>', "no movable joint"),
        (
            dual_arm_urdf(
                arms=[dict(prefix="a_", mount=(0, 0.5, 0), lengths=[1.0, 1.0], masses=[3, 3])],
                name="r",
            ).replace('axis xyz="0 0 1"/><limit', 'axis xyz="0 1 0"/><limit', 1),
            "no reactionless null space",
        ),
    ],
)
def test_bad_robots(tmp_path, capsys, urdf_text, needle):
    path = bad_robot_scenario(tmp_path, urdf_text)
    assert main(["plan", str(path), "--out", str(tmp_path / "o.npz")]) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not (tmp_path / "o.npz").exists()


def test_missing_scenario_and_debug_traceback(tmp_path):
    proc = run_cli("plan", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o.npz"))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
    proc = run_cli("--debug", "plan", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o.npz"))
    assert proc.returncode == 2 and "Traceback" in proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_planning_failure_exits_1(tmp_path, capsys):
    text = TABLE1.replace("time_limit = 60.0", "time_limit = 0.05")
    path = scenario(tmp_path, text)
    assert main(["plan", str(path), "--out", str(tmp_path / "o.npz")]) == 1
    err = capsys.readouterr().err
    assert "planning failed (time limit)" in err and "best distance" in err
    assert not (tmp_path / "o.npz").exists()


def test_output_folder_must_exist(tmp_path, capsys, planned):
    out, _ = planned
    assert (
        main(["retime", str(out), "--duration", "12", "--out", str(tmp_path / "no" / "r.npz")]) == 2
    )
    assert "does not exist" in capsys.readouterr().err


def test_retime_command(tmp_path, planned, capsys):
    out, _ = planned
    target = tmp_path / "r.npz"
    assert main(["retime", str(out), "--duration", "12", "--out", str(target), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert abs(summary["duration"] - 12.0) < 1e-9
    retimed = Trajectory.load(target)
    assert abs(retimed.duration - 12.0) < 1e-9 and retimed.record.time_scaling.k == 10
    assert main(["check", str(target)]) == 0
    capsys.readouterr()
    assert main(["retime", str(out), "--duration", "0.5", "--out", str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err
    assert "(proved without the jerk limit" in err and not (tmp_path / "x.npz").exists()
    assert main(["retime", str(out), "--duration", "-1", "--out", str(tmp_path / "x.npz")]) == 2
    assert (
        main(["retime", str(out), "--duration", "12", "-k", "1", "--out", str(tmp_path / "x.npz")])
        == 2
    )
    assert not (tmp_path / "x.npz").exists()


def test_bad_trajectory_file(tmp_path, capsys):
    bad = tmp_path / "bad.npz"
    np.savez(bad, t=np.arange(3.0))
    for command in (
        ["check", str(bad)],
        ["retime", str(bad), "--duration", "1", "--out", str(tmp_path / "o.npz")],
    ):
        assert main(command) == 2
        assert "missing keys" in capsys.readouterr().err


def test_info_warns_near_a_dynamic_singularity(tmp_path, capsys):
    """Both arms stretched straight at capture: the stacked [J; R] loses rank."""
    straight = TABLE1.replace(
        "joints = [0.7854, -0.7854, 0.5236, -0.7854, 1.0472, 0.5236]",
        "joints = [0.5, 0.0, 0.0, -0.5, 0.0, 0.0]",
    )
    path = scenario(tmp_path, straight)
    assert main(["info", "planar_dual_arm", "--scenario", str(path)]) == 0
    captured = capsys.readouterr()
    assert "near a dynamic singularity" in captured.err
    assert main(["info", "planar_dual_arm", "--scenario", "planar_table1", "--json"]) == 0
    captured = capsys.readouterr()
    info = json.loads(captured.out)
    assert not info["capture"]["near_singularity"] and captured.err == ""
    assert info["capture"]["smallest_singular_value"] > 1e-2


# ------------------------------------------------------------ flags anywhere
@pytest.mark.parametrize("where", ["before", "after"])
def test_flags_before_or_after_the_verb(planned, capsys, where):
    out, _ = planned
    flags = ["--json", "--debug"]
    argv = [*flags, "check", str(out)] if where == "before" else ["check", str(out), *flags]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["limits_ok"] is True


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_before_or_after_the_verb_shows_the_traceback(tmp_path, where):
    missing = str(tmp_path / "nope.npz")
    argv = ["--debug", "check", missing] if where == "before" else ["check", missing, "--debug"]
    proc = run_cli(*argv)
    assert proc.returncode == 2 and "Traceback" in proc.stderr and "does not exist" in proc.stderr


def test_quiet_before_the_verb(tmp_path, capsys):
    out = tmp_path / "q.npz"
    assert main(["--quiet", "--json", "plan", "planar_table1", "--out", str(out)]) == 0
    assert json.loads(capsys.readouterr().out)["out"] == str(out)


def test_every_verb_takes_debug_and_the_flags_its_help_lists(tmp_path):
    """`--debug` everywhere; `--json`/`--quiet` where the top-level help says so."""
    from reactionless_pin.cli import GLOBAL_FLAGS, VERBS, build_parser

    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    for flag, text in GLOBAL_FLAGS.items():
        listed = set(text[text.index("(") + 1 : text.index(")")].split(", ")) if "(" in text else {}
        for verb in VERBS:
            takes = any(f"--{flag}" in a.option_strings for a in sub.choices[verb]._actions)
            assert takes == (flag == "debug" or verb in listed), (flag, verb)


def test_every_verb_prints_its_help(capsys):
    """``reactionless VERB --help`` formats (argparse %-formats each flag's help: a bare
    ``%`` in one made ``robustness --help`` crash) and exits 0."""
    from reactionless_pin.cli import VERBS

    for verb in VERBS:
        with pytest.raises(SystemExit) as info:
            main([verb, "--help"])
        assert info.value.code == 0, verb
        assert f"usage: reactionless {verb}" in capsys.readouterr().out, verb


def test_a_flag_the_verb_does_not_take_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["--json", "compose", "z1", "--out", "x.urdf"])
    assert info.value.code == 2
    assert "--json does not apply to `reactionless compose`" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["compose", "z1", "--out", "x.urdf", "--json"])


# --------------------------------------------------- exit codes tell the truth
def _faster_result(compute):
    """``compute`` (plan or retime), its result's accelerations tripled: beyond the limit."""

    def faster(*args, **kwargs):
        result = compute(*args, **kwargs)
        traj = result.trajectory
        return replace(result, trajectory=replace(traj, qdd=3.0 * traj.qdd))

    return faster


def test_plan_that_fails_its_limits_check_exits_1_and_writes_nothing(tmp_path, capsys, monkeypatch):
    from reactionless_pin import pipeline

    monkeypatch.setattr(pipeline, "plan", _faster_result(pipeline.plan))
    out = tmp_path / "p.npz"
    assert main(["plan", "planar_table1", "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("reactionless: error: the result fails its own")
    assert "acceleration" in err and "of its limit" in err
    assert list(tmp_path.iterdir()) == []


def test_plan_below_the_clearance_margin_exits_1_and_writes_nothing(tmp_path, capsys, monkeypatch):
    """The final check (not the planner's queries) finds a sample closer than the margin."""
    from reactionless_pin import pipeline

    real_verify = pipeline.verify_trajectory

    def verify(trajectory, robot, *, limits=None, collision=None):
        real_min = collision.min_clearance

        def min_clearance(thetas, com):
            return replace(real_min(thetas, com), distance=0.5 * collision.margin)

        collision.min_clearance = min_clearance
        return real_verify(trajectory, robot, limits=limits, collision=collision)

    monkeypatch.setattr(pipeline, "verify_trajectory", verify)
    out = tmp_path / "p.npz"
    assert main(["plan", "planar_obstacle", "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "below the margin" in err
    assert list(tmp_path.iterdir()) == []


def test_retime_that_fails_its_limits_check_exits_1_and_writes_nothing(
    planned, tmp_path, capsys, monkeypatch
):
    from reactionless_pin import retime

    out, _ = planned
    monkeypatch.setattr(retime, "retime_trajectory", _faster_result(retime.retime_trajectory))
    target = tmp_path / "r.npz"
    assert main(["retime", str(out), "--duration", "12", "--out", str(target)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "acceleration" in err and "of its limit" in err
    assert list(tmp_path.iterdir()) == []


def test_retime_checks_clearance_with_the_recorded_scenario(planned, tmp_path, capsys):
    """The recorded scenario's collision model is the check's: a 5 m margin fails it."""
    out, _ = planned
    traj = Trajectory.load(out)
    table = dict(traj.record.scenario_table, collision={"margin": 5.0})
    wide = tmp_path / "wide.npz"
    replace(traj, record=replace(traj.record, scenario_table=table)).save(wide)
    target = tmp_path / "r.npz"
    assert main(["retime", str(wide), "--duration", "12", "--out", str(target)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "below the margin 5 m" in err
    assert not target.exists()


def test_the_command_starts_without_the_numerical_libraries():
    """``--version`` and ``--help`` build the whole parser (every verb registered) and load
    none of numpy, pinocchio, scipy, casadi, fcl, trimesh: they start in a tenth of a second
    (benchmarks/latency.py measures it); ``import reactionless_pin`` loads none either."""
    heavy = ("numpy", "pinocchio", "scipy", "casadi", "fcl", "trimesh", "proxsuite")
    code = (
        "import sys, reactionless_pin; from reactionless_pin.cli import build_parser; "
        f"build_parser(); print(sorted(m for m in sys.modules if m.split('.')[0] in {heavy!r}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
