"""CasADi expressions of symbolic.py against Pinocchio (SpaceRobot), joint type by joint type."""

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin.errors import RobotError
from reactionless_pin.robot import SpaceRobot
from reactionless_pin.symbolic import SymbolicRobot

# Every supported joint type once, placements with rotations, inertias with
# off-diagonal terms and rotated inertial frames: nothing is axis-aligned.
MIXED_URDF = """<?xml version="1.0"?>
<robot name="mixed">
  <link name="base">
    <inertial><origin xyz="0.05 -0.02 0.03" rpy="0.1 0.2 0.3"/><mass value="300"/>
      <inertia ixx="90" ixy="2" ixz="-1" iyy="80" iyz="1.5" izz="120"/></inertial>
  </link>
  <joint name="j_unaligned" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0.2 0.7 0.1" rpy="0.3 -0.2 0.5"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-3" upper="3" velocity="1" effort="50"/>
  </joint>
  <link name="l1">
    <inertial><origin xyz="0.4 0.05 -0.02" rpy="0.2 0 -0.1"/><mass value="10"/>
      <inertia ixx="0.05" ixy="0.01" ixz="0" iyy="0.9" iyz="0.02" izz="0.95"/></inertial>
  </link>
  <joint name="j_x" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0.8 0 0" rpy="0 0.4 0"/><axis xyz="1 0 0"/>
    <limit lower="-3" upper="3" velocity="1" effort="50"/>
  </joint>
  <link name="l2">
    <inertial><origin xyz="0.3 0.1 0" rpy="0 0 0"/><mass value="8"/>
      <inertia ixx="0.04" ixy="0" ixz="0.01" iyy="0.5" iyz="0" izz="0.52"/></inertial>
  </link>
  <joint name="j_slide" type="prismatic">
    <parent link="l2"/><child link="l3"/>
    <origin xyz="0.6 0 0.1" rpy="0.2 0.1 0"/><axis xyz="0.8 0 0.6"/>
    <limit lower="-0.3" upper="0.3" velocity="0.5" effort="100"/>
  </joint>
  <link name="l3">
    <inertial><origin xyz="0.2 0 0" rpy="0 0 0"/><mass value="5"/>
      <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
  </link>
  <joint name="j_wrist" type="continuous">
    <parent link="l3"/><child link="l4"/>
    <origin xyz="0.4 0 0" rpy="0 0 0.7"/><axis xyz="0 0 1"/>
    <limit velocity="1" effort="20"/>
  </joint>
  <link name="l4">
    <inertial><origin xyz="0.1 0.05 0" rpy="0 0 0"/><mass value="3"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>
  </link>
  <joint name="ee_fixed" type="fixed">
    <parent link="l4"/><child link="tool"/><origin xyz="0.25 0.02 -0.03" rpy="0 0.3 0"/>
  </joint>
  <link name="tool">
    <inertial><origin xyz="0 0 0"/><mass value="1"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="k_y" type="revolute">
    <parent link="base"/><child link="m1"/>
    <origin xyz="0 -0.7 0" rpy="0 0 3.14159"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" velocity="1" effort="50"/>
  </joint>
  <link name="m1">
    <inertial><origin xyz="0.5 0 0" rpy="0 0 0"/><mass value="12"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.0"/></inertial>
  </link>
  <joint name="k_z" type="revolute">
    <parent link="m1"/><child link="m2"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="1" effort="50"/>
  </joint>
  <link name="m2">
    <inertial><origin xyz="0.5 0 0" rpy="0 0 0"/><mass value="12"/>
      <inertia ixx="0.03" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="1.0"/></inertial>
  </link>
  <joint name="k_slide" type="prismatic">
    <parent link="m2"/><child link="m3"/>
    <origin xyz="1.0 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-0.2" upper="0.2" velocity="0.5" effort="100"/>
  </joint>
  <link name="m3">
    <inertial><origin xyz="0.1 0 0.05" rpy="0 0 0"/><mass value="4"/>
      <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>
  </link>
</robot>
"""

#: Relative agreement with Pinocchio: both evaluate the same kinematics in
#: double precision, so they agree to a few ulps of the largest entry.
REL = 1e-12


@pytest.fixture(scope="module")
def planar():
    robot = SpaceRobot.from_urdf("planar_dual_arm")
    return robot, SymbolicRobot(robot)


@pytest.fixture(scope="module")
def mixed(tmp_path_factory):
    path = tmp_path_factory.mktemp("urdf") / "mixed.urdf"
    path.write_text(MIXED_URDF)
    robot = SpaceRobot.from_urdf(path)
    return robot, SymbolicRobot(robot)


def _random_thetas(robot, count, seed):
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return rng.uniform(lo, hi, size=(count, robot.n))


def _rel(a, b):
    return np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(b).max(), 1e-300)


def test_mixed_robot_covers_every_joint_type(mixed):
    robot, _ = mixed
    kinds = {robot.model.joints[robot.model.getJointId(j)].shortname() for j in robot.joint_names}
    assert kinds == {
        "JointModelRevoluteUnaligned",
        "JointModelRX",
        "JointModelPrismaticUnaligned",
        "JointModelRUBZ",
        "JointModelRY",
        "JointModelRZ",
        "JointModelPY",
    }
    assert not robot.planar


@pytest.mark.parametrize("which", ["planar", "mixed"])
def test_reaction_com_frames_match_pinocchio(which, request):
    robot, sym = request.getfixturevalue(which)
    frames = ["arm1_ee", "arm2_ee"] if which == "planar" else ["tool", "l4", "m3"]
    positions = sym.frame_positions(frames)
    for theta in _random_thetas(robot, 8, seed=3):
        R = robot.reaction_matrix(theta)
        assert np.asarray(sym.reaction(theta)).shape == R.shape
        assert _rel(sym.reaction(theta), R) < REL
        assert _rel(np.asarray(sym.com(theta)).ravel(), robot.com_offset(theta)) < REL
        assert _rel(np.asarray(positions(theta)).T, robot.frame_positions(theta, frames)) < REL


def test_functions_vectorise_with_map(mixed):
    robot, sym = mixed
    thetas = _random_thetas(robot, 5, seed=4)
    R_all = np.asarray(sym.reaction.map(5)(thetas.T))  # (3, 5 n): blocks side by side
    for k, theta in enumerate(thetas):
        block = R_all[:, k * robot.n : (k + 1) * robot.n]
        assert _rel(block, robot.reaction_matrix(theta)) < REL


@pytest.mark.parametrize("which", ["planar", "mixed"])
def test_curvature_is_the_antisymmetrised_derivative_of_r(which, request):
    robot, sym = request.getfixturevalue(which)
    theta = _random_thetas(robot, 1, seed=5)[0]
    step = 1e-5
    dR = np.empty((robot.n,) + robot.reaction_matrix(theta).shape)  # [i, r, j] = dR_rj/dθ_i
    for i in range(robot.n):
        e = np.zeros(robot.n)
        e[i] = step
        dR[i] = (robot.reaction_matrix(theta + e) - robot.reaction_matrix(theta - e)) / (2 * step)
    G = np.transpose(dR, (1, 0, 2))  # [r, i, j]
    omega = sym.curvature(theta)
    # central differences: truncation ~step² |R'''|, round-off ~eps |R| / step
    assert _rel(omega, G - np.transpose(G, (0, 2, 1))) < 1e-7
    assert np.abs(omega + np.transpose(omega, (0, 2, 1))).max() == 0.0


def test_curvature_gives_the_lie_bracket_of_null_space_fields(planar):
    """R [u, v] = -u·Ω v for reactionless fields u, v (the loop displacement used by steer)."""
    robot, sym = planar
    theta = np.array([2.3562, -1.5708, -1.5708, -2.3562, 1.5708, 1.5708])
    rng = np.random.default_rng(6)
    cu, cv = rng.normal(size=robot.n), rng.normal(size=robot.n)

    def field(c, th):
        return robot.null_space_projector(th) @ c

    def derivative(c, th, direction, step=1e-6):
        return (field(c, th + step * direction) - field(c, th - step * direction)) / (2 * step)

    u, v = field(cu, theta), field(cv, theta)
    bracket = derivative(cv, theta, u) - derivative(cu, theta, v)
    expected = -np.einsum("i,rij,j->r", u, sym.curvature(theta), v)
    assert (
        np.abs(robot.reaction_matrix(theta) @ bracket - expected).max()
        < 1e-6 * np.abs(expected).max()
    )
    assert np.abs(expected).max() > 1.0  # the planar robot's bracket is not degenerate here


def test_unsupported_joint_type_raises():
    model = pin.Model()
    base = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "root_joint")
    model.appendBodyToJoint(base, pin.Inertia.FromBox(300.0, 1.0, 1.0, 1.0), pin.SE3.Identity())
    parent = base
    for i, joint in enumerate(
        [pin.JointModelHZ(0.1), pin.JointModelRZ(), pin.JointModelRZ(), pin.JointModelRZ()]
    ):
        placement = pin.SE3(np.eye(3), np.array([0.5 if i else 0.0, 0.6 if not i else 0.0, 0.0]))
        jid = model.addJoint(parent, joint, placement, f"j{i}")
        model.appendBodyToJoint(jid, pin.Inertia.FromBox(10.0, 1.0, 0.1, 0.1), pin.SE3.Identity())
        parent = jid
    robot = SpaceRobot(model, "helical.urdf", planar=True)
    with pytest.raises(RobotError, match="JointModelHZ"):
        SymbolicRobot(robot)


def test_expressions_are_sx(planar):
    _, sym = planar
    assert sym.reaction.is_a("SXFunction") and sym.com.is_a("SXFunction")
    assert isinstance(sym.theta, ca.SX)
