"""Trajectories in other programs' formats: CSV both ways, a ROS ``JointTrajectory`` YAML out.

CSV (:func:`export_csv`, :func:`import_csv`): one header row, then one row per
sample, every number as Python's shortest round-tripping text (``repr``), so
that export then import gives back the samples exactly. Columns:

==================  ===================================================
``t``               time [s], first
``q.<joint>``       joint position [rad or m], one column per joint
``qd.<joint>``      joint velocity [rad/s] (optional on import: finite differences)
``qdd.<joint>``     joint acceleration [rad/s²] (optional, likewise)
``base.<c>``        base pose, c in x y z [m] qx qy qz qw (optional on
                    import: recomputed from the fixed COM)
==================  ===================================================

Joints are named, so columns may come in any order; the imported trajectory's
columns follow the robot's joint order. The metadata does not travel: an
imported file records the robot only (check it with limits given explicitly).

ROS (:func:`export_ros`): a ``trajectory_msgs/JointTrajectory`` message as YAML
(``header``, ``joint_names``, ``points`` with ``positions``, ``velocities``,
``accelerations``, ``effort`` and ``time_from_start`` {secs, nsecs}), written
by hand with every float carrying a decimal point so that YAML 1.1 readers
(PyYAML, ROS 1) read floats, not strings.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

from .errors import TrajectoryFileError
from .files import atomic_write
from .record import PlanRecord
from .robot import SpaceRobot
from .trajectory import Trajectory

#: Base pose columns of the CSV, after ``base.``.
BASE_COLUMNS = ("x", "y", "z", "qx", "qy", "qz", "qw")
_RATES = ("qd", "qdd")


def csv_header(joint_names: list[str]) -> list[str]:
    """The CSV columns of a trajectory with these joints (every column; see the module)."""
    header = ["t"]
    for key in ("q", *_RATES):
        header += [f"{key}.{name}" for name in joint_names]
    return header + [f"base.{c}" for c in BASE_COLUMNS]


def export_csv(traj: Trajectory, path: str | Path) -> Path:
    """Write a trajectory as CSV (atomically); numbers round-trip exactly.

    Raises:
        InputError: The output folder does not exist.
    """
    rows = np.column_stack([traj.t, traj.q, traj.qd, traj.qdd, traj.base])
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(csv_header(traj.joint_names))
    writer.writerows([repr(float(x)) for x in row] for row in rows)
    return atomic_write(path, lambda handle: handle.write(text.getvalue().encode()))


def import_csv(path: str | Path, robot: SpaceRobot) -> Trajectory:
    """Read a CSV trajectory (the layout of :func:`export_csv`) for ``robot``.

    Args:
        path: The CSV file.
        robot: The robot; the file must have a ``q.`` column for each of its joints.

    Returns:
        The trajectory, columns in the robot's joint order; missing ``qd``/``qdd``
        by finite differences and a missing base from the COM (noted in
        :attr:`Trajectory.notes`); the record names the robot's URDF.

    Raises:
        TrajectoryFileError: The file is missing or unreadable, a column is unknown,
            repeated or missing (named), a value is not a number (row and column
            named), or the samples break the trajectory contract.
    """
    path = Path(path)
    header, values = _read_csv(path)
    names = list(robot.joint_names)
    unknown = [name for name in header if name not in csv_header(names)]
    if unknown:
        raise TrajectoryFileError(
            path,
            unknown[0],
            f"is not a column of a trajectory of {robot.urdf_path.name}; columns: t, "
            f"q.<joint>, qd.<joint>, qdd.<joint>, base.<{'|'.join(BASE_COLUMNS)}> with the "
            f"joints {', '.join(names)}",
        )
    if "t" not in header:
        raise TrajectoryFileError(path, "t", "column is missing: give the time [s] of each row")
    columns = _Columns(path, header, values)
    return Trajectory.from_samples(
        values[:, header.index("t")],
        columns.block("q", names, required=True),
        names,
        qd=columns.block("qd", names),
        qdd=columns.block("qdd", names),
        base=columns.block("base", BASE_COLUMNS),
        record=PlanRecord(urdf=str(robot.urdf_path), planar=robot.planar),
        robot=robot,
        where=str(path),
    )


class _Columns:
    """Blocks of named columns of a CSV file."""

    def __init__(self, path: Path, header: list[str], values: np.ndarray):
        self.path, self.values = path, values
        self.index = {name: i for i, name in enumerate(header)}

    def block(self, key: str, labels, required: bool = False) -> np.ndarray | None:
        """Columns ``key.<label>`` in the order of ``labels``; None if there are none."""
        wanted = [f"{key}.{label}" for label in labels]
        missing = [w for w in wanted if w not in self.index]
        if len(missing) == len(wanted) and not required:
            return None
        if missing:
            raise TrajectoryFileError(self.path, key, f"lacks the columns {', '.join(missing)}")
        return self.values[:, [self.index[w] for w in wanted]]


def _read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    """Header and values (rows, columns) of a CSV file of numbers."""
    if not path.is_file():
        raise TrajectoryFileError(path, "", "does not exist; give the path of a CSV file")
    try:
        with path.open(newline="", encoding="utf-8") as handle:
            rows = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise TrajectoryFileError(path, "", f"is not a readable CSV file: {exc}") from exc
    if not rows:
        raise TrajectoryFileError(path, "", "is empty; the first row names the columns")
    header = [name.strip() for name in rows[0]]
    repeated = sorted({name for name in header if header.count(name) > 1})
    if repeated:
        raise TrajectoryFileError(path, repeated[0], "names more than one column")
    values = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise TrajectoryFileError(
                path, f"row {i + 2}", f"has {len(row)} values, the header {len(header)}"
            )
        for j, text in enumerate(row):
            try:
                values[i, j] = float(text)
            except ValueError:
                raise TrajectoryFileError(
                    path, f"row {i + 2}, {header[j]}", f"is {text!r}, not a number"
                ) from None
    return header, values


def export_ros(traj: Trajectory, path: str | Path) -> Path:
    """Write a trajectory as a ``trajectory_msgs/JointTrajectory`` YAML message (atomically).

    ``time_from_start`` is the sample time rounded to the nanosecond; positions
    [rad or m], velocities [rad/s] and accelerations [rad/s²] are exact (``repr``).

    Raises:
        InputError: The output folder does not exist.
    """
    lines = [
        "# trajectory_msgs/JointTrajectory, written by reactionless_pin",
        "header:",
        "  seq: 0",
        "  stamp: {secs: 0, nsecs: 0}",
        '  frame_id: ""',
        f"joint_names: [{', '.join(json.dumps(name) for name in traj.joint_names)}]",
        "points:",
    ]
    for j, t in enumerate(traj.t):
        secs, nsecs = divmod(round(float(t) * 1e9), 10**9)
        lines += [
            f"  - positions: {_yaml_floats(traj.q[j])}",
            f"    velocities: {_yaml_floats(traj.qd[j])}",
            f"    accelerations: {_yaml_floats(traj.qdd[j])}",
            "    effort: []",
            f"    time_from_start: {{secs: {secs}, nsecs: {nsecs}}}",
        ]
    text = "\n".join(lines) + "\n"
    return atomic_write(path, lambda handle: handle.write(text.encode()))


def _yaml_floats(values: np.ndarray) -> str:
    """A YAML flow sequence of floats, each with a decimal point (``1e-05`` → ``1.0e-05``)."""
    texts = []
    for x in values:
        text = repr(float(x))
        if "e" in text and "." not in text:
            mantissa, exponent = text.split("e")
            text = f"{mantissa}.0e{exponent}"
        texts.append(text)
    return f"[{', '.join(texts)}]"
