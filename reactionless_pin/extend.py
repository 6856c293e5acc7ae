"""The extend step of Algorithm 1: the QP of eq. (7)-(10) on ProxSuite.

One *edge* integrates the shared discrete model (notes/HELPERS.md): knots every
``h`` seconds, constant jerk between knots, so

    θ_{k+1} = θ_k + h w_k + h²/3 a_k + h²/6 a_{k+1}
    w_{k+1} = w_k + h/2 (a_k + a_{k+1}).

At every knot the QP chooses the next acceleration ``x = a_{k+1}`` so that the
next velocity tracks the required velocity of eq. (8), ``θ̇_req = -λ(θ - θ_target)``,
inside the reactionless null space ``R(θ_{k+1}) w_{k+1} = 0`` (eq. 6: ``w = Vα``
for a basis V of the null space is the same set), subject to the acceleration
(9) and jerk (10) limits, the velocity limits, and the position limits. The
tracking cost is eq. (7) evaluated ``lookahead`` seconds ahead,
``|w_{k+1} + lookahead·x - θ̇_req|²``, which turns the one-step greedy law into a
damped second-order response (with ``lookahead = 0`` it is eq. (7) verbatim).

Exactness: R is re-evaluated at the knot actually reached and the QP re-solved
once (warm-started), then the velocity is projected exactly onto the null space
(a correction of the size of the QP tolerance), so every knot satisfies
``R(θ_k) w_k = 0`` to round-off and the base rate stays at ~1e-15 rad/s.

The edge runs in whatever time direction the caller integrates (the model is
time-reversible); the planner integrates in reverse time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import proxsuite

from .limits import SOLVER_TIGHTENING, Limits
from .robot import SpaceRobot

#: Most passes of the QP with R re-evaluated at the knot reached.
_RELINEARISATIONS = 4


@dataclass(frozen=True)
class KnotState:
    """State at one knot of the discrete model.

    Attributes:
        theta: Joint positions (n,) [rad].
        w: Joint velocities (n,) [rad/s] in the integration's time direction.
        a: Joint accelerations (n,) [rad/s²].
    """

    theta: np.ndarray
    w: np.ndarray
    a: np.ndarray


@dataclass
class Edge:
    """Knots produced by one extend call, excluding the state it started from.

    Attributes:
        theta, w, a: Arrays (m, n) of the knots reached.
        stopped: Why integration ended early ("" if all steps were taken):
            "infeasible" (no acceleration keeps the velocity reactionless within
            the limits), "collision", or "converged" (at rest on the target).
    """

    theta: np.ndarray
    w: np.ndarray
    a: np.ndarray
    stopped: str = ""

    def __len__(self) -> int:
        return len(self.theta)

    def last(self) -> KnotState:
        """The state at the end of the edge."""
        return KnotState(self.theta[-1], self.w[-1], self.a[-1])


def step_position(theta, w, a, a_next, h):
    """Position at the next knot of the constant-jerk model [rad]."""
    return theta + h * w + (h * h / 3.0) * a + (h * h / 6.0) * a_next


def step_velocity(w, a, a_next, h):
    """Velocity at the next knot of the constant-jerk model [rad/s]."""
    return w + 0.5 * h * (a + a_next)


class Extender:
    """Integrates edges with the null-space QP.

    Args:
        robot: The robot.
        limits: Joint limits.
        h: Knot spacing [s].
        steps: Knots per edge (edge duration ``steps·h``).
        gain: λ of eq. (8) [1/s].
        lookahead: Horizon of the tracking cost [s] (0: eq. 7 verbatim).
        speed_fraction: Fraction of the velocity limit that θ̇_req may ask for.
    """

    def __init__(
        self,
        robot: SpaceRobot,
        limits: Limits,
        h: float = 0.01,
        steps: int = 10,
        gain: float = 1.0,
        lookahead: float = 0.25,
        speed_fraction: float = 0.9,
    ):
        self.robot = robot
        self.limits = limits
        self.h = float(h)
        self.steps = int(steps)
        self.gain = float(gain)
        self.lookahead = float(lookahead)
        self.n = robot.n
        self.m = robot.n_constraints
        # Tightened bounds: the exact null-space projection after the solve (a change
        # of the order of the QP's tolerance) never pushes a knot past a true limit.
        shrink = 1.0 - SOLVER_TIGHTENING
        self._acc = limits.acceleration * shrink
        self._djerk = limits.jerk * self.h * shrink
        self._vel = np.where(np.isfinite(limits.velocity), limits.velocity * shrink, 1e6)
        self._vreq = np.where(np.isfinite(limits.velocity), limits.velocity * speed_fraction, 1.0)
        self._lower = np.where(np.isfinite(limits.lower), limits.lower, -1e6)
        self._upper = np.where(np.isfinite(limits.upper), limits.upper, 1e6)
        self._qp = proxsuite.proxqp.dense.QP(self.n, self.m, 0, True)
        # Accuracy of the QP: far below the bound tightening, so that the exact
        # projection that follows stays inside the true limits.
        self._qp.settings.eps_abs = 1e-12
        self._qp.settings.eps_rel = 1e-12
        self._qp.settings.max_iter = 1000
        # Infeasibility certificates must be as strict as the optimality test:
        # with the default 1e-4 ProxQP declared tight-but-feasible boxes (a
        # jerk-limited acceleration at its bound) primal infeasible.
        self._qp.settings.eps_primal_inf = 1e-12
        self._qp.settings.eps_dual_inf = 1e-12
        self._qp.settings.verbose = False
        # Each knot's QP starts from the equality-constrained least-squares point:
        # warm-starting from the previous knot's duals misled the solver into
        # false infeasibility certificates on spatial robots.
        self._qp.settings.initial_guess = (
            proxsuite.proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
        )
        self._qp_ready = False
        self._H = np.eye(self.n)
        self._empty = np.zeros((0, self.n))

    def required_velocity(self, theta: np.ndarray, target: np.ndarray) -> np.ndarray:
        """θ̇_req of eq. (8), scaled down uniformly to respect ``speed_fraction``.

        Near a position limit the speed toward it is capped at what the
        acceleration limit can still stop before the limit.
        """
        w = -self.gain * (theta - target)
        ratio = np.max(np.abs(w) / self._vreq)
        if ratio > 1.0:
            w = w / ratio
        room_up = np.maximum(self._upper - theta, 0.0)
        room_dn = np.maximum(theta - self._lower, 0.0)
        cap_up = np.sqrt(self._acc * room_up)
        cap_dn = np.sqrt(self._acc * room_dn)
        return np.clip(w, -cap_dn, cap_up)

    def _solve(self, R, c, w_req, lo, hi):
        beta = 0.5 * self.h + self.lookahead
        g = (c - w_req) / beta
        # Rows of R scaled to unit norm: the equality keeps its meaning and the
        # QP's absolute tolerance becomes relative to the reaction matrix.
        scale = np.linalg.norm(R, axis=1, keepdims=True)
        A = R / scale
        b = -(2.0 / self.h) * (A @ c)
        for fresh in (False, True):
            if fresh or not self._qp_ready:
                # (Re-)initialise: after a failed solve the warm start and the
                # preconditioner of the previous problem are worth nothing.
                self._qp.init(self._H, g, A, b, self._empty, None, None, lo, hi)
                self._qp_ready = True
            else:
                self._qp.update(g=g, A=A, b=b, l_box=lo, u_box=hi, update_preconditioner=True)
            self._qp.solve()
            x = self._qp.results.x
            # Any point that verifiably satisfies the constraints is admissible
            # physics; ProxQP's status is not trusted alone: it returned false
            # infeasibility certificates (with the correct point) when θ̇_req lay
            # in the row space of R, e.g. for symmetric motions of a spatial robot.
            feasible = (
                np.all(np.isfinite(x))
                and np.all(x >= lo - 1e-9)
                and np.all(x <= hi + 1e-9)
                and np.abs(A @ x - b).max() <= 1e-9 * (1.0 + np.abs(b).max())
            )
            if feasible:
                return np.clip(x, lo, hi)
            self._qp_ready = False
        return None

    def step(self, state: KnotState, target: np.ndarray) -> KnotState | None:
        """One knot of the edge; None if no admissible acceleration exists."""
        h = self.h
        theta, w, a = state.theta, state.w, state.a
        w_req = self.required_velocity(theta, target)
        c = w + 0.5 * h * a
        base = theta + h * w + (h * h / 3.0) * a
        lo = np.maximum(-self._acc, a - self._djerk)
        hi = np.minimum(self._acc, a + self._djerk)
        lo = np.maximum(lo, (-self._vel - c) * (2.0 / h))
        hi = np.minimum(hi, (self._vel - c) * (2.0 / h))
        six_h2 = 6.0 / (h * h)
        lo = np.maximum(lo, (self._lower - base) * six_h2)
        hi = np.minimum(hi, (self._upper - base) * six_h2)
        if np.any(lo > hi):
            return None
        x = np.clip(a, lo, hi)
        # R is evaluated at the knot the solution reaches, which depends on the
        # solution only through h²/6 x: a fixed point that contracts by ~h²|∂R|
        # per pass, so a few warm-started passes reach round-off.
        for _ in range(_RELINEARISATIONS):
            theta_next = base + (h * h / 6.0) * x
            R = self.robot.reaction_matrix(theta_next)
            x_new = self._solve(R, c, w_req, lo, hi)
            if x_new is None:
                return None
            converged = np.abs(x_new - x).max() <= 1e-12 * (1.0 + np.abs(x).max())
            x = x_new
            if converged:
                break
        theta_next = base + (h * h / 6.0) * x
        w_next = self.robot.project(theta_next, c + 0.5 * h * x)
        x = (w_next - c) * (2.0 / h)
        if np.any(np.abs(x) > self.limits.acceleration) or np.any(
            np.abs(x - a) > self.limits.jerk * h
        ):
            return None
        return KnotState(base + (h * h / 6.0) * x, w_next, x)

    def extend(
        self,
        state: KnotState,
        target: np.ndarray,
        steps: int | None = None,
        valid: Callable[[np.ndarray], int | None] | None = None,
    ) -> Edge:
        """Integrate one edge from ``state`` toward ``target``.

        Args:
            state: Knot to start from (not included in the edge).
            target: θ_target of eq. (8) [rad].
            steps: Knots to integrate (default: the extender's ``steps``).
            valid: Collision check: given the edge's positions (m, n) returns
                the index of the first invalid knot, or None. Every knot is
                checked; the edge is cut before the first invalid one.

        Returns:
            The edge (possibly empty when the very first knot is inadmissible).
        """
        steps = self.steps if steps is None else steps
        thetas, ws, accs = [], [], []
        stopped = ""
        current = state
        for _ in range(steps):
            nxt = self.step(current, target)
            if nxt is None:
                stopped = "infeasible"
                break
            thetas.append(nxt.theta)
            ws.append(nxt.w)
            accs.append(nxt.a)
            current = nxt
        edge = Edge(
            np.array(thetas).reshape(-1, self.n),
            np.array(ws).reshape(-1, self.n),
            np.array(accs).reshape(-1, self.n),
            stopped,
        )
        if valid is not None and len(edge):
            bad = valid(edge.theta)
            if bad is not None:
                edge = Edge(edge.theta[:bad], edge.w[:bad], edge.a[:bad], "collision")
        return edge
