"""Trajectories: the ``.npz`` contract, save/load, and an independent check.

The file contract (DESIGN.md): ``t`` (N,) strictly increasing from 0 with
spacing ≤ 0.01 s; ``q``, ``qd``, ``qdd`` (N, n) in ``joint_names`` order;
``base`` (N, 7) position [m] and quaternion (qx, qy, qz, qw); ``joint_names``
(n,); ``meta`` a JSON string, the :class:`~reactionless_pin.record.PlanRecord`
(``Trajectory.record``). Time runs forward: rest at ``t[0]``, capture at
``t[-1]``.

A file written by another program needs only ``t``, ``q`` and ``joint_names``
(:data:`REQUIRED_KEYS`): a missing ``qd`` or ``qdd`` is computed by finite
differences, a missing ``base`` from the fixed COM, and a missing ``meta`` is an
empty record; :attr:`Trajectory.notes` says what was computed and which metadata
keys were ignored, and :meth:`Trajectory.check` reports it.

:meth:`Trajectory.check` verifies a trajectory *independently of the code that
planned it*: the base twist is recomputed from the full momentum equations
(the 6×6 base block of the CRBA mass matrix), not from
:meth:`SpaceRobot.reaction_matrix`; limits are checked on finite differences of
the saved samples.
"""

from __future__ import annotations

import zipfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import TrajectoryFileError
from .files import atomic_write
from .freefloating import FreeFloatingModel, affine_torques
from .knots import Motion
from .limits import Limits
from .record import PlanRecord, check_joints
from .verdict import (
    LIMIT_RTOL,
    Gate,
    Tolerances,
    acceleration_residual,
    base_rates,
    between_rates,
    between_times,
    integrated_attitudes,
    interpolant,
    rotation_angles,
    velocity_residual,
)

#: Largest sample spacing the contract allows [s].
MAX_SPACING = 0.01
#: Keys every trajectory file has; the others (``qd``, ``qdd``, ``base``, ``meta``) may
#: be missing in a file another program wrote.
REQUIRED_KEYS = ("t", "q", "joint_names")
_KEYS = ("t", "q", "qd", "qdd", "base", "joint_names", "meta")

#: What :attr:`Trajectory.notes` says of a key that a file lacked and that was computed.
DERIVED = {
    "qd": "qd is not in the file: computed from q as the derivative of the cubic spline "
    "through the samples (not-a-knot ends; scipy.interpolate.CubicSpline)",
    "qdd": "qdd is not in the file: computed as the second derivative of the cubic spline "
    "through q if qd is computed too, else from qd by finite differences (second-order "
    "central, one-sided at the ends; numpy.gradient)",
    "base": "base is not in the file: recomputed from the fixed centre of mass (eq. 4; the "
    "recorded COM, else the base at the origin at t = 0), the base attitude held",
}


@dataclass
class Trajectory:
    """A sampled joint trajectory with the base pose it implies.

    Attributes:
        t: Sample times (N,) [s], from 0.
        q: Joint positions (N, n) [rad].
        qd: Joint velocities (N, n) [rad/s].
        qdd: Joint accelerations (N, n) [rad/s²].
        base: Base pose (N, 7): position [m, world] and quaternion (qx, qy, qz, qw).
        joint_names: Joint names, column order of q.
        record: Where the trajectory comes from (robot, limits, start, capture,
            scenario, settings, ...); stored as ``meta``.
        derived: Keys of :data:`DERIVED` the file lacked, computed on loading.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    base: np.ndarray
    joint_names: list[str]
    record: PlanRecord = field(default_factory=PlanRecord)
    derived: tuple[str, ...] = ()

    def __post_init__(self):
        if not isinstance(self.record, PlanRecord):
            raise TypeError(
                f"record must be a PlanRecord, got {type(self.record).__name__} "
                f"(PlanRecord.from_json reads the dict layout)"
            )

    @property
    def notes(self) -> list[str]:
        """What the file did not say: the keys computed on loading, the metadata ignored."""
        notes = [DERIVED[key] for key in self.derived]
        if self.record.unknown_keys:
            notes.append(
                f"metadata keys this toolkit does not read are ignored: "
                f"{', '.join(self.record.unknown_keys)}"
            )
        return notes

    @property
    def duration(self) -> float:
        """Time from rest to capture [s]."""
        return float(self.t[-1] - self.t[0])

    @classmethod
    def from_knots(
        cls,
        robot,
        t: np.ndarray,
        theta: np.ndarray,
        theta_dot: np.ndarray,
        theta_ddot: np.ndarray,
        com: np.ndarray,
        record: PlanRecord | dict | None = None,
    ) -> Trajectory:
        """Build a trajectory; the base position follows from the fixed COM (eq. 4).

        Args:
            robot: The robot.
            t: Times (N,) [s], from 0.
            theta: Joint positions (N, n) [rad].
            theta_dot: Joint velocities (N, n) [rad/s].
            theta_ddot: Joint accelerations (N, n) [rad/s²].
            com: System COM (3,) [m, world].
            record: The plan record, or a dict in its JSON layout (read by
                :meth:`PlanRecord.from_json`).

        Raises:
            TrajectoryFileError: ``record`` is a dict with a malformed known key.
        """
        if not isinstance(record, PlanRecord):
            record = PlanRecord.from_json(record or {})
        base = base_poses(robot, theta, com)
        return cls(
            np.asarray(t, float),
            np.asarray(theta, float),
            np.asarray(theta_dot, float),
            np.asarray(theta_ddot, float),
            base,
            list(robot.joint_names),
            record,
        )

    @classmethod
    def from_motion(
        cls, robot, motion: Motion, com: np.ndarray, record: PlanRecord | None = None
    ) -> Trajectory:
        """:meth:`from_knots` of a forward-time :class:`~reactionless_pin.knots.Motion`."""
        return cls.from_knots(robot, motion.t, motion.theta, motion.w, motion.a, com, record)

    def motion(self) -> Motion:
        """The samples as a :class:`~reactionless_pin.knots.Motion` (t, q, qd, qdd)."""
        return Motion(self.t, self.q, self.qd, self.qdd)

    def com(self, robot) -> np.ndarray:
        """System COM (3,) [m, world] (fixed): the recorded one, else from the first sample."""
        if self.record.com is not None:
            return np.asarray(self.record.com, float)
        return self.base[0, :3] + robot.com_offset(self.q[0])

    # -------------------------------------------------------------- file I/O
    def save(self, path: str | Path) -> Path:
        """Write the ``.npz`` file atomically (no partial file on failure)."""
        self.validate("<memory>")
        arrays = {
            "t": self.t,
            "q": self.q,
            "qd": self.qd,
            "qdd": self.qdd,
            "base": self.base,
            "joint_names": np.array(self.joint_names, dtype=str),
            "meta": np.array(self.record.to_json()),
        }
        return atomic_write(path, lambda handle: np.savez(handle, **arrays))

    @classmethod
    def load(cls, path: str | Path, robot=None) -> Trajectory:
        """Read and validate a trajectory file.

        Args:
            path: The ``.npz`` file.
            robot: The robot; needed only when the file has no ``base``, which is
                then recomputed from the COM (see :func:`open_trajectory`, which
                finds the robot itself).

        Raises:
            TrajectoryFileError: The file is missing, unreadable, or violates the
                contract (the message names the key and the rule), or has no
                ``base`` and no robot is given.
            InputError: The robot's joints are not the file's.
        """
        arrays, record = _read(Path(path))
        return cls.from_samples(
            arrays["t"],
            arrays["q"],
            [str(s) for s in arrays["joint_names"]],
            qd=arrays.get("qd"),
            qdd=arrays.get("qdd"),
            base=arrays.get("base"),
            record=record,
            robot=robot,
            where=str(path),
        )

    @classmethod
    def from_samples(
        cls,
        t: np.ndarray,
        q: np.ndarray,
        joint_names: list[str],
        *,
        qd: np.ndarray | None = None,
        qdd: np.ndarray | None = None,
        base: np.ndarray | None = None,
        record: PlanRecord | None = None,
        robot=None,
        where: str = "<memory>",
    ) -> Trajectory:
        """A validated trajectory from samples, computing what is missing (:data:`DERIVED`).

        Args:
            t: Times (N,) [s].
            q: Joint positions (N, n) [rad], columns in ``joint_names`` order.
            joint_names: The n joint names.
            qd: Joint velocities (N, n) [rad/s]; None: finite differences of q.
            qdd: Joint accelerations (N, n) [rad/s²]; None: finite differences of qd.
            base: Base poses (N, 7); None: from the fixed COM, which needs ``robot``.
            record: The plan record; an empty one if None.
            robot: The robot (its joints must be ``joint_names``, in order).
            where: The source, for messages.

        Raises:
            TrajectoryFileError: A contract rule is broken (named), or ``base`` is
                None and no robot is given.
            InputError: The robot's joints are not ``joint_names``.
        """
        record = record if record is not None else PlanRecord()
        t, q = np.asarray(t, dtype=float), np.asarray(q, dtype=float)
        given = {"qd": qd, "qdd": qdd, "base": base}
        derived = tuple(key for key, value in given.items() if value is None)
        # Placeholders of the right shape, so that validating names q's own faults first.
        placeholder = {"qd": np.zeros_like(q), "qdd": np.zeros_like(q)}
        placeholder["base"] = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (t.size, 1))
        arrays = {
            key: placeholder[key] if value is None else np.asarray(value, dtype=float)
            for key, value in given.items()
        }
        traj = cls(t, q, arrays["qd"], arrays["qdd"], arrays["base"], joint_names, record, derived)
        traj.validate(where)
        if not derived:
            return traj
        if "base" in derived and robot is None:
            raise TrajectoryFileError(
                where,
                "base",
                "is missing, and no robot is given to recompute it from the COM; "
                "pass the robot (--robot URDF)",
            )
        if "qd" in derived:
            # The cubic spline: exact for the planner's C² piecewise cubics but near the
            # ends (whose error decays by 2 - √3 an interval), O(h⁴) for a smooth motion.
            from scipy.interpolate import CubicSpline  # 0.3 s to import: only for such files

            spline = CubicSpline(t, q, axis=0)
            traj.qd = spline(t, 1)
            if "qdd" in derived:
                traj.qdd = spline(t, 2)
        elif "qdd" in derived:
            edge = 2 if t.size >= 3 else 1
            traj.qdd = np.gradient(traj.qd, t, axis=0, edge_order=edge)
        if "base" in derived:
            check_joints(robot, joint_names)
            com = record.com if record.com is not None else robot.com_offset(q[0])
            traj.base = base_poses(robot, q, np.asarray(com, dtype=float))
        traj.validate(where)
        return traj

    def validate(self, where: str) -> None:
        """Check the contract; raise :class:`TrajectoryFileError` naming the rule broken."""
        t = self.t
        if t.ndim != 1 or t.size < 2:
            raise TrajectoryFileError(where, "t", "must be 1-D with at least 2 samples")
        N, n = t.size, len(self.joint_names)
        for key, width in (("q", n), ("qd", n), ("qdd", n), ("base", 7)):
            arr = getattr(self, key)
            if arr.shape != (N, width):
                raise TrajectoryFileError(
                    where, key, f"has shape {arr.shape}, expected ({N}, {width})"
                )
        for key in ("t", "q", "qd", "qdd", "base"):
            if not np.all(np.isfinite(getattr(self, key))):
                raise TrajectoryFileError(where, key, "contains NaN or inf")
        if abs(t[0]) > 1e-12:
            raise TrajectoryFileError(where, "t", f"must start at 0, starts at {t[0]}")
        dt = np.diff(t)
        if np.any(dt <= 0):
            raise TrajectoryFileError(where, "t", "must be strictly increasing")
        if dt.max() > MAX_SPACING + 1e-9:
            raise TrajectoryFileError(
                where, "t", f"sample spacing {dt.max():.4g} s exceeds {MAX_SPACING} s; resample"
            )
        if len(set(self.joint_names)) != n:
            raise TrajectoryFileError(where, "joint_names", "has duplicates")
        if any("\x00" in str(name) for name in self.joint_names):
            # numpy's fixed-width strings drop trailing NULs: the file would name other joints.
            raise TrajectoryFileError(where, "joint_names", "must not contain NUL characters")

    # ----------------------------------------------------------------- check
    def tolerances(self) -> Tolerances:
        """The verdict's bounds for this file: the recorded ones, else the toolkit's own
        (:meth:`Tolerances.own`) for a file it planned or retimed, else the defaults for a
        file of another program (:meth:`Tolerances.foreign`)."""
        record = self.record
        if record.tolerances is not None:
            return Tolerances.from_dict(record.tolerances)
        if record.knot_spacing is not None or record.time_scaling is not None:
            return Tolerances.own()
        return Tolerances.foreign()

    def check(
        self,
        robot,
        *,
        limits: Limits | None = None,
        start: np.ndarray | None = None,
        capture: tuple[np.ndarray, np.ndarray] | None = None,
        collision=None,
        tolerances: Tolerances | None = None,
        unchecked_clearance: str = "no scenario; give --scenario",
    ) -> CheckReport:
        """Verify the trajectory against the physics and the limits: the verdict.

        Every promise is a gate (:class:`~reactionless_pin.verdict.Gate`) and the
        report is ok only if every gate that could be checked holds. Computed from the
        saved positions, not trusted from the saved derivatives: the base twist from
        the full momentum equations (the CRBA base block, independently of the
        reaction matrix the planner uses) at the samples and on the cubic Hermite
        interpolant between them; the velocities and accelerations against the
        positions' finite differences; the base pose against the one the joint motion
        implies (the fixed COM, eq. 4, and the integrated attitude); every limit on the
        saved derivatives and on the finite differences, leaving rest included; the
        start and capture states; the clearance at the samples and between them.

        Args:
            robot: The robot; its joint names must match the file's.
            limits: Limits to check; the record's if None.
            start: Start configuration [rad]; the record's if None.
            capture: Capture (θ [rad], θ̇ [rad/s]); the record's if None.
            collision: Optional :class:`~reactionless_pin.collision.CollisionModel`;
                without one the clearance gate is reported as not checked.
            tolerances: The gates' bounds; :meth:`tolerances` if None.
            unchecked_clearance: Why the clearance is not checked when
                ``collision`` is None (said in the report).

        Returns:
            The report.

        Raises:
            InputError: The robot does not match the file's joints, or no limits
                are given or recorded.
        """
        self.match_robot(robot)
        limits = limits or self.record.limits(robot)
        tol = tolerances or self.tolerances()
        motion = _MotionMeasures.of(self, robot)
        gates = [
            *self._reaction_gates(motion, tol),
            *self._consistency_gates(limits, tol),
            *self._base_gates(robot, motion, tol),
            *self._limit_gates(robot, limits),
            *self._state_gates(start, capture, tol),
        ]
        clearance, pair = self._clearance_gate(robot, collision, unchecked_clearance)
        return CheckReport.of(self, motion, [*gates, clearance], tol, pair)

    def _reaction_gates(self, motion: _MotionMeasures, tol: Tolerances) -> list[Gate]:
        """The base rate at the samples and between them, and the attitude change."""
        at, between = motion.rate_at, motion.rate_between
        k, j = int(np.argmax(at)), int(np.argmax(between))
        return [
            Gate.at_most(
                "base_rate",
                "base rate at samples",
                at[k],
                tol.base_rate,
                "rad/s",
                where=f"t = {self.t[k]:.3f} s",
            ),
            Gate.at_most(
                "base_rate_between",
                "base rate between samples",
                between[j],
                tol.base_rate_between,
                "rad/s",
                where=f"t = {motion.t_between[j]:.3f} s",
                note="Hermite interpolant, 1/4 1/2 3/4 of each interval",
            ),
            Gate.at_most(
                "attitude",
                "attitude change",
                motion.attitude_change,
                tol.attitude,
                "rad",
                note="largest over the motion",
            ),
        ]

    def _consistency_gates(self, limits: Limits, tol: Tolerances) -> list[Gate]:
        """The saved qd against q and qdd against qd (not applicable to what the file
        lacked and was computed)."""
        gates = []
        if "qd" in self.derived:
            gates.append(Gate.unchecked("qd_consistency", "qd against q", "rad/s", "qd computed"))
        else:
            res = velocity_residual(self.t, self.q, self.qd, self.qdd)
            gates.append(
                Gate.at_most(
                    "qd_consistency",
                    "qd against q",
                    res.max(),
                    tol.velocity_consistency,
                    "rad/s",
                    where=self._where(res, interval=True),
                    note="cubic Hermite rule",
                )
            )
        if "qdd" in self.derived:
            gates.append(Gate.unchecked("qdd_consistency", "qdd against qd", "", "qdd computed"))
        else:
            h = np.diff(self.t)[:, None]
            res = acceleration_residual(self.t, self.qd, self.qdd) / (limits.jerk * h)
            gates.append(
                Gate.at_most(
                    "qdd_consistency",
                    "qdd against qd",
                    res.max(),
                    1.0 + LIMIT_RTOL,
                    "of j_max h",
                    where=self._where(res, interval=True),
                    note="trapezoid rule",
                )
            )
        return gates

    def _base_gates(self, robot, motion: _MotionMeasures, tol: Tolerances) -> list[Gate]:
        """The saved base position against the fixed COM and its attitude against the
        integrated one (not applicable if the base was computed)."""
        gates = []
        if "base" in self.derived:
            why = "base computed from the COM"
            gates.append(Gate.unchecked("base_position", "base position", "m", why))
            gates.append(Gate.unchecked("base_attitude", "base attitude", "rad", why))
            return gates
        com = self.com(robot)
        saved = _rotations(self.base[:, 3:7])
        expected = np.array(
            [com - r @ robot.com_offset(q) for r, q in zip(saved, self.q, strict=True)]
        )
        error = np.linalg.norm(self.base[:, :3] - expected, axis=1)
        relative = np.einsum("ji,njk->nik", saved[0], saved)
        mismatch = rotation_angles(np.einsum("nji,njk->nik", motion.attitudes, relative))
        k, j = int(np.argmax(error)), int(np.argmax(mismatch))
        gates.append(
            Gate.at_most(
                "base_position",
                "base position",
                error[k],
                tol.base_position,
                "m",
                where=f"t = {self.t[k]:.3f} s",
                note="vs the fixed COM, eq. 4",
            )
        )
        gates.append(
            Gate.at_most(
                "base_attitude",
                "base attitude",
                mismatch[j],
                tol.attitude,
                "rad",
                where=f"t = {self.t[j]:.3f} s",
                note="vs the integrated attitude",
            )
        )
        return gates

    def _limit_gates(self, robot, limits: Limits) -> list[Gate]:
        """Velocity, acceleration, jerk (saved and finite differences, leaving rest
        included), joint position limits and joint torques."""
        dt = np.diff(self.t)[:, None]
        rest = np.zeros((1, len(self.joint_names)))
        velocity = np.vstack([np.abs(self.qd), np.abs(np.diff(self.q, axis=0)) / dt])
        # At rest before t = 0: the velocity and the acceleration jump from 0 there.
        acc_fd = np.diff(np.vstack([rest, self.qd]), axis=0) / np.vstack([dt[:1], dt])
        jerk_fd = np.diff(np.vstack([rest, self.qdd]), axis=0) / np.vstack([dt[:1], dt])
        acceleration = np.vstack([np.abs(self.qdd), np.abs(acc_fd)])
        excess = np.maximum(limits.lower - self.q, self.q - limits.upper).max(initial=0.0)
        gates = [
            self._ratio_gate("velocity", "velocity", velocity / limits.velocity),
            self._ratio_gate("acceleration", "acceleration", acceleration / limits.acceleration),
            self._ratio_gate("jerk", "jerk (finite differences)", np.abs(jerk_fd) / limits.jerk),
            Gate.at_most(
                "joint_limits",
                "joint position limits",
                max(excess, 0.0),
                1e-12,
                "rad",
                note="excess beyond the limits",
            ),
        ]
        peak, joint = self._effort_peak(robot, limits)
        if peak is None:
            gates.append(
                Gate.unchecked("effort", "joint torque", "of limit", "no effort limit given")
            )
        else:
            gates.append(Gate.ratio("effort", "joint torque", peak, where=str(joint)))
        return gates

    def _ratio_gate(self, key: str, label: str, ratios: np.ndarray) -> Gate:
        """A limit gate on stacked ratios (rows: samples, then finite differences)."""
        j = int(np.argmax(ratios.max(axis=0)))
        return Gate.ratio(key, label, float(ratios.max()), where=self.joint_names[j])

    def _state_gates(
        self,
        start: np.ndarray | None,
        capture: tuple[np.ndarray, np.ndarray] | None,
        tol: Tolerances,
    ) -> list[Gate]:
        """At rest at the start; start and capture errors when known."""
        start_error, capture_error = self._end_errors(start, capture)
        gates = [
            Gate.at_most(
                "start_rest",
                "start at rest",
                np.abs(self.qd[0]).max(),
                tol.state,
                "rad/s",
                note="|qd| at t = 0",
            )
        ]
        if start_error is None:
            gates.append(Gate.unchecked("start_error", "start error", "rad", _NO_STATE))
        else:
            gates.append(Gate.at_most("start_error", "start error", start_error, tol.state, "rad"))
        if capture_error is None:
            for key, label, unit in _CAPTURE_GATES:
                gates.append(Gate.unchecked(key, label, unit, _NO_STATE))
        else:
            for (key, label, unit), value in zip(_CAPTURE_GATES, capture_error, strict=True):
                gates.append(Gate.at_most(key, label, value, tol.state, unit))
        return gates

    def _clearance_gate(self, robot, collision, why: str) -> tuple[Gate, tuple[str, str] | None]:
        """The smallest clearance at the samples and at the interpolant's midpoints, and the
        pair attaining it (None without a collision model)."""
        if collision is None:
            return Gate.unchecked("clearance", "clearance", "m", why), None
        mid = interpolant(self.t, self.q, self.qd)(between_times(self.t, (0.5,)))
        states = np.empty((2 * self.t.size - 1, self.q.shape[1]))
        states[0::2], states[1::2] = self.q, mid
        worst = collision.min_clearance(states, self.com(robot))
        t_worst = 0.5 * (self.t[(worst.sample) // 2] + self.t[(worst.sample + 1) // 2])
        value = float(worst.distance)
        gate = Gate(
            "clearance",
            "clearance",
            value,
            float(collision.margin),
            "m",
            bool(value >= collision.margin),
            where=f"{' / '.join(worst.pair)} at t = {t_worst:.3f} s",
            note="samples and midpoints",
            at_least=True,
        )
        return gate, tuple(worst.pair)

    def _where(self, values: np.ndarray, *, interval: bool = False) -> str:
        """Joint and time of the largest entry of (N or N-1, n) values."""
        k, j = np.unravel_index(int(np.argmax(values)), values.shape)
        t = 0.5 * (self.t[k] + self.t[k + 1]) if interval else self.t[k]
        return f"{self.joint_names[j]} at t = {t:.3f} s"

    def effort_ratio(self, robot, limits: Limits) -> float | None:
        """Largest |τ|/τ_max over the samples (None without effort limits).

        The joint torques of the free-floating robot at zero momentum: RNEA's joint
        rows with the base in free fall (:func:`~reactionless_pin.freefloating.affine_torques`).
        """
        return self._effort_peak(robot, limits)[0]

    def _effort_peak(self, robot, limits: Limits) -> tuple[float | None, str | None]:
        """(largest |τ|/τ_max, the joint where it occurs); (None, None) without limits."""
        if not np.isfinite(limits.effort).any():
            return None, None
        tau = affine_torques(FreeFloatingModel(robot), self.com(robot), self.q, self.qd, self.qdd)
        ratios = np.abs(tau) / limits.effort
        k, j = np.unravel_index(int(np.argmax(ratios)), ratios.shape)
        return float(ratios[k, j]), self.joint_names[j]

    def _end_errors(
        self, start: np.ndarray | None, capture: tuple[np.ndarray, np.ndarray] | None
    ) -> tuple[float | None, tuple[float, float] | None]:
        """Distances [max-norm] of the first sample to the start [rad] and of the last to
        the capture state (position [rad], velocity [rad/s]); given, else recorded; None
        if neither."""
        record = self.record
        if start is None and record.start is not None:
            start = np.asarray(record.start, float)
        if capture is None and record.capture is not None:
            cap = record.capture
            capture = (np.asarray(cap.theta, float), np.asarray(cap.theta_dot, float))
        start_error = None if start is None else float(np.abs(self.q[0] - start).max())
        capture_error = None
        if capture is not None:
            capture_error = (
                float(np.abs(self.q[-1] - capture[0]).max()),
                float(np.abs(self.qd[-1] - capture[1]).max()),
            )
        return start_error, capture_error

    def base_angular_velocity(self, robot) -> np.ndarray:
        """Base angular velocity (N, 3) [rad/s, base frame] from the CRBA momentum equations
        (:func:`~reactionless_pin.verdict.base_rates`)."""
        self.match_robot(robot)
        return base_rates(robot, self.joint_names, self.q, self.qd)

    def match_robot(self, robot) -> None:
        """Raise :class:`InputError` unless the robot has exactly the file's joints, in order."""
        check_joints(robot, self.joint_names)


def base_poses(robot, theta: np.ndarray, com: np.ndarray) -> np.ndarray:
    """Base poses (N, 7) with the COM fixed at ``com`` [m] (eq. 4), the attitude the identity."""
    base = np.zeros((len(theta), 7))
    base[:, 6] = 1.0
    for j, th in enumerate(theta):
        base[j, :3] = robot.base_position(th, com)
    return base


def open_trajectory(path: str | Path, urdf: str | Path | None = None):
    """A trajectory file and its robot: ``urdf`` if given, else the one the file records.

    The robot is found before the samples are completed, so that a file without
    ``base`` (another program's) gets it recomputed from the COM.

    Args:
        path: The ``.npz`` file.
        urdf: URDF path or built-in robot name overriding the record.

    Returns:
        ``(trajectory, robot)``; the robot has the recorded planar flag.

    Raises:
        TrajectoryFileError: The file violates the contract.
        InputError: No URDF is given or recorded, or the robot's joints are not the file's.
        RobotError: The URDF does not load.
    """
    arrays, record = _read(Path(path))
    names = [str(s) for s in arrays["joint_names"]]
    robot = record.robot(urdf, joints=names, where=str(path))
    traj = Trajectory.from_samples(
        arrays["t"],
        arrays["q"],
        names,
        qd=arrays.get("qd"),
        qdd=arrays.get("qdd"),
        base=arrays.get("base"),
        record=record,
        robot=robot,
        where=str(path),
    )
    return traj, robot


def _read(path: Path) -> tuple[dict[str, np.ndarray], PlanRecord]:
    """The arrays of a trajectory file (optional keys absent) and its record.

    Raises:
        TrajectoryFileError: The file is missing or unreadable, lacks a required key,
            holds a member that is not a numeric array, or malformed metadata.
    """
    if not path.is_file():
        raise TrajectoryFileError(path, "", "does not exist; give the path of a trajectory file")
    if not zipfile.is_zipfile(path):
        raise TrajectoryFileError(
            path,
            "",
            "is not an .npz file (a zip archive of .npy arrays, as numpy.savez writes); give a "
            "trajectory file written by `reactionless plan` or numpy.savez",
        )
    try:
        # Our own handle: numpy leaves the file open when the zip is corrupt.
        with path.open("rb") as handle, np.load(handle, allow_pickle=False) as data:
            missing = [k for k in REQUIRED_KEYS if k not in data.files]
            if missing:
                raise TrajectoryFileError(
                    path,
                    "",
                    f"missing keys {missing}; a trajectory file has {list(REQUIRED_KEYS)} "
                    f"(and optionally qd, qdd, base, meta)",
                )
            arrays = {k: data[k] for k in _KEYS if k in data.files}
    except TrajectoryFileError:
        raise
    except Exception as exc:
        why = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise TrajectoryFileError(path, "", f"is not a readable .npz file: {why}") from exc
    for key, value in arrays.items():
        # numpy hands back the raw bytes of a member that is not a .npy array.
        if not isinstance(value, np.ndarray):
            raise TrajectoryFileError(path, key, "is not a .npy array")
        if key not in ("joint_names", "meta") and value.dtype.kind not in "biuf":
            raise TrajectoryFileError(
                path, key, f"must be a real numeric array, got dtype {value.dtype}"
            )
    names = arrays["joint_names"]
    if names.dtype.kind not in "US" or names.ndim != 1:
        raise TrajectoryFileError(path, "joint_names", "must be a 1-D array of strings")
    meta = str(arrays.pop("meta")[()]) if "meta" in arrays else "{}"
    return arrays, PlanRecord.from_json(meta, where=str(path))


_NO_STATE = "none recorded; give --scenario"
_CAPTURE_GATES = (
    ("capture_position", "capture position error", "rad"),
    ("capture_velocity", "capture velocity error", "rad/s"),
)
#: The gates of the limits (:attr:`CheckReport.limits_ok`).
LIMIT_GATES = ("velocity", "acceleration", "jerk", "joint_limits", "effort")


@dataclass(frozen=True)
class _MotionMeasures:
    """The base motion a trajectory implies: rates at and between the samples, attitudes.

    Attributes:
        rate_at: Largest |ω| component at every sample (N,) [rad/s].
        rate_between: The same at every interpolant point (K,) [rad/s].
        t_between: Times of the interpolant points (K,) [s].
        rate_xyz: Largest |ω| per base axis over the samples (3,) [rad/s].
        attitudes: Integrated base rotations at the samples (N, 3, 3), from t = 0.
        attitude_change: Largest rotation angle over the samples and points [rad].
    """

    rate_at: np.ndarray
    rate_between: np.ndarray
    t_between: np.ndarray
    rate_xyz: np.ndarray
    attitudes: np.ndarray
    attitude_change: float

    @classmethod
    def of(cls, traj: Trajectory, robot) -> _MotionMeasures:
        """Measure ``traj`` (its robot ``robot``) with the CRBA momentum equations."""
        omega = base_rates(robot, traj.joint_names, traj.q, traj.qd)
        t_between, omega_between = between_rates(robot, traj.joint_names, traj.t, traj.q, traj.qd)
        # Samples and interpolant points in time order, for the attitude.
        times = np.concatenate([traj.t, t_between])
        order = np.argsort(times, kind="stable")
        rotations = integrated_attitudes(times[order], np.vstack([omega, omega_between])[order])
        position = np.empty(times.size, dtype=int)
        position[order] = np.arange(times.size)
        return cls(
            rate_at=np.abs(omega).max(axis=1),
            rate_between=np.abs(omega_between).max(axis=1),
            t_between=t_between,
            rate_xyz=np.abs(omega).max(axis=0),
            attitudes=rotations[position[: traj.t.size]],
            attitude_change=float(rotation_angles(rotations).max()),
        )


def _rotations(quaternions: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of quaternions (N, 4) (qx, qy, qz, qw), normalised."""
    out = np.empty((len(quaternions), 3, 3))
    for j, (x, y, z, w) in enumerate(quaternions):
        out[j] = pin.Quaternion(w, x, y, z).normalized().toRotationMatrix()
    return out


@dataclass
class CheckReport:
    """Result of :meth:`Trajectory.check`: the gates and the figures behind them.

    :attr:`ok` is the verdict: every gate that could be checked holds. The flat
    fields repeat the main figures for scripts (ratios are |value| / limit).
    """

    samples: int
    duration: float
    max_spacing: float
    max_base_rate: float  # rad/s, any axis, at the samples
    base_rate_xyz: list[float]  # rad/s per base axis, at the samples
    max_base_rate_between: float  # rad/s, on the interpolant between the samples
    attitude_change: float  # rad, integrated, largest over the motion
    max_velocity_ratio: float  # saved qd and finite differences of q
    max_acceleration_ratio: float  # saved qdd and finite differences of qd, from rest
    max_jerk_ratio_fd: float  # finite differences of qdd, rest before t=0 included
    max_position_fd_error: float | None  # qd against q, cubic Hermite rule [rad/s]
    limits_ok: bool
    start_speed: float  # max |qd[0]| [rad/s]
    start_acceleration: float  # max |qdd[0]| [rad/s²]
    within_joint_limits: bool
    start_error: float | None = None  # rad
    capture_error: float | None = None  # rad or rad/s
    min_clearance: float | None = None  # m
    clearance_pair: tuple[str, str] | None = None
    collision_free: bool | None = None  # clearance ≥ margin at every sample and midpoint
    max_effort_ratio: float | None = None  # |τ| / effort limit over the samples (None: no limit)
    effort_joint: str | None = None  # the joint of max_effort_ratio
    notes: list[str] = field(default_factory=list)  # Trajectory.notes: what the file lacked
    gates: list[Gate] = field(default_factory=list)
    tolerances: Tolerances = field(default_factory=Tolerances)

    @classmethod
    def of(
        cls,
        traj: Trajectory,
        motion: _MotionMeasures,
        gates: list[Gate],
        tol: Tolerances,
        clearance_pair: tuple[str, str] | None,
    ) -> CheckReport:
        """The report of ``gates`` measured on ``traj``; ``clearance_pair``: the two
        geometries of the smallest clearance (None if it was not checked)."""
        by = {g.key: g for g in gates}
        capture = [by[k].value for k, _, _ in _CAPTURE_GATES]
        clearance = by["clearance"]
        return cls(
            samples=int(traj.t.size),
            duration=traj.duration,
            max_spacing=float(np.diff(traj.t).max()),
            max_base_rate=float(motion.rate_at.max()),
            base_rate_xyz=[float(r) for r in motion.rate_xyz],
            max_base_rate_between=float(motion.rate_between.max()),
            attitude_change=motion.attitude_change,
            max_velocity_ratio=by["velocity"].value,
            max_acceleration_ratio=by["acceleration"].value,
            max_jerk_ratio_fd=by["jerk"].value,
            max_position_fd_error=by["qd_consistency"].value,
            limits_ok=all(by[k].passed is not False for k in LIMIT_GATES),
            start_speed=float(np.abs(traj.qd[0]).max()),
            start_acceleration=float(np.abs(traj.qdd[0]).max()),
            within_joint_limits=bool(by["joint_limits"].passed),
            start_error=by["start_error"].value,
            capture_error=None if capture[0] is None else max(capture),
            min_clearance=clearance.value,
            clearance_pair=clearance_pair,
            collision_free=clearance.passed,
            max_effort_ratio=by["effort"].value,
            effort_joint=by["effort"].where or None,
            notes=traj.notes,
            gates=gates,
            tolerances=tol,
        )

    @property
    def ok(self) -> bool:
        """The verdict: every gate that could be checked holds."""
        return not self.failed

    @property
    def failed(self) -> list[Gate]:
        """The gates that do not hold."""
        return [g for g in self.gates if g.passed is False]

    def gate(self, key: str) -> Gate:
        """The gate of this key, e.g. ``"base_rate_between"``.

        Raises:
            KeyError: No gate has that key (the message lists them).
        """
        for g in self.gates:
            if g.key == key:
                return g
        raise KeyError(f"no gate {key!r}; gates: {', '.join(g.key for g in self.gates)}")

    def reason(self) -> str:
        """The failed gates in one line, e.g. ``"base rate between samples 1.2e-05 rad/s >
        1e-06"``; empty when ok."""
        parts = []
        for g in self.failed:
            relation = "<" if g.at_least else ">"
            unit = "" if g.unit == "of limit" else f" {g.unit}"
            where = f" ({g.where})" if g.where else ""
            parts.append(f"{g.label} {g.value:.4g}{unit} {relation} {g.bound:.4g}{where}")
        return "; ".join(parts)

    def to_dict(self) -> dict:
        """JSON-serialisable dictionary (the gates as a list, with ``ok``)."""
        return {**asdict(self), "ok": self.ok}

    def format(self) -> str:
        """Human-readable report: one line per gate, then the verdict."""
        lines = [
            f"samples           {self.samples} over {self.duration:.3f} s "
            f"(max spacing {self.max_spacing:.4f} s)",
            *(g.line() for g in self.gates),
            *(f"note              {note}" for note in self.notes),
        ]
        verdict = "ok" if self.ok else f"FAILED: {self.reason()}"
        lines.append(f"verdict           {verdict}")
        return "\n".join(lines)
