"""Views of a trajectory: meshcat replay and the paper's figures.

* :mod:`.replay`: meshcat scene (robot, obstacles, end-effector paths, base
  frame, capture targets) with an animation, served live on 127.0.0.1 or
  written as a self-contained HTML page.
* :mod:`.figures`: matplotlib figures of the paper (Fig. 3-10).

``reactionless replay`` and ``reactionless plot`` (:mod:`reactionless_pin.cli`)
call them.

This module holds what both views need, without importing meshcat or matplotlib:
the robot a file names, its end effectors and obstacles, and poses at any time.
What a trajectory file records of its origin (URDF, planar flag, end effectors,
scenario, limits, time scaling, original file) is the contract of
:mod:`reactionless_pin.record`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import InputError
from ..obstacles import ObstacleSpec
from ..robot import SpaceRobot
from ..trajectory import Trajectory


def robot_for(traj: Trajectory, urdf: str | Path | None = None) -> SpaceRobot:
    """The robot of a trajectory: ``urdf`` if given, else the recorded one.

    Args:
        traj: The trajectory.
        urdf: URDF path or built-in robot name overriding the record.

    Returns:
        The robot, checked against the file's joint names, with the recorded
        planar flag if there is one (:meth:`PlanRecord.robot`).

    Raises:
        InputError: No URDF is given or recorded, or the robot's joints are not
            the file's (the message names the missing joints).
        RobotError: The URDF does not load, or the planar flag does not apply to it.
    """
    return traj.record.robot(urdf, joints=traj.joint_names)


def require_output_folder(path: str | Path) -> Path:
    """The output path, after checking that its folder exists (before any work is done).

    Raises:
        InputError: The folder does not exist (the message names it).
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"output folder {folder} does not exist; create it or pick another path")
    return path


def check_robot(robot: SpaceRobot, traj: Trajectory) -> None:
    """Raise :class:`InputError` naming the missing joints if robot and file differ."""
    traj.match_robot(robot)


def end_effectors(robot: SpaceRobot, traj: Trajectory) -> list[str]:
    """End-effector frames: the recorded ones, else the tip of every leaf joint.

    The tip of a leaf joint (one without child joints) is the last body frame
    attached to it, e.g. ``arm1_ee`` on ``joint3`` of the planar robot.

    Raises:
        FrameNotFound: A recorded frame is not in the robot.
    """
    names = traj.record.end_effectors
    if names:
        for name in names:
            robot.frame_id(name)
        return list(names)
    model = robot.model
    parents = set(model.parents[2:])
    tips = {}
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint not in parents:
            tips[frame.parentJoint] = frame.name
    return [tips[j] for j in sorted(tips) if j >= 2]


def obstacles(traj: Trajectory, where: str = "trajectory") -> list[ObstacleSpec]:
    """Obstacles of the recorded scenario (none if the file has no scenario).

    Args:
        traj: The trajectory.
        where: Name of the file, for messages.

    Raises:
        TrajectoryFileError: An entry is malformed (see :meth:`PlanRecord.obstacles`).
    """
    return traj.record.obstacles(where)


def poses_at(traj: Trajectory, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint positions and base poses at arbitrary times, by interpolation of the samples.

    Linear in θ and in the base position; normalised linear interpolation of the
    base quaternion (the samples are ≤ 0.01 s apart, so the error is second
    order in the spacing). Times are clamped to ``[t[0], t[-1]]``.

    Returns:
        theta (m, n) [rad] and base (m, 7): position [m] and quaternion (x, y, z, w).
    """
    t = traj.t
    times = np.clip(np.asarray(times, float), t[0], t[-1])
    j = np.clip(np.searchsorted(t, times, side="right") - 1, 0, t.size - 2)
    u = ((times - t[j]) / (t[j + 1] - t[j]))[:, None]
    theta = (1 - u) * traj.q[j] + u * traj.q[j + 1]
    base = (1 - u) * traj.base[j] + u * traj.base[j + 1]
    q0, q1 = traj.base[j, 3:], traj.base[j + 1, 3:].copy()
    q1[np.sum(q0 * q1, axis=1) < 0] *= -1  # same hemisphere
    quat = (1 - u) * q0 + u * q1
    base[:, 3:] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    return theta, base


def configuration(robot: SpaceRobot, theta: np.ndarray, base: np.ndarray) -> np.ndarray:
    """Pinocchio q for joint positions and a base pose (position + quaternion x, y, z, w)."""
    q = robot.configuration(theta, base[:3])
    q[3:7] = base[3:7]
    return q


def frame_paths(
    robot: SpaceRobot, traj: Trajectory, frames: Sequence[str], samples: np.ndarray | None = None
) -> np.ndarray:
    """World positions (m, k, 3) [m] of frames at samples (default all), file base pose."""
    ids = [robot.frame_id(f) for f in frames]
    idx = np.arange(traj.t.size) if samples is None else np.asarray(samples)
    out = np.empty((idx.size, len(ids), 3))
    for row, j in enumerate(idx):
        pin.framesForwardKinematics(
            robot.model, robot.data, configuration(robot, traj.q[j], traj.base[j])
        )
        out[row] = [robot.data.oMf[i].translation for i in ids]
    return out


def plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two in-plane unit axes (e1, e2) with e1 × e2 = normal: world x and y for a z normal."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    if abs(abs(normal[2]) - 1.0) < 1e-9:
        e1 = np.array([1.0, 0.0, 0.0])
    else:
        e1 = np.cross([0.0, 0.0, 1.0], normal)
        e1 /= np.linalg.norm(e1)
    return e1, np.cross(normal, e1)


def arm_groups(robot: SpaceRobot) -> list[list[str]]:
    """Joint names grouped by arm: one group per joint mounted on the base, with its subtree."""
    model = robot.model
    root_of = {}
    for jid in range(2, model.njoints):
        parent = model.parents[jid]
        root_of[jid] = jid if parent == 1 else root_of[parent]
    groups: dict[int, list[str]] = {}
    for jid in range(2, model.njoints):
        groups.setdefault(root_of[jid], []).append(model.names[jid])
    return [groups[k] for k in sorted(groups)]
