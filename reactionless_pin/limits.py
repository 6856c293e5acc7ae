"""Per-joint kinematic limits, resolved from a scenario and the robot's URDF."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import InputError

#: Relative amount by which the solvers tighten the rate bounds they are given, so that
#: the exact corrections after a solve (a null-space projection of the velocity, a
#: resampling) can never push a sample past a true limit.
SOLVER_TIGHTENING = 1e-6


@dataclass(frozen=True)
class Limits:
    """Per-joint limits, every array of shape (n,).

    Attributes:
        acceleration: |θ̈| bound [rad/s²] (paper eq. 9).
        jerk: |θ⃛| bound [rad/s³] (paper eq. 10).
        velocity: |θ̇| bound [rad/s]; ``inf`` where none applies.
        lower: Lower position limits [rad]; ``-inf`` where none applies.
        upper: Upper position limits [rad]; ``inf`` where none applies.
        effort: |τ| bound of the joint torques [N m, or N for a prismatic joint];
            ``inf`` where none applies (None when built means none anywhere).
    """

    acceleration: np.ndarray
    jerk: np.ndarray
    velocity: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    effort: np.ndarray | None = None

    def __post_init__(self):
        if self.effort is None:
            object.__setattr__(self, "effort", np.full(self.acceleration.shape, np.inf))

    @classmethod
    def build(
        cls,
        n: int,
        acceleration,
        jerk,
        velocity=None,
        lower=None,
        upper=None,
        effort=None,
    ) -> Limits:
        """Broadcast scalars to n joints and check that every bound is positive.

        Args:
            n: Number of joints.
            acceleration: Scalar or (n,) [rad/s²].
            jerk: Scalar or (n,) [rad/s³].
            velocity: Scalar or (n,) [rad/s]; None means unbounded.
            lower: (n,) [rad]; None means unbounded.
            upper: (n,) [rad]; None means unbounded.
            effort: Scalar or (n,) joint torque bounds [N m]; None means unbounded.

        Raises:
            InputError: A bound has the wrong length, is not finite where it must
                be, or is not positive.
        """

        def per_joint(name, value, default):
            if value is None:
                return np.full(n, default, dtype=float)
            arr = (
                np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
                if np.ndim(value) == 0
                else np.asarray(value, dtype=float)
            )
            if arr.shape != (n,):
                raise InputError(
                    f"limits.{name} has {arr.size} values; give one number or {n} (one per joint)"
                )
            return arr

        acc = per_joint("acceleration", acceleration, np.inf)
        jrk = per_joint("jerk", jerk, np.inf)
        vel = per_joint("velocity", velocity, np.inf)
        for name, arr in (("acceleration", acc), ("jerk", jrk)):
            if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
                raise InputError(f"limits.{name} must be finite and > 0, got {arr.tolist()}")
        eff = per_joint("effort", effort, np.inf)
        for name, arr in (("velocity", vel), ("effort", eff)):
            if np.any(np.isnan(arr)) or np.any(arr <= 0):
                raise InputError(f"limits.{name} must be > 0, got {arr.tolist()}")
        lo = per_joint("lower", lower, -np.inf)
        hi = per_joint("upper", upper, np.inf)
        return cls(acc, jrk, vel, lo, hi, eff)

    @classmethod
    def for_robot(cls, robot, acceleration, jerk, velocity=None, effort=None) -> Limits:
        """Limits with the robot's URDF position limits and, by default, its velocity and
        effort limits (a URDF effort that is missing, 0 or not finite means unbounded)."""
        vel = robot.velocity_limit if velocity is None else velocity
        effort = urdf_effort(robot) if effort is None else effort
        return cls.build(robot.n, acceleration, jerk, vel, robot.lower, robot.upper, effort)

    def tightened(self, fraction: float = SOLVER_TIGHTENING) -> Limits:
        """These limits with the acceleration, jerk and velocity bounds scaled by ``1 - fraction``.

        Position and effort limits are kept. Solvers run on the tightened limits so that the
        true ones hold strictly after their round-off corrections.
        """
        keep = 1.0 - fraction
        return Limits(
            self.acceleration * keep,
            self.jerk * keep,
            self.velocity * keep,
            self.lower,
            self.upper,
            self.effort,
        )


def urdf_effort(robot) -> np.ndarray:
    """The URDF's effort limits (n,) [N m or N]; ``inf`` where none is given (missing, 0 or
    not finite)."""
    limit = np.asarray(robot.effort_limit, dtype=float)
    return np.where(np.isfinite(limit) & (limit > 0), limit, np.inf)
