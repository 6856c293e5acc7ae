"""The capture state: final configuration with the COM fixed (eq. 4) and its velocity.

The world frame is the base frame at the start pose. Since no external force
acts and the system starts at rest, the system COM stays where it was at the
start; the base position at capture follows from the joints.

What is refused, and how sure (DESIGN.md: exit code 2 only with a proof). A
request that a bound or an exact algebraic fact excludes raises
:class:`~reactionless_pin.errors.CaptureUnreachable` (bad input, exit code 2):

* an end effector farther from the system COM, or two end effectors farther
  from each other, than any configuration can place them, or faster than the
  joint velocity limits can move it (:func:`reach_bounds`, proved there);
* for a planar robot, a position or velocity out of its plane (every point of
  a planar robot moves in a plane parallel to the robot's plane; the COM is
  fixed, so the end effectors' offsets along the normal are those of the start);
* at a *given* capture configuration (the joint-space form): a joint velocity
  that rotates the base (``R θ̇ ≠ 0``), an end-effector velocity that the
  stacked ``[J; R]`` system has no solution for, or one that no joint velocity
  within the velocity limits produces (a Farkas certificate,
  :func:`reactionless_pin.boxqp.certify_empty`).

The capture configuration of the task-space form comes from a local solve
(Gauss-Newton, :func:`solve_capture_configuration`): when it fails to place the
end effectors, or when the velocity is unattainable at the configuration it
found (another configuration reaching the same positions may attain it), the
error is :class:`~reactionless_pin.errors.CaptureNotFound` ("not found", exit
code 1), with the residual.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from . import boxqp
from .errors import CaptureNotFound, CaptureUnreachable, InputError, LimitViolation
from .robot import SpaceRobot

#: Relative residual of the stacked velocity system under which it is "solved";
#: a least-squares solution of a consistent system is exact to round-off, so
#: anything larger than a few thousand ulps means the system has no solution.
_VELOCITY_RTOL = 1e-9
#: Singular values of the task rows in the null space dropped by the least squares.
_LSTSQ_RCOND = 1e-10
#: Position accuracy of the capture configuration solve [m].
_POSITION_TOL = 1e-10
#: Relative margin of the reach and speed bounds: a request beyond a bound by less
#: than this share of it is not refused (the bounds are sums of norms, exact to a
#: few ulps; an end effector exactly at its bound is reachable for some robots).
_BOUND_RTOL = 1e-9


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


@dataclass(frozen=True)
class ReachBounds:
    """Where and how fast the end effectors can be, over every configuration (a proof).

    Attributes:
        frames: The end-effector frames (k,).
        distance: (k,) [m]: ``|p_i - c| ≤ distance[i]`` in every configuration, c the
            system COM.
        separation: (k, k) [m]: ``|p_i - p_j| ≤ separation[i, j]`` in every configuration.
        speed: (k,) [m/s]: ``|ṗ_i| ≤ speed[i]`` in every configuration, for every joint
            velocity within the robot's velocity limits with zero momentum and the base
            not rotating (inf when a joint that moves the end effector has no limit).
    """

    frames: tuple[str, ...]
    distance: np.ndarray
    separation: np.ndarray
    speed: np.ndarray


def reach_bounds(robot: SpaceRobot, frames: Sequence[str]) -> ReachBounds:
    """Upper bounds of the end effectors' distance to the COM, to each other, and speed.

    *Tree distance.* A point P fixed to body A and a point Q fixed to body B are joined
    along the kinematic tree through their lowest common ancestor C by the chain
    P, o_A, o_A', o_{A1}, o_{A1}', ..., Q, where o_J is the origin of joint J's frame
    (on body J) and o_J' the same point seen as fixed to J's parent (at the
    translation of the joint placement). Two consecutive points of the chain are
    either fixed to one body (their distance is constant: the norm of the difference
    of their local coordinates, read off the model) or the two sides of joint J (at
    distance ``|t_J(q_J)|``: 0 for a revolute joint, whose motion is a rotation about
    an axis through o_J; at most ``|S_lin| max(|lower|, |upper|)`` for a prismatic
    one, inf without limits). By the triangle inequality
    ``|P - Q| ≤ D(P, Q)``, the sum along the chain, in every configuration.

    *Distance to the COM* (eq. 4: the COM c is fixed). With μ_b = m_b / M the mass
    shares of the bodies and g_b their COMs, ``c = Σ μ_b g_b`` and ``Σ μ_b = 1``, so
    ``p - c = Σ μ_b (p - g_b)`` and ``|p - c| ≤ Σ μ_b D(p, g_b)``.

    *Speed.* Zero linear momentum keeps the COM still (ċ = 0), so
    ``ṗ = Σ μ_b (ṗ - ġ_b)``. With the base not rotating, the velocity of a point X
    is the base's plus ``Σ_J q̇_J s_J(X)`` over the joints J between the base and X,
    where ``s_J(X) = v_J + ω_J × (X - o_J)`` (joint J's motion subspace S in world
    axes: ``|v_J| = |S_lin|``, ``|ω_J| = |S_ang|``). In ``ṗ - ġ_b`` the base's velocity
    cancels; a joint J above both p and g_b (an ancestor of C or C itself) contributes
    ``q̇_J ω_J × (p - g_b)``, at most ``|q̇_J| |S_ang| D(p, g_b)``; a joint between C and
    one of the points X only, ``q̇_J s_J(X)``, at most
    ``|q̇_J| (|S_lin| + |S_ang| D(X, o_J))``. Summed with the mass shares,
    ``|ṗ| ≤ Σ_J |q̇_J| ρ_J ≤ Σ_J v_max,J ρ_J``. The bound holds for any joint velocity
    with zero momentum; the reactionless ones are a subset.

    Args:
        robot: The robot.
        frames: End-effector frame names (k,).

    Returns:
        The bounds.

    Raises:
        FrameNotFound: A frame is not in the model.
    """
    tree = _TreeGeometry(robot)
    model = robot.model
    points = []
    for name in frames:
        frame = model.frames[robot.frame_id(name)]
        points.append((int(frame.parentJoint), np.array(frame.placement.translation)))
    bodies = [
        (j, np.array(model.inertias[j].lever), model.inertias[j].mass / robot.total_mass)
        for j in range(1, model.njoints)
        if model.inertias[j].mass > 0
    ]
    distance = np.array([sum(mu * tree.distance(p, (j, g)) for j, g, mu in bodies) for p in points])
    separation = np.array([[tree.distance(p, q) for q in points] for p in points])
    speed = np.empty(len(points))
    for i, p in enumerate(points):
        rho = sum(mu * tree.levers(p, (j, g)) for j, g, mu in bodies)[2:]
        moving = rho > 0  # a joint that cannot move the point needs no limit
        speed[i] = float(np.sum(robot.velocity_limit[moving] * rho[moving]))
    return ReachBounds(tuple(frames), distance, separation, speed)


class _TreeGeometry:
    """Rigid distances along the model's kinematic tree (:func:`reach_bounds`).

    A point is ``(joint index, position in that joint's frame [m])``; joint 1 is the
    base (free flyer), joints 2.. are θ's joints in order.
    """

    def __init__(self, robot: SpaceRobot):
        model = robot.model
        self.parent = [int(j) for j in model.parents]
        self.placement = [np.array(p.translation) for p in model.jointPlacements]
        size = model.njoints
        self.lin, self.ang, self.shift = np.zeros(size), np.zeros(size), np.zeros(size)
        # S is constant in the joint frame for the supported joints (revolute,
        # continuous, prismatic): read it at any configuration
        pin.forwardKinematics(model, robot.data, robot.configuration(np.zeros(robot.n)))
        for i, j in enumerate(range(2, size)):
            S = np.asarray(robot.data.joints[j].S).reshape(6, -1)[:, 0]
            self.lin[j], self.ang[j] = np.linalg.norm(S[:3]), np.linalg.norm(S[3:])
            if self.lin[j] > 0:  # the joint origin moves: by |S_lin| |q| at most
                self.shift[j] = self.lin[j] * max(abs(robot.lower[i]), abs(robot.upper[i]))

    def _ancestors(self, joint: int) -> list[int]:
        """``joint`` and the joints above it, up to the base (joint 1)."""
        out = []
        while joint > 0:
            out.append(joint)
            joint = self.parent[joint]
        return out

    def _common(self, a: int, b: int) -> int:
        """The lowest common ancestor of two joints' bodies."""
        above_b = set(self._ancestors(b))
        return next(j for j in self._ancestors(a) if j in above_b)

    def distance(self, p: tuple[int, np.ndarray], q: tuple[int, np.ndarray]) -> float:
        """D(P, Q) [m]: the sum of rigid distances and joint travels along the tree path."""
        common = self._common(p[0], q[0])
        total, ends = 0.0, []
        for joint, r in (p, q):
            while joint != common:
                total += float(np.linalg.norm(r)) + self.shift[joint]
                r, joint = self.placement[joint], self.parent[joint]
            ends.append(r)
        return total + float(np.linalg.norm(ends[0] - ends[1]))

    def levers(self, p: tuple[int, np.ndarray], q: tuple[int, np.ndarray]) -> np.ndarray:
        """Per joint J (njoints,), the bound of ``|ṗ - q̇|`` per unit |q̇_J| [m/s per rad/s]."""
        out = np.zeros(len(self.parent))
        common = self._common(p[0], q[0])
        span = self.distance(p, q)
        for joint in self._ancestors(common)[:-1]:  # the base (free flyer) does not rotate
            out[joint] += self.ang[joint] * span
        for point in (p, q):
            joint = point[0]
            while joint != common:
                out[joint] += self.lin[joint] + self.ang[joint] * self.distance(
                    point, (joint, np.zeros(3))
                )
                joint = self.parent[joint]
        return out


def refuse_beyond_reach(
    robot: SpaceRobot,
    frames: Sequence[str],
    com: np.ndarray,
    positions: np.ndarray | None = None,
    velocities: np.ndarray | None = None,
) -> None:
    """Raise if a capture position or velocity is beyond :func:`reach_bounds` (a proof).

    Args:
        robot: The robot.
        frames: End-effector frames (k,).
        com: System COM [m, world] (fixed, eq. 4).
        positions: Target positions (k, 3) [m, world], or None.
        velocities: Target velocities (k, 3) [m/s, world], or None.

    Raises:
        CaptureUnreachable: An end effector farther from the COM, or two farther from
            each other, than any configuration places them, or faster than the
            velocity limits move it; names the bound.
    """
    bounds = reach_bounds(robot, frames)
    slack = 1.0 + _BOUND_RTOL
    if positions is not None:
        positions = np.asarray(positions, float).reshape(len(frames), 3)
        far = np.linalg.norm(positions - np.asarray(com, float), axis=1)
        i = int(np.argmax(far - bounds.distance * slack))
        if far[i] > bounds.distance[i] * slack:
            raise CaptureUnreachable(
                far[i] - bounds.distance[i],
                f"position of {frames[i]}: {far[i]:.6g} m from the system COM, beyond its "
                f"reach bound {bounds.distance[i]:.6g} m (the farthest any configuration "
                f"places it: rigid distances along the kinematic tree weighted by the mass "
                f"shares)",
                "move the capture position closer to the robot",
            )
        apart = np.linalg.norm(positions[:, None] - positions[None], axis=2)
        excess = apart - bounds.separation * slack
        i, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
        if excess[i, j] > 0:
            raise CaptureUnreachable(
                apart[i, j] - bounds.separation[i, j],
                f"positions of {frames[i]} and {frames[j]}: {apart[i, j]:.6g} m apart, beyond "
                f"their separation bound {bounds.separation[i, j]:.6g} m (the rigid distances "
                f"along the kinematic tree between them)",
                "move the capture positions closer to each other",
            )
    if velocities is not None:
        velocities = np.asarray(velocities, float).reshape(len(frames), 3)
        fast = np.linalg.norm(velocities, axis=1)
        i = int(np.argmax(fast - bounds.speed * slack))
        if fast[i] > bounds.speed[i] * slack:
            raise CaptureUnreachable(
                fast[i] - bounds.speed[i],
                f"velocity of {frames[i]}: {fast[i]:.6g} m/s, beyond its speed bound "
                f"{bounds.speed[i]:.6g} m/s (the fastest the joint velocity limits move it "
                f"in any configuration)",
                "ask for a slower capture",
            )


def refuse_off_plane_velocity(
    robot: SpaceRobot, frames: Sequence[str], ee_velocity: np.ndarray
) -> None:
    """Raise if a planar robot is asked for an end-effector velocity out of its plane.

    Every joint of a planar robot moves its bodies parallel to the plane, and so does
    the base (zero momentum, no rotation): no configuration and joint velocity gives
    an end effector a velocity along the normal (a proof, under the planar model).

    Raises:
        CaptureUnreachable: Names the end effector.
    """
    if not robot.planar:
        return
    off_plane = np.abs(np.asarray(ee_velocity, float) @ robot.plane_normal)
    if off_plane.max() > 0:
        i = int(np.argmax(off_plane))
        raise CaptureUnreachable(
            off_plane[i],
            f"velocity of {frames[i]} out of the plane of the planar robot",
            "give end-effector velocities in the robot's plane",
        )


def _stacked(robot: SpaceRobot, theta: np.ndarray, frames: Sequence[str], ee_velocity):
    """(A, b) of the stacked system ``[J; R] θ̇ = [v; 0]`` at θ (task rows of J only)."""
    rows = robot.task_rows()
    Js = robot.reactionless_jacobians(theta, frames)
    R = robot.reaction_matrix(theta)
    A = np.vstack([rows @ J for J in Js] + [R])
    b = np.concatenate([rows @ v for v in ee_velocity] + [np.zeros(R.shape[0])])
    return A, b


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

    A refusal is about this configuration: the least squares minimise the residual
    over every reactionless θ̇ (but those ~1e10 times the end effectors' speed), so a
    residual above round-off means that no θ̇ of physical size solves the system at
    θ. The velocity limits are not applied here (:func:`solve_capture` does).

    Args:
        robot: The robot.
        theta: Capture configuration (n,) [rad].
        frames: End-effector frame names (k,).
        ee_velocity: Desired velocities (k, 3) [m/s, world].

    Returns:
        (θ̇ [rad/s], residual of the stacked system).

    Raises:
        CaptureUnreachable: A velocity out of the plane of a planar robot (at any
            configuration), or the system has no exact solution at θ; names the end
            effector whose velocity is missed most and the conflicting rows.
    """
    ee_velocity = np.asarray(ee_velocity, float).reshape(len(frames), 3)
    refuse_off_plane_velocity(robot, frames, ee_velocity)
    A, b = _stacked(robot, theta, frames, ee_velocity)
    R = robot.reaction_matrix(theta)
    rows = robot.task_rows()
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

    Targets are first checked against :func:`reach_bounds`, which hold in every
    configuration: one beyond them is proved unreachable. Within them the
    iteration is a local method, and its failure proves nothing.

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
        CaptureUnreachable: A target beyond the reach bounds (:func:`refuse_beyond_reach`),
            or out of the plane of a planar robot.
        CaptureNotFound: The iteration did not place the end effectors; the
            remaining error [m or rad] and the end effector are reported.
    """
    positions = np.asarray(positions, float).reshape(len(frames), 3)
    com = start_com(robot, start)
    rots = None if orientations is None else _rotations(orientations)
    if robot.planar:
        # every point of a planar robot keeps its offset along the normal (module
        # docstring): the start's is the only one a configuration can have
        start_pos = robot.frame_positions(start, frames, com=com)
        off = np.abs((positions - start_pos) @ robot.plane_normal)
        if off.max() > _POSITION_TOL:
            i = int(np.argmax(off))
            raise CaptureUnreachable(
                off[i], f"position of {frames[i]} out of the plane of the planar robot"
            )
    refuse_beyond_reach(robot, frames, com, positions=positions)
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
        raise CaptureNotFound(
            float(np.linalg.norm(err)),
            f"pose of {frames[worst]} with the COM fixed after {max_iterations} Gauss-Newton "
            f"iterations from the start (remaining error in m / rad; the positions are within "
            f"the reach bounds, so not proved unreachable)",
            "move the capture position closer to the robot or change its orientation, or give "
            "the capture configuration as joints",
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

    What is refused as unreachable and what as not found: module docstring. The
    velocity is the least-norm reactionless one (:func:`capture_velocity`); where
    that one exceeds a velocity limit, the reactionless one nearest to it within
    the limits.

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
        CaptureUnreachable: Pose or velocity proved unattainable without rotating the
            base: beyond the reach or speed bounds, out of a planar robot's plane, or
            at the given capture configuration (joint-space form).
        CaptureNotFound: The task-space form's local solve found no configuration
            placing the end effectors, or none at which the velocity is attainable.
        LimitViolation: The given capture configuration or joint velocity leaves the
            limits.
    """
    if (joints is None) == (ee_position is None):
        raise InputError("give the capture as joints or as ee_position, exactly one of them")
    start = np.asarray(start, float)
    com = start_com(robot, start)
    # the joint-space form's configuration is given: a refusal at it is a proof; the
    # task-space form's is one the local solve found, and a refusal at it is not
    given = joints is not None
    v = None
    if joint_velocity is None:
        v = np.zeros((len(frames), 3)) if ee_velocity is None else ee_velocity
        v = np.asarray(v, float).reshape(len(frames), 3)
        refuse_off_plane_velocity(robot, frames, v)
        refuse_beyond_reach(robot, frames, com, velocities=v)
    if given:
        theta = np.asarray(joints, float)
        robot.check_joint_limits(theta, "capture")
    else:
        theta = solve_capture_configuration(robot, start, frames, ee_position, ee_orientation)
    try:
        if v is None:
            theta_dot = np.asarray(joint_velocity, float)
            check_reactionless_velocity(robot, theta, theta_dot)
            residual = float(np.linalg.norm(robot.reaction_matrix(theta) @ theta_dot))
        else:
            theta_dot, residual = capture_velocity(robot, theta, frames, v)
            if np.any(np.abs(theta_dot) > robot.velocity_limit):
                theta_dot, residual = _within_velocity_limits(robot, theta, frames, v, theta_dot)
    except CaptureUnreachable as exc:
        if given:
            raise
        raise CaptureNotFound(
            exc.residual,
            f"{exc.which}, at the configuration the solve found (another configuration "
            f"reaching the positions may attain it)",
            "give the capture configuration as joints, or change the capture velocity",
        ) from exc
    fast = np.flatnonzero(np.abs(theta_dot) > robot.velocity_limit)
    if fast.size:  # only a given joint velocity can be faster (a fact of the input)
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


#: Share of the velocity limits that the search for a capture velocity within them may
#: use: room for the exact projection onto the null space that follows (a change of the
#: order of the search's tolerance, ~1e-10 relative).
_LIMIT_KEEP = 1.0 - 1e-6


def _within_velocity_limits(
    robot: SpaceRobot, theta: np.ndarray, frames: Sequence[str], v: np.ndarray, least: np.ndarray
) -> tuple[np.ndarray, float]:
    """The reactionless θ̇ [rad/s] nearest to ``least`` (the least-norm one, which exceeds a
    velocity limit) that produces ``v`` at θ within the limits, and its residual.

    The projection of ``least`` onto {[J; R] θ̇ = [v; 0]} ∩ limits (rows of unit norm,
    :func:`reactionless_pin.boxqp.project`), then onto the null space of R exactly,
    verified as :func:`capture_velocity` verifies its own.

    Raises:
        CaptureUnreachable: A Farkas certificate that no joint velocity within the
            limits meets the system (to the accepted residual): a proof at θ.
        CaptureNotFound: Neither a verified velocity nor a proof was found.
    """
    A, b = _stacked(robot, theta, frames, v)
    limit = robot.velocity_limit
    norms = np.linalg.norm(A, axis=1)
    # a zero row's b is within capture_velocity's accepted residual: dropped, the rows
    # left constrain less (a certificate for them holds for all)
    A, b, norms = A[norms > 0], b[norms > 0], norms[norms > 0]
    An, bn = A / norms[:, None], b / norms
    lo, hi = -_LIMIT_KEEP * limit, _LIMIT_KEEP * limit
    x = boxqp.project(least, An, bn, lo, hi, _VELOCITY_RTOL * (np.abs(bn).max() + 1.0))
    if x is not None:
        # the dual iteration stops at ~1e-10; on its active set the rows are linear:
        # one least-squares correction of the free components solves them to round-off
        free = (x > lo) & (x < hi)
        x[free] += np.linalg.lstsq(An[:, free], bn - An @ x, rcond=None)[0]
        N = robot.null_space_basis(theta)
        x = N @ (N.T @ x)
        residual = np.linalg.norm(A @ x - b)
        scale = np.linalg.norm(b) + np.linalg.norm(A, 2) * np.linalg.norm(x)
        if np.all(np.abs(x) <= limit) and residual <= _VELOCITY_RTOL * scale:
            return x, float(residual)
    if np.all(np.isfinite(limit)):
        # every θ̇ in the box has |θ̇| ≤ |limit|: an accepted one would have a residual of
        # at most _VELOCITY_RTOL (|b| + |A| |limit|) in the 2-norm, so at most that over
        # the smallest row norm in the unit rows' max-norm; the certificate excludes all
        accepted = _VELOCITY_RTOL * (
            np.linalg.norm(b) + np.linalg.norm(A, 2) * np.linalg.norm(limit)
        )
        y = boxqp.certify_empty(An, bn, -limit, limit, accepted / norms.min())
        if y is not None:
            raise CaptureUnreachable(
                boxqp.separation(y, An, bn, -limit, limit),
                "end-effector velocities with zero base rotation within the joint velocity "
                "limits at the capture configuration (a Farkas certificate: every joint "
                "velocity within the limits misses the stacked [J; R] rows, of unit norm, "
                "by at least this much)",
                "ask for a slower capture, or a capture configuration where the end "
                "effectors move faster per joint rate",
            )
    raise CaptureNotFound(
        float(np.max(np.abs(least) / limit)),
        "a joint velocity within the velocity limits for the end-effector velocities "
        "(the least-norm reactionless one exceeds them by the factor; none within them "
        "was found, none is proved absent)",
        "ask for a slower capture",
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
