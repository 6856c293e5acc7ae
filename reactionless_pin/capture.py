"""The capture state: final configuration with the COM fixed (eq. 4) and its velocity.

The world frame is the base frame at the start pose. Since no external force
acts and the system starts at rest, the system COM stays where it was at the
start; the base position at capture follows from the joints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .errors import CaptureUnreachable, InputError, LimitViolation
from .robot import SpaceRobot

#: Relative residual of the stacked velocity system under which it is "solved";
#: a least-squares solution of a consistent system is exact to round-off, so
#: anything larger than a few thousand ulps means the system has no solution.
_VELOCITY_RTOL = 1e-9
#: Singular values of the task rows in the null space dropped by the least squares.
_LSTSQ_RCOND = 1e-10
#: Position accuracy of the capture configuration solve [m].
_POSITION_TOL = 1e-10


@dataclass(frozen=True)
class CaptureState:
    """The robot's state at the instant of capture.

    Attributes:
        theta: Joint positions (n,) [rad].
        theta_dot: Reactionless joint velocities (n,) [rad/s].
        com: System COM (3,) [m, world], equal to its start value.
        base_position: Base position (3,) [m, world].
        ee_positions: End-effector positions (k, 3) [m, world].
        ee_velocities: End-effector velocities (k, 3) [m/s, world] that θ̇ produces.
        velocity_residual: ``||[J; R] θ̇ - [v; 0]||`` [m/s and kg m²/s mixed, ~0].
    """

    theta: np.ndarray
    theta_dot: np.ndarray
    com: np.ndarray
    base_position: np.ndarray
    ee_positions: np.ndarray
    ee_velocities: np.ndarray
    velocity_residual: float


def start_com(robot: SpaceRobot, start: np.ndarray) -> np.ndarray:
    """System COM [m, world] with the base at the origin in the start configuration."""
    return robot.com_offset(start)


def capture_velocity(
    robot: SpaceRobot, theta: np.ndarray, frames: Sequence[str], ee_velocity: np.ndarray
) -> tuple[np.ndarray, float]:
    """Least-norm reactionless joint velocity producing the end-effector velocities.

    Solves the stacked system ``[J; R] θ̇ = [v; 0]`` (J: reactionless Jacobians
    of the end effectors, R: reaction matrix, eq. 2-3) in the least-norm sense,
    as least squares over a basis of the null space of R. Unlike the GJM
    pseudo-inverse alone, the result never rotates the base. Directions whose
    singular value is under 1e-10 of the largest count as unattainable (a
    request through them needs joint velocities ~1e10 times the end effectors').

    Args:
        robot: The robot.
        theta: Capture configuration (n,) [rad].
        frames: End-effector frame names (k,).
        ee_velocity: Desired velocities (k, 3) [m/s, world].

    Returns:
        (θ̇ [rad/s], residual of the stacked system).

    Raises:
        CaptureUnreachable: The system has no exact solution; names the end
            effector whose velocity is missed most and the conflicting rows.
    """
    ee_velocity = np.asarray(ee_velocity, float).reshape(len(frames), 3)
    rows = robot.task_rows()
    Js = robot.reactionless_jacobians(theta, frames)
    R = robot.reaction_matrix(theta)
    if robot.planar:
        off_plane = np.abs(ee_velocity @ robot.plane_normal)
        if off_plane.max() > 0:
            i = int(np.argmax(off_plane))
            raise CaptureUnreachable(
                off_plane[i],
                f"velocity of {frames[i]} out of the plane of the planar robot",
                "give end-effector velocities in the robot's plane",
            )
    A = np.vstack([rows @ J for J in Js] + [R])
    b = np.concatenate([rows @ v for v in ee_velocity] + [np.zeros(R.shape[0])])
    # Least squares inside the null space, θ̇ = N z: R θ̇ vanishes to round-off of
    # R, and no projection afterwards moves θ̇ off the end-effector rows (near a
    # rank loss of R, projecting a least-squares θ̇ amplifies its round-off by cond R).
    # Singular values under _LSTSQ_RCOND σ_max are dropped: inverting round-off
    # sized ones gives huge garbage θ̇, and dropping them misses an attainable
    # request by at most _LSTSQ_RCOND |A| |θ̇|, ten times under _VELOCITY_RTOL.
    N = robot.null_space_basis(theta)
    task = A[: -R.shape[0]] @ N
    theta_dot = N @ np.linalg.lstsq(task, b[: -R.shape[0]], rcond=_LSTSQ_RCOND)[0]
    residual = A @ theta_dot - b
    scale = max(np.linalg.norm(b), 1e-300) + np.linalg.norm(A, 2) * np.linalg.norm(theta_dot)
    if np.linalg.norm(residual) > _VELOCITY_RTOL * scale and np.linalg.norm(b) > 0:
        d = rows.shape[0]
        per_ee = [np.linalg.norm(residual[i * d : (i + 1) * d]) for i in range(len(frames))]
        worst = int(np.argmax(per_ee))
        sv = np.linalg.svd(A, compute_uv=False)
        raise CaptureUnreachable(
            per_ee[worst],
            f"velocity of {frames[worst]} with zero base rotation (stacked [J; R] has rank "
            f"{int(np.sum(sv > 1e-10 * sv[0]))} < {A.shape[0]} rows: the end-effector rows "
            f"conflict with the reaction rows)",
            "ask for a smaller or different end-effector velocity, or a capture configuration "
            "with more redundancy",
        )
    return theta_dot, float(np.linalg.norm(residual))


def check_reactionless_velocity(robot: SpaceRobot, theta: np.ndarray, theta_dot: np.ndarray):
    """Raise unless a given joint velocity is reactionless at θ.

    Raises:
        CaptureUnreachable: ``R θ̇ ≠ 0``; the message gives the residual and the
            nearest reactionless velocity ``P θ̇``.
    """
    R = robot.reaction_matrix(theta)
    residual = float(np.linalg.norm(R @ theta_dot))
    scale = np.linalg.norm(R, 2) * max(np.linalg.norm(theta_dot), 1e-300)
    if residual > _VELOCITY_RTOL * scale:
        nearest = robot.project(theta, theta_dot)
        raise CaptureUnreachable(
            residual,
            "capture.joint_velocity rotates the base (|R θ̇| in kg m²/s)",
            f"use a reactionless velocity, e.g. the nearest one "
            f"{np.array2string(nearest, precision=6, separator=', ')}",
        )


def solve_capture_configuration(
    robot: SpaceRobot,
    start: np.ndarray,
    frames: Sequence[str],
    positions: np.ndarray,
    orientations: np.ndarray | None = None,
    max_iterations: int = 200,
) -> np.ndarray:
    """Joint configuration reaching end-effector poses with the COM fixed (eq. 4).

    Solves ``f(c_o, θ) = a_e``, ``h(c_o, θ) = c_com`` by eliminating the base
    position through the COM equation, then a Gauss-Newton iteration on θ whose
    null-space term pulls toward the start configuration, so that among the
    solutions it returns one close to the start (a local minimiser of
    ``|θ - θ_start|`` on the solution set).

    Args:
        robot: The robot.
        start: Start configuration (n,) [rad]; initial guess and preferred solution.
        frames: End-effector frames (k,).
        positions: Target positions (k, 3) [m, world frame at the start pose].
        orientations: Optional target orientations (k, 4) (qx, qy, qz, qw).
        max_iterations: Gauss-Newton iterations.

    Returns:
        θ (n,) [rad] within the joint limits.

    Raises:
        CaptureUnreachable: The poses are not reachable with the COM fixed; the
            remaining error [m or rad] and the end effector are reported.
    """
    positions = np.asarray(positions, float).reshape(len(frames), 3)
    com = start_com(robot, start)
    rots = None if orientations is None else _rotations(orientations)
    if robot.planar:
        start_pos = robot.frame_positions(start, frames, com=com)
        off = np.abs((positions - start_pos) @ robot.plane_normal)
        if off.max() > _POSITION_TOL:
            i = int(np.argmax(off))
            raise CaptureUnreachable(
                off[i], f"position of {frames[i]} out of the plane of the planar robot"
            )
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.inf)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.inf)
    theta = np.clip(np.asarray(start, float).copy(), lo, hi)
    pose = _PoseError(robot, frames, positions, rots, com)
    for _ in range(max_iterations):
        err, J = pose(theta)
        if np.abs(err).max() < _POSITION_TOL:
            break
        J_pinv = np.linalg.pinv(J, rcond=1e-8)
        pull = (np.eye(robot.n) - J_pinv @ J) @ (start - theta)
        step = J_pinv @ err + 0.5 * pull
        norm = np.linalg.norm(step)
        if norm > 0.3:  # trust region [rad]: keeps Gauss-Newton on one solution branch
            step *= 0.3 / norm
        theta = np.clip(theta + step, lo, hi)
    err, _ = pose(theta)
    if np.abs(err).max() >= _POSITION_TOL * 10:
        d = pose.rows.shape[0]
        per = [np.linalg.norm(err[i * d : (i + 1) * d]) for i in range(len(frames))]
        worst = int(np.argmax(per))
        raise CaptureUnreachable(
            float(np.linalg.norm(err)),
            f"pose of {frames[worst]} with the COM fixed (remaining error in m / rad)",
            "move the capture position closer to the robot or change its orientation",
        )
    return theta


def _rotations(orientations: np.ndarray) -> list[np.ndarray]:
    """Rotation matrices of unit quaternions (qx, qy, qz, qw), normalised."""
    # (qx, qy, qz, qw) as a 4-vector: Pinocchio's coefficient order. (The
    # four-scalar constructor would take (w, x, y, z).)
    return [
        pin.Quaternion(np.asarray(o, float).reshape(4, 1)).normalized().matrix()
        for o in orientations
    ]


class _PoseError:
    """End-effector pose error and its Jacobian at θ, the COM fixed (eq. 4).

    Position rows are the task rows of the robot (:meth:`SpaceRobot.task_rows`,
    the plane's for a planar robot) of ``target - p`` [m]; orientation rows,
    when targets are given, ``log3(R_target R(θ)ᵀ)`` [rad] (its component along
    the plane normal for a planar robot). Jacobians are the reactionless ones
    (base position following the COM).
    """

    def __init__(self, robot, frames, positions, rotations, com):
        self.robot, self.frames, self.positions = robot, frames, positions
        self.rotations, self.com = rotations, com
        self.rows = robot.task_rows()

    def __call__(self, th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(error (m,), Jacobian (m, n)) at θ [rad]."""
        robot, rows = self.robot, self.rows
        err, jac = [], []
        pos = robot.frame_positions(th, self.frames, com=self.com)
        for J, p, target in zip(
            robot.reactionless_jacobians(th, self.frames), pos, self.positions, strict=True
        ):
            err.append(rows @ (target - p))
            jac.append(rows @ J)
        if self.rotations is not None:
            current = robot.frame_rotations(th, self.frames)
            angular = robot.angular_jacobians(th, self.frames)
            for Jw, Rc, Rt in zip(angular, current, self.rotations, strict=True):
                e = pin.log3(Rt @ Rc.T)
                if robot.planar:
                    err.append(np.atleast_1d(robot.plane_normal @ e))
                    jac.append((robot.plane_normal @ Jw)[None, :])
                else:
                    err.append(e)
                    jac.append(Jw)
        return np.concatenate(err), np.vstack(jac)


def solve_capture(
    robot: SpaceRobot,
    start: np.ndarray,
    frames: Sequence[str],
    joints: np.ndarray | None = None,
    ee_position: np.ndarray | None = None,
    ee_orientation: np.ndarray | None = None,
    ee_velocity: np.ndarray | None = None,
    joint_velocity: np.ndarray | None = None,
) -> CaptureState:
    """The full capture state from either form of the scenario's ``[capture]`` table.

    Args:
        robot: The robot.
        start: Start configuration (n,) [rad] (defines the COM and the world frame).
        frames: End-effector frames.
        joints: Joint-space form: capture configuration (n,) [rad].
        ee_position: Task-space form: end-effector positions (k, 3) [m].
        ee_orientation: Optional orientations (k, 4) for the task-space form.
        ee_velocity: End-effector velocities (k, 3) [m/s]; zero if omitted.
        joint_velocity: Instead of ``ee_velocity``: reactionless joint velocity (n,).

    Raises:
        InputError: Neither or both forms given.
        CaptureUnreachable: Pose or velocity unattainable without rotating the base.
        LimitViolation: The capture configuration or velocity leaves the limits.
    """
    if (joints is None) == (ee_position is None):
        raise InputError("give the capture as joints or as ee_position, exactly one of them")
    start = np.asarray(start, float)
    if joints is not None:
        theta = np.asarray(joints, float)
        robot.check_joint_limits(theta, "capture")
    else:
        theta = solve_capture_configuration(robot, start, frames, ee_position, ee_orientation)
    com = start_com(robot, start)
    if joint_velocity is not None:
        theta_dot = np.asarray(joint_velocity, float)
        check_reactionless_velocity(robot, theta, theta_dot)
        residual = float(np.linalg.norm(robot.reaction_matrix(theta) @ theta_dot))
    else:
        v = np.zeros((len(frames), 3)) if ee_velocity is None else ee_velocity
        theta_dot, residual = capture_velocity(robot, theta, frames, v)
    fast = np.flatnonzero(np.abs(theta_dot) > robot.velocity_limit)
    if fast.size:
        i = int(fast[0])
        limit = robot.velocity_limit[i]
        raise LimitViolation(
            "capture",
            "velocity",
            robot.joint_names[i],
            theta_dot[i],
            -limit,
            limit,
            "ask for a slower capture",
        )
    jacobians = robot.reactionless_jacobians(theta, frames)
    return CaptureState(
        theta=theta,
        theta_dot=theta_dot,
        com=com,
        base_position=robot.base_position(theta, com),
        ee_positions=robot.frame_positions(theta, frames, com=com),
        ee_velocities=np.array([J @ theta_dot for J in jacobians]),
        velocity_residual=residual,
    )


#: Smallest singular value of the normalised stacked [J; R] under which a
#: configuration counts as near a dynamic singularity.
SINGULARITY_WARNING = 1e-2


def stacked_singular_values(
    robot: SpaceRobot, theta: np.ndarray, frames: Sequence[str]
) -> np.ndarray:
    """Singular values of the stacked ``[J; R]`` with unit-norm rows (dimensionless).

    The capture velocity solves ``[J; R] θ̇ = [v; 0]`` (see :func:`capture_velocity`);
    where this matrix loses rank (a dynamic singularity of the free-floating
    robot) some end-effector velocities need unbounded joint rates. Rows are
    normalised so that metres and kg m² compare.
    """
    rows = robot.task_rows()
    A = np.vstack([rows @ J for J in robot.reactionless_jacobians(theta, frames)])
    A = np.vstack([A, robot.reaction_matrix(theta)])
    A = A / np.maximum(np.linalg.norm(A, axis=1, keepdims=True), 1e-300)
    return np.linalg.svd(A, compute_uv=False)
