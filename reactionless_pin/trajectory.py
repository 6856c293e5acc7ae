"""Trajectories: the ``.npz`` contract, save/load, and an independent check.

The file contract (DESIGN.md): ``t`` (N,) strictly increasing from 0 with
spacing ≤ 0.01 s; ``q``, ``qd``, ``qdd`` (N, n) in ``joint_names`` order;
``base`` (N, 7) position [m] and quaternion (qx, qy, qz, qw); ``joint_names``
(n,); ``meta`` a JSON string. Time runs forward: rest at ``t[0]``, capture at
``t[-1]``.

:meth:`Trajectory.check` verifies a trajectory *independently of the code that
planned it*: the base twist is recomputed from the full momentum equations
(the 6×6 base block of the CRBA mass matrix), not from
:meth:`SpaceRobot.reaction_matrix`; limits are checked on finite differences of
the saved samples.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from .errors import InputError, TrajectoryFileError
from .limits import Limits

#: Largest sample spacing the contract allows [s].
MAX_SPACING = 0.01
_KEYS = ("t", "q", "qd", "qdd", "base", "joint_names", "meta")


def atomic_write(path: str | Path, write) -> Path:
    """Write a file through a temporary file in the same folder, then rename.

    Args:
        path: Destination.
        write: Callable taking an open binary file object.

    Raises:
        InputError: The destination folder does not exist.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"output folder {folder} does not exist; create it or pick another --out")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
        # mkstemp creates the file 0600; give it the permissions of any new file.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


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
        meta: Free-form metadata (scenario, settings, seed, timings, version).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    base: np.ndarray
    joint_names: list[str]
    meta: dict = field(default_factory=dict)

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
        meta: dict | None = None,
    ) -> Trajectory:
        """Build a trajectory; the base position follows from the fixed COM (eq. 4)."""
        base = np.zeros((len(t), 7))
        base[:, 6] = 1.0
        for j, th in enumerate(theta):
            base[j, :3] = robot.base_position(th, com)
        return cls(
            np.asarray(t, float),
            np.asarray(theta, float),
            np.asarray(theta_dot, float),
            np.asarray(theta_ddot, float),
            base,
            list(robot.joint_names),
            dict(meta or {}),
        )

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
            "meta": np.array(json.dumps(self.meta, sort_keys=True, default=json_default)),
        }
        return atomic_write(path, lambda handle: np.savez(handle, **arrays))

    @classmethod
    def load(cls, path: str | Path) -> Trajectory:
        """Read and validate a trajectory file.

        Raises:
            TrajectoryFileError: The file is missing, unreadable, or violates the
                contract (the message names the key and the rule).
        """
        path = Path(path)
        if not path.is_file():
            raise TrajectoryFileError(f"trajectory file {path} does not exist")
        try:
            # Our own handle: numpy leaves the file open when the zip is corrupt.
            with path.open("rb") as handle, np.load(handle, allow_pickle=False) as data:
                missing = [k for k in _KEYS if k not in data.files]
                if missing:
                    raise TrajectoryFileError(
                        f"{path}: missing keys {missing}; a trajectory file has {list(_KEYS)}"
                    )
                arrays = {k: data[k] for k in _KEYS}
        except TrajectoryFileError:
            raise
        except Exception as exc:
            raise TrajectoryFileError(f"{path} is not a readable .npz file: {exc}") from exc
        for key, value in arrays.items():
            # numpy hands back the raw bytes of a member that is not a .npy array.
            if not isinstance(value, np.ndarray):
                raise TrajectoryFileError(f"{path}: '{key}' is not a .npy array")
            if key not in ("joint_names", "meta") and value.dtype.kind not in "biuf":
                raise TrajectoryFileError(
                    f"{path}: '{key}' must be a real numeric array, got dtype {value.dtype}"
                )
        try:
            meta = json.loads(str(arrays["meta"][()]))
        except (ValueError, TypeError, RecursionError) as exc:
            raise TrajectoryFileError(f"{path}: 'meta' is not a JSON string: {exc}") from exc
        if not isinstance(meta, dict):
            raise TrajectoryFileError(f"{path}: 'meta' must be a JSON object")
        names = arrays["joint_names"]
        if names.dtype.kind not in "US" or names.ndim != 1:
            raise TrajectoryFileError(f"{path}: 'joint_names' must be a 1-D array of strings")
        try:
            traj = cls(
                *(np.asarray(arrays[k], dtype=float) for k in ("t", "q", "qd", "qdd", "base")),
                [str(s) for s in names],
                meta,
            )
        except (TypeError, ValueError) as exc:
            raise TrajectoryFileError(f"{path}: arrays must be numeric: {exc}") from exc
        traj.validate(str(path))
        return traj

    def validate(self, where: str) -> None:
        """Check the contract; raise :class:`TrajectoryFileError` naming the rule broken."""
        t = self.t
        if t.ndim != 1 or t.size < 2:
            raise TrajectoryFileError(f"{where}: 't' must be 1-D with at least 2 samples")
        N, n = t.size, len(self.joint_names)
        for key, width in (("q", n), ("qd", n), ("qdd", n), ("base", 7)):
            arr = getattr(self, key)
            if arr.shape != (N, width):
                raise TrajectoryFileError(
                    f"{where}: '{key}' has shape {arr.shape}, expected ({N}, {width})"
                )
        for key in ("t", "q", "qd", "qdd", "base"):
            if not np.all(np.isfinite(getattr(self, key))):
                raise TrajectoryFileError(f"{where}: '{key}' contains NaN or inf")
        if abs(t[0]) > 1e-12:
            raise TrajectoryFileError(f"{where}: 't' must start at 0, starts at {t[0]}")
        dt = np.diff(t)
        if np.any(dt <= 0):
            raise TrajectoryFileError(f"{where}: 't' must be strictly increasing")
        if dt.max() > MAX_SPACING + 1e-9:
            raise TrajectoryFileError(
                f"{where}: sample spacing {dt.max():.4g} s exceeds {MAX_SPACING} s; resample"
            )
        if len(set(self.joint_names)) != n:
            raise TrajectoryFileError(f"{where}: 'joint_names' has duplicates")
        if any("\x00" in str(name) for name in self.joint_names):
            # numpy's fixed-width strings drop trailing NULs: the file would name other joints.
            raise TrajectoryFileError(f"{where}: 'joint_names' must not contain NUL characters")

    # ----------------------------------------------------------------- check
    def check(
        self,
        robot,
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
            limits: Limits to check; from ``meta["limits"]`` if None.
            start: Start configuration [rad]; from ``meta["start"]`` if None.
            capture: Capture (θ, θ̇); from ``meta["capture"]`` if None.
            collision: Optional :class:`~reactionless_pin.collision.CollisionModel`;
                the minimum clearance over the samples and the pair attaining it
                are reported, and a clearance below its margin fails the check.

        Returns:
            The report.

        Raises:
            InputError: The robot does not match the file's joints.
        """
        self.match_robot(robot)
        limits = limits or limits_from_meta(self.meta, robot)
        if start is None and "start" in self.meta:
            start = np.asarray(self.meta["start"], float)
        if capture is None and "capture" in self.meta:
            cap = self.meta["capture"]
            capture = (np.asarray(cap["theta"], float), np.asarray(cap["theta_dot"], float))

        omega = self.base_angular_velocity(robot)
        rates = np.abs(omega).max(axis=0)
        attitude = _integrated_attitude_change(self.t, omega)
        dt = np.diff(self.t)
        qd_fd = np.diff(self.q, axis=0) / dt[:, None]
        qd_mid = 0.5 * (self.qd[1:] + self.qd[:-1])
        acc_fd = np.diff(self.qd, axis=0) / dt[:, None]
        jerk_fd = np.diff(self.qdd, axis=0) / dt[:, None]
        # At rest before t = 0: the acceleration jumps from 0 to qdd[0] there.
        jerk_start = np.abs(self.qdd[0]) / dt[0]
        report = CheckReport(
            samples=int(self.t.size),
            duration=self.duration,
            max_spacing=float(dt.max()),
            max_base_rate=float(rates.max()),
            base_rate_xyz=[float(r) for r in rates],
            attitude_change=float(attitude),
            max_velocity_ratio=_ratio(self.qd, limits.velocity),
            max_acceleration_ratio=max(_ratio(self.qdd, limits.acceleration), 0.0),
            max_acceleration_ratio_fd=_ratio(acc_fd, limits.acceleration),
            max_jerk_ratio_fd=max(
                _ratio(jerk_fd, limits.jerk), float(np.max(jerk_start / limits.jerk))
            ),
            max_position_fd_error=float(np.abs(qd_fd - qd_mid).max()),
            limits_ok=True,
            start_speed=float(np.abs(self.qd[0]).max()),
            start_acceleration=float(np.abs(self.qdd[0]).max()),
            within_joint_limits=bool(
                np.all(self.q >= limits.lower - 1e-12) and np.all(self.q <= limits.upper + 1e-12)
            ),
        )
        if start is not None:
            report.start_error = float(np.abs(self.q[0] - start).max())
        if capture is not None:
            report.capture_error = float(
                max(np.abs(self.q[-1] - capture[0]).max(), np.abs(self.qd[-1] - capture[1]).max())
            )
        # Small relative slack: the checks compare floating-point sums of the
        # samples with the bounds, so they carry a few ulps of round-off.
        slack = 1.0 + 1e-9
        if collision is not None:
            com = _com_of(self, robot)
            worst = collision.min_clearance(self.q, com)
            report.min_clearance = float(worst.distance)
            report.clearance_pair = tuple(worst.pair)
            report.collision_free = bool(worst.distance >= collision.margin)
        report.limits_ok = (
            report.max_velocity_ratio <= slack
            and report.max_acceleration_ratio <= slack
            and report.max_acceleration_ratio_fd <= slack
            and report.max_jerk_ratio_fd <= slack
            and report.within_joint_limits
        )
        return report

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
        if list(robot.joint_names) != list(self.joint_names):
            missing = [n for n in self.joint_names if n not in robot.joint_names]
            extra = [n for n in robot.joint_names if n not in self.joint_names]
            raise InputError(
                f"robot {robot.urdf_path.name} does not match the trajectory's joints "
                f"(missing in robot: {missing or 'none'}; not in file: {extra or 'none'}"
                f"{'; order differs' if not (missing or extra) else ''}); pass the URDF it was "
                f"planned with"
            )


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
        lines.append(f"limits            {'ok' if self.limits_ok else 'VIOLATED'}")
        return "\n".join(lines)


def _com_of(traj: Trajectory, robot) -> np.ndarray:
    """System COM of a trajectory (fixed): from the metadata, else from the first sample."""
    if "com" in traj.meta:
        return np.asarray(traj.meta["com"], float)
    return traj.base[0, :3] + robot.com_offset(traj.q[0])


def _ratio(values: np.ndarray, limit: np.ndarray) -> float:
    return float(np.max(np.abs(values) / limit)) if values.size else 0.0


def _integrated_attitude_change(t: np.ndarray, omega: np.ndarray) -> float:
    """Rotation angle [rad] of the base after integrating ω (body frame) over t."""
    rot = np.eye(3)
    for j in range(t.size - 1):
        rot = rot @ pin.exp3(0.5 * (omega[j] + omega[j + 1]) * (t[j + 1] - t[j]))
    return float(np.linalg.norm(pin.log3(rot)))


def limits_from_meta(meta: dict, robot) -> Limits:
    """Limits recorded in a trajectory's metadata, with the robot's position limits."""
    lim = meta.get("limits")
    if not lim:
        raise InputError(
            "the trajectory file carries no limits in its metadata; pass limits to check()"
        )
    return Limits.build(
        robot.n, lim["acceleration"], lim["jerk"], lim.get("velocity"), robot.lower, robot.upper
    )


def json_default(obj):
    """JSON encoding of numpy arrays and scalars and of paths (``json.dumps(default=...)``)."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"cannot serialise {type(obj).__name__}")
