"""Tests of reactionless_pin.template: the template scenario loads, is what it says, and plans.

The built-in planar and spatial robots run in every suite; the mesh robots (dual_z1
and a composed dual UR5) take several seconds each and run when
``REACTIONLESS_SLOW_TESTS=1`` (CI sets it, .ci/run).
"""

from __future__ import annotations

import os
import shutil

import numpy as np
import pytest
import tomlkit
import tomllib

from reactionless_pin.capture import stacked_singular_values
from reactionless_pin.compose import compose_dual_arm
from reactionless_pin.pipeline import plan_scenario
from reactionless_pin.robot import BUILTIN_ROBOTS, SpaceRobot
from reactionless_pin.scenario import load_scenario
from reactionless_pin.settings import PlannerSettings
from reactionless_pin.template import (
    PoseSearch,
    TemplateSettings,
    chain_tips,
    default_end_effectors,
    example_capture,
    rest_pose,
    scenario_template,
)

SLOW = pytest.mark.skipif(
    os.environ.get("REACTIONLESS_SLOW_TESTS") != "1",
    reason="mesh robots take seconds each: set REACTIONLESS_SLOW_TESTS=1",
)


def written(tmp_path, urdf, name="scenario.toml"):
    path = tmp_path / name
    path.write_text(scenario_template(urdf, out=path))
    return path


def assert_plans_as_written(path):
    """The template loads, gives every per-joint vector by name, and plans with the defaults."""
    scenario = load_scenario(path)
    assert scenario.by_name == {"start.joints", "capture.joints", "capture.joint_velocity"}
    assert tomllib.loads(path.read_text()).get("planner") is None  # the default settings
    robot = SpaceRobot.from_urdf(scenario.robot.urdf)
    # The capture velocity is reactionless: |R θ̇| at round-off of |R| |θ̇|.
    cap = scenario.capture
    residual = np.linalg.norm(robot.reaction_matrix(cap.joints) @ cap.joint_velocity)
    scale = np.linalg.norm(robot.reaction_matrix(cap.joints)) * np.linalg.norm(cap.joint_velocity)
    assert residual <= 1e-12 * scale
    assert np.abs(cap.joints - scenario.start).max() > 0.05  # it does move
    outcome = plan_scenario(scenario)
    report = outcome.report
    assert report.ok and report.max_base_rate <= 1e-12 and report.start_error <= 1e-9
    assert report.capture_error <= 1e-9
    return outcome


@pytest.mark.parametrize("robot", ["planar_dual_arm", "spatial_dual_arm"])
def test_builtin_template_plans_as_written(tmp_path, robot):
    assert_plans_as_written(written(tmp_path, robot))


@SLOW
def test_dual_z1_template_plans_as_written(tmp_path):
    assert_plans_as_written(written(tmp_path, "dual_z1"))


@SLOW
def test_composed_dual_ur5_template_plans_as_written(tmp_path):
    urdf = compose_dual_arm("ur5", out=tmp_path / "dual_ur5.urdf")
    assert_plans_as_written(written(tmp_path, urdf))


def test_template_lists_joints_limits_and_candidates(tmp_path):
    text = written(tmp_path, "planar_dual_arm").read_text()
    robot = SpaceRobot.from_urdf("planar_dual_arm")
    assert 'urdf = "planar_dual_arm"' in text  # a built-in name stays a name
    for i, joint in enumerate(robot.joint_names):
        listing = f"#   {joint:<24} revolute   {robot.lower[i]:>+9.4f} {robot.upper[i]:>+9.4f}"
        assert listing in text
    assert "#   joint3: arm1_link3, arm1_ee" in text and "#   joint6: arm2_link3, arm2_ee" in text
    assert 'end_effectors = ["arm1_ee", "arm2_ee"]' in text
    data = tomllib.loads(text)
    assert list(data["start"]["joints"]) == robot.joint_names  # written in the joint order
    assert data["limits"] == {"acceleration": 1.0, "jerk": 10.0}
    assert "1 base-rotation constraint and a 5-dimensional" in text


def test_template_round_trips_with_its_comments(tmp_path):
    """tomlkit writes it: read and written again it is the same text, comments included; its
    floats read back bit for bit, and the commented-out [planner] is TOML of the defaults."""
    path = written(tmp_path, "spatial_dual_arm")
    text = path.read_text()
    doc = tomlkit.parse(text)
    assert tomlkit.dumps(doc) == text and doc.unwrap() == tomllib.loads(text)
    robot = SpaceRobot.from_urdf("spatial_dual_arm")
    search = PoseSearch(robot, default_end_effectors(chain_tips(robot)), TemplateSettings())
    start = rest_pose(search)
    theta, theta_dot = example_capture(search, start)
    scenario = load_scenario(path)
    np.testing.assert_array_equal(scenario.start, start)
    np.testing.assert_array_equal(scenario.capture.joints, theta)
    np.testing.assert_array_equal(scenario.capture.joint_velocity, theta_dot)
    lines = text.splitlines()
    block = lines[lines.index("# [planner]  # the defaults") + 1 :]
    block = [line.removeprefix("# ") for line in block[: block.index("")]]
    planner = tomllib.loads("\n".join(block))
    assert len(planner) == 5 and planner == {k: getattr(PlannerSettings(), k) for k in planner}
    assert "# [timing]" in lines and "# [[obstacles]]" in lines


def test_template_is_deterministic(tmp_path):
    assert scenario_template("spatial_dual_arm") == scenario_template("spatial_dual_arm")


def test_a_urdf_file_is_written_relative_to_the_scenario(tmp_path):
    (tmp_path / "models").mkdir()
    (tmp_path / "cases").mkdir()
    urdf = tmp_path / "models" / "robot.urdf"
    shutil.copy(BUILTIN_ROBOTS / "planar_dual_arm.urdf", urdf)
    path = written(tmp_path / "cases", urdf)
    assert 'urdf = "../models/robot.urdf"' in path.read_text()
    assert load_scenario(path).robot.urdf == urdf.resolve()
    assert f'urdf = "{urdf}"' in scenario_template(urdf)  # no destination: absolute


def test_rest_pose_avoids_the_singular_zero_pose():
    # Both planar arms stretched out at zero: the stacked [J; R] loses rank there.
    robot = SpaceRobot.from_urdf("planar_dual_arm")
    frames = default_end_effectors(chain_tips(robot))
    assert stacked_singular_values(robot, np.zeros(6), frames)[-1] < 1e-10
    search = PoseSearch(robot, frames, TemplateSettings())
    start = rest_pose(search)
    np.testing.assert_array_equal(start, 0.3 * (-1.0) ** np.arange(6))  # the first zigzag
    assert search.usable(start, robot.com_offset(start))


def test_rest_pose_keeps_twice_the_margin_from_the_limits():
    # spatial_dual_arm: joint1 and joint4 have limits [0.4, pi - 0.4], zero lies outside.
    robot = SpaceRobot.from_urdf("spatial_dual_arm")
    search = PoseSearch(robot, default_end_effectors(chain_tips(robot)), TemplateSettings())
    start = rest_pose(search)
    np.testing.assert_allclose(start[[0, 3]], 0.4 + 2 * 0.1)
    np.testing.assert_array_equal(start[[1, 2, 4, 5]], 0.0)


def test_default_end_effectors_prefer_a_frame_named_ee():
    tips = {"a": ["link6", "tool0", "gripper"], "b": ["link6", "arm_ee", "jaw"]}
    assert default_end_effectors(tips) == ["gripper", "arm_ee"]
