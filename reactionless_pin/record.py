"""The plan record: everything a trajectory knows about its origin.

A :class:`PlanRecord` travels with every :class:`~reactionless_pin.trajectory.Trajectory`
(``traj.record``) and is stored as the JSON string ``meta`` of the ``.npz`` file
(DESIGN.md, trajectory file). The planner, the pipeline and the retimer fill it
in; check, retime, simulate, replay, plot and batch read it through its typed
fields and accessors. :meth:`PlanRecord.from_json` is the only reader of the
JSON layout.

Metadata contract: the keys of ``meta``, every one optional (a file written by
another program may have none).

==================  =========================================================
``record_version``  format of this layout (:data:`RECORD_VERSION`); files
                    written before it existed have none and the same layout
``urdf``            URDF the trajectory was planned with (else ``--robot``)
``planar``          planar override for :meth:`SpaceRobot.from_urdf`
``end_effectors``   frame names whose paths and capture targets are drawn
                    (default: the last body frame on each leaf joint)
``start``           start configuration (n,) [rad]
``capture``         {theta (n,) [rad], theta_dot (n,) [rad/s]}: the capture state
``com``             system centre of mass (3,) [m, world], fixed (eq. 4)
``limits``          {acceleration [rad/s²], jerk [rad/s³], velocity [rad/s]
                    (optional: unbounded)}: per-joint lists or scalars
``knot_spacing``    spacing of the planner's knots [s]
``scenario``        the scenario in the TOML layout (``scenario_to_dict``);
                    replay and plot read only its ``obstacles`` (list of
                    {shape, size, position, orientation, name})
``settings``        the planner's settings by name (``PlannerSettings``)
``seed``            seed of the planner
``version``         version of reactionless_pin that planned
``planning_time``   planning time [s]
``time_scaling``    {a, b, boundaries; k, T, original_duration, status,
                    max_violation, acceleration_jump} of a retimed file:
                    dt/dτ = 1/(a_r (t - t_r) + b_r) on [t_r, t_{r+1}] in the
                    original path time t (local segment time, the convention of
                    :mod:`reactionless_pin.timescale`); a, b have k-1 entries,
                    boundaries k
``original``        path of the trajectory file before retiming: absolute, or
                    relative to the current folder or to the retimed file's
                    folder (the first that exists)
``tolerances``      {base_rate, base_rate_between, attitude,
                    velocity_consistency, base_position, state}: the bounds of
                    the verdict the trajectory was held to (``Tolerances``);
                    ``reactionless check`` uses them
==================  =========================================================

A JSON ``null`` counts as absent. Keys the record does not know are kept aside
(:attr:`PlanRecord.extra`, listed by :attr:`PlanRecord.unknown_keys`) and
written back unchanged; a known key of the wrong type raises
:class:`~reactionless_pin.errors.TrajectoryFileError` naming it, e.g.
``meta.limits.jerk``.
"""

from __future__ import annotations

import json
import reprlib
from collections.abc import Sequence
from dataclasses import MISSING, dataclass, field, fields, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from .errors import InputError, TrajectoryFileError
from .files import json_default
from .limits import Limits, urdf_effort
from .obstacles import ObstacleSpec, obstacle_from_dict
from .robot import SpaceRobot
from .verdict import Tolerances

if TYPE_CHECKING:
    from .capture import CaptureState
    from .collision import CollisionModel
    from .scenario import Scenario
    from .timescale import TimeScaling

#: Format of the JSON layout written by :meth:`PlanRecord.to_json`.
RECORD_VERSION = 1


def _entry(kind: str | type, *, key: str | None = None, required: bool = False, **more: Any):
    """A record field: its reader ``kind``, JSON ``key`` (default: the field name)."""
    metadata = {"kind": kind, "key": key, **more}
    return field(metadata=metadata) if required else field(default=None, metadata=metadata)


@dataclass(frozen=True)
class _Table:
    """A JSON object of the record: known keys as fields, the others in ``extra``."""

    extra: dict[str, Any] = field(default_factory=dict, kw_only=True)


@dataclass(frozen=True)
class CaptureRecord(_Table):
    """``capture``: the state at the instant of capture.

    Attributes:
        theta: Joint positions (n,) [rad].
        theta_dot: Joint velocities (n,) [rad/s].
    """

    theta: tuple[float, ...] = _entry("numbers", required=True)
    theta_dot: tuple[float, ...] = _entry("numbers", required=True)

    @classmethod
    def of(cls, capture: CaptureState) -> CaptureRecord:
        """The record of a :class:`~reactionless_pin.capture.CaptureState`."""
        return cls(tuple(capture.theta.tolist()), tuple(capture.theta_dot.tolist()))


@dataclass(frozen=True)
class LimitsRecord(_Table):
    """``limits``: one value per joint, or one for all.

    Attributes:
        acceleration: [rad/s²].
        jerk: [rad/s³].
        velocity: [rad/s]; None for unbounded.
        effort: Joint torque bounds [N m]; None when not recorded (the URDF's apply).
    """

    acceleration: float | tuple[float, ...] = _entry("per_joint", required=True)
    jerk: float | tuple[float, ...] = _entry("per_joint", required=True)
    velocity: float | tuple[float, ...] | None = _entry("per_joint")
    effort: float | tuple[float, ...] | None = _entry("per_joint")

    @classmethod
    def of(cls, limits: Limits) -> LimitsRecord:
        """The record of per-joint :class:`~reactionless_pin.limits.Limits`."""
        return cls(
            tuple(limits.acceleration.tolist()),
            tuple(limits.jerk.tolist()),
            tuple(limits.velocity.tolist()),
            tuple(limits.effort.tolist()),
        )


@dataclass(frozen=True)
class TimeScalingRecord(_Table):
    """``time_scaling``: the piecewise scaling of a retimed trajectory (paper Section IV).

    Attributes:
        a: Slopes of dτ/dt per segment (k-1,) [1/s].
        b: dτ/dt at each segment start (k-1,) [-].
        boundaries: Segment boundaries (k,) [s] in the original path time.
        k: Number of boundaries.
        T: Duration after retiming [s].
        original_duration: Duration before retiming [s].
        status: IPOPT's return status.
        max_violation: Largest relative excess of a limit on the check grid [-].
        acceleration_jump: Largest jump of the acceleration at a boundary [rad/s²].
    """

    a: tuple[float, ...] = _entry("numbers", required=True)
    b: tuple[float, ...] = _entry("numbers", required=True)
    boundaries: tuple[float, ...] = _entry("numbers", required=True)
    k: int | None = _entry("integer")
    T: float | None = _entry("number")
    original_duration: float | None = _entry("number")
    status: str | None = _entry("text")
    max_violation: float | None = _entry("number")
    acceleration_jump: float | None = _entry("number")

    @classmethod
    def of(cls, scaling: TimeScaling, original_duration: float) -> TimeScalingRecord:
        """The record of a :class:`~reactionless_pin.timescale.TimeScaling`."""
        return cls(
            tuple(scaling.a.tolist()),
            tuple(scaling.b.tolist()),
            tuple(scaling.boundaries.tolist()),
            k=int(scaling.k),
            T=float(scaling.T),
            original_duration=float(original_duration),
            status=scaling.status,
            max_violation=float(scaling.max_violation),
            acceleration_jump=float(scaling.acceleration_jump),
        )


@dataclass(frozen=True)
class PlanRecord(_Table):
    """Everything a trajectory knows about its origin; every field optional.

    The JSON keys are those of the module's table; ``bounds`` is stored as
    ``limits`` and ``scenario_table`` as ``scenario``. Build a changed record
    with :func:`dataclasses.replace` or :meth:`merged`.

    Attributes:
        urdf: URDF path or built-in robot name.
        planar: Planar override of the robot model.
        end_effectors: End-effector frame names.
        start: Start configuration (n,) [rad].
        capture: The capture state.
        com: System COM (3,) [m, world].
        bounds: Acceleration, jerk and velocity limits.
        knot_spacing: Knot spacing of the planner [s].
        scenario_table: The scenario in the TOML layout.
        settings: The planner's settings by name.
        seed: Seed of the planner.
        version: Version of reactionless_pin that planned.
        planning_time: Planning time [s].
        time_scaling: The scaling of a retimed trajectory.
        original: Path of the trajectory before retiming.
        tolerances: The bounds of the verdict it was held to
            (:class:`~reactionless_pin.verdict.Tolerances`, by name).
        extra: Keys this version does not know, as read.
    """

    urdf: str | None = _entry("text")
    planar: bool | None = _entry("boolean")
    end_effectors: tuple[str, ...] | None = _entry("texts")
    start: tuple[float, ...] | None = _entry("numbers")
    capture: CaptureRecord | None = _entry(CaptureRecord)
    com: tuple[float, ...] | None = _entry("numbers", length=3)
    bounds: LimitsRecord | None = _entry(LimitsRecord, key="limits")
    knot_spacing: float | None = _entry("number")
    scenario_table: dict[str, Any] | None = _entry("object", key="scenario")
    settings: dict[str, Any] | None = _entry("object")
    seed: int | None = _entry("integer")
    version: str | None = _entry("text")
    planning_time: float | None = _entry("number")
    time_scaling: TimeScalingRecord | None = _entry(TimeScalingRecord)
    original: str | None = _entry("text")
    tolerances: dict[str, Any] | None = _entry("object")

    # ------------------------------------------------------------ construction
    @classmethod
    def for_plan(
        cls,
        *,
        start: np.ndarray,
        capture: CaptureState,
        com: np.ndarray,
        limits: Limits,
        knot_spacing: float,
    ) -> PlanRecord:
        """What the planner knows of a plan: start [rad], capture state, COM [m], limits, h [s],
        and the bounds of the verdict its plans are held to (:meth:`Tolerances.own`)."""
        return cls(
            start=tuple(np.asarray(start, dtype=float).tolist()),
            capture=CaptureRecord.of(capture),
            com=tuple(np.asarray(com, dtype=float).tolist()),
            bounds=LimitsRecord.of(limits),
            knot_spacing=float(knot_spacing),
            tolerances=Tolerances.own().to_dict(),
        )

    def merged(self, other: PlanRecord) -> PlanRecord:
        """This record with every field ``other`` sets (and its unknown keys) taken from it."""
        changes = {
            f.name: getattr(other, f.name)
            for f in fields(self)
            if f.name != "extra" and getattr(other, f.name) is not None
        }
        return replace(self, **changes, extra={**self.extra, **other.extra})

    # -------------------------------------------------------------- JSON layout
    @classmethod
    def from_json(cls, data: str | dict, *, where: str = "<memory>") -> PlanRecord:
        """Read the record from its JSON text, or from a dict in the same layout.

        Args:
            data: The ``meta`` string of a trajectory file, or its parsed form
                (a dict as the planner builds it; numpy values are accepted).
            where: The file, for messages.

        Returns:
            The record; unknown keys are kept in ``extra``.

        Raises:
            TrajectoryFileError: Not a JSON object, a known key of the wrong type
                or shape (the key is named, e.g. ``meta.capture.theta``), or a
                ``record_version`` newer than this toolkit reads.
        """
        if not isinstance(data, str):
            data = json.dumps(data, default=json_default)
        try:
            parsed = json.loads(data)
        except (ValueError, TypeError, RecursionError) as exc:
            raise TrajectoryFileError(where, "meta", f"is not a JSON string: {exc}") from exc
        if not isinstance(parsed, dict):
            raise TrajectoryFileError(where, "meta", "must be a JSON object")
        reader = _Reader(where)
        version = parsed.pop("record_version", None)
        if version is not None:
            _check_version(reader, version)
        return reader.table(cls, parsed, "meta")

    def to_dict(self) -> dict[str, Any]:
        """The JSON layout as a new dict (what :meth:`to_json` writes)."""
        return json.loads(self.to_json())

    def to_json(self) -> str:
        """The JSON text stored as ``meta`` (keys sorted, with ``record_version``)."""
        layout = {"record_version": RECORD_VERSION, **_layout(self)}
        return json.dumps(layout, sort_keys=True, default=json_default)

    @property
    def unknown_keys(self) -> list[str]:
        """Dotted names of the keys kept aside, e.g. ``["capture.note", "generator"]``."""
        names = list(self.extra)
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, _Table):
                names += [f"{_key(f)}.{k}" for k in value.extra]
        return sorted(names)

    # ---------------------------------------------------------------- accessors
    def robot(
        self,
        urdf: str | Path | None = None,
        *,
        joints: Sequence[str] | None = None,
        where: str | Path = "the trajectory",
    ) -> SpaceRobot:
        """The robot: ``urdf`` if given (it wins), else the recorded one, with the planar flag.

        Args:
            urdf: URDF path or built-in robot name overriding the record.
            joints: The trajectory's joint names; checked before the planar flag
                is applied, so that a wrong URDF is reported as such.
            where: The file, for messages.

        Raises:
            InputError: No URDF given or recorded; the robot's joints are not ``joints``.
            RobotError: The URDF does not load, or the planar flag does not apply to it.
        """
        source = urdf or self.urdf
        if not source:
            raise InputError(f"{where} names no URDF in its metadata; pass --robot URDF")
        robot = SpaceRobot.from_urdf(source)
        if joints is not None:
            check_joints(robot, joints)
        if self.planar is not None and self.planar != robot.planar:
            robot = SpaceRobot.from_urdf(source, planar=self.planar)
        return robot

    def limits(
        self,
        robot: SpaceRobot,
        *,
        acceleration: float | Sequence[float] | None = None,
        jerk: float | Sequence[float] | None = None,
        velocity: float | Sequence[float] | None = None,
    ) -> Limits:
        """The recorded limits, each overridden by a given one, with the robot's position limits.

        Args:
            robot: The robot.
            acceleration: [rad/s²], one value or one per joint; wins over the recorded one.
            jerk: [rad/s³], likewise.
            velocity: [rad/s], likewise; if neither given nor recorded, the URDF's
                (a record with limits but no velocity means unbounded).

        Raises:
            InputError: The acceleration or jerk limit is neither given nor recorded
                (the message names the command-line flags), or the limits do not fit
                the robot.
        """
        b = self.bounds
        recorded = b is not None
        acc = acceleration if acceleration is not None or not recorded else b.acceleration
        jrk = jerk if jerk is not None or not recorded else b.jerk
        missing = [name for name, value in (("acceleration", acc), ("jerk", jrk)) if value is None]
        if missing:
            flags = " ".join(f"--{name} VALUE" for name in missing)
            raise InputError(
                f"the trajectory file carries no limits in its metadata ({' and '.join(missing)} "
                f"unknown); give them: {flags} on the command line, limits= to check() in Python"
            )
        if velocity is None:
            velocity = b.velocity if recorded else robot.velocity_limit
        effort = b.effort if recorded and b.effort is not None else urdf_effort(robot)
        return Limits.build(robot.n, acc, jrk, velocity, robot.lower, robot.upper, effort)

    def scenario(self) -> Scenario | None:
        """The recorded scenario, validated (None if there is none).

        Raises:
            ScenarioError: The recorded scenario is invalid (path ``<trajectory meta>``).
        """
        if self.scenario_table is None:
            return None
        # Deferred for load time only: scenario loads the collision library (fcl).
        from .scenario import scenario_from_dict

        return scenario_from_dict(self.scenario_table, path="<trajectory meta>")

    def collision_model(self, robot: SpaceRobot) -> CollisionModel | None:
        """The recorded scenario's collision model on ``robot`` (None without a scenario).

        Raises:
            ScenarioError: The recorded scenario is invalid.
            InputError: An obstacle or ignored pair does not fit the robot.
        """
        scenario = self.scenario()
        if scenario is None:
            return None
        from .scenario import collision_model  # deferred for load time, as in scenario()

        return collision_model(scenario, robot)

    def obstacles(self, where: str = "trajectory") -> list[ObstacleSpec]:
        """The recorded scenario's obstacles, without loading the rest of it.

        Unnamed obstacles are ``obstacle<i>``.

        Raises:
            TrajectoryFileError: An entry is malformed (named, e.g.
                ``meta.scenario.obstacles[0].size``).
        """
        entries = (self.scenario_table or {}).get("obstacles") or []
        if not isinstance(entries, list):
            raise TrajectoryFileError(where, "meta.scenario.obstacles", "must be a list")
        return [
            obstacle_from_dict(entry, i, _failure(where, f"meta.scenario.obstacles[{i}]"))
            for i, entry in enumerate(entries)
        ]


def check_joints(robot: SpaceRobot, joints: Sequence[str]) -> None:
    """Raise :class:`InputError` unless the robot has exactly these joints, in this order."""
    if list(robot.joint_names) == list(joints):
        return
    missing = [n for n in joints if n not in robot.joint_names]
    extra = [n for n in robot.joint_names if n not in joints]
    raise InputError(
        f"robot {robot.urdf_path.name} does not match the trajectory's joints "
        f"(missing in robot: {missing or 'none'}; not in file: {extra or 'none'}"
        f"{'; order differs' if not (missing or extra) else ''}); pass the URDF it was "
        f"planned with"
    )


# ------------------------------------------------------------------ the layout
def _failure(where: str, key: str):
    """``fail(sub, why)`` raising :class:`TrajectoryFileError` for ``key.sub`` (``key`` if "")."""

    def fail(sub: str, why: str) -> NoReturn:
        raise TrajectoryFileError(where, f"{key}.{sub}" if sub else key, why)

    return fail


def _key(f) -> str:
    return f.metadata.get("key") or f.name


def _layout(table: _Table) -> dict[str, Any]:
    """The JSON layout of a record: set fields under their keys, then the unknown keys."""
    out = {}
    for f in fields(table):
        value = getattr(table, f.name)
        if f.name == "extra" or value is None:
            continue
        if isinstance(value, _Table):
            value = _layout(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[_key(f)] = value
    return {**out, **table.extra}


def _check_version(reader: _Reader, version: Any) -> None:
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        reader.fail("meta.record_version", f"must be a positive integer, got {version!r}")
    if version > RECORD_VERSION:
        reader.fail(
            "meta.record_version",
            f"is {version}; this version of reactionless_pin reads record format "
            f"{RECORD_VERSION} and older: upgrade it",
        )


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


class _Reader:
    """Typed readers of parsed JSON that raise :class:`TrajectoryFileError` naming the key."""

    def __init__(self, where: str):
        self.where = str(where)

    def fail(self, key: str, why: str) -> NoReturn:
        raise TrajectoryFileError(self.where, key, why)

    def table(self, cls: type, data: Any, key: str) -> Any:
        """A record of class ``cls`` from the JSON object ``data`` at dotted ``key``."""
        if not isinstance(data, dict):
            self.fail(key, f"must be a JSON object, got {_show(data)}")
        known = {_key(f): f for f in fields(cls) if f.name != "extra"}
        values, extra = {}, {}
        for name, value in data.items():
            f = known.get(name)
            if f is None:
                extra[name] = value
            elif value is not None:  # null: as if absent
                values[f.name] = self.value(f.metadata, value, f"{key}.{name}")
        for name, f in known.items():
            if f.default is MISSING and f.name not in values:
                self.fail(f"{key}.{name}", "is missing")
        return cls(**values, extra=extra)

    def value(self, spec: dict, value: Any, key: str) -> Any:
        kind = spec["kind"]
        if isinstance(kind, type):
            return self.table(kind, value, key)
        if kind == "numbers":
            return self.numbers(value, key, spec.get("length"))
        if kind == "per_joint":
            return value if _is_number(value) else self.numbers(value, key)
        expected = {
            "text": (str, "a string"),
            "boolean": (bool, "true or false"),
            "object": (dict, "a JSON object"),
        }
        if kind in expected:
            kinds, what = expected[kind]
            if not isinstance(value, kinds):
                self.fail(key, f"must be {what}, got {_show(value)}")
            return value
        if kind == "integer" and (isinstance(value, bool) or not isinstance(value, int)):
            self.fail(key, f"must be an integer, got {_show(value)}")
        if kind == "number" and not _is_number(value):
            self.fail(key, f"must be a number, got {_show(value)}")
        if kind == "texts":
            if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
                self.fail(key, f"must be a list of strings, got {_show(value)}")
            return tuple(value)
        return value

    def numbers(self, value: Any, key: str, length: int | None = None) -> tuple:
        if not isinstance(value, list) or not all(_is_number(v) for v in value):
            self.fail(key, f"must be a list of numbers, got {_show(value)}")
        if length is not None and len(value) != length:
            self.fail(key, f"must have {length} numbers, got {len(value)}")
        return tuple(value)


def _show(value: Any) -> str:
    """Type and a short text of a value (bounded however deep or long it is)."""
    return f"{type(value).__name__} {reprlib.repr(value)}"
