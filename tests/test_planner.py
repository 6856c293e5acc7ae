"""Algorithm 1 end to end on the planar robot: guarantees, determinism, hooks, failures."""

from __future__ import annotations

import time

import numpy as np
import pytest

from reactionless_pin.capture import solve_capture
from reactionless_pin.errors import InputError, PlanningFailed
from reactionless_pin.planner import PlannerSettings, plan

from .conftest import TABLE1_CAPTURE, TABLE1_EE_VELOCITY, TABLE1_START

FRAMES = ["arm1_ee", "arm2_ee"]


@pytest.fixture(scope="module")
def capture(planar_robot):
    return solve_capture(
        planar_robot, TABLE1_START, FRAMES, joints=TABLE1_CAPTURE, ee_velocity=TABLE1_EE_VELOCITY
    )


@pytest.fixture(scope="module")
def table1_plan(planar_robot, planar_limits, capture):
    return plan(
        planar_robot, TABLE1_START, capture, planar_limits, settings=PlannerSettings(seed=0)
    )


def test_table1_meets_every_guarantee(table1_plan, planar_robot, planar_limits, capture):
    traj = table1_plan.trajectory
    report = traj.check(
        planar_robot,
        limits=planar_limits,
        start=TABLE1_START,
        capture=(capture.theta, capture.theta_dot),
    )
    # Base rate re-derived from the CRBA base block (independent of R): round-off.
    assert report.max_base_rate <= 1e-6 and report.attitude_change <= 1e-5
    # Exact start at rest (steering), capture state exactly the tree's root.
    assert report.start_error <= 1e-6
    assert np.array_equal(traj.qd[0], np.zeros(6)) and np.array_equal(traj.qdd[0], np.zeros(6))
    assert report.capture_error <= 1e-8
    # Limits on the saved samples and their finite differences (rest before t = 0).
    assert report.limits_ok, report.format()
    assert report.max_acceleration_ratio_fd <= 1.0 + 1e-9
    assert report.max_jerk_ratio_fd <= 1.0 + 1e-9
    # The file contract: forward time, spacing ≤ 0.01 s, base pose from the fixed COM.
    assert traj.t[0] == 0.0 and np.diff(traj.t).max() <= 0.01 + 1e-12
    com = np.asarray(traj.record.com)
    for j in (0, len(traj.t) // 2, -1):
        np.testing.assert_allclose(planar_robot.base_position(traj.q[j], com), traj.base[j, :3])


def test_samples_are_consistent_with_the_knot_model(table1_plan):
    """Finite differences of q agree with the mean of qd over each interval (cubic model)."""
    traj = table1_plan.trajectory
    dt = np.diff(traj.t)[:, None]
    # Exact for the constant-jerk model up to h²·jerk/12 ≤ 1e-4·10/12 rad/s.
    err = np.abs(np.diff(traj.q, axis=0) / dt - 0.5 * (traj.qd[1:] + traj.qd[:-1]))
    assert err.max() <= 1e-4 * 10 / 12 + 1e-12


def test_same_seed_same_trajectory_bit_for_bit(planar_robot, planar_limits, capture, table1_plan):
    again = plan(
        planar_robot, TABLE1_START, capture, planar_limits, settings=PlannerSettings(seed=0)
    )
    for key in ("t", "q", "qd", "qdd", "base"):
        assert np.array_equal(getattr(again.trajectory, key), getattr(table1_plan.trajectory, key))


def test_random_sampling_with_lower_goal_bias(planar_robot, planar_limits, capture):
    result = plan(
        planar_robot,
        TABLE1_START,
        capture,
        planar_limits,
        settings=PlannerSettings(seed=3, goal_bias=0.5),
    )
    report = result.trajectory.check(planar_robot, limits=planar_limits)
    assert report.limits_ok and report.max_base_rate <= 1e-6 and report.start_error <= 1e-6


class FakeBall:
    """A fake obstacle: a ball of joint configurations; counts the knots it is shown."""

    def __init__(self, center, radius):
        self.center = center
        self.radius = radius
        self.seen = 0

    def first_collision(self, thetas, com):
        self.seen += len(thetas)
        bad = np.flatnonzero(np.linalg.norm(thetas - self.center, axis=1) < self.radius)
        return int(bad[0]) if bad.size else None


def test_collision_hook_is_honoured(planar_robot, planar_limits, capture, table1_plan):
    """A ball on the unobstructed path: the planner sees every knot and goes around it."""
    tree_part = table1_plan.trajectory.q[table1_plan.steer["knots"] :]
    ball = FakeBall(tree_part[len(tree_part) // 2], 0.1)
    result = plan(
        planar_robot,
        TABLE1_START,
        capture,
        planar_limits,
        settings=PlannerSettings(seed=0, goal_bias=0.5, time_limit=60),
        collision=ball,
    )
    assert ball.seen >= len(result.trajectory.t)  # every knot of the result was checked
    clearance = np.linalg.norm(result.trajectory.q - ball.center, axis=1).min()
    assert clearance >= ball.radius
    assert result.trajectory.check(planar_robot, limits=planar_limits).limits_ok


def test_budget_exhausted_raises_with_context(planar_robot, planar_limits, capture):
    with pytest.raises(PlanningFailed) as info:
        plan(
            planar_robot,
            TABLE1_START,
            capture,
            planar_limits,
            settings=PlannerSettings(time_limit=0.02),
        )
    err = info.value
    assert err.nodes >= 1 and err.elapsed >= 0.02 and err.best_distance > 0
    assert "time limit" in str(err)


def test_steering_is_bounded_by_the_planning_budget(
    planar_robot, planar_limits, capture, table1_plan, monkeypatch
):
    """time_limit bounds steering too: every steering call gets the deadline
    t0 + time_limit (steer's own tests show IPOPT stops there)."""
    import reactionless_pin.steer as steer_module

    deadlines = []
    original = steer_module.steer

    def spy(*args, **kwargs):
        deadlines.append(kwargs["deadline"])
        return original(*args, **kwargs)

    monkeypatch.setattr(steer_module, "steer", spy)
    before = time.perf_counter()
    result = plan(
        planar_robot, TABLE1_START, capture, planar_limits, settings=PlannerSettings(seed=0)
    )
    after = time.perf_counter()
    assert deadlines and len(set(deadlines)) == 1
    assert before + 60.0 <= deadlines[0] <= after + 60.0  # PlannerSettings().time_limit = 60 s
    # a plan that ends within its budget does not depend on it
    assert np.array_equal(result.trajectory.q, table1_plan.trajectory.q)


@pytest.mark.parametrize(
    "settings, match",
    [
        (PlannerSettings(goal_tolerance=0.0), "goal_tolerance"),
        (PlannerSettings(goal_bias=0.0), "goal_bias"),
        (PlannerSettings(h=0.02), "knot spacing"),
    ],
)
def test_bad_settings(planar_robot, planar_limits, capture, settings, match):
    with pytest.raises(InputError, match=match):
        plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings)
