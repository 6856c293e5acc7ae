"""Retime a :class:`~reactionless_pin.trajectory.Trajectory` to a prescribed capture time.

The scaling itself is :mod:`reactionless_pin.timescale` (paper Section IV); this
module applies it to trajectory files: the limits come from the file's record,
interpolated velocities are projected exactly onto the reactionless null space,
and the result records the scaling (:class:`~reactionless_pin.record.TimeScalingRecord`,
``meta["time_scaling"]``) and, when known, the path of the original file.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .freefloating import FreeFloatingModel, torque_terms
from .limits import SOLVER_TIGHTENING, Limits
from .path import TorqueMap, as_path
from .record import TimeScalingRecord
from .robot import SpaceRobot
from .settings import TimeScaleSettings
from .timescale import TimeScaling, minimum_time_scaling, retime_samples, time_scale
from .trajectory import MAX_SPACING, Trajectory


@dataclass
class Retimed:
    """A retimed trajectory and the scaling that produced it."""

    trajectory: Trajectory
    scaling: TimeScaling


def retime_trajectory(
    robot: SpaceRobot,
    traj: Trajectory,
    duration: float | None,
    *,
    k: int = 10,
    limits: Limits | None = None,
    enforce_jerk: bool = True,
    original: str | Path | None = None,
) -> Retimed:
    """Retime a trajectory to ``duration`` [s], or to the shortest this family reaches.

    The capture velocity is kept (s2 = 1, eq. 19); the start is at rest, so the
    departure scaling s1 is free. The joint path is unchanged; velocities and
    accelerations follow from the chain rule (eq. 12, 16), the velocities
    projected onto the null space of R(θ) so that the base stays still. The joint
    torques of the free-floating robot stay within the effort limits (where finite)
    along the retimed motion (:func:`torque_map`).

    Args:
        robot: The robot the trajectory was planned for.
        traj: The trajectory (rest at t = 0).
        duration: Requested capture time T [s]; None for the minimum duration.
        k: Segment boundaries of the piecewise scaling (k - 1 segments), ≥ 2.
        limits: Limits; the file's recorded limits if None.
        enforce_jerk: Also bound the jerk inside the segments (default; False is
            the paper's acceleration-only program). The jumps of the acceleration
            at segment boundaries are kept small by the objective and show up in
            the check's finite-difference jerk.
        original: Path of the original file, recorded in the result's record
            (else the original's own record of it is kept).

    Raises:
        InputError: duration ≤ 0, k < 2, or limits missing.
        InfeasibleDuration: ``duration`` is below the proved lower bound of every
            scaling of the path (:mod:`~reactionless_pin.topp`, without the jerk limit),
            stated with the limits that set it, e.g. the acceleration of a joint (exit
            code 2: bad input).
        DurationNotFound: ``duration`` is above that bound but below the shortest
            scaling the minimum-time solve finds; both are stated, with the limits that
            set the latter (exit code 1: not found, since that solve is local).
        TimeScalingFailed: IPOPT failed (exit code 1).
    """
    limits = limits or traj.record.limits(robot)
    # The scaling meets its limits to a relative 1e-8 on its check grid: solve
    # against tightened limits (the torques' too) so that the true limits hold strictly.
    solve_limits = limits.tightened()
    solve_limits = replace(solve_limits, effort=limits.effort * (1.0 - SOLVER_TIGHTENING))
    path = as_path(traj)
    settings = TimeScaleSettings(k=k, enforce_jerk=enforce_jerk)
    torque, names = torque_map(robot, traj.com(robot)), robot.joint_names
    if duration is None:
        scaling = minimum_time_scaling(
            path, solve_limits, settings, torque=torque, joint_names=names
        )
    else:
        scaling = time_scale(
            path, duration, solve_limits, settings, torque=torque, joint_names=names
        )
    tau, q, qd, qdd = retime_samples(path, scaling, dt=MAX_SPACING, project=robot.project)
    record = replace(
        traj.record,
        time_scaling=TimeScalingRecord.of(scaling, original_duration=traj.duration),
        original=traj.record.original if original is None else str(original),
    )
    retimed = Trajectory.from_knots(robot, tau, q, qd, qdd, traj.com(robot), record)
    return Retimed(retimed, scaling)


def torque_map(robot: SpaceRobot, com: np.ndarray) -> TorqueMap:
    """The joint torques along a path for the time scaling (:data:`~reactionless_pin.
    path.TorqueMap`): P = Ā(θ) θ'' + c(θ, θ') and Q = Ā(θ) θ' [N m], from
    :func:`~reactionless_pin.freefloating.torque_terms` (zero momentum, no gravity, so c
    is quadratic in the velocity and the retimed torque is (P ρ - Q a_r) / ρ³)."""
    model = FreeFloatingModel(robot)

    def along(theta: np.ndarray, d1: np.ndarray, d2: np.ndarray):
        A, c = torque_terms(model, com, theta, d1)
        return np.einsum("kij,kj->ki", A, d2) + c, np.einsum("kij,kj->ki", A, d1)

    return along
