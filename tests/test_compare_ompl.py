"""Smoke tests of benchmarks/compare_ompl.py: the reactionless propagator and one short OMPL run."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

import compare_ompl as bench  # noqa: E402

from .conftest import TABLE1_CAPTURE  # noqa: E402

#: Round-off bound of one least-squares projection and of the model's sums
#: (a few hundred ulps of quantities of order 1).
ROUND_OFF = 1e-12


def _reactionless_state(robot, rng):
    theta = TABLE1_CAPTURE.copy()
    w = robot.project(theta, rng.uniform(-0.2, 0.2, robot.n))
    return theta, w


def test_jerk_step_keeps_reactionless_and_the_discrete_model(planar_robot, planar_limits):
    dyn = bench.ReactionlessDynamics(planar_robot, planar_limits, "jerk")
    rng = np.random.default_rng(0)
    theta, w = _reactionless_state(planar_robot, rng)
    x = np.concatenate([theta, w, np.zeros(planar_robot.n)])
    n, h = planar_robot.n, dyn.h
    accepted = 0
    for _ in range(40):
        u = rng.uniform(-planar_limits.jerk, planar_limits.jerk)
        y = dyn.step(x, u)
        if y is None:
            continue
        accepted += 1
        th, w0, a0 = x[:n], x[n : 2 * n], x[2 * n :]
        th1, w1, a1 = y[:n], y[n : 2 * n], y[2 * n :]
        R = planar_robot.reaction_matrix(th1)
        assert np.linalg.norm(R @ w1) <= ROUND_OFF * np.linalg.norm(R) * np.linalg.norm(w1)
        np.testing.assert_allclose(w1, w0 + 0.5 * h * (a0 + a1), rtol=0, atol=ROUND_OFF)
        expected = th + h * w0 + h * h / 3 * a0 + h * h / 6 * a1
        np.testing.assert_allclose(th1, expected, rtol=0, atol=ROUND_OFF)
        assert np.all(np.abs(a1 - a0) <= planar_limits.jerk * h * (1 + bench.LIMIT_SLACK))
        x = y
    assert accepted >= 20  # most random jerks are admissible from a consistent state


def test_jerk_step_rejects_an_acceleration_jump_forced_by_the_projection(
    planar_robot, planar_limits
):
    # An acceleration along Rᵀ at rest must be reversed by the projection within
    # one knot: a jump of ~2·|a| in h = 0.01 s, far beyond j_max h.
    dyn = bench.ReactionlessDynamics(planar_robot, planar_limits, "jerk")
    theta = TABLE1_CAPTURE.copy()
    normal = planar_robot.reaction_matrix(theta)[0]
    a = 0.5 * normal / np.abs(normal).max()
    x = np.concatenate([theta, np.zeros(planar_robot.n), a])
    assert dyn.step(x, np.zeros(planar_robot.n)) is None


def test_acceleration_step_keeps_reactionless(planar_robot, planar_limits):
    dyn = bench.ReactionlessDynamics(planar_robot, planar_limits, "acceleration")
    rng = np.random.default_rng(1)
    theta, w = _reactionless_state(planar_robot, rng)
    y = dyn.step(np.concatenate([theta, w]), np.zeros(planar_robot.n))
    assert y is not None and y.shape == (2 * planar_robot.n,)
    R = planar_robot.reaction_matrix(y[: planar_robot.n])
    w1 = y[planar_robot.n :]
    assert np.linalg.norm(R @ w1) <= ROUND_OFF * np.linalg.norm(R) * np.linalg.norm(w1)


#: The OMPL runs of the smoke tests, in a child interpreter: OMPL's nanobind
#: bindings report leaked instances on stderr at exit (the Python callbacks of a
#: SimpleSetup and its SpaceInformation refer to each other through C++), which
#: would end every test run. The child writes the rows as JSON to a file (OMPL
#: logs to stdout); its stderr is checked to hold nothing but that report.
_OMPL_RUNS = """
import json, pathlib, sys
sys.path.insert(0, sys.argv[1])
import numpy as np
import compare_ompl as bench

table1 = bench.load_problem("planar_table1")
setup = bench.build_setup(table1, "RRT")
out = {
    "root_goal_distance": setup.goal.distanceGoal(setup.root),
    "start_distance": float(np.abs(table1.capture.theta - table1.start).max()),
    "rrt": bench.run_ompl(table1, "RRT", seed=0, budget=0.3, control="jerk"),
    "sst": bench.run_ompl(table1, "SST", seed=0, budget=0.3, control="jerk"),
}
# A goal region that reaches to within 0.03 rad of the root: RRT solves it in a
# few hundred nodes, and the re-check walks the interpolated path knot by knot.
bench.GOAL_TOLERANCE = 2.07
out["exact"] = bench.run_ompl(table1, "RRT", seed=1, budget=5.0, control="jerk")
pathlib.Path(sys.argv[2]).write_text(json.dumps(out, default=lambda value: value.item()))
"""

#: What nanobind writes to stderr when a module's objects outlive the interpreter.
_LEAK_REPORT = ("nanobind: ", " - ", "See https://nanobind.readthedocs.io")


@pytest.fixture(scope="module")
def ompl_runs(tmp_path_factory) -> dict:
    if importlib.util.find_spec("ompl") is None:
        pytest.skip("ompl is not installed (a benchmark-only dependency)")
    out = tmp_path_factory.mktemp("ompl") / "runs.json"
    proc = subprocess.run(
        [sys.executable, "-c", _OMPL_RUNS, str(BENCHMARKS), str(out)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    other = [line for line in proc.stderr.splitlines() if not line.startswith(_LEAK_REPORT)]
    assert other == [], proc.stderr
    return json.loads(out.read_text())


def test_short_ompl_runs_are_recorded(ompl_runs):
    # The root is the capture state: its goal distance is its joint distance to the
    # start (the capture velocity, |θ̇| < 0.02 rad/s, is smaller).
    expected = ompl_runs["start_distance"]
    assert ompl_runs["root_goal_distance"] == pytest.approx(expected, rel=1e-12)
    row = ompl_runs["rrt"]
    assert row["constructible"] and row["nodes"] >= 1
    assert row["ok"] == (row["status"] == "Exact solution")
    sst = ompl_runs["sst"]
    assert sst["constructible"] or sst["why"]


def test_exact_ompl_solutions_pass_the_recheck(ompl_runs):
    row = ompl_runs["exact"]
    assert row["ok"], row
    check = row["verify"]
    assert check["knots"] > 2
    assert check["rel_reaction"] <= ROUND_OFF
    assert check["jerk_ratio"] <= 1 + bench.LIMIT_SLACK
    assert check["within_limits"]
    assert check["goal_distance"] <= 2.07


def test_report_of_saved_runs(tmp_path):
    """The report is generated from the rows: counts, bounds, sources, note and loads."""
    import argparse

    ours = [
        {"seed": s, "ok": True, "time": t, "nodes": 50, "load": 1.0}
        for s, t in enumerate([1, 2, 3])
    ]
    rrt = [
        {
            "seed": s,
            "ok": False,
            "constructible": True,
            "approximate": True,
            "time": 30.0,
            "nodes": 1000,
            "distance": 1.5,
            "load": 2.0,
        }
        for s in range(3)
    ]
    sst = [{"seed": 0, "ok": False, "constructible": False, "why": "no constructor defined!"}]
    results = {"planar_table1": {bench.OURS: ours, "RRT": rrt, "SST": sst}}
    args = argparse.Namespace(budget=30.0, control="jerk", seeds=3, runs=tmp_path / "runs.json")
    args.sources, args.note, args.notes = [], "Two runs at a time.", {}
    bench._save_runs(args.runs, args, results)
    saved, sources = bench._load_runs(args.runs, args)
    assert saved == results and sources == args.sources and len(sources) == 1
    text = bench.render(saved, args, "CMD")
    assert f"Source: {sources[0]}" in text and "Two runs at a time." in text
    assert "| planar_table1 | reactionless_pin | 3/3 | 2.000 | 1.500–2.500 | 50 |" in text
    assert (
        "| planar_table1 | oc.RRT | 0/3 | – | – | 1000 | 3 | 1.5 | "
        "< 0.0667 (never solved in 30 s) |" in text
    )
    assert "oc.SST | not constructible" in text
    assert "planar_table1: ours 1.0, oc.RRT 2.0." in text
    assert "the ratio is < 0.0667 (a bound, goal of ≤ 0.1 met)" in text
    # Rows of another budget are not reused.
    args.budget = 20.0
    assert bench._load_runs(args.runs, args) == ({}, [])
