"""A commented template scenario for any robot (``reactionless init URDF``).

:func:`scenario_template` writes the TOML text of a scenario that plans as
written with the default planner settings, for a user to edit into their task:

* the joints in the robot's joint order (Pinocchio's) with their limits, and
  every per-joint vector as a table by joint name (so the order cannot be wrong);
* end-effector candidates: the body frames at the tip of every chain (leaf
  joint); the default is one per chain (:func:`chain_tips`);
* a rest pose (:func:`rest_pose`): the zero pose clipped into the joint limits
  if it is collision-free and away from singularities, else the first such
  pose of a deterministic list of bent poses;
* an example capture (:func:`example_capture`): the end of a reactionless path
  from the rest pose (the null-space flow of eq. 2, integrated with RK4), with a
  small joint velocity in the null space there (the joint-space capture form);
* the limits block, and the optional tables commented out.

The text is a tomlkit document (the comments are its comment items; every float
is written as Python's ``repr``, so it reads back exactly). It is read back and
checked before it is returned (the scenario loads, fits its robot, its start and
capture are free and the capture velocity is reactionless), so that what
``init`` writes is a valid scenario.
"""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin
import tomlkit
import tomllib
from tomlkit.items import Item, SingleKey, Table
from tomlkit.toml_document import TOMLDocument

from .capture import SINGULARITY_WARNING, stacked_singular_values, start_com
from .collision import CollisionModel
from .errors import InputError
from .pipeline import prepare
from .planner import PlannerSettings
from .robot import SpaceRobot, builtin_robots, resolve_urdf
from .robot_data import package_dirs
from .scenario import scenario_from_dict


@dataclass(frozen=True)
class TemplateSettings:
    """What :func:`scenario_template` writes and how it searches.

    Attributes:
        acceleration: Acceleration limit of every joint [rad/s²].
        jerk: Jerk limit of every joint [rad/s³].
        limit_margin: Distance the capture path keeps from the position limits
            [rad], at most 5 % of a joint's range; the rest pose keeps twice it.
        bend: Amplitudes of the bent rest poses tried after the zero pose [rad].
        displacement: Length of the reactionless path to the capture [rad, 2-norm].
        step: Step of its integration [rad]; every step is checked for collisions.
        capture_speed: Largest joint speed at the capture [rad/s].
        digits: Decimals of the written rest and capture joints.
    """

    acceleration: float = 1.0
    jerk: float = 10.0
    limit_margin: float = 0.1
    bend: tuple[float, ...] = (0.3, 0.6, 0.9)
    displacement: float = 0.4
    step: float = 0.02
    capture_speed: float = 0.05
    digits: int = 6


def chain_tips(robot: SpaceRobot) -> dict[str, list[str]]:
    """Body frames attached to each leaf joint (one without child joints), in model order.

    Returns:
        Leaf joint name → its body frames, e.g. ``{"joint3": ["arm1_link3", "arm1_ee"]}``.
    """
    model = robot.model
    parents = set(model.parents[2:])
    tips: dict[str, list[str]] = {}
    for frame in model.frames:
        joint = frame.parentJoint
        if joint >= 2 and joint not in parents and frame.type == pin.FrameType.BODY:
            tips.setdefault(model.names[joint], []).append(frame.name)
    return tips


def default_end_effectors(tips: dict[str, list[str]]) -> list[str]:
    """One frame per chain: the last one named like an end effector (``*ee``), else the last."""
    chosen = []
    for frames in tips.values():
        named = [f for f in frames if f.lower().endswith("ee")]
        chosen.append((named or frames)[-1])
    return chosen


class PoseSearch:
    """The checks the rest pose and the capture path must pass, on one robot.

    Args:
        robot: The robot.
        frames: Its end-effector frames (for the singularity test).
        settings: Margins and steps.

    Raises:
        RobotError: The robot's collision geometry cannot be read.
    """

    def __init__(self, robot: SpaceRobot, frames: list[str], settings: TemplateSettings):
        self.robot = robot
        self.frames = frames
        self.settings = settings
        self.collision = CollisionModel.from_robot(robot, package_dirs=package_dirs())
        span = robot.upper - robot.lower
        self.margin = np.minimum(
            settings.limit_margin, 0.05 * np.where(np.isfinite(span), span, np.inf)
        )
        self.lower, self.upper = robot.lower + self.margin, robot.upper - self.margin

    def round(self, theta: np.ndarray) -> np.ndarray:
        """θ to the written decimals."""
        return np.round(theta, self.settings.digits) + 0.0  # + 0.0: no -0.0 in the file

    def inside(self, theta: np.ndarray) -> bool:
        """Inside the position limits by the margin."""
        return bool(np.all(theta >= self.lower) and np.all(theta <= self.upper))

    def well_conditioned(self, theta: np.ndarray) -> bool:
        """Away from a dynamic singularity (the stacked [J; R], as ``info --scenario``)."""
        sv = stacked_singular_values(self.robot, theta, self.frames)
        return bool(sv[-1] >= SINGULARITY_WARNING)

    def usable(self, theta: np.ndarray, com: np.ndarray) -> bool:
        """Inside, away from singularities and collision-free with the COM at ``com`` [m]."""
        return (
            self.inside(theta)
            and self.well_conditioned(theta)
            and self.collision.is_free(theta, com)
        )


def rest_pose(search: PoseSearch) -> np.ndarray:
    """The zero pose clipped into the limits, else the first usable bent pose.

    Bent poses, in order for each amplitude a of ``settings.bend``: every joint at
    +a, -a, +a, ... (a zigzag), the opposite zigzag, all at +a, all at -a, each
    clipped into the limits less twice the margin (so that the capture path, which
    keeps the margin, can leave it in every direction). Usable: collision-free (the
    COM with the base at the origin) and away from a dynamic singularity.

    Raises:
        InputError: No candidate is usable.
    """
    n = search.robot.n
    zigzag = (-1.0) ** np.arange(n)
    candidates = [np.zeros(n)]
    for a in search.settings.bend:
        candidates += [a * zigzag, -a * zigzag, np.full(n, a), np.full(n, -a)]
    lower, upper = search.lower + search.margin, search.upper - search.margin
    for candidate in candidates:
        theta = search.round(np.clip(candidate, lower, upper))
        if search.usable(theta, start_com(search.robot, theta)):
            return theta
    raise InputError(
        f"no rest pose of {search.robot.urdf_path.name} among the zero pose and "
        f"{len(candidates) - 1} bent ones is collision-free, inside the limits and away from "
        f"singularities; write the scenario's start by hand (reactionless info prints the joints)"
    )


def _flow(robot: SpaceRobot, theta: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """Unit reactionless direction P(θ) u (the null-space flow; eq. 2: R P u = 0)."""
    w = robot.project(theta, direction)
    return w / np.linalg.norm(w)


def _path_end(search: PoseSearch, start: np.ndarray, direction: np.ndarray) -> np.ndarray | None:
    """End of the null-space flow from ``start`` over ``displacement`` (RK4), None if blocked."""
    robot, s = search.robot, search.settings
    if np.linalg.norm(robot.project(start, direction)) < 1e-6:
        return None
    com = start_com(robot, start)
    theta, h = start.copy(), s.step
    for _ in range(round(s.displacement / h)):
        k1 = _flow(robot, theta, direction)
        k2 = _flow(robot, theta + h / 2 * k1, direction)
        k3 = _flow(robot, theta + h / 2 * k2, direction)
        k4 = _flow(robot, theta + h * k3, direction)
        theta = theta + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not (search.inside(theta) and search.collision.is_free(theta, com)):
            return None
    theta = search.round(theta)
    return theta if search.usable(theta, com) else None


def example_capture(search: PoseSearch, start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A capture reached from ``start`` by a reactionless path, moving reactionlessly.

    The path follows the null-space flow of the directions +e_1, -e_1, +e_2, ...
    (the first whose path stays inside the limits and collision-free and ends
    away from a singularity). The capture velocity is the flow's direction there,
    scaled to ``capture_speed``: R(θ) θ̇ = 0 to round-off.

    Returns:
        Capture joints θ (n,) [rad] and velocity θ̇ (n,) [rad/s].

    Raises:
        InputError: Every direction is blocked.
    """
    robot = search.robot
    for k in range(2 * robot.n):
        direction = np.zeros(robot.n)
        direction[k // 2] = 1.0 if k % 2 == 0 else -1.0
        theta = _path_end(search, start, direction)
        if theta is not None:
            w = _flow(robot, theta, direction)
            return theta, search.settings.capture_speed * w / np.abs(w).max()
    raise InputError(
        f"every reactionless path from the rest pose of {robot.urdf_path.name} leaves the "
        f"limits or collides; write the scenario's capture by hand"
    )


def scenario_template(
    urdf: str | Path,
    *,
    out: str | Path | None = None,
    name: str | None = None,
    settings: TemplateSettings = TemplateSettings(),
) -> str:
    """The TOML text of a commented template scenario for a robot; it plans as written.

    Args:
        urdf: A URDF file or a built-in robot name.
        out: Where the scenario will be written: a URDF path is written relative
            to its folder (absolute if None; a built-in name stays a name).
        name: The scenario's name; default ``<robot>-template``.
        settings: Limits written and search parameters.

    Returns:
        The scenario text, read back and checked: it loads, fits the robot, its
        start and capture are collision-free and the capture is reactionless.

    Raises:
        RobotError: The URDF is not found or does not load.
        NoNullSpace: The robot has no reactionless motion.
        InputError: No usable rest pose or capture path is found (the message says
            what to write by hand).
    """
    robot = SpaceRobot.from_urdf(urdf)
    tips = chain_tips(robot)
    frames = default_end_effectors(tips)
    search = PoseSearch(robot, frames, settings)
    start = rest_pose(search)
    theta, theta_dot = example_capture(search, start)
    folder = Path(out).resolve().parent if out is not None else Path.cwd()
    doc = tomlkit.document()
    _header(doc, robot, name or f"{robot.urdf_path.stem}-template", _file_name(out))
    doc.add("robot", _robot_table(_urdf_reference(urdf, out), tips, frames))
    doc.add("start", _start_table(robot, start))
    doc.add("capture", _capture_table(robot, frames, start, theta, theta_dot, settings))
    doc.add("limits", _limits_table(robot, settings))
    text = tomlkit.dumps(doc)
    _verify(text, out or "<template>", folder)
    return text


def _file_name(out: str | Path | None) -> str:
    return Path(out).name if out is not None else "SCENARIO.toml"


def _urdf_reference(urdf: str | Path, out: str | Path | None) -> str:
    """A built-in name as given; a file relative to the scenario's folder, or absolute."""
    if str(urdf) in builtin_robots() and not Path(urdf).is_file():
        return str(urdf)
    path = resolve_urdf(urdf)
    return str(path) if out is None else os.path.relpath(path, Path(out).resolve().parent)


def _joint_kind(robot: SpaceRobot, joint: str) -> tuple[str, str]:
    """("revolute" | "continuous" | "prismatic", unit) of a joint, from its Pinocchio model."""
    short = robot.model.joints[robot.model.getJointId(joint)].shortname()
    if "Unbounded" in short or short.startswith("JointModelRUB"):
        return "continuous", "rad"
    if "Prismatic" in short or short.startswith("JointModelP"):
        return "prismatic", "m"
    return "revolute", "rad"


def _header(doc: TOMLDocument, robot: SpaceRobot, name: str, file: str) -> None:
    """The leading comment (how to use the file, the joints and their limits) and the name."""
    kind = "planar" if robot.planar else "spatial"
    lines = [
        f"Template scenario for {robot.urdf_path.name}, written by `reactionless init`.",
        f"It plans as written (`reactionless plan {file} --out traj.npz`): edit the start",
        "and the capture into your task. Units: rad, rad/s, rad/s^2, rad/s^3, m, m/s, s",
        "(prismatic joints: m, m/s, ...).",
        "",
        f"{robot.n} joints, in the robot's joint order: Pinocchio's, depth-first over the URDF",
        "tree with siblings by name, not necessarily the order of the file. Lists follow it;",
        "the tables below name each joint, so their order does not matter.",
        f"  {'joint':<24} {'type':<10} {'lower':>9} {'upper':>9} {'velocity':>9} {'effort':>8}",
    ]
    for i, joint in enumerate(robot.joint_names):
        kind_i, _ = _joint_kind(robot, joint)
        lines.append(
            f"  {joint:<24} {kind_i:<10} {robot.lower[i]:>+9.4f} {robot.upper[i]:>+9.4f} "
            f"{robot.velocity_limit[i]:>9.4g} {robot.effort_limit[i]:>8.4g}"
        )
    rows = (
        "1 base-rotation constraint" if robot.n_constraints == 1 else "3 base-rotation constraints"
    )
    lines.append(
        f"A {kind} robot: {rows} and a {robot.null_space_dimension()}-dimensional "
        "reactionless null space."
    )
    _comments(doc, lines)
    doc.add(tomlkit.nl())
    doc.add("name", name)


def _robot_table(reference: str, tips: dict[str, list[str]], frames: list[str]) -> Table:
    """``[robot]``: the URDF, the end-effector candidates (commented) and the default ones."""
    table = tomlkit.table()
    table.add("urdf", _commented(reference, "relative to this file, or a built-in robot name"))
    _comments(
        table,
        [
            "End-effector candidates: the body frames at the tip of each chain (leaf joint).",
            *(f"  {joint}: {', '.join(names)}" for joint, names in tips.items()),
        ],
    )
    table.add("end_effectors", frames)
    return table


def _start_table(robot: SpaceRobot, start: np.ndarray) -> Table:
    """``[start.joints]``: the rest pose by joint name, each with its limits (commented)."""
    joints = tomlkit.table()
    rest = "The rest pose: collision-free, inside the limits, away from singularities."
    _comments(joints, [rest])
    _joint_entries(joints, robot, start, with_limits=True)
    table = tomlkit.table(is_super_table=True)
    table.add("joints", joints)
    return table


def _capture_table(
    robot: SpaceRobot,
    frames: list[str],
    start: np.ndarray,
    theta: np.ndarray,
    theta_dot: np.ndarray,
    settings: TemplateSettings,
) -> Table:
    """``[capture]``: what the example is (commented), its joints and joint velocity by name."""
    com = start_com(robot, start)
    positions = robot.frame_positions(theta, frames, com=com)
    velocities = [J @ theta_dot for J in robot.reactionless_jacobians(theta, frames)]
    length = settings.displacement
    table = tomlkit.table()
    _comments(
        table,
        [
            f"An example capture: the end of a {length:g} rad reactionless path from",
            "the rest pose, moving reactionlessly (R(θ) θ̇ = 0) at the instant of capture.",
            "Replace it by your task, in joint space (joints, with joint_velocity or",
            "ee_velocity) or in task space (ee_position and ee_velocity instead of joints).",
            "At this capture the end effectors are at, and move with (world frame):",
            f"ee_position = {_rows(positions)}  # m",
            f"ee_velocity = {_rows(velocities)}  # m/s",
        ],
    )
    joints, velocity = tomlkit.table(), tomlkit.table()
    _joint_entries(joints, robot, theta)
    _joint_entries(velocity, robot, theta_dot)
    velocity.comment("rad/s, reactionless at the capture joints")
    velocity.trivia.comment_ws = _COMMENT_WS
    table.add("joints", joints)
    table.add("joint_velocity", velocity)
    return table


def _limits_table(robot: SpaceRobot, settings: TemplateSettings) -> Table:
    """``[limits]``, then the optional tables commented out (``[planner]``: its defaults)."""
    first = tomlkit.key(robot.joint_names[0]).as_string()
    d = PlannerSettings()
    planner = [f"{key} = {tomlkit.item(getattr(d, key)).as_string()}" for key in _PLANNER]
    table = tomlkit.table()
    table.add(
        "acceleration",
        _commented(settings.acceleration, "rad/s^2, every joint; or a table by name"),
    )
    table.add("jerk", _commented(settings.jerk, "rad/s^3"))
    velocity = f"velocity = {{ {first} = 1.0, ... }}  # rad/s; default: the URDF's (listed above)"
    _comments(table, [velocity])
    for block in (*_OPTIONAL_TABLES, ("[planner]  # the defaults", *planner), _TIMING):
        table.add(tomlkit.nl())
        _comments(table, block)
    return table


#: The optional tables other than ``[planner]`` and ``[timing]``, commented out.
_OPTIONAL_TABLES = (
    (
        "[collision]",
        "margin = 0.0  # m: the clearance every sample keeps",
        'ignore_pairs = [["link_a", "link_b"]]  # link pairs never checked',
    ),
    (
        "[[obstacles]]",
        'shape = "box"  # box | sphere | cylinder',
        "size = [0.4, 0.4, 0.4]  # m: box extents; sphere radius; cylinder [radius, length]",
        "position = [2.0, 1.0, 0.0]  # m, world frame",
    ),
)
#: The ``[timing]`` table, commented out.
_TIMING = (
    "[timing]",
    "duration = 10.0  # s: retime to arrive at the capture state at exactly this time",
)
#: The ``[planner]`` keys a scenario may set (the rest keep their defaults).
_PLANNER = ("seed", "goal_bias", "goal_tolerance", "time_limit", "exact_start")
#: Space between a value and its comment.
_COMMENT_WS = "  "


def _comments(container: TOMLDocument | Table, lines: Iterable[str]) -> None:
    """One comment item per line of text (tomlkit's comments are single lines)."""
    for line in lines:
        container.add(tomlkit.comment(line))


def _commented(value, comment: str, ws: str = _COMMENT_WS) -> Item:
    """A TOML value followed by ``ws`` and ``# comment``."""
    item = tomlkit.item(value)
    item.comment(comment)
    item.trivia.comment_ws = ws
    return item


def _joint_entries(
    table: Table, robot: SpaceRobot, values: np.ndarray, *, with_limits: bool = False
) -> None:
    """``joint = value`` in joint order, full precision; the joint's limits commented if asked.

    The ``=`` signs line up, and so do the limit comments (14 characters past the
    longest key).
    """
    keys = [SingleKey(joint) for joint in robot.joint_names]
    width = max(len(key.as_string()) for key in keys)
    for i, key in enumerate(keys):
        key.sep = " " * (width - len(key.as_string())) + " = "
        value = tomlkit.item(float(values[i]))
        if with_limits:
            unit = _joint_kind(robot, key.key)[1]
            limits = f"[{robot.lower[i]:+.4f}, {robot.upper[i]:+.4f}] {unit}"
            line = width + 3 + len(value.as_string())  # "key = value", the key padded
            value = _commented(float(values[i]), limits, " " * max(1, width + 14 - line))
        table.add(key, value)


def _rows(rows) -> str:
    """Vectors as a TOML array of arrays, 4 decimals (for a comment)."""
    return "[" + ", ".join("[" + ", ".join(f"{x:.4f}" for x in row) + "]" for row in rows) + "]"


def _verify(text: str, where: str | Path, folder: Path) -> None:
    """Read the template back as a scenario and prepare it: it fits, its states are free."""
    prepare(scenario_from_dict(tomllib.loads(text), path=where, folder=folder))
