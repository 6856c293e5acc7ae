"""Exact projection onto {A x = b} ∩ box and Farkas certificates of emptiness."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from reactionless_pin.boxqp import certify_empty, project, separation


def brute_force(v, A, b, lo, hi):
    """The projection by enumerating the 3^n active sets and checking the KKT conditions."""
    for pattern in itertools.product((0, 1, 2), repeat=v.size):
        pattern = np.array(pattern)
        free = pattern == 1
        x = np.where(pattern == 0, lo, hi).astype(float)
        AF = A[:, free]
        if np.linalg.matrix_rank(AF) < A.shape[0]:
            continue
        lam = np.linalg.solve(AF @ AF.T, b - A[:, ~free] @ x[~free] - AF @ v[free])
        z = v + A.T @ lam
        x[free] = z[free]
        at_lo, at_hi = pattern == 0, pattern == 2
        if (
            np.all(x >= lo - 1e-12)
            and np.all(x <= hi + 1e-12)
            and np.all(z[at_lo] <= lo[at_lo] + 1e-12)
            and np.all(z[at_hi] >= hi[at_hi] - 1e-12)
        ):
            return x
    return None


def instance(rng, narrow: bool):
    """A random QP like the extend step's: unit rows, boxes ~0.1 wide, small b."""
    n, m = int(rng.integers(3, 6)), int(rng.integers(1, 4))
    A = rng.normal(size=(m, n))
    A /= np.linalg.norm(A, axis=1, keepdims=True)
    lo = -rng.uniform(0.01, 0.1, n)
    hi = rng.uniform(0.01, 0.1, n)
    if narrow:  # boxes off the origin, as after a jerk-limited step
        lo = lo + 0.05
        hi = np.maximum(hi, lo)
    return rng.normal(size=n), A, 0.05 * rng.normal(size=m), lo, hi


@pytest.mark.parametrize("seed", range(4))
def test_projection_and_certificate_agree_with_brute_force(seed):
    rng = np.random.default_rng(seed)
    feasible = empty = 0
    for k in range(20):
        v, A, b, lo, hi = instance(rng, narrow=k % 2 == 1)
        reference = brute_force(v, A, b, lo, hi)
        x = project(v, A, b, lo, hi, tol=1e-12)
        y = certify_empty(A, b, lo, hi, tol=1e-9, slack=1e-9)
        if reference is None:
            empty += 1
            assert x is None
            # A verified certificate: the gap bounds the residual of every box point.
            assert y is not None and separation(y, A, b, lo, hi) > 1e-9
            points = rng.uniform(lo, hi, size=(200, lo.size))
            residual = np.abs(points @ A.T - b).max(axis=1)
            assert residual.min() >= separation(y, A, b, lo, hi)
        else:
            feasible += 1
            assert y is None
            # The KKT point is unique (strictly convex): agreement up to the
            # residual tolerance amplified by the conditioning of A_F (≤ 1e3 here).
            np.testing.assert_allclose(x, reference, atol=1e-9)
            assert np.all(x >= lo) and np.all(x <= hi)
    assert feasible >= 3 and empty >= 3  # both branches exercised


def test_point_box_and_boundary_cases():
    A = np.array([[0.6, 0.8, 0.0]])
    lo = np.array([0.1, -0.2, 0.3])
    hi = lo.copy()  # a box of one point
    b = A @ lo
    np.testing.assert_array_equal(project(np.zeros(3), A, b, lo, hi, tol=1e-15), lo)
    # b on the boundary of A·box: a single feasible point, which is not provably absent
    lo, hi = -np.ones(3), np.ones(3)
    b = np.array([1.4])
    x = project(np.zeros(3), A, b, lo, hi, tol=1e-12)
    assert x is not None and abs(A @ x - b).max() <= 1e-12
    assert certify_empty(A, b, lo, hi, tol=1e-9) is None
    # just beyond it by more than the tolerance: proven empty
    assert certify_empty(A, b + 1e-6, lo, hi, tol=1e-9) is not None
    assert project(np.zeros(3), A, b + 1e-6, lo, hi, tol=1e-12) is None


def test_separation_of_zero_or_bad_multipliers_proves_nothing():
    A, b = np.eye(2), np.array([5.0, 0.0])
    lo, hi = -np.ones(2), np.ones(2)
    assert separation(np.zeros(2), A, b, lo, hi) == 0.0
    assert separation(np.array([np.nan, 1.0]), A, b, lo, hi) == 0.0
    # y = e1: b1 = 5 exceeds max x1 = 1 by 4
    assert separation(np.array([1.0, 0.0]), A, b, lo, hi) == pytest.approx(4.0)
