"""Composing dual-arm robots from example-robot-data (compose.py, robot_data.py)."""

from __future__ import annotations

import os
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from reactionless_pin import robot_data
from reactionless_pin.compose import compose_dual_arm
from reactionless_pin.errors import InputError, RobotError
from reactionless_pin.robot import SpaceRobot

#: Arm joints (the movable joints between root and flange) of each source URDF.
ARM_JOINTS = {
    "z1": [f"joint{i}" for i in range(1, 7)],
    "ur5": [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ],
    "panda": [f"panda_joint{i}" for i in range(1, 8)],
}


def _source_mass(arm: str) -> float:
    root = ET.parse(robot_data.arm_urdf(arm)).getroot()
    return sum(float(m.get("value")) for m in root.iter("mass"))


def _random_theta(robot: SpaceRobot, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(robot.lower, robot.upper)


@pytest.fixture(scope="module")
def composed(tmp_path_factory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("composed")
    return {arm: compose_dual_arm(arm, out=folder / f"dual_{arm}.urdf") for arm in ARM_JOINTS}


# ------------------------------------------------------------------ robot_data
def test_robots_dir_holds_the_arm_urdfs():
    robots = robot_data.robots_dir()
    assert (robots / "z1_description").is_dir()
    for arm, model in robot_data.ARMS.items():
        path = robot_data.arm_urdf(arm)
        assert path == robots / model.urdf
        assert path.is_file()
    assert robot_data.package_dirs()[0] == robots


def test_unknown_arm_lists_the_valid_names():
    with pytest.raises(InputError, match="valid arms: panda, ur5, z1"):
        robot_data.arm_urdf("kuka")


def test_model_dir_env_overrides_and_is_checked(tmp_path, monkeypatch):
    copy = tmp_path / "robots"
    (copy / "z1_description" / "urdf").mkdir(parents=True)
    shutil.copy(robot_data.arm_urdf("z1"), copy / "z1_description" / "urdf")
    monkeypatch.setenv(robot_data.MODEL_DIR_ENV, str(copy))
    assert robot_data.robots_dir() == copy.resolve()
    assert robot_data.arm_urdf("z1") == copy.resolve() / "z1_description/urdf/z1.urdf"
    with pytest.raises(InputError, match="missing from example-robot-data"):
        robot_data.arm_urdf("panda")
    monkeypatch.setenv(robot_data.MODEL_DIR_ENV, str(tmp_path / "nowhere"))
    with pytest.raises(InputError, match=robot_data.MODEL_DIR_ENV):
        robot_data.robots_dir()


def test_ros_package_path_is_searched(tmp_path, monkeypatch):
    robots = tmp_path / "share" / "example-robot-data" / "robots"
    (robots / "ur_description").mkdir(parents=True)
    monkeypatch.delenv(robot_data.MODEL_DIR_ENV, raising=False)
    monkeypatch.setenv(
        "ROS_PACKAGE_PATH", os.pathsep.join([str(tmp_path / "other"), str(tmp_path / "share")])
    )
    assert robot_data.robots_dir() == robots.resolve()
    assert robot_data.package_dirs() == [robots.resolve(), (tmp_path / "share").resolve()]


def test_source_package_uris_resolve():
    uri = "package://example-robot-data/robots/z1_description/meshes/visual/z1_Link00.dae"
    path = robot_data.resolve_package_uri(uri)
    assert path.is_file()
    assert path.resolve() == (
        robot_data.robots_dir() / "z1_description/meshes/visual/z1_Link00.dae"
    )
    with pytest.raises(InputError, match="resolves to no file"):
        robot_data.resolve_package_uri("package://z1_description/meshes/none.stl")
    with pytest.raises(InputError, match="not a package://"):
        robot_data.resolve_package_uri("meshes/z1_Link00.dae")


# --------------------------------------------------------------------- compose
@pytest.mark.parametrize("arm", list(ARM_JOINTS))
def test_composed_robot_loads_spatial_with_prefixed_arm_joints(composed, arm):
    robot = SpaceRobot.from_urdf(composed[arm])
    joints = ARM_JOINTS[arm]
    assert robot.joint_names == [f"arm1_{j}" for j in joints] + [f"arm2_{j}" for j in joints]
    assert not robot.planar
    assert robot.n == 2 * len(joints)
    theta = _random_theta(robot)
    assert robot.reaction_matrix(theta).shape == (3, robot.n)
    assert robot.null_space_dimension(theta) == robot.n - 3


@pytest.mark.parametrize("arm", list(ARM_JOINTS))
def test_names_are_prefixed_and_unique(composed, arm):
    root = ET.parse(composed[arm]).getroot()
    for tags in (("link", "joint"), ("material",)):  # links and joints name Pinocchio frames
        names = [e.get("name") for e in root if e.tag in tags]
        assert len(names) == len(set(names)), tags
        assert all(n == "base" or n.startswith(("arm1_", "arm2_")) for n in names), tags
    robot = SpaceRobot.from_urdf(composed[arm])
    frames = [f.name for f in robot.model.frames]
    assert len(frames) == len(set(frames))
    links = {e.get("name") for e in root.findall("link")}
    for ref in root.iter():
        if ref.tag in ("parent", "child"):
            assert ref.get("link") in links
    assert not root.findall("transmission") and not root.findall("gazebo")


@pytest.mark.parametrize("arm", list(ARM_JOINTS))
def test_mesh_uris_resolve_in_package_dirs(composed, arm):
    dirs = robot_data.package_dirs()
    uris = [m.get("filename") for m in ET.parse(composed[arm]).getroot().iter("mesh")]
    assert uris
    for uri in uris:
        assert uri.startswith("package://") and "example-robot-data" not in uri
        relative = uri.removeprefix("package://")
        assert any((d / relative).is_file() for d in dirs), uri


@pytest.mark.parametrize("arm", list(ARM_JOINTS))
def test_pinocchio_loads_the_collision_meshes(composed, arm):
    robot = SpaceRobot.from_urdf(composed[arm])
    dirs = [str(d) for d in robot_data.package_dirs()]
    geom = pin.buildGeomFromUrdf(robot.model, str(composed[arm]), pin.COLLISION, package_dirs=dirs)
    root = ET.parse(composed[arm]).getroot()
    assert geom.ngeoms == len(root.findall("link/collision"))


@pytest.mark.parametrize("arm", list(ARM_JOINTS))
def test_masses_add_up(composed, arm):
    robot = SpaceRobot.from_urdf(composed[arm])
    assert robot.total_mass == pytest.approx(60.0 + 2 * _source_mass(arm), rel=1e-12)


@pytest.mark.parametrize("arm", list(ARM_JOINTS))
def test_end_effector_frames_sit_at_the_flanges(composed, arm):
    robot = SpaceRobot.from_urdf(composed[arm])
    flange = robot_data.ARMS[arm].flange
    theta = _random_theta(robot, seed=1)
    ee = robot.frame_positions(theta, ["arm1_ee", "arm2_ee"])
    np.testing.assert_allclose(
        ee, robot.frame_positions(theta, [f"arm1_{flange}", f"arm2_{flange}"]), atol=1e-15
    )
    assert np.linalg.norm(ee[0] - ee[1]) > 0.1


def test_arms_are_mounted_on_opposite_faces_pointing_outward(tmp_path):
    size = (0.8, 1.0, 0.6)
    path = compose_dual_arm("ur5", out=tmp_path / "ur5.urdf", base_size=size, base_mass=90.0)
    robot = SpaceRobot.from_urdf(path)
    theta = np.zeros(robot.n)
    roots = ["arm1_base_link", "arm2_base_link"]  # UR5's world link is folded into the mount
    np.testing.assert_allclose(
        robot.frame_positions(theta, roots), [[0, 0.5, 0], [0, -0.5, 0]], atol=1e-15
    )
    rotations = robot.frame_rotations(theta, roots)
    np.testing.assert_allclose(rotations[:, :, 2], [[0, 1, 0], [0, -1, 0]], atol=1e-15)
    np.testing.assert_allclose(rotations[:, :, 0], [[1, 0, 0], [1, 0, 0]], atol=1e-15)
    assert robot.total_mass == pytest.approx(90.0 + 2 * _source_mass("ur5"), rel=1e-12)
    inertia = ET.parse(path).getroot().find("link[@name='base']/inertial/inertia")
    m, (x, y, z) = 90.0, size
    np.testing.assert_allclose(
        [float(inertia.get(k)) for k in ("ixx", "iyy", "izz")],
        m / 12 * np.array([y**2 + z**2, x**2 + z**2, x**2 + y**2]),
        rtol=1e-15,
    )
    assert [float(inertia.get(k)) for k in ("ixy", "ixz", "iyz")] == [0.0, 0.0, 0.0]


def test_non_arm_joints_are_frozen(composed):
    root = ET.parse(composed["z1"]).getroot()
    gripper = root.find("joint[@name='arm1_jointGripper']")
    assert gripper.get("type") == "fixed" and gripper.find("limit") is None
    panda = ET.parse(composed["panda"]).getroot()
    for k in (1, 2):
        for finger in ("panda_finger_joint1", "panda_finger_joint2"):
            joint = panda.find(f"joint[@name='arm{k}_{finger}']")
            assert joint.get("type") == "fixed" and joint.find("mimic") is None


def test_mixed_pair_and_other_mounts(tmp_path):
    path = compose_dual_arm(("z1", "panda"), out=tmp_path / "mix.urdf", mount="z")
    robot = SpaceRobot.from_urdf(path)
    assert robot.n == 13 and robot.null_space_dimension(_random_theta(robot)) == 10
    assert ET.parse(path).getroot().get("name") == "dual_z1_panda"
    z = robot.frame_rotations(np.zeros(robot.n), ["arm1_link00", "arm2_panda_link0"])[:, :, 2]
    np.testing.assert_allclose(z, [[0, 0, 1], [0, 0, -1]], atol=1e-15)


def test_output_is_replaced_atomically(tmp_path):
    out = tmp_path / "robot.urdf"
    out.write_text("old")
    compose_dual_arm("z1", out=out, name="my_robot")
    assert ET.parse(out).getroot().get("name") == "my_robot"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["robot.urdf"]  # no temporary left


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"arm": "kuka"}, "valid arms: panda, ur5, z1"),
        ({"arm": ("z1",)}, "pair"),
        ({"arm": 3}, "pair"),
        ({"base_size": (0.6, 0.0, 0.6)}, "base size"),
        ({"base_size": (0.6, -1.0, 0.6)}, "base size"),
        ({"base_size": (0.6, 0.6)}, "base size"),
        ({"base_size": (0.6, np.nan, 0.6)}, "base size"),
        ({"base_mass": 0.0}, "base mass"),
        ({"base_mass": -5.0}, "base mass"),
        ({"base_mass": np.inf}, "base mass"),
        ({"mount": "w"}, "valid mounts"),
    ],
)
def test_bad_input_raises(tmp_path, kwargs, match):
    arguments = {"arm": "z1", "out": tmp_path / "bad.urdf", **kwargs}
    with pytest.raises(InputError, match=match):
        compose_dual_arm(**arguments)
    assert not any(tmp_path.iterdir())


def test_missing_output_folder_raises(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        compose_dual_arm("z1", out=tmp_path / "no" / "robot.urdf")


def test_missing_mesh_raises_and_writes_nothing(tmp_path, monkeypatch):
    robots = tmp_path / "robots"
    (robots / "z1_description" / "urdf").mkdir(parents=True)
    shutil.copy(robot_data.arm_urdf("z1"), robots / "z1_description" / "urdf")
    monkeypatch.setenv(robot_data.MODEL_DIR_ENV, str(robots))
    out = tmp_path / "out"
    out.mkdir()
    with pytest.raises(RobotError, match="z1_Link00.dae"):
        compose_dual_arm("z1", out=out / "dual_z1.urdf")
    assert not any(out.iterdir())
