"""benchmarks/servicer.py's problems: capture states as stated, scenarios that load (the
planning runs of benchmarks/RESULTS.md are not part of the test suite)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from reactionless_pin.collision import CollisionModel
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))

import servicer  # noqa: E402


def test_the_captures_are_where_the_benchmark_says_and_reproducible():
    """0.4 rad away (max-norm), inside the limits, free, the velocity reactionless at
    its capture configuration and at most the stated speed; the same draw for a seed."""
    robot = SpaceRobot.from_urdf(servicer.ROBOT)
    collision = CollisionModel.from_robot(robot)
    com = robot.com_offset(servicer.START)
    drawn = servicer.captures(4, 3, 0.4, 0.05)
    for theta, velocity in drawn:
        assert abs(np.abs(theta - servicer.START).max() - 0.4) <= 1e-12
        assert np.all(theta >= robot.lower) and np.all(theta <= robot.upper)
        assert collision.is_free(theta, com)
        R = robot.reaction_matrix(theta)
        assert np.abs(R @ velocity).max() <= 1e-12 * np.abs(R).max()  # in the null space
        assert abs(np.abs(velocity).max() - 0.05) <= 1e-12
    again = servicer.captures(4, 3, 0.4, 0.05)
    assert all(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
               for a, b in zip(drawn, again, strict=True))  # fmt: skip


def test_a_servicer_scenario_loads_with_its_states(tmp_path):
    theta, velocity = servicer.captures(1, 0, 0.4, 0.05)[0]
    path = tmp_path / "servicer.toml"
    path.write_text(servicer.scenario("servicer", theta, velocity))
    scenario = load_scenario(path)
    np.testing.assert_array_equal(scenario.start, servicer.START)
    np.testing.assert_array_equal(scenario.capture.joints, theta)
    np.testing.assert_array_equal(scenario.capture.joint_velocity, velocity)
