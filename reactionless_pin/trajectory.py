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

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .errors import TrajectoryFileError
from .files import atomic_write
from .freefloating import FreeFloatingModel, affine_torques
from .limits import Limits
from .record import PlanRecord, check_joints

#: Largest sample spacing the contract allows [s].
MAX_SPACING = 0.01
#: Relative excess over an effort limit that counts as round-off: the torques are
#: recomputed by RNEA from the saved samples, so ~1e-12 relative is their noise.
EFFORT_RTOL = 1e-9
#: Keys every trajectory file has; the others (``qd``, ``qdd``, ``base``, ``meta``) may
#: be missing in a file another program wrote.
REQUIRED_KEYS = ("t", "q", "joint_names")
_KEYS = ("t", "q", "qd", "qdd", "base", "joint_names", "meta")

#: What :attr:`Trajectory.notes` says of a key that a file lacked and that was computed.
DERIVED = {
    "qd": "qd is not in the file: computed from q by finite differences (second-order "
    "central, one-sided at the ends; numpy.gradient)",
    "qdd": "qdd is not in the file: computed from qd by finite differences (second-order "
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

    @property
    def meta(self) -> _DictLayoutWriter:
        """Write access to the record in its dict layout: ``traj.meta.update({...})``.

        For code that still builds the record as a dict (the planner); every
        write goes through :meth:`PlanRecord.from_json`. Read :attr:`record`.
        """
        return _DictLayoutWriter(self)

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
        edge = 2 if t.size >= 3 else 1
        if "qd" in derived:
            traj.qd = np.gradient(q, t, axis=0, edge_order=edge)
        if "qdd" in derived:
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
    def check(
        self,
        robot,
        *,
        limits: Limits | None = None,
        start: np.ndarray | None = None,
        capture: tuple[np.ndarray, np.ndarray] | None = None,
        collision=None,
    ) -> CheckReport:
        """Verify the trajectory against the physics and the limits.

        The base twist at every sample is recomputed from the generalized
        momentum of the base, ``M_bb v_b + M_bθ θ̇ = 0`` with M the CRBA mass
        matrix (zero initial momentum, no external force), independently of the
        reaction matrix used by the planner; the attitude is integrated from it.

        Args:
            robot: The robot; its joint names must match the file's.
            limits: Limits to check; the record's if None.
            start: Start configuration [rad]; the record's if None.
            capture: Capture (θ [rad], θ̇ [rad/s]); the record's if None.
            collision: Optional :class:`~reactionless_pin.collision.CollisionModel`;
                the minimum clearance over the samples and the pair attaining it
                are reported, and a clearance below its margin fails the check.

        Returns:
            The report.

        Raises:
            InputError: The robot does not match the file's joints, or no limits
                are given or recorded.
        """
        self.match_robot(robot)
        limits = limits or self.record.limits(robot)
        report = CheckReport(**self._motion_fields(robot), **self._limit_fields(limits))
        report.max_effort_ratio, report.effort_joint = self._effort_peak(robot, limits)
        if report.max_effort_ratio is not None and report.max_effort_ratio > 1.0 + EFFORT_RTOL:
            report.limits_ok = False
        report.notes = self.notes
        report.start_error, report.capture_error = self._end_errors(start, capture)
        if collision is not None:
            worst = self._worst_clearance(robot, collision)
            report.min_clearance = float(worst.distance)
            report.clearance_pair = tuple(worst.pair)
            report.collision_free = bool(worst.distance >= collision.margin)
        return report

    def _motion_fields(self, robot) -> dict[str, Any]:
        """Sampling, base rates and attitude (CRBA momentum), consistency of q and qd, rest."""
        omega = self.base_angular_velocity(robot)
        rates = np.abs(omega).max(axis=0)
        dt = np.diff(self.t)
        qd_fd = np.diff(self.q, axis=0) / dt[:, None]
        qd_mid = 0.5 * (self.qd[1:] + self.qd[:-1])
        return {
            "samples": int(self.t.size),
            "duration": self.duration,
            "max_spacing": float(dt.max()),
            "max_base_rate": float(rates.max()),
            "base_rate_xyz": [float(r) for r in rates],
            "attitude_change": float(_integrated_attitude_change(self.t, omega)),
            "max_position_fd_error": float(np.abs(qd_fd - qd_mid).max()),
            "start_speed": float(np.abs(self.qd[0]).max()),
            "start_acceleration": float(np.abs(self.qdd[0]).max()),
        }

    def _limit_fields(self, limits: Limits) -> dict[str, Any]:
        """Ratios to the limits, on the samples and on their finite differences."""
        dt = np.diff(self.t)
        acc_fd = np.diff(self.qd, axis=0) / dt[:, None]
        jerk_fd = np.diff(self.qdd, axis=0) / dt[:, None]
        # At rest before t = 0: the acceleration jumps from 0 to qdd[0] there.
        jerk_start = np.abs(self.qdd[0]) / dt[0]
        out = {
            "max_velocity_ratio": _ratio(self.qd, limits.velocity),
            "max_acceleration_ratio": max(_ratio(self.qdd, limits.acceleration), 0.0),
            "max_acceleration_ratio_fd": _ratio(acc_fd, limits.acceleration),
            "max_jerk_ratio_fd": max(
                _ratio(jerk_fd, limits.jerk), float(np.max(jerk_start / limits.jerk))
            ),
            "within_joint_limits": bool(
                np.all(self.q >= limits.lower - 1e-12) and np.all(self.q <= limits.upper + 1e-12)
            ),
        }
        # Small relative slack: the checks compare floating-point sums of the
        # samples with the bounds, so they carry a few ulps of round-off.
        slack = 1.0 + 1e-9
        ratios = ("velocity_ratio", "acceleration_ratio", "acceleration_ratio_fd", "jerk_ratio_fd")
        within = all(out[f"max_{name}"] <= slack for name in ratios)
        out["limits_ok"] = within and out["within_joint_limits"]
        return out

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
    ) -> tuple[float | None, float | None]:
        """Distances [rad, rad/s; max-norm] of the first sample to the start and of the
        last to the capture state (given, else recorded; None if neither)."""
        record = self.record
        if start is None and record.start is not None:
            start = np.asarray(record.start, float)
        if capture is None and record.capture is not None:
            cap = record.capture
            capture = (np.asarray(cap.theta, float), np.asarray(cap.theta_dot, float))
        start_error = None if start is None else float(np.abs(self.q[0] - start).max())
        capture_error = None
        if capture is not None:
            capture_error = float(
                max(np.abs(self.q[-1] - capture[0]).max(), np.abs(self.qd[-1] - capture[1]).max())
            )
        return start_error, capture_error

    def _worst_clearance(self, robot, collision):
        """The smallest clearance over the samples (a ``Clearance``: distance [m], pair)."""
        com = self.com(robot)
        return collision.min_clearance(self.q, com)

    def base_angular_velocity(self, robot) -> np.ndarray:
        """Base angular velocity (N, 3) [rad/s, base frame] from the CRBA momentum equations."""
        self.match_robot(robot)
        model, data = robot.model, robot.data
        out = np.empty((self.t.size, 3))
        idx = np.array([model.joints[model.getJointId(n)].idx_v for n in self.joint_names])
        for j in range(self.t.size):
            q = robot.configuration(self.q[j], self.base[j, :3])
            q[3:7] = self.base[j, 3:7]
            M = pin.crba(model, data, q)
            M = np.triu(M) + np.triu(M, 1).T
            v_base = -np.linalg.solve(M[:6, :6], M[:6, idx] @ self.qd[j])
            out[j] = v_base[3:6]
        return out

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
        raise TrajectoryFileError(path, "", f"is not a readable .npz file: {exc}") from exc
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


@dataclass
class CheckReport:
    """Result of :meth:`Trajectory.check`. Ratios are |value| / limit (≤ 1 is within)."""

    samples: int
    duration: float
    max_spacing: float
    max_base_rate: float  # rad/s, any axis
    base_rate_xyz: list[float]  # rad/s per base axis
    attitude_change: float  # rad, integrated
    max_velocity_ratio: float
    max_acceleration_ratio: float  # saved qdd
    max_acceleration_ratio_fd: float  # finite differences of qd
    max_jerk_ratio_fd: float  # finite differences of qdd, rest before t=0 included
    max_position_fd_error: float  # |Δq/Δt - mean(qd)| [rad/s]
    limits_ok: bool
    start_speed: float  # max |qd[0]| [rad/s]
    start_acceleration: float  # max |qdd[0]| [rad/s²]
    within_joint_limits: bool
    start_error: float | None = None  # rad
    capture_error: float | None = None  # rad or rad/s
    min_clearance: float | None = None  # m
    clearance_pair: tuple[str, str] | None = None
    collision_free: bool | None = None  # clearance ≥ margin at every sample
    max_effort_ratio: float | None = None  # |τ| / effort limit over the samples (None: no limit)
    effort_joint: str | None = None  # the joint of max_effort_ratio
    notes: list[str] = field(default_factory=list)  # Trajectory.notes: what the file lacked

    @property
    def ok(self) -> bool:
        """Limits respected and, if checked, no sample closer than the margin."""
        return self.limits_ok and self.collision_free is not False

    def to_dict(self) -> dict:
        """JSON-serialisable dictionary."""
        return asdict(self)

    def format(self) -> str:
        """Human-readable multi-line report."""
        lines = [
            f"samples           {self.samples} over {self.duration:.3f} s "
            f"(max spacing {self.max_spacing:.4f} s)",
            f"base rate         {self.max_base_rate:.3e} rad/s  (x {self.base_rate_xyz[0]:.2e}, "
            f"y {self.base_rate_xyz[1]:.2e}, z {self.base_rate_xyz[2]:.2e})",
            f"attitude change   {self.attitude_change:.3e} rad",
            f"velocity          {self.max_velocity_ratio:.4f} of limit",
            f"acceleration      {self.max_acceleration_ratio:.4f} of limit "
            f"(finite differences {self.max_acceleration_ratio_fd:.4f})",
            f"jerk (fin. diff.) {self.max_jerk_ratio_fd:.4f} of limit",
            f"start at rest     |qd| {self.start_speed:.1e} rad/s, "
            f"|qdd| {self.start_acceleration:.1e} rad/s^2",
        ]
        if self.start_error is not None:
            lines.append(f"start error       {self.start_error:.3e} rad")
        if self.capture_error is not None:
            lines.append(f"capture error     {self.capture_error:.3e}")
        if self.min_clearance is not None:
            pair = " / ".join(self.clearance_pair or ("?", "?"))
            verdict = "" if self.collision_free else "  BELOW MARGIN"
            lines.append(f"min clearance     {self.min_clearance:.4f} m ({pair}){verdict}")
        if self.max_effort_ratio is not None:
            lines.append(
                f"joint torque      {self.max_effort_ratio:.4f} of the effort limit "
                f"({self.effort_joint})"
            )
        lines += [f"note              {note}" for note in self.notes]
        lines.append(f"limits            {'ok' if self.limits_ok else 'VIOLATED'}")
        return "\n".join(lines)


def _ratio(values: np.ndarray, limit: np.ndarray) -> float:
    return float(np.max(np.abs(values) / limit)) if values.size else 0.0


def _integrated_attitude_change(t: np.ndarray, omega: np.ndarray) -> float:
    """Rotation angle [rad] of the base after integrating ω (body frame) over t."""
    rot = np.eye(3)
    for j in range(t.size - 1):
        rot = rot @ pin.exp3(0.5 * (omega[j] + omega[j + 1]) * (t[j + 1] - t[j]))
    return float(np.linalg.norm(pin.log3(rot)))


class _DictLayoutWriter:
    """``update``/``[key] = value`` on a trajectory's record in its dict layout (see ``meta``)."""

    def __init__(self, trajectory: Trajectory):
        self._trajectory = trajectory

    def update(self, changes: dict | None = None, /, **more: Any) -> None:
        """Set these keys of the layout (read by :meth:`PlanRecord.from_json`)."""
        traj = self._trajectory
        traj.record = traj.record.merged(PlanRecord.from_json({**(changes or {}), **more}))

    def __setitem__(self, key: str, value: Any) -> None:
        self.update({key: value})
