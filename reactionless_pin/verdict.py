"""The verdict of the independent check: one gate per promise, each with its bound.

:meth:`~reactionless_pin.trajectory.Trajectory.check` measures a trajectory and
hands every measurement to a :class:`Gate`: what was measured, its figure, the
bound it is held to, and whether it passes. The report's verdict
(:attr:`~reactionless_pin.trajectory.CheckReport.ok`) is that every gate that could
be checked passes; a gate that could not be checked (no collision model, no
recorded start) says so, and why, instead of passing by omission.

The bounds a user may set are the :class:`Tolerances`; the others follow from the
limits (ratios ≤ 1 with :data:`LIMIT_RTOL` for round-off) or from the contract.
Two presets: :meth:`Tolerances.own` for the toolkit's own plans (DESIGN's bounds)
and :meth:`Tolerances.foreign` for a file of another program. Their reasons:

- base rate at the samples, own ≤ 1e-12 rad/s: the planner's knots satisfy
  R(θ) θ̇ = 0 (eq. 2) to round-off (~1e-16 rad/s measured); a file of another
  program, 1e-6 rad/s by default (the paper's own motions reach ~1e-4 rad/s: judge
  them with a bound of their own, ``--base-rate 1e-3``).
- base rate between the samples ≤ 1e-6 rad/s: the cubic interpolation of exactly
  reactionless samples leaves the null space by O(h²) between them (the rate that a
  trajectory controller interpolating the file would turn the base at).
- attitude ≤ 1e-5 rad over the motion: the integral of the rates above over a
  motion of seconds.
- velocities against the positions ≤ 1e-3 rad/s: retimed samples hold velocities
  projected exactly onto the null space, which differ from the positions' derivative
  by what the interpolated path leaves it (≤ 5e-5 rad/s measured on the built-in
  scenarios); the bound catches velocities that contradict the positions, and any
  part of a contradiction that turns the base is caught by the rate between the
  samples (the interpolant uses positions and velocities together).
- base position against the one the fixed COM implies (eq. 4): own ≤ 1e-9 m (the
  same computation, round-off), foreign ≤ 1e-6 m.
- start at rest, start and capture errors ≤ 1e-9 (rad, rad/s): the planner connects
  and ends exactly (steering to round-off, both ends fixed in the optimization).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np
import pinocchio as pin

from .errors import InputError
from .freefloating import symmetrized
from .knots import hermite

#: Relative excess over a limit that counts as round-off: the checks compare sums of
#: samples (finite differences, RNEA torques) with the bounds.
LIMIT_RTOL = 1e-9


@dataclass(frozen=True)
class Tolerances:
    """The bounds of the gates a user may set (see the module docstring for the reasons).

    Attributes:
        base_rate: Base angular rate at the samples [rad/s].
        base_rate_between: Base angular rate between the samples, on the cubic
            Hermite interpolant of the saved positions and velocities [rad/s].
        attitude: Base attitude change over the motion [rad]; also the largest
            difference of the saved base attitude from the integrated one.
        velocity_consistency: Largest difference of the saved velocities from the
            positions' derivative (the cubic Hermite rule over each interval) [rad/s].
        base_position: Largest distance of the saved base position from the one the
            fixed COM implies (eq. 4) [m].
        state: Start at rest [rad/s], start error [rad], capture position [rad] and
            velocity [rad/s] errors.
    """

    base_rate: float = 1e-6
    base_rate_between: float = 1e-6
    attitude: float = 1e-5
    velocity_consistency: float = 1e-3
    base_position: float = 1e-6
    state: float = 1e-9

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(f"tolerance {f.name} = {value!r} must be a positive finite number")

    @classmethod
    def own(cls) -> Tolerances:
        """The toolkit's own plans: DESIGN's bounds (base rate ≤ 1e-12 rad/s at the samples)."""
        return cls(base_rate=1e-12, base_position=1e-9)

    @classmethod
    def foreign(cls) -> Tolerances:
        """A file of another program: the documented defaults."""
        return cls()

    def with_bounds(self, **bounds: float | None) -> Tolerances:
        """These tolerances with the given ones set (None keeps a value)."""
        return replace(self, **{k: v for k, v in bounds.items() if v is not None})

    def to_dict(self) -> dict[str, float]:
        """The bounds by name (as recorded in a plan record)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Tolerances:
        """Tolerances from :meth:`to_dict`'s layout; missing names keep the defaults.

        Raises:
            InputError: An unknown name, or a value that is not a positive number.
        """
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InputError(f"unknown tolerances {unknown}; known: {sorted(known)}")
        return cls(**data)


@dataclass(frozen=True)
class Gate:
    """One promise of a trajectory, measured.

    Attributes:
        key: Identifier, e.g. ``"base_rate_between"`` (the key of ``--json``).
        label: What it measures, e.g. ``"base rate between samples"``.
        value: The measured figure (None: not checked).
        bound: Its bound (a ratio gate's is 1 + round-off).
        unit: Unit of value and bound, e.g. ``"rad/s"``, ``"of limit"``.
        passed: Whether it holds; None when it could not be checked.
        where: Where the figure is attained, e.g. ``"joint4 at t = 1.230 s"``.
        note: Why it was not checked, or how it was measured.
        at_least: The bound is a lower bound (clearance ≥ margin).
    """

    key: str
    label: str
    value: float | None
    bound: float | None
    unit: str
    passed: bool | None
    where: str = ""
    note: str = ""
    at_least: bool = False

    @classmethod
    def at_most(cls, key: str, label: str, value: float, bound: float, unit: str, **more) -> Gate:
        """A gate that holds when ``value ≤ bound``."""
        return cls(key, label, float(value), float(bound), unit, bool(value <= bound), **more)

    @classmethod
    def ratio(cls, key: str, label: str, value: float, **more) -> Gate:
        """A limit gate: |value| / limit ≤ 1 + :data:`LIMIT_RTOL`."""
        return cls.at_most(key, label, value, 1.0 + LIMIT_RTOL, "of limit", **more)

    @classmethod
    def unchecked(cls, key: str, label: str, unit: str, why: str) -> Gate:
        """A gate that could not be checked, and why (said aloud, never passed silently)."""
        return cls(key, label, None, None, unit, None, note=f"not checked ({why})")

    def line(self) -> str:
        """One line of the report: label, figure, bound, verdict."""
        if self.passed is None:
            return f"{self.label:<28} {self.note}"
        relation = "≥" if self.at_least else "≤"
        figure = _figure(self.value, self.unit)
        verdict = "ok" if self.passed else "FAILED"
        where = f"  ({self.where})" if self.where else ""
        note = f"  [{self.note}]" if self.note else ""
        return (
            f"{self.label:<28} {figure:<22} {relation} {_figure(self.bound, self.unit):<20} "
            f"{verdict}{where}{note}"
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-serialisable form."""
        return asdict(self)


def _figure(value: float | None, unit: str) -> str:
    if value is None:
        return "-"
    if unit == "of limit":
        return f"{value:.4f} of limit"
    return f"{value:.3e} {unit}"


# ------------------------------------------------------------------ measurements
#: Fractions of every sample interval where the interpolant is evaluated between the
#: samples: the rate there vanishes at both ends of an interval of exactly reactionless
#: samples and peaks inside it (near the middle for a smooth path).
BETWEEN = (0.25, 0.5, 0.75)


class Hermite:
    """The cubic Hermite interpolant of samples (what a trajectory controller plays
    between them): on [t_k, t_k+1] the cubic with the positions q and velocities qd of
    both ends (:func:`~reactionless_pin.knots.hermite`).

    Args:
        t: Sample times (K,) [s], increasing.
        q: Positions (K, n) [rad].
        qd: Velocities (K, n) [rad/s].
    """

    def __init__(self, t: np.ndarray, q: np.ndarray, qd: np.ndarray):
        self.t, self.q, self.qd = (np.asarray(x, float) for x in (t, q, qd))

    def __call__(self, times: np.ndarray, nu: int = 0) -> np.ndarray:
        """Positions (nu 0) [rad] or velocities (nu 1) [rad/s] (M, n) at ``times`` (M,) [s]
        (a time past an end: the cubic of the nearest interval, extended)."""
        t, times = self.t, np.asarray(times, float)
        k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
        h = (t[k + 1] - t[k])[:, None]
        s = (times - t[k])[:, None] / h
        theta, theta_dot = hermite(self.q[k], self.qd[k], self.q[k + 1], self.qd[k + 1], h, s)
        return theta if nu == 0 else theta_dot


def interpolant(t: np.ndarray, q: np.ndarray, qd: np.ndarray) -> Hermite:
    """The cubic Hermite interpolant of the samples: positions q [rad] and velocities qd
    [rad/s] at the times t [s] (:class:`Hermite`)."""
    return Hermite(t, q, qd)


def between_times(t: np.ndarray, fractions: tuple[float, ...] = BETWEEN) -> np.ndarray:
    """Times [s] at the given fractions of every interval, interval by interval (K·m,)."""
    dt = np.diff(t)
    return (t[:-1, None] + dt[:, None] * np.asarray(fractions)[None, :]).ravel()


def base_rates(robot, joint_names: list[str], q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Base angular velocity (N, 3) [rad/s, base frame] at zero momentum.

    From the generalized momentum of the base, ``M_bb v_b + M_bθ θ̇ = 0`` with M the
    CRBA mass matrix (free floating, no external force), independently of the reaction
    matrix the planner uses. The base block in the base frame does not depend on the
    base pose, so the base is placed at the origin.

    Args:
        robot: The robot (its joints are ``joint_names``).
        joint_names: Column order of q and qd.
        q: Joint positions (N, n) [rad].
        qd: Joint velocities (N, n) [rad/s].
    """
    model, data = robot.model, robot.data
    idx = np.array([model.joints[model.getJointId(n)].idx_v for n in joint_names])
    out = np.empty((len(q), 3))
    for j in range(len(q)):
        M = symmetrized(pin.crba(model, data, robot.configuration(q[j])))
        out[j] = -np.linalg.solve(M[:6, :6], M[:6, idx] @ qd[j])[3:6]
    return out


def integrated_attitudes(t: np.ndarray, omega: np.ndarray) -> np.ndarray:
    """Base rotations (N, 3, 3) from t[0], integrating ω (body frame) [rad/s] over t [s]
    (the exponential of the mean rate over every step: second order)."""
    rot = np.empty((t.size, 3, 3))
    rot[0] = np.eye(3)
    for j in range(t.size - 1):
        step = pin.exp3(0.5 * (omega[j] + omega[j + 1]) * (t[j + 1] - t[j]))
        rot[j + 1] = rot[j] @ step
    return rot


def rotation_angles(rot: np.ndarray) -> np.ndarray:
    """Angles [rad] of rotation matrices (N, 3, 3)."""
    return np.array([np.linalg.norm(pin.log3(r)) for r in rot])


def velocity_residual(t: np.ndarray, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray):
    """|Δq − h/2 (qd_k + qd_k+1) − h²/12 (qdd_k − qdd_k+1)| / h (N−1, n) [rad/s].

    The cubic Hermite rule: zero for a cubic between the samples (the planner's
    constant-jerk knots), so it measures how far the saved velocities are from the
    positions' derivative.
    """
    h = np.diff(t)[:, None]
    rule = h / 2 * (qd[1:] + qd[:-1]) + h**2 / 12 * (qdd[:-1] - qdd[1:])
    return np.abs(np.diff(q, axis=0) - rule) / h


def acceleration_residual(t: np.ndarray, qd: np.ndarray, qdd: np.ndarray) -> np.ndarray:
    """|Δqd − h/2 (qdd_k + qdd_k+1)| / h (N−1, n) [rad/s²].

    Zero for an acceleration linear between the samples (constant jerk); at most
    3/4 j h for one whose jerk is bounded by j between the samples, with a jump at a
    sample that the finite-difference jerk allows (≤ j h; a retimed sample at a
    segment boundary holds the acceleration of the segment that starts there). The
    check bounds it by j h.
    """
    h = np.diff(t)[:, None]
    return np.abs(np.diff(qd, axis=0) - h / 2 * (qdd[1:] + qdd[:-1])) / h


def between_rates(
    robot, joint_names: list[str], t, q, qd, fractions: tuple[float, ...] = BETWEEN
) -> tuple[np.ndarray, np.ndarray]:
    """The base angular velocity between the samples: (times (K·m,) [s], ω (K·m, 3)
    [rad/s, base frame]) on the cubic Hermite interpolant of q, qd at the given fractions
    of every interval, interval by interval (:func:`between_times`, :func:`base_rates`)."""
    times = between_times(t, fractions)
    spline = interpolant(t, q, qd)
    return times, base_rates(robot, joint_names, spline(times), spline(times, 1))


def interval_rates(robot, joint_names: list[str], t, q, qd) -> np.ndarray:
    """Largest |ω| component [rad/s] of every interval (N−1,) at the :data:`BETWEEN`
    fractions (:func:`between_rates`): what the gate of the base rate between the samples
    measures, interval by interval."""
    _, omega = between_rates(robot, joint_names, t, q, qd)
    return np.abs(omega).max(axis=1).reshape(len(t) - 1, len(BETWEEN)).max(axis=1)
