"""Smoke tests of benchmarks/compare_drake.py: Drake's joints are ours by name, the
constraint Jacobians are right, and a solved point keeps the formulation's constraints.

Skipped where pydrake is not installed (it is a ``bench`` extra, not a CI dependency).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pydrake")

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

import compare_drake as bench  # noqa: E402

from reactionless_pin.robot import SpaceRobot  # noqa: E402

#: Knot intervals of the solved smoke problem: few, so that it solves in seconds.
SMOKE_KNOTS = 12
#: Forward kinematics of the same model in two libraries: round-off of a few products
#: of rotations and offsets of order 1 m.
FK_TOL = 1e-9
#: The solvers' constraint tolerance is 1e-9 on momentum rows of order |R| |θ̇|: the
#: reactionless residual relative to that size, with room for the row scaling.
REACTION_RTOL = 1e-6


@pytest.fixture(scope="module")
def problem():
    return bench.load_problem("planar_table1")


@pytest.fixture(scope="module")
def drake_robot(problem):
    robot = problem.prepared.robot
    return bench.DrakeRobot(robot.urdf_path, robot.joint_names, robot.plane_normal)


def _random_inside(robot: SpaceRobot, rng) -> np.ndarray:
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return rng.uniform(lo, hi)


@pytest.mark.parametrize("urdf", ["planar_dual_arm", "dual_z1"])
def test_forward_kinematics_agree_by_joint_name(urdf):
    robot = SpaceRobot.from_urdf(urdf)
    rng = np.random.default_rng(3)
    theta = _random_inside(robot, rng)
    # Drake's θ in a shuffled joint order: the mapping must follow the names.
    order = rng.permutation(robot.n)
    shuffled = bench.DrakeRobot(robot.urdf_path, [robot.joint_names[i] for i in order], None)
    for frame in ("arm1_ee", "arm2_ee"):
        ours = robot.frame_positions(theta, [frame])[0]
        drake = shuffled.frame_position(theta[order], frame)
        np.testing.assert_allclose(drake, ours, rtol=0, atol=FK_TOL)
    # A wrong mapping (Drake's θ in our order after the shuffle) would move the hands.
    wrong = [shuffled.frame_position(theta, f) for f in ("arm1_ee", "arm2_ee")]
    assert (
        np.abs(np.array(wrong) - robot.frame_positions(theta, ["arm1_ee", "arm2_ee"])).max() > 1e-3
    )


def _central_jacobian(f, x, eps=1e-6):
    return np.array([(f(x + eps * e) - f(x - eps * e)) / (2 * eps) for e in np.eye(x.size)]).T


def test_knot_rows_jacobian_matches_finite_differences(drake_robot):
    n = drake_robot.n
    x = np.random.default_rng(0).uniform(-1.0, 1.0, 3 * n + 9)

    def rows(y):
        parts = y[:n], y[n : 2 * n], y[2 * n : 2 * n + 3], y[2 * n + 3 : 3 * n + 3], y[3 * n + 3 :]
        return drake_robot.knot_rows(*parts)

    jac = rows(x)[1]
    # Central differences: truncation ~eps² |f'''|, round-off ~1e-16 |f| / eps.
    np.testing.assert_allclose(
        jac, _central_jacobian(lambda y: rows(y)[0], x), rtol=0, atol=1e-6 * np.abs(jac).max()
    )
    y = np.random.default_rng(1).uniform(-1.0, 1.0, 6 * n + 1)
    y[-1] = 3.0  # T [s]
    jac = bench.collocation_rows(y, n, SMOKE_KNOTS)[1]
    fd = _central_jacobian(lambda z: bench.collocation_rows(z, n, SMOKE_KNOTS)[0], y)
    np.testing.assert_allclose(jac, fd, rtol=0, atol=1e-8)


def test_solved_point_keeps_the_formulation(problem, drake_robot):
    guess = bench.straight_line_guess(problem, SMOKE_KNOTS)
    res = bench.solve_drake(problem, drake_robot, "ipopt", guess, budget=40.0)
    assert res.converged, res.status
    knots, p = res.knots, problem.prepared
    robot, lim = p.robot, p.limits
    # Reactionless at every knot, measured with our own model (Pinocchio's R).
    w_max = np.abs(knots.w).max()
    for theta, w in zip(knots.theta, knots.w, strict=True):
        R = robot.reaction_matrix(theta)
        assert np.abs(R @ w).max() <= REACTION_RTOL * np.linalg.norm(R, 2) * w_max
    # The ends are fixed variables: exact.
    np.testing.assert_array_equal(knots.theta[0], problem.start)
    np.testing.assert_array_equal(knots.w[0], 0.0)
    np.testing.assert_array_equal(knots.a[0], 0.0)
    np.testing.assert_array_equal(knots.theta[-1], p.capture.theta)
    np.testing.assert_array_equal(knots.w[-1], p.capture.theta_dot)
    # Collocation defects and limits at the knots, to the solver's tolerance.
    for k in range(SMOKE_KNOTS):
        x = np.concatenate([*(v[k] for v in (knots.theta, knots.w, knots.a))])
        x1 = np.concatenate([*(v[k + 1] for v in (knots.theta, knots.w, knots.a))])
        defects = bench.collocation_rows(np.concatenate([x, x1, [knots.T]]), robot.n, SMOKE_KNOTS)
        assert np.abs(defects[0]).max() <= 10 * bench.FEASIBILITY
    h = knots.T / SMOKE_KNOTS
    assert np.all(np.abs(knots.a) <= lim.acceleration)
    assert np.all(np.abs(knots.w) <= lim.velocity)
    assert np.all(np.abs(np.diff(knots.a, axis=0)) <= lim.jerk * h + 10 * bench.FEASIBILITY)
    assert bench.bang_bang_time(problem) * 0.5 < knots.T < 10 * bench.bang_bang_time(problem)
    # Our verdict sees the same point (at the knots, its base rate is the CRBA's).
    verdict = bench.verify(problem, knots)
    assert verdict.knot_rate <= REACTION_RTOL * w_max
