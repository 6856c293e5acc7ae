"""Trajectory: the .npz contract, atomic save/load, and the independent check."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from reactionless_pin.capture import start_com
from reactionless_pin.errors import InputError, TrajectoryFileError
from reactionless_pin.extend import Extender, KnotState
from reactionless_pin.record import PlanRecord
from reactionless_pin.trajectory import DERIVED, Trajectory, open_trajectory

from .conftest import TABLE1_CAPTURE, TABLE1_START


@pytest.fixture(scope="module")
def descent(planar_robot, planar_limits):
    """A reactionless descent from rest at the capture configuration, 1.5 s."""
    ext = Extender(planar_robot, planar_limits)
    knots = [KnotState(TABLE1_CAPTURE, np.zeros(6), np.zeros(6))]
    for _ in range(15):
        edge = ext.extend(knots[-1], TABLE1_START)
        knots += [KnotState(*k) for k in zip(edge.theta, edge.w, edge.a, strict=True)]
    theta = np.array([k.theta for k in knots])
    w = np.array([k.w for k in knots])
    a = np.array([k.a for k in knots])
    com = start_com(planar_robot, TABLE1_START)
    # 100 N m: at the acceleration limit the descent needs 61 N m, the URDF allows 60
    meta = {
        "limits": {
            "acceleration": [1.0] * 6,
            "jerk": [10.0] * 6,
            "velocity": [1.0] * 6,
            "effort": [100.0] * 6,
        },
        "start": TABLE1_CAPTURE.tolist(),
    }
    return Trajectory.from_knots(planar_robot, 0.01 * np.arange(len(knots)), theta, w, a, com, meta)


def test_save_load_round_trip_is_bit_identical(descent, tmp_path):
    path = descent.save(tmp_path / "traj.npz")
    back = Trajectory.load(path)
    for key in ("t", "q", "qd", "qdd", "base"):
        assert np.array_equal(getattr(back, key), getattr(descent, key))
    assert back.joint_names == descent.joint_names and back.record == descent.record
    assert [p.name for p in tmp_path.iterdir()] == ["traj.npz"]  # no temporary left


def test_check_of_a_reactionless_descent(descent, planar_robot):
    report = descent.check(planar_robot)
    assert report.max_base_rate < 1e-12  # rad/s: knots are projected exactly
    # integrated along the interpolant, whose rate between the samples is at most that
    assert report.attitude_change <= report.duration * report.max_base_rate_between
    assert report.limits_ok and report.ok, report.format()
    assert report.start_error == 0.0 and report.start_speed == 0.0
    assert report.gate("acceleration").passed  # saved and finite differences, from rest


def test_check_detects_base_rotation_and_limit_violations(descent, planar_robot):
    spinning = Trajectory(
        descent.t,
        descent.q,
        descent.qd + 0.01,
        descent.qdd,
        descent.base,
        descent.joint_names,
        descent.record,
    )
    assert spinning.check(planar_robot).max_base_rate > 1e-5
    fast = Trajectory(
        descent.t,
        descent.q,
        descent.qd,
        2.0 * descent.qdd,
        descent.base,
        descent.joint_names,
        descent.record,
    )
    report = fast.check(planar_robot)
    assert not report.limits_ok and report.max_acceleration_ratio > 1.0


def test_check_needs_the_matching_robot(descent, spatial_urdf):
    from reactionless_pin.robot import SpaceRobot

    with pytest.raises(InputError, match="missing in robot: \\['joint1'"):
        descent.check(SpaceRobot.from_urdf(spatial_urdf))


def _write(path, **overrides):
    n = 2
    data = {
        "t": np.arange(5) * 0.01,
        "q": np.zeros((5, n)),
        "qd": np.zeros((5, n)),
        "qdd": np.zeros((5, n)),
        "base": np.tile([0, 0, 0, 0, 0, 0, 1.0], (5, 1)),
        "joint_names": np.array(["a", "b"]),
        "meta": np.array(json.dumps({})),
    }
    data.update(overrides)
    data = {k: v for k, v in data.items() if v is not None}
    np.savez(path, **data)
    return path


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"t": None}, "missing keys \\['t'\\]"),
        ({"q": None, "joint_names": None}, "missing keys \\['q', 'joint_names'\\]"),
        ({"t": np.array([0.0, 0.01, 0.03, 0.04, 0.05])}, "spacing"),
        ({"t": np.array([0.0, 0.01, 0.01, 0.02, 0.03])}, "strictly increasing"),
        ({"t": np.arange(5) * 0.01 + 1.0}, "start at 0"),
        ({"q": np.full((5, 2), np.nan)}, "NaN"),
        ({"q": np.zeros((5, 3))}, "shape"),
        ({"meta": np.array("not json")}, "JSON"),
        ({"joint_names": np.array(["a", "a"])}, "duplicates"),
    ],
)
def test_contract_violations(tmp_path, overrides, match):
    path = _write(tmp_path / "bad.npz", **overrides)
    with pytest.raises(TrajectoryFileError, match=match):
        Trajectory.load(path)


def test_not_an_npz(tmp_path):
    path = tmp_path / "x.npz"
    path.write_text("hello")
    with pytest.raises(TrajectoryFileError, match=r"is not an .npz file \(a zip archive") as err:
        Trajectory.load(path)
    assert "pickle" not in str(err.value)  # numpy's advice about pickled data is not ours
    np.save(tmp_path / "one.npy", np.zeros(3))
    with pytest.raises(TrajectoryFileError, match="is not an .npz file"):
        Trajectory.load(tmp_path / "one.npy")
    with pytest.raises(TrajectoryFileError, match="does not exist"):
        Trajectory.load(tmp_path / "missing.npz")


def test_check_without_a_recorded_com_or_limits(descent, planar_robot, planar_limits):
    bare = Trajectory(*(getattr(descent, k) for k in ("t", "q", "qd", "qdd", "base")),
                      descent.joint_names, PlanRecord())  # fmt: skip
    # No recorded COM: the first sample's base position and the robot's COM offset.
    assert np.allclose(bare.com(planar_robot), start_com(planar_robot, TABLE1_START), atol=1e-12)
    with pytest.raises(InputError, match="carries no limits"):
        bare.check(planar_robot)
    report = bare.check(planar_robot, limits=replace(planar_limits, effort=np.full(6, 100.0)))
    assert report.limits_ok and report.start_error is None and report.capture_error is None


def test_check_report_format_is_unchanged(descent, planar_robot):
    """Users parse the report's lines: their labels and order are a contract."""
    lines = descent.check(planar_robot).format().splitlines()
    labels = [line[:28].rstrip() for line in lines]
    assert labels == [
        "samples           " + lines[0][18:28].rstrip(),
        "base rate at samples", "base rate between samples", "attitude change",
        "qd against q", "qdd against qd", "base position", "base attitude",
        "velocity", "acceleration", "jerk (finite differences)", "joint position limits",
        "joint torque", "start at rest", "start error", "capture position error",
        "capture velocity error", "clearance", "verdict           ok",
    ]  # fmt: skip
    assert lines[-1] == "verdict           ok"
    assert lines[-2].endswith("not checked (no scenario; give --scenario)")


# ---------------------------------------------------------------- files of other programs
#: Metadata of another program: nothing this toolkit reads, so every key is ignored.
FOREIGN_META = {"generator": "other-planner 2.1", "robot": "planar", "dt": 0.01}


def _foreign(path, traj, *, meta=FOREIGN_META, **keys):
    """A file with t, q and joint_names of ``traj``, the given extra keys and metadata."""
    arrays = {"t": traj.t, "q": traj.q, "joint_names": np.array(traj.joint_names), **keys}
    if meta is not None:
        arrays["meta"] = np.array(json.dumps(meta))
    np.savez(path, **arrays)
    return path


def test_a_file_with_t_q_and_names_only_is_completed(descent, planar_robot, tmp_path):
    path = _foreign(tmp_path / "foreign.npz", descent)
    with pytest.raises(TrajectoryFileError, match="'base' is missing, and no robot is given"):
        Trajectory.load(path)
    traj, robot = open_trajectory(path, "planar_dual_arm")
    assert traj.derived == ("qd", "qdd", "base") and robot.joint_names == traj.joint_names
    h, jerk = 0.01, 10.0
    # The cubic spline through the knots of a C2 piecewise cubic is that cubic but for its
    # not-a-knot ends, whose error shrinks by 2 - sqrt(3) ~ 0.27 an interval inward: at
    # the ends within what the third derivative (the jerk limit) allows a cubic over 2 h,
    # and 20 intervals in, 0.27^20 ~ 3e-12 of that.
    error = np.abs(traj.qd - descent.qd).max(axis=1)
    assert error.max() <= h**2 * jerk / 3
    assert error[20:-20].max() <= 1e-11  # rad/s: 3e-12 x 3e-4 plus round-off
    assert np.abs(traj.qdd - descent.qdd).max(axis=1)[20:-20].max() <= 1e-9
    # No recorded COM: the base at the origin at t = 0; then it moves as the COM demands.
    np.testing.assert_allclose(traj.base[0], [0, 0, 0, 0, 0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(
        traj.base[:, :3] - traj.base[0, :3], descent.base[:, :3] - descent.base[0, :3], atol=1e-12
    )
    assert traj.notes == [
        DERIVED["qd"],
        DERIVED["qdd"],
        DERIVED["base"],
        "metadata keys this toolkit does not read are ignored: dt, generator, robot",
    ]
    assert Trajectory.load(path, robot=planar_robot).base.tobytes() == traj.base.tobytes()


def test_check_of_a_foreign_file_states_what_it_computed(descent, planar_robot, tmp_path):
    path = _foreign(tmp_path / "foreign.npz", descent, qd=descent.qd, base=descent.base)
    traj, robot = open_trajectory(path, "planar_dual_arm")
    assert traj.derived == ("qdd",)
    with pytest.raises(InputError, match="carries no limits"):
        traj.check(robot)
    report = traj.check(robot, limits=traj.record.limits(robot, acceleration=1.0, jerk=10.0))
    assert report.max_base_rate < 1e-12  # qd is the planned one: reactionless to round-off
    assert report.notes == traj.notes and report.to_dict()["notes"] == traj.notes
    lines = report.format().splitlines()
    assert lines[-3:] == [
        f"note              {DERIVED['qdd']}",
        f"note              {traj.notes[1]}",
        f"verdict           {'ok' if report.ok else 'FAILED: ' + report.reason()}",
    ]


def test_a_file_without_meta_has_an_empty_record(descent, tmp_path):
    path = _foreign(tmp_path / "bare.npz", descent, meta=None, qd=descent.qd, qdd=descent.qdd,
                    base=descent.base)  # fmt: skip
    traj = Trajectory.load(path)
    assert traj.record == PlanRecord() and traj.derived == () and traj.notes == []
    with pytest.raises(InputError, match="names no URDF in its metadata; pass --robot URDF"):
        open_trajectory(path)


@pytest.mark.parametrize(
    "meta, key",
    [
        ({"limits": {"max_velocity": 1.0}}, "meta.limits.acceleration"),
        ({"start": "rest"}, "meta.start"),
        ({"urdf": ["a.urdf"]}, "meta.urdf"),
    ],
)
def test_a_malformed_contracted_field_is_named(descent, tmp_path, meta, key):
    path = _foreign(tmp_path / "foreign.npz", descent, meta=meta)
    with pytest.raises(TrajectoryFileError) as info:
        open_trajectory(path, "planar_dual_arm")
    assert info.value.key == key


def test_q_is_validated_before_anything_is_computed_from_it(tmp_path):
    path = _write(tmp_path / "bad.npz", qd=None, qdd=None, q=np.zeros((5, 3)))
    with pytest.raises(TrajectoryFileError) as info:
        Trajectory.load(path)
    assert info.value.key == "q" and "shape (5, 3)" in str(info.value)
