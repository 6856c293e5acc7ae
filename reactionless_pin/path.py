"""A joint path of the knot model, evaluated anywhere: the interface the time scaling reads.

:class:`PathEvaluator` holds the samples (t, θ, θ̇, θ̈) of a trajectory and evaluates
θ(t) and its derivatives between them (a quintic per interval that matches position,
velocity and acceleration at both ends: the knot model's cubic where the samples are
its knots). :func:`as_path` accepts it or anything with ``t, q, qd, qdd`` (a
:class:`~reactionless_pin.trajectory.Trajectory`). :data:`TorqueMap` is how the time
scaling and its lower bound (:mod:`reactionless_pin.timescale`,
:mod:`reactionless_pin.topp`) read the joint torques along a path.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .errors import InputError
from .knots import defects

#: ``torque``: (θ, θ', θ'') (D, n) along the path -> (P, Q) (D, n), the joint torques of
#: the retimed motion being τ = (P ρ - Q a_r) / ρ³ (like θ_ττ of eq. 16): P = Ā(θ) θ'' +
#: c(θ, θ') and Q = Ā(θ) θ' for torques Ā(θ) θ̈ + c(θ, θ̇) with c quadratic in θ̇ (no
#: gravity) [N m]. Enforced as |τ| ≤ ``limits.effort`` where that is finite.
TorqueMap = Callable[[np.ndarray, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]


class PathEvaluator:
    """θ(t) and its derivatives between the knots of the discrete trajectory model.

    On each knot interval [t_i, t_{i+1}] the path is the quintic Hermite polynomial
    that matches (q, qd, qdd) at both ends. For knots that obey the knot model
    (constant jerk between knots, :mod:`reactionless_pin.knots`) this quintic *is*
    the model's cubic: its u⁴ and u⁵ coefficients vanish, qd is its exact derivative
    and qdd is linear between knots. For knots that do not obey the model it still interpolates all
    given data and is C2 across knots (θ'' continuous, θ''' jumps at knots).

    Args:
        t: Knot times (N,) [s], strictly increasing, N ≥ 2.
        q: Positions (N, n) [rad].
        qd: Velocities (N, n) [rad/s].
        qdd: Accelerations (N, n) [rad/s²].

    Raises:
        InputError: Shapes disagree, values are not finite, or t is not strictly
            increasing.
    """

    def __init__(self, t, q, qd, qdd):
        t = np.asarray(t, dtype=float)
        arrays = [np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, qd, qdd)]
        if t.ndim != 1 or t.size < 2:
            raise InputError(f"path t must be a 1-D array of at least 2 times, got shape {t.shape}")
        for name, x in zip(("q", "qd", "qdd"), arrays, strict=True):
            if x.shape[0] != t.size or x.shape != arrays[0].shape:
                raise InputError(
                    f"path {name} has shape {x.shape}; expected ({t.size}, n) like q "
                    f"{arrays[0].shape}"
                )
        if not all(np.all(np.isfinite(x)) for x in (t, *arrays)):
            raise InputError("path arrays contain NaN or inf")
        h = np.diff(t)
        if np.any(h <= 0):
            i = int(np.argmax(h <= 0))
            raise InputError(f"path t must be strictly increasing; t[{i + 1}] <= t[{i}]")
        self.t = t
        self.q, self.qd, self.qdd = arrays
        H = h[:, None]
        c0, c1, c2 = self.q[:-1], self.qd[:-1], 0.5 * self.qdd[:-1]
        D = self.q[1:] - (c0 + c1 * H + c2 * H**2)
        Dv = self.qd[1:] - (c1 + 2 * c2 * H)
        Da = self.qdd[1:] - 2 * c2
        c3 = (20 * D - 8 * Dv * H + Da * H**2) / (2 * H**3)
        c4 = (-15 * D + 7 * Dv * H - Da * H**2) / H**4
        c5 = (12 * D - 6 * Dv * H + Da * H**2) / (2 * H**5)
        self._coef = np.stack([c0, c1, c2, c3, c4, c5])  # (6, N-1, n), power of u

    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    @property
    def t_start(self) -> float:
        """First knot time [s]."""
        return float(self.t[0])

    @property
    def t_end(self) -> float:
        """Last knot time [s]."""
        return float(self.t[-1])

    @property
    def duration(self) -> float:
        """Duration of the path in its own time [s]."""
        return float(self.t[-1] - self.t[0])

    def model_residual(self) -> float:
        """Largest mismatch of the knots with the knot model (:mod:`reactionless_pin.knots`).

        Returns:
            max over intervals of |e_θ|/h and |e_w|/h [rad/s²] with e_θ, e_w the
            defects of :func:`~reactionless_pin.knots.defects`; round-off for knots of
            the model, where the evaluator is exactly its cubic.
        """
        h = np.diff(self.t)[:, None]
        e_theta, e_w = defects(self.q, self.qd, self.qdd, h)
        return float(max(np.abs(e_theta / h).max(), np.abs(e_w / h).max()))

    def evaluate(self, t, order: int = 2, side: str = "right") -> tuple[np.ndarray, ...]:
        """θ and its time derivatives up to ``order`` at times t.

        Args:
            t: Times (M,) [s] inside [t_start, t_end] (round-off outside is clamped).
            order: Highest derivative, 0..5 (3 = jerk, piecewise constant for knots of
                the model).
            side: At a knot, use the interval to its ``"right"`` or ``"left"`` (only
                matters for the jerk, which jumps at knots).

        Returns:
            ``order + 1`` arrays (M, n): θ [rad], θ' [rad/s], θ'' [rad/s²], θ''' [rad/s³].

        Raises:
            InputError: A time is outside the path.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        span = self.t[-1] - self.t[0]
        if np.any(t < self.t[0] - 1e-9 * span) or np.any(t > self.t[-1] + 1e-9 * span):
            raise InputError(
                f"time outside the path [{self.t[0]:.6g}, {self.t[-1]:.6g}] s: "
                f"[{t.min():.6g}, {t.max():.6g}]"
            )
        t = np.clip(t, self.t[0], self.t[-1])
        idx = np.searchsorted(self.t, t, side=side) - 1
        idx = np.clip(idx, 0, self.t.size - 2)
        u = (t - self.t[idx])[:, None]
        c = self._coef[:, idx]  # (6, M, n)
        out = []
        for d in range(order + 1):
            # d-th derivative of Σ c_p u^p by Horner, with falling-factorial weights.
            acc = np.zeros_like(c[0])
            for p in range(5, d - 1, -1):
                weight = float(np.prod(np.arange(p - d + 1, p + 1)))
                acc = acc * u + weight * c[p]
            out.append(acc)
        return tuple(out)

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """θ, θ', θ'' at times t, each (M, n) (see :meth:`evaluate`)."""
        return self.evaluate(t, order=2)


def as_path(path) -> PathEvaluator:
    """A :class:`PathEvaluator`, or one built from an object with t, q, qd, qdd.

    Raises:
        InputError: ``path`` is neither.
    """
    if isinstance(path, PathEvaluator):
        return path
    if all(hasattr(path, key) for key in ("t", "q", "qd", "qdd")):
        return PathEvaluator(path.t, path.q, path.qd, path.qdd)
    raise InputError(
        f"path must be a PathEvaluator or have t, q, qd, qdd arrays, got {type(path).__name__}"
    )


# ------------------------------------------------------------------------ result
