"""The free-floating robot's dynamics in zero gravity, with zero momentum.

Pinocchio's model of the whole robot on its free-flyer root, gravity removed: the
base twist that keeps the momentum zero, the base acceleration of free fall, joint
torques by RNEA (:class:`FreeFloatingModel`), and the joint torques as an affine map
of the joint accelerations at a state (:func:`torque_terms`): the rows the planner's
optimization constrains with the URDF's effort limits.
"""

from __future__ import annotations

import copy
import functools

import numpy as np
import pinocchio as pin

from .errors import InputError
from .limits import urdf_effort
from .robot import SpaceRobot


class FreeFloatingModel:
    """Zero-gravity free-floating dynamics of a :class:`SpaceRobot`.

    Holds its own copy of the robot's Pinocchio model with gravity set to zero
    (the robot's model is left untouched) and its own data.

    Args:
        robot: The robot.

    Attributes:
        robot: The robot.
        model: Pinocchio model, gravity zero.
        data: Pinocchio data of :attr:`model`.
        idx_v: Indices of the joint coordinates θ in Pinocchio's v, in θ order (n,).
        joint_block: ``np.ix_(idx_v, idx_v)``: the joints' block of an (nv, nv) matrix.
        effort_limit: |τ| bounds from the URDF (n,) [N m]
            (:func:`~reactionless_pin.limits.urdf_effort`).
    """

    def __init__(self, robot: SpaceRobot):
        self.robot = robot
        self.model = pin.Model(robot.model)
        self.model.gravity.setZero()
        self.data = self.model.createData()
        self.idx_v = np.array(
            [self.model.joints[self.model.getJointId(n)].idx_v for n in robot.joint_names]
        )
        self.joint_block = np.ix_(self.idx_v, self.idx_v)  # M[joint_block] = M_θθ
        self.effort_limit = urdf_effort(robot)

    def with_inertias(self, parameters: np.ndarray) -> FreeFloatingModel:
        """The same robot with other inertial parameters: a copy with its own model and data.

        Args:
            parameters: Pinocchio's dynamic parameters of every body, in joint order
                (the free flyer's, i.e. the bus's, first): per body [m, m c, I about the
                body's origin (xx, xy, yy, xz, yz, zz)] (10·bodies,) [kg, kg m, kg m²].

        Raises:
            InputError: Not 10 parameters per body.
        """
        parameters = np.asarray(parameters, dtype=float)
        bodies = self.model.njoints - 1
        if parameters.shape != (10 * bodies,):
            raise InputError(
                f"inertial parameters must be 10 per body ({10 * bodies} for this robot), "
                f"got an array of shape {parameters.shape}"
            )
        other = copy.copy(self)
        other.model = pin.Model(self.model)
        for j in range(1, self.model.njoints):
            piece = parameters[10 * (j - 1) : 10 * j]
            other.model.inertias[j] = pin.Inertia.FromDynamicParameters(piece)
        other.data = other.model.createData()
        return other

    def configuration(self, theta: np.ndarray, base_pose: np.ndarray) -> np.ndarray:
        """Pinocchio q from joint coordinates and a base pose.

        Args:
            theta: Joint coordinates (n,) [rad or m].
            base_pose: Base position [m, world] and quaternion (qx, qy, qz, qw) (7,).

        Returns:
            q of size ``model.nq``.
        """
        q = self.robot.configuration(theta, base_pose[:3])
        q[3:7] = base_pose[3:7]
        return q

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia matrix M(q) (nv, nv) from CRBA, symmetrized."""
        return symmetrized(pin.crba(self.model, self.data, q))

    def velocity(self, q: np.ndarray, theta_dot: np.ndarray) -> np.ndarray:
        """Generalized velocity with the base twist that keeps the momentum zero.

        ``v_b = -M_bb⁻¹ M_bθ θ̇`` (base twist in the base's LOCAL frame: linear
        [m/s], angular [rad/s]).

        Args:
            q: Configuration (nq,).
            theta_dot: Joint velocities (n,) [rad/s].

        Returns:
            v of size ``model.nv``.
        """
        M = self.mass_matrix(q)
        v = np.zeros(self.model.nv)
        v[self.idx_v] = theta_dot
        v[:6] = -np.linalg.solve(M[:6, :6], M[:6, self.idx_v] @ theta_dot)
        return v

    def acceleration(self, q: np.ndarray, v: np.ndarray, theta_ddot: np.ndarray) -> np.ndarray:
        """Generalized acceleration with the base acceleration of free fall.

        Solves the 6 base rows of ``M a + C(q, v) v = [0; τ]`` for the base
        acceleration given the joint accelerations: no external force acts on
        the base, so the momentum rate is zero.

        Args:
            q: Configuration (nq,).
            v: Velocity (nv,).
            theta_ddot: Joint accelerations (n,) [rad/s²].

        Returns:
            a of size ``model.nv`` (base part in the LOCAL frame, [m/s², rad/s²]).
        """
        M = self.mass_matrix(q)
        bias = pin.nonLinearEffects(self.model, self.data, q, v)
        a = np.zeros(self.model.nv)
        a[self.idx_v] = theta_ddot
        a[:6] = -np.linalg.solve(M[:6, :6], M[:6, self.idx_v] @ theta_ddot + bias[:6])
        return a

    def generalized_forces(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """RNEA ``M a + C v`` (nv,): base wrench (≈0 in free fall) and joint torques."""
        return pin.rnea(self.model, self.data, q, v, a).copy()

    def inverse_dynamics(
        self, q: np.ndarray, theta_dot: np.ndarray, theta_ddot: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Full free-floating state and joint torques for one joint state.

        Args:
            q: Configuration (nq,).
            theta_dot: Joint velocities (n,) [rad/s].
            theta_ddot: Joint accelerations (n,) [rad/s²].

        Returns:
            ``(v, a, tau)``: velocity (nv,), acceleration (nv,), joint torques (n,)
            [N m, or N for prismatic joints].
        """
        v = self.velocity(q, theta_dot)
        a = self.acceleration(q, v, theta_ddot)
        tau = self.generalized_forces(q, v, a)[self.idx_v]
        return v, a, tau


def symmetrized(upper: np.ndarray) -> np.ndarray:
    """The symmetric matrix whose upper triangle is ``upper``'s (CRBA fills only that):
    ``triu(M) + triu(M, 1)ᵀ``, by the same operations as ``np.triu`` (so to the bit),
    with its masks built once per size instead of at every call."""
    below, below_or_on = _masks(upper.shape[0])
    return np.where(below, _ZERO, upper) + np.where(below_or_on, _ZERO, upper).T


_ZERO = np.zeros(1)


@functools.lru_cache(maxsize=8)
def _masks(size: int) -> tuple[np.ndarray, np.ndarray]:
    """``np.triu``'s masks of ``triu(M)`` and ``triu(M, 1)`` for (size, size) matrices."""
    return np.tri(size, size, k=-1, dtype=bool), np.tri(size, size, k=0, dtype=bool)


def torque_terms(ffm: FreeFloatingModel, com: np.ndarray, theta, w) -> tuple:
    """Ā(θ_k) (K, n, n) and c(θ_k, w_k) (K, n): the joint torques τ = Ā θ̈ + c [N m].

    With zero momentum and no external force the base rows of ``M a + b = [0; τ]`` (b
    the velocity terms, zero gravity) fix the base acceleration, so
    ``Ā = M_θθ - M_θb M_bb⁻¹ M_bθ`` (the Schur complement of the CRBA mass matrix) and
    ``c = b_θ - M_θb M_bb⁻¹ b_b``, with the base twist that keeps the momentum zero.
    """
    n = ffm.robot.n
    A, c = np.empty((len(theta), n, n)), np.empty((len(theta), n))
    for k, (th, wk) in enumerate(zip(theta, w, strict=True)):
        state = _ZeroMomentumState(ffm, com, th, wk)
        A[k], c[k] = state.A, state.c
    return A, c


class _ZeroMomentumState:
    """One joint state (θ [rad], θ̇ [rad/s]) of the free-floating robot with zero momentum:
    configuration ``q``, mass matrix ``M``, base coupling ``M_bθ``, velocity ``v`` with the
    base twist of zero momentum, velocity terms ``b`` and the torque map (Ā, c)."""

    def __init__(self, ffm: FreeFloatingModel, com: np.ndarray, theta, w):
        robot, model, idx = ffm.robot, ffm.model, ffm.idx_v
        self.idx = idx
        self.q = robot.configuration(theta, robot.base_position(theta, com))
        self.M = ffm.mass_matrix(self.q)
        self.coupling = self.M[:6][:, idx]  # M_bθ
        self.v = np.zeros(model.nv)
        self.v[idx] = w
        self.v[:6] = -self.base_solve(self.coupling @ w)
        self.b = pin.nonLinearEffects(model, ffm.data, self.q, self.v)
        # M_bb⁻¹ [M_bθ, b_b]: the base's response to joint accelerations and its bias
        self.response = self.base_solve(np.column_stack([self.coupling, self.b[:6]]))
        self.A = self.M[ffm.joint_block] - self.coupling.T @ self.response[:, :-1]
        self.c = self.b[idx] - self.coupling.T @ self.response[:, -1]

    def base_solve(self, rhs: np.ndarray) -> np.ndarray:
        """M_bb⁻¹ rhs."""
        return np.linalg.solve(self.M[:6, :6], rhs)

    def joint_part(self, X: np.ndarray) -> np.ndarray:
        """X_θ - M_θb M_bb⁻¹ X_b: what generalized forces X leave on the joints once the
        base acceleration cancels their base rows."""
        return X[self.idx] - self.coupling.T @ self.base_solve(X[:6])


def torque_derivatives(ffm: FreeFloatingModel, com: np.ndarray, theta, w, a) -> tuple:
    """The joint torques τ(θ, θ̇, θ̈) = Ā(θ) θ̈ + c(θ, θ̇) of :func:`torque_terms` and their
    derivatives at samples θ, θ̇, θ̈ (K, n) [rad, rad/s, rad/s²].

    From Pinocchio's RNEA derivatives of the whole free-flyer model at the state with the
    base twist of zero momentum and the base acceleration of free fall, through the two
    conditions that fix the base: the momentum ``M_b(q) v = 0`` (its derivative in q is
    that of ``RNEA(q, 0, v) = M(q) v``, zero gravity) and the base rows of RNEA = 0. The
    base translation that keeps the COM drops out (zero gravity: translation invariance).

    Returns:
        ``(Ā, c, ∂τ/∂θ, ∂τ/∂θ̇)``: (K, n, n) [N m s²/rad], (K, n) [N m], (K, n, n)
        [N m/rad] at fixed θ̇, θ̈, and (K, n, n) [N m s/rad] (= ∂c/∂θ̇).
    """
    model, data, idx = ffm.model, ffm.data, ffm.idx_v
    K, n = len(theta), ffm.robot.n
    A, c = np.empty((K, n, n)), np.empty((K, n))
    d_theta, d_w = np.empty((K, n, n)), np.empty((K, n, n))
    ddq, zero = np.zeros(model.nv), np.zeros(model.nv)
    for k in range(K):
        state = _ZeroMomentumState(ffm, com, theta[k], w[k])
        A[k], c[k] = state.A, state.c
        ddq[idx] = a[k]
        ddq[:6] = -(state.response[:, :-1] @ a[k] + state.response[:, -1])  # free fall
        q, v = state.q, state.v
        dq, dv, _ = (x.copy() for x in pin.computeRNEADerivatives(model, data, q, v, ddq))
        dmomentum = pin.computeRNEADerivatives(model, data, q, zero, v)[0][:6][:, idx]
        dv_base_dtheta = -state.base_solve(dmomentum)
        dv_base_dw = -state.response[:, :-1]
        # the generalized forces' change with the base velocity following; the base
        # acceleration then cancels its base rows, leaving the Schur complement
        d_theta[k] = state.joint_part(dq[:, idx] + dv[:, :6] @ dv_base_dtheta)
        d_w[k] = state.joint_part(dv[:, idx] + dv[:, :6] @ dv_base_dw)
    return A, c, d_theta, d_w


def affine_torques(ffm: FreeFloatingModel, com: np.ndarray, theta, w, a) -> np.ndarray:
    """Joint torques τ_k = Ā(θ_k) θ̈_k + c(θ_k, θ̇_k) (K, n) [N m] of the free-floating robot
    with zero momentum along samples θ, θ̇, θ̈ (K, n) (:func:`torque_terms`)."""
    A, c = torque_terms(ffm, com, theta, w)
    return np.einsum("kij,kj->ki", A, np.asarray(a, dtype=float)) + c
