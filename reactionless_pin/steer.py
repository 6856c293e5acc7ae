"""Exact reactionless steering: connect a tree state to a configuration at rest.

Null-space descent (paper eq. 7-8) moves only in the null space of R(θ) and stalls
where the remaining error lies in the forbidden directions, the row space of R:
the reactionless constraint (eq. 2) is nonholonomic. :func:`steer` reaches a
target configuration exactly, at rest, by direct collocation on the knot model of
:mod:`reactionless_pin.knots`, solved with IPOPT through CasADi with exact second
derivatives of the symbolic R of :mod:`reactionless_pin.symbolic`, refined by
Gauss-Newton on the fine grid and checked with Pinocchio.

Time direction: the problem is posed in forward time. Knot 0 is the rest state
(θ_s, 0, 0), knot N the given state with its velocity flipped if it is a
reverse-time velocity, (θ_n, -w_n, a_n). Both boundary states hold exactly.

The NLP on N segments of spacing H (variables θ_0 and knots 1..N-1)::

    min   (1/N) Σ_k |(a_{k+1} - a_k) / (H j_max)|² + ε (1/N) Σ_k |w_k|²
    s.t.  θ_{k+1} = θ_k + H w_k + H²/3 a_k + H²/6 a_{k+1}      (knot model, k = 0..N-1)
          w_{k+1} = w_k + H/2 (a_k + a_{k+1})
          |a_{k+1} - a_k| ≤ j_max H                           (paper eq. 10)
          R(θ_k) w_k = 0                                      (paper eq. 2, k = 1..N-1)
          |a_k| ≤ a_max, |w_k| ≤ v_max, lower ≤ θ_k ≤ upper    (eq. 9: variable bounds)
          θ_0 = θ_s   (or |θ_0 - θ_s| ≤ target_radius)

Units: positions [rad], velocities [rad/s], accelerations [rad/s²], jerks
[rad/s³], times [s]. Design, stages and measurements: notes/steering.md.

Raises :class:`~reactionless_pin.errors.SteeringFailed` when no verified motion is
found (the message says why: limits, residual, collision, deadline).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import casadi as ca
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import InputError, SteeringFailed
from .ipopt import (
    STOPPED,
    Deadline,
    block_diagonal,
    derivative_functions,
    nlpsol,
    worth_refining,
)
from .knots import KnotState, Motion, advance, defects, split, subdivide
from .limits import Limits
from .refine import equation_residual, knot_blocks, model_jacobian
from .robot import SpaceRobot
from .settings import SteerSettings
from .symbolic import SymbolicRobot

__all__ = [
    "KnotState",
    "SteerResult",
    "SteeringCollided",
    "SteeringInexact",
    "SteeringRepairable",
    "SteeringSolvers",
    "steer",
]

#: Collision check of a motion: positions (k, n) [rad] → index of the first invalid knot or None.
Validity = Callable[[np.ndarray], "int | None"]


#: Ladder of horizons [coarse segments], ~25 % apart, so that built solvers are reused.
HORIZONS: tuple[int, ...] = tuple(int(round(4 * 1.25**i)) for i in range(24))
#: Target knot spacing of the coarse stage [s].
COARSE_SPACING = 0.05
#: Relative tightening of the rate bounds in the coarse stage (absorbs the refinement).
COARSE_MARGIN = 0.03
#: Relative tightening of the rate bounds when the NLP runs on the h grid itself.
BOUND_MARGIN = 1e-6
#: Largest fraction of a rate limit the initial guess may use on the chosen horizon.
GUESS_USAGE = 0.6
#: Guesses whose usage of the limits is within this fraction of the least usage count
#: as equally good when no horizon's guess fits max(GUESS_USAGE, the state's own usage):
#: the shortest of them is taken.
USAGE_SLACK = 0.01
#: Weight ε of the velocity term of the objective [1/(rad/s)²].
VELOCITY_WEIGHT = 1e-2
#: Fraction of the horizon over which the loop's phase rate ramps up (and down).
LOOP_RAMP = 0.25
#: Gauss-Newton iterations of the refinement.
NEWTON_STEPS = 8

#: IPOPT: loose optimality and a down-scaled objective (it only regularises: the
#: solver then heads for feasibility), tight feasibility, strict bounds.
IPOPT_OPTIONS = {
    "ipopt.print_level": 0,
    "ipopt.sb": "yes",
    "print_time": False,
    "ipopt.bound_relax_factor": 0.0,
    "ipopt.mu_strategy": "adaptive",
    "ipopt.tol": 1e-3,
    "ipopt.constr_viol_tol": 1e-9,
    "ipopt.max_iter": 200,
    "ipopt.obj_scaling_factor": 1e-2,
}


class _LimitsExceeded(SteeringFailed):
    """A refined motion that left a limit (handled inside :func:`steer`).

    Attributes:
        result: The refined motion, the start of the fallback solve on the h grid.
    """

    def __init__(self, residual: float, status: str, result: SteerResult):
        super().__init__(residual, status)
        self.result = result


class SteeringRepairable(SteeringFailed):
    """A failed attempt whose motion is still a good guess for a repair (the
    whole-motion optimization, which verifies its own motion): a colliding or an inexact
    one.

    Attributes:
        motion: The attempt's refined motion.
    """

    def __init__(self, residual: float, status: str, motion: SteerResult):
        super().__init__(residual, status)
        self.motion = motion


class SteeringCollided(SteeringRepairable):
    """A motion that passed every check but the collision check.

    Raised by :func:`steer` when a horizon's motion collided and no horizon gave a
    verified one (it carries the first, shortest, colliding motion); a caller can
    repair the motion, e.g. by the whole-motion optimization with clearance rows.

    Attributes:
        motion: The colliding motion (exact, reactionless, within the rate limits).
    """


class SteeringInexact(SteeringRepairable):
    """A refined motion within IPOPT's tolerance that the refinement could not bring onto
    the h-model's equations to ``tol``.

    On long horizons that end near the target the Gauss-Newton system ``J Jᵀ`` is close
    to singular (the forbidden directions are reached only through Lie brackets, weak
    for a small loop), so its solves stop improving at ~1e-9 rad/s defects, which the
    rolled-out model carries to ~1e-7 rad at the target (notes/steering.md). Such a
    motion is no result, but it is as good a guess as a colliding one: a caller can
    repair it, e.g. by the whole-motion optimization, which verifies its own motion.
    Raised by :func:`steer` when no horizon gave a verified motion and none collided (it
    carries the first inexact motion).

    Attributes:
        motion: The inexact motion (refined, its velocities projected; not checked
            against the limits or for collisions).
    """


class _OutOfTime(SteeringFailed):
    """The deadline passed (status ``deadline: ...``); no further horizon is tried."""

    def __init__(self, when: str):
        super().__init__(np.inf, f"deadline: wall-clock budget exhausted ({when})", deadline=True)


@dataclass(frozen=True)
class SteerResult:
    """A reactionless motion from rest at the target to the tree state, forward time.

    Attributes:
        theta: Knot positions (N+1, n) [rad]; ``theta[0]`` is the target (or a
            point within ``target_radius`` of it).
        w: Knot velocities (N+1, n) [rad/s]; ``w[0] = 0``.
        a: Knot accelerations (N+1, n) [rad/s²]; ``a[0] = 0``. The last knot is
            the tree state in forward time, (θ_n, -w_n, a_n) for a reverse-time
            state.
        h: Knot spacing [s].
        residual: Distance to the target [rad, max-norm] (beyond
            ``target_radius``) at the rest end when the model is run backward
            from the tree state with the returned accelerations: how exactly the
            knots chain to the target.
        model_residual: Largest defect of the knot model over all segments:
            ``h·e_θ`` [rad] and ``e_w`` [rad/s] of
            :func:`~reactionless_pin.knots.defects`.
        reactionless_residual: ``max_k |R(θ_k) w_k| / (‖R(θ_k)‖₂ max_k ‖w_k‖)``
            with Pinocchio's R, after the exact projection.
        status: IPOPT's return status of the solve whose knots were refined
            (the coarse one, or the fallback on the h grid). A nearly feasible
            iterate that IPOPT did not call optimal (iteration limit) is refined
            and accepted if it passes every check: the objective only regularises.
        iterations: IPOPT iterations of the successful attempt.
        solve_time: Wall time of all attempts, NLP construction excluded [s].
            IPOPT iterations and time include the fallback solve on the h grid
            when the refinement of a coarse solution left a limit.
    """

    theta: np.ndarray
    w: np.ndarray
    a: np.ndarray
    h: float
    residual: float
    model_residual: float
    reactionless_residual: float
    status: str
    iterations: int
    solve_time: float

    @property
    def n_knots(self) -> int:
        """Number of knots N + 1."""
        return self.theta.shape[0]

    @property
    def duration(self) -> float:
        """Duration N h [s]."""
        return (self.n_knots - 1) * self.h

    @property
    def motion(self) -> Motion:
        """Its knots as a uniform :class:`~reactionless_pin.knots.Motion` (forward time)."""
        return Motion.uniform(self.h, self.theta, self.w, self.a)


def _knot_matrices(X: ca.MX, P: ca.MX, n: int):
    """Θ, W, A (n, N+1) from the variables [θ_0; knots 1..N-1] and the end knot P."""
    start = ca.vertcat(X[:n], ca.MX.zeros(2 * n))
    Z = ca.horzcat(start, ca.reshape(X[n:], 3 * n, -1), P)
    return Z[:n, :], Z[n : 2 * n, :], Z[2 * n :, :]


def _equations(sym: SymbolicRobot, Th, W, A, H: float):
    """Model defects (:func:`~reactionless_pin.knots.defects`, both [rad/s]) and the scaled
    R w at the interior knots."""
    e_theta, e_w = defects(Th, W, A, H, axis=1)
    RW = sym.reaction_blocks.value.map(Th.shape[1] - 2)(Th[:, 1:-1], W[:, 1:-1])
    return ca.vertcat(ca.vec(e_theta), ca.vec(e_w), ca.vec(RW))


class _NLP:
    """The IPOPT solver of one (robot, N, H), built once and solved many times.

    Variables x = [θ_0 (n); knots 1..N-1 (3n each, [θ; w; a])]; parameters
    p = [end knot (3n); 1/j_max (n)]. Constraints g = [model updates (2nN);
    R w (m(N-1)); jerks (nN)].
    """

    def __init__(self, sym: SymbolicRobot, N: int, H: float):
        n = sym.n
        self.N, self.n, self.H = N, n, H
        X = ca.MX.sym("x", n + 3 * n * (N - 1))
        P = ca.MX.sym("p", 4 * n)
        Th, W, A = _knot_matrices(X, P[: 3 * n], n)
        eq = _equations(sym, Th, W, A, H)
        jerk = A[:, 1:] - A[:, :-1]
        f = (
            ca.sumsqr(jerk * ca.repmat(P[3 * n :] / H, 1, N)) / N
            + VELOCITY_WEIGHT * ca.sumsqr(W) / N
        )
        g = ca.vertcat(eq, ca.vec(jerk))
        self.n_eq = eq.shape[0]
        jac_g, hess_lag = _derivatives(sym, X, P, f, g, Th, W, N)
        nlp = {"x": X, "p": P, "f": f, "g": g}
        self.deadline = Deadline(X.shape[0], g.shape[0], P.shape[0])
        options = {
            **IPOPT_OPTIONS,
            "jac_g": jac_g,
            "hess_lag": hess_lag,
            "iteration_callback": self.deadline,
        }
        self.solver = nlpsol("steer", nlp, options)

    def solve(
        self,
        guess: np.ndarray,
        end: np.ndarray,
        bounds,
        jerk_limit: np.ndarray,
        deadline: float = float("inf"),
    ):
        """IPOPT from a guess (N+1, 3n).

        Args:
            guess: Knots (N+1, 3n); clipped into the bounds.
            end: The end knot (3n,).
            bounds: ((lower, upper) of a knot [θ; w; a] (3n,), (lower, upper) of θ_0 (n,)).
            jerk_limit: j_max (n,) [rad/s³].
            deadline: :func:`time.perf_counter` value [s] after which IPOPT stops
                (status :data:`~reactionless_pin.ipopt.STOPPED`).

        Returns:
            Knots (N+1, 3n), IPOPT status, iterations, and the largest violation
            of the equations and the jerk bounds by the last iterate.
        """
        (lo, hi), (lo0, hi0) = bounds
        N, n = self.N, self.n
        x0 = np.concatenate([np.clip(guess[0, :n], lo0, hi0), np.clip(guess[1:-1], lo, hi).ravel()])
        jump = np.tile(jerk_limit * self.H, N)
        self.deadline.deadline = deadline
        sol = self.solver(
            x0=x0,
            p=np.concatenate([end, 1.0 / jerk_limit]),
            lbx=np.concatenate([lo0, np.tile(lo, N - 1)]),
            ubx=np.concatenate([hi0, np.tile(hi, N - 1)]),
            lbg=np.concatenate([np.zeros(self.n_eq), -jump]),
            ubg=np.concatenate([np.zeros(self.n_eq), jump]),
        )
        stats = self.solver.stats()
        g = np.asarray(sol["g"]).ravel()
        violation = max(np.abs(g[: self.n_eq]).max(), (np.abs(g[self.n_eq :]) - jump).max())
        knots = _unpack(np.asarray(sol["x"]).ravel(), end, n)
        return knots, stats["return_status"], int(stats["iter_count"]), float(violation)


def _derivatives(sym: SymbolicRobot, X, P, f, g, Th, W, N: int):
    """Constraint Jacobian and upper triangle of ∇²ₓ(λ_f f + λ_gᵀ g), from per-knot blocks.

    Only R(θ_k) w_k is nonlinear, and it involves the contiguous (θ_k, w_k) of
    knot k alone: its Jacobian rows and its Hessian are one small SX block per
    knot, mapped over the knots and scattered into place (CasADi's generic MX
    derivatives of the same functions are several times slower). Everything
    else is linear (constant Jacobian) or quadratic (constant Hessian).

    Returns:
        ``nlp_jac_g`` (x, p) → (g, ∂g/∂x) and ``nlp_hess_l`` (x, p, λ_f, λ_g) →
        triu Hessian, with the signatures IPOPT's CasADi interface expects.
    """
    n = sym.n
    m = 1 if sym.robot.planar else 3
    first = 2 * n * N  # R w rows follow the model updates
    blocks = sym.reaction_blocks
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g.shape[0])
    lam_rw = ca.reshape(lam_g[first : first + m * (N - 1)], m, N - 1)
    jac_values = blocks.jacobian.map(N - 1)(Th[:, 1:-1], W[:, 1:-1])
    hess_values = blocks.hessian.map(N - 1)(Th[:, 1:-1], W[:, 1:-1], lam_rw)
    nx = X.shape[0]
    # linear rows: the Jacobian of g with R w frozen (its rows zero), a constant
    linear_g = ca.vertcat(g[:first], ca.MX.zeros(m * (N - 1)), g[first + m * (N - 1) :])
    linear = ca.Function("linear", [X, P], [ca.jacobian(linear_g, X)])(np.zeros(nx), 0)
    jac = ca.DM(linear) + block_diagonal(
        jac_values, blocks.jacobian_sparsity, (g.shape[0], nx), first, n, m, 3 * n
    )
    hess = lam_f * ca.triu(ca.hessian(f, X)[0]) + block_diagonal(
        hess_values, blocks.hessian_sparsity, (nx, nx), n, n, 3 * n, 3 * n
    )
    return derivative_functions(X, P, lam_f, lam_g, g, jac, hess)


class _Refiner:
    """Gauss-Newton onto every equation of the h-model for one (robot, N, h), built once.

    The model rows' Jacobian is a constant assembled with scipy
    (:func:`~reactionless_pin.refine.model_jacobian`); the rows of R w come from the
    per-knot blocks of :attr:`SymbolicRobot.reaction_blocks`, evaluated for all interior
    knots at once.
    """

    def __init__(self, sym: SymbolicRobot, N: int, h: float):
        n = sym.n
        self.n, self.m, self.h = n, (1 if sym.robot.planar else 3), h
        blocks = sym.reaction_blocks
        self.value, self.block = blocks.value.map(N - 1), blocks.jacobian.map(N - 1)
        # columns [θ_0; knots 1..N-1]: θ_0 enters the first interval's e_θ as -θ_0/h
        start = sp.csr_matrix(
            (np.full(n, -1.0 / h), (np.arange(n), np.arange(n))), shape=(2 * n * N, n)
        )
        self.model = sp.hstack([start, model_jacobian(np.full(N, h), n)]).tocsr()

    def residual(self, knots: np.ndarray) -> np.ndarray:
        """The equations at knots (N+1, 3n) (:func:`~reactionless_pin.refine.
        equation_residual`)."""
        return equation_residual(knots, self.h, self.value)

    def jacobian(self, knots: np.ndarray) -> sp.csc_matrix:
        """∂ :meth:`residual` / ∂[θ_0; knots 1..N-1] at knots (N+1, 3n)."""
        n, m = self.n, self.m
        theta, w = knots[1:-1, :n], knots[1:-1, n : 2 * n]
        rows = np.asarray(self.block(theta.T, w.T))
        reaction = sp.hstack([sp.csr_matrix((m * len(w), n)), knot_blocks(rows, len(w), n, m)])
        return sp.vstack([self.model, reaction]).tocsc()

    def refine(self, knots: np.ndarray, end: np.ndarray, free_start: bool) -> None:
        """Move knots (N+1, 3n), in place, onto the equations (to round-off).

        Least-norm steps ``Δx = -Jᵀ (J Jᵀ)⁻¹ c`` with the exact sparse Jacobian;
        θ_0 moves only if ``free_start`` (its rate and acceleration stay zero), the end
        knot (``end``, (3n,)) never.
        """
        n = self.n
        knots[0, n:], knots[-1] = 0.0, end
        floor = 50 * np.finfo(float).eps * (1.0 + np.abs(knots[:, :n]).max()) / self.h
        first = 0 if free_start else n
        for _ in range(NEWTON_STEPS):
            c = self.residual(knots)
            if np.abs(c).max() <= floor:
                break
            J = self.jacobian(knots)[:, first:]
            step = J.T @ spla.splu((J @ J.T).tocsc()).solve(c)
            knots[0, first:n] -= step[: n - first]
            knots[1:-1] -= step[n - first :].reshape(-1, 3 * n)


def _unpack(x: np.ndarray, end: np.ndarray, n: int) -> np.ndarray:
    start = np.concatenate([x[:n], np.zeros(2 * n)])
    return np.vstack([start, x[n:].reshape(-1, 3 * n), end])


class SteeringSolvers:
    """The symbolic model and the built IPOPT solvers and refiners of one robot.

    Building an NLP costs more than most solves, so a planner creates one of these
    per plan and passes it to every :func:`steer` call; solvers are built on first
    use per (kind, N, spacing) and kept.

    Args:
        robot: The robot.
        symbolic: Its :class:`SymbolicRobot`; built here if None.

    Attributes:
        robot: The robot.
        symbolic: The symbolic model every solver is built from.
        build_time: Wall time spent building solvers so far [s].

    Raises:
        InputError: ``symbolic`` was built from another robot.
    """

    def __init__(self, robot: SpaceRobot, symbolic: SymbolicRobot | None = None):
        if symbolic is not None and symbolic.robot is not robot:
            raise InputError("SteeringSolvers: the symbolic model was built from another robot")
        self.robot = robot
        self.symbolic = SymbolicRobot(robot) if symbolic is None else symbolic
        self.build_time = 0.0
        self._built: dict = {}

    def nlp(self, N: int, H: float) -> _NLP:
        """The NLP on N segments of spacing H [s]."""
        return self._get(_NLP, N, H)

    def refiner(self, N: int, h: float) -> _Refiner:
        """The Gauss-Newton refiner on N segments of spacing h [s]."""
        return self._get(_Refiner, N, h)

    def _get(self, kind, N: int, spacing: float):
        key = (kind.__name__, N, float(spacing))
        if key not in self._built:
            tic = time.perf_counter()
            self._built[key] = kind(self.symbolic, N, spacing)
            self.build_time += time.perf_counter() - tic
        return self._built[key]


def _quintic(start: KnotState, end: KnotState, T: float, t: np.ndarray):
    """Quintic Hermite per joint matching position, velocity, acceleration at both ends."""
    s = t[:, None] / T
    d = end.theta - start.theta
    v0, v1, a0, a1 = start.w * T, end.w * T, start.a * T**2, end.a * T**2
    c = [
        start.theta,
        v0,
        a0 / 2,
        10 * d - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1,
        -15 * d + 8 * v0 + 7 * v1 + 1.5 * a0 - a1,
        6 * d - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1,
    ]
    theta = sum(ck * s**k for k, ck in enumerate(c))
    w = sum(k * ck * s ** (k - 1) for k, ck in enumerate(c) if k) / T
    a = sum(k * (k - 1) * ck * s ** (k - 2) for k, ck in enumerate(c) if k > 1) / T**2
    return theta, w, a


def _phase(s: np.ndarray, ramp: float = LOOP_RAMP):
    """Phase 0 → 1 over s ∈ [0, 1] and its first two s-derivatives.

    The phase rate is a quintic smoothstep over the first and last ``ramp`` and
    constant in between, so rate, acceleration and jerk of the phase vanish at
    both ends.
    """
    x0, x1 = np.clip(s / ramp, 0, 1), np.clip((1 - s) / ramp, 0, 1)
    up, down = s < ramp, s > 1 - ramp

    def smooth(x):
        return x**3 * (10 - 15 * x + 6 * x**2)

    def area(x):  # ∫_0^x smooth
        return x**4 * (2.5 - 3 * x + x**2)

    def slope(x):
        return 30 * x**2 * (1 - x) ** 2

    rate = np.where(up, smooth(x0), np.where(down, smooth(x1), 1.0))
    drate = np.where(up, slope(x0) / ramp, np.where(down, -slope(x1) / ramp, 0.0))
    pos = np.where(up, ramp * area(x0), np.where(down, 1 - ramp - ramp * area(x1), s - ramp / 2))
    total = 1 - ramp
    return pos / total, rate / total, drate / total


def _loop(robot: SpaceRobot, sym: SymbolicRobot, target: np.ndarray, theta_end: np.ndarray):
    """Plane (u, v) and area of the null-space loop at ``target`` that reaches ``theta_end``.

    To first order a reactionless loop of area A in the plane of orthonormal
    null-space vectors u, v displaces the robot by A [u, v], whose reaction is
    ``R [u, v] = -u·Ω_r v`` (:meth:`SymbolicRobot.curvature`). With a null-space
    basis V and ``K_r = Vᵀ Ω_r V``, the least-norm bivector B with
    ``-½ <K_r, B> = b_r``, ``b = R (θ_end - target)``, is ``Σ c_r K_r``; its
    dominant plane is the loop (with a 3-dimensional null space every bivector
    is one plane), its area scaled so that the loop produces b along b.

    Returns:
        u, v: Null-space vectors (n,), the loop starts along u.
        area: Loop area [rad²]; 0 if nothing is forbidden.
    """
    R = robot.reaction_matrix(target)
    m = R.shape[0]
    b = R @ (theta_end - target)
    V = np.linalg.svd(R)[2][m:].T
    if np.abs(b).max() <= 1e-12 * np.abs(R).max() or V.shape[1] < 2:
        return V[:, 0], V[:, 0], 0.0
    K = np.einsum("ia,rij,jb->rab", V, sym.curvature(target), V)
    gram = np.einsum("rab,sab->rs", K, K)
    B = np.einsum("r,rab->ab", -2 * np.linalg.lstsq(gram, b, rcond=1e-12)[0], K)
    U, sing, _ = np.linalg.svd(B)
    p = U[:, 0]
    q = -B @ p / sing[0]
    holonomy = -np.einsum("a,rab,b->r", p, K, q)  # per unit area
    area = (b @ b) / (b @ holonomy)
    if area < 0:
        p, q, area = q, p, -area
    return V @ p, V @ q, float(area)


def _guess(start: KnotState, end: KnotState, N: int, H: float, loop) -> np.ndarray:
    """Initial knots (N+1, 3n): quintic Hermite start → end plus the loop."""
    u, v, area = loop
    T, t = N * H, np.arange(N + 1) * H
    theta, w, a = _quintic(start, end, T, t)
    if area > 0:
        r = np.sqrt(area / np.pi)
        p0, p1, p2 = _phase(t / T)
        phi = 2 * np.pi * p0[:, None]
        dphi, ddphi = 2 * np.pi * p1[:, None] / T, 2 * np.pi * p2[:, None] / T**2
        sin, cos = np.sin(phi), np.cos(phi)
        theta = theta + r * (sin * u + (1 - cos) * v)
        w = w + r * dphi * (cos * u + sin * v)
        a = a + r * ((cos * ddphi - sin * dphi**2) * u + (sin * ddphi + cos * dphi**2) * v)
    return np.hstack([theta, w, a])


def initial_motion(
    robot: SpaceRobot,
    symbolic: SymbolicRobot,
    start: KnotState,
    end: KnotState,
    duration: float,
    segments: int,
) -> np.ndarray:
    """Steering's initial guess between two states: knots (N+1, 3n) [θ; w; a].

    A quintic per joint matching both states, plus one closed null-space loop at the
    start whose first-order Lie-bracket displacement is the forbidden part of the move
    (:func:`_loop`); the loop's phase rate, acceleration and jerk vanish at both ends.

    Args:
        robot: The robot.
        symbolic: Its symbolic model (for the curvature of R).
        start, end: The states [rad, rad/s, rad/s²] at t = 0 and t = ``duration``.
        duration: Duration [s].
        segments: Number of equal segments N.
    """
    loop = _loop(robot, symbolic, start.theta, end.theta)
    return _guess(start, end, segments, duration / segments, loop)


def _usage(knots: np.ndarray, limits: Limits, H: float) -> float:
    """Largest fraction of a rate limit that knots (N+1, 3n) use."""
    _, w, a = split(knots, limits.jerk.size)
    return float(
        max(
            np.max(np.abs(w) / limits.velocity),
            np.max(np.abs(a) / limits.acceleration),
            np.max(np.abs(np.diff(a, axis=0)) / (limits.jerk * H)),
        )
    )


def _bounds(limits: Limits, H: float, coarse: bool, target: np.ndarray, radius: float):
    """Knot bounds (3n,) and θ_0 bounds (n,) of the NLP, tightened (notes/steering.md).

    θ_0 is the target itself, or a point of the box ``|θ_0 - target| ≤ radius``
    (shrunk like the position bounds, so that the refinement stays inside).
    """
    if coarse:
        keep = 1 - COARSE_MARGIN
        dv = limits.jerk * H**2 / 8  # overshoot of w between knots
        dq = limits.acceleration * H**2 / 8 + 1e-6  # overshoot of θ between knots
    else:
        keep, dv, dq = 1 - BOUND_MARGIN, 0.0, 1e-9
    vel = limits.velocity * keep - dv
    acc = limits.acceleration * keep
    lo = np.concatenate([limits.lower + dq, -vel, -acc])
    hi = np.concatenate([limits.upper - dq, vel, acc])
    if radius == 0:
        return (lo, hi), (target, target)
    room = np.maximum(radius - dq, radius / 2)
    return (lo, hi), (
        np.maximum(target - room, lo[: target.size]),
        np.minimum(target + room, hi[: target.size]),
    )


def _refine_grid(packed: np.ndarray, M: int, h: float, n: int) -> np.ndarray:
    """Knots (M N + 1, 3n) of spacing h from knots (N+1, 3n) of spacing M h, constant jerk
    on each coarse segment (:func:`~reactionless_pin.knots.subdivide`)."""
    theta, w, a = split(packed, n)
    return np.hstack(subdivide(theta, w, a, M, h))


def _check_state(robot: SpaceRobot, limits: Limits, state: KnotState, what: str) -> None:
    """Raise SteeringFailed if a boundary state breaks the limits or is not reactionless."""
    over = max(
        np.max(limits.lower - state.theta),
        np.max(state.theta - limits.upper),
        np.max(np.abs(state.w) - limits.velocity),
        np.max(np.abs(state.a) - limits.acceleration),
    )
    if over > 1e-12:
        raise SteeringFailed(over, f"{what} outside the limits by {over:.3g}")
    rel = robot.reactionless_residual(state.theta[None], state.w[None])
    if rel > 1e-8:
        raise SteeringFailed(rel, f"{what} velocity is not reactionless (|R w| rel. {rel:.3g})")


def steer(
    robot: SpaceRobot,
    limits: Limits,
    state: KnotState,
    target: np.ndarray,
    *,
    settings: SteerSettings = SteerSettings(),
    collision: Validity | None = None,
    deadline: float | None = None,
    solvers: SteeringSolvers | None = None,
) -> SteerResult:
    """Reactionless motion from rest at ``target`` to ``state``, exactly (forward time).

    Args:
        robot: The robot; Pinocchio checks the result.
        limits: Acceleration, jerk, velocity and position limits (eq. 9-10).
        state: The state to connect, e.g. a tree node; its velocity is in reverse
            time unless ``settings.reverse_time`` is False.
        target: Configuration (n,) [rad] to reach at rest, e.g. the start θ_s.
        settings: Knot spacing, horizon, tolerances (:class:`SteerSettings`).
        collision: Collision check of the result's positions (k, n) → index of
            the first invalid knot or None; a colliding result counts as a failed
            attempt.
        deadline: Wall-clock bound, a :func:`time.perf_counter` value [s]: no
            horizon is started after it and IPOPT stops at its next iteration
            once it has passed (a Gauss-Newton refinement, at most
            :data:`NEWTON_STEPS` sparse solves, still completes). None: no bound.
            A solve that finishes before the deadline is unaffected by it.
        solvers: Built solvers of ``robot`` to use and extend; None builds new ones.

    Returns:
        The motion: rest at (or within ``settings.target_radius`` of) ``target``
        first, ``state`` in forward time last.

    Raises:
        SteeringFailed: The target or the state breaks the limits, the state is
            not reactionless, no attempt gave a verified motion (residual and
            status of the last attempt), or the deadline passed (status
            ``deadline: ...``). :class:`SteeringCollided` (a SteeringFailed) when an
            attempt's motion collided and no later attempt gave a verified one: it
            carries the colliding motion (of the first, shortest, horizon that collided).
            :class:`SteeringInexact` (a SteeringFailed) when none collided but one
            missed ``tol`` only by its refinement: it carries the first such motion.
        InputError: ``solvers`` belong to another robot.
        SettingError: A setting is out of its range.
    """
    if solvers is None:
        solvers = SteeringSolvers(robot)
    elif solvers.robot is not robot:
        raise InputError("steer: the solvers belong to another robot; pass SteeringSolvers(robot)")
    settings.validate()
    stop = float("inf") if deadline is None else float(deadline)
    target = np.asarray(target, dtype=float)
    return _Steering(robot, limits, state, target, settings, solvers, collision, stop).solve()


@dataclass(frozen=True)
class _Ends:
    """The two boundary states of a steering problem, in forward time.

    Attributes:
        target: Configuration (n,) [rad] to reach at rest.
        radius: Half-width [rad] of the box about ``target`` the rest end may lie in.
        start: Rest at the target (the end's θ clipped into the box): the first knot.
        end: The state to connect, in forward time: the last knot.
        end_knot: ``end`` packed (3n,) as [θ, w, a].
        loop: The guess's null-space loop from ``start`` to ``end`` (:func:`_loop`).
    """

    target: np.ndarray
    radius: float
    start: KnotState
    end: KnotState
    end_knot: np.ndarray
    loop: tuple

    @classmethod
    def of(cls, robot, limits, state, target, settings, symbolic) -> _Ends:
        """The ends of a motion from rest at ``target`` to ``state`` (reverse time unless
        ``settings.reverse_time`` is False).

        Raises:
            SteeringFailed: The state, or the rest end, breaks the limits, or the state
                is not reactionless.
        """
        radius, n = settings.target_radius, robot.n
        end = KnotState(state.theta, -state.w if settings.reverse_time else state.w, state.a)
        _check_state(robot, limits, end, "state")
        box = (target - radius, target + radius)
        start = KnotState(np.clip(end.theta, *box), np.zeros(n), np.zeros(n))
        _check_state(robot, limits, start, "target")
        loop = _loop(robot, symbolic, start.theta, end.theta)
        end_knot = np.concatenate([end.theta, end.w, end.a])
        return cls(target, radius, start, end, end_knot, loop)


@dataclass(frozen=True)
class _Grid:
    """The coarse grid a steering problem is solved on first.

    Attributes:
        M: Knot intervals h per coarse segment (1: the h grid itself).
        H: Coarse segment [s], M h.
        bounds: The NLP's bounds on this grid (:func:`_bounds`).
    """

    M: int
    H: float
    bounds: tuple

    @classmethod
    def of(cls, limits: Limits, settings: SteerSettings, ends: _Ends) -> _Grid:
        """The grid of :data:`COARSE_SPACING` if ``settings.coarse``, else the h grid."""
        M = max(1, int(round(COARSE_SPACING / settings.h))) if settings.coarse else 1
        H = M * settings.h
        return cls(M, H, _bounds(limits, H, M > 1, ends.target, ends.radius))


class _Steering:
    """One steering problem: its boundary states, grids and bounds, and its attempts.

    Raises:
        SteeringFailed: The target or the state breaks the limits, or the state is
            not reactionless.
    """

    def __init__(self, robot, limits, state, target, settings, solvers, collision, deadline):
        self.robot, self.limits, self.settings, self.solvers = robot, limits, settings, solvers
        self.collision, self.deadline = collision, deadline
        self.ends = _Ends.of(robot, limits, state, target, settings, solvers.symbolic)
        self.grid = _Grid.of(limits, settings, self.ends)

    def ladder(self) -> list[int]:
        """Horizons [coarse segments] to try, shortest first."""
        if self.settings.horizon is not None:
            return [max(2, -(-int(self.settings.horizon) // self.grid.M))]
        # the guess keeps the state's own rates at its end: allow at least those
        lim, ends, H = self.limits, self.ends, self.grid.H
        end = ends.end
        own = max(np.max(np.abs(end.w) / lim.velocity), np.max(np.abs(end.a) / lim.acceleration))
        usage = [_usage(_guess(ends.start, end, N, H, ends.loop), lim, H) for N in HORIZONS]
        # None may fit: a moving state's own rates sweep a long quintic as far as they
        # slow a short one, so that the usage levels off (or grows again) above them.
        # Then the shortest horizon whose guess uses the limits least.
        fits = [i for i, u in enumerate(usage) if u <= max(GUESS_USAGE, own)]
        least = min(usage) * (1.0 + USAGE_SLACK)
        first = fits[0] if fits else next(i for i, u in enumerate(usage) if u <= least)
        return list(HORIZONS[first : first + self.settings.attempts])

    def solve(self) -> SteerResult:
        """The first verified motion over the ladder; raises the last attempt's failure."""
        ladder = self.ladder()
        self.t0, self.built0 = time.perf_counter(), self.solvers.build_time
        failure = SteeringFailed(np.inf, "no horizon tried")
        collided = inexact = None
        for N in ladder:
            if time.perf_counter() > self.deadline:
                raise _OutOfTime(f"before the horizon of {N} segments")
            try:
                return self.attempt(N)
            except _OutOfTime:
                raise
            except SteeringCollided as exc:
                if self.settings.stop_at_collision:
                    raise
                failure, collided = exc, collided or exc
            except SteeringInexact as exc:
                failure, inexact = exc, inexact or exc
            except SteeringFailed as exc:
                failure = exc
        raise collided or inexact or failure

    def attempt(self, N: int) -> SteerResult:
        """Coarse solve on N segments, refinement, checks; the h-grid fallback if a limit broke."""
        ends, grid = self.ends, self.grid
        packed, status, iterations, violation = self._ipopt(
            N, grid.H, _guess(ends.start, ends.end, N, grid.H, ends.loop), grid.bounds, ""
        )
        # any nearly feasible iterate is worth refining: the checks decide, not
        # IPOPT's optimality test (the objective only regularises)
        if not worth_refining(status, violation):
            theta, w, a = split(packed, self.robot.n)
            raise SteeringFailed(_rollout(theta, w, a, grid.H, ends.target, ends.radius), status)
        try:
            return self._finish(
                _refine_grid(packed, grid.M, self.settings.h, self.robot.n), status, iterations
            )
        except _LimitsExceeded as exc:
            if grid.M == 1:
                raise
            return self._fine(N * grid.M, exc, iterations)

    def _fine(self, N: int, exceeded: _LimitsExceeded, iterations: int) -> SteerResult:
        """Near a dynamic singularity of R the refinement's correction can exceed the
        coarse margins: solve on the h grid (N segments) from the refined knots."""
        h, refined = self.settings.h, exceeded.result
        bounds = _bounds(self.limits, h, False, self.ends.target, self.ends.radius)
        guess = np.hstack([refined.theta, refined.w, refined.a])
        packed, status, more, violation = self._ipopt(N, h, guess, bounds, "on the h grid ")
        if worth_refining(status, violation):
            return self._finish(packed, status, iterations + more)
        raise exceeded

    def _ipopt(self, N: int, spacing: float, guess, bounds, where: str):
        """IPOPT on N segments of ``spacing`` [s] (:meth:`_NLP.solve`); raises at the deadline."""
        nlp = self.solvers.nlp(N, spacing)
        out = nlp.solve(guess, self.ends.end_knot, bounds, self.limits.jerk, self.deadline)
        if out[1] == STOPPED:
            raise _OutOfTime(f"IPOPT stopped {where}after {out[2]} iterations")
        return out

    def _finish(self, packed: np.ndarray, status: str, iterations: int) -> SteerResult:
        """Refine h-grid knots, project the velocities, verify; raises SteeringFailed."""
        h, n, target, radius = self.settings.h, self.robot.n, self.ends.target, self.ends.radius
        try:
            self.solvers.refiner(len(packed) - 1, h).refine(
                packed, self.ends.end_knot, free_start=radius > 0
            )
        except RuntimeError as exc:  # SuperLU: singular J Jᵀ (constraints not independent)
            raise SteeringFailed(np.inf, f"{status}, refinement failed: {exc}") from exc
        theta, w, a = split(packed, n)
        w[1:-1] = self.robot.project_motion(theta[1:-1], w[1:-1])
        elapsed = time.perf_counter() - self.t0 - (self.solvers.build_time - self.built0)
        result = _verify(self.robot, theta, w, a, h, target, radius, status, iterations, elapsed)
        _accept(result, self.limits, self.settings.tol, target, radius, self.collision)
        return result


def _rollout(theta, w, a, h, target, radius) -> float:
    """Distance [rad, max-norm, beyond ``radius``] to the target at the rest end of the
    model rolled back from the last knot with the accelerations (reverse time: w → -w)."""
    th, vel = theta[-1].copy(), w[-1].copy()
    for k in range(len(a) - 2, -1, -1):
        th, backward = advance(th, -vel, a[k + 1], a[k], h)
        vel = -backward
    return float(max(np.max(np.abs(th - target)) - radius, 0.0))


def _verify(robot, theta, w, a, h, target, radius, status, iterations, elapsed) -> SteerResult:
    """The result with its residuals, computed with Pinocchio and numpy only."""
    e_theta, e_w = defects(theta, w, a, h)
    return SteerResult(
        theta=theta,
        w=w,
        a=a,
        h=h,
        residual=_rollout(theta, w, a, h, target, radius),
        model_residual=float(max(h * np.max(np.abs(e_theta)), np.max(np.abs(e_w)))),
        reactionless_residual=robot.reactionless_residual(theta, w),
        status=status,
        iterations=iterations,
        solve_time=elapsed,
    )


def _accept(result: SteerResult, limits, tol, target, radius, collision) -> None:
    """Raise SteeringFailed (_LimitsExceeded for a limit) unless the result is acceptable."""
    residual = max(result.residual, result.model_residual)
    if residual > tol:
        raise SteeringInexact(
            residual, f"{result.status}, but the residual exceeds tol {tol:.3g}", result
        )
    if result.reactionless_residual > 1e-12:
        raise SteeringFailed(
            residual, f"reactionless residual {result.reactionless_residual:.3g} after projection"
        )
    over = max(
        np.max(limits.lower - result.theta),
        np.max(result.theta - limits.upper),
        np.max(np.abs(result.theta[0] - target)) - radius,
        np.max(np.abs(result.w) - limits.velocity),
        np.max(np.abs(result.a) - limits.acceleration),
        np.max(np.abs(np.diff(result.a, axis=0)) - limits.jerk * result.h),
    )
    if over > 0:
        raise _LimitsExceeded(residual, f"limits exceeded by {over:.3g} after refinement", result)
    if collision is not None:
        hit = collision(result.theta)
        if hit is not None:
            raise SteeringCollided(residual, f"collision at knot {hit} of {result.n_knots}", result)
