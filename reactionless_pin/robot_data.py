"""Where the robot models of example-robot-data are installed.

The ``example-robot-data`` wheel (built with cmeel) ships no Python module: its
files live under ``<site-packages>/cmeel.prefix/share/example-robot-data/robots/``,
one ROS-style package per robot (``z1_description/``, ``ur_description/``,
``panda_description/``, ...). Its own URDFs name meshes
``package://example-robot-data/robots/<pkg>/...``; the URDFs this toolkit writes
name them ``package://<pkg>/...``. Both resolve with :func:`package_dirs`.

Search order of :func:`robots_dir`:

1. ``$EXAMPLE_ROBOT_DATA_MODEL_DIR`` (the robots folder itself, as in
   example-robot-data's own loader); an error if set but not such a folder.
2. ``$ROS_PACKAGE_PATH``: each entry that is, or contains,
   ``example-robot-data/robots`` or that holds the arm packages directly.
3. The installed ``example-robot-data`` distribution (``importlib.metadata``).
4. ``share/example-robot-data/robots`` below ``sys.prefix`` and below every
   ``sys.path`` entry's ``cmeel.prefix``.
"""

from __future__ import annotations

import functools
import os
import sys
from dataclasses import dataclass
from pathlib import Path

from .errors import InputError

#: Environment variable naming the robots folder (example-robot-data's convention).
MODEL_DIR_ENV = "EXAMPLE_ROBOT_DATA_MODEL_DIR"

_SHARE_SUBDIR = Path("share") / "example-robot-data" / "robots"


@dataclass(frozen=True)
class ArmModel:
    """One arm of example-robot-data that :mod:`reactionless_pin.compose` can mount.

    Attributes:
        name: Short name (``"z1"``).
        urdf: URDF path relative to the robots folder.
        flange: Link of the URDF that the end-effector frame is attached to: the
            tool flange of the last arm joint.
    """

    name: str
    urdf: str
    flange: str


#: How :func:`~reactionless_pin.compose.compose_dual_arm` mounts the arms on the bus:
#: mount axis → index of the face normal and of the arm's forward (base x) axis.
MOUNTS = {"x": (0, 1), "y": (1, 0), "z": (2, 0)}

#: The arms, by short name. Flanges: z1 ``gripperStator`` (the gripper housing's
#: origin, on the flange face of link06, 0.051 m past joint6); UR5 ``tool0``
#: (the ROS-Industrial flange frame); Panda ``panda_link8`` (the flange, 0.107 m
#: past joint7, before the hand).
ARMS: dict[str, ArmModel] = {
    arm.name: arm
    for arm in (
        ArmModel("z1", "z1_description/urdf/z1.urdf", "gripperStator"),
        ArmModel("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0"),
        ArmModel("panda", "panda_description/urdf/panda.urdf", "panda_link8"),
    )
}


#: ROS packages of the arms (``z1_description``, ...): a robots folder holds at least one.
_ARM_PACKAGES = sorted({Path(arm.urdf).parts[0] for arm in ARMS.values()})


def _is_robots_dir(path: Path) -> bool:
    """Whether ``path`` holds the package folder of at least one known arm."""
    return any((path / package).is_dir() for package in _ARM_PACKAGES)


def _from_ros_package_path(ros_package_path: str) -> Path | None:
    for entry in ros_package_path.split(os.pathsep):
        if not entry:
            continue
        root = Path(entry).expanduser()
        candidates = [root / "example-robot-data" / "robots", root]
        if root.name == "example-robot-data":
            candidates.insert(0, root / "robots")
        for candidate in candidates:
            if _is_robots_dir(candidate):
                return candidate
    return None


def _from_distribution() -> Path | None:
    import importlib.metadata  # ~20 ms: only when the robots are looked up this way

    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    marker = _SHARE_SUBDIR.parts
    for file in dist.files or ():
        parts = Path(file).parts
        for i in range(len(parts) - len(marker) + 1):
            if parts[i : i + len(marker)] == marker:
                candidate = Path(dist.locate_file(Path(*parts[: i + len(marker)])))
                if _is_robots_dir(candidate):
                    return candidate
                break
    return None


def _prefix_candidates() -> list[Path]:
    prefixes = [Path(sys.prefix)] + [Path(p) / "cmeel.prefix" for p in sys.path if p]
    return [prefix / _SHARE_SUBDIR for prefix in prefixes]


def robots_dir() -> Path:
    """The folder holding example-robot-data's robot packages (``z1_description/``, ...).

    The search is cached per value of the two environment variables.

    Returns:
        The absolute folder (see the module docstring for the search order).

    Raises:
        InputError: ``$EXAMPLE_ROBOT_DATA_MODEL_DIR`` is set but is not such a
            folder, or example-robot-data is not installed.
    """
    return _robots_dir(os.environ.get(MODEL_DIR_ENV), os.environ.get("ROS_PACKAGE_PATH"))


@functools.lru_cache(maxsize=8)
def _robots_dir(model_dir: str | None, ros_package_path: str | None) -> Path:
    if model_dir:
        path = Path(model_dir).expanduser()
        if not _is_robots_dir(path):
            raise InputError(
                f"{MODEL_DIR_ENV}={model_dir} is not example-robot-data's robots folder (it has "
                f"none of {', '.join(_ARM_PACKAGES)}); point it to "
                f".../share/example-robot-data/robots or unset it"
            )
        return path.resolve()
    found = _from_ros_package_path(ros_package_path or "") or _from_distribution()
    if found is None:
        found = next((p for p in _prefix_candidates() if _is_robots_dir(p)), None)
    if found is None:
        raise InputError(
            "example-robot-data is not installed (no share/example-robot-data/robots found "
            f"through {MODEL_DIR_ENV}, ROS_PACKAGE_PATH, the installed distribution or "
            f"{sys.prefix}); run `pip install example-robot-data` or set {MODEL_DIR_ENV}"
        )
    return found.resolve()


def package_dirs() -> list[Path]:
    """Folders in which ``package://<pkg>/<path>`` URIs resolve as ``<dir>/<pkg>/<path>``.

    Returns:
        The robots folder (``package://z1_description/...``, as written by
        :mod:`reactionless_pin.compose`) and, when the standard layout is in
        place, the ``share`` folder above it, for example-robot-data's own
        ``package://example-robot-data/robots/...`` URIs.

    Raises:
        InputError: As :func:`robots_dir`.
    """
    robots = robots_dir()
    dirs = [robots]
    if robots.name == "robots" and robots.parent.name == "example-robot-data":
        dirs.append(robots.parent.parent)
    return dirs


def resolve_package_uri(uri: str) -> Path:
    """The file a ``package://<pkg>/<path>`` URI names, looked up in :func:`package_dirs`.

    Raises:
        InputError: The URI is not a ``package://`` URI, or no folder holds the file.
    """
    prefix = "package://"
    if not uri.startswith(prefix) or "/" not in uri[len(prefix) :]:
        raise InputError(f"{uri!r} is not a package://<package>/<path> URI")
    dirs = package_dirs()
    for folder in dirs:
        path = folder / uri[len(prefix) :]
        if path.is_file():
            return path
    raise InputError(
        f"{uri} resolves to no file in {', '.join(map(str, dirs))}; reinstall "
        f"example-robot-data or set {MODEL_DIR_ENV}"
    )


def arm_model(name: str) -> ArmModel:
    """The :class:`ArmModel` of a short arm name.

    Raises:
        InputError: Unknown name; the message lists the valid ones.
    """
    try:
        return ARMS[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown arm {name!r}; valid arms: {', '.join(sorted(ARMS))}") from None


def arm_urdf(name: str) -> Path:
    """Path of an arm's URDF in example-robot-data.

    Args:
        name: One of :data:`ARMS` (``"z1"``, ``"ur5"``, ``"panda"``).

    Returns:
        The URDF file.

    Raises:
        InputError: Unknown name (the valid names are listed), or the file is
            missing from the installed example-robot-data.
    """
    path = robots_dir() / arm_model(name).urdf
    if not path.is_file():
        raise InputError(
            f"{path} is missing from example-robot-data; reinstall it (pip install "
            f"--force-reinstall example-robot-data) or set {MODEL_DIR_ENV}"
        )
    return path
