"""The collision geometry of a URDF: its links, ``<collision>`` elements and joints.

Read with the standard library's XML parser: the collision model needs the links'
names, each ``<collision>`` element's origin and geometry (box, cylinder, sphere or
mesh file name and scale) and which links each joint joins, nothing that needs a
mesh library. Mesh files are loaded later, by :mod:`reactionless_pin.collision`,
only for the URDFs that have them.

The numbers are read as yourdfpy reads them (the parser this module replaced, see
``notes/collision.md``): sizes split on spaces or commas, an origin's rotation the
URDF's fixed-axis roll-pitch-yaw, R = Rz(yaw) Ry(pitch) Rx(roll), computed with the
same products, so the collision model's shapes and offsets are bit-identical to the
ones it had.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import RobotError

#: The ``<geometry>`` children the collision model knows.
SHAPES = ("box", "cylinder", "sphere", "mesh")


@dataclass(frozen=True)
class UrdfShape:
    """One ``<geometry>`` of a ``<collision>`` element.

    Attributes:
        kind: One of :data:`SHAPES`.
        size: Box extents (3,) [m], cylinder (radius, length) [m], sphere (radius,) [m];
            empty for a mesh.
        filename: The mesh's ``filename`` attribute as written ('' for a primitive).
        scale: The mesh's ``scale`` (a number or (3,)), None when absent.
    """

    kind: str
    size: np.ndarray
    filename: str = ""
    scale: float | np.ndarray | None = None


@dataclass(frozen=True)
class UrdfCollision:
    """A ``<collision>`` element: its shape placed on its link's frame.

    Attributes:
        link: Name of the link it belongs to.
        origin: Homogeneous transform (4, 4) of the shape in the link frame [m].
        shape: Its geometry.
    """

    link: str
    origin: np.ndarray
    shape: UrdfShape


@dataclass(frozen=True)
class UrdfJoint:
    """A joint: its type and the two links it joins."""

    type: str
    parent: str
    child: str


@dataclass(frozen=True)
class UrdfGeometry:
    """What the collision model reads of a URDF, in the file's order.

    Attributes:
        links: Every link's name.
        collisions: Every ``<collision>`` element, link by link.
        joints: Every joint.
    """

    links: tuple[str, ...]
    collisions: tuple[UrdfCollision, ...]
    joints: tuple[UrdfJoint, ...]


def read_geometry(urdf_path: Path) -> UrdfGeometry:
    """The links, collision elements and joints of a URDF file.

    Args:
        urdf_path: The URDF file.

    Returns:
        Its collision geometry, in the file's order.

    Raises:
        RobotError: The file is not XML, an element misses a required attribute or
            child, a number does not parse, or a ``<collision>`` has no box,
            cylinder, sphere or mesh.
    """
    try:
        root = ElementTree.parse(urdf_path).getroot()
    except (OSError, ElementTree.ParseError) as exc:
        raise RobotError(urdf_path.name, f"does not parse for collision: {exc}") from exc
    try:
        links = root.findall("link")
        collisions = tuple(
            UrdfCollision(
                link.attrib["name"], _origin(element.find("origin")), _shape(element, link)
            )
            for link in links
            for element in link.findall("collision")
        )
        joints = tuple(
            UrdfJoint(joint.get("type", ""), _link_of(joint, "parent"), _link_of(joint, "child"))
            for joint in root.findall("joint")
        )
    except (KeyError, ValueError) as exc:
        raise RobotError(urdf_path.name, f"does not parse for collision: {exc}") from exc
    return UrdfGeometry(tuple(link.attrib["name"] for link in links), collisions, joints)


def _link_of(joint: ElementTree.Element, role: str) -> str:
    element = joint.find(role)
    if element is None or "link" not in element.attrib:
        raise ValueError(f"joint {joint.get('name', '')!r} has no <{role} link=...>")
    return element.attrib["link"]


def _numbers(text: str) -> np.ndarray:
    """A list of numbers separated by spaces or commas."""
    return np.array(text.replace(",", " ").split(), dtype=np.float64)


def _shape(collision: ElementTree.Element, link: ElementTree.Element) -> UrdfShape:
    geometry = collision.find("geometry")
    children = [] if geometry is None else [c for c in geometry if c.tag in SHAPES]
    if not children:
        raise ValueError(
            f"link {link.get('name')!r} has a <collision> without box, cylinder, sphere or "
            f"mesh; add a geometry or remove the element"
        )
    element = children[0]
    if element.tag == "box":
        return UrdfShape("box", _numbers(element.attrib["size"]))
    if element.tag == "cylinder":  # URDF and fcl cylinders both lie along z
        size = [float(element.attrib["radius"]), float(element.attrib["length"])]
        return UrdfShape("cylinder", np.array(size))
    if element.tag == "sphere":
        return UrdfShape("sphere", np.array([float(element.attrib["radius"])]))
    return UrdfShape("mesh", np.zeros(0), element.attrib["filename"], _scale(element))


def _scale(mesh: ElementTree.Element) -> float | np.ndarray | None:
    if "scale" not in mesh.attrib:
        return None
    values = _numbers(mesh.attrib["scale"])
    if len(values) == 0:
        return None
    return float(values[0]) if len(values) == 1 else values


def _origin(element: ElementTree.Element | None) -> np.ndarray:
    """The (4, 4) transform of an ``<origin xyz rpy>`` (identity when absent)."""
    transform = np.eye(4)
    if element is None:
        return transform
    xyz = _numbers(element.get("xyz", "0 0 0"))
    roll, pitch, yaw = _numbers(element.get("rpy", "0 0 0"))
    transform[:3, :3] = _rpy_matrix(roll, pitch, yaw)
    transform[:3, 3] = xyz
    return transform


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll), the URDF's fixed-axis roll-pitch-yaw."""
    si, sj, sk = np.sin(roll), np.sin(pitch), np.sin(yaw)
    ci, cj, ck = np.cos(roll), np.cos(pitch), np.cos(yaw)
    cc, cs, sc, ss = ci * ck, ci * sk, si * ck, si * sk
    return np.array(
        [
            [cj * ck, sj * sc - cs, sj * cc + ss],
            [cj * sk, sj * ss + cc, sj * cs - sc],
            [-sj, cj * si, cj * ci],
        ]
    )
