"""Tests of reactionless_pin.topp: the proved lower bound of a path's duration (TOPP)."""

from __future__ import annotations

import importlib.util
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from reactionless_pin import topp
from reactionless_pin.errors import InputError, TimeScalingFailed
from reactionless_pin.limits import Limits
from reactionless_pin.path import PathEvaluator
from reactionless_pin.topp import NoTimeScaling, minimum_duration_bound

_BENCH = Path(__file__).resolve().parent.parent / "benchmarks" / "compare_toppra.py"
_spec = importlib.util.spec_from_file_location("compare_toppra", _BENCH)
compare_toppra = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(compare_toppra)

# ------------------------------------------------------------ the analytic case
# θ(t) = d t²/2, t ∈ [0, 4]: a straight line in joint space, x = t²/2 along d, from rest
# to the end velocity 4 d (ẋ = 4 with s2 = 1). Along the line |ẍ| ≤ A = min a_j/|d_j| = 5
# (joint 0) and ẋ ≤ V = min v_j/|d_j| = 4.5 (joint 1): bang-bang, accelerate 0 → 4.5,
# cruise, decelerate 4.5 → 4 over the distance D = 8.
D_LINE = np.array([0.2, -0.1])
A_LINE, V_LINE, X_END, XD_END = 5.0, 4.5, 8.0, 4.0
ACCEL_TIME = V_LINE / A_LINE + (V_LINE - XD_END) / A_LINE  # 0.9 s + 0.1 s
CRUISE = (X_END - V_LINE**2 / (2 * A_LINE) - (V_LINE**2 - XD_END**2) / (2 * A_LINE)) / V_LINE
EXACT = ACCEL_TIME + CRUISE  # 2.2333... s


def line_path(knots: int = 401) -> PathEvaluator:
    t = np.linspace(0.0, 4.0, knots)
    return PathEvaluator(
        t, np.outer(t**2 / 2, D_LINE), np.outer(t, D_LINE), np.tile(D_LINE, (knots, 1))
    )


LINE_LIMITS = Limits.build(2, acceleration=1.0, jerk=10.0, velocity=[1.0, 0.45])


@pytest.fixture(scope="module")
def line():
    return minimum_duration_bound(line_path(), LINE_LIMITS, joint_names=["j0", "j1"])


def test_the_bound_of_a_straight_line_is_its_bang_bang_time(line):
    # The discretised optimum converges from above at first order (5.5e-4 s at 4000
    # stages); the bound subtracts twice its change from the half grid, so it sits about
    # one such error below the exact time: a lower bound, within 1e-3 s of it.
    assert line.stages == 4000
    assert line.optimum > EXACT > line.bound > EXACT - 1e-3
    assert line.discretisation == pytest.approx(line.optimum - EXACT, rel=0.05)


def test_the_profile_is_the_bang_bang(line):
    # Leaving rest at ẍ = A: x = A τ²/2 = t²/2, so dt/dτ = √A from the start (b_0 free).
    assert line.b[0] == pytest.approx(A_LINE, rel=1e-12)
    # The acceleration of j0 is met while accelerating and braking, the velocity of j1
    # while cruising: shares of the time to 2e-3 (each switch is resolved to a stage,
    # 1e-3 s of path time).
    assert list(line.active) == ["the velocity of j1", "the acceleration of j0"]
    assert line.active["the velocity of j1"] == pytest.approx(CRUISE / EXACT, abs=2e-3)
    assert line.active["the acceleration of j0"] == pytest.approx(ACCEL_TIME / EXACT, abs=2e-3)
    assert line.binding == "the velocity of j1"
    # Inside the cruise: from x = V²/2A to X - (V² - ẋ_end²)/2A, in path time t = √(2x).
    braking = (V_LINE**2 - XD_END**2) / (2 * A_LINE)
    cruise = np.sqrt(2 * np.array([V_LINE**2 / (2 * A_LINE), X_END - braking]))
    assert cruise[0] < line.binding_time < cruise[1]
    assert line.max_residual <= topp.RESIDUAL_TOL


def test_the_error_halves_with_the_grid():
    coarse, fine = (
        minimum_duration_bound(line_path(), LINE_LIMITS, stages=n) for n in (1600, 3200)
    )
    assert (coarse.stages, fine.stages) == (1600, 3200)
    # First order: the error halves with the spacing (to 5 %: the next order).
    assert (coarse.optimum - EXACT) / (fine.optimum - EXACT) == pytest.approx(2.0, rel=0.05)


def test_a_start_at_rest_in_time_too_costs_time():
    """s1 = 0 (b_0 = 0) is slower than the free start on the same grid, by O(spacing)."""
    free = minimum_duration_bound(line_path(), LINE_LIMITS, stages=2000)
    rest = minimum_duration_bound(line_path(), LINE_LIMITS, stages=2000, s1=0.0)
    assert rest.b[0] == 0.0 and free.optimum < rest.optimum < free.optimum + 2e-3


# ---------------------------------------------------------- a reactionless path
@pytest.fixture(scope="module")
def synthetic(planar_robot):
    return compare_toppra.synthetic_path(planar_robot, knots=401, h=0.01)


def _torques(robot, theta, qd, qdd):
    """Joint torques by Pinocchio's RNEA of the free-flyer model (zero momentum, free
    fall): independent of the Schur complement of :func:`retime.torque_map`."""
    from reactionless_pin.freefloating import FreeFloatingModel

    model = FreeFloatingModel(robot)
    return np.array(
        [
            model.inverse_dynamics(
                robot.configuration(th, robot.base_position(th, np.zeros(3))), w, a
            )[2]
            for th, w, a in zip(theta, qd, qdd, strict=True)
        ]
    )


def _motion(path, bound, every=1):
    """θ, θ̇ = θ' √b, θ̈ = θ'' b + θ' u at the stages of a bound's profile (every few)."""
    i = np.arange(0, bound.stages, every)
    theta, d1, d2 = path(bound.grid[i])
    b, u = bound.b[i, None], bound.u[i, None]
    return theta, d1 * np.sqrt(b), d2 * b + d1 * u


@pytest.fixture(scope="module")
def torque_limited(planar_robot, synthetic, planar_limits):
    """The bound without effort limits; the limits with every joint's effort at 0.7 of
    the peak torque that bound's profile needs, the torque map and the bound under them."""
    from reactionless_pin.retime import torque_map

    free = replace(planar_limits, effort=np.full(planar_robot.n, np.inf))
    unlimited = minimum_duration_bound(synthetic, free)
    peak = np.abs(_torques(planar_robot, *_motion(synthetic, unlimited, every=10))).max(axis=0)
    limited = replace(free, effort=0.7 * peak)
    torque = torque_map(planar_robot, np.zeros(3))
    return unlimited, limited, torque, minimum_duration_bound(synthetic, limited, torque=torque)


def test_the_torque_limits_raise_the_bound_and_hold(planar_robot, synthetic, torque_limited):
    unlimited, limited, _, bound = torque_limited
    assert bound.bound > unlimited.optimum
    assert "effort" in bound.residuals and bound.max_residual <= topp.RESIDUAL_TOL
    assert next(iter(bound.active)).startswith("the effort of joint ")
    ratio = np.abs(_torques(planar_robot, *_motion(synthetic, bound, every=5))) / limited.effort
    # At the stages the torque rows are exact (P b + Q u): round-off of the two methods.
    assert 1.0 - 1e-6 <= ratio.max() <= 1.0 + 1e-9


def test_each_stage_lp_is_solved_exactly(synthetic, torque_limited):
    """The Fourier-Motzkin elimination of u gives the controllable set K_i of HiGHS's LP
    max / min b s.t. the stage's rows, 0 ≤ b ≤ cap and b + 2Δu ∈ K_{i+1}."""
    from scipy.optimize import linprog

    _, limited, torque, bound = torque_limited
    fine = topp._Stages.on_path(synthetic, limited, torque, 100.0, bound.stages)
    sets = bound.controllable
    for i in np.random.default_rng(0).choice(bound.stages, 40, replace=False):
        rows = np.column_stack([fine.p[i], fine.w[i]])
        two_h = 2.0 * fine.h[i]
        A_ub = np.vstack([rows, -rows, [[1.0, two_h]], [[-1.0, -two_h]]])
        b_ub = np.concatenate([np.ones(2 * rows.shape[0]), [sets[i + 1, 1], -sets[i + 1, 0]]])
        ends = [
            linprog([sign, 0.0], A_ub=A_ub, b_ub=b_ub, bounds=[(0, fine.cap[i]), (None, None)])
            for sign in (1.0, -1.0)
        ]
        assert all(end.status == 0 for end in ends)
        # HiGHS's primal feasibility tolerance is 1e-7 (relative to b ~ 1..1e4).
        np.testing.assert_allclose(sets[i], [ends[0].x[0], ends[1].x[0]], rtol=1e-7, atol=1e-9)


def test_the_returned_profile_is_checked(monkeypatch, synthetic, planar_limits):
    """A profile that breaks a stage's row is refused, whatever produced it."""
    solve = topp._parameterise

    def faster(stages, s1, s2):
        b, u, sets = solve(stages, s1, s2)
        b = b.copy()
        b[1:-1] *= 1.01
        return b, np.diff(b) / (2 * stages.h), sets

    monkeypatch.setattr(topp, "_parameterise", faster)
    with pytest.raises(TimeScalingFailed, match="violates the (acceleration|velocity)"):
        minimum_duration_bound(synthetic, planar_limits, stages=800)


def test_agrees_with_toppra_on_the_same_grid():
    """toppra's reachability analysis (seidel solver) on the same grid with its collocation
    scheme, from b_0 = 0 (toppra fixes the start: s1 = 0) and with s1 = 1."""
    ta = pytest.importorskip("toppra")
    import toppra.algorithm as algo
    import toppra.constraint as constraint
    from toppra.interpolator import AbstractGeometricPath

    ta.setup_logging("WARNING")
    path = line_path()
    geometric = type("P", (compare_toppra._ToppraPath, AbstractGeometricPath), {})(path)
    limits = LINE_LIMITS
    constraints = [
        constraint.JointAccelerationConstraint(
            np.column_stack([-limits.acceleration, limits.acceleration]),
            discretization_scheme=constraint.DiscretizationType.Collocation,
        ),
        constraint.JointVelocityConstraint(np.column_stack([-limits.velocity, limits.velocity])),
    ]
    for s1 in (0.0, 1.0):
        ours = minimum_duration_bound(path, limits, s1=s1, stages=800)
        instance = algo.TOPPRA(
            constraints, geometric, gridpoints=ours.grid, solver_wrapper="seidel"
        )
        _, sd, _ = instance.compute_parameterization(s1, 1.0)
        theirs = float(np.sum(2 * np.diff(ours.grid) / (sd[:-1] + sd[1:])))
        # seidel keeps a margin inside its sets: 1.3e-6 of b ~ 20 here, 1e-7 of T.
        np.testing.assert_allclose(sd**2, ours.b, rtol=0, atol=1e-5)
        assert ours.optimum == pytest.approx(theirs, rel=1e-6)


# -------------------------------------------------------- against the time scaling
@pytest.fixture(scope="module")
def table1():
    """planar_table1's plan (the built-in scenario, seed 0), its limits and torque map."""
    from reactionless_pin.pipeline import plan_scenario
    from reactionless_pin.retime import torque_map

    outcome = plan_scenario("planar_table1")
    traj, robot = outcome.trajectory, outcome.robot
    return traj, robot, traj.record.limits(robot), torque_map(robot, traj.com(robot))


def test_the_bound_is_below_the_local_minimum_time_scaling(table1):
    from reactionless_pin.retime import retime_trajectory

    traj, robot, limits, torque = table1
    bound = minimum_duration_bound(traj, limits, torque=torque, joint_names=robot.joint_names)
    fastest = retime_trajectory(robot, traj, None).scaling
    assert bound.bound < fastest.T
    # notes/timing.md: 3.1071 s against 3.1890 s (jerk, k = 10), the acceleration and
    # the velocity of joint3 set it.
    assert list(bound.active)[:2] == ["the acceleration of joint3", "the velocity of joint3"]
    # The grid: N and 2N agree to 1e-3, and the coarser bound is below the finer optimum.
    finer = minimum_duration_bound(traj, limits, torque=torque, stages=2 * bound.stages)
    assert abs(finer.optimum - bound.optimum) <= 1e-3 * bound.optimum
    assert bound.bound < finer.optimum


# ---------------------------------------------------------------- failures
@pytest.mark.parametrize(
    "kwargs",
    [
        {"s1": -1.0},
        {"s2": 0.0},
        {"s2": np.inf},
        {"max_scale": 1.0},
        {"stages": 1},
        {"stages": 2.5},
        {"stages": None},
        {"joint_names": ["a"]},
        {"limits": Limits.build(3, acceleration=1.0, jerk=1.0)},
        {"limits": "fast"},
    ],
)
def test_bad_input_raises_one_line(kwargs):
    options = {"limits": LINE_LIMITS, **kwargs}
    with pytest.raises(InputError) as info:
        minimum_duration_bound(line_path(), **options)
    assert "\n" not in str(info.value)


def test_a_free_start_needs_a_path_at_rest():
    """A path already moving along the line (ẋ = 1 over x ∈ [0, 1]) needs s1; with s1 =
    s2 = 1 the fastest is a triangle: ẋ_peak² = 1 + A · 1, T = 2 (ẋ_peak - 1) / A. Here
    θ'' = 0: the rows θ' u are exact for b linear, so the grid adds nothing but round-off."""
    t = np.linspace(0.0, 1.0, 11)
    moving = PathEvaluator(t, np.outer(t, D_LINE), np.tile(D_LINE, (11, 1)), np.zeros((11, 2)))
    with pytest.raises(InputError, match="rest"):
        minimum_duration_bound(moving, LINE_LIMITS)
    exact = 2 * (np.sqrt(1 + A_LINE) - 1) / A_LINE  # 0.5798 s
    bound = minimum_duration_bound(moving, LINE_LIMITS, s1=1.0)
    assert bound.b[0] == 1.0 and bound.bound == pytest.approx(exact, rel=1e-12)
    assert bound.discretisation <= 1e-12


def test_an_end_speed_the_limits_cannot_reach_raises():
    # Along the line ẍ ≤ 0.5 reaches ẋ² ≤ 2 · 0.5 · 8 = 8 < 16 = ẋ_end² by the end.
    slow = replace(LINE_LIMITS, acceleration=np.full(2, 0.1))
    with pytest.raises(NoTimeScaling, match="cannot reach its end velocity") as info:
        minimum_duration_bound(line_path(), slow, stages=800)
    assert 0.0 <= info.value.time < 4.0
    fast_end = replace(LINE_LIMITS, velocity=np.array([0.5, 0.45]))  # 0.8 rad/s at the end
    with pytest.raises(NoTimeScaling, match="end velocity"):
        minimum_duration_bound(line_path(), fast_end)
