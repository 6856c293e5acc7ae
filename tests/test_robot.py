"""SpaceRobot: reaction matrix, null space, implied base motion, Jacobians."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin.cli import main
from reactionless_pin.errors import FrameNotFound, NoNullSpace, RobotError
from reactionless_pin.robot import (
    BUILTIN_ROBOTS,
    SpaceRobot,
    builtin_robots,
    builtin_robots_dir,
    resolve_urdf,
)

from .conftest import TABLE1_START
from .urdf_factory import dual_arm_urdf

FRAMES = ["arm1_ee", "arm2_ee"]
# Central differences with step 1e-6: truncation ~ h² |f'''| ≈ 1e-12 and
# round-off ~ 1e-16 |f| / h ≈ 1e-10 for |f| of a few metres → 1e-7 is safe.
FD_STEP = 1e-6
FD_TOL = 1e-7


def random_states(robot, count, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-2.5, 2.5, robot.n), rng.normal(size=robot.n)


def crba_base_twist(robot, theta, theta_dot, base_position=None):
    """Base twist (local frame) from the 6×6 base block of the CRBA mass matrix.

    Independent of reaction_matrix: zero generalized momentum of the base,
    M_bb v_b + M_bθ θ̇ = 0.
    """
    q = robot.configuration(theta, base_position)
    M = pin.crba(robot.model, robot.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    return -np.linalg.solve(M[:6, :6], M[:6, 6:] @ theta_dot)


@pytest.fixture(scope="module")
def spatial_robot(spatial_urdf):
    return SpaceRobot.from_urdf(spatial_urdf)


def test_planar_robot_is_detected(planar_robot):
    assert planar_robot.planar
    assert np.allclose(planar_robot.plane_normal, [0, 0, 1])
    assert planar_robot.reaction_matrix(TABLE1_START).shape == (1, 6)
    assert planar_robot.null_space_dimension(TABLE1_START) == 5
    assert planar_robot.joint_names == [f"joint{i}" for i in range(1, 7)]


def test_spatial_robot_keeps_three_rows(spatial_robot):
    assert not spatial_robot.planar
    theta = np.array([0.3, 0.4, -0.5, -0.2, 0.6, 0.3])
    assert spatial_robot.reaction_matrix(theta).shape == (3, 6)
    assert spatial_robot.null_space_dimension(theta) == 3


@pytest.mark.parametrize("which", ["planar", "spatial"])
def test_null_space_velocity_gives_zero_momentum(which, planar_robot, spatial_robot):
    robot = planar_robot if which == "planar" else spatial_robot
    for theta, raw in random_states(robot, 20):
        theta_dot = robot.project(theta, raw)
        v0 = robot.base_linear_velocity(theta, theta_dot)
        q = robot.configuration(theta, np.array([0.3, -0.2, 0.1]))
        h = pin.computeCentroidalMomentum(robot.model, robot.data, q, robot.velocity(theta_dot, v0))
        scale = robot.total_mass * np.abs(v0).max() + 1e-300
        # Round-off of a momentum sum over bodies: 1e-12 of its scale.
        assert np.abs(h.linear).max() <= 1e-12 * scale
        assert np.abs(h.angular).max() <= 1e-12 * np.abs(robot._reaction_rows(theta)).max()


def test_reaction_matrix_is_the_schur_complement(spatial_robot):
    robot = spatial_robot
    for theta, theta_dot in random_states(robot, 10, seed=1):
        v0 = robot.base_linear_velocity(theta, theta_dot)
        q = robot.configuration(theta)
        h = pin.computeCentroidalMomentum(robot.model, robot.data, q, robot.velocity(theta_dot, v0))
        assert np.allclose(h.linear, 0.0, atol=1e-10)
        np.testing.assert_allclose(h.angular, robot.reaction_matrix(theta) @ theta_dot, atol=1e-10)


@pytest.mark.parametrize("which", ["planar", "spatial"])
def test_crba_base_twist_confirms_no_rotation(which, planar_robot, spatial_robot):
    """The independent derivation: the CRBA base block gives zero base angular rate."""
    robot = planar_robot if which == "planar" else spatial_robot
    for theta, raw in random_states(robot, 10, seed=2):
        theta_dot = robot.project(theta, raw)
        twist = crba_base_twist(robot, theta, theta_dot)
        assert np.abs(twist[3:]).max() <= 1e-13 * np.abs(theta_dot).max()
        np.testing.assert_allclose(
            twist[:3], robot.base_linear_velocity(theta, theta_dot), atol=1e-12
        )
        # and a velocity outside the null space does rotate it
        bad = raw - theta_dot
        assert np.abs(crba_base_twist(robot, theta, bad)[3:]).max() > 1e-6


def test_projector_is_idempotent_symmetric_and_annihilates_r(spatial_robot, planar_robot):
    for robot in (planar_robot, spatial_robot):
        for theta, raw in random_states(robot, 5, seed=3):
            P = robot.null_space_projector(theta)
            R = robot.reaction_matrix(theta)
            np.testing.assert_allclose(P @ P, P, atol=1e-12)
            np.testing.assert_allclose(P, P.T, atol=1e-12)
            np.testing.assert_allclose(R @ P, 0.0, atol=1e-10)
            np.testing.assert_allclose(robot.project(theta, raw), P @ raw, atol=1e-12)


def test_reactionless_residual_is_the_worst_knot_relative_to_the_fastest(spatial_robot):
    """Projected knots give round-off; one knot with a reaction gives its |R w|_∞ over
    ‖R‖₂ and the largest speed of the motion, whatever the velocities' scale."""
    robot = spatial_robot
    states = list(random_states(robot, 4, seed=5))
    theta = np.array([th for th, _ in states])
    w = np.array([robot.project(th, raw) for th, raw in states])
    assert robot.reactionless_residual(theta, w) <= 1e-14  # round-off of the projection
    assert robot.reactionless_residual(theta, 0 * w) == 0.0  # at rest
    R = robot.reaction_matrix(theta[2])
    w[2] = R[0] / np.linalg.norm(R[0])  # a unit velocity that turns the base
    expected = np.abs(R @ w[2]).max() / (np.linalg.norm(R, 2) * np.linalg.norm(w, axis=1).max())
    assert robot.reactionless_residual(theta, w) == pytest.approx(expected, rel=1e-12)
    assert robot.reactionless_residual(theta, 7 * w) == pytest.approx(expected, rel=1e-12)


def test_projecting_a_motion_is_projecting_each_knot(spatial_robot, planar_robot, monkeypatch):
    """The batched projection is :meth:`project` knot by knot, to the bit, also at a knot
    whose R Rᵀ is singular (one of R's rows zeroed there: the pseudo-inverse fallback)."""
    for robot in (planar_robot, spatial_robot):
        states = list(random_states(robot, 6, seed=11))
        theta = np.array([th for th, _ in states])
        raw = np.array([r for _, r in states])
        exact, odd = robot.reaction_matrix, theta[3].copy()

        def reaction(th, exact=exact, odd=odd):
            R = exact(th).copy()
            if np.array_equal(th, odd) and len(R) > 1:
                R[1] = 0.0  # rank-deficient: R Rᵀ singular
            return R

        monkeypatch.setattr(robot, "reaction_matrix", reaction)
        batched = robot.project_motion(theta, raw)
        one_by_one = np.array([robot.project(th, r) for th, r in zip(theta, raw, strict=True)])
        assert np.array_equal(batched, one_by_one)
        assert np.abs(batched - raw).max() > 1e-3  # the raw velocities were not reactionless
        monkeypatch.undo()


def test_projector_is_continuous(spatial_robot):
    """No basis flips: the projector changes by O(step) along a path."""
    theta = np.array([0.3, 0.4, -0.5, -0.2, 0.6, 0.3])
    direction = np.ones(6) / np.sqrt(6)
    P0 = spatial_robot.null_space_projector(theta)
    for step in (1e-3, 1e-4):
        P1 = spatial_robot.null_space_projector(theta + step * direction)
        assert np.abs(P1 - P0).max() < 100 * step


@pytest.mark.parametrize("which", ["planar", "spatial"])
def test_reactionless_jacobian_matches_finite_differences_with_com_fixed(
    which, planar_robot, spatial_robot
):
    robot = planar_robot if which == "planar" else spatial_robot
    frames = FRAMES if which == "planar" else ["a_ee", "b_ee"]
    com = np.array([0.1, -0.2, 0.05])
    for theta, _ in random_states(robot, 4, seed=4):
        jacobians = robot.reactionless_jacobians(theta, frames)
        for i in range(robot.n):
            e = np.zeros(robot.n)
            e[i] = FD_STEP
            plus = robot.frame_positions(theta + e, frames, com=com)
            minus = robot.frame_positions(theta - e, frames, com=com)
            fd = (plus - minus) / (2 * FD_STEP)
            for k in range(len(frames)):
                np.testing.assert_allclose(jacobians[k][:, i], fd[k], atol=FD_TOL)


def test_reactionless_jacobian_on_the_manifold(spatial_robot):
    """Move the full configuration with pin.integrate along the implied velocity."""
    robot = spatial_robot
    for theta, raw in random_states(robot, 4, seed=5):
        theta_dot = robot.project(theta, raw)
        v = robot.velocity(theta_dot, robot.base_linear_velocity(theta, theta_dot))
        q = robot.configuration(theta)
        fid = robot.frame_id("a_ee")
        positions = []
        for sign in (1.0, -1.0):
            qs = pin.integrate(robot.model, q, sign * FD_STEP * v)
            pin.framesForwardKinematics(robot.model, robot.data, qs)
            positions.append(robot.data.oMf[fid].translation.copy())
        fd = (positions[0] - positions[1]) / (2 * FD_STEP)
        np.testing.assert_allclose(
            robot.reactionless_jacobian(theta, "a_ee") @ theta_dot, fd, atol=FD_TOL
        )


def test_com_and_angular_jacobians_match_finite_differences(spatial_robot):
    robot = spatial_robot
    theta = np.array([0.3, 0.4, -0.5, -0.2, 0.6, 0.3])
    J_com = robot.com_jacobian(theta)
    J_w = robot.angular_jacobians(theta, ["a_ee"])[0]
    R0 = robot.frame_rotations(theta, ["a_ee"])[0]
    for i in range(robot.n):
        e = np.zeros(robot.n)
        e[i] = FD_STEP
        fd_com = (robot.com_offset(theta + e) - robot.com_offset(theta - e)) / (2 * FD_STEP)
        np.testing.assert_allclose(J_com[:, i], fd_com, atol=FD_TOL)
        R_plus = robot.frame_rotations(theta + e, ["a_ee"])[0]
        R_minus = robot.frame_rotations(theta - e, ["a_ee"])[0]
        fd_w = (pin.log3(R_plus @ R0.T) - pin.log3(R_minus @ R0.T)) / (2 * FD_STEP)
        np.testing.assert_allclose(J_w[:, i], fd_w, atol=FD_TOL)


def test_base_position_keeps_the_com(planar_robot):
    com = np.array([0.5, 0.25, 0.0])
    theta = TABLE1_START + 0.3
    base = planar_robot.base_position(theta, com)
    q = planar_robot.configuration(theta, base)
    np.testing.assert_allclose(
        pin.centerOfMass(planar_robot.model, planar_robot.data, q), com, atol=1e-14
    )


def test_unknown_frame_lists_the_valid_ones(planar_robot):
    with pytest.raises(FrameNotFound, match="arm1_ee"):
        planar_robot.frame_id("arm3_ee")


def test_planar_detection_rejects_out_of_plane_coupling(tmp_path):
    """Parallel axes, but COMs off the plane: the other rows do not vanish → spatial."""
    spec = dict(
        arms=[
            dict(prefix="a_", mount=(0, 0.5, 0), lengths=[1, 1, 1], masses=[5, 5, 5]),
            dict(prefix="b_", mount=(0, -0.5, 0), lengths=[1, 1, 1], masses=[5, 5, 5]),
        ]
    )
    flat = tmp_path / "flat.urdf"
    flat.write_text(dual_arm_urdf(**spec))
    assert SpaceRobot.from_urdf(flat).planar
    offset = tmp_path / "offset.urdf"
    offset.write_text(dual_arm_urdf(**spec, com_z_offset=0.2))
    assert not SpaceRobot.from_urdf(offset).planar
    assert SpaceRobot.from_urdf(offset, planar=True).planar  # the user may insist


def test_forcing_planar_on_a_spatial_robot_is_an_error(spatial_urdf):
    with pytest.raises(RobotError, match="not all parallel"):
        SpaceRobot.from_urdf(spatial_urdf, planar=True)


def test_no_null_space_names_joints(tmp_path):
    path = tmp_path / "one_joint.urdf"
    path.write_text(
        dual_arm_urdf(arms=[dict(prefix="a_", mount=(0, 0.5, 0), lengths=[1.0], masses=[5.0])])
    )
    with pytest.raises(NoNullSpace, match="a_j0"):
        SpaceRobot.from_urdf(path)


def test_continuous_joints_are_supported(tmp_path):
    path = tmp_path / "continuous.urdf"
    spec = dict(
        arms=[
            dict(prefix="a_", mount=(0, 0.5, 0), lengths=[1, 1], masses=[5, 5]),
            dict(prefix="b_", mount=(0, -0.5, 0), lengths=[1, 1], masses=[5, 5]),
        ]
    )
    path.write_text(dual_arm_urdf(**spec, joint_type="continuous"))
    robot = SpaceRobot.from_urdf(path)
    theta = np.array([0.3, -1.0, 2.0, 0.5])
    np.testing.assert_allclose(robot.joint_coordinates(robot.configuration(theta)), theta)
    assert np.all(np.isinf(robot.upper))
    theta_dot = robot.project(theta, np.ones(4))
    assert np.abs(crba_base_twist(robot, theta, theta_dot)[3:]).max() < 1e-13


@pytest.mark.parametrize(
    "text, match",
    [
        ("this is not xml", "does not parse"),
        ('<robot name="x"><link name="only"/></robot>', "no movable joint"),
    ],
)
def test_bad_urdf(tmp_path, text, match):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(RobotError, match=match):
        SpaceRobot.from_urdf(path)


#: URDFs urdfdom rejects, each with the words of its first diagnostic (which it prints on fd 2).
UNPARSABLE = [
    (
        '<robot name="x"><link name="a"/><joint name="j" type="revolute"><parent link="a"/>'
        "</joint></robot>",
        "Joint [j] is of type REVOLUTE but it does not specify limits",
    ),
    ("plain garbage", "XML_ERROR_PARSING_TEXT"),
]


@pytest.mark.parametrize("text, why", UNPARSABLE, ids=["no limits", "not xml"])
def test_unparsable_urdf_names_urdfdoms_reason_and_keeps_stderr_quiet(tmp_path, capfd, text, why):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    with pytest.raises(RobotError, match="does not parse") as caught:
        SpaceRobot.from_urdf(path)
    assert why in str(caught.value) and "\n" not in str(caught.value)
    os.write(2, b"after the parse\n")  # fd 2 is restored: this reaches the real stderr
    assert capfd.readouterr().err == "after the parse\n"


@pytest.mark.parametrize("text, why", UNPARSABLE, ids=["no limits", "not xml"])
def test_unparsable_urdf_on_the_command_line_is_one_line_and_exit_2(tmp_path, capfd, text, why):
    path = tmp_path / "bad.urdf"
    path.write_text(text)
    assert main(["info", str(path)]) == 2
    out, err = capfd.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and err.startswith(f"reactionless: error: URDF {path}: does not")
    assert why in err


def test_missing_urdf_lists_builtins():
    with pytest.raises(RobotError, match="dual_z1, planar_dual_arm, spatial_dual_arm"):
        SpaceRobot.from_urdf("no_such_robot")


def test_point_jacobian_matches_finite_differences_with_the_com_fixed():
    """The velocity of a point on a link, the base moving so that the COM stays put."""
    robot = SpaceRobot.from_urdf("spatial_dual_arm")
    rng = np.random.default_rng(3)
    theta, com = rng.uniform(-1.0, 1.0, robot.n), np.array([0.3, -0.2, 0.1])
    frame = robot.frame_id("arm1_ee")
    offset = np.array([0.1, -0.05, 0.2])

    def world(th):
        q = robot.configuration(th, robot.base_position(th, com))
        pin.framesForwardKinematics(robot.model, robot.data, q)
        placement = robot.data.oMf[frame]
        return placement.translation + placement.rotation @ offset

    J = robot.point_jacobian(theta, com, frame, world(theta))
    steps = np.eye(robot.n) * 1e-6
    fd = np.column_stack([(world(theta + e) - world(theta - e)) / 2e-6 for e in steps])
    # central differences: truncation O(1e-12) on O(1) second derivatives, round-off 1e-10
    np.testing.assert_allclose(J, fd, atol=1e-8)


def test_builtin_robots_are_the_checkouts_robots_urdf():
    # Run from a checkout the source folder itself; a wheel maps it into the package
    # (setup.py), which .ci/wheel-test exercises.
    source = Path(__file__).resolve().parents[1] / "robots" / "urdf"
    assert builtin_robots_dir() == BUILTIN_ROBOTS == source
    assert builtin_robots() == sorted(p.stem for p in source.glob("*.urdf"))
    assert resolve_urdf("dual_z1") == source / "dual_z1.urdf"
