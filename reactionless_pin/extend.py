"""The extend step of Algorithm 1: the QP of eq. (7)-(10), exactly through its dual.

One *edge* integrates the shared knot model (:mod:`reactionless_pin.knots`): knots
every ``h`` seconds, constant jerk between knots. At every knot the QP chooses the
next acceleration ``x = a_{k+1}`` so that the next velocity tracks the required
velocity of eq. (8), ``θ̇_req = -λ(θ - θ_target)`` [rad/s], inside the reactionless
null space ``R(θ_{k+1}) w_{k+1} = 0`` (eq. 6: ``w = Vα`` for a basis V of the null
space is the same set), subject to the acceleration (9) and jerk (10) limits, the
velocity limits, the position limits and, where the robot has effort limits, the
joint torques of the free-floating robot at the next knot,
``|Ā(θ_{k+1}) x + c(θ_{k+1}, w_{k+1})| ≤ EFFORT_KEEP τ_max``
(:func:`reactionless_pin.freefloating.torque_terms`, Ā and c taken at the knot the
current acceleration reaches: the step changes them by O(h² jerk)). The tracking cost
is eq. (7) evaluated ``lookahead`` seconds ahead, ``|w_{k+1} + lookahead·x - θ̇_req|²``,
which turns the one-step greedy law into a damped second-order response (with
``lookahead = 0`` it is eq. (7) verbatim).

Exactness: R is re-evaluated at the knot the solution reaches and the QP re-solved
(warm-started) until the acceleration no longer changes, then the velocity is
projected exactly onto the null space (a correction of the size of the QP
tolerance), so every knot satisfies ``R(θ_k) w_k = 0`` to round-off.

Solution and trust. Without the torque rows the QP is the projection of -g onto
{A x = b} ∩ box, solved exactly through its m-dimensional dual (m ≤ 3,
:func:`reactionless_pin.boxqp.project`); when that point also keeps the torque rows it
is the QP's minimiser, and it answers almost every step (``QPStats.dual``). Only a step
whose projection breaks a torque row goes to ProxQP, whose status is not the verdict:
its point is verified against the constraints and made exact on its active set; if it
fails (the dual solve having failed first), a Farkas certificate of emptiness of
{A x = b} ∩ box is sought
(:func:`reactionless_pin.boxqp.certify_empty`; empty without the torque rows is empty
with them). Every answer is verified against every constraint.

What a refusal proves. A step is *infeasible* only when its bounds cross: the box of
the acceleration, jerk, velocity and position limits is empty, whatever R, so no
acceleration at all is admissible (a proof about the exact step). A Farkas
certificate proves less: that the QP of one pass, with R frozen at the knot the
previous pass reached, is empty; the exact step, with R at the knot it reaches
itself, differs from it by O(h² |∂R|) and is not excluded. Such a step is
*unresolved*, as is one with neither a verified point nor a proof. :class:`QPStats`
counts each outcome, the certified linearisations apart.

The edge runs in whatever time direction the caller integrates (the model is
time-reversible); the planner integrates in reverse time.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import proxsuite

from . import boxqp
from .freefloating import FreeFloatingModel, torque_terms
from .knots import KnotState, Step
from .limits import SOLVER_TIGHTENING, Limits
from .robot import SpaceRobot
from .settings import ExtendSettings

__all__ = ["Edge", "Extender", "KnotState", "QPStats"]

#: Most passes of the QP with R re-evaluated at the knot reached. Two or three
#: reach round-off where R is well conditioned; near a dynamic singularity
#: (σ_min(R) ≪ |R|) a pass contracts the change only ~10 times, and a fixed point
#: left unconverged makes the exact projection push the knot past the tightened
#: limits.
_RELINEARISATIONS = 12
#: The passes stop when the acceleration changes by less than this, relative to
#: 1 + |x|∞. A pass contracts the change ~1e-4 times, so the next pass would be at
#: round-off; the exact projection after the passes absorbs the rest. (This test made
#: plans differ between runs while ProxQP's raw point, whose last bits vary from run to
#: run, was the step's answer; the active-set solve makes every answer a function of the
#: inputs, see :func:`_on_active_set`.)
_FIXED_POINT = 1e-9
#: Verification of a QP point: box violation allowed before clipping, and the
#: equality residual relative to 1 + |b|∞ (rows of unit norm) [rad/s²].
_BOX_TOL = 1e-9
_EQ_TOL = 1e-9
#: Share of the effort limits the torque rows allow: room for the change of c with the
#: step's velocity (O(h² jerk)) and for the exact null-space projection after the solve.
EFFORT_KEEP = 0.99
#: Accepted violation of a torque row by a QP point, relative to the effort limit.
_TORQUE_TOL = 1e-9
#: Why an edge stopped early (:attr:`Edge.stopped`).
INFEASIBLE, UNRESOLVED, COLLISION = "infeasible", "unresolved", "collision"


@dataclass
class QPStats:
    """How the extend QPs of an :class:`Extender` were resolved (counts).

    Attributes:
        solves: QPs solved (one per pass of the relinearisation).
        dual: QPs answered by the exact dual solve of the projection without the
            torque rows (:func:`~reactionless_pin.boxqp.project`), verified against
            every constraint, the torque rows included; the others go to ProxQP.
        rejected: ProxQP points that failed the verification.
        proven_infeasible: Steps proven to have no admissible acceleration: their
            bounds cross (a proof about the exact step, whatever R).
        linearisation_infeasible: Steps stopped by a verified Farkas certificate that
            the QP of one pass (R frozen at the knot the previous pass reached) is
            empty: a proof about that linearisation, not about the step; these steps
            are counted in ``unresolved`` too.
        unresolved: Steps with neither a verified point nor a proof about the exact
            step (including an exact null-space projection that left a limit, and
            the certified linearisations).
        inexact: Verified ProxQP points used as they are, because the active-set
            solve from them did not settle (these steps may differ in their last
            bits between runs).
    """

    solves: int = 0
    dual: int = 0
    rejected: int = 0
    proven_infeasible: int = 0
    linearisation_infeasible: int = 0
    unresolved: int = 0
    inexact: int = 0


class _NoStep(Exception):
    """No admissible acceleration was found; ``reason`` is INFEASIBLE or UNRESOLVED.

    ``certified``: a Farkas certificate proved the pass's linearised QP empty.
    ``repeats``: the outcome does not depend on the target (:attr:`Edge.repeats`).
    """

    def __init__(self, reason: str, certified: bool = False, repeats: bool = False):
        super().__init__(reason)
        self.reason, self.certified, self.repeats = reason, certified, repeats


@dataclass
class Edge:
    """Knots produced by one extend call, excluding the state it started from.

    Attributes:
        theta, w, a: Arrays (m, n) of the knots reached.
        stopped: Why integration ended early ("" if all steps were taken):
            "infeasible" (proven: the bounds of the next acceleration cross, so no
            acceleration is within the limits), "unresolved" (no admissible
            acceleration found, none proven absent for the exact step; a
            linearised QP certified empty included) or "collision".
        repeats: The stop does not depend on the target: an edge from the last
            state (the start, for an empty edge) toward any target stops at its
            first knot the same way. True for crossing bounds and for a
            certificate in the first pass, whose QP (the box, and R at the knot
            that holding the current acceleration reaches) the target does not
            enter.
    """

    theta: np.ndarray
    w: np.ndarray
    a: np.ndarray
    stopped: str = ""
    repeats: bool = False

    def __len__(self) -> int:
        return len(self.theta)

    def last(self) -> KnotState:
        """The state at the end of the edge."""
        return KnotState(self.theta[-1], self.w[-1], self.a[-1])


@dataclass(frozen=True)
class _QPLimits:
    """The limits of a step as the extend QP imposes them.

    Tightened by :data:`~reactionless_pin.limits.SOLVER_TIGHTENING` where the exact
    null-space projection after the solve (a change of the order of the QP's
    tolerance) could push a knot past a true limit; infinite limits are replaced by
    finite stand-ins.

    Attributes:
        acc: Acceleration limit [rad/s²], tightened.
        djerk: Largest change of the acceleration over one knot interval (jerk
            limit × h) [rad/s²], tightened.
        vel: Velocity limit [rad/s], tightened (1e6 where unlimited).
        vreq: Largest speed of the required velocity (velocity limit ×
            ``speed_fraction``) [rad/s] (1 where unlimited).
        lower: Lower position limit [rad] (-1e6 where unlimited).
        upper: Upper position limit [rad] (1e6 where unlimited).
        effort: Bound of the torque rows (``EFFORT_KEEP`` × effort limit) [N m]
            (1e12 where unlimited).
    """

    acc: np.ndarray
    djerk: np.ndarray
    vel: np.ndarray
    vreq: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    effort: np.ndarray

    @classmethod
    def of(cls, limits: Limits, settings: ExtendSettings, h: float) -> _QPLimits:
        """The QP's limits for knot spacing h [s]."""
        shrink = 1.0 - SOLVER_TIGHTENING
        velocity = np.isfinite(limits.velocity)
        return cls(
            acc=limits.acceleration * shrink,
            djerk=limits.jerk * h * shrink,
            vel=np.where(velocity, limits.velocity * shrink, 1e6),
            vreq=np.where(velocity, limits.velocity * settings.speed_fraction, 1.0),
            lower=np.where(np.isfinite(limits.lower), limits.lower, -1e6),
            upper=np.where(np.isfinite(limits.upper), limits.upper, 1e6),
            effort=np.where(np.isfinite(limits.effort), limits.effort * EFFORT_KEEP, 1e12),
        )


class _QPWorkspace:
    """ProxQP's dense solver of the extend QP, warm from one solve to the next.

    Attributes:
        solver: The ProxQP solver (:func:`_qp`).
        ready: Whether the solver holds a QP to update (False: the next solve
            initialises it afresh).
        H: The QP's Hessian, the identity (n, n).
        no_rows: The torque rows' matrix (0, n) of a robot without effort limits.
    """

    def __init__(self, n: int, m: int, n_in: int):
        """A solver for n variables, m equalities and n_in torque rows."""
        self.solver = _qp(n, m, n_in)
        self.ready = False
        self.H = np.eye(n)
        self.no_rows = np.zeros((0, n))

    def point(self, g, A, b, lo, hi, torque) -> np.ndarray:
        """ProxQP's point for min ½|x|² + gᵀx s.t. A x = b, l ≤ C x ≤ u, lo ≤ x ≤ hi
        (status not checked)."""
        C, l, u = torque
        if not self.ready:
            self.solver.init(self.H, g, A, b, C, l, u, lo, hi)
            self.ready = True
        else:
            rows = {} if l is None else {"C": C, "l": l, "u": u}
            self.solver.update(
                g=g, A=A, b=b, l_box=lo, u_box=hi, update_preconditioner=True, **rows
            )
        self.solver.solve()
        return self.solver.results.x


class Extender:
    """Integrates edges with the null-space QP.

    Args:
        robot: The robot.
        limits: Joint limits.
        settings: Knot spacing, edge length and the control law's parameters.

    Attributes:
        h: Knot spacing [s] (``settings.h``).
        steps: Knots per edge (``settings.steps``).
        stats: How the QPs were resolved so far (:class:`QPStats`).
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
        self._qp_limits = _QPLimits.of(limits, settings, self.h)
        self._dynamics = FreeFloatingModel(robot) if np.isfinite(limits.effort).any() else None
        self._qp = _QPWorkspace(self.n, self.m, self.n if self._dynamics else 0)
        self.stats = QPStats()

    def required_velocity(self, theta: np.ndarray, target: np.ndarray) -> np.ndarray:
        """θ̇_req of eq. (8) [rad/s], scaled down uniformly to respect ``speed_fraction``.

        Near a position limit the speed toward it is capped at what the
        acceleration limit can still stop before the limit.
        """
        w = -float(self.settings.gain) * (theta - target)
        lim = self._qp_limits
        ratio = np.max(np.abs(w) / lim.vreq)
        if ratio > 1.0:
            w = w / ratio
        room_up = np.maximum(lim.upper - theta, 0.0)
        room_dn = np.maximum(theta - lim.lower, 0.0)
        cap_up = np.sqrt(lim.acc * room_up)
        cap_dn = np.sqrt(lim.acc * room_dn)
        return np.clip(w, -cap_dn, cap_up)

    def _torque_rows(self, step: Step, x: np.ndarray):
        """(C, l, u): the torque rows l ≤ C a_{k+1} ≤ u at the knot that x reaches [N m]."""
        if self._dynamics is None:
            return self._qp.no_rows, None, None
        theta, w = step.position(x), step.velocity(x)
        # without gravity the torques do not depend on where the COM is: the origin
        A, c = torque_terms(self._dynamics, np.zeros(3), theta[None], w[None])
        effort = self._qp_limits.effort
        return A[0], -effort - c[0], effort - c[0]

    def _solve(self, R, c, w_req, lo, hi, torque) -> np.ndarray:
        """The QP for a_{k+1} [rad/s²] with R frozen: a verified point, or raises _NoStep."""
        self.stats.solves += 1
        beta = 0.5 * self.h + float(self.settings.lookahead)
        g = (c - w_req) / beta
        # Rows of R scaled to unit norm: the equality keeps its meaning and the
        # QP's absolute tolerance becomes relative to the reaction matrix.
        scale = np.linalg.norm(R, axis=1, keepdims=True)
        A = R / scale
        b = -(2.0 / self.h) * (A @ c)
        tol = _tolerance(b)
        # The QP is the projection of -g onto {A x = b} ∩ box, plus the torque rows: the
        # projection without them (the exact m-dimensional dual solve), when it keeps
        # them, is the QP's minimiser (rows it keeps inactive change nothing).
        x = boxqp.project(-g, A, b, lo, hi, tol)
        if x is not None and self._admissible(x, A, b, tol, lo, hi, torque):
            self.stats.dual += 1
            return x
        return self._solve_with_rows(g, A, b, tol, lo, hi, torque)

    def _solve_with_rows(self, g, A, b, tol, lo, hi, torque) -> np.ndarray:
        """The QP where the projection breaks a torque row (or did not converge): ProxQP's
        point, verified, then the exact minimiser on its active set; else a proof of
        emptiness is sought; raises _NoStep without a verified point."""
        x = self._qp.point(g, A, b, lo, hi, torque)
        # Any point that verifiably satisfies the constraints is admissible
        # physics; ProxQP's status is not trusted alone: it returned false
        # infeasibility certificates, with the correct point (θ̇_req in the row
        # space of R) and without one (feasible boxes a few jerk steps wide;
        # re-initialising and solving again did not help).
        if self._admissible(x, A, b, tol, lo, hi, torque):
            # ProxQP's point is not bit-reproducible for the same inputs (its last bits
            # vary between runs); the minimiser found from its active set is a function
            # of the inputs alone
            exact = _on_active_set(x, g, A, b, lo, hi, torque, self._qp_limits.effort)
            if exact is not None and self._admissible(exact, A, b, tol, lo, hi, torque):
                return np.clip(exact, lo, hi)
            self.stats.inexact += 1
            return np.clip(x, lo, hi)
        self.stats.rejected += 1
        # the warm start and the preconditioner of a failed solve are worth nothing
        self._qp.ready = False
        # (the exact dual solve of the same QP was tried first, in _solve, and its point
        # broke a torque row or it did not converge: solving it again gives the same)
        self.stats.unresolved += 1
        if boxqp.certify_empty(A, b, lo, hi, tol, slack=_BOX_TOL) is not None:
            # no point the verification accepts exists for this R; the step's own R,
            # at the knot it reaches, is another: not a proof about the step
            self.stats.linearisation_infeasible += 1
            raise _NoStep(UNRESOLVED, certified=True)
        raise _NoStep(UNRESOLVED)

    def _admissible(self, x, A, b, tol, lo, hi, torque) -> bool:
        """Whether x verifiably keeps A x = b (to ``tol``), the box and the torque rows."""
        return bool(
            np.all(np.isfinite(x))
            and np.all(x >= lo - _BOX_TOL)
            and np.all(x <= hi + _BOX_TOL)
            and np.abs(A @ x - b).max() <= tol
            and self._keeps_torques(x, torque)
        )

    def _keeps_torques(self, x: np.ndarray, torque) -> bool:
        """Whether x keeps the torque rows (C, l, u) (always, without effort limits)."""
        C, l, u = torque
        if l is None:
            return True
        tau = C @ x
        slack = _TORQUE_TOL * self._qp_limits.effort
        return bool(np.all(tau >= l - slack) and np.all(tau <= u + slack))

    def departure_acceleration(self, theta: np.ndarray, w: np.ndarray) -> np.ndarray | None:
        """An acceleration [rad/s²] that keeps a motion through (θ [rad], w [rad/s]) reactionless.

        The least-norm a within the (tightened) acceleration limit with
        R(θ₁)(w + h a) = 0 at θ₁ = θ + h w + h²/2 a: the knot after one interval
        of constant acceleration (zero jerk) is reactionless. A knot with this
        acceleration can be followed within the jerk limit where a knot at rest
        acceleration (a = 0) cannot: reactionless motion needs R a = -Ṙ w.

        Returns:
            The acceleration, or None if none within the limit was found.
        """
        a, acc = np.zeros(self.n), self._qp_limits.acc
        for _ in range(_RELINEARISATIONS):
            R = self.robot.reaction_matrix(theta + self.h * w + 0.5 * self.h**2 * a)
            A = R / np.linalg.norm(R, axis=1, keepdims=True)
            b = -(A @ w) / self.h
            a_new = boxqp.project(np.zeros(self.n), A, b, -acc, acc, _tolerance(b))
            if a_new is None:
                return None
            converged = np.abs(a_new - a).max() <= 1e-12 * (1.0 + np.abs(a).max())
            a = a_new
            if converged:
                break
        return a

    def _bounds(self, step: Step, a: np.ndarray):
        """Bounds [rad/s²] on a_{k+1}: acceleration (eq. 9), jerk (eq. 10), velocity, position."""
        lim = self._qp_limits
        lo = np.maximum(-lim.acc, a - lim.djerk)
        hi = np.minimum(lim.acc, a + lim.djerk)
        lo = np.maximum(lo, step.acceleration(-lim.vel))
        hi = np.minimum(hi, step.acceleration(lim.vel))
        lo = np.maximum(lo, step.acceleration_to(lim.lower))
        hi = np.minimum(hi, step.acceleration_to(lim.upper))
        return lo, hi

    def step(self, state: KnotState, target: np.ndarray) -> KnotState | None:
        """One knot of the edge toward ``target`` [rad]; None if no admissible acceleration
        was found (:attr:`stats` tells whether its absence was proven).

        The returned knot is reactionless to round-off and within the acceleration
        and jerk limits, untightened.
        """
        try:
            return self._step(state, target)
        except _NoStep:
            return None

    def _step(self, state: KnotState, target: np.ndarray) -> KnotState:
        """:meth:`step`, raising _NoStep with the reason instead of returning None."""
        step = Step.from_knot(state.theta, state.w, state.a, self.h)
        w_req = self.required_velocity(state.theta, target)
        lo, hi = self._bounds(step, state.a)
        if np.any(lo > hi):
            self.stats.proven_infeasible += 1
            raise _NoStep(INFEASIBLE, repeats=True)
        x = np.clip(state.a, lo, hi)
        torque = self._torque_rows(step, x)
        # R is evaluated at the knot the solution reaches, which depends on the
        # solution only through h²/6 x: a fixed point that contracts by ~h²|∂R|
        # per pass, so a few warm-started passes reach the test of _FIXED_POINT.
        for k in range(_RELINEARISATIONS):
            R = self.robot.reaction_matrix(step.position(x))
            try:
                x_new = self._solve(R, step.w, w_req, lo, hi, torque)
            except _NoStep as exc:
                # the first pass's QP does not involve the target (w_req enters the
                # cost only): its certificate would be found again for any target
                exc.repeats = exc.certified and k == 0
                raise
            converged = np.abs(x_new - x).max() <= _FIXED_POINT * (1.0 + np.abs(x).max())
            x = x_new
            if converged:
                break
        w_next = self.robot.project(step.position(x), step.velocity(x))
        x = step.acceleration(w_next)
        if np.any(np.abs(x) > self.limits.acceleration) or np.any(
            np.abs(x - state.a) > self.limits.jerk * self.h
        ):
            self.stats.unresolved += 1
            raise _NoStep(UNRESOLVED)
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
        knots, stopped, repeats = [], "", False
        current = state
        for _ in range(steps):
            try:
                current = self._step(current, target)
            except _NoStep as exc:
                stopped, repeats = exc.reason, exc.repeats
                break
            knots.append(current)
        edge = Edge(*(self._stack(knots, key) for key in ("theta", "w", "a")), stopped, repeats)
        if valid is not None and len(edge):
            bad = valid(edge.theta)
            if bad is not None:
                edge = Edge(edge.theta[:bad], edge.w[:bad], edge.a[:bad], COLLISION)
        return edge


#: A constraint starts in the active set when its slack at ProxQP's point is within this
#: share of its scale: ProxQP meets its active bounds only to ~1e-9 (a tighter test missed
#: them, and the solution on the missed set broke the box by up to 1.3 rad/s²).
_ACTIVE = 1e-6
#: Multipliers of the wrong sign within this share of 1 + |y + g|∞ count as zero [rad/s²].
_MULTIPLIER_TOL = 1e-9


def _on_active_set(x, g, A, b, lo, hi, torque, effort) -> np.ndarray | None:
    """The minimiser of ½|y|² + gᵀy subject to A y = b, lo ≤ y ≤ hi and the torque rows
    l ≤ C y ≤ u [rad/s²], found by changing the active set one constraint at a time
    (add the most violated, drop one whose multiplier has the wrong sign), starting
    from the constraints that ProxQP's point x meets.

    ProxQP's point varies in its last bits between runs of the same inputs; the
    minimiser of this strictly convex QP does not, and each active set's equality
    problem is solved here by least squares (rank-deficient sets included), so the
    result is a function of the inputs alone.

    Returns:
        The minimiser, or None if the active set did not settle within its budget.
    """
    C, l, u = torque
    n, m = x.size, A.shape[0]
    if l is None:
        C, l, u, effort = np.zeros((0, n)), np.zeros(0), np.zeros(0), np.ones(0)
    eye = np.eye(n)
    # every inequality as G y ≤ h, its slack measured in units of `scale`
    G = np.vstack([-eye, eye, -C, C])
    h = np.concatenate([-lo, hi, -l, u])
    scale = np.concatenate([1.0 + np.abs(lo), 1.0 + np.abs(hi), effort, effort])
    norms = np.linalg.norm(G, axis=1)
    active = (h - G @ x) / scale <= _ACTIVE
    r = C.shape[0]
    active[n : 2 * n] &= ~active[:n]  # a bound pair that meets (lo = hi): one side only
    active[2 * n + r :] &= ~active[2 * n : 2 * n + r]
    for _ in range(2 * (n + r) + 1):
        M = np.vstack([A, G[active]])
        lam = np.linalg.lstsq(M @ M.T, np.concatenate([b, h[active]]) + M @ g, rcond=None)[0]
        y = -g + M.T @ lam  # stationary: y + g = Aᵀλ - G_aᵀμ, so μ = -lam[m:]
        slack = np.where(active, -np.inf, (G @ y - h) / scale)
        worst = int(np.argmax(slack))
        if slack[worst] > _BOX_TOL:
            active[worst] = True
            continue
        mu = np.full(G.shape[0], np.inf)
        mu[active] = -lam[m:] * norms[active]
        least = int(np.argmin(mu))
        if mu[least] >= -_MULTIPLIER_TOL * (1.0 + np.abs(y + g).max()):
            return y
        active[least] = False
    return None


def _tolerance(b: np.ndarray) -> float:
    """Accepted equality residual [rad/s²] of a QP point, for rows of unit norm."""
    return _EQ_TOL * (1.0 + float(np.abs(b).max()))


def _qp(n: int, m: int, n_in: int = 0):
    """ProxQP dense solver for n variables, m equalities, n_in inequality rows and box
    constraints, strict tolerances."""
    qp = proxsuite.proxqp.dense.QP(n, m, n_in, True)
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
