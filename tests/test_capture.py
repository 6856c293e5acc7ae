"""Capture state: COM-fixed configuration (eq. 4) and the reactionless capture velocity."""

from __future__ import annotations

import numpy as np
import pytest

from reactionless_pin.capture import (
    capture_velocity,
    check_reactionless_velocity,
    solve_capture,
    solve_capture_configuration,
    start_com,
)
from reactionless_pin.errors import CaptureUnreachable, InputError, LimitViolation
from reactionless_pin.robot import SpaceRobot

from .conftest import TABLE1_CAPTURE, TABLE1_EE_VELOCITY, TABLE1_START

FRAMES = ["arm1_ee", "arm2_ee"]


def test_joint_space_form_hits_the_velocity_without_rotating_the_base(planar_robot):
    state = solve_capture(
        planar_robot, TABLE1_START, FRAMES, joints=TABLE1_CAPTURE, ee_velocity=TABLE1_EE_VELOCITY
    )
    # The end-effector velocity is met to round-off (m/s) ...
    np.testing.assert_allclose(state.ee_velocities, TABLE1_EE_VELOCITY, atol=1e-14)
    # ... and the base does not rotate (kg m²/s).
    assert abs(planar_robot.reaction_matrix(state.theta) @ state.theta_dot).max() < 1e-14
    # COM fixed at its start value; base placed accordingly.
    np.testing.assert_allclose(state.com, start_com(planar_robot, TABLE1_START))
    np.testing.assert_allclose(
        planar_robot.base_position(state.theta, state.com), state.base_position
    )


def test_gjm_alone_would_rotate_the_base_but_the_stacked_solve_does_not(planar_robot):
    """The paper's GJM pseudo-inverse ignores R: its least-norm velocity rotates the base."""
    J = np.vstack(
        [
            planar_robot.task_rows() @ J
            for J in planar_robot.reactionless_jacobians(TABLE1_CAPTURE, FRAMES)
        ]
    )
    v = np.concatenate([planar_robot.task_rows() @ t for t in TABLE1_EE_VELOCITY])
    gjm = np.linalg.pinv(J) @ v
    R = planar_robot.reaction_matrix(TABLE1_CAPTURE)
    assert abs(R @ gjm).max() > 1e-4
    stacked, residual = capture_velocity(planar_robot, TABLE1_CAPTURE, FRAMES, TABLE1_EE_VELOCITY)
    assert abs(R @ stacked).max() < 1e-14 and residual < 1e-14


def test_task_space_form_reaches_the_positions_close_to_the_start(planar_robot):
    com = start_com(planar_robot, TABLE1_START)
    targets = planar_robot.frame_positions(TABLE1_CAPTURE, FRAMES, com=com)
    theta = solve_capture_configuration(planar_robot, TABLE1_START, FRAMES, targets)
    np.testing.assert_allclose(
        planar_robot.frame_positions(theta, FRAMES, com=com), targets, atol=1e-9
    )
    # Redundant (6 joints, 4 position rows): the solution chosen is at least as
    # close to the start as the Table-1 configuration that also reaches them.
    assert (
        np.linalg.norm(theta - TABLE1_START) <= np.linalg.norm(TABLE1_CAPTURE - TABLE1_START) + 1e-9
    )


def test_task_space_form_with_orientation(spatial_urdf):
    robot = SpaceRobot.from_urdf(spatial_urdf)
    frames = ["a_ee", "b_ee"]
    start = np.array([0.2, 0.3, -0.4, -0.2, 0.3, 0.4])
    goal = np.array([0.5, 0.1, -0.2, -0.4, 0.5, 0.2])
    com = start_com(robot, start)
    targets = robot.frame_positions(goal, frames, com=com)
    import pinocchio as pin

    quats = [pin.Quaternion(Rm).coeffs() for Rm in robot.frame_rotations(goal, frames)]
    theta = solve_capture_configuration(robot, start, frames, targets, np.array(quats))
    np.testing.assert_allclose(robot.frame_positions(theta, frames, com=com), targets, atol=1e-9)
    for Rm, Rt in zip(
        robot.frame_rotations(theta, frames), robot.frame_rotations(goal, frames), strict=True
    ):
        assert np.linalg.norm(pin.log3(Rm @ Rt.T)) < 1e-9


def test_unreachable_position_reports_the_remaining_error(planar_robot):
    far = np.array([[20.0, 0.0, 0.0], [0.0, -20.0, 0.0]])
    with pytest.raises(CaptureUnreachable, match="COM fixed") as info:
        solve_capture_configuration(planar_robot, TABLE1_START, FRAMES, far)
    assert info.value.residual > 10.0


def test_velocity_needing_base_rotation_is_refused(spatial_urdf):
    """Spatial, 6 joints: 6 end-effector rows + 3 reaction rows > 6 unknowns."""
    robot = SpaceRobot.from_urdf(spatial_urdf)
    theta = np.array([0.3, 0.4, -0.5, -0.2, 0.6, 0.3])
    with pytest.raises(CaptureUnreachable, match="conflict"):
        capture_velocity(
            robot, theta, ["a_ee", "b_ee"], np.array([[0.05, 0.01, 0.02], [0.0, 0.03, -0.01]])
        )


def test_out_of_plane_velocity_is_refused(planar_robot):
    with pytest.raises(CaptureUnreachable, match="plane"):
        capture_velocity(planar_robot, TABLE1_CAPTURE, FRAMES, np.array([[0, 0, 0.01], [0, 0, 0]]))


def test_given_joint_velocity_must_be_reactionless(planar_robot):
    bad = np.array([0.01, 0, 0, 0, 0, 0])
    with pytest.raises(CaptureUnreachable, match="nearest one") as info:
        check_reactionless_velocity(planar_robot, TABLE1_CAPTURE, bad)
    assert info.value.residual > 0
    good = planar_robot.project(TABLE1_CAPTURE, bad)
    check_reactionless_velocity(planar_robot, TABLE1_CAPTURE, good)
    state = solve_capture(
        planar_robot, TABLE1_START, FRAMES, joints=TABLE1_CAPTURE, joint_velocity=good
    )
    np.testing.assert_array_equal(state.theta_dot, good)


def test_capture_outside_limits_and_too_fast(planar_robot):
    with pytest.raises(LimitViolation, match="joint1"):
        solve_capture(planar_robot, TABLE1_START, FRAMES, joints=np.full(6, 4.0))
    with pytest.raises(LimitViolation, match="slower"):
        solve_capture(
            planar_robot,
            TABLE1_START,
            FRAMES,
            joints=TABLE1_CAPTURE,
            ee_velocity=100 * TABLE1_EE_VELOCITY,
        )


def test_exactly_one_form(planar_robot):
    with pytest.raises(InputError, match="exactly one"):
        solve_capture(planar_robot, TABLE1_START, FRAMES)
