"""Scenario files (TOML) → validated dataclasses.

The format is the contract of DESIGN.md ("Scenario file"). Unknown keys are
errors, so typos are never silently ignored. Checks that need the robot (vector
lengths, frame names, joint limits) are done by :func:`validate_against`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Folder of the built-in scenarios, loadable by name (``planar_table1``).
BUILTIN_SCENARIOS = Path(__file__).resolve().parent / "scenarios"


@dataclass(frozen=True)
class RobotSpec:
    """``[robot]``: which URDF and which frames are the end effectors."""

    urdf: Path
    end_effectors: tuple[str, ...]
    planar: bool | None = None


@dataclass(frozen=True)
class CaptureSpec:
    """``[capture]``: the state at the instant of capture.

    Exactly one of ``joints`` / ``ee_position`` is set, and at most one of
    ``ee_velocity`` / ``joint_velocity`` (neither means capture at rest).
    """

    joints: np.ndarray | None = None  # (n,) rad
    ee_position: np.ndarray | None = None  # (k, 3) m, world frame at the start pose
    ee_orientation: np.ndarray | None = None  # (k, 4) qx qy qz qw, optional
    ee_velocity: np.ndarray | None = None  # (k, 3) m/s, world frame
    joint_velocity: np.ndarray | None = None  # (n,) rad/s


@dataclass(frozen=True)
class LimitsSpec:
    """``[limits]``: a scalar applies to every joint; None for velocity = URDF limits."""

    acceleration: np.ndarray  # rad/s^2, scalar or (n,)
    jerk: np.ndarray  # rad/s^3, scalar or (n,)
    velocity: np.ndarray | None = None  # rad/s, scalar or (n,)


@dataclass(frozen=True)
class ObstacleSpec:
    """One ``[[obstacles]]`` entry.

    ``size`` is the box's full extents (3,), the sphere's radius (1,), or the
    cylinder's radius and length (2,); the pose is in the world frame.
    """

    shape: str  # "box" | "sphere" | "cylinder"
    size: np.ndarray
    position: np.ndarray  # m
    orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    name: str = ""


@dataclass(frozen=True)
class CollisionSpec:
    """``[collision]``: clearance margin [m] and link pairs never checked."""

    margin: float = 0.0
    ignore_pairs: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class PlannerSpec:
    """``[planner]`` settings of Algorithm 1."""

    seed: int = 0
    goal_bias: float = 1.0
    goal_tolerance: float = 0.01  # rad
    time_limit: float = 60.0  # s
    exact_start: bool = True  # steer to the start exactly (issue 4); False: stop within tolerance


@dataclass(frozen=True)
class TimingSpec:
    """``[timing]``: retime to this capture time [s] when set."""

    duration: float | None = None


@dataclass(frozen=True)
class Scenario:
    """A whole scenario file."""

    name: str
    path: Path
    robot: RobotSpec
    start: np.ndarray  # (n,) rad
    capture: CaptureSpec
    limits: LimitsSpec
    obstacles: tuple[ObstacleSpec, ...] = ()
    collision: CollisionSpec = CollisionSpec()
    planner: PlannerSpec = PlannerSpec()
    timing: TimingSpec = TimingSpec()
