"""Refinement of coarse knots onto the file's grid: exact subdivision, R w = 0 at every knot."""

from __future__ import annotations

import numpy as np
import pytest

from reactionless_pin.knots import advance, defects
from reactionless_pin.refine import FineRefiner, fine_grid, model_jacobian, step_metric
from reactionless_pin.symbolic import SymbolicRobot


@pytest.fixture(scope="module")
def coarse(planar_robot):
    """Coarse knots of the knot model (smooth accelerations from rest), not reactionless."""
    N, H = 12, 0.25
    s = np.linspace(0, 1, N + 1)[:, None]
    a = 0.3 * np.sin(2 * np.pi * s * np.array([1.0, 0.7, 1.3, 0.9, 1.1, 0.6]))
    theta = [np.array([2.3, -1.5, -1.5, -2.3, 1.5, 1.5])]
    w = [np.zeros(planar_robot.n)]
    for k in range(N):
        th, v = advance(theta[-1], w[-1], a[k], a[k + 1], H)
        theta.append(th)
        w.append(v)
    return np.hstack([np.array(theta), np.array(w), a]), np.full(N, H)


def test_fine_grid_keeps_every_coarse_knot_and_the_cubic(coarse):
    knots, durations = coarse
    t, fine, spacing, owner = fine_grid(knots, durations, 0.01)
    assert spacing.max() <= 0.01 + 1e-15 and np.allclose(np.diff(t), spacing)
    n = knots.shape[1] // 3
    at_knots = np.concatenate([[0], np.cumsum(np.bincount(owner))])
    np.testing.assert_array_equal(fine[at_knots], knots)
    # consecutive fine knots obey the model exactly: the pieces are the coarse cubic
    e_theta, e_w = defects(fine[:, :n], fine[:, n : 2 * n], fine[:, 2 * n :], spacing[:, None])
    assert max(np.abs(e_theta).max(), np.abs(e_w).max()) <= 1e-12


def test_refine_puts_every_knot_on_the_constraint_and_keeps_the_ends(planar_robot, coarse):
    robot = planar_robot
    knots, durations = coarse
    _, fine, spacing, _ = fine_grid(knots, durations, 0.01)
    ends = fine[[0, -1]].copy()
    n = robot.n
    before = max(
        abs(robot.reaction_matrix(th) @ w).max() for th, w in fine[:, : 2 * n].reshape(-1, 2, n)
    )
    limits = type("L", (), {})()
    limits.velocity, limits.acceleration, limits.jerk = np.ones(n), np.ones(n), 10 * np.ones(n)
    residual = FineRefiner(SymbolicRobot(robot)).refine(fine, spacing, limits)
    assert residual <= 1e-12
    np.testing.assert_array_equal(fine[[0, -1]], ends)
    after = max(  # the interior knots (the ends are kept as given)
        abs(robot.reaction_matrix(fine[k, :n]) @ fine[k, n : 2 * n]).max()
        for k in range(1, len(fine) - 1)
    )
    # |R w| in kg m^2/s: round-off of R (~10-100 kg m^2) times |w| (~1 rad/s)
    assert after <= 1e-11 < before
    e_theta, e_w = defects(fine[:, :n], fine[:, n : 2 * n], fine[:, 2 * n :], spacing[:, None])
    assert max(np.abs(e_theta).max(), np.abs(e_w).max()) <= 1e-11


def test_a_refinement_whose_solves_make_no_headway_stops_at_its_best_iterate(
    monkeypatch, planar_robot, coarse
):
    """Solves that leave the linear equations unmet (here: a solver whose every step is
    the worst of two, the true one and one that overshoots 3x) stop the steps after
    STALLED_STEPS fresh factorisations in a row, and the knots are left at the best
    iterate, whose residual is the one returned."""
    from reactionless_pin import refine

    robot, n = planar_robot, planar_robot.n
    knots, durations = coarse
    _, fine, spacing, _ = fine_grid(knots, durations, 0.01)
    real, factorised = refine.spla.splu, []

    class Overshooting:
        def __init__(self, matrix):
            factorised.append(1)
            self.solve_exactly = real(matrix).solve

        def solve(self, rhs):
            return 3.0 * self.solve_exactly(rhs)  # |J δ + c| = 2 |c|

    monkeypatch.setattr(refine.spla, "splu", Overshooting)
    limits = type("L", (), {})()
    limits.velocity, limits.acceleration, limits.jerk = np.ones(n), np.ones(n), 10 * np.ones(n)
    start = fine.copy()
    residual = FineRefiner(SymbolicRobot(robot)).refine(fine, spacing, limits)
    assert len(factorised) == refine.STALLED_STEPS < refine.NEWTON_STEPS
    e_theta, e_w = defects(fine[:, :n], fine[:, n : 2 * n], fine[:, 2 * n :], spacing[:, None])
    scale = SymbolicRobot(robot).reaction_scale
    rw = max(
        abs(robot.reaction_matrix(fine[k, :n]) @ fine[k, n : 2 * n]).max() / scale
        for k in range(1, len(fine) - 1)
    )
    # the returned residual is the knots' own (R w recomputed by Pinocchio: round-off)
    assert residual == pytest.approx(max(np.abs(e_theta).max(), np.abs(e_w).max(), rw), rel=1e-9)
    # 3x overshoots from the start make every iterate worse: the start is the best
    np.testing.assert_array_equal(fine, start)


def test_model_jacobian_matches_finite_differences():
    rng = np.random.default_rng(2)
    n, K = 3, 5
    spacing = rng.uniform(0.005, 0.01, K)
    knots = rng.normal(size=(K + 1, 3 * n))

    def residual(inner):
        k = knots.copy()
        k[1:-1] = inner.reshape(K - 1, 3 * n)
        e_theta, e_w = defects(k[:, :n], k[:, n : 2 * n], k[:, 2 * n :], spacing[:, None])
        return np.concatenate([e_theta.ravel(), e_w.ravel()])

    x = knots[1:-1].ravel()
    fd = np.column_stack(
        [(residual(x + e) - residual(x - e)) / 2e-6 for e in np.eye(x.size) * 1e-6]
    )
    # the defects are linear: central differences are exact up to round-off / 1e-6
    np.testing.assert_allclose(model_jacobian(spacing, n).toarray(), fd, atol=1e-7)


def test_step_metric_is_symmetric_positive_definite():
    n, spacing = 2, np.full(6, 0.01)
    limits = type("L", (), {})()
    limits.velocity, limits.acceleration, limits.jerk = np.ones(n), 2 * np.ones(n), 10 * np.ones(n)
    M = step_metric(spacing, n, limits).toarray()
    np.testing.assert_allclose(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0
