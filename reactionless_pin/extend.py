"""The extend step of Algorithm 1: the QP of eq. (7)-(10) on ProxSuite.

One *edge* integrates the shared knot model (:mod:`reactionless_pin.knots`): knots
every ``h`` seconds, constant jerk between knots. At every knot the QP chooses the
next acceleration ``x = a_{k+1}`` so that the next velocity tracks the required
velocity of eq. (8), ``θ̇_req = -λ(θ - θ_target)`` [rad/s], inside the reactionless
null space ``R(θ_{k+1}) w_{k+1} = 0`` (eq. 6: ``w = Vα`` for a basis V of the null
space is the same set), subject to the acceleration (9) and jerk (10) limits, the
velocity limits and the position limits. The tracking cost is eq. (7) evaluated
``lookahead`` seconds ahead, ``|w_{k+1} + lookahead·x - θ̇_req|²``, which turns the
one-step greedy law into a damped second-order response (with ``lookahead = 0`` it
is eq. (7) verbatim).

Exactness: R is re-evaluated at the knot the solution reaches and the QP re-solved
(warm-started) until the acceleration no longer changes, then the velocity is
projected exactly onto the null space (a correction of the size of the QP
tolerance), so every knot satisfies ``R(θ_k) w_k = 0`` to round-off.

The edge runs in whatever time direction the caller integrates (the model is
time-reversible); the planner integrates in reverse time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import proxsuite

from .knots import KnotState, Step
from .limits import SOLVER_TIGHTENING, Limits
from .robot import SpaceRobot

__all__ = ["Edge", "ExtendSettings", "Extender", "KnotState"]

#: Most passes of the QP with R re-evaluated at the knot reached.
_RELINEARISATIONS = 4


@dataclass(frozen=True)
class ExtendSettings:
    """Settings of :class:`Extender`.

    Attributes:
        h: Knot spacing [s].
        steps: Knots per edge (edge duration ``steps·h``).
        gain: λ of eq. (8) [1/s].
        lookahead: Horizon of the tracking cost [s] (0: eq. 7 verbatim).
        speed_fraction: Fraction of the velocity limit that θ̇_req may ask for.
    """

    h: float = 0.01
    steps: int = 10
    gain: float = 1.0
    lookahead: float = 0.25
    speed_fraction: float = 0.9


@dataclass
class Edge:
    """Knots produced by one extend call, excluding the state it started from.

    Attributes:
        theta, w, a: Arrays (m, n) of the knots reached.
        stopped: Why integration ended early ("" if all steps were taken):
            "infeasible" (no acceleration keeps the velocity reactionless within
            the limits) or "collision".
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


class Extender:
    """Integrates edges with the null-space QP.

    Args:
        robot: The robot.
        limits: Joint limits.
        settings: Knot spacing, edge length and the control law's parameters.

    Attributes:
        h: Knot spacing [s] (``settings.h``).
        steps: Knots per edge (``settings.steps``).
    """

    def __init__(
        self, robot: SpaceRobot, limits: Limits, *, settings: ExtendSettings = ExtendSettings()
    ):
        self.robot = robot
        self.limits = limits
        self.settings = settings
        self.h = float(settings.h)
        self.steps = int(settings.steps)
        self.n = robot.n
        self.m = robot.n_constraints
        # Tightened bounds: the exact null-space projection after the solve (a change
        # of the order of the QP's tolerance) never pushes a knot past a true limit.
        shrink = 1.0 - SOLVER_TIGHTENING
        self._acc = limits.acceleration * shrink
        self._djerk = limits.jerk * self.h * shrink
        self._vel = np.where(np.isfinite(limits.velocity), limits.velocity * shrink, 1e6)
        self._vreq = np.where(
            np.isfinite(limits.velocity), limits.velocity * settings.speed_fraction, 1.0
        )
        self._lower = np.where(np.isfinite(limits.lower), limits.lower, -1e6)
        self._upper = np.where(np.isfinite(limits.upper), limits.upper, 1e6)
        self._qp = _qp(self.n, self.m)
        self._qp_ready = False
        self._H = np.eye(self.n)
        self._empty = np.zeros((0, self.n))

    def required_velocity(self, theta: np.ndarray, target: np.ndarray) -> np.ndarray:
        """θ̇_req of eq. (8) [rad/s], scaled down uniformly to respect ``speed_fraction``.

        Near a position limit the speed toward it is capped at what the
        acceleration limit can still stop before the limit.
        """
        w = -float(self.settings.gain) * (theta - target)
        ratio = np.max(np.abs(w) / self._vreq)
        if ratio > 1.0:
            w = w / ratio
        room_up = np.maximum(self._upper - theta, 0.0)
        room_dn = np.maximum(theta - self._lower, 0.0)
        cap_up = np.sqrt(self._acc * room_up)
        cap_dn = np.sqrt(self._acc * room_dn)
        return np.clip(w, -cap_dn, cap_up)

    def _solve(self, R, c, w_req, lo, hi):
        """The QP for a_{k+1} with R frozen; None if no verified solution (see :meth:`step`)."""
        beta = 0.5 * self.h + float(self.settings.lookahead)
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

    def _bounds(self, step: Step, a: np.ndarray):
        """Bounds [rad/s²] on a_{k+1}: acceleration (eq. 9), jerk (eq. 10), velocity, position."""
        lo = np.maximum(-self._acc, a - self._djerk)
        hi = np.minimum(self._acc, a + self._djerk)
        lo = np.maximum(lo, step.acceleration(-self._vel))
        hi = np.minimum(hi, step.acceleration(self._vel))
        lo = np.maximum(lo, step.acceleration_to(self._lower))
        hi = np.minimum(hi, step.acceleration_to(self._upper))
        return lo, hi

    def step(self, state: KnotState, target: np.ndarray) -> KnotState | None:
        """One knot of the edge toward ``target`` [rad]; None if no admissible acceleration exists.

        The returned knot is reactionless to round-off and within the acceleration
        and jerk limits, untightened.
        """
        step = Step.from_knot(state.theta, state.w, state.a, self.h)
        w_req = self.required_velocity(state.theta, target)
        lo, hi = self._bounds(step, state.a)
        if np.any(lo > hi):
            return None
        x = np.clip(state.a, lo, hi)
        # R is evaluated at the knot the solution reaches, which depends on the
        # solution only through h²/6 x: a fixed point that contracts by ~h²|∂R|
        # per pass, so a few warm-started passes reach round-off.
        for _ in range(_RELINEARISATIONS):
            R = self.robot.reaction_matrix(step.position(x))
            x_new = self._solve(R, step.w, w_req, lo, hi)
            if x_new is None:
                return None
            converged = np.abs(x_new - x).max() <= 1e-12 * (1.0 + np.abs(x).max())
            x = x_new
            if converged:
                break
        w_next = self.robot.project(step.position(x), step.velocity(x))
        x = step.acceleration(w_next)
        if np.any(np.abs(x) > self.limits.acceleration) or np.any(
            np.abs(x - state.a) > self.limits.jerk * self.h
        ):
            return None
        return KnotState(step.position(x), w_next, x)

    def _stack(self, knots: list[KnotState], key: str) -> np.ndarray:
        """One field of the knots as an array (len(knots), n)."""
        return np.array([getattr(k, key) for k in knots]).reshape(-1, self.n)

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
        knots = []
        current = state
        for _ in range(steps):
            current = self.step(current, target)
            if current is None:
                break
            knots.append(current)
        stopped = "infeasible" if len(knots) < steps else ""
        edge = Edge(*(self._stack(knots, key) for key in ("theta", "w", "a")), stopped)
        if valid is not None and len(edge):
            bad = valid(edge.theta)
            if bad is not None:
                edge = Edge(edge.theta[:bad], edge.w[:bad], edge.a[:bad], "collision")
        return edge


def _qp(n: int, m: int):
    """ProxQP dense solver for n variables and m equalities, box constraints, strict tolerances."""
    qp = proxsuite.proxqp.dense.QP(n, m, 0, True)
    # Accuracy of the QP: far below the bound tightening, so that the exact
    # projection that follows stays inside the true limits.
    qp.settings.eps_abs = 1e-12
    qp.settings.eps_rel = 1e-12
    qp.settings.max_iter = 1000
    # Infeasibility certificates must be as strict as the optimality test:
    # with the default 1e-4 ProxQP declared tight-but-feasible boxes (a
    # jerk-limited acceleration at its bound) primal infeasible.
    qp.settings.eps_primal_inf = 1e-12
    qp.settings.eps_dual_inf = 1e-12
    qp.settings.verbose = False
    # Each knot's QP starts from the equality-constrained least-squares point:
    # warm-starting from the previous knot's duals misled the solver into
    # false infeasibility certificates on spatial robots.
    qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.EQUALITY_CONSTRAINED_INITIAL_GUESS
    return qp
