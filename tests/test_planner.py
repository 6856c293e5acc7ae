"""Algorithm 1 end to end on the planar robot: guarantees, determinism, hooks, failures."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest

from reactionless_pin.capture import solve_capture
from reactionless_pin.errors import InputError, PlanningFailed
from reactionless_pin.planner import plan
from reactionless_pin.settings import PlannerSettings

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


@pytest.fixture(scope="module")
def search_plan(planar_robot, planar_limits, capture):
    """The search's own plan, without the whole-motion optimization."""
    settings = PlannerSettings(seed=0, optimize=False)
    return plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings)


def test_table1_meets_every_guarantee(table1_plan, planar_robot, planar_limits, capture):
    traj = table1_plan.trajectory
    report = traj.check(
        planar_robot,
        limits=planar_limits,
        start=TABLE1_START,
        capture=(capture.theta, capture.theta_dot),
    )
    # Base rate re-derived from the CRBA base block (independent of R): round-off at the
    # samples (DESIGN: <= 1e-12 rad/s), <= 1e-6 rad/s between them.
    assert report.max_base_rate <= 1e-12 and report.max_base_rate_between <= 1e-6
    assert report.attitude_change <= 1e-5
    # Exact start at rest (steering), capture state exactly the tree's root.
    assert report.start_error <= 1e-9
    assert np.array_equal(traj.qd[0], np.zeros(6)) and np.array_equal(traj.qdd[0], np.zeros(6))
    assert report.capture_error <= 1e-9
    # Limits on the saved samples and their finite differences (rest before t = 0).
    assert report.limits_ok, report.format()
    assert report.ok, report.format()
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
    assert report.ok and report.max_base_rate <= 1e-12 and report.start_error <= 1e-9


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


def test_collision_hook_is_honoured(planar_robot, planar_limits, capture, search_plan):
    """A ball on the unobstructed path: the planner sees every knot and goes around it."""
    tree_part = search_plan.trajectory.q[search_plan.steer.knots :]
    ball = FakeBall(tree_part[len(tree_part) // 2], 0.1)
    result = plan(
        planar_robot,
        TABLE1_START,
        capture,
        planar_limits,
        settings=PlannerSettings(seed=0, goal_bias=0.5, time_limit=60, optimize=False),
        collision=ball,
    )
    assert ball.seen >= len(result.trajectory.t)  # every knot of the result was checked
    clearance = np.linalg.norm(result.trajectory.q - ball.center, axis=1).min()
    assert clearance >= ball.radius
    # the search does not model joint torques (the whole-motion optimization does)
    rates_only = replace(planar_limits, effort=np.full(planar_robot.n, np.inf))
    assert result.trajectory.check(planar_robot, limits=rates_only).limits_ok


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
    """time_limit bounds steering too: every steering call gets a deadline no later than
    t0 + time_limit, nor than steer_time_limit after the call (steer's own tests show
    IPOPT stops there)."""
    import reactionless_pin.steer as steer_module

    calls = []
    original = steer_module.steer

    def spy(*args, **kwargs):
        calls.append((time.perf_counter(), kwargs["deadline"]))
        return original(*args, **kwargs)

    monkeypatch.setattr(steer_module, "steer", spy)
    settings = PlannerSettings(seed=0)
    before = time.perf_counter()
    result = plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings)
    assert calls
    first = calls[0][0]  # the search's clock started between `before` and the first call
    for called, deadline in calls:
        assert deadline <= first + settings.time_limit
        assert deadline <= called + settings.steer_time_limit
        assert deadline >= before + min(settings.time_limit, settings.steer_time_limit)
    # a plan that ends within its budget does not depend on it
    assert np.array_equal(result.trajectory.q, table1_plan.trajectory.q)


@pytest.mark.parametrize(
    "settings, match",
    [
        (PlannerSettings(goal_tolerance=0.0), "goal_tolerance"),
        (PlannerSettings(goal_bias=0.0), "goal_bias"),
        (PlannerSettings(h=0.02), r"h must be in \(0, 0.01\] s"),
    ],
)
def test_bad_settings(planar_robot, planar_limits, capture, settings, match):
    with pytest.raises(InputError, match=match):
        plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings)


# ------------------------------------------------- the search stops only for a reason
#: A joint-space ball around the start: descent is cut at its surface and every
#: steering result ends inside it, so no plan exists for this "obstacle".
def blocked_start(radius=0.3):
    return FakeBall(TABLE1_START, radius)


def blocked_failure(robot, limits, capture, settings) -> PlanningFailed:
    """The planner's failure on planar_table1 with the start inside the blocked ball."""
    with pytest.raises(PlanningFailed) as info:
        plan(robot, TABLE1_START, capture, limits, settings=settings, collision=blocked_start())
    return info.value


def test_paper_setting_may_stop_when_the_descent_stalls(planar_robot, planar_limits, capture):
    """goal_bias = 1 (explicit): the paper's behaviour, the stall error with its advice."""
    settings = PlannerSettings(goal_bias=1.0, connect_radius=1e-6)  # no steering
    err = blocked_failure(planar_robot, planar_limits, capture, settings)
    assert err.reason == "goal-biased descent stalled"
    assert "goal_bias" in err.advice and err.advice in str(err)
    # never inside the ball: max-norm ≥ 2-norm / √n
    assert err.best_distance >= 0.3 / np.sqrt(6)


def test_default_search_explores_until_the_budget(planar_robot, planar_limits, capture):
    """Same problem with the defaults: no stall error, the tree grows until the budget."""
    settings = PlannerSettings(time_limit=2.0, connect_radius=1e-6)
    err = blocked_failure(planar_robot, planar_limits, capture, settings)
    assert err.reason == "time limit" and "planner.time_limit" in err.advice
    assert err.elapsed >= settings.time_limit


def test_node_budget_has_its_own_advice(planar_robot, planar_limits, capture):
    settings = PlannerSettings(max_nodes=5)
    with pytest.raises(PlanningFailed) as info:
        plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings)
    assert info.value.reason == "node limit" and info.value.nodes == 5
    assert "planner.max_nodes" in str(info.value)


def test_a_capture_that_left_a_joint_limit_is_a_dead_end(planar_robot, planar_limits):
    """Joint 1 captured 1e-6 rad below its upper limit, moving away from it: the motion
    came from beyond the limit. The root's first step backward cannot stop before the
    limit (its bounds cross: a proof about the step), so the tree cannot grow."""
    theta = TABLE1_CAPTURE.copy()
    theta[0] = planar_robot.upper[0] - 1e-6
    theta_dot = planar_robot.project(theta, np.array([-1.0, 0, 0, 0, 0, 0]))
    theta_dot *= 0.05 / abs(theta_dot[0])  # reactionless, joint 1 at -0.05 rad/s
    leaving = solve_capture(
        planar_robot, TABLE1_START, FRAMES, joints=theta, joint_velocity=theta_dot
    )
    settings = PlannerSettings(connect_radius=1e-6)
    with pytest.raises(PlanningFailed) as info:
        plan(planar_robot, TABLE1_START, leaving, planar_limits, settings=settings)
    assert info.value.reason == "dead end" and info.value.nodes == 1
    assert "limits" in info.value.advice


def test_a_root_whose_linearised_step_is_certified_empty_is_parked_not_dead(
    planar_robot, capture, monkeypatch
):
    """Limits no step from the capture state meets (1e-9 rad/s², rad/s³): the first pass's
    QP is certified empty, which proves nothing about the exact step. The root stays in
    the tree; since that QP does not involve the target, it is not extended again
    (parked), and the search stops with "no step found", not "dead end"."""
    from reactionless_pin import planner
    from reactionless_pin.limits import Limits

    searches = []
    monkeypatch.setattr(planner, "Search", _recording(planner.Search, searches))
    tiny = Limits.for_robot(planar_robot, 1e-9, 1e-9)  # rad/s², rad/s³
    settings = PlannerSettings(connect_radius=1e-6)
    with pytest.raises(PlanningFailed) as info:
        plan(planar_robot, TABLE1_START, capture, tiny, settings=settings)
    assert info.value.reason == "no step found" and info.value.nodes == 1
    assert "not proved impossible" in info.value.advice
    (search,) = searches
    assert search.stats.parked == 1 and search.stats.infeasible == 0
    assert search.stats.unresolved == 1
    stats = search.extender.stats
    assert stats.linearisation_infeasible == 1 and stats.proven_infeasible == 0
    assert not search.tree.alive[0]  # not extended again ...:
    assert search.tree.size == 1  # ... but kept: the root is still the tree


def _recording(cls, found: list):
    """A subclass of the planner's Search that appends each instance to ``found``."""

    class Recorded(cls):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            found.append(self)

    return Recorded


@pytest.mark.parametrize("repeats", [False, True])
def test_an_unresolved_step_keeps_its_node_unless_it_repeats_for_every_target(
    planar_robot, planar_limits, capture, monkeypatch, repeats
):
    """The root's first extension stops with a linearised QP certified empty. From a later
    pass (its R depends on the target: repeats False) the root is extended again; from
    the first pass (repeats True) it is parked. Neither is counted as proven."""
    from reactionless_pin import extend, planner

    real, calls = extend.Extender._step, []

    def first_certified(self, state, target):
        calls.append(state.theta.copy())
        if len(calls) == 1:
            self.stats.unresolved += 1
            self.stats.linearisation_infeasible += 1
            raise extend._NoStep(extend.UNRESOLVED, certified=True, repeats=repeats)
        return real(self, state, target)

    monkeypatch.setattr(extend.Extender, "_step", first_certified)
    searches = []
    monkeypatch.setattr(planner, "Search", _recording(planner.Search, searches))
    settings = PlannerSettings(connect_radius=1e-6, max_nodes=3)
    with pytest.raises(PlanningFailed) as info:
        plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings)
    (search,) = searches
    assert search.stats.infeasible == 0 and search.stats.unresolved == 1
    extended_from_root = sum(np.array_equal(theta, capture.theta) for theta in calls)
    if repeats:
        assert info.value.reason == "no step found" and search.stats.parked == 1
        assert extended_from_root == 1 and search.tree.size == 1
    else:
        assert info.value.reason == "node limit" and search.stats.parked == 0
        assert extended_from_root >= 2 and search.tree.parent[1] == 0


class Wall:
    """Collision hook: every knot farther than ``radius`` [rad] from ``center`` collides."""

    def __init__(self, center, radius):
        self.center, self.radius, self.calls = np.asarray(center), radius, 0

    def first_collision(self, thetas, com=None):
        self.calls += 1
        bad = np.flatnonzero(np.abs(thetas - self.center).max(axis=1) > self.radius)
        return int(bad[0]) if bad.size else None


def test_a_tree_boxed_in_by_collisions_is_a_dead_end(planar_robot, planar_limits, capture):
    """A node's first knot is fixed by its state (to h³ j/3 rad): a node whose first knot
    collides is not extended again, and an edge cut by a collision leaves a node that is
    not extended either. Walled in 1e-4 rad around the capture configuration (the capture
    speed leaves it within a few knots), the search ends as a dead end after a handful of
    extensions, not at its budget."""
    wall = Wall(capture.theta, 1e-4)
    settings = PlannerSettings(connect_radius=1e-6, time_limit=60.0)
    with pytest.raises(PlanningFailed) as info:
        plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings, collision=wall)
    assert info.value.reason == "dead end" and "obstacles" in info.value.advice
    assert info.value.nodes <= 2 and wall.calls <= 3
    assert info.value.elapsed < settings.time_limit


def test_a_plan_that_breaks_effort_unrepaired_is_discarded_and_the_search_goes_on(
    planar_robot, planar_limits, capture, monkeypatch
):
    """A connection whose plan breaks an effort limit, when the optimization fails on it,
    is no plan: the search records the failure and connects again within its budget."""
    from reactionless_pin import planner
    from reactionless_pin.connect import OptimizationReport, OptimizationStatus

    real, calls, searches = planner.shorten, [], []

    def first_fails(problem, settings, solvers, plan_):
        calls.append(searches[0].tree.size)
        if len(calls) == 1:
            failed = OptimizationStatus.FAILED
            return plan_, OptimizationReport(failed, float(plan_.t[-1]), 2.0, 0.0, reason="test")
        return real(problem, settings, solvers, plan_)

    monkeypatch.setattr(planner, "shorten", first_fails)
    monkeypatch.setattr(planner, "Search", _recording(planner.Search, searches))
    result = plan(
        planar_robot, TABLE1_START, capture, planar_limits, settings=PlannerSettings(seed=0)
    )
    assert len(calls) == 2 and result.discarded == 1
    assert calls[1] >= calls[0]  # the same tree, grown on
    kept = (OptimizationStatus.OPTIMIZED, OptimizationStatus.KEPT)
    assert result.optimization.status in kept
    assert result.trajectory.check(planar_robot, limits=planar_limits).limits_ok


def test_counters_are_reported(table1_plan):
    summary = table1_plan.summary()
    qp = summary["qp"]
    assert set(qp) == {
        "solves",
        "dual",
        "rejected",
        "proven_infeasible",
        "linearisation_infeasible",
        "unresolved",
        "inexact",
    }
    assert qp["inexact"] == 0  # every step's answer came from the active-set solve
    assert qp["solves"] >= table1_plan.nodes - 1  # at least one QP per knot of the tree
    assert 0 < qp["dual"] <= qp["solves"]  # the exact dual solve answered, ProxQP the rest
    # no step of this plan was refused, proved or not
    assert summary["infeasible"] == summary["unresolved"] == summary["parked"] == 0
    assert qp["proven_infeasible"] == qp["linearisation_infeasible"] == 0
    assert summary["steer_attempts"] >= 1 and summary["steer_time"] > 0
    assert 0 <= summary["explorations"] <= summary["iterations"]


# --------------------------------------- proofs of impossibility stop before the search
TABLE1_TOML = """
name = "t"
[robot]
urdf = "planar_dual_arm"
end_effectors = ["arm1_ee", "arm2_ee"]
[start]
joints = [2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708]
[capture]
joints = [0.7854, -0.7854, 0.5236, -0.7854, 1.0472, 0.5236]
ee_velocity = [[0.01, -0.02, 0.0], [0.0, 0.015, 0.0]]
[limits]
acceleration = 1.0
jerk = 10.0
"""


@pytest.fixture
def never_plan(monkeypatch):
    """The pipeline's planner, replaced by one that fails the test if it is called."""
    import reactionless_pin.pipeline as pipeline

    def planner(*args, **kwargs):
        raise AssertionError("the search ran although the problem is proven impossible")

    monkeypatch.setattr(pipeline, "plan", planner)
    return pipeline.plan_scenario


def test_start_in_collision_is_raised_before_planning(tmp_path, never_plan):
    from reactionless_pin.errors import CollisionError

    text = TABLE1_TOML + '[[obstacles]]\nshape = "sphere"\nsize = 0.3\nposition = [0, 0, 0]\n'
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(CollisionError) as info:
        never_plan(tmp_path / "s.toml")
    assert info.value.what == "start"


def test_capture_in_collision_is_raised_before_planning(tmp_path, never_plan, capture):
    from reactionless_pin.errors import CollisionError
    from reactionless_pin.robot import SpaceRobot

    robot = SpaceRobot.from_urdf("planar_dual_arm")
    tip = robot.frame_positions(capture.theta, ["arm1_ee"], capture.com)[0]
    obstacle = f'[[obstacles]]\nshape = "sphere"\nsize = 0.05\nposition = {tip.tolist()}\n'
    (tmp_path / "s.toml").write_text(TABLE1_TOML + obstacle)
    with pytest.raises(CollisionError) as info:
        never_plan(tmp_path / "s.toml")
    assert info.value.what == "capture"


def test_unreachable_capture_is_raised_before_planning(tmp_path, never_plan):
    from reactionless_pin.errors import CaptureUnreachable

    text = TABLE1_TOML.replace(
        "ee_velocity = [[0.01, -0.02, 0.0], [0.0, 0.015, 0.0]]",
        "ee_velocity = [[0.01, -0.02, 0.5], [0.0, 0.015, 0.0]]",  # out of the plane
    )
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(CaptureUnreachable):
        never_plan(tmp_path / "s.toml")


def test_no_null_space_is_raised_before_planning(tmp_path, never_plan):
    from reactionless_pin.errors import NoNullSpace

    from .urdf_factory import dual_arm_urdf

    arm = dict(prefix="a_", mount=(0, 0.5, 0), lengths=[1.0], masses=[5.0], ee="a_ee")
    (tmp_path / "one.urdf").write_text(dual_arm_urdf(arms=[arm]))
    text = (
        'name = "one"\n[robot]\nurdf = "one.urdf"\nend_effectors = ["a_ee"]\n'
        "[start]\njoints = [0.1]\n[capture]\njoints = [0.5]\n[limits]\n"
        "acceleration = 1.0\njerk = 10.0\n"
    )
    (tmp_path / "s.toml").write_text(text)
    with pytest.raises(NoNullSpace):
        never_plan(tmp_path / "s.toml")


def test_the_tree_starts_with_the_departure_acceleration(
    search_plan, planar_robot, planar_limits, capture
):
    """The search's plan ends at the capture state with the acceleration that keeps it
    reactionless."""
    from reactionless_pin.extend import Extender

    ext = Extender(planar_robot, planar_limits)
    expected = ext.departure_acceleration(capture.theta, -capture.theta_dot)
    np.testing.assert_array_equal(search_plan.trajectory.qdd[-1], expected)


def test_a_colliding_steering_motion_is_repaired_into_the_plan(
    monkeypatch, planar_robot, planar_limits, capture
):
    """Steering that reports its (exact) motion as colliding hands it to the whole-motion
    optimization; the repaired motion is the plan, verified like any other. (The collision
    model here has no obstacle: the hook only stands in for a colliding steering result.)"""
    from reactionless_pin import steer as steering
    from reactionless_pin.collision import CollisionModel

    real = steering.steer
    asked = []

    def colliding(*args, **kwargs):
        asked.append(kwargs["settings"].stop_at_collision)
        motion = real(*args, **kwargs)
        raise steering.SteeringCollided(0.0, "collision at knot 1 (test)", motion)

    monkeypatch.setattr(steering, "steer", colliding)
    model = CollisionModel.from_robot(planar_robot, margin=0.01)
    result = plan(
        planar_robot,
        TABLE1_START,
        capture,
        planar_limits,
        settings=PlannerSettings(seed=0),
        collision=model,
    )
    assert result.repairs >= 1 and result.optimization.repaired
    # a planner that repairs asks steering to stop at the first colliding horizon
    assert asked and all(asked)
    assert result.steer is None and result.summary()["steer"] == {}
    traj = result.trajectory
    assert traj.duration == pytest.approx(result.optimization.duration)
    report = traj.check(planar_robot, limits=planar_limits, start=TABLE1_START, collision=model)
    assert report.limits_ok and report.collision_free and report.start_error <= 1e-9


def test_an_inexact_steering_motion_is_repaired_into_the_plan(
    monkeypatch, planar_robot, planar_limits, capture
):
    """Steering whose motion missed only its tolerance (SteeringInexact: the refinement
    stalled) hands it to the whole-motion optimization like a colliding one; the repaired
    motion is the plan and passes the check."""
    from reactionless_pin import steer as steering
    from reactionless_pin.collision import CollisionModel

    real, inexact = steering.steer, []

    def stalled(*args, **kwargs):
        motion = real(*args, **kwargs)
        if len(inexact) < 1:  # the first attempt only
            inexact.append(motion)
            raise steering.SteeringInexact(2e-7, "Solve_Succeeded, but (test)", motion)
        return motion

    monkeypatch.setattr(steering, "steer", stalled)
    model = CollisionModel.from_robot(planar_robot, margin=0.01)
    result = plan(
        planar_robot, TABLE1_START, capture, planar_limits,
        settings=PlannerSettings(seed=0), collision=model,
    )  # fmt: skip
    assert inexact and result.repairs == 1 and result.optimization.repaired
    report = result.trajectory.check(
        planar_robot, limits=planar_limits, start=TABLE1_START, collision=model
    )
    assert report.limits_ok and report.collision_free and report.start_error <= 1e-9


def test_a_repair_whose_cap_ended_its_rounds_is_shortened_further(
    monkeypatch, planar_robot, planar_limits, capture
):
    """A repair that returns its best verified motion because its attempt's cap ended the
    rounds (``stopped``) is not the plan yet: the rounds go on from it (the shortening,
    within ``optimize_time_limit``), and the report adds both stages' rounds and time."""
    from reactionless_pin import optimize, planner
    from reactionless_pin import steer as steering
    from reactionless_pin.collision import CollisionModel

    real_steer, real_optimize = steering.steer, optimize.optimize_motion
    calls = []

    def colliding(*args, **kwargs):
        motion = real_steer(*args, **kwargs)
        raise steering.SteeringCollided(0.0, "collision at knot 1 (test)", motion)

    def optimize_motion(*args, **kwargs):
        result = real_optimize(*args, **kwargs)
        calls.append(result)
        # the repair (first call) as if its cap had cut its rounds after this motion
        return replace(result, stopped=True) if len(calls) == 1 else result

    monkeypatch.setattr(steering, "steer", colliding)
    monkeypatch.setattr(optimize, "optimize_motion", optimize_motion)
    shortened = []
    real_shorten = planner.shorten_repair

    def shorten_repair(*args):
        out = real_shorten(*args)
        shortened.append(out)
        return out

    monkeypatch.setattr(planner, "shorten_repair", shorten_repair)
    model = CollisionModel.from_robot(planar_robot, margin=0.01)
    result = plan(
        planar_robot, TABLE1_START, capture, planar_limits, collision=model,
        settings=PlannerSettings(seed=0),
    )  # fmt: skip
    assert len(calls) == 2 and len(shortened) == 1
    repair, more = calls
    report = result.optimization
    assert report.repaired and report.rounds == repair.rounds + more.rounds
    assert report.search_duration > repair.duration  # the repair's start, not its motion
    assert result.trajectory.duration == pytest.approx(min(repair.duration, more.duration))
    check = result.trajectory.check(
        planar_robot, limits=planar_limits, start=TABLE1_START, collision=model
    )
    assert check.limits_ok and check.collision_free and check.start_error <= 1e-9


def test_without_the_optimization_steering_tries_longer_horizons_after_a_collision(
    monkeypatch, planar_robot, planar_limits, capture
):
    """With ``optimize`` off a colliding steering motion cannot be repaired, so steering
    goes on to its longer horizons (``stop_at_collision`` False)."""
    from reactionless_pin import steer as steering
    from reactionless_pin.collision import CollisionModel

    real, asked = steering.steer, []

    def recording(*args, **kwargs):
        asked.append(kwargs["settings"].stop_at_collision)
        return real(*args, **kwargs)

    monkeypatch.setattr(steering, "steer", recording)
    model = CollisionModel.from_robot(planar_robot, margin=0.01)
    settings = PlannerSettings(seed=0, optimize=False)
    plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings, collision=model)
    assert asked and not any(asked)


def test_a_robust_optimizer_setting_gives_the_robust_plan_and_its_report(
    planar_robot, planar_limits, capture, table1_plan
):
    """``[planner.optimizer.robust]`` runs the robust stage on the shortened plan: the plan
    is the robust motion (longer than the shortest, within its slack) and the summary
    carries the stage's report; without the table the report has no ``robust`` key."""
    from reactionless_pin.settings import RobustSettings

    robust = RobustSettings(bus_inertia=0.1, bus_com=0.01, link_mass=0.05)
    settings = PlannerSettings(seed=0)
    settings = replace(settings, optimizer=settings.optimizer.with_robust(robust))
    result = plan(planar_robot, TABLE1_START, capture, planar_limits, settings=settings)
    report = result.optimization.robust
    assert report["status"] == "improved" and report["rms"] < report["nominal_rms"]
    # the same shortest motion as the default plan's, then the robust one within its slack
    assert report["nominal_duration"] == table1_plan.trajectory.t[-1]
    assert report["duration"] == result.trajectory.t[-1] <= report["max_duration"]
    assert result.summary()["optimization"]["robust"] == report
    assert "robust" not in table1_plan.summary()["optimization"]
