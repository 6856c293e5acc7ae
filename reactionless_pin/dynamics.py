"""Inverse dynamics of a planned trajectory on the free-floating system.

A plan gives only the joint motion (θ, θ̇, θ̈). On a body in free fall with no
external force and zero initial momentum the rest of the state follows:

* base twist (6 components, base LOCAL frame, Pinocchio's convention) from zero
  generalized momentum of the base, ``M_bb v_b + M_bθ θ̇ = 0`` (CRBA blocks);
  for a reactionless plan its angular part is ~0;
* base acceleration from zero momentum rate: the 6 base rows of the equations
  of motion ``M a + C v = [0; τ]`` (zero gravity), i.e.
  ``a_b = -M_bb⁻¹ (M_bθ θ̈ + (C v)_b)``;
* joint torques ``τ`` = the joint rows of ``RNEA(q, v, a)``.

:class:`FreeFloatingModel` implements these for one state (the simulator in
:mod:`reactionless_pin.simulate` uses it for computed-torque control);
:func:`joint_torques` applies them to every sample of a :class:`Trajectory`, and
:func:`save_torques` writes the result beside the trajectory file.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from .files import atomic_write
from .robot import SpaceRobot
from .trajectory import Trajectory


class EffortLimitWarning(UserWarning):
    """A joint torque exceeds the URDF's effort limit."""


def effort_limits(robot: SpaceRobot) -> np.ndarray:
    """URDF effort limits (n,) [N m or N]; ``inf`` where none is given (missing, 0, not finite)."""
    limit = np.asarray(robot.effort_limit, dtype=float)
    return np.where(np.isfinite(limit) & (limit > 0), limit, np.inf)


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
        effort_limit: |τ| bounds from the URDF (n,), see :func:`effort_limits`.
    """

    def __init__(self, robot: SpaceRobot):
        self.robot = robot
        self.model = pin.Model(robot.model)
        self.model.gravity.setZero()
        self.data = self.model.createData()
        self.idx_v = np.array(
            [self.model.joints[self.model.getJointId(n)].idx_v for n in robot.joint_names]
        )
        self.effort_limit = effort_limits(robot)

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
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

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


@dataclass
class FreeFloatingStates:
    """The free-floating state at every sample of a trajectory.

    Attributes:
        q: Configurations (N, nq).
        v: Velocities (N, nv); base twist in the LOCAL frame.
        a: Accelerations (N, nv).
        tau: Joint torques (N, n) [N m, or N]: joint rows of RNEA.
        base_wrench: Base rows of RNEA (N, 6) [N, N m]: zero up to round-off,
            since no external force acts on the base.
    """

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    base_wrench: np.ndarray


@dataclass
class TorqueProfile:
    """Joint torques of a planned trajectory.

    Attributes:
        t: Sample times (N,) [s].
        tau: Joint torques (N, n) [N m, or N for prismatic joints].
        joint_names: Column order of ``tau``.
        effort_limit: URDF effort limits (n,); ``inf`` where none is given.
        base_wrench: Largest |base row of RNEA| over the samples [N or N m]: a
            self-check, round-off for a consistent free-floating state.
    """

    t: np.ndarray
    tau: np.ndarray
    joint_names: list[str]
    effort_limit: np.ndarray
    base_wrench: float

    @property
    def peak(self) -> np.ndarray:
        """Largest |τ| per joint (n,)."""
        return np.abs(self.tau).max(axis=0)

    @property
    def ratio(self) -> np.ndarray:
        """Peak / effort limit per joint (n,); 0 where the URDF gives no limit."""
        return self.peak / self.effort_limit

    @property
    def exceeded(self) -> list[str]:
        """Names of the joints whose peak torque exceeds the effort limit."""
        return [n for n, r in zip(self.joint_names, self.ratio, strict=True) if r > 1.0]

    def to_dict(self) -> dict:
        """JSON-serialisable summary (no per-sample arrays); no limit is ``None``."""
        return {
            "joints": [
                {
                    "name": name,
                    "peak": float(p),
                    "effort_limit": float(lim) if np.isfinite(lim) else None,
                    "ratio": float(r),
                }
                for name, p, lim, r in zip(
                    self.joint_names, self.peak, self.effort_limit, self.ratio, strict=True
                )
            ],
            "exceeded": self.exceeded,
            "base_wrench": self.base_wrench,
        }


def free_floating_states(robot: SpaceRobot, traj: Trajectory) -> FreeFloatingStates:
    """Recover the full free-floating state at every sample of a trajectory.

    The base pose comes from the file; the base twist and acceleration from zero
    momentum and zero momentum rate (see :class:`FreeFloatingModel`).

    Args:
        robot: The robot the trajectory was planned for.
        traj: The trajectory.

    Returns:
        The states.

    Raises:
        InputError: The robot's joints do not match the trajectory's (the message
            names the missing ones).
    """
    traj.match_robot(robot)
    ffm = FreeFloatingModel(robot)
    N = traj.t.size
    qs = np.empty((N, ffm.model.nq))
    vs = np.empty((N, ffm.model.nv))
    accs = np.empty((N, ffm.model.nv))
    forces = np.empty((N, ffm.model.nv))
    for j in range(N):
        q = ffm.configuration(traj.q[j], traj.base[j])
        v = ffm.velocity(q, traj.qd[j])
        a = ffm.acceleration(q, v, traj.qdd[j])
        qs[j], vs[j], accs[j] = q, v, a
        forces[j] = ffm.generalized_forces(q, v, a)
    return FreeFloatingStates(qs, vs, accs, forces[:, ffm.idx_v], forces[:, :6])


def joint_torques(robot: SpaceRobot, traj: Trajectory, warn: bool = True) -> TorqueProfile:
    """Joint torques that fly the planned trajectory on the free-floating system.

    ``τ`` = joint rows of ``RNEA(q, v, a)`` with the base motion implied by zero
    momentum (paper eq. 1-2: no external force, the system starts at rest).

    Args:
        robot: The robot the trajectory was planned for.
        traj: The trajectory.
        warn: Issue an :class:`EffortLimitWarning` naming the joints whose peak
            torque exceeds the URDF effort limit.

    Returns:
        The torque profile.

    Raises:
        InputError: The robot's joints do not match the trajectory's.
    """
    states = free_floating_states(robot, traj)
    profile = TorqueProfile(
        traj.t.copy(),
        states.tau,
        list(traj.joint_names),
        effort_limits(robot),
        float(np.abs(states.base_wrench).max()),
    )
    if warn and profile.exceeded:
        worst = ", ".join(
            f"{n} {p:.4g} > {lim:.4g}"
            for n, p, lim in zip(
                profile.joint_names, profile.peak, profile.effort_limit, strict=True
            )
            if p > lim
        )
        warnings.warn(
            f"planned torques exceed the URDF effort limits: {worst} [N m]; slow the "
            f"trajectory down (retime to a longer duration) or lower the acceleration limits",
            EffortLimitWarning,
            stacklevel=2,
        )
    return profile


def torques_path(trajectory_path: str | Path) -> Path:
    """Default torque file beside a trajectory: ``traj.npz`` → ``traj_torques.npz``."""
    path = Path(trajectory_path)
    return path.with_name(f"{path.stem}_torques.npz")


def save_torques(path: str | Path, profile: TorqueProfile) -> Path:
    """Write a torque profile as ``.npz`` atomically (no partial file on failure).

    Keys: ``t`` (N,) [s], ``tau`` (N, n) [N m], ``joint_names`` (n,),
    ``effort_limit`` (n,) (``inf``: none), ``peak`` (n,).

    Args:
        path: Destination; :func:`torques_path` gives the one beside a trajectory.
        profile: The torques.

    Returns:
        The path written.

    Raises:
        InputError: The destination folder does not exist.
    """
    arrays = {
        "t": profile.t,
        "tau": profile.tau,
        "joint_names": np.array(profile.joint_names, dtype=str),
        "effort_limit": profile.effort_limit,
        "peak": profile.peak,
    }
    return atomic_write(path, lambda handle: np.savez(handle, **arrays))
