"""The discrete knot model shared by the extend step, the steering and the time scaling.

Knots every ``h`` seconds. The state at knot k is (θ_k, w_k, a_k): joint positions
[rad], velocities [rad/s] and accelerations [rad/s²]. Between knots the jerk is
constant, j_k = (a_{k+1} - a_k)/h [rad/s³], so the motion is a cubic in time and

    θ_{k+1} = θ_k + h w_k + h²/3 a_k + h²/6 a_{k+1}
    w_{k+1} = w_k + h/2 (a_k + a_{k+1}).

This is how the paper's limits become finite: the acceleration is linear between
knots, so the acceleration limit of eq. (9) holds everywhere when it holds at the
knots, and the jerk limit of eq. (10) reads |a_{k+1} - a_k| ≤ j_max h.

The model is time-reversible: the same formulas map knot k+1 back to knot k with the
velocities negated and the accelerations unchanged (w → -w, a → a).

Every function is elementwise and broadcasts; :func:`defects` also takes CasADi
symbols. The arithmetic of each formula is fixed (same inputs, same bits), so the
planner's trajectories are reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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


@dataclass(frozen=True)
class Motion:
    """A motion of the knot model: knot times and states, constant jerk between knots.

    One type for every stage's motions: an edge path of the search's tree (in reverse
    time, w = dθ/ds with s = -t), a steering motion, an optimized one, the guess an
    optimization starts from. :meth:`reversed` flips the time direction (the model is
    time-reversible: θ and a stay, w changes sign); :meth:`then` joins two motions that
    meet at a knot; :meth:`packed` gives the rows [θ, w, a] the NLPs use.

    Attributes:
        t: Knot times (K,) [s] (or reverse times [s] of a reverse-time motion).
        theta: Positions (K, n) [rad].
        w: Velocities (K, n) [rad/s] in the motion's time direction.
        a: Accelerations (K, n) [rad/s²].
        h: The knot spacing [s] when it is uniform, ``t = h k`` exactly; else None.
    """

    t: np.ndarray
    theta: np.ndarray
    w: np.ndarray
    a: np.ndarray
    h: float | None = None

    @classmethod
    def uniform(cls, h: float, theta: np.ndarray, w: np.ndarray, a: np.ndarray) -> Motion:
        """Knots ``h`` [s] apart from t = 0."""
        return cls(h * np.arange(len(theta)), theta, w, a, h)

    @classmethod
    def from_packed(cls, t: np.ndarray, knots: np.ndarray, n: int) -> Motion:
        """The motion of knots packed as rows [θ; w; a] (K, 3n) at times ``t`` (K,) [s]."""
        return cls(np.asarray(t, float), *split(knots, n))

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` [s]."""
        return float(self.t[-1] - self.t[0])

    def packed(self) -> np.ndarray:
        """Knots as rows [θ; w; a] (K, 3n)."""
        return np.hstack([self.theta, self.w, self.a])

    def state(self, k: int) -> KnotState:
        """The state at knot ``k``."""
        return KnotState(self.theta[k], self.w[k], self.a[k])

    def reversed(self) -> Motion:
        """The same motion in the other time direction: knots in reverse order, w → -w,
        t → t_end - t (exactly h k again for a uniform motion)."""
        t = self.t[-1] - self.t[::-1] if self.h is None else self.t
        return Motion(t, self.theta[::-1], -self.w[::-1], self.a[::-1], self.h)

    def then(self, other: Motion) -> Motion:
        """This motion followed by ``other``, which starts at this one's last knot (that
        knot is kept once, as ``other``'s first). Two uniform motions of one spacing give
        a uniform one (t = h k exactly)."""
        theta = np.vstack([self.theta[:-1], other.theta])
        w = np.vstack([self.w[:-1], other.w])
        a = np.vstack([self.a[:-1], other.a])
        if self.h is not None and self.h == other.h:
            return Motion.uniform(self.h, theta, w, a)
        t = np.concatenate([self.t[:-1], self.t[-1] + (other.t - other.t[0])])
        return Motion(t, theta, w, a)


@dataclass(frozen=True)
class Boundary:
    """The two ends every plan joins: rest at the start, the capture state at the end.

    Attributes:
        start: Start configuration (n,) [rad]; the robot is at rest there.
        theta: Capture configuration (n,) [rad].
        theta_dot: Capture joint velocity (n,) [rad/s], reactionless.
        com: System COM (3,) [m, world] (fixed: the base translates to keep it).
    """

    start: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    com: np.ndarray

    def first(self) -> KnotState:
        """Rest at the start, forward time."""
        zero = np.zeros_like(self.start)
        return KnotState(self.start, zero, zero)


def hermite(q0, w0, q1, w1, h, s):
    """The cubic Hermite between two states and its derivative, at fractions ``s`` of the
    interval: (θ [rad], θ̇ [rad/s]) of the cubic with θ = q0, θ̇ = w0 at s = 0 and θ = q1,
    θ̇ = w1 at s = 1 over an interval of ``h`` [s]. For two knots of the constant-jerk
    model it is the model's own cubic (position and velocity fix a cubic).

    Args:
        q0, w0: Position [rad] and velocity [rad/s] at the interval's start.
        q1, w1: Position and velocity at its end.
        h: Interval length [s].
        s: Fractions of the interval (broadcast against the states).
    """
    s2, s3 = s * s, s * s * s
    theta = (
        (2 * s3 - 3 * s2 + 1) * q0
        + (s3 - 2 * s2 + s) * h * w0
        + (3 * s2 - 2 * s3) * q1
        + (s3 - s2) * h * w1
    )
    theta_dot = (6 * s2 - 6 * s) * (q0 - q1) / h + (3 * s2 - 4 * s + 1) * w0 + (3 * s2 - 2 * s) * w1
    return theta, theta_dot


def split(knots: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """θ, w, a of knots packed as rows [θ; w; a] (M, 3n): views (M, n) each.

    Args:
        knots: Packed knots (M, 3n) [rad, rad/s, rad/s²].
        n: Number of joints.

    Returns:
        Views of the positions [rad], velocities [rad/s] and accelerations [rad/s²]:
        writing into them writes into ``knots``.
    """
    return knots[:, :n], knots[:, n : 2 * n], knots[:, 2 * n :]


@dataclass(frozen=True)
class Step:
    """One knot interval from a known knot: the next knot is affine in its acceleration.

    With θ̄ = θ_k + h w_k + h²/3 a_k and w̄ = w_k + h/2 a_k, the next knot is
    θ_{k+1} = θ̄ + h²/6 a_{k+1} and w_{k+1} = w̄ + h/2 a_{k+1}.

    Attributes:
        theta: θ̄, the next position if a_{k+1} = 0 [rad].
        w: w̄, the next velocity if a_{k+1} = 0 [rad/s].
        h: Knot spacing [s].
    """

    theta: np.ndarray
    w: np.ndarray
    h: float

    @classmethod
    def from_knot(cls, theta, w, a, h: float) -> Step:
        """The interval that starts at (θ_k [rad], w_k [rad/s], a_k [rad/s²])."""
        return cls(theta + h * w + (h * h / 3.0) * a, w + 0.5 * h * a, h)

    def position(self, a_next):
        """θ_{k+1} [rad] reached with the acceleration a_{k+1} [rad/s²]."""
        return self.theta + (self.h * self.h / 6.0) * a_next

    def velocity(self, a_next):
        """w_{k+1} [rad/s] reached with the acceleration a_{k+1} [rad/s²]."""
        return self.w + 0.5 * self.h * a_next

    def acceleration(self, w_next):
        """The a_{k+1} [rad/s²] that reaches the velocity w_{k+1} [rad/s] (inverse of velocity)."""
        return (w_next - self.w) * (2.0 / self.h)

    def acceleration_to(self, theta_next):
        """The a_{k+1} [rad/s²] that reaches the position θ_{k+1} [rad] (inverse of position)."""
        return (theta_next - self.theta) * (6.0 / (self.h * self.h))


def advance(theta, w, a, a_next, h: float):
    """The next knot's position [rad] and velocity [rad/s] from knot k and a_{k+1}.

    Args:
        theta, w, a: Knot k: θ_k [rad], w_k [rad/s], a_k [rad/s²].
        a_next: a_{k+1} [rad/s²].
        h: Knot spacing [s].

    Returns:
        (θ_{k+1}, w_{k+1}). With (θ_{k+1}, -w_{k+1}, a_{k+1}, a_k) it returns
        (θ_k, -w_k): the model run backward in time.
    """
    step = Step.from_knot(theta, w, a, h)
    return step.position(a_next), step.velocity(a_next)


def cubic(theta, w, a, jerk, t):
    """The constant-jerk motion at time ``t`` [s] after a knot (the model between knots).

    Args:
        theta, w, a: The knot: θ [rad], w [rad/s], a [rad/s²].
        jerk: The segment's jerk (a_{k+1} - a_k)/h [rad/s³].
        t: Time after the knot [s], in [0, h].

    Returns:
        θ(t) [rad], w(t) [rad/s], a(t) [rad/s²].
    """
    return (
        theta + w * t + a * t**2 / 2 + jerk * t**3 / 6,
        w + a * t + jerk * t**2 / 2,
        a + jerk * t,
    )


def subdivide(theta, w, a, factor: int, h: float):
    """Knots of spacing ``h`` from knots (N+1, n) of spacing ``factor·h``.

    A constant-jerk segment of length factor·h is exactly ``factor`` constant-jerk
    segments of length h with the same jerk, so the result obeys the h-model.

    Returns:
        θ, w, a (factor·N + 1, n); every ``factor``-th knot is an input knot.
    """
    jerk = (a[1:, None] - a[:-1, None]) / (factor * h)
    t = (np.arange(factor) * h)[None, :, None]
    inside = cubic(theta[:-1, None], w[:-1, None], a[:-1, None], jerk, t)
    n = theta.shape[1]
    return tuple(
        np.vstack([fine.reshape(-1, n), knots[-1:]])
        for fine, knots in zip(inside, (theta, w, a), strict=True)
    )


def defects(theta, w, a, h, axis: int = 0):
    """How far consecutive knots are from the model: zero for knots of the model.

    Args:
        theta, w, a: Knot sequences [rad], [rad/s], [rad/s²]: numpy arrays with time
            along ``axis`` (0 or 1), or CasADi matrices.
        h: Knot spacing [s]: a scalar, or an array that broadcasts against the
            N intervals (a non-uniform grid).
        axis: The time axis.

    Returns:
        e_θ = (θ_{k+1} - θ_k - h w_k)/h - h/3 a_k - h/6 a_{k+1} and
        e_w = w_{k+1} - w_k - h/2 (a_k + a_{k+1}), both [rad/s], one per interval.
    """
    (th0, th1), (w0, w1), (a0, a1) = (_pairs(x, axis) for x in (theta, w, a))
    e_theta = (th1 - th0 - h * w0) / h - h / 3 * a0 - h / 6 * a1
    e_w = w1 - w0 - h / 2 * (a0 + a1)
    return e_theta, e_w


def _pairs(x, axis: int):
    """(x_k, x_{k+1}) for all intervals along ``axis``."""
    if axis == 0:
        return x[:-1], x[1:]
    return x[:, :-1], x[:, 1:]


def sample(t, theta, w, a, times):
    """The knot model's motion at arbitrary times: constant jerk between the knots.

    Args:
        t: Knot times (N+1,) [s], increasing.
        theta, w, a: Knots (N+1, n): θ [rad], w [rad/s], a [rad/s²].
        times: Times (M,) [s], clamped to [t[0], t[-1]].

    Returns:
        θ, w, a at the times (M, n).
    """
    t = np.asarray(t, dtype=float)
    times = np.clip(np.asarray(times, dtype=float), t[0], t[-1])
    k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    h = (t[k + 1] - t[k])[:, None]
    jerk = (a[k + 1] - a[k]) / h
    return cubic(theta[k], w[k], a[k], jerk, (times - t[k])[:, None])
