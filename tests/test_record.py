"""PlanRecord: the typed plan record, its JSON layout and its accessors."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from reactionless_pin.capture import CaptureState
from reactionless_pin.collision import CollisionModel
from reactionless_pin.errors import InputError, RobotError, TrajectoryFileError
from reactionless_pin.limits import Limits
from reactionless_pin.record import (
    RECORD_VERSION,
    CaptureRecord,
    LimitsRecord,
    PlanRecord,
    TimeScalingRecord,
)
from reactionless_pin.scenario import load_scenario, scenario_to_dict
from reactionless_pin.trajectory import Trajectory

from .conftest import TABLE1_CAPTURE, TABLE1_START

#: Floats whose bits JSON must keep: round-off, -0, the smallest normal and subnormal, huge.
AWKWARD = [0.1 + 0.2, -0.0, 2.2250738585072014e-308, 5e-324, 1.7976931348623157e308, 1 / 3]


def old_layout() -> dict:
    """``meta`` as the toolkit wrote it before the record existed (no record_version).

    planner._assemble wrote start, capture, com, limits, knot_spacing; pipeline
    wrote scenario, urdf, planar, end_effectors, seed, settings, version; the
    planner planning_time; retime time_scaling and original.
    """
    table1 = load_scenario("planar_table1")
    return {
        "start": TABLE1_START.tolist(),
        "capture": {"theta": TABLE1_CAPTURE.tolist(), "theta_dot": [0.01, -0.02, 0.0, 0, 1, 2]},
        "com": [0.1 + 0.2, -0.0, 1 / 3],
        "limits": {"acceleration": [1.0] * 6, "jerk": [10.0] * 6, "velocity": [3.14] * 6},
        "knot_spacing": 0.01,
        "scenario": scenario_to_dict(table1),
        "urdf": str(table1.robot.urdf),
        "planar": True,
        "end_effectors": ["arm1_ee", "arm2_ee"],
        "seed": 7,
        "settings": {"seed": 7, "goal_bias": 1.0, "h": 0.01, "exact_start": True},
        "version": "0.1.0",
        "planning_time": 1.2345678901234567,
        "time_scaling": {
            "a": [0.5, -0.25],
            "b": [1.0, 1.5],
            "boundaries": [0.0, 1.0, 2.0],
            "k": 3,
            "T": 2.5,
            "original_duration": 2.0,
            "status": "Solve_Succeeded",
            "max_violation": 0.0,
            "acceleration_jump": 1e-3,
        },
        "original": "/data/traj.npz",
    }


def samples(n: int = 6, N: int = 3) -> dict:
    """Arrays of a valid trajectory file (N samples of n joints), for writing by hand."""
    q = np.zeros((N, n))
    base = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (N, 1))
    return {"t": 0.01 * np.arange(N), "q": q, "qd": q, "qdd": q, "base": base}


def write_file(path, meta: dict, n: int = 6):
    """A trajectory file written as numpy writes it, ``meta`` as the old code encoded it."""
    names = np.array([f"joint{i}" for i in range(1, n + 1)])
    np.savez(path, **samples(n), joint_names=names, meta=np.array(json.dumps(meta, sort_keys=True)))
    return path


def full_record() -> PlanRecord:
    capture = CaptureState(
        np.array(AWKWARD), np.array(AWKWARD[::-1]), np.zeros(3), np.zeros(3), None, None, 0.0
    )
    limits = Limits.build(6, 1.0, np.array(AWKWARD) + 1.0, 2.0)
    planned = PlanRecord.for_plan(
        start=np.array(AWKWARD), capture=capture, com=np.array(AWKWARD[:3]), limits=limits,
        knot_spacing=0.01,
    )  # fmt: skip
    return replace(
        PlanRecord.from_json(old_layout()).merged(planned), extra={"generator": {"seed": 3}}
    )


# ----------------------------------------------------------------- the layout
def test_round_trip_is_bit_identical():
    record = full_record()
    back = PlanRecord.from_json(record.to_json())
    assert back == record and back.to_json() == record.to_json()
    for name in ("start", "com"):
        a, b = np.asarray(getattr(record, name)), np.asarray(getattr(back, name))
        assert a.dtype == b.dtype == np.float64 and a.tobytes() == b.tobytes(), name
    pairs = [(record.capture.theta, back.capture.theta), (record.bounds.jerk, back.bounds.jerk)]
    for a, b in pairs:
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
    assert json.loads(record.to_json())["record_version"] == RECORD_VERSION


def test_a_file_in_the_old_layout_loads_with_the_same_values(tmp_path):
    layout = old_layout()
    traj = Trajectory.load(write_file(tmp_path / "old.npz", layout))
    record = traj.record
    assert record.start == tuple(layout["start"]) and record.com == tuple(layout["com"])
    assert record.capture == CaptureRecord(
        tuple(layout["capture"]["theta"]), tuple(layout["capture"]["theta_dot"])
    )
    assert record.bounds == LimitsRecord((1.0,) * 6, (10.0,) * 6, (3.14,) * 6)
    assert record.scenario_table == layout["scenario"] and record.settings == layout["settings"]
    assert (record.urdf, record.planar, record.end_effectors) == (
        layout["urdf"], True, ("arm1_ee", "arm2_ee"),
    )  # fmt: skip
    assert (record.seed, record.version, record.original) == (7, "0.1.0", "/data/traj.npz")
    assert record.planning_time == layout["planning_time"] and record.knot_spacing == 0.01
    assert record.time_scaling == TimeScalingRecord(
        (0.5, -0.25), (1.0, 1.5), (0.0, 1.0, 2.0), k=3, T=2.5, original_duration=2.0,
        status="Solve_Succeeded", max_violation=0.0, acceleration_jump=1e-3,
    )  # fmt: skip
    assert record.unknown_keys == []
    # Saved again, the layout is the old one plus its version: same keys, same values, same text.
    saved = Trajectory.load(traj.save(tmp_path / "again.npz"))
    written = json.loads(np.load(tmp_path / "again.npz")["meta"][()].item())
    assert written.pop("record_version") == RECORD_VERSION
    assert json.dumps(written, sort_keys=True) == json.dumps(layout, sort_keys=True)
    assert saved.record == record
    for key in ("t", "q", "qd", "qdd", "base"):
        assert getattr(saved, key).tobytes() == getattr(traj, key).tobytes()


def test_unknown_keys_are_kept_and_reported_not_fatal(tmp_path):
    layout = {
        "generator": {"name": "sphere", "seed": 4},
        "capture": {"theta": [0.0] * 6, "theta_dot": [0.0] * 6, "note": "at rest"},
        "time_scale": 1.5,
        "seed": 2,
    }
    record = Trajectory.load(write_file(tmp_path / "foreign.npz", layout)).record
    assert record.unknown_keys == ["capture.note", "generator", "time_scale"]
    assert record.seed == 2 and record.extra["generator"] == {"name": "sphere", "seed": 4}
    written = record.to_dict()
    assert written["generator"] == layout["generator"] and written["capture"]["note"] == "at rest"


def test_null_counts_as_absent():
    layout = {"urdf": None, "limits": {"acceleration": 1, "jerk": 2.5, "velocity": None}}
    record = PlanRecord.from_json(layout)
    assert record.urdf is None and record.bounds == LimitsRecord(1, 2.5)
    assert record.to_dict() == {"record_version": 1, "limits": {"acceleration": 1, "jerk": 2.5}}


@pytest.mark.parametrize(
    "layout, key",
    [
        ({"limits": {"acceleration": "fast", "jerk": 1.0}}, "meta.limits.acceleration"),
        ({"limits": {"jerk": 1.0}}, "meta.limits.acceleration"),
        ({"limits": [1.0, 10.0]}, "meta.limits"),
        ({"com": [0.0, 0.0]}, "meta.com"),
        ({"start": [0.0, "1"]}, "meta.start"),
        ({"start": [0.0, True]}, "meta.start"),
        ({"capture": {"theta": [0.0]}}, "meta.capture.theta_dot"),
        ({"urdf": 3}, "meta.urdf"),
        ({"planar": "yes"}, "meta.planar"),
        ({"seed": 1.5}, "meta.seed"),
        ({"seed": True}, "meta.seed"),
        ({"end_effectors": "arm1_ee"}, "meta.end_effectors"),
        ({"scenario": ["obstacles"]}, "meta.scenario"),
        ({"settings": 1}, "meta.settings"),
        ({"planning_time": "1 s"}, "meta.planning_time"),
        ({"time_scaling": {"a": [1.0], "b": [1.0]}}, "meta.time_scaling.boundaries"),
        ({"time_scaling": {"a": [1], "b": [1], "boundaries": [0, 1], "k": 2.0}},
         "meta.time_scaling.k"),
        ({"record_version": RECORD_VERSION + 1}, "meta.record_version"),
        ({"record_version": "1"}, "meta.record_version"),
    ],
)  # fmt: skip
def test_a_malformed_known_key_is_named(tmp_path, layout, key):
    with pytest.raises(TrajectoryFileError) as info:
        PlanRecord.from_json(layout)
    assert info.value.key == key and info.value.path == "<memory>"
    path = write_file(tmp_path / "bad.npz", layout)
    with pytest.raises(TrajectoryFileError) as info:
        Trajectory.load(path)
    assert (info.value.key, info.value.path) == (key, str(path))
    assert f"'{key}'" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("text", ["not json", "[1, 2]", '"x"', "[" * 100_000])
def test_meta_must_be_a_json_object(text):
    with pytest.raises(TrajectoryFileError, match="JSON") as info:
        PlanRecord.from_json(text, where="f.npz")
    assert (info.value.path, info.value.key) == ("f.npz", "meta")


def test_merged_takes_the_fields_the_other_record_sets():
    base = PlanRecord(seed=1, urdf="a.urdf", extra={"x": 1})
    merged = base.merged(PlanRecord(seed=2, extra={"y": 2}))
    assert merged == PlanRecord(seed=2, urdf="a.urdf", extra={"x": 1, "y": 2})
    assert base.merged(PlanRecord()) == base  # a record that sets nothing changes nothing


def test_for_plan_records_what_the_planner_writes():
    """The dict layout of a plan's record (effort included), read by the loader, is what
    for_plan builds."""
    theta_dot = np.array(AWKWARD)
    capture = CaptureState(TABLE1_CAPTURE, theta_dot, np.zeros(3), np.zeros(3), None, None, 0.0)
    limits = Limits.build(6, 1.0, 10.0, 3.0)
    com = np.array([0.1, 0.2, 0.3])
    layout = {
        "start": TABLE1_START.tolist(),
        "capture": {"theta": TABLE1_CAPTURE.tolist(), "theta_dot": theta_dot.tolist()},
        "com": com.tolist(),
        "limits": {
            "acceleration": limits.acceleration.tolist(),
            "jerk": limits.jerk.tolist(),
            "velocity": limits.velocity.tolist(),
            "effort": limits.effort.tolist(),
        },
        "knot_spacing": 0.01,
        # the verdict's bounds of the toolkit's own plans, which `reactionless check` reads
        "tolerances": {
            "base_rate": 1e-12,
            "base_rate_between": 1e-6,
            "attitude": 1e-5,
            "velocity_consistency": 1e-3,
            "base_position": 1e-9,
            "state": 1e-9,
        },
    }
    built = PlanRecord.for_plan(
        start=TABLE1_START, capture=capture, com=com, limits=limits, knot_spacing=0.01
    )
    assert built == PlanRecord.from_json(layout) and built.to_dict() == {
        **layout,
        "record_version": 1,
    }


# ----------------------------------------------------------------- accessors
def test_robot_accessor(other_planar_urdf):
    with pytest.raises(InputError, match=r"f\.npz names no URDF .* pass --robot URDF"):
        PlanRecord().robot(where="f.npz")
    record = PlanRecord(urdf="planar_dual_arm")
    assert record.robot().planar  # detected
    spatial = replace(record, planar=False).robot()  # the recorded flag applies
    assert not spatial.planar and spatial.n_constraints == 3
    names = [f"joint{i}" for i in range(1, 7)]
    assert record.robot(joints=names).joint_names == names
    # The override wins; a robot with other joints is named as such (before the planar flag).
    with pytest.raises(InputError, match=r"missing in robot: \['joint1'"):
        replace(record, planar=True).robot(other_planar_urdf, joints=names)
    with pytest.raises(RobotError, match="planar=True"):
        PlanRecord(urdf="spatial_dual_arm", planar=True).robot()


def test_limits_accessor(planar_robot):
    with pytest.raises(InputError, match="no limits"):
        PlanRecord().limits(planar_robot)
    limits = PlanRecord(bounds=LimitsRecord(1.0, (10.0,) * 6)).limits(planar_robot)
    expected = Limits.build(6, 1.0, 10.0, None, planar_robot.lower, planar_robot.upper)
    for name in ("acceleration", "jerk", "velocity", "lower", "upper"):
        np.testing.assert_array_equal(getattr(limits, name), getattr(expected, name))
    assert np.all(np.isinf(limits.velocity))  # no recorded velocity: unbounded, as before


def test_given_limits_win_and_the_urdf_gives_the_velocity(planar_robot):
    recorded = PlanRecord(bounds=LimitsRecord(1.0, 10.0, 0.5))
    limits = recorded.limits(planar_robot, jerk=[20.0] * 6)
    np.testing.assert_array_equal(limits.acceleration, np.full(6, 1.0))
    np.testing.assert_array_equal(limits.jerk, np.full(6, 20.0))
    np.testing.assert_array_equal(limits.velocity, np.full(6, 0.5))
    # Nothing recorded (a file of another program): the given ones, the URDF's velocity.
    bare = PlanRecord().limits(planar_robot, acceleration=2.0, jerk=30.0)
    np.testing.assert_array_equal(bare.acceleration, np.full(6, 2.0))
    np.testing.assert_array_equal(bare.velocity, planar_robot.velocity_limit)
    given = PlanRecord().limits(planar_robot, acceleration=2.0, jerk=30.0, velocity=0.1)
    np.testing.assert_array_equal(given.velocity, np.full(6, 0.1))
    with pytest.raises(InputError, match=r"\(jerk unknown\); give them: --jerk VALUE"):
        PlanRecord().limits(planar_robot, acceleration=2.0)
    with pytest.raises(InputError, match="--acceleration VALUE --jerk VALUE on the command line"):
        PlanRecord().limits(planar_robot, velocity=1.0)


def test_scenario_collision_model_and_obstacles(planar_robot):
    assert PlanRecord().scenario() is None and PlanRecord().collision_model(planar_robot) is None
    assert PlanRecord().obstacles() == []
    scenario = load_scenario("planar_obstacle")
    record = PlanRecord(scenario_table=scenario_to_dict(scenario))
    back = record.scenario()
    assert back.name == scenario.name and back.planner == scenario.planner
    assert [o.name for o in record.obstacles()] == [o.name for o in scenario.obstacles]
    for got, want in zip(record.obstacles(), scenario.obstacles, strict=True):
        np.testing.assert_array_equal(got.size, want.size)
        np.testing.assert_array_equal(got.position, want.position)
    collision = record.collision_model(planar_robot)
    assert isinstance(collision, CollisionModel)
    assert collision.margin == scenario.collision.margin


def test_obstacles_accessor_names_the_bad_entry():
    entry = {"shape": "box", "size": [1, 1], "position": [0, 0, 0]}
    record = PlanRecord(scenario_table={"obstacles": [entry]})
    with pytest.raises(TrajectoryFileError, match="must be 3") as info:
        record.obstacles("f.npz")
    assert (info.value.path, info.value.key) == ("f.npz", "meta.scenario.obstacles[0].size")
    for obstacles, key in (
        ({"a": 1}, "meta.scenario.obstacles"),
        ([{"shape": "sphere", "size": [1]}], "meta.scenario.obstacles[0].position"),
        (["box"], "meta.scenario.obstacles[0]"),
    ):
        with pytest.raises(TrajectoryFileError) as info:
            PlanRecord(scenario_table={"obstacles": obstacles}).obstacles()
        assert info.value.key == key
