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

:class:`~reactionless_pin.freefloating.FreeFloatingModel` implements these for one
state (the simulator in :mod:`reactionless_pin.simulate` uses it for computed-torque
control);
:func:`joint_torques` applies them to every sample of a :class:`Trajectory`, and
:func:`save_torques` writes the result beside the trajectory file.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import atomic_write
from .freefloating import FreeFloatingModel
from .limits import urdf_effort
from .robot import SpaceRobot
from .trajectory import Trajectory


class EffortLimitWarning(UserWarning):
    """A joint torque exceeds the URDF's effort limit."""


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
        urdf_effort(robot),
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
