"""A robot design: the bus box and its serial arms of box links, before it is a URDF."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .urdf import design_urdf

#: Gap [in link widths] between a link's collision box and each of its joints.
_BOX_GAP = 0.75


@dataclass(frozen=True)
class LinkDesign:
    """One revolute joint and the link it moves (a box along the link's x axis).

    Attributes:
        joint: Joint name.
        link: Link name.
        axis: Joint axis in the link frame, ``"x"``, ``"y"`` or ``"z"``.
        length: Distance to the next joint [m].
        width: Cross-section of the box [m].
        mass: Link mass [kg].
        lower: Lower position limit [rad].
        upper: Upper position limit [rad].
        velocity: Velocity limit [rad/s].
    """

    joint: str
    link: str
    axis: str
    length: float
    width: float
    mass: float
    lower: float
    upper: float
    velocity: float

    @property
    def box(self) -> tuple[np.ndarray, np.ndarray]:
        """Collision box: centre in the link frame and full extents [m].

        The box stops ``_BOX_GAP`` widths short of both joints, so adjacent links
        never touch.
        """
        gap = _BOX_GAP * self.width
        size = np.array([self.length - 2 * gap, self.width, self.width])
        return np.array([self.length / 2, 0.0, 0.0]), size


@dataclass(frozen=True)
class ArmDesign:
    """A serial arm: mount pose on the bus, links in order, tip frame name."""

    prefix: str
    mount_xyz: tuple[float, float, float]
    mount_rpy: tuple[float, float, float]
    links: tuple[LinkDesign, ...]
    tip: str


@dataclass(frozen=True)
class RobotDesign:
    """A random robot: bus box and arms, in URDF file order."""

    name: str
    bus: str
    bus_size: tuple[float, float, float]
    bus_mass: float
    arms: tuple[ArmDesign, ...]
    planar: bool

    def urdf(self, effort: Mapping[str, float]) -> str:
        """URDF text (:func:`~reactionless_pin.problems.urdf.design_urdf`).

        Args:
            effort: Each joint's effort limit [N m], by joint name.
        """
        return design_urdf(self, effort)

    @property
    def joint_names(self) -> list[str]:
        """Joint names in the file's order (not the robot's)."""
        return [link.joint for arm in self.arms for link in arm.links]

    def boxes(self) -> list[tuple[str, np.ndarray, np.ndarray]]:
        """Every collision box: (link name, centre in the link frame, full extents) [m]."""
        out = [(self.bus, np.zeros(3), np.array(self.bus_size))]
        for arm in self.arms:
            out += [(link.link, *link.box) for link in arm.links]
        return out
