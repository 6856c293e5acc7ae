"""Whole-motion optimization: short, exact, within every limit, checked independently."""

from __future__ import annotations

import time

import numpy as np
import pytest

from reactionless_pin.capture import solve_capture
from reactionless_pin.collision import CollisionModel
from reactionless_pin.dynamics import joint_torques
from reactionless_pin.knots import Boundary
from reactionless_pin.obstacles import ObstacleSpec
from reactionless_pin.optimize import (
    MotionSolvers,
    OptimizationFailed,
    direct_guess,
    optimize_motion,
)
from reactionless_pin.settings import OptimizeSettings
from reactionless_pin.trajectory import Trajectory

from .conftest import TABLE1_CAPTURE, TABLE1_EE_VELOCITY, TABLE1_START


@pytest.fixture(scope="module")
def table1(planar_robot, planar_limits):
    capture = solve_capture(
        planar_robot,
        TABLE1_START,
        ["arm1_ee", "arm2_ee"],
        joints=TABLE1_CAPTURE,
        ee_velocity=TABLE1_EE_VELOCITY,
    )
    solvers = MotionSolvers(planar_robot)
    initial = direct_guess(planar_robot, planar_limits, _ends(capture), solvers=solvers)
    return capture, solvers, initial


def _ends(capture) -> Boundary:
    """Rest at the start of table1, its capture state at the end."""
    return Boundary(np.array(TABLE1_START), capture.theta, capture.theta_dot, capture.com)


def _optimize(robot, limits, capture, solvers, initial, **options):
    return optimize_motion(
        robot, limits, _ends(capture), initial=initial, solvers=solvers, **options
    )


def _trajectory(robot, result, capture) -> Trajectory:
    meta = {"com": capture.com.tolist()}
    return Trajectory.from_knots(
        robot, result.t, result.theta, result.w, result.a, capture.com, meta
    )


@pytest.fixture(scope="module")
def table1_motion(planar_robot, planar_limits, table1):
    capture, solvers, initial = table1
    return _optimize(planar_robot, planar_limits, capture, solvers, initial)


def test_table1_is_shorter_than_the_papers_path_and_exact(
    planar_robot, planar_limits, table1, table1_motion
):
    capture = table1[0]
    result = table1_motion
    # the paper's path lasts 4.62 s and starts 2 degrees off; the joint limits alone
    # need 3.1 s for the largest move (2.09 rad at 1 rad/s, 1 rad/s^2)
    assert 3.0 <= result.duration <= 4.0
    traj = _trajectory(planar_robot, result, capture)
    report = traj.check(
        planar_robot,
        limits=planar_limits,
        start=TABLE1_START,
        capture=(capture.theta, capture.theta_dot),
    )
    assert report.max_base_rate <= 1e-12  # CRBA base block, independent of R
    assert report.limits_ok, report.format()
    assert report.start_error == 0.0 and report.capture_error <= 1e-12
    assert np.diff(traj.t).max() <= 0.01 + 1e-15
    assert result.reactionless_residual <= 1e-12 and result.model_residual <= 1e-9


def test_the_motion_arrives_reactionless_to_second_order(planar_robot, table1, table1_motion):
    """d/dt (R θ̇) = R a + (dR/dt) θ̇ = 0 at the capture, with dR/dt from central differences
    of Pinocchio's reaction matrix along θ̇ (independent of the CasADi model): the motion
    stays reactionless up to the capture, so its last interval does not turn the base."""
    theta, w, a = table1_motion.theta[-1], table1_motion.w[-1], table1_motion.a[-1]
    eps = 1e-6  # central differences: error ~eps^2 times R's third derivative, round-off ~1e-10
    R = planar_robot.reaction_matrix
    rate = R(theta) @ a + (R(theta + eps * w) - R(theta - eps * w)) / (2 * eps) @ w
    assert np.abs(rate).max() <= 1e-8 * np.abs(R(theta)).max()


def test_torques_stay_within_the_urdf_effort(planar_robot, table1, table1_motion):
    traj = _trajectory(planar_robot, table1_motion, table1[0])
    torques = joint_torques(planar_robot, traj, warn=False)
    assert torques.peak.max() <= planar_robot.effort_limit.min()
    assert table1_motion.effort_ratio == pytest.approx(
        (torques.peak / planar_robot.effort_limit).max(), rel=1e-9
    )


def test_no_standing_still_half_way(table1_motion):
    inside = (table1_motion.t > 0.3) & (table1_motion.t < table1_motion.duration - 0.3)
    speed = np.abs(table1_motion.w[inside]).max(axis=1)
    assert speed.min() > 1e-3


def test_same_inputs_same_motion_bit_for_bit(planar_robot, planar_limits, table1, table1_motion):
    capture, solvers, initial = table1
    again = _optimize(planar_robot, planar_limits, capture, MotionSolvers(planar_robot), initial)
    for key in ("t", "theta", "w", "a"):
        assert np.array_equal(getattr(again, key), getattr(table1_motion, key))


def test_tighter_effort_limits_hold_on_every_sample(planar_robot, planar_limits, table1):
    capture, solvers, initial = table1
    effort = np.full(planar_robot.n, 40.0)  # below the 51 N m the free optimum needs
    result = _optimize(planar_robot, planar_limits, capture, solvers, initial, effort=effort)
    traj = _trajectory(planar_robot, result, capture)
    assert joint_torques(planar_robot, traj, warn=False).peak.max() <= 40.0
    assert traj.check(planar_robot, limits=planar_limits).limits_ok


def test_an_obstacle_near_the_optimum_is_cleared(
    planar_robot, planar_limits, table1, table1_motion
):
    """A sphere that the obstacle-free optimum grazes: the rounds keep the margin."""
    capture, solvers, initial = table1
    free = CollisionModel.from_robot(planar_robot, margin=0.02)
    mid = table1_motion.theta[len(table1_motion.t) // 2]
    tip = planar_robot.frame_positions(mid, ["arm1_ee"], capture.com)[0]
    sphere = ObstacleSpec("sphere", np.array([0.1]), tip + np.array([0.0, 0.11, 0.0]))
    model = CollisionModel.from_robot(planar_robot, [sphere], margin=0.02)
    assert model.first_collision(table1_motion.theta, capture.com) is not None
    assert free.first_collision(table1_motion.theta, capture.com) is None
    result = _optimize(planar_robot, planar_limits, capture, solvers, initial, collision=model)
    traj = _trajectory(planar_robot, result, capture)
    report = traj.check(planar_robot, limits=planar_limits, collision=model)
    assert report.collision_free and report.limits_ok


def test_a_spent_budget_raises(planar_robot, planar_limits, table1):
    capture, solvers, initial = table1
    with pytest.raises(OptimizationFailed, match="deadline"):
        _optimize(
            planar_robot, planar_limits, capture, solvers, initial, deadline=time.perf_counter()
        )


def test_a_deadline_after_a_verified_round_keeps_its_motion(
    monkeypatch, planar_robot, planar_limits, table1
):
    """IPOPT stopped by the deadline in a later round: the best verified motion so far is
    the result (it used to be lost with the round), and it passes the independent check."""
    from reactionless_pin import optimize

    capture, solvers, initial = table1
    real, verified = optimize._solve_round, []
    real_check = optimize._refine_and_check

    def stopped_after_a_verified_round(problem, reference):
        if verified:
            # the deadline passes (the run's inputs are frozen: forced for the test)
            object.__setattr__(problem, "deadline", time.perf_counter() - 1.0)
            raise OptimizationFailed("deadline: the planning budget is spent")
        return real(problem, reference)

    def check(problem, candidate):
        result = real_check(problem, candidate)
        verified.append(result)
        return result

    monkeypatch.setattr(optimize, "_solve_round", stopped_after_a_verified_round)
    monkeypatch.setattr(optimize, "_refine_and_check", check)
    result = _optimize(planar_robot, planar_limits, capture, solvers, initial)
    assert len(verified) == 1 and np.array_equal(result.theta, verified[0].theta)
    assert result.stopped and not verified[0].stopped  # the deadline ended the rounds
    report = _trajectory(planar_robot, result, capture).check(planar_robot, limits=planar_limits)
    assert report.limits_ok


def _problem_for(robot, limits, capture, solvers, collision=None):
    """The optimizer's per-run state for table1, as optimize_motion builds it."""
    from reactionless_pin import optimize

    no_effort = np.full(robot.n, np.inf)
    settings = OptimizeSettings()
    return optimize._Problem.new(
        robot, limits, _ends(capture), no_effort, collision, settings, solvers, None
    )


def test_a_motion_over_its_rate_limits_but_clear_is_the_next_reference(
    planar_robot, planar_limits, table1, table1_motion
):
    """A round's motion that breaks a rate limit (here: the jerk limit halved) but keeps its
    position limits and clearance is the next round's reference (it holds the round's
    progress in duration); one that collides is not (the round's reference stays)."""
    from dataclasses import replace

    from reactionless_pin import optimize

    capture, solvers, _ = table1
    m = table1_motion
    candidate = optimize._initial_motion(m.motion, OptimizeSettings())
    halved = replace(planar_limits, jerk=planar_limits.jerk / 2)
    problem = _problem_for(planar_robot, halved, capture, solvers)
    with pytest.raises(optimize._Retry, match="jerk") as info:
        optimize._refine_and_check(problem, candidate)
    assert info.value.next_reference is candidate
    mid = m.theta[len(m.t) // 2]
    tip = planar_robot.frame_positions(mid, ["arm1_ee"], capture.com)[0]
    sphere = ObstacleSpec("sphere", np.array([0.05]), tip)
    model = CollisionModel.from_robot(planar_robot, [sphere], margin=0.02)
    problem = _problem_for(planar_robot, halved, capture, solvers, collision=model)
    with pytest.raises(optimize._Retry, match="jerk") as info:
        optimize._refine_and_check(problem, candidate)
    assert info.value.next_reference is None


def test_torque_rows_are_the_first_order_expansion_of_the_torques(
    planar_robot, planar_limits, table1, table1_motion
):
    """On the reference time-scaled by τ (θ̄, θ̄̇/τ, θ̄̈/τ²) a row equals the exact torque
    τ̄/τ² less the cap; off it (a change δ of the path) the row's error is second order:
    halving δ quarters it."""
    from dataclasses import replace

    import casadi as ca

    from reactionless_pin import collocation, optimize
    from reactionless_pin.freefloating import affine_torques

    capture, solvers, _ = table1
    m = table1_motion
    reference = optimize._initial_motion(m.motion, OptimizeSettings())
    problem = _problem_for(planar_robot, planar_limits, capture, solvers)
    problem = replace(problem, effort=np.full(planar_robot.n, 50.0))
    problem.caps.loaded = set(range(planar_robot.n))
    table = optimize._torque_table(problem, reference)
    N, n = reference.spacing.size, planar_robot.n
    E = table.shape[0] // N
    caps = table[:, -1]

    def rows(knots, tau):
        Th, W, A = (ca.DM(knots[:, i * n : (i + 1) * n].T) for i in range(3))
        return np.asarray(collocation._torque_rows(Th, W, A, tau, ca.DM(table.T), N, E)).ravel()

    def exact(knots):
        tau = affine_torques(
            solvers.dynamics, capture.com, knots[1:, :n], knots[1:, n : 2 * n], knots[1:, 2 * n :]
        )
        # rows per knot: joint i's + side, then its - side, for the joints in order
        return np.stack([tau, -tau], axis=2).reshape(N * E)

    def scaled(tau):
        knots = reference.knots.copy()
        knots[:, n : 2 * n] /= tau
        knots[:, 2 * n :] /= tau**2
        return knots

    for tau in (1.0, 0.7):
        # two evaluation orders of the same sums: round-off of |τ| ≲ 100 N m
        np.testing.assert_allclose(rows(scaled(tau), tau) + caps, exact(scaled(tau)), atol=1e-9)
    rng = np.random.default_rng(2)
    delta = rng.normal(size=reference.knots.shape) * np.repeat([0.02, 0.05, 0.2], n)
    errors = []
    for step in (1.0, 0.5):
        moved = scaled(0.8) + step * delta
        errors.append(np.abs(rows(moved, 0.8) + caps - exact(moved)).max())
    # second order: halving the change quarters the error (0.3: room for third order)
    assert errors[1] < 0.3 * errors[0]


def test_a_round_much_longer_than_the_best_is_not_refined(monkeypatch):
    """A shortest-motion round that ends over LONGER_THAN_BEST times the best verified
    duration fails unrefined (its refinement, T/0.01 samples, once ran 83 s past the
    deadline) and halves the trust region; the rounds go on and the best is returned."""
    from types import SimpleNamespace

    from reactionless_pin import optimize

    durations = iter([10.0, 10.0 * optimize.LONGER_THAN_BEST + 1e-9, 9.0])
    refined = []

    def solve_round(problem, reference):  # on 40 segments: each motion fits its grid
        return SimpleNamespace(T=next(durations), spacing=np.full(40, 1 / 40))

    def refine_and_check(problem, candidate):
        refined.append(candidate.T)
        return SimpleNamespace(duration=candidate.T)

    monkeypatch.setattr(optimize, "_solve_round", solve_round)
    monkeypatch.setattr(optimize, "_refine_and_check", refine_and_check)
    monkeypatch.setattr(optimize, "_settled", lambda *args: len(refined) == 2)
    trusts = []
    real_check = optimize._check_not_longer

    def check(problem, candidate, best):
        trusts.append(problem.progress.trust)
        real_check(problem, candidate, best)

    monkeypatch.setattr(optimize, "_check_not_longer", check)
    problem = SimpleNamespace(
        progress=SimpleNamespace(trust=0.5, rounds=0),
        settings=OptimizeSettings(),
        robust=None,
        deadline=time.perf_counter() + 60.0,
    )
    best = optimize._rounds(problem, reference=SimpleNamespace(T=12.0))
    assert refined == [10.0, 9.0] and best.duration == 9.0
    # the skipped round halved the trust region (0.5 grew to its 0.5 cap, then 0.25)
    assert trusts == [0.5, 0.5, 0.25]


def test_a_later_round_starts_from_the_last_solves_multipliers(planar_robot, planar_limits, table1):
    """After round 1, a round of the same NLP is solved by its warm solver from the last
    solve's multipliers, and ends where a cold solve of the same round ends (IPOPT's
    optimality tolerance is 1e-4; the durations agree to 1e-3 relative)."""
    from reactionless_pin import optimize

    capture, solvers, initial = table1
    problem = _problem_for(planar_robot, planar_limits, capture, solvers)
    reference = optimize._initial_motion(initial, problem.settings)
    problem.progress.rounds = 1
    first = optimize._solve_round(problem, reference)
    last = problem.progress.last_solve
    assert last is not None and last.lam_g.size == last.nlp.lbg.size
    problem.progress.rounds, before = 2, problem.progress.iterations
    warm = optimize._solve_round(problem, first)
    assert last.nlp.warm_solver.stats()["iter_count"] == problem.progress.iterations - before
    problem.progress.last_solve = None  # the cold start of the same round
    cold = optimize._solve_round(problem, first)
    assert last.nlp.solver.stats()["iter_count"] > 0
    assert pytest.approx(cold.T, rel=1e-3) == warm.T


def test_a_failed_first_round_from_a_plan_is_retried_within_a_trust_region(
    planar_robot, planar_limits, table1, table1_motion, monkeypatch
):
    """Round 1 has no trust region; when its IPOPT solve from a feasible start (a plan)
    ends far from feasible (here made to, by refusing its iterate once) the next round
    tries again inside half the trust radius, like any later round, instead of giving up
    on the optimization (a generated servicer kept its 19 s search plan this way; the
    retried rounds reach 9 s). From an infeasible guess (a repair) it still gives up."""
    from reactionless_pin import optimize

    capture, solvers, initial = table1
    calls, trusts = [], []
    real_worth, real_bounds = optimize.worth_refining, optimize._variable_bounds

    def refuse_the_first(status, violation):
        calls.append(status)
        return len(calls) > 1 and real_worth(status, violation)

    def bounds(problem, reference, nlp):
        trusts.append((problem.progress.rounds, problem.progress.trust))
        return real_bounds(problem, reference, nlp)

    monkeypatch.setattr(optimize, "worth_refining", refuse_the_first)
    monkeypatch.setattr(optimize, "_variable_bounds", bounds)
    plan = table1_motion
    result = _optimize(planar_robot, planar_limits, capture, solvers, plan, feasible=True)
    assert trusts[:2] == [(1, 0.5), (2, 0.25)]  # round 2 inside half the radius
    assert result.rounds >= 2 and result.duration <= plan.duration * (1 + 1e-9)
    report = _trajectory(planar_robot, result, capture).check(planar_robot, limits=planar_limits)
    assert report.ok, report.format()
    calls.clear()
    with pytest.raises(OptimizationFailed, match=r"\(round 1\)"):
        _optimize(planar_robot, planar_limits, capture, solvers, initial)


def test_a_small_jerk_excess_is_taken_off_the_kept_share_not_divided_into_it():
    """The refined jerk is the coarse one (at ``keep`` of the limit) plus the refinement's
    correction c. With c fixed, dividing ``keep`` by the excess approaches the limit
    without reaching it (a servicer: 1.006, 1.003, ..., 1.0001 in 12 rounds); taking the
    excess off reaches it in one retry. A large excess (the correction grows with speed)
    is divided into it as before, and none changes nothing."""
    from reactionless_pin.optimize import _tightened_jerk

    keep, c = 0.5, 0.506  # excess 1.006
    for _ in range(12):
        keep /= keep + c
    assert keep + c > 1.0  # the old rule: still over after 12 retries
    keep = _tightened_jerk(0.5, 0.5 + c)
    assert keep + c <= 1.0
    assert _tightened_jerk(0.9, 2.5) == 0.9 / 2.5  # round 1's 2-4x: as before
    assert _tightened_jerk(0.7, 0.98) == 0.7


@pytest.mark.parametrize(
    ("duration", "segments"), [(10.0, 40), (20.0, 40), (39.15, 79), (90.0, 80)]
)
def test_a_long_initial_motion_gets_segments_of_at_most_half_a_second(duration, segments):
    """max_segments (40) holds up to 20 s; past it the segments stay within
    LONGEST_SEGMENT (0.5 s), up to twice max_segments."""
    from types import SimpleNamespace

    from reactionless_pin import optimize

    still = np.zeros((11, 2))
    motion = SimpleNamespace(t=np.linspace(0.0, duration, 11), theta=still, w=still, a=still)
    coarse = optimize._initial_motion(motion, OptimizeSettings())
    assert coarse.spacing.size == segments
    assert pytest.approx(duration, rel=1e-15) == coarse.T


def test_a_verified_round_longer_than_its_grid_is_cut_anew():
    """A verified round's motion is the next reference on its own grid while the grid
    holds it; one that came out longer than its segments of LONGEST_SEGMENT hold is
    resampled from its verified samples onto the grid an initial motion of its duration
    gets (a 24 s plan's 49 segments, a 40 s round: 80)."""
    from types import SimpleNamespace

    from reactionless_pin import optimize

    problem = SimpleNamespace(settings=OptimizeSettings())
    t = np.linspace(0.0, 40.0, 4001)
    theta = np.column_stack([np.sin(t / 7.0), np.cos(t / 5.0)])
    w = np.column_stack([np.cos(t / 7.0) / 7.0, -np.sin(t / 5.0) / 5.0])
    a = np.column_stack([-np.sin(t / 7.0) / 49.0, -np.cos(t / 5.0) / 25.0])
    verified = SimpleNamespace(t=t, theta=theta, w=w, a=a)
    fits = optimize._CoarseMotion(40.0, np.full(80, 1 / 80), np.zeros((81, 6)))
    assert optimize._next_reference(problem, fits, verified) is fits
    grown = optimize._CoarseMotion(40.0, np.full(49, 1 / 49), np.zeros((50, 6)))
    cut = optimize._next_reference(problem, grown, verified)
    assert cut.spacing.size == 80 and pytest.approx(40.0, rel=1e-15) == cut.T
    knot_times = 40.0 * np.arange(81) / 80
    # the knots are the verified motion's at the new grid's times (linear interpolation
    # of its 0.01 s samples errs by ~h²/8 |θ''| = 5e-7 rad)
    expected = np.column_stack([np.interp(knot_times, t, column) for column in theta.T])
    np.testing.assert_allclose(cut.knots[:, :2], expected, atol=1e-6)
