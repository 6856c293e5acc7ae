"""One candidate problem being drawn: what its drawing steps share."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..collision import CollisionModel
from ..limits import Limits
from ..robot import SpaceRobot
from .design import RobotDesign
from .families import Family
from .settings import GeneratorSettings


@dataclass(frozen=True)
class Draw:
    """What the steps of one candidate share.

    Attributes:
        rng: The problem's random stream (every draw advances it).
        settings: What the generator draws from.
        family: Arms, planar or spatial, obstacle or not.
        design: The robot's design.
        robot: The robot loaded from a draft URDF of the design.
        limits: The candidate's joint limits.
        checker: Self-collision model at ``margin + clearance`` [m], no obstacle.
    """

    rng: np.random.Generator
    settings: GeneratorSettings
    family: Family
    design: RobotDesign
    robot: SpaceRobot
    limits: Limits
    checker: CollisionModel
