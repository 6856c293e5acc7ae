"""The pipeline's parts: prepare a scenario; hand out only a trajectory that passes its check."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from reactionless_pin.capture import start_com
from reactionless_pin.collision import CollisionModel
from reactionless_pin.errors import CollisionError, LimitsExceeded, UnsafeTrajectory
from reactionless_pin.extend import Extender, KnotState
from reactionless_pin.limits import Limits
from reactionless_pin.obstacles import ObstacleSpec
from reactionless_pin.pipeline import prepare, verify_trajectory
from reactionless_pin.record import LimitsRecord, PlanRecord
from reactionless_pin.scenario import load_scenario
from reactionless_pin.trajectory import Trajectory

from .conftest import TABLE1_CAPTURE, TABLE1_START

#: Joint torque limit of the descents [N m].
EFFORT = 100.0


@pytest.fixture(scope="module")
def descent(planar_robot):
    """0.5 s of reactionless knots from rest, within acceleration 1 rad/s², jerk 10 rad/s³
    and 100 N m (at the acceleration limit this descent needs 61 N m: more than the
    URDF's 60 N m, which would make it a trajectory beyond a limit)."""
    limits = Limits.for_robot(planar_robot, 1.0, 10.0, effort=EFFORT)
    rest = KnotState(TABLE1_CAPTURE, np.zeros(6), np.zeros(6))
    extender = Extender(planar_robot, limits)
    edge = extender.extend(rest, TABLE1_START, steps=50)
    assert len(edge) == 50, edge.stopped
    theta, w, a = (
        np.vstack([getattr(rest, f)[None], getattr(edge, f)]) for f in ("theta", "w", "a")
    )
    t = extender.h * np.arange(len(theta))
    record = PlanRecord(bounds=LimitsRecord.of(limits))
    com = start_com(planar_robot, TABLE1_CAPTURE)
    return Trajectory.from_knots(planar_robot, t, theta, w, a, com, record)


def test_prepare_gives_what_planning_needs():
    sc = load_scenario("planar_table1")
    p = prepare(sc)
    assert p.robot.joint_names == [f"joint{i}" for i in range(1, 7)] and p.robot.planar
    np.testing.assert_array_equal(p.capture.theta, sc.capture.joints)
    assert np.abs(p.robot.reaction_matrix(p.capture.theta) @ p.capture.theta_dot).max() < 1e-12
    assert np.all(p.limits.acceleration == 1.0) and np.all(p.limits.jerk == 10.0)
    assert p.collision.margin == sc.collision.margin


def test_prepare_refuses_a_start_in_collision():
    sc = load_scenario("planar_table1")
    wide = replace(sc, collision=replace(sc.collision, margin=5.0))
    with pytest.raises(CollisionError) as info:
        prepare(wide)
    assert info.value.what == "start"


def test_a_trajectory_within_its_limits_passes(planar_robot, descent):
    report = verify_trajectory(descent, planar_robot)
    assert report.ok and report.min_clearance is None


def test_a_trajectory_beyond_a_limit_raises_naming_it(planar_robot, descent):
    tight = Limits.for_robot(planar_robot, 1.0, 10.0, velocity=1e-3, effort=EFFORT)
    with pytest.raises(LimitsExceeded) as info:
        verify_trajectory(descent, planar_robot, limits=tight)
    assert list(info.value.ratios) == ["velocity"] and info.value.ratios["velocity"] > 1.0
    assert not info.value.outside_joint_limits
    faster = replace(descent, qdd=3.0 * descent.qdd)
    with pytest.raises(LimitsExceeded) as info:
        verify_trajectory(faster, planar_robot)
    assert "acceleration" in info.value.ratios
    weak = Limits.for_robot(planar_robot, 1.0, 10.0, effort=1.0)
    with pytest.raises(LimitsExceeded) as info:
        verify_trajectory(descent, planar_robot, limits=weak)
    ((name, ratio),) = info.value.ratios.items()
    assert name.startswith("joint torque (effort) of joint") and ratio > 1.0
    assert name.split()[-1] in planar_robot.joint_names


def test_a_sample_below_the_margin_raises_with_the_pair(planar_robot, descent):
    com = descent.com(planar_robot)
    ee = planar_robot.frame_positions(descent.q[-1], ["arm1_ee"], com=com)[0]
    ball = ObstacleSpec("sphere", np.array([0.05]), ee, name="ball")  # where arm1 ends
    collision = CollisionModel.from_robot(planar_robot, obstacles=[ball], margin=0.01)
    with pytest.raises(UnsafeTrajectory) as info:
        verify_trajectory(descent, planar_robot, collision=collision)
    assert info.value.margin == 0.01 and info.value.min_clearance < 0.01
    assert "ball" in info.value.pair


def test_the_robust_stage_is_told_in_one_line():
    """What the robust stage did, as `plan` prints it: the gain and the duration's cost,
    or why the shortest motion stays (the report of no room says so)."""
    from reactionless_pin.pipeline import robust_line

    improved = {"status": "improved", "nominal_rms": 7.09e-3, "rms": 5.78e-3,
                "nominal_duration": 3.245, "duration": 3.6, "max_duration": 3.73}  # fmt: skip
    line = robust_line(improved)
    assert "7.090e-03 -> 5.780e-03 rad (1.23x lower)" in line and "3.245 -> 3.600 s" in line
    assert "\n" not in line
    no_room = {"status": "no room", "nominal_rms": 1e-3, "rms": 1e-3,
               "reason": "2 joints and 1 reaction rows leave one reactionless path"}  # fmt: skip
    line = robust_line(no_room)
    assert line.startswith("robust stage no room: 2 joints") and "shortest motion is kept" in line
