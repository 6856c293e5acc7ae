"""Capture state: COM-fixed configuration (eq. 4) and the reactionless capture velocity."""

from __future__ import annotations

import numpy as np
import pytest

from reactionless_pin.capture import (
    capture_velocity,
    check_reactionless_velocity,
    reach_bounds,
    solve_capture,
    solve_capture_configuration,
    start_com,
)
from reactionless_pin.errors import CaptureNotFound, CaptureUnreachable, InputError, LimitViolation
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


def test_unreachable_position_names_the_reach_bound(planar_robot):
    far = np.array([[20.0, 0.0, 0.0], [0.0, -20.0, 0.0]])
    with pytest.raises(CaptureUnreachable, match="reach bound 3.75 m") as info:
        solve_capture_configuration(planar_robot, TABLE1_START, FRAMES, far)
    # the miss is the distance beyond the bound [m]: the COM is 0.05 m from the bus
    # centre at the start, so |far - c| is 20 ± 0.05 m
    assert abs(info.value.residual - (20.0 - 3.75)) < 0.1


def _straight_arms() -> np.ndarray:
    """Arm 1 straight along +y, arm 2 along -y (links extend along their local x)."""
    return np.array([np.pi / 2, 0.0, 0.0, -np.pi / 2, 0.0, 0.0])


def test_reach_bound_holds_everywhere_and_is_attained_by_the_straight_arms(planar_robot):
    bounds = reach_bounds(planar_robot, FRAMES)
    # built-in planar robot: bus 400 kg, six 12 kg links of 1 m from mounts 0.75 m off the
    # bus centre: the tree sums are 0.75 + 3 = 3.75 m (to the COM) and 7.5 m (apart)
    np.testing.assert_allclose(bounds.distance, [3.75, 3.75], rtol=1e-12)
    np.testing.assert_allclose(bounds.separation, [[0.0, 7.5], [7.5, 0.0]], rtol=1e-12)
    rng = np.random.default_rng(0)
    com = np.zeros(3)
    for _ in range(200):
        theta = rng.uniform(planar_robot.lower, planar_robot.upper)
        p = planar_robot.frame_positions(theta, FRAMES, com=com)
        assert np.all(np.linalg.norm(p - com, axis=1) <= bounds.distance)
        assert np.linalg.norm(p[0] - p[1]) <= bounds.separation[0, 1]
    # straight arms in opposite directions: the arms' link COMs cancel, the COM is the
    # bus centre and each tip is 3.75 m from it (the bound is exact here, to round-off)
    p = planar_robot.frame_positions(_straight_arms(), FRAMES, com=com)
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), bounds.distance, rtol=1e-12)


def test_reach_bounds_hold_on_a_spatial_robot_and_with_a_prismatic_joint(spatial_urdf, tmp_path):
    from .urdf_factory import OTHER_PLANAR, dual_arm_urdf

    text = dual_arm_urdf(**OTHER_PLANAR).replace(
        '<joint name="left_j1" type="revolute">', '<joint name="left_j1" type="prismatic">', 1
    )
    text = text.replace('<axis xyz="0 0 1"/>', '<axis xyz="1 0 0"/>', 2).replace(
        '<axis xyz="1 0 0"/>', '<axis xyz="0 0 1"/>', 1
    )  # left_j1 slides along its link (x), every other joint turns about z
    (tmp_path / "slide.urdf").write_text(text)
    cases = [
        (SpaceRobot.from_urdf(spatial_urdf), ["a_ee", "b_ee"]),
        (SpaceRobot.from_urdf(tmp_path / "slide.urdf"), ["left_gripper", "right_gripper"]),
    ]
    slide = cases[1][0]
    assert slide.model.joints[3].shortname() == "JointModelPX"  # left_j1 (3.1 m travel)
    rng = np.random.default_rng(1)
    for robot, frames in cases:
        bounds = reach_bounds(robot, frames)
        closest = np.inf  # the smallest slack of a bound over the samples, relative
        for _ in range(200):
            theta = rng.uniform(robot.lower, robot.upper)
            p = robot.frame_positions(theta, frames, com=np.zeros(3))
            closest = min(closest, *(1.0 - np.linalg.norm(p, axis=1) / bounds.distance))
            assert np.linalg.norm(p[0] - p[1]) <= bounds.separation[0, 1]
        assert 0.0 <= closest < 0.2  # sound, and not loose by more than a fifth


def test_speed_bound_holds_for_velocities_within_the_limits(planar_robot, spatial_urdf):
    """|ṗ| ≤ Σ v_max ρ for every θ̇ within the limits (the corners of the box, where a
    linear map's norm is largest), with zero momentum (the reactionless Jacobians)."""
    rng = np.random.default_rng(2)
    for robot, frames in ((planar_robot, FRAMES), (SpaceRobot.from_urdf(spatial_urdf), None)):
        frames = frames or ["a_ee", "b_ee"]
        bounds = reach_bounds(robot, frames)
        fastest = 0.0
        for _ in range(100):
            theta = rng.uniform(robot.lower, robot.upper)
            for J, bound in zip(
                robot.reactionless_jacobians(theta, frames), bounds.speed, strict=True
            ):
                corners = rng.choice([-1.0, 1.0], (20, robot.n)) * robot.velocity_limit
                fastest = max(fastest, *(np.linalg.norm(corners @ J.T, axis=1) / bound))
        assert 0.5 < fastest <= 1.0


def test_capture_faster_than_the_speed_bound_is_unreachable(planar_robot):
    bounds = reach_bounds(planar_robot, FRAMES)
    assert bounds.speed[0] == pytest.approx(6.0, rel=1e-12)  # 1 rad/s on levers 0.75-3.75 m
    v = np.array([[7.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    for form in (dict(joints=TABLE1_CAPTURE), dict(ee_position=_positions(planar_robot))):
        with pytest.raises(CaptureUnreachable, match="speed bound 6 m/s") as info:
            solve_capture(planar_robot, TABLE1_START, FRAMES, ee_velocity=v, **form)
        assert info.value.residual == pytest.approx(1.0, rel=1e-12)


def _positions(robot, theta=TABLE1_CAPTURE) -> np.ndarray:
    return robot.frame_positions(theta, FRAMES, com=start_com(robot, TABLE1_START))


def test_end_effectors_apart_beyond_their_separation_bound(tmp_path):
    """Both arms on one face of the bus: each tip can reach 2.4 m from the COM, but the two
    are never more than the tree path between them apart (1 + 0.4 + 1 m)."""
    from .urdf_factory import dual_arm_urdf

    arm = dict(lengths=[0.5, 0.5], masses=[2.0, 2.0])
    (tmp_path / "one_side.urdf").write_text(
        dual_arm_urdf(
            arms=[
                dict(prefix="a_", mount=(0.2, 1.0, 0.0), ee="a_ee", **arm),
                dict(prefix="b_", mount=(-0.2, 1.0, 0.0), ee="b_ee", **arm),
            ]
        )
    )
    robot = SpaceRobot.from_urdf(tmp_path / "one_side.urdf")
    frames = ["a_ee", "b_ee"]
    bounds = reach_bounds(robot, frames)
    assert bounds.separation[0, 1] == pytest.approx(2.4, rel=1e-12)
    start = np.zeros(4)
    com = start_com(robot, start)
    # 1.8 m from the COM each (within the reach bounds), 3.6 m apart
    targets = com + np.array([[1.8, 0.0, 0.0], [-1.8, 0.0, 0.0]])
    assert np.all(np.linalg.norm(targets - com, axis=1) < bounds.distance)
    with pytest.raises(CaptureUnreachable, match="separation bound 2.4 m") as info:
        solve_capture_configuration(robot, start, frames, targets)
    assert info.value.residual == pytest.approx(3.6 - 2.4, rel=1e-9)


def test_a_pose_within_the_bounds_that_the_solve_cannot_place_is_not_found(planar_robot):
    """Both tips at one point 3.7 m from the COM on arm 1's side: within each reach bound
    (3.75 m) and the separation bound, but arm 2 (mounted on the far side) cannot get
    there: the local solve fails, which proves nothing ("not found", exit code 1)."""
    targets = _same_point_far_out(planar_robot)
    with pytest.raises(CaptureNotFound, match="no capture configuration found") as info:
        solve_capture_configuration(planar_robot, TABLE1_START, FRAMES, targets)
    assert info.value.residual > 0.1  # [m]: arm 2 stays far from the point
    assert "not proved unreachable" in str(info.value)
    # an iteration cap makes a reachable pose "not found" too, never "unreachable"
    reachable = _positions(planar_robot)
    with pytest.raises(CaptureNotFound):
        solve_capture_configuration(planar_robot, TABLE1_START, FRAMES, reachable, max_iterations=1)


def _same_point_far_out(robot) -> np.ndarray:
    com = start_com(robot, TABLE1_START)
    point = com + np.array([0.0, 3.7, 0.0])
    return np.array([point, point])


def test_velocity_unattainable_at_the_found_configuration_is_not_found(spatial_urdf):
    """Task-space form: a velocity the stacked [J; R] rows cannot meet at the configuration
    the solve found proves nothing about other configurations reaching the positions; at a
    given configuration (joint-space form) the same refusal is a proof."""
    robot = SpaceRobot.from_urdf(spatial_urdf)
    frames = ["a_ee", "b_ee"]
    start = np.array([0.2, 0.3, -0.4, -0.2, 0.3, 0.4])
    goal = np.array([0.5, 0.1, -0.2, -0.4, 0.5, 0.2])
    targets = robot.frame_positions(goal, frames, com=start_com(robot, start))
    v = np.array([[0.05, 0.01, 0.02], [0.0, 0.03, -0.01]])  # 6 rows + 3 against 6 joints
    with pytest.raises(CaptureNotFound, match="at the configuration the solve found"):
        solve_capture(robot, start, frames, ee_position=targets, ee_velocity=v)
    theta = solve_capture_configuration(robot, start, frames, targets)
    with pytest.raises(CaptureUnreachable, match="conflict"):
        solve_capture(robot, start, frames, joints=theta, ee_velocity=v)
    rotating = np.array([0.01, 0, 0, 0, 0, 0])
    with pytest.raises(CaptureNotFound, match="rotates the base"):
        solve_capture(robot, start, frames, ee_position=targets, joint_velocity=rotating)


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


def test_capture_outside_limits(planar_robot):
    with pytest.raises(LimitViolation, match="joint1"):
        solve_capture(planar_robot, TABLE1_START, FRAMES, joints=np.full(6, 4.0))
    fast = planar_robot.project(TABLE1_CAPTURE, np.array([1.0, 0, 0, 0, 0, 0]))
    fast *= 1.5 / np.abs(fast).max()  # reactionless, 1.5 times the 1 rad/s limit
    with pytest.raises(LimitViolation, match="slower"):  # a given joint velocity: a fact
        solve_capture(
            planar_robot, TABLE1_START, FRAMES, joints=TABLE1_CAPTURE, joint_velocity=fast
        )


def test_least_norm_velocity_over_a_limit_is_replaced_by_one_within(planar_robot):
    """80 times Table 1's end-effector velocity: the least-norm reactionless θ̇ needs
    1.025 rad/s (limit 1), and another reactionless θ̇ within the limits meets the rows."""
    v = 80 * TABLE1_EE_VELOCITY
    least, _ = capture_velocity(planar_robot, TABLE1_CAPTURE, FRAMES, v)
    assert np.abs(least).max() > 1.02
    state = solve_capture(planar_robot, TABLE1_START, FRAMES, joints=TABLE1_CAPTURE, ee_velocity=v)
    limit = planar_robot.velocity_limit
    assert np.all(np.abs(state.theta_dot) <= limit) and np.abs(state.theta_dot).max() > 0.999
    # rows met to round-off, as the least-norm solve meets them (m/s, kg m²/s)
    np.testing.assert_allclose(state.ee_velocities, v, atol=1e-13)
    R = planar_robot.reaction_matrix(state.theta)
    assert np.abs(R @ state.theta_dot).max() < 1e-13


def test_too_fast_at_the_given_configuration_is_proved_by_a_certificate(planar_robot):
    """100 times Table 1's velocity: no reactionless θ̇ within the limits meets it at the
    given configuration; the Farkas certificate proves it (exit code 2)."""
    v = 100 * TABLE1_EE_VELOCITY
    assert np.linalg.norm(v, axis=1).max() < reach_bounds(planar_robot, FRAMES).speed.min()
    with pytest.raises(CaptureUnreachable, match="Farkas certificate") as info:
        solve_capture(planar_robot, TABLE1_START, FRAMES, joints=TABLE1_CAPTURE, ee_velocity=v)
    assert info.value.residual > 1e-3  # the certified gap, far above any tolerance
    # at a configuration the task-space solve found, the same certificate proves nothing
    with pytest.raises(CaptureNotFound, match="Farkas certificate"):
        solve_capture(
            planar_robot, TABLE1_START, FRAMES, ee_position=_positions(planar_robot), ee_velocity=v
        )


def test_exactly_one_form(planar_robot):
    with pytest.raises(InputError, match="exactly one"):
        solve_capture(planar_robot, TABLE1_START, FRAMES)


# ------------------------------------------------- exit codes through `reactionless plan`
def _task_space_scenario(tmp_path, positions: np.ndarray):
    text = f"""
name = "capture"
[robot]
urdf = "planar_dual_arm"
end_effectors = ["arm1_ee", "arm2_ee"]
[start]
joints = {TABLE1_START.tolist()}
[capture]
ee_position = {np.asarray(positions).tolist()}
[limits]
acceleration = 1.0
jerk = 10.0
"""
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_cli_beyond_reach_exits_2_naming_the_bound(tmp_path, capsys):
    from reactionless_pin.cli import main

    path = _task_space_scenario(tmp_path, [[10.0, 0.0, 0.0], [0.0, -10.0, 0.0]])
    assert main(["plan", str(path), "--out", str(tmp_path / "o.npz")]) == 2
    err = capsys.readouterr().err
    assert "capture state unreachable" in err and "reach bound 3.75 m" in err
    assert err.count("\n") == 1 and not (tmp_path / "o.npz").exists()


def test_cli_not_found_within_the_bounds_exits_1_with_the_residual(tmp_path, capsys, planar_robot):
    from reactionless_pin.cli import main

    path = _task_space_scenario(tmp_path, _same_point_far_out(planar_robot))
    assert main(["plan", str(path), "--out", str(tmp_path / "o.npz")]) == 1
    err = capsys.readouterr().err
    assert "no capture configuration found" in err and "misses by" in err
    assert "unreachable" not in err.replace("not proved unreachable", "")
    assert err.count("\n") == 1 and not (tmp_path / "o.npz").exists()
