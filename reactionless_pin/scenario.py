"""Scenario files (TOML) → validated dataclasses.

The format is the contract of DESIGN.md ("Scenario file"). Unknown keys are
errors, so typos are never silently ignored. Checks that need the robot (vector
lengths, frame names, joint limits) are done by :func:`validate_against`.

Per-joint vectors (:data:`PER_JOINT_KEYS`: start and capture joints, capture
joint velocity, per-joint limits) are lists in the robot's joint order
(Pinocchio's, :attr:`SpaceRobot.joint_names`, not necessarily the order the URDF
file lists its joints), or tables ``{ joint_name = value, ... }`` that name every
joint exactly once, in any order. An error that a list in the wrong order can
cause says so (:func:`joint_order_hints`).
"""

from __future__ import annotations

import difflib
import importlib.resources
import math
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, fields, is_dataclass, replace
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import pinocchio as pin

from .collision import CollisionModel
from .errors import (
    CaptureNotFound,
    CaptureUnreachable,
    CollisionError,
    FrameNotFound,
    InputError,
    LimitViolation,
    ReactionlessError,
    RobotError,
    ScenarioError,
    SettingError,
    safe_repr,
)
from .files import load_toml
from .limits import Limits
from .obstacles import SHAPES, UNIT_TOLERANCE, ObstacleSpec, shape_names
from .robot import SpaceRobot, resolve_urdf
from .robot_data import package_dirs
from .settings import OptimizeSettings, PlannerSettings, RobustSettings

#: Keys of the per-joint vectors: a list in the robot's joint order or a table by joint name.
PER_JOINT_KEYS = (
    "start.joints",
    "capture.joints",
    "capture.joint_velocity",
    "limits.acceleration",
    "limits.jerk",
    "limits.velocity",
)

#: Folder of the built-in scenarios, loadable by name (``planar_table1``): package data.
BUILTIN_SCENARIOS = Path(str(importlib.resources.files(__package__) / "scenarios"))


@dataclass(frozen=True)
class RobotSpec:
    """``[robot]``: which URDF and which frames are the end effectors."""

    urdf: Path
    end_effectors: tuple[str, ...]
    planar: bool | None = None


@dataclass(frozen=True)
class CaptureSpec:
    """``[capture]``: the state at the instant of capture.

    Exactly one of ``joints`` / ``ee_position`` is set, and at most one of
    ``ee_velocity`` / ``joint_velocity`` (neither means capture at rest).
    """

    joints: np.ndarray | None = None  # (n,) rad
    ee_position: np.ndarray | None = None  # (k, 3) m, world frame at the start pose
    ee_orientation: np.ndarray | None = None  # (k, 4) qx qy qz qw, optional
    ee_velocity: np.ndarray | None = None  # (k, 3) m/s, world frame
    joint_velocity: np.ndarray | None = None  # (n,) rad/s


@dataclass(frozen=True)
class LimitsSpec:
    """``[limits]``: a scalar applies to every joint; None for velocity = URDF limits."""

    acceleration: np.ndarray  # rad/s^2, scalar or (n,)
    jerk: np.ndarray  # rad/s^3, scalar or (n,)
    velocity: np.ndarray | None = None  # rad/s, scalar or (n,)
    effort: np.ndarray | None = None  # N m, scalar or (n,); None: the URDF's


@dataclass(frozen=True)
class CollisionSpec:
    """``[collision]``: clearance margin [m] and link pairs never checked."""

    margin: float = 0.0
    ignore_pairs: tuple[tuple[str, str], ...] = ()


@dataclass(frozen=True)
class TimingSpec:
    """``[timing]``: retime to this capture time [s] when set."""

    duration: float | None = None


@dataclass(frozen=True)
class Scenario:
    """A whole scenario file.

    ``planner`` holds the ``[planner]`` table: every field of
    :class:`~reactionless_pin.settings.PlannerSettings` is a key of it (its
    ``optimizer`` the ``[planner.optimizer]`` table, every field of
    :class:`~reactionless_pin.settings.OptimizeSettings` a key, and its ``robust`` the
    ``[planner.optimizer.robust]`` table of a
    :class:`~reactionless_pin.settings.RobustSettings`), and the keys a file leaves out
    keep their defaults.
    Per-joint vectors are arrays in the robot's joint order, whichever form the
    file used; ``by_name`` lists the keys (of :data:`PER_JOINT_KEYS`) the file
    gave as tables by joint name.
    """

    name: str
    path: Path
    robot: RobotSpec
    start: np.ndarray  # (n,) rad
    capture: CaptureSpec
    limits: LimitsSpec
    obstacles: tuple[ObstacleSpec, ...] = ()
    collision: CollisionSpec = CollisionSpec()
    planner: PlannerSettings = PlannerSettings()
    timing: TimingSpec = TimingSpec()
    by_name: frozenset[str] = frozenset()  # keys of PER_JOINT_KEYS given as tables


#: Allowed keys of every table (``""`` is the top level), in documentation order.
_KEYS: dict[str, tuple[str, ...]] = {
    kind: tuple(keys.split())
    for kind, keys in {
        "": "name robot start capture limits obstacles collision planner timing",
        "robot": "urdf end_effectors planar",
        "start": "joints",
        "capture": "joints ee_position ee_orientation ee_velocity joint_velocity",
        "limits": "acceleration jerk velocity effort",
        "obstacles": "shape size position orientation name",
        "collision": "margin ignore_pairs",
        "planner": " ".join(f.name for f in fields(PlannerSettings)),
        "planner.optimizer": " ".join([*(f.name for f in fields(OptimizeSettings)), "robust"]),
        "planner.optimizer.robust": " ".join(f.name for f in fields(RobustSettings)),
        "timing": "duration",
    }.items()
}


def _show(value: Any) -> str:
    text = safe_repr(value)
    return f"{type(value).__name__} {text if len(text) <= 40 else text[:37] + '...'}"


class _Reader:
    """Typed accessors over parsed TOML that raise :class:`ScenarioError` on bad input.

    ``joint_names(key)`` gives the robot's joint names in its order, for tables by
    joint name (it fails at ``key`` if they cannot be read); ``by_name`` collects the
    keys read from such tables.
    """

    def __init__(self, path: str | Path, joint_names: Callable[[str], list[str]] | None = None):
        self.path = str(path)
        self.joint_names = joint_names or self._no_robot
        self.by_name: set[str] = set()

    def _no_robot(self, key: str) -> NoReturn:
        self.fail(key, "a table by joint name needs the robot; give a list in its joint order")

    def fail(self, key: str, why: str) -> NoReturn:
        raise ScenarioError(self.path, key, " ".join(why.split()))  # always one line

    def table(self, value: Any, key: str, kind: str, required: tuple[str, ...] = ()) -> dict:
        where = f"[{kind}]" if kind else "the top level"
        if not isinstance(value, dict):
            self.fail(key, f"must be a table, got {_show(value)}; write {where} with key = value")
        allowed = _KEYS[kind]
        for name in value:
            if name not in allowed:
                # TOML keys are strings; a dict may have any key.
                close = (
                    difflib.get_close_matches(name, allowed, n=1) if isinstance(name, str) else []
                )
                hint = f"did you mean {close[0]!r}? " if close else ""
                shown = safe_repr(name)
                leaf = name if isinstance(name, str) else shown
                self.fail(
                    f"{key}.{leaf}" if key else leaf,
                    f"unknown key {shown}; {hint}allowed keys of {where}: {', '.join(allowed)}",
                )
        for name in required:
            if name not in value and kind:
                self.fail(f"{key}.{name}", f"missing: add {name} to {where}")
            if name not in value:
                self.fail(name, f"missing table: add [{name}] (see docs/scenario.md)")
        return value

    def opt(self, t: dict, key: str, read, *args, default: Any = None) -> Any:
        """``read(t[leaf], key, *args)`` if the leaf of dotted ``key`` is in ``t``, else default."""
        leaf = key.rsplit(".", 1)[-1]
        return read(t[leaf], key, *args) if leaf in t else default

    def number(self, value: Any, key: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.fail(key, f"must be a number, got {_show(value)}")
        try:
            x = float(value)
        except OverflowError:  # an int beyond the float range (TOML integers are unbounded)
            self.fail(key, "must be finite, got an integer too large for a float")
        if not math.isfinite(x):
            self.fail(key, f"must be finite, got {x}; give a real number")
        return x

    def positive(self, value: Any, key: str, zero_ok: bool = False) -> float:
        x = self.number(value, key)
        if x < 0 or (x == 0 and not zero_ok):
            self.fail(key, f"must be {'>= 0' if zero_ok else '> 0'}, got {x:g}")
        return x

    def vector(self, value: Any, key: str, length: int | None = None) -> np.ndarray:
        if not isinstance(value, list) or not value:
            self.fail(key, f"must be a non-empty list of numbers, got {_show(value)}")
        arr = np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)])
        if length is not None and arr.size != length:
            self.fail(key, f"must have {length} numbers, got {arr.size}")
        return arr

    def rows(self, value: Any, key: str, k: int, cols: int) -> np.ndarray:
        """k rows of ``cols`` numbers; 4 columns are unit quaternions (normalised)."""
        shape = f"{k} rows of {cols} numbers (one row per end effector)"
        if not isinstance(value, list) or not all(isinstance(row, list) for row in value):
            self.fail(key, f"must be {shape}, e.g. [[x, y, z], ...]; got {_show(value)}")
        if len(value) != k:
            self.fail(key, f"must be {shape}, got {len(value)} rows")
        read = self.quaternion if cols == 4 else lambda v, key_i: self.vector(v, key_i, cols)
        return np.array([read(row, f"{key}[{i}]") for i, row in enumerate(value)])

    def quaternion(self, value: Any, key: str) -> np.ndarray:
        q = self.vector(value, key, 4)
        norm = float(np.linalg.norm(q))
        if abs(norm - 1.0) > UNIT_TOLERANCE:
            self.fail(
                key,
                f"must be a unit quaternion [qx, qy, qz, qw], its norm is {norm:.6g}; normalise it",
            )
        return q / norm

    def joint_vector(self, value: Any, key: str) -> np.ndarray:
        """A list in the robot's joint order, or a table naming every joint once."""
        if isinstance(value, dict):
            return self.by_joint_name(value, key, self.number)
        return self.vector(value, key)

    def per_joint(self, value: Any, key: str) -> np.ndarray:
        """A positive scalar (0-d array), a list of positive values, or a table of them."""
        if isinstance(value, dict):
            return self.by_joint_name(value, key, self.positive)
        if isinstance(value, list):
            arr = self.vector(value, key)
            if np.any(arr <= 0):
                self.fail(key, f"every value must be > 0, got {arr.tolist()}")
            return arr
        return np.asarray(self.positive(value, key))

    def by_joint_name(self, table: dict, key: str, read) -> np.ndarray:
        """``{ joint_name = value }`` → the values in the robot's joint order.

        Every joint must be named exactly once (TOML allows no key twice).
        """
        names = self.joint_names(key)
        unknown = [safe_repr(name) for name in table if name not in names]
        missing = [name for name in names if name not in table]
        if unknown or missing:
            problems = [f"unknown joints {', '.join(unknown)}"] if unknown else []
            problems += [f"missing joints {', '.join(missing)}"] if missing else []
            self.fail(
                key,
                f"names every joint exactly once as a table; {'; '.join(problems)}; the "
                f"robot's joints: {', '.join(names)}",
            )
        self.by_name.add(key)
        return np.array([read(table[name], f"{key}.{name}") for name in names])

    def string(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value:
            self.fail(key, f"must be a non-empty string, got {_show(value)}")
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            self.fail(key, f"must be true or false, got {_show(value)}")
        return value


def _robot(r: _Reader, data: Any, folder: Path) -> RobotSpec:
    t = r.table(data, "robot", "robot", ("urdf", "end_effectors"))
    try:
        urdf = resolve_urdf(r.string(t["urdf"], "robot.urdf"), relative_to=folder)
    except RobotError as exc:
        r.fail("robot.urdf", str(exc))
    except OSError as exc:  # e.g. a name longer than the file system allows
        r.fail("robot.urdf", f"cannot be looked up ({exc.strerror}); give a path to a .urdf file")
    ees = t["end_effectors"]
    if not isinstance(ees, list) or not ees:
        r.fail("robot.end_effectors", f"must be a non-empty list of frame names, got {_show(ees)}")
    names = tuple(r.string(e, f"robot.end_effectors[{i}]") for i, e in enumerate(ees))
    if len(set(names)) != len(names):
        r.fail("robot.end_effectors", f"lists a frame twice: {list(names)}")
    planar = r.opt(t, "robot.planar", r.boolean)
    return RobotSpec(urdf, names, planar)


def _capture(r: _Reader, data: Any, k: int) -> CaptureSpec:
    t = r.table(data, "capture", "capture")
    if ("joints" in t) == ("ee_position" in t):
        r.fail(
            "capture",
            "give exactly one of joints [rad] or ee_position [m, one row per "
            f"end effector], got {'both' if 'joints' in t else 'neither'}",
        )
    if "ee_velocity" in t and "joint_velocity" in t:
        r.fail("capture", "give at most one of ee_velocity [m/s] or joint_velocity [rad/s]")
    if "ee_orientation" in t and "ee_position" not in t:
        r.fail("capture.ee_orientation", "needs ee_position; with joints the pose is fixed")
    k_rows = (r.rows, k)
    return CaptureSpec(
        joints=r.opt(t, "capture.joints", r.joint_vector),
        ee_position=r.opt(t, "capture.ee_position", *k_rows, 3),
        ee_orientation=r.opt(t, "capture.ee_orientation", *k_rows, 4),
        ee_velocity=r.opt(t, "capture.ee_velocity", *k_rows, 3),
        joint_velocity=r.opt(t, "capture.joint_velocity", r.joint_vector),
    )


def _obstacles(r: _Reader, data: Any) -> tuple[ObstacleSpec, ...]:
    if not isinstance(data, list):
        r.fail("obstacles", f"must be an array of tables, got {_show(data)}; write [[obstacles]]")
    out = []
    for i, entry in enumerate(data):
        key = f"obstacles[{i}]"
        t = r.table(entry, key, "obstacles", ("shape", "size", "position"))
        shape = r.string(t["shape"], f"{key}.shape")
        if shape not in SHAPES:
            r.fail(f"{key}.shape", f"unknown shape {shape!r}; use one of {shape_names()}")
        n_size, what = SHAPES[shape]
        raw = [t["size"]] if shape == "sphere" and not isinstance(t["size"], list) else t["size"]
        if not isinstance(raw, list) or len(raw) != n_size:
            r.fail(f"{key}.size", f"a {shape} needs size = {what} [m], got {_show(t['size'])}")
        size = np.array([r.positive(v, f"{key}.size[{j}]") for j, v in enumerate(raw)])
        identity = np.array([0.0, 0.0, 0.0, 1.0])
        orientation = r.opt(t, f"{key}.orientation", r.quaternion, default=identity)
        position = r.vector(t["position"], f"{key}.position", 3)
        name = r.opt(t, f"{key}.name", r.string, default=f"obstacle{i}")
        out.append(ObstacleSpec(shape, size, position, orientation, name))
    names = [o.name for o in out]
    if len(set(names)) != len(names):
        r.fail("obstacles", f"obstacle names must be unique, got {names}")
    return tuple(out)


def _collision(r: _Reader, data: Any) -> CollisionSpec:
    t = r.table(data, "collision", "collision")
    pairs = t.get("ignore_pairs", [])
    if not isinstance(pairs, list):
        r.fail(
            "collision.ignore_pairs", f"must be a list of [link, link] pairs, got {_show(pairs)}"
        )
    for i, pair in enumerate(pairs):
        if not (
            isinstance(pair, list)
            and len(pair) == 2
            and all(isinstance(s, str) and s for s in pair)
        ):
            r.fail(
                f"collision.ignore_pairs[{i}]",
                f'must be a pair of link names ["a", "b"], got {_show(pair)}',
            )
    margin = r.opt(t, "collision.margin", r.positive, True, default=0.0)
    return CollisionSpec(margin, tuple((a, b) for a, b in pairs))


def _planner(r: _Reader, data: Any) -> PlannerSettings:
    """``[planner]``, ``[planner.optimizer]`` and ``[planner.optimizer.robust]``: any field
    of :class:`PlannerSettings`, of its :class:`OptimizeSettings` and of a
    :class:`RobustSettings` (the optimizer's robust stage), ranges checked by ``validate``."""
    t = r.table(data, "planner", "planner")
    given = _given(r, t, "planner", PlannerSettings())
    if "optimizer" in t:
        table = r.table(t["optimizer"], "planner.optimizer", "planner.optimizer")
        optimizer = _given(r, table, "planner.optimizer", OptimizeSettings())
        given["optimizer"] = replace(OptimizeSettings(), **optimizer)
        if "robust" in table:
            key = "planner.optimizer.robust"
            robust = _given(r, r.table(table["robust"], key, key), key, RobustSettings())
            given["optimizer"] = given["optimizer"].with_robust(RobustSettings(**robust))
    settings = replace(PlannerSettings(), **given)
    try:
        settings.validate()
    except SettingError as exc:
        r.fail(f"planner.{exc.name}", f"must be {exc.allowed}, got {_show(exc.value)}")
    return settings


def _given(r: _Reader, table: dict, key: str, defaults: Any) -> dict[str, Any]:
    """{field: value} of the fields of the settings dataclass ``defaults`` that ``table``
    gives, each read by its default's type; nested settings tables are the caller's."""
    return {
        f.name: _setting(r, table[f.name], f"{key}.{f.name}", getattr(defaults, f.name))
        for f in fields(defaults)
        if f.name in table and not is_dataclass(getattr(defaults, f.name))
    }


def _setting(r: _Reader, value: Any, key: str, default: Any) -> Any:
    """A setting of its default's type: true or false, an integer, or a finite number."""
    if isinstance(default, bool):
        return r.boolean(value, key)
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            r.fail(key, f"must be an integer, got {_show(value)}")
        return value
    return r.number(value, key)


def scenario_from_dict(
    data: dict, path: str | Path = "<dict>", folder: str | Path | None = None
) -> Scenario:
    """Validate a parsed scenario (the TOML layout of DESIGN.md) into a :class:`Scenario`.

    Args:
        data: The scenario as nested dicts and lists, as ``tomllib`` returns it.
        path: Where it came from (used in messages and as the default name).
        folder: Folder that a relative ``robot.urdf`` is resolved against; the
            current directory if None.

    Returns:
        The scenario. Checks that need the robot are left to :func:`validate_against`.

    Raises:
        ScenarioError: An unknown or missing key, a wrong type, a non-finite
            number, a wrongly shaped vector, or a value out of its range.
    """
    r = _Reader(path)
    top = r.table(data, "", "", ("robot", "start", "capture", "limits"))
    default_name = Path(path).stem if str(path) != "<dict>" else "scenario"
    name = r.opt(top, "name", r.string, default=default_name)
    robot = _robot(r, top["robot"], Path(folder) if folder is not None else Path.cwd())
    r.joint_names = _joint_names_of(r, robot)
    start = r.table(top["start"], "start", "start", ("joints",))
    limits = r.table(top["limits"], "limits", "limits", ("acceleration", "jerk"))
    timing = r.table(top.get("timing", {}), "timing", "timing")
    return Scenario(
        name=name,
        path=Path(path),
        robot=robot,
        start=r.joint_vector(start["joints"], "start.joints"),
        capture=_capture(r, top["capture"], len(robot.end_effectors)),
        limits=LimitsSpec(
            acceleration=r.per_joint(limits["acceleration"], "limits.acceleration"),
            jerk=r.per_joint(limits["jerk"], "limits.jerk"),
            velocity=r.opt(limits, "limits.velocity", r.per_joint),
            effort=r.opt(limits, "limits.effort", r.per_joint),
        ),
        obstacles=_obstacles(r, top.get("obstacles", [])),
        collision=_collision(r, top.get("collision", {})),
        planner=_planner(r, top.get("planner", {})),
        timing=TimingSpec(r.opt(timing, "timing.duration", r.positive)),
        by_name=frozenset(r.by_name),
    )


def _joint_names_of(r: _Reader, spec: RobotSpec) -> Callable[[str], list[str]]:
    """``joint_names(key)``: the robot's joint names, its URDF read once on first use."""
    cache: list[list[str]] = []

    def joint_names(key: str) -> list[str]:
        if not cache:
            try:
                cache.append(SpaceRobot.from_urdf(spec.urdf, planar=spec.planar).joint_names)
            except ReactionlessError as exc:
                r.fail(key, f"is a table by joint name, but the robot does not load: {exc}")
        return cache[0]

    return joint_names


def builtin_scenarios() -> list[str]:
    """Names of the scenarios shipped with the toolkit (loadable by :func:`load_scenario`)."""
    return sorted(p.stem for p in BUILTIN_SCENARIOS.glob("*.toml"))


def load_scenario(path_or_name: str | Path) -> Scenario:
    """Read and validate a scenario file.

    Args:
        path_or_name: A ``.toml`` file, or the name of a built-in scenario (a bare
            name, no folder and no ``.toml``, that is not an existing file), e.g.
            ``"planar_table1"``.

    Returns:
        The scenario; ``robot.urdf`` is resolved relative to the file's folder or
        as a built-in robot name.

    Raises:
        ScenarioError: The file is missing or is not valid TOML, or any check of
            :func:`scenario_from_dict` fails.
    """
    path = Path(path_or_name)
    text = str(path_or_name)
    is_bare = "/" not in text and "\\" not in text and not text.endswith(".toml")
    if not path.is_file() and is_bare:
        path = BUILTIN_SCENARIOS / f"{text}.toml"
    if not path.is_file():
        raise ScenarioError(
            text,
            "",
            f"is neither a file nor a built-in scenario; give a path to a .toml file or a "
            f"built-in name: {', '.join(builtin_scenarios())}",
        )
    return scenario_from_dict(read_scenario_toml(path), path=path, folder=path.resolve().parent)


def read_scenario_toml(path: Path) -> dict:
    """The parsed TOML of a scenario file, not yet validated.

    Raises:
        ScenarioError: The file is not valid TOML.
    """
    return load_toml(path, lambda why: ScenarioError(path, "", why))


def _check_length(
    r: _Reader, arr: np.ndarray | None, key: str, robot: SpaceRobot, scalar_ok: bool = False
) -> None:
    if arr is None or (scalar_ok and arr.ndim == 0) or arr.shape == (robot.n,):
        return
    give = f"one number or {robot.n}" if scalar_ok else f"{robot.n}"
    r.fail(
        key,
        f"has {arr.size} values but {robot.urdf_path.name} has {robot.n} joints "
        f"({', '.join(robot.joint_names)}); give {give}, in that order, or a table "
        f"{{ joint_name = value }} naming each joint",
    )


def _check_limit_lengths(r: _Reader, limits: LimitsSpec, robot: SpaceRobot) -> None:
    for name in ("acceleration", "jerk", "velocity", "effort"):
        _check_length(r, getattr(limits, name), f"limits.{name}", robot, scalar_ok=True)


def validate_against(scenario: Scenario, robot: SpaceRobot) -> None:
    """Checks that need the robot: vector lengths, frame and link names, joint limits.

    Args:
        scenario: A loaded scenario.
        robot: The robot it names (``SpaceRobot.from_urdf(scenario.robot.urdf)``).

    Raises:
        ScenarioError: A joint vector or limit list does not have ``robot.n``
            entries, an end-effector frame or an ``ignore_pairs`` link does not
            exist, or the start or capture joints are outside the URDF limits.
    """
    r = _Reader(scenario.path)
    _check_length(r, scenario.start, "start.joints", robot)
    _check_length(r, scenario.capture.joints, "capture.joints", robot)
    _check_length(r, scenario.capture.joint_velocity, "capture.joint_velocity", robot)
    _check_limit_lengths(r, scenario.limits, robot)
    for frame in scenario.robot.end_effectors:
        try:
            robot.frame_id(frame)
        except FrameNotFound as exc:
            r.fail("robot.end_effectors", str(exc))
    for key, theta in (
        ("start.joints", scenario.start),
        ("capture.joints", scenario.capture.joints),
    ):
        try:
            if theta is not None:
                robot.check_joint_limits(theta, key.split(".")[0])
        except LimitViolation as exc:
            r.fail(key, f"{exc}{joint_order_hint(scenario, robot, [key])}")
    links = [f.name for f in robot.model.frames if f.type == pin.FrameType.BODY]
    for i, pair in enumerate(scenario.collision.ignore_pairs):
        for link in pair:
            if link not in links:
                r.fail(
                    f"collision.ignore_pairs[{i}]",
                    f"{link!r} is not a link of {robot.urdf_path.name}; links: {', '.join(links)}",
                )


def joint_order_hint(scenario: Scenario, robot: SpaceRobot, keys: Sequence[str]) -> str:
    """What to add to an error that a per-joint list in the wrong order may cause.

    Args:
        scenario: The scenario.
        robot: Its robot.
        keys: The per-joint keys (of :data:`PER_JOINT_KEYS`) the error depends on.

    Returns:
        ``"; ..."`` naming those of ``keys`` the scenario gives as lists (a scalar
        limit has no order, a table by joint name cannot be in the wrong one) and
        the robot's joint order; ``""`` if there are none.
    """
    listed = [
        key
        for key in keys
        if key in PER_JOINT_KEYS and key not in scenario.by_name and _is_list(scenario, key)
    ]
    if not listed:
        return ""
    example = ", ".join(f"{name} = ..." for name in robot.joint_names[:2])
    return (
        f"; {' and '.join(listed)} {'is a list' if len(listed) == 1 else 'are lists'}, and "
        f"lists follow the robot's joint order ({', '.join(robot.joint_names)}), which need "
        f"not be the order of the URDF file (`reactionless info` prints it): if the values "
        f"are in another order, write a table by joint name instead, {{ {example} }}"
    )


def _is_list(scenario: Scenario, key: str) -> bool:
    """Whether the per-joint ``key`` is set to a vector (not absent, not a scalar limit)."""
    table, leaf = key.split(".")
    value = scenario.start if table == "start" else getattr(getattr(scenario, table), leaf)
    return value is not None and np.ndim(value) == 1


@contextmanager
def joint_order_hints(scenario: Scenario, robot: SpaceRobot) -> Iterator[None]:
    """Errors raised inside that a per-joint list in the wrong order can cause say so.

    A start or capture configuration in collision, a capture joint velocity that
    rotates the base or exceeds a velocity limit, joints outside their limits:
    the error is re-raised (same exception, same fields) with
    :func:`joint_order_hint` appended to its message when the vectors it
    depends on are lists.
    """
    try:
        yield
    except (CollisionError, CaptureUnreachable, CaptureNotFound, LimitViolation) as exc:
        hint = joint_order_hint(scenario, robot, _suspects(exc))
        if hint:
            exc.args = (f"{exc}{hint}",)
        raise


def _suspects(exc: ReactionlessError) -> tuple[str, ...]:
    """The per-joint keys an error of :func:`joint_order_hints` depends on."""
    if isinstance(exc, CollisionError):
        return (f"{exc.what}.joints",)
    if isinstance(exc, LimitViolation) and exc.quantity == "position":
        return (f"{exc.what}.joints",)
    return ("capture.joints", "capture.joint_velocity")


def limits_for(scenario: Scenario, robot: SpaceRobot) -> Limits:
    """Per-joint :class:`~reactionless_pin.limits.Limits` of a scenario on its robot.

    Scalars apply to every joint; with no ``limits.velocity`` (``limits.effort``) the
    URDF velocity (effort) limits apply. Position limits come from the URDF.

    Raises:
        ScenarioError: A limit list does not have ``robot.n`` entries.
    """
    r = _Reader(scenario.path)
    _check_limit_lengths(r, scenario.limits, robot)
    lim = scenario.limits
    try:
        return Limits.for_robot(robot, lim.acceleration, lim.jerk, lim.velocity, lim.effort)
    except InputError as exc:
        r.fail("limits", str(exc))


def collision_model(scenario: Scenario, robot: SpaceRobot) -> CollisionModel:
    """Self-collision and the scenario's obstacles, with its margin and ignored pairs.

    Raises:
        InputError: An obstacle or an ``ignore_pairs`` entry is invalid for the robot.
        RobotError: The robot's collision geometry cannot be read.
    """
    return CollisionModel.from_robot(
        robot,
        obstacles=scenario.obstacles,
        margin=scenario.collision.margin,
        ignore_pairs=scenario.collision.ignore_pairs,
        package_dirs=package_dirs(),
    )


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if is_dataclass(value):
        return {
            f.name: _plain(getattr(value, f.name))
            for f in fields(value)
            if getattr(value, f.name) is not None
        }
    return value


def scenario_to_dict(scenario: Scenario) -> dict:
    """The scenario as JSON-serialisable data in the TOML layout (for trajectory metadata).

    ``robot.urdf`` is the absolute path, unset options are left out and per-joint
    vectors are lists in the robot's joint order (as the plan record stores them),
    so ``scenario_from_dict(scenario_to_dict(s))`` gives back ``s`` but its ``path``
    and ``by_name``.
    """
    out = _plain(scenario)
    del out["path"], out["by_name"]
    out["start"] = {"joints": out["start"]}
    out["planner"] = {key: out["planner"][key] for key in _KEYS["planner"]}
    return out
