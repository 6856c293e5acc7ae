"""A generated problem (:class:`Problem`): robot, scenario and witness, and its folder."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..trajectory import Trajectory
from .families import Family
from .folder import scenario_comment, scenario_toml, write_files
from .verify import Verification


@dataclass(frozen=True)
class Problem:
    """A generated problem: robot, scenario and the witness that proves it feasible.

    Attributes:
        name: Folder and scenario name.
        seed: The seed it was generated from.
        family: Arms, planar or spatial, obstacle or not.
        urdf: URDF text.
        scenario: The scenario in the TOML layout (``robot.urdf = "robot.urdf"``,
            no ``[planner]`` section).
        witness: Reactionless trajectory from the start at rest to the capture
            state, in the robot's joint order.
        joints_per_arm: Joints of each arm, in file order.
        null_space_dimension: Dimension of the reactionless null space at the start.
        verification: The independent check of the written files.
        attempts: Candidates drawn until one passed.
    """

    name: str
    seed: int
    family: Family
    urdf: str
    scenario: dict
    witness: Trajectory
    joints_per_arm: tuple[int, ...]
    null_space_dimension: int
    verification: Verification
    attempts: int

    @property
    def arms(self) -> int:
        """Number of arms."""
        return self.family.arms

    @property
    def planar(self) -> bool:
        """Whether all joint axes are parallel (one reaction constraint)."""
        return self.family.planar

    @property
    def has_obstacle(self) -> bool:
        """Whether a sphere blocks the straight path."""
        return self.family.obstacle

    @property
    def joints(self) -> int:
        """Total number of joints."""
        return len(self.witness.joint_names)

    @property
    def witness_duration(self) -> float:
        """Duration of the witness [s]."""
        return self.witness.duration

    @property
    def displacement(self) -> float:
        """Max-norm distance from start to capture [rad]."""
        return float(np.abs(self.witness.q[-1] - self.witness.q[0]).max())

    def summary(self) -> dict:
        """One row of the suite index (JSON-serialisable)."""
        report = self.verification.report
        return {
            "name": self.name,
            "seed": self.seed,
            "family": self.family.tag,
            "arms": self.arms,
            "joints": self.joints,
            "joints_per_arm": list(self.joints_per_arm),
            "planar": self.planar,
            "null_space_dimension": self.null_space_dimension,
            "has_obstacle": self.has_obstacle,
            "witness_duration": self.witness_duration,
            "displacement": self.displacement,
            "capture_speed": float(np.abs(self.witness.qd[-1]).max()),
            "acceleration": self.scenario["limits"]["acceleration"],
            "jerk": self.scenario["limits"]["jerk"],
            "usage": max(
                report.max_velocity_ratio, report.max_acceleration_ratio, report.max_jerk_ratio_fd
            ),
            "base_rate": report.max_base_rate,
            "min_clearance": report.min_clearance,
            "torque_ratio": self.verification.torque_ratio,
            "attempts": self.attempts,
        }


def write_problem(problem: Problem, folder: str | Path) -> Path:
    """Write ``robot.urdf``, ``scenario.toml`` and ``witness.npz`` into a folder.

    Every file is written atomically, and reproducibly: the same problem gives
    the same bytes.

    Args:
        problem: The problem.
        folder: Destination; created if missing.

    Returns:
        The folder.

    Raises:
        InputError: The folder cannot be created.
    """
    comment = scenario_comment(
        problem.name, problem.seed, problem.family, problem.witness.joint_names
    )
    return write_files(
        Path(folder), problem.urdf, scenario_toml(problem.scenario, comment), problem.witness
    )
