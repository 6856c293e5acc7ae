"""Coarse collocation knots onto the file's grid, exactly reactionless at every sample.

A coarse constant-jerk segment of duration H is exactly M constant-jerk segments of
duration H/M with the same jerk (:mod:`reactionless_pin.knots`), so subdividing
every coarse segment into ``M = ⌈H / max_spacing⌉`` pieces gives a motion of the
fine knot model. It satisfies the reactionless constraint of eq. (2) only at the
coarse knots; :class:`FineRefiner` then moves the interior fine knots onto every
equation of the fine model and onto R(θ_k) w_k = 0 at every fine knot, both end
knots fixed, by Gauss-Newton steps that are the smallest in a metric of the limits
(so the correction stays small and smooth and the refined motion keeps to the limits
the coarse one respected).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .knots import cubic, defects
from .limits import Limits
from .symbolic import SymbolicRobot

#: Most Gauss-Newton steps of the refinement (chord steps included); the iterate after
#: the last is evaluated too.
NEWTON_STEPS = 16
#: The factorised KKT matrix of a step is used again (a chord step: the correction is
#: small, so the Jacobian hardly changes) while each step shrinks the residual at least
#: this many times; otherwise it is factorised anew at the current knots. Below the
#: round-off floor, chord steps go on while they still contract.
CHORD_CONTRACTION = 0.01
#: The steps stop after this many fresh factorisations in a row whose solve left more
#: than half of the residual in its own linear equations (|J δ + c| > |c|/2): the
#: linear algebra's floor. The KKT matrix is nearly singular on long fine grids (a
#: random right-hand side gives |δ| ~ 1e12), so near 1e-10 the solves are as inexact as
#: the residual and it wanders between 1e-11 and 1e-7 (notes/optimization.md, session
#: 14). The best iterate is kept.
STALLED_STEPS = 2


def fine_grid(knots: np.ndarray, durations: np.ndarray, max_spacing: float):
    """Fine knots of a coarse knot sequence, every segment split into equal pieces.

    Args:
        knots: Coarse knots (N+1, 3n): θ [rad], w [rad/s], a [rad/s²].
        durations: Durations of the N coarse segments [s].
        max_spacing: Largest fine spacing [s].

    Returns:
        (t (K+1,) [s], fine knots (K+1, 3n), spacing per fine interval (K,) [s],
        index of the coarse segment of every fine interval (K,)).
    """
    n = knots.shape[1] // 3
    pieces = np.maximum(1, np.ceil(durations / max_spacing - 1e-9).astype(int))
    rows, spacing, owner = [], [], []
    for k, (H, M) in enumerate(zip(durations, pieces, strict=True)):
        h = H / M
        theta, w, a = knots[k, :n], knots[k, n : 2 * n], knots[k, 2 * n :]
        jerk = (knots[k + 1, 2 * n :] - a) / H
        local = (np.arange(M) * h)[:, None]
        rows.append(np.hstack(cubic(theta, w, a, jerk, local)))
        spacing.extend([h] * M)
        owner.extend([k] * M)
    fine = np.vstack([*rows, knots[-1:]])
    spacing = np.asarray(spacing)
    t = np.concatenate([[0.0], np.cumsum(spacing)])
    return t, fine, spacing, np.asarray(owner)


class FineRefiner:
    """Gauss-Newton onto the fine model and R w = 0 at every interior knot (any grid).

    The model's Jacobian is assembled with scipy for the grid's spacings; the rows of
    R w come from the per-knot blocks of :attr:`SymbolicRobot.reaction_blocks`, evaluated
    for all knots at once.

    Args:
        sym: The robot's symbolic model.
    """

    def __init__(self, sym: SymbolicRobot):
        self.n, self.m = sym.n, (1 if sym.robot.planar else 3)
        self.value, self.block = sym.reaction_blocks.value, sym.reaction_blocks.jacobian

    def refine(self, knots: np.ndarray, spacing: np.ndarray, limits: Limits) -> float:
        """Move the interior knots (K+1, 3n), in place, onto the equations.

        Args:
            knots: Fine knots; the first and the last are kept.
            spacing: The K interval lengths [s].
            limits: Limits that scale the step metric (:func:`step_metric`).

        Returns:
            The largest equation residual left (model defects [rad/s], scaled R w): of
            the best iterate, which the knots are left at.
        """
        n, K = self.n, knots.shape[0] - 1
        model = model_jacobian(spacing, n)
        metric = step_metric(spacing, n, limits)
        value, block = self.value.map(K - 1), self.block.map(K - 1)
        h = spacing[:, None]
        floor = 50 * np.finfo(float).eps * (1.0 + np.abs(knots[:, :n]).max()) / spacing.min()
        residual, solve, fresh = math.inf, None, False
        best, best_knots, stalled = math.inf, knots[1:-1].copy(), 0
        for step in range(NEWTON_STEPS + 1):
            c = equation_residual(knots, h, value)
            previous, residual = residual, float(np.abs(c).max())
            if residual < best:
                best, best_knots = residual, knots[1:-1].copy()
            contracting = residual <= CHORD_CONTRACTION * previous
            if step == NEWTON_STEPS or stalled >= STALLED_STEPS:
                break
            if residual <= floor and (fresh or not contracting):
                break  # at round-off: a Newton step reached it, or chord steps stall
            fresh = solve is None or not contracting
            if fresh:
                theta, w = knots[1:-1, :n], knots[1:-1, n : 2 * n]
                blocks = np.asarray(block(theta.T, w.T))
                J = sp.vstack([model, knot_blocks(blocks, K - 1, n, self.m)]).tocsr()
                solve = spla.splu(sp.bmat([[metric, J.T], [J, None]]).tocsc()).solve
            delta = solve(np.concatenate([np.zeros(metric.shape[0]), -c]))[: metric.shape[0]]
            if fresh:  # the solve met less than half of its own linear equations
                unsolved = np.abs(J @ delta + c).max() > 0.5 * residual
                stalled = stalled + 1 if unsolved else 0
            knots[1:-1] += delta.reshape(K - 1, 3 * n)
        knots[1:-1] = best_knots
        return best


def equation_residual(knots: np.ndarray, h, value) -> np.ndarray:
    """The refinements' equations at knots (K+1, 3n): the model defects e_θ, e_w
    (:func:`~reactionless_pin.knots.defects`, interval-major, [rad/s]; ``h`` the spacing
    [s], a scalar or (K, 1)), then the scaled R w at the interior knots (``value``: the
    R w function of :attr:`SymbolicRobot.reaction_blocks` mapped over them)."""
    n = knots.shape[1] // 3
    theta, w, a = knots[:, :n], knots[:, n : 2 * n], knots[:, 2 * n :]
    e_theta, e_w = defects(theta, w, a, h)
    rw = np.asarray(value(theta[1:-1].T, w[1:-1].T)).T.ravel()
    return np.concatenate([e_theta.ravel(), e_w.ravel(), rw])


def model_jacobian(spacing: np.ndarray, n: int) -> sp.csr_matrix:
    """Jacobian of the model defects (e_θ rows, then e_w; interval-major) with respect to
    the interior knots [θ_k, w_k, a_k], k = 1..K-1, for intervals of lengths ``spacing``."""
    K = spacing.size
    own = sp.csr_matrix((np.ones(K - 1), (np.arange(1, K), np.arange(K - 1))), shape=(K, K - 1))
    nxt = sp.csr_matrix((np.ones(K - 1), (np.arange(K - 1), np.arange(K - 1))), shape=(K, K - 1))
    picks = [sp.hstack([sp.identity(n) * (i == j) for j in range(3)]) for i in range(3)]

    def rows(selector, coefficients):
        return sum(
            sp.kron(sp.diags(c) @ selector, pick)
            for c, pick in zip(coefficients, picks, strict=True)
        )

    h, one = spacing, np.ones(K)
    e_theta = rows(own, (-1 / h, -one, -h / 3)) + rows(nxt, (1 / h, 0 * one, -h / 6))
    e_w = rows(own, (0 * one, -one, -h / 2)) + rows(nxt, (0 * one, one, -h / 2))
    return sp.vstack([e_theta, e_w]).tocsr()


def step_metric(spacing: np.ndarray, n: int, limits: Limits) -> sp.csr_matrix:
    """The metric of the refinement's steps, in units of the limits:
    Σ_k |δθ_k|² + |δw_k / v_max|² + |δa_k / a_max|² + Σ_i |(δa_{i+1} - δa_i) / (j_max h_i)|²
    (end knots fixed): the correction is small and smooth."""
    K = spacing.size
    vel = np.where(np.isfinite(limits.velocity), limits.velocity, 1.0)
    scale = np.concatenate([np.ones(n), 1 / vel**2, 1 / limits.acceleration**2])
    own = sp.csr_matrix((np.ones(K - 1), (np.arange(1, K), np.arange(K - 1))), shape=(K, K - 1))
    nxt = sp.csr_matrix((np.ones(K - 1), (np.arange(K - 1), np.arange(K - 1))), shape=(K, K - 1))
    D = nxt - own  # δa_{i+1} - δa_i over the intervals, the end accelerations fixed
    picks = sp.hstack([sp.csr_matrix((n, 2 * n)), sp.identity(n)])
    jerk = sp.kron(D, picks)
    weight = sp.diags(np.kron(1 / spacing**2, 1 / limits.jerk**2))
    return (sp.kron(sp.identity(K - 1), sp.diags(scale)) + jerk.T @ weight @ jerk).tocsr()


def knot_blocks(blocks: np.ndarray, count: int, n: int, m: int) -> sp.csr_matrix:
    """The rows of R w (m per interior knot) from their (m, 2n) blocks, side by side."""
    values = blocks.reshape(m, count, 2 * n).transpose(1, 0, 2)  # knot, row, column
    rows = np.arange(count * m).reshape(count, m, 1).repeat(2 * n, axis=2)
    cols = (np.arange(count) * 3 * n).reshape(count, 1, 1) + np.arange(2 * n).reshape(1, 1, -1)
    cols = np.broadcast_to(cols, rows.shape)
    return sp.csr_matrix(
        (values.ravel(), (rows.ravel(), cols.ravel())), shape=(count * m, 3 * n * count)
    )
