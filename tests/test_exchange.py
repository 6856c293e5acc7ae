"""Tests of reactionless_pin.exchange: CSV out and back in exactly; ROS YAML that PyYAML reads."""

from __future__ import annotations

import csv

import numpy as np
import pytest
import yaml

from reactionless_pin.errors import TrajectoryFileError
from reactionless_pin.exchange import csv_header, export_csv, export_ros, import_csv
from reactionless_pin.pipeline import plan_scenario
from reactionless_pin.trajectory import DERIVED, Trajectory

KEYS = ("t", "q", "qd", "qdd", "base")


@pytest.fixture(scope="module")
def planned():
    return plan_scenario("planar_table1")


def test_csv_round_trip_is_exact(planned, tmp_path):
    traj = planned.trajectory
    path = export_csv(traj, tmp_path / "traj.csv")
    back = import_csv(path, planned.robot)
    for key in KEYS:
        # repr of a float reads back as the same float: 1e-12 holds with room to spare.
        assert np.abs(getattr(back, key) - getattr(traj, key)).max() <= 1e-12
        assert getattr(back, key).tobytes() == getattr(traj, key).tobytes()
    assert back.joint_names == traj.joint_names and back.derived == ()
    assert back.record.urdf == str(planned.robot.urdf_path)
    saved = back.save(tmp_path / "imported.npz")  # a valid trajectory file
    assert Trajectory.load(saved).q.tobytes() == traj.q.tobytes()


def test_csv_columns_in_any_order_and_rates_optional(planned, tmp_path):
    traj, robot = planned.trajectory, planned.robot
    names = traj.joint_names
    header = ["t"] + [f"q.{n}" for n in reversed(names)]  # no qd, qdd, base
    rows = np.column_stack([traj.t, traj.q[:, ::-1]])
    path = tmp_path / "positions.csv"
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows([repr(float(x)) for x in row] for row in rows)
    back = import_csv(path, robot)
    assert back.q.tobytes() == traj.q.tobytes()  # reordered to the robot's joint order
    assert back.derived == ("qd", "qdd", "base") and DERIVED["qd"] in back.notes
    # The base from the fixed COM with the base at the origin at t = 0.
    np.testing.assert_allclose(
        back.base[:, :3] - back.base[0, :3], traj.base[:, :3] - traj.base[0, :3], atol=1e-12
    )


def _csv(tmp_path, text):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    return path


def _drop(items, i):
    return items[:i] + items[i + 1 :]


@pytest.mark.parametrize(
    "edit, key",
    [
        (lambda h, r: ([*h[:1], "q.joint9", *h[2:]], r), "q.joint9"),  # unknown joint
        (lambda h, r: (_drop(h, 8), _drop(r, 8)), "qd"),  # qd.joint2 missing
        (lambda h, r: ([h[1], *h[1:]], r), "q.joint1"),  # t replaced by a second q.joint1
        (lambda h, r: (h, [*r[:3], "fast", *r[4:]]), "row 2, q.joint3"),
        (lambda h, r: (h, [*r, "0.0"]), "row 2"),
        (lambda h, r: (["time", *h[1:]], r), "time"),
        (lambda h, r: (_drop(h, 0), _drop(r, 0)), "t"),
    ],
)
def test_bad_csv_names_the_column(planned, tmp_path, edit, key):
    header = csv_header(planned.trajectory.joint_names)
    row = [repr(float(i)) for i in range(len(header))]
    header, row = edit(header, row)
    with pytest.raises(TrajectoryFileError) as info:
        import_csv(_csv(tmp_path, f"{','.join(header)}\n{','.join(row)}\n"), planned.robot)
    assert info.value.key == key, str(info.value)


def test_missing_and_empty_csv(planned, tmp_path):
    with pytest.raises(TrajectoryFileError, match="does not exist"):
        import_csv(tmp_path / "none.csv", planned.robot)
    with pytest.raises(TrajectoryFileError, match="is empty"):
        import_csv(_csv(tmp_path, ""), planned.robot)


def _head(traj: Trajectory, n: int = 60) -> Trajectory:
    """The first n samples: enough for the format, quick for PyYAML's pure-Python reader."""
    cut = [getattr(traj, key)[:n].copy() for key in KEYS]
    return Trajectory(*cut, traj.joint_names, traj.record)


def test_ros_yaml_is_a_joint_trajectory(planned, tmp_path):
    traj = _head(planned.trajectory)
    message = yaml.safe_load(export_ros(traj, tmp_path / "traj.yaml").read_text())
    assert message["joint_names"] == traj.joint_names
    assert message["header"] == {"seq": 0, "stamp": {"secs": 0, "nsecs": 0}, "frame_id": ""}
    points = message["points"]
    assert len(points) == traj.t.size
    for name, key in (("positions", "q"), ("velocities", "qd"), ("accelerations", "qdd")):
        values = np.array([p[name] for p in points])
        assert values.dtype == float  # every number read as a float (a decimal point each)
        assert values.tobytes() == getattr(traj, key).tobytes()
    stamps = np.array(
        [[p["time_from_start"]["secs"], p["time_from_start"]["nsecs"]] for p in points]
    )
    assert np.abs(stamps[:, 0] + 1e-9 * stamps[:, 1] - traj.t).max() <= 0.5e-9 + 1e-12
    assert all(0 <= nsecs < 10**9 for nsecs in stamps[:, 1])
    assert all(p["effort"] == [] for p in points)


def test_small_floats_stay_floats_in_yaml(planned, tmp_path):
    tiny = _head(planned.trajectory, 3)
    tiny.qdd[1, 0] = 1e-05  # repr '1e-05': YAML 1.1 would read a string
    tiny.qdd[1, 1] = -2e20
    points = yaml.safe_load(export_ros(tiny, tmp_path / "tiny.yaml").read_text())["points"]
    assert points[1]["accelerations"][:2] == [1e-05, -2e20]
