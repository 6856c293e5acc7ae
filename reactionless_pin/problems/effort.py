"""The URDF effort limits of a generated robot: a factor above the witness's peak torques."""

from __future__ import annotations

import math

from ..dynamics import joint_torques
from ..robot import SpaceRobot
from ..trajectory import Trajectory
from .settings import GeneratorSettings


def effort_limits(
    robot: SpaceRobot, witness: Trajectory, settings: GeneratorSettings
) -> dict[str, float]:
    """URDF effort limits [N m]: ``effort_factor`` times the witness's peak torque.

    The peak of a joint is taken at least ``effort_floor`` times the robot's
    largest peak (and 1e-3 N m), and the limit is rounded up to two significant
    digits.

    Args:
        robot: The robot.
        witness: Its witness (inverse dynamics of the free-floating system).
        settings: ``effort_factor`` and ``effort_floor``.

    Returns:
        Effort limit by joint name [N m].
    """
    peak = joint_torques(robot, witness, warn=False).peak
    floor = settings.effort_floor * float(peak.max())
    return {
        name: _round_up(settings.effort_factor * max(float(p), floor, 1e-3))
        for name, p in zip(robot.joint_names, peak, strict=True)
    }


def _round_up(x: float) -> float:
    """x rounded up to two significant digits (x > 0)."""
    unit = 10.0 ** (math.floor(math.log10(x)) - 1)
    k = math.ceil(x / unit)
    value = float(f"{k * unit:.3g}")
    return value if value >= x else float(f"{(k + 1) * unit:.3g}")  # x / unit rounded down
