"""Random robot designs of a family: bus, joint counts, mounts, axes, links and names."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .design import ArmDesign, LinkDesign, RobotDesign
from .errors import GeneratorError
from .families import Family
from .settings import GeneratorSettings

#: Name pools. Arm prefixes are never a prefix of one another, so joint names
#: sort like their arm prefixes.
# fmt: off
_ARM_PREFIXES = (
    "port", "starboard", "fore", "aft", "dorsal", "ventral", "kilo", "zulu", "mike",
    "oscar", "tango", "echo", "left", "right", "upper", "lower", "grappler", "servicer",
    "Manip", "Boom", "ra", "xb",
)
# fmt: on
_BUS_NAMES = ("bus", "hub", "body", "chassis", "spacecraft", "platform")
_JOINT_WORDS = ("j", "joint", "q", "axis", "rev", "hinge")
_LINK_WORDS = ("link", "seg", "l", "limb", "part")
_TIP_WORDS = ("tool", "ee", "gripper", "tip", "hand", "effector")

#: Outward normals of the bus faces arms are mounted on (planar: the four side faces).
_FACES = ((1, 1.0), (1, -1.0), (0, 1.0), (0, -1.0), (2, 1.0), (2, -1.0))  # (axis, sign)


def draw_design(
    rng: np.random.Generator, family: Family, settings: GeneratorSettings, name: str
) -> RobotDesign:
    """A random robot of a family: bus, joint counts, mounts, axes, links and names.

    Arms sit on distinct bus faces (planar: the four side faces, mounts in the
    plane z = 0 so that no out-of-plane momentum arises). The arm prefixes are
    listed in an order that does not sort when there are several arms, so the
    robot's joint order (Pinocchio sorts sibling subtrees by name) differs from
    the file's.

    Raises:
        GeneratorError: The settings leave no joint count for the family.
    """
    bus_size = tuple(float(round(v, 3)) for v in rng.uniform(0.8, 1.6, 3))
    counts = _joint_counts(rng, family, settings)
    prefixes = [str(p) for p in rng.choice(_ARM_PREFIXES, family.arms, replace=False)]
    if family.arms > 1 and prefixes == sorted(prefixes):
        prefixes.reverse()
    faces = rng.choice(4 if family.planar else 6, family.arms, replace=False)
    arms = tuple(
        _draw_arm(rng, prefix, _FACES[face], count, bus_size, family.planar, settings)
        for prefix, face, count in zip(prefixes, faces, counts, strict=True)
    )
    bus_mass = float(round(rng.uniform(150.0, 500.0), 1))
    return RobotDesign(name, str(rng.choice(_BUS_NAMES)), bus_size, bus_mass, arms, family.planar)


def _joint_counts(rng: np.random.Generator, family: Family, settings: GeneratorSettings):
    """Joints per arm: a total in the family's range, split with each arm in range."""
    lo_arm, hi_arm = settings.joints_per_arm
    lo, hi = settings.planar_joints if family.planar else settings.spatial_joints
    lo, hi = max(lo, family.arms * lo_arm), min(hi, family.arms * hi_arm)
    if lo > hi:
        raise GeneratorError(
            "joints_per_arm",
            settings.joints_per_arm,
            f"a range that lets {family.arms} arm(s) have "
            f"{'planar' if family.planar else 'spatial'}_joints in total",
        )
    counts = [lo_arm] * family.arms
    for _ in range(int(rng.integers(lo, hi + 1)) - sum(counts)):
        open_arms = [i for i, c in enumerate(counts) if c < hi_arm]
        counts[int(rng.choice(open_arms))] += 1
    return counts


def _draw_arm(rng, prefix, face, count, bus_size, planar, settings) -> ArmDesign:
    """An arm of ``count`` links mounted on a bus face ``(axis, sign)``, tilted at random."""
    axis_index, sign = face
    half = np.array(bus_size) / 2
    xyz = rng.uniform(-0.7, 0.7, 3) * half
    xyz[axis_index] = sign * half[axis_index]
    normal = np.zeros(3)
    normal[axis_index] = sign
    deviation = rng.uniform(-0.6, 0.6)
    if planar:
        xyz[2] = 0.0
        rotation = pin.rpy.rpyToMatrix(0.0, 0.0, math.atan2(normal[1], normal[0]) + deviation)
    else:
        roll = rng.uniform(-math.pi, math.pi)
        rotation = _frame_along(normal) @ pin.rpy.rpyToMatrix(roll, 0.0, deviation)
    joint_word, link_word = rng.choice(_JOINT_WORDS), rng.choice(_LINK_WORDS)
    first = int(rng.integers(0, 2))
    links = tuple(
        LinkDesign(
            joint=f"{prefix}_{joint_word}{first + k}",
            link=f"{prefix}_{link_word}{first + k}",
            axis=axis,
            length=float(round(rng.uniform(0.3, 0.9), 3)),
            width=float(round(rng.uniform(0.07, 0.12), 3)),
            mass=float(round(rng.uniform(2.0, 15.0), 2)),
            lower=-float(round(rng.uniform(*settings.position), 3)),
            upper=float(round(rng.uniform(*settings.position), 3)),
            velocity=float(round(rng.uniform(*settings.velocity), 2)),
        )
        for k, axis in enumerate(_draw_axes(rng, count, planar))
    )
    rpy = tuple(float(v) for v in pin.rpy.matrixToRpy(rotation))
    tip = f"{prefix}_{rng.choice(_TIP_WORDS)}"
    return ArmDesign(prefix, tuple(float(v) for v in xyz), rpy, links, tip)


def _frame_along(normal: np.ndarray) -> np.ndarray:
    """A rotation whose x axis is ``normal`` (a unit coordinate axis)."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.5 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, normal)
    y /= np.linalg.norm(y)
    return np.column_stack([normal, y, np.cross(normal, y)])


def _draw_axes(rng: np.random.Generator, count: int, planar: bool) -> list[str]:
    """Joint axes in the link frames: all z (planar), else a random x/y/z sequence.

    A spatial arm uses at least two different axes and never two rolls (x) in
    a row: two rolls about the same line would be one joint twice.
    """
    if planar:
        return ["z"] * count
    while True:
        axes = []
        for _ in range(count):
            choices = ["y", "z"] if axes and axes[-1] == "x" else ["x", "y", "z"]
            axes.append(str(rng.choice(choices)))
        if len(set(axes)) >= min(2, count):
            return axes
