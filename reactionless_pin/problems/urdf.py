"""The URDF text of a robot design: box links with uniform inertia, revolute joints, tip frames.

Every number is written with full precision (``repr``), so that the same design
gives the same bytes and the robot loads exactly as designed.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .design import ArmDesign, LinkDesign, RobotDesign

#: Joint axis in the link frame → URDF ``axis xyz``.
_AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}


def design_urdf(design: RobotDesign, effort: Mapping[str, float]) -> str:
    """URDF text of a design, in its file order (bus, then each arm from mount to tip).

    Args:
        design: The robot design.
        effort: Each joint's effort limit [N m], by joint name.

    Raises:
        KeyError: A joint of the design has no effort limit.
    """
    parts = [
        f'<?xml version="1.0"?>\n<robot name="{design.name}">',
        _link(design.bus, design.bus_mass, np.zeros(3), np.array(design.bus_size)),
    ]
    for arm in design.arms:
        parts += _arm(arm, design.bus, effort)
    parts.append("</robot>\n")
    return "\n".join(parts)


def _arm(arm: ArmDesign, bus: str, effort: Mapping[str, float]) -> list[str]:
    """The elements of one arm: a joint and a link per link design, then the fixed tip frame."""
    parts, parent = [], bus
    for k, link in enumerate(arm.links):
        if k == 0:
            origin = f'<origin xyz="{_v(arm.mount_xyz)}" rpy="{_v(arm.mount_rpy)}"/>'
        else:
            origin = f'<origin xyz="{_f(arm.links[k - 1].length)} 0 0"/>'
        parts.append(_joint(link, parent, origin, effort[link.joint]))
        centre, size = link.box
        parts.append(_link(link.link, link.mass, centre, size, link.length))
        parent = link.link
    parts.append(
        f'<joint name="{arm.tip}_mount" type="fixed"><parent link="{parent}"/>'
        f'<child link="{arm.tip}"/><origin xyz="{_f(arm.links[-1].length)} 0 0"/>'
        f'</joint>\n<link name="{arm.tip}"/>'
    )
    return parts


def _joint(link: LinkDesign, parent: str, origin: str, effort: float) -> str:
    """The revolute joint that moves ``link``, with its limits (effort [N m])."""
    return (
        f'<joint name="{link.joint}" type="revolute"><parent link="{parent}"/>'
        f'<child link="{link.link}"/>{origin}<axis xyz="{_AXES[link.axis]}"/>'
        f'<limit lower="{_f(link.lower)}" upper="{_f(link.upper)}" '
        f'velocity="{_f(link.velocity)}" effort="{_f(effort)}"/></joint>'
    )


def _link(name, mass, centre, size, length=None) -> str:
    """A link with a uniform box inertia and a box collision element.

    The inertia is that of the box ``length x w x w`` centred at ``length/2``
    (the whole link) when ``length`` is given, else of the collision box itself.
    """
    inertia_size = size if length is None else np.array([length, size[1], size[2]])
    com = centre if length is None else np.array([length / 2, 0.0, 0.0])
    x, y, z = inertia_size
    moments = mass * np.array([y * y + z * z, x * x + z * z, x * x + y * y]) / 12
    return (
        f'<link name="{name}"><inertial><origin xyz="{_v(com)}"/><mass value="{_f(mass)}"/>'
        f'<inertia ixx="{_f(moments[0])}" ixy="0" ixz="0" iyy="{_f(moments[1])}" iyz="0" '
        f'izz="{_f(moments[2])}"/></inertial><collision><origin xyz="{_v(centre)}"/>'
        f'<geometry><box size="{_v(size)}"/></geometry></collision></link>'
    )


def _f(x: float) -> str:
    """A number with full precision."""
    return repr(float(x))


def _v(xs) -> str:
    """A vector, space-separated, with full precision."""
    return " ".join(_f(x) for x in xs)
