"""Static obstacles: the spec, the shape table, its validation and the world rotation.

An obstacle is a box, a sphere or a cylinder at a fixed pose in the world frame
(DESIGN.md, scenario ``[[obstacles]]``). Scenario files, trajectory metadata,
the collision model and the views all read obstacles through this module;
each caller turns a failed check into its own error (a scenario file names
``obstacles[i].size``, a trajectory file ``meta.scenario.obstacles[i].size``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NoReturn

import numpy as np
import pinocchio as pin

#: Per shape: the number of ``size`` values [m] and their meaning.
SHAPES: dict[str, tuple[int, str]] = {
    "box": (3, "[x, y, z] full extents"),
    "sphere": (1, "radius (a number or [r])"),
    "cylinder": (2, "[radius, length]"),
}

#: A quaternion whose norm is this close to 1 is accepted (and normalised); farther is an error.
UNIT_TOLERANCE = 1e-6

#: ``fail(field, why)``: raise the caller's error for ``field`` ("shape", "size",
#: "position", "orientation", "name", or "" for the whole entry).
Fail = Callable[[str, str], NoReturn]


@dataclass(frozen=True)
class ObstacleSpec:
    """One ``[[obstacles]]`` entry.

    ``size`` is the box's full extents (3,), the sphere's radius (1,), or the
    cylinder's radius and length (2,) [m]; the pose is in the world frame:
    ``position`` [m] and ``orientation`` a unit quaternion (qx, qy, qz, qw).
    """

    shape: str  # "box" | "sphere" | "cylinder"
    size: np.ndarray
    position: np.ndarray  # m
    orientation: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    name: str = ""


def shape_names() -> str:
    """The shapes as a phrase for messages: ``"box, sphere, cylinder"``."""
    return ", ".join(SHAPES)


def check_obstacle(spec: ObstacleSpec, index: int, fail: Fail) -> ObstacleSpec:
    """Validate an obstacle; the same obstacle with float arrays, a unit quaternion and a name.

    Args:
        spec: The obstacle.
        index: Its position in the list: an unnamed obstacle is ``obstacle<index>``.
        fail: Raises the caller's error (see :data:`Fail`).

    Returns:
        The obstacle with ``size``, ``position``, ``orientation`` as float arrays,
        the quaternion divided by its norm.

    Raises:
        Whatever ``fail`` raises: an unknown shape, a size of the wrong count or
        not finite and > 0, a position that is not 3 finite numbers, or an
        orientation that is not a unit quaternion (within :data:`UNIT_TOLERANCE`).
    """
    if not isinstance(spec.shape, str) or spec.shape not in SHAPES:
        fail("shape", f"must be one of {shape_names()}, got {spec.shape!r}")
    count, meaning = SHAPES[spec.shape]
    size = _floats(spec.size, "size", fail)
    if size.shape != (count,) or not np.all(np.isfinite(size)) or np.any(size <= 0):
        fail(
            "size",
            f"must be {count} finite numbers > 0 [m] for a {spec.shape} ({meaning}), "
            f"got {size.tolist()}",
        )
    position = _floats(spec.position, "position", fail)
    if position.shape != (3,) or not np.all(np.isfinite(position)):
        fail("position", f"must be 3 finite numbers [m], got {position.tolist()}")
    quat = _floats(spec.orientation, "orientation", fail)
    norm = float(np.linalg.norm(quat)) if quat.shape == (4,) else np.nan
    if not abs(norm - 1.0) <= UNIT_TOLERANCE:
        fail("orientation", f"must be a unit quaternion [qx, qy, qz, qw], got {quat.tolist()}")
    return ObstacleSpec(spec.shape, size, position, quat / norm, spec.name or f"obstacle{index}")


def obstacle_from_dict(entry: Any, index: int, fail: Fail) -> ObstacleSpec:
    """An obstacle from the scenario layout ``{shape, size, position, orientation?, name?}``.

    This reads the entries a trajectory's metadata carries (``scenario_to_dict``
    wrote them); scenario files are read, with their own messages, by
    :mod:`reactionless_pin.scenario`.

    Raises:
        Whatever ``fail`` raises: the entry is not a mapping, lacks shape, size or
        position, or fails :func:`check_obstacle`.
    """
    if not isinstance(entry, dict):
        fail("", f"must be a table {{shape, size, position, orientation, name}}, got {entry!r}")
    for key in ("shape", "size", "position"):
        if key not in entry:
            fail(key, "is missing")
    name = entry.get("name", "")
    if not isinstance(name, str):
        fail("name", f"must be a string, got {name!r}")
    spec = ObstacleSpec(
        entry["shape"],
        entry["size"],
        entry["position"],
        entry.get("orientation", [0.0, 0.0, 0.0, 1.0]),
        name,
    )
    return check_obstacle(spec, index, fail)


def obstacle_rotation(obstacle: ObstacleSpec) -> np.ndarray:
    """World rotation (3, 3) of an obstacle; its quaternion (x, y, z, w) is normalised first."""
    quat = np.asarray(obstacle.orientation, dtype=float)
    return np.array(pin.Quaternion(quat / float(np.linalg.norm(quat))).toRotationMatrix())


def _floats(value: Any, key: str, fail: Fail) -> np.ndarray:
    try:
        return np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        fail(key, f"must be numbers, got {value!r}")
