"""Compose a dual-arm free-floating robot from real arm models (example-robot-data).

:func:`compose_dual_arm` writes a URDF with a solid box bus (link ``base``) and
two copies of an arm from example-robot-data (:data:`~reactionless_pin.robot_data.ARMS`)
mounted at the centres of two opposite faces of the box. What it does to each
arm's URDF:

- Every link, joint and material is renamed with the prefix ``arm1_`` /
  ``arm2_``; a joint named like a link (z1's fixed joint ``gripperStator``)
  also gets the suffix ``_joint``, so that every Pinocchio frame name is
  unique. ``<gazebo>`` and ``<transmission>`` elements are dropped.
- A massless, geometry-free root link joined by a fixed joint (the ``world``
  link of z1 and UR5) is removed and its joint's offset folded into the mount.
- Only the movable joints between the root and the flange link are kept as arm
  joints. Every other movable joint (the z1 gripper ``jointGripper``, the Panda
  fingers) becomes a fixed joint frozen at 0 (the z1 gripper's upper stop, the
  fingers closed), so its link's mass stays in the model.
- Mesh file names are rewritten to ``package://<pkg>/<path>``, which resolves
  under :func:`~reactionless_pin.robot_data.package_dirs`; every mesh file is
  checked to exist.
- A fixed frame ``armK_ee`` is added at the arm's flange link
  (:attr:`~reactionless_pin.robot_data.ArmModel.flange`).

Mounting: the arm's base z axis points out of its face along the mount axis
(arm 1 on the + face, arm 2 on the - face) and its base x axis along the bus's
"forward" axis (+x for mounts ``"y"`` and ``"z"``, +y for mount ``"x"``).
"""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

from . import robot_data
from .errors import InputError, RobotError
from .files import atomic_write
from .robot_data import MOUNTS

_MOVABLE = {"revolute", "continuous", "prismatic"}
_JOINT_MOTION_TAGS = ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration")


def compose_dual_arm(
    arm: str | tuple[str, str],
    *,
    out: str | Path,
    base_size: Sequence[float] = (0.6, 0.6, 0.6),
    base_mass: float = 60.0,
    mount: str = "y",
    name: str | None = None,
) -> Path:
    """Write the URDF of two arms on a box bus.

    Args:
        arm: Arm name for both arms (``"z1"``, ``"ur5"``, ``"panda"``), or a pair
            ``(arm1, arm2)``.
        out: Output URDF path; its folder must exist. Written atomically
            (temporary file, then rename): a failure leaves no partial file.
        base_size: Full extents of the box bus (x, y, z) [m].
        base_mass: Bus mass [kg]; its inertia is that of a solid box with the
            COM at the geometric centre.
        mount: Axis (``"x"``, ``"y"`` or ``"z"``) whose two faces carry the arms.
        name: Robot name; default ``dual_<arm>`` or ``dual_<arm1>_<arm2>``.

    Returns:
        The written path.

    Raises:
        InputError: Unknown arm or mount, non-positive or non-finite base size
            or mass, missing output folder, or example-robot-data not installed.
        RobotError: An arm's URDF cannot be composed (a mesh file is missing, no
            single root, the flange link is absent, a joint cannot be frozen at 0).
    """
    arms = _arm_pair(arm)
    models = [robot_data.arm_model(a) for a in arms]
    size = _positive_vector(base_size)
    mass = float(base_mass)
    if not (math.isfinite(mass) and mass > 0):
        raise InputError(f"base mass must be a finite number > 0 [kg], got {base_mass!r}")
    if mount not in MOUNTS:
        raise InputError(f"unknown mount {mount!r}; valid mounts: {', '.join(MOUNTS)}")
    out = Path(out)
    if not out.parent.is_dir():
        raise InputError(f"output folder {out.parent} does not exist; create it first")
    if name is None:
        name = f"dual_{arms[0]}" if arms[0] == arms[1] else f"dual_{arms[0]}_{arms[1]}"

    robot = ET.Element("robot", name=name)
    header = ET.Comment("")
    robot.append(header)
    robot.append(_box_link("base", size, mass))
    frozen = []
    for k, model in enumerate(models, start=1):
        frozen += _append_arm(robot, model, f"arm{k}_", _mount_pose(mount, k, size))
    header.text = (
        f" Composed by reactionless_pin.compose: {arms[0]} and {arms[1]} from example-robot-data "
        f"on a {size[0]:g} x {size[1]:g} x {size[2]:g} m, {mass:g} kg solid box bus (link base), "
        f"mounted on its +{mount} / -{mount} faces. End-effector frames arm1_ee / arm2_ee at the "
        f"flanges {models[0].flange} / {models[1].flange}. Frozen at 0: "
        f"{', '.join(frozen) or 'none'}. "
    )
    names = [e.get("name") for e in robot if e.tag in ("link", "joint")]
    clash = sorted({n for n in names if names.count(n) > 1})
    if clash:
        raise RobotError(out, f"the composition has duplicate link/joint names: {', '.join(clash)}")
    ET.indent(robot, space="  ")
    text = ET.tostring(robot, encoding="unicode")
    page = f'<?xml version="1.0"?>\n{text}\n'.encode()
    # A URDF is meant to be shared: readable by all whatever the umask.
    atomic_write(out, lambda handle: handle.write(page), mode=0o644)
    return out


def _arm_pair(arm: str | tuple[str, str]) -> tuple[str, str]:
    """``(arm, arm)`` for one name, the pair itself for two.

    Raises:
        InputError: Neither one name nor two.
    """
    arms = (arm, arm) if isinstance(arm, str) else tuple(arm) if isinstance(arm, Sequence) else ()
    if len(arms) != 2:
        raise InputError(
            f"give one arm name or a pair of them ({', '.join(sorted(robot_data.ARMS))}), "
            f"got {arm!r}"
        )
    return arms


def _mount_pose(mount: str, k: int, size: np.ndarray) -> pin.SE3:
    """Pose of arm k's base in the bus frame: at the centre of its face, z out of it.

    Arm 1 sits on the + face of the mount axis, arm 2 on the - face; the arm's
    base x axis points along the bus's forward axis (:data:`MOUNTS`).
    """
    axis, forward = MOUNTS[mount]
    sign = 1.0 if k == 1 else -1.0
    position = np.zeros(3)
    position[axis] = sign * size[axis] / 2
    rotation = np.zeros((3, 3))
    rotation[forward, 0] = 1.0
    rotation[axis, 2] = sign
    rotation[:, 1] = np.cross(rotation[:, 2], rotation[:, 0])
    return pin.SE3(rotation, position)


def _positive_vector(values: Sequence[float]) -> np.ndarray:
    try:
        size = np.asarray(values, dtype=float).reshape(3)
    except (TypeError, ValueError):
        raise InputError(f"base size must be three extents (x, y, z) [m], got {values!r}") from None
    if not (np.all(np.isfinite(size)) and np.all(size > 0)):
        raise InputError(f"base size must be three finite extents > 0 [m], got {values!r}")
    return size


def _num(value: float) -> str:
    """A number for the URDF: shortest exact round-trip form, no negative zero."""
    return repr(float(value) + 0.0)


def _box_link(name: str, size: np.ndarray, mass: float) -> ET.Element:
    """Link with a solid-box inertia ``I_xx = m (y² + z²) / 12`` (and cyclic) and box geometry."""
    x, y, z = size
    inertia = {
        "ixx": mass * (y**2 + z**2) / 12,
        "iyy": mass * (x**2 + z**2) / 12,
        "izz": mass * (x**2 + y**2) / 12,
    }
    link = ET.Element("link", name=name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_num(mass))
    ET.SubElement(
        inertial,
        "inertia",
        **{k: _num(v) for k, v in inertia.items()},
        ixy="0",
        ixz="0",
        iyz="0",
    )
    box = " ".join(_num(s) for s in size)
    for tag in ("visual", "collision"):
        element = ET.SubElement(link, tag)
        ET.SubElement(ET.SubElement(element, "geometry"), "box", size=box)
    return link


def _origin(element: ET.Element) -> pin.SE3:
    """Placement of an ``<origin xyz rpy>`` child (identity when absent)."""
    origin = element.find("origin")
    if origin is None:
        return pin.SE3.Identity()
    xyz = np.array([float(v) for v in origin.get("xyz", "0 0 0").split()])
    rpy = np.array([float(v) for v in origin.get("rpy", "0 0 0").split()])
    return pin.SE3(pin.rpy.rpyToMatrix(rpy), xyz)


def _set_origin(element: ET.Element, placement: pin.SE3) -> None:
    origin = element.find("origin")
    if origin is None:
        origin = ET.SubElement(element, "origin")
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    origin.set("xyz", " ".join(_num(v) for v in placement.translation))
    origin.set("rpy", " ".join(_num(v) for v in rpy))


def _is_empty_link(link: ET.Element) -> bool:
    mass = link.find("inertial/mass")
    massless = mass is None or float(mass.get("value", "0")) == 0.0
    return massless and link.find("visual") is None and link.find("collision") is None


def _append_arm(
    robot: ET.Element, model: robot_data.ArmModel, prefix: str, mount: pin.SE3
) -> list[str]:
    """Append one renamed, mounted copy of an arm's URDF to ``robot``.

    Returns:
        The names of the joints frozen at 0.
    """
    urdf = robot_data.arm_urdf(model.name)
    source = ET.parse(urdf).getroot()
    links = {link.get("name"): link for link in source.findall("link")}
    joints = source.findall("joint")
    parent_joint = {j.find("child").get("link"): j for j in joints}
    roots = [n for n in links if n not in parent_joint]
    if len(roots) != 1:
        raise RobotError(urdf, f"has {len(roots)} root links ({', '.join(roots)}); need one")
    root = roots[0]
    dropped = set()
    while _is_empty_link(links[root]):
        children = [j for j in joints if j.find("parent").get("link") == root]
        if len(children) != 1 or children[0].get("type") != "fixed":
            break
        mount = mount * _origin(children[0])
        dropped |= {root, children[0].get("name")}
        root = children[0].find("child").get("link")
    if model.flange not in links:
        raise RobotError(urdf, f"has no flange link {model.flange!r}")
    chain, link = set(), model.flange
    while link != root:
        joint = parent_joint[link]
        chain.add(joint.get("name"))
        link = joint.find("parent").get("link")

    # A joint named like a link (z1's gripperStator) would make two Pinocchio frames of one name.
    joint_names = {
        j.get("name"): prefix + j.get("name") + ("_joint" if j.get("name") in links else "")
        for j in joints
    }
    for material in source.findall("material"):
        robot.append(_renamed(material, prefix, joint_names, urdf))
    for name, link in links.items():
        if name not in dropped:
            robot.append(_renamed(link, prefix, joint_names, urdf))
    frozen = []
    for joint in joints:
        source_name = joint.get("name")
        if source_name in dropped:
            continue
        joint = _renamed(joint, prefix, joint_names, urdf)
        if joint.get("type") in _MOVABLE and source_name not in chain:
            _freeze(joint, urdf)
            frozen.append(joint.get("name"))
        elif joint.get("type") not in _MOVABLE | {"fixed"}:
            raise RobotError(urdf, f"joint {joint.get('name')!r} of type {joint.get('type')!r}")
        robot.append(joint)
    mount_joint = ET.SubElement(robot, "joint", name=f"{prefix}mount", type="fixed")
    ET.SubElement(mount_joint, "parent", link="base")
    ET.SubElement(mount_joint, "child", link=prefix + root)
    _set_origin(mount_joint, mount)
    ET.SubElement(robot, "link", name=f"{prefix}ee")
    ee_joint = ET.SubElement(robot, "joint", name=f"{prefix}ee_joint", type="fixed")
    ET.SubElement(ee_joint, "parent", link=prefix + model.flange)
    ET.SubElement(ee_joint, "child", link=f"{prefix}ee")
    ET.SubElement(ee_joint, "origin", xyz="0 0 0", rpy="0 0 0")
    return frozen


def _freeze(joint: ET.Element, urdf: Path) -> None:
    """Turn a movable joint into a fixed one at 0 (its origin is then unchanged)."""
    limit = joint.find("limit")
    if limit is not None and joint.get("type") != "continuous":
        lower, upper = float(limit.get("lower", "0")), float(limit.get("upper", "0"))
        if not lower <= 0.0 <= upper:
            raise RobotError(
                urdf,
                f"joint {joint.get('name')!r} cannot be frozen at 0, outside its limits "
                f"[{lower:g}, {upper:g}]",
            )
    for tag in _JOINT_MOTION_TAGS:
        for child in joint.findall(tag):
            joint.remove(child)
    joint.set("type", "fixed")


def _renamed(
    element: ET.Element, prefix: str, joint_names: dict[str, str], urdf: Path
) -> ET.Element:
    """Deep copy with names prefixed (joints as in ``joint_names``) and mesh URIs rewritten."""
    element = copy.deepcopy(element)
    if element.tag == "joint":
        element.set("name", joint_names[element.get("name")])
    elif element.tag in ("link", "material"):
        element.set("name", prefix + element.get("name"))
    for tag in ("parent", "child"):
        for ref in element.findall(tag):
            ref.set("link", prefix + ref.get("link"))
    for mimic in element.findall("mimic"):
        mimic.set("joint", joint_names[mimic.get("joint")])
    for material in element.iter("material"):
        if material is not element:
            material.set("name", prefix + material.get("name"))
    for mesh in element.iter("mesh"):
        mesh.set("filename", _mesh_uri(mesh.get("filename"), urdf))
    return element


def _mesh_uri(filename: str, urdf: Path) -> str:
    """``package://<pkg>/<path>`` form of a mesh name, relative to the robots folder.

    Raises:
        RobotError: The mesh file does not exist or lies outside the robots folder.
    """
    try:
        if filename.startswith("package://"):
            path = robot_data.resolve_package_uri(filename)
        else:
            path = urdf.parent / filename.removeprefix("file://")
    except InputError as exc:
        raise RobotError(urdf, f"mesh {filename}: {exc}") from None
    robots = robot_data.robots_dir()
    try:
        relative = path.resolve(strict=True).relative_to(robots)
    except FileNotFoundError:
        raise RobotError(urdf, f"mesh {filename} is missing ({path})") from None
    except ValueError:
        raise RobotError(urdf, f"mesh {filename} lies outside {robots}") from None
    return f"package://{relative.as_posix()}"
