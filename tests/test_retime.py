"""Retiming trajectory files: the paper's Fig. 9 experiment on planar_table1 (issue 5).

The path is planned like the paper's: stopping within 2° of the start
(``exact_start=False``), no whole-motion optimization, which gives a 5.2 s path
(the paper's lasts 4.62 s).
"""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from reactionless_pin.capture import solve_capture
from reactionless_pin.cli import main
from reactionless_pin.errors import InfeasibleDuration, TimeScalingFailed
from reactionless_pin.path import as_path
from reactionless_pin.planner import plan
from reactionless_pin.retime import retime_trajectory, torque_map
from reactionless_pin.settings import PlannerSettings
from reactionless_pin.topp import minimum_duration_bound
from reactionless_pin.trajectory import Trajectory

from .conftest import TABLE1_CAPTURE, TABLE1_EE_VELOCITY, TABLE1_START


@pytest.fixture(scope="module")
def paper_path(planar_robot, planar_limits):
    capture = solve_capture(
        planar_robot,
        TABLE1_START,
        ["arm1_ee", "arm2_ee"],
        joints=TABLE1_CAPTURE,
        ee_velocity=TABLE1_EE_VELOCITY,
    )
    settings = PlannerSettings(exact_start=False, goal_tolerance=np.deg2rad(2.0), optimize=False)
    return plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings).trajectory


# The path's shortest retiming is 4.40 s (k = 20): 4.5 s is the paper's "faster" case.
@pytest.mark.parametrize("target", [4.5, 6.0, "0.9x", "1.3x"])
def test_fig9_retiming(paper_path, planar_robot, planar_limits, target):
    T = (
        paper_path.duration * {"0.9x": 0.9, "1.3x": 1.3}[target]
        if isinstance(target, str)
        else target
    )
    result = retime_trajectory(planar_robot, paper_path, T, k=20)
    traj, scaling = result.trajectory, result.scaling
    assert abs(traj.duration - T) <= 1e-9 and abs(scaling.T - T) <= 1e-9
    # s2 = 1: the capture state is kept.
    assert np.abs(traj.qd[-1] - paper_path.qd[-1]).max() <= 1e-9
    assert np.abs(traj.q[-1] - paper_path.q[-1]).max() <= 1e-12
    # The solver's own check grid is 10x denser than its grid; relative excess ≤ 1e-6.
    assert scaling.max_violation <= 1e-6
    report = traj.check(planar_robot, limits=planar_limits)
    assert report.max_acceleration_ratio <= 1.0 and report.max_velocity_ratio <= 1.0
    # velocities projected exactly onto the null space: round-off at the samples
    assert report.max_base_rate <= 1e-12 and report.start_speed == 0.0
    # The geometric path is unchanged: every retimed sample is the original path at t(τ).
    original = as_path(paper_path)
    theta, _, _ = original(scaling.t_of_tau(traj.t))
    assert np.abs(theta - traj.q).max() <= 1e-6
    # The record keeps what the planner recorded and adds the scaling.
    recorded = traj.record.time_scaling
    assert recorded.k == 20 and recorded.original_duration == paper_path.duration
    assert recorded.boundaries == tuple(scaling.boundaries.tolist())
    assert replace(traj.record, time_scaling=None) == paper_path.record


def test_shorter_than_the_proved_bound_is_refused_with_the_bound(paper_path, planar_robot):
    with pytest.raises(InfeasibleDuration) as info:
        retime_trajectory(planar_robot, paper_path, 1.0, k=20)
    assert 1.0 < info.value.bound < paper_path.duration


def _rnea_torques(robot, traj):
    """Joint torques of the samples by Pinocchio's RNEA of the free-flyer model (base
    twist of zero momentum, base acceleration of free fall): independent of the Schur
    complement that the time scaling's torque map uses."""
    from reactionless_pin.freefloating import FreeFloatingModel

    model, com = FreeFloatingModel(robot), traj.com(robot)
    taus = []
    for th, w, a in zip(traj.q, traj.qd, traj.qdd, strict=True):
        q = robot.configuration(th, robot.base_position(th, com))
        taus.append(model.inverse_dynamics(q, w, a)[2])
    return np.array(taus)


def test_retiming_enforces_the_effort_limits(paper_path, planar_robot):
    """Without effort limits the fastest retiming needs a peak torque that the path
    itself reaches near its end (where s2 = 1 fixes the speed): below it, retiming is
    refused (the torque rows are on); at the URDF's limit, every sample is within it."""
    limits = paper_path.record.limits(planar_robot)
    free = replace(limits, effort=np.full(6, np.inf))
    fastest = retime_trajectory(planar_robot, paper_path, None, k=20, limits=free)
    peak = np.abs(_rnea_torques(planar_robot, fastest.trajectory)).max(axis=0)
    with pytest.raises(TimeScalingFailed, match="near its end"):
        retime_trajectory(
            planar_robot, paper_path, None, k=20, limits=replace(free, effort=0.9 * peak)
        )
    within = retime_trajectory(planar_robot, paper_path, None, k=20, limits=limits)
    assert within.scaling.violations.effort is not None
    ratio = np.abs(_rnea_torques(planar_robot, within.trajectory)) / limits.effort
    assert ratio.max() <= 1.0 + 1e-6  # the scaling's accuracy on its check grid


# ------------------------------------------------------- the command's exit codes
# On planar_table1's plan (the built-in scenario, seed 0, optimized): its shortest
# retiming passes the check (the paper path's above does not: its acceleration jumps at
# the segment boundaries exceed the jerk limit on finite differences).
@pytest.fixture(scope="module")
def table1(tmp_path_factory):
    """planar_table1's plan, saved, and the proved lower bound of its duration."""
    from reactionless_pin.pipeline import plan_scenario

    outcome = plan_scenario("planar_table1")
    traj, robot = outcome.trajectory, outcome.robot
    path = tmp_path_factory.mktemp("table1") / "plan.npz"
    traj.save(path)
    torque = torque_map(robot, traj.com(robot))
    return path, minimum_duration_bound(traj, traj.record.limits(robot), torque=torque).bound


def _retime(source, out, *options):
    return main(["retime", str(source), *options, "--out", str(out)])


@pytest.fixture(scope="module")
def shortest(table1, tmp_path_factory):
    """``retime --min-duration`` (k = 10, jerk limited): the local solve's best, written."""
    out = tmp_path_factory.mktemp("shortest") / "min.npz"
    assert _retime(table1[0], out, "--min-duration") == 0
    return Trajectory.load(out)


def _quoted(pattern: str, text: str) -> float:
    match = re.search(pattern, text)
    assert match, text
    return float(match.group(1))


def test_min_duration_writes_the_shortest_scaling_found(table1, shortest):
    source, bound = table1
    assert bound < shortest.duration < Trajectory.load(source).duration
    assert shortest.record.time_scaling.k == 10


def test_below_the_proved_bound_exits_2_naming_it(table1, tmp_path, capsys):
    source, bound = table1
    assert _retime(source, tmp_path / "r.npz", "--duration", f"{0.95 * bound:.6f}") == 2
    err = capsys.readouterr().err
    # Printed to 6 digits, computed on the solver's limits (within 1e-6 of the recorded).
    quoted = _quoted(r"no less than ([0-9.]+) s \(proved without the jerk limit", err)
    assert quoted == pytest.approx(bound, rel=1e-5)
    assert list(tmp_path.iterdir()) == []


def test_between_the_bound_and_the_shortest_found_exits_1_quoting_both(
    table1, shortest, tmp_path, capsys
):
    source, bound = table1
    requested = (bound + shortest.duration) / 2
    assert _retime(source, tmp_path / "r.npz", "--duration", f"{requested:.6f}") == 1
    err = capsys.readouterr().err
    assert _quoted(r"the shortest found is ([0-9.]+) s", err) == pytest.approx(
        shortest.duration, rel=1e-5
    )
    assert _quoted(r"no less than ([0-9.]+) s", err) == pytest.approx(bound, rel=1e-5)
    assert list(tmp_path.iterdir()) == []
